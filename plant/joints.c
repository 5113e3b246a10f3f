/* Joint electronic simulator core (joints.h, docs/JOINTS_GYRO.md). */
#include "plant/joints.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_chol.h"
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

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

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
    GET("servo", "accel_max", 1e-4, 100.0, &out->accel_max);
    GET("servo", "friction_stop", 1e-3, 1.0, &out->friction_stop);
    GET("watchdog", "timeout", 1e-3, 60.0, &out->watchdog_timeout);
    GET("watchdog", "hold_decel", 1e-4, 100.0, &out->hold_decel);
    GET("watchdog", "truth_timeout", 1e-3, 60.0, &out->truth_timeout);
    GET("limits", "brake_decel", 1e-4, 100.0, &out->limit_decel);
    GET("limits", "margin", 0.0, 1.0, &out->limit_margin);
    GET("limits", "latency", 0.0, 10.0, &out->limit_latency);
    GET("limits", "cmd_rate_reject", 1e-3, 100.0, &out->cmd_rate_reject);
    for (int i = 0; i < HIL_NJ; i++) {
        char g[24]; // "joint" and any int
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

int joints_config_read(const char *path, joints_config_t *out, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = joints_config_load(c, out, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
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

#define NU (6 + HIL_NJ) /* u = (v0, omega0, theta_dot), carrier at its centroid, in B */

int joints_mass_matrix(const hil_robot_t *robot, const double theta[HIL_NJ], double H[HIL_NJ * HIL_NJ])
{
    const int n = HIL_NJ;
    if (robot->n != n)
        return -1;
    /* Bodies in B (the carrier's centroid at the origin): attitude, centroid,
     * and per generalized velocity column the linear (Jv) and angular (Jw)
     * velocity of each body's centroid. */
    hil_mat3_t R[HIL_NJ + 1];
    hil_vec3_t c[HIL_NJ + 1], jp[HIL_NJ + 1], jk[HIL_NJ + 1];
    R[0] = hil_m3_identity();
    c[0] = hil_v3_zero();
    for (int i = 1; i <= n; i++) {
        jp[i] = hil_v3_add(c[i - 1], hil_m3_mul_v(R[i - 1], robot->b[i - 1]));
        jk[i] = hil_m3_mul_v(R[i - 1], hil_v3_normalize(robot->k[i]));
        R[i] = hil_m3_mul(R[i - 1], rot_axis(hil_v3_normalize(robot->k[i]), theta[i - 1]));
        c[i] = hil_v3_add(jp[i], hil_m3_mul_v(R[i], robot->a[i]));
    }
    static const hil_vec3_t E3[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    double M[NU * NU] = {0};
    for (int b = 0; b <= n; b++) {
        hil_vec3_t Jv[NU], Jw[NU];
        for (int q = 0; q < 3; q++) {
            Jv[q] = E3[q];
            Jw[q] = hil_v3_zero();
            Jv[3 + q] = hil_v3_cross(E3[q], c[b]);
            Jw[3 + q] = E3[q];
        }
        for (int i = 1; i <= n; i++) {
            int on = b >= i;
            Jv[5 + i] = on ? hil_v3_cross(jk[i], hil_v3_sub(c[b], jp[i])) : hil_v3_zero();
            Jw[5 + i] = on ? jk[i] : hil_v3_zero();
        }
        hil_mat3_t Ib = hil_m3_mul(hil_m3_mul(R[b], robot->I[b]), hil_m3_transpose(R[b]));
        for (int p = 0; p < NU; p++)
            for (int q = 0; q <= p; q++)
                M[p * NU + q] += robot->m[b] * hil_v3_dot(Jv[p], Jv[q]) + hil_v3_dot(Jw[p], hil_m3_mul_v(Ib, Jw[q]));
    }
    for (int p = 0; p < NU; p++)
        for (int q = p + 1; q < NU; q++)
            M[p * NU + q] = M[q * NU + p];
    /* H* = H_mm - H_bm^T H_bb^-1 H_bm: the carrier floats, so the joint
     * torques' reaction moves it, and the joints see less inertia. */
    double Hbb[36];
    for (int p = 0; p < 6; p++)
        for (int q = 0; q < 6; q++)
            Hbb[p * 6 + q] = M[p * NU + q];
    if (hil_chol_factor(6, Hbb) != 0)
        return -1;
    for (int j = 0; j < n; j++) {
        double x[6];
        for (int p = 0; p < 6; p++)
            x[p] = M[p * NU + 6 + j];
        hil_chol_solve(6, Hbb, x);
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int p = 0; p < 6; p++)
                s += M[p * NU + 6 + i] * x[p];
            H[i * n + j] = M[(6 + i) * NU + 6 + j] - s;
        }
    }
    /* symmetric to rounding; make it exact */
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            H[i * n + j] = H[j * n + i] = 0.5 * (H[i * n + j] + H[j * n + i]);
    return 0;
}

/* Central difference of H* along the direction dq (rad), into D. */
static int mass_matrix_diff(const hil_robot_t *robot, const double theta[HIL_NJ], const double dq[HIL_NJ],
                            double D[HIL_NJ * HIL_NJ])
{
    double qp[HIL_NJ], qm[HIL_NJ], Hp[HIL_NJ * HIL_NJ], Hm[HIL_NJ * HIL_NJ];
    for (int i = 0; i < HIL_NJ; i++) {
        qp[i] = theta[i] + dq[i];
        qm[i] = theta[i] - dq[i];
    }
    if (joints_mass_matrix(robot, qp, Hp) != 0 || joints_mass_matrix(robot, qm, Hm) != 0)
        return -1;
    for (int k = 0; k < HIL_NJ * HIL_NJ; k++)
        D[k] = Hp[k] - Hm[k];
    return 0;
}

int joints_bias_torque(const hil_robot_t *robot, const double theta[HIL_NJ], const double theta_dot[HIL_NJ],
                       double b[HIL_NJ])
{
    const int n = HIL_NJ;
    const double h = 1e-5; /* rad: central differences, error O(h^2) */
    double vmax = 0.0;
    for (int i = 0; i < n; i++)
        vmax = fmax(vmax, fabs(theta_dot[i]));
    memset(b, 0, sizeof(double) * HIL_NJ);
    if (vmax == 0.0)
        return 0;
    /* H*_dot theta_dot: H* differentiated along theta_dot */
    double dq[HIL_NJ], D[HIL_NJ * HIL_NJ];
    double eps = h / vmax;
    for (int i = 0; i < n; i++)
        dq[i] = eps * theta_dot[i];
    if (mass_matrix_diff(robot, theta, dq, D) != 0)
        return -1;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++)
            b[i] += D[i * n + k] / (2.0 * eps) * theta_dot[k];
    /* - 1/2 d/dtheta_k (theta_dot^T H* theta_dot) */
    for (int k = 0; k < n; k++) {
        memset(dq, 0, sizeof dq);
        dq[k] = h;
        if (mass_matrix_diff(robot, theta, dq, D) != 0)
            return -1;
        double q = 0.0;
        for (int i = 0; i < n; i++)
            for (int l = 0; l < n; l++)
                q += theta_dot[i] * D[i * n + l] * theta_dot[l];
        b[k] -= 0.25 * q / h;
    }
    return 0;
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

void joints_destroy(joints_t *j) { free(j); }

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

static double quantise(double x, double lsb) { return lsb * nearbyint(x / lsb); }

#define JOINTS_LIMIT_RETURN 4.0

/* Largest rate towards a limit at distance d (>= 0) from which the joint
 * still stops before it: the joint keeps its rate for the latency L (the
 * truth's age, the cycle, the servo's lag behind a braking set point), then
 * brakes at a, so it stops after r L + r^2 / (2 a); the rate whose
 * predicted stop lands on the limit is r = a (sqrt(L^2 + 2 d / a) - L).
 * Since r L <= d, one cycle (T <= L) cannot carry the joint past it. A
 * joint pushed more than deadband beyond the limit is asked back at
 * (-d - deadband) / (4 L): a position loop slow enough for the rate loop
 * under it; the deadband (a tenth of the margin) keeps a joint held at
 * the limit from chattering between pushed back and free. */
static double brake_rate(double d, double a, double L, double deadband)
{
    if (d < -deadband) /* beyond it: back, at a rate a position loop of 1 / (4 L) asks */
        return (d + deadband) / (JOINTS_LIMIT_RETURN * L);
    if (d <= 0.0)
        return 0.0;
    return a * (sqrt(L * L + 2.0 * d / a) - L);
}

/* The friction the joint simulator applies at rate w (regularised Coulomb
 * + viscous, joints_step), N m: also what the servo feeds forward at its
 * set point, so that the feedforward matches the friction it meets. */
static double friction_at(const joints_config_t *c, int i, double Jown, double w)
{
    const joints_joint_config_t *jc = &c->joint[i];
    return clamp(c->friction_stop * Jown * w / c->dt, -jc->coulomb, jc->coulomb) + jc->viscous * w;
}

void joints_step(joints_t *j, int64_t now_us, joints_output_t *out)
{
    const joints_config_t *c = &j->cfg;
    const double T = c->dt;
    const int n = HIL_NJ;
    memset(out, 0, sizeof(*out));

    /* Noise is drawn every cycle, used or not, so that the stream does not
     * depend on which branch ran. */
    double noise[HIL_NJ];
    for (int i = 0; i < n; i++)
        noise[i] = hil_rand_normal(&j->rng);

    out->watchdog = !j->have_cmd || (double)(now_us - j->cmd_utime) * 1e-6 > c->watchdog_timeout;
    out->hold = j->have_cmd && j->cmd_mode == JOINTS_MODE_HOLD;
    out->truth_ok = j->have_truth && (double)(now_us - j->truth_recv) * 1e-6 <= c->truth_timeout;

    double H[HIL_NJ * HIL_NJ];
    if (!out->truth_ok || joints_mass_matrix(&j->robot, j->truth.theta, H) != 0) {
        /* Nothing true to servo on: no torque command at all, so that the
         * joint brakes (the plant's brake model) hold the arm; the servo
         * restarts from rest. */
        out->truth_ok = 0;
        out->brake = 1;
        for (int i = 0; i < n; i++) {
            j->sp[i] = 0.0;
            j->s[i] = 0.0;
        }
        return;
    }
    out->truth_utime = j->truth.utime;

    /* The inertia each joint's own torque sees with the other joints free:
     * 1 / (H*^-1)_ii, at most H*_ii (in a folded arm several times less). */
    double Jown[HIL_NJ];
    {
        double L[HIL_NJ * HIL_NJ];
        memcpy(L, H, sizeof L);
        for (int i = 0; i < n; i++)
            L[i * n + i] += c->joint[i].inertia_extra;
        if (hil_chol_factor(n, L) != 0) {
            for (int i = 0; i < n; i++)
                Jown[i] = H[i * n + i] + c->joint[i].inertia_extra;
        } else {
            for (int i = 0; i < n; i++) {
                double e[HIL_NJ] = {0};
                e[i] = 1.0;
                hil_chol_solve(n, L, e);
                Jown[i] = 1.0 / e[i];
            }
        }
    }

    /* Set points and the acceleration each joint's PI asks for. */
    double acc[HIL_NJ], s_new[HIL_NJ], ff[HIL_NJ], r_all[HIL_NJ];
    for (int i = 0; i < n; i++) {
        const joints_joint_config_t *jc = &c->joint[i];
        const double theta = j->truth.theta[i];
        const double w = j->truth.theta_dot[i];

        /* Sensors. */
        out->theta_meas[i] = quantise(theta, 2.0 * M_PI / ldexp(1.0, (int)jc->encoder_bits));
        out->theta_dot_meas[i] = w + jc->rate_noise * noise[i];
        const double wm = out->theta_dot_meas[i];

        /* Set point: command, or the ramp to zero; slewed at accel_max. */
        double r;
        if (out->watchdog || out->hold)
            r = move_toward_zero(j->sp[i], c->hold_decel * T);
        else
            r = j->sp[i] + clamp(j->cmd[i] - j->sp[i], -c->accel_max * T, c->accel_max * T);
        double vmax = j->robot.theta_dot_max[i];
        if (fabs(r) > vmax || (!out->watchdog && !out->hold && fabs(j->cmd[i]) > vmax)) {
            r = clamp(r, -vmax, vmax);
            out->flags_rate |= 1u << i;
        }
        /* Angle limits on the predicted stopping position. */
        double up = brake_rate(j->robot.theta_max[i] - c->limit_margin - out->theta_meas[i], c->limit_decel,
                               c->limit_latency, 0.1 * c->limit_margin);
        double dn = brake_rate(out->theta_meas[i] - (j->robot.theta_min[i] + c->limit_margin), c->limit_decel,
                               c->limit_latency, 0.1 * c->limit_margin);
        if (r > up || r < -dn) {
            r = clamp(r, -dn, up);
            out->flags_angle |= 1u << i;
        }
        /* the set point's own acceleration, fed forward: a ramp (slew,
         * hold, braking) is then followed without the lag that the
         * weighted PI alone would build up and release as overshoot */
        double r_acc = clamp(r - j->sp[i], -c->hold_decel * T, c->hold_decel * T) / T;
        j->sp[i] = r;
        r_all[i] = r;
        out->theta_dot_sp[i] = r;

        /* PI on rate in units of rate per cycle: the acceleration this
         * joint needs, alpha (b r - w) + s per T, s += beta (r - w). */
        s_new[i] = j->s[i] + c->beta * (r - wm);
        acc[i] = (c->alpha * (c->setpoint_weight * r - wm) + s_new[i]) / T + r_acc;
        ff[i] = c->friction_ff * friction_at(c, i, Jown[i], wm);
    }

    /* Torques that give those accelerations on the coupled, free-floating
     * arm: tau = H*(theta) acc (+ friction feedforward). Scheduling each
     * joint on its own inertia alone ignores that a joint's torque also
     * accelerates the others and that the carrier recoils; the coupled
     * loop then has gains several times the design (docs/JOINTS_GYRO.md). */
    double tq[HIL_NJ], bias[HIL_NJ], wm_all[HIL_NJ];
    for (int i = 0; i < n; i++) {
        tq[i] = 0.0;
        for (int k = 0; k < n; k++)
            tq[i] += H[i * n + k] * acc[k];
        tq[i] += c->joint[i].inertia_extra * acc[i];
        wm_all[i] = out->theta_dot_meas[i];
    }
    /* The velocity-product torques of the moving arm (Coriolis, centrifugal,
     * and the carrier's recoil), fed forward with the friction: the other
     * joints' motion then does not push a joint off its rate. */
    if (joints_bias_torque(&j->robot, j->truth.theta, wm_all, bias) != 0)
        memset(bias, 0, sizeof bias);
    for (int i = 0; i < n; i++)
        ff[i] += bias[i];
    /* Torque limits: scale the whole acceleration vector down until every
     * joint is within its limit, so that the joints stay coordinated (no
     * joint is driven by another's saturation). */
    double scale = 1.0;
    for (int i = 0; i < n; i++) {
        double lim = fmax(c->joint[i].tau_max - fabs(ff[i]), 0.0);
        if (fabs(tq[i]) > lim)
            scale = fmin(scale, lim / fabs(tq[i]));
    }
    for (int i = 0; i < n; i++) {
        const joints_joint_config_t *jc = &c->joint[i];
        double Hii = H[i * n + i] + jc->inertia_extra;
        double u = clamp(scale * tq[i] + ff[i], -jc->tau_max, jc->tau_max);
        if (scale < 1.0) {
            /* Anti-windup: no integration while the output is limited. */
            double lim = fmax(jc->tau_max - fabs(ff[i]), 0.0);
            if (fabs(tq[i]) * scale >= lim * (1.0 - 1e-9))
                out->flags_torque |= 1u << i; /* the joint whose limit binds */
            s_new[i] = j->s[i];
        }
        /* The integrator's steady state is alpha (1 - b) r plus what the
         * friction residue needs; bound it by what full torque could. */
        double s_lim = c->alpha * (1.0 - c->setpoint_weight) * fabs(r_all[i]) + jc->tau_max * T / Hii;
        j->s[i] = clamp(s_new[i], -s_lim, s_lim);
        out->tau_motor[i] = u;
        out->inertia[i] = Hii;

        /* Friction over the hold: Coulomb regularised to a slope that
         * takes at most friction_stop of the rate away in one cycle
         * (f_c = clamp(friction_stop Jown w / T, +-coulomb), Jown the
         * inertia the joint's own torque sees), so that friction, applied
         * for 25 ms on 5-10 ms old truth and to a joint coupled to five
         * others, opposes motion without ever reversing it or chattering;
         * viscous implicit in the rate at the end of the cycle. */
        const double w = j->truth.theta_dot[i];
        const double Jf = Jown[i];
        double f_c = friction_at(c, i, Jf, w) - jc->viscous * w;
        double w_next = (w + (u - f_c) * T / Jf) / (1.0 + jc->viscous * T / Jf);
        out->tau[i] = u - f_c - jc->viscous * w_next;
    }
}
