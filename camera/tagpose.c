/* hil-tagpose's work (camera/tagpose.h). */
#include "camera/tagpose.h"

#include "camera/camera.h"
#include "common/hil_config.h"

static const char *kStatus[] = {"ok", "no_detection", "ambiguous", "rejected", "stale_input"};

static void print_xform(GString *o, hil_xform_t T, int json)
{
    hil_quat_t q = hil_mat3_to_quat(T.R);
    if (json)
        g_string_append_printf(o, "{\"p\": [%.6f, %.6f, %.6f], \"q\": [%.8f, %.8f, %.8f, %.8f]}", T.p.x, T.p.y, T.p.z,
                               q.w, q.x, q.y, q.z);
    else
        g_string_append_printf(o, "p %.6f %.6f %.6f m  q %.8f %.8f %.8f %.8f", T.p.x, T.p.y, T.p.z, q.w, q.x, q.y, q.z);
}

/* --camera's [camera] into K (which must be w x h), its [pose] (else the
 * shipped camera's) into pc, and --bundle into b. 0 or -1 with *err. */
static int load_camera(const camera_tagpose_opts_t *o, int w, int h, camera_intrinsics_t *K, camera_pose_cfg_t *pc,
                       camera_bundle_t *b, GError **err)
{
    hil_config_t *c = hil_config_load(o->camera_path, err);
    int rc = !c || camera_intrinsics_load(c, K, err) != 0;
    /* the pose gates of hil-camera: the file's [pose], else the shipped camera's */
    if (!rc && !hil_config_has_group(c, "pose")) {
        hil_config_destroy(c);
        c = hil_config_load("config/camera/camera.ini", err);
        rc = !c;
    }
    rc = rc || camera_pose_cfg_load(c, pc, err) != 0;
    hil_config_destroy(c);
    if (!rc && (K->width != w || K->height != h)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: [camera] is %dx%d, the image %dx%d",
                    o->camera_path, K->width, K->height, w, h);
        return -1;
    }
    if (!rc && o->bundle_path) {
        c = hil_config_load(o->bundle_path, err);
        rc = !c || camera_bundle_load(c, b, err) != 0 || hil_config_finish(c, err) != 0;
        hil_config_destroy(c);
    }
    return rc ? -1 : 0;
}

/* One detection, and its tag's two poses (have_pose) in the tag's own frame. */
static void print_tag(GString *o, const camera_detection_t *d, int have_pose, const camera_tag_pose_t *tp, int json,
                      int first)
{
    if (json) {
        g_string_append_printf(o, "%s{\"id\": %d, \"hamming\": %d, \"margin\": %.2f, \"corners\": [", first ? "" : ", ",
                               d->id, d->hamming, d->margin);
        for (int j = 0; j < 4; j++)
            g_string_append_printf(o, "%s[%.4f, %.4f]", j ? ", " : "", d->c[j][0], d->c[j][1]);
        g_string_append(o, "]");
        for (int s = 0; have_pose && s < 2; s++) {
            g_string_append_printf(o, ", \"pose%d\": ", s + 1);
            print_xform(o, tp->T_CT[s], 1);
            g_string_append_printf(o, ", \"reproj%d_px\": %.4f", s + 1, tp->rms[s]);
        }
        g_string_append(o, "}");
        return;
    }
    g_string_append_printf(o, "tag %d hamming %d margin %.2f corners", d->id, d->hamming, d->margin);
    for (int j = 0; j < 4; j++)
        g_string_append_printf(o, " (%.4f, %.4f)", d->c[j][0], d->c[j][1]);
    g_string_append(o, "\n");
    for (int s = 0; have_pose && s < 2; s++) {
        g_string_append_printf(o, "  pose %d (tag in camera): ", s + 1);
        print_xform(o, tp->T_CT[s], 0);
        g_string_append_printf(o, "  reproj %.4f px\n", tp->rms[s]);
    }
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

int camera_tagpose_run(const camera_tagpose_opts_t *o, const char *path, FILE *out, GError **err)
{
    if (!(o->decimate >= 1 && o->decimate <= 8) || o->max_hamming < 0 || o->max_hamming > 2 || o->tag_size < 0 ||
        (o->bundle_path && !o->camera_path) || (o->tag_size > 0 && o->bundle_path)) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                    "expected --decimate in 1..8, --max-hamming 0..2, --bundle only with --camera, and --bundle or "
                    "--tag-size, not both");
        return -1;
    }
    g_autofree uint8_t *img = NULL;
    int w = 0, h = 0;
    if (camera_image_read(path, &img, &w, &h) != 0) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED, "%s: cannot read the image", path);
        return -1;
    }
    camera_intrinsics_t K = {.width = w, .height = h, .fx = 1000, .fy = 1000, .cx = 0.5 * (w - 1), .cy = 0.5 * (h - 1)};
    camera_bundle_t bundle = {0}; /* without --bundle: empty, the pipeline's pose finds no bundle tag */
    camera_pose_cfg_t pc = {0};
    if (o->camera_path && load_camera(o, w, h, &K, &pc, &bundle, err) != 0)
        return -1;

    /* the camera's pipeline: detect, refine, border gate, undistort, bundle pose */
    camera_detector_cfg_t dc = {.quad_decimate = o->decimate,
                                .quad_sigma = 0,
                                .refine_edges = 1,
                                .max_hamming = o->max_hamming,
                                .min_margin = o->min_margin,
                                .refine_corners = o->refine};
    camera_measurer_t m = {
        .K = &K, .bundle = &bundle, .det_cfg = &dc, .pose_cfg = &pc, .det = camera_detector_create(&dc), .roi = 0};
    g_autofree camera_detection_t *d = g_new0(camera_detection_t, CAMERA_MAX_DETECTIONS);
    int n = 0;
    camera_pose_t bp;
    int st = camera_measure(&m, img, NULL, d, &n, NULL, &bp);
    camera_detector_destroy(m.det);

    GString *s = g_string_new(o->json ? "{\"image\": \"" : "");
    if (o->json)
        g_string_append_printf(s, "%s\", \"width\": %d, \"height\": %d, \"tags\": [", path, w, h);
    else
        g_string_append_printf(s, "%s: %dx%d, %d tag(s)\n", path, w, h, n);
    for (int i = 0; i < n; i++) {
        /* each tag alone, in its own frame: the pose stage on a bundle of that tag */
        camera_pose_t tp;
        int have_pose = 0, t = camera_bundle_find(&bundle, d[i].id);
        if (o->camera_path && (o->tag_size > 0 || t >= 0)) {
            camera_bundle_t one = {.n = 1, .plate_w = 10, .plate_h = 10};
            one.tag[0] = o->tag_size > 0 ? (camera_tag_t){d[i].id, o->tag_size, 0, 0} : bundle.tag[t];
            one.tag[0].x = one.tag[0].y = 0;
            camera_pose_estimate(&K, &one, &pc, &d[i], 1, NULL, &tp);
            have_pose = tp.n_tag_poses == 1;
        }
        print_tag(s, &d[i], have_pose, &tp.tag_pose[0], o->json, i == 0);
    }
    if (o->json)
        g_string_append(s, "]");
    if (o->camera_path && o->bundle_path)
        print_bundle(s, st, &bp, o->json);
    if (o->json)
        g_string_append(s, "}\n");
    fputs(s->str, out);
    g_string_free(s, TRUE);
    return 0;
}
