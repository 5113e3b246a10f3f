/* hil-rigfeed: a scripted RIG_STATE for running and testing hil-camera
 * without the rig (issue 12), run by the process skeleton
 * (common/hil_proc.h) around camera/rigfeed_app.h: the camera fixed at
 * the lab origin, the bundle approaching it, swaying, out of view between
 * --lost-from and --lost-to. Real time or lockstep, like every process.
 * Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line;
 * 1 when LCM fails or on a clock ABORT. */
#include "camera/rigfeed_app.h"

int main(int argc, char **argv)
{
    rigfeed_app_t a = {.rate = 250, .from = 0.8, .to = 0.3, .approach = 10, .lost_from = -1, .lost_to = -1};
    GOptionEntry entries[] = {
        {"rate", 'r', 0, G_OPTION_ARG_DOUBLE, &a.rate, "RIG_STATE rate, Hz (default 250)", "HZ"},
        {"from", 0, 0, G_OPTION_ARG_DOUBLE, &a.from, "Start distance camera to bundle, m (default 0.8)", "M"},
        {"to", 0, 0, G_OPTION_ARG_DOUBLE, &a.to, "End distance, m (default 0.3)", "M"},
        {"approach", 0, 0, G_OPTION_ARG_DOUBLE, &a.approach, "Approach time, s (default 10)", "S"},
        {"lost-from", 0, 0, G_OPTION_ARG_DOUBLE, &a.lost_from, "Bundle out of view from this time, s (default never)",
         "S"},
        {"lost-to", 0, 0, G_OPTION_ARG_DOUBLE, &a.lost_to, "... until this time, s", "S"},
        {"batch", 0, 0, G_OPTION_ARG_DOUBLE, &a.batch,
         "Wake every this many seconds (on its grid) and publish the cycles since the last wake at once, each "
         "stamped with its cycle time (default 0: every cycle at its time)",
         "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-rigfeed",
                .parameter = "- scripted RIG_STATE for hil-camera",
                .summary = "Publishes RIG_STATE (camera at the lab origin, the tag bundle approaching it) at "
                           "--rate, cycle by cycle or (--batch) in batches.\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line; 1 when LCM "
                           "fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE,
            },
        .parsed = rigfeed_app_parsed,
        .step = rigfeed_app_step,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
