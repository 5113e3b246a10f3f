/* The hil-estimate process (estimator/estimate_app.h). */
#include "estimator/estimate_app.h"

#include <stdio.h>
#include <string.h>

#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

typedef estimate_app_t app_t;

int estimate_app_parsed(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    if (hil_proc_nargs(p) != (a->live ? 0 : 1)) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_FAILED, "%s",
                    a->live ? "--live takes no LOG" : "expected exactly one LOG argument (see --help)");
        return HIL_EXIT_USAGE;
    }
    if (hil_proc_cli(p)->lcm_url && !a->live) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_FAILED, "--lcm-url needs --live");
        return HIL_EXIT_USAGE;
    }
    a->opts = (est_tool_opts_t){.prog = hil_proc_name(p),
                                .method = a->method,
                                .out = a->out,
                                .config = a->config,
                                .frames = a->frames_path,
                                .robot = a->robot_path,
                                .scenario = a->scenario,
                                .bundle = a->bundle,
                                .camera = a->camera,
                                .compare = a->compare,
                                .fixed_nominal = a->fixed_nominal};
    if (!a->live) /* the one-shot job: over the log, no bus */
        return est_tool_run_log(&a->opts, hil_proc_arg(p, 0), err);
    return est_tool_check_method(a->method, err) != 0 ? HIL_EXIT_USAGE : HIL_PROC_CONTINUE;
}

/* A replay comes in bursts faster than real time, and a loaded machine may
 * not run the receiver for a while: on udpm ask for a 4 MB socket buffer
 * (the kernel caps it at net.core.rmem_max) unless the URL sets one. The
 * caller must g_free() the result. */
static char *live_url(const char *url)
{
    if (!url || !*url)
        url = hil_node_default_url();
    if (!g_str_has_prefix(url, "udpm://") || strstr(url, "recv_buf_size="))
        return g_strdup(url);
    return g_strdup_printf("%s%crecv_buf_size=4194304", url, strchr(url, '?') ? '&' : '?');
}

int estimate_app_configure(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    if (hil_proc_rates_only(p))
        return 0; /* publishes nothing; its output is not to be made yet */
    a->tool = est_tool_create(&a->opts, err);
    if (!a->tool || est_tool_open_out(a->tool, err) != 0)
        return HIL_EXIT_USAGE;
    g_autofree char *url = live_url(hil_proc_cli(p)->lcm_url);
    hil_proc_set_lcm_url(p, url);
    a->last_seq = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    a->stop_ch = g_ptr_array_new_with_free_func(g_free);
    a->stop_seq = g_array_new(FALSE, FALSE, sizeof(int64_t));
    return 0;
}

static void note_seq(app_t *a, const char *channel, int64_t seq)
{
    int64_t *last = g_hash_table_lookup(a->last_seq, channel);
    if (!last) {
        last = g_new(int64_t, 1);
        *last = seq;
        g_hash_table_insert(a->last_seq, g_strdup(channel), last);
        a->missed += seq; /* the first message of a producer is seq 0 */
        return;
    }
    if (seq > *last + 1) {
        if (!a->missed)
            fprintf(stderr, "%s: first message lost: %s seq %" G_GINT64_FORMAT "\n", a->opts.prog, channel, *last + 1);
        a->missed += seq - *last - 1;
    }
    if (seq > *last)
        *last = seq;
}

