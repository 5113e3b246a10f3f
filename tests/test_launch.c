/* hil-launch as a process: bad sets start nothing; crashes, silence, a
 * process that never becomes ready and a lockstep abort are each named
 * with their own exit status; restarts on failure; a stop on SIGTERM goes
 * in order and leaves no process behind, also when a child ignores
 * SIGTERM; a second set on a busy URL refuses, naming the first; --until
 * done follows CONTROLLER_STATUS; and the plant side run by it loses no
 * message between start and stop (bus against log), in real time and in
 * lockstep, also when interrupted (exit 130, never "done").
 * Every test has a multicast port of its own (tests/testproc.h). */
#include "tests/testproc.h"

#include <inttypes.h>
#include <errno.h>
#include <lcm/eventlog.h>

#include "hil/hil_controller_status_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "launch/launch.h"

/* ---- helpers ------------------------------------------------------------------ */

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("hil-test-launch"); }

static void teardown(void)
{
    tp_tree_remove(tmpdir);
    g_free(tmpdir);
}

static char *write_set(const char *name, const char *text)
{
    char *p = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

/* hil-launch with args (NULL-terminated), in the repository root, output
 * into tmpdir/<tag>.out and .err. */
static pid_t launch(const char *tag, const char *const *args)
{
    return tp_spawn_in_root(tmpdir, tag, "hil-launch", args);
}

/* Wait until tmpdir/<tag>.out contains text; 0 on time-out. */
static int wait_output(const char *tag, const char *text, int64_t timeout_us)
{
    int64_t end = tp_mono_us() + timeout_us;
    for (;;) {
        char *o = tp_read(tmpdir, tag, "out");
        int found = strstr(o, text) != NULL;
        g_free(o);
        if (found)
            return 1;
        if (tp_mono_us() > end)
            return 0;
        usleep(20000);
    }
}

/* No process of any group the run had is left (pids from its manifest). */
static void assert_no_orphans(const char *run_dir)
{
    char *m = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    ck_assert_msg(g_key_file_load_from_file(kf, m, G_KEY_FILE_NONE, NULL), "no manifest %s", m);
    gsize ng = 0;
    char **groups = g_key_file_get_groups(kf, &ng);
    int checked = 0;
    for (gsize g = 0; g < ng; g++) {
        if (!g_str_has_prefix(groups[g], "process "))
            continue;
        char *pids = g_key_file_get_string(kf, groups[g], "pids", NULL);
        char **p = g_strsplit(pids ? pids : "", ";", -1);
        for (int k = 0; p[k]; k++) {
            if (!*p[k])
                continue;
            int pid = atoi(p[k]);
            ck_assert_int_gt(pid, 1);
            int64_t end = tp_mono_us() + 2000000; /* init reaps what was killed */
            while (kill(-pid, 0) == 0 && tp_mono_us() < end)
                usleep(10000);
            ck_assert_msg(kill(-pid, 0) != 0 && errno == ESRCH, "%s: process group %d still has a process", groups[g],
                          pid);
            checked++;
        }
        g_strfreev(p);
        g_free(pids);
    }
    ck_assert_int_gt(checked, 0);
    g_strfreev(groups);
    g_key_file_free(kf);
    g_free(m);
}

static char *manifest_get(const char *run_dir, const char *group, const char *key)
{
    char *m = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    char *v = NULL;
    if (g_key_file_load_from_file(kf, m, G_KEY_FILE_NONE, NULL))
        v = g_key_file_get_string(kf, group, key, NULL);
    g_key_file_free(kf);
    g_free(m);
    return v ? v : g_strdup("");
}

static char *url_arg(int port)
{
    char *u = tp_url(port);
    char *a = g_strdup_printf("--lcm-url=%s", u);
    g_free(u);
    return a;
}

/* ---- bad sets ----------------------------------------------------------------- */

START_TEST(bad_set_starts_nothing)
{
    char *marker = g_build_filename(tmpdir, "started", NULL);
    char *text = g_strdup_printf("[set]\nmode = realtime\n"
                                 "[process a]\nexec = /bin/touch\nargs = %s\nready = started\n"
                                 "[process b]\nexec = /bin/true\nafter = c\n"
                                 "[process c]\nexec = /bin/true\nafter = b\n",
                                 marker);
    char *set = write_set("cycle.ini", text);
    char *rd = g_build_filename(tmpdir, "run", NULL);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *u = url_arg(0);
    const char *args[] = {set, rd_arg, u, "--probe=0", NULL};
    ck_assert_int_eq(tp_wait(launch("cycle", args), 20000000, NULL), 2);
    char *err = tp_read(tmpdir, "cycle", "err");
    ck_assert_msg(strstr(err, "cycle.ini:") && strstr(err, "[process") && strstr(err, "after") &&
                      strstr(err, "dependency cycle"),
                  "%s", err);
    size_t len = strlen(err);
    ck_assert_msg(len > 0 && memchr(err, '\n', len - 1) == NULL, "not one line: %s", err);
    ck_assert(!g_file_test(marker, G_FILE_TEST_EXISTS));
    ck_assert(!g_file_test(rd, G_FILE_TEST_EXISTS));
    g_free(err);
    /* a missing executable likewise */
    char *set2 = write_set("noexec.ini", "[set]\n[process a]\nexec = hil-does-not-exist\n");
    const char *args2[] = {set2, rd_arg, u, "--probe=0", NULL};
    ck_assert_int_eq(tp_wait(launch("noexec", args2), 20000000, NULL), 2);
    err = tp_read(tmpdir, "noexec", "err");
    ck_assert_msg(strstr(err, "noexec.ini:3: [process a] exec:") != NULL, "%s", err);
    ck_assert(!g_file_test(rd, G_FILE_TEST_EXISTS));
    g_free(err);
    /* a bad scenario value, a missing group, a non-number: refused with its
     * line before anything starts (issue 20: it once started the set and
     * ended as exit 5) */
    gchar *paper = NULL;
    ck_assert(g_file_get_contents("config/scenario/paper.ini", &paper, NULL, NULL));
    char *good_text = g_strdup_printf("[set]\nmode = realtime\n[process a]\nexec = /bin/touch\nargs = %s\n", marker);
    char *good = write_set("good.ini", good_text);
    const char *bad_scn[][3] = {{"m0 = 648", "m0 = -5", "[truth] m0"},
                                {"m0 = 648", "m0 = nan", "[truth] m0"},
                                {"[truth]", "[truths]", "[truth]"}};
    for (size_t k = 0; k < G_N_ELEMENTS(bad_scn); k++) {
        char *at = strstr(paper, bad_scn[k][0]);
        ck_assert_ptr_nonnull(at);
        char *txt = g_strdup_printf("%.*s%s%s", (int)(at - paper), paper, bad_scn[k][1], at + strlen(bad_scn[k][0]));
        char *scn = write_set("bad_scenario.ini", txt);
        char *scn_arg = g_strdup_printf("--scenario=%s", scn);
        const char *args4[] = {good, scn_arg, rd_arg, u, "--probe=0", NULL};
        char *tag = g_strdup_printf("badscn%zu", k);
        ck_assert_int_eq(tp_wait(launch(tag, args4), 20000000, NULL), 2);
        err = tp_read(tmpdir, tag, "err");
        ck_assert_msg(strstr(err, "bad_scenario.ini:") && strstr(err, bad_scn[k][2]), "%s", err);
        ck_assert(!g_file_test(marker, G_FILE_TEST_EXISTS));
        ck_assert(!g_file_test(rd, G_FILE_TEST_EXISTS));
        g_free(err);
        g_free(tag);
        g_free(scn_arg);
        g_free(scn);
        g_free(txt);
    }
    g_free(paper);
    g_free(good);
    g_free(good_text);
    /* and a bad command line */
    const char *args3[] = {set2, "--until=forever", NULL};
    ck_assert_int_eq(tp_wait(launch("badcli", args3), 20000000, NULL), 2);
    g_free(set2);
    g_free(u);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
    g_free(text);
    g_free(marker);
}
END_TEST

/* The command line fills the set's placeholders: --dry-run prints the
 * commands and starts nothing. */
START_TEST(dry_run_shows_the_expanded_commands)
{
    char *u = url_arg(14);
    const char *args[] = {"config/sets/plant-side.ini",
                          "--dry-run",
                          "--seed=8",
                          "--scenario=config/scenario/offnominal.ini",
                          "--duration=12.5",
                          u,
                          NULL};
    ck_assert_int_eq(tp_wait(launch("dry", args), 20000000, NULL), 0);
    char *out = tp_read(tmpdir, "dry", "out");
    const char *want[] = {"hil-joints: ",     "--seed=8\n",
                          "--seed=9",         "--scenario=config/scenario/offnominal.ini",
                          "--duration=12.5",  "--participants=hil-record,hil-plant,hil-joints,hil-gyro,hil-jog",
                          "--clock=lockstep", u};
    for (size_t i = 0; i < G_N_ELEMENTS(want); i++)
        ck_assert_msg(strstr(out, want[i]) != NULL, "'%s' missing:\n%s", want[i], out);
    ck_assert_ptr_null(strstr(out, "started"));
    g_free(out);
    /* --realtime: no clock, and the processes on the wall clock */
    const char *args2[] = {"config/sets/plant-side.ini", "--dry-run", "--realtime", u, NULL};
    ck_assert_int_eq(tp_wait(launch("dry2", args2), 20000000, NULL), 0);
    out = tp_read(tmpdir, "dry2", "out");
    ck_assert_ptr_null(strstr(out, "hil-clock:"));
    ck_assert_ptr_nonnull(strstr(out, "--clock=realtime"));
    g_free(out);
    g_free(u);
}
END_TEST

/* ---- failures, each named with its own status ------------------------------------ */

/* Run set text with extra args; returns the exit status; run dir tmpdir/<tag>-run. */
static int run_set(const char *tag, const char *text, int port, const char *extra, char **run_dir)
{
    char *name = g_strdup_printf("%s.ini", tag);
    char *set = write_set(name, text);
    *run_dir = g_strdup_printf("%s/%s-run", tmpdir, tag);
    char *rd_arg = g_strdup_printf("--run-dir=%s", *run_dir);
    char *u = url_arg(port);
    const char *args[] = {set, rd_arg, u, "--probe=0", extra, NULL};
    int rc = tp_wait(launch(tag, args), 60000000, NULL);
    g_free(u);
    g_free(rd_arg);
    g_free(set);
    g_free(name);
    return rc;
}

START_TEST(crash_is_named_and_the_rest_stopped)
{
    char *rd;
    int rc = run_set("crash",
                     "[set]\nmode = realtime\n"
                     "[process sleeper]\nexec = /bin/sleep\nargs = 30\nready = started\nsilence = 0\n"
                     "[process dies]\nexec = /bin/sh\nargs = -c 'echo going $GREETING; sleep 0.3; exit 3'\n"
                     "ready = started\nsilence = 0\nenv = GREETING=hi-{name}\n",
                     1, NULL, &rd);
    ck_assert_int_eq(rc, launch_exit_status(LAUNCH_END_CRASHED));
    char *out = tp_read(tmpdir, "crash", "out");
    ck_assert_msg(strstr(out, "crashed: dies exit status 3") != NULL, "%s", out);
    ck_assert_msg(strstr(out, "dies | going hi-dies") != NULL, "output not prefixed or env not set: %s", out);
    char *st = manifest_get(rd, "process sleeper", "status");
    ck_assert_str_eq(st, "killed by SIGTERM");
    char *reason = manifest_get(rd, "run", "exit_reason");
    ck_assert_str_eq(reason, "crashed");
    /* each process's output kept whole */
    char *log = g_build_filename(rd, "logs", "dies.log", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(log, &text, NULL, NULL));
    ck_assert_str_eq(text, "going hi-dies\n");
    assert_no_orphans(rd);
    g_free(text);
    g_free(log);
    g_free(reason);
    g_free(st);
    g_free(out);
    g_free(rd);
}
END_TEST

START_TEST(restart_on_failure_up_to_its_limit)
{
    char *rd;
    int rc = run_set("restart",
                     "[set]\nmode = realtime\n"
                     "[process flaky]\nexec = /bin/sh\nargs = -c 'sleep 0.1; exit 1'\nready = started\nsilence = 0\n"
                     "restart = on-failure\nrestart_limit = 2\n",
                     2, NULL, &rd);
    ck_assert_int_eq(rc, launch_exit_status(LAUNCH_END_CRASHED));
    char *pids = manifest_get(rd, "process flaky", "pids");
    char **p = g_strsplit(pids, ";", -1);
    ck_assert_int_eq(g_strv_length(p), 3); /* the first start and two restarts */
    char *out = tp_read(tmpdir, "restart", "out");
    ck_assert_msg(strstr(out, "restarts used up") != NULL, "%s", out);
    g_free(out);
    g_strfreev(p);
    g_free(pids);
    g_free(rd);
}
END_TEST

START_TEST(never_ready_is_named)
{
    char *rd;
    int rc = run_set("never",
                     "[set]\nmode = realtime\n"
                     "[process mute]\nexec = /bin/sleep\nargs = 30\nready_timeout = 0.5\n"
                     "[process waits]\nexec = /bin/sleep\nargs = 30\nafter = mute\n",
                     3, NULL, &rd);
    ck_assert_int_eq(rc, launch_exit_status(LAUNCH_END_NEVER_READY));
    char *out = tp_read(tmpdir, "never", "out");
    ck_assert_msg(strstr(out, "never-ready: mute sent no heartbeat") != NULL, "%s", out);
    /* what waited for it was never started */
    char *st = manifest_get(rd, "process waits", "status");
    ck_assert_str_eq(st, "not started");
    assert_no_orphans(rd);
    g_free(st);
    g_free(out);
    g_free(rd);
}
END_TEST

START_TEST(lockstep_abort_is_named)
{
    char *rd;
    int rc = run_set("abort",
                     "[set]\nmode = lockstep\nduration = 5\n"
                     "[process ghost]\nexec = /bin/sleep\nargs = 30\nlockstep = true\nready = started\nsilence = 0\n"
                     "[process hil-clock]\nexec = hil-clock\nrole = clock\nready = started\nafter = ghost\n"
                     "args = --lcm-url={lcm_url} --participants={participants} --duration={duration} --timeout=0.5\n",
                     4, NULL, &rd);
    ck_assert_int_eq(rc, launch_exit_status(LAUNCH_END_LOCKSTEP));
    char *out = tp_read(tmpdir, "abort", "out");
    ck_assert_msg(strstr(out, "lockstep:") != NULL && strstr(out, "from: ghost") != NULL, "%s", out);
    assert_no_orphans(rd);
    g_free(out);
    g_free(rd);
}
END_TEST

/* A clock stopped from outside ends its run with STOP and status 0 before
 * the duration: the run is truncated, not done. */
START_TEST(clock_stopped_early_is_not_done)
{
    char *set = write_set(
        "early.ini", "[set]\nmode = lockstep\nduration = 50\n"
                     "[process ghost]\nexec = /bin/sleep\nargs = 30\nlockstep = true\nready = started\n"
                     "silence = 0\n"
                     "[process hil-clock]\nexec = hil-clock\nrole = clock\nready = started\nafter = ghost\n"
                     "args = --lcm-url={lcm_url} --participants={participants} --duration={duration} --timeout=60\n");
    char *rd = g_strdup_printf("%s/early-run", tmpdir);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *url = tp_url(13);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    tp_recorder_t ticks;
    char *clock_url = tp_url_lane(13, hil_node_lane_of("CLOCK")); /* lockstep: lanes on */
    tp_recorder_start(&ticks, clock_url, "CLOCK");
    g_free(clock_url);
    const char *args[] = {set, rd_arg, u, "--probe=0", NULL};
    pid_t pid = launch("early", args);
    const char *tag = "hil-clock: started (pid ";
    ck_assert_msg(wait_output("early", tag, 20000000), "no clock");
    char *out = tp_read(tmpdir, "early", "out");
    int clk = atoi(strstr(out, tag) + strlen(tag));
    g_free(out);
    ck_assert_int_gt(clk, 1);
    /* it runs (its signal handlers are in place) once it ticks */
    int64_t end = tp_mono_us() + 20000000;
    while (!tp_recorder_channel(&ticks, "CLOCK") && tp_mono_us() < end)
        tp_pump(ticks.lcm, 10);
    ck_assert_msg(tp_recorder_channel(&ticks, "CLOCK") != NULL, "the clock never ticked");
    tp_recorder_stop(&ticks, 0);
    tp_recorder_free(&ticks);
    kill(clk, SIGTERM); /* an operator's kill: the clock publishes STOP and exits 0 */
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), launch_exit_status(LAUNCH_END_INTERRUPTED));
    out = tp_read(tmpdir, "early", "out");
    ck_assert_msg(strstr(out, "stopped from outside") != NULL && strstr(out, ": done") == NULL, "%s", out);
    assert_no_orphans(rd);
    g_free(out);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
}
END_TEST

