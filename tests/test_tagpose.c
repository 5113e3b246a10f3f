/* hil-tagpose on stills (camera/tagpose.h, issue 19 item 5):
 *  - on every real photograph of tests/data/stills the tags hil-tagpose
 *    reports are those the AprilTag library finds when this test calls it
 *    directly (apriltag_detector_detect) with the still's settings and with
 *    apriltag_demo's defaults and AprilTag's own test settings: the same
 *    number, each reference detection matched by one reported tag of its id
 *    and every reported tag matched by a reference detection; AprilTag's
 *    expected detections (the .txt beside a photograph) are among them, at
 *    the corners the library gives to 0.25 px (TXT_TOL_PX); every per-tag
 *    reprojection RMS is within the bound from corner noise (below) when the
 *    photograph has its camera file; hil-tagpose itself prints the same
 *    count; $HIL_STILLS_PHOTOS adds directories of photographs;
 *  - on seeded rendered stills of 1.2 to 10 MP, grids of 48 to 384 tags at
 *    random tilts (this file's own renderer: the tag patterns from the
 *    library's apriltag_to_image(), each pixel the mean of 3 x 3 samples
 *    through the board's homography, sensor noise): every tag found, no
 *    other, each tag's position within 3 sigma of its distance's error from
 *    corner noise (3 sqrt(2) sigma / L of it, L the tag's edge in px) and its
 *    reprojection RMS within the bound;
 *  - hil-tagpose --camera reads the file as hil-camera does: an unknown
 *    key is refused with file and line.
 *
 * The RMS bound: OpenCV's per-tag reprojection RMS is over the 8 corner
 * coordinates, fitted with the 6 pose parameters, so with independent
 * corner noise of sigma per coordinate 8 RMS^2 / sigma^2 is chi-square
 * with 2 degrees of freedom; at 1 - 1e-4 (-2 ln 1e-4 = 18.4) RMS <= 1.52
 * sigma. sigma: 0.5 px on the photographs (JPEG tags of 15-45 px; AprilTag's
 * corners are 0.11 px RMS on hil-camera's renders, docs/CAMERA.md, and a
 * compressed photograph with an unknown lens is allowed 4-5 times that):
 * 0.76 px; 0.2 px on the renders (the refined corners there are 0.02-0.1 px):
 * 0.30 px. */
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/tagpose.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

#define RMS_CHI2 1.52 /* sqrt(18.4 / 8) */
#define SIGMA_PHOTO_PX 0.5
#define SIGMA_RENDER_PX 0.2
/* px: the .txt files are AprilTag's current version's (its test compares at
 * 0.1 px); 3.3.0 gives them to 0.14 px, with its own JPEG decoder (pjpeg)
 * as with OpenCV's (the two decoders' pixels move corners by 0.04 px) */
#define TXT_TOL_PX 0.25

typedef struct ref_det {
    int id;
    double c[4][2]; /* AprilTag's corners, its own convention (pixel centres at +0.5) */
} ref_det_t;

static double centre_dist(const double a[4][2], const double b[4][2])
{
    double du = 0, dv = 0;
    for (int j = 0; j < 4; j++) {
        du += 0.25 * (a[j][0] - b[j][0]);
        dv += 0.25 * (a[j][1] - b[j][1]);
    }
    return hypot(du, dv);
}

static double short_edge(const double c[4][2])
{
    double e = 1e30;
    for (int j = 0; j < 4; j++)
        e = fmin(e, hypot(c[(j + 1) % 4][0] - c[j][0], c[(j + 1) % 4][1] - c[j][1]));
    return e;
}

