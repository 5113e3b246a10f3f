/* hil-campaign: N seeded lockstep runs of a scenario with chosen keys drawn
 * from ranges, P at a time, then their statistics (campaign/campaign.h; the
 * runs and the files they leave: campaign/campaign_run.h).
 *
 *   hil-campaign CAMPAIGN.ini [--out DIR] [--runs N] [--parallel P] [--report-only | --check-only]
 */
#include <glib.h>
#include <stdio.h>

#include "campaign/campaign_run.h"

int main(int argc, char **argv)
{
    g_autofree char *out = NULL;
    gint runs = 0, parallel = 0;
    gboolean report_only = FALSE, check_only = FALSE;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out, "campaign directory (default campaigns/<UTC time>)", "DIR"},
        {"runs", 'n', 0, G_OPTION_ARG_INT, &runs, "number of runs (default: the file's [campaign] runs)", "N"},
        {"parallel", 'j', 0, G_OPTION_ARG_INT, &parallel, "runs at a time (default: the file's [campaign] parallel)",
         "P"},
        {"report-only", 0, 0, G_OPTION_ARG_NONE, &report_only,
         "launch nothing: remake each run's summary from DIR/run-K/ (--out required) and aggregate again", NULL},
        {"check-only", 0, 0, G_OPTION_ARG_NONE, &check_only,
         "launch nothing: only the pre-run check of every draw (how many the set's controller lets through)", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("CAMPAIGN.ini - a Monte Carlo campaign of lockstep runs");
    g_option_context_set_description(
        ctx, "CAMPAIGN.ini names a base scenario, a process set, the number of runs, their seed and\n"
             "which scenario keys to draw from which ranges (campaign/campaign.h, config/campaign/).\n"
             "Each run is a lockstep run of hil-launch ... --until done; its summary comes from\n"
             "hil-report --json. Writes DIR/campaign.txt, DIR/results.csv, histogram PNGs and the\n"
             "estimator consistency table (DIR/estimator_consistency.csv and .md, DIR/estimates.csv).\n"
             "[arm NAME] sections run every draw under each arm (same scenario draw, same --seed): per (draw,\n"
             "arm) DIR/arms.csv, paired differences with bootstrap intervals DIR/pairs.csv, box plots.\n"
             "Before a run is launched the set's hil-controller checks its scenario (--check-scenario):\n"
             "a draw the model-only approach cannot capture is not launched, and is listed as not\n"
             "capturable by the model with the controller's reason (DIR/run-K.check.log).\n"
             "Exit: 0 every run was checked, and launched and reported unless refused by the check\n"
             "(whatever its outcome); 1 a run could not be checked, started or reported, or\n"
             "SIGINT/SIGTERM stopped the campaign; 2 bad command line, campaign file or set.\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2 || runs < 0 || parallel < 0 || parallel > 64) {
        fprintf(stderr, "hil-campaign: %s\n",
                err ? err->message : "expected one CAMPAIGN.ini, --runs >= 0 and --parallel 0..64 (see --help)");
        return CAMPAIGN_EXIT_USAGE;
    }
    campaign_t *c = campaign_load(argv[1], &err);
    if (!c) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        return CAMPAIGN_EXIT_USAGE;
    }
    if (runs)
        c->runs = runs;
    if (parallel)
        c->parallel = parallel;
    if (report_only && !out) {
        fprintf(stderr, "hil-campaign: --report-only needs --out DIR of an earlier campaign\n");
        campaign_destroy(c);
        return CAMPAIGN_EXIT_USAGE;
    }
    campaign_run_opts_t o = {.out = out, .report_only = report_only, .check_only = check_only};
    int rc = campaign_run(c, &o);
    campaign_destroy(c);
    return rc;
}
