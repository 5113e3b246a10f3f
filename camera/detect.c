/* AprilTag 3.3 detection of tag36h11 (camera.h). One detector per thread,
 * nthreads = 1 (3.3.0 has a data race with more, and on 2 cores they gave
 * nothing: docs/CAMERA.md). */
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <math.h>
#include <stdlib.h>

#include "camera/camera.h"

struct camera_detector {
    apriltag_detector_t *td;
    apriltag_family_t *tf;
    camera_detector_cfg_t cfg;
};

camera_detector_t *camera_detector_create(const camera_detector_cfg_t *cfg)
{
    camera_detector_t *d = calloc(1, sizeof *d);
    d->cfg = *cfg;
    d->tf = tag36h11_create();
    d->td = apriltag_detector_create();
    apriltag_detector_add_family_bits(d->td, d->tf, cfg->max_hamming);
    d->td->quad_decimate = (float)cfg->quad_decimate;
    d->td->quad_sigma = (float)cfg->quad_sigma;
    d->td->refine_edges = cfg->refine_edges != 0;
    d->td->nthreads = 1;
    return d;
}

void camera_detector_destroy(camera_detector_t *d)
{
    if (!d)
        return;
    apriltag_detector_destroy(d->td);
    tag36h11_destroy(d->tf);
    free(d);
}

void camera_detector_set_decimate(camera_detector_t *d, double quad_decimate)
{
    d->td->quad_decimate = (float)quad_decimate;
}

void camera_detector_set_refine_edges(camera_detector_t *d, int refine_edges)
{
    d->td->refine_edges = refine_edges != 0;
}

static void from_apriltag(const apriltag_detection_t *a, camera_detection_t *o)
{
    o->id = a->id;
    o->hamming = a->hamming;
    o->margin = a->decision_margin;
    for (int j = 0; j < 4; j++) {
        o->c[j][0] = a->p[j][0] - CAMERA_APRILTAG_CORNER_OFFSET;
        o->c[j][1] = a->p[j][1] - CAMERA_APRILTAG_CORNER_OFFSET;
        o->u[j][0] = o->c[j][0];
        o->u[j][1] = o->c[j][1];
    }
}

/* AprilTag 3.3's apriltag_quad_thresh() reads out of bounds (a segfault,
 * whatever the width) when the image it thresholds, the input decimated by
 * quad_decimate (image_u8_decimate(): 1 + (n - 1) / (int)f pixels a side,
 * n / 3 * 2 at 1.5; floor(n / f) - 1 is never more), has fewer than 3 rows;
 * at 1.5 an image under 3 columns decimates to width 0 and the library
 * divides by zero (SIGFPE). Measured on 1..12 x 1..100 px images at
 * quad_decimate 1, 1.5, 2, 3: a crash exactly then. So little a picture
 * holds no tag (the smallest tag36h11, its white border included, is
 * 10 x 10 px at one pixel per cell): no detection, and the library is not
 * called when either side decimates below 3. */
static int too_small(const camera_detector_t *d, int width, int height)
{
    double f = d->td->quad_decimate;
    double rows = f > 1 ? floor(height / f) - 1 : height, cols = f > 1 ? floor(width / f) - 1 : width;
    return rows < 3 || cols < 3;
}

int camera_detect_all(camera_detector_t *d, const uint8_t *img, int width, int height, int stride,
                      camera_detection_t **out)
{
    if (too_small(d, width, height)) {
        *out = g_new0(camera_detection_t, 1);
        return 0;
    }
    image_u8_t im = {.width = width, .height = height, .stride = stride, .buf = (uint8_t *)(uintptr_t)img};
    zarray_t *dets = apriltag_detector_detect(d->td, &im);
    int n = zarray_size(dets);
    *out = g_new0(camera_detection_t, n > 0 ? n : 1);
    for (int i = 0; i < n; i++) {
        apriltag_detection_t *a;
        zarray_get(dets, i, &a);
        from_apriltag(a, &(*out)[i]);
    }
    apriltag_detections_destroy(dets);
    return n;
}

int camera_detect(camera_detector_t *d, const uint8_t *img, int width, int height, int stride, camera_detection_t *out,
                  int max, int *dropped)
{
    if (dropped)
        *dropped = 0;
    if (too_small(d, width, height))
        return 0;
    /* AprilTag does not write to the image; its struct is not const. */
    image_u8_t im = {.width = width, .height = height, .stride = stride, .buf = (uint8_t *)(uintptr_t)img};
    zarray_t *dets = apriltag_detector_detect(d->td, &im);
    int n = 0, drop = 0;
    for (int i = 0; i < zarray_size(dets); i++) {
        apriltag_detection_t *a;
        zarray_get(dets, i, &a);
        if (a->hamming > d->cfg.max_hamming || a->decision_margin < d->cfg.min_margin || n >= max) {
            drop++;
            continue;
        }
        from_apriltag(a, &out[n++]);
    }
    apriltag_detections_destroy(dets);
    if (dropped)
        *dropped = drop;
    return n;
}

double camera_border_margin_px(const camera_detection_t *det, int j)
{
    /* tag36h11's black square is 8 cells across; the white border one more
     * cell outside it, whose outer corner lies up to sqrt(2) cells from the
     * black corner whatever the tag's roll in the image. The longer edge at
     * the corner: under perspective the cell there is the larger one. */
    const double *c = det->c[j], *a = det->c[(j + 3) % 4], *b = det->c[(j + 1) % 4];
    double cell = fmax(hypot(c[0] - a[0], c[1] - a[1]), hypot(b[0] - c[0], b[1] - c[1])) / 8;
    /* + 1 px: the bilinear sample at u needs pixels floor(u) and floor(u) + 1 */
    return fmax(M_SQRT2 * cell, camera_refine_profile_px(8 * cell)) + 1;
}

int camera_gate_border(int x0, int y0, int x1, int y1, camera_detection_t *det, int n, int *rejected)
{
    int k = 0;
    for (int i = 0; i < n; i++) {
        int inside = 1;
        for (int j = 0; j < 4 && inside; j++) {
            double m = camera_border_margin_px(&det[i], j), u = det[i].c[j][0], v = det[i].c[j][1];
            /* written so that a NaN corner fails */
            inside = u - m >= x0 && v - m >= y0 && u + m <= x1 - 1 && v + m <= y1 - 1;
        }
        if (!inside) {
            if (rejected)
                (*rejected)++;
            continue;
        }
        if (k != i)
            det[k] = det[i];
        k++;
    }
    return k;
}
