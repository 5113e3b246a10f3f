/* The camera chain's measured noise (tools/chainnoise.h, hil-chainnoise):
 * the statistics against synthetic first-order Gauss-Markov errors of known
 * bias, sigma and tau over many seeded cases (tolerances from the sample
 * count), the pairing against truth composed another way, --apply on copies
 * of config/estimator.ini, and the tool end to end on synthetic logs of
 * PLANT_TRUTH and CAMERA_POSE built from a known motion plus a known
 * correlated error. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "common/hil_math.h"
#include "common/hil_rand.h"
#include "testlog.h"
#include "testproc.h"
#include "tools/chainnoise.h"

/* ---- synthetic error sequences -------------------------------------------------- */

/* The parameters of one axis's error: e = bias + x, x first-order
 * Gauss-Markov with std sigma and lag-1 autocorrelation rho at the period. */
typedef struct gm {
    double bias, sigma, rho;
} gm_t;

/* n_runs runs of n samples each, period dt, every axis its own gm; a frame
 * is dropped with probability p_drop (the process goes on, no sample).
 * *n_lag: the pairs one period apart within a run. */
static void make_runs(hil_rand_t *st, const gm_t *g, int n_runs, long n, double dt, double p_drop, GArray **runs,
                      long *n_lag)
{
    *n_lag = 0;
    for (int r = 0; r < n_runs; r++) {
        runs[r] = g_array_new(FALSE, FALSE, sizeof(chainnoise_pair_t));
        double x[CHAINNOISE_NAXES];
        for (int a = 0; a < CHAINNOISE_NAXES; a++)
            x[a] = g[a].sigma * hil_rand_normal(st); /* stationary from the start */
        int prev_kept = 0;
        for (long k = 0; (long)runs[r]->len < n; k++) {
            if (k > 0)
                for (int a = 0; a < CHAINNOISE_NAXES; a++)
                    x[a] = g[a].rho * x[a] + g[a].sigma * sqrt(1.0 - g[a].rho * g[a].rho) * hil_rand_normal(st);
            if (k > 0 && hil_rand_uniform(st) < p_drop) {
                prev_kept = 0;
                continue;
            }
            chainnoise_pair_t p;
            memset(&p, 0, sizeof p);
            p.t_s = 100.0 * r + dt * (double)k; /* every run starts near 0 again: no join */
            for (int a = 0; a < 3; a++) {
                p.e_C[a] = g[a].bias + x[a];
                p.e_I[a] = g[3 + a].bias + x[3 + a];
            }
            g_array_append_val(runs[r], p);
            *n_lag += prev_kept;
            prev_kept = 1;
        }
    }
}

static void free_runs(GArray **runs, int n)
{
    for (int r = 0; r < n; r++)
        g_array_free(runs[r], TRUE);
}

/* Theoretical standard errors of an AR(1) of n samples, n_lag lag pairs. */
static double se_bias_of(const gm_t *g, long n)
{
    return g->sigma * sqrt((1.0 + g->rho) / ((1.0 - g->rho) * (double)n));
}
static double se_std_of(const gm_t *g, long n)
{
    return g->sigma * sqrt((1.0 + g->rho * g->rho) / (2.0 * (double)n * (1.0 - g->rho * g->rho)));
}
static double se_rho_of(const gm_t *g, long n_lag) { return sqrt((1.0 - g->rho * g->rho) / (double)n_lag); }

/* Over 150 seeded cases (1-3 runs, dropped frames, periods 0.05-0.25 s,
 * tau 0.5-50 periods, some white): every axis's bias, std, rho and tau
 * within 5 theoretical standard errors of the truth (plus, for the std and
 * rho, the first-order bias of a record of n samples about its own mean:
 * -(1 + rho) / (2 n (1 - rho)) sigma and -(1 + 3 rho) / n), the reported
 * standard errors within 30 % of the theoretical ones, and the 95 %
 * intervals from them covering the truth about 95 % of the time. */
