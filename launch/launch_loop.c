/* A run of hil-launch while it goes (launch/launch_internal.h): the console,
 * the processes' exits, what the bus says, and the tick that starts, watches,
 * judges (launch/launch_judge.h) and stops the set. */
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_clock.h"
#include "common/hil_proc.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "launch/launch_internal.h"
#include "launch/launch_judge.h"

/* launch_on_tick() this late: hil-launch itself did not run (stopped, or starved) */
#define STALL_US 1000000
#define RESTART_DELAY_US 500000

/* ---- console ---------------------------------------------------------------- */

static void clear_status(launcher_t *L)
{
    if (L->tty && L->last_status_us)
        fputs("\r\033[K", stdout);
}

void launch_say(launcher_t *L, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *msg = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    clear_status(L);
    fprintf(stdout, LAUNCH_PROG ": %s\n", msg);
    fflush(stdout);
    launch_sink_printf(L->console, LAUNCH_PROG ": %s\n", msg);
    g_free(msg);
}

void launch_on_child_line(void *user, launch_child_t *c, const char *line)
{
    launcher_t *L = user;
    clear_status(L);
    fprintf(stdout, "%s | %s\n", c->p->name, line);
    fflush(stdout);
    launch_sink_printf(L->console, "%s | %s\n", c->p->name, line);
    char *group, *key, *value;
    if (L->reported && launch_manifest_line(line, &group, &key, &value)) {
        g_key_file_set_value(L->reported, group, key, value);
        g_free(group);
        g_free(key);
        g_free(value);
    }
}

static void status_line(launcher_t *L, int force, const char *label)
{
    int64_t now = launch_mono_us();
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
        h[k] =
            L->c[i].state == LAUNCH_CHILD_PENDING ? LAUNCH_HEALTH_STARTING : launch_health(L->c[i].p, &L->c[i].w, now);
        k++;
    }
    if (L->mode == HIL_SET_REALTIME && L->t0_us)
        L->sim_s = (double)(now - L->t0_us) * 1e-6, L->rtf = 1.0;
    launch_status_t s = {
        .sim_s = L->sim_s, .rtf = L->rtf, .dP_m = L->dP, .m0_kg = L->m0, .n = k, .names = names, .health = h};
    char *line = launch_status_format(&s);
    if (label) {
        launch_say(L, "%s: %s", label, line);
    } else if (L->tty) {
        fprintf(stdout, "\r\033[K%s", line);
        fflush(stdout);
    } else {
        fprintf(stdout, LAUNCH_PROG ": status: %s\n", line);
        fflush(stdout);
    }
    L->last_status_us = now;
    g_free(line);
    g_free(names);
    g_free(h);
}

/* ---- the end ---------------------------------------------------------------- */

/* The run ends for why (the first end wins; detail is taken); the tick
 * then runs the stop sequence. */
static void end_run(launcher_t *L, launch_end_t why, char *detail)
{
    if (L->end == LAUNCH_END_NONE) {
        L->end_detail = detail;
        L->end = why;
        status_line(L, 1, "at the end");
        launch_say(L, "%s: %s; stopping the set", launch_end_name(why), L->end_detail);
    } else {
        g_free(detail);
    }
    if (L->stopping)
        return;
    L->stopping = 1;
    for (int i = 0; i < L->n; i++)
        if (L->c[i].state == LAUNCH_CHILD_PENDING)
            L->c[i].state = LAUNCH_CHILD_SKIPPED;
}

static void begin_stop(launcher_t *L, launch_end_t why, const char *fmt, ...) G_GNUC_PRINTF(3, 4);
static void begin_stop(launcher_t *L, launch_end_t why, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *detail = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    end_run(L, why, detail);
}

/* ---- processes ------------------------------------------------------------- */

/* detail, with the set's names of the pids it mentions ("pid N)") that
 * this launch started: "...; pid N is [process NAME]". Takes detail. */
