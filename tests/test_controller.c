/* The controller core (controller/controller.h), without a bus:
 *  - kinematics calculator (Eq. 28-29) against an independent camera model
 *    (tools/fakecam.h, quaternions) and its own inverse, random poses;
 *  - motion controller (Eq. 33): K e + v_t, limits keep direction;
 *  - inverse kinematics in the loop (Eq. 37): with the true mass properties
 *    the commanded twist is what the generalized Jacobian (hil_genjac.h,
 *    momentum conservation, written apart from hil_model) produces;
 *  - modes: wait, approach, captured after the dwell, safe on stale input,
 *    abort on lost target / lost inputs / implausible estimate / joint
 *    limit / non-finite command, zero rates whenever not commanding;
 *  - input validation by reason;
 *  - the pre-run scenario check: every shipped scenario passes, also with
 *    the true mass properties; the old placement and a far target are
 *    refused; [truth] is never read.
 * And the process: hil-controller counts bad input by reason, keeps
 * running, holds the joints and aborts after the configured time; it never
 * subscribes to truth or rig channels; config errors are one line. */
#include "tests/rig_place.h"
#include "tests/testproc.h"
#include "tests/testrand.h"
#include "tests/testscale.h"

#include <math.h>

#include "common/hil_genjac.h"
#include "common/hil_node.h"
#include "common/hil_rand.h"
#include "controller/controller.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/plant.h"
#include "rig/rig.h"
#include "tools/fakecam.h"

#define DEG (M_PI / 180.0)

static char *root_path(const char *rel) { return g_build_filename(tp_root(), rel, NULL); }

typedef struct fixture {
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
} fixture_t;

