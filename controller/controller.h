/* The central controller of Li, Wang, Liu (Sensors 2016, 16, 1383),
 * Section 3: the kinematics calculator (Eq. 28-30), the motion controller
 * (Eq. 31-33) and the inverse kinematics (Eq. 34-37) with the measured
 * carrier rate and the mass properties in use (the estimator's, or the
 * nominal ones of Eq. 58 for the fixed-nominal controller), the mode logic
 * (wait / approach / captured / safe / abort), and a model-only approach
 * that checks a scenario before a run (docs/CONTROLLER.md).
 *
 * A pure core: no LCM, no clock, no globals. Times are integer us given by
 * the caller (the process's clock). Every vector is in I unless its name
 * says otherwise. Status: 0 ok, negative CTL_E* otherwise.
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_math.h"
#include "common/hil_model.h"
#include "common/hil_robot.h"
#include "estimator/est_plaus.h"
#include "estimator/estimator.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CTL_EINVAL (-1)

/* Modes; the values are controller_status_t.MODE_*. */
#define CTL_MODE_WAIT 0     /* no valid inputs yet: zero rates */
#define CTL_MODE_APPROACH 1 /* closing on the target */
#define CTL_MODE_CAPTURED 2 /* within the capture tolerance for the dwell time (latched) */
#define CTL_MODE_SAFE 3     /* an input fell silent or went bad: zero rates until it returns */
#define CTL_MODE_ABORT 4    /* latched: joints to zero rate */

/* Why the controller is not commanding (controller_status_t.reason). */
#define CTL_WHY_NONE 0
#define CTL_WHY_NO_JOINTS 1      /* no fresh JOINT_STATE */
#define CTL_WHY_NO_GYRO 2        /* no fresh valid GYRO */
#define CTL_WHY_NO_CAMERA 3      /* no fresh camera measurement */
#define CTL_WHY_TARGET_LOST 4    /* abort: no camera measurement for [abort] target_lost */
#define CTL_WHY_INPUT_LOST 5     /* abort: joints or gyro missing for [abort] input_lost */
#define CTL_WHY_ESTIMATE 6       /* not used since estimates are refused, never a reason to abort */
#define CTL_WHY_NONFINITE 7      /* abort: the command would not be finite */
#define CTL_WHY_JOINT_LIMIT 8    /* abort: a joint came within [abort] joint_margin of its limit */
#define CTL_WHY_DEAD_RECKONING 9 /* approach: no fresh camera measurement, the relative pose dead-reckoned */

/* Input validation (the process maps these onto its reject reasons). */
typedef enum ctl_input {
    CTL_IN_OK = 0,
    CTL_IN_NONFINITE = 1, /* NaN or Inf */
    CTL_IN_RANGE = 2,     /* implausible value, or stamped in the future */
    CTL_IN_STALE = 3,     /* too old to use, or flagged invalid by its producer */
    CTL_IN_TAG_ID = 4,    /* a camera pose naming a tag id outside the bundle */
    CTL_IN_JUMP = 5,      /* a camera pose farther from the last accepted one than physics allows */
    CTL_IN_COV_FLOOR = 6, /* a camera pose's covariance below what the camera can have at that pose */
} ctl_input_t;

/* Mounting transforms of config/frames.ini. */
typedef struct ctl_frames {
    hil_xform_t T_EC; /* camera C in E ([hand_eye] p_EC, q_EC) */
    hil_xform_t T_GM; /* bundle M in capture frame G ([mockup] p_GM, q_GM) */
} ctl_frames_t;

/* What the controller takes from a scenario file: [nominal] (Eq. 58),
 * [initial] and the target placement of [target]. [truth] is never read. */
