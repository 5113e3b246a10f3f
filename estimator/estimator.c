/* The least squares the three methods share (est_internal.h): the normal
 * equations A X = B of Eq. 55-56 with the noise variances of their entries
 * (Appendix A), their equilibrated solve (Eq. 57) and inverse, the
 * position-level rows (Eq. 5, 8, 9) that every method's Cramer-Rao bound
 * and RLS's rows are built from, with their pre-whitening for the camera's
 * Gauss-Markov error; the sigmas of (m0, b0_B) from a covariance of
 * (gamma, c_B) (Eq. 59); the perturbation bound of Appendix A (Eq. A8-A15);
 * the innovation gate; the acceptance of a candidate; and the solve of the
 * running sums of the history methods (RLS, INTEGRAL with window 0).
 * The integrals of Eq. 50-56 are sums over the samples (uniform camera
 * rate), which scales A and B alike and leaves X, cond(A) and Eq. A9 as they are.
 */
#include "estimator/est_internal.h"

#include <math.h>
#include <string.h>

#include "common/hil_linalg.h"

/* ---- small helpers --------------------------------------------------------- */

void est_normal_init(est_normal_t *ne, int n)
{
    memset(ne, 0, sizeof *ne);
    ne->n = n;
}

void est_normal_scale(est_normal_t *ne, double lambda)
{
    for (int i = 0; i < ne->n * ne->n; i++)
        ne->A[i] *= lambda;
    for (int i = 0; i < ne->n; i++)
        ne->B[i] *= lambda;
    ne->yy *= lambda;
    for (int i = 0; i < ne->n * ne->n; i++)
        ne->varA[i] *= lambda * lambda;
    for (int i = 0; i < ne->n; i++)
        ne->varB[i] *= lambda * lambda;
}

/* Add one 3-row block: Phi (3 x n, row-major), y (3). */
void est_normal_add(est_normal_t *ne, const double *Phi, const double *y)
{
    int n = ne->n;
    for (int r = 0; r < 3; r++) {
        const double *row = Phi + r * n;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++)
                ne->A[i * n + j] += row[i] * row[j];
            ne->B[i] += row[i] * y[r];
        }
        ne->yy += y[r] * y[r];
    }
    ne->rows++;
}

static double mat_norm2(int n, const double *A)
{
    double s[NPP_MAX];
    if (hil_la_singular_values(n, n, A, s) != 0)
        return NAN;
    return s[0];
}

/* Solve the equilibrated system D A D z = D B, X = D z (D = diag(A_ii^-1/2)),
 * so that the units of the parameters do not enter cond(A). */
int est_solve_equilibrated(int n, const double *A, const double *B, double *X, double *cond_eq, double *cond_raw)
{
    double D[NPP_MAX], As[NPP_MAX * NPP_MAX], Bs[NPP_MAX], z[NPP_MAX];
    for (int i = 0; i < n; i++) {
        double a = A[i * n + i];
        if (!(a > 0.0) || !isfinite(a)) {
            *cond_eq = INFINITY;
            *cond_raw = INFINITY;
            return -1;
        }
        D[i] = 1.0 / sqrt(a);
    }
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++)
            As[i * n + j] = D[i] * A[i * n + j] * D[j];
        Bs[i] = D[i] * B[i];
    }
    *cond_eq = hil_la_cond(n, n, As);
    *cond_raw = hil_la_cond(n, n, A);
    if (!isfinite(*cond_eq))
        return -1;
    if (hil_la_solve(n, As, Bs, z) != 0)
        return -1;
    for (int i = 0; i < n; i++)
        X[i] = D[i] * z[i];
    return 0;
}

