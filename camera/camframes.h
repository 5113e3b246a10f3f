/* hil-camframes (camera/main_camframes.c): a recorded run's CAMERA_IMAGE
 * frames out of its LCM log into a frames directory that hil-camera's
 * files source replays (camera/source.h, docs/CAMERA.md "Frame
 * sources"): DIR/frame_NNNNNN.png (NNNNNN the frame_seq, as hil-camera
 * --save-frames names them) and DIR/index.csv (frame_seq, utime_us, file:
 * the frames' mid-exposure stamps, which the replay keeps). */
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
} camera_frames_stats_t;

/* Every event on channel of the log at log_path, decoded as
 * hil_camera_image_t and written into dir (created if need be). want_w,
 * want_h > 0: only frames of that size (a [camera]'s: the full resolution,
 * image_scale = 1); else the size of the first frame. A repeated frame_seq
 * or a stamp that does not increase is an error (two publishers in one
 * log). 0 with *st, or -1 with *err. */
int camera_frames_extract(const char *log_path, const char *channel, const char *dir, int want_w, int want_h,
                          camera_frames_stats_t *st, GError **err);

#ifdef __cplusplus
}
#endif
