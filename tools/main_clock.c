/* hil-clock: the lockstep clock master (docs/LOCKSTEP.md). Advances
 * simulated time on CLOCK, waits on CLOCK_ACK for every named participant
 * due at the step (hil_master_due()) before the next step, and jumps straight to the earliest time anyone has
 * work; the protocol's logic is the core common/hil_master.h. Exit: 0
 * after --duration (or SIGINT/SIGTERM), 1 when a participant missed
 * --timeout (ABORT published) or LCM fails, 2 on a bad command line. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/hil_cli.h"
#include "common/hil_master.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "common/hil_time.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

#define RESEND_START_US 100000 /* tick 0, until everyone has started */
#define RESEND_STEP_US 200000  /* later ticks with acks missing */
#define END_REPEATS 3          /* STOP / ABORT are sent this many times */

typedef struct master {
    hil_node_t *node;
    hil_master_t *core;
    int64_t acks_heard; /* CLOCK_ACKs after the join, for the summary */
} master_t;

static hil_reject_t on_ack(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_clock_ack_t *a = msg;
    master_t *m = user;
    const hil_master_ack_t ack = {.name = a->name,
                                  .seq = a->seq,
                                  .utime = a->utime,
                                  .next_utime = a->next_utime,
                                  .n_pub = a->n_pub,
                                  .pub_channel = a->pub_channel,
                                  .pub_seq = a->pub_seq};
    if (a->seq > 0)
        m->acks_heard++;
    return hil_master_ack(m->core, &ack);
}

static int publish_tick(master_t *m, int8_t state)
{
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

static void publish_end(master_t *m, int8_t state)
{
    for (int i = 0; i < END_REPEATS; i++) {
        publish_tick(m, state);
        struct timespec ts = {0, 5 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

/* hil-clock's own options. */
typedef struct opts {
    gchar *participants;
    gint64 step_us, max_step_us;
    gdouble duration_s, timeout_s;
    gboolean quiet;
} opts_t;

int main(int argc, char **argv)
{
    opts_t o = {.step_us = 1000, .duration_s = 10.0, .timeout_s = 5.0};
    GOptionEntry entries[] = {
        {"participants", 'p', 0, G_OPTION_ARG_STRING, &o.participants,
         "Comma-separated participant names (their node names); each acks the steps it is due at "
         "(docs/LOCKSTEP.md)",
         "A,B,C"},
        {"step-us", 's', 0, G_OPTION_ARG_INT64, &o.step_us,
         "Time quantum in us; all times are multiples (default 1000)", "US"},
        {"max-step-us", 0, 0, G_OPTION_ARG_INT64, &o.max_step_us,
         "Never advance more than this in one step (0: no limit)", "US"},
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
    g_auto(GStrv) names = g_strsplit(o.participants, ",", -1);
    for (int i = 0; names[i]; i++) {
        if (!*g_strstrip(names[i])) {
            fprintf(stderr, "hil-clock: empty participant name in --participants\n");
            return HIL_EXIT_USAGE;
        }
        for (int j = 0; j < i; j++)
            if (strcmp(names[j], names[i]) == 0) {
                fprintf(stderr, "hil-clock: participant '%s' given twice in --participants\n", names[i]);
                return HIL_EXIT_USAGE;
            }
    }
    const int64_t step_us = o.step_us;
    /* inf (or beyond what int64 us hold): no end, no timeout */
    const int64_t duration_us = o.duration_s * 1e6 >= 9e18
                                    ? INT64_MAX
                                    : (int64_t)llround(o.duration_s * 1e6 / (double)step_us) * step_us;
    const int64_t timeout_us = o.timeout_s * 1e6 >= 9e18 ? INT64_MAX / 2 : (int64_t)llround(o.timeout_s * 1e6);
    master_t m = {0};
    m.core = hil_master_create(names, (int)g_strv_length(names), step_us, o.max_step_us, duration_us);
    if (!m.core) {
        fprintf(stderr, "hil-clock: --participants, --step-us or --duration out of range (see --help)\n");
        return HIL_EXIT_USAGE;
    }

    g_autoptr(GError) err = NULL;
    m.node = hil_node_create("hil-clock", cli.lcm_url, &err);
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

    const int64_t wall_start = hil_mono_us();
    int64_t sent_at = wall_start, step_start = wall_start, join_end = wall_start;
    int status = HIL_EXIT_OK;
    int64_t resends = 0; /* after the join: lost packets */
    publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);

    for (;;) {
        int64_t wall = hil_mono_us();
        int64_t seq = hil_master_seq(m.core);
        /* once per wall second, stamped with simulated time like a waiting
         * participant's (lcmtypes/heartbeat_t.lcm) */
        hil_node_heartbeat_idle(m.node, hil_master_utime(m.core), 1000000);
        if (hil_node_should_stop(m.node)) {
            fprintf(stderr, "hil-clock: interrupted at step %" G_GINT64_FORMAT " (t=%.6f s): STOP\n", seq,
                    (double)hil_master_utime(m.core) * 1e-6);
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_STOP);
            break;
        }
        if (hil_master_all_acked(m.core)) {
            if (seq == 0)
                join_end = hil_mono_us();
            if (!hil_master_advance(m.core)) {
                publish_end(&m, HIL_CLOCK_TICK_T_STATE_STOP);
                break;
            }
            publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);
            sent_at = step_start = hil_mono_us();
            continue;
        }
        if (wall - step_start >= timeout_us) {
            g_autofree char *missing = hil_master_missing(m.core);
            fprintf(stderr,
                    "hil-clock: ABORT: no ack within %.3g s for step %" G_GINT64_FORMAT " (t=%.6f s) from: %s\n",
                    o.timeout_s, seq, (double)hil_master_utime(m.core) * 1e-6, missing);
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_ABORT);
            status = HIL_EXIT_FAILURE;
            break;
        }
        int64_t resend = seq == 0 ? RESEND_START_US : RESEND_STEP_US;
        if (wall - sent_at >= resend) {
            if (seq > 0)
                resends++;
            publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);
            sent_at = wall;
        }
        int64_t wake = sent_at + resend;
        if (step_start + timeout_us < wake)
            wake = step_start + timeout_us;
        int64_t left_ms = (wake - hil_mono_us() + 999) / 1000;
        if (hil_node_handle(m.node, left_ms > 0 ? (int)left_ms : 0) < 0) {
            fprintf(stderr, "hil-clock: LCM failure\n");
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_ABORT);
            status = HIL_EXIT_FAILURE;
            break;
        }
    }

    /* ticks 1 .. seq-1 were work steps (0 is the join, seq the STOP/missing one) */
    int64_t seq = hil_master_seq(m.core);
    int64_t steps = seq > 1 ? seq - 1 : 0;
    double sim_s = (double)hil_master_utime(m.core) * 1e-6;
    double wall_s = (double)(hil_mono_us() - join_end) * 1e-6;
    if (!o.quiet)
        printf("hil-clock: %" G_GINT64_FORMAT " steps, sim %.6f s, wall %.3f s, real-time factor %.2f, %.0f steps/s, "
               "%" G_GINT64_FORMAT " resends, %.2f acks/step\n",
               steps, sim_s, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0, wall_s > 0 ? (double)steps / wall_s : 0.0,
               resends, steps > 0 ? (double)m.acks_heard / (double)steps : 0.0);
    fflush(stdout);
    hil_node_destroy(m.node);
    hil_master_destroy(m.core);
    return status;
}
