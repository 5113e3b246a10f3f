/* Monte Carlo of the mass-property estimator on synthetic data
 * (estimator/est_synth.h, no bus): 200 seeded trials of the 60 s
 * identification manoeuvre with the paper's 1 mm camera and the gyro noise
 * of config/gyro.ini; every method on the same noisy runs. Asserts: the
 * best method (position-level) unbiased (|mean| < 0.3 sigma) with its
 * spread within 1.5x of the Cramer-Rao bound it reports; no method beating
 * the bound of its own data; the errors inside the Appendix A bound
 * (Eq. A8) in >= 95 % of the trials. Measures (printed, and asserted where
 * the physics says which way): the sensitivity to an error in v_t, to a
 * camera bias and a range-scale error, and what the manoeuvre buys.
 * Under the sanitizers a fifth of the trials, the statistics not asserted
 * (tests/testscale.h: t_draws, t_stats). */
#include "tests/test_estimator_common.h"

#include "common/hil_model.h"
#include "tests/testscale.h"

#define N_TRIALS 200
#define SIGMA_P 1e-3 /* m, the paper's camera */
#define SIGMA_W 3e-5 /* rad/s, config/gyro.ini arw at 100 Hz */
#define N_CL_TRIALS 40
#define N_HEAVY_TRIALS 20
/* m, the camera of the heavy-carrier runs, fed back in closed loop: a tenth
 * of the paper's 1 mm (the rig's chain is 0.01 mm); at 1 mm the loop's own
 * errors in variables (its rates answer the camera's noise) remain */
#define SIGMA_HEAVY 1e-4

typedef struct stats {
    double sum[4], sum2[4], sig[4];
    int inside_m0, inside_b0, n;
} stats_t;

static void add(stats_t *s, const est_estimate_t *e, const hil_robot_t *truth)
{
    double err[4] = {e->m0 - truth->m[0], e->b0_B.x - truth->b[0].x, e->b0_B.y - truth->b[0].y,
                     e->b0_B.z - truth->b[0].z};
    double sig[4] = {e->sigma_m0, e->sigma_b0_B[0], e->sigma_b0_B[1], e->sigma_b0_B[2]};
    for (int i = 0; i < 4; i++) {
        s->sum[i] += err[i];
        s->sum2[i] += err[i] * err[i];
        s->sig[i] += sig[i];
    }
    double eb = sqrt(err[1] * err[1] + err[2] * err[2] + err[3] * err[3]);
    s->inside_m0 += fabs(err[0]) <= e->bound_m0;
    s->inside_b0 += eb <= e->bound_b0;
    s->n++;
}

static double mean(const stats_t *s, int i) { return s->sum[i] / s->n; }
static double sdev(const stats_t *s, int i)
{
    double m = mean(s, i);
    return sqrt(fmax(s->sum2[i] / s->n - m * m, 0.0) * s->n / (s->n - 1));
}
static double msig(const stats_t *s, int i) { return s->sig[i] / s->n; }

