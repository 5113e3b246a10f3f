/* Joint electronic simulator core (plant/joints.h): servo step response
 * against a rigid inertia per joint integrated at 1 ms under the 25 ms
 * torque hold, watchdog, limits, missing truth, input checks. No LCM. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_linalg.h"
#include "common/hil_robot.h"
#include "plant/joints.h"

static hil_robot_t robot;
static joints_config_t cfg;  /* config/joints.ini */
static joints_config_t fast; /* the same with no set point slew: the loop's own step response */

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r ? r : ".";
}

static void setup(void)
{
    GError *err = NULL;
    char path[512];
    snprintf(path, sizeof path, "%s/config/robot/table1.ini", root());
    if (hil_robot_load(path, &robot, &err) != 0)
        ck_abort_msg("robot: %s", err->message);
    snprintf(path, sizeof path, "%s/config/joints.ini", root());
    hil_config_t *c = hil_config_load(path, &err);
    ck_assert_msg(c, "joints.ini: %s", err ? err->message : "?");
    if (joints_config_load(c, &cfg, &err) != 0 || hil_config_finish(c, &err) != 0)
        ck_abort_msg("joints.ini: %s", err->message);
    hil_config_destroy(c);
    fast = cfg;
    fast.accel_max = 100.0;
}

/* The test's plant: the arm as a rigid multibody with the joint-space
 * inertia rho * H*(theta) (joints_mass_matrix; no velocity terms: at these
 * rates they are below 1e-3 of the torques), integrated at 1 ms with the
 * torque held for a cycle. The servo is given the truth delay_us old. The
 * real ODE plant is in tests/test_servo.c. */
typedef struct sim {
    joints_t *j;
    double theta[HIL_NJ], w[HIL_NJ];
    double hist_theta[64][HIL_NJ], hist_w[64][HIL_NJ]; /* 1 ms history ring */
    int64_t t_us;
    double rho;
    int64_t delay_us;
    int refresh; /* re-send cmd every cycle (a live controller) */
    double cmd[HIL_NJ];
    int mode;
    joints_output_t out;
} sim_t;

static void sim_init(sim_t *s, const joints_config_t *c, double rho, int64_t delay_us, uint64_t seed)
{
    memset(s, 0, sizeof(*s));
    s->j = joints_create(c, &robot, seed);
    ck_assert_ptr_nonnull(s->j);
    s->rho = rho;
    s->delay_us = delay_us;
}

/* A controller that keeps sending r. */
static void sim_command(sim_t *s, const double r[HIL_NJ], int mode)
{
    memcpy(s->cmd, r, sizeof s->cmd);
    s->mode = mode;
    s->refresh = 1;
}

static void sim_record(sim_t *s)
{
    int slot = (int)((s->t_us / 1000) % 64);
    memcpy(s->hist_theta[slot], s->theta, sizeof s->theta);
    memcpy(s->hist_w[slot], s->w, sizeof s->w);
}

/* One 25 ms cycle: truth -> joints_step -> 25 x 1 ms of the plant. */
static void sim_cycle(sim_t *s)
{
    joints_truth_t tr;
    int64_t ts = s->t_us - s->delay_us;
    if (ts < 0)
        ts = 0;
    int slot = (int)((ts / 1000) % 64);
    if (s->t_us == 0)
        sim_record(s);
    tr.utime = ts;
    memcpy(tr.theta, s->hist_theta[slot], sizeof tr.theta);
    memcpy(tr.theta_dot, s->hist_w[slot], sizeof tr.theta_dot);
    joints_set_truth(s->j, s->t_us, &tr);
    if (s->refresh)
        joints_set_command(s->j, s->t_us, s->cmd, s->mode);
    joints_step(s->j, s->t_us, &s->out);
    int n = (int)llround(cfg.dt * 1000.0);
    for (int k = 0; k < n; k++) {
        double H[HIL_NJ * HIL_NJ], acc[HIL_NJ];
        ck_assert_int_eq(joints_mass_matrix(&robot, s->theta, H), 0);
        ck_assert_int_eq(hil_la_solve(HIL_NJ, H, s->out.tau, acc), 0);
        for (int i = 0; i < HIL_NJ; i++) {
            s->w[i] += acc[i] / s->rho * 1e-3;
            s->theta[i] += s->w[i] * 1e-3;
        }
        s->t_us += 1000;
        sim_record(s);
    }
}

