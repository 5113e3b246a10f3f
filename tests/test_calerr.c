/* Calibration error (camera/calerr.h, issue 19 item 2), no LCM:
 *  - over 4000 seeds every drawn error has its stated 1 sigma (sample
 *    variance within the chi-square bounds of the sample size), zero mean,
 *    and no correlation between components;
 *  - the same seed gives the same draw; a zero sigma removes that error
 *    alone; off (or no config) is exactly nominal;
 *  - the true pose of the nominal one is the true camera and bundle frames
 *    composed in the lab (an independent computation);
 *  - the image rendered with the drawn truth has its corners where
 *    cv::projectPoints puts them with the drawn parameters, and pixels away
 *    from the told ones; the noise-free pose with the told intrinsics agrees
 *    with the pipeline's on that image;
 *  - the manifest lines read back bit for bit, through hil-launch's parser;
 *  - a bad key is one line naming the file;
 *  - hil-camera --calib-error prints the draw of its seed. */
#include <check.h>
#include <glib/gstdio.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "camera/calerr.h"
#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "launch/launch.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

/* config/camera/camera.ini [camera] and calib_error.ini */
static void load_shipped(camera_intrinsics_t *K, camera_calerr_cfg_t *c)
{
    GError *err = NULL;
    char *p = g_build_filename(root(), "config/camera/camera.ini", NULL);
    hil_config_t *cfg = hil_config_load(p, &err);
    ck_assert_msg(cfg != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(camera_intrinsics_load(cfg, K, &err), 0);
    hil_config_destroy(cfg);
    g_free(p);
    p = g_build_filename(root(), "config/camera/calib_error.ini", NULL);
    cfg = hil_config_load(p, &err);
    ck_assert_msg(cfg != NULL, "%s", err ? err->message : "");
    ck_assert_msg(camera_calerr_cfg_load(cfg, c, &err) == 0, "%s", err ? err->message : "");
    ck_assert_msg(hil_config_finish(cfg, &err) == 0, "%s", err ? err->message : "");
    hil_config_destroy(cfg);
    g_free(p);
    ck_assert_int_eq(c->enabled, 1);
}

/* The 20 errors of a draw, each divided by its sigma. */
static void normalised(const camera_calerr_cfg_t *c, const camera_calerr_t *e, double z[CAMERA_CALERR_N])
{
    const camera_intrinsics_t *a = &e->K_told, *b = &e->K_true;
    z[0] = (b->fx / a->fx - 1) / c->sigma_f_rel;
    z[1] = (b->fy / a->fy - 1) / c->sigma_f_rel;
    z[2] = (b->cx - a->cx) / c->sigma_c_px;
    z[3] = (b->cy - a->cy) / c->sigma_c_px;
    z[4] = (b->k1 - a->k1) / c->sigma_k1;
    z[5] = (b->k2 - a->k2) / c->sigma_k2;
    z[6] = (b->p1 - a->p1) / c->sigma_p1;
    z[7] = (b->p2 - a->p2) / c->sigma_p2;
    const hil_vec3_t *v[4] = {&e->dp_C, &e->dphi_C, &e->dp_M, &e->dphi_M};
    const double s[4] = {c->sigma_hand_eye_m, c->sigma_hand_eye_rad, c->sigma_mockup_m, c->sigma_mockup_rad};
    for (int i = 0; i < 4; i++) {
        z[8 + 3 * i] = v[i]->x / s[i];
        z[9 + 3 * i] = v[i]->y / s[i];
        z[10 + 3 * i] = v[i]->z / s[i];
    }
}

START_TEST(test_draw_has_the_stated_sigmas)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    enum { N = 4000, M = CAMERA_CALERR_N };
    static double z[N][M];
    for (int s = 0; s < N; s++) {
        camera_calerr_t e;
        const char *what = NULL;
        ck_assert_msg(camera_calerr_draw(&c, &K, (uint64_t)s + 1, &e, &what) == 0, "seed %d: %s", s + 1, what);
        normalised(&c, &e, z[s]);
    }
    /* Per component, (N-1) s^2 / sigma^2 is chi-square with N-1 degrees of
     * freedom: mean N-1, sd sqrt(2(N-1)); 5 sd each side (a false failure
     * once in 10^6 per component: 20 components and their 190 pairs). The
     * mean has sd 1/sqrt(N), a correlation coefficient about 1/sqrt(N). */
    const double k = 5.0, var_tol = k * sqrt(2.0 / (N - 1)), mean_tol = k / sqrt((double)N);
    double mean[M], var[M], worst_v = 0;
    for (int j = 0; j < M; j++) {
        double m = 0, v = 0;
        for (int s = 0; s < N; s++)
            m += z[s][j];
        m /= N;
        for (int s = 0; s < N; s++)
            v += (z[s][j] - m) * (z[s][j] - m);
        v /= N - 1;
        mean[j] = m;
        var[j] = v;
        worst_v = fmax(worst_v, fabs(v - 1));
        ck_assert_msg(fabs(v - 1) <= var_tol, "component %d: sample variance / sigma^2 %.4f, expected 1 +- %.4f", j, v,
                      var_tol);
        ck_assert_msg(fabs(m) <= mean_tol, "component %d: mean %.4f sigma, expected 0 +- %.4f", j, m, mean_tol);
    }
    double worst_r = 0;
    for (int i = 0; i < M; i++)
        for (int j = i + 1; j < M; j++) {
            double cov = 0;
            for (int s = 0; s < N; s++)
                cov += (z[s][i] - mean[i]) * (z[s][j] - mean[j]);
            double r = cov / (N - 1) / sqrt(var[i] * var[j]);
            worst_r = fmax(worst_r, fabs(r));
            ck_assert_msg(fabs(r) <= mean_tol, "components %d and %d correlated: r %.4f", i, j, r);
        }
    printf("calibration error over %d seeds, %d components: sample variance / stated sigma^2 within %.4f of 1 "
           "(bound %.4f), largest |correlation| %.4f (bound %.4f)\n",
           N, M, worst_v, var_tol, worst_r, mean_tol);
}
END_TEST

