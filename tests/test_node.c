/* The node library (common/hil_node.h) on a real bus: bad messages of every
 * kind are counted under their reason and never reach the handler; the
 * heartbeat carries the counters; signals and EINTR; create failure.
 * Runs on memq:// (synchronous, in-process) and on the test UDP URL. */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_fence.h"
#include "common/hil_math.h"
#include "common/hil_node.h"
#include "common/hil_time.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "tests/testrand.h"

/* A port of its own, so that no other test's traffic mixes in. */
#define UDP_URL "udpm://239.255.76.68:7681?ttl=0"

typedef struct seen {
    int calls;
    int64_t last_seq;
    int32_t last_tags;
} seen_t;

static hil_reject_t on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    seen_t *s = user;
    if (!hil_finite_n(m->theta_dot_d, 6))
        return HIL_REJECT_NONFINITE;
    s->calls++;
    s->last_seq = m->seq;
    return HIL_ACCEPT;
}

static hil_reject_t on_pose(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_camera_pose_t *m = msg;
    seen_t *s = user;
    s->calls++;
    s->last_seq = m->seq;
    s->last_tags = m->n_tags;
    return HIL_ACCEPT;
}

typedef struct hb_rec {
    int n;
    hil_heartbeat_t last;
} hb_rec_t;

static void on_hb_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hb_rec_t *r = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (r->n)
        hil_heartbeat_t_decode_cleanup(&r->last);
    r->last = hb;
    r->n++;
}

static void publish_raw(lcm_t *lcm, const char *ch, const void *buf, int n)
{
    ck_assert_int_eq(lcm_publish(lcm, ch, buf, (unsigned)n), 0);
}

static uint8_t *encode_cmd(const hil_joint_cmd_t *m, int *n)
{
    *n = hil_joint_cmd_t_encoded_size(m);
    uint8_t *buf = g_malloc((gsize)*n + 4);
    ck_assert_int_eq(hil_joint_cmd_t_encode(buf, 0, *n, m), *n);
    return buf;
}

/* Handle until the node has seen `want` messages in total or 2 s pass
 * (UDP is asynchronous; memq is not). */
static void handle_until(hil_node_t *node, int64_t want)
{
    int64_t end = hil_mono_us() + 2000000;
    for (;;) {
        int64_t total = hil_node_msgs_in(node);
        for (int r = 0; r < HIL_REJECT_N; r++)
            total += hil_node_rejects(node, (hil_reject_t)r);
        if (total >= want || hil_mono_us() > end)
            return;
        ck_assert_int_ge(hil_node_handle(node, 20), 0);
    }
}

