/* filter.c — one update = the steps in order (mirrors dipahrs/reference/filter.py), and the API.
 *
 * raw counts → calib → (rest calibration) → bias tracking and removal → magnetometer lag
 * compensation → gyro prior q⁻ (Eq. 13–14) → earth-frame accelerometer low-pass → quasistatic
 * test → distortion detection → k → measurement q̃ → particle filter → q⁺.
 */
#include "internal.h"

static const unsigned SENSOR_Q[3] = {23u, 16u, 16u};   /* gyr rad/s Q23, acc m/s² Q16, mag Q16 */

/* 32-bit wrapping adds/subs and compares: qmath.h's dq__add32s / dq__sub32s / dq__ltu32 /
 * dq__lts32 (ADD/ADDC, SUB/SUBC, CMP/SUBC on the MSP430). */

/* ------------------------------------------------------------------ settings → configuration */

/* sat32(round(x·2^k / d)) (rounded half away from zero, dq_sdiv64_32_round), 1 <= k <= 31, d > 0;
 * x·2^k assembled from its two 32-bit words (round 6: no 64-bit shift code, the same value) */
DQ_COLD static int32_t shl_div_round(int32_t x, unsigned k, uint32_t d)
{
    uint32_t hi = (uint32_t)dq_asr32(x, 32u - k), lo = (uint32_t)x << k;
    uint64_t u = ((uint64_t)hi << 32) | lo;
    int64_t v = ((hi & 0x80000000u) != 0u) ? -(int64_t)(~u) - 1 : (int64_t)u;   /* two's complement */
    return dq_sat32(dq_sdiv64_32_round(v, d));
}

/* degrees Q16 → binary angle: round(deg·2^15 / 180), saturated */
static int32_t deg_q16_to_ba(int32_t deg_q16)
{
    return shl_div_round(deg_q16, 15u, 180u);
}

/* a − b when a > b, else 0 */
DQ_COLD static int32_t sub_pos(int32_t a, int32_t b)
{
    return (a > b) ? dq__sub32s(a, b) : 0;
}

/* 1/tau as inv = 2^(30+sh) / tau_us with sh = bitlen(tau_us) − 1 (inv in (2^29, 2^30]),
 * rounded to nearest (+ tau_us/2 before the floor division). The dividend 2^(30+sh) + tau_us/2
 * is assembled from its two 32-bit words (round 6: no 64-bit variable shift, the same value). */
DQ_COLD static void recip_tau(uint32_t tau_us, uint32_t *inv, uint8_t *sh)
{
    unsigned b;
    uint32_t nh, nl;
    if (tau_us == 0u) { *inv = 0u; *sh = 0u; return; }
    b = dq_bitlen32(tau_us) - 1u;
    nh = (b >= 2u) ? ((uint32_t)1 << (b - 2u)) : 0u;
    nl = (b >= 2u) ? 0u : ((b == 0u) ? 0x40000000u : 0x80000000u);       /* 2^(30+b) for b < 2 */
    nl = (uint32_t)dq__add32s(dq_u2s32(nl), dq_u2s32(tau_us >> 1));               /* no carry: b < 2 → tau_us < 4 */
    *inv = (uint32_t)dq_udiv64_32(((uint64_t)nh << 32) | nl, tau_us);
    *sh = (uint8_t)b;
}

/* alpha = min(2^30, floor((dt_us·inv + 2^(sh−1)) / 2^sh)) (Q30; inv = 0: 0). Round 6: the
 * rounded shift is dq_mul_s32_s32_shr's (dt_us <= 10^6 and inv <= 2^30 fit int32; its int32
 * saturation is above the 2^30 cap: the same values); sh = 0 only for tau_us = 1 (inv = 2^30),
 * where dt_us >= 1 gives the cap. */
DQ_COLD static int32_t alpha_q30(uint32_t dt_us, uint32_t inv, uint8_t sh)
{
    int32_t a;
    if (inv == 0u) return 0;
    if (sh == 0u) return (dt_us != 0u) ? DQ_ONE_Q30 : 0;
    a = dq_mul_s32_s32_shr((int32_t)dt_us, (int32_t)inv, sh);
    return (a >= DQ_ONE_Q30) ? DQ_ONE_Q30 : a;
}

/* (round 6, engineer B: the ms → µs conversions and the four time constants as one loop over
 * member offsets instead of code per member; the same values) */
static const uint8_t DQ_MS_OFF[7] = {
    (uint8_t)offsetof(dipahrs_settings_t, calib_ms), (uint8_t)offsetof(dipahrs_settings_t, rest_min_ms),
    (uint8_t)offsetof(dipahrs_settings_t, max_reject_ms), (uint8_t)offsetof(dipahrs_settings_t, acc_tau_ms),
    (uint8_t)offsetof(dipahrs_settings_t, heading_tau_ms), (uint8_t)offsetof(dipahrs_settings_t, mag_tau_ms),
    (uint8_t)offsetof(dipahrs_settings_t, bias_tau_ms)};
/* the first three: µs stored; the last four: inv_tau_* (and sh_tau_* in DQ_SH_OFF) */
static const uint8_t DQ_US_OFF[7] = {
    (uint8_t)offsetof(dipahrs_config_t, calib_us), (uint8_t)offsetof(dipahrs_config_t, rest_min_us),
    (uint8_t)offsetof(dipahrs_config_t, max_reject_us), (uint8_t)offsetof(dipahrs_config_t, inv_tau_acc),
    (uint8_t)offsetof(dipahrs_config_t, inv_tau_psi), (uint8_t)offsetof(dipahrs_config_t, inv_tau_mag),
    (uint8_t)offsetof(dipahrs_config_t, inv_tau_bias)};
static const uint8_t DQ_SH_OFF[4] = {
    (uint8_t)offsetof(dipahrs_config_t, sh_tau_acc), (uint8_t)offsetof(dipahrs_config_t, sh_tau_psi),
    (uint8_t)offsetof(dipahrs_config_t, sh_tau_mag), (uint8_t)offsetof(dipahrs_config_t, sh_tau_bias)};
typedef char dq_cfg_off_fits_[(sizeof(dipahrs_config_t) <= 255u) ? 1 : -1];

