/* hil-camera as a process (issue 12):
 *  - a lockstep run fed by hil-rigfeed's scripted RIG_STATE repeats byte
 *    for byte; the bundle leaves the view and comes back: OK, then lost
 *    (NO_DETECTION) with no pose, then OK; stamps at mid-exposure;
 *  - bad RIG_STATE (NaN, non-unit quaternion) counted by reason, and no
 *    RIG_STATE at all gives STALE_INPUT; SIGTERM ends it with 0;
 *  - a bad config is one line with file and line, exit 2; --help works;
 *  - hil-tagpose on PNG and JPEG files finds the bundle and its pose
 *    (rendered images: no real photograph of tag36h11 tags is available
 *    on this machine, docs/CAMERA.md), and an unreadable image is exit 2. */
#include "tests/testproc.h"

#include <math.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_rig_state_t.h"

#define MAX_POSES 64

typedef struct poses {
    int n;
    int8_t status[MAX_POSES];
    int64_t utime[MAX_POSES];
    double z[MAX_POSES], latency[MAX_POSES];
    int16_t n_tags[MAX_POSES];
} poses_t;

static void on_pose(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    poses_t *p = user;
    hil_camera_pose_t m;
    if (hil_camera_pose_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0 || p->n >= MAX_POSES)
        return;
    p->status[p->n] = m.status;
    p->utime[p->n] = m.utime;
    p->z[p->n] = m.p_CM[2];
    p->latency[p->n] = m.latency_s;
    p->n_tags[p->n] = m.n_tags;
    p->n++;
    hil_camera_pose_t_decode_cleanup(&m);
}

typedef struct run {
    char digest[65];
    long count;
    poses_t poses;
    int rc_clock, rc_feed, rc_cam;
} run_t;

static void run_lockstep(int port, const char *seed, run_t *res)
{
    memset(res, 0, sizeof *res);
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-camera");
    tp_recorder_t rec;
    tp_recorder_start(&rec, url, "CAMERA_POSE");
    lcm_subscription_t *ps = lcm_subscribe(rec.lcm, "CAMERA_POSE", on_pose, &res->poses);
    char url_arg[128], seed_arg[64], cfg[512], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(seed_arg, sizeof seed_arg, "--seed=%s", seed);
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/camera/camera.ini", tp_root());
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    pid_t feed = tp_spawnl(dir, "feed", "hil-rigfeed", "--clock=lockstep", "--rate=50", "--from=0.7", "--to=0.4",
                           "--approach=3", "--lost-from=1.2", "--lost-to=2.0", url_arg, NULL);
    pid_t cam = tp_spawnl(dir, "camera", "hil-camera", "--clock=lockstep", cfg, bundle, seed_arg, url_arg, NULL);
    pid_t master = tp_spawnl(dir, "clock", "hil-clock", "--participants=hil-rigfeed,hil-camera", "--duration=3.2",
                             "--timeout=30", url_arg, NULL);
    res->rc_clock = tp_wait(master, 240 * 1000000LL, rec.lcm);
    res->rc_feed = tp_wait(feed, 20 * 1000000LL, rec.lcm);
    res->rc_cam = tp_wait(cam, 20 * 1000000LL, rec.lcm);
    if (res->rc_clock != 0 || res->rc_cam != 0) {
        char *e = tp_read(dir, "camera", "err"), *c = tp_read(dir, "clock", "err");
        fprintf(stderr, "hil-camera %d: %s\nhil-clock %d: %s\n", res->rc_cam, e, res->rc_clock, c);
        g_free(e);
        g_free(c);
    }
    tp_recorder_stop(&rec, 300);
    (void)ps;
    res->count = tp_recorder_result(&rec, "CAMERA_POSE", res->digest);
    tp_recorder_free(&rec);
    tp_dir_remove(dir);
    g_free(url);
}

