/* hil-camera as a process (issue 12; latency as lookahead):
 *  - a lockstep run fed by hil-rigfeed's scripted RIG_STATE repeats byte
 *    for byte, also with the camera's two threads pinned to one CPU (the
 *    worker's timing changes, its results must not); the bundle leaves the
 *    view and comes back: OK, then lost (NO_DETECTION) with no pose, then
 *    OK; stamps at mid-exposure, latency_s = latency + exposure/2;
 *  - the rig's batched publication (every cycle since the last wake at
 *    once, each with its own stamp) gives the same CAMERA_POSE payloads as
 *    cycle-by-cycle publication;
 *  - the rig at a time from the ring (camera_ring_at): exact at stamps,
 *    linear in position and along the great arc in attitude between two
 *    samples, held across a gap, over seeded random samples;
 *  - bad RIG_STATE (NaN, non-unit quaternion) counted by reason, and no
 *    RIG_STATE at all gives STALE_INPUT; in real time no CAMERA_POSE is
 *    published before its exposure end + latency; SIGTERM ends it with 0,
 *    also with a frame in the worker;
 *  - a bad config is one line with file and line, exit 2 (a latency
 *    against the frame period too); --help works;
 *  - hil-tagpose on PNG and JPEG files finds the bundle and its pose
 *    (rendered images: no real photograph of tag36h11 tags is available
 *    on this machine, docs/CAMERA.md), and an unreadable image is exit 2. */
#include "tests/testproc.h"

#include <math.h>
#include <sched.h>

#include "camera/camera.h"
#include "camera/camera_app.h"
#include "camera/lsan_mesa.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_rig_state_t.h"

#define MAX_POSES 64

typedef struct poses {
    int n;
    int8_t status[MAX_POSES];
    int64_t utime[MAX_POSES];
    double z[MAX_POSES], latency[MAX_POSES], exposure[MAX_POSES];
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
    p->exposure[p->n] = m.exposure_s;
    p->n_tags[p->n] = m.n_tags;
    p->n++;
    hil_camera_pose_t_decode_cleanup(&m);
}

typedef struct run {
    char digest[65];
    long count;
    poses_t poses;
    int rc_clock, rc_feed, rc_cam;
    char counters[512]; /* hil-camera's stdout: its counters at exit */
} run_t;

/* The camera's latency model (config/camera/camera.ini): exposure 4 ms, latency 200 ms. */
#define HALF_EXP_US 2000
#define LATENCY_S 0.200

/* hil-camera's --config for run_lockstep(); NULL: the shipped config/camera/camera.ini. */
static const char *g_cfg_path;

/* A lockstep run of hil-rigfeed (rate_arg, batch_arg: its options, batch_arg may be NULL) and hil-camera;
 * pin: the camera (both its threads) on CPU 0. */
