/* The hil-controller process (controller/controller_app.h). */
#include "controller/controller_app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "camera/camera.h"
#include "estimator/est_msg.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"

typedef controller_app_t app_t;

#define DEFAULT_SCENARIO "config/scenario/paper.ini"

hil_reject_t controller_app_check_input(ctl_input_t r)
{
    switch (r) {
    case CTL_IN_OK: return HIL_ACCEPT;
    case CTL_IN_NONFINITE: return HIL_REJECT_NONFINITE;
    case CTL_IN_RANGE: return HIL_REJECT_RANGE;
    case CTL_IN_TAG_ID: return HIL_REJECT_TAG_ID;
    case CTL_IN_JUMP: return HIL_REJECT_JUMP;
    case CTL_IN_COV_FLOOR: return HIL_REJECT_COV_FLOOR;
    case CTL_IN_STALE:
    default: return HIL_REJECT_STALE;
    }
}

hil_reject_t controller_app_on_joints(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_state_t *m = msg;
    app_t *a = user;
    ctl_input_t r = ctl_set_joints(a->ctl, hil_proc_now(a->proc), m->utime, m->theta, m->theta_dot);
    if (r == CTL_IN_OK)
        ctl_est_joints(a->ce, m->utime, m->theta, m->theta_dot);
    return controller_app_check_input(r);
}

hil_reject_t controller_app_on_gyro(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_gyro_t *m = msg;
    app_t *a = user;
    ctl_input_t r = ctl_set_gyro(a->ctl, hil_proc_now(a->proc), m->utime, m->valid, hil_v3_load(m->omega_B),
                                 hil_quat_load(m->q_IB));
    if (r == CTL_IN_OK)
        ctl_est_gyro(a->ce, m->utime, hil_quat_load(m->q_IB), hil_v3_load(m->omega_B));
    if (r == CTL_IN_STALE && !m->valid)
        return HIL_ACCEPT; /* the gyro says it has no data yet (its first sample): unused, but nothing is wrong */
    return controller_app_check_input(r);
}

hil_reject_t controller_app_on_camera(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_camera_pose_t *m = msg;
    app_t *a = user;
    if (m->n_tags < 0)
        return HIL_REJECT_SIZE;
    if (m->status < HIL_CAMERA_POSE_T_STATUS_OK || m->status > HIL_CAMERA_POSE_T_STATUS_STALE_INPUT)
        return HIL_REJECT_RANGE;
    int ok = m->status == HIL_CAMERA_POSE_T_STATUS_OK;
    ctl_camera_in_t in = {.utime = m->utime,
                          .ok = ok,
                          .p_CM = hil_v3_load(m->p_CM),
                          .q_CM = hil_quat_load(m->q_CM),
                          .cov = m->cov,
                          .exposure_s = m->exposure_s,
                          .n_tags = m->n_tags,
                          .tag_ids = m->tag_ids};
    ctl_input_t r = ctl_set_camera_in(a->ctl, hil_proc_now(a->proc), &in);
    if (r == CTL_IN_OK && ok)
        ctl_est_camera(a->ce, m->utime, hil_v3_load(m->p_CM), hil_quat_load(m->q_CM));
    return controller_app_check_input(r);
}

/* The pose plausibility of docs/CONTROLLER.md (estimator/est_plaus.h): the
 * camera's own bundle and intrinsics (its ids, its covariance floor), the
 * target's drift bound from the scenario, k_sigma 5. */
static int plaus_config(const app_t *a, const ctl_frames_t *fr, const ctl_scenario_t *scn, hil_vec3_t v_t,
                        ctl_plaus_cfg_t *pc, GError **err)
{
    if (est_plaus_cfg_load(a->camera_path ? a->camera_path : "config/camera/camera.ini",
                           a->bundle_path ? a->bundle_path : "config/camera/bundle.ini", pc, err) != 0)
        return -1;
    est_plaus_cfg_drift(pc, v_t, scn->v_t_I, scn->omega_t_I, scn->p_TG, fr->T_GM.p);
    return 0;
}

/* Load robot, controller config, frames and scenario. */
static int load_all(const app_t *a, const char *scn_path, hil_robot_t *robot, ctl_config_t *c, ctl_frames_t *fr,
                    ctl_scenario_t *scn, GError **err)
{
    if (hil_robot_load(a->robot_path ? a->robot_path : "config/robot/table1.ini", robot, err) != 0)
        return -1;
    if (ctl_config_read(a->cfg_path ? a->cfg_path : "config/controller.ini", robot, c, err) != 0)
        return -1;
    if (ctl_frames_load(a->frames_path ? a->frames_path : "config/frames.ini", fr, err) != 0)
        return -1;
    return ctl_scenario_load(scn_path, scn, err);
}

