/* Run report core (tools/report.h). */
#include "report/report.h"

#include <errno.h>
#include <glib.h>
#include <math.h>
#include <string.h>

/* The controller's abort mode (controller_status_t), should this build's
 * type predate it. */
#ifndef HIL_CONTROLLER_STATUS_T_MODE_ABORT
#define HIL_CONTROLLER_STATUS_T_MODE_ABORT 4
#endif

#define N_METHODS 8 /* mass_estimate_t.method is taken modulo this */
#define FIG_MAX_ROWS 20000 /* figure data are thinned to about this many rows */

static const double kRad2Deg = 180.0 / M_PI;

/* ---- tables: named columns of doubles, one per figure's CSV ---------------- */

typedef struct table {
    int ncol;
    const char *const *cols;
    GArray *v; /* row-major doubles */
} table_t;

static void table_init(table_t *t, const char *const *cols, int ncol)
{
    t->ncol = ncol;
    t->cols = cols;
    t->v = g_array_new(FALSE, FALSE, sizeof(double));
}
static void table_free(table_t *t)
{
    if (t->v)
        g_array_free(t->v, TRUE);
}
static void table_row(table_t *t, const double *row)
{
    g_array_append_vals(t->v, row, (guint)t->ncol);
}
static long table_rows(const table_t *t)
{
    return t->v ? (long)(t->v->len / (guint)t->ncol) : 0;
}
static double table_at(const table_t *t, long row, int col)
{
    return g_array_index(t->v, double, (guint)(row * t->ncol + col));
}

/* ---- time-stamped poses for lookups at a measurement's time ---------------- */

typedef struct stamped {
    int64_t utime;
    hil_xform_t a, b;
} stamped_t;

