/* hil-calibrate's work (calib/main_calibrate.c is its command line): the
 * images of the calibration target, rendered or read from a directory,
 * its corners, the solves of camera/calib.h, the result printed and
 * written in the format of the file it belongs to (config/camera/camera.ini
 * [camera], config/frames.ini [hand_eye]), checked by that file's own
 * loader first. docs/OPERATIONS.md, "Calibrating the camera". */
#pragma once

#include <glib.h>
#include <stdio.h>

#include "camera/calib.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The error of too few usable images or a failed solve (hil-calibrate's
 * exit 1); every other error is a bad option, file or image (exit 2). */
#define CAMERA_CALIB_ERROR (camera_calib_error_quark())
GQuark camera_calib_error_quark(void);
#define CAMERA_CALIB_ERROR_SOLVE 1

typedef enum camera_calib_mode { CAMERA_CALIB_INTRINSICS = 0, CAMERA_CALIB_HAND_EYE = 1 } camera_calib_mode_t;

typedef struct camera_calib_opts {
    const char *camera;       /* hil-camera config: intrinsics: the start, and the file rewritten into out;
                                 hand-eye: the (calibrated) intrinsics the target's poses are measured with */
    const char *target;       /* the target, a tag bundle file (NULL: config/camera/calib_target.ini) */
    const char *images;       /* a directory of PNG/JPEG images, or NULL: rendered */
    const char *poses;        /* hand-eye with images: the flange poses file (NULL: images/flange_poses.txt) */
    const char *truth;        /* rendered: the camera config rendered with (NULL: camera) */
    const char *truth_frames; /* rendered hand-eye: the frames file whose [hand_eye] is the true mount (NULL: frames) */
    const char *frames;      /* hand-eye: the frames file rewritten into out, [mockup] kept (NULL: config/frames.ini) */
    const char *rig;         /* hand-eye: the rig config whose [tool_a] places E on A's flange (NULL:
                                 config/rig/rig.ini) */
    const char *save_images; /* rendered: write the images (and the flange poses) into this directory, or NULL */
    const char *out;         /* write the result here, or NULL */
    int views;               /* rendered: how many images (0: 24, hand-eye 16) */
    long seed;               /* rendered: views and sensor noise */
    double decimate;         /* AprilTag quad_decimate; 0: the camera's [detector] */
    const char *flange_noise; /* rendered hand-eye: "MM,DEG", 1 sigma per axis of the flange poses the robot
                                 reports (its pose error), or NULL: exact */
    camera_hand_eye_method_t method;
} camera_calib_opts_t;

/* What a run found (for the tests; the tool prints it). */
typedef struct camera_calib_outcome {
    int n_images, n_used;       /* images, and those whose target was used */
    camera_calib_result_t intr; /* intrinsics */
    int have_truth;             /* rendered: the truth below is known */
    camera_intrinsics_t K_true;
    hil_xform_t T_EC, T_EC_true; /* hand-eye: the camera in E, found and (rendered) true */
    double spread_m, spread_rad; /* hand-eye: camera_calib_hand_eye_spread() */
} camera_calib_outcome_t;

/* Run mode with o, print to out; *res (may be NULL) receives the outcome.
 * 0, or -1 with *err one line (a bad option, file, image or line of the
 * poses file, with its name and line; too few usable images). */
int camera_calib_run(camera_calib_mode_t mode, const camera_calib_opts_t *o, FILE *out, camera_calib_outcome_t *res,
                     GError **err);

/* text with the values of keys[0..n) of [group] replaced by values[i], a
 * comment line comments[i] (may be NULL) before each, head (may be NULL) as
 * a comment after the group's header, and the comments an earlier run
 * wrote there ("# hil-calibrate") dropped; every other line kept. NULL with
 * *err when the group or a key is not in text. g_free() the result. */
char *camera_calib_rewrite_ini(const char *text, const char *group, const char *const *keys, const char *const *values,
                               const char *const *comments, const char *head, int n, GError **err);

#ifdef __cplusplus
}
#endif
