/* hil-launch: run a process set (a config/sets/ file, common/hil_set.h) as
 * one run of the testbed: start it in dependency order, watch every
 * process's heartbeats, end the run by itself (--until done, a duration, a
 * timeout, a failure), stop the set in order (clock and producers first,
 * the recorder last after a drain) and leave a run directory with the
 * log, the configs used, every process's output and a manifest.
 * The decisions (exit status, health, stop order) are in tools/launch.c. */
#include <errno.h>
#include <fcntl.h>
#include <glib-unix.h>
#include <glib/gstdio.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_node.h"
#include "common/hil_set.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "tools/launch.h"

#define PROG "hil-launch"
#define TICK_MS 50
/* on_tick() this late: hil-launch itself did not run (stopped, or starved) */
#define STALL_US 1000000
#define RESTART_DELAY_US 500000
#define LAUNCH_DONE_AFTER_S 0.1 /* lockstep: simulated time run on after the controller's verdict */
#define CRASH_JUDGE_US 300000 /* lockstep: time for the clock's ABORT to be seen */

typedef enum cstate { C_PENDING, C_RUNNING, C_EXITED, C_SKIPPED } cstate_t;

typedef struct child {
    const hil_set_proc_t *p;
    char **argv, **env;
    cstate_t state;
    GPid pid;
    int restarts;
    int status; /* last wait status, as waitpid gives it */
    int ready;
    launch_watch_t w;
    int fd[2];
    guint fd_src[2];
    GString *partial[2];
    FILE *log;
    int64_t restart_at;
    int64_t crashed_at; /* lockstep: a non-zero exit, judged a moment later */
    /* resources and rejects, for the manifest (make soak reads them) */
    long rss_first_kib, rss_warm_kib, rss_last_kib, rss_max_kib;
    int64_t rejects; /* sum over reasons, from its last HEARTBEAT */
    int64_t msgs_in, msgs_out;
    GArray *pids; /* every pid it had (process groups to clean up) */
} child_t;

typedef struct opts {
    gchar *scenario, *until, *only, *host, *run_dir, *lcm_url, *bin, *mode_arg, *auto_ports, *lanes;
    int auto_lo, auto_hi;
    gboolean lockstep, realtime, dry_run;
    gdouble duration, timeout, probe, warmup;
    gint64 seed;
} opts_t;

typedef struct launcher {
    opts_t o;
    hil_set_t *set;
    unsigned mode;
    child_t *c;
    int n;
    hil_node_t *node;
    GMainLoop *loop;
    char *url, *run_dir, *participants, *duration_arg;
    int lanes; /* HIL_LCM_LANES of the set's processes and of the launcher */
    hil_set_vars_t vars;
    int64_t t0_us; /* monotonic start of the run (first spawn) */
    launch_end_t end;
    char *end_detail;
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
    int64_t last_tick_us; /* monotonic time of the last on_tick() */
    char *busy; /* who else is on the URL */
    long probe_msgs;
    /* status */
    double sim_s, rtf, dP, m0;
    double last_sim_s;
    int64_t last_status_us, last_rtf_us;
    int tty;
    double warmup_s; /* --warmup */
    int64_t last_rss_us;
    FILE *console; /* launch.log */
    GHashTable *foreign; /* names of heartbeats not from this launch, warned once */
    char *start_iso;
} launcher_t;

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* ---- console ---------------------------------------------------------------- */

static void clear_status(launcher_t *L)
{
    if (L->tty && L->last_status_us)
        fputs("\r\033[K", stdout);
}

static void say(launcher_t *L, const char *fmt, ...) G_GNUC_PRINTF(2, 3);
static void say(launcher_t *L, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *msg = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    clear_status(L);
    fprintf(stdout, PROG ": %s\n", msg);
    fflush(stdout);
    if (L->console) {
        fprintf(L->console, PROG ": %s\n", msg);
        fflush(L->console);
    }
    g_free(msg);
}

static void child_line(launcher_t *L, child_t *c, const char *line)
{
    clear_status(L);
    fprintf(stdout, "%s | %s\n", c->p->name, line);
    fflush(stdout);
    if (L->console)
        fprintf(L->console, "%s | %s\n", c->p->name, line);
}

static void status_line(launcher_t *L, int force, const char *label)
{
    int64_t now = mono_us();
    int64_t period = L->tty ? 250000 : 5000000;
    if (!force && L->last_status_us && now - L->last_status_us < period)
        return;
    const char **names = g_new0(const char *, L->n);
    launch_health_t *h = g_new0(launch_health_t, L->n);
    int k = 0;
    for (int i = 0; i < L->n; i++) {
        if (!L->c[i].p->selected)
            continue;
        names[k] = L->c[i].p->name;
        h[k] = L->c[i].state == C_PENDING ? LAUNCH_HEALTH_STARTING : launch_health(L->c[i].p, &L->c[i].w, now);
        k++;
    }
    if (L->mode == HIL_SET_REALTIME && L->t0_us)
        L->sim_s = (double)(now - L->t0_us) * 1e-6, L->rtf = 1.0;
    launch_status_t s = {
        .sim_s = L->sim_s, .rtf = L->rtf, .dP_m = L->dP, .m0_kg = L->m0, .n = k, .names = names, .health = h};
    char *line = launch_status_format(&s);
    if (label) {
        say(L, "%s: %s", label, line);
    } else if (L->tty) {
        fprintf(stdout, "\r\033[K%s", line);
        fflush(stdout);
    } else {
        fprintf(stdout, PROG ": status: %s\n", line);
        fflush(stdout);
    }
    L->last_status_us = now;
    g_free(line);
    g_free(names);
    g_free(h);
}

/* ---- the end ---------------------------------------------------------------- */

static void begin_stop(launcher_t *L, launch_end_t why, const char *fmt, ...) G_GNUC_PRINTF(3, 4);
static void begin_stop(launcher_t *L, launch_end_t why, const char *fmt, ...)
{
    if (L->end == LAUNCH_END_NONE) {
        va_list ap;
        va_start(ap, fmt);
        L->end_detail = g_strdup_vprintf(fmt, ap);
        va_end(ap);
        L->end = why;
        status_line(L, 1, "at the end");
        say(L, "%s: %s; stopping the set", launch_end_name(why), L->end_detail);
    }
    if (L->stopping)
        return;
    L->stopping = 1;
    for (int i = 0; i < L->n; i++)
        if (L->c[i].state == C_PENDING)
            L->c[i].state = C_SKIPPED;
}

/* ---- processes ------------------------------------------------------------- */

