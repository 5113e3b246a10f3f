/* Cholesky factorisation and solve of small SPD systems (row-major, in
 * place), shared by the plant's velocity projection (plant/plant.c) and the
 * joint simulator's coupled servo (plant/joints.c). Header-only: the cores
 * that use it need no Eigen and no allocation on their hot paths. */
#pragma once

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Factor the SPD n x n matrix A = L L^T in place (lower triangle used and
 * overwritten by L); 0, or -1 if A is not positive definite. */
static inline int hil_chol_factor(int n, double *A)
{
    for (int j = 0; j < n; j++) {
        double d = A[j * n + j];
        for (int k = 0; k < j; k++)
            d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0.0))
            return -1;
        d = sqrt(d);
        A[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double v = A[i * n + j];
            for (int k = 0; k < j; k++)
                v -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = v / d;
        }
    }
    return 0;
}

/* Solve L L^T x = b in place (x holds b on entry), L from hil_chol_factor(). */
static inline void hil_chol_solve(int n, const double *L, double *x)
{
    for (int i = 0; i < n; i++) { /* L y = b */
        double v = x[i];
        for (int k = 0; k < i; k++)
            v -= L[i * n + k] * x[k];
        x[i] = v / L[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) { /* L^T x = y */
        double v = x[i];
        for (int k = i + 1; k < n; k++)
            v -= L[k * n + i] * x[k];
        x[i] = v / L[i * n + i];
    }
}

#ifdef __cplusplus
}
#endif
