/* The project's LCM messages at the wire level: validate a buffer before
 * lcm-gen's decoder sees it, and peek at the header every type shares.
 *
 * Why: LCM 1.3.1's generated string decoder copies a negative length as a
 * huge count, and an unterminated string is copied as is, so one crafted
 * message crashes (or overreads in) any process that decodes it. Every
 * reader of the bus or of a log decodes through hil_msg_decode() (the
 * node's subscriptions do), never through X_decode() directly.
 *
 * The wire layout of each type comes from lcm-gen's own parser at build
 * time (tools/gen-msgtypes.sh): HIL_MSG(T)->fields. No LCM handle, no
 * allocation: safe on any bytes. */
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "common/hil_node.h"
#include "lcmtypes/hil_msgtype.h" /* hil_msg_field_t, HIL_FIELD_* */

#ifdef __cplusplus
extern "C" {
#endif

/* hil_msg_check() results: 0, or one of these (negative). */
#define HIL_MSG_OK 0
#define HIL_MSG_ERR_TRUNCATED (-1)   /* shorter than its own counts say */
#define HIL_MSG_ERR_FINGERPRINT (-2) /* not this type */
#define HIL_MSG_ERR_COUNT (-3)       /* a negative array count */
#define HIL_MSG_ERR_STRING (-4)      /* string length < 1 or no terminating NUL */
#define HIL_MSG_ERR_TRAILING (-5)    /* bytes after the message (no encoder writes them) */
#define HIL_MSG_ERR_DECODE (-6)      /* lcm-gen's decoder failed after the check passed */
#define HIL_MSG_ERR_ARGS (-7)        /* NULL buffer or type, negative length */

/* 0 when buf[0..len) is exactly one well-formed encoding of t (fingerprint
 * included), else HIL_MSG_ERR_*. Then t->decode() on it cannot overrun, and
 * every allocation it makes is bounded by len. */
int hil_msg_check(const hil_msg_type_t *t, const void *buf, int len);
/* The same; *bad_offset (may be NULL) gets the byte offset of the member
 * at fault (0 for the fingerprint, len for trailing bytes). */
int hil_msg_check_at(const hil_msg_type_t *t, const void *buf, int len, int *bad_offset);
/* "truncated", "fingerprint", "count", "string", "trailing", "decode",
 * "args"; "ok" for 0. Static strings. */
const char *hil_msg_error_name(int err);

/* hil_msg_check() then t->decode() into msg (t->size bytes). 0: the caller
 * must call t->decode_cleanup(msg); negative HIL_MSG_ERR_*: nothing to clean
 * up. */
int hil_msg_decode(const hil_msg_type_t *t, const void *buf, int len, void *msg);

/* The header every project type starts with (HIL_MSG_HEADER_BYTES),
 * big-endian: 8-byte fingerprint, int64 utime, int64 seq, int64 run_id,
 * int64 sender, int8 mac[32] (lcmtypes/X.lcm; the node fills run_id,
 * sender and mac at publish: docs/ARCHITECTURE.md, "Identity"). */
#define HIL_MSG_OFF_UTIME 8
#define HIL_MSG_OFF_SEQ 16
#define HIL_MSG_OFF_RUN_ID 24
#define HIL_MSG_OFF_SENDER 32
#define HIL_MSG_OFF_MAC 40
#define HIL_MSG_MAC_BYTES 32
#define HIL_MSG_HEADER_BYTES 72
typedef struct hil_msg_peek {
    uint64_t fingerprint;
    const hil_msg_type_t *type; /* NULL: not a project type */
    int64_t utime;
    int64_t seq;
    int64_t run_id;
    int64_t sender;
    const uint8_t *mac; /* HIL_MSG_MAC_BYTES bytes inside buf; NULL when peek fails */
} hil_msg_peek_t;

/* Fill *out from buf: 0 when buf is at least HIL_MSG_HEADER_BYTES long with
 * the fingerprint of one of the project's types (hil_msgtypes_all); -1
 * otherwise (then fingerprint is set if len >= 8, type and mac are NULL,
 * the integers 0). Does not validate the rest of the buffer. */
int hil_msg_peek(const void *buf, size_t len, hil_msg_peek_t *out);

/* Write run_id and sender into an encoded project message (buf at least
 * HIL_MSG_HEADER_BYTES long), big-endian at their offsets. */
void hil_msg_put_identity(void *buf, int64_t run_id, int64_t sender);

/* The bytes of buf that say what a message is, leaving out who sent it in
 * which run: for a project type (hil_msg_peek() succeeds) the fingerprint
 * and utime, seq, then everything from HIL_MSG_HEADER_BYTES on, i.e. bytes
 * 24..72 (run_id, sender, mac) masked; any other buffer whole. Two
 * lockstep runs of the same set publish the same masked bytes. The two
 * spans: [0, *len1) and [off2, len) (len2 = len - off2; 0 for a non-project
 * buffer). */
void hil_msg_masked_spans(const void *buf, size_t len, size_t *len1, size_t *off2);
/* Do a and b say the same apart from identity (hil_msg_masked_spans())? */
int hil_msg_same_masked(const void *a, size_t alen, const void *b, size_t blen);

/* The project type with this wire fingerprint, or NULL. */
const hil_msg_type_t *hil_msg_type_by_fingerprint(uint64_t fingerprint);

#ifdef __cplusplus
}
#endif
