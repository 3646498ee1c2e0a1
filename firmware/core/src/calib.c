/* calib.c — sensor calibration (counts → units) and the rest calibration (ALGORITHM.md §1).
 *
 * Sensor calibration, Shimmer's model: value = A · diag(1/k) · (counts − offset). Combined at
 * set-up into one matrix m (max |m_ij| in [2^27, 2^28)) and an offset term b, so a sample
 * costs out_i = shift(round(Σ_j m_ij·c_j / 2^15) − b_i), saturated to ±(2^29 − 1) in the
 * output format (gyro rad/s Q23, acc m/s² Q16, mag unit Q16). m is stored as 16-bit halves
 * m = mh·2^14 + ml (ml in [0, 2^14)), so the sum is 2^14·A + B with A = Σ mh·c, B = Σ ml·c,
 * two 16×16 sums that fit int32 (|A|, |B| < 3·2^29; MACS on the MSP430): one rounding of the
 * exact sum (engineer D, round 3; before: nine separately rounded 32×16 products).
 *
 * Rest calibration: sums over the first calib_ms of samples; field norm and dip are summed as
 * deviations from the first sample (shifted data: no cancellation in the variance).
 *
 * Size (round 6, engineer A, wip/fcal; the same values as before): clang 14 builds every 64-bit
 * carry, negation and compare on the MSP430 from compares and selects (100-200 bytes each), so
 * the 64-bit work goes through a few out-of-line helpers (add64 / sub64: ADD/ADDC, SUB/SUBC
 * chains there), bit lengths come from ORs, and repeated shapes are one loop or one function
 * (cal_entry, cal_row, shifted_add, stat_refs). docs/FIXED_POINT.md, "Rest-calibration flash".
 */
#include "internal.h"

/* An error: *bad = field (if bad), DIPAHRS_ERROR_RANGE. */
DQ_COLD static dipahrs_result_t cal_fail(dipahrs_field_t *bad, dipahrs_field_t field)
{
    if (bad) *bad = field;
    return DIPAHRS_ERROR_RANGE;
}

/* 32-bit wrapping adds/subs and compares: qmath.h's dq__add32s / dq__sub32s / dq__ltu32 /
 * dq__lts32 (ADD/ADDC, SUB/SUBC, CMP/SUBC on the MSP430). */

/* dq_asr32 (floor(x / 2^n), 0 <= n <= 31) out of line: one copy where the inline form's
 * constant shifts took 40-50 bytes each (set-up and calibration code, not the update). */
static int32_t asr_n(int32_t x, unsigned n)
{
    return dq_asr32(x, n);
}

/* *s += *x for the calibration sums, whose bounds exclude overflow (sat = 0), or for two
 * values >= 0 saturated at INT64_MAX (sat = 1: the unsigned sum of two values < 2^63 does not
 * wrap; bit 63 set means above INT64_MAX). One out-of-line copy of the 64-bit add; on the
 * MSP430 a four-word ADD/ADDC chain in memory (clang 14 builds each carry from a compare and
 * a branch-free select: 114 bytes for the C of one add). Same values either way. */
static void add64(int64_t *s, const int64_t *x, bool sat)
{
#if defined(__MSP430__)
    __asm__ __volatile__("add 0(%1), 0(%0)\n\taddc 2(%1), 2(%0)\n\taddc 4(%1), 4(%0)\n\taddc 6(%1), 6(%0)"
                         : : "r"(s), "r"(x) : "memory");
    if (sat && *s < 0) *s = INT64_MAX;       /* two's complement on this target */
#else
    if (sat) {
        uint64_t u = (uint64_t)*s + (uint64_t)*x;
        *s = (((uint32_t)(u >> 32) & 0x80000000u) != 0u) ? INT64_MAX : (int64_t)u;
    } else {
        *s += *x;
    }
#endif
}

