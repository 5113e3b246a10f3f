/* Joint electronic simulator core (joints.h, docs/JOINTS_GYRO.md). */
#include "plant/joints.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_math.h"
#include "common/hil_rand.h"

#define JOINTS_RAND_STREAM 0x4a4f494e5453ULL /* "JOINTS" */

struct joints {
    joints_config_t cfg;
    hil_robot_t robot;
    hil_rand_t rng;

    int have_cmd;
    int64_t cmd_utime; /* us, receipt time of the last valid command */
    double cmd[HIL_NJ];
    int cmd_mode;

    int have_truth;
    int64_t truth_recv; /* us, receipt time */
    joints_truth_t truth;

    double sp[HIL_NJ]; /* rad/s, set point in force */
    double s[HIL_NJ];  /* N m, integrator state of each servo */
};

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* ---- config --------------------------------------------------------------- */

int joints_config_load(hil_config_t *cfg, joints_config_t *out, GError **err)
{
    memset(out, 0, sizeof(*out));
#define GET(g, k, lo, hi, dst)                                                                                         \
    do {                                                                                                               \
        if (hil_config_get_double_in(cfg, g, k, lo, hi, dst, err) != 0)                                                \
            return -1;                                                                                                 \
    } while (0)
    GET("servo", "dt", 1e-4, 1.0, &out->dt);
    GET("servo", "alpha", 1e-3, 1.0, &out->alpha);
    GET("servo", "beta", 0.0, 1.0, &out->beta);
    GET("servo", "setpoint_weight", 0.0, 1.0, &out->setpoint_weight);
    GET("servo", "friction_feedforward", 0.0, 1.0, &out->friction_ff);
    GET("watchdog", "timeout", 1e-3, 60.0, &out->watchdog_timeout);
    GET("watchdog", "hold_decel", 1e-4, 100.0, &out->hold_decel);
    GET("watchdog", "truth_timeout", 1e-3, 60.0, &out->truth_timeout);
    GET("limits", "brake_decel", 1e-4, 100.0, &out->limit_decel);
    GET("limits", "margin", 0.0, 1.0, &out->limit_margin);
    GET("limits", "cmd_rate_reject", 1e-3, 100.0, &out->cmd_rate_reject);
    for (int i = 0; i < HIL_NJ; i++) {
        char g[16];
        snprintf(g, sizeof g, "joint%d", i + 1);
        joints_joint_config_t *jc = &out->joint[i];
        GET(g, "kt", 1e-4, 100.0, &jc->kt);
        GET(g, "current_max", 1e-3, 1000.0, &jc->current_max);
        GET(g, "gear_ratio", 1.0, 1e5, &jc->gear_ratio);
        GET(g, "gear_efficiency", 0.01, 1.0, &jc->gear_efficiency);
        GET(g, "coulomb", 0.0, 1e4, &jc->coulomb);
        GET(g, "viscous", 0.0, 1e4, &jc->viscous);
        GET(g, "inertia_extra", 0.0, 1e4, &jc->inertia_extra);
        GET(g, "rate_noise", 0.0, 1.0, &jc->rate_noise);
        if (hil_config_get_int_in(cfg, g, "encoder_bits", 8, 32, &jc->encoder_bits, err) != 0)
            return -1;
        jc->tau_max = jc->gear_efficiency * jc->gear_ratio * jc->kt * jc->current_max;
    }
#undef GET
    return 0;
}

/* ---- kinematics for the gain schedule -------------------------------------- */

static hil_mat3_t rot_axis(hil_vec3_t k, double t)
{
    /* Rodrigues: I + sin t [k]x + (1 - cos t) [k]x^2 */
    hil_mat3_t K = hil_m3_skew(k);
    return hil_m3_add(hil_m3_add(hil_m3_identity(), hil_m3_scale(K, sin(t))),
                      hil_m3_scale(hil_m3_mul(K, K), 1.0 - cos(t)));
}

