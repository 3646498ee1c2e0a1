/* pf.c — the small particle filter (ALGORITHM.md §6, paper Eq. 6–10, 21–25).
 *
 * Particles q_j = q⁻ ⊗ (1, d_j), d_j = δ_j/2 a body-frame half-angle perturbation. With
 * e = q̃* ⊗ q⁻ computed once, f_j = e ⊗ p_j has vector part f_v = e_v + e_w·d + e_v × d.
 *
 * Everything per particle is linear in the three Gaussians g_j (int16, |g| <= 510):
 *   d_j = M·g_j,  M = a_t·I + a_h·u uᵀ                 (the anisotropic spread, per sample)
 *   f_j = e_v + K·d_j = e_v + G·g_j,  K = e_w·I + [e_v]×,  G = K·M   (per sample)
 * so a particle costs three draws, 9 + 3 products of 16×16 for f and its squares, the three
 * factor mantissas, two mantissa products and a 16-bit 1/√.
 *
 * 16-bit particle arithmetic: a per-sample block exponent E (mantissa unit 2^−E) is chosen so
 * that |f_i| <= max|e_i| + 1.75·max|d_i| < 2^15 for every possible draw; e_v, f_j are int16
 * mantissas, M and G int16 in Q9 of the mantissa unit (d = M·g / 2^9). A = f_y²+f_z²,
 * B = f_x²+f_z², C = f_x²+f_y² are exact uint32; each gets the regulariser ε₁ (exact), is
 * normalised to a 16-bit mantissa and exponent (truncating), c = A'·B'·C' likewise, and
 * L = 1/√c comes from the 16-bit table-and-Newton inverse square root (mantissa + exponent).
 * A second pass aligns every L_j to the largest exponent (one 16×16 product by 2^(16−k)) and
 * accumulates W = ΣL_j (uint32) and Γ = ΣL_j·g_j (int32, exact). The weighted mean of the
 * draws ḡ = Γ/W (Q6, through 1/W from the same inverse square root squared) gives the mean
 * half-angle v = M·ḡ; the posterior normalise(q⁻ ⊗ (1, v)) is, for |v| < 2^−10,
 * q⁻ + q⁻ ⊗ (0, v) − q⁻·|v|²/2 (16×16 products; the dropped terms are O(|v|³) < 2^−30),
 * otherwise the full Q30 product and normalisation. No division, no variable 32-bit shift
 * inside the particle loops.
 */
#include "internal.h"

#define L_INF_EXP 16383                 /* L = ∞ (c + ε = 0): dominates every finite weight */
#define L_EXP_LIM 16000                 /* finite exponents are within ±L_EXP_LIM (|x| < 200 by
                                         * construction, no clamp): the differences stay
                                         * inside a 16-bit int */
/* the |f| bound factors (qconst.h, Q24) in Q12, rounded up */
#define PF_K1_Q12 ((DQ_FBOUND_K1_Q24 + 4095) >> 12)
#define PF_K2_Q12 ((DQ_FBOUND_K2_Q24 + 4095) >> 12)
/* 1/(2σ_g) (qconst.h, Q38) in Q22, rounded: 14189 */
#define PF_INV_2SG_Q22 ((int16_t)((DQ_INV_2SG_Q38 + 32768) >> 16))

/* int32 → int16, saturated; tested on the 16-bit halves (x fits iff its high word is the
 * sign extension of its low word: two compares instead of two 32-bit ones). */
#if !DIPAHRS_MUL_ASM  /* (the F1611 saturates in pf_msp430.S's dq__pf_shiftn) */
DQ_FORCE_INLINE int16_t sat16(int32_t x)
{
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16);
    uint16_t ext = ((lo & 0x8000u) != 0u) ? 0xFFFFu : 0u;
    if (hi == ext) return (int16_t)((lo <= 0x7FFFu) ? (int16_t)lo : -(int16_t)(uint16_t)~lo - 1);
    return ((hi & 0x8000u) != 0u) ? INT16_MIN : INT16_MAX;
}
#endif

/* v > 0 → v ≈ m · 2^x with m in [2^15, 2^16) (truncating): m = the top 16 bits, found by
 * left-normalising in 16-bit halves: a word step, a byte step, then one RLA/RLC step per
 * remaining leading zero (at most 7). */
DQ_FORCE_INLINE uint16_t norm16(uint32_t v, int *x)
{
    uint16_t hi = (uint16_t)(v >> 16), lo = (uint16_t)v;
    int e = 16;
#if defined(__MSP430__)
    /* engineer F (round 2): the same steps as branches (clang made selects of them) */
    uint16_t t;
    __asm__("tst %0\n\tjnz 1f\n\tmov %1, %0\n\tclr %1\n\tclr %2\n"
            "1:\n\tcmp #0x100, %0\n\tjhs 2f\n\t"
            "swpb %0\n\tmov %1, %3\n\tswpb %3\n\tmov.b %3, %3\n\tbis %3, %0\n\t"
            "mov.b %1, %1\n\tswpb %1\n\tsub #8, %2\n"
            "2:\n\ttst %0\n\tjn 4f\n"
            "3:\n\trla %1\n\trlc %0\n\tdec %2\n\ttst %0\n\tjge 3b\n"
            "4:"
            : "+r"(hi), "+r"(lo), "+r"(e), "=&r"(t));
#else
    if (hi == 0u) { hi = lo; lo = 0u; e = 0; }
    if (hi < 0x100u) {
        hi = (uint16_t)((uint16_t)(hi << 8) | (uint16_t)(lo >> 8));
        lo = (uint16_t)(lo << 8);
        e -= 8;
    }
    while ((hi & 0x8000u) == 0u) {
        hi = (uint16_t)((uint16_t)(hi << 1) | (uint16_t)(lo >> 15));
        lo = (uint16_t)(lo << 1);
        e--;
    }
#endif
    *x = e;
    return hi;
}

/* norm16 out of line (the uses outside the particle loop) */
static uint16_t norm16_call(uint32_t v, int *x)
{
    return norm16(v, x);
}

/* The factor mantissas when ε₁ >= 2^31 (rare settings): A, B, C in units 2^sh, ε₁ = e32·2^sh
 * exact (e32 < 2^31), the squares truncated (floor(x² / 2^sh)). */
static void weights_big(const int16_t f[3], unsigned sh, uint32_t e32, uint16_t mm[3], int xs[3])
{
    uint32_t sq[3];
    unsigned k;
    for (k = 0; k < 3u; k++) sq[k] = (uint32_t)dq_mul_s16(f[k], f[k]) >> sh;
    for (k = 0; k < 3u; k++) {
        mm[k] = norm16_call(sq[(k == 0u) ? 1u : 0u] + sq[(k == 2u) ? 1u : 2u] + e32, &xs[k]);
        xs[k] += (int)sh;
    }
}

#if !DIPAHRS_MUL_ASM  /* (the loop's helpers: pf_msp430.S has its own) */
/* p in [2^30, 2^32) (a product of two normalised mantissas) → 16-bit mantissa, exponent += */
DQ_FORCE_INLINE uint16_t renorm_prod(uint32_t p, int *x)
{
    uint16_t hi = (uint16_t)(p >> 16), lo = (uint16_t)p;
    if ((hi & 0x8000u) != 0u) { *x += 16; return hi; }
    *x += 15;
#if defined(__MSP430__)
    __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    return hi;
#else
    return (uint16_t)((uint16_t)(hi << 1) | (uint16_t)(lo >> 15));
#endif
}
#endif

