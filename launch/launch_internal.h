/* Private to hil-launch's launch module (launch/launch_run.c sets a run up
 * and tears it down, launch/launch_loop.c runs it): the launcher's state
 * and the handlers the set-up installs. Not a public header. */
#pragma once

#include <stdint.h>
#include <stdio.h>

#include <glib.h>

#include "common/hil_node.h"
#include "launch/hil_set.h"
#include "launch/launch.h"
#include "launch/launch_child.h"
#include "launch/launch_claim.h"
#include "launch/launch_rates.h"
#include "launch/launch_run.h"

#define LAUNCH_PROG "hil-launch"
#define LAUNCH_TICK_MS 50

typedef struct launcher {
    const launch_opts_t *o;
    hil_set_t *set;
    unsigned mode;
    launch_child_t *c;
    int n;
    hil_node_t *node;
    GMainLoop *loop;
    char *url, *run_dir, *participants, *duration_arg;
    int lanes;      /* HIL_LCM_LANES of the set's processes and of the launcher */
    int auth;       /* authenticated bus: HIL_AUTH_KEY_FILE of the set's processes and of the launcher */
    char *key_file; /* its key file (absolute), NULL with auth off */
    hil_set_vars_t vars;
    int64_t t0_us; /* monotonic start of the run (first spawn) */
    launch_end_t end;
    char *end_detail;
    int64_t run_id;               /* the run's identity (--run-id, or drawn) */
    int64_t verdict_owner[3];     /* first sender of CONTROLLER_STATUS, MASS_ESTIMATE, CLOCK (launch_loop.c) */
    int64_t verdict_owner_us[3];  /* when each owner was last heard (launch_mono_us) */
    int verdict_intruder_said[3]; /* a second sender of them named once */
    int end_detail_named;         /* SECOND_PUBLISHER: end_detail is the process's own naming of the sender */
    /* lockstep --until done: the controller's verdict, acted on once the
     * clock has moved on past it (so the recorder has its step's messages) */
    launch_end_t pending;
    double pending_sim_s;
    /* stopping */
    int stopping;
    launch_stopper_t stopper;
    /* probe */
    int clock_aborted;      /* a CLOCK tick with state ABORT was seen */
    int64_t clock_ended_at; /* the clock exited */
    int clock_status;       /* its wait status */
    int probing;
    int64_t last_tick_us;                    /* monotonic time of the last launch_on_tick() */
    char *busy;                              /* who else is on the URL */
    int claim_fd[LAUNCH_CLAIM_MAX], n_claim; /* the URL's claim on this host (launch/launch_claim.h) */
    long probe_msgs;
    /* status */
    double sim_s, rtf, dP, m0;
    double last_sim_s;
    int64_t last_status_us, last_rtf_us;
    int tty;
    int64_t last_rss_us;
    launch_sink_t *console; /* launch.log */
    GHashTable *foreign;    /* names of heartbeats not from this launch, warned once */
    char *start_iso;
    GKeyFile *reported;   /* the processes' "manifest:" lines (launch_manifest_line()), for manifest.ini */
    char *bin_dir;        /* where the set's executables were looked for */
    launch_rates_t rates; /* the set's rates, asked of its producers (launch/launch_rates.h) */
} launcher_t;

/* "hil-launch: MSG" on stdout and in launch.log. */
void launch_say(launcher_t *L, const char *fmt, ...) G_GNUC_PRINTF(2, 3);

/* The launch_child_t callbacks (user: the launcher). */
void launch_on_child_line(void *user, launch_child_t *c, const char *line);
void launch_on_child_exit(void *user, launch_child_t *c);

/* HEARTBEAT, CONTROLLER_STATUS, MASS_ESTIMATE and CLOCK on L->node. -1 if
 * one cannot be subscribed. */
int launch_subscribe(launcher_t *L);
/* A GLib fd source on one of L->node's sockets. */
gboolean launch_on_lcm(gint fd, GIOCondition cond, gpointer user);
/* --lcm-url auto's probe: counts every message (user: the launcher). */
void launch_on_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
/* Every LAUNCH_TICK_MS: start, watch, judge, stop (user: the launcher). */
gboolean launch_on_tick(gpointer user);
