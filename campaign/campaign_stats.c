/* The arms' statistics (campaign/campaign.h, "arms"): per arm the success
 * rate with its Wilson 95 % interval and the medians of the metrics; per
 * metric the paired difference of every arm with the baseline arm over the
 * draws where both have a value, with a percentile bootstrap 95 % interval
 * of its mean (CAMPAIGN_BOOT_B resamples, seeded by the campaign's seed:
 * the same campaign gives the same intervals); and a one-line verdict.
 *
 * A difference whose interval contains 0 is "no difference shown", not
 * "equal": with few draws the interval is wide. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "campaign/campaign.h"

static const struct {
    const char *name, *label, *unit;
} kMetrics[CAMPAIGN_N_METRICS] = {
    [CAMPAIGN_M_CAPTURED] = {"captured", "captured (share)", ""},
    [CAMPAIGN_M_TCAP] = {"time_to_capture_s", "time to capture", "s"},
    [CAMPAIGN_M_FINAL_DP] = {"final_dP_mm", "final |Delta P|", "mm"},
    [CAMPAIGN_M_FINAL_DPHI] = {"final_dPhi_deg", "final |Delta Phi|", "deg"},
    [CAMPAIGN_M_PEAK_DP] = {"peak_dP_after_1s_mm", "peak |Delta P| after 1 s", "mm"},
    [CAMPAIGN_M_COST_DP] = {"capture_cost_dP_mm_s", "capture cost int |dP| dt", "mm s"},
    [CAMPAIGN_M_COST_DPHI] = {"capture_cost_dPhi_deg_s", "capture cost int |dPhi| dt", "deg s"},
    [CAMPAIGN_M_CARRIER_PEAK] = {"carrier_angle_peak_deg", "carrier rotation, peak", "deg"},
    [CAMPAIGN_M_CARRIER_FINAL] = {"carrier_angle_final_deg", "carrier rotation, final", "deg"},
    [CAMPAIGN_M_EFFORT_RATE] = {"effort_theta_dot_rad", "joint effort int |theta_dot|", "rad"},
    [CAMPAIGN_M_EFFORT_TAU] = {"effort_tau_Nms", "joint effort int |tau|", "N m s"},
    [CAMPAIGN_M_FAULTS] = {"rig_faults", "rig faults", ""},
};

const char *campaign_metric_name(int m) { return m >= 0 && m < CAMPAIGN_N_METRICS ? kMetrics[m].name : "?"; }

double campaign_metric(const campaign_result_t *r, int m)
{
    if (!r->ok)
        return NAN;
    switch (m) {
    case CAMPAIGN_M_CAPTURED: return r->captured ? 1.0 : 0.0;
    case CAMPAIGN_M_TCAP: return r->captured ? r->capture_time_s : NAN;
    case CAMPAIGN_M_FINAL_DP: return r->final_dP_m * 1e3;
    case CAMPAIGN_M_FINAL_DPHI: return r->final_dPhi_deg;
    case CAMPAIGN_M_PEAK_DP: return r->peak_dP_m * 1e3;
    case CAMPAIGN_M_COST_DP: return r->cost_dP_m_s * 1e3;
    case CAMPAIGN_M_COST_DPHI: return r->cost_dPhi_rad_s * 180.0 / M_PI;
    case CAMPAIGN_M_CARRIER_PEAK: return r->carrier_peak_deg;
    case CAMPAIGN_M_CARRIER_FINAL: return r->carrier_final_deg;
    case CAMPAIGN_M_EFFORT_RATE: return r->effort_rate_rad;
    case CAMPAIGN_M_EFFORT_TAU: return r->effort_tau_Nms;
    case CAMPAIGN_M_FAULTS: return r->faults;
    default: return NAN;
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void campaign_bootstrap_mean(const double *d, long n, long B, uint64_t seed, uint64_t stream, double level,
                             double *mean, double *lo, double *hi)
{
    *mean = *lo = *hi = NAN;
    double *x = g_new(double, n > 0 ? n : 1);
    long m = 0;
    double s = 0;
    for (long i = 0; i < n; i++)
        if (isfinite(d[i])) {
            x[m++] = d[i];
            s += d[i];
        }
    if (m) {
        *mean = s / (double)m;
    }
    if (m >= 2 && B >= 2) {
        hil_rand_t rng;
        hil_rand_seed(&rng, seed, stream);
        double *means = g_new(double, B);
        for (long b = 0; b < B; b++) {
            double t = 0;
            for (long i = 0; i < m; i++) {
                long j = (long)(hil_rand_uniform(&rng) * (double)m);
                t += x[j < m ? j : m - 1];
            }
            means[b] = t / (double)m;
        }
        qsort(means, (size_t)B, sizeof means[0], cmp_double);
        double alpha = (1.0 - level) / 2.0;
        *lo = campaign_quantile(means, B, alpha);
        *hi = campaign_quantile(means, B, 1.0 - alpha);
        g_free(means);
    }
    g_free(x);
}

/* Fewer than CAMPAIGN_MIN_RUNS pairs: no word on the difference. A
 * percentile bootstrap of so few draws is narrower than the draws' spread
 * (2 pairs of one sign give an interval that excludes 0 whatever the truth),
 * so its interval is printed but not read as a result. */
