/* Cost of the controller: one instruction cycle of the core (inputs set,
 * Eq. 28-37 and the modes; ctl_cycle), the same with the estimator's three
 * methods fed the cycle's camera frame (ctl_est_step + ctl_cycle), and the
 * pre-run scenario check (the model-only approach). Inputs are those of a
 * model-only approach of config/scenario/paper.ini. Prints "name value"
 * lines (docs/CONTROLLER.md). Run from the repository root (make bench). */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "controller/controller.h"

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int load(hil_robot_t *robot, ctl_config_t *c, ctl_frames_t *fr, ctl_scenario_t *scn, est_config_t *ecfg,
                est_method_t *in_use, double *gap)
{
    GError *err = NULL;
    hil_config_t *cc = NULL, *ec = NULL;
    int rc = -1;
    if (hil_robot_load("config/robot/table1.ini", robot, &err) != 0 ||
        !(cc = hil_config_load("config/controller.ini", &err)) || ctl_config_load(cc, robot, c, &err) != 0 ||
        ctl_frames_load("config/frames.ini", fr, &err) != 0 ||
        ctl_scenario_load("config/scenario/paper.ini", scn, &err) != 0 ||
        !(ec = hil_config_load("config/estimator.ini", &err)) || est_config_method_in_use(ec, in_use, &err) != 0 ||
        est_asm_config_load(ec, gap, &err) != 0)
        goto out;
    for (int m = 0; m < EST_NMETHODS; m++)
        if (est_config_load(ec, (est_method_t)m, &ecfg[m], &err) != 0)
            goto out;
    rc = 0;
out:
    if (rc != 0)
        fprintf(stderr, "bench_controller: %s\n", err ? err->message : "?");
    g_clear_error(&err);
    if (cc)
        hil_config_destroy(cc);
    if (ec)
        hil_config_destroy(ec);
    return rc;
}

/* A model-only approach of n cycles; the time spent in the controller's
 * cycle (and the estimator's step when ce) only. */
static double run(const hil_robot_t *robot, const ctl_config_t *c, const ctl_frames_t *fr, const ctl_scenario_t *scn,
                  ctl_est_t *ce, int n, int *captured)
{
    ctl_t *ctl = ctl_create(robot, c, fr, scn->m0_nom, scn->b0_nom_B, scn->v_t_I);
    ctl_sim_t sim;
    ctl_sim_init(&sim, robot, scn);
    double td[HIL_NJ] = {0}, spent = 0.0;
    *captured = 0;
    for (int k = 0; k < n; k++) {
        int64_t t = (int64_t)k * 250000;
        hil_xform_t T_IE;
        ctl_sim_ee(&sim, &T_IE);
        hil_vec3_t w0, p;
        hil_quat_t q;
        ctl_sim_base_rate(&sim, td, &w0);
        ctl_camera_ideal(fr, T_IE, sim.T_IG, &p, &q);
        double t0 = wall_s();
        ctl_set_joints(ctl, t, t, sim.theta, td);
        ctl_set_gyro(ctl, t, t, 1, hil_m3_tmul_v(hil_quat_to_mat3(sim.q_IB), w0), sim.q_IB);
        ctl_set_camera(ctl, t, t, 1, p, q);
        est_estimate_t e[EST_NMETHODS];
        if (ce) {
            ctl_est_joints(ce, t, sim.theta, td);
            ctl_est_gyro(ce, t, sim.q_IB, hil_m3_tmul_v(hil_quat_to_mat3(sim.q_IB), w0));
            ctl_est_camera(ce, t, p, q);
            while (ctl_est_next(ce, ctl, e))
                ;
        }
        ctl_output_t o;
        ctl_cycle(ctl, t, &o);
        spent += wall_s() - t0;
        *captured |= o.mode == CTL_MODE_CAPTURED;
        memcpy(td, o.theta_dot_d, sizeof td);
        ctl_sim_step(&sim, td, 0.25);
    }
    ctl_destroy(ctl);
    return spent;
}

int main(void)
{
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    est_config_t ecfg[EST_NMETHODS];
    est_method_t in_use;
    double gap;
    if (load(&robot, &c, &fr, &scn, ecfg, &in_use, &gap) != 0)
        return 1;
    const int n = 240; /* 60 s of 250 ms cycles */
    int cap;
    double best = INFINITY;
    for (int rep = 0; rep < 5; rep++)
        best = fmin(best, run(&robot, &c, &fr, &scn, NULL, n, &cap));
    printf("controller_cycle_us %.2f\n", best / n * 1e6);
    printf("controller_captured %d\n", cap);
    double best_e = INFINITY;
    for (int rep = 0; rep < 3; rep++) {
        ctl_est_t *ce = ctl_est_create(ecfg, in_use, &robot, &fr, scn.m0_nom, scn.b0_nom_B, gap);
        if (!ce)
            return 1;
        best_e = fmin(best_e, run(&robot, &c, &fr, &scn, ce, n, &cap));
        ctl_est_destroy(ce);
    }
    printf("controller_cycle_with_estimator_us %.2f\n", best_e / n * 1e6);
    /* the cycle budget is the paper's 250 ms instruction cycle */
    printf("controller_cycle_budget_share %.2e\n", best_e / n / c.period);
    double t0 = wall_s();
    ctl_check_t r;
    ctl_check_scenario(&robot, &c, &fr, &scn, &r);
    printf("controller_check_scenario_ms %.1f\n", (wall_s() - t0) * 1e3);
    return r.ok ? 0 : 1;
}