double joints_axis_inertia(const hil_robot_t *robot, const double theta[HIL_NJ], int i)
{
    int n = robot->n;
    hil_mat3_t R[HIL_NJ];  /* link frame j in B */
    hil_vec3_t jp[HIL_NJ]; /* joint j origin in B */
    hil_vec3_t c[HIL_NJ];  /* link j centroid in B */
    hil_mat3_t Rj = hil_m3_identity();
    hil_vec3_t p = hil_v3_zero();
    for (int j = 0; j < n; j++) {
        Rj = hil_m3_mul(Rj, rot_axis(hil_v3_normalize(robot->k[j + 1]), theta[j]));
        R[j] = Rj;
        jp[j] = p;
        c[j] = hil_v3_add(p, hil_m3_mul_v(Rj, robot->a[j + 1]));
        p = hil_v3_add(c[j], hil_m3_mul_v(Rj, robot->b[j + 1]));
    }
    hil_vec3_t k = hil_m3_mul_v(R[i], hil_v3_normalize(robot->k[i + 1]));
    double J = 0.0;
    for (int j = i; j < n; j++) {
        hil_vec3_t kl = hil_m3_tmul_v(R[j], k);
        J += hil_v3_dot(kl, hil_m3_mul_v(robot->I[j + 1], kl));
        hil_vec3_t d = hil_v3_sub(c[j], jp[i]);
        hil_vec3_t perp = hil_v3_axpy(d, -hil_v3_dot(d, k), k);
        J += robot->m[j + 1] * hil_v3_dot(perp, perp);
    }
    return J;
}

int joints_settle_cycles(const joints_config_t *cfg)
{
    /* The nominal loop in normalised units (w in units of the step, torque
     * in J/T): w+ = w + u, u = alpha (b r - w) + s, s += beta (r - w). */
    double w = 0.0, s = 0.0, r = 1.0;
    int last_out = 0;
    for (int k = 1; k <= 1000; k++) {
        double e = r - w;
        s += cfg->beta * e;
        w += cfg->alpha * (cfg->setpoint_weight * r - w) + s;
        if (fabs(w - r) > 0.02)
            last_out = k;
    }
    return last_out + 1 > 1000 ? -1 : last_out + 1;
}

/* ---- the simulator --------------------------------------------------------- */

joints_t *joints_create(const joints_config_t *cfg, const hil_robot_t *robot, uint64_t seed)
{
    if (!(cfg->dt > 0.0) || robot->n != HIL_NJ)
        return NULL;
    joints_t *j = calloc(1, sizeof(*j));
    if (!j)
        return NULL;
    j->cfg = *cfg;
    j->robot = *robot;
    hil_rand_seed(&j->rng, seed, JOINTS_RAND_STREAM);
    return j;
}

void joints_destroy(joints_t *j)
{
    free(j);
}

hil_reject_t joints_check_command(const joints_t *j, const double theta_dot_d[HIL_NJ], int mode)
{
    if (!all_finite(theta_dot_d, HIL_NJ))
        return JOINTS_INPUT_NONFINITE;
    if (mode != JOINTS_MODE_RATE && mode != JOINTS_MODE_HOLD)
        return JOINTS_INPUT_RANGE;
    for (int i = 0; i < HIL_NJ; i++)
        if (fabs(theta_dot_d[i]) > j->cfg.cmd_rate_reject)
            return JOINTS_INPUT_RANGE;
    return JOINTS_INPUT_OK;
}

void joints_set_command(joints_t *j, int64_t now_us, const double theta_dot_d[HIL_NJ], int mode)
{
    memcpy(j->cmd, theta_dot_d, sizeof j->cmd);
    j->cmd_mode = mode;
    j->cmd_utime = now_us;
    j->have_cmd = 1;
}

hil_reject_t joints_check_truth(const joints_truth_t *t)
{
    if (!all_finite(t->theta, HIL_NJ) || !all_finite(t->theta_dot, HIL_NJ))
        return JOINTS_INPUT_NONFINITE;
    for (int i = 0; i < HIL_NJ; i++)
        if (fabs(t->theta[i]) > 4.0 * M_PI || fabs(t->theta_dot[i]) > 10.0)
            return JOINTS_INPUT_RANGE;
    return JOINTS_INPUT_OK;
}

void joints_set_truth(joints_t *j, int64_t now_us, const joints_truth_t *t)
{
    j->truth = *t;
    j->truth_recv = now_us;
    j->have_truth = 1;
}

static double move_toward_zero(double x, double step)
{
    if (x > step)
        return x - step;
    if (x < -step)
        return x + step;
    return 0.0;
}

static double quantise(double x, double lsb)
{
    return lsb * nearbyint(x / lsb);
}

/* Largest rate towards a limit at distance d (>= 0) from which the joint
 * can still stop at deceleration a: sqrt(2 a d), and never more than d per
 * cycle, so that one cycle cannot carry it past the limit. */
