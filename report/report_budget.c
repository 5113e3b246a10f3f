/* The error budget (report.h, issue 19 item 6): every OK camera frame's
 * error against space truth split into its sources, as a table (the
 * error_budget figure and its CSV) and per-source statistics for the
 * summaries. */
#include "report/report_internal.h"

#include <string.h>

static const char *const kNames[REPORT_SRC_N] = {
    "rig_equivalence", "calibration", "calibration_mount", "calibration_intrinsics", "camera_noise_blur",
    "latency",         "total"};

/* Per source: dp x, y, z (mm, in C), |dp| (mm), angle (deg). */
#define BUDGET_PER 5
#define BUDGET_NCOL (1 + BUDGET_PER * REPORT_SRC_N)

static const char *const *budget_cols(void)
{
    static const char *cols[BUDGET_NCOL];
    static char names[BUDGET_NCOL][48];
    if (!cols[0]) {
        static const char *const suffix[BUDGET_PER] = {"x_mm", "y_mm", "z_mm", "mm", "deg"};
        cols[0] = "t_s";
        for (int s = 0; s < REPORT_SRC_N; s++)
            for (int k = 0; k < BUDGET_PER; k++) {
                int c = 1 + BUDGET_PER * s + k;
                g_snprintf(names[c], sizeof names[c], "%s_%s", kNames[s], suffix[k]);
                cols[c] = names[c];
            }
    }
    return cols;
}

void report_budget_init(table_t *t) { table_init(t, budget_cols(), BUDGET_NCOL); }

const char *report_budget_name(int source) { return source >= 0 && source < REPORT_SRC_N ? kNames[source] : "?"; }

/* a against b: dp = p_a - p_b (m) and the angle of R_b^T R_a (rad). */
static void diff(hil_xform_t a, hil_xform_t b, double *row)
{
    hil_vec3_t dp = hil_v3_sub(a.p, b.p);
    row[0] = dp.x * 1e3;
    row[1] = dp.y * 1e3;
    row[2] = dp.z * 1e3;
    row[3] = hil_v3_norm(dp) * 1e3;
    row[4] = hil_v3_norm(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(hil_m3_transpose(b.R), a.R)))) * REPORT_RAD2DEG;
}

long report_budget_add(report_t *r, double t, const hil_camera_pose_t *m, hil_xform_t meas, hil_xform_t T_rig,
                       hil_xform_t T_space)
{
    double row[BUDGET_NCOL];
    row[0] = t;
    for (int c = 1; c < BUDGET_NCOL; c++)
        row[c] = NAN;
    double *src[REPORT_SRC_N];
    for (int s = 0; s < REPORT_SRC_N; s++)
        src[s] = row + 1 + BUDGET_PER * s;
    diff(T_rig, T_space, src[REPORT_SRC_RIG]);
    /* the calibration's share: with the draw, the noise-free pose of the
     * tags the frame used; without, none (the estimator was told the truth) */
    hil_xform_t ref = T_rig;
    const report_scene_t *sc = &r->scene;
    if (sc->have_calerr && sc->calerr.enabled && sc->have_bundle) {
        int ids[CAMERA_MAX_DETECTIONS], n = m->n_tags < CAMERA_MAX_DETECTIONS ? m->n_tags : CAMERA_MAX_DETECTIONS;
        for (int i = 0; i < n; i++)
            ids[i] = m->tag_ids[i];
        hil_xform_t nf, T_true = camera_calerr_true_T_CM(&sc->calerr, T_rig);
        if (n > 0 && camera_calerr_noise_free_pose(&sc->calerr, &sc->bundle, T_rig, ids, n, &nf) == CAMERA_OK) {
            ref = nf;
            diff(nf, T_rig, src[REPORT_SRC_CALIB]);
            diff(T_true, T_rig, src[REPORT_SRC_MOUNT]);
            diff(nf, T_true, src[REPORT_SRC_INTRINSICS]);
        }
    } else {
        const double zero[BUDGET_PER] = {0};
        memcpy(src[REPORT_SRC_CALIB], zero, sizeof zero);
        memcpy(src[REPORT_SRC_MOUNT], zero, sizeof zero);
        memcpy(src[REPORT_SRC_INTRINSICS], zero, sizeof zero);
    }
    if (isfinite(src[REPORT_SRC_CALIB][0]))
        diff(meas, ref, src[REPORT_SRC_NOISE]);
    diff(meas, T_space, src[REPORT_SRC_TOTAL]);
    table_row(&r->budget, row);
    return table_rows(&r->budget) - 1;
}

void report_budget_set_latency(report_t *r, long row, hil_xform_t T_space_pub, hil_xform_t T_space)
{
    double cells[BUDGET_PER];
    diff(T_space_pub, T_space, cells);
    for (int k = 0; k < BUDGET_PER; k++)
        g_array_index(r->budget.v, double, (guint)(row * BUDGET_NCOL + 1 + BUDGET_PER * REPORT_SRC_LATENCY + k)) =
            cells[k];
}

