/* The rig's delay and lag compensation (rig/rig_comp.c, rig_step() with
 * [servo] compensate; docs/RIG.md, "Delay compensation"):
 *  - the servo model driven by rig_comp_weights() of exact samples of a
 *    smooth trajectory reproduces it (the inverse is exact), and driven by
 *    the trajectory itself lags it as the model's impulse response predicts
 *    (mean delay L, second moment M2: |q - x(t - L)| <= A M2 / 2);
 *  - the whole rig on seeded random jerk-bounded relative motions, the
 *    truth at 100 Hz: with compensation the equivalence error (from the
 *    robots' joints against the analytic truth) stays within the first
 *    neglected Taylor term of the prediction, passed through the inverse
 *    and the servo; without, it is the lag's;
 *  - every command the compensated rig sends passes the independent
 *    supervisor oracle (tests/test_rig_sup.h), and it faults no more than
 *    the uncompensated rig on the same motion. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/test_rig_sup.h"
#include "tests/testrand.h"
#include "tests/testscale.h"

static double urand(double lo, double hi) { return lo + (rnd() + 1.0) * 0.5 * (hi - lo); }

static rig_robot_t fast_robot(void)
{
    rig_robot_t r;
    memset(&r, 0, sizeof r);
    for (int j = 0; j < RIG_NJ; j++) {
        r.q_min[j] = -10;
        r.q_max[j] = 10;
        r.qd_max[j] = 100;
        r.qdd_max[j] = 1e5;
    }
    return r;
}

/* A random servo: delay 0..10 cycles, the lag of the given order. */
static rig_servo_config_t random_servo(int order)
{
    rig_servo_config_t c = {.cycle = 0.004, .order = order, .compensate = 1};
    c.delay = c.cycle * (double)(int)urand(0.0, 10.99);
    c.tau = urand(0.004, 0.040);
    c.omega_n = urand(30.0, 120.0);
    c.zeta = urand(0.6, 1.2);
    return c;
}

/* The lag's impulse response (no delay, unsaturated), by the model itself:
 * its gain sum |h|, mean lag and second moment about it (s, s^2). */
static void servo_moments(const rig_servo_config_t *c0, double *gain, double *mean, double *m2)
{
    rig_servo_config_t c = *c0;
    c.delay = 0.0;
    rig_robot_t r = fast_robot();
    double q0[RIG_NJ] = {0}, one[RIG_NJ] = {1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3}, prev = 0.0, g = 0.0, m = 0.0, h[4000];
    rig_servo_t s;
    rig_servo_init(&s, &c, &r, q0);
    for (int n = 0; n < 4000; n++) { /* step response (small: unsaturated); its differences, the impulse response */
        rig_servo_step(&s, one);
        h[n] = (s.q[0] - prev) * 1e3;
        prev = s.q[0];
        g += fabs(h[n]);
        m += h[n] * n * c.cycle;
    }
    double v = 0.0;
    for (int n = 0; n < 4000; n++)
        v += fabs(h[n]) * (n * c.cycle - m) * (n * c.cycle - m);
    *gain = g;
    *mean = m;
    *m2 = v;
}

/* Per joint: a sum of three sinusoids. */
typedef struct wave {
    double A[RIG_NJ][3], w[RIG_NJ][3], ph[RIG_NJ][3];
} wave_t;

static void wave_draw(wave_t *wv, double amp)
{
    for (int j = 0; j < RIG_NJ; j++)
        for (int k = 0; k < 3; k++) {
            wv->w[j][k] = urand(0.5, 6.0);
            wv->A[j][k] = amp * urand(0.0, 1.0);
            wv->ph[j][k] = urand(-M_PI, M_PI);
        }
}

/* d-th derivative at t. */
static double wave_at(const wave_t *wv, int j, double t, int d)
{
    double x = 0.0;
    for (int k = 0; k < 3; k++) {
        double w = wv->w[j][k], a = wv->A[j][k] * pow(w, d), ph = wv->ph[j][k] + w * t + d * M_PI / 2;
        x += a * sin(ph);
    }
    return x;
}

