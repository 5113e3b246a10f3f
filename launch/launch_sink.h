/* A file hil-launch writes while a run goes (logs/NAME.log, launch.log)
 * that keeps what it could not write: a full disk (or a file size limit)
 * loses no line up to the failure, and what comes after it is held in
 * memory, up to LAUNCH_SINK_HELD_MAX bytes, for the end of the run, when
 * the run directory's reserve (launch/launch_rundir.h) is given back and
 * the held bytes are written after all (docs/OPERATIONS.md, "Faults").
 * Every write goes to the file at once (no stdio buffer to lose). */
#pragma once

#include <stddef.h>
#include <stdint.h>

#include <glib.h>

#ifdef __cplusplus
extern "C" {
#endif

#define LAUNCH_SINK_HELD_MAX (16 * 1024)

typedef struct launch_sink {
    int fd;
    GString *held; /* bytes not written yet, in order */
    int64_t lost;  /* bytes beyond LAUNCH_SINK_HELD_MAX, dropped (counted) */
    int err;       /* errno of the first failed write, 0 if none */
} launch_sink_t;

/* path created or truncated; NULL with errno if it cannot be opened. */
launch_sink_t *launch_sink_open(const char *path);
/* buf's n bytes after what is held; what cannot be written is held. */
void launch_sink_write(launch_sink_t *s, const void *buf, size_t n);
void launch_sink_printf(launch_sink_t *s, const char *fmt, ...) G_GNUC_PRINTF(2, 3);
/* Write what is held (and a line naming the bytes lost, if any): 0 when
 * nothing is left held, -1 (errno) when the disk still refuses. */
int launch_sink_flush(launch_sink_t *s);
/* Flush, close and free; NULL is nothing. */
void launch_sink_close(launch_sink_t *s);

#ifdef __cplusplus
}
#endif
