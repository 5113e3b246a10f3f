/* Report core and plot shim: invariants computed from synthetic truth, the
 * summary, and PNG figures that exist and are PNG. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tools/plot.h"
#include "tools/report.h"

START_TEST(tick_step_is_round_and_covers_span)
{
    const double spans[] = {1e-9, 3.7e-4, 0.02, 1.0, 7.3, 120.0, 648.0, 5e6};
    for (size_t i = 0; i < sizeof spans / sizeof spans[0]; i++) {
        double s = hil_plot_tick_step(spans[i], 6);
        double mant = s / pow(10.0, floor(log10(s)));
        ck_assert_msg(fabs(mant - 1) < 1e-9 || fabs(mant - 2) < 1e-9 || fabs(mant - 5) < 1e-9,
                      "step %g for span %g is not 1, 2 or 5 x 10^k", s, spans[i]);
        double ticks = spans[i] / s;
        ck_assert_msg(ticks >= 2.0 && ticks <= 12.0, "%g ticks for span %g", ticks, spans[i]);
    }
    ck_assert_double_eq(hil_plot_tick_step(0.0, 6), 1.0);
    ck_assert_double_eq(hil_plot_tick_step(NAN, 6), 1.0);
}
END_TEST

static hil_plant_truth_t truth_at(double t)
{
    hil_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime = (int64_t)llround(t * 1e6);
    /* centroid drifts along x by 1e-6 t^2, angular momentum along z by 1e-3 t */
    m.com_I[0] = 1.0 + 1e-6 * t * t;
    m.com_I[1] = -2.0;
    m.h_ang_I[2] = 0.5 + 1e-3 * t;
    m.p_lin_I[1] = 1e-8 * sin(t);
    m.q_IB[0] = 1.0;
    return m;
}

START_TEST(invariants_from_truth)
{
    report_t *r = report_create();
    ck_assert_double_eq(report_com_drift(r), -1.0);
    double pmax = 0.0;
    for (int k = 0; k <= 1000; k++) {
        double t = 0.01 * k;
        hil_plant_truth_t m = truth_at(t);
        report_count(r, "PLANT_TRUTH", m.utime, 1);
        report_add_truth(r, &m);
        pmax = fmax(pmax, fabs(m.p_lin_I[1]));
    }
    ck_assert_double_eq_tol(report_com_drift(r), 1e-6 * 100.0, 1e-15);
    ck_assert_double_eq_tol(report_angular_momentum_drift(r), 1e-3 * 10.0, 1e-12);
    ck_assert_double_eq_tol(report_max_linear_momentum(r), pmax, 1e-20);

    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    report_print_summary(r, f);
    fclose(f);
    ck_assert_ptr_nonnull(strstr(buf, "PLANT_TRUTH"));
    ck_assert_ptr_nonnull(strstr(buf, "1001 msgs"));
    ck_assert_ptr_nonnull(strstr(buf, "100.0 Hz"));
    ck_assert_ptr_nonnull(strstr(buf, "com_drift_m: 1.000e-04"));
    free(buf);
    report_destroy(r);
}
END_TEST

static int is_png(const char *path)
{
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    unsigned char b[8];
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    size_t n = fread(b, 1, 8, f);
    fclose(f);
    return n == 8 && memcmp(b, sig, 8) == 0;
}

START_TEST(figures_are_png_and_only_for_present_data)
{
    char *dir = g_dir_make_tmp("hil-report-XXXXXX", NULL);
    ck_assert_ptr_nonnull(dir);
    report_t *r = report_create();
    const double b0[3] = {0.539, 0.005, 0.813};
    report_set_truth(r, 648.0, b0);
    for (int k = 0; k < 50; k++) {
        hil_plant_truth_t m = truth_at(0.1 * k);
        report_add_truth(r, &m);
        hil_mass_estimate_t e;
        memset(&e, 0, sizeof e);
        e.utime = m.utime;
        e.m0 = 680.0 - 0.5 * k;
        e.b0_B[0] = 0.5;
        e.b0_B[2] = 0.8;
        report_add_estimate(r, &e);
    }
    int n = report_write_figures(r, dir);
    /* truth gives base_rate, com_drift, angular_momentum_drift; estimates fig8a, fig8b */
    ck_assert_int_eq(n, 5);
    const char *expect[] = {"base_rate.png", "com_drift.png", "angular_momentum_drift.png", "fig8a_m0_error.png",
                            "fig8b_b0_error.png"};
    for (size_t i = 0; i < 5; i++) {
        char *p = g_build_filename(dir, expect[i], NULL);
        ck_assert_msg(is_png(p), "%s is not a PNG", p);
        g_remove(p);
        g_free(p);
    }
    char *absent = g_build_filename(dir, "joint_rates.png", NULL);
    ck_assert(!g_file_test(absent, G_FILE_TEST_EXISTS));
    g_free(absent);
    hil_plot_t *p = hil_plot_create(300, 200, "t", "x", "y");
    ck_assert_int_eq(hil_plot_write_png(p, "/nonexistent-dir/x.png"), -1);
    hil_plot_destroy(p);
    ck_assert_ptr_null(hil_plot_create(10, 10, "too small", "x", "y"));
    report_destroy(r);
    g_rmdir(dir);
    g_free(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("report");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, tick_step_is_round_and_covers_span);
    tcase_add_test(tc, invariants_from_truth);
    tcase_add_test(tc, figures_are_png_and_only_for_present_data);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
