/* Small 3-D math for the testbed: vectors, 3x3 matrices, unit quaternions
 * and rigid transforms, all by value and all static inline.
 *
 * Conventions (docs/NOTATION.md):
 *  - hil_mat3_t is row-major: m[r][c].
 *  - A quaternion q_AB = (w, x, y, z) rotates B-frame vectors into frame A:
 *    v_A = R(q_AB) v_B, and q_AC = q_AB * q_BC.
 *  - A rotation vector phi = chi * rho (Euler angle chi, unit axis rho,
 *    paper Eq. 29) is what hil_quat_log returns and hil_quat_exp takes.
 *  - A transform T_AB = {R_AB, p_AB}: x_A = R_AB x_B + p_AB.
 */
#pragma once

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_vec3 {
    double x, y, z;
} hil_vec3_t;

typedef struct hil_mat3 {
    double m[3][3];
} hil_mat3_t;

typedef struct hil_quat {
    double w, x, y, z;
} hil_quat_t;

typedef struct hil_xform {
    hil_mat3_t R;
    hil_vec3_t p;
} hil_xform_t;

/* ---- validation ---------------------------------------------------------- */

/* 1 when all n values are finite (no NaN, no Inf), else 0: the first check
 * of every input a core validates. */
static inline int hil_finite_n(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* ---- vectors ------------------------------------------------------------ */

static inline hil_vec3_t hil_v3(double x, double y, double z)
{
    hil_vec3_t v = {x, y, z};
    return v;
}
static inline hil_vec3_t hil_v3_zero(void) { return hil_v3(0.0, 0.0, 0.0); }
static inline hil_vec3_t hil_v3_load(const double a[3]) { return hil_v3(a[0], a[1], a[2]); }
static inline void hil_v3_store(hil_vec3_t v, double a[3])
{
    a[0] = v.x;
    a[1] = v.y;
    a[2] = v.z;
}
static inline double hil_v3_get(hil_vec3_t v, int i) { return i == 0 ? v.x : (i == 1 ? v.y : v.z); }
static inline hil_vec3_t hil_v3_add(hil_vec3_t a, hil_vec3_t b) { return hil_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline hil_vec3_t hil_v3_sub(hil_vec3_t a, hil_vec3_t b) { return hil_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline hil_vec3_t hil_v3_scale(hil_vec3_t a, double s) { return hil_v3(a.x * s, a.y * s, a.z * s); }
static inline hil_vec3_t hil_v3_neg(hil_vec3_t a) { return hil_v3(-a.x, -a.y, -a.z); }
/* a + s * b */
static inline hil_vec3_t hil_v3_axpy(hil_vec3_t a, double s, hil_vec3_t b)
{
    return hil_v3(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z);
}
static inline double hil_v3_dot(hil_vec3_t a, hil_vec3_t b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline hil_vec3_t hil_v3_cross(hil_vec3_t a, hil_vec3_t b)
{
    return hil_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline double hil_v3_norm(hil_vec3_t a) { return sqrt(hil_v3_dot(a, a)); }
/* Unit vector along a; the zero vector stays zero. */
static inline hil_vec3_t hil_v3_normalize(hil_vec3_t a)
{
    double n = hil_v3_norm(a);
    return n > 0.0 ? hil_v3_scale(a, 1.0 / n) : a;
}
static inline int hil_v3_isfinite(hil_vec3_t a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }

/* ---- 3x3 matrices --------------------------------------------------------- */

static inline hil_mat3_t hil_m3_identity(void)
{
    hil_mat3_t I = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    return I;
}
static inline hil_mat3_t hil_m3_zero(void)
{
    hil_mat3_t Z = {{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}};
    return Z;
}
static inline hil_mat3_t hil_m3_diag(double a, double b, double c)
{
    hil_mat3_t D = {{{a, 0, 0}, {0, b, 0}, {0, 0, c}}};
    return D;
}
static inline hil_mat3_t hil_m3_from_cols(hil_vec3_t c0, hil_vec3_t c1, hil_vec3_t c2)
{
    hil_mat3_t M = {{{c0.x, c1.x, c2.x}, {c0.y, c1.y, c2.y}, {c0.z, c1.z, c2.z}}};
    return M;
}
static inline hil_vec3_t hil_m3_col(hil_mat3_t M, int c) { return hil_v3(M.m[0][c], M.m[1][c], M.m[2][c]); }
static inline hil_mat3_t hil_m3_mul(hil_mat3_t A, hil_mat3_t B)
{
    hil_mat3_t C;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            C.m[r][c] = A.m[r][0] * B.m[0][c] + A.m[r][1] * B.m[1][c] + A.m[r][2] * B.m[2][c];
    return C;
}
static inline hil_vec3_t hil_m3_mul_v(hil_mat3_t A, hil_vec3_t v)
{
    return hil_v3(A.m[0][0] * v.x + A.m[0][1] * v.y + A.m[0][2] * v.z,
                  A.m[1][0] * v.x + A.m[1][1] * v.y + A.m[1][2] * v.z,
                  A.m[2][0] * v.x + A.m[2][1] * v.y + A.m[2][2] * v.z);
}
static inline hil_mat3_t hil_m3_transpose(hil_mat3_t A)
{
    hil_mat3_t T;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            T.m[r][c] = A.m[c][r];
    return T;
}
/* A^T v without forming A^T. */
static inline hil_vec3_t hil_m3_tmul_v(hil_mat3_t A, hil_vec3_t v)
{
    return hil_v3(A.m[0][0] * v.x + A.m[1][0] * v.y + A.m[2][0] * v.z,
                  A.m[0][1] * v.x + A.m[1][1] * v.y + A.m[2][1] * v.z,
                  A.m[0][2] * v.x + A.m[1][2] * v.y + A.m[2][2] * v.z);
}
static inline hil_mat3_t hil_m3_add(hil_mat3_t A, hil_mat3_t B)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            A.m[r][c] += B.m[r][c];
    return A;
}
static inline hil_mat3_t hil_m3_sub(hil_mat3_t A, hil_mat3_t B)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            A.m[r][c] -= B.m[r][c];
    return A;
}
static inline hil_mat3_t hil_m3_scale(hil_mat3_t A, double s)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            A.m[r][c] *= s;
    return A;
}
/* The cross-product matrix: hil_m3_skew(a) b == a x b (the paper's tilde). */
static inline hil_mat3_t hil_m3_skew(hil_vec3_t a)
{
    hil_mat3_t S = {{{0.0, -a.z, a.y}, {a.z, 0.0, -a.x}, {-a.y, a.x, 0.0}}};
    return S;
}
/* a b^T */
static inline hil_mat3_t hil_m3_outer(hil_vec3_t a, hil_vec3_t b)
{
    hil_mat3_t M = {
        {{a.x * b.x, a.x * b.y, a.x * b.z}, {a.y * b.x, a.y * b.y, a.y * b.z}, {a.z * b.x, a.z * b.y, a.z * b.z}}};
    return M;
}
static inline double hil_m3_det(hil_mat3_t A)
{
    return A.m[0][0] * (A.m[1][1] * A.m[2][2] - A.m[1][2] * A.m[2][1]) -
           A.m[0][1] * (A.m[1][0] * A.m[2][2] - A.m[1][2] * A.m[2][0]) +
           A.m[0][2] * (A.m[1][0] * A.m[2][1] - A.m[1][1] * A.m[2][0]);
}
/* Frobenius norm. */
static inline double hil_m3_norm(hil_mat3_t A)
{
    double s = 0.0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            s += A.m[r][c] * A.m[r][c];
    return sqrt(s);
}

/* ---- unit quaternions ----------------------------------------------------- */

static inline hil_quat_t hil_quat(double w, double x, double y, double z)
{
    hil_quat_t q = {w, x, y, z};
    return q;
}
static inline hil_quat_t hil_quat_identity(void) { return hil_quat(1.0, 0.0, 0.0, 0.0); }
/* From/to LCM's (w,x,y,z) arrays. */
static inline hil_quat_t hil_quat_load(const double a[4]) { return hil_quat(a[0], a[1], a[2], a[3]); }
static inline void hil_quat_store(hil_quat_t q, double a[4])
{
    a[0] = q.w;
    a[1] = q.x;
    a[2] = q.y;
    a[3] = q.z;
}
static inline hil_vec3_t hil_quat_vec(hil_quat_t q) { return hil_v3(q.x, q.y, q.z); }
static inline double hil_quat_norm(hil_quat_t q) { return sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }
/* q / |q|, with w >= 0 chosen (q and -q are the same rotation). */
static inline hil_quat_t hil_quat_normalize(hil_quat_t q)
{
    double n = hil_quat_norm(q);
    if (!(n > 0.0))
        return hil_quat_identity();
    if (q.w < 0.0)
        n = -n;
    return hil_quat(q.w / n, q.x / n, q.y / n, q.z / n);
}
static inline hil_quat_t hil_quat_conj(hil_quat_t q) { return hil_quat(q.w, -q.x, -q.y, -q.z); }
/* Hamilton product a * b: rotate by b, then by a. */
static inline hil_quat_t hil_quat_mul(hil_quat_t a, hil_quat_t b)
{
    return hil_quat(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                    a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}
static inline hil_mat3_t hil_quat_to_mat3(hil_quat_t q)
{
    double w = q.w, x = q.x, y = q.y, z = q.z;
    hil_mat3_t R = {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                     {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                     {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
    return R;
}
/* R(q) v for a unit q, without forming R. */
static inline hil_vec3_t hil_quat_rotate(hil_quat_t q, hil_vec3_t v)
{
    hil_vec3_t u = hil_quat_vec(q);
    hil_vec3_t t = hil_v3_scale(hil_v3_cross(u, v), 2.0);
    return hil_v3_add(hil_v3_add(v, hil_v3_scale(t, q.w)), hil_v3_cross(u, t));
}
/* Rotation matrix to quaternion (Shepperd's method: branch on the largest term). */
static inline hil_quat_t hil_mat3_to_quat(hil_mat3_t R)
{
    double tr = R.m[0][0] + R.m[1][1] + R.m[2][2];
    hil_quat_t q;
    if (tr >= R.m[0][0] && tr >= R.m[1][1] && tr >= R.m[2][2]) {
        double s = 2.0 * sqrt(1.0 + tr);
        q = hil_quat(0.25 * s, (R.m[2][1] - R.m[1][2]) / s, (R.m[0][2] - R.m[2][0]) / s, (R.m[1][0] - R.m[0][1]) / s);
    } else if (R.m[0][0] >= R.m[1][1] && R.m[0][0] >= R.m[2][2]) {
        double s = 2.0 * sqrt(1.0 + R.m[0][0] - R.m[1][1] - R.m[2][2]);
        q = hil_quat((R.m[2][1] - R.m[1][2]) / s, 0.25 * s, (R.m[0][1] + R.m[1][0]) / s, (R.m[0][2] + R.m[2][0]) / s);
    } else if (R.m[1][1] >= R.m[2][2]) {
        double s = 2.0 * sqrt(1.0 + R.m[1][1] - R.m[0][0] - R.m[2][2]);
        q = hil_quat((R.m[0][2] - R.m[2][0]) / s, (R.m[0][1] + R.m[1][0]) / s, 0.25 * s, (R.m[1][2] + R.m[2][1]) / s);
    } else {
        double s = 2.0 * sqrt(1.0 + R.m[2][2] - R.m[0][0] - R.m[1][1]);
        q = hil_quat((R.m[1][0] - R.m[0][1]) / s, (R.m[0][2] + R.m[2][0]) / s, (R.m[1][2] + R.m[2][1]) / s, 0.25 * s);
    }
    return hil_quat_normalize(q);
}
/* Rotation by angle chi (rad) about the unit axis rho. */
static inline hil_quat_t hil_quat_from_axis_angle(hil_vec3_t rho, double chi)
{
    hil_vec3_t u = hil_v3_normalize(rho);
    double s = sin(0.5 * chi);
    return hil_quat(cos(0.5 * chi), u.x * s, u.y * s, u.z * s);
}
/* Rotation vector phi (rad) to quaternion; exact, and smooth through phi = 0. */
static inline hil_quat_t hil_quat_exp(hil_vec3_t phi)
{
    double chi = hil_v3_norm(phi);
    double h = 0.5 * chi;
    /* sin(h)/chi by its series below 1e-4 rad, where the ratio loses digits. */
    double k = chi < 1e-4 ? 0.5 - chi * chi / 48.0 : sin(h) / chi;
    return hil_quat(cos(h), phi.x * k, phi.y * k, phi.z * k);
}
/* Quaternion to rotation vector chi * rho with chi in [0, pi] (Eq. 29). */
static inline hil_vec3_t hil_quat_log(hil_quat_t q)
{
    q = hil_quat_normalize(q); /* w >= 0, so chi <= pi */
    hil_vec3_t u = hil_quat_vec(q);
    double s = hil_v3_norm(u);
    double chi = 2.0 * atan2(s, q.w);
    /* chi / s -> 2 / w as s -> 0 */
    double k = s < 1e-12 ? 2.0 / q.w : chi / s;
    return hil_v3_scale(u, k);
}
/* Euler axis/angle of Eq. 29: *chi in [0, pi]; *rho is a unit axis (x when chi == 0). */
static inline void hil_quat_to_axis_angle(hil_quat_t q, hil_vec3_t *rho, double *chi)
{
    hil_vec3_t phi = hil_quat_log(q);
    *chi = hil_v3_norm(phi);
    *rho = *chi > 0.0 ? hil_v3_scale(phi, 1.0 / *chi) : hil_v3(1.0, 0.0, 0.0);
}
/* Attitude q_IB advanced over dt by a constant body rate omega_I given in I:
 * q <- exp(omega_I dt) * q. */
static inline hil_quat_t hil_quat_integrate_I(hil_quat_t q_IB, hil_vec3_t omega_I, double dt)
{
    return hil_quat_normalize(hil_quat_mul(hil_quat_exp(hil_v3_scale(omega_I, dt)), q_IB));
}
/* Angle between two attitudes, rad in [0, pi]. */
static inline double hil_quat_angle_between(hil_quat_t a, hil_quat_t b)
{
    return hil_v3_norm(hil_quat_log(hil_quat_mul(hil_quat_conj(a), b)));
}

/* ---- rigid transforms ----------------------------------------------------- */

static inline hil_xform_t hil_xform(hil_mat3_t R, hil_vec3_t p)
{
    hil_xform_t T = {R, p};
    return T;
}
static inline hil_xform_t hil_xform_identity(void) { return hil_xform(hil_m3_identity(), hil_v3_zero()); }
/* T_AC = T_AB * T_BC */
static inline hil_xform_t hil_xform_mul(hil_xform_t T_AB, hil_xform_t T_BC)
{
    return hil_xform(hil_m3_mul(T_AB.R, T_BC.R), hil_v3_add(hil_m3_mul_v(T_AB.R, T_BC.p), T_AB.p));
}
static inline hil_xform_t hil_xform_inverse(hil_xform_t T_AB)
{
    hil_mat3_t Rt = hil_m3_transpose(T_AB.R);
    return hil_xform(Rt, hil_v3_neg(hil_m3_mul_v(Rt, T_AB.p)));
}
static inline hil_vec3_t hil_xform_apply(hil_xform_t T_AB, hil_vec3_t x_B)
{
    return hil_v3_add(hil_m3_mul_v(T_AB.R, x_B), T_AB.p);
}

#ifdef __cplusplus
}
#endif
