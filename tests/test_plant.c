/* The plant core (plant/plant.h) without a bus: conventions, conservation
 * laws of the free-floating robot, agreement with the paper's kinematics
 * (common/hil_model.h) and with the generalized-Jacobian momentum code
 * (common/hil_genjac.h), exact time stepping and repeatability.
 *
 * The measured numbers are printed as "plant_test NAME VALUE" lines
 * (docs/PLANT.md quotes them).
 */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/hil_genjac.h"
#include "common/hil_model.h"
#include "common/hil_robot.h"
#include "plant/plant.h"

#define NB (HIL_NJ + 1)

/* Table 1 of the paper with the joint axes of config/robot/table1.ini
 * (z, y, y, x, y, x), built here so that the physics tests do not depend
 * on a config file. */
static void table1_robot(hil_robot_t *r)
{
    static const double m[NB] = {648, 1.5, 9.6, 1.5, 9.0, 1.5, 10.5};
    static const double I[NB][3] = {
        {198, 198, 198},    {3.12e-3, 3.12e-3, 3.12e-3}, {3.71e-2, 1.92, 1.92}, {3.47e-3, 3.47e-3, 3.47e-3},
        {0.82, 0.64, 0.67}, {3.42e-3, 3.42e-3, 3.42e-3}, {0.91, 0.91, 0.11}};
    static const double a[NB][3] = {{0, 0, 0},          {0, 0, 0.120}, {-0.4935, 0.056, 0}, {0, -0.123, 0},
                                    {0.289, -0.123, 0}, {0, 0.127, 0}, {-0.112, 0, 0}};
    static const double b[NB][3] = {{0.539, 0.005, 0.813}, {0, 0.189, 0},  {-0.4935, -0.056, 0}, {0.123, 0, 0},
                                    {0.333, 0.012, 0},     {-0.123, 0, 0}, {-0.123, 0, 0}};
    static const double k[NB][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
    memset(r, 0, sizeof(*r));
    r->n = HIL_NJ;
    for (int i = 0; i < NB; i++) {
        r->m[i] = m[i];
        r->I[i] = hil_m3_diag(I[i][0], I[i][1], I[i][2]);
        r->a[i] = hil_v3_load(a[i]);
        r->b[i] = hil_v3_load(b[i]);
        r->k[i] = hil_v3_load(k[i]);
    }
    for (int i = 0; i < HIL_NJ; i++) {
        r->theta_min[i] = -2.9670597284;
        r->theta_max[i] = 2.9670597284;
        r->theta_dot_max[i] = 0.0872664626;
    }
    r->q_6E = hil_quat_identity();
}

static const double THETA0[HIL_NJ] = {0.3, 0.6, -1.2, 0.2, 0.7, -0.3};

static void default_init(plant_init_t *in)
{
    memset(in, 0, sizeof(*in));
    memcpy(in->theta, THETA0, sizeof(THETA0));
    in->r0_I = hil_v3(0.1, -0.2, 0.3);
    in->q_IB = hil_quat_normalize(hil_quat(0.9, 0.1, -0.2, 0.3));
    in->m_t = 500.0;
    in->I_t_T = hil_m3_diag(60, 80, 70);
    in->rt_I = hil_v3(2.5, 0.5, 1.0);
    in->q_IT = hil_quat_identity();
    in->vt_I = hil_v3(0.002, -0.001, 0.0005);
    in->omegat_I = hil_v3(0.001, 0.002, -0.0015);
}

static plant_t *make_plant(const hil_robot_t *r, const plant_init_t *in)
{
    GError *err = NULL;
    plant_t *p = plant_create(r, in, 0.001, &err);
    ck_assert_msg(p != NULL, "plant_create: %s", err ? err->message : "?");
    return p;
}

/* ---- the maneuver: every joint follows theta0 + A (1 - cos(2 pi t / T)) --- */

static const double MAN_A[HIL_NJ] = {0.3, 0.4, -0.4, 0.3, 0.4, 0.25};
static const double MAN_T[HIL_NJ] = {40, 60, 30, 24, 48, 20};

static void servo_torques(const plant_state_t *s, double t, double tau[HIL_NJ])
{
    const double Kp = 50.0, Kd = 20.0; /* N m/rad, N m s/rad */
    for (int i = 0; i < HIL_NJ; i++) {
        double w = 2.0 * M_PI / MAN_T[i];
        double th_d = THETA0[i] + MAN_A[i] * (1.0 - cos(w * t));
        double thd_d = MAN_A[i] * w * sin(w * t);
        tau[i] = Kp * (th_d - s->theta[i]) + Kd * (thd_d - s->theta_dot[i]);
    }
}

/* Angular momentum of body i about the point c. */
static hil_vec3_t body_h(const hil_robot_t *r, int i, const plant_body_t *b, hil_vec3_t c)
{
    hil_mat3_t R = hil_quat_to_mat3(b->q_I);
    hil_vec3_t h = hil_m3_mul_v(R, hil_m3_mul_v(r->I[i], hil_m3_tmul_v(R, b->omega_I)));
    return hil_v3_add(h, hil_v3_cross(hil_v3_sub(b->r_I, c), hil_v3_scale(b->v_I, r->m[i])));
}

typedef struct man_stats {
    double com_drift;    /* m */
    double p_lin_max;    /* N s */
    double h_drift;      /* N m s, max |h(t) - h(0)| */
    double h_link_max;   /* N m s, largest |h_i| of one body about the system centroid */
    double p_link_max;   /* N s, largest |m_i v_i| of one body */
    double ve_err_max;   /* m/s, max |v_e(plant) - Eq. 27| */
    double ve_max;       /* m/s, max |v_e| */
    double ve_rel_max;   /* max |dv_e| / |v_e| over samples with |v_e| > 1e-3 m/s */
    double ve25_err_max; /* m/s, Eq. 25 (matrix form) */
    double gj_P_err;     /* N s, |P(genjac) - P(plant)| */
    double gj_L_err;     /* N m s, |L(genjac) - L(plant)| */
    double r0_err_eq5;   /* m */
    double r0_err_eq8;   /* m */
    double theta_dev;    /* rad, largest excursion from theta0 (shows the arm moved) */
    double ke_work_err;  /* J, |KE(t) - KE(0) - int tau theta_dot dt| */
    double ke_max;       /* J */
    double proj_dv_max;  /* m/s, largest change of a body velocity by the truth projection */
} man_stats_t;

static hil_gj_state_t gj_state(const plant_state_t *s)
{
    hil_gj_state_t g;
    memset(&g, 0, sizeof(g));
    g.q_IB = s->q_IB;
    g.r0_I = s->r0_I;
    g.v0_I = s->v0_I;
    g.omega0_I = s->omega0_I;
    memcpy(g.theta, s->theta, sizeof(g.theta));
    memcpy(g.theta_dot, s->theta_dot, sizeof(g.theta_dot));
    return g;
}

/* Run the 120 s maneuver at 1 ms, checking every sample_every steps. */
static void run_maneuver(double duration_s, int sample_every, man_stats_t *st)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    plant_t *p = make_plant(&r, &in);
    memset(st, 0, sizeof(*st));
    double gamma = -1.0 / (r.m[0] + r.m[1] + r.m[2] + r.m[3] + r.m[4] + r.m[5] + r.m[6]);

    plant_state_t s0, s;
    plant_get_state(p, &s0);
    s = s0;
    double work = 0.0;
    long nsteps = lround(duration_s * 1000.0);
    for (long k = 0; k <= nsteps; k++) {
        if (k % sample_every == 0) {
            st->com_drift = fmax(st->com_drift, hil_v3_norm(hil_v3_sub(s.com_I, s0.com_I)));
            st->p_lin_max = fmax(st->p_lin_max, hil_v3_norm(s.p_lin_I));
            st->h_drift = fmax(st->h_drift, hil_v3_norm(hil_v3_sub(s.h_ang_I, s0.h_ang_I)));
            for (int i = 0; i < NB; i++) {
                plant_body_t b, bo;
                plant_get_body(p, i, &b);
                plant_get_body_ode(p, i, &bo);
                st->h_link_max = fmax(st->h_link_max, hil_v3_norm(body_h(&r, i, &b, s.com_I)));
                st->p_link_max = fmax(st->p_link_max, r.m[i] * hil_v3_norm(b.v_I));
                st->proj_dv_max = fmax(st->proj_dv_max, hil_v3_norm(hil_v3_sub(b.v_I, bo.v_I)));
            }
            for (int i = 0; i < HIL_NJ; i++)
                st->theta_dev = fmax(st->theta_dev, fabs(s.theta[i] - THETA0[i]));

            /* Eq. 27 with the true gamma and b0, the plant's base rate and joint rates */
            hil_kin_t kin;
            ck_assert_int_eq(hil_kin_compute(&r, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin), 0);
            hil_vec3_t ve27 = hil_model_v_e_eq27(&kin, gamma, kin.b[0], s.theta_dot, s.omega0_I);
            hil_vec3_t ve25 = hil_model_v_e_eq25(&kin, gamma, kin.b[0], s.theta_dot, s.omega0_I);
            double e = hil_v3_norm(hil_v3_sub(ve27, s.ve_I)), nv = hil_v3_norm(s.ve_I);
            st->ve_err_max = fmax(st->ve_err_max, e);
            st->ve25_err_max = fmax(st->ve25_err_max, hil_v3_norm(hil_v3_sub(ve25, s.ve_I)));
            st->ve_max = fmax(st->ve_max, nv);
            if (nv > 1e-3)
                st->ve_rel_max = fmax(st->ve_rel_max, e / nv);

            /* Eq. 5 and Eq. 8: the carrier position from r_g (fixed), theta and q_IB */
            st->r0_err_eq5 =
                fmax(st->r0_err_eq5, hil_v3_norm(hil_v3_sub(hil_kin_r0_from_rg_eq5(&kin, s0.com_I), s.r0_I)));
            st->r0_err_eq8 =
                fmax(st->r0_err_eq8, hil_v3_norm(hil_v3_sub(hil_kin_r0_from_rg_eq8(&kin, s0.com_I), s.r0_I)));

            /* momentum by the generalized-Jacobian code vs ODE's body sums */
            hil_gj_state_t g = gj_state(&s);
            hil_vec3_t P, L;
            ck_assert_int_eq(hil_gj_momentum(&r, &g, &P, &L, NULL), 0);
            st->gj_P_err = fmax(st->gj_P_err, hil_v3_norm(hil_v3_sub(P, s.p_lin_I)));
            st->gj_L_err = fmax(st->gj_L_err, hil_v3_norm(hil_v3_sub(L, s.h_ang_I)));

            st->ke_work_err = fmax(st->ke_work_err, fabs(s.kinetic_energy - s0.kinetic_energy - work));
            st->ke_max = fmax(st->ke_max, s.kinetic_energy);
        }
        if (k == nsteps)
            break;
        double tau[HIL_NJ];
        servo_torques(&s, (double)k * 1e-3, tau);
        ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
        /* work of the joint torques over the step, trapezoid in theta_dot */
        plant_state_t prev = s;
        plant_step(p);
        plant_get_state(p, &s);
        for (int i = 0; i < HIL_NJ; i++)
            work += tau[i] * 0.5 * (prev.theta_dot[i] + s.theta_dot[i]) * 1e-3;
    }
    plant_destroy(p);
}

