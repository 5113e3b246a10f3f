/* hil-launch's pure core (launch/launch.h): exit statuses, --until done,
 * health from heartbeat times, stop order, run directories that two runs
 * in one second never share, the status line; and the end-of-run judge
 * (launch/launch_judge.h), rule by rule. No processes, no bus. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <signal.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hil/hil_controller_status_t.h"
#include "launch/launch.h"
#include "launch/launch_judge.h"

START_TEST(exit_statuses_are_distinct_per_failure)
{
    /* success ends are 0; every failure has a status of its own */
    ck_assert_int_eq(launch_exit_status(LAUNCH_END_DONE), 0);
    ck_assert_int_eq(launch_exit_status(LAUNCH_END_DURATION), 0);
    ck_assert_int_eq(launch_exit_status(LAUNCH_END_FINISHED), 0);
    launch_end_t fail[] = {LAUNCH_END_ABORT,  LAUNCH_END_TIMEOUT,     LAUNCH_END_CRASHED,
                           LAUNCH_END_SILENT, LAUNCH_END_NEVER_READY, LAUNCH_END_LOCKSTEP,
                           LAUNCH_END_BUSY,   LAUNCH_END_INTERRUPTED, LAUNCH_END_FAILURE};
    for (size_t i = 0; i < G_N_ELEMENTS(fail); i++) {
        int st = launch_exit_status(fail[i]);
        ck_assert_msg(st != 0 && st != 2, "%s: %d", launch_end_name(fail[i]), st);
        for (size_t j = 0; j < i; j++)
            ck_assert_msg(st != launch_exit_status(fail[j]), "%s and %s share %d", launch_end_name(fail[i]),
                          launch_end_name(fail[j]), st);
    }
    /* Ctrl-C is never "done" */
    ck_assert_int_ne(launch_exit_status(LAUNCH_END_INTERRUPTED), 0);
    /* the --help table lists every status */
    char *t = launch_exit_table();
    for (size_t i = 0; i < G_N_ELEMENTS(fail); i++)
        ck_assert_msg(strstr(t, launch_end_name(fail[i])) != NULL, "%s not in the table", launch_end_name(fail[i]));
    g_free(t);
}
END_TEST

START_TEST(until_done_reads_the_controller_mode)
{
    ck_assert_int_eq(launch_until_done(LAUNCH_MODE_CAPTURED), LAUNCH_END_DONE);
    ck_assert_int_eq(launch_until_done(LAUNCH_MODE_ABORT), LAUNCH_END_ABORT);
    for (int m = 0; m < 2; m++) /* WAIT, APPROACH */
        ck_assert_int_eq(launch_until_done(m), LAUNCH_END_NONE);
    ck_assert_int_eq(launch_until_done(3), LAUNCH_END_NONE); /* SAFE: the run goes on */
    /* the first cause stays */
    ck_assert_int_eq(launch_end_merge(LAUNCH_END_CRASHED, LAUNCH_END_INTERRUPTED), LAUNCH_END_CRASHED);
    ck_assert_int_eq(launch_end_merge(LAUNCH_END_NONE, LAUNCH_END_SILENT), LAUNCH_END_SILENT);
}
END_TEST

