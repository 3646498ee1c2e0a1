/*
 * pf_kernel.c -- bench kernel for pf.c's MSP430 assembly helpers (engineer F, round 2):
 * norm16 (branchy inline assembly) and the second pass (W and the Γ sums: since round 3
 * pf_msp430.S's fused dq__pf_sums), run in the simulated MSP430F1611 against Python models
 * (tests/test_core_pf.py). pf.c is included (its helpers are static); its pf_update is
 * renamed so that the core's own copy links unchanged.
 *
 * Record (4 words w0..w3, the "mul" block): emits, in order,
 *   u16 m, s16 x   norm16(v1), v1 = (w1:w0) | 1
 *   u16 m, s16 x   norm16(v2), v2 = ((w1:w0) >> (w2 & 31)) | 1
 *   u32 W, u16 n   W = Σ aligned l of n = (w3 & 7) + 1 weights (below)
 *   3 × s32        Γ_k = Σ aligned l · g[3j + k], k = 0, 1, 2
 * with l_k = (w[k & 3] ^ 0x9E37·k) & 0x7FFF, x_k = (w[(k + 1) & 3] >> (k & 7)) & 31,
 * xmax = max x_k, g_i = (w[i & 3] >> (i % 5)) % 1021 − 510 (|g| <= 510).
 */
#include <stdint.h>

#ifndef PFK_HOST
#include "bench.h"
#endif

#define pf_update pf_kernel_unused_pf_update
#include "../../../core/src/pf.c"
#undef pf_update

/* engineer A (round 3): pf.c's particle loop (the MSP430 build: pf_msp430.S) on a case made
 * from the record's four words by a seeded xorshift32 -- shared with the host harness of
 * tests/test_msp430_pf.py (PFK_HOST: only this part, run with the portable loop):
 *   mode 0 (1/16): G = 0, each ev9_i in [0, 2^9) or larger: f components exactly 0, ε₁ = 0
 *                  in half of them (A, B or C = 0: L = ∞);
 *   mode 1 (1/16): full-range G, |ev9| < 2^30: f saturates (asr9_sat16's both sides);
 *   mode 2, 3:     c->big (ε₁ >= 2^31: weights_big), eps_sh in 1..31;
 *   otherwise:     G and ev9 at random scales, ε₁ random below 2^31 (or 0);
 *   n = 1..8 particles, random non-zero lanes. */
#define PFK_LN 8u
static uint32_t pfk_s;
static uint16_t pfk_next(void)
{
    pfk_s ^= pfk_s << 13;
    pfk_s ^= pfk_s >> 17;
    pfk_s ^= pfk_s << 5;
    return (uint16_t)(pfk_s >> 7);
}
static uint32_t pfk_next32(void)
{
    uint32_t hi = pfk_next();
    return (hi << 16) | pfk_next();
}
static void pfk_case(const uint16_t w[4], pf_loop_t *c, uint32_t lanes[PFK_LN])
{
    unsigned k, mode;
    pfk_s = (((uint32_t)w[1] << 16) | w[0]) ^ ((uint32_t)w[2] << 9) ^ ((uint32_t)w[3] << 21);
    if (pfk_s == 0u) pfk_s = 0x2545F491u;
    mode = pfk_next() & 15u;
    c->n = (uint16_t)(1u + (pfk_next() & 7u));
    c->big = 0u;
    c->eps_sh = 0u;
    for (k = 0; k < PFK_LN; k++) {
        lanes[k] = pfk_next32();
        if (lanes[k] == 0u) lanes[k] = 1u;
    }
    for (k = 0; k < 9u; k++) {
        uint16_t r = pfk_next();
        if (mode == 0u) c->G[k] = 0;
        else if (mode == 1u) c->G[k] = (int16_t)(r ^ 0x8000u) ;
        else c->G[k] = (int16_t)((int16_t)r >> (pfk_next() & 15u));
    }
    for (k = 0; k < 3u; k++) {
        uint32_t r = pfk_next32();
        if (mode == 0u) c->ev9[k] = (pfk_next() & 1u) ? (int32_t)(r & 511u) : (int32_t)(r & 0xFFFFu);
        else if (mode == 1u) c->ev9[k] = (int32_t)(r >> 2) - 0x20000000;
        else c->ev9[k] = (int32_t)(r >> (2u + (pfk_next() & 15u))) - (int32_t)(r >> 3 & 0x3FFFFu);
    }
    if (mode == 2u || mode == 3u) {
        c->big = 1u;
        c->eps_sh = 1u + (pfk_next() % 31u);
        c->eps32 = (uint32_t)(pfk_next() | 1u) << 15;
    } else if ((mode == 0u && (pfk_next() & 1u)) || (pfk_next() & 7u) == 0u) {
        c->eps32 = 0u;
    } else {
        unsigned sh = 1u + (pfk_next() & 31u) % 31u;   /* (sequenced: one draw per statement) */
        c->eps32 = pfk_next32() >> sh;
    }
}

