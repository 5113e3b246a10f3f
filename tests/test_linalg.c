/* hil_linalg: every result is checked against a second computation. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_linalg.h"
#include "tests/testrand.h"

#define MX HIL_LA_MAX

/* ---- helpers (row-major, as the API) --------------------------------------- */

static void rnd_fill(double *a, int count)
{
    for (int i = 0; i < count; i++)
        a[i] = rnd();
}

/* C (m x p) = A (m x n) * B (n x p) */
static void matmul(int m, int n, int p, const double *A, const double *B, double *C)
{
    for (int r = 0; r < m; r++)
        for (int c = 0; c < p; c++) {
            double s = 0.0;
            for (int k = 0; k < n; k++)
                s += A[r * n + k] * B[k * p + c];
            C[r * p + c] = s;
        }
}
static void transpose(int m, int n, const double *A, double *At)
{
    for (int r = 0; r < m; r++)
        for (int c = 0; c < n; c++)
            At[c * m + r] = A[r * n + c];
}
static double max_abs_diff(const double *a, const double *b, int count)
{
    double d = 0.0;
    for (int i = 0; i < count; i++)
        d = fmax(d, fabs(a[i] - b[i]));
    return d;
}
static double max_abs(const double *a, int count)
{
    double d = 0.0;
    for (int i = 0; i < count; i++)
        d = fmax(d, fabs(a[i]));
    return d;
}
static int all_finite(const double *a, int count)
{
    for (int i = 0; i < count; i++)
        if (!isfinite(a[i]))
            return 0;
    return 1;
}
/* A random orthogonal n x n matrix Q (Gram-Schmidt of a random matrix). */
static void rnd_orthogonal(int n, double *Q)
{
    double M[MX * MX];
    rnd_fill(M, n * n);
    for (int c = 0; c < n; c++) {
        for (int p = 0; p < c; p++) {
            double d = 0.0;
            for (int r = 0; r < n; r++)
                d += M[r * n + c] * M[r * n + p];
            for (int r = 0; r < n; r++)
                M[r * n + c] -= d * M[r * n + p];
        }
        double nn = 0.0;
        for (int r = 0; r < n; r++)
            nn += M[r * n + c] * M[r * n + c];
        nn = sqrt(nn);
        for (int r = 0; r < n; r++)
            M[r * n + c] /= nn;
    }
    memcpy(Q, M, sizeof(double) * (size_t)(n * n));
}
/* A (m x n) = U diag(s) V^T with random orthogonal U, V: known singular values. */
static void with_singular_values(int m, int n, const double *s, double *A)
{
    double U[MX * MX], V[MX * MX], US[MX * MX], Vt[MX * MX];
    rnd_orthogonal(m, U);
    rnd_orthogonal(n, V);
    int k = m < n ? m : n;
    for (int r = 0; r < m; r++)
        for (int c = 0; c < n; c++)
            US[r * n + c] = c < k ? U[r * m + c] * s[c] : 0.0;
    transpose(n, n, V, Vt);
    matmul(m, n, n, US, Vt, A);
}

/* ---- lstsq ------------------------------------------------------------------ */

START_TEST(lstsq_consistent_exact)
{
    rng_seed(11 + (uint64_t)_i);
    int m = 4 + _i % 9, n = 1 + _i % 4; /* m up to 12, n <= m */
    double A[MX * MX], x_true[MX], b[MX], x[MX];
    rnd_fill(A, m * n);
    rnd_fill(x_true, n);
    matmul(m, n, 1, A, x_true, b);
    ck_assert_int_eq(hil_la_lstsq(m, n, A, b, x), 0);
    ck_assert_msg(max_abs_diff(x, x_true, n) < 1e-12, "m=%d n=%d err %g", m, n, max_abs_diff(x, x_true, n));
}
END_TEST

