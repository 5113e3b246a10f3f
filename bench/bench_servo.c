/* The servo property run of tests/test_servo.c made long: the joint
 * simulator core driving the real plant core in lockstep timing
 * (tests/servo_sim.h), seeded random joint-rate commands inside the rate
 * limits (a new one every 250 ms, biased towards a near limit) from random
 * configurations inside the angle limits, for 15 s, then MODE_HOLD for
 * 5 s. $BENCH_SERVO_RUNS runs (default 200, 4000 simulated s).
 *
 * Prints "name value" lines and exits 1 if a property fails: a limit
 * crossed, a rate beyond 1.1 theta_dot_max, or the arm not at rest 4.5 s
 * after the hold (a joint moving more than 5e-4 rad in the last 0.5 s;
 * rate noise alone walks a rate-servoed joint by about 1e-4 rad). Also
 * the cost of one joints_step() and of a 1 ms step of joints + plant. Run
 * from the repository root (make bench does). */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"
#include "plant/joints.h"
#include "plant/plant.h"
#include "tests/servo_sim.h"
#include "tests/testrand.h"

#define SEGMENT_US 250000
#define JOG_US 15000000
#define END_US 20000000

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void)
{
    hil_robot_t robot;
    plant_scenario_t scn;
    joints_config_t cfg;
    GError *err = NULL;
    if (hil_robot_load("config/robot/table1.ini", &robot, &err) != 0 ||
        plant_scenario_load("config/scenario/paper.ini", &scn, &err) != 0) {
        fprintf(stderr, "bench_servo: %s\n", err->message);
        return 1;
    }
    plant_scenario_set_carrier(&scn, &robot);
    hil_config_t *c = hil_config_load("config/joints.ini", &err);
    if (!c || joints_config_load(c, &cfg, &err) != 0 || hil_config_finish(c, &err) != 0) {
        fprintf(stderr, "bench_servo: %s\n", err->message);
        return 1;
    }
    hil_config_destroy(c);
    if (plant_global_init() != PLANT_OK) {
        fprintf(stderr, "bench_servo: ODE initialisation failed\n");
        return 1;
    }
    const char *env = getenv("BENCH_SERVO_RUNS");
    int runs = env ? atoi(env) : 200;
    if (runs < 1)
        runs = 1;

    long crossings = 0, rate_violations = 0, not_at_rest = 0, steps = 0, joint_cycles = 0;
    double margin_min = INFINITY, rate_ratio_max = 0.0, rate_end_max = 0.0, move_end_max = 0.0, t_joints = 0.0;
    double t0 = wall_s();
    for (int run = 1; run <= runs; run++) {
        rng_seed((uint64_t)run * 0x9e3779b97f4a7c15ULL + 12345);
        plant_init_t in = scn.init;
        int near[HIL_NJ];
        for (int i = 0; i < HIL_NJ; i++) {
            double lo = robot.theta_min[i] + cfg.limit_margin, hi = robot.theta_max[i] - cfg.limit_margin;
            double u = 0.5 * (rnd() + 1.0);
            near[i] = rnd() < 0.0 ? 0 : (rnd() < 0.0 ? -1 : 1);
            in.theta[i] = near[i] == 0 ? lo + u * (hi - lo) : (near[i] < 0 ? lo + 0.3 * u : hi - 0.3 * u);
            in.theta_dot[i] = 0.0;
        }
        plant_t *p = plant_create(&robot, &in, scn.dt, &err);
        joints_t *j = p ? joints_create(&cfg, &robot, (uint64_t)run) : NULL;
        if (!p || !j) {
            fprintf(stderr, "bench_servo: cannot create plant/joints: %s\n", err ? err->message : "?");
            return 1;
        }
        plant_set_safety(p, &scn.safety);
        servo_sim_t s;
        servo_sim_init(&s, p, j, &robot, llround(cfg.dt * 1e6));
        double cmd[HIL_NJ] = {0};
        const double zero[HIL_NJ] = {0};
        double run_margin = INFINITY, run_ratio = 0.0, run_end = 0.0, run_move = 0.0, th_end0[HIL_NJ] = {0};
        int have_end0 = 0;
        while (s.t_us <= END_US) {
            if (s.t_us % SEGMENT_US == 0)
                for (int i = 0; i < HIL_NJ; i++) {
                    double v = robot.theta_dot_max[i] * rnd();
                    cmd[i] = near[i] != 0 && rnd() < 0.4 ? near[i] * fabs(v) : v;
                }
            servo_sim_command(&s, s.t_us < JOG_US ? cmd : zero, s.t_us < JOG_US ? JOINTS_MODE_RATE : JOINTS_MODE_HOLD);
            int cycle = s.t_us % s.joint_period_us == 0;
            double tj = cycle ? wall_s() : 0.0;
            servo_sim_step(&s);
            if (cycle) {
                t_joints += wall_s() - tj; /* joints_step + one plant step (subtracted below) */
                joint_cycles++;
            }
            steps++;
            if (!s.new_state)
                continue;
            for (int i = 0; i < HIL_NJ; i++) {
                double th = s.state.theta[i], w = fabs(s.state.theta_dot[i]);
                run_margin = fmin(run_margin, fmin(th - robot.theta_min[i], robot.theta_max[i] - th));
                run_ratio = fmax(run_ratio, w / robot.theta_dot_max[i]);
                if (s.t_us > END_US - 500000) {
                    run_end = fmax(run_end, w);
                    if (!have_end0)
                        th_end0[i] = th;
                    run_move = fmax(run_move, fabs(th - th_end0[i]));
                }
            }
            have_end0 |= s.t_us > END_US - 500000;
        }
        crossings += run_margin <= 0.0;
        rate_violations += run_ratio > 1.10;
        not_at_rest += run_move >= 5e-4;
        move_end_max = fmax(move_end_max, run_move);
        margin_min = fmin(margin_min, run_margin);
        rate_ratio_max = fmax(rate_ratio_max, run_ratio);
        rate_end_max = fmax(rate_end_max, run_end);
        joints_destroy(j);
        plant_destroy(p);
    }
    double wall = wall_s() - t0;
    double step_us = wall / (double)steps * 1e6;
    printf("servo_runs %d\n", runs);
    printf("servo_simulated_s %.0f\n", (double)runs * END_US * 1e-6);
    printf("servo_limit_crossings %ld\n", crossings);
    printf("servo_margin_min_rad %.5f\n", margin_min);
    printf("servo_rate_ratio_max %.4f\n", rate_ratio_max);
    printf("servo_rate_violations %ld\n", rate_violations);
    printf("servo_rate_end_max %.2e\n", rate_end_max);
    printf("servo_move_end_max_rad %.2e\n", move_end_max);
    printf("servo_not_at_rest %ld\n", not_at_rest);
    printf("servo_step_us %.2f\n", step_us);
    printf("joints_step_us %.2f\n", t_joints / (double)joint_cycles * 1e6 - step_us);
    printf("servo_rtf %.1f\n", (double)runs * END_US * 1e-6 / wall);
    plant_global_close();
    return crossings || rate_violations || not_at_rest ? 1 : 0;
}
