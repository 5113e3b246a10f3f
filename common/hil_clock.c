/* Time for every process, real time or lockstep (common/hil_clock.h).
 * The lockstep participant side of docs/LOCKSTEP.md. */
#include "common/hil_clock.h"

#include "common/hil_fence.h"
#include "common/hil_time.h"

#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_master.h"
#include "common/hil_seqlist.h"

#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"

/* Longest single wait on LCM, so that a stop request is seen promptly even
 * when a signal went to another thread. */
#define HIL_CLOCK_POLL_MS 100

struct hil_clock {
    hil_node_t *node;
    hil_clock_mode_t mode;

    /* real time */
    int64_t mono_to_epoch_us;

    /* lockstep: the last tick as recorded by the handler ... */
    int have_tick;
    int64_t tick_seq;
    int64_t tick_utime;
    int8_t tick_state;
    int tick_n_fence; /* the length of that tick's own fence */
    int resend_seen;  /* a repeat of tick_seq arrived */
    int have_cand;    /* ticks off the expected sequence (a monitor that lost one, or forged) */
    int64_t cand_seq;
    int cand_n;
    hil_seqlist_t *pending; /* the fences of the ticks heard and not yet applied, merged */

    /* ... and the step being worked on by the process */
    int started;
    int64_t cur_seq;
    int64_t now;
    int working;          /* hil_clock_wait() returned OK for cur_seq, not yet acked */
    int acked;            /* cur_seq is acked (else: not due, or working) */
    int64_t ack_next;     /* the next_utime the master has from us (our deadline) */
    int64_t last_ack_seq; /* the step of our last ack (-1: none) */
    int outside_said;     /* warned once: published while not in a step */
    GPtrArray *ack_ch;    /* what the current ack says was published (resent as is) */
    GArray *ack_seq;

    /* CPU accounting (HIL_CLOCK_STATS): the CPU time of the thread that
     * calls hil_clock_wait() outside it (the process's own work) and inside
     * it, and the work of its other computing threads as they report it */
    int64_t cpu_mark_us; /* at the last entry to or exit from hil_clock_wait() */
    int64_t cpu_work_us, cpu_wait_us;
    _Atomic int64_t cpu_added_us; /* hil_clock_add_work_cpu() */
    int64_t n_work, n_acks, n_ack_resends;
    int in_wait;
};

/* Longest wait for a step's inputs once its tick is in: a message lost on
 * the way (UDP) would otherwise hang the run. */
#define HIL_CLOCK_FENCE_TIMEOUT_US 5000000

/* A tick is at most one quantum past this participant's own next deadline
 * (the master takes the earliest next_utime, rounded up to its quantum):
 * beyond this it is forged (or from another set) and rejected as future.
 * So hil-clock's --step-us must stay below it. */
#define HIL_CLOCK_TICK_AHEAD_MAX_US 60000000

/* A participant waiting for ticks still says it is alive, once per wall
 * second. */
#define HIL_CLOCK_IDLE_HEARTBEAT_US 1000000

/* One value on both sides of the protocol (hil_master_due()). */
_Static_assert(HIL_CLOCK_NEVER == HIL_MASTER_NEVER, "HIL_CLOCK_NEVER is the master's follower deadline");

static int64_t cpu_now_us(void);
static void write_stats(hil_clock_t *clk);

static GQuark hil_clock_error_quark(void) { return g_quark_from_static_string("hil-clock-error"); }

/* Only records the tick: acks and the process's work happen outside LCM's
 * dispatch. Stops dispatch so that messages queued behind the tick (outputs
 * of the new step) wait until the process has done its own work. A
 * participant that is not due may hear a tick before it has applied the one
 * before (while it waits for that one's inputs): the fences are merged, per
 * channel the largest seq, which allows the same as applying them in turn. */
static void record_fence(hil_clock_t *clk, const hil_clock_tick_t *t)
{
    for (int i = 0; i < t->n_fence; i++)
        hil_seqlist_add(clk->pending, t->fence_channel[i], t->fence_seq[i]);
    clk->tick_n_fence = t->n_fence;
}

