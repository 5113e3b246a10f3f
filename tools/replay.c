/* The hil-replay run (tools/replay.h): the log's ticks and played
 * channels out, the participants' acks and compared outputs in. */
#include "tools/replay.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_log.h"
#include "common/hil_master.h"
#include "common/hil_master_loop.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "common/hil_time.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

#define PROG "hil-replay"

/* One compared channel: the recorded payloads and the replayed ones, in order. */
typedef struct cmp_ch {
    GPtrArray *logged;   /* GBytes */
    GPtrArray *replayed; /* GBytes */
    int64_t expect_seq;  /* the largest seq the acks listed */
    int64_t got_seq;     /* the largest seq heard */
} cmp_ch_t;

typedef struct replay {
    hil_node_t *node;
    gchar **names;
    int n;
    int64_t cur_seq, cur_utime; /* the tick being acknowledged; -1 before the first */
    /* who acks which tick (hil_master_due(), the rule hil-clock and the
     * participants share), its steps set from the log's ticks */
    hil_master_t *core;
    hil_master_loop_t loop; /* sends, resends, times out, ends */
    int end_recorded;       /* the end sent is the recorded STOP or ABORT (r->tick) */
    GRegex *play_re, *cmp_re;
    GHashTable *cmp; /* channel -> cmp_ch_t */
    long bad_acks;

    const char *path; /* the log's */
    hil_log_t *log;
    int64_t timeout_us;
    int64_t join_end; /* wall time is counted from the end of the join, as hil-clock does */
    GBytes *tick;     /* the current tick as recorded */
    long ticks, played;
    int stopped; /* the recorded STOP or ABORT was played */
} replay_t;

static void cmp_free(gpointer p)
{
    cmp_ch_t *c = p;
    g_ptr_array_free(c->logged, TRUE);
    g_ptr_array_free(c->replayed, TRUE);
    g_free(c);
}

static cmp_ch_t *cmp_get(replay_t *r, const char *channel)
{
    cmp_ch_t *c = g_hash_table_lookup(r->cmp, channel);
    if (!c) {
        c = g_new0(cmp_ch_t, 1);
        c->logged = g_ptr_array_new_with_free_func((GDestroyNotify)g_bytes_unref);
        c->replayed = g_ptr_array_new_with_free_func((GDestroyNotify)g_bytes_unref);
        c->expect_seq = c->got_seq = -1;
        g_hash_table_insert(r->cmp, g_strdup(channel), c);
    }
    return c;
}

static hil_reject_t on_ack(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_clock_ack_t *a = msg;
    replay_t *r = user;
    if (r->cur_seq < 0 || a->seq != r->cur_seq)
        return HIL_ACCEPT; /* an older step's, or a resend's repeat */
    const int n = hil_master_n(r->core);
    int i = 0;
    while (i < n && strcmp(a->name, hil_master_name(r->core, i)) != 0)
        i++;
    if (i == n || hil_master_acked(r->core, i) || !hil_master_is_due(r->core, i))
        return HIL_ACCEPT; /* a monitor, a repeat, or an ack not due (ignored, as hil-clock does) */
    const hil_master_ack_t ack = hil_master_ack_of(a);
    const hil_reject_t rc = hil_master_ack(r->core, &ack);
    if (rc != HIL_ACCEPT) {
        r->bad_acks++;
        return rc;
    }
    /* what it published in this step: wait for it before going on */
    for (int k = 0; k < a->n_pub; k++)
        if (g_regex_match(r->cmp_re, a->pub_channel[k], 0, NULL)) {
            cmp_ch_t *c = cmp_get(r, a->pub_channel[k]);
            if (a->pub_seq[k] > c->expect_seq)
                c->expect_seq = a->pub_seq[k];
        }
    return HIL_ACCEPT;
}

/* A participant's output on a compared channel. */
static void on_output(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    replay_t *r = user;
    cmp_ch_t *c = cmp_get(r, channel);
    g_ptr_array_add(c->replayed, g_bytes_new(rbuf->data, rbuf->data_size));
    hil_msg_peek_t pk;
    if (hil_msg_peek(rbuf->data, rbuf->data_size, &pk) == 0 && pk.seq > c->got_seq)
        c->got_seq = pk.seq;
}

