/* The estimator's core (estimator.h, est_internal.h): its configuration
 * (load, default, check), lifetime (create, reset, destroy), names, the
 * validation of a sample and its model quantities (Eq. 26), the running
 * sums the history methods keep, and est_update, which takes a sample in
 * and dispatches to the method's solve (est_paper.c: Eq. 38-58;
 * est_rls.c: Eq. 27 by RLS; est_integral.c and estimator.c: the
 * position-level form of Eq. 5, 8, 9), then judges the candidate by its own
 * sigmas and reports it with the Cramer-Rao bound of its data (m0 by
 * Eq. 59).
 */
#include "estimator/est_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_model.h"

/* ---- configuration -------------------------------------------------------------- */

void est_config_default(est_config_t *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->method = EST_METHOD_INTEGRAL;
    cfg->window_s = 0.0;
    cfg->update_period_s = 0.0;
    cfg->gn_iterations = 1;
    cfg->forgetting = 1.0;
    cfg->cond_max = 1e8;
    cfg->min_samples = 20;
    cfg->sigma_camera_m = 1e-3;
    cfg->tau_camera_s = 0.0;
    cfg->sigma_attitude_rad = 0.0;
    cfg->sigma_gyro_rad_s = 3e-5;
    cfg->sigma_joint_rate_rad_s = 0.0;
    cfg->bound_k_sigma = 3.0;
    cfg->v_t_I = hil_v3_zero();
    cfg->dP_max = 5.0;
    cfg->omega0_max = 0.5;
    cfg->gap_max_s = 1.0;
}

int est_config_check(const est_config_t *cfg, const char **why)
{
    const char *w = NULL;
    if (!cfg)
        w = "no config";
    else if (cfg->method < 0 || cfg->method >= EST_NMETHODS)
        w = "method";
    else if (!(cfg->window_s >= 0.0) || !isfinite(cfg->window_s) ||
             (cfg->method == EST_METHOD_PAPER && !(cfg->window_s > 0.0)))
        w = "window_s (> 0 for the paper's method)";
    else if (!(cfg->update_period_s >= 0.0) || !isfinite(cfg->update_period_s))
        w = "update_period_s";
    else if (cfg->gn_iterations < 1 || cfg->gn_iterations > 50)
        w = "gn_iterations";
    else if (!(cfg->forgetting > 0.0 && cfg->forgetting <= 1.0))
        w = "forgetting";
    else if (!(cfg->cond_max > 1.0))
        w = "cond_max";
    else if (cfg->min_samples < 3)
        w = "min_samples";
    else if (!(cfg->sigma_camera_m > 0.0) || !isfinite(cfg->sigma_camera_m))
        w = "sigma_camera";
    else if (!(cfg->tau_camera_s >= 0.0) || !isfinite(cfg->tau_camera_s))
        w = "tau_camera";
    else if (!(cfg->sigma_attitude_rad >= 0.0) || !isfinite(cfg->sigma_attitude_rad))
        w = "sigma_attitude";
    else if (cfg->sigma_attitude_rad > 0.0 && cfg->tau_camera_s > 0.0)
        w = "sigma_attitude (> 0 only with tau_camera = 0: the two noise models are not combined)";
    else if (!(cfg->sigma_gyro_rad_s >= 0.0) || !isfinite(cfg->sigma_gyro_rad_s))
        w = "sigma_gyro";
    else if (!(cfg->sigma_joint_rate_rad_s >= 0.0) || !isfinite(cfg->sigma_joint_rate_rad_s))
        w = "sigma_joint_rate";
    else if (!(cfg->bound_k_sigma > 0.0) || !isfinite(cfg->bound_k_sigma))
        w = "bound_k_sigma";
    else if (!hil_v3_isfinite(cfg->v_t_I))
        w = "v_t";
    else if (!(cfg->dP_max > 0.0) || !(cfg->omega0_max > 0.0) || !(cfg->gap_max_s > 0.0))
        w = "dP_max, omega0_max, gap_max_s";
    else if (cfg->estimate_v_t && cfg->method != EST_METHOD_INTEGRAL)
        w = "estimate_v_t (the integral method only)";
    if (why)
        *why = w;
    return w ? EST_EINVAL : 0;
}

