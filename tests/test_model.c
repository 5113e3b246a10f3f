/* Tests of the space-robot model (common/hil_model.h, Li, Wang, Liu 2016
 * Eq. 1-37, 43, 46) against finite differences of the position equations
 * and against the independent momentum formulation of common/hil_genjac.h.
 * Random configurations come from a seeded splitmix64, so runs repeat. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "common/hil_genjac.h"
#include "common/hil_linalg.h"
#include "common/hil_model.h"
#include "common/hil_robot.h"

#define N_RANDOM 1000

/* ---- deterministic random numbers ----------------------------------------- */

typedef struct rng {
    uint64_t s;
} rng_t;

static uint64_t splitmix64(rng_t *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [lo, hi). */
static double uni(rng_t *r, double lo, double hi) { return lo + (hi - lo) * (double)(splitmix64(r) >> 11) * 0x1.0p-53; }

static hil_vec3_t rand_v3(rng_t *r, double a) { return hil_v3(uni(r, -a, a), uni(r, -a, a), uni(r, -a, a)); }

static hil_quat_t rand_quat(rng_t *r)
{
    hil_quat_t q;
    do
        q = hil_quat(uni(r, -1, 1), uni(r, -1, 1), uni(r, -1, 1), uni(r, -1, 1));
    while (hil_quat_norm(q) < 0.1 || hil_quat_norm(q) > 1.0);
    return hil_quat_normalize(q);
}

/* ---- the robot -------------------------------------------------------------- */

/* Table 1 of the paper in SI units, joint axes z, y, y, x, y, x: what
 * config/robot/table1.ini must hold for the numbers below to mean Table 1. */
static void table1_robot(hil_robot_t *r)
{
    static const double m[7] = {648, 1.5, 9.6, 1.5, 9.0, 1.5, 10.5};
    static const double a_mm[7][3] = {{0, 0, 0},      {0, 0, 120}, {-493.5, 56, 0}, {0, -123, 0},
                                      {289, -123, 0}, {0, 127, 0}, {-112, 0, 0}};
    static const double b_mm[7][3] = {{539, 5, 813}, {0, 189, 0},  {-493.5, -56, 0}, {123, 0, 0},
                                      {333, 12, 0},  {-123, 0, 0}, {-123, 0, 0}};
    static const double I_d[7][3] = {
        {198, 198, 198},    {3.12e-3, 3.12e-3, 3.12e-3}, {3.71e-2, 1.92, 1.92}, {3.47e-3, 3.47e-3, 3.47e-3},
        {0.82, 0.64, 0.67}, {3.42e-3, 3.42e-3, 3.42e-3}, {0.91, 0.91, 0.11}};
    static const double k[7][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
    *r = (hil_robot_t){0};
    r->n = 6;
    for (int i = 0; i <= 6; i++) {
        r->m[i] = m[i];
        r->a[i] = hil_v3_scale(hil_v3_load(a_mm[i]), 1e-3);
        r->b[i] = hil_v3_scale(hil_v3_load(b_mm[i]), 1e-3);
        r->I[i] = hil_m3_diag(I_d[i][0], I_d[i][1], I_d[i][2]);
        r->k[i] = hil_v3_load(k[i]);
    }
    for (int j = 0; j < 6; j++) {
        r->theta_min[j] = -M_PI;
        r->theta_max[j] = M_PI;
        r->theta_dot_max[j] = 0.1;
    }
    r->q_6E = hil_quat_identity();
}

/* One random configuration and motion. */
typedef struct sample {
    hil_quat_t q_IB;
    hil_vec3_t r0;
    double theta[HIL_NJ];
    double theta_dot[HIL_NJ];
    hil_vec3_t omega0;
} sample_t;

static void rand_sample(rng_t *r, sample_t *s)
{
    s->q_IB = rand_quat(r);
    s->r0 = rand_v3(r, 2.0);
    for (int i = 0; i < HIL_NJ; i++) {
        s->theta[i] = uni(r, -M_PI, M_PI);
        s->theta_dot[i] = uni(r, -0.5, 0.5);
    }
    s->omega0 = rand_v3(r, 0.3);
}

static hil_gj_state_t state_of(const sample_t *s)
{
    hil_gj_state_t st = {0};
    st.q_IB = s->q_IB;
    st.r0_I = s->r0;
    st.omega0_I = s->omega0;
    for (int i = 0; i < HIL_NJ; i++) {
        st.theta[i] = s->theta[i];
        st.theta_dot[i] = s->theta_dot[i];
    }
    return st;
}

static double rel_err(hil_vec3_t a, hil_vec3_t ref)
{
    double d = hil_v3_norm(hil_v3_sub(a, ref));
    double s = hil_v3_norm(ref);
    return s > 0.0 ? d / s : d;
}

static hil_robot_t robot;

static void setup(void)
{
    const char *root = getenv("HIL_ROOT");
    char path[512];
    snprintf(path, sizeof path, "%s/config/robot/table1.ini", root ? root : ".");
    GError *err = NULL;
    if (hil_robot_load(path, &robot, &err) != 0)
        ck_abort_msg("robot: %s", err->message);
}

START_TEST(test_config_is_table1)
{
    hil_robot_t t;
    table1_robot(&t);
    ck_assert_int_eq(robot.n, t.n);
    for (int i = 0; i <= 6; i++) {
        ck_assert_double_eq_tol(robot.m[i], t.m[i], 1e-12);
        ck_assert_double_lt(hil_m3_norm(hil_m3_sub(robot.I[i], t.I[i])), 1e-12);
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(robot.b[i], t.b[i])), 1e-12);
        if (i > 0) {
            ck_assert_double_lt(hil_v3_norm(hil_v3_sub(robot.a[i], t.a[i])), 1e-12);
            ck_assert_double_lt(hil_v3_norm(hil_v3_sub(robot.k[i], t.k[i])), 1e-12);
        }
    }
    ck_assert_double_lt(hil_quat_angle_between(robot.q_6E, t.q_6E), 1e-12);
    ck_assert_double_eq_tol(hil_robot_arm_mass(&robot), 33.6, 1e-12);
    ck_assert_double_eq_tol(hil_robot_gamma(&robot), -1.0 / 681.6, 1e-15);
}
END_TEST

