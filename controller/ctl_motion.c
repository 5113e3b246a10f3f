/* The motion law (controller.h, "kinematics calculator" and "motion
 * controller"): Eq. 28-29, Eq. 33 with the integral action, the
 * identification manoeuvre's desired pose, and a commanding cycle's rates
 * from Eq. 37. The modes that decide whether to command are ctl_mode.c. */
#include "controller/ctl_internal.h"

#include <math.h>
#include <string.h>

void ctl_relative_pose_E(const ctl_frames_t *fr, hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_E, hil_vec3_t *dPhi_E)
{
    hil_xform_t T_CM = hil_xform(hil_quat_to_mat3(hil_quat_normalize(q_CM)), p_CM);
    hil_xform_t T_EG = hil_xform_mul(hil_xform_mul(fr->T_EC, T_CM), hil_xform_inverse(fr->T_GM));
    *dP_E = T_EG.p;
    *dPhi_E = hil_quat_log(hil_mat3_to_quat(T_EG.R)); /* Eq. 29: chi rho */
}

void ctl_relative_pose_I(hil_mat3_t R_IE, hil_vec3_t dP_E, hil_vec3_t dPhi_E, hil_vec3_t *dP_I, hil_vec3_t *dPhi_I)
{
    *dP_I = hil_m3_mul_v(R_IE, dP_E);     /* Eq. 28 */
    *dPhi_I = hil_m3_mul_v(R_IE, dPhi_E); /* Eq. 28 */
}

void ctl_camera_ideal(const ctl_frames_t *fr, hil_xform_t T_IE, hil_xform_t T_IG, hil_vec3_t *p_CM, hil_quat_t *q_CM)
{
    hil_xform_t T_IC = hil_xform_mul(T_IE, fr->T_EC);
    hil_xform_t T_IM = hil_xform_mul(T_IG, fr->T_GM);
    hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(T_IC), T_IM);
    *p_CM = T_CM.p;
    *q_CM = hil_mat3_to_quat(T_CM.R);
}

static hil_vec3_t clamp_norm(hil_vec3_t v, double max)
{
    double n = hil_v3_norm(v);
    return n > max ? hil_v3_scale(v, max / n) : v;
}

void ctl_motion(const ctl_config_t *c, hil_vec3_t dP_I, hil_vec3_t dPhi_I, hil_vec3_t v_t_I, hil_vec3_t v_i_I,
                hil_vec3_t omega_i_I, hil_vec3_t *v_d_I, hil_vec3_t *omega_d_I)
{
    /* Eq. 33 with K diagonal; the feedback parts limited in size. */
    hil_vec3_t v = hil_v3(c->K[0] * dP_I.x, c->K[1] * dP_I.y, c->K[2] * dP_I.z);
    hil_vec3_t w = hil_v3(c->K[3] * dPhi_I.x, c->K[4] * dPhi_I.y, c->K[5] * dPhi_I.z);
    *v_d_I = hil_v3_add(hil_v3_add(clamp_norm(v, c->v_max), v_t_I), v_i_I);
    *omega_d_I = hil_v3_add(clamp_norm(w, c->omega_max), omega_i_I);
}

/* ---- the identification manoeuvre ------------------------------------------ */

static void man_pose_at(const ctl_config_t *c, double t, hil_xform_t *T_GD)
{
    double T = c->man_duration;
    double w = 0.0;
    if (t > 0.0 && t < T) {
        double s = sin(M_PI * t / T);
        w = s * s; /* window: zero with zero slope at both ends */
    }
    double phi[3], p[3];
    for (int i = 0; i < 3; i++) {
        double wave = c->man_amp_attitude[i] * sin(2.0 * M_PI * t / c->man_period_attitude[i]);
        phi[i] = w * (c->man_offset_attitude[i] + wave);
        p[i] = w * c->man_amp_position[i] * sin(2.0 * M_PI * t / c->man_period_position[i]);
    }
    /* the standoff pose turned about G's origin: the camera, behind E on
     * the approach axis, keeps looking at the bundle at G */
    hil_mat3_t R = hil_quat_to_mat3(hil_quat_exp(hil_v3(phi[0], phi[1], phi[2])));
    hil_vec3_t ps = hil_m3_mul_v(R, hil_v3(c->man_standoff, 0.0, 0.0));
    *T_GD = hil_xform(R, hil_v3_add(ps, hil_v3(p[0], p[1], p[2])));
}