int est_config_method_in_use(hil_config_t *cfg, est_method_t *method, GError **err)
{
    const char *m = NULL;
    if (hil_config_get_string(cfg, "estimator", "method", &m, err) != 0)
        return -1;
    int mi = est_method_from_name(m);
    if (mi < 0)
        return hil_config_error_value(cfg, "estimator", "method", "paper, rls or integral", err);
    *method = (est_method_t)mi;
    return 0;
}

int est_config_load(hil_config_t *cfg, est_method_t method, est_config_t *out, GError **err)
{
    est_config_t c;
    est_config_default(&c);
    if (method < 0 || method >= EST_NMETHODS) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: no estimator method %d", hil_config_path(cfg),
                    (int)method);
        return -1;
    }
    c.method = method;
    const char *E = "estimator", *G = est_method_name(method);
    est_method_t in_use;
    double v[3];
    long it = 1, ms = 0;
    if (est_config_method_in_use(cfg, &in_use, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_camera", 1e-12, 1.0, &c.sigma_camera_m, err) != 0 ||
        hil_config_get_double_in(cfg, E, "tau_camera", 0.0, 1e6, &c.tau_camera_s, err) != 0 ||
        hil_config_get_double_opt(cfg, E, "sigma_attitude", 0.0, &c.sigma_attitude_rad, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_gyro", 0.0, 1.0, &c.sigma_gyro_rad_s, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_joint_rate", 0.0, 1.0, &c.sigma_joint_rate_rad_s, err) != 0 ||
        hil_config_get_double_in(cfg, E, "bound_k_sigma", 1e-3, 100.0, &c.bound_k_sigma, err) != 0 ||
        hil_config_get_doubles(cfg, E, "v_t", v, 3, err) != 0 ||
        hil_config_get_double_in(cfg, E, "dP_max", 1e-6, 1e3, &c.dP_max, err) != 0 ||
        hil_config_get_double_in(cfg, E, "omega0_max", 1e-9, 1e3, &c.omega0_max, err) != 0 ||
        hil_config_get_double_in(cfg, E, "gap_max_s", 1e-6, 1e6, &c.gap_max_s, err) != 0 ||
        hil_config_get_double_in(cfg, G, "update_period_s", 0.0, 1e6, &c.update_period_s, err) != 0 ||
        hil_config_get_double_in(cfg, G, "cond_max", 1.0 + 1e-9, 1e300, &c.cond_max, err) != 0 ||
        hil_config_get_int_in(cfg, G, "min_samples", 3, 1000000, &ms, err) != 0)
        return -1;
    if (!isfinite(v[0]) || !isfinite(v[1]) || !isfinite(v[2]))
        return hil_config_error_value(cfg, E, "v_t", "3 finite numbers (m/s)", err);
    if (!(c.sigma_attitude_rad >= 0.0 && c.sigma_attitude_rad <= 1.0))
        return hil_config_error_value(cfg, E, "sigma_attitude", "0 to 1 (rad)", err);
    if (c.sigma_attitude_rad > 0.0 && c.tau_camera_s > 0.0)
        return hil_config_error_value(cfg, E, "sigma_attitude",
                                      "0 while tau_camera > 0 (the two noise models are not combined)", err);
    c.v_t_I = hil_v3_load(v);
    c.min_samples = (int)ms;
    switch (method) {
    case EST_METHOD_PAPER:
        if (hil_config_get_double_in(cfg, G, "window_s", 1e-3, 1e6, &c.window_s, err) != 0 ||
            hil_config_get_int_in(cfg, G, "gn_iterations", 1, 50, &it, err) != 0)
            return -1;
        break;
    case EST_METHOD_RLS:
        if (hil_config_get_double_in(cfg, G, "forgetting", 1e-6, 1.0, &c.forgetting, err) != 0)
            return -1;
        break;
    case EST_METHOD_INTEGRAL:
        if (hil_config_get_double_in(cfg, G, "window_s", 0.0, 1e6, &c.window_s, err) != 0 ||
            hil_config_get_bool(cfg, G, "estimate_v_t", &c.estimate_v_t, err) != 0)
            return -1;
        break;
    }
    c.gn_iterations = (int)it;
    *out = c;
    return 0;
}

/* ---- lifetime -------------------------------------------------------------------- */

