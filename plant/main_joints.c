/* hil-joints: the joint electronic simulator process (plant/joints.h), run
 * by the process skeleton (common/hil_proc.h) around plant/joints_app.h.
 * JOINT_CMD + PLANT_TRUTH in; JOINT_TORQUE and JOINT_STATE out every
 * control cycle. Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad
 * command line or config; 1 when LCM fails or on a clock ABORT. */
#include "common/hil_proc.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/joints_app.h"

static const hil_proc_sub_t subs[] = {
    {"JOINT_CMD", HIL_MSG(hil_joint_cmd_t), joints_app_on_cmd, 0},
    {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), joints_app_on_truth, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    joints_app_t a = {0};
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.cfg_path, "Joint simulator config (default config/joints.ini)",
         "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path,
         "Robot config: joint limits, link inertias (default config/robot/table1.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-joints",
                .parameter = "- joint electronic simulator",
                .summary = "Velocity servo per joint on a 25 ms cycle: JOINT_CMD and PLANT_TRUTH in, "
                           "JOINT_TORQUE and JOINT_STATE out (docs/JOINTS_GYRO.md).\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or "
                           "config; 1 when LCM fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE | HIL_CLI_SEED,
                .seed_help = "Seed of the rate noise (default 1)",
            },
        .subs = subs,
        .configure = joints_app_configure,
        .step = joints_app_step,
        .destroy = joints_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
