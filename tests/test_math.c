/* hil_math.h: quaternions, matrices, rotation vectors and transforms, each
 * checked against a second way of computing the same thing. Many-sample
 * tests track the worst error and assert once (a passing ck_assert costs a
 * pipe write under CK_FORK). */
#include <check.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "common/hil_math.h"
#include "tests/testrand.h"

#define N_SAMPLES 20000
#define PI 3.14159265358979323846

/* ---- helpers ------------------------------------------------------------------ */

static hil_vec3_t rnd_v3(double scale) { return hil_v3(scale * rnd(), scale * rnd(), scale * rnd()); }
static hil_vec3_t rnd_unit(void)
{
    for (;;) {
        hil_vec3_t v = rnd_v3(1.0);
        double n = hil_v3_norm(v);
        if (n > 0.1 && n <= 1.0)
            return hil_v3_scale(v, 1.0 / n);
    }
}
/* Uniform-ish random rotation as a unit quaternion of either sign. */
static hil_quat_t rnd_quat(void)
{
    for (;;) {
        hil_quat_t q = hil_quat(rnd(), rnd(), rnd(), rnd());
        double n = hil_quat_norm(q);
        if (n > 0.1 && n <= 1.0)
            return hil_quat(q.w / n, q.x / n, q.y / n, q.z / n);
    }
}
static double v3_dist(hil_vec3_t a, hil_vec3_t b) { return hil_v3_norm(hil_v3_sub(a, b)); }
static double m3_dist(hil_mat3_t A, hil_mat3_t B) { return hil_m3_norm(hil_m3_sub(A, B)); }
static double q_dist(hil_quat_t a, hil_quat_t b)
{
    return sqrt((a.w - b.w) * (a.w - b.w) + (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                (a.z - b.z) * (a.z - b.z));
}
/* Distance between q and p as rotations (q and -q are the same). */
static double q_rot_dist(hil_quat_t a, hil_quat_t b)
{
    return fmin(q_dist(a, b), q_dist(a, hil_quat(-b.w, -b.x, -b.y, -b.z)));
}
/* Rodrigues' formula, written independently of the quaternion code. */
static hil_mat3_t rodrigues(hil_vec3_t axis, double angle)
{
    hil_vec3_t u = hil_v3_normalize(axis);
    hil_mat3_t K = hil_m3_skew(u);
    return hil_m3_add(hil_m3_add(hil_m3_identity(), hil_m3_scale(K, sin(angle))),
                      hil_m3_scale(hil_m3_mul(K, K), 1.0 - cos(angle)));
}

/* ---- vectors and matrices ------------------------------------------------------ */

START_TEST(vec_basics)
{
    rng_seed(1);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_vec3_t a = rnd_v3(3.0), b = rnd_v3(3.0), c = rnd_v3(3.0);
        /* skew(a) b == a x b, and the cross product by its components */
        hil_vec3_t axb = hil_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
        worst = fmax(worst, v3_dist(hil_m3_mul_v(hil_m3_skew(a), b), axb));
        worst = fmax(worst, v3_dist(hil_v3_cross(a, b), axb));
        /* a x b is orthogonal to both; b x a = -(a x b); skew antisymmetric */
        worst = fmax(worst, fabs(hil_v3_dot(axb, a)) + fabs(hil_v3_dot(axb, b)));
        worst = fmax(worst, v3_dist(hil_v3_cross(b, a), hil_v3_neg(axb)));
        worst = fmax(worst, m3_dist(hil_m3_transpose(hil_m3_skew(a)), hil_m3_scale(hil_m3_skew(a), -1.0)));
        /* triple product == determinant of the columns */
        worst = fmax(worst, fabs(hil_v3_dot(a, hil_v3_cross(b, c)) - hil_m3_det(hil_m3_from_cols(a, b, c))));
        /* outer(a, b) c == a (b . c) */
        worst = fmax(worst, v3_dist(hil_m3_mul_v(hil_m3_outer(a, b), c), hil_v3_scale(a, hil_v3_dot(b, c))));
        /* axpy, normalise */
        worst = fmax(worst, v3_dist(hil_v3_axpy(a, 2.5, b), hil_v3_add(a, hil_v3_scale(b, 2.5))));
        worst = fmax(worst, fabs(hil_v3_norm(hil_v3_normalize(a)) - 1.0));
        worst = fmax(worst, hil_v3_norm(hil_v3_cross(hil_v3_normalize(a), a)));
    }
    ck_assert_msg(worst < 1e-13, "worst %g", worst);
    ck_assert(hil_v3_norm(hil_v3_normalize(hil_v3_zero())) == 0.0);
    double s[3];
    hil_v3_store(hil_v3(1, 2, 3), s);
    hil_vec3_t l = hil_v3_load(s);
    ck_assert(l.x == 1 && l.y == 2 && l.z == 3);
    ck_assert(hil_v3_get(l, 0) == 1 && hil_v3_get(l, 1) == 2 && hil_v3_get(l, 2) == 3);
    ck_assert(hil_v3_isfinite(l));
    ck_assert(!hil_v3_isfinite(hil_v3(1, NAN, 3)));
    ck_assert(!hil_v3_isfinite(hil_v3(1, 2, -INFINITY)));
}
END_TEST

