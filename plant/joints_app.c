/* The hil-joints process (plant/joints_app.h). */
#include "plant/joints_app.h"

#include <math.h>
#include <string.h>

#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"

/* A message stamped further than max_age from now (either way: another
 * host's clock, a replayed log) is stale. */
static int is_stale(const joints_app_t *a, int64_t utime, double max_age)
{
    return hil_is_stale(hil_proc_now(a->proc), utime, max_age);
}

hil_reject_t joints_app_on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    joints_app_t *a = user;
    hil_reject_t r = joints_check_command(a->joints, m->theta_dot_d, m->mode);
    if (r != HIL_ACCEPT)
        return r;
    if (is_stale(a, m->utime, a->cfg.watchdog_timeout))
        return HIL_REJECT_STALE;
    joints_set_command(a->joints, hil_proc_now(a->proc), m->theta_dot_d, m->mode);
    return HIL_ACCEPT;
}

hil_reject_t joints_app_on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    joints_app_t *a = user;
    joints_truth_t t;
    t.utime = m->utime;
    memcpy(t.theta, m->theta, sizeof t.theta);
    memcpy(t.theta_dot, m->theta_dot, sizeof t.theta_dot);
    hil_reject_t r = joints_check_truth(&t);
    if (r != HIL_ACCEPT)
        return r;
    if (is_stale(a, m->utime, a->cfg.truth_timeout))
        return HIL_REJECT_STALE;
    joints_set_truth(a->joints, hil_proc_now(a->proc), &t);
    return HIL_ACCEPT;
}

int joints_app_configure(hil_proc_t *p, void *app, GError **err)
{
    joints_app_t *a = app;
    a->proc = p;
    hil_robot_t robot;
    if (hil_robot_load(a->robot_path ? a->robot_path : "config/robot/table1.ini", &robot, err) != 0 ||
        joints_config_read(a->cfg_path ? a->cfg_path : "config/joints.ini", &a->cfg, err) != 0)
        return HIL_EXIT_USAGE;
    a->joints = joints_create(&a->cfg, &robot, (uint64_t)hil_proc_cli(p)->seed);
    if (!a->joints) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "the config and robot do not make a joint simulator");
        return HIL_EXIT_USAGE;
    }
    a->period_us = (int64_t)llround(a->cfg.dt * 1e6);
    hil_proc_publishes(p, "JOINT_TORQUE", 1.0 / a->cfg.dt); /* one of each per servo step */
    hil_proc_publishes(p, "JOINT_STATE", 1.0 / a->cfg.dt);
    return 0;
}

int64_t joints_app_step(hil_proc_t *p, void *app, int64_t now)
{
    joints_app_t *a = app;
    hil_node_t *node = hil_proc_node(p);
    joints_output_t out;
    joints_step(a->joints, now, &out);

    if (!out.brake) { /* else no torque command: the plant's joint brakes hold */
        hil_joint_torque_t tq = {.utime = now, .seq = a->seq_torque++};
        memcpy(tq.tau, out.tau, sizeof tq.tau);
        if (HIL_PROC_PUBLISH(p, "JOINT_TORQUE", hil_joint_torque_t, &tq) != 0)
            return HIL_CLOCK_NEVER;
    }
    if (out.truth_ok) {
        /* Stamped with the sample time of the truth it was measured from. */
        hil_joint_state_t js = {.utime = out.truth_utime, .seq = a->seq_state++};
        memcpy(js.theta, out.theta_meas, sizeof js.theta);
        memcpy(js.theta_dot, out.theta_dot_meas, sizeof js.theta_dot);
        memcpy(js.tau, out.tau, sizeof js.tau);
        memcpy(js.theta_dot_cmd, out.theta_dot_sp, sizeof js.theta_dot_cmd);
        js.watchdog = (int8_t)out.watchdog;
        js.limit_flags = (int32_t)(out.flags_rate | out.flags_angle | out.flags_torque);
        HIL_PROC_PUBLISH(p, "JOINT_STATE", hil_joint_state_t, &js);
    }

    if (!out.truth_ok)
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH: no torque, brakes hold");
    else if (out.watchdog)
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no valid JOINT_CMD: watchdog ramps to zero");
    else if (out.hold)
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, "MODE_HOLD");
    else
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    return now + a->period_us;
}

void joints_app_destroy(void *app)
{
    joints_app_t *a = app;
    joints_destroy(a->joints);
    a->joints = NULL;
}
