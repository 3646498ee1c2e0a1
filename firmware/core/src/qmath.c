/* qmath.c — Q-format primitives (formats, rounding and saturation in dipahrs/qmath.h). */
#define DQ_QMATH_IMPL 1     /* the DQ_SHARED helpers of qmath.h are defined here on the MSP430 */
#include "dipahrs/qmath.h"

#include "dipahrs/qconst.h"   /* generated constants (scripts/gen_core.py) */

#define BA_PI_16       ((int32_t)1 << 27)

/* One 32-bit digit of a long division: floor((r·2^32 + n) / d) for r < d, d > 0, remainder to
 * *rem. 32 shift-and-subtract steps on a 33-bit remainder (its top bit kept in `carry`), shifts by
 * one only, no 64-bit arithmetic; with r = 0 the leading zero bits of n are skipped (one shift)
 * and n < d returns at once. */
static uint32_t dq__shsub32(uint32_t r, uint32_t n, uint32_t d, uint32_t *rem)
{
    uint32_t q = 0;
    unsigned i;
    if (r == 0u) {
        if (n < d) {                      /* the quotient digit is 0 (often the high word) */
            *rem = n;
            return 0u;
        }
        i = 32u - dq_bitlen32(n);         /* leading zero bits of n: steps that only shift */
        n <<= i;
    } else {
        i = 0;
    }
#if defined(__MSP430__)
    {
        /* round 6 (engineer B, wip/fset): the steps in assembly (~100 B instead of ~300, ~13
         * cycles a step): (r:n) shifted left as one 64-bit word (RLA/RLC; the carry out is the
         * 33-bit remainder's top bit), the quotient bits shifted into n's low end (after 32 − i
         * steps n holds the quotient: the same values as the C below) */
        uint16_t nl = (uint16_t)n, nh = (uint16_t)(n >> 16), rl = (uint16_t)r, rh = (uint16_t)(r >> 16);
        uint16_t cnt = (uint16_t)(32u - i);
        const uint16_t dl = (uint16_t)d, dh = (uint16_t)(d >> 16);
        (void)q;
        __asm__("1:\n\t"
                "rla %0\n\trlc %1\n\trlc %2\n\trlc %3\n\t"
                "jc 2f\n\t"
                "cmp %6, %3\n\tjlo 3f\n\tjne 2f\n\tcmp %5, %2\n\tjlo 3f\n"
                "2:\n\tsub %5, %2\n\tsubc %6, %3\n\tbis #1, %0\n"
                "3:\n\tdec %4\n\tjnz 1b"
                : "+r"(nl), "+r"(nh), "+r"(rl), "+r"(rh), "+r"(cnt)
                : "r"(dl), "r"(dh));
        *rem = ((uint32_t)rh << 16) | rl;
        return ((uint32_t)nh << 16) | nl;
    }
#else
    for (; i < 32u; i++) {
        bool carry = (r & 0x80000000u) != 0u;
        r = (r << 1) | (n >> 31);
        n <<= 1;
        q <<= 1;
        if (carry || r >= d) { r -= d; q |= 1u; }   /* carry: r·2 + bit >= 2^32 > d; wraps right */
    }
    *rem = r;
    return q;
#endif
}

uint32_t dq_udiv32(uint32_t n, uint32_t d)
{
    uint32_t r;
    if (d == 0u) return UINT32_MAX;
    return dq__shsub32(0u, n, d, &r);
}

/* two 32-bit digits: the high word, then the low word with the high word's remainder */
DQ_COLD uint64_t dq_udiv64_32(uint64_t n, uint32_t d)
{
    uint32_t r, qh, ql;
    if (d == 0u) return UINT64_MAX;
    qh = dq__shsub32(0u, (uint32_t)(n >> 32), d, &r);
    ql = dq__shsub32(r, (uint32_t)n, d, &r);
    return ((uint64_t)qh << 32) | ql;
}

DQ_COLD int64_t dq_sdiv64_32_round(int64_t n, uint32_t d)
{
#if defined(__MSP430__)
    /* round 7 (engineer F): the same steps on the four 16-bit words (little-endian: w[0] low):
     * |n| by INV/INC/ADC, + floor(d/2) by ADD/ADDC/ADC/ADC, the quotient's sign the same way */
    union { uint64_t u; uint16_t w[4]; } x;
    uint16_t hl = (uint16_t)d, hh = (uint16_t)(d >> 16);
    bool neg;
    x.u = (uint64_t)n;
    neg = x.w[3] >= 0x8000u;
#define DQ_NEG64_ "inv %0\n\tinv %1\n\tinv %2\n\tinv %3\n\tinc %0\n\tadc %1\n\tadc %2\n\tadc %3"
    if (neg) __asm__(DQ_NEG64_ : "+r"(x.w[0]), "+r"(x.w[1]), "+r"(x.w[2]), "+r"(x.w[3]));
    __asm__("clrc\n\trrc %5\n\trrc %4\n\tadd %4, %0\n\taddc %5, %1\n\tadc %2\n\tadc %3"
            : "+r"(x.w[0]), "+r"(x.w[1]), "+r"(x.w[2]), "+r"(x.w[3]), "+r"(hl), "+r"(hh));
    x.u = dq_udiv64_32(x.u, d);
    if (neg) __asm__(DQ_NEG64_ : "+r"(x.w[0]), "+r"(x.w[1]), "+r"(x.w[2]), "+r"(x.w[3]));
#undef DQ_NEG64_
    return (int64_t)x.u;
#else
    /* round 6: |n| + d/2 on the two 32-bit words (carry by compare), the same values as the
     * 64-bit form (|n| + d/2 < 2^64: no wrap for |n| <= 2^63) */
    uint64_t u = (uint64_t)n, q;
    uint32_t lo = (uint32_t)u, hi = (uint32_t)(u >> 32), h = d >> 1;
    bool neg = (hi & 0x80000000u) != 0u;
    if (neg) {                                    /* 0 − u: ~u + 1 */
        lo = 0u - lo;
        hi = ~hi + ((lo == 0u) ? 1u : 0u);
    }
    lo += h;
    if (lo < h) hi++;
    q = dq_udiv64_32(((uint64_t)hi << 32) | lo, d);
    return neg ? -(int64_t)q : (int64_t)q;
#endif
}

/* floor(sqrt(x)), x in 0..2^64 - 1, exact (cold: calib_finish's sigma, once). Integer Newton
 * from above on the 32-bit root: r0 = 2^c - 1 with c = ceil(bl/2) (x < 2^bl), so r0 >= floor(sqrt(x));
 * with q = floor(x / r) (dq_udiv64_32) the step r <- floor((r + q) / 2) = q + (r - q)/2 decreases
 * strictly while q < r and keeps r >= floor(sqrt(x)); it stops at q >= r (x >= r^2), i.e. at
 * r = floor(sqrt(x)). No 33-bit sum; a quotient of 2^32 or more (xh >= r: x near 2^64) is a stop. The same
 * code on every target (round 6: replaced a bit-by-bit root of the same values, ~360 B on the
 * MSP430, and a private copy in calib.c). */
