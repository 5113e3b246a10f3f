/* The kinematic-equivalence rig of Li, Wang and Liu (2016), Section 4 and
 * Figures 4-5: industrial robot A carries the end-effector tool and camera,
 * robot B the target mockup, and together they reproduce the relative pose
 * of the capture frame G in the end-effector frame E that the plant
 * computes in space (docs/RIG.md).
 *
 * A pure core: no LCM, no clock, no globals. Pieces, each usable alone
 * (and the file that holds it):
 *  - rig_fk / rig_ik_*: a 6-axis arm with an ortho-parallel shoulder and a
 *    spherical wrist (KUKA KR 16 class), closed-form IK with all 8 branches
 *    (rig_kin.c);
 *  - rig_map: PLANT_TRUTH's E and G in I -> E and G in the lab L (modes
 *    HOLD: B keeps the mockup still, A moves relative to it; FOLLOW: the
 *    scene is anchored in the lab once, B follows the target's drift), and
 *    the flange targets for them (rig_map.c);
 *  - rig_servo: an RSI-style joint position interface (4 ms cycle,
 *    transport delay, first or second order lag, rate and acceleration
 *    limits; rig_servo.c);
 *  - rig_comp: delay and lag compensation, the servo model's exact inverse
 *    applied to the poses predicted over the delay (rig_comp.c);
 *  - rig_sup: the safety supervisor between mapping and robots (rig_sup.c);
 *  - rig_t: all of it, one rig_step() per command cycle (rig.c).
 * The configuration is read in rig_config.c, the scripted approach is
 * rig_script.c, the picture draw.cpp.
 *
 * Joint angles are in the model's convention (docs/RIG.md, "Robot"): at
 * q = 0 the arm stands upright, q1 about the base z axis, q2 and q3 tilt the
 * upper arm and forearm forward, q4-q6 the Z-Y-Z wrist. */
#pragma once

#include <glib.h>
#include <stdint.h>
#include <stdio.h>

#include "common/hil_config.h"
#include "common/hil_math.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RIG_NJ 6
#define RIG_NSOL 8

/* Status codes (0 ok). */
#define RIG_OK 0
#define RIG_EINVAL (-1)
#define RIG_EUNREACHABLE (-2) /* no geometric solution */
#define RIG_ELIMITS (-3)      /* solutions exist, none within the joint limits */

/* ---- robot ---------------------------------------------------------------- */

typedef struct rig_robot {
    /* m: shoulder axis offset a1 (radial) and height c1 above the base,
     * upper arm c2, elbow offset a2 (perpendicular to the forearm), forearm
     * c3 (elbow to wrist centre), c4 wrist centre to flange. */
    double a1, a2, c1, c2, c3, c4;
    double q_min[RIG_NJ], q_max[RIG_NJ]; /* rad */
    double qd_max[RIG_NJ];               /* rad/s */
    double qdd_max[RIG_NJ];              /* rad/s^2 */
} rig_robot_t;

/* Points of the arm for pictures and clearance: base, shoulder, elbow,
 * wrist centre, flange (in the robot's base frame). */
#define RIG_NPTS 5

/* Flange F in the base frame: T_bF(q). */
hil_xform_t rig_fk(const rig_robot_t *r, const double q[RIG_NJ]);
void rig_fk_points(const rig_robot_t *r, const double q[RIG_NJ], hil_vec3_t pts[RIG_NPTS]);

/* Every geometric solution of T_bF (up to 8: shoulder front/back x elbow
 * up/down x wrist flip), each angle moved by whole turns to lie nearest
 * q_ref (limits are not applied here). At a wrist singularity (q5 = 0) q4
 * is taken from q_ref. Returns the count, 0 when out of reach. */
int rig_ik_all(const rig_robot_t *r, hil_xform_t T_bF, const double q_ref[RIG_NJ], double sol[RIG_NSOL][RIG_NJ]);

