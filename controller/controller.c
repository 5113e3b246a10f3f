/* The central controller core (controller.h): Eq. 28-37 and the modes. */
#include "controller/controller.h"

#include "common/hil_genjac.h"
#include "common/hil_scenario.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define US 1e-6
#define WIN_N 64 /* dwell window ring: 16 s at 4 Hz */

/* ---- config ---------------------------------------------------------------- */

static int get_vec3(hil_config_t *cfg, const char *g, const char *k, hil_vec3_t *v, GError **err)
{
    double a[3];
    if (hil_config_get_doubles(cfg, g, k, a, 3, err) != 0)
        return -1;
    *v = hil_v3_load(a);
    return 0;
}

static int get_pos(hil_config_t *cfg, const char *g, const char *k, double hi, double *out, GError **err)
{
    if (hil_config_get_double_in(cfg, g, k, 0.0, hi, out, err) != 0)
        return -1;
    if (!(*out > 0.0))
        return hil_config_error_value(cfg, g, k, "a positive number", err);
    return 0;
}

int ctl_config_load(hil_config_t *cfg, const hil_robot_t *robot, ctl_config_t *c, GError **err)
{
    memset(c, 0, sizeof *c);
    const char *C = "controller", *G = "gains", *IK = "ik", *CA = "capture", *IN = "inputs", *AB = "abort",
               *T = "target", *CH = "check";
    if (get_pos(cfg, C, "period", 10.0, &c->period, err) || hil_config_get_bool(cfg, C, "fixed_nominal", &c->fixed_nominal, err))
        return -1;
    if (fabs(c->period * 1e6 - round(c->period * 1e6)) > 1e-6)
        return hil_config_error_value(cfg, C, "period", "a whole number of microseconds", err);
    if (hil_config_get_doubles(cfg, G, "K", c->K, 6, err) != 0)
        return -1;
    for (int i = 0; i < 6; i++)
        if (!(c->K[i] > 0.0) || c->K[i] * c->period >= 1.0)
            return hil_config_error_value(cfg, G, "K", "six gains in 1/s with 0 < K period < 1 (Eq. 32 sampled)", err);
    if (hil_config_get_doubles(cfg, G, "Ki", c->Ki, 6, err) != 0)
        return -1;
    for (int i = 0; i < 6; i++)
        if (!(c->Ki[i] >= 0.0) || c->Ki[i] > 0.25 * c->K[i] * c->K[i])
            return hil_config_error_value(cfg, G, "Ki", "six gains in 1/s^2 with 0 <= Ki <= K^2/4 (no overshoot)", err);
    if (get_pos(cfg, G, "i_zone_position", 1.0, &c->i_zone_position, err) ||
        get_pos(cfg, G, "i_zone_attitude", 1.0, &c->i_zone_attitude, err) ||
        get_pos(cfg, G, "i_max_v", 1.0, &c->i_max_v, err) || get_pos(cfg, G, "i_max_omega", 1.0, &c->i_max_omega, err))
        return -1;
    if (get_pos(cfg, G, "v_max", 1.0, &c->v_max, err) || get_pos(cfg, G, "omega_max", 1.0, &c->omega_max, err) ||
        hil_config_get_double_in(cfg, IK, "sigma_threshold", 0.0, 1.0, &c->sigma_threshold, err) ||
        hil_config_get_double_in(cfg, IK, "lambda_max", 0.0, 1.0, &c->lambda_max, err) ||
        get_pos(cfg, IK, "rate_fraction", 1.0, &c->rate_fraction, err) ||
        get_pos(cfg, CA, "tol_position", 0.1, &c->tol_position, err) ||
        get_pos(cfg, CA, "tol_attitude", 0.5, &c->tol_attitude, err) || get_pos(cfg, CA, "dwell", 60.0, &c->dwell, err) ||
        get_pos(cfg, IN, "joint_timeout", 10.0, &c->joint_timeout, err) ||
        get_pos(cfg, IN, "gyro_timeout", 10.0, &c->gyro_timeout, err) ||
        get_pos(cfg, IN, "camera_timeout", 10.0, &c->camera_timeout, err) ||
        get_pos(cfg, IN, "future_slack", 10.0, &c->future_slack, err) ||
        get_pos(cfg, IN, "camera_range_max", 100.0, &c->camera_range_max, err) ||
        get_pos(cfg, AB, "target_lost", 600.0, &c->target_lost, err) ||
        get_pos(cfg, AB, "input_lost", 600.0, &c->input_lost, err) ||
        get_pos(cfg, "estimate", "use_sigma_m0_rel", 1.0, &c->use_sigma_m0_rel, err) ||
        get_pos(cfg, "estimate", "use_sigma_b0", 10.0, &c->use_sigma_b0, err) ||
        hil_config_get_double_in(cfg, AB, "joint_margin", 0.0, 1.0, &c->joint_margin, err) ||
        hil_config_get_bool(cfg, T, "v_t_from_scenario", &c->v_t_from_scenario, err) ||
        get_vec3(cfg, T, "v_t", &c->v_t_I, err) || get_pos(cfg, CH, "duration", 3600.0, &c->check_duration, err) ||
        hil_config_get_double_in(cfg, CH, "after_capture", 0.0, 3600.0, &c->check_after, err) ||
        hil_config_get_double_in(cfg, CH, "margin", 0.0, 1.5, &c->check_margin, err) ||
        hil_config_get_double_in(cfg, CH, "sigma_min", 0.0, 10.0, &c->check_sigma_min, err))
        return -1;
    const char *MA = "manoeuvre";
    double vang_deg = 0.0;
    if (hil_config_get_bool(cfg, MA, "enabled", &c->man_enabled, err) ||
        get_pos(cfg, MA, "duration", 3600.0, &c->man_duration, err) ||
        get_pos(cfg, MA, "standoff", 1.0, &c->man_standoff, err) ||
        hil_config_get_doubles(cfg, MA, "amp_position", c->man_amp_position, 3, err) ||
        hil_config_get_doubles(cfg, MA, "period_position", c->man_period_position, 3, err) ||
        hil_config_get_doubles(cfg, MA, "amp_attitude", c->man_amp_attitude, 3, err) ||
        hil_config_get_doubles(cfg, MA, "period_attitude", c->man_period_attitude, 3, err) ||
        hil_config_get_doubles(cfg, MA, "offset_attitude", c->man_offset_attitude, 3, err) ||
        get_pos(cfg, MA, "accel_max", 10.0, &c->man_accel_max, err) ||
        get_pos(cfg, MA, "view_min", 10.0, &c->man_view_min, err) ||
        get_pos(cfg, MA, "view_max", 10.0, &c->man_view_max, err) ||
        get_pos(cfg, MA, "view_angle", 89.0, &vang_deg, err) ||
        get_pos(cfg, MA, "rate_fraction", 1.0, &c->man_rate_fraction, err))
        return -1;
    c->man_view_angle = vang_deg * M_PI / 180.0;
    for (int i = 0; i < 3; i++) {
        if (!(fabs(c->man_amp_position[i]) <= 0.5))
            return hil_config_error_value(cfg, MA, "amp_position", "three amplitudes in m, each at most 0.5", err);
        if (!(fabs(c->man_amp_attitude[i]) <= 1.0))
            return hil_config_error_value(cfg, MA, "amp_attitude", "three amplitudes in rad, each at most 1", err);
        if (!(fabs(c->man_offset_attitude[i]) <= 1.0))
            return hil_config_error_value(cfg, MA, "offset_attitude", "three offsets in rad, each at most 1", err);
        if (!(c->man_period_position[i] >= 1.0) || !(c->man_period_attitude[i] >= 1.0))
            return hil_config_error_value(cfg, MA, !(c->man_period_position[i] >= 1.0) ? "period_position"
                                                                                         : "period_attitude",
                                          "three periods in s, each at least 1", err);
    }
    if (c->man_view_min >= c->man_view_max)
        return hil_config_error_value(cfg, MA, "view_max", "a distance above view_min", err);
    if (c->dwell < c->period)
        return hil_config_error_value(cfg, CA, "dwell", "at least one period", err);
    if (!robot || robot->n != HIL_NJ)
        return -1;
    for (int i = 0; i < HIL_NJ; i++) {
        c->theta_dot_max[i] = c->rate_fraction * robot->theta_dot_max[i];
        c->man_theta_dot_max[i] = c->man_rate_fraction * robot->theta_dot_max[i];
        c->theta_min[i] = robot->theta_min[i];
        c->theta_max[i] = robot->theta_max[i];
    }
    return 0;
}

