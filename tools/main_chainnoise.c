/* hil-chainnoise: the camera chain's measured noise over recorded runs, and
 * the estimator's camera-noise model from it (tools/chainnoise.h;
 * docs/ESTIMATOR.md, "The chain's measured noise").
 *
 *   hil-chainnoise LOG_OR_RUN_DIR [more...] [--from S] [--to S]
 *                  [--scenario FILE] [--frames FILE] [--csv FILE] [--apply ESTIMATOR_INI]
 *
 * This is its command line; the logs are read, the statistics printed and
 * the model applied by tools/chainnoise_tool.h.
 */
#include <glib.h>
#include <math.h>
#include <stdio.h>

#include "tools/chainnoise_tool.h"

#define PROG "hil-chainnoise"

int main(int argc, char **argv)
{
    double from = -INFINITY, to = INFINITY;
    g_autofree char *scenario = NULL, *frames = NULL, *csv_path = NULL, *apply = NULL;
    GOptionEntry entries[] = {
        {"from", 0, 0, G_OPTION_ARG_DOUBLE, &from,
         "only camera frames from S s on (since each log's first PLANT_TRUTH; default: the start)", "S"},
        {"to", 0, 0, G_OPTION_ARG_DOUBLE, &to, "only camera frames up to S s (default: the end)", "S"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "scenario whose [target] p_TG, q_TG place G on the target (default: a run directory's copy, for a log "
         "config/scenario/paper.ini)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames,
         "mounting transforms [hand_eye], [mockup] (default: a run directory's copy, for a log config/frames.ini)",
         "FILE"},
        {"csv", 'c', 0, G_OPTION_ARG_FILENAME, &csv_path,
         "write every pair to FILE: run, t_s, the error in C and in I and the true Delta P (m)", "FILE"},
        {"apply", 'a', 0, G_OPTION_ARG_FILENAME, &apply,
         "rewrite [estimator] sigma_camera and tau_camera of FILE (an estimator config) with the model, every other "
         "line kept (tau_camera inserted after sigma_camera if absent)",
         "ESTIMATOR_INI"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx =
        g_option_context_new("LOG_OR_RUN_DIR [more...] - the camera chain's measured noise, for the estimator");
    g_option_context_set_summary(
        ctx, "Every CAMERA_POSE of status OK against PLANT_TRUTH at its mid-exposure time (interpolated between\n"
             "the two samples around it): error = measured - true, of p_CM in the camera C (x, y lateral, z depth)\n"
             "and of Delta P (Eq. 28) in I, both with the TRUE end-effector pose, so that only the chain (rig,\n"
             "rendering, detection, pose) is in it. Per axis: bias, std, lag-1 autocorrelation rho1 at the camera\n"
             "period, the first-order Gauss-Markov fit tau = -dt / ln rho1 with standard errors (AR(1)), and the\n"
             "AR(1) check: the lag-1 autocorrelation of the whitened residual e_k - rho1 e_(k-1) (white: within\n"
             "+-bound = 1.96 / sqrt(n)). Several logs are pooled (the mean over all, lag-1 products within each\n"
             "run). The pooled isotropic model in I (sigma = sqrt of the mean variance, rho1 = mean lag-1\n"
             "autocovariance / mean variance) is printed as an [estimator] snippet.");
    g_option_context_set_description(
        ctx, "A run directory's log, scenario and frames are found in it (as hil-report finds them).\n"
             "Exit: 0; 1 a log without a usable pair (no model is applied); 2 bad command line, unreadable or\n"
             "empty file, not a log, a scenario or frames file without the keys, an --apply FILE without\n"
             "[estimator] sigma_camera; 3 a log is damaged (the statistics cover the events that could be read).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc < 2) {
        fprintf(stderr, PROG ": %s\n", err ? err->message : "expected at least one LOG_OR_RUN_DIR (see --help)");
        return CHAINNOISE_EXIT_USAGE;
    }
    if (!(from <= to) || isnan(from) || isnan(to)) {
        fprintf(stderr, PROG ": --from must not be after --to\n");
        return CHAINNOISE_EXIT_USAGE;
    }
    const chainnoise_tool_opts_t o = {
        .from_s = from, .to_s = to, .scenario = scenario, .frames = frames, .csv_path = csv_path, .apply = apply};
    return chainnoise_tool_run(&o, argv + 1, argc - 1);
}
