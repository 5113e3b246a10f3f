/* hil-calibrate's images of the target (calib/calib_tool.c): read from a
 * directory or a flange poses file, or rendered with sensor noise; saved;
 * AprilTag run on each once. Private to the tool. */
#pragma once

#include <glib.h>

#include "camera/calib.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One image of the target. */
typedef struct shot {
    char *name;
    uint8_t *img;
    hil_xform_t T_bF; /* hand-eye: robot A's flange in its base */
    camera_detection_t raw[CAMERA_MAX_DETECTIONS];
    int n_raw;
} shot_t;
/* Arrays of shot_t *; NULL with *err on failure. The caller must call
 * camera_calib_shots_free() (NULL is fine). Images must be K's size. */
void camera_calib_shots_free(GPtrArray *shots);
/* Every PNG/JPEG of dir, by name. */
GPtrArray *camera_calib_read_dir(const char *dir, const camera_intrinsics_t *K, GError **err);
/* The flange poses file: "IMAGE px py pz qw qx qy qz" a line (robot A's
 * flange in its base, m; the image relative to the file's directory), '#'
 * comments and blank lines skipped; errors name the file and line. */
GPtrArray *camera_calib_read_poses(const char *path, const camera_intrinsics_t *K, GError **err);
/* The target rendered by the camera K at T_CM[0..n), with the sensor's
 * noise (seeded): view_000.png ... */
GPtrArray *camera_calib_render(const camera_intrinsics_t *K, const camera_sensor_t *sensor, const camera_scene_t *scene,
                               const camera_bundle_t *target, const hil_xform_t *T_CM, int n, long seed, GError **err);
/* The images into dir (made if need be) as PNG, and with poses the flange
 * poses file dir/flange_poses.txt. 0, or -1 with *err. */
int camera_calib_save(const char *dir, GPtrArray *shots, const camera_intrinsics_t *K, int poses, GError **err);
/* AprilTag on every image (the raw detections; the refinement is redone
 * per calibration pass). */
void camera_calib_detect_all(GPtrArray *shots, const camera_detector_cfg_t *dc, int width, int height);

#ifdef __cplusplus
}
#endif
