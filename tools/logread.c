/* Careful lcm-logger file reader (tools/logread.h). */
#include "tools/logread.h"

#include <errno.h>
#include <glib.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#define LOG_SYNC 0xEDA1DA01u
#define HEADER_BYTES 28
/* LCM refuses longer channel names when publishing. */
#define CHANNEL_MAX 256

struct logread {
    FILE *f;
    int64_t size, pos, events;
    char channel[CHANNEL_MAX + 1];
    uint8_t *data;
    size_t cap;
    int64_t damage_offset;
    const char *damage_reason;
};

logread_t *logread_open(const char *path, const char **why)
{
    FILE *f = fopen(path, "rb");
    struct stat st;
    if (!f || fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        *why = f ? "not a regular file" : strerror(errno);
        if (f)
            fclose(f);
        return NULL;
    }
    logread_t *lr = g_new0(logread_t, 1);
    lr->f = f;
    lr->size = (int64_t)st.st_size;
    lr->damage_offset = -1;
    return lr;
}

void logread_destroy(logread_t *lr)
{
    if (!lr)
        return;
    fclose(lr->f);
    g_free(lr->data);
    g_free(lr);
}

static uint64_t be(const uint8_t *b, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v = v << 8 | b[i];
    return v;
}

static int damaged(logread_t *lr, const char *why)
{
    lr->damage_offset = lr->pos;
    lr->damage_reason = why;
    return LOGREAD_DAMAGED;
}

int logread_next(logread_t *lr, logread_event_t *ev)
{
    if (lr->damage_offset >= 0)
        return LOGREAD_DAMAGED;
    if (lr->pos == lr->size)
        return LOGREAD_END;
    if (lr->size - lr->pos < HEADER_BYTES)
        return damaged(lr, "truncated event header");
    uint8_t h[HEADER_BYTES];
    if (fseeko(lr->f, (off_t)lr->pos, SEEK_SET) != 0 || fread(h, 1, HEADER_BYTES, lr->f) != HEADER_BYTES)
        return damaged(lr, "read error");
    if ((uint32_t)be(h, 4) != LOG_SYNC)
        return damaged(lr, "no event sync word (not an lcm-logger file, or damaged here)");
    int64_t chlen = (int32_t)(uint32_t)be(h + 20, 4);
    int64_t datalen = (int32_t)(uint32_t)be(h + 24, 4);
    if (chlen <= 0 || chlen > CHANNEL_MAX)
        return damaged(lr, "bad channel-name length in event header");
    if (datalen < 0)
        return damaged(lr, "negative data length in event header");
    if (chlen + datalen > lr->size - lr->pos - HEADER_BYTES)
        return damaged(lr, "event runs past the end of the file (truncated log or bad length)");
    if ((size_t)datalen > lr->cap) {
        lr->cap = (size_t)datalen;
        lr->data = g_realloc(lr->data, lr->cap ? lr->cap : 1);
    }
    if (fread(lr->channel, 1, (size_t)chlen, lr->f) != (size_t)chlen ||
        fread(lr->data, 1, (size_t)datalen, lr->f) != (size_t)datalen)
        return damaged(lr, "read error");
    lr->channel[chlen] = '\0';
    if (strlen(lr->channel) != (size_t)chlen)
        return damaged(lr, "NUL byte in channel name");
    ev->eventnum = (int64_t)be(h + 4, 8);
    ev->timestamp = (int64_t)be(h + 12, 8);
    ev->channel = lr->channel;
    ev->data = lr->data;
    ev->datalen = (int32_t)datalen;
    ev->offset = lr->pos;
    lr->pos += HEADER_BYTES + chlen + datalen;
    lr->events++;
    return LOGREAD_EVENT;
}

int64_t logread_damage_offset(const logread_t *lr)
{
    return lr->damage_offset;
}
const char *logread_damage_reason(const logread_t *lr)
{
    return lr->damage_reason ? lr->damage_reason : "";
}
int64_t logread_file_size(const logread_t *lr)
{
    return lr->size;
}
int64_t logread_events(const logread_t *lr)
{
    return lr->events;
}
