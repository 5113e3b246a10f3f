/* The online mass-property estimator of Li, Wang, Liu (Sensors 2016, 16,
 * 1383), Section 3.4 and Appendix A, and two methods beside it that do not
 * need its linearisation or its differentiated camera positions.
 *
 * What is estimated: gamma = -1/M (Eq. 7), hence m0 (Eq. 59), and b0, the
 * carrier centroid to joint 1. b0 is fixed in the carrier, so it is
 * estimated in B (b0_B) and rotated into I with the attitude solution
 * (b0_I = R_IB b0_B) wherever the model needs it.
 *
 * Methods (est_config_t.method):
 *  - EST_METHOD_PAPER: the paper, faithfully. The error of Eq. 39 linearised
 *    about the temporary estimates (gamma_tem, b0_tem) (Eq. 40-49), the
 *    windowed least squares A X = B over [t - dt, t] (Eq. 50-57), and the
 *    temporary estimates replaced by each accepted result, starting from
 *    the nominal values (Eq. 58). v_e from the camera by Eq. 30.
 *  - EST_METHOD_RLS: Eq. 27 is linear in (gamma, c) with
 *    c = (1 + gamma M_m) b0, so recursive least squares with exponential
 *    forgetting solves it exactly, without linearisation (kept in
 *    information form: no prior, no drift of a covariance recursion).
 *    Each row is Eq. 27 integrated between two camera samples 4 s apart
 *    (the mean velocity over the baseline on both sides), so rate steps
 *    between samples leave no difference error.
 *  - EST_METHOD_INTEGRAL: Eq. 27 integrated over time, i.e. the
 *    position-level identity of a fixed system centroid (Eq. 5, 8):
 *    P_e - L_1e = r_g + gamma L_hat_1e + R_IB c_B. With P_e = P_G - Delta P
 *    and P_G = P_G0 + v_t t the unknown constant r_g - P_G0 joins the
 *    parameters; camera positions are used as measured, never
 *    differentiated.
 *
 * Every estimate carries its uncertainty, that of the solve it came from,
 * under the configured noise model (camera white or first-order
 * Gauss-Markov, gyro, joint rates): for INTEGRAL its generalised least
 * squares covariance (the rows pre-whitened for the camera's correlation),
 * which is also the Cramer-Rao bound of its data; for RLS its own sandwich
 * A^-1 Cov(B) A^-1 (its rows share camera samples); for PAPER the sandwich
 * of its bias-corrected solve (the noise of the measured joint rates and
 * gyro in its regressors, the five-point derivative's correlated camera
 * noise). Beside it the Cramer-Rao bound of the same data (crb_*); the condition
 * number of its normal matrix; the perturbation bound of Appendix A
 * (Eq. A8-A10) from the configured camera and gyro noise; and the carrier
 * rotation over the data (the excitation that makes b0 visible).
 *
 * Pure: no LCM, no clock, no globals. Vectors are in I unless the name says
 * otherwise. Units SI. Functions return 0 or a negative EST_E*.
 */
#pragma once

#include <glib.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

#define EST_EINVAL (-1) /* bad argument or configuration */
#define EST_ENOMEM (-2)

typedef enum est_method {
    EST_METHOD_PAPER = 0,    /* Eq. 40-58, windowed, linearised (mass_estimate_t.METHOD_PAPER) */
    EST_METHOD_RLS = 1,      /* exact RLS with forgetting on (gamma, c) (METHOD_RLS) */
    EST_METHOD_INTEGRAL = 2, /* position-level, no differentiation (METHOD_INTEGRAL) */
} est_method_t;
#define EST_NMETHODS 3

/* est_estimate_t.status; the values are those of mass_estimate_t.STATUS_*. */
typedef enum est_status {
    EST_STATUS_NOMINAL = 0,         /* no accepted solve yet: the nominal values (Eq. 58) */
    EST_STATUS_UPDATED = 1,         /* a new estimate from this sample's solve */
    EST_STATUS_ILL_CONDITIONED = 2, /* cond(A) above cond_max (or too few samples): refused, estimate kept */
    EST_STATUS_SKIPPED = 3,         /* the sample failed validation (skip_reason): not used */
    EST_STATUS_HELD = 4,            /* sample accepted, no solve due yet (update_period_s): estimate kept */
    EST_STATUS_IMPLAUSIBLE = 5,     /* the solve is physically impossible (m0 <= 0, b0 outside the carrier's
                                     * envelope, non-finite): refused, estimate kept */
} est_status_t;