int ctl_config_read(const char *path, const hil_robot_t *robot, ctl_config_t *out, GError **err)
{
    hil_config_t *cfg = hil_config_load(path, err);
    if (!cfg)
        return -1;
    int rc = ctl_config_load(cfg, robot, out, err) != 0 || hil_config_finish(cfg, err) != 0 ? -1 : 0;
    hil_config_destroy(cfg);
    return rc;
}

int ctl_frames_load(const char *path, ctl_frames_t *fr, GError **err)
{
    hil_frames_t f;
    if (hil_frames_load(path, &f, err) != 0)
        return -1;
    fr->T_EC = hil_frames_T_EC(&f);
    fr->T_GM = hil_frames_T_GM(&f);
    return 0;
}

int ctl_scenario_load(const char *path, ctl_scenario_t *s, GError **err)
{
    memset(s, 0, sizeof *s);
    /* Only what the controller may know: [truth] is never read (the plant
     * reads and checks it, with the same loader). */
    hil_scenario_t f;
    if (hil_scenario_load(path, HIL_SCN_NOMINAL | HIL_SCN_INITIAL | HIL_SCN_TARGET, &f, err) != 0)
        return -1;
    s->m0_nom = f.nominal.m0;
    s->b0_nom_B = f.nominal.b0_B;
    memcpy(s->theta, f.initial.theta, sizeof s->theta);
    memcpy(s->theta_dot, f.initial.theta_dot, sizeof s->theta_dot);
    s->r0_I = f.initial.r0_I;
    s->q_IB = f.initial.q_IB;
    s->omega0_B = f.initial.omega0_B;
    s->rt_I = f.target.r_I;
    s->q_IT = f.target.q_IT;
    s->v_t_I = f.target.v_I;
    s->omega_t_I = f.target.omega_I;
    s->p_TG = f.target.p_TG;
    s->q_TG = f.target.q_TG;
    return 0;
}

