/* Camera-pose plausibility in the controller (issue 20 item 4;
 * controller/ctl_plaus.c, docs/CONTROLLER.md "Pose plausibility"):
 *  - genuine trajectories: 24 seeded runs of 10 s, the arm's joint rates
 *    random smooth profiles within theta_dot_max, the carrier free-floating
 *    (hil_gj_ee_velocity(): momentum conservation, a true carrier of 0.3 to
 *    3 times the nominal mass), the target drifting and turning, the pose
 *    integrated from those velocities at 4 ms and measured at about 4 Hz
 *    with Gaussian noise of the covariance it carries: no pose is ever a
 *    jump (CTL_IN_JUMP);
 *  - forged poses: in every run, one pose moved from the genuine one by
 *    more than the bound plus the genuine step, in position or in rotation,
 *    is a jump; the 0.5 m shift within a frame period is one;
 *  - after a gap (8 s without a pose while the arm moves) the genuine pose
 *    is taken again: the bound grows with the time since the last accepted
 *    pose; the genuine pose after a rejected forged one is taken;
 *  - tag ids outside the bundle (config/camera/bundle.ini, read with
 *    hil-camera's loader) are CTL_IN_TAG_ID, in a pose or in a message
 *    without one; the bundle's own are taken;
 *  - cross-check: the speed bound of ctl_plaus_rates() is never below the
 *    camera speed hil_gj_ee_velocity() gives the simulated runs. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "camera/camera.h"
#include "common/hil_config.h"
#include "common/hil_genjac.h"
#include "controller/controller.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

typedef struct fixture {
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    camera_bundle_t bundle;
} fixture_t;

static void load_fixture(fixture_t *f)
{
    GError *err = NULL;
    g_autofree char *rp = g_build_filename(tp_root(), "config/robot/table1.ini", NULL);
    g_autofree char *cp = g_build_filename(tp_root(), "config/controller.ini", NULL);
    g_autofree char *fp = g_build_filename(tp_root(), "config/frames.ini", NULL);
    g_autofree char *sp = g_build_filename(tp_root(), "config/scenario/paper.ini", NULL);
    g_autofree char *bp = g_build_filename(tp_root(), "config/camera/bundle.ini", NULL);
    ck_assert_msg(hil_robot_load(rp, &f->robot, &err) == 0, "%s", err ? err->message : "?");
    hil_config_t *cfg = hil_config_load(cp, &err);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_msg(ctl_config_load(cfg, &f->robot, &f->c, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    ck_assert_msg(ctl_frames_load(fp, &f->fr, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(ctl_scenario_load(sp, &f->scn, &err) == 0, "%s", err ? err->message : "?");
    cfg = hil_config_load(bp, &err);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_msg(camera_bundle_load(cfg, &f->bundle, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
}

/* The target of the runs: M at R_TM from its centroid, which drifts at
 * v_t; it turns at w_t. */
#define R_TM 0.6
#define NRUN 24

static ctl_t *make_ctl(const fixture_t *f, double v_t, double w_t)
{
    ctl_t *ctl = ctl_create(&f->robot, &f->c, &f->fr, f->scn.m0_nom, f->scn.b0_nom_B, f->scn.v_t_I);
    ck_assert_ptr_nonnull(ctl);
    ctl_plaus_cfg_t pc = {.enabled = 1, .n_ids = f->bundle.n, .k_sigma = CTL_PLAUS_K_SIGMA};
    for (int i = 0; i < f->bundle.n; i++)
        pc.ids[i] = f->bundle.tag[i].id;
    pc.v_target = v_t + w_t * R_TM;
    pc.w_target = w_t;
    ctl_plaus_configure(ctl, &pc);
    return ctl;
}

static hil_vec3_t gauss3(double s)
{
    /* sum of 12 uniforms in [-1, 1): variance 4, so / 2 is unit */
    double g[3];
    for (int k = 0; k < 3; k++) {
        double a = 0;
        for (int j = 0; j < 12; j++)
            a += rnd();
        g[k] = 0.5 * a * s;
    }
    return hil_v3(g[0], g[1], g[2]);
}

/* One simulated run: the truth carrier, joint-rate profile, target. */
typedef struct sim {
    hil_robot_t truth;
    hil_gj_state_t st;
    double amp[HIL_NJ], freq[HIL_NJ], phase[HIL_NJ];
    hil_vec3_t r_C, r_T, v_t, w_t;
    hil_quat_t q_IC, q_IT;
    double t;
    double v_max_seen, w_max_seen; /* camera speed and rate from hil_gj_ee_velocity() */
} sim_t;

static void sim_rates(sim_t *s)
{
    for (int i = 0; i < HIL_NJ; i++)
        s->st.theta_dot[i] = s->truth.theta_dot_max[i] * s->amp[i] * sin(s->freq[i] * s->t + s->phase[i]);
}

