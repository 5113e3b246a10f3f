/* The node library under attack (issue 7): negative string lengths in
 * every type that has strings (defect 1), sequence poisoning and producer
 * restarts (defect 3), future-stamped messages (defect 5), bounded
 * hold-back memory of the lockstep fence (defect 8). In-process on memq://,
 * so that every count is exact. */
#include <check.h>
#include <glib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_msg.h"
#include "common/hil_fence.h"
#include "common/hil_node.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_rig_fault_t.h"
#include "tests/testproc.h"

static uint64_t tr_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

static void drain(hil_node_t *node)
{
    while (hil_node_handle(node, 0) > 0)
        ;
}

static int calls;
static hil_reject_t on_any_msg(const void *msg, int64_t recv_utime, void *user)
{
    (void)msg;
    (void)recv_utime;
    (void)user;
    calls++;
    return HIL_ACCEPT;
}

static void put_be(uint8_t *b, uint64_t v, int n)
{
    for (int i = 0; i < n; i++)
        b[i] = (uint8_t)(v >> (8 * (n - 1 - i)));
}

/* ---- defect 1: negative string length -------------------------------------- */

/* The messages of neg_string.py (../shared/repro): a CLOCK tick whose
 * fence_channel[0] has length -100, a CLOCK_ACK and a HEARTBEAT whose name
 * has; and the same for rig_fault_t's text. Before the check each one
 * crashed the decoding process (memcpy of a negative count). */
START_TEST(negative_string_length_rejected)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-neg", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    const hil_msg_type_t *types[] = {HIL_MSG(hil_clock_tick_t), HIL_MSG(hil_clock_ack_t), HIL_MSG(hil_heartbeat_t),
                                     HIL_MSG(hil_rig_fault_t)};
    const char *chans[] = {"CLOCK", "CLOCK_ACK", "HEARTBEAT", "RIG_FAULT"};
    for (int i = 0; i < 4; i++)
        ck_assert_int_eq(hil_node_subscribe_flags(node, chans[i], types[i], HIL_SUB_NO_SEQ_CHECK, on_any_msg, NULL), 0);
    calls = 0;
    uint64_t rng = 99;
    int sent = 0;
    for (int rep = 0; rep < 50; rep++) {
        int32_t neglen = -(int32_t)(1 + tr_next(&rng) % 100000);
        for (int i = 0; i < 4; i++) {
            uint8_t b[128] = {0};
            int n = 0;
            put_be(b, (uint64_t)types[i]->get_hash(), 8);
            n = 8 + 64; /* utime, seq, run_id, sender, mac */
            if (i == 0) {
                b[n++] = 0;          /* state RUN */
                put_be(b + n, 1, 2); /* n_fence 1 */
                n += 2;
            } else if (i == 3) {
                b[n++] = 0; /* robot */
                n += 4;     /* code */
            }
            put_be(b + n, (uint32_t)neglen, 4);
            n += 4;
            memset(b + n, 'x', 16);
            n += 16;
            ck_assert_int_eq(lcm_publish(hil_node_lcm(node), chans[i], b, (unsigned)n), 0);
            sent++;
        }
        drain(node);
    }
    ck_assert_int_eq(calls, 0);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_DECODE), sent);
    hil_node_destroy(node);
}
END_TEST

/* ---- defect 3: sequence poisoning, restarts ---------------------------------- */

typedef struct seqlog {
    GArray *seqs;
    int64_t reject_above; /* handler rejects seq above this as range (0: none) */
} seqlog_t;

static hil_reject_t on_seq(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    seqlog_t *l = user;
    int64_t seq = ((const hil_joint_cmd_t *)msg)->seq;
    if (l->reject_above && seq > l->reject_above)
        return HIL_REJECT_RANGE;
    g_array_append_val(l->seqs, seq);
    return HIL_ACCEPT;
}

/* A JOINT_CMD with seq of sender 0 (raw bytes no node encoded: the
 * tracking rule of before identity, which these tests pin down; a producer
 * that restarts here is the same stream). Identified senders, one stream
 * each and no restart within one: tests/test_identity.c. */