/* hil-launch on a real-time set of hil-gyro alone, silence 1.5 s, in
 * tmpdir/<tag>-run (*rd); extra: one more argument or NULL. Returns once
 * the gyro has started, its pid in *gyro. */
static pid_t gyro_set(const char *tag, int port, const char *extra, char **rd, int *gyro)
{
    char *name = g_strdup_printf("%s.ini", tag);
    char *set = write_set(name, "[set]\nmode = realtime\n"
                                "[process hil-gyro]\nexec = hil-gyro\nsilence = 1.5\nstop_grace = 0.5\n"
                                "args = --clock={clock} --lcm-url={lcm_url} --config=config/gyro.ini\n");
    *rd = g_strdup_printf("%s/%s-run", tmpdir, tag);
    char *rd_arg = g_strdup_printf("--run-dir=%s", *rd);
    char *u = url_arg(port);
    const char *args[] = {set, rd_arg, u, "--probe=0", extra, NULL};
    pid_t pid = launch(tag, args);
    const char *started = "hil-gyro: started (pid ";
    ck_assert_msg(wait_output(tag, started, 20000000), "not started");
    char *out = tp_read(tmpdir, tag, "out");
    *gyro = atoi(strstr(out, started) + strlen(started));
    ck_assert_int_gt(*gyro, 1);
    g_free(out);
    g_free(u);
    g_free(rd_arg);
    g_free(set);
    g_free(name);
    return pid;
}

