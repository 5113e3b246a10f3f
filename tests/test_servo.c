/* The joint servo (plant/joints.h) on the real ODE plant (plant/plant.h),
 * in the timing of a lockstep run, without a bus (tests/servo_sim.h):
 *
 * - regressions of issue 7 defect 2, the hil-jog reproductions
 *   ../shared/repro/jog-joint3-to-limit.ini and jog-all-to-limits.ini:
 *   from the paper scenario's start a jogged joint must stop inside its
 *   limit, the others must stay put, rates must stay within the limit and
 *   the arm must come to rest after MODE_HOLD;
 * - the servo property test: seeded random rate profiles inside the
 *   limits from random configurations inside the limits, many short runs:
 *   no limit crossing, rates within the limit, at rest after the hold;
 * - a cross-check of joints_mass_matrix() against the plant's response.
 *
 * Prints "servo_test NAME VALUE" lines (docs/JOINTS_GYRO.md quotes them). */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_linalg.h"
#include "common/hil_robot.h"
#include "plant/joints.h"
#include "plant/plant.h"
#include "tests/servo_sim.h"
#include "tests/testrand.h"
#include "tests/testscale.h"

static hil_robot_t robot; /* the true robot (the scenario's carrier) */
static joints_config_t cfg;
static plant_scenario_t scn;

/* Rates may exceed theta_dot_max by the servo's overshoot (measured: 0.12 %
 * in the property test). */
#define RATE_TOL 1.02

static char *root_path(const char *rel)
{
    const char *root = getenv("HIL_ROOT");
    return g_build_filename(root ? root : ".", rel, NULL);
}

static void setup(void)
{
    GError *err = NULL;
    char *rp = root_path("config/robot/table1.ini"), *sp = root_path("config/scenario/paper.ini"),
         *jp = root_path("config/joints.ini");
    if (hil_robot_load(rp, &robot, &err) != 0 || plant_scenario_load(sp, &scn, &err) != 0)
        ck_abort_msg("config: %s", err->message);
    plant_scenario_set_carrier(&scn, &robot);
    /* The defect's repro start: the paper scenario's initial pose before
     * issue 11 moved it (the jog thresholds below were set there). */
    const double repro_theta[HIL_NJ] = {2.6, 0.9, -2.0, 0.5, 1.0, 0.3};
    memcpy(scn.init.theta, repro_theta, sizeof repro_theta);
    hil_config_t *c = hil_config_load(jp, &err);
    ck_assert_msg(c, "joints.ini: %s", err ? err->message : "?");
    if (joints_config_load(c, &cfg, &err) != 0 || hil_config_finish(c, &err) != 0)
        ck_abort_msg("joints.ini: %s", err->message);
    hil_config_destroy(c);
    g_free(rp);
    g_free(sp);
    g_free(jp);
    ck_assert_int_eq(plant_global_init(), PLANT_OK);
}

static void teardown(void) { plant_global_close(); }

typedef struct run_stats {
    double theta_lo_margin[HIL_NJ]; /* rad, closest approach to theta_min (negative: crossed) */
    double theta_hi_margin[HIL_NJ]; /* rad, closest approach to theta_max */
    double rate_max[HIL_NJ];        /* rad/s */
    double move_max[HIL_NJ];        /* rad, largest |theta - theta(0)| */
    double rate_end_max;            /* rad/s, largest |theta_dot| at the end */
    double tau_max_frac;            /* largest |tau_i| / tau_max_i */
} run_stats_t;

static void stats_init(run_stats_t *st)
{
    for (int i = 0; i < HIL_NJ; i++) {
        st->theta_lo_margin[i] = INFINITY;
        st->theta_hi_margin[i] = INFINITY;
        st->rate_max[i] = 0.0;
        st->move_max[i] = 0.0;
    }
    st->rate_end_max = 0.0;
    st->tau_max_frac = 0.0;
}