/* ---- Eq. 1, 2, 3, 5, 8 ------------------------------------------------------- */

START_TEST(test_home_position)
{
    /* At theta = 0, R_IB = E, r0 = 0: P_e = sum a + sum b of Table 1. */
    double theta[HIL_NJ] = {0};
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_m3_identity(), hil_v3_zero(), theta, &kin), 0);
    ck_assert_double_eq_tol(kin.P_e.x, -0.061, 1e-12);
    ck_assert_double_eq_tol(kin.P_e.y, 0.087, 1e-12);
    ck_assert_double_eq_tol(kin.P_e.z, 0.933, 1e-12);
    ck_assert_double_eq_tol(kin.M_m, 33.6, 1e-12);
    ck_assert_double_eq_tol(kin.M, 681.6, 1e-12);
    ck_assert_double_eq_tol(kin.gamma, -1.0 / 681.6, 1e-15);
    /* L_0e = P_e - r0 (Eq. 9), L_hat_0e = b_hat_0 + L_hat_1e with b_hat_0 = M_m b0. */
    ck_assert_double_lt(rel_err(kin.L_ie[0], kin.P_e), 1e-15);
    ck_assert_double_lt(rel_err(kin.b_hat[0], hil_v3_scale(kin.b[0], 33.6)), 1e-15);
    ck_assert_double_eq(hil_v3_norm(kin.b_hat[6]), 0.0);
}
END_TEST

START_TEST(test_r0_round_trip)
{
    rng_t r = {1};
    double e5 = 0.0, e8 = 0.0, eg = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin, kin2;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_vec3_t r_g = hil_kin_centroid(&kin); /* Eq. 2 */
        double d5 = hil_v3_norm(hil_v3_sub(hil_kin_r0_from_rg_eq5(&kin, r_g), s.r0));
        double d8 = hil_v3_norm(hil_v3_sub(hil_kin_r0_from_rg_eq8(&kin, r_g), s.r0));
        ck_assert_int_eq(hil_kin_compute_from_rg(&robot, hil_quat_to_mat3(s.q_IB), r_g, s.theta, &kin2), 0);
        double dg = hil_v3_norm(hil_v3_sub(kin2.r[0], s.r0)) + hil_v3_norm(hil_v3_sub(hil_kin_centroid(&kin2), r_g));
        e5 = fmax(e5, d5);
        e8 = fmax(e8, d8);
        eg = fmax(eg, dg);
    }
    printf("r0 round trip: max |Eq.5 - r0| %.3g m, |Eq.8 - r0| %.3g m, from_rg %.3g m\n", e5, e8, eg);
    ck_assert_double_lt(e5, 1e-12);
    ck_assert_double_lt(e8, 1e-12);
    ck_assert_double_lt(eg, 1e-12);
}
END_TEST

