/* Lanes (common/hil_node.h, docs/LOCKSTEP.md "Lanes"): with HIL_LCM_LANES=on
 * the busiest channels travel on ports of their own. What must hold: every
 * message still reaches every subscriber exactly once and in order per
 * channel, a lane's port carries its channels and nothing else, the fence
 * survives the loss of cross-lane arrival order, and a lockstep set
 * publishes the same payloads with lanes on as with lanes off. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_fence.h"
#include "common/hil_node.h"
#include "hil/hil_joint_cmd_t.h"
#include "tests/testproc.h"

/* The channels of the lane table and a few of lane 0. */
static const char *const kChannels[] = {
    "CLOCK", "CLOCK_ACK",   "PLANT_TRUTH",  "RIG_STATE", "ROBOT_A_CMD", "ROBOT_A_STATE", "ROBOT_B_CMD", "ROBOT_B_STATE",
    "GYRO",  "JOINT_STATE", "JOINT_TORQUE", "HEARTBEAT", "CAMERA_POSE", "JOINT_CMD",     "LANES_OTHER",
};
#define N_CH ((int)G_N_ELEMENTS(kChannels))

static int ch_index(const char *channel)
{
    for (int c = 0; c < N_CH; c++)
        if (strcmp(kChannels[c], channel) == 0)
            return c;
    return -1;
}

static void lanes_env(const char *v)
{
    if (v)
        g_setenv("HIL_LCM_LANES", v, TRUE);
    else
        g_unsetenv("HIL_LCM_LANES");
}

START_TEST(lanes_env_and_url)
{
    lanes_env(NULL);
    ck_assert_int_eq(hil_node_lanes_env(), 0);
    const char *off[] = {"", "0", "off"}, *on[] = {"1", "on"};
    for (size_t i = 0; i < G_N_ELEMENTS(off); i++) {
        lanes_env(off[i]);
        ck_assert_int_eq(hil_node_lanes_env(), 0);
    }
    for (size_t i = 0; i < G_N_ELEMENTS(on); i++) {
        lanes_env(on[i]);
        ck_assert_int_eq(hil_node_lanes_env(), 1);
    }
    /* a bad value: no node, and the error names the variable */
    lanes_env("yes");
    ck_assert_int_eq(hil_node_lanes_env(), -1);
    GError *err = NULL;
    char *url = tp_url(0);
    ck_assert_ptr_null(hil_node_create("test-lanes", url, &err));
    ck_assert_ptr_nonnull(err);
    ck_assert_ptr_nonnull(strstr(err->message, "HIL_LCM_LANES"));
    ck_assert_int_eq(hil_node_error_exit(err), 2); /* a usage error, not LCM's */
    g_clear_error(&err);
    /* a process says so and exits 2, having run nothing */
    char *dir = tp_dir_new("test-lanes-env");
    char *ua = g_strdup_printf("--lcm-url=%s", url);
    const char *args[] = {ua, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "gyro", "hil-gyro", args), 20000000, NULL), 2);
    char *e = tp_read(dir, "gyro", "err");
    ck_assert_msg(strstr(e, "HIL_LCM_LANES: expected on or off") != NULL, "%s", e);
    g_free(e);
    g_free(ua);
    tp_dir_remove(dir);
    /* lanes beyond port 65535 */
    lanes_env("on");
    ck_assert_ptr_null(hil_node_create("test-lanes", "udpm://239.255.76.69:60000?ttl=0", &err));
    ck_assert_ptr_nonnull(err);
    ck_assert_ptr_nonnull(strstr(err->message, "lanes"));
    ck_assert_int_eq(hil_node_error_exit(err), 2);
    g_clear_error(&err);
    /* memq keeps one lane */
    hil_node_t *m = hil_node_create("test-lanes", "memq://", &err);
    ck_assert_ptr_nonnull(m);
    ck_assert_int_eq(hil_node_lanes_on(m), 0);
    ck_assert_ptr_null(hil_node_lane_url(m, 1));
    hil_node_destroy(m);
    /* udpm: lane i on port + i * stride, options kept */
    hil_node_t *n = hil_node_create("test-lanes", url, &err);
    ck_assert_ptr_nonnull(n);
    ck_assert_int_eq(hil_node_lanes_on(n), 1);
    int port = 0;
    ck_assert_int_eq(sscanf(strrchr(url, ':') + 1, "%d", &port), 1);
    for (int i = 0; i < HIL_NODE_LANES; i++) {
        char *lu = hil_node_lane_url(n, i);
        char *want = g_strdup_printf("udpm://239.255.76.69:%d?ttl=0", port + i * HIL_NODE_LANE_STRIDE);
        ck_assert_str_eq(lu, want);
        g_free(want);
        g_free(lu);
    }
    ck_assert_ptr_null(hil_node_lane_url(n, HIL_NODE_LANES));
    /* the table: the protocol and the fast channels leave lane 0 */
    ck_assert_int_eq(hil_node_lane_of("CLOCK"), 1);
    ck_assert_int_eq(hil_node_lane_of("CLOCK_ACK"), 2);
    ck_assert_int_eq(hil_node_lane_of("HEARTBEAT"), 0);
    ck_assert_int_eq(hil_node_lane_of("CONTROLLER_STATUS"), 0);
    int fds[HIL_NODE_LANES];
    ck_assert_int_eq(hil_node_fds(n, fds, HIL_NODE_LANES), 1); /* lane 0 only, so far */
    hil_node_destroy(n);
    g_free(url);
    lanes_env(NULL);
}
END_TEST

