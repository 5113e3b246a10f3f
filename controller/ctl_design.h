/* The identification manoeuvre designed for information (beyond the paper:
 * the manoeuvre itself is not in it; docs/CONTROLLER.md, "Designing the
 * manoeuvre for the carrier at hand").
 *
 * A candidate [manoeuvre] is judged by running the controller's own
 * pre-run check on it (ctl_check_run(): the controller on the model, ideal
 * measurements) and feeding the run's camera samples, noise-free, to an
 * estimator of the position-level method (estimator/estimator.h,
 * EST_METHOD_INTEGRAL), whose Cramer-Rao bound of those samples (crb_m0,
 * crb_b0_B: the regressor [L_hat_1e, R_IB, I] with the configured camera
 * noise) is the bound the real run can reach with that motion. The
 * objective is the worst of the four bounds scaled by the precision wanted
 * (sigma m0 / (want_m0_rel m0), sigma b0_i / want_b0): at most 1 meets it.
 * The controller only knows the nominal mass properties, so the model is
 * moved with the nominal carrier and, for robustness, with carriers whose
 * mass is a factor off it and whose centroid is offset from it (the
 * controller keeping the nominal ones); the
 * score is the worst over those cases and every case must pass the check
 * (capture, joint margin, singularity, camera view) and, when a rig is
 * given, the rig model: the rig core (rig/rig.h: mapping, IK of both
 * robots, supervisor, servo) fed the run's end-effector and target at
 * 100 Hz through the joint servo's slew, with no supervisor fault and the
 * margins of the spec; the same estimator on what the camera would see of
 * the rig's actual robots (its servo lag) gives the bias the rig's
 * equivalence error puts on the estimate: with the rig model the score is
 * also the bias in bounds (scaled so that rig_bias_z_max scores 1), since
 * the bound is worth nothing when the estimate misses the truth by more.
 *
 * Pure: no LCM, no clock, no globals. Deterministic for a seed. Status: 0
 * ok, CTL_EINVAL on bad input.
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "controller/controller.h"
#include "estimator/estimator.h"
#include "rig/rig.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CTL_DESIGN_NSCN_MAX 4    /* scenarios designed for at once */
#define CTL_DESIGN_NFACTOR_MAX 5 /* carrier masses per scenario */
#define CTL_DESIGN_NB0_MAX 7     /* carrier centroids per mass */
#define CTL_DESIGN_NCASE_MAX (CTL_DESIGN_NSCN_MAX * CTL_DESIGN_NFACTOR_MAX * CTL_DESIGN_NB0_MAX)

/* The carrier a case's model moves with: robot's arm, mass m0, centroid
 * b0_B, robot's carrier inertia scaled to m0 (hil_robot_set_base_scaled(),
 * as the pre-run check's nominal carrier). With Table 1's 198 kg m^2 at any
 * mass the model promised a 1700 kg carrier a 4 mm bound on b0 that the run
 * (519 kg m^2) measured at 8-9 mm. */
void ctl_design_plant(const hil_robot_t *robot, double m0, hil_vec3_t b0_B, hil_robot_t *plant);

/* What the design works from. Pointers are the caller's and must outlive
 * every call that takes the spec. */
