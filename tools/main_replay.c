/* hil-replay: replay a recorded lockstep run into live lockstep
 * participants, as their clock master (docs/OPERATIONS.md, "Replay").
 *
 *   hil-replay LOG --participants hil-controller [--channels REGEX] [--compare REGEX]
 *
 * This is its command line; the replay is tools/replay.h's.
 * Exit: 0 done (and identical); 1 a difference, a participant missed
 * --timeout, LCM failed; 2 bad command line, unreadable or damaged log,
 * not a lockstep log; 130 SIGINT/SIGTERM (STOP sent, no comparison). */
#include <stdio.h>

#include "common/hil_cli.h"
#include "common/hil_proc.h"
#include "tools/replay.h"

#define PROG "hil-replay"

typedef struct opts {
    gchar *participants, *channels, *compare;
    gdouble timeout_s;
} opts_t;

int main(int argc, char **argv)
{
    opts_t o = {.timeout_s = 10.0};
    GOptionEntry entries[] = {
        {"participants", 'p', 0, G_OPTION_ARG_STRING, &o.participants,
         "Comma-separated names of the live participants to feed (their node names, e.g. hil-controller); each "
         "must ack the ticks it is due at, as under hil-clock",
         "A,B"},
        {"channels", 'e', 0, G_OPTION_ARG_STRING, &o.channels,
         "Channels to play besides CLOCK, a regex (default JOINT_STATE|GYRO|CAMERA_POSE)", "REGEX"},
        {"compare", 'c', 0, G_OPTION_ARG_STRING, &o.compare,
         "Check the participants' outputs on these channels against the log's, payload for payload (exit 1 on a "
         "difference), e.g. 'JOINT_CMD|CONTROLLER_STATUS|MASS_ESTIMATE'",
         "REGEX"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &o.timeout_s,
         "Wall seconds to wait for a tick's acks and outputs (the first: for the participants to start; default 10)",
         "S"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autofree gchar *participants_owned = NULL, *channels_owned = NULL, *compare_owned = NULL;
    g_auto(hil_cli_t) cli = {
        .prog = PROG,
        .parameter = "LOG - replay a recorded lockstep run into live lockstep participants",
        .summary = "Plays the CLOCK ticks of a lockstep LOG (hil-record --clock=lockstep) and its messages on the\n"
                   "played channels, in log order, to live participants started with --clock=lockstep (not their\n"
                   "master: hil-replay is), waiting before each next tick for the acks of those due at the tick\n"
                   "(the rule hil-clock uses, docs/LOCKSTEP.md) and for what they published. A participant's work at\n"
                   "step k depends only on the messages of steps < k, which the log holds after tick k, so it does\n"
                   "what it did in the recorded run, at its own pace. --compare checks its outputs bit for bit.\n"
                   "A played channel must not be published by a participant, and a participant must get every\n"
                   "channel it subscribes (its fence waits 5 s for a missing one, then it exits 1).\n"
                   "Exit: 0 replayed (and identical); 1 a difference, a participant missed --timeout (ABORT sent),\n"
                   "LCM failed; 2 bad command line, unreadable or damaged log, not a lockstep log; 130 SIGINT/SIGTERM\n"
                   "(STOP sent: the participants end in order; no comparison).",
        .entries = entries,
        .options = HIL_CLI_LCM_URL,
        .max_positional = 1,
    };
    int parsed = hil_cli_parse(&cli, &argc, &argv);
    participants_owned = o.participants;
    channels_owned = o.channels;
    compare_owned = o.compare;
    if (parsed != 0)
        return HIL_EXIT_USAGE;
    if (argc != 2 || !o.participants || !*o.participants || !(o.timeout_s > 0)) {
        fprintf(stderr, PROG ": need LOG, --participants and --timeout > 0 (see --help)\n");
        return HIL_EXIT_USAGE;
    }
    const replay_opts_t ro = {.log_path = argv[1],
                              .participants = o.participants,
                              .channels = o.channels,
                              .compare = o.compare,
                              .timeout_s = o.timeout_s,
                              .lcm_url = cli.lcm_url};
    return replay_run(&ro);
}