DQ_COLD static void derive(dipahrs_config_t *c, const dipahrs_settings_t *s)
{
    int32_t rg;
    unsigned i;
    c->qs_lo_q16 = sub_pos(s->gravity_q16, s->acc_tol_q16);
    c->qs_hi_q16 = dq__add32s(s->gravity_q16, s->acc_tol_q16);
    c->rest_lo_q16 = sub_pos(s->gravity_q16, s->rest_acc_q16);
    c->rest_hi_q16 = dq__add32s(s->gravity_q16, s->rest_acc_q16);
    rg = dq_rshr32(s->rest_gyr_q24, 1u);
    c->rest_gyr_q23 = rg;
    c->rest_gyr2_q30 = (uint32_t)dq_mul_s32_s32_q30(rg * 128, rg * 128);
    c->dip_floor_ba = deg_q16_to_ba(s->dip_floor_deg_q16);
    c->dip_ref_ba = deg_q16_to_ba(s->dip_ref_deg_q16);
    c->gate_ba = deg_q16_to_ba(s->heading_gate_deg_q16);
    c->gate_unit_ba = shl_div_round(c->gate_ba, 24u, (uint32_t)s->n_sigma_q24);
    /* calib_us, rest_min_us, max_reject_us = ms·1000; then the reciprocals of acc_tau (acc_order
     * = 2: two stages of acc_tau/2, µs: exact, acc_tau_ms·1000 is even), heading_tau, mag_tau,
     * bias_tau */
    for (i = 0; i < 7u; i++) {
        /* (ms·1000/2 = ms·500: acc_tau_ms <= 60000, no wrap) */
        uint32_t us = *DQ_CMEMBER(uint32_t, s, DQ_MS_OFF[i]) * ((i == 3u && s->acc_order == 2u) ? 500u : 1000u);
        if (i < 3u) {
            *DQ_MEMBER(uint32_t, c, DQ_US_OFF[i]) = us;
        } else {
            recip_tau(us, DQ_MEMBER(uint32_t, c, DQ_US_OFF[i]), (uint8_t *)c + DQ_SH_OFF[i - 3u]);
        }
    }
}

/* per-dt coefficients (recomputed only when dt changes; round 6: without 64-bit variable
 * shifts, the same values) */
static void set_dt(dipahrs_state_t *st, uint32_t dt_us)
{
    static const uint16_t alpha_off[4] = {
        (uint16_t)offsetof(dipahrs_state_t, alpha_acc), (uint16_t)offsetof(dipahrs_state_t, alpha_psi),
        (uint16_t)offsetof(dipahrs_state_t, beta_mag), (uint16_t)offsetof(dipahrs_state_t, a_bias)};
    static const uint16_t dt_off[3] = {
        (uint16_t)offsetof(dipahrs_state_t, lag_dt_q30), (uint16_t)offsetof(dipahrs_state_t, s_t_q30),
        (uint16_t)offsetof(dipahrs_state_t, s_h_q30)};
    static const uint8_t set_off[3] = {
        (uint8_t)offsetof(dipahrs_settings_t, mag_lag_q24), (uint8_t)offsetof(dipahrs_settings_t, sigma_tilt_q24),
        (uint8_t)offsetof(dipahrs_settings_t, sigma_heading_q24)};
    const dipahrs_settings_t *s = &st->settings;
    const dipahrs_config_t *c = &st->cfg;
    uint64_t p;
    unsigned i;
    st->dt_us = dt_us;
    /* floor((dt·K + 2^19) / 2^20), floor((dt·K + 2^20) / 2^21): < 2^31 for dt_us <= 10^6 */
    st->dt_q30 = dq_mul_s32_s32_shr((int32_t)dt_us, DQ_US_TO_Q30_Q20, 20u);
    st->half_dt_q30 = dq_mul_s32_s32_shr((int32_t)dt_us, DQ_US_TO_Q30_Q20, 21u);
    for (i = 0; i < 4u; i++) {
        *DQ_MEMBER(int32_t, st, alpha_off[i]) =
            alpha_q30(dt_us, *DQ_CMEMBER(uint32_t, c, DQ_US_OFF[3u + i]), ((const uint8_t *)c)[DQ_SH_OFF[i]]);
    }
    /* lag_dt, s_t, s_h = (mag_lag, sigma_tilt, sigma_heading)·dt (Q24 · Q30 → Q30, rounded as
     * dq_mul_s32_s32_shr; round 7, engineer E: one loop over member offsets, the same values) */
    for (i = 0; i < 3u; i++) {
        *DQ_MEMBER(int32_t, st, dt_off[i]) =
            dq_mul_s32_s32_shr(*DQ_CMEMBER(int32_t, s, set_off[i]), st->dt_q30, 24u);
    }
    /* ε₁ = (½·eps_rel·σ_t·dt)² as a 16-bit mantissa and exponent */
    p = (uint64_t)(uint32_t)s->lik_eps_rel_q24 * (uint32_t)st->s_t_q30;   /* ½·eps_rel·s_t · 2^55 */
    if (p == 0u) {
        st->eps_m = 0u;
        st->eps_x = 0;
    } else {
        uint32_t ph = (uint32_t)(p >> 32), pl = (uint32_t)p, m, m2;
        unsigned nb = dq_bitlen64(ph, pl);
        int x, x2;
        /* m = floor(p / 2^(nb−16)) or p·2^(16−nb): p's top 16 bits, from the two words */
        if (nb <= 16u) m = pl << (16u - nb);
        else if (nb < 48u) m = (ph << (48u - nb)) | (pl >> (nb - 16u));
        else m = ph >> (nb - 48u);
        x = (int)nb - 16 - 55;
        m2 = dq_mul_u16((uint16_t)m, (uint16_t)m);
        x2 = 2 * x;
        if (m2 >= 0x80000000u) { m2 >>= 16; x2 += 16; } else { m2 >>= 15; x2 += 15; }
        st->eps_m = (uint16_t)m2;
        st->eps_x = (int16_t)x2;
    }
}

/* ------------------------------------------------------------------ the steps */

/* qq = q + q ⊗ r / 2^30 (Q30; engineer D, round 3) from 16×16 products: q_i = 2^16·a_i + e_i
 * with a_i = round(q_i / 2^16) (Q14, |a| <= 2^14 + 1 for |q_i| <= 2^30 + 2^15) and e_i in
 * [−2^15, 2^15) (q's low word, signed), r_j = rh_j·2^14 + rl_j (rh = floor(r / 2^14), rl in
 * [0, 2^14)): an exact split of both. q ⊗ r / 2^30 = a ⊗ rh + a ⊗ rl / 2^14 + e ⊗ rh / 2^16
 * + e ⊗ rl / 2^30; per output k the three 16×16 sums A_k = Σ ±a·rh, B_k = Σ ±a·rl,
 * C_k = Σ ±e·rh (the quaternion product's signs) and qq_k = q_k + A_k + floor((C_k + 2^15) /
 * 2^16) + floor((B_k + 2^13) / 2^14): each rounded to nearest; the dropped e ⊗ rl / 2^30 is
 * below 2^-1 LSB per term (|e·rl| < 2^29), of e's sign. Error <= 3 LSB (Q30) per component,
 * no bias. For |r_j| < 2^24 and Σ|a_i| <= 2^15 (a near-unit q): |A|, |C| < 2^27, |B| < 2^29.
 * (16-bit q alone, without C, errs by (e ⊗ r) / 2^30, up to 2^-15·|r|, correlated from step
 * to step while q turns slowly: a rate-scale error of ~1e-5, measured; dropped.) */