static void run_rejects(const char *url)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-node", url, &err);
    ck_assert_msg(node != NULL, "%s", err ? err->message : "?");
    /* on memq the publisher must share the instance; on UDP a second
     * instance is a second process's view of the bus */
    lcm_t *pub = strncmp(url, "memq", 4) == 0 ? hil_node_lcm(node) : lcm_create(url);
    ck_assert_ptr_nonnull(pub);

    seen_t cmd = {0}, pose = {0};
    ck_assert_int_eq(hil_node_subscribe(node, "CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &cmd), 0);
    ck_assert_int_eq(hil_node_subscribe(node, "POSE", HIL_MSG(hil_camera_pose_t), on_pose, &pose), 0);
    hb_rec_t hb = {0};
    lcm_subscription_t *hsub = lcm_subscribe(hil_node_lcm(node), "HEARTBEAT", on_hb_raw, &hb);
    ck_assert_ptr_nonnull(hsub);

    hil_joint_cmd_t m = {.utime = 1000, .seq = 5, .theta_dot_d = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}};
    int n, expect = 0;
    uint8_t *good = encode_cmd(&m, &n);

    publish_raw(pub, "CMD", good, n); /* accepted: seq 5 */
    expect++;
    handle_until(node, expect);
    ck_assert_int_eq(cmd.calls, 1);

    /* malformed: shorter than a fingerprint, and garbage with the right one */
    publish_raw(pub, "CMD", "abc", 3);
    uint8_t garbage[9];
    memcpy(garbage, good, 8);
    garbage[8] = 0x42;
    publish_raw(pub, "CMD", garbage, sizeof garbage);
    /* truncated by one byte, and one trailing byte too many */
    publish_raw(pub, "CMD", good, n - 1);
    good[n] = 0;
    publish_raw(pub, "CMD", good, n + 1);
    expect += 4;
    handle_until(node, expect);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_DECODE), 4);

    /* wrong type on the channel */
    hil_gyro_t g = {.utime = 1, .seq = 99};
    int gn = hil_gyro_t_encoded_size(&g);
    uint8_t *gbuf = g_malloc((gsize)gn);
    hil_gyro_t_encode(gbuf, 0, gn, &g);
    publish_raw(pub, "CMD", gbuf, gn);
    g_free(gbuf);
    expect++;
    handle_until(node, expect);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_FINGERPRINT), 1);

    /* duplicate (seq 5 again), reordered (seq 3) */
    publish_raw(pub, "CMD", good, n);
    m.seq = 3;
    g_free(good);
    good = encode_cmd(&m, &n);
    publish_raw(pub, "CMD", good, n);
    expect += 2;
    handle_until(node, expect);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_DUPLICATE), 1);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_REORDER), 1);

    /* handler's own validation: NaN; it does not advance the sequence */
    m.seq = 6;
    m.theta_dot_d[2] = NAN;
    g_free(good);
    good = encode_cmd(&m, &n);
    publish_raw(pub, "CMD", good, n);
    expect++;
    handle_until(node, expect);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_NONFINITE), 1);
    ck_assert_int_eq(cmd.calls, 1);

    /* seq 6 valid now, then a producer restart at seq 0 */
    m.theta_dot_d[2] = 0.0;
    g_free(good);
    good = encode_cmd(&m, &n);
    publish_raw(pub, "CMD", good, n);
    m.seq = 0;
    g_free(good);
    good = encode_cmd(&m, &n);
    publish_raw(pub, "CMD", good, n);
    expect += 2;
    handle_until(node, expect);
    ck_assert_int_eq(cmd.calls, 3);
    ck_assert_int_eq(cmd.last_seq, 0);
    g_free(good);

    /* variable-length type: a good one, then a count beyond the buffer */
    int32_t tags[2] = {1, 2};
    hil_camera_pose_t p = {.utime = 5, .seq = 1, .n_tags = 2, .tag_ids = tags};
    int pn = hil_camera_pose_t_encoded_size(&p);
    uint8_t *pbuf = g_malloc((gsize)pn);
    hil_camera_pose_t_encode(pbuf, 0, pn, &p);
    publish_raw(pub, "POSE", pbuf, pn);
    pbuf[16 + 7] = 2; /* seq 2 */
    pbuf[82] = 0x40;  /* n_tags 0x0040 (after the 72-byte header, frame_seq, status): 64 tags, 8 present */
    publish_raw(pub, "POSE", pbuf, pn);
    g_free(pbuf);
    expect += 2;
    handle_until(node, expect);
    ck_assert_int_eq(pose.calls, 1);
    ck_assert_int_eq(pose.last_tags, 2);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_DECODE), 5);

    ck_assert_int_eq(hil_node_msgs_in(node), 4);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 0);
    hil_node_count_reject(node, HIL_REJECT_STALE);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 1);

    /* the heartbeat carries all of it */
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "CMD stale");
    hil_node_heartbeat(node, 123456, 1000000);
    int64_t end = hil_mono_us() + 2000000;
    while (hb.n < 1 && hil_mono_us() < end)
        hil_node_handle(node, 20);
    ck_assert_int_eq(hb.n, 1);
    ck_assert_str_eq(hb.last.name, "test-node");
    ck_assert_str_eq(hb.last.detail, "CMD stale");
    ck_assert_int_eq(hb.last.state, HIL_HEARTBEAT_T_STATE_SAFE);
    ck_assert_int_eq(hb.last.pid, getpid());
    ck_assert_int_eq(hb.last.utime, 123456);
    ck_assert_int_eq(hb.last.msgs_in, 4);
    ck_assert_int_eq(hb.last.msgs_out, hil_node_msgs_out(node));
    int64_t want[HIL_REJECT_N] = {[HIL_REJECT_DECODE] = 5,    [HIL_REJECT_FINGERPRINT] = 1, [HIL_REJECT_NONFINITE] = 1,
                                  [HIL_REJECT_DUPLICATE] = 1, [HIL_REJECT_REORDER] = 1,     [HIL_REJECT_STALE] = 1};
    /* the reasons heartbeat_t has room for */
    for (int r = 0; r < HIL_REJECT_N && r < (int)G_N_ELEMENTS(hb.last.rejects); r++)
        ck_assert_msg(hb.last.rejects[r] == want[r], "rejects[%s] = %lld, want %lld", hil_reject_name((hil_reject_t)r),
                      (long long)hb.last.rejects[r], (long long)want[r]);

    /* not again within the period, unless the state changes */
    hil_node_heartbeat(node, 123456 + 500000, 1000000);
    hil_node_handle(node, 100);
    ck_assert_int_eq(hb.n, 1);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    hil_node_heartbeat(node, 123456 + 600000, 1000000);
    end = hil_mono_us() + 2000000;
    while (hb.n < 2 && hil_mono_us() < end)
        hil_node_handle(node, 20);
    ck_assert_int_eq(hb.n, 2);
    ck_assert_int_eq(hb.last.seq, 1);
    ck_assert_int_eq(hb.last.state, HIL_HEARTBEAT_T_STATE_RUNNING);

    hil_heartbeat_t_decode_cleanup(&hb.last);
    lcm_unsubscribe(hil_node_lcm(node), hsub);
    if (pub != hil_node_lcm(node))
        lcm_destroy(pub);
    hil_node_destroy(node);
}

