/* The hil-identdesign tool: the identification manoeuvre designed for the
 * carrier at hand (controller/ctl_design.h; docs/CONTROLLER.md, "Designing
 * the manoeuvre for the carrier at hand"). controller/main_identdesign.c
 * is its command line.
 *
 * For each scenario (its nominal mass properties only) the [manoeuvre] of
 * the controller config is run through the controller's pre-run check on
 * the model, the run's samples go to the position-level estimator, and its
 * Cramer-Rao bound on m0 and b0 is the bound of that motion; the rig model
 * judges what the two industrial robots would be asked to do. Then a seeded
 * search for the manoeuvre with the smallest worst bound (scaled by the
 * wanted precision) that every case passes. Prints the bound before (the
 * config as given) and after, and the designed [manoeuvre] section;
 * --write puts it into a copy of the config. */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

/* Exit status. */
enum {
    CTL_IDENTDESIGN_EXIT_OK = 0,    /* a feasible manoeuvre (the given one with --evaluate) */
    CTL_IDENTDESIGN_EXIT_NONE = 1,  /* none found (--evaluate: the given one fails) */
    CTL_IDENTDESIGN_EXIT_USAGE = 2, /* bad command line or config */
};

/* The command line; a NULL path is the default that --help names. */
typedef struct ctl_identdesign_opts {
    char **scenarios; /* NULL-terminated, or NULL: config/scenario/paper.ini */
    char *robot, *config, *estimator, *frames, *joints, *rig, *rig_robot, *factors, *b0_offsets, *write;
    int seed, iterations, no_rig, evaluate, verbose, truth;
    double want_m0_pct, want_b0_mm;
} ctl_identdesign_opts_t;

/* --help's summary. */
extern const char ctl_identdesign_summary[];

/* Check the values of o, load the configs, evaluate (o->evaluate) or
 * design, print, and write o->write. Messages on stderr start with
 * "hil-identdesign: ". Returns a CTL_IDENTDESIGN_EXIT_* status. */
int ctl_identdesign_run(const ctl_identdesign_opts_t *o);

#ifdef __cplusplus
}
#endif
