/* hil-camera's frame sources (camera/source.h, issue 22 items 3-4):
 *  - gige: Aravis's own fake GigE Vision camera (ArvGvFakeCamera) on
 *    127.0.0.1, its frames filled by a callback with images of the render
 *    source at seeded random poses: every frame through Aravis is one of
 *    them byte for byte, and its pose is within 0.1 mm (and 0.1 mrad) of
 *    the render source's pose of the same image; its stamps are the fake
 *    camera's clock mapped to the host's, no later than their arrival;
 *  - files: a lockstep run's full-resolution CAMERA_IMAGE frames, logged
 *    and extracted by hil-camframes (equal, pixel for pixel, to what
 *    hil-camera --save-frames wrote of the same frames), replayed by
 *    hil-camera's files source reproduce the run's CAMERA_POSE payloads,
 *    frame for frame, with the recorded spacing of the stamps; then the
 *    source's end is STALE_INPUT, counted;
 *  - files from a video: the same frames written by hil-camframes --video
 *    as one FFV1 video (lossless): through its index every frame is the
 *    PNG's pixel for pixel with the recorded stamps, the bare video's
 *    frames too at k / fps, and hil-camera replaying the bare video
 *    reproduces the run's CAMERA_POSE payloads exactly, the stamps one
 *    offset from the recorded ones (the run's frames are evenly spaced);
 *  - v4l2: on a /dev/video* device three frames with increasing stamps;
 *    without one the test prints why it is skipped (and a missing device
 *    is a clear error);
 *  - the stamp mapping over seeded random delays: never after the arrival,
 *    its error the smallest delay seen; bad [source] keys are one line
 *    FILE:LINE; hil-camframes --help. */
#include "tests/testproc.h"

#include <arv.h>
#include <glib/gstdio.h>
#include <glob.h>
#include <lcm/eventlog.h>
#include <math.h>

#include "camera/camera.h"
#include "camera/camera_app.h"
#include "camera/lsan_mesa.h"
#include "camera/source.h"
#include "hil/hil_camera_image_t.h"
#include "hil/hil_camera_pose_t.h"

typedef struct setup {
    camera_app_t *a; /* the shipped config, read as hil-camera reads it */
    camera_measurer_t m;
    camera_detection_t det[CAMERA_MAX_DETECTIONS];
} setup_t;

static void setup_open(setup_t *s)
{
    s->a = g_new0(camera_app_t, 1);
    GError *err = NULL;
    char *p = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    ck_assert_msg(camera_app_config_read(p, s->a, &err) == 0, "%s", err ? err->message : "");
    g_free(p);
    p = g_build_filename(tp_root(), "config/camera/bundle.ini", NULL);
    hil_config_t *c = hil_config_load(p, &err);
    ck_assert_ptr_nonnull(c);
    ck_assert_int_eq(camera_bundle_load(c, &s->a->bundle, &err), 0);
    hil_config_destroy(c);
    g_free(p);
    s->m = (camera_measurer_t){
        &s->a->K, &s->a->bundle, &s->a->det_cfg, &s->a->pose_cfg, camera_detector_create(&s->a->det_cfg), 0};
}

static void setup_close(setup_t *s)
{
    camera_detector_destroy(s->m.det);
    g_free(s->a);
}

static int measure(setup_t *s, const uint8_t *img, camera_pose_t *pose)
{
    int n = 0;
    return camera_measure(&s->m, img, NULL, s->det, &n, NULL, pose);
}

/* ---- gige through Aravis's fake camera ------------------------------------ */

#define N_IMAGES 4

typedef struct fill {
    GMutex mu;
    uint8_t *img[N_IMAGES];
    int w, h, next;
    long filled;
} fill_t;

/* The fake camera's thread: the next of the rendered images into the buffer. */
static void fill_cb(ArvBuffer *b, void *user, guint32 exposure_us, guint32 gain, ArvPixelFormat pf)
{
    (void)exposure_us;
    (void)gain;
    fill_t *f = user;
    int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    uint8_t *data = (uint8_t *)arv_buffer_get_data(b, NULL);
    g_mutex_lock(&f->mu);
    if (pf == ARV_PIXEL_FORMAT_MONO_8 && w == f->w && h == f->h && data) {
        memcpy(data, f->img[f->next], (size_t)w * (size_t)h);
        f->next = (f->next + 1) % N_IMAGES;
        f->filled++;
    }
    g_mutex_unlock(&f->mu);
}

/* A camera at 0.45 to 0.9 m, 0 to 25 deg off the bundle's normal, the bundle within the view. */
static hil_xform_t random_view(hil_rand_t *r)
{
    double d = 0.45 + 0.45 * hil_rand_uniform(r), a = 0.44 * hil_rand_uniform(r), phi = 2 * M_PI * hil_rand_uniform(r);
    hil_mat3_t R_MC = hil_quat_to_mat3(hil_quat_exp(hil_v3(a * cos(phi), a * sin(phi), 0.3 * hil_rand_normal(r))));
    hil_vec3_t c_M = hil_m3_mul_v(R_MC, hil_v3(0, 0, -d));
    return hil_xform_inverse(hil_xform(R_MC, c_M));
}