/* The library called directly: every detection at these settings. */
static int library_detect(const uint8_t *img, int w, int h, double decimate, int refine_edges, int hamming,
                          ref_det_t **out)
{
    apriltag_family_t *tf = tag36h11_create();
    apriltag_detector_t *td = apriltag_detector_create();
    apriltag_detector_add_family_bits(td, tf, hamming);
    td->quad_decimate = (float)decimate;
    td->quad_sigma = 0;
    td->refine_edges = refine_edges != 0;
    td->nthreads = 1;
    image_u8_t im = {.width = w, .height = h, .stride = w, .buf = (uint8_t *)(uintptr_t)img};
    zarray_t *z = apriltag_detector_detect(td, &im);
    int n = zarray_size(z);
    *out = g_new0(ref_det_t, n + 1);
    for (int i = 0; i < n; i++) {
        apriltag_detection_t *a;
        zarray_get(z, i, &a);
        (*out)[i].id = a->id;
        memcpy((*out)[i].c, a->p, sizeof a->p);
    }
    apriltag_detections_destroy(z);
    apriltag_detector_destroy(td);
    tag36h11_destroy(tf);
    return n;
}

/* The reported tag of r's id whose centre is within half r's shortest edge of r's, or -1. */
static int match(const camera_still_t *s, int id, const double c_cv[4][2])
{
    for (int i = 0; i < s->n; i++)
        if (s->det[i].id == id && centre_dist(s->det[i].c, c_cv) < 0.5 * short_edge(c_cv))
            return i;
    return -1;
}

static void to_cv(const double p[4][2], double c[4][2])
{
    for (int j = 0; j < 4; j++)
        for (int k = 0; k < 2; k++)
            c[j][k] = p[j][k] - CAMERA_APRILTAG_CORNER_OFFSET;
}

/* The camera of a photograph: NAME.ini beside it, else camera_WxH.ini
 * there (*path set, g_free()), else (*path NULL) a nominal one: no
 * distortion, fx = fy = the longer side (a 53 deg field across it), the
 * principal point at the centre. */
static camera_intrinsics_t photo_camera(const char *dir, const char *stem, int w, int h, char **path)
{
    camera_intrinsics_t K = {.width = w, .height = h, .fx = fmax(w, h), .fy = fmax(w, h)};
    K.cx = 0.5 * (w - 1);
    K.cy = 0.5 * (h - 1);
    char *own = g_strdup_printf("%s/%s.ini", dir, stem), *sized = g_strdup_printf("%s/camera_%dx%d.ini", dir, w, h);
    *path = g_file_test(own, G_FILE_TEST_EXISTS) ? own : g_file_test(sized, G_FILE_TEST_EXISTS) ? sized : NULL;
    if (*path) {
        GError *err = NULL;
        hil_config_t *c = hil_config_load(*path, &err);
        ck_assert_msg(c != NULL, "%s", err ? err->message : "");
        ck_assert_int_eq(camera_intrinsics_load(c, &K, &err), 0);
        hil_config_destroy(c);
        ck_assert_msg(K.width == w && K.height == h, "%s: not %dx%d", *path, w, h);
    }
    if (*path != own)
        g_free(own);
    if (*path != sized)
        g_free(sized);
    return K;
}

/* The reference settings: the still's passes (camera/tagpose.h: decimate 1
 * and 2, refine_edges on and off, and for an image over 1.2 MP one at
 * round(sqrt(pixels / 1.2 MP)) >= 3, filled in below), apriltag_demo's
 * defaults (decimate 2, refine_edges 1, hamming 1) and AprilTag's own
 * test's (decimate 1, refine_edges 0, hamming 2), last. */
typedef struct ref_cfg {
    double d;
    int e, h;
} ref_cfg_t;
static int ref_cfgs(int w, int h, ref_cfg_t *r)
{
    int n = 0;
    r[n++] = (ref_cfg_t){1, 1, 2};
    r[n++] = (ref_cfg_t){2, 1, 2};
    r[n++] = (ref_cfg_t){2, 0, 2};
    double d = round(sqrt((double)w * h / (1280.0 * 960.0)));
    if (d >= 3)
        r[n++] = (ref_cfg_t){fmin(d, 8), 1, 2};
    r[n++] = (ref_cfg_t){2, 1, 1};
    r[n++] = (ref_cfg_t){1, 0, 2};
    return n;
}

