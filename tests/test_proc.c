/* The process skeleton (common/hil_proc.h), in-process on memq://: the
 * order of the callbacks, the loop's due times, the table's subscriptions,
 * exit statuses by path (clean end, failure, bad command line, bad
 * config, signal), teardown on every path (callbacks called once, option
 * strings freed; LeakSanitizer checks the rest), the parsed hook (a tool's
 * own checks, the arguments after the options, a one-shot job, another
 * URL), the bus-driven loop (poll: no clock) and the config helper. */
#include <check.h>
#include <math.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <signal.h>
#include <string.h>

#include "common/hil_proc.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "tests/testrand.h"

#define MAX_EXTRA_STEPS 1000

typedef struct app {
    gchar *str_opt; /* --str */
    gint64 steps_wanted;
    gint64 fail_at, stop_at; /* step numbers (1-based); 0: never */
    gint64 period_us;
    int configure_rc, connect_rc, finish_override;
    /* the parsed hook: ends the run with parsed_rc (else HIL_PROC_CONTINUE), with an error message; a URL */
    int parsed_end, parsed_rc, parsed_err;
    const char *parsed_url;
    int polls_wanted, poll_fail_at, poll_stop_at; /* poll mode (no step): polls before it says done */

    int n_parsed, n_configure, n_connect, n_finish, n_destroy, finish_status;
    int configure_after_parsed, node_in_parsed, nargs;
    char arg0[64];
    int64_t polls, poll_now_ok, poll_no_clock;
    int seen_node_in_configure, seen_node_in_connect;
    char str_seen[64];
    int64_t steps, nowlist_ok, prev_now;
    int64_t received, last_seq, out_seq;
    int bad_every; /* step k publishes a NaN command on TEST_BAD when k % bad_every == 0 (0: never) */
    int64_t bad_sent, bad_seq, hb_seen, hb_nonfinite_max, hb_first_state;
} app_t;

static hil_reject_t on_in(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    app_t *a = user;
    if (m->seq != a->last_seq + 1)
        return HIL_REJECT_REORDER;
    a->last_seq = m->seq;
    a->received++;
    return HIL_ACCEPT;
}

static hil_reject_t on_bad(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    (void)user;
    const hil_joint_cmd_t *m = msg;
    return hil_finite_n(m->theta_dot_d, 6) ? HIL_ACCEPT : HIL_REJECT_NONFINITE;
}

static hil_reject_t on_hb(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_heartbeat_t *hb = msg;
    app_t *a = user;
    if (a->hb_seen++ == 0)
        a->hb_first_state = hb->state;
    if (hb->rejects[HIL_REJECT_NONFINITE] > a->hb_nonfinite_max)
        a->hb_nonfinite_max = hb->rejects[HIL_REJECT_NONFINITE];
    return HIL_ACCEPT;
}

static int parsed(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->n_parsed++;
    a->node_in_parsed = hil_proc_node(p) != NULL;
    a->nargs = hil_proc_nargs(p);
    g_strlcpy(a->arg0, hil_proc_arg(p, 0) ? hil_proc_arg(p, 0) : "", sizeof a->arg0);
    ck_assert_ptr_null(hil_proc_arg(p, a->nargs)); /* past the last */
    ck_assert_ptr_null(hil_proc_arg(p, -1));
    if (a->parsed_url)
        hil_proc_set_lcm_url(p, a->parsed_url);
    if (a->parsed_err)
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE, "--str out of range (test)");
    return a->parsed_end ? a->parsed_rc : HIL_PROC_CONTINUE;
}

static int configure(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->n_configure++;
    a->configure_after_parsed = a->n_parsed == 1;
    a->seen_node_in_configure = hil_proc_node(p) != NULL;
    g_strlcpy(a->str_seen, a->str_opt ? a->str_opt : "", sizeof a->str_seen);
    a->last_seq = -1;
    if (a->configure_rc)
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "test.ini:3: [x] y: expected z, got 'w'");
    return a->configure_rc;
}

