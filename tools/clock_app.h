/* The hil-clock process, the lockstep clock master (docs/LOCKSTEP.md):
 * advances simulated time on CLOCK, waits on CLOCK_ACK for every named
 * participant due at the step (hil_master_due()) before the next step, and
 * jumps straight to the earliest time anyone has work. The protocol's logic
 * is the pure core common/hil_master.h; this is its bus side (ticks out,
 * acks in, resends, the time-out, STOP and ABORT, the summary line).
 * tools/main_clock.c is its command line.
 *
 * The loop is its own, not common/hil_proc's: hil_proc runs participants
 * that follow a clock, and this is the clock. */
#pragma once

#include <glib.h>

#ifdef __cplusplus
extern "C" {
#endif

/* hil-clock's own options (the command line checked them). */
typedef struct clock_app_opts {
    gchar *participants; /* comma-separated node names, not empty */
    gint64 step_us;      /* > 0 */
    gint64 max_step_us;  /* >= 0, 0: no limit */
    gdouble duration_s;  /* >= 0; inf: no end */
    gdouble timeout_s;   /* > 0; inf: none */
    gboolean quiet;      /* no summary line */
} clock_app_opts_t;

/* Run the master on lcm_url (NULL: the default) until the duration, a
 * signal, a participant's time-out or an LCM failure. Returns the exit
 * status: 0 after the duration or on SIGINT/SIGTERM (STOP published); 1
 * when a participant missed the time-out (ABORT published) or LCM fails; 2
 * for an empty or repeated participant name, or values out of range
 * (messages start with "hil-clock: "). */
int clock_app_run(const clock_app_opts_t *o, const char *lcm_url);

#ifdef __cplusplus
}
#endif
