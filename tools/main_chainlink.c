/* hil-chainlink: a diagnostic lockstep participant, for tests of the clock
 * protocol only (docs/LOCKSTEP.md); run by the process skeleton
 * (common/hil_proc.h) around tools/chainlink_app.h. */
#include "common/hil_proc.h"
#include "tools/chainlink_app.h"

int main(int argc, char **argv)
{
    chainlink_app_t a = {.period_us = 1000};
    GOptionEntry entries[] = {
        {"in", 'i', 0, G_OPTION_ARG_STRING, &a.in_ch, "Input channel (joint_cmd_t); none if absent", "CHANNEL"},
        {"out", 'o', 0, G_OPTION_ARG_STRING, &a.out_ch, "Output channel (joint_cmd_t), required", "CHANNEL"},
        {"period-us", 'p', 0, G_OPTION_ARG_INT64, &a.period_us, "Publish period in us (default 1000)", "US"},
        {"mix-heard", 0, 0, G_OPTION_ARG_NONE, &a.mix_heard,
         "Also mix in the simulated time at which the newest input was handled: a deliberately wrong "
         "participant whose output depends on the clock's schedule (tests)",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-chainlink",
                .parameter = "- diagnostic lockstep participant (tests of the clock protocol)",
                .summary = "Publishes OUT every PERIOD: a deterministic function of the last IN and the "
                           "time. Not part of the rig.\n"
                           "Exit: 0 on STOP or SIGINT/SIGTERM; 2 on a bad command line; 1 on ABORT or "
                           "when LCM fails.",
                .entries = entries,
                .options = HIL_CLI_NODE,
                .clock_short = 'c',
                .clock_default = HIL_CLOCK_LOCKSTEP,
            },
        .configure = chainlink_app_configure,
        .connect = chainlink_app_connect,
        .step = chainlink_app_step,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
