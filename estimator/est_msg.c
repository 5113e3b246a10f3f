/* est_estimate_t -> hil_mass_estimate_t (est_msg.h). */
#include "estimator/est_msg.h"

#include <math.h>
#include <string.h>

void est_to_mass_estimate(const est_estimate_t *e, int in_use, int64_t seq, hil_mass_estimate_t *m)
{
    memset(m, 0, sizeof *m);
    m->utime = (int64_t)llround(e->t * 1e6);
    m->seq = seq;
    m->gamma = e->gamma;
    m->m0 = e->m0;
    hil_v3_store(e->b0_B, m->b0_B);
    m->cond_A = e->cond_A;
    m->err_bound = e->bound_rel;
    m->residual = e->residual;
    m->window_s = e->window_s;
    m->n_samples = e->n_samples;
    m->status = (int8_t)e->status;
    m->method = (int8_t)e->method;
    m->in_use = (int8_t)(in_use ? 1 : 0);
    m->skip_reason = (int8_t)e->skip_reason;
    m->sigma_gamma = e->sigma_gamma;
    m->sigma_m0 = e->sigma_m0;
    for (int i = 0; i < 3; i++)
        m->sigma_b0_B[i] = e->sigma_b0_B[i];
    m->cond_A_raw = e->cond_A_raw;
    m->err_bound_m0 = e->bound_m0;
    m->err_bound_b0 = e->bound_b0;
    m->carrier_rot_rad = e->carrier_rot_rad;
    m->crb_m0 = e->crb_m0;
    for (int i = 0; i < 3; i++)
        m->crb_b0_B[i] = e->crb_b0_B[i];
    m->n_refused = e->n_refused;
    hil_v3_store(e->v_t_I, m->v_t_I);
    for (int i = 0; i < 3; i++)
        m->sigma_v_t_I[i] = e->sigma_v_t_I[i];
}
