/* The hil-foxglove process (mcap/foxglove_app.h). */
#include "mcap/foxglove_app.h"

#include <errno.h>
#include <stdio.h>
#include <sys/wait.h>

#include "hil/hil_heartbeat_t.h"
#include "mcap/mcap_app.h"

/* Every message as it comes, through the node (hil_node_subscribe_raw: a
 * recorder's subscription), with its arrival time as the log time. */
static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    foxglove_app_t *a = user;
    if (a->failed)
        return;
    a->received++;
    if (mcap_conv_event(a->conv, channel, rbuf->data, (int32_t)rbuf->data_size, rbuf->recv_utime) != 0) {
        a->failed = 1;
        hil_proc_fail(a->proc, "the server stopped reading");
    }
}

/* A running set's bus from its run directory's manifest.ini [run]
 * (hil-launch writes it at the start): its URL unless --lcm-url names one,
 * its lanes and its run id unless the environment sets them, so that every
 * lane is heard and this node's HEARTBEAT is of the run (not a foreign
 * run's, which the set's processes would count as rejects). */
static void join_set(hil_proc_t *p, const char *run_dir)
{
    g_autofree char *path = g_build_filename(run_dir, "manifest.ini", NULL);
    g_autoptr(GKeyFile) kf = g_key_file_new();
    if (!g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL))
        return;
    g_autofree char *url = g_key_file_get_string(kf, "run", "lcm_url", NULL);
    g_autofree char *lanes = g_key_file_get_string(kf, "run", "lanes", NULL);
    g_autofree char *run_id = g_key_file_get_string(kf, "run", "run_id", NULL);
    if (url && !hil_proc_cli(p)->lcm_url)
        hil_proc_set_lcm_url(p, url);
    if (lanes && !g_getenv("HIL_LCM_LANES"))
        g_setenv("HIL_LCM_LANES", lanes, TRUE);
    if (run_id && !g_getenv("HIL_RUN_ID"))
        g_setenv("HIL_RUN_ID", run_id, TRUE);
    fprintf(stderr, "%s: the set of %s: %s, lanes %s, run %s\n", hil_proc_name(p), path,
            hil_proc_cli(p)->lcm_url ? hil_proc_cli(p)->lcm_url
            : url                    ? url
                                     : "(default URL)",
            g_getenv("HIL_LCM_LANES") ? g_getenv("HIL_LCM_LANES") : "off",
            g_getenv("HIL_RUN_ID") ? g_getenv("HIL_RUN_ID") : "-");
}

int foxglove_app_configure(hil_proc_t *p, void *app, GError **err)
{
    foxglove_app_t *a = app;
    a->proc = p;
    if (a->port < 0 || a->port > 65535) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "--port=%d: expected 0..65535", a->port);
        return HIL_EXIT_USAGE;
    }
    if (a->run_dir && !g_file_test(a->run_dir, G_FILE_TEST_IS_DIR)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "--run-dir=%s: not a directory", a->run_dir);
        return HIL_EXIT_USAGE;
    }
    if (a->run_dir)
        join_set(p, a->run_dir);
    if (mcap_app_scene_load(a->run_dir, &a->scene) != 0)
        return HIL_EXIT_USAGE;
    g_autofree char *port = g_strdup_printf("%d", a->port);
    const char *args[] = {"--live", a->host ? a->host : "127.0.0.1", port, NULL};
    a->pipe = mcap_app_writer_start(hil_proc_name(p), mcap_app_python(a->python), args, &a->pid);
    if (!a->pipe)
        return HIL_EXIT_FAILURE;
    /* live: what arrives goes out at the next poll, not when 1 MiB is full */
    setvbuf(a->pipe, NULL, _IOFBF, 1 << 16);
    mcap_sink_t sink = mcap_app_pipe_sink(a->pipe);
    a->conv = mcap_conv_create(&a->scene, &sink);
    return 0;
}

int foxglove_app_connect(hil_proc_t *p, void *app, GError **err)
{
    foxglove_app_t *a = app;
    if (hil_node_subscribe_raw(hil_proc_node(p), ".*", on_any, a) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "cannot subscribe");
        return HIL_EXIT_FAILURE;
    }
    hil_node_set_queue_capacity(hil_proc_node(p), 100000);
    hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    return 0;
}

int foxglove_app_poll(hil_proc_t *p, void *app, int64_t now)
{
    foxglove_app_t *a = app;
    (void)now;
    int status;
    if (fflush(a->pipe) != 0 || waitpid(a->pid, &status, WNOHANG) != 0) {
        hil_proc_fail(p, "the server (mcap/mcap_writer.py --live) ended");
        a->failed = 1;
    }
    return 0;
}

int foxglove_app_finish(hil_proc_t *p, void *app, int status)
{
    foxglove_app_t *a = app;
    mcap_conv_stats_t st;
    mcap_conv_stats(a->conv, &st);
    fprintf(stderr, "%s: %" G_GINT64_FORMAT " messages received, %" G_GINT64_FORMAT " scene messages served\n",
            hil_proc_name(p), a->received, st.scene);
    if (a->pipe && mcap_app_writer_end(a->pipe, a->pid, !a->failed) != 0 && status == HIL_EXIT_OK)
        status = HIL_EXIT_FAILURE;
    a->pipe = NULL;
    return a->failed ? HIL_EXIT_FAILURE : status;
}

void foxglove_app_destroy(void *app)
{
    foxglove_app_t *a = app;
    if (a->pipe)
        mcap_app_writer_end(a->pipe, a->pid, 0);
    a->pipe = NULL;
    mcap_conv_destroy(a->conv);
    a->conv = NULL;
}
