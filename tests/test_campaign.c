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
#include "common/hil_rand.h"
#include "report/report.h"
#include "testproc.h"
#include "testrand.h"
#include "campaign/campaign.h"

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
            ck_assert_int_eq(campaign_write_scenario(c, k, -1, out, &err), 0);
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
        {"truth.m0 = uniform 740 560\n", "[vary] truth.m0"},          /* lo > hi */
        {"truth.m0 = gaussian 1 2\n", "[vary] truth.m0"},             /* unknown distribution */
        {"truth.b0 = uniform 0 1; uniform 0 1\n", "[vary] truth.b0"}, /* 2 of 3 components */
        {"truth.mass = fixed 3\n", "[vary] truth.mass"},              /* not in the scenario */
        {"m0 = fixed 3\n", "[vary] m0"},                              /* no group */
        {"truth.m0 = fixed 3\n[extra]\nx = 1\n", "[extra]"},          /* a group nobody reads */
        {"truth.m0 = loguniform 0 10\n", "[vary] truth.m0"},          /* log-uniform from 0 */
        {"truth.m0 = loguniform 10 1\n", "[vary] truth.m0"},          /* lo > hi */
        {"truth.m0 = target.v * uniform 1 2\n", "[vary] truth.m0"},   /* 3 components for 1 */
        {"truth.m0 = truth.mass * fixed 2\n", "[vary] truth.m0"},     /* no such key */
        {"truth.m0 = truth.m0 - fixed 2\n", "[vary] truth.m0"},       /* no such op */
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
            ck_assert_int_eq(campaign_write_scenario(c, k, -1, out, &err), 0);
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
            ck_assert_msg(ratio >= 0.5 && ratio <= 1.5, "seed %" G_GUINT64_FORMAT " run %ld: nominal/true %g", seed, k,
                          ratio);
            for (int i = 0; i < 3; i++) {
                double db = a[inb][i] - a[ib][i];
                ck_assert_msg(fabs(db) <= 0.3 + 1e-12, "seed %" G_GUINT64_FORMAT " run %ld: b0 offset %g", seed, k, db);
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

/* The identification campaigns draw what the span campaign draws: the
 * same seed and ranges, run for run (the rig's a prefix of the test
 * camera's), on their sets; ident_span reaches 40 runs past the pre-run
 * check only with more draws (its file says how many). */
START_TEST(ident_campaigns_draw_the_span)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    GError *err = NULL;
    campaign_t *span = campaign_load("config/campaign/span.ini", &err);
    ck_assert_msg(span, "%s", err ? err->message : "");
    const char *files[] = {"config/campaign/ident_span.ini", "config/campaign/ident_rig.ini"};
    const char *sets[] = {"config/sets/ident-fakecam.ini", "config/sets/capture-ident-light.ini"};
    for (int f = 0; f < 2; f++) {
        campaign_t *c = campaign_load(files[f], &err);
        ck_assert_msg(c, "%s", err ? err->message : "");
        ck_assert_str_eq(c->set, sets[f]);
        ck_assert_str_eq(c->scenario, span->scenario);
        ck_assert_int_eq(c->n_vars, span->n_vars);
        for (int v = 0; v < c->n_vars; v++) {
            ck_assert_str_eq(c->vars[v].group, span->vars[v].group);
            ck_assert_str_eq(c->vars[v].key, span->vars[v].key);
        }
        ck_assert(c->seed == span->seed);
        for (long k = 0; k < c->runs; k++) {
            double a[8][CAMPAIGN_MAX_COMPONENTS], b[8][CAMPAIGN_MAX_COMPONENTS];
            memset(a, 0, sizeof a);
            memset(b, 0, sizeof b);
            campaign_draw(c, k, a);
            campaign_draw(span, k, b);
            ck_assert_msg(memcmp(a, b, sizeof a) == 0, "%s run %ld draws otherwise", files[f], k);
        }
        ck_assert_int_ge(c->runs, f == 0 ? 40 : 12);
        campaign_destroy(c);
    }
    campaign_destroy(span);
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
    ck_assert_int_eq(campaign_check_verdict(2,
                                            "hil-controller: S.ini: scenario refused: joint 6 comes within 2.7 deg "
                                            "of its limit on the approach (required: 10.0 deg)\n",
                                            why, sizeof why),
                     CAMPAIGN_CHECK_REFUSED);
    ck_assert_str_eq(why, "joint 6 comes within 2.7 deg of its limit on the approach (required: 10.0 deg)");
    ck_assert_int_eq(campaign_check_verdict(2,
                                            "hil-controller: S.ini:22: [nominal] m0: expected a number in [1, "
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
        ck_assert_msg(campaign_check_verdict(code, both, why, sizeof why) == want[i], "%s: exit %d: %s", scn[i], code,
                      both);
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
        e.sigma_m0 = 5.0 + k;
        e.crb_m0 = 4.0 + k;
        for (int i = 0; i < 3; i++) {
            e.sigma_b0_B[i] = 0.001 * (i + 1);
            e.crb_b0_B[i] = 0.0005 * (i + 1);
        }
        report_add_estimate(r, &e);
        /* paper: an estimate without a sigma or a bound yet (< 0: none) */
        hil_mass_estimate_t p = e;
        p.method = 0;
        p.in_use = 0;
        p.m0 = 700.0;
        p.sigma_m0 = p.crb_m0 = -1;
        for (int i = 0; i < 3; i++)
            p.sigma_b0_B[i] = p.crb_b0_B[i] = -1;
        report_add_estimate(r, &p);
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
    ck_assert_double_eq_tol(res.m0_err_kg, 30.0 - 0.5 * 40, 1e-6); /* at the CAPTURED decision, k = 40 */
    ck_assert_double_eq_tol(res.b0_err_m[0], 0.003, 1e-9);
    ck_assert_double_eq_tol(res.b0_err_m[1], -0.001, 1e-9);
    ck_assert_double_eq_tol(res.m0_err_at[0], 30.0 - 0.5 * 20, 1e-6);
    ck_assert_double_eq_tol(res.m0_err_at[1], 30.0 - 0.5 * 40, 1e-6);
    ck_assert(isnan(res.final_dP_m)); /* no truth in this run: null */
    /* every method's error, sigma and bound at the CAPTURED decision (k = 40) */
    const campaign_est_t *in = &res.est[2], *pa = &res.est[0];
    ck_assert(in->present && pa->present && !res.est[1].present);
    ck_assert_double_eq_tol(in->err[0], 30.0 - 0.5 * 40, 1e-6);
    ck_assert_double_eq_tol(in->sigma[0], 5.0 + 40, 1e-6);
    ck_assert_double_eq_tol(in->crb[0], 4.0 + 40, 1e-6);
    ck_assert_double_eq_tol(in->err[1], 0.003, 1e-9);
    ck_assert_double_eq_tol(in->err[2], -0.001, 1e-9);
    for (int i = 0; i < 3; i++) {
        ck_assert_double_eq_tol(in->sigma[1 + i], 0.001 * (i + 1), 1e-12);
        ck_assert_double_eq_tol(in->crb[1 + i], 0.0005 * (i + 1), 1e-12);
    }
    ck_assert_double_eq_tol(pa->err[0], 52.0, 1e-6);
    for (int i = 0; i < 4; i++)
        ck_assert(isnan(pa->sigma[i]) && isnan(pa->crb[i]));
    free(buf);
    report_destroy(r);
    campaign_parse_summary("not json", &res);
    ck_assert(!res.ok);
}
END_TEST

/* The chi-square quantile against tabulated values and the closed form of
 * 2 degrees (-2 ln(1 - p)); the Wilson interval at its closed-form ends. */
START_TEST(chi2_quantile_and_wilson_interval)
{
    const struct {
        double p, k, q;
    } tab[] = {
        {0.975, 40, 59.3417}, {0.025, 40, 24.4330}, {0.975, 1, 5.02389},  {0.025, 1, 0.000982069},
        {0.95, 10, 18.3070},  {0.025, 12, 4.40379}, {0.975, 12, 23.3367}, {0.5, 200, 199.3345},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(tab); i++) {
        double q = campaign_chi2_quantile(tab[i].p, tab[i].k);
        ck_assert_msg(fabs(q - tab[i].q) <= 2e-5 * tab[i].q + 1e-9, "chi2(%g, %g) = %.6g, want %.6g", tab[i].p,
                      tab[i].k, q, tab[i].q);
    }
    for (double p = 0.01; p < 1.0; p += 0.01)
        ck_assert_double_eq_tol(campaign_chi2_quantile(p, 2), -2.0 * log(1.0 - p), 1e-9 * (1 - 2 * log(1 - p)));
    ck_assert(isnan(campaign_chi2_quantile(0.0, 3)) && isnan(campaign_chi2_quantile(0.5, 0)));
    const double z = 1.959963985, z2 = z * z;
    double lo, hi;
    campaign_wilson(40, 40, z, &lo, &hi); /* k = n: lower end n / (n + z^2) */
    ck_assert_double_eq_tol(lo, 40.0 / (40.0 + z2), 1e-12);
    ck_assert_double_eq(hi, 1.0);
    campaign_wilson(0, 10, z, &lo, &hi); /* k = 0: upper end z^2 / (n + z^2) */
    ck_assert_double_eq(lo, 0.0);
    ck_assert_double_eq_tol(hi, z2 / (10.0 + z2), 1e-12);
    campaign_wilson(50, 100, z, &lo, &hi); /* symmetric about 1/2 */
    ck_assert_double_eq_tol(lo + hi, 1.0, 1e-12);
    ck_assert_double_eq_tol(hi - lo, 2 * z / (1 + z2 / 100) * sqrt(0.25 / 100 + z2 / 4e4), 1e-12);
    campaign_wilson(0, 0, z, &lo, &hi);
    ck_assert(lo == 0.0 && hi == 1.0);
}
END_TEST

/* The chi-square CDF at x, k degrees, inverting campaign_chi2_quantile. */
static double chi2_cdf(double x, double k)
{
    double lo = 1e-12, hi = 1 - 1e-12;
    for (int i = 0; i < 60; i++) {
        double mid = 0.5 * (lo + hi);
        if (campaign_chi2_quantile(mid, k) < x)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* A run's result with every method absent. */
static void result_empty(campaign_result_t *r)
{
    memset(r, 0, sizeof *r);
    r->exit_code = -1;
    r->check = CAMPAIGN_CHECK_OK;
    campaign_parse_summary(NULL, r);
}

/* A run with a summary and method k's estimate: per component error e,
 * sigma s and bound b (NaN: none). */
static void result_set(campaign_result_t *r, int k, const double e[4], const double s[4], const double b[4])
{
    r->ok = 1;
    r->est[k].present = 1;
    for (int i = 0; i < CAMPAIGN_N_COMPS; i++) {
        r->est[k].err[i] = e[i];
        r->est[k].sigma[i] = s[i];
        r->est[k].crb[i] = b[i];
    }
}

/* Property over many seeded campaigns with a known truth: the errors are
 * N(0, S) per component; paper reports sigma = S (honest), rls 0.5 S (too
 * small: z ~ N(0, 4)), integral 2 S (too conservative: z ~ N(0, 1/4)). The
 * aggregation must find RMS z 1, 2 and 1/2, the shares of |z| <= 3 of the
 * normal law (99.73 %, 86.64 %, ~100 %), intervals that cover those truths
 * about 95 % of the time, and the three verdicts. */
START_TEST(consistency_finds_the_known_truth)
{
    enum { CAMPAIGNS = 250, RUNS = 40 };
    const double S[4] = {12.0, 0.002, 0.003, 0.0015}; /* kg, m */
    const double factor[3] = {1.0, 0.5, 2.0};
    const double tau[3] = {1.0, 2.0, 0.5}; /* the true RMS z */
    /* P(|N(0, tau^2)| <= 3) = erf(3 / (tau sqrt 2)) */
    double share_true[3];
    for (int k = 0; k < 3; k++)
        share_true[k] = erf(3.0 / (tau[k] * sqrt(2.0)));
    const campaign_verdict_t want[3] = {CAMPAIGN_VERDICT_CONSISTENT, CAMPAIGN_VERDICT_SIGMA_TOO_SMALL,
                                        CAMPAIGN_VERDICT_TOO_CONSERVATIVE};
    long right[3] = {0}, consistent[3] = {0}, cover_rms[3] = {0}, cover_share[3] = {0}, cover_bias[3] = {0};
    double sum_z2[3] = {0}, sum_share[3] = {0}, sum_eff[3] = {0};
    long total = 0;
    campaign_result_t *res = g_new(campaign_result_t, RUNS);
    for (uint64_t seed = 1; seed <= CAMPAIGNS; seed++) {
        hil_rand_t rng;
        hil_rand_seed(&rng, seed, 99);
        for (long r = 0; r < RUNS; r++) {
            result_empty(&res[r]);
            for (int k = 0; k < 3; k++) {
                double e[4], s[4], b[4];
                for (int i = 0; i < 4; i++) {
                    e[i] = S[i] * hil_rand_normal(&rng);
                    s[i] = factor[k] * S[i];
                    b[i] = S[i] / (1.0 + 0.5 * k); /* sigma / bound: 1, 0.75, 4 */
                }
                result_set(&res[r], k, e, s, b);
            }
        }
        for (int k = 0; k < 3; k++)
            for (int i = 0; i < 4; i++) {
                campaign_consistency_t c;
                campaign_consistency(res, RUNS, k, i, &c);
                ck_assert_int_eq(c.n, RUNS);
                ck_assert_int_eq(c.uninformative, 0);
                right[k] += c.verdict == want[k];
                consistent[k] += c.verdict == CAMPAIGN_VERDICT_CONSISTENT;
                cover_rms[k] += c.rms_z_lo <= tau[k] && tau[k] <= c.rms_z_hi;
                cover_share[k] += c.share_lo <= share_true[k] && share_true[k] <= c.share_hi;
                cover_bias[k] += fabs(c.bias) <= 1.96 * c.bias_se;
                sum_z2[k] += c.rms_z * c.rms_z;
                sum_share[k] += c.share;
                sum_eff[k] += c.eff_median;
                ck_assert_double_eq_tol(c.eff_min, factor[k] * (1.0 + 0.5 * k), 1e-9); /* 1, 0.75, 4 */
                ck_assert_int_eq(c.n_below_crb, k == 1 ? RUNS : 0);
                /* the RMS error is the truth's S over the runs: within the chi-square spread */
                ck_assert(c.rms_err > 0.55 * S[i] && c.rms_err < 1.45 * S[i]);
            }
        total += 4;
    }
    g_free(res);
    for (int k = 0; k < 3; k++) {
        double n = (double)total;
        /* RMS z^2 is a mean of 40 chi-square(1) variables times tau^2 */
        ck_assert_msg(fabs(sum_z2[k] / n / (tau[k] * tau[k]) - 1.0) < 4 * sqrt(2.0 / RUNS / n), "%s: mean RMS z^2 %g",
                      campaign_method_names[k], sum_z2[k] / n);
        ck_assert_msg(fabs(sum_share[k] / n - share_true[k]) <
                          4 * sqrt(share_true[k] * (1 - share_true[k]) / RUNS / n) + 1e-9,
                      "%s: mean share %g, truth %g", campaign_method_names[k], sum_share[k] / n, share_true[k]);
        /* exact for normal z: 95 % coverage within 4 binomial standard errors */
        ck_assert_msg(fabs((double)cover_rms[k] / n - 0.95) < 4 * sqrt(0.05 * 0.95 / n), "%s: RMS z covered %ld/%ld",
                      campaign_method_names[k], cover_rms[k], total);
        /* Wilson at n = 40 covers the truth with the binomial probability of the counts whose
         * interval holds it: near 95 % at 86.6 %, 89.8 % at 99.73 % (only 0 of 40 beyond 3 sigma) */
        double exact = 0;
        for (long m = 0; m <= RUNS; m++) {
            double lo, hi, p = share_true[k];
            campaign_wilson(m, RUNS, 1.959963985, &lo, &hi);
            double pmf = exp(lgamma(RUNS + 1.0) - lgamma(m + 1.0) - lgamma(RUNS - m + 1.0) + m * log(p) +
                             (RUNS - m) * log1p(-p));
            exact += lo <= p && p <= hi ? pmf : 0.0;
        }
        ck_assert_msg(fabs((double)cover_share[k] / n - exact) < 4 * sqrt(exact * (1 - exact) / n) + 1e-9,
                      "%s: share covered %ld/%ld, exact coverage %g", campaign_method_names[k], cover_share[k], total,
                      exact);
        /* no bias: mean +- 1.96 se covers 0 about 95 % of the time (t with 39 degrees: 94.3 %) */
        ck_assert_msg(fabs((double)cover_bias[k] / n - 0.943) < 4 * sqrt(0.05 * 0.95 / n), "%s: bias covered %ld/%ld",
                      campaign_method_names[k], cover_bias[k], total);
        ck_assert_double_eq_tol(sum_eff[k] / n, factor[k] * (1.0 + 0.5 * k), 1e-9);
    }
    /* honest sigmas: consistent in all but a negligible share (P(chi2_40 > 92.7) ~ 1e-6; 4 of 40 beyond 3
     * sigma ~ 5e-6) */
    ck_assert_int_eq(right[0], total);
    /* too small is missed when RMS z's lower end falls to 1.25: sum z^2 = 4 chi2_40 <= 1.25^2 chi2_40(0.975);
     * too conservative when its upper end reaches 0.8: sum z^2 = chi2_40 / 4 >= 0.8^2 chi2_40(0.025) */
    const double miss[3] = {0, chi2_cdf(1.5625 * campaign_chi2_quantile(0.975, RUNS) / 4, RUNS),
                            1 - chi2_cdf(4 * 0.64 * campaign_chi2_quantile(0.025, RUNS), RUNS)};
    for (int k = 1; k < 3; k++) {
        double n = (double)total, sd = sqrt(miss[k] * (1 - miss[k]) / n);
        ck_assert_msg(fabs((double)(total - right[k]) / n - miss[k]) < 4 * sd, "%s: verdict missed %ld/%ld, want %g",
                      campaign_method_names[k], total - right[k], total, miss[k]);
        ck_assert_msg((double)consistent[k] / n < miss[k] + 4 * sd, "%s: called consistent %ld/%ld",
                      campaign_method_names[k], consistent[k], total);
    }
    ck_assert(miss[1] < 0.03 && miss[2] < 0.03); /* the power of 40 runs against a factor 2 */
}
END_TEST

/* Runs without a sigma are counted as uninformative per method and
 * component, never dropped silently; runs without a summary are not the
 * methods' to count; sigma / bound's median, minimum and the count below 1
 * are exact; too few runs and too many beyond 3 sigma have verdicts of
 * their own; the tables name every method and component. */
START_TEST(consistency_counts_uninformative_runs_and_tails)
{
    enum { RUNS = 100 };
    campaign_result_t *res = g_new(campaign_result_t, RUNS);
    const double nan4[4] = {NAN, NAN, NAN, NAN};
    for (long r = 0; r < RUNS; r++) {
        result_empty(&res[r]);
        if (r % 10 == 9)
            continue; /* no summary: 10 runs */
        res[r].ok = 1;
        /* paper: |z| 0.6 in 80 runs and 3.5 in 10 (alternating signs): RMS z 1.30, share 0.89 */
        double z = (r % 10 == 4) ? 3.5 : 0.6, sgn = r % 2 ? -1 : 1;
        const double e[4] = {sgn * z * 10, sgn * z * 0.002, sgn * z * 0.002, sgn * z * 0.002};
        const double sg[4] = {10, 0.002, 0.002, 0.002};
        /* bounds with sigma / bound = 1 + r / 100, except run 0: 0.5 */
        double f = r == 0 ? 0.5 : 1.0 + (double)r / 100.0;
        const double b[4] = {10 / f, 0.002 / f, 0.002 / f, 0.002 / f};
        result_set(&res[r], 0, e, sg, b);
        /* rls: a sigma for m0 only, in 5 runs (too few); none in the others */
        if (r < 5) {
            const double s1[4] = {10, NAN, -1, 0};
            result_set(&res[r], 1, e, s1, nan4);
        } else {
            result_set(&res[r], 1, e, nan4, nan4);
        }
        /* integral: absent */
    }
    campaign_consistency_t c;
    campaign_consistency(res, RUNS, 0, 0, &c);
    ck_assert_int_eq(c.n_summary, 90);
    ck_assert_int_eq(c.n, 90);
    ck_assert_int_eq(c.uninformative, 0);
    ck_assert_int_eq(c.n_within, 80);
    ck_assert_double_eq_tol(c.rms_z, sqrt((80 * 0.36 + 10 * 12.25) / 90.0), 1e-12);
    ck_assert(c.rms_z_lo <= 1.25 && c.rms_z_hi >= 1.25); /* RMS z would pass */
    ck_assert_double_eq_tol(c.share, 80.0 / 90.0, 1e-12);
    ck_assert(c.share_hi < 0.97);
    ck_assert_int_eq(c.verdict, CAMPAIGN_VERDICT_TAILS);
    ck_assert_int_eq(c.n_eff, 90);
    ck_assert_double_eq_tol(c.eff_min, 0.5, 1e-12);
    ck_assert_int_eq(c.n_below_crb, 1);
    /* the median of 0.5 and 1 + r/100 over the 89 other runs with a summary: the 45th of the 90 sorted */
    double v[90];
    long m = 0;
    for (long r = 0; r < RUNS; r++)
        if (r % 10 != 9)
            v[m++] = r == 0 ? 0.5 : 1.0 + (double)r / 100.0;
    ck_assert_double_eq_tol(c.eff_median, 0.5 * (v[44] + v[45]), 1e-12); /* sorted already */
    /* errors +-0.6 and +-3.5 alternate in sign over runs, not exactly 0: the mean of what is there */
    double sum = 0;
    for (long r = 0; r < RUNS; r++)
        if (r % 10 != 9)
            sum += (r % 2 ? -1 : 1) * ((r % 10 == 4) ? 3.5 : 0.6) * 10;
    ck_assert_double_eq_tol(c.bias, sum / 90, 1e-9);
    campaign_consistency(res, RUNS, 1, 0, &c);
    ck_assert_int_eq(c.n, 5);
    ck_assert_int_eq(c.uninformative, 85);
    ck_assert_int_eq(c.verdict, CAMPAIGN_VERDICT_FEW_RUNS);
    ck_assert_int_eq(c.n_eff, 0);
    ck_assert(isnan(c.eff_median) && isnan(c.eff_min));
    for (int i = 1; i < 4; i++) { /* NaN, -1 and 0 are no sigma */
        campaign_consistency(res, RUNS, 1, i, &c);
        ck_assert_int_eq(c.n, 0);
        ck_assert_int_eq(c.uninformative, 90);
        ck_assert_int_eq(c.verdict, CAMPAIGN_VERDICT_NO_SIGMA);
        ck_assert(isnan(c.rms_z) && isnan(c.bias));
    }
    campaign_consistency(res, RUNS, 2, 3, &c);
    ck_assert_int_eq(c.uninformative, 90);
    ck_assert_int_eq(c.verdict, CAMPAIGN_VERDICT_NO_SIGMA);

    /* the tables: 12 rows each, the verdicts named */
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    campaign_print_consistency(res, RUNS, 1, f);
    fclose(f);
    gchar **lines = g_strsplit(buf, "\n", -1);
    ck_assert_int_eq(g_strv_length(lines), 2 + 12 + 1);
    ck_assert(g_str_has_prefix(lines[2], "| paper | m0 | 90 | 0 | "));
    ck_assert(g_str_has_suffix(lines[2], "| too many beyond 3 sigma |"));
    ck_assert(g_str_has_prefix(lines[6], "| rls | m0 | 5 | 85 | "));
    ck_assert(g_str_has_suffix(lines[6], "| too few runs |"));
    ck_assert(g_str_has_suffix(lines[13], "| no sigma |"));
    g_strfreev(lines);
    free(buf);
    f = open_memstream(&buf, &len);
    campaign_write_consistency_csv(res, RUNS, f);
    fclose(f);
    lines = g_strsplit(buf, "\n", -1);
    ck_assert_int_eq(g_strv_length(lines), 1 + 12 + 1);
    ck_assert(g_str_has_prefix(lines[1], "paper,m0,kg,90,90,0,"));
    ck_assert_msg(strstr(lines[1], ",80,0.888888889,") && g_str_has_suffix(lines[1], ",0.5,1,too many beyond 3 sigma"),
                  "%s", lines[1]);
    ck_assert(g_str_has_prefix(lines[12], "integral,b0z,m,90,0,90,"));
    g_strfreev(lines);
    free(buf);
    f = open_memstream(&buf, &len);
    campaign_write_estimates_csv(res, RUNS, f);
    fclose(f);
    lines = g_strsplit(buf, "\n", -1);
    ck_assert_int_eq(g_strv_length(lines), 1 + 90 * 2 * 4 + 1); /* paper and rls of 90 runs */
    g_strfreev(lines);
    free(buf);
    g_free(res);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("campaign");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, draws_repeatable_in_range_and_written_exactly);
    tcase_add_test(tc, relative_and_loguniform_draws);
    tcase_add_test(tc, span_campaign_draws_stay_in_the_span);
    tcase_add_test(tc, ident_campaigns_draw_the_span);
    tcase_add_test(tc, pre_run_check_command_and_verdict);
    tcase_add_test(tc, bad_campaign_files_name_file_and_line);
    tcase_add_test(tc, quantiles_of_sorted_values);
    tcase_add_test(tc, summary_parser_reads_report_json);
    tcase_add_test(tc, chi2_quantile_and_wilson_interval);
    tcase_add_test(tc, consistency_finds_the_known_truth);
    tcase_add_test(tc, consistency_counts_uninformative_runs_and_tails);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