#if DQ_IN_ASM
/* firmware/core/src/msp430/in_msp430.S: the same values as the C below */
void dq__msp430_quat_add_mul14(const int32_t q[4], const int32_t r[4], int32_t qq[4]);
#define quat_add_mul14 dq__msp430_quat_add_mul14
#else
static void quat_add_mul14(const int32_t q[4], const int32_t r[4], int32_t qq[4])
{
    /* the quaternion product's signs (dq_quat_mul's: bit i set: term i, q_i·r_(i^k), subtracted) */
    static const uint8_t neg[4] = {0x0Eu, 0x08u, 0x02u, 0x04u};
    int16_t a[4], e[4], rh[4], rl[4];
    unsigned i, k;
    for (i = 0; i < 4u; i++) {
        a[i] = (int16_t)dq_rshr32(q[i], 16u);
        e[i] = (int16_t)((int32_t)(((uint32_t)q[i] & 0xFFFFu) ^ 0x8000u) - 32768);   /* q − 2^16·a */
        rh[i] = (int16_t)dq_asr32(r[i], 14u);
        rl[i] = (int16_t)((uint16_t)r[i] & 0x3FFFu);
    }
    for (k = 0; k < 4u; k++) {
        int32_t A = 0, B = 0, C = 0;
        for (i = 0; i < 4u; i++) {
            int32_t pa = dq_mul_s16(a[i], rh[i ^ k]), pb = dq_mul_s16(a[i], rl[i ^ k]);
            int32_t pc = dq_mul_s16(e[i], rh[i ^ k]);
            if (((neg[k] >> i) & 1u) != 0u) { A -= pa; B -= pb; C -= pc; } else { A += pa; B += pb; C += pc; }
        }
        qq[k] = q[k] + A + dq_rshr32(C, 16u) + dq_asr32(B + 8192, 14u);
    }
}
#endif

/* q⁻ = normalise(q ⊗ p), p = (1 − |h|²/2, h·(1 − |h|²/6)), h = ½ω·dt (Eq. 13–14), h in Q28,
 * |h_i| saturated at 1.6 rad.
 * Small angles (all |h_i| < 2^22, 1/64 rad; engineer D, round 3): q ⊗ p = q + q ⊗ (p − 1) with
 * p − 1 = (−δ, v), δ = |h|²/2 and v = 4h − c (Q30) from the 16-bit a_i = round(h_i / 2^8) (Q20):
 * hh = Σ a_i² (Q40, < 3·2^28), δ = round(hh / 2^11), c_i = round(a_i·k / 2^16) with
 * k = round(round(hh / 2^16)·21845 / 2^15) (≈ (2/3)·hh / 2^16, so c = 4h·|h|²/6 in Q30); then
 * quat_add_mul14 (16×16 products against Q14 q, rounded to nearest). h itself, the rotation
 * increment, stays the exact Q28 product (its rounding is the systematic part of the error):
 * only second- and third-order terms (δ to ~2^-13 of itself, c) and q's factor in the product
 * are 16-bit. Larger angles: p in Q28 from Q30 products and the quaternion product of Q30
 * values (dq_quat_mul), as before.
 * The shifted products are Q30 products of pre-scaled operands where these fit (the same
 * values: floor((a·2^j·b + 2^29) / 2^30) = floor((a·b + 2^(29−j)) / 2^(30−j))): the MSP430's
 * general-shift product costs variable-shift helper calls, the Q30 one constant shifts.
 * Normalisation of the near-unit results: one Newton step of
 * 1/|q|, q ← q − q·g/2 (dq_mul_s32_s32_q31) with g = |q|² − 1 (Q30, dq_dot3_q30 + one product),
 * when |g| < 2^-16 (always, for a unit q and |p| = 1 − O(h⁴)): the step's relative error is
 * <= 3g²/8 < 2^-33, below the Q30 LSB; none when |g| <= 16 LSB; otherwise the full
 * dq_quat_normalize. */
/* g = |q|² − 1 in Q30 for propagate's near-unit normalisation: dq_dot3_q30 of q's vector
 * part plus the Q30 square of q_0 (each rounded as those), minus 2^30 (engineer D2, round 4:
 * on the MSP430 one assembly routine, the same values modulo 2^32; for a near-unit q the sum
 * fits int32) */
#if DQ_IN_ASM
int32_t dq__msp430_norm_g(const int32_t q[4]);
#define norm_g(q) dq__msp430_norm_g(q)
#else
static int32_t norm_g(const int32_t q[4])
{
    return dq_dot3_q30(q + 1, q + 1) + dq_mul_s32_s32_q30(q[0], q[0]) - DQ_ONE_Q30;
}
#endif

