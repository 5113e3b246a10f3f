/* The least covariance of a camera pose (camera/pose_floor.h). */
#include "camera/pose_floor.h"

#include <math.h>
#include <string.h>

#include "common/hil_chol.h"
#include "common/hil_config.h"
#include "common/hil_linalg.h"

hil_xform_t camera_pose_perturb(hil_xform_t T, int k, double h)
{
    hil_xform_t P = T;
    if (k < 3) {
        hil_vec3_t phi = hil_v3(k == 0 ? h : 0, k == 1 ? h : 0, k == 2 ? h : 0);
        P.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(phi)), T.R);
    } else {
        P.p = hil_v3_add(T.p, hil_v3(k == 3 ? h : 0, k == 4 ? h : 0, k == 5 ? h : 0));
    }
    return P;
}

int camera_pose_info_max(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T_CM, double *A)
{
    memset(A, 0, 36 * sizeof *A);
    int used = 0;
    for (int t = 0; t < b->n; t++)
        for (int j = 0; j < 4; j++) {
            hil_vec3_t X = camera_tag_corner_M(&b->tag[t], j);
            double u, v;
            if (camera_project(K, hil_xform_apply(T_CM, X), &u, &v) != 0)
                continue;
            double J[2][6];
            int ok = 1;
            for (int k = 0; k < 6 && ok; k++) {
                const double h = k < 3 ? 1e-6 : 1e-7; /* pose.cpp's steps */
                double up, vp, um, vm;
                ok = camera_project(K, hil_xform_apply(camera_pose_perturb(T_CM, k, h), X), &up, &vp) == 0 &&
                     camera_project(K, hil_xform_apply(camera_pose_perturb(T_CM, k, -h), X), &um, &vm) == 0;
                J[0][k] = (up - um) / (2 * h);
                J[1][k] = (vp - vm) / (2 * h);
            }
            if (!ok)
                continue;
            for (int r = 0; r < 6; r++)
                for (int c = 0; c < 6; c++)
                    A[r * 6 + c] += (J[0][r] * J[0][c] + J[1][r] * J[1][c]) / CAMERA_POSE_VAR_PX_MIN;
            used++;
        }
    return used;
}

double camera_pose_cov_ratio(const camera_intrinsics_t *K, const camera_bundle_t *b, hil_xform_t T_CM,
                             const double *cov)
{
    double L[36];
    for (int i = 0; i < 36; i++) {
        if (!isfinite(cov[i]))
            return NAN;
        L[i] = cov[i];
    }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < r; c++)
            if (!(fabs(cov[r * 6 + c] - cov[c * 6 + r]) <= 1e-9 * sqrt(fabs(cov[r * 6 + r] * cov[c * 6 + c]))))
                return -1.0;
    if (hil_chol_factor(6, L) != 0)
        return -1.0;
    for (int r = 0; r < 6; r++)
        for (int c = r + 1; c < 6; c++)
            L[r * 6 + c] = 0.0;
    double A[36], AL[36], M[36];
    camera_pose_info_max(K, b, T_CM, A);
    /* cov = L L^T: the eigenvalues of cov A are those of the symmetric M = L^T A L */
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            double s = 0.0;
            for (int k = 0; k < 6; k++)
                s += A[r * 6 + k] * L[k * 6 + c];
            AL[r * 6 + c] = s;
        }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            double s = 0.0;
            for (int k = 0; k < 6; k++)
                s += L[k * 6 + r] * AL[k * 6 + c];
            M[r * 6 + c] = s;
        }
    for (int r = 0; r < 6; r++) /* symmetric to rounding: make it exactly so */
        for (int c = 0; c < r; c++)
            M[r * 6 + c] = M[c * 6 + r] = 0.5 * (M[r * 6 + c] + M[c * 6 + r]);
    double s[6];
    if (hil_la_singular_values(6, 6, M, s) != 0)
        return NAN;
    return s[5]; /* M is positive semi-definite: its singular values are its eigenvalues */
}

int camera_pose_floor_load(const char *camera_path, const char *bundle_path, camera_intrinsics_t *K, camera_bundle_t *b,
                           GError **err)
{
    if (camera_intrinsics_read(camera_path, K, err) != 0)
        return -1;
    hil_config_t *c = hil_config_load(bundle_path, err);
    if (!c)
        return -1;
    int rc = camera_bundle_load(c, b, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}
