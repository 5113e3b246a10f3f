/* Synthetic free-floating runs (est_synth.h). */
#include "estimator/est_synth.h"

#include <math.h>
#include <string.h>

#include "common/hil_genjac.h"
#include "common/hil_linalg.h"
#include "common/hil_model.h"
#include "common/hil_rand.h"

/* Joint rates at the state *st: the approach through the generalized
 * Jacobian plus the manoeuvre, scaled into the rate limits. */
static int rates(const hil_robot_t *truth, const est_synth_cfg_t *cfg, const hil_gj_state_t *st, double t,
                 hil_vec3_t dP, double *theta_dot)
{
    int n = truth->n;
    for (int i = 0; i < n; i++)
        theta_dot[i] = 0.0;
    if (cfg->k_approach > 0.0 && t >= cfg->approach_start_s) {
        double J[6 * HIL_NJ], b[6];
        if (hil_gj_jacobian(truth, st, J) != 0)
            return -1;
        hil_vec3_t v_d = hil_v3_axpy(cfg->v_t_I, cfg->k_approach, dP);
        b[0] = v_d.x;
        b[1] = v_d.y;
        b[2] = v_d.z;
        b[3] = b[4] = b[5] = 0.0;
        if (hil_la_dls(6, n, J, b, 0.02, theta_dot) != 0)
            return -1;
    }
    double ex[HIL_NJ];
    est_excite_rates(&cfg->excite, truth, t, ex);
    double scale = 1.0;
    for (int i = 0; i < n; i++) {
        theta_dot[i] += ex[i];
        if (truth->theta_dot_max[i] > 0.0)
            scale = fmax(scale, fabs(theta_dot[i]) / truth->theta_dot_max[i]);
    }
    for (int i = 0; i < n; i++)
        theta_dot[i] /= scale;
    return 0;
}

int est_synth_run(const hil_robot_t *truth, const est_synth_cfg_t *cfg, est_synth_pt_t *out, int max, int *n_out)
{
    if (!truth || !cfg || !out || !n_out || !(cfg->dt_int_s > 0.0) || !(cfg->dt_cam_s >= cfg->dt_int_s) ||
        !(cfg->duration_s >= 0.0))
        return EST_EINVAL;
    long per = lround(cfg->dt_cam_s / cfg->dt_int_s);
    if (fabs((double)per * cfg->dt_int_s - cfg->dt_cam_s) > 1e-9)
        return EST_EINVAL;
    long cmd_per = 1;
    if (cfg->cmd_period_s > 0.0) {
        cmd_per = lround(cfg->cmd_period_s / cfg->dt_int_s);
        if (cmd_per < 1 || fabs((double)cmd_per * cfg->dt_int_s - cfg->cmd_period_s) > 1e-9)
            return EST_EINVAL;
    }
    if (!(cfg->cam_sigma_m >= 0.0))
        return EST_EINVAL;
    hil_rand_t rng;
    hil_rand_seed(&rng, cfg->cam_seed, 23);
    hil_vec3_t dP_meas = hil_v3_zero(); /* the latest camera measurement */
    int have_meas = 0;
    int n = truth->n;
    double gamma = hil_robot_gamma(truth);
    hil_gj_state_t st;
    memset(&st, 0, sizeof st);
    st.q_IB = hil_quat_normalize(cfg->q_IB0);
    for (int i = 0; i < n; i++)
        st.theta[i] = cfg->theta0[i];
    hil_kin_t kin;
    if (hil_kin_compute_from_rg(truth, hil_quat_to_mat3(st.q_IB), hil_v3_zero(), st.theta, &kin) != 0)
        return EST_EINVAL;
    hil_vec3_t P_G0 = hil_v3_add(kin.P_e, cfg->goal_offset_I);
    long steps = lround(cfg->duration_s / cfg->dt_int_s);
    int k = 0;
    for (long s = 0; s <= steps; s++) {
        double t = (double)s * cfg->dt_int_s;
        if (hil_kin_compute_from_rg(truth, hil_quat_to_mat3(st.q_IB), hil_v3_zero(), st.theta, &kin) != 0)
            return EST_EINVAL;
        st.r0_I = kin.r[0];
        hil_vec3_t P_G = hil_v3_axpy(P_G0, t, cfg->v_t_I);
        hil_vec3_t dP = hil_v3_sub(P_G, kin.P_e);
        int cam = s % per == 0;
        hil_vec3_t noise = hil_v3_zero();
        if (cam && cfg->cam_sigma_m > 0.0) {
            noise.x = cfg->cam_sigma_m * hil_rand_normal(&rng);
            noise.y = cfg->cam_sigma_m * hil_rand_normal(&rng);
            noise.z = cfg->cam_sigma_m * hil_rand_normal(&rng);
        }
        /* open loop: the true Delta P; closed loop: the last camera sample before now */
        if (s % cmd_per == 0 &&
            rates(truth, cfg, &st, t, cfg->cam_sigma_m > 0.0 && have_meas ? dP_meas : hil_v3_add(dP, noise),
                  st.theta_dot) != 0)
            return EST_EINVAL;
        if (cam) {
            dP_meas = hil_v3_add(dP, noise);
            have_meas = 1;
        }
        hil_vec3_t v0, w0;
        if (hil_gj_base_twist(truth, &st, hil_v3_zero(), hil_v3_zero(), &v0, &w0) != 0)
            return EST_EINVAL;
        if (cam) {
            if (k >= max)
                break;
            est_synth_pt_t *p = &out[k++];
            p->t = t;
            for (int i = 0; i < n; i++) {
                p->theta[i] = st.theta[i];
                p->theta_dot[i] = st.theta_dot[i];
            }
            p->q_IB = st.q_IB;
            p->omega0_I = w0;
            p->P_e_I = kin.P_e;
            p->v_e_I = hil_model_v_e_eq27(&kin, gamma, kin.b[0], st.theta_dot, w0); /* Eq. 27 */
            p->P_G_I = P_G;
            p->dP_I = dP;
            p->dP_noise_I = noise;
        }
        /* explicit step: joints at constant rate, carrier at constant omega0 */
        for (int i = 0; i < n; i++)
            st.theta[i] += st.theta_dot[i] * cfg->dt_int_s;
        st.q_IB = hil_quat_integrate_I(st.q_IB, w0, cfg->dt_int_s);
    }
    *n_out = k;
    return 0;
}

void est_synth_sample(const est_synth_pt_t *p, hil_vec3_t dP_noise_I, hil_vec3_t omega_noise_I, int give_v_e,
                      est_sample_t *s)
{
    memset(s, 0, sizeof *s);
    s->t = p->t;
    for (int i = 0; i < HIL_NJ; i++) {
        s->theta[i] = p->theta[i];
        s->theta_dot[i] = p->theta_dot[i];
    }
    s->q_IB = p->q_IB;
    s->omega0_I = hil_v3_add(p->omega0_I, omega_noise_I);
    s->dP_I = hil_v3_add(hil_v3_add(p->dP_I, p->dP_noise_I), dP_noise_I);
    s->has_v_e = give_v_e;
    s->v_e_I = p->v_e_I;
    s->valid = 1;
}
