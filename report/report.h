/* Run report: turns the messages of a recorded run into a summary (text and
 * JSON) and the paper's figures. The core is fed decoded messages
 * (report_add_*, no LCM); report_run() is hil-report itself: it reads a
 * run's log (common/hil_log.h) and feeds them. Figures are written as data
 * (CSV) plus a gnuplot script each, which gnuplot turns into PNG and PDF, so
 * a user can restyle any figure. report/report_internal.h lists the files.
 *
 * Truth for every error comes from PLANT_TRUTH in the log and from the
 * scenario and frames of the run (report_set_scene), never from what the
 * controller believed.
 */
#pragma once

#include <glib.h>
#include <stdint.h>
#include <stdio.h>

#include "camera/calerr.h"
#include "common/hil_math.h"
#include "common/hil_scenario.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "hil/hil_rig_state_t.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct report report_t;

/* What the run was set up with, for the errors against truth. */
typedef struct report_scene {
    int have_mass;                     /* scenario [truth]: m0, b0_B */
    double m0;                         /* kg, at the start */
    double b0_B[3];                    /* m */
    hil_scn_mass_change_t mass_change; /* scenario [mass_change]: m0 at t is hil_scn_m0_at() */
    int have_capture;                  /* scenario [target]: p_TG, q_TG */
    hil_xform_t T_TG;                  /* capture frame G in the target body T */
    int have_frames;                   /* config/frames.ini */
    hil_xform_t T_EC;                  /* camera C in the end-effector E */
    hil_xform_t T_GM;                  /* tag bundle M in the capture frame G */
    /* the camera's calibration error (manifest.ini [calibration_error]) and
     * tag bundle, for the error budget's calibration share */
    int have_calerr;
    camera_calerr_t calerr;
    int have_bundle;
    camera_bundle_t bundle;
} report_scene_t;

/* The caller must call report_destroy(). */
report_t *report_create(void);
void report_destroy(report_t *r);

void report_set_scene(report_t *r, const report_scene_t *scene);
/* Shorthand for the mass properties alone. */
void report_set_truth(report_t *r, double m0, const double b0_B[3]);
/* Real-time factor of the run, when the run directory tells it (else NaN). */
void report_set_rtf(report_t *r, double rtf);
/* Times (s since the start of the log, at most 8) at which the JSON summary
 * samples each method's m0 error ("m0_err_at_kg"), for campaigns. */
void report_set_sample_times(report_t *r, const double *t_s, int n);
/* The log was first damaged at byte offset (the events around it were read). */
void report_set_damage(report_t *r, int64_t offset, const char *reason);
/* How the run ended, from its manifest ([run] exit_reason, exit_status,
 * exit_detail as hil-launch wrote them; NULL reason: not known). */
void report_set_run_end(report_t *r, const char *reason, int status, const char *detail);
/* One source of one channel that a receiver's flood check dropped messages
 * of (common/hil_inflow.h): the line "NAME: inflow CHANNEL declared R Hz
 * burst B source ID accepted N rate N queue N" its node prints at the end
 * (logs/NAME.log). */
typedef struct report_flood {
    char process[64], channel[64], source[24];
    double declared_hz;
    int64_t accepted, rate, queue;
} report_flood_t;
/* Parse one such line: 0, or -1 when it is not one. */
int report_flood_parse(const char *line, report_flood_t *out);
void report_add_flood(report_t *r, const report_flood_t *f);

/* 1 when the manifest says the run ended on a fault (anything but
 * captured, duration, finished, interrupted... see report.c) */
int report_run_failed(const report_t *r);

/* Count one log event on channel (any channel, decoded or not). */
void report_count(report_t *r, const char *channel, int64_t utime, int decoded);

void report_add_truth(report_t *r, const hil_plant_truth_t *m);
void report_add_joint_state(report_t *r, const hil_joint_state_t *m);
void report_add_joint_cmd(report_t *r, const hil_joint_cmd_t *m);
void report_add_gyro(report_t *r, const hil_gyro_t *m);
void report_add_heartbeat(report_t *r, const hil_heartbeat_t *m);
void report_add_controller(report_t *r, const hil_controller_status_t *m);
void report_add_estimate(report_t *r, const hil_mass_estimate_t *m);
void report_add_camera(report_t *r, const hil_camera_pose_t *m);
void report_add_rig_state(report_t *r, const hil_rig_state_t *m);
void report_add_rig_fault(report_t *r, const hil_rig_fault_t *m);

/* Figures of the run into out_dir (must exist): per figure NAME.csv,
 * NAME.gp and, drawn by gnuplot, NAME.png and NAME.pdf. Only figures with
 * data are written. Returns the number of figures, or -1 (with a line on
 * stderr) when a file cannot be written or gnuplot fails. */
int report_write_figures(report_t *r, const char *out_dir);

/* The summary, human-readable, key: value lines. */
void report_print_summary(const report_t *r, FILE *out);
/* The headline of a capture run as a short table: outcome, final errors,
 * estimates per method (each with its final error in its own sigmas, z,
 * sigma / CRB and INCONSISTENT when some |z| > 3), real-time factor,
 * rejects and faults. */
void report_print_brief(const report_t *r, FILE *out);
/* The summary as one JSON object (docs/OPERATIONS.md lists the keys). */
void report_write_json(const report_t *r, FILE *out);

/* Largest |r_g(t) - r_g(0)| (m) and |p_lin| (N s), and the angular
 * momentum drift |h(t) - h(0)| (N m s) seen in PLANT_TRUTH; NaN when no
 * finite sample was seen. */
