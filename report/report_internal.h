/* What the report's files share (report.h is the public API): the report
 * struct and its tables, the estimate checks the summaries and Figure 8
 * share, and the figure machinery each figure's file calls. Private to
 * report/: nothing outside it includes this header.
 *
 * The files:
 *   report.c               settings, answers and the computations several outputs share
 *   report_log.c           the log reader: the series (tables) and what each message adds to them
 *   report_csv.c           --csv: a channel's messages as CSV, every field
 *   report_plot.c          figures as CSV + gnuplot script, drawn by gnuplot; report_write_figures
 *   fig7_closed_loop.c     Figure 7: position and angle errors
 *   fig8_estimation.c      Figure 8: estimation errors per method, each with its own +-3 sigma band
 *   fig_camera_error.c     the camera against the rig and against space truth
 *   fig_rig_equivalence.c  the rig's kinematic-equivalence error
 *   fig_joints.c           joint rates and their tracking error
 *   fig_carrier_rate.c     the carrier's rate, true and measured
 *   fig_invariants.c       centroid and angular momentum drift of the free-floating plant
 *   report_budget.c        the error budget: its table, figure and summaries
 *   summary_text.c         summary.txt (report_print_summary)
 *   summary_brief.c        the headline table (report_print_brief)
 *   summary_json.c         summary.json (report_write_json)
 *   report_metrics.c       the per-run metrics of the arms' comparison (issue 18): peak |Delta P|,
 *                          the carrier's attitude, joint effort, the approach error integral, b0 at times
 *   report_run.c           hil-report: a run directory or log in, the files out (report_run)
 *   video.c                --video: the MP4 (frame loop, ffmpeg); video_scene.c its views (OSMesa through
 *                          camera/render_gl.h); video_text.cpp its text and camera inset (OpenCV); video.h
 */
#pragma once

#include <glib.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "common/hil_log.h"
#include "common/hil_node.h"
#include "report/report.h"

#define N_METHODS 8 /* mass_estimate_t.method is taken modulo this */

#define REPORT_RAD2DEG (180.0 / M_PI)

/* ---- tables: named columns of doubles, one per figure's CSV ---------------- */

typedef struct table {
    int ncol;
    const char *const *cols;
    GArray *v; /* row-major doubles */
} table_t;

static inline void table_init(table_t *t, const char *const *cols, int ncol)
{
    t->ncol = ncol;
    t->cols = cols;
    t->v = g_array_new(FALSE, FALSE, sizeof(double));
}
static inline void table_free(table_t *t)
{
    if (t->v)
        g_array_free(t->v, TRUE);
}
static inline void table_row(table_t *t, const double *row) { g_array_append_vals(t->v, row, (guint)t->ncol); }
static inline long table_rows(const table_t *t) { return t->v ? (long)(t->v->len / (guint)t->ncol) : 0; }
static inline double table_at(const table_t *t, long row, int col)
{
    return g_array_index(t->v, double, (guint)(row * t->ncol + col));
}

/* NaN-aware maximum: a NaN sample leaves the maximum as it is. */
static inline double max_finite(double a, double b)
{
    if (!isfinite(b))
        return a;
    return isnan(a) ? b : fmax(a, b);
}

typedef struct channel_stats {
    long n, n_bad;
    int64_t first_utime, last_utime;
} channel_stats_t;

typedef struct proc_stats {
    char *name;
    int8_t state;
    int64_t msgs_in, msgs_out;
    int64_t rejects[HIL_REJECT_N]; /* heartbeat_t.rejects, by hil_reject_t */
    int n_rejects;
    char *detail;
} proc_stats_t;

/* The columns of an estimate's table (kEstCols in report_log.c). */
enum {
    EST_T,
    EST_DM0,
    EST_DB0,
    EST_SIG_M0 = 5,
    EST_SIG_B0,
    EST_IN_USE = 9,
    EST_M0,
    EST_CRB_M0,
    EST_CRB_B0,
    EST_N_REFUSED = 15,
    EST_SIG_M0_BELOW,
    EST_GAMMA,
    EST_SIG_GAMMA
};