/* 1 when every joint lies within [q_min + margin, q_max - margin]. */
int rig_within_limits(const rig_robot_t *r, const double q[RIG_NJ], double margin);

/* The solution within the limits nearest q_ref (sum of squared joint
 * differences): RIG_OK, RIG_EUNREACHABLE or RIG_ELIMITS. */
int rig_ik_nearest(const rig_robot_t *r, hil_xform_t T_bF, const double q_ref[RIG_NJ], double q_out[RIG_NJ]);

/* Read a robot file (config/rig/kr16.ini: [geometry], [limits]); checks
 * the geometry (positive lengths, min < max, positive rates). 0 or -1. */
int rig_robot_load(hil_config_t *cfg, rig_robot_t *r, GError **err);

/* ---- servo (RSI-style) ----------------------------------------------------- */

#define RIG_DELAY_MAX 256 /* cycles of transport delay */

typedef struct rig_servo_config {
    double cycle;   /* s, command cycle (0.004) */
    double delay;   /* s, transport delay, a whole number of cycles */
    int order;      /* 0: no lag, 1: first order, 2: second order */
    double tau;     /* s, first-order time constant */
    double omega_n; /* rad/s, second-order natural frequency */
    double zeta;    /* second-order damping ratio */
    int compensate; /* 1: the rig commands the poses predicted over the delay through the lag's inverse (rig_comp) */
} rig_servo_config_t;

typedef struct rig_servo {
    rig_servo_config_t cfg;
    const rig_robot_t *robot;
    int ndelay, head;
    double fifo[RIG_DELAY_MAX][RIG_NJ];
    double q[RIG_NJ], qd[RIG_NJ]; /* actual joints */
} rig_servo_t;

/* At rest at q0; the delay line is filled with q0. robot must outlive s. */
void rig_servo_init(rig_servo_t *s, const rig_servo_config_t *cfg, const rig_robot_t *robot, const double q0[RIG_NJ]);
/* One cycle: q_cmd enters the delay line, the joints follow the delayed
 * command through the lag, never beyond the robot's rate and acceleration
 * limits. */
void rig_servo_step(rig_servo_t *s, const double q_cmd[RIG_NJ]);
/* The transport delay in whole cycles (as rig_servo_init() takes it). */
int rig_servo_ndelay(const rig_servo_config_t *cfg);

/* ---- delay and lag compensation (rig_comp.c; docs/RIG.md, "Delay compensation") ---- */

#define RIG_COMP_NS 3 /* samples of the wanted trajectory one command needs (second order) */

/* The exact inverse of rig_servo_step()'s lag, unsaturated: the delayed
 * reference r_k = sum_i w[i] x_{k-i} (i < returned count, sum w = 1) makes
 * the joints pass through x_k at every cycle k once they did at the cycles
 * before. Order 0: r = x_k; order 1 (a = exp(-cycle / tau)):
 * r = (x_k - a x_{k-1}) / (1 - a) = x_k + tau' (x_k - x_{k-1}) / cycle with
 * tau' = a cycle / (1 - a) (tau - cycle / 2 to second order); order 2 (the
 * servo's semi-implicit Euler step): r = x_{k-1} + (x_k - 2 x_{k-1} +
 * x_{k-2}) / (omega_n cycle)^2 + 2 zeta (x_{k-1} - x_{k-2}) / (omega_n
 * cycle), the discrete x + (2 zeta / omega_n) xdot + xddot / omega_n^2.
 * The command sent at cycle m is r_{m + ndelay}: it needs x at
 * t_m + delay - i cycle, i < count. Returns the count (1, 2 or 3). */
int rig_comp_weights(const rig_servo_config_t *cfg, double w[RIG_COMP_NS]);

/* Linear and angular accelerations of E and T, by finite differences of
 * two successive truth samples' velocities (PLANT_TRUTH carries no
 * accelerations); zero without a previous sample. */
typedef struct rig_truth_acc {
    hil_vec3_t ae_I, alphae_I; /* m/s^2, rad/s^2 */
    hil_vec3_t at_I, alphat_I;
} rig_truth_acc_t;