START_TEST(health_from_heartbeats)
{
    hil_set_proc_t p = {.ready = HIL_SET_READY_HEARTBEAT, .ready_timeout_s = 2.0, .silence_s = 3.0};
    launch_watch_t w = {.started_us = 1000000, .running = 1};
    ck_assert_int_eq(launch_health(&p, &w, 2000000), LAUNCH_HEALTH_STARTING);
    ck_assert_int_eq(launch_health(&p, &w, 3000001), LAUNCH_HEALTH_NEVER_READY);
    w.first_hb_us = w.last_hb_us = 2500000;
    ck_assert_int_eq(launch_health(&p, &w, 5000000), LAUNCH_HEALTH_OK);
    ck_assert_int_eq(launch_health(&p, &w, 5500001), LAUNCH_HEALTH_SILENT);
    w.last_hb_us = 5400000; /* it beat again */
    ck_assert_int_eq(launch_health(&p, &w, 5500001), LAUNCH_HEALTH_OK);
    w.running = 0;
    ck_assert_int_eq(launch_health(&p, &w, 5500001), LAUNCH_HEALTH_EXITED);
    /* ready = started, silence 0: only alive or dead */
    hil_set_proc_t q = {.ready = HIL_SET_READY_STARTED, .ready_timeout_s = 2.0, .silence_s = 0};
    launch_watch_t v = {.started_us = 0, .running = 1};
    ck_assert_int_eq(launch_health(&q, &v, 100000000), LAUNCH_HEALTH_UNWATCHED);
    /* ready = started but watched once it beats (a lockstep participant) */
    q.silence_s = 1.0;
    ck_assert_int_eq(launch_health(&q, &v, 100000000), LAUNCH_HEALTH_STARTING);
    v.first_hb_us = v.last_hb_us = 100000000;
    ck_assert_int_eq(launch_health(&q, &v, 101500000), LAUNCH_HEALTH_SILENT);
    /* a lockstep participant on a slow run: 5 s of wall without a beat, but
     * simulated time moved only 0.5 s: not silent; once it moves on by more
     * than the silence without a beat from it, silent */
    launch_watch_t ls = {.started_us = 0,
                         .running = 1,
                         .sim_paced = 1,
                         .first_hb_us = 1000000,
                         .last_hb_us = 1000000,
                         .sim_last_hb_s = 10.0,
                         .sim_now_s = 10.5};
    ck_assert_int_eq(launch_health(&q, &ls, 6000000), LAUNCH_HEALTH_OK);
    ls.sim_now_s = 11.2;
    ck_assert_int_eq(launch_health(&q, &ls, 6000000), LAUNCH_HEALTH_SILENT);
    ck_assert_int_eq(launch_health(&q, &ls, 1500000), LAUNCH_HEALTH_OK); /* and the wall gap counts too */
}
END_TEST

START_TEST(stop_order_clock_safe_first_producers_recorder_last)
{
    hil_set_proc_t procs[] = {
        {.name = "rec", .role = HIL_SET_ROLE_RECORDER, .selected = 1},
        {.name = "plant", .selected = 1},
        {.name = "rig", .selected = 1},
        {.name = "ctl", .selected = 1},
        {.name = "cam", .selected = 0},
        {.name = "clock", .role = HIL_SET_ROLE_CLOCK, .selected = 1},
    };
    char *safe[] = {"rig", "plant", NULL};
    hil_set_t set = {.n = 6, .procs = procs, .safe_first = safe};
    int order[6];
    int n = launch_stop_order(&set, order);
    ck_assert_int_eq(n, 5); /* cam is not selected */
    const char *want[] = {"clock", "rig", "plant", "ctl", "rec"};
    for (int i = 0; i < n; i++)
        ck_assert_str_eq(procs[order[i]].name, want[i]);
    /* without safe_first: reverse start order */
    set.safe_first = NULL;
    n = launch_stop_order(&set, order);
    const char *want2[] = {"clock", "ctl", "rig", "plant", "rec"};
    for (int i = 0; i < n; i++)
        ck_assert_str_eq(procs[order[i]].name, want2[i]);
    procs[3].selected = 0;
    n = launch_stop_order(&set, order);
    ck_assert_int_eq(n, 4);
    ck_assert_str_eq(procs[order[n - 1]].name, "rec");
}
END_TEST

/* The ordered stop, step by step: the clock first and a settle for the
 * participants to end on its STOP, a process that ignores its signal
 * killed after its grace, the recorder last after the drain. */
