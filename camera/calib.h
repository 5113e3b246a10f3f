/* Camera calibration as a lab does it (issue 19, hil-calibrate): the
 * intrinsics from views of a planar AprilTag grid (OpenCV's
 * cv::calibrateCamera), and the camera's mount on robot A's flange from
 * flange poses and the grid's poses in the camera (cv::calibrateHandEye).
 * The pure stages, no files and no globals: views drawn over the field of
 * view, the grid's corners found in an image, the two solves. The tool
 * around them is calib/calib_tool.h; docs/CAMERA.md, "Calibration".
 *
 * The target is a tag bundle (camera_bundle_t, config/camera/calib_target.ini):
 * its tags' corners are the calibration points, in M (z = 0). */
#pragma once

#include "camera/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAMERA_CALIB_MAX_POINTS (4 * CAMERA_MAX_TAGS)
#define CAMERA_CALIB_NPARAM 8 /* fx, fy, cx, cy, k1, k2, p1, p2 */

/* One image of the target: n corners, in M and where they were found. */
typedef struct camera_calib_view {
    int n;
    hil_vec3_t X_M[CAMERA_CALIB_MAX_POINTS];
    double uv[CAMERA_CALIB_MAX_POINTS][2]; /* px, distorted, OpenCV's pixel convention */
} camera_calib_view_t;

/* What cv::calibrateCamera gives. */
typedef struct camera_calib_result {
    camera_intrinsics_t K;
    double param[CAMERA_CALIB_NPARAM]; /* K's fx, fy, cx, cy, k1, k2, p1, p2 */
    double sigma[CAMERA_CALIB_NPARAM]; /* their 1 sigma (stdDeviationsIntrinsics: the residual's variance times the
                                          inverse normal matrix) */
    double rms_px;                     /* reprojection RMS over every corner */
    int n_views, n_points;
} camera_calib_result_t;

/* How the views are drawn (camera_calib_draw_views()). */
typedef struct camera_calib_view_cfg {
    double d_min, d_max; /* m, target centre's distance from the camera */
    double tilt_min;     /* rad, the target's tilt away from face-on, at least */
    double tilt_max;     /* rad, and at most (about an axis in the image plane, drawn) */
    double roll_max;     /* rad, |roll| about the target's normal */
    double edge_frac;    /* the target centre anywhere in the image but this fraction of it at each border */
    int min_tags;        /* tags wholly in view (with camera_border_margin_px()) a view needs */
} camera_calib_view_cfg_t;

/* The defaults of hil-calibrate (docs/CAMERA.md, "Calibration"). */
extern const camera_calib_view_cfg_t camera_calib_view_cfg_default;

/* n target poses T_CM for the camera K (its pinhole part places the target
 * centre), seeded by rng: the target centre at a distance in [d_min, d_max]
 * on the ray through a point of a 3 x 3 grid of image cells (view i in
 * cell i mod 9, anywhere in it, so that the corners of the image are
 * covered), tilted and rolled, each pose redrawn until cfg->min_tags tags
 * are wholly in the image. 0, or -1 when a view could not be drawn in
 * 1000 tries (a target too large or too small for the camera). */
int camera_calib_draw_views(const camera_intrinsics_t *K, const camera_bundle_t *target,
                            const camera_calib_view_cfg_t *cfg, hil_rand_t *rng, hil_xform_t *T_CM, int n);

/* The target's corners in an image from its detections raw (camera_detect()
 * on it, AprilTag's corners): each refined (camera_refine_corners() with
 * K's distortion, which is why it is redone after a calibration),
 * border-gated, and those of tags of target kept with their points in M.
 * Fills *v; returns the number of tags kept. */
int camera_calib_view_from(const camera_intrinsics_t *K, const camera_bundle_t *target, const uint8_t *img,
                           const camera_detection_t *raw, int n_raw, camera_calib_view_t *v);

/* cv::calibrateCamera on n views, started from guess (its size is the
 * images'), k3 fixed at 0 (the camera model's): *out. T_CM (n long, may be
 * NULL): the target's pose in each view. 0, or -1 (fewer than 3 views, a
 * view with fewer than 8 points, or OpenCV failed). */
int camera_calib_intrinsics(const camera_calib_view_t *views, int n, const camera_intrinsics_t *guess,
                            camera_calib_result_t *out, hil_xform_t *T_CM);

/* cv::calibrateHandEye's methods. */
typedef enum camera_hand_eye_method {
    CAMERA_HAND_EYE_TSAI = 0,
    CAMERA_HAND_EYE_PARK = 1,
    CAMERA_HAND_EYE_HORAUD = 2,
    CAMERA_HAND_EYE_ANDREFF = 3,
    CAMERA_HAND_EYE_DANIILIDIS = 4,
} camera_hand_eye_method_t;

/* The camera C on the flange F from n stations: T_bF[i] the flange in the
 * robot's base, T_CM[i] the target (fixed in the base) in the camera.
 * *T_FC; 0, or -1 (fewer than 3 stations, or OpenCV failed). */
int camera_calib_hand_eye(const hil_xform_t *T_bF, const hil_xform_t *T_CM, int n, camera_hand_eye_method_t method,
                          hil_xform_t *T_FC);

/* How well n stations agree on T_FC: the target's pose in the base seen
 * from each, T_bF T_FC T_CM, about their mean; the RMS of its position
 * (m) and rotation (rad) spread. */
void camera_calib_hand_eye_spread(const hil_xform_t *T_bF, const hil_xform_t *T_CM, int n, hil_xform_t T_FC,
                                  double *rms_m, double *rms_rad);

#ifdef __cplusplus
}
#endif
