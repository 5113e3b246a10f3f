/* hil-camframes' core (camera/camframes.h). */
#include "camera/camframes.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <stdio.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/source.h"
#include "common/hil_config.h"
#include "hil/hil_camera_image_t.h"

/* One decoded frame into dir and a line of the index: 1 written, 0 skipped, -1 error. */
static int write_frame(const hil_camera_image_t *m, const char *dir, FILE *index, int want_w, int want_h,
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
    g_autofree char *name = camera_frames_name(m->frame_seq);
    g_autofree char *path = g_build_filename(dir, name, NULL);
    int rc = camera_image_write(path, img, m->width, m->height);
    g_free(img);
    if (rc != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "cannot write %s", path);
        return -1;
    }
    fprintf(index, "%lld,%lld,%s\n", (long long)m->frame_seq, (long long)m->utime, name);
    st->width = m->width;
    st->height = m->height;
    st->n_frames++;
    *last_seq = m->frame_seq;
    *last_utime = m->utime;
    return 1;
}

int camera_frames_extract(const char *log_path, const char *channel, const char *dir, int want_w, int want_h,
                          camera_frames_stats_t *st, GError **err)
{
    memset(st, 0, sizeof *st);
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
    int rc = 0;
    int64_t last_seq = INT64_MIN, last_utime = INT64_MIN;
    lcm_eventlog_event_t *ev;
    while (rc == 0 && (ev = lcm_eventlog_read_next_event(log)) != NULL) {
        if (strcmp(ev->channel, channel) == 0) {
            hil_camera_image_t m;
            if (hil_camera_image_t_decode(ev->data, 0, (int)ev->datalen, &m) < 0) {
                st->n_bad++;
            } else {
                rc = write_frame(&m, dir, index, want_w, want_h, st, &last_seq, &last_utime, err) < 0 ? -1 : 0;
                hil_camera_image_t_decode_cleanup(&m);
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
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
    if (rc != 0)
        g_unlink(tmp_path);
    return rc;
}
