/* The rig's config files (config/rig/ files, config/frames.ini, the
 * scenario's [target] and [plant]), with one-line errors. */
#include <math.h>
#include <string.h>

#include "common/hil_frames.h"
#include "common/hil_scenario.h"
#include "rig/rig.h"

static int get_vec(hil_config_t *c, const char *g, const char *k, hil_vec3_t *v, GError **err)
{
    double a[3];
    if (hil_config_get_doubles(c, g, k, a, 3, err) != 0)
        return -1;
    *v = hil_v3_load(a);
    if (!hil_v3_isfinite(*v) || hil_v3_norm(*v) > 100.0)
        return hil_config_error_value(c, g, k, "three finite values in m, within 100 m", err);
    return 0;
}

int rig_config_xform(hil_config_t *c, const char *group, const char *p_key, const char *q_key, hil_xform_t *T,
                     GError **err)
{
    hil_vec3_t p;
    double q[4];
    if (get_vec(c, group, p_key, &p, err) != 0 || hil_config_get_doubles(c, group, q_key, q, 4, err) != 0)
        return -1;
    hil_quat_t qq = hil_quat_load(q);
    if (!(fabs(hil_quat_norm(qq) - 1.0) <= 1e-6))
        return hil_config_error_value(c, group, q_key, "a unit quaternion w; x; y; z (|q| within 1e-6 of 1)", err);
    *T = hil_xform(hil_quat_to_mat3(hil_quat_normalize(qq)), p);
    return 0;
}

static int get6(hil_config_t *c, const char *g, const char *k, double lo, double hi, double v[RIG_NJ], GError **err)
{
    if (hil_config_get_doubles(c, g, k, v, RIG_NJ, err) != 0)
        return -1;
    for (int j = 0; j < RIG_NJ; j++)
        if (!(v[j] >= lo && v[j] <= hi)) {
            char what[96];
            g_snprintf(what, sizeof what, "six values within [%g, %g]", lo, hi);
            return hil_config_error_value(c, g, k, what, err);
        }
    return 0;
}

int rig_robot_load(hil_config_t *c, rig_robot_t *r, GError **err)
{
    if (hil_config_get_double_in(c, "geometry", "a1", 0.0, 2.0, &r->a1, err) != 0 ||
        hil_config_get_double_in(c, "geometry", "a2", -1.0, 1.0, &r->a2, err) != 0 ||
        hil_config_get_double_in(c, "geometry", "c1", 0.0, 3.0, &r->c1, err) != 0 ||
        hil_config_get_double_in(c, "geometry", "c2", 0.05, 3.0, &r->c2, err) != 0 ||
        hil_config_get_double_in(c, "geometry", "c3", 0.05, 3.0, &r->c3, err) != 0 ||
        hil_config_get_double_in(c, "geometry", "c4", 0.0, 1.0, &r->c4, err) != 0)
        return -1;
    if (get6(c, "limits", "q_min", -2.0 * M_PI, 2.0 * M_PI, r->q_min, err) != 0 ||
        get6(c, "limits", "q_max", -2.0 * M_PI, 2.0 * M_PI, r->q_max, err) != 0 ||
        get6(c, "limits", "qd_max", 1e-3, 50.0, r->qd_max, err) != 0 ||
        get6(c, "limits", "qdd_max", 1e-3, 500.0, r->qdd_max, err) != 0)
        return -1;
    for (int j = 0; j < RIG_NJ; j++)
        if (!(r->q_min[j] < r->q_max[j]))
            return hil_config_error_value(c, "limits", "q_max", "each above the same joint's q_min", err);
    return 0;
}

