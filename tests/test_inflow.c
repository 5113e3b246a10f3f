/* Floods (issue 20 item 3; common/hil_inflow.h, docs/OPERATIONS.md
 * "Floods"): the rate check holds every source to its allowance whatever it
 * sends and never drops a source within it, however another floods; the
 * channel queue drops the oldest first and counts every drop; the source
 * table stays bounded; and a node whose channel has a declared rate, under a
 * 1000-fold CAMERA_POSE flood from a sender of its own, still hands its
 * handler every one of the camera's messages and no more of the flood than
 * its allowance, and reports the flood by reason and source, where a node
 * without one (main before the fix) hands the handler the whole flood. */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_inflow.h"
#include "common/hil_node.h"
#include "hil/hil_camera_pose_t.h"
#include "report/report.h"
#include "tools/flood.h"
#include "tests/testrand.h"

static double urand(double lo, double hi) { return lo + (hi - lo) * 0.5 * (rnd() + 1.0); }

/* Most a source may get through in T seconds at rate r (the rule). */
static double allowance(double r, double T) { return hil_inflow_burst(r) + HIL_INFLOW_RATE_TOL * r * T + 1.0; }

/* Two sources on one channel over many seeded draws: the genuine one at its
 * declared rate with jitter of up to half a period loses nothing; the other
 * at k times the rate (k from 0.05 to 2000) never gets more than the rule's
 * allowance, and everything beyond it is counted. */
START_TEST(rate_check_bounds_each_source)
{
    rng_seed(20031);
    for (int draw = 0; draw < 300; draw++) {
        double r = urand(0.5, 300.0), T = urand(1.0, 20.0), k = exp(urand(log(0.05), log(2000.0)));
        hil_inflow_t f;
        ck_assert_int_eq(hil_inflow_init(&f, r), 0);
        const uint64_t genuine = 0x1234, other = 0xbeef;
        double tg = urand(0.0, 1.0 / r), to = urand(0.0, 1.0 / (k * r));
        int64_t sent_g = 0, sent_o = 0, got_g = 0, got_o = 0;
        while (tg < T || to < T) {
            if (tg <= to) {
                got_g += hil_inflow_admit(&f, genuine, (int64_t)llround(tg * 1e6));
                sent_g++;
                tg += (1.0 + 0.5 * rnd()) / r; /* late or early by up to half a period */
            } else {
                got_o += hil_inflow_admit(&f, other, (int64_t)llround(to * 1e6));
                sent_o++;
                to += 1.0 / (k * r);
            }
        }
        ck_assert_msg(got_g == sent_g, "draw %d: r %.3g Hz: the genuine source lost %lld of %lld", draw, r,
                      (long long)(sent_g - got_g), (long long)sent_g);
        ck_assert_msg(got_o <= allowance(r, T), "draw %d: r %.3g k %.3g T %.3g: %lld admitted, allowance %.1f", draw, r,
                      k, T, (long long)got_o, allowance(r, T));
        if (k <= 0.5 * HIL_INFLOW_RATE_TOL)
            ck_assert_int_eq(got_o, sent_o); /* within the allowance: nothing dropped */
        const hil_inflow_source_t *so = hil_inflow_source(&f, other);
        ck_assert_int_eq(so->accepted, got_o);
        ck_assert_int_eq(so->rate_drops, sent_o - got_o);
        ck_assert_int_eq(hil_inflow_drops(&f), sent_o - got_o);
    }
}
END_TEST

/* A source that floods is dropped until it keeps within its allowance for
 * a burst's worth of time, then heard again at its rate: never later than
 * burst / ((TOL - 1) x rate), about 1 s, after it calmed down (plus two
 * periods). */