DQ_COLD uint32_t dq_isqrt64(uint64_t x)
{
    uint32_t xh = (uint32_t)(x >> 32), xl = (uint32_t)x, r;
    unsigned bl = dq_bitlen64(xh, xl);
    if (bl == 0u) return 0u;
    r = UINT32_MAX >> (32u - ((bl + 1u) >> 1));
    for (;;) {
        uint32_t q;
        if (xh >= r) return r;                      /* x >= r·2^32: q >= 2^32 > r */
        q = (uint32_t)dq_udiv64_32(x, r);
        if (q >= r) return r;
        r = q + ((r - q) >> 1);
    }
}

int32_t dq_invsqrt_q30(int32_t x)
{
    uint32_t i = ((uint32_t)x >> 22);
    uint16_t sd;
    int32_t z, t;
    i = (i < 64u) ? 0u : ((i > 255u) ? 191u : i - 64u);
    sd = dq_invsqrt_seed[i];
    /* first Newton step from z0 = seed·2^15 (seed < 2^15): z0·z0 rounded by 2^30 is seed²
     * exactly, and z0·h rounded by 2^30 is the Q15 product h·seed — the same values from one
     * 16×16 and one 32×16 product instead of two 32×32 ones (straight-line: no loop) */
    t = dq_mul_s32_s32_q30(x, (int32_t)dq_mul_u16(sd, sd));
    z = dq_mul_s32_s16_q15(3 * ((int32_t)1 << 29) - 2 * t, (int16_t)sd);
    t = dq_mul_s32_s32_q30(x, dq_mul_s32_s32_q30(z, z));
    return dq_mul_s32_s32_q30(z, 3 * ((int32_t)1 << 29) - 2 * t);
}

#if DQ_VEC_ASM   /* the F1611 (round 5, engineer E): msp430/vec_msp430.S, the same values */
#define vec16(v, u, want_norm) dq__msp430_vec16((v), (u), (want_norm) ? 1u : 0u)
#else
static int32_t vec16(const int32_t v[3], int32_t *u, bool want_norm);
#endif

/* Shift helpers of unit_n and vec16 (round 3, engineer C): on the MSP430 one-bit steps in
 * inline assembly (clang 14 makes helper calls of variable 32-bit shifts and of dq_bitlen32's
 * constant ones). bitlen_w: the bit length of m (0 for 0), by a 16-bit loop on the nonzero
 * high or low word. shl_w: x·2^n for n <= 31 (no overflow: the callers' bounds). rshr_w:
 * floor((x + 2^(n−1)) / 2^n) for 1 <= n <= 31 and x < 2^31 (rounded half up). */
static unsigned bitlen_w(uint32_t m)
{
    uint16_t x = (uint16_t)(m >> 16);
    unsigned bl = 16u;
    if (x == 0u) { x = (uint16_t)m; bl = 0u; }
    if (x == 0u) return 0u;
#if defined(__MSP430__)
    __asm__("1:\n\tinc %0\n\tclrc\n\trrc %1\n\tjnz 1b" : "+r"(bl), "+r"(x));
#else
    while (x != 0u) { x >>= 1; bl++; }
#endif
    return bl;
}

/* (round 7: also unit_n's 2^(30−k) operand scalings, n <= 2, on every build) */
static uint32_t shl_w(uint32_t x, unsigned n)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)x, hi = (uint16_t)(x >> 16);
    for (; n != 0u; n--) __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    return ((uint32_t)hi << 16) | lo;
#else
    return x << n;
#endif
}

static uint32_t rshr_w(uint32_t x, unsigned n)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)x, hi = (uint16_t)(x >> 16);
    for (n--; n != 0u; n--) __asm__("clrc\n\trrc %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    __asm__("add #1, %0\n\tadc %1\n\tclrc\n\trrc %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    return ((uint32_t)hi << 16) | lo;
#else
    return ((x >> (n - 1u)) + 1u) >> 1;
#endif
}

/* Unit vector of an n-component vector (n = 2, 3, 4); see dq_vec3_unit. Returns |v|. u_i is
 * written for i >= i0 only (round 4, engineer B2: detect_distortion needs u_z alone; the other
 * products are skipped, the written values are the same). */
static int32_t unit_n(const int32_t *v, int32_t *u, unsigned n, unsigned i0)
{
    uint32_t m = 0;
    int32_t w[4], z, norm;
    int64_t n2s = 0;
    int32_t n2x;
    unsigned i, k;
    int s;
    for (i = 0; i < n; i++) m |= dq__abs32w(v[i]);   /* bit length of the OR = of the max */
    if (m == 0u) {
        for (i = 0; i < n; i++) u[i] = 0;
        return 0;
    }
    s = 29 - (int)bitlen_w(m);                    /* max |w_i| in [2^28, 2^29] */
#if DQ_DET_ASM
    /* the shift, the exact sum and its rounding shift in assembly (msp430/det_msp430.S; for
     * s >= 0 the shift too: word move + unrolled RLA/RLC steps): bit 31 flags k = 29 */
    {
        uint32_t r;
        (void)n2s;
        if (s >= 0) {
            r = dq__msp430_unit_w(v, w, n, (unsigned)s);
        } else {
            for (i = 0; i < n; i++) w[i] = dq_shift32(v[i], s);
            r = dq__msp430_unit_w(w, w, n, 0u);
        }
        n2x = (int32_t)(r & 0x7FFFFFFFu);
        k = ((r & 0x80000000u) != 0u) ? 29u : 28u;
    }
#else
    for (i = 0; i < n; i++) {
        /* s >= 0 cannot saturate (|v_i|·2^s <= 2^29): a plain left shift, as dq_shift32 gives */
        w[i] = (s >= 0) ? dq_u2s32(shl_w((uint32_t)v[i], (unsigned)s)) : dq_shift32(v[i], s);
        n2s += dq_mul_s32_s32_s64(w[i], w[i]);    /* exact, in [2^56, 2^60] */
    }
    /* n2x = n2s / 2^30 (k = 29) or n2s / 2^28 (k = 28), rounded, in [2^28, 2^30] */
    /* (n2s + 2^(k-1)) / 2^k' >= 0 and < 2^31: dq_u64_shr_to_u32 is the floor shift */
    if (n2s >= ((int64_t)1 << 58)) { n2x = (int32_t)dq_u64_shr_to_u32((uint64_t)(n2s + ((int64_t)1 << 29)), 30u); k = 29u; }
    else { n2x = (int32_t)dq_u64_shr_to_u32((uint64_t)(n2s + ((int64_t)1 << 27)), 28u); k = 28u; }
#endif
    z = dq_invsqrt_q30(n2x);
    /* the shift-by-k products as Q30 products of 2w (k = 29) or 4w (k = 28), the same
     * values: floor((w·z + 2^(k−1)) / 2^k) = floor((2^(30−k)·w·z + 2^29) / 2^30). The
     * operands fit: |w_i| <= 2^29, and k = 28 means n2s < 2^58, so |w_i| < 2^29. The MSP430
     * has no barrel shifter: the Q30 product's constant shifts are a few instructions, the
     * general-shift product's variable ones are helper calls. */
    /* round 7 (engineer F): one loop for both k, the scalings as shl_w (RLA/RLC steps on the
     * MSP430): 2w and 2·n2x (k = 29), 4w and n2x (k = 28) */
    {
        const unsigned c = (k == 29u) ? 1u : 2u;
        for (i = i0; i < n; i++) u[i] = dq_mul_s32_s32_q30(dq_u2s32(shl_w((uint32_t)w[i], c)), z);
        /* norm = floor((n2x·z + 2^(k−1)) / 2^k); 2·n2x fits unless n2x = 2^30 (then general) */
        norm = (k == 29u && n2x >= DQ_ONE_Q30) ? dq_mul_s32_s32_shr(n2x, z, 29u)
                                                : dq_mul_s32_s32_q30(dq_u2s32(shl_w((uint32_t)n2x, 2u - c)), z);
    }
    /* norm >= 0: dq_shift32(norm, −s) (s <= 28) */
    return (s > 0) ? (int32_t)rshr_w((uint32_t)norm, (unsigned)s) : dq_shift32(norm, -s);
}

