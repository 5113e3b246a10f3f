/* hil-calibrate: the camera calibrated as a lab calibrates it, intrinsics
 * (cv::calibrateCamera) and hand-eye (cv::calibrateHandEye), on rendered or
 * real images of the tag grid (calib/calib_tool.h; docs/OPERATIONS.md,
 * "Calibrating the camera"). Exit: 0; 1 too few usable images or a solve
 * failed; 2 bad command line, config, image or poses file. */
#include <stdio.h>
#include <string.h>

#include "calib/calib_tool.h"
#include "camera/lsan_mesa.h"
#include "common/hil_cli.h"

int main(int argc, char **argv)
{
    /* static: the option strings stay reachable until exit */
    static camera_calib_opts_t o;
    int method = CAMERA_HAND_EYE_PARK;
    GOptionEntry entries[] = {
        {"camera", 'c', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.camera,
         "hil-camera config: intrinsics: the start, rewritten into --out; hand-eye: the calibrated camera", "FILE"},
        {"target", 't', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.target,
         "Target, a tag bundle file (default config/camera/calib_target.ini)", "FILE"},
        {"images", 'i', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.images,
         "Real images: every PNG/JPEG of DIR (hand-eye: those of DIR/flange_poses.txt); default: rendered", "DIR"},
        {"poses", 'p', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.poses,
         "hand-eye with --images: 'IMAGE px py pz qw qx qy qz' a line, robot A's flange in its base (m)", "FILE"},
        {"truth", 0, 0, G_OPTION_ARG_FILENAME, (gpointer)&o.truth,
         "Rendered: the camera config to render with (default --camera)", "FILE"},
        {"truth-frames", 0, 0, G_OPTION_ARG_FILENAME, (gpointer)&o.truth_frames,
         "Rendered hand-eye: frames file whose [hand_eye] is the true mount (default --frames)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.frames,
         "hand-eye: frames file rewritten into --out (default config/frames.ini)", "FILE"},
        {"rig", 'r', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.rig,
         "hand-eye: rig config whose [tool_a] places E on the flange (default config/rig/rig.ini)", "FILE"},
        {"views", 'n', 0, G_OPTION_ARG_INT, &o.views, "Rendered: images (default 24; hand-eye 16)", "N"},
        {"save-images", 0, 0, G_OPTION_ARG_FILENAME, (gpointer)&o.save_images,
         "Rendered: write the images (hand-eye: and flange_poses.txt) to DIR", "DIR"},
        {"flange-noise", 0, 0, G_OPTION_ARG_STRING, (gpointer)&o.flange_noise,
         "Rendered hand-eye: 1 sigma per axis of the flange poses the robot reports (default 0,0)", "MM,DEG"},
        {"decimate", 'd', 0, G_OPTION_ARG_DOUBLE, &o.decimate, "AprilTag quad_decimate (default --camera's)", "F"},
        {"method", 'm', 0, G_OPTION_ARG_INT, &method,
         "hand-eye: 0 Tsai, 1 Park (default), 2 Horaud, 3 Andreff, 4 Daniilidis", "N"},
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, (gpointer)&o.out,
         "Write the result (the --camera or --frames file's text)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-calibrate",
        .parameter = "intrinsics|hand-eye - camera calibration with OpenCV",
        .summary = "intrinsics: cv::calibrateCamera on images of the tag grid -> [camera] of --camera.\n"
                   "hand-eye: cv::calibrateHandEye on flange poses and the grid's poses -> [hand_eye] of --frames.\n"
                   "Exit: 0 calibrated; 1 too few usable images or a solve failed; 2 bad command line, file or image.",
        .entries = entries,
        .options = HIL_CLI_SEED,
        .seed_help = "Seed of the rendered views and sensor noise (default 1)",
        .max_positional = 1,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    int he = argc == 2 && strcmp(argv[1], "hand-eye") == 0;
    if (argc != 2 || (!he && strcmp(argv[1], "intrinsics") != 0)) {
        fprintf(stderr, "hil-calibrate: expected intrinsics or hand-eye (see --help)\n");
        return 2;
    }
    o.seed = (long)cli.seed;
    o.method = (camera_hand_eye_method_t)method;
    g_autoptr(GError) err = NULL;
    if (camera_calib_run(he ? CAMERA_CALIB_HAND_EYE : CAMERA_CALIB_INTRINSICS, &o, stdout, NULL, &err) != 0) {
        fprintf(stderr, "hil-calibrate: %s\n", err->message);
        return err->domain == CAMERA_CALIB_ERROR ? 1 : 2;
    }
    return 0;
}