static double rot_diff(hil_mat3_t A, hil_mat3_t B)
{
    return hil_v3_norm(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(A, hil_m3_transpose(B)))));
}

START_TEST(gige_fake_camera_gives_the_render_pose)
{
    setup_t s;
    setup_open(&s);
    const camera_app_t *a = s.a;
    const int W = a->K.width, H = a->K.height;
    /* the render source's images at seeded random poses, and their poses */
    GError *err = NULL;
    camera_source_cfg_t rc = {.kind = CAMERA_SOURCE_RENDER};
    camera_source_t *render = camera_source_open(&rc, &a->K, &a->bundle, &a->scene, 7, &err);
    ck_assert_msg(render != NULL, "%s", err ? err->message : "");
    fill_t f = {.w = W, .h = H};
    g_mutex_init(&f.mu);
    camera_pose_t want[N_IMAGES];
    hil_rand_t r;
    hil_rand_seed(&r, 22, hil_rand_hash("test_camsource"));
    for (int i = 0; i < N_IMAGES; i++) {
        hil_xform_t T = random_view(&r);
        camera_band_t band = {0, H, T, T, T, 1};
        camera_source_req_t req = {&band, 1, &a->sensor, 1000, 0};
        int64_t t;
        f.img[i] = g_malloc((size_t)W * (size_t)H);
        ck_assert_int_eq(camera_source_next(render, &req, f.img[i], &t, &err), 0);
        ck_assert_int_eq(t, 1000); /* render: the schedule's stamp */
        ck_assert_int_eq(measure(&s, f.img[i], &want[i]), CAMERA_OK);
    }
    camera_source_destroy(render);

    ArvGvFakeCamera *fake = arv_gv_fake_camera_new("127.0.0.1", "HILTEST");
    ck_assert_msg(fake && arv_gv_fake_camera_is_running(fake),
                  "Aravis's fake GigE Vision camera did not start on 127.0.0.1 (its GVCP port 3956 taken?)");
    arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(fake), fill_cb, &f);
    camera_source_cfg_t gc = {.kind = CAMERA_SOURCE_GIGE, .device = "127.0.0.1", .timeout_s = 3, .frame_rate = 20};
    const int64_t t_open = g_get_real_time(); /* the fake camera's clock is the host's */
    camera_source_t *gige = camera_source_open(&gc, &a->K, &a->bundle, &a->scene, 0, &err);
    ck_assert_msg(gige != NULL, "%s", err ? err->message : "");
    uint8_t *img = g_malloc((size_t)W * (size_t)H);
    int seen[N_IMAGES] = {0};
    int64_t last = INT64_MIN;
    double worst_mm = 0, worst_mrad = 0;
    for (int k = 0; k < 8; k++) {
        camera_source_req_t req = {NULL, 0, NULL, 0, 0}; /* host_to_bus 0: stamps in the host's epoch clock */
        int64_t t;
        int rc2 = camera_source_next(gige, &req, img, &t, &err);
        ck_assert_msg(rc2 == 0, "frame %d: %s", k, err ? err->message : "");
        int64_t now = g_get_real_time();
        /* the device's clock mapped through the smallest delay: never after the arrival, never before
         * the acquisition started */
        ck_assert_int_le(t, now);
        ck_assert_int_ge(t, t_open);
        ck_assert_int_gt(t, last);
        last = t;
        int which = -1;
        for (int i = 0; i < N_IMAGES; i++)
            if (memcmp(img, f.img[i], (size_t)W * (size_t)H) == 0)
                which = i;
        ck_assert_msg(which >= 0, "frame %d is none of the rendered images (%ld filled%s)", k, f.filled,
                      f.filled ? ""
                               : ": another GigE Vision device answers on 127.0.0.1, a leftover "
                                 "arv-fake-gv-camera-0.8?");
        seen[which]++;
        camera_pose_t got;
        ck_assert_int_eq(measure(&s, img, &got), CAMERA_OK);
        double mm = hil_v3_norm(hil_v3_sub(got.T_CM.p, want[which].T_CM.p)) * 1e3;
        double mrad = rot_diff(got.T_CM.R, want[which].T_CM.R) * 1e3;
        worst_mm = fmax(worst_mm, mm);
        worst_mrad = fmax(worst_mrad, mrad);
    }
    camera_source_destroy(gige);
    g_object_unref(fake);
    int distinct = 0;
    for (int i = 0; i < N_IMAGES; i++)
        distinct += seen[i] > 0;
    printf("gige: 8 frames through Aravis's fake camera, %d distinct images, %ld filled, worst %.6f mm %.6f mrad\n",
           distinct, f.filled, worst_mm, worst_mrad);
    ck_assert_int_ge(distinct, 2); /* the frames follow the camera's fills (not one image held) */
    ck_assert(worst_mm < 0.1);
    ck_assert(worst_mrad < 0.1);
    for (int i = 0; i < N_IMAGES; i++)
        g_free(f.img[i]);
    g_free(img);
    g_mutex_clear(&f.mu);
    setup_close(&s);
}
END_TEST

