/* The camera frame's cost, whole image against the detector's region only
 * (issue 21 item 2, camera_frame_measure()), in one run: a capture-like
 * approach of NF frames at 4 Hz (the bundle from 1.0 m to 0.35 m, turning
 * and drifting, a few frames with the bundle half out of the view), each
 * frame measured both ways from the same noise generator state and the
 * same prior (the last frame's pose, as hil-camera), in alternating order.
 * Per frame the process's CPU (llvmpipe's thread included) of the render,
 * the noise and the measurement (detect, refine, pose).
 *
 * Prints "name value" lines:
 *   camera_crop_frames, _cropped, _whole_again   frames; measured on the
 *       region; of those, rendered again whole (the region did not stand);
 *   camera_crop_{whole,region}_{render,noise,measure,frame}_cpu_ms  means;
 *   camera_crop_region_px_share   the region's mean share of the image;
 *   camera_crop_frame_cost_ratio  whole / region frame (mean CPU);
 *   camera_crop_frame_cost_ratio_images  the same with hil-camera's
 *       CAMERA_IMAGE frames (every [output] image_every-th, whole either way);
 *   camera_crop_pose_differ  frames whose status, detections or pose differ
 *       (must be 0: the exit status is 1 otherwise).
 * Run from the repository root (make bench does). */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"

#define NF 96

typedef struct path {
    hil_rand_t rng;
    hil_xform_t prior;
    int have_prior;
    uint8_t *img;
    camera_detection_t det[CAMERA_MAX_DETECTIONS];
    camera_pose_t pose;
    int status, n_det;
    double render, noise, measure; /* sums, s */
} path_t;

static int load(camera_intrinsics_t *K, camera_sensor_t *sensor, camera_scene_t *scene, camera_detector_cfg_t *dc,
                camera_pose_cfg_t *pc, camera_bundle_t *b, long *image_every)
{
    GError *err = NULL;
    hil_config_t *c = hil_config_load("config/camera/camera.ini", &err);
    if (!c || camera_config_load(c, K, sensor, scene, dc, pc, &err) != 0 ||
        hil_config_get_int_in(c, "output", "image_every", 0, 1000000, image_every, &err) != 0) {
        fprintf(stderr, "bench_camera_crop: %s\n", err->message);
        return -1;
    }
    hil_config_destroy(c);
    c = hil_config_load("config/camera/bundle.ini", &err);
    if (!c || camera_bundle_load(c, b, &err) != 0) {
        fprintf(stderr, "bench_camera_crop: %s\n", err->message);
        return -1;
    }
    hil_config_destroy(c);
    return 0;
}

/* Frame f of the approach: M in C. */
static hil_xform_t view(int f)
{
    double t = (double)f / (NF - 1), d = 1.0 - 0.65 * t;
    hil_mat3_t R_MC = hil_quat_to_mat3(hil_quat_exp(hil_v3(0.3 * sin(2.1 * t), 0.25 * cos(1.7 * t), 0.2 * t)));
    /* drifting sideways; around t = 0.5 the bundle half out of the view */
    double off = 0.05 * sin(5 * t) + (fabs(t - 0.5) < 0.04 ? 0.25 * d : 0);
    hil_vec3_t c_M = hil_v3_add(hil_v3(off, 0.03 * cos(3 * t), 0), hil_m3_mul_v(R_MC, hil_v3(0, 0, -d)));
    return hil_xform_inverse(hil_xform(R_MC, c_M));
}