static int connect_cb(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->n_connect++;
    a->seen_node_in_connect = hil_proc_node(p) != NULL && hil_proc_clock(p) == NULL;
    if (a->connect_rc)
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "cannot connect (test)");
    return a->connect_rc;
}

static int64_t step(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    a->steps++;
    /* due times are honoured: never earlier than asked */
    if (a->steps == 1 || now >= a->prev_now + a->period_us)
        a->nowlist_ok++;
    a->prev_now = now;
    hil_joint_cmd_t m = {.utime = now, .seq = a->out_seq++};
    HIL_PROC_PUBLISH(p, "TEST_IN", hil_joint_cmd_t, &m);
    if (a->bad_every && a->steps % a->bad_every == 0) {
        hil_joint_cmd_t bad = {.utime = now, .seq = a->bad_seq++, .theta_dot_d = {NAN}};
        HIL_PROC_PUBLISH(p, "TEST_BAD", hil_joint_cmd_t, &bad);
        a->bad_sent++;
    }
    if (a->steps == a->fail_at)
        hil_proc_fail(p, "failing at step %" G_GINT64_FORMAT " (test)", a->steps);
    if (a->steps == a->stop_at)
        raise(SIGTERM);
    /* Done after steps_wanted steps, once everything published before this
     * step has been handled (a late wake-up on a loaded machine may skip
     * handling for a step; then a few more steps run) and the heartbeats
     * have reported the bad messages of all but the last two steps. */
    int all_in = a->received == a->out_seq - 1;
    int hb_in = !a->bad_every || (a->hb_nonfinite_max > 0 && a->hb_nonfinite_max >= a->bad_sent - 2);
    if ((a->steps >= a->steps_wanted && all_in && hb_in) || a->steps >= a->steps_wanted + MAX_EXTRA_STEPS)
        return HIL_PROC_DONE;
    return now + a->period_us;
}

/* The bus-driven loop: publishes on TEST_IN every poll, as step does. */
static int poll_cb(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    a->polls++;
    a->poll_no_clock += hil_proc_clock(p) == NULL;
    int64_t wall = hil_wall_utime();
    a->poll_now_ok += now <= wall && now > wall - 1000000 && hil_proc_now(p) >= now; /* the wall clock's now */
    hil_joint_cmd_t m = {.utime = now, .seq = a->out_seq++};
    HIL_PROC_PUBLISH(p, "TEST_IN", hil_joint_cmd_t, &m);
    if (a->polls == a->poll_fail_at)
        hil_proc_fail(p, "failing at poll %" G_GINT64_FORMAT " (test)", a->polls);
    if (a->polls == a->poll_stop_at)
        raise(SIGTERM);
    return a->polls >= a->polls_wanted && a->received == a->out_seq - 1;
}

static int finish(hil_proc_t *p, void *app, int status)
{
    app_t *a = app;
    (void)p;
    a->n_finish++;
    a->finish_status = status;
    return a->finish_override ? a->finish_override : status;
}

static void destroy(void *app) { ((app_t *)app)->n_destroy++; }

static const hil_proc_sub_t subs[] = {
    {"TEST_IN", HIL_MSG(hil_joint_cmd_t), on_in, 0},
    {"TEST_BAD", HIL_MSG(hil_joint_cmd_t), on_bad, 0},
    {"HEARTBEAT", HIL_MSG(hil_heartbeat_t), on_hb, HIL_SUB_NO_SEQ_CHECK},
    {NULL, NULL, NULL, 0},
};

/* Run the skeleton with the given extra arguments (after the options: at
 * most one argument), with the parsed hook or not, and step or poll;
 * returns the status. */