static void sim_init(sim_t *s, const fixture_t *f)
{
    memset(s, 0, sizeof *s);
    s->truth = f->robot;
    double scale = exp(log(0.3) + (rnd() + 1) * 0.5 * log(10.0)); /* 0.3 .. 3 */
    hil_robot_set_base_scaled(&s->truth, f->scn.m0_nom * scale, f->scn.b0_nom_B);
    s->st.q_IB = hil_quat(1, 0, 0, 0);
    for (int i = 0; i < HIL_NJ; i++) {
        s->st.theta[i] = f->scn.theta[i];
        s->amp[i] = (rnd() + 1) * 0.5;        /* 0 .. 1 of the limit */
        s->freq[i] = 0.2 + (rnd() + 1) * 0.9; /* rad/s */
        s->phase[i] = M_PI * rnd();
    }
    sim_rates(s);
    s->q_IC = hil_quat_normalize(hil_quat(rnd(), rnd(), rnd(), rnd()));
    s->q_IT = hil_quat_normalize(hil_quat(rnd(), rnd(), rnd(), rnd()));
    s->v_t = hil_v3_scale(hil_v3_normalize(hil_v3(rnd(), rnd(), rnd())), 0.005 * (rnd() + 1) * 0.5);
    s->w_t = hil_v3_scale(hil_v3_normalize(hil_v3(rnd(), rnd(), rnd())), 0.01 * (rnd() + 1) * 0.5);
    /* M 0.5 .. 0.9 m ahead of the camera */
    hil_vec3_t r_M =
        hil_v3_add(s->r_C, hil_quat_rotate(s->q_IC, hil_v3(0.05 * rnd(), 0.05 * rnd(), 0.7 + 0.2 * rnd())));
    s->r_T = hil_v3_sub(r_M, hil_quat_rotate(s->q_IT, hil_v3(R_TM, 0, 0)));
}

static void sim_step(sim_t *s, const fixture_t *f, double h)
{
    hil_vec3_t v_e, w_e, v0, w0;
    ck_assert_int_eq(hil_gj_ee_velocity(&s->truth, &s->st, hil_v3_zero(), hil_v3_zero(), &v_e, &w_e, &v0, &w0), 0);
    /* C at p_EC (in E) from E: v_C = v_E + omega_E x (R_IE p_EC), R_IE = R_IC R_EC^T */
    hil_vec3_t r_EC_I = hil_quat_rotate(s->q_IC, hil_m3_tmul_v(f->fr.T_EC.R, f->fr.T_EC.p));
    hil_vec3_t v_c = hil_v3_add(v_e, hil_v3_cross(w_e, r_EC_I));
    s->v_max_seen = fmax(s->v_max_seen, hil_v3_norm(v_c));
    s->w_max_seen = fmax(s->w_max_seen, hil_v3_norm(w_e));
    s->r_C = hil_v3_add(s->r_C, hil_v3_scale(v_c, h));
    s->q_IC = hil_quat_normalize(hil_quat_mul(hil_quat_exp(hil_v3_scale(w_e, h)), s->q_IC));
    s->st.q_IB = hil_quat_normalize(hil_quat_mul(hil_quat_exp(hil_v3_scale(w0, h)), s->st.q_IB));
    for (int i = 0; i < HIL_NJ; i++)
        s->st.theta[i] += s->st.theta_dot[i] * h;
    s->r_T = hil_v3_add(s->r_T, hil_v3_scale(s->v_t, h));
    s->q_IT = hil_quat_normalize(hil_quat_mul(hil_quat_exp(hil_v3_scale(s->w_t, h)), s->q_IT));
    s->t += h;
    sim_rates(s);
}

/* The true relative pose of M in C. */
static void sim_pose(const sim_t *s, hil_vec3_t *p_CM, hil_quat_t *q_CM)
{
    hil_vec3_t r_M = hil_v3_add(s->r_T, hil_quat_rotate(s->q_IT, hil_v3(R_TM, 0, 0)));
    *p_CM = hil_quat_rotate(hil_quat_conj(s->q_IC), hil_v3_sub(r_M, s->r_C));
    *q_CM = hil_quat_normalize(hil_quat_mul(hil_quat_conj(s->q_IC), s->q_IT));
}

static int64_t us(double t) { return (int64_t)llround(t * 1e6); }