/* Every .jpg (.jpeg, .png) of dir; counts added to *n_photos, *n_txt, *n_tags. */
static void check_photos(const char *dir, const char *tmp, int *n_photos, int *n_txt, int *n_tags)
{
    GDir *d = g_dir_open(dir, 0, NULL);
    ck_assert_msg(d != NULL, "%s: no such directory", dir);
    const char *name;
    while ((name = g_dir_read_name(d))) {
        if (!g_str_has_suffix(name, ".jpg") && !g_str_has_suffix(name, ".jpeg") && !g_str_has_suffix(name, ".png"))
            continue;
        (*n_photos)++;
        g_autofree char *path = g_build_filename(dir, name, NULL);
        uint8_t *img = NULL;
        int w, h;
        ck_assert_int_eq(camera_image_read(path, &img, &w, &h), 0);
        g_autofree char *stem = g_strndup(path, (size_t)(strrchr(path, '.') - path));
        g_autofree char *base = g_path_get_basename(stem);
        g_autofree char *cam = NULL;
        camera_intrinsics_t K = photo_camera(dir, base, w, h, &cam);
        camera_still_cfg_t sc = {.decimate = 0, .max_hamming = 2, .refine = 1};
        camera_still_t s;
        camera_still_detect(&sc, &K, img, &s);
        camera_still_pose(&K, NULL, 0.05, &s); /* a nominal edge: the RMS does not depend on it */

        /* every reference detection is a reported tag; every reported tag is one of them */
        int *hit = g_new0(int, s.n + 1);
        ref_det_t *txt_ref = NULL;
        int n_txt_ref = 0;
        ref_cfg_t kRefs[8];
        int n_refs = ref_cfgs(w, h, kRefs);
        for (int r = 0; r < n_refs; r++) {
            ref_det_t *ref;
            int nr = library_detect(img, w, h, kRefs[r].d, kRefs[r].e, kRefs[r].h, &ref);
            for (int i = 0; i < nr; i++) {
                double c[4][2];
                to_cv(ref[i].c, c);
                int k = match(&s, ref[i].id, c);
                ck_assert_msg(k >= 0,
                              "%s: the library (decimate %g, refine_edges %d, hamming %d) finds tag %d at "
                              "(%.1f, %.1f), hil-tagpose does not",
                              name, kRefs[r].d, kRefs[r].e, kRefs[r].h, ref[i].id, c[0][0], c[0][1]);
                hit[k] = 1;
            }
            if (r + 1 == n_refs) {
                txt_ref = ref; /* AprilTag's test's settings, for its .txt */
                n_txt_ref = nr;
            } else
                g_free(ref);
        }
        for (int i = 0; i < s.n; i++)
            ck_assert_msg(hit[i], "%s: tag %d at (%.1f, %.1f) reported, found by no reference setting", name,
                          s.det[i].id, s.det[i].c[0][0], s.det[i].c[0][1]);
        g_free(hit);

        /* AprilTag's expected detections: the library here gives them to 0.1 px, hil-tagpose reports them */
        g_autofree char *txt = g_strconcat(stem, ".txt", NULL);
        g_autofree char *text = NULL;
        if (g_file_get_contents(txt, &text, NULL, NULL)) {
            (*n_txt)++;
            char **lines = g_strsplit(text, "\n", -1);
            int n_lines = 0;
            for (char **l = lines; *l; l++) {
                ref_det_t e;
                if (sscanf(*l, "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &e.id, &e.c[0][0], &e.c[0][1],
                           &e.c[1][0], &e.c[1][1], &e.c[2][0], &e.c[2][1], &e.c[3][0], &e.c[3][1]) != 9)
                    continue;
                n_lines++;
                double best = 1e9;
                for (int i = 0; i < n_txt_ref; i++) {
                    double m = 0;
                    for (int j = 0; j < 4; j++)
                        m = fmax(m, fmax(fabs(txt_ref[i].c[j][0] - e.c[j][0]), fabs(txt_ref[i].c[j][1] - e.c[j][1])));
                    if (txt_ref[i].id == e.id)
                        best = fmin(best, m);
                }
                ck_assert_msg(best <= TXT_TOL_PX,
                              "%s: expected tag %d at (%.1f, %.1f): the library's nearest is %.3f px off", name, e.id,
                              e.c[0][0], e.c[0][1], best);
                double c[4][2];
                to_cv(e.c, c);
                ck_assert_msg(match(&s, e.id, c) >= 0, "%s: expected tag %d at (%.1f, %.1f) not reported", name, e.id,
                              c[0][0], c[0][1]);
            }
            ck_assert_int_eq(n_lines, n_txt_ref);
            g_strfreev(lines);
        }
        g_free(txt_ref);

        /* per-tag reprojection RMS within the corner-noise bound, when the
         * photograph has its camera: with the nominal one a wrong focal
         * length leaves an oblique tag's corners off any square's image
         * (up to 4.9 px seen on 10 MP photographs of an oblique grid): the
         * model's error, not the corners' */
        double rms_max = 0;
        for (int i = 0; i < s.n; i++) {
            ck_assert_msg(s.tag[i].have_pose, "%s: tag %d has no pose", name, s.det[i].id);
            ck_assert_msg(!cam || s.tag[i].pose.rms[0] <= RMS_CHI2 * SIGMA_PHOTO_PX, "%s: tag %d reprojection %.3f px",
                          name, s.det[i].id, s.tag[i].pose.rms[0]);
            rms_max = fmax(rms_max, s.tag[i].pose.rms[0]);
        }

        /* hil-tagpose itself: the same count, a pose per tag */
        g_autofree char *cam_arg = g_strdup_printf("--camera=%s", cam ? cam : "");
        pid_t p = cam ? tp_spawnl(tmp, "tp", "hil-tagpose", path, cam_arg, "--tag-size=0.05", "--json", NULL)
                      : tp_spawnl(tmp, "tp", "hil-tagpose", path, "--json", NULL);
        ck_assert_int_eq(tp_wait(p, 120000000, NULL), 0);
        g_autofree char *out = tp_read(tmp, "tp", "out");
        g_autofree char *want = g_strdup_printf("\"n_tags\": %d,", s.n);
        ck_assert_msg(strstr(out, want) != NULL, "%s: %s", name, out);
        int n_pose = 0;
        for (const char *q = out; (q = strstr(q, "\"reproj_px\"")); q++)
            n_pose++;
        ck_assert_int_eq(n_pose, cam ? s.n : 0);
        printf("%s (%dx%d): %d tags (the library's at apriltag_demo's defaults and AprilTag's test's: all among "
               "them), RMS max %.3f px (%s camera)\n",
               name, w, h, s.n, rms_max, cam ? "its" : "a nominal");
        fflush(stdout);
        *n_tags += s.n;
        camera_still_free(&s);
        free(img);
    }
    g_dir_close(d);
}

