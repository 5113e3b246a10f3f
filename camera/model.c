/* Camera model: config loading, bundle geometry, OpenCV's distortion model,
 * projection and the distortion resampling map (camera.h; the sensor noise:
 * noise.c). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"

/* tag36h11: 10 cells across with the white border, 8 to the black edge. */
#define TAG_WHITE_RATIO (10.0 / 8.0)

int camera_intrinsics_check(const camera_intrinsics_t *K, const char **what)
{
    if (K->width < 16 || K->height < 16 || K->width > 8192 || K->height > 8192) {
        *what = "width, height in 16..8192";
        return -1;
    }
    if (!(K->fx > 0 && K->fy > 0)) {
        *what = "fx, fy > 0";
        return -1;
    }
    if (!(K->cx >= 0 && K->cx <= K->width - 1 && K->cy >= 0 && K->cy <= K->height - 1)) {
        *what = "cx, cy inside the image";
        return -1;
    }
    /* Radial factor r d(1 + k1 r^2 + k2 r^4) must grow with r out to the
     * image corners, else the distortion folds the image over. */
    double xs[2] = {-K->cx / K->fx, (K->width - 1 - K->cx) / K->fx};
    double ys[2] = {-K->cy / K->fy, (K->height - 1 - K->cy) / K->fy};
    double rmax = 0;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++)
            rmax = fmax(rmax, hypot(xs[i], ys[j]));
    rmax *= 1.5; /* undistorted radius can exceed the distorted one */
    for (int i = 1; i <= 100; i++) {
        double r = rmax * i / 100, r2 = r * r;
        if (1 + 3 * K->k1 * r2 + 5 * K->k2 * r2 * r2 <= 0.2) {
            *what = "distortion k1, k2 monotonic over the field of view";
            return -1;
        }
    }
    if (fabs(K->p1) > 0.05 || fabs(K->p2) > 0.05 || fabs(K->k1) > 1 || fabs(K->k2) > 1) {
        *what = "|k1|, |k2| <= 1 and |p1|, |p2| <= 0.05";
        return -1;
    }
    return 0;
}

int camera_intrinsics_load(hil_config_t *cfg, camera_intrinsics_t *K, GError **err)
{
    long w, h;
    const char *g = "camera";
    if (hil_config_get_int_in(cfg, g, "width", 16, 8192, &w, err) ||
        hil_config_get_int_in(cfg, g, "height", 16, 8192, &h, err))
        return -1;
    K->width = (int)w;
    K->height = (int)h;
    if (hil_config_get_double_in(cfg, g, "fx", 1, 1e6, &K->fx, err) ||
        hil_config_get_double_in(cfg, g, "fy", 1, 1e6, &K->fy, err) ||
        hil_config_get_double_in(cfg, g, "cx", 0, (double)w - 1, &K->cx, err) ||
        hil_config_get_double_in(cfg, g, "cy", 0, (double)h - 1, &K->cy, err) ||
        hil_config_get_double_in(cfg, g, "k1", -1, 1, &K->k1, err) ||
        hil_config_get_double_in(cfg, g, "k2", -1, 1, &K->k2, err) ||
        hil_config_get_double_in(cfg, g, "p1", -0.05, 0.05, &K->p1, err) ||
        hil_config_get_double_in(cfg, g, "p2", -0.05, 0.05, &K->p2, err))
        return -1;
    const char *what;
    if (camera_intrinsics_check(K, &what) != 0)
        return hil_config_error_value(cfg, g, "k1", what, err);
    return 0;
}

