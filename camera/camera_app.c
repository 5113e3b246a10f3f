/* The hil-camera process (camera/camera_app.h). Over 600 lines: the render
 * worker thread and the bus side share one state and its locking, kept in one
 * file so that every access to it can be read together. */
#include "camera/camera_app.h"

#include <dirent.h>
#include <lcm/lcm.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_math.h"
#include "common/hil_time.h"
#include "hil/hil_camera_image_t.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_rig_state_t.h"

typedef camera_app_t app_t;

/* ---- the ring ------------------------------------------------------------ */

static const camera_rig_sample_t *ring_get(const camera_ring_t *r, int k) /* k = 0: the oldest */
{
    return &r->s[(r->head + CAMERA_RING_N - r->n + k) % CAMERA_RING_N];
}

int camera_ring_push(camera_ring_t *r, const camera_rig_sample_t *s)
{
    if (r->n > 0 && s->utime <= ring_get(r, r->n - 1)->utime)
        return -1;
    r->s[r->head] = *s;
    r->head = (r->head + 1) % CAMERA_RING_N;
    if (r->n < CAMERA_RING_N)
        r->n++;
    return 0;
}

/* q0 turned towards q1 by the fraction w of the shorter arc. */
static hil_quat_t quat_interp(hil_quat_t q0, hil_quat_t q1, double w)
{
    hil_vec3_t phi = hil_quat_log(hil_quat_mul(hil_quat_conj(q0), q1));
    return hil_quat_normalize(hil_quat_mul(q0, hil_quat_exp(hil_v3_scale(phi, w))));
}

static hil_xform_t xform_of(hil_quat_t q, hil_vec3_t p) { return hil_xform(hil_quat_to_mat3(q), p); }

int camera_ring_at(const camera_ring_t *r, int64_t t, int64_t max_gap, camera_rig_view_t *out)
{
    int k = r->n - 1;
    while (k >= 0 && ring_get(r, k)->utime > t)
        k--;
    if (k < 0)
        return -1;
    const camera_rig_sample_t *s0 = ring_get(r, k);
    const camera_rig_sample_t *s1 = k + 1 < r->n ? ring_get(r, k + 1) : NULL;
    out->t0 = out->t1 = s0->utime;
    out->tracking = s0->state == HIL_RIG_STATE_T_STATE_TRACKING;
    if (s0->utime == t || !s1 || s1->utime - s0->utime > max_gap) {
        out->T_LC = xform_of(s0->q_LC, s0->p_LC);
        out->T_LM = xform_of(s0->q_LM, s0->p_LM);
        return 0;
    }
    double w = (double)(t - s0->utime) / (double)(s1->utime - s0->utime);
    out->t1 = s1->utime;
    out->tracking = out->tracking && s1->state == HIL_RIG_STATE_T_STATE_TRACKING;
    out->T_LC = xform_of(quat_interp(s0->q_LC, s1->q_LC, w),
                         hil_v3_add(s0->p_LC, hil_v3_scale(hil_v3_sub(s1->p_LC, s0->p_LC), w)));
    out->T_LM = xform_of(quat_interp(s0->q_LM, s1->q_LM, w),
                         hil_v3_add(s0->p_LM, hil_v3_scale(hil_v3_sub(s1->p_LM, s0->p_LM), w)));
    return 0;
}

/* ---- the worker thread ----------------------------------------------------- */

/* The frame's work, off the process's thread. The worker owns the frame
 * source (camera/source.h; render's OSMesa context is current in the
 * worker only, and its noise generator is the source's) and the detector:
 * frames reach it one at a time in frame order, so its draws do not
 * depend on thread timing. */
struct camera_worker {
    GThread *thread;
    GMutex mu;
    GCond cv;
    enum { W_STARTING, W_IDLE, W_JOB, W_DONE, W_FAILED } state;
    int quit;
    const app_t *a; /* config, read only */
    uint64_t seed;  /* the render source's noise (--seed) */
    gchar *name, *err;

