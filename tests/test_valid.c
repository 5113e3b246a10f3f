/* The shared validation vocabulary (common/hil_valid.h) and the pure
 * helpers beside it: hil_finite_n (hil_math.h), hil_is_stale, and the
 * plant's torque check, each over many seeded random inputs against a
 * direct computation here. */
#include <check.h>
#include <math.h>

#include "common/hil_math.h"
#include "common/hil_valid.h"
#include "plant/plant.h"
#include "tests/testrand.h"

START_TEST(finite_n_matches_elementwise)
{
    for (uint64_t seed = 1; seed <= 500; seed++) {
        rng_seed(seed);
        double v[8];
        int n = 1 + (int)((rnd() + 1.0) * 3.99);
        int want = 1;
        for (int i = 0; i < n; i++) {
            double r = rnd();
            v[i] = r > 0.9 ? NAN : r < -0.9 ? (r < -0.95 ? INFINITY : -INFINITY) : r * 1e300;
            want &= isfinite(v[i]) != 0;
        }
        ck_assert_int_eq(hil_finite_n(v, n), want);
    }
    ck_assert_int_eq(hil_finite_n(NULL, 0), 1); /* nothing to check */
}
END_TEST

START_TEST(stale_is_symmetric_in_time)
{
    for (uint64_t seed = 1; seed <= 500; seed++) {
        rng_seed(seed);
        int64_t now = (int64_t)((rnd() + 1.0) * 1e12);
        int64_t d = (int64_t)(rnd() * 5e6);
        double max_age = (rnd() + 1.0) * 2.0;
        int want = fabs((double)d * 1e-6) > max_age;
        ck_assert_int_eq(hil_is_stale(now, now - d, max_age), want);
        ck_assert_int_eq(hil_is_stale(now, now + d, max_age), want);
    }
    ck_assert(!hil_is_stale(1000, 1000, 0.0));
}
END_TEST

START_TEST(torque_check_by_reason)
{
    for (uint64_t seed = 1; seed <= 500; seed++) {
        rng_seed(seed);
        double tau[HIL_NJ], lim = (rnd() + 1.0) * 100.0;
        int nonfinite = 0, over = 0;
        for (int i = 0; i < HIL_NJ; i++) {
            double r = rnd();
            tau[i] = r > 0.97 ? NAN : r * lim * 1.1;
            nonfinite |= !isfinite(tau[i]);
            over |= isfinite(tau[i]) && fabs(tau[i]) > lim;
        }
        int64_t utime = rnd() > 0.8 ? -1 : (int64_t)((rnd() + 1.0) * 1e9);
        hil_reject_t want = nonfinite ? HIL_REJECT_NONFINITE : (over || utime < 0) ? HIL_REJECT_RANGE : HIL_ACCEPT;
        ck_assert_int_eq(plant_check_torque(tau, utime, lim), want);
    }
}
END_TEST

int main(void)
{
    Suite *s = suite_create("valid");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, finite_n_matches_elementwise);
    tcase_add_test(tc, stale_is_symmetric_in_time);
    tcase_add_test(tc, torque_check_by_reason);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