/* *s −= *x (no overflow: both in [0, 2^63) at the caller). Four-word SUB/SUBC on the MSP430. */
DQ_COLD static void sub64(int64_t *s, const int64_t *x)
{
#if defined(__MSP430__)
    __asm__ __volatile__("sub 0(%1), 0(%0)\n\tsubc 2(%1), 2(%0)\n\tsubc 4(%1), 4(%0)\n\tsubc 6(%1), 6(%0)"
                         : : "r"(s), "r"(x) : "memory");
#else
    *s -= *x;
#endif
}

/* *s += x (sign-extended). */
static void add64_32(int64_t *s, int32_t x)
{
    int64_t t = x;
    add64(s, &t, false);
}


/* floor((|a|·2^e + add) / k), k > 0, add < 2^31: a matrix entry's magnitude (|a| <= 2^15;
 * every caller's e keeps |a|·2^e + add below 2^60). */
DQ_COLD static uint64_t cal_entry(int16_t a, unsigned e, uint32_t k, uint32_t add)
{
    return dq_udiv64_32(((uint64_t)dq_abs32(a) << e) + add, k);
}

/* R = floor((Σ_j m_j·c_j + 2^14) / 2^15) for m_j = mh_j·2^14 + ml_j (|mh| <= 2^14, ml in
 * [0, 2^14), int16 c): = floor((A + floor((B + 2^14) / 2^14)) / 2) with A = Σ mh·c,
 * B = Σ ml·c (|A|, |B| < 3·2^29: int32 sums of 16×16 products), exact. Not saturated
 * (|R| <= 3·2^28). calib_apply's rows and calib_set_sensor's offset terms. */
static int32_t dot3_s16(const int16_t m[3], const int16_t c[3])
{
    return dq_dot3_s16(m[0], c[0], m[1], c[1], m[2], c[2]);     /* mul.h's exact three-product sum */
}

static int32_t cal_row(const int16_t mh[3], const int16_t ml[3], const int16_t c[3])
{
    return asr_n(dq__add32s(dot3_s16(mh, c), asr_n(dq__add32s(dot3_s16(ml, c), 16384), 14u)), 1u);
}

/* The combined calibration of A = I, sensitivity 1 count per unit (65536 in Q16), offset 0, as
 * calib_set_sensor computes it: max entry 2^(15+q_out) → sh = 12 − q_out, e = 29, m_ii = 2^27
 * (mh = 2^13, ml = 0), b = 0, shift = q_out − 12 (tests: the same bytes as calib_set_sensor's). */
DQ_COLD void calib_identity(dipahrs_sensor_cal_t *out, unsigned q_out)
{
    unsigned i;
    for (i = 0; i < 9u; i++) {
        out->mh[i] = (int16_t)(((i & 3u) == 0u) ? 8192 : 0);
        out->ml[i] = 0;
    }
    for (i = 0; i < 3u; i++) out->b[i] = 0;
    out->shift = (int8_t)((int)q_out - 12);
}

/* m_ij = round(A_ij · 2^e / k_j) (half up in magnitude, sign of A_ij), e = 17 + q_out + sh with
 * sh such that max_ij floor(|A_ij| · 2^(17+q_out) / k_j) · 2^sh lies in [2^27, 2^28), so
 * |m_ij| <= 2^28; b_i = floor((Σ_j m_ij·offset_j + 2^14) / 2^15) (cal_row, exact); shift = −sh.
 * The sensitivities are tested (> 0) before any division by them. */
