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
 *   # GROUP.KEY = one DIST per component, ';'-separated:
 *   #   uniform LO HI | normal MEAN SD | fixed VALUE
 *   truth.m0 = uniform 550 750
 *   truth.b0 = uniform 0.49 0.59; uniform -0.02 0.02; uniform 0.78 0.85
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

typedef enum campaign_dist { CAMPAIGN_FIXED, CAMPAIGN_UNIFORM, CAMPAIGN_NORMAL } campaign_dist_t;

typedef struct campaign_var {
    char *group, *key;
    int n; /* components */
    campaign_dist_t dist[CAMPAIGN_MAX_COMPONENTS];
    double a[CAMPAIGN_MAX_COMPONENTS], b[CAMPAIGN_MAX_COMPONENTS];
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

/* What one run's summary (hil-report --json) says. NaN when absent. */
typedef struct campaign_result {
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

/* Fill r from summary text (hil-report --json). */
void campaign_parse_summary(const char *json, campaign_result_t *r);

/* Aggregate: success rate, median and 95th percentile of the final errors
 * and of |m0 error| at each time, mean time to capture, printed as a table. */
void campaign_print_table(const campaign_t *c, const campaign_result_t *res, long n, FILE *out);

/* p-quantile (0..1) of the finite values among v[0..n) (linear between
 * order statistics); NaN when none. */
double campaign_quantile(const double *v, long n, double p);

#ifdef __cplusplus
}
#endif
