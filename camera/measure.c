/* One measurement from one image (camera.h: camera_measure). */
#include <math.h>

#include "camera/camera.h"

/* px: a refined corner farther than this from AprilTag's keeps AprilTag's */
#define REFINE_MAX_SHIFT 1.5

/* Where the prior puts each tag of the bundle: its black square's corners
 * (distorted px) and whether the border gate would keep it there. */
typedef struct roi_pred {
    camera_detection_t tag[CAMERA_MAX_TAGS];
    int kept[CAMERA_MAX_TAGS];
    int n_kept;
} roi_pred_t;

/* Bounding box [x0, x1) x [y0, y1) of the bundle (white borders included)
 * under prior, grown; *min_edge: the shortest projected edge of a tag's
 * black square (px); *pred: every tag where the prior puts it.
 * 0: the box; 1: the box is most of the image, search it all; -1: no region
 * (behind the camera, no tag wholly in view, too small). */
static int roi_from_prior(const camera_measurer_t *m, const hil_xform_t *prior, int *x0, int *y0, int *x1, int *y1,
                          double *min_edge, roi_pred_t *pred)
{
    const camera_intrinsics_t *K = m->K;
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    int in_view = 0;
    *min_edge = 1e9;
    pred->n_kept = 0;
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
        pred->tag[i] = (camera_detection_t){.id = m->bundle->tag[i].id};
        for (int j = 0; j < 4; j++) {
            pred->tag[i].c[j][0] = c[j][0];
            pred->tag[i].c[j][1] = c[j][1];
        }
        camera_detection_t probe = pred->tag[i];
        pred->kept[i] = camera_gate_border(0, 0, K->width, K->height, &probe, 1, NULL);
        pred->n_kept += pred->kept[i];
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

/* Does what the region found stand for the frame? The whole bundle does,
 * as before the border gate. Fewer tags stand only if the missing ones are
 * those the prior puts where the border gate drops them (cut by the image
 * border: the whole image would not give them either, and searching it
 * costs about 30 ms) and every tag found lies within an edge of where the
 * prior puts it: a prior far off (the bundle left the view, a wrong pose)
 * puts tags where they are not, and its region may hold only some. */
static int region_stands(const camera_bundle_t *b, const roi_pred_t *pred, const camera_detection_t *det, int n)
{
    int found = 0, cut = 0, near = 1;
    for (int i = 0; i < n; i++) {
        int t = camera_bundle_find(b, det[i].id);
        if (t < 0)
            continue;
        found++;
        const camera_detection_t *p = &pred->tag[t];
        for (int j = 0; j < 4; j++) {
            double edge = fmax(hypot(p->c[(j + 1) % 4][0] - p->c[j][0], p->c[(j + 1) % 4][1] - p->c[j][1]),
                               hypot(p->c[(j + 3) % 4][0] - p->c[j][0], p->c[(j + 3) % 4][1] - p->c[j][1]));
            near = near && hypot(det[i].c[j][0] - p->c[j][0], det[i].c[j][1] - p->c[j][1]) <= edge;
        }
    }
    if (found == b->n)
        return 1;
    for (int t = 0; t < b->n; t++)
        cut += !pred->kept[t];
    return near && found > 0 && found >= b->n - cut;
}

int camera_measure_region(const camera_measurer_t *m, const hil_xform_t *prior, int box[4])
{
    double min_edge;
    roi_pred_t pred;
    if (!m->roi || !prior)
        return -1;
    int region = roi_from_prior(m, prior, &box[0], &box[1], &box[2], &box[3], &min_edge, &pred);
    return region == 0 ? 0 : -1;
}

/* camera_measure(); with region_only, CAMERA_MEASURE_NEED_IMAGE instead of
 * any search of the whole image (nothing else changed on the way). */
static int measure(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior, camera_detection_t *det,
                   int *n_det, int *n_dropped, camera_pose_t *out, int region_only)
{
    const camera_intrinsics_t *K = m->K;
    int n = -1, x0, y0, x1, y1, region, dropped = 0;
    double min_edge;
    roi_pred_t pred;
    const double dec_roi = m->det_cfg->roi_decimate > 0 ? m->det_cfg->roi_decimate : m->det_cfg->quad_decimate;
    if (m->roi && prior && (region = roi_from_prior(m, prior, &x0, &y0, &x1, &y1, &min_edge, &pred)) >= 0) {
        if (region == 1) {
            x0 = y0 = 0;
            x1 = K->width;
            y1 = K->height;
            if (region_only)
                return CAMERA_MEASURE_NEED_IMAGE;
        }
        /* big enough tags: coarser segmentation (the refinement restores the corners) */
        int coarse = dec_roi != m->det_cfg->quad_decimate && min_edge >= CAMERA_ROI_MIN_DECIMATED_PX * dec_roi;
        if (region == 1 && !coarse)
            x1 = 0; /* the whole image at quad_decimate below, once */
        if (coarse)
            camera_detector_set_decimate(m->det, dec_roi);
        if (x1 > x0)
            n = camera_detect(m->det, img + (size_t)y0 * (size_t)K->width + (size_t)x0, x1 - x0, y1 - y0, K->width, det,
                              CAMERA_MAX_DETECTIONS, &dropped);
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
        /* a partial bundle may be a region that missed (the prior off,
         * the bundle leaving the view): then the whole image */
        if (!region_stands(m->bundle, &pred, det, n))
            n = -1;
    }
    if (n < 0) {
        if (region_only)
            return CAMERA_MEASURE_NEED_IMAGE;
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

int camera_measure(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior, camera_detection_t *det,
                   int *n_det, int *n_dropped, camera_pose_t *out)
{
    return measure(m, img, prior, det, n_det, n_dropped, out, 0);
}

int camera_measure_in_region(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior,
                             camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *out)
{
    return measure(m, img, prior, det, n_det, n_dropped, out, 1);
}