static void propagate(const int32_t q[4], const int32_t gyr_q23[3], int32_t half_dt_q30, int32_t out[4])
{
    const int32_t hmax = 429496730;       /* 1.6 rad in Q28 */
    const int32_t hsmall = (int32_t)1 << 22;
    int32_t h[3], p[4], qq[4], hh, s, g;
    unsigned i;
    bool small_dt = half_dt_q30 < ((int32_t)1 << 26);     /* half_dt·2^5 fits */
    bool small = true;
    for (i = 0; i < 3u; i++) {
        int32_t v = small_dt ? dq_mul_s32_s32_q30(gyr_q23[i], half_dt_q30 * 32)
                             : dq_mul_s32_s32_shr(gyr_q23[i], half_dt_q30, 25u);   /* Q28 rad */
        uint32_t m = dq_abs32(v);
        if (m >= (uint32_t)hsmall) {
            small = false;
            if (dq__ltu32((uint32_t)hmax, m)) v = (v < 0) ? -hmax : hmax;
        }
        h[i] = v;
    }
    if (small) {
        int16_t a[3], k;
        int32_t h40 = 0;
        for (i = 0; i < 3u; i++) {
            a[i] = (int16_t)dq_rshr32(h[i], 8u);                /* |a| <= 2^14 */
            h40 = dq__add32s(h40, dq_mul_s16(a[i], a[i]));
        }
        k = dq_mul_s16_q15((int16_t)dq_rshr32(h40, 16u), 21845);
        p[0] = -dq_rshr32(h40, 11u);
        for (i = 0; i < 3u; i++) p[i + 1u] = dq__sub32s(h[i] * 4, dq_rshr32(dq_mul_s16(a[i], k), 16u));
        quat_add_mul14(q, p, qq);
    } else {
        /* |2h_i| <= 2^29.7 and |4h_i| <= 2^30.7 fit int32: h²/2^28 = (2h)²/2^30, h·s/2^28 = (4h)·s/2^30 */
        hh = 0;
        for (i = 0; i < 3u; i++) hh = dq__add32s(hh, dq_mul_s32_s32_q30(h[i] * 2, h[i] * 2));   /* Q28, <= 7.68 */
        s = dq__sub32s((int32_t)1 << 28, dq_mul_s32_s32_q30(hh, 178956971));     /* 1 − hh/6 */
        /* p_0 = 2^28 − ceil(hh/2) (= − floor(hh/2) − [hh odd]; hh + 1 fits), p_i = (4h)·s/2^30;
         * |h| < 1/4 (hh < 2^24): p·4 (Q30) fits, and q ⊗ p is a near-unit Q30 quaternion (round 7,
         * engineer E: one loop, the same values) */
        for (i = 0; i < 4u; i++) {
            int32_t v = (i == 0u) ? dq__sub32s((int32_t)1 << 28, dq_asr32(dq__add32s(hh, 1), 1u)) : dq_mul_s32_s32_q30(h[i - 1u] * 4, s);
            p[i] = (hh < ((int32_t)1 << 24)) ? v * 4 : v;
        }
        dq_quat_mul(q, p, qq);                          /* hh >= 2^24: Q28 · Q30 → |qq| ≈ 1/4 */
        if (hh >= ((int32_t)1 << 24)) {
            dq_quat_normalize(qq, out);
            return;
        }
    }
    g = norm_g(qq);
    if (dq__ltu32((uint32_t)dq__add32s(g, 16), 33u)) {                /* −16 <= g <= 16 (round 7: one unsigned compare) */
        /* |q|² within 16 LSB (1.5e-8) of 1: already unit at Q30 resolution; the drift this
         * leaves is bounded (larger g is corrected) and the particle filter normalises q⁺ */
        for (i = 0; i < 4u; i++) out[i] = qq[i];
    } else if (dq__ltu32((uint32_t)dq__add32s(g, 16383), 32767u)) {  /* −16384 < g < 16384 */
        for (i = 0; i < 4u; i++) out[i] = dq__sub32s(qq[i], dq_mul_s32_s32_q31(qq[i], g));
    } else {
        dq_quat_normalize(qq, out);
    }
}

/* a − b and a + b saturated to int32 (the values of dq_sat32((int64_t)a ∓ b)): the result
 * modulo 2^32 overflowed iff the operands' signs (b's negated for −) agree and the result's
 * sign is not a's */
static int32_t add_sat32(int32_t a, int32_t b, bool sub)
{
    /* (round 7, engineer E: as one add with carry, a − b = a + ~b + 1; the overflow bit is
     * ((a ^ r) & (b' ^ r))'s sign, the saturated value 2^31 − 1 + [a < 0]: the same values) */
    uint32_t ua = (uint32_t)a, ub = sub ? ~(uint32_t)b : (uint32_t)b;
    uint32_t r = (uint32_t)(sub ? dq__sub32s(a, b) : dq__add32s(a, b));      /* = ua + ub + [sub] mod 2^32 */
    if ((((ua ^ r) & (ub ^ r)) >> 31) != 0u) r = 0x7FFFFFFFu + (ua >> 31);
    return dq_u2s32(r);
}

/* out = a × b by Q30 products (a Q30, b any Q), each difference saturated to int32 (within
 * int32 it is the plain difference: round 4 dropped the 'wide' switch, the same values; one
 * loop, smaller code) */
static void cross_q30(const int32_t a[3], const int32_t b[3], int32_t out[3])
{
    static const uint8_t nx[4] = {1u, 2u, 0u, 1u};
    unsigned k;
    for (k = 0; k < 3u; k++) {
        unsigned i = nx[k], j = nx[k + 1u];
        out[k] = add_sat32(dq_mul_s32_s32_q30(a[i], b[j]), dq_mul_s32_s32_q30(a[j], b[i]), true);
    }
}

/* The small-φ magnetometer lag step in 16×16 products (engineer D2, round 4), value-changing
 * against the Q30 path below (see docs/FIXED_POINT.md, "engineer D2, round 4"). lag_dt = 0:
 * true, m unchanged; |lag_dt| >= 2^25: false (the Q30 path runs); nlag = −lag_dt:
 *   f_i = floor((ω_i·(−lag_dt) + 2^36) / 2^37): φ = −ω·lag·dt in Q16 (rad), rounded to nearest
 *     (half up) once from the exact 64-bit product (ω Q23, lag_dt Q30); |f_i| <= 32766 required
 *     (|φ| < 0.5 rad), else the function returns false and leaves mag alone;
 *   v = 2^16·h + e, h = floor((v + 2^15) / 2^16), e in [−2^15, 2^15) (the exact split of each
 *     Q16 component, v = m then v = s; |v| <= 2^29 + 2^14 so |h| <= 2^13 + 1);
 *   (f × v)_k / 2^16 = A_k + C_k / 2^16 with A_k = f_i·h_j − f_j·h_i, C_k = f_i·e_j − f_j·e_i
 *     ((k, i, j) cyclic; |C| <= 2·32766·2^15 < 2^31 − 2^17, |A| < 2^29 + 2^16);
 *   s_k = A_k + floor((C_k + 2^15) / 2^16) (s = φ × m, Q16, rounded to nearest once),
 *   t_k = floor((A'_k + floor((C'_k + 2^16) / 2^16)) / 2) from s's split: ½(φ × s), rounded to
 *     nearest (half up) once (floor((floor(x) + c) / 2) = floor((x + c) / 2) for integer c);
 *   m_k ← clamp(m_k + s_k + t_k, ±VEC_LIMIT) (|m| + |s| + |t| < 2^31: no int32 overflow).
 * Error against the exact φ: |Δφ| <= 2^-17 rad (7.6e-6, unbiased), and <= 1/2 LSB (Q16) per
 * rounded sum. */
#if DQ_IN_ASM
/* firmware/core/src/msp430/in_msp430.S: the same values as the C below; returns 0 when done */
int dq__msp430_lag16(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30);
#define lag16(mag, gyr, lag) (dq__msp430_lag16((mag), (gyr), (lag)) == 0)
#else
static void split16(const int32_t v[3], int16_t h[3], int16_t e[3])
{
    unsigned i;
    for (i = 0; i < 3u; i++) {
        h[i] = (int16_t)dq_rshr32(v[i], 16u);
        e[i] = (int16_t)((int32_t)(((uint32_t)v[i] & 0xFFFFu) ^ 0x8000u) - 32768);   /* v − 2^16·h */
    }
}

/* (f × v)_k's A_k + floor((C_k + rnd) / 2^16) (see above) */
static int32_t cross16_k(const int16_t f[3], const int16_t h[3], const int16_t e[3], unsigned k, int32_t rnd)
{
    unsigned i = (k + 1u) % 3u, j = (k + 2u) % 3u;
    int32_t c = dq_mul_s16(f[i], e[j]) - dq_mul_s16(f[j], e[i]);
    return dq_mul_s16(f[i], h[j]) - dq_mul_s16(f[j], h[i]) + dq_asr32(c + rnd, 16u);
}

