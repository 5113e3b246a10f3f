/* Campaign core: repeatable per-run draws inside their ranges, scenarios
 * written with exactly the drawn values, draws relative to other keys and
 * log-uniform ones, the shipped span campaign's draws inside the span of
 * issue 17 over many seeds, campaign-file errors with file and line,
 * quantiles, the pre-run check (its command from the set, its verdict, and
 * the real hil-controller's), and the summary parser read back from the
 * report's own JSON writer (two independent pieces of code agreeing). */
#include <check.h>
#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "common/hil_config.h"
#include "testproc.h"
#include "testrand.h"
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
        {"truth.m0 = loguniform 0 10\n", "[vary] truth.m0"},           /* log-uniform from 0 */
        {"truth.m0 = loguniform 10 1\n", "[vary] truth.m0"},           /* lo > hi */
        {"truth.m0 = target.v * uniform 1 2\n", "[vary] truth.m0"},    /* 3 components for 1 */
        {"truth.m0 = truth.mass * fixed 2\n", "[vary] truth.m0"},      /* no such key */
        {"truth.m0 = truth.m0 - fixed 2\n", "[vary] truth.m0"},        /* no such op */
        {"truth.b0 = truth.m0 + fixed 1; fixed 0; fixed 0\ntruth.m0 = fixed 3\n", "[vary] truth.b0"}, /* drawn below */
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

static const char kScenarioNom[] = "[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\n[nominal]\nm0 = 680\n"
                                   "b0 = 0.5; 0; 0.8\n[target]\nv = 0.002; -0.001; 0.0005\n";

/* A draw relative to another key adds to or multiplies its value of the
 * same run (drawn above, or the base's); log-uniform draws are uniform in
 * log. */
START_TEST(relative_and_loguniform_draws)
{
    char *dir = tp_dir_new("hil-campaign-rel");
    char *scen = write_file(dir, "s.ini", kScenarioNom);
    char *text = campaign_text(scen, "truth.m0 = loguniform 100 10000\n"
                                     "nominal.m0 = truth.m0 * uniform 0.5 1.5\n"
                                     "nominal.b0 = truth.b0 + uniform -0.3 0.3; fixed 0.25; truth.m0 * fixed 0.001\n"
                                     "target.v = target.v + fixed 0.001; target.v * fixed 2; fixed 0\n");
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    ck_assert_int_eq(c->n_vars, 4);
    double sl = 0, sl2 = 0;
    for (long k = 0; k < c->runs; k++) {
        double a[4][CAMPAIGN_MAX_COMPONENTS];
        campaign_draw(c, k, a);
        ck_assert(a[0][0] >= 100 && a[0][0] <= 10000);
        ck_assert(a[1][0] >= 0.5 * a[0][0] && a[1][0] <= 1.5 * a[0][0]);
        /* truth.b0 is not varied: the base's, component by component */
        ck_assert(fabs(a[2][0] - 0.539) <= 0.3);
        ck_assert_double_eq(a[2][1], 0.25);
        ck_assert_double_eq(a[2][2], a[0][0] * 0.001); /* a one-component reference */
        ck_assert_double_eq(a[3][0], 0.002 + 0.001);
        ck_assert_double_eq(a[3][1], -0.001 * 2); /* its own base value */
        ck_assert_double_eq(a[3][2], 0.0);
        sl += log10(a[0][0]);
        sl2 += log10(a[0][0]) * log10(a[0][0]);
        if (k % 100 == 0) {
            char *out = g_build_filename(dir, "run.ini", NULL);
            ck_assert_int_eq(campaign_write_scenario(c, k, out, &err), 0);
            hil_config_t *cfg = hil_config_load(out, &err);
            ck_assert_ptr_nonnull(cfg);
            double m0n, b0n[3];
            ck_assert_int_eq(hil_config_get_double(cfg, "nominal", "m0", &m0n, &err), 0);
            ck_assert_int_eq(hil_config_get_doubles(cfg, "nominal", "b0", b0n, 3, &err), 0);
            ck_assert_double_eq(m0n, a[1][0]);
            for (int i = 0; i < 3; i++)
                ck_assert_double_eq(b0n[i], a[2][i]);
            hil_config_destroy(cfg);
            g_free(out);
        }
    }
    /* log10 of the mass uniform on [2, 4]: mean 3, sd 2/sqrt(12) */
    double n = (double)c->runs, mean = sl / n, sd = sqrt(sl2 / n - mean * mean);
    ck_assert_double_eq_tol(mean, 3.0, 4 * 0.577 / sqrt(n));
    ck_assert_double_eq_tol(sd, 2.0 / sqrt(12.0), 0.05);
    campaign_destroy(c);
    g_free(text);
    g_free(path);
    g_free(scen);
    tp_dir_remove(dir);
}
END_TEST