static hil_reject_t on_tick(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_clock_tick_t *t = msg;
    hil_clock_t *clk = user;
    if (t->n_fence < 0)
        return HIL_REJECT_SIZE;
    if (t->state != HIL_CLOCK_TICK_T_STATE_RUN) {
        if (clk->tick_state == HIL_CLOCK_TICK_T_STATE_RUN && t->state == HIL_CLOCK_TICK_T_STATE_STOP)
            record_fence(clk, t); /* the last step's outputs, for recorders */
        clk->tick_state = t->state;
        clk->have_tick = 1;
        hil_node_break(clk->node);
        return HIL_ACCEPT;
    }
    if (clk->tick_state != HIL_CLOCK_TICK_T_STATE_RUN)
        return HIL_ACCEPT; /* already ended */
    if (clk->have_tick && t->seq == clk->tick_seq) {
        clk->resend_seen = 1;
        return HIL_ACCEPT;
    }
    if (clk->have_tick && t->seq < clk->tick_seq)
        return HIL_REJECT_REORDER;
    if (t->utime < 0 || (clk->have_tick && t->utime < clk->tick_utime))
        return HIL_REJECT_RANGE;
    /* Between its tick and its ack a participant cannot see the next one
     * (the master waits for the ack): a new tick then is not the master's. */
    if (clk->started && clk->working)
        return HIL_REJECT_SEQ_JUMP;
    if (clk->started) {
        int64_t bound = clk->ack_next > clk->tick_utime ? clk->ack_next : clk->tick_utime;
        if (t->utime > bound && t->utime - bound > HIL_CLOCK_TICK_AHEAD_MAX_US)
            return HIL_REJECT_FUTURE;
    }
    /* The master's ticks are 0, 1, 2, ... A tick off that sequence (one
     * forged far ahead) is believed only when HIL_NODE_SEQ_CONFIRM
     * consecutive ticks continue it (a monitor that joined late or lost a
     * tick); a participant never sees that from a real master. */
    int64_t expected = clk->have_tick ? clk->tick_seq + 1 : 0;
    if (t->seq != expected) {
        if (clk->have_cand && t->seq == clk->cand_seq + 1)
            clk->cand_n++;
        else
            clk->cand_n = 1;
        clk->have_cand = 1;
        clk->cand_seq = t->seq;
        if (clk->cand_n < HIL_NODE_SEQ_CONFIRM)
            return HIL_REJECT_SEQ_JUMP;
    }
    clk->have_cand = 0;
    clk->have_tick = 1;
    clk->tick_seq = t->seq;
    clk->tick_utime = t->utime;
    clk->resend_seen = 0;
    record_fence(clk, t);
    hil_node_fence_heard(clk->node, t->seq);
    hil_node_break(clk->node);
    return HIL_ACCEPT;
}

/* The node's local clock for its future-stamp check. */
static int64_t clock_now_cb(void *user) { return hil_clock_now(user); }

hil_clock_t *hil_clock_create(hil_node_t *node, hil_clock_mode_t mode, GError **err)
{
    if (mode != HIL_CLOCK_REALTIME && mode != HIL_CLOCK_LOCKSTEP) {
        g_set_error(err, hil_clock_error_quark(), 1, "unknown clock mode %d", (int)mode);
        return NULL;
    }
    hil_clock_t *clk = g_new0(hil_clock_t, 1);
    clk->node = node;
    clk->mode = mode;
    clk->tick_state = HIL_CLOCK_TICK_T_STATE_RUN;
    clk->pending = hil_seqlist_create();
    clk->cpu_mark_us = cpu_now_us();
    clk->last_ack_seq = -1;
    clk->ack_ch = g_ptr_array_new_with_free_func(g_free);
    clk->ack_seq = g_array_new(FALSE, FALSE, sizeof(int64_t));
    struct timespec rt;
    clock_gettime(CLOCK_REALTIME, &rt);
    clk->mono_to_epoch_us = (int64_t)rt.tv_sec * 1000000 + rt.tv_nsec / 1000 - hil_mono_us();
    if (mode == HIL_CLOCK_LOCKSTEP &&
        hil_node_subscribe_flags(node, "CLOCK", HIL_MSG(hil_clock_tick_t), HIL_SUB_NO_SEQ_CHECK, on_tick, clk) != 0) {
        g_set_error(err, hil_clock_error_quark(), 2, "cannot subscribe CLOCK"); /* the caller prefixes its name */
        hil_clock_destroy(clk);
        return NULL;
    }
    if (mode == HIL_CLOCK_LOCKSTEP)
        hil_node_fence_enable(node);
    hil_node_set_clock(node, clock_now_cb, clk);
    return clk;
}

