/* The end-of-run judge of hil-launch: from what the launcher knows at one
 * tick (the clock's end, crashed lockstep participants, heartbeats, wall
 * and simulated time), whether the run ends now, why (launch_end_t, whose
 * exit status is launch_exit_status()) and the detail for the console and
 * the manifest. Pure: no processes, no bus, no clock of its own. */
#pragma once

#include <stdint.h>

#include "launch/hil_set.h"
#include "launch/launch.h"

#ifdef __cplusplus
extern "C" {
#endif

/* lockstep: after a process's non-zero end, the time for the clock's
 * ABORT (or its own end) to be seen before the cause is judged */
#define LAUNCH_CRASH_JUDGE_US 300000

typedef struct launch_judge_proc {
    const hil_set_proc_t *p;
    launch_watch_t w; /* w.sim_now_s: the run's simulated time */
    int running, pending;
    int64_t crashed_at_us; /* lockstep participant: its non-zero end; 0: none */
    int status;            /* its last wait status */
} launch_judge_proc_t;

typedef struct launch_judge_in {
    int64_t now_us, t0_us; /* t0_us: the first spawn, 0 before it */
    unsigned mode;         /* HIL_SET_LOCKSTEP or HIL_SET_REALTIME */
    int until_done;
    double timeout_s;         /* --timeout (wall); 0: none */
    double duration_s;        /* realtime: wall seconds to run; 0: until stopped */
    const char *duration_arg; /* the {duration} given to the processes ("1e7": none) */
    double sim_s;             /* the clock's latest time; NAN before its first tick */
    int64_t clock_ended_us;   /* the clock's exit; 0: running or none */
    int clock_status;         /* its wait status */
    int clock_aborted;        /* a CLOCK tick with state ABORT was seen */
    launch_end_t pending;     /* lockstep --until done: the controller's verdict not acted on yet */
    double pending_sim_s;
    int n;
    const launch_judge_proc_t *procs;
} launch_judge_in_t;

/* The first rule that ends the run, in this order: the clock's end
 * (aborted, crashed, STOP at or before the duration), a crashed lockstep
 * participant, a process never ready or silent, --timeout, the realtime
 * duration, every process ended by itself. LAUNCH_END_NONE if none; else
 * *detail is set (g_free()). */
launch_end_t launch_judge(const launch_judge_in_t *in, char **detail);

/* "the controller reported CAPTURED at t=T s" (or ABORT); g_free(). */
char *launch_judge_verdict_detail(launch_end_t verdict, double t_s);

#ifdef __cplusplus
}
#endif
