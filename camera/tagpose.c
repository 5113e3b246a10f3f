/* hil-tagpose's work: a still read in full (camera/tagpose.h). */
#include "camera/tagpose.h"

#include <math.h>
#include <string.h>

#include "camera/camera_app.h"
#include "common/hil_config.h"

/* px: a refined corner farther than this from AprilTag's keeps AprilTag's (hil-camera's, camera/measure.c) */
#define REFINE_MAX_SHIFT 1.5
/* hil-camera's frame, where the decimated-pixel measurements were made (docs/CAMERA.md) */
#define FRAME_PX (1280.0 * 960.0)

static const char *kStatus[] = {"ok", "no_detection", "ambiguous", "rejected", "stale_input"};

int camera_still_passes(int width, int height, double decimate, camera_still_pass_t *p)
{
    int n = 0;
    if (decimate > 0) {
        p[n++] = (camera_still_pass_t){.decimate = decimate, .refine_edges = 1};
        return n;
    }
    /* full resolution (tags from 13 px) and the library's default (2) */
    for (int d = 1; d <= 2; d++)
        for (int e = 1; e >= 0; e--)
            p[n++] = (camera_still_pass_t){.decimate = d, .refine_edges = e};
    /* a big still brought to hil-camera's frame size, where its tags were measured */
    double dimg = round(sqrt((double)width * height / FRAME_PX));
    if (dimg >= 3)
        p[n++] = (camera_still_pass_t){.decimate = fmin(dimg, 8), .refine_edges = 1};
    return n;
}

static double min_edge(const camera_detection_t *d)
{
    double e = 1e30;
    for (int j = 0; j < 4; j++)
        e = fmin(e, hypot(d->c[(j + 1) % 4][0] - d->c[j][0], d->c[(j + 1) % 4][1] - d->c[j][1]));
    return e;
}

/* The same tag: its id, and the centres of the two quads within half the
 * shorter edge (two tags of one id cannot overlap so; a pass can return a
 * tag with a corner several px off, so corners are not compared). */
static int same_tag(const camera_detection_t *a, const camera_detection_t *b)
{
    if (a->id != b->id)
        return 0;
    double du = 0, dv = 0;
    for (int j = 0; j < 4; j++) {
        du += 0.25 * (a->c[j][0] - b->c[j][0]);
        dv += 0.25 * (a->c[j][1] - b->c[j][1]);
    }
    return hypot(du, dv) < 0.5 * fmin(min_edge(a), min_edge(b));
}

void camera_still_detect(const camera_still_cfg_t *cfg, const camera_intrinsics_t *K, const uint8_t *img,
                         camera_still_t *out)
{
    memset(out, 0, sizeof *out);
    out->n_pass = camera_still_passes(K->width, K->height, cfg->decimate, out->pass);
    camera_detector_cfg_t dc = {
        .quad_decimate = out->pass[0].decimate, .quad_sigma = 0, .refine_edges = 1, .max_hamming = cfg->max_hamming};
    camera_detector_t *det = camera_detector_create(&dc);
    GArray *all = g_array_new(FALSE, TRUE, sizeof(camera_detection_t));
    GArray *info = g_array_new(FALSE, TRUE, sizeof(camera_still_tag_t));
    for (int p = 0; p < out->n_pass; p++) {
        camera_still_pass_t *ps = &out->pass[p];
        camera_detector_set_decimate(det, ps->decimate);
        camera_detector_set_refine_edges(det, ps->refine_edges);
        camera_detection_t *d = NULL;
        ps->found = camera_detect_all(det, img, K->width, K->height, K->width, &d);
        int n0 = (int)all->len;
        for (int i = 0; i < ps->found; i++) {
            int dup = 0;
            for (int k = 0; k < n0 && !dup; k++)
                dup = same_tag(&g_array_index(all, camera_detection_t, k), &d[i]);
            if (dup)
                continue;
            camera_still_tag_t t = {.pass = p};
            memcpy(t.at, d[i].c, sizeof t.at);
            g_array_append_val(all, d[i]);
            g_array_append_val(info, t);
            ps->added++;
        }
        g_free(d);
    }
    camera_detector_destroy(det);
    out->n = (int)all->len;
    out->det = (camera_detection_t *)(void *)g_array_free(all, FALSE);
    out->tag = (camera_still_tag_t *)(void *)g_array_free(info, FALSE);
    if (cfg->refine)
        camera_refine_corners(K, img, K->width, out->det, out->n, REFINE_MAX_SHIFT);
    for (int i = 0; i < out->n; i++) {
        camera_detection_t probe = out->det[i];
        out->tag[i].cut = camera_gate_border(0, 0, K->width, K->height, &probe, 1, NULL) == 0;
    }
    camera_undistort_detections(K, out->det, out->n);
}