static void print_check(const char *prog, const char *scn_path, const ctl_check_t *r)
{
    if (r->ok)
        printf("%s: %s: capture pose reachable: model-only approach captures at %.1f s (initial %.1f mm, %.1f deg); "
               "closest joint limit %.1f deg (joint %d); sigma_min %.3f; peak rate %.0f %% of the limit\n",
               prog, scn_path, r->t_captured, r->dP0 * 1e3, r->dPhi0 * 180.0 / M_PI, r->min_margin * 180.0 / M_PI,
               r->min_margin_joint, r->min_sigma, r->max_rate_ratio * 100.0);
    if (r->ok && r->view_max > 0.0)
        printf("%s: %s: identification manoeuvre: camera to bundle %.3f..%.3f m, at most %.1f deg off axis\n", prog,
               scn_path, r->view_min, r->view_max, r->view_angle * 180.0 / M_PI);
    if (!r->ok)
        fprintf(stderr, "%s: %s: scenario refused: %s\n", prog, scn_path, r->why);
}

/* ---- live ------------------------------------------------------------------------ */

int controller_app_connect(hil_proc_t *p, void *app, GError **err)
{
    (void)err;
    const app_t *a = app;
    /* floods: each CAMERA_POSE source is held to the camera's rate (checked
     * positive and finite by ctl_config_read()) */
    hil_node_declare_rate(hil_proc_node(p), "CAMERA_POSE", a->c.camera_rate);
    return 0;
}

int controller_app_configure(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->proc = p;
    a->last_mode = a->last_why = -1;
    hil_robot_t robot;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    const char *scenario = a->scn_path ? a->scn_path : DEFAULT_SCENARIO;
    if (load_all(a, scenario, &robot, &a->c, &fr, &scn, err) != 0)
        return HIL_EXIT_USAGE;
    if (a->fixed_nominal)
        a->c.fixed_nominal = 1;
    if (!a->no_check) {
        ctl_check_t r;
        if (ctl_check_scenario(&robot, &a->c, &fr, &scn, &r) != 0) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: the scenario cannot be checked", scenario);
            return HIL_EXIT_USAGE;
        }
        if (!r.ok) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: scenario refused: %s", scenario, r.why);
            return HIL_EXIT_USAGE;
        }
    }

    const hil_vec3_t v_t = a->c.v_t_from_scenario ? scn.v_t_I : a->c.v_t_I;
    /* [excitation] belongs to the manoeuvre, which this controller does not run yet */
    est_file_t ef;
    if (est_file_load(a->est_path ? a->est_path : "config/estimator.ini", &ef, err) != 0)
        return HIL_EXIT_USAGE;
    a->in_use = a->method ? (est_method_t)est_method_from_name(a->method) : ef.in_use; /* checked when parsed */
    est_config_t *ecfg = ef.cfg;
    const double gap = ef.stream_gap_max_s;
    /* One v_t for the whole controller (Eq. 30 in the estimator, Eq. 33 here). */
    for (int m = 0; m < EST_NMETHODS; m++)
        ecfg[m].v_t_I = v_t;
    a->ctl = ctl_create(&robot, &a->c, &fr, scn.m0_nom, scn.b0_nom_B, v_t);
    a->ce = ctl_est_create(ecfg, a->in_use, &robot, &fr, scn.m0_nom, scn.b0_nom_B, gap);
    if (!a->ctl || !a->ce) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "the config does not make a controller and estimator");
        return HIL_EXIT_USAGE;
    }
    ctl_plaus_cfg_t pc;
    if (plaus_config(a, &fr, &scn, v_t, &pc, err) != 0)
        return HIL_EXIT_USAGE;
    ctl_plaus_configure(a->ctl, &pc);
    a->period_us = (int64_t)llround(a->c.period * 1e6);
    /* one command and status per cycle, up to 8 estimates of each method (controller_app_step()) */
    hil_proc_publishes(p, "JOINT_CMD", 1.0 / a->c.period);
    hil_proc_publishes(p, "CONTROLLER_STATUS", 1.0 / a->c.period);
    hil_proc_publishes(p, "MASS_ESTIMATE", 8.0 * EST_NMETHODS / a->c.period);
    a->M_m = hil_robot_arm_mass(&robot);
    return 0;
}

static void status_from_output(const app_t *a, int64_t now, const ctl_output_t *o, hil_controller_status_t *st)
{
    *st = (hil_controller_status_t){.utime = now, .seq = a->seq};
    hil_v3_store(o->dP_I, st->dP_I);
    hil_v3_store(o->dPhi_I, st->dPhi_I);
    hil_v3_store(o->v_d_I, st->v_d_I);
    hil_v3_store(o->omega_d_I, st->omega_d_I);
    memcpy(st->theta_dot_d, o->theta_dot_d, sizeof st->theta_dot_d);
    st->manipulability = o->ik.manipulability;
    st->ik_flags = (int32_t)o->ik.flags;
    st->mode = (int8_t)o->mode;
    st->reason = (int8_t)o->why;
    st->fixed_nominal = (int8_t)a->c.fixed_nominal;
    st->gamma = o->gamma;
    st->m0 = -1.0 / o->gamma - a->M_m; /* Eq. 59 */
    hil_v3_store(o->b0_B, st->b0_B);
    st->dP_mean = o->dP_mean;
    st->dPhi_mean = o->dPhi_mean;
    st->camera_age_s = (double)o->camera_age_us * 1e-6;
    st->sigma_min = o->ik.sigma_min;
    st->rate_scale = o->ik.scale;
    st->est_refused = ctl_est_refused(a->ctl);
    st->est_in_use = (int8_t)ctl_estimate_in_use(a->ctl);
}

