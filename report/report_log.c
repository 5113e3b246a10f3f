/* The log reader (report_internal.h): a run's lcmlog, event by event, into
 * the series the figures and summaries use: what each message adds to the
 * report (report_add_*, report.h) and the tables' columns. */
#include "report/report_internal.h"

#include <string.h>

#include "common/hil_clock.h"
#include "common/hil_msg.h"
#include "estimator/estimator.h"

/* The controller's abort mode (controller_status_t), should this build's
 * type predate it. */
#ifndef HIL_CONTROLLER_STATUS_T_MODE_ABORT
#define HIL_CONTROLLER_STATUS_T_MODE_ABORT 4
#endif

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

static const char *const kTruthCols[] = {
    "t_s", "com_drift_m", "p_lin_Ns", "h_drift_Nms", "omega0_Bx_rad_s", "omega0_By_rad_s", "omega0_Bz_rad_s"};
static const char *const kFig7Cols[] = {"t_s",       "dPx_mm",    "dPy_mm",     "dPz_mm", "dPhix_deg",
                                        "dPhiy_deg", "dPhiz_deg", "dP_norm_mm", "chi_deg"};
static const char *const kCtlCols[] = {"t_s",       "dPx_mm",    "dPy_mm",    "dPz_mm",
                                       "dPhix_deg", "dPhiy_deg", "dPhiz_deg", "mode"};
static const char *const kJsCols[] = {"t_s",  "rate1", "rate2", "rate3", "rate4", "rate5", "rate6",
                                      "err1", "err2",  "err3",  "err4",  "err5",  "err6"};
static const char *const kGyCols[] = {"t_s", "omega_Bx_rad_s", "omega_By_rad_s", "omega_Bz_rad_s"};
/* Figure 8's data per method: errors against the scenario's [truth], the
 * method's own 1 sigma and the Cramer-Rao bound of the same data, NaN where
 * the estimate has none (mass_estimate_t: sigma < 0 not yet, crb <= 0 none). */
static const char *const kEstCols[] = {"t_s",
                                       "dm0_kg",
                                       "db0x_mm",
                                       "db0y_mm",
                                       "db0z_mm",
                                       "sigma_m0_kg",
                                       "sigma_b0x_mm",
                                       "sigma_b0y_mm",
                                       "sigma_b0z_mm",
                                       "in_use",
                                       "m0_kg",
                                       "crb_m0_kg",
                                       "crb_b0x_mm",
                                       "crb_b0y_mm",
                                       "crb_b0z_mm",
                                       "n_refused",
                                       "sigma_m0_below_kg",
                                       "gamma_per_kg",
                                       "sigma_gamma_per_kg"};
static const char *const kCamCols[] = {"t_s",        "ex_mm",       "ey_mm",  "ez_mm",    "eang_deg",
                                       "e2e_pos_mm", "e2e_ang_deg", "n_tags", "reproj_px"};
static const char *const kRigCols[] = {"t_s", "track_err_mm", "track_err_deg", "state"};
static const char *const kPerfCols[] = {"t_s", "carrier_angle_deg", "sum_abs_theta_dot_rad_s", "sum_abs_tau_Nm"};

enum { TR_T, TR_COM, TR_PLIN, TR_H, TR_W0 };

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
    report_budget_init(&r->budget);
    TABLE_INIT(r->perf, kPerfCols);
    for (int i = 0; i < N_METHODS; i++)
        TABLE_INIT(r->est[i], kEstCols);
    r->truth_poses = g_array_new(FALSE, FALSE, sizeof(stamped_t));
    r->rig_poses = g_array_new(FALSE, FALSE, sizeof(stamped_t));
    r->budget_pending = g_array_new(FALSE, FALSE, sizeof(budget_pending_t));
    r->com_drift = r->p_lin_max = r->h_drift = NAN;
    r->capture_time = r->abort_time = NAN;
    r->window_end = INT64_MAX;
    r->last_mode = -1;
    r->method_in_use = -1;
    r->rtf = NAN;
    r->damage_offset = -1;
    r->floods = g_array_new(FALSE, FALSE, sizeof(report_flood_t));
    return r;
}