START_TEST(mat_basics)
{
    rng_seed(2);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES / 4; i++) {
        hil_mat3_t A = hil_m3_from_cols(rnd_v3(2), rnd_v3(2), rnd_v3(2));
        hil_mat3_t B = hil_m3_from_cols(rnd_v3(2), rnd_v3(2), rnd_v3(2));
        hil_vec3_t v = rnd_v3(2);
        /* (A B) v == A (B v); A^T v two ways; (A B)^T == B^T A^T; det(A B) == det A det B */
        worst = fmax(worst, v3_dist(hil_m3_mul_v(hil_m3_mul(A, B), v), hil_m3_mul_v(A, hil_m3_mul_v(B, v))));
        worst = fmax(worst, v3_dist(hil_m3_tmul_v(A, v), hil_m3_mul_v(hil_m3_transpose(A), v)));
        worst = fmax(worst,
                     m3_dist(hil_m3_transpose(hil_m3_mul(A, B)), hil_m3_mul(hil_m3_transpose(B), hil_m3_transpose(A))));
        worst = fmax(worst, fabs(hil_m3_det(hil_m3_mul(A, B)) - hil_m3_det(A) * hil_m3_det(B)));
        /* columns */
        for (int c = 0; c < 3; c++) {
            hil_vec3_t e = hil_v3(c == 0, c == 1, c == 2);
            worst = fmax(worst, v3_dist(hil_m3_col(A, c), hil_m3_mul_v(A, e)));
        }
        /* add, sub, scale are linear */
        worst = fmax(worst, v3_dist(hil_m3_mul_v(hil_m3_add(A, hil_m3_scale(B, -3.0)), v),
                                    hil_v3_sub(hil_m3_mul_v(A, v), hil_v3_scale(hil_m3_mul_v(B, v), 3.0))));
        worst = fmax(worst, m3_dist(hil_m3_sub(A, A), hil_m3_zero()));
    }
    ck_assert_msg(worst < 1e-12, "worst %g", worst);
    ck_assert_double_eq(hil_m3_det(hil_m3_identity()), 1.0);
    ck_assert_double_eq(hil_m3_det(hil_m3_diag(2, 3, 4)), 24.0);
    ck_assert_double_eq_tol(hil_m3_norm(hil_m3_identity()), sqrt(3.0), 1e-15);
    ck_assert(hil_m3_norm(hil_m3_zero()) == 0.0);
}
END_TEST

/* ---- quaternions ----------------------------------------------------------------- */