/* ---- the stamp mapping ------------------------------------------------------ */

START_TEST(stamp_map_is_the_smallest_delay)
{
    hil_rand_t r;
    for (uint64_t seed = 1; seed <= 50; seed++) {
        hil_rand_seed(&r, seed, hil_rand_hash("stamp_map"));
        camera_stamp_map_t m = {0};
        int64_t dev0 = (int64_t)(hil_rand_uniform(&r) * 1e12), offset = (int64_t)(hil_rand_normal(&r) * 1e9);
        int64_t host_to_bus = (int64_t)(hil_rand_normal(&r) * 1e6), min_delay = INT64_MAX;
        for (int k = 0; k < 40; k++) {
            int64_t dev = dev0 + k * 33333;
            int64_t delay = 100 + (int64_t)(hil_rand_uniform(&r) * 20000); /* us, transfer */
            min_delay = delay < min_delay ? delay : min_delay;
            int64_t bus = camera_stamp_map_apply(&m, dev, dev + offset + delay, host_to_bus);
            int64_t truth = dev + offset + host_to_bus; /* the frame's time on the bus */
            ck_assert_int_ge(bus - truth, 0);
            ck_assert_int_eq(bus - truth, min_delay);
        }
    }
}
END_TEST

/* ---- files: a run's frames recorded, extracted and replayed --------------------- */

#define MAX_POSES 32

typedef struct poses {
    int n;
    hil_camera_pose_t m[MAX_POSES];
    lcm_eventlog_t *log; /* CAMERA_IMAGE written here when set */
    int n_images;
} poses_t;

static void on_pose(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    poses_t *p = user;
    if (p->n >= MAX_POSES || hil_camera_pose_t_decode(rbuf->data, 0, (int)rbuf->data_size, &p->m[p->n]) < 0)
        return;
    p->n++;
}

static void on_image(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    poses_t *p = user;
    lcm_eventlog_event_t ev = {.eventnum = p->n_images,
                               .timestamp = rbuf->recv_utime,
                               .channellen = (int32_t)strlen(channel),
                               .datalen = (int32_t)rbuf->data_size,
                               .channel = (char *)channel,
                               .data = rbuf->data};
    ck_assert_int_eq(lcm_eventlog_write_event(p->log, &ev), 0);
    p->n_images++;
}

static void poses_free(poses_t *p)
{
    for (int i = 0; i < p->n; i++)
        hil_camera_pose_t_decode_cleanup(&p->m[i]);
}

/* A lockstep run of 2.2 s: hil-camera with config cfg (and with_feed:
 * hil-rigfeed's approach, 0.7 -> 0.5 m) and extra (an option or NULL); its
 * CAMERA_POSE into *p, CAMERA_IMAGE into log when given. hil-camera's stdout
 * into *out (g_free). */
static void run_camera(int port, const char *cfg, int with_feed, const char *extra, const char *log, poses_t *p,
                       char **out)
{
    memset(p, 0, sizeof *p);
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-camsource");
    /* a full-resolution frame is 1.2 MB: a socket buffer of several (the kernel caps it at net.core.rmem_max) */
    g_autofree char *big = g_strdup_printf("%s&recv_buf_size=8388608", url);
    lcm_t *lcm = lcm_create(big);
    ck_assert_ptr_nonnull(lcm);
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, p);
    if (log) {
        p->log = lcm_eventlog_create(log, "w");
        ck_assert_ptr_nonnull(p->log);
        lcm_subscribe(lcm, "CAMERA_IMAGE", on_image, p);
    }
    char url_arg[128], cfg_arg[1024], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(cfg_arg, sizeof cfg_arg, "--config=%s", cfg);
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    pid_t feed = with_feed ? tp_spawnl(dir, "feed", "hil-rigfeed", "--clock=lockstep", "--rate=50", "--from=0.7",
                                       "--to=0.5", "--approach=2", url_arg, NULL)
                           : 0;
    pid_t cam =
        tp_spawnl(dir, "camera", "hil-camera", "--clock=lockstep", cfg_arg, bundle, "--seed=5", url_arg, extra, NULL);
    pid_t clock = tp_spawnl(dir, "clock", "hil-clock",
                            with_feed ? "--participants=hil-rigfeed,hil-camera" : "--participants=hil-camera",
                            "--duration=2.2", "--timeout=30", url_arg, NULL);
    int rc_clock = tp_wait(clock, 120 * 1000000LL, lcm);
    int rc_feed = with_feed ? tp_wait(feed, 20 * 1000000LL, lcm) : 0;
    int rc_cam = tp_wait(cam, 20 * 1000000LL, lcm);
    tp_pump(lcm, 300);
    if (rc_clock || rc_cam || rc_feed) {
        char *e = tp_read(dir, "camera", "err");
        fprintf(stderr, "hil-camera %d: %s\n", rc_cam, e);
        g_free(e);
    }
    ck_assert_int_eq(rc_clock, 0);
    ck_assert_int_eq(rc_feed, 0);
    ck_assert_int_eq(rc_cam, 0);
    *out = tp_read(dir, "camera", "out");
    if (p->log)
        lcm_eventlog_destroy(p->log);
    p->log = NULL;
    lcm_destroy(lcm);
    tp_dir_remove(dir);
    g_free(url);
}