/* Every field of two draws bit for bit (the struct has padding). */
static int same_draw(const camera_calerr_t *a, const camera_calerr_t *b)
{
    return a->enabled == b->enabled && a->seed == b->seed && !memcmp(&a->K_told, &b->K_told, sizeof a->K_told) &&
           !memcmp(&a->K_true, &b->K_true, sizeof a->K_true) && !memcmp(&a->dp_C, &b->dp_C, sizeof a->dp_C) &&
           !memcmp(&a->dphi_C, &b->dphi_C, sizeof a->dphi_C) && !memcmp(&a->dp_M, &b->dp_M, sizeof a->dp_M) &&
           !memcmp(&a->dphi_M, &b->dphi_M, sizeof a->dphi_M);
}

START_TEST(test_same_seed_same_draw_and_off_is_nominal)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    const char *what;
    for (uint64_t s = 1; s <= 50; s++) {
        camera_calerr_t a, b, other;
        ck_assert_int_eq(camera_calerr_draw(&c, &K, s, &a, &what), 0);
        ck_assert_int_eq(camera_calerr_draw(&c, &K, s, &b, &what), 0);
        ck_assert(same_draw(&a, &b));
        ck_assert_int_eq(camera_calerr_draw(&c, &K, s + 1000, &other, &what), 0);
        ck_assert(other.K_true.fx != a.K_true.fx && other.dp_C.x != a.dp_C.x);
        /* one error removed: the others keep their draws */
        camera_calerr_cfg_t c2 = c;
        c2.sigma_hand_eye_m = 0;
        ck_assert_int_eq(camera_calerr_draw(&c2, &K, s, &b, &what), 0);
        ck_assert(b.dp_C.x == 0 && b.dp_C.y == 0 && b.dp_C.z == 0);
        ck_assert_int_eq(memcmp(&b.K_true, &a.K_true, sizeof b.K_true), 0);
        ck_assert_int_eq(memcmp(&b.dphi_C, &a.dphi_C, sizeof b.dphi_C), 0);
        ck_assert_int_eq(memcmp(&b.dp_M, &a.dp_M, sizeof b.dp_M), 0);
        /* off, or no config: exactly nominal, and the pose passes through */
        camera_calerr_cfg_t off = c;
        off.enabled = 0;
        const camera_calerr_cfg_t *offs[2] = {&off, NULL};
        for (int k = 0; k < 2; k++) {
            ck_assert_int_eq(camera_calerr_draw(offs[k], &K, s, &b, &what), 0);
            ck_assert_int_eq(b.enabled, 0);
            ck_assert_int_eq(memcmp(&b.K_true, &K, sizeof K), 0);
            ck_assert_int_eq(memcmp(&b.K_told, &K, sizeof K), 0);
            ck_assert(hil_v3_norm(b.dp_C) == 0 && hil_v3_norm(b.dphi_C) == 0 && hil_v3_norm(b.dp_M) == 0 &&
                      hil_v3_norm(b.dphi_M) == 0);
            hil_xform_t T = hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.3, -0.2, 0.1))), hil_v3(0.01, 0.02, 0.5));
            hil_xform_t U = camera_calerr_true_T_CM(&b, T);
            ck_assert_int_eq(memcmp(&T, &U, sizeof T), 0);
        }
    }
}
END_TEST