static void stats_add(run_stats_t *st, const servo_sim_t *s, const double theta0[HIL_NJ])
{
    for (int i = 0; i < HIL_NJ; i++) {
        double th = s->state.theta[i];
        st->theta_lo_margin[i] = fmin(st->theta_lo_margin[i], th - robot.theta_min[i]);
        st->theta_hi_margin[i] = fmin(st->theta_hi_margin[i], robot.theta_max[i] - th);
        st->rate_max[i] = fmax(st->rate_max[i], fabs(s->state.theta_dot[i]));
        st->move_max[i] = fmax(st->move_max[i], fabs(th - theta0[i]));
        st->tau_max_frac = fmax(st->tau_max_frac, fabs(s->state.tau[i]) / cfg.joint[i].tau_max);
    }
}

/* Run the jog profile "rate on the joints of mask for t_jog s, then
 * MODE_HOLD" from the paper scenario's start for t_end s. */
static void run_jog(const double rate[HIL_NJ], double t_jog, double t_end, run_stats_t *st)
{
    GError *err = NULL;
    plant_t *p = plant_create(&robot, &scn.init, scn.dt, &err);
    ck_assert_msg(p, "%s", err ? err->message : "?");
    joints_t *j = joints_create(&cfg, &robot, 1);
    ck_assert_ptr_nonnull(j);
    servo_sim_t s;
    servo_sim_init(&s, p, j, &robot, llround(cfg.dt * 1e6));
    stats_init(st);
    const int64_t t_jog_us = llround(t_jog * 1e6), t_end_us = llround(t_end * 1e6);
    const double zero[HIL_NJ] = {0};
    while (s.t_us <= t_end_us) {
        if (s.t_us < t_jog_us)
            servo_sim_command(&s, rate, JOINTS_MODE_RATE);
        else
            servo_sim_command(&s, zero, JOINTS_MODE_HOLD);
        servo_sim_step(&s);
        if (s.new_state) {
            stats_add(st, &s, scn.init.theta);
            if (s.t_us > t_end_us - 500000) /* the last 0.5 s */
                for (int i = 0; i < HIL_NJ; i++)
                    st->rate_end_max = fmax(st->rate_end_max, fabs(s.state.theta_dot[i]));
        }
    }
    joints_destroy(j);
    plant_destroy(p);
}

static void print_stats(const char *name, const run_stats_t *st)
{
    for (int i = 0; i < HIL_NJ; i++)
        printf("servo_test %s joint%d margin_lo %.5f margin_hi %.5f rate_max %.5f move_max %.5f\n", name, i + 1,
               st->theta_lo_margin[i], st->theta_hi_margin[i], st->rate_max[i], st->move_max[i]);
    printf("servo_test %s rate_end_max %.2e tau_max_frac %.3f\n", name, st->rate_end_max, st->tau_max_frac);
}

/* Defect 2, jog-joint3-to-limit.ini: joint 3 at -0.08 rad/s for 25 s. */
START_TEST(test_jog_joint3_to_limit)
{
    const double rate[HIL_NJ] = {0, 0, -0.08, 0, 0, 0};
    run_stats_t st;
    run_jog(rate, 25.0, 28.0, &st);
    print_stats("jog_joint3", &st);
    /* stops inside theta_min, near theta_min + margin (it got there) */
    ck_assert_double_gt(st.theta_lo_margin[2], 0.0);
    ck_assert_double_lt(st.theta_lo_margin[2], 2.0 * cfg.limit_margin);
    for (int i = 0; i < HIL_NJ; i++) {
        ck_assert_double_le(st.rate_max[i], RATE_TOL * robot.theta_dot_max[i]);
        if (i != 2) {
            /* commanded zero while joint 3 moves: they stay put */
            ck_assert_double_lt(st.move_max[i], 5e-3);
            ck_assert_double_lt(st.rate_max[i], 0.05 * robot.theta_dot_max[i]);
        }
    }
    ck_assert_double_lt(st.tau_max_frac, 0.5);  /* far from saturating */
    ck_assert_double_lt(st.rate_end_max, 1e-3); /* at rest after the hold */
}
END_TEST