typedef struct ctl_scenario {
    double m0_nom;            /* kg */
    hil_vec3_t b0_nom_B;      /* m, B */
    double theta[HIL_NJ];     /* rad, initial joint angles */
    double theta_dot[HIL_NJ]; /* rad/s */
    hil_vec3_t r0_I;          /* m */
    hil_quat_t q_IB;
    hil_vec3_t omega0_B; /* rad/s, B */
    hil_vec3_t rt_I;     /* m, target centroid at t = 0 */
    hil_quat_t q_IT;
    hil_vec3_t v_t_I;     /* m/s, target velocity v_t (Eq. 30, 33: "assumed known") */
    hil_vec3_t omega_t_I; /* rad/s */
    hil_vec3_t p_TG;      /* m, capture point G in T */
    hil_quat_t q_TG;
} ctl_scenario_t;

typedef struct ctl_config {
    double period;                      /* s, instruction cycle (250 ms in the paper) */
    int fixed_nominal;                  /* 1: estimator off, nominal gamma and b0 in the IK */
    double K[6];                        /* 1/s, diagonal of K (Eq. 32, 33): 3 position, 3 attitude */
    double Ki[6];                       /* 1/s^2, integral gains (beyond the paper: 0 gives Eq. 33 as printed) */
    double i_zone_position;             /* m, the integral runs only while |Delta P| is below this */
    double i_zone_attitude;             /* rad, and |Delta Phi| below this */
    double i_max_v, i_max_omega;        /* m/s, rad/s: limits on |Ki int Delta P| and |Ki int Delta Phi| */
    double v_max;                       /* m/s, |v_d| limit (direction kept) */
    double omega_max;                   /* rad/s, |omega_d| limit */
    double sigma_threshold, lambda_max; /* damping near singularities (hil_model_ik_opts_t) */
    double rate_fraction;               /* share of each joint's theta_dot_max the IK may use */
    double theta_dot_max[HIL_NJ];       /* rad/s, rate_fraction * robot limit (filled from the robot) */
    double theta_min[HIL_NJ], theta_max[HIL_NJ];        /* rad, from the robot */
    double tol_position;                                /* m, capture tolerance on the dwell-window mean of |Delta P| */
    double tol_attitude;                                /* rad, on the mean of |Delta Phi| */
    double dwell;                                       /* s */
    double joint_timeout, gyro_timeout, camera_timeout; /* s, input freshness */
    /* Hz, the camera's declared CAMERA_POSE rate ([inputs] camera_rate,
     * default 1 / period: one frame per cycle): the node's flood check
     * (common/hil_inflow.h) holds each source to it */
    double camera_rate;
    double future_slack;     /* s, an input stamped later than now + this is rejected */
    double camera_range_max; /* m, |p_CM| beyond this is implausible */
    /* s, camera outages up to this long (past camera_timeout) are bridged
     * by dead reckoning (ctl_dead_reckon()): 0 holds as soon as the camera
     * is stale */
    double dead_reckon;
    double target_lost;      /* s, abort after this long without a camera measurement (after the first) */
    double input_lost;       /* s, abort after this long without joints or gyro, or waiting at start */
    double use_sigma_m0_rel; /* an estimate is used only when its sigma of m0 is at most this share of its m0 */
    double use_sigma_b0;     /* m, and every axis' sigma of b0 at most this */
    double joint_margin;     /* rad, abort when a joint comes this close to its limit */
    int v_t_from_scenario;   /* 1: v_t is the scenario's [target] v; 0: [target] v_t below */
    hil_vec3_t v_t_I;        /* m/s */
    double check_duration;   /* s, model-only approach of ctl_check_scenario(): time allowed to capture */
    double check_after;      /* s, tracking the target after capture, still checked */
    double check_margin;     /* rad, required margin to every joint limit along it */
    double check_sigma_min;  /* smallest singular value of J_theta required along it */
    /* [manoeuvre]: the identification manoeuvre (beyond the paper; off by
     * default). From the first commanding cycle for man_duration s the
     * controller tracks a time-varying desired pose D(t) of E in the
     * capture frame G instead of G itself: the standoff pose (man_standoff
     * back along +x_G) turned about G's origin by phi(t) (so the camera
     * keeps looking at the bundle) plus a translation p(t); phi and p are
     * sums of sines (phi with an offset each) windowed by sin^2(pi t /
     * duration). The commanded joint rates change by a bounded step per
     * cycle while it runs. Then the normal approach to capture. */
    int man_enabled;
    double man_duration;               /* s */
    double man_standoff;               /* m */
    double man_amp_position[3];        /* m, in G */
    double man_period_position[3];     /* s */
    double man_amp_attitude[3];        /* rad, rotation vector in G */
    double man_offset_attitude[3];     /* rad, added to each sine before the window (one-sided tilts) */
    double man_period_attitude[3];     /* s */
    double man_view_min, man_view_max; /* m, camera-to-bundle distance required along the check's manoeuvre */
    double man_view_angle;             /* rad, largest angle of the bundle off the optical axis there */
    double man_rate_fraction;          /* share of each joint's rate limit the IK may use during it */
    double man_theta_dot_max[HIL_NJ];  /* rad/s, man_rate_fraction * robot limit (filled from the robot) */
    double man_accel_max;              /* rad/s^2: during the manoeuvre each joint's commanded rate changes by at
                                   * most man_accel_max * period per cycle (the whole change vector scaled) */
} ctl_config_t;

