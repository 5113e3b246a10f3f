/* The scenario file, group by group (common/hil_scenario.h). */
#include "common/hil_scenario.h"

#include <math.h>
#include <string.h>

static const char *const kGroups[] = {"truth", "nominal",  "initial",     "target",
                                      "plant", "blackout", "mass_change", NULL};
static const unsigned kBits[] = {HIL_SCN_TRUTH, HIL_SCN_NOMINAL,  HIL_SCN_INITIAL,    HIL_SCN_TARGET,
                                 HIL_SCN_PLANT, HIL_SCN_BLACKOUT, HIL_SCN_MASS_CHANGE};

/* As the robot file's inertias (common/hil_robot.c): the triangle
 * inequality allows rounding of the printed values. */
#define INERTIA_TRIANGLE_TOL 1e-9

int hil_scenario_read_truth(hil_config_t *cfg, hil_scn_truth_t *out, GError **err)
{
    double d[3];
    if (hil_config_get_double_in(cfg, "truth", "m0", 1.0, 1e6, &out->m0, err) != 0 ||
        hil_config_get_vec3(cfg, "truth", "b0", &out->b0_B, err) != 0 ||
        hil_config_get_doubles(cfg, "truth", "inertia", d, 3, err) != 0)
        return -1;
    if (!(d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0))
        return hil_config_error_value(cfg, "truth", "inertia", "3 positive principal moments Ixx; Iyy; Izz in kg m^2",
                                      err);
    for (int i = 0; i < 3; i++)
        if (d[i] > (d[(i + 1) % 3] + d[(i + 2) % 3]) * (1.0 + INERTIA_TRIANGLE_TOL))
            return hil_config_error_value(cfg, "truth", "inertia",
                                          "principal moments of a rigid body (each at most the sum of the other two)",
                                          err);
    out->I0_B = hil_m3_diag(d[0], d[1], d[2]);
    return 0;
}

int hil_scenario_read_nominal(hil_config_t *cfg, hil_scn_nominal_t *out, GError **err)
{
    if (hil_config_get_double_in(cfg, "nominal", "m0", 1.0, 1e6, &out->m0, err) != 0 ||
        hil_config_get_vec3(cfg, "nominal", "b0", &out->b0_B, err) != 0)
        return -1;
    return 0;
}

int hil_scenario_read_initial(hil_config_t *cfg, hil_scn_initial_t *out, GError **err)
{
    if (hil_config_get_doubles(cfg, "initial", "theta", out->theta, HIL_NJ, err) != 0 ||
        hil_config_get_doubles(cfg, "initial", "theta_dot", out->theta_dot, HIL_NJ, err) != 0 ||
        hil_config_get_vec3(cfg, "initial", "r0", &out->r0_I, err) != 0 ||
        hil_config_get_unit_quat(cfg, "initial", "q_IB", &out->q_IB, err) != 0 ||
        hil_config_get_vec3(cfg, "initial", "omega0_B", &out->omega0_B, err) != 0)
        return -1;
    return 0;
}

int hil_scenario_read_target(hil_config_t *cfg, hil_scn_target_t *out, GError **err)
{
    double I6[6];
    if (hil_config_get_double_in(cfg, "target", "m", 1e-3, 1e6, &out->m, err) != 0 ||
        hil_config_get_doubles(cfg, "target", "I", I6, 6, err) != 0 ||
        hil_config_get_vec3(cfg, "target", "r", &out->r_I, err) != 0 ||
        hil_config_get_unit_quat(cfg, "target", "q_IT", &out->q_IT, err) != 0 ||
        hil_config_get_vec3(cfg, "target", "v", &out->v_I, err) != 0 ||
        hil_config_get_vec3(cfg, "target", "omega", &out->omega_I, err) != 0 ||
        hil_config_get_vec3(cfg, "target", "p_TG", &out->p_TG, err) != 0)
        return -1;
    if (!(hil_v3_norm(out->p_TG) <= HIL_SCN_P_TG_MAX))
        return hil_config_error_value(cfg, "target", "p_TG", "three values in m, within 100 m", err);
    if (hil_config_get_unit_quat(cfg, "target", "q_TG", &out->q_TG, err) != 0)
        return -1;
    out->I_T = (hil_mat3_t){{{I6[0], I6[3], I6[4]}, {I6[3], I6[1], I6[5]}, {I6[4], I6[5], I6[2]}}};
    return 0;
}

