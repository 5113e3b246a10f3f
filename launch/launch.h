/* The pure part of hil-launch (launch/main_launch.c): how a run ends and
 * with which exit status, what a process's heartbeats say about its
 * health, the order in which a set is stopped, the run directory's name,
 * and the status line. No LCM, no processes, no clock of its own: every
 * function takes the times it needs. */
#pragma once

#include <stdint.h>
#include <stdio.h>

#include <glib.h>

#include "launch/hil_set.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Why a run ended. The exit status of hil-launch is launch_exit_status(). */
typedef enum launch_end {
    LAUNCH_END_NONE = 0,         /* still running */
    LAUNCH_END_DONE,             /* --until done: the controller reported CAPTURED */
    LAUNCH_END_DURATION,         /* the duration ran out (lockstep: the clock's STOP) */
    LAUNCH_END_FINISHED,         /* every process ended by itself with status 0 */
    LAUNCH_END_ABORT,            /* --until done: the controller reported ABORT */
    LAUNCH_END_TIMEOUT,          /* --timeout (wall) passed, or --until done and the duration ran out first */
    LAUNCH_END_CRASHED,          /* a process died (non-zero status or a signal), restarts used up */
    LAUNCH_END_SILENT,           /* a process's heartbeats stopped */
    LAUNCH_END_NEVER_READY,      /* a process sent no first heartbeat within its ready_timeout */
    LAUNCH_END_LOCKSTEP,         /* the clock master aborted (a participant missed its ack) */
    LAUNCH_END_BUSY,             /* another set is on the LCM URL: nothing started */
    LAUNCH_END_SECOND_PUBLISHER, /* a process saw a second publisher on a command channel, went safe, exited 10 */
    LAUNCH_END_INTERRUPTED,      /* SIGINT/SIGTERM to hil-launch: the run is truncated */
    LAUNCH_END_FAILURE,          /* hil-launch itself failed (LCM, the run directory, a spawn) */
    LAUNCH_END_N
} launch_end_t;

/* Exit status of each end, documented in --help and docs/OPERATIONS.md. */
int launch_exit_status(launch_end_t end);
const char *launch_end_name(launch_end_t end); /* "captured", "timeout", ... */
/* The exit-status table as --help text lines ("  0  captured ..."); g_free(). */
char *launch_exit_table(void);

/* controller_status_t.mode values (lcmtypes/controller_status_t.lcm). */
#define LAUNCH_MODE_CAPTURED 2
#define LAUNCH_MODE_ABORT 4
/* What --until done makes of a CONTROLLER_STATUS mode: DONE, ABORT or NONE. */
launch_end_t launch_until_done(int mode);

/* The first end wins: later causes (a process dying because the set is
 * being stopped) do not overwrite it. */
static inline launch_end_t launch_end_merge(launch_end_t current, launch_end_t next)
{
    return current != LAUNCH_END_NONE ? current : next;
}

/* Health of one process from what the launcher saw of it. Times are us on
 * one monotonic clock; 0 in first_hb_us/last_hb_us means none yet. */
typedef struct launch_watch {
    int64_t started_us;
    int64_t first_hb_us;
    int64_t last_hb_us;
    int running; /* its process is alive */
    /* A lockstep participant beats once per simulated second, so a slow
     * run (a loaded machine) spaces its heartbeats out in wall time: it is
     * silent only when simulated time also went on by more than its
     * silence since its last heartbeat (a stalled run is the clock's to
     * report, by its ack timeout). */
    int sim_paced;
    double sim_now_s;     /* the run's simulated time */
    double sim_last_hb_s; /* simulated time of its last heartbeat */
} launch_watch_t;

typedef enum launch_health {
    LAUNCH_HEALTH_STARTING = 0, /* no heartbeat yet, still within ready_timeout */
    LAUNCH_HEALTH_OK,
    LAUNCH_HEALTH_NEVER_READY,
    LAUNCH_HEALTH_SILENT,
    LAUNCH_HEALTH_EXITED,
    LAUNCH_HEALTH_UNWATCHED, /* ready = started and silence = 0: only alive or not */
} launch_health_t;

launch_health_t launch_health(const hil_set_proc_t *p, const launch_watch_t *w, int64_t now_us);
const char *launch_health_name(launch_health_t h);

