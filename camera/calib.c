/* Calibration views and corners (camera/calib.h); the solves are calib_cv.cpp's. */
#include "camera/calib.h"

#include <math.h>
#include <string.h>

/* px: a refined corner farther than this from AprilTag's keeps AprilTag's
 * (camera_measure()'s value) */
#define REFINE_MAX_SHIFT 1.5

/* The target (config/camera/calib_target.ini, 0.265 m across its tags) at
 * 0.30-0.55 m from the 1000 px camera spans 38-69 % of the image width, its
 * 32 mm tags 58-107 px; tilts of 10-40 deg make the focal lengths observable apart
 * from the distance (AprilTag finds every tag at up to 40 deg:
 * docs/CAMERA.md); the centre over the whole image but its outer tenth puts
 * corners into every part of the field for the distortion. */
const camera_calib_view_cfg_t camera_calib_view_cfg_default = {
    .d_min = 0.30,
    .d_max = 0.55,
    .tilt_min = 10.0 * M_PI / 180.0,
    .tilt_max = 40.0 * M_PI / 180.0,
    .roll_max = 30.0 * M_PI / 180.0,
    .edge_frac = 0.10,
    .min_tags = 12,
};

/* Tags of target wholly in K's image under T_CM, with the border margin the
 * detection's gate asks for. */
static int tags_in_view(const camera_intrinsics_t *K, const camera_bundle_t *target, hil_xform_t T_CM)
{
    int n = 0;
    for (int t = 0; t < target->n; t++) {
        camera_detection_t probe = {.id = target->tag[t].id};
        int ok = 1;
        for (int j = 0; j < 4 && ok; j++)
            ok = camera_project(K, hil_xform_apply(T_CM, camera_tag_corner_M(&target->tag[t], j)), &probe.c[j][0],
                                &probe.c[j][1]) == 0;
        n += ok && camera_gate_border(0, 0, K->width, K->height, &probe, 1, NULL) == 1;
    }
    return n;
}

int camera_calib_draw_views(const camera_intrinsics_t *K, const camera_bundle_t *target,
                            const camera_calib_view_cfg_t *cfg, hil_rand_t *rng, hil_xform_t *T_CM, int n)
{
    for (int i = 0; i < n; i++) {
        const int cell = i % 9, ci = cell % 3, cj = cell / 3;
        int tries = 0;
        for (;; tries++) {
            if (tries == 1000)
                return -1;
            /* the target centre's pixel in cell (ci, cj) of the inner image */
            double e = cfg->edge_frac, fu = e + (1 - 2 * e) * (ci + hil_rand_uniform(rng)) / 3,
                   fv = e + (1 - 2 * e) * (cj + hil_rand_uniform(rng)) / 3;
            double u = fu * (K->width - 1), v = fv * (K->height - 1);
            hil_vec3_t ray = hil_v3_normalize(hil_v3((u - K->cx) / K->fx, (v - K->cy) / K->fy, 1));
            double d = cfg->d_min + (cfg->d_max - cfg->d_min) * hil_rand_uniform(rng);
            /* face-on is R_CM = I (the tags face -z_M, towards the camera) */
            double az = 2 * M_PI * hil_rand_uniform(rng);
            double tilt = cfg->tilt_min + (cfg->tilt_max - cfg->tilt_min) * hil_rand_uniform(rng);
            double roll = cfg->roll_max * (2 * hil_rand_uniform(rng) - 1);
            hil_quat_t q = hil_quat_mul(hil_quat_from_axis_angle(hil_v3(cos(az), sin(az), 0), tilt),
                                        hil_quat_from_axis_angle(hil_v3(0, 0, 1), roll));
            hil_xform_t T = hil_xform(hil_quat_to_mat3(q), hil_v3_scale(ray, d));
            if (tags_in_view(K, target, T) >= cfg->min_tags) {
                T_CM[i] = T;
                break;
            }
        }
    }
    return 0;
}

int camera_calib_view_from(const camera_intrinsics_t *K, const camera_bundle_t *target, const uint8_t *img,
                           const camera_detection_t *raw, int n_raw, camera_calib_view_t *v)
{
    camera_detection_t det[CAMERA_MAX_DETECTIONS];
    int n = n_raw < CAMERA_MAX_DETECTIONS ? n_raw : CAMERA_MAX_DETECTIONS;
    memcpy(det, raw, (size_t)n * sizeof *det);
    camera_refine_corners(K, img, K->width, det, n, REFINE_MAX_SHIFT);
    n = camera_gate_border(0, 0, K->width, K->height, det, n, NULL);
    v->n = 0;
    int tags = 0;
    for (int i = 0; i < n; i++) {
        int t = camera_bundle_find(target, det[i].id), dup = 0;
        for (int k = 0; k < i; k++)
            dup = dup || det[k].id == det[i].id;
        /* a repeated id is a misreading (or a second target): neither is used */
        for (int k = i + 1; k < n; k++)
            dup = dup || det[k].id == det[i].id;
        if (t < 0 || dup || v->n + 4 > CAMERA_CALIB_MAX_POINTS)
            continue;
        for (int j = 0; j < 4; j++) {
            v->X_M[v->n] = camera_tag_corner_M(&target->tag[t], j);
            v->uv[v->n][0] = det[i].c[j][0];
            v->uv[v->n][1] = det[i].c[j][1];
            v->n++;
        }
        tags++;
    }
    return tags;
}

void camera_calib_hand_eye_spread(const hil_xform_t *T_bF, const hil_xform_t *T_CM, int n, hil_xform_t T_FC,
                                  double *rms_m, double *rms_rad)
{
    *rms_m = *rms_rad = 0;
    if (n < 1)
        return;
    hil_vec3_t pm = hil_v3_zero();
    hil_quat_t q0 = hil_quat_identity(), qm = hil_quat(0, 0, 0, 0);
    for (int i = 0; i < n; i++) {
        hil_xform_t T = hil_xform_mul(hil_xform_mul(T_bF[i], T_FC), T_CM[i]);
        hil_quat_t q = hil_mat3_to_quat(T.R);
        if (i == 0)
            q0 = q;
        double s = q.w * q0.w + q.x * q0.x + q.y * q0.y + q.z * q0.z < 0 ? -1 : 1; /* one hemisphere */
        qm = hil_quat(qm.w + s * q.w, qm.x + s * q.x, qm.y + s * q.y, qm.z + s * q.z);
        pm = hil_v3_add(pm, hil_v3_scale(T.p, 1.0 / n));
    }
    qm = hil_quat_normalize(qm);
    for (int i = 0; i < n; i++) {
        hil_xform_t T = hil_xform_mul(hil_xform_mul(T_bF[i], T_FC), T_CM[i]);
        hil_vec3_t d = hil_v3_sub(T.p, pm);
        double a = hil_quat_angle_between(hil_mat3_to_quat(T.R), qm);
        *rms_m += hil_v3_dot(d, d) / n;
        *rms_rad += a * a / n;
    }
    *rms_m = sqrt(*rms_m);
    *rms_rad = sqrt(*rms_rad);
}