static void print_stats(const char *tag, const man_stats_t *st)
{
    printf("plant_test %s com_drift_m %.3e\n", tag, st->com_drift);
    printf("plant_test %s p_lin_max_Ns %.3e\n", tag, st->p_lin_max);
    printf("plant_test %s h_drift_Nms %.3e\n", tag, st->h_drift);
    printf("plant_test %s h_link_max_Nms %.3e\n", tag, st->h_link_max);
    printf("plant_test %s h_drift_rel %.3e\n", tag, st->h_drift / st->h_link_max);
    printf("plant_test %s p_link_max_Ns %.3e\n", tag, st->p_link_max);
    printf("plant_test %s ve_max_mps %.3e\n", tag, st->ve_max);
    printf("plant_test %s ve_eq27_err_mps %.3e\n", tag, st->ve_err_max);
    printf("plant_test %s ve_eq27_err_rel_peak %.3e\n", tag, st->ve_err_max / st->ve_max);
    printf("plant_test %s ve_eq27_err_rel_sample %.3e\n", tag, st->ve_rel_max);
    printf("plant_test %s ve_eq25_err_mps %.3e\n", tag, st->ve25_err_max);
    printf("plant_test %s genjac_P_err_Ns %.3e\n", tag, st->gj_P_err);
    printf("plant_test %s genjac_L_err_Nms %.3e\n", tag, st->gj_L_err);
    printf("plant_test %s r0_err_eq5_m %.3e\n", tag, st->r0_err_eq5);
    printf("plant_test %s r0_err_eq8_m %.3e\n", tag, st->r0_err_eq8);
    printf("plant_test %s theta_dev_rad %.3e\n", tag, st->theta_dev);
    printf("plant_test %s ke_max_J %.3e\n", tag, st->ke_max);
    printf("plant_test %s ke_work_err_J %.3e\n", tag, st->ke_work_err);
    printf("plant_test %s projection_dv_max_mps %.3e\n", tag, st->proj_dv_max);
    fflush(stdout);
}