static void pub_cmd(hil_node_t *node, const char *ch, int64_t seq)
{
    hil_joint_cmd_t m = {.utime = 1, .seq = seq};
    uint8_t b[256];
    int n = hil_joint_cmd_t_encode(b, 0, sizeof b, &m);
    ck_assert_int_gt(n, 0);
    ck_assert_int_eq(hil_node_publish_raw(node, ch, b, (unsigned)n), 0);
    drain(node);
}

/* Seeded random producers: gaps (lost messages), restarts to 0 or to a lower
 * seq, and forged messages far ahead or behind at random points (fewer than
 * HIL_NODE_SEQ_CONFIRM in a row: that many consecutive messages of a new
 * sequence are a restart, whoever sends them). No forged message is ever
 * accepted; every real one is, except the first
 * HIL_NODE_SEQ_CONFIRM - 1 after a restart that does not begin at 0. */
START_TEST(seq_poison_never_silences)
{
    int forged_total = 0, restarts = 0;
    for (uint64_t seed = 1; seed <= 200; seed++) {
        uint64_t rng = seed * 7919;
        GError *err = NULL;
        hil_node_t *node = hil_node_create("test-seq", "memq://", &err);
        ck_assert_ptr_nonnull(node);
        seqlog_t a = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t))};
        ck_assert_int_eq(hil_node_subscribe(node, "CMD", HIL_MSG(hil_joint_cmd_t), on_seq, &a), 0);
        GArray *want = g_array_new(FALSE, FALSE, sizeof(int64_t));
        int64_t seq = (int64_t)(tr_next(&rng) % 1000);
        int since_restart = 100, forged_row = 0;
        for (int i = 0; i < 300; i++) {
            uint64_t r = tr_next(&rng) % 100;
            if (r < 3 && i > 0 && seq > 5 * HIL_NODE_SEQ_CONFIRM) { /* restart */
                /* far enough below that its first messages stay below the last accepted */
                int64_t room = seq - 5 * HIL_NODE_SEQ_CONFIRM;
                seq = (tr_next(&rng) & 1) ? 0 : (int64_t)(tr_next(&rng) % (uint64_t)room);
                since_restart = seq == 0 ? 100 : 0;
                restarts++;
            } else if (r < 10 && i > 0 && since_restart >= HIL_NODE_SEQ_CONFIRM &&
                       forged_row < HIL_NODE_SEQ_CONFIRM - 1) { /* forged */
                forged_row++;
                int64_t f = (tr_next(&rng) & 1)
                                ? seq + HIL_NODE_SEQ_JUMP_MAX + 1 + (int64_t)(tr_next(&rng) % (UINT64_C(1) << 61))
                                : seq - (INT64_C(1) << 30) - (int64_t)(tr_next(&rng) % 1000);
                if (tr_next(&rng) % 4 == 0)
                    f = INT64_C(1) << 50; /* the repro's */
                pub_cmd(node, "CMD", f);
                forged_total++;
                continue;
            } else {
                seq += 1 + (int64_t)(tr_next(&rng) % 5);
            }
            forged_row = 0;
            pub_cmd(node, "CMD", seq);
            if (since_restart >= HIL_NODE_SEQ_CONFIRM - 1)
                g_array_append_val(want, seq);
            since_restart++;
        }
        for (guint i = 0; i < want->len && i < a.seqs->len; i++)
            if (g_array_index(a.seqs, int64_t, i) != g_array_index(want, int64_t, i)) {
                fprintf(stderr, "seed %d i %u got %ld want %ld prev %ld\n", (int)seed, i,
                        (long)g_array_index(a.seqs, int64_t, i), (long)g_array_index(want, int64_t, i),
                        i ? (long)g_array_index(want, int64_t, i - 1) : -1L);
                break;
            }
        ck_assert_int_eq(a.seqs->len, want->len);
        for (guint i = 0; i < want->len; i++)
            ck_assert_int_eq(g_array_index(a.seqs, int64_t, i), g_array_index(want, int64_t, i));
        g_array_free(a.seqs, TRUE);
        g_array_free(want, TRUE);
        hil_node_destroy(node);
    }
    ck_assert_int_gt(forged_total, 1000);
    ck_assert_int_gt(restarts, 100);
}
END_TEST

