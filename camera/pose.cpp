// OpenCV 4.6 pose of the tag bundle (camera.h), a C++ shim behind a C
// header: per tag cv::solvePnPGeneric with SOLVEPNP_IPPE_SQUARE (both
// solutions kept), the bundle from all corners by Levenberg-Marquardt
// (cv::solvePnPRefineLM) started from the best per-tag candidate, the
// reprojection RMS in the distorted image and a first-order covariance.
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

// hil_math.h's constructor-named helpers (hil_quat(), hil_xform()) trip
// -Wshadow only when read as C++.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#include "camera/camera.h"
#include "camera/pose_floor.h"
#pragma GCC diagnostic pop

namespace
{

cv::Matx33d camera_matrix(const camera_intrinsics_t *K)
{
    return cv::Matx33d(K->fx, 0, K->cx, 0, K->fy, K->cy, 0, 0, 1);
}

cv::Vec4d dist_coeffs(const camera_intrinsics_t *K) { return cv::Vec4d(K->k1, K->k2, K->p1, K->p2); }

hil_xform_t from_cv(const cv::Vec3d &rvec, const cv::Vec3d &tvec)
{
    cv::Matx33d R;
    cv::Rodrigues(rvec, R);
    hil_xform_t T;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            T.R.m[r][c] = R(r, c);
    T.p = hil_v3(tvec[0], tvec[1], tvec[2]);
    return T;
}

void to_cv(const hil_xform_t &T, cv::Vec3d &rvec, cv::Vec3d &tvec)
{
    cv::Matx33d R;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            R(r, c) = T.R.m[r][c];
    cv::Rodrigues(R, rvec);
    tvec = cv::Vec3d(T.p.x, T.p.y, T.p.z);
}

double rot_angle(const hil_mat3_t &A, const hil_mat3_t &B)
{
    hil_mat3_t D = hil_m3_mul(hil_m3_transpose(A), B);
    double c = 0.5 * (D.m[0][0] + D.m[1][1] + D.m[2][2] - 1.0);
    return std::acos(std::max(-1.0, std::min(1.0, c)));
}

// Reprojection residuals (distorted pixels) of the points X_M under T_CM.
// Returns the RMS; a point behind the camera counts as a 1e3 px residual.
double residuals(const camera_intrinsics_t *K, const hil_xform_t &T, const std::vector<hil_vec3_t> &X,
                 const std::vector<cv::Point2d> &uv, double *res)
{
    double sse = 0;
    for (size_t i = 0; i < X.size(); i++) {
        double u, v;
        double ru = 1e3, rv = 0;
        if (camera_project(K, hil_xform_apply(T, X[i]), &u, &v) == 0) {
            ru = u - uv[i].x;
            rv = v - uv[i].y;
        }
        if (res) {
            res[2 * i] = ru;
            res[2 * i + 1] = rv;
        }
        sse += ru * ru + rv * rv;
    }
    return std::sqrt(sse / (double)std::max<size_t>(1, X.size()));
}

void covariance(const camera_intrinsics_t *K, const hil_xform_t &T, const std::vector<hil_vec3_t> &X,
                const std::vector<cv::Point2d> &uv, double rms, double cov[36])
{
    const int m = (int)X.size() * 2;
    cv::Mat J(m, 6, CV_64F);
    std::vector<double> rp(m), rm(m);
    for (int k = 0; k < 6; k++) {
        const double h = k < 3 ? 1e-6 : 1e-7;
        residuals(K, camera_pose_perturb(T, k, h), X, uv, rp.data());
        residuals(K, camera_pose_perturb(T, k, -h), X, uv, rm.data());
        for (int i = 0; i < m; i++)
            J.at<double>(i, k) = (rp[i] - rm[i]) / (2 * h);
    }
    // Per-coordinate variance from the residuals (dof-corrected), floored
    // so that a noise-free image does not claim a zero covariance (the
    // floor receivers hold a pose's covariance to: camera/pose_floor.h).
    double n_pts = (double)X.size();
    double s2 = m > 6 ? rms * rms * n_pts / (double)(m - 6) : rms * rms;
    s2 = std::max(s2, CAMERA_POSE_VAR_PX_MIN);
    cv::Mat C = (J.t() * J).inv(cv::DECOMP_SVD) * s2;
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++)
            cov[r * 6 + c] = C.at<double>(r, c);
}

} // namespace

