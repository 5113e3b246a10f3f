/* hil-clock: the lockstep clock master (docs/LOCKSTEP.md). Advances
 * simulated time on CLOCK, waits on CLOCK_ACK for every named participant
 * due at the step (hil_master_due()) before the next step, and jumps
 * straight to the earliest time anyone has work. This is its command line;
 * the master is tools/clock_app.h's, its logic the core common/hil_master.h.
 * Exit: 0 after --duration (or SIGINT/SIGTERM), 1 when a participant
 * missed --timeout (ABORT published) or LCM fails, 2 on a bad command line. */
#include <stdio.h>

#include "common/hil_cli.h"
#include "common/hil_proc.h"
#include "tools/clock_app.h"

int main(int argc, char **argv)
{
    clock_app_opts_t o = {.step_us = 1000, .duration_s = 10.0, .timeout_s = 5.0};
    GOptionEntry entries[] = {
        {"participants", 'p', 0, G_OPTION_ARG_STRING, &o.participants,
         "Comma-separated participant names (their node names); each acks the steps it is due at "
         "(docs/LOCKSTEP.md)",
         "A,B,C"},
        {"step-us", 's', 0, G_OPTION_ARG_INT64, &o.step_us,
         "Time quantum in us; all times are multiples (default 1000)", "US"},
        {"max-step-us", 0, 0, G_OPTION_ARG_INT64, &o.max_step_us,
         "Never advance more than this in one step (0: no limit); = --step-us: a tick every quantum, the "
         "dense schedule, same payloads as without (docs/LOCKSTEP.md, \"Schedule\")",
         "US"},
        {"duration", 'd', 0, G_OPTION_ARG_DOUBLE, &o.duration_s, "Simulated seconds to run, then STOP (default 10)",
         "S"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &o.timeout_s, "Wall seconds to wait for a step's acks (default 5)",
         "S"},
        {"quiet", 'q', 0, G_OPTION_ARG_NONE, &o.quiet, "No summary line", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autofree gchar *participants_owned = NULL;
    g_auto(hil_cli_t) cli = {
        .prog = "hil-clock",
        .parameter = "- lockstep clock master of the HIL testbed",
        .summary = "Publishes CLOCK ticks, waits for the CLOCK_ACK of every participant due at the step "
                   "(work at that time, the join, a recorder with outputs to take, or at least every 8 "
                   "steps), and advances simulated time to the earliest next_utime. Its HEARTBEAT (once "
                   "per wall second) is stamped with the simulated time of the current step. At the end it "
                   "prints one line: steps, simulated and wall time, real-time factor, steps/s, resends, "
                   "acks/step. Protocol: docs/LOCKSTEP.md.\n"
                   "Exit: 0 after --duration or on SIGINT/SIGTERM (STOP published); 1 when a "
                   "participant missed --timeout (ABORT published) or LCM fails; 2 on a bad "
                   "command line.",
        .entries = entries,
        .options = HIL_CLI_LCM_URL,
    };
    int parsed = hil_cli_parse(&cli, &argc, &argv);
    participants_owned = o.participants;
    if (parsed != 0)
        return HIL_EXIT_USAGE;
    if (!o.participants || !*o.participants || o.step_us <= 0 || o.max_step_us < 0 || !(o.duration_s >= 0) ||
        !(o.timeout_s > 0)) {
        fprintf(stderr, "hil-clock: need --participants, --step-us > 0, --duration >= 0, --timeout > 0 (see --help)\n");
        return HIL_EXIT_USAGE;
    }
    return clock_app_run(&o, cli.lcm_url);
}