/* Load config/controller.ini (every key required; unknown keys are errors
 * after hil_config_finish()). Joint limits come from robot. */
int ctl_config_load(hil_config_t *cfg, const hil_robot_t *robot, ctl_config_t *out, GError **err);
/* The one loader of a controller config file, for hil-controller and
 * hil-identdesign: ctl_config_load() and no other key or group. */
int ctl_config_read(const char *path, const hil_robot_t *robot, ctl_config_t *out, GError **err);
/* The frames file at path (config/frames.ini), read by hil_frames_load(). */
int ctl_frames_load(const char *path, ctl_frames_t *out, GError **err);
/* The scenario groups of ctl_scenario_t from path. */
int ctl_scenario_load(const char *path, ctl_scenario_t *out, GError **err);

/* ---- kinematics calculator (Eq. 28-29) ------------------------------------ */

/* Delta P^e, Delta Phi^e: G relative to E, in E, from the camera's M in C:
 * T_EG = T_EC T_CM T_GM^-1, Delta P^e = p_EG, Delta Phi^e = log R_EG (Eq. 29). */
void ctl_relative_pose_E(const ctl_frames_t *fr, hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_E,
                         hil_vec3_t *dPhi_E);
/* Eq. 28: Delta P = R_IE Delta P^e, Delta Phi = R_IE Delta Phi^e. */
void ctl_relative_pose_I(hil_mat3_t R_IE, hil_vec3_t dP_E, hil_vec3_t dPhi_E, hil_vec3_t *dP_I, hil_vec3_t *dPhi_I);
/* The camera's M in C for E and G given in I (an ideal camera; the inverse
 * of the two functions above). */
void ctl_camera_ideal(const ctl_frames_t *fr, hil_xform_t T_IE, hil_xform_t T_IG, hil_vec3_t *p_CM, hil_quat_t *q_CM);

/* ---- motion controller (Eq. 31-33) --------------------------------------- */

/* [v_d; omega_d] = K [Delta P; Delta Phi] + [v_t; 0] (Eq. 33), with
 * |K Delta P| and |K Delta Phi| limited to v_max and omega_max (direction
 * kept), plus the integral terms u_i_I (m/s, rad/s: Ki times the integrals
 * of Delta P and Delta Phi, already limited; zero for the paper's law). */
void ctl_motion(const ctl_config_t *c, hil_vec3_t dP_I, hil_vec3_t dPhi_I, hil_vec3_t v_t_I, hil_vec3_t v_i_I,
                hil_vec3_t omega_i_I, hil_vec3_t *v_d_I, hil_vec3_t *omega_d_I);

