/* The lockstep protocol (docs/LOCKSTEP.md) end to end, with real processes:
 * hil-clock and a ring of three hil-chainlink participants, recorded by a
 * subscriber in this test. Same run twice -> byte-identical payloads; a
 * participant that never runs or dies -> the master names it and exits 2;
 * SIGTERM to a participant -> it exits 0 promptly; the links ack only the
 * steps they are due at (hil-clock's count against a brute-force schedule);
 * the sparse schedule and a tick every quantum give the same payloads, and
 * a link that depends on the schedule is caught.
 * Executables from $HIL_BIN (tools/run-tests.sh), else build/bin. Every
 * test has a multicast port of its own so that runs never cross. */
#include "tests/testproc.h"

#include "hil/hil_heartbeat_t.h"
#include "tests/testrand.h"

static char *tmpdir;

static void tmp_setup(void) { tmpdir = tp_dir_new("hil-test-lockstep"); }

static void tmp_teardown(void) { tp_dir_remove(tmpdir); }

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
    int64_t end = tp_mono_us() + timeout_us;
    while (GPOINTER_TO_INT(g_hash_table_lookup(w->seen, key)) < n) {
        if (tp_mono_us() > end)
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

/* ---- the ring ---------------------------------------------------------------- */

#define N_LINKS 3
static const char *const link_names[N_LINKS] = {"link_a", "link_b", "link_c"};
static const char *const link_out[N_LINKS] = {"CHAIN_A", "CHAIN_B", "CHAIN_C"};
static const char *const link_in[N_LINKS] = {"CHAIN_C", "CHAIN_A", "CHAIN_B"}; /* a ring */

typedef struct run_result {
    char digest[N_LINKS][65];
    long count[N_LINKS];
    int master_rc;
    int link_rc[N_LINKS];
    char *master_out;
} run_result_t;

/* The ring's variables: the links' periods (us), the master's --max-step-us
 * (NULL: none, the sparse schedule) and the link that mixes in when it
 * heard its input (hil-chainlink --mix-heard; -1: none). */
typedef struct ring_cfg {
    int64_t period_us[N_LINKS];
    const char *max_step_us;
    int heard;
} ring_cfg_t;

static const ring_cfg_t ring_default = {{1000, 2500, 4000}, NULL, -1};

static pid_t spawn_master(const char *duration, const char *url_arg, const char *max_step_us)
{
    char cap[64];
    g_snprintf(cap, sizeof cap, "--max-step-us=%s", max_step_us ? max_step_us : "0");
    return tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_a,link_b,link_c", "--step-us=500",
                     "--duration", duration, "--timeout=3", cap, url_arg, NULL);
}

static void run_ring_cfg(const char *url, int master_first, const char *duration, const ring_cfg_t *cfg,
                         run_result_t *res)
{
    tp_recorder_t rec;
    tp_recorder_start(&rec, url, "CHAIN_.*");

    char url_arg[128];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    pid_t master = 0, links[N_LINKS];
    if (master_first)
        master = spawn_master(duration, url_arg, cfg->max_step_us);
    for (int i = 0; i < N_LINKS; i++) {
        char period[32];
        g_snprintf(period, sizeof period, "--period-us=%" G_GINT64_FORMAT, cfg->period_us[i]);
        links[i] = tp_spawnl(tmpdir, link_names[i], "hil-chainlink", "--name", link_names[i], "--in", link_in[i],
                             "--out", link_out[i], period, url_arg, cfg->heard == i ? "--mix-heard" : NULL, NULL);
    }
    if (!master_first) {
        usleep(200000);
        master = spawn_master(duration, url_arg, cfg->max_step_us);
    }
    res->master_rc = tp_wait(master, 15000000, rec.lcm);
    for (int i = 0; i < N_LINKS; i++)
        res->link_rc[i] = tp_wait(links[i], 3000000, rec.lcm);
    tp_recorder_stop(&rec, 200); /* drain */
    for (int i = 0; i < N_LINKS; i++)
        res->count[i] = tp_recorder_result(&rec, link_out[i], res->digest[i]);
    tp_recorder_free(&rec);
    res->master_out = tp_read(tmpdir, "master", "out");
}