/* Why a sample was skipped (est_estimate_t.skip_reason; counted per reason). */
typedef enum est_skip {
    EST_SKIP_NONE = 0,
    EST_SKIP_INVALID,   /* the caller flagged it (sample.valid == 0) */
    EST_SKIP_NONFINITE, /* NaN or Inf somewhere */
    EST_SKIP_QUAT,      /* q_IB not a unit quaternion (|1 - |q|| > 1e-6) */
    EST_SKIP_TIME,      /* t not after the previous accepted sample */
    EST_SKIP_RANGE,     /* |Delta P| > dP_max, |omega0| > omega0_max or |theta_dot_i| > 2 x rate limit */
    EST_SKIP_OUTLIER,   /* RLS, INTEGRAL (whole history): its row disagrees with the accepted estimate beyond
                         * chi-square(3) at 1e-6, counting the estimate's own uncertainty (a wild measurement
                         * would otherwise stay in the sums for ever); for RLS the rows holding it */
    EST_SKIP_COUNT
} est_skip_t;

typedef struct est_config {
    est_method_t method;
    double window_s;           /* s, Delta t of Eq. 50 (PAPER, INTEGRAL); INTEGRAL: 0 = whole history */
    double update_period_s;    /* s, a solve at most this often (0: every sample) */
    int gn_iterations;         /* PAPER: relinearisations per solve (1 = the paper: one step from gamma_tem, b0_tem) */
    double forgetting;         /* RLS: per-sample forgetting factor lambda in (0, 1]; 1 = none */
    double cond_max;           /* refuse a solve when cond(A) of the equilibrated normal matrix exceeds this */
    int min_samples;           /* refuse before this many samples are in the data */
    double sigma_camera_m;     /* m, 1 sigma per axis of the camera position Delta P (stationary) */
    double tau_camera_s;       /* s, first-order Gauss-Markov correlation time of that error; 0: white */
    double sigma_attitude_rad; /* rad, 1 sigma per axis of the attitude solution q_IB's error (white); 0: exact */
    double sigma_gyro_rad_s;   /* rad/s, 1 sigma per axis of the measured carrier rate omega0 */
    double sigma_joint_rate_rad_s; /* rad/s, 1 sigma of each measured joint rate (PAPER's regressors) */
    double bound_k_sigma;          /* multiple of the noise used for epsilon_A, epsilon_B in Eq. A8-A9 */
    hil_vec3_t v_t_I;              /* m/s, target centroid velocity v_t in I (Eq. 30, 33; the paper: known) */
    int estimate_v_t;              /* INTEGRAL: v_t among the unknowns (3 more: v_t_I above is its starting value) */
    double dP_max;                 /* m, a sample with |Delta P| above this is skipped */
    double omega0_max;             /* rad/s, a sample with |omega0| above this is skipped */
    double gap_max_s;              /* s, PAPER/RLS: no velocity is differentiated across a longer gap */
} est_config_t;

/* One estimator input, formed at a camera time (est_sample_from_measurements()). */
typedef struct est_sample {
    double t;                 /* s, time of the camera measurement (mid-exposure) */
    double theta[HIL_NJ];     /* rad, measured joint angles at t */
    double theta_dot[HIL_NJ]; /* rad/s, measured joint rates at t */
    hil_quat_t q_IB;          /* carrier attitude solution (gyro), B to I */
    hil_vec3_t omega0_I;      /* rad/s, measured carrier rate omega0 bar (Eq. 34), in I = R_IB omega_B */
    hil_vec3_t dP_I;          /* m, Delta P: G relative to E, in I (Eq. 28) */
    int has_v_e;              /* 1: v_e_I below is used as given (PAPER, RLS); 0: Eq. 30 inside */
    hil_vec3_t v_e_I;         /* m/s, end-effector velocity, when has_v_e */
    int valid;                /* 0: the caller knows it is bad (skipped, EST_SKIP_INVALID) */
} est_sample_t;