#if !DIPAHRS_MUL_ASM  /* (the F1611: pf_msp430.S's loop and dq__pf_post, engineer C round 7) */
/* (a·b + 2^(n−1)) / 2^n for n = 15 or 16 when the result fits 16 bits (and a·b + 2^(n−1) <
 * 2^31 for n = 15): on the MSP430 the carry chain on the product's halves. */
DQ_FORCE_INLINE uint16_t mulu_rshr(uint16_t a, uint16_t b, unsigned n)
{
#if defined(__MSP430__)
    uint32_t p = dq_mul_u16(a, b);
    uint16_t hi = (uint16_t)(p >> 16), lo = (uint16_t)p;
    if (n == 16u) {
        __asm__("add #0x8000, %0\n\tadc %1" : "+r"(lo), "+r"(hi));
    } else {
        __asm__("add #0x4000, %0\n\tadc %1\n\trla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    }
    return hi;
#else
    return (uint16_t)((dq_mul_u16(a, b) + ((uint32_t)1 << (n - 1u))) >> n);
#endif
}
/* dq_invsqrt_u16 (qmath.h, same values), forced inline: it runs once per particle. */
DQ_FORCE_INLINE uint16_t pf_invsqrt_u16(uint16_t m)
{
    uint16_t i = (uint16_t)(m >> 8), z0, zz, xzz, h, z1;
    i = (i < 64u) ? 0u : (uint16_t)(i - 64u);
    z0 = dq_invsqrt_seed[i];                          /* <= 2^15 */
    zz = mulu_rshr(z0, z0, 15u);                      /* <= 2^15 */
    xzz = mulu_rshr(m, zz, 16u);                      /* <= 2^15 */
    h = (xzz >= 24576u) ? 0u : (uint16_t)(49152u - 2u * xzz);
    z1 = mulu_rshr(z0, h, 15u);                       /* <= 1.5 · 2^15 */
    return (z1 > 32768u) ? 32768u : z1;
}
#endif
/* 2^(16−k), k = 1..15: (l · 2^(16−k)) / 2^16 = floor(l / 2^k) on the multiplier */
static const uint16_t pf_pow2[16] = {0u, 32768u, 16384u, 8192u, 4096u, 2048u, 1024u, 512u,
                                     256u, 128u, 64u, 32u, 16u, 8u, 4u, 2u};

#if !DIPAHRS_MUL_ASM  /* (the F1611: dq__pf_shiftn, dq__pf_post) */
/* floor((x + 2^(k−1)) / 2^k) for a variable k in [1, 31] (= dq_rshr32): on the MSP430
 * y = floor(x / 2^(k−1)) by one-bit RRA/RRC steps on the halves (no helper call), then
 * floor((y + 1) / 2) — the same value, no overflow. */
DQ_FORCE_INLINE int32_t pf_rshr_var(int32_t x, unsigned k)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16), t;
    k--;
    if (k >= 8u) {                                    /* 8 steps as byte moves */
        __asm__("swpb %0\n\tmov.b %0, %0\n\tmov %1, %2\n\tswpb %2\n\tand #0xff00, %2\n\t"
                "bis %2, %0\n\tswpb %1\n\tsxt %1" : "+r"(lo), "+r"(hi), "=&r"(t));
        k -= 8u;
    }
    if (k >= 8u) {
        __asm__("swpb %0\n\tmov.b %0, %0\n\tmov %1, %2\n\tswpb %2\n\tand #0xff00, %2\n\t"
                "bis %2, %0\n\tswpb %1\n\tsxt %1" : "+r"(lo), "+r"(hi), "=&r"(t));
        k -= 8u;
    }
    if (k >= 8u) {                                    /* (k = 25..31) */
        __asm__("swpb %0\n\tmov.b %0, %0\n\tmov %1, %2\n\tswpb %2\n\tand #0xff00, %2\n\t"
                "bis %2, %0\n\tswpb %1\n\tsxt %1" : "+r"(lo), "+r"(hi), "=&r"(t));
        k -= 8u;
    }
    if (k != 0u) {
        __asm__("1:\n\trra %1\n\trrc %0\n\tdec %2\n\tjnz 1b" : "+r"(lo), "+r"(hi), "+r"(k));
    }
    __asm__("add #1, %0\n\tadc %1\n\trra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    return (int32_t)(((uint32_t)hi << 16) | lo);      /* two's complement on this target */
#else
    return dq_rshr32(x, k);
#endif
}

#endif
#if !DIPAHRS_MUL_ASM  /* (the F1611: dq__pf_ev9, engineer G round 8) */
/* floor(x / 2^5) (= dq_asr32(x, 5)): five RRA/RRC pairs on the MSP430. */
DQ_FORCE_INLINE int32_t pf_asr5(int32_t x)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16);
    __asm__("rra %1\n\trrc %0\n\trra %1\n\trrc %0\n\trra %1\n\trrc %0\n\trra %1\n\trrc %0\n\t"
            "rra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    return (int32_t)(((uint32_t)hi << 16) | lo);      /* two's complement on this target */
#else
    return dq_asr32(x, 5u);
#endif
}
#endif

#if !DIPAHRS_MUL_ASM  /* (the F1611: dq__pf_shiftn, dq__pf_post) */
/* x · 2^s (s >= 0, no saturation needed: |x · 2^s| < 2^31 by the caller) or the rounded right
 * shift (s < 0), as dq_shift32 for |x| < 2^30. Out of line (used outside the particle loop). */
static int32_t pf_shift(int32_t x, int s)
{
    if (s >= 0) return (int32_t)((uint32_t)x << (unsigned)s);
    if (s < -31) return 0;                            /* |x| < 2^30: rounds to 0 */
    return pf_rshr_var(x, (unsigned)(-s));
}
#endif

#if defined(__MSP430__)
#if !DIPAHRS_MUL_ASM  /* (the loop's helpers: pf_msp430.S has its own) */
/* dq_gauss (internal.h, the same numbers) on 16-bit halves: x << 13 is the low 32 bits of the
 * 48-bit word hi:lo:0 shifted right by 3, x >> 17 is hi >> 1 into lo, x << 5 five RLA/RLC
 * pairs; the byte sum with SWPB and byte moves. Bit-identity with the host build: the
 * simulator tests (tests/test_msp430_filter.py) run whole filters on both. */
DQ_FORCE_INLINE int16_t pf_gauss_hl(uint16_t *xh, uint16_t *xl)
{
    uint16_t lo = *xl, hi = *xh, a, b, c;
    a = hi; b = lo; c = 0u;
    __asm__("rra %0\n\trrc %1\n\trrc %2\n\trra %0\n\trrc %1\n\trrc %2\n\trra %0\n\trrc %1\n\trrc %2"
            : "+r"(a), "+r"(b), "+r"(c));
    hi ^= b;
    lo ^= c;
    lo ^= (uint16_t)(hi >> 1);
    b = hi; c = lo;
    __asm__("rla %1\n\trlc %0\n\trla %1\n\trlc %0\n\trla %1\n\trlc %0\n\trla %1\n\trlc %0\n\t"
            "rla %1\n\trlc %0" : "+r"(b), "+r"(c));
    hi ^= b;
    lo ^= c;
    *xh = hi;
    *xl = lo;
    return (int16_t)((int16_t)(lo & 0xFFu) + (int16_t)(lo >> 8) + (int16_t)(hi & 0xFFu)
                     + (int16_t)(hi >> 8) - 510);
}

