/* Exact recursive least squares with exponential forgetting on the linear
 * form of Eq. 27 (est_internal.h), kept in information form (running A
 * and B, solved by est_solve_history):
 *   y = v_e - v_eo - omega0 x L_1e = gamma u + omega0~ R c_B,  u = v_ec + omega0 x L_hat_1e,
 * c = (1 + gamma M_m) b0, each row taken as its integral between two
 * samples 4 s apart (rls_row): the difference quotient of the
 * position-level identity, with its own covariance (rls_noise_add,
 * est_rls_cov).
 */
#include "estimator/est_internal.h"

#include <math.h>
#include <string.h>

/* Velocity level for RLS at carrier rate w: Phi = [u, w~ R_IB], y = v_e - v_eo - w x L_1e. */
void est_row_rls(const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double *Phi, double *y)
{
    hil_vec3_t u = hil_v3_add(p->v_ec, hil_v3_cross(w, p->L_hat_1e));
    est_put_col(Phi, NPV, 0, u);
    est_put_mat(Phi, NPV, 1, hil_m3_mul(hil_m3_skew(w), p->R_IB));
    hil_v3_store(hil_v3_sub(hil_v3_sub(v_e, p->v_eo), hil_v3_cross(w, p->L_1e)), y);
}

/* RLS's row of sample i: Eq. 27 integrated from t_(i-K) to t_(i+K), i.e.
 * the difference quotient of both sides of the position-level identity
 * (est_row_pos_abs) over those two samples (K = RLS_K):
 *   y = D[-Delta P + v_t (t - t0) - L_1e],  Phi = [D[L_hat_1e], D[R_IB]] on (gamma, c_B),
 * D[f] = (f(t_(i+K)) - f(t_(i-K))) / (t_(i+K) - t_(i-K)); D of the constant
 * d is zero. D[-Delta P] + v_t is the end-effector velocity of Eq. 30
 * averaged over the baseline, and D[L_1e], D[L_hat_1e], D[R_IB] c_B are
 * the same averages of v_eo + omega0 x L_1e, u and omega0~ R_IB c_B of
 * Eq. 27, so the equation holds exactly whatever the joint rates do
 * between the samples (no difference error; the gyro rate is not needed).
 * Not the five-point derivative of est_velocity_at() against Eq. 27 at an
 * instant: on the 4 Hz rate steps of a closed-loop run that mismatch biased
 * m0 by far more than the sigma; and not a five-point difference of both
 * sides either: on recorded manoeuvres it was biased where a 2 s or 4 s
 * baseline is not (docs/ESTIMATOR.md, "RLS"). The row's noise
 * is -a (n_(i+K) - n_(i-K)), a = 1 / (t_(i+K) - t_(i-K)), shared with the
 * rows 2K samples away (rls_noise_add). 0 when it cannot be formed (fewer
 * samples, a gap above gap_max_s, or spacing off by more than 10 %). */
static int rls_row(const est_t *est, const est_pt_t *pts, int n, int i, double *Phi, double *y, double *a_out)
{
    if (i < RLS_K || i + RLS_K >= n)
        return 0;
    double h = (pts[i + RLS_K].t - pts[i - RLS_K].t) / (2.0 * RLS_K);
    for (int k = i - RLS_K; k < i + RLS_K; k++) {
        double d = pts[k + 1].t - pts[k].t;
        if (d > est->cfg.gap_max_s || fabs(d - h) > 0.1 * h)
            return 0;
    }
    double a = 1.0 / (pts[i + RLS_K].t - pts[i - RLS_K].t);
    double P0[3 * NPP_MAX], y0[3], P1[3 * NPP_MAX], y1[3];
    est_row_pos_abs(est, &pts[i - RLS_K], P0, y0);
    est_row_pos_abs(est, &pts[i + RLS_K], P1, y1);
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < NPV; c++)
            Phi[r * NPV + c] = a * (P1[r * est->np + c] - P0[r * est->np + c]);
        y[r] = a * (y1[r] - y0[r]);
    }
    *a_out = a;
    return 1;
}