DQ_COLD dipahrs_result_t calib_set_sensor(dipahrs_sensor_cal_t *out, const dipahrs_calibration_t *cal,
                                          unsigned q_out, dipahrs_field_t *bad)
{
    uint64_t mx = 0;
    unsigned i, j;
    int sh, e;
    /* the largest |A_ij| · 2^(17+q) / k_j (output-format units per count, × 2^15) has the bit
     * length of the OR of them all; row-major, so the first three entries test k_0..k_2 */
    for (i = 0, j = 0; i < 9u; i++) {
        int32_t k = cal->sensitivity_q16[j];
        if (k <= 0) return cal_fail(bad, DIPAHRS_FIELD_SENSITIVITY);
        mx |= cal_entry(cal->alignment_q14[i], 17u + q_out, (uint32_t)k, 0u);
        if (++j == 3u) j = 0;
    }
    if (mx == 0u) return cal_fail(bad, DIPAHRS_FIELD_ALIGNMENT);
    /* |A| <= 2^15 and 1 <= k < 2^31 bound the bit length nb of mx to [q_out − 13, q_out + 32],
     * so e = 45 + q_out − nb is in [13, 58] and |sh| <= 31 for q_out <= 27 (the callers: 16,
     * 23; main's range test of sh and e never fired) */
    sh = 28 - (int)dq_bitlen64((uint32_t)(mx >> 32), (uint32_t)mx);
    e = 17 + (int)q_out + sh;                 /* m_ij = A_ij · 2^e / k_j */
    /* no error after this point: out is written in place */
    for (i = 0, j = 0; i < 9u; i++) {
        int16_t a = cal->alignment_q14[i];
        uint32_t k = (uint32_t)cal->sensitivity_q16[j];
        int32_t m = (int32_t)(uint32_t)cal_entry(a, (unsigned)e, k, k >> 1);   /* <= 2^28 */
        if (a < 0) m = -m;
        out->mh[i] = (int16_t)asr_n(m, 14u);
        out->ml[i] = (int16_t)((uint32_t)m & 0x3FFFu);
        if (++j == 3u) j = 0;
    }
    for (i = 0; i < 3u; i++) out->b[i] = cal_row(out->mh + 3u * i, out->ml + 3u * i, cal->offset_counts);
    out->shift = (int8_t)(-sh);
    return DIPAHRS_OK;
}

/* The layout in_msp430.S reads (mh at 0, ml at 18, b at 36, shift at 48). */
typedef char calib_layout_check[(offsetof(dipahrs_sensor_cal_t, ml) == 18u
                                 && offsetof(dipahrs_sensor_cal_t, b) == 36u
                                 && offsetof(dipahrs_sensor_cal_t, shift) == 48u) ? 1 : -1];

#if DQ_IN_ASM
/* firmware/core/src/msp430/in_msp430.S: the same values as the C below */
void dq__msp430_calib3(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3]);

void calib_apply(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3])
{
    dq__msp430_calib3(c, counts, out);
}
#else
/* out_i = clamp(dq_shift32(R_i − b_i, shift), ±VEC_LIMIT), R_i = floor((Σ m_ij·c_j + 2^14) / 2^15)
 * (Q15 product sum rounded half up, once) = floor((A + floor((B + 2^14) / 2^14)) / 2) with
 * A = Σ mh·c, B = Σ ml·c (both |·| < 3·2^29, the sums fit int32); |R − b| <= 6·2^28 < 2^31. */
void calib_apply(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3])
{
    unsigned i;
    for (i = 0; i < 3u; i++) {
        int32_t acc = cal_row(c->mh + 3u * i, c->ml + 3u * i, counts) - c->b[i];
        if (c->shift != 0) acc = dq_shift32(acc, c->shift);      /* shift 0: the same value */
        out[i] = (acc > VEC_LIMIT) ? VEC_LIMIT : ((acc < -VEC_LIMIT) ? -VEC_LIMIT : acc);
    }
}
#endif

/* The rest calibration's state, n_cal .. sum_ddip2, is one block of integer members (zeroed
 * bytewise by calib_reset); the norm's and the dip's per-statistic members are parallel blocks
 * (calib_finish loops over the two). */
