/* hil-plant: the free-floating dynamics process (docs/PLANT.md). A thin
 * shell around plant/plant.h: reads the robot and scenario files,
 * subscribes JOINT_TORQUE, steps the core to each clock time and publishes
 * PLANT_TRUTH and HEARTBEAT.
 *
 * Torques are a zero-order hold: a JOINT_TORQUE stamped t applies from
 * plant time t on (queued until the plant gets there; one stamped in the
 * past applies from the plant's present). In lockstep the plant wakes only
 * at its truth publications (its CLOCK_ACK's next_utime) and on the way
 * switches torques exactly at their stamps.
 *
 * Exit status: 0 on STOP or SIGINT/SIGTERM, 2 on a bad config or command
 * line, 1 when the clock aborts or LCM fails. */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "common/hil_robot.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/plant.h"

#define QUEUE_MAX 64 /* pending torque messages (the joints send one per 25 ms) */

typedef struct pending {
    int64_t utime;
    double tau[HIL_NJ];
} pending_t;

typedef struct app {
    plant_t *plant;
    double tau_abs_max;
    int started;
    int64_t t0; /* us, clock time of plant time 0 */
    pending_t q[QUEUE_MAX];
    int nq;
} app_t;

static void apply_pending(app_t *a, const pending_t *m)
{
    int64_t t = m->utime - a->t0;
    if (t > plant_time_us(a->plant))
        plant_advance_to(a->plant, t);
    plant_set_torques(a->plant, m->tau);
}

static hil_reject_t on_torque(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_torque_t *m = msg;
    app_t *a = user;
    if (!hil_all_finite(m->tau, HIL_NJ))
        return HIL_REJECT_NONFINITE;
    for (int i = 0; i < HIL_NJ; i++)
        if (fabs(m->tau[i]) > a->tau_abs_max)
            return HIL_REJECT_RANGE;
    if (m->utime < 0)
        return HIL_REJECT_RANGE;
    if (a->nq == QUEUE_MAX) { /* cannot happen at sane rates: the oldest takes effect now */
        if (a->started)
            apply_pending(a, &a->q[0]);
        else
            plant_set_torques(a->plant, a->q[0].tau);
        memmove(&a->q[0], &a->q[1], sizeof(a->q[0]) * (QUEUE_MAX - 1));
        a->nq--;
    }
    /* keep the queue ordered by stamp (a new seq with an older stamp goes before later ones) */
    int at = a->nq;
    while (at > 0 && a->q[at - 1].utime > m->utime)
        at--;
    memmove(&a->q[at + 1], &a->q[at], sizeof(a->q[0]) * (size_t)(a->nq - at));
    a->q[at].utime = m->utime;
    memcpy(a->q[at].tau, m->tau, sizeof(a->q[at].tau));
    a->nq++;
    return HIL_ACCEPT;
}

/* Advance the plant to clock time now, switching torques at their stamps. */
static void advance(app_t *a, int64_t now)
{
    int k = 0;
    while (k < a->nq && a->q[k].utime <= now)
        apply_pending(a, &a->q[k++]);
    if (k > 0) {
        memmove(&a->q[0], &a->q[k], sizeof(a->q[0]) * (size_t)(a->nq - k));
        a->nq -= k;
    }
    plant_advance_to(a->plant, now - a->t0);
}

static void v3(hil_vec3_t v, double out[3])
{
    hil_v3_store(v, out);
}
static void q4(hil_quat_t q, double out[4])
{
    hil_quat_store(q, out);
}

static void fill_truth(const plant_state_t *s, int64_t utime, int64_t seq, hil_plant_truth_t *m)
{
    memset(m, 0, sizeof(*m));
    m->utime = utime;
    m->seq = seq;
    v3(s->r0_I, m->r0_I);
    q4(s->q_IB, m->q_IB);
    v3(s->v0_I, m->v0_I);
    v3(s->omega0_I, m->omega0_I);
    v3(s->omega0_B, m->omega0_B);
    memcpy(m->theta, s->theta, sizeof(m->theta));
    memcpy(m->theta_dot, s->theta_dot, sizeof(m->theta_dot));
    memcpy(m->tau, s->tau, sizeof(m->tau));
    v3(s->pe_I, m->pe_I);
    q4(s->q_IE, m->q_IE);
    v3(s->ve_I, m->ve_I);
    v3(s->omegae_I, m->omegae_I);
    v3(s->rt_I, m->rt_I);
    q4(s->q_IT, m->q_IT);
    v3(s->vt_I, m->vt_I);
    v3(s->omegat_I, m->omegat_I);
    v3(s->com_I, m->com_I);
    v3(s->p_lin_I, m->p_lin_I);
    v3(s->h_ang_I, m->h_ang_I);
    m->kinetic_energy = s->kinetic_energy;
}