static man_stats_t g_stats; /* filled once per test process by the fixture below */

static void maneuver_setup(void)
{
    run_maneuver(120.0, 10, &g_stats);
    print_stats("maneuver120", &g_stats);
}

/* Free-floating physics: no external force, so the centroid and the linear
 * momentum stay put; the angular momentum drifts only by ODE's first-order
 * integration error. */
START_TEST(test_conservation)
{
    const man_stats_t *st = &g_stats;
    ck_assert_msg(st->theta_dev > 0.3, "the arm barely moved (%g rad)", st->theta_dev);
    ck_assert_msg(st->com_drift < 1e-9, "CoM drift %g m", st->com_drift);
    ck_assert_msg(st->p_lin_max < 1e-9, "linear momentum %g N s", st->p_lin_max);
    /* Bound: 1e-4 of the largest angular momentum of one body (measured 7e-6, docs/PLANT.md). */
    ck_assert_msg(st->h_drift < 1e-4 * st->h_link_max, "angular momentum drift %g N m s vs link %g N m s", st->h_drift,
                  st->h_link_max);
    /* The kinetic energy changes only by the joint torques' work (to the trapezoid rule's accuracy). */
    ck_assert_msg(st->ke_work_err < 1e-3 * st->ke_max, "KE - work %g J vs KE %g J", st->ke_work_err, st->ke_max);
}
END_TEST

/* A mass change ([mass_change], plant_set_mass_change()) over 12 seeded
 * cases, steps and ramps, propellant used and payload taken on, while the
 * arm moves: the carrier's mass follows hil_scn_m0_at() step by step, and
 * the system's linear momentum changes only by the mass that left or
 * joined at the carrier's velocity: p(t) = sum over steps of dm_k v0_k
 * (zero at the start; v0 ODE's own, which the step keeps), computed by the test from the states between
 * steps, against the plant's own sum of m_i v_i. */