/* Not from inside a handler (it unsubscribes CLOCK). */
void hil_clock_destroy(hil_clock_t *clk)
{
    if (!clk)
        return;
    if (clk->mode == HIL_CLOCK_LOCKSTEP)
        hil_node_unsubscribe(clk->node, "CLOCK");
    hil_node_set_clock(clk->node, NULL, NULL);
    write_stats(clk);
    hil_seqlist_destroy(clk->pending);
    g_ptr_array_free(clk->ack_ch, TRUE);
    g_array_free(clk->ack_seq, TRUE);
    g_free(clk);
}

hil_clock_mode_t hil_clock_mode(const hil_clock_t *clk) { return clk->mode; }

int64_t hil_clock_now(const hil_clock_t *clk)
{
    if (clk->mode == HIL_CLOCK_REALTIME)
        return hil_mono_us() + clk->mono_to_epoch_us;
    return clk->now;
}

int hil_clock_mode_parse(const char *s, hil_clock_mode_t *mode)
{
    if (s && strcmp(s, "realtime") == 0) {
        *mode = HIL_CLOCK_REALTIME;
        return 0;
    }
    if (s && strcmp(s, "lockstep") == 0) {
        *mode = HIL_CLOCK_LOCKSTEP;
        return 0;
    }
    return -1;
}

static int wait_realtime(hil_clock_t *clk, int64_t deadline)
{
    for (;;) {
        if (hil_node_should_stop(clk->node))
            return HIL_CLOCK_STOP;
        /* a process that waits long (a recorder waits for ever) still says
         * it is alive, as in lockstep */
        hil_node_heartbeat_idle(clk->node, hil_clock_now(clk), HIL_CLOCK_IDLE_HEARTBEAT_US);
        int64_t left = deadline - hil_clock_now(clk);
        if (left <= 0)
            return HIL_CLOCK_OK;
        if (left >= 1000) {
            int ms = (int)(left / 1000);
            if (hil_node_handle(clk->node, ms < HIL_CLOCK_POLL_MS ? ms : HIL_CLOCK_POLL_MS) < 0)
                return HIL_CLOCK_ABORT;
        } else {
            /* under a millisecond: what is queued, then sleep to the deadline */
            if (hil_node_handle(clk->node, 0) < 0)
                return HIL_CLOCK_ABORT;
            left = deadline - hil_clock_now(clk);
            if (left > 0) {
                struct timespec ts = {0, (long)(left * 1000)};
                nanosleep(&ts, NULL);
            }
        }
    }
}

/* What the ack of the current step reports as published: taken from the
 * node once per step (a resent ack repeats it). At the join nothing is
 * reported: a participant that starts later cannot have heard what others
 * published before they joined. */
static void take_published(hil_clock_t *clk)
{
    char **ch;
    int64_t *seq;
    int n = hil_node_fence_take_published(clk->node, &ch, &seq);
    g_ptr_array_set_size(clk->ack_ch, 0);
    g_array_set_size(clk->ack_seq, 0);
    if (clk->cur_seq == 0)
        return;
    for (int i = 0; i < n; i++) {
        g_ptr_array_add(clk->ack_ch, g_strdup(ch[i]));
        g_array_append_val(clk->ack_seq, seq[i]);
    }
}

static int send_ack(hil_clock_t *clk)
{
    hil_clock_ack_t ack;
    memset(&ack, 0, sizeof ack);
    ack.utime = clk->now;
    ack.seq = clk->cur_seq;
    ack.name = (char *)hil_node_name(clk->node);
    ack.next_utime = clk->ack_next;
    ack.n_pub = (int16_t)clk->ack_ch->len;
    ack.pub_channel = (char **)clk->ack_ch->pdata;
    ack.pub_seq = (int64_t *)(void *)clk->ack_seq->data;
    return HIL_PUBLISH(clk->node, "CLOCK_ACK", hil_clock_ack_t, &ack);
}

/* Deliver what the fences heard since the last call allow, then wait until
 * every input they list has arrived (normally it already has). */