/* The shipped camera config with text appended (a [source] in it replacing the shipped one) and from
 * replaced by to (from may be NULL), into path. */
static void write_config(const char *path, const char *from, const char *to, const char *append)
{
    char *src = g_build_filename(tp_root(), "config/camera/camera.ini", NULL), *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    GString *s = g_string_new(text);
    char *group = strstr(append, "[source]") ? strstr(s->str, "\n[source]") : NULL;
    if (group) /* the shipped [source] (the last group) gives way to the appended one */
        g_string_truncate(s, (gsize)(group - s->str) + 1);
    if (from) {
        char *at = strstr(s->str, from);
        ck_assert_ptr_nonnull(at);
        gssize pos = at - s->str;
        g_string_erase(s, pos, (gssize)strlen(from));
        g_string_insert(s, pos, to);
    }
    g_string_append(s, append);
    ck_assert(g_file_set_contents(path, s->str, -1, NULL));
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
}

static int pose_equal(const hil_camera_pose_t *x, const hil_camera_pose_t *y)
{
    return x->status == y->status && x->n_tags == y->n_tags && x->n_corners == y->n_corners &&
           !memcmp(x->p_CM, y->p_CM, sizeof x->p_CM) && !memcmp(x->q_CM, y->q_CM, sizeof x->q_CM) &&
           x->reproj_rms_px == y->reproj_rms_px && !memcmp(x->cov, y->cov, sizeof x->cov);
}

/* The bytes of the files in dir (not below). */
static long long dir_bytes(const char *dir)
{
    GDir *d = g_dir_open(dir, 0, NULL);
    ck_assert_ptr_nonnull(d);
    long long n = 0;
    const char *name;
    while ((name = g_dir_read_name(d)) != NULL) {
        g_autofree char *p = g_build_filename(dir, name, NULL);
        GStatBuf st;
        if (g_stat(p, &st) == 0)
            n += (long long)st.st_size;
    }
    g_dir_close(d);
    return n;
}

/* Every frame of a files source on path (a directory or a video), its images appended to *imgs (W x H each)
 * and its stamps to *t, asked at 1000 us: the count. */
static int read_all(const char *path, int W, int H, GPtrArray *imgs, GArray *t)
{
    camera_source_cfg_t c = {.kind = CAMERA_SOURCE_FILES};
    g_strlcpy(c.path, path, sizeof c.path);
    GError *err = NULL;
    camera_source_t *src = camera_source_files_open(&c, W, H, &err);
    ck_assert_msg(src != NULL, "%s: %s", path, err ? err->message : "");
    int n = 0, rc;
    for (;;) {
        uint8_t *img = g_malloc((size_t)W * (size_t)H);
        camera_source_req_t req = {NULL, 0, NULL, 1000, 0};
        int64_t ts;
        rc = camera_source_next(src, &req, img, &ts, &err);
        if (rc != 0) {
            g_free(img);
            break;
        }
        g_ptr_array_add(imgs, img);
        g_array_append_val(t, ts);
        n++;
    }
    ck_assert_msg(rc == 1, "%s: %s", path, err ? err->message : ""); /* the end, not a failure */
    g_clear_error(&err);
    camera_source_destroy(src);
    return n;
}

/* The run's frames as one video (hil-camframes --video) into dir/video: through its index and bare, the frames
 * of the PNG directory png (pixel for pixel: FFV1 is lossless) with the index's stamps, resp. at k / fps. */