void ctl_manoeuvre_pose(const ctl_config_t *c, double t, hil_xform_t *T_GD, hil_vec3_t *v_G, hil_vec3_t *omega_G)
{
    const double h = 0.01;
    hil_xform_t a, b;
    man_pose_at(c, t, T_GD);
    man_pose_at(c, t - h, &a);
    man_pose_at(c, t + h, &b);
    *v_G = hil_v3_scale(hil_v3_sub(b.p, a.p), 0.5 / h);
    /* R(t+h) = exp(omega 2h) R(t-h), omega in G */
    *omega_G = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(b.R, hil_m3_transpose(a.R)))), 0.5 / h);
}

/* ---- a commanding cycle --------------------------------------------------------- */

int ctl_kinematics(ctl_t *ctl, hil_kin_t *kin, hil_mat3_t *R_IB, ctl_output_t *out)
{
    /* Kinematics calculator: R_IE from the gyro attitude and the measured
     * joint angles (Eq. 28). */
    *R_IB = hil_quat_to_mat3(ctl->m.q_IB);
    if (hil_kin_compute(&ctl->robot, *R_IB, hil_v3_zero(), ctl->m.theta, kin) != 0)
        return -1;
    ctl_relative_pose_I(kin->R_IE, ctl->dP_E, ctl->dPhi_E, &out->dP_I, &out->dPhi_I);
    ctl->m.dP_I = out->dP_I;
    ctl->m.dPhi_I = out->dPhi_I;
    return 0;
}

int ctl_command(ctl_t *ctl, const hil_kin_t *kin, hil_mat3_t R_IB, int man, double tm, ctl_output_t *out)
{
    const ctl_config_t *c = &ctl->c;
    hil_vec3_t omega0_bar_I = hil_m3_mul_v(R_IB, ctl->m.omega0_B); /* Eq. 34 input: the carrier rate in I */

    /* The identification manoeuvre: for its duration the motion controller
     * drives E to the desired pose D(t) in G instead of to G (error
     * T_ED = T_EG T_GD, Eq. 28-29 applied to D), with the feed-forward of
     * D's velocity; the target's v_t stays in Eq. 33. */
    hil_vec3_t e_P = out->dP_I, e_Phi = out->dPhi_I, v_ff = hil_v3_zero(), w_ff = hil_v3_zero();
    if (man) {
        hil_xform_t T_GD;
        hil_vec3_t v_G, w_G;
        ctl_manoeuvre_pose(c, tm, &T_GD, &v_G, &w_G);
        hil_xform_t T_EG = hil_xform(hil_quat_to_mat3(hil_quat_exp(ctl->dPhi_E)), ctl->dP_E);
        hil_xform_t T_ED = hil_xform_mul(T_EG, T_GD);
        hil_vec3_t eP_E = T_ED.p, ePhi_E = hil_quat_log(hil_mat3_to_quat(T_ED.R));
        ctl_relative_pose_I(kin->R_IE, eP_E, ePhi_E, &e_P, &e_Phi);
        hil_mat3_t R_IG = hil_m3_mul(kin->R_IE, T_EG.R);
        v_ff = hil_m3_mul_v(R_IG, v_G);
        w_ff = hil_m3_mul_v(R_IG, w_G);
    }

    /* Integral action (beyond the paper): once per new measurement, only
     * close to the target, limited in size. It removes the steady offset
     * that the joint servo's and the model's velocity errors leave. */
    if (ctl->m.camera_utime != ctl->integ_utime) {
        ctl->integ_utime = ctl->m.camera_utime;
        if (!man && hil_v3_norm(out->dP_I) < c->i_zone_position && hil_v3_norm(out->dPhi_I) < c->i_zone_attitude) {
            double T = c->period;
            ctl->v_i_I =
                clamp_norm(hil_v3_add(ctl->v_i_I, hil_v3(c->Ki[0] * T * out->dP_I.x, c->Ki[1] * T * out->dP_I.y,
                                                         c->Ki[2] * T * out->dP_I.z)),
                           c->i_max_v);
            ctl->omega_i_I =
                clamp_norm(hil_v3_add(ctl->omega_i_I, hil_v3(c->Ki[3] * T * out->dPhi_I.x, c->Ki[4] * T * out->dPhi_I.y,
                                                             c->Ki[5] * T * out->dPhi_I.z)),
                           c->i_max_omega);
        }
    }
    out->v_i_I = ctl->v_i_I;
    out->omega_i_I = ctl->omega_i_I;

    /* Motion controller (Eq. 33) and inverse kinematics (Eq. 37). */
    ctl_motion(c, e_P, e_Phi, hil_v3_add(ctl->v_t_I, v_ff), ctl->v_i_I, hil_v3_add(ctl->omega_i_I, w_ff), &out->v_d_I,
               &out->omega_d_I);
    hil_model_ik_opts_t opts = {c->sigma_threshold, c->lambda_max, man ? c->man_theta_dot_max : c->theta_dot_max};
    hil_vec3_t b0_I = hil_m3_mul_v(R_IB, out->b0_B);
    int rc = hil_model_ik(kin, out->gamma, b0_I, out->v_d_I, out->omega_d_I, omega0_bar_I, &opts, out->theta_dot_d,
                          &out->ik);
    int finite = rc == 0;
    for (int i = 0; i < HIL_NJ; i++)
        finite = finite && isfinite(out->theta_dot_d[i]);
    if (!finite)
        return -1;
    if (man) {
        /* A bounded step of the commanded rates per cycle: the joint servo
         * turns a step into a ramp at its own (large) acceleration limit, and
         * the rig's robots, reproducing E relative to G from 100 Hz truth,
         * see those ramps amplified (docs/CONTROLLER.md). One factor for
         * the whole step keeps its direction; both ends are within the rate
         * limits, so the result is too. */
        double step = c->man_accel_max * c->period, s = 1.0;
        for (int i = 0; i < HIL_NJ; i++) {
            double d = fabs(out->theta_dot_d[i] - ctl->td_prev[i]);
            if (d * s > step)
                s = step / d;
        }
        for (int i = 0; i < HIL_NJ; i++)
            out->theta_dot_d[i] = ctl->td_prev[i] + s * (out->theta_dot_d[i] - ctl->td_prev[i]);
    }
    memcpy(ctl->td_prev, out->theta_dot_d, sizeof ctl->td_prev);
    return 0;
}

