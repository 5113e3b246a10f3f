/* The hil-gyro process (plant/gyro_app.h). */
#include "plant/gyro_app.h"

#include <math.h>

#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"

hil_reject_t gyro_app_on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    gyro_app_t *a = user;
    hil_vec3_t w = hil_v3_load(m->omega0_B);
    hil_quat_t q = hil_quat_load(m->q_IB);
    hil_reject_t r = gyro_check_truth(w, q);
    if (r != HIL_ACCEPT)
        return r;
    int64_t now = hil_proc_now(a->proc);
    if (hil_is_stale(now, m->utime, a->cfg.truth_timeout))
        return HIL_REJECT_STALE;
    a->have_truth = 1;
    a->truth_recv = now;
    a->truth_utime = m->utime;
    a->omega_B = w;
    a->q_IB = q;
    return HIL_ACCEPT;
}

static int read_config(hil_config_t *c, void *out, GError **err) { return gyro_config_load(c, out, err); }

int gyro_app_configure(hil_proc_t *p, void *app, GError **err)
{
    gyro_app_t *a = app;
    a->proc = p;
    if (hil_proc_read_config(a->cfg_path ? a->cfg_path : "config/gyro.ini", read_config, &a->cfg, err) != 0)
        return HIL_EXIT_USAGE;
    a->gyro = gyro_create(&a->cfg, (uint64_t)hil_proc_cli(p)->seed);
    if (!a->gyro) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "the config does not make a gyro");
        return HIL_EXIT_USAGE;
    }
    a->period_us = (int64_t)llround(1e6 / a->cfg.rate_hz);
    hil_proc_publishes(p, "GYRO", a->cfg.rate_hz);
    a->last_sampled = INT64_MIN;
    return 0;
}

int64_t gyro_app_step(hil_proc_t *p, void *app, int64_t now)
{
    gyro_app_t *a = app;
    hil_node_t *node = hil_proc_node(p);
    int fresh = a->have_truth && (double)(now - a->truth_recv) * 1e-6 <= a->cfg.truth_timeout;
    if (fresh && a->truth_utime > a->last_sampled) {
        /* The sample covers the time since the previous one. */
        double dt = a->last_sampled == INT64_MIN ? (double)a->period_us * 1e-6
                                                 : (double)(a->truth_utime - a->last_sampled) * 1e-6;
        hil_vec3_t w;
        hil_quat_t q;
        gyro_sample(a->gyro, dt, a->omega_B, a->q_IB, &w, &q);
        hil_gyro_t m = {.utime = a->truth_utime, .seq = a->seq++, .valid = 1};
        hil_v3_store(w, m.omega_B);
        hil_quat_store(q, m.q_IB);
        HIL_PROC_PUBLISH(p, "GYRO", hil_gyro_t, &m);
        a->last_sampled = a->truth_utime;
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    } else if (!fresh) {
        hil_gyro_t m = {.utime = now, .seq = a->seq++, .valid = 0, .q_IB = {1, 0, 0, 0}};
        HIL_PROC_PUBLISH(p, "GYRO", hil_gyro_t, &m);
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH: GYRO invalid");
    }
    return now + a->period_us;
}

void gyro_app_destroy(void *app)
{
    gyro_app_t *a = app;
    gyro_destroy(a->gyro);
    a->gyro = NULL;
}