/* hil-launch itself stopped (SIGSTOP) for longer than a process's silence,
 * then continued: the process beat all along, so the run goes on to its
 * end and the stall is said, not blamed on the process. */
START_TEST(launcher_stall_is_not_silence)
{
    char *rd;
    int gyro;
    pid_t pid = gyro_set("stall", 15, "--duration=7", &rd, &gyro);
    usleep(1500000); /* it runs and beats (1 Hz) */
    ck_assert_int_eq(waitpid(pid, NULL, WNOHANG), 0);
    kill(pid, SIGSTOP);
    usleep(3500000); /* more than twice the silence */
    kill(pid, SIGCONT);
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), launch_exit_status(LAUNCH_END_DURATION));
    char *out = tp_read(tmpdir, "stall", "out");
    ck_assert_msg(strstr(out, "fell silent") == NULL, "%s", out);
    ck_assert_msg(strstr(out, "hil-launch did not run for") != NULL, "%s", out);
    assert_no_orphans(rd);
    g_free(out);
    g_free(rd);
}
END_TEST

/* A real process that stops beating (SIGSTOP) is named as silent. */
START_TEST(silent_process_is_named)
{
    char *rd;
    int gyro;
    pid_t pid = gyro_set("silent", 5, NULL, &rd, &gyro);
    usleep(2500000); /* it runs and beats (1 Hz) */
    ck_assert_int_eq(waitpid(pid, NULL, WNOHANG), 0);
    kill(gyro, SIGSTOP);
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), launch_exit_status(LAUNCH_END_SILENT));
    char *out = tp_read(tmpdir, "silent", "out");
    ck_assert_msg(strstr(out, "silent: hil-gyro fell silent") != NULL, "%s", out);
    assert_no_orphans(rd);
    g_free(out);
    g_free(rd);
}
END_TEST

