/* hil-tagpose's work: a still image read in full. A still is not a video
 * frame: no region of interest from a previous frame, and every tag the
 * AprilTag library finds on it is reported, with its pose, reprojection
 * RMS and decision margin (docs/CAMERA.md, "hil-tagpose"). Used by
 * camera/main_tagpose.c; the detection, refinement and pose stages are
 * hil-camera's (camera/camera.h).
 *
 * The passes: AprilTag needs about 13 decimated px along a tag's edge
 * (CAMERA_ROI_MIN_DECIMATED_PX, measured: docs/CAMERA.md), and a still's
 * tag sizes are not known before it is read, so a still is searched at
 * full resolution (quad_decimate 1: tags from 13 px), at the library's
 * own still default (2, apriltag_demo's: from 26 px) and, for an image of
 * more than hil-camera's 1.2 MP, at the decimation that brings it to that
 * size (where those measurements were made), each with refine_edges on and
 * off: the library's detections are not monotonic in either setting
 * (docs/CAMERA.md gives the counts on the photographs of tests/data/stills).
 * The union is reported, a tag found by several passes once. */
#pragma once

#include <glib.h>
#include <stdio.h>

#include "camera/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAMERA_STILL_MAX_PASSES 6

/* One AprilTag pass over the whole image. */
typedef struct camera_still_pass {
    double decimate;  /* quad_decimate */
    int refine_edges; /* AprilTag's refine_edges */
    int found;        /* its detections */
    int added;        /* of them, the tags no earlier pass found */
} camera_still_pass_t;

/* What the still gives per tag, beside its camera_detection_t. */
typedef struct camera_still_tag {
    double at[4][2]; /* px, AprilTag's corners (OpenCV's convention) from the first pass that found it */
    int pass;        /* that pass (camera_still_t.pass) */
    int cut;         /* a corner nearer the image border than camera_border_margin_px() (not in the bundle pose) */
    double size;     /* m, the edge used for its pose (--bundle's, else --tag-size); 0: none */
    int have_pose;   /* pose filled */
    camera_tag_pose_t pose; /* the two IPPE solutions in C, best first, their reprojection RMS over its corners */
} camera_still_tag_t;

typedef struct camera_still {
    int n;
    camera_detection_t *det; /* n: c refined (else AprilTag's), u undistorted */
    camera_still_tag_t *tag; /* n, the same order */
    int n_pass;
    camera_still_pass_t pass[CAMERA_STILL_MAX_PASSES];
} camera_still_t;

typedef struct camera_still_cfg {
    double decimate; /* 0: the passes of camera_still_passes(); else one pass at it, refine_edges on */
    int max_hamming; /* 0..2: corrected bits AprilTag may accept (2: its own default) */
    int refine;      /* camera_refine_corners() on the corners */
} camera_still_cfg_t;

/* The passes for a width x height still (decimate 0), or the one pass at
 * decimate; into p (CAMERA_STILL_MAX_PASSES long), returns their number. */
int camera_still_passes(int width, int height, double decimate, camera_still_pass_t *p);

/* Every tag of the passes on img (K-sized, K's distortion used by the
 * refinement and the undistortion), none dropped: a detection is the same
 * tag as an earlier one when it has its id and its centre within half the
 * shorter edge of that tag's. Fills *out (camera_still_free()). */
void camera_still_detect(const camera_still_cfg_t *cfg, const camera_intrinsics_t *K, const uint8_t *img,
                         camera_still_t *out);

/* Each tag's pose in its own frame: its edge from b (may be NULL) when its
 * id is there, else tag_size (0: none). */
void camera_still_pose(const camera_intrinsics_t *K, const camera_bundle_t *b, double tag_size, camera_still_t *s);

void camera_still_free(camera_still_t *s);

typedef struct camera_tagpose_opts {
    const char *camera_path; /* --camera: a camera config read as hil-camera reads it, or NULL */
    const char *bundle_path; /* --bundle (with --camera), or NULL */
    double tag_size;         /* m, --tag-size: the edge of tags not in --bundle, 0: none */
    double decimate;         /* --decimate: 0 the still's passes, else one pass at this quad_decimate, 1..8 */
    double min_margin;       /* --min-margin: detections below are not printed (counted); 0: all */
    int max_hamming;         /* 0..2 */
    int refine;              /* the sub-pixel corner refinement */
    int json;                /* one JSON object instead of text */
} camera_tagpose_opts_t;

/* Read the image at path (PNG, JPEG, anything OpenCV reads), find every
 * tag on it (camera_still_detect()) and print to out: a count, the passes,
 * per tag its id, hamming, decision margin, corners and, with camera_path
 * and a size, its pose (both IPPE solutions) with the reprojection RMS;
 * with bundle_path the bundle's pose, status, reprojection RMS and
 * ambiguity under hil-camera's gates ([pose] of the camera file). Returns
 * 0 (the image was read, tags found or not), or -1 with *err one line (bad
 * options, config or image). */
int camera_tagpose_run(const camera_tagpose_opts_t *o, const char *path, FILE *out, GError **err);

#ifdef __cplusplus
}
#endif