/* ---- dead reckoning ----------------------------------------------------------- */

void ctl_dead_reckon_ref(ctl_t *ctl, const hil_kin_t *kin, int64_t now_us, const ctl_output_t *out)
{
    if (ctl->dr_have && ctl->dr_utime == ctl->m.camera_utime)
        return;
    ctl->dr_have = 1;
    ctl->dr_utime = ctl->m.camera_utime;
    ctl->dr_t_us = now_us;
    memcpy(ctl->dr_theta, ctl->m.theta, sizeof ctl->dr_theta);
    ctl->dr_q_IB = ctl->m.q_IB;
    ctl->dr_dP_I = out->dP_I;
    ctl->dr_R_IG = hil_m3_mul(kin->R_IE, hil_quat_to_mat3(hil_quat_exp(ctl->dPhi_E)));
}

/* P_e - r_g of the configuration (theta, q_IB) for a carrier of m0, b0_B. */
static int ee_from_centroid(const hil_robot_t *robot, const double *theta, hil_quat_t q_IB, hil_vec3_t *P)
{
    hil_kin_t k;
    if (hil_kin_compute_from_rg(robot, hil_quat_to_mat3(q_IB), hil_v3_zero(), theta, &k) != 0)
        return -1;
    *P = k.P_e;
    return 0;
}

int ctl_dead_reckon(ctl_t *ctl, const hil_kin_t *kin, int64_t now_us, ctl_output_t *out)
{
    if (!ctl->dr_have)
        return -1;
    double m0 = -1.0 / out->gamma - hil_robot_arm_mass(&ctl->robot); /* Eq. 59 */
    hil_robot_t rob = ctl->robot;
    hil_robot_set_base(&rob, m0, out->b0_B);
    hil_vec3_t P_ref, P_now;
    if (!(m0 > 0.0) || ee_from_centroid(&rob, ctl->dr_theta, ctl->dr_q_IB, &P_ref) != 0 ||
        ee_from_centroid(&rob, ctl->m.theta, ctl->m.q_IB, &P_now) != 0)
        return -1;
    double dt = (double)(now_us - ctl->dr_t_us) * US;
    hil_vec3_t dP = hil_v3_sub(hil_v3_add(ctl->dr_dP_I, hil_v3_scale(ctl->v_t_I, dt)), hil_v3_sub(P_now, P_ref));
    hil_mat3_t R_EG = hil_m3_mul(hil_m3_transpose(kin->R_IE), ctl->dr_R_IG);
    hil_vec3_t dPhi = hil_m3_mul_v(kin->R_IE, hil_quat_log(hil_mat3_to_quat(R_EG))); /* Eq. 28-29 */
    if (!hil_v3_isfinite(dP) || !hil_v3_isfinite(dPhi))
        return -1;
    out->dP_I = ctl->m.dP_I = dP;
    out->dPhi_I = ctl->m.dPhi_I = dPhi;
    return 0;
}