START_TEST(lstsq_inconsistent_normal_equations)
{
    rng_seed(101 + (uint64_t)_i);
    int m = 12, n = 2 + _i % 5;
    double A[MX * MX], At[MX * MX], AtA[MX * MX], b[MX], Atb[MX], x[MX], x_ne[MX], r[MX], Atr[MX];
    rnd_fill(A, m * n);
    rnd_fill(b, m); /* almost surely not in the range of A */
    ck_assert_int_eq(hil_la_lstsq(m, n, A, b, x), 0);
    /* normal equations A^T A x = A^T b, solved the other way */
    transpose(m, n, A, At);
    matmul(n, m, n, At, A, AtA);
    matmul(n, m, 1, At, b, Atb);
    ck_assert_int_eq(hil_la_solve(n, AtA, Atb, x_ne), 0);
    ck_assert_msg(max_abs_diff(x, x_ne, n) < 1e-10, "err %g", max_abs_diff(x, x_ne, n));
    /* the residual is orthogonal to the columns, and not zero */
    matmul(m, n, 1, A, x, r);
    for (int i = 0; i < m; i++)
        r[i] -= b[i];
    matmul(n, m, 1, At, r, Atr);
    ck_assert(max_abs(Atr, n) < 1e-12);
    ck_assert(max_abs(r, m) > 1e-3);
}
END_TEST

START_TEST(lstsq_rank_deficient_and_bad)
{
    rng_seed(7);
    double A[6 * 3], b[6], x[3] = {42, 42, 42};
    rnd_fill(A, 18);
    rnd_fill(b, 6);
    for (int r = 0; r < 6; r++)
        A[r * 3 + 2] = 2.0 * A[r * 3 + 0] - A[r * 3 + 1]; /* column 2 depends on 0 and 1 */
    ck_assert_int_eq(hil_la_lstsq(6, 3, A, b, x), HIL_LA_ESINGULAR);
    ck_assert(x[0] == 42 && x[1] == 42 && x[2] == 42); /* untouched */
    rnd_fill(A, 18);
    ck_assert_int_eq(hil_la_lstsq(3, 6, A, b, x), HIL_LA_EINVAL); /* m < n */
    ck_assert_int_eq(hil_la_lstsq(0, 0, A, b, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_lstsq(13, 3, A, b, x), HIL_LA_EINVAL);
    b[4] = NAN;
    ck_assert_int_eq(hil_la_lstsq(6, 3, A, b, x), HIL_LA_EINVAL);
    b[4] = 0;
    A[5] = INFINITY;
    ck_assert_int_eq(hil_la_lstsq(6, 3, A, b, x), HIL_LA_EINVAL);
}
END_TEST

/* ---- solve ------------------------------------------------------------------ */

START_TEST(solve_multiplies_back)
{
    rng_seed(200 + (uint64_t)_i);
    int n = 1 + _i % MX;
    double A[MX * MX], b[MX], x[MX], Ax[MX];
    rnd_fill(A, n * n);
    for (int i = 0; i < n; i++)
        A[i * n + i] += 3.0; /* keep it comfortably regular */
    rnd_fill(b, n);
    ck_assert_int_eq(hil_la_solve(n, A, b, x), 0);
    matmul(n, n, 1, A, x, Ax);
    ck_assert_msg(max_abs_diff(Ax, b, n) < 1e-12, "n=%d res %g", n, max_abs_diff(Ax, b, n));
    /* and agrees with least squares on the same square system */
    double x2[MX];
    ck_assert_int_eq(hil_la_lstsq(n, n, A, b, x2), 0);
    ck_assert(max_abs_diff(x, x2, n) < 1e-11);
}
END_TEST

/* hil_la_posdef against the eigenvalues it implies: Q diag(l) Q^T with a
 * random orthogonal Q (Gram-Schmidt of a random matrix) is positive
 * definite exactly when every l > 0. */
START_TEST(posdef_by_eigenvalues)
{
    rng_seed(900 + (uint64_t)_i);
    int n = 1 + _i % MX;
    double Q[MX * MX], l[MX], A[MX * MX];
    rnd_fill(Q, n * n);
    for (int c = 0; c < n; c++) { /* columns orthonormal */
        for (int p = 0; p < c; p++) {
            double d = 0.0;
            for (int r = 0; r < n; r++)
                d += Q[r * n + c] * Q[r * n + p];
            for (int r = 0; r < n; r++)
                Q[r * n + c] -= d * Q[r * n + p];
        }
        double nn = 0.0;
        for (int r = 0; r < n; r++)
            nn += Q[r * n + c] * Q[r * n + c];
        for (int r = 0; r < n; r++)
            Q[r * n + c] /= sqrt(nn);
    }
    /* rnd() is uniform in [-1, 1): one eigenvalue below zero, or none */
    int neg = _i % 3 == 0 ? (int)((rnd() + 1.0) * 0.5 * n) % n : -1;
    for (int i = 0; i < n; i++)
        l[i] = i == neg ? -(0.01 + (rnd() + 1.0)) : 0.01 + 10.0 * (rnd() + 1.0);
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++) {
            double v = 0.0;
            for (int k = 0; k < n; k++)
                v += Q[r * n + k] * l[k] * Q[c * n + k];
            A[r * n + c] = v;
        }
    ck_assert_int_eq(hil_la_posdef(n, A), neg < 0);
    A[0] = NAN;
    ck_assert_int_eq(hil_la_posdef(n, A), 0);
}
END_TEST