hil_xform_t ctl_scenario_T_IG(const ctl_scenario_t *scn)
{
    hil_xform_t T_IT = hil_xform(hil_quat_to_mat3(scn->q_IT), scn->rt_I);
    hil_xform_t T_TG = hil_xform(hil_quat_to_mat3(scn->q_TG), scn->p_TG);
    return hil_xform_mul(T_IT, T_TG);
}

/* ---- kinematics calculator and motion controller --------------------------- */

void ctl_relative_pose_E(const ctl_frames_t *fr, hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_E,
                         hil_vec3_t *dPhi_E)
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

/* ---- the controller --------------------------------------------------------- */

#define HIST_N 64 /* joint telemetry and gyro history: 1.6 s at 40 Hz, 0.64 s at 100 Hz */

typedef struct joint_sample {
    int64_t utime;
    double theta[HIL_NJ], theta_dot[HIL_NJ];
} joint_sample_t;

typedef struct gyro_sample {
    int64_t utime;
    hil_quat_t q_IB;
    hil_vec3_t omega_B;
} gyro_sample_t;

typedef struct win_sample {
    int64_t utime;
    hil_vec3_t dP_E, dPhi_E;
} win_sample_t;

struct ctl {
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    double m0_nom, gamma_nom;
    hil_vec3_t b0_nom_B, v_t_I;
    double gamma_est;
    hil_vec3_t b0_est_B;
    int have_est, est_refused;

    ctl_meas_t m;
    int gyro_valid;
    hil_vec3_t dP_E, dPhi_E;

    int mode, why, captured, started;
    int64_t t_first, t_inputs_ok;
    win_sample_t win[WIN_N];
    int win_head, win_count;
    joint_sample_t jh[HIST_N];
    gyro_sample_t gh[HIST_N];
    int jh_head, jh_count, gh_head, gh_count;
    int64_t integ_utime;      /* camera time of the last measurement integrated */
    hil_vec3_t v_i_I, omega_i_I; /* m/s, rad/s: Ki times the integrals of Delta P, Delta Phi */
    int man_started, man_done;   /* identification manoeuvre ([manoeuvre]) */
    int64_t man_t0;              /* us, its start: the first commanding cycle */
    double td_prev[HIL_NJ];      /* rad/s, the last commanded rates (zero while holding) */
};