    /* the job, set by the process while W_IDLE */
    hil_xform_t prior;
    camera_band_t band[CAMERA_MAX_BANDS]; /* the frame's rows and their renders (camera_frame_plan) */
    int n_band;
    camera_sensor_t sensor; /* the frame's: its exposure */
    int64_t prior_t;        /* the prior's stamp (INT64_MIN: none): used when within 1 s of the frame's */
    int want_image;
    int64_t frame_seq;
    int64_t t_mid, host_to_bus; /* us: the schedule's stamp; bus - host epoch clock at the request */
    /* the result, read by the process after W_DONE */
    int render_failed, status;
    int no_frame;    /* the source had none (STALE_INPUT); src_err says why */
    int64_t t_stamp; /* us, the frame's stamp: the source's (render: t_mid) */
    gchar *src_err;  /* the source's message of the last failure or missing frame */
    double mean_dn;  /* the image's mean (the auto-exposure's input) */
    int64_t cpu_us;  /* the frame's CPU time: the worker's and its helpers' */
    camera_pose_t *pose;
    uint8_t *small; /* CAMERA_IMAGE data (want_image) */
    int small_w, small_h;

    /* owned by the thread */
    GArray *helpers; /* pid_t: llvmpipe's threads (they render while the worker waits) */
    camera_source_t *src;
    camera_measurer_t meas;
    uint8_t *img;
    camera_detection_t *det;
    /* tags of all frames: used, and dropped by the detector's gates
     * (hamming, margin, cut by the image border); worker-owned, read after
     * the last join */
    int64_t tags_kept, tags_dropped;
    int64_t n_cropped, n_fallback; /* frames rendered in the region only; of them, rendered again whole */
};

static void downscale(const app_t *a, const uint8_t *img, uint8_t *small, int w, int h)
{
    int s = (int)a->image_scale;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            unsigned sum = 0;
            for (int dy = 0; dy < s; dy++)
                for (int dx = 0; dx < s; dx++)
                    sum += img[(size_t)(y * s + dy) * (size_t)a->K.width + (size_t)(x * s + dx)];
            small[y * w + x] = (uint8_t)(sum / (unsigned)(s * s));
        }
}

/* ---- the frame's CPU time (HIL_CLOCK_STATS work) ---- */

static int64_t ts_us(const struct timespec *ts) { return (int64_t)ts->tv_sec * 1000000 + ts->tv_nsec / 1000; }

/* The CPU clock of thread tid of this process: Linux's encoding
 * (CPUCLOCK_SCHED | CPUCLOCK_PERTHREAD_MASK of ~tid), which glibc's
 * pthread_getcpuclockid() returns for a thread's kernel id. */
static clockid_t tid_cpu_clock(pid_t tid) { return (clockid_t)((~(unsigned)tid << 3) | 6u); }

/* The threads the image chain started (llvmpipe's rasterizer, Mesa's
 * queues): every thread but the process's and the worker's when the chain
 * is up. The process's node, and with it LCM's receive threads, does not
 * exist yet (hil_proc.h: configure comes before the bus). Empty without
 * /proc. */
static GArray *helper_threads(void)
{
    GArray *tids = g_array_new(FALSE, FALSE, sizeof(pid_t));
    DIR *d = opendir("/proc/self/task");
    if (!d)
        return tids;
    const pid_t self = (pid_t)syscall(SYS_gettid), main_tid = getpid();
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        pid_t tid = (pid_t)atoi(e->d_name);
        if (tid > 0 && tid != self && tid != main_tid)
            g_array_append_val(tids, tid);
    }
    closedir(d);
    return tids;
}

/* CPU time of the worker (the calling thread) and its helpers, us. */
static int64_t worker_cpu_us(const camera_worker_t *w)
{
    struct timespec ts;
    int64_t sum = clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) == 0 ? ts_us(&ts) : 0;
    for (guint i = 0; i < w->helpers->len; i++)
        if (clock_gettime(tid_cpu_clock(g_array_index(w->helpers, pid_t, i)), &ts) == 0)
            sum += ts_us(&ts);
    return sum;
}

