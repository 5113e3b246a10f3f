/* Shared helpers of the estimator tests (tests/test_estimator*.c): the
 * Table 1 robot, the synthetic runs of estimator/est_synth.h, and one
 * estimator fed over a run with seeded camera and gyro noise. The bodies:
 * tests/lib/test_estimator_common.c (libtesthelp.a). */
#pragma once

#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_rand.h"
#include "common/hil_robot.h"
#include "estimator/est_synth.h"
#include "estimator/estimator.h"

#define T_MAXPTS 2000

char *t_repo_path(const char *rel);

/* Table 1 (config/robot/table1.ini): the true m0 = 648 kg, b0 = (539, 5, 813) mm. */
void t_robot(hil_robot_t *r);

/* Nominal values of Eq. 58. */
#define T_M0_NOM 680.0
static inline hil_vec3_t t_b0_nom(void) { return hil_v3(0.5, 0.0, 0.8); }

/* The paper scenario's initial arm (config/scenario/paper.ini) and target drift. */
void t_synth_base(est_synth_cfg_t *c, double duration);

/* Identification manoeuvre: joints 1-3 swept at the rate limit (config/estimator.ini [excitation]). */
void t_synth_manoeuvre(est_synth_cfg_t *c, double duration);

/* A resolved-rate approach over 0.45 m (the reachable direction of the
 * issue's note on the paper scenario), optionally with the manoeuvre. */
void t_synth_approach(est_synth_cfg_t *c, double duration, int with_manoeuvre);

/* The manoeuvre as hil-controller flies it (config/controller_ident.ini):
 * the joint sweeps with the end-effector held on the capture point by
 * feedback of the camera's noisy Delta P (gain 0.3 1/s, [gains] K),
 * commands every 0.25 s ([controller] period) held in between; camera
 * noise sigma_p drawn from seed inside the run (est_synth.h, closed loop);
 * 10 ms integration step. */
void t_synth_closed_loop(est_synth_cfg_t *c, double duration, double sigma_p, uint64_t seed);

void t_est_config(est_config_t *c, est_method_t m, double sigma_p, double sigma_w);

/* Feed the run pts[0..n-1] to a new estimator (nominal start of Eq. 58)
 * with camera noise sigma_p, gyro noise sigma_w and joint-rate noise
 * sigma_jr (rad/s, each measured rate) drawn from seed; the last estimate
 * into *out. */
void t_run_jr(const est_config_t *cfg, const hil_robot_t *robot, const est_synth_pt_t *pts, int n, uint64_t seed,
              double sigma_p, double sigma_w, double sigma_jr, int give_v_e, est_estimate_t *out);

/* t_run_jr without joint-rate noise. */
void t_run(const est_config_t *cfg, const hil_robot_t *robot, const est_synth_pt_t *pts, int n, uint64_t seed,
           double sigma_p, double sigma_w, int give_v_e, est_estimate_t *out);

/* The synthetic run of *c for the true robot *truth into a new array (g_free). */
est_synth_pt_t *t_make_run(const hil_robot_t *truth, const est_synth_cfg_t *c, int *n);