void report_destroy(report_t *r)
{
    if (!r)
        return;
    g_hash_table_destroy(r->channels);
    g_hash_table_destroy(r->procs);
    table_t *all[] = {&r->truth, &r->fig7, &r->ctl, &r->js, &r->gy, &r->cam, &r->rig, &r->budget, &r->perf};
    for (size_t i = 0; i < G_N_ELEMENTS(all); i++)
        table_free(all[i]);
    for (int i = 0; i < N_METHODS; i++)
        table_free(&r->est[i]);
    g_array_free(r->truth_poses, TRUE);
    g_array_free(r->rig_poses, TRUE);
    g_array_free(r->budget_pending, TRUE);
    g_free(r->first_fault);
    g_free(r->damage_reason);
    g_free(r->end_reason);
    g_free(r->end_detail);
    g_array_free(r->floods, TRUE);
    g_free(r);
}

int report_flood_parse(const char *line, report_flood_t *out)
{
    report_flood_t f;
    memset(&f, 0, sizeof f);
    long long a, rt, q;
    int burst;
    if (sscanf(line, "%63[^:]: inflow %63s declared %lf Hz burst %d source %23s accepted %lld rate %lld queue %lld",
               f.process, f.channel, &f.declared_hz, &burst, f.source, &a, &rt, &q) != 8)
        return -1;
    f.accepted = a;
    f.rate = rt;
    f.queue = q;
    *out = f;
    return 0;
}

void report_add_flood(report_t *r, const report_flood_t *f) { g_array_append_val(r->floods, *f); }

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

/* M in C by space truth at t (PLANT_TRUTH and the nominal frames). 0 or -1. */
static int space_T_CM(const report_t *r, int64_t t, hil_xform_t *T_CM)
{
    hil_xform_t A, B;
    if (!r->scene.have_frames || stamped_interp(r->truth_poses, t, CAM_REF_GAP_US, &A, &B) != 0)
        return -1;
    *T_CM = hil_xform_mul(hil_xform_mul(hil_xform_inverse(r->scene.T_EC), hil_xform_mul(hil_xform_inverse(A), B)),
                          r->scene.T_GM);
    return 0;
}

/* The budget rows published at or before the newest PLANT_TRUTH (at
 * utime): their latency share, space truth at publication against at
 * the stamp. */
static void budget_resolve(report_t *r, int64_t utime)
{
    while (r->budget_pending_head < r->budget_pending->len) {
        const budget_pending_t *p = &g_array_index(r->budget_pending, budget_pending_t, r->budget_pending_head);
        if (p->t_pub > utime)
            break;
        hil_xform_t T_pub;
        if (space_T_CM(r, p->t_pub, &T_pub) == 0)
            report_budget_set_latency(r, p->row, T_pub, p->T_space);
        r->budget_pending_head++;
    }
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
    report_metrics_add_truth(r, t, m);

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
                                         dPhi.x * REPORT_RAD2DEG,
                                         dPhi.y * REPORT_RAD2DEG,
                                         dPhi.z * REPORT_RAD2DEG,
                                         hil_v3_norm(dP) * 1e3,
                                         hil_v3_norm(dPhi) * REPORT_RAD2DEG};
    table_row(&r->fig7, f);
    stamped_t s = {m->utime, T_IE, T_IG};
    if (!r->truth_poses->len || m->utime > g_array_index(r->truth_poses, stamped_t, r->truth_poses->len - 1).utime) {
        g_array_append_val(r->truth_poses, s);
        budget_resolve(r, m->utime);
    }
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
                                          m->dPhi_I[0] * REPORT_RAD2DEG,
                                          m->dPhi_I[1] * REPORT_RAD2DEG,
                                          m->dPhi_I[2] * REPORT_RAD2DEG,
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
    if ((r->captured || r->aborted) && r->window_end == INT64_MAX)
        r->window_end = m->utime + (int64_t)(HIL_VERDICT_AFTER_S * 1e6 + 0.5);
    r->last_mode = m->mode;
}

