/* Inflow control of one receiving channel (issue 20 item 3, floods): the
 * rate check of each source against the channel's declared rate and the
 * bound of the channel's receive queue, with the rule by which messages are
 * dropped and a count of each drop by channel, source and reason. The node
 * (common/hil_node.c) keeps one per channel whose rate a process declared
 * (hil_node_declare_rate()); this file holds the rule, no LCM.
 *
 * The rule (docs/OPERATIONS.md, "Floods"):
 * - Rate: each source of a channel declared at r Hz may deliver at most
 *   HIL_INFLOW_RATE_TOL x r messages per second sustained, and a burst of
 *   hil_inflow_burst(r) = ceil(r x HIL_INFLOW_BURST_S) + 1 messages (a token
 *   bucket of that depth, refilled at HIL_INFLOW_RATE_TOL x r per second of
 *   the receiver's clock). A message beyond it is dropped unseen, counted
 *   as HIL_REJECT_RATE against its source, and the source is flooding:
 *   every further message of it is dropped the same way until its bucket
 *   is full again (it kept within its allowance for a burst's worth of
 *   time), so that a flood gets no steady share of the channel (its fresh
 *   stamps would make the genuine source's frames look old). One source's
 *   flood costs no other source anything.
 * - Queue: what passed the rate check waits in the channel's queue for the
 *   handler, at most hil_inflow_burst(r) messages; when it is full the
 *   oldest waiting message is dropped, counted as HIL_REJECT_QUEUE against
 *   its source (the newest is the one a controller wants).
 * - Sources: at most HIL_INFLOW_SOURCES per channel are told apart; any
 *   further ones share one account (id HIL_INFLOW_OTHER), so that a spray
 *   of invented identities cannot grow memory or buy fresh allowances.
 *
 * A source is the message header's sender (an opaque uint64: the
 * publisher's identity, common/hil_msg.h; a flooder is a process of its
 * own, so a sender of its own, and a forged sender is one more source). */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A source may run this much faster than the declared rate, sustained: a
 * frame published late and the next on time come closer than one period,
 * never twice as often for long. */
#define HIL_INFLOW_RATE_TOL 2.0
/* s: the burst a source may deliver at once, in seconds of its declared
 * rate: a stall of up to the node's future-stamp tolerance
 * (HIL_NODE_FUTURE_TOLERANCE_US, 1 s) caught up in one go. */
#define HIL_INFLOW_BURST_S 1.0
#define HIL_INFLOW_SOURCES 8
#define HIL_INFLOW_OTHER UINT64_MAX

typedef struct hil_inflow_source {
    uint64_t id;
    double tokens;
    int64_t last_us; /* receiver's clock at the last refill */
    int64_t accepted, rate_drops, queue_drops;
    int flooding; /* beyond its allowance, not yet back within it */
} hil_inflow_source_t;

typedef struct hil_inflow {
    double rate_hz; /* declared */
    int burst;      /* bucket depth and queue bound: hil_inflow_burst(rate_hz) */
    int n_sources;
    hil_inflow_source_t src[HIL_INFLOW_SOURCES + 1]; /* the last: HIL_INFLOW_OTHER */
} hil_inflow_t;

/* The source of an encoded message of one of the project's types: its
 * header's sender (wire offset 32..40); 0 for any other buffer. */
uint64_t hil_inflow_sender(const void *data, uint32_t size);

/* ceil(rate_hz x HIL_INFLOW_BURST_S) + 1, at least 2. */
int hil_inflow_burst(double rate_hz);

/* Set up for a channel declared at rate_hz (> 0, finite). 0, or -1. */
int hil_inflow_init(hil_inflow_t *f, double rate_hz);

/* The account of source id (created on first sight; beyond
 * HIL_INFLOW_SOURCES: the shared one). Never NULL. */
hil_inflow_source_t *hil_inflow_source(hil_inflow_t *f, uint64_t id);

/* Rate check of one message from source id arriving at now_us (receiver's
 * clock, us): 1 admitted (counted accepted), 0 dropped (counted as a rate
 * drop). */
int hil_inflow_admit(hil_inflow_t *f, uint64_t id, int64_t now_us);

/* The oldest queued message of source id was dropped for a full queue:
 * count it (and take it back from accepted). */
void hil_inflow_queue_drop(hil_inflow_t *f, uint64_t id);

/* Dropped messages, both reasons, every source. */
int64_t hil_inflow_drops(const hil_inflow_t *f);

/* The receive queue: copies of admitted messages in arrival order, for
 * every channel of a node, each channel (key: its subscription) bounded by
 * its inflow's burst, oldest of that channel dropped first. */
typedef struct hil_inq_item {
    void *key;       /* the subscription */
    hil_inflow_t *f; /* its inflow */
    uint64_t source; /* the sender */
    char *channel;   /* owned */
    void *data;      /* owned */
    uint32_t size;
    int64_t recv_utime;
} hil_inq_item_t;

typedef struct hil_inq hil_inq_t;
hil_inq_t *hil_inq_new(void);
void hil_inq_free(hil_inq_t *q);
/* Queue a copy. When key already has f->burst messages queued, its oldest
 * is dropped first (hil_inflow_queue_drop() counts it): returns 1 then,
 * else 0. */
int hil_inq_push(hil_inq_t *q, void *key, hil_inflow_t *f, uint64_t source, const char *channel, const void *data,
                 uint32_t size, int64_t recv_utime);
/* The oldest queued message (the caller frees it with hil_inq_item_free()),
 * or NULL when empty. */
hil_inq_item_t *hil_inq_pop(hil_inq_t *q);
void hil_inq_item_free(hil_inq_item_t *it);
/* Drop every queued message of key, uncounted (its subscription ends). */
void hil_inq_forget(hil_inq_t *q, void *key);
int hil_inq_length(const hil_inq_t *q);

#ifdef __cplusplus
}
#endif
