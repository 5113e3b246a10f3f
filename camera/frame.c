/* One frame of hil-camera (camera.h: camera_frame_measure): the image of
 * the frame's bands, the sensor's noise and the measurement, in the region
 * the detector searches when that is all it reads. */
#include <time.h>

#include "camera/camera.h"

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Render and noise the box; times into *c. 0 or -1. */
static int image_box(camera_sim_t *sim, const camera_sensor_t *sensor, const camera_band_t *band, int n_band,
                     const int box[4], int W, int H, uint8_t *img, hil_rand_t *rng, camera_frame_cost_t *c)
{
    double t0 = cpu_s();
    camera_sim_set_region(sim, box[0], box[1], box[2], box[3]);
    int rc = camera_sim_image_bands(sim, band, n_band, img);
    camera_sim_clear_region(sim);
    double t1 = cpu_s();
    c->render_s += t1 - t0;
    if (rc != 0)
        return -1;
    camera_noise_apply_region(sensor, img, W, H, box[0], box[1], box[2], box[3], rng);
    c->noise_s += cpu_s() - t1;
    return 0;
}

int camera_frame_measure(camera_sim_t *sim, const camera_measurer_t *m, const camera_sensor_t *sensor,
                         const camera_band_t *band, int n_band, const hil_xform_t *prior, int crop, uint8_t *img,
                         hil_rand_t *rng, camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *pose,
                         camera_frame_cost_t *cost)
{
    const int W = m->K->width, H = m->K->height;
    camera_frame_cost_t c = {.box = {0, 0, W, H}};
    int status = CAMERA_MEASURE_NEED_IMAGE;
    if (crop && camera_measure_region(m, prior, c.box) == 0) {
        /* the generator as at the frame's start: a fallback draws the
         * whole image's noise again, the same numbers */
        const hil_rand_t rng0 = *rng;
        c.cropped = 1;
        if (image_box(sim, sensor, band, n_band, c.box, W, H, img, rng, &c) != 0)
            return -1;
        double t0 = cpu_s();
        status = camera_measure_in_region(m, img, prior, det, n_det, n_dropped, pose);
        c.measure_s += cpu_s() - t0;
        if (status == CAMERA_MEASURE_NEED_IMAGE) {
            c.fallback = 1;
            *rng = rng0;
        }
    }
    if (status == CAMERA_MEASURE_NEED_IMAGE) {
        const int whole[4] = {0, 0, W, H};
        if (image_box(sim, sensor, band, n_band, whole, W, H, img, rng, &c) != 0)
            return -1;
        c.box[0] = c.box[1] = 0;
        c.box[2] = W;
        c.box[3] = H;
        double t0 = cpu_s();
        status = camera_measure(m, img, prior, det, n_det, n_dropped, pose);
        c.measure_s += cpu_s() - t0;
    }
    if (cost)
        *cost = c;
    return status;
}
