/* The lockstep master's wait around one step (common/hil_master_loop.h). */
#include "common/hil_master_loop.h"

#include <time.h>

#include "common/hil_time.h"
#include "hil/hil_clock_tick_t.h"

int hil_master_loop_tick(hil_master_loop_t *l, int64_t seq, int64_t utime)
{
    l->seq = seq;
    l->utime = utime;
    const int rc = l->send(l->user, HIL_CLOCK_TICK_T_STATE_RUN);
    l->sent_at = l->step_start = hil_mono_us();
    return rc;
}

int hil_master_loop_wait(hil_master_loop_t *l)
{
    const int64_t resend = l->seq == 0 ? HIL_MASTER_LOOP_RESEND_START_US : HIL_MASTER_LOOP_RESEND_STEP_US;
    for (;;) {
        const int64_t wall = hil_mono_us();
        /* once per wall second, stamped with simulated time like a waiting
         * participant's (lcmtypes/heartbeat_t.lcm) */
        hil_node_heartbeat_idle(l->node, l->utime, 1000000);
        if (hil_node_should_stop(l->node))
            return HIL_MASTER_LOOP_STOPPED;
        if (l->complete(l->user))
            return HIL_MASTER_LOOP_DONE;
        if (wall - l->step_start >= l->timeout_us)
            return HIL_MASTER_LOOP_TIMEOUT;
        if (wall - l->sent_at >= resend) {
            if (l->seq > 0)
                l->resends++;
            if (l->send(l->user, HIL_CLOCK_TICK_T_STATE_RUN) != 0)
                return HIL_MASTER_LOOP_FAILED;
            l->sent_at = wall;
        }
        int64_t wake = l->sent_at + resend;
        if (l->step_start + l->timeout_us < wake)
            wake = l->step_start + l->timeout_us;
        const int64_t left_ms = (wake - hil_mono_us() + 999) / 1000;
        if (hil_node_handle(l->node, left_ms > 0 ? (int)left_ms : 0) < 0)
            return HIL_MASTER_LOOP_FAILED;
    }
}

void hil_master_loop_end(hil_master_loop_t *l, int8_t state)
{
    for (int i = 0; i < HIL_MASTER_LOOP_END_REPEATS; i++) {
        l->send(l->user, state);
        struct timespec ts = {0, 5 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}