START_TEST(monte_carlo_200_trials)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    stats_t st[EST_NMETHODS];
    memset(st, 0, sizeof st);
    est_estimate_t last[EST_NMETHODS];
    const int trials = t_draws(N_TRIALS);
    for (int trial = 0; trial < trials; trial++) {
        for (int m = 0; m < EST_NMETHODS; m++) {
            est_config_t cfg;
            t_est_config(&cfg, (est_method_t)m, SIGMA_P, SIGMA_W);
            /* same seed for every method: the same noisy run */
            t_run(&cfg, &rb, pts, n, 1000 + (uint64_t)trial, SIGMA_P, SIGMA_W, 0, &last[m]);
            ck_assert_int_eq(last[m].ever_updated, 1);
            add(&st[m], &last[m], &rb);
        }
    }
    const char *ax[4] = {"m0 [kg]", "b0x [mm]", "b0y [mm]", "b0z [mm]"};
    const double sc[4] = {1.0, 1e3, 1e3, 1e3};
    /* the bound of all the data: the whole-history position-level CRB */
    const stats_t *best = &st[EST_METHOD_INTEGRAL];
    printf("estimator MC: %d trials, 60 s manoeuvre, camera %.1f mm, gyro %.0e rad/s\n", trials, SIGMA_P * 1e3,
           SIGMA_W);
    printf("%-9s %-9s %10s %10s %10s %12s %10s %10s\n", "method", "param", "mean err", "spread", "CRB(all)",
           "own sigma", "spr/CRB", "spr/sigma");
    for (int m = 0; m < EST_NMETHODS; m++)
        for (int i = 0; i < 4; i++)
            printf("%-9s %-9s %10.3f %10.3f %10.3f %12.3f %10.2f %10.2f\n", est_method_name(m), ax[i],
                   mean(&st[m], i) * sc[i], sdev(&st[m], i) * sc[i], msig(best, i) * sc[i], msig(&st[m], i) * sc[i],
                   sdev(&st[m], i) / msig(best, i), sdev(&st[m], i) / msig(&st[m], i));
    for (int m = 0; m < EST_NMETHODS; m++)
        printf("%-9s Appendix A (k=3): m0 inside %d/%d, b0 inside %d/%d; last bound m0 %.0f kg, b0 %.0f mm\n",
               est_method_name(m), st[m].inside_m0, trials, st[m].inside_b0, trials, last[m].bound_m0,
               last[m].bound_b0 * 1e3);
    if (!t_stats()) { /* under the sanitizers: the trials ran, the statistics are the plain pass's */
        g_free(pts);
        return;
    }

    for (int i = 0; i < 4; i++) {
        /* the best method: unbiased, spread within 1.5x of the CRB it reports */
        ck_assert_msg(fabs(mean(best, i)) < 0.3 * msig(best, i), "%s: mean %g vs sigma %g", ax[i], mean(best, i),
                      msig(best, i));
        double ratio = sdev(best, i) / msig(best, i);
        ck_assert_msg(ratio < 1.5 && ratio > 0.75, "%s: spread/CRB %g", ax[i], ratio);
        /* every method's own sigma is its spread (the paper's too: its
         * bias-corrected sandwich), and no method's sigma is below the
         * bound of all the data, which no unbiased method can beat */
        for (int m = 0; m < EST_NMETHODS; m++) {
            double r = sdev(&st[m], i) / msig(&st[m], i);
            ck_assert_msg(r > 0.75 && r < 1.3, "%s %s: spread / own sigma %g", est_method_name(m), ax[i], r);
            ck_assert_msg(msig(&st[m], i) >= 0.99 * msig(best, i), "%s %s: sigma %g below the bound %g",
                          est_method_name(m), ax[i], msig(&st[m], i), msig(best, i));
        }
    }
    /* the position-level method is the best on m0 */
    ck_assert(sdev(best, 0) < sdev(&st[EST_METHOD_RLS], 0));
    ck_assert(sdev(best, 0) < sdev(&st[EST_METHOD_PAPER], 0));
    for (int m = 0; m < EST_NMETHODS; m++) {
        ck_assert_int_ge(st[m].inside_m0, (95 * trials + 99) / 100);
        ck_assert_int_ge(st[m].inside_b0, (95 * trials + 99) / 100);
    }
    g_free(pts);
}
END_TEST

/* The closed-loop manoeuvre (t_synth_closed_loop): the arm's motion
 * depends on the camera noise, as in a run of hil-controller. */