START_TEST(gauss_markov_parameters_recovered)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0xc4a1, 17);
    long cover[3] = {0}, total = 0;
    for (int cs = 0; cs < 150; cs++) {
        static const double kDt[3] = {0.05, 0.1, 0.25};
        double dt = kDt[cs % 3];
        int n_runs = 1 + (int)(hil_rand_uniform(&st) * 3.0);
        long n = 3000 + (long)(hil_rand_uniform(&st) * 9000.0) / n_runs;
        gm_t g[CHAINNOISE_NAXES];
        for (int a = 0; a < CHAINNOISE_NAXES; a++) {
            g[a].bias = 1e-3 * (hil_rand_uniform(&st) - 0.5);
            g[a].sigma = 1e-3 * (0.05 + 0.45 * hil_rand_uniform(&st));
            double tau = dt * (0.5 + 49.5 * hil_rand_uniform(&st));
            g[a].rho = cs % 10 == 9 ? 0.0 : exp(-dt / tau);
        }
        GArray *runs[3];
        long n_lag;
        make_runs(&st, g, n_runs, n, dt, cs % 4 == 3 ? 0.02 : 0.0, runs, &n_lag);
        chainnoise_stats_t s;
        ck_assert_int_eq(chainnoise_stats(runs, n_runs, &s), 0);
        ck_assert_int_eq(s.n, n * n_runs);
        ck_assert_double_eq_tol(s.dt_s, dt, 1e-9);
        long N = n * n_runs;
        for (int a = 0; a < CHAINNOISE_NAXES; a++) {
            const chainnoise_axis_t *x = &s.axis[a];
            const gm_t *t = &g[a];
            ck_assert_int_eq(x->n, N);
            ck_assert_int_eq(x->n_lag, n_lag);
            double tb = 5.0 * se_bias_of(t, N);
            double ts = 5.0 * se_std_of(t, N) + (1.0 + t->rho) / (2.0 * (double)n * (1.0 - t->rho)) * t->sigma;
            double tr = 5.0 * se_rho_of(t, n_lag) + (1.0 + 3.0 * t->rho) / (double)n;
            ck_assert_msg(fabs(x->bias - t->bias) <= tb, "case %d axis %d: bias %g, true %g, tol %g", cs, a, x->bias,
                          t->bias, tb);
            ck_assert_msg(fabs(x->std - t->sigma) <= ts, "case %d axis %d: std %g, true %g, tol %g", cs, a, x->std,
                          t->sigma, ts);
            ck_assert_msg(fabs(x->rho - t->rho) <= tr, "case %d axis %d: rho %g, true %g, tol %g", cs, a, x->rho,
                          t->rho, tr);
            /* tau is rho's image: within the image of rho's tolerance */
            double tau = chainnoise_tau(t->rho, dt);
            ck_assert_double_eq_tol(x->tau_s, chainnoise_tau(x->rho, s.dt_s), 1e-12);
            ck_assert_msg(x->tau_s >= chainnoise_tau(t->rho - tr, dt) && x->tau_s <= chainnoise_tau(t->rho + tr, dt),
                          "case %d axis %d: tau %g, true %g", cs, a, x->tau_s, tau);
            /* the reported standard errors: the theoretical ones at the
             * estimates, within what the estimates' tolerances move them (first order) */
            double rs = ts / t->sigma, r2 = 1.0 - t->rho * t->rho;
            ck_assert_double_eq_tol(x->se_bias / se_bias_of(t, N), 1.0, rs + tr / r2);
            ck_assert_double_eq_tol(x->se_std / se_std_of(t, N), 1.0, rs + 2.0 * tr / r2);
            ck_assert_double_eq_tol(x->se_rho / se_rho_of(t, n_lag), 1.0, tr / r2);
            ck_assert_double_eq_tol(x->n_eff, (double)N * (1.0 - x->rho) / (1.0 + x->rho), 1e-6 * (double)N);
            cover[0] += fabs(x->bias - t->bias) <= 1.96 * x->se_bias;
            cover[1] += fabs(x->std - t->sigma) <= 1.96 * x->se_std;
            cover[2] += fabs(x->rho - t->rho) <= 1.96 * x->se_rho;
            total++;
            /* a true first-order process: the whitened residual is white */
            ck_assert_msg(fabs(x->white_rho) <= 5.0 / sqrt((double)x->n_white), "case %d axis %d: white %g", cs, a,
                          x->white_rho);
        }
        /* the pooled isotropic model in I: sigma^2 the mean variance, rho the
         * mean autocovariance over the mean variance */
        double v = 0, c1 = 0, tol = 0;
        for (int a = 3; a < 6; a++) {
            v += g[a].sigma * g[a].sigma / 3.0;
            c1 += g[a].rho * g[a].sigma * g[a].sigma / 3.0;
            tol += 5.0 * se_rho_of(&g[a], n_lag) + (1.0 + 3.0 * g[a].rho) / (double)n;
        }
        double mv = 0;
        for (int a = 3; a < 6; a++)
            mv += s.axis[a].std * s.axis[a].std / 3.0;
        ck_assert_double_eq_tol(s.iso.std, sqrt(mv), 1e-15);
        ck_assert_int_eq(s.iso.n, 3 * N);
        ck_assert_msg(fabs(s.iso.rho - c1 / v) <= tol, "case %d: iso rho %g, true %g", cs, s.iso.rho, c1 / v);
        ck_assert_double_eq_tol(s.iso.tau_s, chainnoise_tau(s.iso.rho, s.dt_s), 1e-12);
        free_runs(runs, n_runs);
    }
    for (int q = 0; q < 3; q++)
        ck_assert_msg((double)cover[q] / (double)total >= 0.90, "95 %% interval %d covers %ld of %ld", q, cover[q],
                      total);
}
END_TEST

/* A process smoother than first order (an AR(1) through a second pole)
 * fails the AR(1) check: its whitened residual is correlated. */
START_TEST(ar1_check_flags_a_second_order_error)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0xc4a1, 2);
    GArray *run = g_array_new(FALSE, FALSE, sizeof(chainnoise_pair_t));
    double x = 0, y = 0;
    for (int k = 0; k < 20000; k++) {
        x = 0.9 * x + hil_rand_normal(&st);
        y = 0.9 * y + x;
        chainnoise_pair_t p;
        memset(&p, 0, sizeof p);
        p.t_s = 0.25 * k;
        for (int a = 0; a < 3; a++)
            p.e_C[a] = p.e_I[a] = 1e-5 * (a == 0 ? y : x);
        g_array_append_val(run, p);
    }
    chainnoise_stats_t s;
    ck_assert_int_eq(chainnoise_stats(&run, 1, &s), 0);
    ck_assert_double_gt(s.axis[0].white_rho, 3.0 * 1.96 / sqrt((double)s.axis[0].n_white));
    ck_assert_double_lt(fabs(s.axis[1].white_rho), 5.0 / sqrt((double)s.axis[1].n_white));
    g_array_free(run, TRUE);
}
END_TEST

/* Lag-1 products only between frames one period apart within a run: a
 * dropped frame, a second run starting over, a repeated period do not
 * pair; too little data is refused. */
START_TEST(lag_pairs_within_runs_only)
{
    GArray *r[2];
    for (int i = 0; i < 2; i++)
        r[i] = g_array_new(FALSE, FALSE, sizeof(chainnoise_pair_t));
    const double ta[] = {0.0, 0.25, 0.5, 1.0, 1.25, 1.5, 1.75}; /* 0.75 dropped: 5 pairs */
    const double tb[] = {0.1, 0.35, 0.6};                       /* 2 pairs, none to run a's end */
    for (size_t k = 0; k < G_N_ELEMENTS(ta) + G_N_ELEMENTS(tb); k++) {
        chainnoise_pair_t p;
        memset(&p, 0, sizeof p);
        int in_a = k < G_N_ELEMENTS(ta);
        p.t_s = in_a ? ta[k] : tb[k - G_N_ELEMENTS(ta)];
        p.e_C[0] = p.e_I[0] = 1e-4 * (double)(k % 3);
        g_array_append_val(r[in_a ? 0 : 1], p);
    }
    chainnoise_stats_t s;
    ck_assert_int_eq(chainnoise_stats(r, 2, &s), 0);
    ck_assert_int_eq(s.n, 10);
    ck_assert_double_eq_tol(s.dt_s, 0.25, 1e-12);
    ck_assert_int_eq(s.axis[0].n_lag, 7);
    ck_assert_int_eq(s.iso.n_lag, 21);
    g_array_set_size(r[0], 2);
    ck_assert_int_eq(chainnoise_stats(r, 1, &s), -1); /* 2 samples */
    free_runs(r, 2);
}
END_TEST