typedef struct est_estimate {
    double t;               /* s, time of the sample that produced it (end of the window) */
    int method;             /* est_method_t */
    int status;             /* est_status_t of this call */
    int skip_reason;        /* est_skip_t when status == EST_STATUS_SKIPPED */
    int ever_updated;       /* 1 once a solve has been accepted (the values below are not nominal) */
    double gamma;           /* 1/kg, -1/M (Eq. 7) */
    double m0;              /* kg, -1/gamma - M_m (Eq. 59) */
    hil_vec3_t b0_B;        /* m, carrier centroid to joint 1, in B */
    double sigma_gamma;     /* 1/kg, 1 sigma of the accepted estimate above, from the solve it came from
                         * (each method's own covariance, see above); < 0: no accepted solve yet */
    double sigma_m0;        /* kg */
    double sigma_b0_B[3];   /* m, per axis of B */
    double crb_m0;          /* kg, Cramer-Rao bound of m0 from the same data and noise model (< 0: none) */
    double crb_b0_B[3];     /* m, the same per axis of b0_B */
    int n_refused;          /* solves refused (ill-conditioned or implausible) since creation or reset */
    hil_vec3_t v_t_I;       /* m/s, the target velocity the estimate assumes: configured, or estimated (estimate_v_t) */
    double sigma_v_t_I[3];  /* m/s, its 1 sigma per axis when estimated, else < 0 */
    double cond_A;          /* condition number of the equilibrated normal matrix (unit-free) */
    double cond_A_raw;      /* condition number of A as in Eq. 55 (mixed units) */
    double bound_rel;       /* Eq. A9: bound on ||delta X|| / ||X|| (equilibrated X, see estimator.c) */
    double bound_m0;        /* kg, Eq. A8 carried to |m0 error| */
    double bound_b0;        /* m, Eq. A8 carried to |b0 error| (vector norm) */
    double residual;        /* m/s (PAPER, RLS) or m (INTEGRAL): RMS residual per axis of the solve */
    int n_samples;          /* samples in the data of the solve */
    double window_s;        /* s, time spanned by those samples */
    double carrier_rot_rad; /* rad, largest carrier rotation of the data relative to its first sample */
} est_estimate_t;

typedef struct est est_t;

/* The values of config/estimator.ini's defaults (documented there). */
void est_config_default(est_config_t *cfg);

/* Read the settings of `method` from an open config/estimator.ini: the
 * common keys of [estimator] (sigma_camera, tau_camera, sigma_gyro,
 * sigma_joint_rate, bound_k_sigma, v_t, dP_max, omega0_max, gap_max_s; method is checked
 * too) and the method's own group: [paper] window_s, gn_iterations; [rls]
 * forgetting; [integral] window_s, estimate_v_t; each with update_period_s, cond_max,
 * min_samples. Every key is required. -1 with *err set to one line
 * FILE:LINE: [group] key: ... */
int est_config_load(hil_config_t *cfg, est_method_t method, est_config_t *out, GError **err);

/* [estimator] method: the method whose estimate the controller uses. */
int est_config_method_in_use(hil_config_t *cfg, est_method_t *method, GError **err);

/* A new estimator starting from the nominal values m0_nom, b0_nom_B
 * (Eq. 58). Only the arm of *robot (m[1..n], a, b[1..n], k) and the
 * carrier's envelope (size_B) are used: the carrier's mass and b0 in it are
 * ignored. A solve is refused only for a physical or numerical reason:
 * m0 <= 0, b0 outside the envelope (hil_robot_b0_in_envelope), non-finite,
 * too few samples or cond(A) above cond_max. The config and robot are copied.
 * NULL on a bad config (est_config_check()). Free with est_destroy(). */
est_t *est_create(const est_config_t *cfg, const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B);
void est_destroy(est_t *est);

/* 0 when *cfg is usable, else EST_EINVAL with a short reason in *why (may be NULL). */
int est_config_check(const est_config_t *cfg, const char **why);

/* Feed one sample, in time order. *out gets the estimate after it (always
 * filled, also when the sample is skipped or a solve refused). Returns 0,
 * or EST_EINVAL for NULL arguments. */
int est_update(est_t *est, const est_sample_t *sample, est_estimate_t *out);

