/* The model-only approach and the pre-run scenario check (controller.h,
 * "model-only approach"): the controller's core, through its public API
 * only, closing the loop on a kinematic model with ideal measurements. */
#include "controller/controller.h"

#include "common/hil_genjac.h"

#include <math.h>
#include <string.h>

#define US 1e-6

void ctl_sim_init(ctl_sim_t *sim, const hil_robot_t *robot, const ctl_scenario_t *scn)
{
    memset(sim, 0, sizeof *sim);
    sim->robot = robot;
    memcpy(sim->theta, scn->theta, sizeof sim->theta);
    sim->q_IB = scn->q_IB;
    sim->r0_I = scn->r0_I;
    sim->T_IG = ctl_scenario_T_IG(scn);
    sim->v_t_I = scn->v_t_I;
    sim->omega_t_I = scn->omega_t_I;
}

static void sim_state(const ctl_sim_t *sim, const double *theta_dot, hil_gj_state_t *st)
{
    memset(st, 0, sizeof *st);
    st->q_IB = sim->q_IB;
    st->r0_I = sim->r0_I;
    memcpy(st->theta, sim->theta, sizeof st->theta);
    memcpy(st->theta_dot, theta_dot, sizeof st->theta_dot);
}

int ctl_sim_base_rate(const ctl_sim_t *sim, const double *theta_dot, hil_vec3_t *omega0_I)
{
    hil_gj_state_t st;
    hil_vec3_t v0;
    sim_state(sim, theta_dot, &st);
    return hil_gj_base_twist(sim->robot, &st, hil_v3_zero(), hil_v3_zero(), &v0, omega0_I) == 0 ? 0 : CTL_EINVAL;
}

int ctl_sim_step(ctl_sim_t *sim, const double *theta_dot, double dt)
{
    int nsub = (int)ceil(dt / 0.01 - 1e-9);
    if (nsub < 1)
        nsub = 1;
    double h = dt / nsub;
    for (int s = 0; s < nsub; s++) {
        hil_gj_state_t st;
        hil_vec3_t v0, w0;
        sim_state(sim, theta_dot, &st);
        if (hil_gj_base_twist(sim->robot, &st, hil_v3_zero(), hil_v3_zero(), &v0, &w0) != 0)
            return CTL_EINVAL;
        for (int i = 0; i < HIL_NJ; i++)
            sim->theta[i] += theta_dot[i] * h;
        sim->q_IB = hil_quat_integrate_I(sim->q_IB, w0, h);
        sim->r0_I = hil_v3_axpy(sim->r0_I, h, v0);
        sim->T_IG.p = hil_v3_axpy(sim->T_IG.p, h, sim->v_t_I);
        sim->T_IG.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(sim->omega_t_I, h))), sim->T_IG.R);
    }
    return 0;
}

void ctl_sim_ee(const ctl_sim_t *sim, hil_xform_t *T_IE)
{
    hil_kin_t kin;
    hil_kin_compute(sim->robot, hil_quat_to_mat3(sim->q_IB), sim->r0_I, sim->theta, &kin);
    *T_IE = hil_xform(kin.R_IE, kin.P_e);
}

int ctl_check_scenario(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr,
                       const ctl_scenario_t *scn, ctl_check_t *res)
{
    return ctl_check_run(robot, c, fr, scn, NULL, res);
}