/* three draws of one lane into g[0..2], the lane in registers in between */
DQ_FORCE_INLINE void pf_gauss3(uint32_t *lane, int16_t *g)
{
    uint16_t lo = (uint16_t)*lane, hi = (uint16_t)(*lane >> 16);
    /* unrolled (engineer F, round 2): no index arithmetic per draw */
    g[0] = pf_gauss_hl(&hi, &lo);
    g[1] = pf_gauss_hl(&hi, &lo);
    g[2] = pf_gauss_hl(&hi, &lo);
    *lane = ((uint32_t)hi << 16) | lo;
}
#endif
#else
DQ_FORCE_INLINE void pf_gauss3(uint32_t *lane, int16_t *g)
{
    g[0] = dq_gauss(lane);
    g[1] = dq_gauss(lane);
    g[2] = dq_gauss(lane);
}
#endif

/* Sums of 16×16 products, exact (every partial sum fits the stated type by the caller):
 *   dot2_s16  a0·b0 + a1·b1                    (int32)
 *   (a0·b0 + a1·b1 + a2·b2: mul.h's dq_dot3_s16, shared with measure.c and calib.c)
 *   dot3c_s16 c + a0·b0 + a1·b1 + a2·b2        (int32)
 *   cross3_s16 a0·b0 + a1·b1 − a2·b2           (int32; a2 != −2^15)
 * On the MSP430 multiplier one MPYS/MACS chain accumulating in RESHI:RESLO (c preloaded),
 * the 32-bit sum never leaves the peripheral; portable C elsewhere. */
#if defined(__MSP430__) && DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
/* DQ__IRQ_SAVE / DQ__IRQ_RESTORE: mul.h's interrupt bracket (DIPAHRS_MUL_IRQ_SAFE) */
#if !DIPAHRS_MUL_ASM  /* (G: pf_msp430.S's dq__pf_gmat, engineer A2) */
DQ_FORCE_INLINE int32_t dot2_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPYS = (uint16_t)a0; DQ__OP2 = (uint16_t)b0;
    DQ__MACS = (uint16_t)a1; DQ__OP2 = (uint16_t)b1;
    lo = DQ__RESLO; hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
}
#endif
#if !DIPAHRS_MUL_ASM  /* (the loop's helpers: pf_msp430.S has its own) */
DQ_FORCE_INLINE int32_t dot3c_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2,
                                  int32_t c)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__RESLO = (uint16_t)(uint32_t)c; DQ__RESHI = (uint16_t)((uint32_t)c >> 16);
    DQ__MACS = (uint16_t)a0; DQ__OP2 = (uint16_t)b0;
    DQ__MACS = (uint16_t)a1; DQ__OP2 = (uint16_t)b1;
    DQ__MACS = (uint16_t)a2; DQ__OP2 = (uint16_t)b2;
    lo = DQ__RESLO; hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
}
#endif
#if !DIPAHRS_MUL_ASM  /* (qconjmul16: pf_msp430.S) */
DQ_FORCE_INLINE int32_t dot4_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2,
                                 int16_t a3, int16_t b3)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPYS = (uint16_t)a0; DQ__OP2 = (uint16_t)b0;
    DQ__MACS = (uint16_t)a1; DQ__OP2 = (uint16_t)b1;
    DQ__MACS = (uint16_t)a2; DQ__OP2 = (uint16_t)b2;
    DQ__MACS = (uint16_t)a3; DQ__OP2 = (uint16_t)b3;
    lo = DQ__RESLO; hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
}
#endif
#else
DQ_FORCE_INLINE int32_t dot2_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1)
{
    return dq_mul_s16(a0, b0) + dq_mul_s16(a1, b1);
}
DQ_FORCE_INLINE int32_t dot3c_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2,
                                  int32_t c)
{
    return c + dq_mul_s16(a0, b0) + dq_mul_s16(a1, b1) + dq_mul_s16(a2, b2);
}
DQ_FORCE_INLINE int32_t dot4_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2,
                                 int16_t a3, int16_t b3)
{
    return dq_mul_s16(a0, b0) + dq_mul_s16(a1, b1) + dq_mul_s16(a2, b2) + dq_mul_s16(a3, b3);
}
#endif
/* out = a* ⊗ b of Q15-like int16 quaternions, exact int32 sums of 16×16 products (one
 * copy for e_w/e_v, σ·(q̃* ⊗ Δ)_v and the posterior's q⁻ ⊗ (0, v)):
 *   w = a·b,  v = a_w b_v − b_w a_v − a_v × b_v.
 * |a_i| <= 2^15 − 1 (negated); every partial sum <= |a|·|b| < 2^31 by the callers. */
#if DIPAHRS_MUL_ASM
/* pf_msp430.S: the same sums on the MPY16 (out[0] untouched for want_w false) */
void dq__pf_qconjmul16(const int16_t a[4], const int16_t b[4], int32_t out[4], unsigned want_w);
#define qconjmul16(a, b, out, want_w) dq__pf_qconjmul16((a), (b), (out), (want_w) ? 1u : 0u)
#else
static void qconjmul16(const int16_t a[4], const int16_t b[4], int32_t out[4], bool want_w)
{
    int16_t n1 = (int16_t)-a[1], n2 = (int16_t)-a[2], n3 = (int16_t)-a[3];
    if (want_w) out[0] = dot4_s16(a[0], b[0], a[1], b[1], a[2], b[2], a[3], b[3]);
    out[1] = dot4_s16(a[0], b[1], n1, b[0], n2, b[3], a[3], b[2]);
    out[2] = dot4_s16(a[0], b[2], n2, b[0], n3, b[1], a[1], b[3]);
    out[3] = dot4_s16(a[0], b[3], n3, b[0], n1, b[2], a[2], b[1]);
}
#endif

#if !DIPAHRS_MUL_ASM  /* (the second pass: pf_msp430.S's dq__pf_sums) */
/* Σ_j g[3j]·l[j] for j < n, exact (|g| <= 510, l <= 2^15 − 1, n <= 64: < 2^31): one
 * MPYS/MACS chain on the MSP430 multiplier. */
static int32_t pf_macs_sum(const int16_t *g, const uint16_t *l, unsigned n)
{
#if defined(__MSP430__) && DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
    /* engineer F (round 2): the loop in assembly on the multiplier's registers, addressed
     * from one base register (MPY16 layout, mul.h: MACS +6, OP2 +8, RESLO +10, RESHI +12) */
    uint16_t lo, hi, t;
    volatile uint16_t *mb = &DQ__MPY;
    DQ__IRQ_SAVE();
    __asm__ volatile("clr 10(%[b])\n\tclr 12(%[b])\n\ttst %[n]\n\tjz 2f\n"
                     "1:\n\tmov @%[g], 6(%[b])\n\tmov @%[l]+, %[t]\n\tmov %[t], 8(%[b])\n\tadd #6, %[g]\n\t"
                     "dec %[n]\n\tjnz 1b\n"
                     "2:\n\tmov 10(%[b]), %[lo]\n\tmov 12(%[b]), %[hi]"
                     : [g] "+r"(g), [l] "+r"(l), [n] "+r"(n), [lo] "=&r"(lo), [hi] "=&r"(hi),
                       [t] "=&r"(t)
                     : [b] "r"(mb)
                     : "memory");
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
#else
    int32_t s = 0;
    for (; n != 0u; n--) {
        s += dq_mul_s16(*g, (int16_t)*l++);
        g += 3;
    }
    return s;
#endif
}

/* The second pass's alignment (engineer F, round 2): l_j = floor(L_j / 2^(xmax − x_j)) in
 * place (the high word of L·2^(16−k) for k = 1..15, 0 for k >= 16; xmax >= every x_j), and
 * returns W = Σ l_j (exact, n <= 64). On the MSP430 one assembly loop on the multiplier. */