START_TEST(closed_loop_manoeuvre)
{
    hil_robot_t rb;
    t_robot(&rb);
    stats_t st[EST_NMETHODS];
    memset(st, 0, sizeof st);
    int n_in3[EST_NMETHODS] = {0};
    const int trials = t_draws(N_CL_TRIALS);
    for (int trial = 0; trial < trials; trial++) {
        est_synth_cfg_t c;
        t_synth_closed_loop(&c, 60.0, SIGMA_P, 5000 + (uint64_t)trial);
        int n;
        est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
        for (int m = 0; m < EST_NMETHODS; m++) {
            est_config_t cfg;
            t_est_config(&cfg, (est_method_t)m, SIGMA_P, SIGMA_W);
            est_estimate_t e;
            t_run(&cfg, &rb, pts, n, 7000 + (uint64_t)trial, 0.0, SIGMA_W, 0, &e); /* camera noise: in the run */
            ck_assert_int_eq(e.ever_updated, 1);
            add(&st[m], &e, &rb);
            n_in3[m] += fabs(e.m0 - rb.m[0]) <= 3.0 * e.sigma_m0;
        }
        g_free(pts);
    }
    printf("closed-loop manoeuvre: %d trials, 60 s, camera %.1f mm fed back (gain 0.3 1/s, 0.25 s commands)\n", trials,
           SIGMA_P * 1e3);
    for (int m = 0; m < EST_NMETHODS; m++)
        printf("%-9s m0 mean err %+7.2f kg, spread %6.2f, mean sigma %6.2f, |err| <= 3 sigma %d/%d; b0 spread/sigma "
               "%.2f %.2f %.2f\n",
               est_method_name(m), mean(&st[m], 0), sdev(&st[m], 0), msig(&st[m], 0), n_in3[m], trials,
               sdev(&st[m], 1) / msig(&st[m], 1), sdev(&st[m], 2) / msig(&st[m], 2), sdev(&st[m], 3) / msig(&st[m], 3));
    if (!t_stats()) /* under the sanitizers: the trials ran, the statistics are the plain pass's */
        return;
    /* RLS and the position-level method: the sigma each reports is its
     * spread, and their errors are inside 3 of it (RLS's five-point rows of
     * before, on 60 such runs at a 5 ms step: mean error -199 kg at a
     * reported 13 kg, none inside; the paper's method is still like that,
     * not asserted) */
    const est_method_t honest[2] = {EST_METHOD_RLS, EST_METHOD_INTEGRAL};
    for (int k = 0; k < 2; k++) {
        const stats_t *s = &st[honest[k]];
        const char *name = est_method_name(honest[k]);
        ck_assert_msg(n_in3[honest[k]] >= (95 * trials + 99) / 100, "%s: %d of %d inside 3 sigma", name,
                      n_in3[honest[k]], trials);
        ck_assert_msg(fabs(mean(s, 0)) < 0.5 * msig(s, 0), "%s: m0 mean error %g, sigma %g", name, mean(s, 0),
                      msig(s, 0));
        for (int i = 0; i < 4; i++) {
            double ratio = sdev(s, i) / msig(s, i);
            ck_assert_msg(ratio > 0.7 && ratio < 1.5, "%s: parameter %d spread / sigma %g", name, i, ratio);
        }
    }
    /* the data hold more than RLS takes from them, and RLS knows it */
    ck_assert(msig(&st[EST_METHOD_INTEGRAL], 0) < msig(&st[EST_METHOD_RLS], 0));
}
END_TEST

/* The paper's method on a heavy carrier (config/scenario/heavy_carrier.ini's:
 * 1700 kg with Table 1's inertia scaled to it, b0 0.2 m off in z, nominal
 * 1200 kg), closed loop as t_synth_closed_loop: over seeded runs its
 * sigma must cover its error, judged as hil-report does (m0's z in gamma,
 * est_m0_z; b0 error / sigma): RMS z at most 1.5 and at least 95 % of the
 * components within 3 sigma. With the paper's sandwich of the modelled
 * noises alone it was confidently wrong (as on heavy_carrier's recorded
 * identification runs, b0 y at 4.8 and 6.0 sigma). */
