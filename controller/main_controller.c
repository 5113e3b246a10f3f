/* hil-controller: the central controller (controller/controller.h) on the
 * bus. JOINT_STATE, GYRO and CAMERA_POSE in (and the clock); every period
 * JOINT_CMD, CONTROLLER_STATUS and MASS_ESTIMATE out. It never subscribes
 * to truth, and reads only [nominal], [initial] and [target] of the
 * scenario. Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad
 * command line or config, or a scenario the pre-run check refuses; 1 when
 * LCM fails or on a clock ABORT. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_config.h"
#include "common/hil_node.h"
#include "controller/controller.h"
#include "estimator/est_msg.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"

typedef struct app {
    hil_clock_t *clk;
    ctl_t *ctl;
    ctl_est_t *ce;
} app_t;

static hil_reject_t map(ctl_input_t r)
{
    switch (r) {
    case CTL_IN_OK:
        return HIL_ACCEPT;
    case CTL_IN_NONFINITE:
        return HIL_REJECT_NONFINITE;
    case CTL_IN_RANGE:
        return HIL_REJECT_RANGE;
    case CTL_IN_STALE:
    default:
        return HIL_REJECT_STALE;
    }
}

static hil_reject_t on_joints(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_state_t *m = msg;
    app_t *a = user;
    ctl_input_t r = ctl_set_joints(a->ctl, hil_clock_now(a->clk), m->utime, m->theta, m->theta_dot);
    if (r == CTL_IN_OK)
        ctl_est_joints(a->ce, m->utime, m->theta, m->theta_dot);
    return map(r);
}

static hil_reject_t on_gyro(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_gyro_t *m = msg;
    app_t *a = user;
    ctl_input_t r = ctl_set_gyro(a->ctl, hil_clock_now(a->clk), m->utime, m->valid, hil_v3_load(m->omega_B),
                                 hil_quat_load(m->q_IB));
    if (r == CTL_IN_OK)
        ctl_est_gyro(a->ce, m->utime, hil_quat_load(m->q_IB), hil_v3_load(m->omega_B));
    return map(r);
}

static hil_reject_t on_camera(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_camera_pose_t *m = msg;
    app_t *a = user;
    if (m->n_tags < 0)
        return HIL_REJECT_SIZE;
    if (m->status < HIL_CAMERA_POSE_T_STATUS_OK || m->status > HIL_CAMERA_POSE_T_STATUS_REJECTED)
        return HIL_REJECT_RANGE;
    int ok = m->status == HIL_CAMERA_POSE_T_STATUS_OK;
    ctl_input_t r = ctl_set_camera(a->ctl, hil_clock_now(a->clk), m->utime, ok, hil_v3_load(m->p_CM),
                                   hil_quat_load(m->q_CM));
    if (r == CTL_IN_OK && ok)
        ctl_est_camera(a->ce, m->utime, hil_v3_load(m->p_CM), hil_quat_load(m->q_CM));
    return map(r);
}

static int load_config(const char *path, hil_config_t **cfg_out, GError **err)
{
    *cfg_out = hil_config_load(path, err);
    return *cfg_out ? 0 : -1;
}

/* Load robot, controller config, frames and scenario. */
static int load_all(const char *robot_path, const char *cfg_path, const char *frames_path, const char *scn_path,
                    hil_robot_t *robot, ctl_config_t *c, ctl_frames_t *fr, ctl_scenario_t *scn, GError **err)
{
    if (hil_robot_load(robot_path, robot, err) != 0)
        return -1;
    hil_config_t *cfg = NULL;
    if (load_config(cfg_path, &cfg, err) != 0)
        return -1;
    int rc = ctl_config_load(cfg, robot, c, err) != 0 || hil_config_finish(cfg, err) != 0 ? -1 : 0;
    hil_config_destroy(cfg);
    if (rc != 0)
        return -1;
    if (load_config(frames_path, &cfg, err) != 0)
        return -1;
    rc = ctl_frames_load(cfg, fr, err);
    hil_config_destroy(cfg);
    if (rc != 0)
        return -1;
    return ctl_scenario_load(scn_path, scn, err);
}

