/*
 * timing_kernel.c -- bench kernel running timing_seq.S once at init (the instruction
 * timing check of tests/test_msp430_iss.py: mspdebug vs dipahrs.msp430iss vs the
 * hand count). One record, no work per record.
 */
#include <stdint.h>

#include "bench.h"

const uint16_t bench_kernel_record_words = 1;

void dq_timing_seq(void);

void bench_kernel_init(void)
{
    dq_timing_seq();
    bench_out_text("#timing ok\n");
}

void bench_kernel_step(const int16_t *rec)
{
    (void)rec;
}

void bench_kernel_emit(void)
{
    bench_out_u16(0u);
}
