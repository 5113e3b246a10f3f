/* The summary as one JSON object (report_write_json, summary.json). */
#include "report/report_internal.h"

#include "common/hil_node.h"

/* JSON numbers: non-finite values are null. */
static void jnum(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.9g", v);
    else
        fputs("null", f);
}
static void jstr(FILE *f, const char *s)
{
    fputc('"', f);
    for (; s && *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

/* "key": {"method": value, ...} over the methods present; col < 0: settle time. */
static void jmethods(FILE *f, const report_t *r, const char *key, int col, double scale, int vec)
{
    fprintf(f, ",\n  ");
    jstr(f, key);
    fputs(": {", f);
    int first = 1;
    for (int k = 0; k < N_METHODS; k++) {
        long n = report_row_at(&r->est[k], report_headline_time(r)); /* the headline row */
        if (n < 0)
            continue;
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, report_method_name(k));
        fputs(": ", f);
        if (col < 0) {
            jnum(f, report_settle_time(&r->est[k], report_headline_time(r)));
        } else if (vec) {
            fputc('[', f);
            for (int a = 0; a < 3; a++) {
                fputs(a ? ", " : "", f);
                jnum(f, table_at(&r->est[k], n, col + a) * scale);
            }
            fputc(']', f);
        } else {
            jnum(f, table_at(&r->est[k], n, col) * scale);
        }
    }
    fputc('}', f);
}

/* "key": {"method": z or efficiency, ...}: which 0 z, 1 sigma / CRB; of m0,
 * or (vec) of b0 per axis. */
static void jchecks(FILE *f, const report_t *r, const char *key, int which, int vec)
{
    fprintf(f, ",\n  ");
    jstr(f, key);
    fputs(": {", f);
    int first = 1;
    for (int k = 0; k < N_METHODS; k++) {
        if (!table_rows(&r->est[k]))
            continue;
        report_est_check_t c;
        report_est_check(&r->est[k], report_headline_time(r), &c);
        const double *v = which ? c.eff : c.z;
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, report_method_name(k));
        fputs(": ", f);
        if (vec) {
            fputc('[', f);
            for (int a = 1; a < 4; a++) {
                fputs(a > 1 ? ", " : "", f);
                jnum(f, v[a]);
            }
            fputc(']', f);
        } else {
            jnum(f, v[0]);
        }
    }
    fputc('}', f);
}