static int apply_fence(hil_clock_t *clk, int64_t tick_seq)
{
    char *const *ch;
    const int64_t *seq;
    /* the arrays stay valid while on_tick() adds to pending meanwhile */
    int n = hil_seqlist_take(clk->pending, &ch, &seq);
    hil_node_fence_allow(clk->node, n, ch, seq, tick_seq);
    int64_t start = hil_mono_us();
    const char *missing = NULL;
    while (!hil_node_fence_satisfied(clk->node, n, ch, seq, &missing)) {
        if (hil_node_should_stop(clk->node))
            return HIL_CLOCK_STOP;
        /* a channel closed on a second publisher delivers nothing more: the
         * process goes safe now (hil_proc: exit 10), not at the timeout below */
        const char *closed = hil_node_second_publisher(clk->node, NULL);
        if (closed && missing && strcmp(closed, missing) == 0)
            return HIL_CLOCK_STOP;
        if (hil_mono_us() - start > HIL_CLOCK_FENCE_TIMEOUT_US) {
            fprintf(stderr, "%s: step %" G_GINT64_FORMAT ": no %s within %d s (lost on the way?)\n",
                    hil_node_name(clk->node), tick_seq, missing, HIL_CLOCK_FENCE_TIMEOUT_US / 1000000);
            return HIL_CLOCK_ABORT;
        }
        if (hil_node_handle(clk->node, 10) < 0)
            return HIL_CLOCK_ABORT;
        hil_node_fence_allow(clk->node, n, ch, seq, tick_seq);
    }
    return HIL_CLOCK_OK;
}

/* Ack step cur_seq with next_utime = deadline. */
static int ack_step(hil_clock_t *clk, int64_t deadline)
{
    clk->ack_next = deadline;
    clk->acked = 1;
    clk->working = 0;
    clk->last_ack_seq = clk->cur_seq;
    clk->resend_seen = 0;
    clk->n_acks++;
    take_published(clk);
    return send_ack(clk) != 0 ? HIL_CLOCK_ABORT : HIL_CLOCK_OK;
}

static int wait_lockstep(hil_clock_t *clk, int64_t deadline)
{
    if (clk->started && deadline <= clk->now)
        return HIL_CLOCK_OK; /* more work at the same instant */
    if (clk->working && ack_step(clk, deadline) != HIL_CLOCK_OK)
        return HIL_CLOCK_ABORT; /* (the work of step cur_seq is done and its outputs published) */
    for (;;) {
        if (hil_node_should_stop(clk->node))
            return HIL_CLOCK_STOP;
        if (clk->tick_state == HIL_CLOCK_TICK_T_STATE_STOP) {
            /* the last step's outputs still reach this node's handlers */
            int rc = apply_fence(clk, clk->tick_seq + 1);
            return rc == HIL_CLOCK_ABORT ? HIL_CLOCK_ABORT : HIL_CLOCK_STOP;
        }
        if (clk->tick_state != HIL_CLOCK_TICK_T_STATE_RUN)
            return HIL_CLOCK_ABORT;
        if (clk->have_tick && (!clk->started || clk->tick_seq > clk->cur_seq)) {
            clk->started = 1;
            clk->cur_seq = clk->tick_seq;
            clk->now = clk->tick_utime;
            clk->acked = 0;
            clk->ack_next = deadline;
            int rc = apply_fence(clk, clk->cur_seq);
            if (rc != HIL_CLOCK_OK)
                return rc;
            /* tick 0 is the join barrier: no work until every participant
             * is up and subscribed, or early outputs would be lost */
            if (clk->cur_seq > 0 && clk->now >= deadline) {
                clk->working = 1;
                return HIL_CLOCK_OK;
            }
            /* A step for others (or the join). Ack only when the master
             * waits for it (the join, a follower with outputs to take, or
             * the window): the same rule on both sides. */
            if (hil_master_due(clk->cur_seq, clk->now, deadline, clk->last_ack_seq, clk->tick_n_fence)) {
                if (ack_step(clk, deadline) != HIL_CLOCK_OK)
                    return HIL_CLOCK_ABORT;
            } else if (!clk->outside_said && hil_node_fence_n_published(clk->node) > 0) {
                /* reported with the next ack, possibly several ticks late:
                 * the others may drop it as stale */
                clk->outside_said = 1;
                fprintf(stderr,
                        "%s: published outside its own lockstep step (at step %" G_GINT64_FORMAT
                        "); publish only from work done after hil_clock_wait() returns\n",
                        hil_node_name(clk->node), clk->cur_seq);
            }
            continue;
        }
        if (clk->resend_seen && clk->started && clk->acked && clk->last_ack_seq == clk->tick_seq) {
            /* the master missed our ack: the same ack again, no work redone */
            clk->resend_seen = 0;
            clk->n_ack_resends += clk->cur_seq > 0; /* the join's resends wait for late starters */
            if (send_ack(clk) != 0)
                return HIL_CLOCK_ABORT;
        }
        clk->resend_seen = 0;
        hil_node_heartbeat_idle(clk->node, clk->now, HIL_CLOCK_IDLE_HEARTBEAT_US);
        if (hil_node_handle(clk->node, HIL_CLOCK_POLL_MS) < 0)
            return HIL_CLOCK_ABORT;
    }
}

