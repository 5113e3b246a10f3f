/* The hil-record process (tools/record_app.h). */
#include "tools/record_app.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "hil/hil_heartbeat_t.h"

typedef record_app_t recorder_t;

static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    recorder_t *r = user;
    lcm_eventlog_event_t ev = {
        .timestamp = hil_clock_mode(hil_proc_clock(r->proc)) == HIL_CLOCK_LOCKSTEP ? hil_proc_now(r->proc)
                                                                                   : rbuf->recv_utime,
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

int record_app_configure(hil_proc_t *p, void *app, GError **err)
{
    recorder_t *r = app;
    r->proc = p;
    if (!r->out) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING, "--out FILE is required (see --help)");
        return HIL_EXIT_USAGE;
    }
    r->log = lcm_eventlog_create(r->out, "w");
    if (!r->log) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_FILE, "cannot write %s: %s", r->out, strerror(errno));
        return HIL_EXIT_FAILURE;
    }
    return 0;
}

/* Through the node, so that in lockstep the fence holds each message back
 * until its step is over: every participant's output of a step is written
 * before this recorder acknowledges the next one. */
int record_app_connect(hil_proc_t *p, void *app, GError **err)
{
    recorder_t *r = app;
    const char *regex = r->regex ? r->regex : ".*";
    if (hil_node_subscribe_raw(hil_proc_node(p), regex, on_any, r) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "cannot subscribe '%s'", regex);
        return HIL_EXIT_FAILURE;
    }
    /* A step's messages must all fit: LCM drops what overflows a queue. */
    lcm_subscription_set_queue_capacity(hil_node_last_lcm_subscription(hil_proc_node(p)), 100000);
    hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    return 0;
}

int record_app_finish(hil_proc_t *p, void *app, int status)
{
    recorder_t *r = app;
    const char *name = hil_proc_name(p);
    if (r->write_errors > 0) {
        fprintf(stderr, "%s: %ld events could not be written to %s\n", name, r->write_errors, r->out);
        status = HIL_EXIT_FAILURE;
    } else if (status != HIL_EXIT_OK) {
        fprintf(stderr, "%s: the log holds what came before\n", name);
    }
    fprintf(stderr, "%s: %ld events, %ld bytes in %s\n", name, r->events, r->bytes, r->out);
    return status;
}

void record_app_destroy(void *app)
{
    recorder_t *r = app;
    if (r->log)
        lcm_eventlog_destroy(r->log);
    r->log = NULL;
}