double report_com_drift(const report_t *r);
double report_max_linear_momentum(const report_t *r);
double report_angular_momentum_drift(const report_t *r);

/* Capture outcome: 1 once CONTROLLER_STATUS reported CAPTURED; its first
 * time (s since the start of the log) or NaN. */
int report_captured(const report_t *r);
double report_capture_time(const report_t *r);
/* The headline figures are taken at a simulated instant the run defines,
 * not where the stop after the verdict lands (the wall clock's): the
 * controller's CAPTURED decision, else its ABORT, else the end of the log
 * (INFINITY: the last sample), in s since the start of the log. */
double report_headline_time(const report_t *r);
/* The relative pose of G to E from PLANT_TRUTH and the scene at the
 * headline time (|Delta P| m, |Delta Phi| rad); NaN without truth or
 * capture frame. */
double report_final_dP(const report_t *r);
double report_final_dPhi(const report_t *r);
/* The same HIL_VERDICT_AFTER_S (common/hil_clock.h) past the verdict: NaN
 * without one, or when the log ends before. */
double report_after_dP(const report_t *r);
double report_after_dPhi(const report_t *r);
/* m0 estimate of method (mass_estimate_t.METHOD_*) at the headline time;
 * NaN if none. */
double report_final_m0(const report_t *r, int method);
/* The true carrier mass at the headline time ([truth] m0 with its
 * [mass_change]); NaN without a scenario. */
double report_true_m0(const report_t *r);

/* ---- the error budget (report_budget.c, docs/CAMERA.md "Error budget") ------ */

/* The sources of an OK camera frame's error against space truth (each a
 * pose difference of M in C at the frame's stamp, position in C):
 *   RIG          the rig's actual C and M (RIG_STATE, the nominal mounts on
 *                the robots' actual flanges) against space truth (PLANT_TRUTH
 *                with the nominal frames): kinematic equivalence;
 *   CALIB        the pose the estimator computes without noise from the
 *                true camera and bundle (the manifest's draw) with the told
 *                intrinsics, against the rig's: calibration mismatch, the sum
 *                of MOUNT (true against nominal mounts) and INTRINSICS (the
 *                noise-free pose against the true pose);
 *   NOISE        the measured pose against the noise-free one: camera noise,
 *                blur, detection and PnP (the rig's pose when no draw);
 *   LATENCY      space truth at publication (stamp + latency_s) against at
 *                the stamp: what the delay costs a user of the newest
 *                measurement who ignores its stamp;
 *   TOTAL        the measured pose against space truth: RIG + CALIB + NOISE
 *                (positions add exactly). */
enum {
    REPORT_SRC_RIG,
    REPORT_SRC_CALIB,
    REPORT_SRC_MOUNT,
    REPORT_SRC_INTRINSICS,
    REPORT_SRC_NOISE,
    REPORT_SRC_LATENCY,
    REPORT_SRC_TOTAL,
    REPORT_SRC_N
};
/* "rig_equivalence", "calibration", ..., "total". */
const char *report_budget_name(int source);

typedef struct report_budget {
    long n;             /* frames */
    double pos_rms_mm;  /* RMS of |dp| */
    double pos_max_mm;  /* largest |dp| */
    double pos_bias_mm; /* |mean dp|: the share that does not average out */
    double ang_rms_deg, ang_max_deg;
} report_budget_t;
/* Source's statistics over the run's OK frames (n = 0 and NaN without). */
void report_budget(const report_t *r, int source, report_budget_t *out);

/* ---- hil-report -------------------------------------------------------------- */

/* Exit status (docs/OPERATIONS.md). */
enum { REPORT_EXIT_OK = 0, REPORT_EXIT_RUNTIME = 1, REPORT_EXIT_USAGE = 2, REPORT_EXIT_DAMAGED = 3 };

/* --video (report/video.c): an MP4 of the run, OUT_DIR/video.mp4, with the
 * views' cameras in OUT_DIR/video_views.ini. */
typedef struct report_video_args {
    gboolean enabled;
    int width, height; /* px, even, width >= height */
    double fps;        /* frames per second of simulated time (the video plays at the run's time) */
} report_video_args_t;
#define REPORT_VIDEO_DEFAULTS                                                                                          \
    {                                                                                                                  \
        FALSE, 1280, 720, 25.0                                                                                         \
    }
/* --video, --video-width, --video-height, --video-fps into ctx's main
 * group, stored in v (which must outlive the parse). */
void report_video_add_options(GOptionContext *ctx, report_video_args_t *v);
/* 0 if the --video-* values are in range; else -1 after one line on stderr
 * (hil-report checks them before it reads the log, report_video_write again). */
int report_video_check_args(const report_video_args_t *v);

/* hil-report's command line (report/main_report.c has its help). */
typedef struct report_args {
    const char *input;             /* RUN_DIR_OR_LOG */
    const char *out_dir;           /* NULL: RUN_DIR/report for a run directory, no files for a log */
    const char *scenario, *frames; /* NULL: the run directory's copies */
    int json, brief, no_figures;
    const char *at;                   /* --at T1,T2,... (s), or NULL */
    char **csv_channels;              /* the --csv values (each comma-separated), NULL-terminated, or NULL */
    const report_video_args_t *video; /* NULL: no video */
} report_args_t;

/* The report of a run directory or log: the summary (text, brief or JSON)
 * on stdout and, with an output directory, summary.txt, summary.json, the
 * figures and the --csv exports. Messages on stderr; returns the exit status
 * (REPORT_EXIT_*). */
int report_run(const report_args_t *args);

#ifdef __cplusplus
}
#endif
