/* The image chain of camera.h: a back end renders the camera's distorted
 * image directly (CAMERA_SIM_DIRECT), or a pinhole canvas that the
 * distortion map then resamples (CAMERA_SIM_WARP, the cross-check). */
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

int camera_sim_image_blur(camera_sim_t *s, hil_xform_t T_start, hil_xform_t T_end, int n_sub, uint8_t *out)
{
    if (n_sub < 1 || n_sub > 256)
        return -1;
    const size_t np = (size_t)s->K.width * (size_t)s->K.height;
    if (!s->sub) {
        s->sub = malloc(np);
        s->acc = malloc(np * sizeof *s->acc);
    }
    memset(s->acc, 0, np * sizeof *s->acc);
    /* the relative motion as a constant twist: rotation about the axis of
     * R_start^T R_end (in M), position along the straight line */
    hil_vec3_t phi = hil_quat_log(hil_mat3_to_quat(hil_m3_mul(hil_m3_transpose(T_start.R), T_end.R)));
    for (int i = 0; i < n_sub; i++) {
        double t = (i + 0.5) / n_sub; /* the middle of slice i of the exposure */
        hil_xform_t T = {hil_m3_mul(T_start.R, hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(phi, t)))),
                         hil_v3_add(hil_v3_scale(T_start.p, 1 - t), hil_v3_scale(T_end.p, t))};
        if (camera_sim_image(s, T, s->sub) != 0)
            return -1;
        for (size_t k = 0; k < np; k++)
            s->acc[k] = (uint16_t)(s->acc[k] + s->sub[k]);
    }
    const uint32_t half = (uint32_t)n_sub / 2;
    for (size_t k = 0; k < np; k++)
        out[k] = (uint8_t)((s->acc[k] + half) / (uint32_t)n_sub);
    return 0;
}