/* Defect 2, jog-all-to-limits.ini: all six at 0.08 rad/s (joint 3 at
 * -0.08, as the repro) for 70 s; every joint reaches a limit. */
START_TEST(test_jog_all_to_limits)
{
    const double rate[HIL_NJ] = {0.08, 0.08, -0.08, 0.08, 0.08, 0.08};
    run_stats_t st;
    run_jog(rate, 70.0, 73.0, &st);
    print_stats("jog_all", &st);
    for (int i = 0; i < HIL_NJ; i++) {
        double m = rate[i] > 0 ? st.theta_hi_margin[i] : st.theta_lo_margin[i];
        ck_assert_double_gt(m, 0.0);
        ck_assert_double_lt(m, 2.0 * cfg.limit_margin);
        ck_assert_double_gt(st.theta_lo_margin[i], 0.0);
        ck_assert_double_gt(st.theta_hi_margin[i], 0.0);
        ck_assert_double_le(st.rate_max[i], RATE_TOL * robot.theta_dot_max[i]);
    }
    ck_assert_double_lt(st.rate_end_max, 1e-3);
}
END_TEST

/* ---- defect 4: producers that fall silent ---------------------------------------- */

static plant_t *paper_plant(void)
{
    GError *err = NULL;
    plant_t *p = plant_create(&robot, &scn.init, scn.dt, &err);
    ck_assert_msg(p, "%s", err ? err->message : "?");
    ck_assert_int_eq(plant_set_safety(p, &scn.safety), PLANT_OK);
    return p;
}

static double max_abs_rate(const plant_state_t *s)
{
    double m = 0.0;
    for (int i = 0; i < HIL_NJ; i++)
        m = fmax(m, fabs(s->theta_dot[i]));
    return m;
}

/* The plant core given one torque and then nothing (the joint simulator
 * died): after torque_timeout it brakes every joint to rest and holds it,
 * the brakes being internal forces (momentum unchanged); the next torque
 * releases them. Without the brakes joint 4 reached 2.8 rad/s in 5 s. */
START_TEST(test_torque_timeout_brakes)
{
    ck_assert_double_gt(scn.safety.torque_timeout, 0.0);
    plant_t *p = paper_plant();
    const double tau[HIL_NJ] = {0.5, -1.0, 0.5, 0.5, -0.3, 0.2};
    ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
    plant_state_t s0, s;
    plant_get_state(p, &s0);
    const int64_t t_to = llround(scn.safety.torque_timeout * 1e6);
    double rate_at_timeout = 0.0, rate_late = 0.0, drift = 0.0, dP = 0.0, dH = 0.0, th_hold[HIL_NJ];
    int64_t t_brake = -1;
    for (int64_t t = 0; t < 35000000; t += 10000) {
        ck_assert_int_eq(plant_advance_to(p, t + 10000), PLANT_OK);
        plant_get_state(p, &s);
        if (t_brake < 0 && plant_braking(p))
            t_brake = s.t_us;
        if (s.t_us == t_to)
            rate_at_timeout = max_abs_rate(&s);
        if (s.t_us == 1000000)
            memcpy(th_hold, s.theta, sizeof th_hold);
        if (s.t_us > 1000000) {
            rate_late = fmax(rate_late, max_abs_rate(&s));
            for (int i = 0; i < HIL_NJ; i++)
                drift = fmax(drift, fabs(s.theta[i] - th_hold[i]));
        }
        dP = fmax(dP, hil_v3_norm(hil_v3_sub(s.p_lin_I, s0.p_lin_I)));
        dH = fmax(dH, hil_v3_norm(hil_v3_sub(s.h_ang_I, s0.h_ang_I)));
    }
    printf("servo_test torque_timeout brake_at_s %.3f rate_at_timeout %.4f rate_after_1s %.2e drift_34s %.2e dP %.1e "
           "dH %.1e\n",
           t_brake * 1e-6, rate_at_timeout, rate_late, drift, dP, dH);
    /* it moved, braked right after the timeout, and stays at rest */
    ck_assert_double_gt(rate_at_timeout, 1e-3);
    ck_assert(t_brake > t_to && t_brake <= t_to + 10000); /* sampled every 10 ms */
    ck_assert_double_lt(rate_late, 1e-6);
    ck_assert_double_lt(drift, 1e-5);
    ck_assert_double_lt(dP, 1e-9);
    ck_assert_double_lt(dH, 1e-4);
    for (int i = 0; i < HIL_NJ; i++)
        ck_assert_double_eq(s.tau[i], 0.0);
    /* a new torque releases the brakes */
    ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
    plant_step(p);
    ck_assert_int_eq(plant_braking(p), 0);
    plant_get_state(p, &s);
    ck_assert_double_eq(s.tau[3], tau[3]);
    plant_destroy(p);
}
END_TEST