static char *name_pids(launcher_t *L, char *detail)
{
    GString *s = g_string_new(detail);
    for (int i = 0; i < L->n; i++)
        for (guint k = 0; L->c[i].pids && k < L->c[i].pids->len; k++) {
            char *needle = g_strdup_printf("pid %d)", (int)g_array_index(L->c[i].pids, GPid, k));
            if (strstr(detail, needle))
                g_string_append_printf(s, "; pid %d is [process %s]", (int)g_array_index(L->c[i].pids, GPid, k),
                                       L->c[i].p->name);
            g_free(needle);
        }
    g_free(detail);
    return g_string_free(s, FALSE);
}

void launch_on_child_exit(void *user, launch_child_t *c)
{
    launcher_t *L = user;
    int status = c->status;
    char *how = launch_child_describe_status(status);
    int ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (WIFEXITED(status) && WEXITSTATUS(status) == HIL_EXIT_SECOND_PUBLISHER && !L->stopping) {
        /* it went safe on a second publisher: the set stops, naming the sender (its heartbeat's words, if
         * they came first; else they replace these when they come) */
        L->end_detail_named = c->intr_detail != NULL;
        if (c->intr_detail)
            end_run(L, LAUNCH_END_SECOND_PUBLISHER,
                    name_pids(L, g_strdup_printf("%s, seen by %s", c->intr_detail, c->p->name)));
        else
            begin_stop(L, LAUNCH_END_SECOND_PUBLISHER,
                       "%s exited %d: a second publisher on a command channel (see "
                       "logs/%s.log)",
                       c->p->name, HIL_EXIT_SECOND_PUBLISHER, c->p->name);
        g_free(how);
        return;
    }
    if (L->stopping) {
        launch_say(L, "%s: stopped (%s)", c->p->name, how);
        g_free(how);
        return;
    }
    launch_say(L, "%s: ended (%s)", c->p->name, how);
    if (c->p->role == HIL_SET_ROLE_CLOCK) {
        /* judged by launch_judge(), once its last ticks (STOP or ABORT) have been read */
        L->clock_ended_at = launch_mono_us();
        L->clock_status = status;
    } else if (!ok && L->mode == HIL_SET_LOCKSTEP && c->p->lockstep) {
        /* the clock's ABORT ends every participant non-zero too: whether this
         * is the cause or a consequence is judged once the clock has had time
         * to end (launch_judge()) */
        c->crashed_at = launch_mono_us();
    } else if (!ok) {
        if (c->p->restart == HIL_SET_RESTART_ON_FAILURE && c->restarts < c->p->restart_limit &&
            L->mode == HIL_SET_REALTIME) {
            c->restarts++;
            c->state = LAUNCH_CHILD_PENDING;
            /* at least its channels' handover time (launch/launch_rates.h): its
             * owner is silent from its exit to past the restart's start, so
             * its new sender is taken as a restart, not as a second publisher */
            int64_t wait = RESTART_DELAY_US;
            int ci = (int)(c - L->c);
            if (ci >= 0 && ci < L->rates.n && L->rates.handover[ci] > wait)
                wait = L->rates.handover[ci];
            c->restart_at = launch_mono_us() + wait;
            launch_say(L, "%s: restart %d of %d", c->p->name, c->restarts, c->p->restart_limit);
        } else {
            begin_stop(L, LAUNCH_END_CRASHED, "%s %s%s", c->p->name, how, c->restarts ? " (restarts used up)" : "");
        }
    }
    g_free(how);
}

static int spawn(launcher_t *L, launch_child_t *c)
{
    GError *e = NULL;
    if (launch_child_spawn(c, L->mode == HIL_SET_LOCKSTEP && c->p->lockstep, &e) != 0) {
        launch_say(L, "%s: cannot start %s: %s", c->p->name, c->argv[0], e->message);
        g_error_free(e);
        return -1;
    }
    if (!L->t0_us)
        L->t0_us = launch_mono_us();
    launch_say(L, "%s: started (pid %d)%s", c->p->name, (int)c->pid, c->restarts ? " again" : "");
    return 0;
}

static launch_child_t *child_by_name(launcher_t *L, const char *name)
{
    for (int i = 0; i < L->n; i++)
        if (strcmp(L->c[i].p->name, name) == 0)
            return &L->c[i];
    return NULL;
}

