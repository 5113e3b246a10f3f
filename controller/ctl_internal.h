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
    /* dead reckoning's reference (ctl_dead_reckon()): the first cycle that
     * used the camera measurement of dr_utime, its configuration and the
     * relative pose it gave */
    int dr_have;
    int64_t dr_utime, dr_t_us;
    double dr_theta[HIL_NJ];
    hil_quat_t dr_q_IB;
    hil_vec3_t dr_dP_I;
    hil_mat3_t dr_R_IG;
    /* pose plausibility (ctl_plaus.c, estimator/est_plaus.h): its config and the last accepted pose */
    est_plaus_t pl;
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

/* Dead reckoning (ctl_motion.c). After ctl_kinematics() of a cycle with a
 * fresh camera measurement: keep it as the reference (once per
 * measurement). With a stale one: the relative pose now from the
 * reference, written into out->dP_I and out->dPhi_I; -1 without a
 * reference or a finite result. The attitude needs no mass properties
 * (the gyro's and the joints' R_IE, the target not turning); the position
 * is where the carrier's m0 and b0 enter: with zero linear momentum the
 * system centroid stays put, so P_e - r_g is a function of the
 * configuration and of m0, b0 (Eq. 8, hil_kin_compute_from_rg()), and E's
 * displacement since the reference is its change, evaluated with the mass
 * properties in use; the target moves at v_t. */
void ctl_dead_reckon_ref(ctl_t *ctl, const hil_kin_t *kin, int64_t now_us, const ctl_output_t *out);
int ctl_dead_reckon(ctl_t *ctl, const hil_kin_t *kin, int64_t now_us, ctl_output_t *out);

/* ---- ctl_est.c ------------------------------------------------------------ */

/* The mass properties in use in Eq. 37: the accepted estimate's
 * (ctl_estimate_in_use()) or the nominal ones. */
void ctl_mass_in_use(const ctl_t *ctl, double *gamma, hil_vec3_t *b0_B);
