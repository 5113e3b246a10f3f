/* Sub-pixel corner refinement (camera.h: camera_refine_corners). AprilTag
 * 3.3's corners scatter by 0.1-0.2 px on clean renders; lines fitted to
 * many edge crossings, in undistorted coordinates where the tag's edges
 * are straight, bring that under 0.05 px (docs/CAMERA.md). */
#include <math.h>

#include "camera/camera.h"

#define PROFILE_STEP 0.25 /* px */
#define PROFILE_N 25      /* samples across an edge, at most: 3 px either side */
/* The profile's inner end must stay on the tag's black border, one cell
 * (an eighth of the edge) wide: beyond it a white data cell, blurred in,
 * lifts the black level and moves the mid-grey crossing outwards (seen on
 * the 20-27 px tags at 1.5 m). */
#define PROFILE_CELL_FRACTION 0.6
#define MIN_CONTRAST 20.0 /* DN, weaker profiles are not used */

static void to_ideal(const camera_intrinsics_t *K, double u, double v, double *x, double *y)
{
    double xn, yn;
    camera_undistort_normalized(K, (u - K->cx) / K->fx, (v - K->cy) / K->fy, &xn, &yn, NULL);
    *x = K->fx * xn + K->cx;
    *y = K->fy * yn + K->cy;
}

static void to_image(const camera_intrinsics_t *K, double x, double y, double *u, double *v)
{
    double xd, yd;
    camera_distort_normalized(K, (x - K->cx) / K->fx, (y - K->cy) / K->fy, &xd, &yd);
    *u = K->fx * xd + K->cx;
    *v = K->fy * yd + K->cy;
}

/* Bilinear sample; -1 outside. */
static double sample(const camera_intrinsics_t *K, const uint8_t *img, int stride, double u, double v)
{
    int iu = (int)floor(u), iv = (int)floor(v);
    if (iu < 0 || iv < 0 || iu + 1 >= K->width || iv + 1 >= K->height)
        return -1;
    double fu = u - iu, fv = v - iv;
    const uint8_t *p = img + (size_t)iv * (size_t)stride + (size_t)iu;
    return (1 - fv) * ((1 - fu) * p[0] + fu * p[1]) + fv * ((1 - fu) * p[stride] + fu * p[stride + 1]);
}

/* Samples either side of the edge on a profile across an edge of L px. */
static int profile_half(double L)
{
    return (int)fmin((PROFILE_N - 1) / 2, floor(PROFILE_CELL_FRACTION * L / 8 / PROFILE_STEP));
}

double camera_refine_profile_px(double edge_px) { return profile_half(edge_px) * PROFILE_STEP; }

/* Line through the edge q0 -> q1 (ideal px) as n . x = c with unit n;
 * 0, or -1 with too few crossings. */
static int fit_edge(const camera_intrinsics_t *K, const uint8_t *img, int stride, const double q0[2],
                    const double q1[2], double n_out[2], double *c_out)
{
    double dx = q1[0] - q0[0], dy = q1[1] - q0[1], L = hypot(dx, dy);
    if (L < 8)
        return -1;
    double t[2] = {dx / L, dy / L}, nrm[2] = {-t[1], t[0]};
    const int half = profile_half(L);
    const int np = 2 * half + 1;
    const double R = half * PROFILE_STEP;
    if (half < 4)
        return -1;
    double margin = fmax(0.12 * L, R + 1.5);
    int ns = (int)fmin(60, floor((L - 2 * margin) / 1.0));
    if (ns < 4)
        return -1;
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    int m = 0;
    for (int i = 0; i < ns; i++) {
        double s = margin + (L - 2 * margin) * (i + 0.5) / ns;
        double mx = q0[0] + t[0] * s, my = q0[1] + t[1] * s;
        double prof[PROFILE_N];
        int ok = 1;
        for (int k = 0; k < np && ok; k++) {
            double o = -R + k * PROFILE_STEP, u, v;
            to_image(K, mx + nrm[0] * o, my + nrm[1] * o, &u, &v);
            prof[k] = sample(K, img, stride, u, v);
            ok = prof[k] >= 0;
        }
        if (!ok)
            continue;
        double lo = (prof[0] + prof[1] + prof[2]) / 3, hi = (prof[np - 1] + prof[np - 2] + prof[np - 3]) / 3;
        if (fabs(hi - lo) < MIN_CONTRAST)
            continue;
        double mid = 0.5 * (lo + hi), sgn = hi > lo ? 1 : -1;
        /* the crossing nearest the profile centre */
        double best = 1e9;
        for (int k = 0; k + 1 < np; k++) {
            double a = sgn * (prof[k] - mid), b = sgn * (prof[k + 1] - mid);
            if (a <= 0 && b > 0) {
                double o = -R + (k + a / (a - b)) * PROFILE_STEP;
                if (fabs(o) < fabs(best))
                    best = o;
            }
        }
        if (fabs(best) > R - 0.5)
            continue;
        double ex = mx + nrm[0] * best, ey = my + nrm[1] * best;
        sx += ex;
        sy += ey;
        sxx += ex * ex;
        syy += ey * ey;
        sxy += ex * ey;
        m++;
    }
    if (m < 4)
        return -1;
    /* Total least squares: the normal is the covariance's minor eigenvector. */
    double cx = sx / m, cy = sy / m;
    double a = sxx / m - cx * cx, b = sxy / m - cx * cy, d = syy / m - cy * cy;
    double theta = 0.5 * atan2(2 * b, a - d); /* major axis direction */
    n_out[0] = -sin(theta);
    n_out[1] = cos(theta);
    *c_out = n_out[0] * cx + n_out[1] * cy;
    return 0;
}

void camera_refine_corners(const camera_intrinsics_t *K, const uint8_t *img, int stride, camera_detection_t *det,
                           int n_det, double max_shift)
{
    for (int i = 0; i < n_det; i++) {
        double q[4][2], n[4][2], c[4];
        int ok = 1;
        for (int j = 0; j < 4; j++)
            to_ideal(K, det[i].c[j][0], det[i].c[j][1], &q[j][0], &q[j][1]);
        for (int j = 0; j < 4 && ok; j++)
            ok = fit_edge(K, img, stride, q[j], q[(j + 1) % 4], n[j], &c[j]) == 0;
        if (!ok)
            continue;
        double nc[4][2];
        for (int j = 0; j < 4 && ok; j++) {
            /* corner j joins edge j-1 (from corner j-1) and edge j */
            int e0 = (j + 3) % 4, e1 = j;
            double det2 = n[e0][0] * n[e1][1] - n[e0][1] * n[e1][0];
            if (fabs(det2) < 0.1) {
                ok = 0;
                break;
            }
            double x = (c[e0] * n[e1][1] - n[e0][1] * c[e1]) / det2;
            double y = (n[e0][0] * c[e1] - c[e0] * n[e1][0]) / det2;
            to_image(K, x, y, &nc[j][0], &nc[j][1]);
            ok = hypot(nc[j][0] - det[i].c[j][0], nc[j][1] - det[i].c[j][1]) <= max_shift;
        }
        if (!ok)
            continue;
        for (int j = 0; j < 4; j++) {
            det[i].c[j][0] = nc[j][0];
            det[i].c[j][1] = nc[j][1];
        }
    }
}
