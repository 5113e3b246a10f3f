/* Tests of the mass-property estimator (estimator/estimator.h) on
 * synthetic, noise-free data from the model library (estimator/est_synth.h,
 * no bus): exact recovery by each method from the nominal start, the
 * paper's A X = B (Eq. 55-57) against an independent build from
 * hil_model_v_hat / hil_model_omega_hat, sample forming (Eq. 28) against
 * direct geometry, skipped and refused samples, config and the
 * identification manoeuvre. The noisy Monte Carlo is in
 * tests/test_estimator_mc.c. */
#include "tests/test_estimator_common.h"

#include <unistd.h>

#include "common/hil_config.h"
#include "tests/testscale.h"
#include "common/hil_linalg.h"
#include "common/hil_model.h"

#define REL_TOL 1e-9

static double rel_err_gamma(const est_estimate_t *e, const hil_robot_t *truth)
{
    double g = hil_robot_gamma(truth);
    return fabs(e->gamma - g) / fabs(g);
}

static double rel_err_b0(const est_estimate_t *e, const hil_robot_t *truth)
{
    return hil_v3_norm(hil_v3_sub(e->b0_B, truth->b[0])) / hil_v3_norm(truth->b[0]);
}

/* ---- noise-free recovery ------------------------------------------------------- */

START_TEST(noise_free_recovery_each_method)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t cfg;
        t_est_config(&cfg, (est_method_t)m, 1e-3,
                     0.0); /* no gyro noise in the run: none configured (the paper's bias correction) */
        est_estimate_t e;
        /* the velocity-level methods get the exact v_e (Eq. 27), the
         * integral method only positions */
        t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, m != EST_METHOD_INTEGRAL, &e);
        ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
        ck_assert_int_eq(e.ever_updated, 1);
        ck_assert_msg(rel_err_gamma(&e, &rb) < REL_TOL, "%s: gamma rel err %g", est_method_name(m),
                      rel_err_gamma(&e, &rb));
        ck_assert_msg(rel_err_b0(&e, &rb) < REL_TOL, "%s: b0 rel err %g", est_method_name(m), rel_err_b0(&e, &rb));
        ck_assert_double_eq_tol(e.m0, 648.0, 648.0 * 1e-8);
        /* the paper's own sigma is 0 here: exact v_e given, no regressor noise configured */
        ck_assert(m == EST_METHOD_PAPER ? e.sigma_m0 >= 0.0 : e.sigma_m0 > 0.0);
        ck_assert(isfinite(e.sigma_m0) && e.crb_m0 > 0.0 && isfinite(e.crb_m0));
        ck_assert(e.carrier_rot_rad > 0.05);
    }
    g_free(pts);
}
END_TEST

/* Property: other true mass properties (+-30 % in m0, +-60 mm in b0), other
 * start configurations and target drifts: each method still recovers them
 * exactly from the same nominal start. */
START_TEST(noise_free_recovery_random_truths)
{
    hil_robot_t rb;
    t_robot(&rb);
    hil_rand_t r;
    hil_rand_seed(&r, 2024, 3);
    for (int trial = 0; trial < 8; trial++) {
        hil_robot_t truth = rb;
        double m0 = 648.0 * (0.7 + 0.6 * hil_rand_uniform(&r));
        hil_vec3_t b0 =
            hil_v3_add(rb.b[0], hil_v3(0.12 * (hil_rand_uniform(&r) - 0.5), 0.12 * (hil_rand_uniform(&r) - 0.5),
                                       0.12 * (hil_rand_uniform(&r) - 0.5)));
        hil_robot_set_base(&truth, m0, b0);
        est_synth_cfg_t c;
        t_synth_manoeuvre(&c, 60.0);
        for (int i = 0; i < 6; i++)
            c.theta0[i] += 0.3 * (hil_rand_uniform(&r) - 0.5);
        c.v_t_I = hil_v3(0.004 * (hil_rand_uniform(&r) - 0.5), 0.004 * (hil_rand_uniform(&r) - 0.5), 0.0);
        int n;
        est_synth_pt_t *pts = t_make_run(&truth, &c, &n);
        for (int m = 0; m < EST_NMETHODS; m++) {
            est_config_t cfg;
            t_est_config(&cfg, (est_method_t)m, 1e-3,
                         0.0); /* no gyro noise in the run: none configured (the paper's bias correction) */
            cfg.v_t_I = c.v_t_I;
            est_estimate_t e;
            t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, m != EST_METHOD_INTEGRAL, &e);
            ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
            ck_assert_msg(rel_err_gamma(&e, &truth) < REL_TOL && rel_err_b0(&e, &truth) < REL_TOL,
                          "trial %d %s (m0 %.1f): gamma %g b0 %g", trial, est_method_name(m), m0,
                          rel_err_gamma(&e, &truth), rel_err_b0(&e, &truth));
        }
        g_free(pts);
    }
}
END_TEST

/* Property: from camera positions alone (no v_e given), on runs whose
 * joint rates step every 0.25 s as hil-controller commands them (the
 * closed-loop manoeuvre of est_synth.h, noise-free), RLS and the
 * position-level method recover random true mass properties exactly: RLS's
 * rows are differences of both sides of the same identity, so the steps
 * leave no difference error. The five-point derivative the rows used
 * before is checked to miss here, so the runs do have that error to avoid. */
