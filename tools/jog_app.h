/* The hil-jog process around the profile core (tools/jog.h): JOINT_CMD
 * from a joint-rate profile, then MODE_HOLD at its end; in real time the
 * process then ends, in lockstep it idles until the master's STOP. Used by
 * tools/main_jog.c through the skeleton (common/hil_proc.h). */
#pragma once

#include "common/hil_proc.h"
#include "tools/jog.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct jog_app {
    gchar *cfg_path;   /* --config, NULL: config/jog/step.ini */
    gchar *robot_path; /* --robot, NULL: config/robot/table1.ini */

    jog_profile_t prof;
    int64_t period_us, seq, t0;
    int started, held;
} jog_app_t;

/* hil_proc_def_t callbacks; app is a jog_app_t. */
int jog_app_configure(hil_proc_t *p, void *app, GError **err);
int jog_app_connect(hil_proc_t *p, void *app, GError **err);
int64_t jog_app_step(hil_proc_t *p, void *app, int64_t now);

#ifdef __cplusplus
}
#endif
