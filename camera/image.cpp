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
    // The file's bytes through imdecode: imread warns on stderr about a
    // missing file, and the caller's one-line error should be the only one.
    gchar *bytes = nullptr;
    gsize len = 0;
    if (!g_file_get_contents(path, &bytes, &len, nullptr) || len == 0) {
        g_free(bytes);
        return -1;
    }
    try {
        cv::Mat buf(1, (int)len, CV_8UC1, bytes);
        cv::Mat m = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
        g_free(bytes);
        bytes = nullptr;
        if (m.empty() || m.type() != CV_8UC1)
            return -1;
        *width = m.cols;
        *height = m.rows;
        *img = static_cast<uint8_t *>(g_malloc((size_t)m.cols * (size_t)m.rows));
        for (int r = 0; r < m.rows; r++)
            std::memcpy(*img + (size_t)r * (size_t)m.cols, m.ptr(r), (size_t)m.cols);
        return 0;
    } catch (const cv::Exception &) {
        g_free(bytes);
        return -1;
    }
}
