/* hil-tagpose's work: hil-camera's detection and pose pipeline
 * (camera_measure(), camera/camera.h) on one image file, and the report
 * of what it found. Used by camera/main_tagpose.c. */
#pragma once

#include <glib.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct camera_tagpose_opts {
    const char *camera_path; /* --camera: [camera] (and [pose]) of a camera config, or NULL */
    const char *bundle_path; /* --bundle (with --camera), or NULL */
    double tag_size;         /* m, --tag-size (without --bundle), 0: none */
    double decimate;         /* AprilTag quad_decimate, 1..8 */
    double min_margin;       /* detections below this decision margin are dropped */
    int max_hamming;         /* 0..2 */
    int refine;              /* the sub-pixel corner refinement */
    int json;                /* one JSON object instead of text */
} camera_tagpose_opts_t;

/* Read the image at path (PNG, JPEG, anything OpenCV reads), run the
 * camera's pipeline on it without a prior (no region of interest), and
 * print to out: per tag its id, corners, hamming and margin; with
 * camera_path the two IPPE poses of each bundle tag (or of every tag, with
 * tag_size), and with bundle_path the bundle's pose, status, reprojection
 * RMS and ambiguity. The pose gates are hil-camera's: [pose] of the camera
 * file, else of config/camera/camera.ini. Returns 0 (the image was read,
 * tags found or not), or -1 with *err one line (bad options, config or
 * image). */
int camera_tagpose_run(const camera_tagpose_opts_t *o, const char *path, FILE *out, GError **err);

#ifdef __cplusplus
}
#endif
