/* hil-record's write-and-verify log writer (tools/recorder.h). */
#include "tools/recorder.h"

#include <errno.h>
#include <fcntl.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/hil_log.h"

struct rec_log {
    int fd;
    char *path;
    int64_t events;
    int64_t size; /* bytes of whole events: what the file must hold */
    int failed;   /* negative errno */
    char *error;
    GByteArray *buf;
};

static GQuark rec_error_quark(void) { return g_quark_from_static_string("hil-record-error"); }

rec_log_t *rec_log_open(const char *path, GError **err)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        g_set_error(err, rec_error_quark(), 1, "cannot write %s: %s", path, strerror(errno));
        return NULL;
    }
    rec_log_t *w = g_new0(rec_log_t, 1);
    w->fd = fd;
    w->path = g_strdup(path);
    w->error = g_strdup("");
    w->buf = g_byte_array_new();
    return w;
}

static void put_be(GByteArray *b, uint64_t v, int n)
{
    uint8_t t[8];
    for (int i = 0; i < n; i++)
        t[i] = (uint8_t)(v >> (8 * (n - 1 - i)));
    g_byte_array_append(b, t, (guint)n);
}

static int fail(rec_log_t *w, int e)
{
    w->failed = -e;
    g_free(w->error);
    w->error =
        g_strdup_printf("%s: %s after %" G_GINT64_FORMAT " events (%" G_GINT64_FORMAT " bytes)", w->path,
                        e == EBADE ? "file size differs from what was written" : strerror(e), w->events, w->size);
    /* keep the log readable: cut a partial event off (if the file allows) */
    if (ftruncate(w->fd, (off_t)w->size) != 0) {
        /* nothing more to do: the reader reports the partial event as damage */
    }
    return w->failed;
}

int rec_log_write(rec_log_t *w, int64_t timestamp, const char *channel, const void *data, uint32_t datalen)
{
    if (w->failed)
        return w->failed;
    size_t cl = strlen(channel);
    if (cl < 1 || cl > HIL_LOG_CHANNEL_MAX || datalen > INT32_MAX)
        return -EINVAL; /* not writable as an event; the writer stays good */
    g_byte_array_set_size(w->buf, 0);
    put_be(w->buf, HIL_LOG_MAGIC, 4);
    put_be(w->buf, (uint64_t)w->events, 8);
    put_be(w->buf, (uint64_t)timestamp, 8);
    put_be(w->buf, (uint64_t)cl, 4);
    put_be(w->buf, datalen, 4);
    g_byte_array_append(w->buf, (const guint8 *)channel, (guint)cl);
    g_byte_array_append(w->buf, data, datalen);
    size_t done = 0;
    while (done < w->buf->len) {
        ssize_t r = write(w->fd, w->buf->data + done, w->buf->len - done);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return fail(w, errno);
        if (r == 0)
            return fail(w, EIO);
        done += (size_t)r;
    }
    /* verify: the file holds exactly the whole events written */
    struct stat st;
    if (fstat(w->fd, &st) != 0)
        return fail(w, errno);
    if (S_ISREG(st.st_mode) && (int64_t)st.st_size != w->size + (int64_t)w->buf->len)
        return fail(w, EBADE);
    w->size += (int64_t)w->buf->len;
    w->events++;
    return 0;
}

int rec_log_close(rec_log_t *w, GError **err)
{
    if (!w)
        return 0;
    if (!w->failed) {
        struct stat st;
        if (fsync(w->fd) != 0 && errno != EINVAL && errno != EROFS)
            fail(w, errno);
        else if (fstat(w->fd, &st) == 0 && S_ISREG(st.st_mode) && (int64_t)st.st_size != w->size)
            fail(w, EBADE);
    }
    if (close(w->fd) != 0 && !w->failed)
        fail(w, errno);
    int rc = 0;
    if (w->failed) {
        g_set_error(err, rec_error_quark(), 2, "%s", w->error);
        rc = -1;
    }
    g_byte_array_free(w->buf, TRUE);
    g_free(w->error);
    g_free(w->path);
    g_free(w);
    return rc;
}

int64_t rec_log_events(const rec_log_t *w) { return w->events; }
int64_t rec_log_bytes(const rec_log_t *w) { return w->size; }
int rec_log_failed(const rec_log_t *w) { return w->failed; }
const char *rec_log_error(const rec_log_t *w) { return w->error; }