static void run_ring(const char *url, int master_first, const char *duration, run_result_t *res)
{
    run_ring_cfg(url, master_first, duration, &ring_default, res);
}

/* The ring's schedule by brute force from the protocol's rules
 * (docs/LOCKSTEP.md, "Protocol"): a step at every time some link has work
 * (all of them work at 0 and then on their period grid), and at each step
 * the links due (work then, or no ack for HIL_MASTER_ACK_WINDOW = 8 steps).
 * Gives the work steps and the acks after the join. */
static void ring_schedule(int64_t duration_us, int64_t *steps, int64_t *acks)
{
    const int64_t period[N_LINKS] = {1000, 2500, 4000};
    int64_t next[N_LINKS] = {0, 0, 0}, last_ack[N_LINKS] = {0, 0, 0};
    *steps = *acks = 0;
    int64_t t = -1;
    for (int64_t k = 1;; k++) {
        int64_t c = t < 0 ? 0 : t + 500; /* the quantum */
        for (;; c += 500) {
            int any = 0;
            for (int i = 0; i < N_LINKS; i++)
                any |= next[i] <= c;
            if (any)
                break;
        }
        if (c > duration_us)
            return;
        t = c;
        (*steps)++;
        for (int i = 0; i < N_LINKS; i++) {
            int work = next[i] <= t;
            if (work)
                next[i] += period[i];
            if (work || k - last_ack[i] >= 8) {
                (*acks)++;
                last_ack[i] = k;
            }
        }
    }
}

/* "--lcm-url=URL" of the test's own bus k (0..3, tests/testproc.h: tp_url),
 * so that two suites running at once do not hear each other. */
static const char *url_arg(int k)
{
    static char buf[4][128];
    char *u = tp_url(k);
    snprintf(buf[k], sizeof buf[k], "--lcm-url=%s", u);
    g_free(u);
    return buf[k];
}

START_TEST(ring_is_deterministic)
{
    const char *url = url_arg(0) + strlen("--lcm-url=");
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
        ck_assert_msg(r1.count[i] == want[i], "%s: %ld messages, want %d", link_out[i], r1.count[i], want[i]);
        ck_assert_int_eq(r2.count[i], r1.count[i]);
        ck_assert_msg(strcmp(r1.digest[i], r2.digest[i]) == 0, "%s differs between runs", link_out[i]);
    }
    fprintf(stderr, "ring, run 1: %s", r1.master_out);
    fprintf(stderr, "ring, run 2: %s", r2.master_out);
    fprintf(stderr, "ring: CHAIN_A %ld msgs sha256 %.16s..., CHAIN_B %ld %.16s..., CHAIN_C %ld %.16s... (both runs)\n",
            r1.count[0], r1.digest[0], r1.count[1], r1.digest[1], r1.count[2], r1.digest[2]);
    ck_assert_ptr_nonnull(strstr(r1.master_out, "sim 2.000000 s"));
    /* the participants ack exactly the steps they are due at (not every
     * tick): hil-clock's count of the acks it heard against the schedule */
    int64_t want_steps, want_acks;
    ring_schedule(2000000, &want_steps, &want_acks);
    for (int run = 0; run < 2; run++) {
        const char *out = run ? r2.master_out : r1.master_out;
        long long steps = -1, resends = -1;
        double acks_per_step = -1;
        const char *line = strstr(out, "hil-clock: ");
        ck_assert_ptr_nonnull(line);
        ck_assert_int_eq(sscanf(line,
                                "hil-clock: %lld steps, sim %*f s, wall %*f s, real-time factor %*f, %*f steps/s, "
                                "%lld resends, %lf acks/step",
                                &steps, &resends, &acks_per_step),
                         3);
        ck_assert_int_eq(steps, want_steps);
        double want_aps = (double)want_acks / (double)want_steps;
        ck_assert_double_lt(want_aps, 2.0); /* the rule skips acks here: 3 links, fewer than 2 acks a step */
        ck_assert_double_ge(acks_per_step, want_aps - 0.006);
        if (resends == 0) /* a resent tick has its acks sent again */
            ck_assert_double_le(acks_per_step, want_aps + 0.006);
    }
    g_free(r1.master_out);
    g_free(r2.master_out);
}
END_TEST

