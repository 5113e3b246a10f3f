/* The camera chain's measured noise (tools/chainnoise.h). */
#include "tools/chainnoise.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Largest PLANT_TRUTH gap interpolated across (10 ms apart at 100 Hz):
 * hil-report's for its camera error. */
#define TRUTH_GAP_US 50000

/* E and the target body T: G = T T_TG is composed after interpolation (G
 * turns with T about T's centroid, which moves along a straight line). */
typedef struct truth {
    int64_t utime;
    hil_xform_t T_IE, T_IT;
} truth_t;

typedef struct cam {
    int64_t utime;
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
} cam_t;

struct chainnoise_run {
    chainnoise_frames_t fr;
    GArray *truth; /* truth_t, utime increasing */
    GArray *cams;  /* cam_t, as they came */
    long cam_not_ok, cam_bad;
};

chainnoise_run_t *chainnoise_run_create(const chainnoise_frames_t *frames)
{
    chainnoise_run_t *r = g_new0(chainnoise_run_t, 1);
    r->fr = *frames;
    r->truth = g_array_new(FALSE, FALSE, sizeof(truth_t));
    r->cams = g_array_new(FALSE, FALSE, sizeof(cam_t));
    return r;
}

void chainnoise_run_destroy(chainnoise_run_t *r)
{
    if (!r)
        return;
    g_array_free(r->truth, TRUE);
    g_array_free(r->cams, TRUE);
    g_free(r);
}

static hil_xform_t xform_of(const double p[3], const double q[4])
{
    return hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat_load(q))), hil_v3_load(p));
}

void chainnoise_run_add_truth(chainnoise_run_t *r, const hil_plant_truth_t *m)
{
    if (!hil_finite_n(m->pe_I, 3) || !hil_finite_n(m->q_IE, 4) || !hil_finite_n(m->rt_I, 3) ||
        !hil_finite_n(m->q_IT, 4))
        return;
    if (r->truth->len && m->utime <= g_array_index(r->truth, truth_t, r->truth->len - 1).utime)
        return;
    truth_t s = {m->utime, xform_of(m->pe_I, m->q_IE), xform_of(m->rt_I, m->q_IT)};
    g_array_append_val(r->truth, s);
}

void chainnoise_run_add_camera(chainnoise_run_t *r, const hil_camera_pose_t *m)
{
    if (m->status != HIL_CAMERA_POSE_T_STATUS_OK) {
        r->cam_not_ok++;
        return;
    }
    cam_t c = {m->utime, hil_v3_load(m->p_CM), hil_quat_load(m->q_CM)};
    g_array_append_val(r->cams, c);
}

static gint cam_cmp(gconstpointer a, gconstpointer b)
{
    int64_t x = ((const cam_t *)a)->utime, y = ((const cam_t *)b)->utime;
    return x < y ? -1 : x > y;
}

