/* The scenario file (config/scenario/paper.ini), read group by group, so
 * that each process holds only what it may know: the plant reads [truth]
 * (the carrier's true mass properties), the controller [nominal] (Eq. 58)
 * and never [truth], the rig and report what they need. Each reader takes
 * a loaded hil_config_t (hil_config.h) and checks ranges; the finish
 * checks the keys of the groups its caller owns and that every group is a
 * scenario group, so a typo'd key or group is still caught.
 *
 *   hil_scenario_t s;
 *   if (hil_scenario_load(path, HIL_SCN_NOMINAL | HIL_SCN_TARGET, &s, err) != 0) ... err->message
 *
 * Units SI; frames as in docs/NOTATION.md. Every key is required. */
#pragma once

#include <glib.h>

#include "common/hil_config.h"
#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

/* m, the largest |p_TG| (a capture point on the target, not beside it). */
#define HIL_SCN_P_TG_MAX 100.0

/* Groups, for hil_scenario_load() and hil_scenario_finish(). */
#define HIL_SCN_TRUTH 0x01u
#define HIL_SCN_NOMINAL 0x02u
#define HIL_SCN_INITIAL 0x04u
#define HIL_SCN_TARGET 0x08u
#define HIL_SCN_PLANT 0x10u
#define HIL_SCN_BLACKOUT 0x20u
#define HIL_SCN_MASS_CHANGE 0x40u
#define HIL_SCN_ALL 0x7fu

/* [truth]: the carrier's true mass properties (the plant only). */
typedef struct hil_scn_truth {
    double m0;       /* kg, in [1, 1e6] */
    hil_vec3_t b0_B; /* m, carrier centroid to joint 1, in B */
    hil_mat3_t I0_B; /* kg m^2, about the carrier centroid in B: diagonal, from
                      * the principal moments Ixx; Iyy; Izz (positive, finite,
                      * each at most the sum of the other two: a rigid body's) */
} hil_scn_truth_t;

/* [nominal]: what the estimator starts from (Eq. 58). */
typedef struct hil_scn_nominal {
    double m0;       /* kg, in [1, 1e6] */
    hil_vec3_t b0_B; /* m */
} hil_scn_nominal_t;

/* [initial]: the robot at t = 0. */
typedef struct hil_scn_initial {
    double theta[HIL_NJ];     /* rad */
    double theta_dot[HIL_NJ]; /* rad/s */
    hil_vec3_t r0_I;          /* m, carrier centroid in I */
    hil_quat_t q_IB;          /* carrier attitude (unit) */
    hil_vec3_t omega0_B;      /* rad/s, carrier angular velocity in B */
} hil_scn_initial_t;

/* [target]: the target satellite and the capture frame on it. */
typedef struct hil_scn_target {
    double m;           /* kg, in [1e-3, 1e6] */
    hil_mat3_t I_T;     /* kg m^2, about its centroid in T (from Ixx; Iyy; Izz; Ixy; Ixz; Iyz) */
    hil_vec3_t r_I;     /* m, centroid in I at t = 0 */
    hil_quat_t q_IT;    /* attitude at t = 0 (unit) */
    hil_vec3_t v_I;     /* m/s, centroid velocity in I */
    hil_vec3_t omega_I; /* rad/s, angular velocity in I */
    hil_vec3_t p_TG;    /* m, capture point G in T, within HIL_SCN_P_TG_MAX */
    hil_quat_t q_TG;    /* capture frame G relative to T (unit) */
} hil_scn_target_t;

/* [plant]: the plant's stepping. */
typedef struct hil_scn_plant {
    double dt;              /* s, in [1e-6, 0.1], a whole number of microseconds */
    double truth_rate_hz;   /* Hz, in [0.1, 1e4]; its period a whole multiple of dt */
    double tau_abs_max;     /* N m, in [0, 1e5]: JOINT_TORQUE sanity bound */
    double torque_timeout;  /* s, in [0, 60]: JOINT_TORQUE silent this long -> joint brakes */
    double brake_torque[6]; /* N m, each in [0, 1e5]: holding torque of each joint's brake */
} hil_scn_plant_t;

