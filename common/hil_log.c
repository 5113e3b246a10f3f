/* Robust LCM log reader (common/hil_log.h). */
#include "common/hil_log.h"

#include <errno.h>
#include <fcntl.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct hil_log {
    int fd;             /* -1: in memory */
    const uint8_t *mem; /* in memory */
    int64_t size;
    int64_t pos;  /* next header */
    uint8_t *buf; /* channel + NUL + data of the current event */
    size_t buf_cap;
    hil_log_damage_t damage;
    int64_t events, damaged, damaged_bytes;
};

static GQuark hil_log_error_quark(void) { return g_quark_from_static_string("hil-log-error"); }

hil_log_t *hil_log_open(const char *path, GError **err)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        g_set_error(err, hil_log_error_quark(), 1, "%s: %s", path, strerror(errno));
        return NULL;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        g_set_error(err, hil_log_error_quark(), 2, "%s: not a regular file", path);
        close(fd);
        return NULL;
    }
    hil_log_t *log = g_new0(hil_log_t, 1);
    log->fd = fd;
    log->size = (int64_t)st.st_size;
    return log;
}

hil_log_t *hil_log_open_mem(const void *buf, size_t len)
{
    hil_log_t *log = g_new0(hil_log_t, 1);
    log->fd = -1;
    log->mem = buf;
    log->size = (int64_t)len;
    return log;
}

void hil_log_close(hil_log_t *log)
{
    if (!log)
        return;
    if (log->fd >= 0)
        close(log->fd);
    g_free(log->buf);
    g_free(log);
}

/* n bytes at off into dst; the number read (short at the end of the file
 * or on a read error, which then shows as damage). */
static int64_t src_read(const hil_log_t *log, int64_t off, void *dst, int64_t n)
{
    if (off < 0 || off >= log->size || n <= 0)
        return 0;
    if (n > log->size - off)
        n = log->size - off;
    if (log->fd < 0) {
        memcpy(dst, log->mem + off, (size_t)n);
        return n;
    }
    int64_t got = 0;
    while (got < n) {
        ssize_t r = pread(log->fd, (uint8_t *)dst + got, (size_t)(n - got), (off_t)(off + got));
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        got += r;
    }
    return got;
}

static uint64_t be(const uint8_t *b, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v = (v << 8) | b[i];
    return v;
}

typedef struct header {
    int64_t eventnum, timestamp;
    int32_t channellen, datalen;
} header_t;

/* NULL when the event at off is whole and plausible, else why not. */
static const char *check_header(const hil_log_t *log, int64_t off, header_t *h)
{
    uint8_t b[HIL_LOG_HEADER_SIZE];
    if (src_read(log, off, b, sizeof b) != (int64_t)sizeof b)
        return "truncated header";
    if (be(b, 4) != HIL_LOG_MAGIC)
        return "bad magic";
    h->eventnum = (int64_t)be(b + 4, 8);
    h->timestamp = (int64_t)be(b + 12, 8);
    h->channellen = (int32_t)(uint32_t)be(b + 20, 4);
    h->datalen = (int32_t)(uint32_t)be(b + 24, 4);
    if (h->channellen < 1 || h->channellen > HIL_LOG_CHANNEL_MAX)
        return "channel length";
    if (h->datalen < 0)
        return "data length";
    /* checked against the file before anything is allocated */
    if ((int64_t)h->channellen + h->datalen > log->size - off - HIL_LOG_HEADER_SIZE)
        return "data beyond end of file";
    return NULL;
}

/* The first offset after from where a whole, plausible event starts, or
 * the file size. */
static int64_t resync(const hil_log_t *log, int64_t from)
{
    uint8_t chunk[65536];
    int64_t off = from;
    while (off + HIL_LOG_HEADER_SIZE <= log->size) {
        int64_t n = src_read(log, off, chunk, sizeof chunk);
        if (n < 4)
            break;
        for (int64_t i = 0; i + 4 <= n; i++) {
            if (chunk[i] != 0xED || chunk[i + 1] != 0xA1 || chunk[i + 2] != 0xDA || chunk[i + 3] != 0x01)
                continue;
            header_t h;
            if (!check_header(log, off + i, &h))
                return off + i;
        }
        off += n - 3; /* a magic may straddle chunks */
    }
    return log->size;
}

int hil_log_next(hil_log_t *log, hil_log_event_t *ev)
{
    memset(ev, 0, sizeof *ev);
    if (log->pos >= log->size)
        return HIL_LOG_END;
    header_t h;
    const char *why = check_header(log, log->pos, &h);
    if (why) {
        int64_t next = resync(log, log->pos + 1);
        log->damage.offset = log->pos;
        log->damage.length = next - log->pos;
        log->damage.reason = why;
        log->damaged++;
        log->damaged_bytes += next - log->pos;
        log->pos = next;
        return HIL_LOG_DAMAGED;
    }
    size_t need = (size_t)h.channellen + 1 + (size_t)h.datalen;
    if (need > log->buf_cap) {
        log->buf = g_realloc(log->buf, need);
        log->buf_cap = need;
    }
    int64_t body = (int64_t)h.channellen + h.datalen;
    uint8_t *b = log->buf;
    if (src_read(log, log->pos + HIL_LOG_HEADER_SIZE, b, h.channellen) != h.channellen ||
        src_read(log, log->pos + HIL_LOG_HEADER_SIZE + h.channellen, b + h.channellen + 1, h.datalen) != h.datalen) {
        /* the file shrank under us, or a read error */
        log->damage.offset = log->pos;
        log->damage.length = log->size - log->pos;
        log->damage.reason = "read error";
        log->damaged++;
        log->damaged_bytes += log->size - log->pos;
        log->pos = log->size;
        return HIL_LOG_DAMAGED;
    }
    b[h.channellen] = 0;
    ev->eventnum = h.eventnum;
    ev->timestamp = h.timestamp;
    ev->channel = (const char *)b;
    ev->channellen = h.channellen;
    ev->data = b + h.channellen + 1;
    ev->datalen = h.datalen;
    ev->offset = log->pos;
    log->pos += HIL_LOG_HEADER_SIZE + body;
    log->events++;
    return HIL_LOG_EVENT;
}

const hil_log_damage_t *hil_log_damage(const hil_log_t *log) { return &log->damage; }

int64_t hil_log_size(const hil_log_t *log) { return log->size; }
int64_t hil_log_events(const hil_log_t *log) { return log->events; }
int64_t hil_log_damaged_count(const hil_log_t *log) { return log->damaged; }
int64_t hil_log_damaged_bytes(const hil_log_t *log) { return log->damaged_bytes; }