/* The manoeuvre's desired pose of E in G at t s after its start, and its
 * velocity in G (v_G, omega_G: spatial, by central differences). */
void ctl_manoeuvre_pose(const ctl_config_t *c, double t, hil_xform_t *T_GD, hil_vec3_t *v_G, hil_vec3_t *omega_G);

/* ---- the controller ------------------------------------------------------- */

typedef struct ctl ctl_t;

typedef struct ctl_output {
    int mode;                    /* CTL_MODE_* */
    int why;                     /* CTL_WHY_* while WAIT, SAFE or ABORT */
    int hold;                    /* 1: zero rates (JOINT_CMD MODE_HOLD) */
    double theta_dot_d[HIL_NJ];  /* rad/s, Eq. 37 (zeros when hold) */
    int have_pose;               /* Delta P, Delta Phi below are from a measurement */
    hil_vec3_t dP_I, dPhi_I;     /* m, rad: last measured relative pose (Eq. 28) */
    double dP_mean, dPhi_mean;   /* m, rad: |mean| over the dwell window */
    hil_vec3_t v_d_I, omega_d_I; /* Eq. 33 */
    hil_vec3_t v_i_I, omega_i_I; /* m/s, rad/s: the integral terms in them */
    hil_model_ik_info_t ik;
    double gamma;          /* 1/kg, in use in Eq. 37 */
    hil_vec3_t b0_B;       /* m, in use */
    int64_t camera_age_us; /* age of the camera measurement used */
    int manoeuvre;         /* 1: tracking the identification manoeuvre's D(t), not G */
} ctl_output_t;

/* Create the controller for robot (its carrier mass and b0 are replaced by
 * the nominal ones), config c and frames fr; v_t_I is the target velocity
 * the controller assumes. The caller must call ctl_destroy(). NULL on bad
 * input. */
ctl_t *ctl_create(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr, double m0_nom,
                  hil_vec3_t b0_nom_B, hil_vec3_t v_t_I);
void ctl_destroy(ctl_t *ctl);

/* Inputs; now_us is the caller's clock. A rejected input is not used. */
ctl_input_t ctl_set_joints(ctl_t *ctl, int64_t now_us, int64_t utime, const double *theta, const double *theta_dot);
ctl_input_t ctl_set_gyro(ctl_t *ctl, int64_t now_us, int64_t utime, int valid, hil_vec3_t omega_B, hil_quat_t q_IB);
/* ok = 0: the camera saw no target (a valid message, no measurement). */
ctl_input_t ctl_set_camera(ctl_t *ctl, int64_t now_us, int64_t utime, int ok, hil_vec3_t p_CM, hil_quat_t q_CM);

/* ---- Pose plausibility (ctl_plaus.c, docs/CONTROLLER.md "Pose plausibility") ----
 * Off until ctl_plaus_configure(): then a camera pose naming a tag id not
 * in ids[] is CTL_IN_TAG_ID, one whose covariance is below what the camera
 * can have at that pose (cfg->cov_floor) CTL_IN_COV_FLOOR, and one whose
 * relative pose moved from the last accepted one by more than the bound of
 * ctl_plaus_bound() (rates of ctl_plaus_rates() at both poses'
 * configurations, the target's v_target, w_target, k_sigma of both
 * covariances, half of both exposures) is CTL_IN_JUMP. The bound grows with
 * the time since the last accepted pose, so a genuine pose after an outage
 * is taken again. The checks themselves are estimator/est_plaus.h's, which
 * hil-estimate applies the same way. */
#define CTL_PLAUS_MAX_IDS EST_PLAUS_MAX_IDS
#define CTL_PLAUS_K_SIGMA EST_PLAUS_K_SIGMA
typedef est_plaus_cfg_t ctl_plaus_cfg_t;

