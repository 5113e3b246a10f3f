/* hil-flood: a TEST TOOL, floods CAMERA_POSE with valid-looking poses
 * (tools/flood.h). Exit: 0 done; 1 LCM failure; 2 bad command line; 3 no
 * genuine pose heard within --wait. */
#include <stdio.h>

#include "common/hil_cli.h"
#include "tools/flood.h"

int main(int argc, char **argv)
{
    flood_opts_t o = {.rate = 4000.0, .count = 100000, .duration = 10.0, .start_after = 0.0, .wait = 30.0};
    GOptionEntry entries[] = {
        {"rate", 0, 0, G_OPTION_ARG_DOUBLE, &o.rate, "Messages per second (default 4000: 1000 x the camera's 4 Hz)",
         "HZ"},
        {"count", 0, 0, G_OPTION_ARG_INT64, &o.count, "At most this many messages (default 100000)", "N"},
        {"duration", 0, 0, G_OPTION_ARG_DOUBLE, &o.duration, "At most this long, s (default 10)", "S"},
        {"start-after", 0, 0, G_OPTION_ARG_DOUBLE, &o.start_after,
         "Start this long after the first genuine pose, s (default 0)", "S"},
        {"wait", 0, 0, G_OPTION_ARG_DOUBLE, &o.wait,
         "Give up (exit 3) without a genuine pose within this, s (default 30)", "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-flood",
        .parameter = "- TEST TOOL: flood CAMERA_POSE with valid-looking poses",
        .summary = "Listens to CAMERA_POSE and republishes the latest genuine pose (status OK), its stamp moved on "
                   "to the present, in the camera's run, under a sender of its own and a sequence of its own from 0, "
                   "at --rate for at most --count messages and "
                   "--duration s. For fault tests on loopback (ttl=0) only.\n"
                   "Exit: 0 done (one line: sent, genuine heard, seconds); 1 LCM failure; 2 bad command line; 3 no "
                   "genuine pose within --wait.",
        .entries = entries,
        .options = HIL_CLI_LCM_URL,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    if (!(o.rate > 0.0) || o.count < 0 || !(o.duration >= 0.0) || !(o.start_after >= 0.0) || !(o.wait > 0.0)) {
        fprintf(stderr, "hil-flood: --rate and --wait must be > 0, --count, --duration, --start-after >= 0\n");
        return 2;
    }
    o.lcm_url = cli.lcm_url;
    if (!flood_url_is_local(o.lcm_url)) {
        fprintf(stderr, "hil-flood: %s: a flood stays on this host: only a udpm URL with ttl=0 (or none) is taken\n",
                o.lcm_url);
        return 2;
    }
    flood_result_t r;
    int rc = flood_run(&o, &r);
    if (rc == 1)
        fprintf(stderr, "hil-flood: cannot create LCM\n");
    else if (rc == 3)
        fprintf(stderr, "hil-flood: no genuine CAMERA_POSE within %.1f s\n", o.wait);
    else
        printf("hil-flood: sent %lld CAMERA_POSE in %.2f s; %lld genuine heard\n", (long long)r.sent, r.seconds,
               (long long)r.genuine);
    return rc;
}