static int all_in(const replay_t *r, const char **missing)
{
    for (int i = 0; i < hil_master_n(r->core); i++)
        if (hil_master_is_due(r->core, i) && !hil_master_acked(r->core, i)) {
            *missing = hil_master_name(r->core, i);
            return 0;
        }
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, r->cmp);
    while (g_hash_table_iter_next(&it, &k, &v)) {
        const cmp_ch_t *c = v;
        if (c->got_seq < c->expect_seq) {
            *missing = k;
            return 0;
        }
    }
    return 1;
}

static int publish(replay_t *r, const char *channel, const void *data, int len)
{
    return hil_node_publish_raw(r->node, channel, data, (unsigned)len);
}

static int step_complete(void *user)
{
    const char *missing;
    return all_in(user, &missing);
}

/* The current tick (the recorded one), or for the end, unless it is the
 * recorded STOP or ABORT, a STOP or ABORT after the last step. */
static int send_tick(void *user, int8_t state)
{
    replay_t *r = user;
    if (state == HIL_CLOCK_TICK_T_STATE_RUN || r->end_recorded) {
        gsize len;
        const void *d = g_bytes_get_data(r->tick, &len);
        return publish(r, "CLOCK", d, (int)len);
    }
    /* in the recorded clock's name (run and sender), so that participants
     * given the log's run id take it from CLOCK's owner */
    hil_clock_tick_t end = {.utime = r->cur_utime, .seq = r->cur_seq + 1, .state = state};
    uint8_t buf[256];
    int n = hil_clock_tick_t_encode(buf, 0, sizeof buf, &end);
    hil_msg_peek_t pk;
    gsize tl = 0;
    const void *td = r->tick ? g_bytes_get_data(r->tick, &tl) : NULL;
    if (n < HIL_MSG_HEADER_BYTES)
        return -1;
    if (td && hil_msg_peek(td, tl, &pk) == 0)
        hil_msg_put_identity(buf, pk.run_id, pk.sender);
    else
        hil_msg_put_identity(buf, hil_node_run_id(r->node), hil_node_sender(r->node));
    return publish(r, "CLOCK", buf, n);
}

/* Wait until every participant has acked the current tick (resent as
 * hil-clock resends it) and its outputs on compared channels are in.
 * 0, or 1 on a time-out, LCM failure or signal (said on stderr). */
static int wait_step(replay_t *r)
{
    const int rc = hil_master_loop_wait(&r->loop);
    if (rc == HIL_MASTER_LOOP_TIMEOUT) {
        const char *missing = NULL;
        all_in(r, &missing);
        fprintf(stderr, PROG ": step %" G_GINT64_FORMAT " (t=%.6f s): nothing from %s within %.3g s\n", r->cur_seq,
                (double)r->cur_utime * 1e-6, missing, (double)r->timeout_us * 1e-6);
    } else if (rc == HIL_MASTER_LOOP_FAILED) {
        fprintf(stderr, PROG ": LCM failure\n");
    }
    return rc != HIL_MASTER_LOOP_DONE; /* a signal: the caller says so */
}

/* Recorded against replayed, per compared channel; the number of channels
 * that differ. */
static gint by_name(gconstpointer a, gconstpointer b) { return strcmp(a, b); }

static int report_compare(const replay_t *r)
{
    int bad = 0;
    GList *keys = g_list_sort(g_hash_table_get_keys(r->cmp), by_name);
    for (GList *l = keys; l; l = l->next) {
        const cmp_ch_t *c = g_hash_table_lookup(r->cmp, l->data);
        guint n = c->logged->len < c->replayed->len ? c->logged->len : c->replayed->len;
        guint same = 0, first = G_MAXUINT;
        for (guint i = 0; i < n; i++) {
            gsize la, lb;
            const void *a = g_bytes_get_data(g_ptr_array_index(c->logged, i), &la);
            const void *b = g_bytes_get_data(g_ptr_array_index(c->replayed, i), &lb);
            if (hil_msg_same_masked(a, la, b, lb)) /* the replay is another run, of other senders */
                same++;
            else if (first == G_MAXUINT)
                first = i;
        }
        int ok = same == c->logged->len && c->logged->len == c->replayed->len;
        printf("compare %s: %u recorded, %u replayed, %u identical", (const char *)l->data, c->logged->len,
               c->replayed->len, same);
        if (first != G_MAXUINT) {
            gsize sz;
            const void *d = g_bytes_get_data(g_ptr_array_index(c->logged, first), &sz);
            hil_msg_peek_t pk;
            if (hil_msg_peek(d, sz, &pk) == 0)
                printf("; first difference: message %u (recorded seq %" G_GINT64_FORMAT ", t=%.6f s)", first, pk.seq,
                       (double)pk.utime * 1e-6);
            else
                printf("; first difference: message %u", first);
        }
        printf("%s\n", ok ? "" : " DIFFERENT");
        bad += !ok;
    }
    g_list_free(keys);
    return bad;
}