static void child_setup(gpointer user)
{
    pid_t parent = (pid_t)GPOINTER_TO_INT(user);
    setpgid(0, 0); /* its own group: Ctrl-C reaches the launcher only, which stops the set in order */
    prctl(PR_SET_PDEATHSIG, SIGKILL); /* no orphans, even if the launcher is killed */
    if (getppid() != parent)
        _exit(127);
}

static gboolean on_output(gint fd, GIOCondition cond, gpointer user);

typedef struct fdref {
    launcher_t *L;
    int child, which;
} fdref_t;

static void on_exit_cb(GPid pid, gint status, gpointer user);

typedef struct exitref {
    launcher_t *L;
    int child;
} exitref_t;

static int spawn(launcher_t *L, int i)
{
    child_t *c = &L->c[i];
    GError *e = NULL;
    int out = -1, err = -1;
    GPid pid;
    if (!g_spawn_async_with_pipes(NULL, c->argv, c->env, G_SPAWN_DO_NOT_REAP_CHILD | G_SPAWN_STDIN_FROM_DEV_NULL,
                                  child_setup, GINT_TO_POINTER(getpid()), &pid, NULL, &out, &err, &e)) {
        say(L, "%s: cannot start %s: %s", c->p->name, c->argv[0], e->message);
        g_error_free(e);
        return -1;
    }
    setpgid(pid, pid); /* also from here: no race with the first kill */
    c->pid = pid;
    g_array_append_val(c->pids, pid);
    c->state = C_RUNNING;
    c->w = (launch_watch_t){.started_us = mono_us(),
                            .running = 1,
                            .sim_paced = L->mode == HIL_SET_LOCKSTEP && c->p->lockstep};
    c->ready = 0; /* on_tick: ready = started after ready_delay; heartbeat: on_heartbeat */
    int fds[2] = {out, err};
    for (int k = 0; k < 2; k++) {
        fcntl(fds[k], F_SETFL, fcntl(fds[k], F_GETFL) | O_NONBLOCK);
        c->fd[k] = fds[k];
        fdref_t *r = g_new(fdref_t, 1);
        *r = (fdref_t){L, i, k};
        c->fd_src[k] = g_unix_fd_add_full(G_PRIORITY_DEFAULT, fds[k], G_IO_IN | G_IO_HUP | G_IO_ERR, on_output, r,
                                          g_free);
    }
    exitref_t *x = g_new(exitref_t, 1);
    *x = (exitref_t){L, i};
    g_child_watch_add_full(G_PRIORITY_DEFAULT, pid, on_exit_cb, x, g_free);
    if (!L->t0_us)
        L->t0_us = mono_us();
    say(L, "%s: started (pid %d)%s", c->p->name, (int)pid, c->restarts ? " again" : "");
    return 0;
}

static void flush_partial(launcher_t *L, child_t *c, int k)
{
    if (c->partial[k]->len) {
        child_line(L, c, c->partial[k]->str);
        g_string_truncate(c->partial[k], 0);
    }
}

static gboolean on_output(gint fd, GIOCondition cond, gpointer user)
{
    (void)cond;
    fdref_t *r = user;
    launcher_t *L = r->L;
    child_t *c = &L->c[r->child];
    char buf[8192];
    for (;;) {
        ssize_t n = read(fd, buf, sizeof buf);
        if (n > 0) {
            if (c->log)
                fwrite(buf, 1, (size_t)n, c->log); /* kept whole */
            for (ssize_t k = 0; k < n; k++) {
                if (buf[k] == '\n') {
                    child_line(L, c, c->partial[r->which]->str);
                    g_string_truncate(c->partial[r->which], 0);
                } else {
                    g_string_append_c(c->partial[r->which], buf[k]);
                }
            }
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EINTR))
            return G_SOURCE_CONTINUE;
        /* end of file: the process closed it (exited) */
        flush_partial(L, c, r->which);
        if (c->log)
            fflush(c->log);
        close(fd);
        c->fd[r->which] = -1;
        c->fd_src[r->which] = 0;
        return G_SOURCE_REMOVE;
    }
}

static char *describe_status(int status)
{
    if (WIFEXITED(status))
        return g_strdup_printf("exit status %d", WEXITSTATUS(status));
    if (WIFSIGNALED(status))
        return g_strdup_printf("killed by SIG%s", hil_set_signal_name(WTERMSIG(status)));
    return g_strdup_printf("wait status %d", status);
}

static void on_exit_cb(GPid pid, gint status, gpointer user)
{
    exitref_t *x = user;
    launcher_t *L = x->L;
    child_t *c = &L->c[x->child];
    g_spawn_close_pid(pid);
    kill(-pid, SIGKILL); /* whatever it left behind in its group */
    c->status = status;
    c->state = C_EXITED;
    c->w.running = 0;
    char *how = describe_status(status);
    int ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (L->stopping) {
        say(L, "%s: stopped (%s)", c->p->name, how);
        g_free(how);
        return;
    }
    say(L, "%s: ended (%s)", c->p->name, how);
    if (c->p->role == HIL_SET_ROLE_CLOCK) {
        /* judged in on_tick, once its last ticks (STOP or ABORT) have been read */
        L->clock_ended_at = mono_us();
        L->clock_status = status;
    } else if (!ok && L->mode == HIL_SET_LOCKSTEP && c->p->lockstep) {
        /* the clock's ABORT ends every participant non-zero too: whether this
         * is the cause or a consequence is judged once the clock has had time
         * to end (on_tick) */
        c->crashed_at = mono_us();
    } else if (!ok) {
        if (c->p->restart == HIL_SET_RESTART_ON_FAILURE && c->restarts < c->p->restart_limit &&
            L->mode == HIL_SET_REALTIME) {
            c->restarts++;
            c->state = C_PENDING;
            c->restart_at = mono_us() + RESTART_DELAY_US;
            say(L, "%s: restart %d of %d", c->p->name, c->restarts, c->p->restart_limit);
        } else {
            begin_stop(L, LAUNCH_END_CRASHED, "%s %s%s", c->p->name, how,
                       c->restarts ? " (restarts used up)" : "");
        }
    }
    g_free(how);
}

/* ---- the bus ---------------------------------------------------------------- */

static child_t *child_by_name(launcher_t *L, const char *name)
{
    for (int i = 0; i < L->n; i++)
        if (strcmp(L->c[i].p->name, name) == 0)
            return &L->c[i];
    return NULL;
}

