/* Sequence tracking per sender (docs/ARCHITECTURE.md, "Identity"): what a
 * typed subscription (common/hil_node.h) makes of a message's seq, given
 * who sent it. Identity first, then order: each sender (the header's
 * sender id) is a stream of its own, so a forged sender's seq never
 * advances or blocks the genuine sender's, and a producer that restarts is
 * a new sender (a new random half), a new stream.
 *
 * Within one identified stream (sender != 0) the order is strict: a seq
 * equal to the last accepted is a duplicate, below it a reorder, and one
 * further ahead than the time since the last accepted allows
 * (hil_seqtrack_allowed()) a seq jump; none of them moves the stream, so a
 * message far ahead never makes the sender's later genuine ones
 * duplicates. Sender 0 (bytes not published by a node: a test's or an old
 * tool's raw encoding) keeps the rule of before identity: forward within
 * HIL_SEQTRACK_JUMP_MAX, seq 0 a restart at once, any other new sequence
 * after HIL_SEQTRACK_CONFIRM consecutive messages continue it.
 *
 * Bounded: HIL_SEQTRACK_SENDERS streams; a new sender beyond them replaces
 * the one that accepted least recently. Pure C, no LCM, no allocation. */
#pragma once

#include <stdint.h>

#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A forward gap larger than this is never believed from one message. */
#define HIL_SEQTRACK_JUMP_MAX (INT64_C(1) << 20)
/* Sender 0: a new sequence is adopted after this many consecutive messages. */
#define HIL_SEQTRACK_CONFIRM 3
/* Identified senders: the most messages one sender can have published on
 * one channel per microsecond. One per microsecond is above what LCM's UDP
 * transport carries (about 10^5 datagrams a second on loopback), so lost
 * packets never look like a jump; a gap beyond it since the last accepted
 * message is not the sender's own sequence. */
#define HIL_SEQTRACK_PER_US 1
/* ... plus this many, for a first gap of lost packets and clock grain. */
#define HIL_SEQTRACK_SLACK 64
#define HIL_SEQTRACK_SENDERS 16

typedef struct hil_seqtrack_stream {
    int64_t sender;
    int used;     /* this slot holds a stream */
    int have_seq; /* accepted one */
    int64_t last_seq;
    int64_t last_us; /* receive time of the last accepted (us) */
    int64_t touched; /* the tracker's accept count when last accepted (eviction order) */
    int have_cand;   /* sender 0: a new sequence seen, not yet confirmed */
    int64_t cand_seq;
    int cand_n;
} hil_seqtrack_stream_t;

typedef struct hil_seqtrack {
    hil_seqtrack_stream_t s[HIL_SEQTRACK_SENDERS];
    int64_t accepts;
} hil_seqtrack_t;

/* The largest forward gap believed from an identified sender elapsed_us
 * after its last accepted message (HIL_SEQTRACK_SLACK + elapsed *
 * HIL_SEQTRACK_PER_US, at most HIL_SEQTRACK_JUMP_MAX). */
int64_t hil_seqtrack_allowed(int64_t elapsed_us);

/* The verdict on seq from sender received at recv_us: HIL_ACCEPT or
 * HIL_REJECT_DUPLICATE, _REORDER, _SEQ_JUMP. Changes nothing but a sender
 * 0's candidate sequence; call hil_seqtrack_accepted() once the message
 * is taken (the handler accepted it). */
hil_reject_t hil_seqtrack_verdict(hil_seqtrack_t *t, int64_t sender, int64_t seq, int64_t recv_us);
void hil_seqtrack_accepted(hil_seqtrack_t *t, int64_t sender, int64_t seq, int64_t recv_us);

#ifdef __cplusplus
}
#endif