/* The inverse of the equilibrated A, unequilibrated: A^-1. */
int est_invert_equilibrated(int n, const double *A, double *Ainv)
{
    double D[NPP_MAX], As[NPP_MAX * NPP_MAX], e[NPP_MAX], col[NPP_MAX];
    for (int i = 0; i < n; i++) {
        double a = A[i * n + i];
        if (!(a > 0.0) || !isfinite(a))
            return -1;
        D[i] = 1.0 / sqrt(a);
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            As[i * n + j] = D[i] * A[i * n + j] * D[j];
    for (int c = 0; c < n; c++) {
        for (int i = 0; i < n; i++)
            e[i] = (i == c);
        if (hil_la_solve(n, As, e, col) != 0)
            return -1;
        for (int r = 0; r < n; r++)
            Ainv[r * n + c] = D[r] * col[r] * D[c];
    }
    return 0;
}

/* Camera noise sig (per axis of y) on one 3-row block: var(B_a) += sig^2 sum_r Phi_ra^2. */
void est_var_camera(est_normal_t *ne, const double *Phi, double sig)
{
    for (int a = 0; a < ne->n; a++)
        for (int r = 0; r < 3; r++)
            ne->varB[a] += sig * sig * Phi[r * ne->n + a] * Phi[r * ne->n + a];
}

/* ---- regressors -------------------------------------------------------------- */

/* Position level: Phi = [L_hat_1e, R_IB, E] (3 x 7), y = -Delta P + v_t (t - t0) - L_1e. */
void est_row_pos_abs(const est_t *est, const est_pt_t *p, double *Phi, double *y)
{
    int np = est->np;
    est_put_col(Phi, np, 0, p->L_hat_1e);
    est_put_mat(Phi, np, 1, p->R_IB);
    est_put_mat(Phi, np, 4, hil_m3_identity());
    if (np > NPP) /* v_t = v_t (config) + dv_t: -dv_t (t - t0) moves to the right-hand side */
        est_put_mat(Phi, np, NPP, hil_m3_scale(hil_m3_identity(), -(p->t - est->t0)));
    hil_vec3_t yy = hil_v3_sub(hil_v3_axpy(hil_v3_neg(p->dP), p->t - est->t0, est->cfg.v_t_I), p->L_1e);
    hil_v3_store(yy, y);
}

/* The same relative to the first sample: [L_hat_1e - L_hat_1e(t0), R_IB - R_IB(t0), E],
 * y - y(t0); the offset becomes d' = d + L_hat_1e(t0) gamma + R_IB(t0) c_B - y(t0). */
void est_row_pos(const est_t *est, const est_pt_t *p, double *Phi, double *y)
{
    est_row_pos_abs(est, p, Phi, y);
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 4; c++)
            Phi[r * est->np + c] -= est->Phi_ref[r * est->np + c];
        y[r] -= est->y_ref[r];
    }
}

/* Correlation of the camera errors of two samples (index g, time t): 1 for
 * the same sample; for a first-order Gauss-Markov error exp(-|ta - tb| /
 * tau_camera), for white noise 0. */
double est_cam_corr(const est_t *est, long ga, double ta, long gb, double tb)
{
    if (ga == gb)
        return 1.0;
    if (!(est->cfg.tau_camera_s > 0.0))
        return 0.0;
    return exp(-fabs(ta - tb) / est->cfg.tau_camera_s);
}

/* Pre-whiten a position-level row (Phi, y, 3 x NPP) for the camera's
 * Gauss-Markov error, given the raw row of the previous sample dt before
 * (Prais-Winsten): (r_k - rho r_(k-1)) / sqrt(1 - rho^2), rho =
 * exp(-dt / tau), whose noise is white with sigma_camera. The first row
 * (prev NULL), and every row for white noise, stays as it is. */
void est_whiten_pos(const est_t *est, const double *Phi_prev, const double *y_prev, double dt, double *Phi, double *y)
{
    double tau = est->cfg.tau_camera_s;
    if (!Phi_prev || !(tau > 0.0))
        return;
    double rho = exp(-fmax(dt, 0.0) / tau), k = 1.0 / sqrt(fmax(1.0 - rho * rho, 1e-300));
    for (int i = 0; i < 3 * est->np; i++)
        Phi[i] = k * (Phi[i] - rho * Phi_prev[i]);
    for (int i = 0; i < 3; i++)
        y[i] = k * (y[i] - rho * y_prev[i]);
}

