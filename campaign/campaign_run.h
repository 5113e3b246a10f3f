/* A campaign's processes, the part of hil-campaign beyond its command line
 * (campaign/main_campaign.c): for each run k, its scenario
 * DIR/scenarios/run-K.ini (the base with run k's draws), the pre-run check
 * (the set's hil-controller --check-scenario, output into
 * DIR/run-K.check.log; a draw it refuses is not launched), then
 * `hil-launch SET --scenario ... --lockstep --until done --run-dir DIR/run-K
 * --seed S+k --lcm-url auto (a quiet port of its own)` and `hil-report
 * DIR/run-K --json --no-figures --at TIMES` into DIR/run-K.json, P at a
 * time. At the end: DIR/campaign.txt (the table, also printed, with the
 * refused draws and why, then the estimator consistency table),
 * DIR/results.csv (one row per run: the draws, the outcome, the check and
 * why), DIR/estimator_consistency.csv and .md (per method and component:
 * bias, RMS error, RMS z, share within 3 sigma, sigma / Cramer-Rao bound,
 * verdict), DIR/estimates.csv (every run's final error, sigma and bound per
 * method and component) and histograms (CSV + gnuplot script + PNG) of the
 * final errors and the time to capture. The core it drives is
 * campaign/campaign.h's. */
#pragma once

#include "campaign/campaign.h"

#ifdef __cplusplus
extern "C" {
#endif

/* hil-campaign's exit statuses. */
enum {
    CAMPAIGN_EXIT_OK = 0,      /* every run checked, and launched and reported unless refused */
    CAMPAIGN_EXIT_RUNTIME = 1, /* a run could not be checked, started or reported; or stopped by a signal */
    CAMPAIGN_EXIT_USAGE = 2    /* bad command line, campaign file or set */
};

typedef struct campaign_run_opts {
    const char *out; /* campaign directory; NULL: campaigns/<UTC time>-<pid> */
    int report_only; /* launch nothing: remake each run's summary from out/run-K/ (out required) */
    int check_only;  /* launch nothing: only the pre-run check of every draw */
} campaign_run_opts_t;

/* Run campaign c (c->runs, c->parallel as given) as above, SIGINT and
 * SIGTERM stopping it (no more launches, the running sets stopped). The
 * other hil-* tools are found in $HIL_BIN, else beside this executable.
 * Returns a CAMPAIGN_EXIT_* status; c stays the caller's (c->runs is cut to
 * the runs launched when a signal stops it). */
int campaign_run(campaign_t *c, const campaign_run_opts_t *o);

#ifdef __cplusplus
}
#endif