/* ---- the rig's configuration ------------------------------------------------ */

typedef enum rig_mode { RIG_MODE_HOLD = 0, RIG_MODE_FOLLOW = 1 } rig_mode_t;

typedef struct rig_sup_config {
    hil_vec3_t box_min, box_max; /* m, L: the cell; flanges, tool tip and G stay inside */
    double margin_m;             /* m, box and clearance margin for the braking path */
    double limit_margin;         /* rad, joint limit margin */
    double flange_speed_max;     /* m/s, each flange in L */
    double rate_frac;            /* fraction of qd_max a command may use */
    double clearance_min;        /* m, tool capsule to mockup capsule, outside the corridor */
    double tool_radius;          /* m, A's tool capsule (flange to E) */
    double mockup_radius;        /* m, B's mockup capsule (flange to G) */
    double corridor_radius;      /* m, capture corridor around G's approach axis +x_G */
    double corridor_length;      /* m, from G along +x_G */
    double corridor_depth;       /* m, how far E may pass G into the mockup along -x_G */
    double jump_m, jump_rad;     /* per truth sample: larger changes of E or G are jumps */
    double truth_timeout;        /* s, watchdog on PLANT_TRUTH */
    double align_frac;           /* fraction of the rate/acceleration limits used to align after reset */
} rig_sup_config_t;

typedef struct rig_config {
    rig_robot_t robot[2];    /* A, B */
    hil_xform_t T_Lb[2];     /* robot base A, B in L */
    double home[2][RIG_NJ];  /* rad: idle pose, and the IK branch seed */
    hil_xform_t T_FE;        /* A: end-effector tool E on the flange */
    hil_xform_t T_FG;        /* B: capture frame G of the mockup on the flange */
    hil_xform_t T_EC;        /* config/frames.ini [hand_eye] */
    hil_xform_t T_GM;        /* config/frames.ini [mockup] */
    hil_xform_t T_TG;        /* scenario [target] p_TG, q_TG */
    int64_t truth_period_us; /* us, scenario [plant] truth_rate_hz as a period (0: not known) */
    int robot_every;         /* [servo] robot_every: ROBOT_*_CMD/STATE every this many cycles */
    hil_xform_t T_LG0;       /* G's place in the lab at the start (and after a reset) */
    rig_mode_t mode;
    rig_servo_config_t servo;
    rig_sup_config_t sup;
} rig_config_t;

/* Load the rig: rig_path (config/rig/rig.ini), robot_path (both robots),
 * frames_path (hil_frames_load()), scenario_path (hil_scenario_load() of
 * [target] and [plant], for p_TG, q_TG and truth_rate_hz: the rhythm of
 * the PLANT_TRUTH the rig will get, for the lockstep wakes). Checks units, unit quaternions and that both robots reach
 * their start within limits. 0 or -1 with *err one line
 * "FILE:LINE: [group] key: ...". */
int rig_config_load(const char *rig_path, const char *robot_path, const char *frames_path, const char *scenario_path,
                    rig_config_t *cfg, GError **err);

/* Read the [servo] group of a rig file (cycle, delay, order, tau, omega_n,
 * zeta, compensate, robot_every; hil-rsi-robot takes its servo model from
 * it). 0 or -1 with *err. */
int rig_servo_config_read(hil_config_t *c, rig_servo_config_t *s, int *robot_every, GError **err);

/* Read a transform from keys p_KEY, q_KEY of group (quaternion within 1e-6
 * of unit). 0 or -1. */
int rig_config_xform(hil_config_t *c, const char *group, const char *p_key, const char *q_key, hil_xform_t *T,
                     GError **err);

/* ---- mapping ------------------------------------------------------------------ */

/* Where the space scene sits in the lab. */
typedef struct rig_anchor {
    hil_xform_t T_LI; /* FOLLOW: I in L */
} rig_anchor_t;