int32_t dq_vec3_unit(const int32_t v[3], int32_t u[3]) { return unit_n(v, u, 3u, 0u); }

int32_t dq_vec2_unit(int32_t x, int32_t y, int32_t *ux, int32_t *uy)
{
    int32_t v[2], u[2], r;
    v[0] = x;
    v[1] = y;
    r = unit_n(v, u, 2u, 0u);
    *ux = u[0];
    *uy = u[1];
    return r;
}

/* Near-unit fast path (engineer C): x = |q|² = dot3(q_0..2) + q_3² (Q30, two roundings, as
 * uint32: both terms are >= 0), scaled by 4^k (k <= 2) while below 2^29 — propagate hands over
 * q ⊗ p with p in Q28 (|q| ≈ 1/4); if then |x − 1| < 2^-14, one Newton step of 1/√x from 1:
 * z = 1 + (1 − x)/2 (Q30, rounded), out_i = (q_i·2^k)·z (Q30 products). The step leaves
 * | |out| − 1 | <= (3/8)(x − 1)² + rounding (x's LSB is 4^k/2^30) < 1e-8; every other input
 * takes the full block-normalised path (unit_n). */
void dq_quat_normalize(const int32_t in[4], int32_t out[4])
{
#if defined(__MSP430__)
    /* round 7 (engineer F): the same steps on the two 16-bit words: the sum by ADD/ADDC, the
     * 4^k scaling by RLA/RLC pairs on the high word's test (x < 2^29 <=> hi < 2^13), the window
     * [2^30 − 65535, 2^30 + 65535] as hi = 2^14 or (hi = 2^14 − 1 and lo != 0), z = 2^30 +
     * floor((2^30 − x + 1) / 2) by SUB/SUBC, ADD/ADC and RRA/RRC, in_i·2^k by RLA/RLC steps */
    uint32_t x = (uint32_t)dq_dot3_q30(in, in);
    uint16_t lo = (uint16_t)x, hi = (uint16_t)(x >> 16);
    unsigned i, k = 0;
    {
        uint32_t y = (uint32_t)dq_mul_s32_s32_q30(in[3], in[3]);
        __asm__("add %2, %0\n\taddc %3, %1" : "+r"(lo), "+r"(hi) : "r"((uint16_t)y), "r"((uint16_t)(y >> 16)));
    }
    while (hi < 0x2000u && k < 2u) {
        __asm__("rla %0\n\trlc %1\n\trla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
        k++;
    }
    if (hi == 0x4000u || (hi == 0x3FFFu && lo != 0u)) {
        int32_t z;
        uint16_t zl = 0u, zh = 0x4000u;                 /* 2^30 − x (|.| <= 65535), + 1, / 2, + 2^30 */
        __asm__("sub %2, %0\n\tsubc %3, %1\n\tadd #1, %0\n\tadc %1\n\trra %1\n\trrc %0\n\tadd #0x4000, %1"
                : "+r"(zl), "+r"(zh) : "r"(lo), "r"(hi));
        z = (int32_t)(((uint32_t)zh << 16) | zl);
        for (i = 0; i < 4u; i++) {
            uint16_t ql = (uint16_t)(uint32_t)in[i], qh = (uint16_t)((uint32_t)in[i] >> 16);
            unsigned j;
            for (j = k; j != 0u; j--) __asm__("rla %0\n\trlc %1" : "+r"(ql), "+r"(qh));
            out[i] = dq_mul_s32_s32_q30(dq_u2s32(((uint32_t)qh << 16) | ql), z);   /* in == out is fine */
        }
        return;
    }
#else
    uint32_t x = (uint32_t)dq_dot3_q30(in, in) + (uint32_t)dq_mul_s32_s32_q30(in[3], in[3]);
    unsigned i, k = 0;
    while (x < ((uint32_t)1 << 29) && k < 2u) { x <<= 2; k++; }
    if (x - (uint32_t)(DQ_ONE_Q30 - 65535) < 131071u) {       /* x in [2^30 − 65535, 2^30 + 65535] */
        int32_t z = DQ_ONE_Q30 + dq_shift32(DQ_ONE_Q30 - (int32_t)x, -1);
        for (i = 0; i < 4u; i++) out[i] = dq_mul_s32_s32_q30(dq_u2s32((uint32_t)in[i] << k), z);   /* in == out is fine */
        return;
    }
#endif
    if (unit_n(in, out, 4u, 0u) == 0 && (out[0] | out[1] | out[2] | out[3]) == 0) {
        out[0] = DQ_ONE_Q30;
    }
}

int32_t dq_dot3_q30(const int32_t a[3], const int32_t b[3]) { return dq_sum_q30(a, b, 3u, 0u); }

int32_t dq_dot3_mixed(const int32_t a_q30[3], const int32_t v[3]) { return dq_dot3_q30(a_q30, v); }

#define M30(a, b) ((int64_t)dq_mul_s32_s32_q30((a), (b)))

/* The quaternion products as four 4-term sums with one rounding each (dq_sum_q30): b's
 * components permuted per output, the signs as a mask (bit i: term i subtracted). */
static void quat_sums(const int32_t a[4], const int32_t b[4], const uint8_t neg[4], int32_t out[4])
{
#if defined(DIPAHRS_MUL_ASM) && DIPAHRS_MUL_ASM
    /* MSP430 MPY16: the four sums in one assembly routine (mul.h; b's permutations walked
     * in place, no copies) -- the same values */
    dq__msp430_quat_sums(a, b, neg, out);
#else
    /* one inlined dq_sum_q30 in a loop over the permuted copies (four inlined copies cost
     * 1.2 KB of MSP430 flash) */
    int32_t p1[4], p2[4], p3[4], o[4];
    const int32_t *bp[4];
    unsigned i;
    p1[0] = b[1]; p1[1] = b[0]; p1[2] = b[3]; p1[3] = b[2];
    p2[0] = b[2]; p2[1] = b[3]; p2[2] = b[0]; p2[3] = b[1];
    p3[0] = b[3]; p3[1] = b[2]; p3[2] = b[1]; p3[3] = b[0];
    bp[0] = b; bp[1] = p1; bp[2] = p2; bp[3] = p3;
    for (i = 0; i < 4u; i++) o[i] = dq_sum_q30(a, bp[i], 4u, neg[i]);
    out[0] = o[0]; out[1] = o[1]; out[2] = o[2]; out[3] = o[3];
#endif
}

void dq_quat_mul(const int32_t a[4], const int32_t b[4], int32_t out[4])
{
    /* w: a0b0 − a1b1 − a2b2 − a3b3, x: a0b1 + a1b0 + a2b3 − a3b2,
     * y: a0b2 − a1b3 + a2b0 + a3b1, z: a0b3 + a1b2 − a2b1 + a3b0 */
    static const uint8_t neg[4] = {0x0Eu, 0x08u, 0x02u, 0x04u};
    quat_sums(a, b, neg, out);
}

void dq_quat_mul_conj(const int32_t a[4], const int32_t b[4], int32_t out[4])
{
    /* round 7 (engineer F): the saturated negations as one loop of dq__neg32w (INV/INC/ADC on
     * the MSP430), INT32_MIN -> INT32_MAX; the same values */
    int32_t bc[4];
    unsigned i;
    bc[0] = b[0];
    for (i = 1; i < 4u; i++) {
        const uint32_t v = (uint32_t)b[i];
        bc[i] = (v == 0x80000000u) ? INT32_MAX : dq_u2s32(dq__neg32w(v));
    }
    dq_quat_mul(a, bc, out);
}

/* The nine Q30 products, then the entries in int64 saturated to int32. For a unit q (|q|² < 1.5)
 * every entry is within int32 and the saturation never acts: computed modulo 2^32 (uint32,
 * two's complement) the entries are the same bits, without the int64 sums (2.2 KB of MSP430
 * flash and ~1,500 cycles). Round 6 (engineer B, wip/fset): the nine products and the nine
 * entries as two table-driven loops (the same products, the same sums modulo 2^32, the same
 * bits): 1,026 -> ~200 B of MSP430 flash; dq_rotmat is off the per-sample path (calibration
 * finish, TRIAD near upside down, lp_follow's large-step fallback). */
void dq_rotmat(const int32_t q[4], int32_t r[9])
{
    /* P_k = q_i·q_j (Q30, rounded half up), i = pq[k] >> 4, j = pq[k] & 15:
     * xx yy zz xy xz yz wx wy wz */
    static const uint8_t pq[9] = {0x11u, 0x22u, 0x33u, 0x12u, 0x13u, 0x23u, 0x01u, 0x02u, 0x03u};
    /* entry k from P_a and P_b (a = ab[k] & 15, b = ab[k] >> 4): t = P_a + P_b, or P_a − P_b
     * when bit k of DQ_ROTMAT_SUB is set; r_k = 2t off the diagonal, 2^30 − 2t on it (k = 0, 4, 8):
     * r0 = 1 − 2(yy + zz), r1 = 2(xy − wz), r2 = 2(xz + wy), r3 = 2(xy + wz), r4 = 1 − 2(xx + zz),
     * r5 = 2(yz − wx), r6 = 2(xz − wy), r7 = 2(yz + wx), r8 = 1 − 2(xx + yy) */
    static const uint8_t ab[9] = {0x21u, 0x83u, 0x74u, 0x83u, 0x20u, 0x65u, 0x74u, 0x65u, 0x10u};
#define DQ_ROTMAT_SUB 0x62u
    uint32_t p[9];
    unsigned k, sub = DQ_ROTMAT_SUB;
    for (k = 0; k < 9u; k++) p[k] = (uint32_t)dq_mul_s32_s32_q30(q[pq[k] >> 4], q[pq[k] & 15u]);
    /* round 7 (engineer F): the sums modulo 2^32 as dq__add32w / dq__neg32w (ADD/ADDC, INV/INC/ADC
     * on the MSP430), the subtraction mask shifted per entry: the same bits */
    for (k = 0; k < 9u; k++, sub >>= 1) {
        uint32_t b = p[ab[k] >> 4], t;
        if ((sub & 1u) != 0u) b = dq__neg32w(b);
        t = dq__add32w(p[ab[k] & 15u], b);
        t = dq__add32w(t, t);
        if ((k & 3u) == 0u) t = dq__add32w((uint32_t)DQ_ONE_Q30, dq__neg32w(t));
        r[k] = dq_u2s32(t);
    }
#undef DQ_ROTMAT_SUB
}

void dq_rotate(const int32_t r[9], const int32_t v[3], int32_t out[3])
{
    int32_t o0 = dq_sum_q30(r, v, 3u, 0u);
    int32_t o1 = dq_sum_q30(r + 3, v, 3u, 0u);
    int32_t o2 = dq_sum_q30(r + 6, v, 3u, 0u);
    out[0] = o0; out[1] = o1; out[2] = o2;
}

void dq_rotate_t(const int32_t r[9], const int32_t v[3], int32_t out[3])
{
    int32_t c[3], o[3];
    unsigned i;
    for (i = 0; i < 3u; i++) {
        c[0] = r[i]; c[1] = r[3u + i]; c[2] = r[6u + i];
        o[i] = dq_sum_q30(c, v, 3u, 0u);
    }
    out[0] = o[0]; out[1] = o[1]; out[2] = o[2];
}

/* asin(s) for |s| <= sin(π/16), Q30 rad: s·(1 + s²/6 + 3s⁴/40 + 5s⁶/112 + 35s⁸/1152). */
static int32_t asin_small_q30(int32_t s)
{
    int32_t s2 = dq_mul_s32_s32_q30(s, s);
    int32_t p = DQ_ASIN_C9;                           /* 35/1152 */
    p = dq_mul_s32_s32_q30(p, s2) + DQ_ASIN_C7;          /* 5/112 */
    p = dq_mul_s32_s32_q30(p, s2) + DQ_ASIN_C5;          /* 3/40 */
    p = dq_mul_s32_s32_q30(p, s2) + DQ_ASIN_C3;          /* 1/6 */
    p = dq_mul_s32_s32_q30(p, s2) + DQ_ONE_Q30;
    return dq_mul_s32_s32_q30(p, s);
}

int32_t dq_atan2_ba(int32_t y, int32_t x)
{
    int32_t c, s, t, cb, sb, th, base;
    uint32_t off = 0u;
    bool neg = false, swap = false;
    if (x == 0 && y == 0) return 0;
    (void)dq_vec2_unit(x, y, &c, &s);
    if (c < 0) { c = -c; s = -s; off = 0x80000000u; }
    if (s < 0) { s = -s; neg = true; }
    if (s > c) { t = c; c = s; s = t; swap = true; }
    if (s > dq_mul_s32_s32_q30(c, DQ_TAN_PI_8_Q30)) {
        cb = DQ_COS_3PI_16_Q30; sb = DQ_SIN_3PI_16_Q30; base = 3 * BA_PI_16;
    } else {
        cb = DQ_COS_PI_16_Q30; sb = DQ_SIN_PI_16_Q30; base = BA_PI_16;
    }
    t = dq_mul_s32_s32_q30(s, cb) - dq_mul_s32_s32_q30(c, sb);   /* sin(θ − β) */
    th = base + dq_mul_s32_s32_q31(asin_small_q30(t), DQ_TWO_OVER_PI_Q31);
    if (swap) th = ((int32_t)1 << 30) - th;
    return dq_u2s32(off + (neg ? (0u - (uint32_t)th) : (uint32_t)th));
}

void dq_sincos_ba(int32_t a, int32_t *c_q30, int32_t *s_q30)
{
    uint32_t ua = (uint32_t)a;
    uint32_t n = ((ua + ((uint32_t)1u << 27)) >> 28) & 15u;
    int32_t r = dq_u2s32(ua - (n << 28));
    int32_t rr = dq_mul_s32_s32_q30(r, DQ_PI_OVER_2_Q30);       /* rad, |rr| <= π/16 */
    int32_t r2 = dq_mul_s32_s32_q30(rr, rr);
    int32_t p, sr, cr;
    p = DQ_SIN_C7;                                            /* −1/5040 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_SIN_C5;                /* 1/120 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_SIN_C3;               /* −1/6 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_ONE_Q30;
    sr = dq_mul_s32_s32_q30(p, rr);
    p = DQ_COS_C8;                                            /* 1/40320 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_COS_C6;                /* −1/720 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_COS_C4;                /* 1/24 */
    p = dq_mul_s32_s32_q30(p, r2) + DQ_COS_C2;                /* −1/2 */
    cr = dq_mul_s32_s32_q30(p, r2) + DQ_ONE_Q30;
    *c_q30 = dq_mul_s32_s32_q30(cr, dq_cos_pi8[n]) - dq_mul_s32_s32_q30(sr, dq_sin_pi8[n]);
    *s_q30 = dq_mul_s32_s32_q30(sr, dq_cos_pi8[n]) + dq_mul_s32_s32_q30(cr, dq_sin_pi8[n]);
}

/* ---- measurement: fast trigonometry (engineer C) ----------------------------------------- */

/* (round 4, engineer C2: with DQ_MEAS_ASM the whole of dq_atan2_fast_ba below -- frac24,
 * mul_u17 and the products included -- is msp430/meas_msp430.S, the same values) */
#if !DQ_MEAS_ASM
/* floor(n·2^24 / d) for 0 <= 2·n < d < 2^30: restoring division, 24 quotient bits (the
 * remainder stays below d, so 2·n never overflows); the first bit (weight 2^23) is 0 for
 * n/d < 1/2 (atan2's t < 3/7) and its step is only the shift (round 3: 23 steps). On the
 * MSP430 the same loop in a few instructions per bit (clang 14's 32-bit compare-and-shift
 * code took ~85 cycles a bit). */
static uint32_t frac24(uint32_t n, uint32_t d)
{
#if defined(__MSP430__)
    uint16_t nl = (uint16_t)n, nh = (uint16_t)(n >> 16), ql = 0u, qh = 0u, cnt = 23u;
    const uint16_t dl = (uint16_t)d, dh = (uint16_t)(d >> 16);
    __asm__("rla %0\n\trlc %1\n"
            "1:\n\t"
            "rla %0\n\trlc %1\n\trla %2\n\trlc %3\n\t"
            "cmp %6, %1\n\tjlo 3f\n\tjne 2f\n\tcmp %5, %0\n\tjlo 3f\n"
            "2:\n\tsub %5, %0\n\tsubc %6, %1\n\tbis #1, %2\n"
            "3:\n\tdec %4\n\tjnz 1b"
            : "+r"(nl), "+r"(nh), "+r"(ql), "+r"(qh), "+r"(cnt)
            : "r"(dl), "r"(dh));
    return ((uint32_t)qh << 16) | ql;
#else
    uint32_t q = 0;
    unsigned i;
    n <<= 1;                                        /* the first step: 2·n < d, bit 0 */
    for (i = 0; i < 23u; i++) {
        n <<= 1;
        q <<= 1;
        if (n >= d) { n -= d; q |= 1u; }
    }
    return q;
#endif
}

/* P(u) ≈ (atan(t)/t − 1)/u on u = t² in [0, 9/49], Q30 (weighted fit, max |t·u·ΔP| 7e-9) */
#define ATF_A0 (-357906014L)
#define ATF_A1 214386406L
#define ATF_A2 (-147829618L)
#define ATF_A3 82962426L

/* Q30 × Q17 (int16) → Q30: mul_s32_s16_q15 gives Q32, rounded again by 4 (= rshr by 2: |·| < 2^29).
 * On the MSP430 (engineer G) the same value inline on the MPY for 0 <= u < 2^15, |p| < 2^29 (the
 * Horner values here: no saturation, no sign correction for u): one MPY, one MACS, a carry chain. */
#if DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
#if DIPAHRS_MUL_IRQ_SAFE                       /* as mul.h's (undefined at its end) */
#define G__IRQ_SAVE() dq__irqstate_t g__sr = dq__irq_save()
#define G__IRQ_RESTORE() dq__irq_restore(g__sr)
#else
#define G__IRQ_SAVE() ((void)0)
#define G__IRQ_RESTORE() ((void)0)
#endif
#endif

DQ_FORCE_INLINE int32_t mul_u17(int32_t p, int16_t u)
{
#if DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
    /* MPY p_l·u, then RES ← high word, MACS p_h·u: H = high(p_l·u) + p_h·u (u >= 0: no sign
     * correction); Y = H·2^16 + low + 2^14, bits 15..46 of Y, + 2, two arithmetic right shifts */
    uint16_t l, hlo, hhi;
    G__IRQ_SAVE();
    DQ__MPY = (uint16_t)(uint32_t)p;
    DQ__OP2 = (uint16_t)u;
    l = DQ__RESLO;
    DQ__RESLO = DQ__RESHI;
    DQ__RESHI = 0;
    DQ__MACS = (uint16_t)((uint32_t)p >> 16);
    DQ__OP2 = (uint16_t)u;
    hlo = DQ__RESLO;
    hhi = DQ__RESHI;
    G__IRQ_RESTORE();
    __asm__("add #0x4000, %0\n\tadc %1\n\tadc %2\n\trla %0\n\trlc %1\n\trlc %2\n\t"
            "add #2, %1\n\tadc %2\n\trra %2\n\trrc %1\n\trra %2\n\trrc %1"
            : "+r"(l), "+r"(hlo), "+r"(hhi));
    return dq__join(hhi, hlo);
#else
    return dq_asr32(dq_mul_s32_s16_q15(p, u) + 2, 2u);
#endif
}

static const int32_t atf_a[3] = {ATF_A2, ATF_A1, ATF_A0};

int32_t dq_atan2_fast_ba(int32_t y, int32_t x)
{
    unsigned k;
    uint32_t ax = dq_abs32(x), ay = dq_abs32(y), num, den, t, th;
    bool swap, rot = false;
    int16_t u17;
    int32_t p, t30, r30;
    if (ax == 0u && ay == 0u) return 0;
    swap = ay > ax;
    num = swap ? ax : ay;
    den = swap ? ay : ax;                           /* 0 <= num <= den, den > 0 */
    while (den >= ((uint32_t)1 << 28)) { num >>= 1; den >>= 1; }     /* den < 2^28 (floor) */
#if defined(__MSP430__)
    {
        /* 5·num as two RLA/RLC steps and an add (clang 14 calls the 32-bit multiply helper) */
        uint16_t l, h;
        __asm__("mov %2, %0\n\tmov %3, %1\n\trla %0\n\trlc %1\n\trla %0\n\trlc %1\n\t"
                "add %2, %0\n\taddc %3, %1"
                : "=&r"(l), "=&r"(h) : "r"((uint16_t)num), "r"((uint16_t)(num >> 16)));
        t = ((uint32_t)h << 16) | l;
    }
#else
    t = (num << 2) + num;
#endif
    if (t > (den << 1)) {          /* 5·num > 2·den (< 2^31) */                      /* atan(n/d) = π/4 − atan((d−n)/(d+n)) */
        uint32_t n2 = den - num;
        den += num;                                 /* < 2^29 */
        num = n2;
        rot = true;
    }
    t = frac24(num, den);                           /* Q24, < 3/7 */
    {
        uint16_t t17 = (uint16_t)(t >> 7);          /* Q17, < 2^16 */
        u17 = (int16_t)(dq_mul_u16(t17, t17) >> 17);   /* u = t², Q17 (< 2^15) */
    }
    /* Horner: p ← p·u + a_k, each p·u = mul_s32_s16_q15(p, u17) / 4 (Q30 × Q17 → Q32 → Q30) */
    p = (int32_t)ATF_A3;
    for (k = 0; k < 4u; k++) {
        p = mul_u17(p, u17);
        if (k < 3u) p += atf_a[k];
    }
    t30 = (int32_t)(t << 6);
    r30 = t30 + dq_mul_s32_s32_q30(t30, p);                     /* atan, Q30 rad */
    th = (uint32_t)dq_mul_s32_s32_q31(r30, DQ_TWO_OVER_PI_Q31);  /* BA, in [0, 2^29] */
    if (rot) th = ((uint32_t)1 << 29) - th;
    if (swap) th = ((uint32_t)1 << 30) - th;
    if (x < 0) th = 0x80000000u - th;
    if (y < 0) th = 0u - th;
    return dq_u2s32(th);
}
#endif /* !DQ_MEAS_ASM */

/* ---- measurement, round 2 (engineer G) ---------------------------------------------------- */

/* Direction-only unit vector (engineer G's interface; round 3, engineer C: the 16-bit
 * mantissas of vec16, no norm). Zero vector: u = 0, returns 0; else returns 1. */
int dq_vec3_dir(const int32_t v[3], int32_t u[3]) { return (int)vec16(v, u, false); }

/* dq_asin_ba: asin(s) as a binary angle, s in Q30 clamped to [−1, 1], with a 16-bit √(1 − s²)
 * (engineer G; the runtime dip of detect.c and the calibration's dip reference share it, so
 * their errors cancel in dip_dev; was dq_invsqrt_q30's root, 3e-6 rad). t = 2^30 − round(s²/2^30) (Q30);
 * t = 0 → c = 0; else t·4^h in [2^28, 2^30) (h doublings), m16 = floor(t·4^h / 2^14) (in
 * [2^14, 2^16); 2^16 − 1 for t = 2^30), c = floor(m16·dq_invsqrt_u16(m16) / 2^h) (√t in Q30 to 1.5e-4 relative: the
 * 16-bit inverse root and m16's truncation), then dq_atan2_fast_ba(s, c) (ratio only). The
 * relative error ε of c moves the angle by ε·|s|·c ≤ ε/2: max error 8e-5 rad (tested). */
int32_t dq_asin_ba(int32_t s)
{
    int32_t t;
    uint32_t c = 0;
    unsigned h = 0;
    /* s outside [−2^30, 2^30]  <=>  s + 2^30 (mod 2^32) > 2^31: one unsigned compare (round 7) */
    if (!dq__geu32(0x80000000u, dq__add32w((uint32_t)s, (uint32_t)DQ_ONE_Q30))) s = (s < 0) ? -DQ_ONE_Q30 : DQ_ONE_Q30;
    t = DQ_ONE_Q30 - dq_mul_s32_s32_q30(s, s);
    if (dq__gtz32(t)) {                                            /* t > 0 */
        uint16_t m16;
#if defined(__MSP430__)
        /* round 7 (engineer F): the doublings and floor(t·4^h / 2^14) as RLA/RLC pairs on the
         * two words (the same values: t·4^h < 2^31, and 2^16 − 1 for t = 2^30) */
        uint16_t lo = (uint16_t)t, hi = (uint16_t)((uint32_t)t >> 16);
#define DQ_ASIN_X4 "rla %0\n\trlc %1\n\trla %0\n\trlc %1"
        while (hi < 0x1000u) { __asm__(DQ_ASIN_X4 : "+r"(lo), "+r"(hi)); h++; }
        if (hi >= 0x4000u) m16 = 65535u;
        else { __asm__(DQ_ASIN_X4 : "+r"(lo), "+r"(hi)); m16 = hi; }
#undef DQ_ASIN_X4
        c = dq_mul_u16(m16, dq_invsqrt_u16(m16));                  /* <= 2^30 */
        lo = (uint16_t)c;
        hi = (uint16_t)(c >> 16);
        for (; h != 0u; h--) __asm__("clrc\n\trrc %1\n\trrc %0" : "+r"(lo), "+r"(hi));
        c = ((uint32_t)hi << 16) | lo;
#else
        uint32_t tu = (uint32_t)t;
        while (tu < ((uint32_t)1 << 28)) { tu += tu; tu += tu; h++; }
        /* floor(t / 2^14), 2^16 − 1 for t = 2^30 (s = 0) */
        m16 = (tu >= ((uint32_t)1 << 30)) ? 65535u : (uint16_t)((tu << 2) >> 16);
        c = dq_mul_u16(m16, dq_invsqrt_u16(m16));                  /* <= 2^30 */
        c >>= h;
#endif
    }
    return dq_atan2_fast_ba(s, (int32_t)c);
}

/* ---- rotations, round 3: Q15 matrices and 16-bit rotations (engineer B, wip/rot3) --------- */

/* the portable C (the host; the MSP430 builds call the assembly: qmath.h's macros) */
#if !DQ_ROT_ASM
/* sat16(floor((x + 2^(n−1)) / 2^n)) */
static int16_t rnd_sat16(int32_t x, unsigned n)
{
    int32_t r = dq_rshr32(x, n);
    return (int16_t)((r > INT16_MAX) ? INT16_MAX : ((r < INT16_MIN) ? INT16_MIN : r));
}

/* floor((h + 2^14) / 2^15) of a half entry (|h| <= 2^29 + 2^17: fits int16) */
static int16_t fin14(uint32_t h)
{
    return (int16_t)dq_asr32(dq_u2s32(h + 0x4000u), 15u);
}

/* a 16-bit word as int16 (two's complement, well defined) */
static int16_t s16_of(uint32_t w)
{
    uint16_t u = (uint16_t)w;
    return (u < 0x8000u) ? (int16_t)u : (int16_t)((int32_t)u - 65536);
}

void dq_rotmat14(const int32_t q[4], int16_t r[9])
{
    int16_t w = rnd_sat16(q[0], 15u), x = rnd_sat16(q[1], 15u);
    int16_t y = rnd_sat16(q[2], 15u), z = rnd_sat16(q[3], 15u);
    uint32_t xx = (uint32_t)dq_mul_s16(x, x), yy = (uint32_t)dq_mul_s16(y, y), zz = (uint32_t)dq_mul_s16(z, z);
    uint32_t xy = (uint32_t)dq_mul_s16(x, y), xz = (uint32_t)dq_mul_s16(x, z), yz = (uint32_t)dq_mul_s16(y, z);
    uint32_t wx = (uint32_t)dq_mul_s16(w, x), wy = (uint32_t)dq_mul_s16(w, y), wz = (uint32_t)dq_mul_s16(w, z);
    const uint32_t half = (uint32_t)1 << 29;
    r[0] = fin14(half - yy - zz);
    r[1] = fin14(xy - wz);
    r[2] = fin14(xz + wy);
    r[3] = fin14(xy + wz);
    r[4] = fin14(half - xx - zz);
    r[5] = fin14(yz - wx);
    r[6] = fin14(xz - wy);
    r[7] = fin14(yz + wx);
    r[8] = fin14(half - xx - yy);
}

void dq_rot16(const int16_t m[9], unsigned ctl, const int32_t v[3], int32_t out[3])
{
    const unsigned q = ctl & 0xFFu;
    const int32_t lim = INT32_C(1) << 29;
    unsigned i, h = 0u;
    int16_t vh[3], vl[3];
    int32_t o[3];
    for (i = 0; i < 3u; i++) if (v[i] < -lim || v[i] >= lim) h = 1u;
    for (i = 0; i < 3u; i++) {
        uint32_t x = (uint32_t)((h != 0u) ? dq_asr32(v[i], 1u) : v[i]);
        vh[i] = s16_of(x >> 14);                       /* bits 14..29 */
        vl[i] = (int16_t)(x & 0x3FFFu);                /* bits 0..13 */
    }
    for (i = 0; i < 3u; i++) {
        uint32_t a = (uint32_t)dq_mul_s16(m[3u * i], vl[0]) + (uint32_t)dq_mul_s16(m[3u * i + 1u], vl[1])
                   + (uint32_t)dq_mul_s16(m[3u * i + 2u], vl[2]);
        uint32_t b = (uint32_t)dq_mul_s16(m[3u * i], vh[0]) + (uint32_t)dq_mul_s16(m[3u * i + 1u], vh[1])
                   + (uint32_t)dq_mul_s16(m[3u * i + 2u], vh[2]);
        uint32_t g = b + (uint32_t)dq_asr32(dq_u2s32(a + ((uint32_t)1 << (q - 1u))), 14u);
        uint32_t d = (uint32_t)dq_asr32(dq_u2s32(g), q - 14u) << h;
        o[i] = dq_u2s32(((ctl & DQ_ROT16_ADD) != 0u) ? (uint32_t)v[i] + d : d);
    }
    out[0] = o[0]; out[1] = o[1]; out[2] = o[2];
}

unsigned dq_lpc16(const int32_t qp[4], const int32_t qm[4], int16_t e[9])
{
    int32_t d[4], c[3];
    int16_t md[4], p[4], mc[3];
    uint32_t m = 0u;
    unsigned i, sd = 0, k;
    for (i = 0; i < 4u; i++) {
        d[i] = dq_u2s32((uint32_t)qp[i] - (uint32_t)qm[i]);
        m |= dq_abs32(d[i]);
    }
    if (m >= ((uint32_t)1 << 22)) return 0xFFFFu;
    if (m == 0u) return 0u;
    for (; m >= 0x4000u; m >>= 1) sd++;
    for (i = 0; i < 4u; i++) {
        md[i] = (int16_t)((sd == 0u) ? d[i] : dq_asr32(dq_asr32(d[i], sd - 1u) + 1, 1u));
        p[i] = rnd_sat16(qm[i], 15u);
    }
#define P16(a, b) ((uint32_t)dq_mul_s16((a), (b)))
    c[0] = dq_u2s32(P16(p[0], md[1]) + P16(p[2], md[3]) - P16(md[0], p[1]) - P16(md[2], p[3]));
    c[1] = dq_u2s32(P16(p[0], md[2]) + P16(p[3], md[1]) - P16(md[0], p[2]) - P16(md[3], p[1]));
    c[2] = dq_u2s32(P16(p[0], md[3]) + P16(p[1], md[2]) - P16(md[0], p[3]) - P16(md[1], p[2]));
    for (i = 0; i < 3u; i++) mc[i] = (int16_t)dq_asr32(c[i] + 32768, 16u);     /* |c_i| <= 2^30 */
    if (mc[0] == 0 && mc[1] == 0 && mc[2] == 0) return 0u;
    k = 29u - sd;
#define SO2(v) ((int16_t)dq_rshr32(dq_u2s32(v), k))
    e[0] = (int16_t)-SO2(P16(mc[1], mc[1]) + P16(mc[2], mc[2]));
    e[4] = (int16_t)-SO2(P16(mc[0], mc[0]) + P16(mc[2], mc[2]));
    e[8] = (int16_t)-SO2(P16(mc[0], mc[0]) + P16(mc[1], mc[1]));
    e[1] = (int16_t)(SO2(P16(mc[0], mc[1])) - mc[2]);
    e[3] = (int16_t)(SO2(P16(mc[0], mc[1])) + mc[2]);
    e[2] = (int16_t)(SO2(P16(mc[0], mc[2])) + mc[1]);
    e[6] = (int16_t)(SO2(P16(mc[0], mc[2])) - mc[1]);
    e[5] = (int16_t)(SO2(P16(mc[1], mc[2])) - mc[0]);
    e[7] = (int16_t)(SO2(P16(mc[1], mc[2])) + mc[0]);
#undef SO2
#undef P16
    return (28u - sd) | DQ_ROT16_ADD;
}
#endif /* !DQ_ROT_ASM */

/* ---- measurement chain, round 3 (engineer C, wip/meas3) ----------------------------------- */

#if !DQ_VEC_ASM   /* (mant16 and vec16: vec_msp430.S's dq__msp430_vec16 on the F1611) */
/* round(v / 2^(n+1)) for 0 <= n <= 16 and |v| < 2^(n+16): floor((floor(v / 2^n) + 1) / 2) (half
 * up, = dq_rshr32(v, n + 1)), clamped to ±(2^15 − 1). On the MSP430 the shift is a word move
 * (n = 16) or n one-bit RRA/RRC steps: no helper call. */
static int16_t mant16(int32_t v, unsigned n)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)v, hi = (uint16_t)((uint32_t)v >> 16);
    if (n >= 16u) {
        lo = hi;
        __asm__("rla %0\n\tsubc %0, %0\n\tinv %0" : "+r"(hi));     /* sign of hi */
        n -= 16u;
    }
    for (; n != 0u; n--) __asm__("rra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    __asm__("add #1, %0\n\tadc %1\n\trra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    /* h in [−2^15, 2^15]: hi is lo's sign extension except at +2^15 (hi = 0, lo = 0x8000) */
    if (lo == 0x8000u) return (hi == 0u) ? 32767 : -32767;
    return (int16_t)lo;
#else
    int32_t h = dq_asr32(dq_asr32(v, n) + 1, 1u);
    return (int16_t)((h > 32767) ? 32767 : ((h < -32767) ? -32767 : h));
#endif
}