static hil_reject_t on_joints(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    const hil_joint_state_t *m = msg;
    note_seq(a, "JOINT_STATE", m->seq);
    est_tool_joints(a->tool, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_gyro(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    const hil_gyro_t *m = msg;
    note_seq(a, "GYRO", m->seq);
    est_tool_gyro(a->tool, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_camera(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    const hil_camera_pose_t *m = msg;
    note_seq(a, "CAMERA_POSE", m->seq);
    est_tool_camera(a->tool, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_estimate(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    const hil_mass_estimate_t *m = msg;
    note_seq(a, "MASS_ESTIMATE", m->seq);
    est_tool_logged(a->tool, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_tick(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    const hil_clock_tick_t *t = msg;
    if (t->state == HIL_CLOCK_TICK_T_STATE_RUN || a->stop)
        return HIL_ACCEPT;
    if (t->n_fence < 0)
        return HIL_REJECT_SIZE;
    a->stop = 1;
    for (int i = 0; i < t->n_fence; i++) {
        g_ptr_array_add(a->stop_ch, g_strdup(t->fence_channel[i]));
        g_array_append_val(a->stop_seq, t->fence_seq[i]);
    }
    return HIL_ACCEPT;
}

int estimate_app_connect(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    hil_node_t *node = hil_proc_node(p);
    const hil_proc_sub_t subs[] = {
        {"JOINT_STATE", HIL_MSG(hil_joint_state_t), on_joints, 0},
        {"GYRO", HIL_MSG(hil_gyro_t), on_gyro, 0},
        {"CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_camera, 0},
        {"CLOCK", HIL_MSG(hil_clock_tick_t), on_tick, HIL_SUB_NO_SEQ_CHECK},
        {"MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), on_estimate, 0},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(subs); i++) {
        if (strcmp(subs[i].channel, "MASS_ESTIMATE") == 0 && !a->compare)
            continue;
        if (hil_node_subscribe_flags(node, subs[i].channel, subs[i].type, subs[i].flags, subs[i].handler, a) != 0) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "cannot subscribe %s", subs[i].channel);
            return HIL_EXIT_FAILURE;
        }
        /* a replay may come faster than real time: queue rather than drop */
        hil_node_set_queue_capacity(node, 1000000);
    }
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, "estimating live");
    return 0;
}

/* After STOP: are the inputs its fence lists (the last step's outputs) in? */
static int stop_fence_in(const app_t *a)
{
    for (guint i = 0; i < a->stop_ch->len; i++) {
        const char *ch = g_ptr_array_index(a->stop_ch, i);
        if (strcmp(ch, "JOINT_STATE") != 0 && strcmp(ch, "GYRO") != 0 && strcmp(ch, "CAMERA_POSE") != 0 &&
            (!a->compare || strcmp(ch, "MASS_ESTIMATE") != 0))
            continue;
        const int64_t *last = g_hash_table_lookup(a->last_seq, ch);
        if (!last || *last < g_array_index(a->stop_seq, int64_t, i))
            return 0;
    }
    return 1;
}

int estimate_app_poll(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    if (!a->stop)
        return 0;
    if (!a->stop_at)
        a->stop_at = now;
    if (stop_fence_in(a))
        return 1;
    if (now - a->stop_at > ESTIMATE_APP_STOP_WAIT_US) {
        fprintf(stderr, "%s: the last inputs STOP's fence lists did not arrive within %d s\n", hil_proc_name(p),
                ESTIMATE_APP_STOP_WAIT_US / 1000000);
        a->missed++;
        return 1;
    }
    return 0;
}

int estimate_app_finish(hil_proc_t *p, void *app, int status)
{
    app_t *a = app;
    hil_node_t *node = hil_proc_node(p);
    FILE *sum = a->out ? stdout : stderr;
    long rejected = 0;
    for (int k = 0; k < HIL_REJECT_N; k++)
        if (k != HIL_ACCEPT)
            rejected += (long)hil_node_rejects(node, (hil_reject_t)k);
    fprintf(sum,
            "live: %" G_GINT64_FORMAT " messages, %ld rejected (decode, duplicate, reorder ...), %ld missed (seq "
            "gaps)%s; ended by %s\n",
            hil_node_msgs_in(node), rejected, a->missed,
            a->missed || rejected ? ": the estimates are not those of the run (replay slower)" : "",
            a->stop ? "the CLOCK's STOP" : "a signal");
    if (a->missed || rejected)
        status = HIL_EXIT_FAILURE;
    return est_tool_finish(a->tool, "live: ", "heard", sum, status);
}

void estimate_app_destroy(void *app)
{
    app_t *a = app;
    est_tool_destroy(a->tool);
    a->tool = NULL;
    if (a->last_seq)
        g_hash_table_destroy(a->last_seq);
    if (a->stop_ch)
        g_ptr_array_free(a->stop_ch, TRUE);
    if (a->stop_seq)
        g_array_free(a->stop_seq, TRUE);
    a->last_seq = NULL;
    a->stop_ch = NULL;
    a->stop_seq = NULL;
}