/* The repro's case: 2^50 on a running channel is a counted seq_jump and
 * changes nothing; heard first (before any real message) it costs the real
 * producer HIL_NODE_SEQ_CONFIRM - 1 messages, not the channel. A second
 * subscription of the channel whose handler rejects the forged message is
 * unaffected either way (tracking per subscription). */
START_TEST(seq_2_pow_50)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-seq50", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    seqlog_t a = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t))};
    seqlog_t b = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t)), .reject_above = INT64_C(1) << 40};
    ck_assert_int_eq(hil_node_subscribe(node, "CMD", HIL_MSG(hil_joint_cmd_t), on_seq, &a), 0);
    ck_assert_int_eq(hil_node_subscribe(node, "CMD", HIL_MSG(hil_joint_cmd_t), on_seq, &b), 0);
    pub_cmd(node, "CMD", INT64_C(1) << 50); /* heard first: a takes it, b's handler refuses it */
    for (int64_t s = 1; s <= 20; s++)
        pub_cmd(node, "CMD", s);
    ck_assert_int_eq(a.seqs->len, 1 + 20 - (HIL_NODE_SEQ_CONFIRM - 1));
    ck_assert_int_eq(b.seqs->len, 20);
    pub_cmd(node, "CMD", INT64_C(1) << 50); /* now on a running channel */
    int64_t jumps = hil_node_rejects(node, HIL_REJECT_SEQ_JUMP);
    ck_assert_int_eq(jumps, 2);
    for (int64_t s = 21; s <= 40; s++)
        pub_cmd(node, "CMD", s);
    ck_assert_int_eq(g_array_index(a.seqs, int64_t, a.seqs->len - 1), 40);
    ck_assert_int_eq(b.seqs->len, 40);
    /* a legitimate restart from 0 is taken at once */
    for (int64_t s = 0; s < 5; s++)
        pub_cmd(node, "CMD", s);
    ck_assert_int_eq(g_array_index(a.seqs, int64_t, a.seqs->len - 1), 4);
    ck_assert_int_eq(b.seqs->len, 45);
    g_array_free(a.seqs, TRUE);
    g_array_free(b.seqs, TRUE);
    hil_node_destroy(node);
}
END_TEST

/* ---- defect 5: future stamps ------------------------------------------------- */

static int64_t fake_now(void *user) { return *(const int64_t *)user; }

START_TEST(future_stamps_rejected)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-future", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    int64_t now = INT64_C(1700000000000000);
    hil_node_set_clock(node, fake_now, &now);
    seqlog_t a = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t))};
    ck_assert_int_eq(hil_node_subscribe_flags(node, "TORQ", HIL_MSG(hil_joint_cmd_t), HIL_SUB_NO_SEQ_CHECK, on_seq, &a),
                     0);
    uint64_t rng = 5;
    int want_ok = 0, want_future = 0;
    for (int i = 0; i < 2000; i++) {
        now += (int64_t)(tr_next(&rng) % 10000);
        int64_t off = (int64_t)(tr_next(&rng) % 20000001) - 10000000; /* -10 s .. +10 s */
        if (i % 10 == 0)
            off = HIL_NODE_FUTURE_TOLERANCE_US + (i % 20 == 0); /* the edge */
        if (i % 37 == 0)
            off = 300000000; /* the repro's +300 s */
        hil_joint_cmd_t m = {.utime = now + off, .seq = i};
        ck_assert_int_eq(HIL_PUBLISH(node, "TORQ", hil_joint_cmd_t, &m), 0);
        drain(node);
        if (off > HIL_NODE_FUTURE_TOLERANCE_US)
            want_future++;
        else
            want_ok++;
    }
    ck_assert_int_eq((int)a.seqs->len, want_ok);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_FUTURE), want_future);
    ck_assert_int_gt(want_future, 100);
    ck_assert_str_eq(hil_reject_name(HIL_REJECT_FUTURE), "future");
    /* no clock: no check */
    hil_node_set_clock(node, NULL, NULL);
    hil_joint_cmd_t m = {.utime = INT64_MAX, .seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(node, "TORQ", hil_joint_cmd_t, &m), 0);
    drain(node);
    ck_assert_int_eq((int)a.seqs->len, want_ok + 1);
    g_array_free(a.seqs, TRUE);
    hil_node_destroy(node);
}
END_TEST

