/* hil-record: record the bus into an LCM log (the lcm-logger file format,
 * so lcm-logplayer, lcm-logplayer-gui and hil-report read it).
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
#include <errno.h>
#include <glib.h>
#include <lcm/eventlog.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"

typedef struct recorder {
    lcm_eventlog_t *log;
    hil_clock_t *clk;
    hil_clock_mode_t mode;
    long events, bytes, write_errors;
} recorder_t;

static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    recorder_t *r = user;
    lcm_eventlog_event_t ev = {
        .timestamp = r->mode == HIL_CLOCK_LOCKSTEP ? hil_clock_now(r->clk) : rbuf->recv_utime,
        .channellen = (int32_t)strlen(channel),
        .datalen = (int32_t)rbuf->data_size,
        .channel = (char *)channel,
        .data = rbuf->data,
    };
    if (lcm_eventlog_write_event(r->log, &ev) != 0) {
        r->write_errors++;
        return;
    }
    r->events++;
    r->bytes += (long)rbuf->data_size;
}

int main(int argc, char **argv)
{
    g_autofree gchar *out = NULL;
    g_autofree gchar *regex = NULL;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out, "Log file to write (required; an existing file is replaced)",
         "FILE"},
        {"channels", 'e', 0, G_OPTION_ARG_STRING, &regex, "Channels to record, a POSIX regex (default .*)", "REGEX"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-record",
        .parameter = "- record the bus into an LCM log",
        .summary = "Writes every message on the channels into FILE, in lcm-logger's format. In\n"
                   "lockstep it is a participant: the run waits for it, nothing is lost, and\n"
                   "event times are simulated time.\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 1 on an LCM or write\n"
                   "failure or a clock ABORT; 2 on a bad command line.",
        .entries = entries,
        .options = HIL_CLI_NODE,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *node_name = cli.name;
    if (!out) {
        fprintf(stderr, "%s: --out FILE is required (see --help)\n", node_name);
        return 2;
    }
    recorder_t r = {.mode = cli.clock};
    g_autoptr(GError) err = NULL;
    r.log = lcm_eventlog_create(out, "w");
    if (!r.log) {
        fprintf(stderr, "%s: cannot write %s: %s\n", node_name, out, strerror(errno));
        return 1;
    }
    int status = 1;
    hil_node_t *node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        goto out_log;
    }
    r.clk = hil_clock_create(node, r.mode, &err);
    if (!r.clk) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        goto out_node;
    }
    /* Through the node, so that in lockstep the fence holds each message
     * back until its step is over: every participant's output of a step is
     * written before this recorder acknowledges the next one. */
    if (hil_node_subscribe_raw(node, regex ? regex : ".*", on_any, &r) != 0) {
        fprintf(stderr, "%s: cannot subscribe '%s'\n", node_name, regex ? regex : ".*");
        goto out_clock;
    }
    /* A step's messages must all fit: LCM drops what overflows a queue. */
    lcm_subscription_set_queue_capacity(hil_node_last_lcm_subscription(node), 100000);
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);

    int rc = hil_clock_wait(r.clk, HIL_CLOCK_NEVER);
    if (r.write_errors > 0)
        fprintf(stderr, "%s: %ld events could not be written to %s\n", node_name, r.write_errors, out);
    else if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted; the log holds what came before\n", node_name);
    else
        status = 0;
    fprintf(stderr, "%s: %ld events, %ld bytes in %s\n", node_name, r.events, r.bytes, out);
out_clock:
    hil_clock_destroy(r.clk);
out_node:
    hil_node_destroy(node);
out_log:
    lcm_eventlog_destroy(r.log);
    return status;
}