/* tests/data/stills, and the directories in $HIL_STILLS_PHOTOS (':'-separated):
 * photographs that cannot be shipped here can be checked the same way */
START_TEST(photographs_every_tag_the_library_finds)
{
    g_autofree char *dir = g_build_filename(tp_root(), "tests/data/stills", NULL);
    int n_photos = 0, n_tags = 0, n_txt = 0;
    char *tmp = tp_dir_new("hil-test-stills");
    check_photos(dir, tmp, &n_photos, &n_txt, &n_tags);
    ck_assert_int_ge(n_photos, 3);
    ck_assert_int_ge(n_txt, 3);
    ck_assert_int_ge(n_tags, 47);
    const char *more = getenv("HIL_STILLS_PHOTOS");
    char **dirs = g_strsplit(more ? more : "", ":", -1);
    for (char **x = dirs; *x; x++)
        if (**x)
            check_photos(*x, tmp, &n_photos, &n_txt, &n_tags);
    g_strfreev(dirs);
    tp_dir_remove(tmp);
}
END_TEST

/* ---- rendered stills ---------------------------------------------------------- */

typedef struct board {
    int nx, ny, ids[512];
    double s, pitch;          /* m: black square's edge, tag centre spacing */
    uint8_t pat[512][10][10]; /* the tags' 10 x 10 cells (white border included), 0 black 1 white */
} board_t;