static int pair_few(const campaign_pair_t *p) { return !isfinite(p->lo) || p->n < CAMPAIGN_MIN_RUNS; }

static const char *pair_word(const campaign_pair_t *p)
{
    return pair_few(p) ? "too few pairs" : p->sign == 0 ? "no difference shown" : p->sign < 0 ? "lower" : "higher";
}

void campaign_pair(const campaign_t *c, const campaign_result_t *res, int arm, int metric, campaign_pair_t *out)
{
    int na = campaign_n_arms(c), b = c->baseline;
    double *d = g_new(double, c->runs > 0 ? c->runs : 1);
    double sb = 0;
    long n = 0;
    for (long k = 0; k < c->runs; k++) {
        double x = campaign_metric(&res[k * na + arm], metric), y = campaign_metric(&res[k * na + b], metric);
        if (isfinite(x) && isfinite(y)) {
            d[n++] = x - y;
            sb += y;
        }
    }
    *out = (campaign_pair_t){.arm = arm, .metric = metric, .n = n, .base_mean = n ? sb / (double)n : NAN};
    /* one stream per (arm, metric): an interval does not move when a metric is added */
    campaign_bootstrap_mean(d, n, CAMPAIGN_BOOT_B, c->seed, 1000u * (uint64_t)arm + (uint64_t)metric, 0.95, &out->mean,
                            &out->lo, &out->hi);
    out->sign = out->hi < 0 ? -1 : out->lo > 0 ? 1 : 0;
    g_free(d);
}

/* The values of metric m of arm a over the draws. */
static long arm_values(const campaign_t *c, const campaign_result_t *res, int a, int m, double *v)
{
    int na = campaign_n_arms(c);
    for (long k = 0; k < c->runs; k++)
        v[k] = campaign_metric(&res[k * na + a], m);
    return c->runs;
}