/* [blackout] (optional group; both keys required when it is there): the
 * camera sees no tag from start for duration s (the bundle occluded, or
 * out of view): hil-camera and hil-fakecam publish STATUS_NO_DETECTION
 * frames. Without the group: none (duration 0). */
typedef struct hil_scn_blackout {
    double start;    /* s of simulated time, in [0, 1e6] */
    double duration; /* s, in [0, 1e6] */
} hil_scn_blackout_t;

/* 1 when t (s since the start) is inside the blackout. */
static inline int hil_scn_blackout_at(const hil_scn_blackout_t *b, double t)
{
    return b->duration > 0.0 && t >= b->start && t < b->start + b->duration;
}

/* [mass_change] (optional group; every key required when it is there): the
 * carrier's true mass changes by dm0 from start over duration s, linearly
 * (0: a step) - propellant used (dm0 < 0) or a payload taken on (> 0) at
 * the carrier's centroid, its inertia scaling with its mass (uniform
 * density) and b0 unchanged; the mass leaves or joins at the carrier's own
 * velocity, so no impulse acts (the plant keeps the bodies' velocities).
 * NOT IN THE PAPER. Without the group: none. */
typedef struct hil_scn_mass_change {
    double start;    /* s of simulated time since the start, in [0, 1e6] */
    double duration; /* s, in [0, 1e6] */
    double dm0;      /* kg, in [-1e6, 1e6]; [truth] m0 + dm0 >= 1 */
} hil_scn_mass_change_t;

/* The true carrier mass at t (s since the start) for a carrier of m0 at
 * the start. */
static inline double hil_scn_m0_at(double m0, const hil_scn_mass_change_t *c, double t)
{
    if (c->dm0 == 0.0 || t <= c->start)
        return m0;
    if (c->duration <= 0.0 || t >= c->start + c->duration)
        return m0 + c->dm0;
    return m0 + c->dm0 * (t - c->start) / c->duration;
}

/* The groups a reader asked hil_scenario_load() for; the others are zero. */
typedef struct hil_scenario {
    hil_scn_truth_t truth;
    hil_scn_nominal_t nominal;
    hil_scn_initial_t initial;
    hil_scn_target_t target;
    hil_scn_plant_t plant;
    hil_scn_blackout_t blackout;
    hil_scn_mass_change_t mass_change;
} hil_scenario_t;

/* The one loader of a scenario file, for every process and tool that reads
 * one: load path, read the groups in `groups` (HIL_SCN_*) with the readers
 * below, in the order truth, nominal, initial, target, plant, blackout,
 * mass_change (with [truth] too: m0 + dm0 >= 1 kg), and finish
 * them (hil_scenario_finish()). A group not asked for is never read (the
 * controller's [truth]) and stays zero in *out. 0, or -1 with *err set to
 * one line "FILE:LINE: [group] key: ..."; the same defect gives the same
 * message to every caller that asked for its group. */
int hil_scenario_load(const char *path, unsigned groups, hil_scenario_t *out, GError **err);

/* Each: 0, or -1 with *err set to one line "FILE:LINE: [group] key: ...". */
int hil_scenario_read_truth(hil_config_t *cfg, hil_scn_truth_t *out, GError **err);
int hil_scenario_read_nominal(hil_config_t *cfg, hil_scn_nominal_t *out, GError **err);
int hil_scenario_read_initial(hil_config_t *cfg, hil_scn_initial_t *out, GError **err);
int hil_scenario_read_target(hil_config_t *cfg, hil_scn_target_t *out, GError **err);
int hil_scenario_read_plant(hil_config_t *cfg, hil_scn_plant_t *out, GError **err);
int hil_scenario_read_blackout(hil_config_t *cfg, hil_scn_blackout_t *out, GError **err);
int hil_scenario_read_mass_change(hil_config_t *cfg, hil_scn_mass_change_t *out, GError **err);

/* After the readers: owned is the HIL_SCN_* groups the caller read. An
 * unknown group, or a key of an owned group that no reader asked for, is
 * an error (0, or -1 with *err set). */
int hil_scenario_finish(hil_config_t *cfg, unsigned owned, GError **err);

#ifdef __cplusplus
}
#endif