/* ---- Eq. 27 against the derivative of Eq. 1 + Eq. 5 ---------------------- */

static hil_vec3_t P_e_at(const sample_t *s, hil_vec3_t r_g, double t)
{
    hil_mat3_t R = hil_quat_to_mat3(hil_quat_mul(hil_quat_exp(hil_v3_scale(s->omega0, t)), s->q_IB));
    double th[HIL_NJ];
    for (int i = 0; i < HIL_NJ; i++)
        th[i] = s->theta[i] + s->theta_dot[i] * t;
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute_from_rg(&robot, R, r_g, th, &kin), 0);
    ck_assert_double_lt(hil_v3_norm(hil_v3_sub(hil_kin_centroid(&kin), r_g)), 1e-12);
    return kin.P_e;
}

START_TEST(test_eq27_finite_difference)
{
    rng_t r = {2};
    const double h = 1e-3;
    double worst = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_vec3_t r_g = hil_kin_centroid(&kin);
        /* Five-point central difference: truncation O(h^4). */
        hil_vec3_t p1 = P_e_at(&s, r_g, h), m1 = P_e_at(&s, r_g, -h);
        hil_vec3_t p2 = P_e_at(&s, r_g, 2 * h), m2 = P_e_at(&s, r_g, -2 * h);
        hil_vec3_t fd =
            hil_v3_scale(hil_v3_add(hil_v3_scale(hil_v3_sub(p1, m1), 8.0), hil_v3_sub(m2, p2)), 1.0 / (12.0 * h));
        hil_vec3_t v27 = hil_model_v_e_eq27(&kin, kin.gamma, kin.b[0], s.theta_dot, s.omega0);
        worst = fmax(worst, rel_err(v27, fd));
    }
    printf("Eq. 27 vs d/dt(Eq. 1 + Eq. 5): max rel err %.3g over %d samples\n", worst, N_RANDOM);
    ck_assert_double_lt(worst, 1e-6);
}
END_TEST

/* ---- Eq. 25 == Eq. 27, Eq. 36, Eq. 43, Eq. 46 ------------------------------ */

START_TEST(test_eq25_eq27_eq36)
{
    rng_t r = {3};
    double e2527 = 0.0, e36 = 0.0, e_est = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        /* any (gamma, b0): the controller's estimates, not the truth */
        double gamma = -1.0 / uni(&r, 300.0, 1500.0);
        hil_vec3_t b0 = rand_v3(&r, 1.0);
        hil_vec3_t v25 = hil_model_v_e_eq25(&kin, gamma, b0, s.theta_dot, s.omega0);
        hil_vec3_t v27 = hil_model_v_e_eq27(&kin, gamma, b0, s.theta_dot, s.omega0);
        e2527 = fmax(e2527, rel_err(v25, v27));

        hil_vec3_t v36, w36;
        hil_model_forward(&kin, gamma, b0, s.theta_dot, s.omega0, &v36, &w36);
        e36 = fmax(e36, rel_err(v36, v27));
        e36 = fmax(e36, rel_err(w36, hil_model_omega_e(&kin, s.theta_dot, s.omega0)));

        /* Eq. 27 rewritten with Eq. 43 and with Eq. 46. */
        hil_vec3_t base = hil_v3_add(hil_model_v_eo(&kin, s.theta_dot), hil_v3_cross(s.omega0, kin.L_ie[1]));
        hil_vec3_t f43 = hil_v3_add(hil_v3_axpy(base, gamma, hil_model_v_hat(&kin, b0, s.theta_dot, s.omega0)),
                                    hil_v3_cross(s.omega0, b0));
        hil_vec3_t vc = hil_v3_add(hil_model_v_ec(&kin, s.theta_dot), hil_v3_cross(s.omega0, kin.L_hat_ie[1]));
        hil_vec3_t f46 =
            hil_v3_add(hil_v3_axpy(base, gamma, vc), hil_v3_cross(hil_model_omega_hat(&kin, gamma, s.omega0), b0));
        e_est = fmax(e_est, fmax(rel_err(f43, v27), rel_err(f46, v27)));

        /* Eq. 44 and 47: the partial derivatives of f(gamma, b0), by differences
         * (f is affine in each, so the difference quotient is exact up to rounding). */
        double dg = 1e-4;
        hil_vec3_t df =
            hil_v3_scale(hil_v3_sub(hil_model_v_e_eq27(&kin, gamma + dg, b0, s.theta_dot, s.omega0), v27), 1.0 / dg);
        ck_assert_double_lt(rel_err(df, hil_model_v_hat(&kin, b0, s.theta_dot, s.omega0)), 1e-7);
        hil_vec3_t db = hil_v3(0.0, 1e-3, 0.0);
        hil_vec3_t dfb = hil_v3_scale(
            hil_v3_sub(hil_model_v_e_eq27(&kin, gamma, hil_v3_add(b0, db), s.theta_dot, s.omega0), v27), 1e3);
        hil_vec3_t expect = hil_m3_mul_v(hil_m3_skew(hil_model_omega_hat(&kin, gamma, s.omega0)), hil_v3(0, 1, 0));
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(dfb, expect)), 1e-9);
    }
    printf("Eq. 25 vs Eq. 27: %.3g; Eq. 36 vs Eq. 27/34: %.3g; Eq. 43/46 forms: %.3g (max rel)\n", e2527, e36, e_est);
    ck_assert_double_lt(e2527, 1e-12);
    ck_assert_double_lt(e36, 1e-12);
    ck_assert_double_lt(e_est, 1e-12);
}
END_TEST

