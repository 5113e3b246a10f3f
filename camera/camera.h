/* The eye-in-hand camera (issue 12): camera model, tag bundle, and the pure
 * pipeline stages render -> distort -> noise -> detect -> pose, with no LCM,
 * no clock and no globals. hil-camera (camera/main_camera.c) and
 * hil-tagpose (camera/main_tagpose.c) are thin shells around it.
 *
 * Frames (docs/CAMERA.md, docs/NOTATION.md): C camera (OpenCV: x right,
 * y down, z forward; pixel centres on integers, (0, 0) the centre of the
 * top-left pixel), M tag bundle (tags in its z = 0 plane, facing -z_M, x_M
 * right and y_M down as a face-on camera sees them). A tag's own frame has
 * M's axes and its origin at the tag centre.
 *
 * Images are 8-bit grey, row 0 at the top, stride = width. */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_config.h"
#include "common/hil_math.h"
#include "common/hil_rand.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAMERA_MAX_TAGS 32
#define CAMERA_MAX_DETECTIONS 64

/* Pinhole + Brown-Conrady (OpenCV's k1, k2, p1, p2; k3 = 0) camera. */
typedef struct camera_intrinsics {
    int width, height;     /* px */
    double fx, fy, cx, cy; /* px */
    double k1, k2, p1, p2; /* OpenCV distortion coefficients */
} camera_intrinsics_t;

/* Sensor: the image is scene reflectance (0..1 of full scale) times the
 * full well, with shot (Poisson, as Gaussian) and read noise, quantised
 * to 8 bits. */
typedef enum camera_blur_mode {
    CAMERA_BLUR_OFF = 0,      /* one render at mid-exposure */
    CAMERA_BLUR_FIXED = 1,    /* blur_slices renders over the exposure */
    CAMERA_BLUR_ADAPTIVE = 2, /* per frame: the motion between slices at most blur_step_px, up to blur_slices */
} camera_blur_mode_t;

/* Sensor: a pixel collects reflectance x flux x exposure electrons (at
 * most the full well), with shot (Poisson, as Gaussian) and read noise,
 * times the gain in DN, quantised to 8 bits (docs/CAMERA.md, "Sensor
 * effects"). With gain x flux x exposure = 255 DN a reflectance of 1 is
 * DN 255: the defaults (gain 255 / full_well, flux full_well / exposure). */
typedef struct camera_sensor {
    double exposure_s;   /* s, exposure time (the first frame's with auto_exposure); stamped at its middle */
    double full_well_e;  /* electrons a pixel holds (saturation) */
    double read_noise_e; /* electrons, 1 sigma */
    double gain_dn_e;    /* DN per electron */
    double flux_e_s;     /* electrons per second at reflectance 1 (the scene's illumination) */
    int noise;           /* 0: noise-free image */
    int blur_mode;       /* camera_blur_mode_t */
    int blur_slices;     /* FIXED: renders over the exposure, averaged; ADAPTIVE: their largest number */
    double blur_step_px; /* ADAPTIVE: px, the largest image motion between two slices */
    int rolling;         /* 0: global shutter; 1: rolling, row r exposed line_time_s after row r - 1 */
    double line_time_s;  /* s, rolling shutter's row-to-row delay */
    int auto_exposure;   /* 1: each frame's exposure brings the image mean to ae_target_dn */
    double ae_target_dn, exposure_min_s, exposure_max_s;
} camera_sensor_t;

/* Scene reflectances (0..1 of full scale). */
typedef struct camera_scene {
    double white, black, background;
} camera_scene_t;

/* One tag36h11 tag of the bundle, axis-aligned in M's z = 0 plane. */
typedef struct camera_tag {
    int id;
    double size; /* m, edge of the black square (AprilTag's "tag size") */
    double x, y; /* m, tag centre in M */
} camera_tag_t;

typedef struct camera_bundle {
    int n;
    camera_tag_t tag[CAMERA_MAX_TAGS];
    double plate_w, plate_h; /* m, mockup face centred on M's origin */
} camera_bundle_t;