/* The last element with utime <= t, or NULL. */
static const stamped_t *stamped_at(GArray *arr, int64_t t)
{
    if (!arr->len)
        return NULL;
    const stamped_t *s = (const stamped_t *)(void *)arr->data;
    if (s[0].utime > t)
        return NULL;
    guint lo = 0, hi = arr->len - 1;
    while (lo < hi) {
        guint mid = lo + (hi - lo + 1) / 2;
        if (s[mid].utime <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return &s[lo];
}

/* The pair (a, b) at t: between the last element at or before t and the
 * next one when they are at most max_gap apart (positions linearly,
 * rotations along the great arc), else the last one held (hil-camera's own
 * rule for the rig at mid-exposure, docs/CAMERA.md). 0, or -1 (none at or
 * before t). */
static int stamped_interp(GArray *arr, int64_t t, int64_t max_gap, hil_xform_t *a, hil_xform_t *b)
{
    const stamped_t *s0 = stamped_at(arr, t);
    if (!s0)
        return -1;
    *a = s0->a;
    *b = s0->b;
    const stamped_t *end = (const stamped_t *)(void *)arr->data + arr->len;
    const stamped_t *s1 = s0 + 1;
    if (s0->utime == t || s1 >= end || s1->utime - s0->utime > max_gap)
        return 0;
    double w = (double)(t - s0->utime) / (double)(s1->utime - s0->utime);
    const hil_xform_t *x0[2] = {&s0->a, &s0->b}, *x1[2] = {&s1->a, &s1->b};
    hil_xform_t *out[2] = {a, b};
    for (int k = 0; k < 2; k++) {
        hil_quat_t q0 = hil_mat3_to_quat(x0[k]->R), q1 = hil_mat3_to_quat(x1[k]->R);
        hil_vec3_t phi = hil_quat_log(hil_quat_mul(hil_quat_conj(q0), q1));
        hil_quat_t q = hil_quat_normalize(hil_quat_mul(q0, hil_quat_exp(hil_v3_scale(phi, w))));
        *out[k] = hil_xform(hil_quat_to_mat3(q), hil_v3_add(x0[k]->p, hil_v3_scale(hil_v3_sub(x1[k]->p, x0[k]->p), w)));
    }
    return 0;
}

/* Largest gap interpolated across for the camera error: hil-camera's
 * [output] rig_timeout default (RIG_STATE 4 ms, PLANT_TRUTH 10 ms apart). */
#define CAM_REF_GAP_US 50000

typedef struct channel_stats {
    long n, n_bad;
    int64_t first_utime, last_utime;
} channel_stats_t;

typedef struct proc_stats {
    char *name;
    int8_t state;
    int64_t msgs_in, msgs_out;
    int64_t rejects[16];
    int n_rejects;
    char *detail;
} proc_stats_t;

static const char *const kTruthCols[] = {"t_s", "com_drift_m", "p_lin_Ns", "h_drift_Nms", "omega0_Bx_rad_s",
                                         "omega0_By_rad_s", "omega0_Bz_rad_s"};
static const char *const kFig7Cols[] = {"t_s", "dPx_mm", "dPy_mm", "dPz_mm", "dPhix_deg", "dPhiy_deg", "dPhiz_deg",
                                        "dP_norm_mm", "chi_deg"};
static const char *const kCtlCols[] = {"t_s", "dPx_mm", "dPy_mm", "dPz_mm", "dPhix_deg", "dPhiy_deg", "dPhiz_deg",
                                       "mode"};
static const char *const kJsCols[] = {"t_s", "rate1", "rate2", "rate3", "rate4", "rate5", "rate6",
                                      "err1", "err2", "err3", "err4", "err5", "err6"};
static const char *const kGyCols[] = {"t_s", "omega_Bx_rad_s", "omega_By_rad_s", "omega_Bz_rad_s"};
/* Figure 8's data per method: errors against the scenario's [truth], the
 * method's own 1 sigma and the Cramer-Rao bound of the same data, NaN where
 * the estimate has none (mass_estimate_t: sigma < 0 not yet, crb <= 0 none). */
static const char *const kEstCols[] = {"t_s",          "dm0_kg",       "db0x_mm",      "db0y_mm",
                                       "db0z_mm",      "sigma_m0_kg",  "sigma_b0x_mm", "sigma_b0y_mm",
                                       "sigma_b0z_mm", "in_use",       "m0_kg",        "crb_m0_kg",
                                       "crb_b0x_mm",   "crb_b0y_mm",   "crb_b0z_mm",   "n_refused"};
enum { EST_T, EST_DM0, EST_DB0, EST_SIG_M0 = 5, EST_SIG_B0, EST_IN_USE = 9, EST_M0, EST_CRB_M0, EST_CRB_B0,
       EST_N_REFUSED = 15 };
static const char *const kCamCols[] = {"t_s", "ex_mm", "ey_mm", "ez_mm", "eang_deg", "e2e_pos_mm", "e2e_ang_deg",
                                       "n_tags", "reproj_px"};
static const char *const kRigCols[] = {"t_s", "track_err_mm", "track_err_deg", "state"};

enum { TR_T, TR_COM, TR_PLIN, TR_H, TR_W0 };

struct report {
    GHashTable *channels; /* name -> channel_stats_t */
    GHashTable *procs;    /* name -> proc_stats_t */
    report_scene_t scene;
    table_t truth, fig7, ctl, js, gy, cam, rig;
    table_t est[N_METHODS];
    GArray *truth_poses; /* stamped_t: a = T_IE, b = T_IG */
    GArray *rig_poses;   /* stamped_t: a = T_LC, b = T_LM */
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
};

static void proc_free(gpointer p)
{
    proc_stats_t *s = p;
    g_free(s->name);
    g_free(s->detail);
    g_free(s);
}

#define TABLE_INIT(t, cols) table_init(&(t), (cols), (int)G_N_ELEMENTS(cols))

report_t *report_create(void)
{
    report_t *r = g_new0(report_t, 1);
    r->channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    r->procs = g_hash_table_new_full(g_str_hash, g_str_equal, NULL, proc_free);
    TABLE_INIT(r->truth, kTruthCols);
    TABLE_INIT(r->fig7, kFig7Cols);
    TABLE_INIT(r->ctl, kCtlCols);
    TABLE_INIT(r->js, kJsCols);
    TABLE_INIT(r->gy, kGyCols);
    TABLE_INIT(r->cam, kCamCols);
    TABLE_INIT(r->rig, kRigCols);
    for (int i = 0; i < N_METHODS; i++)
        TABLE_INIT(r->est[i], kEstCols);
    r->truth_poses = g_array_new(FALSE, FALSE, sizeof(stamped_t));
    r->rig_poses = g_array_new(FALSE, FALSE, sizeof(stamped_t));
    r->com_drift = r->p_lin_max = r->h_drift = NAN;
    r->capture_time = r->abort_time = NAN;
    r->last_mode = -1;
    r->method_in_use = -1;
    r->rtf = NAN;
    r->damage_offset = -1;
    return r;
}

void report_destroy(report_t *r)
{
    if (!r)
        return;
    g_hash_table_destroy(r->channels);
    g_hash_table_destroy(r->procs);
    table_t *all[] = {&r->truth, &r->fig7, &r->ctl, &r->js, &r->gy, &r->cam, &r->rig};
    for (size_t i = 0; i < G_N_ELEMENTS(all); i++)
        table_free(all[i]);
    for (int i = 0; i < N_METHODS; i++)
        table_free(&r->est[i]);
    g_array_free(r->truth_poses, TRUE);
    g_array_free(r->rig_poses, TRUE);
    g_free(r->first_fault);
    g_free(r->damage_reason);
    g_free(r);
}

void report_set_scene(report_t *r, const report_scene_t *scene)
{
    r->scene = *scene;
}

void report_set_truth(report_t *r, double m0, const double b0_B[3])
{
    r->scene.have_mass = 1;
    r->scene.m0 = m0;
    memcpy(r->scene.b0_B, b0_B, sizeof r->scene.b0_B);
}

void report_set_rtf(report_t *r, double rtf)
{
    r->rtf = rtf;
}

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

/* Seconds since the first data message of the run (heartbeats and LCM's
 * self test are not data: hil-launch stamps its heartbeat with wall time). */
static double rel_t(report_t *r, int64_t utime)
{
    if (!r->have_t0) {
        r->t0 = utime;
        r->have_t0 = 1;
    }
    if (utime > r->t_last)
        r->t_last = utime;
    return (double)(utime - r->t0) * 1e-6;
}

void report_count(report_t *r, const char *channel, int64_t utime, int decoded)
{
    channel_stats_t *s = g_hash_table_lookup(r->channels, channel);
    if (!s) {
        s = g_new0(channel_stats_t, 1);
        s->first_utime = utime;
        g_hash_table_insert(r->channels, g_strdup(channel), s);
    }
    s->n++;
    if (!decoded)
        s->n_bad++;
    s->last_utime = utime;
}

static hil_xform_t xform_of(const double p[3], const double q[4])
{
    hil_xform_t T = {hil_quat_to_mat3(hil_quat_normalize(hil_quat_load(q))), hil_v3_load(p)};
    return T;
}

/* NaN-aware maximum: a NaN sample leaves the maximum as it is. */
static double max_finite(double a, double b)
{
    if (!isfinite(b))
        return a;
    return isnan(a) ? b : fmax(a, b);
}

void report_add_truth(report_t *r, const hil_plant_truth_t *m)
{
    hil_vec3_t com = hil_v3_load(m->com_I), h = hil_v3_load(m->h_ang_I), p = hil_v3_load(m->p_lin_I);
    if (!r->have_h0 && hil_v3_isfinite(com) && hil_v3_isfinite(h)) {
        r->com0 = com;
        r->h0 = h;
        r->have_h0 = 1;
    }
    double dc = NAN, dh = NAN, pl = hil_v3_isfinite(p) ? hil_v3_norm(p) : NAN;
    if (r->have_h0) {
        dc = hil_v3_isfinite(com) ? hil_v3_norm(hil_v3_sub(com, r->com0)) : NAN;
        dh = hil_v3_isfinite(h) ? hil_v3_norm(hil_v3_sub(h, r->h0)) : NAN;
    }
    if (isfinite(dc) || isfinite(dh) || isfinite(pl))
        r->truth_finite++;
    r->com_drift = max_finite(r->com_drift, dc);
    r->h_drift = max_finite(r->h_drift, dh);
    r->p_lin_max = max_finite(r->p_lin_max, pl);
    double t = rel_t(r, m->utime);
    double row[G_N_ELEMENTS(kTruthCols)] = {t, dc, pl, dh, m->omega0_B[0], m->omega0_B[1], m->omega0_B[2]};
    table_row(&r->truth, row);

    if (!r->scene.have_capture)
        return;
    /* The true relative pose of the paper: G relative to E, in I. */
    hil_xform_t T_IE = xform_of(m->pe_I, m->q_IE);
    hil_xform_t T_IG = hil_xform_mul(xform_of(m->rt_I, m->q_IT), r->scene.T_TG);
    hil_vec3_t dP = hil_v3_sub(T_IG.p, T_IE.p);
    /* Delta Phi = chi rho of R_IG R_IE^T (Eq. 29; the same as R_IE log(R_EG)). */
    hil_vec3_t dPhi = hil_quat_log(hil_mat3_to_quat(hil_m3_mul(T_IG.R, hil_m3_transpose(T_IE.R))));
    double f[G_N_ELEMENTS(kFig7Cols)] = {t,
                                         dP.x * 1e3,
                                         dP.y * 1e3,
                                         dP.z * 1e3,
                                         dPhi.x * kRad2Deg,
                                         dPhi.y * kRad2Deg,
                                         dPhi.z * kRad2Deg,
                                         hil_v3_norm(dP) * 1e3,
                                         hil_v3_norm(dPhi) * kRad2Deg};
    table_row(&r->fig7, f);
    stamped_t s = {m->utime, T_IE, T_IG};
    if (!r->truth_poses->len || m->utime > g_array_index(r->truth_poses, stamped_t, r->truth_poses->len - 1).utime)
        g_array_append_val(r->truth_poses, s);
}

void report_add_joint_state(report_t *r, const hil_joint_state_t *m)
{
    double row[G_N_ELEMENTS(kJsCols)];
    row[0] = rel_t(r, m->utime);
    for (int i = 0; i < 6; i++) {
        double e = m->theta_dot[i] - m->theta_dot_cmd[i];
        row[1 + i] = m->theta_dot[i];
        row[7 + i] = e;
        if (isfinite(e)) {
            r->track_sq += e * e;
            r->track_n++;
        }
    }
    table_row(&r->js, row);
    r->js_samples++;
    if (m->watchdog)
        r->watchdog_samples++;
    if (m->limit_flags)
        r->limit_samples++;
}

void report_add_joint_cmd(report_t *r, const hil_joint_cmd_t *m)
{
    (void)rel_t(r, m->utime);
    r->cmd_count++;
}

void report_add_gyro(report_t *r, const hil_gyro_t *m)
{
    double row[G_N_ELEMENTS(kGyCols)] = {rel_t(r, m->utime), m->omega_B[0], m->omega_B[1], m->omega_B[2]};
    table_row(&r->gy, row);
}

void report_add_heartbeat(report_t *r, const hil_heartbeat_t *m)
{
    const char *name = m->name ? m->name : "";
    proc_stats_t *s = g_hash_table_lookup(r->procs, name);
    if (!s) {
        s = g_new0(proc_stats_t, 1);
        s->name = g_strdup(name);
        g_hash_table_insert(r->procs, s->name, s);
    }
    s->state = m->state;
    s->msgs_in = m->msgs_in;
    s->msgs_out = m->msgs_out;
    /* heartbeat_t.rejects has one entry per REJECT_* reason. */
    s->n_rejects = (int)MIN(G_N_ELEMENTS(m->rejects), G_N_ELEMENTS(s->rejects));
    memcpy(s->rejects, m->rejects, sizeof s->rejects[0] * (size_t)s->n_rejects);
    g_free(s->detail);
    s->detail = g_strdup(m->detail ? m->detail : "");
}

void report_add_controller(report_t *r, const hil_controller_status_t *m)
{
    double t = rel_t(r, m->utime);
    double row[G_N_ELEMENTS(kCtlCols)] = {t,
                                          m->dP_I[0] * 1e3,
                                          m->dP_I[1] * 1e3,
                                          m->dP_I[2] * 1e3,
                                          m->dPhi_I[0] * kRad2Deg,
                                          m->dPhi_I[1] * kRad2Deg,
                                          m->dPhi_I[2] * kRad2Deg,
                                          (double)m->mode};
    table_row(&r->ctl, row);
    if (m->mode == HIL_CONTROLLER_STATUS_T_MODE_CAPTURED && !r->captured) {
        r->captured = 1;
        r->capture_time = t;
    }
    if (m->mode == HIL_CONTROLLER_STATUS_T_MODE_ABORT && !r->aborted) {
        r->aborted = 1;
        r->abort_time = t;
    }
    r->last_mode = m->mode;
}

/* A sigma or bound of mass_estimate_t: <= 0 (or not finite) means none. A
 * sigma of 0 is taken as none too: no estimator from noisy data has one, and
 * a message that predates the field carries 0. */
static double positive_or_nan(double v)
{
    return isfinite(v) && v > 0 ? v : NAN;
}

void report_add_estimate(report_t *r, const hil_mass_estimate_t *m)
{
    int k = ((m->method % N_METHODS) + N_METHODS) % N_METHODS;
    if (m->in_use)
        r->method_in_use = k;
    double t = rel_t(r, m->utime);
    if (!r->scene.have_mass)
        return;
    /* Eq. 60 */
    double row[G_N_ELEMENTS(kEstCols)] = {t,
                                          m->m0 - r->scene.m0,
                                          (m->b0_B[0] - r->scene.b0_B[0]) * 1e3,
                                          (m->b0_B[1] - r->scene.b0_B[1]) * 1e3,
                                          (m->b0_B[2] - r->scene.b0_B[2]) * 1e3,
                                          positive_or_nan(m->sigma_m0),
                                          positive_or_nan(m->sigma_b0_B[0]) * 1e3,
                                          positive_or_nan(m->sigma_b0_B[1]) * 1e3,
                                          positive_or_nan(m->sigma_b0_B[2]) * 1e3,
                                          (double)m->in_use,
                                          m->m0,
                                          positive_or_nan(m->crb_m0),
                                          positive_or_nan(m->crb_b0_B[0]) * 1e3,
                                          positive_or_nan(m->crb_b0_B[1]) * 1e3,
                                          positive_or_nan(m->crb_b0_B[2]) * 1e3,
                                          (double)m->n_refused};
    table_row(&r->est[k], row);
}

void report_add_rig_state(report_t *r, const hil_rig_state_t *m)
{
    /* track_err_* are -1 while the rig has no truth to reproduce */
    double row[G_N_ELEMENTS(kRigCols)] = {rel_t(r, m->utime), m->track_err_m >= 0 ? m->track_err_m * 1e3 : NAN,
                                          m->track_err_rad >= 0 ? m->track_err_rad * kRad2Deg : NAN, (double)m->state};
    table_row(&r->rig, row);
    stamped_t s = {m->utime, xform_of(m->p_LC, m->q_LC), xform_of(m->p_LM, m->q_LM)};
    if (!r->rig_poses->len || m->utime > g_array_index(r->rig_poses, stamped_t, r->rig_poses->len - 1).utime)
        g_array_append_val(r->rig_poses, s);
}

void report_add_rig_fault(report_t *r, const hil_rig_fault_t *m)
{
    (void)rel_t(r, m->utime);
    if (!r->rig_faults++)
        r->first_fault = g_strdup_printf("code %d: %s", (int)m->code, m->text ? m->text : "");
}

/* Position (m) and angle (rad) between two poses. */
static void pose_error(hil_xform_t a, hil_xform_t b, hil_vec3_t *dp, double *ang)
{
    *dp = hil_v3_sub(a.p, b.p);
    *ang = hil_v3_norm(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(hil_m3_transpose(b.R), a.R))));
}