/* Joint 3 jogging (the defect 2 profile) when the joint simulator dies
 * (kill -9): the arm comes to rest and is held for 30 s. */
START_TEST(test_joints_death_brakes)
{
    plant_t *p = paper_plant();
    joints_t *j = joints_create(&cfg, &robot, 1);
    servo_sim_t s;
    servo_sim_init(&s, p, j, &robot, llround(cfg.dt * 1e6));
    const double rate[HIL_NJ] = {0, 0, -0.08, 0, 0, 0};
    servo_sim_command(&s, rate, JOINTS_MODE_RATE);
    double rate_before = 0.0, rate_late = 0.0, drift = 0.0, th_hold[HIL_NJ];
    while (s.t_us <= 33000000) {
        if (s.t_us == 3000000)
            s.joints_alive = 0;
        servo_sim_step(&s);
        if (!s.new_state)
            continue;
        if (s.t_us == 3000000 + 1000)
            rate_before = max_abs_rate(&s.state);
        if (s.t_us == 4000000 + 1000)
            memcpy(th_hold, s.state.theta, sizeof th_hold);
        if (s.t_us > 4000000 + 1000) {
            rate_late = fmax(rate_late, max_abs_rate(&s.state));
            for (int i = 0; i < HIL_NJ; i++)
                drift = fmax(drift, fabs(s.state.theta[i] - th_hold[i]));
        }
    }
    printf("servo_test joints_death rate_before %.4f rate_after_1s %.2e drift_29s %.2e\n", rate_before, rate_late,
           drift);
    ck_assert_double_gt(rate_before, 0.07);
    ck_assert_int_eq(plant_braking(p), 1);
    ck_assert_double_lt(rate_late, 1e-6);
    ck_assert_double_lt(drift, 1e-5);
    joints_destroy(j);
    plant_destroy(p);
}
END_TEST

/* PLANT_TRUTH stops reaching the joint simulator (the plant lives): it
 * stops commanding torque (out.brake), the plant's brakes hold the arm
 * (before: zero torque, and the frictionless arm coasted: joint 4 1.0 ->
 * 2.8 rad in 40 s); when truth returns the servo resumes. */
START_TEST(test_truth_outage_holds)
{
    plant_t *p = paper_plant();
    joints_t *j = joints_create(&cfg, &robot, 1);
    servo_sim_t s;
    servo_sim_init(&s, p, j, &robot, llround(cfg.dt * 1e6));
    const double rate[HIL_NJ] = {0, 0, 0, 0.08, 0, 0};
    servo_sim_command(&s, rate, JOINTS_MODE_RATE);
    double rate_late = 0.0, th4_out = 0.0, th4_end = 0.0;
    int brake_seen = 0;
    while (s.t_us <= 44000000) {
        if (s.t_us == 2000000)
            s.truth_blocked = 1;
        if (s.t_us == 42000000)
            s.truth_blocked = 0;
        servo_sim_step(&s);
        if (!s.new_state)
            continue;
        if (s.t_us == 3000000 + 1000)
            th4_out = s.state.theta[3];
        if (s.t_us > 3000000 && s.t_us < 42000000) {
            rate_late = fmax(rate_late, max_abs_rate(&s.state));
            brake_seen |= s.out.brake && !s.out.truth_ok && plant_braking(p);
        }
        th4_end = s.state.theta[3];
    }
    printf("servo_test truth_outage rate_during %.2e theta4_at_3s %.4f theta4_after_resume %.4f\n", rate_late, th4_out,
           th4_end);
    ck_assert(brake_seen);
    ck_assert_double_lt(rate_late, 1e-6);
    /* resumed: joint 4 moves again at 0.08 rad/s for the last 2 s */
    ck_assert_int_eq(s.out.truth_ok, 1);
    ck_assert_int_eq(plant_braking(p), 0);
    ck_assert_double_gt(th4_end - th4_out, 0.08 * 1.0);
    ck_assert_double_lt(th4_end - th4_out, 0.08 * 2.2);
    joints_destroy(j);
    plant_destroy(p);
}
END_TEST

