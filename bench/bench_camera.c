/* Cost of the camera pipeline at the default 1280x960 (docs/CAMERA.md), by
 * stage: render (OSMesa, the distorted image directly), distort (now a
 * copy), noise, detect (AprilTag 3.3, whole image), refine (sub-pixel
 * edges), undistort (corner points), pose (IPPE_SQUARE + LM + covariance);
 * render_warp + distort_warp: the former chain (pinhole canvas, then the
 * distortion map); image_blur4: motion blur of 4 slices (camera_sim_image_blur); image_bands8: a rolling
 * shutter's frame in 8 bands of rows (camera_sim_image_bands). Medians over 40 frames at 0.3-0.8 m of the process's CPU
 * time (llvmpipe renders in its own thread; the machine may be shared) and
 * wall time; detection also at quad_decimate 1 and 3 (tags found counted);
 * detect..pose as hil-camera runs them (camera_measure() in the region of a
 * prior: the true pose, and one 1 cm and 2 deg off), with the mean frame on
 * that path. Then the exposure-to-publication latency of hil-camera in real
 * time (CAMERA_POSE latency_s, fed by hil-rigfeed) when $HIL_BIN holds them.
 * Prints "name value" lines. Run from the repository root (make bench does). */
#include <glib.h>
#include <lcm/lcm.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "hil/hil_camera_pose_t.h"
#include "launch/launch_child.h"

#define NF 40

