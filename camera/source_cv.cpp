// The OpenCV sources (camera/source.h): files (a frames directory read
// with camera_image_read, its frames as images or as one video named by
// its index.csv, or a bare video file, through cv::VideoCapture) and v4l2
// (cv::VideoCapture with cv::CAP_V4L2); and hil-camframes' video writer
// (FFV1 through OpenCV's FFmpeg backend). Frames in another size than the
// [camera]'s are refused with both sizes named.
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <type_traits>
#include <algorithm>
#include <cstddef>
#include <vector>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#include "camera/source.h"
#pragma GCC diagnostic pop

namespace
{

struct frame_file {
    std::string path;
    int64_t utime; // us, the recorded stamp (index.csv), INT64_MIN: none
    int video;     // path is a video (camera_video_name_ok): the row is its next frame
};

struct cv_source {
    camera_source_t *base; // the C face: cv_face below
    int kind;
    std::string what; // for messages: the path or the device
    // files
    std::vector<frame_file> files;
    size_t next = 0;
    int64_t rec_to_bus = 0; // recorded stamp -> bus, set at the first frame
    int have_offset = 0;
    // video files and v4l2
    cv::VideoCapture cap;
    std::string cap_path; // the index's video cap has open ("": a bare video or v4l2)
    long cap_frames = 0;  // read from it
    camera_stamp_map_t map{};
    double stamp_to_mid_s = 0;
};

// The C face of a cv_source: a standard-layout struct with the base first,
// so that the ops get it back from the camera_source_t pointer.
struct cv_face {
    camera_source_t base;
    cv_source *s;
};
static_assert(std::is_standard_layout<cv_face>::value && offsetof(cv_face, base) == 0, "the base first");

int is_image_name(const char *n)
{
    const char *dot = std::strrchr(n, '.');
    if (!dot)
        return 0;
    g_autofree gchar *ext = g_ascii_strdown(dot + 1, -1);
    return !std::strcmp(ext, "png") || !std::strcmp(ext, "jpg") || !std::strcmp(ext, "jpeg") ||
           !std::strcmp(ext, "pgm") || !std::strcmp(ext, "bmp") || !std::strcmp(ext, "tif") ||
           !std::strcmp(ext, "tiff");
}

// index.csv: "frame_seq,utime_us,file" after a header line. 0, or -1 with *err (FILE:LINE).
int read_index(cv_source *s, const char *dir, const char *index, GError **err)
{
    gchar *text = nullptr;
    if (!g_file_get_contents(index, &text, nullptr, nullptr)) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot read", index);
        return -1;
    }
    gchar **lines = g_strsplit(text, "\n", -1);
    g_free(text);
    int rc = 0;
    std::vector<std::string> videos; // in the order of their rows: a video's rows are consecutive
    for (int i = 1; lines[i] && rc == 0; i++) {
        if (!*lines[i])
            continue;
        long long seq = 0, ut = 0;
        char name[512];
        if (std::sscanf(lines[i], "%lld,%lld,%511s", &seq, &ut, name) != 3 || std::strchr(name, '/')) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "%s:%d: expected frame_seq,utime_us,file, got '%s'", index, i + 1,
                        lines[i]);
            rc = -1;
            break;
        }
        g_autofree gchar *p = g_build_filename(dir, name, nullptr);
        int video = camera_video_name_ok(name);
        if (video && (videos.empty() || videos.back() != name)) {
            if (std::find(videos.begin(), videos.end(), name) != videos.end()) {
                g_set_error(err, HIL_CONFIG_ERROR, 0,
                            "%s:%d: video %s named again after %s (a video's frames are consecutive rows)", index,
                            i + 1, name, videos.back().c_str());
                rc = -1;
                break;
            }
            videos.push_back(name);
        }
        s->files.push_back({p, (int64_t)ut, video});
        if (s->files.size() > 1 && s->files[s->files.size() - 2].utime >= ut) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "%s:%d: stamps must increase", index, i + 1);
            rc = -1;
        }
    }
    g_strfreev(lines);
    return rc;
}

int list_dir(cv_source *s, const char *dir, GError **err)
{
    GDir *d = g_dir_open(dir, 0, nullptr);
    if (!d) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: cannot open the directory", dir);
        return -1;
    }
    std::vector<std::string> names;
    const char *n;
    while ((n = g_dir_read_name(d)) != nullptr)
        if (is_image_name(n))
            names.push_back(n);
    g_dir_close(d);
    std::sort(names.begin(), names.end());
    for (const auto &nm : names) {
        g_autofree gchar *p = g_build_filename(dir, nm.c_str(), nullptr);
        s->files.push_back({p, INT64_MIN, 0});
    }
    return 0;
}

int size_error(const cv_source *s, int w, int h, const char *what, GError **err)
{
    g_set_error(err, HIL_CONFIG_ERROR, 0, "%s source %s: %s is %d x %d px, the [camera] size is %d x %d",
                camera_source_kind_name(s->kind), s->what.c_str(), what, w, h, s->base->width, s->base->height);
    return -1;
}