START_TEST(solve_singular)
{
    double b[3] = {1, 2, 3}, x[3] = {42, 42, 42};
    double dup[9] = {1, 2, 3, 4, 5, 6, 1, 2, 3}; /* two equal rows */
    ck_assert_int_eq(hil_la_solve(3, dup, b, x), HIL_LA_ESINGULAR);
    double rank2[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9}; /* row 3 = 2 row 2 - row 1 */
    ck_assert_int_eq(hil_la_solve(3, rank2, b, x), HIL_LA_ESINGULAR);
    double zero[9] = {0};
    ck_assert_int_eq(hil_la_solve(3, zero, b, x), HIL_LA_ESINGULAR);
    double zero1 = 0.0;
    ck_assert_int_eq(hil_la_solve(1, &zero1, b, x), HIL_LA_ESINGULAR);
    /* reciprocal condition 1e-16 < 1e-14: singular; 1e-10: solvable */
    double nearly[4] = {1, 0, 0, 1e-16};
    ck_assert_int_eq(hil_la_solve(2, nearly, b, x), HIL_LA_ESINGULAR);
    ck_assert(x[0] == 42 && x[1] == 42 && x[2] == 42);
    double ok[4] = {1, 0, 0, 1e-10};
    ck_assert_int_eq(hil_la_solve(2, ok, b, x), 0);
    ck_assert_double_eq_tol(x[0], 1.0, 1e-15);
    ck_assert_double_eq_tol(x[1] / 2e10, 1.0, 1e-12);
    ck_assert_int_eq(hil_la_solve(0, ok, b, x), HIL_LA_EINVAL);
    ok[1] = NAN;
    ck_assert_int_eq(hil_la_solve(2, ok, b, x), HIL_LA_EINVAL);
}
END_TEST

/* ---- singular values and cond ----------------------------------------------- */

START_TEST(cond_diagonal_is_ratio)
{
    double D[9] = {5, 0, 0, 0, -0.5, 0, 0, 0, 2};
    ck_assert_double_eq_tol(hil_la_cond(3, 3, D), 5.0 / 0.5, 1e-13);
    double s[3];
    ck_assert_int_eq(hil_la_singular_values(3, 3, D, s), 0);
    ck_assert_double_eq_tol(s[0], 5.0, 1e-14);
    ck_assert_double_eq_tol(s[1], 2.0, 1e-14);
    ck_assert_double_eq_tol(s[2], 0.5, 1e-14);
    double I1 = -3.0;
    ck_assert_double_eq_tol(hil_la_cond(1, 1, &I1), 1.0, 1e-15);
    double sing[9] = {1, 0, 0, 0, 0, 0, 0, 0, 2};
    ck_assert(isinf(hil_la_cond(3, 3, sing)));
    ck_assert(isnan(hil_la_cond(0, 3, sing)));
    sing[0] = NAN;
    ck_assert(isnan(hil_la_cond(3, 3, sing)));
}
END_TEST

START_TEST(singular_values_rotated)
{
    /* U diag(s) V^T has singular values s, whatever the shape */
    rng_seed(300 + (uint64_t)_i);
    int m = 1 + _i % MX, n = 1 + (_i * 5) % MX, k = m < n ? m : n;
    double s_true[MX] = {0}, A[MX * MX], s[MX];
    for (int i = 0; i < k; i++)
        s_true[i] = pow(10.0, -0.5 * i) * (1.0 + 0.01 * rnd());
    with_singular_values(m, n, s_true, A);
    ck_assert_int_eq(hil_la_singular_values(m, n, A, s), 0);
    ck_assert_msg(max_abs_diff(s, s_true, k) < 1e-13, "m=%d n=%d err %g", m, n, max_abs_diff(s, s_true, k));
    for (int i = 1; i < k; i++)
        ck_assert(s[i] <= s[i - 1]);
    ck_assert_double_eq_tol(hil_la_cond(m, n, A) / (s_true[0] / s_true[k - 1]), 1.0, 1e-9);
}
END_TEST

