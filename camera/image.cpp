// Grey image files through OpenCV's imgcodecs (camera.h): PNG and JPEG.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstring>

// hil_math.h's constructor-named helpers (hil_quat(), hil_xform()) trip
// -Wshadow only when read as C++.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#include "camera/camera.h"
#pragma GCC diagnostic pop

extern "C" int camera_image_write(const char *path, const uint8_t *img, int width, int height)
{
    try {
        cv::Mat m(height, width, CV_8UC1, const_cast<uint8_t *>(img));
        return cv::imwrite(path, m) ? 0 : -1;
    } catch (const cv::Exception &) {
        return -1;
    }
}

extern "C" int camera_image_read(const char *path, uint8_t **img, int *width, int *height)
{
    try {
        cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
        if (m.empty() || m.type() != CV_8UC1)
            return -1;
        *width = m.cols;
        *height = m.rows;
        *img = static_cast<uint8_t *>(g_malloc((size_t)m.cols * (size_t)m.rows));
        for (int r = 0; r < m.rows; r++)
            std::memcpy(*img + (size_t)r * (size_t)m.cols, m.ptr(r), (size_t)m.cols);
        return 0;
    } catch (const cv::Exception &) {
        return -1;
    }
}
