/* The paper's method (Li, Wang, Liu 2016, Section 3.4): the error of
 * Eq. 39 linearised about the temporary estimates (gamma_tem, b0_tem)
 * (Eq. 40-49), v_e from the camera by Eq. 30 with a five-point derivative,
 * the windowed least squares A X = B over [t - dt, t] (Eq. 50-57) with its
 * errors-in-variables correction and damped step, the temporary estimates
 * following each accepted result (Eq. 58), and its sandwich covariance.
 *   PAPER: v_e - f(gamma_tem, b0_tem) = v_hat(b0_tem) dgamma
 *                                      + omega_hat(gamma_tem)~ R db0_B   (Eq. 48-49)
 */
#include "estimator/est_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_linalg.h"

/* Velocity level for the paper at carrier rate w, linearised about
 * (gamma_tem, b0_tem_B): Phi = [v_hat(b0_tem) (Eq. 43), omega_hat(gamma_tem)~ R_IB (Eq. 46-47)],
 * y = v_e - v_e_tem with v_e_tem = f(gamma_tem, b0_tem) of Eq. 27 (Eq. 49). */
static void row_paper_at(const est_t *est, const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_eo, hil_vec3_t v_ec,
                         hil_vec3_t v_e, double gamma_tem, hil_vec3_t b0_tem_B, double *Phi, double *y)
{
    hil_vec3_t b0_I = hil_m3_mul_v(p->R_IB, b0_tem_B);
    hil_vec3_t u = hil_v3_add(v_ec, hil_v3_cross(w, p->L_hat_1e));
    hil_vec3_t v_hat = hil_v3_add(u, hil_v3_scale(hil_v3_cross(w, b0_I), est->M_m)); /* Eq. 43 */
    hil_vec3_t omega_hat = hil_v3_scale(w, 1.0 + est->M_m * gamma_tem);              /* Eq. 46 */
    est_put_col(Phi, NPV, 0, v_hat);
    est_put_mat(Phi, NPV, 1, hil_m3_mul(hil_m3_skew(omega_hat), p->R_IB));
    /* Eq. 27 at the temporary estimates */
    hil_vec3_t f = hil_v3_add(hil_v3_add(v_eo, hil_v3_cross(w, p->L_1e)), hil_v3_scale(u, gamma_tem));
    f = hil_v3_add(f, hil_v3_scale(hil_v3_cross(w, b0_I), 1.0 + gamma_tem * est->M_m));
    hil_v3_store(hil_v3_sub(v_e, f), y);
}

void est_row_paper(const est_t *est, const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double gamma_tem,
                   hil_vec3_t b0_tem_B, double *Phi, double *y)
{
    row_paper_at(est, p, w, p->v_eo, p->v_ec, v_e, gamma_tem, b0_tem_B, Phi, y);
}

/* The measured quantities in the paper's row besides the camera: the joint
 * rates (xi < n) and the carrier rate's axes (xi = n, n + 1, n + 2). */
#define NXI (HIL_NJ + 3)

/* The derivative of the paper's row (Phi, y) with respect to measured
 * quantity xi (NXI above): Phi and y are affine in each, so the difference
 * with a unit perturbation is exact. */
static void row_paper_d(const est_t *est, const est_pt_t *p, int xi, hil_vec3_t v_e, double gamma_tem,
                        hil_vec3_t b0_tem_B, const double *Phi, const double *y, double *dPhi, double *dy)
{
    hil_vec3_t w = p->omega0, v_eo = p->v_eo, v_ec = p->v_ec;
    int n = est->robot.n;
    if (xi < n) {
        v_eo = hil_v3_add(v_eo, p->Jm[xi]);
        v_ec = hil_v3_add(v_ec, p->Jhm[xi]);
    } else if (xi == n) {
        w.x += 1.0;
    } else if (xi == n + 1) {
        w.y += 1.0;
    } else {
        w.z += 1.0;
    }
    double P1[3 * NPV], y1[3];
    row_paper_at(est, p, w, v_eo, v_ec, v_e, gamma_tem, b0_tem_B, P1, y1);
    for (int i = 0; i < 3 * NPV; i++)
        dPhi[i] = P1[i] - Phi[i];
    for (int i = 0; i < 3; i++)
        dy[i] = y1[i] - y[i];
}