/* ---- every message, once, in order; a lane's port carries its own -------------- */

typedef struct got {
    GArray *seq[N_CH]; /* per channel, the payload's seq in arrival order */
    int foreign;       /* channels not of this test */
} got_t;

static void got_init(got_t *g)
{
    memset(g, 0, sizeof *g);
    for (int c = 0; c < N_CH; c++)
        g->seq[c] = g_array_new(FALSE, FALSE, sizeof(int32_t));
}

static void got_free(got_t *g)
{
    for (int c = 0; c < N_CH; c++)
        g_array_free(g->seq[c], TRUE);
}

static void on_msg(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    got_t *g = user;
    if (strcmp(channel, "LCM_SELF_TEST") == 0) /* each receiving lane's, at its setup */
        return;
    int c = ch_index(channel);
    if (c < 0 || rbuf->data_size != 8) {
        g->foreign++;
        return;
    }
    int32_t q;
    memcpy(&q, (const char *)rbuf->data + 4, sizeof q);
    g_array_append_val(g->seq[c], q);
}

static uint64_t xs(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

START_TEST(lanes_carry_every_message)
{
    char *url = tp_url(1);
    for (uint64_t seed = 1; seed <= 6; seed++) {
        lanes_env("on");
        GError *err = NULL;
        hil_node_t *pub = hil_node_create("test-lanes-pub", url, &err);
        hil_node_t *all = hil_node_create("test-lanes-all", url, &err);
        hil_node_t *one = hil_node_create("test-lanes-one", url, &err);
        ck_assert_ptr_nonnull(pub);
        ck_assert_ptr_nonnull(all);
        ck_assert_ptr_nonnull(one);
        got_t g_all, g_one, g_lane[HIL_NODE_LANES];
        got_init(&g_all);
        got_init(&g_one);
        ck_assert_int_eq(hil_node_subscribe_raw(all, ".*", on_msg, &g_all), 0);
        /* a pattern matching channels of lanes 3 and 6 only */
        ck_assert_int_eq(hil_node_subscribe_raw(one, "PLANT_TRUTH|GYRO", on_msg, &g_one), 0);
        int fds[HIL_NODE_LANES];
        ck_assert_int_eq(hil_node_fds(all, fds, HIL_NODE_LANES), HIL_NODE_LANES);
        ck_assert_int_eq(hil_node_fds(one, fds, HIL_NODE_LANES), 3);
        /* sniffers without lanes, one per lane's port */
        lcm_t *sniff[HIL_NODE_LANES];
        for (int i = 0; i < HIL_NODE_LANES; i++) {
            got_init(&g_lane[i]);
            char *lu = hil_node_lane_url(pub, i);
            sniff[i] = lcm_create(lu);
            ck_assert_ptr_nonnull(sniff[i]);
            lcm_subscribe(sniff[i], ".*", on_msg, &g_lane[i]);
            lcm_handle_timeout(sniff[i], 0);
            g_free(lu);
        }
        int32_t sent[N_CH] = {0};
        uint64_t s = seed * 0x9e3779b97f4a7c15ULL;
        int n = 200 + (int)(xs(&s) % 200);
        for (int k = 0; k < n; k++) {
            int c = (int)(xs(&s) % N_CH);
            uint8_t b[8];
            int32_t tag = c;
            memcpy(b, &tag, 4);
            memcpy(b + 4, &sent[c], 4);
            ck_assert_int_eq(hil_node_publish_raw(pub, kChannels[c], b, sizeof b), 0);
            sent[c]++;
            if (k % 16 == 15) /* keep the socket buffers far from full */
                for (int r = 0; r < 3; r++) {
                    hil_node_handle(all, 1);
                    hil_node_handle(one, 0);
                    for (int i = 0; i < HIL_NODE_LANES; i++)
                        while (lcm_handle_timeout(sniff[i], 0) > 0)
                            ;
                }
        }
        int64_t end = tp_mono_us() + 3000000;
        for (;;) {
            hil_node_handle(all, 5);
            hil_node_handle(one, 0);
            for (int i = 0; i < HIL_NODE_LANES; i++)
                while (lcm_handle_timeout(sniff[i], 0) > 0)
                    ;
            int done = 1;
            for (int c = 0; c < N_CH; c++)
                done &= (int32_t)g_all.seq[c]->len >= sent[c];
            if (done || tp_mono_us() > end)
                break;
        }
        g_usleep(50000); /* anything extra would show now */
        hil_node_handle(all, 0);
        hil_node_handle(one, 0);
        for (int i = 0; i < HIL_NODE_LANES; i++)
            while (lcm_handle_timeout(sniff[i], 0) > 0)
                ;
        for (int c = 0; c < N_CH; c++) {
            int lane = hil_node_lane_of(kChannels[c]);
            ck_assert_msg((int32_t)g_all.seq[c]->len == sent[c], "seed %d %s: %d sent, %u received", (int)seed,
                          kChannels[c], sent[c], g_all.seq[c]->len);
            for (guint i = 0; i < g_all.seq[c]->len; i++)
                ck_assert_int_eq(g_array_index(g_all.seq[c], int32_t, i), (int32_t)i);
            int want_one = strcmp(kChannels[c], "PLANT_TRUTH") == 0 || strcmp(kChannels[c], "GYRO") == 0;
            ck_assert_int_eq((int32_t)g_one.seq[c]->len, want_one ? sent[c] : 0);
            for (int i = 0; i < HIL_NODE_LANES; i++)
                ck_assert_msg((int32_t)g_lane[i].seq[c]->len == (i == lane ? sent[c] : 0),
                              "seed %d: %s (lane %d) heard %u times on lane %d's port", (int)seed, kChannels[c], lane,
                              g_lane[i].seq[c]->len, i);
        }
        ck_assert_int_eq(g_all.foreign, 0);
        for (int i = 0; i < HIL_NODE_LANES; i++) {
            lcm_destroy(sniff[i]);
            got_free(&g_lane[i]);
        }
        got_free(&g_all);
        got_free(&g_one);
        hil_node_destroy(one);
        hil_node_destroy(all);
        hil_node_destroy(pub);
    }
    g_free(url);
    lanes_env(NULL);
}
END_TEST

/* ---- the fence without cross-lane order ------------------------------------------ */

static hil_reject_t on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    g_array_append_val((GArray *)user, ((const hil_joint_cmd_t *)msg)->seq);
    return HIL_ACCEPT;
}

