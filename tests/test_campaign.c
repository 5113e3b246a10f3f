/* Campaign core: repeatable per-run draws inside their ranges, scenarios
 * written with exactly the drawn values, campaign-file errors with file and
 * line, quantiles, and the summary parser read back from the report's own
 * JSON writer (two independent pieces of code agreeing). */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "testproc.h"
#include "tools/campaign.h"
#include "tools/report.h"

static char *write_file(const char *dir, const char *name, const char *text)
{
    char *p = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

static const char kScenario[] = "[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\n[target]\nv = 0.002; -0.001; 0.0005\n";

static char *campaign_text(const char *scen, const char *vary)
{
    return g_strdup_printf("[campaign]\nscenario = %s\nset = capture\nruns = 400\nparallel = 2\nseed = 7\n"
                           "times = 10; 20\n[vary]\n%s",
                           scen, vary);
}

START_TEST(draws_repeatable_in_range_and_written_exactly)
{
    char *dir = tp_dir_new("hil-campaign");
    char *scen = write_file(dir, "s.ini", kScenario);
    char *text = campaign_text(scen, "truth.m0 = uniform 560 740\n"
                                     "truth.b0 = normal 0.54 0.01; fixed 0.005; uniform 0.78 0.85\n");
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    ck_assert_int_eq(c->n_vars, 2);
    ck_assert_int_eq(c->n_times, 2);
    double sum = 0, sum2 = 0;
    for (long k = 0; k < c->runs; k++) {
        double a[2][CAMPAIGN_MAX_COMPONENTS] = {{0}}, b[2][CAMPAIGN_MAX_COMPONENTS] = {{0}};
        campaign_draw(c, k, a);
        campaign_draw(c, k, b);
        ck_assert_mem_eq(a, b, sizeof a);
        ck_assert(a[0][0] >= 560 && a[0][0] < 740);
        ck_assert_double_eq(a[1][1], 0.005);
        ck_assert(a[1][2] >= 0.78 && a[1][2] < 0.85);
        sum += a[1][0];
        sum2 += a[1][0] * a[1][0];
        if (k % 50 == 0) {
            /* The written scenario holds exactly the drawn values. */
            char *out = g_build_filename(dir, "run.ini", NULL);
            ck_assert_int_eq(campaign_write_scenario(c, k, out, &err), 0);
            hil_config_t *cfg = hil_config_load(out, &err);
            ck_assert_ptr_nonnull(cfg);
            double m0, b0[3], v[3];
            ck_assert_int_eq(hil_config_get_double(cfg, "truth", "m0", &m0, &err), 0);
            ck_assert_int_eq(hil_config_get_doubles(cfg, "truth", "b0", b0, 3, &err), 0);
            ck_assert_int_eq(hil_config_get_doubles(cfg, "target", "v", v, 3, &err), 0);
            ck_assert_double_eq(m0, a[0][0]);
            for (int i = 0; i < 3; i++)
                ck_assert_double_eq(b0[i], a[1][i]);
            ck_assert_double_eq(v[0], 0.002); /* not varied: as in the base */
            ck_assert_int_eq(hil_config_finish(cfg, &err), 0);
            hil_config_destroy(cfg);
            g_free(out);
        }
    }
    double mean = sum / (double)c->runs, sd = sqrt(sum2 / (double)c->runs - mean * mean);
    ck_assert_double_eq_tol(mean, 0.54, 4 * 0.01 / sqrt((double)c->runs));
    ck_assert_double_eq_tol(sd, 0.01, 0.0015);
    /* Runs draw different values. */
    double a0[2][CAMPAIGN_MAX_COMPONENTS], a1[2][CAMPAIGN_MAX_COMPONENTS];
    campaign_draw(c, 0, a0);
    campaign_draw(c, 1, a1);
    ck_assert(a0[0][0] != a1[0][0]);
    campaign_destroy(c);
    g_free(text);
    g_free(path);
    g_free(scen);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(bad_campaign_files_name_file_and_line)
{
    char *dir = tp_dir_new("hil-campaign-bad");
    char *scen = write_file(dir, "s.ini", kScenario);
    const struct {
        const char *vary, *expect;
    } cases[] = {
        {"truth.m0 = uniform 740 560\n", "[vary] truth.m0"},           /* lo > hi */
        {"truth.m0 = gaussian 1 2\n", "[vary] truth.m0"},              /* unknown distribution */
        {"truth.b0 = uniform 0 1; uniform 0 1\n", "[vary] truth.b0"},  /* 2 of 3 components */
        {"truth.mass = fixed 3\n", "[vary] truth.mass"},               /* not in the scenario */
        {"m0 = fixed 3\n", "[vary] m0"},                               /* no group */
        {"truth.m0 = fixed 3\n[extra]\nx = 1\n", "[extra]"},           /* a group nobody reads */
    };
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        char *text = campaign_text(scen, cases[i].vary);
        char *path = write_file(dir, "c.ini", text);
        GError *err = NULL;
        campaign_t *c = campaign_load(path, &err);
        ck_assert_msg(!c, "case %zu loaded", i);
        ck_assert_ptr_nonnull(err);
        ck_assert_msg(strstr(err->message, path) && strstr(err->message, cases[i].expect), "case %zu: %s", i,
                      err->message);
        g_error_free(err);
        g_free(text);
        g_free(path);
    }
    g_free(scen);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(quantiles_of_sorted_values)
{
    double v[101];
    for (int i = 0; i <= 100; i++)
        v[i] = (double)((i * 37) % 101); /* 0..100 shuffled */
    ck_assert_double_eq_tol(campaign_quantile(v, 101, 0.5), 50.0, 1e-12);
    ck_assert_double_eq_tol(campaign_quantile(v, 101, 0.95), 95.0, 1e-12);
    ck_assert_double_eq_tol(campaign_quantile(v, 101, 1.0), 100.0, 1e-12);
    v[3] = NAN;
    ck_assert(isfinite(campaign_quantile(v, 101, 0.5)));
    double none[2] = {NAN, NAN};
    ck_assert(isnan(campaign_quantile(none, 2, 0.5)));
}
END_TEST

/* The summary parser reads back what the report's JSON writer wrote. */
START_TEST(summary_parser_reads_report_json)
{
    report_t *r = report_create();
    const double b0[3] = {0.539, 0.005, 0.813};
    report_set_truth(r, 648.0, b0);
    const double times[] = {5.0, 10.0};
    report_set_sample_times(r, times, 2);
    for (int k = 0; k <= 60; k++) {
        hil_mass_estimate_t e;
        memset(&e, 0, sizeof e);
        e.utime = (int64_t)k * 250000;
        e.method = 2;
        e.in_use = 1;
        e.m0 = 648.0 + 30.0 - 0.5 * k;
        e.b0_B[0] = b0[0] + 0.003;
        e.b0_B[1] = b0[1] - 0.001;
        e.b0_B[2] = b0[2];
        report_add_estimate(r, &e);
        hil_controller_status_t s;
        memset(&s, 0, sizeof s);
        s.utime = e.utime;
        s.mode = k >= 40 ? HIL_CONTROLLER_STATUS_T_MODE_CAPTURED : HIL_CONTROLLER_STATUS_T_MODE_APPROACH;
        report_add_controller(r, &s);
    }
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    report_write_json(r, f);
    fclose(f);
    campaign_result_t res = {0};
    campaign_parse_summary(buf, &res);
    ck_assert(res.ok);
    ck_assert(res.captured);
    ck_assert_str_eq(res.method, "integral");
    ck_assert_double_eq_tol(res.capture_time_s, 10.0, 1e-9);
    ck_assert_double_eq_tol(res.m0_true_kg, 648.0, 1e-9);
    ck_assert_double_eq_tol(res.m0_err_kg, 0.0, 1e-6);
    ck_assert_double_eq_tol(res.b0_err_m[0], 0.003, 1e-9);
    ck_assert_double_eq_tol(res.b0_err_m[1], -0.001, 1e-9);
    ck_assert_double_eq_tol(res.m0_err_at[0], 30.0 - 0.5 * 20, 1e-6);
    ck_assert_double_eq_tol(res.m0_err_at[1], 30.0 - 0.5 * 40, 1e-6);
    ck_assert(isnan(res.final_dP_m)); /* no truth in this run: null */
    free(buf);
    report_destroy(r);
    campaign_parse_summary("not json", &res);
    ck_assert(!res.ok);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("campaign");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, draws_repeatable_in_range_and_written_exactly);
    tcase_add_test(tc, bad_campaign_files_name_file_and_line);
    tcase_add_test(tc, quantiles_of_sorted_values);
    tcase_add_test(tc, summary_parser_reads_report_json);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