static bool lag16(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30)
{
    int16_t f[3], h[3], e[3];
    int32_t s[3], nlag_dt_q30 = -lag_dt_q30;
    unsigned k;
    if (lag_dt_q30 == 0) return true;                                 /* no lag: m as it is */
    if (lag_dt_q30 <= -((int32_t)1 << 25) || lag_dt_q30 >= ((int32_t)1 << 25)) return false;
    for (k = 0; k < 3u; k++) {
        uint64_t u = (uint64_t)((int64_t)gyr_q23[k] * nlag_dt_q30) + ((uint64_t)1 << 36);
        int32_t v = dq_asr32(dq_u2s32((uint32_t)(u >> 32)), 5u);     /* |ω·lag| < 2^55 */
        if (v < -32766 || v > 32766) return false;
        f[k] = (int16_t)v;
    }
    split16(mag, h, e);
    for (k = 0; k < 3u; k++) s[k] = cross16_k(f, h, e, k, (int32_t)1 << 15);
    split16(s, h, e);
    for (k = 0; k < 3u; k++) {
        int32_t v = mag[k] + s[k] + dq_asr32(cross16_k(f, h, e, k, (int32_t)1 << 16), 1u);
        mag[k] = (v > VEC_LIMIT) ? VEC_LIMIT : ((v < -VEC_LIMIT) ? -VEC_LIMIT : v);
    }
    return true;
}
#endif

/* m ← m + s + ½ φ × s, s = φ × m, φ = −ω·lag·dt, saturated to ±VEC_LIMIT. |lag_dt| < 2^25
 * and |φ| < 0.5 rad (always, at the rates and lags of the sensors): lag16's 16-bit products
 * (engineer D2, round 4). Otherwise (compensate_q30) (the Q30 path, as before round 4): φ in rad Q30, the
 * shift-23 product (saturated at ±2 rad; before round 4 also computed as the Q30 product of 2ω
 * and lag_dt·2^6 when |lag_dt| < 2^25, the same value), s and t saturated to int32, the sum
 * clamped. */
static void compensate_q30(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30)
{
    int32_t phi[3], s[3], t[3];
    unsigned i;
    for (i = 0; i < 3u; i++) phi[i] = add_sat32(0, dq_mul_s32_s32_shr(gyr_q23[i], lag_dt_q30, 23u), true);
    cross_q30(phi, mag, s);
    cross_q30(phi, s, t);
    for (i = 0; i < 3u; i++) {
        /* = clamp(mag + s + t/2) of the int64 sum: a saturated partial sum is beyond ±VEC_LIMIT
         * with the true one (|mag| <= VEC_LIMIT) */
        int32_t v = add_sat32(mag[i], add_sat32(s[i], dq_rshr32(t[i], 1u), false), false);
        mag[i] = dq__lts32(VEC_LIMIT, v) ? VEC_LIMIT : (dq__lts32(v, -VEC_LIMIT) ? -VEC_LIMIT : v);
    }
}

/* (the tests of lag_dt in lag16, the Q30 path a function of its own: the common path is short) */
static void compensate_mag_lag(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30)
{
    if (!lag16(mag, gyr_q23, lag_dt_q30)) compensate_q30(mag, gyr_q23, lag_dt_q30);
}

#if !DQ_IN_ASM
/* a − b saturated to int32 (the value of dq_sat32((int64_t)a − b)): the difference modulo 2^32
 * overflowed iff a and b differ in sign and the result's sign is not a's (sign tests only). */
DQ_FORCE_INLINE int32_t sub_sat(int32_t a, int32_t b)
{
    int32_t r = dq_u2s32((uint32_t)a - (uint32_t)b);
    if ((a < 0) != (b < 0) && (r < 0) != (a < 0)) return (a < 0) ? INT32_MIN : INT32_MAX;
    return r;
}

/* state ← state + (x − state)·alpha with the state carried as hi + lo/2^30 (lo in [0, 2^30)):
 * the product is exact, so slow low-passes have no rounding dead band (a Q16 state with
 * alpha = dt/τ ≈ 1e-3 would ignore differences below 0.5/alpha LSB).
 * t = lo + d·alpha in 32-bit halves: d·alpha = P_h·2^32 + P_l (|d·alpha| <= 2^61, so
 * |P_h| < 2^29), L = P_l + lo with its carry into H = P_h + carry; floor(t / 2^30) =
 * 4H + (L >> 30) and t mod 2^30 = L mod 2^30: the values of the int64 form. */
#endif

#if DQ_IN_ASM
/* firmware/core/src/msp430/in_msp430.S (engineer D, round 3): the same values as the C below,
 * the three elements in one call (~1,050 → ~330 cycles per vector) */
void dq__msp430_lowpass3(int32_t hi[3], int32_t lo[3], const int32_t x[3], const int32_t *alpha);

/* (a macro: alpha is always a state member, passed by address without a wrapper) */
#define lowpass(hi, lo, x, alpha) dq__msp430_lowpass3((hi), (lo), (x), &(alpha))
#else
static void lowpass(int32_t hi[3], int32_t lo[3], const int32_t x[3], int32_t alpha)
{
    unsigned i;
    for (i = 0; i < 3u; i++) {
        uint64_t u = (uint64_t)dq_mul_s32_s32_s64(sub_sat(x[i], hi[i]), alpha);
        uint32_t pl = (uint32_t)u, l = pl + (uint32_t)lo[i];
        int32_t h = dq_u2s32((uint32_t)(u >> 32)) + ((l < pl) ? 1 : 0);
        hi[i] = dq_sat32((int64_t)hi[i] + (int64_t)h * 4 + (int64_t)(l >> 30));
        lo[i] = (int32_t)(l & 0x3FFFFFFFu);
    }
}
#endif