/* engineer C (round 7): a case of pf_update's tail (pf_post: dq__pf_post on the F1611) from
 * the record's words, shared with the host harness: W in [2^14, 2^21) (at both ends now and
 * then), |Γ_i| <= 510·W (±510·W now and then), u with |u_i| <= 18918 (|u| <= 1), a_t and w at
 * random scales below 2^13, E in [−6, 40] (both paths: bl <= E + 5 or not; 1/16 of them
 * tiny v with E in [−6, 5]: h and c shifted left), qp with
 * |qp_i| < 3·2^28 and q16 = its symmetric Q15 copy (pf_q15n). */
static void pfk_post_case(const uint16_t w[4], pf_post_t *p, int32_t qp[4], int16_t q16[4])
{
    unsigned k, mode;
    uint32_t W;
    pfk_s = (((uint32_t)w[3] << 16) | w[2]) ^ ((uint32_t)w[0] << 7) ^ ((uint32_t)w[1] << 19) ^ 0xC7C7C7C7u;
    if (pfk_s == 0u) pfk_s = 0x2545F491u;
    mode = pfk_next() & 15u;
    W = pfk_next32();                          /* (sequenced: one draw per statement) */
    W = 16384u + (W >> (11u + (pfk_next() & 7u)));
    if (W >= 2097152u) W = 2097151u;
    if (mode == 0u) W = 16384u;
    if (mode == 1u) W = 2097151u;
    p->w = W;
    for (k = 0; k < 3u; k++) {
        uint32_t span = 1020u * W + 1u;
        int32_t g = (int32_t)(pfk_next32() % span) - (int32_t)(510u * W);
        if (mode == 2u || (pfk_next() & 31u) == 0u) g = (pfk_next() & 1u) ? (int32_t)(510u * W) : -(int32_t)(510u * W);
        p->gam[k] = g;
        p->u16[k] = (int16_t)((int32_t)(pfk_next() % 37837u) - 18918);
        p->w16[k] = (int16_t)((int16_t)(pfk_next() & 0x3FFFu) - 0x2000);
        p->w16[k] = (int16_t)(p->w16[k] / (int16_t)(1 << (pfk_next() % 12u)));
        p->v[k] = 0x5A5A5A5A;
    }
    p->at = (int16_t)((int16_t)(pfk_next() & 0x3FFFu) - 0x2000);
    p->at = (int16_t)(p->at / (int16_t)(1 << (pfk_next() % 12u)));
    p->ep = (int16_t)((int16_t)(pfk_next() % 47u) - 6);
    if (mode == 3u) {
        /* tiny v (|ḡ| <= 8, a_t = ±1, w = 0) with E in [−6, 5]: the left shifts of h and c */
        for (k = 0; k < 3u; k++) {
            p->gam[k] = (int32_t)(pfk_next32() % ((W >> 2) + 1u)) - (int32_t)(W >> 3);
            p->w16[k] = 0;
        }
        p->at = (pfk_next() & 1u) ? 1 : -1;
        p->ep = (int16_t)((int16_t)(pfk_next() % 12u) - 6);
    }
    for (k = 0; k < 4u; k++) {
        qp[k] = (int32_t)(pfk_next32() % 1610612737u) - 805306368;
    }
    pf_q15n(qp, q16, 4u, 1u);
    p->qp = qp;
    p->q16 = q16;
}

/* engineer C (round 7): a case of pf_kwg (dq__pf_kwg on the F1611): e_w in [0, 2^14),
 * e_v in ±(2^14 − 1), u full int16 (−2^15 too), a_h full int16 ((−2^15)² now and then), a_t in
 * ±(2^15 − 1); 1/8 aligned extremes, |K·w| ≈ 1.5·2^30 (kw saturates, both signs) */