typedef struct ctl_design_spec {
    const hil_robot_t *robot; /* the arm; the carrier's mass properties are replaced per case */
    const ctl_frames_t *fr;
    int n_scn;
    const ctl_scenario_t *scn[CTL_DESIGN_NSCN_MAX]; /* [nominal], [initial], [target] only: never a truth */
    const char *scn_name[CTL_DESIGN_NSCN_MAX];      /* for the report (may be NULL) */
    const rig_config_t *rig[CTL_DESIGN_NSCN_MAX];   /* the rig loaded for each scenario; NULL: no rig model */
    est_config_t est; /* the position-level method's settings (camera noise); v_t is set per scenario */
    int n_factor;
    double factor[CTL_DESIGN_NFACTOR_MAX]; /* the model's carrier mass = factor x nominal m0 (1: the check) */
    int n_b0;
    hil_vec3_t b0_off_B[CTL_DESIGN_NB0_MAX]; /* m, the model's b0 = nominal b0 + this (zero: the check) */
    double want_m0_rel;                      /* wanted sigma of m0 as a share of m0 (0.05) */
    double want_b0;                          /* m, wanted sigma of each axis of b0 (0.005) */
    /* rad, margin to every joint limit required of the cases other than
     * the nominal one (which must pass the check's own [check] margin):
     * such a run must not abort ([abort] joint_margin), with room */
    double robust_joint_margin;
    /* margins required of the rig model beyond the supervisor's own limits,
     * because a closed-loop run does not follow the model exactly */
    double rig_clearance_extra; /* m above the supervisor's clearance_min + margin */
    double rig_accel_share;     /* robot A's peak joint acceleration at most this share of its limit */
    double rig_limit_margin;    /* rad, every joint of both robots at least this from its limits */
    double rig_q5_min;          /* rad, robot A's |q5| at least this while tracking (its wrist singularity) */
    /* the estimate on what the camera would see of the rig's actual robots
     * (servo lag, IK) against the ideal one: a bias of this many bounds
     * scores 1 (the score's consistency part, see ctl_design_case_t) */
    double rig_bias_z_max;
    /* the space arm's joint servo as the rig model sees it (config/joints.ini
     * [servo] dt, accel_max: the set point slews, the rate ramps to it);
     * servo_dt 0: the commanded rates as they come */
    double servo_dt, servo_accel_max; /* s, rad/s^2 */
    int keep_samples;                 /* 1: keep each case's estimator samples (ctl_design_case_t.samples) */
} ctl_design_spec_t;

/* The defaults for everything but the pointers: factors 0.5, 1, 1.5, b0
 * offsets 0 and 0.25 m either way along each axis of B (21 cases), robust
 * joint margin 5 deg, rig bias 1.5 bounds scoring 1, 5 %
 * and 5 mm, rig extras 0.03 m, 0.5, 4 deg, 10 deg, servo 0.025 s and
 * 0.35 rad/s^2 (config/joints.ini); est from
 * est_config_default() with method integral. */
void ctl_design_spec_default(ctl_design_spec_t *spec);

/* One case: one scenario, one carrier mass. */
typedef struct ctl_design_case {
    int scn;                        /* index into spec->scn */
    double factor;                  /* the model's m0 / nominal m0 */
    double m0;                      /* kg, the model's carrier mass */
    hil_vec3_t b0_B;                /* m, the model's carrier centroid to joint 1 */
    hil_vec3_t b0_off_B;            /* m, its offset from the nominal one */
    ctl_check_t check;              /* the pre-run check's verdict on that model */
    double view0_dist, view0_angle; /* m, rad: the bundle in the camera at the start */
    int n_samples;                  /* camera samples the estimator took (to capture) */
    double t_bound;                 /* s, the bound is of the samples up to here: capture, else the end of the run */
    double crb_m0;                  /* kg, Cramer-Rao sigma of m0 of those samples (< 0: none) */
    double crb_b0_B[3];             /* m */
    double crb_m0_man;              /* kg, the same at the end of the manoeuvre */
    double crb_b0_man_B[3];
    double m0_est;          /* kg, the noise-free estimate at t_bound (the model's m0 if all is consistent) */
    hil_vec3_t b0_est_B;    /* m */
    double score_precision; /* max(crb_m0 / (want_m0_rel m0), crb_b0_i / want_b0); INFINITY without a bound */
    double score;           /* score_precision, and with the rig model at least (rig_bias_z + 3 - rig_bias_z_max) / 3:
                           * <= 1 when the bound is the wanted one and the rig's bias within rig_bias_z_max bounds */
    int rig_run;            /* 1: the rig model was run on this case */
    int rig_faults;         /* supervisor faults (the first latches) */
    double rig_t_fault;     /* s */
    char rig_fault[160];
    double rig_clearance;    /* m, smallest tool-mockup clearance outside the corridor (inf: never outside) */
    double rig_accel_share;  /* robot A's largest peak joint acceleration / its limit */
    double rig_limit_min;    /* rad, closest joint of either robot to its limit */
    double rig_q5_min;       /* rad, robot A's smallest |q5| while tracking */
    double rig_bias_m0;      /* kg, the rig camera's estimate minus the ideal one (noise-free, at t_bound) */
    double rig_bias_b0_B[3]; /* m */
    double rig_bias_z;       /* largest |bias| / bound over m0 and b0 (INFINITY: no estimate) */
    int ok;                  /* the check passed and the rig model (if run) within the spec's margins */
    char why[240];           /* the first failure, one sentence */
    GArray *samples;         /* est_sample_t fed to the estimator, when spec->keep_samples (else NULL) */
} ctl_design_case_t;