static uint32_t pf_align(uint16_t *lm, const int16_t *lx, unsigned n, int xmax)
{
#if defined(__MSP430__) && DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
    uint16_t wlo = 0u, whi = 0u, l, d;
    volatile uint16_t *mb = &DQ__MPY;
    const uint16_t *pw = pf_pow2;
    DQ__IRQ_SAVE();
    __asm__ volatile("tst %[n]\n\tjz 5f\n"
                     "1:\n\tmov %[xm], %[d]\n\tsub @%[px]+, %[d]\n\tmov @%[pl], %[l]\n\t"
                     "tst %[d]\n\tjz 3f\n\tcmp #16, %[d]\n\tjl 2f\n\tclr %[l]\n\tjmp 4f\n"
                     "2:\n\tmov %[l], 0(%[b])\n\trla %[d]\n\tadd %[pw], %[d]\n\t"
                     "mov @%[d], 8(%[b])\n\tmov 12(%[b]), %[l]\n"
                     "4:\n\tmov %[l], 0(%[pl])\n"
                     "3:\n\tadd %[l], %[wlo]\n\tadc %[whi]\n\tincd %[pl]\n\tdec %[n]\n\tjnz 1b\n"
                     "5:"
                     : [pl] "+r"(lm), [px] "+r"(lx), [n] "+r"(n), [wlo] "+r"(wlo), [whi] "+r"(whi),
                       [l] "=&r"(l), [d] "=&r"(d)
                     : [b] "r"(mb), [pw] "r"(pw), [xm] "r"(xmax)
                     : "memory");
    DQ__IRQ_RESTORE();
    return ((uint32_t)whi << 16) | wlo;
#else
    uint32_t w = 0u;
    unsigned j;
    for (j = 0; j < n; j++) {
        int diff = xmax - lx[j];
        uint16_t l = lm[j];
        if (diff != 0) l = (diff >= 16) ? 0u : (uint16_t)(dq_mul_u16(l, pf_pow2[diff]) >> 16);
        lm[j] = l;
        w += l;
    }
    return w;
#endif
}

#endif

#if !DIPAHRS_MUL_ASM  /* (the loop's helpers: pf_msp430.S has its own) */
/* sat16(floor(y / 2^9)) (the rounding offset is in y already): on the MSP430 one RRA/RRC
 * and a byte swap on the halves. */
DQ_FORCE_INLINE int16_t asr9_sat16(int32_t y)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)y, hi = (uint16_t)((uint32_t)y >> 16), t;
    __asm__("rra %1\n\trrc %0\n\tswpb %0\n\tmov.b %0, %0\n\tmov %1, %2\n\tswpb %2\n\t"
            "and #0xff00, %2\n\tbis %2, %0\n\tmov.b %1, %2\n\tsxt %2"
            : "+r"(lo), "+r"(hi), "=&r"(t));
    /* lo = bits 9..24 of y; t = bits 17..24 sign-extended: it fits iff t equals hi */
    if (t == hi) return (int16_t)lo;                  /* two's complement on this target */
    return ((hi & 0x8000u) != 0u) ? INT16_MIN : INT16_MAX;
#else
    return sat16(dq_asr32(y, 9u));
#endif
}
#endif

/* sat16(dq_rshr32(y, 15)) for |y| < 2^31 − 2^14 (Q30 → Q15, Q15·Q15 → Q15): round half up,
 * saturate. On the MSP430 the carry chain and one RLA/RLC (as dq_mul_s16_q15). */
DQ_FORCE_INLINE int16_t rshr15_sat16(int32_t y)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)y, hi = (uint16_t)((uint32_t)y >> 16);
    __asm__("add #0x4000, %0\n\tadc %1" : "+r"(lo), "+r"(hi));
    if ((uint16_t)((hi ^ (uint16_t)(hi << 1)) & 0x8000u) != 0u) {     /* bits 31, 30 differ */
        return ((hi & 0x8000u) != 0u) ? INT16_MIN : INT16_MAX;
    }
    __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    return (int16_t)hi;                               /* two's complement on this target */
#else
    return sat16(dq_rshr32(y, 15u));
#endif
}

#if !DIPAHRS_MUL_ASM  /* (the F1611: dq__pf_q15n, dq__pf_e) */
/* The same out of line, saturated to ±(2^15 − 1) (operands that are negated later; the
 * other out-of-line copy, rshr15_sat16_call, is gone: pf_q15n / dq_mul_s16_q15, A2 round 4). */
static int16_t rshr15_sym16(int32_t y)
{
    int16_t r = rshr15_sat16(y);
    return (r == INT16_MIN) ? (int16_t)-INT16_MAX : r;
}
#endif

/* Engineer A2 (round 4): pf_update's per-sample conversions in batches (one call, one
 * decomposition of the shift per batch instead of one call per value; same values):
 *   pf_shiftn(x, y, n, mode, s): t_j = pf_shift(x[j], s) for j < n (n <= 255), then
 *     PF_SH32: ((int32_t *)y)[j] = t_j (y may be x), PF_SH16: ((int16_t *)y)[j] = (int16_t)t_j
 *     (the low word: the callers' values fit), PF_SHSAT: ((int16_t *)y)[j] = sat16(t_j);
 *   pf_q15n(x, y, n, sym): y[j] = rshr15_sat16(x[j]) (Q30 → Q15, round half up, saturated;
 *     |x| < 2^31 − 2^14), sym != 0: rshr15_sym16 (−2^15 → −(2^15 − 1)).
 * On the F1611 (DIPAHRS_MUL_ASM) pf_msp430.S's dq__pf_shiftn / dq__pf_q15n; the portable C
 * below (host, F5437A) is their model. */
#define PF_SH32 0u
#define PF_SH16 1u
#define PF_SHSAT 2u
#if DIPAHRS_MUL_ASM
void dq__pf_shiftn(const int32_t *x, void *y, unsigned nm, int s);
void dq__pf_q15n(const int32_t *x, int16_t *y, unsigned n, unsigned sym);
#define pf_shiftn(x, y, n, mode, s) dq__pf_shiftn((x), (y), (n) | ((mode) << 8), (s))
#define pf_q15n(x, y, n, sym) dq__pf_q15n((x), (y), (n), (sym))
#else
static void pf_shiftn(const int32_t *x, void *y, unsigned n, unsigned mode, int s)
{
    unsigned j;
    for (j = 0; j < n; j++) {
        int32_t t = pf_shift(x[j], s);
        if (mode == PF_SH32) ((int32_t *)y)[j] = t;
        else ((int16_t *)y)[j] = (mode == PF_SH16) ? (int16_t)t : sat16(t);
    }
}
static void pf_q15n(const int32_t *x, int16_t *y, unsigned n, unsigned sym)
{
    unsigned j;
    for (j = 0; j < n; j++) y[j] = (sym != 0u) ? rshr15_sym16(x[j]) : rshr15_sat16(x[j]);
}
#endif

/* Engineer A2 (round 4): G = a_t·K + (K·w)uᵀ (Q9 of the mantissa unit), K = e_w·I + [e_v]×:
 *   G_ik = rshr15_sat16(a_t·K_ik + kw_i·u_k) (the exact int32 two-product sum, |·| < 2^30 by
 *   the bound; round half up to Q15 units, saturated)
 * from h[14] = (e_w, −e_x, −e_y, −e_z, e_x, e_y, e_z, kw_0..2, u_0..2, a_t): K's rows
 * (e_w, −e_z, e_y), (e_z, e_w, −e_x), (−e_y, e_x, e_w) are h[0, 3, 5], h[6, 0, 1], h[2, 4, 0].
 * The F1611: pf_msp430.S's dq__pf_gmat (nine MPYS/MACS pairs, unrolled). */