START_TEST(quat_normalize_sign)
{
    rng_seed(3);
    double worst = 0.0;
    int bad_sign = 0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_quat_t q = rnd_quat();
        double scale = pow(10.0, 6.0 * rnd()); /* 1e-6 .. 1e6 */
        hil_quat_t big = hil_quat(q.w * scale, q.x * scale, q.y * scale, q.z * scale);
        hil_quat_t n = hil_quat_normalize(big);
        hil_quat_t nneg = hil_quat_normalize(hil_quat(-big.w, -big.x, -big.y, -big.z));
        bad_sign += n.w < 0.0 || nneg.w < 0.0;
        worst = fmax(worst, fabs(hil_quat_norm(n) - 1.0));
        worst = fmax(worst, q_dist(n, nneg));  /* q and -q: the same representative */
        worst = fmax(worst, q_rot_dist(n, q)); /* and the same rotation as q */
        worst = fmax(worst, m3_dist(hil_quat_to_mat3(n), hil_quat_to_mat3(q)));
    }
    ck_assert_int_eq(bad_sign, 0);
    ck_assert_msg(worst < 1e-14, "worst %g", worst);
    /* degenerate input: identity, not NaN */
    hil_quat_t z = hil_quat_normalize(hil_quat(0, 0, 0, 0));
    ck_assert(z.w == 1 && z.x == 0 && z.y == 0 && z.z == 0);
    hil_quat_t nan = hil_quat_normalize(hil_quat(NAN, 0, 0, 0));
    ck_assert(nan.w == 1 && nan.x == 0);
    hil_quat_t m = hil_quat_normalize(hil_quat(-2, 0, 0, 0));
    ck_assert(m.w == 1 && m.x == 0 && m.y == 0 && m.z == 0);
    double a[4];
    hil_quat_store(hil_quat(1, 2, 3, 4), a);
    hil_quat_t l = hil_quat_load(a);
    ck_assert(a[0] == 1 && a[3] == 4 && l.w == 1 && l.x == 2 && l.y == 3 && l.z == 4);
}
END_TEST

START_TEST(quat_mul_is_matrix_product)
{
    rng_seed(4);
    double worst = 0.0, worst_orth = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_quat_t a = rnd_quat(), b = rnd_quat(), c = rnd_quat();
        hil_mat3_t Ra = hil_quat_to_mat3(a), Rb = hil_quat_to_mat3(b);
        /* q_AC = q_AB * q_BC  <=>  R_AC = R_AB R_BC */
        worst = fmax(worst, m3_dist(hil_quat_to_mat3(hil_quat_mul(a, b)), hil_m3_mul(Ra, Rb)));
        /* associativity and the conjugate inverse */
        worst = fmax(worst, q_dist(hil_quat_mul(hil_quat_mul(a, b), c), hil_quat_mul(a, hil_quat_mul(b, c))));
        worst = fmax(worst, q_rot_dist(hil_quat_mul(a, hil_quat_conj(a)), hil_quat_identity()));
        worst = fmax(worst, m3_dist(hil_quat_to_mat3(hil_quat_conj(a)), hil_m3_transpose(Ra)));
        /* R is a rotation */
        worst_orth = fmax(worst_orth, m3_dist(hil_m3_mul(hil_m3_transpose(Ra), Ra), hil_m3_identity()));
        worst_orth = fmax(worst_orth, fabs(hil_m3_det(Ra) - 1.0));
    }
    ck_assert_msg(worst < 1e-14, "worst %g", worst);
    ck_assert_msg(worst_orth < 1e-14, "worst_orth %g", worst_orth);
    /* a known product: R(z90) R(x90) takes y to z (x90: y -> z; z90 keeps z) and x to y */
    hil_quat_t z90 = hil_quat_from_axis_angle(hil_v3(0, 0, 1), PI / 2);
    hil_quat_t x90 = hil_quat_from_axis_angle(hil_v3(1, 0, 0), PI / 2);
    hil_quat_t zx = hil_quat_mul(z90, x90);
    hil_vec3_t vy = hil_quat_rotate(zx, hil_v3(0, 1, 0)), vx = hil_quat_rotate(zx, hil_v3(1, 0, 0));
    ck_assert_msg(v3_dist(vy, hil_v3(0, 0, 1)) < 1e-15, "(%g %g %g)", vy.x, vy.y, vy.z);
    ck_assert_msg(v3_dist(vx, hil_v3(0, 1, 0)) < 1e-15, "(%g %g %g)", vx.x, vx.y, vx.z);
}
END_TEST

START_TEST(quat_rotate_is_matrix)
{
    rng_seed(5);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_quat_t q = rnd_quat();
        hil_vec3_t v = rnd_v3(5.0);
        hil_vec3_t r = hil_quat_rotate(q, v);
        worst = fmax(worst, v3_dist(r, hil_m3_mul_v(hil_quat_to_mat3(q), v)) / 5.0);
        worst = fmax(worst, fabs(hil_v3_norm(r) - hil_v3_norm(v)) / 5.0);
        /* q v q* by Hamilton products */
        hil_quat_t p = hil_quat_mul(hil_quat_mul(q, hil_quat(0, v.x, v.y, v.z)), hil_quat_conj(q));
        worst = fmax(worst, v3_dist(r, hil_quat_vec(p)) / 5.0);
    }
    ck_assert_msg(worst < 1e-14, "worst %g", worst);
}
END_TEST

