/* OSMesa (Mesa llvmpipe) back end of the renderer (camera.h): the mockup
 * plate and its tags as textured quads, seen by an ideal pinhole camera.
 *
 * Projection from intrinsics with OpenCV pixel centres on integers
 * (docs/CAMERA.md): x scale 2fx/W, offset 1 - 2(cx + 0.5)/W; y scale
 * 2fy/H, offset 2(cy + 0.5)/H - 1; modelview diag(1, -1, -1) [R | t] of
 * T_CM; OSMESA_Y_UP = 0 so that row 0 of the buffer is the top.
 *
 * Each tag texture is its 10 x 10 cells magnified to 64 texels a cell,
 * with trilinear mipmaps and 16x anisotropic filtering: a texel is smaller
 * than a pixel everywhere in the envelope (0.2 m and beyond), and the
 * mipmaps make the minified edges area-correct, not aliased. */
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"

#define CELL_TEXELS 64
#ifndef GL_TEXTURE_MAX_ANISOTROPY_EXT
#define GL_TEXTURE_MAX_ANISOTROPY_EXT 0x84FE
#endif

typedef struct osmesa_backend {
    camera_backend_t base;
    OSMesaContext ctx;
    camera_intrinsics_t P;
    camera_bundle_t bundle;
    camera_scene_t scene;
    uint8_t *rgba;
    GLuint tex[CAMERA_MAX_TAGS];
} osmesa_backend_t;

static void make_current(osmesa_backend_t *be)
{
    OSMesaMakeCurrent(be->ctx, be->rgba, GL_UNSIGNED_BYTE, be->P.width, be->P.height);
    OSMesaPixelStore(OSMESA_Y_UP, 0);
}

static int osmesa_render(camera_backend_t *base, hil_xform_t T_CM, uint8_t *out)
{
    osmesa_backend_t *be = (osmesa_backend_t *)base;
    const camera_intrinsics_t *P = &be->P;
    make_current(be);
    glViewport(0, 0, P->width, P->height);
    GLfloat bg = (GLfloat)be->scene.background;
    glClearColor(bg, bg, bg, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    const double n = 0.02, f = 20.0, W = P->width, H = P->height;
    double proj[16] = {0}; /* column-major */
    proj[0] = 2 * P->fx / W;
    proj[8] = 1 - 2 * (P->cx + 0.5) / W;
    proj[5] = 2 * P->fy / H;
    proj[9] = 2 * (P->cy + 0.5) / H - 1;
    proj[10] = -(f + n) / (f - n);
    proj[11] = -1;
    proj[14] = -2 * f * n / (f - n);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixd(proj);
    double mv[16] = {0};
    const double flip[3] = {1, -1, -1};
    const double t[3] = {T_CM.p.x, T_CM.p.y, T_CM.p.z};
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++)
            mv[c * 4 + r] = flip[r] * T_CM.R.m[r][c];
        mv[12 + r] = flip[r] * t[r];
    }
    mv[15] = 1;
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixd(mv);

    glEnable(GL_DEPTH_TEST);
    /* The plate, 1 mm behind the tag plane (into the mockup, +z_M). */
    const camera_bundle_t *b = &be->bundle;
    double hw = 0.5 * b->plate_w, hh = 0.5 * b->plate_h;
    glDisable(GL_TEXTURE_2D);
    GLfloat wh = (GLfloat)be->scene.white;
    glColor3f(wh, wh, wh);
    glBegin(GL_QUADS);
    glVertex3d(-hw, -hh, 1e-3);
    glVertex3d(hw, -hh, 1e-3);
    glVertex3d(hw, hh, 1e-3);
    glVertex3d(-hw, hh, 1e-3);
    glEnd();
    glEnable(GL_TEXTURE_2D);
    glColor3f(1, 1, 1);
    for (int i = 0; i < b->n; i++) {
        const camera_tag_t *tg = &b->tag[i];
        double s = 0.5 * tg->size * 10.0 / 8.0;
        glBindTexture(GL_TEXTURE_2D, be->tex[i]);
        /* texture row 0 = the tag image's top row = -y_M */
        glBegin(GL_QUADS);
        glTexCoord2d(0, 0);
        glVertex3d(tg->x - s, tg->y - s, 0);
        glTexCoord2d(1, 0);
        glVertex3d(tg->x + s, tg->y - s, 0);
        glTexCoord2d(1, 1);
        glVertex3d(tg->x + s, tg->y + s, 0);
        glTexCoord2d(0, 1);
        glVertex3d(tg->x - s, tg->y + s, 0);
        glEnd();
    }
    glFinish();
    size_t np = (size_t)P->width * (size_t)P->height;
    for (size_t k = 0; k < np; k++)
        out[k] = be->rgba[4 * k + 1];
    return glGetError() == GL_NO_ERROR ? 0 : -1;
}

