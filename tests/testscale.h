/* How many seeded cases a property test draws. Under the sanitizers (make
 * check SANITIZE=1) a test is there for memory errors and undefined
 * behaviour in the code it drives, which the first cases reach as well as
 * the thousandth; the plain pass asserts the property over the full count.
 * t_cases() only for properties that hold case by case; a statistic whose
 * tolerance depends on the count: t_draws() and t_stats() below.
 * Header-only. */
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define T_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define T_SANITIZED 1
#endif
#endif
#ifndef T_SANITIZED
#define T_SANITIZED 0
#endif

/* n cases in the plain pass, a fifth of them (at least 20) under the sanitizers */
static inline int t_cases(int n)
{
    if (!T_SANITIZED)
        return n;
    return n / 5 > 20 ? n / 5 : (n < 20 ? n : 20);
}

/* A Monte Carlo statistic over n seeded draws (a coverage "inside 3 sigma
 * in >= 95 %", a mean or a spread against its sigma): its tolerance was set
 * for n, so only the plain pass asserts it, over all n. Under the
 * sanitizers the test draws t_draws(n), a fifth of them (at least 1),
 * through the same code, keeps each draw's own assertions and skips the
 * statistic's (t_stats() is 0). */
static inline int t_draws(int n)
{
    if (!T_SANITIZED)
        return n;
    return n / 5 > 1 ? n / 5 : 1;
}
static inline int t_stats(void) { return !T_SANITIZED; }