/* One camera pose as the controller receives it. */
typedef struct ctl_camera_in {
    int64_t utime; /* us, mid-exposure */
    int ok;        /* 0: no measurement (the target is not seen) */
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
    const double *cov; /* 6x6 row-major (phi_C rad, p_CM m), camera_pose_t.cov */
    double exposure_s;
    int n_tags;
    const int32_t *tag_ids;
} ctl_camera_in_t;

/* Why a pose was (or was not) a jump: distances and their bounds. */
typedef est_plaus_why_t ctl_plaus_why_t;

void ctl_plaus_configure(ctl_t *ctl, const ctl_plaus_cfg_t *cfg);
/* Bounds on the camera's speed (m/s) and angular rate (rad/s) at joint
 * angles theta: sum over joints of theta_dot_max_i times the column norms of
 * the generalized Jacobian J* (hil_genjac.h, zero momentum) carried to the
 * camera (|v_E,i| + |omega_E,i| |p_EC|), the largest over carriers of 0.1 to
 * 3 times the nominal mass (inertia scaled with it) and a fixed base. 0 or
 * -1. */
int ctl_plaus_rates(const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B, const ctl_frames_t *fr,
                    const double *theta, double *v_max, double *w_max);
/* The motion bound over t seconds from a reference at distance p_ref (m)
 * with relative speed bound v (m/s) and rate bound w (rad/s): *dp (m) on
 * |p_CM(t) - p_CM(0)|, *dphi (rad) on the rotation angle. */
void ctl_plaus_bound(double v, double w, double p_ref, double t, double *dp, double *dphi);
/* 1 when every id is in the configured bundle (or plausibility is off). */
int ctl_plaus_tags_ok(const ctl_t *ctl, int n_tags, const int32_t *ids);
/* The jump check of a pose that passed every other: CTL_IN_OK, CTL_IN_JUMP,
 * CTL_IN_COV_FLOOR, CTL_IN_NONFINITE / CTL_IN_RANGE for a bad covariance or
 * exposure. *why may be NULL. */
ctl_input_t ctl_plaus_check(ctl_t *ctl, const ctl_camera_in_t *in, ctl_plaus_why_t *why);
/* Make an accepted pose the reference. */
void ctl_plaus_commit(ctl_t *ctl, const ctl_camera_in_t *in);
/* A camera pose through every check: range, time, order, tag ids, jump
 * (ctl_set_camera() is this without ids, covariance and exposure). */
ctl_input_t ctl_set_camera_in(ctl_t *ctl, int64_t now_us, const ctl_camera_in_t *in);

/* The estimator's current (gamma, b0_B) with its 1-sigma uncertainty
 * (sigma_m0 in kg, sigma_b0_B in m; negative: unknown). Used in Eq. 37
 * unless fixed_nominal, and only when it is physically possible (m0 > 0,
 * b0_B in the carrier's envelope, hil_robot_b0_in_envelope) and confident
 * (sigma_m0 within use_sigma_m0_rel of its m0, every sigma of b0 within
 * use_sigma_b0); otherwise the last accepted estimate, or the nominal
 * values, stay in use. An estimate is never a reason to abort: an
 * impossible one is refused and counted (ctl_est_refused()). Returns 1
 * when the estimate is now in use, 0 when not confident, -1 refused. */
int ctl_set_estimate(ctl_t *ctl, double gamma, hil_vec3_t b0_B, double sigma_m0, const double *sigma_b0_B);

/* Estimates refused by ctl_set_estimate() since creation. */
int ctl_est_refused(const ctl_t *ctl);

/* 1 when an accepted estimate (not the nominal values) is in use in Eq. 37. */
int ctl_estimate_in_use(const ctl_t *ctl);

/* One instruction cycle at now_us: mode, Eq. 28-37, output. */
int ctl_cycle(ctl_t *ctl, int64_t now_us, ctl_output_t *out);