/* Indices into set->procs of the selected processes in stop order: the
 * clock first (its STOP ends a lockstep run in order), then set->safe_first
 * in its order, then the rest in reverse start order, recorders last.
 * order has room for set->n. Returns the count. */
int launch_stop_order(const hil_set_t *set, int *order);

/* The ordered stop as a state machine: in launch_stop_order()'s order,
 * each process gets its stop_signal, then SIGKILL after its stop_grace;
 * the recorder first gets the set's drain to end by itself (a lockstep
 * run's STOP ends it), and after the clock has ended the others get
 * max(drain, 1 s) to end by themselves on its STOP. */
typedef enum launch_stop_do {
    LAUNCH_STOP_WAIT = 0, /* nothing to do now: call again later */
    LAUNCH_STOP_SIGNAL,   /* send *who its stop_signal, then call again */
    LAUNCH_STOP_KILL,     /* SIGKILL *who's process group, then call again */
    LAUNCH_STOP_DONE,     /* every process has been dealt with */
} launch_stop_do_t;

#define LAUNCH_KILL_WAIT_US 2000000 /* after SIGKILL, the wait for its exit */

typedef struct launch_stopper {
    const hil_set_t *set;
    int *order, n;
    int k, phase;
    int64_t until;
} launch_stopper_t;

/* s->order is allocated: launch_stopper_clear() frees it. */
void launch_stopper_init(launch_stopper_t *s, const hil_set_t *set);
void launch_stopper_clear(launch_stopper_t *s);
/* running[i]: set->procs[i] is alive. */
launch_stop_do_t launch_stopper_next(launch_stopper_t *s, const int *running, int64_t now_us, int *who);

/* Two sets on one URL. A launcher's own HEARTBEAT (name "hil-launch")
 * carries launch_detail() as its detail. A heartbeat that this launch did
 * not start belongs to the same distributed set, and is no reason to
 * refuse, only when this launch runs one host's part (host != NULL) and it
 * comes from a process of the set that is not selected here, or from a
 * launcher of the same set. */
char *launch_detail(const char *set_name, const char *host, const char *run_dir); /* g_free() */
int launch_heartbeat_same_set(const hil_set_t *set, const char *host, const char *name, const char *detail);

/* Create a new run directory under parent, named after the UTC time
 * (YYYYmmdd-HHMMSS), with "-2", "-3" ... when that exists already (two runs
 * started in the same second). mkdir() decides, so two launchers racing
 * never share one. Returns the path (g_free()), or NULL with *err. */
char *launch_run_dir_create(const char *parent, GDateTime *when, GError **err);

/* Copy src into run_dir/config/ under its own path (a leading "config/"
 * or "/" dropped, "../" written as "up/"); a file copied already is kept.
 * 1 if copied, 0 if it was there, -1 with *err when it cannot be read or
 * written. */
int launch_copy_file(const char *run_dir, const char *src, GError **err);
/* The config files among args (NULL-terminated, argv[0] excluded): every
 * argument, or VALUE of --opt=VALUE, naming a regular, non-executable file
 * outside run_dir, copied with launch_copy_file(). The number copied, or
 * -1 with *err at the first failure. */
int launch_copy_configs(const char *run_dir, char *const *args, GError **err);

/* A line a process prints on stdout for the run's manifest.ini:
 * "manifest: [GROUP] KEY = VALUE" (hil-camera's calibration error draw,
 * docs/OPERATIONS.md). 1 with *group, *key, *value (g_free() each), or 0:
 * not such a line, or one for a group the launcher writes itself ([run],
 * [process NAME]), or a group or key GKeyFile cannot hold. */
int launch_manifest_line(const char *line, char **group, char **key, char **value);

/* The live status: simulated time, real-time factor, |Delta P|, m0 and the
 * health of every process; NAN for what is not known yet. */
typedef struct launch_status {
    double sim_s, rtf, dP_m, m0_kg;
    int n;
    const char *const *names;
    const launch_health_t *health;
} launch_status_t;
/* One line, no newline; g_free(). */
char *launch_status_format(const launch_status_t *s);
/* The status line's |Delta P| from a CONTROLLER_STATUS of mode with
 * relative position dP_I: only while the controller commands on a
 * measurement (APPROACH, CAPTURED); held (WAIT, SAFE, ABORT) its status
 * carries zeros, which are no distance: NAN. */
double launch_status_dP(int mode, const double dP_I[3]);

#ifdef __cplusplus
}
#endif