void camera_still_pose(const camera_intrinsics_t *K, const camera_bundle_t *b, double tag_size, camera_still_t *s)
{
    camera_pose_cfg_t pc = {.max_reproj_px = 1e9, .min_ambiguity = 1, .prior_max_angle = 0};
    camera_pose_t *tp = g_new0(camera_pose_t, 1);
    for (int i = 0; i < s->n; i++) {
        camera_still_tag_t *t = &s->tag[i];
        int k = b ? camera_bundle_find(b, s->det[i].id) : -1;
        t->size = k >= 0 ? b->tag[k].size : tag_size;
        t->have_pose = 0;
        if (!(t->size > 0))
            continue;
        /* the tag alone, in its own frame: the pose stage on a bundle of that tag */
        camera_bundle_t one = {.n = 1, .plate_w = 10, .plate_h = 10};
        one.tag[0] = (camera_tag_t){s->det[i].id, t->size, 0, 0};
        camera_pose_estimate(K, &one, &pc, &s->det[i], 1, NULL, tp);
        t->have_pose = tp->n_tag_poses == 1;
        if (t->have_pose)
            t->pose = tp->tag_pose[0];
    }
    g_free(tp);
}

void camera_still_free(camera_still_t *s)
{
    g_clear_pointer(&s->det, g_free);
    g_clear_pointer(&s->tag, g_free);
    s->n = 0;
}

/* ---- hil-tagpose ------------------------------------------------------------ */

static void print_xform(GString *o, hil_xform_t T, int json)
{
    hil_quat_t q = hil_mat3_to_quat(T.R);
    if (json) {
        /* rvec: the rotation vector (OpenCV's), angle times axis */
        double s = sqrt(q.x * q.x + q.y * q.y + q.z * q.z), a = 2 * atan2(s, q.w), f = s > 0 ? a / s : 2;
        g_string_append_printf(
            o, "{\"t\": [%.6f, %.6f, %.6f], \"q\": [%.8f, %.8f, %.8f, %.8f], \"rvec\": [%.8f, %.8f, %.8f]}", T.p.x,
            T.p.y, T.p.z, q.w, q.x, q.y, q.z, f * q.x, f * q.y, f * q.z);
    } else
        g_string_append_printf(o, "t %.6f %.6f %.6f m  q %.8f %.8f %.8f %.8f", T.p.x, T.p.y, T.p.z, q.w, q.x, q.y, q.z);
}

/* --camera read as hil-camera reads it (every key checked) into K (which
 * must be w x h) and pc; --bundle into b. 0 or -1 with *err. */
static int load_camera(const camera_tagpose_opts_t *o, int w, int h, camera_intrinsics_t *K, camera_pose_cfg_t *pc,
                       camera_bundle_t *b, GError **err)
{
    camera_app_t *a = g_new0(camera_app_t, 1);
    int rc = camera_app_config_read(o->camera_path, a, err);
    *K = a->K;
    *pc = a->pose_cfg;
    g_free(a);
    if (rc != 0)
        return -1;
    if (K->width != w || K->height != h) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: [camera] is %dx%d, the image %dx%d",
                    o->camera_path, K->width, K->height, w, h);
        return -1;
    }
    if (o->bundle_path) {
        hil_config_t *c = hil_config_load(o->bundle_path, err);
        rc = !c || camera_bundle_load(c, b, err) != 0 || hil_config_finish(c, err) != 0;
        hil_config_destroy(c);
    }
    return rc ? -1 : 0;
}

/* Why a tag has no pose. */
static const char *no_pose(const camera_tagpose_opts_t *o, const camera_still_tag_t *t)
{
    if (!o->camera_path)
        return "no --camera";
    if (!(t->size > 0))
        return "no size: not in --bundle, no --tag-size";
    return "IPPE found none";
}

