/* What the controller's files share (controller.h is the public API): the
 * state struct ctl with its rings, and the functions one file defines and
 * another calls. Private to controller/: nothing outside it includes this
 * header.
 *
 * The files of the core:
 *   controller.c  configuration, frames and scenario loading, lifetime, the inputs and their history
 *   ctl_motion.c  the motion law: kinematics calculator (Eq. 28-29), motion controller (Eq. 33) with the
 *                 integral action, the manoeuvre's desired pose, the rates of a commanding cycle (Eq. 37)
 *   ctl_mode.c    the modes: input freshness and abort rules, the manoeuvre's phase, the capture dwell
 *                 window, ctl_cycle()
 *   ctl_est.c     the estimator glue: the gate on estimates, the mass properties in use, the estimator
 *                 in the loop
 *   ctl_check.c   the model-only approach and the pre-run scenario check (public API only)
 * (ctl_design.c, the identification design, is built on ctl_check_run().)
 */
#pragma once

#include "controller/controller.h"

#define US 1e-6
#define WIN_N 64  /* dwell window ring: 16 s at 4 Hz */
#define HIST_N 64 /* joint telemetry and gyro history: 1.6 s at 40 Hz, 0.64 s at 100 Hz */

typedef struct joint_sample {
    int64_t utime;
    double theta[HIL_NJ], theta_dot[HIL_NJ];
} joint_sample_t;

typedef struct gyro_sample {
    int64_t utime;
    hil_quat_t q_IB;
    hil_vec3_t omega_B;
} gyro_sample_t;

typedef struct win_sample {
    int64_t utime;
    hil_vec3_t dP_E, dPhi_E;
} win_sample_t;

struct ctl {
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    double m0_nom, gamma_nom;
    hil_vec3_t b0_nom_B, v_t_I;
    double gamma_est;
    hil_vec3_t b0_est_B;
    int have_est, est_refused;

    ctl_meas_t m;
    int gyro_valid;
    hil_vec3_t dP_E, dPhi_E;

    int mode, why, captured, started;
    int64_t t_first, t_inputs_ok;
    win_sample_t win[WIN_N];
    int win_head, win_count;
    joint_sample_t jh[HIST_N];
    gyro_sample_t gh[HIST_N];
    int jh_head, jh_count, gh_head, gh_count;
    int64_t integ_utime;         /* camera time of the last measurement integrated */
    hil_vec3_t v_i_I, omega_i_I; /* m/s, rad/s: Ki times the integrals of Delta P, Delta Phi */
    int man_started, man_done;   /* identification manoeuvre ([manoeuvre]) */
    int64_t man_t0;              /* us, its start: the first commanding cycle */
    double td_prev[HIL_NJ];      /* rad/s, the last commanded rates (zero while holding) */
};

/* ---- ctl_motion.c --------------------------------------------------------- */

/* The kinematics calculator of a cycle: *kin and R_IB from the gyro
 * attitude and the measured joint angles, Delta P and Delta Phi in I
 * (Eq. 28) into out and ctl->m. 0, or -1 when the kinematics fail. */
int ctl_kinematics(ctl_t *ctl, hil_kin_t *kin, hil_mat3_t *R_IB, ctl_output_t *out);

/* The rates of a commanding cycle after ctl_kinematics(): the error to G,
 * or while the manoeuvre runs (man, tm s after its start) to its D(t), the
 * integral action, Eq. 33 and Eq. 37, the manoeuvre's bounded rate step;
 * fills out's v_d, omega_d, v_i, omega_i, ik and theta_dot_d (and
 * ctl->td_prev). 0, or -1 when the command would not be finite. */
int ctl_command(ctl_t *ctl, const hil_kin_t *kin, hil_mat3_t R_IB, int man, double tm, ctl_output_t *out);

/* ---- ctl_est.c ------------------------------------------------------------ */

/* The mass properties in use in Eq. 37: the accepted estimate's
 * (ctl_estimate_in_use()) or the nominal ones. */
void ctl_mass_in_use(const ctl_t *ctl, double *gamma, hil_vec3_t *b0_B);