typedef char calib_state_check[(offsetof(dipahrs_state_t, dip0_ba) == offsetof(dipahrs_state_t, norm0_q16) + 4u
                                && offsetof(dipahrs_state_t, dip_ref_ba) == offsetof(dipahrs_state_t, norm_ref_q16) + 20u
                                && offsetof(dipahrs_state_t, sigma_dip_ba) == offsetof(dipahrs_state_t, sigma_norm_q16) + 20u
                                && offsetof(dipahrs_state_t, thr_dip_ba) == offsetof(dipahrs_state_t, thr_norm_q16) + 20u
                                && offsetof(dipahrs_state_t, nthr_dip_ba) == offsetof(dipahrs_state_t, nthr_norm_q16) + 20u
                                && offsetof(dipahrs_state_t, soft_dip_ba) == offsetof(dipahrs_state_t, soft_norm_q16) + 20u
                                && offsetof(dipahrs_state_t, sum_ddip) == offsetof(dipahrs_state_t, sum_dnorm) + 16u
                                && offsetof(dipahrs_state_t, sum_ddip2) == offsetof(dipahrs_state_t, sum_dnorm2) + 16u
                                && offsetof(dipahrs_state_t, n_dip) == offsetof(dipahrs_state_t, n_cal) + 4u) ? 1 : -1];

/* ST_AT: the state's member at byte offset off (internal.h's DQ_MEMBER) */
#define ST_AT(type, st, off) DQ_MEMBER(type, st, off)

/* q = the unit quaternion e_k (k = 0: identity; k = 1: 180° about x), Q30. */
static void quat_unit(int32_t q[4], unsigned k)
{
    unsigned i;
    for (i = 0; i < 4u; i++) q[i] = (i == k) ? DQ_ONE_Q30 : 0;
}

/* Zero the state's bytes [from, to) (offsetof values; integer members: 0). */
DQ_COLD static void zero_st(dipahrs_state_t *st, size_t from, size_t to)
{
    unsigned char *p = ST_AT(unsigned char, st, from);
    for (; from < to; from++) *p++ = 0;
}

typedef char calib_tail_check[(offsetof(dipahrs_state_t, reject_us) == offsetof(dipahrs_state_t, dpsi_lp_ba) + 4u
                               && offsetof(dipahrs_state_t, rest_us) == offsetof(dipahrs_state_t, reject_us) + 4u
                               && offsetof(dipahrs_state_t, mag_e_lo) == offsetof(dipahrs_state_t, acc_e_lo) + 12u
                               && offsetof(dipahrs_state_t, acc_e1_q16) == offsetof(dipahrs_state_t, mag_e_lo) + 12u
                               && offsetof(dipahrs_state_t, acc_e1_lo) == offsetof(dipahrs_state_t, acc_e1_q16) + 12u
                               && offsetof(dipahrs_state_t, dpsi_lp_ba) == offsetof(dipahrs_state_t, acc_e1_lo) + 12u) ? 1 : -1];

DQ_COLD void calib_reset(dipahrs_state_t *st)
{
    /* counters, t_cal_us, sums, first-sample values (n_cal .. sum_ddip2); dpsi_lp_ba, reject_us, rest_us */
    zero_st(st, offsetof(dipahrs_state_t, n_cal), offsetof(dipahrs_state_t, sum_ddip2) + sizeof st->sum_ddip2);
    zero_st(st, offsetof(dipahrs_state_t, dpsi_lp_ba), offsetof(dipahrs_state_t, rest_us) + sizeof st->rest_us);
    st->phase = PHASE_CALIBRATING;
    quat_unit(st->q, 0u);
}

/* d² exactly (<= 2^62); one 16×16 product when d is an int16 (the usual case: the deviations
 * from the first sample are small), the C 64-bit product otherwise (the run-time library's
 * 64×64 multiply on the MSP430, which the image links anyway: no inline 32×32 → 64 copy here).
 * Same value either way. */
static int64_t sq64(int32_t d)
{
    if ((((uint32_t)d + 32768u) >> 16) == 0u) return (int64_t)(uint32_t)dq_mul_s16((int16_t)d, (int16_t)d);   /* d in [−2^15, 2^15) */
    return (int64_t)d * d;
}

/* s_i += x_i, i = 0..2 (the sums of one sensor). */
static void add3(int64_t s[3], const int32_t x[3])
{
    unsigned i;
    for (i = 0; i < 3u; i++) add64_32(&s[i], x[i]);
}

