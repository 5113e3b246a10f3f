/* hil-controller: the central controller (controller/controller.h), run by
 * the process skeleton (common/hil_proc.h) around
 * controller/controller_app.h. JOINT_STATE, GYRO and CAMERA_POSE in (and
 * the clock); every period JOINT_CMD, CONTROLLER_STATUS and MASS_ESTIMATE
 * out. It never subscribes to truth, and reads only [nominal], [initial]
 * and [target] of the scenario. One-shot, without node and clock:
 * --check-scenario. Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a
 * bad command line or config, or a scenario the pre-run check refuses; 1
 * when LCM fails or on a clock ABORT. */
#include "common/hil_proc.h"
#include "controller/controller_app.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_joint_state_t.h"

static const hil_proc_sub_t subs[] = {
    {"JOINT_STATE", HIL_MSG(hil_joint_state_t), controller_app_on_joints, 0},
    {"GYRO", HIL_MSG(hil_gyro_t), controller_app_on_gyro, 0},
    {"CAMERA_POSE", HIL_MSG(hil_camera_pose_t), controller_app_on_camera, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    controller_app_t a = {0};
    GOptionEntry entries[] = {
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &a.robot_path, "Robot file (default config/robot/table1.ini)", "FILE"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.cfg_path, "Controller config (default config/controller.ini)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &a.frames_path,
         "Hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &a.scn_path,
         "Scenario: [nominal], [initial], [target] are read, never [truth] (default config/scenario/paper.ini)",
         "FILE"},
        {"estimator", 'e', 0, G_OPTION_ARG_FILENAME, &a.est_path,
         "Estimator settings, every method (default config/estimator.ini)", "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &a.bundle_path,
         "hil-camera's tag bundle: poses naming other ids are rejected (default config/camera/bundle.ini)", "FILE"},
        {"camera-config", 0, 0, G_OPTION_ARG_FILENAME, &a.camera_path,
         "hil-camera's config, its [camera] read: poses whose covariance is below what that camera can have are "
         "rejected (default config/camera/camera.ini)",
         "FILE"},
        {"method", 0, 0, G_OPTION_ARG_STRING, &a.method,
         "The estimator method whose estimate the controller uses: paper, rls or integral (default: the estimator "
         "file's [estimator] method)",
         "NAME"},
        {"fixed-nominal", 'N', 0, G_OPTION_ARG_NONE, &a.fixed_nominal,
         "Estimator off: the nominal gamma and b0 (Eq. 58) in Eq. 37, whatever the config says", NULL},
        {"check-scenario", 'C', 0, G_OPTION_ARG_FILENAME, &a.check_path,
         "Only check FILE: run the model-only approach, print the verdict, exit 0 (reachable) or 2 (refused)", "FILE"},
        {"no-check", 0, 0, G_OPTION_ARG_NONE, &a.no_check, "Skip the pre-run check of the scenario at start-up", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-controller",
                .parameter = "- central controller of the space robot (self-tuning capture)",
                .summary =
                    "JOINT_STATE, GYRO, CAMERA_POSE in; JOINT_CMD, CONTROLLER_STATUS, MASS_ESTIMATE out every "
                    "[controller] period (docs/CONTROLLER.md). Kinematics calculator Eq. 28-30, motion controller "
                    "Eq. 31-33, inverse kinematics Eq. 34-37. Before it starts it runs the model-only approach of "
                    "the scenario and refuses one whose capture pose is out of reach.\n"
                    "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config, or a "
                    "scenario the check refuses; 1 when LCM fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE,
            },
        .subs = subs,
        .parsed = controller_app_parsed, /* --check-scenario: no participant */
        .configure = controller_app_configure,
        .connect = controller_app_connect,
        .step = controller_app_step,
        .destroy = controller_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
