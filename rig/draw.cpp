/* OpenCV drawing of the rig (draw.h). */
#include "rig/draw.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace
{

struct View {
    cv::Rect area;      /* pixels */
    double u0, v0;      /* lab coordinates at the area's left/bottom */
    double scale;       /* px per m */
    int axis_u, axis_v; /* lab axes shown: 0 x, 1 y, 2 z */
    cv::Point px(const double a[3]) const
    {
        return cv::Point(area.x + (int)std::lround((a[axis_u] - u0) * scale),
                         area.y + area.height - (int)std::lround((a[axis_v] - v0) * scale));
    }
};

cv::Scalar frame_color(int i, int n)
{
    double f = n > 1 ? (double)i / (n - 1) : 0.0;
    return cv::Scalar(220 * (1.0 - f), 60, 40 + 200 * f); /* BGR: blue to red */
}

void draw_grid(cv::Mat &img, const View &v, double umax, double vmax, const char *name_u, const char *name_v)
{
    for (double u = std::ceil(v.u0 * 2) / 2; u <= umax + 1e-9; u += 0.5) {
        double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
        a[v.axis_u] = b[v.axis_u] = u;
        a[v.axis_v] = v.v0;
        b[v.axis_v] = vmax;
        cv::line(img, v.px(a), v.px(b), cv::Scalar(235, 235, 235), 1);
        char lab[16];
        std::snprintf(lab, sizeof lab, "%.1f", u);
        cv::putText(img, lab, v.px(a) + cv::Point(-12, 16), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(90, 90, 90), 1,
                    cv::LINE_AA);
    }
    for (double w = std::ceil(v.v0 * 2) / 2; w <= vmax + 1e-9; w += 0.5) {
        double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
        a[v.axis_u] = v.u0;
        b[v.axis_u] = umax;
        a[v.axis_v] = b[v.axis_v] = w;
        cv::line(img, v.px(a), v.px(b), cv::Scalar(235, 235, 235), 1);
        char lab[16];
        std::snprintf(lab, sizeof lab, "%.1f", w);
        cv::putText(img, lab, v.px(a) + cv::Point(-34, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(90, 90, 90), 1,
                    cv::LINE_AA);
    }
    char ax[64];
    std::snprintf(ax, sizeof ax, "%s (m) right, %s (m) up", name_u, name_v);
    cv::putText(img, ax, cv::Point(v.area.x, v.area.y + v.area.height + 34), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
}

void draw_box(cv::Mat &img, const View &v, const double lo[3], const double hi[3])
{
    cv::rectangle(img, v.px(lo), v.px(hi), cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
}

void draw_frame(cv::Mat &img, const View &v, const rig_draw_frame_t &f, cv::Scalar col)
{
    for (int r = 0; r < 2; r++) {
        std::vector<cv::Point> line;
        for (int i = 0; i < RIG_DRAW_NARM - 1; i++)
            line.push_back(v.px(f.arm[r][i]));
        cv::polylines(img, line, false, col, 4, cv::LINE_AA);
        for (const auto &p : line)
            cv::circle(img, p, 4, col, cv::FILLED, cv::LINE_AA);
        cv::rectangle(img, line[0] + cv::Point(-14, -4), line[0] + cv::Point(14, 4), cv::Scalar(80, 80, 80),
                      cv::FILLED);
        /* A: the tool, flange to E; B: the mockup, flange to G */
        cv::line(img, v.px(f.arm[r][4]), v.px(f.arm[r][5]), cv::Scalar(40, 40, 40), r == 0 ? 3 : 6, cv::LINE_AA);
    }
    cv::circle(img, v.px(f.cam[0]), 6, cv::Scalar(0, 160, 0), cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(img, v.px(f.cam[0]), v.px(f.cam[1]), cv::Scalar(0, 160, 0), 2, cv::LINE_AA, 0, 0.2);
    std::vector<cv::Point> sq;
    for (int i = 0; i < 4; i++)
        sq.push_back(v.px(f.tag[i]));
    cv::polylines(img, sq, true, cv::Scalar(180, 0, 180), 2, cv::LINE_AA);
}

} // namespace

extern "C" int rig_draw_png(const char *path, const double box_min[3], const double box_max[3],
                            const rig_draw_frame_t *frames, int n)
{
    if (n < 1 || n > 8)
        return -1;
    const int W = 1500, H = 640, margin = 60;
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
    double xlo = box_min[0] - 0.2, xhi = box_max[0] + 0.2;
    double zlo = 0.0, zhi = box_max[2] + 0.2, ylo = box_min[1] - 0.2, yhi = box_max[1] + 0.2;
    double panel_w = (W - 3 * margin) / 2.0, panel_h = H - 2 * margin - 120;
    double s_side = std::fmin(panel_w / (xhi - xlo), panel_h / (zhi - zlo));
    double s_top = std::fmin(panel_w / (xhi - xlo), panel_h / (yhi - ylo));
    double s = std::fmin(s_side, s_top);
    View side{cv::Rect(margin, margin + 40, (int)((xhi - xlo) * s), (int)((zhi - zlo) * s)), xlo, zlo, s, 0, 2};
    View top{cv::Rect(2 * margin + (int)panel_w, margin + 40, (int)((xhi - xlo) * s), (int)((yhi - ylo) * s)),
             xlo,
             ylo,
             s,
             0,
             1};
    draw_grid(img, side, xhi, zhi, "x", "z");
    draw_grid(img, top, xhi, yhi, "x", "y");
    draw_box(img, side, box_min, box_max);
    draw_box(img, top, box_min, box_max);
    const double f0[3] = {xlo, 0, 0}, f1[3] = {xhi, 0, 0};
    cv::line(img, side.px(f0), side.px(f1), cv::Scalar(60, 60, 60), 2);
    for (int i = 0; i < n; i++) {
        cv::Scalar col = frame_color(i, n);
        draw_frame(img, side, frames[i], col);
        draw_frame(img, top, frames[i], col);
        char lab[48];
        std::snprintf(lab, sizeof lab, "t = %.1f s", frames[i].t);
        cv::putText(img, lab, cv::Point(margin + 130 * i, H - 24), cv::FONT_HERSHEY_SIMPLEX, 0.55, col, 2, cv::LINE_AA);
    }
    cv::putText(img,
                "hil-rig: robot A (left, tool + camera: green), robot B (right, mockup + tag bundle: magenta), cell",
                cv::Point(margin, 30), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "side view (x-z)", cv::Point(side.area.x, side.area.y - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "top view (x-y)", cv::Point(top.area.x, top.area.y - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    try {
        return cv::imwrite(path, img) ? 0 : -1;
    } catch (const cv::Exception &) {
        return -1;
    }
}
