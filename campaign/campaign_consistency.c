/* Estimator consistency over a campaign's runs (campaign/campaign.h,
 * "Estimator consistency"): per method and component the bias, RMS error
 * and z, the share within 3 sigma with its Wilson interval, sigma over the
 * Cramer-Rao bound and the verdict; the text, Markdown and CSV tables. */
#include "campaign/campaign.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *campaign_verdict_name(campaign_verdict_t v)
{
    switch (v) {
    case CAMPAIGN_VERDICT_FEW_RUNS: return "too few runs";
    case CAMPAIGN_VERDICT_CONSISTENT: return "consistent";
    case CAMPAIGN_VERDICT_SIGMA_TOO_SMALL: return "sigma too small";
    case CAMPAIGN_VERDICT_TOO_CONSERVATIVE: return "too conservative";
    case CAMPAIGN_VERDICT_TAILS: return "too many beyond 3 sigma";
    default: return "no sigma";
    }
}

/* Regularized lower incomplete gamma P(a, x), a > 0, x >= 0: its series
 * below a + 1, else 1 - the continued fraction of Q (Lentz). */
static double gamma_p(double a, double x)
{
    if (x <= 0)
        return 0.0;
    double lg = lgamma(a);
    if (x < a + 1.0) {
        double ap = a, sum = 1.0 / a, del = sum;
        for (int n = 0; n < 1000 && fabs(del) > fabs(sum) * 1e-15; n++) {
            ap += 1.0;
            del *= x / ap;
            sum += del;
        }
        return sum * exp(-x + a * log(x) - lg);
    }
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 1000; i++) {
        double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (fabs(d) < tiny)
            d = tiny;
        c = b + an / c;
        if (fabs(c) < tiny)
            c = tiny;
        d = 1.0 / d;
        double del = d * c;
        h *= del;
        if (fabs(del - 1.0) < 1e-15)
            break;
    }
    return 1.0 - exp(-x + a * log(x) - lg) * h;
}