START_TEST(rejects_memq) { run_rejects("memq://"); }
END_TEST

START_TEST(rejects_udp) { run_rejects(UDP_URL); }
END_TEST

START_TEST(publish_typed)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-pub", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    seen_t cmd = {0};
    hil_node_subscribe(node, "CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &cmd);
    hil_joint_cmd_t m = {.utime = 1, .seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(node, "CMD", hil_joint_cmd_t, &m), 0);
    m.seq = 2;
    ck_assert_int_eq(HIL_PUBLISH(node, "CMD", hil_joint_cmd_t, &m), 0);
    ck_assert_int_eq(hil_node_msgs_out(node), 2);
    ck_assert_int_eq(hil_node_handle(node, 0), 2);
    ck_assert_int_eq(cmd.calls, 2);
    ck_assert_int_eq(hil_node_handle(node, 0), 0);
    /* unsubscribed: nothing delivered; the node still hears its own message
     * (it listens to what it publishes, for other publishers) */
    ck_assert_int_eq(hil_node_unsubscribe(node, "CMD"), 1);
    m.seq = 3;
    HIL_PUBLISH(node, "CMD", hil_joint_cmd_t, &m);
    ck_assert_int_eq(hil_node_handle(node, 0), 1);
    ck_assert_int_eq(cmd.calls, 2);
    ck_assert_int_eq(hil_node_foreign_msgs(node), 0);
    hil_node_destroy(node);
}
END_TEST

START_TEST(create_fails_cleanly)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-bad", "nosuchprovider://x", &err);
    ck_assert_ptr_null(node);
    ck_assert_ptr_nonnull(err);
    ck_assert_ptr_nonnull(strstr(err->message, "nosuchprovider://x"));
    g_error_free(err);
}
END_TEST

/* ---- signals --------------------------------------------------------------- */

static pthread_t main_thread;
static void on_usr1(int sig) { (void)sig; }

static void *kick(void *arg)
{
    int sig = *(int *)arg;
    struct timespec ts = {0, 50 * 1000 * 1000};
    nanosleep(&ts, NULL);
    pthread_kill(main_thread, sig);
    return NULL;
}

