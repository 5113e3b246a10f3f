/* Target streams and the independent safety oracle for the rig's
 * supervisor, shared by tests/test_rig_sup.c and bench/bench_rig.c.
 * The bodies: tests/lib/test_rig_sup.c (libtesthelp.a); uses tests/testrand.h's
 * generator. */
#pragma once

#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/testrand.h"

enum {
    SUP_SMOOTH = 0, /* slow feasible motion in the corridor */
    SUP_NAN,        /* a NaN in one target */
    SUP_JUMP,       /* E or G jumps by 3 mm .. 0.3 m or 0.02 .. 0.5 rad */
    SUP_OUTSIDE,    /* both move out of a cell drawn tight around them */
    SUP_UNREACH,    /* E thrown out of A's reach */
    SUP_COLLIDE,    /* E driven beside the mockup, off the corridor */
    SUP_FAST,       /* E at 0.6 .. 3 m/s */
    SUP_RANDOM,     /* a random pose every cycle */
    SUP_RESET,      /* a fault, a reset when at rest, then smooth again */
    SUP_LIMIT,      /* E turned about its axis into A's joint 6 limit (drawn close) */
    SUP_NKIND
};

const char *sup_kind_name(int k);

typedef struct sup_stats {
    long streams[SUP_NKIND], faulted[SUP_NKIND];
    long targets, forwarded, unsafe, realigned, unplaced;
    long by_code[16];
    long kind_code[SUP_NKIND][16]; /* the first fault of each stream, by kind */
    double worst_clearance;        /* m, smallest oracle clearance seen outside the corridor */
} sup_stats_t;

void sup_load_default(rig_config_t *cfg);

/* Both robots' joints for targets E, G in L, branches of home; 1 when
 * reachable within the limits with margin to spare. */
int sup_place(const rig_config_t *cfg, hil_xform_t T_LG, hil_xform_t T_LE, double q[2][RIG_NJ]);

typedef struct sup_pts {
    hil_vec3_t fa, fb, e, g;
    hil_mat3_t R_LG;
} sup_pts_t;

int sup_oracle(const rig_config_t *cfg, double q_prev[2][RIG_NJ], double qd_prev[2][RIG_NJ], double q[2][RIG_NJ],
               const char **why);

/* Run nstreams streams of ncyc cycles each from seed; accumulate into *st. */
void sup_run_streams(const rig_config_t *cfg0, long nstreams, int ncyc, uint64_t seed, sup_stats_t *st);

void sup_print_stats(const char *tag, const sup_stats_t *st);