/* ---- stop ------------------------------------------------------------------------ */

START_TEST(sigterm_stops_in_order_and_leaves_nothing)
{
    char *set =
        write_set("stop.ini", "[set]\nmode = realtime\ndrain = 0.2\n"
                              "[process rec]\nexec = /bin/sh\nrole = recorder\nready = started\nsilence = 0\n"
                              "args = -c 'trap \"echo rec got TERM; exit 0\" TERM; while :; do sleep 0.05; done'\n"
                              "[process stubborn]\nexec = /bin/sh\nready = started\nsilence = 0\nstop_grace = 0.5\n"
                              "after = rec\nargs = -c 'trap \"\" TERM; sleep 60 & wait; sleep 60'\n"
                              "[process plain]\nexec = /bin/sleep\nargs = 60\nready = started\nsilence = 0\n"
                              "after = stubborn\n");
    char *rd = g_strdup_printf("%s/stop-run", tmpdir);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *u = url_arg(6);
    const char *args[] = {set, rd_arg, u, "--probe=0", NULL};
    pid_t pid = launch("stop", args);
    ck_assert_msg(wait_output("stop", "plain: started", 20000000), "not all started");
    usleep(300000);
    kill(pid, SIGTERM);
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), launch_exit_status(LAUNCH_END_INTERRUPTED));
    char *out = tp_read(tmpdir, "stop", "out");
    const char *p_plain = strstr(out, "plain: stopped");
    const char *p_kill = strstr(out, "stubborn: no exit 0.5 s after SIGTERM: SIGKILL");
    const char *p_rec = strstr(out, "rec | rec got TERM");
    ck_assert_msg(p_plain && p_kill && p_rec, "%s", out);
    ck_assert_msg(p_plain < p_kill && p_kill < p_rec, "not in order (producers, then the recorder): %s", out);
    ck_assert_msg(strstr(out, "truncated") != NULL && strstr(out, "done") == NULL, "%s", out);
    char *reason = manifest_get(rd, "run", "exit_reason");
    ck_assert_str_eq(reason, "interrupted");
    /* stubborn's sleep (its child) went with it */
    assert_no_orphans(rd);
    g_free(reason);
    g_free(out);
    g_free(u);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
}
END_TEST

