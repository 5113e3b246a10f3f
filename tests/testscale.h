/* How many seeded cases a property test draws. Under the sanitizers (make
 * check SANITIZE=1) a test is there for memory errors and undefined
 * behaviour in the code it drives, which the first cases reach as well as
 * the thousandth; the plain pass asserts the property over the full count.
 * Only for properties that hold case by case, never for a statistic whose
 * tolerance depends on the count. Header-only. */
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
