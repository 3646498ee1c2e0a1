/* measure.c — the measurement quaternion q̃ (ALGORITHM.md §4, paper Eq. 15–20).
 *
 * q_tilt = T(up_e → e_z) ⊗ q⁻; δψ = atan2(m_E,x, m_E,y) of the field in the tilt-corrected
 * earth frame; k_heading: q̃ = R_z(k·δψ) ⊗ q_tilt, else (paper Eq. 20)
 * q̃ = normalise(k·(R_z(δψ) ⊗ q_tilt) + (1 − k)·q⁻) with aligned hemispheres.
 */
#include "internal.h"

#define ROTZ_SERIES_Q30 ((int32_t)1 << 25)      /* series for |a| < 2^-5 rad */

void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4])
{
    /* (cos ½a, 0, 0, sin ½a) ⊗ q, eight Q30 products. cos and sin of a = ½angle (rad Q30,
     * |a| <= π/2): a ← a/2^k (rounded) until |a| < 2^-5, cos a = 1 − a²/2 + a⁴/24 (dropped
     * a⁶/720 < 2e-12), sin a = a − a³/6 (dropped a⁵/120 < 3e-10), then k doublings
     * c ← 1 − 2s², s ← 2cs (k <= 6; errors grow by 2^k: < 2e-7 at k = 6). The heading step's
     * angles are small (k = 0: five Q30 products instead of dq_sincos_ba's eighteen). */
    int32_t a = dq_mul_s32_s32_q30(dq_asr32(angle_ba, 1u), DQ_PI_OVER_2_Q30);
    int32_t a2, a2s, p, c, s, o[4];
    unsigned i, k = 0;
    while (dq_abs32(a) >= (uint32_t)ROTZ_SERIES_Q30) { a = dq_shift32(a, -1); k++; }
    a2 = dq_mul_s32_s32_q30(a, a);
    a2s = dq_mul_s32_s32_q30(a2, DQ_ASIN_C3);                   /* a²/6 */
    p = dq_mul_s32_s32_q30(a2, a2s);                            /* a⁴/6 */
    c = DQ_ONE_Q30 - dq_shift32(a2, -1) + dq_shift32(p, -2);
    s = a - dq_mul_s32_s32_q30(a, a2s);
    for (; k > 0u; k--) {
        int32_t s2 = dq_mul_s32_s32_q30(c, s);
        int32_t ss = dq_mul_s32_s32_q30(s, s);
        c = DQ_ONE_Q30 - ss - ss;                                 /* no overflow at s = ±1 */
        s = 2 * s2;
    }
    /* w, x take −s·q_{3−i}, y, z +s·q_{3−i} */
    for (i = 0; i < 4u; i++) {
        int32_t t = dq_mul_s32_s32_q30(s, q[3u - i]);
        o[i] = dq_mul_s32_s32_q30(c, q[i]) + ((i < 2u) ? -t : t);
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