void campaign_print_arms(const campaign_t *c, const campaign_result_t *res, FILE *out)
{
    if (c->n_arms <= 0)
        return;
    int na = c->n_arms;
    double *v = g_new(double, c->runs > 0 ? c->runs : 1);
    fprintf(out, "arms (%s): %ld draws x %d arms, common random numbers (same draw, same --seed); baseline %s\n",
            c->path, c->runs, na, c->arms[c->baseline].name);
    fprintf(out, "  %-12s %9s %17s", "arm", "captured", "Wilson 95 %");
    static const int shown[] = {CAMPAIGN_M_TCAP,       CAMPAIGN_M_FINAL_DP,     CAMPAIGN_M_PEAK_DP,
                                CAMPAIGN_M_COST_DP,    CAMPAIGN_M_CARRIER_PEAK, CAMPAIGN_M_EFFORT_RATE,
                                CAMPAIGN_M_EFFORT_TAU, CAMPAIGN_M_FAULTS};
    static const char *const heads[] = {"t_cap_s",     "final_dP_mm", "peak_dP_mm",  "cost_mm_s",
                                        "carrier_deg", "eff_rad",     "eff_tau_Nms", "faults"};
    for (size_t i = 0; i < G_N_ELEMENTS(shown); i++)
        fprintf(out, " %12s", heads[i]);
    fprintf(out, "   (medians; carrier: peak rotation; eff: int |theta_dot|, int |tau|)\n");
    for (int a = 0; a < na; a++) {
        long n = 0, k = 0;
        for (long j = 0; j < c->runs; j++) {
            const campaign_result_t *r = &res[j * na + a];
            n += r->ok;
            k += r->ok && r->captured;
        }
        double lo, hi;
        campaign_wilson(k, n, 1.96, &lo, &hi);
        char cap[24], ci[32];
        g_snprintf(cap, sizeof cap, "%ld/%ld", k, n);
        g_snprintf(ci, sizeof ci, "[%.2f, %.2f]", lo, hi);
        fprintf(out, "  %-12s %9s %17s", c->arms[a].name, cap, ci);
        for (size_t i = 0; i < G_N_ELEMENTS(shown); i++) {
            double q = campaign_quantile(v, arm_values(c, res, a, shown[i], v), 0.5);
            if (isfinite(q))
                fprintf(out, " %12.4g", q);
            else
                fprintf(out, " %12s", "n/a");
        }
        fputc('\n', out);
    }
    fprintf(out,
            "paired differences arm - %s (mean over the draws where both ran; 95 %% percentile bootstrap, %d "
            "resamples, seed %" G_GUINT64_FORMAT "):\n",
            c->arms[c->baseline].name, CAMPAIGN_BOOT_B, c->seed);
    long min_pairs = -1;
    for (int a = 0; a < na; a++) {
        campaign_pair_t p;
        campaign_pair(c, res, a, CAMPAIGN_M_CAPTURED, &p);
        if (a != c->baseline && (min_pairs < 0 || p.n < min_pairs))
            min_pairs = p.n;
    }
    if (min_pairs >= 0 && min_pairs < CAMPAIGN_MIN_RUNS)
        fprintf(out,
                "  (only %ld pairs: a percentile bootstrap of so few draws is narrower than the truth's spread; "
                "take these intervals as a smoke test, not a result)\n",
                min_pairs);
    fprintf(out, "  %-36s %-12s %5s %12s %12s %25s  %s\n", "metric", "arm", "pairs", "baseline", "difference",
            "95 % interval", "");
    for (int m = 0; m < CAMPAIGN_N_METRICS; m++)
        for (int a = 0; a < na; a++) {
            if (a == c->baseline)
                continue;
            campaign_pair_t p;
            campaign_pair(c, res, a, m, &p);
            char lab[48], ci[48];
            g_snprintf(lab, sizeof lab, "%s%s%s%s", kMetrics[m].label, *kMetrics[m].unit ? " (" : "", kMetrics[m].unit,
                       *kMetrics[m].unit ? ")" : "");
            g_snprintf(ci, sizeof ci, "[%+.4g, %+.4g]", p.lo, p.hi);
            fprintf(out, "  %-36s %-12s %5ld %12.4g %+12.4g %25s  %s\n", lab, c->arms[a].name, p.n, p.base_mean, p.mean,
                    isfinite(p.lo) ? ci : "n/a", pair_word(&p));
        }
    /* the verdict: the capture cost (the approach error integral) and the
     * time to capture, lower is better */
    GString *better = g_string_new(NULL), *worse = g_string_new(NULL), *none = g_string_new(NULL),
            *few = g_string_new(NULL);
    for (int a = 0; a < na; a++) {
        if (a == c->baseline)
            continue;
        campaign_pair_t p, t;
        campaign_pair(c, res, a, CAMPAIGN_M_COST_DP, &p);
        campaign_pair(c, res, a, CAMPAIGN_M_TCAP, &t);
        GString *g = pair_few(&p) ? few : p.sign == 0 ? none : p.sign < 0 ? better : worse;
        if (g == none || g == few) {
            g_string_append_printf(g, "%s%s", g->len ? ", " : "", c->arms[a].name);
            continue;
        }
        g_string_append_printf(g, "%s%s (cost %+.1f %% [%+.1f, %+.1f]", g->len ? "; " : "", c->arms[a].name,
                               100.0 * p.mean / p.base_mean, 100.0 * p.lo / p.base_mean, 100.0 * p.hi / p.base_mean);
        if (!pair_few(&t))
            g_string_append_printf(g, ", capture %+.2f s [%+.2f, %+.2f]", t.mean, t.lo, t.hi);
        g_string_append(g, ")");
    }
    fprintf(out, "verdict (%s, vs %s, capture cost int |dP| dt): better: %s; worse: %s; no difference shown: %s%s%s\n",
            c->path, c->arms[c->baseline].name, better->len ? better->str : "none", worse->len ? worse->str : "none",
            none->len ? none->str : "none", few->len ? "; too few pairs: " : "", few->str);
    g_string_free(better, TRUE);
    g_string_free(worse, TRUE);
    g_string_free(none, TRUE);
    g_string_free(few, TRUE);
    g_free(v);
}