static void wait_held(hil_node_t *node, int64_t n)
{
    int64_t end = tp_mono_us() + 2000000;
    while (hil_node_held_msgs(node) < n && tp_mono_us() < end)
        hil_node_handle(node, 5);
    ck_assert_int_eq(hil_node_held_msgs(node), n);
}

/* An output handled before ticks that went out ahead of it (its lane's
 * receive thread ran first): it must wait for the tick that allows it,
 * however many ticks the node hears meanwhile; one that no fence allows is
 * still dropped, once held 2 s of wall time as well. */
START_TEST(lanes_fence_without_cross_lane_order)
{
    lanes_env("on");
    char *url = tp_url(2);
    GError *err = NULL;
    hil_node_t *node = hil_node_create("test-lanes-fence", url, &err);
    ck_assert_ptr_nonnull(node);
    GArray *log = g_array_new(FALSE, FALSE, sizeof(int64_t));
    ck_assert_int_eq(hil_node_subscribe(node, "GYRO", HIL_MSG(hil_joint_cmd_t), on_cmd, log), 0);
    ck_assert_int_eq(hil_node_subscribe(node, "RIG_STATE", HIL_MSG(hil_joint_cmd_t), on_cmd, log), 0);
    hil_node_fence_enable(node);
    hil_node_fence_heard(node, 10);
    hil_joint_cmd_t x = {.seq = 1}, y = {.seq = 1};
    ck_assert_int_eq(HIL_PUBLISH(node, "GYRO", hil_joint_cmd_t, &x), 0);      /* allowed at tick 20 */
    ck_assert_int_eq(HIL_PUBLISH(node, "RIG_STATE", hil_joint_cmd_t, &y), 0); /* never allowed */
    wait_held(node, 2);
    for (int64_t k = 1; k < 20; k++) /* far more ticks than the 2 of a single socket */
        hil_node_fence_allow(node, 0, NULL, NULL, k);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 0);
    ck_assert_int_eq(log->len, 0);
    char gy[] = "GYRO";
    char *ch[] = {gy};
    int64_t one = 1;
    hil_node_fence_allow(node, 1, ch, &one, 20);
    ck_assert_int_eq(log->len, 1);
    ck_assert_int_eq(hil_node_held_msgs(node), 1);
    g_usleep(2100000);
    hil_node_fence_allow(node, 0, NULL, NULL, 21);
    ck_assert_int_eq(hil_node_rejects(node, HIL_REJECT_STALE), 1);
    ck_assert_int_eq(hil_node_held_msgs(node), 0);
    g_array_free(log, TRUE);
    hil_node_destroy(node);
    g_free(url);
    lanes_env(NULL);
}
END_TEST