/* ---- against the generalized Jacobian (momentum conservation) ---------------- */

START_TEST(test_eq27_vs_linear_momentum)
{
    rng_t r = {4};
    double worst = 0.0, worst_w = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_gj_state_t st = state_of(&s);
        hil_vec3_t v_e, w_e, v0;
        ck_assert_int_eq(hil_gj_ee_velocity_linear(&robot, &st, hil_v3_zero(), &v_e, &w_e, &v0), 0);
        hil_vec3_t v27 = hil_model_v_e_eq27(&kin, kin.gamma, kin.b[0], s.theta_dot, s.omega0);
        worst = fmax(worst, rel_err(v27, v_e));
        worst_w = fmax(worst_w, rel_err(hil_model_omega_e(&kin, s.theta_dot, s.omega0), w_e));
        /* the base velocity really carries zero linear momentum */
        st.v0_I = v0;
        hil_vec3_t P, L;
        ck_assert_int_eq(hil_gj_momentum(&robot, &st, &P, &L, NULL), 0);
        ck_assert_double_lt(hil_v3_norm(P), 1e-11);
    }
    printf("Eq. 27 vs linear-momentum GJ: max rel err %.3g (omega_e %.3g)\n", worst, worst_w);
    ck_assert_double_lt(worst, 1e-9);
    ck_assert_double_lt(worst_w, 1e-12);
}
END_TEST

START_TEST(test_eq27_vs_full_gj)
{
    rng_t r = {5};
    double worst = 0.0, worst_w = 0.0, worst_j = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_gj_state_t st = state_of(&s);
        hil_vec3_t v_e, w_e, v0, w0;
        ck_assert_int_eq(hil_gj_ee_velocity(&robot, &st, hil_v3_zero(), hil_v3_zero(), &v_e, &w_e, &v0, &w0), 0);
        /* Eq. 27 fed the omega0 that angular momentum conservation gives. */
        hil_vec3_t v27 = hil_model_v_e_eq27(&kin, kin.gamma, kin.b[0], s.theta_dot, w0);
        worst = fmax(worst, rel_err(v27, v_e));
        worst_w = fmax(worst_w, rel_err(hil_model_omega_e(&kin, s.theta_dot, w0), w_e));
        /* zero momentum for the solved base twist */
        st.v0_I = v0;
        st.omega0_I = w0;
        hil_vec3_t P, L;
        ck_assert_int_eq(hil_gj_momentum(&robot, &st, &P, &L, NULL), 0);
        ck_assert_double_lt(hil_v3_norm(P) + hil_v3_norm(L), 1e-11);
        /* J* theta_dot is the same end-effector twist */
        double J[6 * HIL_NJ];
        ck_assert_int_eq(hil_gj_jacobian(&robot, &st, J), 0);
        double x[6] = {0};
        for (int q = 0; q < 6; q++)
            for (int j = 0; j < 6; j++)
                x[q] += J[q * 6 + j] * s.theta_dot[j];
        worst_j = fmax(worst_j, fmax(rel_err(hil_v3_load(x), v_e), rel_err(hil_v3_load(x + 3), w_e)));
    }
    printf("Eq. 27 vs full GJ: max rel err %.3g (omega_e %.3g, J* %.3g)\n", worst, worst_w, worst_j);
    ck_assert_double_lt(worst, 1e-9);
    ck_assert_double_lt(worst_w, 1e-12);
    ck_assert_double_lt(worst_j, 1e-12);
}
END_TEST

