/* measure.c — the measurement quaternion q̃ (ALGORITHM.md §4, paper Eq. 15–20).
 *
 * q_tilt = T(up_e → e_z) ⊗ q⁻; δψ = atan2(m_E,x, m_E,y) of the field in the tilt-corrected
 * earth frame; k_heading: q̃ = R_z(k·δψ) ⊗ q_tilt, else (paper Eq. 20)
 * q̃ = normalise(k·(R_z(δψ) ⊗ q_tilt) + (1 − k)·q⁻) with aligned hemispheres.
 */
#include "internal.h"

#define ROTZ_SERIES_Q30 ((int32_t)1 << 25)      /* series for |a| < 2^-5 rad */

/* dq_rshr32(x, n) for n = 1, 2 and 0 <= x < 2^30 (a², a⁴/6 here): on the MSP430 the add and
 * n RRA/RRC steps inline (dq_shift32 is a call, dq_rshr32's generic form ~20 instructions) */
#if !DQ_MEAS_ASM
DQ_FORCE_INLINE int32_t rshr_small(int32_t x, unsigned n)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16);
    __asm__("add %2, %0\n\tadc %1" : "+r"(lo), "+r"(hi) : "r"((uint16_t)(1u << (n - 1u))));
    for (; n != 0u; n--) __asm__("rra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    return (int32_t)(((uint32_t)hi << 16) | lo);
#else
    return dq_rshr32(x, n);
#endif
}
#endif

#if !DQ_MEAS_ASM      /* the F1611 (round 4, engineer C2): msp430/meas_msp430.S, the same values */
void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4])
{
    /* (cos ½a, 0, 0, sin ½a) ⊗ q, eight Q30 products. cos and sin of a = ½angle (rad Q30,
     * |a| <= π/2): a ← a/2^k (rounded) until |a| < 2^-5, cos a = 1 − a²/2 + a⁴/24 (dropped
     * a⁶/720 < 2e-12), sin a = a − a³/6 (dropped a⁵/120 < 3e-10), then k doublings
     * c ← 1 − 2s², s ← 2cs (k <= 6; errors grow by 2^k: < 2e-7 at k = 6). The heading step's
     * angles are small (k = 0: five Q30 products instead of dq_sincos_ba's eighteen). */
    int32_t a = dq_mul_s32_s32_q30(dq_asr32(angle_ba, 1u), DQ_PI_OVER_2_Q30);
    int32_t a2, a2s, p, c, s;
    unsigned i, k = 0;
    while (dq_abs32(a) >= (uint32_t)ROTZ_SERIES_Q30) { a = dq_shift32(a, -1); k++; }
    a2 = dq_mul_s32_s32_q30(a, a);
    a2s = dq_mul_s32_s32_q30(a2, DQ_ASIN_C3);                   /* a²/6 */
    p = dq_mul_s32_s32_q30(a2, a2s);                            /* a⁴/6 */
    c = DQ_ONE_Q30 - rshr_small(a2, 1u) + rshr_small(p, 2u);    /* = dq_shift32(·, −1 / −2) */
    s = a - dq_mul_s32_s32_q30(a, a2s);
    for (; k > 0u; k--) {
        int32_t s2 = dq_mul_s32_s32_q30(c, s);
        int32_t ss = dq_mul_s32_s32_q30(s, s);
        c = DQ_ONE_Q30 - ss - ss;                                 /* no overflow at s = ±1 */
        s = 2 * s2;
    }
    /* w, x take −s·q_{3−i}, y, z +s·q_{3−i}; out must not alias q (no caller does: written
     * in place, no copy) */
    for (i = 0; i < 4u; i++) {
        int32_t t = dq_mul_s32_s32_q30(s, q[3u - i]);
        out[i] = dq_mul_s32_s32_q30(c, q[i]) + ((i < 2u) ? -t : t);
    }
}
#endif


#define TILT_SMALL ((int32_t)1 << 25)           /* |u_x|, |u_y| < 2^-5 (Q30): tilt < 2.5° */


#if DQ_MEAS_ASM
/* MSP430 F1611 (round 4, engineer C2): msp430/meas_msp430.S, the same values as the dq_dot3_s16 sums / rnd6 / tilt_mul16 below */
#define tilt_mul16(th, q, out) dq__msp430_tilt_mul16((th), (q), (out))
#else
/* Σ a_k·b_k of three 16×16 products below: mul.h's dq_dot3_s16, exact (the sums here are
 * < 2^30.6; on the MSP430 one MPYS/MACS chain) */
#if defined(__MSP430__) && DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
/* floor((x + 2^5) / 2^6): the carry chain and six RRA/RRC steps */
DQ_FORCE_INLINE int32_t rnd6(int32_t x)
{
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16);
    __asm__("add #32, %0\n\tadc %1\n\t"
            "rra %1\n\trrc %0\n\trra %1\n\trrc %0\n\trra %1\n\trrc %0\n\t"
            "rra %1\n\trrc %0\n\trra %1\n\trrc %0\n\trra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    return dq__join(hi, lo);
}
#else
DQ_FORCE_INLINE int32_t rnd6(int32_t x) { return dq_asr32(x + 32, 6u); }
#endif