static int deps_ready(launcher_t *L, const launch_child_t *c)
{
    for (int k = 0; c->p->after[k]; k++) {
        const launch_child_t *d = child_by_name(L, c->p->after[k]);
        if (d && d->p->selected && !(d->state == LAUNCH_CHILD_RUNNING && d->ready))
            return 0;
    }
    return 1;
}

/* ---- the bus ---------------------------------------------------------------- */

static hil_reject_t on_heartbeat(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_heartbeat_t *hb = msg;
    launcher_t *L = user;
    if (!hb->name || hb->pid == (int32_t)getpid())
        return HIL_ACCEPT;
    launch_child_t *c = child_by_name(L, hb->name);
    int ever = 0; /* a pid this launch gave it (its last heartbeat comes after its exit) */
    for (guint k = 0; c && k < c->pids->len; k++)
        ever |= g_array_index(c->pids, GPid, k) == hb->pid;
    if (ever && hb->detail && g_str_has_prefix(hb->detail, "second publisher on ")) {
        /* (its last heartbeat may come after its exit) */
        g_free(c->intr_detail);
        c->intr_detail = g_strdup(hb->detail);
        if (L->end == LAUNCH_END_SECOND_PUBLISHER && !L->end_detail_named) {
            L->end_detail_named = 1;
            g_free(L->end_detail);
            L->end_detail = name_pids(L, g_strdup_printf("%s, seen by %s", hb->detail, c->p->name));
        }
    }
    if (ever && !(c->state == LAUNCH_CHILD_RUNNING && c->pid == hb->pid))
        return HIL_ACCEPT;
    if (ever) {
        int64_t now = launch_mono_us();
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
    if (launch_heartbeat_same_set(L->set, L->o->host, hb->name, hb->detail))
        return HIL_ACCEPT;
    char *who = strcmp(hb->name, LAUNCH_PROG) == 0
                    ? g_strdup_printf("%s (hil-launch pid %d)", hb->detail ? hb->detail : "", (int)hb->pid)
                    : g_strdup_printf("%s (pid %d)", hb->name, (int)hb->pid);
    if (L->probing) {
        if (!L->busy)
            L->busy = who;
        else
            g_free(who);
        return HIL_ACCEPT;
    }
    if (!g_hash_table_contains(L->foreign, who)) {
        launch_say(L, "warning: a heartbeat on this URL from outside this set: %s", who);
        g_hash_table_add(L->foreign, who);
    } else {
        g_free(who);
    }
    return HIL_ACCEPT;
}

/* The launcher's node hears every run on the URL (it watches for other
 * sets), so the channels it judges the run by take only this run's messages
 * (a replayed or stray CONTROLLER_STATUS saying CAPTURED never ends it), and
 * of each channel only its owner's: the first sender, handed over after the
 * owner's silence as a participant's node does (hil_node_owner_handover_us(),
 * the floor: a restarted controller is heard again). */
static hil_reject_t own_sender(launcher_t *L, int idx, const char *channel, int64_t run_id, int64_t sender)
{
    if (L->run_id == 0)
        return HIL_ACCEPT;
    if (run_id != L->run_id)
        return HIL_REJECT_FOREIGN_RUN;
    int64_t now = launch_mono_us();
    if (!L->verdict_owner[idx] || sender == L->verdict_owner[idx] ||
        now - L->verdict_owner_us[idx] > hil_node_owner_handover_us(0.0)) {
        L->verdict_owner[idx] = sender;
        L->verdict_owner_us[idx] = now;
        return HIL_ACCEPT;
    }
    if (!L->verdict_intruder_said[idx]) {
        launch_say(L, "warning: %s from a second sender %016" PRIx64 " of this run ignored (owner %016" PRIx64 ")",
                   channel, (uint64_t)sender, (uint64_t)L->verdict_owner[idx]);
        L->verdict_intruder_said[idx] = 1;
    }
    return HIL_REJECT_SECOND_PUBLISHER;
}

static hil_reject_t on_controller(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_controller_status_t *s = msg;
    launcher_t *L = user;
    hil_reject_t r = own_sender(L, 0, "CONTROLLER_STATUS", s->run_id, s->sender);
    if (r != HIL_ACCEPT)
        return r;
    L->dP = launch_status_dP(s->mode, s->dP_I);
    if (L->o->until && !L->stopping && L->pending == LAUNCH_END_NONE) {
        launch_end_t e = launch_until_done(s->mode);
        if (e != LAUNCH_END_NONE && L->mode == HIL_SET_LOCKSTEP) {
            L->pending = e;
            L->pending_sim_s = (double)s->utime * 1e-6;
        } else if (e != LAUNCH_END_NONE) {
            end_run(L, e, launch_judge_verdict_detail(e, (double)s->utime * 1e-6));
        }
    }
    return HIL_ACCEPT;
}

static hil_reject_t on_mass(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_mass_estimate_t *m = msg;
    hil_reject_t r = own_sender(user, 1, "MASS_ESTIMATE", m->run_id, m->sender);
    if (r == HIL_ACCEPT)
        ((launcher_t *)user)->m0 = m->m0;
    return r;
}

static hil_reject_t on_clock(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    launcher_t *L = user;
    hil_reject_t r =
        own_sender(L, 2, "CLOCK", ((const hil_clock_tick_t *)msg)->run_id, ((const hil_clock_tick_t *)msg)->sender);
    if (r != HIL_ACCEPT)
        return r;
    double t = (double)((const hil_clock_tick_t *)msg)->utime * 1e-6;
    if (((const hil_clock_tick_t *)msg)->state == HIL_CLOCK_TICK_T_STATE_ABORT)
        L->clock_aborted = 1;
    int64_t now = launch_mono_us();
    if (t > L->sim_s || !isfinite(L->sim_s))
        L->sim_s = t;
    /* A tick HIL_VERDICT_AFTER_S past the verdict: every message of the
     * verdict's step has passed the recorder's fence by now. */
    if (L->pending != LAUNCH_END_NONE && !L->stopping && t >= L->pending_sim_s + HIL_VERDICT_AFTER_S)
        end_run(L, L->pending, launch_judge_verdict_detail(L->pending, L->pending_sim_s));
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

void launch_on_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)rbuf;
    (void)channel;
    ((launcher_t *)user)->probe_msgs++;
}