START_TEST(rls_exact_from_positions_with_rate_steps)
{
    hil_robot_t rb;
    t_robot(&rb);
    hil_rand_t r;
    hil_rand_seed(&r, 77, 5);
    for (int trial = 0; trial < 4; trial++) {
        hil_robot_t truth = rb;
        double m0 = 648.0 * (0.7 + 0.6 * hil_rand_uniform(&r));
        hil_vec3_t b0 =
            hil_v3_add(rb.b[0], hil_v3(0.12 * (hil_rand_uniform(&r) - 0.5), 0.12 * (hil_rand_uniform(&r) - 0.5),
                                       0.12 * (hil_rand_uniform(&r) - 0.5)));
        hil_robot_set_base(&truth, m0, b0);
        est_synth_cfg_t c;
        t_synth_closed_loop(&c, 40.0, 0.0, 0);
        for (int i = 0; i < 6; i++)
            c.theta0[i] += 0.3 * (hil_rand_uniform(&r) - 0.5);
        int n;
        est_synth_pt_t *pts = t_make_run(&truth, &c, &n);
        /* the rates do step: somewhere a joint rate changes between two samples by more than 1e-3 rad/s
         * while the five-point velocity then misses Eq. 27's v_e by more than 0.1 mm/s */
        double max_step = 0.0, max_v_err = 0.0;
        for (int k = 2; k + 2 < n; k++) {
            for (int i = 0; i < 6; i++)
                max_step = fmax(max_step, fabs(pts[k + 1].theta_dot[i] - pts[k].theta_dot[i]));
            hil_vec3_t d = hil_v3_sub(pts[k - 2].dP_I, pts[k + 2].dP_I);
            d = hil_v3_axpy(d, 8.0, hil_v3_sub(pts[k + 1].dP_I, pts[k - 1].dP_I));
            hil_vec3_t v5 = hil_v3_add(hil_v3_scale(d, -1.0 / (12.0 * c.dt_cam_s)), c.v_t_I);
            max_v_err = fmax(max_v_err, hil_v3_norm(hil_v3_sub(v5, pts[k].v_e_I)));
        }
        ck_assert_double_gt(max_step, 1e-3);
        ck_assert_double_gt(max_v_err, 1e-4);
        const est_method_t ms[2] = {EST_METHOD_RLS, EST_METHOD_INTEGRAL};
        for (int k = 0; k < 2; k++) {
            est_config_t cfg;
            t_est_config(&cfg, ms[k], 1e-3, 3e-5);
            est_estimate_t e;
            t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, 0, &e);
            ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
            ck_assert_msg(rel_err_gamma(&e, &truth) < 1e-7 && rel_err_b0(&e, &truth) < 1e-7,
                          "trial %d %s (m0 %.1f): gamma %g b0 %g", trial, est_method_name(ms[k]), m0,
                          rel_err_gamma(&e, &truth), rel_err_b0(&e, &truth));
            ck_assert(e.sigma_m0 > 0.0 && isfinite(e.sigma_m0));
        }
        g_free(pts);
    }
}
END_TEST

/* The paper's first update (one Gauss-Newton step from the nominal values,
 * Eq. 58) against A and B of Eq. 55-56 built here from the model library's
 * own v_hat (Eq. 43) and omega_hat (Eq. 46) and solved by LU. */
START_TEST(paper_first_update_matches_eq55_57)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 10.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    est_config_t cfg;
    t_est_config(&cfg, EST_METHOD_PAPER, 1e-3,
                 0.0); /* no gyro noise in the run: none configured (the paper's bias correction) */
    est_t *est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
    ck_assert_ptr_nonnull(est);
    double Mm = hil_robot_arm_mass(&rb);
    double g_nom = -1.0 / (T_M0_NOM + Mm);
    hil_vec3_t b0n = t_b0_nom();
    double A[16] = {0}, B[4] = {0};
    hil_robot_t nom = rb;
    hil_robot_set_base(&nom, T_M0_NOM, b0n);
    int k;
    est_estimate_t e;
    for (k = 0; k < n; k++) {
        est_sample_t s;
        est_synth_sample(&pts[k], hil_v3_zero(), hil_v3_zero(), 1, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&nom, hil_quat_to_mat3(s.q_IB), hil_v3_zero(), s.theta, &kin), 0);
        hil_vec3_t b0_I = kin.b[0];
        hil_vec3_t vh = hil_model_v_hat(&kin, b0_I, s.theta_dot, s.omega0_I);          /* Eq. 43 */
        hil_vec3_t wh = hil_model_omega_hat(&kin, g_nom, s.omega0_I);                  /* Eq. 46 */
        hil_vec3_t f = hil_model_v_e_eq27(&kin, g_nom, b0_I, s.theta_dot, s.omega0_I); /* Eq. 27 */
        hil_mat3_t W = hil_m3_mul(hil_m3_skew(wh), hil_quat_to_mat3(s.q_IB));          /* d/d b0_B */
        double Phi[3][4];
        for (int r = 0; r < 3; r++) {
            Phi[r][0] = hil_v3_get(vh, r);
            for (int j = 0; j < 3; j++)
                Phi[r][1 + j] = W.m[r][j];
        }
        double y[3] = {s.v_e_I.x - f.x, s.v_e_I.y - f.y, s.v_e_I.z - f.z};
        for (int a = 0; a < 4; a++) {
            for (int b = 0; b < 4; b++)
                for (int r = 0; r < 3; r++)
                    A[a * 4 + b] += Phi[r][a] * Phi[r][b];
            for (int r = 0; r < 3; r++)
                B[a] += Phi[r][a] * y[r];
        }
        ck_assert_int_eq(est_update(est, &s, &e), 0);
        if (e.status != EST_STATUS_ILL_CONDITIONED)
            break;
    }
    ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
    ck_assert_int_eq(e.n_samples, cfg.min_samples);
    double X[4];
    ck_assert_int_eq(hil_la_solve(4, A, B, X), 0); /* Eq. 57 */
    ck_assert_double_eq_tol(e.gamma, g_nom + X[0], 1e-12 * fabs(g_nom));
    ck_assert_double_eq_tol(e.b0_B.x, b0n.x + X[1], 1e-10);
    ck_assert_double_eq_tol(e.b0_B.y, b0n.y + X[2], 1e-10);
    ck_assert_double_eq_tol(e.b0_B.z, b0n.z + X[3], 1e-10);
    /* one step from the nominal values already moves towards the truth */
    ck_assert(fabs(e.m0 - 648.0) < fabs(T_M0_NOM - 648.0));
    est_destroy(est);
    g_free(pts);
}
END_TEST

