/* hil-estimate: the online mass-property estimator (estimator.h) run over a
 * recorded log, with the log's own times, or live on the bus.
 *
 *   hil-estimate LOG [--method M] [--out FILE.csv] [--compare] ...
 *   hil-estimate --live [--lcm-url URL] [--out FILE.csv] [--compare] ...
 *
 * Reads JOINT_STATE, GYRO and CAMERA_POSE, pairs them into samples with
 * est_asm_* and feeds each method's estimator with est_update, exactly as
 * hil-controller does live; writes the estimate history as CSV. --compare
 * checks the result against the MASS_ESTIMATE messages in the log (or
 * heard on the bus), payload for payload. The result depends only on the
 * messages, not on when they arrive, so live it reproduces a log played
 * with lcm-logplayer at any speed at which nothing is lost (seq gaps are
 * counted and named). Live it ends at the CLOCK's STOP (once the inputs
 * STOP's fence lists are in) or on SIGINT/SIGTERM.
 * Exit status: 0 ok; 1 --compare found a difference, or live: messages
 * were missed or LCM failed; 2 bad command line, config or log.
 */
#include <errno.h>
#include <glib.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_robot.h"
#include "common/hil_scenario.h"
#include "estimator/est_msg.h"
#include "estimator/estimator.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_state_t.h"

#define PROG "hil-estimate"

typedef struct run {
    est_t *est[EST_NMETHODS];
    int use[EST_NMETHODS];
    est_method_t in_use;
    FILE *csv;
    est_asm_t *as;
    int compare;
    int fixed_nominal; /* the run's controller had the estimator off: no estimate is in use */
    GArray *mine;   /* hil_mass_estimate_t produced here (for --compare) */
    GArray *logged; /* hil_mass_estimate_t of the log or the bus (for --compare) */
    long rows;
    long samples;
    long cams;
    long decode_errors;
} run_t;

static void csv_header(FILE *f)
{
    fprintf(f, "t_s,method,status,skip_reason,in_use,gamma,m0,b0x_B,b0y_B,b0z_B,sigma_gamma,sigma_m0,sigma_b0x_B,"
               "sigma_b0y_B,sigma_b0z_B,cond_A,cond_A_raw,bound_rel,bound_m0,bound_b0,residual,n_samples,window_s,"
               "carrier_rot_rad,crb_m0,crb_b0x_B,crb_b0y_B,crb_b0z_B,n_refused\n");
}

static void csv_row(FILE *f, const est_estimate_t *e, int in_use)
{
    fprintf(f,
            "%.6f,%s,%s,%s,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
            "%.17g,%.17g,%d,%.6f,%.17g,%.17g,%.17g,%.17g,%.17g,%d\n",
            e->t, est_method_name(e->method), est_status_name(e->status), est_skip_name(e->skip_reason), in_use,
            e->gamma, e->m0, e->b0_B.x, e->b0_B.y, e->b0_B.z, e->sigma_gamma, e->sigma_m0, e->sigma_b0_B[0],
            e->sigma_b0_B[1], e->sigma_b0_B[2], e->cond_A, e->cond_A_raw, e->bound_rel, e->bound_m0, e->bound_b0,
            e->residual, e->n_samples, e->window_s, e->carrier_rot_rad, e->crb_m0, e->crb_b0_B[0], e->crb_b0_B[1],
            e->crb_b0_B[2], e->n_refused);
}

static int decode(const void *data, int32_t len, const hil_msg_type_t *type, void *msg)
{
    return hil_msg_decode(type, data, len, msg) == HIL_MSG_OK ? 0 : -1;
}