START_TEST(flooding_source_recovers)
{
    rng_seed(901);
    for (int draw = 0; draw < 200; draw++) {
        double r = urand(0.5, 200.0), k = urand(3.0, 2000.0), Tf = urand(0.5, 5.0);
        hil_inflow_t f;
        ck_assert_int_eq(hil_inflow_init(&f, r), 0);
        double t = 0.0;
        int64_t during = 0;
        for (; t < Tf; t += 1.0 / (k * r))
            during += hil_inflow_admit(&f, 7, (int64_t)llround(t * 1e6));
        /* until the bucket is empty (burst / ((k - TOL) r) s), then nothing */
        ck_assert_int_le(during, (int64_t)(f.burst * k / (k - HIL_INFLOW_RATE_TOL)) + 1);
        double first = -1.0;
        int64_t after = 0, sent = 0;
        for (double u = t + 1.0 / r; u < t + 20.0; u += 1.0 / r) { /* calm: at the declared rate */
            int ok = hil_inflow_admit(&f, 7, (int64_t)llround(u * 1e6));
            sent++;
            after += ok;
            if (ok && first < 0.0)
                first = u - t;
        }
        /* at its rate the bucket gains (TOL - 1) x r per second */
        double bound = f.burst / ((HIL_INFLOW_RATE_TOL - 1.0) * r) + 2.0 / r + 1e-6;
        ck_assert_msg(first >= 0.0 && first <= bound, "draw %d: r %.3g: heard again after %.3f s, bound %.3f", draw, r,
                      first, bound);
        ck_assert_int_ge(after, sent - (int64_t)ceil(bound * r) - 1);
    }
}
END_TEST

/* The queue: more than the bound for one channel drops its oldest first,
 * each counted against the dropped message's source; another channel's
 * messages in the same queue are untouched; arrival order is kept. */
START_TEST(queue_drops_oldest_first)
{
    rng_seed(77);
    for (int draw = 0; draw < 100; draw++) {
        hil_inflow_t fa, fb;
        ck_assert_int_eq(hil_inflow_init(&fa, urand(0.5, 50.0)), 0);
        ck_assert_int_eq(hil_inflow_init(&fb, 1000.0), 0);
        int ka = 0, kb = 0; /* keys: their addresses */
        hil_inq_t *q = hil_inq_new();
        int n = fa.burst + (int)urand(1.0, 200.0), nb = (int)urand(0.0, 20.0), dropped = 0;
        for (int i = 0; i < n; i++) {
            uint64_t src = (uint64_t)(i % 3);
            hil_inflow_admit(&fa, src, 0);
            dropped += hil_inq_push(q, &ka, &fa, src, "A", &i, sizeof i, i);
            if (i < nb)
                ck_assert_int_eq(hil_inq_push(q, &kb, &fb, 9, "B", &i, sizeof i, i), 0);
        }
        ck_assert_int_eq(dropped, n - fa.burst);
        int64_t qd = 0;
        for (int s = 0; s < 3; s++)
            qd += hil_inflow_source(&fa, (uint64_t)s)->queue_drops;
        ck_assert_int_eq(qd, n - fa.burst);
        ck_assert_int_eq(hil_inq_length(q), fa.burst + nb);
        int next_a = n - fa.burst, next_b = 0;
        hil_inq_item_t *it;
        while ((it = hil_inq_pop(q)) != NULL) {
            int v;
            memcpy(&v, it->data, sizeof v);
            if (it->key == &ka)
                ck_assert_int_eq(v, next_a++); /* the newest burst, in order */
            else
                ck_assert_int_eq(v, next_b++);
            hil_inq_item_free(it);
        }
        ck_assert_int_eq(next_a, n);
        ck_assert_int_eq(next_b, nb);
        hil_inq_free(q);
    }
}
END_TEST

/* Invented identities share one account beyond HIL_INFLOW_SOURCES: a
 * spray of them gets no more than one source's allowance in all. */
