/* hil-tagpose: every AprilTag tag36h11 tag of a still image file (PNG,
 * JPEG, anything OpenCV's imread reads), with hil-camera's refinement and
 * pose stages, so that a lab can run it on its real camera's pictures
 * (camera/tagpose.h: the passes, no region of interest). Prints the count,
 * and per tag its id, decision margin, hamming distance and corners; with
 * --camera and a size (--bundle, --tag-size) its pose and reprojection
 * RMS; with --bundle the bundle pose. Exit: 0 when the image was read
 * (tags found or not); 2 on a bad command line, config or image. */
#include <stdio.h>

#include "camera/tagpose.h"
#include "common/hil_cli.h"

int main(int argc, char **argv)
{
    g_autofree gchar *cam_path = NULL, *bundle_path = NULL;
    gboolean json = FALSE, no_refine = FALSE;
    camera_tagpose_opts_t o = {.decimate = 0, .min_margin = 0, .max_hamming = 2};
    GOptionEntry entries[] = {
        {"camera", 'c', 0, G_OPTION_ARG_FILENAME, &cam_path,
         "Camera config, read and checked as hil-camera reads it (config/camera/camera.ini layout, every group); "
         "its [camera] must be the image's size, its [pose] gates the bundle pose",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &bundle_path,
         "Tag bundle (config/camera/bundle.ini layout): the bundle pose, and the size of its tags", "FILE"},
        {"tag-size", 't', 0, G_OPTION_ARG_DOUBLE, &o.tag_size,
         "Edge of the black square of every tag not in --bundle, m (its pose)", "M"},
        {"json", 'j', 0, G_OPTION_ARG_NONE, &json, "Print one JSON object", NULL},
        {"decimate", 'd', 0, G_OPTION_ARG_DOUBLE, &o.decimate,
         "One AprilTag pass at this quad_decimate (1..8); default 0: the still's passes, decimate 1 and 2 with "
         "refine_edges on and off, and one at the image's size over 1.2 MP (docs/CAMERA.md)",
         "F"},
        {"min-margin", 'm', 0, G_OPTION_ARG_DOUBLE, &o.min_margin,
         "Do not print tags below this decision margin (they are counted; default 0: every tag)", "X"},
        {"max-hamming", 0, 0, G_OPTION_ARG_INT, &o.max_hamming,
         "Corrected bits AprilTag may accept, 0..2 (default 2, the library's)", "N"},
        {"no-refine", 0, 0, G_OPTION_ARG_NONE, &no_refine, "AprilTag's corners, without the sub-pixel edge refinement",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-tagpose",
        .parameter = "IMAGE - every AprilTag tag36h11 tag of a still, its pose, reprojection RMS and margin",
        .summary = "A still read in full (docs/CAMERA.md, \"hil-tagpose\"): no region of interest, every tag\n"
                   "the library finds, hil-camera's corner refinement and pose.\n"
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