static void run_lockstep(int port, const char *seed, const char *rate_arg, const char *batch_arg, int pin, run_t *res)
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
    if (g_cfg_path)
        g_snprintf(cfg, sizeof cfg, "--config=%s", g_cfg_path);
    else
        g_snprintf(cfg, sizeof cfg, "--config=%s/config/camera/camera.ini", tp_root());
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    pid_t feed = tp_spawnl(dir, "feed", "hil-rigfeed", "--clock=lockstep", rate_arg, "--from=0.7", "--to=0.4",
                           "--approach=3", "--lost-from=1.2", "--lost-to=2.0", url_arg, batch_arg, NULL);
    pid_t cam = tp_spawnl(dir, "camera", "hil-camera", "--clock=lockstep", cfg, bundle, seed_arg, url_arg, NULL);
    if (pin) { /* before the worker thread starts (it inherits the mask) */
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(0, &set);
        ck_assert_int_eq(sched_setaffinity(cam, sizeof set, &set), 0);
    }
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
    char *out = tp_read(dir, "camera", "out");
    g_strlcpy(res->counters, out, sizeof res->counters);
    g_free(out);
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
    run_lockstep(1, "3", "--rate=50", NULL, 0, &a);
    run_lockstep(2, "3", "--rate=50", NULL, 1, &b);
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
        double t = (double)(p->utime[i] + HALF_EXP_US) * 1e-6; /* frame time (exposure end) */
        /* stamped at mid-exposure: 2 ms before the exposure end on the 4 Hz grid, published latency later */
        ck_assert_int_eq((p->utime[i] + HALF_EXP_US) % 250000, 0);
        ck_assert_double_eq_tol(p->latency[i], LATENCY_S + HALF_EXP_US * 1e-6, 1e-9);
        if (t < 0.01) {
            ck_assert_int_eq(p->status[i], HIL_CAMERA_POSE_T_STATUS_STALE_INPUT);
            continue;
        }
        double t_mid = t - HALF_EXP_US * 1e-6;
        if (t_mid > 2.0 - 0.02 && t_mid < 2.0)
            continue; /* interpolated across the jump back into view (samples 20 ms apart): either */
        if (t_mid >= 1.2 && t_mid <= 2.0 - 0.02) {
            ck_assert_int_eq(p->status[i], HIL_CAMERA_POSE_T_STATUS_NO_DETECTION);
            ck_assert_int_eq(p->n_tags[i], 0);
            phase = 1;
            n_lost++;
        } else {
            if (t_mid >= 2.0)
                phase = 2;
            ck_assert_msg(p->status[i] == HIL_CAMERA_POSE_T_STATUS_OK, "t %.2f: status %d", t, p->status[i]);
            /* the scripted distance, 0.7 -> 0.4 m over 3 s, at the rig time used: mid-exposure when
             * the 50 Hz sample after it is in by the input step (exposure end + 1 ms: frames at
             * whole half seconds), else the sample before it, held */
            double t_rig = fmod(t, 0.5) < 1e-9 ? t_mid : floor(t_mid / 0.02 + 1e-9) * 0.02;
            double want = 0.7 - 0.1 * t_rig;
            ck_assert_msg(fabs(p->z[i] - want) < 0.3e-3, "t %.2f: z %.5f, want %.5f", t, p->z[i], want);
            n_ok[phase]++;
        }
    }
    ck_assert_int_ge(n_ok[0], 3);
    ck_assert_int_ge(n_lost, 2);
    ck_assert_int_ge(n_ok[2], 3);
    /* 12 frames rendered: 6 at whole half seconds interpolated, 6 held (above) */
    long n_frames, n_rendered, n_interp, n_held, n_exact;
    ck_assert_int_eq(sscanf(a.counters, "camera_frames %ld rendered %ld", &n_frames, &n_rendered), 2);
    ck_assert_int_eq(n_frames, a.count);
    ck_assert_int_eq(n_rendered, a.count - 1);
    const char *cr = strstr(a.counters, "camera_rig ");
    ck_assert_ptr_nonnull(cr);
    ck_assert_int_eq(sscanf(cr, "camera_rig interpolated %ld held %ld exact %ld", &n_interp, &n_held, &n_exact), 3);
    ck_assert_int_eq(n_rendered, 12);
    ck_assert_int_eq(n_interp, 6);
    ck_assert_int_eq(n_held, 6);
    ck_assert_int_eq(n_exact, 0);
    /* another noise seed changes the payloads (the identity is not vacuous) */
    run_t c;
    run_lockstep(3, "4", "--rate=50", NULL, 0, &c);
    ck_assert_int_eq(c.rc_clock, 0);
    ck_assert_str_ne(a.digest, c.digest);
}
END_TEST

/* hil-rig in lockstep wakes at PLANT_TRUTH times (10 ms) and publishes the
 * 4 ms cycles since its last wake at once, each with its own stamp: taking
 * the input one quantum after the exposure end, the camera sees the same
 * samples as from a rig publishing cycle by cycle, and publishes the same
 * bytes. A batch grid the exposure end is not on (30 ms) delays samples
 * past the input step: then the payloads differ (the check is not vacuous). */
START_TEST(batched_rig_gives_the_same_poses)
{
    run_t a, b, c;
    run_lockstep(7, "5", "--rate=250", NULL, 0, &a);
    run_lockstep(8, "5", "--rate=250", "--batch=0.01", 0, &b);
    run_lockstep(9, "5", "--rate=250", "--batch=0.03", 0, &c);
    ck_assert_int_eq(a.rc_clock, 0);
    ck_assert_int_eq(b.rc_clock, 0);
    ck_assert_int_eq(c.rc_clock, 0);
    ck_assert_int_ge(a.count, 12);
    ck_assert_int_eq(a.count, b.count);
    ck_assert_str_eq(a.digest, b.digest);
    ck_assert_int_eq(a.count, c.count);
    ck_assert_str_ne(a.digest, c.digest);
}
END_TEST