static void check_video(const char *log, const char *png, const char *dir, int W, int H)
{
    char *vdir = g_build_filename(dir, "video", NULL), *tmp = tp_dir_new("hil-test-camframes-video");
    pid_t x = tp_spawnl(tmp, "video", "hil-camframes", log, "--out", vdir, "--video=frames.mkv", "--width=1280",
                        "--height=960", NULL);
    ck_assert_int_eq(tp_wait(x, 60 * 1000000LL, NULL), 0);
    char *out = tp_read(tmp, "video", "out");
    double fps = 0;
    long n_uneven = -1;
    const char *at = strstr(out, " fps ");
    ck_assert_msg(at && sscanf(at, " fps %lf uneven %ld", &fps, &n_uneven) == 2, "%s", out);
    ck_assert_int_eq(n_uneven, 0); /* lockstep frames at the camera's rate */
    /* a name that is no .mkv or .avi is refused */
    x = tp_spawnl(tmp, "badname", "hil-camframes", log, "--out", vdir, "--video=frames.mp4", NULL);
    ck_assert_int_eq(tp_wait(x, 60 * 1000000LL, NULL), 1);
    g_free(out);
    tp_dir_remove(tmp);

    GPtrArray *a = g_ptr_array_new_with_free_func(g_free), *b = g_ptr_array_new_with_free_func(g_free),
              *c = g_ptr_array_new_with_free_func(g_free);
    GArray *ta = g_array_new(FALSE, FALSE, sizeof(int64_t)), *tb = g_array_new(FALSE, FALSE, sizeof(int64_t)),
           *tc = g_array_new(FALSE, FALSE, sizeof(int64_t));
    char *bare = g_build_filename(vdir, "frames.mkv", NULL);
    int n = read_all(png, W, H, a, ta);
    ck_assert_int_ge(n, 6);
    ck_assert_int_eq(read_all(vdir, W, H, b, tb), n);
    ck_assert_int_eq(read_all(bare, W, H, c, tc), n);
    for (int k = 0; k < n; k++) {
        ck_assert_msg(memcmp(a->pdata[k], b->pdata[k], (size_t)W * (size_t)H) == 0, "video frame %d differs", k);
        ck_assert_msg(memcmp(a->pdata[k], c->pdata[k], (size_t)W * (size_t)H) == 0, "bare video frame %d differs", k);
        /* the index's stamps (the PNGs'), and the bare video's k / fps from the first request */
        ck_assert_int_eq(g_array_index(tb, int64_t, k), g_array_index(ta, int64_t, k));
        ck_assert_int_eq(g_array_index(tc, int64_t, k), 1000 + llround(k * 1e6 / fps));
    }
    printf("files video: %d frames in FFV1 at %.3f Hz, pixel for pixel the PNGs'; %lld bytes of PNGs, %lld of video\n",
           n, fps, dir_bytes(png), dir_bytes(vdir));
    g_ptr_array_free(a, TRUE);
    g_ptr_array_free(b, TRUE);
    g_ptr_array_free(c, TRUE);
    g_array_free(ta, TRUE);
    g_array_free(tb, TRUE);
    g_array_free(tc, TRUE);
    g_free(bare);
    g_free(vdir);
}