/* Covariance / sigma_camera^2 of the camera noise of two RLS rows, each
 * a (n(g+K) - n(g-K)) per axis (without the a's): white noise 2 for the
 * same row, -1 for rows 2K apart (one shared sample), else 0. */
static double rls_noise_corr(const est_t *est, long ga, double ta0, double ta1, long gb, double tb0, double tb1)
{
    return est_cam_corr(est, ga + RLS_K, ta1, gb + RLS_K, tb1) - est_cam_corr(est, ga + RLS_K, ta1, gb - RLS_K, tb0) -
           est_cam_corr(est, ga - RLS_K, ta0, gb + RLS_K, tb1) + est_cam_corr(est, ga - RLS_K, ta0, gb - RLS_K, tb0);
}

/* The camera noise of a new RLS row Phi (centre sample g, camera samples
 * at t0 and t1, noise factor a, weight 1) in the covariance of
 * B = sum_k w_k Phi_k^T y_k: the row's own variance and its covariance with
 * the earlier rows whose noise correlates with it (rls_noise_corr).
 * Called after the sums were forgotten by lambda (rls_SB by lambda^2). */
static void rls_noise_add(est_t *est, long g, double t0, double t1, double a, const double *Phi, double lambda)
{
    for (int k = 0; k < est->rls_nrecent; k++)
        est->rls_recent[k].w *= lambda;
    for (int k = -1; k < est->rls_nrecent; k++) {
        const double *Q = k < 0 ? Phi : est->rls_recent[k].Phi;
        double c =
            k < 0 ? rls_noise_corr(est, g, t0, t1, g, t0, t1)
                  : rls_noise_corr(est, g, t0, t1, est->rls_recent[k].g, est->rls_recent[k].t0, est->rls_recent[k].t1);
        if (c == 0.0)
            continue;
        /* a stored row's w is its a times its forgetting weight */
        double f = c * a * (k < 0 ? a : est->rls_recent[k].w);
        for (int i = 0; i < NPV; i++)
            for (int j = 0; j < NPV; j++) {
                double v = 0.0;
                for (int r = 0; r < 3; r++)
                    v += Phi[r * NPV + i] * Q[r * NPV + j];
                est->rls_SB[i * NPV + j] += f * v;
                if (k >= 0) /* Phi^T Q + Q^T Phi */
                    est->rls_SB[j * NPV + i] += f * v;
            }
    }
    /* drop the rows no later row can correlate with: white, 2K samples
     * back; Gauss-Markov, 14 tau back (exp(-14) < 1e-6); at most
     * RLS_RECENT_MAX kept */
    double tau = est->cfg.tau_camera_s;
    int drop = 0;
    while (drop < est->rls_nrecent) {
        const est_rls_row_t *o = &est->rls_recent[drop];
        int old = tau > 0.0 ? t0 - o->t1 > 14.0 * tau : g - o->g >= 2 * RLS_K;
        if (!old && est->rls_nrecent - drop < RLS_RECENT_MAX)
            break;
        drop++;
    }
    if (drop > 0) {
        memmove(&est->rls_recent[0], &est->rls_recent[drop],
                (size_t)(est->rls_nrecent - drop) * sizeof est->rls_recent[0]);
        est->rls_nrecent -= drop;
    }
    est->rls_recent[est->rls_nrecent].g = g;
    est->rls_recent[est->rls_nrecent].t0 = t0;
    est->rls_recent[est->rls_nrecent].t1 = t1;
    est->rls_recent[est->rls_nrecent].w = a;
    memcpy(est->rls_recent[est->rls_nrecent].Phi, Phi, sizeof est->rls_recent[0].Phi);
    est->rls_nrecent++;
}

/* One RLS row (centre sample g, camera samples at t0, t1, noise factor a)
 * into the forgotten sums and their noise covariance. */
static void rls_add_row(est_t *est, long g, double t0, double t1, double a, const double *Phi, const double *y,
                        double lam)
{
    est_normal_scale(&est->run, lam);
    for (int k = 0; k < NPV * NPV; k++)
        est->rls_SB[k] *= lam * lam;
    est_normal_add(&est->run, Phi, y);
    est_var_camera(&est->run, Phi, est->cfg.sigma_camera_m * a * sqrt(2.0)); /* Appendix A (white) */
    rls_noise_add(est, g, t0, t1, a, Phi, lam);
}

