/* A frame's timing (camera.h): which rows the sensor exposes when (global or
 * rolling shutter), the renders of the motion blur over each exposure, and
 * the auto-exposure's next exposure. Pure: the rig's poses come through a
 * callback (hil-camera's ring, a test's script). */
#include <math.h>

#include "camera/camera.h"

static int64_t us_of(double s) { return llround(s * 1e6); }

int64_t camera_stamp_to_end_us(const camera_sensor_t *s, const camera_intrinsics_t *K, double exposure_s)
{
    int64_t half = llround(0.5e6 * exposure_s);
    return s->rolling ? half + us_of(0.5 * (K->height - 1) * s->line_time_s) : half;
}

/* Bands of a rolling shutter: the readout's image motion over blur_step_px. */
static int n_bands(const camera_sensor_t *s, const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T_mid,
                   int64_t t_mid, camera_pose_at_fn at, void *user, double *readout_px)
{
    *readout_px = 0;
    if (!s->rolling)
        return 1;
    int64_t half_ro = us_of(0.5 * (K->height - 1) * s->line_time_s);
    hil_xform_t T0 = T_mid, T1 = T_mid;
    if (at(user, t_mid - half_ro, &T0) != 0)
        T0 = T_mid;
    if (at(user, t_mid + half_ro, &T1) != 0)
        T1 = T_mid;
    *readout_px = camera_image_motion_px(K, b, T0, T1);
    double n = ceil(*readout_px / s->blur_step_px);
    int m = K->height < CAMERA_MAX_BANDS ? K->height : CAMERA_MAX_BANDS;
    return n < 1 ? 1 : n > m ? m : (int)n;
}

int camera_frame_plan(const camera_sensor_t *s, const camera_intrinsics_t *K, const camera_bundle_t *b,
                      double exposure_s, int64_t t_e_us, camera_pose_at_fn at, void *user, camera_band_t *band,
                      int64_t *t_mid_us, camera_plan_stats_t *st)
{
    const int64_t t_mid = t_e_us - camera_stamp_to_end_us(s, K, exposure_s), half_exp = llround(0.5e6 * exposure_s);
    hil_xform_t T_mid;
    *t_mid_us = t_mid;
    if (at(user, t_mid, &T_mid) != 0)
        return -1;
    camera_plan_stats_t sum = {0, 0, 0};
    const int nb = n_bands(s, K, b, T_mid, t_mid, at, user, &sum.readout_px), H = K->height;
    for (int i = 0; i < nb; i++) {
        camera_band_t *d = &band[i];
        d->y0 = (int)((int64_t)i * H / nb);
        d->y1 = (int)((int64_t)(i + 1) * H / nb);
        int64_t t_b = t_mid;
        if (s->rolling)
            t_b += us_of((0.5 * (d->y0 + d->y1 - 1) - 0.5 * (H - 1)) * s->line_time_s);
        d->T_mid = T_mid;
        if (t_b != t_mid && at(user, t_b, &d->T_mid) != 0)
            d->T_mid = T_mid;
        d->T_start = d->T_end = d->T_mid;
        d->n_sub = 1;
        hil_xform_t T0;
        if (s->blur_mode != CAMERA_BLUR_OFF && at(user, t_b - half_exp, &T0) == 0) {
            hil_xform_t T1 = hil_xform_mul(d->T_mid, hil_xform_mul(hil_xform_inverse(T0), d->T_mid));
            int n = s->blur_slices;
            double motion = camera_image_motion_px(K, b, T0, T1);
            sum.motion_px = fmax(sum.motion_px, motion);
            if (s->blur_mode == CAMERA_BLUR_ADAPTIVE) {
                double m = ceil(motion / s->blur_step_px);
                n = m < 1 ? 1 : m > s->blur_slices ? s->blur_slices : (int)m;
            }
            if (n > 1) {
                d->T_start = T0;
                d->T_end = T1;
                d->n_sub = n;
            }
        }
        sum.renders += d->n_sub;
    }
    if (st)
        *st = sum;
    return nb;
}

double camera_ae_next(const camera_sensor_t *s, double exposure_s, double mean_dn)
{
    if (!s->auto_exposure)
        return exposure_s;
    double r = s->ae_target_dn / fmax(mean_dn, 0.5);
    r = r < 0.5 ? 0.5 : r > 2 ? 2 : r;
    double e = fmin(fmax(exposure_s * r, s->exposure_min_s), s->exposure_max_s);
    return fmax(llround(e * 1e6) * 1e-6, s->exposure_min_s);
}

double camera_image_mean(const uint8_t *img, size_t n)
{
    uint64_t sum = 0;
    for (size_t k = 0; k < n; k++)
        sum += img[k];
    return n ? (double)sum / (double)n : 0;
}