START_TEST(test_mass_change_momentum)
{
    hil_robot_t r;
    table1_robot(&r);
    plant_init_t in;
    default_init(&in);
    uint64_t seed = 0x5eedULL;
    for (int k = 0; k < 12; k++) {
        seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
        double u1 = (double)(seed >> 11) * 0x1.0p-53;
        seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
        double u2 = (double)(seed >> 11) * 0x1.0p-53;
        hil_scn_mass_change_t mc = {.start = 0.5 + 2.0 * u1,
                                    .duration = k % 3 == 0 ? 0.0 : 0.2 + 3.0 * u2,
                                    .dm0 = (k % 2 ? -1.0 : 1.0) * (50.0 + 300.0 * u2)};
        plant_t *p = make_plant(&r, &in);
        ck_assert_int_eq(plant_set_mass_change(p, &mc), PLANT_OK);
        hil_vec3_t p_exp = hil_v3_zero();
        double m_prev = plant_carrier_mass(p), p_scale = 0.0;
        for (int step = 0; step < 6000; step++) {
            plant_state_t s;
            plant_get_state(p, &s);
            double tau[HIL_NJ];
            servo_torques(&s, (double)plant_time_us(p) * 1e-6, tau);
            ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
            plant_body_t b0;
            plant_get_body_ode(p, 0, &b0);
            double t_step = (double)plant_time_us(p) * 1e-6;
            plant_step(p);
            double m_now = plant_carrier_mass(p);
            ck_assert_double_eq_tol(m_now, hil_scn_m0_at(648.0, &mc, t_step), 1e-9);
            p_exp = hil_v3_axpy(p_exp, m_now - m_prev, b0.v_I);
            p_scale = fmax(p_scale, 648.0 * hil_v3_norm(b0.v_I));
            m_prev = m_now;
        }
        plant_state_t s;
        plant_get_state(p, &s);
        ck_assert_double_eq_tol(plant_carrier_mass(p), 648.0 + mc.dm0, 1e-9);
        ck_assert_msg(hil_v3_norm(hil_v3_sub(s.p_lin_I, p_exp)) < 1e-9 * p_scale + 1e-12,
                      "case %d: momentum %g %g %g, expected %g %g %g", k, s.p_lin_I.x, s.p_lin_I.y, s.p_lin_I.z,
                      p_exp.x, p_exp.y, p_exp.z);
        ck_assert_double_gt(hil_v3_norm(p_exp), 0.0); /* the carrier moved while its mass changed */
        plant_destroy(p);
    }
    hil_scn_mass_change_t bad = {.start = 1, .duration = 0, .dm0 = -648.0};
    plant_t *p = make_plant(&r, &in);
    ck_assert_int_eq(plant_set_mass_change(p, &bad), PLANT_EINVAL);
    plant_destroy(p);
}
END_TEST

/* ODE against the paper's kinematics: two independent implementations. */
START_TEST(test_eq27)
{
    const man_stats_t *st = &g_stats;
    ck_assert_msg(st->ve_max > 0.01, "the end-effector barely moved (%g m/s)", st->ve_max);
    ck_assert_msg(st->ve_err_max < 1e-6 * st->ve_max, "Eq. 27 vs plant: %g m/s of %g m/s", st->ve_err_max, st->ve_max);
    ck_assert_msg(st->ve_rel_max < 1e-6, "Eq. 27 vs plant: %g relative", st->ve_rel_max);
    ck_assert_msg(st->ve25_err_max < 1e-6 * st->ve_max, "Eq. 25 vs plant: %g m/s", st->ve25_err_max);
}
END_TEST

/* hil_genjac rebuilds the bodies from (q_IB, r0, theta) and the velocities
 * from (v0, omega0, theta_dot): it differs from ODE's body sums by the
 * joints' residual separation (~1e-10 m), i.e. ~1e-8 of one link's momentum. */
START_TEST(test_genjac_momentum)
{
    const man_stats_t *st = &g_stats;
    ck_assert_msg(st->gj_P_err < 1e-6 * st->p_link_max, "genjac P vs plant: %g N s (link %g N s)", st->gj_P_err,
                  st->p_link_max);
    ck_assert_msg(st->gj_L_err < 1e-6 * st->h_link_max, "genjac L vs plant: %g N m s (link %g N m s)", st->gj_L_err,
                  st->h_link_max);
}
END_TEST

START_TEST(test_r0_eq5)
{
    const man_stats_t *st = &g_stats;
    ck_assert_msg(st->r0_err_eq5 < 1e-9, "Eq. 5 r0 vs plant: %g m", st->r0_err_eq5);
    ck_assert_msg(st->r0_err_eq8 < 1e-9, "Eq. 8 r0 vs plant: %g m", st->r0_err_eq8);
}
END_TEST

/* ---- conventions ----------------------------------------------------------- */

/* After plant_create, ODE's bodies sit where the model puts them, the hinge
 * angles read back as theta, and a positive torque turns link i positively
 * about k_i relative to link i-1. */