static hil_reject_t on_heartbeat(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_heartbeat_t *hb = msg;
    launcher_t *L = user;
    if (!hb->name || hb->pid == (int32_t)getpid())
        return HIL_ACCEPT;
    child_t *c = child_by_name(L, hb->name);
    int ever = 0; /* a pid this launch gave it (its last heartbeat comes after its exit) */
    for (guint k = 0; c && k < c->pids->len; k++)
        ever |= g_array_index(c->pids, GPid, k) == hb->pid;
    if (ever && !(c->state == C_RUNNING && c->pid == hb->pid))
        return HIL_ACCEPT;
    if (ever) {
        int64_t now = mono_us();
        if (!c->w.first_hb_us) {
            c->w.first_hb_us = now;
            c->ready = 1;
        }
        c->w.last_hb_us = now;
        c->w.sim_last_hb_s = (double)hb->utime * 1e-6;
        c->rejects = 0;
        for (int r = 0; r < (int)(sizeof hb->rejects / sizeof hb->rejects[0]); r++)
            c->rejects += hb->rejects[r];
        c->msgs_in = hb->msgs_in;
        c->msgs_out = hb->msgs_out;
        return HIL_ACCEPT;
    }
    /* from something this launch did not start */
    if (launch_heartbeat_same_set(L->set, L->o.host, hb->name, hb->detail))
        return HIL_ACCEPT;
    char *who = strcmp(hb->name, PROG) == 0 ? g_strdup_printf("%s (hil-launch pid %d)", hb->detail ? hb->detail : "",
                                                              (int)hb->pid)
                                            : g_strdup_printf("%s (pid %d)", hb->name, (int)hb->pid);
    if (L->probing) {
        if (!L->busy)
            L->busy = who;
        else
            g_free(who);
        return HIL_ACCEPT;
    }
    if (!g_hash_table_contains(L->foreign, who)) {
        say(L, "warning: a heartbeat on this URL from outside this set: %s", who);
        g_hash_table_add(L->foreign, who);
    } else {
        g_free(who);
    }
    return HIL_ACCEPT;
}

static hil_reject_t on_controller(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_controller_status_t *s = msg;
    launcher_t *L = user;
    L->dP = sqrt(s->dP_I[0] * s->dP_I[0] + s->dP_I[1] * s->dP_I[1] + s->dP_I[2] * s->dP_I[2]);
    if (L->o.until && !L->stopping && L->pending == LAUNCH_END_NONE) {
        launch_end_t e = launch_until_done(s->mode);
        if (e != LAUNCH_END_NONE && L->mode == HIL_SET_LOCKSTEP) {
            L->pending = e;
            L->pending_sim_s = (double)s->utime * 1e-6;
        } else if (e != LAUNCH_END_NONE) {
            begin_stop(L, e, "the controller reported %s at t=%.3f s", e == LAUNCH_END_DONE ? "CAPTURED" : "ABORT",
                       (double)s->utime * 1e-6);
        }
    }
    return HIL_ACCEPT;
}

static hil_reject_t on_mass(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    ((launcher_t *)user)->m0 = ((const hil_mass_estimate_t *)msg)->m0;
    return HIL_ACCEPT;
}

static hil_reject_t on_clock(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    launcher_t *L = user;
    double t = (double)((const hil_clock_tick_t *)msg)->utime * 1e-6;
    if (((const hil_clock_tick_t *)msg)->state == HIL_CLOCK_TICK_T_STATE_ABORT)
        L->clock_aborted = 1;
    int64_t now = mono_us();
    if (t > L->sim_s || !isfinite(L->sim_s))
        L->sim_s = t;
    /* A tick LAUNCH_DONE_AFTER_S past the verdict: every message of the
     * verdict's step has passed the recorder's fence by now. */
    if (L->pending != LAUNCH_END_NONE && !L->stopping && t >= L->pending_sim_s + LAUNCH_DONE_AFTER_S)
        begin_stop(L, L->pending, "the controller reported %s at t=%.3f s",
                   L->pending == LAUNCH_END_DONE ? "CAPTURED" : "ABORT", L->pending_sim_s);
    if (!L->last_rtf_us) {
        L->last_rtf_us = now;
        L->last_sim_s = L->sim_s;
    } else if (now - L->last_rtf_us >= 500000) {
        L->rtf = (L->sim_s - L->last_sim_s) / ((double)(now - L->last_rtf_us) * 1e-6);
        L->last_rtf_us = now;
        L->last_sim_s = L->sim_s;
    }
    return HIL_ACCEPT;
}

static void on_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)rbuf;
    (void)channel;
    ((launcher_t *)user)->probe_msgs++;
}

static gboolean on_lcm(gint fd, GIOCondition cond, gpointer user)
{
    (void)fd;
    (void)cond;
    launcher_t *L = user;
    if (hil_node_handle(L->node, 0) < 0) {
        begin_stop(L, LAUNCH_END_FAILURE, "LCM failure");
        return G_SOURCE_REMOVE;
    }
    return G_SOURCE_CONTINUE;
}

/* ---- the main loop ------------------------------------------------------------ */

static int deps_ready(launcher_t *L, const child_t *c)
{
    for (int k = 0; c->p->after[k]; k++) {
        const child_t *d = child_by_name(L, c->p->after[k]);
        if (d && d->p->selected && !(d->state == C_RUNNING && d->ready))
            return 0;
    }
    return 1;
}

static void signal_group(child_t *c, int sig)
{
    if (kill(-c->pid, sig) != 0)
        kill(c->pid, sig);
}

static int others_running(launcher_t *L)
{
    for (int i = 0; i < L->n; i++)
        if (L->c[i].state == C_RUNNING)
            return 1;
    return 0;
}

static void stop_step(launcher_t *L)
{
    int64_t now = mono_us();
    int *running = g_new0(int, L->n);
    for (;;) {
        for (int i = 0; i < L->n; i++)
            running[i] = L->c[i].state == C_RUNNING;
        int who = -1;
        launch_stop_do_t a = launch_stopper_next(&L->stopper, running, now, &who);
        if (a == LAUNCH_STOP_SIGNAL) {
            signal_group(&L->c[who], L->c[who].p->stop_signal);
        } else if (a == LAUNCH_STOP_KILL) {
            child_t *c = &L->c[who];
            say(L, "%s: no exit %.1f s after SIG%s: SIGKILL", c->p->name, c->p->stop_grace_s,
                hil_set_signal_name(c->p->stop_signal));
            signal_group(c, SIGKILL);
        } else {
            if (a == LAUNCH_STOP_DONE)
                g_main_loop_quit(L->loop); /* all stopped (or killed and not reaped: cleaned up at exit) */
            break;
        }
    }
    g_free(running);
}

/* Resident memory of pid in KiB (VmRSS), or -1. */
static long rss_kib(GPid pid)
{
    char path[64], *text = NULL;
    g_snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    long kib = -1;
    if (g_file_get_contents(path, &text, NULL, NULL)) {
        const char *l = strstr(text, "VmRSS:");
        if (l)
            kib = strtol(l + 6, NULL, 10);
    }
    g_free(text);
    return kib;
}

