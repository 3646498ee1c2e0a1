/*
 * rot_kernel.c -- bench kernel for engineer B's round-3 rotation kernels
 * (firmware/core/src/msp430/rot_msp430.S) called directly, for tests/test_core_rot.py (the
 * expected values come from dipahrs.fixedpoint.rotmat14 / rot16).
 *
 * Record (32 words): q[0..3] (int32, low word first, words 0..7), v[0..2] (int32, words
 * 8..13), m[0..8] (int16, words 14..22), ctl (word 23), p[0..3] (int32, words 24..31).
 * Emits, in order:
 *   s16 x9  dq__msp430_rotmat14(q)
 *   s32 x3  dq__msp430_rot16(m, v, out, ctl)
 *   s32 x3  the same with out = a copy of v (aliased input and output)
 *   u16     dq__msp430_lpc16(p, q, e), then s16 x9 e (unspecified for 0 / 0xFFFF)
 */
#include <stdint.h>

#include <dipahrs/qmath.h>

#include "bench.h"

const uint16_t bench_kernel_record_words = 32;

static int16_t r_mat[9];
static int32_t r_rot[3], r_alias[3];
static int16_t r_e[9];
static uint16_t r_ctl;

void bench_kernel_init(void) {}

static int32_t s32_of(const int16_t *w)
{
    return (int32_t)(((uint32_t)(uint16_t)w[1] << 16) | (uint16_t)w[0]);   /* MSP430: two's complement */
}

void bench_kernel_step(const int16_t *rec)
{
    int32_t q[4], v[3], p[4];
    int16_t m[9];
    unsigned i, ctl = (uint16_t)rec[23];
    for (i = 0; i < 4u; i++) q[i] = s32_of(rec + 2u * i);
    for (i = 0; i < 4u; i++) p[i] = s32_of(rec + 24u + 2u * i);
    for (i = 0; i < 3u; i++) v[i] = s32_of(rec + 8u + 2u * i);
    for (i = 0; i < 9u; i++) m[i] = rec[14u + i];
    dq__msp430_rotmat14(q, r_mat);
    dq__msp430_rot16(m, v, r_rot, ctl);
    for (i = 0; i < 3u; i++) r_alias[i] = v[i];
    dq__msp430_rot16(m, r_alias, r_alias, ctl);
    for (i = 0; i < 9u; i++) r_e[i] = 0;
    r_ctl = (uint16_t)dq__msp430_lpc16(p, q, r_e);
}

void bench_kernel_emit(void)
{
    unsigned i;
    for (i = 0; i < 9u; i++) bench_out_s16(r_mat[i]);
    for (i = 0; i < 3u; i++) bench_out_s32(r_rot[i]);
    for (i = 0; i < 3u; i++) bench_out_s32(r_alias[i]);
    bench_out_u16(r_ctl);
    for (i = 0; i < 9u; i++) bench_out_s16(r_e[i]);
}
