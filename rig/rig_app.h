/* The hil-rig process around the rig core (rig/rig.h): PLANT_TRUTH and
 * RIG_RESET in; every 4 ms (the servo cycle, on its own grid) RIG_STATE out,
 * ROBOT_A_CMD, ROBOT_B_CMD, ROBOT_A_STATE and ROBOT_B_STATE every [servo]
 * robot_every cycles, RIG_FAULT on
 * a fault and on a reset. Used by rig/main_rig.c through the skeleton
 * (common/hil_proc.h).
 *
 * In real time it wakes once per cycle. In lockstep it wakes only at the
 * multiples of the truth period T (the scenario's [plant] truth_rate_hz)
 * and runs every cycle due by then, in order, each published stamped with
 * its own cycle time: the PLANT_TRUTH samples are queued by stamp and each
 * cycle c gets exactly those stamped before c, as a rig woken at every
 * cycle would (docs/RIG.md, "Lockstep waking"). --per-cycle wakes every
 * cycle in lockstep too (the reference).
 *
 * The one-shot tools are no participants and run without the skeleton's
 * node, clock and loop: --reset (one RIG_RESET on the bus) and the offline
 * runs --script and --log (no bus), with --draw. rig_app_parsed() decides. */
#pragma once

#include "common/hil_proc.h"
#include "common/hil_valid.h"
#include "rig/rig.h"
#include "rig/rsi.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rig_app {
    /* the command line; strings NULL until given (the skeleton frees them) */
    gchar *rig_path;      /* --config, NULL: config/rig/rig.ini */
    gchar *robot_path;    /* --robot, NULL: config/rig/kr16.ini */
    gchar *frames_path;   /* --frames, NULL: config/frames.ini */
    gchar *scenario_path; /* --scenario, NULL: config/scenario/paper.ini */
    gchar *log_path;      /* --log: offline over a log's PLANT_TRUTH */
    gchar *draw_path;     /* --draw: offline picture */
    gchar *draw_times;    /* --draw-times, NULL: 0,40,80 */
    gchar *rsi_path;      /* --rsi: serve both robots over RSI (real time; rig/rsi.h) */
    gboolean script, reset;
    gboolean per_cycle; /* --per-cycle: lockstep wakes every cycle */
    gdouble script_s;

    double times[8]; /* --draw-times, parsed */
    int ntimes;
    rig_config_t cfg;
    rig_t *rig;
    int64_t cyc; /* us, the servo cycle */

    /* live */
    hil_proc_t *proc;
    int reset_requested;
    int started;
    int64_t next; /* us, the cycle's grid time */
    int64_t seq, fault_seq;
    int64_t robot_seq; /* ROBOT_* messages published (every [servo] robot_every cycles) */
    int latched, latched_robot;

    /* lockstep, batched (not --per-cycle): the wakes and the truth queue */
    int batched;
    int64_t wake_period; /* us, T: the wakes are its multiples; 0: every cycle */
    GArray *queue;       /* rig_app_truth_t by arrival (= stamp) order, not yet given to the core */
    int64_t queue_full;  /* truths dropped on a full queue */

    /* RSI (--rsi): the robots are real (or hil-rsi-robot) and report their axes */
    rig_rsi_config_t rsi;
    rig_rsi_server_t *rsi_srv;
    rig_rsi_link_t rsi_link[2];
    int64_t rsi_foreign_told[2]; /* refused packets already reported */
} rig_app_t;

/* A queued PLANT_TRUTH: given to the core before the first cycle after at. */
typedef struct rig_app_truth {
    int64_t at; /* us: its stamp, or (a stamp not older than its delivery) the delivery step - 1 */
    rig_truth_t tr;
} rig_app_truth_t;

/* Most queued truths (one or two per wake with the plant at its scenario's
 * rate; more only when hil-plant and hil-rig were given different rates). */
#define RIG_APP_QUEUE_MAX 4096
/* hil-rig --log: exit status of a damaged log (the margins cover what was read) */
#define RIG_EXIT_DAMAGED 3
/* Most cycles per lockstep wake: a consumer gets a wake's messages in one
 * step, and LCM 1.3.1 drops beyond a subscription's queue (30 by default). */
#define RIG_APP_BATCH_MAX 8

/* hil-rig --help's summary. */
extern const char rig_app_summary[];

/* Checks of the inputs: HIL_ACCEPT or the reason. */
hil_reject_t rig_app_check_truth(rig_truth_reject_t r);
hil_reject_t rig_app_check_reset(int32_t code);

/* hil_proc_def_t callbacks and the handlers; app is a rig_app_t.
 * parsed: with --reset, --script or --log, the one-shot tool (its exit
 * status); else HIL_PROC_CONTINUE and the process is a participant. */
int rig_app_parsed(hil_proc_t *p, void *app, GError **err);
int rig_app_configure(hil_proc_t *p, void *app, GError **err);
hil_reject_t rig_app_on_truth(const void *msg, int64_t recv_utime, void *app);
hil_reject_t rig_app_on_reset(const void *msg, int64_t recv_utime, void *app);
int64_t rig_app_step(hil_proc_t *p, void *app, int64_t now);
int rig_app_finish(hil_proc_t *p, void *app, int status);
void rig_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