void report_add_camera(report_t *r, const hil_camera_pose_t *m)
{
    double t = rel_t(r, m->utime);
    if (m->status != HIL_CAMERA_POSE_T_STATUS_OK) {
        r->cam_not_ok++;
        return;
    }
    r->cam_ok++;
    hil_xform_t meas = xform_of(m->p_CM, m->q_CM);
    double row[G_N_ELEMENTS(kCamCols)] = {t, NAN, NAN, NAN, NAN, NAN, NAN, (double)m->n_tags, m->reproj_rms_px};
    /* Against what the camera looked at: the rig's actual camera and mockup
     * at the stamp (mid-exposure). */
    hil_xform_t A, B;
    if (stamped_interp(r->rig_poses, m->utime, CAM_REF_GAP_US, &A, &B) == 0) {
        hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(A), B);
        hil_vec3_t dp;
        double ang;
        pose_error(meas, T_CM, &dp, &ang);
        row[1] = dp.x * 1e3;
        row[2] = dp.y * 1e3;
        row[3] = dp.z * 1e3;
        row[4] = ang * kRad2Deg;
    }
    /* End to end, against space truth: rig reproduction and camera together. */
    if (r->scene.have_frames && stamped_interp(r->truth_poses, m->utime, CAM_REF_GAP_US, &A, &B) == 0) {
        hil_xform_t T_EG = hil_xform_mul(hil_xform_inverse(A), B);
        hil_xform_t T_CM =
            hil_xform_mul(hil_xform_mul(hil_xform_inverse(r->scene.T_EC), T_EG), r->scene.T_GM);
        hil_vec3_t dp;
        double ang;
        pose_error(meas, T_CM, &dp, &ang);
        row[5] = hil_v3_norm(dp) * 1e3;
        row[6] = ang * kRad2Deg;
    }
    table_row(&r->cam, row);
}

