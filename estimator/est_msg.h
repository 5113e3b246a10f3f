/* An estimate as the MASS_ESTIMATE message (lcmtypes/mass_estimate_t.lcm),
 * one copy for hil-controller and hil-estimate so that the live stream and
 * the offline one are the same bytes. Fills the generated C struct only: no
 * LCM calls. */
#pragma once

#include <stdint.h>

#include "estimator/estimator.h"
#include "hil/hil_mass_estimate_t.h"

#ifdef __cplusplus
extern "C" {
#endif

/* *m from *e: utime = round(e->t * 1e6), seq as given, in_use 0/1. */
void est_to_mass_estimate(const est_estimate_t *e, int in_use, int64_t seq, hil_mass_estimate_t *m);

#ifdef __cplusplus
}
#endif
