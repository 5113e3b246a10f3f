/* hil-camframes' core (camera/camframes.h). */
#include "camera/camframes.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/source.h"
#include "common/hil_config.h"
#include "hil/hil_camera_image_t.h"

/* Where the frames go: dir's PNGs, or the video (its name in the index). */
typedef struct frames_out {
    const char *dir;
    FILE *index;
    camera_video_writer_t *video;
    const char *video_name;
} frames_out_t;

/* One decoded frame into the output and a line of the index: 1 written, 0 skipped, -1 error. */
static int write_frame(const hil_camera_image_t *m, const frames_out_t *o, int want_w, int want_h,
                       camera_frames_stats_t *st, int64_t *last_seq, int64_t *last_utime, GError **err)
{
    if (m->width <= 0 || m->height <= 0 || m->stride < m->width || (int64_t)m->size != (int64_t)m->stride * m->height) {
        st->n_bad++;
        return 0;
    }
    if (want_w <= 0 && st->n_frames == 0 && st->n_skipped == 0) {
        want_w = st->width = m->width;
        want_h = st->height = m->height;
    } else if (want_w <= 0) {
        want_w = st->width;
        want_h = st->height;
    }
    if (m->width != want_w || m->height != want_h) {
        st->n_skipped++;
        return 0;
    }
    if (st->n_frames > 0 && (m->frame_seq <= *last_seq || m->utime <= *last_utime)) {
        g_set_error(err, HIL_CONFIG_ERROR, 0,
                    "frame_seq %lld at %lld us after frame_seq %lld at %lld us: frames must increase in both (one "
                    "camera's frames per log)",
                    (long long)m->frame_seq, (long long)m->utime, (long long)*last_seq, (long long)*last_utime);
        return -1;
    }
    uint8_t *img = g_malloc((size_t)m->width * (size_t)m->height);
    for (int r = 0; r < m->height; r++)
        memcpy(img + (size_t)r * (size_t)m->width, (const uint8_t *)m->data + (size_t)r * (size_t)m->stride,
               (size_t)m->width);
    g_autofree char *name = o->video ? g_strdup(o->video_name) : camera_frames_name(m->frame_seq);
    int rc;
    if (o->video) {
        rc = camera_video_writer_add(o->video, img, err);
    } else {
        g_autofree char *path = g_build_filename(o->dir, name, NULL);
        rc = camera_image_write(path, img, m->width, m->height);
        if (rc != 0)
            g_set_error(err, HIL_CONFIG_ERROR, 0, "cannot write %s", path);
    }
    g_free(img);
    if (rc != 0)
        return -1;
    fprintf(o->index, "%lld,%lld,%s\n", (long long)m->frame_seq, (long long)m->utime, name);
    st->width = m->width;
    st->height = m->height;
    st->n_frames++;
    *last_seq = m->frame_seq;
    *last_utime = m->utime;
    return 1;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* The video's rate: the log's frames of the size write_frame keeps (want_w x want_h, or the first frame's, into
 * *w, *h), 1 / their median spacing (1 Hz for a single frame), and the spacings more than 1 % off it. 0, or -1. */
static int video_rate(const char *log_path, const char *channel, int want_w, int want_h, int *w, int *h,
                      camera_frames_stats_t *st, GError **err)
{
    lcm_eventlog_t *log = lcm_eventlog_create(log_path, "r");
    if (!log) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot open the log (%s)", log_path, g_strerror(errno));
        return -1;
    }
    *w = want_w;
    *h = want_h;
    GArray *t = g_array_new(FALSE, FALSE, sizeof(int64_t));
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        hil_camera_image_t m;
        if (strcmp(ev->channel, channel) == 0 && hil_camera_image_t_decode(ev->data, 0, (int)ev->datalen, &m) >= 0) {
            if (*w <= 0 && m.width > 0 && m.height > 0 && m.size == (int64_t)m.stride * m.height) {
                *w = m.width;
                *h = m.height;
            }
            if (m.width == *w && m.height == *h)
                g_array_append_val(t, m.utime);
            hil_camera_image_t_decode_cleanup(&m);
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    st->fps = 1.0;
    if (t->len > 1) {
        int64_t *d = g_new(int64_t, t->len - 1);
        for (guint i = 1; i < t->len; i++)
            d[i - 1] = g_array_index(t, int64_t, i) - g_array_index(t, int64_t, i - 1);
        int64_t *sorted = g_memdup2(d, sizeof(int64_t) * (t->len - 1));
        qsort(sorted, t->len - 1, sizeof(int64_t), cmp_i64);
        int64_t med = sorted[(t->len - 1) / 2];
        if (med > 0) {
            st->fps = 1e6 / (double)med;
            for (guint i = 0; i + 1 < t->len; i++)
                st->n_uneven += llabs(d[i] - med) * 100 > med;
        }
        g_free(sorted);
        g_free(d);
    }
    g_array_free(t, TRUE);
    return 0;
}

int camera_frames_extract(const char *log_path, const char *channel, const char *dir, int want_w, int want_h,
                          const char *video, camera_frames_stats_t *st, GError **err)
{
    memset(st, 0, sizeof *st);
    if (video && (strchr(video, '/') || !camera_video_name_ok(video))) {
        g_set_error(err, HIL_CONFIG_ERROR, 0,
                    "video %s: expected a file name (in the directory) ending in .mkv or .avi", video);
        return -1;
    }
    int vw = 0, vh = 0;
    if (video && video_rate(log_path, channel, want_w, want_h, &vw, &vh, st, err) != 0)
        return -1;
    if (video && vw <= 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: no %s frame for a video", log_path, channel);
        return -1;
    }
    if (video) { /* the first pass's size: the frames the video holds */
        want_w = vw;
        want_h = vh;
    }
    if (want_w > 0) {
        st->width = want_w;
        st->height = want_h;
    }
    lcm_eventlog_t *log = lcm_eventlog_create(log_path, "r");
    if (!log) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot open the log (%s)", log_path, g_strerror(errno));
        return -1;
    }
    if (g_mkdir_with_parents(dir, 0755) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot create the directory (%s)", dir, g_strerror(errno));
        lcm_eventlog_destroy(log);
        return -1;
    }
    /* the index written aside and moved in at the end: a failed extraction leaves a directory's index as it was */
    g_autofree char *index_path = g_build_filename(dir, CAMERA_FRAMES_INDEX, NULL);
    g_autofree char *tmp_path = g_strconcat(index_path, ".new", NULL);
    FILE *index = fopen(tmp_path, "w");
    if (!index) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot write (%s)", tmp_path, g_strerror(errno));
        lcm_eventlog_destroy(log);
        return -1;
    }
    fprintf(index, "frame_seq,utime_us,file\n");
    frames_out_t o = {dir, index, NULL, video};
    g_autofree char *video_path = video ? g_build_filename(dir, video, NULL) : NULL;
    int rc = 0;
    if (video && !(o.video = camera_video_writer_open(video_path, want_w, want_h, st->fps, err)))
        rc = -1;
    int64_t last_seq = INT64_MIN, last_utime = INT64_MIN;
    lcm_eventlog_event_t *ev;
    while (rc == 0 && (ev = lcm_eventlog_read_next_event(log)) != NULL) {
        if (strcmp(ev->channel, channel) == 0) {
            hil_camera_image_t m;
            if (hil_camera_image_t_decode(ev->data, 0, (int)ev->datalen, &m) < 0) {
                st->n_bad++;
            } else {
                rc = write_frame(&m, &o, want_w, want_h, st, &last_seq, &last_utime, err) < 0 ? -1 : 0;
                hil_camera_image_t_decode_cleanup(&m);
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    camera_video_writer_close(o.video);
    if (fclose(index) != 0 && rc == 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: write failed", index_path);
        rc = -1;
    }
    if (rc == 0 && st->n_frames == 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0,
                    "%s: no %s frame%s (%lld of another size, %lld bad); record them with [output] image_every = 1 "
                    "and image_scale = 1 for the full resolution",
                    log_path, channel, want_w > 0 ? " of the asked size" : "", (long long)st->n_skipped,
                    (long long)st->n_bad);
        rc = -1;
    }
    if (rc == 0 && g_rename(tmp_path, index_path) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "%s: cannot write (%s)", index_path, g_strerror(errno));
        rc = -1;
    }
    if (rc != 0) {
        g_unlink(tmp_path);
        if (o.video)
            g_unlink(video_path);
    }
    return rc;
}