/* ---- sample forming (Eq. 28) ------------------------------------------------------ */

static hil_quat_t rand_quat(hil_rand_t *r)
{
    hil_quat_t q = hil_quat(hil_rand_normal(r), hil_rand_normal(r), hil_rand_normal(r), hil_rand_normal(r));
    return hil_quat_normalize(q);
}

/* A camera measurement made from the true geometry (E and G placed in I,
 * T_CM = T_IC^-1 T_IM) turns back into Delta P = P_G - P_e and a Delta Phi
 * that rotates E onto G, for random configurations and mounting frames. */
START_TEST(relative_pose_matches_geometry)
{
    hil_robot_t rb;
    t_robot(&rb);
    hil_rand_t r;
    hil_rand_seed(&r, 77, 1);
    for (int trial = 0; trial < 300; trial++) {
        double theta[6], theta_dot[6];
        for (int i = 0; i < 6; i++) {
            theta[i] = 3.0 * (2.0 * hil_rand_uniform(&r) - 1.0);
            theta_dot[i] = 0.08 * (2.0 * hil_rand_uniform(&r) - 1.0);
        }
        hil_quat_t q_IB = rand_quat(&r);
        est_frames_t fr = {
            .T_EC = hil_xform(hil_quat_to_mat3(rand_quat(&r)),
                              hil_v3(hil_rand_normal(&r) * 0.2, hil_rand_normal(&r) * 0.2, 0.1)),
            .T_GM = hil_xform(hil_quat_to_mat3(rand_quat(&r)), hil_v3(0.05 * hil_rand_normal(&r), 0.0, 0.02)),
        };
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&rb, hil_quat_to_mat3(q_IB), hil_v3(1, 2, 3), theta, &kin), 0);
        hil_xform_t T_IE = hil_xform(kin.R_IE, kin.P_e);
        hil_vec3_t P_G = hil_v3_add(kin.P_e, hil_v3(hil_rand_normal(&r), hil_rand_normal(&r), hil_rand_normal(&r)));
        hil_quat_t q_IG = rand_quat(&r);
        hil_xform_t T_IG = hil_xform(hil_quat_to_mat3(q_IG), P_G);
        hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(hil_xform_mul(T_IE, fr.T_EC)), hil_xform_mul(T_IG, fr.T_GM));
        hil_vec3_t dP, dPhi;
        ck_assert_int_eq(est_relative_pose(&rb, &fr, theta, q_IB, T_CM.p, hil_mat3_to_quat(T_CM.R), &dP, &dPhi), 0);
        hil_vec3_t want = hil_v3_sub(P_G, kin.P_e);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(dP, want)), 1e-12);
        /* exp(Delta Phi in I) R_IE = R_IG */
        hil_quat_t q_IE = hil_mat3_to_quat(kin.R_IE);
        hil_quat_t q = hil_quat_mul(hil_quat_exp(dPhi), q_IE);
        ck_assert_double_le(hil_quat_angle_between(q, q_IG), 1e-9);

        hil_vec3_t w_B = hil_v3(1e-3 * hil_rand_normal(&r), 1e-3 * hil_rand_normal(&r), 1e-3 * hil_rand_normal(&r));
        est_sample_t s;
        ck_assert_int_eq(est_sample_from_measurements(&rb, &fr, 1.5, theta, theta_dot, q_IB, w_B, T_CM.p,
                                                      hil_mat3_to_quat(T_CM.R), &s),
                         0);
        ck_assert_int_eq(s.valid, 1);
        ck_assert_int_eq(s.has_v_e, 0);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(s.dP_I, want)), 1e-12);
        hil_vec3_t w_I = hil_m3_mul_v(hil_quat_to_mat3(q_IB), w_B);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(s.omega0_I, w_I)), 1e-15);
    }
    /* non-finite camera input: refused, sample marked invalid */
    est_frames_t fr = {.T_EC = hil_xform_identity(), .T_GM = hil_xform_identity()};
    double th[6] = {0}, thd[6] = {0};
    est_sample_t s;
    ck_assert_int_eq(est_sample_from_measurements(&rb, &fr, 0.0, th, thd, hil_quat(1, 0, 0, 0), hil_v3_zero(),
                                                  hil_v3(NAN, 0, 0), hil_quat(1, 0, 0, 0), &s),
                     EST_EINVAL);
    ck_assert_int_eq(s.valid, 0);
}
END_TEST