/* ---- the property test ------------------------------------------------------- */

#define PROP_RUNS t_cases(1000) /* tests/testscale.h */
#define PROP_SEGMENT_US 250000  /* a new random command every controller cycle */
#define PROP_JOG_US 1000000     /* random commands, then MODE_HOLD */
#define PROP_END_US 1750000

/* One seeded run: a random configuration inside the limits (each joint
 * with probability 1/2 within 0.1 rad of one of its limits, so that runs
 * reach limits), random rate commands in [-theta_dot_max, theta_dot_max]
 * held for 250 ms, biased towards the near limit, then MODE_HOLD. */
static void prop_run(uint64_t seed, run_stats_t *st, double *rate_mid, double *rate_end)
{
    rng_seed(seed * 0x9e3779b97f4a7c15ULL + 1);
    plant_init_t in = scn.init;
    int near[HIL_NJ]; /* +1 near theta_max, -1 near theta_min, 0 neither */
    for (int i = 0; i < HIL_NJ; i++) {
        double lo = robot.theta_min[i] + cfg.limit_margin, hi = robot.theta_max[i] - cfg.limit_margin;
        double u = 0.5 * (rnd() + 1.0);
        if (rnd() < 0.0) {
            near[i] = 0;
            in.theta[i] = lo + u * (hi - lo);
        } else if (rnd() < 0.0) {
            near[i] = -1;
            in.theta[i] = lo + 0.1 * u;
        } else {
            near[i] = 1;
            in.theta[i] = hi - 0.1 * u;
        }
        in.theta_dot[i] = 0.0;
    }
    GError *err = NULL;
    plant_t *p = plant_create(&robot, &in, scn.dt, &err);
    ck_assert_msg(p, "%s", err ? err->message : "?");
    joints_t *j = joints_create(&cfg, &robot, seed);
    ck_assert_ptr_nonnull(j);
    servo_sim_t s;
    servo_sim_init(&s, p, j, &robot, llround(cfg.dt * 1e6));
    double cmd[HIL_NJ] = {0};
    const double zero[HIL_NJ] = {0};
    *rate_end = 0.0;
    *rate_mid = 0.0;
    while (s.t_us <= PROP_END_US) {
        if (s.t_us % PROP_SEGMENT_US == 0)
            for (int i = 0; i < HIL_NJ; i++) {
                double v = robot.theta_dot_max[i] * rnd();
                if (near[i] != 0 && rnd() < 0.4)
                    v = near[i] * fabs(v); /* towards the limit */
                cmd[i] = v;
            }
        servo_sim_command(&s, s.t_us < PROP_JOG_US ? cmd : zero,
                          s.t_us < PROP_JOG_US ? JOINTS_MODE_RATE : JOINTS_MODE_HOLD);
        servo_sim_step(&s);
        if (s.new_state) {
            stats_add(st, &s, in.theta);
            for (int i = 0; i < HIL_NJ; i++) {
                if (s.t_us > PROP_END_US - 100000)
                    *rate_end = fmax(*rate_end, fabs(s.state.theta_dot[i]));
                else if (s.t_us > PROP_JOG_US + 300000 && s.t_us <= PROP_JOG_US + 400000)
                    *rate_mid = fmax(*rate_mid, fabs(s.state.theta_dot[i]));
            }
        }
        for (int i = 0; i < HIL_NJ; i++)
            ck_assert_msg(s.out.tau_motor[i] <= cfg.joint[i].tau_max && -s.out.tau_motor[i] <= cfg.joint[i].tau_max,
                          "seed %llu: joint %d torque %g", (unsigned long long)seed, i + 1, s.out.tau_motor[i]);
    }
    joints_destroy(j);
    plant_destroy(p);
}