static int run_def(app_t *a, const char *extra, int with_parsed, int poll_mode, const char *url)
{
    GOptionEntry entries[] = {
        {"str", 0, 0, G_OPTION_ARG_STRING, &a->str_opt, "A string option", "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli = {.prog = "test-proc",
                .parameter = "- test",
                .entries = entries,
                .options = HIL_CLI_NODE,
                .max_positional = 1},
        .subs = subs,
        .parsed = with_parsed ? parsed : NULL,
        .configure = configure,
        .connect = connect_cb,
        .step = poll_mode ? NULL : step,
        .poll = poll_mode ? poll_cb : NULL,
        .finish = finish,
        .destroy = destroy,
        .heartbeat_us = 1000,
    };
    g_autofree gchar *cmd = g_strdup_printf("test-proc --lcm-url=%s --clock=realtime %s", url, extra ? extra : "");
    gchar **argv = NULL;
    int argc = 0;
    ck_assert(g_shell_parse_argv(cmd, &argc, &argv, NULL));
    char **args = g_new0(char *, (size_t)argc + 1); /* GLib reorders the array it is given */
    memcpy(args, argv, sizeof(char *) * (size_t)argc);
    int rc = hil_proc_main(&def, a, argc, args);
    g_free(args);
    g_strfreev(argv);
    return rc;
}

static int run(app_t *a, const char *extra) { return run_def(a, extra, 0, 0, "memq://"); }

static void app_init(app_t *a, int64_t steps, int64_t period_us)
{
    memset(a, 0, sizeof *a);
    a->steps_wanted = steps;
    a->period_us = period_us;
}

/* Over random step counts and periods: every step runs, no earlier than its
 * due time, what a step publishes reaches the table's handler in order (all
 * but the last step's), the callbacks run once each, the exit is clean. */
START_TEST(loop_runs_steps_delivers_and_tears_down)
{
    for (uint64_t seed = 1; seed <= 8; seed++) {
        rng_seed(seed);
        app_t a;
        int64_t n = 1 + (int64_t)((rnd() + 1.0) * 12.0);
        int64_t period = 200 + (int64_t)((rnd() + 1.0) * 1500.0);
        app_init(&a, n, period);
        g_autofree gchar *arg = g_strdup_printf("--str=s%" G_GUINT64_FORMAT, seed);
        int rc = run(&a, arg);
        ck_assert_int_eq(rc, HIL_EXIT_OK);
        ck_assert_int_ge(a.steps, n);
        ck_assert_int_lt(a.steps, n + MAX_EXTRA_STEPS);
        ck_assert_int_eq(a.nowlist_ok, a.steps);
        ck_assert_int_eq(a.received, a.steps - 1); /* in order, none lost (on_in checks the seq) */
        ck_assert_int_eq(a.last_seq, a.steps - 2);
        ck_assert_int_eq(a.n_configure, 1);
        ck_assert_int_eq(a.n_connect, 1);
        ck_assert_int_eq(a.n_finish, 1);
        ck_assert_int_eq(a.n_destroy, 1);
        ck_assert_int_eq(a.finish_status, HIL_EXIT_OK);
        ck_assert(!a.seen_node_in_configure); /* configure runs before the bus */
        ck_assert(a.seen_node_in_connect);    /* connect between node and clock */
        g_autofree gchar *want = g_strdup_printf("s%" G_GUINT64_FORMAT, seed);
        ck_assert_str_eq(a.str_seen, want);
        ck_assert_ptr_null(a.str_opt); /* the skeleton freed the option string */
    }
}
END_TEST

/* The skeleton's heartbeats (every heartbeat_us, the first one before the
 * loop) carry the node's reject counts: bad inputs a handler rejected show
 * up in them by reason. */
START_TEST(heartbeats_carry_reject_counts)
{
    for (uint64_t seed = 1; seed <= 4; seed++) {
        rng_seed(seed);
        app_t a;
        app_init(&a, 20 + (int64_t)((rnd() + 1.0) * 10.0), 1500);
        a.bad_every = 1 + (int)((rnd() + 1.0) * 1.5);
        ck_assert_int_eq(run(&a, NULL), HIL_EXIT_OK);
        ck_assert_int_ge(a.hb_seen, 2);
        ck_assert_int_eq(a.hb_first_state, HIL_HEARTBEAT_T_STATE_STARTING);
        ck_assert_int_lt(a.steps, a.steps_wanted + MAX_EXTRA_STEPS); /* the counts did arrive */
        ck_assert_int_gt(a.bad_sent, 0);
        ck_assert_int_gt(a.hb_nonfinite_max, 0);
        ck_assert_int_le(a.hb_nonfinite_max, a.bad_sent); /* only what was sent is counted */
        ck_assert_int_ge(a.hb_nonfinite_max, a.bad_sent - 2);
    }
}
END_TEST

