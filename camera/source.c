/* The frame source layer (camera/source.h): [source], the stamp mapping,
 * and the render source (today's OSMesa chain). */
#include "camera/source.h"

#include <string.h>

static const char *const kind_names[] = {"render", "gige", "v4l2", "files"};

const char *camera_source_kind_name(int kind)
{
    return kind >= 0 && kind < (int)G_N_ELEMENTS(kind_names) ? kind_names[kind] : "?";
}

/* An optional string key: 1 present (into *out), 0 absent, -1 bad. */
static int get_str_opt(hil_config_t *cfg, const char *key, const char **out, GError **err)
{
    GError *e = NULL;
    if (hil_config_get_string(cfg, "source", key, out, &e) == 0)
        return 1;
    if (g_error_matches(e, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING)) {
        g_error_free(e);
        return 0;
    }
    g_propagate_error(err, e);
    return -1;
}

static int copy_str(hil_config_t *cfg, const char *key, const char *v, char *dst, GError **err)
{
    if (strlen(v) >= CAMERA_SOURCE_PATH_MAX)
        return hil_config_error_value(cfg, "source", key, "a path below 1024 characters", err);
    g_strlcpy(dst, v, CAMERA_SOURCE_PATH_MAX);
    return 0;
}

int camera_source_cfg_load(hil_config_t *cfg, camera_source_cfg_t *s, GError **err)
{
    memset(s, 0, sizeof *s);
    s->kind = CAMERA_SOURCE_RENDER;
    s->timeout_s = 1.0;
    if (!hil_config_has_group(cfg, "source"))
        return 0;
    const char *kind = NULL, *device = NULL, *path = NULL;
    int has_kind = get_str_opt(cfg, "kind", &kind, err);
    if (has_kind < 0)
        return -1;
    if (has_kind) {
        s->kind = -1;
        for (int k = 0; k < (int)G_N_ELEMENTS(kind_names); k++)
            if (strcmp(kind, kind_names[k]) == 0)
                s->kind = k;
        if (s->kind < 0)
            return hil_config_error_value(cfg, "source", "kind", "render, gige, v4l2 or files", err);
    }
    /* Only the keys of the kind are read: another kind's key is refused by
     * hil_config_finish() as a key nobody reads. */
    switch (s->kind) {
    case CAMERA_SOURCE_GIGE:
    case CAMERA_SOURCE_V4L2: {
        int has_dev = get_str_opt(cfg, "device", &device, err);
        if (has_dev < 0 || (has_dev && copy_str(cfg, "device", device, s->device, err) != 0))
            return -1;
        if (s->kind == CAMERA_SOURCE_V4L2 && !has_dev)
            g_strlcpy(s->device, "/dev/video0", sizeof s->device);
        if (hil_config_get_double_opt(cfg, "source", "stamp_to_mid", 0.0, &s->stamp_to_mid_s, err))
            return -1;
        if (!(s->stamp_to_mid_s >= -1 && s->stamp_to_mid_s <= 1))
            return hil_config_error_value(cfg, "source", "stamp_to_mid", "-1 to 1 s", err);
        /* OpenCV's V4L2 backend has its own read timeout (10 s): timeout is gige's */
        if (s->kind == CAMERA_SOURCE_GIGE) {
            if (hil_config_get_double_opt(cfg, "source", "timeout", 1.0, &s->timeout_s, err) ||
                hil_config_get_double_opt(cfg, "source", "frame_rate", 0.0, &s->frame_rate, err))
                return -1;
            if (!(s->timeout_s > 0 && s->timeout_s <= 60))
                return hil_config_error_value(cfg, "source", "timeout", "a wait of 0 to 60 s", err);
            if (!(s->frame_rate >= 0 && s->frame_rate <= 1000))
                return hil_config_error_value(cfg, "source", "frame_rate", "0 (the camera's own) to 1000 Hz", err);
        }
        return 0;
    }
    case CAMERA_SOURCE_FILES: {
        int has_path = get_str_opt(cfg, "path", &path, err);
        if (has_path < 0)
            return -1;
        if (!has_path || !*path)
            return hil_config_error_value(
                cfg, "source", "kind", "a files source with [source] path (a frames directory or a video file)", err);
        /* relative to the config file's directory, as a lab writes it next to its frames */
        if (!g_path_is_absolute(path)) {
            g_autofree gchar *dir = g_path_get_dirname(hil_config_path(cfg));
            g_autofree gchar *full = g_build_filename(dir, path, NULL);
            return copy_str(cfg, "path", full, s->path, err);
        }
        return copy_str(cfg, "path", path, s->path, err);
    }
    default: return 0;
    }
}

int64_t camera_stamp_map_apply(camera_stamp_map_t *m, int64_t dev_us, int64_t host_arrival_us, int64_t host_to_bus_us)
{
    int64_t d = host_arrival_us - dev_us;
    if (!m->have || d < m->dev_to_host_us) {
        m->have = 1;
        m->dev_to_host_us = d;
    }
    return dev_us + m->dev_to_host_us + host_to_bus_us;
}

char *camera_frames_name(int64_t frame_seq) { return g_strdup_printf("frame_%06lld.png", (long long)frame_seq); }

/* ---- render: the rig's poses through OSMesa and the sensor's noise ---------- */

typedef struct render_source {
    camera_source_t base;
    camera_sim_t *sim;
    hil_rand_t rng;
} render_source_t;

static int render_next(camera_source_t *src, const camera_source_req_t *req, uint8_t *img, int64_t *t_mid_us,
                       GError **err)
{
    render_source_t *r = (render_source_t *)src;
    if (camera_sim_image_bands(r->sim, req->band, req->n_band, img) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "render failed");
        return -1;
    }
    camera_noise_apply(req->sensor, img, src->width * src->height, &r->rng);
    *t_mid_us = req->t_mid_us;
    return 0;
}

static void render_destroy(camera_source_t *src)
{
    render_source_t *r = (render_source_t *)src;
    camera_sim_destroy(r->sim);
    g_free(r);
}

static const camera_source_ops_t render_ops = {"render", render_next, render_destroy};

camera_sim_t *camera_source_render_chain(camera_source_t *src, hil_rand_t **rng)
{
    if (!src || src->ops != &render_ops)
        return NULL;
    render_source_t *r = (render_source_t *)src;
    *rng = &r->rng;
    return r->sim;
}

camera_source_t *camera_source_open(const camera_source_cfg_t *cfg, const camera_intrinsics_t *K,
                                    const camera_bundle_t *b, const camera_scene_t *scene, uint64_t seed, GError **err)
{
    switch (cfg->kind) {
    case CAMERA_SOURCE_GIGE: return camera_source_gige_open(cfg, K->width, K->height, err);
    case CAMERA_SOURCE_V4L2: return camera_source_v4l2_open(cfg, K->width, K->height, err);
    case CAMERA_SOURCE_FILES: return camera_source_files_open(cfg, K->width, K->height, err);
    default: break;
    }
    camera_sim_t *sim = camera_sim_create(K, b, scene, err);
    if (!sim)
        return NULL;
    render_source_t *r = g_new0(render_source_t, 1);
    r->base = (camera_source_t){&render_ops, K->width, K->height};
    r->sim = sim;
    hil_rand_seed(&r->rng, seed, hil_rand_hash("hil-camera"));
    return &r->base;
}