/* Index of the last truth sample with utime <= t, or -1. */
static long truth_at(const GArray *a, int64_t t)
{
    const truth_t *s = (const truth_t *)(const void *)a->data;
    if (!a->len || s[0].utime > t)
        return -1;
    long lo = 0, hi = (long)a->len - 1;
    while (lo < hi) {
        long mid = lo + (hi - lo + 1) / 2;
        if (s[mid].utime <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* x0 to x1 at w in [0, 1]: the position linearly, the rotation along the great arc. */
static hil_xform_t xform_lerp(hil_xform_t x0, hil_xform_t x1, double w)
{
    hil_quat_t q0 = hil_mat3_to_quat(x0.R), q1 = hil_mat3_to_quat(x1.R);
    hil_vec3_t phi = hil_quat_log(hil_quat_mul(hil_quat_conj(q0), q1));
    hil_quat_t q = hil_quat_normalize(hil_quat_mul(q0, hil_quat_exp(hil_v3_scale(phi, w))));
    return hil_xform(hil_quat_to_mat3(q), hil_v3_add(x0.p, hil_v3_scale(hil_v3_sub(x1.p, x0.p), w)));
}

/* The true T_IE, T_IT at t: 0, or -1 without two samples within the gap around t. */
static int truth_interp(const GArray *a, int64_t t, hil_xform_t *T_IE, hil_xform_t *T_IT)
{
    long i = truth_at(a, t);
    if (i < 0)
        return -1;
    const truth_t *s0 = &g_array_index(a, truth_t, i);
    if (s0->utime == t) {
        *T_IE = s0->T_IE;
        *T_IT = s0->T_IT;
        return 0;
    }
    if ((guint)i + 1 >= a->len)
        return -1;
    const truth_t *s1 = s0 + 1;
    if (s1->utime - s0->utime > TRUTH_GAP_US)
        return -1;
    double w = (double)(t - s0->utime) / (double)(s1->utime - s0->utime);
    *T_IE = xform_lerp(s0->T_IE, s1->T_IE, w);
    *T_IT = xform_lerp(s0->T_IT, s1->T_IT, w);
    return 0;
}

GArray *chainnoise_run_pairs(chainnoise_run_t *r, double from_s, double to_s, chainnoise_counts_t *counts)
{
    chainnoise_counts_t c = {0};
    c.cam_ok = (long)r->cams->len;
    c.cam_not_ok = r->cam_not_ok;
    GArray *out = g_array_new(FALSE, FALSE, sizeof(chainnoise_pair_t));
    g_array_sort(r->cams, cam_cmp);
    int64_t t0 = r->truth->len ? g_array_index(r->truth, truth_t, 0).utime : 0;
    const chainnoise_frames_t *fr = &r->fr;
    hil_xform_t T_CE = hil_xform_inverse(fr->T_EC), T_MG = hil_xform_inverse(fr->T_GM);
    int64_t last = INT64_MIN;
    for (guint k = 0; k < r->cams->len; k++) {
        const cam_t *m = &g_array_index(r->cams, cam_t, k);
        hil_xform_t T_IE, T_IT;
        double qn = hil_quat_norm(m->q_CM);
        if (m->utime == last || !hil_v3_isfinite(m->p_CM) || !(qn > 0.5) || !isfinite(qn) ||
            truth_interp(r->truth, m->utime, &T_IE, &T_IT) != 0) {
            c.no_truth++;
            continue;
        }
        last = m->utime;
        chainnoise_pair_t p;
        p.t_s = (double)(m->utime - t0) * 1e-6;
        if (!(p.t_s >= from_s && p.t_s <= to_s)) {
            c.outside++;
            continue;
        }
        hil_xform_t T_EG = hil_xform_mul(hil_xform_inverse(T_IE), hil_xform_mul(T_IT, fr->T_TG));
        hil_xform_t T_CM = hil_xform_mul(hil_xform_mul(T_CE, T_EG), fr->T_GM);
        hil_xform_t T_CM_meas = hil_xform(hil_quat_to_mat3(hil_quat_normalize(m->q_CM)), m->p_CM);
        hil_xform_t T_EG_meas = hil_xform_mul(hil_xform_mul(fr->T_EC, T_CM_meas), T_MG);
        hil_vec3_t dP = hil_m3_mul_v(T_IE.R, T_EG.p); /* Eq. 28: p_IG - p_IE */
        hil_vec3_t dP_meas = hil_m3_mul_v(T_IE.R, T_EG_meas.p);
        hil_v3_store(hil_v3_sub(m->p_CM, T_CM.p), p.e_C);
        hil_v3_store(hil_v3_sub(dP_meas, dP), p.e_I);
        hil_v3_store(dP, p.dP_I);
        g_array_append_val(out, p);
    }
    c.pairs = (long)out->len;
    if (counts)
        *counts = c;
    return out;
}

/* ---- statistics ------------------------------------------------------------- */

double chainnoise_tau(double rho, double dt_s)
{
    if (!(rho > 0.0))
        return 0.0;
    if (rho >= 1.0)
        return INFINITY;
    return -dt_s / log(rho);
}

static gint dbl_cmp(gconstpointer a, gconstpointer b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Sample j of a run's pairs on axis a (0-2 e_C, 3-5 e_I). */
static double val(const GArray *run, guint j, int a)
{
    const chainnoise_pair_t *p = &g_array_index(run, chainnoise_pair_t, j);
    return a < 3 ? p->e_C[a] : p->e_I[a - 3];
}

/* Samples j-1 and j of a run are one camera period apart. */
static int is_lag(const GArray *run, guint j, double dt)
{
    double d = g_array_index(run, chainnoise_pair_t, j).t_s - g_array_index(run, chainnoise_pair_t, j - 1).t_s;
    return fabs(d - dt) <= 0.5 * dt;
}

/* Sums over the runs of one axis, about the mean m. */
typedef struct sums {
    long n, n_lag;
    double sum, c0, c1; /* sum; sums of squares and of lag-1 products of the deviations */
} sums_t;

static void axis_sums(GArray *const *runs, int n_runs, int a, double m, double dt, sums_t *s)
{
    for (int r = 0; r < n_runs; r++) {
        const GArray *run = runs[r];
        for (guint j = 0; j < run->len; j++) {
            double d = val(run, j, a) - m;
            s->n++;
            s->sum += d + m;
            s->c0 += d * d;
            if (j > 0 && is_lag(run, j, dt)) {
                s->n_lag++;
                s->c1 += d * (val(run, j - 1, a) - m);
            }
        }
    }
}

/* Lag-1 autocorrelation of the AR(1) residual w_j = d_j - rho d_(j-1) over
 * three consecutive frames one period apart, within runs. */
static double white_rho(GArray *const *runs, int n_runs, const int *axes, int n_axes, const double *m, double rho,
                        double dt, long *n_out)
{
    double sw = 0, sww = 0, sw1 = 0;
    long n = 0;
    /* two passes: the residual's mean, then its variance and lag-1 product */
    for (int pass = 0; pass < 2; pass++) {
        double mw = n ? sw / (double)n : 0.0;
        n = 0;
        sw = sww = sw1 = 0;
        for (int k = 0; k < n_axes; k++) {
            int a = axes[k];
            for (int r = 0; r < n_runs; r++) {
                const GArray *run = runs[r];
                for (guint j = 2; j < run->len; j++) {
                    if (!is_lag(run, j, dt) || !is_lag(run, j - 1, dt))
                        continue;
                    double d0 = val(run, j, a) - m[k], d1 = val(run, j - 1, a) - m[k], d2 = val(run, j - 2, a) - m[k];
                    double w0 = d0 - rho * d1 - mw, w1 = d1 - rho * d2 - mw;
                    n++;
                    sw += w0 + mw;
                    sww += w0 * w0;
                    sw1 += w0 * w1;
                }
            }
        }
    }
    *n_out = n;
    return n > 1 && sww > 0.0 ? sw1 / sww : NAN;
}

/* The derived quantities of an axis from n, n_lag, the mean, the variance
 * var (divided by n - 1), and the mean square c0 and lag-1 autocovariance
 * c1 of the deviations. */
static void axis_finish(chainnoise_axis_t *x, long n, long n_lag, double mean, double var, double c0, double c1,
                        double dt)
{
    x->n = n;
    x->n_lag = n_lag;
    x->bias = mean;
    x->std = sqrt(var);
    x->rho = c0 > 0.0 && n_lag > 0 ? c1 / c0 : NAN;
    double rc = fmin(fmax(x->rho, -0.999999), 0.999999); /* for the standard errors */
    x->tau_s = chainnoise_tau(x->rho, dt);
    x->n_eff = (double)n * (1.0 - rc) / (1.0 + rc);
    x->se_bias = x->std / sqrt(x->n_eff);
    x->se_std = x->std * sqrt((1.0 + rc * rc) / (2.0 * (double)n * (1.0 - rc * rc)));
    x->se_rho = n_lag > 0 ? sqrt((1.0 - rc * rc) / (double)n_lag) : NAN;
    x->se_tau = x->rho > 0.0 && x->rho < 1.0 ? dt * x->se_rho / (x->rho * log(x->rho) * log(x->rho)) : NAN;
    x->tau_lo_s = chainnoise_tau(x->rho - 1.96 * x->se_rho, dt);
    x->tau_hi_s = chainnoise_tau(x->rho + 1.96 * x->se_rho, dt);
}

int chainnoise_stats(GArray *const *runs, int n_runs, chainnoise_stats_t *out)
{
    memset(out, 0, sizeof *out);
    out->n_runs = n_runs;
    GArray *dts = g_array_new(FALSE, FALSE, sizeof(double));
    for (int r = 0; r < n_runs; r++) {
        out->n += (long)runs[r]->len;
        for (guint j = 1; j < runs[r]->len; j++) {
            double d =
                g_array_index(runs[r], chainnoise_pair_t, j).t_s - g_array_index(runs[r], chainnoise_pair_t, j - 1).t_s;
            if (d > 0.0)
                g_array_append_val(dts, d);
        }
    }
    if (out->n < 3 || !dts->len) {
        g_array_free(dts, TRUE);
        return -1;
    }
    g_array_sort(dts, dbl_cmp);
    guint h = dts->len / 2;
    out->dt_s = dts->len % 2 ? g_array_index(dts, double, h)
                             : 0.5 * (g_array_index(dts, double, h - 1) + g_array_index(dts, double, h));
    g_array_free(dts, TRUE);
    double dt = out->dt_s;

    double m[CHAINNOISE_NAXES];
    sums_t s[CHAINNOISE_NAXES];
    for (int a = 0; a < CHAINNOISE_NAXES; a++) {
        sums_t first = {0};
        axis_sums(runs, n_runs, a, 0.0, dt, &first);
        m[a] = first.sum / (double)first.n;
        memset(&s[a], 0, sizeof s[a]);
        axis_sums(runs, n_runs, a, m[a], dt, &s[a]); /* about the mean: no cancellation */
    }
    if (!s[0].n_lag)
        return -1;
    for (int a = 0; a < CHAINNOISE_NAXES; a++) {
        chainnoise_axis_t *x = &out->axis[a];
        axis_finish(x, s[a].n, s[a].n_lag, m[a], s[a].c0 / (double)(s[a].n - 1), s[a].c0 / (double)s[a].n,
                    s[a].c1 / (double)s[a].n_lag, dt);
        x->white_rho = white_rho(runs, n_runs, &a, 1, &m[a], x->rho, dt, &x->n_white);
    }
    /* Pooled isotropic in I: the mean of the three variances and lag-1 autocovariances. */
    double var = 0, c0 = 0, c1 = 0, mb = 0;
    for (int a = 3; a < 6; a++) {
        var += out->axis[a].std * out->axis[a].std / 3.0;
        c0 += s[a].c0 / (double)s[a].n / 3.0;
        c1 += s[a].c1 / (double)s[a].n_lag / 3.0;
        mb += m[a] / 3.0;
    }
    chainnoise_axis_t *iso = &out->iso;
    axis_finish(iso, 3 * s[3].n, 3 * s[3].n_lag, mb, var, c0, c1, dt);
    static const int kI[3] = {3, 4, 5};
    iso->white_rho = white_rho(runs, n_runs, kI, 3, &m[3], iso->rho, dt, &iso->n_white);
    return 0;
}

/* ---- the estimator's config ------------------------------------------------------ */

const char *chainnoise_format(char buf[G_ASCII_DTOSTR_BUF_SIZE], double v)
{
    return g_ascii_formatd(buf, G_ASCII_DTOSTR_BUF_SIZE, "%.3g", v);
}

#define TAU_COMMENT                                                                                                    \
    "# s, first-order Gauss-Markov correlation time of the camera error; 0 = white, the paper's assumption"

static GQuark apply_quark(void) { return g_quark_from_static_string("chainnoise-apply"); }

/* The key of an INI line "  key = value" into key (at most n - 1 bytes),
 * and the offset of its value; -1 for a comment, group or other line. */
static long line_key(const char *line, size_t len, char *key, size_t n)
{
    size_t i = 0;
    while (i < len && (line[i] == ' ' || line[i] == '\t'))
        i++;
    if (i == len || line[i] == '#' || line[i] == '[')
        return -1;
    const char *eq = memchr(line + i, '=', len - i);
    if (!eq)
        return -1;
    size_t e = (size_t)(eq - line), k = e;
    while (k > i && (line[k - 1] == ' ' || line[k - 1] == '\t'))
        k--;
    if (k - i >= n)
        return -1;
    memcpy(key, line + i, k - i);
    key[k - i] = '\0';
    e++;
    while (e < len && (line[e] == ' ' || line[e] == '\t'))
        e++;
    return (long)e;
}

/* The group name of a "[name]" line into name; 0, or -1 for another line. */
static int line_group(const char *line, size_t len, char *name, size_t n)
{
    size_t i = 0;
    while (i < len && (line[i] == ' ' || line[i] == '\t'))
        i++;
    if (i == len || line[i] != '[')
        return -1;
    const char *close = memchr(line + i, ']', len - i);
    if (!close || (size_t)(close - line) - i - 1 >= n)
        return -1;
    size_t k = (size_t)(close - line) - i - 1;
    memcpy(name, line + i + 1, k);
    name[k] = '\0';
    return 0;
}

char *chainnoise_apply_ini(const char *text, double sigma_m, double tau_s, int *inserted, GError **err)
{
    char vs[G_ASCII_DTOSTR_BUF_SIZE], vt[G_ASCII_DTOSTR_BUF_SIZE];
    chainnoise_format(vs, sigma_m);
    chainnoise_format(vt, tau_s);
    GString *o = g_string_sized_new(strlen(text) + 256);
    int in_est = 0, seen_group = 0, n_sigma = 0, n_tau = 0;
    gssize sigma_end = -1; /* in o: just after the sigma_camera line */
    int sigma_last = 0;    /* that line ends the text, unterminated */
    const char *eol_style = "\n";
    for (const char *p = text; *p;) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p) : strlen(p); /* without the '\n' */
        size_t body = len > 0 && p[len - 1] == '\r' ? len - 1 : len;
        char name[128];
        if (line_group(p, body, name, sizeof name) == 0) {
            in_est = strcmp(name, "estimator") == 0;
            seen_group |= in_est;
        }
        long v = in_est ? line_key(p, body, name, sizeof name) : -1;
        int is_sigma = v >= 0 && strcmp(name, "sigma_camera") == 0;
        int is_tau = v >= 0 && strcmp(name, "tau_camera") == 0;
        if (is_sigma || is_tau) {
            n_sigma += is_sigma;
            n_tau += is_tau;
            g_string_append_len(o, p, (gssize)v);
            g_string_append(o, is_sigma ? vs : vt);
            g_string_append_len(o, p + body, (gssize)(len - body)); /* the '\r' of CRLF */
            if (nl)
                g_string_append_c(o, '\n');
            if (is_sigma) {
                sigma_end = (gssize)o->len;
                eol_style = len > body ? "\r\n" : "\n";
                sigma_last = !nl;
            }
        } else {
            g_string_append_len(o, p, (gssize)(nl ? len + 1 : len));
        }
        p = nl ? nl + 1 : p + len;
    }
    const char *why = !seen_group   ? "no [estimator] group"
                      : !n_sigma    ? "no sigma_camera in [estimator]"
                      : n_sigma > 1 ? "sigma_camera twice in [estimator]"
                      : n_tau > 1   ? "tau_camera twice in [estimator]"
                                    : NULL;
    if (why) {
        g_set_error(err, apply_quark(), 1, "%s", why);
        g_string_free(o, TRUE);
        return NULL;
    }
    if (inserted)
        *inserted = !n_tau;
    if (!n_tau) {
        char *ins = g_strdup_printf("%s%s%stau_camera = %s%s", sigma_last ? eol_style : "", TAU_COMMENT, eol_style, vt,
                                    sigma_last ? "" : eol_style);
        g_string_insert(o, sigma_end, ins);
        g_free(ins);
    }
    return g_string_free(o, FALSE);
}