START_TEST(files_replay_reproduces_the_run)
{
    char *dir = tp_dir_new("hil-test-camsource-files");
    char *cfg = g_build_filename(dir, "record.ini", NULL);
    /* every frame at full resolution on CAMERA_IMAGE */
    write_config(cfg, "image_every = 4\nimage_scale = 4", "image_every = 1\nimage_scale = 1", "");
    char *saved = g_build_filename(dir, "saved", NULL), *frames = g_build_filename(dir, "frames", NULL);
    char *log = g_build_filename(dir, "run.lcmlog", NULL);
    ck_assert_int_eq(g_mkdir(saved, 0755), 0);
    g_autofree char *save_arg = g_strdup_printf("--save-frames=%s", saved);
    poses_t rec, rep;
    char *out = NULL;
    run_camera(11, cfg, 1, save_arg, log, &rec, &out);
    g_free(out);
    int n_rendered = 0;
    for (int i = 0; i < rec.n; i++)
        n_rendered += rec.m[i].frame_seq >= 0;
    ck_assert_int_ge(n_rendered, 6); /* 2.2 s at 4 Hz, the first frame before any RIG_STATE */
    ck_assert_int_eq(rec.n_images, n_rendered);

    /* hil-camframes: the log's frames, each as --save-frames wrote it */
    char *tmp = tp_dir_new("hil-test-camframes");
    pid_t x = tp_spawnl(tmp, "frames", "hil-camframes", log, "--out", frames, "--width=1280", "--height=960", NULL);
    ck_assert_int_eq(tp_wait(x, 60 * 1000000LL, NULL), 0);
    for (int i = 0; i < rec.n; i++) {
        if (rec.m[i].frame_seq < 0)
            continue;
        g_autofree char *name = camera_frames_name(rec.m[i].frame_seq);
        g_autofree char *pa = g_build_filename(frames, name, NULL), *pb = g_build_filename(saved, name, NULL);
        uint8_t *ia = NULL, *ib = NULL;
        int wa, ha, wb, hb;
        ck_assert_int_eq(camera_image_read(pa, &ia, &wa, &ha), 0);
        ck_assert_int_eq(camera_image_read(pb, &ib, &wb, &hb), 0);
        ck_assert(wa == wb && ha == hb && memcmp(ia, ib, (size_t)wa * (size_t)ha) == 0);
        g_free(ia);
        g_free(ib);
    }
    /* a directory of another size is refused by the files source with both sizes */
    x = tp_spawnl(tmp, "frames_small", "hil-camframes", log, "--out", frames, "--width=320", "--height=240", NULL);
    ck_assert_int_eq(tp_wait(x, 60 * 1000000LL, NULL), 1);
    tp_dir_remove(tmp);
    check_video(log, frames, dir, 1280, 960);

    /* the replay: the files source in place of the render, no rig */
    char *cfg2 = g_build_filename(dir, "replay.ini", NULL);
    g_autofree char *src = g_strdup_printf("\n[source]\nkind = files\npath = %s\n", frames);
    write_config(cfg2, NULL, NULL, src);
    run_camera(12, cfg2, 0, NULL, NULL, &rep, &out);
    int j = 0, n_stale_after = 0;
    int64_t d0 = 0;
    for (int i = 0; i < rec.n; i++) {
        if (rec.m[i].frame_seq < 0)
            continue;
        ck_assert_int_lt(j, rep.n);
        const hil_camera_pose_t *y = &rep.m[j++];
        ck_assert_msg(pose_equal(&rec.m[i], y), "frame %lld: replayed status %d z %.6f, recorded %d z %.6f",
                      (long long)rec.m[i].frame_seq, y->status, y->p_CM[2], rec.m[i].status, rec.m[i].p_CM[2]);
        /* the recorded spacing: one offset for all */
        if (j == 1)
            d0 = y->utime - rec.m[i].utime;
        ck_assert_int_eq(y->utime - rec.m[i].utime, d0);
    }
    for (; j < rep.n; j++)
        n_stale_after += rep.m[j].status == HIL_CAMERA_POSE_T_STATUS_STALE_INPUT;
    ck_assert_int_ge(n_stale_after, 1); /* the files' end */
    long no_frame = -1;
    const char *cs = strstr(out, "camera_source files no_frame ");
    ck_assert_msg(cs != NULL, "%s", out);
    ck_assert_int_eq(sscanf(cs, "camera_source files no_frame %ld", &no_frame), 1);
    ck_assert_int_eq(no_frame, n_stale_after);
    /* --save-frames' directory (its index.csv) replays the same */
    poses_t rep2;
    char *out2 = NULL;
    g_autofree char *src2 = g_strdup_printf("\n[source]\nkind = files\npath = %s\n", saved);
    write_config(cfg2, NULL, NULL, src2);
    run_camera(13, cfg2, 0, NULL, NULL, &rep2, &out2);
    ck_assert_int_eq(rep2.n, rep.n);
    for (int i = 0; i < rep.n; i++)
        ck_assert(pose_equal(&rep.m[i], &rep2.m[i]) && rep.m[i].utime == rep2.m[i].utime);
    g_free(out2);
    poses_free(&rep2);
    /* the bare video (no index: the video's own times) replays the same poses, the stamps one offset from the
     * recorded */
    g_autofree char *src3 = g_strdup_printf("\n[source]\nkind = files\npath = %s/video/frames.mkv\n", dir);
    write_config(cfg2, NULL, NULL, src3);
    run_camera(15, cfg2, 0, NULL, NULL, &rep2, &out2);
    ck_assert_int_eq(rep2.n, rep.n);
    for (int i = 0; i < rep.n; i++)
        ck_assert_msg(pose_equal(&rep.m[i], &rep2.m[i]) && rep2.m[i].utime - rep.m[i].utime == 0,
                      "pose %d: status %d z %.6f at %lld, from the PNGs %d z %.6f at %lld", i, rep2.m[i].status,
                      rep2.m[i].p_CM[2], (long long)rep2.m[i].utime, rep.m[i].status, rep.m[i].p_CM[2],
                      (long long)rep.m[i].utime);
    g_free(out2);
    poses_free(&rep2);
    printf("files: %d recorded frames replayed, poses identical, stamps offset %lld us, then %d stale\n", n_rendered,
           (long long)d0, n_stale_after);
    g_free(out);
    poses_free(&rec);
    poses_free(&rep);
    g_free(cfg);
    g_free(cfg2);
    g_free(saved);
    g_free(frames);
    g_free(log);
    tp_dir_remove(dir);
}
END_TEST

/* hil-camera end to end with [source] kind = gige: Aravis's fake camera
 * (in this process, on 127.0.0.1) sends one rendered image; every
 * CAMERA_POSE is OK, within 0.1 mm of the render source's pose of that
 * image, and stamped from the camera's clock (not on the 4 Hz grid). */