START_TEST(sources_bounded)
{
    rng_seed(5);
    hil_inflow_t f;
    ck_assert_int_eq(hil_inflow_init(&f, 4.0), 0);
    for (int s = 0; s < HIL_INFLOW_SOURCES; s++)
        hil_inflow_admit(&f, (uint64_t)s, 0);
    int64_t got = 0;
    for (int i = 0; i < 10000; i++) {
        uint64_t id = rng_state; /* a fresh random identity each time */
        rnd();
        got += hil_inflow_admit(&f, id + HIL_INFLOW_SOURCES, (int64_t)i * 100); /* 10 kHz for 1 s */
    }
    ck_assert_int_eq(f.n_sources, HIL_INFLOW_SOURCES);
    ck_assert(got <= allowance(4.0, 1.0));
    ck_assert_int_eq(hil_inflow_source(&f, HIL_INFLOW_OTHER)->rate_drops, 10000 - got);
    ck_assert_int_eq(hil_inflow_init(&f, 0.0), -1);
    ck_assert_int_eq(hil_inflow_init(&f, NAN), -1);
}
END_TEST

/* ---- a node under a 1000-fold flood --------------------------------------------- */

static int64_t g_now_us;
static int64_t fake_now(void *user)
{
    (void)user;
    return g_now_us;
}

typedef struct got {
    int calls;
    int64_t flood; /* of them, the flood's (frame_seq < 0) */
} got_t;

static hil_reject_t on_pose(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_camera_pose_t *m = msg;
    got_t *g = user;
    g->calls++;
    g->flood += m->frame_seq < 0;
    return HIL_ACCEPT;
}

#define CAM_SENDER INT64_C(0x1111222233334444)
#define FLOOD_SENDER INT64_C(0x5555666677778888)

static void publish_pose(hil_node_t *node, const hil_camera_pose_t *m)
{
    uint8_t buf[4096];
    int n = hil_camera_pose_t_encode(buf, 0, (int)sizeof buf, m);
    ck_assert_int_gt(n, 0);
    ck_assert_int_eq(hil_node_publish_raw(node, "CAMERA_POSE", buf, (unsigned)n), 0);
}

/* T seconds of a 4 Hz camera with a 4000 Hz flood of valid-looking poses
 * (a sender and a sequence of its own) on memq, the clock faked. declare:
 * the node declares CAMERA_POSE at the camera's rate. */
static void node_flood(int declare, double T, got_t *g, hil_node_t **out)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-flood", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    ck_assert_int_eq(hil_node_subscribe(node, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_pose, g), 0);
    if (declare)
        ck_assert_int_eq(hil_node_declare_rate(node, "CAMERA_POSE", 4.0), 0);
    hil_node_set_clock(node, fake_now, NULL);
    const double cam_hz = 4.0, flood_hz = 1000.0 * cam_hz;
    int64_t cam_seq = 0, flood_seq = 0;
    for (int64_t i = 0; i < (int64_t)(T * flood_hz); i++) {
        g_now_us = (int64_t)llround((double)i * 1e6 / flood_hz);
        hil_camera_pose_t m = {.utime = g_now_us, .status = HIL_CAMERA_POSE_T_STATUS_OK, .q_CM = {1, 0, 0, 0}};
        if (i % 1000 == 0) {
            m.seq = cam_seq++;
            m.frame_seq = m.seq;
            m.sender = CAM_SENDER;
        } else {
            m.seq = flood_seq++;
            m.frame_seq = -1;
            m.sender = FLOOD_SENDER;
        }
        publish_pose(node, &m);
        if (i % 100 == 0 || i % 1000 == 999) /* the receiver's dispatch: now and then, as a process's loop */
            ck_assert_int_ge(hil_node_handle(node, 0), 0);
    }
    ck_assert_int_ge(hil_node_handle(node, 0), 0);
    *out = node;
}