static void track_bias(dipahrs_state_t *st, const int32_t gyr_q23[3], int32_t acc_norm_q16, uint32_t dt_us)
{
    /* rest test: every |d_i| < rest_gyr (d = ω − b), d² = Σ floor(((128·d_i)² + 2^29) / 2^30) <
     * rest_gyr² (Q30) and the acceleration norm within rest_acc of g. Round 4 (engineer B2): the
     * Q30 products of 128·d as 16×16 products, the same values: |d| = a < rest_gyr_q23 <= 2^23
     * (settings' bound), a = h·2^16 + l (h < 2^7), floor((128²a² + 2^29) / 2^30) =
     * floor((a² + 2^15) / 2^16) = h²·2^16 + 2·h·l + floor((l² + 2^15) / 2^16) (the first two
     * are multiples of 2^16 in a²; l² + 2^15 < 2^32), each term < 2^30, the sum < 2^32. The
     * first |d_i| >= rest_gyr ends the test (no products). */
    const dipahrs_config_t *c = &st->cfg;
    unsigned i;
    uint32_t d2 = 0;
    if (c->inv_tau_bias == 0u) return;
#if DQ_DET_ASM
    /* the same test and sum in assembly (msp430/det_msp430.S): all ones = some |d_i| >= rest_gyr */
    (void)i;
    d2 = dq__msp430_rest_d2(gyr_q23, st->bias_q23, (uint32_t)c->rest_gyr_q23);
    if (d2 == UINT32_MAX) {
        st->rest_us = 0;
        return;
    }
#else
    for (i = 0; i < 3u; i++) {
        uint32_t a = dq_abs32(gyr_q23[i] - st->bias_q23[i]);   /* |·| < 2^30 */
        uint16_t h = (uint16_t)(a >> 16), l = (uint16_t)a;
        if (a >= (uint32_t)c->rest_gyr_q23) {
            st->rest_us = 0;
            return;
        }
        d2 += (dq_mul_u16(l, l) + 0x8000u) >> 16;
        if (h != 0u) d2 += 2u * dq_mul_u16(h, l) + ((uint32_t)dq_mul_u16(h, h) << 16);
    }
#endif
    /* (round 7, engineer E: the compares as ltu32 / lts32, the same truth values) */
    if (!(dq__ltu32(d2, c->rest_gyr2_q30) && !dq__lts32(acc_norm_q16, c->rest_lo_q16) && !dq__lts32(c->rest_hi_q16, acc_norm_q16))) {
        st->rest_us = 0;
        return;
    }
    {
        uint32_t r = (uint32_t)dq__add32s(dq_u2s32(st->rest_us), dq_u2s32(dt_us));   /* saturated: wrapped iff r < dt */
        st->rest_us = dq__ltu32(r, dt_us) ? UINT32_MAX : r;
    }
    if (!dq__ltu32(st->rest_us, c->rest_min_us)) {
        lowpass(st->bias_q23, st->bias_lo, gyr_q23, st->a_bias);  /* b ← b + (ω − b)·dt/τ */
    }
}

/* d[0..3] = s[0..3] (one out-of-line copy for the quaternion copies off the correction path) */
static void quat_copy(int32_t d[4], const int32_t s[4])
{
    unsigned i;
    for (i = 0; i < 4u; i++) d[i] = s[i];
}

/* The output of a sample without correction (restart, the calibration phase, gyro-only dead
 * reckoning): q, the flags given (DIPAHRS_OUT_QUASISTATIC / DIPAHRS_OUT_CALIBRATING), nothing
 * fired, k = 1, the deviations and dpsi 0. (Round 7, engineer E: its three callers passed the
 * same six constants; one three-argument function, the same fields.) */
static void set_out(dipahrs_state_t *st, const int32_t q[4], uint8_t flags)
{
    dipahrs_output_t *o = &st->out;
    quat_copy(o->q, q);
    o->flags = flags;
    o->fired = DIPAHRS_FIRED_NONE;
    o->k_q30 = DQ_ONE_Q30;
    o->norm_dev_q16 = 0;
    o->dip_dev_ba = 0;
    o->dpsi_ba = 0;
}

/* One rest-calibration sample (update_one's calibration phase; round 7, engineer E: a function of
 * its own, and the end test t_cal·2 + dt >= calib·2 in 32-bit words instead of 64-bit sums, the
 * same truth value: t >= c, or else d = c − t > 0 and 2d <= dt, i.e. d <= floor(dt / 2)). */
static void calib_step(dipahrs_state_t *st, const int32_t gyr_raw[3], const int32_t acc[3],
                       const int32_t mag[3], uint32_t dt_us)
{
    int32_t q[4], unit[3], an;
    uint32_t t, c, d;
    an = dq_vec3_unit(acc, unit);                       /* calibration: exact norm and direction */
    calib_accumulate(st, gyr_raw, acc, mag, unit, an, dt_us);
    calib_output(st->sum_acc, st->sum_mag, q);
    t = st->t_cal_us;
    c = st->cfg.calib_us;
    d = (uint32_t)dq__sub32s(dq_u2s32(c), dq_u2s32(t));      /* c − t mod 2^32 */
    if (!dq__ltu32(t, c) || !dq__ltu32(dt_us >> 1, d)) {        /* t_cal >= calib − dt/2, in integers */
        calib_finish(st);
        quat_copy(q, st->q);
    }
    set_out(st, q, (uint8_t)((detect_quasistatic(&st->cfg, an) ? DIPAHRS_OUT_QUASISTATIC : 0u) | DIPAHRS_OUT_CALIBRATING));
}

