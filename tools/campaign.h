/* Monte Carlo campaigns: N seeded runs of a scenario whose chosen keys are
 * drawn from ranges, and the statistics of their summaries. The core has no
 * processes and no bus: it reads the campaign file, draws each run's values
 * (repeatably from the campaign's seed and the run's index), writes the
 * run's scenario, reads each run's summary (hil-report --json) and
 * aggregates. tools/main_campaign.c runs the launcher.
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
} campaign_t;

/* Load and check a campaign file; NULL with *err set (FILE:LINE: [group]
 * key: ... as hil_config has it) on any error. Every [vary] key must exist
 * in the base scenario with as many components. The caller must call
 * campaign_destroy(). */
campaign_t *campaign_load(const char *path, GError **err);
void campaign_destroy(campaign_t *c);

/* The values of run k (0-based): out[v][i] for var v, component i. The same
 * (seed, k) always draws the same values, whatever the other runs. */
void campaign_draw(const campaign_t *c, long k, double out[][CAMPAIGN_MAX_COMPONENTS]);

/* Write the base scenario with run k's values to path (comments kept).
 * Returns 0, or -1 with *err set. */
int campaign_write_scenario(const campaign_t *c, long k, const char *path, GError **err);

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

/* The verdict of a check from its exit status and output: OK on exit 0,
 * REFUSED on the controller's "scenario refused: WHY" (WHY into why),
 * otherwise ERROR with the output's last line in why. why has size n. */
campaign_check_t campaign_check_verdict(int exit_code, const char *output, char *why, size_t n);
const char *campaign_check_name(campaign_check_t v); /* "ok", "refused", ... */

/* What one run's summary (hil-report --json) says. NaN when absent. */
typedef struct campaign_result {
    campaign_check_t check; /* the pre-run check (kept by campaign_parse_summary) */
    char why[256];          /* its sentence when not OK */
    int ok;       /* the summary was read */
    int captured; /* "captured": true */
    int exit_code;
    double capture_time_s, final_dP_m, final_dPhi_deg, m0_true_kg;
    char method[16]; /* the method in use ("" if none) */
    double m0_err_kg, b0_err_m[3]; /* final, of the method in use */
    double m0_err_at[CAMPAIGN_MAX_TIMES]; /* at the campaign's times, of the method in use */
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
 * then each run the pre-run check did not let through, with its sentence. */
void campaign_print_table(const campaign_t *c, const campaign_result_t *res, long n, FILE *out);

/* p-quantile (0..1) of the finite values among v[0..n) (linear between
 * order statistics); NaN when none. */
double campaign_quantile(const double *v, long n, double p);

#ifdef __cplusplus
}
#endif