static void osmesa_destroy(camera_backend_t *base)
{
    osmesa_backend_t *be = (osmesa_backend_t *)base;
    if (be->ctx) {
        make_current(be);
        glDeleteTextures(be->bundle.n, be->tex);
        OSMesaDestroyContext(be->ctx);
    }
    free(be->rgba);
    free(be);
}

static const camera_backend_ops_t osmesa_ops = {"osmesa", osmesa_render, osmesa_destroy};

/* The tag's 10 x 10 image as texture levels of the scene's reflectances. */
static int upload_tag(osmesa_backend_t *be, apriltag_family_t *tf, int id, GLuint tex)
{
    image_u8_t *im = apriltag_to_image(tf, (uint32_t)id);
    if (!im)
        return -1;
    const int cells = im->width, N = cells * CELL_TEXELS;
    uint8_t *buf = malloc((size_t)N * (size_t)N);
    uint8_t white = (uint8_t)(be->scene.white * 255 + 0.5), black = (uint8_t)(be->scene.black * 255 + 0.5);
    for (int r = 0; r < N; r++)
        for (int c = 0; c < N; c++)
            buf[r * N + c] = im->buf[(r / CELL_TEXELS) * im->stride + c / CELL_TEXELS] ? white : black;
    /* image_u8_destroy() is in libapriltag-utils, not in the .pc: the
     * struct and its buffer are two plain allocations in 3.3.0. */
    free(im->buf);
    free(im);
    glBindTexture(GL_TEXTURE_2D, tex);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameterf(GL_TEXTURE_2D, GL_TEXTURE_MAX_ANISOTROPY_EXT, 16.0f);
    glTexParameteri(GL_TEXTURE_2D, GL_GENERATE_MIPMAP, GL_TRUE);
    glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_REPLACE);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_LUMINANCE8, N, N, 0, GL_LUMINANCE, GL_UNSIGNED_BYTE, buf);
    free(buf);
    return glGetError() == GL_NO_ERROR ? 0 : -1;
}

camera_backend_t *camera_backend_osmesa_create(const camera_intrinsics_t *P, const camera_bundle_t *b,
                                               const camera_scene_t *scene, GError **err)
{
    osmesa_backend_t *be = calloc(1, sizeof *be);
    be->base.ops = &osmesa_ops;
    be->P = *P;
    be->bundle = *b;
    be->scene = *scene;
    be->rgba = malloc((size_t)P->width * (size_t)P->height * 4);
    be->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    if (!be->ctx) {
        g_set_error(err, g_quark_from_static_string("camera-error"), 1, "OSMesa: cannot create a context");
        osmesa_destroy(&be->base);
        return NULL;
    }
    make_current(be);
    glGenTextures(b->n, be->tex);
    apriltag_family_t *tf = tag36h11_create();
    int rc = 0;
    for (int i = 0; i < b->n && rc == 0; i++)
        rc = upload_tag(be, tf, b->tag[i].id, be->tex[i]);
    tag36h11_destroy(tf);
    if (rc != 0) {
        g_set_error(err, g_quark_from_static_string("camera-error"), 1, "OSMesa: cannot make the tag textures");
        osmesa_destroy(&be->base);
        return NULL;
    }
    return &be->base;
}
