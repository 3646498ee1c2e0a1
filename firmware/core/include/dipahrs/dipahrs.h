/* dipahrs/dipahrs.h — the fixed-point AHRS core (Yadav & Bleakley 2014, with the measured
 * changes of ALGORITHM.md §8): public API.
 *
 * Fusion-style: a settings struct of integers in documented fixed-point physical units with a
 * const default instance (dipahrs_default_settings, generated from the host's PARAMS), a state
 * struct owned by the caller (all members private), init / set_settings / set_calibration /
 * update / run_block / calibrate, and getters returning structs by value. Integer arithmetic
 * only, no heap allocation, only <stdint.h> <stddef.h> <stdbool.h>.
 *
 * Frames: earth ENU, quaternions Hamilton [w x y z] Q30 rotating sensor vectors into the earth
 * frame. Input: raw int16 counts per sensor and dt in µs; calibration per sensor (Shimmer
 * model) turns counts into rad/s Q23, m/s² Q16 and mag unit Q16 (docs/FIXED_POINT.md).
 */
#ifndef DIPAHRS_DIPAHRS_H
#define DIPAHRS_DIPAHRS_H

#include <stdint.h>
#include <stddef.h>
#include <stdbool.h>
#include "dipahrs/config.h"
#include "dipahrs/settings.h"

/* Result codes: 0 success, negative errors. */
typedef enum {
    DIPAHRS_OK = 0,
    DIPAHRS_ERROR_NULL = -1,    /* a NULL pointer argument */
    DIPAHRS_ERROR_RANGE = -2,   /* a settings / calibration field out of range (see bad_field) */
    DIPAHRS_ERROR_STATE = -3,   /* state not initialised with dipahrs_init */
    DIPAHRS_ERROR_INPUT = -4    /* bad sample input: dt = 0 or dt > DIPAHRS_DT_MAX_US */
} dipahrs_result_t;

#define DIPAHRS_DT_MAX_US 1000000u

typedef enum { DIPAHRS_SENSOR_GYR = 0, DIPAHRS_SENSOR_ACC = 1, DIPAHRS_SENSOR_MAG = 2 } dipahrs_sensor_t;

/* Which detection test fired. */
typedef enum {
    DIPAHRS_FIRED_NONE = 0, DIPAHRS_FIRED_STRENGTH = 1, DIPAHRS_FIRED_DIP = 2, DIPAHRS_FIRED_HEADING = 3
} dipahrs_fired_t;

/* Shimmer calibration of one sensor: value = A · diag(1/sensitivity) · (counts − offset).
 * A is the alignment applied to the sensing-axis values (Shimmer's R⁻¹), Q14, row-major. */
typedef struct {
    int16_t offset_counts[3];
    int32_t sensitivity_q16[3];   /* counts per output unit (rad/s, m/s², mag unit), Q16, > 0 */
    int16_t alignment_q14[9];
} dipahrs_calibration_t;

/* One raw sample: int16 counts of each sensor's sensing axes. */
typedef struct {
    int16_t gyr[3];
    int16_t acc[3];
    int16_t mag[3];
} dipahrs_raw_t;

typedef struct { int32_t w, x, y, z; } dipahrs_quaternion_t;   /* Q30 */

typedef struct {
    bool distorted;
    uint8_t fired;          /* dipahrs_fired_t */
    bool quasistatic;
    bool calibrating;
} dipahrs_flags_t;

typedef struct {
    int32_t k_q30;          /* distortion weight, Q30 (1.0 = clean) */
    int32_t norm_dev_q16;   /* |m| − norm_ref, mag unit Q16 */
    int32_t dip_dev_ba;     /* dip − dip_ref, binary angle (2^31 = π); INT32_MIN: no dip (zero field) */
    int32_t dpsi_ba;        /* magnetometer heading correction before k, binary angle */
} dipahrs_internal_t;

/* Per-sample output of dipahrs_run_block. flags: bit0 distorted, bit1 quasistatic,
 * bit2 calibrating; fired: dipahrs_fired_t. */
typedef struct {
    int32_t q[4];
    int32_t k_q30;
    int32_t norm_dev_q16;
    int32_t dip_dev_ba;
    int32_t dpsi_ba;
    uint8_t flags;
    uint8_t fired;
} dipahrs_output_t;

#define DIPAHRS_OUT_DISTORTED 1u
#define DIPAHRS_OUT_QUASISTATIC 2u
#define DIPAHRS_OUT_CALIBRATING 4u

/* Derived configuration (settings pre-transformed by dipahrs_set_settings). Private. */
typedef struct {
    uint32_t calib_us;
    int32_t qs_lo_q16, qs_hi_q16;       /* quasistatic: |a| in [lo, hi] */
    int32_t rest_lo_q16, rest_hi_q16;   /* rest test |a| window */
    uint32_t rest_gyr2_q30;             /* rest_gyr² in (rad/s)² Q30, rest_gyr <= 1 rad/s */
    int32_t rest_gyr_q23;
    uint32_t rest_min_us;
    int32_t dip_floor_ba;
    int32_t dip_ref_ba;
    int32_t gate_ba;                    /* 0 = heading test off */
    int32_t gate_unit_ba;               /* gate / n_sigma: the heading test's noise unit */
    uint32_t max_reject_us;
    /* reciprocal time constants: alpha = min(1, dt_us · inv) with inv = 2^(30+sh) / tau_us */
    uint32_t inv_tau_acc, inv_tau_psi, inv_tau_mag, inv_tau_bias;
    uint8_t sh_tau_acc, sh_tau_psi, sh_tau_mag, sh_tau_bias;
} dipahrs_config_t;

