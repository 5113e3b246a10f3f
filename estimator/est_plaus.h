/* Plausibility of a camera pose against the set's own state (issue 20
 * items 4 and 1 of its leftovers; docs/CONTROLLER.md "Pose plausibility"),
 * one copy for every receiver of CAMERA_POSE: hil-controller
 * (controller/ctl_plaus.c, live) and hil-estimate (estimator/est_tool.c,
 * live and over a log), so that an offline estimate over a log with forged
 * or damaged poses takes exactly the poses the controller took.
 *
 *  - tag ids outside the bundle (EST_PLAUS_TAG_ID);
 *  - a non-finite (EST_PLAUS_NONFINITE) or negative (EST_PLAUS_RANGE)
 *    covariance or exposure;
 *  - a covariance below what the camera can physically publish at that
 *    pose (EST_PLAUS_COV_FLOOR; camera/pose_floor.h), when the camera's
 *    intrinsics and bundle are given;
 *  - a jump from the last accepted pose beyond the bound of
 *    est_plaus_bound() (EST_PLAUS_JUMP): the camera's speed bounds of
 *    est_plaus_rates() at both poses' configurations, the target's drift,
 *    k_sigma of both covariances and half of both exposures.
 * Only accepted poses become the reference (est_plaus_commit()), so the
 * bound grows with the time since the last one. No LCM, no estimator
 * state. */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "camera/camera.h"
#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

#define EST_PLAUS_MAX_IDS 32
/* k of the measurement term: with Gaussian errors a 5-sigma excursion of
 * one frame's difference has probability below 6e-7 (3 x 10^-4 over a
 * 500-frame run, summed over the 6 components). */
#define EST_PLAUS_K_SIGMA 5.0
/* The covariance floor's margin: a pose's covariance is refused when the
 * smallest eigenvalue of cov A (camera_pose_cov_ratio()) is below this.
 * The camera's own covariance has it at 1 or more at the same pose and the
 * same intrinsics; the margin covers a receiver whose intrinsics are the
 * camera's to a factor sqrt(2) in focal length (the calibration's error is
 * below 1 %, config/camera/calib_error.ini) and the finite differences. A
 * forger's tiny covariance (1e-12) is 10^6 and more below. */
#define EST_PLAUS_COV_FLOOR_TOL 0.5

typedef enum est_plaus_result {
    EST_PLAUS_OK = 0,
    EST_PLAUS_NONFINITE = 1, /* covariance or exposure not finite */
    EST_PLAUS_RANGE = 2,     /* negative covariance trace or exposure */
    EST_PLAUS_TAG_ID = 3,    /* a tag id outside the bundle */
    EST_PLAUS_JUMP = 4,      /* farther from the last accepted pose than motion and drift allow */
    EST_PLAUS_COV_FLOOR = 5, /* a covariance smaller than the camera can have at that pose */
} est_plaus_result_t;

typedef struct est_plaus_cfg {
    int enabled;
    int n_ids;
    int32_t ids[EST_PLAUS_MAX_IDS]; /* the bundle's tag ids (the camera's bundle file) */
    double v_target;                /* m/s, bound on the speed of the bundle M: |v_t| + |omega_t| |r_TM| */
    double w_target;                /* rad/s, bound on the target's angular rate */
    double k_sigma;                 /* measurement term: k_sigma sqrt(tr cov_1 + tr cov_2), per block */
    /* the covariance floor: on when cov_floor is 1 (the camera's intrinsics and bundle) */
    int cov_floor;
    camera_intrinsics_t K;
    camera_bundle_t bundle;
} est_plaus_cfg_t;

/* One camera pose as a receiver takes it. */
typedef struct est_plaus_pose {
    int64_t utime; /* us, mid-exposure */
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
    const double *cov; /* 6x6 row-major (phi_C rad, p_CM m), camera_pose_t.cov */
    double exposure_s;
} est_plaus_pose_t;

/* Why a pose was (or was not) a jump: distances and their bounds. */
typedef struct est_plaus_why {
    double dp, dp_max;     /* m */
    double dphi, dphi_max; /* rad */
    double t;              /* s, time between the poses with the exposures' halves */
    double cov_ratio;      /* camera_pose_cov_ratio() (0 when the floor is off) */
} est_plaus_why_t;

/* The reference: the last accepted pose. */
typedef struct est_plaus {
    est_plaus_cfg_t cfg;
    int have_ref;
    int64_t utime;
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
    double tr_p, tr_r; /* traces of its covariance's position and rotation blocks */
    double exposure_s;
    double v, w; /* est_plaus_rates() at its configuration */
} est_plaus_t;

/* Bounds on the camera's speed (m/s) and angular rate (rad/s) at joint
 * angles theta: sum over joints of theta_dot_max_i times the column norms of
 * the generalized Jacobian J* (hil_genjac.h, zero momentum) carried to the
 * camera at r_EC from E (|v_E,i| + |omega_E,i| r_EC), the largest over
 * carriers of 0.1 to 3 times the nominal mass (inertia scaled with it) and
 * a fixed base. 0 or -1. */
int est_plaus_rates(const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B, double r_EC, const double *theta,
                    double *v_max, double *w_max);
/* The motion bound over t seconds from a reference at distance p_ref (m)
 * with relative speed bound v (m/s) and rate bound w (rad/s): *dp (m) on
 * |p_CM(t) - p_CM(0)|, *dphi (rad) on the rotation angle. */
void est_plaus_bound(double v, double w, double p_ref, double t, double *dp, double *dphi);

void est_plaus_init(est_plaus_t *pl, const est_plaus_cfg_t *cfg);
/* 1 when every id is in the configured bundle (or plausibility is off). */
int est_plaus_tags_ok(const est_plaus_t *pl, int n_tags, const int32_t *ids);
/* The checks of a pose that passed the receiver's own (finite, in front,
 * in order): covariance, floor and jump. v, w: est_plaus_rates() at the
 * pose's configuration; have_vw 0 when no joint state is there (no jump
 * check then). *why may be NULL. */
est_plaus_result_t est_plaus_check(const est_plaus_t *pl, const est_plaus_pose_t *in, int have_vw, double v, double w,
                                   est_plaus_why_t *why);
/* Make an accepted pose the reference (v, w at its configuration; have_vw
 * 0: no reference, the next pose is taken as it comes). */
void est_plaus_commit(est_plaus_t *pl, const est_plaus_pose_t *in, int have_vw, double v, double w);
const char *est_plaus_name(est_plaus_result_t r);

/* The configuration every receiver of a set builds the same way: on, the
 * bundle's ids and the covariance floor from the camera's own files
 * (camera_pose_floor_load(): camera_path's [camera], bundle_path),
 * k_sigma EST_PLAUS_K_SIGMA, and the target's drift from the scenario's
 * [target] (v_t the receiver's, the larger of it and the scenario's v_I
 * taken; the bundle M on the target: |r_TM| <= |p_TG| + |p_GM|). 0, or -1
 * with *err one line. */
int est_plaus_cfg_load(const char *camera_path, const char *bundle_path, est_plaus_cfg_t *cfg, GError **err);
void est_plaus_cfg_drift(est_plaus_cfg_t *cfg, hil_vec3_t v_t, hil_vec3_t v_t_scn, hil_vec3_t omega_t_I,
                         hil_vec3_t p_TG, hil_vec3_t p_GM);

#ifdef __cplusplus
}
#endif
