/* Dense linear algebra behind a C header, implemented on Eigen 3.4
 * (hil_linalg.cpp). Matrices are row-major double arrays: A is m x n with
 * element (r, c) at A[r * n + c]. Sizes are small (at most 12 x 12 in this
 * project); nothing here allocates on the caller's behalf.
 *
 * Status: 0 ok; HIL_LA_ESINGULAR when the problem has no unique answer;
 * HIL_LA_EINVAL for bad sizes or non-finite input.
 */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_LA_EINVAL (-1)
#define HIL_LA_ESINGULAR (-2)
#define HIL_LA_MAX 12

/* x (n) minimising |A x - b| (A m x n, m >= n), by complete orthogonal
 * decomposition; HIL_LA_ESINGULAR if A is rank deficient. */
int hil_la_lstsq(int m, int n, const double *A, const double *b, double *x);

/* Square solve A x = b by partial-pivot LU; HIL_LA_ESINGULAR when the
 * reciprocal condition estimate is below 1e-14. */
int hil_la_solve(int n, const double *A, const double *b, double *x);

/* 1 when the symmetric A (n x n, its lower triangle read) is positive
 * definite (its Cholesky factorisation exists), else 0 (also for bad input). */
int hil_la_posdef(int n, const double *A);

/* Singular values of A (min(m, n) of them, descending) into s. */
int hil_la_singular_values(int m, int n, const double *A, double *s);

/* 2-norm condition number sigma_max / sigma_min; INFINITY when singular,
 * NAN for bad sizes or non-finite input. */
double hil_la_cond(int m, int n, const double *A);

/* Damped least squares x = A^T (A A^T + lambda^2 I)^-1 b, computed from the
 * SVD (A m x n, any shape). lambda = 0 gives the minimum-norm pseudo-inverse
 * solution. Never produces NaN for finite input. Singular values at or below
 * sigma_max * max(m, n) * DBL_EPSILON count as zero. HIL_LA_EINVAL for a
 * negative or non-finite lambda. */
int hil_la_dls(int m, int n, const double *A, const double *b, double lambda, double *x);

/* Damped pseudo-inverse (n x m) of A (m x n), as in hil_la_dls. */
int hil_la_pinv_damped(int m, int n, const double *A, double lambda, double *A_pinv);

#ifdef __cplusplus
}
#endif
