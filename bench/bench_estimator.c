/* Cost and convergence of the mass-property estimator (estimator/estimator.h)
 * on synthetic runs of the model library (estimator/est_synth.h): the
 * paper scenario's arm start, nominal values (Eq. 58) and target drift, the
 * paper's 4 Hz camera.
 *
 *   update_us_<method>          median cost of one est_update over a 120 s run (us; best of 5)
 *   update_max_us_<method>      largest single update (us; best of 5: a shared machine preempts)
 *   converge_s_<method>_<run>   noise-free: the time from which m0 stays within
 *                               1 % of the truth and b0 within 5 mm (-1: never)
 *   final_noisefree_<method>_<run>  the final errors without noise
 *   final_<method>_<run>        with 1 mm camera noise (seed 1): final m0 and b0
 *                               errors and the reported Cramer-Rao sigmas
 *   sigma_m0_below_8kg_s_<method>_<run>  with noise: when the reported sigma of m0
 *                               first drops to 8 kg (-1: never)
 *
 * Runs: "approach" (60 s resolved-rate approach, 0.45 m) and "manoeuvre"
 * (60 s identification manoeuvre, then the same approach). Prints "name
 * value" lines (docs/ESTIMATOR.md). Run from the repository root (make bench
 * does). */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/hil_rand.h"
#include "common/hil_robot.h"
#include "estimator/est_synth.h"
#include "estimator/estimator.h"

#define MAXPTS 2000

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void synth_cfg(est_synth_cfg_t *c, int manoeuvre)
{
    static const double th0[6] = {2.6, 0.9, -2.0, 0.5, 1.0, 0.3};
    static const double per[6] = {60, 30, 20, 20, 20, 20}, amp[6] = {-1, 1, 1, 0, 0, 0};
    memset(c, 0, sizeof *c);
    c->duration_s = manoeuvre ? 120.0 : 60.0;
    c->dt_cam_s = 0.25;
    c->dt_int_s = 0.005;
    memcpy(c->theta0, th0, sizeof th0);
    c->q_IB0 = hil_quat(1, 0, 0, 0);
    c->v_t_I = hil_v3(0.002, -0.001, 0.0005);
    c->goal_offset_I = hil_v3_scale(hil_v3_normalize(hil_v3(-0.35, -0.2, -0.2)), 0.45);
    c->k_approach = 0.08;
    if (manoeuvre) {
        c->approach_start_s = 60.0;
        c->excite.enabled = 1;
        c->excite.duration_s = 60.0;
        c->excite.sharpness = 4.0;
        memcpy(c->excite.amp_frac, amp, sizeof amp);
        memcpy(c->excite.period_s, per, sizeof per);
    }
}