/* ---- defect 8: bounded hold-back ----------------------------------------------- */

/* Before any tick the fence holds everything; by default no more than
 * HIL_NODE_HOLD_MAX_MSGS, and what does not fit is counted as overflow.
 * Before the bound every message was kept (+49 MB per 10 s). */
START_TEST(hold_back_bounded_default)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-hold", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    seqlog_t a = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t))};
    ck_assert_int_eq(hil_node_subscribe(node, "X", HIL_MSG(hil_joint_cmd_t), on_seq, &a), 0);
    hil_node_fence_enable(node);
    const int extra = 1234;
    for (int64_t s = 1; s <= HIL_NODE_HOLD_MAX_MSGS + extra; s++) {
        hil_joint_cmd_t m = {.utime = 1, .seq = s};
        ck_assert_int_eq(HIL_PUBLISH(node, "X", hil_joint_cmd_t, &m), 0);
        if (s % 20 == 0)
            drain(node);
    }
    drain(node);
    ck_assert_int_eq(a.seqs->len, 0);
    ck_assert_int_eq(hil_node_held_msgs(node), HIL_NODE_HOLD_MAX_MSGS);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_OVERFLOW), extra);
    ck_assert_int_le(hil_node_held_bytes(node), HIL_NODE_HOLD_MAX_BYTES);
    g_array_free(a.seqs, TRUE);
    hil_node_destroy(node);
}
END_TEST

/* Random limits and message sizes: held never exceeds either bound, held
 * + overflow = sent, and what a fence releases is the held messages in order. */
START_TEST(hold_back_bounded_random)
{
    for (uint64_t seed = 1; seed <= 30; seed++) {
        uint64_t rng = seed * 31337;
        GError *err = NULL;
        hil_node_t *node = hil_node_create("test-hold", "memq://", &err);
        ck_assert_ptr_nonnull(node);
        seqlog_t a = {.seqs = g_array_new(FALSE, FALSE, sizeof(int64_t))};
        ck_assert_int_eq(hil_node_subscribe(node, "X", HIL_MSG(hil_joint_cmd_t), on_seq, &a), 0);
        hil_node_fence_enable(node);
        int64_t max_msgs = 1 + (int64_t)(tr_next(&rng) % 300);
        int64_t max_bytes = 100 + (int64_t)(tr_next(&rng) % 20000);
        hil_node_set_hold_limit(node, max_msgs, max_bytes);
        int n = 1 + (int)(tr_next(&rng) % 600);
        for (int64_t s = 1; s <= n; s++) {
            hil_joint_cmd_t m = {.utime = 1, .seq = s};
            ck_assert_int_eq(HIL_PUBLISH(node, "X", hil_joint_cmd_t, &m), 0);
            drain(node);
            ck_assert_int_le(hil_node_held_msgs(node), max_msgs);
            ck_assert_int_le(hil_node_held_bytes(node), max_bytes);
        }
        int64_t held = hil_node_held_msgs(node);
        ck_assert_int_eq(held + hil_node_rejects(node, HIL_REJECT_OVERFLOW), n);
        char ch[] = "X";
        char *chs[] = {ch};
        int64_t upto = n;
        hil_node_fence_allow(node, 1, chs, &upto, 1);
        ck_assert_int_eq((int64_t)a.seqs->len, held);
        for (guint i = 0; i < a.seqs->len; i++)
            ck_assert_int_eq(g_array_index(a.seqs, int64_t, i), (int64_t)i + 1); /* the first ones, in order */
        ck_assert_int_eq(hil_node_held_msgs(node), 0);
        ck_assert_int_eq(hil_node_held_bytes(node), 0);
        g_array_free(a.seqs, TRUE);
        hil_node_destroy(node);
    }
}
END_TEST

/* ---- a second publisher of a channel this process publishes ------------------ */