START_TEST(test_servo_property)
{
    run_stats_t all;
    stats_init(&all);
    double rate_end_worst = 0.0, rate_ratio_worst = 0.0;
    int reached = 0; /* runs in which some joint came within 2 margins of a limit */
    for (uint64_t seed = 1; seed <= (uint64_t)PROP_RUNS; seed++) {
        run_stats_t st;
        stats_init(&st);
        double rate_mid, rate_end;
        prop_run(seed, &st, &rate_mid, &rate_end);
        int close = 0;
        for (int i = 0; i < HIL_NJ; i++) {
            ck_assert_msg(st.theta_lo_margin[i] > 0.0 && st.theta_hi_margin[i] > 0.0,
                          "seed %llu: joint %d crossed a limit (margins %g, %g rad)", (unsigned long long)seed, i + 1,
                          st.theta_lo_margin[i], st.theta_hi_margin[i]);
            double ratio = st.rate_max[i] / robot.theta_dot_max[i];
            ck_assert_msg(ratio <= RATE_TOL, "seed %llu: joint %d rate %g rad/s", (unsigned long long)seed, i + 1,
                          st.rate_max[i]);
            rate_ratio_worst = fmax(rate_ratio_worst, ratio);
            close |= fmin(st.theta_lo_margin[i], st.theta_hi_margin[i]) < 2.0 * cfg.limit_margin;
            all.theta_lo_margin[i] = fmin(all.theta_lo_margin[i], st.theta_lo_margin[i]);
            all.theta_hi_margin[i] = fmin(all.theta_hi_margin[i], st.theta_hi_margin[i]);
        }
        reached += close;
        /* no sustained or growing oscillation: 0.65 s after the hold the
         * rates are below a tenth of the limit and below what they were
         * 0.3-0.4 s after it */
        ck_assert_msg(rate_end < 0.1 * robot.theta_dot_max[0] && rate_end <= rate_mid,
                      "seed %llu: rate %g rad/s at the end, %g before", (unsigned long long)seed, rate_end, rate_mid);
        rate_end_worst = fmax(rate_end_worst, rate_end);
    }
    double margin_min = INFINITY;
    for (int i = 0; i < HIL_NJ; i++)
        margin_min = fmin(margin_min, fmin(all.theta_lo_margin[i], all.theta_hi_margin[i]));
    printf("servo_test property runs %d limit_reached_runs %d margin_min %.5f rate_ratio_max %.4f rate_end_max %.2e\n",
           PROP_RUNS, reached, margin_min, rate_ratio_worst, rate_end_worst);
    /* the property was exercised: most runs brought some joint to a limit */
    ck_assert_int_gt(reached, PROP_RUNS / 2);
}
END_TEST

/* joints_mass_matrix() against the plant: from rest, a torque vector tau
 * held for one 1 ms step gives theta_dot = dt H*^-1 tau (to O(dt^2)), on
 * random configurations and torques. */