static void update_one(dipahrs_state_t *st, const dipahrs_raw_t *raw, uint32_t dt_us)
{
    const dipahrs_settings_t *s = &st->settings;
    int32_t gyr_raw[3], acc[3], mag[3], gyr[3], q_prior[4], a_w[3], up_e[3];
    int32_t q_tilt[4], m_w[3], q_meas[4], up_s[3], an, dpsi_inst, dpsi, k, shrink;
    int32_t *const q_post = st->q;                      /* pf_update writes the state directly (it
                                                         * does not read st->q): no final copy */
    int16_t r16[9];
    detect_result_t det;
    bool quasi;
    unsigned i;

    calib_apply(&st->cal[DIPAHRS_SENSOR_GYR], raw->gyr, gyr_raw);
    calib_apply(&st->cal[DIPAHRS_SENSOR_ACC], raw->acc, acc);
    calib_apply(&st->cal[DIPAHRS_SENSOR_MAG], raw->mag, mag);
    if (dt_us != st->dt_us) set_dt(st, dt_us);
    if (st->phase == PHASE_CALIBRATING) {
        calib_step(st, gyr_raw, acc, mag, dt_us);
        return;
    }

    an = dq_vec3_norm16(acc, NULL);                     /* the norm only: quasistatic, rest tests */
    track_bias(st, gyr_raw, an, dt_us);
    /* |gyr_raw|, |bias| <= VEC_LIMIT (the bias is a low-pass of calibrated samples): exact */
    for (i = 0; i < 3u; i++) gyr[i] = dq__sub32s(gyr_raw[i], st->bias_q23[i]);
    compensate_mag_lag(mag, gyr, st->lag_dt_q30);
    propagate(st->q, gyr, st->half_dt_q30, q_prior);
    quasi = detect_quasistatic(&st->cfg, an);

    if (!s->correct) {                                  /* gyro-only dead reckoning */
        quat_copy(st->q, q_prior);
        set_out(st, q_prior, (uint8_t)(quasi ? DIPAHRS_OUT_QUASISTATIC : 0u));
        return;
    }

    /* earth-frame low-pass of the specific force (§8 change 1) */
    /* R(q⁻) as a Q14 matrix, a_w = R·acc by 16-bit products (engineer B, round 3) */
    dq_rotmat14(q_prior, r16);
    dq_rot16(r16, 14u, acc, a_w);
    if (s->acc_order == 2u) {
        lowpass(st->acc_e1_q16, st->acc_e1_lo, a_w, st->alpha_acc);
        lowpass(st->acc_e_q16, st->acc_e_lo, st->acc_e1_q16, st->alpha_acc);
    } else {
        lowpass(st->acc_e_q16, st->acc_e_lo, a_w, st->alpha_acc);
    }

    /* 'up' in the earth frame (tilt; direction only, |up_e| = 1 within 2e-4); 'down' for the
     * dip is −e_z of the tilt-corrected frame */
    if (!((s->tilt_lowpass || quasi) && dq_vec3_dir(s->tilt_lowpass ? st->acc_e_q16 : a_w, up_e) != 0)) {
        up_e[0] = 0; up_e[1] = 0; up_e[2] = DQ_ONE_Q30;   /* not used, or a zero vector: e_z */
    }
    /* R(q⁻)ᵀ·e_z for the particle filter (Q30; pf_update's Q15 rounding gives 2·r16 back) */
    for (i = 0; i < 3u; i++) up_s[i] = (int32_t)r16[6u + i] * 65536;

    {
        int16_t th[3];                                  /* the 16-bit T (unused here) */
        (void)measure_tilt(q_prior, up_e, q_tilt, th);
    }
    dq_rotmat14(q_tilt, r16);
    dq_rot16(r16, 14u, mag, m_w);                           /* field, tilt-corrected earth frame */
    dpsi_inst = measure_heading_ba(m_w);
    st->dpsi_lp_ba = dq__add32s(st->dpsi_lp_ba, dq_mul_s32_s32_q30(dq__sub32s(dpsi_inst, st->dpsi_lp_ba), st->alpha_psi));

    det = detect_distortion(st, m_w, dt_us);
    k = distortion_weight_q30(det.fired, det.ratio_n);

    if (st->cfg.inv_tau_mag != 0u) {
        /* mag_hold: while a distortion is flagged the low-pass is frozen and the field gives
         * no heading correction (heading by gyroscope dead reckoning); a held target that
         * lp_follow rotates with the estimate would push a constant correction every sample. */
        if (s->mag_hold && det.fired != DIPAHRS_FIRED_NONE) {
            dpsi = 0;
        } else {
            lowpass(st->mag_e_q16, st->mag_e_lo, m_w, st->beta_mag);
            dpsi = measure_heading_ba(st->mag_e_q16);
        }
    } else {
        dpsi = dpsi_inst;
    }
    measure_quat(st, q_prior, q_tilt, dpsi, k, q_meas);

    shrink = DQ_ONE_Q30;
    if (det.fired != DIPAHRS_FIRED_NONE) {
        int32_t kmin = s->k_min_q24 * 64;
        shrink = dq__lts32(kmin, k) ? k : kmin;
    }
    pf_update(st, q_prior, q_meas, up_s, shrink, q_post);
    if (s->lp_follow) {
        /* earth-frame correction c = q⁺ ⊗ q⁻*: rotate the low-pass states with it. |q⁺ − q⁻|
         * < 2^-8 (every BROAD sample): E = R(c) − I from 16-bit products (dq_lpc16) and
         * v ← v + E·v (dq_rot16); larger steps take the Q30 product and matrix. */
        int16_t e[9];
        unsigned ctl = dq_lpc16(q_post, q_prior, e);
        if (ctl == 0xFFFFu) {
            int32_t cq[4], r[9];
            dq_quat_mul_conj(q_post, q_prior, cq);
            dq_rotmat(cq, r);
            dq_rotate(r, st->acc_e_q16, st->acc_e_q16);
            dq_rotate(r, st->acc_e1_q16, st->acc_e1_q16);   /* zero (and stays so) unless acc_order = 2 */
            dq_rotate(r, st->mag_e_q16, st->mag_e_q16);
        } else if (ctl != 0u) {
            dq_rot16(e, ctl, st->acc_e_q16, st->acc_e_q16);
            if (s->acc_order == 2u) dq_rot16(e, ctl, st->acc_e1_q16, st->acc_e1_q16);
            dq_rot16(e, ctl, st->mag_e_q16, st->mag_e_q16);
        }
    }
    {
        /* set_out's writes in place (no ten-argument call; round 4, engineer B2): the same fields */
        dipahrs_output_t *o = &st->out;
        for (i = 0; i < 4u; i++) o->q[i] = q_post[i];
        o->flags = (uint8_t)((det.fired != DIPAHRS_FIRED_NONE ? DIPAHRS_OUT_DISTORTED : 0u)
                             | (quasi ? DIPAHRS_OUT_QUASISTATIC : 0u));
        o->fired = det.fired;
        o->k_q30 = k;
        o->norm_dev_q16 = det.norm_dev_q16;
        o->dip_dev_ba = det.dip_dev_ba;
        o->dpsi_ba = dpsi;
    }
}

/* ------------------------------------------------------------------ API */

DQ_COLD static void restart(dipahrs_state_t *st)
{
    unsigned i;
    unsigned char *z = (unsigned char *)st;
    calib_reset(st);
    for (i = 0; i < 3u; i++) {
        st->bias_q23[i] = 0;
        st->bias_lo[i] = 0;
    }
    /* acc_e_q16, mag_e_q16, acc_e_lo, mag_e_lo, acc_e1_q16, acc_e1_lo (adjacent members; round 6:
     * one byte loop, the same zeros) */
    for (i = (unsigned)offsetof(dipahrs_state_t, acc_e_q16);
         i < (unsigned)(offsetof(dipahrs_state_t, acc_e1_lo) + sizeof st->acc_e1_lo); i++) {
        z[i] = 0u;
    }
    for (i = 0; i < (unsigned)DIPAHRS_MAX_PARTICLES; i++) st->lanes[i] = 1u;
    dq_seed_lanes(st->lanes, st->settings.seed, st->settings.particles);
    st->dt_us = 0u;       /* force the dt cache */
    set_out(st, st->q, (uint8_t)DIPAHRS_OUT_CALIBRATING);
}

DQ_COLD dipahrs_result_t dipahrs_init(dipahrs_state_t *st)
{
    unsigned i;
    if (st == NULL) return DIPAHRS_ERROR_NULL;
    st->magic = DIPAHRS_MAGIC;
    st->settings = dipahrs_default_settings;
    derive(&st->cfg, &st->settings);
    for (i = 0; i < 3u; i++) calib_identity(&st->cal[i], SENSOR_Q[i]);
    restart(st);
    return DIPAHRS_OK;
}