static void worker_frame(camera_worker_t *w)
{
    const app_t *a = w->a;
    int n_det = 0, n_drop = 0;
    hil_rand_t *rng = NULL;
    camera_sim_t *sim = camera_source_render_chain(w->src, &rng);
    if (sim) {
        /* render: the frame made and measured in the detector's region, the
         * whole image only when something reads it (camera_frame_measure) */
        const int whole = w->want_image || a->save_dir || w->sensor.auto_exposure || a->whole_frames;
        const int have_prior = w->prior_t != INT64_MIN && w->t_mid - w->prior_t <= 1000000;
        camera_frame_cost_t cost;
        w->t_stamp = w->t_mid;
        w->no_frame = 0;
        w->status = camera_frame_measure(sim, &w->meas, &w->sensor, w->band, w->n_band, have_prior ? &w->prior : NULL,
                                         !whole, w->img, rng, w->det, &n_det, &n_drop, w->pose, &cost);
        w->render_failed = w->status < 0;
        if (w->render_failed) {
            g_free(w->src_err);
            w->src_err = g_strdup("render failed");
            return;
        }
        w->n_cropped += cost.cropped;
        w->n_fallback += cost.fallback;
    } else {
        /* a device or recorded frames: the whole image as it came */
        const camera_source_req_t req = {w->band, w->n_band, &w->sensor, w->t_mid, w->host_to_bus};
        GError *err = NULL;
        int rc = camera_source_next(w->src, &req, w->img, &w->t_stamp, &err);
        w->render_failed = rc < 0;
        w->no_frame = rc > 0;
        if (rc != 0) {
            g_free(w->src_err);
            w->src_err = g_strdup(err ? err->message : "no frame");
            g_clear_error(&err);
            return;
        }
        const int have_prior = w->prior_t != INT64_MIN && w->t_stamp - w->prior_t <= 1000000;
        w->status = camera_measure(&w->meas, w->img, have_prior ? &w->prior : NULL, w->det, &n_det, &n_drop, w->pose);
    }
    /* the auto-exposure's input: nothing else reads it (whole_frames: as before) */
    w->mean_dn = w->sensor.auto_exposure || a->whole_frames
                     ? camera_image_mean(w->img, (size_t)a->K.width * (size_t)a->K.height)
                     : 0;
    w->tags_kept += n_det;
    w->tags_dropped += n_drop;
    if (a->save_dir) {
        char *name = camera_frames_name(w->frame_seq);
        char *path = g_build_filename(a->save_dir, name, NULL);
        if (camera_image_write(path, w->img, a->K.width, a->K.height) != 0)
            fprintf(stderr, "%s: cannot write %s\n", w->name, path);
        else if (a->save_index) {
            fprintf(a->save_index, "%lld,%lld,%s\n", (long long)w->frame_seq, (long long)w->t_stamp, name);
            fflush(a->save_index);
        }
        g_free(path);
        g_free(name);
    }
    if (w->want_image)
        downscale(a, w->img, w->small, w->small_w, w->small_h);
}

static gpointer worker_main(gpointer data)
{
    camera_worker_t *w = data;
    const app_t *a = w->a;
    GError *err = NULL;
    w->src = camera_source_open(&a->source, &a->calerr.K_true, &a->bundle, &a->scene, w->seed, &err);
    g_mutex_lock(&w->mu);
    if (!w->src) {
        w->err = g_strdup(err->message);
        g_error_free(err);
        w->state = W_FAILED;
        g_cond_broadcast(&w->cv);
        g_mutex_unlock(&w->mu);
        return NULL;
    }
    w->meas = (camera_measurer_t){
        &a->K, &a->bundle, &a->det_cfg, &a->pose_cfg, camera_detector_create(&a->det_cfg), a->det_cfg.roi};
    w->img = g_malloc((size_t)a->K.width * (size_t)a->K.height);
    w->det = g_new0(camera_detection_t, CAMERA_MAX_DETECTIONS);
    w->helpers = helper_threads();
    w->state = W_IDLE;
    g_cond_broadcast(&w->cv);
    for (;;) {
        while (w->state != W_JOB && !w->quit)
            g_cond_wait(&w->cv, &w->mu);
        if (w->quit)
            break;
        g_mutex_unlock(&w->mu);
        int64_t cpu0 = worker_cpu_us(w);
        worker_frame(w);
        w->cpu_us = worker_cpu_us(w) - cpu0;
        g_mutex_lock(&w->mu);
        w->state = W_DONE;
        g_cond_broadcast(&w->cv);
    }
    g_mutex_unlock(&w->mu);
    camera_detector_destroy(w->meas.det);
    camera_source_destroy(w->src);
    g_free(w->img);
    g_free(w->det);
    g_array_free(w->helpers, TRUE);
    return NULL;
}

