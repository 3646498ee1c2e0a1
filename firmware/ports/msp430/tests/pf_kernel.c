/*
 * pf_kernel.c -- bench kernel for pf.c's MSP430 assembly helpers (engineer F, round 2):
 * norm16 (branchy inline assembly), pf_align (the second pass's alignment + W) and
 * pf_macs_sum (the Γ loop), run in the simulated MSP430F1611 against Python models
 * (tests/test_core_pf.py). pf.c is included (its helpers are static); its pf_update is
 * renamed so that the core's own copy links unchanged.
 *
 * Record (4 words w0..w3, the "mul" block): emits, in order,
 *   u16 m, s16 x   norm16(v1), v1 = (w1:w0) | 1
 *   u16 m, s16 x   norm16(v2), v2 = ((w1:w0) >> (w2 & 31)) | 1
 *   u32 W, n × u16 aligned l    pf_align of n = (w3 & 7) + 1 weights (below)
 *   3 × s32        pf_macs_sum(g + k, l, n), k = 0, 1, 2
 * with l_k = (w[k & 3] ^ 0x9E37·k) & 0x7FFF, x_k = (w[(k + 1) & 3] >> (k & 7)) & 31,
 * xmax = max x_k, g_i = (w[i & 3] >> (i % 5)) % 1021 − 510 (|g| <= 510).
 */
#include <stdint.h>

#include "bench.h"

#define pf_update pf_kernel_unused_pf_update
#include "../../../core/src/pf.c"
#undef pf_update

const uint16_t bench_kernel_record_words = 4;

#define PFK_N 8u
static uint16_t r_m[2];
static int16_t r_x[2];
static uint32_t r_w;
static uint16_t r_l[PFK_N];
static unsigned r_n;
static int32_t r_g[3];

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
    r_w = pf_align(r_l, lx, r_n, xmax);
    for (k = 0; k < 3u; k++) r_g[k] = pf_macs_sum(g + k, r_l, r_n);
}

void bench_kernel_emit(void)
{
    unsigned k;
    for (k = 0; k < 2u; k++) {
        bench_out_u16(r_m[k]);
        bench_out_s16(r_x[k]);
    }
    bench_out_u32(r_w);
    for (k = 0; k < r_n; k++) bench_out_u16(r_l[k]);
    for (k = 0; k < 3u; k++) bench_out_s32(r_g[k]);
}