typedef struct ctl_design_eval {
    int n; /* cases: n_scn x n_factor x n_b0, scenario-major, then mass */
    ctl_design_case_t c[CTL_DESIGN_NCASE_MAX];
    int ok;           /* every case ok */
    int complete;     /* every case evaluated (the search stops a hopeless candidate early) */
    double violation; /* how far from feasible, summed over the cases (0: ok); the search ranks by
                           * (violation, score) */
    double score;     /* worst case score: the objective (<= 1: the wanted precision is reached) */
    int worst;        /* index of the worst case */
    char why[300];    /* when not ok: the first failing case's sentence */
} ctl_design_eval_t;

/* Judge the [manoeuvre] of cfg (every other key of cfg as the controller
 * runs it). with_rig = 0 skips the rig model. Fills *res; 0 or CTL_EINVAL.
 * The caller must call ctl_design_eval_clear() (frees the samples). */
int ctl_design_evaluate(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int with_rig, ctl_design_eval_t *res);
void ctl_design_eval_clear(ctl_design_eval_t *res);

/* One case with a model carrier of mass m0 and centroid b0_B chosen by the
 * caller (e.g. a scenario's [truth], to compare the design's prediction
 * with a run: never part of the design). Free out->samples with
 * g_array_free() when spec->keep_samples. 0 or CTL_EINVAL. */
int ctl_design_evaluate_case(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int scn, double m0,
                             hil_vec3_t b0_B, int with_rig, ctl_design_case_t *out);

/* The search: a seeded (1+1) random search from the start config's
 * manoeuvre over the parameters below within their bounds (each step
 * perturbs a random subset of them by a share of their range that grows
 * after a success and shrinks after a failure), keeping the best candidate:
 * a feasible one over any infeasible one, then the lower score (among
 * infeasible ones the smaller violation). A candidate stops at the first
 * case that shows it cannot win; the rig model is run only on one that
 * beats the best without it. */
typedef struct ctl_design_search {
    guint32 seed;
    int iterations;
    double duration_min, duration_max;           /* s */
    double standoff_min, standoff_max;           /* m */
    double amp_position_max[3];                  /* m (signed amplitudes within +-this) */
    double amp_attitude_max[3];                  /* rad */
    double offset_attitude_max;                  /* rad */
    double period_min, period_max;               /* s, every period */
    double accel_min, accel_max;                 /* rad/s^2, the step bound accel_max of [manoeuvre] */
    double rate_fraction_min, rate_fraction_max; /* [manoeuvre] rate_fraction */
    double step0;                                /* initial step, share of each range */
    int screen;                                  /* 1: the first iterations try the start shorter (0.75, 0.5,
                                          * 0.35 of its duration, periods kept or scaled with it) */
} ctl_design_search_t;

void ctl_design_search_default(ctl_design_search_t *s);

/* Called after each evaluated candidate (iteration 0: the start); accepted
 * = 1 when it became the best. */
typedef void (*ctl_design_progress_fn)(void *user, int iteration, const ctl_config_t *cand, const ctl_design_eval_t *ev,
                                       int accepted);

/* Search from start; *best gets the best config found (start itself when
 * nothing feasible beat it) and *best_ev its evaluation with the rig model
 * (the caller clears it). Returns the number of accepted improvements, or
 * CTL_EINVAL. */
int ctl_design_run(const ctl_design_spec_t *spec, const ctl_config_t *start, const ctl_design_search_t *s,
                   ctl_design_progress_fn progress, void *user, ctl_config_t *best, ctl_design_eval_t *best_ev);

/* The [manoeuvre] section of cfg in config/controller.ini's format (keys
 * in its order, every key), appended to out. */
void ctl_design_format_section(const ctl_config_t *cfg, GString *out);

/* A copy of the controller config text `text` with the value of every
 * [manoeuvre] key replaced by cfg's (comments and the other groups kept,
 * enabled = true). NULL when a key is missing from the text. g_free(). */
char *ctl_design_apply_text(const char *text, const ctl_config_t *cfg);

#ifdef __cplusplus
}
#endif