/* A random walk of the rig (C and M) sampled at random increasing stamps. */
static void random_samples(uint64_t seed, camera_rig_sample_t *s, int n)
{
    hil_rand_t rng;
    hil_rand_seed(&rng, seed, 17);
    int64_t t = (int64_t)(hil_rand_uniform(&rng) * 1e5);
    hil_quat_t qc = hil_quat_exp(hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)));
    hil_quat_t qm = hil_quat_exp(hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)));
    for (int i = 0; i < n; i++) {
        t += 1 + (int64_t)(hil_rand_uniform(&rng) * 8000);
        qc = hil_quat_mul(qc, hil_quat_exp(hil_v3_scale(
                                  hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)), 0.3)));
        qm = hil_quat_mul(qm, hil_quat_exp(hil_v3_scale(
                                  hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)), 0.3)));
        s[i] = (camera_rig_sample_t){
            .utime = t,
            .p_LC = hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)),
            .p_LM = hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng)),
            /* sign flips: the interpolation takes the shorter arc anyway */
            .q_LC = hil_rand_uniform(&rng) < 0.5 ? qc : hil_quat(-qc.w, -qc.x, -qc.y, -qc.z),
            .q_LM = qm,
            .state = hil_rand_uniform(&rng) < 0.8 ? HIL_RIG_STATE_T_STATE_TRACKING : HIL_RIG_STATE_T_STATE_SAFE};
    }
}

static double rot_err(hil_mat3_t A, hil_quat_t q) { return hil_quat_angle_between(hil_mat3_to_quat(A), q); }