/* mat3 -> quat -> mat3, and quat -> mat3 -> quat (w >= 0 representative). */
static double roundtrip_err(hil_quat_t q)
{
    hil_mat3_t R = hil_quat_to_mat3(q);
    hil_quat_t p = hil_mat3_to_quat(R);
    double e = m3_dist(hil_quat_to_mat3(p), R);
    hil_quat_t n = hil_quat_normalize(q);
    /* w ~ 0: both signs are legitimate answers */
    e = fmax(e, fabs(n.w) < 1e-8 ? q_rot_dist(p, n) : q_dist(p, n));
    e = fmax(e, fabs(hil_quat_norm(p) - 1.0));
    if (p.w < 0.0)
        e = INFINITY;
    return e;
}

START_TEST(mat3_quat_roundtrip)
{
    rng_seed(6);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++)
        worst = fmax(worst, roundtrip_err(rnd_quat()));
    ck_assert_msg(worst < 1e-14, "random: worst %g", worst);

    /* each of Shepperd's four branches, at and near 180 degrees */
    const double eps[] = {0.0, 1e-12, 1e-8, 1e-6, 1e-3, 0.1};
    const hil_vec3_t axes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, -1}, {1, -1, 1}, {-3, 0.2, 0.1}};
    worst = 0.0;
    for (size_t a = 0; a < sizeof axes / sizeof axes[0]; a++)
        for (size_t k = 0; k < sizeof eps / sizeof eps[0]; k++) {
            hil_quat_t q = hil_quat_from_axis_angle(axes[a], PI - eps[k]);
            double e = roundtrip_err(q);
            /* and the matrix from Rodrigues' formula gives the same quaternion */
            hil_quat_t p = hil_mat3_to_quat(rodrigues(axes[a], PI - eps[k]));
            e = fmax(e, q_rot_dist(p, q));
            ck_assert_msg(e < 1e-14, "axis %zu eps %g: err %g", a, eps[k], e);
            worst = fmax(worst, e);
        }
    for (int i = 0; i < 2000; i++) {
        hil_vec3_t u = rnd_unit();
        worst = fmax(worst, roundtrip_err(hil_quat_from_axis_angle(u, PI - 1e-7 * fabs(rnd()))));
        worst = fmax(worst, roundtrip_err(hil_quat_from_axis_angle(u, 1e-7 * rnd())));
    }
    ck_assert_msg(worst < 1e-14, "near pi / near 0: worst %g", worst);
    /* exact 180 about the three axes */
    hil_quat_t qx = hil_mat3_to_quat(hil_m3_diag(1, -1, -1));
    hil_quat_t qy = hil_mat3_to_quat(hil_m3_diag(-1, 1, -1));
    hil_quat_t qz = hil_mat3_to_quat(hil_m3_diag(-1, -1, 1));
    ck_assert(q_rot_dist(qx, hil_quat(0, 1, 0, 0)) < 1e-15);
    ck_assert(q_rot_dist(qy, hil_quat(0, 0, 1, 0)) < 1e-15);
    ck_assert(q_rot_dist(qz, hil_quat(0, 0, 0, 1)) < 1e-15);
    ck_assert(q_dist(hil_mat3_to_quat(hil_m3_identity()), hil_quat_identity()) == 0.0);
}
END_TEST

