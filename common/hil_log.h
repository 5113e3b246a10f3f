/* Reading an LCM log (lcm-logger / hil-record format) robustly: every
 * length in an event header is checked against what the file still holds
 * before anything is allocated, damage is reported with its byte offset,
 * and reading goes on at the next event that looks whole.
 *
 * Why not lcm_eventlog_read_next_event(): LCM 1.3.1 allocates datalen + 1
 * straight from the header (0x7fffffff crashes the reader) and gives no
 * way to say where a log is damaged or to read past the damage.
 *
 *   hil_log_t *log = hil_log_open(path, &err);
 *   hil_log_event_t ev;
 *   int rc;
 *   while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
 *       if (rc == HIL_LOG_DAMAGED) { report hil_log_damage(log); continue; }
 *       ... ev.channel, ev.data, ev.datalen, ev.timestamp ...
 *   }
 *   hil_log_close(log);
 *
 * Pure: no LCM handle, no globals. */
#pragma once

#include <glib.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Event header: magic, eventnum, timestamp, channellen, datalen (all
 * big-endian), then the channel (no NUL) and the data. */
#define HIL_LOG_MAGIC 0xEDA1DA01u
#define HIL_LOG_HEADER_SIZE 28
/* LCM's channel names are at most 63 bytes; anything above this is damage. */
#define HIL_LOG_CHANNEL_MAX 255

typedef struct hil_log hil_log_t;

typedef struct hil_log_event {
    int64_t eventnum;
    int64_t timestamp;   /* us */
    const char *channel; /* NUL-terminated copy, valid until the next hil_log_next() */
    int32_t channellen;
    const uint8_t *data; /* valid until the next hil_log_next() */
    int32_t datalen;
    int64_t offset; /* of the event header in the file */
} hil_log_event_t;

/* A damaged stretch: [offset, offset + length) could not be read as events. */
typedef struct hil_log_damage {
    int64_t offset;
    int64_t length;
    const char *reason; /* static: "bad magic", "channel length", "data beyond end of file", "truncated header" */
} hil_log_damage_t;

/* hil_log_next() results */
#define HIL_LOG_EVENT 1
#define HIL_LOG_END 0
#define HIL_LOG_DAMAGED (-1)

/* Open path for reading. NULL with *err set when it cannot be opened or is
 * not a regular file. The caller must call hil_log_close(). */
hil_log_t *hil_log_open(const char *path, GError **err);
/* Read a log held in memory (len bytes at buf, which must outlive the
 * reader): for tests and fuzzing. */
hil_log_t *hil_log_open_mem(const void *buf, size_t len);
void hil_log_close(hil_log_t *log);

/* The next event (HIL_LOG_EVENT, *ev filled), the end (HIL_LOG_END), or
 * HIL_LOG_DAMAGED: a damaged stretch was skipped (hil_log_damage() says
 * where and why) and the next call reads on after it. */
int hil_log_next(hil_log_t *log, hil_log_event_t *ev);

/* The damaged stretch of the last HIL_LOG_DAMAGED. */
const hil_log_damage_t *hil_log_damage(const hil_log_t *log);

/* Totals so far. */
int64_t hil_log_size(const hil_log_t *log);          /* file size, bytes */
int64_t hil_log_events(const hil_log_t *log);        /* events returned */
int64_t hil_log_damaged_count(const hil_log_t *log); /* damaged stretches */
int64_t hil_log_damaged_bytes(const hil_log_t *log);

#ifdef __cplusplus
}
#endif