START_TEST(test_momentum)
{
    rng_t r = {6};
    double e_p = 0.0, e_l = 0.0;
    for (int it = 0; it < 200; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_gj_state_t st = state_of(&s);
        st.v0_I = rand_v3(&r, 0.2);
        hil_vec3_t P, L, r_g;
        ck_assert_int_eq(hil_gj_momentum(&robot, &st, &P, &L, &r_g), 0);
        /* P = M dr_g/dt, with r_g from Eq. 2 along the motion (central difference). */
        const double h = 1e-4;
        hil_vec3_t rg[2];
        for (int q = 0; q < 2; q++) {
            double t = q == 0 ? h : -h;
            double th[HIL_NJ];
            for (int i = 0; i < HIL_NJ; i++)
                th[i] = s.theta[i] + s.theta_dot[i] * t;
            hil_mat3_t R = hil_quat_to_mat3(hil_quat_mul(hil_quat_exp(hil_v3_scale(s.omega0, t)), s.q_IB));
            hil_kin_t kin;
            ck_assert_int_eq(hil_kin_compute(&robot, R, hil_v3_axpy(s.r0, t, st.v0_I), th, &kin), 0);
            rg[q] = hil_kin_centroid(&kin);
        }
        hil_vec3_t P_fd = hil_v3_scale(hil_v3_sub(rg[0], rg[1]), 681.6 / (2 * h));
        e_p = fmax(e_p, rel_err(P, P_fd));

        /* With the arm locked the robot is one rigid body: L_g = I_g omega0. */
        for (int i = 0; i < HIL_NJ; i++)
            st.theta_dot[i] = 0.0;
        ck_assert_int_eq(hil_gj_momentum(&robot, &st, &P, &L, &r_g), 0);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_mat3_t I_g = hil_m3_zero();
        for (int i = 0; i <= 6; i++) {
            hil_vec3_t d = hil_v3_sub(kin.r[i], r_g);
            hil_mat3_t Ii = hil_m3_mul(hil_m3_mul(kin.R[i], robot.I[i]), hil_m3_transpose(kin.R[i]));
            hil_mat3_t steiner = hil_m3_sub(hil_m3_scale(hil_m3_identity(), hil_v3_dot(d, d)), hil_m3_outer(d, d));
            I_g = hil_m3_add(I_g, hil_m3_add(Ii, hil_m3_scale(steiner, robot.m[i])));
        }
        e_l = fmax(e_l, rel_err(L, hil_m3_mul_v(I_g, s.omega0)));
    }
    printf("momentum: P vs M dr_g/dt max rel %.3g; L_g vs I_g omega0 (rigid) %.3g\n", e_p, e_l);
    ck_assert_double_lt(e_p, 1e-6);
    ck_assert_double_lt(e_l, 1e-12);
}
END_TEST

/* ---- Eq. 37 ------------------------------------------------------------------ */

/* Signed determinant of a 6 x 6 row-major matrix by Gaussian elimination. */
static double det6(const double *J)
{
    double A[36], det = 1.0;
    for (int i = 0; i < 36; i++)
        A[i] = J[i];
    for (int c0 = 0; c0 < 6; c0++) {
        int p = c0;
        for (int rr = c0 + 1; rr < 6; rr++)
            if (fabs(A[rr * 6 + c0]) > fabs(A[p * 6 + c0]))
                p = rr;
        if (A[p * 6 + c0] == 0.0)
            return 0.0;
        if (p != c0) {
            for (int q = 0; q < 6; q++) {
                double t = A[c0 * 6 + q];
                A[c0 * 6 + q] = A[p * 6 + q];
                A[p * 6 + q] = t;
            }
            det = -det;
        }
        det *= A[c0 * 6 + c0];
        for (int rr = c0 + 1; rr < 6; rr++) {
            double f = A[rr * 6 + c0] / A[c0 * 6 + c0];
            for (int q = c0; q < 6; q++)
                A[rr * 6 + q] -= f * A[c0 * 6 + q];
        }
    }
    return det;
}