/* Every method's settings and the method in use, from config/estimator.ini. */
static int load_estimator(const char *path, est_config_t *cfg, est_method_t *in_use, double *gap, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = est_config_method_in_use(c, in_use, err);
    for (int m = 0; m < EST_NMETHODS && rc == 0; m++)
        rc = est_config_load(c, (est_method_t)m, &cfg[m], err);
    /* [excitation] belongs to the manoeuvre, which this controller does not run yet */
    if (rc == 0 && hil_config_has_group(c, "excitation")) {
        est_excite_t ex;
        rc = est_excite_load(c, "excitation", &ex, err);
    }
    if (rc == 0)
        rc = est_asm_config_load(c, gap, err);
    if (rc == 0)
        rc = hil_config_finish(c, err);
    hil_config_destroy(c);
    return rc;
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

int main(int argc, char **argv)
{
    g_autofree gchar *robot_path = NULL, *cfg_path = NULL, *frames_path = NULL, *scn_path = NULL,
                     *check_path = NULL, *est_path = NULL;
    gboolean fixed_nominal = FALSE, no_check = FALSE;
    GOptionEntry entries[] = {
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path, "Robot file (default config/robot/table1.ini)", "FILE"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &cfg_path, "Controller config (default config/controller.ini)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames_path,
         "Hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &scn_path,
         "Scenario: [nominal], [initial], [target] are read, never [truth] (default config/scenario/paper.ini)",
         "FILE"},
        {"estimator", 'e', 0, G_OPTION_ARG_FILENAME, &est_path,
         "Estimator settings, every method (default config/estimator.ini)", "FILE"},
        {"fixed-nominal", 'N', 0, G_OPTION_ARG_NONE, &fixed_nominal,
         "Estimator off: the nominal gamma and b0 (Eq. 58) in Eq. 37, whatever the config says", NULL},
        {"check-scenario", 'C', 0, G_OPTION_ARG_FILENAME, &check_path,
         "Only check FILE: run the model-only approach, print the verdict, exit 0 (reachable) or 2 (refused)",
         "FILE"},
        {"no-check", 0, 0, G_OPTION_ARG_NONE, &no_check, "Skip the pre-run check of the scenario at start-up", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-controller",
        .parameter = "- central controller of the space robot (self-tuning capture)",
        .summary = "JOINT_STATE, GYRO, CAMERA_POSE in; JOINT_CMD, CONTROLLER_STATUS, MASS_ESTIMATE out every "
                   "[controller] period (docs/CONTROLLER.md). Kinematics calculator Eq. 28-30, motion controller "
                   "Eq. 31-33, inverse kinematics Eq. 34-37. Before it starts it runs the model-only approach of "
                   "the scenario and refuses one whose capture pose is out of reach.\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config, or a "
                   "scenario the check refuses; 1 when LCM fails or on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *prog = cli.name;
    g_autoptr(GError) err = NULL;
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    const char *scenario = check_path ? check_path : scn_path ? scn_path : "config/scenario/paper.ini";
    if (load_all(robot_path ? robot_path : "config/robot/table1.ini", cfg_path ? cfg_path : "config/controller.ini",
                 frames_path ? frames_path : "config/frames.ini", scenario, &robot, &c, &fr, &scn, &err) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return 2;
    }
    if (fixed_nominal)
        c.fixed_nominal = 1;
    if (check_path || !no_check) {
        ctl_check_t r;
        if (ctl_check_scenario(&robot, &c, &fr, &scn, &r) != 0) {
            fprintf(stderr, "%s: %s: the scenario cannot be checked\n", prog, scenario);
            return 2;
        }
        if (check_path || !r.ok)
            print_check(prog, scenario, &r);
        if (check_path || !r.ok)
            return r.ok ? 0 : 2;
    }

    const hil_vec3_t v_t = c.v_t_from_scenario ? scn.v_t_I : c.v_t_I;
    est_config_t ecfg[EST_NMETHODS];
    est_method_t in_use;
    double gap;
    if (load_estimator(est_path ? est_path : "config/estimator.ini", ecfg, &in_use, &gap, &err) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return 2;
    }
    /* One v_t for the whole controller (Eq. 30 in the estimator, Eq. 33 here). */
    for (int m = 0; m < EST_NMETHODS; m++)
        ecfg[m].v_t_I = v_t;
    app_t a = {0};
    a.ctl = ctl_create(&robot, &c, &fr, scn.m0_nom, scn.b0_nom_B, v_t);
    ctl_est_t *ce = ctl_est_create(ecfg, in_use, &robot, &fr, scn.m0_nom, scn.b0_nom_B, gap);
    a.ce = ce;
    if (!a.ctl || !ce) {
        fprintf(stderr, "%s: the config does not make a controller and estimator\n", prog);
        ctl_destroy(a.ctl);
        ctl_est_destroy(ce);
        return 2;
    }
    hil_node_t *node = hil_node_create(prog, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        ctl_destroy(a.ctl);
        ctl_est_destroy(ce);
        return 1;
    }
    a.clk = hil_clock_create(node, cli.clock, &err);
    if (!a.clk || hil_node_subscribe(node, "JOINT_STATE", HIL_MSG(hil_joint_state_t), on_joints, &a) != 0 ||
        hil_node_subscribe(node, "GYRO", HIL_MSG(hil_gyro_t), on_gyro, &a) != 0 ||
        hil_node_subscribe(node, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_camera, &a) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err ? err->message : "cannot subscribe");
        if (a.clk)
            hil_clock_destroy(a.clk);
        hil_node_destroy(node);
        ctl_destroy(a.ctl);
        ctl_est_destroy(ce);
        return 1;
    }

    const int64_t period_us = (int64_t)llround(c.period * 1e6);
    const double M_m = hil_robot_arm_mass(&robot);
    int64_t seq = 0, est_seq = 0;
    int rc, last_mode = -1, last_why = -1;
    int64_t next = hil_clock_now(a.clk);
    while ((rc = hil_clock_wait(a.clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(a.clk);
        /* the estimator first, so that a new estimate is used this cycle */
        est_estimate_t e[8][EST_NMETHODS];
        int ns = 0;
        while (ns < 8 && ctl_est_next(ce, a.ctl, e[ns]))
            ns++;
        ctl_output_t o;
        ctl_cycle(a.ctl, now, &o);

        hil_joint_cmd_t cmd = {.utime = now, .seq = seq};
        memcpy(cmd.theta_dot_d, o.theta_dot_d, sizeof cmd.theta_dot_d);
        cmd.mode = o.hold ? HIL_JOINT_CMD_T_MODE_HOLD : HIL_JOINT_CMD_T_MODE_RATE;

        hil_controller_status_t st = {.utime = now, .seq = seq};
        hil_v3_store(o.dP_I, st.dP_I);
        hil_v3_store(o.dPhi_I, st.dPhi_I);
        hil_v3_store(o.v_d_I, st.v_d_I);
        hil_v3_store(o.omega_d_I, st.omega_d_I);
        memcpy(st.theta_dot_d, o.theta_dot_d, sizeof st.theta_dot_d);
        st.manipulability = o.ik.manipulability;
        st.ik_flags = (int32_t)o.ik.flags;
        st.mode = (int8_t)o.mode;
        st.reason = (int8_t)o.why;
        st.fixed_nominal = (int8_t)c.fixed_nominal;
        st.gamma = o.gamma;
        st.m0 = -1.0 / o.gamma - M_m; /* Eq. 59 */
        hil_v3_store(o.b0_B, st.b0_B);
        st.dP_mean = o.dP_mean;
        st.dPhi_mean = o.dPhi_mean;
        st.camera_age_s = (double)o.camera_age_us * 1e-6;
        st.sigma_min = o.ik.sigma_min;
        st.rate_scale = o.ik.scale;

        int pub_err = HIL_PUBLISH(node, "JOINT_CMD", hil_joint_cmd_t, &cmd) != 0 ||
                      HIL_PUBLISH(node, "CONTROLLER_STATUS", hil_controller_status_t, &st) != 0;
        for (int k = 0; k < ns * EST_NMETHODS && !pub_err; k++) {
            int m = k % EST_NMETHODS;
            const est_estimate_t *ek = &e[k / EST_NMETHODS][m];
            hil_mass_estimate_t me;
            est_to_mass_estimate(ek, m == (int)in_use && !c.fixed_nominal, est_seq++, &me);
            pub_err = HIL_PUBLISH(node, "MASS_ESTIMATE", hil_mass_estimate_t, &me) != 0;
        }
        if (pub_err) {
            fprintf(stderr, "%s: publish failed\n", prog);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        seq++;
        if (o.mode != last_mode || o.why != last_why) {
            char detail[96];
            g_snprintf(detail, sizeof detail, "%s%s%s", ctl_mode_name(o.mode), o.why ? ": " : "", ctl_why_name(o.why));
            int8_t hs = o.mode == CTL_MODE_SAFE || o.mode == CTL_MODE_ABORT ? HIL_HEARTBEAT_T_STATE_SAFE
                                                                            : HIL_HEARTBEAT_T_STATE_RUNNING;
            hil_node_set_state(node, hs, detail);
            fprintf(stderr, "%s: t=%.3f s: %s\n", prog, (double)now * 1e-6, detail);
            last_mode = o.mode;
            last_why = o.why;
        }
        hil_node_heartbeat(node, now, 1000000);
        next += period_us;
        if (next <= now)
            next = now + period_us;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", prog, (double)hil_clock_now(a.clk) * 1e-6);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(node, hil_clock_now(a.clk), 0);
    hil_clock_destroy(a.clk);
    hil_node_destroy(node);
    ctl_destroy(a.ctl);
    ctl_est_destroy(ce);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
