/* The summary, human-readable (report_print_summary, summary.txt). */
#include "report/report_internal.h"

#include "common/hil_node.h"

#include <string.h>

/* key: v with prec decimals (scientific notation when prec < 0). */
static void print_num(FILE *out, const char *key, double v, int prec)
{
    fprintf(out, "  %s: ", key);
    if (isfinite(v) && prec < 0)
        fprintf(out, "%.*e", -prec, v);
    else if (isfinite(v))
        fprintf(out, "%.*f", prec, v);
    else
        fprintf(out, "n/a");
    fputc('\n', out);
}

static double col_mean(const table_t *t, int col)
{
    double s = 0;
    long n = 0;
    for (long i = 0; i < table_rows(t); i++) {
        double v = table_at(t, i, col);
        if (isfinite(v)) {
            s += v;
            n++;
        }
    }
    return n ? s / (double)n : NAN;
}

void report_print_summary(const report_t *r, FILE *out)
{
    if (r->end_reason)
        fprintf(out, "run: ended %s%s (launcher exit %d)%s%s\n", report_run_failed(r) ? "ON A FAULT: " : "",
                r->end_reason, r->end_status, r->end_detail && *r->end_detail ? ": " : "",
                r->end_detail ? r->end_detail : "");
    if (r->damage_offset >= 0)
        fprintf(out, "log: DAMAGED at byte %" G_GINT64_FORMAT " (%s); the events that could be read are reported\n",
                r->damage_offset, r->damage_reason ? r->damage_reason : "");
    fprintf(out, "channels (rates in message time):\n");
    GList *keys = g_list_sort(g_hash_table_get_keys(r->channels), (GCompareFunc)strcmp);
    for (GList *k = keys; k; k = k->next) {
        const channel_stats_t *s = g_hash_table_lookup(r->channels, k->data);
        double span = (double)(s->last_utime - s->first_utime) * 1e-6;
        fprintf(out, "  %-18s %8ld msgs  %8.1f Hz  %ld undecodable\n", (const char *)k->data, s->n,
                span > 0 ? (double)(s->n - 1) / span : 0.0, s->n_bad);
    }
    g_list_free(keys);

    fprintf(out, "run:\n");
    print_num(out, "sim_s", report_sim_seconds(r), 3);
    print_num(out, "rtf", r->rtf, 1);
    fprintf(out, "  rejects: %" G_GINT64_FORMAT "\n  rig_faults: %ld%s%s\n", report_total_rejects(r), r->rig_faults,
            r->first_fault ? "  first: " : "", r->first_fault ? r->first_fault : "");

    if (table_rows(&r->truth)) {
        fprintf(out, "plant:\n");
        if (!r->truth_finite)
            fprintf(out, "  (no finite PLANT_TRUTH sample: invariants n/a)\n");
        print_num(out, "com_drift_m", r->com_drift, -3);
        print_num(out, "linear_momentum_max_Ns", r->p_lin_max, -3);
        print_num(out, "angular_momentum_drift_Nms", r->h_drift, -3);
    }
    if (r->js_samples) {
        fprintf(out, "joints:\n");
        print_num(out, "rate_tracking_rms_rad_s", r->track_n ? sqrt(r->track_sq / (double)r->track_n) : NAN, -3);
        fprintf(out, "  watchdog_fraction: %.3f\n", (double)r->watchdog_samples / (double)r->js_samples);
        fprintf(out, "  limit_flag_fraction: %.3f\n", (double)r->limit_samples / (double)r->js_samples);
        fprintf(out, "  joint_cmds: %ld\n", r->cmd_count);
    }
    if (!table_rows(&r->ctl) && table_rows(&r->fig7)) {
        fprintf(out, "relative pose G to E (truth, no controller in this run):\n");
        print_num(out, "final_dP_mm", report_final_dP(r) * 1e3, 3);
        print_num(out, "final_dPhi_deg", report_final_dPhi(r) * REPORT_RAD2DEG, 3);
    }
    if (table_rows(&r->ctl)) {
        fprintf(out, "capture:\n");
        fprintf(out, "  captured: %s\n", r->captured ? "yes" : "no");
        print_num(out, "capture_time_s", r->capture_time, 2);
        if (r->aborted)
            print_num(out, "abort_time_s", r->abort_time, 2);
        print_num(out, "final_dP_mm (truth)", report_final_dP(r) * 1e3, 3);
        print_num(out, "final_dPhi_deg (truth)", report_final_dPhi(r) * REPORT_RAD2DEG, 3);
        print_num(out, "after_verdict_dP_mm (truth, verdict + 0.1 s)", report_after_dP(r) * 1e3, 3);
        print_num(out, "after_verdict_dPhi_deg (truth, verdict + 0.1 s)", report_after_dPhi(r) * REPORT_RAD2DEG, 3);
        long nc = report_row_at(&r->ctl, report_headline_time(r));
        if (nc >= 0) {
            double d[3], a[3];
            for (int i = 0; i < 3; i++) {
                d[i] = table_at(&r->ctl, nc, 1 + i);
                a[i] = table_at(&r->ctl, nc, 4 + i);
            }
            print_num(out, "final_dP_mm (controller)", sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), 3);
            print_num(out, "final_dPhi_deg (controller)", sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), 3);
        }
    }
    report_metrics_text(r, out); /* issue 18's metrics: report_metrics.c */
    int any_est = 0;
    for (int k = 0; k < N_METHODS; k++)
        any_est |= table_rows(&r->est[k]) > 0;
    if (any_est) {
        fprintf(
            out,
            "estimates (at the verdict, against the scenario's [truth]; settle: within 1 %% / 5 mm of that value):\n");
        fprintf(out, "  %-9s %10s %10s %9s %9s %9s %9s %9s %9s\n", "method", "m0_kg", "dm0_kg", "sig_m0", "db0x_mm",
                "db0y_mm", "db0z_mm", "sig_b0_mm", "settle_s");
        for (int k = 0; k < N_METHODS; k++) {
            long n = report_row_at(&r->est[k], report_headline_time(r)); /* the headline row */
            if (n < 0)
                continue;
            const table_t *e = &r->est[k];
            double sb = fmax(table_at(e, n, 6), fmax(table_at(e, n, 7), table_at(e, n, 8)));
            char sm[24], sbs[24];
            fprintf(out, "  %-9s %10.2f %10.2f %9s %9.2f %9.2f %9.2f %9s %9.2f%s\n", report_method_name(k),
                    table_at(e, n, 10), table_at(e, n, 1), fmt_num(sm, sizeof sm, table_at(e, n, 5), 2, 0),
                    table_at(e, n, 2), table_at(e, n, 3), table_at(e, n, 4), fmt_num(sbs, sizeof sbs, sb, 2, 0),
                    report_settle_time(e, report_headline_time(r)), k == r->method_in_use ? "  (in use)" : "");
        }
        fprintf(out,
                "estimates against their own sigma (at the verdict; z = error / sigma, |z| > %g: INCONSISTENT; "
                "efficiency = sigma / CRB of the same data):\n",
                Z_LIMIT);
        fprintf(out, "  %-9s %7s %7s %7s %7s %7s %7s %7s %7s  %s\n", "method", "z_m0", "z_b0x", "z_b0y", "z_b0z",
                "eff_m0", "eff_b0x", "eff_b0y", "eff_b0z", "verdict");
        for (int k = 0; k < N_METHODS; k++) {
            if (!table_rows(&r->est[k]))
                continue;
            report_est_check_t c;
            report_est_check(&r->est[k], report_headline_time(r), &c);
            char b[8][24];
            fprintf(out, "  %-9s %7s %7s %7s %7s %7s %7s %7s %7s  %s\n", report_method_name(k),
                    fmt_num(b[0], sizeof b[0], c.z[0], 2, 1), fmt_num(b[1], sizeof b[1], c.z[1], 2, 1),
                    fmt_num(b[2], sizeof b[2], c.z[2], 2, 1), fmt_num(b[3], sizeof b[3], c.z[3], 2, 1),
                    fmt_num(b[4], sizeof b[4], c.eff[0], 2, 0), fmt_num(b[5], sizeof b[5], c.eff[1], 2, 0),
                    fmt_num(b[6], sizeof b[6], c.eff[2], 2, 0), fmt_num(b[7], sizeof b[7], c.eff[3], 2, 0),
                    report_est_verdict(&c));
        }
    }
    if (table_rows(&r->cam) || r->cam_not_ok) {
        fprintf(out, "camera:\n  frames_ok: %ld  not_ok: %ld\n", r->cam_ok, r->cam_not_ok);
        print_num(out, "pos_err_rms_mm (vs rig)",
                  sqrt(pow(col_rms(&r->cam, 1), 2) + pow(col_rms(&r->cam, 2), 2) + pow(col_rms(&r->cam, 3), 2)), 3);
        print_num(out, "pos_bias_mm x", col_mean(&r->cam, 1), 3);
        print_num(out, "pos_bias_mm y", col_mean(&r->cam, 2), 3);
        print_num(out, "pos_bias_mm z", col_mean(&r->cam, 3), 3);
        print_num(out, "att_err_rms_deg (vs rig)", col_rms(&r->cam, 4), 3);
        print_num(out, "pos_err_rms_mm (vs space truth)", col_rms(&r->cam, 5), 3);
    }
    report_budget_print(r, out);
    if (table_rows(&r->rig)) {
        fprintf(out, "rig:\n");
        print_num(out, "equivalence_err_max_mm", col_max_abs(&r->rig, 1), 3);
        print_num(out, "equivalence_err_max_deg", col_max_abs(&r->rig, 2), 4);
    }

    GPtrArray *names = report_sorted_procs(r);
    if (names->len)
        fprintf(out, "processes (last heartbeat):\n");
    for (unsigned i = 0; i < names->len; i++) {
        const proc_stats_t *s = g_hash_table_lookup(r->procs, g_ptr_array_index(names, i));
        int64_t rej = report_proc_rejects(s);
        char why[256] = "";
        for (int k = 0, w = 0; k < s->n_rejects && rej > 0 && w < (int)sizeof why - 40; k++)
            if (s->rejects[k] > 0)
                w += g_snprintf(why + w, sizeof why - (size_t)w, "%s%s %" G_GINT64_FORMAT, w ? ", " : " (",
                                hil_reject_name((hil_reject_t)k), s->rejects[k]);
        if (*why)
            g_strlcat(why, ")", sizeof why);
        fprintf(out,
                "  %-14s %-8s in %-8" G_GINT64_FORMAT " out %-8" G_GINT64_FORMAT " rejects %" G_GINT64_FORMAT
                "%s%s%s\n",
                s->name, report_proc_state_name(s->state), s->msgs_in, s->msgs_out, rej, why,
                (s->detail && *s->detail) ? "  " : "", s->detail ? s->detail : "");
    }
    g_ptr_array_free(names, TRUE);
    if (r->floods->len) {
        fprintf(out, "floods (dropped by the receivers' rate check and queue bound; docs/OPERATIONS.md, Floods):\n");
        for (guint i = 0; i < r->floods->len; i++) {
            const report_flood_t *f = &g_array_index(r->floods, report_flood_t, i);
            fprintf(out,
                    "  %-14s %-14s declared %g Hz  source %s  accepted %" G_GINT64_FORMAT
                    "  dropped: rate %" G_GINT64_FORMAT ", queue %" G_GINT64_FORMAT "\n",
                    f->process, f->channel, f->declared_hz, f->source, f->accepted, f->rate, f->queue);
        }
    }
}
