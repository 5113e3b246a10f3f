/* Gyro emulator core (gyro.h, docs/JOINTS_GYRO.md). */
#include "plant/gyro.h"

#include <math.h>
#include <stdlib.h>

#include "common/hil_rand.h"

#define GYRO_RAND_STREAM 0x4759524fULL /* "GYRO" */

struct gyro {
    gyro_config_t cfg;
    hil_rand_t rng;
    double walk[3];  /* rad/s, random-walk part of the bias */
    double carry[3]; /* rad/s, quantisation remainder carried to the next sample */
};

int gyro_config_load(hil_config_t *cfg, gyro_config_t *out, GError **err)
{
    double v[3];
    if (hil_config_get_double_in(cfg, "gyro", "rate", 0.1, 10000.0, &out->rate_hz, err) != 0 ||
        hil_config_get_double_in(cfg, "gyro", "arw", 0.0, 1.0, &out->arw, err) != 0 ||
        hil_config_get_double_in(cfg, "gyro", "rrw", 0.0, 1.0, &out->rrw, err) != 0)
        return -1;
    if (hil_config_get_doubles(cfg, "gyro", "bias", v, 3, err) != 0)
        return -1;
    out->bias_B = hil_v3_load(v);
    if (!hil_v3_isfinite(out->bias_B) || hil_v3_norm(out->bias_B) > 1.0)
        return hil_config_error_value(cfg, "gyro", "bias", "three finite rates of at most 1 rad/s", err);
    if (hil_config_get_doubles(cfg, "gyro", "scale_ppm", v, 3, err) != 0)
        return -1;
    out->scale_ppm = hil_v3_load(v);
    if (!hil_v3_isfinite(out->scale_ppm) || fabs(v[0]) > 1e5 || fabs(v[1]) > 1e5 || fabs(v[2]) > 1e5)
        return hil_config_error_value(cfg, "gyro", "scale_ppm", "three finite values within +-1e5 ppm", err);
    if (hil_config_get_double_in(cfg, "gyro", "lsb", 0.0, 0.1, &out->lsb, err) != 0 ||
        hil_config_get_double_in(cfg, "gyro", "truth_timeout", 1e-3, 60.0, &out->truth_timeout, err) != 0 ||
        hil_config_get_double_in(cfg, "attitude", "sigma", 0.0, 0.5, &out->att_sigma, err) != 0)
        return -1;
    return 0;
}

gyro_t *gyro_create(const gyro_config_t *cfg, uint64_t seed)
{
    if (!(cfg->rate_hz > 0.0) || !(cfg->arw >= 0.0) || !(cfg->rrw >= 0.0) || !(cfg->lsb >= 0.0))
        return NULL;
    gyro_t *g = calloc(1, sizeof(*g));
    if (!g)
        return NULL;
    g->cfg = *cfg;
    hil_rand_seed(&g->rng, seed, GYRO_RAND_STREAM);
    return g;
}

void gyro_destroy(gyro_t *g) { free(g); }

hil_vec3_t gyro_bias(const gyro_t *g) { return hil_v3_add(g->cfg.bias_B, hil_v3_load(g->walk)); }

void gyro_sample(gyro_t *g, double dt, hil_vec3_t omega_B, hil_quat_t q_IB, hil_vec3_t *omega_meas_B,
                 hil_quat_t *q_meas_IB)
{
    const gyro_config_t *c = &g->cfg;
    double n1[3], n2[3], n3[3];
    for (int i = 0; i < 3; i++) {
        n1[i] = hil_rand_normal(&g->rng);
        n2[i] = hil_rand_normal(&g->rng);
        n3[i] = hil_rand_normal(&g->rng);
    }
    double w[3], b0[3], sf[3], out[3];
    hil_v3_store(omega_B, w);
    hil_v3_store(c->bias_B, b0);
    hil_v3_store(c->scale_ppm, sf);
    for (int i = 0; i < 3; i++) {
        /* The sample sees the bias at its start; the walk then moves on. */
        double y = (1.0 + 1e-6 * sf[i]) * w[i] + b0[i] + g->walk[i] + c->arw / sqrt(dt) * n1[i];
        g->walk[i] += c->rrw * sqrt(dt) * n2[i];
        if (c->lsb > 0.0) {
            double x = y + g->carry[i];
            out[i] = c->lsb * nearbyint(x / c->lsb);
            g->carry[i] = x - out[i];
        } else {
            out[i] = y;
        }
    }
    *omega_meas_B = hil_v3_load(out);
    hil_vec3_t dphi = hil_v3_scale(hil_v3_load(n3), c->att_sigma);
    *q_meas_IB = hil_quat_normalize(hil_quat_mul(hil_quat_normalize(q_IB), hil_quat_exp(dphi)));
}

hil_reject_t gyro_check_truth(hil_vec3_t omega_B, hil_quat_t q_IB)
{
    if (!hil_v3_isfinite(omega_B) || !isfinite(q_IB.w) || !isfinite(q_IB.x) || !isfinite(q_IB.y) || !isfinite(q_IB.z))
        return HIL_REJECT_NONFINITE;
    if (hil_v3_norm(omega_B) > 10.0 || fabs(hil_quat_norm(q_IB) - 1.0) > 1e-3)
        return HIL_REJECT_RANGE;
    return HIL_ACCEPT;
}