START_TEST(stopper_walks_the_order_with_drain_grace_and_kill)
{
    hil_set_proc_t procs[] = {
        {.name = "rec", .role = HIL_SET_ROLE_RECORDER, .selected = 1, .stop_grace_s = 1.0},
        {.name = "plant", .selected = 1, .stop_grace_s = 1.0},
        {.name = "stubborn", .selected = 1, .stop_grace_s = 1.0},
        {.name = "clock", .role = HIL_SET_ROLE_CLOCK, .selected = 1, .stop_grace_s = 1.0},
    };
    hil_set_t set = {.n = 4, .procs = procs, .drain_s = 0.5};
    launch_stopper_t st;
    launch_stopper_init(&st, &set);
    int run[4] = {1, 1, 1, 1};
    int who = -1;
    ck_assert_int_eq(launch_stopper_next(&st, run, 0, &who), LAUNCH_STOP_SIGNAL);
    ck_assert_int_eq(who, 3); /* the clock */
    ck_assert_int_eq(launch_stopper_next(&st, run, 0, &who), LAUNCH_STOP_WAIT);
    run[3] = 0; /* the clock ended (its STOP went out) */
    ck_assert_int_eq(launch_stopper_next(&st, run, 100000, &who), LAUNCH_STOP_WAIT);
    run[1] = 0; /* the plant ended on the STOP */
    ck_assert_int_eq(launch_stopper_next(&st, run, 300000, &who), LAUNCH_STOP_WAIT);
    ck_assert_int_eq(launch_stopper_next(&st, run, 1000000, &who), LAUNCH_STOP_WAIT); /* settle: 1 s */
    ck_assert_int_eq(launch_stopper_next(&st, run, 1200000, &who), LAUNCH_STOP_SIGNAL);
    ck_assert_int_eq(who, 2); /* stubborn; the plant, gone, is skipped */
    ck_assert_int_eq(launch_stopper_next(&st, run, 2100000, &who), LAUNCH_STOP_WAIT);
    ck_assert_int_eq(launch_stopper_next(&st, run, 2300000, &who), LAUNCH_STOP_KILL);
    ck_assert_int_eq(who, 2);
    ck_assert_int_eq(launch_stopper_next(&st, run, 2300000, &who), LAUNCH_STOP_WAIT);
    run[2] = 0;
    ck_assert_int_eq(launch_stopper_next(&st, run, 2400000, &who), LAUNCH_STOP_WAIT); /* the drain */
    ck_assert_int_eq(launch_stopper_next(&st, run, 2800000, &who), LAUNCH_STOP_WAIT);
    ck_assert_int_eq(launch_stopper_next(&st, run, 2950000, &who), LAUNCH_STOP_SIGNAL);
    ck_assert_int_eq(who, 0); /* the recorder, last */
    run[0] = 0;
    ck_assert_int_eq(launch_stopper_next(&st, run, 3000000, &who), LAUNCH_STOP_DONE);
    launch_stopper_clear(&st);

    /* a recorder that ends by itself during the drain is not signalled */
    int run2[4] = {1, 0, 0, 0};
    launch_stopper_init(&st, &set);
    ck_assert_int_eq(launch_stopper_next(&st, run2, 0, &who), LAUNCH_STOP_WAIT);
    run2[0] = 0;
    ck_assert_int_eq(launch_stopper_next(&st, run2, 100000, &who), LAUNCH_STOP_DONE);
    launch_stopper_clear(&st);
}
END_TEST

START_TEST(heartbeats_of_the_same_set_on_other_hosts_are_no_collision)
{
    hil_set_proc_t procs[] = {{.name = "hil-plant", .selected = 1}, {.name = "hil-camera", .selected = 0}};
    hil_set_t set = {.name = "capture", .n = 2, .procs = procs};
    char *mine = launch_detail("capture", "camera", "runs/x");
    char *other_set = launch_detail("capture-bench", "camera", "runs/y");
    char *other_set2 = launch_detail("plant-side", NULL, "runs/z");
    /* one host's part: the set's other processes and launchers are expected */
    ck_assert(launch_heartbeat_same_set(&set, "plant", "hil-camera", ""));
    ck_assert(launch_heartbeat_same_set(&set, "plant", "hil-launch", mine));
    /* a process this host runs itself, a stranger, another set: a collision */
    ck_assert(!launch_heartbeat_same_set(&set, "plant", "hil-plant", ""));
    ck_assert(!launch_heartbeat_same_set(&set, "plant", "hil-gyro", ""));
    ck_assert(!launch_heartbeat_same_set(&set, "plant", "hil-launch", other_set)); /* a name prefix is not the name */
    ck_assert(!launch_heartbeat_same_set(&set, "plant", "hil-launch", other_set2));
    /* the whole set here: every heartbeat not ours is another set's */
    ck_assert(!launch_heartbeat_same_set(&set, NULL, "hil-camera", ""));
    ck_assert(!launch_heartbeat_same_set(&set, NULL, "hil-launch", mine));
    g_free(mine);
    g_free(other_set);
    g_free(other_set2);
}
END_TEST