static int load_cfg(est_method_t m, est_config_t *c)
{
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load("config/estimator.ini", &err);
    if (!cfg || est_config_load(cfg, m, c, &err) != 0) {
        fprintf(stderr, "bench_estimator: %s\n", err->message);
        g_error_free(err);
        hil_config_destroy(cfg);
        return -1;
    }
    hil_config_destroy(cfg);
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Feed the run; noise sigma_p (0: none). Returns the convergence time;
 * *t_sigma8: the first time sigma_m0 <= 8 kg (-1: never). */
static double run(const est_config_t *c, const hil_robot_t *rb, const est_synth_pt_t *pts, int n, double sigma_p,
                  double *cost_median_us, double *cost_max_us, double *t_sigma8, est_estimate_t *last)
{
    static double cost[MAXPTS];
    est_t *est = est_create(c, rb, 680.0, hil_v3(0.5, 0.0, 0.8));
    hil_rand_t r;
    hil_rand_seed(&r, 1, 11);
    double t_conv = -1.0, worst = 0.0;
    if (t_sigma8)
        *t_sigma8 = -1.0;
    for (int k = 0; k < n; k++) {
        est_sample_t s;
        hil_vec3_t np =
            hil_v3(sigma_p * hil_rand_normal(&r), sigma_p * hil_rand_normal(&r), sigma_p * hil_rand_normal(&r));
        est_synth_sample(&pts[k], np, hil_v3_zero(), 0, &s);
        double t0 = wall_s();
        est_update(est, &s, last);
        double dt = wall_s() - t0;
        cost[k] = dt;
        worst = fmax(worst, dt);
        if (t_sigma8 && *t_sigma8 < 0.0 && last->sigma_m0 > 0.0 && last->sigma_m0 <= 8.0)
            *t_sigma8 = s.t;
        int ok = fabs(last->m0 - 648.0) <= 6.48 && hil_v3_norm(hil_v3_sub(last->b0_B, rb->b[0])) <= 5e-3;
        if (ok && t_conv < 0.0)
            t_conv = s.t;
        else if (!ok)
            t_conv = -1.0;
    }
    est_destroy(est);
    qsort(cost, (size_t)n, sizeof cost[0], cmp_double);
    if (cost_median_us)
        *cost_median_us = cost[n / 2] * 1e6;
    if (cost_max_us)
        *cost_max_us = worst * 1e6;
    return t_conv;
}

int main(void)
{
    hil_robot_t rb;
    GError *err = NULL;
    if (hil_robot_load("config/robot/table1.ini", &rb, &err) != 0) {
        fprintf(stderr, "bench_estimator: %s\n", err->message);
        return 1;
    }
    const char *runs[2] = {"approach", "manoeuvre"};
    est_synth_pt_t *pts = g_new0(est_synth_pt_t, MAXPTS);
    for (int w = 0; w < 2; w++) {
        est_synth_cfg_t sc;
        synth_cfg(&sc, w);
        int n;
        if (est_synth_run(&rb, &sc, pts, MAXPTS, &n) != 0) {
            fprintf(stderr, "bench_estimator: synthetic run failed\n");
            return 1;
        }
        for (int m = 0; m < EST_NMETHODS; m++) {
            est_config_t c;
            if (load_cfg((est_method_t)m, &c) != 0)
                return 1;
            c.v_t_I = sc.v_t_I;
            est_estimate_t e;
            double mean_us = 0.0, max_us = 0.0;
            if (w == 1) {
                /* cost: the best of 5 passes over the 120 s run */
                double best = INFINITY, bmax = INFINITY;
                for (int rep = 0; rep < 5; rep++) {
                    run(&c, &rb, pts, n, 1e-3, &mean_us, &max_us, NULL, &e);
                    best = fmin(best, mean_us);
                    bmax = fmin(bmax, max_us);
                }
                printf("update_us_%s %.2f\n", est_method_name(m), best);
                printf("update_max_us_%s %.2f\n", est_method_name(m), bmax);
            }
            double tc = run(&c, &rb, pts, n, 0.0, NULL, NULL, NULL, &e);
            printf("converge_s_%s_%s %.2f\n", est_method_name(m), runs[w], tc);
            printf("final_noisefree_%s_%s dm0 %+.3f kg db0 %+.3f %+.3f %+.3f mm status %s\n", est_method_name(m),
                   runs[w], e.m0 - 648.0, (e.b0_B.x - rb.b[0].x) * 1e3, (e.b0_B.y - rb.b[0].y) * 1e3,
                   (e.b0_B.z - rb.b[0].z) * 1e3, est_status_name(e.status));
            double ts8;
            run(&c, &rb, pts, n, 1e-3, NULL, NULL, &ts8, &e);
            printf("sigma_m0_below_8kg_s_%s_%s %.2f\n", est_method_name(m), runs[w], ts8);
            printf("final_%s_%s dm0 %+.1f kg (sigma %.1f) db0 %+.1f %+.1f %+.1f mm (sigma %.1f %.1f %.1f) status %s\n",
                   est_method_name(m), runs[w], e.m0 - 648.0, e.sigma_m0, (e.b0_B.x - rb.b[0].x) * 1e3,
                   (e.b0_B.y - rb.b[0].y) * 1e3, (e.b0_B.z - rb.b[0].z) * 1e3, e.sigma_b0_B[0] * 1e3,
                   e.sigma_b0_B[1] * 1e3, e.sigma_b0_B[2] * 1e3, est_status_name(e.status));
        }
    }
    g_free(pts);
    return 0;
}
