/* The estimator's inputs (estimator.h): a sample formed from the
 * measurements (the relative pose of Eq. 28-29 from the camera and the
 * mounting frames of config/frames.ini, the carrier rate of Eq. 34 in I)
 * and the identification manoeuvre that makes the data informative. No
 * estimator state: only the public API.
 */
#include "estimator/estimator.h"

#include <math.h>
#include <string.h>

#include "common/hil_model.h"

/* ---- forming a sample (Eq. 28-30) ------------------------------------------------- */

int est_frames_load(const char *path, est_frames_t *out, GError **err)
{
    hil_frames_t f;
    if (hil_frames_load(path, &f, err) != 0)
        return -1;
    out->T_EC = hil_frames_T_EC(&f);
    out->T_GM = hil_frames_T_GM(&f);
    return 0;
}

int est_relative_pose(const hil_robot_t *robot, const est_frames_t *frames, const double *theta, hil_quat_t q_IB,
                      hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_I, hil_vec3_t *dPhi_I)
{
    if (!robot || !frames || !theta || !dP_I || !hil_v3_isfinite(p_CM) || !isfinite(hil_quat_norm(q_CM)) ||
        !(hil_quat_norm(q_CM) > 0.5) || !isfinite(hil_quat_norm(q_IB)) || !(hil_quat_norm(q_IB) > 0.5))
        return EST_EINVAL;
    hil_kin_t kin;
    if (hil_kin_compute(robot, hil_quat_to_mat3(hil_quat_normalize(q_IB)), hil_v3_zero(), theta, &kin) != 0)
        return EST_EINVAL;
    hil_xform_t T_CM = hil_xform(hil_quat_to_mat3(hil_quat_normalize(q_CM)), p_CM);
    hil_xform_t T_EG = hil_xform_mul(hil_xform_mul(frames->T_EC, T_CM), hil_xform_inverse(frames->T_GM));
    *dP_I = hil_m3_mul_v(kin.R_IE, T_EG.p); /* Eq. 28 */
    if (dPhi_I)
        *dPhi_I = hil_m3_mul_v(kin.R_IE, hil_quat_log(hil_mat3_to_quat(T_EG.R))); /* Eq. 28, 29 */
    return 0;
}

int est_sample_from_measurements(const hil_robot_t *robot, const est_frames_t *frames, double t, const double *theta,
                                 const double *theta_dot, hil_quat_t q_IB, hil_vec3_t omega_B, hil_vec3_t p_CM,
                                 hil_quat_t q_CM, est_sample_t *out)
{
    if (!out)
        return EST_EINVAL;
    memset(out, 0, sizeof *out);
    out->valid = 0;
    if (!robot || !theta || !theta_dot || !isfinite(t) || !hil_v3_isfinite(omega_B))
        return EST_EINVAL;
    out->t = t;
    for (int i = 0; i < robot->n; i++) {
        out->theta[i] = theta[i];
        out->theta_dot[i] = theta_dot[i];
    }
    out->q_IB = q_IB;
    out->omega0_I = hil_quat_rotate(hil_quat_normalize(q_IB), omega_B);
    int rc = est_relative_pose(robot, frames, theta, q_IB, p_CM, q_CM, &out->dP_I, NULL);
    if (rc != 0)
        return rc;
    out->valid = 1;
    return 0;
}

/* ---- identification manoeuvre ------------------------------------------------------ */

int est_excite_load(hil_config_t *cfg, const char *group, est_excite_t *out, GError **err)
{
    est_excite_t x;
    memset(&x, 0, sizeof x);
    if (hil_config_get_bool(cfg, group, "enabled", &x.enabled, err) != 0 ||
        hil_config_get_double_in(cfg, group, "t_start", 0.0, 1e6, &x.t_start_s, err) != 0 ||
        hil_config_get_double_in(cfg, group, "duration", 0.0, 1e6, &x.duration_s, err) != 0 ||
        hil_config_get_doubles(cfg, group, "amp_frac", x.amp_frac, HIL_NJ, err) != 0 ||
        hil_config_get_doubles(cfg, group, "period", x.period_s, HIL_NJ, err) != 0 ||
        hil_config_get_double_in(cfg, group, "sharpness", 1.0, 100.0, &x.sharpness, err) != 0)
        return -1;
    for (int i = 0; i < HIL_NJ; i++) {
        if (!(x.amp_frac[i] >= -1.0 && x.amp_frac[i] <= 1.0))
            return hil_config_error_value(cfg, group, "amp_frac", "6 signed fractions of the rate limit in [-1, 1]",
                                          err);
        if (!(x.period_s[i] > 0.0) || !isfinite(x.period_s[i]))
            return hil_config_error_value(cfg, group, "period", "6 periods > 0 s", err);
    }
    *out = x;
    return 0;
}

int est_excite_rates(const est_excite_t *ex, const hil_robot_t *robot, double t, double *theta_dot)
{
    int n = robot ? robot->n : 0;
    for (int i = 0; i < n; i++)
        theta_dot[i] = 0.0;
    if (!ex || !robot || !ex->enabled || !(t >= ex->t_start_s) || !(t <= ex->t_start_s + ex->duration_s))
        return 0;
    double tau = t - ex->t_start_s, sharp = ex->sharpness >= 1.0 ? ex->sharpness : 1.0;
    for (int i = 0; i < n; i++) {
        double w = sharp * sin(2.0 * M_PI * tau / ex->period_s[i]);
        w = w > 1.0 ? 1.0 : (w < -1.0 ? -1.0 : w);
        theta_dot[i] = ex->amp_frac[i] * robot->theta_dot_max[i] * w;
    }
    return 1;
}
