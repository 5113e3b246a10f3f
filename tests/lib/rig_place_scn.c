/* E in G at a scenario's start and along the manoeuvre (tests/rig_place_scn.h). */
#include "tests/rig_place_scn.h"

int place_scenario_T_GE(const char *robot_path, const char *scenario_path, hil_xform_t *T_GE, GError **err)
{
    hil_robot_t robot;
    ctl_scenario_t scn;
    if (hil_robot_load(robot_path, &robot, err) != 0 || ctl_scenario_load(scenario_path, &scn, err) != 0)
        return -1;
    hil_kin_t kin;
    if (hil_kin_compute(&robot, hil_quat_to_mat3(scn.q_IB), scn.r0_I, scn.theta, &kin) != 0)
        return -1;
    hil_xform_t T_IE = hil_xform(kin.R_IE, kin.P_e), T_IG = ctl_scenario_T_IG(&scn);
    *T_GE = hil_xform_mul(hil_xform_inverse(T_IG), T_IE);
    return 0;
}

int place_manoeuvre_poses(const char *robot_path, const char *ctl_path, int n, hil_xform_t *T_GD, GError **err)
{
    hil_robot_t robot;
    if (hil_robot_load(robot_path, &robot, err) != 0)
        return -1;
    hil_config_t *c = hil_config_load(ctl_path, err);
    if (!c)
        return -1;
    ctl_config_t cc;
    int rc = ctl_config_load(c, &robot, &cc, err);
    hil_config_destroy(c);
    if (rc != 0)
        return -1;
    for (int k = 0; k < n; k++) {
        hil_vec3_t v, w;
        ctl_manoeuvre_pose(&cc, cc.man_duration * (double)k / (double)(n - 1), &T_GD[k], &v, &w);
    }
    return 0;
}