START_TEST(test_true_pose_is_the_true_frames_in_the_lab)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    rng_seed(19);
    double worst = 0;
    for (uint64_t s = 1; s <= 200; s++) {
        camera_calerr_t e;
        const char *what;
        ck_assert_int_eq(camera_calerr_draw(&c, &K, s, &e, &what), 0);
        hil_xform_t T_LC = hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3(2 * rnd(), 2 * rnd(), 2 * rnd()))),
                                     hil_v3(rnd(), rnd(), rnd()));
        hil_xform_t T_LM = hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3(2 * rnd(), 2 * rnd(), 2 * rnd()))),
                                     hil_v3(rnd(), rnd(), rnd()));
        /* the true frames in the lab: C' = C D_C, M' = M D_M; their exp(phi)
         * built through quaternions here, through matrices in the code */
        hil_quat_t qC = hil_quat_mul(hil_mat3_to_quat(T_LC.R), hil_quat_exp(e.dphi_C));
        hil_quat_t qM = hil_quat_mul(hil_mat3_to_quat(T_LM.R), hil_quat_exp(e.dphi_M));
        hil_vec3_t pC = hil_v3_add(T_LC.p, hil_m3_mul_v(T_LC.R, e.dp_C));
        hil_vec3_t pM = hil_v3_add(T_LM.p, hil_m3_mul_v(T_LM.R, e.dp_M));
        hil_mat3_t RCt = hil_m3_transpose(hil_quat_to_mat3(qC));
        hil_xform_t want = hil_xform(hil_m3_mul(RCt, hil_quat_to_mat3(qM)), hil_m3_mul_v(RCt, hil_v3_sub(pM, pC)));
        hil_xform_t got = camera_calerr_true_T_CM(&e, hil_xform_mul(hil_xform_inverse(T_LC), T_LM));
        double dp = hil_v3_norm(hil_v3_sub(got.p, want.p));
        double da = hil_quat_angle_between(hil_mat3_to_quat(got.R), hil_mat3_to_quat(want.R));
        worst = fmax(worst, fmax(dp, da));
        ck_assert_double_le(dp, 1e-12);
        ck_assert_double_le(da, 1e-12);
    }
    ck_assert_double_le(worst, 1e-12);
}
END_TEST

/* Camera at distance d looking at M's origin, tilted by a about an in-plane axis. */
static hil_xform_t view(double d, double a, double phi)
{
    hil_mat3_t R_MC = hil_quat_to_mat3(hil_quat_exp(hil_v3(a * cos(phi), a * sin(phi), 0)));
    return hil_xform_inverse(hil_xform(R_MC, hil_m3_mul_v(R_MC, hil_v3(0, 0, -d))));
}