/* One shifted statistic: *x0 = x at *count = 0 (the first value); Σd += d, Σd² += d² (saturated
 * at INT64_MAX: both terms are >= 0 and < 2^63, their unsigned sum does not wrap), d = x − *x0
 * (|x|, |x0| <= 2^30: no overflow); ++*count. */
static void shifted_add(int32_t *x0, int64_t *sd, int64_t *sd2, uint32_t *count, int32_t x)
{
    int32_t d;
    int64_t q;
    if ((*count)++ == 0u) *x0 = x;
    d = dq__sub32s(x, *x0);
    add64_32(sd, d);
    q = sq64(d);
    add64(sd2, &q, true);
}

/* One rest-calibration sample. au, na: the accelerometer's unit vector and norm as
 * dq_vec3_unit(acc) returned them (update_one has computed them already). */
void calib_accumulate(dipahrs_state_t *st, const int32_t gyr[3], const int32_t acc[3],
                      const int32_t mag[3], const int32_t au[3], int32_t na, uint32_t dt_us)
{
    int32_t mu[3], n;
    add3(st->sum_acc, acc);     /* |x| < 2^29 per sample, < 2^32 samples: |Σ| < 2^61 */
    add3(st->sum_mag, mag);
    add3(st->sum_gyr, gyr);
    n = dq_vec3_unit(mag, mu);
    shifted_add(&st->norm0_q16, &st->sum_dnorm, &st->sum_dnorm2, &st->n_cal, n);   /* n_cal++ */
    if ((n | na) >= 0 && n != 0 && na != 0) {          /* n > 0 && na > 0 */
        /* dip = asin(ĝ·m̂), ĝ = −a/|a| points down (Eq. 11); in [−2^30, 2^30] */
        int32_t s = dq_dot3_q30(au, mu);
        shifted_add(&st->dip0_ba, &st->sum_ddip, &st->sum_ddip2, &st->n_dip,   /* n_dip++ */
                    dq_asin_ba(-(s + (int32_t)(s == INT32_MIN))));          /* −s, INT32_MIN → INT32_MAX */
    }
#if defined(__MSP430__)
    /* the same saturated sum as the C below: ADD/ADDC, all ones on carry */
    __asm__ __volatile__("add %1, 0(%0)\n\taddc %2, 2(%0)\n\tjnc 1f\n\tmov #-1, 0(%0)\n\tmov #-1, 2(%0)\n1:"
                         : : "r"(&st->t_cal_us), "r"((uint16_t)dt_us), "r"((uint16_t)(dt_us >> 16)) : "memory");
#else
    {
        uint32_t t = st->t_cal_us + dt_us;        /* saturated at UINT32_MAX */
        st->t_cal_us = (t < dt_us) ? UINT32_MAX : t;
    }
#endif
}

/* floor((hi·2^32 + lo) / 2^sh) for a result below 2^32, 0 <= sh <= 63: the two 32-bit halves
 * shifted separately (no 64-bit shift). */
static uint32_t shr64_32(uint32_t hi, uint32_t lo, unsigned sh)
{
    if (sh == 0u) return lo;
    if (sh < 32u) return (lo >> sh) | (hi << (32u - sh));
    return hi >> (sh - 32u);
}

/* Reduce an int64 vector to int32 (|·| < 2^30), keeping its direction: out_i = floor(v_i / 2^sh)
 * with the smallest sh >= 0 that brings max_i |v_i| below 2^30 (|v_i| < 2^63, the sums' |Σ| < 2^61;
 * sh <= 34): sh from
 * the bit length of the OR of the |v_i| (= that of the largest). Worked in 32-bit words (no
 * 64-bit shifts): a negative v is floored as ~((~v) >> sh) (~v = |v| − 1 >= 0), exact. */