/* Weight a position-level row (Phi, y, 3 x np) for the attitude
 * solution's white error (sigma_attitude, per axis, independent between
 * samples; 0 leaves the row as it is). Every vector of the row but v_t and
 * d is R_IB times one in B, so an error dphi of q_IB moves the residual by
 * -dphi x w with w = Delta P + L_1e + gamma L_hat_1e + R_IB c_B = P_G - r_g
 * (the capture point from the system centroid, Eq. 9, at the current
 * estimate): the row's noise covariance is sigma_c^2 E + sigma_a^2
 * (|w|^2 E - w w^T), sigma_c along w and sigma_c^2 + sigma_a^2 |w|^2
 * across it. W = w_hat w_hat^T + alpha (E - w_hat w_hat^T), alpha = sigma_c /
 * sqrt(sigma_c^2 + sigma_a^2 |w|^2), leaves it white with sigma_c, so every
 * sum, sigma, bound and gate built for the camera's white noise holds as
 * it is (generalised least squares). The reference row's error is W_k
 * times a constant: absorbed by the offset d, whose column W_k E is. */
void est_whiten_att(const est_t *est, const est_pt_t *p, double *Phi, double *y)
{
    double sa = est->cfg.sigma_attitude_rad, sc = est->cfg.sigma_camera_m;
    if (!(sa > 0.0))
        return;
    hil_vec3_t c_B = hil_v3_scale(est->b0_B, 1.0 + est->gamma * est->M_m);
    hil_vec3_t w = hil_v3_add(hil_v3_add(p->dP, p->L_1e),
                              hil_v3_add(hil_v3_scale(p->L_hat_1e, est->gamma), hil_m3_mul_v(p->R_IB, c_B)));
    double n2 = hil_v3_dot(w, w);
    if (!(n2 > 0.0) || !isfinite(n2))
        return;
    double alpha = sc / sqrt(sc * sc + sa * sa * n2), u[3] = {w.x, w.y, w.z};
    double W[9];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            W[r * 3 + c] = (1.0 - alpha) * u[r] * u[c] / n2 + (r == c ? alpha : 0.0);
    int np = est->np;
    for (int c = 0; c < np; c++) {
        double col[3];
        for (int r = 0; r < 3; r++)
            col[r] = Phi[r * np + c];
        for (int r = 0; r < 3; r++)
            Phi[r * np + c] = W[r * 3] * col[0] + W[r * 3 + 1] * col[1] + W[r * 3 + 2] * col[2];
    }
    double yy[3] = {y[0], y[1], y[2]};
    for (int r = 0; r < 3; r++)
        y[r] = W[r * 3] * yy[0] + W[r * 3 + 1] * yy[1] + W[r * 3 + 2] * yy[2];
}

/* Squared first-order noise terms of one velocity-level block for
 * Appendix A: dA = dPhi^T Phi + Phi^T dPhi and dB = dPhi^T y + Phi^T dy for
 * a gyro error on each axis (Phi and y are affine in omega0, so
 * dPhi = Phi(w + e_j) - Phi(w) exactly), and dB = Phi^T e_j for a velocity
 * error on each axis (Eq. A11-A15 to first order). */