START_TEST(test_render_matches_the_drawn_projection)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    /* ten times a lab's errors, so that the truth is pixels from the told */
    c.sigma_f_rel *= 10;
    c.sigma_c_px *= 10;
    c.sigma_k1 *= 10;
    c.sigma_k2 *= 10;
    c.sigma_p1 *= 10;
    c.sigma_p2 *= 10;
    c.sigma_hand_eye_m *= 10;
    c.sigma_hand_eye_rad *= 10;
    c.sigma_mockup_m *= 10;
    c.sigma_mockup_rad *= 10;
    GError *err = NULL;
    char *p = g_build_filename(root(), "config/camera/camera.ini", NULL);
    hil_config_t *cfg = hil_config_load(p, &err);
    camera_intrinsics_t K2;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t det_cfg;
    camera_pose_cfg_t pose_cfg;
    ck_assert_int_eq(camera_config_load(cfg, &K2, &sensor, &scene, &det_cfg, &pose_cfg, &err), 0);
    hil_config_destroy(cfg);
    g_free(p);
    p = g_build_filename(root(), "config/camera/bundle.ini", NULL);
    cfg = hil_config_load(p, &err);
    camera_bundle_t bundle;
    ck_assert_int_eq(camera_bundle_load(cfg, &bundle, &err), 0);
    hil_config_destroy(cfg);
    g_free(p);
    uint8_t *img = malloc((size_t)K.width * (size_t)K.height);
    camera_detector_t *detector = camera_detector_create(&det_cfg);
    rng_seed(7);
    double sse_true = 0, sse_told = 0, worst_nf = 0, worst_shift = 0;
    int cnt = 0;
    for (uint64_t s = 1; s <= 4; s++) {
        camera_calerr_t e;
        const char *what;
        ck_assert_int_eq(camera_calerr_draw(&c, &K, s, &e, &what), 0);
        camera_sim_t *sim = camera_sim_create(&e.K_true, &bundle, &scene, &err);
        ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
        /* the corners located with the true model (where they are in the
         * image), the pose with the told one (the estimator's) */
        camera_measurer_t m_true = {&e.K_true, &bundle, &det_cfg, &pose_cfg, detector, 0};
        camera_pose_cfg_t ungated = pose_cfg; /* 10x: the told model misfits by more than the gate's 1 px */
        ungated.max_reproj_px = 1e9;
        camera_measurer_t m_told = {&e.K_told, &bundle, &det_cfg, &ungated, detector, 0};
        for (int k = 0; k < 3; k++) {
            hil_xform_t T = view(0.35 + 0.4 * fabs(rnd()), 0.4 * fabs(rnd()), M_PI * rnd());
            hil_xform_t T_true = camera_calerr_true_T_CM(&e, T);
            ck_assert_int_eq(camera_sim_image(sim, T_true, img), 0);
            camera_detection_t det[CAMERA_MAX_DETECTIONS];
            int nd;
            camera_pose_t pose;
            camera_measure(&m_true, img, NULL, det, &nd, NULL, &pose);
            ck_assert_int_ge(nd, 4);
            for (int i = 0; i < nd; i++) {
                int t = camera_bundle_find(&bundle, det[i].id);
                hil_vec3_t X[4];
                for (int j = 0; j < 4; j++)
                    X[j] = camera_tag_corner_M(&bundle.tag[t], j);
                double uv_true[8], uv_told[8];
                camera_project_points_cv(&e.K_true, T_true, X, 4, uv_true);
                camera_project_points_cv(&e.K_told, T, X, 4, uv_told);
                for (int j = 0; j < 4; j++) {
                    sse_true += pow(det[i].c[j][0] - uv_true[2 * j], 2) + pow(det[i].c[j][1] - uv_true[2 * j + 1], 2);
                    sse_told += pow(det[i].c[j][0] - uv_told[2 * j], 2) + pow(det[i].c[j][1] - uv_told[2 * j + 1], 2);
                    cnt++;
                }
            }
            /* the pipeline with the told intrinsics on the truth's image,
             * against the noise-free pose of the same tags */
            ck_assert_int_eq(camera_measure(&m_told, img, NULL, det, &nd, NULL, &pose), CAMERA_OK);
            hil_xform_t nf;
            ck_assert_int_eq(camera_calerr_noise_free_pose(&e, &bundle, T, pose.tag_ids, pose.n_tags, &nf), CAMERA_OK);
            worst_nf = fmax(worst_nf, hil_v3_norm(hil_v3_sub(nf.p, pose.T_CM.p)));
            worst_shift = fmax(worst_shift, hil_v3_norm(hil_v3_sub(nf.p, T.p)));
        }
        camera_sim_destroy(sim);
    }
    double rms_true = sqrt(sse_true / cnt), rms_told = sqrt(sse_told / cnt);
    printf("render with the drawn truth (10x a lab's sigmas), %d corners: %.4f px RMS from cv::projectPoints with the "
           "drawn parameters, %.2f px from the told ones; noise-free pose within %.4f mm of the pipeline's, %.2f mm "
           "from the nominal pose\n",
           cnt, rms_true, rms_told, worst_nf * 1e3, worst_shift * 1e3);
    ck_assert_int_ge(cnt, 48);
    /* the direct render's own accuracy (test_camera: 0.06 px) */
    ck_assert_double_le(rms_true, 0.06);
    ck_assert_double_ge(rms_told, 20 * rms_true);
    /* the pipeline's noise-free error is tens of um (docs/CAMERA.md), the
     * calibration's effect millimetres */
    ck_assert_double_le(worst_nf, 0.2e-3);
    ck_assert_double_ge(worst_shift, 10 * worst_nf);
    camera_detector_destroy(detector);
    free(img);
}
END_TEST

