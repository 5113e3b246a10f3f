/* The cropped camera frame (issue 21 item 2: camera/frame.c, sim.c's
 * region, render_osmesa.c's scissored box, model.c's region noise) against
 * the whole-image frame, no LCM, over seeded random inputs:
 *  - the region noise: inside the box the pixels camera_noise_apply() gives
 *    on the whole image, outside untouched, the generator's state after it
 *    the same, for odd sizes and boxes (small images, and some large
 *    enough for the generator's jumps over the rows outside);
 *  - a region render (camera_sim_set_region + bands, blur or not, rolling
 *    bands or not) equals the whole render inside the box, outside
 *    untouched;
 *  - camera_frame_measure() cropped against whole on random views, priors
 *    (near, off, far off: the region then does not stand and the frame is
 *    rendered again whole), scenes and sensors: the same status,
 *    detections and pose (byte for byte, and so within 1 um), the same
 *    generator state after, the same image in the box; the pixels outside
 *    the box start as random junk in the cropped frame, so a read of one
 *    would show. Both paths (cropped, cropped then whole again) occur. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

static double u01(void) { return 0.5 * (rnd() + 1); }

/* A random view of the bundle: 0.3-1.2 m, up to 0.6 rad off face-on, the
 * bundle up to 0.25 m off the axis (tags cut by the border, or out). */
static hil_xform_t random_view(void)
{
    double d = 0.3 + 0.9 * u01(), a = 0.6 * u01(), phi = M_PI * rnd();
    hil_mat3_t R_MC = hil_quat_to_mat3(hil_quat_exp(hil_v3(a * cos(phi), a * sin(phi), 0.5 * rnd())));
    hil_vec3_t c_M = hil_v3_add(hil_v3(0.25 * d * rnd(), 0.2 * d * rnd(), 0), hil_m3_mul_v(R_MC, hil_v3(0, 0, -d)));
    return hil_xform_inverse(hil_xform(R_MC, c_M));
}

/* T moved by a random twist: dx m of translation, da rad of rotation. */
static hil_xform_t moved(hil_xform_t T, double dx, double da)
{
    hil_vec3_t w = hil_v3_scale(hil_v3(rnd(), rnd(), rnd()), da);
    return (hil_xform_t){hil_m3_mul(T.R, hil_quat_to_mat3(hil_quat_exp(w))),
                         hil_v3_add(T.p, hil_v3(dx * rnd(), dx * rnd(), 0.3 * dx * rnd()))};
}

static void fill_junk(uint8_t *img, size_t n)
{
    for (size_t k = 0; k < n; k++)
        img[k] = (uint8_t)(128 + 127.99 * rnd());
}

/* Pixels outside the box equal ref's, inside equal want's. */
static void check_box(const uint8_t *img, const uint8_t *want, const uint8_t *ref, int W, int H, const int b[4])
{
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t k = (size_t)y * (size_t)W + (size_t)x;
            int in = x >= b[0] && x < b[2] && y >= b[1] && y < b[3];
            if (img[k] != (in ? want[k] : ref[k]))
                ck_abort_msg("pixel (%d, %d) %s the box [%d, %d) x [%d, %d): %d, want %d", x, y,
                             in ? "inside" : "outside", b[0], b[2], b[1], b[3], img[k], in ? want[k] : ref[k]);
        }
}