/* Cycles until every joint's true rate stays within 2 % of r (run for ncyc). */
static int settle_cycles(sim_t *s, const double r[HIL_NJ], int ncyc, double *overshoot)
{
    int last_out = 0;
    *overshoot = 0.0;
    for (int k = 1; k <= ncyc; k++) {
        sim_cycle(s);
        if (getenv("JOINTS_TRACE"))
            printf("# %3d %9.6f %9.6f %9.6f %9.6f %9.6f %9.6f\n", k, s->w[0], s->w[1], s->w[2], s->w[3], s->w[4],
                   s->w[5]);
        for (int i = 0; i < HIL_NJ; i++) {
            if (fabs(s->w[i] - r[i]) > 0.02 * fabs(r[i]))
                last_out = k;
            *overshoot = fmax(*overshoot, (s->w[i] - r[i]) / r[i]);
        }
    }
    return last_out;
}

START_TEST(test_axis_inertia_table1)
{
    /* Composite inertias about the joint axes at theta = 0 (hand check of
     * Table 1 with the axes of table1.ini: link 6 about x is its Ixx). */
    const double want[HIL_NJ] = {12.654, 12.729, 6.648, 1.873, 1.493, 0.91};
    double th[HIL_NJ] = {0};
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq_tol(joints_axis_inertia(&robot, th, i), want[i], 1e-3);
}
END_TEST

START_TEST(test_step_settles_as_config_implies)
{
    int implied = joints_settle_cycles(&cfg);
    ck_assert_int_gt(implied, 0);
    ck_assert_int_le(implied, 10); /* "settling in a few cycles": within one 250 ms controller cycle */
    const double r[HIL_NJ] = {0.05, -0.05, 0.04, 0.06, -0.06, 0.08};
    const int64_t delays[] = {0, 10000};
    for (unsigned d = 0; d < 2; d++) {
        sim_t s;
        sim_init(&s, &fast, 1.0, delays[d], 7);
        sim_command(&s, r, JOINTS_MODE_RATE);
        double ov;
        int n = settle_cycles(&s, r, 30, &ov);
        printf("# step, truth %3lld ms old: settled in %d cycles (%.0f ms), implied %d; overshoot %.1f %%\n",
               (long long)(delays[d] / 1000), n, n * cfg.dt * 1e3, implied, ov * 100.0);
        /* Friction (fed forward at the noisy measured rate), noise and
         * the 1 ms plant are not in the implied number: allow three
         * cycles (measured: 12). */
        ck_assert_int_le(n, implied + 3);
        ck_assert_int_eq((int)s.out.flags_torque, 0);
        ck_assert_int_eq(s.out.watchdog, 0);
        ck_assert_int_eq(s.out.truth_ok, 1);
        joints_destroy(s.j);
    }
}
END_TEST

START_TEST(test_step_robust_to_inertia_error)
{
    /* The plant's effective inertia differs from the scheduled one (free
     * floating, reflected rotor): stable and settled within 30 cycles for
     * a factor 0.5..2, with the 10 ms old truth of a 100 Hz plant. */
    const double r[HIL_NJ] = {0.05, -0.05, 0.04, 0.06, -0.06, 0.08};
    const double rhos[] = {0.5, 0.7, 1.4, 2.0};
    for (unsigned k = 0; k < 4; k++) {
        sim_t s;
        sim_init(&s, &fast, rhos[k], 10000, 3);
        sim_command(&s, r, JOINTS_MODE_RATE);
        double ov;
        int n = settle_cycles(&s, r, 60, &ov);
        printf("# step, J x %.1f: settled in %d cycles, overshoot %.1f %%\n", rhos[k], n, ov * 100.0);
        ck_assert_int_le(n, 30);
        ck_assert(ov < 0.3);
        joints_destroy(s.j);
    }
}
END_TEST

START_TEST(test_torque_limit_antiwindup)
{
    /* A tiny motor current limit: the servo saturates, flags it, and once
     * at speed settles without the windup overshoot. */
    joints_config_t c = fast;
    for (int i = 0; i < HIL_NJ; i++)
        c.joint[i].tau_max = 0.1 * cfg.joint[i].tau_max;
    const double r[HIL_NJ] = {0.08, 0.08, 0.08, 0.08, 0.08, 0.08};
    sim_t s;
    sim_init(&s, &c, 1.0, 0, 5);
    sim_command(&s, r, JOINTS_MODE_RATE);
    sim_cycle(&s);
    ck_assert_uint_ne(s.out.flags_torque, 0); /* the binding joint is flagged */
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert(fabs(s.out.tau_motor[i]) <= c.joint[i].tau_max * (1 + 1e-12));
    double ov;
    int n = settle_cycles(&s, r, 200, &ov);
    printf("# saturated step: settled after %d cycles, overshoot %.1f %%\n", n, ov * 100.0);
    ck_assert(ov < 0.1);
    ck_assert_int_lt(n, 200);
    joints_destroy(s.j);
}
END_TEST