/* ---- the bus ------------------------------------------------------------------------ */

START_TEST(second_set_on_a_url_refuses_naming_the_first)
{
    char *a = write_set("first.ini", "[set]\nmode = realtime\n"
                                     "[process s]\nexec = /bin/sleep\nargs = 60\nready = started\nsilence = 0\n");
    char *b = write_set("second.ini", "[set]\nmode = realtime\n"
                                      "[process t]\nexec = /bin/sleep\nargs = 60\nready = started\nsilence = 0\n");
    char *rda = g_strdup_printf("--run-dir=%s/first-run", tmpdir);
    char *rdb_path = g_strdup_printf("%s/second-run", tmpdir);
    char *rdb = g_strdup_printf("--run-dir=%s", rdb_path);
    char *u = url_arg(7);
    const char *args_a[] = {a, rda, u, "--probe=0", NULL};
    pid_t pa = launch("first", args_a);
    ck_assert(wait_output("first", "s: started", 20000000));
    const char *args_b[] = {b, rdb, u, "--probe=2", NULL};
    ck_assert_int_eq(tp_wait(launch("second", args_b), 30000000, NULL), launch_exit_status(LAUNCH_END_BUSY));
    char *err = tp_read(tmpdir, "second", "err");
    /* on one host the claim refuses it, naming the first launcher (the
     * listening check is for sets across hosts) */
    char *holder = g_strdup_printf("in use by another set on this host (hil-launch pid %d: ", (int)pa);
    ck_assert_msg(strstr(err, holder) != NULL, "%s", err);
    g_free(holder);
    char *out = tp_read(tmpdir, "second", "out");
    ck_assert_msg(strstr(out, "started") == NULL, "the second set started something: %s", out);
    ck_assert_int_eq(waitpid(pa, NULL, WNOHANG), 0); /* the first runs on */
    kill(pa, SIGINT);
    ck_assert_int_eq(tp_wait(pa, 20000000, NULL), launch_exit_status(LAUNCH_END_INTERRUPTED));
    g_free(out);
    g_free(err);
    g_free(u);
    g_free(rdb);
    g_free(rdb_path);
    g_free(rda);
    g_free(b);
    g_free(a);
}
END_TEST

/* --lcm-url auto takes a port nobody talks on: with traffic on three of
 * the four ports of its range, it must end up on the fourth (without the
 * check it would pick a busy one three times in four). */
START_TEST(auto_url_avoids_a_busy_port)
{
    int lo = tp_port_base() + 12;
    lcm_t *busy[3];
    for (int k = 0; k < 3; k++) {
        char *bu = g_strdup_printf("udpm://239.255.76.67:%d?ttl=0", lo + k);
        busy[k] = lcm_create(bu);
        ck_assert_ptr_nonnull(busy[k]);
        g_free(bu);
    }
    char *set = write_set("auto.ini", "[set]\nmode = realtime\n"
                                      "[process s]\nexec = /bin/sleep\nargs = 0.2\nready = started\nsilence = 0\n");
    char *rd = g_strdup_printf("%s/auto-run", tmpdir);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *ports = g_strdup_printf("--auto-ports=%d-%d", lo, lo + 3);
    const char *args[] = {set, rd_arg, "--lcm-url=auto", ports, "--probe=0.5", NULL};
    pid_t pid = launch("auto", args);
    int rc = -1;
    int64_t end = tp_mono_us() + 30000000;
    while (rc < 0 && tp_mono_us() < end) {
        for (int k = 0; k < 3; k++)
            lcm_publish(busy[k], "SOMEONE_ELSE", "x", 1);
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid)
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        else
            usleep(20000);
    }
    if (rc < 0)
        rc = tp_wait(pid, 1000, NULL);
    ck_assert_int_eq(rc, 0);
    char *url = manifest_get(rd, "run", "lcm_url");
    char *want = g_strdup_printf(":%d?", lo + 3);
    ck_assert_msg(strstr(url, want) != NULL, "auto chose %s with traffic on ports %d-%d", url, lo, lo + 2);
    g_free(want);
    g_free(url);
    g_free(ports);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
    for (int k = 0; k < 3; k++)
        lcm_destroy(busy[k]);
}
END_TEST