double report_com_drift(const report_t *r)
{
    return r->com_drift;
}
double report_max_linear_momentum(const report_t *r)
{
    return r->p_lin_max;
}
double report_angular_momentum_drift(const report_t *r)
{
    return r->h_drift;
}
int report_captured(const report_t *r)
{
    return r->captured;
}
double report_capture_time(const report_t *r)
{
    return r->capture_time;
}
double report_final_dP(const report_t *r)
{
    long n = table_rows(&r->fig7);
    return n ? table_at(&r->fig7, n - 1, 7) * 1e-3 : NAN;
}
double report_final_dPhi(const report_t *r)
{
    long n = table_rows(&r->fig7);
    return n ? table_at(&r->fig7, n - 1, 8) / kRad2Deg : NAN;
}
double report_final_m0(const report_t *r, int method)
{
    if (method < 0 || method >= N_METHODS)
        return NAN;
    long n = table_rows(&r->est[method]);
    return n ? table_at(&r->est[method], n - 1, 10) : NAN;
}

static const char *method_name(int k)
{
    static const char *const names[] = {"paper", "rls", "integral"};
    static const char *const other[] = {"method3", "method4", "method5", "method6", "method7"};
    return k < 3 ? names[k] : other[k - 3];
}

/* Settling time of method k's estimate: the first time after which m0 stays
 * within 1 % and every b0 axis within 5 mm of its final value. NaN if none. */