static int keeps_window(const est_config_t *c)
{
    return c->method == EST_METHOD_PAPER || (c->method == EST_METHOD_INTEGRAL && c->window_s > 0.0);
}

void est_reset(est_t *est)
{
    est->gamma = est->gamma_nom;
    est->b0_B = est->b0_nom_B;
    est->npts = 0;
    est->have_t0 = 0;
    est->have_solve = 0;
    est_normal_init(&est->run, est->cfg.method == EST_METHOD_INTEGRAL ? est->np : NPV);
    est_normal_init(&est->run_pos, est->np);
    est->n_acc = 0;
    memset(est->rls_SB, 0, sizeof est->rls_SB);
    est->rls_nrecent = 0;
    est->rls_given_v = 0;
    est->have_prev = 0;
    est->have_acc = 0;
    est->have_suspect = 0;
    est->n_refused = 0;
    est->dv_t = hil_v3_zero();
    est->rot_max = 0.0;
    memset(est->skipped, 0, sizeof est->skipped);
    memset(&est->last, 0, sizeof est->last);
    est_estimate_t *e = &est->last;
    e->method = est->cfg.method;
    e->status = EST_STATUS_NOMINAL;
    e->gamma = est->gamma;
    e->m0 = -1.0 / est->gamma - est->M_m;
    e->b0_B = est->b0_B;
    e->sigma_gamma = e->sigma_m0 = e->crb_m0 = -1.0;
    for (int i = 0; i < 3; i++)
        e->sigma_b0_B[i] = e->crb_b0_B[i] = -1.0;
    e->cond_A = e->cond_A_raw = INFINITY;
    e->bound_rel = e->bound_m0 = e->bound_b0 = INFINITY;
    e->v_t_I = est->cfg.v_t_I;
    for (int i = 0; i < 3; i++)
        e->sigma_v_t_I[i] = -1.0;
}

est_t *est_create(const est_config_t *cfg, const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B)
{
    if (est_config_check(cfg, NULL) != 0 || !robot || robot->n < 1 || robot->n > HIL_NJ || !(m0_nom > 0.0) ||
        !isfinite(m0_nom) || !hil_v3_isfinite(b0_nom_B))
        return NULL;
    est_t *est = calloc(1, sizeof *est);
    if (!est)
        return NULL;
    est->cfg = *cfg;
    est->np = cfg->estimate_v_t ? NPP_MAX : NPP;
    est->robot = *robot;
    est->M_m = hil_robot_arm_mass(robot);
    est->gamma_nom = -1.0 / (m0_nom + est->M_m); /* Eq. 7, Eq. 4 */
    est->b0_nom_B = b0_nom_B;
    est_reset(est);
    return est;
}

void est_destroy(est_t *est)
{
    if (!est)
        return;
    free(est->pts);
    free(est->prow);
    free(est);
}

unsigned long est_skip_count(const est_t *est, est_skip_t r)
{
    return (r >= 0 && r < EST_SKIP_COUNT) ? est->skipped[r] : 0;
}

void est_current(const est_t *est, est_estimate_t *out) { *out = est->last; }

hil_vec3_t est_b0_I(const est_estimate_t *e, hil_quat_t q_IB) { return hil_quat_rotate(q_IB, e->b0_B); }

const char *est_method_name(int method)
{
    switch (method) {
    case EST_METHOD_PAPER: return "paper";
    case EST_METHOD_RLS: return "rls";
    case EST_METHOD_INTEGRAL: return "integral";
    default: return "?";
    }
}

int est_method_from_name(const char *name)
{
    if (!name)
        return -1;
    for (int m = 0; m < EST_NMETHODS; m++)
        if (strcmp(name, est_method_name(m)) == 0)
            return m;
    return -1;
}

const char *est_status_name(int status)
{
    static const char *names[] = {"nominal", "updated", "ill_conditioned", "skipped", "held", "implausible"};
    return (status >= 0 && status < 6) ? names[status] : "?";
}

const char *est_skip_name(int reason)
{
    static const char *names[] = {"none", "invalid", "nonfinite", "quaternion", "time", "range", "outlier"};
    return (reason >= 0 && reason < EST_SKIP_COUNT) ? names[reason] : "?";
}

/* ---- one sample -------------------------------------------------------------------- */