static void feed_sample(run_t *r, const est_sample_t *s)
{
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r->use[m])
            continue;
        est_estimate_t e;
        est_update(r->est[m], s, &e);
        if (r->csv)
            csv_row(r->csv, &e, m == (int)r->in_use && !r->fixed_nominal);
        /* seq as hil-controller numbers its MASS_ESTIMATE: every method of every sample */
        hil_mass_estimate_t msg;
        est_to_mass_estimate(&e, m == (int)r->in_use && !r->fixed_nominal, r->samples * EST_NMETHODS + m, &msg);
        g_array_append_val(r->mine, msg);
        r->rows++;
    }
    r->samples++;
}

static void drain(run_t *r)
{
    est_sample_t s;
    while (est_asm_next(r->as, &s))
        feed_sample(r, &s);
}

/* The inputs, the same for a log and the bus. */
static void take_joints(run_t *r, const hil_joint_state_t *js)
{
    est_asm_joint(r->as, (double)js->utime * 1e-6, js->theta, js->theta_dot);
    drain(r);
}

static void take_gyro(run_t *r, const hil_gyro_t *g)
{
    if (g->valid)
        est_asm_gyro(r->as, (double)g->utime * 1e-6, hil_quat_load(g->q_IB), hil_v3_load(g->omega_B));
    drain(r);
}

static void take_camera(run_t *r, const hil_camera_pose_t *c)
{
    if (c->status == HIL_CAMERA_POSE_T_STATUS_OK) {
        est_asm_camera(r->as, (double)c->utime * 1e-6, hil_v3_load(c->p_CM), hil_quat_load(c->q_CM));
        r->cams++;
    }
    drain(r);
}

/* One event of a log (or a message of the bus) by channel. */
static void take_event(run_t *r, const char *channel, const void *data, int32_t len)
{
    if (strcmp(channel, "JOINT_STATE") == 0) {
        hil_joint_state_t js;
        if (decode(data, len, HIL_MSG(hil_joint_state_t), &js) == 0) {
            take_joints(r, &js);
            HIL_MSG(hil_joint_state_t)->decode_cleanup(&js);
        } else {
            r->decode_errors++;
        }
    } else if (strcmp(channel, "GYRO") == 0) {
        hil_gyro_t g;
        if (decode(data, len, HIL_MSG(hil_gyro_t), &g) == 0) {
            take_gyro(r, &g);
            HIL_MSG(hil_gyro_t)->decode_cleanup(&g);
        } else {
            r->decode_errors++;
        }
    } else if (strcmp(channel, "CAMERA_POSE") == 0) {
        hil_camera_pose_t c;
        if (decode(data, len, HIL_MSG(hil_camera_pose_t), &c) == 0) {
            take_camera(r, &c);
            HIL_MSG(hil_camera_pose_t)->decode_cleanup(&c);
        } else {
            r->decode_errors++;
        }
    } else if (r->compare && strcmp(channel, "MASS_ESTIMATE") == 0) {
        hil_mass_estimate_t me;
        if (decode(data, len, HIL_MSG(hil_mass_estimate_t), &me) == 0) {
            g_array_append_val(r->logged, me);
            HIL_MSG(hil_mass_estimate_t)->decode_cleanup(&me);
        } else {
            r->decode_errors++;
        }
    }
}

/* The scenario's [nominal] (Eq. 58) and [target] v, with the scenario's
 * own reader: hil-controller's default ([target] v_t_from_scenario) takes
 * v_t from there too. */
static int load_scenario(const char *path, double *m0, hil_vec3_t *b0, hil_vec3_t *v_t)
{
    GError *err = NULL;
    hil_scenario_t s;
    if (hil_scenario_load(path, HIL_SCN_NOMINAL | HIL_SCN_TARGET, &s, &err) != 0) {
        fprintf(stderr, PROG ": %s\n", err->message);
        g_error_free(err);
        return -1;
    }
    *m0 = s.nominal.m0;
    *b0 = s.nominal.b0_B;
    *v_t = s.target.v_I;
    return 0;
}