static int load_robot_file(const char *path, rig_robot_t *r, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = rig_robot_load(c, r, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

static int load_frames(const char *path, rig_config_t *cfg, GError **err)
{
    hil_frames_t f;
    if (hil_frames_load(path, &f, err) != 0)
        return -1;
    cfg->T_EC = hil_frames_T_EC(&f);
    cfg->T_GM = hil_frames_T_GM(&f);
    return 0;
}

/* [target] (for p_TG, q_TG) and [plant] (for truth_rate_hz) with the
 * scenario's loader: the rig never reads the scenario's truth. The loader
 * refuses a truth period that is no whole number of microseconds. */
static int load_scenario(const char *path, rig_config_t *cfg, GError **err)
{
    hil_scenario_t s;
    if (hil_scenario_load(path, HIL_SCN_TARGET | HIL_SCN_PLANT, &s, err) != 0)
        return -1;
    cfg->T_TG = hil_xform(hil_quat_to_mat3(s.target.q_TG), s.target.p_TG);
    cfg->truth_period_us = llround(1e6 / s.plant.truth_rate_hz);
    return 0;
}

int rig_servo_config_read(hil_config_t *c, rig_servo_config_t *s, int *robot_every, GError **err)
{
    long order;
    if (hil_config_get_double_in(c, "servo", "cycle", 1e-4, 0.1, &s->cycle, err) != 0 ||
        hil_config_get_double_in(c, "servo", "delay", 0.0, 0.5, &s->delay, err) != 0 ||
        hil_config_get_int_in(c, "servo", "order", 0, 2, &order, err) != 0 ||
        hil_config_get_double_in(c, "servo", "tau", 0.0, 1.0, &s->tau, err) != 0 ||
        hil_config_get_double_in(c, "servo", "omega_n", 0.0, 1e4, &s->omega_n, err) != 0 ||
        hil_config_get_double_in(c, "servo", "zeta", 0.0, 10.0, &s->zeta, err) != 0 ||
        hil_config_get_bool(c, "servo", "compensate", &s->compensate, err) != 0)
        return -1;
    s->order = (int)order;
    long every;
    if (hil_config_get_int_opt(c, "servo", "robot_every", 1, &every, err) != 0)
        return -1;
    if (every < 1 || every > 1000)
        return hil_config_error_value(c, "servo", "robot_every", "a whole number of cycles, 1 to 1000", err);
    *robot_every = (int)every;
    double nd = s->delay / s->cycle;
    if (fabs(nd - round(nd)) > 1e-6 || round(nd) >= RIG_DELAY_MAX)
        return hil_config_error_value(c, "servo", "delay", "a whole number of cycles, fewer than 256", err);
    if (s->order == 1 && !(s->tau > 0.0))
        return hil_config_error_value(c, "servo", "tau", "a time constant > 0 s with order = 1", err);
    if (s->order == 2 && !(s->omega_n > 0.0 && s->omega_n * s->cycle <= 0.5 && s->zeta > 0.0))
        return hil_config_error_value(c, "servo", "omega_n",
                                      "> 0 with omega_n * cycle <= 0.5 (and zeta > 0) for order = 2", err);
    return 0;
}

static int load_rig(hil_config_t *c, rig_config_t *cfg, GError **err)
{
    static const char *const rg[2] = {"robot_a", "robot_b"};
    for (int r = 0; r < 2; r++) {
        if (rig_config_xform(c, rg[r], "p_Lb", "q_Lb", &cfg->T_Lb[r], err) != 0 ||
            get6(c, rg[r], "home", -2.0 * M_PI, 2.0 * M_PI, cfg->home[r], err) != 0)
            return -1;
        if (!rig_within_limits(&cfg->robot[r], cfg->home[r], 0.0))
            return hil_config_error_value(c, rg[r], "home", "joint angles within the robot's limits", err);
    }
    if (rig_config_xform(c, "tool_a", "p_FE", "q_FE", &cfg->T_FE, err) != 0 ||
        rig_config_xform(c, "mockup_b", "p_FG", "q_FG", &cfg->T_FG, err) != 0 ||
        rig_config_xform(c, "scene", "p_LG0", "q_LG0", &cfg->T_LG0, err) != 0)
        return -1;
    const char *mode;
    if (hil_config_get_string(c, "scene", "mode", &mode, err) != 0)
        return -1;
    if (strcmp(mode, "hold") == 0)
        cfg->mode = RIG_MODE_HOLD;
    else if (strcmp(mode, "follow") == 0)
        cfg->mode = RIG_MODE_FOLLOW;
    else
        return hil_config_error_value(c, "scene", "mode", "hold or follow", err);

    if (rig_servo_config_read(c, &cfg->servo, &cfg->robot_every, err) != 0)
        return -1;

    rig_sup_config_t *u = &cfg->sup;
    const char *g = "supervisor";
    if (get_vec(c, g, "box_min", &u->box_min, err) != 0 || get_vec(c, g, "box_max", &u->box_max, err) != 0)
        return -1;
    if (!(u->box_min.x < u->box_max.x && u->box_min.y < u->box_max.y && u->box_min.z < u->box_max.z))
        return hil_config_error_value(c, g, "box_max", "each coordinate above box_min's", err);
    if (hil_config_get_double_in(c, g, "margin", 0.0, 0.5, &u->margin_m, err) != 0 ||
        hil_config_get_double_in(c, g, "limit_margin", 0.0, 0.5, &u->limit_margin, err) != 0 ||
        hil_config_get_double_in(c, g, "flange_speed_max", 1e-3, 5.0, &u->flange_speed_max, err) != 0 ||
        hil_config_get_double_in(c, g, "rate_frac", 0.01, 1.0, &u->rate_frac, err) != 0 ||
        hil_config_get_double_in(c, g, "clearance_min", 0.0, 1.0, &u->clearance_min, err) != 0 ||
        hil_config_get_double_in(c, g, "tool_radius", 0.0, 0.5, &u->tool_radius, err) != 0 ||
        hil_config_get_double_in(c, g, "mockup_radius", 0.0, 1.0, &u->mockup_radius, err) != 0 ||
        hil_config_get_double_in(c, g, "corridor_radius", 0.0, 1.0, &u->corridor_radius, err) != 0 ||
        hil_config_get_double_in(c, g, "corridor_length", 0.0, 3.0, &u->corridor_length, err) != 0 ||
        hil_config_get_double_in(c, g, "corridor_depth", 0.0, 0.2, &u->corridor_depth, err) != 0 ||
        hil_config_get_double_in(c, g, "jump_m", 1e-4, 1.0, &u->jump_m, err) != 0 ||
        hil_config_get_double_in(c, g, "jump_rad", 1e-4, 1.0, &u->jump_rad, err) != 0 ||
        hil_config_get_double_in(c, g, "truth_timeout", 1e-3, 10.0, &u->truth_timeout, err) != 0 ||
        hil_config_get_double_in(c, g, "align_frac", 0.01, 1.0, &u->align_frac, err) != 0)
        return -1;
    return 0;
}

/* Both robots must reach the capture pose at the scene's place (E = G =
 * T_LG0) within their limits: otherwise base placement or mounting is
 * inconsistent. */
static int check_reach(hil_config_t *c, const rig_config_t *cfg, GError **err)
{
    hil_xform_t T_bF[2];
    rig_flange_targets(cfg, cfg->T_LG0, cfg->T_LG0, T_bF);
    static const char *const key[2] = {"p_FE", "p_FG"};
    static const char *const grp[2] = {"tool_a", "mockup_b"};
    for (int r = 0; r < 2; r++) {
        double q[RIG_NJ];
        int rc = rig_ik_nearest(&cfg->robot[r], T_bF[r], cfg->home[r], q);
        if (rc != RIG_OK) {
            char what[160];
            g_snprintf(what, sizeof what,
                       "a mounting with which robot %c reaches the capture pose [scene] p_LG0 (it is %s)", 'A' + r,
                       rc == RIG_EUNREACHABLE ? "out of reach" : "beyond the joint limits");
            return hil_config_error_value(c, grp[r], key[r], what, err);
        }
    }
    return 0;
}

int rig_config_load(const char *rig_path, const char *robot_path, const char *frames_path, const char *scenario_path,
                    rig_config_t *cfg, GError **err)
{
    memset(cfg, 0, sizeof *cfg);
    if (load_robot_file(robot_path, &cfg->robot[0], err) != 0)
        return -1;
    cfg->robot[1] = cfg->robot[0];
    if (load_frames(frames_path, cfg, err) != 0 || load_scenario(scenario_path, cfg, err) != 0)
        return -1;
    hil_config_t *c = hil_config_load(rig_path, err);
    if (!c)
        return -1;
    int rc = load_rig(c, cfg, err) != 0 || check_reach(c, cfg, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}