START_TEST(test_manifest_lines_read_back_exactly)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    for (uint64_t s = 1; s <= 20; s++) {
        camera_calerr_t e, back;
        const char *what;
        ck_assert_int_eq(camera_calerr_draw(s % 5 ? &c : NULL, &K, s, &e, &what), 0);
        char *text = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&text, &len);
        camera_calerr_print_manifest(&e, f);
        fclose(f);
        GKeyFile *kf = g_key_file_new();
        char **lines = g_strsplit(text, "\n", -1);
        int n = 0;
        for (char **l = lines; *l; l++) {
            char *g, *k, *v;
            if (launch_manifest_line(*l, &g, &k, &v)) {
                ck_assert_str_eq(g, CAMERA_CALERR_GROUP);
                g_key_file_set_value(kf, g, k, v);
                g_free(g);
                g_free(k);
                g_free(v);
                n++;
            }
        }
        ck_assert_int_eq(n, 9);
        GError *err = NULL;
        ck_assert_int_eq(camera_calerr_from_manifest(kf, "manifest.ini", &back, &err), 1);
        ck_assert(back.seed == s);
        ck_assert(same_draw(&back, &e));
        /* reproducible from the manifest's seed */
        camera_calerr_t again;
        ck_assert_int_eq(camera_calerr_draw(back.enabled ? &c : NULL, &back.K_told, back.seed, &again, &what), 0);
        ck_assert(same_draw(&again, &e));
        /* a damaged value is an error naming the key */
        g_key_file_set_value(kf, CAMERA_CALERR_GROUP, "mockup_dp_M_m", "0; 1");
        ck_assert_int_eq(camera_calerr_from_manifest(kf, "manifest.ini", &back, &err), -1);
        ck_assert_ptr_nonnull(strstr(err->message, "manifest.ini: [calibration_error] mockup_dp_M_m"));
        g_clear_error(&err);
        g_key_file_remove_group(kf, CAMERA_CALERR_GROUP, NULL);
        ck_assert_int_eq(camera_calerr_from_manifest(kf, "manifest.ini", &back, &err), 0);
        g_key_file_free(kf);
        g_strfreev(lines);
        free(text);
    }
}
END_TEST

START_TEST(test_config_errors_are_one_line)
{
    const char *cases[][2] = {
        {"sigma_f_rel = -0.001", "[calibration_error] sigma_f_rel"},
        {"sigma_c_px = lots", "[calibration_error] sigma_c_px"},
        {"sigma_mockup_rad = 1", "[calibration_error] sigma_mockup_rad"},
        {"sigma_k3 = 0.001", "[calibration_error] sigma_k3"},
    };
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    char *src = g_build_filename(root(), "config/camera/calib_error.ini", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        char key[32];
        g_strlcpy(key, cases[i][0], sizeof key);
        *strchr(key, ' ') = 0;
        GString *t = g_string_new(NULL);
        char **lines = g_strsplit(text, "\n", -1);
        int replaced = 0;
        for (char **l = lines; *l; l++) {
            if (g_str_has_prefix(*l, key) && (*l)[strlen(key)] == ' ') {
                g_string_append_printf(t, "%s\n", cases[i][0]);
                replaced = 1;
            } else if (**l) {
                g_string_append_printf(t, "%s\n", *l);
            }
        }
        if (!replaced)
            g_string_append_printf(t, "%s\n", cases[i][0]);
        g_strfreev(lines);
        char path[] = "/tmp/test_calerr_XXXXXX.ini";
        int fd = g_mkstemp(path);
        ck_assert_int_ge(fd, 0);
        ck_assert(write(fd, t->str, t->len) == (ssize_t)t->len);
        close(fd);
        GError *err = NULL;
        hil_config_t *cfg = hil_config_load(path, &err);
        ck_assert_ptr_nonnull(cfg);
        int rc = camera_calerr_cfg_load(cfg, &c, &err);
        if (rc == 0)
            rc = hil_config_finish(cfg, &err);
        ck_assert_int_eq(rc, -1);
        ck_assert_msg(g_str_has_prefix(err->message, path), "%s", err->message);
        ck_assert_msg(strstr(err->message, cases[i][1]) && !strchr(err->message, '\n'), "%s", err->message);
        g_error_free(err);
        hil_config_destroy(cfg);
        g_unlink(path);
        g_string_free(t, TRUE);
    }
    g_free(text);
    g_free(src);
}
END_TEST