/* 1 sigma of measured quantity xi of the paper's row. */
static double sigma_xi(const est_t *est, int xi)
{
    return xi < est->robot.n ? est->cfg.sigma_joint_rate_rad_s : est->cfg.sigma_gyro_rad_s;
}

/* Velocity of sample i: given (has_v_e), or Eq. 30 with dDelta P/dt by
 * the five-point central difference over samples i-2..i+2 (fourth order:
 * at 4 Hz the three-point one's (w h)^2 / 6 error biased m0 by tens of kg,
 * docs/ESTIMATOR.md); noise std of that velocity per axis in *sig_v. 0 when
 * it cannot be formed (end of data, a gap, uneven spacing). */
int est_velocity_at(const est_t *est, const est_pt_t *pts, int n, int i, hil_vec3_t *v_e, double *sig_v)
{
    const est_pt_t *p = &pts[i];
    if (p->has_v_e) {
        *v_e = p->v_e;
        *sig_v = 0.0;
        return 1;
    }
    if (i < 2 || i + 2 >= n)
        return 0;
    double h = (pts[i + 2].t - pts[i - 2].t) / 4.0;
    for (int k = i - 2; k < i + 2; k++) {
        double d = pts[k + 1].t - pts[k].t;
        if (d > est->cfg.gap_max_s || fabs(d - h) > 0.1 * h)
            return 0;
    }
    hil_vec3_t d = hil_v3_scale(hil_v3_sub(pts[i - 2].dP, pts[i + 2].dP), 1.0);
    d = hil_v3_axpy(d, 8.0, hil_v3_sub(pts[i + 1].dP, pts[i - 1].dP));
    /* Eq. 30: v_e = -dDelta P/dt + v_t */
    *v_e = hil_v3_add(hil_v3_scale(d, -1.0 / (12.0 * h)), est->cfg.v_t_I);
    *sig_v = est->cfg.sigma_camera_m * sqrt(130.0) / (12.0 * h);
    return 1;
}

/* Sample i with its rate terms on the time base of its velocity. Eq. 30's
 * five-point derivative of the camera's positions is not the velocity at
 * t_i but its mean over [t_i - 2h, t_i + 2h] under the stencil's kernel,
 * (8 [|s| < h] - 1) / 12h. The joint rates the controller commands step
 * every cycle, and the carrier's rate with them (zero angular momentum),
 * so Eq. 27 at the instant t_i with the measured rates is set against a
 * velocity they did not make: an error in the regressor's variables that
 * moves with the rates themselves, so no residual shows it, and on a heavy
 * carrier, whose gamma and b0 terms are small, it decides the estimate
 * (docs/ESTIMATOR.md, "What departs from the paper"). The same stencil on
 * the joint angles and on the attitude gives those rates' means under the
 * same kernel exactly (angles and attitude are the rates' integrals), so
 * v_eo and v_ec are formed from the joint angles' five-point rates
 * (Jm, Jhm at t_i: the kernel's second moment is zero, so their change
 * over the stencil enters at third order) and omega0 from the attitude's
 * (the rotation from q_IB(t_i) to each neighbour, in B, then to I). The
 * rest of the sample stays at t_i. A given velocity (has_v_e) keeps its
 * own rates. */