DQ_COLD dipahrs_result_t dipahrs_set_settings(dipahrs_state_t *st, const dipahrs_settings_t *s,
                                              dipahrs_field_t *bad_field)
{
    dipahrs_result_t r;
    if (bad_field) *bad_field = DIPAHRS_FIELD_NONE;
    if (st == NULL || s == NULL) return DIPAHRS_ERROR_NULL;
    if (st->magic != DIPAHRS_MAGIC) return DIPAHRS_ERROR_STATE;
    r = (dipahrs_result_t)dipahrs_validate_settings_(s, bad_field);
    if (r != DIPAHRS_OK) return r;
    st->settings = *s;
    derive(&st->cfg, &st->settings);
    restart(st);
    return DIPAHRS_OK;
}

DQ_COLD dipahrs_result_t dipahrs_set_calibration(dipahrs_state_t *st, dipahrs_sensor_t sensor,
                                                 const dipahrs_calibration_t *cal, dipahrs_field_t *bad_field)
{
    unsigned idx;
    if (bad_field) *bad_field = DIPAHRS_FIELD_NONE;
    if (st == NULL || cal == NULL) return DIPAHRS_ERROR_NULL;
    if (st->magic != DIPAHRS_MAGIC) return DIPAHRS_ERROR_STATE;
    idx = (unsigned)sensor;
    if (idx > 2u) {
        if (bad_field) *bad_field = DIPAHRS_FIELD_SENSOR;
        return DIPAHRS_ERROR_RANGE;
    }
    return calib_set_sensor(&st->cal[idx], cal, SENSOR_Q[idx], bad_field);
}

/* 1 <= dt <= DIPAHRS_DT_MAX_US as one unsigned compare, dt − 1 < max (dt = 0 wraps; round 7) */
DQ_FORCE_INLINE bool dt_ok(uint32_t dt_us)
{
    return dq__ltu32((uint32_t)dq__sub32s(dq_u2s32(dt_us), 1), DIPAHRS_DT_MAX_US);
}

dipahrs_result_t dipahrs_update(dipahrs_state_t *st, const dipahrs_raw_t *raw, uint32_t dt_us)
{
    if (st == NULL || raw == NULL) return DIPAHRS_ERROR_NULL;
    if (st->magic != DIPAHRS_MAGIC) return DIPAHRS_ERROR_STATE;
    if (!dt_ok(dt_us)) return DIPAHRS_ERROR_INPUT;
    update_one(st, raw, dt_us);
    return DIPAHRS_OK;
}

dipahrs_result_t dipahrs_run_block(dipahrs_state_t *st, const dipahrs_raw_t *raw,
                                   const uint32_t *dt_us, size_t n, dipahrs_output_t *out)
{
    size_t i;
    if (st == NULL || ((raw == NULL || dt_us == NULL || out == NULL) && n > 0u)) return DIPAHRS_ERROR_NULL;
    if (st->magic != DIPAHRS_MAGIC) return DIPAHRS_ERROR_STATE;
    for (i = 0; i < n; i++) {
        if (!dt_ok(dt_us[i])) return DIPAHRS_ERROR_INPUT;
        update_one(st, &raw[i], dt_us[i]);
        out[i] = st->out;
    }
    return DIPAHRS_OK;
}

DQ_COLD dipahrs_result_t dipahrs_calibrate(dipahrs_state_t *st)
{
    if (st == NULL) return DIPAHRS_ERROR_NULL;
    if (st->magic != DIPAHRS_MAGIC) return DIPAHRS_ERROR_STATE;
    calib_reset(st);
    st->out.flags = DIPAHRS_OUT_CALIBRATING;
    return DIPAHRS_OK;
}

static bool valid(const dipahrs_state_t *st) { return st != NULL && st->magic == DIPAHRS_MAGIC; }

/* (round 6: the invalid-state output as a constant, the same fields) */
static const dipahrs_output_t dq_output_none = {{DQ_ONE_Q30, 0, 0, 0}, DQ_ONE_Q30, 0, 0, 0, 0u, 0u};
/* the output of a valid state, else dq_output_none (round 7: get_quaternion / get_internal read
 * their fields from it: the same defaults, identity and k = 1, no branch per field) */
static const dipahrs_output_t *out_of(const dipahrs_state_t *st) { return valid(st) ? &st->out : &dq_output_none; }

DQ_COLD dipahrs_quaternion_t dipahrs_get_quaternion(const dipahrs_state_t *st)
{
    const int32_t *p = out_of(st)->q;
    dipahrs_quaternion_t q;
    q.w = p[0]; q.x = p[1]; q.y = p[2]; q.z = p[3];
    return q;
}

DQ_COLD dipahrs_flags_t dipahrs_get_flags(const dipahrs_state_t *st)
{
    dipahrs_flags_t f = {false, DIPAHRS_FIRED_NONE, false, true};
    if (valid(st)) {
        f.distorted = (st->out.flags & DIPAHRS_OUT_DISTORTED) != 0u;
        f.fired = st->out.fired;
        f.quasistatic = (st->out.flags & DIPAHRS_OUT_QUASISTATIC) != 0u;
        f.calibrating = (st->out.flags & DIPAHRS_OUT_CALIBRATING) != 0u;
    }
    return f;
}

DQ_COLD dipahrs_internal_t dipahrs_get_internal(const dipahrs_state_t *st)
{
    const dipahrs_output_t *o = out_of(st);
    dipahrs_internal_t v;
    v.k_q30 = o->k_q30;
    v.norm_dev_q16 = o->norm_dev_q16;
    v.dip_dev_ba = o->dip_dev_ba;
    v.dpsi_ba = o->dpsi_ba;
    return v;
}

/* restart's byte loop zeroes exactly these six int32[3] members (a reordering of dipahrs.h stops the build) */
typedef char dq_lp_states_adjacent_[(offsetof(dipahrs_state_t, acc_e1_lo) + sizeof(int32_t[3])
                                     - offsetof(dipahrs_state_t, acc_e_q16) == 18u * sizeof(int32_t)
                                     && offsetof(dipahrs_state_t, mag_e_q16) == offsetof(dipahrs_state_t, acc_e_q16) + 12u
                                     && offsetof(dipahrs_state_t, acc_e_lo) == offsetof(dipahrs_state_t, acc_e_q16) + 24u
                                     && offsetof(dipahrs_state_t, mag_e_lo) == offsetof(dipahrs_state_t, acc_e_q16) + 36u
                                     && offsetof(dipahrs_state_t, acc_e1_q16) == offsetof(dipahrs_state_t, acc_e_q16) + 48u) ? 1 : -1];


DQ_COLD dipahrs_output_t dipahrs_get_output(const dipahrs_state_t *st)
{
    return valid(st) ? st->out : dq_output_none;
}
