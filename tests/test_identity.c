/* Run and source identity on every message (docs/ARCHITECTURE.md,
 * "Identity"; issue 20 items 1 and 4):
 *  - per-sender sequence tracking (common/hil_seqtrack.h) over many seeded
 *    random interleavings of a genuine sender and another: each stream's
 *    verdicts are exactly those of a tracker that hears that stream alone;
 *    a same-sender seq far ahead never turns the genuine later ones into
 *    duplicates; a flood of new senders never silences the genuine one;
 *  - on the bus: a forged seq far ahead with the genuine sender's id is
 *    rejected and the genuine stream goes on (no duplicate); a command
 *    channel has one owner, a restarted producer takes over from a silent
 *    one;
 *  - a real-time hil-gyro in a run takes none of another run's PLANT_TRUTH
 *    (counted as foreign_run), and its GYRO follows the genuine truth only;
 *  - hil-launch: every message of a run carries the manifest's run id (as
 *    --run-id gave it); a
 *    second JOINT_CMD publisher in the plant-side set makes hil-joints go
 *    safe and exit 10, and the set stops with exit 10 naming the sender;
 *    a malformed --run-id or HIL_RUN_ID is a usage error (exit 2);
 *  - the set's rates ($HIL_RATES, issue 20 item 3): parsed strictly, each
 *    source held to its producer's rate; the handover time follows the
 *    channel's period (two periods, at least 0.5 s), so a 1 Hz channel
 *    keeps its owner between messages; a heartbeat without the bus key's
 *    MAC names nobody.
 * Traffic on the test's own loopback ports (ttl=0), bounded in count.
 * Over 600 lines: the tracker's properties, the node's identity rules and
 * the launcher's cases share the counting handlers and the drain helper;
 * split, each file would repeat them. */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <glib/gstdio.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_inflow.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "common/hil_seqtrack.h"
#include "common/hil_time.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_plant_truth_t.h"
#include "launch/launch.h"
#include "tests/testproc.h"