double campaign_chi2_quantile(double p, double k)
{
    if (!(p > 0 && p < 1 && k > 0))
        return NAN;
    /* the CDF P(k/2, x/2) is increasing: bisect, the upper end doubled until above p */
    double lo = 0, hi = k + 10.0 * sqrt(2.0 * k) + 10.0;
    while (gamma_p(k / 2, hi / 2) < p)
        hi *= 2;
    for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; i++) {
        double mid = 0.5 * (lo + hi);
        if (gamma_p(k / 2, mid / 2) < p)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

void campaign_wilson(long k, long n, double zq, double *lo, double *hi)
{
    if (n <= 0) {
        *lo = 0;
        *hi = 1;
        return;
    }
    double p = (double)k / (double)n, z2 = zq * zq, nn = (double)n;
    double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
    double half = zq / (1 + z2 / nn) * sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
    *lo = fmax(0.0, centre - half);
    *hi = fmin(1.0, centre + half);
    /* at the ends the interval reaches the end exactly */
    if (k == 0)
        *lo = 0;
    if (k == n)
        *hi = 1;
}

void campaign_consistency(const campaign_result_t *res, long n, int method, int comp, campaign_consistency_t *o)
{
    memset(o, 0, sizeof *o);
    o->method = method;
    o->comp = comp;
    double *eff = g_new(double, n > 0 ? n : 1);
    double se = 0, se2 = 0, sz2 = 0;
    for (long i = 0; i < n; i++) {
        if (!res[i].ok)
            continue;
        o->n_summary++;
        const campaign_est_t *e = &res[i].est[method];
        double err = e->err[comp], sig = e->sigma[comp], crb = e->crb[comp];
        if (!e->present || !isfinite(err) || !(isfinite(sig) && sig > 0))
            continue;
        double z = campaign_est_z(e, comp);
        o->n++;
        se += err;
        se2 += err * err;
        sz2 += z * z;
        o->n_within += fabs(z) <= CAMPAIGN_Z_LIMIT;
        if (isfinite(crb) && crb > 0) {
            eff[o->n_eff++] = sig / crb;
            o->n_below_crb += sig / crb < 1.0 - 1e-6;
        }
    }
    o->uninformative = o->n_summary - o->n;
    double nn = (double)o->n;
    o->bias = o->n ? se / nn : NAN;
    /* sample sd about the mean, n - 1 */
    o->bias_se = o->n > 1 ? sqrt(fmax(0.0, (se2 - se * se / nn) / (nn - 1)) / nn) : NAN;
    o->rms_err = o->n ? sqrt(se2 / nn) : NAN;
    o->rms_z = o->n ? sqrt(sz2 / nn) : NAN;
    /* sum z^2 / tau^2 is chi-square with n degrees when z ~ N(0, tau^2):
     * tau in [sqrt(S / chi2_0.975), sqrt(S / chi2_0.025)] */
    o->rms_z_lo = o->n ? sqrt(sz2 / campaign_chi2_quantile(0.975, nn)) : NAN;
    o->rms_z_hi = o->n ? sqrt(sz2 / campaign_chi2_quantile(0.025, nn)) : NAN;
    o->share = o->n ? (double)o->n_within / nn : NAN;
    campaign_wilson(o->n_within, o->n, 1.959963985, &o->share_lo, &o->share_hi);
    o->eff_median = campaign_quantile(eff, o->n_eff, 0.5);
    o->eff_min = campaign_quantile(eff, o->n_eff, 0.0);
    g_free(eff);
    if (o->n == 0)
        o->verdict = CAMPAIGN_VERDICT_NO_SIGMA;
    else if (o->n < CAMPAIGN_MIN_RUNS)
        o->verdict = CAMPAIGN_VERDICT_FEW_RUNS;
    else if (o->rms_z_lo > CAMPAIGN_RMS_Z_HI)
        o->verdict = CAMPAIGN_VERDICT_SIGMA_TOO_SMALL;
    else if (o->rms_z_hi < CAMPAIGN_RMS_Z_LO)
        o->verdict = CAMPAIGN_VERDICT_TOO_CONSERVATIVE;
    else if (o->share_hi < CAMPAIGN_SHARE_MIN)
        o->verdict = CAMPAIGN_VERDICT_TAILS;
    else
        o->verdict = CAMPAIGN_VERDICT_CONSISTENT;
}

/* v with prec decimals (sign: with its sign), or "n/a". */
static const char *num(char *buf, size_t n, double v, int prec, int sign)
{
    if (!isfinite(v))
        g_strlcpy(buf, "n/a", n);
    else
        g_snprintf(buf, n, sign ? "%+.*f" : "%.*f", prec, v);
    return buf;
}

void campaign_print_consistency(const campaign_result_t *res, long n, int markdown, FILE *out)
{
    static const char *const unit[CAMPAIGN_N_COMPS] = {"kg", "mm", "mm", "mm"};
    static const char *const label[CAMPAIGN_N_COMPS] = {"m0", "b0 x", "b0 y", "b0 z"};
    if (markdown)
        fprintf(out, "| method | component | n | uninformative | bias ± se | RMS error | RMS z (95 %%) | "
                     "share abs(z) <= 3 (95 %%) | sigma/CRB median | sigma/CRB min | verdict |\n"
                     "|---|---|---|---|---|---|---|---|---|---|---|\n");
    else
        fprintf(out,
                "estimator consistency (final estimates of every run with a summary; z = error / the method's own "
                "1 sigma, m0's in gamma;\n  RMS z interval: chi-square with n degrees, 95 %%, z taken as normal; share "
                "interval: Wilson 95 %%;\n  consistent: RMS z's interval meets [%.2f, %.2f] and the share's "
                "reaches %.0f %%; uninformative: no sigma)\n"
                "  %-9s %-5s %4s %6s %21s %9s %21s %24s %7s %7s  %s\n",
                CAMPAIGN_RMS_Z_LO, CAMPAIGN_RMS_Z_HI, CAMPAIGN_SHARE_MIN * 100, "method", "comp", "n", "uninf",
                "bias +- se", "RMS err", "RMS z [95 %]", "|z|<=3 [95 %]", "s/CRB md", "min", "verdict");
    for (int k = 0; k < CAMPAIGN_N_METHODS; k++)
        for (int i = 0; i < CAMPAIGN_N_COMPS; i++) {
            campaign_consistency_t c;
            campaign_consistency(res, n, k, i, &c);
            double s = i ? 1e3 : 1.0; /* b0 in mm */
            int p = i ? 2 : 1;
            char b[10][32], bias[64], rz[64], sh[64];
            g_snprintf(bias, sizeof bias, "%s %s %s %s", num(b[0], sizeof b[0], c.bias * s, p, 1),
                       markdown ? "±" : "+-", num(b[1], sizeof b[1], c.bias_se * s, p, 0), unit[i]);
            g_snprintf(rz, sizeof rz, "%s [%s, %s]", num(b[2], sizeof b[2], c.rms_z, 2, 0),
                       num(b[3], sizeof b[3], c.rms_z_lo, 2, 0), num(b[4], sizeof b[4], c.rms_z_hi, 2, 0));
            g_snprintf(sh, sizeof sh, "%s %% [%s, %s]", num(b[5], sizeof b[5], c.share * 100, 1, 0),
                       num(b[6], sizeof b[6], c.share_lo * 100, 1, 0), num(b[7], sizeof b[7], c.share_hi * 100, 1, 0));
            char rms[32], below[32] = "";
            g_snprintf(rms, sizeof rms, "%s %s", num(b[8], sizeof b[8], c.rms_err * s, p, 0), unit[i]);
            if (c.n_below_crb)
                g_snprintf(below, sizeof below, " (%ld < 1)", c.n_below_crb);
            char emed[16], emin[48];
            num(emed, sizeof emed, c.eff_median, 2, 0);
            num(b[9], sizeof b[9], c.eff_min, 2, 0);
            g_snprintf(emin, sizeof emin, "%s%s", b[9], below);
            if (markdown)
                fprintf(out, "| %s | %s | %ld | %ld | %s | %s | %s | %s | %s | %s | %s |\n", campaign_method_names[k],
                        label[i], c.n, c.uninformative, bias, rms, rz, sh, emed, emin,
                        campaign_verdict_name(c.verdict));
            else
                fprintf(out, "  %-9s %-5s %4ld %6ld %21s %9s %21s %24s %7s %7s  %s\n", campaign_method_names[k],
                        campaign_comp_names[i], c.n, c.uninformative, bias, rms, rz, sh, emed, emin,
                        campaign_verdict_name(c.verdict));
        }
}

/* %.9g, or empty for NaN */
static void csv_num(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, ",%.9g", v);
    else
        fputc(',', f);
}