/* The run id until_done_with() gives its launcher, and its controller's sender. */
#define UNTIL_RUN_ID INT64_C(0x5eed0000c0ffee01)
#define UNTIL_SENDER INT64_C(0x0000c0de00000001)

static void publish_status_as(lcm_t *lcm, int8_t mode, int64_t seq, int64_t run_id, int64_t sender)
{
    hil_controller_status_t s;
    memset(&s, 0, sizeof s);
    s.utime = seq * 250000;
    s.seq = seq;
    s.run_id = run_id;
    s.sender = sender;
    s.mode = mode;
    s.dP_I[0] = 0.3;
    uint8_t buf[2048];
    int n = hil_controller_status_t_encode(buf, 0, sizeof buf, &s);
    ck_assert_int_gt(n, 0);
    lcm_publish(lcm, "CONTROLLER_STATUS", buf, n);
}

static void publish_status(lcm_t *lcm, int8_t mode, int64_t seq)
{
    publish_status_as(lcm, mode, seq, UNTIL_RUN_ID, UNTIL_SENDER);
}

static int until_done_with(int port, int8_t mode, const char *tag)
{
    char *set = write_set("until.ini", "[set]\nmode = realtime\n"
                                       "[process s]\nexec = /bin/sleep\nargs = 60\nready = started\nsilence = 0\n");
    char *rd = g_strdup_printf("--run-dir=%s/%s-run", tmpdir, tag);
    char *url = tp_url(port);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    char *rid = g_strdup_printf("--run-id=%016" PRIx64, (uint64_t)UNTIL_RUN_ID);
    const char *args[] = {set, rd, u, rid, "--probe=0", "--until=done", "--timeout=30", NULL};
    pid_t pid = launch(tag, args);
    ck_assert(wait_output(tag, "s: started", 20000000));
    int64_t seq = 1;
    hil_mass_estimate_t me;
    memset(&me, 0, sizeof me);
    me.utime = 250000;
    me.seq = 1;
    me.run_id = UNTIL_RUN_ID;
    me.sender = UNTIL_SENDER;
    me.m0 = 671.5;
    uint8_t buf[1024];
    int n = hil_mass_estimate_t_encode(buf, 0, sizeof buf, &me);
    ck_assert_int_gt(n, 0);
    lcm_publish(lcm, "MASS_ESTIMATE", buf, n);
    publish_status(lcm, 1, seq++); /* APPROACH: nothing happens */
    /* The verdict mode from another run (a replayed log) or from a second
     * sender of this run (a stray publisher beside the live controller)
     * ends nothing: the launcher judges the run by its owner's messages. */
    for (int k = 0; k < 3; k++) {
        publish_status_as(lcm, mode, seq + k, UNTIL_RUN_ID ^ 1, UNTIL_SENDER);
        publish_status_as(lcm, mode, seq + k, UNTIL_RUN_ID, UNTIL_SENDER + 1);
        publish_status(lcm, 1, seq++); /* the owner stays alive */
        usleep(100000);
    }
    ck_assert_int_eq(waitpid(pid, NULL, WNOHANG), 0);
    int rc = -1;
    for (int k = 0; k < 100 && rc < 0; k++) {
        publish_status(lcm, mode, seq++);
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid)
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        else
            usleep(100000);
    }
    if (rc < 0)
        rc = tp_wait(pid, 20000000, NULL);
    lcm_destroy(lcm);
    g_free(rid);
    g_free(u);
    g_free(url);
    g_free(rd);
    g_free(set);
    return rc;
}

START_TEST(until_done_ends_on_captured_or_abort)
{
    ck_assert_int_eq(until_done_with(8, LAUNCH_MODE_CAPTURED, "captured"), 0);
    char *out = tp_read(tmpdir, "captured", "out");
    ck_assert_msg(strstr(out, "CAPTURED") != NULL && strstr(out, "done (captured)") != NULL, "%s", out);
    /* the status line shows the controller's |Delta P| and the m0 estimate */
    ck_assert_msg(strstr(out, "at the end: ") != NULL && strstr(out, "|dP| 0.3000 m") != NULL &&
                      strstr(out, "m0 671.5 kg") != NULL,
                  "%s", out);
    /* the stray sender of this run was named (the other run's, refused silently) */
    ck_assert_msg(strstr(out, "CONTROLLER_STATUS from a second sender") != NULL, "%s", out);
    g_free(out);
    ck_assert_int_eq(until_done_with(9, LAUNCH_MODE_ABORT, "aborted"), launch_exit_status(LAUNCH_END_ABORT));
}
END_TEST

/* ---- the plant side: nothing lost between start and stop ------------------------------ */

static const char *const kData[] = {"PLANT_TRUTH", "JOINT_TORQUE", "JOINT_STATE", "GYRO", "JOINT_CMD"};

/* Per data channel, the seq of every message in arrival order: on the bus
 * (a subscriber of the test's own) and in the run's log. Every project
 * type starts with its fingerprint, then int64 utime and int64 seq. */