static uint64_t xs(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

/* ---- per-sender tracking, pure ----------------------------------------------- */

/* One message to a tracker: the verdict, and the accept noted as a node
 * does (the handler accepts everything here). */
static hil_reject_t feed(hil_seqtrack_t *t, int64_t sender, int64_t seq, int64_t us)
{
    hil_reject_t r = hil_seqtrack_verdict(t, sender, seq, us);
    if (r == HIL_ACCEPT)
        hil_seqtrack_accepted(t, sender, seq, us);
    return r;
}

/* Two identified senders, interleaved at random: A genuine (seq +1 per
 * message, some lost, a period of jittered microseconds), B anything (A's
 * seqs, far ahead, behind, repeats). Every message's verdict in the mixed
 * tracker equals that of a tracker fed its sender's stream alone (two
 * independent computations), and A, which never repeats or jumps beyond
 * what its time allows, is never rejected. */
START_TEST(streams_are_independent)
{
    const int64_t A = INT64_C(0x1234567800000001), B = INT64_C(0x1234567800000002);
    for (uint64_t seed = 1; seed <= 300; seed++) {
        uint64_t s = seed * 0x9e3779b97f4a7c15ULL;
        hil_seqtrack_t mix = {0}, only_a = {0}, only_b = {0};
        int64_t us = 1000, a_seq = (int64_t)(xs(&s) % 1000), b_seq = 0;
        int a_sent = 0;
        for (int i = 0; i < 400; i++) {
            us += 1 + (int64_t)(xs(&s) % 20000);
            if (xs(&s) % 3) {
                a_seq += 1 + (xs(&s) % 8 == 0 ? (int64_t)(xs(&s) % 5) : 0); /* a few lost */
                hil_reject_t rm = feed(&mix, A, a_seq, us), ra = feed(&only_a, A, a_seq, us);
                ck_assert_int_eq(rm, ra);
                ck_assert_msg(rm == HIL_ACCEPT, "seed %llu: genuine seq %lld rejected as %s", (unsigned long long)seed,
                              (long long)a_seq, hil_reject_name(rm));
                a_sent++;
            } else {
                switch (xs(&s) % 5) {
                case 0: b_seq = a_seq; break;
                case 1: b_seq = a_seq + 1; break;
                case 2: b_seq = a_seq + (int64_t)(xs(&s) % (UINT64_C(1) << 40)); break;
                case 3: b_seq = a_seq - (int64_t)(xs(&s) % 100); break;
                default: break; /* a repeat of its last */
                }
                ck_assert_int_eq(feed(&mix, B, b_seq, us), feed(&only_b, B, b_seq, us));
            }
        }
        ck_assert_int_gt(a_sent, 100);
    }
}
END_TEST

/* The same sender id, forged: a seq further ahead than the time since the
 * last accepted allows is a seq jump and moves nothing, so the genuine
 * messages after it are all taken (none "duplicate"); and the allowance is
 * what hil_seqtrack_allowed() says, to the message. */
START_TEST(forged_far_ahead_silences_nobody)
{
    const int64_t A = INT64_C(0x0badcafe00000007);
    for (uint64_t seed = 1; seed <= 300; seed++) {
        uint64_t s = seed * 0xd1b54a32d192ed03ULL;
        hil_seqtrack_t t = {0};
        int64_t us = 5000, seq = 0, last_us = us;
        ck_assert_int_eq(feed(&t, A, seq, us), HIL_ACCEPT);
        int forged = 0;
        for (int i = 0; i < 300; i++) {
            us += 1 + (int64_t)(xs(&s) % 50000);
            if (xs(&s) % 4 == 0) {
                int64_t allowed = hil_seqtrack_allowed(us - last_us);
                int64_t beyond = 1 + (int64_t)(xs(&s) % (UINT64_C(1) << (xs(&s) % 60)));
                ck_assert_int_eq(feed(&t, A, seq + allowed + beyond, us), HIL_REJECT_SEQ_JUMP);
                /* exactly at the allowance: believed (it is no forgery the order can tell) */
                hil_seqtrack_t probe = t;
                ck_assert_int_eq(hil_seqtrack_verdict(&probe, A, seq + allowed, us), HIL_ACCEPT);
                forged++;
                continue;
            }
            seq++;
            ck_assert_int_eq(feed(&t, A, seq, us), HIL_ACCEPT);
            ck_assert_int_eq(feed(&t, A, seq, us + 1), HIL_REJECT_DUPLICATE); /* a true duplicate still is one */
            last_us = us;
        }
        ck_assert_int_gt(forged, 30);
    }
    ck_assert_int_eq(hil_seqtrack_allowed(0), HIL_SEQTRACK_SLACK);
    ck_assert_int_eq(hil_seqtrack_allowed(INT64_MAX), HIL_SEQTRACK_JUMP_MAX);
}
END_TEST

/* More senders than the tracker holds: the genuine one may be forgotten
 * (then it is a new stream again), never rejected. */
START_TEST(sender_flood_never_silences)
{
    const int64_t A = INT64_C(0x7777777700000001);
    for (uint64_t seed = 1; seed <= 100; seed++) {
        uint64_t s = seed;
        hil_seqtrack_t t = {0};
        int64_t us = 0;
        for (int i = 0; i < 500; i++) {
            us += 1000;
            int n = (int)(xs(&s) % (2 * HIL_SEQTRACK_SENDERS));
            for (int k = 0; k < n; k++)
                feed(&t, (int64_t)(xs(&s) | 1), (int64_t)(xs(&s) >> 1), us);
            ck_assert_int_eq(feed(&t, A, i, us), HIL_ACCEPT);
        }
    }
}
END_TEST

/* Sender 0 (bytes not published by a node) keeps the rule of before
 * identity: seq 0 is a restart at once, another new sequence after
 * HIL_SEQTRACK_CONFIRM in a row. */
START_TEST(sender_zero_keeps_the_old_rule)
{
    hil_seqtrack_t t = {0};
    ck_assert_int_eq(feed(&t, 0, 10, 1), HIL_ACCEPT);
    ck_assert_int_eq(feed(&t, 0, 10, 2), HIL_REJECT_DUPLICATE);
    ck_assert_int_eq(feed(&t, 0, 0, 3), HIL_ACCEPT); /* restart */
    ck_assert_int_eq(feed(&t, 0, 5000, 4), HIL_ACCEPT);
    for (int k = 0; k < HIL_SEQTRACK_CONFIRM - 1; k++)
        ck_assert_int_eq(feed(&t, 0, 100 + k, 5 + k), HIL_REJECT_REORDER);
    ck_assert_int_eq(feed(&t, 0, 100 + HIL_SEQTRACK_CONFIRM - 1, 9), HIL_ACCEPT);
    /* an identified sender has no such adoption: behind stays behind */
    const int64_t A = 42;
    ck_assert_int_eq(feed(&t, A, 1000, 10), HIL_ACCEPT);
    for (int k = 0; k < 10; k++)
        ck_assert_int_eq(feed(&t, A, 10 + k, 11 + k), HIL_REJECT_REORDER);
}
END_TEST

/* ---- on the bus ------------------------------------------------------------------ */

typedef struct cmd_seen {
    int calls;
    int64_t last_seq;
    double last_rate0;
} cmd_seen_t;

static hil_reject_t on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    cmd_seen_t *c = user;
    c->calls++;
    c->last_seq = m->seq;
    c->last_rate0 = m->theta_dot_d[0];
    return HIL_ACCEPT;
}

static void drain(hil_node_t *n, int ms)
{
    int64_t end = tp_mono_us() + (int64_t)ms * 1000;
    while (tp_mono_us() < end)
        hil_node_handle(n, 5);
}

/* A genuine publisher node and a forger that copies its sender id and
 * stamps a seq 100000 ahead right after each genuine message: the receiver
 * takes every genuine one (counted seq_jump for the forged, no duplicate,
 * no reorder). Then a second sender on JOINT_CMD of the same run: rejected
 * as second_publisher, the channel closed, named with its heartbeat. */
