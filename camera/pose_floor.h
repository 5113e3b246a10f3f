/* The least covariance a camera pose can have (issue 20: a forged
 * CAMERA_POSE with a tiny covariance must not outweigh the camera's own
 * model). hil-camera publishes cov = s2 (J^T J)^-1 (camera/pose.cpp), J
 * the Jacobian of the detected corners' distorted pixels with respect to
 * the pose's (phi_C, p_CM) at the published pose, s2 their per-coordinate
 * variance from the residuals, floored at CAMERA_POSE_VAR_PX_MIN. Every
 * detected corner is a corner of the bundle in front of the camera, so
 * with A = J_all^T J_all / CAMERA_POSE_VAR_PX_MIN over all of them
 * (a sum of more positive semi-definite terms, a smaller variance) every
 * covariance the camera can publish at that pose satisfies cov >= A^-1 in
 * the Loewner order: the eigenvalues of cov A are all at least 1.
 * docs/CAMERA.md "The covariance floor". */
#pragma once

#include "camera/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* px^2: camera/pose.cpp's floor on the per-coordinate variance of a corner
 * (0.01 px 1-sigma: a noise-free image does not claim a zero covariance). */
#define CAMERA_POSE_VAR_PX_MIN 1e-4

/* The pose's coordinate k perturbed by h: k < 3 a small left rotation
 * phi_C (axis k) of R, k >= 3 a shift of p along axis k - 3. One copy for
 * the camera's covariance (camera/pose.cpp) and the floor, whose Jacobians
 * must be the same. */
hil_xform_t camera_pose_perturb(hil_xform_t T, int k, double h);

/* A (6x6 row-major on (phi_C, p_CM)): the most information about the pose
 * T_CM the camera can have, J^T J / CAMERA_POSE_VAR_PX_MIN over every
 * corner of the bundle b in front of the camera, J by camera/pose.cpp's
 * central differences of camera_project(). Returns the number of corners
 * used (0: none in front, A = 0). */
int camera_pose_info_max(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T_CM, double *A);

/* The smallest eigenvalue of cov A (cov 6x6 row-major on (phi_C, p_CM),
 * A of camera_pose_info_max() at T_CM): at least 1 for every covariance
 * the camera publishes at T_CM, below 1 for one smaller than the camera
 * can have in some direction. NAN when cov is not finite, -1 when it is
 * not symmetric positive definite (no camera covariance is). */
double camera_pose_cov_ratio(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T_CM,
                             const double *cov);

/* What a receiver needs for the floor: [camera] of a camera config
 * (camera.ini or hil-calibrate's output; its other groups are hil-camera's
 * business, a group no camera config has is an error) and the bundle file.
 * 0, or -1 with *err one line naming file, line and key. */
int camera_pose_floor_load(const char *camera_path, const char *bundle_path, camera_intrinsics_t *K, camera_bundle_t *b,
                           GError **err);

#ifdef __cplusplus
}
#endif
