/* hil-fakecam: A TEST STAND-IN for hil-camera (tools/fakecam.h), run by the
 * process skeleton (common/hil_proc.h) around tools/fakecam_app.h.
 * PLANT_TRUTH in; CAMERA_POSE (M in C from truth, with the paper's noise)
 * out at --rate, stamped with the truth's time as mid-exposure. Exit: 0 on
 * SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1
 * when LCM fails or on a clock ABORT. */
#include "hil/hil_plant_truth_t.h"
#include "tools/fakecam_app.h"

static const hil_proc_sub_t subs[] = {
    {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), fakecam_app_on_truth, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    fakecam_app_t a = {
        .rate = 4.0, .phase = 0.15, .sigma_p = 0.001, .sigma_deg = 1.0, .fov_deg = 40.0, .range = 3.0, .max_age = 0.1};
    GOptionEntry entries[] = {
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &a.frames_path, "Mounting transforms (default config/frames.ini)",
         "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &a.scenario_path,
         "Scenario whose [target] p_TG, q_TG place G (default config/scenario/paper.ini)", "FILE"},
        {"rate", 0, 0, G_OPTION_ARG_DOUBLE, &a.rate, "Measurements per second (default 4, the paper's)", "HZ"},
        {"phase", 0, 0, G_OPTION_ARG_DOUBLE, &a.phase, "Time of the first measurement, s (default 0.15)", "S"},
        {"sigma-p", 0, 0, G_OPTION_ARG_DOUBLE, &a.sigma_p, "Position noise per axis of p_CM, m (default 0.001)", "M"},
        {"sigma-deg", 0, 0, G_OPTION_ARG_DOUBLE, &a.sigma_deg, "Attitude noise per axis, deg (default 1)", "DEG"},
        {"fov-deg", 0, 0, G_OPTION_ARG_DOUBLE, &a.fov_deg,
         "Half-angle of the view cone; M outside it is not detected (default 40)", "DEG"},
        {"range", 0, 0, G_OPTION_ARG_DOUBLE, &a.range, "Farthest detection, m (default 3)", "M"},
        {"max-age", 0, 0, G_OPTION_ARG_DOUBLE, &a.max_age, "Oldest usable truth, s (default 0.1)", "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-fakecam",
                .parameter = "- TEST STAND-IN camera: CAMERA_POSE from PLANT_TRUTH with noise",
                .summary = "Not the rig's camera: it reads truth. M in C from the end-effector and target truth "
                           "through config/frames.ini and the scenario's capture frame, plus white noise, "
                           "published on CAMERA_POSE (status NO_DETECTION when M is behind the camera, outside the "
                           "view cone or out of range, or when truth is stale).\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1 "
                           "when LCM fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE | HIL_CLI_SEED,
                .seed_help = "Seed of the measurement noise (default 1)",
            },
        .subs = subs,
        .parsed = fakecam_app_parsed,
        .configure = fakecam_app_configure,
        .step = fakecam_app_step,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