/* A sigma or bound of mass_estimate_t: <= 0 (or not finite) means none. A
 * sigma of 0 is taken as none too: no estimator from noisy data has one, and
 * a message that predates the field carries 0. */
static double positive_or_nan(double v) { return isfinite(v) && v > 0 ? v : NAN; }

void report_add_estimate(report_t *r, const hil_mass_estimate_t *m)
{
    int k = ((m->method % N_METHODS) + N_METHODS) % N_METHODS;
    if (m->in_use)
        r->method_in_use = k;
    double t = rel_t(r, m->utime);
    if (!r->scene.have_mass)
        return;
    /* Eq. 60, against the true mass at the estimate's time (a [mass_change]) */
    double m0_true = hil_scn_m0_at(r->scene.m0, &r->scene.mass_change, t);
    double row[G_N_ELEMENTS(kEstCols)] = {t,
                                          m->m0 - m0_true,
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
                                          (double)m->n_refused,
                                          NAN,
                                          m->gamma,
                                          m->sigma_gamma > 0.0 ? m->sigma_gamma : NAN};
    double below, above;
    est_sigma_m0_sides(m->gamma, m->sigma_gamma, &below, &above);
    if (m->sigma_gamma >= 0.0 && m->sigma_m0 > 0.0)
        row[EST_SIG_M0_BELOW] = below;
    table_row(&r->est[k], row);
}

void report_add_rig_state(report_t *r, const hil_rig_state_t *m)
{
    /* track_err_* are -1 while the rig has no truth to reproduce */
    double row[G_N_ELEMENTS(kRigCols)] = {rel_t(r, m->utime), m->track_err_m >= 0 ? m->track_err_m * 1e3 : NAN,
                                          m->track_err_rad >= 0 ? m->track_err_rad * REPORT_RAD2DEG : NAN,
                                          (double)m->state};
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
    hil_xform_t A, B, T_rig, T_space;
    int have_rig = 0, have_space = 0;
    if (stamped_interp(r->rig_poses, m->utime, CAM_REF_GAP_US, &A, &B) == 0) {
        hil_xform_t T_CM = T_rig = hil_xform_mul(hil_xform_inverse(A), B);
        have_rig = 1;
        hil_vec3_t dp;
        double ang;
        pose_error(meas, T_CM, &dp, &ang);
        row[1] = dp.x * 1e3;
        row[2] = dp.y * 1e3;
        row[3] = dp.z * 1e3;
        row[4] = ang * REPORT_RAD2DEG;
    }
    /* End to end, against space truth: rig reproduction and camera together. */
    if (r->scene.have_frames && stamped_interp(r->truth_poses, m->utime, CAM_REF_GAP_US, &A, &B) == 0) {
        hil_xform_t T_EG = hil_xform_mul(hil_xform_inverse(A), B);
        hil_xform_t T_CM = T_space =
            hil_xform_mul(hil_xform_mul(hil_xform_inverse(r->scene.T_EC), T_EG), r->scene.T_GM);
        have_space = 1;
        hil_vec3_t dp;
        double ang;
        pose_error(meas, T_CM, &dp, &ang);
        row[5] = hil_v3_norm(dp) * 1e3;
        row[6] = ang * REPORT_RAD2DEG;
    }
    table_row(&r->cam, row);
    if (have_rig && have_space) {
        /* the latency share once PLANT_TRUTH reaches the publication time */
        budget_pending_t p = {report_budget_add(r, t, m, meas, T_rig, T_space),
                              m->utime + llround(fmax(m->latency_s, 0.0) * 1e6), T_space};
        g_array_append_val(r->budget_pending, p);
        budget_resolve(r, g_array_index(r->truth_poses, stamped_t, r->truth_poses->len - 1).utime);
    }
}
/* ---- the log ------------------------------------------------------------------- */

