/* The run directory hil-launch writes (docs/OPERATIONS.md): made or
 * checked before anything starts, then logs/NAME.log and launch.log,
 * config/ (copies of the files used) and manifest.ini, written at the
 * start and again at the end. Reading a recorded run is launch/run_dir.h's. */
#pragma once

#include <stdio.h>

#include <glib.h>

#include "launch/hil_set.h"
#include "launch/launch.h"
#include "launch/launch_child.h"

#ifdef __cplusplus
extern "C" {
#endif

/* given (--run-dir) made if missing and refused if it holds a run
 * (manifest.ini) already; NULL: a new one under runs/
 * (launch_run_dir_create()). The path (g_free()), or NULL with *err. */
char *launch_rundir_open(const char *given, GError **err);

/* run_dir/logs/NAME.log for each selected child (c->log) and
 * run_dir/launch.log, returned (NULL if it cannot be opened). */
launch_sink_t *launch_rundir_open_logs(const char *run_dir, launch_child_t *c, int n);

/* A full disk under the run (the recorder's log fills it): the room the
 * end of the run needs is taken before anything starts, as
 * run_dir/space.reserve, and given back at the end, once every process is
 * stopped, for what must land then: each log's held bytes
 * (LAUNCH_SINK_HELD_MAX, for n_logs logs and launch.log) and manifest.ini
 * with the run's end (LAUNCH_MANIFEST_ROOM: measured 4 KB for the capture
 * set's 8 processes, written beside the old one before the rename).
 * -1 with *err when the disk has not that room now. */
#define LAUNCH_MANIFEST_ROOM (64 * 1024)
int launch_rundir_reserve(const char *run_dir, int n_logs, GError **err);
void launch_rundir_unreserve(const char *run_dir);

/* The set file and the config files each selected process is given,
 * copied into run_dir/config/. What could not be copied, one message each
 * (NULL-terminated, g_strfreev()). */
char **launch_rundir_copy_configs(const char *run_dir, const hil_set_t *set, const launch_child_t *c, int n);

/* What manifest.ini says of the run. */
typedef struct launch_manifest {
    const hil_set_t *set;
    const hil_set_vars_t *vars;
    gint64 seed;
    const char *duration_arg, *until, *url, *host, *only;
    int lanes;
    int auth;             /* authenticated bus */
    const char *key_file; /* its key file (the path; the key is never written) */
    int64_t run_id;       /* the run's identity (HIL_RUN_ID of every process) */
    const char *start_iso;
    const char *end_iso; /* NULL: the run is still going */
    launch_end_t end;
    const char *end_detail;
    const launch_child_t *c;
    int n;
    GKeyFile *reported; /* groups the processes reported (launch_manifest_line()), or NULL */
} launch_manifest_t;

/* run_dir/manifest.ini, with the git commit and the package versions of
 * this host, and the groups the processes reported. -1 with *err when it cannot be written. */
int launch_rundir_write_manifest(const char *run_dir, const launch_manifest_t *m, GError **err);

#ifdef __cplusplus
}
#endif