static void print_tag(GString *o, const camera_tagpose_opts_t *op, const camera_still_t *s, int i, int first)
{
    const camera_detection_t *d = &s->det[i];
    const camera_still_tag_t *t = &s->tag[i];
    const camera_still_pass_t *p = &s->pass[t->pass];
    if (op->json) {
        g_string_append_printf(o,
                               "%s{\"id\": %d, \"hamming\": %d, \"margin\": %.2f, \"cut_by_border\": %s, "
                               "\"pass\": {\"decimate\": %g, \"refine_edges\": %d}, \"corners\": [",
                               first ? "" : ", ", d->id, d->hamming, d->margin, t->cut ? "true" : "false", p->decimate,
                               p->refine_edges);
        for (int j = 0; j < 4; j++)
            g_string_append_printf(o, "%s[%.4f, %.4f]", j ? ", " : "", d->c[j][0], d->c[j][1]);
        g_string_append(o, "], \"apriltag_corners\": [");
        for (int j = 0; j < 4; j++)
            g_string_append_printf(o, "%s[%.4f, %.4f]", j ? ", " : "", t->at[j][0], t->at[j][1]);
        g_string_append(o, "]");
        if (t->have_pose) {
            g_string_append_printf(o, ", \"size_m\": %.6f", t->size);
            for (int k = 0; k < 2; k++) {
                g_string_append_printf(o, ", \"pose%s\": ", k ? "2" : "");
                print_xform(o, t->pose.T_CT[k], 1);
                g_string_append_printf(o, ", \"reproj%s_px\": %.4f", k ? "2" : "", t->pose.rms[k]);
            }
        } else
            g_string_append_printf(o, ", \"pose\": null, \"no_pose\": \"%s\"", no_pose(op, t));
        g_string_append(o, "}");
        return;
    }
    g_string_append_printf(o, "tag %d margin %.2f hamming %d", d->id, d->margin, d->hamming);
    if (t->have_pose) {
        g_string_append_printf(o, " reproj %.4f px  ", t->pose.rms[0]);
        print_xform(o, t->pose.T_CT[0], 0);
        g_string_append_printf(o, "  (second solution %.4f px)", t->pose.rms[1]);
    } else
        g_string_append_printf(o, " no pose (%s)", no_pose(op, t));
    if (t->cut)
        g_string_append(o, " cut by the image border");
    g_string_append_printf(o, "\n  corners (%.4f, %.4f) (%.4f, %.4f) (%.4f, %.4f) (%.4f, %.4f)  pass d%g e%d\n",
                           d->c[0][0], d->c[0][1], d->c[1][0], d->c[1][1], d->c[2][0], d->c[2][1], d->c[3][0],
                           d->c[3][1], p->decimate, p->refine_edges);
}

static void print_bundle(GString *o, int st, const camera_pose_t *bp, int json)
{
    if (json) {
        g_string_append_printf(o, ", \"bundle\": {\"status\": \"%s\", \"n_tags\": %d", kStatus[st], bp->n_tags);
        if (st != CAMERA_NO_DETECTION) {
            g_string_append(o, ", \"pose\": ");
            print_xform(o, bp->T_CM, 1);
            g_string_append_printf(o, ", \"reproj_px\": %.4f, \"ambiguity\": %.2f", bp->reproj_rms_px, bp->ambiguity);
        }
        g_string_append(o, "}");
        return;
    }
    g_string_append_printf(o, "bundle: %s, %d tag(s)", kStatus[st], bp->n_tags);
    if (st != CAMERA_NO_DETECTION) {
        g_string_append(o, ", M in camera: ");
        print_xform(o, bp->T_CM, 0);
        g_string_append_printf(o, "  reproj %.4f px  ambiguity %.2f", bp->reproj_rms_px, bp->ambiguity);
    }
    g_string_append(o, "\n");
}

/* The bundle's pose from its tags that are not cut by the border (hil-camera's gate). */
static int bundle_pose(const camera_intrinsics_t *K, const camera_bundle_t *b, const camera_pose_cfg_t *pc,
                       const camera_still_t *s, camera_pose_t *bp)
{
    g_autofree camera_detection_t *d = g_new0(camera_detection_t, CAMERA_MAX_DETECTIONS);
    int n = 0;
    for (int i = 0; i < s->n && n < CAMERA_MAX_DETECTIONS; i++)
        if (!s->tag[i].cut && camera_bundle_find(b, s->det[i].id) >= 0)
            d[n++] = s->det[i];
    return camera_pose_estimate(K, b, pc, d, n, NULL, bp);
}

