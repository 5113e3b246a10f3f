/* The covariance floor of a camera pose (issue 20: a CAMERA_POSE with a
 * tiny covariance must not outweigh the camera's own model;
 * camera/pose_floor.h, estimator/est_plaus.h, docs/CONTROLLER.md "Pose
 * plausibility"):
 *  - genuine frames: 400 seeded random views of config/camera/bundle.ini
 *    (0.2 to 1.6 m, tilted up to 55 deg, offset in the field of view),
 *    the tags whose corners are all in the image detected, each dropped
 *    with probability 0.3 (occlusion), corner noise 0 (noise-free: the
 *    camera's own floor) or 0.01 to 0.5 px; the pose and its covariance
 *    from the camera's own solver (camera_pose_estimate()): the smallest
 *    eigenvalue of cov A is never below 1 (the theory's bound, to 1e-6),
 *    and no frame is refused (est_plaus_check() with the floor on);
 *  - forged covariances at the same poses, cov = G Q D Q^T G^T (G G^T =
 *    A^-1, Q a random rotation, D one entry f in 1e-12..0.45, the others
 *    f..100): camera_pose_cov_ratio() gives f back (two computations of
 *    one number) and est_plaus_check() refuses every one as
 *    EST_PLAUS_COV_FLOOR; with every entry of D at 0.55 or more none is;
 *  - a NaN covariance is nonfinite, one that is not positive definite is
 *    below the floor; hil-controller counts the floor as its own reason
 *    (CTL_IN_COV_FLOOR -> HIL_REJECT_COV_FLOOR "cov_floor"), a genuine
 *    frame goes through ctl_set_camera_in(). */
#include <check.h>
#include <math.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/pose_floor.h"
#include "common/hil_chol.h"
#include "common/hil_config.h"
#include "common/hil_node.h"
#include "controller/controller.h"
#include "controller/controller_app.h"
#include "estimator/est_plaus.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

#define NVIEW 400

typedef struct fix {
    camera_intrinsics_t K;
    camera_pose_cfg_t pose_cfg;
    est_plaus_cfg_t pc;
} fix_t;

static void load(fix_t *f)
{
    GError *err = NULL;
    g_autofree char *cp = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    g_autofree char *bp = g_build_filename(tp_root(), "config/camera/bundle.ini", NULL);
    ck_assert_msg(est_plaus_cfg_load(cp, bp, &f->pc, &err) == 0, "%s", err ? err->message : "?");
    f->K = f->pc.K;
    hil_config_t *c = hil_config_load(cp, &err);
    ck_assert_ptr_nonnull(c);
    ck_assert_int_eq(camera_pose_cfg_load(c, &f->pose_cfg, &err), 0);
    hil_config_destroy(c);
    ck_assert_int_eq(f->pc.cov_floor, 1);
    ck_assert_int_gt(f->pc.n_ids, 0);
}

