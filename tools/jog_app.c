/* The hil-jog process (tools/jog_app.h). */
#include "tools/jog_app.h"

#include <math.h>

#include "common/hil_robot.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"

typedef struct load_ctx {
    const hil_robot_t *robot;
    jog_profile_t *prof;
} load_ctx_t;

static int read_profile(hil_config_t *c, void *out, GError **err)
{
    load_ctx_t *l = out;
    return jog_profile_load(c, l->robot, l->prof, err);
}

int jog_app_configure(hil_proc_t *p, void *app, GError **err)
{
    (void)p;
    jog_app_t *a = app;
    hil_robot_t robot;
    load_ctx_t l = {&robot, &a->prof};
    if (hil_robot_load(a->robot_path ? a->robot_path : "config/robot/table1.ini", &robot, err) != 0 ||
        hil_proc_read_config(a->cfg_path ? a->cfg_path : "config/jog/step.ini", read_profile, &l, err) != 0)
        return HIL_EXIT_USAGE;
    a->period_us = (int64_t)llround(1e6 / a->prof.rate_hz);
    hil_proc_publishes(p, "JOINT_CMD", a->prof.rate_hz);
    return 0;
}

int jog_app_connect(hil_proc_t *p, void *app, GError **err)
{
    (void)app;
    (void)err;
    hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, "profile");
    return 0;
}

int64_t jog_app_step(hil_proc_t *p, void *app, int64_t now)
{
    jog_app_t *a = app;
    hil_node_t *node = hil_proc_node(p);
    if (!a->started) {
        a->t0 = now;
        a->started = 1;
    }
    if (a->held)              /* lockstep only: nothing more to do until the master stops */
        return INT64_MAX / 2; /* halved so the master's rounding cannot overflow */
    hil_joint_cmd_t m = {.utime = now, .seq = a->seq++, .mode = HIL_JOINT_CMD_T_MODE_RATE};
    if (!jog_eval(&a->prof, (double)(now - a->t0) * 1e-6, m.theta_dot_d)) {
        m.mode = HIL_JOINT_CMD_T_MODE_HOLD;
        a->held = 1;
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, "profile done: MODE_HOLD sent");
    }
    HIL_PROC_PUBLISH(p, "JOINT_CMD", hil_joint_cmd_t, &m);
    if (a->held && hil_proc_cli(p)->clock == HIL_CLOCK_REALTIME)
        return HIL_PROC_DONE;
    return a->held ? INT64_MAX / 2 : now + a->period_us;
}
