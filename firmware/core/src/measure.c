/* measure.c — the measurement quaternion q̃ (ALGORITHM.md §4, paper Eq. 15–20).
 *
 * q_tilt = T(up_e → e_z) ⊗ q⁻; δψ = atan2(m_E,x, m_E,y) of the field in the tilt-corrected
 * earth frame; k_heading: q̃ = R_z(k·δψ) ⊗ q_tilt, else (paper Eq. 20)
 * q̃ = normalise(k·(R_z(δψ) ⊗ q_tilt) + (1 − k)·q⁻) with aligned hemispheres.
 */
#include "internal.h"

void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4])
{
    /* (cos ½a, 0, 0, sin ½a) ⊗ q: eight Q30 products */
    int32_t c, s, h = dq_asr32(angle_ba, 1u);
    int32_t o[4];
    unsigned i;
    dq_sincos_ba(h, &c, &s);
    /* w, x take −s·q_{3−i}, y, z +s·q_{3−i} (one loop: flash) */
    for (i = 0; i < 4u; i++) {
        int32_t p = dq_mul_s32_s32_q30(s, q[3u - i]);
        o[i] = dq_mul_s32_s32_q30(c, q[i]) + ((i < 2u) ? -p : p);
    }
    for (i = 0; i < 4u; i++) out[i] = o[i];
}

#define TILT_SMALL ((int32_t)1 << 25)           /* |u_x|, |u_y| < 2^-5 (Q30): tilt < 2.5° */

void measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4])
{
    int32_t t[4];
    const int32_t ux = up_e[0], uy = up_e[1];
    if (up_e[2] > 0 && dq_abs32(ux) < (uint32_t)TILT_SMALL && dq_abs32(uy) < (uint32_t)TILT_SMALL) {
        /* small tilt (engineer C): T = normalise(1 + u_z, u_y, −u_x, 0) of a unit u is
         * (t0, t1, t2, 0) with (t1, t2) = (u_y, −u_x)/2·(1 + r²/8), r² = u_x² + u_y²
         * (dropped 3r⁴/128·|u|/2 < 5e-10), t0 = 1 − x/2 − x²/8, x = t1² + t2² (dropped x³/16
         * < 1e-12): seven Q30 products instead of a normalisation (out-of-line shifts and
         * products: the F1611 flash is full) */
        int32_t g = DQ_ONE_Q30 + dq_shift32(dq_mul_s32_s32_q30(ux, ux) + dq_mul_s32_s32_q30(uy, uy), -3);
        int32_t x;                                              /* g = 1 + r²/8 */
        t[1] = dq_mul_s32_s32_shr(uy, g, 31u);                   /* u_y/2·g */
        t[2] = -dq_mul_s32_s32_shr(ux, g, 31u);
        x = dq_mul_s32_s32_q30(t[1], t[1]) + dq_mul_s32_s32_q30(t[2], t[2]);
        t[0] = DQ_ONE_Q30 - dq_shift32(x, -1) - dq_shift32(dq_mul_s32_s32_q30(x, x), -3);
        t[3] = 0;
    } else {
        quat_from_up_to_z(up_e, t);
    }
    dq_quat_mul(t, q_prior, q_tilt);
}

int32_t measure_heading_ba(const int32_t m_e[3])
{
    return dq_atan2_fast_ba(m_e[0], m_e[1]);      /* (0, 0) → 0; error <= 2e-6 rad */
}

void measure_quat(const dipahrs_state_t *st, const int32_t q_prior[4], const int32_t q_tilt[4],
                  int32_t dpsi_ba, int32_t k_q30, int32_t q_meas[4])
{
    int32_t qf[4], v[4];
    int64_t d;
    unsigned i;
    if (st->settings.k_heading) {
        /* k = 1 (no distortion): the Q30 product would return dpsi_ba unchanged */
        quat_rot_z_mul((k_q30 == DQ_ONE_Q30) ? dpsi_ba : dq_mul_s32_s32_q30(dpsi_ba, k_q30), q_tilt, q_meas);
        return;
    }
    quat_rot_z_mul(dpsi_ba, q_tilt, qf);
    d = 0;
    for (i = 0; i < 4u; i++) d += dq_mul_s32_s32_q30(qf[i], q_prior[i]);
    if (d < 0) for (i = 0; i < 4u; i++) qf[i] = -qf[i];
    for (i = 0; i < 4u; i++) {
        v[i] = dq_mul_s32_s32_q30(k_q30, qf[i]) + dq_mul_s32_s32_q30(DQ_ONE_Q30 - k_q30, q_prior[i]);
    }
    dq_quat_normalize(v, q_meas);
}
