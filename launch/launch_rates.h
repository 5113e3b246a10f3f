/* The set's rates (docs/OPERATIONS.md, "Floods"): before anything starts,
 * hil-launch asks every process of the set that is one of the testbed's
 * own programs (its executable in the launcher's bin directory) for the
 * rate of each channel it publishes, from its own config (PROG ARGS
 * --print-rates, common/hil_proc.h), all at once and bounded in time. The
 * table (per channel the highest rate said) goes to the receivers as
 * $HIL_RATES (common/hil_node.h), so that each rate-checks every source
 * against the producer's configured rate; a restarted producer waits the
 * longest handover time of the channels it publishes
 * (hil_node_owner_handover_us()). */
#pragma once

#include <stdint.h>

#include <glib.h>

#include "launch/launch_child.h"

#ifdef __cplusplus
extern "C" {
#endif

/* s: the longest the queries may take together (a process whose config
 * reading hangs is killed; its channels go without a declared rate) */
#define LAUNCH_RATES_WAIT_S 10.0

typedef struct launch_rates {
    GHashTable *hz;    /* channel -> double * (the highest any producer said) */
    GHashTable *by;    /* channel -> the first process that said it (not owned) */
    int64_t *handover; /* per child: its channels' longest handover time, us (0: it said none) */
    int n;
} launch_rates_t;

/* Ask c[0..n-1] (the set's processes with their prepared argv and env;
 * selected or not: a receiver here may hear a producer of another host)
 * whose argv[0] lies in bin_dir. A query that fails is said on warn
 * ("NAME: ..."; one line each, NULL-terminated, g_strfreev()) unless the
 * program has no --print-rates (not one of the skeleton's). Never fails
 * the launch: a process without rates runs as before. Release with
 * launch_rates_clear(). */
void launch_rates_collect(launch_rates_t *r, const launch_child_t *c, int n, const char *bin_dir, char ***warn);
void launch_rates_clear(launch_rates_t *r);

/* "CH=HZ,CH=HZ" sorted by channel (the $HIL_RATES text); "" when empty.
 * g_free(). */
char *launch_rates_env(const launch_rates_t *r);

/* The rates' text of one "CH HZ" line of --print-rates output into r (the
 * highest kept); 0, or -1 for a line that is not one. For tests too. */
int launch_rates_take_line(launch_rates_t *r, const char *line, const char *who);

#ifdef __cplusplus
}
#endif