/* Another signal interrupts LCM's wait (EINTR): not an error, the wait goes on. */
START_TEST(eintr_goes_round_again)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-eintr", UDP_URL, &err);
    ck_assert_ptr_nonnull(node);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_usr1; /* no SA_RESTART */
    sigaction(SIGUSR1, &sa, NULL);
    main_thread = pthread_self();
    int sig = SIGUSR1;
    pthread_t th;
    pthread_create(&th, NULL, kick, &sig);
    int64_t t0 = hil_mono_us();
    ck_assert_int_eq(hil_node_handle(node, 300), 0);
    int64_t dt = hil_mono_us() - t0;
    pthread_join(th, NULL);
    ck_assert_msg(dt >= 280000, "returned after %lld us", (long long)dt);
    ck_assert(!hil_node_should_stop(node));
    hil_node_destroy(node);
}
END_TEST

/* SIGTERM ends a long wait at once and sets the stop flag. */
START_TEST(sigterm_stops_wait)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-term", UDP_URL, &err);
    ck_assert_ptr_nonnull(node);
    main_thread = pthread_self();
    int sig = SIGTERM;
    pthread_t th;
    pthread_create(&th, NULL, kick, &sig);
    int64_t t0 = hil_mono_us();
    ck_assert_int_eq(hil_node_handle(node, 3000), 0);
    int64_t dt = hil_mono_us() - t0;
    pthread_join(th, NULL);
    ck_assert_msg(dt < 1000000, "returned after %lld us", (long long)dt);
    ck_assert(hil_node_should_stop(node));
    hil_node_destroy(node);
}
END_TEST

/* A signal to the process (not a thread) is not taken by LCM's receive
 * thread: the main thread's wait ends promptly. */
START_TEST(sigterm_to_process)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-term2", UDP_URL, &err);
    ck_assert_ptr_nonnull(node);
    int64_t t0 = hil_mono_us();
    pid_t pid = getpid();
    pid_t child = fork();
    if (child == 0) {
        usleep(50000);
        kill(pid, SIGTERM);
        _exit(0);
    }
    while (!hil_node_should_stop(node) && hil_mono_us() - t0 < 3000000)
        hil_node_handle(node, 3000);
    int64_t dt = hil_mono_us() - t0;
    ck_assert(hil_node_should_stop(node));
    ck_assert_msg(dt < 1000000, "stopped after %lld us", (long long)dt);
    hil_node_destroy(node);
}
END_TEST

/* ---- the lockstep fence (docs/LOCKSTEP.md, "Fence") ---------------------- */

static hil_reject_t on_cmd_log(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    g_array_append_val((GArray *)user, ((const hil_joint_cmd_t *)msg)->seq);
    return HIL_ACCEPT;
}

static void on_raw_count(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)rbuf;
    (void)channel;
    (*(int *)user)++;
}

static hil_reject_t on_tick_count(const void *msg, int64_t recv_utime, void *user)
{
    (void)msg;
    (void)recv_utime;
    (*(int *)user)++;
    return HIL_ACCEPT;
}

static void drain(hil_node_t *node)
{
    for (int i = 0; i < 10; i++)
        ck_assert_int_ge(hil_node_handle(node, 0), 0);
}