/* det J_theta (Eq. 36) with theta_5 replaced. */
static double det_at(const sample_t *s, double th5, double g)
{
    sample_t c = *s;
    c.theta[4] = th5;
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(c.q_IB), c.r0, c.theta, &kin), 0);
    double J[36];
    hil_model_eq36(&kin, g, hil_v3_zero(), J, NULL);
    return det6(J);
}

/* The controller's nominal mass properties (Eq. 58). */
static double gamma_nom(void) { return -1.0 / (680.0 + 33.6); }
static hil_vec3_t b0_nom_I(hil_quat_t q_IB) { return hil_quat_rotate(q_IB, hil_v3(0.5, 0.0, 0.8)); }

START_TEST(test_ik_round_trip)
{
    rng_t r = {7};
    hil_model_ik_opts_t opts;
    hil_model_ik_opts_default(&opts);
    int used = 0;
    double worst = 0.0, worst_m = 0.0;
    while (used < N_RANDOM) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        double g = gamma_nom();
        hil_vec3_t b0 = b0_nom_I(s.q_IB);
        hil_vec3_t v_d = rand_v3(&r, 0.05), w_d = rand_v3(&r, 0.05);
        double td[HIL_NJ];
        hil_model_ik_info_t info;
        ck_assert_int_eq(hil_model_ik(&kin, g, b0, v_d, w_d, s.omega0, &opts, td, &info), 0);
        if (info.sigma_min < 2.0 * opts.sigma_threshold) {
            ck_assert(info.sigma_min >= opts.sigma_threshold || (info.flags & HIL_MODEL_IK_DAMPED));
            continue; /* near a singularity: not a round-trip sample */
        }
        ck_assert_uint_eq(info.flags, 0);
        ck_assert_double_eq(info.lambda, 0.0);
        /* manipulability = |det J_theta| for a square J_theta */
        double J[36];
        hil_model_eq36(&kin, g, b0, J, NULL);
        worst_m = fmax(worst_m, fabs(info.manipulability - fabs(det6(J))) / info.manipulability);
        hil_vec3_t v, w;
        hil_model_forward(&kin, g, b0, td, s.omega0, &v, &w);
        worst = fmax(worst, fmax(rel_err(v, v_d), rel_err(w, w_d)));
        used++;
    }
    printf("Eq. 37 round trip: max rel err %.3g over %d samples; manipulability vs |det| %.3g\n", worst, used, worst_m);
    ck_assert_double_lt(worst, 1e-9);
    ck_assert_double_lt(worst_m, 1e-9);
}
END_TEST

/* A configuration where J_theta of Eq. 36 is singular: bisect det(J_theta)
 * along theta_5 from a sign change. */
static void singular_sample(sample_t *s)
{
    rng_t r = {8};
    double g = gamma_nom();
    for (;;) {
        rand_sample(&r, s);
        double lo = -M_PI, dlo = det_at(s, lo, g);
        for (int k = 1; k <= 64; k++) {
            double hi = -M_PI + 2 * M_PI * k / 64.0, dhi = det_at(s, hi, g);
            if ((dlo < 0) != (dhi < 0)) {
                for (int it = 0; it < 200 && hi - lo > 1e-15; it++) {
                    double mid = 0.5 * (lo + hi), dm = det_at(s, mid, g);
                    if ((dm < 0) == (dlo < 0)) {
                        lo = mid;
                        dlo = dm;
                    } else {
                        hi = mid;
                    }
                }
                s->theta[4] = 0.5 * (lo + hi);
                return;
            }
            lo = hi;
            dlo = dhi;
        }
    }
}

