/* The hil-fakecam process around the test camera (tools/fakecam.h):
 * PLANT_TRUTH in; CAMERA_POSE out at --rate from --phase on, M in C from
 * the latest truth with the paper's noise, stamped with that truth's time
 * as mid-exposure; status NO_DETECTION (SAFE heartbeat) when the truth is
 * older than --max-age, and NO_DETECTION when M is behind the camera,
 * outside the view cone or out of range. Used by tools/main_fakecam.c
 * through the skeleton (common/hil_proc.h). */
#pragma once

#include <stdint.h>

#include "common/hil_proc.h"
#include "common/hil_scenario.h"
#include "common/hil_valid.h"
#include "tools/fakecam.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fakecam_app {
    /* the command line (main sets the defaults); strings NULL until given (the skeleton frees them) */
    gchar *frames_path;                                 /* --frames, NULL: config/frames.ini */
    gchar *scenario_path;                               /* --scenario, NULL: config/scenario/paper.ini */
    double rate, phase;                                 /* Hz, s */
    double sigma_p, sigma_deg, fov_deg, range, max_age; /* m, deg, deg, m, s */

    fakecam_geom_t g;
    hil_rand_t rng;
    int64_t period; /* us */
    double sigma_phi, cos_fov;

    /* live */
    int started;
    int64_t t_start;             /* us, the first step: the blackout's time origin */
    hil_scn_blackout_t blackout; /* the scenario's [blackout] */
    int64_t next, seq;
    int have; /* a truth arrived */
    int64_t utime;
    hil_vec3_t p_IE, p_IT;
    hil_quat_t q_IE, q_IT;
} fakecam_app_t;

/* hil_proc_def_t callbacks and the handler; app is a fakecam_app_t. */
int fakecam_app_parsed(hil_proc_t *p, void *app, GError **err);
int fakecam_app_configure(hil_proc_t *p, void *app, GError **err);
hil_reject_t fakecam_app_on_truth(const void *msg, int64_t recv_utime, void *app);
int64_t fakecam_app_step(hil_proc_t *p, void *app, int64_t now);

#ifdef __cplusplus
}
#endif