static void load_fixture(fixture_t *f, const char *scenario)
{
    GError *err = NULL;
    char *rp = root_path("config/robot/table1.ini"), *cp = root_path("config/controller.ini"),
         *fp = root_path("config/frames.ini"), *sp = root_path(scenario);
    ck_assert_msg(hil_robot_load(rp, &f->robot, &err) == 0, "%s", err ? err->message : "?");
    hil_config_t *cfg = hil_config_load(cp, &err);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_msg(ctl_config_load(cfg, &f->robot, &f->c, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    ck_assert_msg(ctl_frames_load(fp, &f->fr, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(ctl_scenario_load(sp, &f->scn, &err) == 0, "%s", err ? err->message : "?");
    g_free(rp);
    g_free(cp);
    g_free(fp);
    g_free(sp);
}

static hil_quat_t rand_quat(void) { return hil_quat_normalize(hil_quat(rnd(), rnd(), rnd(), rnd())); }

static hil_vec3_t rand_vec(double s) { return hil_v3(s * rnd(), s * rnd(), s * rnd()); }

/* ---- kinematics calculator ------------------------------------------------- */

START_TEST(relative_pose_matches_independent_camera_model)
{
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    fakecam_geom_t g;
    GError *err = NULL;
    char *fp = root_path("config/frames.ini"), *sp = root_path("config/scenario/paper.ini");
    ck_assert_int_eq(fakecam_geom_load(fp, sp, &g, &err), 0);
    rng_seed(11);
    double worst_p = 0.0, worst_a = 0.0, worst_rt = 0.0;
    for (int k = 0; k < 500; k++) {
        hil_quat_t q_IE = rand_quat(), q_IT = rand_quat();
        hil_vec3_t p_IE = rand_vec(2.0), p_IT = rand_vec(2.0);
        /* independent model: quaternions, from the target body T */
        hil_vec3_t p_CM;
        hil_quat_t q_CM;
        fakecam_pose(&g, p_IE, q_IE, p_IT, q_IT, &p_CM, &q_CM);
        /* the controller's: T_EG from the camera, then Eq. 28 */
        hil_vec3_t dP_E, dPhi_E, dP_I, dPhi_I;
        ctl_relative_pose_E(&f.fr, p_CM, q_CM, &dP_E, &dPhi_E);
        hil_mat3_t R_IE = hil_quat_to_mat3(q_IE);
        ctl_relative_pose_I(R_IE, dP_E, dPhi_E, &dP_I, &dPhi_I);
        /* truth: G in I minus E in I; attitude of G relative to E in I */
        hil_quat_t q_IG = hil_quat_mul(q_IT, f.scn.q_TG);
        hil_vec3_t p_IG = hil_v3_add(p_IT, hil_quat_rotate(q_IT, f.scn.p_TG));
        hil_vec3_t dP_true = hil_v3_sub(p_IG, p_IE);
        /* Delta Phi in I is the rotation vector of R_IG R_IE^T */
        hil_vec3_t dPhi_true = hil_quat_log(hil_quat_mul(q_IG, hil_quat_conj(q_IE)));
        worst_p = fmax(worst_p, hil_v3_norm(hil_v3_sub(dP_I, dP_true)));
        if (hil_v3_norm(dPhi_true) < M_PI - 1e-3) /* the axis flips at 180 deg */
            worst_a = fmax(worst_a, hil_v3_norm(hil_v3_sub(dPhi_I, dPhi_true)));
        /* round trip through the controller's ideal camera */
        hil_vec3_t p2;
        hil_quat_t q2;
        ctl_camera_ideal(&f.fr, hil_xform(R_IE, p_IE), hil_xform(hil_quat_to_mat3(q_IG), p_IG), &p2, &q2);
        worst_rt = fmax(worst_rt, hil_v3_norm(hil_v3_sub(p2, p_CM)) + hil_quat_angle_between(q2, q_CM));
    }
    printf("controller_test relative_pose worst_dP %.3g m worst_dPhi %.3g rad round_trip %.3g\n", worst_p, worst_a,
           worst_rt);
    ck_assert_double_lt(worst_p, 1e-12);
    ck_assert_double_lt(worst_a, 1e-9);
    ck_assert_double_lt(worst_rt, 1e-9);
    g_free(fp);
    g_free(sp);
}
END_TEST

START_TEST(capture_pose_gives_zero_error_and_frames_agree_with_docs)
{
    /* At capture E = G: the camera sees M face-on 0.30 m ahead (frames.ini). */
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    hil_xform_t T = hil_xform(hil_quat_to_mat3(rand_quat()), hil_v3(0.3, -1, 2));
    hil_vec3_t p_CM, dP, dPhi;
    hil_quat_t q_CM;
    ctl_camera_ideal(&f.fr, T, T, &p_CM, &q_CM);
    ck_assert_double_eq_tol(p_CM.z, 0.30, 1e-12);
    ck_assert_double_eq_tol(hil_quat_angle_between(q_CM, hil_quat_identity()), 0.0, 1e-9);
    ctl_relative_pose_E(&f.fr, p_CM, q_CM, &dP, &dPhi);
    ck_assert_double_lt(hil_v3_norm(dP) + hil_v3_norm(dPhi), 1e-12);
}
END_TEST

/* ---- motion controller --------------------------------------------------------- */

START_TEST(motion_is_K_e_plus_v_t_and_limits_keep_direction)
{
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    ctl_config_t c = f.c;
    rng_seed(5);
    for (int k = 0; k < 1000; k++) {
        for (int i = 0; i < 6; i++)
            c.K[i] = 0.05 + 0.5 * fabs(rnd());
        hil_vec3_t dP = rand_vec(0.5), dPhi = rand_vec(0.5), v_t = rand_vec(0.01), vi = rand_vec(0.001),
                   wi = rand_vec(0.001);
        hil_vec3_t v, w;
        ctl_motion(&c, dP, dPhi, v_t, vi, wi, &v, &w);
        hil_vec3_t Ke = hil_v3(c.K[0] * dP.x, c.K[1] * dP.y, c.K[2] * dP.z);
        hil_vec3_t Kf = hil_v3(c.K[3] * dPhi.x, c.K[4] * dPhi.y, c.K[5] * dPhi.z);
        hil_vec3_t fb = hil_v3_sub(hil_v3_sub(v, v_t), vi), fa = hil_v3_sub(w, wi);
        /* the feedback part is parallel to K e and no longer than the limit */
        ck_assert_double_lt(hil_v3_norm(hil_v3_cross(fb, Ke)), 1e-12 * (1.0 + hil_v3_norm(Ke)));
        ck_assert_double_le(hil_v3_norm(fb), c.v_max * (1.0 + 1e-12));
        ck_assert_double_le(hil_v3_norm(fa), c.omega_max * (1.0 + 1e-12));
        ck_assert_double_gt(hil_v3_dot(fb, Ke), 0.0);
        ck_assert_double_gt(hil_v3_dot(fa, Kf), 0.0);
        if (hil_v3_norm(Ke) < c.v_max) /* unlimited: Eq. 33 exactly */
            ck_assert_double_lt(hil_v3_norm(hil_v3_sub(fb, Ke)), 1e-15);
    }
}
END_TEST

/* ---- the controller in the loop with the model ----------------------------------- */

typedef struct feed {
    ctl_sim_t sim;
    double td[HIL_NJ];
} feed_t;

/* Ideal measurements of the model at time t into the controller. */
static void feed_ideal(ctl_t *ctl, const ctl_frames_t *fr, feed_t *F, int64_t t)
{
    hil_xform_t T_IE;
    ctl_sim_ee(&F->sim, &T_IE);
    hil_vec3_t w0;
    ck_assert_int_eq(ctl_sim_base_rate(&F->sim, F->td, &w0), 0);
    hil_vec3_t p;
    hil_quat_t q;
    ctl_camera_ideal(fr, T_IE, F->sim.T_IG, &p, &q);
    ck_assert_int_eq(ctl_set_joints(ctl, t, t, F->sim.theta, F->td), CTL_IN_OK);
    ck_assert_int_eq(ctl_set_gyro(ctl, t, t, 1, hil_m3_tmul_v(hil_quat_to_mat3(F->sim.q_IB), w0), F->sim.q_IB),
                     CTL_IN_OK);
    ck_assert_int_eq(ctl_set_camera(ctl, t, t, 1, p, q), CTL_IN_OK);
}

START_TEST(ik_with_true_mass_properties_gives_the_commanded_twist)
{
    /* The controller with the true gamma, b0 (as the estimator would give)
     * and the measured carrier rate: the end-effector twist of its joint
     * rates on the free-floating robot (generalized Jacobian, momentum
     * conservation) is the commanded one, Eq. 36/37. */
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    hil_robot_t truth = f.robot; /* table1: the true 648 kg, b0 */
    ctl_t *ctl = ctl_create(&f.robot, &f.c, &f.fr, f.scn.m0_nom, f.scn.b0_nom_B, f.scn.v_t_I);
    ck_assert_ptr_nonnull(ctl);
    const double sig0[3] = {0, 0, 0};
    ctl_set_estimate(ctl, hil_robot_gamma(&truth), truth.b[0], 0.0, sig0);
    feed_t F = {0};
    ctl_sim_init(&F.sim, &truth, &f.scn);
    int checked = 0;
    double worst = 0.0;
    for (int64_t t = 0; t <= 20000000; t += 250000) {
        feed_ideal(ctl, &f.fr, &F, t);
        ctl_output_t o;
        ck_assert_int_eq(ctl_cycle(ctl, t, &o), 0);
        ck_assert_int_ne(o.mode, CTL_MODE_ABORT);
        ck_assert_double_eq_tol(o.gamma, hil_robot_gamma(&truth), 1e-15);
        if (!o.hold && !(o.ik.flags & (HIL_MODEL_IK_RATE_LIMITED | HIL_MODEL_IK_DAMPED))) {
            /* carry the rates to E with the generalized Jacobian, zero momentum */
            hil_gj_state_t st = {.q_IB = F.sim.q_IB, .r0_I = F.sim.r0_I};
            memcpy(st.theta, F.sim.theta, sizeof st.theta);
            memcpy(st.theta_dot, o.theta_dot_d, sizeof st.theta_dot);
            /* the controller used the carrier rate of the previous rates (the gyro's):
             * compare with the linear-momentum-only form for that omega0 (Eq. 27) */
            hil_vec3_t w0;
            ck_assert_int_eq(ctl_sim_base_rate(&F.sim, F.td, &w0), 0);
            st.omega0_I = w0;
            hil_vec3_t v_e, w_e;
            ck_assert_int_eq(hil_gj_ee_velocity_linear(&truth, &st, hil_v3_zero(), &v_e, &w_e, NULL), 0);
            double e = hil_v3_norm(hil_v3_sub(v_e, o.v_d_I)) + hil_v3_norm(hil_v3_sub(w_e, o.omega_d_I));
            worst = fmax(worst, e / (hil_v3_norm(o.v_d_I) + hil_v3_norm(o.omega_d_I)));
            checked++;
        }
        memcpy(F.td, o.theta_dot_d, sizeof F.td);
        ck_assert_int_eq(ctl_sim_step(&F.sim, F.td, 0.25), 0);
    }
    printf("controller_test ik_twist relative_error %.3g over %d cycles\n", worst, checked);
    ck_assert_int_ge(checked, 10);
    ck_assert_double_lt(worst, 1e-9);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(model_loop_captures_from_random_offsets)
{
    /* Property: from 40 seeded random starts (G 0.3-0.5 m ahead within a
     * 20 deg cone, attitude 5-20 deg about a random axis, random drift up
     * to 3 mm/s) the controller captures on the model, with the true and
     * with 25 % wrong mass properties, and the final error is small. */
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    rng_seed(2024);
    int n = 0;
    for (int k = 0; k < 40; k++) {
        ctl_scenario_t s = f.scn;
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&f.robot, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin), 0);
        hil_vec3_t dir = hil_v3_normalize(hil_v3_add(hil_v3_neg(hil_m3_col(kin.R_IE, 0)), rand_vec(0.25)));
        double dist = 0.4 + 0.1 * rnd();
        hil_quat_t q_IG = hil_quat_mul(hil_mat3_to_quat(kin.R_IE),
                                       hil_quat_from_axis_angle(rand_vec(1.0), (12.5 + 7.5 * rnd()) * DEG));
        s.q_IT = hil_quat_normalize(hil_quat_mul(q_IG, hil_quat_conj(s.q_TG)));
        s.rt_I = hil_v3_sub(hil_v3_axpy(kin.P_e, dist, dir), hil_quat_rotate(s.q_IT, s.p_TG));
        s.v_t_I = rand_vec(0.0017);
        int wrong = k % 2;
        ctl_t *ctl = ctl_create(&f.robot, &f.c, &f.fr, wrong ? 648.0 * 1.25 : 648.0,
                                wrong ? hil_v3_add(f.robot.b[0], hil_v3(0.04, -0.03, 0.02)) : f.robot.b[0], s.v_t_I);
        ck_assert_ptr_nonnull(ctl);
        feed_t F = {0};
        ctl_sim_init(&F.sim, &f.robot, &s);
        int captured = 0;
        for (int64_t t = 0; t <= 60000000 && !captured; t += 250000) {
            feed_ideal(ctl, &f.fr, &F, t);
            ctl_output_t o;
            ctl_cycle(ctl, t, &o);
            ck_assert_msg(o.mode != CTL_MODE_ABORT, "start %d aborted: %s", k, ctl_why_name(o.why));
            for (int i = 0; i < HIL_NJ; i++)
                ck_assert_double_le(fabs(o.theta_dot_d[i]), f.c.theta_dot_max[i] * (1.0 + 1e-12));
            captured = o.mode == CTL_MODE_CAPTURED;
            memcpy(F.td, o.theta_dot_d, sizeof F.td);
            ctl_sim_step(&F.sim, F.td, 0.25);
        }
        ck_assert_msg(captured, "start %d not captured in 60 s", k);
        hil_xform_t T_IE;
        ctl_sim_ee(&F.sim, &T_IE);
        hil_xform_t T_EG = hil_xform_mul(hil_xform_inverse(T_IE), F.sim.T_IG);
        ck_assert_double_lt(hil_v3_norm(T_EG.p), f.c.tol_position);
        ck_assert_double_lt(hil_v3_norm(hil_quat_log(hil_mat3_to_quat(T_EG.R))), f.c.tol_attitude);
        n++;
        ctl_destroy(ctl);
    }
    ck_assert_int_eq(n, 40);
}
END_TEST

START_TEST(dead_reckoning_follows_the_free_floating_motion)
{
    /* Property over 24 seeded random starts: the camera blacks out after 1
     * to 6 s of the approach, for camera_timeout + dead_reckon s. The
     * controller goes on commanding; its dead-reckoned relative pose
     * (position level, through the system centroid, ctl_dead_reckon()) is
     * compared with the model run forward at the velocity level (ctl_sim:
     * the generalized Jacobian's base twist, Euler steps of 10 ms), an
     * independent computation. With the true m0 and b0 they agree within
     * that integration's error; the attitude, which needs no mass
     * properties, within rounding. With 25 % and 5 cm wrong ones the
     * position error is the model's, far larger. After the blackout the
     * camera's return is taken and the run captures. */
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    ck_assert_double_gt(f.c.dead_reckon, 0.0);
    rng_seed(77);
    double worst[2] = {0, 0}, worst_att = 0;
    int n = t_cases(24);
    for (int k = 0; k < n; k++) {
        ctl_scenario_t s = f.scn;
        hil_kin_t kin;
        ck_assert_int_eq(hil_kin_compute(&f.robot, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin), 0);
        hil_vec3_t dir = hil_v3_normalize(hil_v3_add(hil_v3_neg(hil_m3_col(kin.R_IE, 0)), rand_vec(0.25)));
        hil_quat_t q_IG = hil_quat_mul(hil_mat3_to_quat(kin.R_IE),
                                       hil_quat_from_axis_angle(rand_vec(1.0), (12.5 + 7.5 * rnd()) * DEG));
        s.q_IT = hil_quat_normalize(hil_quat_mul(q_IG, hil_quat_conj(s.q_TG)));
        s.rt_I = hil_v3_sub(hil_v3_axpy(kin.P_e, 0.4 + 0.1 * rnd(), dir), hil_quat_rotate(s.q_IT, s.p_TG));
        s.v_t_I = rand_vec(0.0017);
        int wrong = k % 2;
        ctl_t *ctl = ctl_create(&f.robot, &f.c, &f.fr, wrong ? 648.0 * 1.25 : 648.0,
                                wrong ? hil_v3_add(f.robot.b[0], hil_v3(0.04, -0.03, 0.02)) : f.robot.b[0], s.v_t_I);
        ck_assert_ptr_nonnull(ctl);
        feed_t F = {0};
        ctl_sim_init(&F.sim, &f.robot, &s);
        int64_t off = (int64_t)llround((1.0 + 5.0 * (0.5 + 0.5 * rnd())) * 4.0) * 250000;
        int64_t on = off + (int64_t)llround((f.c.camera_timeout + f.c.dead_reckon) * 4.0) * 250000;
        int captured = 0, n_dr = 0;
        for (int64_t t = 0; t <= on + 60000000 && !captured; t += 250000) {
            if (t < off || t >= on) {
                feed_ideal(ctl, &f.fr, &F, t);
            } else {
                hil_vec3_t w0;
                ck_assert_int_eq(ctl_sim_base_rate(&F.sim, F.td, &w0), 0);
                ck_assert_int_eq(ctl_set_joints(ctl, t, t, F.sim.theta, F.td), CTL_IN_OK);
                ck_assert_int_eq(
                    ctl_set_gyro(ctl, t, t, 1, hil_m3_tmul_v(hil_quat_to_mat3(F.sim.q_IB), w0), F.sim.q_IB), CTL_IN_OK);
                ck_assert_int_eq(ctl_set_camera(ctl, t, t, 0, hil_v3_zero(), hil_quat_identity()), CTL_IN_OK);
            }
            ctl_output_t o;
            ctl_cycle(ctl, t, &o);
            ck_assert_msg(o.mode != CTL_MODE_ABORT, "start %d aborted: %s", k, ctl_why_name(o.why));
            if (o.why == CTL_WHY_DEAD_RECKONING) {
                ck_assert(t > off && t < on && !o.hold);
                hil_xform_t T_IE;
                ctl_sim_ee(&F.sim, &T_IE);
                hil_vec3_t dP = hil_v3_sub(F.sim.T_IG.p, T_IE.p);
                hil_vec3_t dPhi = hil_quat_log(hil_mat3_to_quat(hil_m3_mul(F.sim.T_IG.R, hil_m3_transpose(T_IE.R))));
                worst[wrong] = fmax(worst[wrong], hil_v3_norm(hil_v3_sub(o.dP_I, dP)));
                worst_att = fmax(worst_att, hil_v3_norm(hil_v3_sub(o.dPhi_I, dPhi)));
                n_dr++;
            }
            captured = o.mode == CTL_MODE_CAPTURED;
            memcpy(F.td, o.theta_dot_d, sizeof F.td);
            ctl_sim_step(&F.sim, F.td, 0.25);
        }
        /* every blackout cycle past camera_timeout was dead-reckoned */
        ck_assert_int_ge(n_dr, (int)floor(f.c.dead_reckon * 4.0) - 1);
        ck_assert_msg(captured, "start %d not captured after the blackout", k);
        ctl_destroy(ctl);
    }
    printf("controller_test dead_reckoning worst position error: true mass %.3g m, wrong %.3g m; attitude %.3g rad\n",
           worst[0], worst[1], worst_att);
    /* Euler's error over the blackout: h/2 |a| T with h = 10 ms, E's
     * acceleration well below 0.01 m/s^2 on the approach and T = 4 s */
    ck_assert_double_lt(worst[0], 2e-4);
    ck_assert_double_lt(worst_att, 1e-9);
    ck_assert_double_gt(worst[1], 10.0 * worst[0]);
}
END_TEST

/* ---- modes -------------------------------------------------------------------- */

static ctl_t *mode_ctl(fixture_t *f, feed_t *F)
{
    load_fixture(f, "config/scenario/paper.ini");
    ctl_t *ctl = ctl_create(&f->robot, &f->c, &f->fr, f->scn.m0_nom, f->scn.b0_nom_B, f->scn.v_t_I);
    ck_assert_ptr_nonnull(ctl);
    memset(F, 0, sizeof *F);
    ctl_sim_init(&F->sim, &f->robot, &f->scn);
    return ctl;
}

static void assert_hold(const ctl_output_t *o)
{
    ck_assert_int_eq(o->hold, 1);
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq(o->theta_dot_d[i], 0.0);
}

START_TEST(waits_for_every_input_then_approaches)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    ctl_output_t o;
    ctl_cycle(ctl, 0, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_WAIT);
    ck_assert_int_eq(o.why, CTL_WHY_NO_JOINTS);
    assert_hold(&o);
    ck_assert_int_eq(ctl_set_joints(ctl, 250000, 250000, F.sim.theta, F.td), CTL_IN_OK);
    ctl_cycle(ctl, 250000, &o);
    ck_assert_int_eq(o.why, CTL_WHY_NO_GYRO);
    assert_hold(&o);
    feed_ideal(ctl, &f.fr, &F, 500000);
    ctl_cycle(ctl, 500000, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
    ck_assert_int_eq(o.hold, 0);
    double s = 0;
    for (int i = 0; i < HIL_NJ; i++)
        s += fabs(o.theta_dot_d[i]);
    ck_assert_double_gt(s, 1e-4);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(waiting_too_long_aborts)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    ctl_output_t o;
    int64_t t = 0;
    for (; t <= (int64_t)(f.c.input_lost * 1e6); t += 250000) {
        ctl_cycle(ctl, t, &o);
        ck_assert_int_eq(o.mode, CTL_MODE_WAIT);
    }
    ctl_cycle(ctl, t + 250000, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_ABORT);
    ck_assert_int_eq(o.why, CTL_WHY_INPUT_LOST);
    assert_hold(&o);
    /* latched: good inputs do not bring it back */
    feed_ideal(ctl, &f.fr, &F, t + 500000);
    ctl_cycle(ctl, t + 500000, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_ABORT);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(lost_target_is_safe_then_abort)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    ctl_output_t o;
    feed_ideal(ctl, &f.fr, &F, 0);
    ctl_cycle(ctl, 0, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
    /* joints and gyro keep coming; the camera sees nothing */
    int64_t t = 250000, lost_at = 0;
    hil_quat_t qid = hil_quat_identity();
    for (; t < 20000000; t += 250000) {
        ctl_set_joints(ctl, t, t, F.sim.theta, F.td);
        ctl_set_gyro(ctl, t, t, 1, hil_v3_zero(), F.sim.q_IB);
        ck_assert_int_eq(ctl_set_camera(ctl, t, t, 0, hil_v3_zero(), qid), CTL_IN_OK);
        ctl_cycle(ctl, t, &o);
        if (o.mode == CTL_MODE_ABORT) {
            lost_at = t;
            break;
        }
        double since = (double)t * 1e-6;
        if (since > f.c.camera_timeout && since <= f.c.camera_timeout + f.c.dead_reckon) {
            /* [inputs] dead_reckon bridges the outage: still approaching */
            ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
            ck_assert_int_eq(o.why, CTL_WHY_DEAD_RECKONING);
            ck_assert(!o.hold);
        } else if (since > f.c.camera_timeout + f.c.dead_reckon) {
            ck_assert_int_eq(o.mode, CTL_MODE_SAFE);
            ck_assert_int_eq(o.why, CTL_WHY_NO_CAMERA);
            assert_hold(&o);
        }
    }
    ck_assert_int_eq(o.why, CTL_WHY_TARGET_LOST);
    assert_hold(&o);
    ck_assert_double_ge((double)lost_at * 1e-6, f.c.target_lost);
    ck_assert_double_le((double)lost_at * 1e-6, f.c.target_lost + 0.5);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(stale_gyro_is_safe_and_recovers)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    ctl_output_t o;
    feed_ideal(ctl, &f.fr, &F, 0);
    ctl_cycle(ctl, 0, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
    /* the gyro says invalid: rejected as stale, and then it is missing */
    ck_assert_int_eq(ctl_set_gyro(ctl, 250000, 250000, 0, hil_v3_zero(), F.sim.q_IB), CTL_IN_STALE);
    ck_assert_int_eq(ctl_set_joints(ctl, 500000, 500000, F.sim.theta, F.td), CTL_IN_OK);
    ctl_cycle(ctl, 500000, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_SAFE);
    ck_assert_int_eq(o.why, CTL_WHY_NO_GYRO);
    assert_hold(&o);
    feed_ideal(ctl, &f.fr, &F, 750000);
    ctl_cycle(ctl, 750000, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(implausible_estimate_refused_never_aborts)
{
    for (int fixed = 0; fixed <= 1; fixed++) {
        fixture_t f;
        feed_t F;
        ctl_t *tmp = mode_ctl(&f, &F);
        ctl_destroy(tmp);
        f.c.fixed_nominal = fixed;
        ctl_t *ctl = ctl_create(&f.robot, &f.c, &f.fr, f.scn.m0_nom, f.scn.b0_nom_B, f.scn.v_t_I);
        ctl_output_t o;
        double M_m = hil_robot_arm_mass(&f.robot);
        /* an unconfident estimate is not used */
        const double sb[3] = {0.005, 0.005, 0.005}, sb_wide[3] = {0.005, 0.5, 0.005};
        ck_assert_int_eq(ctl_set_estimate(ctl, -1.0 / (700.0 + M_m), hil_v3(0.52, 0.0, 0.81),
                                          2.0 * f.c.use_sigma_m0_rel * 700.0, sb),
                         0);
        ck_assert_int_eq(ctl_set_estimate(ctl, -1.0 / (700.0 + M_m), hil_v3(0.52, 0.0, 0.81), 1.0, sb_wide), 0);
        feed_ideal(ctl, &f.fr, &F, 0);
        ctl_cycle(ctl, 0, &o);
        ck_assert_double_eq_tol(-1.0 / o.gamma - M_m, f.scn.m0_nom, 1e-9);
        /* a confident physical estimate is used, unless fixed-nominal; any
         * mass is physical (a 5 t carrier too) */
        ck_assert_int_eq(ctl_set_estimate(ctl, -1.0 / (5000.0 + M_m), hil_v3(0.52, 0.0, 0.81), 1.0, sb), 1);
        ck_assert_int_eq(ctl_set_estimate(ctl, -1.0 / (700.0 + M_m), hil_v3(0.52, 0.0, 0.81), 1.0, sb), 1);
        feed_ideal(ctl, &f.fr, &F, 125000);
        ctl_cycle(ctl, 125000, &o);
        ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
        ck_assert_double_eq_tol(-1.0 / o.gamma - M_m, fixed ? f.scn.m0_nom : 700.0, 1e-9);
        ck_assert_int_eq(ctl_estimate_in_use(ctl), !fixed);
        /* seeded impossible estimates (negative or non-finite mass, b0
         * outside the carrier's envelope), confident or not: refused and
         * counted, the last accepted values stay, the run goes on */
        hil_rand_t r;
        hil_rand_seed(&r, 17, (uint64_t)fixed);
        int refused = 0;
        for (int k = 0; k < 200; k++) {
            double gamma = -1.0 / (700.0 + M_m);
            hil_vec3_t b0 = hil_v3(0.52, 0.0, 0.81);
            int kind = k % 4;
            if (kind == 0)
                gamma = hil_rand_uniform(&r) * 0.1; /* gamma >= 0: no mass */
            else if (kind == 1)
                gamma = -1.0 / (M_m * hil_rand_uniform(&r)); /* M < M_m: m0 < 0 */
            else if (kind == 2)
                b0.x = (hil_rand_uniform(&r) < 0.5 ? -1.0 : 1.0) * f.robot.size_B.x * (1.001 + hil_rand_uniform(&r));
            else
                b0.z = NAN;
            ck_assert_int_eq(ctl_set_estimate(ctl, gamma, b0, hil_rand_uniform(&r) < 0.5 ? 1.0 : -1.0, sb), -1);
            refused++;
            int64_t t = 250000 + 125000 * (int64_t)k;
            feed_ideal(ctl, &f.fr, &F, t);
            ctl_cycle(ctl, t, &o);
            ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
            ck_assert_double_eq_tol(-1.0 / o.gamma - M_m, fixed ? f.scn.m0_nom : 700.0, 1e-9);
        }
        ck_assert_int_eq(ctl_est_refused(ctl), refused);
        ctl_destroy(ctl);
    }
}
END_TEST

START_TEST(joint_near_limit_aborts)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    ctl_output_t o;
    F.sim.theta[2] = f.c.theta_min[2] + 0.5 * f.c.joint_margin;
    feed_ideal(ctl, &f.fr, &F, 0);
    ctl_cycle(ctl, 0, &o);
    ck_assert_int_eq(o.mode, CTL_MODE_ABORT);
    ck_assert_int_eq(o.why, CTL_WHY_JOINT_LIMIT);
    assert_hold(&o);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(inputs_are_validated_by_reason)
{
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    double th[HIL_NJ], td[HIL_NJ] = {0};
    memcpy(th, F.sim.theta, sizeof th);
    int64_t now = 10000000;
    th[1] = NAN;
    ck_assert_int_eq(ctl_set_joints(ctl, now, now, th, td), CTL_IN_NONFINITE);
    th[1] = 3.5; /* beyond +-170 deg */
    ck_assert_int_eq(ctl_set_joints(ctl, now, now, th, td), CTL_IN_RANGE);
    th[1] = F.sim.theta[1];
    ck_assert_int_eq(ctl_set_joints(ctl, now, now - 5000000, th, td), CTL_IN_STALE);
    ck_assert_int_eq(ctl_set_joints(ctl, now, now + 5000000, th, td), CTL_IN_RANGE); /* from the future */
    ck_assert_int_eq(ctl_set_joints(ctl, now, now, th, td), CTL_IN_OK);
    ck_assert_int_eq(ctl_set_gyro(ctl, now, now, 1, hil_v3(INFINITY, 0, 0), F.sim.q_IB), CTL_IN_NONFINITE);
    ck_assert_int_eq(ctl_set_gyro(ctl, now, now, 1, hil_v3_zero(), hil_quat(1, 0.2, 0, 0)), CTL_IN_RANGE);
    ck_assert_int_eq(ctl_set_gyro(ctl, now, now, 1, hil_v3(2.0, 0, 0), F.sim.q_IB), CTL_IN_RANGE);
    ck_assert_int_eq(ctl_set_gyro(ctl, now, now, 1, hil_v3_zero(), F.sim.q_IB), CTL_IN_OK);
    hil_quat_t q = hil_quat_identity();
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, NAN, 0.5), q), CTL_IN_NONFINITE);
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, 0, -0.5), q), CTL_IN_RANGE); /* behind */
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, 0, 50.0), q), CTL_IN_RANGE); /* too far */
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, 0, 0.5), hil_quat(2, 0, 0, 0)), CTL_IN_RANGE);
    ck_assert_int_eq(ctl_set_camera(ctl, now, now - 3000000, 1, hil_v3(0, 0, 0.5), q), CTL_IN_STALE);
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, 0, 0.5), q), CTL_IN_OK);
    ck_assert_int_eq(ctl_set_camera(ctl, now, now, 1, hil_v3(0, 0, 0.5), q), CTL_IN_STALE); /* same frame again */
    ctl_destroy(ctl);
}
END_TEST