static double wave_bound(const wave_t *wv, int j, int d)
{
    double b = 0.0;
    for (int k = 0; k < 3; k++)
        b += wv->A[j][k] * pow(wv->w[j][k], d);
    return b;
}

START_TEST(test_servo_inverse_and_lag)
{
    rng_seed(1901);
    rig_robot_t r = fast_robot();
    double worst_inv = 0.0, worst_lag_ratio = 0.0;
    for (int trial = 0; trial < t_cases(600); trial++) {
        const int order = trial % 3;
        rig_servo_config_t c = random_servo(order);
        const int nd = rig_servo_ndelay(&c);
        double w[RIG_COMP_NS];
        const int ns = rig_comp_weights(&c, w);
        ck_assert_double_eq_tol(w[0] + w[1] + w[2], 1.0, 1e-12);
        wave_t wv;
        wave_draw(&wv, 0.05);
        double gain, mean, m2;
        servo_moments(&c, &gain, &mean, &m2);
        const double L = nd * c.cycle + mean, dt = c.cycle;
        /* compensated: commands from exact samples; uncompensated: the samples themselves */
        rig_servo_t sc, su;
        double q0[RIG_NJ];
        for (int j = 0; j < RIG_NJ; j++)
            q0[j] = wave_at(&wv, j, 0.0, 0);
        rig_servo_init(&sc, &c, &r, q0);
        rig_servo_init(&su, &c, &r, q0);
        for (int m = 1; m < 1500; m++) {
            double cmd[RIG_NJ], x[RIG_NJ];
            for (int j = 0; j < RIG_NJ; j++) {
                cmd[j] = 0.0;
                for (int i = 0; i < ns; i++)
                    cmd[j] += w[i] * wave_at(&wv, j, (m + nd - i) * dt, 0);
                x[j] = wave_at(&wv, j, m * dt, 0);
            }
            rig_servo_step(&sc, cmd);
            rig_servo_step(&su, x);
            if (m * dt < 3.0)
                continue; /* the start's transient: the model began at rest */
            for (int j = 0; j < RIG_NJ; j++) {
                double e = fabs(sc.q[j] - x[j]);
                worst_inv = fmax(worst_inv, e);
                ck_assert_msg(e <= 1e-9, "order %d joint %d: compensated error %.3g rad", order, j, e);
                /* the lag: within the first neglected term of x(t - L) */
                double bound = 0.5 * wave_bound(&wv, j, 2) * m2 + 1e-12;
                double lag = fabs(su.q[j] - wave_at(&wv, j, m * dt - L, 0));
                worst_lag_ratio = fmax(worst_lag_ratio, lag / bound);
                ck_assert_msg(lag <= bound, "order %d joint %d: %.3g rad off x(t - L), bound %.3g", order, j, lag,
                              bound);
            }
        }
    }
    printf("rig_comp servo: %d trajectories, compensated error %.2e rad, lag residual %.2f of its bound\n",
           t_cases(600), worst_inv, worst_lag_ratio);
}
END_TEST

/* ---- the whole rig ------------------------------------------------------------------ */

/* A random relative motion of E in G (hold mode): p_GE = (0.35; 0; 0) m
 * plus three sinusoids per axis, E turned about one fixed random axis by
 * three sinusoids, all under a quintic envelope over the first second
 * (from rest); the target drifts at a constant velocity. */
typedef struct motion {
    double A[4][3], w[4][3], ph[4][3]; /* x, y, z, angle */
    hil_vec3_t axis, v_t;
    hil_xform_t T_IT0, T_TG;
} motion_t;

#define ENV_S 1.0

static void motion_draw(motion_t *mo, const rig_config_t *cfg, double vmax, double wmax)
{
    for (int a = 0; a < 4; a++)
        for (int k = 0; k < 3; k++) {
            mo->w[a][k] = urand(0.5, 4.0);
            mo->A[a][k] = (a < 3 ? vmax : wmax) * urand(0.0, 1.0) / mo->w[a][k];
            mo->ph[a][k] = urand(-M_PI, M_PI);
        }
    mo->axis = hil_v3_normalize(hil_v3(rnd(), rnd(), rnd()));
    mo->v_t = hil_v3(0.005 * rnd(), 0.005 * rnd(), 0.005 * rnd());
    mo->T_IT0 = hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat(1.0, 0.1 * rnd(), 0.1 * rnd(), 0.1 * rnd()))),
                          hil_v3(rnd(), rnd(), rnd()));
    mo->T_TG = cfg->T_TG;
}

