/* Run report: turns the messages of a recorded run into a summary and PNG
 * figures. The core is fed decoded messages (no LCM, no files of its own
 * besides the figures it is asked to write); tools/main_report.c reads the
 * log with LCM's eventlog API and feeds it.
 */
#pragma once

#include <stdio.h>

#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "hil/hil_plant_truth_t.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct report report_t;

/* The caller must call report_destroy(). */
report_t *report_create(void);
void report_destroy(report_t *r);

/* True carrier mass properties (from the scenario), for the estimation
 * errors of Eq. 60; without them the errors are not reported. */
void report_set_truth(report_t *r, double m0, const double b0_B[3]);

/* Count one log event on channel (any channel, decoded or not). */
void report_count(report_t *r, const char *channel, int64_t utime, int decoded);

void report_add_truth(report_t *r, const hil_plant_truth_t *m);
void report_add_joint_state(report_t *r, const hil_joint_state_t *m);
void report_add_joint_cmd(report_t *r, const hil_joint_cmd_t *m);
void report_add_gyro(report_t *r, const hil_gyro_t *m);
void report_add_heartbeat(report_t *r, const hil_heartbeat_t *m);
void report_add_controller(report_t *r, const hil_controller_status_t *m);
void report_add_estimate(report_t *r, const hil_mass_estimate_t *m);

/* Figures of the run into out_dir (must exist); file names are listed in the
 * summary. Returns the number of figures written, or -1 on a write error. */
int report_write_figures(report_t *r, const char *out_dir);

/* The summary, human-readable, key: value lines. */
void report_print_summary(const report_t *r, FILE *out);

/* Largest |r_g(t) - r_g(0)| (m) and |p_lin| (N s), and the angular
 * momentum drift |h(t) - h(0)| (N m s) seen in PLANT_TRUTH; -1 when none. */
double report_com_drift(const report_t *r);
double report_max_linear_momentum(const report_t *r);
double report_angular_momentum_drift(const report_t *r);

#ifdef __cplusplus
}
#endif