START_TEST(lockstep_repeats_and_loses_and_recovers)
{
    run_t a, b;
    run_lockstep(1, "3", &a);
    run_lockstep(2, "3", &b);
    ck_assert_int_eq(a.rc_clock, 0);
    ck_assert_int_eq(a.rc_cam, 0);
    ck_assert_int_eq(a.rc_feed, 0);
    ck_assert_int_eq(b.rc_clock, 0);
    /* 3.2 s at 4 Hz: frames at 0, 0.25, ..., 3.0 (the first one before any RIG_STATE) */
    ck_assert_int_ge(a.count, 12);
    ck_assert_int_eq(a.count, b.count);
    ck_assert_str_eq(a.digest, b.digest);
    const poses_t *p = &a.poses;
    ck_assert_int_eq(p->n, a.count);
    int phase = 0; /* 0: before loss, 1: lost, 2: back */
    int n_ok[3] = {0}, n_lost = 0;
    for (int i = 0; i < p->n; i++) {
        double t = (double)(p->utime[i] + 2000) * 1e-6; /* frame time (exposure end) */
        /* stamped at mid-exposure: 2 ms before the frame's step */
        ck_assert_int_eq((p->utime[i] + 2000) % 250000, 0);
        ck_assert_double_eq_tol(p->latency[i], 0.002, 1e-9);
        if (t < 0.01) {
            ck_assert_int_eq(p->status[i], HIL_CAMERA_POSE_T_STATUS_STALE_INPUT);
            continue;
        }
        if (t > 1.2 + 0.03 && t < 2.0 + 0.03) { /* the rig sample used is up to 22 ms old */
            ck_assert_int_eq(p->status[i], HIL_CAMERA_POSE_T_STATUS_NO_DETECTION);
            ck_assert_int_eq(p->n_tags[i], 0);
            phase = 1;
            n_lost++;
        } else {
            if (t >= 2.03)
                phase = 2;
            ck_assert_msg(p->status[i] == HIL_CAMERA_POSE_T_STATUS_OK, "t %.2f: status %d", t, p->status[i]);
            /* the scripted distance, 0.7 -> 0.4 m over 3 s (a frame's data is <= 20 ms old) */
            double want = 0.7 - 0.1 * t;
            ck_assert_double_lt(fabs(p->z[i] - want), 0.005);
            n_ok[phase]++;
        }
    }
    ck_assert_int_ge(n_ok[0], 3);
    ck_assert_int_ge(n_lost, 2);
    ck_assert_int_ge(n_ok[2], 3);
    /* another noise seed changes the payloads (the identity is not vacuous) */
    run_t c;
    run_lockstep(3, "4", &c);
    ck_assert_int_eq(c.rc_clock, 0);
    ck_assert_str_ne(a.digest, c.digest);
}
END_TEST

typedef struct hb_watch {
    int64_t rejects[8];
    int seen;
} hb_watch_t;

static void on_hb(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hb_watch_t *w = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (strcmp(hb.name, "hil-camera") == 0) {
        memcpy(w->rejects, hb.rejects, sizeof w->rejects);
        w->seen++;
    }
    hil_heartbeat_t_decode_cleanup(&hb);
}

START_TEST(bad_rig_state_counted_and_stale_input)
{
    char *url = tp_url(5);
    char *dir = tp_dir_new("hil-test-camera-bad");
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    hb_watch_t w = {0};
    poses_t poses = {0};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb, &w);
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, &poses);
    char url_arg[128], cfg[512], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/camera/camera.ini", tp_root());
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    pid_t cam = tp_spawnl(dir, "camera", "hil-camera", cfg, bundle, url_arg, NULL);
    int64_t end = tp_mono_us() + 30000000;
    while (poses.n < 2 && tp_mono_us() < end)
        tp_pump(lcm, 20);
    ck_assert_int_ge(poses.n, 2);
    for (int i = 0; i < poses.n; i++)
        ck_assert_int_eq(poses.status[i], HIL_CAMERA_POSE_T_STATUS_STALE_INPUT);
    hil_rig_state_t m = {.utime = 1, .seq = 1, .q_LC = {1, 0, 0, 0}, .q_LM = {1, 0, 0, 0}, .p_LM = {0, 0, 0.5}};
    m.p_LC[0] = NAN;
    uint8_t buf[512];
    int len = hil_rig_state_t_encode(buf, 0, sizeof buf, &m);
    ck_assert_int_eq(lcm_publish(lcm, "RIG_STATE", buf, len), 0);
    m.p_LC[0] = 0;
    m.seq = 2;
    m.q_LM[0] = 0.9;
    len = hil_rig_state_t_encode(buf, 0, sizeof buf, &m);
    ck_assert_int_eq(lcm_publish(lcm, "RIG_STATE", buf, len), 0);
    ck_assert_int_eq(lcm_publish(lcm, "RIG_STATE", buf, 7), 0); /* truncated */
    end = tp_mono_us() + 20000000;
    while (!(w.rejects[2] >= 1 && w.rejects[3] >= 1 && w.rejects[0] >= 1) && tp_mono_us() < end)
        tp_pump(lcm, 20);
    ck_assert_int_eq(w.rejects[2], 1); /* nonfinite */
    ck_assert_int_eq(w.rejects[3], 1); /* range */
    ck_assert_int_eq(w.rejects[0], 1); /* decode */
    ck_assert_int_eq(waitpid(cam, NULL, WNOHANG), 0);
    kill(cam, SIGTERM);
    ck_assert_int_eq(tp_wait(cam, 10000000, lcm), 0);
    lcm_destroy(lcm);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