ctl_t *ctl_create(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr, double m0_nom,
                  hil_vec3_t b0_nom_B, hil_vec3_t v_t_I)
{
    if (!robot || !c || !fr || robot->n != HIL_NJ || !(m0_nom > 0.0) || !hil_v3_isfinite(b0_nom_B) ||
        !hil_v3_isfinite(v_t_I))
        return NULL;
    ctl_t *ctl = calloc(1, sizeof *ctl);
    if (!ctl)
        return NULL;
    ctl->robot = *robot;
    hil_robot_set_base(&ctl->robot, m0_nom, b0_nom_B);
    ctl->c = *c;
    ctl->fr = *fr;
    ctl->m0_nom = m0_nom;
    ctl->gamma_nom = hil_robot_gamma(&ctl->robot);
    ctl->b0_nom_B = b0_nom_B;
    ctl->v_t_I = v_t_I;
    ctl->mode = CTL_MODE_WAIT;
    ctl->why = CTL_WHY_NO_JOINTS;
    return ctl;
}

void ctl_destroy(ctl_t *ctl) { free(ctl); }

static ctl_input_t check_time(const ctl_t *ctl, int64_t now_us, int64_t utime, double timeout)
{
    if ((double)(utime - now_us) * US > ctl->c.future_slack)
        return CTL_IN_RANGE;
    if ((double)(now_us - utime) * US > timeout)
        return CTL_IN_STALE;
    return CTL_IN_OK;
}

ctl_input_t ctl_set_joints(ctl_t *ctl, int64_t now_us, int64_t utime, const double *theta, const double *theta_dot)
{
    for (int i = 0; i < HIL_NJ; i++)
        if (!isfinite(theta[i]) || !isfinite(theta_dot[i]))
            return CTL_IN_NONFINITE;
    for (int i = 0; i < HIL_NJ; i++) {
        double slack = 0.05; /* rad: encoder quantisation and a servo overshoot */
        if (theta[i] < ctl->c.theta_min[i] - slack || theta[i] > ctl->c.theta_max[i] + slack ||
            fabs(theta_dot[i]) > 10.0 * ctl->robot.theta_dot_max[i])
            return CTL_IN_RANGE;
    }
    ctl_input_t r = check_time(ctl, now_us, utime, ctl->c.joint_timeout);
    if (r != CTL_IN_OK)
        return r;
    if (ctl->m.have_joints && utime < ctl->m.joints_utime)
        return CTL_IN_STALE;
    ctl->m.have_joints = 1;
    ctl->m.joints_utime = utime;
    memcpy(ctl->m.theta, theta, sizeof ctl->m.theta);
    memcpy(ctl->m.theta_dot, theta_dot, sizeof ctl->m.theta_dot);
    joint_sample_t *h = &ctl->jh[ctl->jh_head];
    h->utime = utime;
    memcpy(h->theta, theta, sizeof h->theta);
    memcpy(h->theta_dot, theta_dot, sizeof h->theta_dot);
    ctl->jh_head = (ctl->jh_head + 1) % HIST_N;
    if (ctl->jh_count < HIST_N)
        ctl->jh_count++;
    return CTL_IN_OK;
}

ctl_input_t ctl_set_gyro(ctl_t *ctl, int64_t now_us, int64_t utime, int valid, hil_vec3_t omega_B, hil_quat_t q_IB)
{
    if (!hil_v3_isfinite(omega_B) || !isfinite(q_IB.w) || !isfinite(q_IB.x) || !isfinite(q_IB.y) ||
        !isfinite(q_IB.z))
        return CTL_IN_NONFINITE;
    if (!valid)
        return CTL_IN_STALE; /* the gyro says it has no fresh data */
    if (fabs(hil_quat_norm(q_IB) - 1.0) > 1e-3 || hil_v3_norm(omega_B) > 1.0)
        return CTL_IN_RANGE;
    ctl_input_t r = check_time(ctl, now_us, utime, ctl->c.gyro_timeout);
    if (r != CTL_IN_OK)
        return r;
    if (ctl->m.have_gyro && utime < ctl->m.gyro_utime)
        return CTL_IN_STALE;
    ctl->m.have_gyro = 1;
    ctl->m.gyro_utime = utime;
    ctl->m.omega0_B = omega_B;
    ctl->m.q_IB = hil_quat_normalize(q_IB);
    gyro_sample_t *h = &ctl->gh[ctl->gh_head];
    h->utime = utime;
    h->q_IB = ctl->m.q_IB;
    h->omega_B = omega_B;
    ctl->gh_head = (ctl->gh_head + 1) % HIST_N;
    if (ctl->gh_count < HIST_N)
        ctl->gh_count++;
    return CTL_IN_OK;
}