/* ---- dls and pinv ------------------------------------------------------------ */

/* x = A^T (A A^T + l^2 I)^-1 b by hil_la_solve, the closed form of the header. */
static int dls_closed_form(int m, int n, const double *A, const double *b, double l, double *x)
{
    double At[MX * MX] = {0}, AAt[MX * MX], y[MX];
    transpose(m, n, A, At);
    matmul(m, n, m, A, At, AAt);
    for (int i = 0; i < m; i++)
        AAt[i * m + i] += l * l;
    int rc = hil_la_solve(m, AAt, b, y);
    if (rc == 0)
        matmul(n, m, 1, At, y, x);
    return rc;
}

START_TEST(dls_zero_lambda_is_pinv)
{
    rng_seed(400 + (uint64_t)_i);
    double A[MX * MX], b[MX], x[MX], x_ref[MX];
    /* overdetermined, full column rank: the least-squares solution */
    int m = 12, n = 1 + _i % 6;
    rnd_fill(A, m * n);
    rnd_fill(b, m);
    ck_assert_int_eq(hil_la_dls(m, n, A, b, 0.0, x), 0);
    ck_assert_int_eq(hil_la_lstsq(m, n, A, b, x_ref), 0);
    ck_assert_msg(max_abs_diff(x, x_ref, n) < 1e-11, "err %g", max_abs_diff(x, x_ref, n));
    /* underdetermined, full row rank: minimum norm A^T (A A^T)^-1 b, and A x = b */
    m = 1 + _i % 6;
    n = 12;
    rnd_fill(A, m * n);
    rnd_fill(b, m);
    ck_assert_int_eq(hil_la_dls(m, n, A, b, 0.0, x), 0);
    ck_assert_int_eq(dls_closed_form(m, n, A, b, 0.0, x_ref), 0);
    ck_assert_msg(max_abs_diff(x, x_ref, n) < 1e-11, "err %g", max_abs_diff(x, x_ref, n));
    double Ax[MX];
    matmul(m, n, 1, A, x, Ax);
    ck_assert(max_abs_diff(Ax, b, m) < 1e-12);
}
END_TEST

START_TEST(dls_damped_closed_form)
{
    rng_seed(500 + (uint64_t)_i);
    const int shapes[][2] = {{6, 6}, {3, 6}, {6, 3}, {12, 12}, {1, 12}, {12, 1}, {2, 2}};
    int m = shapes[_i % 7][0], n = shapes[_i % 7][1];
    double lambda = 0.01 * (1 + _i);
    double A[MX * MX], b[MX], x[MX], x_ref[MX], P[MX * MX], Pb[MX];
    rnd_fill(A, m * n);
    rnd_fill(b, m);
    ck_assert_int_eq(hil_la_dls(m, n, A, b, lambda, x), 0);
    ck_assert_int_eq(dls_closed_form(m, n, A, b, lambda, x_ref), 0);
    ck_assert_msg(max_abs_diff(x, x_ref, n) < 1e-10, "m=%d n=%d l=%g err %g", m, n, lambda, max_abs_diff(x, x_ref, n));
    /* the damped pseudo-inverse applied to b is the same x */
    ck_assert_int_eq(hil_la_pinv_damped(m, n, A, lambda, P), 0);
    matmul(n, m, 1, P, b, Pb);
    ck_assert(max_abs_diff(Pb, x, n) < 1e-12);
    /* damping shrinks the step: |x_dls| < |x_pinv| */
    double x0[MX], n0 = 0, n1 = 0;
    ck_assert_int_eq(hil_la_dls(m, n, A, b, 0.0, x0), 0);
    for (int i = 0; i < n; i++) {
        n0 += x0[i] * x0[i];
        n1 += x[i] * x[i];
    }
    ck_assert(n1 < n0);
}
END_TEST

