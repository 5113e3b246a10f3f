/* The camera chain's measured noise (issue 17 item 5): every CAMERA_POSE of
 * status OK against the truth of PLANT_TRUTH at its mid-exposure time, and
 * the error's statistics per axis: bias, standard deviation, lag-1
 * autocorrelation at the camera period and a first-order Gauss-Markov fit,
 * then the pooled isotropic model the estimator takes ([estimator]
 * sigma_camera, tau_camera of config/estimator.ini).
 *
 * The error is measured minus true, of the bundle's position p_CM in the
 * camera C (x, y lateral, z depth) and of Delta P = R_IE p_EG (Eq. 28) in
 * I, both with the TRUE end-effector pose: only the chain (rig
 * reproduction, rendering, detection, pose) is in it, no joint or gyro
 * noise.
 *
 * Pure: fed decoded messages (tools/chainnoise_tool.c reads the logs); no
 * LCM, no clock, no globals.
 */
#pragma once

#include <glib.h>

#include "common/hil_math.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_plant_truth_t.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The mounting of the run: scenario [target] p_TG, q_TG and
 * config/frames.ini [hand_eye], [mockup]. */
typedef struct chainnoise_frames {
    hil_xform_t T_TG; /* capture frame G in the target body T */
    hil_xform_t T_EC; /* camera C in the end-effector E */
    hil_xform_t T_GM; /* tag bundle M in G */
} chainnoise_frames_t;

/* One camera measurement against truth. */
typedef struct chainnoise_pair {
    double t_s;     /* s, mid-exposure, since the run's first PLANT_TRUTH */
    double e_C[3];  /* m, measured - true p_CM, in C */
    double e_I[3];  /* m, measured - true Delta P, in I */
    double dP_I[3]; /* m, the true Delta P (G relative to E, in I) */
} chainnoise_pair_t;

/* What became of a run's camera measurements. */
typedef struct chainnoise_counts {
    long cam_ok;     /* CAMERA_POSE with status OK */
    long cam_not_ok; /* other statuses: no pose */
    long no_truth;   /* OK, but no two PLANT_TRUTH within 50 ms around the stamp, a pose not finite, or a stamp
                      * repeated */
    long outside;    /* paired, but outside [from, to] */
    long pairs;      /* kept */
} chainnoise_counts_t;

/* Pairs one run's CAMERA_POSE with its PLANT_TRUTH. The caller must call
 * chainnoise_run_destroy(). */
typedef struct chainnoise_run chainnoise_run_t;
chainnoise_run_t *chainnoise_run_create(const chainnoise_frames_t *frames);
void chainnoise_run_destroy(chainnoise_run_t *r);

/* Messages in any order: truth is kept in time order (a sample not after
 * the last is dropped), camera measurements are sorted when paired. */
void chainnoise_run_add_truth(chainnoise_run_t *r, const hil_plant_truth_t *m);
void chainnoise_run_add_camera(chainnoise_run_t *r, const hil_camera_pose_t *m);

/* The run's pairs with from_s <= t_s <= to_s in time order, E and the
 * target body taken between the two PLANT_TRUTH samples around the stamp
 * (positions linearly, rotations along the great arc, as hil-report's
 * camera error; unlike it no sample is held across a gap) and G composed
 * after. A new array of chainnoise_pair_t: the caller must call
 * g_array_unref(). counts may be NULL. */
GArray *chainnoise_run_pairs(chainnoise_run_t *r, double from_s, double to_s, chainnoise_counts_t *counts);

/* ---- statistics ------------------------------------------------------------- */

/* Per axis, over every run's samples (the mean pooled, the lag-1 products
 * within each run only, between frames one camera period apart). */
typedef struct chainnoise_axis {
    long n;          /* samples */
    long n_lag;      /* lag-1 pairs */
    double bias;     /* m, mean */
    double std;      /* m, about the mean */
    double rho;      /* lag-1 autocovariance / variance */
    double tau_s;    /* -dt / ln rho: 0 for rho <= 0, inf for rho >= 1 */
    double n_eff;    /* n (1 - rho) / (1 + rho): what the mean is worth in independent samples */
    double se_bias;  /* std / sqrt(n_eff) */
    double se_std;   /* std sqrt((1 + rho^2) / (2 n (1 - rho^2))), AR(1) */
    double se_rho;   /* sqrt((1 - rho^2) / n_lag), Bartlett, AR(1) */
    double se_tau;   /* dt se_rho / (rho ln^2 rho), first order */
    double tau_lo_s; /* tau at rho -/+ 1.96 se_rho (inf when that reaches 1) */
    double tau_hi_s;
    double white_rho; /* lag-1 autocorrelation of the AR(1) residual e_k - rho e_(k-1): near 0 if it fits */
    long n_white;     /* residual pairs behind white_rho (|white_rho| < 1.96 / sqrt(n_white) for white) */
} chainnoise_axis_t;

#define CHAINNOISE_NAXES 6 /* C x, y, z, then I x, y, z */

typedef struct chainnoise_stats {
    int n_runs;
    long n;      /* samples, all runs */
    double dt_s; /* median camera period (consecutive samples within a run) */
    chainnoise_axis_t axis[CHAINNOISE_NAXES];
    /* The pooled isotropic model in I: std = sigma = sqrt(mean of the
     * three variances), rho = mean lag-1 autocovariance / mean variance,
     * tau from it; bias, n and the standard errors as for three
     * independent axes. */
    chainnoise_axis_t iso;
} chainnoise_stats_t;

/* Statistics of n_runs arrays of chainnoise_pair_t (each in time order).
 * 0, or -1 when there are fewer than 3 samples or no lag-1 pair. */
int chainnoise_stats(GArray *const *runs, int n_runs, chainnoise_stats_t *out);

/* tau_s (s) of a lag-1 autocorrelation rho at period dt_s: -dt / ln rho;
 * 0 for rho <= 0 (white), inf for rho >= 1. */
double chainnoise_tau(double rho, double dt_s);

/* ---- the estimator's config ------------------------------------------------------ */

/* A value as the snippet and --apply write it ("%.3g", C locale) into buf. */
const char *chainnoise_format(char buf[G_ASCII_DTOSTR_BUF_SIZE], double v);

/* text (an estimator config) with the value of [estimator] sigma_camera
 * and tau_camera set to sigma_m and tau_s, every other byte kept; if
 * tau_camera is absent it is inserted after sigma_camera with a one-line
 * comment (*inserted = 1). NULL with *err when text has no [estimator]
 * group or sigma_camera in it, or one of the keys twice. The caller must
 * g_free() the result. */
char *chainnoise_apply_ini(const char *text, double sigma_m, double tau_s, int *inserted, GError **err);

#ifdef __cplusplus
}
#endif
