/* A TEST STAND-IN for the eye-in-hand camera (not the camera of camera/):
 * the pose of the tag bundle M in the camera C computed from the plant's
 * truth through the mounting transforms of config/frames.ini, with the
 * paper's measurement noise (Section 4: 1 mm, 1 deg, 4 Hz). It lets the
 * controller run closed loop before the rig and the rendered camera exist.
 * Besides the plant, the rig and the report, it is the only thing that may
 * read truth. Pure: no LCM, no clock, no globals.
 *
 * Quaternions w, x, y, z with v_A = R(q_AB) v_B; poses as (p_AB, q_AB). */
#pragma once

#include <glib.h>

#include "common/hil_config.h"
#include "common/hil_math.h"
#include "common/hil_rand.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fakecam_geom {
    hil_vec3_t p_EC; /* m, camera C in E ([hand_eye]) */
    hil_quat_t q_EC;
    hil_vec3_t p_GM; /* m, bundle M in G ([mockup]) */
    hil_quat_t q_GM;
    hil_vec3_t p_TG; /* m, capture frame G in the target T (scenario [target]) */
    hil_quat_t q_TG;
} fakecam_geom_t;

/* [hand_eye] and [mockup] of a frames file (hil_frames_load()), [target]
 * p_TG and q_TG of a scenario file (hil_scenario_load(), [target] read).
 * 0, or -1 with *err one line naming file, line and key. */
int fakecam_geom_load(const char *frames_path, const char *scenario_path, fakecam_geom_t *g, GError **err);

/* The exact M in C for the end-effector (p_IE, q_IE) and the target
 * (p_IT, q_IT) in I. Returns p_CM.z > 0 (M in front of the camera). */
int fakecam_pose(const fakecam_geom_t *g, hil_vec3_t p_IE, hil_quat_t q_IE, hil_vec3_t p_IT, hil_quat_t q_IT,
                 hil_vec3_t *p_CM, hil_quat_t *q_CM);

/* Add the measurement noise: sigma_p (m) per axis of p_CM, and a rotation
 * exp(delta) q_CM with delta sigma_phi (rad) per axis, in C. */
void fakecam_noise(hil_rand_t *rng, double sigma_p, double sigma_phi, hil_vec3_t *p_CM, hil_quat_t *q_CM);

#ifdef __cplusplus
}
#endif