/* config/frames.ini loads and gives the hand-eye and mockup transforms. */
START_TEST(frames_ini_loads)
{
    char *p = t_repo_path("config/frames.ini");
    GError *err = NULL;
    est_frames_t fr;
    ck_assert_msg(est_frames_load(p, &fr, &err) == 0, "%s", err ? err->message : "?");
    /* q_EC: z_C = -x_E */
    hil_vec3_t zC_E = hil_m3_col(fr.T_EC.R, 2);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(zC_E, hil_v3(-1, 0, 0))), 1e-9);
    g_free(p);
}
END_TEST

/* ---- bad samples, refusals ----------------------------------------------------------- */

/* Bad samples between good ones are skipped with their reason, counted, do
 * not change the estimate, and do not stop exact recovery. */
START_TEST(bad_samples_skipped_and_counted)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t cfg;
        t_est_config(&cfg, (est_method_t)m, 1e-3,
                     0.0); /* no gyro noise in the run: none configured (the paper's bias correction) */
        est_t *est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
        est_estimate_t e, before;
        unsigned long expect[EST_SKIP_COUNT] = {0};
        for (int k = 0; k < n; k++) {
            est_sample_t s;
            est_synth_sample(&pts[k], hil_v3_zero(), hil_v3_zero(), m != EST_METHOD_INTEGRAL, &s);
            ck_assert_int_eq(est_update(est, &s, &e), 0);
            ck_assert_int_ne(e.status, EST_STATUS_SKIPPED);
            if (k % 17 != 5)
                continue;
            est_current(est, &before);
            est_sample_t bad = s;
            int why = 1 + (k / 17) % 5;
            switch (why) {
            case EST_SKIP_INVALID: bad.valid = 0; break;
            case EST_SKIP_NONFINITE: bad.theta[2] = NAN; break;
            case EST_SKIP_QUAT: bad.q_IB = hil_quat(2, 0, 0, 0); break;
            case EST_SKIP_TIME: break; /* the same time again */
            case EST_SKIP_RANGE:
                bad.t += 0.01;
                bad.dP_I = hil_v3(10, 0, 0);
                break;
            }
            ck_assert_int_eq(est_update(est, &bad, &e), 0);
            ck_assert_int_eq(e.status, EST_STATUS_SKIPPED);
            ck_assert_int_eq(e.skip_reason, why);
            ck_assert(e.m0 == before.m0 && e.b0_B.x == before.b0_B.x);
            expect[why]++;
        }
        for (int w = 1; w < EST_SKIP_COUNT; w++)
            ck_assert_uint_eq(est_skip_count(est, (est_skip_t)w), expect[w]);
        ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
        ck_assert_msg(rel_err_gamma(&e, &rb) < REL_TOL && rel_err_b0(&e, &rb) < REL_TOL, "%s", est_method_name(m));
        est_reset(est);
        ck_assert_uint_eq(est_skip_count(est, EST_SKIP_RANGE), 0);
        est_current(est, &e);
        ck_assert_int_eq(e.status, EST_STATUS_NOMINAL);
        ck_assert_double_eq_tol(e.m0, T_M0_NOM, 1e-9);
        est_destroy(est);
    }
    g_free(pts);
}
END_TEST

/* v_t unknown ([integral] estimate_v_t): from a configured v_t wrong by
 * several mm/s the method recovers v_t and the mass properties exactly
 * (noise-free), where the known-v_t method is biased; and not knowing v_t
 * can only cost information: its Cramer-Rao bound of m0 and b0 is never
 * below the known-v_t one, over seeded wrong v_t and truths. */
