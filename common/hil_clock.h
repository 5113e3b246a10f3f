/* Time for every process, written once for both clock modes
 * (docs/ARCHITECTURE.md, "Clocks"):
 *
 *  - real time: now is the wall clock (CLOCK_MONOTONIC based, in us since
 *    the process's first call, offset to the Unix epoch); waiting sleeps
 *    while handling LCM.
 *  - lockstep: now is the utime of the last CLOCK tick from hil-clock;
 *    waiting acknowledges the current tick (outputs of this step are
 *    published by then) and handles LCM until a tick at or past the
 *    deadline arrives. Ticks before the deadline are acknowledged at once.
 *    Tick 0 is the join barrier: it is acknowledged without returning, so
 *    make every subscription before the first hil_clock_wait(). Protocol:
 *    docs/LOCKSTEP.md.
 *
 * The loop of every process:
 *
 *   int64_t next = hil_clock_now(clk);
 *   while (hil_clock_wait(clk, next) == 0) {   // 0: time reached
 *       int64_t now = hil_clock_now(clk);
 *       ... work due at now, publish ...
 *       next += period;  (on the grid, so that real time does not drift;
 *                         or the next due time of several activities)
 *   }
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_node.h"

#ifdef __cplusplus
extern "C" {
#endif

/* s: a lockstep run goes on this long in simulated time past the
 * controller's verdict (CAPTURED or ABORT) before the launcher stops it
 * (every message of the verdict's step has passed the recorder's fence by
 * then); the report takes its headline figures at the verdict and this
 * long after it, so that the same run repeats them to the last digit. */
#define HIL_VERDICT_AFTER_S 0.1

typedef enum hil_clock_mode {
    HIL_CLOCK_REALTIME = 0,
    HIL_CLOCK_LOCKSTEP = 1,
} hil_clock_mode_t;

/* hil_clock_wait() results. */
#define HIL_CLOCK_OK 0
#define HIL_CLOCK_STOP 1 /* SIGINT/SIGTERM, the master's orderly STOP, or a fenced input closed on a second publisher */
#define HIL_CLOCK_ABORT (-1) /* the master aborted, or an LCM failure */

/* A deadline for a participant with no work of its own (a recorder, a
 * monitor): it acknowledges every step and never holds time back. */
#define HIL_CLOCK_NEVER (INT64_MAX / 4)

typedef struct hil_clock hil_clock_t;

/* Create the clock for node. In lockstep the participant's name for the
 * master is hil_node_name(node). The caller must call hil_clock_destroy(). */
hil_clock_t *hil_clock_create(hil_node_t *node, hil_clock_mode_t mode, GError **err);
void hil_clock_destroy(hil_clock_t *clk);

hil_clock_mode_t hil_clock_mode(const hil_clock_t *clk);

/* Current time, us. In lockstep, 0 until the first tick arrives. */
int64_t hil_clock_now(const hil_clock_t *clk);

/* Wait until now >= deadline_utime, handling LCM meanwhile (see above).
 * Returns HIL_CLOCK_OK, HIL_CLOCK_STOP or HIL_CLOCK_ABORT. */
int hil_clock_wait(hil_clock_t *clk, int64_t deadline_utime);

/* Count cpu_us (us of CPU time) as the process's work in the
 * HIL_CLOCK_STATS line (docs/LOCKSTEP.md, "Cost"). The clock measures the
 * CPU of the thread that calls hil_clock_wait() (the one that created the
 * clock) itself; a thread that computes for the process meanwhile (a
 * worker) reports its own CPU through this, or it counts as neither work
 * nor wait. Thread-safe; only before hil_clock_destroy(), which writes the
 * line. */
void hil_clock_add_work_cpu(hil_clock_t *clk, int64_t cpu_us);

/* Parse "realtime" or "lockstep". Returns 0 or -1. */
int hil_clock_mode_parse(const char *s, hil_clock_mode_t *mode);

#ifdef __cplusplus
}
#endif
