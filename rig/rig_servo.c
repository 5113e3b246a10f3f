/* The RSI-style servo emulation of each robot (rig.h, "servo"): transport
 * delay, first or second order lag, rate and acceleration limits
 * (docs/RIG.md, "RSI-style servo"). */
#include <math.h>
#include <string.h>

#include "rig/rig.h"

void rig_servo_init(rig_servo_t *s, const rig_servo_config_t *cfg, const rig_robot_t *robot, const double q0[RIG_NJ])
{
    memset(s, 0, sizeof *s);
    s->cfg = *cfg;
    s->robot = robot;
    s->ndelay = rig_servo_ndelay(cfg);
    for (int k = 0; k <= s->ndelay; k++)
        memcpy(s->fifo[k], q0, sizeof(double) * RIG_NJ);
    memcpy(s->q, q0, sizeof(double) * RIG_NJ);
}

int rig_servo_ndelay(const rig_servo_config_t *cfg)
{
    long nd = lround(cfg->delay / cfg->cycle);
    return nd < 0 ? 0 : (nd >= RIG_DELAY_MAX ? RIG_DELAY_MAX - 1 : (int)nd);
}

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

void rig_servo_step(rig_servo_t *s, const double q_cmd[RIG_NJ])
{
    const double dt = s->cfg.cycle;
    const int len = s->ndelay + 1;
    memcpy(s->fifo[s->head], q_cmd, sizeof(double) * RIG_NJ);
    const double *ref = s->fifo[(s->head + 1) % len]; /* written ndelay cycles ago */
    s->head = (s->head + 1) % len;
    /* exact discrete first-order step */
    const double k1 = s->cfg.order == 1 && s->cfg.tau > 0.0 ? (1.0 - exp(-dt / s->cfg.tau)) : 1.0;
    for (int j = 0; j < RIG_NJ; j++) {
        double e = ref[j] - s->q[j], v;
        if (s->cfg.order == 2) {
            double w = s->cfg.omega_n;
            v = s->qd[j] + dt * (w * w * e - 2.0 * s->cfg.zeta * w * s->qd[j]);
        } else {
            v = k1 * e / dt;
        }
        double a = s->robot->qdd_max[j] * dt;
        v = clamp(v, s->qd[j] - a, s->qd[j] + a);
        v = clamp(v, -s->robot->qd_max[j], s->robot->qd_max[j]);
        s->q[j] += v * dt;
        s->qd[j] = v;
    }
}
