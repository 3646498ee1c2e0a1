/* detect.c — quasistatic test and magnetic-distortion detection (ALGORITHM.md §2–3).
 *
 * Ratios are never divided per sample: "dev/thr > n_sigma" is "|dev| > n_sigma·thr" with
 * n_sigma·thr precomputed at calibration; only when a test fires is n = floor(|dev|/thr)
 * needed for k = 1/n (a shift-and-subtract division, then a reciprocal table for n <= 64).
 */
#include "internal.h"

bool detect_quasistatic(const dipahrs_config_t *cfg, int32_t acc_norm_q16)
{
    /* | |a| − g | <= acc_tol  ⇔  g − tol <= |a| <= g + tol */
    return acc_norm_q16 >= cfg->qs_lo_q16 && acc_norm_q16 <= cfg->qs_hi_q16;
}

/* dq__ratio_quotient (internal.h; tests/test_core_det.py runs it in the det_helpers image):
 * floor(n / d) for the ratio of the test that fired (round 4, engineer B2): the same value as
 * dq_udiv32 (d = 0 and quotients >= 128 are delegated to it). d < 2^25: 64·d and 128·d fit 32
 * bits; n < 128·d: seven restoring steps, dd = 64·d, 32·d, ..., d (exact halvings, no variable
 * 32-bit shifts); dq_udiv32's 32-bit shift-and-subtract loop took ~1,900 cycles on the MSP430. */
uint32_t dq__ratio_quotient(uint32_t n, uint32_t d)
{
    unsigned i, q = 0;
    if (d == 0u || dq__geu32(d, (uint32_t)1 << 25)) return dq_udiv32(n, d);
#if defined(__MSP430__)
    {
        /* round 7 (engineer F): 128·d by seven RLA/RLC steps (clang 14 makes a long sequence of
         * a 32-bit doubling), the n >= 128·d test, then per step the halving of dd (64·d .. d),
         * CMP/SUBC (C = n >= dd), the conditional SUB/SUBC (which leaves C = 1) and RLC of the
         * carry into q: the same steps as the C below */
        uint16_t nl = (uint16_t)n, nh = (uint16_t)(n >> 16), dl = (uint16_t)d, dh = (uint16_t)(d >> 16), t;
        for (i = 0; i < 7u; i++) __asm__("rla %0\n\trlc %1" : "+r"(dl), "+r"(dh));
        if (dq__geu32(n, ((uint32_t)dh << 16) | dl)) return dq_udiv32(n, d);   /* quotient >= 128 */
        for (i = 0; i < 7u; i++) {
            __asm__("clrc\n\trrc %5\n\trrc %4\n\tcmp %4, %2\n\tmov %3, %1\n\tsubc %5, %1\n\tjnc 1f\n"
                    "\tsub %4, %2\n\tsubc %5, %3\n1:\n\trlc %0"
                    : "+r"(q), "=&r"(t), "+r"(nl), "+r"(nh), "+r"(dl), "+r"(dh));
        }
    }
#else
    uint32_t dd = d << 6;                                /* 64·d < 2^31 */
    if (n >= dd + dd) return dq_udiv32(n, d);            /* n >= 128·d: quotient >= 128 */
    for (i = 0; i < 7u; i++) {
        q += q;
        if (n >= dd) {
            n -= dd;
            q++;
        }
        dd >>= 1;                                        /* exact for 64·d .. 2·d */
    }
#endif
    return q;
}

detect_result_t detect_distortion(dipahrs_state_t *st, const int32_t m_w[3], uint32_t dt_us)
{
    /* strength |m_w| and dip asin(down·m̂) = asin(−û_z) in the tilt-corrected frame (down =
     * −e_z there): one unit vector, no rotation of 'down'. One division site for the ratio of
     * whichever test fired (same values as one per test, less flash). */
    detect_result_t r;
    int32_t uz, n = dq_vec3_unit_z(m_w, &uz);           /* dq_vec3_unit's |v| and u[2] */
    uint32_t adev, adip = 0, dev = 0, unit = 1;
    const unsigned pos = dq__gtz32(n);                   /* n > 0 */
    /* round 7 (engineer F): the unsigned compares as dq__geu32 (a > b <=> !(b >= a)) and the
     * magnitudes as dq__abs32w (qmath.h; the same values, shorter MSP430 code) */
    r.fired = DIPAHRS_FIRED_NONE;
    r.ratio_n = 0;
    r.norm_dev_q16 = n - st->norm_ref_q16;
    r.dip_dev_ba = INT32_MIN;
    if (pos) {
        r.dip_dev_ba = dq_asin_ba(-uz) - st->dip_ref_ba;   /* |u_z| <= 2^30: no overflow; 16-bit root (8e-5 rad) */
        adip = dq__abs32w(r.dip_dev_ba);
    }
    if (!st->settings.detection) return r;
    adev = dq__abs32w(r.norm_dev_q16);
    if (!dq__geu32((uint32_t)st->nthr_norm_q16, adev)) {                 /* strength (primary) */
        r.fired = DIPAHRS_FIRED_STRENGTH; dev = adev; unit = (uint32_t)st->thr_norm_q16;
    } else if (pos && !dq__geu32((uint32_t)st->nthr_dip_ba, adip)) {   /* dip */
        r.fired = DIPAHRS_FIRED_DIP; dev = adip; unit = (uint32_t)st->thr_dip_ba;
    } else if (dq__gtz32(st->cfg.gate_ba) && (!dq__geu32((uint32_t)st->soft_norm_q16, adev) ||
                                       !dq__geu32((uint32_t)st->soft_dip_ba, adip))) {
        uint32_t a = dq__abs32w(st->dpsi_lp_ba);              /* adip = 0 when n = 0 */
        if (!dq__geu32((uint32_t)st->cfg.gate_ba, a)) {
            uint32_t t;
            if (dq__geu32(st->reject_us, st->cfg.max_reject_us)) return r;   /* held too long: trust the field */
            t = st->reject_us + dt_us;                          /* saturated: a wrap is t < dt_us */
            st->reject_us = dq__geu32(t, dt_us) ? t : UINT32_MAX;
            r.fired = DIPAHRS_FIRED_HEADING; dev = a; unit = (uint32_t)st->cfg.gate_unit_ba;
        }
    }
    if (r.fired != DIPAHRS_FIRED_HEADING) st->reject_us = 0;
    if (r.fired != DIPAHRS_FIRED_NONE) r.ratio_n = dq__ratio_quotient(dev, unit);
    return r;
}

int32_t distortion_weight_q30(uint8_t fired, uint32_t ratio_n)
{
    /* k = 1 / max(1, floor(ratio)) (Eq. 19), Q30; at least 1 LSB */
    uint32_t k;
    if (fired == DIPAHRS_FIRED_NONE || ratio_n <= 1u) return DQ_ONE_Q30;
    k = (ratio_n <= 64u) ? dq_recip_q30[ratio_n] : dq_udiv32((uint32_t)1 << 30, ratio_n);
    return (k == 0u) ? 1 : (int32_t)k;
}
