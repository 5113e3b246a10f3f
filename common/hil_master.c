/* The lockstep master's logic (common/hil_master.h). */
#include "common/hil_master.h"

#include <string.h>

#include "common/hil_seqlist.h"

typedef struct participant {
    char *name;
    int64_t acked_seq; /* the last step it acked; -1: none yet */
    int64_t next_utime;
    int due; /* due at the current step */
} participant_t;

struct hil_master {
    participant_t *p;
    int n;
    int64_t step_us, max_step_us, duration_us;
    int64_t seq, utime;
    int n_acked, n_due;
    hil_seqlist_t *collect; /* what the acks of this step list as published */
    int n_fence;            /* the fence of the current tick (in collect's last take) */
    char *const *fence_ch;
    const int64_t *fence_seq;
};

hil_master_t *hil_master_create(char *const *names, int n, int64_t step_us, int64_t max_step_us, int64_t duration_us)
{
    if (n < 1 || step_us <= 0 || max_step_us < 0 || duration_us < 0)
        return NULL;
    for (int i = 0; i < n; i++)
        if (!names[i] || !*names[i])
            return NULL;
    hil_master_t *m = g_new0(hil_master_t, 1);
    m->p = g_new0(participant_t, n);
    m->n = n;
    for (int i = 0; i < n; i++) {
        m->p[i].name = g_strdup(names[i]);
        m->p[i].acked_seq = -1;
        m->p[i].due = 1; /* the join: everyone */
    }
    m->n_due = n;
    m->step_us = step_us;
    m->max_step_us = max_step_us;
    m->duration_us = duration_us;
    m->collect = hil_seqlist_create();
    return m;
}

void hil_master_destroy(hil_master_t *m)
{
    if (!m)
        return;
    for (int i = 0; i < m->n; i++)
        g_free(m->p[i].name);
    g_free(m->p);
    hil_seqlist_destroy(m->collect);
    g_free(m);
}

int hil_master_due(int64_t seq, int64_t utime, int64_t next_utime, int64_t last_ack_seq, int n_fence)
{
    if (seq == 0 || next_utime <= utime)
        return 1;
    if (next_utime >= HIL_MASTER_NEVER && n_fence > 0)
        return 1;
    return seq - last_ack_seq >= HIL_MASTER_ACK_WINDOW;
}

int64_t hil_master_seq(const hil_master_t *m) { return m->seq; }

int64_t hil_master_utime(const hil_master_t *m) { return m->utime; }

hil_reject_t hil_master_ack(hil_master_t *m, const hil_master_ack_t *a)
{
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
        if (p->due && p->acked_seq != m->seq) {
            p->acked_seq = m->seq;
            p->next_utime = a->next_utime;
            m->n_acked++;
            for (int k = 0; k < a->n_pub; k++)
                hil_seqlist_add(m->collect, a->pub_channel[k], a->pub_seq[k]);
        }
        return HIL_ACCEPT; /* a repeat, or not due (ignored, so that the run
                            * does not depend on when it arrived) */
    }
    return HIL_ACCEPT; /* not in the set (a monitor): ignored */
}

int hil_master_all_acked(const hil_master_t *m) { return m->n_acked == m->n_due; }

int hil_master_advance(hil_master_t *m)
{
    int64_t next = INT64_MAX;
    for (int i = 0; i < m->n; i++)
        if (m->p[i].next_utime < next)
            next = m->p[i].next_utime;
    if (m->max_step_us > 0 && next > m->utime + m->max_step_us)
        next = m->utime + m->max_step_us;
    /* round up to the quantum: next > utime, so at least one quantum on
     * (no overflow when nobody has work: next INT64_MAX) */
    if (next > INT64_MAX - m->step_us)
        next = INT64_MAX - m->step_us;
    next = (next + m->step_us - 1) / m->step_us * m->step_us;
    if (next <= m->utime && m->seq > 0)
        next = m->utime + m->step_us;
    /* the outputs of the step just completed become the next tick's fence */
    m->n_fence = hil_seqlist_take(m->collect, &m->fence_ch, &m->fence_seq);
    m->seq++;
    m->n_acked = 0;
    int run = next <= m->duration_us;
    m->utime = run ? next : m->duration_us;
    m->n_due = 0;
    for (int i = 0; i < m->n; i++) {
        participant_t *p = &m->p[i];
        p->due = run && hil_master_due(m->seq, m->utime, p->next_utime, p->acked_seq, m->n_fence);
        m->n_due += p->due;
    }
    return run;
}

void hil_master_set_step(hil_master_t *m, int64_t seq, int64_t utime, int n_fence)
{
    hil_seqlist_take(m->collect, &m->fence_ch, &m->fence_seq);
    m->n_fence = 0;
    m->seq = seq;
    m->utime = utime;
    m->n_acked = 0;
    m->n_due = 0;
    for (int i = 0; i < m->n; i++) {
        participant_t *p = &m->p[i];
        p->due = hil_master_due(seq, utime, p->next_utime, p->acked_seq, n_fence);
        m->n_due += p->due;
    }
}

int hil_master_fence(const hil_master_t *m, char *const **channels, const int64_t **seqs)
{
    *channels = m->fence_ch;
    *seqs = m->fence_seq;
    return m->n_fence;
}

int hil_master_n(const hil_master_t *m) { return m->n; }

const char *hil_master_name(const hil_master_t *m, int i) { return m->p[i].name; }

int hil_master_acked(const hil_master_t *m, int i) { return m->p[i].acked_seq == m->seq; }

int hil_master_is_due(const hil_master_t *m, int i) { return m->p[i].due; }

int hil_master_n_due(const hil_master_t *m) { return m->n_due; }

char *hil_master_missing(const hil_master_t *m)
{
    GString *s = g_string_new(NULL);
    for (int i = 0; i < m->n; i++)
        if (m->p[i].due && m->p[i].acked_seq != m->seq)
            g_string_append_printf(s, "%s%s", s->len ? ", " : "", m->p[i].name);
    return g_string_free(s, FALSE);
}
