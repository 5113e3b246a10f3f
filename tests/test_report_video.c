/* hil-report --video end to end on a fabricated log: a short clip at a
 * small size, read back by ffprobe (frame count, size, duration) and
 * decoded by ffmpeg, and one physical fact of the picture checked against
 * an independent projection: in every frame the pixel where PLANT_TRUTH's
 * target centroid projects through the space view's camera
 * (video_views.ini: the pinhole the video says it used) has the target's
 * colour, and the carrier's projected centre has not. The target moves
 * along a seeded random path, so each frame is a new position. ffmpeg is a
 * dependency (deps/debian.txt): without it the test fails and says why. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_math.h"
#include "common/hil_rand.h"
#include "testlog.h"
#include "testproc.h"

#define W 320
#define H 180
#define FPS 5.0
#define T_END 1.2  /* s, the last PLANT_TRUTH */
#define RATE 100.0 /* Hz, PLANT_TRUTH */

typedef struct path {
    hil_vec3_t p0, v; /* m, m/s: the target's centroid p0 + v t */
    hil_vec3_t w;     /* rad/s: its attitude exp(w t) */
} path_t;

static hil_vec3_t target_at(const path_t *p, double t) { return hil_v3_add(p->p0, hil_v3_scale(p->v, t)); }

static void write_log(const char *path, const path_t *p)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    ck_assert_ptr_nonnull(log);
    for (int k = 0; k <= (int)lround(T_END * RATE); k++) {
        double t = k / RATE;
        hil_plant_truth_t m;
        memset(&m, 0, sizeof m);
        m.utime = (int64_t)llround(t * 1e6);
        m.seq = k;
        m.q_IB[0] = m.q_IE[0] = 1.0;
        hil_v3_store(target_at(p, t), m.rt_I);
        hil_quat_store(hil_quat_exp(hil_v3_scale(p->w, t)), m.q_IT);
        testlog_truth(log, &m);
    }
    lcm_eventlog_destroy(log);
}

/* Program on PATH, else the test fails saying which package brings it. */
static void need(const char *prog)
{
    g_autofree char *p = g_find_program_in_path(prog);
    if (!p)
        ck_abort_msg("%s is not on PATH: install the Debian package ffmpeg (deps/debian.txt, `make deps`)", prog);
}

static char *run_out(const char *const *argv)
{
    gchar *out = NULL, *err = NULL;
    int status = 0;
    g_autoptr(GError) e = NULL;
    ck_assert_msg(g_spawn_sync(NULL, (char **)argv, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, &out, &err, &status, &e),
                  "%s: %s", argv[0], e ? e->message : "");
    ck_assert_msg(g_spawn_check_wait_status(status, NULL), "%s failed: %s", argv[0], err);
    g_free(err);
    return out;
}

/* The value of key=... in ffprobe's default output. */
static double probe_value(const char *text, const char *key)
{
    g_autofree char *k = g_strdup_printf("%s=", key);
    const char *p = strstr(text, k);
    ck_assert_msg(p, "ffprobe printed no %s: %s", key, text);
    return g_ascii_strtod(p + strlen(k), NULL);
}

/* The 3 x 3 mean colour about (u, v) of frame f of the decoded video. */
static void mean_rgb(const uint8_t *rgb, int f, double u, double v, double out[3])
{
    int cu = (int)lround(u), cv = (int)lround(v);
    out[0] = out[1] = out[2] = 0;
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            const uint8_t *px = rgb + (((size_t)f * H + (size_t)(cv + dy)) * W + (size_t)(cu + dx)) * 3;
            for (int c = 0; c < 3; c++)
                out[c] += px[c] / 9.0;
        }
}

static int is_target_colour(const double c[3]) { return c[1] > 60 && c[1] > c[0] + 25 && c[1] > c[2] + 15; }

