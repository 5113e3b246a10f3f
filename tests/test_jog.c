/* hil-jog's profile core (tools/jog.h): evaluation of segments and
 * sinusoids, the end of the profile, loading and its errors. No LCM. */
#include <check.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"
#include "tools/jog.h"

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r ? r : ".";
}

static hil_robot_t robot;

static void setup(void)
{
    GError *err = NULL;
    char path[512];
    snprintf(path, sizeof path, "%s/config/robot/table1.ini", root());
    if (hil_robot_load(path, &robot, &err) != 0)
        ck_abort_msg("robot: %s", err->message);
}

/* Load text as a profile; returns 0 or -1 with *msg (caller frees) set. */
static int load_text(const char *text, jog_profile_t *p, char **msg)
{
    char path[] = "/tmp/test_jog_XXXXXX";
    int fd = g_mkstemp(path);
    ck_assert_int_ge(fd, 0);
    ck_assert(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
    close(fd);
    GError *err = NULL;
    hil_config_t *c = hil_config_load(path, &err);
    int rc = -1;
    if (c) {
        rc = jog_profile_load(c, &robot, p, &err) != 0 || hil_config_finish(c, &err) != 0 ? -1 : 0;
        hil_config_destroy(c);
    }
    *msg = err ? g_strdup(err->message) : NULL;
    g_clear_error(&err);
    g_unlink(path);
    return rc;
}

START_TEST(test_segments)
{
    char *msg;
    jog_profile_t p;
    int rc = load_text("[profile]\nduration = 10\nrate = 4\n"
                       "[joint2]\ntype = segments\nsegments = 3\nseg1 = 1; 0.05\nseg2 = 4; -0.02\nseg3 = 8; 0\n",
                       &p, &msg);
    ck_assert_msg(rc == 0, "%s", msg);
    double r[HIL_NJ];
    ck_assert_int_eq(jog_eval(&p, 0.0, r), 1);
    ck_assert_double_eq(r[1], 0.0); /* before the first segment */
    ck_assert_int_eq(jog_eval(&p, 1.0, r), 1);
    ck_assert_double_eq(r[1], 0.05); /* a segment starts at its time */
    jog_eval(&p, 3.999, r);
    ck_assert_double_eq(r[1], 0.05);
    jog_eval(&p, 4.0, r);
    ck_assert_double_eq(r[1], -0.02);
    jog_eval(&p, 9.0, r);
    ck_assert_double_eq(r[1], 0.0);
    for (int i = 0; i < HIL_NJ; i++)
        if (i != 1)
            ck_assert_double_eq(r[i], 0.0);
    ck_assert_int_eq(jog_eval(&p, 10.0, r), 0); /* the end */
    ck_assert_double_eq(r[1], 0.0);
    ck_assert_int_eq(jog_eval(&p, -0.1, r), 0);
    ck_assert_double_eq_tol(jog_joint_max_rate(&p.joint[1]), 0.05, 1e-15);
    g_free(msg);
}
END_TEST

START_TEST(test_sine)
{
    char *msg;
    jog_profile_t p;
    int rc = load_text("[profile]\nduration = 20\nrate = 4\n"
                       "[joint5]\ntype = sine\namplitude = 0.04\nfrequency = 0.25\nphase = 0.5\noffset = 0.01\n",
                       &p, &msg);
    ck_assert_msg(rc == 0, "%s", msg);
    double r[HIL_NJ];
    for (double t = 0.0; t < 20.0; t += 0.37) {
        jog_eval(&p, t, r);
        ck_assert_double_eq_tol(r[4], 0.01 + 0.04 * sin(2.0 * M_PI * 0.25 * t + 0.5), 1e-15);
    }
    jog_eval(&p, 1.0, r); /* a quarter period: sin(pi/2 + 0.5) */
    ck_assert_double_eq_tol(r[4], 0.01 + 0.04 * cos(0.5), 1e-15);
    ck_assert_double_eq_tol(jog_joint_max_rate(&p.joint[4]), 0.05, 1e-15);
    g_free(msg);
}
END_TEST

START_TEST(test_shipped_profiles)
{
    const char *names[] = {"step", "sine"};
    for (int k = 0; k < 2; k++) {
        char path[512];
        snprintf(path, sizeof path, "%s/config/jog/%s.ini", root(), names[k]);
        GError *err = NULL;
        hil_config_t *c = hil_config_load(path, &err);
        ck_assert_msg(c, "%s", err ? err->message : "?");
        jog_profile_t p;
        if (jog_profile_load(c, &robot, &p, &err) != 0 || hil_config_finish(c, &err) != 0)
            ck_abort_msg("%s", err->message);
        hil_config_destroy(c);
        double r[HIL_NJ];
        for (double t = 0.0; t < p.duration; t += 0.25) {
            ck_assert_int_eq(jog_eval(&p, t, r), 1);
            for (int i = 0; i < HIL_NJ; i++)
                ck_assert(fabs(r[i]) <= robot.theta_dot_max[i]);
        }
    }
}
END_TEST

START_TEST(test_errors)
{
    struct {
        const char *text, *want;
    } cases[] = {
        {"[profile]\nduration = 10\nrate = 4\n[joint1]\ntype = ramp\n", "[joint1] type"},
        {"[profile]\nduration = 10\nrate = 4\n[joint1]\ntype = segments\nsegments = 2\nseg1 = 2; 0.01\nseg2 = 1; 0\n",
         "[joint1] seg2"},
        {"[profile]\nduration = 10\nrate = 4\n[joint1]\ntype = segments\nsegments = 1\nseg1 = 0; 0.5\n",
         "theta_dot_max"},
        {"[profile]\nduration = 10\nrate = 4\n[joint3]\ntype = sine\namplitude = 0.08\nfrequency = 1\noffset = 0.01\n",
         "[joint3] amplitude"},
        {"[profile]\nduration = 10\nrate = 4\n[joint1]\ntype = segments\nsegments = 1\nseg1 = 0; 0.01\nseg2 = 1; 0\n",
         "seg2"},
        {"[profile]\nduration = 10\nrate = 4\nspeed = 2\n", "speed"},
        {"[profile]\nduration = -1\nrate = 4\n", "duration"},
    };
    for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        char *msg;
        jog_profile_t p;
        ck_assert_int_eq(load_text(cases[k].text, &p, &msg), -1);
        ck_assert_msg(msg && strstr(msg, cases[k].want), "case %u: '%s' lacks '%s'", k, msg ? msg : "", cases[k].want);
        ck_assert_ptr_null(strchr(msg, '\n'));
        g_free(msg);
    }
}
END_TEST

int main(void)
{
    Suite *s = suite_create("jog");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, NULL);
    tcase_add_test(tc, test_segments);
    tcase_add_test(tc, test_sine);
    tcase_add_test(tc, test_shipped_profiles);
    tcase_add_test(tc, test_errors);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
