/* The rig's placement against capture poses (tests/rig_place.h). */
#include "tests/rig_place.h"

const place_env_t PLACE_ENV = {.d_max = 0.6, .lat0 = 0.05, .lat_per_m = 0.3, .att_max = 20.0 * M_PI / 180.0};

static hil_vec3_t place_rand_dir(void)
{
    hil_vec3_t v;
    do
        v = hil_v3(rnd(), rnd(), rnd());
    while (hil_v3_norm(v) > 1.0 || hil_v3_norm(v) < 1e-3);
    return hil_v3_normalize(v);
}

/* One draw from the envelope (uniform in d, lateral and rotation angle). */
static hil_xform_t place_env_draw(const place_env_t *e)
{
    double d = 0.5 * (rnd() + 1.0) * e->d_max, lat = e->lat0 + e->lat_per_m * d;
    double ang = 0.5 * (rnd() + 1.0) * e->att_max;
    return hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(place_rand_dir(), ang)),
                     hil_v3(d, lat * rnd(), lat * rnd()));
}

static double place_limit_margin(const rig_robot_t *r, const double q[RIG_NJ], int *joint)
{
    double m = INFINITY;
    for (int j = 0; j < RIG_NJ; j++) {
        double mj = fmin(q[j] - r->q_min[j], r->q_max[j] - q[j]);
        if (mj < m) {
            m = mj;
            if (joint)
                *joint = j;
        }
    }
    return m;
}

double place_sigma_min(const rig_robot_t *r, const double q[RIG_NJ])
{
    double J[6][RIG_NJ], A[RIG_NJ][RIG_NJ];
    const double h = 1e-6;
    for (int j = 0; j < RIG_NJ; j++) {
        double qp[RIG_NJ], qm[RIG_NJ];
        memcpy(qp, q, sizeof qp);
        memcpy(qm, q, sizeof qm);
        qp[j] += h;
        qm[j] -= h;
        hil_xform_t Fp = rig_fk(r, qp), Fm = rig_fk(r, qm);
        hil_vec3_t v = hil_v3_scale(hil_v3_sub(Fp.p, Fm.p), 0.5 / h);
        hil_vec3_t w = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(Fp.R, hil_m3_transpose(Fm.R)))), 0.5 / h);
        J[0][j] = v.x, J[1][j] = v.y, J[2][j] = v.z, J[3][j] = w.x, J[4][j] = w.y, J[5][j] = w.z;
    }
    for (int a = 0; a < RIG_NJ; a++)
        for (int b = 0; b < RIG_NJ; b++) {
            A[a][b] = 0.0;
            for (int k = 0; k < 6; k++)
                A[a][b] += J[k][a] * J[k][b];
        }
    for (int sweep = 0; sweep < 50; sweep++) {
        double off = 0.0;
        for (int p = 0; p < RIG_NJ; p++)
            for (int s = p + 1; s < RIG_NJ; s++)
                off += A[p][s] * A[p][s];
        if (off < 1e-24)
            break;
        for (int p = 0; p < RIG_NJ; p++)
            for (int s = p + 1; s < RIG_NJ; s++) {
                if (fabs(A[p][s]) < 1e-300)
                    continue;
                double th = 0.5 * atan2(2.0 * A[p][s], A[s][s] - A[p][p]);
                double c = cos(th), sn = sin(th);
                for (int k = 0; k < RIG_NJ; k++) {
                    double akp = A[k][p], aks = A[k][s];
                    A[k][p] = c * akp - sn * aks;
                    A[k][s] = sn * akp + c * aks;
                }
                for (int k = 0; k < RIG_NJ; k++) {
                    double apk = A[p][k], ask = A[s][k];
                    A[p][k] = c * apk - sn * ask;
                    A[s][k] = sn * apk + c * ask;
                }
            }
    }
    double lmin = INFINITY;
    for (int k = 0; k < RIG_NJ; k++)
        lmin = fmin(lmin, A[k][k]);
    return sqrt(fmax(lmin, 0.0));
}

