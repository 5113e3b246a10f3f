/* Monte Carlo campaigns: N seeded runs of a scenario whose chosen keys are
 * drawn from ranges, and the statistics of their summaries. The core has no
 * processes and no bus: it reads the campaign file, draws each run's values
 * (repeatably from the campaign's seed and the run's index), writes the
 * run's scenario, reads each run's summary (hil-report --json) and
 * aggregates. campaign/campaign_run.h runs the processes.
 *
 * Campaign file (GKeyFile, config/campaign/NAME.ini):
 *   [campaign]
 *   scenario = config/scenario/paper.ini   base scenario
 *   set = capture                          process set: config/sets/capture.ini, or a path
 *   runs = 50
 *   parallel = 2                           runs at a time
 *   seed = 1
 *   times = 20; 40; 60                     s, when to sample estimation errors
 *   [vary]
 *   # GROUP.KEY = one component per ';', each [REF OP] DIST:
 *   #   DIST: uniform LO HI | loguniform LO HI (0 < LO) | normal MEAN SD | fixed VALUE
 *   #   REF OP: GROUP.KEY + or GROUP.KEY * : the draw is added to, or
 *   #   multiplies, that key's value in this run (its draw if it is varied
 *   #   above, else the base scenario's), component by component (a
 *   #   one-component REF for every component)
 *   truth.m0 = uniform 550 750
 *   truth.b0 = uniform 0.49 0.59; uniform -0.02 0.02; uniform 0.78 0.85
 *   nominal.m0 = truth.m0 * uniform 0.5 1.5
 *   [arm NAME]                             (any number; none: one implicit arm, as before arms)
 *   args.PROCESS = EXTRA ARGS              appended to that process's args in the set
 *                                          (hil-launch --append-args=PROCESS:ARGS)
 *   GROUP.KEY = ...                        a scenario override in the [vary] grammar, applied
 *                                          after the draw; a REF is the run's drawn value
 *
 * With arms, every draw k runs under every arm on common random numbers:
 * the same drawn scenario (then the arm's overrides) and the same --seed.
 * [campaign] baseline = NAME (optional, default the first arm) is the arm
 * the others are compared with (campaign_stats.c: paired differences over
 * the draws where both ran, bootstrap intervals, Wilson success rates).
 *
 * Before a run is launched, the set's hil-controller checks its scenario
 * alone (hil-controller --check-scenario, the model-only approach that it
 * also runs at start-up): a draw it refuses is not launched and is counted
 * as not capturable by the model, with the controller's sentence.
 */
#pragma once

#include <glib.h>
#include <stdint.h>
#include <stdio.h>

#include "common/hil_rand.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAMPAIGN_MAX_COMPONENTS 8
#define CAMPAIGN_MAX_TIMES 8

typedef enum campaign_dist {
    CAMPAIGN_FIXED,
    CAMPAIGN_UNIFORM,
    CAMPAIGN_NORMAL,
    CAMPAIGN_LOGUNIFORM, /* log of the value uniform on [log a, log b] */
} campaign_dist_t;

/* How a component's draw combines with a reference key's value. */
typedef enum campaign_op { CAMPAIGN_OP_NONE, CAMPAIGN_OP_ADD, CAMPAIGN_OP_MUL } campaign_op_t;

typedef struct campaign_var {
    char *group, *key;
    int n; /* components */
    campaign_dist_t dist[CAMPAIGN_MAX_COMPONENTS];
    double a[CAMPAIGN_MAX_COMPONENTS], b[CAMPAIGN_MAX_COMPONENTS];
    campaign_op_t op[CAMPAIGN_MAX_COMPONENTS];
    /* with an op: the reference is var ref_var (drawn above, component
     * ref_comp), or when ref_var < 0 the base scenario's value ref_base */
    int ref_var[CAMPAIGN_MAX_COMPONENTS], ref_comp[CAMPAIGN_MAX_COMPONENTS];
    double ref_base[CAMPAIGN_MAX_COMPONENTS];
} campaign_var_t;

