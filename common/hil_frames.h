/* The mounting transforms file (config/frames.ini): the one reader of it,
 * so that every process accepts and refuses the same files with the same
 * message.
 *
 *   hil_frames_t fr;
 *   if (hil_frames_load("config/frames.ini", &fr, &err) != 0) ... err->message
 *
 * Every key is required; a key or group the file may not hold is an
 * error. Frames as in docs/NOTATION.md; quaternions w; x; y; z with
 * v_A = R(q_AB) v_B. Errors are one line, "FILE:LINE: [group] key: what
 * was expected" (hil_config.h). */
#pragma once

#include <glib.h>

#include "common/hil_math.h"

#ifdef __cplusplus
extern "C" {
#endif

/* |1 - |q|| at most this for every quaternion of the file: strict enough to
 * refuse a quaternion typed with too few digits (7 digits leave ~1e-7),
 * loose enough for one written to 10 significant digits or printed with
 * %.17g. */
#define HIL_FRAMES_QUAT_TOL 1e-9
/* m, the largest |p| of a mounting (the lab cell is a few metres). */
#define HIL_FRAMES_P_MAX 100.0

typedef struct hil_frames {
    hil_vec3_t p_EC; /* m, camera origin C in the end-effector E ([hand_eye]) */
    hil_quat_t q_EC; /* C in E, normalised */
    hil_vec3_t p_GM; /* m, tag bundle origin M in the capture frame G ([mockup]) */
    hil_quat_t q_GM; /* M in G, normalised */
} hil_frames_t;

/* Read and check path: [hand_eye] p_EC, q_EC and [mockup] p_GM, q_GM, each
 * vector three finite numbers within HIL_FRAMES_P_MAX, each quaternion four
 * numbers within HIL_FRAMES_QUAT_TOL of unit norm, nothing else in the
 * file. 0, or -1 with *err (HIL_CONFIG_ERROR) naming the first defect;
 * *out is untouched on error. */
int hil_frames_load(const char *path, hil_frames_t *out, GError **err);

static inline hil_xform_t hil_frames_T_EC(const hil_frames_t *f)
{
    return hil_xform(hil_quat_to_mat3(f->q_EC), f->p_EC);
}

static inline hil_xform_t hil_frames_T_GM(const hil_frames_t *f)
{
    return hil_xform(hil_quat_to_mat3(f->q_GM), f->p_GM);
}

#ifdef __cplusplus
}
#endif