/* ---- a set: the same payloads with lanes on and off -------------------------------- */

/* SHA-256 per channel of the payloads in a log (the protocol, heartbeats and
 * LCM's self test left out), as "CHANNEL COUNT HASH\n" lines, sorted. */
static char *log_hashes(const char *path, long *n_lane_msgs)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
    ck_assert_msg(log != NULL, "no log %s", path);
    GHashTable *sums = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, (GDestroyNotify)g_checksum_free);
    GHashTable *counts = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    lcm_eventlog_event_t *ev;
    *n_lane_msgs = 0;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        const char *c = ev->channel;
        if (strcmp(c, "HEARTBEAT") && strcmp(c, "CLOCK") && strcmp(c, "CLOCK_ACK") && strcmp(c, "LCM_SELF_TEST")) {
            GChecksum *h = g_hash_table_lookup(sums, c);
            if (!h) {
                h = g_checksum_new(G_CHECKSUM_SHA256);
                g_hash_table_insert(sums, g_strdup(c), h);
            }
            tp_checksum_masked(h, ev->data, (size_t)ev->datalen);
            g_hash_table_insert(counts, g_strdup(c),
                                GINT_TO_POINTER(GPOINTER_TO_INT(g_hash_table_lookup(counts, c)) + 1));
            if (hil_node_lane_of(c) > 0)
                (*n_lane_msgs)++;
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    GList *keys = g_list_sort(g_hash_table_get_keys(sums), (GCompareFunc)strcmp);
    GString *out = g_string_new(NULL);
    for (GList *l = keys; l; l = l->next)
        g_string_append_printf(out, "%s %d %s\n", (const char *)l->data,
                               GPOINTER_TO_INT(g_hash_table_lookup(counts, l->data)),
                               g_checksum_get_string(g_hash_table_lookup(sums, l->data)));
    g_list_free(keys);
    g_hash_table_destroy(sums);
    g_hash_table_destroy(counts);
    return g_string_free(out, FALSE);
}

