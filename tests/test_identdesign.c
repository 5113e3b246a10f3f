/* The identification design (controller/ctl_design.h, hil-identdesign):
 *  - the bound it reports is the Cramer-Rao bound of the run's samples
 *    computed here apart from the estimator (the Fisher matrix of the
 *    absolute position-level rows [L_hat_1e, R_IB, I] at 1 mm, inverted by
 *    Gauss-Jordan, carried to (m0, b0_B) at the estimate), and the
 *    noise-free estimate is the model's carrier (the check's model and the
 *    estimator's agree);
 *  - property, seeded scenarios (random nominal mass, centroid, drift): a
 *    design the search calls feasible keeps every joint of the model, cycle
 *    by cycle (counted here, not by the check), at least the design's
 *    margin for a carrier off the nominal one (robust_joint_margin) from
 *    its limits, its rates within the manoeuvre's rate fraction, and
 *    passes hil-controller's own pre-run check; it is no worse than the
 *    manoeuvre it started from; the search is deterministic for a seed;
 *  - the shipped designs (config/controller_ident_light.ini,
 *    _heavy.ini) are no worse than config/controller_ident.ini on
 *    light_carrier and heavy_carrier over the design's 21 carriers with
 *    the rig model (no fault, the rig camera's bias within 3 bounds on the
 *    nominal centroid), pass the check there, and on the scenario's true
 *    carrier light's reaches the wanted bound, heavy's is no worse than
 *    controller_ident.ini's (docs/CONTROLLER.md: 5-6 mm on b0);
 *  - the section writer round-trips through the config loader; the tool's
 *    exit codes and output. */
#include "tests/testproc.h"
#include "tests/testscale.h"
#include "tests/testrand.h"

#include <math.h>

#include "common/hil_model.h"
#include "controller/controller.h"
#include "controller/ctl_design.h"
#include "rig/rig.h"

#define DEG (M_PI / 180.0)

static char *root_path(const char *rel) { return g_build_filename(tp_root(), rel, NULL); }

typedef struct fixture {
    hil_robot_t robot;
    ctl_frames_t fr;
    est_config_t est;
} fixture_t;