static void pfk_kwg_case(const uint16_t w[4], int16_t h[14], int16_t *ah)
{
    unsigned k;
    pfk_s = (((uint32_t)w[1] << 16) | w[3]) ^ ((uint32_t)w[2] << 11) ^ ((uint32_t)w[0] << 23) ^ 0x3C6EF372u;
    if (pfk_s == 0u) pfk_s = 0x2545F491u;
    for (k = 0; k < 14u; k++) h[k] = 0x5A5A;
    h[0] = (int16_t)(pfk_next() & 0x3FFFu);
    for (k = 4u; k < 7u; k++) h[k] = (int16_t)((int16_t)(pfk_next() % 32767u) - 16383);
    for (k = 10u; k < 13u; k++) h[k] = (int16_t)pfk_next();
    h[13] = (int16_t)((int16_t)(pfk_next() % 65535u) - 32767);
    *ah = (int16_t)pfk_next();
    k = pfk_next() & 7u;
    if (k == 0u) {
        *ah = INT16_MIN;
        h[10u + (pfk_next() % 3u)] = INT16_MIN;
    } else if (k == 1u) {
        /* aligned extremes: |K·w| ≈ 1.5·2^30, kw saturates (its sign from the draws) */
        int16_t sg = (pfk_next() & 1u) ? 1 : -1;
        h[0] = 16383;
        h[4] = 0;
        h[5] = 16383;                     /* kw_x = 3·sg·16383·32766 / 2^15 */
        h[6] = -16383;
        *ah = 32767;
        for (k = 10u; k < 13u; k++) h[k] = (int16_t)(sg * 32767);
    }
}

/* engineer G (round 8): a case of pf_e and pf_ev9 (dq__pf_e / dq__pf_ev9 on the F1611).
 * pf_e: q⁻, q̃ with |q_i| <= 2^30 (the four Q15 products' sum < 2^31): q̃ random, q⁻ random
 *   at scales 2^−1..2^−12; 1/4 q̃ = ±q⁻ plus a small difference (both signs σ); 1/8 one
 *   component of each at ±2^30, the rest at 2^−3 (the Q15 roundings saturate: 2^15 − 1,
 *   −2^15 → −(2^15 − 1)); gh marked 0x5A5A.
 * pf_ev9: sq in ±(2^15 − 1), s = −1..−17 with |Δ_i| < 2^(13 − s) (|dm| <= 2^13: the sums
 *   < 2^31) or s = 0..2 with |Δ_i| < 2^(13 − s). */
static void pfk_e_case(const uint16_t w[4], int32_t qp[4], int32_t qm[4], int16_t gh[22])
{
    unsigned k, mode;
    pfk_s = (((uint32_t)w[2] << 16) | w[1]) ^ ((uint32_t)w[3] << 7) ^ ((uint32_t)w[0] << 19) ^ 0x9E3779B9u;
    if (pfk_s == 0u) pfk_s = 0x2545F491u;
    mode = pfk_next() & 7u;
    for (k = 0; k < 4u; k++) {
        unsigned sh = 1u + pfk_next() % 12u;       /* |q⁻16| <= 2^14: the sums < 2^31 */
        qp[k] = (int32_t)(pfk_next32() % 2147483649u) - 1073741824;
        qp[k] /= (int32_t)1 << sh;
        qm[k] = (int32_t)(pfk_next32() % 2147483649u) - 1073741824;
    }
    if (mode < 2u) {                      /* q̃ = ±q⁻ + small */
        for (k = 0; k < 4u; k++) {
            int32_t d = (int32_t)(pfk_next() % 4097u) - 2048;
            int32_t q = (qp[k] > 1073741824 - 2048) ? 1073741824 - 2048
                        : ((qp[k] < -1073741824 + 2048) ? -1073741824 + 2048 : qp[k]);
            qm[k] = ((mode == 0u) ? q : -q) + d;
        }
    } else if (mode == 2u) {              /* the Q15 saturations: one component ±2^30 each */
        unsigned jp = pfk_next() & 3u, jm = pfk_next() & 3u;
        for (k = 0; k < 4u; k++) {
            qp[k] /= 8;
            qm[k] /= 8;
        }
        qp[jp] = (pfk_next() & 1u) ? 1073741824 : -1073741824;
        qm[jm] = (pfk_next() & 1u) ? 1073741824 : -1073741824;
    }
    for (k = 0; k < 22u; k++) gh[k] = 0x5A5A;
}
static void pfk_ev9_case(const uint16_t w[4], int16_t sq[4], int32_t dl[4], int *s)
{
    unsigned k, r;
    int32_t lim;
    pfk_s = (((uint32_t)w[3] << 16) | w[2]) ^ ((uint32_t)w[0] << 5) ^ ((uint32_t)w[1] << 17) ^ 0x7F4A7C15u;
    if (pfk_s == 0u) pfk_s = 0x2545F491u;
    r = pfk_next() % 20u;
    *s = (r < 17u) ? -(int)(r + 1u) : (int)(r - 17u);
    lim = (int32_t)1 << (13 - *s);
    for (k = 0; k < 4u; k++) {
        sq[k] = (int16_t)((int16_t)(pfk_next() % 65535u) - 32767);
        dl[k] = (int32_t)(pfk_next32() % (2u * (uint32_t)lim - 1u)) - (lim - 1);
    }
    if ((pfk_next() & 7u) == 0u) {        /* extremes: sq = ±(2^15 − 1), |Δ| at the limit */
        for (k = 0; k < 4u; k++) {
            sq[k] = (pfk_next() & 1u) ? 32767 : -32767;
            dl[k] = (pfk_next() & 1u) ? lim - 1 : -(lim - 1);
        }
    }
}