static void replay_clear(replay_t *r)
{
    hil_node_destroy(r->node);
    hil_log_close(r->log);
    if (r->cmp)
        g_hash_table_destroy(r->cmp);
    hil_master_destroy(r->core);
    if (r->play_re)
        g_regex_unref(r->play_re);
    if (r->cmp_re)
        g_regex_unref(r->cmp_re);
    g_strfreev(r->names);
    if (r->tick)
        g_bytes_unref(r->tick);
}

/* The participants, the channels' patterns, the log, the node and its
 * subscriptions. 0, or the exit status (said on stderr). */

/* The whole log read once before anything is played: a damaged one is
 * refused before the participants get a tick (an exact replay of it is
 * impossible), not when the replay reaches the damage. 0, or -1 said. */
static int log_damage_check(const char *path)
{
    g_autoptr(GError) err = NULL;
    hil_log_t *log = hil_log_open(path, &err);
    if (!log) {
        fprintf(stderr, PROG ": %s\n", err->message);
        return -1;
    }
    hil_log_event_t ev;
    int rc;
    while ((rc = hil_log_next(log, &ev)) == HIL_LOG_EVENT)
        ;
    if (rc == HIL_LOG_DAMAGED) {
        const hil_log_damage_t *d = hil_log_damage(log);
        fprintf(stderr,
                PROG ": %s: damaged at byte %" G_GINT64_FORMAT " (%s): an exact replay is impossible; "
                     "nothing played\n",
                path, d->offset, d->reason);
    }
    hil_log_close(log);
    return rc == HIL_LOG_DAMAGED ? -1 : 0;
}

static int replay_open(replay_t *r, const replay_opts_t *o)
{
    r->names = g_strsplit(o->participants, ",", -1);
    r->n = (int)g_strv_length(r->names);
    for (int i = 0; i < r->n; i++)
        if (!*g_strstrip(r->names[i])) {
            fprintf(stderr, PROG ": empty name in --participants\n");
            return HIL_EXIT_USAGE;
        }
    g_autoptr(GError) err = NULL;
    g_autofree char *play_pat = g_strdup_printf("^(?:%s)$", o->channels ? o->channels : "JOINT_STATE|GYRO|CAMERA_POSE");
    g_autofree char *cmp_pat = g_strdup_printf("^(?:%s)$", o->compare ? o->compare : "(?!)");
    r->play_re = g_regex_new(play_pat, 0, 0, &err);
    if (r->play_re)
        r->cmp_re = g_regex_new(cmp_pat, 0, 0, &err);
    if (!r->cmp_re) {
        fprintf(stderr, PROG ": --channels or --compare: %s\n", err->message);
        return HIL_EXIT_USAGE;
    }
    r->path = o->log_path;
    r->log = hil_log_open(o->log_path, &err);
    if (!r->log) {
        fprintf(stderr, PROG ": %s\n", err->message);
        return HIL_EXIT_USAGE;
    }
    if (log_damage_check(o->log_path) != 0)
        return HIL_EXIT_USAGE;
    /* a name given twice is one participant; step, cap and duration are the log's */
    g_autoptr(GPtrArray) uniq = g_ptr_array_new();
    for (int i = 0; i < r->n; i++)
        if (!g_ptr_array_find_with_equal_func(uniq, r->names[i], g_str_equal, NULL))
            g_ptr_array_add(uniq, r->names[i]);
    r->core = hil_master_create((char *const *)uniq->pdata, (int)uniq->len, 1, 0, INT64_MAX);
    r->cmp = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, cmp_free);
    r->node = hil_node_create(PROG, o->lcm_url, &err);
    if (!r->node || hil_node_subscribe_flags(r->node, "CLOCK_ACK", HIL_MSG(hil_clock_ack_t), HIL_SUB_NO_SEQ_CHECK,
                                             on_ack, r) != 0) {
        fprintf(stderr, PROG ": %s\n", err ? err->message : "cannot subscribe CLOCK_ACK");
        return err ? hil_node_error_exit(err) : HIL_EXIT_FAILURE;
    }
    if (o->compare) {
        if (hil_node_subscribe_raw(r->node, o->compare, on_output, r) != 0) {
            fprintf(stderr, PROG ": cannot subscribe %s\n", o->compare);
            return HIL_EXIT_FAILURE;
        }
        /* paced by the acks, but a step may publish many */
        hil_node_set_queue_capacity(r->node, 1000000);
    }
    hil_node_set_state(r->node, HIL_HEARTBEAT_T_STATE_RUNNING, "replay master");
    r->timeout_us = (int64_t)llround(fmin(o->timeout_s, 1e9) * 1e6);
    r->loop = (hil_master_loop_t){
        .node = r->node, .timeout_us = r->timeout_us, .send = send_tick, .complete = step_complete, .user = r};
    r->join_end = hil_mono_us();
    return HIL_EXIT_OK;
}