START_TEST(bad_command_line_is_usage_and_runs_nothing)
{
    app_t a;
    app_init(&a, 3, 1000);
    ck_assert_int_eq(run(&a, "--bogus"), HIL_EXIT_USAGE);
    ck_assert_int_eq(a.n_configure + a.n_connect + a.n_finish + a.n_destroy + (int)a.steps, 0);
    app_init(&a, 3, 1000);
    ck_assert_int_eq(run(&a, "--str=x --clock=sometimes"), HIL_EXIT_USAGE);
    ck_assert_int_eq(a.n_configure, 0);
    ck_assert_ptr_null(a.str_opt); /* freed on this path too */
}
END_TEST

START_TEST(bad_config_is_usage_destroy_still_called)
{
    app_t a;
    app_init(&a, 3, 1000);
    a.configure_rc = HIL_EXIT_USAGE;
    ck_assert_int_eq(run(&a, "--str=y"), HIL_EXIT_USAGE);
    ck_assert_int_eq(a.n_configure, 1);
    ck_assert_int_eq(a.n_destroy, 1);
    ck_assert_int_eq(a.n_connect + a.n_finish + (int)a.steps, 0);
    ck_assert_ptr_null(a.str_opt);

    app_init(&a, 3, 1000);
    a.connect_rc = HIL_EXIT_FAILURE;
    ck_assert_int_eq(run(&a, NULL), HIL_EXIT_FAILURE);
    ck_assert_int_eq(a.n_connect, 1);
    ck_assert_int_eq(a.n_destroy, 1);
    ck_assert_int_eq(a.n_finish + (int)a.steps, 0);
}
END_TEST

/* A failure in step k ends the loop after step k with status 1, and the
 * finish callback sees (and may change) it. */
START_TEST(run_time_failure_is_1)
{
    for (int64_t k = 1; k <= 5; k++) {
        app_t a;
        app_init(&a, 10, 500);
        a.fail_at = k;
        ck_assert_int_eq(run(&a, NULL), HIL_EXIT_FAILURE);
        ck_assert_int_eq(a.steps, k);
        ck_assert_int_eq(a.finish_status, HIL_EXIT_FAILURE);
        ck_assert_int_eq(a.n_destroy, 1);
    }
    app_t a;
    app_init(&a, 4, 500);
    a.finish_override = 3;
    ck_assert_int_eq(run(&a, NULL), 3);
    ck_assert_int_eq(a.finish_status, HIL_EXIT_OK);
}
END_TEST

/* SIGTERM during step k: the clock's next wait returns STOP, exit 0. */
START_TEST(signal_is_clean_stop)
{
    app_t a;
    app_init(&a, 100, 500);
    a.stop_at = 3;
    ck_assert_int_eq(run(&a, NULL), HIL_EXIT_OK);
    ck_assert_int_eq(a.steps, 3);
    ck_assert_int_eq(a.n_finish, 1);
    ck_assert_int_eq(a.finish_status, HIL_EXIT_OK);
    ck_assert_int_eq(a.n_destroy, 1);
}
END_TEST

/* The parsed hook runs once, after the parse and before configure and any
 * bus, sees the arguments after the options, and either lets the run go on
 * or ends it with its status: a one-shot job's, or a bad command line's
 * with its message. destroy and the option strings are cleaned up on every
 * path. */
