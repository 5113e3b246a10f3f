/* Process sets as data: which processes make up a run of the testbed, with
 * what arguments, in which order, and how each is watched and stopped.
 * The files live in config/sets/ (format: config/sets/README.md); hil-launch
 * runs them, and the tests and benchmarks take their process lists from
 * them instead of spelling them out.
 *
 *   GError *err = NULL;
 *   hil_set_t *set = hil_set_load("config/sets/plant-side.ini", "build/bin", &err);
 *   if (!set) { fprintf(stderr, "hil-launch: %s\n", err->message); return 2; }
 *   hil_set_vars_t v = {.clock = "lockstep", .lcm_url = url, .seed = 1, ...};
 *   for (int i = 0; i < set->n; i++) {          // already in start order
 *       char **argv = hil_set_argv(set, &set->procs[i], &v, &err);
 *       ...spawn...; g_strfreev(argv);
 *   }
 *   hil_set_destroy(set);
 *
 * The loader is pure (GKeyFile and the file system only): no LCM, no
 * processes. Every error is one line "FILE:LINE: [group] key: message". */
#pragma once

#include <glib.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_SET_ERROR (hil_set_error_quark())
GQuark hil_set_error_quark(void);

/* GError codes in HIL_SET_ERROR. */
typedef enum hil_set_error_code {
    HIL_SET_ERROR_FILE = 1, /* the file cannot be read */
    HIL_SET_ERROR_SYNTAX,   /* not INI, a group or key given twice, an unknown group */
    HIL_SET_ERROR_KEY,      /* an unknown key (a typo) */
    HIL_SET_ERROR_VALUE,    /* a missing or malformed value, an unknown placeholder */
    HIL_SET_ERROR_EXEC,     /* the executable is not there */
    HIL_SET_ERROR_DEPEND,   /* after = an unknown process, or a dependency cycle */
    HIL_SET_ERROR_SELECT,   /* hil_set_select(): an unknown name, nothing selected */
} hil_set_error_code_t;

/* Clock modes, as a bit set (hil_set_proc_t.modes). */
#define HIL_SET_REALTIME 0x1u
#define HIL_SET_LOCKSTEP 0x2u

typedef enum hil_set_ready {
    HIL_SET_READY_HEARTBEAT = 0, /* ready at its first HEARTBEAT (the default) */
    HIL_SET_READY_STARTED = 1,   /* ready once started (a lockstep participant beats
                                    only once the clock runs; a tool without a bus) */
} hil_set_ready_t;

typedef enum hil_set_restart {
    HIL_SET_RESTART_NEVER = 0,
    HIL_SET_RESTART_ON_FAILURE = 1, /* a non-zero exit or a signal, up to restart_limit times */
} hil_set_restart_t;

typedef enum hil_set_role {
    HIL_SET_ROLE_PROCESS = 0,  /* a producer or consumer */
    HIL_SET_ROLE_CLOCK = 1,    /* the lockstep master: started last, stopped first */
    HIL_SET_ROLE_RECORDER = 2, /* started first, stopped last after the drain */
} hil_set_role_t;

/* One [process NAME] group. NAME is the process's node name: the name in
 * its HEARTBEAT and, for a lockstep participant, in hil-clock's list. */
typedef struct hil_set_proc {
    char *name;
    char *exec;      /* as written */
    char *exec_path; /* resolved against bin_dir or PATH; NULL when not checked */
    char *args;      /* shell-quoted template, placeholders unexpanded ("" if none) */
    char **env;      /* NULL-terminated "KEY=VALUE" templates */
    char **after;    /* NULL-terminated names started and ready before this one */
    hil_set_ready_t ready;
    double ready_delay_s;   /* ready = started: ready this long after the start (a recorder's
                               subscription being made) */
    double ready_timeout_s; /* first heartbeat within this after the start, else never ready */
    double silence_s;       /* heartbeats may pause this long once started (0: not watched) */
    hil_set_restart_t restart;
    int restart_limit;
    int stop_signal; /* SIGTERM unless stop_signal = INT, HUP, ... */
    double stop_grace_s;
    char *host;   /* host tag */
    int lockstep; /* a lockstep participant */
    hil_set_role_t role;
    unsigned modes; /* HIL_SET_REALTIME | HIL_SET_LOCKSTEP: the modes it runs in */
    int selected;   /* hil_set_select() */
    int line;       /* of its group header */
} hil_set_proc_t;