int camera_intrinsics_read(const char *path, camera_intrinsics_t *K, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    /* every group of config/camera/camera.ini (camera_app_config_read() reads them all) */
    static const char *const known[] = {"camera", "sensor", "scene", "detector", "pose", "output", "source", NULL};
    static const char *const owned[] = {"camera", NULL};
    int rc = camera_intrinsics_load(c, K, err) != 0 || hil_config_finish_groups(c, known, owned, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

int camera_pose_cfg_load(hil_config_t *cfg, camera_pose_cfg_t *pose, GError **err)
{
    return hil_config_get_double_in(cfg, "pose", "max_reproj", 0.01, 100, &pose->max_reproj_px, err) ||
                   hil_config_get_double_in(cfg, "pose", "min_ambiguity", 1, 100, &pose->min_ambiguity, err) ||
                   hil_config_get_double_in(cfg, "pose", "prior_max_angle", 0, M_PI, &pose->prior_max_angle, err)
               ? -1
               : 0;
}

/* An optional key read by get (hil_config_get_string or _bool): 1 when
 * present (read into out), 0 when absent, -1 on a bad value. */
static int get_opt(hil_config_t *cfg, const char *group, const char *key, int is_bool, void *out, GError **err)
{
    GError *e = NULL;
    int rc = is_bool ? hil_config_get_bool(cfg, group, key, out, &e)
                     : hil_config_get_string(cfg, group, key, (const char **)out, &e);
    if (rc == 0)
        return 1;
    if (g_error_matches(e, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING)) {
        g_error_free(e);
        return 0;
    }
    g_propagate_error(err, e);
    return -1;
}

/* [sensor] beyond exposure, full well, read noise and noise: the gain, the
 * motion blur, the shutter and the auto-exposure, each optional with the
 * default of config/camera/camera.ini's comments (the camera before them:
 * DN 255 at the full well, one render at mid-exposure, global shutter,
 * fixed exposure). [scene] flux with them. */
static int sensor_effects_load(hil_config_t *cfg, camera_sensor_t *s, GError **err)
{
    long blur;
    const char *mode = NULL, *shutter = NULL;
    int has_mode, has_shutter, has_ae;
    if (hil_config_get_double_opt(cfg, "sensor", "gain", 255.0 / s->full_well_e, &s->gain_dn_e, err) ||
        hil_config_get_double_opt(cfg, "scene", "flux", s->full_well_e / s->exposure_s, &s->flux_e_s, err) ||
        hil_config_get_int_opt(cfg, "sensor", "blur_slices", 1, &blur, err) ||
        (has_mode = get_opt(cfg, "sensor", "blur", 0, &mode, err)) < 0 ||
        hil_config_get_double_opt(cfg, "sensor", "blur_step", 0.5, &s->blur_step_px, err) ||
        (has_shutter = get_opt(cfg, "sensor", "shutter", 0, &shutter, err)) < 0 ||
        hil_config_get_double_opt(cfg, "sensor", "line_time", 0, &s->line_time_s, err) ||
        (has_ae = get_opt(cfg, "sensor", "auto_exposure", 1, &s->auto_exposure, err)) < 0 ||
        hil_config_get_double_opt(cfg, "sensor", "ae_target", 128, &s->ae_target_dn, err) ||
        hil_config_get_double_opt(cfg, "sensor", "exposure_min", s->exposure_s, &s->exposure_min_s, err) ||
        hil_config_get_double_opt(cfg, "sensor", "exposure_max", s->exposure_s, &s->exposure_max_s, err))
        return -1;
    if (!(s->gain_dn_e > 0 && s->gain_dn_e * s->full_well_e >= 1 && s->gain_dn_e <= 255))
        return hil_config_error_value(cfg, "sensor", "gain",
                                      "DN per electron, > 0, at most 255 and at least 1 DN "
                                      "at the full well",
                                      err);
    if (!(s->flux_e_s > 0 && s->flux_e_s <= 1e12))
        return hil_config_error_value(cfg, "scene", "flux", "electrons per second at reflectance 1, in (0, 1e12]", err);
    if (blur < 0 || blur > 64)
        return hil_config_error_value(cfg, "sensor", "blur_slices", "0 to 64 renders per exposure", err);
    s->blur_slices = (int)blur;
    if (!has_mode)
        s->blur_mode = blur > 1 ? CAMERA_BLUR_FIXED : CAMERA_BLUR_OFF;
    else if (!strcmp(mode, "off"))
        s->blur_mode = CAMERA_BLUR_OFF;
    else if (!strcmp(mode, "fixed"))
        s->blur_mode = CAMERA_BLUR_FIXED;
    else if (!strcmp(mode, "adaptive"))
        s->blur_mode = CAMERA_BLUR_ADAPTIVE;
    else
        return hil_config_error_value(cfg, "sensor", "blur", "off, fixed or adaptive", err);
    if (s->blur_mode == CAMERA_BLUR_ADAPTIVE && s->blur_slices < 1)
        return hil_config_error_value(cfg, "sensor", "blur_slices", "1 to 64 (the adaptive blur's most)", err);
    if (!(s->blur_step_px >= 0.01 && s->blur_step_px <= 100))
        return hil_config_error_value(cfg, "sensor", "blur_step", "px, 0.01 to 100", err);
    if (!has_shutter || !strcmp(shutter, "global"))
        s->rolling = 0;
    else if (!strcmp(shutter, "rolling"))
        s->rolling = 1;
    else
        return hil_config_error_value(cfg, "sensor", "shutter", "global or rolling", err);
    if (s->rolling ? !(s->line_time_s >= 1e-7 && s->line_time_s <= 1e-3)
                   : !(s->line_time_s >= 0 && s->line_time_s <= 1e-3))
        return hil_config_error_value(cfg, "sensor", "line_time",
                                      s->rolling ? "s, 1e-7 to 1e-3 with shutter = rolling" : "s, 0 to 1e-3", err);
    if (!has_ae)
        s->auto_exposure = 0;
    if (!(s->ae_target_dn >= 10 && s->ae_target_dn <= 245))
        return hil_config_error_value(cfg, "sensor", "ae_target", "DN, 10 to 245", err);
    if (!(s->exposure_min_s >= 1e-6 && s->exposure_min_s <= s->exposure_s))
        return hil_config_error_value(cfg, "sensor", "exposure_min", "s, 1e-6 to [sensor] exposure", err);
    if (!(s->exposure_max_s >= s->exposure_s && s->exposure_max_s <= 0.1))
        return hil_config_error_value(cfg, "sensor", "exposure_max", "s, [sensor] exposure to 0.1", err);
    return 0;
}

int camera_config_load(hil_config_t *cfg, camera_intrinsics_t *K, camera_sensor_t *sensor, camera_scene_t *scene,
                       camera_detector_cfg_t *det, camera_pose_cfg_t *pose, GError **err)
{
    long v;
    if (camera_intrinsics_load(cfg, K, err) ||
        hil_config_get_double_in(cfg, "sensor", "exposure", 1e-6, 0.1, &sensor->exposure_s, err) ||
        hil_config_get_double_in(cfg, "sensor", "full_well", 100, 1e7, &sensor->full_well_e, err) ||
        hil_config_get_double_in(cfg, "sensor", "read_noise", 0, 1e4, &sensor->read_noise_e, err) ||
        hil_config_get_bool(cfg, "sensor", "noise", &sensor->noise, err) || sensor_effects_load(cfg, sensor, err) ||
        hil_config_get_double_in(cfg, "scene", "white", 0, 1, &scene->white, err) ||
        hil_config_get_double_in(cfg, "scene", "black", 0, 1, &scene->black, err) ||
        hil_config_get_double_in(cfg, "scene", "background", 0, 1, &scene->background, err) ||
        hil_config_get_double_in(cfg, "detector", "quad_decimate", 1, 8, &det->quad_decimate, err) ||
        hil_config_get_double_in(cfg, "detector", "quad_sigma", 0, 5, &det->quad_sigma, err) ||
        hil_config_get_bool(cfg, "detector", "refine_edges", &det->refine_edges, err) ||
        hil_config_get_int_in(cfg, "detector", "max_hamming", 0, 2, &v, err) ||
        hil_config_get_double_in(cfg, "detector", "min_margin", 0, 1000, &det->min_margin, err) ||
        hil_config_get_bool(cfg, "detector", "refine_corners", &det->refine_corners, err) ||
        hil_config_get_bool(cfg, "detector", "roi", &det->roi, err) ||
        hil_config_get_double_in(cfg, "detector", "roi_decimate", 1, 8, &det->roi_decimate, err) ||
        camera_pose_cfg_load(cfg, pose, err))
        return -1;
    det->max_hamming = (int)v;
    if (scene->white <= scene->black + 0.1)
        return hil_config_error_value(cfg, "scene", "white", "white > black + 0.1", err);
    return 0;
}

int camera_bundle_find(const camera_bundle_t *b, int id)
{
    for (int i = 0; i < b->n; i++)
        if (b->tag[i].id == id)
            return i;
    return -1;
}

int camera_bundle_load(hil_config_t *cfg, camera_bundle_t *b, GError **err)
{
    memset(b, 0, sizeof *b);
    if (hil_config_get_double_in(cfg, "bundle", "plate_w", 0.01, 10, &b->plate_w, err) ||
        hil_config_get_double_in(cfg, "bundle", "plate_h", 0.01, 10, &b->plate_h, err))
        return -1;
    for (int i = 0; i < CAMERA_MAX_TAGS; i++) {
        char g[16];
        snprintf(g, sizeof g, "tag%d", i);
        if (!hil_config_has_group(cfg, g))
            continue;
        camera_tag_t *t = &b->tag[b->n];
        long id;
        double c[2];
        if (hil_config_get_int_in(cfg, g, "id", 0, 586, &id, err) ||
            hil_config_get_double_in(cfg, g, "size", 0.002, 5, &t->size, err) ||
            hil_config_get_doubles(cfg, g, "center", c, 2, err))
            return -1;
        t->id = (int)id;
        t->x = c[0];
        t->y = c[1];
        if (camera_bundle_find(b, t->id) >= 0)
            return hil_config_error_value(cfg, g, "id", "an id no other tag of the bundle has", err);
        double hw = 0.5 * t->size * TAG_WHITE_RATIO;
        if (fabs(t->x) + hw > 0.5 * b->plate_w + 1e-12 || fabs(t->y) + hw > 0.5 * b->plate_h + 1e-12)
            return hil_config_error_value(cfg, g, "center", "a tag (with its white border) on the plate", err);
        for (int j = 0; j < b->n; j++) {
            const camera_tag_t *o = &b->tag[j];
            double ow = 0.5 * o->size * TAG_WHITE_RATIO;
            if (fabs(t->x - o->x) < hw + ow && fabs(t->y - o->y) < hw + ow)
                return hil_config_error_value(cfg, g, "center",
                                              "a tag that does not overlap another (white borders included)", err);
        }
        b->n++;
    }
    if (b->n == 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING,
                    "%s:1: [tag0]: expected at least one tag group [tag0] .. [tag%d], got none", hil_config_path(cfg),
                    CAMERA_MAX_TAGS - 1);
        return -1;
    }
    return 0;
}

hil_vec3_t camera_tag_corner_M(const camera_tag_t *t, int j)
{
    static const double sx[4] = {-1, 1, 1, -1}, sy[4] = {1, 1, -1, -1};
    return hil_v3(t->x + 0.5 * t->size * sx[j], t->y + 0.5 * t->size * sy[j], 0.0);
}

void camera_distort_normalized(const camera_intrinsics_t *K, double x, double y, double *xd, double *yd)
{
    double r2 = x * x + y * y;
    double rad = 1 + K->k1 * r2 + K->k2 * r2 * r2;
    *xd = x * rad + 2 * K->p1 * x * y + K->p2 * (r2 + 2 * x * x);
    *yd = y * rad + K->p1 * (r2 + 2 * y * y) + 2 * K->p2 * x * y;
}

void camera_undistort_normalized(const camera_intrinsics_t *K, double xd, double yd, double *x, double *y,
                                 double *resid)
{
    /* Newton on the 2-D map (the fixed point of OpenCV's loop converges
     * slowly near the image corners). */
    double u = xd, v = yd;
    for (int it = 0; it < 20; it++) {
        double fx, fy;
        camera_distort_normalized(K, u, v, &fx, &fy);
        double ex = fx - xd, ey = fy - yd;
        if (fabs(ex) + fabs(ey) < 1e-15)
            break;
        double r2 = u * u + v * v, rad = 1 + K->k1 * r2 + K->k2 * r2 * r2;
        double drad = 2 * K->k1 + 4 * K->k2 * r2; /* d rad / d(r2) */
        double a = rad + u * drad * 2 * u + 2 * K->p1 * v + K->p2 * 6 * u;
        double bq = u * drad * 2 * v + 2 * K->p1 * u + K->p2 * 2 * v;
        double c = v * drad * 2 * u + K->p1 * 2 * u + 2 * K->p2 * v;
        double d = rad + v * drad * 2 * v + K->p1 * 6 * v + 2 * K->p2 * u;
        double det = a * d - bq * c;
        u -= (d * ex - bq * ey) / det;
        v -= (-c * ex + a * ey) / det;
    }
    *x = u;
    *y = v;
    if (resid) {
        double fx, fy;
        camera_distort_normalized(K, u, v, &fx, &fy);
        *resid = hypot(fx - xd, fy - yd);
    }
}

int camera_project(const camera_intrinsics_t *K, hil_vec3_t X, double *u, double *v)
{
    if (!(X.z > 1e-9))
        return -1;
    double xd, yd;
    camera_distort_normalized(K, X.x / X.z, X.y / X.z, &xd, &yd);
    *u = K->fx * xd + K->cx;
    *v = K->fy * yd + K->cy;
    return 0;
}

/* ---- distortion map ---------------------------------------------------------- */

struct camera_distort {
    int w, h, pw, ph;
    int32_t *idx; /* per output pixel: top-left of its 2x2 source pixels, or -1 outside */
    uint16_t *wt; /* per output pixel: 4 bilinear weights summing to 65535 */
};

camera_distort_t *camera_distort_create(const camera_intrinsics_t *K, camera_intrinsics_t *P)
{
    /* The undistorted field of view: extremes over the image border. */
    double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
    for (int i = 0; i <= 2 * (K->width + K->height); i++) {
        double u, v;
        if (i <= K->width) {
            u = i - 0.5;
            v = -0.5;
        } else if (i <= 2 * K->width) {
            u = i - K->width - 0.5;
            v = K->height - 0.5;
        } else if (i <= 2 * K->width + K->height) {
            u = -0.5;
            v = i - 2 * K->width - 0.5;
        } else {
            u = K->width - 0.5;
            v = i - 2 * K->width - K->height - 0.5;
        }
        double x, y;
        camera_undistort_normalized(K, (u - K->cx) / K->fx, (v - K->cy) / K->fy, &x, &y, NULL);
        xmin = fmin(xmin, x);
        xmax = fmax(xmax, x);
        ymin = fmin(ymin, y);
        ymax = fmax(ymax, y);
    }
    *P = *K;
    P->k1 = P->k2 = P->p1 = P->p2 = 0;
    int mx0 = (int)ceil(fmax(0.0, -(K->fx * xmin + K->cx))) + 2;
    int mx1 = (int)ceil(fmax(0.0, K->fx * xmax + K->cx - (K->width - 1))) + 2;
    int my0 = (int)ceil(fmax(0.0, -(K->fy * ymin + K->cy))) + 2;
    int my1 = (int)ceil(fmax(0.0, K->fy * ymax + K->cy - (K->height - 1))) + 2;
    P->width = K->width + mx0 + mx1;
    P->height = K->height + my0 + my1;
    P->cx = K->cx + mx0;
    P->cy = K->cy + my0;

    camera_distort_t *d = calloc(1, sizeof *d);
    d->w = K->width;
    d->h = K->height;
    d->pw = P->width;
    d->ph = P->height;
    size_t n = (size_t)d->w * (size_t)d->h;
    d->idx = malloc(n * sizeof *d->idx);
    d->wt = malloc(n * 4 * sizeof *d->wt);
    for (int v = 0; v < d->h; v++)
        for (int u = 0; u < d->w; u++) {
            double x, y;
            camera_undistort_normalized(K, (u - K->cx) / K->fx, (v - K->cy) / K->fy, &x, &y, NULL);
            double su = P->fx * x + P->cx, sv = P->fy * y + P->cy;
            int iu = (int)floor(su), iv = (int)floor(sv);
            size_t k = (size_t)v * (size_t)d->w + (size_t)u;
            if (iu < 0 || iv < 0 || iu + 1 >= d->pw || iv + 1 >= d->ph) {
                d->idx[k] = -1;
                continue;
            }
            double fu = su - iu, fv = sv - iv;
            int w00 = (int)lround((1 - fu) * (1 - fv) * 65535.0), w01 = (int)lround(fu * (1 - fv) * 65535.0);
            int w10 = (int)lround((1 - fu) * fv * 65535.0);
            int w11 = 65535 - w00 - w01 - w10;
            if (w11 < 0) {
                w00 += w11;
                w11 = 0;
            }
            d->idx[k] = iv * d->pw + iu;
            d->wt[4 * k + 0] = (uint16_t)w00;
            d->wt[4 * k + 1] = (uint16_t)w01;
            d->wt[4 * k + 2] = (uint16_t)w10;
            d->wt[4 * k + 3] = (uint16_t)w11;
        }
    return d;
}

void camera_distort_destroy(camera_distort_t *d)
{
    if (!d)
        return;
    free(d->idx);
    free(d->wt);
    free(d);
}

void camera_distort_apply(const camera_distort_t *d, const uint8_t *src, uint8_t *out)
{
    size_t n = (size_t)d->w * (size_t)d->h;
    for (size_t k = 0; k < n; k++) {
        int32_t i = d->idx[k];
        if (i < 0) {
            out[k] = 0;
            continue;
        }
        const uint16_t *w = &d->wt[4 * k];
        uint32_t s = (uint32_t)w[0] * src[i] + (uint32_t)w[1] * src[i + 1] + (uint32_t)w[2] * src[i + d->pw] +
                     (uint32_t)w[3] * src[i + d->pw + 1];
        out[k] = (uint8_t)((s + 32767) / 65535);
    }
}
