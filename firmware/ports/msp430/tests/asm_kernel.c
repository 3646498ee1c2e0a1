/*
 * asm_kernel.c -- bench kernel for the MSP430 assembly kernels of mul.h's MPY16 path
 * (firmware/core/src/msp430/qmath_msp430.S), called directly, for tests/test_msp430_asm.py
 * (the expected values come from the Python models in dipahrs.fixedpoint).
 *
 * Record (33 words): a[0..7] (int32, low word first, words 0..15), b[0..7] (words 16..31),
 * ctl (word 32) = neg | (1 << n), 1 <= n <= 8. Emits, in order:
 *   s32 dq__msp430_mul_q30(a[0], b[0])
 *   s32 dq__msp430_sum_q30(a, b, ctl)          (= dq_sum_q30(a, b, n, neg))
 *   s32 dq_sum_q30(a, b, 3u, ctl)               (mul.h's inline entry, n = 3 constant)
 *   s32 x4 dq__msp430_quat_sums(a, b, neg4, out), neg4 = (ctl, ctl >> 4, ctl >> 2, ctl >> 1)
 *       & 15 each, a, b the first four values
 *   s32 x4 the same with out = a copy of a (aliased input and output)
 * An info line "#asm <0|1>" comes first (1: mul.h selected the assembly).
 */
#include <stdint.h>

#include <dipahrs/mul.h>

#include "bench.h"

const uint16_t bench_kernel_record_words = 33;

static int32_t r_mul, r_sum, r_sum3, r_quat[4], r_quat_alias[4];

void bench_kernel_init(void)
{
#if DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY16 && DIPAHRS_MUL_IRQ_SAFE == 0 && !defined(DIPAHRS_MUL_NO_ASM)
    bench_out_text("#asm 1\n");
#else
    bench_out_text("#asm 0\n");
#endif
}

static int32_t s32_of(const int16_t *w)
{
    return (int32_t)(((uint32_t)(uint16_t)w[1] << 16) | (uint16_t)w[0]);   /* MSP430: two's complement */
}

void bench_kernel_step(const int16_t *rec)
{
    int32_t a[8], b[8];
    unsigned i;
    unsigned ctl = (uint16_t)rec[32];
    for (i = 0; i < 8u; i++) {
        a[i] = s32_of(rec + 2u * i);
        b[i] = s32_of(rec + 16u + 2u * i);
    }
    r_mul = dq__msp430_mul_q30(a[0], b[0]);
    r_sum = dq__msp430_sum_q30(a, b, ctl);
    r_sum3 = dq_sum_q30(a, b, 3u, ctl);
    {
        uint8_t neg4[4];
        neg4[0] = (uint8_t)(ctl & 15u);
        neg4[1] = (uint8_t)((ctl >> 4) & 15u);
        neg4[2] = (uint8_t)((ctl >> 2) & 15u);
        neg4[3] = (uint8_t)((ctl >> 1) & 15u);
        dq__msp430_quat_sums(a, b, neg4, r_quat);
        for (i = 0; i < 4u; i++) r_quat_alias[i] = a[i];
        dq__msp430_quat_sums(r_quat_alias, b, neg4, r_quat_alias);
    }
}

void bench_kernel_emit(void)
{
    bench_out_s32(r_mul);
    bench_out_s32(r_sum);
    bench_out_s32(r_sum3);
    {
        unsigned i;
        for (i = 0; i < 4u; i++) bench_out_s32(r_quat[i]);
        for (i = 0; i < 4u; i++) bench_out_s32(r_quat_alias[i]);
    }
}