static double brake_rate(double d, double a, double dt)
{
    if (d <= 0.0)
        return 0.0;
    double v = sqrt(2.0 * a * d);
    return v < d / dt ? v : d / dt;
}

void joints_step(joints_t *j, int64_t now_us, joints_output_t *out)
{
    const joints_config_t *c = &j->cfg;
    const double T = c->dt;
    memset(out, 0, sizeof(*out));

    /* Noise is drawn every cycle, used or not, so that the stream does not
     * depend on which branch ran. */
    double noise[HIL_NJ];
    for (int i = 0; i < HIL_NJ; i++)
        noise[i] = hil_rand_normal(&j->rng);

    out->watchdog = !j->have_cmd || (double)(now_us - j->cmd_utime) * 1e-6 > c->watchdog_timeout;
    out->hold = j->have_cmd && j->cmd_mode == JOINTS_MODE_HOLD;
    out->truth_ok = j->have_truth && (double)(now_us - j->truth_recv) * 1e-6 <= c->truth_timeout;

    if (!out->truth_ok) {
        /* Producer silent: no torque, and the servo restarts from rest. */
        for (int i = 0; i < HIL_NJ; i++) {
            j->sp[i] = 0.0;
            j->s[i] = 0.0;
        }
        return;
    }
    out->truth_utime = j->truth.utime;

    for (int i = 0; i < HIL_NJ; i++) {
        const joints_joint_config_t *jc = &c->joint[i];
        const double theta = j->truth.theta[i];
        const double w = j->truth.theta_dot[i];

        /* Sensors. */
        out->theta_meas[i] = quantise(theta, 2.0 * M_PI / ldexp(1.0, (int)jc->encoder_bits));
        out->theta_dot_meas[i] = w + jc->rate_noise * noise[i];
        const double wm = out->theta_dot_meas[i];

        /* Set point: command, or the ramp to zero. */
        double r;
        if (out->watchdog || out->hold)
            r = move_toward_zero(j->sp[i], c->hold_decel * T);
        else
            r = j->cmd[i];
        double vmax = j->robot.theta_dot_max[i];
        if (fabs(r) > vmax) {
            r = clamp(r, -vmax, vmax);
            out->flags_rate |= 1u << i;
        }
        double up = brake_rate(j->robot.theta_max[i] - c->limit_margin - out->theta_meas[i], c->limit_decel, T);
        double dn = brake_rate(out->theta_meas[i] - (j->robot.theta_min[i] + c->limit_margin), c->limit_decel, T);
        if (r > up || r < -dn) {
            r = clamp(r, -dn, up);
            out->flags_angle |= 1u << i;
        }
        j->sp[i] = r;
        out->theta_dot_sp[i] = r;

        /* PI servo, gains scheduled on the inertia the joint moves. */
        double J = joints_axis_inertia(&j->robot, j->truth.theta, i) + jc->inertia_extra;
        out->inertia[i] = J;
        double kp = c->alpha * J / T;
        double ki = c->beta * J / (T * T);
        double e = r - wm;
        double s_new = j->s[i] + ki * T * e;
        double ff = c->friction_ff * (jc->coulomb * (r > 0.0 ? 1.0 : (r < 0.0 ? -1.0 : 0.0)) + jc->viscous * r);
        double u = kp * (c->setpoint_weight * r - wm) + s_new + ff;
        if (fabs(u) > jc->tau_max) {
            out->flags_torque |= 1u << i;
            /* Anti-windup: no integration that pushes further into the limit. */
            if ((u > 0.0) == (e > 0.0))
                s_new = j->s[i];
            u = clamp(u, -jc->tau_max, jc->tau_max);
        }
        /* The integrator's steady state is tau_f - ff + kp (1 - b) r, which
         * can exceed tau_max itself: bound it by what it may need. */
        double s_lim = jc->tau_max + kp * (1.0 - c->setpoint_weight) * fabs(r) + fabs(ff);
        j->s[i] = clamp(s_new, -s_lim, s_lim);
        out->tau_motor[i] = u;

        /* Friction over the hold, implicit in the rate at the end of the
         * cycle w+ = (w + (u - f_c) T/J) / (1 + b T/J): the Coulomb part
         * f_c is whatever stops the joint within the cycle, up to coulomb. */
        double f_stop = u + J * w / T;
        double f_c = clamp(f_stop, -jc->coulomb, jc->coulomb);
        double w_next = (w + (u - f_c) * T / J) / (1.0 + jc->viscous * T / J);
        out->tau[i] = u - f_c - jc->viscous * w_next;
    }
}
