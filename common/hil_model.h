/* The space-robot model of Li, Wang, Liu (Sensors 2016, 16, 1383),
 * Section 2 and Section 3.3: the arm seen as a ground-fixed "service"
 * manipulator on a "carrier" manipulator that moves the base (Eq. 1-27),
 * the end-effector angular rate (Eq. 34-35), the 6 x n system of Eq. 36 and
 * its inverse kinematics (Eq. 37), and the two velocities the estimator of
 * Section 3.4 works with (Eq. 43, Eq. 46).
 *
 * Every vector and matrix here is in the inertial frame I unless its name
 * says otherwise (b0_B is in the carrier frame B). Units SI: m, kg, rad,
 * m/s, rad/s. Jacobians are row-major double arrays as in hil_linalg.h:
 * a 3 x n matrix has element (r, c) at J[r * n + c], n = robot->n.
 *
 * The mass properties gamma and b0 are arguments of every velocity function
 * rather than fields of the kinematics: the controller evaluates the model
 * with its estimates (gamma_hat, b0_hat), the tests with the true values.
 * b0 enters only the explicit b0 terms of Eq. 25/27; L_ie (i >= 1) and
 * L_hat_ie (i >= 1) do not depend on it. Eq. 25/27 hold when the system's
 * linear momentum is zero (r_g fixed, Eq. 5).
 *
 * Status: 0 ok, negative HIL_MODEL_E* otherwise. No function allocates.
 */
#pragma once

#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_MODEL_EINVAL (-1)  /* bad size or non-finite input */
#define HIL_MODEL_ELINALG (-2) /* the linear algebra failed (should not happen for finite input) */

/* Kinematics of one configuration (base attitude R_IB, base centroid r0,
 * joint angles theta), filled by hil_kin_compute(). Index i is the link:
 * 0 the carrier, 1..n the arm. Everything in I. */
typedef struct hil_kin {
    int n;                           /* joints */
    double M;                        /* kg, total mass (Eq. 4) */
    double M_m;                      /* kg, arm mass (Eq. 23) */
    double gamma;                    /* 1/kg, -1/M of the robot given (Eq. 7) */
    double m_out[HIL_NJ + 2];        /* kg, sum_{k=i}^{n} m_k (m_out[n+1] = 0) */
    hil_mat3_t R[HIL_NJ + 1];        /* R_I_i; R[0] = R_IB */
    hil_mat3_t R_IE;                 /* end-effector attitude R_I_n R(q_6E) */
    hil_vec3_t a[HIL_NJ + 1];        /* m, a_i; a[0] = 0 */
    hil_vec3_t b[HIL_NJ + 1];        /* m, b_i; b[0] = b0_I = R_IB b0_B */
    hil_vec3_t k[HIL_NJ + 1];        /* unit joint axis k_i; k[0] = 0 */
    hil_vec3_t a_hat[HIL_NJ + 1];    /* kg m, a_hat_i (Eq. 7); a_hat[0] = 0 */
    hil_vec3_t b_hat[HIL_NJ + 1];    /* kg m, b_hat_i (Eq. 7); b_hat[0] = M_m b0, b_hat[n] = 0 */
    hil_vec3_t r[HIL_NJ + 1];        /* m, link centroid r_i (Eq. 3); r[0] = r0 */
    hil_vec3_t p[HIL_NJ + 2];        /* m, position of joint i; p[0] = r0, p[n+1] = P_e */
    hil_vec3_t P_e;                  /* m, end-effector position (Eq. 1) */
    hil_vec3_t L_ie[HIL_NJ + 1];     /* m, joint i to end-effector (Eq. 16); L_ie[0] = L_0e = b0 + L_1e */
    hil_vec3_t L_hat_ie[HIL_NJ + 1]; /* kg m, Eq. 21; L_hat_ie[0] = M_m b0 + L_hat_1e */
} hil_kin_t;

/* Fill *kin for the robot at base attitude R_IB, base centroid r0_I and
 * joint angles theta[robot->n]. The robot's m[], a[], b[] (b[0] = b0_B) and
 * k[] are used as given. HIL_MODEL_EINVAL for n outside 1..HIL_NJ or
 * non-finite input. */
int hil_kin_compute(const hil_robot_t *robot, hil_mat3_t R_IB, hil_vec3_t r0_I, const double *theta, hil_kin_t *kin);

/* As hil_kin_compute(), with the base centroid placed so that the system
 * centroid is at r_g_I (Eq. 8: r0 = P_e' = r_g + gamma L_hat_0e). */
int hil_kin_compute_from_rg(const hil_robot_t *robot, hil_mat3_t R_IB, hil_vec3_t r_g_I, const double *theta,
                            hil_kin_t *kin);

/* System centroid r_g (Eq. 2), m. */
hil_vec3_t hil_kin_centroid(const hil_kin_t *kin);

/* r0 from the system centroid r_g written out as the double sums of Eq. 5
 * (the same point as Eq. 8, computed independently of L_hat_ie), m. */
hil_vec3_t hil_kin_r0_from_rg_eq5(const hil_kin_t *kin, hil_vec3_t r_g_I);

/* r0 from r_g through the carrier manipulator, Eq. 8: r_g + gamma L_hat_0e, m. */
hil_vec3_t hil_kin_r0_from_rg_eq8(const hil_kin_t *kin, hil_vec3_t r_g_I);

/* ---- Jacobians (Eq. 17, 24, 35) ------------------------------------------ */

