/* Calibration error as a lab has it (issue 19, item 2): the camera's true
 * intrinsics, its true mount on robot A's flange and the tag bundle's true
 * placement on the mockup differ from what the pose estimator is told
 * (config/camera/camera.ini [camera], config/frames.ini [hand_eye] and
 * [mockup]) by amounts drawn once per run from the seed, with the 1 sigma
 * values of [calibration_error] (config/camera/calib_error.ini,
 * docs/CAMERA.md "Calibration error"). Pure: no LCM, no clock, no globals.
 *
 * What renders the image is the truth; what estimates keeps the nominal.
 * The rig publishes C and M where its nominal mounts put them (RIG_STATE);
 * the true camera frame C' and bundle frame M' are D_C = T_CC' and
 * D_M = T_MM' away from them, so the camera renders
 *   T_C'M' = D_C^-1 T_CM D_M
 * with the true intrinsics, and measures with the told ones. */
#pragma once

#include <stdint.h>
#include <stdio.h>

#include <glib.h>

#include "camera/camera.h"
#include "common/hil_config.h"
#include "common/hil_math.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The group of the run directory's manifest.ini (and of the config file). */
#define CAMERA_CALERR_GROUP "calibration_error"

/* [calibration_error]: on or off, and the 1 sigma of each drawn error
 * (each axis, each coefficient drawn on its own, zero mean, Gaussian). */
typedef struct camera_calerr_cfg {
    int enabled;
    double sigma_f_rel;                            /* fx and fy, relative */
    double sigma_c_px;                             /* px, cx and cy */
    double sigma_k1, sigma_k2, sigma_p1, sigma_p2; /* OpenCV distortion coefficients */
    double sigma_hand_eye_m, sigma_hand_eye_rad;   /* per axis: the camera on the flange, in C */
    double sigma_mockup_m, sigma_mockup_rad;       /* per axis: the bundle on the mockup, in M */
} camera_calerr_cfg_t;

/* One run's draw. Off: K_true == K_told and zero mount errors. */
typedef struct camera_calerr {
    int enabled;
    uint64_t seed;              /* the camera's --seed the draw came from */
    camera_intrinsics_t K_told; /* what the pose estimator is told */
    camera_intrinsics_t K_true; /* what renders the image */
    hil_vec3_t dp_C, dphi_C;    /* m, rad: D_C = {exp(dphi_C), dp_C}, the true camera C' in C */
    hil_vec3_t dp_M, dphi_M;    /* m, rad: D_M = {exp(dphi_M), dp_M}, the true bundle M' in M */
} camera_calerr_t;

/* Number of standard normal deviates of a draw, in the order fx, fy, cx, cy,
 * k1, k2, p1, p2, dp_C, dphi_C, dp_M, dphi_M (x, y, z each). All are drawn
 * whatever the sigmas, so a zero sigma leaves the other errors as they were. */
#define CAMERA_CALERR_N 20

/* [calibration_error] of cfg into *c: enabled, sigma_f_rel, sigma_c_px,
 * sigma_k1, sigma_k2, sigma_p1, sigma_p2, sigma_hand_eye_m,
 * sigma_hand_eye_rad, sigma_mockup_m, sigma_mockup_rad (all required).
 * 0, or -1 with *err (FILE:LINE: [group] key: ...). */
int camera_calerr_cfg_load(hil_config_t *cfg, camera_calerr_cfg_t *c, GError **err);

/* The draw of seed: off (c NULL or not enabled) *out is K_told and no mount
 * error; on, the deviates of hil_rand stream "hil-camera calibration_error"
 * of seed scaled by c's sigmas. -1 with *what when the true intrinsics fail
 * camera_intrinsics_check() (sigmas far beyond a calibration's), else 0. */
int camera_calerr_draw(const camera_calerr_cfg_t *c, const camera_intrinsics_t *K_told, uint64_t seed,
                       camera_calerr_t *out, const char **what);

/* D_C, D_M, and the true T_C'M' of the nominal T_CM (T_CM itself when off). */
hil_xform_t camera_calerr_D_C(const camera_calerr_t *e);
hil_xform_t camera_calerr_D_M(const camera_calerr_t *e);
hil_xform_t camera_calerr_true_T_CM(const camera_calerr_t *e, hil_xform_t T_CM);

/* The draw as the lines hil-launch copies into manifest.ini
 * ("manifest: [calibration_error] KEY = VALUE", %.17g: exact). */
void camera_calerr_print_manifest(const camera_calerr_t *e, FILE *out);
/* The draw back from a manifest's [calibration_error] group (path for the
 * messages). 1 with *out when the group is there, 0 when it is not (no draw:
 * the run had none), -1 with *err on a malformed group. */
int camera_calerr_from_manifest(GKeyFile *kf, const char *path, camera_calerr_t *out, GError **err);

/* The pose the estimator computes, without noise, from the bundle's corners
 * (the tags ids[0..n_ids-1]; all of them when n_ids is 0) seen at the true
 * T_C'M' = camera_calerr_true_T_CM(e, T_CM) through e->K_true, undistorted
 * and posed with e->K_told (camera_undistort_detections(),
 * camera_pose_estimate() without its gates, the true pose as the prior).
 * Its status (CAMERA_OK with *out). */
int camera_calerr_noise_free_pose(const camera_calerr_t *e, const camera_bundle_t *b, hil_xform_t T_CM, const int *ids,
                                  int n_ids, hil_xform_t *out);

#ifdef __cplusplus
}
#endif
