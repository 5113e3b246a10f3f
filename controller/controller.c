/* The central controller core (controller.h): its configuration, frames and
 * scenario, its lifetime and its inputs with their history. The motion law
 * is ctl_motion.c, the modes ctl_mode.c, the estimator glue ctl_est.c, the
 * model-only approach ctl_check.c (controller/ctl_internal.h). */
#include "controller/ctl_internal.h"

#include "common/hil_scenario.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    if (get_pos(cfg, C, "period", 10.0, &c->period, err) ||
        hil_config_get_bool(cfg, C, "fixed_nominal", &c->fixed_nominal, err))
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
        get_pos(cfg, CA, "tol_attitude", 0.5, &c->tol_attitude, err) ||
        get_pos(cfg, CA, "dwell", 60.0, &c->dwell, err) ||
        get_pos(cfg, IN, "joint_timeout", 10.0, &c->joint_timeout, err) ||
        get_pos(cfg, IN, "gyro_timeout", 10.0, &c->gyro_timeout, err) ||
        get_pos(cfg, IN, "camera_timeout", 10.0, &c->camera_timeout, err) ||
        hil_config_get_double_opt(cfg, IN, "camera_rate", 1.0 / c->period, &c->camera_rate, err) ||
        get_pos(cfg, IN, "future_slack", 10.0, &c->future_slack, err) ||
        get_pos(cfg, IN, "camera_range_max", 100.0, &c->camera_range_max, err) ||
        hil_config_get_double_in(cfg, IN, "dead_reckon", 0.0, 600.0, &c->dead_reckon, err) ||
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
    if (!isfinite(c->camera_rate) || !(c->camera_rate > 0.0))
        return hil_config_error_value(cfg, IN, "camera_rate", "a positive rate in Hz (the camera's CAMERA_POSE rate)",
                                      err);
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
            return hil_config_error_value(cfg, MA,
                                          !(c->man_period_position[i] >= 1.0) ? "period_position" : "period_attitude",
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

/* ---- the controller: lifetime and inputs ------------------------------------ */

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
    if (!hil_v3_isfinite(omega_B) || !isfinite(q_IB.w) || !isfinite(q_IB.x) || !isfinite(q_IB.y) || !isfinite(q_IB.z))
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

ctl_input_t ctl_set_camera_in(ctl_t *ctl, int64_t now_us, const ctl_camera_in_t *in)
{
    if (in->n_tags < 0 || (in->n_tags > 0 && !in->tag_ids))
        return CTL_IN_RANGE;
    if (in->tag_ids && !ctl_plaus_tags_ok(ctl, in->n_tags, in->tag_ids))
        return CTL_IN_TAG_ID;
    if (!in->ok)
        return CTL_IN_OK; /* a valid message without a measurement: the target is not seen */
    const hil_vec3_t p_CM = in->p_CM;
    const hil_quat_t q_CM = in->q_CM;
    if (!hil_v3_isfinite(p_CM) || !isfinite(q_CM.w) || !isfinite(q_CM.x) || !isfinite(q_CM.y) || !isfinite(q_CM.z))
        return CTL_IN_NONFINITE;
    /* In front of the camera, within range, a unit quaternion. */
    if (!(p_CM.z > 0.0) || hil_v3_norm(p_CM) > ctl->c.camera_range_max || fabs(hil_quat_norm(q_CM) - 1.0) > 1e-3)
        return CTL_IN_RANGE;
    ctl_input_t r = check_time(ctl, now_us, in->utime, ctl->c.camera_timeout);
    if (r != CTL_IN_OK)
        return r;
    if (ctl->m.have_camera && in->utime <= ctl->m.camera_utime)
        return CTL_IN_STALE;
    if (in->cov) {
        r = ctl_plaus_check(ctl, in, NULL);
        if (r != CTL_IN_OK)
            return r;
        ctl_plaus_commit(ctl, in);
    }
    ctl->m.have_camera = 1;
    ctl->m.camera_utime = in->utime;
    ctl->m.p_CM = p_CM;
    ctl->m.q_CM = hil_quat_normalize(q_CM);
    ctl_relative_pose_E(&ctl->fr, p_CM, q_CM, &ctl->dP_E, &ctl->dPhi_E);
    win_sample_t *w = &ctl->win[ctl->win_head];
    w->utime = in->utime;
    w->dP_E = ctl->dP_E;
    w->dPhi_E = ctl->dPhi_E;
    ctl->win_head = (ctl->win_head + 1) % WIN_N;
    if (ctl->win_count < WIN_N)
        ctl->win_count++;
    return CTL_IN_OK;
}

ctl_input_t ctl_set_camera(ctl_t *ctl, int64_t now_us, int64_t utime, int ok, hil_vec3_t p_CM, hil_quat_t q_CM)
{
    ctl_camera_in_t in = {.utime = utime, .ok = ok, .p_CM = p_CM, .q_CM = q_CM};
    return ctl_set_camera_in(ctl, now_us, &in);
}

void ctl_get_meas(const ctl_t *ctl, ctl_meas_t *m) { *m = ctl->m; }

/* The two samples of a ring (newest first) around t: *a at or before t,
 * *b after it (b < 0 when t is at or past the newest). -1 when none is
 * within 0.1 s. */
static int bracket(int64_t t, int head, int count, int64_t (*utime_of)(const void *, int), const void *ring, int *a,
                   int *b)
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
