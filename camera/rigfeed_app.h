/* The hil-rigfeed process: a scripted RIG_STATE for running and testing
 * hil-camera without the rig (issue 12). The camera is fixed at the lab
 * origin (q_LC identity), the bundle approaches along z_L from --from to
 * --to metres over --approach seconds with a slow sway (2 cm, 10 deg),
 * then holds; between --lost-from and --lost-to it is moved 1 m sideways
 * (out of view). One RIG_STATE per cycle of --rate, stamped with its cycle
 * time; with --batch the process wakes only on a grid of that period and
 * publishes the cycles due since the last wake at once. Used by
 * camera/main_rigfeed.c through the skeleton (common/hil_proc.h). */
#pragma once

#include <stdint.h>

#include "common/hil_proc.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rigfeed_app {
    /* the command line (main sets the defaults) */
    double rate, from, to, approach;  /* Hz, m, m, s */
    double lost_from, lost_to, batch; /* s */

    int64_t period, batch_us; /* us */
    int64_t seq, t0, cycle;   /* t0: the first wake (-1 before); cycle: stamp of the next cycle to publish */
} rigfeed_app_t;

/* hil_proc_def_t callbacks; app is a rigfeed_app_t. */
int rigfeed_app_parsed(hil_proc_t *p, void *app, GError **err);
int64_t rigfeed_app_step(hil_proc_t *p, void *app, int64_t now);

#ifdef __cplusplus
}
#endif