START_TEST(fence_holds_releases_and_drops)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-fence", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    GArray *log = g_array_new(FALSE, FALSE, sizeof(int64_t));
    int raw = 0, ticks = 0;
    ck_assert_int_eq(hil_node_subscribe(node, "FENCE_X", HIL_MSG(hil_joint_cmd_t), on_cmd_log, log), 0);
    ck_assert_int_eq(hil_node_subscribe_raw(node, "FENCE_.*", on_raw_count, &raw), 0);
    ck_assert_int_eq(
        hil_node_subscribe_flags(node, "CLOCK", HIL_MSG(hil_clock_tick_t), HIL_SUB_NO_SEQ_CHECK, on_tick_count, &ticks),
        0);
    hil_node_fence_enable(node);

    for (int64_t q = 1; q <= 3; q++) {
        hil_joint_cmd_t m = {.utime = q, .seq = q};
        ck_assert_int_eq(HIL_PUBLISH(node, "FENCE_X", hil_joint_cmd_t, &m), 0);
    }
    hil_clock_tick_t t = {.utime = 0, .seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(node, "CLOCK", hil_clock_tick_t, &t), 0);
    drain(node);
    ck_assert_int_eq(log->len, 0); /* held back: no fence allows them yet */
    ck_assert_int_eq(raw, 0);
    ck_assert_int_eq(ticks, 1); /* the clock's own channel is never held */

    char x[] = "FENCE_X", other[] = "OTHER";
    char *ch[] = {x};
    int64_t two = 2, three = 3;
    hil_node_fence_allow(node, 1, ch, &two, 1);
    ck_assert_int_eq(log->len, 2); /* released in arrival order */
    ck_assert_int_eq(g_array_index(log, int64_t, 0), 1);
    ck_assert_int_eq(g_array_index(log, int64_t, 1), 2);
    ck_assert_int_eq(raw, 2);
    const char *missing = NULL;
    ck_assert(hil_node_fence_satisfied(node, 1, ch, &two, &missing));
    ck_assert(!hil_node_fence_satisfied(node, 1, ch, &three, &missing));
    ck_assert_str_eq(missing, "FENCE_X");
    char *och[] = {other};
    ck_assert(hil_node_fence_satisfied(node, 1, och, &three, NULL)); /* not subscribed: no wait */

    /* seq 3 is newer than every fence: held one more tick, then dropped */
    hil_node_fence_allow(node, 0, NULL, NULL, 2);
    ck_assert_int_eq(log->len, 2);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 0);
    hil_node_fence_allow(node, 0, NULL, NULL, 3);
    ck_assert_int_eq(log->len, 2);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 2); /* one per subscription */

    /* what the node published, per channel the last seq, sorted by name */
    char **pch;
    int64_t *pseq;
    ck_assert_int_eq(hil_node_fence_take_published(node, &pch, &pseq), 1); /* FENCE_X; CLOCK is exempt */
    hil_joint_cmd_t b7 = {.seq = 7}, a4 = {.seq = 4}, b8 = {.seq = 8};
    ck_assert_int_eq(HIL_PUBLISH(node, "OUT_B", hil_joint_cmd_t, &b7), 0);
    ck_assert_int_eq(HIL_PUBLISH(node, "OUT_A", hil_joint_cmd_t, &a4), 0);
    ck_assert_int_eq(HIL_PUBLISH(node, "OUT_B", hil_joint_cmd_t, &b8), 0);
    ck_assert_int_eq(hil_node_fence_take_published(node, &pch, &pseq), 2);
    ck_assert_str_eq(pch[0], "OUT_A");
    ck_assert_int_eq(pseq[0], 4);
    ck_assert_str_eq(pch[1], "OUT_B");
    ck_assert_int_eq(pseq[1], 8);
    ck_assert_int_eq(hil_node_fence_take_published(node, &pch, &pseq), 0);

    g_array_free(log, TRUE);
    hil_node_destroy(node);
}
END_TEST

/* A participant that is not due may apply ticks later than it hears them
 * (docs/LOCKSTEP.md, "Fence"): a message that arrives when the last tick
 * heard is h must survive until tick h+2 allows it, however far behind the
 * applied ticks are, and a message no fence allows is dropped as stale from
 * tick h+3 on, not before. Over random h and lags. HEARTBEAT is never held. */