START_TEST(paper_sigma_covers_on_a_heavy_carrier)
{
    hil_robot_t rb, truth;
    t_robot(&rb);
    truth = rb;
    hil_robot_set_base_scaled(&truth, 1700.0, hil_v3(0.52, -0.03, 1.0));
    const int trials = t_draws(N_HEAVY_TRIALS);
    int n_z = 0, n_in3 = 0, n_informative = 0;
    double z2 = 0.0, z2_int = 0.0;
    for (int trial = 0; trial < trials; trial++) {
        est_synth_cfg_t c;
        t_synth_closed_loop(&c, 60.0, SIGMA_HEAVY, 9000 + (uint64_t)trial);
        int n;
        est_synth_pt_t *pts = t_make_run(&truth, &c, &n);
        const est_method_t ms[2] = {EST_METHOD_PAPER, EST_METHOD_INTEGRAL};
        for (int k = 0; k < 2; k++) {
            est_config_t cfg;
            t_est_config(&cfg, ms[k], SIGMA_HEAVY, SIGMA_W);
            est_t *est = est_create(&cfg, &rb, 1200.0, t_b0_nom());
            ck_assert_ptr_nonnull(est);
            hil_rand_t r;
            hil_rand_seed(&r, 11000 + (uint64_t)trial, 11);
            est_estimate_t e;
            for (int j = 0; j < n; j++) {
                hil_vec3_t nw =
                    hil_v3(SIGMA_W * hil_rand_normal(&r), SIGMA_W * hil_rand_normal(&r), SIGMA_W * hil_rand_normal(&r));
                est_sample_t s;
                est_synth_sample(&pts[j], hil_v3_zero(), nw, 0, &s); /* camera noise: in the run */
                ck_assert_int_eq(est_update(est, &s, &e), 0);
            }
            est_destroy(est);
            if (!e.ever_updated)
                continue; /* uninformative: the nominal kept, never confident */
            double z[4] = {isfinite(e.sigma_m0) ? est_m0_z(e.gamma, e.sigma_gamma, e.m0, truth.m[0]) : 0.0,
                           (e.b0_B.x - truth.b[0].x) / e.sigma_b0_B[0], (e.b0_B.y - truth.b[0].y) / e.sigma_b0_B[1],
                           (e.b0_B.z - truth.b[0].z) / e.sigma_b0_B[2]};
            for (int i = isfinite(e.sigma_m0) ? 0 : 1; i < 4; i++) {
                if (k == 0) {
                    z2 += z[i] * z[i];
                    n_in3 += fabs(z[i]) <= 3.0;
                    n_z++;
                } else {
                    z2_int += z[i] * z[i];
                }
            }
            if (k == 0)
                n_informative++;
            else
                ck_assert_msg(fabs(z[0]) <= 4.0, "integral: m0 z %g", z[0]);
        }
        g_free(pts);
    }
    double rms = n_z ? sqrt(z2 / n_z) : 0.0;
    printf("heavy carrier, closed loop, %d trials: paper informative in %d, RMS z %.2f, %d of %d components within "
           "3 sigma; integral RMS z %.2f\n",
           trials, n_informative, rms, n_in3, n_z, sqrt(z2_int / (4.0 * trials)));
    if (!t_stats())
        return;
    ck_assert_msg(rms <= 1.5, "paper: RMS z %.2f over %d components", rms, n_z);
    ck_assert_msg(n_in3 >= (95 * n_z + 99) / 100, "paper: %d of %d within 3 sigma", n_in3, n_z);
}
END_TEST

/* Noise-free runs with one systematic error each: how far each method moves. */
typedef enum { ERR_VT, ERR_BIAS_E, ERR_SCALE } err_kind_t;

static void run_with_error(const hil_robot_t *rb, const est_synth_pt_t *pts, int n, est_method_t m, err_kind_t kind,
                           double size, est_estimate_t *out)
{
    est_config_t cfg;
    t_est_config(&cfg, m, SIGMA_P, SIGMA_W);
    if (kind == ERR_VT)
        cfg.v_t_I = hil_v3_add(cfg.v_t_I, hil_v3(size, size, size)); /* v_t known wrong by size per axis */
    est_t *est = est_create(&cfg, rb, T_M0_NOM, t_b0_nom());
    for (int k = 0; k < n; k++) {
        est_sample_t s;
        est_synth_sample(&pts[k], hil_v3_zero(), hil_v3_zero(), 0, &s);
        if (kind == ERR_BIAS_E) { /* a constant bias along each axis of E (the camera turns with E) */
            hil_kin_t kin;
            ck_assert_int_eq(hil_kin_compute(rb, hil_quat_to_mat3(s.q_IB), hil_v3_zero(), s.theta, &kin), 0);
            s.dP_I = hil_v3_add(s.dP_I, hil_m3_mul_v(kin.R_IE, hil_v3(size, size, size)));
        } else if (kind == ERR_SCALE) {
            s.dP_I = hil_v3_scale(s.dP_I, 1.0 + size);
        }
        est_update(est, &s, out);
    }
    est_destroy(est);
}