/* hil-clock's step count from its summary line (-1 if absent). */
static long long master_steps(const char *out)
{
    long long steps = -1;
    const char *line = strstr(out, "hil-clock: ");
    if (!line || sscanf(line, "hil-clock: %lld steps", &steps) != 1)
        return -1;
    return steps;
}

/* The schedule's steps by brute force: from 0 (where all links work), the
 * next multiple of some link's period, or t + cap_us if that is earlier
 * (cap_us 0: none, the sparse schedule), while within the duration. The
 * periods and the cap are multiples of the quantum. */
static long long schedule_steps(const ring_cfg_t *cfg, int64_t cap_us, int64_t duration_us)
{
    long long n = 0;
    for (int64_t t = 0; t <= duration_us; n++) {
        int64_t next = INT64_MAX;
        for (int i = 0; i < N_LINKS; i++)
            next = MIN(next, (t / cfg->period_us[i] + 1) * cfg->period_us[i]);
        t = cap_us > 0 ? MIN(next, t + cap_us) : next;
    }
    return n;
}

static void check_ring_ran(const run_result_t *r, const char *what)
{
    ck_assert_msg(r->master_rc == 0, "%s: master exit %d", what, r->master_rc);
    for (int i = 0; i < N_LINKS; i++)
        ck_assert_msg(r->link_rc[i] == 0, "%s: %s exit %d", what, link_names[i], r->link_rc[i]);
}

/* The schedule's grain does not change the run (docs/LOCKSTEP.md,
 * "Schedule"): the ring under the sparse schedule (a tick only when some
 * link has work) and under a tick every quantum (--max-step-us = the
 * quantum: the dense schedule) or a random cap in between publishes the
 * same messages, byte for byte, over random periods. A link whose output
 * depends on when it heard its input (--mix-heard) is caught: the test's
 * comparison can fail. */