START_TEST(test_conventions)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    plant_t *p = make_plant(&r, &in);
    plant_state_t s;
    plant_get_state(p, &s);
    for (int i = 0; i < HIL_NJ; i++) {
        ck_assert_double_eq_tol(s.theta[i], THETA0[i], 1e-12);
        ck_assert_double_eq_tol(s.theta_dot[i], 0.0, 1e-12);
    }
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&r, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin), 0);
    for (int i = 0; i < NB; i++) {
        plant_body_t b;
        plant_get_body(p, i, &b);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(b.r_I, kin.r[i])), 1e-12);
        ck_assert_double_le(hil_m3_norm(hil_m3_sub(hil_quat_to_mat3(b.q_I), kin.R[i])), 1e-12);
    }
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(s.pe_I, kin.P_e)), 1e-12);

    /* +1 N m on each joint in turn, from rest: theta_dot_i > 0, and it equals
     * (omega_i - omega_(i-1)) . k_i measured on ODE's bodies. */
    for (int j = 0; j < HIL_NJ; j++) {
        plant_t *q = make_plant(&r, &in);
        double tau[HIL_NJ] = {0};
        tau[j] = 1.0;
        plant_set_torques(q, tau);
        plant_advance_to(q, 100000);
        plant_state_t sq;
        plant_get_state(q, &sq);
        ck_assert_msg(sq.theta_dot[j] > 0.0, "joint %d: +tau gives theta_dot %g", j + 1, sq.theta_dot[j]);
        ck_assert_msg(sq.theta[j] > THETA0[j], "joint %d: +tau gives theta %g", j + 1, sq.theta[j]);
        ck_assert_double_eq(sq.tau[j], 1.0);
        plant_body_t bp, bc;
        plant_get_body(q, j, &bp);
        plant_get_body(q, j + 1, &bc);
        hil_vec3_t k_I = hil_quat_rotate(bp.q_I, r.k[j + 1]);
        double rel = hil_v3_dot(hil_v3_sub(bc.omega_I, bp.omega_I), k_I);
        ck_assert_double_eq_tol(rel, sq.theta_dot[j], 1e-12);
        /* the angle itself from the two attitudes: R_(i-1)^T R_i = Rot(k_i, theta_i) */
        hil_quat_t q_rel = hil_quat_mul(hil_quat_conj(bp.q_I), bc.q_I);
        hil_vec3_t phi = hil_quat_log(q_rel);
        ck_assert_double_eq_tol(hil_v3_dot(phi, r.k[j + 1]), sq.theta[j], 1e-9);
        plant_destroy(q);
    }
    plant_destroy(p);
}
END_TEST

/* theta stays continuous through +-pi (ODE's hinge angle wraps). */
START_TEST(test_theta_unwrap)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    for (int i = 0; i < HIL_NJ; i++)
        r.theta_min[i] = r.theta_max[i] = 0.0; /* no limit check */
    default_init(&in);
    in.theta[5] = 3.0;
    in.theta_dot[5] = 1.0;
    plant_t *p = make_plant(&r, &in);
    plant_state_t s;
    plant_get_state(p, &s);
    ck_assert_double_eq_tol(s.theta[5], 3.0, 1e-12);
    plant_advance_to(p, 1000000);
    plant_get_state(p, &s);
    ck_assert_msg(s.theta[5] > 3.5 && s.theta[5] < 4.5, "theta_6 = %g after passing pi", s.theta[5]);
    plant_destroy(p);
}
END_TEST

/* Initial rates: the carrier turning and joints moving, with the linear
 * momentum zeroed by the plant. */
START_TEST(test_initial_rates)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    in.omega0_B = hil_v3(0.01, -0.02, 0.005);
    for (int i = 0; i < HIL_NJ; i++)
        in.theta_dot[i] = 0.02 * (i + 1) * (i % 2 ? -1 : 1);
    plant_t *p = make_plant(&r, &in);
    plant_state_t s;
    plant_get_state(p, &s);
    ck_assert_double_le(hil_v3_norm(s.p_lin_I), 1e-12);
    hil_vec3_t w_B = s.omega0_B;
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(w_B, in.omega0_B)), 1e-12);
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq_tol(s.theta_dot[i], in.theta_dot[i], 1e-12);
    /* the base velocity is what momentum conservation gives (genjac, P = 0, L as measured) */
    hil_gj_state_t g = gj_state(&s);
    hil_vec3_t v0, w0;
    ck_assert_int_eq(hil_gj_base_twist(&r, &g, hil_v3_zero(), s.h_ang_I, &v0, &w0), 0);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(v0, s.v0_I)), 1e-9);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(w0, s.omega0_I)), 1e-9);
    plant_destroy(p);
}
END_TEST

/* ---- time and repeatability -------------------------------------------------- */

START_TEST(test_advance_exact)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    plant_t *p = make_plant(&r, &in);
    ck_assert_int_eq(plant_dt_us(p), 1000);
    ck_assert_int_eq(plant_advance_to(p, 1234567), PLANT_OK);
    ck_assert_int_eq(plant_time_us(p), 1234567);
    plant_state_t s;
    plant_get_state(p, &s);
    ck_assert_int_eq(s.t_us, 1234567);
    ck_assert_int_eq(plant_advance_to(p, 1234567), PLANT_OK); /* no-op */
    ck_assert_int_eq(plant_time_us(p), 1234567);
    ck_assert_int_eq(plant_advance_to(p, 1000000), PLANT_EINVAL); /* the past */
    ck_assert_int_eq(plant_advance_to(p, 3000000), PLANT_OK);
    ck_assert_int_eq(plant_time_us(p), 3000000);
    plant_step(p);
    ck_assert_int_eq(plant_time_us(p), 3001000);
    double bad[HIL_NJ] = {0, 0, NAN, 0, 0, 0};
    ck_assert_int_eq(plant_set_torques(p, bad), PLANT_EINVAL);
    plant_destroy(p);
}
END_TEST