static est_skip_t validate(const est_t *est, const est_sample_t *s)
{
    if (!s->valid)
        return EST_SKIP_INVALID;
    int n = est->robot.n;
    int fin = isfinite(s->t) && isfinite(s->q_IB.w) && isfinite(s->q_IB.x) && isfinite(s->q_IB.y) &&
              isfinite(s->q_IB.z) && hil_v3_isfinite(s->omega0_I) && hil_v3_isfinite(s->dP_I) &&
              (!s->has_v_e || hil_v3_isfinite(s->v_e_I));
    for (int i = 0; i < n; i++)
        fin = fin && isfinite(s->theta[i]) && isfinite(s->theta_dot[i]);
    if (!fin)
        return EST_SKIP_NONFINITE;
    if (fabs(hil_quat_norm(s->q_IB) - 1.0) > 1e-6)
        return EST_SKIP_QUAT;
    if (est->npts > 0 && !(s->t > est->pts[est->npts - 1].t))
        return EST_SKIP_TIME;
    if (hil_v3_norm(s->dP_I) > est->cfg.dP_max || hil_v3_norm(s->omega0_I) > est->cfg.omega0_max)
        return EST_SKIP_RANGE;
    for (int i = 0; i < n; i++)
        if (fabs(s->theta_dot[i]) > 2.0 * est->robot.theta_dot_max[i] && est->robot.theta_dot_max[i] > 0.0)
            return EST_SKIP_RANGE;
    return EST_SKIP_NONE;
}

static int make_pt(const est_t *est, const est_sample_t *s, est_pt_t *p)
{
    hil_kin_t kin;
    p->t = s->t;
    p->q_IB = hil_quat_normalize(s->q_IB);
    p->R_IB = hil_quat_to_mat3(p->q_IB);
    if (hil_kin_compute(&est->robot, p->R_IB, hil_v3_zero(), s->theta, &kin) != 0)
        return -1;
    p->omega0 = s->omega0_I;
    p->dP = s->dP_I;
    p->L_1e = kin.L_ie[1];
    p->L_hat_1e = kin.L_hat_ie[1];
    p->v_eo = hil_model_v_eo(&kin, s->theta_dot); /* Eq. 26 */
    p->v_ec = hil_model_v_ec(&kin, s->theta_dot); /* Eq. 26 */
    if (est->cfg.method == EST_METHOD_PAPER) {
        for (int j = 0; j < est->robot.n; j++) {
            double e[HIL_NJ] = {0};
            e[j] = 1.0;
            p->Jm[j] = hil_model_v_eo(&kin, e);
            p->Jhm[j] = hil_model_v_ec(&kin, e);
            p->theta[j] = s->theta[j];
        }
    }
    p->has_v_e = s->has_v_e;
    p->v_e = s->v_e_I;
    return 0;
}

static int push_pt(est_t *est, const est_pt_t *p)
{
    if (est->npts == est->cap) {
        int cap = est->cap ? 2 * est->cap : 64;
        est_pt_t *np = realloc(est->pts, (size_t)cap * sizeof *np);
        if (!np)
            return EST_ENOMEM;
        est->pts = np;
        est->cap = cap;
    }
    est->pts[est->npts++] = *p;
    return 0;
}

static void drop_front(est_t *est, int k)
{
    if (k <= 0)
        return;
    memmove(est->pts, est->pts + k, (size_t)(est->npts - k) * sizeof *est->pts);
    est->npts -= k;
}

/* Add the newest information to the running sums of the history methods. */
static void accumulate(est_t *est)
{
    int n = est->npts;
    const est_pt_t *p = &est->pts[n - 1];
    double Phi[3 * NPP_MAX], y[3], raw_Phi[3 * NPP_MAX], raw_y[3];
    double lam = est->cfg.method == EST_METHOD_RLS ? est->cfg.forgetting : 1.0;
    /* position-level information of the newest sample (Cramer-Rao), its
     * row pre-whitened for the camera's correlation */
    est_row_pos(est, p, raw_Phi, raw_y);
    memcpy(Phi, raw_Phi, sizeof Phi);
    memcpy(y, raw_y, sizeof y);
    est_whiten_pos(est, est->have_prev ? est->prev_Phi : NULL, est->prev_y, p->t - est->prev_t, Phi, y);
    est_whiten_att(est, p, Phi, y);
    memcpy(est->prev_Phi, raw_Phi, sizeof raw_Phi);
    memcpy(est->prev_y, raw_y, sizeof raw_y);
    est->prev_t = p->t;
    est->have_prev = 1;
    if (est->cfg.method == EST_METHOD_INTEGRAL) {
        est_normal_add(&est->run, Phi, y);
        est_var_camera(&est->run, Phi, est->cfg.sigma_camera_m);
    }
    est_normal_scale(&est->run_pos, lam);
    for (int i = 0; i < 3 * est->np; i++)
        Phi[i] /= est->cfg.sigma_camera_m;
    for (int i = 0; i < 3; i++)
        y[i] /= est->cfg.sigma_camera_m;
    est_normal_add(&est->run_pos, Phi, y);
    if (est->cfg.method == EST_METHOD_INTEGRAL)
        return;
    est_rls_accumulate(est, lam);
}

