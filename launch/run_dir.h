/* The files of a hil-launch run directory (docs/OPERATIONS.md): its log,
 * the scenario, frames and tag bundle copied into its config/, for the tools that read
 * a recorded run (hil-report, hil-chainnoise). Only found here: they are
 * read by their loaders (hil_scenario_load(), hil_frames_load()).
 */
#pragma once

#include <glib.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The first *.lcmlog in dir or one directory below (names sorted), or
 * NULL. The caller must g_free() the result (likewise below). */
char *run_dir_find_log(const char *dir);

/* The run's scenario: the copy under dir/config/ of the one its
 * manifest.ini names ([run] scenario), else the first .ini at depth <= 2
 * with [truth] and [target] groups; NULL if none. */
char *run_dir_find_scenario(const char *dir);

/* The first .ini at depth <= 2 with a [hand_eye] group (config/frames.ini),
 * or NULL. */
char *run_dir_find_frames(const char *dir);

/* The first .ini at depth <= 2 with a [bundle] group (the camera's tag
 * bundle, config/camera/bundle.ini), or NULL. */
char *run_dir_find_bundle(const char *dir);

/* The first .ini at depth <= 2 with [robot] and [link1] (config/robot.ini),
 * with [robot_a] and [robot_b] (config/rig/rig.ini), with [camera] and
 * [output] (config/camera/camera.ini); NULL if none. */
char *run_dir_find_robot(const char *dir);
char *run_dir_find_rig(const char *dir);
char *run_dir_find_camera(const char *dir);

#ifdef __cplusplus
}
#endif