/* AprilTag detector settings. */
typedef struct camera_detector_cfg {
    double quad_decimate;
    double quad_sigma;
    int refine_edges;
    int max_hamming;     /* detections with more corrected bits are dropped */
    double min_margin;   /* decision margin below this: dropped */
    int refine_corners;  /* camera_refine_corners() after detection */
    int roi;             /* hil-camera: detect first around the last pose (camera_measurer_t.roi) */
    double roi_decimate; /* quad_decimate around the last pose when every bundle tag is at least
                                 CAMERA_ROI_MIN_DECIMATED_PX decimated px there (0: quad_decimate) */
} camera_detector_cfg_t;

/* The smallest edge of a tag, in decimated pixels, that roi_decimate is used
 * for (13: 40 px at quad_decimate 3). AprilTag 3.3 at quad_decimate 3 found
 * all 600 tags of 120 noisy frames at 0.6-1.0 m and 0-40 deg (the 40 mm
 * tag's shortest edge 31-51 px), and 99 of 120 at 1.5 m (20 px):
 * docs/CAMERA.md. */
#define CAMERA_ROI_MIN_DECIMATED_PX 13.0

/* Pose gates. */
typedef struct camera_pose_cfg {
    double max_reproj_px;   /* bundle reprojection RMS above this: rejected */
    double min_ambiguity;   /* ratio second/first below this (one tag): ambiguous */
    double prior_max_angle; /* rad: a prior farther than this from both solutions does not resolve */
} camera_pose_cfg_t;

/* [camera] [sensor] [scene] [detector] [pose] of a camera config file.
 * 0, or -1 with *err set (one line FILE:LINE: [group] key: ...). */
int camera_config_load(hil_config_t *cfg, camera_intrinsics_t *K, camera_sensor_t *sensor, camera_scene_t *scene,
                       camera_detector_cfg_t *det, camera_pose_cfg_t *pose, GError **err);
/* [pose] alone: the pose gates. */
int camera_pose_cfg_load(hil_config_t *cfg, camera_pose_cfg_t *pose, GError **err);
/* [camera] alone (hil-tagpose --camera reads the whole file: camera_app_config_read()). */
int camera_intrinsics_load(hil_config_t *cfg, camera_intrinsics_t *K, GError **err);
/* [camera] of the camera config file at path (the file's other groups are
 * the camera's: known, not read; an unknown group is an error).
 * hil-camera --told-camera, and the receivers' covariance floor. */
int camera_intrinsics_read(const char *path, camera_intrinsics_t *K, GError **err);
/* A bundle file: [bundle] plate_w, plate_h; [tag0] .. [tag31] id, size, center.
 * Rejects an empty bundle, a repeated id and tags that overlap (their white
 * borders included) or leave the plate. */
int camera_bundle_load(hil_config_t *cfg, camera_bundle_t *b, GError **err);
/* Intrinsics sane (positive focal lengths, principal point inside the
 * image, distortion monotonic over the image): 0, or -1 and *what says why. */
int camera_intrinsics_check(const camera_intrinsics_t *K, const char **what);

/* Corner j (0..3) of tag t in M, in AprilTag's and OpenCV IPPE_SQUARE's
 * order: (-s/2, +s/2), (+s/2, +s/2), (+s/2, -s/2), (-s/2, -s/2) about the
 * tag centre. */
hil_vec3_t camera_tag_corner_M(const camera_tag_t *t, int j);
/* Index of id in b, or -1. */
int camera_bundle_find(const camera_bundle_t *b, int id);

/* OpenCV's distortion model on normalised coordinates, and its inverse
 * (fixed-point iteration; *resid is the re-distortion error, may be NULL). */
void camera_distort_normalized(const camera_intrinsics_t *K, double x, double y, double *xd, double *yd);
void camera_undistort_normalized(const camera_intrinsics_t *K, double xd, double yd, double *x, double *y,
                                 double *resid);
/* Project a point in C to distorted pixels; 0, or -1 behind the camera. */
int camera_project(const camera_intrinsics_t *K, hil_vec3_t X_C, double *u, double *v);

/* ---- renderer back ends: an ideal pinhole image of the mockup ----------- */

/* A back end renders the scene seen by the camera *P into a grey image of
 * P->width x P->height, P's distortion included (the OSMesa back end
 * distorts the vertices of a tessellation finer than 16 px; with zero
 * distortion it is the ideal pinhole image that camera_distort_create()
 * asks for). */
