/* hil-jog: publishes JOINT_CMD from a joint-rate profile (tools/jog.h,
 * config/jog/NAME.ini), to exercise the joints and the plant without the
 * controller; run by the process skeleton (common/hil_proc.h) around
 * tools/jog_app.h. At the end of the profile it publishes MODE_HOLD; in
 * real time it then exits 0, in lockstep it idles (acknowledging steps)
 * until the master's STOP and exits 0 then. 2 on a bad command line or
 * profile; 1 when LCM fails or on a clock ABORT. */
#include "common/hil_proc.h"
#include "tools/jog_app.h"

int main(int argc, char **argv)
{
    jog_app_t a = {0};
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.cfg_path, "Joint-rate profile (default config/jog/step.ini)",
         "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path,
         "Robot config, to check the profile against theta_dot_max (default config/robot/table1.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-jog",
                .parameter = "- publish JOINT_CMD from a joint-rate profile",
                .summary = "Stands in for the controller: JOINT_CMD at the profile's rate, rates from "
                           "its segments or sinusoids, then MODE_HOLD at the end.\n"
                           "Exit: 0 at the end of the profile (lockstep: at the master's STOP after it) "
                           "or on SIGINT/SIGTERM; 2 on a bad command line or profile; 1 when LCM fails or "
                           "on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE,
            },
        .configure = jog_app_configure,
        .connect = jog_app_connect,
        .step = jog_app_step,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