/* The wire encoding of a mass_estimate_t: NULL on failure, else g_free() it. */
static uint8_t *encode(const hil_mass_estimate_t *m, int *len)
{
    *len = HIL_MSG(hil_mass_estimate_t)->encoded_size(m);
    if (*len <= 0)
        return NULL;
    uint8_t *buf = g_malloc((gsize)*len);
    if (HIL_MSG(hil_mass_estimate_t)->encode(buf, 0, *len, m) != *len) {
        g_free(buf);
        return NULL;
    }
    return buf;
}

/* Compare the MASS_ESTIMATE messages of the log (or the bus) with ours:
 * the one of the same (utime, method) must be the same message, payload
 * for payload (seq and every field). Returns the number of differences. */
static long compare(const char *where, const GArray *logged, const GArray *mine)
{
    long matched = 0, missing = 0, differ = 0;
    double dmax = 0.0;
    for (guint i = 0; i < logged->len; i++) {
        const hil_mass_estimate_t *a = &g_array_index(logged, hil_mass_estimate_t, i);
        const hil_mass_estimate_t *b = NULL;
        for (guint j = 0; j < mine->len && !b; j++) {
            const hil_mass_estimate_t *c = &g_array_index(mine, hil_mass_estimate_t, j);
            if (c->utime == a->utime && c->method == a->method)
                b = c;
        }
        if (!b) {
            missing++;
            continue;
        }
        matched++;
        double d = fabs(a->m0 - b->m0);
        for (int k = 0; k < 3; k++)
            d = fmax(d, fabs(a->b0_B[k] - b->b0_B[k]));
        dmax = fmax(dmax, d);
        int la, lb;
        g_autofree uint8_t *ea = encode(a, &la);
        g_autofree uint8_t *eb = encode(b, &lb);
        if (!ea || !eb || la != lb || memcmp(ea, eb, (size_t)la) != 0)
            differ++;
    }
    printf("compare: %u MASS_ESTIMATE %s, %ld matched by (utime, method), %ld not reproduced, %ld differ "
           "(payloads compared byte for byte; max |difference| of m0, b0 %.3g)\n",
           logged->len, where, matched, missing, differ, dmax);
    return missing + differ;
}

/* ---- live: the same inputs from the bus ------------------------------------------------------ */

typedef struct live {
    run_t *r;
    hil_node_t *node;
    GHashTable *last_seq; /* channel -> int64: the last seq heard, for gaps */
    long missed;          /* messages lost on the way (seq gaps) */
    int stop;             /* the CLOCK's STOP (or ABORT) was heard */
    GPtrArray *stop_ch;   /* its fence */
    GArray *stop_seq;
} live_t;

static void note_seq(live_t *l, const char *channel, int64_t seq)
{
    int64_t *last = g_hash_table_lookup(l->last_seq, channel);
    if (!last) {
        last = g_new(int64_t, 1);
        *last = seq;
        g_hash_table_insert(l->last_seq, g_strdup(channel), last);
        l->missed += seq; /* the first message of a producer is seq 0 */
        return;
    }
    if (seq > *last + 1) {
        if (!l->missed)
            fprintf(stderr, PROG ": first message lost: %s seq %" G_GINT64_FORMAT "\n", channel, *last + 1);
        l->missed += seq - *last - 1;
    }
    if (seq > *last)
        *last = seq;
}