/* Once a second: every running child's RSS; the sample at the warm-up
 * (--warmup seconds after its start)
 * is the baseline that make soak compares the end against. */
static void sample_rss(launcher_t *L, int64_t now)
{
    if (now - L->last_rss_us < 1000000)
        return;
    L->last_rss_us = now;
    for (int i = 0; i < L->n; i++) {
        child_t *c = &L->c[i];
        if (c->state != C_RUNNING)
            continue;
        long k = rss_kib(c->pid);
        if (k < 0)
            continue;
        if (!c->rss_first_kib)
            c->rss_first_kib = k;
        if (!c->rss_warm_kib && now - c->w.started_us >= (int64_t)(L->warmup_s * 1e6))
            c->rss_warm_kib = k;
        c->rss_last_kib = k;
        if (k > c->rss_max_kib)
            c->rss_max_kib = k;
    }
}

static gboolean on_tick(gpointer user)
{
    launcher_t *L = user;
    int64_t now = mono_us();
    if (L->probing)
        return G_SOURCE_CONTINUE;
    /* hil-launch did not run for a while (SIGSTOP, a machine that starved
     * it): the heartbeats sent meanwhile may be lost in its socket's
     * buffer, and its silence is not the others'. Their silence and
     * readiness clocks go on without that time. */
    int64_t gap = L->last_tick_us ? now - L->last_tick_us - TICK_MS * 1000 : 0;
    L->last_tick_us = now;
    if (gap > STALL_US) {
        say(L, "warning: hil-launch did not run for %.1f s (stopped or starved); silence and readiness are counted "
               "without that time",
            (double)gap * 1e-6);
        for (int i = 0; i < L->n; i++) {
            if (L->c[i].w.last_hb_us)
                L->c[i].w.last_hb_us += gap;
            if (L->c[i].w.started_us)
                L->c[i].w.started_us += gap;
        }
    }
    hil_node_heartbeat(L->node, hil_wall_utime(), 1000000);
    if (hil_node_should_stop(L->node) && !L->stopping) {
        begin_stop(L, LAUNCH_END_INTERRUPTED, "signal received at t=%.3f s", isfinite(L->sim_s) ? L->sim_s : 0.0);
    }
    if (!L->stopping) {
        for (int i = 0; i < L->n; i++) {
            child_t *c = &L->c[i];
            if (c->state == C_RUNNING && !c->ready && c->p->ready == HIL_SET_READY_STARTED &&
                now - c->w.started_us >= (int64_t)(c->p->ready_delay_s * 1e6))
                c->ready = 1;
        }
        for (int i = 0; i < L->n && !L->stopping; i++) {
            child_t *c = &L->c[i];
            if (c->state == C_PENDING && c->p->selected && deps_ready(L, c) && now >= c->restart_at)
                if (spawn(L, i) != 0)
                    begin_stop(L, LAUNCH_END_FAILURE, "%s could not be started", c->p->name);
        }
        double sim_dur = g_ascii_strtod(L->duration_arg, NULL);
        int at_end = isfinite(L->sim_s) && L->sim_s >= sim_dur - 1e-3;
        int clock_ok = WIFEXITED(L->clock_status) && WEXITSTATUS(L->clock_status) == 0;
        if (L->clock_ended_at && !clock_ok && now - L->clock_ended_at > CRASH_JUDGE_US) {
            char *how = describe_status(L->clock_status);
            if ((WIFEXITED(L->clock_status) && WEXITSTATUS(L->clock_status) == 2) || L->clock_aborted)
                begin_stop(L, LAUNCH_END_LOCKSTEP, "the clock aborted the lockstep run (%s; see its lines above)",
                           how);
            else
                begin_stop(L, LAUNCH_END_CRASHED, "the clock %s", how);
            g_free(how);
        } else if (L->clock_ended_at && clock_ok && (at_end || now - L->clock_ended_at > CRASH_JUDGE_US)) {
            if (L->pending != LAUNCH_END_NONE) /* the verdict came in the run's last moments */
                begin_stop(L, L->pending, "the controller reported %s at t=%.3f s",
                           L->pending == LAUNCH_END_DONE ? "CAPTURED" : "ABORT", L->pending_sim_s);
            else if (at_end)
                begin_stop(L, L->o.until ? LAUNCH_END_TIMEOUT : LAUNCH_END_DURATION,
                           L->o.until ? "the duration (%s s) ran out before the controller's CAPTURED or ABORT"
                                      : "%s simulated s done",
                           L->duration_arg);
            else
                begin_stop(L, LAUNCH_END_INTERRUPTED, "the clock was stopped from outside at t=%.3f s, before %s s",
                           isfinite(L->sim_s) ? L->sim_s : 0.0, L->duration_arg);
        }
        for (int i = 0; i < L->n && !L->stopping; i++) {
            child_t *c = &L->c[i];
            if (c->crashed_at && now - c->crashed_at > CRASH_JUDGE_US) {
                char *how = describe_status(c->status);
                if (L->clock_aborted)
                    begin_stop(L, LAUNCH_END_LOCKSTEP, "the clock aborted the run (%s then %s)",
                               c->p->name, how);
                else
                    begin_stop(L, LAUNCH_END_CRASHED, "%s %s", c->p->name, how);
                g_free(how);
            }
            if (c->state != C_RUNNING)
                continue;
            c->w.sim_now_s = isfinite(L->sim_s) ? L->sim_s : 0.0;
            launch_health_t h = launch_health(c->p, &c->w, now);
            if (h == LAUNCH_HEALTH_NEVER_READY)
                begin_stop(L, LAUNCH_END_NEVER_READY, "%s sent no heartbeat within %.1f s of its start", c->p->name,
                           c->p->ready_timeout_s);
            else if (h == LAUNCH_HEALTH_SILENT)
                begin_stop(L, LAUNCH_END_SILENT, "%s fell silent: no heartbeat for %.1f s", c->p->name,
                           (double)(now - c->w.last_hb_us) * 1e-6);
        }
        if (!L->stopping && L->o.timeout > 0 && L->t0_us && now - L->t0_us > (int64_t)(L->o.timeout * 1e6))
            begin_stop(L, LAUNCH_END_TIMEOUT, "--timeout %.1f s (wall) passed", L->o.timeout);
        double dur = L->o.duration > 0 ? L->o.duration : L->set->duration_s;
        if (!L->stopping && L->mode == HIL_SET_REALTIME && dur > 0 && L->t0_us &&
            now - L->t0_us > (int64_t)(dur * 1e6))
            begin_stop(L, L->o.until ? LAUNCH_END_TIMEOUT : LAUNCH_END_DURATION, "%.1f s done", dur);
        if (!L->stopping && !L->clock_ended_at) {
            int any = 0;
            for (int i = 0; i < L->n; i++)
                any |= L->c[i].state == C_RUNNING || L->c[i].state == C_PENDING;
            if (!any)
                begin_stop(L, LAUNCH_END_FINISHED, "every process ended by itself");
        }
    }
    if (!L->stopping)
        sample_rss(L, now);
    if (L->stopping)
        stop_step(L);
    if (!L->stopping || others_running(L))
        status_line(L, 0, NULL);
    return G_SOURCE_CONTINUE;
}