/* Reflectance at (x, y) on the board (M: tags in z = 0, x right, y down). */
static double board_refl(const board_t *b, double x, double y)
{
    const double white = 0.85, black = 0.08, bg = 0.25;
    double hw = 0.5 * b->nx * b->pitch, hh = 0.5 * b->ny * b->pitch;
    if (fabs(x) > hw || fabs(y) > hh)
        return bg;
    int i = (int)floor((x + hw) / b->pitch), j = (int)floor((y + hh) / b->pitch);
    i = i < b->nx ? i : b->nx - 1;
    j = j < b->ny ? j : b->ny - 1;
    double cx = -hw + (i + 0.5) * b->pitch, cy = -hh + (j + 0.5) * b->pitch, cell = b->s / 8;
    int u = (int)floor((x - cx) / cell + 5), v = (int)floor((y - cy) / cell + 5);
    if (u < 0 || v < 0 || u > 9 || v > 9)
        return white;
    return b->pat[j * b->nx + i][v][u] ? white : black;
}

/* The board seen through K (no distortion) at T_CM: 3 x 3 samples a pixel
 * through the plane's homography, then shot and read noise (about 2 DN). */
static void render_board(const camera_intrinsics_t *K, const board_t *b, hil_xform_t T, uint8_t *img, uint64_t seed)
{
    /* pixel -> plane: the ray K^-1 (u, v, 1) from C, met with M's z = 0 */
    hil_mat3_t Rt = hil_m3_transpose(T.R);
    hil_vec3_t o = hil_m3_mul_v(Rt, hil_v3_scale(T.p, -1)); /* C's origin in M */
    rng_seed(seed);
    for (int v = 0; v < K->height; v++)
        for (int u = 0; u < K->width; u++) {
            double acc = 0;
            for (int sv = 0; sv < 3; sv++)
                for (int su = 0; su < 3; su++) {
                    double x = (u + (su - 1) / 3.0 - K->cx) / K->fx, y = (v + (sv - 1) / 3.0 - K->cy) / K->fy;
                    hil_vec3_t dM = hil_m3_mul_v(Rt, hil_v3(x, y, 1));
                    double t = -o.z / dM.z;
                    acc += t > 0 ? board_refl(b, o.x + t * dM.x, o.y + t * dM.y) : 0.25;
                }
            double dn = 255 * acc / 9 + 2.0 * (rnd() + rnd() + rnd()); /* ~N(0, 2 DN) */
            img[(size_t)v * K->width + u] = (uint8_t)fmin(255, fmax(0, round(dn)));
        }
}

