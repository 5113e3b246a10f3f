/* What campaign.c and campaign_arms.c share (campaign.h is the public API):
 * a [vary]-grammar key's parse and the draw of a list of keys. Private to
 * campaign/. */
#pragma once

#include "campaign/campaign.h"
#include "common/hil_config.h"

/* Key k of cfg's group: "GROUP.KEY = one [REF OP] DIST per component",
 * GROUP.KEY a key of the base scenario with as many components. A REF is a
 * key of c->vars (the draw so far) or of the base scenario; below, the
 * [vary] keys after k (a REF among them is an error), NULL when none. 0
 * with *out filled (campaign_var_clear() it), or -1 with *err. */
int campaign_parse_var(campaign_t *c, hil_config_t *cfg, hil_config_t *base, const char *group, const char *k,
                       gchar **below, campaign_var_t *out, GError **err);
void campaign_var_clear(campaign_var_t *v);

/* vars[0..n) drawn from rng into out; a REF's value from drawn (the draw's
 * values, or out itself for the draw). */
void campaign_draw_vars(const campaign_var_t *vars, int n, hil_rand_t *rng, double drawn[][CAMPAIGN_MAX_COMPONENTS],
                        double out[][CAMPAIGN_MAX_COMPONENTS]);

/* The [arm NAME] sections of the campaign file (kf: its text, for the
 * groups and keys in file order) and [campaign] baseline into c; 0, or -1
 * with *err (file and line). */
int campaign_load_arms(campaign_t *c, hil_config_t *cfg, GKeyFile *kf, hil_config_t *base, GError **err);
void campaign_arms_destroy(campaign_t *c);
