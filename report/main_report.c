/* hil-report: the summary and the paper's figures of a recorded run.
 *
 *   hil-report RUN_DIR_OR_LOG [--out DIR] [--scenario FILE] [--frames FILE]
 *              [--json] [--csv CHANNEL[,CHANNEL...]] [--no-figures] [--video [--video-fps N] ...]
 * Argument handling; the report is report_run() (report/report.h).
 */
#include <glib.h>
#include <stdio.h>

#include "camera/lsan_mesa.h"
#include "report/report.h"

int main(int argc, char **argv)
{
    g_autofree char *out_dir = NULL, *scenario = NULL, *frames = NULL;
    report_video_args_t video = REPORT_VIDEO_DEFAULTS;
    gboolean json = FALSE, no_figures = FALSE, brief = FALSE;
    g_autofree char *at = NULL;
    g_auto(GStrv) csv_channels = NULL;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out_dir,
         "write summary.txt, summary.json, the figures and --csv exports into DIR (default for a run directory: "
         "RUN_DIR/report)",
         "DIR"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "scenario file: [truth] m0, b0 and [target] p_TG, q_TG, for the errors against truth (default: the one "
         "copied into the run directory)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames,
         "mounting transforms (config/frames.ini) for the camera's error against space truth (default: the run "
         "directory's copy)",
         "FILE"},
        {"json", 'j', 0, G_OPTION_ARG_NONE, &json, "print the summary as JSON instead of text", NULL},
        {"brief", 'b', 0, G_OPTION_ARG_NONE, &brief,
         "print only the headline table of a capture run (the files written are the same)", NULL},
        {"csv", 'c', 0, G_OPTION_ARG_STRING_ARRAY, &csv_channels,
         "export CHANNEL (repeatable, or comma-separated) as DIR/CHANNEL.csv, one row per message, every field",
         "CHANNEL"},
        {"no-figures", 0, 0, G_OPTION_ARG_NONE, &no_figures, "do not draw figures", NULL},
        {"at", 0, 0, G_OPTION_ARG_STRING, &at,
         "sample each method's m0 error at these times (s, comma-separated, at most 8) into the JSON summary", "T1,T2"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("RUN_DIR_OR_LOG - summary and figures of a recorded run");
    g_option_context_set_description(
        ctx, "RUN_DIR_OR_LOG is a run directory of hil-launch (its log, scenario and frames are found in it) or an\n"
             "lcm-logger file. Prints the summary; with an output directory also writes summary.txt,\n"
             "summary.json and the figures, each as NAME.csv + NAME.gp (gnuplot script) -> NAME.png + NAME.pdf:\n"
             "  fig7_closed_loop   Fig. 7: (a) position errors, (b) angle errors, from PLANT_TRUTH + scenario\n"
             "  fig8_estimation    Fig. 8: (a) delta m0, (b)-(d) delta b0 per axis, a column per estimator\n"
             "                     method, each with the method's own +-3 sigma band about the estimate\n"
             "  camera_error       CAMERA_POSE against the rig's actual poses and against space truth\n"
             "  rig_equivalence    RIG_STATE equivalence error\n"
             "  joints, carrier_rate, invariants   plant-side checks\n"
             "Truth for every error comes from PLANT_TRUTH and the scenario, never from the controller.\n"
             "A damaged or truncated log is read around the damage, which the summary names.\n"
             "Exit: 0 done; 1 a file could not be written or gnuplot failed; 2 bad command line, unreadable\n"
             "file or not an lcm-logger log; 3 the log is damaged (the report covers the events that could be "
             "read).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    report_video_add_options(ctx, &video);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2) {
        fprintf(stderr, "hil-report: %s\n", err ? err->message : "expected exactly one RUN_DIR_OR_LOG (see --help)");
        return REPORT_EXIT_USAGE;
    }
    if (video.enabled && report_video_check_args(&video) != 0)
        return REPORT_EXIT_USAGE;
    report_args_t a = {.input = argv[1],
                       .out_dir = out_dir,
                       .scenario = scenario,
                       .frames = frames,
                       .json = json,
                       .brief = brief,
                       .no_figures = no_figures,
                       .at = at,
                       .csv_channels = csv_channels,
                       .video = &video};
    return report_run(&a);
}