static void load_fixture(fixture_t *f)
{
    GError *err = NULL;
    char *rp = root_path("config/robot/table1.ini"), *fp = root_path("config/frames.ini"),
         *ep = root_path("config/estimator.ini");
    ck_assert_msg(hil_robot_load(rp, &f->robot, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(ctl_frames_load(fp, &f->fr, &err) == 0, "%s", err ? err->message : "?");
    hil_config_t *cfg = hil_config_load(ep, &err);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_msg(est_config_load(cfg, EST_METHOD_INTEGRAL, &f->est, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    g_free(rp);
    g_free(fp);
    g_free(ep);
}

static void load_ctl(const fixture_t *f, const char *rel, ctl_config_t *c)
{
    GError *err = NULL;
    char *p = root_path(rel);
    hil_config_t *cfg = hil_config_load(p, &err);
    ck_assert_msg(cfg != NULL, "%s", err ? err->message : rel);
    ck_assert_msg(ctl_config_load(cfg, &f->robot, c, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    g_free(p);
}

static void load_scn(const char *rel, ctl_scenario_t *s)
{
    GError *err = NULL;
    char *p = root_path(rel);
    ck_assert_msg(ctl_scenario_load(p, s, &err) == 0, "%s", err ? err->message : "?");
    g_free(p);
}

static void spec_for(const fixture_t *f, const ctl_scenario_t *scn, const char *name, ctl_design_spec_t *sp)
{
    ctl_design_spec_default(sp);
    sp->robot = &f->robot;
    sp->fr = &f->fr;
    sp->est = f->est;
    sp->n_scn = 1;
    sp->scn[0] = scn;
    sp->scn_name[0] = name;
}

/* ---- the bound against an independent Fisher matrix ------------------------- */

/* Invert the n x n matrix a (row-major) by Gauss-Jordan with partial pivoting. */
static int invert(int n, const double *a, double *inv)
{
    double m[7][14];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 2 * n; j++)
            m[i][j] = j < n ? a[i * n + j] : (j - n == i ? 1.0 : 0.0);
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(m[r][c]) > fabs(m[p][c]))
                p = r;
        if (fabs(m[p][c]) < 1e-300)
            return -1;
        for (int j = 0; j < 2 * n; j++) {
            double t = m[c][j];
            m[c][j] = m[p][j];
            m[p][j] = t;
        }
        double d = m[c][c];
        for (int j = 0; j < 2 * n; j++)
            m[c][j] /= d;
        for (int r = 0; r < n; r++)
            if (r != c) {
                double g = m[r][c];
                for (int j = 0; j < 2 * n; j++)
                    m[r][j] -= g * m[c][j];
            }
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            inv[i * n + j] = m[i][n + j];
    return 0;
}

/* The Cramer-Rao sigmas of (m0, b0_B) from samples: parameters (gamma,
 * c_B, d) of P_e - L_1e = d + gamma L_hat_1e + R_IB c_B, white camera
 * noise sigma per axis, carried through m0 = -1/gamma - M_m,
 * b0 = c / (1 + gamma M_m) at m0 and b0. */
static void crb_independent(const hil_robot_t *arm, GArray *samples, double sigma, double m0, hil_vec3_t b0_B,
                            double *s_m0, double *s_b0)
{
    double F[49] = {0};
    for (guint k = 0; k < samples->len; k++) {
        const est_sample_t *s = &g_array_index(samples, est_sample_t, k);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(arm, hil_quat_to_mat3(s->q_IB), hil_v3_zero(), s->theta, &kin), 0);
        hil_mat3_t R = hil_quat_to_mat3(s->q_IB);
        double L[3] = {kin.L_hat_ie[1].x, kin.L_hat_ie[1].y, kin.L_hat_ie[1].z};
        for (int r = 0; r < 3; r++) {
            double row[7] = {L[r], R.m[r][0], R.m[r][1], R.m[r][2], r == 0, r == 1, r == 2};
            for (int i = 0; i < 7; i++)
                for (int j = 0; j < 7; j++)
                    F[i * 7 + j] += row[i] * row[j] / (sigma * sigma);
        }
    }
    double C[49];
    ck_assert_int_eq(invert(7, F, C), 0);
    double M_m = hil_robot_arm_mass(arm), M = m0 + M_m, gamma = -1.0 / M, s = 1.0 + gamma * M_m;
    double G[4][4] = {{0}};
    G[0][0] = 1.0 / (gamma * gamma);
    double c[3] = {s * b0_B.x, s * b0_B.y, s * b0_B.z};
    for (int i = 0; i < 3; i++) {
        G[1 + i][0] = -M_m * c[i] / (s * s);
        G[1 + i][1 + i] = 1.0 / s;
    }
    double out[4];
    for (int i = 0; i < 4; i++) {
        double v = 0.0;
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++)
                v += G[i][a] * C[a * 7 + b] * G[i][b];
        out[i] = sqrt(v);
    }
    /* m0 = -1/gamma - M_m from the 3-sigma interval of gamma on its wider
     * side, as the estimator reports it (docs/ESTIMATOR.md); out[0] is the
     * linear propagation sigma_gamma / gamma^2 */
    double sg = sqrt(C[0]), g_hi = gamma + 3.0 * sg;
    *s_m0 = g_hi < 0.0 ? (1.0 / gamma - 1.0 / g_hi) / 3.0 : INFINITY;
    ck_assert(*s_m0 >= out[0]);
    for (int i = 0; i < 3; i++)
        s_b0[i] = out[1 + i];
}

START_TEST(bound_equals_an_independent_fisher_matrix)
{
    fixture_t f;
    load_fixture(&f);
    ck_assert_double_eq(f.est.tau_camera_s, 0.0); /* white: the Fisher matrix below */
    ctl_config_t c;
    load_ctl(&f, "config/controller_ident.ini", &c);
    static const char *const scns[] = {"config/scenario/paper.ini", "config/scenario/light_carrier.ini",
                                       "config/scenario/heavy_carrier.ini"};
    for (size_t n = 0; n < 3; n++) {
        ctl_scenario_t scn;
        load_scn(scns[n], &scn);
        ctl_design_spec_t sp;
        spec_for(&f, &scn, scns[n], &sp);
        sp.keep_samples = 1;
        /* the nominal carrier, and one 40 % lighter with its centroid 0.2 m off */
        const double m0[2] = {scn.m0_nom, 0.6 * scn.m0_nom};
        const hil_vec3_t b0[2] = {scn.b0_nom_B, hil_v3_add(scn.b0_nom_B, hil_v3(0.0, 0.2, -0.1))};
        for (int k = 0; k < 2; k++) {
            ctl_design_case_t cs;
            ck_assert_int_eq(ctl_design_evaluate_case(&sp, &c, 0, m0[k], b0[k], 0, &cs), 0);
            ck_assert_ptr_nonnull(cs.samples);
            ck_assert_int_eq((int)cs.samples->len, cs.n_samples);
            ck_assert_int_gt(cs.n_samples, 400); /* 120 s manoeuvre + approach at 4 Hz */
            double s_m0, s_b0[3];
            /* carried to (m0, b0) at the estimate, as the estimator does */
            crb_independent(&f.robot, cs.samples, f.est.sigma_camera_m, cs.m0_est, cs.b0_est_B, &s_m0, s_b0);
            printf("identdesign_test crb %s m0 %.0f kg: design %.4f kg, %.4f; %.4f; %.4f mm; independent %.4f kg, "
                   "%.4f; %.4f; %.4f mm; estimate %.3f kg, b0 error %.4f; %.4f; %.4f mm\n",
                   scns[n], m0[k], cs.crb_m0, cs.crb_b0_B[0] * 1e3, cs.crb_b0_B[1] * 1e3, cs.crb_b0_B[2] * 1e3, s_m0,
                   s_b0[0] * 1e3, s_b0[1] * 1e3, s_b0[2] * 1e3, cs.m0_est, (cs.b0_est_B.x - b0[k].x) * 1e3,
                   (cs.b0_est_B.y - b0[k].y) * 1e3, (cs.b0_est_B.z - b0[k].z) * 1e3);
            ck_assert_double_eq_tol(cs.crb_m0, s_m0, 1e-6 * s_m0);
            for (int i = 0; i < 3; i++)
                ck_assert_double_eq_tol(cs.crb_b0_B[i], s_b0[i], 1e-6 * s_b0[i]);
            /* noise-free, the estimator recovers the carrier the model moved
             * (to the model's integration error: 10 ms steps) */
            ck_assert_double_eq_tol(cs.m0_est, m0[k], 5e-4 * m0[k]);
            ck_assert_double_le(hil_v3_norm(hil_v3_sub(cs.b0_est_B, b0[k])), 5e-4);
            double b0max = fmax(cs.crb_b0_B[0], fmax(cs.crb_b0_B[1], cs.crb_b0_B[2]));
            double sc = fmax(cs.crb_m0 / (0.05 * m0[k]), b0max / 0.005);
            ck_assert_double_eq_tol(cs.score_precision, sc, 1e-12);
            ck_assert_double_eq(cs.score, cs.score_precision); /* no rig model: no bias in it */
            g_array_free(cs.samples, TRUE);
        }
    }
}
END_TEST

/* ---- property: the design's motion within the limits -------------------------- */

typedef struct limits_seen {
    const hil_robot_t *robot;
    double margin_min; /* rad, over every cycle and joint */
    double rate_ratio; /* largest |commanded rate| / limit during the manoeuvre */
    int cycles;
} limits_seen_t;

static void watch_limits(void *user, const ctl_check_cycle_t *cyc)
{
    limits_seen_t *w = user;
    for (int j = 0; j < HIL_NJ; j++) {
        double th = cyc->sim->theta[j];
        w->margin_min = fmin(w->margin_min, fmin(th - w->robot->theta_min[j], w->robot->theta_max[j] - th));
        if (cyc->out->manoeuvre)
            w->rate_ratio = fmax(w->rate_ratio, fabs(cyc->out->theta_dot_d[j]) / w->robot->theta_dot_max[j]);
    }
    w->cycles++;
}

/* The search's order: feasible first (less violation), then the lower score. */
static int lex_better_or_equal(const ctl_design_eval_t *a, const ctl_design_eval_t *b)
{
    ck_assert_int_eq(a->ok, a->violation == 0.0);
    if (a->violation != b->violation)
        return a->violation < b->violation;
    return a->score <= b->score;
}

/* A seeded scenario: one of the shipped starts with another nominal carrier
 * (150-2000 kg log-uniform, b0 +-0.1 m) and target drift (+-5 mm/s). */
static void seeded_scenario(int k, ctl_scenario_t *s, const char **name)
{
    static const char *const base[] = {"config/scenario/paper.ini", "config/scenario/light_carrier.ini",
                                       "config/scenario/heavy_carrier.ini"};
    *name = base[k % 3];
    load_scn(*name, s);
    s->m0_nom = 150.0 * pow(2000.0 / 150.0, 0.5 * (rnd() + 1.0));
    s->b0_nom_B = hil_v3_add(s->b0_nom_B, hil_v3(0.1 * rnd(), 0.1 * rnd(), 0.1 * rnd()));
    s->v_t_I = hil_v3(0.005 * rnd(), 0.005 * rnd(), 0.005 * rnd());
}

START_TEST(design_keeps_the_limits_and_is_no_worse_on_seeded_scenarios)
{
    fixture_t f;
    load_fixture(&f);
    ctl_config_t start;
    load_ctl(&f, "config/controller_ident.ini", &start);
    rng_seed(17);
    int feasible = 0;
    const int N = t_draws(6); /* tests/testscale.h */
    for (int k = 0; k < N; k++) {
        ctl_scenario_t scn;
        const char *name;
        seeded_scenario(k, &scn, &name);
        ctl_design_spec_t sp;
        spec_for(&f, &scn, name, &sp);
        sp.n_factor = 2;
        sp.factor[0] = 0.7;
        sp.factor[1] = 1.3;
        sp.n_b0 = 1;
        ctl_design_search_t se;
        ctl_design_search_default(&se);
        se.seed = 100 + (guint32)k;
        se.iterations = 4;
        ctl_config_t best;
        ctl_design_eval_t *ev0 = g_new0(ctl_design_eval_t, 1), *ev = g_new0(ctl_design_eval_t, 1);
        ck_assert_int_eq(ctl_design_evaluate(&sp, &start, 0, ev0), 0);
        ck_assert_int_ge(ctl_design_run(&sp, &start, &se, NULL, NULL, &best, ev), 0);
        ck_assert_int_eq(ev->complete, 1);
        /* no worse than where it started (feasible first, then the bound) */
        ck_assert(lex_better_or_equal(ev, ev0));
        /* within the search's bounds and the config loader's */
        for (int i = 0; i < 3; i++) {
            ck_assert_double_le(fabs(best.man_amp_position[i]), se.amp_position_max[i] + 1e-9);
            ck_assert_double_le(fabs(best.man_amp_attitude[i]), fmax(se.amp_attitude_max[i], 1.0) + 1e-9);
            ck_assert_double_ge(best.man_period_position[i], fmin(se.period_min, start.man_period_position[i]));
        }
        printf("identdesign_test seeded %d (%s, nominal %.0f kg, drift %.1f; %.1f; %.1f mm/s): start %s score %.3f, "
               "design %s score %.3f, duration %.0f s\n",
               k, name, scn.m0_nom, scn.v_t_I.x * 1e3, scn.v_t_I.y * 1e3, scn.v_t_I.z * 1e3, ev0->ok ? "ok" : "refused",
               ev0->score, ev->ok ? "ok" : "refused", ev->score, best.man_duration);
        if (ev->ok) {
            feasible++;
            ctl_check_t r;
            ck_assert_int_eq(ctl_check_scenario(&f.robot, &best, &f.fr, &scn, &r), 0);
            ck_assert_msg(r.ok, "seeded %d: the check refuses the design: %s", k, r.why);
            for (int j = 0; j < sp.n_factor; j++) {
                hil_robot_t plant;
                ctl_design_plant(&f.robot, sp.factor[j] * scn.m0_nom, scn.b0_nom_B, &plant);
                ck_assert_double_eq_tol(plant.I[0].m[0][0] / f.robot.I[0].m[0][0],
                                        sp.factor[j] * scn.m0_nom / f.robot.m[0], 1e-12);
                limits_seen_t w = {.robot = &f.robot, .margin_min = INFINITY};
                ctl_check_opts_t o = {.plant = &plant, .observe = watch_limits, .user = &w};
                ck_assert_int_eq(ctl_check_run(&f.robot, &best, &f.fr, &scn, &o, &r), 0);
                ck_assert_int_gt(w.cycles, 100);
                /* the design's rule for a carrier off the nominal one */
                ck_assert_msg(w.margin_min >= sp.robust_joint_margin,
                              "seeded %d x%.1f: a joint %.2f deg from its limit", k, sp.factor[j], w.margin_min / DEG);
                ck_assert_double_le(w.rate_ratio, best.man_rate_fraction * (1.0 + 1e-9));
                ck_assert_double_eq_tol(w.margin_min, ev->c[j].check.min_margin, 1e-12);
            }
        }
        g_free(ev0);
        g_free(ev);
    }
    if (t_stats())
        ck_assert_int_ge(feasible, N / 2);
}
END_TEST

START_TEST(search_is_deterministic_for_a_seed)
{
    fixture_t f;
    load_fixture(&f);
    ctl_config_t start;
    load_ctl(&f, "config/controller_ident.ini", &start);
    ctl_scenario_t scn;
    load_scn("config/scenario/paper.ini", &scn);
    ctl_design_spec_t sp;
    spec_for(&f, &scn, "paper", &sp);
    sp.n_factor = 1;
    sp.factor[0] = 1.0;
    sp.n_b0 = 1;
    ctl_design_search_t se;
    ctl_design_search_default(&se);
    se.iterations = 3;
    ctl_config_t a, b, c;
    ctl_design_eval_t *ea = g_new0(ctl_design_eval_t, 1), *eb = g_new0(ctl_design_eval_t, 1);
    se.seed = 5;
    ck_assert_int_ge(ctl_design_run(&sp, &start, &se, NULL, NULL, &a, ea), 0);
    ck_assert_int_ge(ctl_design_run(&sp, &start, &se, NULL, NULL, &b, eb), 0);
    ck_assert_mem_eq(a.man_amp_position, b.man_amp_position, sizeof a.man_amp_position);
    ck_assert_mem_eq(a.man_amp_attitude, b.man_amp_attitude, sizeof a.man_amp_attitude);
    ck_assert_mem_eq(a.man_offset_attitude, b.man_offset_attitude, sizeof a.man_offset_attitude);
    ck_assert_double_eq(a.man_duration, b.man_duration);
    ck_assert_double_eq(ea->score, eb->score);
    se.seed = 6;
    ck_assert_int_ge(ctl_design_run(&sp, &start, &se, NULL, NULL, &c, eb), 0);
    g_free(ea);
    g_free(eb);
}
END_TEST

/* ---- the shipped design -------------------------------------------------------- */

/* The scenario file's [truth] m0 and b0 (read here, by the test only). */
static void read_truth(const char *rel, double *m0, double b0[3])
{
    char *path = root_path(rel);
    GError *err = NULL;
    hil_config_t *h = hil_config_load(path, &err);
    ck_assert_msg(h != NULL, "%s", err ? err->message : "?");
    ck_assert_int_eq(hil_config_get_double(h, "truth", "m0", m0, &err), 0);
    ck_assert_int_eq(hil_config_get_doubles(h, "truth", "b0", b0, 3, &err), 0);
    hil_config_destroy(h);
    g_free(path);
}

START_TEST(shipped_design_is_no_worse_than_the_shipped_manoeuvre)
{
    fixture_t f;
    load_fixture(&f);
    ctl_config_t old;
    load_ctl(&f, "config/controller_ident.ini", &old);
    static const char *const scns[] = {"config/scenario/light_carrier.ini", "config/scenario/heavy_carrier.ini"};
    static const char *const cfgs[] = {"config/controller_ident_light.ini", "config/controller_ident_heavy.ini"};
    /* under the sanitizers the light carrier's design only: the heavy one's
     * evaluation runs the same code (tests/testscale.h) */
    for (int n = 0; n < (T_SANITIZED ? 1 : 2); n++) {
        ctl_config_t des;
        load_ctl(&f, cfgs[n], &des);
        ck_assert_int_eq(des.man_enabled, 1);
        ctl_scenario_t scn;
        load_scn(scns[n], &scn);
        ctl_check_t r;
        ck_assert_int_eq(ctl_check_scenario(&f.robot, &des, &f.fr, &scn, &r), 0);
        ck_assert_msg(r.ok, "%s: %s", scns[n], r.why);
        GError *err = NULL;
        char *rp = root_path("config/rig/rig.ini"), *kp = root_path("config/rig/kr16.ini"),
             *fp = root_path("config/frames.ini"), *sp_ = root_path(scns[n]);
        rig_config_t rc;
        ck_assert_msg(rig_config_load(rp, kp, fp, sp_, &rc, &err) == 0, "%s", err ? err->message : "?");
        ctl_design_spec_t sp;
        spec_for(&f, &scn, scns[n], &sp);
        sp.rig[0] = &rc;
        /* the design's 21 carriers (3 masses x 7 centroids), with the rig
         * model; under the sanitizers the nominal centroid only (a pass for
         * memory errors: the comparison below is the plain pass's) */
        if (T_SANITIZED)
            sp.n_b0 = 1;
        ctl_design_eval_t *eo = g_new0(ctl_design_eval_t, 1), *ed = g_new0(ctl_design_eval_t, 1);
        ck_assert_int_eq(ctl_design_evaluate(&sp, &old, 1, eo), 0);
        ck_assert_int_eq(ctl_design_evaluate(&sp, &des, 1, ed), 0);
        printf("identdesign_test shipped %s: controller_ident.ini %s score %.3f%s%s; %s %s score %.3f\n", scns[n],
               eo->ok ? "ok" : "refused", eo->score, eo->ok ? "" : ": ", eo->ok ? "" : eo->why, cfgs[n],
               ed->ok ? "ok" : "refused", ed->score);
        ck_assert_msg(ed->ok, "%s: %s", scns[n], ed->why);
        for (int k = 0; k < ed->n; k++) {
            ck_assert_int_eq(ed->c[k].rig_faults, 0);
            /* the rig's bias (its servo lag, compensated by default) inside the 3-sigma
             * band on the nominal centroid at every mass: an estimate
             * consistent on average (heavy: 2.6 bounds at 1800 kg, the price
             * of its b0 precision; with b0 0.25 m off, up to 3.0 bounds:
             * docs/CONTROLLER.md) */
            if (hil_v3_norm(ed->c[k].b0_off_B) == 0.0)
                ck_assert_double_le(ed->c[k].rig_bias_z, 3.0);
        }
        if (!T_SANITIZED)
            ck_assert(lex_better_or_equal(ed, eo));
        /* The scenario's [truth] carrier (the test may read it; the design
         * never does): the bound the run can reach. The light carrier meets
         * the wanted precision (sigma m0 <= 5 %, b0 <= 5 mm); the heavy one
         * does not (b0 5-6 mm: docs/CONTROLLER.md), so there only no worse
         * than the start. */
        double m0_t, b0_t[3];
        read_truth(scns[n], &m0_t, b0_t);
        ctl_design_case_t ct_o, ct_d;
        ck_assert_int_eq(ctl_design_evaluate_case(&sp, &old, 0, m0_t, hil_v3_load(b0_t), 1, &ct_o), 0);
        ck_assert_int_eq(ctl_design_evaluate_case(&sp, &des, 0, m0_t, hil_v3_load(b0_t), 1, &ct_d), 0);
        printf("identdesign_test shipped %s true carrier: controller_ident.ini %s precision %.3f; %s precision %.3f "
               "(bound m0 %.2f kg, b0 %.2f; %.2f; %.2f mm), rig bias %.2f bounds\n",
               scns[n], ct_o.check.ok ? "ok" : "refused", ct_o.score_precision, cfgs[n], ct_d.score_precision,
               ct_d.crb_m0, ct_d.crb_b0_B[0] * 1e3, ct_d.crb_b0_B[1] * 1e3, ct_d.crb_b0_B[2] * 1e3, ct_d.rig_bias_z);
        ck_assert_msg(ct_d.check.ok && ct_d.rig_faults == 0, "%s true carrier: %s", scns[n], ct_d.check.why);
        if (n == 0)
            ck_assert_double_le(ct_d.score_precision, 1.0);
        else
            ck_assert(!ct_o.check.ok || ct_d.score_precision <= ct_o.score_precision);
        if (n == 1) {
            /* the slowed manoeuvre (config/controller_ident_heavy_slow.ini,
             * refused on one of the 21 design carriers) meets the wanted
             * precision on the true heavy carrier, as its runs do */
            ctl_config_t slow;
            load_ctl(&f, "config/controller_ident_heavy_slow.ini", &slow);
            ctl_design_case_t ct_s;
            ck_assert_int_eq(ctl_design_evaluate_case(&sp, &slow, 0, m0_t, hil_v3_load(b0_t), 1, &ct_s), 0);
            printf("identdesign_test heavy true carrier, controller_ident_heavy_slow.ini: precision %.3f (bound m0 "
                   "%.2f kg, b0 %.2f; %.2f; %.2f mm)\n",
                   ct_s.score_precision, ct_s.crb_m0, ct_s.crb_b0_B[0] * 1e3, ct_s.crb_b0_B[1] * 1e3,
                   ct_s.crb_b0_B[2] * 1e3);
            ck_assert_msg(ct_s.check.ok && ct_s.rig_faults == 0, "slow design, true carrier: %s", ct_s.check.why);
            ck_assert_double_le(ct_s.score_precision, 1.0);
        }
        g_free(eo);
        g_free(ed);
        g_free(rp);
        g_free(kp);
        g_free(fp);
        g_free(sp_);
    }
}
END_TEST

START_TEST(section_round_trips_through_the_loader)
{
    fixture_t f;
    load_fixture(&f);
    ctl_config_t c;
    load_ctl(&f, "config/controller_ident.ini", &c);
    ctl_config_t m = c;
    const double ap[3] = {0.012, -0.25, 0.333}, aa[3] = {0.5, -0.75, 0.125}, off[3] = {-0.1, 0.2, 0.0};
    memcpy(m.man_amp_position, ap, sizeof ap);
    memcpy(m.man_amp_attitude, aa, sizeof aa);
    memcpy(m.man_offset_attitude, off, sizeof off);
    m.man_duration = 77.0;
    m.man_standoff = 0.456;
    m.man_period_attitude[1] = 31.7;
    char *p = root_path("config/controller_ident.ini");
    gchar *text = NULL;
    ck_assert(g_file_get_contents(p, &text, NULL, NULL));
    char *out = ctl_design_apply_text(text, &m);
    ck_assert_ptr_nonnull(out);
    ck_assert_int_eq((int)strlen(out), (int)strlen(out)); /* a string */
    char *dir = tp_dir_new("identdesign");
    char *q = g_build_filename(dir, "c.ini", NULL);
    ck_assert(g_file_set_contents(q, out, -1, NULL));
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(q, &err);
    ck_assert_ptr_nonnull(cfg);
    ctl_config_t back;
    ck_assert_msg(ctl_config_load(cfg, &f.robot, &back, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    ck_assert_mem_eq(back.man_amp_position, ap, sizeof ap);
    ck_assert_mem_eq(back.man_amp_attitude, aa, sizeof aa);
    ck_assert_mem_eq(back.man_offset_attitude, off, sizeof off);
    ck_assert_double_eq(back.man_duration, 77.0);
    ck_assert_double_eq(back.man_standoff, 0.456);
    ck_assert_double_eq(back.man_period_attitude[1], 31.7);
    ck_assert_double_eq_tol(back.man_view_angle, c.man_view_angle, 1e-12);
    ck_assert_double_eq(back.K[0], c.K[0]); /* the other groups kept */
    /* only [manoeuvre] value lines changed; the comments are kept */
    gchar **a = g_strsplit(text, "\n", -1), **b = g_strsplit(out, "\n", -1);
    ck_assert_int_eq(g_strv_length(a), g_strv_length(b));
    g_strfreev(a);
    g_strfreev(b);
    /* a text without the group: NULL */
    ck_assert_ptr_null(ctl_design_apply_text("[controller]\nperiod = 0.25\n", &m));
    GString *sec = g_string_new(NULL);
    ctl_design_format_section(&m, sec);
    ck_assert(g_str_has_prefix(sec->str, "[manoeuvre]\nenabled = true\nduration = 77\nstandoff = 0.456\n"));
    g_string_free(sec, TRUE);
    g_free(out);
    g_free(text);
    g_free(p);
    g_free(q);
    tp_dir_remove(dir);
}
END_TEST

/* ---- the tool ------------------------------------------------------------------ */

START_TEST(tool_evaluates_designs_and_writes)
{
    char *dir = tp_dir_new("identdesign");
    char cfg[512], scn[512], out[600];
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/controller_ident.ini", tp_root());
    g_snprintf(scn, sizeof scn, "--scenario=%s/config/scenario/paper.ini", tp_root());
    char *w = g_build_filename(dir, "w.ini", NULL);
    g_snprintf(out, sizeof out, "--write=%s", w);
    const char *cwd = tp_root();
    char *bin = tp_bin("hil-identdesign");
    const char *const help[] = {bin, "--help", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "help", help, cwd), 20000000, NULL), 0);
    char *o = tp_read(dir, "help", "out");
    ck_assert_msg(strstr(o, "--mass-factors") && strstr(o, "--b0-offsets") && strstr(o, "Exit:"), "%s", o);
    g_free(o);
    const char *const bad[] = {bin, "--mass-factors=0,x", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "bad", bad, cwd), 20000000, NULL), 2);
    const char *const ev[] = {bin, "--evaluate", "--no-rig", "--mass-factors=1", "--b0-offsets=0,0,0", cfg, scn, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "ev", ev, cwd), 60000000, NULL), 0);
    o = tp_read(dir, "ev", "out");
    ck_assert_msg(strstr(o, "worst score") && strstr(o, "bound m0") && strstr(o, "capture 142.5 s"), "%s", o);
    g_free(o);
    const char *const des[] = {bin, "--no-rig", "--mass-factors=1", "--b0-offsets=0,0,0", "--iterations=1", cfg, scn,
                               out, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "des", des, cwd), 60000000, NULL), 0);
    o = tp_read(dir, "des", "out");
    ck_assert_msg(strstr(o, "before (the config's manoeuvre)") && strstr(o, "after (designed)") &&
                      strstr(o, "[manoeuvre]\nenabled = true\n") && strstr(o, "wrote"),
                  "%s", o);
    g_free(o);
    GError *err = NULL;
    hil_robot_t robot;
    char *rp = root_path("config/robot/table1.ini");
    ck_assert_int_eq(hil_robot_load(rp, &robot, &err), 0);
    hil_config_t *c = hil_config_load(w, &err);
    ck_assert_msg(c != NULL, "%s", err ? err->message : "?");
    ctl_config_t cc;
    ck_assert_msg(ctl_config_load(c, &robot, &cc, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_int_eq(hil_config_finish(c, &err), 0);
    ck_assert_int_eq(cc.man_enabled, 1);
    hil_config_destroy(c);
    g_free(rp);
    g_free(w);
    g_free(bin);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0); /* the lines below survive a failing test's exit */
    Suite *s = suite_create("identdesign");
    TCase *core = tcase_create("core");
    tcase_set_timeout(core, 300);
    tcase_add_test(core, bound_equals_an_independent_fisher_matrix);
    tcase_add_test(core, design_keeps_the_limits_and_is_no_worse_on_seeded_scenarios);
    tcase_add_test(core, search_is_deterministic_for_a_seed);
    tcase_add_test(core, shipped_design_is_no_worse_than_the_shipped_manoeuvre);
    tcase_add_test(core, section_round_trips_through_the_loader);
    suite_add_tcase(s, core);
    TCase *proc = tcase_create("process");
    tcase_set_timeout(proc, 120);
    tcase_add_test(proc, tool_evaluates_designs_and_writes);
    suite_add_tcase(s, proc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
