/* The estimator glue (controller.h): the gate on the estimates the
 * controller is given (ctl_set_estimate) and the mass properties in use in
 * Eq. 37; the estimator in the controller's loop ("online estimator"): the
 * estimator's own stream assembler, every method. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "controller/ctl_internal.h"

/* ---- estimates in ----------------------------------------------------------- */

int ctl_set_estimate(ctl_t *ctl, double gamma, hil_vec3_t b0_B, double sigma_m0, const double *sigma_b0_B)
{
    double M_m = hil_robot_arm_mass(&ctl->robot);
    double m0 = isfinite(gamma) && gamma < 0.0 ? -1.0 / gamma - M_m : NAN; /* Eq. 59 */
    if (!(m0 > 0.0) || !isfinite(m0) || !hil_robot_b0_in_envelope(&ctl->robot, b0_B)) {
        ctl->est_refused++;
        return -1;
    }
    int confident = sigma_m0 >= 0.0 && sigma_m0 <= ctl->c.use_sigma_m0_rel * m0 && sigma_b0_B;
    for (int i = 0; confident && i < 3; i++)
        confident = sigma_b0_B[i] >= 0.0 && sigma_b0_B[i] <= ctl->c.use_sigma_b0;
    if (!confident)
        return 0;
    ctl->have_est = 1;
    ctl->gamma_est = gamma;
    ctl->b0_est_B = b0_B;
    return 1;
}

int ctl_est_refused(const ctl_t *ctl) { return ctl->est_refused; }

int ctl_estimate_in_use(const ctl_t *ctl) { return !ctl->c.fixed_nominal && ctl->have_est; }

void ctl_mass_in_use(const ctl_t *ctl, double *gamma, hil_vec3_t *b0_B)
{
    int use_est = ctl_estimate_in_use(ctl);
    *gamma = use_est ? ctl->gamma_est : ctl->gamma_nom;
    *b0_B = use_est ? ctl->b0_est_B : ctl->b0_nom_B;
}

/* ---- the estimator in the loop ------------------------------------------------ */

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