static int frame(camera_sim_t *sim, const camera_measurer_t *m, const camera_sensor_t *s, hil_xform_t T, int crop,
                 path_t *p, camera_frame_cost_t *c)
{
    camera_band_t band = {0, m->K->height, T, T, T, 1};
    int n_drop;
    p->status = camera_frame_measure(sim, m, s, &band, 1, p->have_prior ? &p->prior : NULL, crop, p->img, &p->rng,
                                     p->det, &p->n_det, &n_drop, &p->pose, c);
    if (p->status < 0)
        return -1;
    p->render += c->render_s;
    p->noise += c->noise_s;
    p->measure += c->measure_s;
    if (p->status == CAMERA_OK) {
        p->prior = p->pose.T_CM;
        p->have_prior = 1;
    }
    return 0;
}

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t dc;
    camera_pose_cfg_t pc;
    camera_bundle_t b;
    long image_every = 0;
    if (load(&K, &sensor, &scene, &dc, &pc, &b, &image_every) != 0)
        return 1;
    GError *err = NULL;
    camera_sim_t *sim = camera_sim_create(&K, &b, &scene, &err);
    if (!sim) {
        fprintf(stderr, "bench_camera_crop: %s\n", err->message);
        return 1;
    }
    camera_detector_t *det = camera_detector_create(&dc);
    camera_measurer_t m = {&K, &b, &dc, &pc, det, dc.roi};
    static path_t whole, region;
    path_t *p[2] = {&whole, &region};
    for (int i = 0; i < 2; i++) {
        hil_rand_seed(&p[i]->rng, 3, hil_rand_hash("hil-camera"));
        p[i]->img = malloc((size_t)K.width * (size_t)K.height);
    }
    int cropped = 0, again = 0, differ = 0;
    double px_share = 0, mix_s = 0;
    for (int f = 0; f < NF; f++) {
        hil_xform_t T = view(f);
        camera_frame_cost_t c[2];
        for (int k = 0; k < 2; k++) { /* alternating order: neither path always has the warm caches */
            int i = (f + k) % 2;
            if (frame(sim, &m, &sensor, T, i, p[i], &c[i]) != 0) {
                fprintf(stderr, "bench_camera_crop: render failed\n");
                return 1;
            }
        }
        cropped += c[1].cropped;
        again += c[1].fallback;
        px_share += (double)(c[1].box[2] - c[1].box[0]) * (c[1].box[3] - c[1].box[1]) / ((double)K.width * K.height);
        const camera_frame_cost_t *cm = image_every > 0 && f % image_every == 0 ? &c[0] : &c[1];
        mix_s += cm->render_s + cm->noise_s + cm->measure_s;
        differ += whole.status != region.status || whole.n_det != region.n_det ||
                  memcmp(whole.det, region.det, (size_t)whole.n_det * sizeof whole.det[0]) != 0 ||
                  memcmp(&whole.pose.T_CM, &region.pose.T_CM, sizeof whole.pose.T_CM) != 0 ||
                  memcmp(whole.rng.s, region.rng.s, sizeof whole.rng.s) != 0;
    }
    const char *name[2] = {"whole", "region"};
    double frame_ms[2];
    printf("camera_crop_frames %d\ncamera_crop_cropped %d\ncamera_crop_whole_again %d\n", NF, cropped, again);
    for (int i = 0; i < 2; i++) {
        frame_ms[i] = (p[i]->render + p[i]->noise + p[i]->measure) / NF * 1e3;
        printf("camera_crop_%s_render_cpu_ms %.2f\ncamera_crop_%s_noise_cpu_ms %.2f\ncamera_crop_%s_measure_cpu_ms "
               "%.2f\ncamera_crop_%s_frame_cpu_ms %.2f\n",
               name[i], p[i]->render / NF * 1e3, name[i], p[i]->noise / NF * 1e3, name[i], p[i]->measure / NF * 1e3,
               name[i], frame_ms[i]);
    }
    printf("camera_crop_region_px_share %.3f\n", px_share / NF);
    printf("camera_crop_frame_cost_ratio %.2f\n", frame_ms[0] / frame_ms[1]);
    /* hil-camera's mix: its CAMERA_IMAGE frames are whole either way */
    double mix = mix_s / NF * 1e3;
    printf("camera_crop_frame_cpu_ms_images %.2f\ncamera_crop_frame_cost_ratio_images %.2f\n", mix, frame_ms[0] / mix);
    printf("camera_crop_pose_differ %d\n", differ);
    for (int i = 0; i < 2; i++)
        free(p[i]->img);
    camera_detector_destroy(det);
    camera_sim_destroy(sim);
    return differ ? 1 : 0;
}