int camera_tagpose_run(const camera_tagpose_opts_t *o, const char *path, FILE *out, GError **err)
{
    if (!(o->decimate == 0 || (o->decimate >= 1 && o->decimate <= 8)) || o->max_hamming < 0 || o->max_hamming > 2 ||
        !(o->tag_size >= 0) || !(o->min_margin >= 0) || (o->bundle_path && !o->camera_path)) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                    "expected --decimate 0 (the still's passes) or in 1..8, --max-hamming 0..2, --tag-size and "
                    "--min-margin >= 0, and --bundle only with --camera");
        return -1;
    }
    g_autofree uint8_t *img = NULL;
    int w = 0, h = 0;
    /* the size from the header first: what no pose could come from, or what
     * would not fit in memory, is refused before it is decoded */
    if (camera_image_size(path, &w, &h) != 0) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED,
                    "%s: cannot read the image's size from its header (PNG or JPEG expected)", path);
        return -1;
    }
    if (w < CAMERA_IMAGE_MIN_SIDE || h < CAMERA_IMAGE_MIN_SIDE) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED,
                    "%s: the image is %dx%d px, below %dx%d: too small for one tag (10 cells at 1 px a cell)", path, w,
                    h, CAMERA_IMAGE_MIN_SIDE, CAMERA_IMAGE_MIN_SIDE);
        return -1;
    }
    if ((double)w * h > CAMERA_IMAGE_MAX_PX) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED,
                    "%s: the image is %dx%d px (%.0f MP), above the %d MP a still is decoded at (memory: "
                    "docs/CAMERA.md); scale it down",
                    path, w, h, (double)w * h * 1e-6, CAMERA_IMAGE_MAX_PX / 1000000);
        return -1;
    }
    if (camera_image_read(path, &img, &w, &h) != 0) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED, "%s: cannot read the image", path);
        return -1;
    }
    /* without --camera: a distortion-free camera for the refinement (no pose is printed) */
    camera_intrinsics_t K = {.width = w, .height = h, .fx = 1000, .fy = 1000, .cx = 0.5 * (w - 1), .cy = 0.5 * (h - 1)};
    camera_bundle_t bundle = {0};
    camera_pose_cfg_t pc = {0};
    if (o->camera_path && load_camera(o, w, h, &K, &pc, &bundle, err) != 0)
        return -1;

    camera_still_cfg_t sc = {.decimate = o->decimate, .max_hamming = o->max_hamming, .refine = o->refine};
    camera_still_t s;
    camera_still_detect(&sc, &K, img, &s);
    if (o->camera_path)
        camera_still_pose(&K, o->bundle_path ? &bundle : NULL, o->tag_size, &s);
    int below = 0, ids = 0;
    for (int i = 0; i < s.n; i++) {
        int seen = 0;
        for (int k = 0; k < i && !seen; k++)
            seen = s.det[k].id == s.det[i].id;
        ids += !seen;
        below += s.det[i].margin < o->min_margin;
    }
    int shown = s.n - below;

    GString *str = g_string_new("");
    if (o->json) {
        g_autofree gchar *esc = g_strescape(path, NULL);
        g_string_append_printf(str,
                               "{\"image\": \"%s\", \"width\": %d, \"height\": %d, \"n_tags\": %d, \"n_ids\": %d, "
                               "\"below_min_margin\": %d, \"passes\": [",
                               esc, w, h, s.n, ids, below);
        for (int p = 0; p < s.n_pass; p++)
            g_string_append_printf(str, "%s{\"decimate\": %g, \"refine_edges\": %d, \"found\": %d, \"new\": %d}",
                                   p ? ", " : "", s.pass[p].decimate, s.pass[p].refine_edges, s.pass[p].found,
                                   s.pass[p].added);
        g_string_append(str, "], \"tags\": [");
    } else {
        g_string_append_printf(str, "%s: %dx%d, %d tag(s), %d id(s)", path, w, h, s.n, ids);
        if (below)
            g_string_append_printf(str, "; %d below --min-margin %g not shown", below, o->min_margin);
        g_string_append(str, "\npasses (quad_decimate, refine_edges: found, new):");
        for (int p = 0; p < s.n_pass; p++)
            g_string_append_printf(str, "%s d%g e%d: %d, %d", p ? ";" : "", s.pass[p].decimate, s.pass[p].refine_edges,
                                   s.pass[p].found, s.pass[p].added);
        g_string_append(str, "\n");
    }
    for (int i = 0, k = 0; i < s.n; i++)
        if (!(s.det[i].margin < o->min_margin))
            print_tag(str, o, &s, i, k++ == 0);
    if (o->json)
        g_string_append(str, "]");
    if (o->bundle_path) {
        camera_pose_t *bp = g_new0(camera_pose_t, 1);
        print_bundle(str, bundle_pose(&K, &bundle, &pc, &s, bp), bp, o->json);
        g_free(bp);
    }
    if (o->json)
        g_string_append(str, "}\n");
    else
        g_string_append_printf(str, "%d tag(s) shown of %d found\n", shown, s.n);
    fputs(str->str, out);
    g_string_free(str, TRUE);
    camera_still_free(&s);
    return 0;
}
