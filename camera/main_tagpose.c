/* hil-tagpose: hil-camera's detection and pose pipeline on one image file
 * (PNG, JPEG, anything OpenCV's imread reads), so that a lab can run it on
 * its real camera's pictures (camera/tagpose.h). Prints per detected
 * tag36h11 tag its id, the four corners in OpenCV's pixel convention,
 * hamming distance and decision margin; with --camera, the pose of each
 * tag of --bundle (both IPPE solutions) or of each tag of --tag-size, and
 * the bundle pose with its reprojection RMS. Exit: 0 when the image was
 * read (tags found or not); 2 on a bad command line, config or an
 * unreadable image. */
#include <stdio.h>

#include "camera/tagpose.h"
#include "common/hil_cli.h"

int main(int argc, char **argv)
{
    g_autofree gchar *cam_path = NULL, *bundle_path = NULL;
    gboolean json = FALSE, no_refine = FALSE;
    camera_tagpose_opts_t o = {.decimate = 1, .min_margin = 20, .max_hamming = 1};
    GOptionEntry entries[] = {
        {"camera", 'c', 0, G_OPTION_ARG_FILENAME, &cam_path,
         "Camera model: the [camera] group of a camera config (config/camera/camera.ini), and its [pose] gates "
         "if it has them (else those of config/camera/camera.ini, hil-camera's)",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &bundle_path, "Tag bundle (config/camera/bundle.ini layout)", "FILE"},
        {"tag-size", 't', 0, G_OPTION_ARG_DOUBLE, &o.tag_size,
         "Without --bundle: edge of every tag's black square, m (tag poses only)", "M"},
        {"json", 'j', 0, G_OPTION_ARG_NONE, &json, "Print one JSON object", NULL},
        {"decimate", 'd', 0, G_OPTION_ARG_DOUBLE, &o.decimate, "AprilTag quad_decimate (default 1: stills, small tags)",
         "F"},
        {"min-margin", 'm', 0, G_OPTION_ARG_DOUBLE, &o.min_margin, "Drop detections below this margin (default 20)",
         "X"},
        {"max-hamming", 0, 0, G_OPTION_ARG_INT, &o.max_hamming, "Corrected bits allowed, 0..2 (default 1)", "N"},
        {"no-refine", 0, 0, G_OPTION_ARG_NONE, &no_refine, "AprilTag's corners, without the sub-pixel edge refinement",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-tagpose",
        .parameter = "IMAGE - AprilTag tag36h11 detection and pose on an image file",
        .summary = "The pipeline of hil-camera (docs/CAMERA.md) on one PNG or JPEG.\n"
                   "Exit: 0 when the image was read; 2 on a bad command line, config or image.",
        .entries = entries,
        .max_positional = 1,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    if (argc != 2) {
        fprintf(stderr, "hil-tagpose: expected one IMAGE (see --help)\n");
        return 2;
    }
    o.camera_path = cam_path;
    o.bundle_path = bundle_path;
    o.refine = !no_refine;
    o.json = json;
    g_autoptr(GError) err = NULL;
    if (camera_tagpose_run(&o, argv[1], stdout, &err) != 0) {
        fprintf(stderr, "hil-tagpose: %s\n", err->message);
        return 2;
    }
    return 0;
}