START_TEST(rendered_stills_every_tag_found)
{
    static const struct {
        int w, h, nx, ny;
        double fill; /* of the image's width */
    } kCases[] = {
        {1280, 960, 8, 6, 0.7}, {2592, 1944, 20, 15, 0.35}, {3872, 2592, 10, 8, 0.7}, {3872, 2592, 24, 16, 0.4}};
    char *tmp = tp_dir_new("hil-test-stills-render");
    const char *keep = getenv("HIL_STILLS_DIR"); /* also write the renders there (PNG) */
    apriltag_family_t *tf = tag36h11_create();
    board_t *b = g_new0(board_t, 1);
    for (size_t c = 0; c < G_N_ELEMENTS(kCases); c++) {
        camera_intrinsics_t K = {.width = kCases[c].w, .height = kCases[c].h, .fx = 0.9 * kCases[c].w};
        K.fy = K.fx;
        K.cx = 0.5 * (K.width - 1);
        K.cy = 0.5 * (K.height - 1);
        rng_seed(1000 + c);
        b->nx = kCases[c].nx;
        b->ny = kCases[c].ny;
        b->s = 0.04;
        b->pitch = 0.06;
        /* distinct random ids */
        for (int i = 0; i < b->nx * b->ny; i++) {
            int id, dup;
            do {
                id = (int)((rnd() + 1) * 0.5 * tf->ncodes) % (int)tf->ncodes;
                dup = 0;
                for (int k = 0; k < i; k++)
                    dup = dup || b->ids[k] == id;
            } while (dup);
            b->ids[i] = id;
            image_u8_t *im = apriltag_to_image(tf, (uint32_t)id);
            for (int y = 0; y < 10; y++)
                for (int x = 0; x < 10; x++)
                    b->pat[i][y][x] = im->buf[y * im->stride + x] > 127;
            free(im->buf);
            free(im);
        }
        /* the board fills that much of the width, tilted up to 25 deg, rolled */
        double bw = b->nx * b->pitch, z = K.fx * bw / (kCases[c].fill * K.width);
        hil_vec3_t axis = hil_v3(rnd(), rnd(), 0);
        double tilt = (25 * M_PI / 180) * fabs(rnd()), n = hil_v3_norm(axis);
        hil_quat_t q = hil_quat_mul(hil_quat_exp(hil_v3_scale(axis, tilt / fmax(n, 1e-9))),
                                    hil_quat_exp(hil_v3(0, 0, 0.3 * rnd())));
        hil_xform_t T = hil_xform(hil_quat_to_mat3(q), hil_v3(0.02 * rnd(), 0.02 * rnd(), z));
        uint8_t *img = malloc((size_t)K.width * (size_t)K.height);
        render_board(&K, b, T, img, 77 + c);

        camera_still_cfg_t sc = {.decimate = 0, .max_hamming = 2, .refine = 1};
        camera_still_t s;
        camera_still_detect(&sc, &K, img, &s);
        camera_still_pose(&K, NULL, b->s, &s);
        int nt = b->nx * b->ny, found = 0;
        double rms_max = 0, rel_max = 0;
        for (int i = 0; i < nt; i++) {
            int k = -1;
            for (int j = 0; j < s.n; j++)
                if (s.det[j].id == b->ids[i])
                    k = j;
            ck_assert_msg(k >= 0, "%dx%d, %d tags: tag %d not found", K.width, K.height, nt, b->ids[i]);
            found++;
            /* its centre in C, against the pose's */
            double hw = 0.5 * b->nx * b->pitch, hh = 0.5 * b->ny * b->pitch;
            hil_vec3_t cM = hil_v3(-hw + (i % b->nx + 0.5) * b->pitch, -hh + (i / b->nx + 0.5) * b->pitch, 0);
            hil_vec3_t cC = hil_xform_apply(T, cM);
            ck_assert(s.tag[k].have_pose);
            /* the distance from the tag's apparent size: dZ / Z = dL / L, an edge's length L
             * off by sqrt(2) sigma from its two corners; 3 sigma */
            double e = hil_v3_norm(hil_v3_sub(s.tag[k].pose.T_CT[0].p, cC)) / hil_v3_norm(cC);
            double L = short_edge(s.det[k].c), bound = 3 * M_SQRT2 * SIGMA_RENDER_PX / L;
            ck_assert_msg(e < bound, "%dx%d: tag %d (%.0f px) position off by %.2f %% of its distance (bound %.2f %%)",
                          K.width, K.height, b->ids[i], L, 100 * e, 100 * bound);
            rel_max = fmax(rel_max, e / bound);
            ck_assert_msg(s.tag[k].pose.rms[0] <= RMS_CHI2 * SIGMA_RENDER_PX, "%dx%d: tag %d reprojection %.3f px",
                          K.width, K.height, b->ids[i], s.tag[k].pose.rms[0]);
            rms_max = fmax(rms_max, s.tag[k].pose.rms[0]);
        }
        ck_assert_int_eq(s.n, nt); /* no other tag, none twice */
        printf("%dx%d (%.1f MP), %d tags, tilt %.0f deg: %d found; RMS max %.3f px, position error "
               "at most %.2f of its bound; passes",
               K.width, K.height, K.width * K.height * 1e-6, nt, tilt * 180 / M_PI, found, rms_max, rel_max);
        for (int p = 0; p < s.n_pass; p++)
            printf(" d%g e%d %d", s.pass[p].decimate, s.pass[p].refine_edges, s.pass[p].found);
        printf("\n");
        g_autofree char *png = g_strdup_printf("%s/still_%dx%d_%d.png", keep ? keep : tmp, K.width, K.height, nt);
        if (keep || c == 2) {
            ck_assert_int_eq(camera_image_write(png, img, K.width, K.height), 0);
        }
        if (c == 2) {
            /* the case through hil-tagpose itself: 80 tags on 10 MP */
            pid_t p = tp_spawnl(tmp, "tp", "hil-tagpose", png, "--json", NULL);
            ck_assert_int_eq(tp_wait(p, 300000000, NULL), 0);
            g_autofree char *out = tp_read(tmp, "tp", "out");
            g_autofree char *want = g_strdup_printf("\"n_tags\": %d,", nt);
            ck_assert_msg(strstr(out, want) != NULL, "%.300s", out);
        }
        camera_still_free(&s);
        free(img);
    }
    g_free(b);
    tag36h11_destroy(tf);
    tp_dir_remove(tmp);
}
END_TEST