/* One [arm NAME] section. */
typedef struct campaign_arm {
    char *name;
    char **append; /* NULL-terminated "PROCESS:ARGS", hil-launch --append-args */
    int n_over;
    campaign_var_t *over; /* scenario overrides after the draw; refs index the draw's vars */
} campaign_arm_t;

typedef struct campaign {
    char *path;     /* the campaign file */
    char *scenario; /* base scenario file */
    char *set;
    long runs, parallel;
    uint64_t seed;
    int n_times;
    double times[CAMPAIGN_MAX_TIMES];
    int n_vars;
    campaign_var_t *vars;
    int n_arms; /* [arm] sections; 0: one implicit arm */
    campaign_arm_t *arms;
    int baseline; /* index of the baseline arm */
} campaign_t;

/* Arms a run of c has: n_arms, or 1 (the implicit arm). A campaign's job j
 * is draw j / campaign_n_arms(c) under arm j % campaign_n_arms(c). */
static inline int campaign_n_arms(const campaign_t *c) { return c->n_arms > 0 ? c->n_arms : 1; }
/* hil-launch --seed of job j: the draw's, the same under every arm (common random numbers). */
static inline uint64_t campaign_job_seed(const campaign_t *c, long j)
{
    return c->seed * 100000 + (uint64_t)(j / campaign_n_arms(c));
}
/* Arm a's name, "" for the implicit arm. */
const char *campaign_arm_name(const campaign_t *c, int a);

/* Load and check a campaign file; NULL with *err set (FILE:LINE: [group]
 * key: ... as hil_config has it) on any error. Every [vary] key must exist
 * in the base scenario with as many components. The caller must call
 * campaign_destroy(). */
campaign_t *campaign_load(const char *path, GError **err);
void campaign_destroy(campaign_t *c);

/* The values of run k (0-based): out[v][i] for var v, component i. The same
 * (seed, k) always draws the same values, whatever the other runs. */
void campaign_draw(const campaign_t *c, long k, double out[][CAMPAIGN_MAX_COMPONENTS]);

/* Arm a's overrides of run k: out[o][i] for override o of c->arms[a],
 * component i (nothing when there are no arms). A random override is drawn
 * from a stream of its own (the campaign's seed, the arm's name, k). */
void campaign_draw_arm(const campaign_t *c, long k, int a, double out[][CAMPAIGN_MAX_COMPONENTS]);

/* Write the base scenario with run k's values, then arm a's overrides, to
 * path (comments kept). Returns 0, or -1 with *err set. */
int campaign_write_scenario(const campaign_t *c, long k, int a, const char *path, GError **err);

/* The pre-run check of a run's scenario. */
typedef enum campaign_check {
    CAMPAIGN_CHECK_NONE = 0, /* not checked (the set has no hil-controller) */
    CAMPAIGN_CHECK_OK,       /* the model-only approach captures: launched */
    CAMPAIGN_CHECK_REFUSED,  /* not capturable by the model: not launched */
    CAMPAIGN_CHECK_ERROR,    /* the check could not run (a bad drawn value, ...): not launched */
} campaign_check_t;

/* argv of the pre-run check of scenario under c's set: the set's
 * hil-controller with its own arguments ({scenario} = scenario, other
 * placeholders filled with harmless values) and --check-scenario=scenario.
 * bin_dir as for hil_set_load() (NULL: executables not looked up). NULL
 * with *err set when the set cannot be read; NULL with *err untouched when
 * the set has no hil-controller (nothing to check with). The caller must
 * g_strfreev() it. */
char **campaign_check_argv(const campaign_t *c, const char *scenario, const char *bin_dir, GError **err);
/* The same with arm a's args appended (a < 0: none). */
char **campaign_check_argv_arm(const campaign_t *c, int a, const char *scenario, const char *bin_dir, GError **err);

