/* The files of a hil-launch run directory (docs/OPERATIONS.md): its log,
 * the scenario and frames copied into its config/, for the tools that read
 * a recorded run (hil-report, hil-chainnoise). Also a rigid transform from
 * a config's position and quaternion keys.
 */
#pragma once

#include <glib.h>

#include "common/hil_config.h"
#include "common/hil_math.h"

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

/* T from [group] pk (x; y; z, m) and qk (w; x; y; z, normalised). -1 with *err. */
int run_dir_load_xform(hil_config_t *c, const char *group, const char *pk, const char *qk, hil_xform_t *T,
                       GError **err);

#ifdef __cplusplus
}
#endif