START_TEST(parsed_hook_checks_and_may_end_the_run)
{
    app_t a;
    app_init(&a, 3, 1000);
    ck_assert_int_eq(run_def(&a, "--str=go LOGFILE", 1, 0, "memq://"), HIL_EXIT_OK);
    ck_assert_int_eq(a.n_parsed, 1);
    ck_assert(a.configure_after_parsed);
    ck_assert(!a.node_in_parsed);
    ck_assert_int_eq(a.nargs, 1);
    ck_assert_str_eq(a.arg0, "LOGFILE");
    ck_assert_int_eq(a.n_finish, 1);
    ck_assert_int_eq(a.n_destroy, 1);
    ck_assert_int_ge(a.steps, 3);
    ck_assert_ptr_null(a.str_opt);

    app_init(&a, 3, 1000); /* no argument; more than max_positional is the parse's usage error */
    ck_assert_int_eq(run_def(&a, NULL, 1, 0, "memq://"), HIL_EXIT_OK);
    ck_assert_int_eq(a.nargs, 0);
    app_init(&a, 3, 1000);
    ck_assert_int_eq(run_def(&a, "A B", 1, 0, "memq://"), HIL_EXIT_USAGE);
    ck_assert_int_eq(a.n_parsed + a.n_destroy, 0);

    /* a bad option: usage, nothing run, destroy still called */
    app_init(&a, 3, 1000);
    a.parsed_end = 1;
    a.parsed_rc = HIL_EXIT_USAGE;
    a.parsed_err = 1;
    ck_assert_int_eq(run_def(&a, "--str=bad", 1, 0, "memq://"), HIL_EXIT_USAGE);
    ck_assert_int_eq(a.n_parsed, 1);
    ck_assert_int_eq(a.n_configure + a.n_connect + a.n_finish + (int)a.steps, 0);
    ck_assert_int_eq(a.n_destroy, 1);
    ck_assert_ptr_null(a.str_opt);

    /* a one-shot job done in the hook: its status, 0 or another, and no bus */
    const int job_status[] = {HIL_EXIT_OK, HIL_EXIT_FAILURE, 7};
    for (size_t k = 0; k < G_N_ELEMENTS(job_status); k++) {
        app_init(&a, 3, 1000);
        a.parsed_end = 1;
        a.parsed_rc = job_status[k];
        ck_assert_int_eq(run_def(&a, "--str=job", 1, 0, "memq://"), job_status[k]);
        ck_assert_int_eq(a.n_parsed, 1);
        ck_assert_int_eq(a.n_configure + a.n_connect + a.n_finish + (int)a.steps + (int)a.hb_seen, 0);
        ck_assert_int_eq(a.n_destroy, 1);
        ck_assert_ptr_null(a.str_opt);
    }
}
END_TEST

/* The hook may give the node another URL than --lcm-url's: a URL the node
 * could not be created on is not used. */
START_TEST(parsed_hook_sets_the_url)
{
    app_t a;
    app_init(&a, 3, 1000);
    a.parsed_url = "memq://";
    ck_assert_int_eq(run_def(&a, NULL, 1, 0, "nonsense://x"), HIL_EXIT_OK);
    ck_assert_int_ge(a.steps, 3);
    app_init(&a, 3, 1000); /* and without it, that URL fails at the node (a run-time failure, not a crash) */
    ck_assert_int_ne(run_def(&a, NULL, 1, 0, "nonsense://x"), HIL_EXIT_OK);
    ck_assert_int_eq(a.n_connect + (int)a.steps, 0);
    ck_assert_int_eq(a.n_destroy, 1);
}
END_TEST

/* poll instead of step: no clock, now is the wall clock, messages are
 * handled between polls (what a poll publishes reaches the table's
 * handler), the loop ends when poll says so (0), on a signal (0) or a
 * failure (1); finish and destroy once each. */