static gboolean on_probe_end(gpointer user)
{
    launcher_t *L = user;
    g_main_loop_quit(L->loop);
    return G_SOURCE_REMOVE;
}

/* Listen on the URL for seconds before starting anything. */
static void probe(launcher_t *L, double seconds)
{
    L->probing = 1;
    g_timeout_add((guint)(seconds * 1000), on_probe_end, L);
    g_main_loop_run(L->loop);
    L->probing = 0;
}

/* ---- the run directory ------------------------------------------------------ */

/* The set file and the config files each process is given, copied. */
static void copy_configs(launcher_t *L)
{
    GError *e = NULL;
    if (launch_copy_file(L->run_dir, L->set->path, &e) < 0) {
        say(L, "warning: %s", e->message);
        g_clear_error(&e);
    }
    for (int i = 0; i < L->n; i++)
        if (L->c[i].p->selected && launch_copy_configs(L->run_dir, L->c[i].argv + 1, &e) < 0) {
            say(L, "warning: %s", e->message);
            g_clear_error(&e);
        }
}

static char *run_cmd(const char *cmd)
{
    char *out = NULL;
    int st = 0;
    if (!g_spawn_command_line_sync(cmd, &out, NULL, &st, NULL) || !g_spawn_check_wait_status(st, NULL)) {
        g_free(out);
        return g_strdup("unknown");
    }
    return g_strstrip(out);
}

static void write_manifest(launcher_t *L, const char *end_iso)
{
    GKeyFile *kf = g_key_file_new();
    char *git = run_cmd("git rev-parse HEAD");
    char *dirty = run_cmd("git status --porcelain --untracked-files=no");
    char *pkgs = run_cmd("dpkg-query -W -f=${Package}=${Version}; liblcm-dev liblcm-bin libode-dev libopencv-dev "
                         "libapriltag-dev libosmesa6-dev libeigen3-dev libglib2.0-dev check");
    g_key_file_set_string(kf, "run", "set", L->set->name);
    g_key_file_set_string(kf, "run", "set_file", L->set->path);
    g_key_file_set_string(kf, "run", "description", L->set->description);
    g_key_file_set_string(kf, "run", "mode", L->vars.clock);
    g_key_file_set_int64(kf, "run", "seed", L->o.seed);
    g_key_file_set_string(kf, "run", "scenario", L->vars.scenario);
    g_key_file_set_string(kf, "run", "duration", L->duration_arg);
    g_key_file_set_string(kf, "run", "until", L->o.until ? L->o.until : "duration");
    g_key_file_set_string(kf, "run", "lcm_url", L->url);
    g_key_file_set_string(kf, "run", "lanes", L->lanes ? "on" : "off");
    g_key_file_set_string(kf, "run", "host", g_get_host_name());
    g_key_file_set_string(kf, "run", "host_tag", L->o.host ? L->o.host : "(all)");
    g_key_file_set_string(kf, "run", "only", L->o.only ? L->o.only : "(all)");
    g_key_file_set_string(kf, "run", "git_commit", git);
    g_key_file_set_boolean(kf, "run", "git_dirty", strcmp(dirty, "") != 0 && strcmp(dirty, "unknown") != 0);
    g_key_file_set_string(kf, "run", "packages", pkgs);
    g_key_file_set_string(kf, "run", "start_time", L->start_iso);
    g_key_file_set_string(kf, "run", "end_time", end_iso ? end_iso : "");
    g_key_file_set_string(kf, "run", "exit_reason", end_iso ? launch_end_name(L->end) : "running");
    g_key_file_set_string(kf, "run", "exit_detail", L->end_detail ? L->end_detail : "");
    g_key_file_set_integer(kf, "run", "exit_status", end_iso ? launch_exit_status(L->end) : -1);
    for (int i = 0; i < L->n; i++) {
        child_t *c = &L->c[i];
        if (!c->p->selected)
            continue;
        char *g = g_strconcat("process ", c->p->name, NULL);
        char *cmd = g_strjoinv(" ", c->argv);
        g_key_file_set_string(kf, g, "argv", cmd);
        g_key_file_set_string_list(kf, g, "env", (const char *const *)c->p->env, g_strv_length(c->p->env));
        GString *pids = g_string_new(NULL);
        for (guint k = 0; k < c->pids->len; k++)
            g_string_append_printf(pids, "%s%d", k ? ";" : "", (int)g_array_index(c->pids, GPid, k));
        g_key_file_set_string(kf, g, "pids", pids->str);
        g_key_file_set_integer(kf, g, "restarts", c->restarts);
        const char *st = c->state == C_SKIPPED ? "not started" : c->state == C_PENDING ? "not started" : NULL;
        char *how = st ? g_strdup(st) : c->state == C_RUNNING ? g_strdup("running") : describe_status(c->status);
        g_key_file_set_string(kf, g, "status", how);
        if (c->w.first_hb_us) {
            g_key_file_set_double(kf, g, "first_heartbeat_s", (double)(c->w.first_hb_us - c->w.started_us) * 1e-6);
            g_key_file_set_int64(kf, g, "rejects", c->rejects);
            g_key_file_set_int64(kf, g, "msgs_in", c->msgs_in);
            g_key_file_set_int64(kf, g, "msgs_out", c->msgs_out);
        }
        if (c->rss_first_kib) {
            g_key_file_set_int64(kf, g, "rss_first_kib", c->rss_first_kib);
            g_key_file_set_int64(kf, g, "rss_warm_kib", c->rss_warm_kib);
            g_key_file_set_int64(kf, g, "rss_last_kib", c->rss_last_kib);
            g_key_file_set_int64(kf, g, "rss_max_kib", c->rss_max_kib);
        }
        g_free(how);
        g_string_free(pids, TRUE);
        g_free(cmd);
        g_free(g);
    }
    char *path = g_build_filename(L->run_dir, "manifest.ini", NULL);
    if (!g_key_file_save_to_file(kf, path, NULL))
        say(L, "cannot write %s", path);
    g_free(path);
    g_free(git);
    g_free(dirty);
    g_free(pkgs);
    g_key_file_free(kf);
}

/* ---- main -------------------------------------------------------------------- */

