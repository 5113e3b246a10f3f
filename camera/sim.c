/* The image chain of camera.h: a back end renders the camera's distorted
 * image directly (CAMERA_SIM_DIRECT), or a pinhole canvas that the
 * distortion map then resamples (CAMERA_SIM_WARP, the cross-check). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"

struct camera_sim {
    camera_intrinsics_t K, P;
    camera_sim_mode_t mode;
    camera_backend_t *be;
    camera_distort_t *dist; /* CAMERA_SIM_WARP only */
    uint8_t *canvas;        /* P-sized: the back end's last render */
    uint8_t *sub;           /* K-sized: one sub-exposure (camera_sim_image_blur) */
    uint16_t *acc;          /* K-sized: their sum */
    uint8_t *full;          /* K-sized: a whole image for a band's rows (WARP) */
    int rx0, ry0, rx1, ry1; /* the region blur and bands render (camera_sim_set_region) */
};

camera_sim_t *camera_sim_create_mode(const camera_intrinsics_t *K, const camera_bundle_t *b,
                                     const camera_scene_t *scene, camera_sim_mode_t mode, GError **err)
{
    camera_sim_t *s = calloc(1, sizeof *s);
    s->K = *K;
    s->mode = mode;
    if (mode == CAMERA_SIM_WARP)
        s->dist = camera_distort_create(K, &s->P);
    else
        s->P = *K;
    s->be = camera_backend_osmesa_create(&s->P, b, scene, err);
    if (!s->be) {
        camera_sim_destroy(s);
        return NULL;
    }
    s->canvas = malloc((size_t)s->P.width * (size_t)s->P.height);
    camera_sim_clear_region(s);
    return s;
}

camera_sim_t *camera_sim_create(const camera_intrinsics_t *K, const camera_bundle_t *b, const camera_scene_t *scene,
                                GError **err)
{
    return camera_sim_create_mode(K, b, scene, CAMERA_SIM_DIRECT, err);
}

void camera_sim_destroy(camera_sim_t *s)
{
    if (!s)
        return;
    camera_backend_destroy(s->be);
    camera_distort_destroy(s->dist);
    free(s->canvas);
    free(s->sub);
    free(s->acc);
    free(s->full);
    free(s);
}

int camera_sim_render(camera_sim_t *s, hil_xform_t T_CM) { return camera_backend_render(s->be, T_CM, s->canvas); }

void camera_sim_distort(camera_sim_t *s, uint8_t *out)
{
    if (s->mode == CAMERA_SIM_WARP)
        camera_distort_apply(s->dist, s->canvas, out);
    else
        memcpy(out, s->canvas, (size_t)s->K.width * (size_t)s->K.height);
}

int camera_sim_image(camera_sim_t *s, hil_xform_t T_CM, uint8_t *out)
{
    if (camera_sim_render(s, T_CM) != 0)
        return -1;
    camera_sim_distort(s, out);
    return 0;
}

hil_xform_t camera_twist_at(hil_xform_t T_start, hil_xform_t T_end, double t)
{
    /* the relative motion as a constant twist: rotation about the axis of
     * R_start^T R_end (in M), position along the straight line */
    hil_vec3_t phi = hil_quat_log(hil_mat3_to_quat(hil_m3_mul(hil_m3_transpose(T_start.R), T_end.R)));
    return (hil_xform_t){hil_m3_mul(T_start.R, hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(phi, t)))),
                         hil_v3_add(hil_v3_scale(T_start.p, 1 - t), hil_v3_scale(T_end.p, t))};
}

/* The box [x0, x1) x [y0, y1) of the K image at T_CM into out: the back
 * end's box (DIRECT), or the whole canvas resampled (WARP) and the box
 * copied. */
static int image_rect(camera_sim_t *s, hil_xform_t T_CM, int x0, int y0, int x1, int y1, uint8_t *out)
{
    const size_t W = (size_t)s->K.width;
    if (s->mode == CAMERA_SIM_DIRECT)
        return camera_backend_render_rect(s->be, T_CM, x0, y0, x1, y1, out);
    if (x0 == 0 && y0 == 0 && x1 == s->K.width && y1 == s->K.height)
        return camera_sim_image(s, T_CM, out);
    if (!s->full)
        s->full = malloc(W * (size_t)s->K.height);
    if (camera_sim_image(s, T_CM, s->full) != 0)
        return -1;
    for (int y = y0; y < y1; y++)
        memcpy(out + (size_t)y * W + (size_t)x0, s->full + (size_t)y * W + (size_t)x0, (size_t)(x1 - x0));
    return 0;
}

