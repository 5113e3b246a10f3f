/* The gige source (camera/source.h): a GigE Vision camera through Aravis
 * 0.8 (Debian libaravis-dev). Mono8 at the [camera] size (the camera's
 * region set to it when it differs), free running, at [source] frame_rate
 * when given; each next() takes the newest complete buffer (older ones
 * waiting in the stream go back to it: the pose is of the freshest frame)
 * and maps the camera's timestamp to the bus (camera_stamp_map_apply). */
#include <arv.h>
#include <string.h>

#include "camera/source.h"

#define GIGE_BUFFERS 4

typedef struct gige_source {
    camera_source_t base;
    ArvCamera *cam;
    ArvStream *stream;
    camera_stamp_map_t map;
    double timeout_s, stamp_to_mid_s;
    char *id;
} gige_source_t;

static void gige_destroy(camera_source_t *src)
{
    gige_source_t *g = (gige_source_t *)src;
    if (g->cam && g->stream)
        arv_camera_stop_acquisition(g->cam, NULL);
    if (g->stream)
        g_object_unref(g->stream);
    if (g->cam)
        g_object_unref(g->cam);
    g_free(g->id);
    g_free(g);
}

/* Copy buffer b (Mono8, width x height, its rows possibly padded) into img. */
static int copy_buffer(gige_source_t *g, ArvBuffer *b, uint8_t *img, GError **err)
{
    size_t n = 0;
    const uint8_t *data = arv_buffer_get_image_data(b, &n);
    int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    if (arv_buffer_get_image_pixel_format(b) != ARV_PIXEL_FORMAT_MONO_8 || w != g->base.width || h != g->base.height ||
        !data || n < (size_t)w * (size_t)h) {
        g_set_error(err, HIL_CONFIG_ERROR, 0,
                    "gige camera %s: a frame of %d x %d px, format 0x%08x, %zu bytes (want Mono8 %d x %d, the "
                    "[camera] size)",
                    g->id, w, h, (unsigned)arv_buffer_get_image_pixel_format(b), n, g->base.width, g->base.height);
        return -1;
    }
    memcpy(img, data, (size_t)w * (size_t)h);
    return 0;
}

static int gige_next(camera_source_t *src, const camera_source_req_t *req, uint8_t *img, int64_t *t_mid_us,
                     GError **err)
{
    gige_source_t *g = (gige_source_t *)src;
    ArvBuffer *b = NULL;
    gint64 deadline = g_get_monotonic_time() + (gint64)(g->timeout_s * 1e6);
    while (!b) {
        gint64 left = deadline - g_get_monotonic_time();
        if (left <= 0) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "gige camera %s: no complete frame within %g s", g->id, g->timeout_s);
            return 1;
        }
        b = arv_stream_timeout_pop_buffer(g->stream, (guint64)left);
        if (b && arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS) {
            arv_stream_push_buffer(g->stream, b); /* incomplete (lost packets): not a frame */
            b = NULL;
        }
    }
    /* the newest frame already in: the others go back */
    ArvBuffer *nb;
    while ((nb = arv_stream_try_pop_buffer(g->stream)) != NULL) {
        if (arv_buffer_get_status(nb) == ARV_BUFFER_STATUS_SUCCESS) {
            arv_stream_push_buffer(g->stream, b);
            b = nb;
        } else {
            arv_stream_push_buffer(g->stream, nb);
        }
    }
    int rc = copy_buffer(g, b, img, err);
    if (rc == 0) {
        int64_t host_us = (int64_t)(arv_buffer_get_system_timestamp(b) / 1000);
        int64_t dev_ns = (int64_t)arv_buffer_get_timestamp(b);
        int64_t dev_us = dev_ns > 0 ? dev_ns / 1000 : host_us; /* a camera without timestamps: its arrival */
        *t_mid_us =
            camera_stamp_map_apply(&g->map, dev_us, host_us, req->host_to_bus_us) + (int64_t)(g->stamp_to_mid_s * 1e6);
    }
    arv_stream_push_buffer(g->stream, b);
    return rc;
}

static const camera_source_ops_t gige_ops = {"gige", gige_next, gige_destroy};

static camera_source_t *fail(gige_source_t *g, GError *e, const char *what, GError **err)
{
    g_set_error(err, HIL_CONFIG_ERROR, 0, "gige camera %s: %s: %s", g->id, what, e ? e->message : "failed");
    g_clear_error(&e);
    gige_destroy(&g->base);
    return NULL;
}

camera_source_t *camera_source_gige_open(const camera_source_cfg_t *cfg, int width, int height, GError **err)
{
    gige_source_t *g = g_new0(gige_source_t, 1);
    g->base = (camera_source_t){&gige_ops, width, height};
    g->timeout_s = cfg->timeout_s;
    g->stamp_to_mid_s = cfg->stamp_to_mid_s;
    g->id = g_strdup(cfg->device[0] ? cfg->device : "(first found)");
    GError *e = NULL;
    g->cam = arv_camera_new(cfg->device[0] ? cfg->device : NULL, &e);
    if (!g->cam)
        return fail(g, e, "cannot open", err);
    if (!arv_camera_is_gv_device(g->cam))
        return fail(g, NULL, "not a GigE Vision device", err);
    arv_camera_set_pixel_format(g->cam, ARV_PIXEL_FORMAT_MONO_8, &e);
    if (e)
        return fail(g, e, "Mono8", err);
    gint x, y, w, h;
    arv_camera_get_region(g->cam, &x, &y, &w, &h, &e);
    if (!e && (w != width || h != height))
        arv_camera_set_region(g->cam, 0, 0, width, height, &e);
    if (!e)
        arv_camera_get_region(g->cam, &x, &y, &w, &h, &e);
    if (e)
        return fail(g, e, "region", err);
    if (w != width || h != height) {
        g_autofree gchar *why =
            g_strdup_printf("its region is %d x %d px, the [camera] size %d x %d", w, h, width, height);
        return fail(g, NULL, why, err);
    }
    if (cfg->frame_rate > 0) {
        arv_camera_set_frame_rate(g->cam, cfg->frame_rate, &e);
        if (e)
            return fail(g, e, "frame rate", err);
    }
    g->stream = arv_camera_create_stream(g->cam, NULL, NULL, &e);
    if (!g->stream)
        return fail(g, e, "cannot create the stream", err);
    size_t payload = arv_camera_get_payload(g->cam, &e);
    if (e)
        return fail(g, e, "payload", err);
    for (int i = 0; i < GIGE_BUFFERS; i++)
        arv_stream_push_buffer(g->stream, arv_buffer_new_allocate(payload));
    arv_camera_start_acquisition(g->cam, &e);
    if (e)
        return fail(g, e, "cannot start the acquisition", err);
    return &g->base;
}
