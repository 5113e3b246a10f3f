/* Benchmarks of the rig's core (docs/RIG.md, "Measured"):
 *  - rig_ik_all / rig_ik_nearest / rig_step cost against the 4 ms cycle;
 *  - the equivalence error during the scripted approach as a function of
 *    the transport delay (the table of docs/RIG.md);
 *  - the supervisor's long run: 3,000,000 targets in 30,000 random and
 *    adversarial streams ($BENCH_RIG_STREAMS sets the count), zero unsafe
 *    commands (the test runs 1,000,000).
 * Prints `bench_rig key value` lines; exits 1 if an unsafe command got
 * through or the rig step misses its budget by far. */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rig/rig.h"
#include "tests/test_rig_sup.h"
#include "tests/testrand.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct run {
    double err_m, err_rad; /* peaks during the approach */
    double rms_m;
    int faults;
} run_t;

static run_t run_script(const rig_config_t *cfg)
{
    rig_script_t sc = rig_script_default(cfg);
    rig_t *rig = rig_create(cfg);
    run_t r = {0};
    double sum = 0.0;
    long n = 0;
    int64_t next_truth = 0, cyc = llround(cfg->servo.cycle * 1e6);
    for (int64_t t = 0; t <= (int64_t)((sc.duration + 5.0) * 1e6); t += cyc) {
        while (next_truth <= t) {
            rig_truth_t tr;
            rig_script_truth(&sc, next_truth, &tr);
            rig_set_truth(rig, &tr);
            next_truth += 10000;
        }
        rig_out_t o;
        rig_step(rig, t, &o);
        r.faults += o.fault != RIG_FAULT_NONE;
        if (t > 500000 && t < (int64_t)(sc.duration * 1e6)) {
            r.err_m = fmax(r.err_m, o.track_err_m);
            r.err_rad = fmax(r.err_rad, o.track_err_rad);
            sum += o.track_err_m * o.track_err_m;
            n++;
        }
    }
    r.rms_m = sqrt(sum / (double)(n ? n : 1));
    rig_destroy(rig);
    return r;
}

int main(void)
{
    rig_config_t cfg;
    sup_load_default(&cfg);
    int bad = 0;

    /* ---- IK and step cost ---- */
    rng_seed(41);
    const int N = 200000;
    static double qs[1000][RIG_NJ];
    hil_xform_t Ts[1000];
    for (int i = 0; i < 1000; i++) {
        for (int j = 0; j < RIG_NJ; j++)
            qs[i][j] = cfg.robot[0].q_min[j] + (rnd() + 1.0) * 0.5 * (cfg.robot[0].q_max[j] - cfg.robot[0].q_min[j]);
        Ts[i] = rig_fk(&cfg.robot[0], qs[i]);
    }
    double sol[RIG_NSOL][RIG_NJ], q[RIG_NJ], sink = 0.0;
    double t0 = now_s();
    for (int i = 0; i < N; i++) {
        sink += rig_ik_all(&cfg.robot[0], Ts[i % 1000], qs[(i + 1) % 1000], sol);
        sink += sol[0][0];
    }
    double t_all = (now_s() - t0) / N;
    t0 = now_s();
    for (int i = 0; i < N; i++) {
        sink += rig_ik_nearest(&cfg.robot[0], Ts[i % 1000], qs[i % 1000], q);
        sink += q[0];
    }
    double t_near = (now_s() - t0) / N;
    printf("bench_rig ik_all_us %.3f\n", t_all * 1e6);
    printf("bench_rig ik_nearest_us %.3f\n", t_near * 1e6);

    const int64_t cyc = llround(cfg.servo.cycle * 1e6);
    for (int comp = 1; comp >= 0; comp--) {
        rig_config_t c = cfg;
        c.servo.compensate = comp;
        rig_t *rig = rig_create(&c);
        rig_script_t sc = rig_script_default(&c);
        int64_t next_truth = 0;
        long steps = 0;
        t0 = now_s();
        for (int64_t t = 0; t <= 60000000; t += cyc, steps++) {
            while (next_truth <= t) {
                rig_truth_t tr;
                rig_script_truth(&sc, next_truth, &tr);
                rig_set_truth(rig, &tr);
                next_truth += 10000;
            }
            rig_out_t o;
            rig_step(rig, t, &o);
            sink += o.q[0][0];
        }
        double t_step = (now_s() - t0) / (double)steps;
        rig_destroy(rig);
        printf("bench_rig rig_step_us %s %.3f (budget %.0f us, %.2f %% of the cycle)\n",
               comp ? "compensated" : "uncompensated", t_step * 1e6, cfg.servo.cycle * 1e6,
               100.0 * t_step / cfg.servo.cycle);
        if (t_step > 0.5 * cfg.servo.cycle)
            bad = 1;
    }

    /* ---- equivalence error vs delay ---- */
    printf("bench_rig delay_table lag | delay_ms | compensate | peak_mm | rms_mm | peak_deg | faults\n");
    const int delays[] = {0, 1, 2, 3, 5, 10, 20, 30};
    for (int comp = 0; comp < 2; comp++)
        for (int lag = 0; lag < 2; lag++)
            for (size_t k = 0; k < sizeof delays / sizeof delays[0]; k++) {
                rig_config_t c = cfg;
                c.servo.delay = delays[k] * c.servo.cycle;
                c.servo.compensate = comp;
                if (lag == 0)
                    c.servo.order = 0;
                run_t r = run_script(&c);
                printf("bench_rig delay_table %s | %.0f | %s | %.4f | %.4f | %.5f | %d\n",
                       lag ? "first order 12 ms" : "none", c.servo.delay * 1e3, comp ? "on" : "off", r.err_m * 1e3,
                       r.rms_m * 1e3, r.err_rad * 180.0 / M_PI, r.faults);
            }

    /* ---- supervisor long run ---- */
    sup_stats_t st;
    t0 = now_s();
    const char *ns = getenv("BENCH_RIG_STREAMS");
    long nstreams = ns && atol(ns) > 0 ? atol(ns) : 30000;
    sup_run_streams(&cfg, nstreams, 100, 4242, &st);
    double t_sup = now_s() - t0;
    sup_print_stats("bench_rig sup", &st);
    printf("bench_rig sup_us_per_target %.3f\n", 1e6 * t_sup / (double)st.targets);
    if (st.unsafe != 0)
        bad = 1;
    printf("bench_rig sink %g\n", sink > 0 ? 1.0 : 0.0);
    return bad;
}
