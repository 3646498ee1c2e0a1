/*
 * in_kernel.c -- bench kernel for the input-side assembly kernels of
 * firmware/core/src/msp430/in_msp430.S (engineer D, round 3), called directly, for
 * tests/test_core_calib.py (the expected values come from dipahrs.fixedpoint's models).
 *
 * Record (48 words):
 *   words  0..8   mh[9] (int16)         words 9..17  ml[9] (int16, [0, 2^14))
 *   words 18..23  b[3] (int32, low word first)       word 24  shift (int8 in the low byte)
 *   words 25..27  counts[3] (int16)
 *   words 28..33  hi[3], 34..39 lo[3], 40..45 x[3] (int32), 46..47 alpha (int32)
 *   words 48..55  q[4], 56..63 r[4] (int32)
 *   words 64..69  mag[3], 70..75 gyr[3], 76..77 lag_dt, 78..85 g's q[4] (int32; engineer D2,
 *                 round 4)
 * Emits out[3] of dq__msp430_calib3, then hi[3], lo[3] after dq__msp430_lowpass3, then qq[4]
 * of dq__msp430_quat_add_mul14(q, r, qq), then dq__msp430_lag16's return value and mag[3]
 * after it, then dq__msp430_norm_g(q) (s32 each).
 */
#include <stddef.h>
#include <stdint.h>

#include <dipahrs/dipahrs.h>

#include "bench.h"

void dq__msp430_calib3(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3]);
void dq__msp430_lowpass3(int32_t hi[3], int32_t lo[3], const int32_t x[3], const int32_t *alpha);
void dq__msp430_quat_add_mul14(const int32_t q[4], const int32_t r[4], int32_t qq[4]);
int dq__msp430_lag16(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30);
int32_t dq__msp430_norm_g(const int32_t q[4]);

const uint16_t bench_kernel_record_words = 86;

static dipahrs_sensor_cal_t cal;
static int32_t r_out[3], r_hi[3], r_lo[3], r_qq[4], r_mag[3], r_lagret, r_g;

void bench_kernel_init(void)
{
}

static int32_t s32_of(const int16_t *w)
{
    return (int32_t)(((uint32_t)(uint16_t)w[1] << 16) | (uint16_t)w[0]);   /* MSP430: two's complement */
}

void bench_kernel_step(const int16_t *rec)
{
    int16_t counts[3];
    int32_t x[3], alpha, q[4], r[4];
    unsigned i;
    for (i = 0; i < 9u; i++) {
        cal.mh[i] = rec[i];
        cal.ml[i] = rec[9u + i];
    }
    for (i = 0; i < 3u; i++) {
        cal.b[i] = s32_of(rec + 18u + 2u * i);
        counts[i] = rec[25u + i];
        r_hi[i] = s32_of(rec + 28u + 2u * i);
        r_lo[i] = s32_of(rec + 34u + 2u * i);
        x[i] = s32_of(rec + 40u + 2u * i);
    }
    cal.shift = (int8_t)(rec[24] & 0xFF);
    alpha = s32_of(rec + 46u);
    dq__msp430_calib3(&cal, counts, r_out);
    dq__msp430_lowpass3(r_hi, r_lo, x, &alpha);
    for (i = 0; i < 4u; i++) {
        q[i] = s32_of(rec + 48u + 2u * i);
        r[i] = s32_of(rec + 56u + 2u * i);
    }
    dq__msp430_quat_add_mul14(q, r, r_qq);
    for (i = 0; i < 3u; i++) {
        r_mag[i] = s32_of(rec + 64u + 2u * i);
        x[i] = s32_of(rec + 70u + 2u * i);
    }
    r_lagret = dq__msp430_lag16(r_mag, x, s32_of(rec + 76u));
    for (i = 0; i < 4u; i++) q[i] = s32_of(rec + 78u + 2u * i);
    r_g = dq__msp430_norm_g(q);
}

void bench_kernel_emit(void)
{
    unsigned i;
    for (i = 0; i < 3u; i++) bench_out_s32(r_out[i]);
    for (i = 0; i < 3u; i++) bench_out_s32(r_hi[i]);
    for (i = 0; i < 3u; i++) bench_out_s32(r_lo[i]);
    for (i = 0; i < 4u; i++) bench_out_s32(r_qq[i]);
    bench_out_s32(r_lagret);
    for (i = 0; i < 3u; i++) bench_out_s32(r_mag[i]);
    bench_out_s32(r_g);
}