extern "C" void camera_undistort_detections(const camera_intrinsics_t *K, camera_detection_t *det, int n_det)
{
    if (n_det <= 0)
        return;
    std::vector<cv::Point2d> src, dst;
    for (int i = 0; i < n_det; i++)
        for (int j = 0; j < 4; j++)
            src.emplace_back(det[i].c[j][0], det[i].c[j][1]);
    cv::Matx33d Km = camera_matrix(K);
    // OpenCV's iteration stops after 5 rounds by default: ask for more.
    cv::undistortPoints(src, dst, Km, dist_coeffs(K), cv::noArray(), Km,
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
    for (int i = 0; i < n_det; i++)
        for (int j = 0; j < 4; j++) {
            det[i].u[j][0] = dst[(size_t)(4 * i + j)].x;
            det[i].u[j][1] = dst[(size_t)(4 * i + j)].y;
        }
}

extern "C" int camera_pose_estimate(const camera_intrinsics_t *K, const camera_bundle_t *b,
                                    const camera_pose_cfg_t *cfg, const camera_detection_t *det, int n_det,
                                    const hil_xform_t *prior, camera_pose_t *out)
{
    *out = camera_pose_t{};
    out->T_CM = hil_xform_identity();
    out->ambiguity = 0;
    std::vector<hil_vec3_t> X;     // bundle corners in M
    std::vector<cv::Point2d> uv;   // distorted measurements
    std::vector<cv::Point3d> obj;  // the same corners, for OpenCV
    std::vector<hil_xform_t> cand; // T_CM candidates
    std::vector<int> cand_tag;
    const cv::Matx33d Km = camera_matrix(K);
    for (int i = 0; i < n_det && out->n_tags < CAMERA_MAX_DETECTIONS; i++) {
        int t = camera_bundle_find(b, det[i].id);
        bool dup = false;
        for (int k = 0; k < out->n_tags; k++)
            dup = dup || out->tag_ids[k] == det[i].id;
        if (t < 0 || dup)
            continue;
        const camera_tag_t *tg = &b->tag[t];
        std::vector<cv::Point3d> obj_t;
        std::vector<cv::Point2d> img_t;
        for (int j = 0; j < 4; j++) {
            hil_vec3_t c = camera_tag_corner_M(tg, j);
            X.push_back(c);
            obj.emplace_back(c.x, c.y, c.z);
            uv.emplace_back(det[i].c[j][0], det[i].c[j][1]);
            obj_t.emplace_back(c.x - tg->x, c.y - tg->y, 0.0);
            img_t.emplace_back(det[i].u[j][0], det[i].u[j][1]);
        }
        out->tag_ids[out->n_tags++] = det[i].id;
        std::vector<cv::Mat> rvecs, tvecs;
        cv::Mat errs;
        int ns = cv::solvePnPGeneric(obj_t, img_t, Km, cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE_SQUARE,
                                     cv::noArray(), cv::noArray(), errs);
        if (ns <= 0)
            continue;
        camera_tag_pose_t *tp = &out->tag_pose[out->n_tag_poses++];
        tp->id = det[i].id;
        for (int s = 0; s < 2; s++) {
            int k = std::min(s, ns - 1);
            tp->T_CT[s] = from_cv(cv::Vec3d(rvecs[(size_t)k]), cv::Vec3d(tvecs[(size_t)k]));
            tp->rms[s] = errs.at<double>(k);
            // T_CM = T_CT T_TM, T_TM a shift by minus the tag centre
            hil_xform_t T_TM = hil_xform(hil_m3_identity(), hil_v3(-tg->x, -tg->y, 0));
            cand.push_back(hil_xform_mul(tp->T_CT[s], T_TM));
            cand_tag.push_back(out->n_tag_poses - 1);
        }
    }
    out->n_corners = (int)X.size();
    if (cand.empty()) {
        out->status = CAMERA_NO_DETECTION;
        return out->status;
    }

    // Best candidate over all corners; the ambiguity is the best distinct
    // (> 1 deg away) candidate's RMS over it.
    std::vector<double> rms(cand.size());
    size_t best = 0;
    for (size_t k = 0; k < cand.size(); k++) {
        rms[k] = residuals(K, cand[k], X, uv, nullptr);
        if (rms[k] < rms[best])
            best = k;
    }
    double second = 1e9;
    for (size_t k = 0; k < cand.size(); k++)
        if (rot_angle(cand[k].R, cand[best].R) > 0.0175)
            second = std::min(second, rms[k]);
    out->ambiguity = std::min(1e3, second / std::max(rms[best], 1e-6));

    int status = CAMERA_OK;
    if (out->n_tags == 1 && out->ambiguity < cfg->min_ambiguity) {
        status = CAMERA_AMBIGUOUS;
        if (prior) {
            // Continuity: take the solution near the recent pose if only one is.
            double a0 = rot_angle(prior->R, cand[0].R), a1 = rot_angle(prior->R, cand[1].R);
            size_t pick = a0 <= a1 ? 0 : 1;
            double near = std::min(a0, a1), far = std::max(a0, a1);
            if (near <= cfg->prior_max_angle && far > 2 * near) {
                best = pick;
                status = CAMERA_OK;
            }
        }
    }

    cv::Vec3d rvec, tvec;
    to_cv(cand[best], rvec, tvec);
    if (X.size() >= 4) {
        cv::Mat r(rvec), t(tvec);
        cv::solvePnPRefineLM(obj, uv, Km, dist_coeffs(K), r, t,
                             cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-12));
        rvec = cv::Vec3d(r);
        tvec = cv::Vec3d(t);
    }
    out->T_CM = from_cv(rvec, tvec);
    out->reproj_rms_px = residuals(K, out->T_CM, X, uv, nullptr);
    covariance(K, out->T_CM, X, uv, out->reproj_rms_px, out->cov);
    if (!(out->reproj_rms_px <= cfg->max_reproj_px) || !(out->T_CM.p.z > 0))
        status = CAMERA_REJECTED;
    out->status = status;
    return status;
}

extern "C" void camera_project_points_cv(const camera_intrinsics_t *K, hil_xform_t T_CM, const hil_vec3_t *X_M, int n,
                                         double *uv)
{
    std::vector<cv::Point3d> obj;
    for (int i = 0; i < n; i++)
        obj.emplace_back(X_M[i].x, X_M[i].y, X_M[i].z);
    cv::Vec3d rvec, tvec;
    to_cv(T_CM, rvec, tvec);
    std::vector<cv::Point2d> img;
    cv::projectPoints(obj, rvec, tvec, camera_matrix(K), dist_coeffs(K), img);
    for (int i = 0; i < n; i++) {
        uv[2 * i] = img[(size_t)i].x;
        uv[2 * i + 1] = img[(size_t)i].y;
    }
}