static void worker_stop(camera_worker_t *w)
{
    if (!w)
        return;
    if (w->thread) {
        g_mutex_lock(&w->mu);
        w->quit = 1;
        g_cond_broadcast(&w->cv);
        g_mutex_unlock(&w->mu);
        g_thread_join(w->thread); /* a frame in progress is finished first (tens of ms) */
    }
    g_mutex_clear(&w->mu);
    g_cond_clear(&w->cv);
    g_free(w->pose);
    g_free(w->small);
    g_free(w->name);
    g_free(w->err);
    g_free(w->src_err);
    g_free(w);
}

/* Start the worker and wait until its frame source is up: the worker, or
 * NULL with *err set (OSMesa failed, the device or files cannot be opened). */
static camera_worker_t *worker_start(const app_t *a, const char *name, uint64_t seed, GError **err)
{
    camera_worker_t *w = g_new0(camera_worker_t, 1);
    g_mutex_init(&w->mu);
    g_cond_init(&w->cv);
    w->a = a;
    w->name = g_strdup(name);
    w->pose = g_new0(camera_pose_t, 1);
    w->small_w = a->K.width / (int)a->image_scale;
    w->small_h = a->K.height / (int)a->image_scale;
    w->small = g_malloc((size_t)w->small_w * (size_t)w->small_h);
    w->seed = seed;
    /* SIGINT/SIGTERM are the process thread's: its wait must see them. */
    sigset_t set, old;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, &old);
    GError *terr = NULL;
    w->thread = g_thread_try_new("camera-worker", worker_main, w, &terr);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (!w->thread) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "cannot start the worker thread: %s", terr->message);
        g_error_free(terr);
        worker_stop(w);
        return NULL;
    }
    g_mutex_lock(&w->mu);
    while (w->state == W_STARTING)
        g_cond_wait(&w->cv, &w->mu);
    int failed = w->state == W_FAILED;
    g_mutex_unlock(&w->mu);
    if (failed) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s", w->err);
        worker_stop(w);
        return NULL;
    }
    return w;
}

static void worker_submit(camera_worker_t *w)
{
    g_mutex_lock(&w->mu);
    w->state = W_JOB;
    g_cond_broadcast(&w->cv);
    g_mutex_unlock(&w->mu);
}

/* Wait for the job's result; returns 1 when it was not done yet. The
 * frame's CPU time is the process's work (HIL_CLOCK_STATS): the clock
 * measures only the thread that waits in it, which idles meanwhile. */
static int worker_join(hil_proc_t *p, app_t *a)
{
    camera_worker_t *w = a->worker;
    g_mutex_lock(&w->mu);
    int waited = w->state != W_DONE;
    while (w->state != W_DONE)
        g_cond_wait(&w->cv, &w->mu);
    w->state = W_IDLE;
    int64_t cpu_us = w->cpu_us;
    g_mutex_unlock(&w->mu);
    hil_clock_add_work_cpu(hil_proc_clock(p), cpu_us);
    a->worker_cpu_ms += (double)cpu_us * 1e-3;
    return waited;
}

/* ---- config ------------------------------------------------------------------ */

