/* The estimator in the controller's loop (controller.h, "online
 * estimator"): the estimator's own stream assembler, every method. */
#include <stdlib.h>
#include <string.h>

#include "controller/controller.h"

struct ctl_est {
    est_t *est[EST_NMETHODS];
    est_asm_t *as;
    int in_use;
};

ctl_est_t *ctl_est_create(const est_config_t *cfg, int in_use, const hil_robot_t *robot, const ctl_frames_t *fr,
                          double m0_nom, hil_vec3_t b0_nom_B, double stream_gap_max_s)
{
    if (!cfg || !robot || !fr || in_use < 0 || in_use >= EST_NMETHODS || !(stream_gap_max_s > 0.0))
        return NULL;
    ctl_est_t *ce = calloc(1, sizeof *ce);
    if (!ce)
        return NULL;
    ce->in_use = in_use;
    hil_robot_t nom = *robot;
    hil_robot_set_base(&nom, m0_nom, b0_nom_B);
    est_frames_t ef = {fr->T_EC, fr->T_GM};
    ce->as = est_asm_create(&nom, &ef, stream_gap_max_s);
    for (int m = 0; m < EST_NMETHODS; m++)
        ce->est[m] = est_create(&cfg[m], &nom, m0_nom, b0_nom_B);
    int ok = ce->as != NULL;
    for (int m = 0; m < EST_NMETHODS; m++)
        ok = ok && ce->est[m] != NULL;
    if (!ok) {
        ctl_est_destroy(ce);
        return NULL;
    }
    return ce;
}

void ctl_est_destroy(ctl_est_t *ce)
{
    if (!ce)
        return;
    for (int m = 0; m < EST_NMETHODS; m++)
        est_destroy(ce->est[m]);
    est_asm_destroy(ce->as);
    free(ce);
}

int ctl_est_in_use(const ctl_est_t *ce) { return ce->in_use; }

void ctl_est_joints(ctl_est_t *ce, int64_t utime, const double *theta, const double *theta_dot)
{
    est_asm_joint(ce->as, (double)utime * 1e-6, theta, theta_dot);
}

void ctl_est_gyro(ctl_est_t *ce, int64_t utime, hil_quat_t q_IB, hil_vec3_t omega_B)
{
    est_asm_gyro(ce->as, (double)utime * 1e-6, q_IB, omega_B);
}

void ctl_est_camera(ctl_est_t *ce, int64_t utime, hil_vec3_t p_CM, hil_quat_t q_CM)
{
    est_asm_camera(ce->as, (double)utime * 1e-6, p_CM, q_CM);
}

int ctl_est_next(ctl_est_t *ce, ctl_t *ctl, est_estimate_t *out)
{
    est_sample_t s;
    if (!est_asm_next(ce->as, &s))
        return 0;
    /* Eq. 28-30 inside: the sample at the camera's mid-exposure time */
    for (int k = 0; k < EST_NMETHODS; k++)
        est_update(ce->est[k], &s, &out[k]);
    const est_estimate_t *e = &out[ce->in_use];
    if (ctl && e->ever_updated)
        ctl_set_estimate(ctl, e->gamma, e->b0_B, e->sigma_m0, e->sigma_b0_B);
    return 1;
}
