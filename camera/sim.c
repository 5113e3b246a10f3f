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
