/* Gyro emulator core: the carrier's rate gyro and attitude solution
 * (paper Section 4: "gyro data is also output by this program"), from the
 * plant's truth (docs/JOINTS_GYRO.md).
 *
 * Per axis of B, for a sample covering dt:
 *   omega_meas = quantise((1 + s) omega + b + N / sqrt(dt) n1)
 *   b         <- b + K sqrt(dt) n2          (bias random walk)
 * with s the scale-factor error (ppm), b = bias_B + the random walk, N the
 * angle random walk (rad/sqrt(s)), K the rate random walk (rad/s/sqrt(s)),
 * n1, n2 standard normal. Quantisation rounds to lsb and carries the
 * remainder to the next sample (an angle-increment gyro: the integrated
 * angle is never biased by it). Allan variance of the model:
 *   sigma^2(tau) = N^2 / tau + K^2 tau / 3 + 3 (lsb dt)^2 / tau^2.
 * The attitude solution is q_IB * exp(att_sigma n3), a small body-frame
 * error, white from sample to sample.
 *
 * A plain C core: no LCM, no clock, no globals. Every sample draws the same
 * count of random numbers whatever the config, so one seed gives one
 * noise history.
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_config.h"
#include "common/hil_math.h"
#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gyro_config {
    double rate_hz;       /* Hz, output rate */
    double arw;           /* N, rad/sqrt(s), angle random walk */
    double rrw;           /* K, rad/s/sqrt(s), rate random walk of the bias */
    hil_vec3_t bias_B;    /* rad/s, constant bias per axis of B */
    hil_vec3_t scale_ppm; /* ppm, scale-factor error per axis */
    double lsb;           /* rad/s, quantisation step (0: none) */
    double att_sigma;     /* rad, 1 sigma per axis of the attitude solution's error */
    double truth_timeout; /* s, PLANT_TRUTH older than this -> invalid output */
} gyro_config_t;

/* Read the [gyro] and [attitude] groups (config/gyro.ini documents the
 * keys). Does not call hil_config_finish(). 0, or -1 with *err set. */
int gyro_config_load(hil_config_t *cfg, gyro_config_t *out, GError **err);

typedef struct gyro gyro_t;

/* Returns NULL on a bad config. The caller must call gyro_destroy(). */
gyro_t *gyro_create(const gyro_config_t *cfg, uint64_t seed);
void gyro_destroy(gyro_t *g);

/* One sample covering dt seconds (> 0) of true body rate omega_B (rad/s,
 * B relative to I, in B) at attitude q_IB. */
void gyro_sample(gyro_t *g, double dt, hil_vec3_t omega_B, hil_quat_t q_IB, hil_vec3_t *omega_meas_B,
                 hil_quat_t *q_meas_IB);

/* The bias in force now (constant + random walk), rad/s: truth for tests
 * and reports, not part of the output. */
hil_vec3_t gyro_bias(const gyro_t *g);

/* Validate truth for the gyro: finite, |omega| <= 10 rad/s, |q| within
 * 1e-3 of 1. HIL_ACCEPT, HIL_REJECT_NONFINITE or HIL_REJECT_RANGE. */
hil_reject_t gyro_check_truth(hil_vec3_t omega_B, hil_quat_t q_IB);

#ifdef __cplusplus
}
#endif