START_TEST(axis_angle_eq29)
{
    rng_seed(7);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_vec3_t rho = rnd_unit();
        double chi = PI * fabs(rnd()); /* [0, pi) */
        if (chi < 1e-6)
            continue;
        hil_quat_t q = hil_quat_from_axis_angle(hil_v3_scale(rho, 3.0), chi); /* axis need not be unit */
        /* Eq. 29: q = (cos(chi/2), rho sin(chi/2)) */
        worst = fmax(
            worst, q_dist(q, hil_quat(cos(chi / 2), rho.x * sin(chi / 2), rho.y * sin(chi / 2), rho.z * sin(chi / 2))));
        /* the rotation is Rodrigues' */
        worst = fmax(worst, m3_dist(hil_quat_to_mat3(q), rodrigues(rho, chi)));
        hil_vec3_t rho2;
        double chi2;
        hil_quat_to_axis_angle(q, &rho2, &chi2);
        worst = fmax(worst, fabs(chi2 - chi) + v3_dist(rho2, rho));
        /* beyond pi: the same rotation read back as (-rho, 2 pi - chi) */
        hil_quat_to_axis_angle(hil_quat_from_axis_angle(rho, 2 * PI - chi), &rho2, &chi2);
        worst = fmax(worst, fabs(chi2 - chi) + v3_dist(rho2, hil_v3_neg(rho)));
        /* and -q is the same attitude */
        hil_quat_to_axis_angle(hil_quat(-q.w, -q.x, -q.y, -q.z), &rho2, &chi2);
        worst = fmax(worst, fabs(chi2 - chi) + v3_dist(rho2, rho));
    }
    ck_assert_msg(worst < 1e-13, "worst %g", worst);
    hil_vec3_t rho;
    double chi;
    hil_quat_to_axis_angle(hil_quat_identity(), &rho, &chi);
    ck_assert(chi == 0.0 && rho.x == 1.0 && rho.y == 0.0 && rho.z == 0.0);
    hil_quat_to_axis_angle(hil_quat(0, 0, 1, 0), &rho, &chi);
    ck_assert_double_eq_tol(chi, PI, 1e-15);
    ck_assert(v3_dist(rho, hil_v3(0, 1, 0)) < 1e-15);
}
END_TEST

START_TEST(exp_log_roundtrip)
{
    rng_seed(8);
    double worst = 0.0, worst_q = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        /* |phi| spread over 1e-12 .. pi, log-uniform in the small end */
        hil_vec3_t u = rnd_unit();
        double chi = i % 2 ? PI * fabs(rnd()) : pow(10.0, -12.0 * fabs(rnd()));
        hil_vec3_t phi = hil_v3_scale(u, chi);
        hil_quat_t q = hil_quat_exp(phi);
        worst = fmax(worst, v3_dist(hil_quat_log(q), phi) / fmax(chi, 1e-300) * (chi < 1.0 ? 1.0 : chi));
        worst = fmax(worst, fabs(hil_quat_norm(q) - 1.0));
        /* exp is the axis-angle quaternion */
        worst = fmax(worst, q_dist(q, hil_quat_from_axis_angle(u, chi)));
        /* exp(log(q)) == q for any unit q (w >= 0 representative) */
        hil_quat_t r = rnd_quat();
        worst_q = fmax(worst_q, q_dist(hil_quat_exp(hil_quat_log(r)), hil_quat_normalize(r)));
    }
    ck_assert_msg(worst < 1e-12, "log(exp(phi)): worst relative %g", worst);
    ck_assert_msg(worst_q < 1e-14, "exp(log(q)): worst %g", worst_q);

    /* tiny angles: relative accuracy, including either side of the series switch */
    const double tiny[] = {1e-300, 1e-200, 1e-30, 1e-15, 1e-12, 1e-9, 1e-6, 0.99e-4, 1e-4, 1.01e-4, 1e-3};
    for (size_t k = 0; k < sizeof tiny / sizeof tiny[0]; k++) {
        hil_vec3_t phi = hil_v3(tiny[k] * 0.6, -tiny[k] * 0.8, 0.0);
        hil_quat_t q = hil_quat_exp(phi);
        /* sin(chi/2)/chi computed in long double */
        long double c = (long double)tiny[k];
        double k_ref = (double)(sinl(c / 2.0L) / c);
        ck_assert_msg(fabs(q.x / (0.6 * tiny[k]) - k_ref) < 1e-15, "chi %g: k %.17g vs %.17g", tiny[k],
                      q.x / (0.6 * tiny[k]), k_ref);
        ck_assert_msg(fabs(q.w - (double)cosl(c / 2.0L)) < 1e-16, "chi %g: w", tiny[k]);
        hil_vec3_t back = hil_quat_log(q);
        ck_assert_msg(v3_dist(back, phi) <= 1e-15 * tiny[k], "chi %g: log err %g", tiny[k], v3_dist(back, phi));
    }
    /* zero */
    hil_quat_t q0 = hil_quat_exp(hil_v3_zero());
    ck_assert(q0.w == 1.0 && q0.x == 0.0 && q0.y == 0.0 && q0.z == 0.0);
    ck_assert(hil_v3_norm(hil_quat_log(hil_quat_identity())) == 0.0);

    /* near pi: log stays on [0, pi] and keeps the axis */
    const double near[] = {1e-3, 1e-6, 1e-9, 1e-12, 0.0};
    for (size_t k = 0; k < sizeof near / sizeof near[0]; k++) {
        hil_vec3_t u = hil_v3_normalize(hil_v3(0.3, -0.5, 0.8));
        hil_vec3_t phi = hil_v3_scale(u, PI - near[k]);
        hil_vec3_t back = hil_quat_log(hil_quat_exp(phi));
        ck_assert_msg(v3_dist(back, phi) < 1e-12, "pi - %g: err %g", near[k], v3_dist(back, phi));
        ck_assert(hil_v3_norm(back) <= PI + 1e-15);
    }
    /* beyond pi: log returns the short way round, the same rotation */
    for (int i = 0; i < 1000; i++) {
        hil_vec3_t u = rnd_unit();
        double chi = PI + (2 * PI - 1e-6) * fabs(rnd()) + 1e-6; /* (pi, 3 pi) */
        hil_vec3_t back = hil_quat_log(hil_quat_exp(hil_v3_scale(u, chi)));
        ck_assert(hil_v3_norm(back) <= PI + 1e-12);
        worst = fmax(worst, m3_dist(rodrigues(back, hil_v3_norm(back)), rodrigues(u, chi)));
    }
    ck_assert_msg(worst < 1e-12, "beyond pi: worst %g", worst);
}
END_TEST