START_TEST(ring_same_at_any_grain)
{
    const char *url = url_arg(0) + strlen("--lcm-url=");
    const int64_t duration_us = 500000;
    rng_seed(2107); /* draws: 2.5, 1, 1.5 ms dense; 2, 2.5, 3 ms capped at 1.5 ms */
    for (int draw = 0; draw < 2; draw++) {
        ring_cfg_t cfg = {.heard = -1};
        int64_t p_min = INT64_MAX;
        for (int i = 0; i < N_LINKS; i++) {
            cfg.period_us[i] = 500 * (2 + (int64_t)((rnd() + 1.0) * 4.5)); /* 1 .. 5 ms, multiples of the quantum */
            p_min = MIN(p_min, cfg.period_us[i]);
        }
        /* draw 0: a tick every quantum (dense); draw 1: a random cap below
         * the shortest period, so that it adds steps (between 0 and p_min) */
        int64_t cap_us = draw == 0 ? 500 : 500 * (1 + (int64_t)((rnd() + 1.0) * 0.5 * (double)(p_min / 500 - 1)));
        char cap[32];
        g_snprintf(cap, sizeof cap, "%" G_GINT64_FORMAT, cap_us);
        run_result_t sparse, capped;
        run_ring_cfg(url, 1, "0.5", &cfg, &sparse);
        cfg.max_step_us = cap;
        run_ring_cfg(url, 1, "0.5", &cfg, &capped);
        check_ring_ran(&sparse, "sparse");
        check_ring_ran(&capped, "capped");
        /* the schedules are the brute-force ones, and they differ: the
         * comparison is not vacuous */
        long long want_sparse = schedule_steps(&cfg, 0, duration_us),
                  want_capped = schedule_steps(&cfg, cap_us, duration_us);
        ck_assert_int_eq(master_steps(sparse.master_out), want_sparse);
        ck_assert_int_eq(master_steps(capped.master_out), want_capped);
        if (draw == 0)
            ck_assert_int_eq(want_capped, duration_us / 500 + 1); /* a tick every quantum */
        ck_assert_int_gt(want_capped, want_sparse);
        for (int i = 0; i < N_LINKS; i++) {
            ck_assert_int_eq(sparse.count[i], 1 + duration_us / cfg.period_us[i]);
            ck_assert_int_eq(capped.count[i], sparse.count[i]);
            ck_assert_msg(strcmp(sparse.digest[i], capped.digest[i]) == 0,
                          "draw %d (periods %lld, %lld, %lld us, cap %s us): %s differs between the schedules", draw,
                          (long long)cfg.period_us[0], (long long)cfg.period_us[1], (long long)cfg.period_us[2], cap,
                          link_out[i]);
        }
        fprintf(stderr,
                "grain, draw %d: periods %lld, %lld, %lld us, cap %s us: %lld steps sparse, %lld capped, same\n", draw,
                (long long)cfg.period_us[0], (long long)cfg.period_us[1], (long long)cfg.period_us[2], cap, want_sparse,
                want_capped);
        g_free(sparse.master_out);
        g_free(capped.master_out);
    }
    /* a link that depends on when it heard its input: caught */
    ring_cfg_t bad = ring_default;
    bad.heard = 1;
    run_result_t sparse, dense;
    run_ring_cfg(url, 1, "0.25", &bad, &sparse);
    bad.max_step_us = "500";
    run_ring_cfg(url, 1, "0.25", &bad, &dense);
    check_ring_ran(&sparse, "sparse, --mix-heard");
    check_ring_ran(&dense, "dense, --mix-heard");
    ck_assert_int_eq(dense.count[1], sparse.count[1]);
    ck_assert_msg(strcmp(sparse.digest[1], dense.digest[1]) != 0,
                  "CHAIN_B of a link that mixes in when it heard its input is the same under both schedules");
    g_free(sparse.master_out);
    g_free(dense.master_out);
}
END_TEST

START_TEST(missing_participant_named)
{
    const char *url = url_arg(1);
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    pid_t a = tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    pid_t m = tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_a,ghost", "--timeout=1", url, NULL);
    /* from the master's first heartbeat (process start-up is slow under ASan) */
    ck_assert(watch_for(&w, "HEARTBEAT:hil-clock", 1, 5000000));
    int64_t t0 = tp_mono_us();
    watch_stop(&w);
    int rc = tp_wait(m, 5000000, NULL);
    int64_t dt = tp_mono_us() - t0;
    ck_assert_int_eq(rc, 1); /* ABORT: a run-time failure of the run */
    ck_assert_msg(dt > 800000 && dt < 1500000, "master took %lld us for a 1 s timeout", (long long)dt);
    char *err = tp_read(tmpdir, "master", "err");
    ck_assert_msg(strstr(err, "ghost") && strstr(err, "step 0") && !strstr(err, "link_a"), "master said: %s", err);
    ck_assert_int_eq(strchr(err, '\n') - err + 1, (long)strlen(err)); /* one line */
    g_free(err);
    ck_assert_int_eq(tp_wait(a, 2000000, NULL), 1); /* ABORT: a run-time failure */
}
END_TEST

START_TEST(participant_dies_mid_run)
{
    const char *url = url_arg(2);
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    pid_t a = tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    pid_t b = tp_spawnl(tmpdir, "b", "hil-chainlink", "--name=link_b", "--in=CHAIN_A", "--out=CHAIN_B", url, NULL);
    pid_t m = tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_a,link_b", "--timeout=1", "--duration=1000",
                        url, NULL);
    ck_assert(watch_for(&w, "CHAIN_B", 20, 5000000)); /* well into the run */
    watch_stop(&w);
    kill(b, SIGKILL);
    waitpid(b, NULL, 0);
    int rc = tp_wait(m, 4000000, NULL);
    ck_assert_int_eq(rc, 1); /* ABORT: a run-time failure of the run */
    char *err = tp_read(tmpdir, "master", "err");
    ck_assert_msg(strstr(err, "from: link_b") && !strstr(err, "step 0 ("), "master said: %s", err);
    g_free(err);
    ck_assert_int_eq(tp_wait(a, 2000000, NULL), 1);
}
END_TEST