START_TEST(dls_rank_deficient)
{
    /* 6 x 6 of rank 2, singular values (3, 1, 0, 0, 0, 0) */
    rng_seed(600 + (uint64_t)_i);
    int m = 6, n = 6;
    double s[6] = {3, 1, 0, 0, 0, 0}, A[36], b[6], x[6], P[36];
    with_singular_values(m, n, s, A);
    rnd_fill(b, m);
    for (int k = 0; k < 3; k++) {
        double lambda = k == 0 ? 0.0 : (k == 1 ? 1e-9 : 0.1);
        ck_assert_int_eq(hil_la_dls(m, n, A, b, lambda, x), 0);
        ck_assert(all_finite(x, n));
        ck_assert_msg(max_abs(x, n) < 10.0, "lambda %g: |x| = %g", lambda, max_abs(x, n));
        ck_assert_int_eq(hil_la_pinv_damped(m, n, A, lambda, P), 0);
        ck_assert(all_finite(P, m * n));
    }
    /* lambda = 0: the Moore-Penrose conditions A P A = A, P A P = P, AP and PA symmetric */
    ck_assert_int_eq(hil_la_pinv_damped(m, n, A, 0.0, P), 0);
    double AP[36], PA[36], APA[36], PAP[36], T[36];
    matmul(m, n, m, A, P, AP);
    matmul(n, m, n, P, A, PA);
    matmul(m, m, n, AP, A, APA);
    matmul(n, n, m, PA, P, PAP);
    ck_assert(max_abs_diff(APA, A, 36) < 1e-12);
    ck_assert(max_abs_diff(PAP, P, 36) < 1e-12);
    transpose(m, m, AP, T);
    ck_assert(max_abs_diff(AP, T, 36) < 1e-12);
    transpose(n, n, PA, T);
    ck_assert(max_abs_diff(PA, T, 36) < 1e-12);
    /* lambda > 0 still matches the closed form (A A^T + l^2 I is regular) */
    double x_ref[6];
    ck_assert_int_eq(hil_la_dls(m, n, A, b, 0.1, x), 0);
    ck_assert_int_eq(dls_closed_form(m, n, A, b, 0.1, x_ref), 0);
    ck_assert(max_abs_diff(x, x_ref, n) < 1e-10);
    /* zero matrix: zero step */
    double Z[36] = {0};
    ck_assert_int_eq(hil_la_dls(m, n, Z, b, 0.0, x), 0);
    ck_assert(max_abs(x, n) == 0.0);
}
END_TEST

START_TEST(dls_bad_input)
{
    double A[4] = {1, 0, 0, 1}, b[2] = {1, 1}, x[2] = {42, 42}, P[4];
    ck_assert_int_eq(hil_la_dls(2, 2, A, b, -0.1, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_dls(2, 2, A, b, INFINITY, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_dls(2, 2, A, b, NAN, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_dls(0, 2, A, b, 0.1, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_dls(2, 13, A, b, 0.1, x), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_pinv_damped(2, 2, A, -1.0, P), HIL_LA_EINVAL);
    b[1] = NAN;
    ck_assert_int_eq(hil_la_dls(2, 2, A, b, 0.1, x), HIL_LA_EINVAL);
    ck_assert(x[0] == 42 && x[1] == 42);
    A[3] = -INFINITY;
    ck_assert_int_eq(hil_la_pinv_damped(2, 2, A, 0.1, P), HIL_LA_EINVAL);
    ck_assert_int_eq(hil_la_singular_values(2, 2, A, P), HIL_LA_EINVAL);
}
END_TEST

static Suite *linalg_suite(void)
{
    Suite *s = suite_create("linalg");
    TCase *tc = tcase_create("lstsq_solve");
    tcase_add_loop_test(tc, lstsq_consistent_exact, 0, 40);
    tcase_add_loop_test(tc, lstsq_inconsistent_normal_equations, 0, 20);
    tcase_add_test(tc, lstsq_rank_deficient_and_bad);
    tcase_add_loop_test(tc, solve_multiplies_back, 0, 24);
    tcase_add_test(tc, solve_singular);
    tcase_add_loop_test(tc, posdef_by_eigenvalues, 0, 36);
    suite_add_tcase(s, tc);

    tc = tcase_create("svd");
    tcase_add_test(tc, cond_diagonal_is_ratio);
    tcase_add_loop_test(tc, singular_values_rotated, 0, 30);
    tcase_add_loop_test(tc, dls_zero_lambda_is_pinv, 0, 12);
    tcase_add_loop_test(tc, dls_damped_closed_form, 0, 21);
    tcase_add_loop_test(tc, dls_rank_deficient, 0, 10);
    tcase_add_test(tc, dls_bad_input);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(linalg_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
