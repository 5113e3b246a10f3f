/* The mass-property estimator (estimator.h): the paper's windowed,
 * linearised least squares (Li, Wang, Liu 2016, Eq. 38-58, Appendix A), an
 * exact RLS on the linear form of Eq. 27, and the position-level form.
 *
 * Regressors, per sample k (every vector in I, R = R_IB):
 *   velocity level, y = v_e - v_eo - omega0 x L_1e   (Eq. 27 rearranged)
 *     RLS:   y = gamma u + omega0~ R c_B,  u = v_ec + omega0 x L_hat_1e, taken as its
 *            integral between two samples 4 s apart (rls_row): the difference quotient
 *            of the position-level identity below, with its own covariance
 *     PAPER: v_e - f(gamma_tem, b0_tem) = v_hat(b0_tem) dgamma
 *                                        + omega_hat(gamma_tem)~ R db0_B   (Eq. 48-49)
 *   position level (Eq. 8 + Eq. 9: P_e = r_g + L_1e + gamma L_hat_1e + (1 + gamma M_m) b0):
 *     y = -Delta P + v_t (t - t0) - L_1e = gamma L_hat_1e + R c_B + d,  d = r_g - P_G(t0)
 * The integrals of Eq. 50-56 are sums over the samples (uniform camera
 * rate), which scales A and B alike and leaves X, cond(A) and Eq. A9 as they are.
 */
#include "estimator/estimator.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_linalg.h"
#include "common/hil_model.h"

#define NPV 4 /* velocity-level parameters (gamma, c_B or dgamma, db0_B) */
#define NPP 7      /* position-level parameters (gamma, c_B, d) */
#define NPP_MAX 10 /* and the target velocity's correction dv_t ([integral] estimate_v_t) */
/* RLS's difference reaches RLS_K samples either side (rls_row): at the
 * paper's 4 Hz camera +-2 s, a 4 s baseline: longer than the
 * closed loop's time constant (3.3 s at the gain 0.3 1/s of [gains] K), short against the manoeuvre's
 * periods (20 s and more); docs/ESTIMATOR.md has the other baselines tried */
#define RLS_K 8
#define RLS_SPAN (2 * RLS_K + 1)
/* RLS rows whose camera noise can still correlate with a new row's: 2K for
 * white noise; with a Gauss-Markov camera error up to this many (whichever
 * first, rls_noise_add: beyond 14 tau the correlation is below 1e-6) */
#define RLS_RECENT_MAX 512

/* One accepted sample with the model quantities that do not depend on the
 * mass properties (L_ie and L_hat_ie for i >= 1 do not, hil_model.h). */
typedef struct est_pt {
    double t;
    long g; /* index among all accepted samples since the reset (camera noise of RLS rows) */
    hil_quat_t q_IB;
    hil_mat3_t R_IB;
    hil_vec3_t omega0, dP, L_1e, L_hat_1e, v_eo, v_ec;
    /* PAPER: v_eo and v_ec per unit rate of joint j (columns of J_m, J_hat_m,
     * Eq. 26): the measured joint rates' noise in its regressors */
    hil_vec3_t Jm[HIL_NJ], Jhm[HIL_NJ];
    int has_v_e;
    hil_vec3_t v_e;
} est_pt_t;

/* An RLS row kept for the correlation of its camera noise with later rows. */
typedef struct est_rls_row {
    long g;                 /* sample index of the row's centre */
    double t0, t1;          /* times of its two camera samples (t_(g-K), t_(g+K)) */
    double w, Phi[3 * NPV]; /* a times the current forgetting weight; the row */
} est_rls_row_t;

/* Normal equations A X = B of an n-parameter least squares, with y^T y. */
typedef struct est_normal {
    int n;
    double A[NPP_MAX * NPP_MAX];
    double B[NPP_MAX];
    double yy;
    int rows; /* samples (3 rows each) */
    /* Appendix A: variances of the first-order noise terms of each entry of A and B */
    double varA[NPP_MAX * NPP_MAX];
    double varB[NPP_MAX];
} est_normal_t;

struct est {
    est_config_t cfg;
    int np; /* position-level parameters: NPP, or NPP_MAX with estimate_v_t */
    hil_vec3_t dv_t; /* INTEGRAL with estimate_v_t: accepted correction of the configured v_t */
    hil_robot_t robot;
    double M_m;
    double gamma_nom;
    hil_vec3_t b0_nom_B;

    /* current estimate; for PAPER also the temporary estimates of Eq. 40 */
    double gamma;
    hil_vec3_t b0_B;
    est_estimate_t last;

    /* accepted samples: all within the window (PAPER, windowed INTEGRAL), else the last RLS_SPAN */
    est_pt_t *pts;
    int npts, cap;
    double t0; /* time of the first accepted sample: origin of v_t (t - t0) */
    /* position-level regressor of the first sample: later rows are taken
     * relative to it (a change of the nuisance d only), which keeps the sums small */
    double Phi_ref[3 * NPP_MAX], y_ref[3];
    int have_t0;
    double t_last_solve;
    int have_solve;

    /* running sums for the history methods (RLS, INTEGRAL with window 0) */
    est_normal_t run;     /* the method's own normal equations */
    est_normal_t run_pos; /* position-level information for the Cramer-Rao bound */
    long n_acc;           /* samples accepted since the reset */
    /* RLS: covariance of its B from the camera noise, divided by
     * sigma_camera^2 (its rows share camera samples, see rls_noise_add),
     * and the last rows that can still share one with a new row */
    double rls_SB[NPV * NPV];
    est_rls_row_t rls_recent[RLS_RECENT_MAX];
    int rls_nrecent;
    /* position-level row of the previous sample (for the camera's
     * Gauss-Markov pre-whitening, whiten_pos) */
    double prev_Phi[3 * NPP_MAX], prev_y[3], prev_t;
    int have_prev;
    int n_refused;
    struct paper_row *prow; /* PAPER: scratch rows of a solve */
    int prow_cap;
    /* RLS, INTEGRAL (history): the accepted solution in the method's own
     * parameters and its covariance, for the innovation gate (row_outlier) */
    double X_acc[NPP_MAX], C_acc[NPP_MAX * NPP_MAX];
    int have_acc;
    /* a measurement the gate failed, held back one step: dropped (an
     * outlier) when the next one passes, taken in before it when the next
     * one fails too (a lasting change, not a spike) */
    int have_suspect;
    est_pt_t suspect;          /* INTEGRAL: the sample */
    struct {
        long g;
        double Phi[3 * NPV], y[3], a, t0, t1;
    } rls_suspect;             /* RLS: the row */
    int rls_given_v; /* a row with a given v_e (has_v_e) is in the sums: its noise is unknown */
    double run_t_first;   /* time of the oldest sample in the sums */
    hil_quat_t q_first;   /* attitude of the oldest sample in the data */
    double rot_max;       /* largest rotation from q_first over the history */

    unsigned long skipped[EST_SKIP_COUNT];
};

/* ---- small helpers --------------------------------------------------------- */

static void normal_init(est_normal_t *ne, int n)
{
    memset(ne, 0, sizeof *ne);
    ne->n = n;
}

static void normal_scale(est_normal_t *ne, double lambda)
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
static void normal_add(est_normal_t *ne, const double *Phi, const double *y)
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
static int solve_equilibrated(int n, const double *A, const double *B, double *X, double *cond_eq, double *cond_raw)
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
static int invert_equilibrated(int n, const double *A, double *Ainv)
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

