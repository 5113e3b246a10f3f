/* One run of a process set, the life of hil-launch (launch/main_launch.c):
 * the LCM URL (given, or picked free with --lcm-url auto), another set on
 * it refused, the processes started in dependency order and watched by
 * their heartbeats, the run ended by launch/launch_judge.h's rules (or the
 * controller's verdict, a crash, a signal), the set stopped in order, the
 * run directory written (launch/launch_rundir.h). Runs a GLib main loop on
 * the default context. */
#pragma once

#include <glib.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The command line of hil-launch; the strings are GOption's (g_free()). */
typedef struct launch_opts {
    gchar *scenario, *until, *only, *host, *run_dir, *lcm_url, *bin, *auto_ports, *lanes;
    gchar *auth, *key_file; /* --auth on|off|auto, --key-file PATH (over the set's [set] auth, key_file) */
    gchar *run_id_hex;      /* --run-id: 16 hex digits, the same on every host of a set (NULL: drawn), or none */
    gint64 run_id;          /* --run-id parsed by launch_opts_check(), 0 if not given */
    gboolean no_run_id;     /* --run-id=none: the processes run outside any run (they take every run) */
    gchar **append_args;    /* --append-args PROCESS:ARGS, repeatable (hil_set_append_args) */
    int auto_lo, auto_hi;   /* --auto-ports, set by launch_opts_check() */
    gboolean lockstep, realtime, dry_run;
    gdouble duration, timeout, probe, warmup;
    gint64 seed;
} launch_opts_t;

/* The defaults: seed 1, probe 1.5 s, warm-up 10 s. */
void launch_opts_init(launch_opts_t *o);
void launch_opts_clear(launch_opts_t *o);
/* The values' ranges, and --auto-ports parsed. -1 with *err (the line
 * hil-launch prints before exiting 2). */
int launch_opts_check(launch_opts_t *o, GError **err);

/* --help's description: what a run does and the exit statuses; g_free(). */
char *launch_help_description(void);

/* Run set_file with o: the exit status of hil-launch (2: bad set file or
 * command line, else launch_exit_status()). */
int launch_run(const launch_opts_t *o, const char *set_file);

#ifdef __cplusplus
}
#endif