START_TEST(sensitivity_to_systematic_errors)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    const struct {
        err_kind_t kind;
        double size;
        const char *what;
    } errs[] = {{ERR_VT, 1e-4, "v_t +0.1 mm/s per axis"},
                {ERR_BIAS_E, 2e-4, "camera bias 0.2 mm per axis of E"},
                {ERR_SCALE, 1e-3, "range scale +0.1 %"}};
    printf("sensitivity (noise-free 60 s manoeuvre; shift of the final estimate):\n");
    for (size_t k = 0; k < sizeof errs / sizeof errs[0]; k++) {
        for (int m = 0; m < EST_NMETHODS; m++) {
            est_estimate_t e0, e1, e2;
            run_with_error(&rb, pts, n, (est_method_t)m, errs[k].kind, 0.0, &e0);
            run_with_error(&rb, pts, n, (est_method_t)m, errs[k].kind, errs[k].size, &e1);
            run_with_error(&rb, pts, n, (est_method_t)m, errs[k].kind, 2.0 * errs[k].size, &e2);
            double d1 = e1.m0 - e0.m0, d2 = e2.m0 - e0.m0;
            hil_vec3_t db = hil_v3_sub(e1.b0_B, e0.b0_B);
            printf("  %-34s %-9s dm0 %+8.2f kg  db0 (%+6.2f %+6.2f %+6.2f) mm\n", errs[k].what, est_method_name(m), d1,
                   db.x * 1e3, db.y * 1e3, db.z * 1e3);
            /* the error does move the estimate, and (small errors) proportionally */
            ck_assert_double_gt(fabs(d1), 1e-3);
            if (m == EST_METHOD_INTEGRAL)
                ck_assert_msg(fabs(d2 - 2.0 * d1) < 0.1 * fabs(d1), "%s: %g vs %g", errs[k].what, d2, 2.0 * d1);
        }
    }
    g_free(pts);
}
END_TEST

/* What the manoeuvre buys: the Cramer-Rao sigma of the whole history for a
 * 60 s approach alone and for the 60 s manoeuvre followed by the same
 * approach, at 1 mm and (the bound scales with the noise) 0.3 mm. */
START_TEST(manoeuvre_buys_information)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_estimate_t e[2];
    const char *name[2] = {"approach 60 s", "manoeuvre 60 s + approach 60 s"};
    for (int w = 0; w < 2; w++) {
        est_synth_cfg_t c;
        if (w == 0) {
            t_synth_approach(&c, 60.0, 0);
        } else {
            t_synth_approach(&c, 120.0, 1);
            c.excite.duration_s = 60.0;
            c.approach_start_s = 60.0;
        }
        int n;
        est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
        ck_assert_double_lt(hil_v3_norm(pts[n - 1].dP_I), 0.02); /* the approach does arrive */
        est_config_t cfg;
        t_est_config(&cfg, EST_METHOD_INTEGRAL, SIGMA_P, SIGMA_W);
        t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, 0, &e[w]);
        printf("CRB %-32s 1 mm: m0 %6.1f kg, b0 (%5.1f %5.1f %5.1f) mm; 0.3 mm: m0 %5.1f kg, b0 (%4.1f %4.1f %4.1f) "
               "mm; carrier rotation %.3f rad\n",
               name[w], e[w].sigma_m0, e[w].sigma_b0_B[0] * 1e3, e[w].sigma_b0_B[1] * 1e3, e[w].sigma_b0_B[2] * 1e3,
               0.3 * e[w].sigma_m0, 0.3e3 * e[w].sigma_b0_B[0], 0.3e3 * e[w].sigma_b0_B[1], 0.3e3 * e[w].sigma_b0_B[2],
               e[w].carrier_rot_rad);
        g_free(pts);
    }
    ck_assert_double_lt(e[1].sigma_m0, 0.5 * e[0].sigma_m0);
    for (int i = 0; i < 3; i++)
        ck_assert_double_lt(e[1].sigma_b0_B[i], e[0].sigma_b0_B[i]);
    ck_assert_double_gt(e[1].carrier_rot_rad, e[0].carrier_rot_rad);
}
END_TEST