/* A CLOCK event of the log: wait for the step before, then play the tick.
 * HIL_EXIT_OK to go on, or the exit status (said on stderr). */
static int play_tick(replay_t *r, const hil_log_event_t *ev)
{
    hil_clock_tick_t t;
    if (hil_msg_decode(HIL_MSG(hil_clock_tick_t), ev->data, ev->datalen, &t) != HIL_MSG_OK) {
        fprintf(stderr, PROG ": %s: undecodable CLOCK at byte %" G_GINT64_FORMAT "\n", r->path, ev->offset);
        return HIL_EXIT_USAGE;
    }
    int8_t state = t.state;
    int64_t seq = t.seq, utime = t.utime;
    const int n_fence = t.n_fence;
    HIL_MSG(hil_clock_tick_t)->decode_cleanup(&t);
    if (state == HIL_CLOCK_TICK_T_STATE_RUN && seq <= r->cur_seq)
        return HIL_EXIT_OK; /* a resend in the recording */
    if (state == HIL_CLOCK_TICK_T_STATE_RUN && seq != r->cur_seq + 1) {
        fprintf(stderr,
                PROG ": %s: tick %" G_GINT64_FORMAT " follows tick %" G_GINT64_FORMAT
                     " (not a complete lockstep recording)\n",
                r->path, seq, r->cur_seq);
        return HIL_EXIT_USAGE;
    }
    /* the step before is done: its acks and outputs are in */
    if (r->tick && wait_step(r) != 0)
        return HIL_EXIT_FAILURE;
    if (r->tick)
        g_bytes_unref(r->tick);
    r->tick = g_bytes_new(ev->data, (gsize)ev->datalen);
    if (state != HIL_CLOCK_TICK_T_STATE_RUN) {
        /* STOP (with the last step's fence), or the recorded run's ABORT: end the replay in order */
        if (state != HIL_CLOCK_TICK_T_STATE_STOP)
            fprintf(stderr, PROG ": the recorded run aborted at t=%.6f s; stopping the replay there\n",
                    (double)utime * 1e-6);
        r->stopped = 1;
    } else {
        if (seq == 1)
            r->join_end = hil_mono_us();
        r->cur_seq = seq;
        r->cur_utime = utime;
        hil_master_set_step(r->core, seq, utime, n_fence);
    }
    int status = HIL_EXIT_OK;
    if (hil_master_loop_tick(&r->loop, r->cur_seq, r->cur_utime) != 0) {
        fprintf(stderr, PROG ": publish on CLOCK failed\n");
        status = HIL_EXIT_FAILURE;
    }
    r->ticks += !r->stopped;
    return status;
}

