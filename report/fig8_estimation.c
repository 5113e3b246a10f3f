/* Figure 8 (fig8_estimation): estimation errors, a column per method present
 * and a row per component, each with the method's own +-3 sigma band about
 * the estimate: the truth (error 0) inside the band or not is the check. */
#include "report/report_internal.h"

int report_fig8_estimation(const report_t *r, const char *dir, int *written)
{
    static const char *const comp[] = {"m_0", "b_0 x", "b_0 y", "b_0 z"};
    const table_t *t[N_METHODS];
    const char *files[N_METHODS];
    char names[N_METHODS][48];
    int ks[N_METHODS], nt = 0;
    for (int k = 0; k < N_METHODS; k++) {
        if (!table_rows(&r->est[k]))
            continue;
        g_snprintf(names[nt], sizeof names[nt], "fig8_estimation_%s.csv", report_method_name(k));
        t[nt] = &r->est[k];
        files[nt] = names[nt];
        ks[nt++] = k;
    }
    panel_t *p = g_new0(panel_t, 4 * (nt ? nt : 1));
    for (int m = 0; m < nt; m++) {
        report_est_check_t c;
        report_est_check(t[m], report_headline_time(r), &c);
        for (int i = 0; i < 4; i++) {
            panel_t *pa = &p[i * nt + m];
            char z[16], eff[16];
            g_snprintf(pa->title_buf, sizeof pa->title_buf, "(%c) %s, %s: final z = %s, σ/CRB %s", 'a' + i, comp[i],
                       report_method_name(ks[m]), fmt_num(z, sizeof z, c.z[i], 2, 1),
                       fmt_num(eff, sizeof eff, c.eff[i], 2, 0));
            pa->title = pa->title_buf;
            pa->ylabel = i ? "error (mm)" : "error (kg)";
            int col = 1 + (i ? EST_DB0 + i - 1 : EST_DM0), scol = 1 + (i ? EST_SIG_B0 + i - 1 : EST_SIG_M0);
            report_panel_add(pa, files[m], col, "error ± 3σ (the method's own σ)", m, 1);
            pa->s[pa->n - 1].band_col = scol;
            if (i == 0) /* m0's interval is wider above (est_sigma_m0_sides()) */
                pa->s[pa->n - 1].band_lo_col = 1 + EST_SIG_M0_BELOW;
            report_panel_add(pa, files[m], col, "error = estimate - truth", m, 1);
            pa->zero = 1;
            pa->nokey = i > 0 || m > 0;
            /* Early sigmas are huge: show the converged part. */
            double lim = 2.0 * (fabs(c.err[i]) + (isfinite(c.sigma[i]) ? 3.0 * c.sigma[i] : 0.0));
            if (isfinite(lim) && lim > 0) {
                pa->ymin = -lim;
                pa->ymax = lim;
            }
        }
    }
    int rc = nt ? report_figure_grid(dir, "fig8_estimation",
                                     "Fig. 8  Estimation errors, each with its method's own ±3σ band; y clipped per "
                                     "panel to ±2 (|final error| + 3 final σ)",
                                     p, 4 * nt, nt, t, files, nt, written)
                : 0;
    g_free(p);
    return rc;
}