START_TEST(camera_file_read_as_hil_camera_reads_it)
{
    char *dir = tp_dir_new("hil-test-tagpose-cfg");
    g_autofree char *src = g_build_filename(tp_root(), "tests/data/stills/camera_799x533.ini", NULL);
    g_autofree char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char **parts = g_strsplit(text, "[pose]\n", 2);
    ck_assert_ptr_nonnull(parts[1]);
    g_autofree char *bad_text = g_strconcat(parts[0], "[pose]\nmax_reprojj = 1\n", parts[1], NULL);
    g_strfreev(parts);
    g_autofree char *bad = g_build_filename(dir, "bad.ini", NULL);
    ck_assert(g_file_set_contents(bad, bad_text, -1, NULL));
    g_autofree char *img = g_build_filename(tp_root(), "tests/data/stills/34139872896_defdb2f8d9_c.jpg", NULL);
    g_autofree char *arg = g_strdup_printf("--camera=%s", bad);
    pid_t p = tp_spawnl(dir, "bad", "hil-tagpose", img, arg, NULL);
    ck_assert_int_eq(tp_wait(p, 60000000, NULL), 2);
    g_autofree char *e = tp_read(dir, "bad", "err");
    /* one line naming the file, the line and the key */
    g_autofree char *want = g_strdup_printf("%s:", bad);
    ck_assert_msg(strstr(e, want) && strstr(e, "max_reprojj"), "%s", e);
    ck_assert_msg(strchr(e, '\n') == e + strlen(e) - 1, "not one line: %s", e);
    /* --help names the still's passes */
    p = tp_spawnl(dir, "help", "hil-tagpose", "--help", NULL);
    ck_assert_int_eq(tp_wait(p, 20000000, NULL), 0);
    g_autofree char *h = tp_read(dir, "help", "out");
    ck_assert_ptr_nonnull(strstr(h, "--tag-size"));
    ck_assert_ptr_nonnull(strstr(h, "the still's passes"));
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("tagpose");
    TCase *tc = tcase_create("stills");
    tcase_set_timeout(tc, 1200);
    tcase_add_test(tc, photographs_every_tag_the_library_finds);
    tcase_add_test(tc, rendered_stills_every_tag_found);
    tcase_add_test(tc, camera_file_read_as_hil_camera_reads_it);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