START_TEST(test_ik_singular)
{
    sample_t s;
    singular_sample(&s);
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
    hil_model_ik_opts_t opts;
    hil_model_ik_opts_default(&opts);
    rng_t r = {9};
    double worst_ratio = 0.0, sigma_min = 1.0;
    for (int it = 0; it < 100; it++) {
        hil_vec3_t v_d = rand_v3(&r, 0.05), w_d = rand_v3(&r, 0.05), w0 = rand_v3(&r, 0.05);
        double td[HIL_NJ];
        hil_model_ik_info_t info;
        ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), hil_v3_zero(), v_d, w_d, w0, &opts, td, &info), 0);
        ck_assert_uint_eq(info.flags & HIL_MODEL_IK_DAMPED, HIL_MODEL_IK_DAMPED);
        ck_assert_double_gt(info.lambda, 0.0);
        ck_assert_double_lt(info.manipulability, 1e-9);
        sigma_min = fmin(sigma_min, info.sigma_min);
        /* DLS bound: |theta_dot| <= |rhs| / (2 lambda) */
        double J_base[18], w[3], rhs[6], cmd[6] = {v_d.x, v_d.y, v_d.z, w_d.x, w_d.y, w_d.z}, nr = 0.0, nt = 0.0;
        hil_model_eq36(&kin, gamma_nom(), hil_v3_zero(), NULL, J_base);
        hil_v3_store(w0, w);
        for (int q = 0; q < 6; q++) {
            rhs[q] = cmd[q] - (J_base[q * 3] * w[0] + J_base[q * 3 + 1] * w[1] + J_base[q * 3 + 2] * w[2]);
            nr += rhs[q] * rhs[q];
        }
        for (int j = 0; j < 6; j++) {
            ck_assert(isfinite(td[j]));
            nt += td[j] * td[j];
        }
        worst_ratio = fmax(worst_ratio, sqrt(nt) / (sqrt(nr) / (2.0 * info.lambda)));
    }
    printf("singular IK: theta_5 = %.15f, sigma_min %.3g, |theta_dot| / DLS bound max %.3g\n", s.theta[4], sigma_min,
           worst_ratio);
    ck_assert_double_lt(sigma_min, 1e-9);
    ck_assert_double_le(worst_ratio, 1.0 + 1e-9);

    /* Wrist axes 4 and 6 parallel (theta_5 = 0; Table 1 puts them 16 mm
     * apart, so nearly but not exactly singular): damped too. */
    sample_t wrist = s;
    wrist.theta[4] = 0.0;
    hil_kin_t kw;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(wrist.q_IB), wrist.r0, wrist.theta, &kw), 0);
    {
        double tw[HIL_NJ];
        hil_model_ik_info_t iw;
        ck_assert_int_eq(hil_model_ik(&kw, gamma_nom(), hil_v3_zero(), hil_v3(0.01, 0, 0), hil_v3(0, 0.01, 0),
                                      hil_v3_zero(), &opts, tw, &iw),
                         0);
        printf("wrist aligned (theta_5 = 0): sigma_min %.3g, flags %u\n", iw.sigma_min, iw.flags);
        ck_assert_uint_eq(iw.flags & HIL_MODEL_IK_DAMPED, HIL_MODEL_IK_DAMPED);
        for (int j = 0; j < 6; j++)
            ck_assert(isfinite(tw[j]));
    }

    /* Damping off at the exact singularity: still finite (minimum-norm answer). */
    opts.sigma_threshold = 0.0;
    double td[HIL_NJ];
    hil_model_ik_info_t info;
    int rc = hil_model_ik(&kin, gamma_nom(), hil_v3_zero(), hil_v3(0.01, 0, 0), hil_v3_zero(), hil_v3_zero(), &opts, td,
                          &info);
    ck_assert(rc == 0 || rc == HIL_MODEL_ELINALG);
    for (int j = 0; j < 6; j++)
        ck_assert(isfinite(td[j]));
}
END_TEST

