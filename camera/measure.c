/* One measurement from one image (camera.h: camera_measure). */
#include <math.h>

#include "camera/camera.h"

/* px: a refined corner farther than this from AprilTag's keeps AprilTag's */
#define REFINE_MAX_SHIFT 1.5

/* Bounding box [x0, x1) x [y0, y1) of the bundle (white borders included)
 * under prior, grown; *min_edge: the shortest projected edge of a tag's
 * black square (px).
 * 0: the box; 1: the box is most of the image, search it all; -1: no region
 * (behind the camera, no tag wholly in view, too small). */
static int roi_from_prior(const camera_measurer_t *m, const hil_xform_t *prior, int *x0, int *y0, int *x1, int *y1,
                          double *min_edge)
{
    const camera_intrinsics_t *K = m->K;
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    int in_view = 0;
    *min_edge = 1e9;
    for (int i = 0; i < m->bundle->n; i++) {
        camera_tag_t t = m->bundle->tag[i];
        t.size = m->bundle->tag[i].size * 10.0 / 8.0;
        int inside = 1;
        double c[4][2];
        for (int j = 0; j < 4; j++) {
            double u, v;
            if (camera_project(K, hil_xform_apply(*prior, camera_tag_corner_M(&t, j)), &u, &v) != 0 ||
                camera_project(K, hil_xform_apply(*prior, camera_tag_corner_M(&m->bundle->tag[i], j)), &c[j][0],
                               &c[j][1]) != 0)
                return -1;
            umin = fmin(umin, u);
            umax = fmax(umax, u);
            vmin = fmin(vmin, v);
            vmax = fmax(vmax, v);
            inside = inside && u >= 0 && v >= 0 && u <= K->width - 1 && v <= K->height - 1;
        }
        for (int j = 0; j < 4; j++)
            *min_edge = fmin(*min_edge, hypot(c[(j + 1) % 4][0] - c[j][0], c[(j + 1) % 4][1] - c[j][1]));
        in_view += inside;
    }
    double gu = 0.125 * (umax - umin) + 24, gv = 0.125 * (vmax - vmin) + 24;
    *x0 = (int)fmax(0, floor(umin - gu));
    *y0 = (int)fmax(0, floor(vmin - gv));
    *x1 = (int)fmin(K->width, ceil(umax + gu));
    *y1 = (int)fmin(K->height, ceil(vmax + gv));
    if (*x1 - *x0 < 32 || *y1 - *y0 < 32 || in_view == 0)
        return -1;
    return (double)(*x1 - *x0) * (*y1 - *y0) < 0.9 * K->width * K->height ? 0 : 1;
}

static int bundle_tags(const camera_bundle_t *b, const camera_detection_t *det, int n)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        k += camera_bundle_find(b, det[i].id) >= 0;
    return k;
}

int camera_measure(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior,
                   camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *out)
{
    const camera_intrinsics_t *K = m->K;
    int n = -1, x0, y0, x1, y1, region, dropped = 0;
    double min_edge;
    const double dec_roi = m->det_cfg->roi_decimate > 0 ? m->det_cfg->roi_decimate : m->det_cfg->quad_decimate;
    if (m->roi && prior && (region = roi_from_prior(m, prior, &x0, &y0, &x1, &y1, &min_edge)) >= 0) {
        if (region == 1) {
            x0 = y0 = 0;
            x1 = K->width;
            y1 = K->height;
        }
        /* big enough tags: coarser segmentation (the refinement restores the corners) */
        int coarse = dec_roi != m->det_cfg->quad_decimate && min_edge >= CAMERA_ROI_MIN_DECIMATED_PX * dec_roi;
        if (region == 1 && !coarse)
            x1 = 0; /* the whole image at quad_decimate below, once */
        if (coarse)
            camera_detector_set_decimate(m->det, dec_roi);
        if (x1 > x0)
            n = camera_detect(m->det, img + (size_t)y0 * (size_t)K->width + (size_t)x0, x1 - x0, y1 - y0, K->width,
                              det, CAMERA_MAX_DETECTIONS, &dropped);
        if (coarse)
            camera_detector_set_decimate(m->det, m->det_cfg->quad_decimate);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < 4; j++) {
                det[i].c[j][0] += x0;
                det[i].c[j][1] += y0;
            }
        /* AprilTag saw the region only: a tag cut by its border has the
         * corners of a cut tag, though the image goes on */
        if (n > 0)
            n = camera_gate_border(x0, y0, x1, y1, det, n, &dropped);
        /* only a complete bundle counts: a partial one may be a region that
         * missed (the prior off, the bundle leaving the view) */
        if (bundle_tags(m->bundle, det, n) < m->bundle->n)
            n = -1;
    }
    if (n < 0) {
        dropped = 0;
        n = camera_detect(m->det, img, K->width, K->height, K->width, det, CAMERA_MAX_DETECTIONS, &dropped);
    }
    if (m->det_cfg->refine_corners)
        camera_refine_corners(K, img, K->width, det, n, REFINE_MAX_SHIFT);
    /* after the refinement, on the corners the pose will use */
    n = camera_gate_border(0, 0, K->width, K->height, det, n, &dropped);
    if (n_dropped)
        *n_dropped = dropped;
    camera_undistort_detections(K, det, n);
    *n_det = n;
    return camera_pose_estimate(K, m->bundle, m->pose_cfg, det, n, prior, out);
}
