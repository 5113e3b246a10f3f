/* hil-calibrate (camera/calib.h, calib/calib_tool.h), on images rendered
 * with a known truth that differs from the nominal camera:
 *  - intrinsics: over seeded true cameras (fx, fy off by up to 0.5 %, the
 *    principal point by up to 3 px, other distortion) cv::calibrateCamera,
 *    started from the nominal, recovers fx and fy within 0.1 %, the
 *    principal point within 0.5 px, with a reprojection RMS below 0.2 px;
 *    the written file reads back through hil-camera's loader with the
 *    values printed;
 *  - the stated standard deviations cover the errors: error / sigma over
 *    every parameter of every draw, no |z| > 4, RMS z in [0.3, 2];
 *  - hand-eye: seeded true mounts (5 mm, 1 deg off the nominal), flange
 *    poses reported with a robot's repeatability, the lab's
 *    order (the camera calibrated first, its result measuring the target's
 *    poses): the mount within 0.5 mm and 0.05 deg, the frames file written
 *    reads back through hil_frames_load();
 *  - the real-image path: images saved by one run and read back from the
 *    directory (and the flange poses file) give the same result;
 *  - bad input gets one clear line; the executable: --help, its exit
 *    statuses, and a run from the repository writing a file hil-camera
 *    loads. */
#include <check.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/calib_tool.h"
#include "camera/camera_app.h"
#include "camera/lsan_mesa.h"
#include "common/hil_frames.h"
#include "common/hil_proc.h"
#include "tests/testproc.h"
#include "tests/testrand.h"
#include "tests/testscale.h"

#define N_DRAWS 6
#define N_VIEWS 20
#define N_STATIONS 16

static char *tmpdir;

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static char *path_in_root(const char *rel) { return g_build_filename(root(), rel, NULL); }
static char *tmp(const char *name) { return g_build_filename(tmpdir, name, NULL); }

static camera_calib_opts_t base_opts(void)
{
    static char *camera, *target, *frames, *rig;
    if (!camera) {
        camera = path_in_root("config/camera/camera.ini");
        target = path_in_root("config/camera/calib_target.ini");
        frames = path_in_root("config/frames.ini");
        rig = path_in_root("config/rig/rig.ini");
    }
    return (camera_calib_opts_t){.camera = camera,
                                 .target = target,
                                 .frames = frames,
                                 .rig = rig,
                                 .views = N_VIEWS,
                                 .seed = 1,
                                 .method = CAMERA_HAND_EYE_PARK};
}

/* hil-camera's loader of a camera config (camera_config_load() and [output]). */
static int read_all(hil_config_t *c, void *out, GError **err)
{
    camera_app_t *a = out;
    return camera_config_load(c, &a->K, &a->sensor, &a->scene, &a->det_cfg, &a->pose_cfg, err) ||
                   camera_app_output_load(c, a, err) || camera_source_cfg_load(c, &a->source, err)
               ? -1
               : 0;
}

static int check_camera(const char *path, GError **err)
{
    camera_app_t *a = g_new0(camera_app_t, 1);
    int rc = hil_proc_read_config(path, read_all, a, err);
    g_free(a);
    return rc;
}

static FILE *quiet(void) { return fopen("/dev/null", "w"); }