static int var_index(const campaign_t *c, const char *group, const char *key)
{
    for (int v = 0; v < c->n_vars; v++)
        if (strcmp(c->vars[v].group, group) == 0 && strcmp(c->vars[v].key, key) == 0)
            return v;
    ck_abort_msg("config/campaign/span.ini does not vary %s.%s", group, key);
    return -1;
}

/* Property: over many seeds, every draw of the shipped span campaign lies
 * in the span of issue 17 (true m0 150-2000 kg, nominal m0 within +-50 %,
 * nominal b0 within 0.3 m of the true one per axis, drift within 5 mm/s per
 * axis), is the same when drawn again or from a freshly loaded file, and the
 * draws together reach the span's ends. */
START_TEST(span_campaign_draws_stay_in_the_span)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0); /* the file names its base scenario from the root */
    GError *err = NULL;
    campaign_t *c = campaign_load("config/campaign/span.ini", &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    campaign_t *again = campaign_load("config/campaign/span.ini", &err);
    ck_assert_ptr_nonnull(again);
    const int im = var_index(c, "truth", "m0"), inm = var_index(c, "nominal", "m0");
    const int ib = var_index(c, "truth", "b0"), inb = var_index(c, "nominal", "b0");
    const int iv = var_index(c, "target", "v");
    ck_assert_int_le(c->n_vars, 8);
    double m_min = INFINITY, m_max = 0, r_min = INFINITY, r_max = 0, db_max = 0, v_max = 0;
    long below = 0, total = 0;
    const uint64_t shipped = c->seed;
    rng_seed(17);
    for (int s = 0; s < 200; s++) {
        /* the shipped seed, small seeds and arbitrary 64-bit ones */
        (void)rnd();
        uint64_t seed = s == 0 ? shipped : s < 100 ? (uint64_t)s : rng_state;
        c->seed = again->seed = seed;
        for (long k = 0; k < c->runs; k++) {
            double a[8][CAMPAIGN_MAX_COMPONENTS], b[8][CAMPAIGN_MAX_COMPONENTS], d[8][CAMPAIGN_MAX_COMPONENTS];
            memset(a, 0, sizeof a);
            memset(b, 0, sizeof b);
            memset(d, 0, sizeof d);
            campaign_draw(c, k, a);
            campaign_draw(c, k, b);
            campaign_draw(again, k, d);
            ck_assert_msg(memcmp(a, b, sizeof a) == 0 && memcmp(a, d, sizeof a) == 0,
                          "seed %" G_GUINT64_FORMAT " run %ld: not repeatable", seed, k);
            double m = a[im][0], ratio = a[inm][0] / m;
            ck_assert_msg(m >= 150.0 && m <= 2000.0, "seed %" G_GUINT64_FORMAT " run %ld: m0 %g", seed, k, m);
            ck_assert_msg(ratio >= 0.5 && ratio <= 1.5, "seed %" G_GUINT64_FORMAT " run %ld: nominal/true %g",
                          seed, k, ratio);
            for (int i = 0; i < 3; i++) {
                double db = a[inb][i] - a[ib][i];
                ck_assert_msg(fabs(db) <= 0.3 + 1e-12, "seed %" G_GUINT64_FORMAT " run %ld: b0 offset %g", seed,
                              k, db);
                ck_assert_msg(fabs(a[iv][i]) <= 0.005, "seed %" G_GUINT64_FORMAT " run %ld: drift %g", seed, k,
                              a[iv][i]);
                db_max = fmax(db_max, fabs(db));
                v_max = fmax(v_max, fabs(a[iv][i]));
            }
            m_min = fmin(m_min, m);
            m_max = fmax(m_max, m);
            r_min = fmin(r_min, ratio);
            r_max = fmax(r_max, ratio);
            below += m < sqrt(150.0 * 2000.0);
            total++;
        }
    }
    /* the span is reached, and log-uniformly: half the masses below the geometric mean */
    ck_assert(m_min < 155.0 && m_max > 1950.0);
    ck_assert(r_min < 0.51 && r_max > 1.49);
    ck_assert(db_max > 0.299 && v_max > 0.00499);
    ck_assert_double_eq_tol((double)below / (double)total, 0.5, 4 * 0.5 / sqrt((double)total));
    /* other seeds, other draws */
    double x[8][CAMPAIGN_MAX_COMPONENTS], y[8][CAMPAIGN_MAX_COMPONENTS];
    c->seed = 1;
    campaign_draw(c, 0, x);
    c->seed = 2;
    campaign_draw(c, 0, y);
    ck_assert(x[im][0] != y[im][0]);
    campaign_destroy(c);
    campaign_destroy(again);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

/* The pre-run check: the set's own hil-controller command with
 * --check-scenario, its verdict from the exit status and the controller's
 * sentence, and the real controller's verdict on a reachable and on an
 * unreachable scenario. */
START_TEST(pre_run_check_command_and_verdict)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    char *dir = tp_dir_new("hil-campaign-check");
    char *text = campaign_text("config/scenario/paper.ini", "truth.m0 = uniform 560 740\n");
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    char *bin = tp_bin("");
    char **argv = campaign_check_argv(c, "S.ini", bin, &err);
    ck_assert_msg(argv, "%s", err ? err->message : "");
    guint n = g_strv_length(argv);
    ck_assert(g_str_has_suffix(argv[0], "/hil-controller"));
    ck_assert_str_eq(argv[n - 1], "--check-scenario=S.ini");
    ck_assert(g_strv_contains((const gchar *const *)argv, "--scenario=S.ini"));
    ck_assert(g_strv_contains((const gchar *const *)argv, "--config=config/controller.ini"));
    g_strfreev(argv);
    /* the identification set checks with its own controller config */
    g_free(c->set);
    c->set = g_strdup("config/sets/capture-ident.ini");
    argv = campaign_check_argv(c, "S.ini", bin, &err);
    ck_assert_ptr_nonnull(argv);
    ck_assert(g_strv_contains((const gchar *const *)argv, "--config=config/controller_ident.ini"));
    g_strfreev(argv);
    /* a set without a controller: nothing to check with, and no error */
    g_free(c->set);
    c->set = g_strdup("config/sets/plant-side.ini");
    ck_assert_ptr_null(campaign_check_argv(c, "S.ini", bin, &err));
    ck_assert_ptr_null(err);
    g_free(c->set);
    c->set = g_strdup("config/sets/no-such-set.ini");
    ck_assert_ptr_null(campaign_check_argv(c, "S.ini", bin, &err));
    ck_assert_ptr_nonnull(err);
    g_clear_error(&err);

    char why[256];
    ck_assert_int_eq(campaign_check_verdict(0, "hil-controller: S.ini: capture pose reachable: ...\n", why, sizeof why),
                     CAMPAIGN_CHECK_OK);
    ck_assert_int_eq(campaign_check_verdict(2, "hil-controller: S.ini: scenario refused: joint 6 comes within 2.7 deg "
                                               "of its limit on the approach (required: 10.0 deg)\n",
                                            why, sizeof why),
                     CAMPAIGN_CHECK_REFUSED);
    ck_assert_str_eq(why, "joint 6 comes within 2.7 deg of its limit on the approach (required: 10.0 deg)");
    ck_assert_int_eq(campaign_check_verdict(2, "hil-controller: S.ini:22: [nominal] m0: expected a number in [1, "
                                               "1e+06], got '-3'\n\n",
                                            why, sizeof why),
                     CAMPAIGN_CHECK_ERROR);
    ck_assert_ptr_nonnull(strstr(why, "[nominal] m0"));
    ck_assert_int_eq(campaign_check_verdict(127, NULL, why, sizeof why), CAMPAIGN_CHECK_ERROR);
    ck_assert_int_eq(campaign_check_verdict(0, "", why, 0), CAMPAIGN_CHECK_OK); /* no room for a sentence */

    /* the real controller: the paper scenario passes; with the arm of its
     * first version (docs/CONTROLLER.md) the capture point is not where the
     * arm can capture it */
    g_free(c->set);
    c->set = g_strdup("config/sets/capture.ini");
    gchar *paper = NULL;
    ck_assert(g_file_get_contents("config/scenario/paper.ini", &paper, NULL, NULL));
    GRegex *re = g_regex_new("^theta = .*$", G_REGEX_MULTILINE, 0, NULL);
    gchar *first = g_regex_replace_literal(re, paper, -1, 0, "theta = 2.6; 0.9; -2.0; 0.5; 1.0; 0.3", 0, NULL);
    g_regex_unref(re);
    char *bad = write_file(dir, "first.ini", first);
    const char *scn[] = {"config/scenario/paper.ini", bad};
    const campaign_check_t want[] = {CAMPAIGN_CHECK_OK, CAMPAIGN_CHECK_REFUSED};
    for (int i = 0; i < 2; i++) {
        argv = campaign_check_argv(c, scn[i], bin, &err);
        ck_assert_msg(argv, "%s", err ? err->message : "");
        gchar *out = NULL, *errout = NULL;
        gint st = 0;
        ck_assert(g_spawn_sync(NULL, argv, NULL, G_SPAWN_DEFAULT, NULL, NULL, &out, &errout, &st, &err));
        char *both = g_strconcat(out, errout, NULL);
        int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
        ck_assert_msg(campaign_check_verdict(code, both, why, sizeof why) == want[i], "%s: exit %d: %s", scn[i],
                      code, both);
        if (want[i] == CAMPAIGN_CHECK_REFUSED)
            ck_assert_msg(why[0] && !strchr(why, '\n'), "why: '%s'", why);
        g_free(both);
        g_free(out);
        g_free(errout);
        g_strfreev(argv);
    }
    /* the table names each run the check did not let through */
    campaign_result_t res[2];
    for (int i = 0; i < 2; i++) {
        memset(&res[i], 0, sizeof res[i]);
        res[i].exit_code = -1;
        campaign_parse_summary(NULL, &res[i]);
    }
    res[0].check = CAMPAIGN_CHECK_OK;
    res[1].check = CAMPAIGN_CHECK_REFUSED;
    g_strlcpy(res[1].why, "joint 6 at its limit", sizeof res[1].why);
    campaign_parse_summary("not json", &res[1]); /* keeps the verdict */
    ck_assert_int_eq(res[1].check, CAMPAIGN_CHECK_REFUSED);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    campaign_print_table(c, res, 2, f);
    fclose(f);
    ck_assert_ptr_nonnull(strstr(buf, "1 passed, 1 not capturable by the model"));
    ck_assert_ptr_nonnull(strstr(buf, "run 1: not capturable by the model: joint 6 at its limit"));
    free(buf);
    g_free(bad);
    g_free(first);
    g_free(paper);
    g_free(bin);
    campaign_destroy(c);
    g_free(text);
    g_free(path);
    tp_dir_remove(dir);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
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
    tcase_add_test(tc, relative_and_loguniform_draws);
    tcase_add_test(tc, span_campaign_draws_stay_in_the_span);
    tcase_add_test(tc, pre_run_check_command_and_verdict);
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
