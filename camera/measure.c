/* One measurement from one image (camera.h: camera_measure). */
#include "camera/camera.h"

/* px: a refined corner farther than this from AprilTag's keeps AprilTag's */
#define REFINE_MAX_SHIFT 1.5

int camera_measure(const camera_measurer_t *m, const uint8_t *img, const hil_xform_t *prior,
                   camera_detection_t *det, int *n_det, int *n_dropped, camera_pose_t *out)
{
    const camera_intrinsics_t *K = m->K;
    int n = camera_detect(m->det, img, K->width, K->height, K->width, det, CAMERA_MAX_DETECTIONS, n_dropped);
    if (m->det_cfg->refine_corners)
        camera_refine_corners(K, img, K->width, det, n, REFINE_MAX_SHIFT);
    camera_undistort_detections(K, det, n);
    *n_det = n;
    return camera_pose_estimate(K, m->bundle, m->pose_cfg, det, n, prior, out);
}
