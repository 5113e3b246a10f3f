/* The process skeleton: what every testbed participant does around its
 * core, written once. A process main is its own wiring only:
 *
 *   static const hil_proc_sub_t subs[] = {
 *       {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), on_truth, 0},
 *       {NULL, NULL, NULL, 0},
 *   };
 *   int main(int argc, char **argv)
 *   {
 *       app_t a = {0};
 *       GOptionEntry entries[] = {{"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.cfg_path, ...}, {NULL}};
 *       const hil_proc_def_t def = {
 *           .cli = {.prog = "hil-gyro", .parameter = "- gyro emulator", .entries = entries,
 *                   .options = HIL_CLI_NODE | HIL_CLI_SEED, .seed_help = "..."},
 *           .subs = subs, .configure = configure, .step = step, .destroy = destroy,
 *       };
 *       return hil_proc_main(&def, &a, argc, argv);
 *   }
 *
 * hil_proc_main() runs, in this order, returning on the first failure:
 *   1. the command line (hil_cli.h: the process's entries and the common
 *      options); a bad one: one line, HIL_EXIT_USAGE;
 *   2. def->parsed(p, app, err): what the parse alone cannot check (ranges,
 *      combinations of options, the arguments after them: hil_proc_arg()),
 *      and a tool's one-shot job instead of the run (hil-controller
 *      --check-scenario, hil-estimate LOG). It returns HIL_PROC_CONTINUE, or
 *      the exit status to end with before any bus;
 *   3. def->configure(p, app, err): read config files (hil_proc_read_config()
 *      does load + read + finish), create the core. No bus yet;
 *   4. the node (hil_node.h), def->subs (user = app), def->connect(p, app,
 *      err) for subscriptions that depend on the command line, the clock
 *      (hil_clock.h) and a first HEARTBEAT ("up, signals handled");
 *   5. the loop: wait for the due time, call def->step(p, app, now), which
 *      does the work due at now, publishes, and returns the next due time;
 *      then HEARTBEAT (with the node's reject counts) at most every
 *      def->heartbeat_us. Without a step (a recorder) the process only
 *      follows the clock (HIL_CLOCK_NEVER) until STOP or a signal. A
 *      process driven by the bus rather than paced by a clock (a listener,
 *      hil-estimate --live) gives def->poll instead of step: no clock,
 *      handle what arrives, poll, until poll says its work is over;
 *   6. def->finish(p, app, status) with node and clock still up (a last
 *      word, a summary), a STOPPING heartbeat, then teardown of clock,
 *      node, def->destroy(app) and the option strings, on every path.
 *
 * Exit statuses, the same in every process (docs/OPERATIONS.md):
 * HIL_EXIT_OK on the clock's STOP, SIGINT/SIGTERM or a step's
 * HIL_PROC_DONE; HIL_EXIT_FAILURE on a run-time failure (LCM, a failed
 * publish, the clock's ABORT, hil_proc_fail()); HIL_EXIT_USAGE on a bad
 * command line or config; HIL_EXIT_SECOND_PUBLISHER once safe after a
 * second publisher on a command channel it receives. Messages on stderr start with the node name. */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_config.h"
#include "common/hil_node.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Exit statuses of every process. */
typedef enum hil_exit {
    HIL_EXIT_OK = 0,      /* clean end: STOP, SIGINT/SIGTERM, work done */
    HIL_EXIT_FAILURE = 1, /* run-time failure: LCM, publish, clock ABORT, write error */
    HIL_EXIT_USAGE = 2,   /* bad command line or config: nothing was run */
    /* a second publisher on a command channel this process receives
     * (hil_node_second_publisher()): the channel was closed, the process
     * reached its safe state, named the sender on stderr and in its last
     * heartbeat's detail, and ended */
    HIL_EXIT_SECOND_PUBLISHER = 10,
} hil_exit_t;

/* After a second publisher, the longest wall time the loop waits for the
 * process to report SAFE (its own watchdog on the closed channel) before it
 * ends anyway. */
#define HIL_PROC_SAFE_WAIT_US 2000000

/* def->step's return value for "my work is over": the loop ends, exit 0. */
#define HIL_PROC_DONE INT64_MIN
/* def->parsed's return value for "go on with the run" (any other value is
 * the exit status to end with). */
#define HIL_PROC_CONTINUE (-1)
/* def->poll mode: the longest wait for a message before poll is called. */
#define HIL_PROC_POLL_MS 100

typedef struct hil_proc hil_proc_t;

/* One typed subscription (hil_node_subscribe_flags()); the handler's user
 * pointer is the app given to hil_proc_main(). A table ends with a NULL
 * channel. */
typedef struct hil_proc_sub {
    const char *channel;
    const hil_msg_type_t *type;
    hil_handler_t handler;
    unsigned flags; /* HIL_SUB_* */
} hil_proc_sub_t;

