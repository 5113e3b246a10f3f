/* Gyro emulator core (plant/gyro.h): Allan deviation and mean of long
 * seeded runs against the configured noise, scale factor, quantisation,
 * attitude noise, repeatability. No LCM.
 *
 * Tolerances. The non-overlapping Allan variance at tau = m dt from M
 * clusters is half the mean of the M - 1 squared differences d_k of
 * successive cluster means. The d_k are Gaussian with a lag-one correlation
 * rho and none beyond: rho = -1/2 for white rate noise (successive
 * differences share one cluster mean with opposite signs), +1/4 for a rate
 * random walk (their triangular weights overlap by one cluster). Then
 *   Var(AVAR_hat) / AVAR^2 = (2 + 4 rho^2) / (M - 1),
 * a relative standard deviation of sqrt(3 / (M - 1)) for white noise and
 * 1.5 / sqrt(M - 1) for the random walk; of the deviation (the square root)
 * half of that: 0.87 / sqrt(M - 1) (Lesage and Audoin's 0.87 / sqrt(M) for
 * white FM) and 0.75 / sqrt(M - 1). Each point is checked at 4 x 0.87 /
 * sqrt(M - 1). A mean of n white samples of sigma has sigma / sqrt(n),
 * a sample standard deviation a relative sigma of 1 / sqrt(2 n). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_config.h"
#include "plant/gyro.h"

static gyro_config_t quiet(void)
{
    gyro_config_t c;
    memset(&c, 0, sizeof c);
    c.rate_hz = 100.0;
    c.truth_timeout = 0.1;
    c.bias_B = hil_v3_zero();
    c.scale_ppm = hil_v3_zero();
    return c;
}

/* n samples of axis 0..2 at omega, into y[axis][k] (caller frees). */
static double *run(const gyro_config_t *c, uint64_t seed, size_t n, hil_vec3_t omega)
{
    gyro_t *g = gyro_create(c, seed);
    ck_assert_ptr_nonnull(g);
    double *y = malloc(3 * n * sizeof(double));
    double dt = 1.0 / c->rate_hz;
    for (size_t k = 0; k < n; k++) {
        hil_vec3_t w;
        hil_quat_t q;
        gyro_sample(g, dt, omega, hil_quat_identity(), &w, &q);
        y[k] = w.x;
        y[n + k] = w.y;
        y[2 * n + k] = w.z;
    }
    gyro_destroy(g);
    return y;
}

/* Non-overlapping Allan deviation of y[0..n) at cluster size m; *M clusters. */
static double adev(const double *y, size_t n, size_t m, size_t *M)
{
    size_t nc = n / m;
    double prev = 0.0, acc = 0.0;
    for (size_t c = 0; c < nc; c++) {
        double s = 0.0;
        for (size_t k = 0; k < m; k++)
            s += y[c * m + k];
        s /= (double)m;
        if (c > 0)
            acc += (s - prev) * (s - prev);
        prev = s;
    }
    *M = nc;
    return sqrt(acc / (2.0 * (double)(nc - 1)));
}

static double adev_model(const gyro_config_t *c, double tau)
{
    double q = c->lsb / c->rate_hz;
    return sqrt(c->arw * c->arw / tau + c->rrw * c->rrw * tau / 3.0 + q * q / (4.0 * tau * tau));
}

static void check_allan(const gyro_config_t *c, uint64_t seed, size_t n, const double *taus, int ntau)
{
    double *y = run(c, seed, n, hil_v3_zero());
    for (int a = 0; a < 3; a++)
        for (int t = 0; t < ntau; t++) {
            size_t m = (size_t)llround(taus[t] * c->rate_hz), M;
            double got = adev(y + a * n, n, m, &M);
            double want = adev_model(c, taus[t]);
            double tol = 4.0 * 0.87 / sqrt((double)(M - 1));
            if (a == 0)
                printf("# adev axis %d tau %7.2f s: %.4e, model %.4e (%+.2f %%, tol %.2f %%, M %zu)\n", a, taus[t], got,
                       want, 100.0 * (got / want - 1.0), 100.0 * tol, M);
            ck_assert_msg(fabs(got / want - 1.0) < tol, "axis %d tau %g: adev %g vs model %g (tol %g)", a, taus[t], got,
                          want, tol);
        }
    free(y);
}