int64_t controller_app_step(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    if (!a->started) {
        a->started = 1;
        a->next = now;
    }
    /* the estimator first, so that a new estimate is used this cycle */
    est_estimate_t e[8][EST_NMETHODS];
    int ns = 0;
    while (ns < 8 && ctl_est_next(a->ce, a->ctl, e[ns]))
        ns++;
    ctl_output_t o;
    ctl_cycle(a->ctl, now, &o);

    hil_joint_cmd_t cmd = {.utime = now, .seq = a->seq};
    memcpy(cmd.theta_dot_d, o.theta_dot_d, sizeof cmd.theta_dot_d);
    cmd.mode = o.hold ? HIL_JOINT_CMD_T_MODE_HOLD : HIL_JOINT_CMD_T_MODE_RATE;
    hil_controller_status_t st;
    status_from_output(a, now, &o, &st);
    int pub_err = HIL_PROC_PUBLISH(p, "JOINT_CMD", hil_joint_cmd_t, &cmd) != 0 ||
                  HIL_PROC_PUBLISH(p, "CONTROLLER_STATUS", hil_controller_status_t, &st) != 0;
    for (int k = 0; k < ns * EST_NMETHODS && !pub_err; k++) {
        int m = k % EST_NMETHODS;
        hil_mass_estimate_t me;
        est_to_mass_estimate(&e[k / EST_NMETHODS][m], m == (int)a->in_use && !a->c.fixed_nominal, a->est_seq++, &me);
        pub_err = HIL_PROC_PUBLISH(p, "MASS_ESTIMATE", hil_mass_estimate_t, &me) != 0;
    }
    if (pub_err)
        return HIL_PROC_DONE; /* the skeleton ends the run with HIL_EXIT_FAILURE */
    a->seq++;
    if ((int)o.mode != a->last_mode || (int)o.why != a->last_why) {
        char detail[96];
        g_snprintf(detail, sizeof detail, "%s%s%s", ctl_mode_name(o.mode), o.why ? ": " : "", ctl_why_name(o.why));
        int8_t hs = o.mode == CTL_MODE_SAFE || o.mode == CTL_MODE_ABORT ? HIL_HEARTBEAT_T_STATE_SAFE
                                                                        : HIL_HEARTBEAT_T_STATE_RUNNING;
        hil_node_set_state(hil_proc_node(p), hs, detail);
        fprintf(stderr, "%s: t=%.3f s: %s\n", hil_proc_name(p), (double)now * 1e-6, detail);
        a->last_mode = (int)o.mode;
        a->last_why = (int)o.why;
    }
    a->next += a->period_us;
    if (a->next <= now)
        a->next = now + a->period_us;
    return a->next;
}

void controller_app_destroy(void *app)
{
    app_t *a = app;
    ctl_destroy(a->ctl);
    ctl_est_destroy(a->ce);
    a->ctl = NULL;
    a->ce = NULL;
}

/* ---- the one-shot check ----------------------------------------------------------- */

/* --check-scenario FILE: the exit status. */
static int check_only(app_t *a, const char *name)
{
    g_autoptr(GError) err = NULL;
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    if (load_all(a, a->check_path, &robot, &c, &fr, &scn, &err) != 0) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        return HIL_EXIT_USAGE;
    }
    if (a->fixed_nominal)
        c.fixed_nominal = 1;
    ctl_check_t r;
    if (ctl_check_scenario(&robot, &c, &fr, &scn, &r) != 0) {
        fprintf(stderr, "%s: %s: the scenario cannot be checked\n", name, a->check_path);
        return HIL_EXIT_USAGE;
    }
    print_check(name, a->check_path, &r);
    return r.ok ? HIL_EXIT_OK : HIL_EXIT_USAGE;
}

int controller_app_parsed(hil_proc_t *p, void *app, GError **err)
{
    (void)err;
    app_t *a = app;
    if (a->method && est_method_from_name(a->method) < 0) {
        fprintf(stderr, "%s: --method: expected paper, rls or integral, got '%s'\n", hil_proc_name(p), a->method);
        return HIL_EXIT_USAGE;
    }
    return a->check_path ? check_only(a, hil_proc_name(p)) : HIL_PROC_CONTINUE;
}