START_TEST(sigterm_participant_exits_0)
{
    const char *url = url_arg(3);
    watch_t w;
    watch_start(&w, url + strlen("--lcm-url="));
    /* waiting for a master that never comes (its first heartbeat: signals are handled) */
    pid_t a = tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url, NULL);
    ck_assert(watch_for(&w, "HEARTBEAT:link_a", 1, 5000000));
    int64_t t0 = tp_mono_us();
    kill(a, SIGTERM);
    ck_assert_int_eq(tp_wait(a, 2000000, NULL), 0);
    ck_assert_int_lt(tp_mono_us() - t0, 500000);

    /* and in the middle of a run */
    pid_t b = tp_spawnl(tmpdir, "b", "hil-chainlink", "--name=link_b", "--out=CHAIN_B", url, NULL);
    pid_t m = tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_b", "--duration=1000", url, NULL);
    ck_assert(watch_for(&w, "CHAIN_B", 20, 5000000));
    watch_stop(&w);
    t0 = tp_mono_us();
    kill(b, SIGTERM);
    ck_assert_int_eq(tp_wait(b, 2000000, NULL), 0);
    ck_assert_int_lt(tp_mono_us() - t0, 500000);
    /* the master, too, stops cleanly on SIGTERM */
    kill(m, SIGTERM);
    ck_assert_int_eq(tp_wait(m, 2000000, NULL), 0);
}
END_TEST

START_TEST(help_works)
{
    pid_t c = tp_spawnl(tmpdir, "clock", "hil-clock", "--help", NULL);
    ck_assert_int_eq(tp_wait(c, 2000000, NULL), 0);
    char *out = tp_read(tmpdir, "clock", "out");
    ck_assert_ptr_nonnull(strstr(out, "--participants"));
    g_free(out);
    pid_t l = tp_spawnl(tmpdir, "link", "hil-chainlink", "--help", NULL);
    ck_assert_int_eq(tp_wait(l, 2000000, NULL), 0);
    out = tp_read(tmpdir, "link", "out");
    ck_assert_ptr_nonnull(strstr(out, "--period-us"));
    g_free(out);
    /* a bad command line is status 2 in every process */
    pid_t bad = tp_spawnl(tmpdir, "bad", "hil-clock", "--duration=1", NULL); /* no participants */
    ck_assert_int_eq(tp_wait(bad, 2000000, NULL), 2);
    pid_t bad_opt = tp_spawnl(tmpdir, "bad_opt", "hil-clock", "--participants=a", "--bogus", NULL);
    ck_assert_int_eq(tp_wait(bad_opt, 2000000, NULL), 2);
    pid_t bad_link = tp_spawnl(tmpdir, "bad_link", "hil-chainlink", "--period-us=5", NULL); /* no --out */
    ck_assert_int_eq(tp_wait(bad_link, 2000000, NULL), 2);
    pid_t bad_period = tp_spawnl(tmpdir, "bad_period", "hil-chainlink", "--out=X", "--period-us=0", NULL);
    ck_assert_int_eq(tp_wait(bad_period, 2000000, NULL), 2);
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
    TCase *grain = tcase_create("grain"); /* 6 runs of 0.25-0.5 s simulated, up to 1001 steps */
    tcase_add_checked_fixture(grain, tmp_setup, tmp_teardown);
    tcase_add_test(grain, ring_same_at_any_grain);
    tcase_set_timeout(grain, 60);
    suite_add_tcase(s, grain);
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