static void paper_stencil_rates(const est_t *est, const est_pt_t *pts, int i, est_pt_t *out)
{
    static const double c[5] = {1.0, -8.0, 0.0, 8.0, -1.0};
    *out = pts[i];
    if (pts[i].has_v_e)
        return;
    double h = (pts[i + 2].t - pts[i - 2].t) / 4.0;
    hil_vec3_t om = hil_v3_zero(), vo = hil_v3_zero(), vc = hil_v3_zero();
    hil_quat_t qi_inv = hil_quat_conj(pts[i].q_IB);
    for (int k = 0; k < 5; k++)
        if (c[k] != 0.0)
            om = hil_v3_axpy(om, c[k] / (12.0 * h), hil_quat_log(hil_quat_mul(qi_inv, pts[i - 2 + k].q_IB)));
    for (int j = 0; j < est->robot.n; j++) {
        double td = 0.0;
        for (int k = 0; k < 5; k++)
            td += c[k] * pts[i - 2 + k].theta[j];
        td /= 12.0 * h;
        vo = hil_v3_axpy(vo, td, pts[i].Jm[j]);
        vc = hil_v3_axpy(vc, td, pts[i].Jhm[j]);
    }
    out->omega0 = hil_m3_mul_v(pts[i].R_IB, om);
    out->v_eo = vo;
    out->v_ec = vc;
}

/* One row of the paper's window with what its covariance needs. */
typedef struct paper_row {
    int i;                                 /* index in est->pts */
    double Phi[3 * NPV], y[3];             /* Eq. 49 at the linearisation point */
    double dPhi[NXI][3 * NPV], dy[NXI][3]; /* derivatives by each measured quantity (row_paper_d) */
} paper_row_t;

/* Camera-noise covariance (per axis) of the five-point velocities of
 * samples i and l (est_velocity_at: v_e = -(dP_(i-2) - 8 dP_(i-1) + 8 dP_(i+1)
 * - dP_(i+2)) / 12h + v_t), from the camera's correlation (est_cam_corr). */
static double ve_cov(const est_t *est, int i, int l)
{
    static const double c[5] = {1.0, -8.0, 0.0, 8.0, -1.0};
    const est_pt_t *P = est->pts;
    if (P[i].has_v_e || P[l].has_v_e)
        return 0.0;
    double hi = (P[i + 2].t - P[i - 2].t) / 4.0, hl = (P[l + 2].t - P[l - 2].t) / 4.0, s = 0.0;
    for (int a = 0; a < 5; a++) {
        if (c[a] == 0.0)
            continue;
        for (int b = 0; b < 5; b++) {
            if (c[b] == 0.0)
                continue;
            const est_pt_t *pa = &P[i - 2 + a], *pb = &P[l - 2 + b];
            s += c[a] * c[b] * est_cam_corr(est, pa->g, pa->t, pb->g, pb->t);
        }
    }
    double sc = est->cfg.sigma_camera_m;
    return s * sc * sc / (144.0 * hi * hl);
}

/* The paper's update (Eq. 50-58) over the window held in est->pts, with
 * three repairs (docs/ESTIMATOR.md, "What departs from the paper"):
 *  - its rates on the five-point time base of its velocity, from the
 *    measured joint angles and attitude (paper_stencil_rates);
 *  - errors in variables: its regressors hold those joint and carrier
 *    rates; the expected products of their noise are taken out of the
 *    normal equations (bias-corrected least squares), A_c = A - sum
 *    sigma^2 dPhi^T dPhi, B_c = B - sum sigma^2 dPhi^T dy;
 *  - a step that leaves the physical range is halved until it does not
 *    (damped Gauss-Newton), so that one bad window cannot freeze the
 *    linearisation point.
 * Its covariance (*cov, 4 x 4 on (gamma, b0_B)) is the sandwich
 * A_c^-1 S A_c^-1 with S from the camera noise of the five-point
 * velocities (correlated across neighbouring samples, and through the
 * camera's own correlation) and the joint-rate and gyro noise of each
 * row. */