/* ---- the pairing ------------------------------------------------------------------- */

static hil_quat_t rand_quat(hil_rand_t *st)
{
    hil_quat_t q = {hil_rand_normal(st), hil_rand_normal(st), hil_rand_normal(st), hil_rand_normal(st)};
    return hil_quat_normalize(q);
}
static hil_vec3_t rand_v3(hil_rand_t *st, double scale)
{
    return hil_v3(scale * hil_rand_normal(st), scale * hil_rand_normal(st), scale * hil_rand_normal(st));
}
static hil_xform_t rand_xform(hil_rand_t *st, double scale)
{
    return hil_xform(hil_quat_to_mat3(rand_quat(st)), rand_v3(st, scale));
}

/* A motion for which the tool's interpolation is exact: E and the target
 * move at constant velocity and turn at a constant rate about fixed axes. */
typedef struct motion {
    hil_xform_t E0, T0;
    hil_vec3_t vE, wE, vT, wT;
} motion_t;

static void motion_rand(hil_rand_t *st, motion_t *m)
{
    m->E0 = rand_xform(st, 1.0);
    m->T0 = rand_xform(st, 1.0);
    m->vE = rand_v3(st, 0.01);
    m->wE = rand_v3(st, 0.01);
    m->vT = rand_v3(st, 0.005);
    m->wT = rand_v3(st, 0.01);
}

static hil_xform_t move(hil_xform_t X0, hil_vec3_t v, hil_vec3_t w, double t)
{
    return hil_xform(hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(w, t))), X0.R),
                     hil_v3_add(X0.p, hil_v3_scale(v, t)));
}

static hil_plant_truth_t truth_msg(const motion_t *m, int64_t utime)
{
    double t = (double)utime * 1e-6;
    hil_plant_truth_t p;
    memset(&p, 0, sizeof p);
    p.utime = utime;
    hil_xform_t E = move(m->E0, m->vE, m->wE, t), T = move(m->T0, m->vT, m->wT, t);
    hil_v3_store(E.p, p.pe_I);
    hil_quat_store(hil_mat3_to_quat(E.R), p.q_IE);
    hil_v3_store(T.p, p.rt_I);
    hil_quat_store(hil_mat3_to_quat(T.R), p.q_IT);
    p.q_IB[0] = 1.0;
    return p;
}

/* The true T_CM at t, composed as (T_IE T_EC)^-1 (T_IT T_TG T_GM). */
static hil_xform_t true_T_CM(const motion_t *m, const chainnoise_frames_t *fr, double t)
{
    hil_xform_t T_IC = hil_xform_mul(move(m->E0, m->vE, m->wE, t), fr->T_EC);
    hil_xform_t T_IM = hil_xform_mul(hil_xform_mul(move(m->T0, m->vT, m->wT, t), fr->T_TG), fr->T_GM);
    return hil_xform_mul(hil_xform_inverse(T_IC), T_IM);
}

/* A camera measurement: the truth at utime with error dp (m, in C) and a
 * small rotation error dphi (rad, in C). */
static hil_camera_pose_t camera_msg(const motion_t *m, const chainnoise_frames_t *fr, int64_t utime, hil_vec3_t dp,
                                    hil_vec3_t dphi, int8_t status)
{
    hil_xform_t T_CM = true_T_CM(m, fr, (double)utime * 1e-6);
    hil_camera_pose_t c;
    memset(&c, 0, sizeof c);
    c.utime = utime;
    c.status = status;
    hil_v3_store(hil_v3_add(T_CM.p, dp), c.p_CM);
    hil_quat_store(hil_mat3_to_quat(hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(dphi)), T_CM.R)), c.q_CM);
    return c;
}

/* Every measurement's error in C is the one put in; in I it is
 * R_IE (p_EG_meas - p_EG_true) with p_EG = p_EC + R_EC (p_CM - R_CM R_GM^T p_GM),
 * which a rotation error moves when p_GM is not 0; stamps between truth
 * samples, not-OK frames and stamps beyond the truth are told apart. */
