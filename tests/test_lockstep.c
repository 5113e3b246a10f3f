/* The lockstep protocol (docs/LOCKSTEP.md) end to end, with real processes:
 * hil-clock and a ring of three hil-chainlink participants, recorded by a
 * subscriber in this test. Same run twice -> byte-identical payloads; a
 * participant that never runs or dies -> the master names it and exits 2;
 * SIGTERM to a participant -> it exits 0 promptly.
 * Executables from $HIL_BIN (tools/run-tests.sh), else build/bin. Every
 * test has a multicast port of its own so that runs never cross. */
#include <check.h>
#include <fcntl.h>
#include <glib.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "hil/hil_heartbeat_t.h"

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static char *bin_path(const char *name)
{
    const char *dir = getenv("HIL_BIN");
    return g_build_filename(dir && *dir ? dir : "build/bin", name, NULL);
}

static char *tmpdir;

static void tmp_setup(void)
{
    tmpdir = g_dir_make_tmp("hil-test-lockstep-XXXXXX", NULL);
    ck_assert_ptr_nonnull(tmpdir);
}

static void tmp_teardown(void)
{
    GDir *d = g_dir_open(tmpdir, 0, NULL);
    const char *f;
    while (d && (f = g_dir_read_name(d))) {
        char *p = g_build_filename(tmpdir, f, NULL);
        unlink(p);
        g_free(p);
    }
    if (d)
        g_dir_close(d);
    rmdir(tmpdir);
    g_free(tmpdir);
}

/* Start bin with a NULL-terminated argument list, stdout and stderr to
 * tmpdir/<tag>.out and .err. */
static pid_t spawn(const char *tag, const char *bin, ...)
{
    const char *argv[32];
    char *path = bin_path(bin);
    int argc = 0;
    argv[argc++] = path;
    va_list ap;
    va_start(ap, bin);
    const char *a;
    while ((a = va_arg(ap, const char *)) && argc < 31)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    char *out = g_strdup_printf("%s/%s.out", tmpdir, tag);
    char *err = g_strdup_printf("%s/%s.err", tmpdir, tag);
    pid_t pid = fork();
    ck_assert_int_ge(pid, 0);
    if (pid == 0) {
        int fo = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        int fe = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fo, 1);
        dup2(fe, 2);
        execv(path, (char *const *)argv);
        _exit(127);
    }
    g_free(out);
    g_free(err);
    g_free(path);
    return pid;
}

static char *read_out(const char *tag, const char *ext)
{
    char *p = g_strdup_printf("%s/%s.%s", tmpdir, tag, ext);
    char *text = NULL;
    if (!g_file_get_contents(p, &text, NULL, NULL))
        text = g_strdup("");
    g_free(p);
    return text;
}

/* Wait for pid up to timeout_us while handling lcm (may be NULL). Returns
 * the exit status, or -1 on timeout (the process is then killed). */
static int wait_exit(pid_t pid, int64_t timeout_us, lcm_t *lcm)
{
    int64_t end = mono_us() + timeout_us;
    for (;;) {
        int st;
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        if (mono_us() > end) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            return -1;
        }
        if (lcm) {
            /* one message per call: drain, so that the recorder keeps up */
            if (lcm_handle_timeout(lcm, 5) > 0)
                while (lcm_handle_timeout(lcm, 0) > 0)
                    ;
        } else
            usleep(5000);
    }
}

/* ---- watching the bus ------------------------------------------------------ */

typedef struct watch {
    lcm_t *lcm;
    GHashTable *seen; /* heartbeat names and channel names -> count */
} watch_t;

static void on_watch(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    watch_t *w = user;
    char *key = g_strdup(channel);
    if (strcmp(channel, "HEARTBEAT") == 0) {
        hil_heartbeat_t hb;
        if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0) {
            g_free(key);
            return;
        }
        g_free(key);
        key = g_strdup_printf("HEARTBEAT:%s", hb.name);
        hil_heartbeat_t_decode_cleanup(&hb);
    }
    int n = GPOINTER_TO_INT(g_hash_table_lookup(w->seen, key));
    g_hash_table_replace(w->seen, key, GINT_TO_POINTER(n + 1));
}