/* The box of the blurred image (camera_sim_image_blur) into out. */
static int blur_rect(camera_sim_t *s, hil_xform_t T_start, hil_xform_t T_end, int n_sub, int x0, int y0, int x1, int y1,
                     uint8_t *out)
{
    if (n_sub < 1 || n_sub > 256)
        return -1;
    if (n_sub == 1)
        return image_rect(s, camera_twist_at(T_start, T_end, 0.5), x0, y0, x1, y1, out);
    const size_t W = (size_t)s->K.width, bw = (size_t)(x1 - x0);
    if (!s->sub) {
        s->sub = malloc(W * (size_t)s->K.height);
        s->acc = malloc(W * (size_t)s->K.height * sizeof *s->acc);
    }
    for (int y = y0; y < y1; y++)
        memset(s->acc + (size_t)y * W + (size_t)x0, 0, bw * sizeof *s->acc);
    for (int i = 0; i < n_sub; i++) {
        /* the middle of slice i of the exposure */
        if (image_rect(s, camera_twist_at(T_start, T_end, (i + 0.5) / n_sub), x0, y0, x1, y1, s->sub) != 0)
            return -1;
        for (int y = y0; y < y1; y++)
            for (size_t k = (size_t)y * W + (size_t)x0; k < (size_t)y * W + (size_t)x1; k++)
                s->acc[k] = (uint16_t)(s->acc[k] + s->sub[k]);
    }
    const uint32_t half = (uint32_t)n_sub / 2;
    for (int y = y0; y < y1; y++)
        for (size_t k = (size_t)y * W + (size_t)x0; k < (size_t)y * W + (size_t)x1; k++)
            out[k] = (uint8_t)((s->acc[k] + half) / (uint32_t)n_sub);
    return 0;
}

void camera_sim_set_region(camera_sim_t *s, int x0, int y0, int x1, int y1)
{
    s->rx0 = x0 < 0 ? 0 : x0;
    s->ry0 = y0 < 0 ? 0 : y0;
    s->rx1 = x1 > s->K.width ? s->K.width : x1;
    s->ry1 = y1 > s->K.height ? s->K.height : y1;
}

void camera_sim_clear_region(camera_sim_t *s) { camera_sim_set_region(s, 0, 0, s->K.width, s->K.height); }

/* Rows [y0, y1) of the blurred image within the region; n_sub = 0: one
 * render at T_start. */
static int blur_rows(camera_sim_t *s, hil_xform_t T_start, hil_xform_t T_end, int n_sub, int y0, int y1, uint8_t *out)
{
    if (n_sub < 0 || n_sub > 256 || y0 < 0 || y1 > s->K.height || y0 >= y1)
        return -1;
    int r0 = y0 > s->ry0 ? y0 : s->ry0, r1 = y1 < s->ry1 ? y1 : s->ry1;
    if (r0 >= r1 || s->rx0 >= s->rx1)
        return 0; /* the band is outside the region */
    if (n_sub == 0)
        return image_rect(s, T_start, s->rx0, r0, s->rx1, r1, out);
    return blur_rect(s, T_start, T_end, n_sub, s->rx0, r0, s->rx1, r1, out);
}

int camera_sim_image_blur(camera_sim_t *s, hil_xform_t T_start, hil_xform_t T_end, int n_sub, uint8_t *out)
{
    if (n_sub < 1)
        return -1;
    return blur_rows(s, T_start, T_end, n_sub, 0, s->K.height, out);
}

int camera_sim_image_bands(camera_sim_t *s, const camera_band_t *band, int n_band, uint8_t *out)
{
    for (int b = 0; b < n_band; b++) {
        const camera_band_t *d = &band[b];
        if (d->y0 < 0 || d->y1 > s->K.height || d->y0 >= d->y1)
            return -1;
        int rc = d->n_sub > 1 ? blur_rows(s, d->T_start, d->T_end, d->n_sub, d->y0, d->y1, out)
                              : blur_rows(s, d->T_mid, d->T_mid, 0, d->y0, d->y1, out);
        if (rc != 0)
            return -1;
    }
    return 0;
}

double camera_image_motion_px(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T0, hil_xform_t T1)
{
    double d = 0;
    for (int i = 0; i < b->n; i++)
        for (int j = 0; j < 4; j++) {
            hil_vec3_t X = camera_tag_corner_M(&b->tag[i], j);
            double u0, v0, u1, v1;
            if (camera_project(K, hil_xform_apply(T0, X), &u0, &v0) == 0 &&
                camera_project(K, hil_xform_apply(T1, X), &u1, &v1) == 0)
                d = fmax(d, hypot(u1 - u0, v1 - v0));
        }
    return d;
}