struct report {
    GHashTable *channels; /* name -> channel_stats_t */
    GHashTable *procs;    /* name -> proc_stats_t */
    report_scene_t scene;
    table_t truth, fig7, ctl, js, gy, cam, rig, budget;
    /* the arms' metrics (report_metrics.c), from PLANT_TRUTH: t, the
     * carrier's rotation from its first attitude, sum |theta_dot|, sum |tau| */
    table_t perf;
    int have_q0;
    double q0_IB[4];
    table_t est[N_METHODS];
    GArray *truth_poses;    /* stamped_t: a = T_IE, b = T_IG */
    GArray *rig_poses;      /* stamped_t: a = T_LC, b = T_LM */
    GArray *budget_pending; /* budget_pending_t: rows whose latency share waits for PLANT_TRUTH at publication */
    guint budget_pending_head;
    int have_h0;
    hil_vec3_t h0, com0;
    double com_drift, p_lin_max, h_drift;
    long truth_finite;
    long watchdog_samples, limit_samples, js_samples;
    double track_sq;
    long track_n;
    int64_t t0;
    int have_t0;
    int64_t t_last;
    long cmd_count;
    int captured, aborted;
    double capture_time, abort_time;
    /* message time HIL_VERDICT_AFTER_S past the controller's verdict
     * (INT64_MAX before one): the tables end there (report_read_log) */
    int64_t window_end;
    int8_t last_mode;
    int method_in_use;
    long rig_faults;
    char *first_fault;
    long cam_ok, cam_not_ok;
    double rtf;
    int n_times;
    double times[8];
    int64_t damage_offset;
    char *damage_reason;
    char *end_reason, *end_detail; /* report_set_run_end(); NULL: no manifest */
    int end_status;
    GArray *floods; /* of report_flood_t: the receivers' inflow lines (report_add_flood()) */
};

/* ---- shared computations (report.c) ------------------------------------------ */

/* A process's last heartbeat state ("starting" .. "error", else "?") and
 * the sum of its reject counts, for the text and JSON summaries. */
const char *report_proc_state_name(int state);
int64_t report_proc_rejects(const proc_stats_t *s);

/* A method's name: "paper", "rls", "integral", else "methodK". */
const char *report_method_name(int k);

/* The row of t (time in column 0) at time: the last one at or before it,
 * -1 if none. */
long report_row_at(const table_t *t, double time);

/* Settling time of method k's estimate: the first time after which m0 stays
 * within 1 % and every b0 axis within 5 mm of its value at t (the headline
 * time, report_headline_time()). NaN if none. */
double report_settle_time(const table_t *e, double t);

/* The estimate of a method at t (the headline time) against its own uncertainty, per
 * component (m0 in kg, then b0 x, y, z in mm): z = error / sigma (NaN
 * without a sigma) and the efficiency sigma / CRB (NaN without either).
 * m0's interval is asymmetric (est_sigma_m0_sides()): its z is measured
 * in gamma (est_m0_z()), sigma[0] and the efficiency are the published
 * (upper) sigma. */
#define Z_LIMIT 3.0
typedef struct report_est_check {
    double err[4], sigma[4], crb[4], z[4], eff[4];
} report_est_check_t;
void report_est_check(const table_t *e, double t, report_est_check_t *c);

/* "INCONSISTENT" when some |z| > 3 (the truth outside the 3 sigma band),
 * else "no sigma" when a component has no z, else "consistent". */
const char *report_est_verdict(const report_est_check_t *c);

/* v with prec decimals (and its sign when sign) into buf, or "n/a" when v
 * is not finite. */
static inline const char *fmt_num(char *buf, size_t n, double v, int prec, int sign)
{
    if (!isfinite(v))
        g_strlcpy(buf, "n/a", n);
    else if (sign)
        g_snprintf(buf, n, "%+.*f", prec, v);
    else
        g_snprintf(buf, n, "%.*f", prec, v);
    return buf;
}

/* Rejects of every process's last heartbeat, summed. */
int64_t report_total_rejects(const report_t *r);
/* Message time from the first data message to the last (s). */
double report_sim_seconds(const report_t *r);

/* Root mean square of a column over the rows where it is finite. */
static inline double col_rms(const table_t *t, int col)
{
    double s = 0;
    long n = 0;
    for (long i = 0; i < table_rows(t); i++) {
        double v = table_at(t, i, col);
        if (isfinite(v)) {
            s += v * v;
            n++;
        }
    }
    return n ? sqrt(s / (double)n) : NAN;
}
static inline double col_max_abs(const table_t *t, int col)
{
    double m = NAN;
    for (long i = 0; i < table_rows(t); i++)
        m = max_finite(m, fabs(table_at(t, i, col)));
    return m;
}

/* The processes' names (keys of r->procs), sorted; g_ptr_array_free(, TRUE) it. */
GPtrArray *report_sorted_procs(const report_t *r);

/* ---- the arms' metrics (report_metrics.c) --------------------------------- */

/* One PLANT_TRUTH sample into r->perf (report_add_truth calls it). */
void report_metrics_add_truth(report_t *r, double t, const hil_plant_truth_t *m);
/* The metrics' block of summary.json (",\n  \"key\": ..." lines; report_write_json
 * calls it) and of summary.txt (report_print_summary calls it). */
void report_metrics_json(const report_t *r, FILE *f);
void report_metrics_text(const report_t *r, FILE *out);

/* ---- the log (report_log.c) and its CSV exports (report_csv.c) ------------- */

/* --csv: one file per exported channel. The caller must call
 * report_csv_destroy(). channels: the --csv values, each comma-separated
 * (NULL: none); the files go into dir. */