typedef struct camera_backend camera_backend_t;
typedef struct camera_backend_ops {
    const char *name;
    /* T_CM: bundle M in camera C. 0 or -1. */
    int (*render)(camera_backend_t *be, hil_xform_t T_CM, uint8_t *out);
    /* The same, the box [x0, x1) x [y0, y1) only (the rest of out
     * untouched): a band of a rolling shutter, the region of the tags
     * (camera_sim_set_region). Those pixels equal render()'s. */
    int (*render_rect)(camera_backend_t *be, hil_xform_t T_CM, int x0, int y0, int x1, int y1, uint8_t *out);
    void (*destroy)(camera_backend_t *be);
} camera_backend_ops_t;
struct camera_backend {
    const camera_backend_ops_t *ops;
};

/* The OSMesa (llvmpipe) back end. NULL with *err set when OSMesa cannot
 * make a context. The caller must call camera_backend_destroy(). One per
 * thread (an OSMesa context is current per thread). */
camera_backend_t *camera_backend_osmesa_create(const camera_intrinsics_t *P, const camera_bundle_t *b,
                                               const camera_scene_t *scene, GError **err);
static inline int camera_backend_render(camera_backend_t *be, hil_xform_t T_CM, uint8_t *out)
{
    return be->ops->render(be, T_CM, out);
}
static inline int camera_backend_render_rect(camera_backend_t *be, hil_xform_t T_CM, int x0, int y0, int x1, int y1,
                                             uint8_t *out)
{
    return be->ops->render_rect(be, T_CM, x0, y0, x1, y1, out);
}
static inline void camera_backend_destroy(camera_backend_t *be)
{
    if (be)
        be->ops->destroy(be);
}

/* ---- distortion: pinhole render -> the camera's distorted image --------- */

typedef struct camera_distort camera_distort_t;
/* Precompute the map for K; *P receives the pinhole canvas (same focal
 * lengths, large enough for the whole distorted field of view) that the
 * back end must render. The caller must call camera_distort_destroy(). */
camera_distort_t *camera_distort_create(const camera_intrinsics_t *K, camera_intrinsics_t *P);
void camera_distort_destroy(camera_distort_t *d);
/* Bilinear resampling of the pinhole image into the K image. */
void camera_distort_apply(const camera_distort_t *d, const uint8_t *pinhole, uint8_t *out);

/* ---- the whole image chain: back end + distortion ---------------------- */

/* How the chain gets the distortion: DIRECT, the back end renders the
 * distorted image (no canvas, no resampling: hil-camera's); WARP, the back
 * end renders the pinhole canvas and camera_distort_apply() resamples it
 * (the former chain, kept as an independent cross-check). */
typedef enum camera_sim_mode { CAMERA_SIM_DIRECT = 0, CAMERA_SIM_WARP = 1 } camera_sim_mode_t;

/* The OSMesa back end and the distortion: noise-free images of the camera
 * K. NULL with *err set. The caller must call camera_sim_destroy().
 * camera_sim_create() is camera_sim_create_mode(..., CAMERA_SIM_DIRECT, ...). */
typedef struct camera_sim camera_sim_t;
camera_sim_t *camera_sim_create(const camera_intrinsics_t *K, const camera_bundle_t *b, const camera_scene_t *scene,
                                GError **err);
camera_sim_t *camera_sim_create_mode(const camera_intrinsics_t *K, const camera_bundle_t *b,
                                     const camera_scene_t *scene, camera_sim_mode_t mode, GError **err);
void camera_sim_destroy(camera_sim_t *s);
/* The two stages apart (for timing, and for several noise draws of one
 * render): render, then write the K-sized image into out (WARP: the
 * resampling; DIRECT: a copy). camera_sim_image() does both. 0 or -1. */
int camera_sim_render(camera_sim_t *s, hil_xform_t T_CM);
void camera_sim_distort(camera_sim_t *s, uint8_t *out);
int camera_sim_image(camera_sim_t *s, hil_xform_t T_CM, uint8_t *out);
/* Motion blur over the exposure: the mean of n_sub (1..256) renders at the
 * middles of n_sub equal slices of the exposure, the bundle moving from
 * T_start (exposure start) to T_end (its end) at a constant twist. Costs
 * n_sub renders; n_sub = 1 is camera_sim_image() at the mid-exposure pose.
 * Noise goes on afterwards (the sensor integrates the whole exposure).
 * 0 or -1. */
