/* Generalized Jacobian from momentum conservation (Umetani & Yoshida 1989).
 * See hil_genjac.h. Independent of hil_model.c by design: the chain walk,
 * the rotations and the sums are all written again here. */
#include "common/hil_genjac.h"

#include <math.h>
#include <string.h>

#include "common/hil_linalg.h"

/* Positions, attitudes and axes of every link, in I. */
typedef struct chain {
    int n;
    hil_mat3_t R[HIL_NJ + 1]; /* R_I_i */
    hil_vec3_t r[HIL_NJ + 1]; /* link centroids; r[0] = r0 */
    hil_vec3_t p[HIL_NJ + 2]; /* joint i position; p[n+1] = end-effector */
    hil_vec3_t k[HIL_NJ + 1]; /* joint axes */
    hil_mat3_t R_IE;
} chain_t;

/* Velocities of every link, in I. */
typedef struct twists {
    hil_vec3_t v[HIL_NJ + 1]; /* centroid velocity */
    hil_vec3_t w[HIL_NJ + 1]; /* angular velocity */
    hil_vec3_t v_e, w_e;      /* end-effector */
} twists_t;

static int finite_n(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

/* Rodrigues: rotation by angle t about the unit axis u. */
static hil_mat3_t rodrigues(hil_vec3_t u, double t)
{
    u = hil_v3_normalize(u);
    hil_mat3_t K = hil_m3_skew(u);
    return hil_m3_add(hil_m3_add(hil_m3_identity(), hil_m3_scale(K, sin(t))),
                      hil_m3_scale(hil_m3_mul(K, K), 1.0 - cos(t)));
}

static int check_state(const hil_robot_t *robot, const hil_gj_state_t *s)
{
    if (!robot || !s || robot->n < 1 || robot->n > HIL_NJ)
        return HIL_GJ_EINVAL;
    int n = robot->n;
    if (!finite_n(&s->q_IB.w, 4) || !(hil_quat_norm(s->q_IB) > 0.0) || !hil_v3_isfinite(s->r0_I) ||
        !hil_v3_isfinite(s->v0_I) || !hil_v3_isfinite(s->omega0_I) || !finite_n(s->theta, n) ||
        !finite_n(s->theta_dot, n) || !finite_n(robot->m, n + 1))
        return HIL_GJ_EINVAL;
    return 0;
}

static void chain_walk(const hil_robot_t *robot, const hil_gj_state_t *s, chain_t *c)
{
    int n = robot->n;
    c->n = n;
    c->R[0] = hil_quat_to_mat3(hil_quat_normalize(s->q_IB));
    c->r[0] = s->r0_I;
    c->k[0] = hil_v3_zero();
    hil_vec3_t joint = hil_v3_add(s->r0_I, hil_m3_mul_v(c->R[0], robot->b[0]));
    for (int i = 1; i <= n; i++) {
        c->R[i] = hil_m3_mul(c->R[i - 1], rodrigues(robot->k[i], s->theta[i - 1]));
        c->k[i] = hil_v3_normalize(hil_m3_mul_v(c->R[i - 1], robot->k[i]));
        c->p[i] = joint;
        c->r[i] = hil_v3_add(joint, hil_m3_mul_v(c->R[i], robot->a[i]));
        joint = hil_v3_add(c->r[i], hil_m3_mul_v(c->R[i], robot->b[i]));
    }
    c->p[0] = s->r0_I;
    c->p[n + 1] = joint;
    c->R_IE = hil_m3_mul(c->R[n], hil_quat_to_mat3(hil_quat_normalize(robot->q_6E)));
}

/* Forward velocity recursion: joint i moves with link i-1, link i turns
 * about k_i on top of it. */
static void velocity_walk(const chain_t *c, hil_vec3_t v0, hil_vec3_t w0, const double *theta_dot, twists_t *t)
{
    t->v[0] = v0;
    t->w[0] = w0;
    for (int i = 1; i <= c->n; i++) {
        hil_vec3_t v_joint = hil_v3_add(t->v[i - 1], hil_v3_cross(t->w[i - 1], hil_v3_sub(c->p[i], c->r[i - 1])));
        t->w[i] = hil_v3_axpy(t->w[i - 1], theta_dot[i - 1], c->k[i]);
        t->v[i] = hil_v3_add(v_joint, hil_v3_cross(t->w[i], hil_v3_sub(c->r[i], c->p[i])));
    }
    int n = c->n;
    t->w_e = t->w[n];
    t->v_e = hil_v3_add(t->v[n], hil_v3_cross(t->w[n], hil_v3_sub(c->p[n + 1], c->r[n])));
}

static hil_vec3_t centroid(const hil_robot_t *robot, const chain_t *c, double *M_out)
{
    double M = 0.0;
    hil_vec3_t s = hil_v3_zero();
    for (int i = 0; i <= c->n; i++) {
        M += robot->m[i];
        s = hil_v3_axpy(s, robot->m[i], c->r[i]);
    }
    if (M_out)
        *M_out = M;
    return hil_v3_scale(s, 1.0 / M);
}

/* P and L about r_g for given link twists. */
static void momenta(const hil_robot_t *robot, const chain_t *c, const twists_t *t, hil_vec3_t r_g, hil_vec3_t *P,
                    hil_vec3_t *L)
{
    hil_vec3_t p = hil_v3_zero(), l = hil_v3_zero();
    for (int i = 0; i <= c->n; i++) {
        hil_mat3_t I_I = hil_m3_mul(hil_m3_mul(c->R[i], robot->I[i]), hil_m3_transpose(c->R[i]));
        p = hil_v3_axpy(p, robot->m[i], t->v[i]);
        l = hil_v3_add(l, hil_m3_mul_v(I_I, t->w[i]));
        l = hil_v3_axpy(l, robot->m[i], hil_v3_cross(hil_v3_sub(c->r[i], r_g), t->v[i]));
    }
    *P = p;
    *L = l;
}

int hil_gj_momentum(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t *P_I, hil_vec3_t *L_g_I,
                    hil_vec3_t *r_g_I)
{
    int rc = check_state(robot, state);
    if (rc != 0 || !P_I || !L_g_I)
        return rc != 0 ? rc : HIL_GJ_EINVAL;
    chain_t c;
    twists_t t;
    chain_walk(robot, state, &c);
    velocity_walk(&c, state->v0_I, state->omega0_I, state->theta_dot, &t);
    hil_vec3_t r_g = centroid(robot, &c, NULL);
    momenta(robot, &c, &t, r_g, P_I, L_g_I);
    if (r_g_I)
        *r_g_I = r_g;
    return hil_v3_isfinite(*P_I) && hil_v3_isfinite(*L_g_I) ? 0 : HIL_GJ_EINVAL;
}

/* Momentum and end-effector twist are linear in (v0, omega0, theta_dot):
 * evaluate the walk on unit inputs to get the matrices
 *   [P; L] = H_b [v0; w0] + H_bm theta_dot,  [v_e; w_e] = J_b [v0; w0] + J_bm theta_dot,
 * all row-major (H_b, J_b 6 x 6; H_bm, J_bm 6 x n). */
static void linear_maps(const hil_robot_t *robot, const chain_t *c, double *H_b, double *H_bm, double *J_b,
                        double *J_bm)
{
    int n = c->n;
    hil_vec3_t r_g = centroid(robot, c, NULL);
    for (int col = 0; col < 6 + n; col++) {
        double u[6] = {0, 0, 0, 0, 0, 0}, td[HIL_NJ] = {0};
        if (col < 6)
            u[col] = 1.0;
        else
            td[col - 6] = 1.0;
        twists_t t;
        velocity_walk(c, hil_v3_load(u), hil_v3_load(u + 3), td, &t);
        hil_vec3_t P, L;
        momenta(robot, c, &t, r_g, &P, &L);
        double h[6] = {P.x, P.y, P.z, L.x, L.y, L.z};
        double j[6] = {t.v_e.x, t.v_e.y, t.v_e.z, t.w_e.x, t.w_e.y, t.w_e.z};
        for (int r = 0; r < 6; r++) {
            if (col < 6) {
                H_b[r * 6 + col] = h[r];
                J_b[r * 6 + col] = j[r];
            } else {
                H_bm[r * n + col - 6] = h[r];
                J_bm[r * n + col - 6] = j[r];
            }
        }
    }
}

int hil_gj_base_twist(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t L0_I,
                      hil_vec3_t *v0_I, hil_vec3_t *omega0_I)
{
    int rc = check_state(robot, state);
    if (rc != 0)
        return rc;
    if (!hil_v3_isfinite(P0_I) || !hil_v3_isfinite(L0_I) || !v0_I || !omega0_I)
        return HIL_GJ_EINVAL;
    int n = robot->n;
    chain_t c;
    chain_walk(robot, state, &c);
    double H_b[36], H_bm[6 * HIL_NJ], J_b[36], J_bm[6 * HIL_NJ];
    linear_maps(robot, &c, H_b, H_bm, J_b, J_bm);
    double rhs[6] = {P0_I.x, P0_I.y, P0_I.z, L0_I.x, L0_I.y, L0_I.z}, x[6];
    for (int r = 0; r < 6; r++)
        for (int j = 0; j < n; j++)
            rhs[r] -= H_bm[r * n + j] * state->theta_dot[j];
    if (hil_la_solve(6, H_b, rhs, x) != 0 || !finite_n(x, 6))
        return HIL_GJ_ESINGULAR;
    *v0_I = hil_v3_load(x);
    *omega0_I = hil_v3_load(x + 3);
    return 0;
}

int hil_gj_ee_velocity(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t L0_I,
                       hil_vec3_t *v_e_I, hil_vec3_t *omega_e_I, hil_vec3_t *v0_I, hil_vec3_t *omega0_I)
{
    hil_vec3_t v0, w0;
    int rc = hil_gj_base_twist(robot, state, P0_I, L0_I, &v0, &w0);
    if (rc != 0)
        return rc;
    chain_t c;
    twists_t t;
    chain_walk(robot, state, &c);
    velocity_walk(&c, v0, w0, state->theta_dot, &t);
    if (v_e_I)
        *v_e_I = t.v_e;
    if (omega_e_I)
        *omega_e_I = t.w_e;
    if (v0_I)
        *v0_I = v0;
    if (omega0_I)
        *omega0_I = w0;
    return 0;
}

int hil_gj_ee_velocity_linear(const hil_robot_t *robot, const hil_gj_state_t *state, hil_vec3_t P0_I, hil_vec3_t *v_e_I,
                              hil_vec3_t *omega_e_I, hil_vec3_t *v0_I)
{
    int rc = check_state(robot, state);
    if (rc != 0)
        return rc;
    if (!hil_v3_isfinite(P0_I))
        return HIL_GJ_EINVAL;
    chain_t c;
    twists_t t;
    chain_walk(robot, state, &c);
    double M;
    hil_vec3_t r_g = centroid(robot, &c, &M);
    if (!(M > 0.0))
        return HIL_GJ_ESINGULAR;
    /* P is M v0 plus what (omega0, theta_dot) contribute with v0 = 0. */
    velocity_walk(&c, hil_v3_zero(), state->omega0_I, state->theta_dot, &t);
    hil_vec3_t P_rest, L_unused;
    momenta(robot, &c, &t, r_g, &P_rest, &L_unused);
    hil_vec3_t v0 = hil_v3_scale(hil_v3_sub(P0_I, P_rest), 1.0 / M);
    velocity_walk(&c, v0, state->omega0_I, state->theta_dot, &t);
    if (v_e_I)
        *v_e_I = t.v_e;
    if (omega_e_I)
        *omega_e_I = t.w_e;
    if (v0_I)
        *v0_I = v0;
    return 0;
}

int hil_gj_jacobian(const hil_robot_t *robot, const hil_gj_state_t *state, double *J_star)
{
    int rc = check_state(robot, state);
    if (rc != 0 || !J_star)
        return rc != 0 ? rc : HIL_GJ_EINVAL;
    int n = robot->n;
    chain_t c;
    chain_walk(robot, state, &c);
    double H_b[36], H_bm[6 * HIL_NJ], J_b[36], J_bm[6 * HIL_NJ];
    linear_maps(robot, &c, H_b, H_bm, J_b, J_bm);
    /* J* = J_bm - J_b H_b^-1 H_bm, one joint column at a time. */
    for (int j = 0; j < n; j++) {
        double h[6], x[6];
        for (int r = 0; r < 6; r++)
            h[r] = H_bm[r * n + j];
        if (hil_la_solve(6, H_b, h, x) != 0)
            return HIL_GJ_ESINGULAR;
        for (int r = 0; r < 6; r++) {
            double s = J_bm[r * n + j];
            for (int q = 0; q < 6; q++)
                s -= J_b[r * 6 + q] * x[q];
            J_star[r * n + j] = s;
        }
    }
    return finite_n(J_star, 6 * n) ? 0 : HIL_GJ_ESINGULAR;
}