START_TEST(test_allan_arw_rrw)
{
    /* Noise large enough to see both slopes within a 2^21-sample run
     * (5.8 h at 100 Hz): crossover at sqrt(3) N / K = 17 s. */
    gyro_config_t c = quiet();
    c.arw = 1e-4;
    c.rrw = 1e-5;
    c.lsb = 1e-5;
    const double taus[] = {0.1, 1.0, 10.0, 100.0};
    check_allan(&c, 1234, (size_t)1 << 21, taus, 4);
}
END_TEST

START_TEST(test_allan_shipped_config)
{
    /* config/gyro.ini: the ARW slope at 0.1..10 s (its RRW crossover is at
     * 500 s, out of reach of a fast test, and checked above). */
    GError *err = NULL;
    const char *r = getenv("HIL_ROOT");
    char path[512];
    snprintf(path, sizeof path, "%s/config/gyro.ini", r ? r : ".");
    hil_config_t *cfg = hil_config_load(path, &err);
    ck_assert_msg(cfg, "%s", err ? err->message : "?");
    gyro_config_t c;
    if (gyro_config_load(cfg, &c, &err) != 0 || hil_config_finish(cfg, &err) != 0)
        ck_abort_msg("%s", err->message);
    hil_config_destroy(cfg);
    const double taus[] = {0.1, 1.0, 10.0};
    check_allan(&c, 99, (size_t)1 << 19, taus, 3);
}
END_TEST

START_TEST(test_bias_mean)
{
    /* Constant bias, no walk: the mean over n samples is bias +- N / sqrt(T). */
    gyro_config_t c = quiet();
    c.arw = 1e-4;
    c.bias_B = hil_v3(2e-4, -1e-4, 5e-5);
    size_t n = (size_t)1 << 20;
    double *y = run(&c, 5, n, hil_v3_zero());
    double T = (double)n / c.rate_hz;
    for (int a = 0; a < 3; a++) {
        double s = 0.0;
        for (size_t k = 0; k < n; k++)
            s += y[a * n + k];
        double mean = s / (double)n, want = hil_v3_get(c.bias_B, a);
        double tol = 4.0 * c.arw / sqrt(T);
        printf("# bias axis %d: mean %.4e, configured %.4e, tol %.1e\n", a, mean, want, tol);
        ck_assert(fabs(mean - want) < tol);
    }
    free(y);
}
END_TEST

START_TEST(test_sample_noise_sigma)
{
    /* White noise per sample: sigma = N / sqrt(dt). */
    gyro_config_t c = quiet();
    c.arw = 3e-5;
    size_t n = 200000;
    double *y = run(&c, 8, n, hil_v3_zero());
    double s2 = 0.0;
    for (size_t k = 0; k < n; k++)
        s2 += y[k] * y[k];
    double sigma = sqrt(s2 / (double)n), want = c.arw * sqrt(c.rate_hz);
    ck_assert(fabs(sigma / want - 1.0) < 4.0 / sqrt(2.0 * (double)n));
    free(y);
}
END_TEST

START_TEST(test_scale_factor)
{
    gyro_config_t c = quiet();
    c.scale_ppm = hil_v3(1000.0, -500.0, 200.0);
    hil_vec3_t w = hil_v3(0.1, -0.2, 0.05);
    double *y = run(&c, 1, 10, w);
    ck_assert_double_eq_tol(y[9], 0.1 * 1.001, 1e-15);
    ck_assert_double_eq_tol(y[10 + 9], -0.2 * 0.9995, 1e-15);
    ck_assert_double_eq_tol(y[20 + 9], 0.05 * 1.0002, 1e-15);
    free(y);
}
END_TEST

