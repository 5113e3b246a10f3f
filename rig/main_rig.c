/* hil-rig: the two-robot kinematic-equivalence rig (rig/rig.h, docs/RIG.md),
 * run by the process skeleton (common/hil_proc.h) around rig/rig_app.h.
 * Live: PLANT_TRUTH and RIG_RESET in; RIG_STATE every 4 ms, ROBOT_A_CMD,
 * ROBOT_B_CMD, ROBOT_A_STATE and ROBOT_B_STATE every [servo] robot_every
 * cycles, RIG_FAULT on a fault and a reset (in lockstep several cycles per
 * wake, rig/rig_app.h). One-shot, without node and clock (rig_app_parsed):
 * --reset, and offline (no bus) --script or --log with --draw. Exit: 0 on
 * SIGINT/SIGTERM or the clock's STOP (or an offline run within the limits);
 * 2 on a bad command line or config; 1 on LCM, a clock ABORT, a fault. */
#include "common/hil_proc.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "rig/rig_app.h"

static const hil_proc_sub_t subs[] = {
    {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), rig_app_on_truth, 0},
    {"RIG_RESET", HIL_MSG(hil_rig_fault_t), rig_app_on_reset, HIL_SUB_NO_SEQ_CHECK},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    rig_app_t a = {0};
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.rig_path, "Rig config (default config/rig/rig.ini)", "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path,
         "Robot geometry and limits, both robots (default config/rig/kr16.ini)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &a.frames_path,
         "Hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &a.scenario_path,
         "Scenario; [target] and [plant] are read, for p_TG, q_TG, truth_rate_hz (default config/scenario/paper.ini)",
         "FILE"},
        {"script", 0, 0, G_OPTION_ARG_NONE, &a.script,
         "Offline: run the scripted capture approach (no bus), print the margins", NULL},
        {"script-seconds", 0, 0, G_OPTION_ARG_DOUBLE, &a.script_s,
         "Length of the --script run (default: approach + 10 s)", "S"},
        {"log", 'l', 0, G_OPTION_ARG_FILENAME, &a.log_path,
         "Offline: run over the PLANT_TRUTH of an lcm log, print the margins", "LOG"},
        {"draw", 'd', 0, G_OPTION_ARG_FILENAME, &a.draw_path, "Offline: draw the rig at --draw-times into this PNG",
         "FILE.png"},
        {"draw-times", 0, 0, G_OPTION_ARG_STRING, &a.draw_times,
         "Times (s from the start, ascending, up to 8) to draw (default 0,40,80)", "T1,T2,..."},
        {"rsi", 0, 0, G_OPTION_ARG_FILENAME, &a.rsi_path, "Real time: drive robots A and B over KUKA RSI", "RSI.ini"},
        {"reset", 0, 0, G_OPTION_ARG_NONE, &a.reset, "Send one RIG_RESET request to a running hil-rig and exit", NULL},
        {"per-cycle", 0, 0, G_OPTION_ARG_NONE, &a.per_cycle,
         "Lockstep: wake at every 4 ms cycle instead of once per truth period (the reference for the batched "
         "waking: the same payloads, more steps; real time always wakes per cycle)",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-rig",
                .parameter = "- two-robot kinematic-equivalence rig (robot A: tool + camera, robot B: mockup)",
                .summary = rig_app_summary,
                .entries = entries,
                .options = HIL_CLI_NODE,
            },
        .subs = subs,
        .parsed = rig_app_parsed, /* --reset, --script, --log: no participant */
        .configure = rig_app_configure,
        .step = rig_app_step,
        .finish = rig_app_finish,
        .destroy = rig_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