START_TEST(ring_interpolates_exact_at_stamps_and_holds_across_gaps)
{
    static camera_ring_t r;
    enum { N = 300 };
    camera_rig_sample_t s[N];
    for (uint64_t seed = 1; seed <= 20; seed++) {
        memset(&r, 0, sizeof r);
        random_samples(seed, s, N);
        ck_assert_int_eq(camera_ring_at(&r, s[0].utime, 10000, &(camera_rig_view_t){0}), -1);
        for (int i = 0; i < N; i++) {
            ck_assert_int_eq(camera_ring_push(&r, &s[i]), 0);
            ck_assert_int_eq(camera_ring_push(&r, &s[i]), -1); /* same stamp: reorder */
        }
        ck_assert_int_eq(r.n, CAMERA_RING_N);
        int first = N - CAMERA_RING_N; /* the oldest kept */
        camera_rig_view_t v;
        ck_assert_int_eq(camera_ring_at(&r, s[first].utime - 1, 10000, &v), -1);
        hil_rand_t rng;
        hil_rand_seed(&rng, seed, 99);
        for (int k = 0; k < 200; k++) {
            int i = first + (int)(hil_rand_uniform(&rng) * (CAMERA_RING_N - 1));
            /* at a stamp: that sample, bit for bit */
            ck_assert_int_eq(camera_ring_at(&r, s[i].utime, 10000, &v), 0);
            ck_assert_int_eq(v.t0, s[i].utime);
            ck_assert_int_eq(v.t1, s[i].utime);
            hil_xform_t T = hil_xform(hil_quat_to_mat3(s[i].q_LC), s[i].p_LC);
            ck_assert_mem_eq(&v.T_LC, &T, sizeof T);
            ck_assert_int_eq(v.tracking, s[i].state == HIL_RIG_STATE_T_STATE_TRACKING);
            /* between samples i and i+1 at fraction w */
            int64_t gap = s[i + 1].utime - s[i].utime;
            if (gap < 2)
                continue;
            int64_t t = s[i].utime + 1 + (int64_t)(hil_rand_uniform(&rng) * (double)(gap - 1));
            double w = (double)(t - s[i].utime) / (double)gap;
            ck_assert_int_eq(camera_ring_at(&r, t, 10000, &v), 0);
            ck_assert_int_eq(v.t0, s[i].utime);
            ck_assert_int_eq(v.t1, s[i + 1].utime);
            ck_assert_int_eq(v.tracking, s[i].state == HIL_RIG_STATE_T_STATE_TRACKING &&
                                             s[i + 1].state == HIL_RIG_STATE_T_STATE_TRACKING);
            hil_vec3_t p = hil_v3_add(hil_v3_scale(s[i].p_LM, 1 - w), hil_v3_scale(s[i + 1].p_LM, w));
            ck_assert_double_lt(hil_v3_norm(hil_v3_sub(v.T_LM.p, p)), 1e-12);
            /* on the great arc: the angles to both ends add up to the arc, split w : 1 - w */
            double arc = hil_quat_angle_between(s[i].q_LC, s[i + 1].q_LC);
            double a0 = rot_err(v.T_LC.R, s[i].q_LC), a1 = rot_err(v.T_LC.R, s[i + 1].q_LC);
            ck_assert_double_lt(fabs(a0 - w * arc), 1e-7);
            ck_assert_double_lt(fabs(a1 - (1 - w) * arc), 1e-7);
            /* across a gap longer than max_gap: sample i held */
            ck_assert_int_eq(camera_ring_at(&r, t, gap - 1, &v), 0);
            ck_assert_int_eq(v.t1, s[i].utime);
            ck_assert_mem_eq(&v.T_LC, &T, sizeof T);
        }
        /* after the newest: held */
        ck_assert_int_eq(camera_ring_at(&r, s[N - 1].utime + 5, 10000, &v), 0);
        ck_assert_int_eq(v.t0, s[N - 1].utime);
        ck_assert_int_eq(v.t1, s[N - 1].utime);
    }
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
        hil_rig_state_t m = {.utime = g_get_real_time(),
                             .seq = (*seq)++,
                             .q_LC = {1, 0, 0, 0},
                             .q_LM = {1, 0, 0, 0},
                             .p_LM = {0, 0, 0.5},
                             .state = state};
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
    /* until 4 poses came (the camera's start-up takes seconds on a loaded machine) */
    int64_t end = tp_mono_us() + 60000000;
    while (poses.n < 4 && tp_mono_us() < end)
        feed_rig(lcm, HIL_RIG_STATE_T_STATE_SAFE, 0.1, &seq, &poses);
    int n_safe = poses.n;
    ck_assert_int_ge(n_safe, 4);
    for (int i = 0; i < n_safe; i++)
        ck_assert_int_ne(poses.status[i], HIL_CAMERA_POSE_T_STATUS_OK);
    /* never published before exposure end + latency (it waits for the worker, never the reverse) */
    for (int i = 0; i < poses.n; i++)
        ck_assert_double_ge(poses.latency[i], LATENCY_S + HALF_EXP_US * 1e-6);
    end = tp_mono_us() + 60000000;
    while (poses.n < n_safe + 8 && tp_mono_us() < end)
        feed_rig(lcm, HIL_RIG_STATE_T_STATE_TRACKING, 0.1, &seq, &poses);
    int ok = 0;
    for (int i = n_safe; i < poses.n; i++) {
        ok += poses.status[i] == HIL_CAMERA_POSE_T_STATUS_OK;
        ck_assert_double_ge(poses.latency[i], LATENCY_S + HALF_EXP_US * 1e-6);
    }
    ck_assert_int_ge(ok, 3);
    kill(cam, SIGTERM);
    ck_assert_int_eq(tp_wait(cam, 10000000, lcm), 0);
    lcm_destroy(lcm);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

/* The shipped camera config with one line's text replaced, into dir/name; the path (g_free). */
/* The shipped config with from replaced by to, and from2 by to2 when
 * from2 is not NULL; *line: the line of from. */
static char *config_with2(const char *dir, const char *name, const char *from, const char *to, const char *from2,
                          const char *to2, int *line)
{
    char *src = g_build_filename(tp_root(), "config/camera/camera.ini", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *at = strstr(text, from);
    ck_assert_ptr_nonnull(at);
    *line = 1;
    for (char *q = text; q < at; q++)
        *line += *q == '\n';
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, to);
    g_string_append(s, at + strlen(from));
    if (from2) {
        at = strstr(s->str, from2);
        ck_assert_ptr_nonnull(at);
        gssize pos = at - s->str;
        g_string_erase(s, pos, (gssize)strlen(from2));
        g_string_insert(s, pos, to2);
    }
    char *path = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(path, s->str, -1, NULL));
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
    return path;
}