/* Anchor the scene so that G (= T_IG) sits at cfg->T_LG0 now. */
rig_anchor_t rig_anchor_at(const rig_config_t *cfg, hil_xform_t T_IG);
/* E and G in the lab from E and G in I; T_LE^-1 T_LG == T_IE^-1 T_IG in
 * both modes. */
void rig_map(const rig_config_t *cfg, const rig_anchor_t *a, hil_xform_t T_IE, hil_xform_t T_IG, hil_xform_t *T_LE,
             hil_xform_t *T_LG);
/* Flange targets in the robots' base frames for E and G in L. */
void rig_flange_targets(const rig_config_t *cfg, hil_xform_t T_LE, hil_xform_t T_LG, hil_xform_t T_bF[2]);

/* ---- supervisor ---------------------------------------------------------------- */

/* rig_fault_t.CODE_* (lcmtypes/rig_fault_t.lcm). */
enum {
    RIG_FAULT_NONE = 0,
    RIG_FAULT_INPUT_STALE = 1,
    RIG_FAULT_IK = 2,
    RIG_FAULT_JOINT_LIMIT = 3,
    RIG_FAULT_RATE = 4,
    RIG_FAULT_WORKSPACE = 5,
    RIG_FAULT_JUMP = 6,
    RIG_FAULT_FLANGE_SPEED = 7,
    RIG_FAULT_CLEARANCE = 8,
    RIG_FAULT_ACCEL = 9,
    RIG_FAULT_INPUT = 10, /* a target the supervisor got was not finite */
    RIG_FAULT_RSI = 11,   /* an RSI robot: lost, late, off its start pose, or a command out of its envelope */
};
const char *rig_fault_name(int code);

typedef enum rig_sup_state {
    RIG_SUP_IDLE = 0,     /* no target yet: hold */
    RIG_SUP_TRACKING = 1, /* forwarding targets */
    RIG_SUP_SAFE = 2,     /* fault latched: braking, then holding */
    RIG_SUP_ALIGNING = 3, /* after a reset: moving slowly to the targets */
} rig_sup_state_t;

typedef struct rig_sup {
    rig_sup_state_t state;
    double q[2][RIG_NJ], qd[2][RIG_NJ]; /* last forwarded command and its rate */
    double tgt[2][RIG_NJ];              /* last IK target (aligning: its rate is fed forward) */
    int have_tgt;
    /* rig_sup_step_joints(): the uncompensated targets of the last two cycles (ref_n of them) */
    double ref_q[2][RIG_NJ], ref_qd[2][RIG_NJ];
    int ref_n;
    int fault, fault_robot; /* latched */
    char fault_text[160];
    int64_t n_forwarded, n_refused;
} rig_sup_t;

/* Idle at the commands q0[2]. */
void rig_sup_init(rig_sup_t *s, const double (*q0)[RIG_NJ]);

/* The supervisor's view of the rig's geometry for commands q[2]: each
 * flange, the tool tip E and G in L, and the clearance (m, negative when
 * the capsules overlap; +inf inside the capture corridor). */
typedef struct rig_geom {
    hil_vec3_t flange_L[2], E_L, G_L;
    hil_xform_t T_LE, T_LG;
    double clearance;
    int in_corridor;
} rig_geom_t;
void rig_geom_eval(const rig_config_t *cfg, const double (*q)[RIG_NJ], rig_geom_t *g);

/* The commands y of joint j of robot r that pass the supervisor's joint
 * checks in this cycle (rate, acceleration, the command and its braking
 * point within the limits, from the last forwarded command): [*lo, *hi],
 * shrunk by a rounding margin; *lo > *hi when none does. */
void rig_sup_joint_bounds(const rig_sup_t *s, const rig_config_t *cfg, int r, int j, double *lo, double *hi);

