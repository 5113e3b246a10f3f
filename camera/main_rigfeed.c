/* hil-rigfeed: a scripted RIG_STATE for running and testing hil-camera
 * without the rig (issue 12): the camera fixed at the lab origin (q_LC
 * identity), the bundle approaching along z_L from --from to --to metres
 * over --approach seconds with a slow sway (2 cm, 10 deg), then holding;
 * between --lost-from and --lost-to it is moved 1 m sideways (out of
 * view). Real time or lockstep, like every process.
 * Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line;
 * 1 when LCM fails or on a clock ABORT. */
#include <math.h>
#include <stdio.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_math.h"
#include "common/hil_node.h"
#include "hil/hil_rig_state_t.h"

int main(int argc, char **argv)
{
    double rate = 250, from = 0.8, to = 0.3, approach = 10, lost_from = -1, lost_to = -1, batch = 0;
    GOptionEntry entries[] = {
        {"rate", 'r', 0, G_OPTION_ARG_DOUBLE, &rate, "RIG_STATE rate, Hz (default 250)", "HZ"},
        {"from", 0, 0, G_OPTION_ARG_DOUBLE, &from, "Start distance camera to bundle, m (default 0.8)", "M"},
        {"to", 0, 0, G_OPTION_ARG_DOUBLE, &to, "End distance, m (default 0.3)", "M"},
        {"approach", 0, 0, G_OPTION_ARG_DOUBLE, &approach, "Approach time, s (default 10)", "S"},
        {"lost-from", 0, 0, G_OPTION_ARG_DOUBLE, &lost_from, "Bundle out of view from this time, s (default never)",
         "S"},
        {"lost-to", 0, 0, G_OPTION_ARG_DOUBLE, &lost_to, "... until this time, s", "S"},
        {"batch", 0, 0, G_OPTION_ARG_DOUBLE, &batch,
         "Wake every this many seconds (on its grid) and publish the cycles since the last wake at once, each "
         "stamped with its cycle time (default 0: every cycle at its time)",
         "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-rigfeed",
        .parameter = "- scripted RIG_STATE for hil-camera",
        .summary = "Publishes RIG_STATE (camera at the lab origin, the tag bundle approaching it) at --rate, "
                   "cycle by cycle or (--batch) in batches.\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line; 1 when LCM fails or "
                   "on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    if (!(rate > 0 && rate <= 10000 && from > 0.05 && to > 0.05 && approach > 0 && batch >= 0 && batch <= 1)) {
        fprintf(stderr, "%s: expected --rate in (0, 10000], --from, --to > 0.05 m, --approach > 0, --batch in [0, 1] s\n",
                cli.name);
        return 2;
    }
    g_autoptr(GError) err = NULL;
    hil_node_t *node = hil_node_create(cli.name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", cli.name, err->message);
        return hil_node_error_exit(err);
    }
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk) {
        fprintf(stderr, "%s: %s\n", cli.name, err->message);
        hil_node_destroy(node);
        return 1;
    }
    const int64_t period = (int64_t)llround(1e6 / rate), batch_us = (int64_t)llround(batch * 1e6);
    int64_t seq = 0, t0 = -1, cycle = 0; /* cycle: stamp of the next cycle to publish */
    int rc;
    int64_t next = hil_clock_now(clk);
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        if (t0 < 0)
            t0 = cycle = now;
        for (; cycle <= now && rc == HIL_CLOCK_OK; cycle += period) {
            double t = (double)(cycle - t0) * 1e-6, s = fmin(1.0, t / approach);
            double d = from + (to - from) * s;
            hil_rig_state_t m = {.utime = cycle, .seq = seq++, .q_LC = {1, 0, 0, 0},
                                 .state = HIL_RIG_STATE_T_STATE_TRACKING};
            m.p_LM[0] = 0.02 * sin(0.7 * t) + (t >= lost_from && t < lost_to ? 1.0 : 0.0);
            m.p_LM[1] = 0.01 * cos(0.5 * t);
            m.p_LM[2] = d;
            hil_quat_store(hil_quat_exp(hil_v3(0.17 * sin(0.3 * t), 0.17 * sin(0.4 * t), 0.05 * sin(0.2 * t))),
                           m.q_LM);
            if (HIL_PUBLISH(node, "RIG_STATE", hil_rig_state_t, &m) != 0)
                rc = HIL_CLOCK_ABORT;
        }
        if (rc != HIL_CLOCK_OK)
            break;
        hil_node_heartbeat(node, now, 1000000);
        /* the next cycle's time, or the first wake of the batch grid at or after it */
        next = batch_us > 0 ? (cycle - t0 + batch_us - 1) / batch_us * batch_us + t0 : cycle;
    }
    hil_clock_destroy(clk);
    hil_node_destroy(node);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
