/* hil-camframes: a recorded run's CAMERA_IMAGE frames out of its LCM log
 * (run.lcmlog) into a frames directory for hil-camera's files source
 * (camera/camframes.h, docs/CAMERA.md "Frame sources"). Exit: 0 with
 * frames written; 2 on a bad command line; 1 when the log cannot be read,
 * holds no such frame or the directory cannot be written. */
#include <stdio.h>

#include "camera/camframes.h"
#include "common/hil_cli.h"

int main(int argc, char **argv)
{
    g_autofree gchar *out = NULL, *channel = NULL, *video = NULL;
    gint width = 0, height = 0;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out, "Frames directory to write (created if need be; required)", "DIR"},
        {"channel", 0, 0, G_OPTION_ARG_STRING, &channel, "Channel of the frames (default CAMERA_IMAGE)", "NAME"},
        {"width", 'W', 0, G_OPTION_ARG_INT, &width,
         "Only frames this wide, px (with --height: the camera's [camera] size; default: the first frame's)", "PX"},
        {"height", 'H', 0, G_OPTION_ARG_INT, &height, "Only frames this high, px", "PX"},
        {"video", 0, 0, G_OPTION_ARG_FILENAME, &video,
         "The frames as one lossless video DIR/NAME (FFV1, NAME ending in .mkv or .avi) instead of PNGs", "NAME"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-camframes",
        .parameter = "LOG - a run's CAMERA_IMAGE frames into a directory that hil-camera's files source replays",
        .summary = "Writes DIR/frame_NNNNNN.png (the frame_seq) and DIR/index.csv (frame_seq, utime_us, file). A run\n"
                   "records full-resolution frames with [output] image_every = 1 and image_scale = 1 in its camera\n"
                   "config; hil-camera replays them with [source] kind = files, path = DIR (docs/CAMERA.md).\n"
                   "With --video=NAME the frames go into DIR/NAME (FFV1 through OpenCV's FFmpeg backend: lossless)\n"
                   "at their median rate, which every index row names; path = DIR/NAME replays the bare video.\n"
                   "Exit: 0 with frames written; 2 on a bad command line; 1 on a log or directory problem.",
        .entries = entries,
        .max_positional = 1,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    if (argc != 2 || !out || (width > 0) != (height > 0) || width < 0 || height < 0) {
        fprintf(stderr, "hil-camframes: expected one LOG, --out=DIR, and --width with --height (see --help)\n");
        return 2;
    }
    camera_frames_stats_t st;
    g_autoptr(GError) err = NULL;
    if (camera_frames_extract(argv[1], channel ? channel : "CAMERA_IMAGE", out, width, height, video, &st, &err) != 0) {
        fprintf(stderr, "hil-camframes: %s\n", err->message);
        return 1;
    }
    printf("camframes %lld frames %d x %d skipped %lld bad %lld", (long long)st.n_frames, st.width, st.height,
           (long long)st.n_skipped, (long long)st.n_bad);
    if (video)
        printf(" video %s fps %.6f uneven %lld", video, st.fps, (long long)st.n_uneven);
    printf("\n");
    return 0;
}
