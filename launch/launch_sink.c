/* A run's file that keeps what it could not write (launch/launch_sink.h). */
#include "launch/launch_sink.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <string.h>
#include <unistd.h>

launch_sink_t *launch_sink_open(const char *path)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
        return NULL;
    launch_sink_t *s = g_new0(launch_sink_t, 1);
    s->fd = fd;
    s->held = g_string_new(NULL);
    return s;
}

/* Write n bytes of buf; the count written (short on a failure, s->err set). */
static size_t put(launch_sink_t *s, const char *buf, size_t n)
{
    size_t done = 0;
    while (done < n) {
        ssize_t w = write(s->fd, buf + done, n - done);
        if (w > 0) {
            done += (size_t)w;
        } else if (w < 0 && errno == EINTR) {
            continue;
        } else {
            if (!s->err)
                s->err = w < 0 ? errno : ENOSPC;
            break;
        }
    }
    return done;
}

static void hold(launch_sink_t *s, const char *buf, size_t n)
{
    size_t room = s->held->len < LAUNCH_SINK_HELD_MAX ? LAUNCH_SINK_HELD_MAX - s->held->len : 0;
    size_t keep = n < room ? n : room;
    g_string_append_len(s->held, buf, (gssize)keep);
    s->lost += (int64_t)(n - keep);
}

/* What is held, written as far as the file takes it; once all of it is,
 * a line naming the bytes dropped after it, where they are missing. */
static void put_held(launch_sink_t *s)
{
    if (s->held->len) {
        size_t w = put(s, s->held->str, s->held->len);
        g_string_erase(s->held, 0, (gssize)w);
    }
    if (!s->held->len && s->lost) {
        char *note = g_strdup_printf("\nhil-launch: %" G_GINT64_FORMAT " bytes of this log lost here (%s)\n", s->lost,
                                     g_strerror(s->err ? s->err : ENOSPC));
        size_t len = strlen(note);
        if (put(s, note, len) == len)
            s->lost = 0;
        g_free(note);
    }
}

void launch_sink_write(launch_sink_t *s, const void *buf, size_t n)
{
    if (!s || !n)
        return;
    put_held(s);
    if (s->held->len || s->lost) {
        hold(s, buf, n);
        return;
    }
    size_t w = put(s, buf, n);
    if (w < n)
        hold(s, (const char *)buf + w, n - w);
}

void launch_sink_printf(launch_sink_t *s, const char *fmt, ...)
{
    if (!s)
        return;
    va_list ap;
    va_start(ap, fmt);
    char *t = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    launch_sink_write(s, t, strlen(t));
    g_free(t);
}

int launch_sink_flush(launch_sink_t *s)
{
    if (!s)
        return 0;
    put_held(s);
    if (s->held->len || s->lost) {
        errno = s->err ? s->err : ENOSPC;
        return -1;
    }
    return 0;
}

void launch_sink_close(launch_sink_t *s)
{
    if (!s)
        return;
    launch_sink_flush(s);
    close(s->fd);
    g_string_free(s->held, TRUE);
    g_free(s);
}
