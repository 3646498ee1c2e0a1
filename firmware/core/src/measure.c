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

/* floor((a + 2^(s−1)) / 2^s), s a constant >= 1 (qmath.h's dq_rshr32: a few instructions on
 * the MSP430 for s in 8..16) */
#define RSH(a, s) dq_rshr32((a), (s))

/* T ⊗ q with 16-bit operands (engineer G). th = {h_1, h_2, d_16} (tilt_th16): h_i = t_i in Q21
 * (|h_i| <= 2^15 − 1), d_16 = 1 − t_0 in Q27 (<= 2^15 − 1). q_k as Q15 int16 (q̂_k = dq_q30_to_q15: rounded, saturated):
 * T ⊗ q = q − d·q + (0, t_1, t_2, 0) ⊗ q, the vector part's terms q̂_k·h_j exact 16×16
 * products (Q36) summed per component (|Σ| <= |t|·|q|·2^36 < 2^30.6) and rounded once to Q30;
 * d·q_i = q̂_i·d_16 (Q42) rounded to Q30. No saturation for |q| <= 1 + 2^-20. Error vs the
 * exact T ⊗ q: <= 2^-16·(|t_1| + |t_2|) (q̂) + 2^-22·|q| (h) + 2 LSB per component, < 1e-6. */
static void tilt_mul16(const int16_t th[3], const int32_t q[4], int32_t out[4])
{
    const int16_t h1 = th[0], h2 = th[1];
    int16_t c[4];
    int32_t s[4];
    unsigned i;
    for (i = 0; i < 4u; i++) c[i] = dq_q30_to_q15(q[i]);
    s[0] = -dq_mul_s16(c[1], h1) - dq_mul_s16(c[2], h2);
    s[1] = dq_mul_s16(c[0], h1) + dq_mul_s16(c[3], h2);
    s[2] = dq_mul_s16(c[0], h2) - dq_mul_s16(c[3], h1);
    s[3] = dq_mul_s16(c[2], h1) - dq_mul_s16(c[1], h2);
    for (i = 0; i < 4u; i++) out[i] = q[i] - RSH(dq_mul_s16(c[i], th[2]), 12u) + RSH(s[i], 6u);
}

/* e·v / 2^16 for int16 e and int32 v from v's words (v = v_h·2^16 + v_l, v_h signed, v_l
 * unsigned): e·v_h + floor(e·v_l / 2^16) — two 16×16 products; floor(e·v / 2^16) or one
 * more (|·| <= 2^15·(|v_h| + 1)). */
static int32_t mulw(int16_t e, int16_t vh, uint16_t vl)
{
    uint16_t hu = (uint16_t)((uint32_t)dq_mul_s16_u16(e, vl) >> 16);
    int32_t l = (hu < 0x8000u) ? (int32_t)hu : (int32_t)hu - 65536;
    return dq_mul_s16(e, vh) + l;
}

/* out = R(T)·v for the small tilt of measure_tilt (engineer G): v = R(q⁻)·m (any Q,
 * |v_i| <= 2^29.8, e.g. ±VEC_LIMIT vectors rotated), T = (t_0, t_1, t_2, 0) as th (see
 * tilt_mul16). R(T) = I + E, E = [[−2t₂², 2t₁t₂, a], [2t₁t₂, −2t₁², −b], [−a, b, −2t₁² − 2t₂²]]
 * with the first-order a = 2t₀t₂ = h_2 − round(d_16·h_2 / 2^27), b = 2t₀t₁ likewise (Q20,
 * int16) and the second-order p_ij = 2t_it_j = round(h_i·h_j / 2^15) (Q26, < 2^15). Per row:
 * A_1 = Σ mulw(first-order entry, v_j) (v·2^4 units), A_2 = Σ mulw(second-order, v_j)
 * (v·2^10 units, |·| < 2^30), out_i = v_i + round((A_1 + round(A_2 / 2^6)) / 2^4). Error vs
 * R(T)·v: < 2^-20·|v| (h) + 2 LSB. */
void measure_tilt_rotate(const int16_t th[3], const int32_t v[3], int32_t out[3])
{
    const int16_t h1 = th[0], h2 = th[1], d = th[2];
    const int16_t a = (int16_t)(h2 - RSH(dq_mul_s16(d, h2), 27u));
    const int16_t b = (int16_t)(h1 - RSH(dq_mul_s16(d, h1), 27u));
    const int16_t p11 = (int16_t)RSH(dq_mul_s16(h1, h1), 15u);
    const int16_t p22 = (int16_t)RSH(dq_mul_s16(h2, h2), 15u);
    const int16_t p12 = (int16_t)RSH(dq_mul_s16(h1, h2), 15u);
    int16_t vh[3];
    uint16_t vl[3];
    int32_t s0, s1, s2;
    unsigned i;
    for (i = 0; i < 3u; i++) {
        uint16_t w = (uint16_t)((uint32_t)v[i] >> 16);
        vh[i] = (w < 0x8000u) ? (int16_t)w : (int16_t)((int32_t)w - 65536);
        vl[i] = (uint16_t)(uint32_t)v[i];
    }
    s0 = mulw(a, vh[2], vl[2]) + RSH(mulw(p12, vh[1], vl[1]) - mulw(p22, vh[0], vl[0]), 6u);
    s1 = RSH(mulw(p12, vh[0], vl[0]) - mulw(p11, vh[1], vl[1]), 6u) - mulw(b, vh[2], vl[2]);
    s2 = mulw(b, vh[1], vl[1]) - mulw(a, vh[0], vl[0])
         - RSH(mulw(p11, vh[2], vl[2]) + mulw(p22, vh[2], vl[2]), 6u);
    out[0] = v[0] + RSH(s0, 4u);
    out[1] = v[1] + RSH(s1, 4u);
    out[2] = v[2] + RSH(s2, 4u);
}