START_TEST(angle_between)
{
    rng_seed(9);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_quat_t q = rnd_quat();
        double chi = PI * fabs(rnd());
        hil_quat_t d = hil_quat_from_axis_angle(rnd_unit(), chi);
        /* body-side and world-side offsets by chi both measure chi */
        worst = fmax(worst, fabs(hil_quat_angle_between(q, hil_quat_mul(q, d)) - chi));
        worst = fmax(worst, fabs(hil_quat_angle_between(q, hil_quat_mul(d, q)) - chi));
        /* symmetric, sign-blind */
        hil_quat_t p = rnd_quat();
        worst = fmax(worst, fabs(hil_quat_angle_between(q, p) - hil_quat_angle_between(p, q)));
        worst = fmax(worst,
                     fabs(hil_quat_angle_between(q, p) - hil_quat_angle_between(hil_quat(-q.w, -q.x, -q.y, -q.z), p)));
    }
    ck_assert_msg(worst < 1e-13, "worst %g", worst);
}
END_TEST

START_TEST(integrate_constant_rate)
{
    rng_seed(10);
    double worst = 0.0;
    for (int trial = 0; trial < 200; trial++) {
        hil_quat_t q0 = hil_quat_normalize(rnd_quat());
        hil_vec3_t axis = rnd_unit();
        double rate = 3.0 * rnd(); /* rad/s, either sign */
        hil_vec3_t omega_I = hil_v3_scale(axis, rate);
        double dt = 0.01;
        int steps = 500; /* 5 s: up to 15 rad, several turns */
        hil_quat_t q = q0;
        for (int k = 0; k < steps; k++)
            q = hil_quat_integrate_I(q, omega_I, dt);
        /* closed form: R(t) = Rot(axis, rate t) R0, the axis fixed in I */
        double t = steps * dt;
        hil_mat3_t R_ref = hil_m3_mul(rodrigues(axis, rate * t), hil_quat_to_mat3(q0));
        worst = fmax(worst, m3_dist(hil_quat_to_mat3(q), R_ref));
        worst = fmax(worst, q.w < 0.0 ? INFINITY : 0.0);
        /* the axis in I is left unchanged by the motion */
        hil_vec3_t axis_B0 = hil_m3_tmul_v(hil_quat_to_mat3(q0), axis);
        worst = fmax(worst, v3_dist(hil_quat_rotate(q, axis_B0), axis));
    }
    ck_assert_msg(worst < 1e-12, "worst %g", worst);
    /* a rate in I is not a body rate: with q0 = 90 deg about z, omega_I along x
     * turns the body about its own -y axis */
    hil_quat_t q0 = hil_quat_from_axis_angle(hil_v3(0, 0, 1), PI / 2);
    hil_quat_t q1 = hil_quat_integrate_I(q0, hil_v3(0.1, 0, 0), 1.0);
    hil_quat_t body = hil_quat_mul(hil_quat_conj(q0), q1); /* q_B0B1 */
    hil_vec3_t rho;
    double chi;
    hil_quat_to_axis_angle(body, &rho, &chi);
    ck_assert_double_eq_tol(chi, 0.1, 1e-14);
    ck_assert_msg(v3_dist(rho, hil_v3(0, -1, 0)) < 1e-14, "(%g %g %g)", rho.x, rho.y, rho.z);
}
END_TEST

