/* hil-tagpose: hil-camera's detection and pose pipeline on one image file
 * (PNG, JPEG, anything OpenCV's imread reads), so that a lab can run it on
 * its real camera's pictures. Prints per detected tag36h11 tag its id, the
 * four corners in OpenCV's pixel convention, hamming distance and decision
 * margin; with --camera, the pose of each tag of --bundle (both IPPE
 * solutions) or of each tag of --tag-size, and the bundle pose with its
 * reprojection RMS. Exit: 0 when the image was read (tags found or not);
 * 2 on a bad command line, config or an unreadable image. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
        g_string_append_printf(o, "p %.6f %.6f %.6f m  q %.8f %.8f %.8f %.8f", T.p.x, T.p.y, T.p.z, q.w, q.x, q.y,
                               q.z);
}

int main(int argc, char **argv)
{
    g_autofree gchar *cam_path = NULL, *bundle_path = NULL;
    gboolean json = FALSE, no_refine = FALSE;
    double decimate = 1, tag_size = 0, min_margin = 20;
    gint max_hamming = 1;
    GOptionEntry entries[] = {
        {"camera", 'c', 0, G_OPTION_ARG_FILENAME, &cam_path,
         "Camera model: the [camera] group of a camera config (config/camera/camera.ini), and its [pose] gates "
         "if it has them (else those of config/camera/camera.ini, hil-camera's)",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &bundle_path, "Tag bundle (config/camera/bundle.ini layout)",
         "FILE"},
        {"tag-size", 't', 0, G_OPTION_ARG_DOUBLE, &tag_size,
         "Without --bundle: edge of every tag's black square, m (tag poses only)", "M"},
        {"json", 'j', 0, G_OPTION_ARG_NONE, &json, "Print one JSON object", NULL},
        {"decimate", 'd', 0, G_OPTION_ARG_DOUBLE, &decimate,
         "AprilTag quad_decimate (default 1: stills, small tags)", "F"},
        {"min-margin", 'm', 0, G_OPTION_ARG_DOUBLE, &min_margin, "Drop detections below this margin (default 20)",
         "X"},
        {"max-hamming", 0, 0, G_OPTION_ARG_INT, &max_hamming, "Corrected bits allowed, 0..2 (default 1)", "N"},
        {"no-refine", 0, 0, G_OPTION_ARG_NONE, &no_refine, "AprilTag's corners, without the sub-pixel edge refinement",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    GOptionContext *ctx = g_option_context_new("IMAGE - AprilTag tag36h11 detection and pose on an image file");
    g_option_context_set_summary(ctx, "The pipeline of hil-camera (docs/CAMERA.md) on one PNG or JPEG.\n"
                                      "Exit: 0 when the image was read; 2 on a bad command line, config or image.");
    g_option_context_add_main_entries(ctx, entries, NULL);
    GError *err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err)) {
        fprintf(stderr, "hil-tagpose: %s\n", err->message);
        g_error_free(err);
        g_option_context_free(ctx);
        return 2;
    }
    g_option_context_free(ctx);
    if (argc != 2) {
        fprintf(stderr, "hil-tagpose: expected one IMAGE (see --help)\n");
        return 2;
    }
    if (!(decimate >= 1 && decimate <= 8) || max_hamming < 0 || max_hamming > 2 || tag_size < 0 ||
        (bundle_path && !cam_path) || (tag_size > 0 && bundle_path)) {
        fprintf(stderr, "hil-tagpose: expected --decimate in 1..8, --max-hamming 0..2, --bundle only with "
                        "--camera, and --bundle or --tag-size, not both\n");
        return 2;
    }
    uint8_t *img = NULL;
    int w = 0, h = 0;
    if (camera_image_read(argv[1], &img, &w, &h) != 0) {
        fprintf(stderr, "hil-tagpose: %s: cannot read the image\n", argv[1]);
        return 2;
    }
    camera_intrinsics_t K = {.width = w, .height = h, .fx = 1000, .fy = 1000, .cx = 0.5 * (w - 1), .cy = 0.5 * (h - 1)};
    camera_bundle_t bundle = {0};
    camera_pose_cfg_t pc = {0};
    if (cam_path) {
        hil_config_t *c = hil_config_load(cam_path, &err);
        int rc = !c || camera_intrinsics_load(c, &K, &err) != 0;
        /* the pose gates of hil-camera: the file's [pose], else the shipped camera's */
        if (!rc && !hil_config_has_group(c, "pose")) {
            hil_config_destroy(c);
            c = hil_config_load("config/camera/camera.ini", &err);
            rc = !c;
        }
        rc = rc || camera_pose_cfg_load(c, &pc, &err) != 0;
        hil_config_destroy(c);
        if (!rc && (K.width != w || K.height != h)) {
            fprintf(stderr, "hil-tagpose: %s: [camera] is %dx%d, the image %dx%d\n", cam_path, K.width, K.height, w, h);
            g_free(img);
            return 2;
        }
        if (!rc && bundle_path) {
            c = hil_config_load(bundle_path, &err);
            rc = !c || camera_bundle_load(c, &bundle, &err) != 0 || hil_config_finish(c, &err) != 0;
            hil_config_destroy(c);
        }
        if (rc) {
            fprintf(stderr, "hil-tagpose: %s\n", err->message);
            g_error_free(err);
            g_free(img);
            return 2;
        }
    }
    camera_detector_cfg_t dc = {.quad_decimate = decimate, .quad_sigma = 0, .refine_edges = 1,
                                .max_hamming = max_hamming, .min_margin = min_margin, .refine_corners = !no_refine};
    camera_detector_t *det = camera_detector_create(&dc);
    camera_detection_t *d = g_new0(camera_detection_t, CAMERA_MAX_DETECTIONS);
    int n = camera_detect(det, img, w, h, w, d, CAMERA_MAX_DETECTIONS, NULL);
    if (dc.refine_corners)
        camera_refine_corners(&K, img, w, d, n, 1.5);
    /* tags cut by the border are not reported: their corners are not the tag's */
    n = camera_gate_border(0, 0, w, h, d, n, NULL);
    camera_undistort_detections(&K, d, n);

    GString *o = g_string_new(json ? "{\"image\": \"" : "");
    if (json)
        g_string_append_printf(o, "%s\", \"width\": %d, \"height\": %d, \"tags\": [", argv[1], w, h);
    else
        g_string_append_printf(o, "%s: %dx%d, %d tag(s)\n", argv[1], w, h, n);
    for (int i = 0; i < n; i++) {
        camera_pose_t tp;
        int have_pose = 0;
        if (cam_path && (tag_size > 0 || camera_bundle_find(&bundle, d[i].id) >= 0)) {
            camera_bundle_t one = {.n = 1, .plate_w = 10, .plate_h = 10};
            one.tag[0] = tag_size > 0 ? (camera_tag_t){d[i].id, tag_size, 0, 0} : bundle.tag[camera_bundle_find(&bundle, d[i].id)];
            one.tag[0].x = one.tag[0].y = 0; /* the tag's own frame */
            camera_pose_estimate(&K, &one, &pc, &d[i], 1, NULL, &tp);
            have_pose = tp.n_tag_poses == 1;
        }
        if (json) {
            g_string_append_printf(o, "%s{\"id\": %d, \"hamming\": %d, \"margin\": %.2f, \"corners\": [", i ? ", " : "",
                                   d[i].id, d[i].hamming, d[i].margin);
            for (int j = 0; j < 4; j++)
                g_string_append_printf(o, "%s[%.4f, %.4f]", j ? ", " : "", d[i].c[j][0], d[i].c[j][1]);
            g_string_append(o, "]");
            if (have_pose) {
                for (int s = 0; s < 2; s++) {
                    g_string_append_printf(o, ", \"pose%d\": ", s + 1);
                    print_xform(o, tp.tag_pose[0].T_CT[s], 1);
                    g_string_append_printf(o, ", \"reproj%d_px\": %.4f", s + 1, tp.tag_pose[0].rms[s]);
                }
            }
            g_string_append(o, "}");
        } else {
            g_string_append_printf(o, "tag %d hamming %d margin %.2f corners", d[i].id, d[i].hamming, d[i].margin);
            for (int j = 0; j < 4; j++)
                g_string_append_printf(o, " (%.4f, %.4f)", d[i].c[j][0], d[i].c[j][1]);
            g_string_append(o, "\n");
            for (int s = 0; have_pose && s < 2; s++) {
                g_string_append_printf(o, "  pose %d (tag in camera): ", s + 1);
                print_xform(o, tp.tag_pose[0].T_CT[s], 0);
                g_string_append_printf(o, "  reproj %.4f px\n", tp.tag_pose[0].rms[s]);
            }
        }
    }
    if (json)
        g_string_append(o, "]");
    if (cam_path && bundle_path) {
        camera_pose_t bp;
        int st = camera_pose_estimate(&K, &bundle, &pc, d, n, NULL, &bp);
        if (json) {
            g_string_append_printf(o, ", \"bundle\": {\"status\": \"%s\", \"n_tags\": %d", kStatus[st], bp.n_tags);
            if (st != CAMERA_NO_DETECTION) {
                g_string_append(o, ", \"pose\": ");
                print_xform(o, bp.T_CM, 1);
                g_string_append_printf(o, ", \"reproj_px\": %.4f, \"ambiguity\": %.2f", bp.reproj_rms_px, bp.ambiguity);
            }
            g_string_append(o, "}");
        } else {
            g_string_append_printf(o, "bundle: %s, %d tag(s)", kStatus[st], bp.n_tags);
            if (st != CAMERA_NO_DETECTION) {
                g_string_append(o, ", M in camera: ");
                print_xform(o, bp.T_CM, 0);
                g_string_append_printf(o, "  reproj %.4f px  ambiguity %.2f", bp.reproj_rms_px, bp.ambiguity);
            }
            g_string_append(o, "\n");
        }
    }
    if (json)
        g_string_append(o, "}\n");
    fputs(o->str, stdout);
    g_string_free(o, TRUE);
    g_free(d);
    camera_detector_destroy(det);
    g_free(img);
    return 0;
}
