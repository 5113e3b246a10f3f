/* The hil-record process (tools/record_app.h). */
#include "tools/record_app.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "hil/hil_heartbeat_t.h"

typedef record_app_t recorder_t;

/* A recorder that cannot write stops the run loudly (issue 7): error state
 * in its heartbeat, and it stops acknowledging, so in lockstep the master
 * aborts the run naming it; the process exits 1. */
static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    recorder_t *r = user;
    if (rec_log_failed(r->log))
        return;
    hil_proc_t *p = r->proc;
    int64_t t = hil_clock_mode(hil_proc_clock(p)) == HIL_CLOCK_LOCKSTEP ? hil_proc_now(p) : rbuf->recv_utime;
    if (rec_log_write(r->log, t, channel, rbuf->data, rbuf->data_size) == 0 || !rec_log_failed(r->log))
        return;
    hil_node_t *node = hil_proc_node(p);
    fprintf(stderr, "%s: write failed: %s; stopping the run\n", hil_proc_name(p), rec_log_error(r->log));
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_ERROR, rec_log_error(r->log));
    hil_node_heartbeat(node, hil_proc_now(p), 0);
    hil_node_request_stop(node);
}

/* A run's largest messages (hil-camera's CAMERA_IMAGE at full resolution,
 * 1.2 MB: [output] image_scale = 1) overflow the kernel's default socket
 * buffer (208 KB) before the receive thread runs: on udpm ask for 4 MB
 * (the kernel caps it at net.core.rmem_max) unless the URL sets one, as
 * hil-estimate --live does. The caller must g_free() the result. */
static char *big_buffer_url(const char *url)
{
    if (!url || !*url)
        url = hil_node_default_url();
    if (!g_str_has_prefix(url, "udpm://") || strstr(url, "recv_buf_size="))
        return g_strdup(url);
    return g_strdup_printf("%s%crecv_buf_size=4194304", url, strchr(url, '?') ? '&' : '?');
}

int record_app_configure(hil_proc_t *p, void *app, GError **err)
{
    recorder_t *r = app;
    r->proc = p;
    g_autofree char *url = big_buffer_url(hil_proc_cli(p)->lcm_url);
    hil_proc_set_lcm_url(p, url);
    if (!r->out) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING, "--out FILE is required (see --help)");
        return HIL_EXIT_USAGE;
    }
    if (hil_proc_rates_only(p))
        return 0; /* publishes nothing; its log is not to be made yet */
    r->log = rec_log_open(r->out, err);
    if (!r->log)
        return HIL_EXIT_FAILURE;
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
    hil_node_set_queue_capacity(hil_proc_node(p), 100000);
    hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    return 0;
}

int record_app_finish(hil_proc_t *p, void *app, int status)
{
    recorder_t *r = app;
    const char *name = hil_proc_name(p);
    if (rec_log_failed(r->log)) {
        fprintf(stderr, "%s: the log holds what came before the failure\n", name);
        status = HIL_EXIT_FAILURE;
    } else if (status != HIL_EXIT_OK) {
        fprintf(stderr, "%s: the log holds what came before\n", name);
    }
    fprintf(stderr, "%s: %" G_GINT64_FORMAT " events, %" G_GINT64_FORMAT " bytes in %s\n", name, rec_log_events(r->log),
            rec_log_bytes(r->log), r->out);
    GError *err = NULL;
    if (rec_log_close(r->log, status == HIL_EXIT_OK ? &err : NULL) != 0 && status == HIL_EXIT_OK) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        g_error_free(err);
        status = HIL_EXIT_FAILURE;
    }
    r->log = NULL;
    return status;
}

void record_app_destroy(void *app)
{
    recorder_t *r = app;
    if (r->log)
        rec_log_close(r->log, NULL);
    r->log = NULL;
}
