/* The generalized Jacobian of Umetani & Yoshida (IEEE Trans. Robot. Autom.
 * 5(3), 1989), from conservation of linear and angular momentum with the
 * link masses and inertias: an independent check of the model of
 * hil_model.h (Li, Wang, Liu 2016, Eq. 25-27) and of the plant's dynamics.
 *
 * Written on its own: the chain is walked here (positions and velocities by
 * forward recursion, joint to joint), nothing from hil_model.h is used.
 * Frames and conventions are those of hil_robot.h; every vector is in the
 * inertial frame I. Units SI. Status: 0 ok, negative HIL_GJ_E* otherwise.
 */
#pragma once

#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_GJ_EINVAL (-1)    /* bad size or non-finite input */
#define HIL_GJ_ESINGULAR (-2) /* the momentum matrix of the base is singular (massless base?) */

/* Full state of the free-floating robot. */
typedef struct hil_gj_state {
    hil_quat_t q_IB;          /* carrier attitude, B to I */
    hil_vec3_t r0_I;          /* m, carrier centroid */
    hil_vec3_t v0_I;          /* m/s, carrier centroid velocity */
    hil_vec3_t omega0_I;      /* rad/s, carrier angular velocity */
    double theta[HIL_NJ];     /* rad */
    double theta_dot[HIL_NJ]; /* rad/s */
} hil_gj_state_t;

/* Momentum of the whole system: *P_I = sum m_i v_i (kg m/s) and *L_g_I =
 * sum (I_i omega_i + m_i (r_i - r_g) x v_i), the angular momentum about the
 * system centroid (kg m^2/s). r_g_I (m) may be NULL. */
int hil_gj_momentum(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t *P_I, hil_vec3_t *L_g_I,
                    hil_vec3_t *r_g_I);

/* The base twist that momentum conservation allows for the joint rates of
 * *state: [P; L_g] = H_b [v0; omega0] + H_bm theta_dot solved for
 * (v0, omega0) given the momentum (P0_I, L0_I) (zero for a robot at rest
 * before the motion). The v0/omega0 fields of *state are ignored. */
int hil_gj_base_twist(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t L0_I,
                      hil_vec3_t *v0_I, hil_vec3_t *omega0_I);

/* End-effector velocity (*v_e_I, *omega_e_I) of the full generalized
 * Jacobian: the base twist of hil_gj_base_twist() and the joint rates of
 * *state carried to E. v0_I and omega0_I (the base twist used) may be NULL. */
int hil_gj_ee_velocity(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t L0_I,
                       hil_vec3_t *v_e_I, hil_vec3_t *omega_e_I, hil_vec3_t *v0_I, hil_vec3_t *omega0_I);

/* Linear momentum only: omega0 is taken from *state as given (e.g. a gyro
 * reading), v0 from P = P0_I alone, and the end-effector velocity follows.
 * With P0 = 0 this is what Eq. 27 of Li et al. computes. v0_I may be NULL. */
int hil_gj_ee_velocity_linear(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t *v_e_I,
                              hil_vec3_t *omega_e_I, hil_vec3_t *v0_I);

/* The generalized Jacobian J* (6 x n, row-major, [v_e; omega_e] = J* theta_dot
 * for zero momentum) at the configuration of *state. */
int hil_gj_jacobian(const hil_robot_t *robot, const hil_gj_state_t *state, double *J_star);

#ifdef __cplusplus
}
#endif