/* The nominal camera with seeded true intrinsics, written to path. */
static camera_intrinsics_t write_truth(const char *path, int draw)
{
    rng_seed(1000 + (uint64_t)draw);
    camera_intrinsics_t K = {1280, 960, 1000, 1000, 639.5, 479.5, -0.05, 0.01, 0.0005, -0.0003};
    K.fx *= 1 + 0.005 * rnd();
    K.fy *= 1 + 0.005 * rnd();
    K.cx += 3 * rnd();
    K.cy += 3 * rnd();
    K.k1 += 0.03 * rnd();
    K.k2 += 0.01 * rnd();
    K.p1 += 0.0005 * rnd();
    K.p2 += 0.0005 * rnd();
    const char *what;
    ck_assert_int_eq(camera_intrinsics_check(&K, &what), 0);
    gchar *text = NULL;
    g_autofree char *nominal = path_in_root("config/camera/camera.ini");
    ck_assert(g_file_get_contents(nominal, &text, NULL, NULL));
    const char *keys[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
    const double v[] = {K.fx, K.fy, K.cx, K.cy, K.k1, K.k2, K.p1, K.p2};
    char buf[8][40];
    const char *vals[8];
    for (int k = 0; k < 8; k++) {
        g_ascii_formatd(buf[k], sizeof buf[k], "%.17g", v[k]);
        vals[k] = buf[k];
    }
    GError *err = NULL;
    gchar *t = camera_calib_rewrite_ini(text, "camera", keys, vals, NULL, "# the truth of the test", 8, &err);
    ck_assert_msg(t != NULL, "%s", err ? err->message : "");
    ck_assert(g_file_set_contents(path, t, -1, NULL));
    g_free(t);
    g_free(text);
    return K;
}

static double param_of(const camera_intrinsics_t *K, int k)
{
    const double v[] = {K->fx, K->fy, K->cx, K->cy, K->k1, K->k2, K->p1, K->p2};
    return v[k];
}

/* One seeded truth calibrated: its outcome (the checks of the draw made). */
static camera_calib_outcome_t calibrate_draw(int draw, const char *out_path, const char *truth_path)
{
    camera_intrinsics_t Kt = write_truth(truth_path, draw);
    camera_calib_opts_t o = base_opts();
    o.truth = truth_path;
    o.out = out_path;
    o.seed = draw + 1;
    camera_calib_outcome_t res;
    GError *err = NULL;
    FILE *f = quiet();
    ck_assert_msg(camera_calib_run(CAMERA_CALIB_INTRINSICS, &o, f, &res, &err) == 0, "%s", err ? err->message : "");
    fclose(f);
    ck_assert(res.have_truth);
    for (int k = 0; k < CAMERA_CALIB_NPARAM; k++) /* the truth written is the truth rendered */
        ck_assert_double_eq_tol(param_of(&res.K_true, k), param_of(&Kt, k), 1e-12 * fmax(1, fabs(param_of(&Kt, k))));
    return res;
}

START_TEST(test_intrinsics_recovered_and_sigma_covers)
{
    double zz = 0, zmax = 0;
    int nz = 0;
    for (int d = 0; d < t_draws(N_DRAWS); d++) { /* tests/testscale.h */
        g_autofree char *out = tmp("cam_out.ini"), *truth = tmp("cam_truth.ini");
        camera_calib_outcome_t r = calibrate_draw(d, out, truth);
        const camera_intrinsics_t *K = &r.intr.K, *T = &r.K_true;
        printf("draw %d: %d views, %d corners, RMS %.4f px; errors fx %+.4f fy %+.4f cx %+.4f cy %+.4f px; z", d,
               r.n_used, r.intr.n_points, r.intr.rms_px, K->fx - T->fx, K->fy - T->fy, K->cx - T->cx, K->cy - T->cy);
        ck_assert_int_eq(r.n_used, N_VIEWS);
        ck_assert_msg(fabs(K->fx - T->fx) < 1e-3 * T->fx && fabs(K->fy - T->fy) < 1e-3 * T->fy, "draw %d: focal", d);
        ck_assert_msg(fabs(K->cx - T->cx) < 0.5 && fabs(K->cy - T->cy) < 0.5, "draw %d: principal point", d);
        ck_assert_msg(r.intr.rms_px < 0.2, "draw %d: RMS %g px", d, r.intr.rms_px);
        for (int k = 0; k < CAMERA_CALIB_NPARAM; k++) {
            ck_assert(r.intr.sigma[k] > 0);
            double z = (r.intr.param[k] - param_of(T, k)) / r.intr.sigma[k];
            printf(" %+.2f", z);
            zz += z * z;
            zmax = fmax(zmax, fabs(z));
            nz++;
        }
        printf("\n");
        /* the file written reads back with hil-camera's loader, with the values printed */
        GError *err = NULL;
        ck_assert_msg(check_camera(out, &err) == 0, "%s", err ? err->message : "");
        hil_config_t *c = hil_config_load(out, NULL);
        ck_assert(c != NULL);
        camera_intrinsics_t Kr;
        ck_assert_msg(camera_intrinsics_load(c, &Kr, &err) == 0, "%s", err ? err->message : "");
        hil_config_destroy(c);
        for (int k = 0; k < CAMERA_CALIB_NPARAM; k++)
            ck_assert_double_eq_tol(param_of(&Kr, k), r.intr.param[k], (k < 4 ? 1e-8 : 1e-10 * fabs(r.intr.param[k])));
    }
    double rms_z = sqrt(zz / nz);
    printf("error / sigma over %d parameters: RMS %.2f, max |z| %.2f\n", nz, rms_z, zmax);
    if (t_stats()) /* the z statistic over all the draws: the plain pass's */
        ck_assert_msg(zmax < 4 && rms_z > 0.3 && rms_z < 2, "z: RMS %g, max %g", rms_z, zmax);
}
END_TEST

/* A frames file with a seeded true mount: 5 mm and 1 deg off the nominal. */
static hil_xform_t write_true_frames(const char *path, int draw)
{
    hil_frames_t f;
    g_autofree char *nominal = path_in_root("config/frames.ini");
    ck_assert_int_eq(hil_frames_load(nominal, &f, NULL), 0);
    rng_seed(2000 + (uint64_t)draw);
    hil_vec3_t dp = hil_v3_scale(hil_v3_normalize(hil_v3(rnd(), rnd(), rnd())), 0.005);
    hil_vec3_t ax = hil_v3_normalize(hil_v3(rnd(), rnd(), rnd()));
    hil_quat_t q = hil_quat_normalize(hil_quat_mul(f.q_EC, hil_quat_from_axis_angle(ax, M_PI / 180)));
    hil_vec3_t p = hil_v3_add(f.p_EC, dp);
    g_autofree gchar *text =
        g_strdup_printf("[hand_eye]\np_EC = %.17g; %.17g; %.17g\nq_EC = %.17g; %.17g; %.17g; %.17g\n"
                        "[mockup]\np_GM = 0; 0; 0\nq_GM = 0.5; -0.5; -0.5; 0.5\n",
                        p.x, p.y, p.z, q.w, q.x, q.y, q.z);
    ck_assert(g_file_set_contents(path, text, -1, NULL));
    return hil_xform(hil_quat_to_mat3(q), p);
}

START_TEST(test_hand_eye_recovered)
{
    for (int d = 0; d < t_draws(3); d++) {
        /* the lab's order: the intrinsics first, then the mount measured with them */
        g_autofree char *cam = tmp("he_cam.ini"), *truth = tmp("he_truth.ini"), *ft = tmp("he_frames_true.ini"),
                        *out = tmp("he_frames_out.ini");
        calibrate_draw(d, cam, truth);
        hil_xform_t T_true = write_true_frames(ft, d);
        camera_calib_opts_t o = base_opts();
        o.camera = cam;
        o.truth = truth;
        o.truth_frames = ft;
        o.out = out;
        o.views = N_STATIONS;
        o.seed = 10 + d;
        /* the robot reports its flange to about its repeatability (a KR 16's +-0.04 mm, 1 sigma 0.02 mm) */
        o.flange_noise = "0.02,0.005";
        camera_calib_outcome_t r;
        GError *err = NULL;
        FILE *f = quiet();
        ck_assert_msg(camera_calib_run(CAMERA_CALIB_HAND_EYE, &o, f, &r, &err) == 0, "%s", err ? err->message : "");
        fclose(f);
        double dp = hil_v3_norm(hil_v3_sub(r.T_EC.p, T_true.p)) * 1e3;
        double da = hil_quat_angle_between(hil_mat3_to_quat(r.T_EC.R), hil_mat3_to_quat(T_true.R)) * 180 / M_PI;
        printf("hand-eye draw %d: %d stations, error %.4f mm %.5f deg, spread %.4f mm %.5f deg\n", d, r.n_used, dp, da,
               r.spread_m * 1e3, r.spread_rad * 180 / M_PI);
        ck_assert_int_eq(r.n_used, N_STATIONS);
        ck_assert_msg(dp < 0.5 && da < 0.05, "draw %d: %g mm, %g deg", d, dp, da);
        /* the frames file written: hil_frames_load() reads the mount printed */
        hil_frames_t fr;
        ck_assert_msg(hil_frames_load(out, &fr, &err) == 0, "%s", err ? err->message : "");
        hil_xform_t Tw = hil_frames_T_EC(&fr);
        ck_assert(hil_v3_norm(hil_v3_sub(Tw.p, r.T_EC.p)) < 1e-9);
        ck_assert(hil_quat_angle_between(fr.q_EC, hil_mat3_to_quat(r.T_EC.R)) < 1e-9);
    }
}
END_TEST

/* Rendered images saved, then read back from the directory (PNG is lossless):
 * the same corners, the same result. */
START_TEST(test_image_directory_matches_render)
{
    g_autofree char *dir = tmp("imgs"), *truth = tmp("dir_truth.ini"), *ft = tmp("dir_frames.ini");
    write_truth(truth, 7);
    write_true_frames(ft, 7);
    for (int mode = 0; mode < 2; mode++) {
        camera_calib_opts_t o = base_opts();
        o.truth = truth;
        o.truth_frames = ft;
        o.views = 8;
        o.save_images = dir;
        camera_calib_outcome_t a, b;
        GError *err = NULL;
        FILE *f = quiet();
        ck_assert_msg(camera_calib_run((camera_calib_mode_t)mode, &o, f, &a, &err) == 0, "%s", err->message);
        o.truth = o.truth_frames = o.save_images = NULL;
        o.images = dir;
        ck_assert_msg(camera_calib_run((camera_calib_mode_t)mode, &o, f, &b, &err) == 0, "%s", err->message);
        fclose(f);
        ck_assert_int_eq(a.n_used, b.n_used);
        ck_assert(!b.have_truth);
        if (mode == CAMERA_CALIB_INTRINSICS) {
            for (int k = 0; k < CAMERA_CALIB_NPARAM; k++)
                ck_assert_double_eq_tol(a.intr.param[k], b.intr.param[k], 1e-9 * fmax(1, fabs(a.intr.param[k])));
        } else {
            ck_assert(hil_v3_norm(hil_v3_sub(a.T_EC.p, b.T_EC.p)) < 1e-9);
        }
    }
}
END_TEST

/* err's message has want in it (and is one line). */
static void expect_error(camera_calib_mode_t mode, const camera_calib_opts_t *o, const char *want)
{
    GError *err = NULL;
    FILE *f = quiet();
    ck_assert_int_eq(camera_calib_run(mode, o, f, NULL, &err), -1);
    fclose(f);
    ck_assert(err != NULL);
    ck_assert_msg(strstr(err->message, want) && !strchr(err->message, '\n'), "'%s' lacks '%s'", err->message, want);
    g_error_free(err);
}

START_TEST(test_bad_input)
{
    camera_calib_opts_t o = base_opts();
    o.views = 2;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "--views 3..1000");
    o = base_opts();
    o.flange_noise = "0.1";
    expect_error(CAMERA_CALIB_HAND_EYE, &o, "--flange-noise: expected MM,DEG");
    o = base_opts();
    g_autofree char *none = tmp("no-such-dir");
    o.images = none;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "no-such-dir");
    /* a directory without images */
    g_autofree char *empty = tmp("empty");
    g_mkdir_with_parents(empty, 0755);
    o.images = empty;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "no PNG or JPEG");
    /* an image of another size */
    g_autofree char *small = tmp("small"), *img = g_build_filename(small, "a.png", NULL);
    g_mkdir_with_parents(small, 0755);
    uint8_t px[64 * 48] = {0};
    ck_assert_int_eq(camera_image_write(img, px, 64, 48), 0);
    o.images = small;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "is 64x48, the camera's [camera] 1280x960");
    /* a poses file with a bad line: file and line named */
    g_autofree char *poses = g_build_filename(small, "flange_poses.txt", NULL);
    ck_assert(g_file_set_contents(poses, "# comment\na.png 1 2 3 1 0 0\n", -1, NULL));
    expect_error(CAMERA_CALIB_HAND_EYE, &o, "flange_poses.txt:2: expected IMAGE px py pz qw qx qy qz");
    ck_assert(g_file_set_contents(poses, "a.png 1 2 3 0.9 0 0 0\n", -1, NULL));
    expect_error(CAMERA_CALIB_HAND_EYE, &o, "flange_poses.txt:1: expected");
    ck_assert(g_file_set_contents(poses, "b.png 1 2 3 1 0 0 0\n", -1, NULL));
    expect_error(CAMERA_CALIB_HAND_EYE, &o, "flange_poses.txt:1: ");
    /* a camera config the loader refuses: its file and line */
    g_autofree char *badcam = tmp("bad_camera.ini");
    ck_assert(g_file_set_contents(badcam, "[camera]\nwidth = 1280\nheight = 960\nfx = -3\n", -1, NULL));
    o = base_opts();
    o.camera = badcam;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "bad_camera.ini:4: [camera] fx");
    /* a target the bundle loader refuses */
    o = base_opts();
    o.target = badcam;
    expect_error(CAMERA_CALIB_INTRINSICS, &o, "bad_camera.ini");
    /* the rewrite needs the group and every key */
    GError *err = NULL;
    const char *keys[] = {"fx"}, *vals[] = {"1"};
    ck_assert(camera_calib_rewrite_ini("[camera]\nfy = 2\n", "camera", keys, vals, NULL, NULL, 1, &err) == NULL);
    ck_assert(strstr(err->message, "no [camera] fx"));
    g_clear_error(&err);
    gchar *t = camera_calib_rewrite_ini("[a]\nfx = 0\n[camera]\n# hil-calibrate: old\nfx = 2\n", "camera", keys, vals,
                                        NULL, "# new", 1, &err);
    ck_assert_str_eq(t, "[a]\nfx = 0\n[camera]\n# new\nfx = 1\n");
    g_free(t);
}
END_TEST