static double settle_time(const table_t *e)
{
    long n = table_rows(e);
    if (!n)
        return NAN;
    double m_f = table_at(e, n - 1, 1), b_f[3] = {table_at(e, n - 1, 2), table_at(e, n - 1, 3), table_at(e, n - 1, 4)};
    double m0_f = table_at(e, n - 1, 10);
    long i = n - 1;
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

/* The final estimate of a method against its own uncertainty, per
 * component (m0 in kg, then b0 x, y, z in mm): z = error / sigma (NaN
 * without a sigma) and the efficiency sigma / CRB (NaN without either). */
#define Z_LIMIT 3.0
typedef struct est_check {
    double err[4], sigma[4], crb[4], z[4], eff[4];
} est_check_t;

static void est_check(const table_t *e, est_check_t *c)
{
    long n = table_rows(e);
    for (int i = 0; i < 4; i++) {
        int a = i - 1;
        c->err[i] = n ? table_at(e, n - 1, i ? EST_DB0 + a : EST_DM0) : NAN;
        c->sigma[i] = n ? table_at(e, n - 1, i ? EST_SIG_B0 + a : EST_SIG_M0) : NAN;
        c->crb[i] = n ? table_at(e, n - 1, i ? EST_CRB_B0 + a : EST_CRB_M0) : NAN;
        c->z[i] = c->err[i] / c->sigma[i];
        c->eff[i] = c->sigma[i] / c->crb[i];
    }
}

/* "INCONSISTENT" when some |z| > 3 (the truth outside the 3 sigma band),
 * else "no sigma" when a component has no z, else "consistent". */
static const char *est_verdict(const est_check_t *c)
{
    int missing = 0;
    for (int i = 0; i < 4; i++) {
        if (isfinite(c->z[i]) && fabs(c->z[i]) > Z_LIMIT)
            return "INCONSISTENT";
        missing |= !isfinite(c->z[i]);
    }
    return missing ? "no sigma" : "consistent";
}

/* v with prec decimals (and its sign when sign) into buf, or "n/a" when v
 * is not finite. */
static const char *fmt_num(char *buf, size_t n, double v, int prec, int sign)
{
    if (!isfinite(v))
        g_strlcpy(buf, "n/a", n);
    else if (sign)
        g_snprintf(buf, n, "%+.*f", prec, v);
    else
        g_snprintf(buf, n, "%.*f", prec, v);
    return buf;
}

static int64_t total_rejects(const report_t *r)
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

static double sim_seconds(const report_t *r)
{
    return r->have_t0 ? (double)(r->t_last - r->t0) * 1e-6 : 0.0;
}

/* Root mean square of a column over the rows where it is finite. */
static double col_rms(const table_t *t, int col)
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
static double col_max_abs(const table_t *t, int col)
{
    double m = NAN;
    for (long i = 0; i < table_rows(t); i++)
        m = max_finite(m, fabs(table_at(t, i, col)));
    return m;
}

/* ---- figures: CSV + gnuplot script, drawn by gnuplot ---------------------- */

typedef struct series {
    const char *csv; /* file in the output directory */
    int col;         /* 1-based gnuplot column of y; x is column 1 */
    char title[48];
    int color, dash;
    int band_col; /* > 0: a shaded band y +- 3 * this column instead of a line */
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

static void panel_add(panel_t *p, const char *csv, int col, const char *title, int color, int dash)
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

static const char *const kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
                                      "#17becf"};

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
    fprintf(f, "# %s\n# Written by hil-report from the run's log. Data: the CSV files named below\n"
               "# (first line: column names). Remake %s.png and %s.pdf: gnuplot %s.gp\n",
            title, name, name, name);
    fprintf(f, "set datafile separator ','\nset encoding utf8\n");
    fprintf(f, "do for [fmt in \"png pdf\"] {\n");
    if (ncols > 1)
        fprintf(f, "  if (fmt eq \"png\") { set terminal pngcairo size %d,%d font ',10' linewidth 1.2 } "
                   "else { set terminal pdfcairo size %gin,%gin font ',8' }\n",
                500 * ncols, 290 * nrows + 90, 3.8 * ncols, 2.35 * nrows + 0.7);
    else
        fprintf(f, "  if (fmt eq \"png\") { set terminal pngcairo size 1100,%d font ',11' linewidth 1.2 } "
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
                fprintf(f, "'%s' skip 1 using 1:($%d-3*$%d):($%d+3*$%d) with filledcurves "
                           "fs transparent solid 0.25 noborder lc rgb '%s' title '%s'",
                        s->csv, s->col, s->band_col, s->col, s->band_col, color, st);
            else
                fprintf(f, "'%s' skip 1 using 1:%d with lines lw 1.5 lc rgb '%s' dt %d title '%s'", s->csv, s->col,
                        color, s->dash, st);
            g_free(st);
        }
        if (pa->zero)
            fprintf(f, "%s0 with lines lw 1.5 lc rgb 'black' dt 2 title 'truth (error 0)'", pa->n ? ", \\\n       " : "");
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
static int figure_grid(const char *dir, const char *name, const char *title, const panel_t *panels, int np,
                       int ncols, const table_t *const *tables, const char *const *files, int nt, int *written)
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
static int figure(const char *dir, const char *name, const char *title, const panel_t *panels, int np,
                  const table_t *const *tables, const char *const *files, int nt, int *written)
{
    return figure_grid(dir, name, title, panels, np, 1, tables, files, nt, written);
}

int report_write_figures(report_t *r, const char *dir)
{
    int n = 0;
    static const char *const xyz[] = {"x", "y", "z"};

    /* Figure 7: closed-loop responses, from truth when the scene is known. */
    const table_t *src7 = table_rows(&r->fig7) ? &r->fig7 : &r->ctl;
    if (table_rows(src7)) {
        const char *csv = "fig7_closed_loop.csv";
        panel_t p[2] = {{.title = "(a) Position errors {/Symbol D}P (G relative to E, in I)", .ylabel = "mm"},
                        {.title = "(b) Angle errors {/Symbol DF} = {/Symbol c}{/Symbol r} (in I)", .ylabel = "deg"}};
        for (int a = 0; a < 3; a++) {
            panel_add(&p[0], csv, 2 + a, xyz[a], a, 1);
            panel_add(&p[1], csv, 5 + a, xyz[a], a, 1);
        }
        const table_t *t[] = {src7};
        const char *files[] = {csv};
        const char *title = src7 == &r->fig7 ? "Fig. 7  Closed-loop responses (truth: PLANT\\_TRUTH and the scenario)"
                                             : "Fig. 7  Closed-loop responses (as the controller measured them)";
        if (figure(dir, "fig7_closed_loop", title, p, 2, t, files, 1, &n))
            return -1;
    }

    /* Figure 8: estimation errors, a column per method present and a row per
     * component, each with the method's own +-3 sigma band about the
     * estimate: the truth (error 0) inside the band or not is the check. */
    {
        static const char *const comp[] = {"m_0", "b_0 x", "b_0 y", "b_0 z"};
        const table_t *t[N_METHODS];
        const char *files[N_METHODS];
        char names[N_METHODS][48];
        int ks[N_METHODS], nt = 0;
        for (int k = 0; k < N_METHODS; k++) {
            if (!table_rows(&r->est[k]))
                continue;
            g_snprintf(names[nt], sizeof names[nt], "fig8_estimation_%s.csv", method_name(k));
            t[nt] = &r->est[k];
            files[nt] = names[nt];
            ks[nt++] = k;
        }
        panel_t *p = g_new0(panel_t, 4 * (nt ? nt : 1));
        for (int m = 0; m < nt; m++) {
            est_check_t c;
            est_check(t[m], &c);
            for (int i = 0; i < 4; i++) {
                panel_t *pa = &p[i * nt + m];
                char z[16], eff[16];
                g_snprintf(pa->title_buf, sizeof pa->title_buf, "(%c) %s, %s: final z = %s, σ/CRB %s", 'a' + i,
                           comp[i], method_name(ks[m]), fmt_num(z, sizeof z, c.z[i], 2, 1),
                           fmt_num(eff, sizeof eff, c.eff[i], 2, 0));
                pa->title = pa->title_buf;
                pa->ylabel = i ? "error (mm)" : "error (kg)";
                int col = 1 + (i ? EST_DB0 + i - 1 : EST_DM0), scol = 1 + (i ? EST_SIG_B0 + i - 1 : EST_SIG_M0);
                panel_add(pa, files[m], col, "error ± 3σ (the method's own σ)", m, 1);
                pa->s[pa->n - 1].band_col = scol;
                panel_add(pa, files[m], col, "error = estimate - truth", m, 1);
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
        int rc = nt ? figure_grid(dir, "fig8_estimation",
                                  "Fig. 8  Estimation errors, each with its method's own ±3σ band; y clipped per panel to "
                                  "±2 (|final error| + 3 final σ)",
                                  p, 4 * nt, nt, t, files, nt, &n)
                    : 0;
        g_free(p);
        if (rc)
            return -1;
    }

    if (table_rows(&r->cam)) {
        const char *csv = "camera_error.csv";
        panel_t p[2] = {{.title = "(a) Position error of M in C (camera - rig)", .ylabel = "mm"},
                        {.title = "(b) Attitude error", .ylabel = "deg"}};
        for (int a = 0; a < 3; a++)
            panel_add(&p[0], csv, 2 + a, xyz[a], a, 1);
        panel_add(&p[0], csv, 6, "|camera - space truth|", 3, 2);
        panel_add(&p[1], csv, 5, "camera - rig", 0, 1);
        panel_add(&p[1], csv, 7, "camera - space truth", 3, 2);
        const table_t *t[] = {&r->cam};
        const char *files[] = {csv};
        if (figure(dir, "camera_error", "Camera: measured against true pose (CAMERA\\_POSE)", p, 2, t, files, 1, &n))
            return -1;
    }
    if (table_rows(&r->rig)) {
        const char *csv = "rig_equivalence.csv";
        panel_t p[2] = {{.title = "(a) Equivalence error, position", .ylabel = "mm"},
                        {.title = "(b) Equivalence error, attitude", .ylabel = "deg"}};
        panel_add(&p[0], csv, 2, "|reproduced - commanded|", 0, 1);
        panel_add(&p[1], csv, 3, "|reproduced - commanded|", 1, 1);
        const table_t *t[] = {&r->rig};
        const char *files[] = {csv};
        if (figure(dir, "rig_equivalence", "Rig: kinematic-equivalence error (RIG\\_STATE)", p, 2, t, files, 1, &n))
            return -1;
    }
    if (table_rows(&r->js)) {
        const char *csv = "joints.csv";
        panel_t p[2] = {{.title = "(a) Joint rates (JOINT\\_STATE)", .ylabel = "rad/s"},
                        {.title = "(b) Rate tracking error (measured - set point)", .ylabel = "rad/s"}};
        for (int j = 0; j < 6; j++) {
            char lab[16];
            g_snprintf(lab, sizeof lab, "joint %d", j + 1);
            panel_add(&p[0], csv, 2 + j, lab, j, 1);
            panel_add(&p[1], csv, 8 + j, lab, j, 1);
        }
        const table_t *t[] = {&r->js};
        const char *files[] = {csv};
        if (figure(dir, "joints", "Joints", p, 2, t, files, 1, &n))
            return -1;
    }
    if (table_rows(&r->truth)) {
        panel_t p[2] = {{.title = "(a) Carrier angular rate in B (truth)", .ylabel = "rad/s"},
                        {.title = "(b) Gyro rate in B (measured)", .ylabel = "rad/s"}};
        for (int a = 0; a < 3; a++) {
            panel_add(&p[0], "carrier_truth.csv", 5 + a, xyz[a], a, 1);
            panel_add(&p[1], "carrier_gyro.csv", 2 + a, xyz[a], a, 1);
        }
        const table_t *t[] = {&r->truth, &r->gy};
        const char *files[] = {"carrier_truth.csv", "carrier_gyro.csv"};
        int np = table_rows(&r->gy) ? 2 : 1;
        if (figure(dir, "carrier_rate", "Carrier rate", p, np, t, files, np, &n))
            return -1;
        panel_t q[2] = {{.title = "(a) System centroid drift |r_g(t) - r_g(0)|", .ylabel = "m"},
                        {.title = "(b) Angular momentum drift |h(t) - h(0)|", .ylabel = "N m s"}};
        panel_add(&q[0], "carrier_truth.csv", 2, "centroid", 0, 1);
        panel_add(&q[1], "carrier_truth.csv", 4, "angular momentum", 1, 1);
        if (figure(dir, "invariants", "Invariants of the free-floating plant (PLANT\\_TRUTH)", q, 2, t, files, 1, &n))
            return -1;
    }
    return n;
}

/* ---- summaries ---------------------------------------------------------------- */

static gint str_cmp(gconstpointer a, gconstpointer b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static GPtrArray *sorted_procs(const report_t *r)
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

void report_print_summary(const report_t *r, FILE *out)
{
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
    print_num(out, "sim_s", sim_seconds(r), 3);
    print_num(out, "rtf", r->rtf, 1);
    fprintf(out, "  rejects: %" G_GINT64_FORMAT "\n  rig_faults: %ld%s%s\n", total_rejects(r), r->rig_faults,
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
        print_num(out, "final_dPhi_deg", report_final_dPhi(r) * kRad2Deg, 3);
    }
    if (table_rows(&r->ctl)) {
        fprintf(out, "capture:\n");
        fprintf(out, "  captured: %s\n", r->captured ? "yes" : "no");
        print_num(out, "capture_time_s", r->capture_time, 2);
        if (r->aborted)
            print_num(out, "abort_time_s", r->abort_time, 2);
        print_num(out, "final_dP_mm (truth)", report_final_dP(r) * 1e3, 3);
        print_num(out, "final_dPhi_deg (truth)", report_final_dPhi(r) * kRad2Deg, 3);
        long nc = table_rows(&r->ctl);
        if (nc) {
            double d[3], a[3];
            for (int i = 0; i < 3; i++) {
                d[i] = table_at(&r->ctl, nc - 1, 1 + i);
                a[i] = table_at(&r->ctl, nc - 1, 4 + i);
            }
            print_num(out, "final_dP_mm (controller)", sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), 3);
            print_num(out, "final_dPhi_deg (controller)", sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), 3);
        }
    }
    int any_est = 0;
    for (int k = 0; k < N_METHODS; k++)
        any_est |= table_rows(&r->est[k]) > 0;
    if (any_est) {
        fprintf(out, "estimates (final, against the scenario's [truth]; settle: within 1 %% / 5 mm of final):\n");
        fprintf(out, "  %-9s %10s %10s %9s %9s %9s %9s %9s %9s\n", "method", "m0_kg", "dm0_kg", "sig_m0",
                "db0x_mm", "db0y_mm", "db0z_mm", "sig_b0_mm", "settle_s");
        for (int k = 0; k < N_METHODS; k++) {
            long n = table_rows(&r->est[k]);
            if (!n)
                continue;
            const table_t *e = &r->est[k];
            double sb = fmax(table_at(e, n - 1, 6), fmax(table_at(e, n - 1, 7), table_at(e, n - 1, 8)));
            char sm[24], sbs[24];
            fprintf(out, "  %-9s %10.2f %10.2f %9s %9.2f %9.2f %9.2f %9s %9.2f%s\n", method_name(k),
                    table_at(e, n - 1, 10), table_at(e, n - 1, 1), fmt_num(sm, sizeof sm, table_at(e, n - 1, 5), 2, 0),
                    table_at(e, n - 1, 2), table_at(e, n - 1, 3), table_at(e, n - 1, 4),
                    fmt_num(sbs, sizeof sbs, sb, 2, 0), settle_time(e), k == r->method_in_use ? "  (in use)" : "");
        }
        fprintf(out, "estimates against their own sigma (final; z = error / sigma, |z| > %g: INCONSISTENT; "
                     "efficiency = sigma / CRB of the same data):\n",
                Z_LIMIT);
        fprintf(out, "  %-9s %7s %7s %7s %7s %7s %7s %7s %7s  %s\n", "method", "z_m0", "z_b0x", "z_b0y", "z_b0z",
                "eff_m0", "eff_b0x", "eff_b0y", "eff_b0z", "verdict");
        for (int k = 0; k < N_METHODS; k++) {
            if (!table_rows(&r->est[k]))
                continue;
            est_check_t c;
            est_check(&r->est[k], &c);
            char b[8][24];
            fprintf(out, "  %-9s %7s %7s %7s %7s %7s %7s %7s %7s  %s\n", method_name(k),
                    fmt_num(b[0], sizeof b[0], c.z[0], 2, 1), fmt_num(b[1], sizeof b[1], c.z[1], 2, 1),
                    fmt_num(b[2], sizeof b[2], c.z[2], 2, 1), fmt_num(b[3], sizeof b[3], c.z[3], 2, 1),
                    fmt_num(b[4], sizeof b[4], c.eff[0], 2, 0), fmt_num(b[5], sizeof b[5], c.eff[1], 2, 0),
                    fmt_num(b[6], sizeof b[6], c.eff[2], 2, 0), fmt_num(b[7], sizeof b[7], c.eff[3], 2, 0),
                    est_verdict(&c));
        }
    }
    if (table_rows(&r->cam) || r->cam_not_ok) {
        fprintf(out, "camera:\n  frames_ok: %ld  not_ok: %ld\n", r->cam_ok, r->cam_not_ok);
        print_num(out, "pos_err_rms_mm (vs rig)",
                  sqrt(pow(col_rms(&r->cam, 1), 2) + pow(col_rms(&r->cam, 2), 2) + pow(col_rms(&r->cam, 3), 2)),
 3);
        print_num(out, "pos_bias_mm x", col_mean(&r->cam, 1), 3);
        print_num(out, "pos_bias_mm y", col_mean(&r->cam, 2), 3);
        print_num(out, "pos_bias_mm z", col_mean(&r->cam, 3), 3);
        print_num(out, "att_err_rms_deg (vs rig)", col_rms(&r->cam, 4), 3);
        print_num(out, "pos_err_rms_mm (vs space truth)", col_rms(&r->cam, 5), 3);
    }
    if (table_rows(&r->rig)) {
        fprintf(out, "rig:\n");
        print_num(out, "equivalence_err_max_mm", col_max_abs(&r->rig, 1), 3);
        print_num(out, "equivalence_err_max_deg", col_max_abs(&r->rig, 2), 4);
    }

    GPtrArray *names = sorted_procs(r);
    if (names->len)
        fprintf(out, "processes (last heartbeat):\n");
    static const char *const states[] = {"starting", "running", "safe", "stopping", "error"};
    for (unsigned i = 0; i < names->len; i++) {
        const proc_stats_t *s = g_hash_table_lookup(r->procs, g_ptr_array_index(names, i));
        int64_t rej = 0;
        for (int k = 0; k < s->n_rejects; k++)
            rej += s->rejects[k];
        fprintf(out,
                "  %-14s %-8s in %-8" G_GINT64_FORMAT " out %-8" G_GINT64_FORMAT " rejects %" G_GINT64_FORMAT "%s%s\n",
                s->name, (s->state >= 0 && s->state < 5) ? states[s->state] : "?", s->msgs_in, s->msgs_out, rej,
                (s->detail && *s->detail) ? "  " : "", s->detail ? s->detail : "");
    }
    g_ptr_array_free(names, TRUE);
}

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
    fprintf(out, "  %-34s %.3f deg\n", "final |Delta Phi| (truth)", report_final_dPhi(r) * kRad2Deg);
    if (r->scene.have_mass)
        fprintf(out, "  %-34s m0 %.1f kg, b0 %.1f; %.1f; %.1f mm\n", "true carrier (scenario [truth])", r->scene.m0,
                r->scene.b0_B[0] * 1e3, r->scene.b0_B[1] * 1e3, r->scene.b0_B[2] * 1e3);
    for (int k = 0; k < N_METHODS; k++) {
        const table_t *e = &r->est[k];
        long n = table_rows(e);
        if (!n)
            continue;
        g_snprintf(buf, sizeof buf, "estimate %s%s", method_name(k), k == r->method_in_use ? " (controller's method)" : "");
        est_check_t c;
        est_check(e, &c);
        char b[8][24];
        fprintf(out, "  %-34s dm0 %+.1f kg (sigma %s), db0 %+.1f; %+.1f; %+.1f mm (sigma %s; %s; %s), "
                     "settled at %.1f s\n",
                buf, c.err[0], fmt_num(b[0], sizeof b[0], c.sigma[0], 1, 0), c.err[1], c.err[2], c.err[3],
                fmt_num(b[1], sizeof b[1], c.sigma[1], 1, 0), fmt_num(b[2], sizeof b[2], c.sigma[2], 1, 0),
                fmt_num(b[3], sizeof b[3], c.sigma[3], 1, 0), settle_time(e));
        g_snprintf(buf, sizeof buf, "consistency %s", method_name(k));
        fprintf(out, "  %-34s %s: z m0 %s, b0 %s; %s; %s (error / own sigma)", buf, est_verdict(&c),
                fmt_num(b[0], sizeof b[0], c.z[0], 2, 1), fmt_num(b[1], sizeof b[1], c.z[1], 2, 1),
                fmt_num(b[2], sizeof b[2], c.z[2], 2, 1), fmt_num(b[3], sizeof b[3], c.z[3], 2, 1));
        if (isfinite(c.eff[0]) || isfinite(c.eff[1]) || isfinite(c.eff[2]) || isfinite(c.eff[3]))
            fprintf(out, ", sigma/CRB m0 %s, b0 %s; %s; %s\n", fmt_num(b[4], sizeof b[4], c.eff[0], 2, 0),
                    fmt_num(b[5], sizeof b[5], c.eff[1], 2, 0), fmt_num(b[6], sizeof b[6], c.eff[2], 2, 0),
                    fmt_num(b[7], sizeof b[7], c.eff[3], 2, 0));
        else
            fprintf(out, ", no CRB\n");
    }
    fprintf(out, "  %-34s %.1f s\n", "simulated", sim_seconds(r));
    if (isfinite(r->rtf))
        fprintf(out, "  %-34s %.1f\n", "real-time factor", r->rtf);
    fprintf(out, "  %-34s %" G_GINT64_FORMAT "\n", "rejects (all processes)", total_rejects(r));
    fprintf(out, "  %-34s %ld%s%s\n", "rig faults", r->rig_faults, r->first_fault ? "  first: " : "",
            r->first_fault ? r->first_fault : "");
    if (r->damage_offset >= 0)
        fprintf(out, "  %-34s at byte %" G_GINT64_FORMAT " (%s)\n", "LOG DAMAGED", r->damage_offset,
                r->damage_reason ? r->damage_reason : "");
}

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
        long n = table_rows(&r->est[k]);
        if (!n)
            continue;
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, method_name(k));
        fputs(": ", f);
        if (col < 0) {
            jnum(f, settle_time(&r->est[k]));
        } else if (vec) {
            fputc('[', f);
            for (int a = 0; a < 3; a++) {
                fputs(a ? ", " : "", f);
                jnum(f, table_at(&r->est[k], n - 1, col + a) * scale);
            }
            fputc(']', f);
        } else {
            jnum(f, table_at(&r->est[k], n - 1, col) * scale);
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
        est_check_t c;
        est_check(&r->est[k], &c);
        const double *v = which ? c.eff : c.z;
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, method_name(k));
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
    jnum(f, report_final_dPhi(r) * kRad2Deg);
    fputs(",\n  \"m0_true_kg\": ", f);
    jnum(f, r->scene.have_mass ? r->scene.m0 : NAN);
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
        est_check_t c;
        est_check(&r->est[k], &c);
        fputs(first ? "" : ", ", f);
        first = 0;
        jstr(f, method_name(k));
        fputs(": ", f);
        jstr(f, est_verdict(&c));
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
            jstr(f, method_name(k));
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
    fputs(",\n  \"method_in_use\": ", f);
    if (r->method_in_use >= 0)
        jstr(f, method_name(r->method_in_use));
    else
        fputs("null", f);
    fputs(",\n  \"sim_s\": ", f);
    jnum(f, sim_seconds(r));
    fputs(",\n  \"rtf\": ", f);
    jnum(f, r->rtf);
    fprintf(f, ",\n  \"rejects\": %" G_GINT64_FORMAT ",\n  \"faults\": %ld", total_rejects(r), r->rig_faults);
    fputs(",\n  \"camera_pos_err_rms_mm\": ", f);
    jnum(f, table_rows(&r->cam) ? sqrt(pow(col_rms(&r->cam, 1), 2) + pow(col_rms(&r->cam, 2), 2) +
                                       pow(col_rms(&r->cam, 3), 2))
                                : NAN);
    fputs(",\n  \"rig_equivalence_err_max_mm\": ", f);
    jnum(f, col_max_abs(&r->rig, 1));
    fputs(",\n  \"com_drift_m\": ", f);
    jnum(f, r->com_drift);
    fputs(",\n  \"log_damaged_at\": ", f);
    if (r->damage_offset >= 0)
        fprintf(f, "%" G_GINT64_FORMAT, r->damage_offset);
    else
        fputs("null", f);
    fputs(",\n  \"processes\": {", f);
    GPtrArray *names = sorted_procs(r);
    static const char *const states[] = {"starting", "running", "safe", "stopping", "error"};
    for (unsigned i = 0; i < names->len; i++) {
        const proc_stats_t *s = g_hash_table_lookup(r->procs, g_ptr_array_index(names, i));
        int64_t rej = 0;
        for (int k = 0; k < s->n_rejects; k++)
            rej += s->rejects[k];
        fputs(i ? ", " : "", f);
        jstr(f, s->name);
        fprintf(f, ": {\"state\": ");
        jstr(f, (s->state >= 0 && s->state < 5) ? states[s->state] : "?");
        fprintf(f, ", \"rejects\": %" G_GINT64_FORMAT "}", rej);
    }
    g_ptr_array_free(names, TRUE);
    fputs("}\n}\n", f);
}