START_TEST(v_t_estimated_when_unknown)
{
    hil_robot_t rb;
    t_robot(&rb);
    hil_rand_t r;
    hil_rand_seed(&r, 23, 5);
    for (int trial = 0; trial < 4; trial++) {
        hil_robot_t truth = rb;
        hil_robot_set_base(&truth, 648.0 * (0.5 + hil_rand_uniform(&r)),
                           hil_v3_add(rb.b[0], hil_v3(0.05 * hil_rand_normal(&r), 0.05 * hil_rand_normal(&r),
                                                      0.05 * hil_rand_normal(&r))));
        est_synth_cfg_t c;
        t_synth_manoeuvre(&c, 60.0);
        int n;
        est_synth_pt_t *pts = t_make_run(&truth, &c, &n);
        hil_vec3_t wrong = hil_v3_add(
            c.v_t_I, hil_v3(0.004 * hil_rand_normal(&r), 0.004 * hil_rand_normal(&r), 0.004 * hil_rand_normal(&r)));
        est_config_t known, unknown;
        t_est_config(&known, EST_METHOD_INTEGRAL, 1e-3, 0.0);
        known.v_t_I = wrong;
        unknown = known;
        unknown.estimate_v_t = 1;
        est_estimate_t ek, eu, ec;
        t_run(&unknown, &rb, pts, n, 1, 0.0, 0.0, 0, &eu);
        t_run(&known, &rb, pts, n, 1, 0.0, 0.0, 0, &ek);
        ck_assert_int_eq(eu.status, EST_STATUS_UPDATED);
        ck_assert_msg(fabs(eu.m0 - truth.m[0]) < 1e-6 * truth.m[0], "m0 %g vs %g", eu.m0, truth.m[0]);
        ck_assert(hil_v3_norm(hil_v3_sub(eu.b0_B, truth.b[0])) < 1e-7);
        ck_assert_msg(hil_v3_norm(hil_v3_sub(eu.v_t_I, c.v_t_I)) < 1e-9, "v_t off by %g",
                      hil_v3_norm(hil_v3_sub(eu.v_t_I, c.v_t_I)));
        for (int i = 0; i < 3; i++)
            ck_assert(eu.sigma_v_t_I[i] > 0.0 && ek.sigma_v_t_I[i] < 0.0);
        /* the known-v_t method believes the wrong drift */
        ck_assert(fabs(ek.m0 - truth.m[0]) > 100.0 * fabs(eu.m0 - truth.m[0]));
        ck_assert(hil_v3_norm(hil_v3_sub(ek.v_t_I, wrong)) == 0.0);
        /* information: the bound with v_t known, on the same data */
        est_config_t right = known;
        right.v_t_I = c.v_t_I;
        t_run(&right, &rb, pts, n, 1, 0.0, 0.0, 0, &ec);
        ck_assert(eu.crb_m0 >= ec.crb_m0 * (1.0 - 1e-9));
        for (int i = 0; i < 3; i++)
            ck_assert(eu.crb_b0_B[i] >= ec.crb_b0_B[i] * (1.0 - 1e-9));
        if (trial == 0)
            printf("v_t unknown, 60 s manoeuvre, 1 mm: CRB m0 %.2f kg (known %.2f), b0 %.2f %.2f %.2f mm (known %.2f "
                   "%.2f %.2f), v_t %.3f %.3f %.3f mm/s\n",
                   eu.crb_m0, ec.crb_m0, eu.crb_b0_B[0] * 1e3, eu.crb_b0_B[1] * 1e3, eu.crb_b0_B[2] * 1e3,
                   ec.crb_b0_B[0] * 1e3, ec.crb_b0_B[1] * 1e3, ec.crb_b0_B[2] * 1e3, eu.sigma_v_t_I[0] * 1e3,
                   eu.sigma_v_t_I[1] * 1e3, eu.sigma_v_t_I[2] * 1e3);
        g_free(pts);
    }
}
END_TEST

/* A refused candidate never freezes a method: one wild camera sample in
 * the middle of a noise-free run (Delta P 0.25 m off, inside the range
 * check) may make solves impossible (refused, counted) while it is in the
 * data; the methods then recover: the paper's once its window has passed
 * it, the others at once (they never held a bad linearisation point). */
START_TEST(one_wild_sample_then_recovery)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 120.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t cfg;
        t_est_config(&cfg, (est_method_t)m, 1e-3, 0.0);
        est_t *est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
        est_estimate_t e;
        int wild = n / 3;
        for (int k = 0; k < n; k++) {
            est_sample_t s;
            est_synth_sample(&pts[k], k == wild ? hil_v3(0.25, -0.15, 0.1) : hil_v3_zero(), hil_v3_zero(), 0, &s);
            ck_assert_int_eq(est_update(est, &s, &e), 0);
            ck_assert(e.m0 > 0.0 && hil_robot_b0_in_envelope(&rb, e.b0_B));
        }
        printf("wild sample: %-8s final m0 %.3f kg, b0 %.2f %.2f %.2f mm, status %s, refused %d, outliers %lu\n",
               est_method_name(m), e.m0, e.b0_B.x * 1e3, e.b0_B.y * 1e3, e.b0_B.z * 1e3, est_status_name(e.status),
               e.n_refused, est_skip_count(est, EST_SKIP_OUTLIER));
        ck_assert_int_eq(e.status, EST_STATUS_UPDATED);
        est_estimate_t clean;
        t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, 0, &clean);
        if (m == EST_METHOD_PAPER) {
            /* the window has passed the wild sample: back where the clean run is */
            ck_assert_msg(fabs(e.m0 - clean.m0) < 1.0, "paper: %g vs clean %g", e.m0, clean.m0);
            ck_assert(hil_v3_norm(hil_v3_sub(e.b0_B, clean.b0_B)) < 1e-3);
        } else {
            /* the history methods' innovation gate kept it out of the sums */
            ck_assert_uint_ge(est_skip_count(est, EST_SKIP_OUTLIER), 1);
            ck_assert_msg(fabs(e.m0 - 648.0) < 648.0 * 1e-6, "%s: m0 %g", est_method_name(m), e.m0);
            ck_assert(hil_v3_norm(hil_v3_sub(e.b0_B, rb.b[0])) < 1e-6);
        }
        est_destroy(est);
        /* a lasting change (the same offset from the wild sample on) is
         * not a spike: no sample is dropped for it */
        est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
        for (int k = 0; k < n; k++) {
            est_sample_t s;
            est_synth_sample(&pts[k], k >= wild ? hil_v3(0.05, -0.03, 0.02) : hil_v3_zero(), hil_v3_zero(), 0, &s);
            ck_assert_int_eq(est_update(est, &s, &e), 0);
        }
        ck_assert_uint_eq(est_skip_count(est, EST_SKIP_OUTLIER), 0);
        est_destroy(est);
    }
    g_free(pts);
}
END_TEST

/* No arm motion: no information, every solve refused, the nominal values
 * kept; a cond_max that good data exceeds refuses too; a plausible range
 * that excludes the truth refuses as implausible. */