#if DIPAHRS_MUL_ASM
void dq__pf_gmat(const int16_t h[14], int16_t G[9]);
#define pf_gmat(h, G) dq__pf_gmat((h), (G))
#else
static void pf_gmat(const int16_t h[14], int16_t G[9])
{
    static const uint8_t ki[9] = {0u, 3u, 5u, 6u, 0u, 1u, 2u, 4u, 0u};
    unsigned i, k;
    for (i = 0; i < 3u; i++) {
        for (k = 0; k < 3u; k++) {
            unsigned ik = i + i + i + k;
            G[ik] = rshr15_sat16(dot2_s16(h[13], h[ki[ik]], h[7u + i], h[10u + k]));
        }
    }
}
#endif

/* The particle loop's inputs and scratch (engineer A, round 3): one block addressed from one
 * base register by the MSP430 assembly (firmware/core/src/msp430/pf_msp430.S, offsets
 * checked below); the portable loop pf_particles_c reads the same block. */
typedef struct {
    int16_t G[9];          /*  0: G = K·M (Q9 of the mantissa unit) */
    uint16_t n;            /* 18: particles (the assembly counts it down) */
    int32_t ev9[3];        /* 20: e_v·2^(E+9) + 2^8 */
    uint32_t eps32;        /* 32: ε₁ in units of mantissa² (big: e32) */
    int16_t xmax;          /* 36: (assembly scratch) */
    uint16_t big;          /* 38: eps_small false: the factors through weights_big */
    int16_t f[3];          /* 40: (big, assembly) f of the current particle */
    uint16_t mm[3];        /* 46: (big, assembly) weights_big's mantissas ... */
    int xs[3];             /* 52: ... and exponents */
    unsigned eps_sh;       /* 52 + 3·sizeof(int): weights_big's shift */
} pf_loop_t;

/* L_j of the particles: lm[j] (<= 2^15 − 1) and lx[j] = lm[DIPAHRS_MAX_PARTICLES + j] */
typedef struct {
    uint16_t lm[DIPAHRS_MAX_PARTICLES];
    int16_t lx[DIPAHRS_MAX_PARTICLES];
} pf_lw_t;

#if DIPAHRS_MUL_ASM
#include <stddef.h>
typedef char pf_loop_layout_ok[(offsetof(pf_loop_t, n) == 18u && offsetof(pf_loop_t, ev9) == 20u &&
                                offsetof(pf_loop_t, eps32) == 32u && offsetof(pf_loop_t, xmax) == 36u &&
                                offsetof(pf_loop_t, big) == 38u && offsetof(pf_loop_t, f) == 40u &&
                                offsetof(pf_loop_t, mm) == 46u && offsetof(pf_loop_t, xs) == 52u &&
                                offsetof(pf_lw_t, lx) == 2u * DIPAHRS_MAX_PARTICLES) ? 1 : -1];
/* pf_msp430.S: the loop below, the same values; it calls dq__pf_big for c->big != 0. The
 * names carry DIPAHRS_MAX_PARTICLES (lx = lm + that in the assembly): a mismatch fails to link. */
#define PF_CAT(a, b) a##b
#define PF_XCAT(a, b) PF_CAT(a, b)
#define dq__pf_particles PF_XCAT(dq__pf_particles_m, DIPAHRS_MAX_PARTICLES)
#define dq__pf_sums PF_XCAT(dq__pf_sums_m, DIPAHRS_MAX_PARTICLES)
int16_t dq__pf_particles(pf_loop_t *c, uint32_t *lanes, int16_t *gj, uint16_t *lm);
/* pf_msp430.S: pf_align (without writing lm) + the three pf_macs_sum: W, gam[0..2] */
uint32_t dq__pf_sums(const uint16_t *lm, const int16_t *gj, unsigned n, int xmax, int32_t gam[3]);
void dq__pf_big(pf_loop_t *c);
void dq__pf_big(pf_loop_t *c)
{
    weights_big(c->f, c->eps_sh, c->eps32, c->mm, c->xs);
}
#define pf_particles(c, lanes, gj, lw) dq__pf_particles((c), (lanes), (gj), (lw)->lm)
#else
/* The first pass: per particle three draws (gj[3j..3j+2], the lane advanced), f = e_v + G·g
 * (rounded once, saturated), the factor mantissas, c = A'·B'·C', L = 1/√c as lm, lx (L = ∞:
 * 32767, L_INF_EXP); returns max lx (INT16_MIN for n = 0). */
static int16_t pf_particles_c(pf_loop_t *cx, uint32_t *lanes, int16_t *gp, pf_lw_t *lw)
{
    const int16_t *G = cx->G;
    const int32_t *ev9 = cx->ev9;
    uint32_t eps32 = cx->eps32;
    bool eps_small = cx->big == 0u;
    int xmax = INT16_MIN;
    unsigned j, n = cx->n;
    uint16_t *lm = lw->lm;
    int16_t *lx = lw->lx;
    for (j = 0; j < n; j++) {
        int16_t g0, g1, g2, fx, fy, fz;
        uint16_t mc = 0, m;
        int xc = 0, xe;
        uint32_t *lane = &lanes[j];
        pf_gauss3(lane, gp);
        g0 = gp[0];
        g1 = gp[1];
        g2 = gp[2];
        gp += 3;
        /* f = e_v + G·g, rounded once */
        fx = asr9_sat16(dot3c_s16(G[0], g0, G[1], g1, G[2], g2, ev9[0]));
        fy = asr9_sat16(dot3c_s16(G[3], g0, G[4], g1, G[5], g2, ev9[1]));
        fz = asr9_sat16(dot3c_s16(G[6], g0, G[7], g1, G[8], g2, ev9[2]));
        {
            int xa = 0, xb = 0, xcc = 0;
            uint16_t ma = 0u, mb = 0u, mcc = 0u;
            if (eps_small) {
                /* ε₁ < 2^31 and every square <= 2^30: the sums fit 32 bits (same values) */
                /* three squares, then the sums in registers (engineer F, round 2) */
                uint32_t px = (uint32_t)dq_mul_s16(fx, fx), py = (uint32_t)dq_mul_s16(fy, fy);
                uint32_t pz = (uint32_t)dq_mul_s16(fz, fz) + eps32;
                uint32_t A = py + pz, B = px + pz, C = px + py + eps32;
                if (A != 0u && B != 0u && C != 0u) {
                    ma = norm16(A, &xa); mb = norm16(B, &xb); mcc = norm16(C, &xcc);
                }
            } else {
                int16_t f3[3];
                uint16_t m3[3];
                int x3[3];
                f3[0] = fx; f3[1] = fy; f3[2] = fz;
                weights_big(f3, cx->eps_sh, eps32, m3, x3);
                ma = m3[0]; mb = m3[1]; mcc = m3[2];
                xa = x3[0]; xb = x3[1]; xcc = x3[2];
            }
            if (ma != 0u) {
                xc = xa + xb + xcc;
                m = renorm_prod(dq_mul_u16(ma, mb), &xc);
                mc = renorm_prod(dq_mul_u16(m, mcc), &xc);
            }
        }
        /* L = 1/√c */
        if (mc == 0u) {
            lm[j] = 32767u;                        /* c = 0 (paper mode, exact hit): L = ∞ */
            lx[j] = L_INF_EXP;
        } else {
            /* S = mc·2^15 is in [2^30, 2^31) (mc in [2^15, 2^16)), so its bit length minus
             * 16 is r = 15: ee = xc, made even by one more right shift of the mantissa */
            int ee = xc;
            uint16_t ms = mc;
#if defined(__MSP430__)
            /* the same as below: one conditional RRC and an exact RRA of the even ee */
            __asm__("bit #1, %0\n\tjz 1f\n\tclrc\n\trrc %1\n\tinc %0\n1:\n\trra %0"
                    : "+r"(ee), "+r"(ms));
            xe = -22 - ee;
#else
            if (ee & 1) { ms = (uint16_t)(mc >> 1); ee++; }
            xe = -22 - ee / 2;
#endif
            lm[j] = pf_invsqrt_u16(ms);
            if (lm[j] > 32767u) lm[j] = 32767u;    /* 2^15 → 2^15 − 1: signed MACS operand */
            /* |xe| < 200 here (each factor exponent in [−15, 16 + 31], xc <= 3·47 + 32):
             * inside ±L_EXP_LIM without a clamp (engineer F, round 2; same values) */
            lx[j] = (int16_t)xe;
        }
        if (lx[j] > xmax) xmax = lx[j];
    }

    return (int16_t)xmax;
}
#define pf_particles(c, lanes, gj, lw) pf_particles_c((c), (lanes), (gj), (lw))
#endif