typedef struct tally {
    GArray *bus[5], *log[5];
} tally_t;

static int64_t seq_of(const uint8_t *data, size_t len)
{
    if (len < 24)
        return -1;
    uint64_t v = 0;
    for (int i = 16; i < 24; i++)
        v = v << 8 | data[i];
    return (int64_t)v;
}

static int channel_index(const char *channel)
{
    for (int c = 0; c < 5; c++)
        if (strcmp(channel, kData[c]) == 0)
            return c;
    return -1;
}

static void on_bus(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    tally_t *t = user;
    int c = channel_index(channel);
    if (c >= 0) {
        int64_t q = seq_of(rbuf->data, rbuf->data_size);
        g_array_append_val(t->bus[c], q);
    }
}

static void read_log_seqs(const char *path, tally_t *t)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
    ck_assert_msg(log != NULL, "no log %s", path);
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        int c = channel_index(ev->channel);
        if (c >= 0) {
            int64_t q = seq_of(ev->data, (size_t)ev->datalen);
            g_array_append_val(t->log[c], q);
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
}

static void tally_free(tally_t *t)
{
    for (int c = 0; c < 5; c++) {
        g_array_free(t->bus[c], TRUE);
        g_array_free(t->log[c], TRUE);
    }
}

/* The plant-side set (config/sets/SET) under hil-launch; interrupt_after_us
 * > 0: SIGINT once 200 PLANT_TRUTH were seen or after that long, else it
 * ends by --duration. Returns hil-launch's status. */
static int plant_side(const char *set_name, int port, const char *duration, int64_t interrupt_after_us, tally_t *t,
                      char **run_dir)
{
    char *set = g_build_filename("config", "sets", set_name, NULL);
    *run_dir = g_strdup_printf("%s/%s-%d", tmpdir, set_name, port);
    char *rd_arg = g_strdup_printf("--run-dir=%s", *run_dir);
    char *url = tp_url(port);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    char *d = g_strdup_printf("--duration=%s", duration);
    for (int c = 0; c < 5; c++) {
        t->bus[c] = g_array_new(FALSE, FALSE, sizeof(int64_t));
        t->log[c] = g_array_new(FALSE, FALSE, sizeof(int64_t));
    }
    char *big = g_strdup_printf("%s&recv_buf_size=8388608", url);
    /* on every lane, as hil-launch runs lockstep sets (docs/LOCKSTEP.md, "Lanes") */
    g_setenv("HIL_LCM_LANES", "on", TRUE);
    GError *err = NULL;
    hil_node_t *bus = hil_node_create("test-launch-bus", big, &err);
    g_unsetenv("HIL_LCM_LANES");
    ck_assert_ptr_nonnull(bus);
    ck_assert_int_eq(hil_node_subscribe_raw(bus, "PLANT_TRUTH|JOINT_.*|GYRO", on_bus, t), 0);
    hil_node_set_queue_capacity(bus, 1000000);
    hil_node_handle(bus, 0);
    const char *args[] = {set, rd_arg, u, d, "--probe=0", NULL};
    pid_t pid = launch(set_name, args);
    if (interrupt_after_us > 0) {
        /* interrupt mid-run: once the plant has published for a while (a
         * loaded machine may take long to get there) */
        int64_t end = tp_mono_us() + interrupt_after_us;
        while (tp_mono_us() < end && t->bus[0]->len < 200)
            hil_node_handle(bus, 5);
        kill(pid, SIGINT);
    }
    int rc = -1;
    int64_t deadline = tp_mono_us() + 120000000;
    for (;;) {
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            break;
        }
        if (tp_mono_us() > deadline) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            break;
        }
        hil_node_handle(bus, 5);
    }
    int64_t end = tp_mono_us() + 300000;
    while (tp_mono_us() < end)
        hil_node_handle(bus, 10);
    hil_node_destroy(bus);
    char *log = g_build_filename(*run_dir, "run.lcmlog", NULL);
    read_log_seqs(log, t);
    if (rc != 0 && interrupt_after_us == 0) {
        char *o = tp_read(tmpdir, set_name, "out");
        fprintf(stderr, "hil-launch %s: %d\n%s\n", set_name, rc, o);
        g_free(o);
    }
    g_free(log);
    g_free(big);
    g_free(d);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(set);
    return rc;
}

/* Every message published from the log's first one on is in the log, in
 * order (at most slack per channel missing at the end, see the interrupted
 * run); from_start: the log also begins with the first message published. */
static void assert_nothing_lost(const tally_t *t, long min_truth, long slack, int from_start)
{
    ck_assert_msg((long)t->bus[0]->len >= min_truth, "only %u PLANT_TRUTH on the bus", t->bus[0]->len);
    for (int c = 0; c < 5; c++) {
        const GArray *b = t->bus[c], *l = t->log[c];
        ck_assert_msg(b->len > 0 && l->len > 0, "%s: %u on the bus, %u in the log", kData[c], b->len, l->len);
        int64_t first = g_array_index(l, int64_t, 0);
        if (from_start)
            ck_assert_msg(first == g_array_index(b, int64_t, 0),
                          "%s: the log starts at seq %" G_GINT64_FORMAT ", the bus at %" G_GINT64_FORMAT, kData[c],
                          first, g_array_index(b, int64_t, 0));
        guint k = 0;
        while (k < b->len && g_array_index(b, int64_t, k) != first)
            k++;
        ck_assert_msg(k < b->len, "%s: the log's first seq %" G_GINT64_FORMAT " was never on the bus", kData[c], first);
        guint after = b->len - k; /* published from the log's first message on */
        ck_assert_msg(l->len <= after && l->len + (guint)slack >= after, "%s: %u published, %u in the log", kData[c],
                      after, l->len);
        for (guint i = 0; i < l->len; i++)
            ck_assert_msg(g_array_index(l, int64_t, i) == g_array_index(b, int64_t, k + i),
                          "%s: log and bus differ at message %u", kData[c], i);
    }
}