START_TEST(captured_needs_the_whole_dwell_window)
{
    /* Start at the capture pose: CAPTURED only once the camera has covered
     * a whole dwell window, and not with a window whose mean is off. */
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    ctl_scenario_t s = f.scn;
    hil_kin_t kin;
    hil_kin_compute(&f.robot, hil_quat_to_mat3(s.q_IB), s.r0_I, s.theta, &kin);
    hil_quat_t q_IG = hil_mat3_to_quat(kin.R_IE);
    s.q_IT = hil_quat_normalize(hil_quat_mul(q_IG, hil_quat_conj(s.q_TG)));
    /* 1.3 tolerances away along the tool axis: outside */
    s.rt_I = hil_v3_sub(hil_v3_axpy(kin.P_e, -1.3 * f.c.tol_position, hil_m3_col(kin.R_IE, 0)),
                        hil_quat_rotate(s.q_IT, s.p_TG));
    s.v_t_I = hil_v3_zero();
    f.c.K[0] = f.c.K[1] = f.c.K[2] = 1e-3; /* barely moving */
    f.c.Ki[0] = f.c.Ki[1] = f.c.Ki[2] = 0.0;
    ctl_t *ctl = ctl_create(&f.robot, &f.c, &f.fr, 648.0, f.robot.b[0], s.v_t_I);
    feed_t F = {0};
    ctl_sim_init(&F.sim, &f.robot, &s);
    ctl_output_t o;
    for (int64_t t = 0; t <= 10000000; t += 250000) {
        feed_ideal(ctl, &f.fr, &F, t);
        ctl_cycle(ctl, t, &o);
        ck_assert_int_eq(o.mode, CTL_MODE_APPROACH);
        memcpy(F.td, o.theta_dot_d, sizeof F.td);
        ctl_sim_step(&F.sim, F.td, 0.25);
    }
    ctl_destroy(ctl);
    /* inside the tolerance: captured exactly when the window is covered */
    s.rt_I = hil_v3_sub(hil_v3_axpy(kin.P_e, -0.5 * f.c.tol_position, hil_m3_col(kin.R_IE, 0)),
                        hil_quat_rotate(s.q_IT, s.p_TG));
    ctl = ctl_create(&f.robot, &f.c, &f.fr, 648.0, f.robot.b[0], s.v_t_I);
    memset(&F, 0, sizeof F);
    ctl_sim_init(&F.sim, &f.robot, &s);
    double t_cap = -1;
    for (int64_t t = 0; t <= 10000000 && t_cap < 0; t += 250000) {
        feed_ideal(ctl, &f.fr, &F, t);
        ctl_cycle(ctl, t, &o);
        if (o.mode == CTL_MODE_CAPTURED)
            t_cap = (double)t * 1e-6;
        memcpy(F.td, o.theta_dot_d, sizeof F.td);
        ctl_sim_step(&F.sim, F.td, 0.25);
    }
    ck_assert_double_gt(t_cap, f.c.dwell - 1e-9);
    ck_assert_double_le(t_cap, f.c.dwell + 0.5);
    ctl_destroy(ctl);
}
END_TEST