int ctl_check_run(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr, const ctl_scenario_t *scn,
                  const ctl_check_opts_t *opts, ctl_check_t *res)
{
    memset(res, 0, sizeof *res);
    if (!robot || !c || !fr || !scn || robot->n != HIL_NJ || (opts && opts->plant && opts->plant->n != HIL_NJ))
        return CTL_EINVAL;
    hil_robot_t nom = *robot;
    hil_robot_set_base(&nom, scn->m0_nom, scn->b0_nom_B);
    ctl_config_t cc = *c;
    cc.fixed_nominal = 1;
    cc.joint_margin = 0.0; /* measured here, not acted on */
    hil_vec3_t v_t = c->v_t_from_scenario ? scn->v_t_I : c->v_t_I;
    ctl_t *ctl = ctl_create(&nom, &cc, fr, scn->m0_nom, scn->b0_nom_B, v_t);
    if (!ctl)
        return CTL_EINVAL;
    /* the model's carrier: the nominal one, of the robot file's size and
     * mass distribution (its inertia, which the controller never uses,
     * scaled to the nominal mass: hil_robot_set_base_scaled()) */
    hil_robot_t plant_nom = *robot;
    hil_robot_set_base_scaled(&plant_nom, scn->m0_nom, scn->b0_nom_B);
    ctl_sim_t sim;
    ctl_sim_init(&sim, opts && opts->plant ? opts->plant : &plant_nom, scn);
    res->min_margin = INFINITY;
    res->min_sigma = INFINITY;
    double td[HIL_NJ] = {0};
    const int64_t period = (int64_t)llround(c->period * 1e6);
    /* the manoeuvre comes first: the approach has check_duration after it */
    const int64_t end = (int64_t)llround((c->check_duration + (c->man_enabled ? c->man_duration : 0.0)) * 1e6);
    res->view_min = c->man_enabled ? INFINITY : 0.0;
    hil_xform_t T_IE;
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
    ctl_sim_ee(&sim, &T_IE);
    ctl_camera_ideal(fr, T_IE, sim.T_IG, &p_CM, &q_CM);
    if (!(p_CM.z > 0.0)) {
        g_strlcpy(res->why, "the capture point is not in front of the camera at the start", sizeof res->why);
        ctl_destroy(ctl);
        return 0;
    }
    int64_t stop = end;
    for (int64_t t = 0; t <= stop; t += period) {
        ctl_sim_ee(&sim, &T_IE);
        hil_xform_t T_EG = hil_xform_mul(hil_xform_inverse(T_IE), sim.T_IG);
        double dP = hil_v3_norm(T_EG.p), dPhi = hil_v3_norm(hil_quat_log(hil_mat3_to_quat(T_EG.R)));
        if (t == 0) {
            res->dP0 = dP;
            res->dPhi0 = dPhi;
        }
        res->final_dP = dP;
        res->final_dPhi = dPhi;
        for (int i = 0; i < HIL_NJ; i++) {
            double m = fmin(sim.theta[i] - robot->theta_min[i], robot->theta_max[i] - sim.theta[i]);
            if (m < res->min_margin) {
                res->min_margin = m;
                res->min_margin_joint = i + 1;
            }
        }
        hil_vec3_t w0_I;
        if (ctl_sim_base_rate(&sim, td, &w0_I) != 0)
            break;
        ctl_camera_ideal(fr, T_IE, sim.T_IG, &p_CM, &q_CM);
        ctl_set_joints(ctl, t, t, sim.theta, td);
        ctl_set_gyro(ctl, t, t, 1, hil_m3_tmul_v(hil_quat_to_mat3(sim.q_IB), w0_I), sim.q_IB);
        ctl_set_camera(ctl, t, t, 1, p_CM, q_CM);
        ctl_output_t out;
        ctl_cycle(ctl, t, &out);
        if (opts && opts->observe) {
            ctl_check_cycle_t cyc = {
                .t = t * US, .sim = &sim, .theta_dot = td, .omega0_I = w0_I, .p_CM = p_CM, .q_CM = q_CM, .out = &out};
            opts->observe(opts->user, &cyc);
        }
        if (out.manoeuvre) {
            double d = hil_v3_norm(p_CM), ang = acos(fmin(1.0, fmax(-1.0, p_CM.z / d)));
            res->view_min = fmin(res->view_min, d);
            res->view_max = fmax(res->view_max, d);
            res->view_angle = fmax(res->view_angle, ang);
        }
        if (out.mode == CTL_MODE_ABORT) {
            g_snprintf(res->why, sizeof res->why,
                       "the model-only approach aborted at t = %.2f s: %s (closest: joint %d, %.1f deg from its limit)",
                       t * US, ctl_why_name(out.why), res->min_margin_joint, res->min_margin * 180.0 / M_PI);
            memcpy(res->theta_end, sim.theta, sizeof res->theta_end);
            ctl_destroy(ctl);
            return 0;
        }
        if (!out.hold && out.ik.sigma_min < res->min_sigma)
            res->min_sigma = out.ik.sigma_min;
        for (int i = 0; i < HIL_NJ; i++)
            res->max_rate_ratio = fmax(res->max_rate_ratio, fabs(out.theta_dot_d[i]) / robot->theta_dot_max[i]);
        if (out.mode == CTL_MODE_CAPTURED && !res->captured) {
            res->captured = 1;
            res->t_captured = t * US;
            stop = t + (int64_t)llround(c->check_after * 1e6);
        }
        memcpy(td, out.theta_dot_d, sizeof td);
        if (ctl_sim_step(&sim, td, c->period) != 0)
            break;
    }
    memcpy(res->theta_end, sim.theta, sizeof res->theta_end);
    ctl_destroy(ctl);
    if (!res->captured)
        g_snprintf(res->why, sizeof res->why,
                   "the model-only approach does not capture within %.0f s (still %.1f mm, %.2f deg off; joint %d "
                   "%.1f deg from its limit)",
                   c->check_duration, res->final_dP * 1e3, res->final_dPhi * 180.0 / M_PI, res->min_margin_joint,
                   res->min_margin * 180.0 / M_PI);
    else if (res->min_margin < c->check_margin)
        g_snprintf(res->why, sizeof res->why,
                   "joint %d comes within %.1f deg of its limit on the approach (required: %.1f deg)",
                   res->min_margin_joint, res->min_margin * 180.0 / M_PI, c->check_margin * 180.0 / M_PI);
    else if (c->man_enabled && (res->view_min < c->man_view_min || res->view_max > c->man_view_max ||
                                res->view_angle > c->man_view_angle))
        g_snprintf(res->why, sizeof res->why,
                   "the manoeuvre takes the bundle out of the camera's view (distance %.3f..%.3f m, off-axis %.1f "
                   "deg; allowed %.2f..%.2f m, %.1f deg)",
                   res->view_min, res->view_max, res->view_angle * 180.0 / M_PI, c->man_view_min, c->man_view_max,
                   c->man_view_angle * 180.0 / M_PI);
    else if (res->min_sigma < c->check_sigma_min)
        g_snprintf(res->why, sizeof res->why, "the arm passes near a singularity (sigma_min %.3f, required %.3f)",
                   res->min_sigma, c->check_sigma_min);
    else
        res->ok = 1;
    return 0;
}