/* RLS: the row that became available: the newest sample itself when
 * its v_e is given (Eq. 27 as it stands), else the one RLS_K back
 * (rls_row). Called by accumulate() (est_core.c) after the sample's
 * position-level sums; lam is its forgetting factor. */
void est_rls_accumulate(est_t *est, double lam)
{
    int n = est->npts;
    const est_pt_t *p = &est->pts[n - 1];
    double Phi[3 * NPP_MAX], y[3];
    if (p->has_v_e) {
        hil_vec3_t v_e;
        double sig_v;
        est_velocity_at(est, est->pts, n, n - 1, &v_e, &sig_v);
        est_normal_scale(&est->run, lam);
        est_row_rls(p, p->omega0, v_e, Phi, y);
        est_normal_add(&est->run, Phi, y);
        est_appendix_a_terms(est, p, v_e, sig_v, 0.0, hil_v3_zero(), &est->run);
        est->rls_given_v = 1;
        return;
    }
    int i = n - 1 - RLS_K;
    double a;
    if (i < 0 || !rls_row(est, est->pts, n, i, Phi, y, &a))
        return;
    const est_pt_t *p0 = &est->pts[i - RLS_K], *p1 = &est->pts[i + RLS_K];
    long g = est->pts[i].g;
    double s2 = a * a * est->cfg.sigma_camera_m * est->cfg.sigma_camera_m *
                rls_noise_corr(est, g, p0->t, p1->t, g, p0->t, p1->t);
    int out = est_row_outlier(est, NPV, Phi, y, s2);
    if (est->have_suspect) {
        est->have_suspect = 0;
        if (out) /* two in a row: a lasting change, not a spike */
            rls_add_row(est, est->rls_suspect.g, est->rls_suspect.t0, est->rls_suspect.t1, est->rls_suspect.a,
                        est->rls_suspect.Phi, est->rls_suspect.y, lam);
        else
            est->skipped[EST_SKIP_OUTLIER]++;
    } else if (out) {
        est->have_suspect = 1;
        est->rls_suspect.g = g;
        est->rls_suspect.t0 = p0->t;
        est->rls_suspect.t1 = p1->t;
        est->rls_suspect.a = a;
        memcpy(est->rls_suspect.Phi, Phi, sizeof est->rls_suspect.Phi);
        memcpy(est->rls_suspect.y, y, sizeof est->rls_suspect.y);
        return;
    }
    rls_add_row(est, g, p0->t, p1->t, a, Phi, y, lam);
}

/* RLS's own covariance: X = A^-1 B with B's noise covariance
 * sigma_camera^2 rls_SB, so Cov X = sigma_camera^2 A^-1 rls_SB A^-1 (the
 * sandwich: its rows are not independent, see rls_noise_add). */
int est_rls_cov(const est_t *est, double *C)
{
    double Ainv[NPV * NPV], T[NPV * NPV];
    if (est->run.rows < 3 || est_invert_equilibrated(NPV, est->run.A, Ainv) != 0)
        return -1;
    double s2 = est->cfg.sigma_camera_m * est->cfg.sigma_camera_m;
    for (int i = 0; i < NPV; i++)
        for (int j = 0; j < NPV; j++) {
            double v = 0.0;
            for (int k = 0; k < NPV; k++)
                v += est->rls_SB[i * NPV + k] * Ainv[k * NPV + j];
            T[i * NPV + j] = v;
        }
    for (int i = 0; i < NPV; i++)
        for (int j = 0; j < NPV; j++) {
            double v = 0.0;
            for (int k = 0; k < NPV; k++)
                v += Ainv[i * NPV + k] * T[k * NPV + j];
            C[i * NPV + j] = s2 * v;
        }
    return 0;
}

void est_fill_sigmas_rls(const est_t *est, double gamma, hil_vec3_t b0_B, est_estimate_t *out)
{
    double C[NPV * NPV];
    est_sigmas_unknown(out);
    if (est_rls_cov(est, C) == 0)
        est_sigmas_from_cov(est, C, NPV, gamma, b0_B, out);
}