/* The verdict of a check from its exit status and output: OK on exit 0,
 * REFUSED on the controller's "scenario refused: WHY" (WHY into why),
 * otherwise ERROR with the output's last line in why. why has size n. */
campaign_check_t campaign_check_verdict(int exit_code, const char *output, char *why, size_t n);
const char *campaign_check_name(campaign_check_t v); /* "ok", "refused", ... */

/* The estimator methods of a summary (hil-report's names, mass_estimate_t
 * METHOD_*) and the components of an estimate: m0, then b0 in B per axis. */
#define CAMPAIGN_N_METHODS 3
#define CAMPAIGN_N_COMPS 4
extern const char *const campaign_method_names[CAMPAIGN_N_METHODS]; /* "paper", "rls", "integral" */
extern const char *const campaign_comp_names[CAMPAIGN_N_COMPS];     /* "m0", "b0x", "b0y", "b0z" */

/* One method's final estimate in one run, per component (m0 kg, b0 m):
 * error = estimate - truth, the method's own 1 sigma and the Cramer-Rao
 * bound of the same data. NaN when the summary has none. */
typedef struct campaign_est {
    int present; /* the summary has estimates of this method */
    double err[CAMPAIGN_N_COMPS], sigma[CAMPAIGN_N_COMPS], crb[CAMPAIGN_N_COMPS];
    /* hil-report's z of m0, measured in gamma where the estimate is Gaussian
     * (estimator/estimator.h est_m0_z()); have_z_m0 0: err / sigma */
    double z_m0;
    int have_z_m0;
} campaign_est_t;

/* The z of component comp of e: hil-report's z of m0 when it has one, else
 * err / sigma (NaN without a sigma). */
double campaign_est_z(const campaign_est_t *e, int comp);

/* What one run's summary (hil-report --json) says. NaN when absent. */
typedef struct campaign_result {
    campaign_check_t check; /* the pre-run check (kept by campaign_parse_summary) */
    char why[256];          /* its sentence when not OK */
    int ok;                 /* the summary was read */
    int captured;           /* "captured": true */
    int exit_code;
    double capture_time_s, final_dP_m, final_dPhi_deg, m0_true_kg;
    char method[16];                        /* the method in use ("" if none) */
    double m0_err_kg, b0_err_m[3];          /* final, of the method in use */
    double m0_err_at[CAMPAIGN_MAX_TIMES];   /* at the campaign's times, of the method in use */
    campaign_est_t est[CAMPAIGN_N_METHODS]; /* every method's final estimate, sigma and bound */
    /* the arms' metrics (hil-report's summary.json, report/report_metrics.c) */
    double peak_dP_m;                           /* largest |Delta P| from 1 s to the verdict */
    double carrier_peak_deg, carrier_final_deg; /* the carrier's rotation from its first attitude */
    double effort_rate_rad, effort_tau_Nms;     /* integrals of sum |theta_dot| and sum |tau| */
    double cost_dP_m_s, cost_dPhi_rad_s;        /* the approach error integral (capture cost) */
    double faults;                              /* rig faults */
    double b0_err_at[CAMPAIGN_MAX_TIMES][3];    /* b0's error at the campaign's times, of the method in use */
} campaign_result_t;

/* The number value of "key" in a JSON text, or of "key": {"sub": value}
 * when sub is not NULL; element idx of an array value when idx >= 0. NaN
 * when absent or null. Enough for hil-report's own summary (no escapes in
 * keys, no nesting beyond one level). */
double campaign_json_number(const char *json, const char *key, const char *sub, int idx);
/* The string value of "key" into out (size n); 0, or -1 when absent. */
int campaign_json_string(const char *json, const char *key, char *out, size_t n);

/* Fill r from summary text (hil-report --json); exit_code, check and why
 * are kept. */
void campaign_parse_summary(const char *json, campaign_result_t *r);