START_TEST(pairs_are_the_error_put_in)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0xc4a1, 3);
    for (int trial = 0; trial < 20; trial++) {
        motion_t m;
        motion_rand(&st, &m);
        chainnoise_frames_t fr = {rand_xform(&st, 0.3), rand_xform(&st, 0.2), rand_xform(&st, 0.05)};
        chainnoise_run_t *r = chainnoise_run_create(&fr);
        for (int64_t u = 1000000; u <= 10500000; u += 10000) {
            if (u > 5200000 && u < 5300000) /* a 100 ms hole: not interpolated across */
                continue;
            hil_plant_truth_t p = truth_msg(&m, u);
            chainnoise_run_add_truth(r, &p);
            chainnoise_run_add_truth(r, &p); /* a repeat is dropped */
        }
        hil_vec3_t dp[40], dphi[40];
        int64_t stamp[40];
        for (int k = 0; k < 40; k++) { /* 3 ms after a truth sample; the first before the truth, the last after */
            stamp[k] = 950000 + 250000 * (int64_t)k + 3000;
            dp[k] = rand_v3(&st, 2e-4);
            dphi[k] = rand_v3(&st, 1e-4);
        }
        for (int k = 39; k >= 0; k--) { /* out of order: sorted when paired */
            hil_camera_pose_t c =
                camera_msg(&m, &fr, stamp[k], dp[k], dphi[k],
                           k == 7 ? HIL_CAMERA_POSE_T_STATUS_NO_DETECTION : HIL_CAMERA_POSE_T_STATUS_OK);
            chainnoise_run_add_camera(r, &c);
        }
        chainnoise_counts_t cnt;
        /* t since the first truth (1 s): from 2 s, stamps from 3 s (k >= 9) */
        GArray *pairs = chainnoise_run_pairs(r, 2.0, 1e9, &cnt);
        ck_assert_int_eq(cnt.cam_ok, 39);
        ck_assert_int_eq(cnt.cam_not_ok, 1);
        ck_assert_int_eq(cnt.no_truth, 3); /* k = 0, 17 (the hole), 39 */
        ck_assert_int_eq(cnt.outside, 7);  /* k = 1-6, 8 */
        ck_assert_int_eq(cnt.pairs, 29);
        ck_assert_int_eq(pairs->len, 29);
        int j = 0;
        for (int k = 9; k < 39; k++) {
            if (k == 17)
                continue;
            const chainnoise_pair_t *p = &g_array_index(pairs, chainnoise_pair_t, j++);
            double t = (double)stamp[k] * 1e-6;
            ck_assert_double_eq_tol(p->t_s, t - 1.0, 1e-12);
            hil_xform_t T_IE = move(m.E0, m.vE, m.wE, t);
            hil_xform_t T_IG = hil_xform_mul(move(m.T0, m.vT, m.wT, t), fr.T_TG);
            hil_xform_t T_CM = true_T_CM(&m, &fr, t);
            hil_mat3_t R_CM_meas = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(dphi[k])), T_CM.R);
            hil_vec3_t p_GM = fr.T_GM.p;
            hil_vec3_t pEG_true = hil_v3_add(
                fr.T_EC.p,
                hil_m3_mul_v(fr.T_EC.R, hil_v3_sub(T_CM.p, hil_m3_mul_v(T_CM.R, hil_m3_tmul_v(fr.T_GM.R, p_GM)))));
            hil_vec3_t pEG_meas = hil_v3_add(
                fr.T_EC.p,
                hil_m3_mul_v(fr.T_EC.R, hil_v3_sub(hil_v3_add(T_CM.p, dp[k]),
                                                   hil_m3_mul_v(R_CM_meas, hil_m3_tmul_v(fr.T_GM.R, p_GM)))));
            hil_vec3_t eI = hil_m3_mul_v(T_IE.R, hil_v3_sub(pEG_meas, pEG_true));
            hil_vec3_t dP = hil_v3_sub(T_IG.p, T_IE.p);
            for (int a = 0; a < 3; a++) {
                ck_assert_msg(fabs(p->e_C[a] - hil_v3_get(dp[k], a)) < 1e-12, "k %d a %d diff %g", k, a,
                              p->e_C[a] - hil_v3_get(dp[k], a));
                ck_assert_double_eq_tol(p->e_I[a], hil_v3_get(eI, a), 1e-12);
                ck_assert_double_eq_tol(p->dP_I[a], hil_v3_get(dP, a), 1e-12);
            }
        }
        g_array_unref(pairs);
        chainnoise_run_destroy(r);
    }
}
END_TEST

/* ---- --apply ------------------------------------------------------------------------ */

static char *repo_file(const char *rel)
{
    char *p = g_build_filename(tp_root(), rel, NULL);
    char *text = NULL;
    ck_assert_msg(g_file_get_contents(p, &text, NULL, NULL), "cannot read %s", p);
    g_free(p);
    return text;
}

/* text without its [estimator] tau_camera line and the comment line above it. */
static char *without_tau(const char *text)
{
    gchar **lines = g_strsplit(text, "\n", -1);
    GString *o = g_string_new(NULL);
    for (int i = 0; lines[i]; i++) {
        if (g_str_has_prefix(lines[i], "tau_camera"))
            continue;
        if (lines[i + 1] && g_str_has_prefix(lines[i + 1], "tau_camera") && lines[i][0] == '#')
            continue;
        g_string_append(o, lines[i]);
        if (lines[i + 1])
            g_string_append_c(o, '\n');
    }
    g_strfreev(lines);
    return g_string_free(o, FALSE);
}

/* Line by line, after and before are the same but for the value lines of
 * the keys given, and, with ins, the two lines inserted after sigma_camera. */
static void assert_only_values_changed(const char *before, const char *after, const char *sigma, const char *tau,
                                       int ins)
{
    gchar **b = g_strsplit(before, "\n", -1), **a = g_strsplit(after, "\n", -1);
    int i = 0, j = 0, changed = 0;
    for (; b[i]; i++, j++) {
        ck_assert_msg(a[j] != NULL, "line %d gone", i + 1);
        if (g_str_has_prefix(b[i], "sigma_camera =")) {
            char *want = g_strdup_printf("sigma_camera = %s", sigma);
            ck_assert_str_eq(a[j], want);
            g_free(want);
            changed++;
            if (ins) {
                ck_assert_str_eq(a[++j], "# s, first-order Gauss-Markov correlation time of the camera error; 0 = "
                                         "white, the paper's assumption");
                char *t = g_strdup_printf("tau_camera = %s", tau);
                ck_assert_str_eq(a[++j], t);
                g_free(t);
            }
        } else if (g_str_has_prefix(b[i], "tau_camera =")) {
            char *want = g_strdup_printf("tau_camera = %s", tau);
            ck_assert_str_eq(a[j], want);
            g_free(want);
            changed++;
        } else {
            ck_assert_msg(strcmp(a[j], b[i]) == 0, "line %d changed: '%s' -> '%s'", i + 1, b[i], a[j]);
        }
    }
    ck_assert_msg(a[j] == NULL, "lines added at the end");
    ck_assert_int_eq(changed, ins ? 1 : 2);
    g_strfreev(a);
    g_strfreev(b);
}

/* config/estimator.ini (with tau_camera, and without it: inserted) keeps
 * every other byte; CRLF, an unterminated last line, spacing and look-alike
 * keys; files it cannot apply to. */