/* Combined per-sensor calibration: out = shift(round(Σ_j m_ij·c_j / 2^15) − b_i) with
 * m_ij = mh_ij·2^14 + ml_ij (ml in [0, 2^14), |m| < 2^28: 16-bit products). Private. */
typedef struct {
    int16_t mh[9];
    int16_t ml[9];
    int32_t b[3];
    int8_t shift;
} dipahrs_sensor_cal_t;

/* Filter state. All members are private; the size is fixed at compile time. */
typedef struct {
    uint32_t magic;
    dipahrs_settings_t settings;
    dipahrs_config_t cfg;
    dipahrs_sensor_cal_t cal[3];
    /* dt-derived coefficients, recomputed when dt changes */
    uint32_t dt_us;
    int32_t dt_q30, half_dt_q30, alpha_acc, alpha_psi, beta_mag, a_bias, lag_dt_q30;
    int32_t s_t_q30, s_h_q30;           /* σ_t·dt, σ_h·dt (rad Q30, saturated at 2 rad) */
    uint16_t eps_m; int16_t eps_x;      /* likelihood regulariser ε₁ = eps_m · 2^eps_x per factor (0: none) */
    /* phase and rest calibration */
    uint8_t phase;
    uint32_t n_cal, n_dip;
    uint32_t t_cal_us;
    int64_t sum_acc[3], sum_mag[3], sum_gyr[3];
    int32_t norm0_q16, dip0_ba;         /* first sample's |m| and dip: shifted sums */
    int64_t sum_dnorm, sum_dnorm2, sum_ddip, sum_ddip2;
    /* references */
    int32_t bias_q23[3], bias_lo[3];   /* low-pass states carry a 30-bit fraction (lo, in [0, 2^30)) */
    int32_t norm_ref_q16, sigma_norm_q16, thr_norm_q16, nthr_norm_q16, soft_norm_q16;
    int32_t dip_ref_ba, sigma_dip_ba, thr_dip_ba, nthr_dip_ba, soft_dip_ba;
    /* filter */
    int32_t q[4];
    int32_t acc_e_q16[3], mag_e_q16[3], acc_e_lo[3], mag_e_lo[3];
    int32_t acc_e1_q16[3], acc_e1_lo[3];   /* first stage when acc_order = 2 */
    int32_t dpsi_lp_ba;
    uint32_t reject_us, rest_us;
    uint32_t lanes[DIPAHRS_MAX_PARTICLES];
    dipahrs_output_t out;
} dipahrs_state_t;

extern const dipahrs_settings_t dipahrs_default_settings;

/* Initialise: default settings, identity calibrations (1 count = 1 unit), calibrating. */
dipahrs_result_t dipahrs_init(dipahrs_state_t *st);

/* Validate every field (first bad one → DIPAHRS_ERROR_RANGE, *bad_field set, state unchanged),
 * derive the coefficients and restart the filter (rest calibration, PRNG lanes reseeded).
 * bad_field may be NULL. */
dipahrs_result_t dipahrs_set_settings(dipahrs_state_t *st, const dipahrs_settings_t *s,
                                      dipahrs_field_t *bad_field);

/* Set one sensor's calibration (combined into one matrix here; no effect on the filter state). */
dipahrs_result_t dipahrs_set_calibration(dipahrs_state_t *st, dipahrs_sensor_t sensor,
                                         const dipahrs_calibration_t *cal, dipahrs_field_t *bad_field);

/* Process one raw sample; dt_us in 1..DIPAHRS_DT_MAX_US. */
dipahrs_result_t dipahrs_update(dipahrs_state_t *st, const dipahrs_raw_t *raw, uint32_t dt_us);

/* Process n samples in one call; out[i] receives sample i's output. Stops at the first error
 * (samples before it are processed and written). */
dipahrs_result_t dipahrs_run_block(dipahrs_state_t *st, const dipahrs_raw_t *raw,
                                   const uint32_t *dt_us, size_t n, dipahrs_output_t *out);

/* Restart the rest calibration (the sensor must rest in a clean field for calib_ms). */
dipahrs_result_t dipahrs_calibrate(dipahrs_state_t *st);

/* Getters (an uninitialised or NULL state gives identity / zero values). */
dipahrs_quaternion_t dipahrs_get_quaternion(const dipahrs_state_t *st);
dipahrs_flags_t dipahrs_get_flags(const dipahrs_state_t *st);
dipahrs_internal_t dipahrs_get_internal(const dipahrs_state_t *st);
dipahrs_output_t dipahrs_get_output(const dipahrs_state_t *st);

#endif /* DIPAHRS_DIPAHRS_H */