START_TEST(measurements_interpolate_to_the_camera_time)
{
    /* Property: joint angles and rates linear in time, a carrier turning at
     * a constant rate: ctl_meas_at() reproduces them at random times between
     * samples (joints exactly; attitude to the nlerp error), and refuses a
     * time far outside the history. */
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    rng_seed(77);
    double th0[HIL_NJ], rate[HIL_NJ];
    for (int i = 0; i < HIL_NJ; i++) {
        th0[i] = 0.5 * rnd();
        rate[i] = 0.05 * rnd();
    }
    hil_vec3_t w_B = hil_v3(0.002, -0.001, 0.0015);
    hil_quat_t q0 = rand_quat();
    const int64_t T = 2000000;
    for (int64_t t = 0; t <= T; t += 10000) {
        if (t % 25000 == 0) {
            double th[HIL_NJ];
            for (int i = 0; i < HIL_NJ; i++)
                th[i] = th0[i] + rate[i] * (double)t * 1e-6;
            ck_assert_int_eq(ctl_set_joints(ctl, t, t, th, rate), CTL_IN_OK);
        }
        /* constant body rate: q(t) = q0 exp(w_B t) */
        hil_quat_t q = hil_quat_mul(q0, hil_quat_exp(hil_v3_scale(w_B, (double)t * 1e-6)));
        ck_assert_int_eq(ctl_set_gyro(ctl, t, t, 1, w_B, q), CTL_IN_OK);
    }
    double worst_th = 0, worst_q = 0;
    for (int k = 0; k < 200; k++) {
        int64_t t = T - 500000 + (int64_t)(250000.0 * (1.0 + rnd()));
        double th[HIL_NJ], td[HIL_NJ];
        hil_quat_t q;
        hil_vec3_t w;
        ck_assert_int_eq(ctl_meas_at(ctl, t, th, td, &q, &w), 0);
        for (int i = 0; i < HIL_NJ; i++) {
            worst_th = fmax(worst_th, fabs(th[i] - (th0[i] + rate[i] * (double)t * 1e-6)));
            ck_assert_double_eq_tol(td[i], rate[i], 1e-15);
        }
        hil_quat_t q_true = hil_quat_mul(q0, hil_quat_exp(hil_v3_scale(w_B, (double)t * 1e-6)));
        worst_q = fmax(worst_q, hil_quat_angle_between(q, q_true));
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(w, w_B)), 1e-15);
    }
    ck_assert_double_lt(worst_th, 1e-12);
    ck_assert_double_lt(worst_q, 1e-9);
    double th[HIL_NJ], td[HIL_NJ];
    hil_quat_t q;
    hil_vec3_t w;
    ck_assert_int_eq(ctl_meas_at(ctl, T + 500000, th, td, &q, &w), CTL_EINVAL);
    ck_assert_int_eq(ctl_meas_at(ctl, T - 5000000, th, td, &q, &w), CTL_EINVAL);
    ctl_destroy(ctl);
}
END_TEST

/* The same ideal measurements into the estimator's streams. */
static void feed_est(ctl_est_t *ce, const ctl_frames_t *fr, feed_t *F, int64_t t)
{
    hil_xform_t T_IE;
    ctl_sim_ee(&F->sim, &T_IE);
    hil_vec3_t w0, p;
    hil_quat_t q;
    ck_assert_int_eq(ctl_sim_base_rate(&F->sim, F->td, &w0), 0);
    ctl_camera_ideal(fr, T_IE, F->sim.T_IG, &p, &q);
    ctl_est_joints(ce, t, F->sim.theta, F->td);
    ctl_est_gyro(ce, t, F->sim.q_IB, hil_m3_tmul_v(hil_quat_to_mat3(F->sim.q_IB), w0));
    ctl_est_camera(ce, t, p, q);
}