static double gauss(void)
{
    double u = 0.5 * (rnd() + 1.0) + 1e-300, v = 0.5 * (rnd() + 1.0);
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

/* A random view: the bundle at distance d along a direction within the
 * field of view, tilted. */
static hil_xform_t random_view(const camera_intrinsics_t *K)
{
    double d = 0.2 + 1.4 * 0.5 * (rnd() + 1.0);
    double ax = 0.35 * rnd() * K->width / K->fx, ay = 0.35 * rnd() * K->height / K->fy;
    hil_vec3_t axis = hil_v3(gauss(), gauss(), 0.3 * gauss());
    double tilt = (55.0 * M_PI / 180.0) * 0.5 * (rnd() + 1.0);
    hil_vec3_t phi = hil_v3_scale(axis, tilt / fmax(hil_v3_norm(axis), 1e-9));
    return hil_xform(hil_quat_to_mat3(hil_quat_exp(phi)), hil_v3(ax * d, ay * d, d));
}

/* The camera's frame at T: detections of every tag wholly in the image
 * (each dropped with probability 0.3, one kept), noise sigma_px; the
 * camera's solver's pose. 0 when no tag is seen. */
static int camera_frame(const fix_t *f, hil_xform_t T, double sigma_px, camera_pose_t *out)
{
    const camera_bundle_t *b = &f->pc.bundle;
    camera_detection_t det[CAMERA_MAX_TAGS];
    int n = 0;
    for (int t = 0; t < b->n; t++) {
        camera_detection_t d = {.id = b->tag[t].id, .margin = 100};
        int in = 1;
        for (int j = 0; j < 4 && in; j++) {
            in = camera_project(&f->K, hil_xform_apply(T, camera_tag_corner_M(&b->tag[t], j)), &d.c[j][0],
                                &d.c[j][1]) == 0 &&
                 d.c[j][0] > 2 && d.c[j][0] < f->K.width - 3 && d.c[j][1] > 2 && d.c[j][1] < f->K.height - 3;
            d.c[j][0] += sigma_px * gauss();
            d.c[j][1] += sigma_px * gauss();
        }
        if (in)
            det[n++] = d;
    }
    if (n == 0)
        return 0;
    int kept = 0;
    for (int i = 0; i < n; i++)
        if (i == n - 1 && kept == 0 ? 1 : rnd() > -0.4)
            det[kept++] = det[i];
    camera_undistort_detections(&f->K, det, kept);
    camera_pose_estimate(&f->K, b, &f->pose_cfg, det, kept, &T, out);
    return out->n_tags > 0;
}

/* A^-1 = G G^T (Cholesky of the inverse of the floor's information). */
static void floor_factor(const fix_t *f, hil_xform_t T, double *G)
{
    double A[36];
    ck_assert_int_gt(camera_pose_info_max(&f->K, &f->pc.bundle, T, A), 0);
    ck_assert_int_eq(hil_chol_factor(6, A), 0);
    double Ai[36];
    for (int c = 0; c < 6; c++) {
        double e[6] = {0};
        e[c] = 1.0;
        hil_chol_solve(6, A, e);
        for (int r = 0; r < 6; r++)
            Ai[r * 6 + c] = e[r];
    }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < r; c++)
            Ai[r * 6 + c] = Ai[c * 6 + r] = 0.5 * (Ai[r * 6 + c] + Ai[c * 6 + r]);
    ck_assert_int_eq(hil_chol_factor(6, Ai), 0);
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++)
            G[r * 6 + c] = c <= r ? Ai[r * 6 + c] : 0.0;
}

/* cov = G Q D Q^T G^T, Q a random rotation (Gram-Schmidt of a Gaussian). */
static void forged_cov(const double *G, const double *D, double *cov)
{
    double Q[36];
    for (int k = 0; k < 36; k++)
        Q[k] = gauss();
    for (int c = 0; c < 6; c++) {
        for (int p = 0; p < c; p++) {
            double dot = 0;
            for (int r = 0; r < 6; r++)
                dot += Q[r * 6 + c] * Q[r * 6 + p];
            for (int r = 0; r < 6; r++)
                Q[r * 6 + c] -= dot * Q[r * 6 + p];
        }
        double nn = 0;
        for (int r = 0; r < 6; r++)
            nn += Q[r * 6 + c] * Q[r * 6 + c];
        for (int r = 0; r < 6; r++)
            Q[r * 6 + c] /= sqrt(nn);
    }
    double GQ[36], M[36];
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            double s = 0;
            for (int k = 0; k < 6; k++)
                s += G[r * 6 + k] * Q[k * 6 + c];
            GQ[r * 6 + c] = s;
        }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            double s = 0;
            for (int k = 0; k < 6; k++)
                s += GQ[r * 6 + k] * D[k] * GQ[c * 6 + k];
            M[r * 6 + c] = s;
        }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++)
            cov[r * 6 + c] = 0.5 * (M[r * 6 + c] + M[c * 6 + r]);
}