#ifndef PFK_HOST

const uint16_t bench_kernel_record_words = 4;

#define PFK_N 8u
static uint16_t r_m[2];
static int16_t r_x[2];
static uint32_t r_w;
static uint16_t r_l[PFK_N];
static unsigned r_n;
static int32_t r_g[3];
static pf_loop_t p_c;
static uint32_t p_lanes[PFK_LN];
static int16_t p_gj[3u * PFK_LN];
static pf_lw_t p_lw;
static int16_t p_xmax;
static unsigned p_n;
static int32_t q_out[4];
static int32_t a2_sh[4];                 /* engineer A2 (round 4): pf_shiftn's output ... */
static int16_t a2_q[4];                  /* ... and pf_q15n's */
static int16_t a2_G[9];                  /* ... and pf_gmat's */
static unsigned c7_r;                    /* engineer C (round 7): pf_post's result, v, q_post */
static int32_t c7_v[3], c7_q[4];
static int32_t c7_dl[4];                 /* ... and pf_dl's Δ and e term */
static uint32_t c7_e;
static int16_t c7_h[14], c7_G[9], c7_w[3];  /* ... and pf_kwg's */
static uint32_t g8_r;                    /* engineer G (round 8): pf_e's result, gh, Δ ... */
static int16_t g8_gh[22];
static int32_t g8_dl[4];
static int32_t g8_ev9[3];                /* ... and pf_ev9's */

void bench_kernel_init(void)
{
    bench_out_text("#pf helpers\n");
}