START_TEST(hil_camera_with_the_fake_gige_camera)
{
    setup_t s;
    setup_open(&s);
    const camera_app_t *a = s.a;
    const int W = a->K.width, H = a->K.height;
    GError *err = NULL;
    camera_source_cfg_t rc = {.kind = CAMERA_SOURCE_RENDER};
    camera_source_t *render = camera_source_open(&rc, &a->K, &a->bundle, &a->scene, 9, &err);
    ck_assert_msg(render != NULL, "%s", err ? err->message : "");
    hil_rand_t r;
    hil_rand_seed(&r, 23, hil_rand_hash("test_camsource"));
    hil_xform_t T = random_view(&r);
    camera_band_t band = {0, H, T, T, T, 1};
    camera_source_req_t req = {&band, 1, &a->sensor, 0, 0};
    int64_t t;
    fill_t f = {.w = W, .h = H};
    g_mutex_init(&f.mu);
    for (int i = 0; i < N_IMAGES; i++)
        f.img[i] = g_malloc((size_t)W * (size_t)H);
    ck_assert_int_eq(camera_source_next(render, &req, f.img[0], &t, &err), 0);
    for (int i = 1; i < N_IMAGES; i++)
        memcpy(f.img[i], f.img[0], (size_t)W * (size_t)H);
    camera_source_destroy(render);
    camera_pose_t want;
    ck_assert_int_eq(measure(&s, f.img[0], &want), CAMERA_OK);

    ArvGvFakeCamera *fake = arv_gv_fake_camera_new("127.0.0.1", "HILPROC");
    ck_assert_msg(fake && arv_gv_fake_camera_is_running(fake), "the fake GigE Vision camera did not start");
    arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(fake), fill_cb, &f);
    char *dir = tp_dir_new("hil-test-camsource-gige");
    char *cfg = g_build_filename(dir, "gige.ini", NULL);
    write_config(cfg, NULL, NULL, "\n[source]\nkind = gige\ndevice = 127.0.0.1\nframe_rate = 20\ntimeout = 3\n");
    poses_t p;
    char *out = NULL;
    run_camera(14, cfg, 0, NULL, NULL, &p, &out);
    g_object_unref(fake);
    ck_assert_int_ge(p.n, 5); /* 2.2 s at 4 Hz */
    double worst_mm = 0;
    int off_grid = 0;
    for (int i = 0; i < p.n; i++) {
        ck_assert_msg(p.m[i].status == HIL_CAMERA_POSE_T_STATUS_OK, "pose %d: status %d (%ld filled%s)", i,
                      p.m[i].status, f.filled,
                      f.filled ? ""
                               : ": another GigE Vision device answers on 127.0.0.1, a leftover "
                                 "arv-fake-gv-camera-0.8?");
        hil_vec3_t d = hil_v3_sub(hil_v3_load(p.m[i].p_CM), want.T_CM.p);
        worst_mm = fmax(worst_mm, hil_v3_norm(d) * 1e3);
        off_grid += (p.m[i].utime + 2000) % 250000 != 0;
    }
    printf("hil-camera gige: %d poses OK, worst %.6f mm from the render pose, %d stamped off the 4 Hz grid\n%s", p.n,
           worst_mm, off_grid, out);
    ck_assert(worst_mm < 0.1);
    ck_assert_int_ge(off_grid, p.n - 1); /* the device's stamps, not the schedule's */
    ck_assert_ptr_nonnull(strstr(out, "camera_source gige no_frame 0"));
    g_free(out);
    poses_free(&p);
    for (int i = 0; i < N_IMAGES; i++)
        g_free(f.img[i]);
    g_mutex_clear(&f.mu);
    g_free(cfg);
    tp_dir_remove(dir);
    setup_close(&s);
}
END_TEST

/* ---- v4l2 ---------------------------------------------------------------------- */

