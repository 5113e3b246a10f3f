/* Plausibility of a camera pose against the set's own state (issue 20
 * item 4; controller.h "Plausibility", docs/CONTROLLER.md "Pose
 * plausibility"): tag ids outside the bundle, and a jump between two
 * accepted poses beyond what the arm's joint rate limits, the carrier's
 * reaction and the target's drift allow in the time between them. */
#include <math.h>
#include <string.h>

#include "common/hil_genjac.h"
#include "controller/ctl_internal.h"

/* Carriers the reaction is evaluated for: the nominal one scaled by these
 * (hil_robot_set_base_scaled(): inertia with the mass), and a fixed base. */
static const double CARRIER_SCALE[] = {0.1, 0.3, 1.0, 3.0, 1e9};

int ctl_plaus_rates(const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B, const ctl_frames_t *fr,
                    const double *theta, double *v_max, double *w_max)
{
    const double r_EC = hil_v3_norm(fr->T_EC.p);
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

void ctl_plaus_bound(double v, double w, double p_ref, double t, double *dp, double *dphi)
{
    /* |d/dt p_CM| <= v + w |p_CM| (p_CM = R_CI (r_M - r_C)): Gronwall from
     * |p_CM(0)| = p_ref gives |p(t) - p(0)| <= (p_ref + v / w)(e^{w t} - 1),
     * v t when w = 0 */
    *dp = w > 0.0 ? (p_ref + v / w) * expm1(w * t) : v * t;
    *dphi = w * t;
}

void ctl_plaus_configure(ctl_t *ctl, const ctl_plaus_cfg_t *cfg)
{
    ctl->pl = *cfg;
    ctl->pl_have_ref = 0;
}

int ctl_plaus_tags_ok(const ctl_t *ctl, int n_tags, const int32_t *ids)
{
    if (!ctl->pl.enabled)
        return 1;
    for (int i = 0; i < n_tags; i++) {
        int found = 0;
        for (int k = 0; k < ctl->pl.n_ids && !found; k++)
            found = ctl->pl.ids[k] == ids[i];
        if (!found)
            return 0;
    }
    return 1;
}

static double cov_trace(const double *cov, int off)
{
    return cov[(off + 0) * 6 + off + 0] + cov[(off + 1) * 6 + off + 1] + cov[(off + 2) * 6 + off + 2];
}

/* The speed bounds at the configuration of time t (the joints nearest it),
 * -1 when no joint state is there. */
static int rates_at(const ctl_t *ctl, int64_t t, double *v, double *w)
{
    double th[HIL_NJ], thd[HIL_NJ];
    hil_quat_t q;
    hil_vec3_t om;
    if (ctl_meas_at(ctl, t, th, thd, &q, &om) != 0) {
        if (!ctl->m.have_joints)
            return -1;
        memcpy(th, ctl->m.theta, sizeof th);
    }
    return ctl_plaus_rates(&ctl->robot, ctl->m0_nom, ctl->b0_nom_B, &ctl->fr, th, v, w);
}

ctl_input_t ctl_plaus_check(ctl_t *ctl, const ctl_camera_in_t *in, ctl_plaus_why_t *why)
{
    if (why)
        *why = (ctl_plaus_why_t){0};
    if (!ctl->pl.enabled)
        return CTL_IN_OK;
    double trp = cov_trace(in->cov, 3), trr = cov_trace(in->cov, 0);
    if (!isfinite(trp) || !isfinite(trr) || !isfinite(in->exposure_s))
        return CTL_IN_NONFINITE;
    if (trp < 0.0 || trr < 0.0 || in->exposure_s < 0.0)
        return CTL_IN_RANGE;
    double v = 0, w = 0;
    if (rates_at(ctl, in->utime, &v, &w) != 0)
        return CTL_IN_OK; /* no configuration yet: nothing to bound with (the reference is set on commit) */
    if (!ctl->pl_have_ref)
        return CTL_IN_OK;
    const ctl_plaus_ref_t *r = &ctl->pl_ref;
    v = fmax(v, r->v) + ctl->pl.v_target;
    w = fmax(w, r->w) + ctl->pl.w_target;
    /* the pose is a mean over its exposure, centred on utime: each end is
     * off its stamp by up to half its exposure */
    double t = fabs((double)(in->utime - r->utime)) * 1e-6 + 0.5 * (in->exposure_s + r->exposure_s);
    double dp_max, dphi_max;
    ctl_plaus_bound(v, w, hil_v3_norm(r->p_CM), t, &dp_max, &dphi_max);
    dp_max += ctl->pl.k_sigma * sqrt(trp + r->tr_p);
    dphi_max += ctl->pl.k_sigma * sqrt(trr + r->tr_r);
    double dp = hil_v3_norm(hil_v3_sub(in->p_CM, r->p_CM));
    hil_quat_t dq = hil_quat_mul(hil_quat_conj(r->q_CM), hil_quat_normalize(in->q_CM));
    double dphi = 2.0 * atan2(sqrt(dq.x * dq.x + dq.y * dq.y + dq.z * dq.z), fabs(dq.w));
    if (why)
        *why = (ctl_plaus_why_t){.dp = dp, .dp_max = dp_max, .dphi = dphi, .dphi_max = dphi_max, .t = t};
    /* written so that a NaN fails */
    if (!(dp <= dp_max) || !(dphi <= dphi_max))
        return CTL_IN_JUMP;
    return CTL_IN_OK;
}

void ctl_plaus_commit(ctl_t *ctl, const ctl_camera_in_t *in)
{
    if (!ctl->pl.enabled)
        return;
    ctl_plaus_ref_t *r = &ctl->pl_ref;
    if (rates_at(ctl, in->utime, &r->v, &r->w) != 0)
        return; /* no joints yet: no reference either, the next pose is taken as it comes */
    r->utime = in->utime;
    r->p_CM = in->p_CM;
    r->q_CM = hil_quat_normalize(in->q_CM);
    r->tr_p = cov_trace(in->cov, 3);
    r->tr_r = cov_trace(in->cov, 0);
    r->exposure_s = in->exposure_s;
    ctl->pl_have_ref = 1;
}