static double rot_from(hil_quat_t q0, const est_pt_t *pts, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        m = fmax(m, hil_quat_angle_between(q0, pts[i].q_IB));
    return m;
}

int est_update(est_t *est, const est_sample_t *sample, est_estimate_t *out)
{
    if (!est || !sample || !out)
        return EST_EINVAL;
    est_estimate_t e = est->last;
    e.skip_reason = EST_SKIP_NONE;

    est_skip_t why = validate(est, sample);
    est_pt_t p;
    if (why == EST_SKIP_NONE && make_pt(est, sample, &p) != 0)
        why = EST_SKIP_NONFINITE;
    if (why != EST_SKIP_NONE) {
        est->skipped[why]++;
        e.status = EST_STATUS_SKIPPED;
        e.skip_reason = why;
        *out = e;
        return 0;
    }
    if (!est->have_t0) {
        est->t0 = p.t;
        est->have_t0 = 1;
        est->run_t_first = p.t;
        est->q_first = p.q_IB;
        memset(est->Phi_ref, 0, sizeof est->Phi_ref);
        memset(est->y_ref, 0, sizeof est->y_ref);
        est_row_pos_abs(est, &p, est->Phi_ref, est->y_ref);
    }
    if (est->cfg.method == EST_METHOD_INTEGRAL && !keeps_window(&est->cfg) && est->have_prev) {
        /* the innovation gate on the sample's whitened position-level row */
        double Phi[3 * NPP_MAX], y[3];
        est_row_pos(est, &p, Phi, y);
        est_whiten_pos(est, est->prev_Phi, est->prev_y, p.t - est->prev_t, Phi, y);
        est_whiten_att(est, &p, Phi, y);
        int bad = est_row_outlier(est, est->np, Phi, y, est->cfg.sigma_camera_m * est->cfg.sigma_camera_m);
        if (est->have_suspect) {
            est->have_suspect = 0;
            if (bad) { /* two in a row: a lasting change, not a spike: the held one first */
                est_pt_t q = est->suspect;
                q.g = est->n_acc++;
                if (push_pt(est, &q) == 0)
                    accumulate(est);
            } else {
                est->skipped[EST_SKIP_OUTLIER]++;
            }
        } else if (bad) {
            est->have_suspect = 1;
            est->suspect = p;
            e.status = EST_STATUS_HELD;
            e.t = p.t;
            est->last.t = p.t;
            *out = e;
            return 0;
        }
    }
    p.g = est->n_acc;
    if (push_pt(est, &p) != 0) {
        e.status = EST_STATUS_SKIPPED;
        e.skip_reason = EST_SKIP_INVALID;
        *out = e;
        return EST_ENOMEM;
    }
    est->n_acc++;
    if (keeps_window(&est->cfg)) {
        int k = 0;
        while (k < est->npts - 1 && est->pts[k].t < p.t - est->cfg.window_s)
            k++;
        drop_front(est, k);
    } else {
        accumulate(est);
        est->rot_max = fmax(est->rot_max, hil_quat_angle_between(est->q_first, p.q_IB));
        if (est->npts > RLS_SPAN)
            drop_front(est, est->npts - RLS_SPAN);
    }

    e.t = p.t;
    if (est->have_solve && est->cfg.update_period_s > 0.0 &&
        p.t - est->t_last_solve < est->cfg.update_period_s - 1e-9) {
        e.status = EST_STATUS_HELD;
        est->last.t = e.t;
        *out = e;
        return 0;
    }
    est->have_solve = 1;
    est->t_last_solve = p.t;

    /* what a refusal restores (a solve commits its candidate) */
    const double gamma_prev = est->gamma, *X_prev = NULL;
    const hil_vec3_t b0_prev = est->b0_B, dv_prev = est->dv_t;
    double X_keep[NPP_MAX], C_keep[NPP_MAX * NPP_MAX];
    int acc_prev = est->have_acc;
    memcpy(X_keep, est->X_acc, sizeof X_keep);
    memcpy(C_keep, est->C_acc, sizeof C_keep);
    X_prev = X_keep;

    double cov[NPV * NPV];
    int have_cov = 0, st;
    if (est->cfg.method == EST_METHOD_PAPER)
        st = est_solve_paper(est, &e, cov, &have_cov);
    else if (keeps_window(&est->cfg))
        st = est_solve_integral_window(est, &e);
    else
        st = est_solve_history(est, &e);

    /* a candidate's own sigmas and the bound of its data (Cramer-Rao under
     * the noise model), both at the candidate */
    est_estimate_t own = e, bound = e;
    if (st == EST_STATUS_UPDATED) {
        if (keeps_window(&est->cfg)) {
            est_normal_t F;
            est_window_pos_normal(est, est->cfg.sigma_camera_m, &F);
            est_fill_sigmas(est, &F, est->gamma, est->b0_B, &bound);
        } else {
            est_fill_sigmas(est, &est->run_pos, est->gamma, est->b0_B, &bound);
        }
        if (est->cfg.method == EST_METHOD_PAPER) {
            if (have_cov)
                est_sigmas_paper(cov, est->gamma, &own);
            else
                est_sigmas_unknown(&own);
        } else if (est->cfg.method == EST_METHOD_RLS && !est->rls_given_v) {
            est_fill_sigmas_rls(est, est->gamma, est->b0_B, &own);
        } else {
            /* INTEGRAL: its generalised least squares covariance is the bound */
            own = bound;
            for (int i = 0; i < 3; i++)
                own.sigma_v_t_I[i] = est->np > NPP ? bound.sigma_v_t_I[i] : -1.0;
        }
        /* a candidate whose own interval does not bound the mass (sigma_m0
         * infinite, est_sigma_m0_of) or that has no covariance says nothing:
         * refused as uninformative, not adopted */
        if (!(own.sigma_m0 >= 0.0) || !isfinite(own.sigma_m0)) {
            st = EST_STATUS_ILL_CONDITIONED;
            est->gamma = gamma_prev;
            est->b0_B = b0_prev;
            est->dv_t = dv_prev;
            est->have_acc = acc_prev;
            memcpy(est->X_acc, X_prev, sizeof X_keep);
            memcpy(est->C_acc, C_keep, sizeof C_keep);
        }
    }

    e.status = st;
    if (st != EST_STATUS_UPDATED) {
        /* refused: the estimate and its sigmas stay those of the last
         * accepted solve (cond_A, residual, n_samples describe this one) */
        if (st == EST_STATUS_IMPLAUSIBLE || e.n_samples >= est->cfg.min_samples)
            est->n_refused++;
        e.n_refused = est->n_refused;
        est->last = e;
        *out = e;
        return 0;
    }
    e.carrier_rot_rad = keeps_window(&est->cfg) ? rot_from(est->pts[0].q_IB, est->pts, est->npts) : est->rot_max;
    e.crb_m0 = bound.sigma_m0;
    for (int i = 0; i < 3; i++)
        e.crb_b0_B[i] = bound.sigma_b0_B[i];
    e.sigma_gamma = own.sigma_gamma;
    e.sigma_m0 = own.sigma_m0;
    for (int i = 0; i < 3; i++) {
        e.sigma_b0_B[i] = own.sigma_b0_B[i];
        e.sigma_v_t_I[i] = own.sigma_v_t_I[i];
    }
    e.v_t_I = hil_v3_add(est->cfg.v_t_I, est->dv_t);
    e.ever_updated = 1;
    e.n_refused = est->n_refused;
    e.gamma = est->gamma;
    e.m0 = -1.0 / est->gamma - est->M_m; /* Eq. 59 */
    e.b0_B = est->b0_B;
    est->last = e;
    *out = e;
    return 0;
}