static void reduce64(const int64_t v[3], int32_t out[3])
{
    uint64_t o = 0;
    unsigned i, sh = 0, nb;
    for (i = 0; i < 3u; i++) {
        int64_t a = v[i];
        if (a < 0) {
            a = ~a;
            add64_32(&a, 1);                  /* |v| (2^63 for INT64_MIN: the same bits) */
        }
        o |= (uint64_t)a;
    }
    nb = dq_bitlen64((uint32_t)(o >> 32), (uint32_t)o);
    if (nb > 30u) sh = nb - 30u;
    for (i = 0; i < 3u; i++) {
        uint64_t x = (uint64_t)v[i];
        uint32_t m = (v[i] < 0) ? UINT32_MAX : 0u;
        out[i] = dq_u2s32(shr64_32((uint32_t)(x >> 32) ^ m, (uint32_t)x ^ m, sh) ^ m);
    }
}

/* v² for |v| <= 536, else 288230 (<= v² then: 537² = 288369): 16×16 products only. */
static uint32_t sq_small(int32_t v)
{
    uint32_t b = (uint32_t)v + 536u;           /* v + 536 in [0, 1072] iff |v| <= 536 */
    int16_t w;
    if (b > 1072u) return 288230u;
    w = (int16_t)((int32_t)b - 536);
    return (uint32_t)dq_mul_s16(w, w);
}

void quat_from_up_to_z(const int32_t u[3], int32_t q[4])
{
    /* q = normalise(1 + u_z, u_y, −u_x, 0), computed halved so 1 + u_z fits Q30 */
    int32_t v[4];
    uint32_t n2 = 0;
    unsigned i;
    v[0] = ((int32_t)1 << 29) + asr_n(u[2], 1u);
    v[1] = asr_n(u[1], 1u);
    v[2] = -asr_n(u[0], 1u);
    v[3] = 0;
    /* upside down when n² = Σ v_i² < 288230 ((1+u_z)² + u_x² + u_y² < 1e-12, the reference's
     * test): sq_small's sum is n² when every |v_i| <= 536, else >= 288230, like n² */
    for (i = 0; i < 3u; i++) n2 += sq_small(v[i]);
    if (n2 < 288230u) {
        quat_unit(q, 1u);
        return;
    }
    dq_quat_normalize(v, q);
}

void triad(const int32_t acc[3], const int32_t mag[3], int32_t q[4])
{
    int32_t u[3], qt[4], r[9], me[3];
    int32_t ang;
    if (dq_vec3_unit(acc, u) == 0) {
        quat_unit(q, 0u);
        return;
    }
    quat_from_up_to_z(u, qt);
    dq_rotmat(qt, r);
    dq_rotate(r, mag, me);
    ang = dq_atan2_fast_ba(me[0], me[1]);           /* (0, 0) → 0 */
    quat_rot_z_mul(ang, qt, q);
}

void calib_triad64(const int64_t acc[3], const int64_t mag[3], int32_t q[4])
{
    int32_t a[3], m[3];
    reduce64(acc, a);
    reduce64(mag, m);
    triad(a, m, q);
}

/* x / 2 (C division: truncated toward 0), one out-of-line copy. */
static int32_t half(int32_t x)
{
    return asr_n(x + (int32_t)(x < 0), 1u);      /* floor((x + [x < 0]) / 2) = trunc(x / 2) */
}

/* The output during the rest calibration: TRIAD of the sums (the reference's qmath.triad of
 * Σacc, Σmag every sample), computed like triad() except the heading's tilt-compensated field:
 * instead of the rotation matrix of q_t and a 3×3 product, e = (1 + u_z)/2 · R(q_t)·m directly
 * from u (Rodrigues for the rotation taking u to e_z: v = u × e_z = (u_y, −u_x, 0),
 * R·m = m + v×m + v×(v×m)/(1 + u_z)), whose x and y components need six Q30 products:
 *   e_j = h·(m_j − u_j·m_z) − ½·u_j·w   (j = x, y),   w = u_x·m_x + u_y·m_y,
 *   h = (1 + u_z)/2 in Q30, m scaled first to max |m_j| in [2^27, 2^29) (magnitudes shifted left, or
 *   halved; atan2's resolution is that of its integer inputs; no sum overflows), w halved.
 * atan2 needs e only up to the positive factor h. Same rotation as triad(), other roundings
 * (a few Q30 LSB in e, far below the output's resolution: tests/test_core_calib.py bounds the
 * output against the reference's); near upside down (h < 1/16, where e loses bits) it is
 * triad() itself. The final calibration (calib_finish) uses calib_triad64, unchanged.
 * Round 7 (engineer E): the heading angle by dq_atan2_fast_ba (as triad() uses; max error 2e-6 rad)
 * instead of dq_atan2_ba (3e-8 rad): calib.c was dq_atan2_ba's only caller, its 514 bytes leave the
 * image; the calibration-phase output moves by up to ~2e-6 rad, the end state (calib_finish) and
 * every filter output after it are unchanged. */
