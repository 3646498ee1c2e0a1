/*
 * meas_kernel.c -- bench kernel for the measurement chain's MSP430 code paths (engineer C,
 * round 3): qmath.c's dq_vec3_norm16 / dq_vec3_dir (inline RRA/RRC, RLA/RLC shift loops),
 * dq_vec3_unit (unit_n's shift loops), dq_atan2_fast_ba (frac24's loop, the MPY Horner steps, 5·num by shifts), dq_asin_ba and
 * measure.c's measure_tilt (tilt_th16 + the MPYS/MACS tilt_mul16), called directly in the
 * simulated MSP430F1611 against the Python models (tests/test_core_meas.py).
 *
 * Record (24 words): v[3] (int32, low word first, words 0..5), y, x (words 6..9), q[4]
 * (words 10..17), up[3] (words 18..23). Emits, in order (all s32):
 *   n, u[3]          n = dq_vec3_norm16(v, u)
 *   r, u[3]          r = dq_vec3_dir(v, u)
 *   dq_vec3_norm16(v, NULL)
 *   dq_atan2_fast_ba(y, x), dq_asin_ba(y)
 *   t, q_tilt[4], th[3]   t = measure_tilt(q, up, q_tilt, th)
 *   n, u[3]          n = dq_vec3_unit(v, u) (unit_n's shift helpers)
 * Round 4 (engineer C2): the record's words 24..27 are a second pair y2, x2; emits then
 *   dq_atan2_fast_ba(y2, x2), out[4]   quat_rot_z_mul(y2, q, out)
 * (the F1611 build runs msp430/meas_msp430.S's dq_atan2_fast_ba and dq__msp430_rotz4).
 */
#include <stdint.h>

#include "bench.h"
#include "../../../core/src/internal.h"

const uint16_t bench_kernel_record_words = 28;

static int32_t r_out[28];

void bench_kernel_init(void)
{
    bench_out_text("#meas helpers\n");
}

static int32_t s32_of(const int16_t *w)
{
    return (int32_t)(((uint32_t)(uint16_t)w[1] << 16) | (uint16_t)w[0]);   /* MSP430: two's complement */
}

void bench_kernel_step(const int16_t *rec)
{
    int32_t v[3], q[4], up[3], u[3], qt[4];
    int16_t th[3];
    unsigned i;
    for (i = 0; i < 3u; i++) v[i] = s32_of(rec + 2u * i);
    for (i = 0; i < 4u; i++) q[i] = s32_of(rec + 10u + 2u * i);
    for (i = 0; i < 3u; i++) up[i] = s32_of(rec + 18u + 2u * i);
    r_out[0] = dq_vec3_norm16(v, u);
    for (i = 0; i < 3u; i++) r_out[1u + i] = u[i];
    r_out[4] = dq_vec3_dir(v, u);
    for (i = 0; i < 3u; i++) r_out[5u + i] = u[i];
    r_out[8] = dq_vec3_norm16(v, (int32_t *)0);
    r_out[9] = dq_atan2_fast_ba(s32_of(rec + 6), s32_of(rec + 8));
    r_out[10] = dq_asin_ba(s32_of(rec + 6));
    for (i = 0; i < 3u; i++) th[i] = 0;
    r_out[11] = measure_tilt(q, up, qt, th) ? 1 : 0;
    for (i = 0; i < 4u; i++) r_out[12u + i] = qt[i];
    for (i = 0; i < 3u; i++) r_out[16u + i] = th[i];
    r_out[19] = dq_vec3_unit(v, u);
    for (i = 0; i < 3u; i++) r_out[20u + i] = u[i];
    r_out[23] = dq_atan2_fast_ba(s32_of(rec + 24), s32_of(rec + 26));
    quat_rot_z_mul(s32_of(rec + 24), q, qt);
    for (i = 0; i < 4u; i++) r_out[24u + i] = qt[i];
}

void bench_kernel_emit(void)
{
    unsigned i;
    for (i = 0; i < 28u; i++) bench_out_s32(r_out[i]);
}