static void watch_start(watch_t *w, const char *url)
{
    w->lcm = lcm_create(url);
    ck_assert_ptr_nonnull(w->lcm);
    w->seen = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    lcm_subscribe(w->lcm, "HEARTBEAT|CHAIN_.*", on_watch, w);
    lcm_handle_timeout(w->lcm, 0);
}

/* Handle until key was seen at least n times; 0 on timeout. */
static int watch_for(watch_t *w, const char *key, int n, int64_t timeout_us)
{
    int64_t end = mono_us() + timeout_us;
    while (GPOINTER_TO_INT(g_hash_table_lookup(w->seen, key)) < n) {
        if (mono_us() > end)
            return 0;
        lcm_handle_timeout(w->lcm, 10);
    }
    return 1;
}

static void watch_stop(watch_t *w)
{
    lcm_destroy(w->lcm);
    g_hash_table_destroy(w->seen);
}

/* ---- recorder ---------------------------------------------------------------- */

#define N_LINKS 3
static const char *const link_names[N_LINKS] = {"link_a", "link_b", "link_c"};
static const char *const link_out[N_LINKS] = {"CHAIN_A", "CHAIN_B", "CHAIN_C"};
static const char *const link_in[N_LINKS] = {"CHAIN_C", "CHAIN_A", "CHAIN_B"}; /* a ring */
static const char *const link_period[N_LINKS] = {"1000", "2500", "4000"};

typedef struct record {
    GChecksum *sum[N_LINKS];
    int count[N_LINKS];
    int64_t bytes[N_LINKS];
} record_t;

static void on_chain(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    record_t *r = user;
    for (int i = 0; i < N_LINKS; i++)
        if (strcmp(channel, link_out[i]) == 0) {
            /* per channel: one producer, so its order is the producer's */
            g_checksum_update(r->sum[i], rbuf->data, rbuf->data_size);
            r->count[i]++;
            r->bytes[i] += rbuf->data_size;
        }
}

typedef struct run_result {
    char digest[N_LINKS][65];
    int count[N_LINKS];
    int master_rc;
    int link_rc[N_LINKS];
    char *master_out;
} run_result_t;

static void run_ring(const char *url, int master_first, const char *duration, run_result_t *res)
{
    record_t rec;
    for (int i = 0; i < N_LINKS; i++) {
        rec.sum[i] = g_checksum_new(G_CHECKSUM_SHA256);
        rec.count[i] = 0;
        rec.bytes[i] = 0;
    }
    /* The recorder is no participant and can fall behind the run: a socket
     * buffer for a few thousand messages (capped by net.core.rmem_max). */
    char *rec_url = g_strdup_printf("%s&recv_buf_size=4194304", url);
    lcm_t *lcm = lcm_create(rec_url);
    g_free(rec_url);
    ck_assert_ptr_nonnull(lcm);
    lcm_subscription_t *sub = lcm_subscribe(lcm, "CHAIN_.*", on_chain, &rec);
    lcm_subscription_set_queue_capacity(sub, 100000);
    lcm_handle_timeout(lcm, 0); /* join the group before anyone publishes */

    char url_arg[128];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    pid_t master = 0, links[N_LINKS];
    if (master_first)
        master = spawn("master", "hil-clock", "--participants=link_a,link_b,link_c", "--step-us=500", "--duration",
                       duration, "--timeout=3", url_arg, NULL);
    for (int i = 0; i < N_LINKS; i++)
        links[i] = spawn(link_names[i], "hil-chainlink", "--name", link_names[i], "--in", link_in[i], "--out",
                         link_out[i], "--period-us", link_period[i], url_arg, NULL);
    if (!master_first) {
        usleep(200000);
        master = spawn("master", "hil-clock", "--participants=link_a,link_b,link_c", "--step-us=500", "--duration",
                       duration, "--timeout=3", url_arg, NULL);
    }
    res->master_rc = wait_exit(master, 15000000, lcm);
    for (int i = 0; i < N_LINKS; i++)
        res->link_rc[i] = wait_exit(links[i], 3000000, lcm);
    int64_t end = mono_us() + 200000; /* drain */
    while (mono_us() < end)
        lcm_handle_timeout(lcm, 10);
    for (int i = 0; i < N_LINKS; i++) {
        g_strlcpy(res->digest[i], g_checksum_get_string(rec.sum[i]), sizeof res->digest[i]);
        res->count[i] = rec.count[i];
        g_checksum_free(rec.sum[i]);
    }
    res->master_out = read_out("master", "out");
    lcm_unsubscribe(lcm, sub);
    lcm_destroy(lcm);
}