void calib_output(const int64_t acc[3], const int64_t mag[3], int32_t q[4])
{
    int32_t a[3], m[3], u[3], qt[4], e[2], h, w = 0;
    uint32_t mx = 0;
    unsigned j, nb;
    reduce64(acc, a);
    reduce64(mag, m);
    if (dq_vec3_unit(a, u) == 0) {
        quat_unit(q, 0u);
        return;
    }
    h = ((int32_t)1 << 29) + half(u[2]);   /* (1 + u_z)/2; |u_z| may exceed 2^30 by an LSB: h may be < 0 */
    if (h < ((int32_t)1 << 26)) {
        triad(a, m, q);
        return;
    }
    /* q_t = normalise(1 + u_z, u_y, −u_x, 0) as quat_from_up_to_z builds it, without its
     * upside-down test (n² >= h² >= 2^52 here) */
    {
        int32_t v[4];
        v[0] = h;               /* (1 + u_z, u_y, −u_x, 0)/2, halves truncated: a scale */
        v[1] = half(u[1]);
        v[2] = -half(u[0]);
        v[3] = 0;
        dq_quat_normalize(v, qt);
    }
    /* scale m so max |m_j| is below 2^29: |m_j| · 2^(29 − nb) when nb < 29, else halved
     * (reduce64: nb <= 30), both (|m_j| · 2^(30 − nb or 0)) / 2; the bit length of the OR is
     * that of the largest; m = 0 stays 0 (then e = 0 and atan2 gives 0) */
    for (j = 0; j < 3u; j++) mx |= dq_abs32(m[j]);
    nb = dq_bitlen32(mx);
    for (j = 0; j < 3u; j++) {       /* sign · (|m_j| · 2^(29 − nb)), or trunc(m_j / 2): < 2^29 */
        m[j] = (nb < 29u) ? dq_u2s32((uint32_t)m[j] << (29u - nb)) : half(m[j]);
    }
    for (j = 0; j < 2u; j++) w = dq__add32s(w, dq_mul_s32_s32_q30(u[j], m[j]));
    w = half(w);
    for (j = 0; j < 2u; j++) {
        e[j] = dq__sub32s(dq_mul_s32_s32_q30(h, dq__sub32s(m[j], dq_mul_s32_s32_q30(u[j], m[2]))), dq_mul_s32_s32_q30(u[j], w));
    }
    quat_rot_z_mul(dq_atan2_fast_ba(e[0], e[1]), qt, q);   /* (0, 0) → 0 */
}

/* round(*s / n) (half away from zero), saturated to int32; n > 0. */
DQ_COLD static int32_t mean64(const int64_t *s, uint32_t n)
{
    return dq_sat32(dq_sdiv64_32_round(*s, n));
}

/* One statistic's reference, σ and thresholds (k = 0: the field norm, Q16; k = 1: the dip, BA;
 * their members are parallel blocks, calib_state_check): from the shifted sums, mean
 * x0 + Σd/n and σ = √(Σd²/n − (Σd/n)²) (0 if not > 0; both 0 for n = 0), the dip's reference
 * replaced by the configured one if fixed; thr = max(σ, floor) (norm: the floor fraction of the
 * reference, dip: the configured floor), nthr and soft: thr times n_sigma and soft_sigma (Q24). */
