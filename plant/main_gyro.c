/* hil-gyro: the carrier's gyro and attitude solution (plant/gyro.h).
 * PLANT_TRUTH in, GYRO out at the configured rate, one sample per new truth
 * and stamped with that truth's sample time. Exit: 0 on SIGINT/SIGTERM or
 * the clock's STOP; 2 on a bad command line or config; 1 when LCM fails
 * or on a clock ABORT. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_config.h"
#include "common/hil_node.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/gyro.h"

typedef struct app {
    hil_clock_t *clk;
    gyro_config_t cfg;
    int have_truth;
    int64_t truth_recv;  /* us, receipt time (clock now) */
    int64_t truth_utime; /* us, its sample time */
    hil_vec3_t omega_B;
    hil_quat_t q_IB;
} app_t;

static hil_reject_t on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    app_t *a = user;
    hil_vec3_t w = hil_v3_load(m->omega0_B);
    hil_quat_t q = hil_quat_load(m->q_IB);
    int c = gyro_check_truth(w, q);
    if (c == -1)
        return HIL_REJECT_NONFINITE;
    if (c != 0)
        return HIL_REJECT_RANGE;
    int64_t now = hil_clock_now(a->clk);
    if (fabs((double)(now - m->utime) * 1e-6) > a->cfg.truth_timeout)
        return HIL_REJECT_STALE;
    a->have_truth = 1;
    a->truth_recv = now;
    a->truth_utime = m->utime;
    a->omega_B = w;
    a->q_IB = q;
    return HIL_ACCEPT;
}

static int load(const char *path, gyro_config_t *cfg, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = gyro_config_load(c, cfg, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

int main(int argc, char **argv)
{
    g_autofree gchar *cfg_path = NULL;
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &cfg_path, "Gyro config (default config/gyro.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-gyro",
        .parameter = "- gyro emulator of the carrier satellite",
        .summary = "PLANT_TRUTH in; GYRO (rate with ARW, bias, bias random walk, scale "
                   "factor, quantisation; attitude solution with noise) out "
                   "(docs/JOINTS_GYRO.md).\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or "
                   "config; 1 when LCM fails or on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE | HIL_CLI_SEED,
        .seed_help = "Seed of the gyro and attitude noise (default 1)",
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *node_name = cli.name;
    g_autoptr(GError) err = NULL;
    app_t a = {0};
    if (load(cfg_path ? cfg_path : "config/gyro.ini", &a.cfg, &err) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 2;
    }
    gyro_t *gyro = gyro_create(&a.cfg, (uint64_t)cli.seed);
    if (!gyro) {
        fprintf(stderr, "%s: the config does not make a gyro\n", node_name);
        return 2;
    }
    hil_node_t *node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        gyro_destroy(gyro);
        return 1;
    }
    a.clk = hil_clock_create(node, cli.clock, &err);
    if (!a.clk || hil_node_subscribe(node, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), on_truth, &a) != 0) {
        fprintf(stderr, "%s: %s\n", node_name, err ? err->message : "cannot subscribe");
        if (a.clk)
            hil_clock_destroy(a.clk);
        hil_node_destroy(node);
        gyro_destroy(gyro);
        return 1;
    }

    const int64_t period_us = (int64_t)llround(1e6 / a.cfg.rate_hz);
    int64_t seq = 0, last_sampled = INT64_MIN;
    int rc;
    int64_t next = hil_clock_now(a.clk);
    while ((rc = hil_clock_wait(a.clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(a.clk);
        int fresh = a.have_truth && (double)(now - a.truth_recv) * 1e-6 <= a.cfg.truth_timeout;
        int pub = 0;
        if (fresh && a.truth_utime > last_sampled) {
            /* The sample covers the time since the previous one. */
            double dt =
                last_sampled == INT64_MIN ? (double)period_us * 1e-6 : (double)(a.truth_utime - last_sampled) * 1e-6;
            hil_vec3_t w;
            hil_quat_t q;
            gyro_sample(gyro, dt, a.omega_B, a.q_IB, &w, &q);
            hil_gyro_t m = {.utime = a.truth_utime, .seq = seq++, .valid = 1};
            hil_v3_store(w, m.omega_B);
            hil_quat_store(q, m.q_IB);
            pub = HIL_PUBLISH(node, "GYRO", hil_gyro_t, &m);
            last_sampled = a.truth_utime;
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
        } else if (!fresh) {
            hil_gyro_t m = {.utime = now, .seq = seq++, .valid = 0, .q_IB = {1, 0, 0, 0}};
            pub = HIL_PUBLISH(node, "GYRO", hil_gyro_t, &m);
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH: GYRO invalid");
        }
        if (pub != 0) {
            fprintf(stderr, "%s: publish failed\n", node_name);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        hil_node_heartbeat(node, now, 1000000);
        next = now + period_us;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", node_name, (double)hil_clock_now(a.clk) * 1e-6);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(node, hil_clock_now(a.clk), 0);
    hil_clock_destroy(a.clk);
    hil_node_destroy(node);
    gyro_destroy(gyro);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
