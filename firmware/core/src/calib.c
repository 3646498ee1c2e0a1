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
 */
#include "internal.h"

DQ_COLD void calib_identity(dipahrs_sensor_cal_t *out, unsigned q_out)
{
    dipahrs_calibration_t id;
    unsigned i;
    for (i = 0; i < 3u; i++) {
        id.offset_counts[i] = 0;
        id.sensitivity_q16[i] = 65536;
    }
    for (i = 0; i < 9u; i++) id.alignment_q14[i] = (int16_t)((i % 4u == 0u) ? 16384 : 0);
    (void)calib_set_sensor(out, &id, q_out, NULL);
}

DQ_COLD dipahrs_result_t calib_set_sensor(dipahrs_sensor_cal_t *out, const dipahrs_calibration_t *cal,
                                          unsigned q_out, dipahrs_field_t *bad)
{
    uint64_t mx = 0;
    unsigned i, j;
    int sh, e;
    dipahrs_sensor_cal_t c;
    for (j = 0; j < 3u; j++) {
        if (cal->sensitivity_q16[j] <= 0) {
            if (bad) *bad = DIPAHRS_FIELD_SENSITIVITY;
            return DIPAHRS_ERROR_RANGE;
        }
    }
    /* largest |A_ij| · 2^(17+q) / k_j (output-format units per count, × 2^15) */
    for (i = 0; i < 3u; i++) {
        for (j = 0; j < 3u; j++) {
            int32_t a = cal->alignment_q14[3u * i + j];
            uint64_t num = (uint64_t)dq_abs32(a) << (17u + q_out);
            uint64_t r = dq_udiv64_32(num, (uint32_t)cal->sensitivity_q16[j]);
            if (r > mx) mx = r;
        }
    }
    if (mx == 0u) {
        if (bad) *bad = DIPAHRS_FIELD_ALIGNMENT;
        return DIPAHRS_ERROR_RANGE;
    }
    /* choose sh so that max |m| = mx · 2^sh lies in [2^27, 2^28) */
    {
        uint32_t mh = (uint32_t)(mx >> 32);
        unsigned nb = (mh != 0u) ? 32u + dq_bitlen32(mh) : dq_bitlen32((uint32_t)mx);   /* bit length */
        sh = 28 - (int)nb;
    }
    e = 17 + (int)q_out + sh;                 /* m_ij = A_ij · 2^e / k_j */
    if (sh < -31 || sh > 31 || e < 0) {   /* e >= 13 for any valid input */
        if (bad) *bad = DIPAHRS_FIELD_SENSITIVITY;
        return DIPAHRS_ERROR_RANGE;
    }
    for (i = 0; i < 3u; i++) {
        int64_t bsum = 0;
        for (j = 0; j < 3u; j++) {
            int32_t a = cal->alignment_q14[3u * i + j];
            uint32_t k = (uint32_t)cal->sensitivity_q16[j];
            uint64_t mag;
            int64_t m;
            mag = dq_udiv64_32(((uint64_t)dq_abs32(a) << (unsigned)e) + (k >> 1), k);
            m = (a < 0) ? -(int64_t)mag : (int64_t)mag;
            c.mh[3u * i + j] = (int16_t)dq_asr32((int32_t)m, 14u);      /* |m| < 2^28 */
            c.ml[3u * i + j] = (int16_t)((uint32_t)(int32_t)m & 0x3FFFu);
            bsum += m * cal->offset_counts[j];
        }
        c.b[i] = (int32_t)dq_floor_shr64(bsum + 16384, 15);
    }
    c.shift = (int8_t)(-sh);
    *out = c;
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
        const int16_t *mh = c->mh + 3u * i, *ml = c->ml + 3u * i;
        int32_t a = dq_mul_s16(mh[0], counts[0]) + dq_mul_s16(mh[1], counts[1]) + dq_mul_s16(mh[2], counts[2]);
        int32_t b = dq_mul_s16(ml[0], counts[0]) + dq_mul_s16(ml[1], counts[1]) + dq_mul_s16(ml[2], counts[2]);
        int32_t acc = dq_asr32(a + dq_asr32(b + 16384, 14u), 1u) - c->b[i];
        if (c->shift != 0) acc = dq_shift32(acc, c->shift);      /* shift 0: the same value */
        out[i] = (acc > VEC_LIMIT) ? VEC_LIMIT : ((acc < -VEC_LIMIT) ? -VEC_LIMIT : acc);
    }
}
#endif