/* Aggregate: success rate, median and 95th percentile of the final errors
 * and of |m0 error| at each time, mean time to capture, printed as a table;
 * then each run the pre-run check did not let through, with its sentence.
 * With arms, res holds n jobs (job order) and a table is printed per arm. */
void campaign_print_table(const campaign_t *c, const campaign_result_t *res, long n, FILE *out);

/* ---- arms (campaign_stats.c) ------------------------------------------------ */

/* The metrics compared between arms, per (draw, arm). */
typedef enum campaign_metric {
    CAMPAIGN_M_CAPTURED,      /* 1 / 0 */
    CAMPAIGN_M_TCAP,          /* s, time to capture (pairs where both captured) */
    CAMPAIGN_M_FINAL_DP,      /* mm */
    CAMPAIGN_M_FINAL_DPHI,    /* deg */
    CAMPAIGN_M_PEAK_DP,       /* mm, after the first second */
    CAMPAIGN_M_COST_DP,       /* mm s, the approach error integral: the capture cost */
    CAMPAIGN_M_COST_DPHI,     /* deg s */
    CAMPAIGN_M_CARRIER_PEAK,  /* deg */
    CAMPAIGN_M_CARRIER_FINAL, /* deg */
    CAMPAIGN_M_EFFORT_RATE,   /* rad */
    CAMPAIGN_M_EFFORT_TAU,    /* N m s */
    CAMPAIGN_M_FAULTS,
    CAMPAIGN_N_METRICS
} campaign_metric_t;
const char *campaign_metric_name(int m); /* "time_to_capture_s", ... (the CSV column) */
/* Metric m of r in its unit above; NaN when r has none (no summary; not captured for TCAP). */
double campaign_metric(const campaign_result_t *r, int m);

/* Percentile bootstrap interval of the mean of d[0..n) (the finite values):
 * B resamples with replacement drawn from (seed, stream), the level's
 * (e.g. 0.95) two-sided percentiles of the resampled means. NaN when fewer
 * than 2 values. */
#define CAMPAIGN_BOOT_B 2000
void campaign_bootstrap_mean(const double *d, long n, long B, uint64_t seed, uint64_t stream, double level,
                             double *mean, double *lo, double *hi);

/* A paired comparison of arm a with the baseline arm b on metric m: the
 * draws where both have a finite value. */
typedef struct campaign_pair {
    int arm, metric;
    long n;                 /* pairs */
    double base_mean, mean; /* the baseline's mean over the pairs; mean of (arm - baseline) */
    double lo, hi;          /* its bootstrap 95 % interval */
    int sign;               /* -1: the interval below 0, +1: above, 0: contains 0 (no difference shown) */
} campaign_pair_t;
/* res has c->runs * campaign_n_arms(c) entries (job order). */
void campaign_pair(const campaign_t *c, const campaign_result_t *res, int arm, int metric, campaign_pair_t *out);

/* The arms' table: per arm the success rate (Wilson 95 %) and the medians,
 * then per metric each arm's paired difference with the baseline, then the
 * one-line verdict. Nothing without [arm] sections. */
void campaign_print_arms(const campaign_t *c, const campaign_result_t *res, FILE *out);
/* arms.csv: one row per (draw, arm), every metric; pairs.csv: one row per
 * (arm, metric) of campaign_pair(). */
void campaign_write_arms_csv(const campaign_t *c, const campaign_result_t *res, FILE *out);
void campaign_write_pairs_csv(const campaign_t *c, const campaign_result_t *res, FILE *out);

/* p-quantile (0..1) of the finite values among v[0..n) (linear between
 * order statistics); NaN when none. */
double campaign_quantile(const double *v, long n, double p);

/* ---- Estimator consistency over the runs (issue 17, "sigmas that cover
 * the error"). Per method and component, over the runs with a summary:
 * z = error / the method's own sigma of that run. A method's sigma covers
 * its error when z is N(0, 1) across runs: RMS z near 1 and 99.73 % of
 * the |z| within 3. */