/* The latest accepted measurement state, for the estimator's samples. */
typedef struct ctl_meas {
    int have_joints, have_gyro, have_camera;
    int64_t joints_utime, gyro_utime, camera_utime;
    double theta[HIL_NJ], theta_dot[HIL_NJ];
    hil_vec3_t omega0_B;
    hil_quat_t q_IB;
    hil_vec3_t dP_I, dPhi_I; /* from the last camera measurement, Eq. 28 */
    hil_vec3_t p_CM;         /* m, the last camera measurement as received */
    hil_quat_t q_CM;
} ctl_meas_t;
void ctl_get_meas(const ctl_t *ctl, ctl_meas_t *m);

/* Joint telemetry and gyro at time t_us (e.g. a camera's mid-exposure
 * time), linearly interpolated between the accepted samples around it
 * (attitude: normalised linear interpolation), or the nearest sample when
 * t_us lies at most 0.1 s outside them. 0, or CTL_EINVAL when there is no
 * sample near t_us. */
int ctl_meas_at(const ctl_t *ctl, int64_t t_us, double *theta, double *theta_dot, hil_quat_t *q_IB,
                hil_vec3_t *omega0_B);

const char *ctl_mode_name(int mode);
const char *ctl_why_name(int why);

/* ---- model-only approach and the pre-run scenario check ------------------ */

/* The free-floating robot moved kinematically (zero momentum, Umetani &
 * Yoshida's base twist from common/hil_genjac.h) with the joint rates held
 * over each step, and the target drifting at constant velocity. */
typedef struct ctl_sim {
    const hil_robot_t *robot; /* with the mass properties the motion uses */
    double theta[HIL_NJ];
    hil_quat_t q_IB;
    hil_vec3_t r0_I;
    hil_xform_t T_IG; /* capture frame */
    hil_vec3_t v_t_I, omega_t_I;
} ctl_sim_t;

/* Place the robot and target of scn; robot must outlive sim. */
void ctl_sim_init(ctl_sim_t *sim, const hil_robot_t *robot, const ctl_scenario_t *scn);
/* Advance dt s with joint rates theta_dot (substeps of at most 10 ms). */
int ctl_sim_step(ctl_sim_t *sim, const double *theta_dot, double dt);
/* E in I and the carrier rate of the last step. */
void ctl_sim_ee(const ctl_sim_t *sim, hil_xform_t *T_IE);
int ctl_sim_base_rate(const ctl_sim_t *sim, const double *theta_dot, hil_vec3_t *omega0_I);

typedef struct ctl_check {
    int captured;                /* reached CAPTURED within check_duration */
    double t_captured;           /* s */
    double final_dP, final_dPhi; /* m, rad at the end */
    double min_margin;           /* rad, smallest distance of a joint to its limit */
    int min_margin_joint;        /* 1..n */
    double min_sigma;            /* smallest sigma_min of J_theta along the way */
    double max_rate_ratio;       /* largest |theta_dot_i| / robot limit */
    double dP0, dPhi0;           /* m, rad: initial error */
    double theta_end[HIL_NJ];    /* rad, joint angles at the end */
    double view_min, view_max;   /* m, camera-to-bundle distance along the manoeuvre (0 when off) */
    double view_angle;           /* rad, largest off-axis angle of the bundle along the manoeuvre */
    int ok;                      /* every requirement met */
    char why[160];               /* what failed, one sentence */
} ctl_check_t;

/* Run the controller on the model from the scenario's initial state with
 * ideal measurements (nominal mass properties, which is all the controller
 * knows; the model's carrier inertia is the robot file's scaled to the
 * nominal mass, hil_robot_set_base_scaled(), as the controller never knows
 * it) for c->check_duration, and judge: captured, margin to every joint
 * limit >= c->check_margin, sigma_min >= c->check_sigma_min. 0, or
 * CTL_EINVAL on bad input; the verdict is in *res. */
int ctl_check_scenario(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr,
                       const ctl_scenario_t *scn, ctl_check_t *res);