int camera_app_output_load(hil_config_t *c, app_t *a, GError **err)
{
    if (hil_config_get_double_in(c, "output", "rate", 0.1, 200, &a->rate_hz, err) ||
        hil_config_get_double_in(c, "output", "rig_timeout", 1e-3, 10, &a->rig_timeout, err) ||
        hil_config_get_double_in(c, "output", "input_delay", 0.0, 1.0, &a->input_delay, err) ||
        hil_config_get_double_in(c, "output", "latency", 0.0, 10.0, &a->latency, err) ||
        hil_config_get_int_in(c, "output", "image_every", 0, 1000000, &a->image_every, err) ||
        hil_config_get_int_in(c, "output", "image_scale", 1, 16, &a->image_scale, err))
        return -1;
    a->period_us = llround(1e6 / a->rate_hz);
    a->latency_us = llround(a->latency * 1e6);
    a->input_delay_us = llround(a->input_delay * 1e6);
    a->rig_timeout_us = llround(a->rig_timeout * 1e6);
    /* One frame in flight: published before the next one is exposed. */
    if (a->latency_us < a->input_delay_us || a->latency_us >= a->period_us) {
        g_autofree gchar *want = g_strdup_printf("a latency >= [output] input_delay (%g s) and below the frame "
                                                 "period 1/rate (%g s)",
                                                 a->input_delay, 1.0 / a->rate_hz);
        return hil_config_error_value(c, "output", "latency", want, err);
    }
    return camera_app_frame_check(c, a, err);
}

static int read_camera(hil_config_t *c, void *out, GError **err)
{
    app_t *a = out;
    return camera_config_load(c, &a->K, &a->sensor, &a->scene, &a->det_cfg, &a->pose_cfg, err) ||
                   camera_app_output_load(c, a, err) || camera_source_cfg_load(c, &a->source, err)
               ? -1
               : 0;
}

int camera_app_config_read(const char *path, camera_app_t *a, GError **err)
{
    return hil_proc_read_config(path, read_camera, a, err);
}

static int read_bundle(hil_config_t *c, void *out, GError **err)
{
    return camera_bundle_load(c, &((app_t *)out)->bundle, err);
}

int camera_app_configure(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->proc = p;
    a->last_ok = INT64_MIN;
    a->last_T = hil_xform_identity();
    if (camera_app_config_read(a->cfg_path ? a->cfg_path : "config/camera/camera.ini", a, err) != 0 ||
        hil_proc_read_config(a->bundle_path ? a->bundle_path : "config/camera/bundle.ini", read_bundle, a, err) != 0)
        return HIL_EXIT_USAGE;
    hil_scenario_t scn;
    if (a->scenario_path && hil_scenario_load(a->scenario_path, HIL_SCN_BLACKOUT, &scn, err) != 0)
        return HIL_EXIT_USAGE;
    if (a->scenario_path)
        a->blackout = scn.blackout;
    a->exposure_s = a->sensor.exposure_s;
    hil_proc_publishes(p, "CAMERA_POSE", a->rate_hz); /* the set's receivers hold it to this */
    a->whole_frames = g_strcmp0(g_getenv("HIL_CAMERA_WHOLE_FRAMES"), "1") == 0;
    if (camera_app_calerr_setup(a, err) != 0)
        return HIL_EXIT_USAGE;
    if (a->save_dir && !g_file_test(a->save_dir, G_FILE_TEST_IS_DIR)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "--save-frames: '%s' is not a directory",
                    a->save_dir);
        return HIL_EXIT_USAGE;
    }
    if (a->save_dir) {
        g_autofree gchar *index = g_build_filename(a->save_dir, CAMERA_FRAMES_INDEX, NULL);
        a->save_index = fopen(index, "w");
        if (!a->save_index) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "--save-frames: cannot write %s", index);
            return HIL_EXIT_USAGE;
        }
        fprintf(a->save_index, "frame_seq,utime_us,file\n");
    }
    /* llvmpipe's threads: one (2 cores shared by the whole set; and one
     * thread keeps the image bit-identical run to run). Before any thread. */
    setenv("LP_NUM_THREADS", "1", 0);
    if (hil_proc_rates_only(p))
        return 0; /* --print-rates: no renderer needed */
    a->worker = worker_start(a, hil_proc_name(p), (uint64_t)hil_proc_cli(p)->seed, err);
    return a->worker ? 0 : HIL_EXIT_FAILURE;
}