void campaign_write_consistency_csv(const campaign_result_t *res, long n, FILE *out)
{
    fprintf(out, "method,component,unit,n_summary,n,uninformative,bias,bias_se,rms_err,rms_z,rms_z_lo95,rms_z_hi95,"
                 "n_within3,share_within3,share_lo95,share_hi95,n_crb,sigma_crb_median,sigma_crb_min,n_below_crb,"
                 "verdict\n");
    for (int k = 0; k < CAMPAIGN_N_METHODS; k++)
        for (int i = 0; i < CAMPAIGN_N_COMPS; i++) {
            campaign_consistency_t c;
            campaign_consistency(res, n, k, i, &c);
            fprintf(out, "%s,%s,%s,%ld,%ld,%ld", campaign_method_names[k], campaign_comp_names[i], i ? "m" : "kg",
                    c.n_summary, c.n, c.uninformative);
            csv_num(out, c.bias);
            csv_num(out, c.bias_se);
            csv_num(out, c.rms_err);
            csv_num(out, c.rms_z);
            csv_num(out, c.rms_z_lo);
            csv_num(out, c.rms_z_hi);
            fprintf(out, ",%ld", c.n_within);
            csv_num(out, c.share);
            csv_num(out, c.share_lo);
            csv_num(out, c.share_hi);
            fprintf(out, ",%ld", c.n_eff);
            csv_num(out, c.eff_median);
            csv_num(out, c.eff_min);
            fprintf(out, ",%ld,%s\n", c.n_below_crb, campaign_verdict_name(c.verdict));
        }
}

void campaign_write_estimates_csv(const campaign_result_t *res, long n, FILE *out)
{
    fprintf(out, "run,method,component,unit,err,sigma,crb,z,sigma_crb\n");
    for (long r = 0; r < n; r++) {
        if (!res[r].ok)
            continue;
        for (int k = 0; k < CAMPAIGN_N_METHODS; k++) {
            const campaign_est_t *e = &res[r].est[k];
            if (!e->present)
                continue;
            for (int i = 0; i < CAMPAIGN_N_COMPS; i++) {
                fprintf(out, "%ld,%s,%s,%s", r, campaign_method_names[k], campaign_comp_names[i], i ? "m" : "kg");
                csv_num(out, e->err[i]);
                csv_num(out, e->sigma[i]);
                csv_num(out, e->crb[i]);
                csv_num(out, campaign_est_z(e, i));
                csv_num(out, e->crb[i] > 0 ? e->sigma[i] / e->crb[i] : NAN);
                fputc('\n', out);
            }
        }
    }
}