/* The current estimate without a new sample. */
void est_current(const est_t *est, est_estimate_t *out);

/* Back to the nominal values, all data dropped, counters zeroed. */
void est_reset(est_t *est);

/* Samples skipped for reason r since creation or reset. */
unsigned long est_skip_count(const est_t *est, est_skip_t r);

/* b0 in I for the attitude q_IB: R_IB b0_B. */
hil_vec3_t est_b0_I(const est_estimate_t *e, hil_quat_t q_IB);

const char *est_method_name(int method); /* "paper", "rls", "integral" */

/* The 1-sigma uncertainty of m0 = -1/gamma - M_m on each side, from gamma
 * and its sigma (mass_estimate_t carries both): m0 is convex in gamma, so
 * its interval is asymmetric, wider above. Each side is a third of the
 * 3-sigma interval of gamma carried to m0: *above = (m0(gamma + 3 sigma) -
 * m0) / 3 (the published sigma_m0; INFINITY when that reaches gamma >= 0:
 * no upper bound on the mass), *below = (m0 - m0(gamma - 3 sigma)) / 3.
 * Both NaN when gamma >= 0 or sigma is not finite. */
void est_sigma_m0_sides(double gamma, double sigma_gamma, double *below, double *above);

/* The error of an m0 estimate against a known m0_true in its own sigmas,
 * measured in gamma, where the estimate is Gaussian: (gamma - gamma_true) /
 * sigma_gamma with gamma_true = -1 / (m0_true + M_m) (M_m = -1/gamma - m0,
 * from the estimate itself). Its sign is that of m0 - m0_true; |z| <= 3
 * exactly when m0_true is inside [m0 - 3 below, m0 + 3 above]; to first
 * order it is (m0 - m0_true) / sigma_m0. hil-report's and hil-campaign's
 * z of m0 (docs/ESTIMATOR.md). NaN without a gamma < 0 and a sigma > 0. */
double est_m0_z(double gamma, double sigma_gamma, double m0, double m0_true);
int est_method_from_name(const char *name); /* est_method_t, or -1 */
const char *est_status_name(int status);
const char *est_skip_name(int reason);

/* ---- forming a sample from the measurements (Eq. 28-30) --------------------- */

/* The known mounting transforms of config/frames.ini: [hand_eye] p_EC, q_EC
 * (camera C in end-effector E) and [mockup] p_GM, q_GM (tag bundle M in the
 * capture frame G). */
typedef struct est_frames {
    hil_xform_t T_EC;
    hil_xform_t T_GM;
} est_frames_t;

/* The frames file at path, read by hil_frames_load() (every process reads
 * it there). -1 with *err. */
int est_frames_load(const char *path, est_frames_t *out, GError **err);

/* The relative pose of the paper from a camera measurement (M in C):
 * T_EG = T_EC T_CM T_GM^-1, Delta P^e = p_EG, and in I (Eq. 28)
 * Delta P = R_IE p_EG, Delta Phi = the rotation vector (Eq. 29) of R_EG
 * expressed in I (R_IE log(R_EG)). R_IE from the robot's kinematics at the
 * measured joint angles and attitude q_IB. dPhi_I may be NULL. */
int est_relative_pose(const hil_robot_t *robot, const est_frames_t *frames, const double *theta, hil_quat_t q_IB,
                      hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_I, hil_vec3_t *dPhi_I);

/* One estimator sample at camera time t from the joint telemetry (theta,
 * theta_dot, ideally at or interpolated to t), the gyro (q_IB, omega_B: the
 * rate in B as gyro_t carries it) and the camera (p_CM, q_CM). The one copy
 * used live by hil-controller and offline by hil-estimate. has_v_e = 0
 * (v_e by Eq. 30 inside the estimator), valid = 1. EST_EINVAL for
 * non-finite input (the sample is then marked invalid). */
int est_sample_from_measurements(const hil_robot_t *robot, const est_frames_t *frames, double t, const double *theta,
                                 const double *theta_dot, hil_quat_t q_IB, hil_vec3_t omega_B, hil_vec3_t p_CM,
                                 hil_quat_t q_CM, est_sample_t *out);