typedef struct hil_proc_def {
    /* The command line: prog, parameter, summary, entries, options,
     * clock_short, clock_default, seed_help as in hil_cli.h (copied; the
     * filled-in fields are read with hil_proc_cli()). String and filename
     * entries must start NULL: the skeleton frees them at the end. */
    hil_cli_t cli;
    const hil_proc_sub_t *subs; /* or NULL */

    /* Each may be NULL. parsed returns HIL_PROC_CONTINUE, or the exit
     * status to end with: a one-shot job's (it printed what it had to say),
     * or HIL_EXIT_USAGE for a bad command line with *err set to the
     * message. configure and connect return 0, or an exit status
     * (HIL_EXIT_USAGE for a bad config, HIL_EXIT_FAILURE otherwise) with
     * *err set to the message. A message in *err is printed as
     * "NAME: message". */
    int (*parsed)(hil_proc_t *p, void *app, GError **err);
    int (*configure)(hil_proc_t *p, void *app, GError **err);
    int (*connect)(hil_proc_t *p, void *app, GError **err);
    /* Work due at now (the clock's time, us); publish with
     * hil_proc_publish(). Returns the next due time (> now, or == now for
     * more work at the same instant; HIL_CLOCK_NEVER: none) or
     * HIL_PROC_DONE. */
    int64_t (*step)(hil_proc_t *p, void *app, int64_t now);
    /* Instead of step, for a process driven by the bus, not paced by a
     * clock (it follows what arrives at whatever speed: hil-estimate
     * --live). No clock is created (--clock, if offered, is unused;
     * hil_proc_clock() is NULL, hil_proc_now() the wall clock); the loop
     * waits for messages up to HIL_PROC_POLL_MS, handles them, then calls
     * poll(p, app, now) with the wall clock's now (us), which returns 0 to
     * go on, or nonzero when the work is over (exit 0). SIGINT/SIGTERM and
     * a failure end it too; an LCM failure is HIL_EXIT_FAILURE. */
    int (*poll)(hil_proc_t *p, void *app, int64_t now);
    /* After the loop; returns the exit status (status, or another). */
    int (*finish)(hil_proc_t *p, void *app, int status);
    /* Always called once the command line was parsed (after parsed,
     * configure or connect, even if they ended the run or failed part way). */
    void (*destroy)(void *app);

    int64_t heartbeat_us; /* HEARTBEAT period; 0: 1 s */
} hil_proc_def_t;

/* Run the process (above) and return its exit status for main. */
int hil_proc_main(const hil_proc_def_t *def, void *app, int argc, char **argv);

/* The parsed command line (name, lcm_url, clock, seed). */
const hil_cli_t *hil_proc_cli(const hil_proc_t *p);
const char *hil_proc_name(const hil_proc_t *p);
/* The arguments left after the options (cli.max_positional at most): how
 * many, and the i-th (0-based; NULL past the last). */
int hil_proc_nargs(const hil_proc_t *p);
const char *hil_proc_arg(const hil_proc_t *p, int i);
/* From def->parsed or def->configure: create the node on url (copied)
 * instead of --lcm-url's (a listener that asks for a larger socket
 * buffer). NULL: $LCM_DEFAULT_URL, else LCM's default. */
void hil_proc_set_lcm_url(hil_proc_t *p, const char *url);
/* NULL before connect (during configure). */
hil_node_t *hil_proc_node(hil_proc_t *p);
hil_clock_t *hil_proc_clock(hil_proc_t *p);
/* The clock's now (us); 0 before the clock exists; with def->poll the
 * wall clock once the node exists. For handlers. */
int64_t hil_proc_now(const hil_proc_t *p);

/* Publish through the node. On failure prints "NAME: publish on CHANNEL
 * failed" and marks the run failed: the loop ends after this step and the
 * exit status is HIL_EXIT_FAILURE. Returns 0 or -1. */
#define HIL_PROC_PUBLISH(p, channel, T, msg) hil_proc_publish((p), (channel), HIL_MSG(T), (1 ? (msg) : (const T *)0))
int hil_proc_publish(hil_proc_t *p, const char *channel, const hil_msg_type_t *type, const void *msg);

/* A run-time failure found by the process: prints "NAME: message" and
 * ends the loop after this step with HIL_EXIT_FAILURE. */
void hil_proc_fail(hil_proc_t *p, const char *fmt, ...) G_GNUC_PRINTF(2, 3);

/* From def->parsed or def->configure: the process publishes channel at
 * most rate_hz (> 0, finite; from its config: the one line each producer
 * has). hil-X --print-rates (HIL_CLI_RATES, offered by every process of the
 * skeleton) prints them after configure, "CHANNEL HZ" a line, and ends
 * with 0 before any bus; hil-launch collects them into the set's
 * $HIL_RATES (common/hil_node.h), by which every receiver rate-checks
 * each source of the channel. A channel said twice keeps the higher. */
void hil_proc_publishes(hil_proc_t *p, const char *channel, double rate_hz);
/* Nonzero when the process only prints its rates (--print-rates): a
 * configure may skip what the run alone needs (a renderer, a worker). */
int hil_proc_rates_only(const hil_proc_t *p);

/* Load the config file at path, call read(cfg, out, err), then
 * hil_config_finish() (an unknown key is an error), and destroy it.
 * Returns 0, or -1 with *err set to the one-line message. */
int hil_proc_read_config(const char *path, int (*read)(hil_config_t *cfg, void *out, GError **err), void *out,
                         GError **err);

#ifdef __cplusplus
}
#endif