START_TEST(run_dirs_of_one_second_differ)
{
    char *parent = g_dir_make_tmp("hil-test-rundir-XXXXXX", NULL);
    GDateTime *t = g_date_time_new_utc(2026, 12, 13, 21, 40, 5.0);
    GError *err = NULL;
    char *a = launch_run_dir_create(parent, t, &err);
    char *b = launch_run_dir_create(parent, t, &err);
    char *c = launch_run_dir_create(parent, t, &err);
    ck_assert_ptr_nonnull(a);
    ck_assert_ptr_nonnull(b);
    ck_assert_ptr_nonnull(c);
    ck_assert_str_ne(a, b);
    ck_assert_str_ne(b, c);
    ck_assert(g_str_has_suffix(a, "20261213-214005"));
    ck_assert(g_str_has_suffix(b, "20261213-214005-2"));
    ck_assert(g_file_test(c, G_FILE_TEST_IS_DIR));
    g_rmdir(a);
    g_rmdir(b);
    g_rmdir(c);
    /* a parent that cannot be made is an error, not a crash */
    char *file = g_build_filename(parent, "f", NULL);
    g_file_set_contents(file, "x", 1, NULL);
    char *sub = g_build_filename(file, "runs", NULL);
    ck_assert_ptr_null(launch_run_dir_create(sub, t, &err));
    ck_assert_ptr_nonnull(err);
    g_clear_error(&err);
    g_unlink(file);
    g_free(sub);
    g_free(file);
    g_free(a);
    g_free(b);
    g_free(c);
    g_date_time_unref(t);
    g_rmdir(parent);
    g_free(parent);
}
END_TEST

/* The run directory keeps a copy of every config file a process was
 * given, and nothing else. */
START_TEST(config_files_given_are_copied)
{
    char *base = g_dir_make_tmp("hil-test-copy-XXXXXX", NULL);
    char *run = g_build_filename(base, "run", NULL);
    char *src_dir = g_build_filename(base, "config", "jog", NULL);
    ck_assert_int_eq(g_mkdir_with_parents(src_dir, 0755), 0);
    ck_assert_int_eq(g_mkdir_with_parents(run, 0755), 0);
    char *cfg = g_build_filename(src_dir, "step.ini", NULL);
    ck_assert(g_file_set_contents(cfg, "[profile]\nduration = 3\n", -1, NULL));
    char *out_in_run = g_build_filename(run, "run.lcmlog", NULL);
    char *opt = g_strdup_printf("--config=%s", cfg);
    char *out_opt = g_strdup_printf("--out=%s", out_in_run);
    ck_assert(g_file_set_contents(out_in_run, "x", 1, NULL));
    char *args[] = {"--clock=lockstep", opt, out_opt, "/bin/sh", "--seed=3", "no-such-file.ini", NULL};
    GError *err = NULL;
    ck_assert_int_eq(launch_copy_configs(run, args, &err), 1);   /* the profile only */
    char *copy = g_build_filename(run, "config", cfg + 1, NULL); /* absolute: the leading / dropped */
    char *text = NULL;
    ck_assert_msg(g_file_get_contents(copy, &text, NULL, NULL), "no copy at %s", copy);
    ck_assert_str_eq(text, "[profile]\nduration = 3\n");
    ck_assert_int_eq(launch_copy_configs(run, args, &err), 0); /* there already */
    /* a relative config/ path keeps its place under run/config/ */
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(base), 0);
    ck_assert_int_eq(launch_copy_file("run", "config/jog/step.ini", &err), 1);
    ck_assert(g_file_test("run/config/jog/step.ini", G_FILE_TEST_IS_REGULAR));
    ck_assert_int_eq(launch_copy_file("run", "config/jog/none.ini", &err), -1);
    ck_assert_ptr_nonnull(err);
    g_clear_error(&err);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
    g_free(text);
    g_free(copy);
    g_free(out_opt);
    g_free(opt);
    g_free(out_in_run);
    g_free(cfg);
    g_free(src_dir);
    g_free(run);
    char *rm[] = {"rm", "-rf", base, NULL};
    ck_assert(g_spawn_sync(NULL, rm, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, NULL, NULL, NULL, NULL));
    g_free(base);
}
END_TEST