START_TEST(refusals_keep_the_estimate)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t still;
    t_synth_base(&still, 20.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &still, &n);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t cfg;
        t_est_config(&cfg, (est_method_t)m, 1e-3, 3e-5);
        est_estimate_t e;
        t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, 0, &e);
        ck_assert_int_eq(e.status, EST_STATUS_ILL_CONDITIONED);
        ck_assert_int_eq(e.ever_updated, 0);
        ck_assert(e.m0 == -1.0 / (-1.0 / (T_M0_NOM + hil_robot_arm_mass(&rb))) - hil_robot_arm_mass(&rb));
        ck_assert(e.b0_B.x == 0.5 && e.b0_B.y == 0.0 && e.b0_B.z == 0.8);
    }
    g_free(pts);

    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 30.0);
    pts = t_make_run(&rb, &c, &n);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t cfg;
        t_est_config(&cfg, (est_method_t)m, 1e-3, 3e-5);
        cfg.cond_max = 1.5;
        est_estimate_t e;
        t_run(&cfg, &rb, pts, n, 1, 0.0, 0.0, m != EST_METHOD_INTEGRAL, &e);
        ck_assert_int_eq(e.status, EST_STATUS_ILL_CONDITIONED);
        ck_assert(e.cond_A > 1.5 && isfinite(e.cond_A));
        ck_assert_int_eq(e.ever_updated, 0);
        ck_assert_double_eq_tol(e.m0, T_M0_NOM, 1e-9);

        /* a carrier whose envelope excludes the true b0 (0.539 m along x):
         * no estimate outside it is ever published */
        hil_robot_t small = rb;
        small.size_B.x = 0.52;
        t_est_config(&cfg, (est_method_t)m, 1e-3, 3e-5);
        t_run(&cfg, &small, pts, n, 1, 0.0, 0.0, m != EST_METHOD_INTEGRAL, &e);
        ck_assert(fabs(e.b0_B.x) <= 0.52);
        if (m != EST_METHOD_PAPER) { /* the paper's damped step stays inside instead */
            ck_assert_int_eq(e.status, EST_STATUS_IMPLAUSIBLE);
            ck_assert_int_gt(e.n_refused, 0);
        }
    }
    g_free(pts);
}
END_TEST

/* update_period_s: at 4 Hz with a 1 s period, three samples of four are held. */
START_TEST(update_period_holds)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 20.0);
    int n;
    est_synth_pt_t *pts = t_make_run(&rb, &c, &n);
    est_config_t cfg;
    t_est_config(&cfg, EST_METHOD_INTEGRAL, 1e-3, 3e-5);
    cfg.update_period_s = 1.0;
    est_t *est = est_create(&cfg, &rb, T_M0_NOM, t_b0_nom());
    int held = 0, solved = 0;
    for (int k = 0; k < n; k++) {
        est_sample_t s;
        est_estimate_t e;
        est_synth_sample(&pts[k], hil_v3_zero(), hil_v3_zero(), 0, &s);
        est_update(est, &s, &e);
        if (e.status == EST_STATUS_HELD)
            held++;
        else
            solved++;
        ck_assert_double_eq_tol(e.t, s.t, 1e-12);
    }
    ck_assert_int_eq(solved, (n + 3) / 4);
    ck_assert_int_eq(held, n - solved);
    est_destroy(est);
    g_free(pts);
}
END_TEST

/* ---- config ------------------------------------------------------------------------ */

START_TEST(estimator_ini_loads_every_method)
{
    char *p = t_repo_path("config/estimator.ini");
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(p, &err);
    ck_assert_msg(cfg != NULL, "%s", err ? err->message : "?");
    est_method_t in_use;
    ck_assert_int_eq(est_config_method_in_use(cfg, &in_use, &err), 0);
    ck_assert_int_eq(in_use, EST_METHOD_INTEGRAL);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t c;
        ck_assert_msg(est_config_load(cfg, (est_method_t)m, &c, &err) == 0, "%s", err ? err->message : "?");
        ck_assert_int_eq(c.method, m);
        ck_assert_int_eq(est_config_check(&c, NULL), 0);
        ck_assert_double_eq_tol(c.sigma_camera_m, 1e-3, 1e-15);
    }
    est_excite_t ex;
    ck_assert_int_eq(est_excite_load(cfg, "excitation", &ex, &err), 0);
    ck_assert_int_eq(ex.enabled, 0);
    double gap = 0.0;
    ck_assert_int_eq(est_asm_config_load(cfg, &gap, &err), 0);
    ck_assert_double_gt(gap, 0.0);
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

