/* The plant's scenario file and input check (plant/plant.h, "scenario
 * file"): the groups of config/scenario/NAME.ini the plant takes, through the
 * one loader of the file (common/hil_scenario.h), and the sanity check of
 * a JOINT_TORQUE. No ODE here. */
#include "plant/plant.h"

#include <math.h>
#include <string.h>

#include "common/hil_scenario.h"

hil_reject_t plant_check_torque(const double tau[HIL_NJ], int64_t utime, double tau_abs_max)
{
    if (!hil_finite_n(tau, HIL_NJ))
        return HIL_REJECT_NONFINITE;
    for (int i = 0; i < HIL_NJ; i++)
        if (fabs(tau[i]) > tau_abs_max)
            return HIL_REJECT_RANGE;
    if (utime < 0)
        return HIL_REJECT_RANGE;
    return HIL_ACCEPT;
}

int plant_scenario_load(const char *path, plant_scenario_t *scn, GError **err)
{
    memset(scn, 0, sizeof(*scn));
    hil_scenario_t s;
    if (hil_scenario_load(path, HIL_SCN_ALL, &s, err) != 0)
        return -1;
    const hil_scn_truth_t truth = s.truth;
    const hil_scn_nominal_t nom = s.nominal;
    const hil_scn_initial_t ini = s.initial;
    const hil_scn_target_t tgt = s.target;
    const hil_scn_plant_t pl = s.plant;
    scn->m0_true = truth.m0;
    scn->b0_true_B = truth.b0_B;
    scn->I0_true_B = truth.I0_B;
    scn->m0_nom = nom.m0;
    scn->b0_nom_B = nom.b0_B;
    plant_init_t *in = &scn->init;
    memcpy(in->theta, ini.theta, sizeof in->theta);
    memcpy(in->theta_dot, ini.theta_dot, sizeof in->theta_dot);
    in->r0_I = ini.r0_I;
    in->q_IB = ini.q_IB;
    in->omega0_B = ini.omega0_B;
    in->m_t = tgt.m;
    in->I_t_T = tgt.I_T;
    in->rt_I = tgt.r_I;
    in->q_IT = tgt.q_IT;
    in->vt_I = tgt.v_I;
    in->omegat_I = tgt.omega_I;
    scn->p_TG = tgt.p_TG;
    scn->q_TG = tgt.q_TG;
    scn->dt = pl.dt;
    scn->truth_rate_hz = pl.truth_rate_hz;
    scn->tau_abs_max = pl.tau_abs_max;
    scn->mass_change = s.mass_change;
    scn->safety.torque_timeout = pl.torque_timeout;
    memcpy(scn->safety.brake_torque, pl.brake_torque, sizeof scn->safety.brake_torque);
    return 0;
}

void plant_scenario_set_carrier(const plant_scenario_t *scn, hil_robot_t *robot)
{
    hil_robot_set_base(robot, scn->m0_true, scn->b0_true_B);
    robot->I[0] = scn->I0_true_B;
}
