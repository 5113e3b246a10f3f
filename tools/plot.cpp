// OpenCV implementation of tools/plot.h.
#include "tools/plot.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace
{

struct Series {
    std::string label;
    std::vector<double> x, y;
};

const cv::Scalar kPalette[] = {
    {180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
    {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127},
};
constexpr int kMaxSeries = 8;

std::string format_tick(double v, double step)
{
    char buf[32];
    int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
    if (std::fabs(v) < step * 1e-6)
        v = 0.0;
    if (step < 1e-3 || step >= 1e5)
        std::snprintf(buf, sizeof buf, "%.3g", v);
    else
        std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

} // namespace

struct hil_plot {
    int width, height;
    std::string title, xlabel, ylabel;
    std::vector<Series> series;
};

extern "C" double hil_plot_tick_step(double span, int target)
{
    if (!(span > 0.0) || !std::isfinite(span) || target < 1)
        return 1.0;
    double raw = span / target;
    double mag = std::pow(10.0, std::floor(std::log10(raw)));
    double f = raw / mag;
    double nice = f < 1.5 ? 1.0 : (f < 3.5 ? 2.0 : (f < 7.5 ? 5.0 : 10.0));
    return nice * mag;
}

extern "C" hil_plot_t *hil_plot_create(int width, int height, const char *title, const char *xlabel, const char *ylabel)
{
    if (width < 200 || height < 150 || width > 8000 || height > 8000)
        return nullptr;
    hil_plot_t *p = new hil_plot_t;
    p->width = width;
    p->height = height;
    p->title = title ? title : "";
    p->xlabel = xlabel ? xlabel : "";
    p->ylabel = ylabel ? ylabel : "";
    return p;
}

extern "C" void hil_plot_destroy(hil_plot_t *plot)
{
    delete plot;
}

extern "C" int hil_plot_add(hil_plot_t *plot, const char *label, const double *x, const double *y, int n)
{
    if (static_cast<int>(plot->series.size()) >= kMaxSeries)
        return -1;
    Series s;
    s.label = label ? label : "";
    for (int i = 0; i < n; i++) {
        if (std::isfinite(x[i]) && std::isfinite(y[i])) {
            s.x.push_back(x[i]);
            s.y.push_back(y[i]);
        }
    }
    plot->series.push_back(std::move(s));
    return 0;
}

extern "C" int hil_plot_write_png(const hil_plot_t *plot, const char *path)
{
    const int W = plot->width, H = plot->height;
    const int left = 90, right = plot->series.empty() ? 20 : 150, top = 40, bottom = 60;
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    const cv::Scalar ink(40, 40, 40), grid(225, 225, 225);

    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (const Series &s : plot->series)
        for (size_t i = 0; i < s.x.size(); i++) {
            x0 = std::fmin(x0, s.x[i]);
            x1 = std::fmax(x1, s.x[i]);
            y0 = std::fmin(y0, s.y[i]);
            y1 = std::fmax(y1, s.y[i]);
        }
    if (!(x1 >= x0)) { // no data: an empty frame with the title still tells the reader
        x0 = 0.0;
        x1 = 1.0;
        y0 = 0.0;
        y1 = 1.0;
    }
    if (x1 - x0 <= 0.0)
        x1 = x0 + 1.0;
    if (y1 - y0 <= std::fabs(y1) * 1e-12 + 1e-300) {
        double pad = std::fabs(y0) > 0 ? std::fabs(y0) * 0.1 : 1.0;
        y0 -= pad;
        y1 += pad;
    }
    double ys = hil_plot_tick_step(y1 - y0, 6), xs = hil_plot_tick_step(x1 - x0, 8);
    y0 = std::floor(y0 / ys) * ys;
    y1 = std::ceil(y1 / ys) * ys;
    x0 = std::floor(x0 / xs) * xs;
    x1 = std::ceil(x1 / xs) * xs;

    const int pw = W - left - right, ph = H - top - bottom;
    auto px = [&](double x) { return left + static_cast<int>(std::lround((x - x0) / (x1 - x0) * pw)); };
    auto py = [&](double y) { return top + ph - static_cast<int>(std::lround((y - y0) / (y1 - y0) * ph)); };

    for (double t = y0; t <= y1 + ys * 0.5; t += ys) {
        cv::line(img, {left, py(t)}, {left + pw, py(t)}, grid, 1);
        std::string s = format_tick(t, ys);
        int base = 0;
        cv::Size sz = cv::getTextSize(s, font, 0.45, 1, &base);
        cv::putText(img, s, {left - 8 - sz.width, py(t) + sz.height / 2}, font, 0.45, ink, 1, cv::LINE_AA);
    }
    for (double t = x0; t <= x1 + xs * 0.5; t += xs) {
        cv::line(img, {px(t), top}, {px(t), top + ph}, grid, 1);
        std::string s = format_tick(t, xs);
        int base = 0;
        cv::Size sz = cv::getTextSize(s, font, 0.45, 1, &base);
        cv::putText(img, s, {px(t) - sz.width / 2, top + ph + 20}, font, 0.45, ink, 1, cv::LINE_AA);
    }
    cv::rectangle(img, {left, top}, {left + pw, top + ph}, ink, 1);

    int k = 0;
    for (const Series &s : plot->series) {
        const cv::Scalar &c = kPalette[k % kMaxSeries];
        std::vector<cv::Point> pts;
        pts.reserve(s.x.size());
        for (size_t i = 0; i < s.x.size(); i++)
            pts.emplace_back(px(s.x[i]), py(s.y[i]));
        if (pts.size() > 1)
            cv::polylines(img, pts, false, c, 2, cv::LINE_AA);
        else if (pts.size() == 1)
            cv::circle(img, pts[0], 3, c, cv::FILLED, cv::LINE_AA);
        int ly = top + 12 + 20 * k; // legend in the right margin, clear of the data
        cv::line(img, {left + pw + 10, ly - 5}, {left + pw + 35, ly - 5}, c, 2, cv::LINE_AA);
        cv::putText(img, s.label, {left + pw + 40, ly}, font, 0.45, ink, 1, cv::LINE_AA);
        k++;
    }

    cv::putText(img, plot->title, {left, top - 14}, font, 0.6, ink, 1, cv::LINE_AA);
    int base = 0;
    cv::Size xl = cv::getTextSize(plot->xlabel, font, 0.5, 1, &base);
    cv::putText(img, plot->xlabel, {left + (pw - xl.width) / 2, H - 15}, font, 0.5, ink, 1, cv::LINE_AA);
    // Vertical y label: draw horizontally into a strip, rotate it.
    cv::Size yl = cv::getTextSize(plot->ylabel, font, 0.5, 1, &base);
    if (yl.width > 0) {
        cv::Mat strip(yl.height + base + 4, yl.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
        cv::putText(strip, plot->ylabel, {2, yl.height + 2}, font, 0.5, ink, 1, cv::LINE_AA);
        cv::Mat rot;
        cv::rotate(strip, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
        int yy = top + (ph - rot.rows) / 2;
        if (yy >= 0 && yy + rot.rows <= H && rot.cols + 8 <= left)
            rot.copyTo(img(cv::Rect(8, yy, rot.cols, rot.rows)));
    }

    try {
        return cv::imwrite(path, img) ? 0 : -1;
    } catch (const cv::Exception &) {
        return -1;
    }
}
