/* The joint simulator core (plant/joints.h) driving the real plant core
 * (plant/plant.h) with the timing of a lockstep run, without a bus: the
 * plant steps at its dt and has truth every 10 ms; the joints run every
 * cfg.dt and see the newest truth from an earlier tick (the clock's
 * one-step transport delay); their torques apply from the cycle's time
 * (the plant's zero-order hold). Used by tests/test_servo.c and
 * bench/bench_servo.c. The bodies: tests/lib/servo_sim.c (libtesthelp.a).
 *
 * The caller owns the plant and the joints; servo_sim_step() advances
 * both by one plant step. */
#pragma once

#include <math.h>
#include <string.h>

#include "common/hil_robot.h"
#include "plant/joints.h"
#include "plant/plant.h"

typedef struct servo_sim {
    plant_t *plant;
    joints_t *joints;
    const hil_robot_t *robot; /* limits */
    int64_t t_us;
    int64_t truth_period_us; /* 10 ms: the plant's truth rate */
    int64_t joint_period_us; /* cfg.dt */
    int joints_alive;        /* 0: the joint simulator is dead (sends nothing) */
    int truth_blocked;       /* 1: PLANT_TRUTH no longer reaches the joints */
    joints_truth_t visible;  /* newest truth the joints may use */
    int have_visible;
    double cmd[HIL_NJ];
    int cmd_mode;
    int cmd_valid; /* 1: a command is (re)sent every cycle */
    joints_output_t out;
    plant_state_t state; /* at the last truth time */
    int new_state;       /* 1 after a step that produced truth */
} servo_sim_t;

void servo_sim_init(servo_sim_t *s, plant_t *p, joints_t *j, const hil_robot_t *robot, int64_t joint_period_us);

void servo_sim_command(servo_sim_t *s, const double rate[HIL_NJ], int mode);

/* One plant step: the joints' cycle (if due), the truth (if due), the step. */
void servo_sim_step(servo_sim_t *s);
