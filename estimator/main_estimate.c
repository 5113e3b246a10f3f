/* hil-estimate: the online mass-property estimator (estimator.h) run over a
 * recorded log, with the log's own times, or live on the bus
 * (estimator/est_tool.h, estimator/estimate_app.h).
 *
 *   hil-estimate LOG [--method M] [--out FILE.csv] [--compare] ...
 *   hil-estimate --live [--lcm-url URL] [--out FILE.csv] [--compare] ...
 *
 * Exit status: 0 ok; 1 --compare found a difference or nothing to compare, or live: messages
 * were missed or LCM failed; 2 bad command line, config or log. */
#include "estimator/estimate_app.h"

int main(int argc, char **argv)
{
    estimate_app_t a = {0};
    GOptionEntry entries[] = {
        {"live", 0, 0, G_OPTION_ARG_NONE, &a.live,
         "no LOG: take JOINT_STATE, GYRO, CAMERA_POSE (and with --compare MASS_ESTIMATE) from the bus, until the "
         "CLOCK's STOP or SIGINT/SIGTERM",
         NULL},
        {"method", 'm', 0, G_OPTION_ARG_STRING, &a.method, "paper, rls, integral or all (default all)", "M"},
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &a.out, "write the estimate history as CSV to FILE (default: stdout)",
         "FILE.csv"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.config, "estimator config (default config/estimator.ini)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &a.frames_path,
         "hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path, "robot (default config/robot/table1.ini)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &a.scenario,
         "the run's scenario: [nominal] m0, b0 start the estimator (Eq. 58), [target] v is v_t as in hil-controller "
         "(default config/scenario/paper.ini)",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &a.bundle,
         "the camera's tag bundle (default config/camera/bundle.ini)", "FILE"},
        {"camera-config", 0, 0, G_OPTION_ARG_FILENAME, &a.camera,
         "the camera's config, [camera] read (default config/camera/camera.ini)", "FILE"},
        {"compare", 0, 0, G_OPTION_ARG_NONE, &a.compare,
         "check the result against the log's (or the bus's) MASS_ESTIMATE messages, payload for payload (exit 1 on a "
         "difference)",
         NULL},
        {"fixed-nominal", 0, 0, G_OPTION_ARG_NONE, &a.fixed_nominal,
         "the run's controller had the estimator off (hil-controller --fixed-nominal, or [controller] fixed_nominal): "
         "its estimates carry in_use 0, and so do these",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-estimate",
                .parameter = "LOG | --live - the mass-property estimator over a recorded log or the bus",
                .summary =
                    "Runs the estimator of hil-controller (estimator/estimator.h; Li, Wang, Liu 2016, Section 3.4)\n"
                    "over an lcm-logger LOG with the log's own times: JOINT_STATE, GYRO and CAMERA_POSE are paired\n"
                    "into samples exactly as hil-controller pairs them, and every selected method is updated. A\n"
                    "camera pose first passes hil-controller's checks (tag ids of --bundle, the covariance floor of\n"
                    "--camera-config, jumps beyond motion and drift): refusals are counted by reason and reported.\n"
                    "With --live the same messages come from the bus (a live run, or a log played with\n"
                    "lcm-logplayer -e 'JOINT_STATE|GYRO|CAMERA_POSE|CLOCK|MASS_ESTIMATE'): the result depends only on\n"
                    "the messages, so it is the log's as long as none is lost (seq gaps are counted). It ends at the\n"
                    "CLOCK's STOP, once the last inputs STOP's fence lists are in, or on SIGINT/SIGTERM. --lcm-url\n"
                    "only with --live; on udpm a 4 MB socket buffer is asked for unless the URL sets recv_buf_size.",
                .description =
                    "Output: one CSV row per method per camera sample: t_s, method, status, skip_reason, in_use,\n"
                    "gamma [1/kg], m0 [kg], b0_B [m], the Cramer-Rao sigmas, cond(A), the Appendix A bounds,\n"
                    "residual, n_samples, window_s, carrier_rot_rad. With --out a per-method summary goes to stdout.\n"
                    "Exit status: 0 ok; 1 --compare found a difference or nothing to compare, or --live missed or "
                    "rejected messages or LCM\n"
                    "failed; 2 bad command line, config, or a damaged or unreadable log.\n",
                .entries = entries,
                .options = HIL_CLI_LCM_URL,
                .max_positional = 1,
            },
        .parsed = estimate_app_parsed, /* LOG: the one-shot run over it */
        .configure = estimate_app_configure,
        .connect = estimate_app_connect,
        .poll = estimate_app_poll,
        .finish = estimate_app_finish,
        .destroy = estimate_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
