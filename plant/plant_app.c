/* The hil-plant process (plant/plant_app.h). */
#include "plant/plant_app.h"

#include <math.h>
#include <string.h>

#include "common/hil_robot.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"

#define QUEUE_MAX PLANT_APP_QUEUE_MAX
typedef plant_app_t app_t;
typedef plant_app_pending_t pending_t;

static void apply_pending(app_t *a, const pending_t *m)
{
    int64_t t = m->utime - a->t0;
    if (t > plant_time_us(a->plant))
        plant_advance_to(a->plant, t);
    plant_set_torques(a->plant, m->tau);
}

hil_reject_t plant_app_on_torque(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_torque_t *m = msg;
    app_t *a = user;
    hil_reject_t r = plant_check_torque(m->tau, m->utime, a->tau_abs_max);
    if (r != HIL_ACCEPT)
        return r;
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

static void v3(hil_vec3_t v, double out[3]) { hil_v3_store(v, out); }
static void q4(hil_quat_t q, double out[4]) { hil_quat_store(q, out); }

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

/* Configuration: every error is one line and exit 2. */
int plant_app_configure(hil_proc_t *p, void *app, GError **err)
{
    (void)p;
    app_t *a = app;
    const char *scn_path = a->scn_path ? a->scn_path : "config/scenario/paper.ini";
    hil_robot_t robot;
    plant_scenario_t scn;
    if (hil_robot_load(a->robot_path ? a->robot_path : "config/robot/table1.ini", &robot, err) != 0 ||
        plant_scenario_load(scn_path, &scn, err) != 0)
        return HIL_EXIT_USAGE;
    plant_scenario_set_carrier(&scn, &robot);
    if (plant_global_init() != PLANT_OK) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "ODE initialisation failed");
        return HIL_EXIT_FAILURE;
    }
    a->ode_up = 1;
    a->tau_abs_max = scn.tau_abs_max;
    GError *perr = NULL;
    a->plant = plant_create(&robot, &scn.init, scn.dt, &perr);
    if (!a->plant) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: %s", scn_path, perr->message);
        g_error_free(perr);
        return HIL_EXIT_USAGE;
    }
    plant_set_safety(a->plant, &scn.safety);           /* checked by plant_scenario_load */
    plant_set_mass_change(a->plant, &scn.mass_change); /* and this */
    a->period_us = (int64_t)llround(1e6 / scn.truth_rate_hz);
    hil_proc_publishes(p, "PLANT_TRUTH", scn.truth_rate_hz); /* the set's receivers hold it to this */
    return 0;
}

int64_t plant_app_step(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    if (!a->started) {
        a->started = 1;
        a->t0 = now;
        a->next_pub = now;
        hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    }
    advance(a, now);
    if (plant_braking(a->plant))
        hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_SAFE, "no JOINT_TORQUE: joint brakes hold the arm");
    else
        hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    if (now >= a->next_pub) {
        plant_state_t s;
        hil_plant_truth_t m;
        plant_get_state(a->plant, &s);
        fill_truth(&s, a->t0 + s.t_us, a->seq++, &m);
        HIL_PROC_PUBLISH(p, "PLANT_TRUTH", hil_plant_truth_t, &m);
        /* on the grid t0 + k period; in real time skip what a late wake missed */
        while (a->next_pub <= now)
            a->next_pub += a->period_us;
    }
    return a->next_pub;
}

void plant_app_destroy(void *app)
{
    app_t *a = app;
    plant_destroy(a->plant);
    a->plant = NULL;
    if (a->ode_up)
        plant_global_close();
    a->ode_up = 0;
}
