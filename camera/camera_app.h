/* The hil-camera process around the camera core (camera/camera.h,
 * docs/CAMERA.md), run by camera/main_camera.c through the skeleton
 * (common/hil_proc.h).
 *
 * RIG_STATE in (C and M in the lab L; never PLANT_TRUTH), CAMERA_POSE and
 * a decimated CAMERA_IMAGE out. Frame k is exposed until t_e = k / rate
 * (mid-exposure t_m = t_e - exposure/2, the stamp of its outputs); its
 * input is taken at t_e + input_delay, and it is published at
 * t_e + latency. Between the two a worker thread renders, noises, detects
 * and poses the frame, while the process acknowledges the clock and the
 * rest of the set runs on: the camera's latency is the lookahead of a
 * conservative parallel simulation (docs/CAMERA.md, "Latency"). */
#pragma once

#include <stdint.h>
#include <stdio.h>

#include "camera/calerr.h"
#include "camera/camera.h"
#include "camera/source.h"
#include "common/hil_proc.h"
#include "common/hil_scenario.h"
#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the rig samples: a ring by stamp, and the rig at a time (pure) ---- */

#define CAMERA_RING_N 256 /* > 1 s of RIG_STATE at 250 Hz */

typedef struct camera_rig_sample {
    int64_t utime; /* us, the sample's own stamp (its RSI cycle) */
    hil_vec3_t p_LC, p_LM;
    hil_quat_t q_LC, q_LM;
    int8_t state; /* rig_state_t.STATE_* */
} camera_rig_sample_t;

typedef struct camera_ring {
    camera_rig_sample_t s[CAMERA_RING_N];
    int n, head; /* head: the next slot */
} camera_ring_t;

/* Append s; stamps must increase: 0, or -1 (s not newer than the last;
 * nothing stored). The oldest is overwritten when full. */
int camera_ring_push(camera_ring_t *r, const camera_rig_sample_t *s);

typedef struct camera_rig_view {
    int64_t t0, t1; /* us, stamps of the samples used (t1 == t0: one sample, held or exact) */
    hil_xform_t T_LC, T_LM;
    int tracking; /* every sample used was TRACKING */
} camera_rig_view_t;

/* The rig at time t. With s0 the latest sample at or before t and s1 the
 * next one: exactly s0 when t == s0's stamp; interpolated when s1 is in the
 * ring and s1 - s0 <= max_gap (positions linearly, rotations along the
 * great arc, each of C and M); else s0 held. Returns 0 with *out, or -1
 * when no sample is at or before t. */
int camera_ring_at(const camera_ring_t *r, int64_t t, int64_t max_gap, camera_rig_view_t *out);

/* ---- the process ------------------------------------------------------- */

typedef struct camera_worker camera_worker_t;

/* A frame from its input step to its publication. */
typedef struct camera_frame {
    int active;
    int64_t t_e, t_mid, t_pub; /* us: exposure end, mid-exposure (the stamp), publication */
    int rendered;              /* 0: STALE_INPUT (or a blackout's NO_DETECTION), no job for the worker */
    int blackout;              /* 1: in the scenario's [blackout]: NO_DETECTION */
    const char *state_detail;  /* heartbeat text for a STALE_INPUT frame */
    double exposure_s;         /* s, this frame's exposure (auto_exposure changes it) */
} camera_frame_t;