/* Engineer C (round 7): pf_update's per-sample tail after the second pass, from W and Γ to
 * the posterior (the small-|v| path), in one routine: on the F1611 (DIPAHRS_MUL_ASM)
 * pf_msp430.S's dq__pf_post (MPY16), the portable C below (host, F5437A) its model.
 * In: W in [2^14, 2^21), Γ (int32, |Γ_i| <= 510·W), u (Q15), a_t, w = a_h·u (Q9 of the
 * mantissa unit; every sum below inside int32 by the block exponent), the block exponent E
 * (ep), q⁻ (Q30) and its Q15 copy q16 (>= −(2^15 − 1)). Out: v = M·ḡ (units 2^−(E+15)) always;
 * returns 0 with q_post written (|v| < 2^−10, the first-order posterior), or 1 (pf_update's
 * general case from v; q_post is then scratch: the assembly keeps ḡ there). Roundings: as
 * the steps' comments (r, ḡ, ug5, v16, h, c: round half up; ḡ saturated to int16). */
typedef struct {
    uint32_t w;            /*  0: W */
    int32_t gam[3];        /*  4: Γ */
    int32_t v[3];          /* 16: (out) v */
    int16_t u16[3];        /* 28: u */
    int16_t at;            /* 34: a_t */
    int16_t w16[3];        /* 36: w */
    int16_t ep;            /* 42: E */
    const int32_t *qp;     /* 44: q⁻ (Q30) */
    const int16_t *q16;    /* 46 (MSP430): q⁻ (Q15) */
} pf_post_t;
#if DIPAHRS_MUL_ASM
#include <stddef.h>
typedef char pf_post_layout_ok[(offsetof(pf_post_t, v) == 16u && offsetof(pf_post_t, u16) == 28u &&
                                offsetof(pf_post_t, at) == 34u && offsetof(pf_post_t, w16) == 36u &&
                                offsetof(pf_post_t, ep) == 42u && offsetof(pf_post_t, qp) == 44u &&
                                offsetof(pf_post_t, q16) == 46u) ? 1 : -1];
unsigned dq__pf_post(pf_post_t *p, int32_t q_post[4]);
#define pf_post(p, q_post) dq__pf_post((p), (q_post))
#else
static unsigned pf_post(pf_post_t *p, int32_t q_post[4])
{
    unsigned i;
    {
        /* W in [2^14, 2^21) (the largest weight alone is > 2^14) = mw·2^xw, mw in [2^15, 2^16);
         * z = 1/(2√(mw/2^16)) (Q15) → z² = 2^44/mw; r = z²/2^15 in (2^13, 2^15];
         * ḡ·2^(14+xw) = Γ·r / 2^15 (|Γ/W| <= 510), then ḡ in Q6 */
        int xw;
        uint16_t mw = norm16_call(p->w, &xw), z = pf_invsqrt_u16(mw);
        uint32_t zz = dq_mul_u16(z, z);
        int16_t r = (int16_t)((zz >= ((uint32_t)1 << 30)) ? INT16_MAX : (int32_t)(zz >> 15));
        int16_t gm[3], v16[3];
        int32_t *v = p->v;
        uint32_t vmax = 0u;
        int bl = 0, sv = 0;
        for (i = 0; i < 3u; i++) v[i] = dq_mul_s32_s16_q15(p->gam[i], r);
        pf_shiftn(v, gm, 3u, PF_SHSAT, -(8 + xw));
        /* v = M·ḡ: the mean half-angle in units 2^−(E+15); |v| < 2^30 (|ḡ| <= 510 and the bound) */
        /* v = M·ḡ = a_t·ḡ + w·(u·ḡ): u·ḡ in Q5 (|u·ḡ| <= |ḡ| < 2^15.8 in Q6) */
        {
            int32_t ug = dq_dot3_s16(p->u16[0], gm[0], p->u16[1], gm[1], p->u16[2], gm[2]);
            int16_t ug5 = (int16_t)dq_rshr32(ug, 16u);
            /* (= a_t·ḡ + 2·w·ug5 as one exact three-product chain) */
            for (i = 0; i < 3u; i++) v[i] = dq_dot3_s16(p->at, gm[i], p->w16[i], ug5, p->w16[i], ug5);
        }
        for (i = 0; i < 3u; i++) {
            if (dq_abs32(v[i]) > vmax) vmax = dq_abs32(v[i]);
        }
        if (vmax != 0u) {
            (void)norm16_call(vmax, &bl);
            bl += 16;                                      /* bit length of max|v_i| */
        }
        if (bl <= p->ep + 5) {
            /* |v| < 2^−10: q⁺ = q⁻ + q⁻ ⊗ (0, v) − q⁻·|v|²/2. v as 14-bit mantissas (units
             * 2^−(E+15−sv)), c = q16 ⊗ (0, v) with Q15 q⁻, shifted to Q30 once; h = |v|²/2
             * in Q30 (< 2^11) */
            const int16_t *q16 = p->q16;
            int32_t c[4], h;
            sv = (bl > 14) ? bl - 14 : 0;
            pf_shiftn(v, v16, 3u, PF_SH16, -sv);
            {
                /* q ⊗ (0, v) = a* ⊗ (0, v) with a = q* */
                int16_t qc[4], v4[4];
                qc[0] = q16[0]; qc[1] = (int16_t)-q16[1]; qc[2] = (int16_t)-q16[2]; qc[3] = (int16_t)-q16[3];
                v4[0] = 0; v4[1] = v16[0]; v4[2] = v16[1]; v4[3] = v16[2];
                qconjmul16(qc, v4, c, true);
            }
            h = pf_shift(dq_dot3_s16(v16[0], v16[0], v16[1], v16[1], v16[2], v16[2]), 2 * sv - 1 - 2 * p->ep);
            /* q16·c = 0 exactly, so q⁻·c = δq·c with δq = q⁻ − q16·2^15 (the rounding
             * residues, |δq| <= 2^14): removing that radial part as well keeps |q⁺| = 1 to
             * ~2 LSB (c/2^7 < 2^14 as int16, four products < 2^30; δq·c/2^30 < 2^7) */
            {
                int32_t racc = 0;
                pf_shiftn(c, c, 4u, PF_SH32, sv - p->ep);
                for (i = 0; i < 4u; i++) {
                    int16_t dq = (int16_t)((int16_t)(((uint16_t)p->qp[i] + 0x4000u) & 0x7FFFu) - 0x4000);
                    racc += dq_mul_s16(dq, (int16_t)dq_rshr32(c[i], 7u));
                }
                h += dq_rshr32(racc, 23u);
            }
            for (i = 0; i < 4u; i++) {
                /* (dq_mul_s16_q15 = dq_rshr32(q16·h, 15): q16 >= −(2^15 − 1), no saturation) */
                q_post[i] = p->qp[i] + c[i] - dq_mul_s16_q15(q16[i], (int16_t)h);
            }
            return 0u;
        }
        return 1u;                                         /* |v| >= 2^−10: pf_update */
    }
}
#endif
/* Engineer C (round 7): Δ = q⁻ − σ·q̃ and the e term of the block exponent's bound:
 *   dl_i = neg ? qp_i + qm_i : qp_i − qm_i (Q30, exact: |Δ_i| < 2^31 by the callers),
 *   returns (max_i |dl_i| >> 3) + 1 (Q26, |·| as uint32, the shift truncating).
 * The F1611: pf_msp430.S's dq__pf_dl; the portable C below (host, F5437A) its model. */