DQ_COLD void calib_reset(dipahrs_state_t *st)
{
    unsigned i;
    st->phase = PHASE_CALIBRATING;
    st->n_cal = 0;
    st->n_dip = 0;
    st->t_cal_us = 0;
    for (i = 0; i < 3u; i++) {
        st->sum_acc[i] = 0;
        st->sum_mag[i] = 0;
        st->sum_gyr[i] = 0;
    }
    st->norm0_q16 = 0;
    st->dip0_ba = 0;
    st->sum_dnorm = 0;
    st->sum_dnorm2 = 0;
    st->sum_ddip = 0;
    st->sum_ddip2 = 0;
    st->q[0] = DQ_ONE_Q30;
    st->q[1] = 0;
    st->q[2] = 0;
    st->q[3] = 0;
    st->rest_us = 0;
    st->reject_us = 0;
    st->dpsi_lp_ba = 0;
}

/* a + b for a, b >= 0 (sums of squares), saturated at INT64_MAX. */
static int64_t add_sat64_nonneg(int64_t a, int64_t b)
{
    return (a > INT64_MAX - b) ? INT64_MAX : a + b;
}

/* d² exactly (< 2^62); one 16×16 product when |d| < 2^15 (the usual case: the deviations
 * from the first sample are small), the 32×32 → 64 product otherwise. Same value either way. */
static int64_t sq64(int32_t d)
{
    if (d >= -32767 && d <= 32767) return (int64_t)(uint32_t)dq_mul_s16((int16_t)d, (int16_t)d);
    return dq_mul_s32_s32_s64(d, d);
}

/* *s += x (the calibration sums; one out-of-line copy of the 64-bit add instead of eleven). */
static void add64(int64_t *s, int32_t x)
{
    *s += x;
}

/* One rest-calibration sample. au, na: the accelerometer's unit vector and norm as
 * dq_vec3_unit(acc) returned them (update_one has computed them already). */
void calib_accumulate(dipahrs_state_t *st, const int32_t gyr[3], const int32_t acc[3],
                      const int32_t mag[3], const int32_t au[3], int32_t na, uint32_t dt_us)
{
    int32_t mu[3], n;
    unsigned i;
    for (i = 0; i < 3u; i++) {
        add64(&st->sum_acc[i], acc[i]);     /* |x| < 2^29 per sample: no overflow in 2^34 samples */
        add64(&st->sum_mag[i], mag[i]);
        add64(&st->sum_gyr[i], gyr[i]);
    }
    n = dq_vec3_unit(mag, mu);
    if (st->n_cal == 0u) st->norm0_q16 = n;
    {
        int32_t d = n - st->norm0_q16;
        add64(&st->sum_dnorm, d);
        st->sum_dnorm2 = add_sat64_nonneg(st->sum_dnorm2, sq64(d));
    }
    if (n > 0 && na > 0) {
        /* dip = asin(ĝ·m̂), ĝ = −a/|a| points down (Eq. 11) */
        int32_t s = dq_dot3_q30(au, mu);
        int32_t dip = dq_asin_ba((s == INT32_MIN) ? INT32_MAX : -s);
        int32_t d;
        if (st->n_dip == 0u) st->dip0_ba = dip;
        d = dip - st->dip0_ba;               /* both in [−2^30, 2^30] */
        add64(&st->sum_ddip, d);
        st->sum_ddip2 = add_sat64_nonneg(st->sum_ddip2, sq64(d));
        st->n_dip++;
    }
    st->n_cal++;
    st->t_cal_us = (st->t_cal_us > UINT32_MAX - dt_us) ? UINT32_MAX : st->t_cal_us + dt_us;
}

/* Reduce an int64 vector to int32 (|·| < 2^30), keeping its direction: out_i = floor(v_i / 2^sh)
 * with the smallest sh >= 0 that brings max_i |v_i| below 2^30 (|v_i| < 2^63 → sh <= 34).
 * Worked in 32-bit words (no 64-bit shifts): a negative v is floored as ~((~v) >> sh), exact. */
static void reduce64(const int64_t v[3], int32_t out[3])
{
    uint32_t hi[3], lo[3];
    unsigned i, nb = 0, sh = 0;
    for (i = 0; i < 3u; i++) {
        uint64_t m = (v[i] < 0) ? (0u - (uint64_t)v[i]) : (uint64_t)v[i];   /* |v| */
        uint64_t a = (v[i] < 0) ? ~(uint64_t)v[i] : (uint64_t)v[i];         /* |v| − [v < 0] */
        uint32_t mh = (uint32_t)(m >> 32);
        unsigned b = (mh != 0u) ? 32u + dq_bitlen32(mh) : dq_bitlen32((uint32_t)m);
        if (b > nb) nb = b;
        hi[i] = (uint32_t)(a >> 32);
        lo[i] = (uint32_t)a;
    }
    if (nb > 30u) sh = nb - 30u;
    for (i = 0; i < 3u; i++) {
        uint32_t r;                         /* floor(a / 2^sh) < 2^30 */
        if (sh == 0u) r = lo[i];
        else if (sh < 32u) r = (lo[i] >> sh) | (hi[i] << (32u - sh));
        else r = hi[i] >> (sh - 32u);
        out[i] = (v[i] < 0) ? -(int32_t)r - 1 : (int32_t)r;
    }
}