START_TEST(second_publisher_named)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-pub", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    uint64_t rng = 3;
    int64_t foreign = 0;
    hil_joint_cmd_t first = {.seq = -1};
    ck_assert_int_eq(HIL_PUBLISH(node, "OUT", hil_joint_cmd_t, &first), 0);
    drain(node); /* from here on the node listens to OUT */
    ck_assert_int_eq(hil_node_foreign_msgs(node), 0);
    for (int i = 0; i < 500; i++) {
        /* our own, several between two handles (heard back: not foreign) */
        int own = 1 + (int)(tr_next(&rng) % 20);
        for (int k = 0; k < own; k++) {
            hil_joint_cmd_t m = {.utime = i, .seq = i * 100 + k};
            ck_assert_int_eq(HIL_PUBLISH(node, "OUT", hil_joint_cmd_t, &m), 0);
        }
        if (tr_next(&rng) % 4 == 0) { /* someone else's on the same channel */
            hil_joint_cmd_t m = {.utime = i, .seq = i, .mode = 1};
            uint8_t b[256];
            int n = hil_joint_cmd_t_encode(b, 0, sizeof b, &m);
            ck_assert_int_eq(lcm_publish(hil_node_lcm(node), "OUT", b, (unsigned)n), 0);
            foreign++;
        }
        hil_heartbeat_t hb = {.utime = i, .seq = i, .name = "x", .detail = ""};
        ck_assert_int_eq(HIL_PUBLISH(node, "HEARTBEAT", hil_heartbeat_t, &hb), 0); /* everyone's: exempt */
        drain(node);
    }
    ck_assert_int_eq(hil_node_foreign_msgs(node), foreign);
    ck_assert_int_gt(foreign, 50);
    hil_node_destroy(node);
}
END_TEST

/* ---- processes: forged CLOCK ticks, hil-clock's command line, heartbeats ---- */

static char *tmpdir;
static void setup(void) { tmpdir = tp_dir_new("test_bus"); }
static void teardown(void) { tp_dir_remove(tmpdir); }

static void on_tick_seq(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hil_msg_peek_t pk;
    if (hil_msg_peek(rbuf->data, rbuf->data_size, &pk) == 0 && pk.seq > *(int64_t *)user)
        *(int64_t *)user = pk.seq;
}

typedef struct hbcount {
    const char *name;
    int n;
} hbcount_t;

static void on_hb_count(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hbcount_t *c = user;
    hil_heartbeat_t hb;
    if (hil_msg_decode(HIL_MSG(hil_heartbeat_t), rbuf->data, (int)rbuf->data_size, &hb) != 0)
        return;
    if (strcmp(hb.name, c->name) == 0)
        c->n++;
    hil_heartbeat_t_decode_cleanup(&hb);
}

/* A forged CLOCK tick far ahead (in seq, in time, or both) while a lockstep
 * run goes on: counted and ignored, the run ends normally. Before, a
 * participant took it, acknowledged a step the master never sent, and the
 * run stalled until the master aborted. */
START_TEST(forged_ticks_do_not_stall)
{
    char *url = tp_url(2);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    pid_t a = tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url_arg, NULL);
    pid_t b = tp_spawnl(tmpdir, "b", "hil-chainlink", "--name=link_b", "--in=CHAIN_A", "--out=CHAIN_B", url_arg, NULL);
    pid_t m = tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_a,link_b", "--timeout=3", "--duration=2",
                        url_arg, NULL);
    uint64_t rng = 11;
    int rc = -1, forged = 0;
    int64_t end = tp_mono_us() + 60000000;
    while (tp_mono_us() < end) {
        hil_clock_tick_t t = {.state = HIL_CLOCK_TICK_T_STATE_RUN};
        switch (forged % 3) {
        case 0: /* far ahead in both */
            t.seq = 1000000 + forged;
            t.utime = INT64_C(1000000000000);
            break;
        case 1: /* a plausible seq, far in time */
            t.seq = (int64_t)(tr_next(&rng) % 3000);
            t.utime = INT64_C(300000000) + (int64_t)(tr_next(&rng) % 1000000);
            break;
        default: /* far in seq, plausible time */
            t.seq = 5000 + (int64_t)(tr_next(&rng) % 100000);
            t.utime = (int64_t)(tr_next(&rng) % 2000000);
        }
        hil_clock_tick_t_publish(lcm, "CLOCK", &t);
        forged++;
        tp_pump(lcm, 2);
        int st;
        if (waitpid(m, &st, WNOHANG) == m) {
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            break;
        }
    }
    if (rc < 0) {
        kill(m, SIGKILL);
        waitpid(m, NULL, 0);
    }
    char *merr = tp_read(tmpdir, "master", "err");
    ck_assert_msg(rc == 0, "master exit %d after %d forged ticks: %s", rc, forged, merr);
    ck_assert_int_gt(forged, 20);
    ck_assert_int_eq(tp_wait(a, 5000000, NULL), 0);
    ck_assert_int_eq(tp_wait(b, 5000000, NULL), 0);
    g_free(merr);
    lcm_destroy(lcm);
    g_free(url_arg);
    g_free(url);
}
END_TEST

