/* The sensor's effects in hil-camera (camera_app.h): the frame's timing
 * checked against its period, its bands from the rig's ring
 * (camera_frame_plan), and their counters. Kept apart from camera_app.c's
 * thread and bus code. */
#include <math.h>
#include <stdio.h>

#include "camera/camera_app.h"

int camera_app_frame_check(hil_config_t *cfg, const camera_app_t *a, GError **err)
{
    const camera_sensor_t *s = &a->sensor;
    double readout = s->rolling ? (a->K.height - 1) * s->line_time_s : 0;
    double frame = (s->auto_exposure ? s->exposure_max_s : s->exposure_s) + readout;
    if (frame < 1.0 / a->rate_hz)
        return 0;
    g_autofree gchar *want = g_strdup_printf(
        "a frame (its longest exposure %g s + readout %g s) shorter than the frame period 1/rate (%g s)",
        frame - readout, readout, 1.0 / a->rate_hz);
    return hil_config_error_value(cfg, "sensor", s->rolling ? "line_time" : "exposure_max", want, err);
}

/* camera_pose_at_fn on the ring: M in C at t, as take_frame's pose. */
static int ring_pose_at(void *user, int64_t t, hil_xform_t *T_CM)
{
    const camera_app_t *a = user;
    camera_rig_view_t v;
    if (camera_ring_at(&a->ring, t, a->rig_timeout_us, &v) != 0)
        return -1;
    *T_CM = hil_xform_mul(hil_xform_inverse(v.T_LC), v.T_LM);
    return 0;
}

void camera_app_plan(camera_app_t *a, const camera_frame_t *f, camera_band_t *band, int *n_band)
{
    int64_t t_mid;
    camera_plan_stats_t st;
    *n_band =
        camera_frame_plan(&a->sensor, &a->K, &a->bundle, f->exposure_s, f->t_e, ring_pose_at, a, band, &t_mid, &st);
    a->n_renders += st.renders;
    if (st.renders > a->max_renders)
        a->max_renders = st.renders;
    a->max_motion_px = fmax(a->max_motion_px, st.motion_px);
    a->max_readout_px = fmax(a->max_readout_px, st.readout_px);
    if (*n_band > a->max_bands)
        a->max_bands = *n_band;
    if (a->exposure_lo_s == 0 || f->exposure_s < a->exposure_lo_s)
        a->exposure_lo_s = f->exposure_s;
    if (f->exposure_s > a->exposure_hi_s)
        a->exposure_hi_s = f->exposure_s;
}

void camera_app_print_effects(const camera_app_t *a)
{
    printf("camera_exposure renders %lld renders_max %lld bands_max %lld exposure_ms %.3f-%.3f motion_px_max %.3f "
           "readout_px_max %.3f\n",
           (long long)a->n_renders, (long long)a->max_renders, (long long)a->max_bands, a->exposure_lo_s * 1e3,
           a->exposure_hi_s * 1e3, a->max_motion_px, a->max_readout_px);
}