static void put_col(double *Phi, int n, int c, hil_vec3_t v)
{
    Phi[0 * n + c] = v.x;
    Phi[1 * n + c] = v.y;
    Phi[2 * n + c] = v.z;
}

static void put_mat(double *Phi, int n, int c, hil_mat3_t M)
{
    for (int r = 0; r < 3; r++)
        for (int j = 0; j < 3; j++)
            Phi[r * n + c + j] = M.m[r][j];
}

/* Camera noise sig (per axis of y) on one 3-row block: var(B_a) += sig^2 sum_r Phi_ra^2. */
static void var_camera(est_normal_t *ne, const double *Phi, double sig)
{
    for (int a = 0; a < ne->n; a++)
        for (int r = 0; r < 3; r++)
            ne->varB[a] += sig * sig * Phi[r * ne->n + a] * Phi[r * ne->n + a];
}

/* ---- regressors -------------------------------------------------------------- */

/* Position level: Phi = [L_hat_1e, R_IB, E] (3 x 7), y = -Delta P + v_t (t - t0) - L_1e. */
static void row_pos_abs(const est_t *est, const est_pt_t *p, double *Phi, double *y)
{
    int np = est->np;
    put_col(Phi, np, 0, p->L_hat_1e);
    put_mat(Phi, np, 1, p->R_IB);
    put_mat(Phi, np, 4, hil_m3_identity());
    if (np > NPP) /* v_t = v_t (config) + dv_t: -dv_t (t - t0) moves to the right-hand side */
        put_mat(Phi, np, NPP, hil_m3_scale(hil_m3_identity(), -(p->t - est->t0)));
    hil_vec3_t yy = hil_v3_sub(hil_v3_axpy(hil_v3_neg(p->dP), p->t - est->t0, est->cfg.v_t_I), p->L_1e);
    hil_v3_store(yy, y);
}

/* The same relative to the first sample: [L_hat_1e - L_hat_1e(t0), R_IB - R_IB(t0), E],
 * y - y(t0); the offset becomes d' = d + L_hat_1e(t0) gamma + R_IB(t0) c_B - y(t0). */
static void row_pos(const est_t *est, const est_pt_t *p, double *Phi, double *y)
{
    row_pos_abs(est, p, Phi, y);
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 4; c++)
            Phi[r * est->np + c] -= est->Phi_ref[r * est->np + c];
        y[r] -= est->y_ref[r];
    }
}

/* Velocity level for RLS at carrier rate w: Phi = [u, w~ R_IB], y = v_e - v_eo - w x L_1e. */
static void row_rls(const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double *Phi, double *y)
{
    hil_vec3_t u = hil_v3_add(p->v_ec, hil_v3_cross(w, p->L_hat_1e));
    put_col(Phi, NPV, 0, u);
    put_mat(Phi, NPV, 1, hil_m3_mul(hil_m3_skew(w), p->R_IB));
    hil_v3_store(hil_v3_sub(hil_v3_sub(v_e, p->v_eo), hil_v3_cross(w, p->L_1e)), y);
}

/* Velocity level for the paper at carrier rate w, linearised about
 * (gamma_tem, b0_tem_B): Phi = [v_hat(b0_tem) (Eq. 43), omega_hat(gamma_tem)~ R_IB (Eq. 46-47)],
 * y = v_e - v_e_tem with v_e_tem = f(gamma_tem, b0_tem) of Eq. 27 (Eq. 49). */
static void row_paper_at(const est_t *est, const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_eo, hil_vec3_t v_ec,
                         hil_vec3_t v_e, double gamma_tem, hil_vec3_t b0_tem_B, double *Phi, double *y)
{
    hil_vec3_t b0_I = hil_m3_mul_v(p->R_IB, b0_tem_B);
    hil_vec3_t u = hil_v3_add(v_ec, hil_v3_cross(w, p->L_hat_1e));
    hil_vec3_t v_hat = hil_v3_add(u, hil_v3_scale(hil_v3_cross(w, b0_I), est->M_m));  /* Eq. 43 */
    hil_vec3_t omega_hat = hil_v3_scale(w, 1.0 + est->M_m * gamma_tem);                  /* Eq. 46 */
    put_col(Phi, NPV, 0, v_hat);
    put_mat(Phi, NPV, 1, hil_m3_mul(hil_m3_skew(omega_hat), p->R_IB));
    /* Eq. 27 at the temporary estimates */
    hil_vec3_t f = hil_v3_add(hil_v3_add(v_eo, hil_v3_cross(w, p->L_1e)), hil_v3_scale(u, gamma_tem));
    f = hil_v3_add(f, hil_v3_scale(hil_v3_cross(w, b0_I), 1.0 + gamma_tem * est->M_m));
    hil_v3_store(hil_v3_sub(v_e, f), y);
}