/* ---- transforms ------------------------------------------------------------------- */

static hil_xform_t rnd_xform(void) { return hil_xform(hil_quat_to_mat3(rnd_quat()), rnd_v3(10.0)); }

START_TEST(xform_compose_inverse)
{
    rng_seed(11);
    double worst = 0.0;
    for (int i = 0; i < N_SAMPLES; i++) {
        hil_xform_t T_AB = rnd_xform(), T_BC = rnd_xform();
        hil_vec3_t x_C = rnd_v3(10.0);
        /* T_AC x_C == T_AB (T_BC x_C) */
        hil_xform_t T_AC = hil_xform_mul(T_AB, T_BC);
        worst = fmax(worst, v3_dist(hil_xform_apply(T_AC, x_C), hil_xform_apply(T_AB, hil_xform_apply(T_BC, x_C))));
        /* inverse undoes apply, both sides; T T^-1 is the identity */
        hil_xform_t T_BA = hil_xform_inverse(T_AB);
        worst = fmax(worst, v3_dist(hil_xform_apply(T_BA, hil_xform_apply(T_AB, x_C)), x_C));
        worst = fmax(worst, v3_dist(hil_xform_apply(T_AB, hil_xform_apply(T_BA, x_C)), x_C));
        hil_xform_t I = hil_xform_mul(T_AB, T_BA);
        worst = fmax(worst, m3_dist(I.R, hil_m3_identity()) + hil_v3_norm(I.p));
        /* (T_AB T_BC)^-1 == T_BC^-1 T_AB^-1 */
        hil_xform_t L = hil_xform_inverse(T_AC), Rr = hil_xform_mul(hil_xform_inverse(T_BC), T_BA);
        worst = fmax(worst, m3_dist(L.R, Rr.R) + v3_dist(L.p, Rr.p));
    }
    ck_assert_msg(worst < 1e-12, "worst %g", worst);
    hil_xform_t I = hil_xform_identity();
    hil_vec3_t x = hil_v3(1, 2, 3);
    ck_assert(v3_dist(hil_xform_apply(I, x), x) == 0.0);
    /* a known case: B rotated 90 deg about z and moved by (1, 0, 0) */
    hil_xform_t T = hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(hil_v3(0, 0, 1), PI / 2)), hil_v3(1, 0, 0));
    ck_assert(v3_dist(hil_xform_apply(T, hil_v3(1, 0, 0)), hil_v3(1, 1, 0)) < 1e-15);
}
END_TEST

static Suite *math_suite(void)
{
    Suite *s = suite_create("math");
    TCase *tc = tcase_create("vec_mat");
    tcase_add_test(tc, vec_basics);
    tcase_add_test(tc, mat_basics);
    suite_add_tcase(s, tc);

    tc = tcase_create("quat");
    tcase_add_test(tc, quat_normalize_sign);
    tcase_add_test(tc, quat_mul_is_matrix_product);
    tcase_add_test(tc, quat_rotate_is_matrix);
    tcase_add_test(tc, mat3_quat_roundtrip);
    tcase_add_test(tc, axis_angle_eq29);
    tcase_add_test(tc, exp_log_roundtrip);
    tcase_add_test(tc, angle_between);
    tcase_add_test(tc, integrate_constant_rate);
    suite_add_tcase(s, tc);

    tc = tcase_create("xform");
    tcase_add_test(tc, xform_compose_inverse);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(math_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