typedef struct report_csv report_csv_t;
report_csv_t *report_csv_create(char **channels, const char *dir);
void report_csv_destroy(report_csv_t *c);
/* A decoded message of type on channel: a row of channel's file when it is
 * exported and *rc is still REPORT_EXIT_OK (the file made at the channel's
 * first message; a message of another type is skipped). *rc becomes
 * REPORT_EXIT_RUNTIME when a file cannot be made. */
void report_csv_add(report_csv_t *c, const char *channel, const hil_msg_type_t *type, const void *msg, int *rc);
/* Closes the files: a line on stderr for a channel without a decodable
 * message (unless *rc is REPORT_EXIT_RUNTIME), REPORT_EXIT_RUNTIME when a
 * file could not be written. */
void report_csv_finish(report_csv_t *c, int *rc);

/* Every event of log (path: its name, for messages) into r and csv: each
 * message decoded through hil_msg_decode() goes to its report_add_*(), and
 * every event is counted (report_count). A damaged stretch is named on
 * stderr (the first also in r) and skipped. */
void report_read_log(report_t *r, hil_log_t *log, const char *path, report_csv_t *csv, int *rc);

/* ---- figures (report_plot.c) ----------------------------------------------- */

typedef struct series {
    const char *csv; /* file in the output directory */
    int col;         /* 1-based gnuplot column of y; x is column 1 */
    char title[48];
    int color, dash;
    int band_col;    /* > 0: a shaded band y +- 3 * this column instead of a line */
    int band_lo_col; /* > 0: the band's lower side y - 3 * this column instead */
} series_t;

typedef struct panel {
    const char *title, *ylabel;
    series_t s[24];
    int n;
    double ymin, ymax; /* the y range when ymin < ymax, else autoscaled */
    int zero;          /* draw the zero line (truth, for an error) */
    int nokey;
    char title_buf[112]; /* a title made for this figure (title points here) */
} panel_t;

extern const char *const report_xyz[3]; /* "x", "y", "z" */

void report_panel_add(panel_t *p, const char *csv, int col, const char *title, int color, int dash);

/* One figure: its tables as CSV files (thinned to about 20000 rows), then
 * NAME.gp for panels (ncols to a row) and gnuplot on it in dir, which draws
 * NAME.png and NAME.pdf; *written counts it. 0, or -1 with a line on stderr. */
int report_figure_grid(const char *dir, const char *name, const char *title, const panel_t *panels, int np, int ncols,
                       const table_t *const *tables, const char *const *files, int nt, int *written);
/* The same, one panel to a row. */
int report_figure(const char *dir, const char *name, const char *title, const panel_t *panels, int np,
                  const table_t *const *tables, const char *const *files, int nt, int *written);

/* Each figure when it has data (report_write_figures calls them in this
 * order): 0 (*written counted), or -1. */
int report_fig7_closed_loop(const report_t *r, const char *dir, int *written);
int report_fig8_estimation(const report_t *r, const char *dir, int *written);
int report_fig_camera_error(const report_t *r, const char *dir, int *written);
int report_fig_rig_equivalence(const report_t *r, const char *dir, int *written);
int report_fig_joints(const report_t *r, const char *dir, int *written);
int report_fig_carrier_rate(const report_t *r, const char *dir, int *written);
int report_fig_invariants(const report_t *r, const char *dir, int *written);
int report_fig_error_budget(const report_t *r, const char *dir, int *written);

/* ---- the error budget (report_budget.c) ------------------------------------ */

/* The budget table's columns (r->budget). */
void report_budget_init(table_t *t);
/* One OK frame: meas, the rig's T_CM and space truth's at its stamp; its
 * latency share is set later (report_budget_set_latency()), once the log's
 * PLANT_TRUTH reaches the publication time. The row's index. */
long report_budget_add(report_t *r, double t, const hil_camera_pose_t *m, hil_xform_t meas, hil_xform_t T_rig,
                       hil_xform_t T_space);
/* Row's latency share: space truth at publication against at the stamp. */
void report_budget_set_latency(report_t *r, long row, hil_xform_t T_space_pub, hil_xform_t T_space);
typedef struct budget_pending {
    long row;
    int64_t t_pub; /* us */
    hil_xform_t T_space;
} budget_pending_t;
/* The budget in summary.txt, and as the "error_budget" member of summary.json
 * (",\n  \"error_budget\": {...}"). */
void report_budget_print(const report_t *r, FILE *out);
void report_budget_json(const report_t *r, FILE *f);

/* ---- the video (video.c) ------------------------------------------------------ */

/* --video: OUT_DIR/video.mp4 and OUT_DIR/video_views.ini of the log at
 * log_path, read again (r: its report, read already; run_dir: its configs,
 * or NULL). A REPORT_EXIT_* status, its problems on stderr. */
int report_video_write(const report_t *r, const char *run_dir, const char *log_path, const char *out_dir,
                       const report_video_args_t *a);
