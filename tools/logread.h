/* A careful reader of lcm-logger files (LCM's event log format), for tools
 * that must never crash or hang on a damaged log: every length in an event
 * header is checked against the file before anything is allocated (LCM
 * 1.3.1's own reader allocates datalen + 1 from the header as it stands).
 *
 * An event on disk: int32 sync 0xEDA1DA01, int64 event number, int64
 * timestamp (us), int32 channel length, int32 data length, the channel name,
 * the data; integers big-endian.
 */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct logread logread_t;

typedef struct logread_event {
    int64_t eventnum;
    int64_t timestamp; /* us, as the recorder stamped it */
    char *channel;     /* NUL-terminated; owned by the reader */
    const uint8_t *data;
    int32_t datalen;
    int64_t offset; /* byte offset of the event header in the file */
} logread_event_t;

enum {
    LOGREAD_EVENT = 1, /* *ev holds the next event (valid until the next call) */
    LOGREAD_END = 0,   /* clean end of the log */
    LOGREAD_DAMAGED = -1, /* damage at logread_damage_offset(); nothing after it is read */
};

/* Open path for reading. NULL with *why set (static text) when the file
 * cannot be opened. The caller must call logread_destroy(). */
logread_t *logread_open(const char *path, const char **why);
void logread_destroy(logread_t *lr);

/* The next event, LOGREAD_END or LOGREAD_DAMAGED. */
int logread_next(logread_t *lr, logread_event_t *ev);

/* After LOGREAD_DAMAGED: where (byte offset) and why (static text). */
int64_t logread_damage_offset(const logread_t *lr);
const char *logread_damage_reason(const logread_t *lr);
/* Size of the file in bytes; events read so far. */
int64_t logread_file_size(const logread_t *lr);
int64_t logread_events(const logread_t *lr);

#ifdef __cplusplus
}
#endif