void quat_from_up_to_z(const int32_t u[3], int32_t q[4])
{
    /* q = normalise(1 + u_z, u_y, −u_x, 0), computed halved so 1 + u_z fits Q30 */
    int32_t v[4];
    int64_t n2;
    v[0] = ((int32_t)1 << 29) + dq_asr32(u[2], 1u);
    v[1] = dq_asr32(u[1], 1u);
    v[2] = -dq_asr32(u[0], 1u);
    v[3] = 0;
    n2 = dq_mul_s32_s32_s64(v[0], v[0]) + dq_mul_s32_s32_s64(v[1], v[1]) + dq_mul_s32_s32_s64(v[2], v[2]);
    if (n2 < 288230) {            /* (1+u_z)² + u_x² + u_y² < 1e-12 (reference): upside down */
        q[0] = 0; q[1] = DQ_ONE_Q30; q[2] = 0; q[3] = 0;
        return;
    }
    dq_quat_normalize(v, q);
}

void triad(const int32_t acc[3], const int32_t mag[3], int32_t q[4])
{
    int32_t u[3], qt[4], r[9], me[3];
    int32_t ang;
    if (dq_vec3_unit(acc, u) == 0) {
        q[0] = DQ_ONE_Q30; q[1] = 0; q[2] = 0; q[3] = 0;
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

/* The output during the rest calibration: TRIAD of the sums (the reference's qmath.triad of
 * Σacc, Σmag every sample), computed like triad() except the heading's tilt-compensated field:
 * instead of the rotation matrix of q_t and a 3×3 product, e = (1 + u_z)/2 · R(q_t)·m directly
 * from u (Rodrigues for the rotation taking u to e_z: v = u × e_z = (u_y, −u_x, 0),
 * R·m = m + v×m + v×(v×m)/(1 + u_z)), whose x and y components need six Q30 products:
 *   e_j = h·(m_j − u_j·m_z) − ½·u_j·w   (j = x, y),   w = u_x·m_x + u_y·m_y,
 *   h = (1 + u_z)/2 in Q30, m scaled first to max |m_j| in [2^28, 2^29) (magnitudes shifted left, or
 *   halved; atan2's resolution is that of its integer inputs; no sum overflows), w halved.
 * atan2 needs e only up to the positive factor h. Same rotation as triad(), other roundings
 * (a few Q30 LSB in e, far below the output's resolution: tests/test_core_calib.py bounds the
 * output against the reference's); near upside down (h < 1/16, where e loses bits) it is
 * triad() itself. The final calibration (calib_finish) uses calib_triad64, unchanged. */
void calib_output(const int64_t acc[3], const int64_t mag[3], int32_t q[4])
{
    int32_t a[3], m[3], u[3], qt[4], e[2], h, w = 0, ang = 0;
    unsigned j;
    reduce64(acc, a);
    reduce64(mag, m);
    if (dq_vec3_unit(a, u) == 0) {
        q[0] = DQ_ONE_Q30; q[1] = 0; q[2] = 0; q[3] = 0;
        return;
    }
    h = ((int32_t)1 << 29) + u[2] / 2;    /* (1 + u_z)/2; |u_z| may exceed 2^30 by an LSB: h may be < 0 */
    if (h < ((int32_t)1 << 26)) {
        triad(a, m, q);
        return;
    }
    /* q_t = normalise(1 + u_z, u_y, −u_x, 0) as quat_from_up_to_z builds it, without its
     * upside-down test (n² >= h² >= 2^52 here) */
    {
        int32_t v[4];
        v[0] = h;               /* (1 + u_z, u_y, −u_x, 0)/2, halves truncated: a scale */
        v[1] = u[1] / 2;
        v[2] = -(u[0] / 2);
        v[3] = 0;
        dq_quat_normalize(v, qt);
    }
    {   /* scale m so max |m_j| is in [2^28, 2^29): full resolution for atan2, no sum overflows */
        uint32_t mx = 0;
        unsigned nb;
        for (j = 0; j < 3u; j++) if (dq_abs32(m[j]) > mx) mx = dq_abs32(m[j]);
        nb = dq_bitlen32(mx);
        if (nb == 0u) { quat_rot_z_mul(0, qt, q); return; }
        for (j = 0; j < 3u; j++) {
            uint32_t mj = (nb < 29u) ? dq_abs32(m[j]) << (29u - nb) : dq_abs32(m[j]) >> 1;   /* < 2^29 */
            m[j] = (m[j] < 0) ? -(int32_t)mj : (int32_t)mj;
        }
    }
    for (j = 0; j < 2u; j++) w += dq_mul_s32_s32_q30(u[j], m[j]);
    w /= 2;
    for (j = 0; j < 2u; j++) {
        e[j] = dq_mul_s32_s32_q30(h, m[j] - dq_mul_s32_s32_q30(u[j], m[2])) - dq_mul_s32_s32_q30(u[j], w);
    }
    if (e[0] != 0 || e[1] != 0) ang = dq_atan2_ba(e[0], e[1]);
    quat_rot_z_mul(ang, qt, q);
}

/* mean and standard deviation of shifted sums: x0 + Σd/n, √(Σd²/n − (Σd/n)²) */
DQ_COLD static void mean_std(int32_t x0, int64_t sd, int64_t sd2, uint32_t n, int32_t *mean, int32_t *sd_out)
{
    int32_t md = dq_sat32(dq_sdiv64_32_round(sd, n));       /* clamped to ±(2^31 − 1) */
    int64_t e2 = (int64_t)dq_udiv64_32((uint64_t)sd2, n);
    int64_t var;
    if (md == INT32_MIN) md = -INT32_MAX;
    var = e2 - dq_mul_s32_s32_s64(md, md);
    *mean = dq_sat32((int64_t)x0 + md);
    *sd_out = (var > 0) ? (int32_t)dq_isqrt64((uint64_t)var) : 0;
}

DQ_COLD void calib_finish(dipahrs_state_t *st)
{
    const dipahrs_settings_t *s = &st->settings;
    uint32_t n = st->n_cal;
    int32_t am[3], mm[3], r[9], floor_norm;
    unsigned i;
    for (i = 0; i < 3u; i++) {
        st->bias_q23[i] = dq_sat32(dq_sdiv64_32_round(st->sum_gyr[i], n));
        st->bias_lo[i] = 0;
        st->acc_e_lo[i] = 0;
        st->mag_e_lo[i] = 0;
        am[i] = dq_sat32(dq_sdiv64_32_round(st->sum_acc[i], n));
        mm[i] = dq_sat32(dq_sdiv64_32_round(st->sum_mag[i], n));
    }
    mean_std(st->norm0_q16, st->sum_dnorm, st->sum_dnorm2, n, &st->norm_ref_q16, &st->sigma_norm_q16);
    if (st->n_dip > 0u) {
        mean_std(st->dip0_ba, st->sum_ddip, st->sum_ddip2, st->n_dip, &st->dip_ref_ba, &st->sigma_dip_ba);
    } else {
        st->dip_ref_ba = 0;
        st->sigma_dip_ba = 0;
    }
    if (s->dip_ref_fixed) st->dip_ref_ba = st->cfg.dip_ref_ba;
    floor_norm = dq_mul_s32_s32_shr(s->norm_floor_frac_q24, st->norm_ref_q16, 24);
    st->thr_norm_q16 = (st->sigma_norm_q16 > floor_norm) ? st->sigma_norm_q16 : floor_norm;
    st->thr_dip_ba = (st->sigma_dip_ba > st->cfg.dip_floor_ba) ? st->sigma_dip_ba : st->cfg.dip_floor_ba;
    st->nthr_norm_q16 = dq_mul_s32_s32_shr(s->n_sigma_q24, st->thr_norm_q16, 24);
    st->nthr_dip_ba = dq_mul_s32_s32_shr(s->n_sigma_q24, st->thr_dip_ba, 24);
    st->soft_norm_q16 = dq_mul_s32_s32_shr(s->soft_sigma_q24, st->thr_norm_q16, 24);
    st->soft_dip_ba = dq_mul_s32_s32_shr(s->soft_sigma_q24, st->thr_dip_ba, 24);
    calib_triad64(st->sum_acc, st->sum_mag, st->q);
    dq_rotmat(st->q, r);
    dq_rotate(r, am, st->acc_e_q16);
    for (i = 0; i < 3u; i++) {
        st->acc_e1_q16[i] = st->acc_e_q16[i];
        st->acc_e1_lo[i] = 0;
    }
    dq_rotate(r, mm, st->mag_e_q16);
    st->dpsi_lp_ba = 0;
    st->reject_us = 0;
    st->phase = PHASE_RUNNING;
}