static void run_fixed(plant_state_t *out)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    in.omega0_B = hil_v3(0.001, 0.002, -0.003);
    plant_t *p = make_plant(&r, &in);
    plant_state_t s;
    for (int k = 0; k < 200; k++) {
        plant_get_state(p, &s);
        double tau[HIL_NJ];
        servo_torques(&s, k * 0.025, tau);
        plant_set_torques(p, tau);
        plant_advance_to(p, (int64_t)(k + 1) * 25000 + (k % 3) * 137); /* also off the 1 ms grid */
    }
    plant_get_state(p, out);
    plant_destroy(p);
}

START_TEST(test_repeatable)
{
    plant_state_t a, b;
    run_fixed(&a);
    run_fixed(&b);
    ck_assert_int_eq(a.t_us, 200 * 25000 + (199 % 3) * 137);
    ck_assert_msg(memcmp(&a, &b, sizeof(a)) == 0, "two runs with the same inputs differ");
}
END_TEST

/* The target is a free body: no force, so its centroid moves uniformly. */
START_TEST(test_target_free)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    plant_t *p = make_plant(&r, &in);
    plant_advance_to(p, 60000000);
    plant_state_t s;
    plant_get_state(p, &s);
    hil_vec3_t expect = hil_v3_axpy(in.rt_I, 60.0, in.vt_I);
    /* round-off of 60000 position updates of ~3 m */
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(s.rt_I, expect)), 1e-10);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(s.vt_I, in.vt_I)), 1e-15);
    /* its angular momentum I_I omega stays (to ODE's integration accuracy) */
    hil_mat3_t R0 = hil_quat_to_mat3(in.q_IT), R = hil_quat_to_mat3(s.q_IT);
    hil_vec3_t L0 = hil_m3_mul_v(R0, hil_m3_mul_v(in.I_t_T, hil_m3_tmul_v(R0, in.omegat_I)));
    hil_vec3_t L = hil_m3_mul_v(R, hil_m3_mul_v(in.I_t_T, hil_m3_tmul_v(R, s.omegat_I)));
    double rel = hil_v3_norm(hil_v3_sub(L, L0)) / hil_v3_norm(L0);
    printf("plant_test target_60s L_rel_drift %.3e\n", rel);
    ck_assert_double_le(rel, 1e-4);
    plant_destroy(p);
}
END_TEST

START_TEST(test_bad_input)
{
    hil_robot_t r;
    plant_init_t in;
    table1_robot(&r);
    default_init(&in);
    GError *err = NULL;
    ck_assert_ptr_null(plant_create(&r, &in, 0.0015005, &err));
    ck_assert_ptr_nonnull(err);
    g_clear_error(&err);
    in.theta[2] = 3.1; /* beyond the joint limit */
    ck_assert_ptr_null(plant_create(&r, &in, 0.001, &err));
    ck_assert_ptr_nonnull(strstr(err->message, "theta_3"));
    g_clear_error(&err);
    default_init(&in);
    r.I[4] = hil_m3_diag(1.0, 0.1, 0.1); /* violates the triangle inequality */
    ck_assert_ptr_null(plant_create(&r, &in, 0.001, &err));
    ck_assert_int_eq(err->code, PLANT_EODE);
    g_clear_error(&err);
    table1_robot(&r);
    in.m_t = -1.0;
    ck_assert_ptr_null(plant_create(&r, &in, 0.001, &err));
    g_clear_error(&err);
}
END_TEST

/* ---- the shipped config files ------------------------------------------------ */

static char *root_path(const char *rel)
{
    const char *root = getenv("HIL_ROOT");
    return g_build_filename(root ? root : ".", rel, NULL);
}

