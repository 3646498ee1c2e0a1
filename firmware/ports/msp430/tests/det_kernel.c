/*
 * det_kernel.c -- bench kernel for the field vector's MSP430 code (engineer B2, round 4):
 * det_msp430.S's dq__msp430_unit_w (unit_n's shift, exact sum of squares and rounding shift) called
 * and dq__msp430_rest_d2 (track_bias's rest statistic) called
 * directly, and qmath.c's dq_vec3_unit_z / dq_vec3_unit (which use it on this build), in the
 * simulated MSP430F1611 against the Python models (tests/test_core_det.py).
 *
 * Record (16 words): w[4] (int32, low word first, words 0..7; |w_i|·2^s <= 2^29), nw (word 8,
 * 1..4), v[3] (words 9..14), s (word 15, 0..28), g[3] (words 16..21), b[3] (words 22..27),
 * rg (words 28..29), rn (words 30..31), rd (words 32..33). Emits, in order (all 32-bit):
 *   r = dq__msp430_unit_w(w, ws, nw, s)
 *   n, uz            n = dq_vec3_unit_z(v, &uz)
 *   n, u[3]          n = dq_vec3_unit(v, u)
 *   ws[4]            (ws[i] = 0 for i >= nw)
 *   dq__msp430_rest_d2(g, b, rg)
 *   dq__ratio_quotient(rn, rd)       (detect.c's ratio division, its MSP430 word form)
 */
#include <stdint.h>

#include "bench.h"
#include "../../../core/src/internal.h"

const uint16_t bench_kernel_record_words = 34;

static int32_t r_out[13];

void bench_kernel_init(void)
{
    bench_out_text("#det helpers\n");
}

static int32_t s32_of(const int16_t *w)
{
    return (int32_t)(((uint32_t)(uint16_t)w[1] << 16) | (uint16_t)w[0]);   /* MSP430: two's complement */
}

void bench_kernel_step(const int16_t *rec)
{
    int32_t w[4], ws[4], v[3], u[3], uz, g[3], b[3];
    unsigned i;
    for (i = 0; i < 4u; i++) w[i] = s32_of(rec + 2u * i);
    for (i = 0; i < 3u; i++) v[i] = s32_of(rec + 9u + 2u * i);
#if DQ_DET_ASM
    for (i = 0; i < 4u; i++) ws[i] = 0;
    r_out[0] = (int32_t)dq__msp430_unit_w(w, ws, (unsigned)(uint16_t)rec[8], (unsigned)(uint16_t)rec[15]);
#else
#error "det_kernel.c tests the DQ_DET_ASM build"
#endif
    r_out[1] = dq_vec3_unit_z(v, &uz);
    r_out[2] = uz;
    r_out[3] = dq_vec3_unit(v, u);
    for (i = 0; i < 3u; i++) r_out[4u + i] = u[i];
    for (i = 0; i < 4u; i++) r_out[7u + i] = ws[i];
    for (i = 0; i < 3u; i++) g[i] = s32_of(rec + 16u + 2u * i);
    for (i = 0; i < 3u; i++) b[i] = s32_of(rec + 22u + 2u * i);
    r_out[11] = (int32_t)dq__msp430_rest_d2(g, b, (uint32_t)s32_of(rec + 28));
    r_out[12] = (int32_t)dq__ratio_quotient((uint32_t)s32_of(rec + 30), (uint32_t)s32_of(rec + 32));
}

void bench_kernel_emit(void)
{
    unsigned i;
    for (i = 0; i < 13u; i++) bench_out_s32(r_out[i]);
}
