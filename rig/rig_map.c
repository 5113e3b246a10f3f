/* The kinematic-equivalence mapping (rig.h, "mapping"; docs/RIG.md, "Frames
 * and what the rig keeps equal"): E and G of the space scene in the lab L
 * (HOLD or FOLLOW), and the flange targets of robots A and B for them. */
#include "rig/rig.h"

rig_anchor_t rig_anchor_at(const rig_config_t *cfg, hil_xform_t T_IG)
{
    rig_anchor_t a = {hil_xform_mul(cfg->T_LG0, hil_xform_inverse(T_IG))};
    return a;
}

void rig_map(const rig_config_t *cfg, const rig_anchor_t *a, hil_xform_t T_IE, hil_xform_t T_IG, hil_xform_t *T_LE,
             hil_xform_t *T_LG)
{
    if (cfg->mode == RIG_MODE_HOLD) {
        /* G stays at its place; E moves by the relative pose G -> E. */
        *T_LG = cfg->T_LG0;
        *T_LE = hil_xform_mul(cfg->T_LG0, hil_xform_mul(hil_xform_inverse(T_IG), T_IE));
    } else {
        *T_LG = hil_xform_mul(a->T_LI, T_IG);
        *T_LE = hil_xform_mul(a->T_LI, T_IE);
    }
}

void rig_flange_targets(const rig_config_t *cfg, hil_xform_t T_LE, hil_xform_t T_LG, hil_xform_t T_bF[2])
{
    T_bF[0] = hil_xform_mul(hil_xform_inverse(cfg->T_Lb[0]), hil_xform_mul(T_LE, hil_xform_inverse(cfg->T_FE)));
    T_bF[1] = hil_xform_mul(hil_xform_inverse(cfg->T_Lb[1]), hil_xform_mul(T_LG, hil_xform_inverse(cfg->T_FG)));
}
