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
#include <glib.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "tools/recorder.h"

typedef struct recorder {
    rec_log_t *log;
    hil_node_t *node;
    hil_clock_t *clk;
    hil_clock_mode_t mode;
} recorder_t;

/* A recorder that cannot write stops the run loudly (issue 7): error state
 * in its heartbeat, and it stops acknowledging, so in lockstep the master
 * aborts the run naming it; the process exits 1. */
static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    recorder_t *r = user;
    if (rec_log_failed(r->log))
        return;
    int64_t t = r->mode == HIL_CLOCK_LOCKSTEP ? hil_clock_now(r->clk) : rbuf->recv_utime;
    if (rec_log_write(r->log, t, channel, rbuf->data, rbuf->data_size) == 0 || !rec_log_failed(r->log))
        return;
    fprintf(stderr, "%s: write failed: %s; stopping the run\n", hil_node_name(r->node), rec_log_error(r->log));
    hil_node_set_state(r->node, HIL_HEARTBEAT_T_STATE_ERROR, rec_log_error(r->log));
    hil_node_heartbeat(r->node, hil_clock_now(r->clk), 0);
    hil_node_request_stop(r->node);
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
    r.log = rec_log_open(out, &err);
    if (!r.log) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        return 1;
    }
    int status = 1;
    hil_node_t *node = r.node = hil_node_create(node_name, cli.lcm_url, &err);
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
    if (rec_log_failed(r.log))
        fprintf(stderr, "%s: the log holds what came before the failure\n", node_name);
    else if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted; the log holds what came before\n", node_name);
    else
        status = 0;
    fprintf(stderr, "%s: %" G_GINT64_FORMAT " events, %" G_GINT64_FORMAT " bytes in %s\n", node_name,
            rec_log_events(r.log), rec_log_bytes(r.log), out);
out_clock:
    hil_clock_destroy(r.clk);
out_node:
    hil_node_destroy(node);
out_log:
    if (rec_log_close(r.log, status == 0 ? &err : NULL) != 0 && status == 0) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        status = 1;
    }
    return status;
}
