/* The headline table of a capture run (report_print_brief). */
#include "report/report_internal.h"

void report_print_brief(const report_t *r, FILE *out)
{
    char buf[64];
    fprintf(out, "  %-34s %s\n", "captured", r->captured ? "yes" : (r->aborted ? "no (controller ABORT)" : "no"));
    if (isfinite(r->capture_time))
        g_snprintf(buf, sizeof buf, "%.2f s", r->capture_time);
    else
        g_strlcpy(buf, "n/a", sizeof buf);
    fprintf(out, "  %-34s %s\n", "time to capture", buf);
    fprintf(out, "  %-34s %.3f mm\n", "final |Delta P| (truth)", report_final_dP(r) * 1e3);
    fprintf(out, "  %-34s %.3f deg\n", "final |Delta Phi| (truth)", report_final_dPhi(r) * REPORT_RAD2DEG);
    if (r->scene.have_mass)
        fprintf(out, "  %-34s m0 %.1f kg, b0 %.1f; %.1f; %.1f mm\n", "true carrier (scenario [truth])",
                report_true_m0(r), r->scene.b0_B[0] * 1e3, r->scene.b0_B[1] * 1e3, r->scene.b0_B[2] * 1e3);
    for (int k = 0; k < N_METHODS; k++) {
        const table_t *e = &r->est[k];
        long n = table_rows(e);
        if (!n)
            continue;
        g_snprintf(buf, sizeof buf, "estimate %s%s", report_method_name(k),
                   k == r->method_in_use ? " (controller's method)" : "");
        report_est_check_t c;
        report_est_check(e, report_headline_time(r), &c);
        char b[8][24], settle[48];
        /* a method that never had a sigma kept the nominal values: nothing settled */
        if (isfinite(c.sigma[0]) || isfinite(c.sigma[1]) || isfinite(c.sigma[2]) || isfinite(c.sigma[3]))
            g_snprintf(settle, sizeof settle, "settled at %.1f s", report_settle_time(e, report_headline_time(r)));
        else
            g_strlcpy(settle, "uninformative: the nominal kept", sizeof settle);
        fprintf(out, "  %-34s dm0 %+.1f kg (sigma %s), db0 %+.1f; %+.1f; %+.1f mm (sigma %s; %s; %s), %s\n", buf,
                c.err[0], fmt_num(b[0], sizeof b[0], c.sigma[0], 1, 0), c.err[1], c.err[2], c.err[3],
                fmt_num(b[1], sizeof b[1], c.sigma[1], 1, 0), fmt_num(b[2], sizeof b[2], c.sigma[2], 1, 0),
                fmt_num(b[3], sizeof b[3], c.sigma[3], 1, 0), settle);
        g_snprintf(buf, sizeof buf, "consistency %s", report_method_name(k));
        fprintf(out, "  %-34s %s: z m0 %s, b0 %s; %s; %s (error / own sigma)", buf, report_est_verdict(&c),
                fmt_num(b[0], sizeof b[0], c.z[0], 2, 1), fmt_num(b[1], sizeof b[1], c.z[1], 2, 1),
                fmt_num(b[2], sizeof b[2], c.z[2], 2, 1), fmt_num(b[3], sizeof b[3], c.z[3], 2, 1));
        if (isfinite(c.eff[0]) || isfinite(c.eff[1]) || isfinite(c.eff[2]) || isfinite(c.eff[3]))
            fprintf(out, ", sigma/CRB m0 %s, b0 %s; %s; %s\n", fmt_num(b[4], sizeof b[4], c.eff[0], 2, 0),
                    fmt_num(b[5], sizeof b[5], c.eff[1], 2, 0), fmt_num(b[6], sizeof b[6], c.eff[2], 2, 0),
                    fmt_num(b[7], sizeof b[7], c.eff[3], 2, 0));
        else
            fprintf(out, ", no CRB\n");
    }
    fprintf(out, "  %-34s %.1f s\n", "simulated", report_sim_seconds(r));
    if (isfinite(r->rtf))
        fprintf(out, "  %-34s %.1f\n", "real-time factor", r->rtf);
    fprintf(out, "  %-34s %" G_GINT64_FORMAT "\n", "rejects (all processes)", report_total_rejects(r));
    fprintf(out, "  %-34s %ld%s%s\n", "rig faults", r->rig_faults, r->first_fault ? "  first: " : "",
            r->first_fault ? r->first_fault : "");
    if (r->end_reason)
        fprintf(out, "  %-34s %s (launcher exit %d)%s%s\n", report_run_failed(r) ? "RUN ENDED ON A FAULT" : "run ended",
                r->end_reason, r->end_status, r->end_detail && *r->end_detail ? ": " : "",
                r->end_detail ? r->end_detail : "");
    if (r->damage_offset >= 0)
        fprintf(out, "  %-34s at byte %" G_GINT64_FORMAT " (%s)\n", "LOG DAMAGED", r->damage_offset,
                r->damage_reason ? r->damage_reason : "");
}