START_TEST(test_watchdog_ramps_to_zero)
{
    const double r[HIL_NJ] = {0.08, -0.08, 0.08, -0.08, 0.08, -0.08};
    sim_t s;
    sim_init(&s, &fast, 1.0, 10000, 11);
    joints_set_command(s.j, 0, r, JOINTS_MODE_RATE);
    int64_t t_flag = -1, t_sp0 = -1, t_w0 = -1;
    for (int k = 0; k < 120; k++) {
        sim_cycle(&s);
        int64_t t = s.t_us - (int64_t)llround(cfg.dt * 1e6); /* the cycle's time */
        if (s.out.watchdog && t_flag < 0)
            t_flag = t;
        if (!s.out.watchdog)
            ck_assert_double_eq_tol(s.out.theta_dot_sp[0], r[0], 1e-12);
        int zero = 1, wzero = 1;
        for (int i = 0; i < HIL_NJ; i++) {
            zero &= s.out.theta_dot_sp[i] == 0.0;
            wzero &= fabs(s.w[i]) < 0.02 * 0.08;
        }
        if (t_flag >= 0 && zero && t_sp0 < 0)
            t_sp0 = t;
        if (t_sp0 >= 0 && wzero && t_w0 < 0)
            t_w0 = t;
        if (getenv("JOINTS_TRACE"))
            printf("#wd %3d %9.6f %9.6f %9.6f %9.6f %9.6f %9.6f\n", k, s.w[0], s.w[1], s.w[2], s.w[3], s.w[4], s.w[5]);
    }
    double ramp = 0.08 / cfg.hold_decel;
    printf(
        "# watchdog: flagged at %.3f s (timeout %.3f s), set point 0 at %.3f s (ramp %.3f s), rate < 2 %% at %.3f s\n",
        t_flag * 1e-6, cfg.watchdog_timeout, t_sp0 * 1e-6, ramp, t_w0 * 1e-6);
    ck_assert(t_flag * 1e-6 > cfg.watchdog_timeout && t_flag * 1e-6 <= cfg.watchdog_timeout + cfg.dt);
    ck_assert(t_sp0 >= 0 && (t_sp0 - t_flag) * 1e-6 <= ramp + cfg.dt);
    ck_assert(t_w0 >= 0 && (t_w0 - t_sp0) * 1e-6 <= 20 * cfg.dt); /* measured 15 cycles */
    ck_assert_int_eq(s.out.watchdog, 1);

    /* The next valid command resumes. */
    joints_set_command(s.j, s.t_us, r, JOINTS_MODE_RATE);
    sim_cycle(&s);
    ck_assert_int_eq(s.out.watchdog, 0);
    ck_assert_double_eq_tol(s.out.theta_dot_sp[2], r[2], 1e-12);
    joints_destroy(s.j);
}
END_TEST

START_TEST(test_mode_hold_ramps)
{
    const double r[HIL_NJ] = {0.08, 0, 0, 0, 0, 0};
    sim_t s;
    sim_init(&s, &fast, 1.0, 0, 1);
    joints_set_command(s.j, 0, r, JOINTS_MODE_RATE);
    for (int k = 0; k < 10; k++)
        sim_cycle(&s);
    joints_set_command(s.j, s.t_us, r, JOINTS_MODE_HOLD);
    sim_cycle(&s);
    ck_assert_int_eq(s.out.hold, 1);
    ck_assert_int_eq(s.out.watchdog, 0);
    ck_assert_double_eq_tol(s.out.theta_dot_sp[0], 0.08 - cfg.hold_decel * cfg.dt, 1e-12);
    joints_destroy(s.j);
}
END_TEST

