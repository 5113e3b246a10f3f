/* One process of a hil-launch set (launch/launch_run.c): its command line
 * and environment, its start in a process group of its own, its output
 * read line by line, signals to its group, its reaping, and what the
 * launcher keeps of it for the manifest. The launcher hears of each output
 * line and of the exit through the callbacks given to launch_child_init(). */
#pragma once

#include <stdint.h>
#include <stdio.h>

#include <glib.h>

#include "launch/hil_set.h"
#include "launch/launch.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum launch_child_state {
    LAUNCH_CHILD_PENDING,
    LAUNCH_CHILD_RUNNING,
    LAUNCH_CHILD_EXITED,
    LAUNCH_CHILD_SKIPPED
} launch_child_state_t;

typedef struct launch_child launch_child_t;
/* One line of its stdout or stderr, without the newline. */
typedef void (*launch_child_line_fn)(void *user, launch_child_t *c, const char *line);
/* It was reaped: c->status, c->state (EXITED) and c->w.running are set. */
typedef void (*launch_child_exit_fn)(void *user, launch_child_t *c);

struct launch_child {
    const hil_set_proc_t *p;
    char **argv, **env;
    launch_child_state_t state;
    GPid pid;
    int restarts;
    int status; /* last wait status, as waitpid gives it */
    int ready;
    launch_watch_t w;
    int fd[2];
    guint fd_src[2];
    GString *partial[2];
    FILE *log; /* logs/NAME.log, its output kept whole; NULL: none */
    int64_t restart_at;
    int64_t crashed_at; /* lockstep: a non-zero exit, judged a moment later */
    /* resources and rejects, for the manifest (make soak reads them) */
    long rss_first_kib, rss_warm_kib, rss_last_kib, rss_max_kib;
    int64_t rejects; /* sum over reasons, from its last HEARTBEAT */
    int64_t msgs_in, msgs_out;
    char *intr_detail; /* its heartbeat's "second publisher on ..." detail, if it said one */
    GArray *pids;      /* every pid it had (process groups to clean up) */
    launch_child_line_fn on_line;
    launch_child_exit_fn on_exit;
    void *user;
};

/* Monotonic time in us, the clock of every launch_watch_t. */
int64_t launch_mono_us(void);

/* c for p, PENDING if p is selected, else SKIPPED; launch_child_clear()
 * releases it. */
void launch_child_init(launch_child_t *c, const hil_set_proc_t *p, launch_child_line_fn on_line,
                       launch_child_exit_fn on_exit, void *user);
/* SIGKILL to every process group it had (no orphans, whatever happened),
 * then frees what it holds. */
void launch_child_clear(launch_child_t *c);

/* Its command line and environment (this process's, LCM_DEFAULT_URL=url,
 * then the set's env for it). -1 with *err, from hil_set_argv() or
 * hil_set_env(). */
int launch_child_prepare(launch_child_t *c, const hil_set_t *set, const hil_set_vars_t *vars, const char *url,
                         GError **err);

/* Start it in a process group of its own, killed with the launcher
 * (PR_SET_PDEATHSIG); its output and exit are watched on the default main
 * context. sim_paced: see launch_watch_t. -1 with *err. */
int launch_child_spawn(launch_child_t *c, int sim_paced, GError **err);

/* A plain process, outside a set (hil-campaign's runs, the tests' and
 * benchmarks' processes, tests/testproc.h), started by the same GLib
 * spawner: argv[0] a path, stdout into out_path and stderr into err_path
 * (the same path: one file for both; truncated, made if missing; NULL:
 * this process's), in
 * directory cwd (NULL: this one), in a process group of its own when
 * own_group. Not reaped: the caller waits for it (waitpid()). The pid, or
 * -1 with *err ("cannot write PATH: ..." or why it could not be run). */
GPid launch_child_spawn_plain(const char *const *argv, const char *out_path, const char *err_path, const char *cwd,
                              int own_group, GError **err);

/* sig to its process group, else to the process alone. */
void launch_child_signal(launch_child_t *c, int sig);

/* After the main loop: read to its end what it wrote last. */
void launch_child_drain(launch_child_t *c);

/* Once a second at most (*last_us): the RSS of each running child of
 * c[0..n-1]; the sample warmup_s after its start is the baseline that make
 * soak compares the end against. */
void launch_child_sample_rss(launch_child_t *c, int n, int64_t now_us, int64_t *last_us, double warmup_s);

/* "exit status N", "killed by SIGNAME" or "wait status N"; g_free(). */
char *launch_child_describe_status(int status);

#ifdef __cplusplus
}
#endif