void est_appendix_a_terms(const est_t *est, const est_pt_t *p, hil_vec3_t v_e, double sig_v, double gamma_tem,
                          hil_vec3_t b0_tem_B, est_normal_t *ne)
{
    double Phi[3 * NPV], y[3], Phi1[3 * NPV], y1[3];
    int paper = est->cfg.method == EST_METHOD_PAPER;
    if (paper)
        est_row_paper(est, p, p->omega0, v_e, gamma_tem, b0_tem_B, Phi, y);
    else
        est_row_rls(p, p->omega0, v_e, Phi, y);
    double sg2 = est->cfg.sigma_gyro_rad_s * est->cfg.sigma_gyro_rad_s;
    for (int j = 0; j < 3; j++) {
        hil_vec3_t w = p->omega0;
        if (j == 0)
            w.x += 1.0;
        else if (j == 1)
            w.y += 1.0;
        else
            w.z += 1.0;
        if (paper)
            est_row_paper(est, p, w, v_e, gamma_tem, b0_tem_B, Phi1, y1);
        else
            est_row_rls(p, w, v_e, Phi1, y1);
        double dPhi[3 * NPV], dy[3], dA[NPV * NPV], dB[NPV];
        for (int i = 0; i < 3 * NPV; i++)
            dPhi[i] = Phi1[i] - Phi[i];
        for (int i = 0; i < 3; i++)
            dy[i] = y1[i] - y[i];
        for (int a = 0; a < NPV; a++) {
            dB[a] = 0.0;
            for (int b = 0; b < NPV; b++) {
                double s = 0.0;
                for (int r = 0; r < 3; r++)
                    s += dPhi[r * NPV + a] * Phi[r * NPV + b] + Phi[r * NPV + a] * dPhi[r * NPV + b];
                dA[a * NPV + b] = s;
            }
            for (int r = 0; r < 3; r++)
                dB[a] += dPhi[r * NPV + a] * y[r] + Phi[r * NPV + a] * dy[r];
        }
        for (int a = 0; a < NPV * NPV; a++)
            ne->varA[a] += sg2 * dA[a] * dA[a];
        for (int a = 0; a < NPV; a++)
            ne->varB[a] += sg2 * dB[a] * dB[a];
    }
    est_var_camera(ne, Phi, sig_v);
}

/* ---- the estimate's own uncertainty ---------------------------------------------- */

/* sigma of m0 = -1/gamma - M_m from sigma_gamma: m0 is far from linear in
 * gamma once sigma_gamma is not small against |gamma| (m0 grows without
 * bound as gamma -> 0-), so it is taken from the 3-sigma interval of gamma,
 * on its wider (upper) side: (m0(gamma + 3 sigma_gamma) - m0) / 3, and
 * INFINITY when that interval reaches gamma >= 0 (the data bound no mass
 * from above: uninformative, never confidently wrong). To first order it
 * is sigma_gamma / gamma^2. */
double est_sigma_m0_of(double gamma, double sigma_gamma)
{
    double g_hi = gamma + 3.0 * sigma_gamma;
    if (!(g_hi < 0.0) || !(gamma < 0.0))
        return INFINITY;
    return (1.0 / gamma - 1.0 / g_hi) / 3.0;
}

void est_sigma_m0_sides(double gamma, double sigma_gamma, double *below, double *above)
{
    *below = *above = NAN;
    if (!(gamma < 0.0) || !isfinite(sigma_gamma) || !(sigma_gamma >= 0.0))
        return;
    *above = est_sigma_m0_of(gamma, sigma_gamma);
    *below = (1.0 / (gamma - 3.0 * sigma_gamma) - 1.0 / gamma) / 3.0;
}

double est_m0_z(double gamma, double sigma_gamma, double m0, double m0_true)
{
    if (!(gamma < 0.0) || !(sigma_gamma > 0.0) || !isfinite(sigma_gamma) || !isfinite(m0) || !isfinite(m0_true))
        return NAN;
    double M_m = -1.0 / gamma - m0, M_true = m0_true + M_m;
    double gamma_true = M_true > 0.0 ? -1.0 / M_true : -INFINITY; /* a true mass below -M_m: far below */
    return (gamma - gamma_true) / sigma_gamma;
}

/* The covariance Cxx (stride ld) of (gamma, c_B) carried to (m0, b0_B) at
 * (gamma, b0_B). */