/* RIG_STATE comes in batches of up to a rig wake's cycles: a deep queue. */
int camera_app_connect(hil_proc_t *p, void *app, GError **err)
{
    (void)app;
    (void)err;
    hil_node_set_queue_capacity(hil_proc_node(p), 1000);
    return 0;
}

/* ---- live ---------------------------------------------------------------------- */

static int unit_quat(const double q[4])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    return fabs(n - 1.0) <= 1e-6;
}

hil_reject_t camera_app_on_rig(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_rig_state_t *m = msg;
    app_t *a = user;
    if (!hil_finite_n(m->p_LC, 3) || !hil_finite_n(m->q_LC, 4) || !hil_finite_n(m->p_LM, 3) ||
        !hil_finite_n(m->q_LM, 4))
        return HIL_REJECT_NONFINITE;
    if (!unit_quat(m->q_LC) || !unit_quat(m->q_LM) || fabs(m->p_LC[0]) > 100 || fabs(m->p_LC[1]) > 100 ||
        fabs(m->p_LC[2]) > 100 || fabs(m->p_LM[0]) > 100 || fabs(m->p_LM[1]) > 100 || fabs(m->p_LM[2]) > 100)
        return HIL_REJECT_RANGE;
    camera_rig_sample_t s = {.utime = m->utime,
                             .p_LC = hil_v3_load(m->p_LC),
                             .p_LM = hil_v3_load(m->p_LM),
                             .q_LC = hil_quat_normalize(hil_quat_load(m->q_LC)),
                             .q_LM = hil_quat_normalize(hil_quat_load(m->q_LM)),
                             .state = m->state};
    return camera_ring_push(&a->ring, &s) == 0 ? HIL_ACCEPT : HIL_REJECT_REORDER;
}

/* The frame's job (after its bands), handed to the worker. */
static void submit_frame(app_t *a, const camera_frame_t *f)
{
    camera_worker_t *w = a->worker;
    w->sensor = a->sensor;
    w->sensor.exposure_s = f->exposure_s;
    w->prior_t = a->last_ok;
    w->prior = a->last_T;
    w->t_mid = f->t_mid;
    w->host_to_bus = hil_proc_now(a->proc) - g_get_real_time();
    w->frame_seq = a->frame_seq++;
    w->want_image = a->image_every > 0 && w->frame_seq % a->image_every == 0;
    worker_submit(w);
}

/* The input step of the frame exposed until t_e: the rig at mid-exposure
 * from the ring, and the frame handed to the worker. */
static void take_frame(app_t *a, int64_t t_e)
{
    camera_frame_t *f = &a->frame;
    *f = (camera_frame_t){.active = 1,
                          .t_e = t_e,
                          .t_mid = t_e - camera_stamp_to_end_us(&a->sensor, &a->K, a->exposure_s),
                          .t_pub = t_e + a->latency_us,
                          .exposure_s = a->exposure_s};
    a->n_frames++;
    camera_worker_t *w = a->worker;
    if (a->source.kind != CAMERA_SOURCE_RENDER) {
        /* a device or recorded frames: the rig is not needed to get them */
        f->rendered = 1;
        submit_frame(a, f);
        return;
    }
    if (hil_scn_blackout_at(&a->blackout, (double)(f->t_mid - a->t_start) * 1e-6)) {
        f->blackout = 1; /* the scenario's blackout: no tag in view, nothing to render */
        return;
    }
    camera_rig_view_t v;
    int have = camera_ring_at(&a->ring, f->t_mid, a->rig_timeout_us, &v) == 0;
    if (!have || f->t_mid - v.t0 > a->rig_timeout_us) {
        /* No message was dropped: the frame says so (STALE_INPUT) and is
         * counted as stale; the first frame, before the rig's first cycle,
         * is one of them on every run. */
        f->state_detail = "no fresh RIG_STATE: CAMERA_POSE stale input";
        a->n_stale++;
        return;
    }
    if (!v.tracking) {
        /* A rig that does not track (aligning, or stopped by its
         * supervisor) no longer shows the space scene: what the camera
         * sees then is no measurement of it. */
        f->state_detail = "rig not tracking (aligning or stopped): CAMERA_POSE stale input";
        a->n_stale++;
        return;
    }
    if (v.t1 != v.t0)
        a->n_interp++;
    else if (v.t0 != f->t_mid)
        a->n_held++;
    f->rendered = 1;
    camera_app_plan(a, f, w->band, &w->n_band);
    if (a->calerr.enabled) /* the true camera and bundle (camera/calerr.h) */
        for (int k = 0; k < w->n_band; k++) {
            camera_band_t *bd = &w->band[k];
            bd->T_start = camera_calerr_true_T_CM(&a->calerr, bd->T_start);
            bd->T_mid = camera_calerr_true_T_CM(&a->calerr, bd->T_mid);
            bd->T_end = camera_calerr_true_T_CM(&a->calerr, bd->T_end);
        }
    submit_frame(a, f);
}

