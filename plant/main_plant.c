/* hil-plant: the free-floating dynamics process (docs/PLANT.md), run by the
 * process skeleton (common/hil_proc.h) around plant/plant_app.h: robot and
 * scenario files in, JOINT_TORQUE (zero-order hold from each message's
 * utime) in, PLANT_TRUTH and HEARTBEAT out.
 *
 * Exit status: 0 on STOP or SIGINT/SIGTERM, 2 on a bad config or command
 * line, 1 when the clock aborts or LCM fails. */
#include "common/hil_proc.h"
#include "hil/hil_joint_torque_t.h"
#include "plant/plant_app.h"

static const hil_proc_sub_t subs[] = {
    {"JOINT_TORQUE", HIL_MSG(hil_joint_torque_t), plant_app_on_torque, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    plant_app_t a = {0};
    GOptionEntry entries[] = {
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path, "Robot file (default config/robot/table1.ini)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &a.scn_path, "Scenario file (default config/scenario/paper.ini)",
         "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-plant",
                .parameter = "- free-floating space-robot and target dynamics (ODE)",
                .summary = "Subscribes JOINT_TORQUE (zero-order hold from each message's utime), "
                           "publishes PLANT_TRUTH at [plant] truth_rate_hz and HEARTBEAT at 1 Hz. "
                           "Exit: 0 on STOP or SIGINT/SIGTERM, 2 on bad config, 1 on clock abort.",
                .entries = entries,
                .options = HIL_CLI_NODE,
                .clock_short = 'c', /* -s is --scenario */
            },
        .subs = subs,
        .configure = plant_app_configure,
        .step = plant_app_step,
        .destroy = plant_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