START_TEST(apply_keeps_every_other_line)
{
    char *orig = repo_file("config/estimator.ini");
    char *bare = without_tau(orig);
    ck_assert_ptr_null(strstr(bare, "tau_camera"));
    int ins = -1;
    GError *err = NULL;
    char *a1 = chainnoise_apply_ini(bare, 1.83e-4, 7.13, &ins, &err);
    ck_assert_ptr_nonnull(a1);
    ck_assert_int_eq(ins, 1);
    assert_only_values_changed(bare, a1, "0.000183", "7.13", 1);
    char *a2 = chainnoise_apply_ini(a1, 2.5e-4, 0.0, &ins, &err);
    ck_assert_int_eq(ins, 0);
    assert_only_values_changed(a1, a2, "0.00025", "0", 0);
    /* the shipped file: with tau_camera when this branch's line is in, else inserted */
    int has_tau = strstr(orig, "\ntau_camera =") != NULL;
    char *a3 = chainnoise_apply_ini(orig, 1.83e-4, 7.13, &ins, &err);
    ck_assert_int_eq(ins, !has_tau);
    assert_only_values_changed(orig, a3, "0.000183", "7.13", !has_tau);
    /* what GLib reads back */
    GKeyFile *kf = g_key_file_new();
    ck_assert(g_key_file_load_from_data(kf, a1, (gsize)-1, G_KEY_FILE_NONE, NULL));
    char *v = g_key_file_get_value(kf, "estimator", "sigma_camera", NULL);
    ck_assert_str_eq(v, "0.000183");
    g_free(v);
    v = g_key_file_get_value(kf, "estimator", "tau_camera", NULL);
    ck_assert_str_eq(v, "7.13");
    g_free(v);
    g_key_file_free(kf);

    /* CRLF: the result is the LF result with CRLF */
    gchar **l = g_strsplit(bare, "\n", -1);
    char *crlf = g_strjoinv("\r\n", l);
    g_strfreev(l);
    char *a4 = chainnoise_apply_ini(crlf, 1.83e-4, 7.13, &ins, &err);
    l = g_strsplit(a1, "\n", -1);
    char *want = g_strjoinv("\r\n", l);
    g_strfreev(l);
    ck_assert_str_eq(a4, want);

    struct {
        const char *in, *out;
    } cases[] = {
        {"[estimator]\nsigma_camera = 1", "[estimator]\nsigma_camera = 0.000183\n# s, first-order Gauss-Markov "
                                          "correlation time of the camera error; 0 = white, the paper's "
                                          "assumption\ntau_camera = 7.13"},
        {"[a]\nsigma_camera = 1\n[estimator]\n  sigma_camera=2\nsigma_camera_x = 3\ntau_camera   =  4 "
         "\n[b]\ntau_camera "
         "= 5\n",
         "[a]\nsigma_camera = 1\n[estimator]\n  sigma_camera=0.000183\nsigma_camera_x = 3\ntau_camera   =  7.13\n[b]\n"
         "tau_camera = 5\n"},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        char *o = chainnoise_apply_ini(cases[i].in, 1.83e-4, 7.13, NULL, &err);
        ck_assert_str_eq(o, cases[i].out);
        g_free(o);
    }
    const char *bad[] = {"[other]\nsigma_camera = 1\n", "[estimator]\nsigma_gyro = 1\n",
                         "[estimator]\nsigma_camera = 1\nsigma_camera = 2\n",
                         "[estimator]\nsigma_camera = 1\ntau_camera = 1\ntau_camera = 2\n", ""};
    for (size_t i = 0; i < G_N_ELEMENTS(bad); i++) {
        ck_assert_ptr_null(chainnoise_apply_ini(bad[i], 1e-3, 1.0, NULL, &err));
        ck_assert_ptr_nonnull(err);
        g_clear_error(&err);
    }
    g_free(want);
    g_free(a4);
    g_free(crlf);
    g_free(a3);
    g_free(a2);
    g_free(a1);
    g_free(bare);
    g_free(orig);
}
END_TEST

/* ---- hil-chainnoise end to end ---------------------------------------------------- */

/* The error put into one synthetic log: per camera frame its time since the
 * first truth, whether it is OK, and e_C, e_I. */
typedef struct put {
    int n;
    double t[1000];
    int ok[1000];
    double e[1000][CHAINNOISE_NAXES];
} put_t;

/* The known error of the logs: bias, sigma, tau per C axis. */
static const double kBias[3] = {0.1e-3, -0.2e-3, 0.43e-3}, kSigma[3] = {0.1e-3, 0.15e-3, 0.25e-3},
                    kTau[3] = {1.0, 2.0, 1.5};
#define CAM_DT 0.25

/* A log of duration_s: PLANT_TRUTH at 100 Hz from 0.5 s, CAMERA_POSE at
 * 4 Hz (stamps 3 ms after a truth sample, logged at publication 0.2 s
 * later) with the known Gauss-Markov error in C; frame 10 NO_DETECTION.
 * What was put in goes to *put. */
