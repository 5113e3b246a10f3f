/* Run report core (report/report.h): the settings, the answers, and the
 * computations that several of the outputs share (report_internal.h). */
#include "report/report_internal.h"

#include "common/hil_clock.h"
#include "estimator/estimator.h"

#include <string.h>

void report_set_scene(report_t *r, const report_scene_t *scene) { r->scene = *scene; }

void report_set_truth(report_t *r, double m0, const double b0_B[3])
{
    r->scene.have_mass = 1;
    r->scene.m0 = m0;
    memcpy(r->scene.b0_B, b0_B, sizeof r->scene.b0_B);
}

void report_set_rtf(report_t *r, double rtf) { r->rtf = rtf; }

void report_set_sample_times(report_t *r, const double *t_s, int n)
{
    r->n_times = n < 0 ? 0 : (n > 8 ? 8 : n);
    memcpy(r->times, t_s, sizeof r->times[0] * (size_t)r->n_times);
}

void report_set_damage(report_t *r, int64_t offset, const char *reason)
{
    r->damage_offset = offset;
    g_free(r->damage_reason);
    r->damage_reason = g_strdup(reason);
}

void report_set_run_end(report_t *r, const char *reason, int status, const char *detail)
{
    g_free(r->end_reason);
    g_free(r->end_detail);
    r->end_reason = g_strdup(reason);
    r->end_detail = g_strdup(detail);
    r->end_status = status;
}

int report_run_failed(const report_t *r)
{
    /* the launcher's exit 0 (captured, duration, finished) and 130 (stopped by the user) are no fault */
    return r->end_reason && r->end_status != 0 && r->end_status != 130;
}

double report_com_drift(const report_t *r) { return r->com_drift; }
double report_max_linear_momentum(const report_t *r) { return r->p_lin_max; }
double report_angular_momentum_drift(const report_t *r) { return r->h_drift; }
int report_captured(const report_t *r) { return r->captured; }
double report_capture_time(const report_t *r) { return r->capture_time; }
double report_headline_time(const report_t *r)
{
    if (r->captured)
        return r->capture_time;
    if (r->aborted)
        return r->abort_time;
    return INFINITY;
}
long report_row_at(const table_t *t, double time)
{
    long i = table_rows(t) - 1;
    while (i >= 0 && !(table_at(t, i, 0) <= time + 1e-9))
        i--;
    return i;
}
/* Column col of t's row at time (scaled), NaN without one. */
static double value_at(const table_t *t, double time, int col, double scale)
{
    long i = report_row_at(t, time);
    return i >= 0 ? table_at(t, i, col) * scale : NAN;
}
double report_final_dP(const report_t *r) { return value_at(&r->fig7, report_headline_time(r), 7, 1e-3); }
double report_final_dPhi(const report_t *r)
{
    return value_at(&r->fig7, report_headline_time(r), 8, 1.0 / REPORT_RAD2DEG);
}
/* The figure HIL_VERDICT_AFTER_S past the verdict: NaN without a verdict,
 * or when the log ends before (a run stopped from outside). */
static double after_value(const report_t *r, int col, double scale)
{
    double t = report_headline_time(r) + HIL_VERDICT_AFTER_S;
    long n = table_rows(&r->fig7);
    if (!isfinite(t) || !n || table_at(&r->fig7, n - 1, 0) < t - 1e-9)
        return NAN;
    return value_at(&r->fig7, t, col, scale);
}
double report_after_dP(const report_t *r) { return after_value(r, 7, 1e-3); }
double report_after_dPhi(const report_t *r) { return after_value(r, 8, 1.0 / REPORT_RAD2DEG); }
double report_final_m0(const report_t *r, int method)
{
    if (method < 0 || method >= N_METHODS)
        return NAN;
    return value_at(&r->est[method], report_headline_time(r), 10, 1.0);
}

double report_true_m0(const report_t *r)
{
    if (!r->scene.have_mass)
        return NAN;
    double t = report_headline_time(r);
    return hil_scn_m0_at(r->scene.m0, &r->scene.mass_change, isfinite(t) ? t : report_sim_seconds(r));
}