/* The log, event by event, until its end, a failure or a signal. */
static int play(replay_t *r)
{
    int status = HIL_EXIT_OK;
    hil_log_event_t ev;
    int rc;
    while (status == HIL_EXIT_OK && !hil_node_should_stop(r->node) && (rc = hil_log_next(r->log, &ev)) != HIL_LOG_END) {
        if (rc == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(r->log);
            fprintf(stderr, PROG ": %s: damaged at byte %" G_GINT64_FORMAT " (%s): an exact replay is impossible\n",
                    r->path, d->offset, d->reason);
            return HIL_EXIT_USAGE;
        }
        int is_clock = strcmp(ev.channel, "CLOCK") == 0;
        int is_play = !is_clock && g_regex_match(r->play_re, ev.channel, 0, NULL);
        int is_cmp = !is_clock && g_regex_match(r->cmp_re, ev.channel, 0, NULL);
        if (is_play && is_cmp) {
            fprintf(stderr, PROG ": channel %s is both played and compared\n", ev.channel);
            return HIL_EXIT_USAGE;
        }
        if (is_cmp) {
            g_ptr_array_add(cmp_get(r, ev.channel)->logged, g_bytes_new(ev.data, (gsize)ev.datalen));
            continue;
        }
        if (is_play) {
            if (r->cur_seq < 0)
                continue; /* before the join nobody listens (and nothing is recorded there) */
            if (publish(r, ev.channel, ev.data, ev.datalen) != 0) {
                fprintf(stderr, PROG ": publish on %s failed\n", ev.channel);
                status = HIL_EXIT_FAILURE;
            }
            r->played++;
            continue;
        }
        if (!is_clock || r->stopped)
            continue; /* after STOP: the last step's outputs, which its fence lists */
        status = play_tick(r, &ev);
    }
    return status;
}

/* After the log: the last step, the end of the participants (STOP or
 * ABORT), the summary and the comparison. Returns the exit status. */
static int replay_end(replay_t *r, const replay_opts_t *o, int status)
{
    const int interrupted = hil_node_should_stop(r->node);
    if (interrupted) {
        fprintf(stderr, PROG ": interrupted at step %" G_GINT64_FORMAT " (t=%.6f s): STOP, no comparison\n", r->cur_seq,
                (double)r->cur_utime * 1e-6);
        status = HIL_EXIT_OK; /* the participants end in order (STOP) */
    }
    if (status == HIL_EXIT_OK && !interrupted && r->cur_seq < 0) {
        fprintf(stderr, PROG ": %s: no CLOCK ticks: not a lockstep recording (replay it with lcm-logplayer)\n",
                r->path);
        status = HIL_EXIT_USAGE;
    }
    if (status == HIL_EXIT_OK && !interrupted && !r->stopped && r->cur_seq >= 0 && wait_step(r) != 0)
        status = hil_node_should_stop(r->node) ? HIL_EXIT_OK : HIL_EXIT_FAILURE; /* a log without STOP: the last step */
    const int stop_now = interrupted || hil_node_should_stop(r->node);
    if (r->cur_seq >= 0) {
        /* STOP ends the participants (status 0) after a replay, ABORT (status 1) after a failure;
         * a replay to its end sends the recorded STOP (or ABORT) */
        r->end_recorded = status == HIL_EXIT_OK && r->stopped && !stop_now;
        const int8_t state = status == HIL_EXIT_OK ? HIL_CLOCK_TICK_T_STATE_STOP : HIL_CLOCK_TICK_T_STATE_ABORT;
        hil_master_loop_end(&r->loop, state);
    }
    double wall_s = (double)(hil_mono_us() - r->join_end) * 1e-6;
    printf(PROG ": %s: %ld ticks to t=%.6f s, %ld messages played, wall %.3f s, real-time factor %.2f%s\n", r->path,
           r->ticks, (double)(r->cur_seq >= 0 ? r->cur_utime : 0) * 1e-6, r->played, wall_s,
           wall_s > 0 ? (double)(r->cur_seq >= 0 ? r->cur_utime : 0) * 1e-6 / wall_s : 0.0,
           r->bad_acks ? " (some acks rejected: wrong time)" : "");
    if (stop_now)
        status = 130; /* as hil-launch: the replay is incomplete */
    else if (status == HIL_EXIT_OK && o->compare && report_compare(r) != 0)
        status = HIL_EXIT_FAILURE;
    fflush(stdout);
    return status;
}

int replay_run(const replay_opts_t *o)
{
    replay_t r = {.cur_seq = -1};
    int status = replay_open(&r, o);
    if (status == HIL_EXIT_OK)
        status = replay_end(&r, o, play(&r));
    replay_clear(&r);
    return status;
}