int est_solve_paper(est_t *est, est_estimate_t *out, double *cov, int *have_cov)
{
    int n = est->npts;
    double gamma_tem = est->gamma;
    hil_vec3_t b0_tem = est->b0_B;
    est_normal_t ne;
    double X[NPV] = {0}, Ac[NPV * NPV], Bc[NPV], cond = INFINITY, cond_raw = INFINITY;
    int solved = 0, nr = 0, st = EST_STATUS_ILL_CONDITIONED;
    double t_first = est->pts[0].t;
    *have_cov = 0;
    if (est->prow_cap < n) {
        paper_row_t *r = realloc(est->prow, (size_t)n * sizeof *r);
        if (!r)
            return EST_STATUS_ILL_CONDITIONED;
        est->prow = r;
        est->prow_cap = n;
    }
    paper_row_t *rows = est->prow;
    est_normal_init(&ne, NPV);
    for (int it = 0; it < est->cfg.gn_iterations; it++) {
        est_normal_init(&ne, NPV);
        memset(Ac, 0, sizeof Ac);
        memset(Bc, 0, sizeof Bc);
        nr = 0;
        for (int i = 0; i < n; i++) {
            hil_vec3_t v_e;
            double sig_v;
            if (!est_velocity_at(est, est->pts, n, i, &v_e, &sig_v))
                continue;
            if (ne.rows == 0)
                t_first = est->pts[i].t;
            paper_row_t *r = &rows[nr++];
            r->i = i;
            est_pt_t pk;
            paper_stencil_rates(est, est->pts, i, &pk);
            est_row_paper(est, &pk, pk.omega0, v_e, gamma_tem, b0_tem, r->Phi, r->y);
            est_normal_add(&ne, r->Phi, r->y); /* Eq. 55, 56 */
            est_appendix_a_terms(est, &pk, v_e, sig_v, gamma_tem, b0_tem, &ne);
            for (int xi = 0; xi < NXI; xi++) {
                double s2 = sigma_xi(est, xi) * sigma_xi(est, xi);
                row_paper_d(est, &pk, xi, v_e, gamma_tem, b0_tem, r->Phi, r->y, r->dPhi[xi], r->dy[xi]);
                if (s2 == 0.0)
                    continue;
                for (int a = 0; a < NPV; a++)
                    for (int q = 0; q < 3; q++) {
                        double da = r->dPhi[xi][q * NPV + a];
                        for (int b = 0; b < NPV; b++)
                            Ac[a * NPV + b] -= s2 * da * r->dPhi[xi][q * NPV + b];
                        Bc[a] -= s2 * da * r->dy[xi][q];
                    }
            }
        }
        /* Ac holds -N (N: the expected noise products); the correction is
         * meaningful only where the data's signal exceeds the noise in
         * every direction, A - 2N = (A - N) - N > 0; else the window does
         * not identify the parameters (refused as ill-conditioned) */
        double A2N[NPV * NPV], D[NPV];
        for (int k = 0; k < NPV; k++)
            D[k] = ne.A[k * NPV + k] > 0.0 ? 1.0 / sqrt(ne.A[k * NPV + k]) : 0.0;
        for (int a = 0; a < NPV; a++)
            for (int b = 0; b < NPV; b++)
                A2N[a * NPV + b] = D[a] * (ne.A[a * NPV + b] + 2.0 * Ac[a * NPV + b]) * D[b];
        for (int k = 0; k < NPV * NPV; k++)
            Ac[k] += ne.A[k];
        for (int k = 0; k < NPV; k++)
            Bc[k] += ne.B[k];
        solved = ne.rows >= 1 && hil_la_posdef(NPV, A2N) &&
                 est_solve_equilibrated(NPV, Ac, Bc, X, &cond, &cond_raw) == 0; /* Eq. 57 */
        st = est_judge(est, ne.rows, cond, solved, gamma_tem + X[0], hil_v3_add(b0_tem, hil_v3(X[1], X[2], X[3])));
        if (st == EST_STATUS_IMPLAUSIBLE) {
            /* damped step: halve it until the candidate is physical */
            for (int h = 0; h < 30 && st == EST_STATUS_IMPLAUSIBLE; h++) {
                for (int k = 0; k < NPV; k++)
                    X[k] *= 0.5;
                st = est_judge(est, ne.rows, cond, solved, gamma_tem + X[0],
                               hil_v3_add(b0_tem, hil_v3(X[1], X[2], X[3])));
            }
        }
        if (st != EST_STATUS_UPDATED)
            break;
        gamma_tem += X[0]; /* Eq. 41, 53 */
        b0_tem = hil_v3_add(b0_tem, hil_v3(X[1], X[2], X[3]));
    }
    out->n_samples = ne.rows;
    out->window_s = ne.rows > 0 ? est->pts[n - 1].t - t_first : 0.0;
    out->cond_A = cond;
    out->cond_A_raw = cond_raw;
    if (solved) {
        out->residual = est_rms(&ne, X);
        est_appendix_a_bound(est, &ne, X, gamma_tem, b0_tem, out);
    }
    if (st != EST_STATUS_UPDATED)
        return st;
    est->gamma = gamma_tem; /* the temporary estimates follow (Eq. 58 onwards) */
    est->b0_B = b0_tem;

    /* the sandwich: S = Cov(sum_k Phi_k^T e_k) */
    double S[NPV * NPV] = {0}, Ainv[NPV * NPV];
    for (int k = 0; k < nr; k++) {
        const paper_row_t *r = &rows[k];
        for (int xi = 0; xi < NXI; xi++) {
            double s2 = sigma_xi(est, xi) * sigma_xi(est, xi), g[NPV] = {0};
            if (s2 == 0.0)
                continue;
            for (int q = 0; q < 3; q++) {
                double e = r->dy[xi][q]; /* d(y - Phi X) / dxi */
                for (int b = 0; b < NPV; b++)
                    e -= r->dPhi[xi][q * NPV + b] * X[b];
                for (int a = 0; a < NPV; a++)
                    g[a] += r->Phi[q * NPV + a] * e;
            }
            for (int a = 0; a < NPV; a++)
                for (int b = 0; b < NPV; b++)
                    S[a * NPV + b] += s2 * g[a] * g[b];
        }
        for (int l = k; l < nr; l++) {
            const paper_row_t *u = &rows[l];
            if (!(est->cfg.tau_camera_s > 0.0) && u->i - r->i > 4)
                break;
            double c = ve_cov(est, r->i, u->i);
            if (c == 0.0)
                continue;
            for (int a = 0; a < NPV; a++)
                for (int b = 0; b < NPV; b++) {
                    double v = 0.0;
                    for (int q = 0; q < 3; q++)
                        v += r->Phi[q * NPV + a] * u->Phi[q * NPV + b];
                    S[a * NPV + b] += c * v;
                    if (l != k)
                        S[b * NPV + a] += c * v;
                }
        }
    }
    if (est_invert_equilibrated(NPV, Ac, Ainv) != 0)
        return st;
    for (int i = 0; i < NPV; i++)
        for (int j = 0; j < NPV; j++) {
            double v = 0.0;
            for (int a = 0; a < NPV; a++)
                for (int b = 0; b < NPV; b++)
                    v += Ainv[i * NPV + a] * S[a * NPV + b] * Ainv[j * NPV + b];
            cov[i * NPV + j] = v;
        }
    *have_cov = 1;
    return st;
}

/* The paper's covariance on (gamma, b0_B) carried to (m0, b0_B). */
void est_sigmas_paper(const double *cov, double gamma, est_estimate_t *out)
{
    out->sigma_gamma = sqrt(fmax(cov[0], 0.0));
    out->sigma_m0 = est_sigma_m0_of(gamma, out->sigma_gamma);
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = sqrt(fmax(cov[(1 + i) * NPV + 1 + i], 0.0));
}