/* [set] lanes (common/hil_node.h, docs/LOCKSTEP.md "Lanes"). */
enum { HIL_SET_LANES_AUTO = 0, HIL_SET_LANES_ON = 1, HIL_SET_LANES_OFF = 2 };
/* [set] auth (common/hil_auth.h, docs/OPERATIONS.md "Authenticated buses"). */
enum { HIL_SET_AUTH_AUTO = 0, HIL_SET_AUTH_ON = 1, HIL_SET_AUTH_OFF = 2 };

/* The set. Read-only for callers; owned by the set. */
typedef struct hil_set {
    char *path;
    char *name;           /* the file's base name without .ini */
    char *description;    /* [set] description */
    unsigned mode;        /* [set] mode: the default clock mode (one HIL_SET_* bit) */
    double duration_s;    /* [set] duration, simulated s (0: until stopped) */
    double drain_s;       /* [set] drain: wall s between the last producer's stop and the recorder's */
    char **safe_first;    /* [set] safe_first: stopped first, in this order, when a process fails */
    int lanes;            /* [set] lanes: HIL_SET_LANES_* (auto: on in lockstep, off in real time) */
    int auth;             /* [set] auth: HIL_SET_AUTH_* (auto: on when the LCM URL leaves the host, ttl > 0) */
    char *key_file;       /* [set] key_file: absolute, or resolved against the set file's directory; NULL: none */
    char *auth_where;     /* "FILE:LINE: [set] auth" (the [set] line when absent), for what the launcher finds */
    char *key_file_where; /* "FILE:LINE: [set] key_file" likewise */
    int n;
    hil_set_proc_t *procs; /* in start order: every process after those it names in after,
                              otherwise in file order */
} hil_set_t;

/* Read and check path. bin_dir: where an exec without '/' is looked for
 * before PATH; NULL to skip the executable check (listing, tests of the
 * format). Returns NULL with *err set (one line naming file, line, group
 * and key). The caller must call hil_set_destroy(). */
hil_set_t *hil_set_load(const char *path, const char *bin_dir, GError **err);
void hil_set_destroy(hil_set_t *set);

const hil_set_proc_t *hil_set_find(const hil_set_t *set, const char *name);

/* hil-launch --append-args=PROCESS:ARGS: ARGS (shell-quoted, placeholders
 * allowed) appended to process PROCESS's args template. 0, or -1 with *err
 * (HIL_SET_ERROR_SELECT: no process of that name, the set's names listed;
 * HIL_SET_ERROR_VALUE: no "PROCESS:", or ARGS a shell would not split). */
int hil_set_append_args(hil_set_t *set, const char *spec, GError **err);

/* Mark what runs here: processes whose modes include mode, and of those
 * the names in only (comma-separated, NULL: all) and the host tag host
 * (NULL: all). -1 with *err on an unknown name in only or when nothing is
 * left. Returns the number selected. */
int hil_set_select(hil_set_t *set, unsigned mode, const char *only, const char *host, GError **err);

/* Comma-separated names of the lockstep participants among the processes
 * of mode (the clock excepted): with all_hosts, every such process of the
 * set; otherwise only the selected ones. The caller must g_free() it. */
char *hil_set_participants(const hil_set_t *set, unsigned mode, int all_hosts);

/* What the placeholders of args and env stand for. */
typedef struct hil_set_vars {
    const char *clock;        /* {clock}: realtime or lockstep */
    const char *lcm_url;      /* {lcm_url} */
    const char *run_dir;      /* {run_dir} */
    const char *scenario;     /* {scenario} */
    const char *duration;     /* {duration}: simulated s */
    const char *participants; /* {participants} */
    int64_t seed;             /* {seed}, and {seed+N} for N = 0..999 */
} hil_set_vars_t;

/* argv of proc: exec_path (or exec) and its args, split as a shell would
 * and with every placeholder replaced ({name} is proc's name). NULL with
 * *err when a value is missing (a NULL field that args use). The caller
 * must g_strfreev() it. */
char **hil_set_argv(const hil_set_t *set, const hil_set_proc_t *proc, const hil_set_vars_t *v, GError **err);

/* proc's env entries, expanded likewise ("KEY=VALUE"), NULL-terminated;
 * g_strfreev() it. */
char **hil_set_env(const hil_set_t *set, const hil_set_proc_t *proc, const hil_set_vars_t *v, GError **err);

/* Replace the placeholders of one string; NULL with *err naming the
 * unknown or unset placeholder (where: "FILE:LINE: [group] key" prefix). */
char *hil_set_expand(const char *tmpl, const char *name, const hil_set_vars_t *v, const char *where, GError **err);

/* Name of a signal number ("TERM"), and back (-1 if unknown). */
const char *hil_set_signal_name(int sig);
int hil_set_signal_parse(const char *name);

#ifdef __cplusplus
}
#endif
