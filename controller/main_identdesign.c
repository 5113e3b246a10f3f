/* hil-identdesign: the identification manoeuvre designed for the carrier at
 * hand (controller/ctl_design.h; docs/CONTROLLER.md, "Designing the
 * manoeuvre for the carrier at hand").
 *
 *   hil-identdesign [--scenario FILE]... [--config FILE] [--seed N] [--iterations N]
 *                   [--mass-factors LIST] [--no-rig] [--evaluate] [--write FILE]
 *
 * This is its command line; the design is controller/ctl_identdesign.h's.
 * Exit: 0 a feasible manoeuvre (the given one with --evaluate); 1 none found
 * (--evaluate: the given one fails); 2 bad command line or config.
 */
#include <glib.h>
#include <stdio.h>

#include "controller/ctl_identdesign.h"

int main(int argc, char **argv)
{
    /* static: the option strings stay reachable until exit (every return path) */
    static ctl_identdesign_opts_t o = {.seed = 1, .iterations = 60, .want_m0_pct = 5.0, .want_b0_mm = 5.0};
    GOptionEntry entries[] = {
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME_ARRAY, &o.scenarios,
         "Scenario to design for ([nominal], [initial], [target]; never [truth]); repeat for one design for several "
         "(default config/scenario/paper.ini)",
         "FILE"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &o.config,
         "Controller config whose [manoeuvre] is the start (the bound 'before') and whose other keys the controller "
         "runs with (default config/controller_ident.ini)",
         "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &o.robot, "Robot file (default config/robot/table1.ini)", "FILE"},
        {"estimator", 'e', 0, G_OPTION_ARG_FILENAME, &o.estimator,
         "Estimator settings: [estimator] sigma_camera, tau_camera and [integral] (default config/estimator.ini)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &o.frames, "Mounting transforms (default config/frames.ini)", "FILE"},
        {"joints", 0, 0, G_OPTION_ARG_FILENAME, &o.joints,
         "Joint servo ([servo] dt, accel_max: the slew the rig model sees; default config/joints.ini)", "FILE"},
        {"rig", 0, 0, G_OPTION_ARG_FILENAME, &o.rig, "Rig config for the rig model (default config/rig/rig.ini)",
         "FILE"},
        {"rig-robot", 0, 0, G_OPTION_ARG_FILENAME, &o.rig_robot,
         "The rig's industrial robot (default config/rig/kr16.ini)", "FILE"},
        {"no-rig", 0, 0, G_OPTION_ARG_NONE, &o.no_rig, "No rig model: the controller's own limits only", NULL},
        {"mass-factors", 'm', 0, G_OPTION_ARG_STRING, &o.factors,
         "Carrier masses the model moves with, as factors of the nominal m0 (the controller keeps the nominal; "
         "default 0.5,1,1.5)",
         "LIST"},
        {"b0-offsets", 'b', 0, G_OPTION_ARG_STRING, &o.b0_offsets,
         "Carrier centroids the model moves with, as offsets x,y,z (m, in B) from the nominal b0, separated by ';' "
         "(each with every mass; default 0,0,0 and 0.25 m either way along each axis)",
         "LIST"},
        {"want-m0", 0, 0, G_OPTION_ARG_DOUBLE, &o.want_m0_pct, "Wanted sigma of m0, % of m0 (default 5)", "PCT"},
        {"want-b0", 0, 0, G_OPTION_ARG_DOUBLE, &o.want_b0_mm, "Wanted sigma of each axis of b0, mm (default 5)", "MM"},
        {"seed", 's', 0, G_OPTION_ARG_INT, &o.seed, "Seed of the search (default 1)", "N"},
        {"iterations", 'n', 0, G_OPTION_ARG_INT, &o.iterations, "Candidates tried after the start (default 60)", "N"},
        {"evaluate", 0, 0, G_OPTION_ARG_NONE, &o.evaluate, "Only print the bound of the config's manoeuvre", NULL},
        {"write", 'w', 0, G_OPTION_ARG_FILENAME, &o.write,
         "Write the config given by --config with the designed [manoeuvre] (and enabled = true) to FILE", "FILE"},
        {"truth", 0, 0, G_OPTION_ARG_NONE, &o.truth,
         "Also print the bound with each scenario's [truth] carrier in the model (to compare with a run; the "
         "design never reads it)",
         NULL},
        {"verbose", 'v', 0, G_OPTION_ARG_NONE, &o.verbose, "Every candidate on stderr", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx =
        g_option_context_new("- design the identification manoeuvre for the carrier at hand");
    g_option_context_set_summary(ctx, ctl_identdesign_summary);
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc > 1) {
        fprintf(stderr, "hil-identdesign: %s\n", err ? err->message : "unexpected argument (see --help)");
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    int status = ctl_identdesign_run(&o);
    g_strfreev(o.scenarios);
    return status;
}
