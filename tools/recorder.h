/* hil-record's log writer: the lcm-logger event format (common/hil_log.h),
 * written so that a failed write is known at once and the file never
 * claims more than it holds.
 *
 * Why not lcm_eventlog_write_event(): it writes through stdio, whose buffer
 * hides a full disk until a later flush (seen: 31,562 events reported
 * written, 13,209 in the file, the error only at exit). Here every event
 * is one write(2), checked, and the file size is verified against what
 * was written; on a failure the file is cut back to its last whole event,
 * so it stays a readable log, and every later write fails too.
 *
 *   rec_log_t *w = rec_log_open(path, &err);
 *   if (rec_log_write(w, t, "CH", data, n) != 0) { stop the run: rec_log_error(w) }
 *   rec_log_close(w, &err);   // fsync and a last size check
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rec_log rec_log_t;

/* Create (truncate) path. NULL with *err set. The caller must call
 * rec_log_close(). */
rec_log_t *rec_log_open(const char *path, GError **err);

/* Append one event. 0, or a negative errno (ENOSPC, EFBIG, EIO, or EBADE
 * when the file size is not what was written); after the first failure
 * the writer is failed and every later call returns that error at once. */
int rec_log_write(rec_log_t *w, int64_t timestamp, const char *channel, const void *data, uint32_t datalen);

/* fsync, check the size once more, close. 0, or -1 with *err set (also
 * when an earlier write had failed). Frees w in any case. */
int rec_log_close(rec_log_t *w, GError **err);

int64_t rec_log_events(const rec_log_t *w); /* whole events in the file */
int64_t rec_log_bytes(const rec_log_t *w);  /* file size */
int rec_log_failed(const rec_log_t *w);     /* the negative errno of the first failure, or 0 */
/* One line on the failure ("No space left on device after 13209 events
 * (1234567 bytes)"), or "" when there is none. Owned by w. */
const char *rec_log_error(const rec_log_t *w);

#ifdef __cplusplus
}
#endif
