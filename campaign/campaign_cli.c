/* hil-campaign's command line after its parse (campaign/campaign_run.h):
 * which backend or mode, the campaign from a file or from a campaign
 * directory's record. */
#include "campaign/campaign_run.h"

#include <stdio.h>
#include <string.h>
#include <unistd.h>

const char campaign_cli_description[] =
    "CAMPAIGN.ini names a base scenario, a process set, the number of runs, their seed and\n"
    "which scenario keys to draw from which ranges (campaign/campaign.h, config/campaign/).\n"
    "Each run is a lockstep run of hil-launch ... --until done; its summary comes from\n"
    "hil-report --json. Writes DIR/campaign.txt, DIR/results.csv, histogram PNGs and the\n"
    "estimator consistency table (DIR/estimator_consistency.csv and .md, DIR/estimates.csv).\n"
    "[arm NAME] sections run every draw under each arm (same scenario draw, same --seed): per (draw,\n"
    "arm) DIR/arms.csv, paired differences with bootstrap intervals DIR/pairs.csv, box plots.\n"
    "Before a run is launched the set's hil-controller checks its scenario (--check-scenario):\n"
    "a draw the model-only approach cannot capture is not launched, and is listed as not\n"
    "capturable by the model with the controller's reason (DIR/run-K.check.log).\n"
    "\n"
    "On a Slurm cluster (docs/OPERATIONS.md, \"Campaigns on a cluster\"):\n"
    "  hil-campaign --backend=slurm [--shared-dir DIR] [--wait] CAMPAIGN.ini\n"
    "writes DIR/campaign.sbatch, one array task per (draw, arm) job, each `hil-campaign --task=J DIR`\n"
    "on any node (DIR, this directory and the executables on a path every node sees), and sbatches it;\n"
    "  hil-campaign --report-only DIR      aggregates what the jobs left (either backend; no process)\n"
    "  hil-campaign --resume DIR           submits (or, for a local campaign, runs) again only the jobs\n"
    "                                      that failed or never ended, then aggregates\n"
    "(so does the same --backend=slurm command again). A run is the same whichever backend runs it.\n"
    "\n"
    "Exit: 0 every run was checked, and launched and reported unless refused by the check\n"
    "(whatever its outcome; with --backend=slurm and no --wait: the array was submitted); 1 a run\n"
    "could not be checked, started or reported (--report-only DIR: a job has no result), sbatch\n"
    "failed, or SIGINT/SIGTERM stopped the campaign; 2 bad command line, campaign file, set or DIR.\n";

static int usage(const char *msg)
{
    fprintf(stderr, "hil-campaign: %s (see --help)\n", msg);
    return CAMPAIGN_EXIT_USAGE;
}

int campaign_cli(const campaign_cli_t *a, const char *arg)
{
    int slurm = a->backend && strcmp(a->backend, "slurm") == 0;
    if (a->backend && !slurm && strcmp(a->backend, "local") != 0)
        return usage("--backend takes local or slurm");
    if (a->out && a->shared_dir && strcmp(a->out, a->shared_dir) != 0)
        return usage("--out and --shared-dir name the same directory: give one");
    const char *dir = a->shared_dir ? a->shared_dir : a->out;
    int from_dir = g_file_test(arg, G_FILE_TEST_IS_DIR);
    if ((a->resume || a->task >= 0) && !from_dir)
        return usage("--resume and --task take a campaign directory DIR");
    if (from_dir && !a->resume && a->task < 0 && !a->report_only)
        return usage("a campaign directory goes with --report-only, --resume or --task");
    if (from_dir && (dir || a->runs || a->parallel || a->check_only))
        return usage("with a campaign directory, --out, --shared-dir, --runs, --parallel and --check-only do not "
                     "apply (they are its record's)");
    if (slurm && (a->report_only || a->check_only))
        return usage("--report-only and --check-only launch nothing: no --backend");
    GError *err = NULL;
    char *abs_dir = NULL, *backend = NULL;
    campaign_t *c = from_dir ? campaign_dir_load(arg, &abs_dir, &backend, &err) : campaign_load(arg, &err);
    if (!c) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
        return CAMPAIGN_EXIT_USAGE;
    }
    if (a->runs)
        c->runs = a->runs;
    if (a->parallel)
        c->parallel = a->parallel;
    int rc;
    if (from_dir && a->task >= 0) {
        campaign_run_opts_t o = {.out = abs_dir, .task = 1, .task_job = a->task};
        rc = campaign_run(c, &o);
    } else if (from_dir && a->report_only) {
        rc = campaign_aggregate(c, abs_dir);
    } else if (from_dir && !(a->backend ? slurm : strcmp(backend, "slurm") == 0)) {
        /* a local campaign resumed here (its record's backend, unless --backend says otherwise) */
        campaign_run_opts_t o = {.out = abs_dir, .resume = 1};
        rc = campaign_run(c, &o);
    } else if (from_dir || slurm) {
        g_autofree char *stamp = NULL;
        if (!from_dir && !dir) {
            g_autoptr(GDateTime) now = g_date_time_new_now_utc();
            g_autofree char *t = g_date_time_format(now, "%Y%m%d-%H%M%S");
            stamp = g_strdup_printf("campaigns/%s-%d", t, (int)getpid());
        }
        campaign_slurm_opts_t o = {.dir = from_dir ? abs_dir
                                          : dir    ? dir
                                                   : stamp,
                                   .sbatch_args = a->sbatch_args,
                                   .throttle = a->parallel,
                                   .wait = a->wait};
        rc = campaign_slurm_submit(c, &o);
    } else if (a->report_only && !dir) {
        rc = usage("--report-only needs a campaign directory: --report-only DIR, or --out DIR CAMPAIGN.ini");
    } else {
        campaign_run_opts_t o = {.out = dir, .report_only = a->report_only, .check_only = a->check_only};
        rc = campaign_run(c, &o);
    }
    g_free(abs_dir);
    g_free(backend);
    campaign_destroy(c);
    return rc;
}
