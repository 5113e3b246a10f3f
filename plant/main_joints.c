/* hil-joints: the joint electronic simulator process (plant/joints.h).
 * JOINT_CMD + PLANT_TRUTH in; JOINT_TORQUE (to the plant) and JOINT_STATE
 * (to the controller) out every control cycle. Exit: 0 on SIGINT/SIGTERM
 * or the clock's STOP; 2 on a bad command line or config; 1 when LCM
 * fails or on a clock ABORT. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_config.h"
#include "common/hil_node.h"
#include "common/hil_robot.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/joints.h"

typedef struct app {
    hil_node_t *node;
    hil_clock_t *clk;
    joints_t *joints;
    joints_config_t cfg;
} app_t;

static hil_reject_t reject_of(int check)
{
    return check == JOINTS_INPUT_NONFINITE ? HIL_REJECT_NONFINITE
                                           : (check == JOINTS_INPUT_RANGE ? HIL_REJECT_RANGE : HIL_ACCEPT);
}

/* A message stamped further than max_age from now (either way: another
 * host's clock, a replayed log) is stale. */
static int is_stale(const app_t *a, int64_t utime, double max_age)
{
    double age = (double)(hil_clock_now(a->clk) - utime) * 1e-6;
    return fabs(age) > max_age;
}

static hil_reject_t on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    app_t *a = user;
    hil_reject_t r = reject_of(joints_check_command(a->joints, m->theta_dot_d, m->mode));
    if (r != HIL_ACCEPT)
        return r;
    if (is_stale(a, m->utime, a->cfg.watchdog_timeout))
        return HIL_REJECT_STALE;
    joints_set_command(a->joints, hil_clock_now(a->clk), m->theta_dot_d, m->mode);
    return HIL_ACCEPT;
}

static hil_reject_t on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    app_t *a = user;
    joints_truth_t t;
    t.utime = m->utime;
    memcpy(t.theta, m->theta, sizeof t.theta);
    memcpy(t.theta_dot, m->theta_dot, sizeof t.theta_dot);
    hil_reject_t r = reject_of(joints_check_truth(&t));
    if (r != HIL_ACCEPT)
        return r;
    if (is_stale(a, m->utime, a->cfg.truth_timeout))
        return HIL_REJECT_STALE;
    joints_set_truth(a->joints, hil_clock_now(a->clk), &t);
    return HIL_ACCEPT;
}

static int load(const char *cfg_path, const char *robot_path, joints_config_t *cfg, hil_robot_t *robot, GError **err)
{
    if (hil_robot_load(robot_path, robot, err) != 0)
        return -1;
    hil_config_t *c = hil_config_load(cfg_path, err);
    if (!c)
        return -1;
    int rc = joints_config_load(c, cfg, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

int main(int argc, char **argv)
{
    g_autofree gchar *cfg_path = NULL;
    g_autofree gchar *robot_path = NULL;
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &cfg_path, "Joint simulator config (default config/joints.ini)",
         "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path,
         "Robot config: joint limits, link inertias (default config/robot/table1.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-joints",
        .parameter = "- joint electronic simulator",
        .summary = "Velocity servo per joint on a 25 ms cycle: JOINT_CMD and PLANT_TRUTH in, "
                   "JOINT_TORQUE and JOINT_STATE out (docs/JOINTS_GYRO.md).\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or "
                   "config; 1 when LCM fails or on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE | HIL_CLI_SEED,
        .seed_help = "Seed of the rate noise (default 1)",
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *node_name = cli.name;
    g_autoptr(GError) err = NULL;

    app_t a = {0};
    hil_robot_t robot;
    if (load(cfg_path ? cfg_path : "config/joints.ini", robot_path ? robot_path : "config/robot/table1.ini", &a.cfg,
             &robot, &err) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 2;
    }
    a.joints = joints_create(&a.cfg, &robot, (uint64_t)cli.seed);
    if (!a.joints) {
        fprintf(stderr, "%s: the config and robot do not make a joint simulator\n", node_name);
        return 2;
    }
    a.node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!a.node) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        joints_destroy(a.joints);
        return 1;
    }
    a.clk = hil_clock_create(a.node, cli.clock, &err);
    if (!a.clk || hil_node_subscribe(a.node, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &a) != 0 ||
        hil_node_subscribe(a.node, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), on_truth, &a) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err ? err->message : "cannot subscribe");
        if (a.clk)
            hil_clock_destroy(a.clk);
        hil_node_destroy(a.node);
        joints_destroy(a.joints);
        return 1;
    }

    const int64_t period_us = (int64_t)llround(a.cfg.dt * 1e6);
    int64_t seq_torque = 0, seq_state = 0;
    int rc;
    int64_t next = hil_clock_now(a.clk);
    while ((rc = hil_clock_wait(a.clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(a.clk);
        joints_output_t out;
        joints_step(a.joints, now, &out);

        int pub = 0;
        if (!out.brake) { /* else no torque command: the plant's joint brakes hold */
            hil_joint_torque_t tq = {.utime = now, .seq = seq_torque++};
            memcpy(tq.tau, out.tau, sizeof tq.tau);
            pub = HIL_PUBLISH(a.node, "JOINT_TORQUE", hil_joint_torque_t, &tq);
        }
        if (out.truth_ok) {
            /* Stamped with the sample time of the truth it was measured from. */
            hil_joint_state_t js = {.utime = out.truth_utime, .seq = seq_state++};
            memcpy(js.theta, out.theta_meas, sizeof js.theta);
            memcpy(js.theta_dot, out.theta_dot_meas, sizeof js.theta_dot);
            memcpy(js.tau, out.tau, sizeof js.tau);
            memcpy(js.theta_dot_cmd, out.theta_dot_sp, sizeof js.theta_dot_cmd);
            js.watchdog = (int8_t)out.watchdog;
            js.limit_flags = (int32_t)(out.flags_rate | out.flags_angle | out.flags_torque);
            pub |= HIL_PUBLISH(a.node, "JOINT_STATE", hil_joint_state_t, &js);
        }
        if (pub != 0) {
            fprintf(stderr, "%s: publish failed\n", node_name);
            rc = HIL_CLOCK_ABORT;
            break;
        }

        if (!out.truth_ok)
            hil_node_set_state(a.node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH: torque off, joint brakes hold");
        else if (out.watchdog)
            hil_node_set_state(a.node, HIL_HEARTBEAT_T_STATE_SAFE, "no valid JOINT_CMD: watchdog ramps to zero");
        else if (out.hold)
            hil_node_set_state(a.node, HIL_HEARTBEAT_T_STATE_RUNNING, "MODE_HOLD");
        else
            hil_node_set_state(a.node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
        hil_node_heartbeat(a.node, now, 1000000);
        next = now + period_us;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", node_name, (double)hil_clock_now(a.clk) * 1e-6);
    hil_node_set_state(a.node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(a.node, hil_clock_now(a.clk), 0);
    hil_clock_destroy(a.clk);
    hil_node_destroy(a.node);
    joints_destroy(a.joints);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
