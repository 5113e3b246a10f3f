/* Robot kinematics of the rig (rig/rig_kin.c): FK against an independent
 * joint-by-joint chain, all IK solutions reproduce the pose by FK to 1e-9
 * for 10,000 random reachable poses, the generating configuration is among
 * them, unreachable poses are refused, the nearest solution follows a
 * continuous path. No LCM. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/testrand.h"

static rig_robot_t kr16(void)
{
    rig_robot_t r = {.a1 = 0.26, .a2 = -0.035, .c1 = 0.675, .c2 = 0.68, .c3 = 0.67, .c4 = 0.115};
    const double lo[6] = {-3.2289, -1.1345, -2.2689, -6.1087, -2.2689, -6.1087};
    const double hi[6] = {3.2289, 2.1817, 2.6878, 6.1087, 2.2689, 6.1087};
    for (int j = 0; j < 6; j++) {
        r.q_min[j] = lo[j];
        r.q_max[j] = hi[j];
        r.qd_max[j] = 3.0;
        r.qdd_max[j] = 5.0;
    }
    return r;
}

/* uniform in [lo, hi] */
static double urange(double lo, double hi) { return lo + (rnd() + 1.0) * 0.5 * (hi - lo); }

static void random_q(const rig_robot_t *r, double q[6])
{
    for (int j = 0; j < 6; j++)
        q[j] = urange(r->q_min[j], r->q_max[j]);
}

/* Independent FK: joint frames chained with axis-angle quaternions and the
 * link vectors of each joint frame (no Euler formulas shared with rig_fk). */
static hil_xform_t chain_fk(const rig_robot_t *r, const double q[6])
{
    const hil_vec3_t axis[6] = {{0, 0, 1}, {0, 1, 0}, {0, 1, 0}, {0, 0, 1}, {0, 1, 0}, {0, 0, 1}};
    const hil_vec3_t link[7] = {{0, 0, 0}, {r->a1, 0, r->c1}, {0, 0, r->c2}, {r->a2, 0, r->c3},
                                {0, 0, 0}, {0, 0, 0},         {0, 0, r->c4}};
    hil_quat_t qa = hil_quat_identity();
    hil_vec3_t p = hil_v3_zero();
    for (int j = 0; j < 6; j++) {
        p = hil_v3_add(p, hil_quat_rotate(qa, link[j]));
        qa = hil_quat_mul(qa, hil_quat_from_axis_angle(axis[j], q[j]));
    }
    p = hil_v3_add(p, hil_quat_rotate(qa, link[6]));
    return hil_xform(hil_quat_to_mat3(qa), p);
}

static double pose_err(hil_xform_t A, hil_xform_t B)
{
    return fmax(hil_v3_norm(hil_v3_sub(A.p, B.p)), hil_m3_norm(hil_m3_sub(A.R, B.R)));
}

START_TEST(test_fk_vs_chain)
{
    rig_robot_t r = kr16();
    rng_seed(11);
    double worst = 0.0;
    for (int i = 0; i < 20000; i++) {
        double q[6];
        random_q(&r, q);
        worst = fmax(worst, pose_err(rig_fk(&r, q), chain_fk(&r, q)));
        hil_vec3_t pts[RIG_NPTS];
        rig_fk_points(&r, q, pts);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(pts[4], chain_fk(&r, q).p)), 1e-12);
        /* the wrist centre is c4 behind the flange along z_F */
        hil_xform_t T = rig_fk(&r, q);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(pts[3], hil_v3_axpy(T.p, -r.c4, hil_m3_col(T.R, 2)))), 1e-12);
    }
    printf("rig_kin fk_vs_chain_max %.3e\n", worst);
    ck_assert_double_le(worst, 1e-12);
}
END_TEST

START_TEST(test_ik_all_solutions)
{
    rig_robot_t r = kr16();
    rng_seed(12);
    double worst = 0.0;
    long nsol = 0;
    int n_eight = 0;
    for (int i = 0; i < 10000; i++) {
        double q[6], ref[6], sol[RIG_NSOL][6];
        random_q(&r, q);
        random_q(&r, ref);
        hil_xform_t T = rig_fk(&r, q);
        int n = rig_ik_all(&r, T, ref, sol);
        ck_assert_int_ge(n, 1);
        ck_assert_int_le(n, RIG_NSOL);
        n_eight += n == 8;
        nsol += n;
        int found = 0;
        for (int k = 0; k < n; k++) {
            double e = pose_err(rig_fk(&r, sol[k]), T);
            worst = fmax(worst, e);
            ck_assert_double_le(e, 1e-9);
            /* nearest q_ref by whole turns */
            for (int j = 0; j < 6; j++)
                ck_assert_double_le(fabs(sol[k][j] - ref[j]), M_PI + 1e-9);
            double dmax = 0.0;
            for (int j = 0; j < 6; j++)
                dmax = fmax(dmax, fabs(remainder(sol[k][j] - q[j], 2.0 * M_PI)));
            found |= dmax < 1e-6;
        }
        ck_assert_msg(found, "pose %d: the generating configuration is not among the %d solutions", i, n);
        /* solutions are distinct branches */
        for (int a = 0; a < n; a++)
            for (int b = a + 1; b < n; b++) {
                double d = 0.0;
                for (int j = 0; j < 6; j++)
                    d = fmax(d, fabs(remainder(sol[a][j] - sol[b][j], 2.0 * M_PI)));
                ck_assert_double_gt(d, 1e-9);
            }
        /* the nearest within limits, seeded at q itself, is q */
        double qn[6];
        ck_assert_int_eq(rig_ik_nearest(&r, T, q, qn), RIG_OK);
        for (int j = 0; j < 6; j++)
            ck_assert_double_le(fabs(qn[j] - q[j]), 1e-6);
    }
    printf("rig_kin ik_10000 max_fk_err %.3e mean_solutions %.2f with_8 %d\n", worst, (double)nsol / 10000.0, n_eight);
    ck_assert_int_gt(n_eight, 5000);
}
END_TEST