/* One cycle of the model-only run, as ctl_check_run() shows it to an
 * observer: the model's state at t (before the cycle's step), what the
 * controller was given and what it commanded. Valid during the call only. */
typedef struct ctl_check_cycle {
    double t;                /* s since the start */
    const ctl_sim_t *sim;    /* the model at t */
    const double *theta_dot; /* rad/s, the rates held over the step that ended at t (the joint telemetry) */
    hil_vec3_t omega0_I;     /* rad/s, the carrier rate with them (the gyro, in I) */
    hil_vec3_t p_CM;         /* m, the ideal camera's M in C at t */
    hil_quat_t q_CM;
    const ctl_output_t *out; /* this cycle's output; out->theta_dot_d is held over the next step */
} ctl_check_cycle_t;

/* Options of ctl_check_run(); a NULL opts is ctl_check_scenario(). */
typedef struct ctl_check_opts {
    /* the mass properties the model moves with (robot's arm with another
     * carrier, e.g. a mass the nominal one may be wrong about); NULL: the
     * nominal ones, all the controller knows. The controller keeps the
     * nominal ones either way. */
    const hil_robot_t *plant;
    /* called once per cycle after the controller's (NULL: none) */
    void (*observe)(void *user, const ctl_check_cycle_t *cyc);
    void *user;
} ctl_check_opts_t;

/* ctl_check_scenario() with options: the same run and verdict, the model
 * moved with opts->plant, every cycle shown to opts->observe (the
 * identification design, controller/ctl_design.h, reads the run this way). */
int ctl_check_run(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr, const ctl_scenario_t *scn,
                  const ctl_check_opts_t *opts, ctl_check_t *res);

/* The capture frame of a scenario at t = 0: T_IG = T_IT T_TG. */
hil_xform_t ctl_scenario_T_IG(const ctl_scenario_t *scn);

/* ---- the online estimator in the loop (estimator/estimator.h) ------------ */

/* Every method of the estimator fed from the controller's accepted
 * measurements: the streams are paired into samples by the estimator's own
 * assembler (est_asm_*: joints and gyro interpolated to each camera frame's
 * mid-exposure time, independent of how the streams interleave), the one
 * copy hil-estimate uses too, so that it reproduces the live MASS_ESTIMATE
 * stream. The estimate of the method in use goes to the controller
 * (ctl_set_estimate(), gated there by its sigma). */
typedef struct ctl_est ctl_est_t;

/* cfg[EST_NMETHODS]: the settings of each method; in_use: the method whose
 * estimate the controller uses; stream_gap_max_s: [samples] of
 * config/estimator.ini. The robot's arm, frames and nominal values (Eq. 58)
 * as for ctl_create(). NULL on bad input. ctl_est_destroy() frees. */
ctl_est_t *ctl_est_create(const est_config_t *cfg, int in_use, const hil_robot_t *robot, const ctl_frames_t *fr,
                          double m0_nom, hil_vec3_t b0_nom_B, double stream_gap_max_s);
void ctl_est_destroy(ctl_est_t *ce);

/* Accepted inputs, in each stream's time order (us). */
void ctl_est_joints(ctl_est_t *ce, int64_t utime, const double *theta, const double *theta_dot);
void ctl_est_gyro(ctl_est_t *ce, int64_t utime, hil_quat_t q_IB, hil_vec3_t omega_B);
void ctl_est_camera(ctl_est_t *ce, int64_t utime, hil_vec3_t p_CM, hil_quat_t q_CM);

/* The next sample that is ready, to every method: fills out[EST_NMETHODS]
 * and returns 1 (and hands the in-use estimate to ctl, which may be NULL);
 * 0 when none is ready. Call until 0 each cycle. */
int ctl_est_next(ctl_est_t *ce, ctl_t *ctl, est_estimate_t *out);
int ctl_est_in_use(const ctl_est_t *ce);

#ifdef __cplusplus
}
#endif
