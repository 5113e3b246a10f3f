/* hil-jog: publishes JOINT_CMD from a joint-rate profile (tools/jog.h,
 * config/jog/NAME.ini), to exercise the joints and the plant without the
 * controller. At the end of the profile it publishes MODE_HOLD; in real
 * time it then exits 0, in lockstep it idles (acknowledging steps) until
 * the master's STOP and exits 0 then. 2 on a bad command line or profile;
 * 1 when LCM fails or on a clock ABORT. */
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
#include "tools/jog.h"

static int load(const char *path, const char *robot_path, jog_profile_t *p, GError **err)
{
    hil_robot_t robot;
    if (hil_robot_load(robot_path, &robot, err) != 0)
        return -1;
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = jog_profile_load(c, &robot, p, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

int main(int argc, char **argv)
{
    g_autofree gchar *cfg_path = NULL;
    g_autofree gchar *robot_path = NULL;
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &cfg_path, "Joint-rate profile (default config/jog/step.ini)",
         "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path,
         "Robot config, to check the profile against theta_dot_max (default config/robot/table1.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-jog",
        .parameter = "- publish JOINT_CMD from a joint-rate profile",
        .summary = "Stands in for the controller: JOINT_CMD at the profile's rate, rates from "
                   "its segments or sinusoids, then MODE_HOLD at the end.\n"
                   "Exit: 0 at the end of the profile (lockstep: at the master's STOP after it) "
                   "or on SIGINT/SIGTERM; 2 on a bad command line or profile; 1 when LCM fails or "
                   "on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *node_name = cli.name;
    g_autoptr(GError) err = NULL;
    jog_profile_t prof;
    if (load(cfg_path ? cfg_path : "config/jog/step.ini", robot_path ? robot_path : "config/robot/table1.ini", &prof,
             &err) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 2;
    }
    hil_node_t *node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 1;
    }
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        hil_node_destroy(node);
        return 1;
    }
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, "profile");

    const int64_t period_us = (int64_t)llround(1e6 / prof.rate_hz);
    int64_t seq = 0, t0 = 0;
    int started = 0, held = 0, rc;
    int64_t next = hil_clock_now(clk);
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        if (!started) {
            t0 = now;
            started = 1;
        }
        if (held) {
            /* Lockstep only: nothing more to do until the master stops. */
            next = INT64_MAX / 2; /* no more work; halved so the master's rounding cannot overflow */
            hil_node_heartbeat(node, now, 1000000);
            continue;
        }
        hil_joint_cmd_t m = {.utime = now, .seq = seq++, .mode = HIL_JOINT_CMD_T_MODE_RATE};
        if (!jog_eval(&prof, (double)(now - t0) * 1e-6, m.theta_dot_d)) {
            m.mode = HIL_JOINT_CMD_T_MODE_HOLD;
            held = 1;
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, "profile done: MODE_HOLD sent");
        }
        if (HIL_PUBLISH(node, "JOINT_CMD", hil_joint_cmd_t, &m) != 0) {
            fprintf(stderr, "%s: publish failed\n", node_name);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        hil_node_heartbeat(node, now, 1000000);
        if (held && cli.clock == HIL_CLOCK_REALTIME)
            break;
        next = held ? INT64_MAX / 2 : now + period_us;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", node_name, (double)hil_clock_now(clk) * 1e-6);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(node, hil_clock_now(clk), 0);
    hil_clock_destroy(clk);
    hil_node_destroy(node);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
