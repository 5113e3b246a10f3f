// OpenCV 4.6 calibration solves behind camera/calib.h: cv::calibrateCamera
// (intrinsics, their standard deviations) and cv::calibrateHandEye (the
// camera on the flange).
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <cfloat>
#include <vector>

// hil_math.h's constructor-named helpers (hil_quat(), hil_xform()) trip
// -Wshadow only when read as C++.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#include "camera/calib.h"
#pragma GCC diagnostic pop

namespace
{

cv::Matx33d to_cv_R(const hil_mat3_t &R)
{
    cv::Matx33d M;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            M(r, c) = R.m[r][c];
    return M;
}

hil_xform_t from_cv(const cv::Mat &R, const cv::Mat &t)
{
    cv::Mat R64, t64;
    R.convertTo(R64, CV_64F);
    t.convertTo(t64, CV_64F);
    hil_xform_t T;
    if (R64.total() == 3) // a rotation vector
        cv::Rodrigues(R64.clone(), R64);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            T.R.m[r][c] = R64.at<double>(r, c);
    T.p = hil_v3(t64.at<double>(0), t64.at<double>(1), t64.at<double>(2));
    return T;
}

} // namespace

extern "C" int camera_calib_intrinsics(const camera_calib_view_t *views, int n, const camera_intrinsics_t *guess,
                                       camera_calib_result_t *out, hil_xform_t *T_CM)
{
    if (n < 3)
        return -1;
    const camera_intrinsics_t K0 = *guess; // guess may be &out->K
    std::vector<std::vector<cv::Point3f>> obj((size_t)n);
    std::vector<std::vector<cv::Point2f>> img((size_t)n);
    int total = 0;
    for (int i = 0; i < n; i++) {
        if (views[i].n < 8)
            return -1;
        for (int k = 0; k < views[i].n; k++) {
            const hil_vec3_t X = views[i].X_M[k];
            obj[(size_t)i].emplace_back((float)X.x, (float)X.y, (float)X.z);
            img[(size_t)i].emplace_back((float)views[i].uv[k][0], (float)views[i].uv[k][1]);
        }
        total += views[i].n;
    }
    cv::Mat Km = (cv::Mat_<double>(3, 3) << K0.fx, 0, K0.cx, 0, K0.fy, K0.cy, 0, 0, 1);
    cv::Mat dist = (cv::Mat_<double>(1, 5) << K0.k1, K0.k2, K0.p1, K0.p2, 0.0);
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat sd_in, sd_ex, per_view;
    double rms;
    try {
        rms = cv::calibrateCamera(obj, img, cv::Size(K0.width, K0.height), Km, dist, rvecs, tvecs, sd_in, sd_ex,
                                  per_view, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
                                  cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, DBL_EPSILON));
    } catch (const cv::Exception &) {
        return -1;
    }
    *out = camera_calib_result_t{};
    out->K = K0;
    out->K.fx = Km.at<double>(0, 0);
    out->K.fy = Km.at<double>(1, 1);
    out->K.cx = Km.at<double>(0, 2);
    out->K.cy = Km.at<double>(1, 2);
    out->K.k1 = dist.at<double>(0);
    out->K.k2 = dist.at<double>(1);
    out->K.p1 = dist.at<double>(2);
    out->K.p2 = dist.at<double>(3);
    const double p[CAMERA_CALIB_NPARAM] = {out->K.fx, out->K.fy, out->K.cx, out->K.cy,
                                           out->K.k1, out->K.k2, out->K.p1, out->K.p2};
    // stdDeviationsIntrinsics: fx, fy, cx, cy, k1, k2, p1, p2, k3, ...
    for (int k = 0; k < CAMERA_CALIB_NPARAM; k++) {
        out->param[k] = p[k];
        out->sigma[k] = sd_in.at<double>(k);
    }
    out->rms_px = rms;
    out->n_views = n;
    out->n_points = total;
    for (int i = 0; T_CM && i < n; i++)
        T_CM[i] = from_cv(rvecs[(size_t)i], tvecs[(size_t)i]);
    return 0;
}

extern "C" int camera_calib_hand_eye(const hil_xform_t *T_bF, const hil_xform_t *T_CM, int n,
                                     camera_hand_eye_method_t method, hil_xform_t *T_FC)
{
    if (n < 3)
        return -1;
    std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
    for (int i = 0; i < n; i++) {
        R_g2b.push_back(cv::Mat(to_cv_R(T_bF[i].R)));
        t_g2b.push_back((cv::Mat_<double>(3, 1) << T_bF[i].p.x, T_bF[i].p.y, T_bF[i].p.z));
        R_t2c.push_back(cv::Mat(to_cv_R(T_CM[i].R)));
        t_t2c.push_back((cv::Mat_<double>(3, 1) << T_CM[i].p.x, T_CM[i].p.y, T_CM[i].p.z));
    }
    cv::Mat R, t;
    try {
        cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R, t, (cv::HandEyeCalibrationMethod)method);
    } catch (const cv::Exception &) {
        return -1;
    }
    if (R.empty() || t.empty() || !cv::checkRange(R) || !cv::checkRange(t))
        return -1;
    *T_FC = from_cv(R, t);
    return 0;
}