#define CAMPAIGN_Z_LIMIT 3.0  /* |z| <= this: the truth within the 3 sigma band */
#define CAMPAIGN_RMS_Z_LO 0.8 /* RMS z accepted as 1 within [LO, HI] */
#define CAMPAIGN_RMS_Z_HI 1.25
#define CAMPAIGN_SHARE_MIN 0.97 /* share of |z| <= 3 required */
#define CAMPAIGN_MIN_RUNS 10    /* fewer runs with a sigma: no verdict */

typedef enum campaign_verdict {
    CAMPAIGN_VERDICT_NO_SIGMA,         /* no run with a sigma */
    CAMPAIGN_VERDICT_FEW_RUNS,         /* fewer than CAMPAIGN_MIN_RUNS with a sigma */
    CAMPAIGN_VERDICT_CONSISTENT,       /* RMS z's interval meets [LO, HI], the share's reaches SHARE_MIN */
    CAMPAIGN_VERDICT_SIGMA_TOO_SMALL,  /* RMS z's interval above HI */
    CAMPAIGN_VERDICT_TOO_CONSERVATIVE, /* RMS z's interval below LO */
    CAMPAIGN_VERDICT_TAILS,            /* RMS z fits, but too many |z| > 3 (the share's interval below SHARE_MIN) */
} campaign_verdict_t;
const char *campaign_verdict_name(campaign_verdict_t v); /* "consistent", "sigma too small", ... */

typedef struct campaign_consistency {
    int method, comp;
    long n_summary;                   /* runs with a summary */
    long n;                           /* of those, with a finite error and a sigma > 0 */
    long uninformative;               /* n_summary - n: the method gave no estimate or no sigma */
    double bias, bias_se;             /* mean error and its standard error (sd / sqrt n) */
    double rms_err;                   /* RMS of the error (about 0) */
    double rms_z, rms_z_lo, rms_z_hi; /* RMS z and its 95 % interval (chi-square, n degrees, z normal) */
    long n_within;                    /* runs with |z| <= CAMPAIGN_Z_LIMIT */
    double share, share_lo, share_hi; /* n_within / n and its Wilson 95 % interval */
    long n_eff;                       /* of the n, with a Cramer-Rao bound > 0 */
    double eff_median, eff_min;       /* sigma / bound over those; NaN when none */
    long n_below_crb;                 /* of those, sigma / bound < 1 (beyond round-off): a sigma below the bound */
    campaign_verdict_t verdict;
} campaign_consistency_t;

/* The consistency of method (0..CAMPAIGN_N_METHODS) and component
 * (0..CAMPAIGN_N_COMPS) over res[0..n). Errors and sigmas in the units of
 * campaign_est_t (kg, m). */
void campaign_consistency(const campaign_result_t *res, long n, int method, int comp, campaign_consistency_t *out);

/* The p-quantile (0 < p < 1) of the chi-square distribution with k > 0
 * degrees of freedom (NaN otherwise). */
double campaign_chi2_quantile(double p, double k);
/* Wilson score interval of a share k of n at the normal quantile zq (1.96
 * for 95 %) into lo, hi; [0, 1] when n is 0. */
void campaign_wilson(long k, long n, double zq, double *lo, double *hi);

/* The table of every method and component of res[0..n): text (campaign.txt)
 * or, when markdown, a Markdown table (docs/ESTIMATOR.md). b0 in mm. */
void campaign_print_consistency(const campaign_result_t *res, long n, int markdown, FILE *out);
/* The same as CSV, one row per method and component (SI units: kg, m). */
void campaign_write_consistency_csv(const campaign_result_t *res, long n, FILE *out);
/* Every run's every method and component, one row each: run, method,
 * component, error, sigma, bound, z, sigma / bound (kg, m). */
void campaign_write_estimates_csv(const campaign_result_t *res, long n, FILE *out);

#ifdef __cplusplus
}
#endif