/* The attitude solution's white error (config/gyro.ini [attitude] sigma,
 * 5e-5 rad) moves every B-fixed vector of a position-level row, Delta P
 * included (R_IE = R_IB R_BE), by dphi x v: with a 10 um camera it is ten
 * times the camera's share of the row's error (|P_G - r_g| about 2 m). Over
 * seeded draws of both noises on the 60 s manoeuvre, the integral method
 * with sigma_attitude in its model is unbiased and its own sigma is its
 * spread (0.75-1.3 per component, mean < 0.5 sigma); the same data with
 * the camera-only model (sigma_attitude = 0) give a sigma less than half
 * the spread: the cross-check that the weighting is what covers it. */
START_TEST(attitude_noise_in_the_model)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    const double sc = 1e-5, sa = 5e-5;
    int trials = t_draws(100);
    stats_t st[2];
    memset(st, 0, sizeof st);
    for (int w = 0; w < 2; w++) {
        est_config_t cfg;
        t_est_config(&cfg, EST_METHOD_INTEGRAL, sc, SIGMA_W);
        cfg.sigma_attitude_rad = w == 0 ? sa : 0.0;
        ck_assert_int_eq(est_config_check(&cfg, NULL), 0);
        for (int k = 0; k < trials; k++) {
            est_t *est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
            ck_assert_ptr_nonnull(est);
            hil_rand_t r;
            hil_rand_seed(&r, 900 + (uint64_t)k, 3);
            est_estimate_t e;
            for (int i = 0; i < n; i++) {
                hil_vec3_t dphi = hil_v3(sa * hil_rand_normal(&r), sa * hil_rand_normal(&r), sa * hil_rand_normal(&r));
                hil_vec3_t np = hil_v3(sc * hil_rand_normal(&r), sc * hil_rand_normal(&r), sc * hil_rand_normal(&r));
                est_sample_t s;
                est_synth_sample(&pts[i], np, hil_v3_zero(), 0, &s);
                s.q_IB = hil_quat_normalize(hil_quat_mul(hil_quat_exp(dphi), s.q_IB));
                s.dP_I = hil_v3_add(s.dP_I, hil_v3_cross(dphi, s.dP_I));
                ck_assert_int_eq(est_update(est, &s, &e), 0);
            }
            ck_assert(e.ever_updated);
            add(&st[w], &e, &rb);
            est_destroy(est);
        }
    }
    for (int i = 0; i < 4; i++)
        printf("attitude noise, component %d: spread / own sigma %.3f with it in the model, %.3f without; "
               "mean error / sigma %+.3f\n",
               i, sdev(&st[0], i) / msig(&st[0], i), sdev(&st[1], i) / msig(&st[1], i),
               mean(&st[0], i) / msig(&st[0], i));
    if (t_stats())
        for (int i = 0; i < 4; i++) {
            double q = sdev(&st[0], i) / msig(&st[0], i);
            ck_assert_msg(q > 0.75 && q < 1.3, "component %d: spread / sigma %.3f with the attitude noise modelled", i,
                          q);
            ck_assert_double_lt(fabs(mean(&st[0], i)), 0.5 * msig(&st[0], i));
            ck_assert_msg(sdev(&st[1], i) > 2.0 * msig(&st[1], i), "component %d: the camera-only model covers it", i);
        }
    g_free(pts);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("estimator_mc");
    TCase *tc = tcase_create("mc");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, monte_carlo_200_trials);
    tcase_add_test(tc, closed_loop_manoeuvre);
    tcase_add_test(tc, paper_sigma_covers_on_a_heavy_carrier);
    tcase_add_test(tc, sensitivity_to_systematic_errors);
    tcase_add_test(tc, manoeuvre_buys_information);
    tcase_add_test(tc, attitude_noise_in_the_model);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
