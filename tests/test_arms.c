/* A campaign's arms (issue 18): [arm NAME] sections read and checked with
 * file and line; every arm of a draw gets the same drawn scenario but for
 * its own overrides, and the same seed; an arm added to a shipped campaign
 * file reaches the controller's command without code; hil-launch's
 * --append-args; the percentile bootstrap interval of a paired difference
 * covers the true mean at its stated rate over many seeded synthetic
 * campaigns (within binomial bounds), and the pairing takes only the draws
 * where both arms ran; hil-report's arms' metrics against closed forms of a
 * synthetic run; every shipped scenario family loads with its three arms
 * and passes each arm's args to its pre-run check. */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "campaign/campaign.h"
#include "common/hil_config.h"
#include "common/hil_rand.h"
#include "launch/hil_set.h"
#include "report/report.h"
#include "testproc.h"

static char *write_file(const char *dir, const char *name, const char *text)
{
    char *p = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

static const char kScenario[] = "[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\n[nominal]\nm0 = 680\n"
                                "b0 = 0.5; 0; 0.8\n[target]\nv = 0.002; -0.001; 0.0005\n";

static char *campaign_text(const char *scen, const char *extra)
{
    return g_strdup_printf("[campaign]\nscenario = %s\nset = config/sets/ident-fakecam.ini\nruns = 60\nparallel = 2\n"
                           "seed = 11\ntimes = 10\n%s[vary]\ntruth.m0 = loguniform 150 2000\n"
                           "truth.b0 = uniform 0.5 0.58; uniform -0.02 0.02; uniform 0.78 0.85\n"
                           "nominal.m0 = truth.m0 * uniform 0.5 1.5\n"
                           "target.v = uniform -0.002 0.002; fixed 0; fixed 0\n%s",
                           scen, strstr(extra, "baseline") ? extra : "", strstr(extra, "baseline") ? "" : extra);
}

static const char kArms[] = "[arm fixed]\nargs.hil-controller = --fixed-nominal\n"
                            "[arm rls]\nargs.hil-controller = --method=rls\n"
                            "[arm oracle]\nargs.hil-controller = --fixed-nominal\n"
                            "nominal.m0 = truth.m0 * fixed 1\n"
                            "nominal.b0 = truth.b0 + fixed 0; truth.b0 + fixed 0; truth.b0 + fixed 0\n"
                            "[arm jitter]\nnominal.m0 = truth.m0 * uniform 0.9 1.1\n";

/* Every key of group in a and b, as text: equal but for those in skip. */
static void assert_same_but(GKeyFile *a, GKeyFile *b, const char *const *skip)
{
    gchar **groups = g_key_file_get_groups(a, NULL);
    for (gchar **g = groups; *g; g++) {
        gchar **keys = g_key_file_get_keys(a, *g, NULL, NULL);
        for (gchar **k = keys; *k; k++) {
            char *full = g_strdup_printf("%s.%s", *g, *k);
            int skipped = skip && g_strv_contains(skip, full);
            gchar *va = g_key_file_get_value(a, *g, *k, NULL), *vb = g_key_file_get_value(b, *g, *k, NULL);
            ck_assert_ptr_nonnull(vb);
            if (!skipped)
                ck_assert_msg(strcmp(va, vb) == 0, "%s: '%s' vs '%s'", full, va, vb);
            g_free(va);
            g_free(vb);
            g_free(full);
        }
        g_strfreev(keys);
    }
    g_strfreev(groups);
}

START_TEST(arms_share_the_draw_and_the_seed)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    char *dir = tp_dir_new("hil-arms");
    char *scen = write_file(dir, "s.ini", kScenario);
    char *text = campaign_text(scen, kArms);
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    ck_assert_int_eq(c->n_arms, 4);
    ck_assert_int_eq(campaign_n_arms(c), 4);
    ck_assert_int_eq(c->baseline, 0); /* no baseline key: the first arm */
    ck_assert_str_eq(c->arms[1].name, "rls");
    ck_assert_str_eq(c->arms[1].append[0], "hil-controller:--method=rls");
    ck_assert_int_eq(c->arms[2].n_over, 2);
    for (long k = 0; k < c->runs; k++) {
        GKeyFile *kf[4];
        for (int a = 0; a < 4; a++) {
            char *out = g_strdup_printf("%s/run-%d.ini", dir, a);
            ck_assert_int_eq(campaign_write_scenario(c, k, a, out, &err), 0);
            kf[a] = g_key_file_new();
            ck_assert(g_key_file_load_from_file(kf[a], out, G_KEY_FILE_NONE, NULL));
            g_free(out);
            /* the seed of every arm of a draw is the draw's; draws differ */
            ck_assert_uint_eq(campaign_job_seed(c, k * 4 + a), campaign_job_seed(c, k * 4));
            if (k)
                ck_assert_uint_ne(campaign_job_seed(c, k * 4 + a), campaign_job_seed(c, (k - 1) * 4));
        }
        /* args-only arms: the same scenario as the first, key for key */
        assert_same_but(kf[0], kf[1], NULL);
        assert_same_but(kf[1], kf[0], NULL);
        /* the oracle: the same but for its overrides, which are the truth, exactly */
        const char *const skip[] = {"nominal.m0", "nominal.b0", NULL};
        assert_same_but(kf[0], kf[2], skip);
        ck_assert_double_eq(g_key_file_get_double(kf[2], "nominal", "m0", NULL),
                            g_key_file_get_double(kf[2], "truth", "m0", NULL));
        gchar *tb = g_key_file_get_value(kf[2], "truth", "b0", NULL),
              *nb = g_key_file_get_value(kf[2], "nominal", "b0", NULL);
        ck_assert_str_eq(tb, nb);
        g_free(tb);
        g_free(nb);
        /* a random override: within its range about the draw's truth, and the same on a second draw */
        const char *const skip_m0[] = {"nominal.m0", NULL};
        assert_same_but(kf[0], kf[3], skip_m0);
        double r =
            g_key_file_get_double(kf[3], "nominal", "m0", NULL) / g_key_file_get_double(kf[3], "truth", "m0", NULL);
        ck_assert(r >= 0.9 && r <= 1.1);
        double ov[2][CAMPAIGN_MAX_COMPONENTS], ov2[2][CAMPAIGN_MAX_COMPONENTS];
        campaign_draw_arm(c, k, 3, ov);
        campaign_draw_arm(c, k, 3, ov2);
        ck_assert_double_eq(ov[0][0], ov2[0][0]);
        for (int a = 0; a < 4; a++)
            g_key_file_free(kf[a]);
    }
    /* the arm's args reach the pre-run check's command */
    char *bin = tp_bin("");
    char **argv = campaign_check_argv_arm(c, 1, "S.ini", bin, &err);
    ck_assert_msg(argv, "%s", err ? err->message : "");
    ck_assert(g_strv_contains((const gchar *const *)argv, "--method=rls"));
    g_strfreev(argv);
    argv = campaign_check_argv_arm(c, 0, "S.ini", bin, &err);
    ck_assert(g_strv_contains((const gchar *const *)argv, "--fixed-nominal"));
    ck_assert(!g_strv_contains((const gchar *const *)argv, "--method=rls"));
    g_strfreev(argv);
    g_free(bin);
    campaign_destroy(c);
    /* with a baseline key */
    g_free(text);
    g_free(path);
    char *arms2 = g_strdup_printf("baseline = oracle\n%s", kArms);
    text = campaign_text(scen, arms2);
    path = write_file(dir, "c.ini", text);
    c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    ck_assert_int_eq(c->baseline, 2);
    campaign_destroy(c);
    g_free(arms2);
    g_free(text);
    g_free(path);
    g_free(scen);
    tp_dir_remove(dir);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

START_TEST(bad_arms_name_file_and_line)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    char *dir = tp_dir_new("hil-arms-bad");
    char *scen = write_file(dir, "s.ini", kScenario);
    const struct {
        const char *arms, *expect;
    } cases[] = {
        {"[arm a]\nargs.hil-ctl = --x\n", "args.hil-ctl"},                       /* no such process */
        {"[arm a]\nargs.hil-controller = --x 'open\n", "args.hil-controller"},   /* a shell cannot split it */
        {"[arm a]\nnominal.mass = fixed 1\n", "nominal.mass"},                   /* not in the scenario */
        {"[arm a]\nnominal.b0 = fixed 1\n", "nominal.b0"},                       /* 1 of 3 components */
        {"[arm a]\nnominal.m0 = truth.mass * fixed 1\n", "nominal.m0"},          /* no such reference */
        {"[arm a]\nnominal.m0 = gaussian 1 2\n", "nominal.m0"},                  /* unknown distribution */
        {"[arm a b]\nargs.hil-controller = --x\n", "[arm a b]"},                 /* a name with a space */
        {"baseline = nosuch\n[arm a]\nargs.hil-controller = --x\n", "baseline"}, /* no such arm */
    };
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        char *text = campaign_text(scen, cases[i].arms);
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
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

/* The shipped quick file with one more arm appended (text only): it loads,
 * the new arm's args reach hil-controller, whose pre-run check of the
 * arm's scenario runs; and --method takes only the three methods. */
START_TEST(an_added_arm_needs_no_code)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    char *dir = tp_dir_new("hil-arms-add");
    gchar *shipped = NULL;
    ck_assert(g_file_get_contents("config/campaign/arms_quick.ini", &shipped, NULL, NULL));
    char *text = g_strconcat(shipped,
                             "\n[arm half_nominal]\nargs.hil-controller = --fixed-nominal\n"
                             "nominal.m0 = truth.m0 * fixed 0.5\n",
                             NULL);
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    int a = c->n_arms - 1;
    ck_assert_str_eq(c->arms[a].name, "half_nominal");
    char *scen = g_build_filename(dir, "run.ini", NULL);
    ck_assert_int_eq(campaign_write_scenario(c, 0, a, scen, &err), 0);
    char *bin = tp_bin("");
    char **argv = campaign_check_argv_arm(c, a, scen, bin, &err);
    ck_assert_msg(argv, "%s", err ? err->message : "");
    ck_assert(g_strv_contains((const gchar *const *)argv, "--fixed-nominal"));
    gchar *out = NULL, *errout = NULL;
    gint st = 0;
    ck_assert(g_spawn_sync(NULL, argv, NULL, G_SPAWN_DEFAULT, NULL, NULL, &out, &errout, &st, &err));
    char *both = g_strconcat(out, errout, NULL);
    char why[256];
    campaign_check_t v = campaign_check_verdict(WIFEXITED(st) ? WEXITSTATUS(st) : 128, both, why, sizeof why);
    ck_assert_msg(v == CAMPAIGN_CHECK_OK || v == CAMPAIGN_CHECK_REFUSED, "%s", both); /* it ran: a verdict */
    g_free(both);
    g_free(out);
    g_free(errout);
    g_strfreev(argv);
    /* the same with a method the controller does not have: an error, not a verdict */
    const char *bad[] = {"hil-controller", "--method=kalman", "--check-scenario=config/scenario/paper.ini", NULL};
    char *ctl = tp_bin("hil-controller");
    bad[0] = ctl;
    ck_assert(g_spawn_sync(NULL, (gchar **)bad, NULL, G_SPAWN_DEFAULT, NULL, NULL, &out, &errout, &st, &err));
    ck_assert(WIFEXITED(st) && WEXITSTATUS(st) == 2);
    ck_assert_ptr_nonnull(strstr(errout, "--method"));
    g_free(out);
    g_free(errout);
    g_free(ctl);
    g_free(bin);
    g_free(scen);
    campaign_destroy(c);
    g_free(path);
    g_free(text);
    g_free(shipped);
    tp_dir_remove(dir);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

/* Every shipped scenario family (config/campaign/family_*.ini, issue 18)
 * loads; it opens with its physical reason ("# Family"), runs the
 * experiment's three arms against the fixed nominal, and under the oracle
 * the nominal m0 and b0 of a draw are its truth where under fixed nominal
 * they are not; each arm's extra args reach its pre-run check, and the
 * check of the first draw under each arm gives a verdict (its controller
 * config loads: config/controller_fast.ini for the fast approach). */
START_TEST(shipped_families_load_and_check)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    char *dir = tp_dir_new("hil-families");
    char *bin = tp_bin("");
    GDir *d = g_dir_open("config/campaign", 0, NULL);
    ck_assert_ptr_nonnull(d);
    int families = 0;
    for (const char *name; (name = g_dir_read_name(d));) {
        if (!g_str_has_prefix(name, "family_") || !g_str_has_suffix(name, ".ini"))
            continue;
        families++;
        char *path = g_build_filename("config/campaign", name, NULL);
        gchar *text = NULL;
        ck_assert(g_file_get_contents(path, &text, NULL, NULL));
        ck_assert_msg(g_str_has_prefix(text, "# Family "), "%s: no physical reason on top", path);
        GError *err = NULL;
        campaign_t *c = campaign_load(path, &err);
        ck_assert_msg(c, "%s", err ? err->message : "");
        ck_assert_int_eq(c->n_arms, 3);
        ck_assert_str_eq(campaign_arm_name(c, c->baseline), "fixed");
        for (int a = 0; a < c->n_arms; a++) {
            const char *an = campaign_arm_name(c, a);
            ck_assert_msg(!strcmp(an, "fixed") || !strcmp(an, "integral") || !strcmp(an, "oracle"), "%s: arm %s", path,
                          an);
            char *scen = g_build_filename(dir, "run.ini", NULL);
            ck_assert_int_eq(campaign_write_scenario(c, 0, a, scen, &err), 0);
            GKeyFile *kf = g_key_file_new();
            ck_assert(g_key_file_load_from_file(kf, scen, G_KEY_FILE_NONE, NULL));
            double m_true = g_key_file_get_double(kf, "truth", "m0", NULL);
            double m_nom = g_key_file_get_double(kf, "nominal", "m0", NULL);
            if (!strcmp(an, "oracle"))
                ck_assert_double_eq_tol(m_nom, m_true, 1e-9 * m_true);
            else
                ck_assert_msg(fabs(m_nom - m_true) > 1e-6 * m_true, "%s: arm %s has the true m0", path, an);
            g_key_file_free(kf);
            char **argv = campaign_check_argv_arm(c, a, scen, bin, &err);
            ck_assert_msg(argv, "%s", err ? err->message : "");
            for (char **p = c->arms[a].append; p && *p; p++) {
                /* "hil-controller:ARGS": every extra arg is on the check's command line */
                gchar **extra = g_strsplit(strchr(*p, ':') + 1, " ", -1);
                for (gchar **x = extra; *x; x++)
                    ck_assert_msg(!**x || g_strv_contains((const gchar *const *)argv, *x), "%s: %s", path, *x);
                g_strfreev(extra);
            }
            gchar *out = NULL, *errout = NULL;
            gint st = 0;
            ck_assert(g_spawn_sync(NULL, argv, NULL, G_SPAWN_DEFAULT, NULL, NULL, &out, &errout, &st, &err));
            char *both = g_strconcat(out, errout, NULL);
            char why[256];
            campaign_check_t v = campaign_check_verdict(WIFEXITED(st) ? WEXITSTATUS(st) : 128, both, why, sizeof why);
            ck_assert_msg(v == CAMPAIGN_CHECK_OK || v == CAMPAIGN_CHECK_REFUSED, "%s arm %s: %s", path, an, both);
            g_free(both);
            g_free(out);
            g_free(errout);
            g_strfreev(argv);
            g_free(scen);
        }
        campaign_destroy(c);
        g_free(text);
        g_free(path);
    }
    g_dir_close(d);
    ck_assert_int_ge(families, 5);
    g_free(bin);
    tp_dir_remove(dir);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

START_TEST(append_args_checks_the_process)
{
    char *cwd = g_get_current_dir();
    ck_assert_int_eq(chdir(tp_root()), 0);
    GError *err = NULL;
    hil_set_t *set = hil_set_load("config/sets/capture.ini", NULL, &err);
    ck_assert_msg(set, "%s", err ? err->message : "");
    ck_assert_int_eq(hil_set_append_args(set, "hil-controller:--method=paper --fixed-nominal", &err), 0);
    hil_set_vars_t v = {.clock = "lockstep",
                        .lcm_url = "udpm://239.255.76.67:7667?ttl=0",
                        .run_dir = ".",
                        .scenario = "S.ini",
                        .duration = "1",
                        .participants = "",
                        .seed = 1};
    char **argv = hil_set_argv(set, hil_set_find(set, "hil-controller"), &v, &err);
    ck_assert_ptr_nonnull(argv);
    guint n = g_strv_length(argv);
    ck_assert_str_eq(argv[n - 2], "--method=paper");
    ck_assert_str_eq(argv[n - 1], "--fixed-nominal");
    g_strfreev(argv);
    ck_assert_int_eq(hil_set_append_args(set, "hil-ctl:--x", &err), -1);
    ck_assert(strstr(err->message, "hil-ctl") && strstr(err->message, "hil-controller"));
    g_clear_error(&err);
    ck_assert_int_eq(hil_set_append_args(set, "no colon", &err), -1);
    g_clear_error(&err);
    ck_assert_int_eq(hil_set_append_args(set, "hil-controller:'open", &err), -1);
    g_clear_error(&err);
    hil_set_destroy(set);
    ck_assert_int_eq(chdir(cwd), 0);
    g_free(cwd);
}
END_TEST

/* A synthetic campaign of two arms: draw k's baseline value and the arm's,
 * whose difference is d_k; the others empty. */
static campaign_t *synthetic(long runs, uint64_t seed)
{
    campaign_t *c = g_new0(campaign_t, 1);
    c->path = g_strdup("synthetic");
    c->runs = runs;
    c->seed = seed;
    c->n_arms = 2;
    c->arms = g_new0(campaign_arm_t, 2);
    c->arms[0].name = g_strdup("fixed");
    c->arms[1].name = g_strdup("tuned");
    return c;
}

static void set_value(campaign_result_t *r, double cost_mm_s)
{
    memset(r, 0, sizeof *r);
    campaign_parse_summary(NULL, r);
    r->ok = 1;
    r->cost_dP_m_s = cost_mm_s * 1e-3;
}

/* Over 200 seeded synthetic campaigns of 30 paired draws (a shared draw
 * effect, which pairing removes, plus a normal or a skewed arm effect of
 * known mean), the 95 % interval covers the true mean in 95 % of them
 * within 3 binomial sigmas; a draw where either arm did not run is not
 * paired. */
START_TEST(bootstrap_interval_covers_at_its_rate)
{
    const int sets = 200;
    const long runs = 34; /* 4 of them with one arm missing: 30 pairs */
    for (int shape = 0; shape < 2; shape++) {
        int covered = 0;
        for (int s = 0; s < sets; s++) {
            campaign_t *c = synthetic(runs, 1000u + (uint64_t)s);
            campaign_result_t *res = g_new0(campaign_result_t, runs * 2);
            hil_rand_t rng;
            hil_rand_seed(&rng, 77, (uint64_t)(s + 1000 * shape));
            const double mu = shape ? 2.0 : -1.5; /* exponential of mean 2, or normal -1.5 sd 3 */
            double sum = 0;
            long n = 0;
            for (long k = 0; k < runs; k++) {
                double base = 100.0 + 40.0 * hil_rand_normal(&rng); /* the draw: shared by both arms */
                double d = shape ? -2.0 * log(1.0 - hil_rand_uniform(&rng)) : mu + 3.0 * hil_rand_normal(&rng);
                set_value(&res[k * 2], base);
                set_value(&res[k * 2 + 1], base + d);
                if (k % 9 == 8) { /* one arm missing: not a pair */
                    res[k * 2 + (k % 2)].ok = 0;
                    continue;
                }
                sum += d;
                n++;
            }
            campaign_pair_t p;
            campaign_pair(c, res, 1, CAMPAIGN_M_COST_DP, &p);
            ck_assert_int_eq(p.n, n);
            ck_assert_double_eq_tol(p.mean, sum / (double)n, 1e-9 * (1 + fabs(p.mean))); /* an independent sum */
            ck_assert(p.lo <= p.mean && p.mean <= p.hi);
            covered += p.lo <= mu && mu <= p.hi;
            /* the same seed: the same interval */
            campaign_pair_t q;
            campaign_pair(c, res, 1, CAMPAIGN_M_COST_DP, &q);
            ck_assert_double_eq(p.lo, q.lo);
            g_free(res);
            campaign_destroy(c);
        }
        double rate = (double)covered / sets, sd = sqrt(0.95 * 0.05 / sets);
        printf("bootstrap coverage, %s arm effect: %d of %d sets (%.3f)\n", shape ? "exponential" : "normal", covered,
               sets, rate);
        ck_assert_msg(fabs(rate - 0.95) <= 3 * sd, "shape %d: coverage %.3f of %d sets (95 %% +- %.3f)", shape, rate,
                      sets, 3 * sd);
    }
}
END_TEST

/* The table and the verdict: an arm 20 % lower than the baseline on every
 * draw is "better", one equal to it "no difference shown". */
START_TEST(verdict_names_better_and_no_difference)
{
    campaign_t *c = synthetic(12, 5);
    c->n_arms = 3;
    c->arms = g_renew(campaign_arm_t, c->arms, 3);
    c->arms[2] = (campaign_arm_t){.name = g_strdup("same")};
    campaign_result_t *res = g_new0(campaign_result_t, 36);
    for (long k = 0; k < 12; k++) {
        double base = 1000.0 + 50.0 * (double)k;
        set_value(&res[k * 3], base);
        set_value(&res[k * 3 + 1], 0.8 * base);
        set_value(&res[k * 3 + 2], base + (k % 2 ? 1.0 : -1.0));
        for (int a = 0; a < 3; a++) {
            res[k * 3 + a].captured = a != 2 || k % 3; /* 8 of 12 captured in 'same' */
            res[k * 3 + a].capture_time_s = 20.0;
        }
    }
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    campaign_print_arms(c, res, f);
    fclose(f);
    ck_assert_msg(strstr(buf, "better: tuned (cost -20.0 %"), "%s", buf);
    ck_assert_msg(strstr(buf, "no difference shown: same"), "%s", buf);
    ck_assert_msg(strstr(buf, "8/12"), "%s", buf);
    free(buf);
    g_free(res);
    campaign_destroy(c);
}
END_TEST

/* Below CAMPAIGN_MIN_RUNS pairs no difference is read, however one-sided:
 * draws of 2 to 9 with an arm 20 % lower on every one (an interval that
 * excludes 0) give "too few pairs" in the verdict, the table and pairs.csv;
 * CAMPAIGN_MIN_RUNS draws give "better" again. */
START_TEST(too_few_pairs_give_no_verdict)
{
    for (long n = 2; n <= CAMPAIGN_MIN_RUNS; n++) {
        campaign_t *c = synthetic(n, 5);
        campaign_result_t *res = g_new0(campaign_result_t, 2 * n);
        for (long k = 0; k < n; k++) {
            double base = 1000.0 + 50.0 * (double)k;
            set_value(&res[k * 2], base);
            set_value(&res[k * 2 + 1], 0.8 * base);
            for (int a = 0; a < 2; a++) {
                res[k * 2 + a].captured = 1;
                res[k * 2 + a].capture_time_s = 20.0 - a;
            }
        }
        char *buf = NULL, *csv = NULL;
        size_t len = 0, clen = 0;
        FILE *f = open_memstream(&buf, &len);
        campaign_print_arms(c, res, f);
        fclose(f);
        f = open_memstream(&csv, &clen);
        campaign_write_pairs_csv(c, res, f);
        fclose(f);
        int few = n < CAMPAIGN_MIN_RUNS;
        ck_assert_msg(!few == (strstr(buf, "better: tuned (cost -20.0 %") != NULL), "%ld pairs: %s", n, buf);
        ck_assert_msg(few == (strstr(buf, "too few pairs: tuned") != NULL), "%ld pairs: %s", n, buf);
        ck_assert_msg(few == (strstr(csv, "lower") == NULL), "%ld pairs: %s", n, csv);
        free(buf);
        free(csv);
        g_free(res);
        campaign_destroy(c);
    }
}
END_TEST

/* hil-report's arms' metrics against closed forms: the carrier turning at
 * w about z, the joints at constant rates and torques, |Delta P| falling
 * linearly, captured at 5 s. */
START_TEST(report_metrics_match_closed_forms)
{
    report_t *r = report_create();
    report_scene_t sc = {0};
    sc.have_capture = 1;
    sc.T_TG = hil_xform(hil_m3_identity(), hil_v3(0, 0, 0));
    report_set_scene(r, &sc);
    const double w = 0.01, T = 5.0; /* rad/s; s, the verdict */
    const double rate[6] = {0.1, -0.2, 0.05, 0, 0.3, -0.01}, tau[6] = {1, -2, 0.5, 0, 3, -0.1};
    for (int i = 0; i <= 1000; i++) {
        double t = i * 0.01;
        hil_plant_truth_t m;
        memset(&m, 0, sizeof m);
        m.utime = (int64_t)llround(t * 1e6);
        m.q_IB[0] = cos(w * t / 2);
        m.q_IB[3] = sin(w * t / 2);
        m.q_IE[0] = m.q_IT[0] = 1;
        m.pe_I[0] = 1.0 - 0.1 * t; /* |Delta P| = 1 - 0.1 t */
        memcpy(m.theta_dot, rate, sizeof rate);
        memcpy(m.tau, tau, sizeof tau);
        report_add_truth(r, &m);
        if (i % 25 == 0) {
            hil_controller_status_t s;
            memset(&s, 0, sizeof s);
            s.utime = m.utime;
            s.mode = t >= T - 1e-9 ? HIL_CONTROLLER_STATUS_T_MODE_CAPTURED : HIL_CONTROLLER_STATUS_T_MODE_APPROACH;
            report_add_controller(r, &s);
        }
    }
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    report_write_json(r, f);
    fclose(f);
    campaign_result_t res;
    memset(&res, 0, sizeof res);
    campaign_parse_summary(buf, &res);
    ck_assert(res.captured);
    double sr = 0, st = 0;
    for (int i = 0; i < 6; i++) {
        sr += fabs(rate[i]);
        st += fabs(tau[i]);
    }
    ck_assert_double_eq_tol(res.peak_dP_m, 0.9, 1e-9);                /* at t = 1 s */
    ck_assert_double_eq_tol(res.cost_dP_m_s, T - 0.05 * T * T, 1e-9); /* linear: the trapezoid is exact */
    ck_assert_double_eq_tol(res.carrier_final_deg, w * T * 180 / M_PI, 1e-6);
    ck_assert_double_eq_tol(res.carrier_peak_deg, w * T * 180 / M_PI, 1e-6);
    ck_assert_double_eq_tol(res.effort_rate_rad, sr * T, 1e-9);
    ck_assert_double_eq_tol(res.effort_tau_Nms, st * T, 1e-9);
    ck_assert_double_eq_tol(res.cost_dPhi_rad_s, 0.0, 1e-12);
    ck_assert_double_eq_tol(campaign_metric(&res, CAMPAIGN_M_COST_DP), (T - 0.05 * T * T) * 1e3, 1e-6);
    free(buf);
    report_destroy(r);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("arms");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, arms_share_the_draw_and_the_seed);
    tcase_add_test(tc, bad_arms_name_file_and_line);
    tcase_add_test(tc, an_added_arm_needs_no_code);
    tcase_add_test(tc, append_args_checks_the_process);
    tcase_add_test(tc, shipped_families_load_and_check);
    tcase_add_test(tc, bootstrap_interval_covers_at_its_rate);
    tcase_add_test(tc, verdict_names_better_and_no_difference);
    tcase_add_test(tc, too_few_pairs_give_no_verdict);
    tcase_add_test(tc, report_metrics_match_closed_forms);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