/* One cycle. have_target: T_LE, T_LG are this cycle's targets (else the
 * supervisor holds or, tracking, faults). Fills q_out[2] with the commands
 * to forward (always safe: in limits, or braking within them). Returns the
 * fault code raised in this cycle (RIG_FAULT_NONE if none). A fault
 * latches: both robots brake at their acceleration limits and hold until
 * rig_sup_reset(). */
int rig_sup_step(rig_sup_t *s, const rig_config_t *cfg, int have_target, hil_xform_t T_LE, hil_xform_t T_LG,
                 double (*q_out)[RIG_NJ]);
/* The same cycle with joint targets instead of poses (the compensated
 * commands of rig_comp; rig_step() found them by IK): c[2] the commands
 * wanted, x[2] the uncompensated targets (the poses at this cycle's time).
 * Tracking: x goes through every check of rig_sup_step() from the x of
 * the cycles before (the reference faults where the uncompensated rig
 * would), and each joint's command is c limited to rig_sup_joint_bounds()
 * (the compensation's lead never makes a fault of its own). Aligning, the
 * supervisor aligns to c. Every check of rig_sup_step() applies to the
 * command sent as well. */
int rig_sup_step_joints(rig_sup_t *s, const rig_config_t *cfg, int have_target, const double (*c)[RIG_NJ],
                        const double (*x)[RIG_NJ], double (*q_out)[RIG_NJ]);
/* Raise a fault from outside (watchdog, jump on input). */
void rig_sup_fault(rig_sup_t *s, int code, int robot, const char *text);
/* Clear a latched fault once both robots are at rest: the supervisor then
 * aligns to the targets at align_frac of the limits and tracks. Returns 0,
 * or -1 (still braking, or nothing latched). */
int rig_sup_reset(rig_sup_t *s);

/* ---- the whole rig --------------------------------------------------------------- */

/* Truth the rig takes from PLANT_TRUTH. */
typedef struct rig_truth {
    int64_t utime;
    hil_vec3_t pe_I, ve_I, omegae_I;
    hil_quat_t q_IE;
    hil_vec3_t rt_I, vt_I, omegat_I;
    hil_quat_t q_IT;
} rig_truth_t;

/* Why a truth sample was refused (index of rig_t's counters). */
typedef enum rig_truth_reject {
    RIG_TRUTH_OK = 0,
    RIG_TRUTH_NONFINITE = 1,
    RIG_TRUTH_NONUNIT = 2, /* |q| off 1 by more than 1e-6 */
    RIG_TRUTH_JUMP = 3,    /* E or G moved more than jump_m / jump_rad since the last sample */
    RIG_TRUTH_REORDER = 4, /* not newer than the last accepted */
    RIG_TRUTH_NREJ = 5
} rig_truth_reject_t;
const char *rig_truth_reject_name(rig_truth_reject_t r);

typedef struct rig_out {
    double q_cmd[2][RIG_NJ];  /* rad, commands forwarded this cycle */
    double qd_cmd[2][RIG_NJ]; /* rad/s, their rate (feed-forward of robot_cmd_t) */
    double q[2][RIG_NJ];      /* rad, actual joints (after this cycle) */
    double qd[2][RIG_NJ];     /* rad/s */
    hil_xform_t T_bF[2];      /* actual flanges in the base frames */
    hil_xform_t T_LC, T_LM;   /* camera and tag bundle in L, from the actual joints */
    double track_err_m;       /* |p_EG actual - p_EG truth| at this cycle's time */
    double track_err_rad;     /* attitude error of the same */
    rig_sup_state_t state;
    int fault;              /* raised this cycle (RIG_FAULT_NONE if none) */
    int fault_robot;        /* 0 A, 1 B, -1 the rig */
    const char *fault_text; /* valid until the next rig call */
} rig_out_t;