/* T ⊗ q with 16-bit operands (engineer G; round 3, engineer C: d in Q21 inside the one sum per
 * component, on the MSP430 one MPYS/MACS chain). th = {h_1, h_2, d_21}: h_i = t_i in Q21
 * (|h_i| <= 2^15 − 1), d_21 = 1 − t_0 in Q21 (0 <= d_21 <= 512). q_k as Q15 int16
 * (q̂_k = round(q_k / 2^15), saturated at 2^15 − 1; |q_k| <= 2^30 + 2^14, a unit quaternion):
 * T ⊗ q = q − d·q + (0, t_1, t_2, 0) ⊗ q, per component one exact sum of three 16×16 products
 * (Q36: the two q̂_k·h_j and −q̂_i·d_21; |Σ| < 2^30.6), rounded once to Q30
 * (floor((Σ + 2^5) / 2^6)) and added to q_i. No saturation for |q| <= 1 + 2^-20. Error vs the
 * exact T ⊗ q: <= 2^-16·(|t_1| + |t_2|) (q̂) + 2^-22·(|q| + 1) (h, d) + 1 LSB per component,
 * < 1e-6. */
static void tilt_mul16(const int16_t th[3], const int32_t q[4], int32_t out[4])
{
    const int16_t h1 = th[0], h2 = th[1], d = th[2];
    const int16_t n1 = (int16_t)-h1, n2 = (int16_t)-h2, nd = (int16_t)-d;
    int16_t c[4];
    int32_t s[4];
    unsigned i;
    for (i = 0; i < 4u; i++) {
        /* round(q_i / 2^15) as the high word of (q_i + 2^14)·2 (|q_i| <= 2^30 + 2^14): 2^15
         * (q_i >= 2^30 − 2^14) reads as −2^15 and is saturated to 2^15 − 1 */
        uint16_t hw = (uint16_t)((((uint32_t)q[i] + 0x4000u) << 1) >> 16);
        c[i] = (hw < 0x8000u) ? (int16_t)hw : ((q[i] > 0) ? INT16_MAX : (int16_t)((int32_t)hw - 65536));
    }
    s[0] = dq_dot3_s16(c[1], n1, c[2], n2, c[0], nd);
    s[1] = dq_dot3_s16(c[0], h1, c[3], h2, c[1], nd);
    s[2] = dq_dot3_s16(c[0], h2, c[3], n1, c[2], nd);
    s[3] = dq_dot3_s16(c[2], h1, c[1], n2, c[3], nd);
    for (i = 0; i < 4u; i++) out[i] = q[i] + rnd6(s[i]);
}
#endif

/* floor((p + 2^26) / 2^27) of a 16×16 product p (|p| <= 2^30 + 2^15): the high word of
 * p + 2^26 shifted 11 more as a 16-bit word (sign folded: floor for negatives too). */
#if !DQ_MEAS_ASM      /* rnd27, tilt_th16: the F1611 (round 5, engineer F): in msp430/meas_msp430.S's
                         measure_tilt (with the bound tests and tilt_mul16), the same values */
static int16_t rnd27(int32_t p)
{
    uint16_t hu = (uint16_t)(((uint32_t)p + 0x4000000u) >> 16);
    uint16_t m = (hu < 0x8000u) ? 0u : 0xFFFFu;
    uint16_t w = (uint16_t)(((uint16_t)(hu ^ m) >> 11) ^ m);
    return (w < 0x8000u) ? (int16_t)w : (int16_t)((int32_t)w - 65536);
}

/* The 16-bit T straight from u (engineer G), for |u_x|, |u_y| < 2^25 (Q30): û = round(u / 2^10)
 * (Q20, so û_y is t_1 = u_y/2 in Q21), r̂² = û_x² + û_y² (Q40, exact), c = floor(r̂² / 2^16)
 * (Q24, < 2^15); h_1 = û_y + round(û_y·c / 2^27), h_2 = −(û_x + round(û_x·c / 2^27)) (the
 * 1 + r²/8 factor); x̂ = floor((h_1² + h_2²) / 2^15) (x = t_1² + t_2² in Q27, < 2^16);
 * d_16 = min(2^15 − 1, round(x̂ / 2) + round(x̂² / 2^30)) (x/2 + x²/8 in Q27), stored as
 * d_21 = floor((d_16 + 2^5) / 2^6) (Q21, <= 512; round 3: tilt_mul16's format). Returns false
 * (th unset) when |û_i| or |h_i| > 2^15 − 1. Six 16×16 products where the
 * Q30 series took seven Q30 and two general-shift products; T's error vs the exact tilt
 * < 2^-21 per component (û's rounding) + 2^-27. */
