/* hil-camera: the eye-in-hand camera (camera/camera.h, docs/CAMERA.md), run
 * by the process skeleton (common/hil_proc.h) around camera/camera_app.h.
 * RIG_STATE in (camera C and bundle M in the lab L; never PLANT_TRUTH);
 * one frame per camera period, rendered from the rig at mid-exposure,
 * distorted, noised, detected and posed by a worker thread between the
 * frame's input step and its publication (exposure end + latency);
 * CAMERA_POSE out stamped with the mid-exposure time, and a decimated
 * CAMERA_IMAGE. Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad
 * command line or config; 1 when LCM or OSMesa fails or on a clock ABORT. */
#include "camera/camera_app.h"
#include "camera/lsan_mesa.h"
#include "hil/hil_rig_state_t.h"

static const hil_proc_sub_t subs[] = {
    {"RIG_STATE", HIL_MSG(hil_rig_state_t), camera_app_on_rig, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    camera_app_t *a = g_new0(camera_app_t, 1); /* the ring is large: not on the stack */
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a->cfg_path, "Camera config (default config/camera/camera.ini)",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &a->bundle_path, "Tag bundle (default config/camera/bundle.ini)",
         "FILE"},
        {"calib-error", 'e', 0, G_OPTION_ARG_FILENAME, &a->calerr_path,
         "Calibration error: [calibration_error] of FILE, drawn from --seed (default: none)", "FILE"},
        {"told-camera", 't', 0, G_OPTION_ARG_FILENAME, &a->told_path,
         "Intrinsics the pose estimator is told: [camera] of FILE (default: --config's)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &a->scenario_path,
         "Scenario whose [blackout] the camera honours (no tag seen; default: none)", "FILE"},
        {"save-frames", 'f', 0, G_OPTION_ARG_FILENAME, &a->save_dir,
         "Write every frame as DIR/frame_NNNNNN.png at full resolution, with DIR/index.csv of their stamps (the "
         "directory must exist): a record that [source] kind = files replays",
         "DIR"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-camera",
                .parameter = "- eye-in-hand camera: OSMesa render, AprilTag detection, OpenCV pose",
                .summary = "RIG_STATE in (camera and tag bundle in the lab frame); CAMERA_POSE (bundle M in camera C, "
                           "stamped at mid-exposure, with status, reprojection RMS, covariance and latency) out at "
                           "[output] rate, and CAMERA_IMAGE (grey, downscaled) every [output] image_every frames. "
                           "A frame exposed until t is rendered from the rig at mid-exposure, its input taken at t + "
                           "[output] input_delay, and published at t + [output] latency; a worker thread computes it "
                           "in between while the rest of the set runs on (docs/CAMERA.md). With --calib-error the "
                           "image is rendered with the true intrinsics and mounts, drawn from --seed, and measured "
                           "with the told ones; the draw is printed as 'manifest:' lines (hil-launch copies them into "
                           "manifest.ini). Counters at exit on stdout. Sets LP_NUM_THREADS=1 unless given.\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1 when "
                           "LCM or OSMesa fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE | HIL_CLI_SEED,
                .seed_help = "Seed of the sensor noise (default 1)",
            },
        .subs = subs,
        .configure = camera_app_configure,
        .connect = camera_app_connect,
        .step = camera_app_step,
        .finish = camera_app_finish,
        .destroy = camera_app_destroy,
    };
    int status = hil_proc_main(&def, a, argc, argv);
    g_free(a);
    return status;
}
