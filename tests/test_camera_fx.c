/* The camera's sensor effects (issue 19 item 4: camera/shutter.c, sim.c's
 * bands, model.c's sensor), no LCM, over seeded random inputs:
 *  - motion blur: the blurred image is the rounded mean of the renders along
 *    the motion (each made on its own with camera_sim_image()), and one
 *    band of every row is camera_sim_image_blur();
 *  - the adaptive slice count: the image motion between two slices is at
 *    most blur_step (unless capped) and one slice fewer would exceed it;
 *  - rolling shutter: of a static scene it is the global image byte for
 *    byte, for any split into bands; of a moving scene each row is the
 *    global render at that row's time (one row a band), the stamp the
 *    centre row's mid-exposure;
 *  - gain and exposure: the mean in DN is gain x flux x exposure x level,
 *    the noise at a given image level grows as sqrt(gain), a saturated
 *    pixel keeps only its read noise; the auto-exposure brings the image
 *    mean to its target within bounds;
 *  - config errors name the file, line and key. */
#include <check.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "tests/testrand.h"

typedef struct fx {
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t det_cfg;
    camera_pose_cfg_t pose_cfg;
    camera_bundle_t bundle;
} fx_t;

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static void fx_open(fx_t *f)
{
    memset(f, 0, sizeof *f);
    GError *err = NULL;
    char *p = g_build_filename(root(), "config/camera/camera.ini", NULL);
    hil_config_t *c = hil_config_load(p, &err);
    ck_assert_msg(c != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(camera_config_load(c, &f->K, &f->sensor, &f->scene, &f->det_cfg, &f->pose_cfg, &err), 0);
    hil_config_destroy(c);
    g_free(p);
    p = g_build_filename(root(), "config/camera/bundle.ini", NULL);
    c = hil_config_load(p, &err);
    ck_assert_ptr_nonnull(c);
    ck_assert_int_eq(camera_bundle_load(c, &f->bundle, &err), 0);
    hil_config_destroy(c);
    g_free(p);
}

/* A small camera of the same field of view (renders in well under 1 ms). */
static camera_intrinsics_t small_K(const camera_intrinsics_t *K, int w, int h)
{
    camera_intrinsics_t k = *K;
    double s = (double)w / K->width;
    k.width = w;
    k.height = h;
    k.fx *= s;
    k.fy *= s;
    k.cx = (k.cx + 0.5) * s - 0.5;
    k.cy = (k.cy + 0.5) * s - 0.5;
    return k;
}

/* A random view of the bundle: 0.35-0.9 m, up to 0.4 rad off face-on. */
static hil_xform_t random_view(void)
{
    double d = 0.6 + 0.25 * rnd(), a = 0.4 * fabs(rnd()), phi = M_PI * rnd();
    hil_mat3_t R_MC = hil_quat_to_mat3(hil_quat_exp(hil_v3(a * cos(phi), a * sin(phi), 0.3 * rnd())));
    hil_vec3_t c_M = hil_v3_add(hil_v3(0.02 * rnd(), 0.02 * rnd(), 0), hil_m3_mul_v(R_MC, hil_v3(0, 0, -d)));
    return hil_xform_inverse(hil_xform(R_MC, c_M));
}

/* T moved by a random twist: dx m of translation, da rad of rotation. */
static hil_xform_t moved(hil_xform_t T, double dx, double da)
{
    hil_vec3_t w = hil_v3_scale(hil_v3(rnd(), rnd(), rnd()), da);
    return (hil_xform_t){hil_m3_mul(T.R, hil_quat_to_mat3(hil_quat_exp(w))),
                         hil_v3_add(T.p, hil_v3(dx * rnd(), dx * rnd(), 0.3 * dx * rnd()))};
}

/* A scripted rig: the bundle moving at a constant twist from A (at t_a) to
 * B (at t_b), extrapolated beyond. */
typedef struct script {
    hil_xform_t A, B;
    int64_t t_a, t_b;
    int calls;
} script_t;

static int script_at(void *user, int64_t t, hil_xform_t *T)
{
    script_t *s = user;
    s->calls++;
    *T = camera_twist_at(s->A, s->B, (double)(t - s->t_a) / (double)(s->t_b - s->t_a));
    return 0;
}

START_TEST(test_blur_is_the_mean_of_the_renders)
{
    fx_t f;
    fx_open(&f);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&f.K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const size_t np = (size_t)f.K.width * (size_t)f.K.height;
    uint8_t *blur = malloc(np), *one = malloc(np), *band = malloc(np);
    uint32_t *sum = malloc(np * sizeof *sum);
    rng_seed(19);
    for (int k = 0; k < 3; k++) {
        hil_xform_t T0 = random_view(), T1 = moved(T0, 0.004, 0.01);
        int n = 2 + (int)(3 * fabs(rnd()));
        ck_assert_int_eq(camera_sim_image_blur(sim, T0, T1, n, blur), 0);
        memset(sum, 0, np * sizeof *sum);
        for (int i = 0; i < n; i++) {
            ck_assert_int_eq(camera_sim_image(sim, camera_twist_at(T0, T1, (i + 0.5) / n), one), 0);
            for (size_t j = 0; j < np; j++)
                sum[j] += one[j];
        }
        long moved_px = 0;
        for (size_t j = 0; j < np; j++) {
            ck_assert_int_eq(blur[j], (sum[j] + (uint32_t)n / 2) / (uint32_t)n);
            moved_px += sum[j] != (uint32_t)n * one[j];
        }
        ck_assert_int_gt(moved_px, 1000); /* the scene did move */
        camera_band_t b = {0, f.K.height, T0, camera_twist_at(T0, T1, 0.5), T1, n};
        memset(band, 0, np);
        ck_assert_int_eq(camera_sim_image_bands(sim, &b, 1, band), 0);
        ck_assert_int_eq(memcmp(band, blur, np), 0);
    }
    free(blur);
    free(one);
    free(band);
    free(sum);
    camera_sim_destroy(sim);
}
END_TEST

START_TEST(test_adaptive_slice_count_bound)
{
    fx_t f;
    fx_open(&f);
    f.sensor.blur_mode = CAMERA_BLUR_ADAPTIVE;
    f.sensor.rolling = 0;
    rng_seed(4);
    int n_capped = 0, n_multi = 0;
    for (int k = 0; k < 300; k++) {
        /* up to 20 px of motion over the exposure; the rotation part up to ~0.6 deg */
        script_t s = {.t_a = 0, .t_b = 4000};
        s.A = random_view();
        s.B = moved(s.A, 0.02 * fabs(rnd()), 0.01 * fabs(rnd()));
        f.sensor.blur_step_px = 0.25 + fabs(rnd());
        f.sensor.blur_slices = 1 + (int)(24 * fabs(rnd()));
        camera_band_t b[CAMERA_MAX_BANDS];
        int64_t t_mid;
        camera_plan_stats_t st;
        ck_assert_int_eq(camera_frame_plan(&f.sensor, &f.K, &f.bundle, 0.004, 4000, script_at, &s, b, &t_mid, &st), 1);
        ck_assert_int_eq(t_mid, 2000);
        ck_assert_int_eq(st.renders, b[0].n_sub);
        int n = b[0].n_sub;
        ck_assert_int_ge(n, 1);
        ck_assert_int_le(n, f.sensor.blur_slices);
        /* the exposure the plan renders: start and end as the script has them
         * (the end mirrored through the middle) */
        hil_xform_t T0 = n > 1 ? b[0].T_start : s.A, T1 = n > 1 ? b[0].T_end : s.B;
        double total = camera_image_motion_px(&f.K, &f.bundle, s.A, s.B);
        ck_assert_double_le(fabs(st.motion_px - total), 0.02 * total + 1e-6);
        ck_assert_double_le(fabs(camera_image_motion_px(&f.K, &f.bundle, T0, T1) - total), 0.02 * total + 1e-6);
        /* between two slices (and over each slice's own width): at most the step */
        double worst = 0;
        for (int i = 0; i < n; i++)
            worst = fmax(worst, camera_image_motion_px(&f.K, &f.bundle, camera_twist_at(T0, T1, (double)i / n),
                                                       camera_twist_at(T0, T1, (double)(i + 1) / n)));
        if (n == f.sensor.blur_slices && total / n > f.sensor.blur_step_px) {
            n_capped++;
            continue;
        }
        ck_assert_msg(worst <= f.sensor.blur_step_px * 1.02, "view %d: %d slices, %.3f px between, step %.3f", k, n,
                      worst, f.sensor.blur_step_px);
        /* and no fewer would do */
        if (n > 1) {
            n_multi++;
            ck_assert_double_gt(total / (n - 1), f.sensor.blur_step_px * 0.98);
        }
    }
    ck_assert_int_gt(n_multi, 100);
    ck_assert_int_gt(n_capped, 5);
    /* off: one render at mid-exposure */
    f.sensor.blur_mode = CAMERA_BLUR_OFF;
    script_t s = {.A = random_view(), .t_a = 0, .t_b = 4000};
    s.B = moved(s.A, 0.02, 0.01);
    camera_band_t b[CAMERA_MAX_BANDS];
    int64_t t_mid;
    ck_assert_int_eq(camera_frame_plan(&f.sensor, &f.K, &f.bundle, 0.004, 4000, script_at, &s, b, &t_mid, NULL), 1);
    ck_assert_int_eq(b[0].n_sub, 1);
}
END_TEST

START_TEST(test_rolling_shutter_static_is_global)
{
    fx_t f;
    fx_open(&f);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&f.K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const size_t np = (size_t)f.K.width * (size_t)f.K.height;
    uint8_t *global = malloc(np), *rs = malloc(np);
    rng_seed(960);
    for (int k = 0; k < 4; k++) {
        hil_xform_t T = random_view();
        ck_assert_int_eq(camera_sim_image(sim, T, global), 0);
        /* random bands, the scene still: the rows of each band's render are the whole render's */
        camera_band_t b[CAMERA_MAX_BANDS];
        int n = 0, y = 0;
        while (y < f.K.height && n < CAMERA_MAX_BANDS - 1) {
            int h = 1 + (int)(200 * fabs(rnd()));
            b[n] = (camera_band_t){y, y + h > f.K.height ? f.K.height : y + h, T, T, T, 1};
            y = b[n++].y1;
        }
        if (y < f.K.height)
            b[n++] = (camera_band_t){y, f.K.height, T, T, T, 1};
        memset(rs, 0, np);
        ck_assert_int_eq(camera_sim_image_bands(sim, b, n, rs), 0);
        ck_assert_msg(memcmp(rs, global, np) == 0, "view %d, %d bands", k, n);
        /* the plan of a still scene: one band, stamped the readout's half earlier than a global frame's */
        f.sensor.rolling = 1;
        f.sensor.line_time_s = 20e-6;
        script_t s = {T, T, 0, 1000000, 0};
        int64_t t_mid;
        ck_assert_int_eq(camera_frame_plan(&f.sensor, &f.K, &f.bundle, 0.004, 250000, script_at, &s, b, &t_mid, NULL),
                         1);
        ck_assert_int_eq(t_mid, 250000 - 2000 - llround(0.5 * (f.K.height - 1) * 20));
        memset(rs, 0, np);
        ck_assert_int_eq(camera_sim_image_bands(sim, b, 1, rs), 0);
        ck_assert_int_eq(memcmp(rs, global, np), 0);
    }
    free(global);
    free(rs);
    camera_sim_destroy(sim);
}
END_TEST

START_TEST(test_rolling_shutter_rows_at_their_times)
{
    fx_t f;
    fx_open(&f);
    /* 64 x 48: a band for each row once the readout moves the image by 24 px */
    camera_intrinsics_t K = small_K(&f.K, 64, 48);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const size_t np = (size_t)K.width * (size_t)K.height;
    uint8_t *rs = malloc(np), *g = malloc(np);
    f.sensor.rolling = 1;
    f.sensor.blur_mode = CAMERA_BLUR_OFF;
    f.sensor.blur_step_px = 0.05;
    f.sensor.line_time_s = 1e-3; /* (H - 1) x 1 ms = 47 ms of readout */
    rng_seed(30);
    int differs = 0;
    for (int k = 0; k < 4; k++) {
        /* fast: about 60 px of the small image a second over 0.1 s */
        script_t s = {.t_a = 100000, .t_b = 200000};
        s.A = random_view();
        s.B = moved(s.A, 0.3, 0.05);
        int64_t t_e = 180000, t_mid;
        camera_band_t b[CAMERA_MAX_BANDS];
        int n = camera_frame_plan(&f.sensor, &K, &f.bundle, 0.004, t_e, script_at, &s, b, &t_mid, NULL);
        ck_assert_int_eq(t_mid, t_e - 2000 - 23500);
        ck_assert_int_eq(n, K.height);
        memset(rs, 0, np);
        ck_assert_int_eq(camera_sim_image_bands(sim, b, n, rs), 0);
        for (int r = 0; r < K.height; r++) {
            ck_assert_int_eq(b[r].y0, r);
            ck_assert_int_eq(b[r].y1, r + 1);
            /* row r is exposed around t_mid + (r - (H - 1) / 2) line_time: a global render then */
            int64_t t_r = t_mid + (int64_t)((r - 0.5 * (K.height - 1)) * 1000);
            hil_xform_t T;
            script_at(&s, t_r, &T);
            ck_assert_int_eq(camera_sim_image(sim, T, g), 0);
            ck_assert_msg(memcmp(rs + (size_t)r * K.width, g + (size_t)r * K.width, (size_t)K.width) == 0,
                          "view %d row %d", k, r);
            /* and not the global render at the stamp (the skew is there) */
            script_at(&s, t_mid, &T);
            ck_assert_int_eq(camera_sim_image(sim, T, g), 0);
            differs += memcmp(rs + (size_t)r * K.width, g + (size_t)r * K.width, (size_t)K.width) != 0;
        }
    }
    ck_assert_int_gt(differs, K.height);
    free(rs);
    free(g);
    camera_sim_destroy(sim);
}
END_TEST

/* Mean and variance of n pixels of level lv through the sensor. */
static void level_stats(const camera_sensor_t *s, int lv, int n, hil_rand_t *rng, double *mean, double *var)
{
    uint8_t *a = malloc((size_t)n);
    memset(a, lv, (size_t)n);
    camera_noise_apply(s, a, n, rng);
    double m = 0, ss = 0;
    for (int k = 0; k < n; k++) {
        m += a[k];
        ss += (double)a[k] * a[k];
    }
    *mean = m / n;
    *var = ss / n - *mean * *mean;
    free(a);
}

START_TEST(test_gain_scales_the_noise_as_sqrt)
{
    fx_t f;
    fx_open(&f);
    const int n = 200000;
    hil_rand_t rng;
    hil_rand_seed(&rng, 3, 19);
    camera_sensor_t s = f.sensor;
    s.read_noise_e = 0;
    s.full_well_e = 1e6; /* no saturation */
    const double g0 = s.gain_dn_e, e0 = s.exposure_s;
    rng_seed(77);
    for (int t = 0; t < 6; t++) {
        int lv = 60 + (int)(40 * (1 + rnd()));
        double g = g0 * (0.5 + 3 * fabs(rnd()));
        /* the same image level at gain g: the exposure scaled by g0 / g */
        s.gain_dn_e = g;
        s.exposure_s = e0 * g0 / g;
        double m, v, m0, v0;
        level_stats(&s, lv, n, &rng, &m, &v);
        s.gain_dn_e = g0;
        s.exposure_s = e0;
        level_stats(&s, lv, n, &rng, &m0, &v0);
        ck_assert_msg(fabs(m - lv) < 0.05 && fabs(m0 - lv) < 0.05, "level %d: %.3f %.3f", lv, m, m0);
        /* variance without quantisation (1/12 DN^2): lv x gain */
        double r = (v - 1.0 / 12) / (v0 - 1.0 / 12);
        ck_assert_msg(fabs(r / (g / g0) - 1) < 0.03, "gain x%.2f: noise variance x%.3f", g / g0, r);
        /* at a fixed exposure the signal scales with the gain */
        s.gain_dn_e = g0 * 1.5;
        level_stats(&s, lv, n, &rng, &m, &v);
        ck_assert_msg(fabs(m - fmin(1.5 * lv, 255)) < 0.1 + (1.5 * lv > 240 ? 3 : 0), "x1.5: %.3f", m);
        s.gain_dn_e = g0;
    }
    /* saturation: past the full well only the read noise is left, the level clipped there */
    s = f.sensor;
    s.noise = 1;
    s.full_well_e = 4000; /* DN 127.5 */
    s.read_noise_e = 40;  /* 1.3 DN: quantisation adds its 1/12 DN^2 */
    double m, v;
    level_stats(&s, 200, n, &rng, &m, &v);
    double want = s.gain_dn_e * s.read_noise_e;
    ck_assert_msg(fabs(m - 127.5) < 0.1, "saturated mean %.3f", m);
    ck_assert_msg(fabs(sqrt(v) / sqrt(want * want + 1.0 / 12) - 1) < 0.05, "saturated sd %.3f", sqrt(v));
    /* noise off: the scale alone (and the identity at the defaults) */
    s = f.sensor;
    s.noise = 0;
    uint8_t px[256], ref[256];
    for (int i = 0; i < 256; i++)
        ref[i] = px[i] = (uint8_t)i;
    camera_noise_apply(&s, px, 256, &rng);
    ck_assert_int_eq(memcmp(px, ref, 256), 0);
    s.exposure_s *= 0.5;
    camera_noise_apply(&s, px, 256, &rng);
    for (int i = 0; i < 256; i++)
        ck_assert_int_eq(px[i], (int)floor(0.5 * i + 0.5));
}
END_TEST

START_TEST(test_auto_exposure_reaches_its_target)
{
    fx_t f;
    fx_open(&f);
    camera_intrinsics_t K = small_K(&f.K, 320, 240);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const size_t np = (size_t)K.width * (size_t)K.height;
    uint8_t *img = malloc(np), *still = malloc(np);
    camera_sensor_t s = f.sensor;
    s.auto_exposure = 1;
    s.exposure_min_s = 0.0005;
    s.exposure_max_s = 0.02;
    hil_rand_t rng;
    hil_rand_seed(&rng, 5, 19);
    rng_seed(128);
    for (int k = 0; k < 4; k++) {
        s.ae_target_dn = 70 + 80 * fabs(rnd());
        ck_assert_int_eq(camera_sim_image(sim, random_view(), still), 0);
        double e = s.exposure_s, mean = 0;
        for (int frame = 0; frame < 8; frame++) {
            camera_sensor_t fr = s;
            fr.exposure_s = e;
            memcpy(img, still, np);
            camera_noise_apply(&fr, img, (int)np, &rng);
            mean = camera_image_mean(img, np);
            /* the stamp stays at each frame's mid-exposure */
            ck_assert_int_eq(camera_stamp_to_end_us(&fr, &K, e), llround(0.5e6 * e));
            double next = camera_ae_next(&s, e, mean);
            ck_assert_double_ge(next, s.exposure_min_s);
            ck_assert_double_le(next, s.exposure_max_s);
            ck_assert_double_le(next, 2 * e + 1e-6);
            ck_assert_double_ge(next, 0.5 * e - 1e-6);
            ck_assert_double_eq_tol(next * 1e6, round(next * 1e6), 1e-6);
            e = next;
        }
        ck_assert_msg(fabs(mean - s.ae_target_dn) < 2, "target %.1f: mean %.2f at %.3f ms", s.ae_target_dn, mean,
                      e * 1e3);
    }
    /* at its bounds: a target out of reach stops at exposure_max */
    s.ae_target_dn = 245;
    s.exposure_max_s = s.exposure_s;
    ck_assert_double_eq(camera_ae_next(&s, s.exposure_s, 10), s.exposure_s);
    s.auto_exposure = 0;
    ck_assert_double_eq(camera_ae_next(&s, 0.003, 10), 0.003);
    free(img);
    free(still);
    camera_sim_destroy(sim);
}
END_TEST

/* The shipped camera.ini with from replaced by to: the loader's error, or NULL. */
static char *edited_error(const char *from, const char *to, int *line)
{
    char *src = g_build_filename(root(), "config/camera/camera.ini", NULL), *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *at = strstr(text, from);
    ck_assert_msg(at != NULL, "no '%s' in camera.ini", from);
    *line = 1;
    for (char *q = text; q < at; q++)
        *line += *q == '\n';
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, to);
    g_string_append(s, at + strlen(from));
    char *path = NULL;
    int fd = g_file_open_tmp("camfx-XXXXXX.ini", &path, NULL);
    ck_assert_int_ge(fd, 0);
    close(fd);
    ck_assert(g_file_set_contents(path, s->str, -1, NULL));
    GError *err = NULL;
    hil_config_t *c = hil_config_load(path, &err);
    ck_assert_ptr_nonnull(c);
    fx_t f;
    int rc = camera_config_load(c, &f.K, &f.sensor, &f.scene, &f.det_cfg, &f.pose_cfg, &err);
    char *msg = rc ? g_strdup_printf("%s|%s", err->message, path) : NULL;
    g_clear_error(&err);
    hil_config_destroy(c);
    g_unlink(path);
    g_free(path);
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
    return msg;
}