ctl_input_t ctl_set_camera(ctl_t *ctl, int64_t now_us, int64_t utime, int ok, hil_vec3_t p_CM, hil_quat_t q_CM)
{
    if (!ok)
        return CTL_IN_OK; /* a valid message without a measurement: the target is not seen */
    if (!hil_v3_isfinite(p_CM) || !isfinite(q_CM.w) || !isfinite(q_CM.x) || !isfinite(q_CM.y) || !isfinite(q_CM.z))
        return CTL_IN_NONFINITE;
    /* In front of the camera, within range, a unit quaternion. */
    if (!(p_CM.z > 0.0) || hil_v3_norm(p_CM) > ctl->c.camera_range_max || fabs(hil_quat_norm(q_CM) - 1.0) > 1e-3)
        return CTL_IN_RANGE;
    ctl_input_t r = check_time(ctl, now_us, utime, ctl->c.camera_timeout);
    if (r != CTL_IN_OK)
        return r;
    if (ctl->m.have_camera && utime <= ctl->m.camera_utime)
        return CTL_IN_STALE;
    ctl->m.have_camera = 1;
    ctl->m.camera_utime = utime;
    ctl->m.p_CM = p_CM;
    ctl->m.q_CM = hil_quat_normalize(q_CM);
    ctl_relative_pose_E(&ctl->fr, p_CM, q_CM, &ctl->dP_E, &ctl->dPhi_E);
    win_sample_t *w = &ctl->win[ctl->win_head];
    w->utime = utime;
    w->dP_E = ctl->dP_E;
    w->dPhi_E = ctl->dPhi_E;
    ctl->win_head = (ctl->win_head + 1) % WIN_N;
    if (ctl->win_count < WIN_N)
        ctl->win_count++;
    return CTL_IN_OK;
}

int ctl_set_estimate(ctl_t *ctl, double gamma, hil_vec3_t b0_B, double sigma_m0, const double *sigma_b0_B)
{
    double M_m = hil_robot_arm_mass(&ctl->robot);
    double m0 = isfinite(gamma) && gamma < 0.0 ? -1.0 / gamma - M_m : NAN; /* Eq. 59 */
    if (!(m0 > 0.0) || !isfinite(m0) || !hil_robot_b0_in_envelope(&ctl->robot, b0_B)) {
        ctl->est_refused++;
        return -1;
    }
    int confident = sigma_m0 >= 0.0 && sigma_m0 <= ctl->c.use_sigma_m0_rel * m0 && sigma_b0_B;
    for (int i = 0; confident && i < 3; i++)
        confident = sigma_b0_B[i] >= 0.0 && sigma_b0_B[i] <= ctl->c.use_sigma_b0;
    if (!confident)
        return 0;
    ctl->have_est = 1;
    ctl->gamma_est = gamma;
    ctl->b0_est_B = b0_B;
    return 1;
}

int ctl_est_refused(const ctl_t *ctl) { return ctl->est_refused; }

int ctl_estimate_in_use(const ctl_t *ctl) { return !ctl->c.fixed_nominal && ctl->have_est; }

void ctl_get_meas(const ctl_t *ctl, ctl_meas_t *m) { *m = ctl->m; }

/* The two samples of a ring (newest first) around t: *a at or before t,
 * *b after it (b < 0 when t is at or past the newest). -1 when none is
 * within 0.1 s. */
static int bracket(int64_t t, int head, int count, int64_t (*utime_of)(const void *, int), const void *ring,
                   int *a, int *b)
{
    const int64_t near = 100000;
    *a = *b = -1;
    for (int k = 0; k < count; k++) {
        int i = (head - 1 - k + HIST_N) % HIST_N;
        int64_t u = utime_of(ring, i);
        if (u <= t) {
            *a = i;
            break;
        }
        *b = i;
    }
    if (*a >= 0 && (*b >= 0 || t - utime_of(ring, *a) <= near))
        return 0;
    if (*a < 0 && *b >= 0 && utime_of(ring, *b) - t <= near)
        return 0;
    return -1;
}

static int64_t jh_utime(const void *ring, int i) { return ((const joint_sample_t *)ring)[i].utime; }
static int64_t gh_utime(const void *ring, int i) { return ((const gyro_sample_t *)ring)[i].utime; }

