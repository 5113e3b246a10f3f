/* hil-camframes (camera/main_camframes.c): a recorded run's CAMERA_IMAGE
 * frames out of its LCM log into a frames directory that hil-camera's
 * files source replays (camera/source.h, docs/CAMERA.md "Frame
 * sources"): DIR/frame_NNNNNN.png (NNNNNN the frame_seq, as hil-camera
 * --save-frames names them) and DIR/index.csv (frame_seq, utime_us, file:
 * the frames' mid-exposure stamps, which the replay keeps). With a video
 * name the frames go instead into one lossless video DIR/NAME (FFV1 in
 * .mkv or .avi through OpenCV's FFmpeg backend: the same pixels in one
 * file, about the PNGs' size for noisy frames) that every index row names; the
 * video's own frame rate is the frames' median rate, so that the bare
 * video, replayed without its index, keeps the spacing of evenly spaced
 * frames. */
#pragma once

#include <glib.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct camera_frames_stats {
    int64_t n_frames;  /* written */
    int64_t n_skipped; /* of another size than the first (or than want_w x want_h) */
    int64_t n_bad;     /* that did not decode, or whose size does not match their data */
    int width, height; /* px, of the frames written */
    double fps;        /* video: Hz, its frame rate (1 / the median spacing of the stamps); 0 for images */
    int64_t n_uneven;  /* video: spacings more than 1 % off the median (a dropped frame): the bare
                          video's k / fps times are not the stamps there (the index keeps them) */
} camera_frames_stats_t;

/* Every event on channel of the log at log_path, decoded as
 * hil_camera_image_t and written into dir (created if need be): as PNG
 * images, or with video (a file name ending in .mkv or .avi) into the
 * video dir/video (the log read twice: the stamps for its rate first). want_w,
 * want_h > 0: only frames of that size (a [camera]'s: the full resolution,
 * image_scale = 1); else the size of the first frame. A repeated frame_seq
 * or a stamp that does not increase is an error (two publishers in one
 * log). 0 with *st, or -1 with *err. */
int camera_frames_extract(const char *log_path, const char *channel, const char *dir, int want_w, int want_h,
                          const char *video, camera_frames_stats_t *st, GError **err);

#ifdef __cplusplus
}
#endif
