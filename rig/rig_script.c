/* A scripted capture approach for tests, benchmarks and pictures (rig.h). */
#include <math.h>

#include "rig/rig.h"

rig_script_t rig_script_default(const rig_config_t *cfg)
{
    rig_script_t s;
    s.duration = 80.0;
    s.v_t = hil_v3(0.002, -0.001, 0.0005);
    s.T_IT0 = hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat(0.9, 0.1, -0.3, 0.2))), hil_v3(1.9, 0.2, 2.8));
    s.T_TG = cfg->T_TG;
    return s;
}

/* E relative to G at time t (s) */
static hil_xform_t rel_GE(const rig_script_t *s, double t)
{
    double u = t <= 0.0 ? 0.0 : (t >= s->duration ? 1.0 : t / s->duration);
    double sm = u * u * (3.0 - 2.0 * u);
    hil_vec3_t p0 = hil_v3(0.55, 0.04, -0.03), p1 = hil_v3(0.05, 0.0, 0.0);
    hil_vec3_t axis = hil_v3_normalize(hil_v3(0.3, -0.5, 0.8));
    double angle = (1.0 - sm) * 15.0 * M_PI / 180.0;
    return hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(axis, angle)),
                     hil_v3_add(p0, hil_v3_scale(hil_v3_sub(p1, p0), sm)));
}

static void poses(const rig_script_t *s, double t, hil_xform_t *T_IE, hil_xform_t *T_IT)
{
    *T_IT = hil_xform(s->T_IT0.R, hil_v3_axpy(s->T_IT0.p, t, s->v_t));
    *T_IE = hil_xform_mul(hil_xform_mul(*T_IT, s->T_TG), rel_GE(s, t));
}

void rig_script_truth(const rig_script_t *s, int64_t t_us, rig_truth_t *tr)
{
    const double t = (double)t_us * 1e-6, h = 1e-3;
    hil_xform_t E, T, Em, Tm, Ep, Tp;
    poses(s, t, &E, &T);
    poses(s, t - h, &Em, &Tm);
    poses(s, t + h, &Ep, &Tp);
    tr->utime = t_us;
    tr->pe_I = E.p;
    tr->q_IE = hil_mat3_to_quat(E.R);
    tr->ve_I = hil_v3_scale(hil_v3_sub(Ep.p, Em.p), 0.5 / h);
    /* omega_I from R(t+h) R(t-h)^T = exp(2 h omega~) */
    tr->omegae_I = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(Ep.R, hil_m3_transpose(Em.R)))), 0.5 / h);
    tr->rt_I = T.p;
    tr->q_IT = hil_mat3_to_quat(T.R);
    tr->vt_I = s->v_t;
    tr->omegat_I = hil_v3_zero();
}