static double now_s(clockid_t c)
{
    struct timespec ts;
    clock_gettime(c, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

enum {
    S_RENDER,
    S_DISTORT,
    S_NOISE,
    S_DETECT,
    S_REFINE,
    S_UNDIST,
    S_POSE,
    S_DETECT1,
    S_DETECT3,
    S_MEAS_ROI,
    S_MEAS_ROI_OFF,
    S_RENDER_WARP,
    S_DISTORT_WARP,
    S_BLUR4,
    S_BANDS8,
    NS
};
static const char *kStage[NS] = {"render",       "distort",          "noise",
                                 "detect",       "refine",           "undistort",
                                 "pose",         "detect_decimate1", "detect_decimate3",
                                 "measure_roi",  "measure_roi_off",  "render_warp",
                                 "distort_warp", "image_blur4",      "image_bands8"};

static void on_pose(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    GArray *lat = user;
    hil_camera_pose_t m;
    if (hil_camera_pose_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    if (m.status != HIL_CAMERA_POSE_T_STATUS_STALE_INPUT) {
        double l = m.latency_s;
        g_array_append_val(lat, l);
    }
    hil_camera_pose_t_decode_cleanup(&m);
}

static void bench_latency(void)
{
    const char *bin = getenv("HIL_BIN");
    char *cam = g_build_filename(bin && *bin ? bin : "build/bin", "hil-camera", NULL);
    char *feed = g_build_filename(bin && *bin ? bin : "build/bin", "hil-rigfeed", NULL);
    if (!g_file_test(cam, G_FILE_TEST_IS_EXECUTABLE) || !g_file_test(feed, G_FILE_TEST_IS_EXECUTABLE)) {
        printf("camera_latency skipped (no hil-camera or hil-rigfeed)\n");
        g_free(cam);
        g_free(feed);
        return;
    }
    char url[128];
    g_snprintf(url, sizeof url, "udpm://239.255.76.69:%d?ttl=0", 7600 + (int)(getpid() % 150));
    char url_arg[160];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    GArray *lat = g_array_new(FALSE, FALSE, sizeof(double));
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, lat);
    lcm_handle_timeout(lcm, 0);
    const char *fargv[] = {feed, url_arg, "--approach=30", NULL}, *cargv[] = {cam, url_arg, NULL};
    pid_t pf = launch_child_spawn_plain(fargv, NULL, NULL, NULL, 0, NULL);
    pid_t pc = launch_child_spawn_plain(cargv, NULL, NULL, NULL, 0, NULL);
    double end = now_s(CLOCK_MONOTONIC) + 30;
    while (pf > 0 && pc > 0 && lat->len < 20 && now_s(CLOCK_MONOTONIC) < end)
        lcm_handle_timeout(lcm, 100);
    for (int k = 0; k < 2; k++) { /* never kill(-1): a process that did not start has no pid */
        pid_t p = k ? pf : pc;
        if (p > 0) {
            kill(p, SIGTERM);
            waitpid(p, NULL, 0);
        }
    }
    if (lat->len > 0) {
        double *v = (double *)(void *)lat->data;
        int n = (int)lat->len;
        double mx = 0;
        for (int i = 0; i < n; i++)
            mx = fmax(mx, v[i]);
        printf("camera_latency_median_ms %.2f\ncamera_latency_max_ms %.2f\ncamera_latency_frames %d\n",
               median(v, n) * 1e3, mx * 1e3, n);
    } else {
        printf("camera_latency failed (no CAMERA_POSE)\n");
    }
    g_array_free(lat, TRUE);
    lcm_destroy(lcm);
    g_free(cam);
    g_free(feed);
}

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    GError *err = NULL;
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t dc;
    camera_pose_cfg_t pc;
    camera_bundle_t b;
    hil_config_t *c = hil_config_load("config/camera/camera.ini", &err);
    if (!c || camera_config_load(c, &K, &sensor, &scene, &dc, &pc, &err) != 0) {
        fprintf(stderr, "bench_camera: %s\n", err->message);
        return 1;
    }
    hil_config_destroy(c);
    c = hil_config_load("config/camera/bundle.ini", &err);
    if (!c || camera_bundle_load(c, &b, &err) != 0) {
        fprintf(stderr, "bench_camera: %s\n", err->message);
        return 1;
    }
    hil_config_destroy(c);
    camera_sim_t *sim = camera_sim_create(&K, &b, &scene, &err);
    if (!sim) {
        fprintf(stderr, "bench_camera: %s\n", err->message);
        return 1;
    }
    /* the former chain (pinhole canvas, then the distortion map), for comparison */
    camera_sim_t *warp = camera_sim_create_mode(&K, &b, &scene, CAMERA_SIM_WARP, &err);
    if (!warp) {
        fprintf(stderr, "bench_camera: %s\n", err->message);
        return 1;
    }
    uint8_t *img_warp = malloc((size_t)K.width * (size_t)K.height);
    camera_detector_t *det = camera_detector_create(&dc);
    camera_detector_cfg_t dc1 = dc, dc3 = dc;
    dc1.quad_decimate = 1;
    dc3.quad_decimate = 3;
    camera_detector_t *det1 = camera_detector_create(&dc1), *det3 = camera_detector_create(&dc3);
    int found[3] = {0};
    camera_measurer_t roi = {&K, &b, &dc, &pc, det, 1};
    uint8_t *img = malloc((size_t)K.width * (size_t)K.height);
    hil_rand_t rng;
    hil_rand_seed(&rng, 1, 12);
    static double wall[NS][NF], cpu[NS][NF];
    int ok = 0;
    for (int f = 0; f < NF; f++) {
        double d = 0.3 + 0.5 * f / (NF - 1), a = 0.3 * sin(f);
        hil_xform_t T = hil_xform(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.2 * cos(f), a, 0.1))), hil_v3(0.01, 0.03, d));
        double w0[NS + 1], c0[NS + 1];
        camera_detection_t dets[CAMERA_MAX_DETECTIONS], dets2[CAMERA_MAX_DETECTIONS];
        camera_pose_t pose;
        int n = 0;
        for (int s = 0; s <= NS; s++) {
            w0[s] = now_s(CLOCK_MONOTONIC);
            c0[s] = now_s(CLOCK_PROCESS_CPUTIME_ID);
            switch (s) {
            case S_RENDER: camera_sim_render(sim, T); break;
            case S_DISTORT: camera_sim_distort(sim, img); break;
            case S_NOISE: camera_noise_apply(&sensor, img, K.width * K.height, &rng); break;
            case S_DETECT:
                n = camera_detect(det, img, K.width, K.height, K.width, dets, CAMERA_MAX_DETECTIONS, NULL);
                found[1] += n;
                break;
            case S_REFINE: camera_refine_corners(&K, img, K.width, dets, n, 1.5); break;
            case S_UNDIST: camera_undistort_detections(&K, dets, n); break;
            case S_POSE: ok += camera_pose_estimate(&K, &b, &pc, dets, n, NULL, &pose) == CAMERA_OK; break;
            case S_DETECT1:
                found[0] += camera_detect(det1, img, K.width, K.height, K.width, dets2, CAMERA_MAX_DETECTIONS, NULL);
                break;
            case S_MEAS_ROI: {
                /* hil-camera's path: detect..pose with the region from a prior */
                int nr;
                camera_pose_t pr;
                camera_measure(&roi, img, &T, dets2, &nr, NULL, &pr);
                break;
            }
            case S_MEAS_ROI_OFF: {
                /* the same with a prior as old as a frame: 1 cm and 2 deg off */
                int nr;
                camera_pose_t pr;
                hil_xform_t off = T;
                off.p = hil_v3_add(T.p, hil_v3(0.006 * cos(f), 0.006 * sin(f), 0.005));
                off.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.02 * sin(f), 0.02 * cos(f), 0.02))), T.R);
                camera_measure(&roi, img, &off, dets2, &nr, NULL, &pr);
                break;
            }
            case S_RENDER_WARP: camera_sim_render(warp, T); break;
            case S_DISTORT_WARP: camera_sim_distort(warp, img_warp); break;
            case S_BLUR4: {
                /* motion blur, 4 slices: 5 mm and 1 deg over the exposure */
                hil_xform_t t1 = {hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3(0, 0.017, 0))), T.R),
                                  hil_v3_add(T.p, hil_v3(0.005, 0, 0))};
                camera_sim_image_blur(sim, T, t1, 4, img_warp);
                break;
            }
            case S_BANDS8: {
                /* a rolling shutter's frame in 8 bands of 120 rows (scissored renders), 5 mm over the readout */
                camera_band_t bd[8];
                for (int i = 0; i < 8; i++) {
                    hil_xform_t Ti = {T.R, hil_v3_add(T.p, hil_v3(0.005 * (i - 3.5) / 8, 0, 0))};
                    bd[i] = (camera_band_t){i * K.height / 8, (i + 1) * K.height / 8, Ti, Ti, Ti, 1};
                }
                camera_sim_image_bands(sim, bd, 8, img_warp);
                break;
            }
            case S_DETECT3:
                found[2] += camera_detect(det3, img, K.width, K.height, K.width, dets2, CAMERA_MAX_DETECTIONS, NULL);
                break;
            default: break;
            }
        }
        for (int s = 0; s < NS; s++) {
            wall[s][f] = w0[s + 1] - w0[s];
            cpu[s][f] = c0[s + 1] - c0[s];
        }
    }
    printf("camera_frame_size %dx%d\ncamera_frames %d\ncamera_frames_ok %d\ncamera_quad_decimate %.0f\n", K.width,
           K.height, NF, ok, dc.quad_decimate);
    double tot_w = 0, tot_c = 0;
    for (int s = 0; s < NS; s++) {
        double mw = median(wall[s], NF) * 1e3, mc = median(cpu[s], NF) * 1e3;
        printf("camera_%s_ms %.2f\ncamera_%s_cpu_ms %.2f\n", kStage[s], mw, kStage[s], mc);
        if (s < S_DETECT1) {
            tot_w += mw;
            tot_c += mc;
        }
    }
    printf("camera_tags_found_decimate1 %d\ncamera_tags_found_decimate2 %d\ncamera_tags_found_decimate3 %d\n", found[0],
           found[1], found[2]);
    printf("camera_frame_ms %.2f\ncamera_frame_cpu_ms %.2f\ncamera_fps_one_core %.1f\n", tot_w, tot_c, 1e3 / tot_c);
    /* means as well: a lockstep run pays the mean frame, not the median one */
    double mean_path = 0, mean_off = 0;
    for (int f = 0; f < NF; f++) {
        double chain = cpu[S_RENDER][f] + cpu[S_DISTORT][f] + cpu[S_NOISE][f];
        mean_path += (chain + cpu[S_MEAS_ROI][f]) / NF;
        mean_off += (chain + cpu[S_MEAS_ROI_OFF][f]) / NF;
    }
    printf("camera_frame_roi_cpu_mean_ms %.2f\ncamera_frame_roi_off_cpu_mean_ms %.2f\n", mean_path * 1e3,
           mean_off * 1e3);
    double roi_c =
        median(cpu[S_RENDER], NF) + median(cpu[S_DISTORT], NF) + median(cpu[S_NOISE], NF) + median(cpu[S_MEAS_ROI], NF);
    double roi_off = roi_c - median(cpu[S_MEAS_ROI], NF) + median(cpu[S_MEAS_ROI_OFF], NF);
    printf("camera_frame_roi_cpu_ms %.2f\ncamera_fps_roi_one_core %.1f\ncamera_frame_roi_off_cpu_ms %.2f\n",
           roi_c * 1e3, 1.0 / roi_c, roi_off * 1e3);
    free(img);
    free(img_warp);
    camera_sim_destroy(warp);
    camera_detector_destroy(det);
    camera_detector_destroy(det1);
    camera_detector_destroy(det3);
    camera_sim_destroy(sim);
    bench_latency();
    return 0;
}