static char *write_tmp(const char *text)
{
    char *path = NULL;
    int fd = g_file_open_tmp("hil-est-XXXXXX.ini", &path, NULL);
    ck_assert_int_ge(fd, 0);
    ck_assert(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
    close(fd);
    return path;
}

START_TEST(bad_config_one_line_errors)
{
    char *p = t_repo_path("config/estimator.ini");
    gchar *text = NULL;
    ck_assert(g_file_get_contents(p, &text, NULL, NULL));
    struct {
        const char *from, *to, *group, *key, *from2, *to2; /* from2 -> to2: a second replacement, or NULL */
    } cases[] = {
        {"method = integral", "method = kalman", "[estimator] method", "paper, rls or integral", NULL, NULL},
        {"forgetting = 0.999", "forgetting = 1.5", "[rls] forgetting", NULL, NULL, NULL},
        {"window_s = 30", "window_s = 0", "[paper] window_s", NULL, NULL, NULL},
        {"sigma_attitude = 0\n", "sigma_attitude = -1e-5\n", "[estimator] sigma_attitude", NULL, NULL, NULL},
        {"sigma_attitude = 0\n", "sigma_attitude = 5e-5\n", "[estimator] sigma_attitude", "tau_camera",
         "tau_camera = 0\n", "tau_camera = 0.3\n"},
        {"amp_frac = -1; 1; 1; 0; 0; 0", "amp_frac = -1; 1; 2; 0; 0; 0", "[excitation] amp_frac", NULL, NULL, NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ck_assert_ptr_nonnull(strstr(text, cases[i].from));
        GString *g = g_string_new(text);
        g_string_replace(g, cases[i].from, cases[i].to, 1);
        if (cases[i].from2) {
            ck_assert_ptr_nonnull(strstr(text, cases[i].from2));
            g_string_replace(g, cases[i].from2, cases[i].to2, 1);
        }
        char *tmp = write_tmp(g->str);
        GError *err = NULL;
        hil_config_t *cfg = hil_config_load(tmp, &err);
        ck_assert_ptr_nonnull(cfg);
        int rc = 0;
        est_method_t in_use;
        rc |= est_config_method_in_use(cfg, &in_use, &err) != 0;
        for (int m = 0; m < EST_NMETHODS && !rc; m++) {
            est_config_t c;
            rc |= est_config_load(cfg, (est_method_t)m, &c, &err) != 0;
        }
        est_excite_t ex;
        if (!rc)
            rc |= est_excite_load(cfg, "excitation", &ex, &err) != 0;
        ck_assert_msg(rc, "case %zu accepted", i);
        ck_assert_ptr_nonnull(err);
        ck_assert_msg(strstr(err->message, cases[i].group) != NULL, "%s", err->message);
        ck_assert_msg(strncmp(err->message, tmp, strlen(tmp)) == 0 && err->message[strlen(tmp)] == ':', "%s",
                      err->message);
        ck_assert_ptr_null(strchr(err->message, '\n'));
        if (cases[i].key)
            ck_assert_ptr_nonnull(strstr(err->message, cases[i].key));
        g_error_free(err);
        hil_config_destroy(cfg);
        unlink(tmp);
        g_free(tmp);
        g_string_free(g, TRUE);
    }
    /* an unknown key is an error of hil_config_finish */
    GString *g = g_string_new(text);
    g_string_replace(g, "[rls]\n", "[rls]\nforgeting = 0.99\n", 1);
    char *tmp = write_tmp(g->str);
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(tmp, &err);
    est_method_t in_use;
    ck_assert_int_eq(est_config_method_in_use(cfg, &in_use, &err), 0);
    for (int m = 0; m < EST_NMETHODS; m++) {
        est_config_t c;
        ck_assert_int_eq(est_config_load(cfg, (est_method_t)m, &c, &err), 0);
    }
    est_excite_t ex;
    ck_assert_int_eq(est_excite_load(cfg, "excitation", &ex, &err), 0);
    double gap;
    ck_assert_int_eq(est_asm_config_load(cfg, &gap, &err), 0);
    ck_assert_int_ne(hil_config_finish(cfg, &err), 0);
    ck_assert_ptr_nonnull(strstr(err->message, "forgeting"));
    g_error_free(err);
    hil_config_destroy(cfg);
    unlink(tmp);
    g_free(tmp);
    g_string_free(g, TRUE);
    g_free(text);
    g_free(p);
}
END_TEST

/* ---- identification manoeuvre ---------------------------------------------------------- */

START_TEST(excitation_within_limits_and_returns)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, 60.0);
    est_excite_t ex = c.excite;
    ex.t_start_s = 5.0;
    double angle[6] = {0}, peak[6] = {0}, dt = 1e-3, rates[6];
    for (double t = 0.0; t < 70.0; t += dt) {
        int on = est_excite_rates(&ex, &rb, t, rates);
        ck_assert_int_eq(on, t >= 5.0 && t <= 65.0);
        for (int i = 0; i < 6; i++) {
            ck_assert_double_le(fabs(rates[i]), rb.theta_dot_max[i] * (1.0 + 1e-12));
            if (!on)
                ck_assert(rates[i] == 0.0);
            angle[i] += rates[i] * dt;
            peak[i] = fmax(peak[i], fabs(angle[i]));
        }
    }
    for (int i = 0; i < 6; i++)
        ck_assert_double_le(fabs(angle[i]), 1e-3 * (peak[i] + 1e-9) + 1e-6);   /* back where it started */
    ck_assert_double_gt(peak[0], 1.5);                                         /* joint 1 sweeps more than 1.5 rad */
    ck_assert(est_excite_rates(&ex, &rb, 10.0, rates) == 1 && rates[0] < 0.0); /* away from its +limit first */
    ex.enabled = 0;
    ck_assert_int_eq(est_excite_rates(&ex, &rb, 10.0, rates), 0);
    for (int i = 0; i < 6; i++)
        ck_assert(rates[i] == 0.0);
}
END_TEST

/* m0's two-sided sigma and z (est_sigma_m0_sides, est_m0_z): over seeded
 * carriers (150-2000 kg) and relative sigmas of gamma from 0.1 % to 30 %,
 * each side is a third of the 3-sigma interval of gamma carried to m0
 * (checked against m0(gamma) itself), below <= above, both -> sigma /
 * gamma^2 as sigma -> 0; with gamma estimates drawn N(gamma, sigma), |z| <= 3
 * exactly when the truth is inside [m0 - 3 below, m0 + 3 above], z has the
 * error's sign, an RMS within [0.9, 1.1] and >= 99 % within 3, where error /
 * published sigma is too conservative once the relative sigma is large. */