gboolean launch_on_lcm(gint fd, GIOCondition cond, gpointer user)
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

int launch_subscribe(launcher_t *L)
{
    if (hil_node_subscribe_flags(L->node, "HEARTBEAT", HIL_MSG(hil_heartbeat_t), HIL_SUB_NO_SEQ_CHECK, on_heartbeat,
                                 L) != 0 ||
        hil_node_subscribe_flags(L->node, "CONTROLLER_STATUS", HIL_MSG(hil_controller_status_t), 0, on_controller, L) !=
            0 ||
        hil_node_subscribe_flags(L->node, "MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), 0, on_mass, L) != 0 ||
        hil_node_subscribe_flags(L->node, "CLOCK", HIL_MSG(hil_clock_tick_t), HIL_SUB_NO_SEQ_CHECK, on_clock, L) != 0)
        return -1;
    return 0;
}

/* ---- the main loop ------------------------------------------------------------ */

static int others_running(launcher_t *L)
{
    for (int i = 0; i < L->n; i++)
        if (L->c[i].state == LAUNCH_CHILD_RUNNING)
            return 1;
    return 0;
}

static void stop_step(launcher_t *L)
{
    int64_t now = launch_mono_us();
    int *running = g_new0(int, L->n);
    for (;;) {
        for (int i = 0; i < L->n; i++)
            running[i] = L->c[i].state == LAUNCH_CHILD_RUNNING;
        int who = -1;
        launch_stop_do_t a = launch_stopper_next(&L->stopper, running, now, &who);
        if (a == LAUNCH_STOP_SIGNAL) {
            launch_child_signal(&L->c[who], L->c[who].p->stop_signal);
        } else if (a == LAUNCH_STOP_KILL) {
            launch_child_t *c = &L->c[who];
            launch_say(L, "%s: no exit %.1f s after SIG%s: SIGKILL", c->p->name, c->p->stop_grace_s,
                       hil_set_signal_name(c->p->stop_signal));
            launch_child_signal(c, SIGKILL);
        } else {
            if (a == LAUNCH_STOP_DONE)
                g_main_loop_quit(L->loop); /* all stopped (or killed and not reaped: cleaned up at exit) */
            break;
        }
    }
    g_free(running);
}

/* What the judge needs of the run now. */
static void judge(launcher_t *L, int64_t now)
{
    double sim_now = isfinite(L->sim_s) ? L->sim_s : 0.0;
    launch_judge_proc_t *procs = g_new0(launch_judge_proc_t, L->n);
    for (int i = 0; i < L->n; i++) {
        launch_child_t *c = &L->c[i];
        if (c->state == LAUNCH_CHILD_RUNNING)
            c->w.sim_now_s = sim_now;
        procs[i] = (launch_judge_proc_t){.p = c->p,
                                         .w = c->w,
                                         .running = c->state == LAUNCH_CHILD_RUNNING,
                                         .pending = c->state == LAUNCH_CHILD_PENDING,
                                         .crashed_at_us = c->crashed_at,
                                         .status = c->status};
    }
    launch_judge_in_t in = {.now_us = now,
                            .t0_us = L->t0_us,
                            .mode = L->mode,
                            .until_done = L->o->until != NULL,
                            .timeout_s = L->o->timeout,
                            .duration_s = L->o->duration > 0 ? L->o->duration : L->set->duration_s,
                            .duration_arg = L->duration_arg,
                            .sim_s = L->sim_s,
                            .clock_ended_us = L->clock_ended_at,
                            .clock_status = L->clock_status,
                            .clock_aborted = L->clock_aborted,
                            .pending = L->pending,
                            .pending_sim_s = L->pending_sim_s,
                            .n = L->n,
                            .procs = procs};
    char *detail = NULL;
    launch_end_t e = launch_judge(&in, &detail);
    if (e != LAUNCH_END_NONE)
        end_run(L, e, detail);
    g_free(procs);
}

gboolean launch_on_tick(gpointer user)
{
    launcher_t *L = user;
    int64_t now = launch_mono_us();
    if (L->probing)
        return G_SOURCE_CONTINUE;
    /* hil-launch did not run for a while (SIGSTOP, a machine that starved
     * it): the heartbeats sent meanwhile may be lost in its socket's
     * buffer, and its silence is not the others'. Their silence and
     * readiness clocks go on without that time. */
    int64_t gap = L->last_tick_us ? now - L->last_tick_us - LAUNCH_TICK_MS * 1000 : 0;
    L->last_tick_us = now;
    if (gap > STALL_US) {
        launch_say(L,
                   "warning: hil-launch did not run for %.1f s (stopped or starved); silence and readiness are counted "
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
    /* before the start step: after a signal nothing more is started */
    if (hil_node_should_stop(L->node) && !L->stopping)
        begin_stop(L, LAUNCH_END_INTERRUPTED, "signal received at t=%.3f s", isfinite(L->sim_s) ? L->sim_s : 0.0);
    if (!L->stopping) {
        for (int i = 0; i < L->n; i++) {
            launch_child_t *c = &L->c[i];
            if (c->state == LAUNCH_CHILD_RUNNING && !c->ready && c->p->ready == HIL_SET_READY_STARTED &&
                now - c->w.started_us >= (int64_t)(c->p->ready_delay_s * 1e6))
                c->ready = 1;
        }
        for (int i = 0; i < L->n && !L->stopping; i++) {
            launch_child_t *c = &L->c[i];
            if (c->state == LAUNCH_CHILD_PENDING && c->p->selected && deps_ready(L, c) && now >= c->restart_at)
                if (spawn(L, c) != 0)
                    begin_stop(L, LAUNCH_END_FAILURE, "%s could not be started", c->p->name);
        }
        if (!L->stopping)
            judge(L, now);
    }
    if (!L->stopping)
        launch_child_sample_rss(L->c, L->n, now, &L->last_rss_us, L->o->warmup);
    if (L->stopping)
        stop_step(L);
    if (!L->stopping || others_running(L))
        status_line(L, 0, NULL);
    return G_SOURCE_CONTINUE;
}
