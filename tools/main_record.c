/* hil-record: record the bus into an LCM log (the lcm-logger file format,
 * so lcm-logplayer, lcm-logplayer-gui and hil-report read it); run by the
 * process skeleton (common/hil_proc.h) around tools/record_app.h.
 *
 * Why not lcm-logger: a lockstep run goes as fast as its participants, and
 * a recorder that is not one of them falls behind and LCM drops what it
 * cannot queue (seen: 1-3 % of PLANT_TRUTH lost at 30x real time). As a
 * lockstep participant, hil-record works on each step only after the
 * step's fence has delivered every output of the step before, so the run
 * waits for it and the log is complete. In lockstep, event time stamps are
 * simulated time, so lcm-logplayer replays a lockstep run at the pace it
 * would have had in real time. In real time it is a plain recorder.
 */
#include "common/hil_proc.h"
#include "tools/record_app.h"

int main(int argc, char **argv)
{
    record_app_t r = {0};
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &r.out, "Log file to write (required; an existing file is replaced)",
         "FILE"},
        {"channels", 'e', 0, G_OPTION_ARG_STRING, &r.regex, "Channels to record, a POSIX regex (default .*)", "REGEX"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-record",
                .parameter = "- record the bus into an LCM log",
                .summary = "Writes every message on the channels into FILE, in lcm-logger's format. In\n"
                           "lockstep it is a participant: the run waits for it, nothing is lost, and\n"
                           "event times are simulated time.\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 1 on an LCM or write\n"
                           "failure or a clock ABORT; 2 on a bad command line.",
                .entries = entries,
                .options = HIL_CLI_NODE,
            },
        .configure = record_app_configure,
        .connect = record_app_connect, /* no step: it follows the clock and records */
        .finish = record_app_finish,
        .destroy = record_app_destroy,
    };
    return hil_proc_main(&def, &r, argc, argv);
}