START_TEST(forged_seq_on_the_bus)
{
    char *url = tp_url(0);
    GError *err = NULL;
    hil_node_t *rx = hil_node_create("test-rx", url, &err);
    hil_node_t *tx = hil_node_create("test-tx", url, &err);
    ck_assert_ptr_nonnull(rx);
    ck_assert_ptr_nonnull(tx);
    const int64_t run = INT64_C(0x5eed5eed5eed5eed);
    hil_node_set_run_id(rx, run, 1);
    hil_node_set_run_id(tx, run, 1);
    cmd_seen_t seen = {0};
    ck_assert_int_eq(hil_node_subscribe(rx, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &seen), 0);
    const int n = 60;
    for (int i = 0; i < n; i++) {
        hil_joint_cmd_t m = {.utime = i, .seq = i};
        m.theta_dot_d[0] = 0.01;
        ck_assert_int_eq(HIL_PUBLISH(tx, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
        /* the forgery: same run, same sender, seq far ahead, another rate */
        hil_joint_cmd_t f = {.utime = i, .seq = i + 100000};
        f.theta_dot_d[0] = 0.5;
        uint8_t b[512];
        int len = hil_joint_cmd_t_encode(b, 0, sizeof b, &f);
        hil_msg_put_identity(b, run, hil_node_sender(tx));
        ck_assert_int_eq(hil_node_publish_raw(tx, "JOINT_CMD", b, (unsigned)len), 0);
        drain(rx, 2);
    }
    drain(rx, 200);
    ck_assert_int_eq(seen.calls, n);
    ck_assert_int_eq(seen.last_seq, n - 1);
    ck_assert(seen.last_rate0 == 0.01);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_SEQ_JUMP), n);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_DUPLICATE), 0);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_REORDER), 0);
    ck_assert_ptr_null(hil_node_second_publisher(rx, NULL));

    /* a second publisher of the same run, heard by its heartbeat first */
    hil_node_t *other = hil_node_create("test-other", url, &err);
    ck_assert_ptr_nonnull(other);
    hil_node_set_run_id(other, run, 1);
    hil_node_heartbeat(other, 0, 1000000);
    drain(rx, 100);
    hil_joint_cmd_t o = {.utime = 1, .seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(other, "JOINT_CMD", hil_joint_cmd_t, &o), 0);
    drain(rx, 100);
    int64_t who = 0;
    const char *ch = hil_node_second_publisher(rx, &who);
    ck_assert_ptr_nonnull(ch);
    ck_assert_str_eq(ch, "JOINT_CMD");
    ck_assert_int_eq(who, hil_node_sender(other));
    char *d = hil_node_second_publisher_describe(rx);
    char *pid = g_strdup_printf("(test-other pid %d)", (int)getpid());
    ck_assert_msg(strstr(d, pid) != NULL, "%s", d);
    /* closed: the owner's next messages are rejected too */
    hil_joint_cmd_t m = {.utime = n, .seq = n};
    ck_assert_int_eq(HIL_PUBLISH(tx, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
    drain(rx, 100);
    ck_assert_int_eq(seen.calls, n);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_SECOND_PUBLISHER), 2);
    g_free(pid);
    g_free(d);
    hil_node_destroy(other);
    hil_node_destroy(tx);
    hil_node_destroy(rx);
    g_free(url);
}
END_TEST

/* A data channel has an owner too: CAMERA_POSE forged by a second process
 * of the same run (poses shifted by less than the controller's plausibility
 * bound, sequence numbers ahead of the camera's), interleaved at random
 * (seeded) with the camera's own frames: every genuine frame is taken, in
 * order, none counted duplicate or reorder; every forged one is rejected as
 * second_publisher; the channel stays open (a data channel does not stop
 * the process). The forger speaks first in some seeds: the owner is the
 * first sender heard, so there the forger owns the channel and the camera
 * is the one rejected, and the counts say exactly that. */
typedef struct pose_seen {
    int calls;
    int64_t last_seq;
    int forged;
} pose_seen_t;

static hil_reject_t on_pose(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_camera_pose_t *m = msg;
    pose_seen_t *p = user;
    p->calls++;
    p->last_seq = m->seq;
    p->forged += m->p_CM[0] != 0.0;
    return HIL_ACCEPT;
}