static void row_paper(const est_t *est, const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double gamma_tem,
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

/* Correlation of the camera errors of two samples (index g, time t): 1 for
 * the same sample; for a first-order Gauss-Markov error exp(-|ta - tb| /
 * tau_camera), for white noise 0. */
static double cam_corr(const est_t *est, long ga, double ta, long gb, double tb)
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
static void whiten_pos(const est_t *est, const double *Phi_prev, const double *y_prev, double dt, double *Phi,
                       double *y)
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

/* Velocity of sample i: given (has_v_e), or Eq. 30 with dDelta P/dt by
 * the five-point central difference over samples i-2..i+2 (fourth order:
 * at 4 Hz the three-point one's (w h)^2 / 6 error biased m0 by tens of kg,
 * docs/ESTIMATOR.md); noise std of that velocity per axis in *sig_v. 0 when
 * it cannot be formed (end of data, a gap, uneven spacing). */
static int velocity_at(const est_t *est, const est_pt_t *pts, int n, int i, hil_vec3_t *v_e, double *sig_v)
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

/* RLS's row of sample i: Eq. 27 integrated from t_(i-K) to t_(i+K), i.e.
 * the difference quotient of both sides of the position-level identity
 * (row_pos_abs) over those two samples (K = RLS_K):
 *   y = D[-Delta P + v_t (t - t0) - L_1e],  Phi = [D[L_hat_1e], D[R_IB]] on (gamma, c_B),
 * D[f] = (f(t_(i+K)) - f(t_(i-K))) / (t_(i+K) - t_(i-K)); D of the constant
 * d is zero. D[-Delta P] + v_t is the end-effector velocity of Eq. 30
 * averaged over the baseline, and D[L_1e], D[L_hat_1e], D[R_IB] c_B are
 * the same averages of v_eo + omega0 x L_1e, u and omega0~ R_IB c_B of
 * Eq. 27, so the equation holds exactly whatever the joint rates do
 * between the samples (no difference error; the gyro rate is not needed).
 * Not the five-point derivative of velocity_at() against Eq. 27 at an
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
    row_pos_abs(est, &pts[i - RLS_K], P0, y0);
    row_pos_abs(est, &pts[i + RLS_K], P1, y1);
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
    return cam_corr(est, ga + RLS_K, ta1, gb + RLS_K, tb1) - cam_corr(est, ga + RLS_K, ta1, gb - RLS_K, tb0) -
           cam_corr(est, ga - RLS_K, ta0, gb + RLS_K, tb1) + cam_corr(est, ga - RLS_K, ta0, gb - RLS_K, tb0);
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
        double c = k < 0 ? rls_noise_corr(est, g, t0, t1, g, t0, t1)
                         : rls_noise_corr(est, g, t0, t1, est->rls_recent[k].g, est->rls_recent[k].t0,
                                          est->rls_recent[k].t1);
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

/* Squared first-order noise terms of one velocity-level block for
 * Appendix A: dA = dPhi^T Phi + Phi^T dPhi and dB = dPhi^T y + Phi^T dy for
 * a gyro error on each axis (Phi and y are affine in omega0, so
 * dPhi = Phi(w + e_j) - Phi(w) exactly), and dB = Phi^T e_j for a velocity
 * error on each axis (Eq. A11-A15 to first order). */
static void appendix_a_terms(const est_t *est, const est_pt_t *p, hil_vec3_t v_e, double sig_v, double gamma_tem,
                             hil_vec3_t b0_tem_B, est_normal_t *ne)
{
    double Phi[3 * NPV], y[3], Phi1[3 * NPV], y1[3];
    int paper = est->cfg.method == EST_METHOD_PAPER;
    if (paper)
        row_paper(est, p, p->omega0, v_e, gamma_tem, b0_tem_B, Phi, y);
    else
        row_rls(p, p->omega0, v_e, Phi, y);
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
            row_paper(est, p, w, v_e, gamma_tem, b0_tem_B, Phi1, y1);
        else
            row_rls(p, w, v_e, Phi1, y1);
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
    var_camera(ne, Phi, sig_v);
}

/* ---- the estimate's own uncertainty ---------------------------------------------- */

/* sigma of m0 = -1/gamma - M_m from sigma_gamma: m0 is far from linear in
 * gamma once sigma_gamma is not small against |gamma| (m0 grows without
 * bound as gamma -> 0-), so it is taken from the 3-sigma interval of gamma,
 * on its wider (upper) side: (m0(gamma + 3 sigma_gamma) - m0) / 3, and
 * INFINITY when that interval reaches gamma >= 0 (the data bound no mass
 * from above: uninformative, never confidently wrong). To first order it
 * is sigma_gamma / gamma^2. */
static double sigma_m0_of(double gamma, double sigma_gamma)
{
    double g_hi = gamma + 3.0 * sigma_gamma;
    if (!(g_hi < 0.0) || !(gamma < 0.0))
        return INFINITY;
    return (1.0 / gamma - 1.0 / g_hi) / 3.0;
}

/* The covariance Cxx (stride ld) of (gamma, c_B) carried to (m0, b0_B) at
 * (gamma, b0_B). */
static void sigmas_from_cov(const est_t *est, const double *Cxx, int ld, double gamma, hil_vec3_t b0_B,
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
    out->sigma_m0 = sigma_m0_of(gamma, out->sigma_gamma);
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = sqrt(fmax(C[1 + i][1 + i], 0.0));
}

static void sigmas_unknown(est_estimate_t *out)
{
    out->sigma_gamma = out->sigma_m0 = -1.0;
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = out->sigma_v_t_I[i] = -1.0;
}

/* Cramer-Rao bound of (gamma, c_B) from the position-level information F
 * (already divided by sigma^2), carried to (m0, b0_B) at (gamma, b0_B). */
static void fill_sigmas(const est_t *est, const est_normal_t *F, double gamma, hil_vec3_t b0_B, est_estimate_t *out)
{
    double Finv[NPP_MAX * NPP_MAX];
    int np = est->np;
    sigmas_unknown(out);
    if (F->rows < 3 || invert_equilibrated(np, F->A, Finv) != 0)
        return;
    sigmas_from_cov(est, Finv, np, gamma, b0_B, out);
    for (int i = 0; np > NPP && i < 3; i++)
        out->sigma_v_t_I[i] = sqrt(fmax(Finv[(NPP + i) * np + NPP + i], 0.0));
}

/* RLS's own covariance: X = A^-1 B with B's noise covariance
 * sigma_camera^2 rls_SB, so Cov X = sigma_camera^2 A^-1 rls_SB A^-1 (the
 * sandwich: its rows are not independent, see rls_noise_add). */
static int rls_cov(const est_t *est, double *C)
{
    double Ainv[NPV * NPV], T[NPV * NPV];
    if (est->run.rows < 3 || invert_equilibrated(NPV, est->run.A, Ainv) != 0)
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

static void fill_sigmas_rls(const est_t *est, double gamma, hil_vec3_t b0_B, est_estimate_t *out)
{
    double C[NPV * NPV];
    sigmas_unknown(out);
    if (rls_cov(est, C) == 0)
        sigmas_from_cov(est, C, NPV, gamma, b0_B, out);
}

/* chi-square with 3 degrees of freedom exceeded with probability 1e-6 */
#define EST_GATE_CHI2 30.66

/* The innovation gate of the history methods: 1 when a new 3-row block
 * (Phi, y; n parameters; noise white per axis with variance s2) disagrees
 * with the accepted solution X_acc by more than EST_GATE_CHI2 in the
 * Mahalanobis distance of r = y - Phi X_acc, whose covariance is
 * s2 I + Phi C_acc Phi^T (the measurement's noise and the solution's own
 * uncertainty). 0 before any accepted solve. */
static int row_outlier(const est_t *est, int n, const double *Phi, const double *y, double s2)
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
static void appendix_a_bound(const est_t *est, const est_normal_t *ne, const double *X, double gamma,
                             hil_vec3_t b0_B, est_estimate_t *out)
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
    if (invert_equilibrated(n, As, Asinv) != 0)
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

/* ---- configuration -------------------------------------------------------------- */

void est_config_default(est_config_t *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->method = EST_METHOD_INTEGRAL;
    cfg->window_s = 0.0;
    cfg->update_period_s = 0.0;
    cfg->gn_iterations = 1;
    cfg->forgetting = 1.0;
    cfg->cond_max = 1e8;
    cfg->min_samples = 20;
    cfg->sigma_camera_m = 1e-3;
    cfg->tau_camera_s = 0.0;
    cfg->sigma_gyro_rad_s = 3e-5;
    cfg->sigma_joint_rate_rad_s = 0.0;
    cfg->bound_k_sigma = 3.0;
    cfg->v_t_I = hil_v3_zero();
    cfg->dP_max = 5.0;
    cfg->omega0_max = 0.5;
    cfg->gap_max_s = 1.0;
}

int est_config_check(const est_config_t *cfg, const char **why)
{
    const char *w = NULL;
    if (!cfg)
        w = "no config";
    else if (cfg->method < 0 || cfg->method >= EST_NMETHODS)
        w = "method";
    else if (!(cfg->window_s >= 0.0) || !isfinite(cfg->window_s) ||
             (cfg->method == EST_METHOD_PAPER && !(cfg->window_s > 0.0)))
        w = "window_s (> 0 for the paper's method)";
    else if (!(cfg->update_period_s >= 0.0) || !isfinite(cfg->update_period_s))
        w = "update_period_s";
    else if (cfg->gn_iterations < 1 || cfg->gn_iterations > 50)
        w = "gn_iterations";
    else if (!(cfg->forgetting > 0.0 && cfg->forgetting <= 1.0))
        w = "forgetting";
    else if (!(cfg->cond_max > 1.0))
        w = "cond_max";
    else if (cfg->min_samples < 3)
        w = "min_samples";
    else if (!(cfg->sigma_camera_m > 0.0) || !isfinite(cfg->sigma_camera_m))
        w = "sigma_camera";
    else if (!(cfg->tau_camera_s >= 0.0) || !isfinite(cfg->tau_camera_s))
        w = "tau_camera";
    else if (!(cfg->sigma_gyro_rad_s >= 0.0) || !isfinite(cfg->sigma_gyro_rad_s))
        w = "sigma_gyro";
    else if (!(cfg->sigma_joint_rate_rad_s >= 0.0) || !isfinite(cfg->sigma_joint_rate_rad_s))
        w = "sigma_joint_rate";
    else if (!(cfg->bound_k_sigma > 0.0) || !isfinite(cfg->bound_k_sigma))
        w = "bound_k_sigma";
    else if (!hil_v3_isfinite(cfg->v_t_I))
        w = "v_t";
    else if (!(cfg->dP_max > 0.0) || !(cfg->omega0_max > 0.0) || !(cfg->gap_max_s > 0.0))
        w = "dP_max, omega0_max, gap_max_s";
    else if (cfg->estimate_v_t && cfg->method != EST_METHOD_INTEGRAL)
        w = "estimate_v_t (the integral method only)";
    if (why)
        *why = w;
    return w ? EST_EINVAL : 0;
}

int est_config_method_in_use(hil_config_t *cfg, est_method_t *method, GError **err)
{
    const char *m = NULL;
    if (hil_config_get_string(cfg, "estimator", "method", &m, err) != 0)
        return -1;
    int mi = est_method_from_name(m);
    if (mi < 0)
        return hil_config_error_value(cfg, "estimator", "method", "paper, rls or integral", err);
    *method = (est_method_t)mi;
    return 0;
}

int est_config_load(hil_config_t *cfg, est_method_t method, est_config_t *out, GError **err)
{
    est_config_t c;
    est_config_default(&c);
    if (method < 0 || method >= EST_NMETHODS) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: no estimator method %d",
                    hil_config_path(cfg), (int)method);
        return -1;
    }
    c.method = method;
    const char *E = "estimator", *G = est_method_name(method);
    est_method_t in_use;
    double v[3];
    long it = 1, ms = 0;
    if (est_config_method_in_use(cfg, &in_use, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_camera", 1e-12, 1.0, &c.sigma_camera_m, err) != 0 ||
        hil_config_get_double_in(cfg, E, "tau_camera", 0.0, 1e6, &c.tau_camera_s, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_gyro", 0.0, 1.0, &c.sigma_gyro_rad_s, err) != 0 ||
        hil_config_get_double_in(cfg, E, "sigma_joint_rate", 0.0, 1.0, &c.sigma_joint_rate_rad_s, err) != 0 ||
        hil_config_get_double_in(cfg, E, "bound_k_sigma", 1e-3, 100.0, &c.bound_k_sigma, err) != 0 ||
        hil_config_get_doubles(cfg, E, "v_t", v, 3, err) != 0 ||
        hil_config_get_double_in(cfg, E, "dP_max", 1e-6, 1e3, &c.dP_max, err) != 0 ||
        hil_config_get_double_in(cfg, E, "omega0_max", 1e-9, 1e3, &c.omega0_max, err) != 0 ||
        hil_config_get_double_in(cfg, E, "gap_max_s", 1e-6, 1e6, &c.gap_max_s, err) != 0 ||
        hil_config_get_double_in(cfg, G, "update_period_s", 0.0, 1e6, &c.update_period_s, err) != 0 ||
        hil_config_get_double_in(cfg, G, "cond_max", 1.0 + 1e-9, 1e300, &c.cond_max, err) != 0 ||
        hil_config_get_int_in(cfg, G, "min_samples", 3, 1000000, &ms, err) != 0)
        return -1;
    if (!isfinite(v[0]) || !isfinite(v[1]) || !isfinite(v[2]))
        return hil_config_error_value(cfg, E, "v_t", "3 finite numbers (m/s)", err);
    c.v_t_I = hil_v3_load(v);
    c.min_samples = (int)ms;
    switch (method) {
    case EST_METHOD_PAPER:
        if (hil_config_get_double_in(cfg, G, "window_s", 1e-3, 1e6, &c.window_s, err) != 0 ||
            hil_config_get_int_in(cfg, G, "gn_iterations", 1, 50, &it, err) != 0)
            return -1;
        break;
    case EST_METHOD_RLS:
        if (hil_config_get_double_in(cfg, G, "forgetting", 1e-6, 1.0, &c.forgetting, err) != 0)
            return -1;
        break;
    case EST_METHOD_INTEGRAL:
        if (hil_config_get_double_in(cfg, G, "window_s", 0.0, 1e6, &c.window_s, err) != 0 ||
            hil_config_get_bool(cfg, G, "estimate_v_t", &c.estimate_v_t, err) != 0)
            return -1;
        break;
    }
    c.gn_iterations = (int)it;
    *out = c;
    return 0;
}

/* ---- lifetime -------------------------------------------------------------------- */

static int keeps_window(const est_config_t *c)
{
    return c->method == EST_METHOD_PAPER || (c->method == EST_METHOD_INTEGRAL && c->window_s > 0.0);
}

void est_reset(est_t *est)
{
    est->gamma = est->gamma_nom;
    est->b0_B = est->b0_nom_B;
    est->npts = 0;
    est->have_t0 = 0;
    est->have_solve = 0;
    normal_init(&est->run, est->cfg.method == EST_METHOD_INTEGRAL ? est->np : NPV);
    normal_init(&est->run_pos, est->np);
    est->n_acc = 0;
    memset(est->rls_SB, 0, sizeof est->rls_SB);
    est->rls_nrecent = 0;
    est->rls_given_v = 0;
    est->have_prev = 0;
    est->have_acc = 0;
    est->have_suspect = 0;
    est->n_refused = 0;
    est->dv_t = hil_v3_zero();
    est->rot_max = 0.0;
    memset(est->skipped, 0, sizeof est->skipped);
    memset(&est->last, 0, sizeof est->last);
    est_estimate_t *e = &est->last;
    e->method = est->cfg.method;
    e->status = EST_STATUS_NOMINAL;
    e->gamma = est->gamma;
    e->m0 = -1.0 / est->gamma - est->M_m;
    e->b0_B = est->b0_B;
    e->sigma_gamma = e->sigma_m0 = e->crb_m0 = -1.0;
    for (int i = 0; i < 3; i++)
        e->sigma_b0_B[i] = e->crb_b0_B[i] = -1.0;
    e->cond_A = e->cond_A_raw = INFINITY;
    e->bound_rel = e->bound_m0 = e->bound_b0 = INFINITY;
    e->v_t_I = est->cfg.v_t_I;
    for (int i = 0; i < 3; i++)
        e->sigma_v_t_I[i] = -1.0;
}

est_t *est_create(const est_config_t *cfg, const hil_robot_t *robot, double m0_nom, hil_vec3_t b0_nom_B)
{
    if (est_config_check(cfg, NULL) != 0 || !robot || robot->n < 1 || robot->n > HIL_NJ || !(m0_nom > 0.0) ||
        !isfinite(m0_nom) || !hil_v3_isfinite(b0_nom_B))
        return NULL;
    est_t *est = calloc(1, sizeof *est);
    if (!est)
        return NULL;
    est->cfg = *cfg;
    est->np = cfg->estimate_v_t ? NPP_MAX : NPP;
    est->robot = *robot;
    est->M_m = hil_robot_arm_mass(robot);
    est->gamma_nom = -1.0 / (m0_nom + est->M_m); /* Eq. 7, Eq. 4 */
    est->b0_nom_B = b0_nom_B;
    est_reset(est);
    return est;
}

void est_destroy(est_t *est)
{
    if (!est)
        return;
    free(est->pts);
    free(est->prow);
    free(est);
}

unsigned long est_skip_count(const est_t *est, est_skip_t r)
{
    return (r >= 0 && r < EST_SKIP_COUNT) ? est->skipped[r] : 0;
}

void est_current(const est_t *est, est_estimate_t *out)
{
    *out = est->last;
}

hil_vec3_t est_b0_I(const est_estimate_t *e, hil_quat_t q_IB)
{
    return hil_quat_rotate(q_IB, e->b0_B);
}

const char *est_method_name(int method)
{
    switch (method) {
    case EST_METHOD_PAPER:
        return "paper";
    case EST_METHOD_RLS:
        return "rls";
    case EST_METHOD_INTEGRAL:
        return "integral";
    default:
        return "?";
    }
}

int est_method_from_name(const char *name)
{
    if (!name)
        return -1;
    for (int m = 0; m < EST_NMETHODS; m++)
        if (strcmp(name, est_method_name(m)) == 0)
            return m;
    return -1;
}

const char *est_status_name(int status)
{
    static const char *names[] = {"nominal", "updated", "ill_conditioned", "skipped", "held", "implausible"};
    return (status >= 0 && status < 6) ? names[status] : "?";
}

const char *est_skip_name(int reason)
{
    static const char *names[] = {"none", "invalid", "nonfinite", "quaternion", "time", "range", "outlier"};
    return (reason >= 0 && reason < EST_SKIP_COUNT) ? names[reason] : "?";
}

/* ---- one sample -------------------------------------------------------------------- */

static est_skip_t validate(const est_t *est, const est_sample_t *s)
{
    if (!s->valid)
        return EST_SKIP_INVALID;
    int n = est->robot.n;
    int fin = isfinite(s->t) && isfinite(s->q_IB.w) && isfinite(s->q_IB.x) && isfinite(s->q_IB.y) &&
              isfinite(s->q_IB.z) && hil_v3_isfinite(s->omega0_I) && hil_v3_isfinite(s->dP_I) &&
              (!s->has_v_e || hil_v3_isfinite(s->v_e_I));
    for (int i = 0; i < n; i++)
        fin = fin && isfinite(s->theta[i]) && isfinite(s->theta_dot[i]);
    if (!fin)
        return EST_SKIP_NONFINITE;
    if (fabs(hil_quat_norm(s->q_IB) - 1.0) > 1e-6)
        return EST_SKIP_QUAT;
    if (est->npts > 0 && !(s->t > est->pts[est->npts - 1].t))
        return EST_SKIP_TIME;
    if (hil_v3_norm(s->dP_I) > est->cfg.dP_max || hil_v3_norm(s->omega0_I) > est->cfg.omega0_max)
        return EST_SKIP_RANGE;
    for (int i = 0; i < n; i++)
        if (fabs(s->theta_dot[i]) > 2.0 * est->robot.theta_dot_max[i] && est->robot.theta_dot_max[i] > 0.0)
            return EST_SKIP_RANGE;
    return EST_SKIP_NONE;
}

static int make_pt(const est_t *est, const est_sample_t *s, est_pt_t *p)
{
    hil_kin_t kin;
    p->t = s->t;
    p->q_IB = hil_quat_normalize(s->q_IB);
    p->R_IB = hil_quat_to_mat3(p->q_IB);
    if (hil_kin_compute(&est->robot, p->R_IB, hil_v3_zero(), s->theta, &kin) != 0)
        return -1;
    p->omega0 = s->omega0_I;
    p->dP = s->dP_I;
    p->L_1e = kin.L_ie[1];
    p->L_hat_1e = kin.L_hat_ie[1];
    p->v_eo = hil_model_v_eo(&kin, s->theta_dot); /* Eq. 26 */
    p->v_ec = hil_model_v_ec(&kin, s->theta_dot); /* Eq. 26 */
    if (est->cfg.method == EST_METHOD_PAPER) {
        for (int j = 0; j < est->robot.n; j++) {
            double e[HIL_NJ] = {0};
            e[j] = 1.0;
            p->Jm[j] = hil_model_v_eo(&kin, e);
            p->Jhm[j] = hil_model_v_ec(&kin, e);
        }
    }
    p->has_v_e = s->has_v_e;
    p->v_e = s->v_e_I;
    return 0;
}

static int push_pt(est_t *est, const est_pt_t *p)
{
    if (est->npts == est->cap) {
        int cap = est->cap ? 2 * est->cap : 64;
        est_pt_t *np = realloc(est->pts, (size_t)cap * sizeof *np);
        if (!np)
            return EST_ENOMEM;
        est->pts = np;
        est->cap = cap;
    }
    est->pts[est->npts++] = *p;
    return 0;
}

static void drop_front(est_t *est, int k)
{
    if (k <= 0)
        return;
    memmove(est->pts, est->pts + k, (size_t)(est->npts - k) * sizeof *est->pts);
    est->npts -= k;
}

/* Add the newest information to the running sums of the history methods. */
/* One RLS row (centre sample g, camera samples at t0, t1, noise factor a)
 * into the forgotten sums and their noise covariance. */
static void rls_add_row(est_t *est, long g, double t0, double t1, double a, const double *Phi, const double *y,
                        double lam)
{
    normal_scale(&est->run, lam);
    for (int k = 0; k < NPV * NPV; k++)
        est->rls_SB[k] *= lam * lam;
    normal_add(&est->run, Phi, y);
    var_camera(&est->run, Phi, est->cfg.sigma_camera_m * a * sqrt(2.0)); /* Appendix A (white) */
    rls_noise_add(est, g, t0, t1, a, Phi, lam);
}

static void accumulate(est_t *est)
{
    int n = est->npts;
    const est_pt_t *p = &est->pts[n - 1];
    double Phi[3 * NPP_MAX], y[3], raw_Phi[3 * NPP_MAX], raw_y[3];
    double lam = est->cfg.method == EST_METHOD_RLS ? est->cfg.forgetting : 1.0;
    /* position-level information of the newest sample (Cramer-Rao), its
     * row pre-whitened for the camera's correlation */
    row_pos(est, p, raw_Phi, raw_y);
    memcpy(Phi, raw_Phi, sizeof Phi);
    memcpy(y, raw_y, sizeof y);
    whiten_pos(est, est->have_prev ? est->prev_Phi : NULL, est->prev_y, p->t - est->prev_t, Phi, y);
    memcpy(est->prev_Phi, raw_Phi, sizeof raw_Phi);
    memcpy(est->prev_y, raw_y, sizeof raw_y);
    est->prev_t = p->t;
    est->have_prev = 1;
    if (est->cfg.method == EST_METHOD_INTEGRAL) {
        normal_add(&est->run, Phi, y);
        var_camera(&est->run, Phi, est->cfg.sigma_camera_m);
    }
    normal_scale(&est->run_pos, lam);
    for (int i = 0; i < 3 * est->np; i++)
        Phi[i] /= est->cfg.sigma_camera_m;
    for (int i = 0; i < 3; i++)
        y[i] /= est->cfg.sigma_camera_m;
    normal_add(&est->run_pos, Phi, y);
    if (est->cfg.method == EST_METHOD_INTEGRAL)
        return;
    /* RLS: the row that became available: the newest sample itself when
     * its v_e is given (Eq. 27 as it stands), else the one RLS_K back
     * (rls_row) */
    if (p->has_v_e) {
        hil_vec3_t v_e;
        double sig_v;
        velocity_at(est, est->pts, n, n - 1, &v_e, &sig_v);
        normal_scale(&est->run, lam);
        row_rls(p, p->omega0, v_e, Phi, y);
        normal_add(&est->run, Phi, y);
        appendix_a_terms(est, p, v_e, sig_v, 0.0, hil_v3_zero(), &est->run);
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
    int out = row_outlier(est, NPV, Phi, y, s2);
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

static double rot_from(hil_quat_t q0, const est_pt_t *pts, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        m = fmax(m, hil_quat_angle_between(q0, pts[i].q_IB));
    return m;
}

/* A candidate is physically possible: m0 = -1/gamma - M_m > 0 (so
 * -1/M_m < gamma < 0) and b0_B in the carrier's envelope (config/robot
 * [base] size). No other limit: any carrier mass is allowed. */
static int plausible(const est_t *est, double gamma, hil_vec3_t b0_B)
{
    return isfinite(gamma) && gamma < 0.0 && gamma > -1.0 / est->M_m && hil_robot_b0_in_envelope(&est->robot, b0_B);
}

/* Accept or refuse a candidate (gamma, b0_B) from a solve. */
static int judge(const est_t *est, int rows, double cond, int solved, double gamma, hil_vec3_t b0_B)
{
    if (rows < est->cfg.min_samples || !solved || !(cond <= est->cfg.cond_max))
        return EST_STATUS_ILL_CONDITIONED;
    return plausible(est, gamma, b0_B) ? EST_STATUS_UPDATED : EST_STATUS_IMPLAUSIBLE;
}

static double rms(const est_normal_t *ne, const double *X)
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

/* One row of the paper's window with what its covariance needs. */
typedef struct paper_row {
    int i;                              /* index in est->pts */
    double Phi[3 * NPV], y[3];          /* Eq. 49 at the linearisation point */
    double dPhi[NXI][3 * NPV], dy[NXI][3]; /* derivatives by each measured quantity (row_paper_d) */
} paper_row_t;

/* Camera-noise covariance (per axis) of the five-point velocities of
 * samples i and l (velocity_at: v_e = -(dP_(i-2) - 8 dP_(i-1) + 8 dP_(i+1)
 * - dP_(i+2)) / 12h + v_t), from the camera's correlation (cam_corr). */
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
            s += c[a] * c[b] * cam_corr(est, pa->g, pa->t, pb->g, pb->t);
        }
    }
    double sc = est->cfg.sigma_camera_m;
    return s * sc * sc / (144.0 * hi * hl);
}

/* The paper's update (Eq. 50-58) over the window held in est->pts, with
 * two repairs (docs/ESTIMATOR.md, "The paper's method, repaired"):
 *  - errors in variables: its regressors hold the measured joint rates and
 *    gyro rate; the expected products of their noise are taken out of the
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
static int solve_paper(est_t *est, est_estimate_t *out, double *cov, int *have_cov)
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
    normal_init(&ne, NPV);
    for (int it = 0; it < est->cfg.gn_iterations; it++) {
        normal_init(&ne, NPV);
        memset(Ac, 0, sizeof Ac);
        memset(Bc, 0, sizeof Bc);
        nr = 0;
        for (int i = 0; i < n; i++) {
            hil_vec3_t v_e;
            double sig_v;
            if (!velocity_at(est, est->pts, n, i, &v_e, &sig_v))
                continue;
            if (ne.rows == 0)
                t_first = est->pts[i].t;
            paper_row_t *r = &rows[nr++];
            r->i = i;
            row_paper(est, &est->pts[i], est->pts[i].omega0, v_e, gamma_tem, b0_tem, r->Phi, r->y);
            normal_add(&ne, r->Phi, r->y); /* Eq. 55, 56 */
            appendix_a_terms(est, &est->pts[i], v_e, sig_v, gamma_tem, b0_tem, &ne);
            for (int xi = 0; xi < NXI; xi++) {
                double s2 = sigma_xi(est, xi) * sigma_xi(est, xi);
                row_paper_d(est, &est->pts[i], xi, v_e, gamma_tem, b0_tem, r->Phi, r->y, r->dPhi[xi], r->dy[xi]);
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
                 solve_equilibrated(NPV, Ac, Bc, X, &cond, &cond_raw) == 0; /* Eq. 57 */
        st = judge(est, ne.rows, cond, solved, gamma_tem + X[0], hil_v3_add(b0_tem, hil_v3(X[1], X[2], X[3])));
        if (st == EST_STATUS_IMPLAUSIBLE) {
            /* damped step: halve it until the candidate is physical */
            for (int h = 0; h < 30 && st == EST_STATUS_IMPLAUSIBLE; h++) {
                for (int k = 0; k < NPV; k++)
                    X[k] *= 0.5;
                st = judge(est, ne.rows, cond, solved, gamma_tem + X[0],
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
        out->residual = rms(&ne, X);
        appendix_a_bound(est, &ne, X, gamma_tem, b0_tem, out);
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
    if (invert_equilibrated(NPV, Ac, Ainv) != 0)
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

/* The position-level normal equations of the window held in est->pts,
 * pre-whitened (whiten_pos), each row divided by `scale`. */
static void window_pos_normal(const est_t *est, double scale, est_normal_t *ne)
{
    double prev_Phi[3 * NPP_MAX], prev_y[3];
    normal_init(ne, est->np);
    for (int i = 0; i < est->npts; i++) {
        double Phi[3 * NPP_MAX], y[3];
        row_pos(est, &est->pts[i], Phi, y);
        double raw_Phi[3 * NPP_MAX], raw_y[3];
        memcpy(raw_Phi, Phi, sizeof Phi);
        memcpy(raw_y, y, sizeof y);
        whiten_pos(est, i > 0 ? prev_Phi : NULL, prev_y, i > 0 ? est->pts[i].t - est->pts[i - 1].t : 0.0, Phi, y);
        memcpy(prev_Phi, raw_Phi, sizeof raw_Phi);
        memcpy(prev_y, raw_y, sizeof raw_y);
        for (int j = 0; j < 3 * est->np; j++)
            Phi[j] /= scale;
        for (int j = 0; j < 3; j++)
            y[j] /= scale;
        normal_add(ne, Phi, y);
        if (scale == 1.0)
            var_camera(ne, Phi, est->cfg.sigma_camera_m);
    }
}

/* Window least squares of the position-level form over est->pts. */
static int solve_integral_window(est_t *est, est_estimate_t *out)
{
    est_normal_t ne;
    window_pos_normal(est, 1.0, &ne);
    double X[NPP_MAX] = {0}, cond, cond_raw;
    int solved = solve_equilibrated(est->np, ne.A, ne.B, X, &cond, &cond_raw) == 0;
    out->n_samples = ne.rows;
    out->window_s = est->pts[est->npts - 1].t - est->pts[0].t;
    out->cond_A = cond;
    out->cond_A_raw = cond_raw;
    double gamma = X[0], s = 1.0 + gamma * est->M_m;
    hil_vec3_t b0 = hil_v3_scale(hil_v3(X[1], X[2], X[3]), 1.0 / s);
    int st = judge(est, ne.rows, cond, solved, gamma, b0);
    if (solved) {
        out->residual = rms(&ne, X);
        appendix_a_bound(est, &ne, X, gamma, b0, out);
    }
    if (st == EST_STATUS_UPDATED) {
        est->gamma = gamma;
        est->b0_B = b0;
        if (est->np > NPP)
            est->dv_t = hil_v3(X[NPP], X[NPP + 1], X[NPP + 2]);
    }
    return st;
}

/* Solve the running sums (RLS on (gamma, c_B); INTEGRAL on (gamma, c_B, d)). */
static int solve_history(est_t *est, est_estimate_t *out)
{
    const est_normal_t *ne = &est->run;
    int n = ne->n;
    double X[NPP_MAX] = {0}, cond, cond_raw;
    int solved = ne->rows >= 1 && solve_equilibrated(n, ne->A, ne->B, X, &cond, &cond_raw) == 0;
    if (ne->rows < 1)
        cond = cond_raw = INFINITY;
    out->n_samples = ne->rows;
    out->window_s = est->pts[est->npts - 1].t - est->run_t_first;
    out->cond_A = cond;
    out->cond_A_raw = cond_raw;
    double gamma = X[0], s = 1.0 + gamma * est->M_m;
    hil_vec3_t b0 = hil_v3_scale(hil_v3(X[1], X[2], X[3]), 1.0 / s); /* c = (1 + gamma M_m) b0 */
    int st = judge(est, ne->rows, cond, solved, gamma, b0);
    if (solved) {
        out->residual = rms(ne, X);
        appendix_a_bound(est, ne, X, gamma, b0, out);
    }
    if (st == EST_STATUS_UPDATED) {
        est->gamma = gamma;
        est->b0_B = b0;
        if (n > NPP)
            est->dv_t = hil_v3(X[NPP], X[NPP + 1], X[NPP + 2]);
        /* for the innovation gate: X and its covariance (INTEGRAL: whitened
         * rows, white noise sigma_camera^2, so sigma^2 A^-1) */
        double C[NPP_MAX * NPP_MAX];
        int ok = est->cfg.method == EST_METHOD_RLS ? (est->rls_given_v ? -1 : rls_cov(est, C))
                                                   : invert_equilibrated(n, ne->A, C);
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

/* The paper's covariance on (gamma, b0_B) carried to (m0, b0_B). */
static void sigmas_paper(const double *cov, double gamma, est_estimate_t *out)
{
    out->sigma_gamma = sqrt(fmax(cov[0], 0.0));
    out->sigma_m0 = sigma_m0_of(gamma, out->sigma_gamma);
    for (int i = 0; i < 3; i++)
        out->sigma_b0_B[i] = sqrt(fmax(cov[(1 + i) * NPV + 1 + i], 0.0));
}

int est_update(est_t *est, const est_sample_t *sample, est_estimate_t *out)
{
    if (!est || !sample || !out)
        return EST_EINVAL;
    est_estimate_t e = est->last;
    e.skip_reason = EST_SKIP_NONE;

    est_skip_t why = validate(est, sample);
    est_pt_t p;
    if (why == EST_SKIP_NONE && make_pt(est, sample, &p) != 0)
        why = EST_SKIP_NONFINITE;
    if (why != EST_SKIP_NONE) {
        est->skipped[why]++;
        e.status = EST_STATUS_SKIPPED;
        e.skip_reason = why;
        *out = e;
        return 0;
    }
    if (!est->have_t0) {
        est->t0 = p.t;
        est->have_t0 = 1;
        est->run_t_first = p.t;
        est->q_first = p.q_IB;
        memset(est->Phi_ref, 0, sizeof est->Phi_ref);
        memset(est->y_ref, 0, sizeof est->y_ref);
        row_pos_abs(est, &p, est->Phi_ref, est->y_ref);
    }
    if (est->cfg.method == EST_METHOD_INTEGRAL && !keeps_window(&est->cfg) && est->have_prev) {
        /* the innovation gate on the sample's whitened position-level row */
        double Phi[3 * NPP_MAX], y[3];
        row_pos(est, &p, Phi, y);
        whiten_pos(est, est->prev_Phi, est->prev_y, p.t - est->prev_t, Phi, y);
        int bad = row_outlier(est, est->np, Phi, y, est->cfg.sigma_camera_m * est->cfg.sigma_camera_m);
        if (est->have_suspect) {
            est->have_suspect = 0;
            if (bad) { /* two in a row: a lasting change, not a spike: the held one first */
                est_pt_t q = est->suspect;
                q.g = est->n_acc++;
                if (push_pt(est, &q) == 0)
                    accumulate(est);
            } else {
                est->skipped[EST_SKIP_OUTLIER]++;
            }
        } else if (bad) {
            est->have_suspect = 1;
            est->suspect = p;
            e.status = EST_STATUS_HELD;
            e.t = p.t;
            est->last.t = p.t;
            *out = e;
            return 0;
        }
    }
    p.g = est->n_acc;
    if (push_pt(est, &p) != 0) {
        e.status = EST_STATUS_SKIPPED;
        e.skip_reason = EST_SKIP_INVALID;
        *out = e;
        return EST_ENOMEM;
    }
    est->n_acc++;
    if (keeps_window(&est->cfg)) {
        int k = 0;
        while (k < est->npts - 1 && est->pts[k].t < p.t - est->cfg.window_s)
            k++;
        drop_front(est, k);
    } else {
        accumulate(est);
        est->rot_max = fmax(est->rot_max, hil_quat_angle_between(est->q_first, p.q_IB));
        if (est->npts > RLS_SPAN)
            drop_front(est, est->npts - RLS_SPAN);
    }

    e.t = p.t;
    if (est->have_solve && est->cfg.update_period_s > 0.0 &&
        p.t - est->t_last_solve < est->cfg.update_period_s - 1e-9) {
        e.status = EST_STATUS_HELD;
        est->last.t = e.t;
        *out = e;
        return 0;
    }
    est->have_solve = 1;
    est->t_last_solve = p.t;

    /* what a refusal restores (a solve commits its candidate) */
    const double gamma_prev = est->gamma, *X_prev = NULL;
    const hil_vec3_t b0_prev = est->b0_B, dv_prev = est->dv_t;
    double X_keep[NPP_MAX], C_keep[NPP_MAX * NPP_MAX];
    int acc_prev = est->have_acc;
    memcpy(X_keep, est->X_acc, sizeof X_keep);
    memcpy(C_keep, est->C_acc, sizeof C_keep);
    X_prev = X_keep;

    double cov[NPV * NPV];
    int have_cov = 0, st;
    if (est->cfg.method == EST_METHOD_PAPER)
        st = solve_paper(est, &e, cov, &have_cov);
    else if (keeps_window(&est->cfg))
        st = solve_integral_window(est, &e);
    else
        st = solve_history(est, &e);

    /* a candidate's own sigmas and the bound of its data (Cramer-Rao under
     * the noise model), both at the candidate */
    est_estimate_t own = e, bound = e;
    if (st == EST_STATUS_UPDATED) {
        if (keeps_window(&est->cfg)) {
            est_normal_t F;
            window_pos_normal(est, est->cfg.sigma_camera_m, &F);
            fill_sigmas(est, &F, est->gamma, est->b0_B, &bound);
        } else {
            fill_sigmas(est, &est->run_pos, est->gamma, est->b0_B, &bound);
        }
        if (est->cfg.method == EST_METHOD_PAPER) {
            if (have_cov)
                sigmas_paper(cov, est->gamma, &own);
            else
                sigmas_unknown(&own);
        } else if (est->cfg.method == EST_METHOD_RLS && !est->rls_given_v) {
            fill_sigmas_rls(est, est->gamma, est->b0_B, &own);
        } else {
            /* INTEGRAL: its generalised least squares covariance is the bound */
            own = bound;
            for (int i = 0; i < 3; i++)
                own.sigma_v_t_I[i] = est->np > NPP ? bound.sigma_v_t_I[i] : -1.0;
        }
        /* a candidate whose own interval does not bound the mass (sigma_m0
         * infinite, sigma_m0_of) or that has no covariance says nothing:
         * refused as uninformative, not adopted */
        if (!(own.sigma_m0 >= 0.0) || !isfinite(own.sigma_m0)) {
            st = EST_STATUS_ILL_CONDITIONED;
            est->gamma = gamma_prev;
            est->b0_B = b0_prev;
            est->dv_t = dv_prev;
            est->have_acc = acc_prev;
            memcpy(est->X_acc, X_prev, sizeof X_keep);
            memcpy(est->C_acc, C_keep, sizeof C_keep);
        }
    }

    e.status = st;
    if (st != EST_STATUS_UPDATED) {
        /* refused: the estimate and its sigmas stay those of the last
         * accepted solve (cond_A, residual, n_samples describe this one) */
        if (st == EST_STATUS_IMPLAUSIBLE || e.n_samples >= est->cfg.min_samples)
            est->n_refused++;
        e.n_refused = est->n_refused;
        est->last = e;
        *out = e;
        return 0;
    }
    e.carrier_rot_rad = keeps_window(&est->cfg) ? rot_from(est->pts[0].q_IB, est->pts, est->npts) : est->rot_max;
    e.crb_m0 = bound.sigma_m0;
    for (int i = 0; i < 3; i++)
        e.crb_b0_B[i] = bound.sigma_b0_B[i];
    e.sigma_gamma = own.sigma_gamma;
    e.sigma_m0 = own.sigma_m0;
    for (int i = 0; i < 3; i++) {
        e.sigma_b0_B[i] = own.sigma_b0_B[i];
        e.sigma_v_t_I[i] = own.sigma_v_t_I[i];
    }
    e.v_t_I = hil_v3_add(est->cfg.v_t_I, est->dv_t);
    e.ever_updated = 1;
    e.n_refused = est->n_refused;
    e.gamma = est->gamma;
    e.m0 = -1.0 / est->gamma - est->M_m; /* Eq. 59 */
    e.b0_B = est->b0_B;
    est->last = e;
    *out = e;
    return 0;
}

/* ---- forming a sample (Eq. 28-30) ------------------------------------------------- */

int est_frames_load(const char *path, est_frames_t *out, GError **err)
{
    hil_frames_t f;
    if (hil_frames_load(path, &f, err) != 0)
        return -1;
    out->T_EC = hil_frames_T_EC(&f);
    out->T_GM = hil_frames_T_GM(&f);
    return 0;
}

int est_relative_pose(const hil_robot_t *robot, const est_frames_t *frames, const double *theta, hil_quat_t q_IB,
                      hil_vec3_t p_CM, hil_quat_t q_CM, hil_vec3_t *dP_I, hil_vec3_t *dPhi_I)
{
    if (!robot || !frames || !theta || !dP_I || !hil_v3_isfinite(p_CM) || !isfinite(hil_quat_norm(q_CM)) ||
        !(hil_quat_norm(q_CM) > 0.5) || !isfinite(hil_quat_norm(q_IB)) || !(hil_quat_norm(q_IB) > 0.5))
        return EST_EINVAL;
    hil_kin_t kin;
    if (hil_kin_compute(robot, hil_quat_to_mat3(hil_quat_normalize(q_IB)), hil_v3_zero(), theta, &kin) != 0)
        return EST_EINVAL;
    hil_xform_t T_CM = hil_xform(hil_quat_to_mat3(hil_quat_normalize(q_CM)), p_CM);
    hil_xform_t T_EG = hil_xform_mul(hil_xform_mul(frames->T_EC, T_CM), hil_xform_inverse(frames->T_GM));
    *dP_I = hil_m3_mul_v(kin.R_IE, T_EG.p); /* Eq. 28 */
    if (dPhi_I)
        *dPhi_I = hil_m3_mul_v(kin.R_IE, hil_quat_log(hil_mat3_to_quat(T_EG.R))); /* Eq. 28, 29 */
    return 0;
}

int est_sample_from_measurements(const hil_robot_t *robot, const est_frames_t *frames, double t, const double *theta,
                                 const double *theta_dot, hil_quat_t q_IB, hil_vec3_t omega_B, hil_vec3_t p_CM,
                                 hil_quat_t q_CM, est_sample_t *out)
{
    if (!out)
        return EST_EINVAL;
    memset(out, 0, sizeof *out);
    out->valid = 0;
    if (!robot || !theta || !theta_dot || !isfinite(t) || !hil_v3_isfinite(omega_B))
        return EST_EINVAL;
    out->t = t;
    for (int i = 0; i < robot->n; i++) {
        out->theta[i] = theta[i];
        out->theta_dot[i] = theta_dot[i];
    }
    out->q_IB = q_IB;
    out->omega0_I = hil_quat_rotate(hil_quat_normalize(q_IB), omega_B);
    int rc = est_relative_pose(robot, frames, theta, q_IB, p_CM, q_CM, &out->dP_I, NULL);
    if (rc != 0)
        return rc;
    out->valid = 1;
    return 0;
}

/* ---- identification manoeuvre ------------------------------------------------------ */

int est_excite_load(hil_config_t *cfg, const char *group, est_excite_t *out, GError **err)
{
    est_excite_t x;
    memset(&x, 0, sizeof x);
    if (hil_config_get_bool(cfg, group, "enabled", &x.enabled, err) != 0 ||
        hil_config_get_double_in(cfg, group, "t_start", 0.0, 1e6, &x.t_start_s, err) != 0 ||
        hil_config_get_double_in(cfg, group, "duration", 0.0, 1e6, &x.duration_s, err) != 0 ||
        hil_config_get_doubles(cfg, group, "amp_frac", x.amp_frac, HIL_NJ, err) != 0 ||
        hil_config_get_doubles(cfg, group, "period", x.period_s, HIL_NJ, err) != 0 ||
        hil_config_get_double_in(cfg, group, "sharpness", 1.0, 100.0, &x.sharpness, err) != 0)
        return -1;
    for (int i = 0; i < HIL_NJ; i++) {
        if (!(x.amp_frac[i] >= -1.0 && x.amp_frac[i] <= 1.0))
            return hil_config_error_value(cfg, group, "amp_frac", "6 signed fractions of the rate limit in [-1, 1]",
                                          err);
        if (!(x.period_s[i] > 0.0) || !isfinite(x.period_s[i]))
            return hil_config_error_value(cfg, group, "period", "6 periods > 0 s", err);
    }
    *out = x;
    return 0;
}

int est_excite_rates(const est_excite_t *ex, const hil_robot_t *robot, double t, double *theta_dot)
{
    int n = robot ? robot->n : 0;
    for (int i = 0; i < n; i++)
        theta_dot[i] = 0.0;
    if (!ex || !robot || !ex->enabled || !(t >= ex->t_start_s) || !(t <= ex->t_start_s + ex->duration_s))
        return 0;
    double tau = t - ex->t_start_s, sharp = ex->sharpness >= 1.0 ? ex->sharpness : 1.0;
    for (int i = 0; i < n; i++) {
        double w = sharp * sin(2.0 * M_PI * tau / ex->period_s[i]);
        w = w > 1.0 ? 1.0 : (w < -1.0 ? -1.0 : w);
        theta_dot[i] = ex->amp_frac[i] * robot->theta_dot_max[i] * w;
    }
    return 1;
}