/* The 16-bit unit vector / norm (see qmath.h, dq_vec3_norm16). Returns 0 for v = 0, else
 * |v| (want_norm) or 1. */
static int32_t vec16(const int32_t v[3], int32_t *u, bool want_norm)
{
    uint32_t m = 0, n2 = 0, s1;
    uint16_t m16, z, s0;
    int16_t h[3], e16;
    int32_t en;
    unsigned i, bl;
    bool e;
    int k;
    /* bl = bit length of max|v_i| = that of the OR of the |v_i| (no 32-bit compares) */
    /* v = 0 takes the tiny-vector path below: h = 0, u = 0, |v| = 0 (no separate exit) */
    for (i = 0; i < 3u; i++) m |= dq_abs32(v[i]);
    bl = bitlen_w(m);
    if (bl >= 16u) {
        for (i = 0; i < 3u; i++) h[i] = mant16(v[i], bl - 16u);
    } else {
        /* |v_i| < 2^15: exact left shift to max|h_i| in [2^14, 2^15) (rare: tiny vectors) */
        for (i = 0; i < 3u; i++) h[i] = (int16_t)dq_shift32(v[i], (int)(15u - bl));
    }
    for (i = 0; i < 3u; i++) n2 += (uint32_t)dq_mul_s16(h[i], h[i]);    /* [2^28, 3·2^30] */
    e = n2 < ((uint32_t)1 << 30);
    if (e) n2 <<= 2;                                                    /* [2^30, 2^32) */
    m16 = (uint16_t)(n2 >> 16);
    z = dq_invsqrt_u16(m16);
    if (u) {
        for (i = 0; i < 3u; i++) {
            int32_t t = dq_mul_s16_u16(h[i], z);
#if defined(__MSP430__)
            /* the doubling as RLA/RLC (clang 14 makes a variable-shift loop of t << e) */
            uint16_t lo = (uint16_t)(uint32_t)t, hi = (uint16_t)((uint32_t)t >> 16);
            if (e) __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
            u[i] = (int32_t)(((uint32_t)hi << 16) | lo);
#else
            u[i] = e ? t + t : t;                                       /* no overflow (qmath.h) */
#endif
        }
    }
    if (!want_norm) return (m != 0u) ? 1 : 0;
    /* s0 ≈ √n2, one Newton step s1 = s0 + (n2 − s0²)/(2·s0) with 1/(2·s0) ≈ z/2^31, s1 in Q2 */
    {
        uint32_t p = dq_mul_u16(m16, z) >> 14;
        s0 = (uint16_t)((p > 65535u) ? 65535u : p);
    }
    en = dq_u2s32(n2 - dq_mul_u16(s0, s0));
    /* ê = floor(en / 2^6) as the high word of en·2^10: |en| < 8e5 < 2^20 for every m16 and n2
     * (exhaustive over m16, tests/test_core_meas.py), so |ê| < 2^14 and nothing overflows */
    {
        const uint16_t w = (uint16_t)(((uint32_t)en << 10) >> 16);
        e16 = (w < 0x8000u) ? (int16_t)w : (int16_t)((int32_t)w - 65536);
    }
    {
        /* floor((ê·z + 2^22) / 2^23) = round(floor(ê·z / 2^16) / 2^7) (nested floors) */
        uint16_t hu = (uint16_t)((uint32_t)dq_mul_s16_u16(e16, z) >> 16);
        int16_t ph = (hu < 0x8000u) ? (int16_t)hu : (int16_t)((int32_t)hu - 65536);
        s1 = ((uint32_t)s0 << 2) + (uint32_t)(int32_t)mant16(ph, 6u);
    }
    /* |v| = s1·2^k, k = (bl − 15) − e − 2 in [−18, 15]: rounded half up for k < 0, saturated
     * for k > 0 (dq_shift32's values; s1 < 2^19) */
    k = (int)bl - 17 - (e ? 1 : 0);
#if defined(__MSP430__)
    {
        /* one-bit RRC / RLA-RLC steps (dq_shift32's variable shifts are helper calls) */
        uint16_t lo = (uint16_t)s1, hi = (uint16_t)(s1 >> 16);
        if (k < 0) return (int32_t)rshr_w(s1, (unsigned)(-k));
        for (; k != 0; k--) {
            if (hi >= 0x4000u) return INT32_MAX;
            __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
        }
        return (int32_t)(((uint32_t)hi << 16) | lo);
    }
#else
    return dq_shift32((int32_t)s1, k);
#endif
}

#endif /* !DQ_VEC_ASM */

int32_t dq_vec3_norm16(const int32_t v[3], int32_t u[3]) { return vec16(v, u, true); }

/* ---- field vector, round 4 (engineer B2, wip/det4) ---------------------------------------- */

int32_t dq_vec3_unit_z(const int32_t v[3], int32_t *uz)
{
    int32_t u[3];
    int32_t n = unit_n(v, u, 3u, 2u);
    *uz = u[2];
    return n;
}

/* ---- set-up flash, round 6 (engineer B, wip/fset) ----------------------------------------- */

#if DQ_MUL_SHARED
/* the one MSP430 copy of these mul.h products (qmath.h's DQ_MUL_SHARED): aliases of this file's */
int32_t dq__shared_mul_s32_s32_q31(int32_t a, int32_t b) __attribute__((alias("dq_mul_s32_s32_q31")));
int32_t dq__shared_mul_s32_s16_q15(int32_t a, int16_t b) __attribute__((alias("dq_mul_s32_s16_q15")));
#endif
