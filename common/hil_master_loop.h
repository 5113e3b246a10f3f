/* The lockstep master's wait around one step (docs/LOCKSTEP.md,
 * "Protocol"), shared by the two masters: hil-clock (tools/clock_app.c,
 * ticks from the schedule of common/hil_master.h) and hil-replay
 * (tools/replay.c, the ticks a log recorded). The caller owns the tick's
 * content and says when a step is complete; the loop sends the tick, resends
 * it while the step is incomplete (after RESEND_START_US at the join, tick 0,
 * RESEND_STEP_US later), handles what arrives, sends the idle heartbeat,
 * times out, and sends the end (STOP or ABORT) END_REPEATS times 5 ms apart.
 *
 *   hil_master_loop_t l = {.node = node, .timeout_us = t, .send = send, .complete = complete, .user = app};
 *   hil_master_loop_tick(&l, seq, utime);      the step's tick: send(app, RUN)
 *   switch (hil_master_loop_wait(&l)) { ... }  until complete(app), signal, time-out or LCM failure
 *   hil_master_loop_end(&l, HIL_CLOCK_TICK_T_STATE_STOP);
 *
 * Not a mode of common/hil_proc.h: that loop is a participant's (it follows
 * a clock and acks), and hil-replay's wait sits inside its reading of the
 * log, which def->poll's inverted control would have to turn inside out. */
#pragma once

#include <stdint.h>

#include "common/hil_master.h"
#include "common/hil_node.h"
#include "hil/hil_clock_ack_t.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A CLOCK_ACK as hil_master_ack() takes it (its arrays borrowed from a). */
static inline hil_master_ack_t hil_master_ack_of(const hil_clock_ack_t *a)
{
    const hil_master_ack_t ack = {.name = a->name,
                                  .seq = a->seq,
                                  .utime = a->utime,
                                  .next_utime = a->next_utime,
                                  .n_pub = a->n_pub,
                                  .pub_channel = a->pub_channel,
                                  .pub_seq = a->pub_seq};
    return ack;
}

#define HIL_MASTER_LOOP_RESEND_START_US 100000 /* tick 0, until every participant has started */
#define HIL_MASTER_LOOP_RESEND_STEP_US 200000  /* later ticks whose acks are missing */
#define HIL_MASTER_LOOP_END_REPEATS 3          /* STOP / ABORT are sent this many times, 5 ms apart */

typedef struct hil_master_loop {
    hil_node_t *node;
    int64_t timeout_us; /* a step's longest wait */
    /* Publish the current tick on CLOCK with state (a HIL_CLOCK_TICK_T_STATE_*:
     * RUN for the step's tick and its resends, STOP or ABORT for the end).
     * 0, or -1 on failure. */
    int (*send)(void *user, int8_t state);
    /* 1 when the current step is complete (its acks, and whatever else the
     * caller waits for, are in). */
    int (*complete)(void *user);
    void *user;
    /* kept by the loop */
    int64_t seq, utime;          /* the current step (seq 0: the join) */
    int64_t step_start, sent_at; /* wall time, us */
    int64_t resends;             /* resends after the join (lost packets) */
} hil_master_loop_t;

/* hil_master_loop_wait()'s results. */
enum {
    HIL_MASTER_LOOP_DONE = 0, /* complete() said so */
    HIL_MASTER_LOOP_STOPPED,  /* a signal (hil_node_should_stop()) */
    HIL_MASTER_LOOP_TIMEOUT,  /* incomplete after timeout_us */
    HIL_MASTER_LOOP_FAILED,   /* LCM failure, or a resend failed */
};

/* Step seq at utime begins: send its tick (RUN) and start its wait.
 * send's result. */
int hil_master_loop_tick(hil_master_loop_t *l, int64_t seq, int64_t utime);

/* Wait for the current step: every round the idle heartbeat (once per wall
 * second, stamped utime), then a signal, then complete(), then the
 * time-out are checked; the tick is resent when due; what arrives is
 * handled until the next resend or the time-out. One of the results above;
 * nothing is said on stderr. */
int hil_master_loop_wait(hil_master_loop_t *l);

/* The end: send(state) END_REPEATS times, 5 ms apart. */
void hil_master_loop_end(hil_master_loop_t *l, int8_t state);

#ifdef __cplusplus
}
#endif
