/* hil-fakecam: A TEST STAND-IN for hil-camera (tools/fakecam.h). PLANT_TRUTH
 * in; CAMERA_POSE (M in C from truth, with the paper's noise) out at
 * --rate, stamped with the truth's time as mid-exposure. Exit: 0 on
 * SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1
 * when LCM fails or on a clock ABORT. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_math.h"
#include "common/hil_node.h"
#include "common/hil_rand.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "tools/fakecam.h"

typedef struct app {
    int have;
    int64_t utime;
    hil_vec3_t p_IE, p_IT;
    hil_quat_t q_IE, q_IT;
} app_t;

static hil_reject_t on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    app_t *a = user;
    if (!hil_finite_n(m->pe_I, 3) || !hil_finite_n(m->q_IE, 4) || !hil_finite_n(m->rt_I, 3) ||
        !hil_finite_n(m->q_IT, 4))
        return HIL_REJECT_NONFINITE;
    a->have = 1;
    a->utime = m->utime;
    a->p_IE = hil_v3_load(m->pe_I);
    a->q_IE = hil_quat_normalize(hil_quat_load(m->q_IE));
    a->p_IT = hil_v3_load(m->rt_I);
    a->q_IT = hil_quat_normalize(hil_quat_load(m->q_IT));
    return HIL_ACCEPT;
}

int main(int argc, char **argv)
{
    g_autofree gchar *frames = NULL, *scenario = NULL;
    double rate = 4.0, phase = 0.15, sigma_p = 0.001, sigma_deg = 1.0, fov_deg = 40.0, range = 3.0, max_age = 0.1;
    GOptionEntry entries[] = {
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames, "Mounting transforms (default config/frames.ini)", "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &scenario,
         "Scenario whose [target] p_TG, q_TG place G (default config/scenario/paper.ini)", "FILE"},
        {"rate", 0, 0, G_OPTION_ARG_DOUBLE, &rate, "Measurements per second (default 4, the paper's)", "HZ"},
        {"phase", 0, 0, G_OPTION_ARG_DOUBLE, &phase, "Time of the first measurement, s (default 0.15)", "S"},
        {"sigma-p", 0, 0, G_OPTION_ARG_DOUBLE, &sigma_p, "Position noise per axis of p_CM, m (default 0.001)", "M"},
        {"sigma-deg", 0, 0, G_OPTION_ARG_DOUBLE, &sigma_deg, "Attitude noise per axis, deg (default 1)", "DEG"},
        {"fov-deg", 0, 0, G_OPTION_ARG_DOUBLE, &fov_deg,
         "Half-angle of the view cone; M outside it is not detected (default 40)", "DEG"},
        {"range", 0, 0, G_OPTION_ARG_DOUBLE, &range, "Farthest detection, m (default 3)", "M"},
        {"max-age", 0, 0, G_OPTION_ARG_DOUBLE, &max_age, "Oldest usable truth, s (default 0.1)", "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-fakecam",
        .parameter = "- TEST STAND-IN camera: CAMERA_POSE from PLANT_TRUTH with noise",
        .summary = "Not the rig's camera: it reads truth. M in C from the end-effector and target truth through "
                   "config/frames.ini and the scenario's capture frame, plus white noise, published on CAMERA_POSE "
                   "(status NO_DETECTION when M is behind the camera, outside the view cone or out of range, or "
                   "when truth is stale).\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1 when "
                   "LCM fails or on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE | HIL_CLI_SEED,
        .seed_help = "Seed of the measurement noise (default 1)",
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *prog = cli.name;
    if (!(rate > 0.0 && rate <= 1000.0) || !(phase >= 0.0) || !(sigma_p >= 0.0) || !(sigma_deg >= 0.0) ||
        !(fov_deg > 0.0 && fov_deg < 90.0) || !(range > 0.0) || !(max_age > 0.0)) {
        fprintf(stderr, "%s: --rate, --phase, --sigma-*, --fov-deg, --range, --max-age out of range\n", prog);
        return 2;
    }
    g_autoptr(GError) err = NULL;
    fakecam_geom_t g;
    if (fakecam_geom_load(frames ? frames : "config/frames.ini", scenario ? scenario : "config/scenario/paper.ini",
                          &g, &err) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return 2;
    }
    hil_rand_t rng;
    hil_rand_seed(&rng, (uint64_t)cli.seed, hil_rand_hash("hil-fakecam"));
    hil_node_t *node = hil_node_create(prog, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return hil_node_error_exit(err);
    }
    app_t a = {0};
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk || hil_node_subscribe(node, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), on_truth, &a) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err ? err->message : "cannot subscribe");
        if (clk)
            hil_clock_destroy(clk);
        hil_node_destroy(node);
        return 1;
    }
    const int64_t period = (int64_t)llround(1e6 / rate);
    const double sigma_phi = sigma_deg * M_PI / 180.0, cos_fov = cos(fov_deg * M_PI / 180.0);
    int64_t seq = 0, next = hil_clock_now(clk) + (int64_t)llround(phase * 1e6);
    int rc;
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        hil_camera_pose_t m = {.utime = now, .seq = seq, .frame_seq = seq};
        m.status = HIL_CAMERA_POSE_T_STATUS_NO_DETECTION;
        m.q_CM[0] = 1.0;
        if (a.have && (double)(now - a.utime) * 1e-6 <= max_age) {
            hil_vec3_t p;
            hil_quat_t q;
            int front = fakecam_pose(&g, a.p_IE, a.q_IE, a.p_IT, a.q_IT, &p, &q);
            double d = hil_v3_norm(p);
            m.utime = a.utime;
            m.latency_s = (double)(now - a.utime) * 1e-6;
            if (front && d <= range && p.z >= cos_fov * d) {
                fakecam_noise(&rng, sigma_p, sigma_phi, &p, &q);
                m.status = HIL_CAMERA_POSE_T_STATUS_OK;
                hil_v3_store(p, m.p_CM);
                hil_quat_store(q, m.q_CM);
                m.ambiguity = 100.0;
            }
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
        } else {
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH");
        }
        if (HIL_PUBLISH(node, "CAMERA_POSE", hil_camera_pose_t, &m) != 0) {
            fprintf(stderr, "%s: publish failed\n", prog);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        seq++;
        hil_node_heartbeat(node, now, 1000000);
        next += period;
        if (next <= now)
            next = now + period;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", prog, (double)hil_clock_now(clk) * 1e-6);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(node, hil_clock_now(clk), 0);
    hil_clock_destroy(clk);
    hil_node_destroy(node);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