const char *report_method_name(int k)
{
    static const char *const names[] = {"paper", "rls", "integral"};
    static const char *const other[] = {"method3", "method4", "method5", "method6", "method7"};
    return k < 3 ? names[k] : other[k - 3];
}

/* Settling time of method k's estimate: the first time after which m0 stays
 * within 1 % and every b0 axis within 5 mm of its final value. NaN if none. */
double report_settle_time(const table_t *e, double t)
{
    long f = report_row_at(e, t);
    if (f < 0)
        return NAN;
    double m_f = table_at(e, f, 1), b_f[3] = {table_at(e, f, 2), table_at(e, f, 3), table_at(e, f, 4)};
    double m0_f = table_at(e, f, 10);
    long i = f;
    while (i > 0) {
        long j = i - 1;
        int in = fabs(table_at(e, j, 1) - m_f) <= 0.01 * fabs(m0_f);
        for (int a = 0; a < 3; a++)
            in = in && fabs(table_at(e, j, 2 + a) - b_f[a]) <= 5.0;
        if (!in)
            break;
        i = j;
    }
    return table_at(e, i, 0);
}

void report_est_check(const table_t *e, double t, report_est_check_t *c)
{
    long f = report_row_at(e, t);
    for (int i = 0; i < 4; i++) {
        int a = i - 1;
        c->err[i] = f >= 0 ? table_at(e, f, i ? EST_DB0 + a : EST_DM0) : NAN;
        c->sigma[i] = f >= 0 ? table_at(e, f, i ? EST_SIG_B0 + a : EST_SIG_M0) : NAN;
        c->crb[i] = f >= 0 ? table_at(e, f, i ? EST_CRB_B0 + a : EST_CRB_M0) : NAN;
        c->eff[i] = c->sigma[i] / c->crb[i];
        c->z[i] = c->err[i] / c->sigma[i];
    }
    if (f >= 0 && isfinite(c->z[0])) { /* m0 in gamma, where it is Gaussian (a log without sigma_gamma: as is) */
        double m0 = table_at(e, f, EST_M0);
        double zg = est_m0_z(table_at(e, f, EST_GAMMA), table_at(e, f, EST_SIG_GAMMA), m0, m0 - c->err[0]);
        if (isfinite(zg))
            c->z[0] = zg;
    }
}

/* "INCONSISTENT" when some |z| > 3 (the truth outside the 3 sigma band),
 * else "no sigma" when a component has no z, else "consistent". */
const char *report_est_verdict(const report_est_check_t *c)
{
    int missing = 0;
    for (int i = 0; i < 4; i++) {
        if (isfinite(c->z[i]) && fabs(c->z[i]) > Z_LIMIT)
            return "INCONSISTENT";
        missing |= !isfinite(c->z[i]);
    }
    return missing ? "no sigma" : "consistent";
}
int64_t report_total_rejects(const report_t *r)
{
    int64_t n = 0;
    GHashTableIter it;
    gpointer key, val;
    g_hash_table_iter_init(&it, r->procs);
    while (g_hash_table_iter_next(&it, &key, &val)) {
        const proc_stats_t *s = val;
        for (int k = 0; k < s->n_rejects; k++)
            n += s->rejects[k];
    }
    return n;
}

double report_sim_seconds(const report_t *r) { return r->have_t0 ? (double)(r->t_last - r->t0) * 1e-6 : 0.0; }

static gint str_cmp(gconstpointer a, gconstpointer b) { return strcmp(*(char *const *)a, *(char *const *)b); }

GPtrArray *report_sorted_procs(const report_t *r)
{
    GPtrArray *names = g_ptr_array_new();
    GHashTableIter it;
    gpointer key, val;
    g_hash_table_iter_init(&it, r->procs);
    while (g_hash_table_iter_next(&it, &key, &val))
        g_ptr_array_add(names, key);
    g_ptr_array_sort(names, str_cmp);
    return names;
}

const char *report_proc_state_name(int state)
{
    static const char *const states[] = {"starting", "running", "safe", "stopping", "error"};
    return state >= 0 && state < (int)G_N_ELEMENTS(states) ? states[state] : "?";
}

int64_t report_proc_rejects(const proc_stats_t *s)
{
    int64_t rej = 0;
    for (int k = 0; k < s->n_rejects; k++)
        rej += s->rejects[k];
    return rej;
}
