/* hil-campaign: N seeded lockstep runs of a scenario with chosen keys drawn
 * from ranges, P at a time here or as a Slurm job array, then their
 * statistics (campaign/campaign.h; the runs, the backends and the files
 * they leave: campaign/campaign_run.h).
 *
 *   hil-campaign CAMPAIGN.ini [--out DIR] [--runs N] [--parallel P] [--report-only | --check-only]
 *   hil-campaign --backend=slurm [--shared-dir DIR] [--wait] [--sbatch-args ARGS] CAMPAIGN.ini
 *   hil-campaign --report-only DIR | --resume DIR [--wait] | --task=J DIR
 */
#include <glib.h>
#include <stdio.h>

#include "campaign/campaign_run.h"

int main(int argc, char **argv)
{
    campaign_cli_t a = {.task = -1};
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &a.out, "campaign directory (default campaigns/<UTC time>)", "DIR"},
        {"runs", 'n', 0, G_OPTION_ARG_INT, &a.runs, "number of runs (default: the file's [campaign] runs)", "N"},
        {"parallel", 'j', 0, G_OPTION_ARG_INT, &a.parallel,
         "runs at a time (default: the file's [campaign] parallel; slurm: tasks at a time, default no limit)", "P"},
        {"report-only", 0, 0, G_OPTION_ARG_NONE, &a.report_only,
         "launch nothing: DIR aggregates what its jobs left; --out DIR CAMPAIGN.ini remakes each run's summary "
         "from DIR/run-K/ first",
         NULL},
        {"check-only", 0, 0, G_OPTION_ARG_NONE, &a.check_only,
         "launch nothing: only the pre-run check of every draw (how many the set's controller lets through)", NULL},
        {"backend", 0, 0, G_OPTION_ARG_STRING, &a.backend, "local (default: here, P at a time) or slurm", "NAME"},
        {"shared-dir", 0, 0, G_OPTION_ARG_FILENAME, &a.shared_dir,
         "slurm: the campaign directory, on a path every node sees (as --out)", "DIR"},
        {"wait", 0, 0, G_OPTION_ARG_NONE, &a.wait, "slurm: wait for the array's end, then aggregate", NULL},
        {"sbatch-args", 0, 0, G_OPTION_ARG_STRING, &a.sbatch_args,
         "slurm: more sbatch options, e.g. '--partition=sim --time=10'", "ARGS"},
        {"resume", 0, 0, G_OPTION_ARG_NONE, &a.resume,
         "DIR: run (local) or submit (slurm) again only the jobs that failed or never ended", NULL},
        {"task", 0, 0, G_OPTION_ARG_INT64, &a.task, "DIR: run job J of DIR's campaign only (a Slurm array task)", "J"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx =
        g_option_context_new("CAMPAIGN.ini | DIR - a Monte Carlo campaign of lockstep runs");
    g_option_context_set_description(ctx, campaign_cli_description);
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2 || a.runs < 0 || a.parallel < 0 ||
        a.parallel > 64) {
        fprintf(stderr, "hil-campaign: %s\n",
                err ? err->message : "expected one CAMPAIGN.ini or DIR, --runs >= 0 and --parallel 0..64 (see --help)");
        return CAMPAIGN_EXIT_USAGE;
    }
    int rc = campaign_cli(&a, argv[1]);
    g_free(a.out);
    g_free(a.shared_dir);
    g_free(a.backend);
    g_free(a.sbatch_args);
    return rc;
}