void campaign_write_arms_csv(const campaign_t *c, const campaign_result_t *res, FILE *out)
{
    int na = campaign_n_arms(c);
    fprintf(out, "run,arm,seed,exit,check");
    for (int m = 0; m < CAMPAIGN_N_METRICS; m++)
        fprintf(out, ",%s", kMetrics[m].name);
    fprintf(out, ",m0_err_kg,b0_err_mm");
    for (int t = 0; t < c->n_times; t++)
        fprintf(out, ",m0_err_at_%g_kg,b0_err_at_%g_mm", c->times[t], c->times[t]);
    fputc('\n', out);
    for (long k = 0; k < c->runs; k++)
        for (int a = 0; a < na; a++) {
            const campaign_result_t *r = &res[k * na + a];
            const char *name = campaign_arm_name(c, a);
            fprintf(out, "%ld,%s,%" G_GUINT64_FORMAT ",%d,%s", k, *name ? name : "-", campaign_job_seed(c, k * na + a),
                    r->exit_code, campaign_check_name(r->check));
            for (int m = 0; m < CAMPAIGN_N_METRICS; m++)
                fprintf(out, ",%.9g", campaign_metric(r, m));
            double b = sqrt(r->b0_err_m[0] * r->b0_err_m[0] + r->b0_err_m[1] * r->b0_err_m[1] +
                            r->b0_err_m[2] * r->b0_err_m[2]);
            fprintf(out, ",%.9g,%.9g", r->m0_err_kg, b * 1e3);
            for (int t = 0; t < c->n_times; t++) {
                const double *e = r->b0_err_at[t];
                fprintf(out, ",%.9g,%.9g", r->m0_err_at[t], sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) * 1e3);
            }
            fputc('\n', out);
        }
}

void campaign_write_pairs_csv(const campaign_t *c, const campaign_result_t *res, FILE *out)
{
    fprintf(out, "arm,baseline,metric,pairs,baseline_mean,mean_difference,ci95_lo,ci95_hi,verdict\n");
    for (int m = 0; m < CAMPAIGN_N_METRICS; m++)
        for (int a = 0; a < c->n_arms; a++) {
            if (a == c->baseline)
                continue;
            campaign_pair_t p;
            campaign_pair(c, res, a, m, &p);
            fprintf(out, "%s,%s,%s,%ld,%.9g,%.9g,%.9g,%.9g,%s\n", c->arms[a].name, c->arms[c->baseline].name,
                    kMetrics[m].name, p.n, p.base_mean, p.mean, p.lo, p.hi, pair_word(&p));
        }
}
