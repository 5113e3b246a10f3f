/* Figures (report_internal.h): each as its data (CSV) plus a gnuplot
 * script, which gnuplot turns into PNG and PDF, so a user can restyle any
 * figure; report_write_figures draws every figure that has data. */
#include "report/report_internal.h"

#include <errno.h>
#include <string.h>

#define FIG_MAX_ROWS 20000 /* figure data are thinned to about this many rows */

const char *const report_xyz[3] = {"x", "y", "z"};

void report_panel_add(panel_t *p, const char *csv, int col, const char *title, int color, int dash)
{
    if (p->n >= (int)G_N_ELEMENTS(p->s))
        return;
    series_t *s = &p->s[p->n++];
    s->csv = csv;
    s->col = col;
    g_strlcpy(s->title, title, sizeof s->title);
    s->color = color;
    s->dash = dash;
}

static int write_csv(const char *dir, const char *file, const table_t *t)
{
    char *path = g_build_filename(dir, file, NULL);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "hil-report: cannot write %s: %s\n", path, strerror(errno));
        g_free(path);
        return -1;
    }
    for (int c = 0; c < t->ncol; c++)
        fprintf(f, "%s%s", c ? "," : "", t->cols[c]);
    fputc('\n', f);
    long n = table_rows(t), stride = n > FIG_MAX_ROWS ? (n + FIG_MAX_ROWS - 1) / FIG_MAX_ROWS : 1;
    for (long i = 0; i < n; i++) {
        if (i % stride != 0 && i != n - 1)
            continue;
        for (int c = 0; c < t->ncol; c++) {
            double v = table_at(t, i, c);
            if (isfinite(v))
                fprintf(f, "%s%.9g", c ? "," : "", v);
            else
                fprintf(f, "%sNaN", c ? "," : "");
        }
        fputc('\n', f);
    }
    int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        fprintf(stderr, "hil-report: cannot write %s\n", path);
        g_free(path);
        return -1;
    }
    g_free(path);
    return 0;
}

static const char *const kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                      "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

/* s for a single-quoted gnuplot string (a quote doubled); g_free() it. */
static char *gp_esc(const char *s)
{
    char **parts = g_strsplit(s ? s : "", "'", -1);
    char *e = g_strjoinv("''", parts);
    g_strfreev(parts);
    return e;
}

