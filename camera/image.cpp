// Grey image files through OpenCV's imgcodecs (camera.h): PNG and JPEG.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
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

static uint32_t be32(const uint8_t *b)
{
    return (uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | b[3];
}
static unsigned be16(const uint8_t *b) { return (unsigned)b[0] << 8 | b[1]; }

extern "C" int camera_image_header(const uint8_t *b, size_t n, int *width, int *height)
{
    static const uint8_t png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    uint32_t w = 0, h = 0;
    if (n >= 24 && std::memcmp(b, png, 8) == 0 && std::memcmp(b + 12, "IHDR", 4) == 0) {
        w = be32(b + 16); /* PNG: IHDR, the first chunk, at a fixed offset */
        h = be32(b + 20);
    } else if (n >= 4 && b[0] == 0xff && b[1] == 0xd8) {
        /* JPEG: the markers after SOI, each with its length, up to the first SOFn */
        size_t i = 2;
        for (;;) {
            while (i < n && b[i] == 0xff)
                i++;
            if (i >= n)
                return -1;
            unsigned m = b[i++];
            if (m == 0x01 || (m >= 0xd0 && m <= 0xd8))
                continue; /* standalone markers */
            if (m == 0xd9 || m == 0xda || i + 2 > n)
                return -1; /* EOI or scan data before any frame header */
            unsigned len = be16(b + i);
            if (m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc) {
                if (len < 7 || i + 7 > n)
                    return -1;
                h = be16(b + i + 3); /* 0: set by a later DNL marker, refused below */
                w = be16(b + i + 5);
                break;
            }
            if (len < 2)
                return -1;
            i += len;
        }
    } else {
        return -1;
    }
    if (w == 0 || h == 0 || w > INT32_MAX || h > INT32_MAX)
        return -1;
    *width = (int)w;
    *height = (int)h;
    return 0;
}

extern "C" int camera_image_size(const char *path, int *width, int *height)
{
    /* the header is in the first bytes of a PNG; a JPEG's SOFn follows its
     * APPn segments (EXIF, ICC profile: each at most 64 KiB) */
    FILE *f = std::fopen(path, "rb");
    if (!f)
        return -1;
    const size_t cap = 1u << 20;
    uint8_t *b = static_cast<uint8_t *>(g_malloc(cap));
    size_t n = std::fread(b, 1, cap, f);
    std::fclose(f);
    int rc = camera_image_header(b, n, width, height);
    g_free(b);
    return rc;
}

extern "C" int camera_image_read(const char *path, uint8_t **img, int *width, int *height)
{
    /* the size first, from the header: nothing decoded past CAMERA_IMAGE_MAX_PX */
    int hw = 0, hh = 0;
    if (camera_image_size(path, &hw, &hh) != 0 || (double)hw * hh > CAMERA_IMAGE_MAX_PX)
        return -1;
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
        if (m.empty() || m.type() != CV_8UC1 || m.cols != hw || m.rows != hh)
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