START_TEST(node_under_flood)
{
    const double T = 10.0;
    got_t g = {0};
    hil_node_t *node;
    node_flood(1, T, &g, &node);
    int64_t rate = hil_node_rejects(node, HIL_REJECT_RATE), queue = hil_node_rejects(node, HIL_REJECT_QUEUE);
    int64_t other = 0;
    for (int k = 0; k < HIL_REJECT_N; k++)
        other += k == HIL_REJECT_RATE || k == HIL_REJECT_QUEUE ? 0 : hil_node_rejects(node, (hil_reject_t)k);
    /* every camera message reaches the handler: the camera's rate, on the
     * camera's messages */
    ck_assert_int_eq(g.calls - g.flood, (int)(4.0 * T));
    /* the flood gets its first burst, then nothing (it is flooding) */
    ck_assert_msg(g.flood + other <= hil_inflow_burst(4.0), "%lld flood messages delivered, %lld other rejects",
                  (long long)g.flood, (long long)other);
    /* every message is accounted for: delivered, or dropped under a reason */
    ck_assert_int_eq(g.calls + other + rate + queue, (int64_t)(T * 4000.0));
    ck_assert_int_eq(hil_node_inflow_drops(node), rate + queue);
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    hil_node_inflow_print(node, f);
    fclose(f);
    /* one line per source of the flooded channel, by sender: the camera's
     * with nothing dropped, the flooder's with every drop */
    char want[160];
    g_snprintf(want, sizeof want,
               "test-flood: inflow CAMERA_POSE declared 4 Hz burst %d source %016" G_GINT64_MODIFIER
               "x accepted %d rate 0 queue 0\n",
               hil_inflow_burst(4.0), (guint64)CAM_SENDER, (int)(4.0 * T));
    ck_assert_msg(strstr(text, want) != NULL, "%s", text);
    g_snprintf(want, sizeof want, "source %016" G_GINT64_MODIFIER "x", (guint64)FLOOD_SENDER);
    const char *line = strstr(text, want);
    ck_assert_msg(line != NULL, "%s", text);
    while (line > text && line[-1] != '\n')
        line--;
    /* hil-report reads the line back (its floods section): the same counts */
    report_flood_t fl;
    ck_assert_int_eq(report_flood_parse(line, &fl), 0);
    ck_assert_str_eq(fl.process, "test-flood");
    ck_assert_str_eq(fl.channel, "CAMERA_POSE");
    ck_assert(fl.declared_hz == 4.0);
    ck_assert_int_eq(fl.rate, rate);
    ck_assert_int_eq(fl.queue, queue);
    ck_assert_int_eq(fl.accepted, g.flood + other);
    ck_assert_int_eq(report_flood_parse("hil-x: inflow CAMERA_POSE declared 4 Hz", &fl), -1);
    free(text);
    hil_node_destroy(node);

    /* without a declared rate (main before the fix), the handler gets the
     * whole flood: 1000 times the camera's messages */
    got_t g0 = {0};
    node_flood(0, 1.0, &g0, &node);
    ck_assert_int_gt(g0.flood, 100 * 4);
    ck_assert_int_eq(hil_node_inflow_drops(node), 0);
    hil_node_destroy(node);
}
END_TEST

/* hil-flood stays on this host: ttl=0 or none, memq; never ttl above 0. */
START_TEST(flooder_loopback_only)
{
    ck_assert(flood_url_is_local("udpm://239.255.76.67:7667?ttl=0"));
    ck_assert(flood_url_is_local("udpm://239.255.76.67:7667"));
    ck_assert(flood_url_is_local("udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=0"));
    ck_assert(flood_url_is_local("memq://"));
    ck_assert(!flood_url_is_local("udpm://239.255.76.67:7667?ttl=1"));
    ck_assert(!flood_url_is_local("udpm://239.255.76.67:7667?ttl=01"));
    ck_assert(!flood_url_is_local("tcpq://localhost:7700"));
}
END_TEST

static Suite *inflow_suite(void)
{
    Suite *s = suite_create("inflow");
    TCase *tc = tcase_create("rule");
    tcase_add_test(tc, rate_check_bounds_each_source);
    tcase_add_test(tc, flooding_source_recovers);
    tcase_add_test(tc, queue_drops_oldest_first);
    tcase_add_test(tc, sources_bounded);
    tcase_add_test(tc, node_under_flood);
    tcase_add_test(tc, flooder_loopback_only);
    tcase_set_timeout(tc, 30);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(inflow_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