START_TEST(test_rate_limit_clamps_and_flags)
{
    double r[HIL_NJ] = {0.2, -0.2, 0.01, 0, 0, 0.5};
    sim_t s;
    sim_init(&s, &fast, 1.0, 0, 1);
    ck_assert_int_eq(joints_check_command(s.j, r, JOINTS_MODE_RATE), JOINTS_INPUT_OK);
    joints_set_command(s.j, 0, r, JOINTS_MODE_RATE);
    sim_cycle(&s);
    ck_assert_uint_eq(s.out.flags_rate, (1u << 0) | (1u << 1) | (1u << 5));
    ck_assert_double_eq_tol(s.out.theta_dot_sp[0], robot.theta_dot_max[0], 1e-15);
    ck_assert_double_eq_tol(s.out.theta_dot_sp[1], -robot.theta_dot_max[1], 1e-15);
    ck_assert_double_eq_tol(s.out.theta_dot_sp[2], 0.01, 1e-15);
    joints_destroy(s.j);
}
END_TEST

START_TEST(test_angle_limit_brakes_and_flags)
{
    /* Joint 4 driven at full rate towards theta_max from 0.3 rad away:
     * clamped and flagged near the limit, stops inside it, and may leave it. */
    double r[HIL_NJ] = {0, 0, 0, 0.08, 0, 0};
    sim_t s;
    sim_init(&s, &fast, 1.0, 10000, 1);
    s.theta[3] = robot.theta_max[3] - 0.3;
    sim_command(&s, r, JOINTS_MODE_RATE);
    double th_max = -1e9;
    int flagged = 0;
    for (int k = 0; k < 400; k++) {
        sim_cycle(&s);
        th_max = fmax(th_max, s.theta[3]);
        flagged |= (s.out.flags_angle >> 3) & 1;
        ck_assert_uint_eq(s.out.flags_angle & ~(1u << 3), 0);
    }
    printf("# angle limit: closest approach %.2e rad inside theta_max (margin %.3f), final rate %.1e\n",
           robot.theta_max[3] - th_max, cfg.limit_margin, s.w[3]);
    ck_assert(flagged);
    ck_assert(th_max < robot.theta_max[3]);
    ck_assert(th_max > robot.theta_max[3] - 2.0 * cfg.limit_margin);
    ck_assert(fabs(s.w[3]) < 1e-3);
    /* Away from the limit is not clamped. */
    r[3] = -0.05;
    sim_command(&s, r, JOINTS_MODE_RATE);
    sim_cycle(&s);
    ck_assert_uint_eq(s.out.flags_angle, 0);
    ck_assert_double_eq_tol(s.out.theta_dot_sp[3], -0.05, 1e-15);
    joints_destroy(s.j);
}
END_TEST

START_TEST(test_no_truth_zero_torque)
{
    joints_t *j = joints_create(&cfg, &robot, 1);
    double r[HIL_NJ] = {0.05, 0.05, 0.05, 0.05, 0.05, 0.05};
    joints_set_command(j, 0, r, JOINTS_MODE_RATE);
    joints_output_t out;
    joints_step(j, 0, &out);
    ck_assert_int_eq(out.truth_ok, 0);
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq(out.tau[i], 0.0);

    joints_truth_t tr = {.utime = 0};
    joints_set_truth(j, 0, &tr);
    joints_step(j, 25000, &out);
    ck_assert_int_eq(out.truth_ok, 1);
    ck_assert(out.tau[0] != 0.0);
    /* The producer falls silent: zero torque once truth_timeout has passed. */
    int64_t t = (int64_t)llround(cfg.truth_timeout * 1e6);
    joints_set_command(j, t, r, JOINTS_MODE_RATE);
    joints_step(j, t, &out);
    ck_assert_int_eq(out.truth_ok, 1);
    joints_step(j, t + 25000, &out);
    ck_assert_int_eq(out.truth_ok, 0);
    ck_assert_int_eq(out.watchdog, 0);
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq(out.tau[i], 0.0);
    joints_destroy(j);
}
END_TEST

START_TEST(test_input_checks)
{
    joints_t *j = joints_create(&cfg, &robot, 1);
    double r[HIL_NJ] = {0};
    ck_assert_int_eq(joints_check_command(j, r, JOINTS_MODE_RATE), JOINTS_INPUT_OK);
    ck_assert_int_eq(joints_check_command(j, r, 7), JOINTS_INPUT_RANGE);
    r[2] = NAN;
    ck_assert_int_eq(joints_check_command(j, r, JOINTS_MODE_RATE), JOINTS_INPUT_NONFINITE);
    r[2] = INFINITY;
    ck_assert_int_eq(joints_check_command(j, r, JOINTS_MODE_RATE), JOINTS_INPUT_NONFINITE);
    r[2] = cfg.cmd_rate_reject * 1.01;
    ck_assert_int_eq(joints_check_command(j, r, JOINTS_MODE_RATE), JOINTS_INPUT_RANGE);
    joints_truth_t tr = {0};
    ck_assert_int_eq(joints_check_truth(&tr), JOINTS_INPUT_OK);
    tr.theta_dot[5] = NAN;
    ck_assert_int_eq(joints_check_truth(&tr), JOINTS_INPUT_NONFINITE);
    tr.theta_dot[5] = 0;
    tr.theta[0] = 100.0;
    ck_assert_int_eq(joints_check_truth(&tr), JOINTS_INPUT_RANGE);
    joints_destroy(j);
}
END_TEST

