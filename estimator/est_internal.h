/* What the estimator's files share (estimator.h is the public API): the
 * state struct est, the sample and normal-equation types, the parameter
 * counts, and the functions one file defines and another calls. Private to
 * estimator/: nothing outside it includes this header.
 *
 * The files:
 *   est_core.c     configuration, lifetime, names, validation, sample handling, est_update
 *   estimator.c    the least squares the methods share: normal equations, equilibrated solves,
 *                  position-level rows and pre-whitening, sigmas, Cramer-Rao bound, Appendix A,
 *                  the innovation gate, the history solve (RLS and INTEGRAL)
 *   est_paper.c    the paper's method (Eq. 38-58)
 *   est_rls.c      exact RLS on the linear form of Eq. 27
 *   est_integral.c the position-level method's window solve
 *   est_inputs.c   forming a sample from the measurements (Eq. 28-30), the identification manoeuvre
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
 */
#pragma once

#include "estimator/estimator.h"

#define NPV 4      /* velocity-level parameters (gamma, c_B or dgamma, db0_B) */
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
    double theta[HIL_NJ]; /* PAPER: the measured joint angles (its rates over the five-point stencil) */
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
    int np;          /* position-level parameters: NPP, or NPP_MAX with estimate_v_t */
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
     * Gauss-Markov pre-whitening, est_whiten_pos) */
    double prev_Phi[3 * NPP_MAX], prev_y[3], prev_t;
    int have_prev;
    int n_refused;
    struct paper_row *prow; /* PAPER: scratch rows of a solve */
    int prow_cap;
    /* RLS, INTEGRAL (history): the accepted solution in the method's own
     * parameters and its covariance, for the innovation gate (est_row_outlier) */
    double X_acc[NPP_MAX], C_acc[NPP_MAX * NPP_MAX];
    int have_acc;
    /* a measurement the gate failed, held back one step: dropped (an
     * outlier) when the next one passes, taken in before it when the next
     * one fails too (a lasting change, not a spike) */
    int have_suspect;
    est_pt_t suspect; /* INTEGRAL: the sample */
    struct {
        long g;
        double Phi[3 * NPV], y[3], a, t0, t1;
    } rls_suspect;      /* RLS: the row */
    int rls_given_v;    /* a row with a given v_e (has_v_e) is in the sums: its noise is unknown */
    double run_t_first; /* time of the oldest sample in the sums */
    hil_quat_t q_first; /* attitude of the oldest sample in the data */
    double rot_max;     /* largest rotation from q_first over the history */

    unsigned long skipped[EST_SKIP_COUNT];
};

/* ---- estimator.c: the least squares the methods share ------------------------- */

static inline void est_put_col(double *Phi, int n, int c, hil_vec3_t v)
{
    Phi[0 * n + c] = v.x;
    Phi[1 * n + c] = v.y;
    Phi[2 * n + c] = v.z;
}

static inline void est_put_mat(double *Phi, int n, int c, hil_mat3_t M)
{
    for (int r = 0; r < 3; r++)
        for (int j = 0; j < 3; j++)
            Phi[r * n + c + j] = M.m[r][j];
}

void est_normal_init(est_normal_t *ne, int n);
void est_normal_scale(est_normal_t *ne, double lambda);
void est_normal_add(est_normal_t *ne, const double *Phi, const double *y);
int est_solve_equilibrated(int n, const double *A, const double *B, double *X, double *cond_eq, double *cond_raw);
int est_invert_equilibrated(int n, const double *A, double *Ainv);
void est_var_camera(est_normal_t *ne, const double *Phi, double sig);
void est_row_pos_abs(const est_t *est, const est_pt_t *p, double *Phi, double *y);
void est_row_pos(const est_t *est, const est_pt_t *p, double *Phi, double *y);
double est_cam_corr(const est_t *est, long ga, double ta, long gb, double tb);
void est_whiten_pos(const est_t *est, const double *Phi_prev, const double *y_prev, double dt, double *Phi, double *y);
void est_whiten_att(const est_t *est, const est_pt_t *p, double *Phi, double *y);
void est_appendix_a_terms(const est_t *est, const est_pt_t *p, hil_vec3_t v_e, double sig_v, double gamma_tem,
                          hil_vec3_t b0_tem_B, est_normal_t *ne);
double est_sigma_m0_of(double gamma, double sigma_gamma);
void est_sigmas_from_cov(const est_t *est, const double *Cxx, int ld, double gamma, hil_vec3_t b0_B,
                         est_estimate_t *out);
void est_sigmas_unknown(est_estimate_t *out);
void est_fill_sigmas(const est_t *est, const est_normal_t *F, double gamma, hil_vec3_t b0_B, est_estimate_t *out);
int est_row_outlier(const est_t *est, int n, const double *Phi, const double *y, double s2);
void est_appendix_a_bound(const est_t *est, const est_normal_t *ne, const double *X, double gamma, hil_vec3_t b0_B,
                          est_estimate_t *out);
int est_judge(const est_t *est, int rows, double cond, int solved, double gamma, hil_vec3_t b0_B);
double est_rms(const est_normal_t *ne, const double *X);
void est_window_pos_normal(const est_t *est, double scale, est_normal_t *ne);
int est_solve_history(est_t *est, est_estimate_t *out);

/* ---- est_paper.c ------------------------------------------------------------- */

void est_row_paper(const est_t *est, const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double gamma_tem,
                   hil_vec3_t b0_tem_B, double *Phi, double *y);
int est_velocity_at(const est_t *est, const est_pt_t *pts, int n, int i, hil_vec3_t *v_e, double *sig_v);
int est_solve_paper(est_t *est, est_estimate_t *out, double *cov, int *have_cov);
void est_sigmas_paper(const double *cov, double gamma, est_estimate_t *out);

/* ---- est_rls.c --------------------------------------------------------------- */

void est_row_rls(const est_pt_t *p, hil_vec3_t w, hil_vec3_t v_e, double *Phi, double *y);
void est_rls_accumulate(est_t *est, double lam);
int est_rls_cov(const est_t *est, double *C);
void est_fill_sigmas_rls(const est_t *est, double gamma, hil_vec3_t b0_B, est_estimate_t *out);

/* ---- est_integral.c ---------------------------------------------------------- */

int est_solve_integral_window(est_t *est, est_estimate_t *out);
