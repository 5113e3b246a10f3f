/* The lockstep master's logic (docs/LOCKSTEP.md, "Protocol" and "Fence"),
 * as a pure core: the participants' acks of the current step, the choice of
 * the next step's time, and the fence the next tick carries. No LCM, no
 * clock: tools/clock_app.c (hil-clock) feeds it the CLOCK_ACKs it hears
 * and publishes the ticks it describes; tests drive it directly.
 *
 *   hil_master_t *m = hil_master_create(names, n, step_us, max_step_us, duration_us);
 *   publish tick (seq 0, utime 0, no fence)
 *   on every ack:  hil_master_ack(m, &ack);
 *   when hil_master_all_acked(m):   (every participant due at this step acked)
 *       if (hil_master_advance(m)) publish RUN tick (seq, utime, fence)
 *       else                       publish STOP (seq, utime = duration, fence)
 *   hil_master_destroy(m);
 *
 * A master whose ticks are given (hil-replay: a log's) calls
 * hil_master_set_step() for each instead of hil_master_advance(). The loop
 * around either (send, resend, time-out, end) is common/hil_master_loop.h.
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_master hil_master_t;

/* next_utime of a participant with no work of its own (a recorder):
 * equal to HIL_CLOCK_NEVER (common/hil_clock.h). Such a follower is due at
 * every step whose tick carries a non-empty fence. */
#define HIL_MASTER_NEVER (INT64_MAX / 4)

/* A participant is due at least every HIL_MASTER_ACK_WINDOW steps, so that
 * the master never runs further ahead of it: what is queued for it (ticks,
 * inputs) stays well below LCM's per-subscription queue of 30. */
#define HIL_MASTER_ACK_WINDOW 8

/* The rule of who acks a step (docs/LOCKSTEP.md, "Protocol"), one function
 * for both sides: the master (which waits for exactly these acks) and the
 * participant (which sends an ack exactly then). A participant is due at
 * step seq (time utime, whose tick carries n_fence fence entries), given
 * next_utime and last_ack_seq from its last ack (-1: none), when
 *   seq == 0 (the join), or next_utime <= utime (it has work), or
 *   next_utime >= HIL_MASTER_NEVER and n_fence > 0 (a follower, outputs to
 *   take), or seq - last_ack_seq >= HIL_MASTER_ACK_WINDOW.
 * Returns 1 when due. */
int hil_master_due(int64_t seq, int64_t utime, int64_t next_utime, int64_t last_ack_seq, int n_fence);

/* One CLOCK_ACK's content (clock_ack_t). */
typedef struct hil_master_ack {
    const char *name;
    int64_t seq, utime, next_utime;
    int n_pub;
    char *const *pub_channel;
    const int64_t *pub_seq;
} hil_master_ack_t;

/* names: the n participants (copied). step_us > 0 the quantum,
 * max_step_us >= 0 (0: no cap), duration_us the last simulated time (a
 * multiple of step_us). At step 0 (the join), utime 0. NULL if n < 1,
 * step_us <= 0, max_step_us < 0, duration_us < 0 or a name is empty. The
 * caller must call hil_master_destroy(). */
hil_master_t *hil_master_create(char *const *names, int n, int64_t step_us, int64_t max_step_us, int64_t duration_us);
void hil_master_destroy(hil_master_t *m);

int64_t hil_master_seq(const hil_master_t *m);   /* the current step k */
int64_t hil_master_utime(const hil_master_t *m); /* its time t_k, us */

/* Take an ack. An ack of another step (old, or a resend's repeat), a
 * repeated ack, one from a participant not due at this step and one from a
 * name not in the set (a monitor) change nothing and return HIL_ACCEPT. An ack of this step whose utime differs or
 * whose next_utime is before utime (or equal after the join) is
 * HIL_REJECT_RANGE; a missing name or negative n_pub HIL_REJECT_DECODE. */
hil_reject_t hil_master_ack(hil_master_t *m, const hil_master_ack_t *ack);

/* 1 when every participant due at the current step has acked it. */
int hil_master_all_acked(const hil_master_t *m);

/* After all acks: seq + 1, the fence becomes what the acks of the step just
 * completed listed, and the time t_{k+1} = min of all participants' last
 * next_utime (due or not), capped at t_k + max_step_us, rounded up to the quantum, at
 * least t_k + quantum after the join. Returns 1 to run that step, or 0 when
 * it would pass the duration: then utime is the duration and the tick is
 * the STOP (carrying the last step's fence). */
int hil_master_advance(hil_master_t *m);

/* Instead of hil_master_advance(), for ticks given from elsewhere: step seq
 * at utime, whose tick carries n_fence fence entries, becomes the current
 * one; who is due at it follows hil_master_due(). What the acks listed is
 * dropped (the given tick has its own fence: hil_master_fence() returns 0). */
void hil_master_set_step(hil_master_t *m, int64_t seq, int64_t utime, int n_fence);

/* The fence the current tick carries: per channel, sorted by name, the
 * largest seq the acks of the step before listed. The arrays belong to m
 * and stay valid until the next hil_master_advance(). Returns the length. */
int hil_master_fence(const hil_master_t *m, char *const **channels, const int64_t **seqs);

/* Number of participants, the i-th name, whether it acked the current
 * step, whether it is due at it (hil_master_due()), how many are due. */
int hil_master_n(const hil_master_t *m);
const char *hil_master_name(const hil_master_t *m, int i);
int hil_master_acked(const hil_master_t *m, int i);
int hil_master_is_due(const hil_master_t *m, int i);
int hil_master_n_due(const hil_master_t *m);

/* "a, c": the participants due at the current step that have not acked it, or ""
 * (the caller must g_free() it). */
char *hil_master_missing(const hil_master_t *m);

#ifdef __cplusplus
}
#endif