/* Margins to the limits over a run. */
typedef struct rig_margins {
    double joint_min[2][RIG_NJ];     /* rad, smallest distance to a limit */
    double rate_peak[2][RIG_NJ];     /* rad/s, largest |qd| */
    double acc_peak[2][RIG_NJ];      /* rad/s^2, largest |qdd| */
    double flange_speed_peak[2];     /* m/s */
    double box_min;                  /* m, smallest distance of a checked point to the cell walls */
    double clearance_min;            /* m, outside the corridor (inf if always inside) */
    double err_m_peak, err_rad_peak; /* while tracking */
    int64_t cycles;
} rig_margins_t;

typedef struct rig rig_t;

/* The caller must call rig_destroy(). cfg is copied. NULL on no memory. */
rig_t *rig_create(const rig_config_t *cfg);
void rig_destroy(rig_t *rig);

/* A truth sample (from PLANT_TRUTH): RIG_TRUTH_OK, or why it was refused
 * (counted). A jump also raises RIG_FAULT_JUMP at the next step. */
rig_truth_reject_t rig_set_truth(rig_t *rig, const rig_truth_t *tr);

/* One command cycle at time t_us (every cfg->servo.cycle). The truth is
 * extrapolated to t_us with its velocities; older than truth_timeout, the
 * watchdog faults. With cfg->servo.compensate the commands are the
 * servo's inverse (rig_comp_weights()) of the joints for the poses
 * predicted to t_us + delay - i cycle (velocities and the accelerations of
 * rig_truth_acc_t), through rig_sup_step_joints(); the equivalence error
 * (rig_out_t.track_err_*) is measured as without. */
void rig_step(rig_t *rig, int64_t t_us, rig_out_t *out);

/* RSI (rig/rsi.h): the actual joints (rad) and rates of robot r as the
 * robot reported them, used by the next rig_step() instead of the
 * emulated servo's (RIG_STATE, ROBOT_*_STATE, margins). */
void rig_set_actual(rig_t *rig, int r, const double q[RIG_NJ], const double qd[RIG_NJ]);
/* Raise a fault from outside the core (the RSI link's rules): latched as
 * the supervisor's own (both robots brake and hold until a reset). */
void rig_raise_fault(rig_t *rig, int code, int robot, const char *text);
/* The joints both robots were placed at when tracking began (the start
 * pose an operator jogs them to): 1, or 0 before the placement. */
int rig_start_pose(const rig_t *rig, double (*q0)[RIG_NJ]);

/* Operator reset (RIG_RESET): see rig_sup_reset(); the FOLLOW anchor is set
 * again so that G returns to T_LG0. 0 or -1. */
int rig_reset(rig_t *rig);

const rig_config_t *rig_config(const rig_t *rig);
int64_t rig_truth_rejects(const rig_t *rig, rig_truth_reject_t r);
const rig_margins_t *rig_margins(const rig_t *rig);
/* Print the margins, one line per robot and quantity. */
void rig_margins_print(const rig_t *rig, FILE *f);

/* ---- a scripted capture approach (tests, benchmarks, --script) ------------------- */

/* A synthetic PLANT_TRUTH stream: the target (T) drifts at v_t without
 * turning; E starts 0.55 m in front of G (along +x_G, slightly off axis)
 * with its attitude 15 deg off G's and closes to 0.05 m from G, aligned,
 * with a smooth (3 s^2 - 2 s^3) profile over duration seconds, then holds
 * relative to G. Velocities by central differences. Pure function of t. */
typedef struct rig_script {
    double duration;   /* s */
    hil_vec3_t v_t;    /* m/s, target drift in I */
    hil_xform_t T_IT0; /* target at t = 0 */
    hil_xform_t T_TG;  /* capture frame G in T */
} rig_script_t;
rig_script_t rig_script_default(const rig_config_t *cfg);
void rig_script_truth(const rig_script_t *s, int64_t t_us, rig_truth_t *tr);

/* The picture's numbers for joints q[2] at time t (rig/draw.h). */
struct rig_draw_frame;
void rig_draw_frame_fill(const rig_config_t *cfg, double t, const double (*q)[RIG_NJ], struct rig_draw_frame *f);

#ifdef __cplusplus
}
#endif