#if DIPAHRS_MUL_ASM
uint32_t dq__pf_dl(const int32_t qp[4], const int32_t qm[4], int32_t dl[4], unsigned neg);
#define pf_dl(qp, qm, dl, neg) dq__pf_dl((qp), (qm), (dl), (neg))
#else
static uint32_t pf_dl(const int32_t qp[4], const int32_t qm[4], int32_t dl[4], unsigned neg)
{
    uint32_t dmax = 0u;
    unsigned i;
    for (i = 0; i < 4u; i++) {
        dl[i] = (neg != 0u) ? qp[i] + qm[i] : qp[i] - qm[i];
        if (dq_abs32(dl[i]) > dmax) dmax = dq_abs32(dl[i]);
    }
    return (dmax >> 3) + 1u;
}
#endif

/* Engineer C (round 7): w = a_h·u, K·w and G in one routine (pf_update's per-sample G):
 *   w_i = dq_mul_s16_q15(a_h, u_i) (Q15 product, round half up; only (−2^15)² saturates);
 *   h[1..3] = −e_v (e_v = h[4..6] >= −(2^15 − 1)); K·w = e_w·w + e_v × w (exact int32 sums,
 *   as qconjmul16 of (e_w, −e_v) and (0, w)), h[7..9] = rshr15_sat16 of it (Q30 → Q15 units,
 *   round half up, saturated); then G = pf_gmat(h). In: h[0] = e_w, h[4..6], h[10..12] = u,
 *   h[13] = a_t. The F1611: pf_msp430.S's dq__pf_kwg (ending in dq__pf_gmat); the portable C
 *   below (host, F5437A) its model. */
#if DIPAHRS_MUL_ASM
void dq__pf_kwg(int16_t h[14], int16_t G[9], int16_t ah, int16_t w16[3]);
#define pf_kwg(h, G, ah, w16) dq__pf_kwg((h), (G), (ah), (w16))
#else
static void pf_kwg(int16_t h[14], int16_t G[9], int16_t ah, int16_t w16[3])
{
    int16_t w4[4];
    int32_t t[4];
    unsigned i;
    for (i = 0; i < 3u; i++) w16[i] = dq_mul_s16_q15(ah, h[10u + i]);
    h[1] = (int16_t)-h[4]; h[2] = (int16_t)-h[5]; h[3] = (int16_t)-h[6];
    w4[0] = 0; w4[1] = w16[0]; w4[2] = w16[1]; w4[3] = w16[2];
    qconjmul16(h, w4, t, false);                      /* K·w = e_w·w + e_v × w */
    pf_q15n(t + 1, h + 7, 3u, 0u);
    pf_gmat(h, G);
}
#endif

/* ---- end engineer C (round 7) ---- */

/* Engineer G (round 8): pf_update's per-sample front half in two routines, same values:
 *   pf_e(qp, qm, gh, dl): q̃16 = rshr15_sym16(q̃) (gh[14..17]), q⁻16 = rshr15_sym16(q⁻)
 *     (gh[18..21]), t = q̃16* ⊗ q⁻16 (exact Q30 sums, in dl), neg = t_w < 0, e_w =
 *     rshr15_sym16(|t_w|) (gh[0]), e_v = σ·rshr15_sym16(t_v) (gh[4..6]), σ·q̃16 (gh[14..17]:
 *     negating ±(2^15 − 1) is exact), then dl = Δ and the returned e term by pf_dl; returns
 *     that term (< 2^29) | neg << 31.
 *   pf_ev9(sq, dl, ev9, s): dm = (int16)pf_shift(dl, s) (PF_SH16), es = sq* ⊗ dm (no w; sq =
 *     σ·q̃16, so es = σ·(q̃16* ⊗ Δ)_v, exact int32), ev9_i = floor(es_i / 2^5) + 2^8; dl is
 *     scratch.
 * The F1611: pf_msp430.S's dq__pf_e / dq__pf_ev9; the portable C below (host, F5437A) their model. */
#if DIPAHRS_MUL_ASM
uint32_t dq__pf_e(const int32_t qp[4], const int32_t qm[4], int16_t gh[22], int32_t dl[4]);
void dq__pf_ev9(const int16_t sq[4], int32_t dl[4], int32_t ev9[3], int s);
#define pf_e(qp, qm, gh, dl) dq__pf_e((qp), (qm), (gh), (dl))
#define pf_ev9(sq, dl, ev9, s) dq__pf_ev9((sq), (dl), (ev9), (s))
#else
static uint32_t pf_e(const int32_t qp[4], const int32_t qm[4], int16_t gh[22], int32_t dl[4])
{
    int16_t *qm16 = gh + 14;
    unsigned i, neg;
    pf_q15n(qm, qm16, 4u, 1u);
    pf_q15n(qp, gh + 18, 4u, 1u);
    qconjmul16(qm16, gh + 18, dl, true);               /* t = q̃16* ⊗ q⁻16 (Q30) */
    neg = (dl[0] < 0) ? 1u : 0u;
    if (neg != 0u) dl[0] = -dl[0];
    pf_q15n(dl, gh, 1u, 1u);
    pf_q15n(dl + 1, gh + 4, 3u, 1u);
    if (neg != 0u) {
        for (i = 4u; i < 7u; i++) gh[i] = (int16_t)-gh[i];
        for (i = 0; i < 4u; i++) qm16[i] = (int16_t)-qm16[i];
    }
    return pf_dl(qp, qm, dl, neg) | ((uint32_t)neg << 31);
}
static void pf_ev9(const int16_t sq[4], int32_t dl[4], int32_t ev9[3], int s)
{
    int16_t dm[4];
    unsigned i;
    pf_shiftn(dl, dm, 4u, PF_SH16, s);
    qconjmul16(sq, dm, dl, false);
    for (i = 0; i < 3u; i++) ev9[i] = pf_asr5(dl[i + 1u]) + 256;
}
#endif
/* ---- end engineer G (round 8) ---- */

/* s · k for the distortion shrink k in (0, 1] (Q30): k = 1 exactly leaves s; otherwise k to
 * Q15 (rounded) and one 32×16 product (relative 2^−15 of k: the spread's ~14-bit scales
 * a_t, a_h do not see it). */
static int32_t pf_scale(int32_t s, int32_t k_q30)
{
    if (k_q30 >= DQ_ONE_Q30) return s;
    return dq_mul_s32_s16_q15(s, rshr15_sat16(k_q30));
}

