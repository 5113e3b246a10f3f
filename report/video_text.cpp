/* OpenCV's part of hil-report --video (report/video.h): the text (Hershey
 * fonts, built into OpenCV: no font file to find) and the camera's inset
 * (cv::resize) drawn on the RGBA frame the outside views were rendered
 * into. */
#include "report/video.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

static cv::Mat mat_of(report_frame_t *f) { return cv::Mat(f->h, f->w, CV_8UC4, f->rgba); }

extern "C" void report_frame_text(report_frame_t *f, int x, int y, double px_height, const uint8_t rgb[3], int boxed,
                                  const char *s)
{
    cv::Mat m = mat_of(f);
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    /* the simplex font's capitals are 22 units tall at scale 1 */
    double scale = px_height / 22.0;
    int thick = px_height >= 14 ? 2 : 1, base = 0;
    if (boxed) {
        cv::Size sz = cv::getTextSize(s, font, scale, thick, &base);
        int pad = (int)(0.3 * px_height) + 1;
        cv::Rect box(x - pad, y - sz.height - pad, sz.width + 2 * pad, sz.height + base + 2 * pad);
        box &= cv::Rect(0, 0, f->w, f->h);
        if (box.area() > 0) {
            cv::Mat roi = m(box);
            roi *= 0.35; /* darkened, the scene still visible under it */
        }
    }
    cv::putText(m, s, cv::Point(x, y), font, scale, cv::Scalar(rgb[0], rgb[1], rgb[2], 255), thick, cv::LINE_AA);
}

extern "C" void report_frame_inset(report_frame_t *f, int x0, int y0, int w, int h, const uint8_t *grey, int gw, int gh,
                                   int stride)
{
    cv::Mat m = mat_of(f);
    cv::Mat src(gh, gw, CV_8UC1, const_cast<uint8_t *>(grey), (size_t)stride), small, rgba;
    cv::resize(src, small, cv::Size(w, h), 0, 0, w < gw ? cv::INTER_AREA : cv::INTER_LINEAR);
    cv::cvtColor(small, rgba, cv::COLOR_GRAY2RGBA);
    rgba.copyTo(m(cv::Rect(x0, y0, w, h)));
}

extern "C" void report_frame_border(report_frame_t *f, int x0, int y0, int w, int h, const uint8_t rgb[3])
{
    cv::Mat m = mat_of(f);
    cv::rectangle(m, cv::Rect(x0, y0, w, h), cv::Scalar(rgb[0], rgb[1], rgb[2], 255), 1);
}