static char *self_bin_dir(void)
{
    char *exe = g_file_read_link("/proc/self/exe", NULL);
    char *dir = exe ? g_path_get_dirname(exe) : g_strdup("build/bin");
    g_free(exe);
    return dir;
}


/* --lcm-url auto: a port of its own in --auto-ports, with nothing heard on
 * it for the probe time; from a random port on, each port of the range is
 * tried once (at most 20). */
static char *pick_url(launcher_t *L, GError **err)
{
    int lo = L->o.auto_lo, hi = L->o.auto_hi;
    int span = hi - lo + 1;
    GRand *r = g_rand_new();
    int first = g_rand_int_range(r, 0, span);
    g_rand_free(r);
    for (int attempt = 0; attempt < span && attempt < 20; attempt++) {
        int port = lo + (first + attempt) % span;
        char *url = g_strdup_printf("udpm://239.255.76.67:%d?ttl=0", port);
        hil_node_t *node = hil_node_create(PROG, url, err);
        if (!node) {
            g_free(url);
            return NULL;
        }
        L->node = node;
        L->probe_msgs = 0;
        hil_node_subscribe_raw(node, ".*", on_raw, L);
        int fds[HIL_NODE_LANES];
        int nfd = hil_node_fds(node, fds, HIL_NODE_LANES);
        guint src[HIL_NODE_LANES];
        for (int k = 0; k < nfd; k++)
            src[k] = g_unix_fd_add(fds[k], G_IO_IN, on_lcm, L);
        probe(L, L->o.probe > 0 ? L->o.probe : 1.0);
        for (int k = 0; k < nfd; k++)
            g_source_remove(src[k]);
        hil_node_destroy(node);
        L->node = NULL;
        if (L->probe_msgs == 0)
            return url;
        say(L, "--lcm-url auto: port %d carries traffic (%ld messages); trying another", port, L->probe_msgs);
        g_free(url);
    }
    g_set_error(err, HIL_SET_ERROR, 0, "--lcm-url auto: every port tried in %d-%d carries traffic", lo, hi);
    return NULL;
}