/* A measured pose: the truth with noise of cov (diagonal sigma_r, sigma_p). */
static void measure(const sim_t *s, double sig_r, double sig_p, hil_vec3_t *p, hil_quat_t *q, double *cov)
{
    sim_pose(s, p, q);
    *p = hil_v3_add(*p, gauss3(sig_p));
    /* phi_C left in C: q_CM' = exp(phi) q_CM */
    *q = hil_quat_normalize(hil_quat_mul(hil_quat_exp(gauss3(sig_r)), *q));
    memset(cov, 0, 36 * sizeof *cov);
    for (int k = 0; k < 3; k++) {
        cov[k * 6 + k] = sig_r * sig_r;
        cov[(k + 3) * 6 + k + 3] = sig_p * sig_p;
    }
}

START_TEST(genuine_never_jump_forged_always)
{
    fixture_t f;
    load_fixture(&f);
    rng_seed(2020);
    const double h = 0.004, exposure = 0.01;
    int n_pose = 0, n_jump = 0, n_forged = 0, n_forged_caught = 0, n_gap = 0;
    double v_bound_min = INFINITY, v_seen_max = 0, w_seen_max = 0, w_bound_min = INFINITY;
    for (int run = 0; run < NRUN; run++) {
        sim_t s;
        sim_init(&s, &f);
        ctl_t *ctl = make_ctl(&f, 0.005, 0.01);
        const double sig_p = 0.0005 * (1 + 4 * (rnd() + 1) * 0.5), sig_r = 0.001 * (1 + 4 * (rnd() + 1) * 0.5);
        double next_joint = 0, next_cam = 0.25 + 0.02 * rnd();
        int forged_at = 10 + (int)((rnd() + 1) * 10); /* a pose number 10..30 */
        int k = 0, after_gap = 0;
        while (s.t < 18.0) {
            if (s.t >= next_joint) {
                ck_assert_int_eq(ctl_set_joints(ctl, us(s.t), us(s.t), s.st.theta, s.st.theta_dot), CTL_IN_OK);
                double v, w;
                ck_assert_int_eq(ctl_plaus_rates(&f.robot, f.scn.m0_nom, f.scn.b0_nom_B, &f.fr, s.st.theta, &v, &w), 0);
                v_bound_min = fmin(v_bound_min, v);
                w_bound_min = fmin(w_bound_min, w);
                next_joint += 0.025;
            }
            int in_gap = s.t > 9.0 && s.t < 17.0; /* 8 s without a pose */
            if (s.t >= next_cam && !in_gap) {
                hil_vec3_t p;
                hil_quat_t q;
                double cov[36];
                measure(&s, sig_r, sig_p, &p, &q, cov);
                ctl_camera_in_t in = {
                    .utime = us(s.t), .ok = 1, .p_CM = p, .q_CM = q, .cov = cov, .exposure_s = exposure};
                int64_t now = us(s.t) + 50000;
                if (k == forged_at) {
                    /* forged first, then the genuine one of the same time */
                    ctl_plaus_why_t why;
                    ck_assert_int_eq(ctl_plaus_check(ctl, &in, &why), CTL_IN_OK);
                    ctl_camera_in_t fake = in;
                    fake.utime -= 1000; /* an earlier stamp: it comes first */
                    hil_vec3_t d = hil_v3_normalize(hil_v3(rnd(), rnd(), rnd()));
                    if (run % 2)
                        fake.p_CM = hil_v3_add(p, hil_v3_scale(d, why.dp_max + why.dp + 1e-4));
                    else
                        fake.q_CM = hil_quat_normalize(
                            hil_quat_mul(hil_quat_exp(hil_v3_scale(d, why.dphi_max + why.dphi + 1e-4)), q));
                    n_forged++;
                    n_forged_caught += ctl_set_camera_in(ctl, now, &fake) == CTL_IN_JUMP;
                    /* the forged pose: 0.5 m off, within a frame period */
                    fake = in;
                    fake.utime -= 500;
                    fake.p_CM = hil_v3_add(p, hil_v3_scale(d, 0.5));
                    n_forged++;
                    n_forged_caught += ctl_set_camera_in(ctl, now, &fake) == CTL_IN_JUMP;
                }
                ctl_input_t r = ctl_set_camera_in(ctl, now, &in);
                ck_assert_msg(r == CTL_IN_OK || r == CTL_IN_RANGE, "run %d pose %d: %d", run, k, (int)r);
                if (r == CTL_IN_JUMP) /* not reached: kept for the count */
                    n_jump++;
                if (s.t > 17.0 && !after_gap) {
                    after_gap = 1;
                    n_gap += r == CTL_IN_OK; /* the first pose after the gap, taken */
                }
                n_pose += r == CTL_IN_OK;
                k++;
                next_cam += 0.25 + 0.02 * rnd();
            }
            if (in_gap)
                next_cam = 17.0 + 0.02 * (rnd() + 1);
            sim_step(&s, &f, h);
        }
        v_seen_max = fmax(v_seen_max, s.v_max_seen);
        w_seen_max = fmax(w_seen_max, s.w_max_seen);
        ctl_destroy(ctl);
    }
    printf("plaus: %d genuine poses taken, %d jumps; forged %d caught of %d; %d re-acquired after the 8 s gap; "
           "camera speed seen %.3f m/s (bound at least %.3f), rate %.3f rad/s (bound at least %.3f)\n",
           n_pose, n_jump, n_forged_caught, n_forged, n_gap, v_seen_max, v_bound_min, w_seen_max, w_bound_min);
    ck_assert_int_eq(n_jump, 0);
    ck_assert_int_ge(n_pose, NRUN * 35); /* of about 40 a run: most in range, so the property is tested */
    ck_assert_int_eq(n_forged_caught, n_forged);
    ck_assert_int_eq(n_gap, NRUN);
    /* cross-check: the bound from J*'s columns covers the simulated free-floating motion */
    ck_assert_double_le(v_seen_max, v_bound_min);
    ck_assert_double_le(w_seen_max, w_bound_min);
}
END_TEST