START_TEST(estimator_in_the_loop_gets_one_sample_per_frame)
{
    /* ctl_est feeds every method once per camera frame, at the frame's
     * time; the estimate starts at the nominal values (Eq. 58); an estimate
     * reaches the controller only through its sigma gate. */
    fixture_t f;
    feed_t F;
    ctl_t *ctl = mode_ctl(&f, &F);
    est_config_t cfg[EST_NMETHODS];
    char *ep = root_path("config/estimator.ini");
    GError *err = NULL;
    hil_config_t *ec = hil_config_load(ep, &err);
    ck_assert_ptr_nonnull(ec);
    double gap = 0;
    for (int m = 0; m < EST_NMETHODS; m++) {
        ck_assert_msg(est_config_load(ec, (est_method_t)m, &cfg[m], &err) == 0, "%s", err ? err->message : "?");
        cfg[m].v_t_I = f.scn.v_t_I;
    }
    ck_assert_int_eq(est_asm_config_load(ec, &gap, &err), 0);
    hil_config_destroy(ec);
    g_free(ep);
    ctl_est_t *ce = ctl_est_create(cfg, EST_METHOD_INTEGRAL, &f.robot, &f.fr, f.scn.m0_nom, f.scn.b0_nom_B, gap);
    ck_assert_ptr_nonnull(ce);
    ck_assert_int_eq(ctl_est_in_use(ce), EST_METHOD_INTEGRAL);
    est_estimate_t e[EST_NMETHODS];
    ck_assert_int_eq(ctl_est_next(ce, ctl, e), 0); /* nothing yet */
    int fed = 0;
    for (int64_t t = 0; t <= 5000000; t += 250000) {
        feed_ideal(ctl, &f.fr, &F, t);
        feed_est(ce, &f.fr, &F, t);
        int r = ctl_est_next(ce, ctl, e);
        ck_assert_int_eq(r, 1);
        fed += r;
        ck_assert_int_eq(ctl_est_next(ce, ctl, e), 0); /* one sample per frame */
        ctl_output_t o;
        ctl_cycle(ctl, t, &o);
        for (int m = 0; m < EST_NMETHODS; m++) {
            ck_assert_int_eq(e[m].method, m);
            ck_assert_double_eq_tol(e[m].t, (double)t * 1e-6, 1e-9);
            if (!e[m].ever_updated)
                ck_assert_double_eq_tol(e[m].m0, f.scn.m0_nom, 1e-9);
        }
        /* the gate: in use only with a small sigma */
        int confident = e[EST_METHOD_INTEGRAL].ever_updated && e[EST_METHOD_INTEGRAL].sigma_m0 >= 0 &&
                        e[EST_METHOD_INTEGRAL].sigma_m0 <= f.c.use_sigma_m0_rel * e[EST_METHOD_INTEGRAL].m0;
        if (!confident)
            ck_assert_double_eq_tol(-1.0 / o.gamma - hil_robot_arm_mass(&f.robot), f.scn.m0_nom, 1e-9);
        memcpy(F.td, o.theta_dot_d, sizeof F.td);
        ctl_sim_step(&F.sim, F.td, 0.25);
    }
    ck_assert_int_eq(fed, 21);
    ctl_est_destroy(ce);
    ctl_destroy(ctl);
}
END_TEST

/* ---- scenario check ------------------------------------------------------------- */

START_TEST(every_shipped_scenario_passes_the_check)
{
    static const char *const scn[] = {"config/scenario/paper.ini", "config/scenario/offnominal.ini",
                                      "config/scenario/heavy_drift.ini", "config/scenario/light_crosswise.ini",
                                      "config/scenario/turned_carrier.ini"};
    for (size_t k = 0; k < sizeof scn / sizeof scn[0]; k++) {
        fixture_t f;
        load_fixture(&f, scn[k]);
        /* the plant takes it too (every key of its groups) */
        plant_scenario_t ps;
        GError *err = NULL;
        char *sp = root_path(scn[k]);
        ck_assert_msg(plant_scenario_load(sp, &ps, &err) == 0, "%s", err ? err->message : "?");
        g_free(sp);
        ck_assert_double_eq(ps.m0_nom, f.scn.m0_nom);
        ctl_check_t r;
        ck_assert_int_eq(ctl_check_scenario(&f.robot, &f.c, &f.fr, &f.scn, &r), 0);
        printf("controller_test check %s ok %d t_capture %.1f s margin %.1f deg (joint %d) sigma_min %.3f\n", scn[k],
               r.ok, r.t_captured, r.min_margin / DEG, r.min_margin_joint, r.min_sigma);
        ck_assert_msg(r.ok, "%s: %s", scn[k], r.why);
        ck_assert_double_ge(r.min_margin, f.c.check_margin);
        ck_assert_double_eq_tol(r.dPhi0, 15.0 * DEG, 1e-6);
        /* G starts in front of the camera, roughly along -x_E */
        hil_kin_t kin;
        hil_kin_compute(&f.robot, hil_quat_to_mat3(f.scn.q_IB), f.scn.r0_I, f.scn.theta, &kin);
        hil_vec3_t G = ctl_scenario_T_IG(&f.scn).p;
        hil_vec3_t d = hil_m3_tmul_v(kin.R_IE, hil_v3_sub(G, kin.P_e));
        ck_assert_double_lt(d.x, -0.95 * hil_v3_norm(d));
    }
}
END_TEST

/* The identification manoeuvre (config/controller_ident.ini): D(t) starts
 * and ends at the standoff pose with zero velocity, its velocity is the
 * derivative of its pose, the pre-run check runs it on every shipped
 * scenario (capture after it, joint margins, the bundle in view), and a
 * manoeuvre that turns the camera away is refused. */
START_TEST(identification_manoeuvre_is_checked)
{
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    ck_assert_int_eq(f.c.man_enabled, 0); /* off in the default config */
    GError *err = NULL;
    char *cp = root_path("config/controller_ident.ini");
    hil_config_t *cfg = hil_config_load(cp, &err);
    ck_assert_ptr_nonnull(cfg);
    ctl_config_t ci;
    ck_assert_msg(ctl_config_load(cfg, &f.robot, &ci, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    g_free(cp);
    ck_assert_int_eq(ci.man_enabled, 1);
    hil_xform_t T;
    hil_vec3_t v, w;
    for (int e = 0; e < 2; e++) {
        ctl_manoeuvre_pose(&ci, e ? ci.man_duration : 0.0, &T, &v, &w);
        ck_assert_double_eq_tol(hil_v3_norm(hil_v3_sub(T.p, hil_v3(ci.man_standoff, 0, 0))), 0.0, 1e-12);
        ck_assert_double_lt(hil_v3_norm(v) + hil_v3_norm(w), 1e-4);
    }
    for (double t = 1.0; t < ci.man_duration; t += 7.3) {
        hil_xform_t a, b;
        hil_vec3_t va, wa;
        ctl_manoeuvre_pose(&ci, t, &T, &v, &w);
        ctl_manoeuvre_pose(&ci, t - 1e-3, &a, &va, &wa);
        ctl_manoeuvre_pose(&ci, t + 1e-3, &b, &va, &wa);
        hil_vec3_t vn = hil_v3_scale(hil_v3_sub(b.p, a.p), 0.5e3);
        hil_vec3_t wn = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(b.R, hil_m3_transpose(a.R)))), 0.5e3);
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(v, vn)), 1e-4);
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(w, wn)), 1e-4);
    }
    /* heavy_drift and light_crosswise start with the arm elsewhere; with the
     * rig-aware (one-sided) tilt their joint 6 comes too close to its limit
     * and the check refuses them, saying so (docs/CONTROLLER.md). */
    static const char *const scn[] = {"config/scenario/paper.ini", "config/scenario/offnominal.ini",
                                      "config/scenario/turned_carrier.ini", "config/scenario/heavy_drift.ini",
                                      "config/scenario/light_crosswise.ini"};
    for (size_t k = 0; k < sizeof scn / sizeof scn[0]; k++) {
        fixture_t g;
        load_fixture(&g, scn[k]);
        ctl_check_t r;
        ck_assert_int_eq(ctl_check_scenario(&g.robot, &ci, &g.fr, &g.scn, &r), 0);
        printf("controller_test check_ident %s ok %d t_capture %.1f s margin %.1f deg (joint %d) sigma_min %.3f "
               "view %.3f..%.3f m %.1f deg peak_rate %.2f%s%s\n",
               scn[k], r.ok, r.t_captured, r.min_margin / DEG, r.min_margin_joint, r.min_sigma, r.view_min, r.view_max,
               r.view_angle / DEG, r.max_rate_ratio, r.ok ? "" : ": ", r.why);
        if (k >= 3) {
            ck_assert(r.ok || strlen(r.why) > 0);
            continue;
        }
        ck_assert_msg(r.ok, "%s: %s", scn[k], r.why);
        ck_assert_double_gt(r.t_captured, ci.man_duration);
        ck_assert_double_le(r.max_rate_ratio, ci.man_rate_fraction + 1e-9);
    }
    /* the camera turned away: refused, with a sentence */
    ctl_config_t bad = ci;
    bad.man_view_angle = 5.0 * DEG; /* the lateral excursions take the bundle 12-14 deg off axis */
    ctl_check_t r;
    ck_assert_int_eq(ctl_check_scenario(&f.robot, &bad, &f.fr, &f.scn, &r), 0);
    printf("controller_test check_ident refused: %s\n", r.why);
    ck_assert_int_eq(r.ok, 0);
    ck_assert_ptr_nonnull(strstr(r.why, "view"));
}
END_TEST

/* ---- the manoeuvre against the rig, offline ----------------------------------- */