int ctl_meas_at(const ctl_t *ctl, int64_t t_us, double *theta, double *theta_dot, hil_quat_t *q_IB,
                hil_vec3_t *omega0_B)
{
    int a, b, c, d;
    if (bracket(t_us, ctl->jh_head, ctl->jh_count, jh_utime, ctl->jh, &a, &b) != 0 ||
        bracket(t_us, ctl->gh_head, ctl->gh_count, gh_utime, ctl->gh, &c, &d) != 0)
        return CTL_EINVAL;
    const joint_sample_t *ja = &ctl->jh[a >= 0 ? a : b], *jb = &ctl->jh[b >= 0 ? b : a];
    double s = jb->utime > ja->utime ? (double)(t_us - ja->utime) / (double)(jb->utime - ja->utime) : 0.0;
    if (a < 0 || b < 0)
        s = 0.0;
    for (int i = 0; i < HIL_NJ; i++) {
        theta[i] = ja->theta[i] + s * (jb->theta[i] - ja->theta[i]);
        theta_dot[i] = ja->theta_dot[i] + s * (jb->theta_dot[i] - ja->theta_dot[i]);
    }
    const gyro_sample_t *ga = &ctl->gh[c >= 0 ? c : d], *gb = &ctl->gh[d >= 0 ? d : c];
    double u = gb->utime > ga->utime ? (double)(t_us - ga->utime) / (double)(gb->utime - ga->utime) : 0.0;
    if (c < 0 || d < 0)
        u = 0.0;
    hil_quat_t qa = ga->q_IB, qb = gb->q_IB;
    if (qa.w * qb.w + qa.x * qb.x + qa.y * qb.y + qa.z * qb.z < 0.0)
        qb = hil_quat(-qb.w, -qb.x, -qb.y, -qb.z);
    *q_IB = hil_quat_normalize(hil_quat(qa.w + u * (qb.w - qa.w), qa.x + u * (qb.x - qa.x), qa.y + u * (qb.y - qa.y),
                                        qa.z + u * (qb.z - qa.z)));
    *omega0_B = hil_v3_add(ga->omega_B, hil_v3_scale(hil_v3_sub(gb->omega_B, ga->omega_B), u));
    return 0;
}

const char *ctl_mode_name(int mode)
{
    static const char *const names[] = {"wait", "approach", "captured", "safe", "abort"};
    return mode >= 0 && mode <= 4 ? names[mode] : "?";
}

const char *ctl_why_name(int why)
{
    static const char *const names[] = {"",
                                        "no fresh JOINT_STATE",
                                        "no fresh GYRO",
                                        "no fresh CAMERA_POSE",
                                        "target lost",
                                        "joints or gyro lost",
                                        "estimate implausible",
                                        "non-finite command",
                                        "joint near its limit"};
    return why >= 0 && why <= 8 ? names[why] : "?";
}

/* Mean of the dwell window: 1 when the camera covered the whole window
 * without a gap longer than camera_timeout. */
static int window_mean(const ctl_t *ctl, int64_t now_us, double *dP, double *dPhi)
{
    int64_t from = now_us - (int64_t)llround(ctl->c.dwell * 1e6);
    hil_vec3_t sp = hil_v3_zero(), sa = hil_v3_zero();
    int n = 0, covered = 0;
    int64_t newer = now_us, gap_max = (int64_t)llround(ctl->c.camera_timeout * 1e6);
    for (int k = 0; k < ctl->win_count; k++) {
        const win_sample_t *w = &ctl->win[(ctl->win_head - 1 - k + WIN_N) % WIN_N];
        if (newer - w->utime > gap_max)
            return 0;
        if (w->utime < from) {
            covered = 1;
            break;
        }
        sp = hil_v3_add(sp, w->dP_E);
        sa = hil_v3_add(sa, w->dPhi_E);
        n++;
        newer = w->utime;
    }
    if (!covered || n < 2)
        return 0;
    *dP = hil_v3_norm(hil_v3_scale(sp, 1.0 / n));
    *dPhi = hil_v3_norm(hil_v3_scale(sa, 1.0 / n));
    return 1;
}

static void hold(ctl_t *ctl, ctl_output_t *out, int mode, int why)
{
    ctl->mode = mode;
    ctl->why = why;
    out->mode = mode;
    out->why = why;
    out->hold = 1;
    memset(out->theta_dot_d, 0, sizeof out->theta_dot_d);
    memset(ctl->td_prev, 0, sizeof ctl->td_prev);
    out->v_d_I = out->omega_d_I = hil_v3_zero();
}