START_TEST(test_quantisation)
{
    /* Outputs are whole LSBs; the carried remainder keeps the mean (and the
     * integrated angle) exact to an LSB over the run. */
    gyro_config_t c = quiet();
    c.lsb = 1e-3;
    size_t n = 1000;
    double *y = run(&c, 1, n, hil_v3(0.01234, -0.0005, 0.0));
    double s = 0.0;
    int seen_lo = 0, seen_hi = 0;
    for (size_t k = 0; k < n; k++) {
        ck_assert_double_eq_tol(y[k] / c.lsb, nearbyint(y[k] / c.lsb), 1e-9);
        seen_lo |= fabs(y[k] - 0.012) < 1e-12;
        seen_hi |= fabs(y[k] - 0.013) < 1e-12;
        s += y[k];
    }
    ck_assert(seen_lo && seen_hi);
    ck_assert(fabs(s / (double)n - 0.01234) <= c.lsb / (double)n);
    double s1 = 0.0;
    for (size_t k = 0; k < n; k++)
        s1 += y[n + k];
    ck_assert(fabs(s1 / (double)n + 0.0005) <= c.lsb / (double)n);
    free(y);
}
END_TEST

START_TEST(test_attitude_noise)
{
    gyro_config_t c = quiet();
    c.att_sigma = 1e-4;
    gyro_t *g = gyro_create(&c, 3);
    hil_quat_t q = hil_quat_from_axis_angle(hil_v3(1, 2, 3), 0.7);
    int n = 20000;
    double s2[3] = {0};
    for (int k = 0; k < n; k++) {
        hil_vec3_t w;
        hil_quat_t qm;
        gyro_sample(g, 0.01, hil_v3_zero(), q, &w, &qm);
        ck_assert_double_eq_tol(hil_quat_norm(qm), 1.0, 1e-12);
        hil_vec3_t e = hil_quat_log(hil_quat_mul(hil_quat_conj(q), qm)); /* body-frame error */
        s2[0] += e.x * e.x;
        s2[1] += e.y * e.y;
        s2[2] += e.z * e.z;
    }
    for (int a = 0; a < 3; a++)
        ck_assert(fabs(sqrt(s2[a] / n) / c.att_sigma - 1.0) < 4.0 / sqrt(2.0 * n));
    gyro_destroy(g);
}
END_TEST

START_TEST(test_repeatable_from_seed)
{
    gyro_config_t c = quiet();
    c.arw = 1e-4;
    c.rrw = 1e-6;
    c.att_sigma = 1e-4;
    double *a = run(&c, 77, 1000, hil_v3(0.01, 0, 0));
    double *b = run(&c, 77, 1000, hil_v3(0.01, 0, 0));
    double *d = run(&c, 78, 1000, hil_v3(0.01, 0, 0));
    ck_assert_mem_eq(a, b, 3000 * sizeof(double));
    ck_assert(memcmp(a, d, 3000 * sizeof(double)) != 0);
    /* Turning one noise off does not change the others' draws. */
    gyro_config_t c2 = c;
    c2.att_sigma = 0.0;
    double *e = run(&c2, 77, 1000, hil_v3(0.01, 0, 0));
    ck_assert_mem_eq(a, e, 3000 * sizeof(double));
    free(a);
    free(b);
    free(d);
    free(e);
}
END_TEST

START_TEST(test_truth_check)
{
    ck_assert_int_eq(gyro_check_truth(hil_v3(0.1, 0, 0), hil_quat_identity()), HIL_ACCEPT);
    ck_assert_int_eq(gyro_check_truth(hil_v3(NAN, 0, 0), hil_quat_identity()), HIL_REJECT_NONFINITE);
    ck_assert_int_eq(gyro_check_truth(hil_v3(0, 0, 0), hil_quat(1, 0, 0, INFINITY)), HIL_REJECT_NONFINITE);
    ck_assert_int_eq(gyro_check_truth(hil_v3(20, 0, 0), hil_quat_identity()), HIL_REJECT_RANGE);
    ck_assert_int_eq(gyro_check_truth(hil_v3(0, 0, 0), hil_quat(1, 0.1, 0, 0)), HIL_REJECT_RANGE);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("gyro");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_allan_arw_rrw);
    tcase_add_test(tc, test_allan_shipped_config);
    tcase_add_test(tc, test_bias_mean);
    tcase_add_test(tc, test_sample_noise_sigma);
    tcase_add_test(tc, test_scale_factor);
    tcase_add_test(tc, test_quantisation);
    tcase_add_test(tc, test_attitude_noise);
    tcase_add_test(tc, test_repeatable_from_seed);
    tcase_add_test(tc, test_truth_check);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
