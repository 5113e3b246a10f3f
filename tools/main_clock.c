/* hil-clock: the lockstep clock master (docs/LOCKSTEP.md). Advances
 * simulated time on CLOCK, waits on CLOCK_ACK for every named participant
 * before the next step, and jumps straight to the earliest time anyone has
 * work. Exit: 0 after --duration (or SIGINT/SIGTERM), 2 when a participant
 * missed --timeout (ABORT published), 1 on a usage or LCM error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/hil_node.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"

#define RESEND_START_US 100000 /* tick 0, until everyone has started */
#define RESEND_STEP_US 200000  /* later ticks with acks missing */
#define END_REPEATS 3          /* STOP / ABORT are sent this many times */

typedef struct participant {
    char *name;
    int64_t acked_seq; /* -1: none yet */
    int64_t next_utime;
} participant_t;

typedef struct master {
    hil_node_t *node;
    participant_t *p;
    int n;
    int64_t seq;
    int64_t utime;
    int n_acked;
    GHashTable *collect; /* channel -> int64 seq published in this step, from the acks */
    GPtrArray *fence_ch; /* the fence the next ticks carry (sorted channel names) */
    GArray *fence_seq;
} master_t;

static gint by_name(gconstpointer a, gconstpointer b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* The outputs of the step just completed become the next tick's fence. */
static void build_fence(master_t *m)
{
    g_ptr_array_set_size(m->fence_ch, 0);
    g_array_set_size(m->fence_seq, 0);
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, m->collect);
    while (g_hash_table_iter_next(&it, &k, &v))
        g_ptr_array_add(m->fence_ch, g_strdup(k));
    g_ptr_array_sort(m->fence_ch, by_name);
    for (guint i = 0; i < m->fence_ch->len; i++)
        g_array_append_val(m->fence_seq,
                           *(int64_t *)g_hash_table_lookup(m->collect, g_ptr_array_index(m->fence_ch, i)));
    g_hash_table_remove_all(m->collect);
}

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static hil_reject_t on_ack(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_clock_ack_t *a = msg;
    master_t *m = user;
    if (!a->name || a->n_pub < 0)
        return HIL_REJECT_DECODE;
    if (a->seq != m->seq)
        return HIL_ACCEPT; /* an old ack, or a resend's repeat: nothing to do */
    /* next_utime > utime, except at the join (seq 0), where work may be due at 0 */
    if (a->utime != m->utime || a->next_utime < a->utime || (a->seq > 0 && a->next_utime == a->utime))
        return HIL_REJECT_RANGE;
    for (int i = 0; i < m->n; i++) {
        participant_t *p = &m->p[i];
        if (strcmp(p->name, a->name) != 0)
            continue;
        if (p->acked_seq != m->seq) {
            p->acked_seq = m->seq;
            p->next_utime = a->next_utime;
            m->n_acked++;
            for (int k = 0; k < a->n_pub; k++) {
                int64_t *prev = g_hash_table_lookup(m->collect, a->pub_channel[k]);
                if (!prev) {
                    prev = g_new(int64_t, 1);
                    *prev = a->pub_seq[k];
                    g_hash_table_insert(m->collect, g_strdup(a->pub_channel[k]), prev);
                } else if (a->pub_seq[k] > *prev) {
                    *prev = a->pub_seq[k];
                }
            }
        }
        return HIL_ACCEPT;
    }
    return HIL_ACCEPT; /* not in the set (a monitor): ignored */
}

