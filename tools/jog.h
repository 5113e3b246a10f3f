/* Joint-rate profiles for hil-jog: what an operator commands to exercise
 * the joints and the plant without the controller (config/jog/NAME.ini).
 *
 * Per joint, either piecewise-constant segments (start time, rate), or a
 * sinusoid offset + amplitude sin(2 pi frequency t + phase), or nothing
 * (zero). t is seconds since the start of the profile; the profile ends at
 * duration. A plain C core: no LCM, no clock.
 */
#pragma once

#include <glib.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

#define JOG_MAX_SEGMENTS 64

typedef enum jog_kind {
    JOG_ZERO = 0,
    JOG_SEGMENTS = 1,
    JOG_SINE = 2,
} jog_kind_t;

typedef struct jog_joint {
    jog_kind_t kind;
    int nseg;
    double seg_t[JOG_MAX_SEGMENTS];    /* s, segment start times, increasing; 0 before the first */
    double seg_rate[JOG_MAX_SEGMENTS]; /* rad/s */
    double amplitude;                  /* rad/s */
    double frequency;                  /* Hz */
    double phase;                      /* rad */
    double offset;                     /* rad/s */
} jog_joint_t;

typedef struct jog_profile {
    double duration; /* s */
    double rate_hz;  /* Hz, JOINT_CMD publish rate */
    jog_joint_t joint[HIL_NJ];
} jog_profile_t;

/* Read [profile] and [joint1]..[joint6] (absent joint groups stay at
 * zero). With robot non-NULL, a profile whose rate can exceed a joint's
 * theta_dot_max is an error. Does not call hil_config_finish().
 * 0, or -1 with *err set (one line, file:line). */
int jog_profile_load(hil_config_t *cfg, const hil_robot_t *robot, jog_profile_t *out, GError **err);

/* Largest |rate| joint j of the profile can command, rad/s. */
double jog_joint_max_rate(const jog_joint_t *j);

/* Rates at t (s since start) into theta_dot_d. Returns 1 while
 * 0 <= t < duration, else 0 with all rates zero. */
int jog_eval(const jog_profile_t *p, double t, double theta_dot_d[HIL_NJ]);

#ifdef __cplusplus
}
#endif