START_TEST(bound_grows_with_time)
{
    /* monotonic in t, from 0; v t at least; exponential in w */
    rng_seed(11);
    for (int i = 0; i < 1000; i++) {
        double v = (rnd() + 1), w = (rnd() + 1), p = (rnd() + 1) * 2, t1 = (rnd() + 1) * 5, t2 = t1 + (rnd() + 1);
        double a1, b1, a2, b2;
        ctl_plaus_bound(v, w, p, t1, &a1, &b1);
        ctl_plaus_bound(v, w, p, t2, &a2, &b2);
        ck_assert_msg(a2 > a1 && b2 > b1 && a1 >= v * t1 && fabs(b1 - w * t1) < 1e-12,
                      "v %g w %g p %g t %g %g: %g %g %g %g", v, w, p, t1, t2, a1, a2, b1, b2);
    }
    double a, b;
    ctl_plaus_bound(0.5, 0.0, 1.0, 2.0, &a, &b);
    ck_assert_double_eq_tol(a, 1.0, 1e-12);
}
END_TEST

START_TEST(tag_ids_outside_the_bundle)
{
    fixture_t f;
    load_fixture(&f);
    ctl_t *ctl = make_ctl(&f, 0.005, 0.0);
    rng_seed(7);
    double th[HIL_NJ] = {0}, thd[HIL_NJ] = {0};
    memcpy(th, f.scn.theta, sizeof th);
    ck_assert_int_eq(ctl_set_joints(ctl, 0, 0, th, thd), CTL_IN_OK);
    double cov[36] = {0};
    for (int k = 0; k < 6; k++)
        cov[k * 6 + k] = 1e-6;
    int64_t t = 100000;
    for (int i = 0; i < 500; i++, t += 250000) {
        int32_t ids[6];
        int n = 1 + (int)((rnd() + 1) * 2.5), foreign = 0;
        for (int j = 0; j < n; j++) {
            if (rnd() < -0.6) {
                ids[j] = 5 + (int)((rnd() + 1) * 5000); /* 5.. : tag36h11 ids the bundle (0..4) has not */
                foreign = 1;
            } else {
                ids[j] = f.bundle.tag[(int)((rnd() + 1) * 0.5 * f.bundle.n) % f.bundle.n].id;
            }
        }
        int ok = i % 3 != 0; /* a message without a pose is checked too */
        ctl_camera_in_t in = {.utime = t,
                              .ok = ok,
                              .p_CM = hil_v3(0, 0, 0.8),
                              .q_CM = hil_quat(1, 0, 0, 0),
                              .cov = cov,
                              .exposure_s = 0.01,
                              .n_tags = n,
                              .tag_ids = ids};
        ck_assert_int_eq(ctl_set_joints(ctl, t, t, th, thd), CTL_IN_OK);
        ctl_input_t r = ctl_set_camera_in(ctl, t + 10000, &in);
        ck_assert_int_eq(r, foreign ? CTL_IN_TAG_ID : CTL_IN_OK);
    }
    /* the forged id */
    int32_t bad = 9999;
    ctl_camera_in_t in = {.utime = t,
                          .ok = 1,
                          .p_CM = hil_v3(0, 0, 0.8),
                          .q_CM = hil_quat(1, 0, 0, 0),
                          .cov = cov,
                          .n_tags = 1,
                          .tag_ids = &bad};
    ck_assert_int_eq(ctl_set_camera_in(ctl, t + 10000, &in), CTL_IN_TAG_ID);
    ctl_destroy(ctl);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("plaus");
    TCase *tc = tcase_create("plaus");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, genuine_never_jump_forged_always);
    tcase_add_test(tc, bound_grows_with_time);
    tcase_add_test(tc, tag_ids_outside_the_bundle);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