START_TEST(test_mass_matrix_vs_plant)
{
    rng_seed(77);
    double worst = 0.0;
    for (int k = 0; k < 50; k++) {
        plant_init_t in = scn.init;
        double tau[HIL_NJ];
        for (int i = 0; i < HIL_NJ; i++) {
            in.theta[i] = 2.9 * rnd();
            in.theta_dot[i] = 0.0;
            tau[i] = 5.0 * rnd();
        }
        GError *err = NULL;
        plant_t *p = plant_create(&robot, &in, 1e-4, &err);
        ck_assert_msg(p, "%s", err ? err->message : "?");
        ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
        plant_step(p);
        plant_state_t s;
        plant_get_state(p, &s);
        double H[HIL_NJ * HIL_NJ], acc[HIL_NJ];
        ck_assert_int_eq(joints_mass_matrix(&robot, in.theta, H), 0);
        ck_assert_int_eq(hil_la_solve(HIL_NJ, H, tau, acc), 0);
        double num = 0.0, den = 0.0;
        for (int i = 0; i < HIL_NJ; i++) {
            double a = s.theta_dot[i] / 1e-4;
            num += (a - acc[i]) * (a - acc[i]);
            den += acc[i] * acc[i];
        }
        worst = fmax(worst, sqrt(num / den));
        plant_destroy(p);
    }
    printf("servo_test mass_matrix_vs_plant rel_err_max %.2e\n", worst);
    ck_assert_double_lt(worst, 1e-3);
}
END_TEST

/* joints_bias_torque() against the plant: drive the arm from rest (zero
 * momentum) to random rates, then with zero torque the plant's joint
 * acceleration over one 0.1 ms step is -H*^-1 b, on random states. */
START_TEST(test_bias_torque_vs_plant)
{
    rng_seed(78);
    double worst = 0.0, b_norm_min = INFINITY;
    for (int k = 0; k < 20; k++) {
        plant_init_t in = scn.init;
        double tau[HIL_NJ];
        for (int i = 0; i < HIL_NJ; i++) {
            in.theta[i] = 2.5 * rnd();
            in.theta_dot[i] = 0.0;
            tau[i] = (i < 3 ? 20.0 : 3.0) * rnd();
        }
        GError *err = NULL;
        plant_t *p = plant_create(&robot, &in, 1e-4, &err);
        ck_assert_msg(p, "%s", err ? err->message : "?");
        ck_assert_int_eq(plant_set_torques(p, tau), PLANT_OK);
        ck_assert_int_eq(plant_advance_to(p, 300000), PLANT_OK);
        const double zero[HIL_NJ] = {0};
        ck_assert_int_eq(plant_set_torques(p, zero), PLANT_OK);
        plant_state_t s0, s1;
        plant_get_state(p, &s0);
        plant_step(p);
        plant_get_state(p, &s1);
        double H[HIL_NJ * HIL_NJ], b[HIL_NJ], acc[HIL_NJ];
        ck_assert_int_eq(joints_mass_matrix(&robot, s0.theta, H), 0);
        ck_assert_int_eq(joints_bias_torque(&robot, s0.theta, s0.theta_dot, b), 0);
        ck_assert_int_eq(hil_la_solve(HIL_NJ, H, b, acc), 0);
        double num = 0.0, den = 0.0;
        for (int i = 0; i < HIL_NJ; i++) {
            double a = (s1.theta_dot[i] - s0.theta_dot[i]) / 1e-4;
            num += (a + acc[i]) * (a + acc[i]);
            den += acc[i] * acc[i];
        }
        ck_assert_double_gt(den, 1e-8); /* the arm moved: there is something to compare */
        worst = fmax(worst, sqrt(num / den));
        b_norm_min = fmin(b_norm_min, sqrt(den));
        plant_destroy(p);
    }
    printf("servo_test bias_torque_vs_plant rel_err_max %.2e (|H^-1 b| >= %.2e rad/s^2)\n", worst, b_norm_min);
    ck_assert_double_lt(worst, 1e-2);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("servo");
    TCase *tc = tcase_create("servo");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, test_mass_matrix_vs_plant);
    tcase_add_test(tc, test_bias_torque_vs_plant);
    tcase_add_test(tc, test_jog_joint3_to_limit);
    tcase_add_test(tc, test_jog_all_to_limits);
    tcase_add_test(tc, test_torque_timeout_brakes);
    tcase_add_test(tc, test_joints_death_brakes);
    tcase_add_test(tc, test_truth_outage_holds);
    tcase_add_test(tc, test_servo_property);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