START_TEST(ring_is_deterministic)
{
    const char *url = "udpm://239.255.76.68:7691?ttl=0";
    run_result_t r1, r2;
    run_ring(url, 0, "2", &r1);
    run_ring(url, 1, "2", &r2);
    for (int run = 0; run < 2; run++) {
        run_result_t *r = run ? &r2 : &r1;
        ck_assert_msg(r->master_rc == 0, "run %d: master exit %d", run, r->master_rc);
        for (int i = 0; i < N_LINKS; i++)
            ck_assert_msg(r->link_rc[i] == 0, "run %d: %s exit %d", run, link_names[i], r->link_rc[i]);
    }
    /* 2 s sim: t = 0 .. 2 s inclusive; periods 1, 2.5, 4 ms */
    const int want[N_LINKS] = {2001, 801, 501};
    for (int i = 0; i < N_LINKS; i++) {
        ck_assert_msg(r1.count[i] == want[i], "%s: %d messages, want %d", link_out[i], r1.count[i], want[i]);
        ck_assert_int_eq(r2.count[i], r1.count[i]);
        ck_assert_msg(strcmp(r1.digest[i], r2.digest[i]) == 0, "%s differs between runs", link_out[i]);
    }
    fprintf(stderr, "ring, run 1: %s", r1.master_out);
    fprintf(stderr, "ring, run 2: %s", r2.master_out);
    fprintf(stderr, "ring: CHAIN_A %d msgs sha256 %.16s..., CHAIN_B %d %.16s..., CHAIN_C %d %.16s... (both runs)\n",
            r1.count[0], r1.digest[0], r1.count[1], r1.digest[1], r1.count[2], r1.digest[2]);
    ck_assert_ptr_nonnull(strstr(r1.master_out, "sim 2.000000 s"));
    g_free(r1.master_out);
    g_free(r2.master_out);
}
END_TEST