START_TEST(test_ik_unreachable)
{
    rig_robot_t r = kr16();
    rng_seed(13);
    double k = hypot(r.a2, r.c3);
    for (int i = 0; i < 10000; i++) {
        /* wrist centre beyond the longest stretch from either shoulder position */
        hil_vec3_t dir = hil_v3_normalize(hil_v3(rnd(), rnd(), rnd()));
        double reach = r.c2 + k + hypot(r.a1, r.c1) + urange(0.001, 2.0);
        hil_vec3_t w = hil_v3_scale(dir, reach);
        hil_quat_t qa = hil_quat_normalize(hil_quat(rnd(), rnd(), rnd(), rnd()));
        hil_mat3_t R = hil_quat_to_mat3(qa);
        hil_xform_t T = hil_xform(R, hil_v3_axpy(w, r.c4, hil_m3_col(R, 2)));
        double ref[6] = {0}, sol[RIG_NSOL][6], qn[6];
        ck_assert_int_eq(rig_ik_all(&r, T, ref, sol), 0);
        ck_assert_int_eq(rig_ik_nearest(&r, T, ref, qn), RIG_EUNREACHABLE);
    }
    /* reachable only beyond the limits: q5 = 2.5 rad (limit 2.27) with q1..q3
     * such that the other branches are out of limits too is not generic, so
     * check the contract instead: whatever rig_ik_nearest returns is within
     * the limits, else RIG_ELIMITS */
    int n_lim = 0;
    for (int i = 0; i < 5000; i++) {
        double q[6], qn[6];
        random_q(&r, q);
        q[4] = urange(2.3, 3.1) * (rnd() > 0 ? 1 : -1);
        q[1] = urange(1.9, 2.18);
        int rc = rig_ik_nearest(&r, rig_fk(&r, q), q, qn);
        if (rc == RIG_OK)
            ck_assert(rig_within_limits(&r, qn, 0.0));
        else {
            ck_assert_int_eq(rc, RIG_ELIMITS);
            n_lim++;
        }
    }
    printf("rig_kin beyond_limits_refused %d of 5000\n", n_lim);
    ck_assert_int_gt(n_lim, 0);
}
END_TEST

START_TEST(test_ik_continuity)
{
    rig_robot_t r = kr16();
    rng_seed(14);
    for (int path = 0; path < 200; path++) {
        double q0[6], amp[6], ph[6], q[6], prev[6];
        for (int j = 0; j < 6; j++) {
            double mid = 0.5 * (r.q_min[j] + r.q_max[j]), half = 0.25 * (r.q_max[j] - r.q_min[j]);
            q0[j] = mid + 0.5 * half * rnd();
            amp[j] = 0.4 * half * fabs(rnd());
            ph[j] = M_PI * rnd();
        }
        /* away from the singularities: wrist (q5 = 0), elbow stretched (q3 = -atan2(a2, c3)) */
        q0[4] = 0.6 + 0.6 * fabs(rnd());
        amp[4] = 0.2;
        q0[2] = 1.0 + 0.4 * rnd();
        amp[2] = 0.3 * fabs(rnd());
        for (int j = 0; j < 6; j++)
            prev[j] = q0[j] + amp[j] * sin(ph[j]);
        for (int k = 1; k <= 400; k++) {
            double t = k / 400.0;
            for (int j = 0; j < 6; j++)
                q[j] = q0[j] + amp[j] * sin(2.0 * M_PI * t + ph[j]);
            if (!rig_within_limits(&r, q, 0.0))
                break;
            double qn[6];
            ck_assert_int_eq(rig_ik_nearest(&r, rig_fk(&r, q), prev, qn), RIG_OK);
            for (int j = 0; j < 6; j++)
                ck_assert_msg(fabs(qn[j] - q[j]) <= 1e-6, "path %d step %d joint %d: %.6f vs %.6f", path, k, j + 1,
                              qn[j], q[j]);
            memcpy(prev, qn, sizeof prev);
        }
    }
}
END_TEST

START_TEST(test_wrist_singular)
{
    rig_robot_t r = kr16();
    rng_seed(15);
    for (int i = 0; i < 2000; i++) {
        double q[6], ref[6], sol[RIG_NSOL][6];
        random_q(&r, q);
        q[4] = 0.0;
        random_q(&r, ref);
        hil_xform_t T = rig_fk(&r, q);
        int n = rig_ik_all(&r, T, ref, sol);
        ck_assert_int_ge(n, 1);
        for (int k = 0; k < n; k++)
            ck_assert_double_le(pose_err(rig_fk(&r, sol[k]), T), 1e-9);
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_kin");
    TCase *tc = tcase_create("kin");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_fk_vs_chain);
    tcase_add_test(tc, test_ik_all_solutions);
    tcase_add_test(tc, test_ik_unreachable);
    tcase_add_test(tc, test_ik_continuity);
    tcase_add_test(tc, test_wrist_singular);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf == 0 ? 0 : 1;
}