START_TEST(status_line_shows_what_is_known)
{
    const char *names[] = {"hil-plant", "hil-camera"};
    launch_health_t h[] = {LAUNCH_HEALTH_OK, LAUNCH_HEALTH_SILENT};
    launch_status_t s = {
        .sim_s = 12.34, .rtf = 28.04, .dP_m = 0.41234, .m0_kg = 671.25, .n = 2, .names = names, .health = h};
    char *line = launch_status_format(&s);
    ck_assert_ptr_nonnull(strstr(line, "t 12.3 s"));
    ck_assert_ptr_nonnull(strstr(line, "RTF 28.0"));
    ck_assert_ptr_nonnull(strstr(line, "|dP| 0.4123 m"));
    ck_assert_ptr_nonnull(strstr(line, "m0 671.2 kg"));
    ck_assert_ptr_nonnull(strstr(line, "plant:ok"));
    ck_assert_ptr_nonnull(strstr(line, "camera:silent"));
    ck_assert_ptr_null(strchr(line, '\n'));
    g_free(line);
    s.dP_m = NAN;
    s.m0_kg = NAN;
    line = launch_status_format(&s);
    ck_assert_ptr_nonnull(strstr(line, "|dP| -"));
    ck_assert_ptr_nonnull(strstr(line, "m0 -"));
    g_free(line);
    /* a held controller's zeros are no distance; commanding, its |Delta P| */
    const double dP[3] = {0.3, 0.0, 0.4}, zero[3] = {0, 0, 0};
    ck_assert_double_eq_tol(launch_status_dP(HIL_CONTROLLER_STATUS_T_MODE_APPROACH, dP), 0.5, 1e-15);
    ck_assert_double_eq_tol(launch_status_dP(HIL_CONTROLLER_STATUS_T_MODE_CAPTURED, dP), 0.5, 1e-15);
    ck_assert(isnan(launch_status_dP(HIL_CONTROLLER_STATUS_T_MODE_SAFE, zero)));
    ck_assert(isnan(launch_status_dP(HIL_CONTROLLER_STATUS_T_MODE_WAIT, zero)));
    ck_assert(isnan(launch_status_dP(HIL_CONTROLLER_STATUS_T_MODE_ABORT, dP)));
}
END_TEST

/* ---- the end-of-run judge ---------------------------------------------------- */

#define NOW_US 100000000 /* 100 s on the launcher's clock */

static const hil_set_proc_t kPlant = {
    .name = "hil-plant", .ready = HIL_SET_READY_HEARTBEAT, .ready_timeout_s = 2.0, .silence_s = 3.0};

/* hil-clock: watched only for being alive */
static const hil_set_proc_t kClock = {.name = "hil-clock", .ready = HIL_SET_READY_STARTED};

/* A lockstep run at t = 5 s of 20: q[0] beating, q[1] (the clock) running,
 * nothing ending it. */
static void judge_base(launch_judge_in_t *in, launch_judge_proc_t *q)
{
    q[1] = (launch_judge_proc_t){.p = &kClock, .w = {.started_us = NOW_US - 10000000, .running = 1}, .running = 1};
    q[0] = (launch_judge_proc_t){.p = &kPlant,
                                 .w = {.started_us = NOW_US - 10000000,
                                       .first_hb_us = NOW_US - 9000000,
                                       .last_hb_us = NOW_US - 100000,
                                       .running = 1},
                                 .running = 1};
    *in = (launch_judge_in_t){.now_us = NOW_US,
                              .t0_us = NOW_US - 10000000,
                              .mode = HIL_SET_LOCKSTEP,
                              .duration_arg = "20",
                              .sim_s = 5.0,
                              .pending = LAUNCH_END_NONE,
                              .n = 2,
                              .procs = q};
}

