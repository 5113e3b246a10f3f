/* Plausibility of a camera pose against the set's own state
 * (estimator/est_plaus.h, docs/CONTROLLER.md "Pose plausibility"). */
#include "estimator/est_plaus.h"

#include <math.h>
#include <string.h>

#include "camera/pose_floor.h"
#include "common/hil_genjac.h"

/* Carriers the reaction is evaluated for: the nominal one scaled by these
 * (hil_robot_set_base_scaled(): inertia with the mass), and a fixed base. */
static const double CARRIER_SCALE[] = {0.1, 0.3, 1.0, 3.0, 1e9};

int est_plaus_rates(const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B, double r_EC, const double *theta,
                    double *v_max, double *w_max)
{
    *v_max = *w_max = 0.0;
    for (size_t k = 0; k < sizeof CARRIER_SCALE / sizeof CARRIER_SCALE[0]; k++) {
        hil_robot_t r = *robot;
        hil_robot_set_base_scaled(&r, m0_nom * CARRIER_SCALE[k], b0_nom_B);
        hil_gj_state_t s = {.q_IB = {1, 0, 0, 0}};
        memcpy(s.theta, theta, sizeof s.theta);
        double J[6 * HIL_NJ];
        if (hil_gj_jacobian(&r, &s, J) != 0)
            return -1;
        double v = 0.0, w = 0.0;
        for (int i = 0; i < HIL_NJ; i++) {
            double jv = hypot(hypot(J[0 * HIL_NJ + i], J[1 * HIL_NJ + i]), J[2 * HIL_NJ + i]);
            double jw = hypot(hypot(J[3 * HIL_NJ + i], J[4 * HIL_NJ + i]), J[5 * HIL_NJ + i]);
            /* camera point: v_C = v_E + omega_E x r_EC, |.| <= |v_E| + |omega_E| |r_EC| per column */
            v += robot->theta_dot_max[i] * (jv + jw * r_EC);
            w += robot->theta_dot_max[i] * jw;
        }
        *v_max = fmax(*v_max, v);
        *w_max = fmax(*w_max, w);
    }
    return isfinite(*v_max) && isfinite(*w_max) ? 0 : -1;
}

void est_plaus_bound(double v, double w, double p_ref, double t, double *dp, double *dphi)
{
    /* |d/dt p_CM| <= v + w |p_CM| (p_CM = R_CI (r_M - r_C)): Gronwall from
     * |p_CM(0)| = p_ref gives |p(t) - p(0)| <= (p_ref + v / w)(e^{w t} - 1),
     * v t when w = 0 */
    *dp = w > 0.0 ? (p_ref + v / w) * expm1(w * t) : v * t;
    *dphi = w * t;
}

void est_plaus_init(est_plaus_t *pl, const est_plaus_cfg_t *cfg)
{
    memset(pl, 0, sizeof *pl);
    pl->cfg = *cfg;
}

int est_plaus_tags_ok(const est_plaus_t *pl, int n_tags, const int32_t *ids)
{
    if (!pl->cfg.enabled)
        return 1;
    for (int i = 0; i < n_tags; i++) {
        int found = 0;
        for (int k = 0; k < pl->cfg.n_ids && !found; k++)
            found = pl->cfg.ids[k] == ids[i];
        if (!found)
            return 0;
    }
    return 1;
}

static double cov_trace(const double *cov, int off)
{
    return cov[(off + 0) * 6 + off + 0] + cov[(off + 1) * 6 + off + 1] + cov[(off + 2) * 6 + off + 2];
}