START_TEST(video_frames_size_duration_and_target_where_truth_projects)
{
    need("ffmpeg");
    need("ffprobe");
    hil_rand_t rng;
    hil_rand_seed(&rng, 23, (uint64_t)_i);
    path_t p;
    double az = 2 * M_PI * hil_rand_uniform(&rng), d = 4.0 + hil_rand_uniform(&rng);
    p.p0 = hil_v3(d * cos(az), d * sin(az), 2 * hil_rand_uniform(&rng) - 1);
    p.v = hil_v3(0.3 * hil_rand_normal(&rng), 0.3 * hil_rand_normal(&rng), 0.3 * hil_rand_normal(&rng));
    p.w = hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng));

    char *dir = tp_dir_new("hil-report-video");
    g_autofree char *log = g_build_filename(dir, "run.lcmlog", NULL);
    g_autofree char *out = g_build_filename(dir, "out", NULL);
    write_log(log, &p);
    const char *args[] = {
        log, "--out", out, "--no-figures", "--video", "--video-width=320", "--video-height=180", "--video-fps=5", NULL};
    pid_t pid = tp_spawn(dir, "report", "hil-report", args);
    int rc = tp_wait(pid, 120 * 1000000LL, NULL);
    g_autofree char *err = tp_read(dir, "report", "err");
    ck_assert_msg(rc == 0, "hil-report --video exit %d: %s", rc, err);
    g_autofree char *mp4 = g_build_filename(out, "video.mp4", NULL);

    /* frames at 0, 0.2, ..., 1.2 s: 7, shown 1 / FPS each */
    const int n = (int)floor(T_END * FPS + 1e-9) + 1;
    const char *probe[] = {"ffprobe",
                           "-v",
                           "error",
                           "-count_frames",
                           "-select_streams",
                           "v:0",
                           "-show_entries",
                           "stream=width,height,nb_read_frames,duration",
                           "-of",
                           "default=noprint_wrappers=1",
                           mp4,
                           NULL};
    g_autofree char *info = run_out(probe);
    ck_assert_int_eq((int)probe_value(info, "width"), W);
    ck_assert_int_eq((int)probe_value(info, "height"), H);
    ck_assert_int_eq((int)probe_value(info, "nb_read_frames"), n);
    ck_assert_double_eq_tol(probe_value(info, "duration"), n / FPS, 0.5 / FPS);

    /* the space view's camera as the video wrote it */
    g_autofree char *ini = g_build_filename(out, "video_views.ini", NULL);
    g_autoptr(GKeyFile) kf = g_key_file_new();
    ck_assert(g_key_file_load_from_file(kf, ini, G_KEY_FILE_NONE, NULL));
    gsize np = 0, nq = 0;
    g_autofree double *pc = g_key_file_get_double_list(kf, "space", "p_WC", &np, NULL);
    g_autofree double *qc = g_key_file_get_double_list(kf, "space", "q_WC", &nq, NULL);
    ck_assert(np == 3 && nq == 4);
    double fx = g_key_file_get_double(kf, "space", "fx", NULL), fy = g_key_file_get_double(kf, "space", "fy", NULL);
    double cx = g_key_file_get_double(kf, "space", "cx", NULL), cy = g_key_file_get_double(kf, "space", "cy", NULL);
    int x0 = g_key_file_get_integer(kf, "space", "x0", NULL), y0 = g_key_file_get_integer(kf, "space", "y0", NULL);
    int vw = g_key_file_get_integer(kf, "space", "width", NULL),
        vh = g_key_file_get_integer(kf, "space", "height", NULL);
    ck_assert_int_eq(g_key_file_get_integer(kf, "video", "frames", NULL), n);
    hil_xform_t T_IC = hil_xform(hil_quat_to_mat3(hil_quat_load(qc)), hil_v3_load(pc)), T_CI = hil_xform_inverse(T_IC);

    g_autofree char *rgbf = g_build_filename(dir, "frames.rgb", NULL);
    const char *dec[] = {"ffmpeg", "-v", "error", "-y", "-i", mp4, "-f", "rawvideo", "-pix_fmt", "rgb24", rgbf, NULL};
    g_free(run_out(dec));
    gchar *raw = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(rgbf, &raw, &len, NULL));
    ck_assert_uint_eq(len, (gsize)n * W * H * 3);
    for (int f = 0; f < n; f++) {
        double t = f / FPS;
        hil_vec3_t X = hil_xform_apply(T_CI, target_at(&p, t)), O = hil_xform_apply(T_CI, hil_v3_zero());
        double u = x0 + cx + fx * X.x / X.z, v = y0 + cy + fy * X.y / X.z;
        double uo = x0 + cx + fx * O.x / O.z, vo = y0 + cy + fy * O.y / O.z;
        ck_assert_msg(X.z > 0 && u >= x0 + 2 && u <= x0 + vw - 3 && v >= y0 + 2 && v <= y0 + vh - 3,
                      "frame %d: the target projects to (%.1f, %.1f), outside the space view", f, u, v);
        double c[3], co[3];
        mean_rgb((const uint8_t *)raw, f, u, v, c);
        ck_assert_msg(is_target_colour(c),
                      "frame %d (t = %.1f s): at the target's projection (%.1f, %.1f) the colour "
                      "is (%.0f, %.0f, %.0f), not the target's green",
                      f, t, u, v, c[0], c[1], c[2]);
        mean_rgb((const uint8_t *)raw, f, uo, vo, co);
        ck_assert_msg(!is_target_colour(co), "frame %d: the carrier's centre (%.1f, %.1f) is target-green", f, uo, vo);
    }
    g_free(raw);
    tp_dir_remove(dir);
}
END_TEST

/* A --video-* value out of range is a usage error (exit 2, one line naming
 * the option) found before the log is read: the output directory stays
 * empty, whatever the other arguments would have produced. */
START_TEST(bad_video_options_refused_before_anything_is_written)
{
    static const char *bad[] = {"--video-fps=0", "--video-fps=241", "--video-width=321", "--video-height=47",
                                "--video-width=100"};
    char *dir = tp_dir_new("hil-report-video-bad");
    g_autofree char *log = g_build_filename(dir, "run.lcmlog", NULL);
    g_autofree char *out = g_build_filename(dir, "out", NULL);
    path_t p = {.p0 = hil_v3(4, 0, 0), .v = hil_v3_zero(), .w = hil_v3_zero()};
    write_log(log, &p);
    for (size_t i = 0; i < G_N_ELEMENTS(bad); i++) {
        const char *args[] = {log, "--out", out, "--video", bad[i], NULL};
        pid_t pid = tp_spawn(dir, "report", "hil-report", args);
        int rc = tp_wait(pid, 30 * 1000000LL, NULL);
        g_autofree char *err = tp_read(dir, "report", "err");
        const char *opt = strchr(bad[i], '=') ? bad[i] + 2 : bad[i];
        g_autofree char *name = g_strndup(opt, (gsize)(strchr(opt, '=') - opt));
        ck_assert_msg(rc == 2, "%s: exit %d (want 2): %s", bad[i], rc, err);
        ck_assert_msg(strstr(err, name) != NULL, "%s: the message does not name %s: %s", bad[i], name, err);
        ck_assert_msg(!g_file_test(out, G_FILE_TEST_EXISTS), "%s: %s was written before the check", bad[i], out);
    }
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("report_video");
    TCase *tc = tcase_create("video");
    tcase_set_timeout(tc, 300);
    /* two seeded target paths: 14 positions checked */
    tcase_add_loop_test(tc, video_frames_size_duration_and_target_where_truth_projects, 0, 2);
    tcase_add_test(tc, bad_video_options_refused_before_anything_is_written);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