DQ_COLD static void stat_refs(dipahrs_state_t *st, unsigned k)
{
    const dipahrs_settings_t *s = &st->settings;
    size_t o32 = (size_t)k << 2, o64 = o32 << 2, o = o64 + o32;       /* 4k, 16k, 20k */
    int32_t *ref = ST_AT(int32_t, st, offsetof(dipahrs_state_t, norm_ref_q16) + o);
    int32_t *sig = ST_AT(int32_t, st, offsetof(dipahrs_state_t, sigma_norm_q16) + o);
    int32_t *thr = ST_AT(int32_t, st, offsetof(dipahrs_state_t, thr_norm_q16) + o);
    uint32_t n = *ST_AT(uint32_t, st, offsetof(dipahrs_state_t, n_cal) + o32);
    int32_t fl;
    *ref = 0;
    *sig = 0;
    if (n != 0u) {
        int32_t md = mean64(ST_AT(int64_t, st, offsetof(dipahrs_state_t, sum_dnorm) + o64), n);
        int64_t v, q, m;
        if (md == INT32_MIN) md = -INT32_MAX;          /* clamped to ±(2^31 − 1) */
        m = *ST_AT(int32_t, st, offsetof(dipahrs_state_t, norm0_q16) + o32);
        add64_32(&m, md);                               /* x0 + md */
        *ref = dq_sat32(m);
        /* Σd²/n − md² (Σd²/n < 2^63, md² <= 2^62) */
        v = (int64_t)dq_udiv64_32((uint64_t)*ST_AT(int64_t, st, offsetof(dipahrs_state_t, sum_dnorm2) + o64), n);
        q = sq64(md);
        sub64(&v, &q);
        if (v > 0) *sig = (int32_t)dq_isqrt64((uint64_t)v);
    }
    if (k == 0u) {
        fl = dq_mul_s32_s32_shr(s->norm_floor_frac_q24, *ref, 24);
    } else {
        if (s->dip_ref_fixed) *ref = st->cfg.dip_ref_ba;
        fl = st->cfg.dip_floor_ba;
    }
    *thr = (*sig > fl) ? *sig : fl;
    *ST_AT(int32_t, st, offsetof(dipahrs_state_t, nthr_norm_q16) + o) = dq_mul_s32_s32_shr(s->n_sigma_q24, *thr, 24);
    *ST_AT(int32_t, st, offsetof(dipahrs_state_t, soft_norm_q16) + o) = dq_mul_s32_s32_shr(s->soft_sigma_q24, *thr, 24);
}

/* The end of the rest calibration: biases and mean vectors (rounded means of the sums), the norm's
 * and the dip's references (stat_refs), the initial orientation (TRIAD of the sums) and the
 * reference vectors in it; the low-pass fractions, dpsi_lp_ba and reject_us zeroed. */
DQ_COLD void calib_finish(dipahrs_state_t *st)
{
    uint32_t n = st->n_cal;
    int32_t am[3], mm[3], r[9];
    unsigned i;
    for (i = 0; i < 3u; i++) {
        st->bias_q23[i] = mean64(&st->sum_gyr[i], n);
        st->bias_lo[i] = 0;
        am[i] = mean64(&st->sum_acc[i], n);
        mm[i] = mean64(&st->sum_mag[i], n);
    }
    stat_refs(st, 0u);
    stat_refs(st, 1u);
    calib_triad64(st->sum_acc, st->sum_mag, st->q);
    dq_rotmat(st->q, r);
    dq_rotate(r, am, st->acc_e_q16);
    dq_rotate(r, mm, st->mag_e_q16);
    /* acc_e_lo, mag_e_lo, acc_e1_q16, acc_e1_lo, dpsi_lp_ba, reject_us (calib_tail_check) */
    zero_st(st, offsetof(dipahrs_state_t, acc_e_lo), offsetof(dipahrs_state_t, rest_us));
    for (i = 0; i < 3u; i++) st->acc_e1_q16[i] = st->acc_e_q16[i];
    st->phase = PHASE_RUNNING;
}