/* The judge's end for in, its detail checked to hold want (NULL: no end). */
static void judge_expect(const launch_judge_in_t *in, launch_end_t end, const char *want)
{
    char *detail = NULL;
    launch_end_t e = launch_judge(in, &detail);
    ck_assert_msg(e == end, "ended %s, expected %s (%s)", launch_end_name(e), launch_end_name(end),
                  detail ? detail : "no detail");
    if (want)
        ck_assert_msg(detail && strstr(detail, want), "detail '%s' lacks '%s'", detail ? detail : "", want);
    else
        ck_assert_ptr_null(detail);
    g_free(detail);
}

START_TEST(judge_nothing_ends_a_healthy_run)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    judge_expect(&in, LAUNCH_END_NONE, NULL);
}
END_TEST

START_TEST(judge_a_clock_that_failed)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    /* exit 2 is the clock's abort: judged only once its ABORT had time to be seen */
    in.clock_status = W_EXITCODE(2, 0);
    in.clock_ended_us = NOW_US - LAUNCH_CRASH_JUDGE_US / 2;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    in.clock_ended_us = NOW_US - LAUNCH_CRASH_JUDGE_US - 1;
    judge_expect(&in, LAUNCH_END_LOCKSTEP, "the clock aborted the lockstep run (exit status 2;");
    /* another non-zero exit is a crash, unless an ABORT tick was seen */
    in.clock_status = W_EXITCODE(1, 0);
    judge_expect(&in, LAUNCH_END_CRASHED, "the clock exit status 1");
    in.clock_aborted = 1;
    judge_expect(&in, LAUNCH_END_LOCKSTEP, "the clock aborted the lockstep run (exit status 1;");
    in.clock_aborted = 0;
    in.clock_status = SIGKILL;
    judge_expect(&in, LAUNCH_END_CRASHED, "the clock killed by SIGKILL");
}
END_TEST

START_TEST(judge_a_clock_that_stopped)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    in.clock_status = 0;
    /* at the duration: ended at once */
    in.clock_ended_us = NOW_US - 1000;
    in.sim_s = 20.0 - 0.5e-3;
    judge_expect(&in, LAUNCH_END_DURATION, "20 simulated s done");
    in.until_done = 1;
    judge_expect(&in, LAUNCH_END_TIMEOUT, "the duration (20 s) ran out before the controller's CAPTURED or ABORT");
    /* a verdict not acted on yet wins over the duration */
    in.pending = LAUNCH_END_DONE;
    in.pending_sim_s = 19.95;
    judge_expect(&in, LAUNCH_END_DONE, "the controller reported CAPTURED at t=19.950 s");
    in.pending = LAUNCH_END_ABORT;
    judge_expect(&in, LAUNCH_END_ABORT, "the controller reported ABORT at t=19.950 s");
    in.pending = LAUNCH_END_NONE;
    /* before the duration: stopped from outside, once that is sure */
    in.sim_s = 5.0;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    in.clock_ended_us = NOW_US - LAUNCH_CRASH_JUDGE_US - 1;
    judge_expect(&in, LAUNCH_END_INTERRUPTED, "the clock was stopped from outside at t=5.000 s, before 20 s");
    in.sim_s = NAN;
    judge_expect(&in, LAUNCH_END_INTERRUPTED, "at t=0.000 s");
}
END_TEST

START_TEST(judge_a_crashed_lockstep_participant)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    q[0].running = 0;
    q[0].w.running = 0;
    q[0].status = W_EXITCODE(1, 0);
    q[0].crashed_at_us = NOW_US - LAUNCH_CRASH_JUDGE_US / 2;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    q[0].crashed_at_us = NOW_US - LAUNCH_CRASH_JUDGE_US - 1;
    judge_expect(&in, LAUNCH_END_CRASHED, "hil-plant exit status 1");
    in.clock_aborted = 1; /* a consequence of the clock's ABORT */
    judge_expect(&in, LAUNCH_END_LOCKSTEP, "the clock aborted the run (hil-plant then exit status 1)");
}
END_TEST