static char *config_with(const char *dir, const char *name, const char *from, const char *to, int *line)
{
    return config_with2(dir, name, from, to, NULL, NULL, line);
}

/* Motion blur on the bus ([sensor] blur = fixed, blur_slices 4): the camera renders the
 * scripted approach (0.1 m/s, 0.4 mm over the 4 ms exposure) from the rig
 * at the exposure's start to its end, averaged. The same frames come out
 * with the same statuses, the images differ (the payloads are not the still
 * ones), and every OK pose is within 0.1 mm of the still mid-exposure pose:
 * the blurred image is located at mid-exposure, where it is stamped. */
START_TEST(motion_blur_on_the_bus)
{
    char *dir = tp_dir_new("hil-test-camera-blur");
    int line;
    char *still_cfg = config_with(dir, "still.ini", "blur = adaptive", "blur = off", &line);
    char *cfg =
        config_with2(dir, "blur.ini", "blur = adaptive", "blur = fixed", "blur_slices = 16", "blur_slices = 4", &line);
    run_t still, blur;
    g_cfg_path = still_cfg;
    run_lockstep(10, "6", "--rate=250", NULL, 0, &still);
    g_cfg_path = cfg;
    run_lockstep(11, "6", "--rate=250", NULL, 0, &blur);
    g_cfg_path = NULL;
    ck_assert_int_eq(blur.rc_clock, 0);
    ck_assert_int_eq(blur.rc_cam, 0);
    ck_assert_int_eq(still.count, blur.count);
    ck_assert_str_ne(still.digest, blur.digest);
    int n_ok = 0;
    for (int i = 0; i < still.poses.n; i++) {
        ck_assert_int_eq(still.poses.utime[i], blur.poses.utime[i]);
        double t_mid = (double)still.poses.utime[i] * 1e-6;
        if (fabs(t_mid - 1.2) < 0.02 || fabs(t_mid - 2.0) < 0.02)
            continue; /* the exposure spans the scripted jump out of view or back: either status */
        ck_assert_int_eq(still.poses.status[i], blur.poses.status[i]);
        if (still.poses.status[i] != HIL_CAMERA_POSE_T_STATUS_OK)
            continue;
        ck_assert_msg(fabs(still.poses.z[i] - blur.poses.z[i]) < 0.1e-3, "frame %d: z still %.5f blurred %.5f", i,
                      still.poses.z[i], blur.poses.z[i]);
        n_ok++;
    }
    ck_assert_int_ge(n_ok, 6);
    g_free(cfg);
    g_free(still_cfg);
    tp_dir_remove(dir);
}
END_TEST

/* Auto-exposure and a rolling shutter on the bus: each frame's exposure
 * follows the image (between exposure_min and exposure_max), and each pose
 * is stamped at its own frame's centre row mid-exposure: exposure / 2 +
 * (H - 1) / 2 line times before the exposure end on the 4 Hz grid; the
 * latency is counted from that stamp. */
START_TEST(auto_exposure_and_rolling_shutter_stamps)
{
    char *dir = tp_dir_new("hil-test-camera-ae");
    int line;
    char *cfg = config_with2(dir, "ae.ini", "auto_exposure = false", "auto_exposure = true", "shutter = global",
                             "shutter = rolling", &line);
    run_t r;
    g_cfg_path = cfg;
    run_lockstep(13, "6", "--rate=250", NULL, 0, &r);
    g_cfg_path = NULL;
    ck_assert_int_eq(r.rc_clock, 0);
    ck_assert_int_eq(r.rc_cam, 0);
    const int64_t readout_half_us = 9590; /* 959 / 2 x 20 us (config/camera/camera.ini) */
    int n_ok = 0, n_changed = 0;
    for (int i = 0; i < r.poses.n; i++) {
        double e = r.poses.exposure[i];
        ck_assert_double_ge(e, 0.001 - 1e-9);
        ck_assert_double_le(e, 0.008 + 1e-9);
        int64_t to_end = llround(0.5e6 * e) + readout_half_us;
        ck_assert_msg((r.poses.utime[i] + to_end) % 250000 == 0, "frame %d: stamp %lld, exposure %.6f", i,
                      (long long)r.poses.utime[i], e);
        ck_assert_double_eq_tol(r.poses.latency[i], LATENCY_S + to_end * 1e-6, 1e-9);
        n_changed += i > 0 && e != r.poses.exposure[i - 1];
        n_ok += r.poses.status[i] == HIL_CAMERA_POSE_T_STATUS_OK;
    }
    ck_assert_int_ge(n_ok, 6);
    ck_assert_int_ge(n_changed, 2);
    ck_assert_ptr_nonnull(strstr(r.counters, "camera_exposure renders"));
    g_free(cfg);
    tp_dir_remove(dir);
}
END_TEST

