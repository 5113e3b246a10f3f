/* A list of (channel, seq) pairs that keeps, per channel, the largest seq
 * and hands them out sorted by channel name: what a lockstep ack reports as
 * published and what a tick's fence allows (docs/LOCKSTEP.md, "Fence").
 * Sorted so that the payloads built from it do not depend on hashing. Pure
 * GLib, no LCM. */
#pragma once

#include <glib.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_seqlist hil_seqlist_t;

/* The caller must call hil_seqlist_destroy(). */
hil_seqlist_t *hil_seqlist_create(void);
void hil_seqlist_destroy(hil_seqlist_t *l);

/* Note seq on channel (kept if larger than the one noted before). */
void hil_seqlist_add(hil_seqlist_t *l, const char *channel, int64_t seq);
/* Number of channels noted since the last take. */
int hil_seqlist_len(const hil_seqlist_t *l);

/* Move what was noted into the sorted arrays (*channels, *seqs; they belong
 * to l and stay valid until the next take or destroy) and start empty
 * again. Returns their length. */
int hil_seqlist_take(hil_seqlist_t *l, char *const **channels, const int64_t **seqs);

#ifdef __cplusplus
}
#endif