int camera_sim_image_blur(camera_sim_t *s, hil_xform_t T_start, hil_xform_t T_end, int n_sub, uint8_t *out);

/* The region that camera_sim_image_blur() and camera_sim_image_bands()
 * render: the box [x0, x1) x [y0, y1) (clipped to the image); the pixels
 * outside it are left as they are. Its pixels equal those of the whole
 * image's render (tests/test_camera_crop.c). camera_sim_clear_region(): the
 * whole image (as created). camera_sim_image() and camera_sim_render()
 * always render the whole image. */
void camera_sim_set_region(camera_sim_t *s, int x0, int y0, int x1, int y1);
void camera_sim_clear_region(camera_sim_t *s);

/* The pose T at the fraction t of the constant twist from T_start to T_end
 * (t = 0: T_start, 1: T_end), as camera_sim_image_blur() moves the bundle. */
hil_xform_t camera_twist_at(hil_xform_t T_start, hil_xform_t T_end, double t);

/* A band of image rows exposed over one window: rows [y0, y1), the bundle
 * moving from T_start to T_end over it in n_sub slices; n_sub = 1: one
 * render at T_mid (the window's middle). */
typedef struct camera_band {
    int y0, y1;
    hil_xform_t T_start, T_mid, T_end;
    int n_sub;
} camera_band_t;
#define CAMERA_MAX_BANDS 64

/* The image of a rolling shutter: each band's rows from its own renders
 * (camera_sim_image_blur of the band's window, the back end rasterising
 * those rows only), composed; rows in no band are left as they are. One
 * band of every row is camera_sim_image_blur(). 0 or -1. */
int camera_sim_image_bands(camera_sim_t *s, const camera_band_t *band, int n_band, uint8_t *out);

/* px: the largest displacement in the image of a tag corner of b in front
 * of the camera between T0 and T1 (0 if none is). */
double camera_image_motion_px(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T0, hil_xform_t T1);

/* ---- a frame's timing: shutter, blur, auto-exposure (camera/shutter.c) ---- */

/* The rig's bundle M in the camera C at time t_us (interpolated from the
 * rig's samples): 0, or -1 when nothing is known at t_us. */
typedef int (*camera_pose_at_fn)(void *user, int64_t t_us, hil_xform_t *T_CM);

/* us from the stamp (mid-exposure of the centre row, (H - 1) / 2) to the
 * frame's end (the last row's exposure end): exposure / 2, plus
 * (H - 1) / 2 line times with a rolling shutter. */
int64_t camera_stamp_to_end_us(const camera_sensor_t *s, const camera_intrinsics_t *K, double exposure_s);

/* What a frame's plan takes: renders, the largest image motion of the
 * bundle over a band's exposure, and over the rolling shutter's readout. */
typedef struct camera_plan_stats {
    int renders;
    double motion_px, readout_px;
} camera_plan_stats_t;

/* The frame exposed for exposure_s and ending at t_e_us as bands for
 * camera_sim_image_bands(), its pose T_mid at the stamp *t_mid_us (which
 * the caller has checked):
 *  - global shutter: one band of every row; rolling: as many bands as keep
 *    the image motion over a band's rows below blur_step_px (the motion of
 *    the readout, (H - 1) line times, up to CAMERA_MAX_BANDS), each at its
 *    centre row's time t_mid + (row - (H - 1) / 2) line_time;
 *  - blur off: one render at the band's mid-exposure; on: from the band's
 *    exposure start (at) to its end mirrored through its middle (constant
 *    motion over the exposure: the rig's sample after the frame's end is
 *    often not in when the frame is taken), FIXED blur_slices renders,
 *    ADAPTIVE ceil(motion / blur_step_px), 1 to blur_slices, per band.
 * No start of exposure known: the still scene. Returns the number of bands,
 * or -1 when at() knows nothing at *t_mid_us. *st (may be NULL): what the
 * plan takes. */
int camera_frame_plan(const camera_sensor_t *s, const camera_intrinsics_t *K, const camera_bundle_t *b,
                      double exposure_s, int64_t t_e_us, camera_pose_at_fn at, void *user, camera_band_t *band,
                      int64_t *t_mid_us, camera_plan_stats_t *st);