START_TEST(test_region_noise_is_the_whole_noise)
{
    fx_t f;
    fx_open(&f);
    rng_seed(2101);
    for (int k = 0; k < 200; k++) {
        /* small, and large enough for the generator's jumps (4096 numbers and more) */
        int big = k % 10 == 1, W = 1 + (int)((big ? 1200 : 60) * u01()), H = 1 + (int)((big ? 400 : 40) * u01());
        camera_sensor_t s = f.sensor;
        s.noise = k % 5 != 0;
        s.exposure_s *= 0.5 + 1.5 * u01(); /* some saturate: the LUT, the read noise only */
        s.read_noise_e *= 2 * u01();
        size_t n = (size_t)W * (size_t)H;
        uint8_t *src = malloc(n), *whole = malloc(n), *reg = malloc(n);
        fill_junk(src, n);
        memcpy(whole, src, n);
        memcpy(reg, src, n);
        int b[4] = {(int)(W * 1.2 * u01()) - W / 10, (int)(H * 1.2 * u01()) - H / 10, 0, 0};
        b[2] = b[0] + (int)(W * u01()) + 1;
        b[3] = b[1] + (int)(H * u01()) + 1;
        hil_rand_t r1, r2;
        hil_rand_seed(&r1, (uint64_t)k, 7);
        r2 = r1;
        camera_noise_apply(&s, whole, (int)n, &r1);
        camera_noise_apply_region(&s, reg, W, H, b[0], b[1], b[2], b[3], &r2);
        int c[4] = {b[0] < 0 ? 0 : b[0], b[1] < 0 ? 0 : b[1], b[2] > W ? W : b[2], b[3] > H ? H : b[3]};
        check_box(reg, whole, src, W, H, c);
        ck_assert_int_eq(memcmp(r1.s, r2.s, sizeof r1.s), 0);
        ck_assert_uint_eq(hil_rand_u64(&r1), hil_rand_u64(&r2));
        free(src);
        free(whole);
        free(reg);
    }
}
END_TEST

START_TEST(test_region_render_is_the_whole_render)
{
    fx_t f;
    fx_open(&f);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&f.K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const int W = f.K.width, H = f.K.height;
    const size_t np = (size_t)W * (size_t)H;
    uint8_t *whole = malloc(np), *reg = malloc(np), *junk = malloc(np), *other = malloc(np);
    rng_seed(2102);
    for (int k = 0; k < 6; k++) {
        hil_xform_t T0 = random_view(), T1 = moved(T0, 0.004, 0.01);
        camera_band_t band[4];
        int nb = k % 3 == 2 ? 3 : 1, n_sub = k % 2 ? 1 : 3;
        for (int i = 0; i < nb; i++) {
            hil_xform_t A = camera_twist_at(T0, T1, (double)i / nb), B = camera_twist_at(T0, T1, (i + 1.0) / nb);
            band[i] = (camera_band_t){i * H / nb, (i + 1) * H / nb, A, camera_twist_at(A, B, 0.5), B, n_sub};
        }
        ck_assert_int_eq(camera_sim_image_bands(sim, band, nb, whole), 0);
        int b[4] = {(int)(0.8 * W * u01()), (int)(0.8 * H * u01()), 0, 0};
        b[2] = b[0] + 1 + (int)((W - b[0]) * u01());
        b[3] = b[1] + 1 + (int)((H - b[1]) * u01());
        fill_junk(junk, np);
        memcpy(reg, junk, np);
        /* another view in the back end's buffer: a pixel of the box not
         * rendered again would keep it */
        ck_assert_int_eq(camera_sim_image(sim, random_view(), other), 0);
        camera_sim_set_region(sim, b[0], b[1], b[2], b[3]);
        ck_assert_int_eq(camera_sim_image_bands(sim, band, nb, reg), 0);
        camera_sim_clear_region(sim);
        check_box(reg, whole, junk, W, H, b);
    }
    free(whole);
    free(reg);
    free(junk);
    free(other);
    camera_sim_destroy(sim);
}
END_TEST

