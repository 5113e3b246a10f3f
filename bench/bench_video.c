/* hil-report --video on 24 s of capture (the paper run's span to CAPTURED)
 * at its defaults (1280 x 720, 25 fps: 601 frames), the target < 60 s on two
 * cores (issue 23). The log is fabricated with the capture run's rates
 * (PLANT_TRUTH 100 Hz, RIG_STATE 250 Hz, MASS_ESTIMATE 4 Hz per method for
 * three methods, CAMERA_IMAGE 320 x 240 at 1 Hz): the cost is the frames'
 * (render, text, encode), not the log's. Prints the wall time, the CPU time
 * of hil-report and its ffmpeg (their rusage), and the load average it ran
 * under. Needs $HIL_BIN (make bench sets it). */
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "hil/hil_camera_image_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "hil/hil_rig_state_t.h"
#include "common/hil_node.h"
#include "hil/hil_msgtypes.h"
#include "hil/hil_plant_truth_t.h"

#define SPAN_S 24.0

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* msg of type on channel at timestamp (us) (tests/testlog.h's, without Check) */
static void put(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg, int64_t us)
{
    int len = type->encoded_size(msg);
    char *buf = g_malloc((gsize)len);
    if (type->encode(buf, 0, len, msg) != len)
        abort();
    lcm_eventlog_event_t ev = {.timestamp = us,
                               .channellen = (int32_t)strlen(channel),
                               .datalen = len,
                               .channel = (char *)channel,
                               .data = buf};
    if (lcm_eventlog_write_event(log, &ev) != 0)
        abort();
    g_free(buf);
}

static void write_log(const char *path)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    uint8_t img[320 * 240];
    for (int k = 0; k <= (int)(SPAN_S * 1000); k++) { /* 1 ms steps */
        double t = k * 1e-3;
        int64_t us = (int64_t)k * 1000;
        if (k % 10 == 0) {
            hil_plant_truth_t m;
            memset(&m, 0, sizeof m);
            m.utime = us;
            m.seq = k / 10;
            m.q_IB[0] = m.q_IE[0] = 1;
            double a = 0.05 * t;
            m.rt_I[0] = 4.0 - 0.1 * t, m.rt_I[1] = 1.0, m.rt_I[2] = 0.5;
            m.q_IT[0] = cos(a), m.q_IT[3] = sin(a);
            m.pe_I[0] = 1.0 + 0.1 * t;
            put(log, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), &m, us);
        }
        if (k % 4 == 0) {
            hil_rig_state_t r;
            memset(&r, 0, sizeof r);
            r.utime = us;
            r.p_LC[0] = 1.0 + 0.01 * t, r.p_LC[2] = 1.2, r.q_LC[0] = 1;
            r.p_LM[0] = 2.0, r.p_LM[2] = 1.2, r.q_LM[0] = 1;
            put(log, "RIG_STATE", HIL_MSG(hil_rig_state_t), &r, us);
        }
        for (int meth = 0; meth < 3 && k % 250 == 0; meth++) {
            hil_mass_estimate_t e;
            memset(&e, 0, sizeof e);
            e.utime = us, e.method = (int8_t)meth, e.in_use = meth == 2, e.status = 1;
            e.m0 = 650 + 30 * exp(-t), e.sigma_m0 = 5 * exp(-0.1 * t), e.b0_B[0] = 0.5, e.b0_B[2] = 0.8;
            put(log, "MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), &e, us);
        }
        if (k % 1000 == 0) {
            for (int i = 0; i < 320 * 240; i++)
                img[i] = (uint8_t)((i % 320 + i / 320 + k / 100) & 0xff);
            hil_camera_image_t im;
            memset(&im, 0, sizeof im);
            im.utime = us, im.width = 320, im.height = 240, im.stride = 320, im.size = 320 * 240, im.data = img;
            put(log, "CAMERA_IMAGE", HIL_MSG(hil_camera_image_t), &im, us);
        }
    }
    lcm_eventlog_destroy(log);
}

int main(void)
{
    const char *bin = getenv("HIL_BIN");
    if (!bin) {
        fprintf(stderr, "bench_video: HIL_BIN not set (make bench sets it)\n");
        return 1;
    }
    char *dir = g_dir_make_tmp("bench-video-XXXXXX", NULL);
    g_autofree char *log = g_build_filename(dir, "run.lcmlog", NULL), *out = g_build_filename(dir, "out", NULL);
    g_autofree char *exe = g_build_filename(bin, "hil-report", NULL);
    write_log(log);
    double load[1] = {NAN};
    getloadavg(load, 1);
    const char *argv[] = {exe, log, "--out", out, "--no-figures", "--video", NULL};
    double t0 = now_s();
    int status = 0;
    g_autoptr(GError) err = NULL;
    gboolean ok =
        g_spawn_sync(NULL, (char **)argv, NULL, G_SPAWN_STDOUT_TO_DEV_NULL, NULL, NULL, NULL, NULL, &status, &err);
    double wall = now_s() - t0;
    struct rusage ru;
    getrusage(RUSAGE_CHILDREN, &ru);
    double cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_sec +
                 1e-6 * (double)ru.ru_stime.tv_usec;
    if (!ok || !g_spawn_check_wait_status(status, NULL)) {
        fprintf(stderr, "bench_video: hil-report --video failed%s%s\n", err ? ": " : "", err ? err->message : "");
        return 1;
    }
    printf("bench_video capture_s %.0f frames 601 size 1280x720 fps 25 wall_s %.1f cpu_s %.1f (target: wall < 60 s on "
           "two cores) load_avg_1min %.1f\n",
           SPAN_S, wall, cpu, load[0]);
    g_autofree char *mp4 = g_build_filename(out, "video.mp4", NULL),
                    *ini = g_build_filename(out, "video_views.ini", NULL);
    g_autofree char *txt = g_build_filename(out, "summary.txt", NULL),
                    *js = g_build_filename(out, "summary.json", NULL);
    g_unlink(mp4), g_unlink(ini), g_unlink(txt), g_unlink(js), g_unlink(log);
    g_rmdir(out), g_rmdir(dir);
    g_free(dir);
    return 0;
}