/* Publish a face-on bundle 0.5 m ahead at wall time, in rig state, for s seconds. */
static void feed_rig(lcm_t *lcm, int8_t state, double seconds, int64_t *seq, poses_t *poses)
{
    int64_t end = tp_mono_us() + (int64_t)(seconds * 1e6);
    while (tp_mono_us() < end) {
        hil_rig_state_t m = {.utime = g_get_real_time(), .seq = (*seq)++, .q_LC = {1, 0, 0, 0},
                             .q_LM = {1, 0, 0, 0}, .p_LM = {0, 0, 0.5}, .state = state};
        uint8_t buf[512];
        int len = hil_rig_state_t_encode(buf, 0, sizeof buf, &m);
        ck_assert_int_eq(lcm_publish(lcm, "RIG_STATE", buf, len), 0);
        tp_pump(lcm, 20);
        (void)poses;
    }
}

/* A rig that is not tracking (its supervisor stopped it, or it is aligning)
 * no longer shows the space scene: no valid pose from it, and valid ones
 * again once it tracks. */
START_TEST(rig_not_tracking_gives_no_pose)
{
    char *url = tp_url(6);
    char *dir = tp_dir_new("hil-test-camera-rigsafe");
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    poses_t poses = {0};
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, &poses);
    char url_arg[128], cfg[512], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/camera/camera.ini", tp_root());
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    pid_t cam = tp_spawnl(dir, "camera", "hil-camera", cfg, bundle, url_arg, NULL);
    int64_t seq = 1;
    feed_rig(lcm, HIL_RIG_STATE_T_STATE_SAFE, 3.0, &seq, &poses);
    int n_safe = poses.n;
    ck_assert_int_ge(n_safe, 4);
    for (int i = 0; i < n_safe; i++)
        ck_assert_int_ne(poses.status[i], HIL_CAMERA_POSE_T_STATUS_OK);
    feed_rig(lcm, HIL_RIG_STATE_T_STATE_TRACKING, 3.0, &seq, &poses);
    int ok = 0;
    for (int i = n_safe; i < poses.n; i++)
        ok += poses.status[i] == HIL_CAMERA_POSE_T_STATUS_OK;
    ck_assert_int_ge(ok, 3);
    kill(cam, SIGTERM);
    ck_assert_int_eq(tp_wait(cam, 10000000, lcm), 0);
    lcm_destroy(lcm);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

