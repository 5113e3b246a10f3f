/* Process-set files (launch/hil_set.h): the shipped sets parse and say what
 * the run script used to spell out; start order follows the dependencies;
 * placeholders expand; every kind of bad file is one line naming file,
 * line, group and key. Pure: no processes, no bus. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>

#include "launch/hil_set.h"
#include "tests/testproc.h"

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static char *shipped(const char *name) { return g_strdup_printf("%s/config/sets/%s", root(), name); }

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("hil-test-set"); }

static void teardown(void) { tp_dir_remove(tmpdir); }

/* Write text to tmpdir/name; the caller frees the path. */
static char *write_set(const char *name, const char *text)
{
    char *p = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

static int index_of(const hil_set_t *s, const char *name)
{
    for (int i = 0; i < s->n; i++)
        if (strcmp(s->procs[i].name, name) == 0)
            return i;
    return -1;
}

START_TEST(shipped_sets_parse)
{
    const char *names[] = {"capture.ini", "plant-side.ini", "plant-realtime.ini", "camera-bench.ini",
                           "controller-replay.ini"};
    for (size_t k = 0; k < G_N_ELEMENTS(names); k++) {
        char *p = shipped(names[k]);
        GError *err = NULL;
        hil_set_t *s = hil_set_load(p, NULL, &err);
        ck_assert_msg(s != NULL, "%s: %s", names[k], err ? err->message : "");
        ck_assert_int_gt(s->n, 0);
        /* every set records what it runs */
        int recorders = 0;
        for (int i = 0; i < s->n; i++)
            recorders += s->procs[i].role == HIL_SET_ROLE_RECORDER;
        ck_assert_int_eq(recorders, 1);
        hil_set_destroy(s);
        g_free(p);
    }
}
END_TEST

START_TEST(capture_set_has_the_whole_rig)
{
    char *p = shipped("capture.ini");
    GError *err = NULL;
    hil_set_t *s = hil_set_load(p, NULL, &err);
    ck_assert_ptr_nonnull(s);
    const char *rig[] = {"hil-plant",  "hil-joints",     "hil-gyro",  "hil-rig",
                         "hil-camera", "hil-controller", "hil-record"};
    for (size_t k = 0; k < G_N_ELEMENTS(rig); k++)
        ck_assert_msg(hil_set_find(s, rig[k]) != NULL, "capture set lacks %s", rig[k]);
    ck_assert_int_eq(s->mode, HIL_SET_LOCKSTEP);
    ck_assert_ptr_nonnull(s->safe_first);
    ck_assert_str_eq(s->safe_first[0], "hil-controller");
    ck_assert_int_eq(hil_set_select(s, HIL_SET_LOCKSTEP, NULL, NULL, &err), s->n);
    char *parts = hil_set_participants(s, HIL_SET_LOCKSTEP, 1);
    ck_assert_ptr_nonnull(strstr(parts, "hil-camera"));
    ck_assert_ptr_null(strstr(parts, "hil-clock"));
    g_free(parts);
    /* the host tags split it over three hosts; the clock's list stays whole */
    ck_assert_int_eq(hil_set_select(s, HIL_SET_LOCKSTEP, NULL, "camera", &err), 1);
    ck_assert(hil_set_find(s, "hil-camera")->selected);
    parts = hil_set_participants(s, HIL_SET_LOCKSTEP, 1);
    ck_assert_ptr_nonnull(strstr(parts, "hil-plant"));
    g_free(parts);
    hil_set_destroy(s);
    g_free(p);
}
END_TEST

/* What tools/run-default.sh spelled out before: the same processes, seeds
 * and participant list. */
START_TEST(plant_side_set_is_the_old_run_script)
{
    char *p = shipped("plant-side.ini");
    GError *err = NULL;
    hil_set_t *s = hil_set_load(p, NULL, &err);
    ck_assert_msg(s != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(s->n, 6);
    ck_assert_int_eq(s->mode, HIL_SET_LOCKSTEP);
    ck_assert_int_eq(hil_set_select(s, HIL_SET_LOCKSTEP, NULL, NULL, &err), 6);
    /* the recorder first, the clock last */
    ck_assert_str_eq(s->procs[0].name, "hil-record");
    ck_assert_str_eq(s->procs[s->n - 1].name, "hil-clock");
    ck_assert_int_eq(s->procs[s->n - 1].role, HIL_SET_ROLE_CLOCK);
    ck_assert_int_lt(index_of(s, "hil-plant"), index_of(s, "hil-jog"));
    char *parts = hil_set_participants(s, HIL_SET_LOCKSTEP, 1);
    ck_assert_str_eq(parts, "hil-record,hil-plant,hil-joints,hil-gyro,hil-jog");
    hil_set_vars_t v = {.clock = "lockstep",
                        .lcm_url = "udpm://239.255.76.67:7718?ttl=0",
                        .run_dir = "runs/r1",
                        .scenario = "config/scenario/paper.ini",
                        .duration = "32",
                        .participants = parts,
                        .seed = 1};
    char **a = hil_set_argv(s, hil_set_find(s, "hil-joints"), &v, &err);
    ck_assert_ptr_nonnull(a);
    ck_assert_str_eq(a[0], "hil-joints");
    ck_assert(g_strv_contains((const char *const *)a, "--seed=1"));
    ck_assert(g_strv_contains((const char *const *)a, "--clock=lockstep"));
    ck_assert(g_strv_contains((const char *const *)a, "--lcm-url=udpm://239.255.76.67:7718?ttl=0"));
    g_strfreev(a);
    a = hil_set_argv(s, hil_set_find(s, "hil-gyro"), &v, &err);
    ck_assert(g_strv_contains((const char *const *)a, "--seed=2"));
    g_strfreev(a);
    a = hil_set_argv(s, hil_set_find(s, "hil-clock"), &v, &err);
    ck_assert(
        g_strv_contains((const char *const *)a, "--participants=hil-record,hil-plant,hil-joints,hil-gyro,hil-jog"));
    ck_assert(g_strv_contains((const char *const *)a, "--duration=32"));
    g_strfreev(a);
    a = hil_set_argv(s, hil_set_find(s, "hil-record"), &v, &err);
    ck_assert(g_strv_contains((const char *const *)a, "--out=runs/r1/run.lcmlog"));
    g_strfreev(a);
    g_free(parts);
    /* in real time the clock is not started and nobody is a participant of it */
    ck_assert_int_eq(hil_set_select(s, HIL_SET_REALTIME, NULL, NULL, &err), 5);
    ck_assert(!hil_set_find(s, "hil-clock")->selected);
    /* --only: the clock waits for the selected participants only */
    ck_assert_int_eq(hil_set_select(s, HIL_SET_LOCKSTEP, "hil-plant,hil-clock", NULL, &err), 2);
    parts = hil_set_participants(s, HIL_SET_LOCKSTEP, 0);
    ck_assert_str_eq(parts, "hil-plant");
    g_free(parts);
    ck_assert_int_eq(hil_set_select(s, HIL_SET_LOCKSTEP, "hil-plant,hil-nope", NULL, &err), -1);
    ck_assert_ptr_nonnull(strstr(err->message, "hil-nope"));
    g_clear_error(&err);
    hil_set_destroy(s);
    g_free(p);
}
END_TEST

START_TEST(start_order_follows_after_then_file_order)
{
    char *p = write_set("order.ini", "[set]\n"
                                     "[process c]\nexec = /bin/true\nafter = b\n"
                                     "[process a]\nexec = /bin/true\n"
                                     "[process b]\nexec = /bin/true\nafter = a\n"
                                     "[process d]\nexec = /bin/true\n");
    GError *err = NULL;
    hil_set_t *s = hil_set_load(p, "/nonexistent", &err);
    ck_assert_msg(s != NULL, "%s", err ? err->message : "");
    const char *want[] = {"a", "b", "c", "d"};
    for (int i = 0; i < 4; i++)
        ck_assert_str_eq(s->procs[i].name, want[i]);
    ck_assert_str_eq(s->procs[0].exec_path, "/bin/true");
    /* defaults */
    ck_assert_int_eq(s->procs[0].ready, HIL_SET_READY_HEARTBEAT);
    ck_assert_int_eq(s->procs[0].stop_signal, SIGTERM);
    ck_assert_int_eq(s->procs[0].restart, HIL_SET_RESTART_NEVER);
    ck_assert_str_eq(s->procs[0].host, "main");
    hil_set_destroy(s);
    g_free(p);
}
END_TEST

START_TEST(values_are_read)
{
    char *p = write_set("vals.ini", "[set]\nmode = realtime\nduration = 7.5\ndrain = 0.25\n"
                                    "[process x]\nexec = /bin/sh\nargs = -c 'echo {name} {seed+3}'\n"
                                    "env = A=1; B={clock}\nrestart = on-failure\nrestart_limit = 5\n"
                                    "stop_signal = INT\nstop_grace = 0.5\nhost = cam\nlockstep = true\n"
                                    "ready = started\nready_delay = 0.2\nsilence = 0\nmodes = realtime\n");
    GError *err = NULL;
    hil_set_t *s = hil_set_load(p, NULL, &err);
    ck_assert_msg(s != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(s->mode, HIL_SET_REALTIME);
    ck_assert_double_eq_tol(s->duration_s, 7.5, 1e-12);
    ck_assert_double_eq_tol(s->drain_s, 0.25, 1e-12);
    const hil_set_proc_t *x = &s->procs[0];
    ck_assert_int_eq(x->restart, HIL_SET_RESTART_ON_FAILURE);
    ck_assert_int_eq(x->restart_limit, 5);
    ck_assert_int_eq(x->stop_signal, SIGINT);
    ck_assert_double_eq_tol(x->stop_grace_s, 0.5, 1e-12);
    ck_assert_double_eq_tol(x->ready_delay_s, 0.2, 1e-12);
    ck_assert_str_eq(x->host, "cam");
    ck_assert_int_eq(x->lockstep, 1);
    ck_assert_int_eq(x->modes, HIL_SET_REALTIME);
    hil_set_vars_t v = {.clock = "realtime", .seed = 40};
    char **a = hil_set_argv(s, x, &v, &err);
    ck_assert_ptr_nonnull(a);
    ck_assert_int_eq(g_strv_length(a), 3);
    ck_assert_str_eq(a[2], "echo x 43"); /* quoting kept the argument whole */
    g_strfreev(a);
    char **e = hil_set_env(s, x, &v, &err);
    ck_assert_int_eq(g_strv_length(e), 2);
    ck_assert_str_eq(e[1], "B=realtime");
    g_strfreev(e);
    /* a placeholder without a value at run time is an error, not an empty string */
    hil_set_vars_t none = {.clock = "realtime"};
    char *x2 = hil_set_expand("--out={run_dir}/a", "x", &none, "here", &err);
    ck_assert_ptr_null(x2);
    ck_assert_ptr_nonnull(strstr(err->message, "{run_dir}"));
    g_clear_error(&err);
    hil_set_destroy(s);
    g_free(p);
}
END_TEST

/* One bad file: load fails with code, and the one line names every part. */
static void expect_error(const char *text, int code, const char *const *parts)
{
    char *p = write_set("bad.ini", text);
    GError *err = NULL;
    hil_set_t *s = hil_set_load(p, "/nonexistent", &err);
    ck_assert_msg(s == NULL, "loaded a bad set:\n%s", text);
    ck_assert_ptr_nonnull(err);
    ck_assert_msg(err->code == code, "code %d, want %d: %s", err->code, code, err->message);
    ck_assert_msg(strstr(err->message, p) != NULL, "does not name the file: %s", err->message);
    ck_assert_msg(strchr(err->message, '\n') == NULL, "not one line: %s", err->message);
    for (int i = 0; parts[i]; i++)
        ck_assert_msg(strstr(err->message, parts[i]) != NULL, "'%s' missing in: %s", parts[i], err->message);
    g_error_free(err);
    g_free(p);
}

START_TEST(unknown_key_is_named)
{
    const char *parts[] = {"bad.ini:4:", "[process a]", "stop_grase", "unknown key", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nstop_grase = 3\n", HIL_SET_ERROR_KEY, parts);
    const char *parts2[] = {"bad.ini:2:", "[set]", "durration", NULL};
    expect_error("[set]\ndurration = 3\n[process a]\nexec = /bin/true\n", HIL_SET_ERROR_KEY, parts2);
    const char *parts3[] = {"[proces a]", "unknown group", NULL};
    expect_error("[set]\n[proces a]\nexec = /bin/true\n", HIL_SET_ERROR_SYNTAX, parts3);
}
END_TEST

START_TEST(missing_executable_is_named)
{
    const char *parts[] = {"bad.ini:5:", "[process b]", "exec", "hil-nonexistent", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\n[process b]\nexec = hil-nonexistent\n", HIL_SET_ERROR_EXEC,
                 parts);
    const char *parts2[] = {"[process a]", "exec", "required", NULL};
    expect_error("[set]\n[process a]\nargs = x\n", HIL_SET_ERROR_VALUE, parts2);
}
END_TEST

START_TEST(dependency_cycle_is_named)
{
    const char *parts[] = {"after", "dependency cycle", "a -> ", "b", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nafter = c\n[process b]\nexec = /bin/true\nafter = a\n"
                 "[process c]\nexec = /bin/true\nafter = b\n[process d]\nexec = /bin/true\n",
                 HIL_SET_ERROR_DEPEND, parts);
    const char *parts2[] = {"[process a]", "after", "no process 'zz'", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nafter = zz\n", HIL_SET_ERROR_DEPEND, parts2);
    const char *parts3[] = {"[process a]", "after", "itself", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nafter = a\n", HIL_SET_ERROR_DEPEND, parts3);
}
END_TEST

START_TEST(duplicate_name_is_named)
{
    const char *parts[] = {"bad.ini:4:", "[process a]", "given twice (line 2)", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\n[process a]\nexec = /bin/false\n", HIL_SET_ERROR_SYNTAX, parts);
    const char *parts2[] = {"bad.ini:4:", "[process a]", "exec", "given twice", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nexec = /bin/false\n", HIL_SET_ERROR_SYNTAX, parts2);
}
END_TEST

START_TEST(bad_values_are_named)
{
    const char *p1[] = {"[process a]", "restart", "never or on-failure", "'always'", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nrestart = always\n", HIL_SET_ERROR_VALUE, p1);
    const char *p2[] = {"[process a]", "stop_signal", "'TERMINATE'", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nstop_signal = TERMINATE\n", HIL_SET_ERROR_VALUE, p2);
    const char *p3[] = {"[process a]", "args", "unknown placeholder {sed}", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nargs = --seed={sed}\n", HIL_SET_ERROR_VALUE, p3);
    const char *p4[] = {"[process a]", "stop_grace", "'-1'", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nstop_grace = -1\n", HIL_SET_ERROR_VALUE, p4);
    const char *p5[] = {"[process a]", "lockstep", "'yes'", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nlockstep = yes\n", HIL_SET_ERROR_VALUE, p5);
    const char *p6[] = {"[set]", "mode", "'fast'", NULL};
    expect_error("[set]\nmode = fast\n[process a]\nexec = /bin/true\n", HIL_SET_ERROR_VALUE, p6);
    const char *p7[] = {"[set]", "safe_first", "'b'", NULL};
    expect_error("[set]\nsafe_first = b\n[process a]\nexec = /bin/true\n", HIL_SET_ERROR_DEPEND, p7);
    const char *p8[] = {"[process a]", "args", NULL};
    expect_error("[set]\n[process a]\nexec = /bin/true\nargs = 'unclosed\n", HIL_SET_ERROR_VALUE, p8);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("set");
    TCase *tc = tcase_create("set");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, shipped_sets_parse);
    tcase_add_test(tc, capture_set_has_the_whole_rig);
    tcase_add_test(tc, plant_side_set_is_the_old_run_script);
    tcase_add_test(tc, start_order_follows_after_then_file_order);
    tcase_add_test(tc, values_are_read);
    tcase_add_test(tc, unknown_key_is_named);
    tcase_add_test(tc, missing_executable_is_named);
    tcase_add_test(tc, dependency_cycle_is_named);
    tcase_add_test(tc, duplicate_name_is_named);
    tcase_add_test(tc, bad_values_are_named);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
