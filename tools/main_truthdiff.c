/* hil-truthdiff: how far two runs' PLANT_TRUTH streams lie apart, sample by
 * sample at equal times (e.g. the plant's integration error: the same run at
 * the default step and at a step eight times smaller).
 *
 *   hil-truthdiff LOG_A LOG_B [--csv FILE]
 *
 * Prints the largest joint-angle, end-effector position, carrier attitude
 * and target position differences over the samples both logs hold, and
 * when each occurred. This is its command line; the comparison is
 * tools/truthdiff.h's. Exit: 0; 2 bad command line, unreadable log or no
 * common samples; 3 a log is damaged (the figures cover what was read).
 */
#include <glib.h>
#include <stdio.h>

#include "tools/truthdiff.h"

int main(int argc, char **argv)
{
    g_autofree char *csv_path = NULL;
    GOptionEntry entries[] = {
        {"csv", 'c', 0, G_OPTION_ARG_FILENAME, &csv_path, "write the differences per common sample to FILE", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("LOG_A LOG_B - differences of two runs' PLANT_TRUTH");
    g_option_context_set_description(ctx, "Samples are matched by their utime (simulated time in lockstep runs).\n"
                                          "Exit: 0; 2 bad command line, unreadable log or no common samples; 3 a log "
                                          "is damaged (the figures cover what was read).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 3) {
        fprintf(stderr, "hil-truthdiff: %s\n", err ? err->message : "expected LOG_A LOG_B (see --help)");
        return 2;
    }
    return truthdiff_run(argv[1], argv[2], csv_path);
}