START_TEST(test_encoder_and_noise_repeatable)
{
    joints_output_t a, b;
    joints_truth_t tr = {.utime = 5, .theta = {0.1234567, -1.0, 0, 0, 0, 0}, .theta_dot = {0.01}};
    double r[HIL_NJ] = {0};
    joints_t *j1 = joints_create(&cfg, &robot, 42), *j2 = joints_create(&cfg, &robot, 42),
             *j3 = joints_create(&cfg, &robot, 43);
    double sum2 = 0.0;
    int n = 2000;
    for (int k = 0; k < n; k++) {
        int64_t t = k * 25000;
        tr.utime = t;
        joints_set_command(j1, t, r, JOINTS_MODE_RATE);
        joints_set_command(j2, t, r, JOINTS_MODE_RATE);
        joints_set_truth(j1, t, &tr);
        joints_set_truth(j2, t, &tr);
        joints_set_truth(j3, t, &tr);
        joints_step(j1, t, &a);
        joints_step(j2, t, &b);
        ck_assert_mem_eq(&a, &b, sizeof a);
        sum2 += (a.theta_dot_meas[0] - 0.01) * (a.theta_dot_meas[0] - 0.01);
        joints_step(j3, t, &b);
    }
    ck_assert(a.theta_dot_meas[0] != b.theta_dot_meas[0]);
    ck_assert_int_eq(a.truth_utime, tr.utime);
    /* Rate noise sigma within 4 / sqrt(2 n) relative (chi-square, n samples). */
    double sigma = sqrt(sum2 / n), want = cfg.joint[0].rate_noise;
    ck_assert(fabs(sigma - want) < 4.0 / sqrt(2.0 * n) * want);
    /* Encoder: a multiple of 2 pi / 2^bits, within half a count. */
    double lsb = 2.0 * M_PI / ldexp(1.0, (int)cfg.joint[0].encoder_bits);
    ck_assert_double_eq_tol(a.theta_meas[0] / lsb, nearbyint(a.theta_meas[0] / lsb), 1e-6);
    ck_assert(fabs(a.theta_meas[0] - tr.theta[0]) <= 0.5 * lsb);
    joints_destroy(j1);
    joints_destroy(j2);
    joints_destroy(j3);
}
END_TEST

START_TEST(test_friction_holds_at_rest)
{
    /* A joint at rest with a set point of zero stays at rest: friction and
     * the servo absorb the noise-driven torques (regularised Coulomb: no
     * stick-slip chatter on the 25 ms hold). */
    joints_config_t c = cfg;
    sim_t s;
    sim_init(&s, &c, 1.0, 0, 9);
    double r[HIL_NJ] = {0};
    sim_command(&s, r, JOINTS_MODE_RATE);
    for (int k = 0; k < 40; k++)
        sim_cycle(&s);
    for (int i = 0; i < HIL_NJ; i++) {
        ck_assert(fabs(s.out.tau_motor[i]) < c.joint[i].coulomb);
        ck_assert(fabs(s.w[i]) < 10.0 * c.joint[i].rate_noise);
        ck_assert(fabs(s.theta[i]) < 1e-4);
    }
    joints_destroy(s.j);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("joints");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, NULL);
    tcase_add_test(tc, test_axis_inertia_table1);
    tcase_add_test(tc, test_step_settles_as_config_implies);
    tcase_add_test(tc, test_step_robust_to_inertia_error);
    tcase_add_test(tc, test_torque_limit_antiwindup);
    tcase_add_test(tc, test_watchdog_ramps_to_zero);
    tcase_add_test(tc, test_mode_hold_ramps);
    tcase_add_test(tc, test_rate_limit_clamps_and_flags);
    tcase_add_test(tc, test_angle_limit_brakes_and_flags);
    tcase_add_test(tc, test_no_truth_zero_torque);
    tcase_add_test(tc, test_input_checks);
    tcase_add_test(tc, test_encoder_and_noise_repeatable);
    tcase_add_test(tc, test_friction_holds_at_rest);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
