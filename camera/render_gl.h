/* The camera's projection as OpenGL geometry, shared by its OSMesa back end
 * (render_osmesa.c) and hil-report --video's outside views (report/video.c):
 * a point in the camera frame C to clip coordinates through the camera's
 * intrinsics and distortion, and a rectangle of a plane frame F as
 * triangles, tessellated finely enough that the rasteriser follows the
 * distorted image (render_gl.c). Without distortion a rectangle is two
 * triangles and the projection is the pinhole's, so an outside view is a
 * camera_intrinsics_t with zero distortion and a pose. The caller owns the
 * OpenGL context; every function here draws into the current one. */
#pragma once

#include <GL/gl.h>
#include <GL/osmesa.h>
#include <glib.h>

#include "camera/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Cells per side of a tessellated rectangle, at most. */
#define CAMERA_GL_MAX_CELLS 64

typedef struct camera_gl_view {
    camera_intrinsics_t P;
    int distorted;     /* P has distortion: tessellate and distort the vertices */
    double r_clamp;    /* normalised radius beyond which the distortion is frozen */
    double near_m;     /* m, the near plane z_C */
    GLfloat *pos, *uv; /* (MAX_CELLS + 1)^2 vertices: clip coordinates, texture coordinates */
    GLuint *tri;       /* MAX_CELLS^2 * 6 indices */
    int cull, box[4];  /* rendering the box [box[0], box[2]) x [box[1], box[3]) only: cells outside it left out */
} camera_gl_view_t;

/* A view through P with the near plane at near_m (m). The caller must call
 * camera_gl_view_free(). */
void camera_gl_view_init(camera_gl_view_t *v, const camera_intrinsics_t *P, double near_m);
void camera_gl_view_free(camera_gl_view_t *v);

/* Clip coordinates of X_C (w = z_C, the near plane at z_C = near_m; pixel
 * convention of docs/CAMERA.md, row 0 on top with OSMESA_Y_UP = 0). */
void camera_gl_clip(const camera_gl_view_t *v, hil_vec3_t X_C, GLfloat out[4]);

/* The rectangle [x0, x1] x [y0, y1] at z in frame F (T_CF: F in C), texture
 * (0, 0) at (x0, y0) and (1, 1) at (x1, y1), as cells of two triangles, the
 * tessellation's edges at most sag_px off the distorted curve. Sets the
 * vertex and texture coordinate arrays to the view's (both enabled by the
 * caller). */
void camera_gl_rect(camera_gl_view_t *v, hil_xform_t T_CF, double x0, double y0, double x1, double y1, double z,
                    double sag_px);

/* An RGBA OSMesa context with a depth buffer of depth_bits (0: none), or
 * NULL (err set). The caller must call OSMesaDestroyContext(). */
OSMesaContext camera_gl_context_create(int depth_bits, GError **err);

#ifdef __cplusplus
}
#endif
