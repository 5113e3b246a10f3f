/* The space robot: carrier satellite (link 0) and an n-joint arm, loaded
 * from a robot config file (config/robot/table1.ini holds the paper's
 * Table 1). Pure data; the paper's kinematics live in hil_model.h.
 *
 * Frames (docs/NOTATION.md): link i has its frame at joint i; at theta = 0
 * every link frame is parallel to the carrier frame B, and
 * R_I_i = R_I_(i-1) * Rot(k_i, theta_i). a_i, b_i and k_i are constant in
 * the link-i frame; b[0] = b0_B is the carrier centroid to joint 1, in B.
 */
#pragma once

#include <glib.h>

#include "common/hil_math.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_NJ 6 /* joints of the arm; the LCM types fix it at 6 too */

typedef struct hil_robot {
    int n;                        /* number of joints, HIL_NJ */
    double m[HIL_NJ + 1];         /* kg, mass of link i; m[0] the carrier */
    hil_mat3_t I[HIL_NJ + 1];     /* kg m^2, inertia of link i about its centroid, in link-i frame */
    hil_vec3_t a[HIL_NJ + 1];     /* m, joint i to centroid of link i, link-i frame; a[0] = 0 */
    hil_vec3_t b[HIL_NJ + 1];     /* m, centroid of link i to joint i+1, link-i frame; b[0] = b0_B */
    hil_vec3_t k[HIL_NJ + 1];     /* unit axis of joint i, link-i frame; k[0] unused */
    double theta_min[HIL_NJ];     /* rad, joint angle limits */
    double theta_max[HIL_NJ];     /* rad */
    double theta_dot_max[HIL_NJ]; /* rad/s, joint rate limit */
    hil_quat_t q_6E;              /* end-effector frame E relative to the link-6 frame */
    hil_vec3_t size_B;            /* m, edges of the carrier body's bounding box along x, y, z of B: its
                                   * centroid is inside and joint 1 on it, so |b0_B| <= size_B per axis */
} hil_robot_t;

/* 1 when b0_B fits the carrier's geometric envelope: finite and
 * |b0_B_i| <= size_B_i on every axis (centroid and joint 1 both lie in the
 * carrier's bounding box). */
int hil_robot_b0_in_envelope(const hil_robot_t *robot, hil_vec3_t b0_B);

/* Load a robot config file into *robot. Returns 0, or -1 with *err set to
 * one line naming file, line, group, key and what was expected (unknown
 * keys and missing keys are errors too). */
int hil_robot_load(const char *path, hil_robot_t *robot, GError **err);

/* Replace the carrier's mass and centroid (b0_B) by other values, e.g. the
 * nominal ones of Eq. 58 that the controller starts from. */
void hil_robot_set_base(hil_robot_t *robot, double m0, hil_vec3_t b0_B);

/* The same, for a carrier of the robot's size and mass distribution at
 * mass m0: its inertia I[0] scaled by m0 / the robot's m0 (I = k m s^2 with
 * the same k and s; the shipped scenarios' [truth] inertia is Table 1's so
 * scaled). For a model of a carrier whose inertia is not known (the pre-run
 * check, hil-identdesign): b0 is seen only through the carrier's rotation
 * under the arm's reaction, which its inertia sets. */
void hil_robot_set_base_scaled(hil_robot_t *robot, double m0, hil_vec3_t b0_B);

/* M_m, the total mass of the arm (Eq. 23), kg. */
double hil_robot_arm_mass(const hil_robot_t *robot);

/* M, the total mass of carrier and arm (Eq. 4), kg. */
double hil_robot_total_mass(const hil_robot_t *robot);

/* gamma = -1 / M (Eq. 7), 1/kg. */
double hil_robot_gamma(const hil_robot_t *robot);

#ifdef __cplusplus
}
#endif