void est_sigmas_from_cov(const est_t *est, const double *Cxx, int ld, double gamma, hil_vec3_t b0_B,
                         est_estimate_t *out)
{
    double s = 1.0 + gamma * est->M_m; /* m0 / M */
    double c[3] = {s * b0_B.x, s * b0_B.y, s * b0_B.z};
    /* G = d(m0, b0_B) / d(gamma, c_B): m0 = -1/gamma - M_m, b0 = c / (1 + gamma M_m) */
    double G[4][4] = {{0}};
    G[0][0] = 1.0 / (gamma * gamma);
    for (int i = 0; i < 3; i++) {
        G[1 + i][0] = -est->M_m * c[i] / (s * s);
        G[1 + i][1 + i] = 1.0 / s;
    }
    double C[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double v = 0.0;
            for (int a = 0; a < 4; a++)
                for (int b = 0; b < 4; b++)
                    v += G[i][a] * Cxx[a * ld + b] * G[j][b];
            C[i][j] = v;
        }
    out->sigma_gamma = sqrt(fmax(Cxx[0], 0.0));
    out->sigma_m0 = est_sigma_m0_of(gamma, out->sigma_gamma);
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = sqrt(fmax(C[1 + i][1 + i], 0.0));
}

void est_sigmas_unknown(est_estimate_t *out)
{
    out->sigma_gamma = out->sigma_m0 = -1.0;
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = out->sigma_v_t_I[i] = -1.0;
}

/* Cramer-Rao bound of (gamma, c_B) from the position-level information F
 * (already divided by sigma^2), carried to (m0, b0_B) at (gamma, b0_B). */
void est_fill_sigmas(const est_t *est, const est_normal_t *F, double gamma, hil_vec3_t b0_B, est_estimate_t *out)
{
    double Finv[NPP_MAX * NPP_MAX];
    int np = est->np;
    est_sigmas_unknown(out);
    if (F->rows < 3 || est_invert_equilibrated(np, F->A, Finv) != 0)
        return;
    est_sigmas_from_cov(est, Finv, np, gamma, b0_B, out);
    for (int i = 0; np > NPP && i < 3; i++)
        out->sigma_v_t_I[i] = sqrt(fmax(Finv[(NPP + i) * np + NPP + i], 0.0));
}

/* chi-square with 3 degrees of freedom exceeded with probability 1e-6 */
#define EST_GATE_CHI2 30.66

/* The innovation gate of the history methods: 1 when a new 3-row block
 * (Phi, y; n parameters; noise white per axis with variance s2) disagrees
 * with the accepted solution X_acc by more than EST_GATE_CHI2 in the
 * Mahalanobis distance of r = y - Phi X_acc, whose covariance is
 * s2 I + Phi C_acc Phi^T (the measurement's noise and the solution's own
 * uncertainty). 0 before any accepted solve. */
int est_row_outlier(const est_t *est, int n, const double *Phi, const double *y, double s2)
{
    if (!est->have_acc)
        return 0;
    double r[3], S[9], z[3];
    for (int q = 0; q < 3; q++) {
        r[q] = y[q];
        for (int b = 0; b < n; b++)
            r[q] -= Phi[q * n + b] * est->X_acc[b];
    }
    for (int q = 0; q < 3; q++)
        for (int u = 0; u < 3; u++) {
            double v = q == u ? s2 : 0.0;
            for (int a = 0; a < n; a++)
                for (int b = 0; b < n; b++)
                    v += Phi[q * n + a] * est->C_acc[a * n + b] * Phi[u * n + b];
            S[q * 3 + u] = v;
        }
    if (hil_la_solve(3, S, r, z) != 0)
        return 0;
    return r[0] * z[0] + r[1] * z[1] + r[2] * z[2] > EST_GATE_CHI2;
}

/* Eq. A8-A10 for A X = B, applied to the equilibrated system
 * (D A D) z = D B, z = D^-1 X, D = diag(A_ii^-1/2), so that the norms do
 * not add 1/kg to m; epsilon_A, epsilon_B are k_sigma times the expected
 * Frobenius norms of the first-order noise terms (varA, varB). The bound on
 * ||delta z|| gives |delta X_i| <= D_i ||delta z||, carried to m0 and b0:
 * X = (dgamma, db0_B) for the paper, (gamma, c_B[, d]) for the others. */