/* hil-clock: --timeout=inf waits (it aborted at once), --duration=inf runs
 * on (it ended after one step); SIGTERM then ends it with STOP, status 0. */
START_TEST(clock_infinite_timeout_and_duration)
{
    char *url = tp_url(3);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    hbcount_t hb = {.name = "hil-clock"};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb_count, &hb);
    /* ghost never comes: with an infinite timeout the master keeps waiting */
    pid_t m = tp_spawnl(tmpdir, "m1", "hil-clock", "--participants=ghost", "--timeout=inf", url_arg, NULL);
    ck_assert_int_eq(tp_wait(m, 2500000, lcm), -1); /* still running: killed by tp_wait */
    ck_assert_int_ge(hb.n, 1);
    int64_t max_seq = -1;
    lcm_subscribe(lcm, "CLOCK", on_tick_seq, &max_seq);
    pid_t a =
        tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", "--period-us=100000", url_arg, NULL);
    m = tp_spawnl(tmpdir, "m2", "hil-clock", "--participants=link_a", "--duration=inf", "--timeout=inf", "--quiet",
                  url_arg, NULL);
    int64_t end = tp_mono_us() + 20000000;
    while (max_seq < 100 && tp_mono_us() < end)
        tp_pump(lcm, 20);
    ck_assert_msg(max_seq >= 100, "the master stopped at step %lld", (long long)max_seq);
    int st;
    ck_assert_int_eq(waitpid(m, &st, WNOHANG), 0); /* still running */
    kill(m, SIGTERM);
    ck_assert_int_eq(tp_wait(m, 5000000, NULL), 0);
    ck_assert_int_eq(tp_wait(a, 5000000, NULL), 0); /* STOP */
    lcm_destroy(lcm);
    g_free(url_arg);
    g_free(url);
}
END_TEST

/* Command-line mistakes end start-up with one line: a participant named
 * twice (the run then aborted naming one that had acknowledged), an extra
 * argument (ignored before), and LCM errors say the program's name once. */
START_TEST(command_line_mistakes)
{
    pid_t p = tp_spawnl(tmpdir, "dup", "hil-clock", "--participants=a,b,a", "--timeout=1", NULL);
    ck_assert_int_eq(tp_wait(p, 10000000, NULL), 2);
    char *e = tp_read(tmpdir, "dup", "err");
    ck_assert_msg(strstr(e, "'a' given twice"), "%s", e);
    g_free(e);
    p = tp_spawnl(tmpdir, "extra", "hil-clock", "--participants=a", "stray", NULL);
    ck_assert_int_eq(tp_wait(p, 10000000, NULL), 2);
    e = tp_read(tmpdir, "extra", "err");
    ck_assert_msg(strstr(e, "unexpected argument 'stray'"), "%s", e);
    g_free(e);
    p = tp_spawnl(tmpdir, "cli", "hil-chainlink", "--out=X", "stray", NULL);
    ck_assert_int_eq(tp_wait(p, 10000000, NULL), 2);
    e = tp_read(tmpdir, "cli", "err");
    ck_assert_msg(strstr(e, "hil-chainlink: unexpected argument 'stray'"), "%s", e);
    g_free(e);
    p = tp_spawnl(tmpdir, "lcm", "hil-chainlink", "--out=X", "--lcm-url=nosuchprovider://x", NULL);
    ck_assert_int_eq(tp_wait(p, 10000000, NULL), 1);
    e = tp_read(tmpdir, "lcm", "err");
    ck_assert_msg(strstr(e, "hil-chainlink: cannot") && !strstr(e, "hil-chainlink: hil-chainlink"), "%s", e);
    g_free(e);
}
END_TEST