/* hil-camera itself: --calib-error prints the draw of its --seed, which
 * reads back as camera_calerr_draw() of that seed; a bad file is one line
 * and exit 2. */
START_TEST(test_hil_camera_prints_the_draw_of_its_seed)
{
    camera_intrinsics_t K;
    camera_calerr_cfg_t c;
    load_shipped(&K, &c);
    char *dir = tp_dir_new("test-calerr");
    char *url = tp_url(0);
    char *lcm = g_strdup_printf("--lcm-url=%s", url);
    char *cfg = g_build_filename(tp_root(), "config/camera/calib_error.ini", NULL);
    char *opt = g_strdup_printf("--calib-error=%s", cfg);
    char *cam = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    char *copt = g_strdup_printf("--config=%s", cam);
    char *bun = g_build_filename(tp_root(), "config/camera/bundle.ini", NULL);
    char *bopt = g_strdup_printf("--bundle=%s", bun);
    /* told the intrinsics of the shipped camera.ini itself, every group of
     * which the told reader must know (it once refused [source]) */
    char *topt = g_strdup_printf("--told-camera=%s", cam);
    camera_intrinsics_t K_read;
    GError *rerr = NULL;
    ck_assert_msg(camera_intrinsics_read(cam, &K_read, &rerr) == 0, "%s", rerr ? rerr->message : "?");
    ck_assert_int_eq(memcmp(&K_read, &K, sizeof K), 0); /* the whole file's reader gives the same [camera] */
    /* in lockstep without a clock it waits: the draw is printed at its start */
    pid_t pid = tp_spawnl(dir, "cam", "hil-camera", "--clock=lockstep", lcm, "--seed=7", opt, copt, bopt, topt, NULL);
    char *out = NULL;
    for (int i = 0; i < 300; i++) {
        g_free(out);
        out = tp_read(dir, "cam", "out");
        if (strstr(out, "mockup_dphi_M_rad"))
            break;
        g_usleep(50000);
    }
    kill(pid, SIGTERM); /* 0, or 128 + SIGTERM before its handler is up */
    int st = tp_wait(pid, 10000000, NULL);
    ck_assert_msg(st == 0 || st == 128 + SIGTERM, "exit %d", st);
    GKeyFile *kf = g_key_file_new();
    char **lines = g_strsplit(out, "\n", -1);
    for (char **l = lines; *l; l++) {
        char *g, *k, *v;
        if (launch_manifest_line(*l, &g, &k, &v)) {
            g_key_file_set_value(kf, g, k, v);
            g_free(g);
            g_free(k);
            g_free(v);
        }
    }
    camera_calerr_t got, want;
    GError *err = NULL;
    ck_assert_msg(camera_calerr_from_manifest(kf, "hil-camera's output", &got, &err) == 1, "%s", out);
    const char *what;
    ck_assert_int_eq(camera_calerr_draw(&c, &K, 7, &want, &what), 0);
    ck_assert(same_draw(&got, &want));
    g_key_file_free(kf);
    g_strfreev(lines);
    g_free(out);
    /* a file without the group: one line naming it, exit 2 */
    char *bad = g_strdup_printf("--calib-error=%s", cam);
    pid = tp_spawnl(dir, "bad", "hil-camera", "--clock=lockstep", lcm, bad, copt, bopt, NULL);
    ck_assert_int_eq(tp_wait(pid, 30000000, NULL), 2);
    char *e = tp_read(dir, "bad", "err");
    ck_assert_msg(strstr(e, "[calibration_error] enabled") && strstr(e, "camera.ini"), "%s", e);
    g_free(e);
    g_free(bad);
    g_free(topt);
    g_free(bopt);
    g_free(bun);
    g_free(copt);
    g_free(cam);
    g_free(opt);
    g_free(cfg);
    g_free(lcm);
    g_free(url);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    Suite *s = suite_create("calerr");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_draw_has_the_stated_sigmas);
    tcase_add_test(tc, test_same_seed_same_draw_and_off_is_nominal);
    tcase_add_test(tc, test_true_pose_is_the_true_frames_in_the_lab);
    tcase_add_test(tc, test_render_matches_the_drawn_projection);
    tcase_add_test(tc, test_manifest_lines_read_back_exactly);
    tcase_add_test(tc, test_config_errors_are_one_line);
    tcase_add_test(tc, test_hil_camera_prints_the_draw_of_its_seed);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
