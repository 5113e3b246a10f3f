/* OSMesa (Mesa llvmpipe) back end of the renderer (camera.h): the mockup
 * plate and its tags as textured rectangles, seen by the camera P with its
 * distortion.
 *
 * The distortion is in the geometry: each rectangle is tessellated finely
 * enough (SAG_PX) that the rasteriser's projective interpolation inside a
 * triangle follows the distorted image, and every vertex is projected with
 * OpenCV's model (camera_gl_clip(), render_gl.c, which this back end shares
 * with hil-report --video's outside views). So it renders the camera's
 * distorted image itself, with no canvas and no resampling. Pixel
 * convention as in docs/CAMERA.md (OpenCV pixel centres on integers): ndc_x
 * = 2 (u + 0.5) / W - 1, ndc_y = 1 - 2 (v + 0.5) / H, OSMESA_Y_UP = 0 so
 * that row 0 of the buffer is the top.
 *
 * Each tag texture is its 10 x 10 cells magnified to 64 texels a cell,
 * with trilinear mipmaps: a texel is smaller than a pixel everywhere in the
 * envelope (0.2 m and beyond), and the box-filtered levels keep every cell
 * edge where it is (64 = 2^6 texels a cell). LOD_BIAS picks levels half a
 * step coarser than the pixel footprint: an edge spread over about 1.4 px,
 * as a lens and pixel would, instead of one that aliases. No anisotropic
 * filtering: at <= 40 deg off face-on the footprint is at most 1.3 times
 * longer one way than the other, and llvmpipe's anisotropic path cost
 * 3.7 ms a frame (docs/CAMERA.md gives what each choice measured). */
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/render_gl.h"

#define CELL_TEXELS 64
#define LOD_BIAS 0.5f

/* px: how far a tessellated edge may leave the distorted curve. Inside a
 * triangle the rasteriser interpolates projectively between vertices that
 * carry the distortion, so an edge of length L there is off the true curve
 * by at most kappa L^2 / 8, kappa the largest second derivative of the
 * distortion map in the cell (px^-1): 0.01 px is a sixth of the corner
 * refinement's scatter on clean renders (docs/CAMERA.md). */
#define SAG_PX 0.01
/* The plate is one colour under the tags (their white borders cover its
 * edges where they meet): only its outline against the background, which
 * nothing measures, may bend 25 times as far (0.25 px). */
#define PLATE_SAG_PX 0.25
#define NEAR_M 0.01

typedef struct osmesa_backend {
    camera_backend_t base;
    OSMesaContext ctx;
    camera_intrinsics_t P;
    camera_gl_view_t view; /* the projection and the tessellation (render_gl.h) */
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

/* The box [x0, x1) x [y0, y1) of the image (row 0 on top): the scissor box
 * keeps the clear and the rasteriser to it (window rows H - y1 .. H - y0 - 1:
 * with OSMESA_Y_UP = 0 the buffer's row 0 is the window's top row); only it
 * is copied out. The geometry and its coverage are the whole image's (each
 * fragment's value, its mipmap level from its 2 x 2 quad included, depends
 * on its window position only), so the box equals that of a whole render
 * (tests/test_camera_crop.c). */
static int osmesa_render_rect(camera_backend_t *base, hil_xform_t T_CM, int x0, int y0, int x1, int y1, uint8_t *out)
{
    osmesa_backend_t *be = (osmesa_backend_t *)base;
    const camera_intrinsics_t *P = &be->P;
    if (x0 < 0 || y0 < 0 || x1 > P->width || y1 > P->height || x0 >= x1 || y0 >= y1)
        return -1;
    make_current(be);
    glViewport(0, 0, P->width, P->height);
    const int whole = x0 == 0 && y0 == 0 && x1 == P->width && y1 == P->height;
    be->view.cull = !whole;
    be->view.box[0] = x0, be->view.box[1] = y0, be->view.box[2] = x1, be->view.box[3] = y1;
    if (!whole) {
        glEnable(GL_SCISSOR_TEST);
        glScissor(x0, P->height - y1, x1 - x0, y1 - y0);
    }
    GLfloat bg = (GLfloat)be->scene.background;
    glClearColor(bg, bg, bg, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    /* vertices come in clip coordinates (camera_gl_clip()) */
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_TEXTURE_COORD_ARRAY);

    /* The plate, 1 mm behind the tag plane (into the mockup, +z_M), then the
     * tags over it. Seen from behind (the camera on the +z_M side) only the
     * plate's back, in the plate's colour. */
    const camera_bundle_t *b = &be->bundle;
    double hw = 0.5 * b->plate_w, hh = 0.5 * b->plate_h;
    glDisable(GL_TEXTURE_2D);
    GLfloat wh = (GLfloat)be->scene.white;
    glColor3f(wh, wh, wh);
    camera_gl_rect(&be->view, T_CM, -hw, -hh, hw, hh, 1e-3, PLATE_SAG_PX);
    hil_vec3_t cam_M = hil_xform_apply(hil_xform_inverse(T_CM), hil_v3_zero());
    if (cam_M.z < 0) {
        glEnable(GL_TEXTURE_2D);
        glColor3f(1, 1, 1);
        for (int i = 0; i < b->n; i++) {
            const camera_tag_t *tg = &b->tag[i];
            double s = 0.5 * tg->size * 10.0 / 8.0;
            glBindTexture(GL_TEXTURE_2D, be->tex[i]);
            /* texture row 0 = the tag image's top row = -y_M */
            camera_gl_rect(&be->view, T_CM, tg->x - s, tg->y - s, tg->x + s, tg->y + s, 0, SAG_PX);
        }
    }
    glFinish();
    if (!whole)
        glDisable(GL_SCISSOR_TEST);
    /* the green byte of each RGBA pixel (little-endian words) */
    const uint32_t *px = (const uint32_t *)(const void *)be->rgba;
    for (int y = y0; y < y1; y++) {
        const size_t row = (size_t)y * (size_t)P->width;
        for (size_t k = row + (size_t)x0; k < row + (size_t)x1; k++)
            out[k] = (uint8_t)(px[k] >> 8);
    }
    return glGetError() == GL_NO_ERROR ? 0 : -1;
}

static int osmesa_render(camera_backend_t *base, hil_xform_t T_CM, uint8_t *out)
{
    const camera_intrinsics_t *P = &((osmesa_backend_t *)base)->P;
    return osmesa_render_rect(base, T_CM, 0, 0, P->width, P->height, out);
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
    camera_gl_view_free(&be->view);
    free(be);
}

static const camera_backend_ops_t osmesa_ops = {"osmesa", osmesa_render, osmesa_render_rect, osmesa_destroy};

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
    glTexParameterf(GL_TEXTURE_2D, GL_TEXTURE_LOD_BIAS, LOD_BIAS);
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
    camera_gl_view_init(&be->view, P, NEAR_M);
    be->rgba = malloc((size_t)P->width * (size_t)P->height * 4);
    /* no depth buffer: the plate is drawn first, the tags over it */
    be->ctx = camera_gl_context_create(0, err);
    if (!be->ctx) {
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