void pf_update(dipahrs_state_t *st, const int32_t qp[4], const int32_t qm[4], const int32_t up[3],
               int32_t shrink_q30, int32_t q_post[4])
{
    const dipahrs_settings_t *set = &st->settings;
    unsigned n = set->particles, i;
    int16_t gj[3u * DIPAHRS_MAX_PARTICLES];
    pf_loop_t cx;
    pf_lw_t lw;
    uint16_t *lm = lw.lm;
    int16_t *G = cx.G;
    int32_t *ev9 = cx.ev9;
    int32_t s_t = st->s_t_q30, s_h, ds, dl[4];
    /* pf_gmat's inputs (u16, ek in place), then σ·q̃16 and q⁻16 (engineer G, round 8: pf_e) */
    int16_t gh[22];
    int16_t *u16 = gh + 10, *qm16 = gh + 14, *qp16 = gh + 18, at, ah, w16[3];
    uint32_t einf = 0, bq, eps32 = 0u;
    int ep, xmax = INT16_MIN, eps_x = 0, eps_sh = 0;
    pf_post_t post;
    bool aniso = set->anisotropic, eps_small = true;

    if (aniso) {
        s_h = pf_scale(st->s_h_q30, shrink_q30);
    } else {
        s_t = pf_scale(s_t, shrink_q30);
        s_h = s_t;
    }
    ds = s_h - s_t;                              /* both in [0, 2^31): no overflow */

    /* u = R(q⁻)ᵀ·e_z, the earth vertical in the sensor frame (the caller's rotation matrix
     * row: 2(xz − wy), 2(yz + wx), 1 − 2(x² + y²)), Q15 */
    pf_q15n(up, u16, 3u, 0u);

    /* e = q̃* ⊗ q⁻ from the small difference Δ = q⁻ − σ·q̃ (σ = ±1, the sign of q̃·q⁻, so
     * that e_w >= 0; the sign of e does not change |f|): σ·e = |q̃|²·(1, 0) + σ·q̃* ⊗ Δ, so
     * the vector part is exactly σ·(q̃* ⊗ Δ)_v — computed below, after the block exponent,
     * with Q15 q̃ and Δ as mantissas in units 2^−(E−1) (Δ in Q30) (16×16 products). e_w and e_v for
     * K = e_w·I + [e_v]× only need Q15: from the Q15 product q̃16* ⊗ q⁻16. */
    /* (engineer G, round 8: q̃16, q⁻16, e_w, σ·e_v, σ·q̃16, Δ and the e term in one routine,
     * pf_e; σ·q̃16 for ev9 below) */
    einf = pf_e(qp, qm, gh, dl) & 0x7FFFFFFFu;

    /* Block exponent: B (Q26) bounds max|e_i| + 1.75·max|d_i| over every possible draw:
     * s_t·K1 and |ds|·K2 from the top 15 bits, rounded up (K in Q12, ceil) */
    {
        uint16_t st15 = (uint16_t)((uint32_t)s_t >> 16), ds15 = (uint16_t)(dq_abs32(ds) >> 16);
        bq = einf + dq_mul_u16((uint16_t)(st15 + 1u), (uint16_t)PF_K1_Q12)
             + dq_mul_u16((uint16_t)(ds15 + 1u), (uint16_t)PF_K2_Q12) + 2u;   /* < 2^31 */
    }
    bq += bq >> 7;                               /* margin for the roundings */
    {
        int xb;
        (void)norm16_call(bq, &xb);
        ep = 25 - xb;                            /* 41 − bit length: B · 2^ep < 2^15 */
    }
    /* a = s/(2σ_g)·2^(ep+9) (Q9): s (Q30) × 1/(2σ_g) in Q22 (16 bits), then 2^(ep−28) */
    {
        int32_t sa[2];
        int16_t a2[2];
        sa[0] = dq_mul_s32_s16_q15(s_t, PF_INV_2SG_Q22);
        sa[1] = aniso ? dq_mul_s32_s16_q15(ds, PF_INV_2SG_Q22) : 0;   /* sat16(0 · 2^k) = 0 */
        pf_shiftn(sa, a2, 2u, PF_SHSAT, ep - 28);
        at = a2[0];
        ah = a2[1];
    }
    {
        /* Δ in units 2^−(E−1): |Δ_i|·2^E < 2^14 by the bound; es = σ·(q̃16* ⊗ Δ)_v in units
         * 2^−(E+14) (|es| < 2^30); ev9 = e_v·2^(E+9) (floor) + 2^8 (f's rounding) */
        /* (engineer G, round 8: pf_ev9 with σ·q̃16: es = σ·(q̃16* ⊗ Δ)_v exactly) */
        pf_ev9(qm16, dl, ev9, ep - 31);
    }

    /* M = a_t·I + w uᵀ (w = a_h·u, Q9) is never formed: G = K·M = a_t·K + (K·w) uᵀ (Q9), each
     * entry one rounding of a two-product sum (|a_t·K_ij| + |(K·w)_i·u_j| < 2^30 by the bound) */
    /* (dq_mul_s16_q15 = rshr15_sat16 of the product: both saturate only (−2^15)² to 2^15 − 1) */
    /* (engineer C, round 7: w, −e_v, K·w and G in one routine, pf_kwg) */
    gh[13] = at;                                 /* (gh[0] = e_w: pf_e) */
    pf_kwg(gh, G, ah, w16);

    /* ε₁ in units of mantissa² (exact or truncated) */
    if (st->eps_m != 0u) {
        eps_x = st->eps_x + 2 * ep;
        if (eps_x >= 0 && eps_x < 16) {
            /* < 2^31; the shift as a product by pf_pow2[16 − k] = 2^k (no 32-bit shift helper) */
            eps32 = (eps_x == 0) ? st->eps_m : dq_mul_u16(st->eps_m, pf_pow2[16 - eps_x]);
        } else if (eps_x < 0) {
            eps32 = (eps_x > -16) ? (uint32_t)(st->eps_m >> (unsigned)(-eps_x)) : 0u;
        } else {
            /* ε₁ >= 2^31: A, B, C in units 2^eps_sh (ε₁ exact, the squares truncated: relative
             * error < 2^−30 of A >= ε₁) */
            eps_small = false;
            eps_sh = (eps_x - 15 > 31) ? 31 : eps_x - 15;
            eps32 = (uint32_t)st->eps_m << 15;
        }
    }

    cx.n = (uint16_t)n;
    cx.eps32 = eps32;
    cx.big = eps_small ? 0u : 1u;
    cx.eps_sh = (unsigned)eps_sh;
    xmax = pf_particles(&cx, st->lanes, gj, &lw);

    /* second pass: common exponent (l_j = L_j aligned, in place), then W = ΣL and
     * Γ = ΣL·g as four exact multiply-accumulate sums (|L·g| < 2^24, N <= 64) */
#if DIPAHRS_MUL_ASM
    post.w = dq__pf_sums(lm, gj, n, xmax, post.gam);   /* the same in one loop */
#else
    post.w = pf_align(lm, lw.lx, n, xmax);
    post.gam[0] = pf_macs_sum(gj, lm, n);
    post.gam[1] = pf_macs_sum(gj + 1, lm, n);
    post.gam[2] = pf_macs_sum(gj + 2, lm, n);
#endif

    /* engineer C (round 7): the tail as one routine (pf_post above); the general case here */
    post.ep = (int16_t)ep;
    post.qp = qp;
    post.q16 = qp16;
    for (i = 0; i < 3u; i++) {
        post.u16[i] = u16[i];
        post.w16[i] = w16[i];
    }
    post.at = at;
    if (pf_post(&post, q_post) != 0u) {
        /* the general case: P = (1, v) in Q29 (|v_i| clamped at 1), normalise(q⁻ ⊗ P) */
        const int32_t *v = post.v;
        int32_t P[4], qq[4];
        P[0] = (int32_t)1 << 29;
        for (i = 0; i < 3u; i++) {
            int32_t t = dq_shift32(v[i], 14 - ep);
            P[i + 1u] = (t > ((int32_t)1 << 29)) ? ((int32_t)1 << 29) : ((t < -((int32_t)1 << 29)) ? -((int32_t)1 << 29) : t);
        }
        dq_quat_mul(qp, P, qq);
        dq_quat_normalize(qq, q_post);
    }
}