START_TEST(poll_loop_is_bus_driven_without_a_clock)
{
    for (int n = 1; n <= 12; n += 5) {
        app_t a;
        app_init(&a, 0, 0);
        a.polls_wanted = n;
        ck_assert_int_eq(run_def(&a, NULL, 0, 1, "memq://"), HIL_EXIT_OK);
        ck_assert_int_ge(a.polls, n);
        ck_assert_int_eq(a.poll_no_clock, a.polls);
        ck_assert_int_eq(a.poll_now_ok, a.polls);
        ck_assert_int_eq(a.steps, 0);
        ck_assert_int_eq(a.received, a.out_seq - 1);
        ck_assert_int_eq(a.last_seq, a.out_seq - 2);
        ck_assert_int_eq(a.n_connect, 1);
        ck_assert_int_eq(a.n_finish, 1);
        ck_assert_int_eq(a.finish_status, HIL_EXIT_OK);
        ck_assert_int_eq(a.n_destroy, 1);
        ck_assert(a.hb_seen >= 1); /* the first heartbeat, before the loop */
    }
    app_t a;
    app_init(&a, 0, 0);
    a.polls_wanted = 1000000;
    a.poll_fail_at = 3;
    ck_assert_int_eq(run_def(&a, NULL, 0, 1, "memq://"), HIL_EXIT_FAILURE);
    ck_assert_int_eq(a.polls, 3);
    ck_assert_int_eq(a.finish_status, HIL_EXIT_FAILURE);
    ck_assert_int_eq(a.n_destroy, 1);
    app_init(&a, 0, 0); /* last: the signal stays seen for the rest of the process */
    a.polls_wanted = 1000000;
    a.poll_stop_at = 4;
    ck_assert_int_eq(run_def(&a, NULL, 0, 1, "memq://"), HIL_EXIT_OK);
    ck_assert_int_eq(a.polls, 4);
    ck_assert_int_eq(a.n_finish, 1);
    ck_assert_int_eq(a.finish_status, HIL_EXIT_OK);
}
END_TEST

typedef struct kv {
    double x;
} kv_t;

static int read_kv(hil_config_t *c, void *out, GError **err)
{
    return hil_config_get_double(c, "g", "x", &((kv_t *)out)->x, err);
}

START_TEST(read_config_loads_reads_and_finishes)
{
    g_autofree gchar *dir = g_dir_make_tmp("hil-test-proc-XXXXXX", NULL);
    ck_assert_ptr_nonnull(dir);
    g_autofree gchar *good = g_build_filename(dir, "good.ini", NULL);
    g_autofree gchar *typo = g_build_filename(dir, "typo.ini", NULL);
    ck_assert(g_file_set_contents(good, "[g]\nx = 2.5\n", -1, NULL));
    ck_assert(g_file_set_contents(typo, "[g]\nx = 1\nxx = 2\n", -1, NULL));
    kv_t kv = {0};
    GError *err = NULL;
    ck_assert_int_eq(hil_proc_read_config(good, read_kv, &kv, &err), 0);
    ck_assert_ptr_null(err);
    ck_assert(kv.x == 2.5);
    ck_assert_int_eq(hil_proc_read_config(typo, read_kv, &kv, &err), -1);
    ck_assert_ptr_nonnull(err);
    g_autofree gchar *want = g_strdup_printf("%s:3: [g] xx", typo);
    ck_assert_msg(g_str_has_prefix(err->message, want), "got: %s", err->message);
    g_clear_error(&err);
    g_autofree gchar *none = g_build_filename(dir, "none.ini", NULL);
    ck_assert_int_eq(hil_proc_read_config(none, read_kv, &kv, &err), -1);
    ck_assert_ptr_nonnull(err);
    g_clear_error(&err);
    g_unlink(good);
    g_unlink(typo);
    g_rmdir(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("proc");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, loop_runs_steps_delivers_and_tears_down);
    tcase_add_test(tc, heartbeats_carry_reject_counts);
    tcase_add_test(tc, bad_command_line_is_usage_and_runs_nothing);
    tcase_add_test(tc, bad_config_is_usage_destroy_still_called);
    tcase_add_test(tc, run_time_failure_is_1);
    tcase_add_test(tc, signal_is_clean_stop);
    tcase_add_test(tc, parsed_hook_checks_and_may_end_the_run);
    tcase_add_test(tc, parsed_hook_sets_the_url);
    tcase_add_test(tc, poll_loop_is_bus_driven_without_a_clock);
    tcase_add_test(tc, read_config_loads_reads_and_finishes);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