START_TEST(fence_counts_from_heard_ticks)
{
    for (uint64_t seed = 1; seed <= 40; seed++) {
        rng_seed(seed);
        GError *err = NULL;
        hil_node_t *node = hil_node_create("test-fence-heard", "memq://", &err);
        ck_assert_ptr_nonnull(node);
        GArray *log = g_array_new(FALSE, FALSE, sizeof(int64_t));
        ck_assert_int_eq(hil_node_subscribe(node, "FENCE_X", HIL_MSG(hil_joint_cmd_t), on_cmd_log, log), 0);
        ck_assert_int_eq(hil_node_subscribe(node, "FENCE_Y", HIL_MSG(hil_joint_cmd_t), on_cmd_log, log), 0);
        int hb = 0;
        ck_assert_int_eq(hil_node_subscribe_raw(node, "HEARTBEAT", on_raw_count, &hb), 0);
        hil_node_fence_enable(node);
        int64_t applied = (int64_t)((rnd() + 1.0) * 5.0);     /* 0 .. 9 */
        int64_t h = applied + (int64_t)((rnd() + 1.0) * 3.0); /* heard ahead by 0 .. 5 */
        for (int64_t k = 1; k <= applied; k++)
            hil_node_fence_allow(node, 0, NULL, NULL, k);
        hil_node_fence_heard(node, h);
        hil_joint_cmd_t x = {.seq = 1}, y = {.seq = 1};
        ck_assert_int_eq(HIL_PUBLISH(node, "FENCE_X", hil_joint_cmd_t, &x), 0); /* allowed by tick h+2 */
        ck_assert_int_eq(HIL_PUBLISH(node, "FENCE_Y", hil_joint_cmd_t, &y), 0); /* never allowed */
        hil_node_heartbeat(node, 0, 0);
        drain(node);
        ck_assert_int_eq(hb, 1); /* status, never held back */
        ck_assert_int_eq(log->len, 0);
        char fx[] = "FENCE_X";
        char *ch[] = {fx};
        int64_t one = 1;
        for (int64_t k = applied + 1; k <= h + 2; k++) {
            int allow = k == h + 2;
            hil_node_fence_allow(node, allow, allow ? ch : NULL, allow ? &one : NULL, k);
            ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 0);
        }
        ck_assert_int_eq(log->len, 1); /* X delivered at h+2, Y still held */
        ck_assert_int_eq(hil_node_held_msgs(node), 1);
        hil_node_fence_allow(node, 0, NULL, NULL, h + 3);
        ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 1);
        ck_assert_int_eq(hil_node_held_msgs(node), 0);
        g_array_free(log, TRUE);
        hil_node_destroy(node);
    }
}
END_TEST

/* A negative array count (hostile or corrupt sender): LCM 1.3.1's decoder
 * then asks malloc for a huge block; it must fail the decode, counted, and
 * the handler must not run. (Under ASan this needs allocator_may_return_null,
 * which tools/run-tests.sh sets, as release malloc returns NULL.) */
START_TEST(negative_count_rejected)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-negative", "memq://", &err);
    ck_assert_ptr_nonnull(node);
    seen_t seen = {0};
    ck_assert_int_eq(hil_node_subscribe(node, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_pose, &seen), 0);
    hil_camera_pose_t m;
    memset(&m, 0, sizeof m);
    m.seq = 1;
    m.q_CM[0] = 1.0;
    int n = hil_camera_pose_t_encoded_size(&m);
    ck_assert_int_gt(n, 0);
    uint8_t *buf = g_malloc((gsize)n);
    ck_assert_int_eq(hil_camera_pose_t_encode(buf, 0, n, &m), n);
    /* n_tags follows the 72-byte header (common/hil_msg.h), frame_seq (8) and
     * status (1): make it -5, big-endian (the encoder refuses to) */
    ck_assert_int_eq(buf[81], 0);
    ck_assert_int_eq(buf[82], 0);
    buf[81] = 0xff;
    buf[82] = 0xfb;
    publish_raw(hil_node_lcm(node), "CAMERA_POSE", buf, n);
    ck_assert_int_ge(hil_node_handle(node, 0), 0);
    ck_assert_int_eq(seen.calls, 0);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_DECODE), 1);
    g_free(buf);
    hil_node_destroy(node);
}
END_TEST

static Suite *node_suite(void)
{
    Suite *s = suite_create("node");
    TCase *tc = tcase_create("rejects");
    tcase_add_test(tc, rejects_memq);
    tcase_add_test(tc, fence_holds_releases_and_drops);
    tcase_add_test(tc, fence_counts_from_heard_ticks);
    tcase_add_test(tc, negative_count_rejected);
    tcase_add_test(tc, rejects_udp);
    tcase_add_test(tc, publish_typed);
    tcase_add_test(tc, create_fails_cleanly);
    tcase_set_timeout(tc, 20);
    suite_add_tcase(s, tc);
    tc = tcase_create("signals");
    tcase_add_test(tc, eintr_goes_round_again);
    tcase_add_test(tc, sigterm_stops_wait);
    tcase_add_test(tc, sigterm_to_process);
    tcase_set_timeout(tc, 20);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(node_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