// A captured frame (any depth of colour) as grey into img; 0 or -1.
int grey_into(cv_source *s, const cv::Mat &m, uint8_t *img, GError **err)
{
    if (m.cols != s->base->width || m.rows != s->base->height)
        return size_error(s, m.cols, m.rows, "a frame", err);
    cv::Mat g;
    if (m.channels() == 3)
        cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
    else if (m.channels() == 4)
        cv::cvtColor(m, g, cv::COLOR_BGRA2GRAY);
    else
        g = m;
    if (g.type() != CV_8UC1) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s source %s: frames of OpenCV type %d, not 8-bit",
                    camera_source_kind_name(s->kind), s->what.c_str(), m.type());
        return -1;
    }
    for (int r = 0; r < g.rows; r++)
        std::memcpy(img + (size_t)r * (size_t)g.cols, g.ptr(r), (size_t)g.cols);
    return 0;
}

cv_source *of(camera_source_t *src);

// The next frame of the index's video f.path into img (opened at its first row): 0, or -1 with *err (the
// video cannot be opened, or ends before its rows do).
int video_frame(cv_source *s, const frame_file &f, uint8_t *img, GError **err)
{
    cv::Mat m;
    try {
        if (s->cap_path != f.path) {
            s->cap.release();
            s->cap_frames = 0;
            s->cap_path = f.path;
            if (!s->cap.open(f.path, cv::CAP_FFMPEG)) {
                g_set_error(err, HIL_CONFIG_ERROR, 0, "files source: OpenCV cannot open %s as a video", f.path.c_str());
                return -1;
            }
        }
        if (!s->cap.read(m) || m.empty()) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "files source: %s ends after %ld frames, before its rows in %s do",
                        f.path.c_str(), s->cap_frames, CAMERA_FRAMES_INDEX);
            return -1;
        }
    } catch (const cv::Exception &e) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: %s", f.path.c_str(), e.what());
        return -1;
    }
    s->cap_frames++;
    return grey_into(s, m, img, err);
}

// The image file f.path into img: 0, or -1 with *err.
int image_frame(cv_source *s, const frame_file &f, uint8_t *img, GError **err)
{
    uint8_t *buf = nullptr;
    int w = 0, h = 0;
    if (camera_image_read(f.path.c_str(), &buf, &w, &h) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "files source: cannot read %s", f.path.c_str());
        return -1;
    }
    if (w != s->base->width || h != s->base->height) {
        g_free(buf);
        return size_error(s, w, h, f.path.c_str(), err);
    }
    std::memcpy(img, buf, (size_t)w * (size_t)h);
    g_free(buf);
    return 0;
}

int cv_next(camera_source_t *src, const camera_source_req_t *req, uint8_t *img, int64_t *t_mid_us, GError **err)
{
    cv_source *s = of(src);
    int64_t rec = INT64_MIN; // the frame's recorded stamp, us
    if (!s->files.empty()) {
        if (s->next >= s->files.size()) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: all %zu frames replayed", s->what.c_str(),
                        s->files.size());
            return 1;
        }
        const frame_file &f = s->files[s->next++];
        if ((f.video ? video_frame(s, f, img, err) : image_frame(s, f, img, err)) != 0)
            return -1;
        rec = f.utime;
    } else {
        cv::Mat m;
        try {
            if (!s->cap.read(m) || m.empty()) {
                g_set_error(err, HIL_CONFIG_ERROR, 0, "%s source %s: no more frames", camera_source_kind_name(s->kind),
                            s->what.c_str());
                return 1;
            }
        } catch (const cv::Exception &e) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "%s source %s: %s", camera_source_kind_name(s->kind), s->what.c_str(),
                        e.what());
            return -1;
        }
        if (grey_into(s, m, img, err) != 0)
            return -1;
        double ms = s->cap.get(cv::CAP_PROP_POS_MSEC);
        if (s->kind == CAMERA_SOURCE_V4L2) {
            int64_t host = g_get_real_time();
            int64_t dev = ms > 0 ? (int64_t)(ms * 1e3) : host; // the driver's buffer stamp
            *t_mid_us =
                camera_stamp_map_apply(&s->map, dev, host, req->host_to_bus_us) + (int64_t)(s->stamp_to_mid_s * 1e6);
            return 0;
        }
        rec = ms >= 0 ? (int64_t)std::llround(ms * 1e3) : INT64_MIN; // a video's frame time
    }
    if (rec == INT64_MIN) {
        *t_mid_us = req->t_mid_us; // no recorded time: the schedule's
        return 0;
    }
    // The recorded stamps, shifted so that the first frame lands on its
    // request: the spacing of the recording is kept.
    if (!s->have_offset) {
        s->have_offset = 1;
        s->rec_to_bus = req->t_mid_us - rec;
    }
    *t_mid_us = rec + s->rec_to_bus;
    return 0;
}

void cv_destroy(camera_source_t *src);

const camera_source_ops_t cv_ops = {"opencv", cv_next, cv_destroy};

cv_source *make(int kind, const char *what, int width, int height);

cv_source *of(camera_source_t *src) { return reinterpret_cast<cv_face *>(src)->s; }

void cv_destroy(camera_source_t *src)
{
    cv_face *f = reinterpret_cast<cv_face *>(src);
    delete f->s;
    delete f;
}