/* Pairing the three streams into samples, one copy for hil-controller
 * (live) and hil-estimate (a log): each camera measurement waits until a
 * joint state and a gyro sample at or after its mid-exposure time t have
 * arrived, then theta, theta_dot, q_IB (normalised lerp) and omega_B are
 * interpolated to t between the two bracketing messages of each stream.
 * A sample therefore depends only on the messages around t, not on how the
 * streams interleave or when the caller asks, so live and offline runs
 * form the same samples. Messages of one stream must come in time order
 * (a message not after the last of its stream is ignored). A camera time
 * outside the kept history, a bracketing gap above stream_gap_max_s, or a
 * pending queue overflow gives a sample with valid = 0 (the estimator
 * skips and counts it). */
typedef struct est_asm est_asm_t;

/* [samples] stream_gap_max_s (s) of config/estimator.ini. -1 with *err. */
int est_asm_config_load(hil_config_t *cfg, double *stream_gap_max_s, GError **err);

/* The caller must call est_asm_destroy(). robot and frames are copied. */
est_asm_t *est_asm_create(const hil_robot_t *robot, const est_frames_t *frames, double stream_gap_max_s);
void est_asm_destroy(est_asm_t *a);

/* t in s (the messages' utime * 1e-6). */
void est_asm_joint(est_asm_t *a, double t, const double *theta, const double *theta_dot);
void est_asm_gyro(est_asm_t *a, double t, hil_quat_t q_IB, hil_vec3_t omega_B);
/* Only valid camera poses (camera_pose_t STATUS_OK); the caller drops the rest. */
void est_asm_camera(est_asm_t *a, double t, hil_vec3_t p_CM, hil_quat_t q_CM);

/* The next sample in camera-time order: 1 and *out filled, or 0 when none is ready. */
int est_asm_next(est_asm_t *a, est_sample_t *out);

/* ---- identification manoeuvre ------------------------------------------------ */

/* A joint-rate excitation that raises the information on m0 and b0: joint i
 * follows theta_dot_i = amp_frac_i * theta_dot_max_i * sat(sharpness * sin(2 pi (t - t_start) / period_i))
 * (sat clips to [-1, 1]: sharpness 1 is a sine, larger sweeps at the rate
 * limit most of the time) for t in [t_start, t_start + duration], zero
 * outside. The waveform is odd about each half period, so a whole number
 * of periods returns each joint to where it started; the sign of amp_frac
 * picks the first direction (away from a near joint limit). */
typedef struct est_excite {
    int enabled;
    double t_start_s;        /* s */
    double duration_s;       /* s */
    double amp_frac[HIL_NJ]; /* signed fraction of each joint's rate limit, in [-1, 1] */
    double period_s[HIL_NJ]; /* s, > 0 */
    double sharpness;        /* >= 1 */
} est_excite_t;

/* Read group `group` (e.g. "excitation"): enabled, t_start, duration,
 * amp_frac (6), period (6), sharpness. -1 with *err. */
int est_excite_load(hil_config_t *cfg, const char *group, est_excite_t *out, GError **err);

/* ---- the estimator's config file --------------------------------------------------- */

/* Everything of config/estimator.ini. */
typedef struct est_file {
    est_method_t in_use;            /* [estimator] method */
    est_config_t cfg[EST_NMETHODS]; /* each method's settings (v_t_I: the caller's, see est_config_load()) */
    int has_excitation;             /* 1: the file has [excitation] (optional: the manoeuvre's) */
    est_excite_t excitation;        /* [excitation], when has_excitation */
    double stream_gap_max_s;        /* s, [samples] stream_gap_max_s */
} est_file_t;

/* The one loader of the estimator's config file, for hil-controller,
 * hil-estimate and hil-identdesign: [estimator] method, every method's
 * group (est_config_load()), [excitation] when present, [samples], and no
 * other key or group. 0, or -1 with *err set to one line
 * "FILE:LINE: [group] key: ...". */
int est_file_load(const char *path, est_file_t *out, GError **err);

/* The excitation rates at time t into theta_dot[robot->n] (zeros when off
 * or outside its interval). Returns 1 while active, 0 otherwise. */
int est_excite_rates(const est_excite_t *ex, const hil_robot_t *robot, double t, double *theta_dot);

#ifdef __cplusplus
}
#endif
