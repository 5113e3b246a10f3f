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
 * campaign/campaign.h's. The Slurm backend (campaign_slurm.c) runs the same
 * jobs, one per array task, through campaign_run()'s task mode; both leave
 * the directory described below (campaign_dir.c), which --report-only DIR
 * aggregates. */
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
    int resume;      /* launch only the jobs without a complete status, then aggregate them all from the files */
    int task;        /* only job task_job (a Slurm array task, campaign_slurm.c): no aggregate files */
    long task_job;
} campaign_run_opts_t;

/* Run campaign c (c->runs, c->parallel as given) as above, SIGINT and
 * SIGTERM stopping it (no more launches, the running sets stopped). The
 * other hil-* tools are found in $HIL_BIN, else beside this executable.
 * Returns a CAMPAIGN_EXIT_* status; c stays the caller's (c->runs is cut to
 * the runs launched when a signal stops it). */
int campaign_run(campaign_t *c, const campaign_run_opts_t *o);

/* Job j's name: run-K, or with arms run-K-ARM (its scenario, run
 * directory and files). g_free(). */
char *campaign_job_name(const campaign_t *c, long j);
/* Where the hil-* tools are: $HIL_BIN, else this executable's directory. g_free(). */
char *campaign_bin_dir(void);
/* The aggregate files of res (c->runs x arms jobs) into out: results.csv
 * and its histograms, campaign.txt (also printed), the consistency and
 * arms' tables. 0, or -1 when a file cannot be written. */
int campaign_write_outputs(const campaign_t *c, const campaign_result_t *res, const char *out);

/* ---- The campaign directory (campaign_dir.c) -------------------------------------
 * A campaign that launches records itself in its directory, so that
 * --report-only DIR, --resume DIR and a Slurm task need only DIR:
 * DIR/campaign.ini (the campaign file's text as launched) and
 * DIR/campaign-record.ini ([record] file: its path as given, root: the
 * directory it was given in, absolute, runs, parallel, backend). Each
 * job leaves DIR/run-K.status.ini ([job] check, why, launcher_exit,
 * complete: 1 when its summary was read or the check refused its draw). */

/* Write the record of c (launched from the current directory) into dir.
 * An earlier record in dir must be of the same campaign text (its runs
 * may differ: the draws do not depend on them). 0, or -1 with *err. */
int campaign_dir_save(const campaign_t *c, const char *dir, const char *backend, GError **err);
/* Load the campaign recorded in dir, chdir() to its root (the campaign's
 * relative paths are from there); *abs_dir: dir made absolute first,
 * *backend: the record's ("local", "slurm"); g_free() both. NULL with
 * *err when dir holds no record or it does not load. */
campaign_t *campaign_dir_load(const char *dir, char **abs_dir, char **backend, GError **err);
/* Job job's status file from r (check, why, exit_code) and complete. */
void campaign_status_write(const char *dir, const char *job, const campaign_result_t *r, int complete);
/* Read it into r (check, why, exit_code): 1 complete, 0 ended incomplete
 * (failed), -1 no status (never ran or did not end). */
int campaign_status_read(const char *dir, const char *job, campaign_result_t *r);
/* --report-only DIR: every job's status and summary (DIR/run-K.json, as
 * its job left them: no process started) into the aggregate files, as the
 * launching campaign writes them. Returns a CAMPAIGN_EXIT_* status: 1
 * when a job has no complete status. */
int campaign_aggregate(campaign_t *c, const char *dir);

/* ---- The Slurm backend (campaign_slurm.c) ------------------------------------------ */
typedef struct campaign_slurm_opts {
    const char *dir;         /* the campaign directory, on a path every node sees */
    const char *sbatch_args; /* more sbatch options (partition, time, account), shell-split; NULL: none */
    long throttle;           /* > 0: at most this many tasks at a time (--array=...%N) */
    int wait;                /* wait for the array, then aggregate (campaign_aggregate()) */
} campaign_slurm_opts_t;
/* Record c in o->dir, write DIR/campaign.sbatch (one array task per job
 * not complete, each `hil-campaign --task=J DIR`) and sbatch it. A job
 * whose earlier task is still queued or running is an error. Returns a
 * CAMPAIGN_EXIT_* status (with wait: the aggregate's). */
int campaign_slurm_submit(campaign_t *c, const campaign_slurm_opts_t *o);

/* ---- The command line (campaign_cli.c, main_campaign.c parses it) ------------------ */
typedef struct campaign_cli {
    char *out, *shared_dir, *backend, *sbatch_args;
    int runs, parallel; /* 0: the file's (with slurm, parallel > 0: the array's task limit) */
    int report_only, check_only, resume, wait;
    gint64 task; /* >= 0: run job task of a campaign directory (a Slurm task) */
} campaign_cli_t;
extern const char campaign_cli_description[]; /* --help's text after the options */
/* Run what the command line a asks with its one argument arg (CAMPAIGN.ini
 * or a campaign directory); a CAMPAIGN_EXIT_* status. */
int campaign_cli(const campaign_cli_t *a, const char *arg);

#ifdef __cplusplus
}
#endif