cv_source *make(int kind, const char *what, int width, int height)
{
    cv_face *f = new cv_face;
    f->base = camera_source_t{&cv_ops, width, height};
    f->s = new cv_source;
    f->s->base = &f->base;
    f->s->kind = kind;
    f->s->what = what;
    return f->s;
}

} // namespace

extern "C" camera_source_t *camera_source_files_open(const camera_source_cfg_t *cfg, int width, int height,
                                                     GError **err)
{
    cv_source *s = make(CAMERA_SOURCE_FILES, cfg->path, width, height);
    int rc = 0;
    if (g_file_test(cfg->path, G_FILE_TEST_IS_DIR)) {
        g_autofree gchar *index = g_build_filename(cfg->path, CAMERA_FRAMES_INDEX, nullptr);
        rc =
            g_file_test(index, G_FILE_TEST_EXISTS) ? read_index(s, cfg->path, index, err) : list_dir(s, cfg->path, err);
        if (rc == 0 && s->files.empty()) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: no image in the directory", cfg->path);
            rc = -1;
        }
    } else if (!g_file_test(cfg->path, G_FILE_TEST_EXISTS)) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: no such file or directory", cfg->path);
        rc = -1;
    } else {
        try {
            if (!s->cap.open(cfg->path)) {
                g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: OpenCV cannot open it as a video", cfg->path);
                rc = -1;
            }
        } catch (const cv::Exception &e) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "files source %s: %s", cfg->path, e.what());
            rc = -1;
        }
    }
    if (rc != 0) {
        cv_destroy(s->base);
        return nullptr;
    }
    return s->base;
}

extern "C" camera_source_t *camera_source_v4l2_open(const camera_source_cfg_t *cfg, int width, int height, GError **err)
{
    cv_source *s = make(CAMERA_SOURCE_V4L2, cfg->device, width, height);
    s->stamp_to_mid_s = cfg->stamp_to_mid_s;
    int ok = 0;
    try {
        ok = s->cap.open(cfg->device, cv::CAP_V4L2);
        if (ok) {
            s->cap.set(cv::CAP_PROP_FRAME_WIDTH, width);
            s->cap.set(cv::CAP_PROP_FRAME_HEIGHT, height);
            s->cap.set(cv::CAP_PROP_BUFFERSIZE, 1); // the newest frame, not a queue of old ones
        }
    } catch (const cv::Exception &e) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "v4l2 source %s: %s", cfg->device, e.what());
        cv_destroy(s->base);
        return nullptr;
    }
    if (!ok) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "v4l2 source %s: OpenCV's V4L2 backend cannot open it", cfg->device);
        cv_destroy(s->base);
        return nullptr;
    }
    int w = (int)s->cap.get(cv::CAP_PROP_FRAME_WIDTH), h = (int)s->cap.get(cv::CAP_PROP_FRAME_HEIGHT);
    if (w != width || h != height) {
        size_error(s, w, h, "the device's format", err);
        cv_destroy(s->base);
        return nullptr;
    }
    return s->base;
}

// ---- hil-camframes' video writer ---------------------------------------------

struct camera_video_writer {
    cv::VideoWriter w;
    std::string path;
    int width, height;
};

extern "C" int camera_video_name_ok(const char *name)
{
    const char *dot = std::strrchr(name, '.');
    if (!dot)
        return 0;
    g_autofree gchar *ext = g_ascii_strdown(dot + 1, -1);
    return !std::strcmp(ext, "mkv") || !std::strcmp(ext, "avi");
}

extern "C" camera_video_writer_t *camera_video_writer_open(const char *path, int width, int height, double fps,
                                                           GError **err)
{
    if (!camera_video_name_ok(path)) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: a video of FFV1 frames is a .mkv or .avi file", path);
        return nullptr;
    }
    if (!(fps > 0 && fps <= 1000) || width <= 0 || height <= 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: %d x %d px at %g Hz is no video", path, width, height, fps);
        return nullptr;
    }
    auto *v = new camera_video_writer{cv::VideoWriter(), path, width, height};
    try {
        v->w.open(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps, cv::Size(width, height),
                  false);
    } catch (const cv::Exception &e) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: %s", path, e.what());
        delete v;
        return nullptr;
    }
    if (!v->w.isOpened()) {
        g_set_error(err, HIL_CONFIG_ERROR, 0,
                    "%s: OpenCV's FFmpeg backend cannot write FFV1 there (no FFmpeg in this OpenCV, or the "
                    "directory is not writable)",
                    path);
        delete v;
        return nullptr;
    }
    return v;
}

extern "C" int camera_video_writer_add(camera_video_writer_t *v, const uint8_t *img, GError **err)
{
    try {
        const cv::Mat m(v->height, v->width, CV_8UC1, const_cast<uint8_t *>(img));
        v->w.write(m);
    } catch (const cv::Exception &e) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: %s", v->path.c_str(), e.what());
        return -1;
    }
    return 0;
}

extern "C" void camera_video_writer_close(camera_video_writer_t *v)
{
    if (!v)
        return;
    v->w.release();
    delete v;
}