/* The envelope's value: 0 at rest to 1 at ENV_S. */
static double envelope(double t)
{
    double u = t >= ENV_S ? 1.0 : (t <= 0.0 ? 0.0 : t / ENV_S);
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

static double motion_coord(const motion_t *mo, int a, double t)
{
    double x = 0.0;
    for (int k = 0; k < 3; k++)
        x += mo->A[a][k] * (sin(mo->w[a][k] * t + mo->ph[a][k]) - sin(mo->ph[a][k]));
    return envelope(t) * x;
}

/* Bound of the d-th derivative of coordinate a, past the envelope. */
static double motion_bound(const motion_t *mo, int a, int d)
{
    double b = 0.0;
    for (int k = 0; k < 3; k++)
        b += mo->A[a][k] * pow(mo->w[a][k], d);
    return b;
}

static hil_xform_t motion_T_GE(const motion_t *mo, double t)
{
    hil_vec3_t p = hil_v3(0.35 + motion_coord(mo, 0, t), motion_coord(mo, 1, t), motion_coord(mo, 2, t));
    return hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(mo->axis, motion_coord(mo, 3, t)))), p);
}

static void motion_poses(const motion_t *mo, double t, hil_xform_t *T_IE, hil_xform_t *T_IT)
{
    *T_IT = mo->T_IT0;
    T_IT->p = hil_v3_axpy(mo->T_IT0.p, t, mo->v_t);
    *T_IE = hil_xform_mul(hil_xform_mul(*T_IT, mo->T_TG), motion_T_GE(mo, t));
}

/* PLANT_TRUTH at t: velocities by central differences over 1e-5 s
 * (error J h^2 / 6, far below what is asserted). */
static void motion_truth(const motion_t *mo, int64_t t_us, rig_truth_t *tr)
{
    const double t = (double)t_us * 1e-6, h = 1e-5;
    hil_xform_t E, T, Em, Tm, Ep, Tp;
    motion_poses(mo, t, &E, &T);
    motion_poses(mo, t - h, &Em, &Tm);
    motion_poses(mo, t + h, &Ep, &Tp);
    memset(tr, 0, sizeof *tr);
    tr->utime = t_us;
    tr->pe_I = E.p;
    tr->q_IE = hil_mat3_to_quat(E.R);
    tr->ve_I = hil_v3_scale(hil_v3_sub(Ep.p, Em.p), 0.5 / h);
    tr->omegae_I = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(Ep.R, hil_m3_transpose(Em.R)))), 0.5 / h);
    tr->rt_I = T.p;
    tr->q_IT = hil_mat3_to_quat(T.R);
    tr->vt_I = mo->v_t;
    tr->omegat_I = hil_v3_zero();
}

typedef struct rig_run {
    double err_m, err_rad; /* peaks after the envelope, against the analytic truth */
    double pred_m;         /* uncompensated: the peak of |p_EG(t) - p_EG(t - L)| */
    double resid_m;        /* uncompensated: peak of | error - that | */
    int faults, unsafe;
} rig_run_t;

