/* The per-run metrics of the arms' comparison (issue 18, hil-campaign's
 * [arm] sections; report_internal.h): each taken over [0, the headline
 * time] (report_headline_time(): the controller's verdict, else the end of
 * the log), so that a lockstep run repeats them to the last digit.
 *
 *   peak_dP_after_1s_m         largest true |Delta P| from t = 1 s on (the
 *                              start's transient excluded)
 *   carrier_angle_peak_deg,    the carrier's rotation from its first attitude
 *   carrier_angle_final_deg    (PLANT_TRUTH q_IB): the reaction the arm's
 *                              motion puts on the carrier
 *   effort_theta_dot_rad       integral of sum_i |theta_dot_i| dt (true rates)
 *   effort_tau_Nms             integral of sum_i |tau_i| dt (the torques the
 *                              plant applied: JOINT_TORQUE as held)
 *   capture_cost_dP_m_s,       the approach error integral: integral of the
 *   capture_cost_dPhi_rad_s    true |Delta P| and |Delta Phi| dt
 *   b0_err_at_m                per method, b0's error (x, y, z per time, flat)
 *                              at the --at times, beside m0_err_at_kg
 *
 * Integrals by the trapezoid rule between consecutive PLANT_TRUTH samples
 * (100 Hz). */
#include "report/report_internal.h"

#include <string.h>

void report_metrics_add_truth(report_t *r, double t, const hil_plant_truth_t *m)
{
    if (!r->have_q0) {
        memcpy(r->q0_IB, m->q_IB, sizeof r->q0_IB);
        r->have_q0 = 1;
    }
    hil_quat_t q0 = hil_quat_normalize(hil_quat_load(r->q0_IB)), q = hil_quat_normalize(hil_quat_load(m->q_IB));
    double ang = hil_v3_norm(hil_quat_log(hil_quat_mul(hil_quat_conj(q0), q))) * REPORT_RAD2DEG;
    double sd = 0, st = 0;
    for (int i = 0; i < 6; i++) {
        sd += fabs(m->theta_dot[i]);
        st += fabs(m->tau[i]);
    }
    double row[4] = {t, ang, sd, st};
    table_row(&r->perf, row);
}

/* Integral of column col of t over [0, until] (trapezoid), scaled; NaN without two rows. */
static double integral(const table_t *t, int col, double until, double scale)
{
    double s = 0;
    long n = 0;
    for (long i = 1; i < table_rows(t) && table_at(t, i, 0) <= until + 1e-9; i++) {
        double a = table_at(t, i - 1, col), b = table_at(t, i, col);
        if (isfinite(a) && isfinite(b)) {
            s += 0.5 * (a + b) * (table_at(t, i, 0) - table_at(t, i - 1, 0));
            n++;
        }
    }
    return n ? s * scale : NAN;
}

/* Largest |column col| of t over [from, until], scaled; NaN without a row. */
static double peak(const table_t *t, int col, double from, double until, double scale)
{
    double m = NAN;
    for (long i = 0; i < table_rows(t) && table_at(t, i, 0) <= until + 1e-9; i++)
        if (table_at(t, i, 0) >= from - 1e-9)
            m = max_finite(m, fabs(table_at(t, i, col)));
    return m * scale;
}

typedef struct metrics {
    double peak_dP, ang_peak, ang_final, eff_rate, eff_tau, cost_dP, cost_dPhi;
} metrics_t;

static void metrics_of(const report_t *r, metrics_t *m)
{
    double h = report_headline_time(r);
    m->peak_dP = peak(&r->fig7, 7, 1.0, h, 1e-3);
    m->ang_peak = peak(&r->perf, 1, 0.0, h, 1.0);
    long f = report_row_at(&r->perf, h);
    m->ang_final = f >= 0 ? table_at(&r->perf, f, 1) : NAN;
    m->eff_rate = integral(&r->perf, 2, h, 1.0);
    m->eff_tau = integral(&r->perf, 3, h, 1.0);
    m->cost_dP = integral(&r->fig7, 7, h, 1e-3);
    m->cost_dPhi = integral(&r->fig7, 8, h, 1.0 / REPORT_RAD2DEG);
}

static void jnum(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.9g", v);
    else
        fputs("null", f);
}

void report_metrics_json(const report_t *r, FILE *f)
{
    /* ---- issue 18's metrics (this block only; the rest is summary_json.c's) ---- */
    metrics_t m;
    metrics_of(r, &m);
    const struct {
        const char *key;
        double v;
    } kv[] = {{"peak_dP_after_1s_m", m.peak_dP},
              {"carrier_angle_peak_deg", m.ang_peak},
              {"carrier_angle_final_deg", m.ang_final},
              {"effort_theta_dot_rad", m.eff_rate},
              {"effort_tau_Nms", m.eff_tau},
              {"capture_cost_dP_m_s", m.cost_dP},
              {"capture_cost_dPhi_rad_s", m.cost_dPhi}};
    for (size_t i = 0; i < G_N_ELEMENTS(kv); i++) {
        fprintf(f, ",\n  \"%s\": ", kv[i].key);
        jnum(f, kv[i].v);
    }
    if (!r->n_times)
        return;
    /* b0's error per method at the --at times: x, y, z of each time in turn */
    fputs(",\n  \"b0_err_at_m\": {", f);
    int first = 1;
    for (int k = 0; k < N_METHODS; k++) {
        const table_t *e = &r->est[k];
        if (!table_rows(e))
            continue;
        fprintf(f, "%s\"%s\": [", first ? "" : ", ", report_method_name(k));
        first = 0;
        for (int i = 0; i < r->n_times; i++) {
            long j = report_row_at(e, r->times[i]); /* the last estimate at or before the time */
            for (int a = 0; a < 3; a++) {
                fputs(i || a ? ", " : "", f);
                jnum(f, j >= 0 ? table_at(e, j, EST_DB0 + a) * 1e-3 : NAN);
            }
        }
        fputc(']', f);
    }
    fputc('}', f);
}

void report_metrics_text(const report_t *r, FILE *out)
{
    /* ---- issue 18's metrics (this block only) ---- */
    if (!table_rows(&r->perf))
        return;
    metrics_t m;
    metrics_of(r, &m);
    fprintf(out, "arms' metrics (truth, up to the headline time):\n");
    const struct {
        const char *key;
        double v, scale;
        int prec;
    } kv[] = {{"peak_dP_after_1s_mm", m.peak_dP, 1e3, 3},
              {"carrier_angle_peak_deg", m.ang_peak, 1, 4},
              {"carrier_angle_final_deg", m.ang_final, 1, 4},
              {"effort_theta_dot_rad", m.eff_rate, 1, 4},
              {"effort_tau_Nms", m.eff_tau, 1, 3},
              {"capture_cost_dP_mm_s", m.cost_dP, 1e3, 2},
              {"capture_cost_dPhi_deg_s", m.cost_dPhi, REPORT_RAD2DEG, 3}};
    for (size_t i = 0; i < G_N_ELEMENTS(kv); i++) {
        char buf[32];
        fprintf(out, "  %s: %s\n", kv[i].key, fmt_num(buf, sizeof buf, kv[i].v * kv[i].scale, kv[i].prec, 0));
    }
}