START_TEST(test_ik_rate_limited)
{
    rng_t r = {10};
    double limits[HIL_NJ] = {0.2, 0.3, 0.2, 0.4, 0.2, 0.3};
    hil_model_ik_opts_t free_opts, lim_opts;
    hil_model_ik_opts_default(&free_opts);
    lim_opts = free_opts;
    lim_opts.theta_dot_max = limits;
    int limited = 0;
    double worst_dir = 0.0;
    for (int it = 0; it < N_RANDOM; it++) {
        sample_t s;
        rand_sample(&r, &s);
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&robot, hil_quat_to_mat3(s.q_IB), s.r0, s.theta, &kin), 0);
        hil_vec3_t v_d = rand_v3(&r, 0.05), w_d = rand_v3(&r, 0.05), b0 = b0_nom_I(s.q_IB);
        double tf[HIL_NJ], tl[HIL_NJ];
        hil_model_ik_info_t fi, li;
        ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), b0, v_d, w_d, s.omega0, &free_opts, tf, &fi), 0);
        ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), b0, v_d, w_d, s.omega0, &lim_opts, tl, &li), 0);
        int over = 0;
        for (int j = 0; j < 6; j++) {
            ck_assert_double_le(fabs(tl[j]), limits[j]);
            over |= fabs(tf[j]) > limits[j];
        }
        ck_assert_int_eq(over, (li.flags & HIL_MODEL_IK_RATE_LIMITED) != 0);
        if (!over)
            continue;
        limited++;
        ck_assert_double_lt(li.scale, 1.0);
        double nf = 0.0;
        for (int j = 0; j < 6; j++)
            nf += tf[j] * tf[j];
        for (int j = 0; j < 6; j++) /* same direction: tl = scale * tf */
            worst_dir = fmax(worst_dir, fabs(tl[j] - li.scale * tf[j]) / sqrt(nf));
    }
    printf("rate limits: %d of %d limited, direction error max %.3g\n", limited, N_RANDOM, worst_dir);
    ck_assert_int_gt(limited, N_RANDOM / 10);
    ck_assert_int_lt(limited, N_RANDOM);
    ck_assert_double_lt(worst_dir, 1e-14);
}
END_TEST

START_TEST(test_bad_input)
{
    double theta[HIL_NJ] = {0}, td[HIL_NJ] = {1, 1, 1, 1, 1, 1};
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_m3_identity(), hil_v3_zero(), theta, &kin), 0);
    hil_vec3_t z = hil_v3_zero();
    ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), z, hil_v3(NAN, 0, 0), z, z, NULL, td, NULL), HIL_MODEL_EINVAL);
    for (int j = 0; j < 6; j++)
        ck_assert_double_eq(td[j], 0.0);
    ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), z, z, z, hil_v3(0, INFINITY, 0), NULL, td, NULL),
                     HIL_MODEL_EINVAL);
    ck_assert_int_eq(hil_model_ik(&kin, NAN, z, z, z, z, NULL, td, NULL), HIL_MODEL_EINVAL);
    double bad_lim[HIL_NJ] = {1, 1, 1, 0, 1, 1};
    hil_model_ik_opts_t o;
    hil_model_ik_opts_default(&o);
    o.theta_dot_max = bad_lim;
    ck_assert_int_eq(hil_model_ik(&kin, gamma_nom(), z, z, z, z, &o, td, NULL), HIL_MODEL_EINVAL);

    theta[2] = NAN;
    ck_assert_int_eq(hil_kin_compute(&robot, hil_m3_identity(), hil_v3_zero(), theta, &kin), HIL_MODEL_EINVAL);
    hil_robot_t bad = robot;
    bad.n = 7;
    theta[2] = 0.0;
    ck_assert_int_eq(hil_kin_compute(&bad, hil_m3_identity(), hil_v3_zero(), theta, &kin), HIL_MODEL_EINVAL);

    hil_gj_state_t st = {0};
    st.q_IB = hil_quat_identity();
    st.theta_dot[0] = NAN;
    hil_vec3_t P, L;
    ck_assert_int_eq(hil_gj_momentum(&robot, &st, &P, &L, NULL), HIL_GJ_EINVAL);
    ck_assert_int_eq(hil_gj_ee_velocity_linear(&robot, &st, z, &P, &L, NULL), HIL_GJ_EINVAL);
}
END_TEST

static Suite *model_suite(void)
{
    Suite *s = suite_create("model");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, NULL);
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_config_is_table1);
    tcase_add_test(tc, test_home_position);
    tcase_add_test(tc, test_r0_round_trip);
    tcase_add_test(tc, test_eq27_finite_difference);
    tcase_add_test(tc, test_eq25_eq27_eq36);
    tcase_add_test(tc, test_eq27_vs_linear_momentum);
    tcase_add_test(tc, test_eq27_vs_full_gj);
    tcase_add_test(tc, test_momentum);
    tcase_add_test(tc, test_ik_round_trip);
    tcase_add_test(tc, test_ik_singular);
    tcase_add_test(tc, test_ik_rate_limited);
    tcase_add_test(tc, test_bad_input);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0); /* the measured error levels survive a failing (forked) test */
    SRunner *sr = srunner_create(model_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
