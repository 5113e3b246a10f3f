/* The estimator in the controller's loop (controller.h, "online
 * estimator"): one sample per new camera measurement to every method. */
#include <stdlib.h>
#include <string.h>

#include "controller/controller.h"

struct ctl_est {
    est_t *est[EST_NMETHODS];
    int in_use;
    hil_robot_t robot;
    est_frames_t fr;
    int64_t fed_utime;
    int fed_any;
    long skipped;
};

ctl_est_t *ctl_est_create(const est_config_t *cfg, int in_use, const hil_robot_t *robot, const ctl_frames_t *fr,
                          double m0_nom, hil_vec3_t b0_nom_B)
{
    if (!cfg || !robot || !fr || in_use < 0 || in_use >= EST_NMETHODS)
        return NULL;
    ctl_est_t *ce = calloc(1, sizeof *ce);
    if (!ce)
        return NULL;
    ce->in_use = in_use;
    ce->robot = *robot;
    hil_robot_set_base(&ce->robot, m0_nom, b0_nom_B);
    ce->fr.T_EC = fr->T_EC;
    ce->fr.T_GM = fr->T_GM;
    for (int m = 0; m < EST_NMETHODS; m++) {
        ce->est[m] = est_create(&cfg[m], &ce->robot, m0_nom, b0_nom_B);
        if (!ce->est[m]) {
            ctl_est_destroy(ce);
            return NULL;
        }
    }
    return ce;
}

void ctl_est_destroy(ctl_est_t *ce)
{
    if (!ce)
        return;
    for (int m = 0; m < EST_NMETHODS; m++)
        est_destroy(ce->est[m]);
    free(ce);
}

int ctl_est_in_use(const ctl_est_t *ce) { return ce->in_use; }
long ctl_est_skipped(const ctl_est_t *ce) { return ce->skipped; }

int ctl_est_step(ctl_est_t *ce, ctl_t *ctl, est_estimate_t *out)
{
    ctl_meas_t m;
    ctl_get_meas(ctl, &m);
    if (!m.have_camera || (ce->fed_any && m.camera_utime <= ce->fed_utime))
        return 0;
    ce->fed_any = 1;
    ce->fed_utime = m.camera_utime;
    double theta[HIL_NJ], theta_dot[HIL_NJ];
    hil_quat_t q_IB;
    hil_vec3_t omega_B;
    if (ctl_meas_at(ctl, m.camera_utime, theta, theta_dot, &q_IB, &omega_B) != 0) {
        ce->skipped++;
        return 0;
    }
    est_sample_t s;
    /* Eq. 28-30: the sample at the camera's mid-exposure time */
    int rc = est_sample_from_measurements(&ce->robot, &ce->fr, (double)m.camera_utime * 1e-6, theta, theta_dot, q_IB,
                                          omega_B, m.p_CM, m.q_CM, &s);
    if (rc != 0)
        s.valid = 0; /* counted by the estimator as EST_SKIP_INVALID */
    for (int k = 0; k < EST_NMETHODS; k++)
        est_update(ce->est[k], &s, &out[k]);
    const est_estimate_t *e = &out[ce->in_use];
    if (e->ever_updated)
        ctl_set_estimate(ctl, e->gamma, e->b0_B, e->sigma_m0, e->sigma_b0_B);
    return 1;
}