void report_budget(const report_t *r, int source, report_budget_t *out)
{
    *out = (report_budget_t){0, NAN, NAN, NAN, NAN, NAN};
    if (source < 0 || source >= REPORT_SRC_N)
        return;
    const table_t *t = &r->budget;
    int c = 1 + BUDGET_PER * source;
    double sum[3] = {0}, ss = 0, sa = 0;
    long n = 0;
    for (long i = 0; i < table_rows(t); i++) {
        if (!isfinite(table_at(t, i, c + 3)))
            continue;
        for (int k = 0; k < 3; k++)
            sum[k] += table_at(t, i, c + k);
        ss += pow(table_at(t, i, c + 3), 2);
        sa += pow(table_at(t, i, c + 4), 2);
        out->pos_max_mm = max_finite(out->pos_max_mm, table_at(t, i, c + 3));
        out->ang_max_deg = max_finite(out->ang_max_deg, table_at(t, i, c + 4));
        n++;
    }
    out->n = n;
    if (!n)
        return;
    out->pos_rms_mm = sqrt(ss / (double)n);
    out->ang_rms_deg = sqrt(sa / (double)n);
    out->pos_bias_mm = sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / (double)n;
}

int report_fig_error_budget(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->budget))
        return 0;
    const char *csv = "error_budget.csv";
    panel_t p[2] = {{.title = "(a) Position error of M in C by source", .ylabel = "mm"},
                    {.title = "(b) Attitude error by source", .ylabel = "deg"}};
    const int shown[] = {REPORT_SRC_RIG, REPORT_SRC_CALIB, REPORT_SRC_NOISE, REPORT_SRC_LATENCY, REPORT_SRC_TOTAL};
    for (size_t i = 0; i < G_N_ELEMENTS(shown); i++) {
        int s = shown[i];
        char title[48];
        g_strlcpy(title, kNames[s], sizeof title);
        for (char *q = title; *q; q++)
            if (*q == '_')
                *q = ' ';
        /* gnuplot columns are 1-based */
        report_panel_add(&p[0], csv, 2 + BUDGET_PER * s + 3, title, (int)i, s == REPORT_SRC_TOTAL ? 2 : 1);
        report_panel_add(&p[1], csv, 2 + BUDGET_PER * s + 4, title, (int)i, s == REPORT_SRC_TOTAL ? 2 : 1);
    }
    const table_t *t[] = {&r->budget};
    const char *files[] = {csv};
    return report_figure(dir, "error_budget", "Error budget of CAMERA\\_POSE against space truth, by source", p, 2, t,
                         files, 1, written);
}

void report_budget_print(const report_t *r, FILE *out)
{
    if (!table_rows(&r->budget))
        return;
    const report_scene_t *sc = &r->scene;
    fprintf(out, "error_budget (%ld OK frames, M in C against space truth; calibration error %s):\n",
            table_rows(&r->budget),
            !sc->have_calerr      ? "none recorded"
            : !sc->calerr.enabled ? "off"
            : sc->have_bundle     ? "drawn (manifest.ini)"
                                  : "drawn, but no bundle to compute it");
    fprintf(out, "  %-24s %9s %9s %9s %9s %9s\n", "source", "rms_mm", "max_mm", "bias_mm", "rms_deg", "max_deg");
    for (int s = 0; s < REPORT_SRC_N; s++) {
        report_budget_t b;
        report_budget(r, s, &b);
        char v[5][24];
        fprintf(out, "  %-24s %9s %9s %9s %9s %9s\n", kNames[s], fmt_num(v[0], sizeof v[0], b.pos_rms_mm, 4, 0),
                fmt_num(v[1], sizeof v[1], b.pos_max_mm, 4, 0), fmt_num(v[2], sizeof v[2], b.pos_bias_mm, 4, 0),
                fmt_num(v[3], sizeof v[3], b.ang_rms_deg, 4, 0), fmt_num(v[4], sizeof v[4], b.ang_max_deg, 4, 0));
    }
}

static void jnum(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.9g", v);
    else
        fputs("null", f);
}

void report_budget_json(const report_t *r, FILE *f)
{
    const report_scene_t *sc = &r->scene;
    fprintf(f, ",\n  \"error_budget\": {\"frames\": %ld, \"calibration_error\": %s", table_rows(&r->budget),
            sc->have_calerr && sc->calerr.enabled ? "true" : "false");
    for (int s = 0; s < REPORT_SRC_N; s++) {
        report_budget_t b;
        report_budget(r, s, &b);
        fprintf(f, ", \"%s\": {\"pos_rms_mm\": ", kNames[s]);
        jnum(f, b.pos_rms_mm);
        fputs(", \"pos_max_mm\": ", f);
        jnum(f, b.pos_max_mm);
        fputs(", \"pos_bias_mm\": ", f);
        jnum(f, b.pos_bias_mm);
        fputs(", \"ang_rms_deg\": ", f);
        jnum(f, b.ang_rms_deg);
        fputs(", \"ang_max_deg\": ", f);
        jnum(f, b.ang_max_deg);
        fputc('}', f);
    }
    fputc('}', f);
}