/* The publication step: the worker's result (waited for if need be) as
 * CAMERA_POSE (and CAMERA_IMAGE), stamped at mid-exposure. */
static void publish_frame(hil_proc_t *p, app_t *a)
{
    hil_node_t *node = hil_proc_node(p);
    camera_frame_t *f = &a->frame;
    const int realtime = hil_proc_cli(p)->clock == HIL_CLOCK_REALTIME;
    f->active = 0;
    hil_camera_pose_t m = {
        .utime = f->t_mid, .seq = a->seq++, .frame_seq = -1, .q_CM = {1, 0, 0, 0}, .exposure_s = f->exposure_s};
    int32_t ids[CAMERA_MAX_DETECTIONS];
    m.tag_ids = ids;
    camera_worker_t *w = a->worker;
    if (f->rendered) {
        int64_t t0 = hil_mono_us();
        if (worker_join(p, a)) {
            if (realtime) {
                if (a->n_overrun++ == 0)
                    fprintf(stderr,
                            "%s: frame %lld was not done at its publication time (exposure end + latency "
                            "%.3f s): published late; overruns are counted (camera_worker at exit)\n",
                            hil_proc_name(p), (long long)w->frame_seq, a->latency);
            } else {
                a->n_waited++;
                a->wait_ms += (double)(hil_mono_us() - t0) * 1e-3;
            }
        }
        if (w->render_failed) {
            hil_proc_fail(p, "%s", w->src_err);
            return;
        }
    }
    if (f->blackout) {
        m.status = HIL_CAMERA_POSE_T_STATUS_NO_DETECTION;
    } else if (!f->rendered) {
        m.status = HIL_CAMERA_POSE_T_STATUS_STALE_INPUT;
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, f->state_detail);
    } else if (w->no_frame) {
        if (a->n_no_frame++ == 0)
            fprintf(stderr, "%s: %s: CAMERA_POSE stale input (counted: camera_source at exit)\n", hil_proc_name(p),
                    w->src_err);
        m.status = HIL_CAMERA_POSE_T_STATUS_STALE_INPUT;
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no frame from the source: CAMERA_POSE stale input");
    } else {
        m.utime = w->t_stamp; /* the source's (render: the schedule's, t_mid) */
        a->exposure_s = camera_ae_next(&a->sensor, f->exposure_s, w->mean_dn);
        const camera_pose_t *pose = w->pose;
        int st = w->status;
        m.frame_seq = w->frame_seq;
        m.status = (int8_t)st;
        m.n_tags = (int16_t)pose->n_tags;
        for (int i = 0; i < pose->n_tags; i++)
            ids[i] = pose->tag_ids[i];
        m.n_corners = (int16_t)pose->n_corners;
        if (st != CAMERA_NO_DETECTION) {
            hil_v3_store(pose->T_CM.p, m.p_CM);
            hil_quat_store(hil_mat3_to_quat(pose->T_CM.R), m.q_CM);
            m.reproj_rms_px = pose->reproj_rms_px;
            m.ambiguity = pose->ambiguity;
            memcpy(m.cov, pose->cov, sizeof m.cov);
        }
        if (st == CAMERA_OK) {
            a->last_ok = w->t_stamp;
            a->last_T = pose->T_CM;
        }
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING,
                           st == CAMERA_OK             ? NULL
                           : st == CAMERA_NO_DETECTION ? "bundle lost"
                                                       : "pose not valid");
        if (w->want_image) {
            hil_camera_image_t im = {.utime = w->t_stamp,
                                     .seq = a->img_seq++,
                                     .frame_seq = w->frame_seq,
                                     .width = w->small_w,
                                     .height = w->small_h,
                                     .stride = w->small_w,
                                     .size = w->small_w * w->small_h,
                                     .data = w->small};
            if (HIL_PROC_PUBLISH(p, "CAMERA_IMAGE", hil_camera_image_t, &im) != 0)
                return;
        }
    }
    /* The publication time: the step's in lockstep (t_pub, or the quantum
     * after it); the wall clock's now in real time. */
    int64_t pub = hil_proc_now(p);
    if (realtime && (double)(pub - f->t_pub) * 1e-3 > a->max_late_ms)
        a->max_late_ms = (double)(pub - f->t_pub) * 1e-3;
    m.latency_s = (double)(pub - m.utime) * 1e-6;
    HIL_PROC_PUBLISH(p, "CAMERA_POSE", hil_camera_pose_t, &m);
}

