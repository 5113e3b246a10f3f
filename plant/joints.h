/* Joint electronic simulator core (paper Section 4: "a joint electronic
 * simulator ... is used to simulate the robotic joint dynamics"), one
 * velocity servo per joint on a 25 ms control cycle (docs/JOINTS_GYRO.md).
 *
 * A plain C core: no LCM, no clock, no globals. Times are integer
 * microseconds passed in by the caller.
 *
 * Per cycle (joints_step):
 *   set point  <- JOINT_CMD rates slewed at accel_max, or a ramp to zero at
 *                 hold_decel while the command watchdog holds (no valid
 *                 command for watchdog_timeout) or the command's mode is
 *                 MODE_HOLD; clamped to theta_dot_max and, near an angle
 *                 limit, to the rate whose predicted stop (rate kept for
 *                 limit_latency, then braking at limit_decel) lands at the
 *                 limit less limit_margin.
 *   servo      <- per joint a PI on rate with set-point weight b giving an
 *                 acceleration demand, plus the set point's own
 *                 acceleration; torques tau = H*(theta) a + b(theta, w) +
 *                 friction feedforward, H* the joint-space inertia of the
 *                 free-floating arm and b its velocity-product torques, so
 *                 the joints are decoupled; at the torque limits the whole
 *                 demand is scaled down (coordinated) and the integrators
 *                 hold (anti-windup).
 *   friction   <- regularised Coulomb + viscous loss inside the joint,
 *                 subtracted from the motor torque before it reaches the
 *                 plant (the plant has no joint friction); it can stop a
 *                 joint but never reverse it.
 *   no truth   <- no torque command at all (out.brake): the plant's joint
 *                 brakes hold the arm (plant_set_safety()).
 *
 * Typical use:
 *   joints_t *j = joints_create(&cfg, &robot, seed);
 *   joints_set_truth(j, now, &truth);          // on PLANT_TRUTH
 *   joints_set_command(j, now, rates, mode);   // on a valid JOINT_CMD
 *   joints_step(j, now, &out);                 // every cfg.dt
 *   joints_destroy(j);
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"
#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

#define JOINTS_MODE_RATE 0 /* joint_cmd_t.MODE_RATE */
#define JOINTS_MODE_HOLD 1 /* joint_cmd_t.MODE_HOLD */

/* joints_check_*() results: the shared reasons (common/hil_valid.h), which
 * the process passes straight to the node's reject counters. */
#define JOINTS_INPUT_OK HIL_ACCEPT
#define JOINTS_INPUT_NONFINITE HIL_REJECT_NONFINITE
#define JOINTS_INPUT_RANGE HIL_REJECT_RANGE

typedef struct joints_joint_config {
    double kt;              /* N m/A, motor torque constant */
    double current_max;     /* A, motor current limit */
    double gear_ratio;      /* N, motor rate / joint rate */
    double gear_efficiency; /* eta in (0, 1] */
    double tau_max;         /* N m, joint torque limit eta N kt current_max (derived on load) */
    double coulomb;         /* N m, Coulomb friction at the joint output */
    double viscous;         /* N m s/rad, viscous friction at the joint output */
    double inertia_extra;   /* kg m^2, added to the link inertia the servo is scheduled on */
    long encoder_bits;      /* angle encoder resolution, counts per turn = 2^bits */
    double rate_noise;      /* rad/s, 1 sigma white noise on the measured rate */
} joints_joint_config_t;

typedef struct joints_config {
    double dt;               /* s, control cycle T (paper: 25 ms) */
    double alpha;            /* kp T / J, normalised proportional gain */
    double beta;             /* ki T^2 / J, normalised integral gain */
    double setpoint_weight;  /* b in u = kp (b r - w) + ki int(r - w) */
    double friction_ff;      /* fraction of the modelled friction at the set point fed forward */
    double friction_stop;    /* share of a joint's rate friction may take away in one cycle, (0, 1] */
    double accel_max;        /* rad/s^2, set point slew limit (command changes become ramps) */
    double watchdog_timeout; /* s, no valid command for longer -> hold */
    double hold_decel;       /* rad/s^2, set point ramp to zero under watchdog or MODE_HOLD */
    double truth_timeout;    /* s, PLANT_TRUTH older than this -> zero torque */
    double limit_decel;      /* rad/s^2, braking deceleration assumed before an angle limit */
    double limit_margin;     /* rad, stop this far inside theta_min / theta_max */
    double limit_latency;    /* s, time a joint keeps its rate before braking: truth age + cycle + servo lag */
    double cmd_rate_reject;  /* rad/s, |command| above this is rejected (not clamped) */
    joints_joint_config_t joint[HIL_NJ];
} joints_config_t;

/* Read the [servo], [watchdog], [limits] and [jointN] groups of cfg into
 * *out (config/joints.ini documents every key). Does not call
 * hil_config_finish(). Returns 0, or -1 with *err set (one line). */
int joints_config_load(hil_config_t *cfg, joints_config_t *out, GError **err);

/* The one loader of a joint simulator file (config/joints.ini), for
 * hil-joints and hil-identdesign: joints_config_load() and no other key or
 * group. 0, or -1 with *err set (one line). */