/* What the two-robot rig makes of a run of the controller on the model. */
typedef struct rig_follow {
    int faults;      /* supervisor faults raised */
    char first[160]; /* the first one's text */
    double t_fault;  /* s */
    int captured;
    double t_captured;      /* s */
    double acc_use[RIG_NJ]; /* robot A: peak joint acceleration of the actual joints / qdd_max */
    double limit_min_deg;   /* robot A: smallest distance of a joint to its limit */
    int limit_joint;        /* which (1-6) */
    double q5_min_deg;      /* robot A: smallest |q5| while tracking (the wrist singularity is q5 = 0) */
    double step_max;        /* rad/s: largest change of a commanded joint rate from one cycle to the next, manoeuvre */
} rig_follow_t;

/* The controller (config c) on the model of scn with the scenario's true
 * carrier for the motion; the joint servo of config/joints.ini approximated
 * by its set-point slew (a rate step becomes a ramp within one servo cycle,
 * at most accel_max); truth at 100 Hz with its velocities into the rig core
 * (config/rig/, hold mode, supervisor on) at its 4 ms cycle; a camera with
 * sigma_p, sigma_rad of uniform noise per axis (seeded). The rig's own
 * acceleration check sees what the robots would be asked to do. */
static void rig_follow_run(const fixture_t *f, const char *scenario, const ctl_config_t *c, double sigma_p,
                           double sigma_rad, uint64_t seed, int previous_placement, rig_follow_t *res)
{
    GError *err = NULL;
    memset(res, 0, sizeof *res);
    res->limit_min_deg = res->q5_min_deg = INFINITY;
    char *sp = root_path(scenario), *jp = root_path("config/joints.ini"), *rp = root_path("config/rig/rig.ini"),
         *kp = root_path("config/rig/kr16.ini"), *fp = root_path("config/frames.ini");
    hil_config_t *h = hil_config_load(sp, &err);
    ck_assert_ptr_nonnull(h);
    double m0_true, a[3];
    ck_assert_int_eq(hil_config_get_double(h, "truth", "m0", &m0_true, &err), 0);
    ck_assert_int_eq(hil_config_get_doubles(h, "truth", "b0", a, 3, &err), 0);
    hil_config_destroy(h);
    h = hil_config_load(jp, &err);
    ck_assert_ptr_nonnull(h);
    double servo_dt, servo_acc;
    ck_assert_int_eq(hil_config_get_double(h, "servo", "dt", &servo_dt, &err), 0);
    ck_assert_int_eq(hil_config_get_double(h, "servo", "accel_max", &servo_acc, &err), 0);
    hil_config_destroy(h);
    rig_config_t rc;
    ck_assert_msg(rig_config_load(rp, kp, fp, sp, &rc, &err) == 0, "%s", err ? err->message : "?");
    if (previous_placement)
        place_previous(&rc); /* tests/rig_place.h */
    rig_t *rig = rig_create(&rc);
    ck_assert_ptr_nonnull(rig);
    hil_robot_t tru = f->robot;
    hil_robot_set_base(&tru, m0_true, hil_v3_load(a));
    hil_vec3_t v_t = c->v_t_from_scenario ? f->scn.v_t_I : c->v_t_I;
    ctl_t *ctl = ctl_create(&f->robot, c, &f->fr, f->scn.m0_nom, f->scn.b0_nom_B, v_t);
    ck_assert_ptr_nonnull(ctl);
    ctl_sim_t sim;
    ctl_sim_init(&sim, &tru, &f->scn);
    hil_xform_t T_GT = hil_xform_inverse(hil_xform(hil_quat_to_mat3(f->scn.q_TG), f->scn.p_TG));
    double cmd[HIL_NJ] = {0}, prev[HIL_NJ] = {0}, sp_r[HIL_NJ] = {0}, w[HIL_NJ] = {0}, acc[HIL_NJ] = {0};
    const int64_t P = llround(c->period * 1e6), S = llround(servo_dt * 1e6), H = 1000;
    double t_end = c->check_duration + (c->man_enabled ? c->man_duration : 0.0);
    int64_t t_rig = 0;
    hil_xform_t E_prev;
    ctl_sim_ee(&sim, &E_prev);
    rng_seed(seed);
    for (int64_t t = 0; (double)t * 1e-6 <= t_end; t += H) {
        hil_xform_t T_IE;
        ctl_sim_ee(&sim, &T_IE);
        if (t % S == 0) /* the joint servo: slewed set point, reached within the cycle */
            for (int j = 0; j < HIL_NJ; j++) {
                double d = cmd[j] - sp_r[j], m = servo_acc * servo_dt;
                sp_r[j] += fmax(-m, fmin(m, d));
                acc[j] = (sp_r[j] - w[j]) / servo_dt;
            }
        if (t % 10000 == 0) {
            rig_truth_t tr = {.utime = t + 1, .pe_I = T_IE.p, .q_IE = hil_mat3_to_quat(T_IE.R)};
            tr.ve_I = hil_v3_scale(hil_v3_sub(T_IE.p, E_prev.p), 1e6 / (double)H);
            tr.omegae_I = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(T_IE.R, hil_m3_transpose(E_prev.R)))),
                                       1e6 / (double)H);
            hil_xform_t T_IT = hil_xform_mul(sim.T_IG, T_GT);
            tr.rt_I = T_IT.p;
            tr.q_IT = hil_mat3_to_quat(T_IT.R);
            tr.vt_I = sim.v_t_I;
            tr.omegat_I = sim.omega_t_I;
            for (; t_rig <= t; t_rig += llround(rc.servo.cycle * 1e6)) {
                rig_out_t o;
                rig_step(rig, t_rig, &o);
                if (o.fault != RIG_FAULT_NONE && res->faults++ == 0) {
                    g_strlcpy(res->first, o.fault_text, sizeof res->first);
                    res->t_fault = (double)t_rig * 1e-6;
                }
                if (o.state == RIG_SUP_TRACKING)
                    res->q5_min_deg = fmin(res->q5_min_deg, fabs(o.q[0][4]) / DEG);
            }
            ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
        }
        if (t % P == 0) {
            hil_vec3_t w0_I, p_CM;
            hil_quat_t q_CM;
            ck_assert_int_eq(ctl_sim_base_rate(&sim, w, &w0_I), 0);
            ctl_camera_ideal(&f->fr, T_IE, sim.T_IG, &p_CM, &q_CM);
            p_CM = hil_v3_add(p_CM, rand_vec(sigma_p * sqrt(3.0)));
            q_CM = hil_quat_mul(hil_quat_exp(rand_vec(sigma_rad * sqrt(3.0))), q_CM);
            ctl_set_joints(ctl, t, t, sim.theta, w);
            ctl_set_gyro(ctl, t, t, 1, hil_m3_tmul_v(hil_quat_to_mat3(sim.q_IB), w0_I), sim.q_IB);
            ctl_set_camera(ctl, t, t, 1, p_CM, q_CM);
            ctl_output_t out;
            ck_assert_int_eq(ctl_cycle(ctl, t, &out), 0);
            ck_assert_msg(out.mode != CTL_MODE_ABORT, "%s: the controller aborted at %.2f s: %s", scenario,
                          (double)t * 1e-6, ctl_why_name(out.why));
            for (int j = 0; j < HIL_NJ; j++) {
                if (out.manoeuvre)
                    res->step_max = fmax(res->step_max, fabs(out.theta_dot_d[j] - prev[j]));
                prev[j] = cmd[j] = out.theta_dot_d[j];
            }
            if (out.mode == CTL_MODE_CAPTURED && !res->captured) {
                res->captured = 1;
                res->t_captured = (double)t * 1e-6;
                t_end = res->t_captured + c->check_after;
            }
        }
        E_prev = T_IE;
        for (int j = 0; j < HIL_NJ; j++) {
            double wn = w[j] + acc[j] * (double)H * 1e-6;
            w[j] = (acc[j] > 0.0 && wn > sp_r[j]) || (acc[j] < 0.0 && wn < sp_r[j]) ? sp_r[j] : wn;
        }
        ck_assert_int_eq(ctl_sim_step(&sim, w, (double)H * 1e-6), 0);
    }
    const rig_margins_t *m = rig_margins(rig);
    for (int j = 0; j < RIG_NJ; j++) {
        res->acc_use[j] = m->acc_peak[0][j] / rc.robot[0].qdd_max[j];
        if (m->joint_min[0][j] / DEG < res->limit_min_deg) {
            res->limit_min_deg = m->joint_min[0][j] / DEG;
            res->limit_joint = j + 1;
        }
    }
    ctl_destroy(ctl);
    rig_destroy(rig);
    g_free(sp);
    g_free(jp);
    g_free(rp);
    g_free(kp);
    g_free(fp);
}