/* The exposure of the next frame: with s->auto_exposure, exposure_s scaled
 * by ae_target_dn / mean_dn (the last image's mean; the step at most a
 * factor 2 either way), within [exposure_min_s, exposure_max_s], to whole
 * microseconds; else exposure_s. */
double camera_ae_next(const camera_sensor_t *s, double exposure_s, double mean_dn);
/* The mean of n pixels, DN. */
double camera_image_mean(const uint8_t *img, size_t n);

/* ---- sensor noise ---------------------------------------------------------- */

/* The sensor on a K-sized image of scene reflectance (DN 255 = 1) in place:
 * the mean signal reflectance x flux x exposure electrons (clipped at the
 * full well) times the gain, with shot + read noise (s->noise), quantised,
 * from rng. With gain x flux x exposure = 255 and the noise off, the image
 * is unchanged. */
void camera_noise_apply(const camera_sensor_t *s, uint8_t *img, int n, hil_rand_t *rng);
/* The same on a width x height image, only the box [x0, x1) x [y0, y1)
 * (clipped) changed: its pixels get the values camera_noise_apply() gives
 * them on the whole image, and rng ends where it does (the frame's numbers
 * are drawn in pixel order, those of pixels outside unused). */
void camera_noise_apply_region(const camera_sensor_t *s, uint8_t *img, int width, int height, int x0, int y0, int x1,
                               int y1, hil_rand_t *rng);
/* DN per unit of rendered level (1 at the defaults): gain x flux x exposure / 255. */
double camera_sensor_scale(const camera_sensor_t *s);

/* ---- detection (AprilTag 3.3, tag36h11) ------------------------------------ */

typedef struct camera_detection {
    int id;
    int hamming;
    double margin;  /* AprilTag decision margin */
    double c[4][2]; /* px, corners in OpenCV's convention, order of camera_tag_corner_M() */
    double u[4][2]; /* px, the same undistorted (ideal pinhole, same fx fy cx cy): camera_undistort_detections() */
} camera_detection_t;

typedef struct camera_detector camera_detector_t;
camera_detector_t *camera_detector_create(const camera_detector_cfg_t *cfg);
void camera_detector_destroy(camera_detector_t *d);
/* Detect in img; up to max into out. Returns the number kept; *dropped (may
 * be NULL) counts those dropped by the hamming/margin gates. Tags cut by the
 * border are among those kept: camera_gate_border() after the refinement. */
int camera_detect(camera_detector_t *d, const uint8_t *img, int width, int height, int stride, camera_detection_t *out,
                  int max, int *dropped);
/* Set the detector's quad_decimate for the next detections (camera_measure()
 * switches between [detector] quad_decimate and roi_decimate). */
void camera_detector_set_decimate(camera_detector_t *d, double quad_decimate);
/* Set the detector's refine_edges for the next detections (hil-tagpose's passes). */
void camera_detector_set_refine_edges(camera_detector_t *d, int refine_edges);
/* Every detection AprilTag returns on img, in its order, none dropped (no
 * hamming beyond the detector's max_hamming bits, no margin gate, no cap):
 * *out allocated (g_free()), returns their number (a still's tags:
 * camera/tagpose.h). */
int camera_detect_all(camera_detector_t *d, const uint8_t *img, int width, int height, int stride,
                      camera_detection_t **out);

/* Sub-pixel corner refinement in the distorted image: each tag edge is
 * re-located along its normal at many points (the crossing of the local
 * mid-grey level, on the bilinearly interpolated image), a straight line
 * is fitted to them in undistorted coordinates, and the corners become
 * the lines' intersections, mapped back to distorted pixels. A corner that
 * would move by more than max_shift px keeps its AprilTag value. */
void camera_refine_corners(const camera_intrinsics_t *K, const uint8_t *img, int stride, camera_detection_t *det,
                           int n_det, double max_shift);

/* The border gate. AprilTag also reports tags cut by the image border, with
 * corners extrapolated (seen off by 11 px) where the tag's are not in the
 * image, and the edge profiles need the white border outside the black
 * square. camera_border_margin_px(): the margin corner j of det needs,
 * max(sqrt(2) cells, the refinement's profile) + 1 px, a cell being an
 * eighth of the longer edge at the corner (docs/CAMERA.md). camera_gate_border():
 * keep the detections whose four corners are all that far inside the box
 * [x0, x1) x [y0, y1) the detector saw (pixel centres; a corner outside or
 * NaN fails), det compacted in order; returns the number kept and adds the
 * number dropped to *rejected (may be NULL). */