void report_write_json(const report_t *r, FILE *f)
{
    fprintf(f, "{\n  \"captured\": %s", r->captured ? "true" : "false");
    fputs(",\n  \"capture_time_s\": ", f);
    jnum(f, r->capture_time);
    fputs(",\n  \"aborted\": ", f);
    fputs(r->aborted ? "true" : "false", f);
    fputs(",\n  \"final_dP_m\": ", f);
    jnum(f, report_final_dP(r));
    fputs(",\n  \"final_dPhi_deg\": ", f);
    jnum(f, report_final_dPhi(r) * REPORT_RAD2DEG);
    fputs(",\n  \"headline_time_s\": ", f); /* where the final figures are taken */
    jnum(f, isfinite(report_headline_time(r)) ? report_headline_time(r) : report_sim_seconds(r));
    fputs(",\n  \"after_verdict_dP_m\": ", f);
    jnum(f, report_after_dP(r));
    fputs(",\n  \"after_verdict_dPhi_deg\": ", f);
    jnum(f, report_after_dPhi(r) * REPORT_RAD2DEG);
    fputs(",\n  \"m0_true_kg\": ", f);
    jnum(f, report_true_m0(r)); /* at the headline time */
    fputs(",\n  \"b0_true_m\": ", f);
    if (r->scene.have_mass)
        fprintf(f, "[%.9g, %.9g, %.9g]", r->scene.b0_B[0], r->scene.b0_B[1], r->scene.b0_B[2]);
    else
        fputs("null", f);
    jmethods(f, r, "m0_est_kg", 10, 1.0, 0);
    jmethods(f, r, "b0_err_m", 2, 1e-3, 1);
    jmethods(f, r, "sigma_m0_kg", 5, 1.0, 0);
    jmethods(f, r, "sigma_b0_m", 6, 1e-3, 1);
    jmethods(f, r, "settle_time_s", -1, 1.0, 0);
    jmethods(f, r, "crb_m0_kg", EST_CRB_M0, 1.0, 0);
    jmethods(f, r, "crb_b0_m", EST_CRB_B0, 1e-3, 1);
    jchecks(f, r, "z_m0", 0, 0);
    jchecks(f, r, "z_b0", 0, 1);
    jchecks(f, r, "efficiency_m0", 1, 0);
    jchecks(f, r, "efficiency_b0", 1, 1);
    fputs(",\n  \"consistency\": {", f);
    for (int k = 0, first = 1; k < N_METHODS; k++) {
        if (!table_rows(&r->est[k]))
            continue;
        report_est_check_t c;
        report_est_check(&r->est[k], report_headline_time(r), &c);
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, report_method_name(k));
        fputs(": ", f);
        jstr(f, report_est_verdict(&c));
    }
    fputc('}', f);
    if (r->n_times) {
        fputs(",\n  \"times_s\": [", f);
        for (int i = 0; i < r->n_times; i++) {
            fputs(i ? ", " : "", f);
            jnum(f, r->times[i]);
        }
        fputs("],\n  \"m0_err_at_kg\": {", f);
        int first = 1;
        for (int k = 0; k < N_METHODS; k++) {
            const table_t *e = &r->est[k];
            long n = table_rows(e);
            if (!n)
                continue;
            fputs(first ? "" : ", ", f);
            first = 0;
            jstr(f, report_method_name(k));
            fputs(": [", f);
            for (int i = 0; i < r->n_times; i++) {
                /* the last estimate at or before the time */
                double v = NAN;
                for (long j = 0; j < n && table_at(e, j, 0) <= r->times[i] + 1e-9; j++)
                    v = table_at(e, j, 1);
                fputs(i ? ", " : "", f);
                jnum(f, v);
            }
            fputc(']', f);
        }
        fputc('}', f);
    }
    report_metrics_json(r, f); /* issue 18's metrics: report_metrics.c */
    fputs(",\n  \"method_in_use\": ", f);
    if (r->method_in_use >= 0)
        jstr(f, report_method_name(r->method_in_use));
    else
        fputs("null", f);
    fputs(",\n  \"sim_s\": ", f);
    jnum(f, report_sim_seconds(r));
    fputs(",\n  \"rtf\": ", f);
    jnum(f, r->rtf);
    fprintf(f, ",\n  \"rejects\": %" G_GINT64_FORMAT ",\n  \"faults\": %ld", report_total_rejects(r), r->rig_faults);
    fputs(",\n  \"camera_pos_err_rms_mm\": ", f);
    jnum(f, table_rows(&r->cam)
                ? sqrt(pow(col_rms(&r->cam, 1), 2) + pow(col_rms(&r->cam, 2), 2) + pow(col_rms(&r->cam, 3), 2))
                : NAN);
    fputs(",\n  \"rig_equivalence_err_max_mm\": ", f);
    jnum(f, col_max_abs(&r->rig, 1));
    report_budget_json(r, f);
    fputs(",\n  \"com_drift_m\": ", f);
    jnum(f, r->com_drift);
    fputs(",\n  \"run_end\": ", f);
    if (r->end_reason) {
        fputs("{\"reason\": ", f);
        jstr(f, r->end_reason);
        fprintf(f, ", \"status\": %d, \"failed\": %s, \"detail\": ", r->end_status,
                report_run_failed(r) ? "true" : "false");
        jstr(f, r->end_detail ? r->end_detail : "");
        fputc('}', f);
    } else {
        fputs("null", f);
    }
    fputs(",\n  \"log_damaged_at\": ", f);
    if (r->damage_offset >= 0)
        fprintf(f, "%" G_GINT64_FORMAT, r->damage_offset);
    else
        fputs("null", f);
    fputs(",\n  \"processes\": {", f);
    GPtrArray *names = report_sorted_procs(r);
    for (unsigned i = 0; i < names->len; i++) {
        const proc_stats_t *s = g_hash_table_lookup(r->procs, g_ptr_array_index(names, i));
        int64_t rej = report_proc_rejects(s);
        fputs(i ? ", " : "", f);
        jstr(f, s->name);
        fprintf(f, ": {\"state\": ");
        jstr(f, report_proc_state_name(s->state));
        fprintf(f, ", \"rejects\": %" G_GINT64_FORMAT ", \"rejects_by_reason\": {", rej);
        for (int k = 0, w = 0; k < s->n_rejects; k++)
            if (s->rejects[k] > 0) {
                fputs(w++ ? ", " : "", f);
                jstr(f, hil_reject_name((hil_reject_t)k));
                fprintf(f, ": %" G_GINT64_FORMAT, s->rejects[k]);
            }
        fputs("}}", f);
    }
    g_ptr_array_free(names, TRUE);
    fputs("},\n  \"floods\": [", f);
    for (guint i = 0; i < r->floods->len; i++) {
        const report_flood_t *fl = &g_array_index(r->floods, report_flood_t, i);
        fputs(i ? ", " : "", f);
        fputs("{\"process\": ", f);
        jstr(f, fl->process);
        fputs(", \"channel\": ", f);
        jstr(f, fl->channel);
        fputs(", \"source\": ", f);
        jstr(f, fl->source);
        fprintf(f,
                ", \"declared_hz\": %.9g, \"accepted\": %" G_GINT64_FORMAT ", \"rate\": %" G_GINT64_FORMAT
                ", \"queue\": %" G_GINT64_FORMAT "}",
                fl->declared_hz, fl->accepted, fl->rate, fl->queue);
    }
    fputs("]\n}\n", f);
}