START_TEST(test_config_errors_name_the_key)
{
    static const struct {
        const char *from, *to, *key;
    } cases[] = {
        {"shutter = global", "shutter = sideways", "shutter"},
        {"blur = adaptive", "blur = sometimes", "blur"},
        {"blur_slices = 16", "blur_slices = 65", "blur_slices"},
        {"blur_step = 0.5", "blur_step = 0", "blur_step"},
        {"gain = 0.031875", "gain = 0", "gain"},
        {"gain = 0.031875", "gain = 1e-5", "gain"},
        {"line_time = 0.00002", "line_time = 0.01", "line_time"},
        {"auto_exposure = false", "auto_exposure = maybe", "auto_exposure"},
        {"ae_target = 128", "ae_target = 300", "ae_target"},
        {"exposure_min = 0.001", "exposure_min = 0.005", "exposure_min"},
        {"exposure_max = 0.008", "exposure_max = 0.003", "exposure_max"},
        {"flux = 2000000", "flux = -1", "flux"},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        int line;
        char *msg = edited_error(cases[i].from, cases[i].to, &line);
        ck_assert_msg(msg != NULL, "'%s' accepted", cases[i].to);
        char *bar = strchr(msg, '|');
        *bar = 0;
        char *want = g_strdup_printf("%s:%d: [", bar + 1, line);
        ck_assert_msg(strstr(msg, want) == msg, "'%s': %s (want %s)", cases[i].to, msg, want);
        char *key = g_strdup_printf("] %s: expected", cases[i].key);
        ck_assert_msg(strstr(msg, key) != NULL && !strchr(msg, '\n'), "'%s': %s", cases[i].to, msg);
        g_free(key);
        g_free(want);
        g_free(msg);
    }
    /* rolling with the shipped line time is fine */
    int line;
    ck_assert_ptr_null(edited_error("shutter = global", "shutter = rolling", &line));
}
END_TEST

int main(void)
{
    Suite *s = suite_create("camera_fx");
    TCase *tc = tcase_create("fx");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_blur_is_the_mean_of_the_renders);
    tcase_add_test(tc, test_adaptive_slice_count_bound);
    tcase_add_test(tc, test_rolling_shutter_static_is_global);
    tcase_add_test(tc, test_rolling_shutter_rows_at_their_times);
    tcase_add_test(tc, test_gain_scales_the_noise_as_sqrt);
    tcase_add_test(tc, test_auto_exposure_reaches_its_target);
    tcase_add_test(tc, test_config_errors_name_the_key);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}
