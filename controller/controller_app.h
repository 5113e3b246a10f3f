/* The hil-controller process around the controller core
 * (controller/controller.h) and its estimator (ctl_est): JOINT_STATE, GYRO
 * and CAMERA_POSE in; every [controller] period JOINT_CMD,
 * CONTROLLER_STATUS and MASS_ESTIMATE out. Used by
 * controller/main_controller.c through the skeleton (common/hil_proc.h).
 *
 * The pre-run check alone (--check-scenario FILE) is no participant and
 * runs without the skeleton's node, clock and loop: controller_app_parsed()
 * decides. At start-up a participant runs the same check (unless
 * --no-check) and refuses a scenario whose capture pose is out of reach. */
#pragma once

#include "common/hil_proc.h"
#include "common/hil_valid.h"
#include "controller/controller.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct controller_app {
    /* the command line; strings NULL until given (the skeleton frees them) */
    gchar *robot_path;  /* --robot, NULL: config/robot/table1.ini */
    gchar *cfg_path;    /* --config, NULL: config/controller.ini */
    gchar *frames_path; /* --frames, NULL: config/frames.ini */
    gchar *scn_path;    /* --scenario, NULL: config/scenario/paper.ini */
    gchar *check_path;  /* --check-scenario: check this scenario only */
    gchar *est_path;    /* --estimator, NULL: config/estimator.ini */
    gchar *bundle_path; /* --bundle, NULL: config/camera/bundle.ini (hil-camera's file: its tag ids) */
    gchar *camera_path; /* --camera-config, NULL: config/camera/camera.ini (its [camera]: the covariance floor) */
    gchar *method;      /* --method: overrides the estimator file's [estimator] method; NULL: the file's */
    gboolean fixed_nominal, no_check;

    ctl_config_t c;
    est_method_t in_use; /* the method whose estimate the controller uses */
    double M_m;          /* kg, the arm's mass (Eq. 59) */
    int64_t period_us;
    ctl_t *ctl;
    ctl_est_t *ce;

    /* live */
    hil_proc_t *proc;
    int started;
    int64_t next; /* us, the next cycle's time */
    int64_t seq, est_seq;
    int last_mode, last_why;
} controller_app_t;

/* The core's verdict on an input as a reject reason. */
hil_reject_t controller_app_check_input(ctl_input_t r);

/* hil_proc_def_t callbacks and the handlers; app is a controller_app_t.
 * parsed: with --check-scenario, the one-shot check (its exit status: 0
 * reachable, 2 refused or a bad config); else HIL_PROC_CONTINUE and the
 * process is a participant. */
int controller_app_parsed(hil_proc_t *p, void *app, GError **err);
int controller_app_configure(hil_proc_t *p, void *app, GError **err);
/* The node's flood check of CAMERA_POSE at the configured camera_rate. */
int controller_app_connect(hil_proc_t *p, void *app, GError **err);
hil_reject_t controller_app_on_joints(const void *msg, int64_t recv_utime, void *app);
hil_reject_t controller_app_on_gyro(const void *msg, int64_t recv_utime, void *app);
hil_reject_t controller_app_on_camera(const void *msg, int64_t recv_utime, void *app);
int64_t controller_app_step(hil_proc_t *p, void *app, int64_t now);
void controller_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