static rig_run_t run_motion(const rig_config_t *cfg, const motion_t *mo, double end_s, double L, int check_from)
{
    rig_t *rig = rig_create(cfg);
    ck_assert_ptr_nonnull(rig);
    rig_run_t res = {0};
    const int64_t cyc = llround(cfg->servo.cycle * 1e6), truth_period = 10000;
    int64_t next_truth = 0;
    double q_prev[2][RIG_NJ], qd_prev[2][RIG_NJ];
    int have_prev = 0;
    for (int64_t t = 0; t <= (int64_t)(end_s * 1e6); t += cyc) {
        while (next_truth <= t) {
            rig_truth_t tr;
            motion_truth(mo, next_truth, &tr);
            ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
            next_truth += truth_period;
        }
        rig_out_t o;
        rig_step(rig, t, &o);
        if (o.fault != RIG_FAULT_NONE)
            res.faults++;
        if (o.state == RIG_SUP_TRACKING && have_prev) {
            const char *why = NULL;
            double q[2][RIG_NJ];
            memcpy(q, o.q_cmd, sizeof q);
            if (sup_oracle(cfg, q_prev, qd_prev, q, &why)) {
                if (res.unsafe++ == 0)
                    fprintf(stderr, "unsafe command at %.3f s: %s\n", t * 1e-6, why);
            }
        }
        if (o.state == RIG_SUP_TRACKING) {
            memcpy(q_prev, o.q_cmd, sizeof q_prev);
            memcpy(qd_prev, o.qd_cmd, sizeof qd_prev);
            have_prev = 1;
        }
        const double ts = t * 1e-6;
        if (check_from && ts >= ENV_S + 0.5 && o.state == RIG_SUP_TRACKING) {
            rig_geom_t g;
            rig_geom_eval(cfg, (const double(*)[RIG_NJ])o.q, &g);
            hil_xform_t rel_act = hil_xform_mul(hil_xform_inverse(g.T_LE), g.T_LG);
            hil_xform_t rel_true = hil_xform_inverse(motion_T_GE(mo, ts));
            double e = hil_v3_norm(hil_v3_sub(rel_act.p, rel_true.p));
            res.err_m = fmax(res.err_m, e);
            res.err_rad =
                fmax(res.err_rad, hil_quat_angle_between(hil_mat3_to_quat(rel_act.R), hil_mat3_to_quat(rel_true.R)));
            hil_xform_t rel_then = hil_xform_inverse(motion_T_GE(mo, ts - L));
            double d = hil_v3_norm(hil_v3_sub(rel_then.p, rel_true.p));
            res.pred_m = fmax(res.pred_m, d);
            res.resid_m = fmax(res.resid_m, fabs(e - d));
        }
    }
    rig_destroy(rig);
    return res;
}