START_TEST(m0_sigma_sides_and_z_cover_the_truth)
{
    hil_rand_t r;
    hil_rand_seed(&r, 4242, 1);
    const double M_m = 109.0; /* kg, an arm's mass: any positive value */
    for (int c = 0; c < t_cases(200); c++) {
        double m0 = exp(log(150.0) + (log(2000.0) - log(150.0)) * hil_rand_uniform(&r));
        double gamma = -1.0 / (m0 + M_m);
        double rel = exp(log(1e-3) + (log(0.3) - log(1e-3)) * hil_rand_uniform(&r));
        double sg = rel * fabs(gamma); /* 3 sigma below 90 % of abs(gamma): the upper side finite */
        double below, above;
        est_sigma_m0_sides(gamma, sg, &below, &above);
        double m0_of_hi = -1.0 / (gamma + 3.0 * sg) - M_m, m0_of_lo = -1.0 / (gamma - 3.0 * sg) - M_m;
        ck_assert_double_eq_tol(m0 + 3.0 * above, m0_of_hi, 1e-9 * m0_of_hi);
        ck_assert_double_eq_tol(m0 - 3.0 * below, m0_of_lo, 1e-9 * m0);
        ck_assert_double_le(below, above);
        ck_assert_double_eq_tol(below, sg / (gamma * gamma), 3.5 * rel * sg / (gamma * gamma));
        double s2 = 0.0, s2_pub = 0.0;
        int in3 = 0, n = 0;
        for (int k = 0; k < t_cases(400); k++) {
            double gh = gamma + sg * hil_rand_normal(&r);
            if (!(gh < 0.0))
                continue;
            double mh = -1.0 / gh - M_m, lo, hi;
            est_sigma_m0_sides(gh, sg, &lo, &hi);
            double z = est_m0_z(gh, sg, mh, m0), err = mh - m0;
            ck_assert(isfinite(z));
            ck_assert(z * err >= 0.0);
            int inside = m0 >= mh - 3.0 * lo && m0 <= mh + 3.0 * hi;
            if (fabs(fabs(z) - 3.0) > 1e-9)
                ck_assert_msg(inside == (fabs(z) <= 3.0), "z %.6f, m0 %.3f in [%.3f, %.3f]", z, m0, mh - 3.0 * lo,
                              mh + 3.0 * hi);
            s2 += z * z;
            s2_pub += isfinite(hi) ? (err / hi) * (err / hi) : 0.0;
            in3 += fabs(z) <= 3.0;
            n++;
        }
        if (n >= 380) {
            double rms = sqrt(s2 / n);
            ck_assert_msg(rms > 0.9 && rms < 1.1, "rel %.3g: RMS z %.3f", rel, rms);
            ck_assert_int_ge(in3, (99 * n) / 100);
            if (rel > 0.2)
                ck_assert_msg(sqrt(s2_pub / n) < 0.9, "rel %.3g: error / published sigma has RMS %.3f", rel,
                              sqrt(s2_pub / n));
        }
    }
    double b, a;
    est_sigma_m0_sides(0.01, 1e-4, &b, &a); /* gamma >= 0: no mass */
    ck_assert(isnan(b) && isnan(a));
    ck_assert(isnan(est_m0_z(0.01, 1e-4, 100.0, 100.0)));
    est_sigma_m0_sides(-1e-3, 4e-4, &b, &a); /* the 3-sigma interval reaches gamma = 0: no upper bound */
    ck_assert(isinf(a) && isfinite(b) && b > 0.0);
}
END_TEST

START_TEST(names_round_trip)
{
    for (int m = 0; m < EST_NMETHODS; m++)
        ck_assert_int_eq(est_method_from_name(est_method_name(m)), m);
    ck_assert_int_eq(est_method_from_name("kalman"), -1);
    ck_assert_str_eq(est_status_name(EST_STATUS_SKIPPED), "skipped");
    ck_assert_str_eq(est_skip_name(EST_SKIP_QUAT), "quaternion");
    est_config_t c;
    est_config_default(&c);
    ck_assert_int_eq(est_config_check(&c, NULL), 0);
    c.forgetting = 0.0;
    const char *why = NULL;
    ck_assert_int_eq(est_config_check(&c, &why), EST_EINVAL);
    ck_assert_str_eq(why, "forgetting");
    hil_robot_t rb;
    t_robot(&rb);
    ck_assert_ptr_null(est_create(&c, &rb, 680.0, t_b0_nom()));
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("estimator");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, noise_free_recovery_each_method);
    tcase_add_test(tc, noise_free_recovery_random_truths);
    tcase_add_test(tc, rls_exact_from_positions_with_rate_steps);
    tcase_add_test(tc, paper_first_update_matches_eq55_57);
    tcase_add_test(tc, relative_pose_matches_geometry);
    tcase_add_test(tc, frames_ini_loads);
    tcase_add_test(tc, bad_samples_skipped_and_counted);
    tcase_add_test(tc, refusals_keep_the_estimate);
    tcase_add_test(tc, v_t_estimated_when_unknown);
    tcase_add_test(tc, one_wild_sample_then_recovery);
    tcase_add_test(tc, update_period_holds);
    tcase_add_test(tc, estimator_ini_loads_every_method);
    tcase_add_test(tc, bad_config_one_line_errors);
    tcase_add_test(tc, excitation_within_limits_and_returns);
    tcase_add_test(tc, names_round_trip);
    tcase_add_test(tc, m0_sigma_sides_and_z_cover_the_truth);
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