static void write_log(const char *path, hil_rand_t *st, const motion_t *m, const chainnoise_frames_t *fr,
                      double duration_s, put_t *put, int with_camera)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    ck_assert_ptr_nonnull(log);
    int64_t t0 = 500000, end = t0 + (int64_t)llround(duration_s * 1e6);
    int64_t next_cam = t0 + 3000;
    double x[3];
    for (int a = 0; a < 3; a++)
        x[a] = kSigma[a] * hil_rand_normal(st);
    put->n = 0;
    for (int64_t u = t0; u <= end; u += 10000) {
        hil_plant_truth_t p = truth_msg(m, u);
        testlog_truth(log, &p);
        /* the camera frames whose truth is in: those stamped before this sample */
        for (; with_camera && next_cam < u && next_cam + 10000 <= end; next_cam += 250000) {
            int i = put->n++;
            ck_assert_int_lt(i, 1000);
            if (i > 0)
                for (int a = 0; a < 3; a++) {
                    double rho = exp(-CAM_DT / kTau[a]);
                    x[a] = rho * x[a] + kSigma[a] * sqrt(1.0 - rho * rho) * hil_rand_normal(st);
                }
            hil_vec3_t e_C = hil_v3(kBias[0] + x[0], kBias[1] + x[1], kBias[2] + x[2]);
            double tc = (double)next_cam * 1e-6;
            hil_vec3_t e_I = hil_m3_mul_v(hil_m3_mul(move(m->E0, m->vE, m->wE, tc).R, fr->T_EC.R), e_C);
            put->t[i] = (double)(next_cam - t0) * 1e-6;
            put->ok[i] = i != 10;
            for (int a = 0; a < 3; a++) {
                put->e[i][a] = hil_v3_get(e_C, a);
                put->e[i][3 + a] = hil_v3_get(e_I, a);
            }
            hil_camera_pose_t c =
                camera_msg(m, fr, next_cam, e_C, hil_v3_zero(),
                           put->ok[i] ? HIL_CAMERA_POSE_T_STATUS_OK : HIL_CAMERA_POSE_T_STATUS_NO_DETECTION);
            /* logged at publication */
            testlog_msg(log, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), &c, c.utime + 200000);
        }
    }
    lcm_eventlog_destroy(log);
}

/* The statistics of what was put in, computed plainly: the mean over all
 * runs, squares over all frames, lag-1 products between OK frames one
 * period apart within a run. */
typedef struct ref {
    long n;
    double mean[CHAINNOISE_NAXES], var[CHAINNOISE_NAXES], rho[CHAINNOISE_NAXES];
    double sigma_iso, rho_iso;
} ref_t;

static void ref_stats(const put_t *p, int n_runs, double from, double to, ref_t *r)
{
    memset(r, 0, sizeof *r);
    double c0[CHAINNOISE_NAXES] = {0}, c1[CHAINNOISE_NAXES] = {0};
    long nl = 0;
#define KEEP(q, i) ((q)->ok[i] && (q)->t[i] >= from && (q)->t[i] <= to)
    for (int pass = 0; pass < 2; pass++)
        for (int j = 0; j < n_runs; j++)
            for (int i = 0; i < p[j].n; i++) {
                if (!KEEP(&p[j], i))
                    continue;
                if (pass == 0)
                    r->n++;
                for (int a = 0; a < CHAINNOISE_NAXES; a++) {
                    if (pass == 0) {
                        r->mean[a] += p[j].e[i][a];
                        continue;
                    }
                    double d = p[j].e[i][a] - r->mean[a] / (double)r->n;
                    c0[a] += d * d;
                    if (i > 0 && KEEP(&p[j], i - 1)) {
                        c1[a] += d * (p[j].e[i - 1][a] - r->mean[a] / (double)r->n);
                        nl += a == 0;
                    }
                }
            }
#undef KEEP
    double v = 0, c = 0;
    for (int a = 0; a < CHAINNOISE_NAXES; a++) {
        r->mean[a] /= (double)r->n;
        r->var[a] = c0[a] / (double)(r->n - 1);
        r->rho[a] = (c1[a] / (double)nl) / (c0[a] / (double)r->n);
        if (a >= 3) {
            v += r->var[a] / 3.0;
            c += (c1[a] / (double)nl) / 3.0;
        }
    }
    double m0 = 0;
    for (int a = 3; a < 6; a++)
        m0 += c0[a] / (double)r->n / 3.0;
    r->sigma_iso = sqrt(v);
    r->rho_iso = c / m0;
}

/* One row of the table: axis name, then n, n_lag, bias, se, std, se, rho1,
 * se, tau, se (bias and its se "-" for I.iso: NAN). 0 when found. */
static int row_of(const char *out, const char *axis, double *v)
{
    char *key = g_strdup_printf("\n%s ", axis);
    const char *p = strstr(out, key);
    g_free(key);
    if (!p)
        return -1;
    gchar **f = g_strsplit_set(p + 1, " \n", -1);
    int k = 0;
    for (int i = 1; f[i] && k < 10; i++) {
        if (!*f[i])
            continue;
        v[k++] = strcmp(f[i], "-") == 0 ? NAN : g_ascii_strtod(f[i], NULL);
    }
    g_strfreev(f);
    return k == 10 ? 0 : -1;
}

static double snippet_value(const char *out, const char *key)
{
    char *k = g_strdup_printf("\n%s = ", key);
    const char *p = strstr(out, k);
    double v = p ? g_ascii_strtod(p + strlen(k), NULL) : NAN;
    g_free(k);
    return v;
}

/* The printed numbers are the statistics of the error put in (to their
 * printed digits), the model's sigma and tau those of the pooled I axes,
 * and near the generating bias, sigma and tau (5 standard errors). */
static void check_output(const char *out, const ref_t *r)
{
    static const char *const axes[] = {"C.x", "C.y", "C.z", "I.x", "I.y", "I.z"};
    for (int a = 0; a < CHAINNOISE_NAXES; a++) {
        double v[10];
        ck_assert_msg(row_of(out, axes[a], v) == 0, "no row %s in:\n%s", axes[a], out);
        ck_assert_int_eq((long)v[0], r->n);
        ck_assert_double_eq_tol(v[2], r->mean[a] * 1e3, 0.6e-4);
        ck_assert_double_eq_tol(v[4], sqrt(r->var[a]) * 1e3, 0.6e-4);
        ck_assert_double_eq_tol(v[6], r->rho[a], 0.6e-4);
        ck_assert_double_eq_tol(v[8], chainnoise_tau(r->rho[a], CAM_DT), 0.006 + 1e-3 * v[8]);
        if (a < 3) { /* against what generated it */
            gm_t g = {kBias[a], kSigma[a], exp(-CAM_DT / kTau[a])};
            ck_assert_double_le(fabs(v[2] * 1e-3 - g.bias), 5.0 * se_bias_of(&g, r->n));
            ck_assert_double_le(fabs(v[4] * 1e-3 - g.sigma), 5.0 * se_std_of(&g, r->n) + g.sigma / (double)r->n * 20);
            double tr = 5.0 * se_rho_of(&g, (long)v[1]) + (1.0 + 3.0 * g.rho) / (double)r->n * 2.0;
            ck_assert_double_le(fabs(v[6] - g.rho), tr);
            ck_assert(v[8] >= chainnoise_tau(g.rho - tr, CAM_DT) && v[8] <= chainnoise_tau(g.rho + tr, CAM_DT));
        }
    }
    double sig = snippet_value(out, "sigma_camera"), tau = snippet_value(out, "tau_camera");
    ck_assert_double_eq_tol(sig, r->sigma_iso, 0.005 * r->sigma_iso);
    double tau_ref = chainnoise_tau(r->rho_iso, CAM_DT);
    ck_assert_double_eq_tol(tau, tau_ref, 0.005 * tau_ref);
}

