/* Plausibility of a camera pose against the set's own state (issue 20
 * item 4; controller.h "Plausibility", docs/CONTROLLER.md "Pose
 * plausibility"): the checks of estimator/est_plaus.h (tag ids outside the
 * bundle, a covariance below the camera's floor, a jump between two
 * accepted poses beyond what the arm's joint rate limits, the carrier's
 * reaction and the target's drift allow in the time between them) at the
 * controller's own joint history. */
#include <math.h>
#include <string.h>

#include "controller/ctl_internal.h"

int ctl_plaus_rates(const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B, const ctl_frames_t *fr,
                    const double *theta, double *v_max, double *w_max)
{
    return est_plaus_rates(robot, m0_nom, b0_nom_B, hil_v3_norm(fr->T_EC.p), theta, v_max, w_max);
}

void ctl_plaus_bound(double v, double w, double p_ref, double t, double *dp, double *dphi)
{
    est_plaus_bound(v, w, p_ref, t, dp, dphi);
}

void ctl_plaus_configure(ctl_t *ctl, const ctl_plaus_cfg_t *cfg) { est_plaus_init(&ctl->pl, cfg); }

int ctl_plaus_tags_ok(const ctl_t *ctl, int n_tags, const int32_t *ids)
{
    return est_plaus_tags_ok(&ctl->pl, n_tags, ids);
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

static est_plaus_pose_t pose_of(const ctl_camera_in_t *in)
{
    return (est_plaus_pose_t){
        .utime = in->utime, .p_CM = in->p_CM, .q_CM = in->q_CM, .cov = in->cov, .exposure_s = in->exposure_s};
}

ctl_input_t ctl_plaus_check(ctl_t *ctl, const ctl_camera_in_t *in, ctl_plaus_why_t *why)
{
    if (why)
        *why = (ctl_plaus_why_t){0};
    if (!ctl->pl.cfg.enabled)
        return CTL_IN_OK;
    double v = 0, w = 0;
    int have_vw = rates_at(ctl, in->utime, &v, &w) == 0;
    est_plaus_pose_t p = pose_of(in);
    switch (est_plaus_check(&ctl->pl, &p, have_vw, v, w, why)) {
    case EST_PLAUS_OK: return CTL_IN_OK;
    case EST_PLAUS_NONFINITE: return CTL_IN_NONFINITE;
    case EST_PLAUS_RANGE: return CTL_IN_RANGE;
    case EST_PLAUS_TAG_ID: return CTL_IN_TAG_ID;
    case EST_PLAUS_COV_FLOOR: return CTL_IN_COV_FLOOR;
    case EST_PLAUS_JUMP:
    default: return CTL_IN_JUMP;
    }
}

void ctl_plaus_commit(ctl_t *ctl, const ctl_camera_in_t *in)
{
    if (!ctl->pl.cfg.enabled)
        return;
    double v = 0, w = 0;
    int have_vw = rates_at(ctl, in->utime, &v, &w) == 0;
    est_plaus_pose_t p = pose_of(in);
    est_plaus_commit(&ctl->pl, &p, have_vw, v, w);
}