START_TEST(v4l2_device_or_skip)
{
    glob_t g;
    int found = glob("/dev/video*", 0, NULL, &g) == 0 ? (int)g.gl_pathc : 0;
    setup_t s;
    setup_open(&s);
    GError *err = NULL;
    camera_source_cfg_t c = {.kind = CAMERA_SOURCE_V4L2, .device = "/dev/video-hil-none"};
    ck_assert_ptr_null(camera_source_open(&c, &s.a->K, &s.a->bundle, &s.a->scene, 0, &err));
    ck_assert_ptr_nonnull(strstr(err->message, "/dev/video-hil-none"));
    g_clear_error(&err);
    if (!found) {
        printf("SKIP v4l2_device: no /dev/video* device on this machine (the missing-device error was checked)\n");
        fflush(stdout);
        setup_close(&s);
        return;
    }
    /* the first device at its own size: three frames, stamps increasing */
    g_strlcpy(c.device, g.gl_pathv[0], sizeof c.device);
    camera_intrinsics_t K = s.a->K;
    camera_source_t *src = camera_source_open(&c, &K, &s.a->bundle, &s.a->scene, 0, &err);
    if (!src) {
        /* not the [camera] size: the error names the device's, which is then used */
        int w = 0, h = 0;
        const char *at = err ? strstr(err->message, "format is ") : NULL;
        ck_assert_msg(at && sscanf(at, "format is %d x %d", &w, &h) == 2, "%s", err ? err->message : "");
        g_clear_error(&err);
        K.width = w;
        K.height = h;
        src = camera_source_open(&c, &K, &s.a->bundle, &s.a->scene, 0, &err);
    }
    ck_assert_msg(src != NULL, "%s: %s", c.device, err ? err->message : "");
    uint8_t *img = g_malloc((size_t)K.width * (size_t)K.height);
    int64_t last = INT64_MIN;
    for (int k = 0; k < 3; k++) {
        camera_source_req_t req = {NULL, 0, NULL, 0, 0};
        int64_t t;
        ck_assert_int_eq(camera_source_next(src, &req, img, &t, &err), 0);
        ck_assert_int_gt(t, last);
        last = t;
    }
    printf("v4l2: 3 frames of %d x %d from %s\n", K.width, K.height, c.device);
    g_free(img);
    camera_source_destroy(src);
    globfree(&g);
    setup_close(&s);
}
END_TEST

/* ---- config and --help ----------------------------------------------------------- */

START_TEST(bad_source_config_is_one_line)
{
    char *dir = tp_dir_new("hil-test-camsource-cfg");
    char *path = g_build_filename(dir, "cam.ini", NULL);
    static const struct {
        const char *text, *want;
    } cases[] = {
        {"\n[source]\nkind = firewire\n", "[source] kind: expected render, gige, v4l2 or files"},
        {"\n[source]\nkind = files\n", "[source] kind: expected a files source with [source] path"},
        {"\n[source]\nkind = files\npath = x\ntimeout = 2\n", "timeout"}, /* gige's key: nobody reads it */
        {"\n[source]\nkind = gige\ntimeout = 0\n", "[source] timeout: expected a wait of 0 to 60 s"},
        {"\n[source]\nkind = v4l2\nstamp_to_mid = 3\n", "[source] stamp_to_mid: expected -1 to 1 s"},
    };
    int lines = 0; /* the shipped file's lines before its [source] (which the cases replace) */
    {
        char *src = g_build_filename(tp_root(), "config/camera/camera.ini", NULL), *text = NULL;
        ck_assert(g_file_get_contents(src, &text, NULL, NULL));
        const char *end = strstr(text, "\n[source]");
        ck_assert_ptr_nonnull(end);
        for (const char *q = text; q < end; q++)
            lines += *q == '\n';
        g_free(text);
        g_free(src);
    }
    for (size_t i = 0; i < G_N_ELEMENTS(cases); i++) {
        write_config(path, NULL, NULL, cases[i].text);
        camera_app_t *a = g_new0(camera_app_t, 1);
        GError *err = NULL;
        ck_assert_int_eq(camera_app_config_read(path, a, &err), -1);
        ck_assert_msg(strstr(err->message, cases[i].want) != NULL, "%s", err->message);
        ck_assert_ptr_null(strchr(err->message, '\n'));
        /* FILE:LINE, the line in the appended [source] */
        const char *at = strstr(err->message, "cam.ini:");
        ck_assert_msg(at && atoi(at + 8) > lines, "%s", err->message);
        g_error_free(err);
        g_free(a);
    }
    /* render named, and no [source]: the same */
    write_config(path, NULL, NULL, "\n[source]\nkind = render\n");
    camera_app_t *a = g_new0(camera_app_t, 1);
    GError *err = NULL;
    ck_assert_int_eq(camera_app_config_read(path, a, &err), 0);
    ck_assert_int_eq(a->source.kind, CAMERA_SOURCE_RENDER);
    g_free(a);
    pid_t p = tp_spawnl(dir, "help", "hil-camframes", "--help", NULL);
    ck_assert_int_eq(tp_wait(p, 10 * 1000000LL, NULL), 0);
    char *help = tp_read(dir, "help", "out");
    ck_assert_ptr_nonnull(strstr(help, "index.csv"));
    g_free(help);
    p = tp_spawnl(dir, "nolog", "hil-camframes", "/nonexistent.lcmlog", "--out", dir, NULL);
    ck_assert_int_eq(tp_wait(p, 10 * 1000000LL, NULL), 1);
    g_free(path);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("camsource");
    TCase *tc = tcase_create("sources");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, stamp_map_is_the_smallest_delay);
    tcase_add_test(tc, bad_source_config_is_one_line);
    tcase_add_test(tc, v4l2_device_or_skip);
    tcase_add_test(tc, gige_fake_camera_gives_the_render_pose);
    tcase_add_test(tc, hil_camera_with_the_fake_gige_camera);
    tcase_add_test(tc, files_replay_reproduces_the_run);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