START_TEST(test_rig_tracks_within_taylor_bound)
{
    rig_config_t cfg0;
    sup_load_default(&cfg0);
    cfg0.mode = RIG_MODE_HOLD;
    rng_seed(1902);
    const double T = 0.010; /* s, the truth's period */
    double worst_ratio = 0.0, worst_on = 0.0, worst_off = 0.0, worst_resid_ratio = 0.0;
    int n = 0;
    for (int trial = 0; trial < t_cases(36); trial++) {
        const int order = trial % 3;
        rig_config_t cfg = cfg0;
        cfg.servo = random_servo(order);
        motion_t mo;
        motion_draw(&mo, &cfg, 0.02, 0.05);
        double gain, mean, m2, w[RIG_COMP_NS];
        servo_moments(&cfg.servo, &gain, &mean, &m2);
        rig_comp_weights(&cfg.servo, w);
        const double L = cfg.servo.delay + mean, dt = cfg.servo.cycle;
        /* the lead's coefficients on the prediction error's first and second derivatives */
        double c1 = 0.0, c2 = 0.0;
        if (order == 1) {
            double a = exp(-dt / cfg.servo.tau);
            c1 = a * dt / (1.0 - a);
        } else if (order == 2) {
            c1 = 2.0 * cfg.servo.zeta / cfg.servo.omega_n;
            c2 = 1.0 / (cfg.servo.omega_n * cfg.servo.omega_n);
        }
        /* jerk of E (translation, and turn times the lever to G), the prediction's horizon, the bound */
        double Jp = 0.0, lever = 0.0, Ap = 0.0;
        for (int a = 0; a < 3; a++) {
            Jp += motion_bound(&mo, a, 3) * motion_bound(&mo, a, 3);
            Ap += motion_bound(&mo, a, 2) * motion_bound(&mo, a, 2);
            lever += pow(fabs(a == 0 ? 0.35 : 0.0) + motion_bound(&mo, a, 0) * 2.0, 2);
        }
        Jp = sqrt(Jp);
        Ap = sqrt(Ap);
        lever = sqrt(lever);
        const double Jr = motion_bound(&mo, 3, 3); /* the turn about the fixed axis */
        const double h = T + cfg.servo.delay;
        const double K = (h * h * h / 6.0 + T * h * h / 4.0) + c1 * (h * h / 2.0 + T * h / 2.0) + c2 * (h + T / 2.0);
        const double bound_m = gain * K * (Jp + Jr * lever) + 1e-9, bound_rad = gain * K * Jr + 1e-9;
        cfg.servo.compensate = 1;
        rig_run_t on = run_motion(&cfg, &mo, 3.0, L, 1);
        cfg.servo.compensate = 0;
        rig_run_t off = run_motion(&cfg, &mo, 3.0, L, 1);
        ck_assert_int_eq(off.faults, 0);
        ck_assert_int_eq(on.faults, 0);
        ck_assert_int_eq(on.unsafe, 0);
        ck_assert_msg(on.err_m <= bound_m, "trial %d order %d: %.4g mm beyond the bound %.4g mm", trial, order,
                      on.err_m * 1e3, bound_m * 1e3);
        ck_assert_msg(on.err_rad <= bound_rad, "trial %d order %d: %.4g rad beyond the bound %.4g rad", trial, order,
                      on.err_rad, bound_rad);
        /* uncompensated: the lag's error, |p(t) - p(t - L)|, to within its second-order terms (the lag's
         * second moment, the truth's linear extrapolation over up to T, the turn's share through the lever) */
        const double Ar = motion_bound(&mo, 3, 2);
        const double resid_bound = gain * (Ap + Ar * lever) * (0.5 * m2 + 0.5 * T * T) + 1e-9;
        ck_assert_msg(off.resid_m <= resid_bound, "trial %d order %d: uncompensated %.4g mm off the lag's %.4g mm",
                      trial, order, off.resid_m * 1e3, resid_bound * 1e3);
        ck_assert_double_ge(off.err_m, on.err_m);
        worst_ratio = fmax(worst_ratio, on.err_m / bound_m);
        worst_resid_ratio = fmax(worst_resid_ratio, off.resid_m / resid_bound);
        worst_on = fmax(worst_on, on.err_m);
        worst_off = fmax(worst_off, off.err_m);
        n++;
    }
    printf("rig_comp rig: %d motions, compensated peak %.4f mm (%.2f of its bound), uncompensated %.3f mm "
           "(lag residual %.2f of its bound)\n",
           n, worst_on * 1e3, worst_ratio, worst_off * 1e3, worst_resid_ratio);
}
END_TEST

START_TEST(test_compensated_commands_safe)
{
    /* fast motions near the limits: the lead is limited, never sent past the supervisor's limits, and the
     * compensated rig faults only where the uncompensated one does */
    rig_config_t cfg;
    sup_load_default(&cfg);
    rng_seed(1903);
    long on_faults = 0, off_faults = 0, unsafe = 0;
    for (int trial = 0; trial < t_cases(60); trial++) {
        motion_t mo;
        motion_draw(&mo, &cfg, urand(0.05, 0.3), urand(0.1, 1.0));
        cfg.servo.compensate = 1;
        rig_run_t on = run_motion(&cfg, &mo, 3.0, 0.0, 0);
        cfg.servo.compensate = 0;
        rig_run_t off = run_motion(&cfg, &mo, 3.0, 0.0, 0);
        unsafe += on.unsafe;
        on_faults += on.faults > 0;
        off_faults += off.faults > 0;
        ck_assert_int_eq(on.unsafe, 0);
        if (off.faults == 0)
            ck_assert_msg(on.faults == 0, "trial %d: compensated rig faulted where the uncompensated did not", trial);
    }
    printf("rig_comp safety: 60 fast motions, %ld unsafe commands, faulted: %ld compensated, %ld uncompensated\n",
           unsafe, on_faults, off_faults);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_comp");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_servo_inverse_and_lag);
    tcase_add_test(tc, test_rig_tracks_within_taylor_bound);
    tcase_add_test(tc, test_compensated_commands_safe);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}