static char *write_ini(const char *dir, const char *name, const char *text)
{
    char *p = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

static void xform_keys(GString *s, const char *pk, const char *qk, hil_xform_t T)
{
    hil_quat_t q = hil_mat3_to_quat(T.R);
    g_string_append_printf(s, "%s = %.17g; %.17g; %.17g\n%s = %.17g; %.17g; %.17g; %.17g\n", pk, T.p.x, T.p.y, T.p.z,
                           qk, q.w, q.x, q.y, q.z);
}

static int run_tool(const char *dir, const char *tag, const char *const *args, char **out, char **err)
{
    pid_t pid = tp_spawn(dir, tag, "hil-chainnoise", args);
    int rc = tp_wait(pid, 60 * 1000000LL, NULL);
    if (out)
        *out = tp_read(dir, tag, "out");
    if (err)
        *err = tp_read(dir, tag, "err");
    return rc;
}

START_TEST(tool_on_synthetic_logs)
{
    char *dir = tp_dir_new("hil-chainnoise");
    hil_rand_t st;
    hil_rand_seed(&st, 0xc4a1, 5);
    chainnoise_frames_t fr = {rand_xform(&st, 0.3), rand_xform(&st, 0.2), rand_xform(&st, 0.05)};
    /* a whole [target] group: the tool reads it with the scenario's loader */
    GString *scn = g_string_new("[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\n[target]\nm = 500\n"
                                "I = 60; 80; 70; 0; 0; 0\nr = 2; 0; 0\nq_IT = 1; 0; 0; 0\nv = 0; 0; 0\n"
                                "omega = 0; 0; 0\n");
    xform_keys(scn, "p_TG", "q_TG", fr.T_TG);
    GString *frm = g_string_new("[hand_eye]\n");
    xform_keys(frm, "p_EC", "q_EC", fr.T_EC);
    g_string_append(frm, "[mockup]\n");
    xform_keys(frm, "p_GM", "q_GM", fr.T_GM);
    char *scn_path = write_ini(dir, "scn.ini", scn->str), *frm_path = write_ini(dir, "frames.ini", frm->str);
    char *log1 = g_build_filename(dir, "a.lcmlog", NULL), *log2 = g_build_filename(dir, "b.lcmlog", NULL);
    put_t *put = g_new0(put_t, 2);
    motion_t m1, m2;
    motion_rand(&st, &m1);
    motion_rand(&st, &m2);
    write_log(log1, &st, &m1, &fr, 120.0, &put[0], 1);
    write_log(log2, &st, &m2, &fr, 80.0, &put[1], 1);
    ref_t r;
    char *out = NULL, *err = NULL;

    /* one log, then both pooled */
    const char *a1[] = {log1, "--scenario", scn_path, "--frames", frm_path, NULL};
    ck_assert_int_eq(run_tool(dir, "one", a1, &out, &err), 0);
    ref_stats(put, 1, -1e9, 1e9, &r);
    ck_assert_int_eq(r.n, put[0].n - 1);
    check_output(out, &r);
    g_free(out);
    g_free(err);
    char *csv = g_build_filename(dir, "pairs.csv", NULL);
    const char *a2[] = {log1, log2, "-s", scn_path, "-f", frm_path, "--csv", csv, NULL};
    ck_assert_int_eq(run_tool(dir, "two", a2, &out, &err), 0);
    ref_stats(put, 2, -1e9, 1e9, &r);
    check_output(out, &r);
    ck_assert_ptr_nonnull(strstr(out, "pooled: 2 runs"));
    g_free(out);
    g_free(err);
    gchar *text = NULL;
    ck_assert(g_file_get_contents(csv, &text, NULL, NULL));
    long rows = -1; /* the header */
    for (const char *c = text; *c; c++)
        rows += *c == '\n';
    ck_assert_int_eq(rows, r.n);
    g_free(text);

    /* --from/--to: only those frames */
    const char *a3[] = {log1, "-s", scn_path, "-f", frm_path, "--from", "10", "--to", "40.5", NULL};
    ck_assert_int_eq(run_tool(dir, "window", a3, &out, &err), 0);
    ref_stats(put, 1, 10.0, 40.5, &r);
    ck_assert_int_eq(r.n, 122); /* stamps 0.003 + 0.25 i: i = 40..161 */
    check_output(out, &r);
    g_free(out);
    g_free(err);

    /* a run directory: its manifest's scenario and its frames, found */
    char *run = g_build_filename(dir, "run", NULL), *cfg = g_build_filename(run, "config", NULL);
    ck_assert_int_eq(g_mkdir_with_parents(cfg, 0755), 0);
    char *rlog = g_build_filename(run, "run.lcmlog", NULL);
    gchar *bytes = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(log1, &bytes, &len, NULL));
    ck_assert(g_file_set_contents(rlog, bytes, (gssize)len, NULL));
    g_free(bytes);
    char *man = write_ini(run, "manifest.ini", "[run]\nscenario=scn.ini\n");
    char *rscn = write_ini(cfg, "scn.ini", scn->str), *rfrm = write_ini(cfg, "frames.ini", frm->str);
    const char *a4[] = {run, NULL};
    ck_assert_int_eq(run_tool(dir, "rundir", a4, &out, &err), 0);
    ref_stats(put, 1, -1e9, 1e9, &r);
    check_output(out, &r);
    g_free(out);
    g_free(err);

    /* --apply on a copy of config/estimator.ini: the snippet's values, every other line kept */
    char *orig = repo_file("config/estimator.ini");
    char *est = write_ini(dir, "estimator.ini", orig);
    const char *a5[] = {log1, log2, "-s", scn_path, "-f", frm_path, "--apply", est, NULL};
    ck_assert_int_eq(run_tool(dir, "apply", a5, &out, &err), 0);
    char sv[G_ASCII_DTOSTR_BUF_SIZE], tv[G_ASCII_DTOSTR_BUF_SIZE];
    char *sig = g_strdup(chainnoise_format(sv, snippet_value(out, "sigma_camera")));
    char *tau = g_strdup(chainnoise_format(tv, snippet_value(out, "tau_camera")));
    ck_assert(g_file_get_contents(est, &text, NULL, NULL));
    int has_tau = strstr(orig, "\ntau_camera =") != NULL;
    assert_only_values_changed(orig, text, sig, tau, !has_tau);
    ck_assert_ptr_nonnull(strstr(out, has_tau ? "tau_camera = " : "(inserted)"));
    g_free(text);
    g_free(out);
    g_free(err);

    /* damaged: read around, the offset named, exit 3 */
    ck_assert(g_file_get_contents(log1, &bytes, &len, NULL));
    char *cut = g_build_filename(dir, "cut.lcmlog", NULL);
    ck_assert(g_file_set_contents(cut, bytes, (gssize)(len * 2 / 3 + 7), NULL));
    g_free(bytes);
    const char *a6[] = {cut, "-s", scn_path, "-f", frm_path, NULL};
    ck_assert_int_eq(run_tool(dir, "cut", a6, &out, &err), 3);
    ck_assert_msg(strstr(err, "damaged at byte "), "%s", err);
    ck_assert_ptr_nonnull(strstr(out, "[estimator]"));
    g_free(out);
    g_free(err);

    /* no usable pair: truth only, or a window without frames (exit 1, nothing applied) */
    char *bare = g_build_filename(dir, "truth.lcmlog", NULL);
    put_t *none = g_new0(put_t, 1);
    write_log(bare, &st, &m1, &fr, 5.0, none, 0);
    g_free(none);
    const char *a7[] = {bare, "-s", scn_path, "-f", frm_path, NULL};
    ck_assert_int_eq(run_tool(dir, "nopairs", a7, NULL, &err), 1);
    ck_assert_msg(strstr(err, "no CAMERA_POSE"), "%s", err);
    g_free(err);
    ck_assert(g_file_get_contents(est, &bytes, NULL, NULL));
    const char *a8[] = {log1, "-s", scn_path, "-f", frm_path, "--from", "500", "--apply", est, NULL};
    ck_assert_int_eq(run_tool(dir, "late", a8, NULL, NULL), 1);
    ck_assert(g_file_get_contents(est, &text, NULL, NULL));
    ck_assert_str_eq(text, bytes); /* not applied */
    g_free(text);

    /* usage errors: exit 2, the --apply file untouched */
    char *junk = write_ini(dir, "junk.lcmlog", "this is not an lcm log at all, just some text\n");
    char *noest = write_ini(dir, "noest.ini", "[controller]\nperiod = 0.25\n");
    const char *u1[] = {junk, "-s", scn_path, "-f", frm_path, NULL};
    const char *u2[] = {"--bogus", log1, NULL};
    const char *u3[] = {NULL};
    const char *u4[] = {log1, "-s", scn_path, "-f", frm_path, "--from", "5", "--to", "1", NULL};
    const char *u5[] = {log1, "-s", scn_path, "-f", frm_path, "--apply", noest, NULL};
    const char *u6[] = {log1, "-s", frm_path, "-f", frm_path, NULL};
    const char *u7[] = {"/nonexistent.lcmlog", "-s", scn_path, "-f", frm_path, NULL};
    const char *const *usage[] = {u1, u2, u3, u4, u5, u6, u7};
    for (size_t i = 0; i < G_N_ELEMENTS(usage); i++) {
        char tag[16];
        g_snprintf(tag, sizeof tag, "usage%zu", i);
        ck_assert_msg(run_tool(dir, tag, usage[i], NULL, NULL) == 2, "case %zu", i);
    }
    ck_assert(g_file_get_contents(noest, &text, NULL, NULL));
    ck_assert_str_eq(text, "[controller]\nperiod = 0.25\n");
    g_free(text);
    const char *h[] = {"--help", NULL};
    ck_assert_int_eq(run_tool(dir, "help", h, &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "--apply"));
    g_free(out);

    g_unlink(man);
    g_unlink(rscn);
    g_unlink(rfrm);
    g_unlink(rlog);
    g_rmdir(cfg);
    g_rmdir(run);
    char *paths[] = {man, rscn, rfrm, rlog, cfg, run,  junk, noest,    bare,    cut,
                     est, orig, sig,  tau,  csv, log1, log2, scn_path, frm_path};
    for (size_t i = 0; i < G_N_ELEMENTS(paths); i++)
        g_free(paths[i]);
    g_free(bytes);
    g_free(put);
    g_string_free(scn, TRUE);
    g_string_free(frm, TRUE);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("chainnoise");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, gauss_markov_parameters_recovered);
    tcase_add_test(tc, ar1_check_flags_a_second_order_error);
    tcase_add_test(tc, lag_pairs_within_runs_only);
    tcase_add_test(tc, pairs_are_the_error_put_in);
    tcase_add_test(tc, apply_keeps_every_other_line);
    suite_add_tcase(s, tc);
    TCase *te = tcase_create("process");
    tcase_set_timeout(te, 300);
    tcase_add_test(te, tool_on_synthetic_logs);
    suite_add_tcase(s, te);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
