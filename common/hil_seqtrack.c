/* Sequence tracking per sender (common/hil_seqtrack.h). */
#include "common/hil_seqtrack.h"

#include <string.h>

int64_t hil_seqtrack_allowed(int64_t elapsed_us)
{
    if (elapsed_us < 0)
        elapsed_us = 0;
    if (elapsed_us >= (HIL_SEQTRACK_JUMP_MAX - HIL_SEQTRACK_SLACK) / HIL_SEQTRACK_PER_US)
        return HIL_SEQTRACK_JUMP_MAX;
    return HIL_SEQTRACK_SLACK + elapsed_us * HIL_SEQTRACK_PER_US;
}

static hil_seqtrack_stream_t *find(hil_seqtrack_t *t, int64_t sender)
{
    for (int i = 0; i < HIL_SEQTRACK_SENDERS; i++)
        if (t->s[i].used && t->s[i].sender == sender)
            return &t->s[i];
    return NULL;
}

/* Is b within (a, a + max]? (no overflow for any a, b) */
static int ahead_by(int64_t a, int64_t b, int64_t max) { return b > a && (uint64_t)b - (uint64_t)a <= (uint64_t)max; }

/* Sender 0: the rule of before identity (see the header). */
static hil_reject_t legacy_verdict(hil_seqtrack_stream_t *s, int64_t seq)
{
    if (seq == s->last_seq)
        return HIL_REJECT_DUPLICATE;
    if (ahead_by(s->last_seq, seq, HIL_SEQTRACK_JUMP_MAX) || seq == 0) {
        s->have_cand = 0;
        return HIL_ACCEPT;
    }
    if (s->have_cand && ahead_by(s->cand_seq, seq, HIL_SEQTRACK_JUMP_MAX))
        s->cand_n++;
    else
        s->cand_n = 1;
    s->have_cand = 1;
    s->cand_seq = seq;
    if (s->cand_n >= HIL_SEQTRACK_CONFIRM) {
        s->have_cand = 0;
        return HIL_ACCEPT;
    }
    return seq < s->last_seq ? HIL_REJECT_REORDER : HIL_REJECT_SEQ_JUMP;
}

hil_reject_t hil_seqtrack_verdict(hil_seqtrack_t *t, int64_t sender, int64_t seq, int64_t recv_us)
{
    hil_seqtrack_stream_t *s = find(t, sender);
    if (!s || !s->have_seq)
        return HIL_ACCEPT; /* a new sender is a new stream */
    if (sender == 0)
        return legacy_verdict(s, seq);
    if (seq == s->last_seq)
        return HIL_REJECT_DUPLICATE;
    if (seq < s->last_seq)
        return HIL_REJECT_REORDER;
    return ahead_by(s->last_seq, seq, hil_seqtrack_allowed(recv_us - s->last_us)) ? HIL_ACCEPT : HIL_REJECT_SEQ_JUMP;
}

void hil_seqtrack_accepted(hil_seqtrack_t *t, int64_t sender, int64_t seq, int64_t recv_us)
{
    hil_seqtrack_stream_t *s = find(t, sender);
    if (!s) {
        /* a free slot, else the one that accepted least recently */
        s = &t->s[0];
        for (int i = 0; i < HIL_SEQTRACK_SENDERS; i++) {
            if (!t->s[i].used) {
                s = &t->s[i];
                break;
            }
            if (t->s[i].touched < s->touched)
                s = &t->s[i];
        }
        memset(s, 0, sizeof *s);
        s->used = 1;
        s->sender = sender;
    }
    s->have_seq = 1;
    s->last_seq = seq;
    s->last_us = recv_us;
    s->have_cand = 0;
    s->touched = ++t->accepts;
}
