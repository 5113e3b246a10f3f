/* The camera's projection as OpenGL geometry (render_gl.h), taken out of
 * the OSMesa back end (render_osmesa.c) so that hil-report --video's
 * outside views are drawn by the same code as the camera's image.
 *
 * The distortion is in the geometry: each rectangle is tessellated finely
 * enough (the caller's sag_px) that the rasteriser's projective
 * interpolation inside a triangle follows the distorted image, and every
 * vertex is projected with OpenCV's model (camera_gl_clip()). Pixel
 * convention as in docs/CAMERA.md (OpenCV pixel centres on integers): ndc_x
 * = 2 (u + 0.5) / W - 1, ndc_y = 1 - 2 (v + 0.5) / H, OSMESA_Y_UP = 0 so
 * that row 0 of the buffer is the top. */
#include "camera/render_gl.h"

#include <math.h>
#include <stdlib.h>

#define MAX_CELLS CAMERA_GL_MAX_CELLS

void camera_gl_view_init(camera_gl_view_t *v, const camera_intrinsics_t *P, double near_m)
{
    v->P = *P;
    v->near_m = near_m;
    v->distorted = P->k1 != 0 || P->k2 != 0 || P->p1 != 0 || P->p2 != 0;
    /* 1.25 x the radius of the image's farthest corner, undistorted */
    double xs = fmax(P->cx, P->width - 1 - P->cx) / P->fx, ys = fmax(P->cy, P->height - 1 - P->cy) / P->fy, x, y;
    camera_undistort_normalized(P, xs, ys, &x, &y, NULL);
    v->r_clamp = 1.25 * fmax(hypot(x, y), hypot(xs, ys));
    v->pos = malloc(sizeof(GLfloat) * 4 * (MAX_CELLS + 1) * (MAX_CELLS + 1));
    v->uv = malloc(sizeof(GLfloat) * 2 * (MAX_CELLS + 1) * (MAX_CELLS + 1));
    v->tri = malloc(sizeof(GLuint) * 6 * MAX_CELLS * MAX_CELLS);
    v->cull = 0;
}

void camera_gl_view_free(camera_gl_view_t *v)
{
    free(v->pos);
    free(v->uv);
    free(v->tri);
    v->pos = v->uv = NULL;
    v->tri = NULL;
}

/* Clip coordinates of X: the camera's projection with its distortion, w =
 * z_C (so that the rasteriser interpolates texture coordinates in
 * perspective), z_clip = w - 2 near_m (the near plane at z_C = near_m). The
 * distortion is the displacement of the point clamped to r_clamp, a radius
 * beyond the field of view: continuous, bounded, and it never folds a point
 * from far outside back into the image. Behind the camera (z_C <= 0, clipped
 * anyway) the pinhole. */
void camera_gl_clip(const camera_gl_view_t *v, hil_vec3_t X, GLfloat out[4])
{
    const camera_intrinsics_t *P = &v->P;
    double dx = 0, dy = 0;
    if (v->distorted && X.z > 1e-9) {
        double x = X.x / X.z, y = X.y / X.z, r = hypot(x, y), s = r > v->r_clamp ? v->r_clamp / r : 1.0;
        double xd, yd;
        camera_distort_normalized(P, x * s, y * s, &xd, &yd);
        dx = xd - x * s;
        dy = yd - y * s;
    }
    const double W = P->width, H = P->height;
    /* ndc_x = 2 (u + 0.5) / W - 1, ndc_y = 1 - 2 (v + 0.5) / H (row 0 on top) */
    out[0] = (GLfloat)(2 * P->fx / W * (X.x + dx * X.z) + (2 * (P->cx + 0.5) / W - 1) * X.z);
    out[1] = (GLfloat)(-2 * P->fy / H * (X.y + dy * X.z) + (1 - 2 * (P->cy + 0.5) / H) * X.z);
    out[2] = (GLfloat)(X.z - 2 * v->near_m);
    out[3] = (GLfloat)X.z;
}

/* Cells per side for the F-plane rectangle of corners c[4] (in C): cells
 * of at most sqrt(8 sag / kappa) px on the pinhole image, kappa bounding
 * the distortion's second derivatives at the rectangle's largest
 * normalised radius r (at a corner: r is convex):
 * (6 |k1| r + 20 |k2| r^3 + 6 (|p1| + |p2|)) / f. One without distortion. */