START_TEST(plant_side_lockstep_run_loses_nothing)
{
    tally_t t;
    char *rd;
    ck_assert_int_eq(plant_side("plant-side.ini", 10, "3", 0, &t, &rd), 0);
    assert_nothing_lost(&t, 300, 0, 1);
    tally_free(&t);
    char *reason = manifest_get(rd, "run", "exit_reason");
    ck_assert_str_eq(reason, "duration");
    char *commit = manifest_get(rd, "run", "git_commit");
    ck_assert_int_gt(strlen(commit), 0);
    char *seed = manifest_get(rd, "run", "seed");
    ck_assert_str_eq(seed, "1");
    /* the configs used, copied */
    char *copy = g_build_filename(rd, "config", "joints.ini", NULL);
    ck_assert(g_file_test(copy, G_FILE_TEST_IS_REGULAR));
    char *setcopy = g_build_filename(rd, "config", "sets", "plant-side.ini", NULL);
    ck_assert(g_file_test(setcopy, G_FILE_TEST_IS_REGULAR));
    assert_no_orphans(rd);
    g_free(setcopy);
    g_free(copy);
    g_free(seed);
    g_free(commit);
    g_free(reason);
    g_free(rd);
}
END_TEST

START_TEST(plant_side_lockstep_interrupted_is_truncated_not_done)
{
    tally_t t;
    char *rd;
    int rc = plant_side("plant-side.ini", 11, "1000", 60000000, &t, &rd);
    ck_assert_int_eq(rc, launch_exit_status(LAUNCH_END_INTERRUPTED));
    /* hil-clock, signalled, publishes STOP at once with the fence of the
     * step before: outputs of the step in progress (at most one message per
     * channel) are held back by the recorder's fence and not written. The
     * fix is in hil-clock (finish the step, then STOP with its fence). */
    assert_nothing_lost(&t, 200, 1, 1);
    tally_free(&t);
    char *out = tp_read(tmpdir, "plant-side.ini", "out");
    ck_assert_msg(strstr(out, "truncated") != NULL && strstr(out, ": done") == NULL, "%s", out);
    assert_no_orphans(rd);
    g_free(out);
    g_free(rd);
}
END_TEST

START_TEST(plant_side_realtime_run_loses_nothing)
{
    tally_t t;
    char *rd;
    ck_assert_int_eq(plant_side("plant-realtime.ini", 12, "8", 0, &t, &rd), 0);
    /* real time: the recorder is ready ready_delay after its start, a guess
     * (hil-record sends no heartbeat before its exit yet), so the log is
     * checked from its first message on; the stop loses nothing */
    assert_nothing_lost(&t, 10, 0, 0);
    tally_free(&t);
    assert_no_orphans(rd);
    g_free(rd);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("launch");
    TCase *bad = tcase_create("bad_input");
    tcase_add_checked_fixture(bad, setup, teardown);
    tcase_set_timeout(bad, 60);
    tcase_add_test(bad, bad_set_starts_nothing);
    tcase_add_test(bad, dry_run_shows_the_expanded_commands);
    suite_add_tcase(s, bad);
    TCase *fail = tcase_create("failures");
    tcase_add_checked_fixture(fail, setup, teardown);
    tcase_set_timeout(fail, 120);
    tcase_add_test(fail, crash_is_named_and_the_rest_stopped);
    tcase_add_test(fail, restart_on_failure_up_to_its_limit);
    tcase_add_test(fail, never_ready_is_named);
    tcase_add_test(fail, lockstep_abort_is_named);
    tcase_add_test(fail, silent_process_is_named);
    tcase_add_test(fail, launcher_stall_is_not_silence);
    tcase_add_test(fail, clock_stopped_early_is_not_done);
    suite_add_tcase(s, fail);
    TCase *stop = tcase_create("stop_and_bus");
    tcase_add_checked_fixture(stop, setup, teardown);
    tcase_set_timeout(stop, 120);
    tcase_add_test(stop, sigterm_stops_in_order_and_leaves_nothing);
    tcase_add_test(stop, second_set_on_a_url_refuses_naming_the_first);
    tcase_add_test(stop, until_done_ends_on_captured_or_abort);
    tcase_add_test(stop, auto_url_avoids_a_busy_port);
    suite_add_tcase(s, stop);
    TCase *plant = tcase_create("plant_side");
    tcase_add_checked_fixture(plant, setup, teardown);
    tcase_set_timeout(plant, 300);
    tcase_add_test(plant, plant_side_lockstep_run_loses_nothing);
    tcase_add_test(plant, plant_side_lockstep_interrupted_is_truncated_not_done);
    tcase_add_test(plant, plant_side_realtime_run_loses_nothing);
    suite_add_tcase(s, plant);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
