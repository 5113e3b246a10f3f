/* The space-robot model of Li, Wang, Liu 2016, Eq. 1-37, 43, 46. See hil_model.h. */
#include "common/hil_model.h"

#include <math.h>
#include <string.h>

#include "common/hil_linalg.h"

static int all_finite(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

static int m3_isfinite(hil_mat3_t A) { return all_finite(&A.m[0][0], 9); }

/* Store column c of a 3 x n row-major matrix. */
static void set_col3(double *J, int n, int c, hil_vec3_t v)
{
    J[0 * n + c] = v.x;
    J[1 * n + c] = v.y;
    J[2 * n + c] = v.z;
}

/* J theta_dot for a 3 x n matrix whose columns are axis[i] x arm[i]. */
static hil_vec3_t sum_cross(const hil_kin_t *kin, const hil_vec3_t *arm, const double *theta_dot)
{
    hil_vec3_t v = hil_v3_zero();
    for (int i = 1; i <= kin->n; i++)
        v = hil_v3_axpy(v, theta_dot[i - 1], hil_v3_cross(kin->k[i], arm[i]));
    return v;
}

int hil_kin_compute(const hil_robot_t *robot, hil_mat3_t R_IB, hil_vec3_t r0_I, const double *theta, hil_kin_t *kin)
{
    if (!robot || !theta || !kin || robot->n < 1 || robot->n > HIL_NJ)
        return HIL_MODEL_EINVAL;
    int n = robot->n;
    if (!m3_isfinite(R_IB) || !hil_v3_isfinite(r0_I) || !all_finite(theta, n) || !all_finite(robot->m, n + 1))
        return HIL_MODEL_EINVAL;

    memset(kin, 0, sizeof(*kin));
    kin->n = n;

    /* Eq. 4, 23, 7; m_out[i] = sum_{k=i}^{n} m_k is the factor of Eq. 5 and 7. */
    kin->m_out[n + 1] = 0.0;
    for (int i = n; i >= 0; i--)
        kin->m_out[i] = kin->m_out[i + 1] + robot->m[i];
    kin->M = kin->m_out[0];
    kin->M_m = kin->m_out[1];
    kin->gamma = -1.0 / kin->M;

    /* Link attitudes: R_I_i = R_I_(i-1) Rot(k_i, theta_i); a_i, b_i, k_i
     * are constant in link i and are rotated into I here. */
    kin->R[0] = R_IB;
    kin->b[0] = hil_m3_mul_v(R_IB, robot->b[0]);
    for (int i = 1; i <= n; i++) {
        hil_mat3_t Rot = hil_quat_to_mat3(hil_quat_from_axis_angle(robot->k[i], theta[i - 1]));
        kin->R[i] = hil_m3_mul(kin->R[i - 1], Rot);
        kin->a[i] = hil_m3_mul_v(kin->R[i], robot->a[i]);
        kin->b[i] = hil_m3_mul_v(kin->R[i], robot->b[i]);
        kin->k[i] = hil_v3_normalize(hil_m3_mul_v(kin->R[i], robot->k[i]));
    }
    kin->R_IE = hil_m3_mul(kin->R[n], hil_quat_to_mat3(hil_quat_normalize(robot->q_6E)));

    /* Eq. 7: a_hat_i = (sum_{k=i}^n m_k) a_i, b_hat_i = (sum_{k=i+1}^n m_k) b_i. */
    for (int i = 0; i <= n; i++) {
        kin->a_hat[i] = hil_v3_scale(kin->a[i], kin->m_out[i]);
        kin->b_hat[i] = hil_v3_scale(kin->b[i], kin->m_out[i + 1]);
    }

    /* Eq. 3 as the chain walk r_i = p_i + a_i, p_(i+1) = r_i + b_i. */
    kin->r[0] = r0_I;
    kin->p[0] = r0_I;
    hil_vec3_t joint = hil_v3_add(r0_I, kin->b[0]);
    for (int i = 1; i <= n; i++) {
        kin->p[i] = joint;
        kin->r[i] = hil_v3_add(joint, kin->a[i]);
        joint = hil_v3_add(kin->r[i], kin->b[i]);
    }
    kin->p[n + 1] = joint;
    kin->P_e = joint; /* Eq. 1 */

    /* Eq. 16 (read for n >= i >= 1) and Eq. 21, summed from the tip; b_hat_n = 0
     * makes the i = n and 0 < i < n cases of Eq. 21 one formula. */
    hil_vec3_t L = hil_v3_zero(), L_hat = hil_v3_zero();
    for (int i = n; i >= 1; i--) {
        L = hil_v3_add(L, hil_v3_add(kin->a[i], kin->b[i]));
        L_hat = hil_v3_add(L_hat, hil_v3_add(kin->a_hat[i], kin->b_hat[i]));
        kin->L_ie[i] = L;
        kin->L_hat_ie[i] = L_hat;
    }
    kin->L_ie[0] = hil_v3_add(kin->b[0], kin->L_ie[1]);             /* L_0e, Eq. 9 */
    kin->L_hat_ie[0] = hil_v3_add(kin->b_hat[0], kin->L_hat_ie[1]); /* Eq. 21, i = 0 */

    if (!all_finite(&kin->P_e.x, 3) || !all_finite(&kin->L_hat_ie[0].x, 3))
        return HIL_MODEL_EINVAL; /* non-finite link data in the robot */
    return 0;
}

int hil_kin_compute_from_rg(const hil_robot_t *robot, hil_mat3_t R_IB, hil_vec3_t r_g_I, const double *theta,
                            hil_kin_t *kin)
{
    if (!hil_v3_isfinite(r_g_I))
        return HIL_MODEL_EINVAL;
    int rc = hil_kin_compute(robot, R_IB, hil_v3_zero(), theta, kin);
    if (rc != 0)
        return rc;
    return hil_kin_compute(robot, R_IB, hil_kin_r0_from_rg_eq8(kin, r_g_I), theta, kin);
}

hil_vec3_t hil_kin_centroid(const hil_kin_t *kin)
{
    /* Eq. 2 */
    hil_vec3_t s = hil_v3_zero();
    double m_i;
    for (int i = 0; i <= kin->n; i++) {
        m_i = kin->m_out[i] - kin->m_out[i + 1];
        s = hil_v3_axpy(s, m_i, kin->r[i]);
    }
    return hil_v3_scale(s, 1.0 / kin->M);
}

hil_vec3_t hil_kin_r0_from_rg_eq5(const hil_kin_t *kin, hil_vec3_t r_g_I)
{
    int n = kin->n;
    hil_vec3_t sa = hil_v3_zero(), sb = hil_v3_zero();
    for (int i = 1; i <= n; i++) {
        double w = 0.0;
        for (int k = i; k <= n; k++)
            w += kin->m_out[k] - kin->m_out[k + 1];
        sa = hil_v3_axpy(sa, w, kin->a[i]);
    }
    for (int i = 0; i <= n - 1; i++) {
        double w = 0.0;
        for (int k = i + 1; k <= n; k++)
            w += kin->m_out[k] - kin->m_out[k + 1];
        sb = hil_v3_axpy(sb, w, kin->b[i]);
    }
    /* Eq. 5 */
    return hil_v3_sub(hil_v3_sub(r_g_I, hil_v3_scale(sa, 1.0 / kin->M)), hil_v3_scale(sb, 1.0 / kin->M));
}

hil_vec3_t hil_kin_r0_from_rg_eq8(const hil_kin_t *kin, hil_vec3_t r_g_I)
{
    /* Eq. 8: the tip of the carrier manipulator (Eq. 6) mounted at r_g;
     * gamma sum a_hat + gamma sum b_hat = gamma L_hat_0e by Eq. 21. */
    return hil_v3_axpy(r_g_I, kin->gamma, kin->L_hat_ie[0]);
}

/* ---- Jacobians ------------------------------------------------------------ */

void hil_model_J_m(const hil_kin_t *kin, double *J_m)
{
    for (int i = 1; i <= kin->n; i++) /* Eq. 17 */
        set_col3(J_m, kin->n, i - 1, hil_v3_cross(kin->k[i], kin->L_ie[i]));
}

hil_mat3_t hil_model_J_r(const hil_kin_t *kin) { return hil_m3_scale(hil_m3_skew(kin->L_ie[1]), -1.0); /* Eq. 17 */ }

void hil_model_J_hat_m(const hil_kin_t *kin, double *J_hat_m)
{
    for (int i = 1; i <= kin->n; i++) /* Eq. 24 */
        set_col3(J_hat_m, kin->n, i - 1, hil_v3_cross(kin->k[i], kin->L_hat_ie[i]));
}

hil_mat3_t hil_model_J_hat_r(const hil_kin_t *kin)
{
    return hil_m3_scale(hil_m3_skew(kin->L_hat_ie[1]), -1.0); /* Eq. 24 */
}

void hil_model_J_omega(const hil_kin_t *kin, double *J_omega)
{
    for (int i = 1; i <= kin->n; i++) /* Eq. 35, last column k_n */
        set_col3(J_omega, kin->n, i - 1, kin->k[i]);
}

/* ---- velocities ----------------------------------------------------------- */

hil_vec3_t hil_model_v_eo(const hil_kin_t *kin, const double *theta_dot)
{
    return sum_cross(kin, kin->L_ie, theta_dot); /* Eq. 26 */
}

hil_vec3_t hil_model_v_ec(const hil_kin_t *kin, const double *theta_dot)
{
    return sum_cross(kin, kin->L_hat_ie, theta_dot); /* Eq. 26 */
}

hil_vec3_t hil_model_v_e_eq25(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                              hil_vec3_t omega0_I)
{
    int n = kin->n;
    double J_m[3 * HIL_NJ], J_hat_m[3 * HIL_NJ];
    hil_model_J_m(kin, J_m);
    hil_model_J_hat_m(kin, J_hat_m);
    /* Eq. 25 */
    hil_mat3_t J_base = hil_m3_sub(hil_m3_add(hil_model_J_r(kin), hil_m3_scale(hil_model_J_hat_r(kin), gamma)),
                                   hil_m3_scale(hil_m3_skew(b0_I), 1.0 + gamma * kin->M_m));
    double v[3];
    for (int r = 0; r < 3; r++) {
        v[r] = 0.0;
        for (int c = 0; c < n; c++)
            v[r] += (J_m[r * n + c] + gamma * J_hat_m[r * n + c]) * theta_dot[c];
    }
    return hil_v3_add(hil_m3_mul_v(J_base, omega0_I), hil_v3_load(v));
}

hil_vec3_t hil_model_v_e_eq27(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                              hil_vec3_t omega0_I)
{
    hil_vec3_t v_eo = hil_model_v_eo(kin, theta_dot);
    hil_vec3_t v_ec = hil_model_v_ec(kin, theta_dot);
    hil_vec3_t w_x_b0 = hil_v3_cross(omega0_I, b0_I);
    /* Eq. 27 */
    hil_vec3_t v = v_eo;
    v = hil_v3_add(v, hil_v3_cross(omega0_I, kin->L_ie[1]));
    v = hil_v3_axpy(v, gamma, hil_v3_add(v_ec, hil_v3_cross(omega0_I, kin->L_hat_ie[1])));
    v = hil_v3_add(v, w_x_b0);
    v = hil_v3_axpy(v, gamma * kin->M_m, w_x_b0);
    return v;
}

hil_vec3_t hil_model_omega_e(const hil_kin_t *kin, const double *theta_dot, hil_vec3_t omega0_I)
{
    hil_vec3_t w = omega0_I; /* Eq. 34 */
    for (int i = 1; i <= kin->n; i++)
        w = hil_v3_axpy(w, theta_dot[i - 1], kin->k[i]);
    return w;
}

hil_vec3_t hil_model_v_hat(const hil_kin_t *kin, hil_vec3_t b0_I, const double *theta_dot, hil_vec3_t omega0_I)
{
    /* Eq. 43 */
    hil_vec3_t v = hil_v3_add(hil_model_v_ec(kin, theta_dot), hil_v3_cross(omega0_I, kin->L_hat_ie[1]));
    return hil_v3_axpy(v, kin->M_m, hil_v3_cross(omega0_I, b0_I));
}

hil_vec3_t hil_model_omega_hat(const hil_kin_t *kin, double gamma, hil_vec3_t omega0_I)
{
    return hil_v3_scale(omega0_I, 1.0 + kin->M_m * gamma); /* Eq. 46 */
}

/* ---- Eq. 36 and Eq. 37 ---------------------------------------------------- */

void hil_model_eq36(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, double *J_theta, double *J_base)
{
    int n = kin->n;
    if (J_theta) {
        double J_m[3 * HIL_NJ], J_hat_m[3 * HIL_NJ], J_omega[3 * HIL_NJ];
        hil_model_J_m(kin, J_m);
        hil_model_J_hat_m(kin, J_hat_m);
        hil_model_J_omega(kin, J_omega);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < n; c++) {
                J_theta[r * n + c] = J_m[r * n + c] + gamma * J_hat_m[r * n + c];
                J_theta[(r + 3) * n + c] = J_omega[r * n + c];
            }
    }
    if (J_base) {
        hil_mat3_t top = hil_m3_sub(hil_m3_add(hil_model_J_r(kin), hil_m3_scale(hil_model_J_hat_r(kin), gamma)),
                                    hil_m3_scale(hil_m3_skew(b0_I), 1.0 + gamma * kin->M_m));
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                J_base[r * 3 + c] = top.m[r][c];
                J_base[(r + 3) * 3 + c] = r == c ? 1.0 : 0.0;
            }
    }
}

