/* The position-level method's own solve (est_internal.h): Eq. 27
 * integrated over time is the identity of a fixed system centroid (Eq. 5,
 * 8, 9),
 *   y = -Delta P + v_t (t - t0) - L_1e = gamma L_hat_1e + R c_B + d,  d = r_g - P_G(t0),
 * linear in (gamma, c_B, d[, dv_t]); camera positions used as measured,
 * never differentiated. Its rows, their pre-whitening and the solve of
 * the whole history (window_s = 0, shared with RLS) are in estimator.c,
 * since every method's Cramer-Rao bound is built from them; this file is
 * the windowed solve.
 */
#include "estimator/est_internal.h"

/* Window least squares of the position-level form over est->pts. */
int est_solve_integral_window(est_t *est, est_estimate_t *out)
{
    est_normal_t ne;
    est_window_pos_normal(est, 1.0, &ne);
    double X[NPP_MAX] = {0}, cond, cond_raw;
    int solved = est_solve_equilibrated(est->np, ne.A, ne.B, X, &cond, &cond_raw) == 0;
    out->n_samples = ne.rows;
    out->window_s = est->pts[est->npts - 1].t - est->pts[0].t;
    out->cond_A = cond;
    out->cond_A_raw = cond_raw;
    double gamma = X[0], s = 1.0 + gamma * est->M_m;
    hil_vec3_t b0 = hil_v3_scale(hil_v3(X[1], X[2], X[3]), 1.0 / s);
    int st = est_judge(est, ne.rows, cond, solved, gamma, b0);
    if (solved) {
        out->residual = est_rms(&ne, X);
        est_appendix_a_bound(est, &ne, X, gamma, b0, out);
    }
    if (st == EST_STATUS_UPDATED) {
        est->gamma = gamma;
        est->b0_B = b0;
        if (est->np > NPP)
            est->dv_t = hil_v3(X[NPP], X[NPP + 1], X[NPP + 2]);
    }
    return st;
}