START_TEST(test_cropped_frame_is_the_whole_frame)
{
    fx_t f;
    fx_open(&f);
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&f.K, &f.bundle, &f.scene, &err);
    ck_assert_msg(sim != NULL, "%s", err ? err->message : "");
    const int W = f.K.width, H = f.K.height;
    const size_t np = (size_t)W * (size_t)H;
    uint8_t *whole = malloc(np), *crop = malloc(np), *other = malloc(np);
    camera_detection_t *d1 = calloc(CAMERA_MAX_DETECTIONS, sizeof *d1), *d2 = calloc(CAMERA_MAX_DETECTIONS, sizeof *d2);
    camera_pose_t *p1 = calloc(1, sizeof *p1), *p2 = calloc(1, sizeof *p2);
    camera_detector_t *det = camera_detector_create(&f.det_cfg);
    camera_measurer_t m = {&f.K, &f.bundle, &f.det_cfg, &f.pose_cfg, det, 1};
    int n_crop = 0, n_again = 0, n_ok = 0;
    rng_seed(2103);
    for (int k = 0; k < 24; k++) {
        camera_sensor_t s = f.sensor;
        s.noise = k % 6 != 5;
        s.read_noise_e *= 0.5 + u01();
        s.exposure_s *= 0.8 + 0.4 * u01();
        hil_xform_t T = random_view(), T1 = moved(T, 0.002, 0.004);
        camera_band_t band = {0, H, T, T, T, 1};
        if (k % 4 == 3)
            band = (camera_band_t){0, H, T, camera_twist_at(T, T1, 0.5), T1, 2};
        /* the prior: the last pose (near), a frame old (off), or far off */
        double off = k % 3 == 0 ? 0.001 : k % 3 == 1 ? 0.01 : 0.08;
        hil_xform_t prior = moved(T, off, off);
        const hil_xform_t *pp = k % 8 == 7 ? NULL : &prior;
        hil_rand_t r1, r2;
        hil_rand_seed(&r1, (uint64_t)k + 1, 3);
        r2 = r1;
        memset(d1, 0, CAMERA_MAX_DETECTIONS * sizeof *d1);
        memset(d2, 0, CAMERA_MAX_DETECTIONS * sizeof *d2);
        memset(p1, 0, sizeof *p1);
        memset(p2, 0, sizeof *p2);
        fill_junk(crop, np);
        int n1 = -1, n2 = -1, x1 = -1, x2 = -1;
        camera_frame_cost_t c1, c2;
        int s1 = camera_frame_measure(sim, &m, &s, &band, 1, pp, 0, whole, &r1, d1, &n1, &x1, p1, &c1);
        ck_assert_int_eq(camera_sim_image(sim, random_view(), other), 0); /* not in the back end's buffer */
        int s2 = camera_frame_measure(sim, &m, &s, &band, 1, pp, 1, crop, &r2, d2, &n2, &x2, p2, &c2);
        ck_assert_int_eq(c1.cropped, 0);
        ck_assert_int_ge(s1, 0);
        ck_assert_int_eq(s2, s1);
        ck_assert_int_eq(n2, n1);
        ck_assert_int_eq(x2, x1);
        ck_assert_int_eq(memcmp(d1, d2, (size_t)n1 * sizeof *d1), 0);
        ck_assert_int_eq(memcmp(&p1->T_CM, &p2->T_CM, sizeof p1->T_CM), 0);
        ck_assert_int_eq(memcmp(p1->cov, p2->cov, sizeof p1->cov), 0);
        ck_assert(p1->reproj_rms_px == p2->reproj_rms_px || (isnan(p1->reproj_rms_px) && isnan(p2->reproj_rms_px)));
        ck_assert_int_eq(p1->n_tags, p2->n_tags);
        ck_assert_double_le(hil_v3_norm(hil_v3_sub(p1->T_CM.p, p2->T_CM.p)), 1e-6);
        ck_assert_int_eq(memcmp(r1.s, r2.s, sizeof r1.s), 0);
        for (int y = c2.box[1]; y < c2.box[3]; y++)
            ck_assert_int_eq(memcmp(crop + (size_t)y * W + c2.box[0], whole + (size_t)y * W + c2.box[0],
                                    (size_t)(c2.box[2] - c2.box[0])),
                             0);
        if (c2.cropped && !c2.fallback) {
            n_crop++;
            ck_assert_int_lt((c2.box[2] - c2.box[0]) * (c2.box[3] - c2.box[1]), W * H);
        }
        n_again += c2.fallback;
        n_ok += s1 == CAMERA_OK;
    }
    /* every path was taken, and poses were measured */
    ck_assert_int_ge(n_crop, 4);
    ck_assert_int_ge(n_again, 1);
    ck_assert_int_ge(n_ok, 6);
    camera_detector_destroy(det);
    camera_sim_destroy(sim);
    free(whole);
    free(crop);
    free(other);
    free(d1);
    free(d2);
    free(p1);
    free(p2);
}
END_TEST

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    Suite *s = suite_create("camera_crop");
    TCase *tc = tcase_create("crop");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_region_noise_is_the_whole_noise);
    tcase_add_test(tc, test_region_render_is_the_whole_render);
    tcase_add_test(tc, test_cropped_frame_is_the_whole_frame);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}