int main(int argc, char **argv)
{
    g_autofree gchar *robot_path = NULL;
    g_autofree gchar *scn_path = NULL;
    GOptionEntry entries[] = {
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path, "Robot file (default config/robot/table1.ini)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scn_path, "Scenario file (default config/scenario/paper.ini)",
         "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-plant",
        .parameter = "- free-floating space-robot and target dynamics (ODE)",
        .summary = "Subscribes JOINT_TORQUE (zero-order hold from each message's utime), "
                   "publishes PLANT_TRUTH at [plant] truth_rate_hz and HEARTBEAT at 1 Hz. "
                   "Exit: 0 on STOP or SIGINT/SIGTERM, 2 on bad config, 1 on clock abort.",
        .entries = entries,
        .options = HIL_CLI_NODE,
        .clock_short = 'c', /* -s is --scenario */
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *node_name = cli.name;
    g_autoptr(GError) err = NULL;

    /* configuration: every error is one line and exit 2 */
    hil_robot_t robot;
    plant_scenario_t scn;
    if (hil_robot_load(robot_path ? robot_path : "config/robot/table1.ini", &robot, &err) != 0 ||
        plant_scenario_load(scn_path ? scn_path : "config/scenario/paper.ini", &scn, &err) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 2;
    }
    hil_robot_set_base(&robot, scn.m0_true, scn.b0_true_B);
    if (plant_global_init() != PLANT_OK) {
        fprintf(stderr, "%s: ODE initialisation failed\n", node_name);
        return 1;
    }
    app_t app;
    memset(&app, 0, sizeof(app));
    app.tau_abs_max = scn.tau_abs_max;
    app.plant = plant_create(&robot, &scn.init, scn.dt, &err);
    if (!app.plant) {
        fprintf(stderr, "%s: %s: %s\n", node_name, scn_path ? scn_path : "config/scenario/paper.ini", err->message);
        plant_global_close();
        return 2;
    }
    plant_set_safety(app.plant, &scn.safety); /* checked by plant_scenario_load */
    const int64_t period_us = (int64_t)llround(1e6 / scn.truth_rate_hz);

    int status = 1;
    hil_node_t *node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        goto out_plant;
    }
    if (hil_node_subscribe(node, "JOINT_TORQUE", HIL_MSG(hil_joint_torque_t), on_torque, &app) != 0) {
        fprintf(stderr, "%s: cannot subscribe JOINT_TORQUE\n", node_name);
        goto out_node;
    }
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        goto out_node;
    }

    int64_t seq = 0, next_pub = 0;
    int64_t next = hil_clock_now(clk);
    int rc;
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        if (!app.started) {
            app.started = 1;
            app.t0 = now;
            next_pub = now;
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
        }
        advance(&app, now);
        if (plant_braking(app.plant))
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no JOINT_TORQUE: joint brakes hold the arm");
        else
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
        if (now >= next_pub) {
            plant_state_t s;
            hil_plant_truth_t m;
            plant_get_state(app.plant, &s);
            fill_truth(&s, app.t0 + s.t_us, seq++, &m);
            if (HIL_PUBLISH(node, "PLANT_TRUTH", hil_plant_truth_t, &m) != 0) {
                fprintf(stderr, "%s: publish failed\n", node_name);
                rc = HIL_CLOCK_ABORT;
                break;
            }
            /* on the grid t0 + k period; in real time skip what a late wake missed */
            while (next_pub <= now)
                next_pub += period_us;
        }
        hil_node_heartbeat(node, now, 1000000);
        next = next_pub;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", node_name, (double)hil_clock_now(clk) * 1e-6);
    else
        status = 0;
    hil_clock_destroy(clk);
out_node:
    hil_node_destroy(node);
out_plant:
    plant_destroy(app.plant);
    plant_global_close();
    return status;
}