static hil_reject_t on_joints(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    live_t *l = user;
    const hil_joint_state_t *m = msg;
    note_seq(l, "JOINT_STATE", m->seq);
    take_joints(l->r, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_gyro(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    live_t *l = user;
    const hil_gyro_t *m = msg;
    note_seq(l, "GYRO", m->seq);
    take_gyro(l->r, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_camera(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    live_t *l = user;
    const hil_camera_pose_t *m = msg;
    note_seq(l, "CAMERA_POSE", m->seq);
    take_camera(l->r, m);
    return HIL_ACCEPT;
}

static hil_reject_t on_estimate(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    live_t *l = user;
    const hil_mass_estimate_t *m = msg;
    note_seq(l, "MASS_ESTIMATE", m->seq);
    g_array_append_val(l->r->logged, *m);
    return HIL_ACCEPT;
}

static hil_reject_t on_tick(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    live_t *l = user;
    const hil_clock_tick_t *t = msg;
    if (t->state == HIL_CLOCK_TICK_T_STATE_RUN || l->stop)
        return HIL_ACCEPT;
    if (t->n_fence < 0)
        return HIL_REJECT_SIZE;
    l->stop = 1;
    for (int i = 0; i < t->n_fence; i++) {
        g_ptr_array_add(l->stop_ch, g_strdup(t->fence_channel[i]));
        g_array_append_val(l->stop_seq, t->fence_seq[i]);
    }
    return HIL_ACCEPT;
}

/* After STOP: are the inputs its fence lists (the last step's outputs) in? */
static int stop_fence_in(const live_t *l)
{
    for (guint i = 0; i < l->stop_ch->len; i++) {
        const char *ch = g_ptr_array_index(l->stop_ch, i);
        if (strcmp(ch, "JOINT_STATE") != 0 && strcmp(ch, "GYRO") != 0 && strcmp(ch, "CAMERA_POSE") != 0 &&
            (!l->r->compare || strcmp(ch, "MASS_ESTIMATE") != 0))
            continue;
        const int64_t *last = g_hash_table_lookup(l->last_seq, ch);
        if (!last || *last < g_array_index(l->stop_seq, int64_t, i))
            return 0;
    }
    return 1;
}

#define LIVE_STOP_WAIT_US 5000000 /* for the inputs STOP's fence lists */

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

/* Subscribe, handle until STOP (and its fence) or a signal. 0, or 1 when
 * messages were missed or LCM failed. */
static int run_live(run_t *r, const char *url, FILE *sum)
{
    g_autoptr(GError) err = NULL;
    live_t l = {.r = r};
    g_autofree char *u = live_url(url);
    l.node = hil_node_create(PROG, u, &err);
    if (!l.node) {
        fprintf(stderr, PROG ": %s\n", err->message);
        return hil_node_error_exit(err);
    }
    l.last_seq = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    l.stop_ch = g_ptr_array_new_with_free_func(g_free);
    l.stop_seq = g_array_new(FALSE, FALSE, sizeof(int64_t));
    int rc = 0;
    struct {
        const char *channel;
        const hil_msg_type_t *type;
        hil_handler_t fn;
        unsigned flags;
    } subs[] = {
        {"JOINT_STATE", HIL_MSG(hil_joint_state_t), on_joints, 0},
        {"GYRO", HIL_MSG(hil_gyro_t), on_gyro, 0},
        {"CAMERA_POSE", HIL_MSG(hil_camera_pose_t), on_camera, 0},
        {"CLOCK", HIL_MSG(hil_clock_tick_t), on_tick, HIL_SUB_NO_SEQ_CHECK},
        {"MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), on_estimate, 0},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(subs) && rc == 0; i++) {
        if (strcmp(subs[i].channel, "MASS_ESTIMATE") == 0 && !r->compare)
            continue;
        if (hil_node_subscribe_flags(l.node, subs[i].channel, subs[i].type, subs[i].flags, subs[i].fn, &l) != 0) {
            fprintf(stderr, PROG ": cannot subscribe %s\n", subs[i].channel);
            rc = 1;
            break;
        }
        /* a replay may come faster than real time: queue rather than drop */
        hil_node_set_queue_capacity(l.node, 1000000);
    }
    hil_node_set_state(l.node, HIL_HEARTBEAT_T_STATE_RUNNING, "estimating live");
    int64_t stop_at = 0;
    while (rc == 0 && !hil_node_should_stop(l.node)) {
        hil_node_heartbeat(l.node, hil_wall_utime(), 1000000);
        if (hil_node_handle(l.node, 100) < 0) {
            fprintf(stderr, PROG ": LCM failure\n");
            rc = 1;
            break;
        }
        if (l.stop && !stop_at)
            stop_at = hil_wall_utime();
        if (l.stop && stop_fence_in(&l))
            break;
        if (l.stop && hil_wall_utime() - stop_at > LIVE_STOP_WAIT_US) {
            fprintf(stderr, PROG ": the last inputs STOP's fence lists did not arrive within %d s\n",
                    LIVE_STOP_WAIT_US / 1000000);
            l.missed++;
            break;
        }
    }
    long rejected = 0;
    for (int k = 0; k < HIL_REJECT_N; k++)
        if (k != HIL_ACCEPT)
            rejected += (long)hil_node_rejects(l.node, (hil_reject_t)k);
    fprintf(sum, "live: %" G_GINT64_FORMAT " messages, %ld rejected (decode, duplicate, reorder ...), %ld missed (seq "
           "gaps)%s; ended by %s\n",
           hil_node_msgs_in(l.node), rejected, l.missed,
           l.missed || rejected ? ": the estimates are not those of the run (replay slower)" : "",
           l.stop ? "the CLOCK's STOP" : "a signal");
    if (l.missed || rejected)
        rc = 1;
    hil_node_destroy(l.node);
    g_hash_table_destroy(l.last_seq);
    g_ptr_array_free(l.stop_ch, TRUE);
    g_array_free(l.stop_seq, TRUE);
    return rc;
}

int main(int argc, char **argv)
{
    g_autofree char *method = NULL, *out = NULL, *config = NULL, *frames_path = NULL, *robot_path = NULL,
                    *scenario = NULL;
    g_autofree char *lcm_url = NULL;
    gboolean do_compare = FALSE, live = FALSE, fixed_nominal = FALSE;
    GOptionEntry entries[] = {
        {"live", 0, 0, G_OPTION_ARG_NONE, &live,
         "no LOG: take JOINT_STATE, GYRO, CAMERA_POSE (and with --compare MASS_ESTIMATE) from the bus, until the "
         "CLOCK's STOP or SIGINT/SIGTERM",
         NULL},
        {"lcm-url", 'u', 0, G_OPTION_ARG_STRING, &lcm_url,
         "with --live: LCM URL (default $LCM_DEFAULT_URL, else LCM's; udpm: a 4 MB socket buffer is asked for "
         "unless the URL sets recv_buf_size)",
         "URL"},
        {"method", 'm', 0, G_OPTION_ARG_STRING, &method, "paper, rls, integral or all (default all)", "M"},
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out, "write the estimate history as CSV to FILE (default: stdout)",
         "FILE.csv"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &config, "estimator config (default config/estimator.ini)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames_path,
         "hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path, "robot (default config/robot/table1.ini)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "the run's scenario: [nominal] m0, b0 start the estimator (Eq. 58), [target] v is v_t as in hil-controller "
         "(default config/scenario/paper.ini)",
         "FILE"},
        {"compare", 0, 0, G_OPTION_ARG_NONE, &do_compare,
         "check the result against the log's (or the bus's) MASS_ESTIMATE messages, payload for payload (exit 1 on a "
         "difference)",
         NULL},
        {"fixed-nominal", 0, 0, G_OPTION_ARG_NONE, &fixed_nominal,
         "the run's controller had the estimator off (hil-controller --fixed-nominal, or [controller] fixed_nominal): "
         "its estimates carry in_use 0, and so do these",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx =
        g_option_context_new("LOG | --live - the mass-property estimator over a recorded log or the bus");
    g_option_context_set_summary(
        ctx, "Runs the estimator of hil-controller (estimator/estimator.h; Li, Wang, Liu 2016, Section 3.4)\n"
             "over an lcm-logger LOG with the log's own times: JOINT_STATE, GYRO and CAMERA_POSE are paired\n"
             "into samples exactly as hil-controller pairs them, and every selected method is updated.\n"
             "With --live the same messages come from the bus (a live run, or a log played with\n"
             "lcm-logplayer -e 'JOINT_STATE|GYRO|CAMERA_POSE|CLOCK|MASS_ESTIMATE'): the result depends only on\n"
             "the messages, so it is the log's as long as none is lost (seq gaps are counted). It ends at the\n"
             "CLOCK's STOP, once the last inputs STOP's fence lists are in, or on SIGINT/SIGTERM.");
    g_option_context_set_description(
        ctx, "Output: one CSV row per method per camera sample: t_s, method, status, skip_reason, in_use,\n"
             "gamma [1/kg], m0 [kg], b0_B [m], the Cramer-Rao sigmas, cond(A), the Appendix A bounds,\n"
             "residual, n_samples, window_s, carrier_rot_rad. With --out a per-method summary goes to stdout.\n"
             "Exit status: 0 ok; 1 --compare found a difference, or --live missed or rejected messages or LCM\n"
             "failed; 2 bad command line, config, or a damaged or unreadable log.\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != (live ? 1 : 2)) {
        fprintf(stderr, PROG ": %s\n",
                err ? err->message : live ? "--live takes no LOG" : "expected exactly one LOG argument (see --help)");
        return 2;
    }
    if (lcm_url && !live) {
        fprintf(stderr, PROG ": --lcm-url needs --live\n");
        return 2;
    }
    run_t r;
    memset(&r, 0, sizeof r);
    if (!method || strcmp(method, "all") == 0) {
        for (int m = 0; m < EST_NMETHODS; m++)
            r.use[m] = 1;
    } else {
        int m = est_method_from_name(method);
        if (m < 0) {
            fprintf(stderr, PROG ": --method: expected paper, rls, integral or all, got '%s'\n", method);
            return 2;
        }
        r.use[m] = 1;
    }

    /* configuration */
    hil_robot_t robot;
    est_frames_t frames;
    est_config_t ecfg[EST_NMETHODS];
    double gap = 0.0, m0_nom = 0.0;
    hil_vec3_t b0_nom;
    {
        GError *e = NULL;
        if (hil_robot_load(robot_path ? robot_path : "config/robot/table1.ini", &robot, &e) != 0) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            return 2;
        }
        if (est_frames_load(frames_path ? frames_path : "config/frames.ini", &frames, &e) != 0) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            return 2;
        }
        est_file_t ef;
        if (est_file_load(config ? config : "config/estimator.ini", &ef, &e) != 0) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            return 2;
        }
        r.in_use = ef.in_use;
        memcpy(ecfg, ef.cfg, sizeof ecfg);
        gap = ef.stream_gap_max_s;
        hil_vec3_t v_t;
        if (load_scenario(scenario ? scenario : "config/scenario/paper.ini", &m0_nom, &b0_nom, &v_t) != 0)
            return 2;
        for (int m = 0; m < EST_NMETHODS; m++)
            ecfg[m].v_t_I = v_t; /* as hil-controller: one v_t, the scenario's */
    }

    hil_log_t *log = NULL;
    if (!live) {
        log = hil_log_open(argv[1], &err);
        if (!log) {
            fprintf(stderr, PROG ": %s\n", err->message);
            return 2;
        }
    }
    for (int m = 0; m < EST_NMETHODS; m++)
        if (r.use[m])
            r.est[m] = est_create(&ecfg[m], &robot, m0_nom, b0_nom);
    r.as = est_asm_create(&robot, &frames, gap);
    r.compare = do_compare;
    r.fixed_nominal = fixed_nominal;
    r.mine = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    r.logged = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    if (out) {
        r.csv = fopen(out, "w");
        if (!r.csv) {
            fprintf(stderr, PROG ": cannot write %s: %s\n", out, strerror(errno));
            hil_log_close(log);
            return 2;
        }
    } else {
        r.csv = stdout;
    }
    csv_header(r.csv);

    int rc = 0;
    long events = 0;
    if (live) {
        rc = run_live(&r, lcm_url, out ? stdout : stderr);
    } else {
        hil_log_event_t ev;
        int lr;
        while ((lr = hil_log_next(log, &ev)) != HIL_LOG_END) {
            if (lr == HIL_LOG_DAMAGED) {
                const hil_log_damage_t *d = hil_log_damage(log);
                fprintf(stderr, PROG ": %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes, %s)\n",
                        argv[1], d->offset, d->length, d->reason);
                rc = 2;
                continue;
            }
            events++;
            take_event(&r, ev.channel, ev.data, ev.datalen);
        }
        hil_log_close(log);
    }

    FILE *sum = out ? stdout : stderr;
    if (live)
        fprintf(sum, "live: %ld valid camera poses, %ld estimates, %ld undecodable\n", r.cams, r.rows,
                r.decode_errors);
    else
        fprintf(sum, "log: %s: %ld events, %ld valid camera poses, %ld estimates, %ld undecodable\n", argv[1], events,
                r.cams, r.rows, r.decode_errors);
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r.use[m])
            continue;
        est_estimate_t e;
        est_current(r.est[m], &e);
        fprintf(sum,
                "%-8s%s m0 %.2f kg (sigma %.2f), b0_B (%.1f %.1f %.1f) mm (sigma %.1f %.1f %.1f), last status %s, "
                "cond %.3g, skipped:",
                est_method_name(m), m == (int)r.in_use ? "*" : " ", e.m0, e.sigma_m0, e.b0_B.x * 1e3,
                e.b0_B.y * 1e3, e.b0_B.z * 1e3, e.sigma_b0_B[0] * 1e3, e.sigma_b0_B[1] * 1e3,
                e.sigma_b0_B[2] * 1e3, est_status_name(e.status), e.cond_A);
        for (int k = 1; k < EST_SKIP_COUNT; k++)
            fprintf(sum, " %s %lu", est_skip_name(k), est_skip_count(r.est[m], (est_skip_t)k));
        fprintf(sum, ", refused %d\n", e.n_refused);
        /* what these data can identify at all, whatever the method */
        if (e.crb_m0 > 0.0)
            fprintf(sum,
                    "%-8s  bound (Cramer-Rao of its data, camera %.3g mm tau %.3g s) m0 %.2f kg, b0_B (%.1f %.1f "
                    "%.1f) mm; efficiency sigma/bound m0 %.2f, b0 %.2f %.2f %.2f\n",
                    est_method_name(m), ecfg[m].sigma_camera_m * 1e3, ecfg[m].tau_camera_s, e.crb_m0,
                    e.crb_b0_B[0] * 1e3, e.crb_b0_B[1] * 1e3, e.crb_b0_B[2] * 1e3, e.sigma_m0 / e.crb_m0,
                    e.sigma_b0_B[0] / e.crb_b0_B[0], e.sigma_b0_B[1] / e.crb_b0_B[1],
                    e.sigma_b0_B[2] / e.crb_b0_B[2]);
        else
            fprintf(sum, "%-8s  bound: none (no accepted solve)\n", est_method_name(m));
    }
    if (do_compare && compare(live ? "heard" : "in the log", r.logged, r.mine) != 0 && rc == 0)
        rc = 1;
    if (out && fclose(r.csv) != 0) {
        fprintf(stderr, PROG ": writing %s: %s\n", out, strerror(errno));
        rc = 2;
    }
    for (int m = 0; m < EST_NMETHODS; m++)
        est_destroy(r.est[m]);
    est_asm_destroy(r.as);
    g_array_free(r.mine, TRUE);
    g_array_free(r.logged, TRUE);
    return rc;
}