void est_appendix_a_bound(const est_t *est, const est_normal_t *ne, const double *X, double gamma, hil_vec3_t b0_B,
                          est_estimate_t *out)
{
    int n = ne->n;
    double D[NPP_MAX], As[NPP_MAX * NPP_MAX], Asinv[NPP_MAX * NPP_MAX], Bs[NPP_MAX], z[NPP_MAX];
    out->bound_rel = out->bound_m0 = out->bound_b0 = INFINITY;
    for (int i = 0; i < n; i++) {
        if (!(ne->A[i * n + i] > 0.0))
            return;
        D[i] = 1.0 / sqrt(ne->A[i * n + i]);
    }
    double eA2 = 0.0, eB2 = 0.0;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            As[i * n + j] = D[i] * ne->A[i * n + j] * D[j];
            eA2 += D[i] * D[i] * D[j] * D[j] * ne->varA[i * n + j];
        }
        Bs[i] = D[i] * ne->B[i];
        z[i] = X[i] / D[i];
        eB2 += D[i] * D[i] * ne->varB[i];
    }
    double k = est->cfg.bound_k_sigma, epsA = k * sqrt(eA2), epsB = k * sqrt(eB2);
    if (est_invert_equilibrated(n, As, Asinv) != 0)
        return;
    double nr2 = 0.0, nz2 = 0.0, nB2 = 0.0;
    for (int i = 0; i < n; i++) {
        double r = Bs[i]; /* r = B - A X (Eq. A10) */
        for (int j = 0; j < n; j++)
            r -= As[i * n + j] * z[j];
        nr2 += r * r;
        nz2 += z[i] * z[i];
        nB2 += Bs[i] * Bs[i];
    }
    double nAinv = mat_norm2(n, Asinv), nA = mat_norm2(n, As);
    double nr = sqrt(nr2), nz = sqrt(nz2), nB = sqrt(nB2);
    /* Eq. A8 (second-order terms N_1eps dropped) */
    double dz = nAinv * nAinv * nr * epsA + nAinv * (nz * epsA + epsB);
    /* Eq. A9 with Eq. A10 */
    if (nz > 0.0 && nA > 0.0 && nB > 0.0) {
        double kappa = nAinv * nA, zeta = nr / (nA * nz), gam = nB / (nA * nz);
        out->bound_rel = kappa * kappa * (epsA / nA) * zeta + kappa * (epsA / nA + (epsB / nB) * gam);
    }
    double dgamma = D[0] * dz;
    double dv = sqrt(D[1] * D[1] + D[2] * D[2] + D[3] * D[3]) * dz;
    out->bound_m0 = dgamma / (gamma * gamma); /* m0 = -1/gamma - M_m */
    if (est->cfg.method == EST_METHOD_PAPER) {
        out->bound_b0 = dv;
    } else {
        double s = 1.0 + gamma * est->M_m; /* b0 = c / s */
        out->bound_b0 = dv / fabs(s) + s * hil_v3_norm(b0_B) * est->M_m * dgamma / (s * s);
    }
}

/* A candidate is physically possible: m0 = -1/gamma - M_m > 0 (so
 * -1/M_m < gamma < 0) and b0_B in the carrier's envelope (config/robot
 * [base] size). No other limit: any carrier mass is allowed. */
static int plausible(const est_t *est, double gamma, hil_vec3_t b0_B)
{
    return isfinite(gamma) && gamma < 0.0 && gamma > -1.0 / est->M_m && hil_robot_b0_in_envelope(&est->robot, b0_B);
}

/* Accept or refuse a candidate (gamma, b0_B) from a solve. */
int est_judge(const est_t *est, int rows, double cond, int solved, double gamma, hil_vec3_t b0_B)
{
    if (rows < est->cfg.min_samples || !solved || !(cond <= est->cfg.cond_max))
        return EST_STATUS_ILL_CONDITIONED;
    return plausible(est, gamma, b0_B) ? EST_STATUS_UPDATED : EST_STATUS_IMPLAUSIBLE;
}

