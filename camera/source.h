/* Where hil-camera's frames come from (issue 22 items 3-4, docs/CAMERA.md
 * "Frame sources"): one small interface in front of the pose stage, named
 * by [source] kind of the camera config:
 *  - render: the OSMesa rendering of the rig's poses with the sensor's
 *    noise (camera_sim_image_bands + camera_noise_apply; the default, and
 *    the camera before this layer, byte for byte);
 *  - gige: a GigE Vision camera through Aravis (camera/source_gige.c);
 *  - v4l2: a USB/V4L2 camera through OpenCV's VideoCapture (CAP_V4L2);
 *  - files: a recorded image sequence (a directory, with its index.csv of
 *    stamps when hil-camframes wrote it) or a video file (OpenCV).
 * Every source delivers 8-bit grey images of the [camera] size (a device
 * or file of another size is an error that says so) stamped in bus time:
 * a device's own clock is mapped to the bus through the host's arrival
 * time (camera_stamp_map_t). The sources have no LCM and no globals; the
 * worker thread of hil-camera owns its source. */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "camera/camera.h"
#include "common/hil_config.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum camera_source_kind {
    CAMERA_SOURCE_RENDER = 0,
    CAMERA_SOURCE_GIGE = 1,
    CAMERA_SOURCE_V4L2 = 2,
    CAMERA_SOURCE_FILES = 3,
} camera_source_kind_t;

#define CAMERA_SOURCE_PATH_MAX 1024

/* [source] of a camera config (docs/CAMERA.md "Frame sources"). */
typedef struct camera_source_cfg {
    int kind;                            /* camera_source_kind_t */
    char device[CAMERA_SOURCE_PATH_MAX]; /* gige: Aravis device id or IP address ("": the first camera found);
                                            v4l2: the device node (/dev/video0) */
    char path[CAMERA_SOURCE_PATH_MAX];   /* files: a directory of images, or a video file */
    double timeout_s;                    /* gige: s, the longest wait for a frame */
    double stamp_to_mid_s;               /* gige, v4l2: s, from the device's frame stamp to mid-exposure */
    double frame_rate;                   /* gige: Hz, the acquisition rate asked of the camera (0: its own) */
} camera_source_cfg_t;

/* [source] of cfg into *s; the whole group optional (absent: render). A
 * kind other than the four, a files source without path, or a key another
 * kind does not read is one line FILE:LINE. 0, or -1 with *err. */
int camera_source_cfg_load(hil_config_t *cfg, camera_source_cfg_t *s, GError **err);
const char *camera_source_kind_name(int kind);

/* ---- device time to bus time -------------------------------------------- */

/* A device's stamps (its own clock, us) mapped to the bus: the offset
 * device -> host is the smallest (host arrival - device stamp) seen so far
 * (the arrival is the stamp plus a transfer delay that is never negative:
 * the smallest is the best bound), and host -> bus is what the caller
 * measured at the frame's request (in real time the bus clock is the
 * host's epoch clock; in lockstep it maps the device onto simulated time). */
typedef struct camera_stamp_map {
    int have;
    int64_t dev_to_host_us;
} camera_stamp_map_t;
/* The frame's stamp on the bus: dev_us + offset + host_to_bus_us. */
int64_t camera_stamp_map_apply(camera_stamp_map_t *m, int64_t dev_us, int64_t host_arrival_us, int64_t host_to_bus_us);

/* ---- the sources ------------------------------------------------------------ */

/* What a frame is asked with: the render source's bands and sensor, the
 * schedule's stamp, and the bus minus the host's epoch clock (us) now. */
typedef struct camera_source_req {
    const camera_band_t *band; /* render: the frame's bands (camera_frame_plan) */
    int n_band;
    const camera_sensor_t *sensor; /* render: its exposure and noise */
    int64_t t_mid_us;              /* the schedule's stamp (mid-exposure) */
    int64_t host_to_bus_us;        /* bus time - g_get_real_time() at the request */
} camera_source_req_t;