static void load_ident(const fixture_t *f, ctl_config_t *ci)
{
    GError *err = NULL;
    char *cp = root_path("config/controller_ident.ini");
    hil_config_t *cfg = hil_config_load(cp, &err);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_msg(ctl_config_load(cfg, &f->robot, ci, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "?");
    hil_config_destroy(cfg);
    g_free(cp);
}

/* The shipped manoeuvre, run on the model with the real camera's noise
 * level (docs/CAMERA.md: <= 0.3 mm, 0.1 deg within 0.5 m; 0.2 mm and 0.05
 * deg here), is followed by the rig without a supervisor fault, with room
 * to spare; the manoeuvre before it (symmetric 0.9 rad tilts, no step
 * bound) is stopped by the supervisor on the previous rig placement, so the
 * check can fail. */
START_TEST(manoeuvre_stays_within_the_rig)
{
    static const char *const scn[] = {"config/scenario/paper.ini", "config/scenario/offnominal.ini",
                                      "config/scenario/turned_carrier.ini"};
    /* each scenario is a 150 s manoeuvre through the rig model: under the
     * sanitizers the first one (the same code paths; tests/testscale.h) */
    const size_t n_scn = T_SANITIZED ? 1 : sizeof scn / sizeof scn[0];
    for (size_t k = 0; k < n_scn; k++) {
        fixture_t f;
        load_fixture(&f, scn[k]);
        ctl_config_t ci;
        load_ident(&f, &ci);
        rig_follow_t r;
        rig_follow_run(&f, scn[k], &ci, 2e-4, 0.05 * DEG, 11 + k, 0, &r);
        printf("controller_test rig_ident %s faults %d captured %.2f s accel_use %.2f %.2f %.2f %.2f %.2f %.2f "
               "limit_min %.1f deg (joint %d) q5_min %.1f deg step_max %.5f rad/s\n",
               scn[k], r.faults, r.t_captured, r.acc_use[0], r.acc_use[1], r.acc_use[2], r.acc_use[3], r.acc_use[4],
               r.acc_use[5], r.limit_min_deg, r.limit_joint, r.q5_min_deg, r.step_max);
        ck_assert_msg(r.faults == 0, "%s: the rig stops the manoeuvre at %.3f s: %s", scn[k], r.t_fault, r.first);
        ck_assert_int_eq(r.captured, 1);
        for (int j = 0; j < RIG_NJ; j++)
            ck_assert_double_le(r.acc_use[j], 0.5);
        ck_assert_double_ge(r.limit_min_deg, 4.0); /* the supervisor keeps 2 deg */
        ck_assert_double_ge(r.q5_min_deg, 10.0);
        ck_assert_double_le(r.step_max, ci.man_accel_max * ci.period * (1.0 + 1e-9));
        ck_assert_double_gt(r.step_max, 0.5 * ci.man_accel_max * ci.period); /* the bound is reached: it acts */
    }
    if (T_SANITIZED) /* the two runs below repeat the paths above: the plain pass's */
        return;
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    ctl_config_t old;
    load_ident(&f, &old);
    const double amp[3] = {0.9, 0.9, 0.9}, pos[3] = {0.15, 0.3, 0.3};
    memcpy(old.man_amp_attitude, amp, sizeof amp);
    memcpy(old.man_amp_position, pos, sizeof pos);
    memset(old.man_offset_attitude, 0, sizeof old.man_offset_attitude);
    old.man_standoff = 0.5;
    old.man_accel_max = 10.0;
    /* on the previous rig placement (tests/rig_place.h: robot A's wrist near
     * q5 = 0) the supervisor stops it; the shipped placement takes it */
    rig_follow_t r;
    rig_follow_run(&f, "config/scenario/paper.ini", &old, 2e-4, 0.05 * DEG, 11, 1, &r);
    printf("controller_test rig_ident old manoeuvre, previous placement: faults %d, first at %.3f s: %s (q5_min %.1f "
           "deg)\n",
           r.faults, r.t_fault, r.first, r.q5_min_deg);
    ck_assert_int_gt(r.faults, 0);
    rig_follow_run(&f, "config/scenario/paper.ini", &old, 2e-4, 0.05 * DEG, 11, 0, &r);
    printf("controller_test rig_ident old manoeuvre, shipped placement: faults %d%s%s (q5_min %.1f deg, limit_min "
           "%.1f deg, joint %d)\n",
           r.faults, r.faults ? ": " : "", r.first, r.q5_min_deg, r.limit_min_deg, r.limit_joint);
}
END_TEST

START_TEST(old_placement_and_far_target_are_refused)
{
    fixture_t f;
    load_fixture(&f, "config/scenario/paper.ini");
    /* the first paper.ini: theta 2.6; 0.9; -2.0; 0.5; 1.0; 0.3 and G along 0.35; 0.2; 0.2 m */
    ctl_scenario_t s = f.scn;
    const double th[HIL_NJ] = {2.6, 0.9, -2.0, 0.5, 1.0, 0.3};
    memcpy(s.theta, th, sizeof th);
    s.rt_I = hil_v3(1.9080, 0.2146, 2.7878);
    s.q_IT = hil_quat_normalize(hil_quat(0.942809042, 0, -0.235702260, 0.235702260));
    s.q_TG = hil_quat_normalize(hil_quat(0.110832218, 0.454794672, 0.207391320, 0.858991773));
    ctl_check_t r;
    ck_assert_int_eq(ctl_check_scenario(&f.robot, &f.c, &f.fr, &s, &r), 0);
    printf("controller_test check old_placement: %s\n", r.why);
    ck_assert_int_eq(r.ok, 0);
    ck_assert(strlen(r.why) > 10);
    /* a target 2.5 m ahead: out of reach */
    s = f.scn;
    hil_xform_t T_IG = ctl_scenario_T_IG(&s);
    hil_vec3_t dir = hil_v3_normalize(hil_v3_sub(T_IG.p, hil_v3(0.001, -0.863, 1.718)));
    s.rt_I = hil_v3_axpy(s.rt_I, 2.0, dir);
    ck_assert_int_eq(ctl_check_scenario(&f.robot, &f.c, &f.fr, &s, &r), 0);
    printf("controller_test check far_target: %s\n", r.why);
    ck_assert_int_eq(r.ok, 0);
    /* behind the camera */
    s = f.scn;
    s.rt_I = hil_v3_axpy(s.rt_I, -1.0, dir);
    ck_assert_int_eq(ctl_check_scenario(&f.robot, &f.c, &f.fr, &s, &r), 0);
    ck_assert_int_eq(r.ok, 0);
}
END_TEST

START_TEST(scenario_without_truth_loads_and_checks)
{
    /* The controller never reads [truth]: a copy of paper.ini without it
     * loads, and hil-controller checks it (exit 0). */
    char *sp = root_path("config/scenario/paper.ini");
    char *text = NULL;
    ck_assert(g_file_get_contents(sp, &text, NULL, NULL));
    char *a = strstr(text, "[truth]"), *b = strstr(text, "[nominal]");
    ck_assert(a && b && b > a);
    memmove(a, b, strlen(b) + 1);
    ck_assert_ptr_null(strstr(text, "[truth]"));
    char *dir = tp_dir_new("hil-test-ctl");
    char *path = g_build_filename(dir, "notruth.ini", NULL);
    ck_assert(g_file_set_contents(path, text, -1, NULL));
    ctl_scenario_t s;
    GError *err = NULL;
    ck_assert_msg(ctl_scenario_load(path, &s, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_double_eq(s.m0_nom, 680.0);
    char arg[600], robot[512], cfg[512], frames[512];
    g_snprintf(arg, sizeof arg, "--check-scenario=%s", path);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/controller.ini", tp_root());
    g_snprintf(frames, sizeof frames, "--frames=%s/config/frames.ini", tp_root());
    pid_t pid = tp_spawnl(dir, "check", "hil-controller", robot, cfg, frames, arg, NULL);
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), 0);
    char *out = tp_read(dir, "check", "out");
    ck_assert_msg(strstr(out, "reachable") != NULL, "%s", out);
    g_free(out);
    g_free(path);
    g_free(text);
    g_free(sp);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(source_never_names_truth_or_rig_channels)
{
    /* Static: the controller's sources name no truth, rig or robot channel
     * and no [truth] group (the process test below checks it live). The
     * first three name the camera (they are the files meant). */
    static const char *const files[] = {"controller/controller.c", "controller/main_controller.c",
                                        "controller/controller.h", "controller/ctl_internal.h",
                                        "controller/ctl_motion.c", "controller/ctl_mode.c",
                                        "controller/ctl_est.c",    "controller/ctl_check.c"};
    static const char *const banned[] = {"PLANT_TRUTH", "RIG_STATE", "ROBOT_A", "ROBOT_B", "\"truth\"", "plant_truth"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char *p = root_path(files[i]), *text = NULL;
        ck_assert_msg(g_file_get_contents(p, &text, NULL, NULL), "%s", p);
        for (size_t k = 0; k < sizeof banned / sizeof banned[0]; k++)
            ck_assert_msg(strstr(text, banned[k]) == NULL, "%s names %s", files[i], banned[k]);
        if (i < 3)
            ck_assert_ptr_nonnull(strstr(text, i == 1 ? "CAMERA" : "ctl_set_camera"));
        g_free(text);
        g_free(p);
    }
}
END_TEST

/* ---- the process ------------------------------------------------------------------ */

typedef struct watch {
    int64_t rejects[8];
    int64_t msgs_in;
    int hb;
    int status_n, mode, reason;
    int cmd_n, cmd_hold_zero, cmd_moving;
} watch_t;

static void on_hb(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    watch_t *w = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (strcmp(hb.name, "hil-controller") == 0) {
        memcpy(w->rejects, hb.rejects, sizeof w->rejects);
        w->msgs_in = hb.msgs_in;
        w->hb++;
    }
    hil_heartbeat_t_decode_cleanup(&hb);
}

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    watch_t *w = user;
    hil_controller_status_t m;
    if (hil_controller_status_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    w->status_n++;
    w->mode = m.mode;
    w->reason = m.reason;
    hil_controller_status_t_decode_cleanup(&m);
}

static void on_cmd(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    watch_t *w = user;
    hil_joint_cmd_t m;
    if (hil_joint_cmd_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    w->cmd_n++;
    int zero = 1;
    for (int i = 0; i < 6; i++)
        zero = zero && m.theta_dot_d[i] == 0.0;
    if (zero && m.mode == HIL_JOINT_CMD_T_MODE_HOLD)
        w->cmd_hold_zero++;
    else
        w->cmd_moving++;
    hil_joint_cmd_t_decode_cleanup(&m);
}

static int pump_until(lcm_t *lcm, watch_t *w, int (*done)(const watch_t *, const void *), const void *arg,
                      int64_t timeout_us)
{
    int64_t end = tp_mono_us() + timeout_us;
    while (!done(w, arg)) {
        if (tp_mono_us() > end)
            return 0;
        tp_pump(lcm, 20);
    }
    return 1;
}

static int have_rejects(const watch_t *w, const void *arg)
{
    const int64_t *want = arg;
    if (!w->hb)
        return 0;
    for (int r = 0; r < 8; r++)
        if (w->rejects[r] < want[r])
            return 0;
    return 1;
}

static int is_abort(const watch_t *w, const void *arg)
{
    (void)arg;
    return w->mode == HIL_CONTROLLER_STATUS_T_MODE_ABORT;
}

static void publish(lcm_t *lcm, const char *ch, const void *buf, int n)
{
    ck_assert_int_eq(lcm_publish(lcm, ch, buf, n), 0);
}

START_TEST(process_counts_bad_input_holds_and_aborts)
{
    char *url = tp_url(0);
    char *dir = tp_dir_new("hil-test-ctlproc");
    /* a config that aborts 2 s after the inputs stop */
    char *cp = root_path("config/controller.ini"), *text = NULL;
    ck_assert(g_file_get_contents(cp, &text, NULL, NULL));
    GString *g = g_string_new(text);
    ck_assert_int_eq(g_string_replace(g, "input_lost = 5", "input_lost = 2", 1), 1);
    char *cfg = g_build_filename(dir, "ctl.ini", NULL);
    ck_assert(g_file_set_contents(cfg, g->str, -1, NULL));
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    watch_t w = {0};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb, &w);
    lcm_subscribe(lcm, "CONTROLLER_STATUS", on_status, &w);
    lcm_subscribe(lcm, "JOINT_CMD", on_cmd, &w);
    char url_arg[128], robot[512], cfg_arg[600], frames[512], scen[512], est[512];
    g_snprintf(est, sizeof est, "--estimator=%s/config/estimator.ini", tp_root());
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(cfg_arg, sizeof cfg_arg, "--config=%s", cfg);
    g_snprintf(frames, sizeof frames, "--frames=%s/config/frames.ini", tp_root());
    g_snprintf(scen, sizeof scen, "--scenario=%s/config/scenario/paper.ini", tp_root());
    pid_t pid = tp_spawnl(dir, "ctl", "hil-controller", robot, cfg_arg, frames, scen, est, url_arg, NULL);
    int64_t none[8] = {0};
    ck_assert_msg(pump_until(lcm, &w, have_rejects, none, 20000000), "no heartbeat");

    uint8_t buf[8192];
    int64_t now = hil_wall_utime();
    hil_joint_state_t js = {.utime = now, .seq = 1};
    js.theta[0] = NAN;
    int n = hil_joint_state_t_encode(buf, 0, sizeof buf, &js);
    publish(lcm, "JOINT_STATE", buf, n);     /* NaN */
    publish(lcm, "JOINT_STATE", buf, n - 7); /* truncated */
    hil_gyro_t gy = {.utime = now, .seq = 1, .valid = 1, .q_IB = {1, 0, 0, 0}};
    int ng = hil_gyro_t_encode(buf, 0, sizeof buf, &gy);
    publish(lcm, "JOINT_STATE", buf, ng); /* wrong type on the channel */
    gy.seq = 2;
    gy.q_IB[1] = 0.5; /* not a unit quaternion */
    ng = hil_gyro_t_encode(buf, 0, sizeof buf, &gy);
    publish(lcm, "GYRO", buf, ng);
    gy.seq = 3;
    gy.q_IB[1] = 0.0;
    gy.utime = now - 60000000; /* a minute old */
    ng = hil_gyro_t_encode(buf, 0, sizeof buf, &gy);
    publish(lcm, "GYRO", buf, ng);
    int32_t ids[1] = {3};
    hil_camera_pose_t cam = {.utime = now, .seq = 1, .status = 0, .n_tags = 1, .tag_ids = ids, .q_CM = {1, 0, 0, 0}};
    cam.p_CM[2] = -0.4; /* behind the camera */
    int nc = hil_camera_pose_t_encode(buf, 0, sizeof buf, &cam);
    publish(lcm, "CAMERA_POSE", buf, nc);
    cam.seq = 2;
    cam.status = HIL_CAMERA_POSE_T_STATUS_NO_DETECTION; /* a valid message: target not seen */
    nc = hil_camera_pose_t_encode(buf, 0, sizeof buf, &cam);
    publish(lcm, "CAMERA_POSE", buf, nc);
    publish(lcm, "CAMERA_POSE", buf, nc); /* duplicate */
    int64_t want[8] = {0};
    want[HIL_REJECT_NONFINITE] = 1;
    want[HIL_REJECT_DECODE] = 1;
    want[HIL_REJECT_FINGERPRINT] = 1;
    want[HIL_REJECT_RANGE] = 2;
    want[HIL_REJECT_STALE] = 1;
    want[HIL_REJECT_DUPLICATE] = 1;
    ck_assert_msg(pump_until(lcm, &w, have_rejects, want, 10000000),
                  "rejects: decode %ld fp %ld nan %ld range %ld dup %ld stale %ld", (long)w.rejects[0],
                  (long)w.rejects[1], (long)w.rejects[2], (long)w.rejects[3], (long)w.rejects[5], (long)w.rejects[7]);
    ck_assert_int_le(w.msgs_in, 1); /* only the no-detection message was taken */

    /* Truth, rig and robot channels: a subscriber would count these
     * garbage buffers as rejects; the controller hears nothing. */
    int64_t rej_before = 0;
    for (int r = 0; r < 8; r++)
        rej_before += w.rejects[r];
    static const char *const foreign[] = {"PLANT_TRUTH", "RIG_STATE", "ROBOT_A_STATE", "ROBOT_B_STATE", "ROBOT_A_CMD"};
    for (int k = 0; k < 5; k++)
        publish(lcm, foreign[k], "garbage-garbage-garbage", 23);
    /* a positive control on a channel it does subscribe */
    publish(lcm, "GYRO", "garbage-garbage-garbage", 23);
    want[HIL_REJECT_FINGERPRINT] = 2;
    ck_assert(pump_until(lcm, &w, have_rejects, want, 10000000));
    int64_t rej_after = 0;
    for (int r = 0; r < 8; r++)
        rej_after += w.rejects[r];
    ck_assert_int_eq(rej_after, rej_before + 1);

    /* nothing valid arrived: zero rates, held; abort after input_lost */
    ck_assert(pump_until(lcm, &w, is_abort, NULL, 20000000));
    ck_assert_int_eq(w.reason, HIL_CONTROLLER_STATUS_T_REASON_INPUT_LOST);
    ck_assert_int_ge(w.cmd_n, 4);
    ck_assert_int_eq(w.cmd_moving, 0);
    ck_assert_int_eq(waitpid(pid, NULL, WNOHANG), 0); /* still running */
    kill(pid, SIGTERM);
    ck_assert_int_eq(tp_wait(pid, 10000000, lcm), 0);
    lcm_destroy(lcm);
    g_string_free(g, TRUE);
    g_free(cfg);
    g_free(text);
    g_free(cp);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

START_TEST(bad_config_is_one_line_and_exit_2)
{
    char *dir = tp_dir_new("hil-test-ctlcfg");
    char *cp = root_path("config/controller.ini"), *text = NULL;
    ck_assert(g_file_get_contents(cp, &text, NULL, NULL));
    static const char *const edits[][2] = {
        {"[check]\n", "[check]\nmargn = 3\n"},         /* unknown key */
        {"dwell = 3", "dwell = fast"},                 /* not a number */
        {"K = 0.3; 0.3; 0.3;", "K = 0.3; -0.3; 0.3;"}, /* out of range */
    };
    static const char *const names[] = {"margn", "dwell", "K"};
    for (int k = 0; k < 3; k++) {
        GString *g = g_string_new(text);
        ck_assert_int_eq(g_string_replace(g, edits[k][0], edits[k][1], 1), 1);
        char *bad = g_build_filename(dir, "bad.ini", NULL);
        ck_assert(g_file_set_contents(bad, g->str, -1, NULL));
        char cfg[600], robot[512];
        g_snprintf(cfg, sizeof cfg, "--config=%s", bad);
        g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
        pid_t pid = tp_spawnl(dir, "ctl", "hil-controller", robot, cfg, NULL);
        ck_assert_int_eq(tp_wait(pid, 20000000, NULL), 2);
        char *err = tp_read(dir, "ctl", "err");
        size_t len = strlen(err);
        ck_assert_msg(strstr(err, "bad.ini:") && strstr(err, names[k]), "%s", err);
        ck_assert_msg(len > 0 && err[len - 1] == '\n' && memchr(err, '\n', len - 1) == NULL, "not one line: %s", err);
        g_free(err);
        g_free(bad);
        g_string_free(g, TRUE);
    }
    g_free(text);
    g_free(cp);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("controller");
    TCase *core = tcase_create("core");
    tcase_set_timeout(core, 120);
    tcase_add_test(core, relative_pose_matches_independent_camera_model);
    tcase_add_test(core, capture_pose_gives_zero_error_and_frames_agree_with_docs);
    tcase_add_test(core, motion_is_K_e_plus_v_t_and_limits_keep_direction);
    tcase_add_test(core, ik_with_true_mass_properties_gives_the_commanded_twist);
    tcase_add_test(core, model_loop_captures_from_random_offsets);
    tcase_add_test(core, dead_reckoning_follows_the_free_floating_motion);
    tcase_add_test(core, waits_for_every_input_then_approaches);
    tcase_add_test(core, waiting_too_long_aborts);
    tcase_add_test(core, lost_target_is_safe_then_abort);
    tcase_add_test(core, stale_gyro_is_safe_and_recovers);
    tcase_add_test(core, implausible_estimate_refused_never_aborts);
    tcase_add_test(core, joint_near_limit_aborts);
    tcase_add_test(core, inputs_are_validated_by_reason);
    tcase_add_test(core, captured_needs_the_whole_dwell_window);
    tcase_add_test(core, measurements_interpolate_to_the_camera_time);
    tcase_add_test(core, estimator_in_the_loop_gets_one_sample_per_frame);
    tcase_add_test(core, every_shipped_scenario_passes_the_check);
    tcase_add_test(core, old_placement_and_far_target_are_refused);
    tcase_add_test(core, identification_manoeuvre_is_checked);
    tcase_add_test(core, manoeuvre_stays_within_the_rig);
    tcase_add_test(core, source_never_names_truth_or_rig_channels);
    suite_add_tcase(s, core);
    TCase *proc = tcase_create("process");
    tcase_set_timeout(proc, 120);
    tcase_add_test(proc, scenario_without_truth_loads_and_checks);
    tcase_add_test(proc, process_counts_bad_input_holds_and_aborts);
    tcase_add_test(proc, bad_config_is_one_line_and_exit_2);
    suite_add_tcase(s, proc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