double est_rms(const est_normal_t *ne, const double *X)
{
    /* |y - Phi X|^2 = y^T y - 2 X^T B + X^T A X */
    int n = ne->n;
    double s = ne->yy;
    for (int i = 0; i < n; i++) {
        s -= 2.0 * X[i] * ne->B[i];
        for (int j = 0; j < n; j++)
            s += X[i] * ne->A[i * n + j] * X[j];
    }
    return ne->rows > 0 ? sqrt(fmax(s, 0.0) / (3.0 * ne->rows)) : 0.0;
}

/* The position-level normal equations of the window held in est->pts,
 * pre-whitened (est_whiten_pos), each row divided by `scale`. */
void est_window_pos_normal(const est_t *est, double scale, est_normal_t *ne)
{
    double prev_Phi[3 * NPP_MAX], prev_y[3];
    est_normal_init(ne, est->np);
    for (int i = 0; i < est->npts; i++) {
        double Phi[3 * NPP_MAX], y[3];
        est_row_pos(est, &est->pts[i], Phi, y);
        double raw_Phi[3 * NPP_MAX], raw_y[3];
        memcpy(raw_Phi, Phi, sizeof Phi);
        memcpy(raw_y, y, sizeof y);
        est_whiten_pos(est, i > 0 ? prev_Phi : NULL, prev_y, i > 0 ? est->pts[i].t - est->pts[i - 1].t : 0.0, Phi, y);
        est_whiten_att(est, &est->pts[i], Phi, y);
        memcpy(prev_Phi, raw_Phi, sizeof raw_Phi);
        memcpy(prev_y, raw_y, sizeof raw_y);
        for (int j = 0; j < 3 * est->np; j++)
            Phi[j] /= scale;
        for (int j = 0; j < 3; j++)
            y[j] /= scale;
        est_normal_add(ne, Phi, y);
        if (scale == 1.0)
            est_var_camera(ne, Phi, est->cfg.sigma_camera_m);
    }
}

/* Solve the running sums (RLS on (gamma, c_B); INTEGRAL on (gamma, c_B, d)). */
int est_solve_history(est_t *est, est_estimate_t *out)
{
    const est_normal_t *ne = &est->run;
    int n = ne->n;
    double X[NPP_MAX] = {0}, cond, cond_raw;
    int solved = ne->rows >= 1 && est_solve_equilibrated(n, ne->A, ne->B, X, &cond, &cond_raw) == 0;
    if (ne->rows < 1)
        cond = cond_raw = INFINITY;
    out->n_samples = ne->rows;
    out->window_s = est->pts[est->npts - 1].t - est->run_t_first;
    out->cond_A = cond;
    out->cond_A_raw = cond_raw;
    double gamma = X[0], s = 1.0 + gamma * est->M_m;
    hil_vec3_t b0 = hil_v3_scale(hil_v3(X[1], X[2], X[3]), 1.0 / s); /* c = (1 + gamma M_m) b0 */
    int st = est_judge(est, ne->rows, cond, solved, gamma, b0);
    if (solved) {
        out->residual = est_rms(ne, X);
        est_appendix_a_bound(est, ne, X, gamma, b0, out);
    }
    if (st == EST_STATUS_UPDATED) {
        est->gamma = gamma;
        est->b0_B = b0;
        if (n > NPP)
            est->dv_t = hil_v3(X[NPP], X[NPP + 1], X[NPP + 2]);
        /* for the innovation gate: X and its covariance (INTEGRAL: whitened
         * rows, white noise sigma_camera^2, so sigma^2 A^-1) */
        double C[NPP_MAX * NPP_MAX];
        int ok = est->cfg.method == EST_METHOD_RLS ? (est->rls_given_v ? -1 : est_rls_cov(est, C))
                                                   : est_invert_equilibrated(n, ne->A, C);
        if (ok == 0) {
            double s2 = est->cfg.method == EST_METHOD_RLS ? 1.0 : est->cfg.sigma_camera_m * est->cfg.sigma_camera_m;
            memcpy(est->X_acc, X, (size_t)n * sizeof X[0]);
            for (int k = 0; k < n * n; k++)
                est->C_acc[k] = s2 * C[k];
            est->have_acc = 1;
        }
    }
    return st;
}
