/* The hil-estimate process: the estimator's run (estimator/est_tool.h)
 * over a recorded log (hil-estimate LOG, a one-shot job: no node, no
 * clock), or live on the bus (--live), where it is a listener driven by
 * what arrives, not paced by a clock (hil_proc_def_t.poll): JOINT_STATE,
 * GYRO, CAMERA_POSE (and with --compare MASS_ESTIMATE) in, until the
 * CLOCK's STOP once the inputs its fence lists are in, or SIGINT/SIGTERM.
 * Messages lost on the way (seq gaps) are counted and named. Used by
 * estimator/main_estimate.c through the skeleton (common/hil_proc.h). */
#pragma once

#include <stdint.h>

#include "common/hil_proc.h"
#include "common/hil_valid.h"
#include "estimator/est_tool.h"

#ifdef __cplusplus
extern "C" {
#endif

/* How long after STOP the inputs its fence lists may take to arrive. */
#define ESTIMATE_APP_STOP_WAIT_US 5000000

typedef struct estimate_app {
    /* the command line; strings NULL until given (the skeleton frees them) */
    gchar *method, *out, *config, *frames_path, *robot_path, *scenario, *bundle, *camera;
    gboolean compare, live, fixed_nominal;

    est_tool_opts_t opts;
    est_tool_t *tool;

    /* live */
    GHashTable *last_seq; /* channel -> int64: the last seq heard, for gaps */
    long missed;          /* messages lost on the way (seq gaps) */
    int stop;             /* the CLOCK's STOP (or ABORT) was heard */
    int64_t stop_at;      /* us, wall time it was first seen after (0: not yet) */
    GPtrArray *stop_ch;   /* its fence */
    GArray *stop_seq;
} estimate_app_t;

/* hil_proc_def_t callbacks; app is an estimate_app_t. parsed checks the
 * command line and, without --live, runs over the log (its exit status);
 * with --live it returns HIL_PROC_CONTINUE and the rest is the listener. */
int estimate_app_parsed(hil_proc_t *p, void *app, GError **err);
int estimate_app_configure(hil_proc_t *p, void *app, GError **err);
int estimate_app_connect(hil_proc_t *p, void *app, GError **err);
int estimate_app_poll(hil_proc_t *p, void *app, int64_t now);
int estimate_app_finish(hil_proc_t *p, void *app, int status);
void estimate_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