int joints_config_read(const char *path, joints_config_t *out, GError **err);

typedef struct joints joints_t;

/* Plant truth the simulator needs, as received. */
typedef struct joints_truth {
    int64_t utime;            /* us, sample time of the truth */
    double theta[HIL_NJ];     /* rad */
    double theta_dot[HIL_NJ]; /* rad/s */
} joints_truth_t;

typedef struct joints_output {
    double tau[HIL_NJ];            /* N m, to the plant (motor torque less friction) */
    double tau_motor[HIL_NJ];      /* N m, servo output at the joint side, before friction */
    double theta_meas[HIL_NJ];     /* rad, encoder-quantised angle */
    double theta_dot_meas[HIL_NJ]; /* rad/s, rate with noise (what the servo uses) */
    double theta_dot_sp[HIL_NJ];   /* rad/s, set point in force after watchdog and limits */
    double inertia[HIL_NJ];        /* kg m^2, J_i the gains were scheduled on */
    int64_t truth_utime;           /* us, sample time of the truth used (0: none) */
    int truth_ok;                  /* 0: no fresh truth: no torque command (brake = 1) */
    int brake;                     /* 1: send no JOINT_TORQUE, so that the plant's joint brakes hold */
    int watchdog;                  /* 1 while no valid command within watchdog_timeout */
    int hold;                      /* 1 while the last command was MODE_HOLD */
    uint32_t flags_rate;           /* bit i: set point clamped at theta_dot_max */
    uint32_t flags_angle;          /* bit i: set point clamped by an angle limit's braking distance */
    uint32_t flags_torque;         /* bit i: servo output saturated at tau_max */
} joints_output_t;

/* Create the simulator for robot (its joint limits and link inertias are
 * copied). seed makes the rate noise repeatable. Returns NULL on a bad
 * config (non-positive dt, ...). The caller must call joints_destroy(). */
joints_t *joints_create(const joints_config_t *cfg, const hil_robot_t *robot, uint64_t seed);
void joints_destroy(joints_t *j);

/* Validate a command before joints_set_command(): JOINTS_INPUT_OK, or
 * _NONFINITE, or _RANGE (a rate above cmd_rate_reject, an unknown mode).
 * Rates between theta_dot_max and cmd_rate_reject are accepted and clamped. */
hil_reject_t joints_check_command(const joints_t *j, const double theta_dot_d[HIL_NJ], int mode);
/* A valid command received at now_us (re-arms the watchdog). */
void joints_set_command(joints_t *j, int64_t now_us, const double theta_dot_d[HIL_NJ], int mode);

/* Validate truth: finite, |theta| <= 4 pi, |theta_dot| <= 10 rad/s. */
hil_reject_t joints_check_truth(const joints_truth_t *t);
/* Truth received at now_us (its age is judged from now_us, so producer
 * and consumer clocks need not agree). */
void joints_set_truth(joints_t *j, int64_t now_us, const joints_truth_t *t);

/* One control cycle at now_us: fills *out; out->tau holds for cfg.dt. */
void joints_step(joints_t *j, int64_t now_us, joints_output_t *out);

/* Composite inertia about joint i's axis (0-based) of links i+1..n with
 * the joints beyond locked, fixed carrier, at angles theta: the diagonal of
 * the fixed-base joint-space mass matrix. kg m^2. */
double joints_axis_inertia(const hil_robot_t *robot, const double theta[HIL_NJ], int i);

/* The free-floating joint-space inertia H* (row-major 6 x 6, kg m^2) at
 * angles theta: H_mm - H_bm^T H_bb^-1 H_bm of the whole robot's mass
 * matrix in u = (v0, omega0, theta_dot), i.e. tau = H* theta_ddot for
 * the arm with the carrier floating free, at rest (no velocity terms).
 * Returns 0, or -1 if the robot's mass matrix is not positive definite. */
int joints_mass_matrix(const hil_robot_t *robot, const double theta[HIL_NJ], double H[HIL_NJ * HIL_NJ]);

/* The velocity-product joint torques b (N m) of the free-floating arm with
 * zero total momentum (it starts at rest and only internal forces act):
 * H* theta_ddot + b = tau with b = H*_dot theta_dot - 1/2 grad_theta
 * (theta_dot^T H* theta_dot), the Euler-Lagrange equations of the reduced
 * kinetic energy 1/2 theta_dot^T H*(theta) theta_dot (Routh reduction at
 * zero momentum), by central differences of joints_mass_matrix() (14 of
 * them). Returns 0, or -1 as joints_mass_matrix(). */
int joints_bias_torque(const hil_robot_t *robot, const double theta[HIL_NJ], const double theta_dot[HIL_NJ],
                       double b[HIL_NJ]);

/* Nominal settling of the servo in cycles to a 2 % band after a set-point
 * step: from the closed-loop poles of the discrete loop (integrator plant
 * with zero-order hold, J = J_i, no delay), ceil(ln 0.02 / ln |p|max).
 * A bound from the dominant pole, not a simulation. */
int joints_settle_cycles(const joints_config_t *cfg);

#ifdef __cplusplus
}
#endif
