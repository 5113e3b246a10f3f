/* hil-estimate's run: the estimator of hil-controller over its inputs
 * (JOINT_STATE, GYRO, CAMERA_POSE), from a recorded log or from the bus.
 * The messages are paired into samples with est_asm_* and each selected
 * method is updated with est_update, exactly as hil-controller does live;
 * Each camera pose first passes the controller's checks (finite, in front,
 * in order, and estimator/est_plaus.h: tag ids, covariance floor, jump),
 * each refusal counted by reason and reported, so that a log with forged
 * or damaged poses gives the estimates the controller made live;
 * the estimate history goes to a CSV, and --compare checks it against the
 * MASS_ESTIMATE messages of the log (or heard), payload for payload. The
 * result depends only on the messages, not on when they arrive. No LCM
 * here: the offline run reads the log with common/hil_log.h, the live one
 * (estimator/estimate_app.h) feeds what the bus delivers. */
#pragma once

#include <glib.h>
#include <stdint.h>
#include <stdio.h>

#include "hil/hil_camera_pose_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct est_tool_opts {
    const char *prog;     /* prefix of messages on stderr */
    const char *method;   /* paper, rls, integral or all; NULL: all */
    const char *out;      /* the CSV; NULL: stdout */
    const char *config;   /* NULL: config/estimator.ini */
    const char *frames;   /* NULL: config/frames.ini */
    const char *robot;    /* NULL: config/robot/table1.ini */
    const char *scenario; /* NULL: config/scenario/paper.ini ([nominal] m0, b0 and [target]) */
    const char *bundle;   /* NULL: config/camera/bundle.ini (the camera's: its tag ids, the floor) */
    const char *camera;   /* NULL: config/camera/camera.ini (its [camera]: the covariance floor) */
    int compare;          /* keep the MASS_ESTIMATE given, compare at the end */
    int fixed_nominal;    /* the run's controller had the estimator off: no estimate is in use */
} est_tool_opts_t;

typedef struct est_tool est_tool_t;

/* Check the method name: 0, or -1 with *err (a bad command line). */
int est_tool_check_method(const char *method, GError **err);

/* Read the configs and create the estimators: NULL with *err one line (a
 * bad config: exit 2). Then est_tool_open_out() opens the CSV and writes
 * its header: 0, or -1 with *err (exit 2). The caller must call
 * est_tool_destroy(), after est_tool_finish() once the CSV is open. o's
 * strings must outlive t. */
est_tool_t *est_tool_create(const est_tool_opts_t *o, GError **err);
int est_tool_open_out(est_tool_t *t, GError **err);
void est_tool_destroy(est_tool_t *t);

/* The inputs, each fed as it comes, and (for --compare) the estimates of
 * the run to compare with. */
void est_tool_joints(est_tool_t *t, const hil_joint_state_t *js);
void est_tool_gyro(est_tool_t *t, const hil_gyro_t *g);
void est_tool_camera(est_tool_t *t, const hil_camera_pose_t *c);
void est_tool_logged(est_tool_t *t, const hil_mass_estimate_t *me);
/* An encoded message by its channel (a log event received at t_us):
 * held to the node's owner rule (a channel's first sender owns it; another
 * sender's messages are refused until the owner has been silent for the
 * handover time, docs/ARCHITECTURE.md "Identity"), then decoded and fed as
 * above; other channels ignored, undecodable ones counted. */
void est_tool_event(est_tool_t *t, const char *channel, const void *data, int32_t len, int64_t t_us);
/* Messages of channel refused for their sender (not its owner). */
long est_tool_refused_sender(const est_tool_t *t, const char *channel);

/* Camera poses refused so far under reason r (hil_reject_t: nonfinite,
 * range, stale, tag_id, jump, cov_floor). */
long est_tool_rejects(const est_tool_t *t, int r);

/* The end: on sum the counts (after head: "live: ", "log: FILE: N events,
 * "), the camera poses refused by reason, and every method's last estimate with its bound; with --compare the
 * comparison (where: "heard", "in the log"); the CSV closed. Returns the
 * exit status from status: 1 when --compare found a difference (and status
 * was 0), 2 when the CSV could not be written. */
int est_tool_finish(est_tool_t *t, const char *head, const char *where, FILE *sum, int status);

/* hil-estimate LOG: the whole run over an lcm log with its own times;
 * returns the exit status (0; 1 --compare found a difference; 2 a bad
 * config or log, *err set when nothing was run, otherwise printed). */
int est_tool_run_log(const est_tool_opts_t *o, const char *path, GError **err);

#ifdef __cplusplus
}
#endif