int main(int argc, char **argv)
{
    launcher_t L = {.end = LAUNCH_END_NONE, .sim_s = NAN, .rtf = NAN, .dP = NAN, .m0 = NAN};
    opts_t *o = &L.o;
    o->seed = 1;
    o->probe = 1.5;
    o->warmup = 10.0;
    GOptionEntry entries[] = {
        {"scenario", 0, 0, G_OPTION_ARG_FILENAME, &o->scenario,
         "Scenario file for {scenario} (default config/scenario/paper.ini)", "FILE"},
        {"lockstep", 0, 0, G_OPTION_ARG_NONE, &o->lockstep, "Run in lockstep (default: the set's mode)", NULL},
        {"realtime", 0, 0, G_OPTION_ARG_NONE, &o->realtime, "Run in real time (default: the set's mode)", NULL},
        {"until", 0, 0, G_OPTION_ARG_STRING, &o->until,
         "done: end at the controller's CAPTURED (exit 0) or ABORT (exit 3)", "done"},
        {"duration", 'd', 0, G_OPTION_ARG_DOUBLE, &o->duration,
         "Seconds to run (lockstep: simulated; default: the set's duration; 0 and none: until stopped)", "S"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &o->timeout, "Wall seconds after which the run ends as timeout (exit 4)",
         "S"},
        {"only", 0, 0, G_OPTION_ARG_STRING, &o->only, "Start only these processes (comma-separated names)", "NAMES"},
        {"host", 0, 0, G_OPTION_ARG_STRING, &o->host,
         "Start only the processes with this host tag (the rest run on other hosts)", "TAG"},
        {"run-dir", 0, 0, G_OPTION_ARG_FILENAME, &o->run_dir,
         "Run directory to create (default runs/<UTC time>, -2, -3 ... if taken)", "DIR"},
        {"lcm-url", 'u', 0, G_OPTION_ARG_STRING, &o->lcm_url,
         "LCM URL of the set; 'auto': a free port of its own (default $LCM_DEFAULT_URL, else LCM's)", "URL"},
        {"auto-ports", 0, 0, G_OPTION_ARG_STRING, &o->auto_ports,
         "Port range of --lcm-url auto on 239.255.76.67 (default 7700-7899)", "LO-HI"},
        {"lanes", 0, 0, G_OPTION_ARG_STRING, &o->lanes,
         "on: the busiest channels on ports of their own (HIL_LCM_LANES, docs/LOCKSTEP.md); off: one port; "
         "auto: on in lockstep (default: the set's [set] lanes, else auto)",
         "on|off|auto"},
        {"seed", 's', 0, G_OPTION_ARG_INT64, &o->seed, "Seed for {seed} and {seed+N} (default 1)", "N"},
        {"bin", 0, 0, G_OPTION_ARG_FILENAME, &o->bin,
         "Where executables named without '/' are found first (default: hil-launch's directory)", "DIR"},
        {"probe", 0, 0, G_OPTION_ARG_DOUBLE, &o->probe,
         "Seconds to listen for another set on the URL before starting (default 1.5; 0: no check)", "S"},
        {"warmup", 0, 0, G_OPTION_ARG_DOUBLE, &o->warmup,
         "Wall s after a process's start at which its RSS baseline is taken for the manifest (default 10)", "S"},
        {"dry-run", 'n', 0, G_OPTION_ARG_NONE, &o->dry_run, "Check the set and print the commands; start nothing", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    char *table = launch_exit_table();
    char *desc = g_strdup_printf(
        "Starts the processes of SET (config/sets/*.ini; format in config/sets/README.md) in\n"
        "dependency order, prefixes each one's output with its name, watches their\n"
        "HEARTBEATs, and stops the set in order (clock and producers first, recorder last\n"
        "after a drain) at the end: --until done, the duration, --timeout, a failure or\n"
        "SIGINT/SIGTERM. The run directory holds run.lcmlog (the set's recorder),\n"
        "logs/NAME.log, config/ (copies of the files used), launch.log and manifest.ini.\n\n"
        "Exit status:\n%s",
        table);
    g_autoptr(GOptionContext) ctx = g_option_context_new("SET - run a process set of the HIL testbed");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_option_context_set_description(ctx, desc);
    g_autoptr(GError) err = NULL;
    int status = 2;
    if (!g_option_context_parse(ctx, &argc, &argv, &err)) {
        fprintf(stderr, PROG ": %s\n", err->message);
        goto out_opts;
    }
    if (argc != 2) {
        fprintf(stderr, PROG ": expected one SET file, got %d arguments (see --help)\n", argc - 1);
        goto out_opts;
    }
    if ((o->lockstep && o->realtime) || (o->until && strcmp(o->until, "done") != 0) || !(o->duration >= 0) ||
        !(o->timeout >= 0) || !(o->probe >= 0) || !(o->warmup >= 0) || !isfinite(o->duration) || !isfinite(o->timeout)) {
        fprintf(stderr, PROG ": --lockstep and --realtime exclude each other; --until takes 'done'; --duration, "
                        "--timeout and --probe are finite seconds >= 0\n");
        goto out_opts;
    }
    o->auto_lo = 7700;
    o->auto_hi = 7899;
    if (o->auto_ports && (sscanf(o->auto_ports, "%d-%d", &o->auto_lo, &o->auto_hi) != 2 || o->auto_lo < 1024 ||
                          o->auto_hi > 65535 || o->auto_lo > o->auto_hi)) {
        fprintf(stderr, PROG ": --auto-ports: expected LO-HI within 1024-65535, got '%s'\n", o->auto_ports);
        goto out_opts;
    }
    char *bin = o->bin ? g_strdup(o->bin) : self_bin_dir();
    L.set = hil_set_load(argv[1], bin, &err);
    g_free(bin);
    if (!L.set) {
        fprintf(stderr, PROG ": %s\n", err->message);
        goto out_opts;
    }
    L.mode = o->lockstep ? HIL_SET_LOCKSTEP : o->realtime ? HIL_SET_REALTIME : L.set->mode;
    int lanes = L.set->lanes;
    if (o->lanes)
        lanes = strcmp(o->lanes, "on") == 0    ? HIL_SET_LANES_ON
                : strcmp(o->lanes, "off") == 0 ? HIL_SET_LANES_OFF
                : strcmp(o->lanes, "auto") == 0 ? HIL_SET_LANES_AUTO
                                                : -1;
    if (lanes < 0) {
        fprintf(stderr, PROG ": --lanes: expected on, off or auto, got '%s'\n", o->lanes);
        goto out_set;
    }
    L.lanes = lanes == HIL_SET_LANES_ON || (lanes == HIL_SET_LANES_AUTO && L.mode == HIL_SET_LOCKSTEP);
    /* the launcher's own node and, through the environment, every process */
    g_setenv("HIL_LCM_LANES", L.lanes ? "on" : "off", TRUE);
    if (hil_set_select(L.set, L.mode, o->only, o->host, &err) < 0) {
        fprintf(stderr, PROG ": %s\n", err->message);
        goto out_set;
    }
    double dur = o->duration > 0 ? o->duration : L.set->duration_s;
    L.duration_arg = dur > 0 ? g_strdup_printf("%g", dur) : g_strdup("1e7");
    L.participants = hil_set_participants(L.set, L.mode, o->only == NULL);
    L.loop = g_main_loop_new(NULL, FALSE);
    L.foreign = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    L.tty = isatty(STDOUT_FILENO);
    L.warmup_s = o->warmup;

    /* the URL */
    if (o->lcm_url && strcmp(o->lcm_url, "auto") == 0) {
        if (o->dry_run) {
            L.url = g_strdup("udpm://239.255.76.67:(auto)?ttl=0");
        } else {
            L.url = pick_url(&L, &err);
            if (!L.url) {
                fprintf(stderr, PROG ": %s\n", err->message);
                status = launch_exit_status(LAUNCH_END_FAILURE);
                goto out_loop;
            }
        }
    } else {
        L.url = g_strdup(o->lcm_url && *o->lcm_url ? o->lcm_url : hil_node_default_url());
    }

    /* the run directory */
    if (o->dry_run) {
        L.run_dir = g_strdup(o->run_dir ? o->run_dir : "runs/<UTC time>");
    } else if (o->run_dir) {
        if (g_mkdir_with_parents(o->run_dir, 0755) != 0 || g_file_test(o->run_dir, G_FILE_TEST_IS_DIR) == 0) {
            fprintf(stderr, PROG ": --run-dir %s: cannot create it\n", o->run_dir);
            goto out_loop;
        }
        char *m = g_build_filename(o->run_dir, "manifest.ini", NULL);
        int used = g_file_test(m, G_FILE_TEST_EXISTS);
        g_free(m);
        if (used) {
            fprintf(stderr, PROG ": --run-dir %s: holds a run already (manifest.ini)\n", o->run_dir);
            goto out_loop;
        }
        L.run_dir = g_strdup(o->run_dir);
    }

    L.vars = (hil_set_vars_t){.clock = L.mode == HIL_SET_LOCKSTEP ? "lockstep" : "realtime",
                              .lcm_url = L.url,
                              .run_dir = NULL,
                              .scenario = o->scenario ? o->scenario : "config/scenario/paper.ini",
                              .duration = L.duration_arg,
                              .participants = L.participants,
                              .seed = o->seed};

    /* every command line now, so that nothing starts if one cannot be made */
    L.n = L.set->n;
    L.c = g_new0(child_t, L.n);
    if (!o->dry_run && !L.run_dir) {
        GDateTime *now = g_date_time_new_now_utc();
        L.run_dir = launch_run_dir_create("runs", now, &err);
        g_date_time_unref(now);
        if (!L.run_dir) {
            fprintf(stderr, PROG ": %s\n", err->message);
            status = launch_exit_status(LAUNCH_END_FAILURE);
            goto out_children;
        }
    }
    L.vars.run_dir = L.run_dir;
    for (int i = 0; i < L.n; i++) {
        child_t *c = &L.c[i];
        c->p = &L.set->procs[i];
        c->state = c->p->selected ? C_PENDING : C_SKIPPED;
        c->pids = g_array_new(FALSE, FALSE, sizeof(GPid));
        c->fd[0] = c->fd[1] = -1;
        c->partial[0] = g_string_new(NULL);
        c->partial[1] = g_string_new(NULL);
        c->argv = hil_set_argv(L.set, c->p, &L.vars, &err);
        char **env = c->argv ? hil_set_env(L.set, c->p, &L.vars, &err) : NULL;
        if (!c->argv || !env) {
            fprintf(stderr, PROG ": %s\n", err->message);
            g_strfreev(env);
            goto out_children;
        }
        c->env = g_get_environ();
        c->env = g_environ_setenv(c->env, "LCM_DEFAULT_URL", L.url, TRUE);
        for (int k = 0; env[k]; k++) {
            char *eq = strchr(env[k], '=');
            *eq = '\0';
            c->env = g_environ_setenv(c->env, env[k], eq + 1, TRUE);
        }
        g_strfreev(env);
    }
    if (o->dry_run) {
        printf("set %s (%s): %s, duration %s, LCM %s\n", L.set->name, L.set->description, L.vars.clock,
               L.duration_arg, L.url);
        for (int i = 0; i < L.n; i++) {
            if (!L.c[i].p->selected)
                continue;
            char *cmd = g_strjoinv(" ", L.c[i].argv);
            printf("%s: %s\n", L.c[i].p->name, cmd);
            g_free(cmd);
        }
        status = 0;
        goto out_children;
    }

    /* the bus: another set on this URL? */
    L.node = hil_node_create(PROG, L.url, &err);
    if (!L.node) {
        fprintf(stderr, PROG ": %s\n", err->message);
        status = launch_exit_status(LAUNCH_END_FAILURE);
        goto out_children;
    }
    if (hil_node_subscribe_flags(L.node, "HEARTBEAT", HIL_MSG(hil_heartbeat_t), HIL_SUB_NO_SEQ_CHECK, on_heartbeat,
                                 &L) != 0 ||
        hil_node_subscribe_flags(L.node, "CONTROLLER_STATUS", HIL_MSG(hil_controller_status_t), 0, on_controller,
                                 &L) != 0 ||
        hil_node_subscribe_flags(L.node, "MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), 0, on_mass, &L) != 0 ||
        hil_node_subscribe_flags(L.node, "CLOCK", HIL_MSG(hil_clock_tick_t), HIL_SUB_NO_SEQ_CHECK, on_clock, &L) !=
            0) {
        fprintf(stderr, PROG ": cannot subscribe on %s\n", L.url);
        status = launch_exit_status(LAUNCH_END_FAILURE);
        goto out_node;
    }
    hil_node_set_queue_capacity(L.node, 1000);
    int lcm_fds[HIL_NODE_LANES];
    int n_lcm_fds = hil_node_fds(L.node, lcm_fds, HIL_NODE_LANES);
    guint lcm_src[HIL_NODE_LANES];
    for (int k = 0; k < n_lcm_fds; k++)
        lcm_src[k] = g_unix_fd_add(lcm_fds[k], G_IO_IN, on_lcm, &L);
    if (o->probe > 0 && !(o->lcm_url && strcmp(o->lcm_url, "auto") == 0)) /* auto: probed already */
        probe(&L, o->probe);
    if (L.busy) {
        fprintf(stderr, PROG ": %s is in use by another set: %s; nothing started\n", L.url, L.busy);
        g_rmdir(L.run_dir); /* still empty */
        status = launch_exit_status(LAUNCH_END_BUSY);
        for (int k = 0; k < n_lcm_fds; k++)
            g_source_remove(lcm_src[k]);
        goto out_node;
    }

    GDateTime *start = g_date_time_new_now_utc();
    L.start_iso = g_date_time_format_iso8601(start);
    g_date_time_unref(start);
    char *logs = g_build_filename(L.run_dir, "logs", NULL);
    g_mkdir_with_parents(logs, 0755);
    char *cl = g_build_filename(L.run_dir, "launch.log", NULL);
    L.console = fopen(cl, "w");
    g_free(cl);
    for (int i = 0; i < L.n; i++) {
        if (!L.c[i].p->selected)
            continue;
        char *lp = g_strdup_printf("%s/%s.log", logs, L.c[i].p->name);
        L.c[i].log = fopen(lp, "w");
        g_free(lp);
    }
    g_free(logs);
    copy_configs(&L);
    write_manifest(&L, NULL);
    char *detail = launch_detail(L.set->name, o->host, L.run_dir);
    hil_node_set_state(L.node, HIL_HEARTBEAT_T_STATE_RUNNING, detail);
    g_free(detail);
    say(&L, "set %s, %s, %s s%s, LCM %s, run directory %s", L.set->name, L.vars.clock, L.duration_arg,
        o->until ? ", until done" : "", L.url, L.run_dir);

    launch_stopper_init(&L.stopper, L.set);
    guint tick = g_timeout_add(TICK_MS, on_tick, &L);
    on_tick(&L);
    g_main_loop_run(L.loop);
    g_source_remove(tick);
    /* drain what the processes wrote last */
    for (int i = 0; i < L.n; i++)
        for (int k = 0; k < 2; k++)
            if (L.c[i].fd[k] >= 0) {
                g_source_remove(L.c[i].fd_src[k]);
                fdref_t r = {&L, i, k};
                fcntl(L.c[i].fd[k], F_SETFL, fcntl(L.c[i].fd[k], F_GETFL) & ~O_NONBLOCK);
                while (on_output(L.c[i].fd[k], G_IO_IN, &r) == G_SOURCE_CONTINUE)
                    ;
            }
    if (L.tty)
        fputs("\r\033[K", stdout);
    for (int k = 0; k < n_lcm_fds; k++)
        g_source_remove(lcm_src[k]);

    GDateTime *end = g_date_time_new_now_utc();
    char *end_iso = g_date_time_format_iso8601(end);
    g_date_time_unref(end);
    status = launch_exit_status(L.end);
    write_manifest(&L, end_iso);
    g_free(end_iso);
    if (L.end == LAUNCH_END_INTERRUPTED)
        say(&L, "interrupted: the run in %s is truncated (exit %d)", L.run_dir, status);
    else if (status == 0)
        say(&L, "done (%s): %s", launch_end_name(L.end), L.run_dir);
    else
        say(&L, "failed (%s, exit %d): %s; see %s/logs/", launch_end_name(L.end), status, L.end_detail, L.run_dir);

out_node:
    hil_node_destroy(L.node);
out_children:
    for (int i = 0; i < L.n; i++) {
        child_t *c = &L.c[i];
        for (guint k = 0; c->pids && k < c->pids->len; k++)
            kill(-g_array_index(c->pids, GPid, k), SIGKILL); /* no orphans, whatever happened */
        if (c->log)
            fclose(c->log);
        g_strfreev(c->argv);
        g_strfreev(c->env);
        if (c->pids)
            g_array_free(c->pids, TRUE);
        for (int k = 0; k < 2; k++)
            if (c->partial[k])
                g_string_free(c->partial[k], TRUE);
    }
    g_free(L.c);
    launch_stopper_clear(&L.stopper);
    if (L.console)
        fclose(L.console);
out_loop:
    g_free(L.url);
    g_free(L.run_dir);
    g_free(L.participants);
    g_free(L.duration_arg);
    g_free(L.end_detail);
    g_free(L.busy);
    g_free(L.start_iso);
    if (L.foreign)
        g_hash_table_destroy(L.foreign);
    if (L.loop)
        g_main_loop_unref(L.loop);
out_set:
    hil_set_destroy(L.set);
out_opts:
    g_free(table);
    g_free(desc);
    g_free(o->scenario);
    g_free(o->until);
    g_free(o->only);
    g_free(o->host);
    g_free(o->run_dir);
    g_free(o->lcm_url);
    g_free(o->bin);
    g_free(o->mode_arg);
    g_free(o->auto_ports);
    g_free(o->lanes);
    return status;
}