void place_eval_init(const rig_config_t *cfg, place_eval_t *ev)
{
    memset(ev, 0, sizeof *ev);
    ev->q5_min = ev->limit_min = ev->sigma_min = INFINITY;
    hil_xform_t T_bF[2];
    rig_flange_targets(cfg, cfg->T_LG0, cfg->T_LG0, T_bF);
    if (rig_ik_nearest(&cfg->robot[0], T_bF[0], cfg->home[0], ev->q_cap) != RIG_OK)
        ev->unreachable = 1;
    ev->B_ok = rig_ik_nearest(&cfg->robot[1], T_bF[1], cfg->home[1], ev->qB) == RIG_OK;
    if (ev->B_ok) {
        ev->B_q5 = fabs(ev->qB[4]);
        ev->B_limit = place_limit_margin(&cfg->robot[1], ev->qB, NULL);
    }
}

int place_eval_pose(const rig_config_t *cfg, place_eval_t *ev, hil_xform_t T_GE, double *q_out)
{
    ev->n++;
    hil_xform_t T_LE = hil_xform_mul(cfg->T_LG0, T_GE), T_bF[2];
    rig_flange_targets(cfg, T_LE, cfg->T_LG0, T_bF);
    double q[2][RIG_NJ];
    if (rig_ik_nearest(&cfg->robot[0], T_bF[0], ev->q_cap, q[0]) != RIG_OK) {
        ev->unreachable++;
        return -1;
    }
    memcpy(q[1], ev->qB, sizeof q[1]);
    if (q[0][4] * ev->q_cap[4] <= 0.0)
        ev->flipped++;
    ev->q5_min = fmin(ev->q5_min, fabs(q[0][4]));
    int jl = 0;
    double lm = place_limit_margin(&cfg->robot[0], q[0], &jl);
    if (lm < ev->limit_min) {
        ev->limit_min = lm;
        ev->limit_joint = jl;
    }
    ev->sigma_min = fmin(ev->sigma_min, place_sigma_min(&cfg->robot[0], q[0]));
    rig_geom_t g;
    rig_geom_eval(cfg, (const double(*)[RIG_NJ])q, &g);
    const rig_sup_config_t *sc = &cfg->sup;
    hil_vec3_t pts[4] = {g.flange_L[0], g.flange_L[1], g.E_L, g.G_L};
    for (int k = 0; k < 4; k++) {
        hil_vec3_t p = pts[k];
        double m = sc->margin_m;
        if (!(p.x >= sc->box_min.x + m && p.y >= sc->box_min.y + m && p.z >= sc->box_min.z + m &&
              p.x <= sc->box_max.x - m && p.y <= sc->box_max.y - m && p.z <= sc->box_max.z - m)) {
            ev->box_out++;
            break;
        }
    }
    if (!g.in_corridor && g.clearance < sc->clearance_min + sc->margin_m)
        ev->clear_out++;
    if (q_out)
        memcpy(q_out, q[0], sizeof q[0]);
    return 0;
}

void place_eval_env(const rig_config_t *cfg, const place_env_t *e, int n, uint64_t seed, place_eval_t *ev)
{
    place_eval_init(cfg, ev);
    if (ev->unreachable)
        return;
    place_eval_pose(cfg, ev, hil_xform_identity(), NULL);
    rng_seed(seed);
    for (int k = 0; k < n; k++)
        place_eval_pose(cfg, ev, place_env_draw(e), NULL);
}

void place_previous(rig_config_t *cfg)
{
    const double home[RIG_NJ] = {0, 0.3, 1.3, 0, 0, 0};
    for (int r = 0; r < 2; r++)
        memcpy(cfg->home[r], home, sizeof home);
    cfg->T_Lb[0] = hil_xform_identity();
    cfg->T_Lb[1] = hil_xform(hil_quat_to_mat3(hil_quat(0, 0, 0, 1)), hil_v3(2.9, 0, 0));
    cfg->T_FE = hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat(1, 0, 1, 0))), hil_v3(0, 0, 0.35));
    cfg->T_FG = hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat(1, 0, -1, 0))), hil_v3(0, 0, 0.30));
    cfg->T_LG0 = hil_xform(hil_quat_to_mat3(hil_quat(0, 0, 0, 1)), hil_v3(1.6, 0, 1.1));
}