double camera_border_margin_px(const camera_detection_t *det, int j);
int camera_gate_border(int x0, int y0, int x1, int y1, camera_detection_t *det, int n, int *rejected);
/* px: half the length of the refinement's edge profiles on an edge of
 * edge_px (+-3 px, or 0.6 of the border cell, edge_px / 8, if shorter). */
double camera_refine_profile_px(double edge_px);

/* AprilTag 3.3 returns corners with pixel centres at +0.5: the correction
 * to OpenCV's convention (docs/CAMERA.md, tests/test_camera.c proves it). */
#define CAMERA_APRILTAG_CORNER_OFFSET 0.5

/* ---- pose (OpenCV 4.6, camera/pose.cpp) ------------------------------------ */

/* Statuses (= camera_pose_t.STATUS_*). */
enum {
    CAMERA_OK = 0,
    CAMERA_NO_DETECTION = 1, /* lost: no tag of the bundle in view */
    CAMERA_AMBIGUOUS = 2,
    CAMERA_REJECTED = 3,    /* a pose was found but fails the gates */
    CAMERA_STALE_INPUT = 4, /* hil-camera: no valid, recent RIG_STATE */
};

typedef struct camera_tag_pose {
    int id;
    hil_xform_t T_CT[2]; /* tag in C, the two IPPE_SQUARE solutions, best first */
    double rms[2];       /* px, their reprojection RMS over the tag's corners */
} camera_tag_pose_t;

typedef struct camera_pose {
    int status;
    hil_xform_t T_CM;     /* bundle M in C */
    double reproj_rms_px; /* over all corners of the bundle tags found */
    double ambiguity;     /* second-best / best candidate RMS (>= 1) */
    double cov[36];       /* 6x6 row-major of (phi_C rad, p_CM m): left rotation error in C, position */
    int n_tags, n_corners;
    int tag_ids[CAMERA_MAX_DETECTIONS];
    int n_tag_poses;
    camera_tag_pose_t tag_pose[CAMERA_MAX_DETECTIONS];
} camera_pose_t;

/* Fill det[i].u from det[i].c (OpenCV's cv::undistortPoints). */
void camera_undistort_detections(const camera_intrinsics_t *K, camera_detection_t *det, int n_det);

/* Estimate M in C from the detections, after camera_undistort_detections()
 * (those not in the bundle are ignored). prior (may be NULL): a recent pose that resolves an ambiguous
 * single tag by continuity. Fills *out; returns its status. */
int camera_pose_estimate(const camera_intrinsics_t *K, const camera_bundle_t *b, const camera_pose_cfg_t *cfg,
                         const camera_detection_t *det, int n_det, const hil_xform_t *prior, camera_pose_t *out);

/* OpenCV's cv::projectPoints of n points X_M under T_CM with K's
 * distortion, into uv[2n] (an independent check of camera_project()). */
void camera_project_points_cv(const camera_intrinsics_t *K, hil_xform_t T_CM, const hil_vec3_t *X_M, int n, double *uv);

/* ---- one measurement: detect, refine, undistort, pose -------------------- */

typedef struct camera_measurer {
    const camera_intrinsics_t *K;
    const camera_bundle_t *bundle;
    const camera_detector_cfg_t *det_cfg;
    const camera_pose_cfg_t *pose_cfg;
    camera_detector_t *det;
    int roi; /* nonzero: with a prior, detect first in the region where it puts the bundle */
} camera_measurer_t;

/* All stages on a K-sized image. With m->roi and a prior, detection runs
 * first on the bounding box of the bundle projected with the prior (grown
 * by a quarter and 24 px; the whole image when that box is most of it), at
 * roi_decimate if the prior puts every tag at CAMERA_ROI_MIN_DECIMATED_PX or
 * more, and again on the whole image at quad_decimate unless that finds
 * every tag of the bundle. Only detections that pass camera_gate_border()
 * (against the region in the region, after the refinement against the
 * image) are kept and count towards the complete bundle. det
 * (CAMERA_MAX_DETECTIONS long) receives the detections; *n_dropped (may be
 * NULL) those dropped by the gates (hamming, margin, border) of the
 * detection used.
 * Returns the status (out->status). */
