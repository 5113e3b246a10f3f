/* Camera model: config loading, bundle geometry, OpenCV's distortion model,
 * projection, the distortion resampling map and sensor noise (camera.h). */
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

/* ---- sensor noise -------------------------------------------------------------- */

/* Standard normal quantiles at the centres of 4096 equal-probability bins
 * (Acklam's rational approximation of the inverse normal CDF, relative
 * error 1e-9), for drawing four deviates per 64-bit random number: the
 * noise of a 1.2 Mpx frame costs a few ms instead of tens with Box-Muller.
 * Binning the tails at 1/4096 caps |z| at 3.5, far beyond what 8-bit
 * quantisation of a few-DN noise resolves. */
#define NOISE_BINS 4096
static double inv_norm(double p)
{
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                               1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                               6.680131188771972e+01, -1.328068155288572e+01};
    static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                               -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                               3.754408661907416e+00};
    double q, r;
    if (p < 0.02425) {
        q = sqrt(-2 * log(p));
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
               ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    }
    if (p > 1 - 0.02425)
        return -inv_norm(1 - p);
    q = p - 0.5;
    r = q * q;
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
           (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

static inline uint8_t noisy(uint8_t v, const float *mu, const float *sig, const float *z, unsigned bits)
{
    int q = (int)(mu[v] + sig[v] * z[bits & (NOISE_BINS - 1)] + 256.5f) - 256;
    return (uint8_t)(q < 0 ? 0 : q > 255 ? 255 : q);
}

double camera_sensor_scale(const camera_sensor_t *s) { return s->gain_dn_e * s->flux_e_s * s->exposure_s / 255.0; }

/* The sensor's tables: mu[v], the mean signal in DN at rendered level v
 * (electrons clipped at the full well); sig[v], the noise in DN there (a
 * saturated pixel has only its read noise); lut[v], the noise-free DN.
 * Returns 1 when the noise-free image is the rendered one (mu[v] = v). */
static int sensor_tables(const camera_sensor_t *s, float mu[256], float sig[256], uint8_t lut[256])
{
    const double scale = camera_sensor_scale(s), e_per_dn = 1.0 / s->gain_dn_e;
    int identity = 1;
    for (int v = 0; v < 256; v++) {
        double e = v * scale * e_per_dn, shot = e;
        if (e > s->full_well_e * (1 + 1e-9))
            e = s->full_well_e, shot = 0;
        mu[v] = (float)(e / e_per_dn);
        sig[v] = (float)(sqrt(shot + s->read_noise_e * s->read_noise_e) / e_per_dn);
        identity = identity && mu[v] == (float)v;
        lut[v] = (uint8_t)fminf(floorf(mu[v] + 0.5f), 255.0f);
    }
    return identity;
}

/* z[k]: the quantile of bin k, computed once (the same for every frame). */
static float noise_z[NOISE_BINS];
static gpointer noise_z_init(gpointer unused)
{
    (void)unused;
    for (int k = 0; k < NOISE_BINS; k++)
        noise_z[k] = (float)inv_norm((k + 0.5) / NOISE_BINS);
    return NULL;
}
static const float *noise_quantiles(void)
{
    static GOnce once = G_ONCE_INIT;
    g_once(&once, noise_z_init, NULL);
    return noise_z;
}

void camera_noise_apply(const camera_sensor_t *s, uint8_t *img, int n, hil_rand_t *rng)
{
    camera_noise_apply_region(s, img, n, 1, 0, 0, n, 1, rng);
}

/* Skipping numbers of the generator: xoshiro256's state update is linear
 * over GF(2), s' = M s, so d numbers on are M^d s. jump[k] holds the
 * columns of M^(2^k) (column i: the state after 2^k updates of the state
 * with bit i alone), made once by squaring; a skip of d numbers applies
 * those of d's set bits (a few us for a whole image's 300 000 numbers,
 * about 0.5 ms when drawn). */
#define JUMP_LEVELS 32
#define JUMP_MIN 4096 /* numbers: fewer are drawn */
typedef struct gf2_matrix {
    uint64_t col[256][4];
} gf2_matrix_t;
static gf2_matrix_t *jump_levels;

static void gf2_apply(const gf2_matrix_t *m, const uint64_t v[4], uint64_t out[4])
{
    uint64_t o[4] = {0, 0, 0, 0};
    for (int w = 0; w < 4; w++)
        for (uint64_t bits = v[w]; bits; bits &= bits - 1) {
            const uint64_t *c = m->col[64 * w + __builtin_ctzll(bits)];
            o[0] ^= c[0], o[1] ^= c[1], o[2] ^= c[2], o[3] ^= c[3];
        }
    memcpy(out, o, sizeof o);
}

static gpointer jump_init(gpointer unused)
{
    (void)unused;
    gf2_matrix_t *j = g_new(gf2_matrix_t, JUMP_LEVELS);
    for (int i = 0; i < 256; i++) {
        hil_rand_t r = {{0, 0, 0, 0}, 0, 0};
        r.s[i / 64] = 1ull << (i % 64);
        (void)hil_rand_u64(&r);
        memcpy(j[0].col[i], r.s, sizeof r.s);
    }
    for (int k = 1; k < JUMP_LEVELS; k++)
        for (int i = 0; i < 256; i++)
            gf2_apply(&j[k - 1], j[k - 1].col[i], j[k].col[i]);
    jump_levels = j;
    return NULL;
}

/* rng d numbers on, as d calls of hil_rand_u64() leave it. */
static void rand_skip(hil_rand_t *rng, uint64_t d)
{
    if (d < JUMP_MIN || d >> JUMP_LEVELS) {
        for (; d > 0; d--)
            (void)hil_rand_u64(rng);
        return;
    }
    static GOnce once = G_ONCE_INIT;
    g_once(&once, jump_init, NULL);
    for (int k = 0; d; k++, d >>= 1)
        if (d & 1)
            gf2_apply(&jump_levels[k], rng->s, rng->s);
}

/* Pixels [k0, k1) of the image noised with the numbers of their frame:
 * pixel k takes 16 bits of number k / 4 (as camera_noise_apply() on the
 * whole image). *next: the index of the number rng gives next (those
 * before the span's first are skipped), *r the last one drawn. */
static void noise_span(uint8_t *img, size_t k0, size_t k1, const float *mu, const float *sig, const float *z,
                       hil_rand_t *rng, size_t *next, uint64_t *r)
{
    size_t k = k0;
    while (k < k1) {
        if (k / 4 + 1 != *next) { /* not the number drawn last: the spans come in pixel order */
            rand_skip(rng, k / 4 - *next);
            *r = hil_rand_u64(rng);
            *next = k / 4 + 1;
        }
        if (k % 4 || k + 4 > k1) {
            img[k] = noisy(img[k], mu, sig, z, (unsigned)(*r >> (16 * (k % 4))));
            k++;
            continue;
        }
        for (int j = 0; j < 4; j++)
            img[k + j] = noisy(img[k + j], mu, sig, z, (unsigned)(*r >> (16 * j)));
        for (k += 4; k + 4 <= k1; k += 4) {
            *r = hil_rand_u64(rng);
            ++*next;
            for (int j = 0; j < 4; j++)
                img[k + j] = noisy(img[k + j], mu, sig, z, (unsigned)(*r >> (16 * j)));
        }
    }
}

void camera_noise_apply_region(const camera_sensor_t *s, uint8_t *img, int width, int height, int x0, int y0, int x1,
                               int y1, hil_rand_t *rng)
{
    float mu[256], sig[256];
    uint8_t lut[256];
    const int identity = sensor_tables(s, mu, sig, lut);
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > width ? width : x1;
    y1 = y1 > height ? height : y1;
    if (!s->noise) {
        if (!identity)
            for (int y = y0; y < y1; y++)
                for (int x = x0; x < x1; x++)
                    img[(size_t)y * (size_t)width + (size_t)x] = lut[img[(size_t)y * (size_t)width + (size_t)x]];
        return;
    }
    const float *z = noise_quantiles();
    /* Rounding to nearest as floor(dn + 0.5) on dn + 256 > 0 (|noise| <
     * 3.5 sigma, far below 256 DN): a truncating conversion, where lrintf()
     * is a libm call per pixel that cost more than the rest of the loop.
     * The frame's numbers are drawn in pixel order whatever the region, so
     * that a pixel's noise and the generator's state after the frame do
     * not depend on it. */
    const size_t n = (size_t)width * (size_t)height, n_draws = (n + 3) / 4;
    size_t next = 0;
    uint64_t r = 0;
    if (x1 > x0)
        for (int y = y0; y < y1; y++) {
            size_t row = (size_t)y * (size_t)width;
            noise_span(img, row + (size_t)x0, row + (size_t)x1, mu, sig, z, rng, &next, &r);
        }
    rand_skip(rng, n_draws - next);
}