/* Write name.gp for panels (ncols to a row) and run gnuplot on it in dir. */
static int draw(const char *dir, const char *name, const char *title, const panel_t *panels, int np, int ncols)
{
    int nrows = (np + ncols - 1) / ncols;
    char *gp = g_strdup_printf("%s.gp", name);
    char *path = g_build_filename(dir, gp, NULL);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "hil-report: cannot write %s: %s\n", path, strerror(errno));
        g_free(path);
        g_free(gp);
        return -1;
    }
    fprintf(f,
            "# %s\n# Written by hil-report from the run's log. Data: the CSV files named below\n"
            "# (first line: column names). Remake %s.png and %s.pdf: gnuplot %s.gp\n",
            title, name, name, name);
    fprintf(f, "set datafile separator ','\nset encoding utf8\n");
    fprintf(f, "do for [fmt in \"png pdf\"] {\n");
    if (ncols > 1)
        fprintf(f,
                "  if (fmt eq \"png\") { set terminal pngcairo size %d,%d font ',10' linewidth 1.2 } "
                "else { set terminal pdfcairo size %gin,%gin font ',8' }\n",
                500 * ncols, 290 * nrows + 90, 3.8 * ncols, 2.35 * nrows + 0.7);
    else
        fprintf(f,
                "  if (fmt eq \"png\") { set terminal pngcairo size 1100,%d font ',11' linewidth 1.2 } "
                "else { set terminal pdfcairo size 8in,%gin font ',9' }\n",
                np > 1 ? 820 : 460, np > 1 ? 6.0 : 3.4);
    fprintf(f, "  set output '%s.'.fmt\n", name);
    char *te = gp_esc(title);
    if (ncols > 1) /* room at the top for the title and one key for all panels */
        fprintf(f, "  set multiplot layout %d,%d rowsfirst title '%s' margins 0.06,0.985,0.05,%.3f spacing 0.06,%.3f\n",
                nrows, ncols, te, 1.0 - 100.0 / (290.0 * nrows + 90.0), 105.0 / (290.0 * nrows + 90.0));
    else
        fprintf(f, "  set multiplot layout %d,1 title '%s'\n", np, te);
    g_free(te);
    fprintf(f, "  set grid\n  set xlabel 'time (s)'\n");
    for (int p = 0; p < np; p++) {
        const panel_t *pa = &panels[p];
        char *pt = gp_esc(pa->title), *yl = gp_esc(pa->ylabel);
        fprintf(f, "  set title '%s'\n  set ylabel '%s'\n", pt, yl);
        g_free(pt);
        g_free(yl);
        if (pa->nokey)
            fprintf(f, "  unset key\n");
        else if (ncols > 1)
            fprintf(f, "  set key at screen 0.99,%.3f right top vertical samplen 2 font ',9'\n",
                    1.0 - 4.0 / (290.0 * nrows + 90.0));
        else
            fprintf(f, "  set key outside right top\n");
        if (pa->ymin < pa->ymax)
            fprintf(f, "  set yrange [%.6g:%.6g]\n", pa->ymin, pa->ymax);
        else
            fprintf(f, "  set autoscale y\n");
        fprintf(f, "  plot ");
        for (int k = 0; k < pa->n; k++) {
            const series_t *s = &pa->s[k];
            const char *color = kColors[s->color % (int)G_N_ELEMENTS(kColors)];
            char *st = gp_esc(s->title);
            fputs(k ? ", \\\n       " : "", f);
            if (s->band_col > 0)
                fprintf(f,
                        "'%s' skip 1 using 1:($%d-3*$%d):($%d+3*$%d) with filledcurves "
                        "fs transparent solid 0.25 noborder lc rgb '%s' title '%s'",
                        s->csv, s->col, s->band_lo_col > 0 ? s->band_lo_col : s->band_col, s->col, s->band_col, color,
                        st);
            else
                fprintf(f, "'%s' skip 1 using 1:%d with lines lw 1.5 lc rgb '%s' dt %d title '%s'", s->csv, s->col,
                        color, s->dash, st);
            g_free(st);
        }
        if (pa->zero)
            fprintf(f, "%s0 with lines lw 1.5 lc rgb 'black' dt 2 title 'truth (error 0)'",
                    pa->n ? ", \\\n       " : "");
        fprintf(f, "\n");
    }
    fprintf(f, "  unset multiplot\n  set output\n}\n");
    int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        fprintf(stderr, "hil-report: cannot write %s\n", path);
        g_free(path);
        g_free(gp);
        return -1;
    }
    g_free(path);

    gchar *argv[] = {(gchar *)"gnuplot", gp, NULL};
    gchar *err_out = NULL;
    gint status = 0;
    GError *err = NULL;
    int rc = 0;
    if (!g_spawn_sync(dir, argv, NULL, G_SPAWN_SEARCH_PATH | G_SPAWN_STDOUT_TO_DEV_NULL, NULL, NULL, NULL, &err_out,
                      &status, &err)) {
        fprintf(stderr, "hil-report: cannot run gnuplot (Debian package gnuplot-nox): %s\n", err->message);
        g_error_free(err);
        rc = -1;
    } else if (!g_spawn_check_wait_status(status, NULL)) {
        char *nl = err_out ? strchr(err_out, '\n') : NULL;
        if (nl)
            *nl = '\0';
        fprintf(stderr, "hil-report: gnuplot failed on %s/%s: %s\n", dir, gp, err_out ? err_out : "");
        rc = -1;
    }
    g_free(err_out);
    g_free(gp);
    return rc;
}

/* One figure: its tables as CSV files, then the script and the drawing. */
int report_figure_grid(const char *dir, const char *name, const char *title, const panel_t *panels, int np, int ncols,
                       const table_t *const *tables, const char *const *files, int nt, int *written)
{
    for (int i = 0; i < nt; i++)
        if (write_csv(dir, files[i], tables[i]) != 0)
            return -1;
    if (draw(dir, name, title, panels, np, ncols) != 0)
        return -1;
    (*written)++;
    return 0;
}

/* The same, one panel to a row. */
int report_figure(const char *dir, const char *name, const char *title, const panel_t *panels, int np,
                  const table_t *const *tables, const char *const *files, int nt, int *written)
{
    return report_figure_grid(dir, name, title, panels, np, 1, tables, files, nt, written);
}
/* In the order the figures are counted. */
static int (*const kFigures[])(const report_t *, const char *, int *) = {
    report_fig7_closed_loop, report_fig8_estimation,  report_fig_camera_error, report_fig_rig_equivalence,
    report_fig_joints,       report_fig_carrier_rate, report_fig_invariants,   report_fig_error_budget,
};

int report_write_figures(report_t *r, const char *dir)
{
    int n = 0;
    for (size_t i = 0; i < G_N_ELEMENTS(kFigures); i++)
        if (kFigures[i](r, dir, &n) != 0)
            return -1;
    return n;
}