void bench_kernel_step(const int16_t *rec)
{
    uint16_t w[4];
    int16_t g[3u * PFK_N], lx[PFK_N];
    uint32_t v;
    unsigned k;
    int x, xmax = 0;
    for (k = 0; k < 4u; k++) w[k] = (uint16_t)rec[k];
    v = ((uint32_t)w[1] << 16) | w[0];
    r_m[0] = norm16(v | 1u, &x);
    r_x[0] = (int16_t)x;
    r_m[1] = norm16((v >> (w[2] & 31u)) | 1u, &x);
    r_x[1] = (int16_t)x;
    r_n = (w[3] & 7u) + 1u;
    for (k = 0; k < r_n; k++) {
        r_l[k] = (uint16_t)((w[k & 3u] ^ (uint16_t)(0x9E37u * k)) & 0x7FFFu);
        lx[k] = (int16_t)((w[(k + 1u) & 3u] >> (k & 7u)) & 31u);
        if (lx[k] > xmax) xmax = lx[k];
    }
    for (k = 0; k < 3u * r_n; k++) g[k] = (int16_t)((int16_t)((w[k & 3u] >> (k % 5u)) % 1021u) - 510);
#if DIPAHRS_MUL_ASM
    {
        /* engineer A (round 3): the fused second pass (dq__pf_sums, lm not written) */
        pf_lw_t lw;
        for (k = 0; k < r_n; k++) {
            lw.lm[k] = r_l[k];
            lw.lx[k] = lx[k];
        }
        r_w = dq__pf_sums(lw.lm, g, r_n, xmax, r_g);
    }
#else
    r_w = pf_align(r_l, lx, r_n, xmax);
    for (k = 0; k < 3u; k++) r_g[k] = pf_macs_sum(g + k, r_l, r_n);
#endif
    pfk_case(w, &p_c, p_lanes);
    p_n = p_c.n;
    p_xmax = pf_particles(&p_c, p_lanes, p_gj, &p_lw);
    {
        /* qconjmul16 (pf_msp430.S) of a = the words (−2^15 → −2^15 + 1), b = a rotated and
         * mixed; want_w from w3's bit 0 (out[0] = 0x5A5A5A5A marks "not written") */
        int16_t a[4], b[4];
        for (k = 0; k < 4u; k++) {
            a[k] = (int16_t)w[k];
            if (a[k] == INT16_MIN) a[k] = INT16_MIN + 1;
            b[k] = (int16_t)(w[(k + 1u) & 3u] ^ (uint16_t)(0x3C5Au * k));
        }
        q_out[0] = 0x5A5A5A5A;
        qconjmul16(a, b, q_out, (w[3] & 1u) != 0u);
    }
    {
        /* engineer A2 (round 4): the batch conversions pf_shiftn / pf_q15n (pf_msp430.S on
         * the F1611) of x = four int32 from the words; shiftn: n = (w0 & 3) + 1, mode =
         * w3 % 3, s = (w2 % 48) − 36 (left shifts up to 11, modulo 2^32; k >= 32 → 0), the
         * rest of the output marked 0x5A5A5A5A; q15n: all four, |x| < 2^31 − 2^14, sym =
         * w3 & 2 */
        int32_t x[4];
        unsigned n = (w[0] & 3u) + 1u, mode = w[3] % 3u;
        for (k = 0; k < 4u; k++) {
            uint32_t u = ((uint32_t)w[(k + 1u) & 3u] << 16) | w[k];
            x[k] = (int32_t)(u >> (w[(k + 2u) & 3u] & 15u));        /* (two's complement) */
            if ((w[2] & 8u) != 0u) x[k] = (int32_t)(u ^ 0x80000000u);
            a2_sh[k] = 0x5A5A5A5A;
        }
        pf_shiftn(x, a2_sh, n, mode, (int)(w[2] % 48u) - 36);
        for (k = 0; k < 4u; k++) {
            if (x[k] > INT32_MAX - 16384) x[k] = INT32_MAX - 16384;
            if (x[k] < INT32_MIN + 16385) x[k] = INT32_MIN + 16385;
        }
        pf_q15n(x, a2_q, 4u, w[3] & 2u);
    }
    {
        /* engineer A2 (round 4): pf_gmat (dq__pf_gmat on the F1611) of h_k = the words mixed
         * and shifted right by 0 or 1 (−2^15 → −2^15 + 1: |sum| < 2^31 − 2^14), saturating */
        int16_t h[14];
        for (k = 0; k < 14u; k++) {
            h[k] = (int16_t)((int16_t)(w[k & 3u] ^ (uint16_t)(0x9E37u * k)) >> ((w[(k + 1u) & 3u] >> 4) & 1u));
            if (h[k] == INT16_MIN) h[k] = INT16_MIN + 1;
        }
        if ((w[2] & 0x1000u) != 0u) {                   /* G mirrored: a_t, kw negated */
            for (k = 7u; k < 10u; k++) h[k] = (int16_t)-h[k];
            h[13] = (int16_t)-h[13];
        }
        pf_gmat(h, a2_G);
    }
    {
        /* engineer C (round 7): pf_post (dq__pf_post on the F1611) on pfk_post_case; q_post
         * marked 0x5A5A5A5A where not written */
        pf_post_t pp;
        int32_t qp[4];
        int16_t q16[4];
        pfk_post_case(w, &pp, qp, q16);
        for (k = 0; k < 4u; k++) c7_q[k] = 0x5A5A5A5A;
        c7_r = pf_post(&pp, c7_q);
        for (k = 0; k < 3u; k++) c7_v[k] = pp.v[k];
    }
    {
        /* engineer C (round 7): pf_dl (dq__pf_dl on the F1611) of qp, qm = the words mixed,
         * |·| <= 2^30 (the edges ±2^30 from w2's low bits), neg = w3 & 4 */
        int32_t a[4], b[4];
        for (k = 0; k < 4u; k++) {
            uint32_t u = ((uint32_t)w[k] << 16) | w[(k + 1u) & 3u];
            uint32_t t = ((uint32_t)w[(k + 2u) & 3u] << 16) | (uint16_t)(w[(k + 3u) & 3u] ^ 0x5A5Au);
            a[k] = (int32_t)(u % 2147483647u) - 1073741823;
            b[k] = (int32_t)(t % 2147483647u) - 1073741823;
            if (((w[2] >> k) & 1u) != 0u) b[k] = ((w[1] & 1u) != 0u) ? 1073741823 : -1073741823;
        }
        c7_e = pf_dl(a, b, c7_dl, w[3] & 4u);
    }
    {
        int16_t ah;
        pfk_kwg_case(w, c7_h, &ah);
        pf_kwg(c7_h, c7_G, ah, c7_w);
    }
    {
        /* engineer G (round 8): pf_e, pf_ev9 on pfk_e_case / pfk_ev9_case */
        int32_t qp[4], qm[4], dl[4];
        int16_t sq[4];
        int s;
        pfk_e_case(w, qp, qm, g8_gh);
        g8_r = pf_e(qp, qm, g8_gh, g8_dl);
        pfk_ev9_case(w, sq, dl, &s);
        pf_ev9(sq, dl, g8_ev9, s);
    }
}