static int cells_for(const camera_gl_view_t *v, const hil_vec3_t c[4], double sag_px)
{
    if (!v->distorted)
        return 1;
    const camera_intrinsics_t *P = &v->P;
    double L = 0, r = 0;
    for (int j = 0; j < 4; j++) {
        hil_vec3_t a = c[j], b = c[(j + 1) % 4];
        if (a.z < v->near_m || b.z < v->near_m)
            return MAX_CELLS;
        L = fmax(L, hypot(P->fx * (a.x / a.z - b.x / b.z), P->fy * (a.y / a.z - b.y / b.z)));
        r = fmax(r, hypot(a.x / a.z, a.y / a.z));
    }
    r = fmin(r, v->r_clamp);
    double kappa =
        (6 * fabs(P->k1) * r + 20 * fabs(P->k2) * r * r * r + 6 * (fabs(P->p1) + fabs(P->p2))) / fmin(P->fx, P->fy);
    int n = (int)ceil(L / sqrt(8 * sag_px / kappa));
    return n < 1 ? 1 : n > MAX_CELLS ? MAX_CELLS : n;
}

/* Is the cell of clip-space corners a, b, d, f wholly outside the box
 * being rendered? Its bounding box in window pixels (u + 0.5, v + 0.5: the
 * pixel edges) more than a pixel away from the box's: no pixel in the box
 * is one of its fragments, and a fragment's value depends on its own
 * triangle only (its mipmap level too: llvmpipe takes the derivatives from
 * the triangle's plane equations), so leaving it out changes no pixel of
 * the box. A corner near or behind the camera: kept (the clipper's). */
static int cell_outside(const camera_gl_view_t *v, const GLfloat *a, const GLfloat *b, const GLfloat *d,
                        const GLfloat *f)
{
    const GLfloat *c[4] = {a, b, d, f};
    double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
    for (int k = 0; k < 4; k++) {
        if (!(c[k][3] > v->near_m))
            return 0;
        double u = (c[k][0] / c[k][3] + 1) * 0.5 * v->P.width, w = (1 - c[k][1] / c[k][3]) * 0.5 * v->P.height;
        umin = fmin(umin, u);
        umax = fmax(umax, u);
        vmin = fmin(vmin, w);
        vmax = fmax(vmax, w);
    }
    return umax < v->box[0] - 1 || umin > v->box[2] + 1 || vmax < v->box[1] - 1 || vmin > v->box[3] + 1;
}

void camera_gl_rect(camera_gl_view_t *v, hil_xform_t T_CF, double x0, double y0, double x1, double y1, double z,
                    double sag_px)
{
    hil_vec3_t c[4] = {hil_xform_apply(T_CF, hil_v3(x0, y0, z)), hil_xform_apply(T_CF, hil_v3(x1, y0, z)),
                       hil_xform_apply(T_CF, hil_v3(x1, y1, z)), hil_xform_apply(T_CF, hil_v3(x0, y1, z))};
    const int n = cells_for(v, c, sag_px);
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++) {
            int k = j * (n + 1) + i;
            double s = (double)i / n, t = (double)j / n;
            camera_gl_clip(v, hil_xform_apply(T_CF, hil_v3(x0 + (x1 - x0) * s, y0 + (y1 - y0) * t, z)), &v->pos[4 * k]);
            v->uv[2 * k] = (GLfloat)s;
            v->uv[2 * k + 1] = (GLfloat)t;
        }
    GLuint *e = v->tri;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            GLuint a = (GLuint)(j * (n + 1) + i), b = a + 1, d = a + (GLuint)(n + 1), f = d + 1;
            if (v->cull && cell_outside(v, &v->pos[4 * a], &v->pos[4 * b], &v->pos[4 * d], &v->pos[4 * f]))
                continue;
            *e++ = a, *e++ = b, *e++ = f;
            *e++ = a, *e++ = f, *e++ = d;
        }
    glVertexPointer(4, GL_FLOAT, 0, v->pos);
    glTexCoordPointer(2, GL_FLOAT, 0, v->uv);
    if (e > v->tri)
        glDrawElements(GL_TRIANGLES, (GLsizei)(e - v->tri), GL_UNSIGNED_INT, v->tri);
}

OSMesaContext camera_gl_context_create(int depth_bits, GError **err)
{
    OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, depth_bits, 0, 0, NULL);
    if (!ctx)
        g_set_error(err, g_quark_from_static_string("camera-error"), 1, "OSMesa: cannot create a context");
    return ctx;
}