/* J_m = [k_1 x L_1e ... k_n x L_ne] (Eq. 17), 3 x n, m. */
void hil_model_J_m(const hil_kin_t *kin, double *J_m);
/* J_r = -L_1e~ (Eq. 17), m. */
hil_mat3_t hil_model_J_r(const hil_kin_t *kin);
/* J_hat_m = [k_1 x L_hat_1e ... k_n x L_hat_ne] (Eq. 24), 3 x n, kg m. */
void hil_model_J_hat_m(const hil_kin_t *kin, double *J_hat_m);
/* J_hat_r = -L_hat_1e~ (Eq. 24), kg m. */
hil_mat3_t hil_model_J_hat_r(const hil_kin_t *kin);
/* J_omega = [k_1 ... k_n] (Eq. 35), 3 x n. */
void hil_model_J_omega(const hil_kin_t *kin, double *J_omega);

/* ---- velocities ---------------------------------------------------------- */

/* v_eo = J_m theta_dot (Eq. 26), m/s. */
hil_vec3_t hil_model_v_eo(const hil_kin_t *kin, const double *theta_dot);
/* v_ec = J_hat_m theta_dot (Eq. 26), kg m/s. */
hil_vec3_t hil_model_v_ec(const hil_kin_t *kin, const double *theta_dot);

/* End-effector linear velocity by the matrix form of Eq. 25:
 * [J_r + gamma J_hat_r - (1 + gamma M_m) b0~] omega0 + (J_m + gamma J_hat_m) theta_dot. */
hil_vec3_t hil_model_v_e_eq25(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                              hil_vec3_t omega0_I);

/* The same by the vector form of Eq. 27:
 * v_eo + omega0 x L_1e + gamma (v_ec + omega0 x L_hat_1e) + omega0 x b0 + gamma M_m omega0 x b0. */
hil_vec3_t hil_model_v_e_eq27(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                              hil_vec3_t omega0_I);

/* End-effector angular velocity omega0 + J_omega theta_dot (Eq. 34), rad/s. */
hil_vec3_t hil_model_omega_e(const hil_kin_t *kin, const double *theta_dot, hil_vec3_t omega0_I);

/* v_hat(b0) = v_ec + omega0 x L_hat_1e + M_m omega0 x b0 (Eq. 43), kg m/s:
 * the derivative of Eq. 27 with respect to gamma (Eq. 42, 44). */
hil_vec3_t hil_model_v_hat(const hil_kin_t *kin, hil_vec3_t b0_I, const double *theta_dot, hil_vec3_t omega0_I);

/* omega_hat(gamma) = (1 + M_m gamma) omega0 (Eq. 46), rad/s: Eq. 27 changes
 * with b0 as omega_hat~ (Eq. 45, 47). */
hil_vec3_t hil_model_omega_hat(const hil_kin_t *kin, double gamma, hil_vec3_t omega0_I);

/* ---- the system of Eq. 36 and its inverse (Eq. 37) ------------------------ */

/* Eq. 36: [v_e; omega_e] = J_base omega0 + J_theta theta_dot with
 * J_theta = [J_m + gamma J_hat_m; J_omega] (6 x n) and
 * J_base = [J_r + gamma J_hat_r - (1 + gamma M_m) b0~; E] (6 x 3). Either
 * output may be NULL. */
void hil_model_eq36(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, double *J_theta, double *J_base);

/* The forward map of Eq. 36: (theta_dot, omega0) -> (v_e, omega_e). */
void hil_model_forward(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                       hil_vec3_t omega0_I, hil_vec3_t *v_e_I, hil_vec3_t *omega_e_I);

#define HIL_MODEL_IK_DAMPED (1u << 0)       /* sigma_min < sigma_threshold: damped least squares */
#define HIL_MODEL_IK_RATE_LIMITED (1u << 1) /* the rates were scaled down to honour theta_dot_max */

typedef struct hil_model_ik_opts {
    /* Damping starts when the smallest singular value of J_theta drops below
     * this (the rows mix m and 1, so the value is in m for a unit-length
     * mix; 0 turns damping off). */
    double sigma_threshold;
    /* Damping factor at sigma_min = 0; lambda^2 = (1 - (s/s0)^2) lambda_max^2
     * for s < s0 (Nakamura & Hanafusa 1986, Maciejewski & Klein 1988). */
    double lambda_max;
    /* rad/s per joint, or NULL for no limits. When some |theta_dot_i| exceeds
     * its limit, the whole vector is scaled by one factor (direction kept). */
    const double *theta_dot_max;
} hil_model_ik_opts_t;

typedef struct hil_model_ik_info {
    double sigma_min;      /* smallest singular value of J_theta */
    double sigma_max;      /* largest */
    double manipulability; /* sqrt(det(J_theta J_theta^T)) (product of the singular values; 0 for n < 6) */
    double lambda;         /* damping used, 0 when undamped */
    double scale;          /* factor applied for the rate limits, 1 when none */
    unsigned flags;        /* HIL_MODEL_IK_* */
} hil_model_ik_info_t;

/* Defaults: sigma_threshold 0.02, lambda_max 0.05, no rate limits. */
void hil_model_ik_opts_default(hil_model_ik_opts_t *opts);

/* Eq. 37: the joint rates theta_dot_d[n] that give the commanded
 * (v_d, omega_d) with the base turning at the measured omega0_bar, for the
 * model evaluated with (gamma, b0_I). opts may be NULL (defaults); info may
 * be NULL. For finite input the output is finite. HIL_MODEL_EINVAL (and
 * theta_dot_d zeroed) for non-finite input. */
int hil_model_ik(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, hil_vec3_t v_d_I, hil_vec3_t omega_d_I,
                 hil_vec3_t omega0_bar_I, const hil_model_ik_opts_t *opts, double *theta_dot_d,
                 hil_model_ik_info_t *info);

#ifdef __cplusplus
}
#endif