START_TEST(missing_participant_named)
{
    const char *url = "--lcm-url=udpm://239.255.76.68:7692?ttl=0";
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    pid_t a = spawn("a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    pid_t m = spawn("master", "hil-clock", "--participants=link_a,ghost", "--timeout=1", url, NULL);
    /* from the master's first heartbeat (process start-up is slow under ASan) */
    ck_assert(watch_for(&w, "HEARTBEAT:hil-clock", 1, 5000000));
    int64_t t0 = mono_us();
    watch_stop(&w);
    int rc = wait_exit(m, 5000000, NULL);
    int64_t dt = mono_us() - t0;
    ck_assert_int_eq(rc, 2);
    ck_assert_msg(dt > 800000 && dt < 1500000, "master took %lld us for a 1 s timeout", (long long)dt);
    char *err = read_out("master", "err");
    ck_assert_msg(strstr(err, "ghost") && strstr(err, "step 0") && !strstr(err, "link_a"), "master said: %s", err);
    ck_assert_int_eq(strchr(err, '\n') - err + 1, (long)strlen(err)); /* one line */
    g_free(err);
    ck_assert_int_eq(wait_exit(a, 2000000, NULL), 2); /* ABORT -> non-zero */
}
END_TEST

START_TEST(participant_dies_mid_run)
{
    const char *url = "--lcm-url=udpm://239.255.76.68:7693?ttl=0";
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    pid_t a = spawn("a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    pid_t b = spawn("b", "hil-chainlink", "--name=link_b", "--in=CHAIN_A", "--out=CHAIN_B", url, NULL);
    pid_t m = spawn("master", "hil-clock", "--participants=link_a,link_b", "--timeout=1", "--duration=1000", url, NULL);
    ck_assert(watch_for(&w, "CHAIN_B", 20, 5000000)); /* well into the run */
    watch_stop(&w);
    kill(b, SIGKILL);
    waitpid(b, NULL, 0);
    int rc = wait_exit(m, 4000000, NULL);
    ck_assert_int_eq(rc, 2);
    char *err = read_out("master", "err");
    ck_assert_msg(strstr(err, "from: link_b") && !strstr(err, "step 0 ("), "master said: %s", err);
    g_free(err);
    ck_assert_int_eq(wait_exit(a, 2000000, NULL), 2);
}
END_TEST

START_TEST(sigterm_participant_exits_0)
{
    const char *url = "--lcm-url=udpm://239.255.76.68:7694?ttl=0";
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    /* waiting for a master that never comes (its first heartbeat: signals are handled) */
    pid_t a = spawn("a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    ck_assert(watch_for(&w, "HEARTBEAT:link_a", 1, 5000000));
    int64_t t0 = mono_us();
    kill(a, SIGTERM);
    ck_assert_int_eq(wait_exit(a, 2000000, NULL), 0);
    ck_assert_int_lt(mono_us() - t0, 500000);

    /* and in the middle of a run */
    pid_t b = spawn("b", "hil-chainlink", "--name=link_b", "--out=CHAIN_B", url, NULL);
    pid_t m = spawn("master", "hil-clock", "--participants=link_b", "--duration=1000", url, NULL);
    ck_assert(watch_for(&w, "CHAIN_B", 20, 5000000));
    watch_stop(&w);
    t0 = mono_us();
    kill(b, SIGTERM);
    ck_assert_int_eq(wait_exit(b, 2000000, NULL), 0);
    ck_assert_int_lt(mono_us() - t0, 500000);
    /* the master, too, stops cleanly on SIGTERM */
    kill(m, SIGTERM);
    ck_assert_int_eq(wait_exit(m, 2000000, NULL), 0);
}
END_TEST

START_TEST(help_works)
{
    pid_t c = spawn("clock", "hil-clock", "--help", NULL);
    ck_assert_int_eq(wait_exit(c, 2000000, NULL), 0);
    char *out = read_out("clock", "out");
    ck_assert_ptr_nonnull(strstr(out, "--participants"));
    g_free(out);
    pid_t l = spawn("link", "hil-chainlink", "--help", NULL);
    ck_assert_int_eq(wait_exit(l, 2000000, NULL), 0);
    out = read_out("link", "out");
    ck_assert_ptr_nonnull(strstr(out, "--period-us"));
    g_free(out);
    pid_t bad = spawn("bad", "hil-clock", "--duration=1", NULL); /* no participants */
    ck_assert_int_eq(wait_exit(bad, 2000000, NULL), 1);
}
END_TEST

static Suite *lockstep_suite(void)
{
    Suite *s = suite_create("lockstep");
    TCase *tc = tcase_create("processes");
    tcase_add_checked_fixture(tc, tmp_setup, tmp_teardown);
    tcase_add_test(tc, ring_is_deterministic);
    tcase_add_test(tc, missing_participant_named);
    tcase_add_test(tc, participant_dies_mid_run);
    tcase_add_test(tc, sigterm_participant_exits_0);
    tcase_add_test(tc, help_works);
    tcase_set_timeout(tc, 25);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(lockstep_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