int hil_scenario_read_plant(hil_config_t *cfg, hil_scn_plant_t *out, GError **err)
{
    if (hil_config_get_double_in(cfg, "plant", "dt", 1e-6, 0.1, &out->dt, err) != 0 ||
        hil_config_get_double_in(cfg, "plant", "truth_rate_hz", 0.1, 10000.0, &out->truth_rate_hz, err) != 0 ||
        hil_config_get_double_in(cfg, "plant", "tau_abs_max", 0.0, 1e5, &out->tau_abs_max, err) != 0)
        return -1;
    double dt_us = out->dt * 1e6, per_us = 1e6 / out->truth_rate_hz;
    if (fabs(dt_us - round(dt_us)) > 1e-6)
        return hil_config_error_value(cfg, "plant", "dt", "a whole number of microseconds", err);
    double ratio = per_us / round(dt_us);
    if (fabs(per_us - round(per_us)) > 1e-6 || fabs(ratio - round(ratio)) > 1e-9)
        return hil_config_error_value(cfg, "plant", "truth_rate_hz", "a rate whose period is a whole multiple of dt",
                                      err);
    if (hil_config_get_double_in(cfg, "plant", "torque_timeout", 0.0, 60.0, &out->torque_timeout, err) != 0 ||
        hil_config_get_doubles(cfg, "plant", "brake_torque", out->brake_torque, 6, err) != 0)
        return -1;
    for (int i = 0; i < 6; i++)
        if (!(out->brake_torque[i] >= 0.0 && out->brake_torque[i] <= 1e5))
            return hil_config_error_value(cfg, "plant", "brake_torque", "6 holding torques in [0, 1e5] N m", err);
    return 0;
}

int hil_scenario_read_blackout(hil_config_t *cfg, hil_scn_blackout_t *out, GError **err)
{
    memset(out, 0, sizeof *out);
    if (!hil_config_has_group(cfg, "blackout"))
        return 0;
    return hil_config_get_double_in(cfg, "blackout", "start", 0.0, 1e6, &out->start, err) != 0 ||
                   hil_config_get_double_in(cfg, "blackout", "duration", 0.0, 1e6, &out->duration, err) != 0
               ? -1
               : 0;
}

int hil_scenario_read_mass_change(hil_config_t *cfg, hil_scn_mass_change_t *out, GError **err)
{
    memset(out, 0, sizeof *out);
    if (!hil_config_has_group(cfg, "mass_change"))
        return 0;
    return hil_config_get_double_in(cfg, "mass_change", "start", 0.0, 1e6, &out->start, err) != 0 ||
                   hil_config_get_double_in(cfg, "mass_change", "duration", 0.0, 1e6, &out->duration, err) != 0 ||
                   hil_config_get_double_in(cfg, "mass_change", "dm0", -1e6, 1e6, &out->dm0, err) != 0
               ? -1
               : 0;
}

int hil_scenario_finish(hil_config_t *cfg, unsigned owned, GError **err)
{
    const char *own[G_N_ELEMENTS(kBits) + 1] = {NULL};
    size_t n = 0;
    for (size_t i = 0; i < G_N_ELEMENTS(kBits); i++)
        if (owned & kBits[i])
            own[n++] = kGroups[i];
    return hil_config_finish_groups(cfg, kGroups, own, err);
}

int hil_scenario_load(const char *path, unsigned groups, hil_scenario_t *out, GError **err)
{
    memset(out, 0, sizeof *out);
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc =
        ((groups & HIL_SCN_TRUTH) && hil_scenario_read_truth(c, &out->truth, err) != 0) ||
                ((groups & HIL_SCN_NOMINAL) && hil_scenario_read_nominal(c, &out->nominal, err) != 0) ||
                ((groups & HIL_SCN_INITIAL) && hil_scenario_read_initial(c, &out->initial, err) != 0) ||
                ((groups & HIL_SCN_TARGET) && hil_scenario_read_target(c, &out->target, err) != 0) ||
                ((groups & HIL_SCN_PLANT) && hil_scenario_read_plant(c, &out->plant, err) != 0) ||
                ((groups & HIL_SCN_BLACKOUT) && hil_scenario_read_blackout(c, &out->blackout, err) != 0) ||
                ((groups & HIL_SCN_MASS_CHANGE) && hil_scenario_read_mass_change(c, &out->mass_change, err) != 0) ||
                ((groups & HIL_SCN_TRUTH) && (groups & HIL_SCN_MASS_CHANGE) &&
                 !(out->truth.m0 + out->mass_change.dm0 >= 1.0) &&
                 hil_config_error_value(c, "mass_change", "dm0", "a change that leaves the carrier 1 kg or more",
                                        err) != 0) ||
                hil_scenario_finish(c, groups, err) != 0
            ? -1
            : 0;
    hil_config_destroy(c);
    if (rc != 0)
        memset(out, 0, sizeof *out);
    return rc;
}