int64_t camera_app_step(hil_proc_t *p, void *app, int64_t now)
{
    app_t *a = app;
    if (!a->started) {
        a->started = 1;
        a->t_start = now;
        a->next_te = (now + a->period_us - 1) / a->period_us * a->period_us;
    }
    if (a->frame.active && now >= a->frame.t_pub)
        publish_frame(p, a);
    if (!a->frame.active && now >= a->next_te + a->input_delay_us) {
        if (hil_proc_cli(p)->clock == HIL_CLOCK_REALTIME)
            while (now >= a->next_te + a->period_us + a->input_delay_us) { /* fell behind: skip, on the grid */
                a->next_te += a->period_us;
                a->n_skipped++;
            }
        take_frame(a, a->next_te);
        a->next_te += a->period_us;
        if (now >= a->frame.t_pub) /* latency == input_delay: no overlap */
            publish_frame(p, a);
    }
    return a->frame.active ? a->frame.t_pub : a->next_te + a->input_delay_us;
}

int camera_app_finish(hil_proc_t *p, void *app, int status)
{
    app_t *a = app;
    /* a frame still in the worker (stopped before its publication): its
     * CPU is counted while the clock is up (tens of ms) */
    if (a->frame.active && a->frame.rendered) {
        worker_join(p, a);
        a->frame.active = 0;
    }
    printf("camera_frames %lld rendered %lld stale %lld skipped %lld\n", (long long)a->n_frames,
           (long long)a->frame_seq, (long long)a->n_stale, (long long)a->n_skipped);
    if (a->source.kind == CAMERA_SOURCE_RENDER) /* another source's frames do not come from the rig */
        printf("camera_rig interpolated %lld held %lld exact %lld\n", (long long)a->n_interp, (long long)a->n_held,
               (long long)(a->frame_seq - a->n_interp - a->n_held));
    if (a->worker)
        printf("camera_tags kept %lld dropped %lld\ncamera_region cropped %lld whole_again %lld\n",
               (long long)a->worker->tags_kept, (long long)a->worker->tags_dropped, (long long)a->worker->n_cropped,
               (long long)a->worker->n_fallback);
    camera_app_print_effects(a);
    if (a->source.kind != CAMERA_SOURCE_RENDER)
        printf("camera_source %s no_frame %lld\n", camera_source_kind_name(a->source.kind), (long long)a->n_no_frame);
    printf("camera_worker waited %lld wait_ms %.1f overruns %lld late_max_ms %.1f cpu_ms %.1f\n",
           (long long)a->n_waited, a->wait_ms, (long long)a->n_overrun, a->max_late_ms, a->worker_cpu_ms);
    fflush(stdout);
    return status;
}

void camera_app_destroy(void *app)
{
    app_t *a = app;
    worker_stop(a->worker);
    a->worker = NULL;
    if (a->save_index)
        fclose(a->save_index);
    a->save_index = NULL;
}
