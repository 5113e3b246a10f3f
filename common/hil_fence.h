/* The lockstep fence of the node (docs/LOCKSTEP.md, "Fence"): private to
 * the clock library (common/hil_clock.c) and the node's own tests; process
 * code never calls it. Implemented in common/hil_node.c.
 *
 * Once enabled, a message of a project type is delivered only when a tick's
 * fence has allowed its channel up to its seq; until then it is held back
 * (copied) in arrival order. Held two ticks past the first tick that could
 * allow it, it is dropped as stale (it does not come from the lockstep
 * set). CLOCK, CLOCK_ACK and HEARTBEAT are exempt. */
#pragma once

#include <stdint.h>

#include "common/hil_node.h"

#ifdef __cplusplus
extern "C" {
#endif

void hil_node_fence_enable(hil_node_t *node);
/* The clock heard tick tick_seq (in on_tick, before applying it): a message
 * held back from now on may be allowed by tick tick_seq + 2 at the latest
 * and is dropped as stale from tick tick_seq + 3 on (without a heard tick: two
 * ticks after the next hil_node_fence_allow()). */
void hil_node_fence_heard(hil_node_t *node, int64_t tick_seq);
/* How many channels this node has published on since the last take. */
int hil_node_fence_n_published(const hil_node_t *node);
/* What this node published since the last call (CLOCK_ACK excepted): per
 * channel, sorted by name, the seq of its last message. The arrays belong
 * to node and stay valid until the next call. Returns their length. */
int hil_node_fence_take_published(hil_node_t *node, char ***channels, int64_t **seqs);
/* Allow channels up to seqs (cumulative) and deliver, in arrival order, the
 * held-back messages that are now allowed; tick_seq dates the rest. */
void hil_node_fence_allow(hil_node_t *node, int n, char *const *channels, const int64_t *seqs, int64_t tick_seq);
/* 1 when, on every listed channel this node subscribes, the message with
 * the listed seq (or a later one) has been delivered; else 0 and *missing
 * names the first channel still missing (may be NULL). */
int hil_node_fence_satisfied(const hil_node_t *node, int n, char *const *channels, const int64_t *seqs,
                             const char **missing);

#ifdef __cplusplus
}
#endif