static bool tilt_th16(int32_t ux, int32_t uy, int16_t th[3])
{
    /* round(u / 2^10) as the high word of (u + 2^9)·2^6 (|u| < 2^25): 2^15 (u >= 2^25 − 2^9)
     * reads as −2^15, and −2^15 is refused either way */
    const uint16_t xw = (uint16_t)((((uint32_t)ux + 512u) << 6) >> 16);
    const uint16_t yw = (uint16_t)((((uint32_t)uy + 512u) << 6) >> 16);
    int16_t x16, y16, c;
    int32_t r2, h1, h2;
    uint32_t xh, d;
    if (xw == 0x8000u || yw == 0x8000u) return false;
    x16 = (xw < 0x8000u) ? (int16_t)xw : (int16_t)((int32_t)xw - 65536);
    y16 = (yw < 0x8000u) ? (int16_t)yw : (int16_t)((int32_t)yw - 65536);
    r2 = dq_mul_s16(x16, x16) + dq_mul_s16(y16, y16);                           /* < 2^31 */
    c = (int16_t)(uint16_t)((uint32_t)r2 >> 16);                                /* < 2^15 */
    h1 = y16 + rnd27(dq_mul_s16(y16, c));
    h2 = -(x16 + rnd27(dq_mul_s16(x16, c)));
    if (h1 > INT16_MAX || h1 < -INT16_MAX || h2 > INT16_MAX || h2 < -INT16_MAX) return false;
    /* |h_i| <= 2^15 − 1: x̂ <= 65534, d <= 2^15 + 3 (clamped) */
    xh = ((uint32_t)dq_mul_s16((int16_t)h1, (int16_t)h1) + (uint32_t)dq_mul_s16((int16_t)h2, (int16_t)h2)) >> 15;
    d = ((xh + 1u) >> 1) + (((dq_mul_u16((uint16_t)xh, (uint16_t)xh) >> 29) + 1u) >> 1);   /* no wrap */
    th[0] = (int16_t)h1;
    th[1] = (int16_t)h2;
    {
        const uint16_t dc = (uint16_t)((d > (uint32_t)INT16_MAX) ? (uint32_t)INT16_MAX : d);
        th[2] = (int16_t)(uint16_t)((uint16_t)(dc + 32u) >> 6);         /* 16-bit shift */
    }
    return true;
}
#endif

#if DQ_MEAS_ASM
/* MSP430 F1611 (round 5, engineer F): measure_tilt is msp430/meas_msp430.S's (the small-tilt
 * test, tilt_th16 and tilt_mul16 there, the same values as the C below); the rest of the
 * range comes here (a tail jump, th untouched) */
bool dq__measure_tilt_exact(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3])
{
    int32_t t[4];
    (void)th;
    quat_from_up_to_z(up_e, t);
    dq_quat_mul(t, q_prior, q_tilt);
    return false;
}
#else
bool measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3])
{
    int32_t t[4];
    const int32_t ux = up_e[0], uy = up_e[1];
    /* small tilt, 16-bit T (engineer G; replaces engineer C's Q30 series, same bound): the
     * rest of the range (|u_x| or |u_y| within ~2^-15 of 2^-5, or up_e[2] <= 0) takes the
     * exact normalisation */
    if (up_e[2] > 0 && dq_abs32(ux) < (uint32_t)TILT_SMALL && dq_abs32(uy) < (uint32_t)TILT_SMALL
        && tilt_th16(ux, uy, th)) {
        tilt_mul16(th, q_prior, q_tilt);
        return true;
    }
    quat_from_up_to_z(up_e, t);
    dq_quat_mul(t, q_prior, q_tilt);
    return false;
}
#endif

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
#if defined(__MSP430__)
    {
        /* round 7 (engineer F): the exact sum in a 48-bit accumulator (ADD/ADDC/ADDC of each
         * product and its sign word, instead of int64 adds); its sign is d's */
        uint16_t s0 = 0u, s1 = 0u, s2 = 0u, e;
        (void)d;
        for (i = 0; i < 4u; i++) {
            uint32_t p = (uint32_t)dq_mul_s32_s32_q30(qf[i], q_prior[i]);
            __asm__("mov %5, %3\n\tadd %3, %3\n\tsubc %3, %3\n\tinv %3\n\t"
                    "add %4, %0\n\taddc %5, %1\n\taddc %3, %2"
                    : "+r"(s0), "+r"(s1), "+r"(s2), "=&r"(e) : "r"((uint16_t)p), "r"((uint16_t)(p >> 16)));
        }
        if (s2 >= 0x8000u) for (i = 0; i < 4u; i++) qf[i] = dq_u2s32(dq__neg32w((uint32_t)qf[i]));
    }
    for (i = 0; i < 4u; i++) {
        v[i] = dq_u2s32(dq__add32w((uint32_t)dq_mul_s32_s32_q30(k_q30, qf[i]),
                                   (uint32_t)dq_mul_s32_s32_q30(DQ_ONE_Q30 - k_q30, q_prior[i])));
    }
#else
    d = 0;
    for (i = 0; i < 4u; i++) d += dq_mul_s32_s32_q30(qf[i], q_prior[i]);
    if (d < 0) for (i = 0; i < 4u; i++) qf[i] = -qf[i];
    for (i = 0; i < 4u; i++) {
        v[i] = dq_mul_s32_s32_q30(k_q30, qf[i]) + dq_mul_s32_s32_q30(DQ_ONE_Q30 - k_q30, q_prior[i]);
    }
#endif
    dq_quat_normalize(v, q_meas);
}