/* hil-calibrate itself: exit 0 with --help and for a calibration whose file
 * hil-camera's loader reads, 2 for a bad mode or option, 1 for too few
 * usable images (a target no image holds). */
START_TEST(test_executable)
{
    char *dir = tp_dir_new("calibrate");
    g_autofree char *out = g_build_filename(dir, "cam.ini", NULL), *dir_imgs = g_build_filename(dir, "blank", NULL);
    pid_t p = tp_spawnl(dir, "help", "hil-calibrate", "--help", NULL);
    ck_assert_int_eq(tp_wait(p, 30000000, NULL), 0);
    g_autofree char *help = tp_read(dir, "help", "out");
    ck_assert(strstr(help, "intrinsics|hand-eye") && strstr(help, "--truth-frames"));
    p = tp_spawnl(dir, "mode", "hil-calibrate", "bogus", "--camera", "config/camera/camera.ini", NULL);
    ck_assert_int_eq(tp_wait(p, 30000000, NULL), 2);
    g_autofree char *e = tp_read(dir, "mode", "err");
    ck_assert_str_eq(e, "hil-calibrate: expected intrinsics or hand-eye (see --help)\n");
    p = tp_spawnl(dir, "nocam", "hil-calibrate", "intrinsics", NULL);
    ck_assert_int_eq(tp_wait(p, 30000000, NULL), 2);
    /* blank images: no tag anywhere, exit 1 */
    g_mkdir_with_parents(dir_imgs, 0755);
    uint8_t *px = g_malloc0(1280 * 960);
    for (int i = 0; i < 3; i++) {
        g_autofree char *f = g_strdup_printf("%s/b%d.png", dir_imgs, i);
        ck_assert_int_eq(camera_image_write(f, px, 1280, 960), 0);
    }
    g_free(px);
    p = tp_spawnl(dir, "blank", "hil-calibrate", "intrinsics", "--camera", "config/camera/camera.ini", "--images",
                  dir_imgs, NULL);
    ck_assert_int_eq(tp_wait(p, 60000000, NULL), 1);
    /* a real run, from the repository with its defaults */
    const char *const argv[] = {"hil-calibrate", "intrinsics", "--camera", "config/camera/camera.ini", "--views", "8",
                                "--out",         out,          NULL};
    g_autofree char *bin = tp_bin("hil-calibrate");
    const char *const argv_bin[] = {bin, argv[1], argv[2], argv[3], argv[4], argv[5], argv[6], argv[7], NULL};
    p = tp_spawn_argv(dir, "run", argv_bin, tp_root());
    ck_assert_int_eq(tp_wait(p, 120000000, NULL), 0);
    g_autofree char *o = tp_read(dir, "run", "out");
    ck_assert_msg(strstr(o, "hil-calibrate intrinsics: 8 images (rendered, seed 1), 8 used"), "%s", o);
    GError *err = NULL;
    ck_assert_msg(check_camera(out, &err) == 0, "%s", err ? err->message : "");
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    tmpdir = g_dir_make_tmp("test_calibrate-XXXXXX", NULL);
    Suite *s = suite_create("calibrate");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, test_intrinsics_recovered_and_sigma_covers);
    tcase_add_test(tc, test_hand_eye_recovered);
    tcase_add_test(tc, test_image_directory_matches_render);
    tcase_add_test(tc, test_bad_input);
    tcase_add_test(tc, test_executable);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    g_autofree gchar *cmd = g_strdup_printf("rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        fprintf(stderr, "test_calibrate: could not remove %s\n", tmpdir);
    g_free(tmpdir);
    return failed ? 1 : 0;
}