est_plaus_result_t est_plaus_check(const est_plaus_t *pl, const est_plaus_pose_t *in, int have_vw, double v, double w,
                                   est_plaus_why_t *why)
{
    if (why)
        *why = (est_plaus_why_t){0};
    if (!pl->cfg.enabled)
        return EST_PLAUS_OK;
    double trp = cov_trace(in->cov, 3), trr = cov_trace(in->cov, 0);
    if (!isfinite(trp) || !isfinite(trr) || !isfinite(in->exposure_s))
        return EST_PLAUS_NONFINITE;
    if (trp < 0.0 || trr < 0.0 || in->exposure_s < 0.0)
        return EST_PLAUS_RANGE;
    if (pl->cfg.cov_floor) {
        hil_xform_t T = hil_xform(hil_quat_to_mat3(hil_quat_normalize(in->q_CM)), in->p_CM);
        double ratio = camera_pose_cov_ratio(&pl->cfg.K, &pl->cfg.bundle, T, in->cov);
        if (why)
            why->cov_ratio = ratio;
        if (isnan(ratio))
            return EST_PLAUS_NONFINITE;
        /* written so that a NaN fails; -1 (not positive definite) is below too */
        if (!(ratio >= EST_PLAUS_COV_FLOOR_TOL))
            return EST_PLAUS_COV_FLOOR;
    }
    if (!have_vw || !pl->have_ref)
        return EST_PLAUS_OK; /* nothing to bound with (the reference is set on commit) */
    v = fmax(v, pl->v) + pl->cfg.v_target;
    w = fmax(w, pl->w) + pl->cfg.w_target;
    /* the pose is a mean over its exposure, centred on utime: each end is
     * off its stamp by up to half its exposure */
    double t = fabs((double)(in->utime - pl->utime)) * 1e-6 + 0.5 * (in->exposure_s + pl->exposure_s);
    double dp_max, dphi_max;
    est_plaus_bound(v, w, hil_v3_norm(pl->p_CM), t, &dp_max, &dphi_max);
    dp_max += pl->cfg.k_sigma * sqrt(trp + pl->tr_p);
    dphi_max += pl->cfg.k_sigma * sqrt(trr + pl->tr_r);
    double dp = hil_v3_norm(hil_v3_sub(in->p_CM, pl->p_CM));
    hil_quat_t dq = hil_quat_mul(hil_quat_conj(pl->q_CM), hil_quat_normalize(in->q_CM));
    double dphi = 2.0 * atan2(sqrt(dq.x * dq.x + dq.y * dq.y + dq.z * dq.z), fabs(dq.w));
    if (why) {
        why->dp = dp;
        why->dp_max = dp_max;
        why->dphi = dphi;
        why->dphi_max = dphi_max;
        why->t = t;
    }
    /* written so that a NaN fails */
    if (!(dp <= dp_max) || !(dphi <= dphi_max))
        return EST_PLAUS_JUMP;
    return EST_PLAUS_OK;
}

void est_plaus_commit(est_plaus_t *pl, const est_plaus_pose_t *in, int have_vw, double v, double w)
{
    if (!pl->cfg.enabled || !have_vw)
        return; /* no joints yet: no reference either, the next pose is taken as it comes */
    pl->v = v;
    pl->w = w;
    pl->utime = in->utime;
    pl->p_CM = in->p_CM;
    pl->q_CM = hil_quat_normalize(in->q_CM);
    pl->tr_p = cov_trace(in->cov, 3);
    pl->tr_r = cov_trace(in->cov, 0);
    pl->exposure_s = in->exposure_s;
    pl->have_ref = 1;
}

const char *est_plaus_name(est_plaus_result_t r)
{
    static const char *const n[] = {"ok", "nonfinite", "range", "tag_id", "jump", "cov_floor"};
    return (unsigned)r < sizeof n / sizeof n[0] ? n[r] : "?";
}

int est_plaus_cfg_load(const char *camera_path, const char *bundle_path, est_plaus_cfg_t *cfg, GError **err)
{
    *cfg = (est_plaus_cfg_t){.enabled = 1, .k_sigma = EST_PLAUS_K_SIGMA, .cov_floor = 1};
    if (camera_pose_floor_load(camera_path, bundle_path, &cfg->K, &cfg->bundle, err) != 0)
        return -1;
    for (int i = 0; i < cfg->bundle.n && i < EST_PLAUS_MAX_IDS; i++)
        cfg->ids[cfg->n_ids++] = cfg->bundle.tag[i].id;
    return 0;
}

void est_plaus_cfg_drift(est_plaus_cfg_t *cfg, hil_vec3_t v_t, hil_vec3_t v_t_scn, hil_vec3_t omega_t_I,
                         hil_vec3_t p_TG, hil_vec3_t p_GM)
{
    /* the target's rate as the scenario gives it (torque-free, constant in the plant) */
    double w_t = hil_v3_norm(omega_t_I), r_TM = hil_v3_norm(p_TG) + hil_v3_norm(p_GM);
    cfg->v_target = fmax(hil_v3_norm(v_t), hil_v3_norm(v_t_scn)) + w_t * r_TM;
    cfg->w_target = w_t;
}
