/* The joint simulator core (plant/joints.h) driving the real plant core
 * (plant/plant.h) with the timing of a lockstep run, without a bus: the
 * plant steps at its dt and has truth every 10 ms; the joints run every
 * cfg.dt and see the newest truth from an earlier tick (the clock's
 * one-step transport delay); their torques apply from the cycle's time
 * (the plant's zero-order hold). Used by tests/test_servo.c and
 * bench/bench_servo.c. Header-only: static functions.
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

static inline void servo_sim_init(servo_sim_t *s, plant_t *p, joints_t *j, const hil_robot_t *robot,
                                  int64_t joint_period_us)
{
    memset(s, 0, sizeof(*s));
    s->plant = p;
    s->joints = j;
    s->robot = robot;
    s->truth_period_us = 10000;
    s->joint_period_us = joint_period_us;
    s->joints_alive = 1;
    s->cmd_valid = 1;
}

static inline void servo_sim_command(servo_sim_t *s, const double rate[HIL_NJ], int mode)
{
    memcpy(s->cmd, rate, sizeof s->cmd);
    s->cmd_mode = mode;
}

/* One plant step: the joints' cycle (if due), the truth (if due), the step. */
static inline void servo_sim_step(servo_sim_t *s)
{
    s->new_state = 0;
    if (s->joints_alive && s->t_us % s->joint_period_us == 0) {
        if (s->have_visible && !s->truth_blocked)
            joints_set_truth(s->joints, s->t_us, &s->visible);
        if (s->cmd_valid)
            joints_set_command(s->joints, s->t_us, s->cmd, s->cmd_mode);
        joints_step(s->joints, s->t_us, &s->out);
        if (!s->out.brake)
            plant_set_torques(s->plant, s->out.tau);
    }
    if (s->t_us % s->truth_period_us == 0) {
        plant_get_state(s->plant, &s->state);
        if (!s->truth_blocked) {
            s->visible.utime = s->t_us;
            memcpy(s->visible.theta, s->state.theta, sizeof s->visible.theta);
            memcpy(s->visible.theta_dot, s->state.theta_dot, sizeof s->visible.theta_dot);
            s->have_visible = 1;
        }
        s->new_state = 1;
    }
    plant_step(s->plant);
    s->t_us += plant_dt_us(s->plant);
}