int ctl_cycle(ctl_t *ctl, int64_t now_us, ctl_output_t *out)
{
    const ctl_config_t *c = &ctl->c;
    memset(out, 0, sizeof *out);
    int use_est = !c->fixed_nominal && ctl->have_est;
    out->gamma = use_est ? ctl->gamma_est : ctl->gamma_nom;
    out->b0_B = use_est ? ctl->b0_est_B : ctl->b0_nom_B;
    out->ik.scale = 1.0;
    if (!ctl->started) {
        ctl->started = 1;
        ctl->t_first = ctl->t_inputs_ok = now_us;
    }
    if (ctl->m.have_camera) {
        out->have_pose = 1;
        out->camera_age_us = now_us - ctl->m.camera_utime;
    }
    if (ctl->mode == CTL_MODE_ABORT) {
        hold(ctl, out, CTL_MODE_ABORT, ctl->why);
        return 0;
    }
    int fresh_j = ctl->m.have_joints && (double)(now_us - ctl->m.joints_utime) * US <= c->joint_timeout;
    int fresh_g = ctl->m.have_gyro && (double)(now_us - ctl->m.gyro_utime) * US <= c->gyro_timeout;
    int fresh_c = ctl->m.have_camera && (double)(now_us - ctl->m.camera_utime) * US <= c->camera_timeout;
    int idle = !ctl->m.have_joints || !ctl->m.have_gyro || !ctl->m.have_camera ? CTL_MODE_WAIT : CTL_MODE_SAFE;
    if (fresh_j && fresh_g)
        ctl->t_inputs_ok = now_us;
    if (!fresh_j || !fresh_g) {
        if ((double)(now_us - ctl->t_inputs_ok) * US > c->input_lost)
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_INPUT_LOST);
        else
            hold(ctl, out, idle, !fresh_j ? CTL_WHY_NO_JOINTS : CTL_WHY_NO_GYRO);
        return 0;
    }
    if (!fresh_c) {
        /* lost since the last measurement, or since start-up if none came */
        double since = (double)(now_us - (ctl->m.have_camera ? ctl->m.camera_utime : ctl->t_first)) * US;
        if (since > (ctl->m.have_camera ? c->target_lost : c->input_lost))
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_TARGET_LOST);
        else
            hold(ctl, out, idle, CTL_WHY_NO_CAMERA);
        return 0;
    }
    for (int i = 0; i < HIL_NJ; i++)
        if (ctl->m.theta[i] < c->theta_min[i] + c->joint_margin || ctl->m.theta[i] > c->theta_max[i] - c->joint_margin) {
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_JOINT_LIMIT);
            return 0;
        }

    /* Kinematics calculator: R_IE from the gyro attitude and the measured
     * joint angles (Eq. 28); the carrier rate in I for Eq. 37. */
    hil_mat3_t R_IB = hil_quat_to_mat3(ctl->m.q_IB);
    hil_kin_t kin;
    if (hil_kin_compute(&ctl->robot, R_IB, hil_v3_zero(), ctl->m.theta, &kin) != 0) {
        hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_NONFINITE);
        return 0;
    }
    ctl_relative_pose_I(kin.R_IE, ctl->dP_E, ctl->dPhi_E, &out->dP_I, &out->dPhi_I);
    ctl->m.dP_I = out->dP_I;
    ctl->m.dPhi_I = out->dPhi_I;
    hil_vec3_t omega0_bar_I = hil_m3_mul_v(R_IB, ctl->m.omega0_B); /* Eq. 34 input */

    /* The identification manoeuvre: for its duration the motion controller
     * drives E to the desired pose D(t) in G instead of to G (error
     * T_ED = T_EG T_GD, Eq. 28-29 applied to D), with the feed-forward of
     * D's velocity; the target's v_t stays in Eq. 33. */
    hil_vec3_t e_P = out->dP_I, e_Phi = out->dPhi_I, v_ff = hil_v3_zero(), w_ff = hil_v3_zero();
    int man = 0;
    if (c->man_enabled && !ctl->man_done) {
        if (!ctl->man_started) {
            ctl->man_started = 1;
            ctl->man_t0 = now_us;
        }
        double tm = (double)(now_us - ctl->man_t0) * US;
        if (tm >= c->man_duration) {
            ctl->man_done = 1;
            ctl->v_i_I = ctl->omega_i_I = hil_v3_zero();
        } else {
            man = 1;
            hil_xform_t T_GD;
            hil_vec3_t v_G, w_G;
            ctl_manoeuvre_pose(c, tm, &T_GD, &v_G, &w_G);
            hil_xform_t T_EG = hil_xform(hil_quat_to_mat3(hil_quat_exp(ctl->dPhi_E)), ctl->dP_E);
            hil_xform_t T_ED = hil_xform_mul(T_EG, T_GD);
            hil_vec3_t eP_E = T_ED.p, ePhi_E = hil_quat_log(hil_mat3_to_quat(T_ED.R));
            ctl_relative_pose_I(kin.R_IE, eP_E, ePhi_E, &e_P, &e_Phi);
            hil_mat3_t R_IG = hil_m3_mul(kin.R_IE, T_EG.R);
            v_ff = hil_m3_mul_v(R_IG, v_G);
            w_ff = hil_m3_mul_v(R_IG, w_G);
        }
    }
    out->manoeuvre = man;

    /* Integral action (beyond the paper): once per new measurement, only
     * close to the target, limited in size. It removes the steady offset
     * that the joint servo's and the model's velocity errors leave. */
    if (ctl->m.camera_utime != ctl->integ_utime) {
        ctl->integ_utime = ctl->m.camera_utime;
        if (!man && hil_v3_norm(out->dP_I) < c->i_zone_position && hil_v3_norm(out->dPhi_I) < c->i_zone_attitude) {
            double T = c->period;
            ctl->v_i_I = clamp_norm(hil_v3_add(ctl->v_i_I, hil_v3(c->Ki[0] * T * out->dP_I.x, c->Ki[1] * T * out->dP_I.y,
                                                                 c->Ki[2] * T * out->dP_I.z)),
                                    c->i_max_v);
            ctl->omega_i_I = clamp_norm(hil_v3_add(ctl->omega_i_I, hil_v3(c->Ki[3] * T * out->dPhi_I.x,
                                                                         c->Ki[4] * T * out->dPhi_I.y,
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
    int rc = hil_model_ik(&kin, out->gamma, b0_I, out->v_d_I, out->omega_d_I, omega0_bar_I, &opts, out->theta_dot_d,
                          &out->ik);
    int finite = rc == 0;
    for (int i = 0; i < HIL_NJ; i++)
        finite = finite && isfinite(out->theta_dot_d[i]);
    if (!finite) {
        hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_NONFINITE);
        return 0;
    }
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

    if (window_mean(ctl, now_us, &out->dP_mean, &out->dPhi_mean) && !man && out->dP_mean <= c->tol_position &&
        out->dPhi_mean <= c->tol_attitude)
        ctl->captured = 1;
    ctl->mode = out->mode = ctl->captured ? CTL_MODE_CAPTURED : CTL_MODE_APPROACH;
    ctl->why = out->why = CTL_WHY_NONE;
    out->hold = 0;
    return 0;
}

/* ---- model-only approach ------------------------------------------------------ */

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
    ctl_sim_t sim;
    ctl_sim_init(&sim, opts && opts->plant ? opts->plant : &nom, scn);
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
            ctl_check_cycle_t cyc = {.t = t * US, .sim = &sim, .theta_dot = td, .omega0_I = w0_I, .p_CM = p_CM,
                                     .q_CM = q_CM, .out = &out};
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
    else if (c->man_enabled &&
             (res->view_min < c->man_view_min || res->view_max > c->man_view_max || res->view_angle > c->man_view_angle))
        g_snprintf(res->why, sizeof res->why,
                   "the manoeuvre takes the bundle out of the camera's view (distance %.3f..%.3f m, off-axis %.1f "
                   "deg; allowed %.2f..%.2f m, %.1f deg)",
                   res->view_min, res->view_max, res->view_angle * 180.0 / M_PI, c->man_view_min, c->man_view_max,
                   c->man_view_angle * 180.0 / M_PI);
    else if (res->min_sigma < c->check_sigma_min)
        g_snprintf(res->why, sizeof res->why,
                   "the arm passes near a singularity (sigma_min %.3f, required %.3f)", res->min_sigma,
                   c->check_sigma_min);
    else
        res->ok = 1;
    return 0;
}