START_TEST(bad_config_is_one_line_and_help)
{
    char *dir = tp_dir_new("hil-test-camera-cfg");
    char *bad = g_build_filename(dir, "bad.ini", NULL);
    char *src = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    GString *s = g_string_new(text);
    char *at = strstr(s->str, "\nfx = 1000");
    ck_assert_ptr_nonnull(at);
    int line = 2;
    for (char *q = s->str; q < at; q++)
        line += *q == '\n';
    g_string_insert(s, (gssize)(at - s->str) + 6, "-");
    ck_assert(g_file_set_contents(bad, s->str, -1, NULL));
    char cfg[600];
    g_snprintf(cfg, sizeof cfg, "--config=%s", bad);
    pid_t p = tp_spawnl(dir, "bad", "hil-camera", cfg, "--lcm-url=udpm://239.255.76.69:7999?ttl=0", NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 2);
    char *err = tp_read(dir, "bad", "err");
    char want[64];
    g_snprintf(want, sizeof want, ":%d: [camera] fx:", line);
    ck_assert_msg(strstr(err, want) != NULL, "'%s' lacks '%s'", err, want);
    ck_assert_int_eq((int)(strchr(err, '\n') - err), (int)strlen(err) - 1); /* one line */
    g_free(err);
    p = tp_spawnl(dir, "help", "hil-camera", "--help", NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 0);
    char *out = tp_read(dir, "help", "out");
    ck_assert_ptr_nonnull(strstr(out, "--save-frames"));
    ck_assert_ptr_nonnull(strstr(out, "--seed"));
    ck_assert_ptr_nonnull(strstr(out, "--clock"));
    g_free(out);
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
    g_free(bad);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(tagpose_on_png_and_jpeg)
{
    setenv("LP_NUM_THREADS", "1", 0);
    GError *err = NULL;
    char *cam_ini = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    char *bun_ini = g_build_filename(tp_root(), "config/camera/bundle.ini", NULL);
    hil_config_t *c = hil_config_load(cam_ini, &err);
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t dc;
    camera_pose_cfg_t pc;
    ck_assert_int_eq(camera_config_load(c, &K, &sensor, &scene, &dc, &pc, &err), 0);
    hil_config_destroy(c);
    c = hil_config_load(bun_ini, &err);
    camera_bundle_t b;
    ck_assert_int_eq(camera_bundle_load(c, &b, &err), 0);
    hil_config_destroy(c);
    camera_sim_t *sim = camera_sim_create(&K, &b, &scene, &err);
    ck_assert_ptr_nonnull(sim);
    uint8_t *img = malloc((size_t)K.width * (size_t)K.height);
    hil_rand_t rng;
    hil_rand_seed(&rng, 8, 1);
    char *dir = tp_dir_new("hil-test-tagpose");
    const char *ext[] = {"png", "jpg"};
    for (int k = 0; k < 2; k++) {
        hil_xform_t T = hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.1, -0.25 + 0.4 * k, 0.05))),
                                  hil_v3(0.02 - 0.03 * k, -0.01, 0.45 + 0.2 * k));
        ck_assert_int_eq(camera_sim_image(sim, T, img), 0);
        camera_noise_apply(&sensor, img, K.width * K.height, &rng);
        char *path = g_strdup_printf("%s/frame.%s", dir, ext[k]);
        ck_assert_int_eq(camera_image_write(path, img, K.width, K.height), 0);
        char cam_arg[600], bun_arg[600];
        g_snprintf(cam_arg, sizeof cam_arg, "--camera=%s", cam_ini);
        g_snprintf(bun_arg, sizeof bun_arg, "--bundle=%s", bun_ini);
        pid_t p = tp_spawnl(dir, "tagpose", "hil-tagpose", path, cam_arg, bun_arg, "--json", NULL);
        ck_assert_int_eq(tp_wait(p, 60000000, NULL), 0);
        char *out = tp_read(dir, "tagpose", "out");
        const char *bp = strstr(out, "\"bundle\": {\"status\": \"ok\", \"n_tags\": 5, \"pose\": {\"p\": [");
        ck_assert_msg(bp != NULL, "%s: %s", ext[k], out);
        double x, y, z;
        ck_assert_int_eq(sscanf(strchr(bp, '[') + 1, "%lf, %lf, %lf", &x, &y, &z), 3);
        double e = sqrt(pow(x - T.p.x, 2) + pow(y - T.p.y, 2) + pow(z - T.p.z, 2));
        ck_assert_msg(e < 0.5e-3, "%s: bundle position error %.3f mm", ext[k], e * 1e3);
        /* every tag's four corners are printed */
        int n_corners = 0;
        for (const char *q = out; (q = strstr(q, "\"corners\"")); q++)
            n_corners++;
        ck_assert_int_eq(n_corners, 5);
        g_free(out);
        g_free(path);
    }
    char *bad = g_strdup_printf("%s/bad.png", dir);
    ck_assert(g_file_set_contents(bad, "not an image", -1, NULL));
    pid_t p = tp_spawnl(dir, "bad", "hil-tagpose", bad, NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 2);
    char *e = tp_read(dir, "bad", "err");
    ck_assert_ptr_nonnull(strstr(e, "cannot read the image"));
    ck_assert_int_eq((int)(strchr(e, '\n') - e), (int)strlen(e) - 1);
    g_free(e);
    g_free(bad);
    tp_dir_remove(dir);
    free(img);
    camera_sim_destroy(sim);
    g_free(cam_ini);
    g_free(bun_ini);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("camera_proc");
    TCase *tc = tcase_create("proc");
    tcase_set_timeout(tc, 900);
    tcase_add_test(tc, lockstep_repeats_and_loses_and_recovers);
    tcase_add_test(tc, bad_rig_state_counted_and_stale_input);
    tcase_add_test(tc, rig_not_tracking_gives_no_pose);
    tcase_add_test(tc, bad_config_is_one_line_and_help);
    tcase_add_test(tc, tagpose_on_png_and_jpeg);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