typedef struct camera_app {
    /* the command line; strings NULL until given (the skeleton frees them) */
    gchar *cfg_path;      /* --config, NULL: config/camera/camera.ini */
    gchar *bundle_path;   /* --bundle, NULL: config/camera/bundle.ini */
    gchar *save_dir;      /* --save-frames DIR (with DIR/index.csv: the files source replays it) */
    gchar *scenario_path; /* --scenario: its [blackout], NULL: none */
    gchar *calerr_path;   /* --calib-error FILE ([calibration_error]), NULL: none */
    gchar *told_path;     /* --told-camera FILE: [camera] the pose estimator is told, NULL: --config's */

    /* config */
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t det_cfg;
    camera_pose_cfg_t pose_cfg;
    camera_bundle_t bundle;
    camera_source_cfg_t source;  /* [source]: where the frames come from (camera/source.h; default render) */
    camera_calerr_t calerr;      /* the run's draw: K_true renders, K measures (camera/calerr.h) */
    hil_scn_blackout_t blackout; /* the scenario's [blackout] (none without --scenario) */
    double rate_hz, rig_timeout, latency, input_delay; /* Hz, s, s, s */
    long image_every, image_scale;
    int whole_frames; /* $HIL_CAMERA_WHOLE_FRAMES=1: every frame rendered and noised whole (bench's before) */
    int64_t period_us, latency_us, input_delay_us, rig_timeout_us;

    /* live */
    hil_proc_t *proc;
    FILE *save_index; /* --save-frames' DIR/index.csv (camera/source.h), written by the worker */
    camera_ring_t ring;
    camera_worker_t *worker;
    camera_frame_t frame; /* in flight: taken, not published yet */
    int started;
    int64_t t_start; /* us, the first step: the blackout's time origin (the set's start in lockstep) */
    int64_t next_te; /* us, exposure end of the next frame to take */
    int64_t seq, frame_seq, img_seq;
    int64_t last_ok; /* mid-exposure of the last OK pose, INT64_MIN: none */
    hil_xform_t last_T;
    double exposure_s; /* s, the next frame's exposure ([sensor] exposure, then the auto-exposure's) */

    /* counters, printed at the end (camera_app_finish) */
    int64_t n_frames, n_stale, n_held, n_interp, n_skipped, n_overrun, n_waited;
    int64_t n_no_frame;   /* a source other than render had no frame (end of files, device timeout): STALE_INPUT */
    double wait_ms;       /* lockstep: wall ms the process waited for the worker at publication */
    double max_late_ms;   /* real time: largest publication after t_pub */
    double worker_cpu_ms; /* CPU of the frames joined (the worker's and llvmpipe's threads) */
    /* the sensor's effects (camera_app_print_effects) */
    int64_t n_renders, max_renders, max_bands;
    double max_motion_px, max_readout_px; /* the bundle's image motion over an exposure, over a readout */
    double exposure_lo_s, exposure_hi_s;  /* s, the range of the frames' exposures (0: none yet) */
} camera_app_t;

/* [output] of a camera config: rate, rig_timeout, latency, input_delay,
 * image_every, image_scale (into a). 0, or -1 with *err (FILE:LINE). */
int camera_app_output_load(hil_config_t *cfg, camera_app_t *a, GError **err);
/* The camera config file at path, as hil-camera reads it: every group
 * (camera_config_load(), [output]) into a, and a key or group nobody reads
 * refused (hil_config_finish()). 0, or -1 with *err one line FILE:LINE
 * (hil-camera --config, hil-tagpose --camera). */
int camera_app_config_read(const char *path, camera_app_t *a, GError **err);

/* --calib-error: its [calibration_error] read, a->calerr drawn from the
 * process's --seed (off without the option, or with enabled = false: the
 * config's intrinsics render, no mount error); --told-camera: the [camera]
 * the pose estimator is told instead of the config's (a calibration's
 * result: the truth stays the config's plus the draw), into a->K. Printed
 * for the manifest (camera_calerr_print_manifest(), on stdout) when either
 * is given. After the camera config; 0, or -1 with *err. camera/calerr_app.c. */
int camera_app_calerr_setup(camera_app_t *a, GError **err);

/* The sensor's effects in the process (camera/camera_effects.c): the frame
 * fits its period (exposure_max, plus the readout of a rolling shutter,
 * below 1/rate: 0, or -1 with *err); the frame's bands from the ring
 * (camera_frame_plan on the rig's poses, f->t_mid already checked), counted;
 * the counters at exit (camera_exposure ...). */
int camera_app_frame_check(hil_config_t *cfg, const camera_app_t *a, GError **err);
void camera_app_plan(camera_app_t *a, const camera_frame_t *f, camera_band_t *band, int *n_band);
void camera_app_print_effects(const camera_app_t *a);

/* hil_proc_def_t callbacks and the handler; app is a camera_app_t. */
int camera_app_configure(hil_proc_t *p, void *app, GError **err);
int camera_app_connect(hil_proc_t *p, void *app, GError **err);
hil_reject_t camera_app_on_rig(const void *msg, int64_t recv_utime, void *app);
int64_t camera_app_step(hil_proc_t *p, void *app, int64_t now);
int camera_app_finish(hil_proc_t *p, void *app, int status);
void camera_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
