/* internal.h — private interfaces between the core's step files (not part of the API). */
#ifndef DIPAHRS_INTERNAL_H
#define DIPAHRS_INTERNAL_H

#include "dipahrs/dipahrs.h"
#include "dipahrs/qmath.h"
#include "dipahrs/qconst.h"

#define DIPAHRS_MAGIC 0x44495041u     /* "DIPA" */
#define PHASE_CALIBRATING 0u
#define PHASE_RUNNING 1u
#define VEC_LIMIT (((int32_t)1 << 29) - 1)   /* calibrated vectors saturate to ±VEC_LIMIT */

/* The member of type T at byte offset off (an offsetof of a member of that type) of the struct at
 * base, for table-driven loops over members: a pointer formed from the struct's bytes, like
 * offsetof itself (no indexing past a member). DQ_CMEMBER: the same through a const pointer. */
#define DQ_MEMBER(T, base, off) ((T *)(void *)((unsigned char *)(base) + (off)))
#define DQ_CMEMBER(T, base, off) ((const T *)(const void *)((const unsigned char *)(base) + (off)))

/* settings.c (generated) */
int dipahrs_validate_settings_(const dipahrs_settings_t *s, dipahrs_field_t *bad_field);

/* rng.c */
/* xorshift32 (13/17/5) */
DQ_FORCE_INLINE uint32_t dq_xorshift32(uint32_t x)
{
    x ^= (uint32_t)(x << 13);
    x ^= x >> 17;
    x ^= (uint32_t)(x << 5);
    return x;
}

/* Irwin–Hall Gaussian: advance the lane, sum its four bytes − 510 (σ = √21845) */
DQ_FORCE_INLINE int16_t dq_gauss(uint32_t *lane)
{
    uint32_t x = dq_xorshift32(*lane);
    *lane = x;
    return (int16_t)((int16_t)(x & 0xFFu) + (int16_t)((x >> 8) & 0xFFu) + (int16_t)((x >> 16) & 0xFFu)
                     + (int16_t)(x >> 24) - 510);
}
uint32_t dq_fmix32(uint32_t z);
void dq_seed_lanes(uint32_t *lanes, uint32_t seed, unsigned n);

/* calib.c */
dipahrs_result_t calib_set_sensor(dipahrs_sensor_cal_t *out, const dipahrs_calibration_t *cal,
                                  unsigned q_out, dipahrs_field_t *bad);
void calib_identity(dipahrs_sensor_cal_t *out, unsigned q_out);
void calib_apply(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3]);
void calib_reset(dipahrs_state_t *st);
void calib_accumulate(dipahrs_state_t *st, const int32_t gyr[3], const int32_t acc[3],
                      const int32_t mag[3], const int32_t au[3], int32_t na, uint32_t dt_us);
void calib_finish(dipahrs_state_t *st);
void calib_triad64(const int64_t acc[3], const int64_t mag[3], int32_t q[4]);
void calib_output(const int64_t acc[3], const int64_t mag[3], int32_t q[4]);
void triad(const int32_t acc[3], const int32_t mag[3], int32_t q[4]);
void quat_from_up_to_z(const int32_t u[3], int32_t q[4]);

/* detect.c */
bool detect_quasistatic(const dipahrs_config_t *cfg, int32_t acc_norm_q16);
typedef struct {
    uint8_t fired;
    uint32_t ratio_n;        /* floor(deviation / noise unit) of the test that fired */
    int32_t norm_dev_q16;
    int32_t dip_dev_ba;      /* INT32_MIN: no dip (zero field) */
} detect_result_t;
/* m_w: the field in the tilt-corrected earth frame (R(q_tilt)·m), where 'down' is −e_z: the
 * dip is atan2(−m_z, |m_xy|), the strength |m_w| = |m| */
detect_result_t detect_distortion(dipahrs_state_t *st, const int32_t m_w[3], uint32_t dt_us);
/* floor(n / d) (d = 0: UINT32_MAX, as dq_udiv32), fast for d < 2^25 and quotients < 128 */
uint32_t dq__ratio_quotient(uint32_t n, uint32_t d);
int32_t distortion_weight_q30(uint8_t fired, uint32_t ratio_n);

/* measure.c */
/* q_tilt = T ⊗ q⁻; true on the 16-bit small-tilt path (th = {h_1, h_2, d_16} of T), false:
 * th unset */
bool measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3]);
int32_t measure_heading_ba(const int32_t m_e[3]);
void measure_quat(const dipahrs_state_t *st, const int32_t q_prior[4], const int32_t q_tilt[4],
                  int32_t dpsi_ba, int32_t k_q30, int32_t q_meas[4]);
void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4]);

/* pf.c */
/* up_s = R(q⁻)ᵀ·e_z (the third row of dq_rotmat(q⁻), Q30): shared with the caller's matrix */
void pf_update(dipahrs_state_t *st, const int32_t q_prior[4], const int32_t q_meas[4],
               const int32_t up_s[3], int32_t shrink_q30, int32_t q_post[4]);

#endif /* DIPAHRS_INTERNAL_H */
