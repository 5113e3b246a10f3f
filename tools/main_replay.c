/* hil-replay: replay a recorded lockstep run into live lockstep
 * participants, as their clock master (docs/OPERATIONS.md, "Replay").
 *
 *   hil-replay LOG --participants hil-controller [--channels REGEX] [--compare REGEX]
 *
 * Plays, in log order, the log's CLOCK ticks (their fences included) and
 * the events on the played channels, and before each next tick waits for
 * every named participant's CLOCK_ACK of the current one, as hil-clock
 * does. In lockstep a participant's work at step k depends only on the
 * messages of steps < k, which the recorded fence of tick k lists and the
 * log holds right after the tick (hil-record writes what the fence
 * releases), so a participant fed this way does exactly what it did in the
 * run, however loaded the machine: the pace is its own. With --compare the
 * participants' outputs on those channels are checked, payload for payload,
 * against the recorded ones (the open-loop regression of a change).
 * Exit: 0 done (and identical); 1 a difference, a participant missed
 * --timeout, LCM failed; 2 bad command line, unreadable or damaged log,
 * not a lockstep log; 130 SIGINT/SIGTERM (STOP sent, no comparison). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "common/hil_cli.h"
#include "common/hil_log.h"
#include "common/hil_master.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "common/hil_time.h"
#include "common/hil_master.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

#define PROG "hil-replay"
#define RESEND_START_US 100000 /* tick 0, until every participant has started (as hil-clock) */
#define RESEND_STEP_US 200000  /* later ticks whose acks are missing */
#define END_REPEATS 3          /* STOP is sent this many times, 5 ms apart */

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
    int *acked;
    /* per participant, from its last ack: its next due time and that ack's
     * seq; and whether it is due at the current tick (hil_master_due(), the
     * rule hil-clock and the participants share: only those ack) */
    int64_t *next_utime, *last_ack_seq;
    int *due;
    GRegex *play_re, *cmp_re;
    GHashTable *cmp; /* channel -> cmp_ch_t */
    long bad_acks;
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
    if (a->seq != r->cur_seq)
        return HIL_ACCEPT; /* an older step's, or a resend's repeat */
    for (int i = 0; i < r->n; i++) {
        if (strcmp(a->name, r->names[i]) != 0 || r->acked[i] || !r->due[i])
            continue; /* a repeat, or an ack not due (ignored, as hil-clock does) */
        if (a->utime != r->cur_utime || a->n_pub < 0) {
            r->bad_acks++;
            return HIL_REJECT_RANGE;
        }
        r->acked[i] = 1;
        r->next_utime[i] = a->next_utime;
        r->last_ack_seq[i] = a->seq;
        /* what it published in this step: wait for it before going on */
        for (int k = 0; k < a->n_pub; k++)
            if (g_regex_match(r->cmp_re, a->pub_channel[k], 0, NULL)) {
                cmp_ch_t *c = cmp_get(r, a->pub_channel[k]);
                if (a->pub_seq[k] > c->expect_seq)
                    c->expect_seq = a->pub_seq[k];
            }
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
    for (int i = 0; i < r->n; i++)
        if (r->due[i] && !r->acked[i]) {
            *missing = r->names[i];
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

/* Wait until every participant has acked the current tick (resent as
 * hil-clock resends it) and its outputs on compared channels are in.
 * 0, or 1 on a time-out, LCM failure or signal (said on stderr). */
static int wait_step(replay_t *r, GBytes *tick, int64_t timeout_us)
{
    const int64_t start = hil_mono_us();
    int64_t sent_at = start;
    const int64_t resend = r->cur_seq == 0 ? RESEND_START_US : RESEND_STEP_US;
    const char *missing = NULL;
    gsize len;
    const void *data = g_bytes_get_data(tick, &len);
    while (!all_in(r, &missing)) {
        if (hil_node_should_stop(r->node))
            return 1; /* the caller says so */
        int64_t now = hil_mono_us();
        if (now - start > timeout_us) {
            fprintf(stderr, PROG ": step %" G_GINT64_FORMAT " (t=%.6f s): nothing from %s within %.3g s\n",
                    r->cur_seq, (double)r->cur_utime * 1e-6, missing, (double)timeout_us * 1e-6);
            return 1;
        }
        if (now - sent_at >= resend) {
            if (publish(r, "CLOCK", data, (int)len) != 0)
                return 1;
            sent_at = now;
        }
        hil_node_heartbeat_idle(r->node, r->cur_utime, 1000000);
        if (hil_node_handle(r->node, 10) < 0) {
            fprintf(stderr, PROG ": LCM failure\n");
            return 1;
        }
    }
    return 0;
}

/* Recorded against replayed, per compared channel; the number of channels
 * that differ. */
static gint by_name(gconstpointer a, gconstpointer b)
{
    return strcmp(a, b);
}

static int report_compare(const replay_t *r)
{
    int bad = 0;
    GList *keys = g_list_sort(g_hash_table_get_keys(r->cmp), by_name);
    for (GList *l = keys; l; l = l->next) {
        const cmp_ch_t *c = g_hash_table_lookup(r->cmp, l->data);
        guint n = c->logged->len < c->replayed->len ? c->logged->len : c->replayed->len;
        guint same = 0, first = G_MAXUINT;
        for (guint i = 0; i < n; i++) {
            if (g_bytes_equal(g_ptr_array_index(c->logged, i), g_ptr_array_index(c->replayed, i)))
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

typedef struct opts {
    gchar *participants, *channels, *compare;
    gdouble timeout_s;
} opts_t;

int main(int argc, char **argv)
{
    opts_t o = {.timeout_s = 10.0};
    GOptionEntry entries[] = {
        {"participants", 'p', 0, G_OPTION_ARG_STRING, &o.participants,
         "Comma-separated names of the live participants to feed (their node names, e.g. hil-controller); each "
         "must ack the ticks it is due at, as under hil-clock",
         "A,B"},
        {"channels", 'e', 0, G_OPTION_ARG_STRING, &o.channels,
         "Channels to play besides CLOCK, a regex (default JOINT_STATE|GYRO|CAMERA_POSE)", "REGEX"},
        {"compare", 'c', 0, G_OPTION_ARG_STRING, &o.compare,
         "Check the participants' outputs on these channels against the log's, payload for payload (exit 1 on a "
         "difference), e.g. 'JOINT_CMD|CONTROLLER_STATUS|MASS_ESTIMATE'",
         "REGEX"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &o.timeout_s,
         "Wall seconds to wait for a tick's acks and outputs (the first: for the participants to start; default 10)",
         "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autofree gchar *participants_owned = NULL, *channels_owned = NULL, *compare_owned = NULL;
    g_auto(hil_cli_t) cli = {
        .prog = PROG,
        .parameter = "LOG - replay a recorded lockstep run into live lockstep participants",
        .summary =
            "Plays the CLOCK ticks of a lockstep LOG (hil-record --clock=lockstep) and its messages on the\n"
            "played channels, in log order, to live participants started with --clock=lockstep (not their\n"
            "master: hil-replay is), waiting before each next tick for the acks of those due at the tick\n"
            "(the rule hil-clock uses, docs/LOCKSTEP.md) and for what they published. A participant's work at\n"
            "step k depends only on the messages of steps < k, which the log holds after tick k, so it does\n"
            "what it did in the recorded run, at its own pace. --compare checks its outputs bit for bit.\n"
            "A played channel must not be published by a participant, and a participant must get every\n"
            "channel it subscribes (its fence waits 5 s for a missing one, then it exits 1).\n"
            "Exit: 0 replayed (and identical); 1 a difference, a participant missed --timeout (ABORT sent),\n"
            "LCM failed; 2 bad command line, unreadable or damaged log, not a lockstep log; 130 SIGINT/SIGTERM\n"
            "(STOP sent: the participants end in order; no comparison).",
        .entries = entries,
        .options = HIL_CLI_LCM_URL,
        .max_positional = 1,
    };
    int parsed = hil_cli_parse(&cli, &argc, &argv);
    participants_owned = o.participants;
    channels_owned = o.channels;
    compare_owned = o.compare;
    if (parsed != 0)
        return HIL_EXIT_USAGE;
    if (argc != 2 || !o.participants || !*o.participants || !(o.timeout_s > 0)) {
        fprintf(stderr, PROG ": need LOG, --participants and --timeout > 0 (see --help)\n");
        return HIL_EXIT_USAGE;
    }
    replay_t r = {.cur_seq = -1};
    r.names = g_strsplit(o.participants, ",", -1);
    r.n = (int)g_strv_length(r.names);
    for (int i = 0; i < r.n; i++)
        if (!*g_strstrip(r.names[i])) {
            fprintf(stderr, PROG ": empty name in --participants\n");
            g_strfreev(r.names);
            return HIL_EXIT_USAGE;
        }
    g_autoptr(GError) err = NULL;
    g_autofree char *play_pat = g_strdup_printf("^(?:%s)$", o.channels ? o.channels : "JOINT_STATE|GYRO|CAMERA_POSE");
    g_autofree char *cmp_pat = g_strdup_printf("^(?:%s)$", o.compare ? o.compare : "(?!)");
    r.play_re = g_regex_new(play_pat, 0, 0, &err);
    if (r.play_re)
        r.cmp_re = g_regex_new(cmp_pat, 0, 0, &err);
    if (!r.cmp_re) {
        fprintf(stderr, PROG ": --channels or --compare: %s\n", err->message);
        if (r.play_re)
            g_regex_unref(r.play_re);
        g_strfreev(r.names);
        return HIL_EXIT_USAGE;
    }
    hil_log_t *log = hil_log_open(argv[1], &err);
    if (!log) {
        fprintf(stderr, PROG ": %s\n", err->message);
        g_regex_unref(r.play_re);
        g_regex_unref(r.cmp_re);
        g_strfreev(r.names);
        return HIL_EXIT_USAGE;
    }
    r.acked = g_new0(int, r.n);
    r.due = g_new0(int, r.n);
    r.next_utime = g_new0(int64_t, r.n);
    r.last_ack_seq = g_new(int64_t, r.n);
    for (int i = 0; i < r.n; i++)
        r.last_ack_seq[i] = -1;
    r.cmp = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, cmp_free);
    int status = HIL_EXIT_OK;
    r.node = hil_node_create(PROG, cli.lcm_url, &err);
    if (!r.node || hil_node_subscribe_flags(r.node, "CLOCK_ACK", HIL_MSG(hil_clock_ack_t), HIL_SUB_NO_SEQ_CHECK,
                                            on_ack, &r) != 0) {
        fprintf(stderr, PROG ": %s\n", err ? err->message : "cannot subscribe CLOCK_ACK");
        status = err ? hil_node_error_exit(err) : HIL_EXIT_FAILURE;
        goto out;
    }
    if (o.compare) {
        if (hil_node_subscribe_raw(r.node, o.compare, on_output, &r) != 0) {
            fprintf(stderr, PROG ": cannot subscribe %s\n", o.compare);
            status = HIL_EXIT_FAILURE;
            goto out;
        }
        /* paced by the acks, but a step may publish many */
        hil_node_set_queue_capacity(r.node, 1000000);
    }
    hil_node_set_state(r.node, HIL_HEARTBEAT_T_STATE_RUNNING, "replay master");

    const int64_t timeout_us = (int64_t)llround(fmin(o.timeout_s, 1e9) * 1e6);
    int64_t join_end = hil_mono_us(); /* wall time is counted from the end of the join, as hil-clock does */
    GBytes *tick = NULL; /* the current tick as recorded */
    long ticks = 0, played = 0;
    int stopped = 0;
    hil_log_event_t ev;
    int rc;
    while (status == HIL_EXIT_OK && !hil_node_should_stop(r.node) && (rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (rc == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, PROG ": %s: damaged at byte %" G_GINT64_FORMAT " (%s): an exact replay is impossible\n",
                    argv[1], d->offset, d->reason);
            status = HIL_EXIT_USAGE;
            break;
        }
        int is_clock = strcmp(ev.channel, "CLOCK") == 0;
        int is_play = !is_clock && g_regex_match(r.play_re, ev.channel, 0, NULL);
        int is_cmp = !is_clock && g_regex_match(r.cmp_re, ev.channel, 0, NULL);
        if (is_play && is_cmp) {
            fprintf(stderr, PROG ": channel %s is both played and compared\n", ev.channel);
            status = HIL_EXIT_USAGE;
            break;
        }
        if (is_cmp) {
            g_ptr_array_add(cmp_get(&r, ev.channel)->logged, g_bytes_new(ev.data, (gsize)ev.datalen));
            continue;
        }
        if (is_play) {
            if (r.cur_seq < 0)
                continue; /* before the join nobody listens (and nothing is recorded there) */
            if (publish(&r, ev.channel, ev.data, ev.datalen) != 0) {
                fprintf(stderr, PROG ": publish on %s failed\n", ev.channel);
                status = HIL_EXIT_FAILURE;
            }
            played++;
            continue;
        }
        if (!is_clock || stopped)
            continue; /* after STOP: the last step's outputs, which its fence lists */
        hil_clock_tick_t t;
        if (hil_msg_decode(HIL_MSG(hil_clock_tick_t), ev.data, ev.datalen, &t) != HIL_MSG_OK) {
            fprintf(stderr, PROG ": %s: undecodable CLOCK at byte %" G_GINT64_FORMAT "\n", argv[1], ev.offset);
            status = HIL_EXIT_USAGE;
            break;
        }
        int8_t state = t.state;
        int64_t seq = t.seq, utime = t.utime;
        const int n_fence = t.n_fence;
        HIL_MSG(hil_clock_tick_t)->decode_cleanup(&t);
        if (state == HIL_CLOCK_TICK_T_STATE_RUN && seq <= r.cur_seq)
            continue; /* a resend in the recording */
        if (state == HIL_CLOCK_TICK_T_STATE_RUN && seq != r.cur_seq + 1) {
            fprintf(stderr, PROG ": %s: tick %" G_GINT64_FORMAT " follows tick %" G_GINT64_FORMAT
                    " (not a complete lockstep recording)\n", argv[1], seq, r.cur_seq);
            status = HIL_EXIT_USAGE;
            break;
        }
        /* the step before is done: its acks and outputs are in */
        if (tick && wait_step(&r, tick, timeout_us) != 0) {
            status = HIL_EXIT_FAILURE;
            break;
        }
        if (tick)
            g_bytes_unref(tick);
        tick = g_bytes_new(ev.data, (gsize)ev.datalen);
        if (state != HIL_CLOCK_TICK_T_STATE_RUN) {
            /* STOP (with the last step's fence), or the recorded run's ABORT: end the replay in order */
            if (state != HIL_CLOCK_TICK_T_STATE_STOP)
                fprintf(stderr, PROG ": the recorded run aborted at t=%.6f s; stopping the replay there\n",
                        (double)utime * 1e-6);
            stopped = 1;
        } else {
            if (seq == 1)
                join_end = hil_mono_us();
            r.cur_seq = seq;
            r.cur_utime = utime;
            memset(r.acked, 0, sizeof(int) * (size_t)r.n);
            for (int i = 0; i < r.n; i++)
                r.due[i] = hil_master_due(seq, utime, r.next_utime[i], r.last_ack_seq[i], n_fence);
        }
        gsize len;
        const void *d = g_bytes_get_data(tick, &len);
        if (publish(&r, "CLOCK", d, (int)len) != 0) {
            fprintf(stderr, PROG ": publish on CLOCK failed\n");
            status = HIL_EXIT_FAILURE;
        }
        ticks += !stopped;
    }
    const int interrupted = hil_node_should_stop(r.node);
    if (interrupted) {
        fprintf(stderr, PROG ": interrupted at step %" G_GINT64_FORMAT " (t=%.6f s): STOP, no comparison\n",
                r.cur_seq, (double)r.cur_utime * 1e-6);
        status = HIL_EXIT_OK; /* the participants end in order (STOP) */
    }
    if (status == HIL_EXIT_OK && !interrupted && r.cur_seq < 0) {
        fprintf(stderr, PROG ": %s: no CLOCK ticks: not a lockstep recording (replay it with lcm-logplayer)\n",
                argv[1]);
        status = HIL_EXIT_USAGE;
    }
    if (status == HIL_EXIT_OK && !interrupted && !stopped && r.cur_seq >= 0 && wait_step(&r, tick, timeout_us) != 0)
        status = hil_node_should_stop(r.node) ? HIL_EXIT_OK : HIL_EXIT_FAILURE; /* a log without STOP: the last step */
    const int stop_now = interrupted || hil_node_should_stop(r.node);
    if (r.cur_seq >= 0) {
        /* STOP ends the participants (status 0) after a replay, ABORT (status 1) after a failure */
        hil_clock_tick_t end = {.utime = r.cur_utime,
                                .seq = r.cur_seq + 1,
                                .state = status == HIL_EXIT_OK ? HIL_CLOCK_TICK_T_STATE_STOP
                                                               : HIL_CLOCK_TICK_T_STATE_ABORT};
        for (int i = 0; i < END_REPEATS; i++) {
            if (status == HIL_EXIT_OK && stopped && !stop_now) {
                gsize len;
                const void *d = g_bytes_get_data(tick, &len);
                publish(&r, "CLOCK", d, (int)len);
            } else {
                HIL_PUBLISH(r.node, "CLOCK", hil_clock_tick_t, &end);
            }
            struct timespec ts = {0, 5 * 1000 * 1000};
            nanosleep(&ts, NULL);
        }
    }
    if (tick)
        g_bytes_unref(tick);
    double wall_s = (double)(hil_mono_us() - join_end) * 1e-6;
    printf(PROG ": %s: %ld ticks to t=%.6f s, %ld messages played, wall %.3f s, real-time factor %.2f%s\n", argv[1],
           ticks, (double)(r.cur_seq >= 0 ? r.cur_utime : 0) * 1e-6, played, wall_s,
           wall_s > 0 ? (double)(r.cur_seq >= 0 ? r.cur_utime : 0) * 1e-6 / wall_s : 0.0,
           r.bad_acks ? " (some acks rejected: wrong time)" : "");
    if (stop_now)
        status = 130; /* as hil-launch: the replay is incomplete */
    else if (status == HIL_EXIT_OK && o.compare && report_compare(&r) != 0)
        status = HIL_EXIT_FAILURE;
    fflush(stdout);
out:
    hil_node_destroy(r.node);
    hil_log_close(log);
    g_hash_table_destroy(r.cmp);
    g_free(r.acked);
    g_free(r.due);
    g_free(r.next_utime);
    g_free(r.last_ack_seq);
    g_regex_unref(r.play_re);
    g_regex_unref(r.cmp_re);
    g_strfreev(r.names);
    return status;
}