int camera_measure(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior, camera_detection_t *det,
                   int *n_det, int *n_dropped, camera_pose_t *out);

/* camera_measure_in_region()'s answer when the frame needs the whole image. */
#define CAMERA_MEASURE_NEED_IMAGE (-2)

/* The box [box[0], box[2]) x [box[1], box[3]) that camera_measure() first
 * searches with prior (the bundle under it grown, as above): 0, or -1 when
 * it would search the whole image from the start (no roi, no prior, no
 * region, the region most of the image). */
int camera_measure_region(const camera_measurer_t *m, const hil_xform_t *prior, int box[4]);
/* camera_measure() when it reads no pixel outside that box: its status;
 * CAMERA_MEASURE_NEED_IMAGE (nothing filled) when it would search the whole
 * image (the region does not stand for the frame). */
int camera_measure_in_region(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior,
                             camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *out);

/* ---- one frame: image, sensor, measurement (camera/frame.c) ----------------- */

/* What a frame cost and which path it took. */
typedef struct camera_frame_cost {
    int cropped;      /* 1: rendered and noised in the region only */
    int fallback;     /* 1: the region did not stand: rendered again whole */
    int box[4];       /* the region rendered (the whole image when not cropped) */
    double render_s;  /* CPU s (the process's: llvmpipe's threads too) of the image's renders */
    double noise_s;   /* of the sensor noise */
    double measure_s; /* of detection, refinement and pose */
} camera_frame_cost_t;

/* One frame of hil-camera: the bands rendered (camera_sim_image_bands), the
 * sensor's noise from rng, camera_measure() with prior (may be NULL) into
 * det (CAMERA_MAX_DETECTIONS long), *n_det, *n_dropped and *pose; returns
 * the status, or -1 when the render failed. crop: render and noise only
 * the region camera_measure() searches first (camera_measure_region), when
 * it has one, and the whole image only when the region does not stand for
 * the frame; the pose, the detections and rng's state after the frame are
 * those of crop = 0, and img equals crop = 0's image inside cost->box
 * (outside it is stale: a caller that reads the whole image, to publish or
 * save it or for the auto-exposure, passes crop = 0). cost may be NULL. */
int camera_frame_measure(camera_sim_t *sim, const camera_measurer_t *m, const camera_sensor_t *sensor,
                         const camera_band_t *band, int n_band, const hil_xform_t *prior, int crop, uint8_t *img,
                         hil_rand_t *rng, camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *pose,
                         camera_frame_cost_t *cost);

/* ---- images ---------------------------------------------------------------- */

/* The largest image decoded, in pixels: 2^26 (8192 x 8192). hil-tagpose's
 * detection takes up to 25 bytes a pixel (AprilTag's union-find and
 * threshold images, the decoded and the grey copy: 436 MB peak on a 12 MP
 * noise PNG, 215 MB on 3 MP, 140 MB of it the libraries), so this keeps a
 * still under 2 GB; larger is refused from the file's header, before any
 * decoding (a 431 KB PNG of 20000 x 20000 px took 4 GB). docs/CAMERA.md. */
#define CAMERA_IMAGE_MAX_PX (1 << 26)
/* The smallest image side a pose can come from: one tag36h11 tag, its white
 * border included, at one pixel per cell (10 cells). */
#define CAMERA_IMAGE_MIN_SIDE 10

/* The width and height an image's header declares, without decoding it:
 * PNG (IHDR) and JPEG (the first SOFn). 0, or -1 (another format, a
 * truncated or zero-sized header). camera_image_size reads the file's first
 * MiB. */
int camera_image_header(const uint8_t *bytes, size_t n, int *width, int *height);
int camera_image_size(const char *path, int *width, int *height);
/* Write / read a grey image (PNG or JPEG by extension / content).
 * camera_image_read allocates *img (g_free()). 0 or -1; -1 without
 * decoding when the header's size is above CAMERA_IMAGE_MAX_PX. */
int camera_image_write(const char *path, const uint8_t *img, int width, int height);
int camera_image_read(const char *path, uint8_t **img, int *width, int *height);

#ifdef __cplusplus
}
#endif