/* Two real-time processes publishing one channel (a second set on the
 * same URL): each names the channel. */
START_TEST(second_publisher_process)
{
    char *url = tp_url(5);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    pid_t a = tp_spawnl(tmpdir, "pa", "hil-chainlink", "--name=pa", "--clock=realtime", "--out=SAME",
                        "--period-us=20000", url_arg, NULL);
    pid_t b = tp_spawnl(tmpdir, "pb", "hil-chainlink", "--name=pb", "--clock=realtime", "--out=SAME",
                        "--period-us=20000", url_arg, NULL);
    int64_t end = tp_mono_us() + 20000000;
    int named = 0;
    while (!named && tp_mono_us() < end) {
        usleep(100000);
        char *ea = tp_read(tmpdir, "pa", "err"), *eb = tp_read(tmpdir, "pb", "err");
        named = strstr(ea, "another process publishes SAME") && strstr(eb, "another process publishes SAME");
        g_free(ea);
        g_free(eb);
    }
    kill(a, SIGTERM);
    kill(b, SIGTERM);
    ck_assert_int_eq(tp_wait(a, 5000000, NULL), 0);
    ck_assert_int_eq(tp_wait(b, 5000000, NULL), 0);
    ck_assert_msg(named, "the second publisher went unnoticed");
    g_free(url_arg);
    g_free(url);
}
END_TEST

/* A participant waiting for its master still sends its heartbeat (about
 * once a second; before, one at start and then nothing). */
START_TEST(waiting_participant_heartbeat)
{
    char *url = tp_url(4);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    hbcount_t hb = {.name = "link_w"};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb_count, &hb);
    pid_t a = tp_spawnl(tmpdir, "w", "hil-chainlink", "--name=link_w", "--out=CHAIN_W", url_arg, NULL);
    int64_t end = tp_mono_us() + 20000000;
    while (hb.n < 1 && tp_mono_us() < end)
        tp_pump(lcm, 20);
    ck_assert_int_ge(hb.n, 1);
    int first = hb.n;
    int64_t t0 = tp_mono_us();
    while (tp_mono_us() - t0 < 3500000)
        tp_pump(lcm, 20);
    ck_assert_msg(hb.n - first >= 2, "%d heartbeats in 3.5 s of waiting", hb.n - first);
    kill(a, SIGTERM);
    ck_assert_int_eq(tp_wait(a, 5000000, NULL), 0);
    lcm_destroy(lcm);
    g_free(url_arg);
    g_free(url);
}
END_TEST

static Suite *bus_suite(void)
{
    Suite *s = suite_create("bus");
    TCase *tc = tcase_create("node");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, negative_string_length_rejected);
    tcase_add_test(tc, seq_poison_never_silences);
    tcase_add_test(tc, seq_2_pow_50);
    tcase_add_test(tc, future_stamps_rejected);
    tcase_add_test(tc, hold_back_bounded_default);
    tcase_add_test(tc, hold_back_bounded_random);
    tcase_add_test(tc, second_publisher_named);
    suite_add_tcase(s, tc);
    TCase *tp = tcase_create("process");
    tcase_add_checked_fixture(tp, setup, teardown);
    tcase_set_timeout(tp, 150);
    tcase_add_test(tp, forged_ticks_do_not_stall);
    tcase_add_test(tp, clock_infinite_timeout_and_duration);
    tcase_add_test(tp, command_line_mistakes);
    tcase_add_test(tp, waiting_participant_heartbeat);
    tcase_add_test(tp, second_publisher_process);
    suite_add_tcase(s, tp);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(bus_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
