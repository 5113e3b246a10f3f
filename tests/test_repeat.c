/* The headline figures of a lockstep run repeat to the last digit: the
 * same set, scenario and seed run three times (twice under the
 * sanitizers), each run's hil-report summary.json is the same, but for the
 * lines that hold the wall clock's part (the real-time factor, the
 * processes' last heartbeats). The report takes its figures at the
 * controller's verdict and HIL_VERDICT_AFTER_S after it
 * (report_headline_time()), not where the stop after the verdict lands. */
#include <check.h>
#include <glib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/testproc.h"
#include "tests/testscale.h"

/* The summary's keys whose values the wall clock sets. */
static const char *const kWallKeys[] = {"\"rtf\":", "\"processes\":"};

/* summary.json of one run of set, with the wall clock's lines left out. */
static char *run_summary(const char *dir, const char *set, int i)
{
    char *tag = g_strdup_printf("run%d", i);
    char *rd = g_build_filename(dir, tag, NULL);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *url = tp_url(0);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    const char *args[] = {set, "--lockstep", "--until=done", "--seed=1", "--probe=0", "--timeout=600", rd_arg, u, NULL};
    int rc = tp_wait(tp_spawn(dir, tag, "hil-launch", args), 700000000, NULL);
    if (rc != 0) {
        char *o = tp_read(dir, tag, "out");
        fprintf(stderr, "hil-launch %s (run %d): %d\n%s\n", set, i, rc, o);
        g_free(o);
    }
    ck_assert_int_eq(rc, 0);
    char *rtag = g_strdup_printf("report%d", i);
    const char *rargs[] = {rd, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, rtag, "hil-report", rargs), 300000000, NULL), 0);
    char *path = g_build_filename(rd, "report", "summary.json", NULL);
    gchar *text = NULL;
    ck_assert_msg(g_file_get_contents(path, &text, NULL, NULL), "no %s", path);
    GString *kept = g_string_new(NULL);
    gchar **lines = g_strsplit(text, "\n", -1);
    int headline = 0;
    for (char **l = lines; *l; l++) {
        const char *key = *l + strspn(*l, " ");
        int wall = 0;
        for (size_t k = 0; k < G_N_ELEMENTS(kWallKeys); k++)
            wall |= g_str_has_prefix(key, kWallKeys[k]);
        headline |= g_str_has_prefix(key, "\"final_dP_m\": 0.");
        if (!wall)
            g_string_append_printf(kept, "%s\n", *l);
    }
    if (!strstr(text, "\"captured\": true") || !headline)
        fprintf(stderr, "run %d's summary:\n%s\n", i, text);
    ck_assert_msg(strstr(text, "\"captured\": true"), "run %d did not capture (its summary above)", i);
    ck_assert_msg(headline, "run %d: no finite final_dP_m (its summary above)", i);
    g_strfreev(lines);
    g_free(text);
    g_free(path);
    g_free(rtag);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(rd);
    g_free(tag);
    return g_string_free(kept, FALSE);
}

START_TEST(repeat_capture_same_summary)
{
    char *dir = tp_dir_new("test-repeat");
    const char *set = "config/sets/capture.ini";
    int n = T_SANITIZED ? 2 : 3;
    char *first = run_summary(dir, set, 0);
    for (int i = 1; i < n; i++) {
        char *s = run_summary(dir, set, i);
        if (strcmp(first, s) != 0) {
            gchar **a = g_strsplit(first, "\n", -1), **b = g_strsplit(s, "\n", -1);
            for (int l = 0; a[l] && b[l]; l++)
                if (strcmp(a[l], b[l]) != 0)
                    fprintf(stderr, "line %d differs:\n  run 0: %s\n  run %d: %s\n", l + 1, a[l], i, b[l]);
            g_strfreev(a);
            g_strfreev(b);
        }
        ck_assert_msg(strcmp(first, s) == 0, "%s: run %d's summary differs from run 0's (lines above)", set, i);
        g_free(s);
    }
    g_free(first);
    tp_dir_remove(dir);
}
END_TEST

static Suite *repeat_suite(void)
{
    Suite *s = suite_create("repeat");
    TCase *tc = tcase_create("lockstep");
    tcase_set_timeout(tc, 1800);
    tcase_add_test(tc, repeat_capture_same_summary);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(repeat_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
