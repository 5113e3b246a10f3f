/* Synthetic free-floating runs from the model library, for the
 * estimator's tests and benchmarks (no bus, no plant): the arm follows a
 * resolved-rate approach towards a drifting capture point and/or the
 * identification manoeuvre of est_excite_t; the carrier turns as zero
 * angular momentum demands (hil_gj_base_twist, Umetani & Yoshida), the
 * system centroid stays at the origin (Eq. 8), and each camera-time sample
 * carries the true Delta P, v_e (Eq. 27) and omega0 of that state.
 *
 * Closed loop, as hil-controller runs it: with cmd_period_s the rates are
 * computed only every command period and held in between (the
 * controller's instruction cycle), and with cam_sigma_m the approach
 * feeds back the camera's measured Delta P (true + white noise drawn from
 * cam_seed, one draw per camera sample, the latest sample before the
 * command), so the arm's motion depends on the camera noise as it does in
 * a run; that noise is kept in the point (dP_noise_I) and goes into the
 * estimator's sample.
 *
 * Pure: no clock, no globals. Units SI, vectors in I.
 */
#pragma once

#include <stdint.h>

#include "common/hil_math.h"
#include "common/hil_robot.h"
#include "estimator/estimator.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct est_synth_pt {
    double t;                 /* s */
    double theta[HIL_NJ];     /* rad */
    double theta_dot[HIL_NJ]; /* rad/s, the rates applied from t on */
    hil_quat_t q_IB;          /* carrier attitude */
    hil_vec3_t omega0_I;      /* rad/s, carrier rate */
    hil_vec3_t P_e_I;         /* m, end-effector */
    hil_vec3_t v_e_I;         /* m/s, Eq. 27 with the true mass properties */
    hil_vec3_t P_G_I;         /* m, capture point P_G(0) + v_t t */
    hil_vec3_t dP_I;          /* m, Delta P = P_G - P_e */
    hil_vec3_t dP_noise_I;    /* m, camera noise of this sample (closed loop: cam_sigma_m), else zero */
} est_synth_pt_t;

typedef struct est_synth_cfg {
    double duration_s;     /* s */
    double dt_cam_s;       /* s, sample (camera) period */
    double dt_int_s;       /* s, integration step; dt_cam_s must be a whole multiple */
    double theta0[HIL_NJ]; /* rad */
    hil_quat_t q_IB0;
    hil_vec3_t goal_offset_I; /* m, P_G(0) - P_e(0) */
    hil_vec3_t v_t_I;         /* m/s, drift of the capture point */
    double k_approach;        /* 1/s: v_d = k Delta P + v_t through the generalized Jacobian; 0: no approach */
    double approach_start_s;  /* s, the approach starts then (e.g. after the manoeuvre) */
    est_excite_t excite;      /* added to the approach rates; then all scaled into the rate limits */
    double cmd_period_s;      /* s, rates computed every this and held (a whole multiple of dt_int_s); 0: every step */
    double cam_sigma_m;       /* m, camera noise per axis fed back by the approach (closed loop); 0: none */
    uint64_t cam_seed;        /* seed of that noise */
} est_synth_cfg_t;

/* The run for the robot *truth (its m[0], b[0] are the true mass
 * properties) into out[0 .. *n_out-1] (at most max samples, at t = 0,
 * dt_cam, ...). 0, or EST_EINVAL. */
int est_synth_run(const hil_robot_t *truth, const est_synth_cfg_t *cfg, est_synth_pt_t *out, int max, int *n_out);

/* The estimator sample of a synthetic point with camera noise dP_noise_I
 * added to Delta P (on top of the point's own closed-loop noise) and gyro noise omega_noise_I to omega0 (exact
 * velocity passed when give_v_e). */
void est_synth_sample(const est_synth_pt_t *p, hil_vec3_t dP_noise_I, hil_vec3_t omega_noise_I, int give_v_e,
                      est_sample_t *s);

#ifdef __cplusplus
}
#endif