static est_plaus_result_t check_cov(const est_plaus_t *pl, hil_xform_t T, const double *cov)
{
    est_plaus_pose_t in = {
        .utime = 1000000, .p_CM = T.p, .q_CM = hil_mat3_to_quat(T.R), .cov = cov, .exposure_s = 0.004};
    return est_plaus_check(pl, &in, 0, 0, 0, NULL);
}

START_TEST(genuine_never_below_forged_always)
{
    fix_t f;
    load(&f);
    est_plaus_t pl;
    est_plaus_init(&pl, &f.pc);
    rng_seed(2020);
    int n_frames = 0, n_noisefree = 0, n_forged = 0;
    double worst = INFINITY;
    for (int k = 0; k < NVIEW; k++) {
        hil_xform_t T = random_view(&f.K);
        double sigma = k % 4 == 0 ? 0.0 : exp(log(0.01) + (log(0.5) - log(0.01)) * 0.5 * (rnd() + 1.0));
        camera_pose_t cp;
        if (!camera_frame(&f, T, sigma, &cp))
            continue;
        n_frames++;
        n_noisefree += sigma == 0.0;
        double ratio = camera_pose_cov_ratio(&f.K, &f.pc.bundle, cp.T_CM, cp.cov);
        worst = fmin(worst, ratio);
        ck_assert_msg(ratio >= 1.0 - 1e-6, "view %d (%d tags, %.2f px): ratio %.9f", k, cp.n_tags, sigma, ratio);
        ck_assert_int_eq(check_cov(&pl, cp.T_CM, cp.cov), EST_PLAUS_OK);

        /* forged at the camera's own pose: one direction below the floor by f */
        double G[36], D[6], cov[36];
        floor_factor(&f, cp.T_CM, G);
        double fl = exp(log(1e-12) + (log(0.45) - log(1e-12)) * 0.5 * (rnd() + 1.0));
        int low = (int)(6 * 0.5 * (rnd() + 1.0)) % 6;
        for (int i = 0; i < 6; i++)
            D[i] = i == low ? fl : fl + (100.0 - fl) * 0.5 * (rnd() + 1.0);
        forged_cov(G, D, cov);
        double got = camera_pose_cov_ratio(&f.K, &f.pc.bundle, cp.T_CM, cov);
        ck_assert_msg(fabs(got - fl) <= 1e-6 * fmax(fl, 1e-3) + 1e-9, "view %d: f %.3g, ratio %.6g", k, fl, got);
        ck_assert_int_eq(check_cov(&pl, cp.T_CM, cov), EST_PLAUS_COV_FLOOR);
        n_forged++;
        /* at or above the floor in every direction: not refused (the floor is not over-eager) */
        for (int i = 0; i < 6; i++)
            D[i] = 0.55 + 100.0 * 0.5 * (rnd() + 1.0);
        forged_cov(G, D, cov);
        ck_assert_int_eq(check_cov(&pl, cp.T_CM, cov), EST_PLAUS_OK);
    }
    printf("covfloor: %d genuine frames (%d noise-free), smallest eigenvalue of cov A %.6f; %d forged refused\n",
           n_frames, n_noisefree, worst, n_forged);
    ck_assert_int_ge(n_frames, NVIEW / 2);
    ck_assert_int_ge(n_noisefree, NVIEW / 10);
    /* noise-free frames with the whole bundle in view sit on the floor itself */
    ck_assert_double_lt(worst, 1.5);
}
END_TEST