typedef struct camera_source camera_source_t;
typedef struct camera_source_ops {
    const char *name;
    /* The next frame into img (width x height grey) and its bus stamp
     * *t_mid_us: 0; 1 when there is none (the files are at their end, the
     * device sent nothing within timeout_s: *err says which); -1 with *err
     * on a failure (a frame of the wrong size, a device lost). */
    int (*next)(camera_source_t *src, const camera_source_req_t *req, uint8_t *img, int64_t *t_mid_us, GError **err);
    void (*destroy)(camera_source_t *src);
} camera_source_ops_t;
struct camera_source {
    const camera_source_ops_t *ops;
    int width, height; /* px, the images it delivers (the [camera] size) */
};

/* The source cfg names, for images of K's size. render: renders b in
 * scene with K (camera_sim_create: OSMesa, one per thread) and noises
 * from a generator seeded with (seed, "hil-camera"). NULL with *err set
 * (the device cannot be opened, the files are unreadable or of another
 * size). The caller must call camera_source_destroy(). */
camera_source_t *camera_source_open(const camera_source_cfg_t *cfg, const camera_intrinsics_t *K,
                                    const camera_bundle_t *b, const camera_scene_t *scene, uint64_t seed, GError **err);
static inline int camera_source_next(camera_source_t *src, const camera_source_req_t *req, uint8_t *img,
                                     int64_t *t_mid_us, GError **err)
{
    return src->ops->next(src, req, img, t_mid_us, err);
}
static inline void camera_source_destroy(camera_source_t *src)
{
    if (src)
        src->ops->destroy(src);
}

/* The render source's image chain and noise generator (*rng), for
 * camera_frame_measure() (the frame rendered, noised and measured in the
 * detector's region: the same image there and the same draws as next()'s
 * whole frame); NULL (and *rng untouched) for any other kind. */
camera_sim_t *camera_source_render_chain(camera_source_t *src, hil_rand_t **rng);

/* The back ends (camera_source_open calls them). */
camera_source_t *camera_source_gige_open(const camera_source_cfg_t *cfg, int width, int height, GError **err);
camera_source_t *camera_source_v4l2_open(const camera_source_cfg_t *cfg, int width, int height, GError **err);
camera_source_t *camera_source_files_open(const camera_source_cfg_t *cfg, int width, int height, GError **err);

/* ---- recorded frames (hil-camframes) ---------------------------------------- */

/* The name of frame frame_seq in a frames directory (frame_NNNNNN.png, as
 * hil-camera --save-frames writes them) and the directory's index: one
 * line "frame_seq,utime_us,file" per frame after a header line. */
#define CAMERA_FRAMES_INDEX "index.csv"
char *camera_frames_name(int64_t frame_seq); /* g_free() */

/* A frames directory may hold its frames as one lossless video instead of
 * images (hil-camframes --video): then every row of index.csv names that
 * video (a name ending in .mkv or .avi), its k-th row the video's k-th
 * frame. The video is FFV1 (lossless, 8-bit grey) through OpenCV's FFmpeg
 * backend; frame k is at k / fps s in the video's own time, so that the
 * bare video, replayed without its index, keeps the recorded spacing when
 * the frames were evenly spaced at fps. */
int camera_video_name_ok(const char *name); /* 1: .mkv or .avi (case-insensitive) */
typedef struct camera_video_writer camera_video_writer_t;
/* NULL with *err when OpenCV's FFmpeg backend cannot write FFV1 into path. */
camera_video_writer_t *camera_video_writer_open(const char *path, int width, int height, double fps, GError **err);
/* One width x height grey frame (rows of width bytes). 0, or -1 with *err. */
int camera_video_writer_add(camera_video_writer_t *w, const uint8_t *img, GError **err);
/* Closes the file (NULL: nothing). */
void camera_video_writer_close(camera_video_writer_t *w);

#ifdef __cplusplus
}
#endif
