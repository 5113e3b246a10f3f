/* The hil-joints process around the joint simulator core (plant/joints.h):
 * JOINT_CMD + PLANT_TRUTH in; JOINT_TORQUE (to the plant) and JOINT_STATE
 * (to the controller) out every control cycle. Used by plant/main_joints.c
 * through the skeleton (common/hil_proc.h). */
#pragma once

#include "common/hil_proc.h"
#include "common/hil_robot.h"
#include "plant/joints.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct joints_app {
    gchar *cfg_path;   /* --config, NULL: config/joints.ini */
    gchar *robot_path; /* --robot, NULL: config/robot/table1.ini */

    hil_proc_t *proc;
    joints_t *joints;
    joints_config_t cfg;
    int64_t period_us;
    int64_t seq_torque, seq_state;
} joints_app_t;

/* hil_proc_def_t callbacks and the handlers; app is a joints_app_t. */
int joints_app_configure(hil_proc_t *p, void *app, GError **err);
hil_reject_t joints_app_on_cmd(const void *msg, int64_t recv_utime, void *app);
hil_reject_t joints_app_on_truth(const void *msg, int64_t recv_utime, void *app);
int64_t joints_app_step(hil_proc_t *p, void *app, int64_t now);
void joints_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