static char *manifest_lanes(const char *run_dir)
{
    char *path = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    char *v = g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL)
                  ? g_key_file_get_string(kf, "run", "lanes", NULL)
                  : NULL;
    g_key_file_free(kf);
    g_free(path);
    return v ? v : g_strdup("(none)");
}

/* hil-launch SET --lockstep --lanes=MODE; the log's hashes. */
static char *run_set(const char *dir, const char *set, const char *lanes, const char *duration, int port,
                     long *n_lane_msgs)
{
    char *tag = g_strdup_printf("%s-lanes-%s", strrchr(set, '/') + 1, lanes);
    char *rd = g_build_filename(dir, tag, NULL);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *url = tp_url(port);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    char *l = g_strdup_printf("--lanes=%s", lanes);
    char *d = g_strdup_printf("--duration=%s", duration);
    const char *args[] = {set, "--lockstep", l, d, "--seed=3", "--probe=0", "--timeout=120", rd_arg, u, NULL};
    pid_t pid = tp_spawn(dir, tag, "hil-launch", args);
    int rc = tp_wait(pid, 150000000, NULL);
    if (rc != 0) {
        char *o = tp_read(dir, tag, "out");
        fprintf(stderr, "hil-launch %s --lanes=%s: %d\n%s\n", set, lanes, rc, o);
        g_free(o);
    }
    ck_assert_int_eq(rc, 0);
    char *m = manifest_lanes(rd);
    ck_assert_str_eq(m, lanes);
    char *logp = g_build_filename(rd, "run.lcmlog", NULL);
    char *h = log_hashes(logp, n_lane_msgs);
    g_free(logp);
    g_free(m);
    g_free(d);
    g_free(l);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(rd);
    g_free(tag);
    return h;
}

static void same_payloads(const char *set, const char *duration, long min_lane_msgs)
{
    char *dir = tp_dir_new("test-lanes");
    long n_on = 0, n_off = 0;
    char *on = run_set(dir, set, "on", duration, 3, &n_on);
    char *off = run_set(dir, set, "off", duration, 4, &n_off);
    ck_assert_msg(n_on >= min_lane_msgs, "%s: only %ld messages of lane channels in the log", set, n_on);
    ck_assert_msg(strcmp(on, off) == 0, "%s: payloads differ\nlanes on:\n%s\nlanes off:\n%s", set, on, off);
    g_free(on);
    g_free(off);
    tp_dir_remove(dir);
}

START_TEST(lanes_plant_side_same_payloads) { same_payloads("config/sets/plant-side.ini", "5", 1000); }
END_TEST

START_TEST(lanes_capture_same_payloads) { same_payloads("config/sets/capture.ini", "6", 2000); }
END_TEST

static Suite *lanes_suite(void)
{
    Suite *s = suite_create("lanes");
    TCase *tc = tcase_create("node");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, lanes_env_and_url);
    tcase_add_test(tc, lanes_carry_every_message);
    tcase_add_test(tc, lanes_fence_without_cross_lane_order);
    suite_add_tcase(s, tc);
    TCase *ts = tcase_create("sets");
    tcase_set_timeout(ts, 400);
    tcase_add_test(ts, lanes_plant_side_same_payloads);
    tcase_add_test(ts, lanes_capture_same_payloads);
    suite_add_tcase(s, ts);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(lanes_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