/* The calling thread's CPU time, us: LCM's receive threads and the
 * process's other threads are not in it. */
static int64_t cpu_now_us(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
        return 0;
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* With HIL_CLOCK_STATS=FILE in the environment, one line appended at
 * hil_clock_destroy() (docs/LOCKSTEP.md, "Cost"):
 *   NAME mode MODE work_cpu_us W wait_cpu_us X total_cpu_us T steps N acks A
 *   ack_resends R other_cpu_us O
 * work: the CPU time of the process's own computing, from the clock's
 * creation on: its waiting thread's outside hil_clock_wait() plus what
 * hil_clock_add_work_cpu() added (worker threads); wait: the waiting
 * thread's inside hil_clock_wait() (the protocol: ticks, fences, acks,
 * handlers of inputs); total: getrusage(RUSAGE_SELF) user + sys from the
 * start of the process; other: total - work - wait (LCM's receive
 * threads, which are protocol too, and the start-up before the clock);
 * steps: returns of HIL_CLOCK_OK; acks:
 * acks sent; ack_resends: acks of steps >= 1 sent again because the
 * master resent the tick after the first (the master had not got it: lost
 * on the way, or it arrived as the resend went out). One write(2) with
 * O_APPEND, so that the lines of concurrent processes do not mix. */
static void write_stats(hil_clock_t *clk)
{
    const char *path = getenv("HIL_CLOCK_STATS");
    if (!path || !*path)
        return;
    int64_t now = cpu_now_us();
    if (clk->in_wait)
        clk->cpu_wait_us += now - clk->cpu_mark_us;
    else
        clk->cpu_work_us += now - clk->cpu_mark_us;
    clk->cpu_mark_us = now;
    struct rusage ru;
    int64_t total = 0;
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        total = (int64_t)ru.ru_utime.tv_sec * 1000000 + ru.ru_utime.tv_usec + (int64_t)ru.ru_stime.tv_sec * 1000000 +
                ru.ru_stime.tv_usec;
    int64_t work = clk->cpu_work_us + atomic_load_explicit(&clk->cpu_added_us, memory_order_relaxed);
    char line[512];
    int len = snprintf(line, sizeof line,
                       "%s mode %s work_cpu_us %" G_GINT64_FORMAT " wait_cpu_us %" G_GINT64_FORMAT
                       " total_cpu_us %" G_GINT64_FORMAT " steps %" G_GINT64_FORMAT " acks %" G_GINT64_FORMAT
                       " ack_resends %" G_GINT64_FORMAT " other_cpu_us %" G_GINT64_FORMAT "\n",
                       hil_node_name(clk->node), clk->mode == HIL_CLOCK_LOCKSTEP ? "lockstep" : "realtime", work,
                       clk->cpu_wait_us, total, clk->n_work, clk->n_acks, clk->n_ack_resends,
                       total - work - clk->cpu_wait_us);
    int fd = open(path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
        fprintf(stderr, "%s: HIL_CLOCK_STATS: cannot open %s: %s\n", hil_node_name(clk->node), path, strerror(errno));
        return;
    }
    if (len > 0 && write(fd, line, (size_t)(len < (int)sizeof line ? len : (int)sizeof line - 1)) < 0)
        fprintf(stderr, "%s: HIL_CLOCK_STATS: cannot write %s: %s\n", hil_node_name(clk->node), path, strerror(errno));
    close(fd);
}

void hil_clock_add_work_cpu(hil_clock_t *clk, int64_t cpu_us)
{
    if (clk && cpu_us > 0)
        atomic_fetch_add_explicit(&clk->cpu_added_us, cpu_us, memory_order_relaxed);
}

int hil_clock_wait(hil_clock_t *clk, int64_t deadline_utime)
{
    int64_t t0 = cpu_now_us();
    clk->cpu_work_us += t0 - clk->cpu_mark_us;
    clk->in_wait = 1;
    int rc = clk->mode == HIL_CLOCK_REALTIME ? wait_realtime(clk, deadline_utime) : wait_lockstep(clk, deadline_utime);
    int64_t t1 = cpu_now_us();
    clk->cpu_wait_us += t1 - t0;
    clk->cpu_mark_us = t1;
    clk->in_wait = 0;
    if (rc == HIL_CLOCK_OK)
        clk->n_work++;
    return rc;
}