void bench_kernel_emit(void)
{
    unsigned k;
    for (k = 0; k < 2u; k++) {
        bench_out_u16(r_m[k]);
        bench_out_s16(r_x[k]);
    }
    bench_out_u32(r_w);
    bench_out_u16((uint16_t)r_n);
    for (k = 0; k < 3u; k++) bench_out_s32(r_g[k]);
    /* the particle loop: n, xmax, then per particle lm, lx, g0..g2, the lane */
    bench_out_u16(p_n);
    bench_out_s16(p_xmax);
    for (k = 0; k < p_n; k++) {
        unsigned i;
        bench_out_u16(p_lw.lm[k]);
        bench_out_s16(p_lw.lx[k]);
        for (i = 0; i < 3u; i++) bench_out_s16(p_gj[3u * k + i]);
        bench_out_u32(p_lanes[k]);
    }
    for (k = 0; k < 4u; k++) bench_out_s32(q_out[k]);   /* then qconjmul16's four sums */
    for (k = 0; k < 4u; k++) bench_out_s32(a2_sh[k]);   /* (A2) pf_shiftn's bytes */
    for (k = 0; k < 4u; k++) bench_out_s16(a2_q[k]);    /* (A2) pf_q15n */
    for (k = 0; k < 9u; k++) bench_out_s16(a2_G[k]);    /* (A2) pf_gmat */
    bench_out_u16((uint16_t)c7_r);                     /* (C, round 7) pf_post */
    for (k = 0; k < 3u; k++) bench_out_s32(c7_v[k]);
    for (k = 0; k < 4u; k++) bench_out_s32(c7_q[k]);
    for (k = 0; k < 4u; k++) bench_out_s32(c7_dl[k]);  /* (C, round 7) pf_dl */
    bench_out_u32(c7_e);
    for (k = 0; k < 3u; k++) bench_out_s16(c7_w[k]);   /* (C, round 7) pf_kwg: w, h, G */
    for (k = 1; k < 4u; k++) bench_out_s16(c7_h[k]);
    for (k = 7; k < 10u; k++) bench_out_s16(c7_h[k]);
    for (k = 0; k < 9u; k++) bench_out_s16(c7_G[k]);
    bench_out_u32(g8_r);                               /* (G, round 8) pf_e: r, gh, Δ */
    for (k = 0; k < 22u; k++) bench_out_s16(g8_gh[k]);
    for (k = 0; k < 4u; k++) bench_out_s32(g8_dl[k]);
    for (k = 0; k < 3u; k++) bench_out_s32(g8_ev9[k]); /* (G, round 8) pf_ev9 */
}
#endif /* PFK_HOST */