static int publish_tick(master_t *m, int8_t state)
{
    hil_clock_tick_t t = {.utime = m->utime,
                          .seq = m->seq,
                          .state = state,
                          .n_fence = (int16_t)m->fence_ch->len,
                          .fence_channel = (char **)m->fence_ch->pdata,
                          .fence_seq = (int64_t *)(void *)m->fence_seq->data};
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

int main(int argc, char **argv)
{
    g_autofree gchar *participants = NULL;
    g_autofree gchar *lcm_url = NULL;
    gint64 step_us = 1000, max_step_us = 0;
    gdouble duration_s = 10.0, timeout_s = 5.0;
    gboolean quiet = FALSE;
    GOptionEntry entries[] = {
        {"participants", 'p', 0, G_OPTION_ARG_STRING, &participants,
         "Comma-separated participant names (their node names); all must ack every step", "A,B,C"},
        {"step-us", 's', 0, G_OPTION_ARG_INT64, &step_us, "Time quantum in us; all times are multiples (default 1000)",
         "US"},
        {"max-step-us", 0, 0, G_OPTION_ARG_INT64, &max_step_us,
         "Never advance more than this in one step (0: no limit)", "US"},
        {"duration", 'd', 0, G_OPTION_ARG_DOUBLE, &duration_s, "Simulated seconds to run, then STOP (default 10)", "S"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &timeout_s, "Wall seconds to wait for a step's acks (default 5)", "S"},
        {"lcm-url", 'u', 0, G_OPTION_ARG_STRING, &lcm_url, "LCM URL (default: $LCM_DEFAULT_URL or LCM's)", "URL"},
        {"quiet", 'q', 0, G_OPTION_ARG_NONE, &quiet, "No summary line", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GError) err = NULL;
    g_autoptr(GOptionContext) ctx = g_option_context_new("- lockstep clock master of the HIL testbed");
    g_option_context_set_summary(ctx, "Publishes CLOCK ticks, waits for every participant's CLOCK_ACK, and advances "
                                      "simulated time to the earliest next_utime. Protocol: docs/LOCKSTEP.md.");
    g_option_context_add_main_entries(ctx, entries, NULL);
    if (!g_option_context_parse(ctx, &argc, &argv, &err)) {
        fprintf(stderr, "hil-clock: %s\n", err->message);
        return 1;
    }
    if (!participants || !*participants || step_us <= 0 || max_step_us < 0 || !(duration_s >= 0) || !(timeout_s > 0)) {
        fprintf(stderr, "hil-clock: need --participants, --step-us > 0, --duration >= 0, --timeout > 0 (see --help)\n");
        return 1;
    }
    if (argc > 1) {
        fprintf(stderr, "hil-clock: unexpected argument '%s' (see --help)\n", argv[1]);
        return 1;
    }

    master_t m = {0};
    g_auto(GStrv) names = g_strsplit(participants, ",", -1);
    m.n = (int)g_strv_length(names);
    g_autofree participant_t *p = g_new0(participant_t, m.n);
    m.p = p;
    g_autoptr(GHashTable) collect = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    g_autoptr(GPtrArray) fence_ch = g_ptr_array_new_with_free_func(g_free);
    g_autoptr(GArray) fence_seq = g_array_new(FALSE, FALSE, sizeof(int64_t));
    m.collect = collect;
    m.fence_ch = fence_ch;
    m.fence_seq = fence_seq;
    for (int i = 0; i < m.n; i++) {
        m.p[i].name = g_strstrip(names[i]);
        m.p[i].acked_seq = -1;
        if (!*m.p[i].name) {
            fprintf(stderr, "hil-clock: empty participant name in --participants\n");
            return 1;
        }
        for (int j = 0; j < i; j++)
            if (strcmp(m.p[j].name, m.p[i].name) == 0) {
                fprintf(stderr, "hil-clock: participant '%s' given twice in --participants\n", m.p[i].name);
                return 1;
            }
    }

    m.node = hil_node_create("hil-clock", lcm_url, &err);
    if (!m.node) {
        fprintf(stderr, "hil-clock: %s\n", err->message);
        return 1;
    }
    if (hil_node_subscribe_flags(m.node, "CLOCK_ACK", HIL_MSG(hil_clock_ack_t), HIL_SUB_NO_SEQ_CHECK, on_ack, &m) !=
        0) {
        fprintf(stderr, "hil-clock: cannot subscribe CLOCK_ACK\n");
        hil_node_destroy(m.node);
        return 1;
    }
    hil_node_set_state(m.node, HIL_HEARTBEAT_T_STATE_RUNNING, "lockstep master");

    /* inf (or beyond what int64 us hold): no end, no timeout */
    const int64_t duration_us = duration_s * 1e6 >= 9e18 ? INT64_MAX
                                                         : (int64_t)llround(duration_s * 1e6 / (double)step_us) * step_us;
    const int64_t timeout_us = timeout_s * 1e6 >= 9e18 ? INT64_MAX / 2 : (int64_t)llround(timeout_s * 1e6);
    const int64_t wall_start = mono_us();
    int64_t sent_at = wall_start, step_start = wall_start, join_end = wall_start;
    int status = 0;
    int64_t resends = 0; /* after the join: lost packets */
    m.seq = 0;
    m.utime = 0;
    publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);

    for (;;) {
        int64_t wall = mono_us();
        hil_node_heartbeat(m.node, hil_wall_utime(), 1000000);
        if (hil_node_should_stop(m.node)) {
            fprintf(stderr, "hil-clock: interrupted at step %" G_GINT64_FORMAT " (t=%.6f s): STOP\n", m.seq,
                    (double)m.utime * 1e-6);
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_STOP);
            break;
        }
        if (m.n_acked == m.n) {
            int64_t next = INT64_MAX;
            for (int i = 0; i < m.n; i++)
                if (m.p[i].next_utime < next)
                    next = m.p[i].next_utime;
            if (max_step_us > 0 && next > m.utime + max_step_us)
                next = m.utime + max_step_us;
            /* round up to the quantum: next > utime, so at least one quantum on */
            if (next > INT64_MAX - step_us)
                next = INT64_MAX - step_us;
            next = (next + step_us - 1) / step_us * step_us;
            if (next <= m.utime && m.seq > 0)
                next = m.utime + step_us;
            if (m.seq == 0)
                join_end = mono_us();
            build_fence(&m);
            m.seq++;
            m.n_acked = 0;
            if (next > duration_us) {
                m.utime = duration_us;
                publish_end(&m, HIL_CLOCK_TICK_T_STATE_STOP);
                break;
            }
            m.utime = next;
            publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);
            sent_at = step_start = mono_us();
            continue;
        }
        if (wall - step_start >= timeout_us) {
            GString *missing = g_string_new(NULL);
            for (int i = 0; i < m.n; i++)
                if (m.p[i].acked_seq != m.seq)
                    g_string_append_printf(missing, "%s%s", missing->len ? ", " : "", m.p[i].name);
            fprintf(stderr,
                    "hil-clock: ABORT: no ack within %.3g s for step %" G_GINT64_FORMAT " (t=%.6f s) from: %s\n",
                    timeout_s, m.seq, (double)m.utime * 1e-6, missing->str);
            g_string_free(missing, TRUE);
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_ABORT);
            status = 2;
            break;
        }
        int64_t resend = m.seq == 0 ? RESEND_START_US : RESEND_STEP_US;
        if (wall - sent_at >= resend) {
            if (m.seq > 0)
                resends++;
            publish_tick(&m, HIL_CLOCK_TICK_T_STATE_RUN);
            sent_at = wall;
        }
        int64_t wake = sent_at + resend;
        if (step_start + timeout_us < wake)
            wake = step_start + timeout_us;
        int64_t left_ms = (wake - mono_us() + 999) / 1000;
        if (hil_node_handle(m.node, left_ms > 0 ? (int)left_ms : 0) < 0) {
            fprintf(stderr, "hil-clock: LCM failure\n");
            publish_end(&m, HIL_CLOCK_TICK_T_STATE_ABORT);
            status = 1;
            break;
        }
    }

    /* ticks 1 .. seq-1 were work steps (0 is the join, seq the STOP/missing one) */
    int64_t steps = m.seq > 1 ? m.seq - 1 : 0;
    double wall_s = (double)(mono_us() - join_end) * 1e-6;
    if (!quiet)
        printf("hil-clock: %" G_GINT64_FORMAT " steps, sim %.6f s, wall %.3f s, real-time factor %.2f, %.0f steps/s, "
               "%" G_GINT64_FORMAT " resends\n",
               steps, (double)m.utime * 1e-6, wall_s, wall_s > 0 ? (double)m.utime * 1e-6 / wall_s : 0.0,
               wall_s > 0 ? (double)steps / wall_s : 0.0, resends);
    fflush(stdout);
    hil_node_destroy(m.node);
    return status;
}