START_TEST(judge_heartbeats_never_ready_and_silent)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    q[0].w.first_hb_us = q[0].w.last_hb_us = 0;
    q[0].w.started_us = NOW_US - 2500000;
    judge_expect(&in, LAUNCH_END_NEVER_READY, "hil-plant sent no heartbeat within 2.0 s of its start");
    judge_base(&in, q);
    q[0].w.last_hb_us = NOW_US - 3500000;
    judge_expect(&in, LAUNCH_END_SILENT, "hil-plant fell silent: no heartbeat for 3.5 s");
    /* only a running process is watched */
    q[0].running = 0;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
}
END_TEST

START_TEST(judge_wall_timeout_and_realtime_duration)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    in.timeout_s = 12.0;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    in.t0_us = NOW_US - 12000001;
    judge_expect(&in, LAUNCH_END_TIMEOUT, "--timeout 12.0 s (wall) passed");
    in.t0_us = 0; /* nothing started yet */
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    judge_base(&in, q);
    in.duration_s = 9.5;
    judge_expect(&in, LAUNCH_END_NONE, NULL); /* lockstep: the clock's STOP ends it */
    in.mode = HIL_SET_REALTIME;
    judge_expect(&in, LAUNCH_END_DURATION, "9.5 s done");
    in.until_done = 1;
    judge_expect(&in, LAUNCH_END_TIMEOUT, "9.5 s done");
    in.duration_s = 10.5;
    judge_expect(&in, LAUNCH_END_NONE, NULL);
}
END_TEST

START_TEST(judge_every_process_ended_by_itself)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    for (int i = 0; i < 2; i++)
        q[i].running = q[i].w.running = 0;
    judge_expect(&in, LAUNCH_END_FINISHED, "every process ended by itself");
    q[0].pending = 1; /* a restart to come */
    judge_expect(&in, LAUNCH_END_NONE, NULL);
    q[0].pending = 0;
    in.clock_ended_us = NOW_US - 1000; /* the clock's end is judged by its own rules */
    judge_expect(&in, LAUNCH_END_NONE, NULL);
}
END_TEST

START_TEST(judge_the_first_rule_wins)
{
    launch_judge_in_t in;
    launch_judge_proc_t q[2];
    judge_base(&in, q);
    /* the clock's failure before a silent process */
    q[0].w.last_hb_us = NOW_US - 3500000;
    in.clock_status = W_EXITCODE(1, 0);
    in.clock_ended_us = NOW_US - LAUNCH_CRASH_JUDGE_US - 1;
    judge_expect(&in, LAUNCH_END_CRASHED, "the clock exit status 1");
    /* a silent process before the wall timeout */
    in.clock_ended_us = 0;
    in.timeout_s = 1.0;
    judge_expect(&in, LAUNCH_END_SILENT, "hil-plant fell silent");
    /* the wall timeout before the realtime duration */
    judge_base(&in, q);
    in.mode = HIL_SET_REALTIME;
    in.timeout_s = 1.0;
    in.duration_s = 1.0;
    judge_expect(&in, LAUNCH_END_TIMEOUT, "--timeout 1.0 s (wall) passed");
}
END_TEST

int main(void)
{
    Suite *s = suite_create("launch_core");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, exit_statuses_are_distinct_per_failure);
    tcase_add_test(tc, until_done_reads_the_controller_mode);
    tcase_add_test(tc, health_from_heartbeats);
    tcase_add_test(tc, stop_order_clock_safe_first_producers_recorder_last);
    tcase_add_test(tc, stopper_walks_the_order_with_drain_grace_and_kill);
    tcase_add_test(tc, heartbeats_of_the_same_set_on_other_hosts_are_no_collision);
    tcase_add_test(tc, run_dirs_of_one_second_differ);
    tcase_add_test(tc, config_files_given_are_copied);
    tcase_add_test(tc, status_line_shows_what_is_known);
    tcase_add_test(tc, judge_nothing_ends_a_healthy_run);
    tcase_add_test(tc, judge_a_clock_that_failed);
    tcase_add_test(tc, judge_a_clock_that_stopped);
    tcase_add_test(tc, judge_a_crashed_lockstep_participant);
    tcase_add_test(tc, judge_heartbeats_never_ready_and_silent);
    tcase_add_test(tc, judge_wall_timeout_and_realtime_duration);
    tcase_add_test(tc, judge_every_process_ended_by_itself);
    tcase_add_test(tc, judge_the_first_rule_wins);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