void hil_model_forward(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, const double *theta_dot,
                       hil_vec3_t omega0_I, hil_vec3_t *v_e_I, hil_vec3_t *omega_e_I)
{
    int n = kin->n;
    double J_theta[6 * HIL_NJ], J_base[18], w0[3], out[6];
    hil_model_eq36(kin, gamma, b0_I, J_theta, J_base);
    hil_v3_store(omega0_I, w0);
    for (int r = 0; r < 6; r++) {
        out[r] = 0.0;
        for (int c = 0; c < 3; c++)
            out[r] += J_base[r * 3 + c] * w0[c];
        for (int c = 0; c < n; c++)
            out[r] += J_theta[r * n + c] * theta_dot[c];
    }
    if (v_e_I)
        *v_e_I = hil_v3_load(out);
    if (omega_e_I)
        *omega_e_I = hil_v3_load(out + 3);
}

void hil_model_ik_opts_default(hil_model_ik_opts_t *opts)
{
    opts->sigma_threshold = 0.02;
    opts->lambda_max = 0.05;
    opts->theta_dot_max = NULL;
}

int hil_model_ik(const hil_kin_t *kin, double gamma, hil_vec3_t b0_I, hil_vec3_t v_d_I, hil_vec3_t omega_d_I,
                 hil_vec3_t omega0_bar_I, const hil_model_ik_opts_t *opts, double *theta_dot_d,
                 hil_model_ik_info_t *info)
{
    if (!kin || !theta_dot_d || kin->n < 1 || kin->n > HIL_NJ)
        return HIL_MODEL_EINVAL;
    int n = kin->n;
    for (int i = 0; i < n; i++)
        theta_dot_d[i] = 0.0;
    hil_model_ik_opts_t dflt;
    if (!opts) {
        hil_model_ik_opts_default(&dflt);
        opts = &dflt;
    }
    hil_model_ik_info_t inf = {0.0, 0.0, 0.0, 0.0, 1.0, 0u};
    if (info)
        *info = inf;
    if (!isfinite(gamma) || !hil_v3_isfinite(b0_I) || !hil_v3_isfinite(v_d_I) || !hil_v3_isfinite(omega_d_I) ||
        !hil_v3_isfinite(omega0_bar_I) || !isfinite(opts->sigma_threshold) || !isfinite(opts->lambda_max) ||
        opts->sigma_threshold < 0.0 || opts->lambda_max < 0.0)
        return HIL_MODEL_EINVAL;
    if (opts->theta_dot_max)
        for (int i = 0; i < n; i++)
            if (!(opts->theta_dot_max[i] > 0.0)) /* also rejects NaN */
                return HIL_MODEL_EINVAL;

    double J_theta[6 * HIL_NJ], J_base[18];
    hil_model_eq36(kin, gamma, b0_I, J_theta, J_base);
    if (!all_finite(J_theta, 6 * n) || !all_finite(J_base, 18))
        return HIL_MODEL_EINVAL;

    /* Eq. 37: the right-hand side [v_d; omega_d] - J_base omega0_bar. */
    double rhs[6], w0[3], cmd[6];
    hil_v3_store(omega0_bar_I, w0);
    hil_v3_store(v_d_I, cmd);
    hil_v3_store(omega_d_I, cmd + 3);
    for (int r = 0; r < 6; r++) {
        rhs[r] = cmd[r];
        for (int c = 0; c < 3; c++)
            rhs[r] -= J_base[r * 3 + c] * w0[c];
    }

    double s[6];
    int ns = n < 6 ? n : 6;
    if (hil_la_singular_values(6, n, J_theta, s) != 0)
        return HIL_MODEL_ELINALG;
    inf.sigma_max = s[0];
    inf.sigma_min = s[ns - 1];
    inf.manipulability = 1.0;
    for (int i = 0; i < ns; i++)
        inf.manipulability *= s[i];
    if (n < 6)
        inf.manipulability = 0.0;

    /* Damping grows smoothly from 0 at sigma_threshold to lambda_max at 0. */
    double s0 = opts->sigma_threshold;
    if (s0 > 0.0 && inf.sigma_min < s0) {
        double q = inf.sigma_min / s0;
        inf.lambda = opts->lambda_max * sqrt(1.0 - q * q);
        if (inf.lambda > 0.0)
            inf.flags |= HIL_MODEL_IK_DAMPED;
    }
    int rc = hil_la_dls(6, n, J_theta, rhs, inf.lambda, theta_dot_d);
    if (rc != 0 || !all_finite(theta_dot_d, n)) {
        for (int i = 0; i < n; i++)
            theta_dot_d[i] = 0.0;
        return HIL_MODEL_ELINALG;
    }

    if (opts->theta_dot_max) {
        double worst = 1.0;
        for (int i = 0; i < n; i++) {
            double ratio = fabs(theta_dot_d[i]) / opts->theta_dot_max[i];
            if (ratio > worst)
                worst = ratio;
        }
        if (worst > 1.0) {
            inf.scale = 1.0 / worst;
            for (int i = 0; i < n; i++) {
                theta_dot_d[i] *= inf.scale;
                /* the division can leave the largest a last bit above its limit */
                if (fabs(theta_dot_d[i]) > opts->theta_dot_max[i])
                    theta_dot_d[i] = copysign(opts->theta_dot_max[i], theta_dot_d[i]);
            }
            inf.flags |= HIL_MODEL_IK_RATE_LIMITED;
        }
    }
    if (info)
        *info = inf;
    return 0;
}
