/* Delay and lag compensation (rig.h, "delay and lag compensation";
 * docs/RIG.md, "Delay compensation"): the exact inverse of the servo
 * model's discrete lag (rig_servo.c), which rig_step() applies to the
 * joints of the poses predicted over the transport delay. */
#include <math.h>

#include "rig/rig.h"

int rig_comp_weights(const rig_servo_config_t *c, double w[RIG_COMP_NS])
{
    const double dt = c->cycle;
    w[0] = 1.0;
    w[1] = w[2] = 0.0;
    if (c->order == 1 && c->tau > 0.0) {
        /* q_k = a q_{k-1} + (1 - a) r_k  =>  r_k = (x_k - a x_{k-1}) / (1 - a) */
        double a = exp(-dt / c->tau);
        w[0] = 1.0 / (1.0 - a);
        w[1] = -a / (1.0 - a);
        return 2;
    }
    if (c->order == 2) {
        /* v_k = v_{k-1} + dt (wn^2 (r_k - q_{k-1}) - 2 zeta wn v_{k-1}), q_k = q_{k-1} + v_k dt, with
         * v_k = (x_k - x_{k-1}) / dt: r_k = x_{k-1} + (x_k - 2 x_{k-1} + x_{k-2}) / (wn dt)^2
         * + 2 zeta (x_{k-1} - x_{k-2}) / (wn dt) */
        double g = 1.0 / (c->omega_n * dt * c->omega_n * dt), h = 2.0 * c->zeta / (c->omega_n * dt);
        w[0] = g;
        w[1] = 1.0 - 2.0 * g + h;
        w[2] = g - h;
        return 3;
    }
    return 1;
}