START_TEST(forged_pose_of_a_second_sender_is_rejected)
{
    char *url = tp_url(0);
    GError *err = NULL;
    const int64_t run = INT64_C(0x0dd5eed0dd5eed01);
    for (uint64_t seed = 1; seed <= 6; seed++) {
        hil_node_t *rx = hil_node_create("test-ctl", url, &err);
        hil_node_t *cam = hil_node_create("test-camera", url, &err);
        hil_node_t *forger = hil_node_create("test-forger", url, &err);
        ck_assert(rx && cam && forger);
        hil_node_set_run_id(rx, run, 1);
        hil_node_set_run_id(cam, run, 1);
        hil_node_set_run_id(forger, run, 1);
        pose_seen_t seen = {0};
        ck_assert_int_eq(hil_node_subscribe(rx, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_pose, &seen), 0);
        uint64_t st = seed * 0x9e3779b97f4a7c15ull;
        int n_cam = 0, n_forged = 0, forger_first = -1;
        for (int i = 0; i < 80; i++) {
            int forge = (xs(&st) >> 11) % 3 == 0;
            if (forger_first < 0)
                forger_first = forge;
            hil_camera_pose_t m = {.utime = i, .seq = forge ? 1000 + n_forged : n_cam, .status = 0};
            m.p_CM[2] = 0.3;
            m.p_CM[0] = forge ? 0.05 : 0.0; /* 5 cm: within any plausibility bound of one frame */
            m.q_CM[0] = 1.0;
            ck_assert_int_eq(HIL_PUBLISH(forge ? forger : cam, "CAMERA_POSE", hil_camera_pose_t, &m), 0);
            n_forged += forge;
            n_cam += !forge;
            drain(rx, 2);
        }
        drain(rx, 200);
        int kept = forger_first ? n_forged : n_cam, refused = forger_first ? n_cam : n_forged;
        ck_assert_int_eq(seen.calls, kept);
        ck_assert_int_eq(seen.forged, forger_first ? n_forged : 0);
        ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_SECOND_PUBLISHER), refused);
        ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_DUPLICATE), 0);
        ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_REORDER), 0);
        ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_SEQ_JUMP), 0);
        ck_assert_ptr_null(hil_node_second_publisher(rx, NULL)); /* not closed: a data channel */
        hil_node_destroy(forger);
        hil_node_destroy(cam);
        hil_node_destroy(rx);
    }
    g_free(url);
}
END_TEST

/* A producer restarted (hil-launch waits 0.5 s before it starts one again)
 * is a new sender: it takes over a command channel whose owner has been
 * silent for HIL_NODE_OWNER_HANDOVER_US; while the new owner is alive, a
 * third sender is a second publisher. */