START_TEST(bad_covariances_and_the_controller)
{
    fix_t f;
    load(&f);
    est_plaus_t pl;
    est_plaus_init(&pl, &f.pc);
    rng_seed(7);
    hil_xform_t T = hil_xform(hil_m3_identity(), hil_v3(0.02, -0.01, 0.6));
    camera_pose_t cp;
    ck_assert(camera_frame(&f, T, 0.1, &cp));
    double cov[36];
    memcpy(cov, cp.cov, sizeof cov);
    ck_assert_int_eq(check_cov(&pl, cp.T_CM, cov), EST_PLAUS_OK);
    cov[7] = NAN;
    ck_assert_int_eq(check_cov(&pl, cp.T_CM, cov), EST_PLAUS_NONFINITE);
    memcpy(cov, cp.cov, sizeof cov);
    cov[1] = cov[6] = 2.0 * sqrt(cov[0] * cov[7]); /* a correlation of 2: not positive definite */
    ck_assert_int_eq(check_cov(&pl, cp.T_CM, cov), EST_PLAUS_COV_FLOOR);
    double tiny[36] = {0};
    for (int i = 0; i < 6; i++)
        tiny[i * 6 + i] = 1e-12;
    ck_assert_int_eq(check_cov(&pl, cp.T_CM, tiny), EST_PLAUS_COV_FLOOR);
    /* off: nothing refused for its covariance */
    est_plaus_cfg_t off = f.pc;
    off.cov_floor = 0;
    est_plaus_t pl_off;
    est_plaus_init(&pl_off, &off);
    ck_assert_int_eq(check_cov(&pl_off, cp.T_CM, tiny), EST_PLAUS_OK);

    /* hil-controller: its own reason, counted as cov_floor */
    hil_robot_t robot;
    ctl_config_t c;
    ctl_frames_t fr;
    ctl_scenario_t scn;
    GError *err = NULL;
    g_autofree char *rp = g_build_filename(tp_root(), "config/robot/table1.ini", NULL);
    g_autofree char *ccp = g_build_filename(tp_root(), "config/controller.ini", NULL);
    g_autofree char *fp = g_build_filename(tp_root(), "config/frames.ini", NULL);
    g_autofree char *sp = g_build_filename(tp_root(), "config/scenario/paper.ini", NULL);
    ck_assert_int_eq(hil_robot_load(rp, &robot, &err), 0);
    hil_config_t *cfg = hil_config_load(ccp, &err);
    ck_assert_int_eq(ctl_config_load(cfg, &robot, &c, &err), 0);
    hil_config_destroy(cfg);
    ck_assert_int_eq(ctl_frames_load(fp, &fr, &err), 0);
    ck_assert_int_eq(ctl_scenario_load(sp, &scn, &err), 0);
    ctl_t *ctl = ctl_create(&robot, &c, &fr, scn.m0_nom, scn.b0_nom_B, scn.v_t_I);
    ck_assert_ptr_nonnull(ctl);
    ctl_plaus_configure(ctl, &f.pc);
    int32_t ids[CAMERA_MAX_DETECTIONS];
    for (int i = 0; i < cp.n_tags; i++)
        ids[i] = cp.tag_ids[i];
    ctl_camera_in_t in = {.utime = 1000000,
                          .ok = 1,
                          .p_CM = cp.T_CM.p,
                          .q_CM = hil_mat3_to_quat(cp.T_CM.R),
                          .cov = tiny,
                          .exposure_s = 0.004,
                          .n_tags = cp.n_tags,
                          .tag_ids = ids};
    ctl_input_t r = ctl_set_camera_in(ctl, 1000000, &in);
    ck_assert_int_eq(r, CTL_IN_COV_FLOOR);
    ck_assert_int_eq(controller_app_check_input(r), HIL_REJECT_COV_FLOOR);
    ck_assert_str_eq(hil_reject_name(HIL_REJECT_COV_FLOOR), "cov_floor");
    in.cov = cp.cov;
    ck_assert_int_eq(ctl_set_camera_in(ctl, 1000000, &in), CTL_IN_OK);
    ctl_destroy(ctl);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("covfloor");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, genuine_never_below_forged_always);
    tcase_add_test(tc, bad_covariances_and_the_controller);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
