/* The hil-clock process (tools/clock_app.h). */
#include "tools/clock_app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_master.h"
#include "common/hil_master_loop.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "common/hil_time.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

typedef struct master {
    hil_node_t *node;
    hil_master_t *core;
    hil_master_loop_t loop;
    int64_t acks_heard; /* CLOCK_ACKs after the join, for the summary */
    int64_t join_end;   /* wall time, us: the summary counts from here */
} master_t;

static hil_reject_t on_ack(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_clock_ack_t *a = msg;
    master_t *m = user;
    const hil_master_ack_t ack = hil_master_ack_of(a);
    if (a->seq > 0)
        m->acks_heard++;
    return hil_master_ack(m->core, &ack);
}

static int publish_tick(void *user, int8_t state)
{
    master_t *m = user;
    char *const *ch;
    const int64_t *seq;
    int n = hil_master_fence(m->core, &ch, &seq);
    hil_clock_tick_t t = {.utime = hil_master_utime(m->core),
                          .seq = hil_master_seq(m->core),
                          .state = state,
                          .n_fence = (int16_t)n,
                          .fence_channel = (char **)ch,
                          .fence_seq = (int64_t *)seq};
    return HIL_PUBLISH(m->node, "CLOCK", hil_clock_tick_t, &t);
}

static int all_acked(void *user) { return hil_master_all_acked(((master_t *)user)->core); }

/* Every name of the comma-separated list once and not empty: the names
 * (the caller must g_strfreev() them), or NULL (said on stderr). */
static gchar **split_names(const char *list)
{
    gchar **names = g_strsplit(list, ",", -1);
    for (int i = 0; names[i]; i++) {
        if (!*g_strstrip(names[i])) {
            fprintf(stderr, "hil-clock: empty participant name in --participants\n");
            g_strfreev(names);
            return NULL;
        }
        for (int j = 0; j < i; j++)
            if (strcmp(names[j], names[i]) == 0) {
                fprintf(stderr, "hil-clock: participant '%s' given twice in --participants\n", names[i]);
                g_strfreev(names);
                return NULL;
            }
    }
    return names;
}

/* Tick, wait for the acks (resending), advance, until the end. The exit
 * status. */
static int run_loop(master_t *m, const clock_app_opts_t *o)
{
    hil_master_loop_t *l = &m->loop;
    m->join_end = hil_mono_us();
    hil_master_loop_tick(l, 0, 0);
    for (;;) {
        const int64_t seq = hil_master_seq(m->core);
        switch (hil_master_loop_wait(l)) {
        case HIL_MASTER_LOOP_STOPPED:
            fprintf(stderr, "hil-clock: interrupted at step %" G_GINT64_FORMAT " (t=%.6f s): STOP\n", seq,
                    (double)hil_master_utime(m->core) * 1e-6);
            hil_master_loop_end(l, HIL_CLOCK_TICK_T_STATE_STOP);
            return HIL_EXIT_OK;
        case HIL_MASTER_LOOP_TIMEOUT: {
            g_autofree char *missing = hil_master_missing(m->core);
            fprintf(stderr,
                    "hil-clock: ABORT: no ack within %.3g s for step %" G_GINT64_FORMAT " (t=%.6f s) from: %s\n",
                    o->timeout_s, seq, (double)hil_master_utime(m->core) * 1e-6, missing);
            hil_master_loop_end(l, HIL_CLOCK_TICK_T_STATE_ABORT);
            return HIL_EXIT_FAILURE;
        }
        case HIL_MASTER_LOOP_FAILED:
            fprintf(stderr, "hil-clock: LCM failure\n");
            hil_master_loop_end(l, HIL_CLOCK_TICK_T_STATE_ABORT);
            return HIL_EXIT_FAILURE;
        default: break; /* HIL_MASTER_LOOP_DONE: the step is complete */
        }
        if (seq == 0)
            m->join_end = hil_mono_us();
        if (!hil_master_advance(m->core)) {
            hil_master_loop_end(l, HIL_CLOCK_TICK_T_STATE_STOP);
            return HIL_EXIT_OK;
        }
        hil_master_loop_tick(l, hil_master_seq(m->core), hil_master_utime(m->core));
    }
}

int clock_app_run(const clock_app_opts_t *o, const char *lcm_url)
{
    g_auto(GStrv) names = split_names(o->participants);
    if (!names)
        return HIL_EXIT_USAGE;
    const int64_t step_us = o->step_us;
    /* inf (or beyond what int64 us hold): no end, no timeout */
    const int64_t duration_us =
        o->duration_s * 1e6 >= 9e18 ? INT64_MAX : (int64_t)llround(o->duration_s * 1e6 / (double)step_us) * step_us;
    const int64_t timeout_us = o->timeout_s * 1e6 >= 9e18 ? INT64_MAX / 2 : (int64_t)llround(o->timeout_s * 1e6);
    master_t m = {0};
    m.core = hil_master_create(names, (int)g_strv_length(names), step_us, o->max_step_us, duration_us);
    if (!m.core) {
        fprintf(stderr, "hil-clock: --participants, --step-us or --duration out of range (see --help)\n");
        return HIL_EXIT_USAGE;
    }

    g_autoptr(GError) err = NULL;
    m.node = hil_node_create("hil-clock", lcm_url, &err);
    if (!m.node) {
        fprintf(stderr, "hil-clock: %s\n", err->message);
        hil_master_destroy(m.core);
        return hil_node_error_exit(err);
    }
    if (hil_node_subscribe_flags(m.node, "CLOCK_ACK", HIL_MSG(hil_clock_ack_t), HIL_SUB_NO_SEQ_CHECK, on_ack, &m) !=
        0) {
        fprintf(stderr, "hil-clock: cannot subscribe CLOCK_ACK\n");
        hil_node_destroy(m.node);
        hil_master_destroy(m.core);
        return hil_node_error_exit(err);
    }
    hil_node_set_state(m.node, HIL_HEARTBEAT_T_STATE_RUNNING, "lockstep master");
    m.loop = (hil_master_loop_t){
        .node = m.node, .timeout_us = timeout_us, .send = publish_tick, .complete = all_acked, .user = &m};

    const int status = run_loop(&m, o);

    /* ticks 1 .. seq-1 were work steps (0 is the join, seq the STOP/missing one) */
    int64_t seq = hil_master_seq(m.core);
    int64_t steps = seq > 1 ? seq - 1 : 0;
    double sim_s = (double)hil_master_utime(m.core) * 1e-6;
    double wall_s = (double)(hil_mono_us() - m.join_end) * 1e-6;
    if (!o->quiet)
        printf("hil-clock: %" G_GINT64_FORMAT " steps, sim %.6f s, wall %.3f s, real-time factor %.2f, %.0f steps/s, "
               "%" G_GINT64_FORMAT " resends, %.2f acks/step\n",
               steps, sim_s, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0, wall_s > 0 ? (double)steps / wall_s : 0.0,
               m.loop.resends, steps > 0 ? (double)m.acks_heard / (double)steps : 0.0);
    fflush(stdout);
    hil_node_destroy(m.node);
    hil_master_destroy(m.core);
    return status;
}