START_TEST(restarted_producer_takes_over)
{
    char *url = tp_url(3);
    GError *err = NULL;
    const int64_t run = 77;
    hil_node_t *rx = hil_node_create("test-rx", url, &err);
    ck_assert_ptr_nonnull(rx);
    hil_node_set_run_id(rx, run, 1);
    cmd_seen_t seen = {0};
    ck_assert_int_eq(hil_node_subscribe(rx, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &seen), 0);
    for (int gen = 0; gen < 2; gen++) {
        hil_node_t *tx = hil_node_create("test-jog", url, &err);
        ck_assert_ptr_nonnull(tx);
        hil_node_set_run_id(tx, run, 1);
        for (int i = 0; i < 5; i++) {
            hil_joint_cmd_t m = {.utime = i, .seq = i}; /* a restart begins at 0 again */
            ck_assert_int_eq(HIL_PUBLISH(tx, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
            drain(rx, 20);
        }
        hil_node_destroy(tx);
        drain(rx, (int)(HIL_NODE_OWNER_HANDOVER_US / 1000) + 100); /* down, and the restart delay */
    }
    ck_assert_int_eq(seen.calls, 10);
    ck_assert_ptr_null(hil_node_second_publisher(rx, NULL));
    hil_node_t *a = hil_node_create("test-jog", url, &err), *b = hil_node_create("test-jog", url, &err);
    hil_node_set_run_id(a, run, 1);
    hil_node_set_run_id(b, run, 1);
    hil_joint_cmd_t m = {.utime = 1, .seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(a, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
    drain(rx, 50);
    ck_assert_int_eq(HIL_PUBLISH(b, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
    drain(rx, 50);
    int64_t who = 0;
    ck_assert_ptr_nonnull(hil_node_second_publisher(rx, &who));
    ck_assert_int_eq(who, hil_node_sender(b));
    ck_assert_int_eq(seen.calls, 11);
    hil_node_destroy(a);
    hil_node_destroy(b);
    hil_node_destroy(rx);
    g_free(url);
}
END_TEST

/* ---- the set's rates and the handover (issue 20 items 2 and 3) ------------------- */

static int64_t g_fake_us;
static int64_t fake_now(void *user)
{
    (void)user;
    return g_fake_us;
}

typedef struct gyro_count {
    int calls;
} gyro_count_t;

static hil_reject_t on_gyro_count(const void *msg, int64_t recv_utime, void *user)
{
    (void)msg;
    (void)recv_utime;
    ((gyro_count_t *)user)->calls++;
    return HIL_ACCEPT;
}

/* $HIL_RATES (hil-launch: the producers' own rates): parsed strictly (a bad
 * entry fails the node, exit 2), declared on every typed subscription of
 * its channels over the process's own declaration, never on the lockstep
 * protocol's channels; a source beyond its rate is dropped as rate, over
 * many seeded rates and flood factors, and a source within it loses
 * nothing. */
START_TEST(set_rates_bound_each_source)
{
    static const char *const bad[] = {"GYRO",     "GYRO=",    "=5",       "GYRO=-1", "GYRO=0",
                                      "GYRO=nan", "GYRO=inf", "GYRO=5Hz", "GYRO=5,", "GYRO=5,,X=1"};
    for (size_t i = 0; i < G_N_ELEMENTS(bad); i++) {
        GHashTable *t = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
        char *why = NULL;
        ck_assert_msg(hil_node_rates_parse(bad[i], t, &why) == -1, "%s taken", bad[i]);
        ck_assert_ptr_nonnull(why);
        g_free(why);
        g_hash_table_destroy(t);
        g_setenv(HIL_NODE_RATES_ENV, bad[i], TRUE);
        GError *err = NULL;
        ck_assert_ptr_null(hil_node_create("test-rates", "memq://", &err));
        ck_assert_int_eq(hil_node_error_exit(err), 2);
        ck_assert_msg(strstr(err->message, HIL_NODE_RATES_ENV) != NULL, "%s", err->message);
        g_error_free(err);
    }
    uint64_t seed = 20;
    for (int draw = 0; draw < 24; draw++) {
        double hz = 1.0 + (double)(xs(&seed) % 400);    /* the producer's configured rate */
        double factor = 0.5 + (double)(xs(&seed) % 12); /* how fast the source really sends */
        char *env = g_strdup_printf("CLOCK=5,GYRO=%g,JOINT_STATE=40", hz);
        g_setenv(HIL_NODE_RATES_ENV, env, TRUE);
        GError *err = NULL;
        hil_node_t *rx = hil_node_create("test-rates", "memq://", &err);
        ck_assert_ptr_nonnull(rx);
        gyro_count_t got = {0};
        ck_assert_int_eq(hil_node_subscribe(rx, "GYRO", HIL_MSG(hil_gyro_t), on_gyro_count, &got), 0);
        /* the receiver's own guess does not override the producer's rate */
        ck_assert_int_eq(hil_node_declare_rate(rx, "GYRO", 1000.0 * hz), 0);
        ck_assert(hil_node_declared_rate(rx, "GYRO") == hz);
        ck_assert(hil_node_declared_rate(rx, "JOINT_STATE") == 40.0);
        ck_assert(hil_node_declared_rate(rx, "CLOCK") == 0.0);
        ck_assert(hil_node_declared_rate(rx, "HEARTBEAT") == 0.0);
        hil_node_set_clock(rx, fake_now, NULL);
        const double T = 1.5, send_hz = factor * hz;
        const int n = (int)(T * send_hz);
        for (int i = 0; i < n; i++) {
            g_fake_us = (int64_t)llround((double)i * 1e6 / send_hz);
            hil_gyro_t m = {.utime = g_fake_us, .seq = i, .valid = 1, .q_IB = {1, 0, 0, 0}};
            ck_assert_int_eq(HIL_PUBLISH(rx, "GYRO", hil_gyro_t, &m), 0);
            if (i % 8 == 7)
                ck_assert_int_ge(hil_node_handle(rx, 0), 0);
        }
        ck_assert_int_ge(hil_node_handle(rx, 0), 0);
        int64_t rate = hil_node_rejects(rx, HIL_REJECT_RATE), queue = hil_node_rejects(rx, HIL_REJECT_QUEUE);
        ck_assert_int_eq(got.calls + rate + queue, n);
        if (factor <= 1.0) {
            ck_assert_int_eq(rate + queue, 0); /* within its rate: nothing lost */
        } else if (factor > HIL_INFLOW_RATE_TOL + 1.0) {
            /* beyond it: at most the allowance of T s and one burst delivered */
            ck_assert_int_gt(rate, 0);
            ck_assert_msg(got.calls <= (int)ceil(HIL_INFLOW_RATE_TOL * hz * T) + hil_inflow_burst(hz),
                          "%d delivered of %d at %g Hz declared %g", got.calls, n, send_hz, hz);
        }
        hil_node_destroy(rx);
        g_free(env);
    }
    g_unsetenv(HIL_NODE_RATES_ENV);
}
END_TEST

/* The handover time, over many rates: never below the floor (a loaded
 * host's stall, the launcher's restart delay), never below two periods, and
 * exactly the larger of the two. */
START_TEST(handover_follows_the_period)
{
    ck_assert_int_eq(hil_node_owner_handover_us(0.0), HIL_NODE_OWNER_HANDOVER_US);
    ck_assert_int_eq(hil_node_owner_handover_us(NAN), HIL_NODE_OWNER_HANDOVER_US);
    uint64_t seed = 2;
    for (int i = 0; i < 500; i++) {
        double hz = exp(-4.0 + 12.0 * (double)(xs(&seed) % 100000) / 1e5); /* 0.02 .. 3000 Hz */
        int64_t h = hil_node_owner_handover_us(hz);
        double two = HIL_NODE_OWNER_PERIODS * 1e6 / hz;
        ck_assert_int_ge(h, HIL_NODE_OWNER_HANDOVER_US);
        ck_assert((double)h >= two);
        ck_assert((double)h <= fmax(two + 1.0, (double)HIL_NODE_OWNER_HANDOVER_US));
    }
    /* every channel of the shipped sets is at 4 Hz or faster: today's 0.5 s */
    ck_assert_int_eq(hil_node_owner_handover_us(4.0), HIL_NODE_OWNER_HANDOVER_US);
}
END_TEST

/* On the bus: JOINT_CMD declared at 1 Hz (a slow controller). Its owner is
 * silent 0.7 s between two commands, as at 1 Hz it always is; another
 * sender then is a second publisher, not a restart (with the fixed 0.5 s it
 * took the channel over). With authentication on, a HEARTBEAT without the
 * key's MAC that claims the intruder's sender id under another name is
 * refused (bad_mac): the intruder is named by its own heartbeat alone. */
START_TEST(slow_channel_keeps_its_owner)
{
    char *dir = g_dir_make_tmp("test-identity-XXXXXX", NULL);
    char *key = g_build_filename(dir, "bus.key", NULL);
    ck_assert(g_file_set_contents(key, "00112233445566778899aabbccddeeff0123456789abcdeffedcba9876543210\n", -1, NULL));
    ck_assert_int_eq(chmod(key, 0600), 0);
    char *url = tp_url(4);
    GError *err = NULL;
    const int64_t run = 99;
    g_setenv(HIL_NODE_RATES_ENV, "JOINT_CMD=1", TRUE);
    g_setenv("HIL_AUTH_KEY_FILE", key, TRUE);
    hil_node_t *rx = hil_node_create("test-rx", url, &err);
    hil_node_t *tx = hil_node_create("test-ctl", url, &err);
    hil_node_t *other = hil_node_create("test-other", url, &err);
    g_unsetenv("HIL_AUTH_KEY_FILE");
    hil_node_t *forger = hil_node_create("test-forger", url, &err); /* without the key */
    g_unsetenv(HIL_NODE_RATES_ENV);
    ck_assert_ptr_nonnull(rx);
    ck_assert_ptr_nonnull(tx);
    ck_assert_ptr_nonnull(other);
    ck_assert_ptr_nonnull(forger);
    hil_node_set_run_id(rx, run, 1);
    hil_node_set_run_id(tx, run, 1);
    hil_node_set_run_id(other, run, 1);
    hil_node_set_run_id(forger, run, 1);
    ck_assert_int_eq(hil_node_auth_on(rx), 1);
    cmd_seen_t seen = {0};
    ck_assert_int_eq(hil_node_subscribe(rx, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &seen), 0);
    ck_assert(hil_node_declared_rate(rx, "JOINT_CMD") == 1.0);
    hil_joint_cmd_t m = {.utime = 1, .seq = 0};
    ck_assert_int_eq(HIL_PUBLISH(tx, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
    drain(rx, 50);
    /* the framing heartbeat: the intruder's id, another name, no MAC */
    hil_heartbeat_t hb = {.utime = 1, .name = (char *)"framed-name", .pid = 1, .detail = (char *)""};
    uint8_t b[2048];
    int len = hil_heartbeat_t_encode(b, 0, sizeof b, &hb);
    ck_assert_int_gt(len, 0);
    hil_msg_put_identity(b, run, hil_node_sender(other));
    ck_assert_int_eq(hil_node_publish_raw(forger, "HEARTBEAT", b, (unsigned)len), 0);
    drain(rx, 650); /* silent 0.7 s in all: beyond the floor, within two periods */
    ck_assert_int_ge(hil_node_rejects(rx, HIL_REJECT_BAD_MAC), 1);
    ck_assert_int_eq(HIL_PUBLISH(other, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
    drain(rx, 50);
    int64_t who = 0;
    ck_assert_ptr_nonnull(hil_node_second_publisher(rx, &who));
    ck_assert_int_eq(who, hil_node_sender(other));
    ck_assert_int_eq(seen.calls, 1);
    char *d = hil_node_second_publisher_describe(rx);
    ck_assert_msg(strstr(d, "framed-name") == NULL && strstr(d, "no heartbeat heard") != NULL, "%s", d);
    g_free(d);
    hil_node_destroy(forger);
    hil_node_destroy(other);
    hil_node_destroy(tx);
    hil_node_destroy(rx);
    ck_assert_int_eq(g_remove(key), 0);
    ck_assert_int_eq(g_rmdir(dir), 0);
    g_free(key);
    g_free(dir);
    g_free(url);
}
END_TEST

/* ---- a real-time process takes nothing of another run ---------------------------- */

typedef struct gyro_watch {
    int n_valid;
    double max_rate;
    int64_t foreign; /* from hil-gyro's heartbeats */
} gyro_watch_t;

static hil_reject_t on_gyro(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_gyro_t *g = msg;
    gyro_watch_t *w = user;
    if (g->valid) {
        w->n_valid++;
        w->max_rate = fmax(w->max_rate, fabs(g->omega_B[0]));
    }
    return HIL_ACCEPT;
}

static hil_reject_t on_hb(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_heartbeat_t *hb = msg;
    if (hb->name && strcmp(hb->name, "hil-gyro") == 0)
        ((gyro_watch_t *)user)->foreign = hb->rejects[HIL_REJECT_FOREIGN_RUN];
    return HIL_ACCEPT;
}

/* hil-gyro in real time in run R: the test plays PLANT_TRUTH of R at rest
 * and, interleaved, another run's PLANT_TRUTH turning at 0.2 rad/s (as
 * lcm-logplayer of an old log would). Every foreign message is counted as
 * foreign_run and none reaches the gyro's output: GYRO stays at rest (its
 * noise is 1e-4 rad/s, the foreign rate 2000 times that). */
START_TEST(foreign_run_is_rejected_in_real_time)
{
    char *dir = tp_dir_new("hil-test-identity");
    char *url = tp_url(1);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    g_setenv("HIL_RUN_ID", "00000000000000a1", TRUE);
    const char *args[] = {"--clock=realtime", u, "--config=config/gyro.ini", "--seed=3", NULL};
    pid_t pid = tp_spawn(dir, "gyro", "hil-gyro", args);
    g_unsetenv("HIL_RUN_ID");
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-truth", url, &err);
    ck_assert_ptr_nonnull(node);
    hil_node_set_run_id(node, 0xa1, 1);
    gyro_watch_t w = {0};
    ck_assert_int_eq(hil_node_subscribe(node, "GYRO", HIL_MSG(hil_gyro_t), on_gyro, &w), 0);
    ck_assert_int_eq(
        hil_node_subscribe_flags(node, "HEARTBEAT", HIL_MSG(hil_heartbeat_t), HIL_SUB_NO_SEQ_CHECK, on_hb, &w), 0);
    drain(node, 700); /* its subscription is up */
    const int n = 150;
    const int64_t foreign_sender = hil_node_sender_make("hil-plant", 0x1234);
    for (int i = 0; i < n; i++) {
        hil_plant_truth_t m;
        memset(&m, 0, sizeof m);
        m.utime = hil_wall_utime();
        m.seq = i;
        m.q_IB[0] = 1;
        m.q_IE[0] = m.q_IT[0] = 1;
        ck_assert_int_eq(HIL_PUBLISH(node, "PLANT_TRUTH", hil_plant_truth_t, &m), 0);
        m.omega0_B[0] = m.omega0_I[0] = 0.2;
        m.seq = i + 7;
        uint8_t b[2048];
        int len = hil_plant_truth_t_encode(b, 0, sizeof b, &m);
        ck_assert_int_gt(len, 0);
        hil_msg_put_identity(b, 0x5151, foreign_sender); /* another run's */
        ck_assert_int_eq(hil_node_publish_raw(node, "PLANT_TRUTH", b, (unsigned)len), 0);
        drain(node, 10);
    }
    drain(node, 1500); /* its next heartbeat */
    kill(pid, SIGTERM);
    int rc = tp_wait(pid, 10000000, NULL);
    ck_assert_int_eq(rc, 0);
    ck_assert_int_gt(w.n_valid, n / 2);
    ck_assert_msg(w.max_rate < 0.01, "GYRO moved: %g rad/s", w.max_rate);
    ck_assert_msg(w.foreign >= n * 9 / 10 && w.foreign <= n, "foreign_run %lld of %d", (long long)w.foreign, n);
    hil_node_destroy(node);
    g_free(u);
    g_free(url);
    tp_dir_remove(dir);
}
END_TEST

/* ---- hil-launch ------------------------------------------------------------------ */

static char *manifest_get(const char *run_dir, const char *group, const char *key)
{
    char *path = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    ck_assert_msg(g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL), "%s", path);
    char *v = g_key_file_get_string(kf, group, key, NULL);
    g_key_file_free(kf);
    g_free(path);
    return v ? v : g_strdup("");
}

static int launch_set(const char *dir, const char *tag, const char *const *extra)
{
    return tp_wait(tp_spawn_in_root(dir, tag, "hil-launch", extra), 60000000, NULL);
}

/* The plant-side set (lockstep, 3 s) with a second hil-jog publishing
 * JOINT_CMD in real time beside the set's own. hil-joints closes JOINT_CMD
 * at the second sender's first message, goes safe, exits 10; hil-launch
 * stops the set with exit 10 and the manifest names the sender (id, name,
 * pid and the set's process). Every message in the log carries the
 * manifest's run id, and each sender's high half is its process's name. */
START_TEST(second_joint_cmd_publisher_stops_the_set)
{
    char *dir = tp_dir_new("hil-test-identity");
    char *set_text = NULL;
    ck_assert(g_file_get_contents("config/sets/plant-side.ini", &set_text, NULL, NULL));
    char *text = g_strdup_printf("%s\n[process intruder]\nexec = hil-jog\n"
                                 "args = --clock=realtime --lcm-url={lcm_url} --robot=config/robot/table1.ini "
                                 "--config=config/jog/step.ini\nafter = hil-plant, hil-joints\nready = started\n"
                                 "silence = 0\n",
                                 set_text);
    char *set = g_build_filename(dir, "intruder.ini", NULL);
    ck_assert(g_file_set_contents(set, text, -1, NULL));
    char *rd = g_build_filename(dir, "run", NULL);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *url = tp_url(2);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    const char *args[] = {set, rd_arg, u, "--probe=0", "--duration=3", "--run-id=00c0ffee0000beef", NULL};
    int rc = launch_set(dir, "launch", args);
    char *out = tp_read(dir, "launch", "out");
    ck_assert_msg(rc == HIL_EXIT_SECOND_PUBLISHER && rc == launch_exit_status(LAUNCH_END_SECOND_PUBLISHER),
                  "exit %d\n%s", rc, out);
    char *reason = manifest_get(rd, "run", "exit_reason");
    char *detail = manifest_get(rd, "run", "exit_detail");
    ck_assert_str_eq(reason, "second-publisher");
    ck_assert_msg(strstr(detail, "second publisher on JOINT_CMD: sender 0x") && strstr(detail, "(hil-jog pid ") &&
                      strstr(detail, "seen by hil-joints") && strstr(detail, "is [process intruder]") &&
                      strstr(detail, "is [process hil-jog]"),
                  "%s", detail);
    char *jlog = g_build_filename(rd, "logs", "hil-joints.log", NULL);
    char *jt = NULL;
    ck_assert(g_file_get_contents(jlog, &jt, NULL, NULL));
    ck_assert_msg(strstr(jt, "JOINT_CMD closed, going safe") && strstr(jt, "safe, exiting 10"), "%s", jt);

    /* the run id: the manifest's, in every message of the log */
    char *hex = manifest_get(rd, "run", "run_id");
    int64_t run = 0;
    ck_assert_int_eq(hil_run_id_parse(hex, &run), 0);
    ck_assert_str_eq(hex, "00c0ffee0000beef"); /* as given (a multi-host set's hosts all are) */
    char *log_path = g_build_filename(rd, "run.lcmlog", NULL);
    hil_log_t *log = hil_log_open(log_path, NULL);
    ck_assert_ptr_nonnull(log);
    hil_log_event_t ev;
    int msgs = 0, hbs = 0;
    while (hil_log_next(log, &ev) == HIL_LOG_EVENT) {
        hil_msg_peek_t pk;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) != 0)
            continue;
        ck_assert_msg(pk.run_id == run, "%s: run %llx", ev.channel, (unsigned long long)pk.run_id);
        ck_assert(pk.sender != 0);
        for (int b = 0; b < HIL_MSG_MAC_BYTES; b++)
            ck_assert_int_eq(pk.mac[b], 0); /* authentication off */
        msgs++;
        if (strcmp(ev.channel, "HEARTBEAT") == 0) {
            hil_heartbeat_t hb;
            ck_assert_int_eq(hil_msg_decode(HIL_MSG(hil_heartbeat_t), ev.data, ev.datalen, &hb), 0);
            ck_assert_int_eq((uint64_t)pk.sender >> 32, (uint64_t)hil_node_sender_make(hb.name, 1) >> 32);
            HIL_MSG(hil_heartbeat_t)->decode_cleanup(&hb);
            hbs++;
        }
    }
    ck_assert_int_gt(msgs, 10);
    ck_assert_int_gt(hbs, 0);
    hil_log_close(log);

    /* a malformed run id: nothing starts */
    const char *bad[] = {set, "--probe=0", "--dry-run", "--run-id=12345", NULL};
    ck_assert_int_eq(launch_set(dir, "badid", bad), 2);
    const char *none[] = {set, "--probe=0", "--dry-run", "--run-id=none", NULL};
    ck_assert_int_eq(launch_set(dir, "noneid", none), 0);
    g_setenv("HIL_RUN_ID", "not-hex", TRUE);
    const char *jargs[] = {"--clock=realtime", u, NULL};
    int jrc = tp_wait(tp_spawn(dir, "badenv", "hil-joints", jargs), 10000000, NULL);
    g_unsetenv("HIL_RUN_ID");
    ck_assert_int_eq(jrc, 2);
    char *je = tp_read(dir, "badenv", "err");
    ck_assert_msg(strstr(je, "HIL_RUN_ID") != NULL, "%s", je);

    g_free(je);
    g_free(log_path);
    g_free(hex);
    g_free(jt);
    g_free(jlog);
    g_free(detail);
    g_free(reason);
    g_free(out);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
    g_free(text);
    g_free(set_text);
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("identity");
    TCase *pure = tcase_create("seqtrack");
    tcase_add_test(pure, streams_are_independent);
    tcase_add_test(pure, forged_far_ahead_silences_nobody);
    tcase_add_test(pure, sender_flood_never_silences);
    tcase_add_test(pure, sender_zero_keeps_the_old_rule);
    tcase_add_test(pure, set_rates_bound_each_source);
    tcase_add_test(pure, handover_follows_the_period);
    suite_add_tcase(s, pure);
    TCase *bus = tcase_create("bus");
    tcase_set_timeout(bus, 60);
    tcase_add_test(bus, forged_seq_on_the_bus);
    tcase_add_test(bus, forged_pose_of_a_second_sender_is_rejected);
    tcase_add_test(bus, restarted_producer_takes_over);
    tcase_add_test(bus, slow_channel_keeps_its_owner);
    tcase_add_test(bus, foreign_run_is_rejected_in_real_time);
    tcase_add_test(bus, second_joint_cmd_publisher_stops_the_set);
    suite_add_tcase(s, bus);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