/* Typed adders behind one signature, dispatched on the message's type. */
#define ADDER(fn, T)                                                                                                   \
    static void fn##_v(report_t *r, const void *m) { fn(r, (const T *)m); }
ADDER(report_add_truth, hil_plant_truth_t)
ADDER(report_add_joint_state, hil_joint_state_t)
ADDER(report_add_joint_cmd, hil_joint_cmd_t)
ADDER(report_add_gyro, hil_gyro_t)
ADDER(report_add_heartbeat, hil_heartbeat_t)
ADDER(report_add_controller, hil_controller_status_t)
ADDER(report_add_estimate, hil_mass_estimate_t)
ADDER(report_add_camera, hil_camera_pose_t)
ADDER(report_add_rig_state, hil_rig_state_t)
ADDER(report_add_rig_fault, hil_rig_fault_t)

static const struct {
    const hil_msg_type_t *type;
    void (*add)(report_t *, const void *);
} kAdders[] = {
    {HIL_MSG(hil_plant_truth_t), report_add_truth_v},      {HIL_MSG(hil_joint_state_t), report_add_joint_state_v},
    {HIL_MSG(hil_joint_cmd_t), report_add_joint_cmd_v},    {HIL_MSG(hil_gyro_t), report_add_gyro_v},
    {HIL_MSG(hil_heartbeat_t), report_add_heartbeat_v},    {HIL_MSG(hil_controller_status_t), report_add_controller_v},
    {HIL_MSG(hil_mass_estimate_t), report_add_estimate_v}, {HIL_MSG(hil_camera_pose_t), report_add_camera_v},
    {HIL_MSG(hil_rig_state_t), report_add_rig_state_v},    {HIL_MSG(hil_rig_fault_t), report_add_rig_fault_v},
};

void report_read_log(report_t *r, hil_log_t *log, const char *path, report_csv_t *csv, int *rc)
{
    hil_log_event_t ev;
    int st;
    void *msg = NULL;
    size_t msg_cap = 0;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (st == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, "hil-report: %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes: %s)\n",
                    path, d->offset, d->length, d->reason);
            if (hil_log_damaged_count(log) == 1)
                report_set_damage(r, d->offset, d->reason);
            continue;
        }
        hil_msg_peek_t pk;
        int64_t utime = ev.timestamp;
        int decoded = 0;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) == 0) {
            utime = pk.utime;
            if (pk.type->size > msg_cap) {
                msg_cap = pk.type->size;
                msg = g_realloc(msg, msg_cap);
            }
            if (hil_msg_decode(pk.type, ev.data, ev.datalen, msg) == 0) {
                decoded = 1;
                /* The run's tables end HIL_VERDICT_AFTER_S past the verdict:
                 * what follows is the stop, which the wall clock places; only
                 * the processes' last heartbeats are read on. A message is in
                 * by the time the recorder took it (the log's timestamp: the
                 * simulated step in lockstep, deterministic), not by its own
                 * stamp: a CAMERA_POSE stamped at mid-exposure is published
                 * its latency later, an estimate a controller cycle after its
                 * camera time, and either may fall after the stop. */
                int in_window = ev.timestamp <= r->window_end;
                for (size_t i = 0; i < G_N_ELEMENTS(kAdders); i++)
                    if (kAdders[i].type == pk.type && (in_window || pk.type == HIL_MSG(hil_heartbeat_t)))
                        kAdders[i].add(r, msg);
                report_csv_add(csv, ev.channel, pk.type, msg, rc);
                pk.type->decode_cleanup(msg);
            }
        }
        report_count(r, ev.channel, utime, decoded);
    }
    g_free(msg);
}
