/* The joint simulator driving the plant without a bus (tests/servo_sim.h). */
#include "tests/servo_sim.h"

void servo_sim_init(servo_sim_t *s, plant_t *p, joints_t *j, const hil_robot_t *robot, int64_t joint_period_us)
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

void servo_sim_command(servo_sim_t *s, const double rate[HIL_NJ], int mode)
{
    memcpy(s->cmd, rate, sizeof s->cmd);
    s->cmd_mode = mode;
}

void servo_sim_step(servo_sim_t *s)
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