/* The worker's CPU is the camera's work in HIL_CLOCK_STATS
 * (docs/LOCKSTEP.md, "Cost"), not the wait: in real time the process's
 * thread sleeps in hil_clock_wait() while the worker computes the frame,
 * so a process CPU clock split at the wait (the accounting before
 * 2026-12) counted nearly all of it as wait, a few ms of work in all. */
START_TEST(worker_cpu_is_counted_as_work)
{
    char *url = tp_url(12);
    char *dir = tp_dir_new("hil-test-camera-work");
    gchar *stats = g_build_filename(dir, "stats", NULL);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    poses_t poses = {0};
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, &poses);
    char url_arg[128], cfg[512], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(cfg, sizeof cfg, "--config=%s/config/camera/camera.ini", tp_root());
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    g_setenv("HIL_CLOCK_STATS", stats, TRUE);
    pid_t cam = tp_spawnl(dir, "camera", "hil-camera", cfg, bundle, url_arg, NULL);
    g_unsetenv("HIL_CLOCK_STATS");
    int64_t seq = 1;
    int64_t end = tp_mono_us() + 60000000;
    while (poses.n < 8 && tp_mono_us() < end)
        feed_rig(lcm, HIL_RIG_STATE_T_STATE_TRACKING, 0.1, &seq, &poses);
    ck_assert_int_ge(poses.n, 8);
    kill(cam, SIGTERM);
    ck_assert_int_eq(tp_wait(cam, 10000000, lcm), 0);
    char *out = tp_read(dir, "camera", "out");
    gchar *line = NULL;
    ck_assert(g_file_get_contents(stats, &line, NULL, NULL));
    long long rendered = -1, work = -1, wait = -1, total = -1, other = -1;
    double cpu_ms = -1;
    const char *r = strstr(out, " rendered "), *c = strstr(out, " cpu_ms ");
    ck_assert_msg(r && c, "no counters in '%s'", out);
    rendered = atoll(r + strlen(" rendered "));
    cpu_ms = atof(c + strlen(" cpu_ms "));
    ck_assert_msg(sscanf(line, "hil-camera mode realtime work_cpu_us %lld wait_cpu_us %lld total_cpu_us %lld", &work,
                         &wait, &total) == 3,
                  "'%s'", line);
    /* rendered frames (a face-on bundle: render, noise, detection, pose)
     * take 10-20 ms of CPU each here; 2 ms is a floor on any machine */
    ck_assert_int_ge(rendered, 6);
    ck_assert_msg(cpu_ms >= (double)rendered * 2.0, "worker %.1f ms for %lld frames", cpu_ms, rendered);
    ck_assert_msg(work >= rendered * 2000, "work %lld us for %lld frames ('%s')", work, rendered, line);
    /* all of the worker's (and llvmpipe's) CPU is in it, apart from a
     * frame still in the worker at SIGTERM (joined before the line) */
    ck_assert_msg((double)work >= 0.95 * cpu_ms * 1e3, "work %lld us, worker %.1f ms", work, cpu_ms);
    ck_assert_int_ge(wait, 0);
    const char *o = strstr(line, " other_cpu_us ");
    ck_assert_ptr_nonnull(o);
    other = atoll(o + strlen(" other_cpu_us "));
    ck_assert_int_eq(other, total - work - wait);
    ck_assert_msg(other >= -2000, "work + wait above the process's CPU: '%s'", line); /* clock granularities */
    g_free(line);
    g_free(out);
    lcm_destroy(lcm);
    g_free(stats);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