/* The 16-bit T straight from u (engineer G), for |u_x|, |u_y| < 2^25 (Q30): û = round(u / 2^10)
 * (Q20, so û_y is t_1 = u_y/2 in Q21), r̂² = û_x² + û_y² (Q40, exact), c = floor(r̂² / 2^16)
 * (Q24, < 2^15); h_1 = û_y + round(û_y·c / 2^27), h_2 = −(û_x + round(û_x·c / 2^27)) (the
 * 1 + r²/8 factor); x̂ = floor((h_1² + h_2²) / 2^15) (x = t_1² + t_2² in Q27, < 2^16);
 * d_16 = round(x̂ / 2) + round(x̂² / 2^30) (x/2 + x²/8 in Q27), at most 2^15 − 1. Returns false
 * (th unset) when |h_1| or |h_2| > 2^15 − 1 or d_16 > 2^15 − 1. Six 16×16 products where the
 * Q30 series took seven Q30 and two general-shift products; T's error vs the exact tilt
 * < 2^-21 per component (û's rounding) + 2^-27. */
static bool tilt_th16(int32_t ux, int32_t uy, int16_t th[3])
{
    const int32_t xr = RSH(ux, 10u), yr = RSH(uy, 10u);        /* |·| <= 2^15 */
    int16_t x16, y16, c;
    int32_t r2, h1, h2;
    uint32_t xh, d;
    if (xr > INT16_MAX || yr > INT16_MAX || xr < -INT16_MAX || yr < -INT16_MAX) return false;
    x16 = (int16_t)xr;
    y16 = (int16_t)yr;
    r2 = dq_mul_s16(x16, x16) + dq_mul_s16(y16, y16);                           /* < 2^31 */
    c = (int16_t)(uint16_t)((uint32_t)r2 >> 16);                                /* < 2^15 */
    h1 = y16 + RSH(dq_mul_s16(y16, c), 27u);
    h2 = -(x16 + RSH(dq_mul_s16(x16, c), 27u));
    if (h1 > INT16_MAX || h1 < -INT16_MAX || h2 > INT16_MAX || h2 < -INT16_MAX) return false;
    xh = ((uint32_t)dq_mul_s16((int16_t)h1, (int16_t)h1) + (uint32_t)dq_mul_s16((int16_t)h2, (int16_t)h2)) >> 15;
    if (xh >= 65535u) return false;
    d = ((xh + 1u) >> 1) + ((dq_mul_u16((uint16_t)xh, (uint16_t)xh) + ((uint32_t)1 << 29)) >> 30);
    if (d > (uint32_t)INT16_MAX) return false;
    th[0] = (int16_t)h1;
    th[1] = (int16_t)h2;
    th[2] = (int16_t)d;
    return true;
}

bool measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3])
{
    int32_t t[4];
    const int32_t ux = up_e[0], uy = up_e[1];
    if (up_e[2] > 0 && dq_abs32(ux) < (uint32_t)TILT_SMALL && dq_abs32(uy) < (uint32_t)TILT_SMALL) {
        int32_t g, x;
        if (tilt_th16(ux, uy, th)) {                             /* 16-bit T (engineer G) */
            tilt_mul16(th, q_prior, q_tilt);
            return true;
        }
        /* small tilt (engineer C): T = normalise(1 + u_z, u_y, −u_x, 0) of a unit u is
         * (t0, t1, t2, 0) with (t1, t2) = (u_y, −u_x)/2·(1 + r²/8), r² = u_x² + u_y²
         * (dropped 3r⁴/128·|u|/2 < 5e-10), t0 = 1 − x/2 − x²/8, x = t1² + t2² (dropped x³/16
         * < 1e-12): seven Q30 products instead of a normalisation */
        g = DQ_ONE_Q30 + dq_shift32(dq_mul_s32_s32_q30(ux, ux) + dq_mul_s32_s32_q30(uy, uy), -3);
        t[1] = dq_mul_s32_s32_shr(uy, g, 31u);                   /* u_y/2·g */
        t[2] = -dq_mul_s32_s32_shr(ux, g, 31u);
        x = dq_mul_s32_s32_q30(t[1], t[1]) + dq_mul_s32_s32_q30(t[2], t[2]);
        t[0] = DQ_ONE_Q30 - dq_shift32(x, -1) - dq_shift32(dq_mul_s32_s32_q30(x, x), -3);
        t[3] = 0;
    } else {
        quat_from_up_to_z(up_e, t);
    }
    dq_quat_mul(t, q_prior, q_tilt);
    return false;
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