START_TEST(test_paper_scenario)
{
    char *rp = root_path("config/robot/table1.ini"), *sp = root_path("config/scenario/paper.ini");
    hil_robot_t r;
    plant_scenario_t scn;
    GError *err = NULL;
    ck_assert_msg(hil_robot_load(rp, &r, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(plant_scenario_load(sp, &scn, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_double_eq(scn.m0_true, 648.0);
    ck_assert_double_eq(scn.m0_nom, 680.0);
    ck_assert_double_eq_tol(scn.b0_true_B.x, 0.539, 1e-15);
    ck_assert_double_eq_tol(scn.b0_nom_B.z, 0.8, 1e-15);
    /* the paper's carrier inertia is Table 1's, the robot file's */
    ck_assert_mem_eq(&scn.I0_true_B, &r.I[0], sizeof r.I[0]);
    plant_scenario_set_carrier(&scn, &r);
    plant_t *p = plant_create(&r, &scn.init, scn.dt, &err);
    ck_assert_msg(p != NULL, "%s", err ? err->message : "?");
    plant_state_t s;
    plant_get_state(p, &s);
    /* G (capture point) 0.3 .. 0.6 m from the initial end-effector */
    hil_vec3_t G_I = hil_v3_add(s.rt_I, hil_quat_rotate(s.q_IT, scn.p_TG));
    double d = hil_v3_norm(hil_v3_sub(G_I, s.pe_I));
    printf("plant_test paper_scenario ee_to_G_m %.4f\n", d);
    ck_assert_double_ge(d, 0.3);
    ck_assert_double_le(d, 0.6);
    /* a non-singular initial pose */
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(&r, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin), 0);
    double J[6 * HIL_NJ];
    hil_model_eq36(&kin, hil_robot_gamma(&r), kin.b[0], J, NULL);
    hil_model_ik_info_t info;
    double thd[HIL_NJ];
    ck_assert_int_eq(hil_model_ik(&kin, hil_robot_gamma(&r), kin.b[0], hil_v3(0.01, 0, 0), hil_v3_zero(), hil_v3_zero(),
                                  NULL, thd, &info),
                     0);
    printf("plant_test paper_scenario sigma_min %.4f manipulability %.4e\n", info.sigma_min, info.manipulability);
    ck_assert_double_ge(info.sigma_min, 0.05);
    plant_destroy(p);
    g_free(rp);
    g_free(sp);
}
END_TEST

static char *write_tmp(const char *text)
{
    char *path = g_strdup("/tmp/test_plant_XXXXXX.ini");
    int fd = g_mkstemp(path);
    ck_assert_int_ge(fd, 0);
    ck_assert(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
    close(fd);
    return path;
}

/* The carrier of a scenario whose [truth] is not Table 1's (200 kg, an
 * anisotropic inertia): the plant's carrier has the scenario's mass
 * properties, and the arm's reaction turns it as the angular-momentum
 * balance with the scenario's inertia says. The system starts at rest, so
 * h = R I0 R^T omega0 + m0 (r0 - r_g) x v0 + (the links' h about r_g) = 0:
 * the carrier's rate solved from it with the scenario's inertia and the
 * links' states (plant_get_body, the robot file's link inertias) is the
 * plant's; solved with Table 1's 198 kg m^2 it is not. */
START_TEST(test_scenario_carrier_inertia)
{
    char *rp = root_path("config/robot/table1.ini"), *sp = root_path("config/scenario/paper.ini");
    char *text = NULL;
    ck_assert(g_file_get_contents(sp, &text, NULL, NULL));
    GString *g = g_string_new(text);
    ck_assert_int_eq(g_string_replace(g, "\nm0 = 648\n", "\nm0 = 200\n", 0), 1);
    ck_assert_int_eq(g_string_replace(g, "\ninertia = 198; 198; 198\n", "\ninertia = 45; 70; 105\n", 0), 1);
    char *tp = write_tmp(g->str);
    g_string_free(g, TRUE);
    hil_robot_t r;
    plant_scenario_t scn;
    GError *err = NULL;
    ck_assert_msg(hil_robot_load(rp, &r, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(plant_scenario_load(tp, &scn, &err) == 0, "%s", err ? err->message : "?");
    const hil_mat3_t I_scn = hil_m3_diag(45, 70, 105), I_table1 = r.I[0];
    ck_assert_mem_eq(&scn.I0_true_B, &I_scn, sizeof I_scn);
    plant_scenario_set_carrier(&scn, &r);
    ck_assert_mem_eq(&r.I[0], &I_scn, sizeof I_scn);
    ck_assert(r.m[0] == 200.0 && r.b[0].x == scn.b0_true_B.x && r.b[0].z == scn.b0_true_B.z);
    plant_t *p = plant_create(&r, &scn.init, scn.dt, &err);
    ck_assert_msg(p != NULL, "%s", err ? err->message : "?");
    ck_assert_mem_eq(&plant_robot(p)->I[0], &I_scn, sizeof I_scn);

    /* spin the arm: every joint driven, joint 1 (about z_B) the hardest */
    const double tau[HIL_NJ] = {3.0, -2.0, 1.5, 0.4, -0.3, 0.2};
    ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
    double err_scn = 0.0, err_t1 = 0.0, w_max = 0.0;
    for (int k = 1; k <= 4; k++) {
        ck_assert_int_eq(plant_advance_to(p, k * 500000), PLANT_OK); /* 0.5 .. 2 s */
        plant_state_t s;
        plant_get_state(p, &s);
        hil_vec3_t h_rest = hil_v3_zero(); /* links 1..6 and the carrier's translation */
        for (int i = 1; i < NB; i++) {
            plant_body_t b;
            plant_get_body(p, i, &b);
            h_rest = hil_v3_add(h_rest, body_h(&r, i, &b, s.com_I));
        }
        plant_body_t b0;
        plant_get_body(p, 0, &b0);
        h_rest = hil_v3_add(h_rest, hil_v3_cross(hil_v3_sub(b0.r_I, s.com_I), hil_v3_scale(b0.v_I, r.m[0])));
        hil_mat3_t R = hil_quat_to_mat3(b0.q_I);
        /* omega0 = -(R I0 R^T)^-1 h_rest = -R I0^-1 R^T h_rest, I0 diagonal */
        hil_vec3_t hB = hil_m3_tmul_v(R, h_rest), w_scn, w_t1;
        w_scn = hil_m3_mul_v(R, hil_v3(-hB.x / I_scn.m[0][0], -hB.y / I_scn.m[1][1], -hB.z / I_scn.m[2][2]));
        w_t1 = hil_m3_mul_v(R, hil_v3(-hB.x / I_table1.m[0][0], -hB.y / I_table1.m[1][1], -hB.z / I_table1.m[2][2]));
        w_max = fmax(w_max, hil_v3_norm(b0.omega_I));
        err_scn = fmax(err_scn, hil_v3_norm(hil_v3_sub(w_scn, b0.omega_I)));
        err_t1 = fmax(err_t1, hil_v3_norm(hil_v3_sub(w_t1, b0.omega_I)));
    }
    printf("plant_test scenario_inertia omega0_max_radps %.4e balance_err_scenario %.3e table1 %.3e\n", w_max, err_scn,
           err_t1);
    ck_assert_msg(w_max > 1e-3, "the carrier barely turned (%g rad/s)", w_max);
    ck_assert_msg(err_scn < 1e-3 * w_max, "carrier rate off the balance with the scenario's inertia: %g rad/s",
                  err_scn);
    ck_assert_msg(err_t1 > 0.3 * w_max, "Table 1's inertia fits as well (%g rad/s): the test cannot tell", err_t1);
    plant_destroy(p);
    unlink(tp);
    g_free(tp);
    g_free(text);
    g_free(rp);
    g_free(sp);
}
END_TEST

START_TEST(test_scenario_errors)
{
    char *sp = root_path("config/scenario/paper.ini");
    char *text = NULL;
    ck_assert(g_file_get_contents(sp, &text, NULL, NULL));
    plant_scenario_t scn;
    GError *err = NULL;

    /* an unknown key is an error naming it */
    GString *g = g_string_new(text);
    g_string_replace(g, "[plant]\n", "[plant]\ndtt = 0.001\n", 1);
    char *p1 = write_tmp(g->str);
    ck_assert_int_eq(plant_scenario_load(p1, &scn, &err), -1);
    ck_assert_msg(strstr(err->message, "dtt") != NULL, "%s", err->message);
    printf("plant_test scenario_error %s\n", err->message);
    g_clear_error(&err);

    /* a non-unit quaternion */
    g_string_assign(g, text);
    ck_assert_int_ge(g_string_replace(g, "q_IB = 1; 0; 0; 0", "q_IB = 1; 0; 0.5; 0", 1), 1);
    char *p2 = write_tmp(g->str);
    ck_assert_int_eq(plant_scenario_load(p2, &scn, &err), -1);
    ck_assert_msg(strstr(err->message, "q_IB") != NULL, "%s", err->message);
    printf("plant_test scenario_error %s\n", err->message);
    g_clear_error(&err);

    /* a scenario without the carrier's inertia */
    g_string_assign(g, text);
    ck_assert_int_eq(g_string_replace(g, "inertia = 198; 198; 198\n", "", 1), 1);
    char *p4 = write_tmp(g->str);
    ck_assert_int_eq(plant_scenario_load(p4, &scn, &err), -1);
    ck_assert_msg(strstr(err->message, "[truth] inertia") != NULL, "%s", err->message);
    printf("plant_test scenario_error %s\n", err->message);
    g_clear_error(&err);
    unlink(p4);
    g_free(p4);

    /* a truth rate that is not a whole number of steps */
    g_string_assign(g, text);
    ck_assert_int_ge(g_string_replace(g, "truth_rate_hz = 100", "truth_rate_hz = 300", 1), 1);
    char *p3 = write_tmp(g->str);
    ck_assert_int_eq(plant_scenario_load(p3, &scn, &err), -1);
    ck_assert_msg(strstr(err->message, "truth_rate_hz") != NULL, "%s", err->message);
    printf("plant_test scenario_error %s\n", err->message);
    g_clear_error(&err);

    unlink(p1);
    unlink(p2);
    unlink(p3);
    g_free(p1);
    g_free(p2);
    g_free(p3);
    g_string_free(g, TRUE);
    g_free(text);
    g_free(sp);
}
END_TEST

int main(void)
{
    if (plant_global_init() != PLANT_OK) {
        fprintf(stderr, "test_plant: ODE initialisation failed\n");
        return 1;
    }
    Suite *s = suite_create("plant");

    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_conventions);
    tcase_add_test(tc, test_mass_change_momentum);
    tcase_add_test(tc, test_theta_unwrap);
    tcase_add_test(tc, test_initial_rates);
    tcase_add_test(tc, test_advance_exact);
    tcase_add_test(tc, test_repeatable);
    tcase_add_test(tc, test_target_free);
    tcase_add_test(tc, test_bad_input);
    suite_add_tcase(s, tc);

    /* one 120 s maneuver, shared by the checks of this case */
    TCase *tm = tcase_create("maneuver");
    tcase_set_timeout(tm, 600);
    tcase_add_unchecked_fixture(tm, maneuver_setup, NULL);
    tcase_add_test(tm, test_conservation);
    tcase_add_test(tm, test_eq27);
    tcase_add_test(tm, test_genjac_momentum);
    tcase_add_test(tm, test_r0_eq5);
    suite_add_tcase(s, tm);

    TCase *tf = tcase_create("config");
    tcase_set_timeout(tf, 30);
    tcase_add_test(tf, test_paper_scenario);
    tcase_add_test(tf, test_scenario_errors);
    tcase_add_test(tf, test_scenario_carrier_inertia);
    suite_add_tcase(s, tf);

    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    plant_global_close();
    return nf == 0 ? 0 : 1;
}