/* At 20 Hz the worker is busy most of the time (a frame takes 20-100 ms
 * here): SIGTERM at several moments ends the process with 0, its worker
 * joined and its counters printed. */
START_TEST(sigterm_with_a_frame_in_the_worker)
{
    char *url = tp_url(10);
    char *dir = tp_dir_new("hil-test-camera-term");
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    poses_t poses = {0};
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, &poses);
    int line;
    /* (a latency below the 50 ms period) */
    char *fast =
        config_with2(dir, "fast.ini", "rate = 4\n", "rate = 20\n", "latency = 0.200\n", "latency = 0.030\n", &line);
    char url_arg[128], cfg[600], bundle[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(cfg, sizeof cfg, "--config=%s", fast);
    g_snprintf(bundle, sizeof bundle, "--bundle=%s/config/camera/bundle.ini", tp_root());
    int64_t seq = 1;
    for (int k = 0; k < 3; k++) {
        pid_t cam = tp_spawnl(dir, "camera", "hil-camera", cfg, bundle, url_arg, NULL);
        int n0 = poses.n;
        int64_t end = tp_mono_us() + 30000000;
        while (poses.n - n0 < 2 && tp_mono_us() < end)
            feed_rig(lcm, HIL_RIG_STATE_T_STATE_TRACKING, 0.05, &seq, &poses);
        ck_assert_int_ge(poses.n - n0, 2);
        feed_rig(lcm, HIL_RIG_STATE_T_STATE_TRACKING, 0.013 * k, &seq, &poses);
        kill(cam, SIGTERM);
        ck_assert_int_eq(tp_wait(cam, 10000000, lcm), 0);
        char *out = tp_read(dir, "camera", "out");
        ck_assert_ptr_nonnull(strstr(out, "camera_worker waited "));
        g_free(out);
    }
    g_free(fast);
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
    /* one frame in flight at most: a latency of a whole period or more is refused */
    int lat_line;
    char *slow = config_with(dir, "slow.ini", "latency = 0.200\n", "latency = 0.250\n", &lat_line);
    g_snprintf(cfg, sizeof cfg, "--config=%s", slow);
    p = tp_spawnl(dir, "slow", "hil-camera", cfg, "--lcm-url=udpm://239.255.76.69:7999?ttl=0", NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 2);
    err = tp_read(dir, "slow", "err");
    g_snprintf(want, sizeof want, ":%d: [output] latency:", lat_line);
    ck_assert_msg(strstr(err, want) != NULL, "'%s' lacks '%s'", err, want);
    ck_assert_ptr_nonnull(strstr(err, "below the frame period"));
    ck_assert_int_eq((int)(strchr(err, '\n') - err), (int)strlen(err) - 1);
    g_free(err);
    g_free(slow);
    p = tp_spawnl(dir, "help", "hil-camera", "--help", NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 0);
    char *out = tp_read(dir, "help", "out");
    ck_assert_ptr_nonnull(strstr(out, "--save-frames"));
    ck_assert_ptr_nonnull(strstr(out, "--seed"));
    ck_assert_ptr_nonnull(strstr(out, "--clock"));
    ck_assert_ptr_nonnull(strstr(out, "latency"));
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
        const char *bp = strstr(out, "\"bundle\": {\"status\": \"ok\", \"n_tags\": 5, \"pose\": {\"t\": [");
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
    tcase_add_test(tc, ring_interpolates_exact_at_stamps_and_holds_across_gaps);
    tcase_add_test(tc, lockstep_repeats_and_loses_and_recovers);
    tcase_add_test(tc, batched_rig_gives_the_same_poses);
    tcase_add_test(tc, bad_rig_state_counted_and_stale_input);
    tcase_add_test(tc, rig_not_tracking_gives_no_pose);
    tcase_add_test(tc, motion_blur_on_the_bus);
    tcase_add_test(tc, auto_exposure_and_rolling_shutter_stamps);
    tcase_add_test(tc, worker_cpu_is_counted_as_work);
    tcase_add_test(tc, sigterm_with_a_frame_in_the_worker);
    tcase_add_test(tc, bad_config_is_one_line_and_help);
    tcase_add_test(tc, tagpose_on_png_and_jpeg);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
