/* One validation vocabulary: the reasons a core or a handler rejects an
 * input. Cores return them (no LCM needed to include this), shells pass
 * them straight to the node's reject counters (common/hil_node.h), and the
 * values index heartbeat_t.rejects (REJECT_* there). */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hil_reject {
    HIL_ACCEPT = -1,
    HIL_REJECT_DECODE = 0,
    HIL_REJECT_FINGERPRINT = 1,
    HIL_REJECT_NONFINITE = 2,
    HIL_REJECT_RANGE = 3,
    HIL_REJECT_SIZE = 4,
    HIL_REJECT_DUPLICATE = 5,
    HIL_REJECT_REORDER = 6,
    HIL_REJECT_STALE = 7,
    HIL_REJECT_FUTURE = 8,       /* utime more than the tolerance ahead of the local clock */
    HIL_REJECT_SEQ_JUMP = 9,     /* seq far ahead of the last accepted (one forged 2^50 must not silence a producer) */
    HIL_REJECT_OVERFLOW = 10,    /* lockstep hold-back memory full */
    HIL_REJECT_FOREIGN_RUN = 11, /* run_id of another run (this process is in a run: HIL_RUN_ID) */
    HIL_REJECT_SECOND_PUBLISHER = 12, /* a command channel's message from a sender other than its owner */
    HIL_REJECT_TAG_ID = 13,           /* a camera pose naming a tag id outside the bundle */
    HIL_REJECT_JUMP = 14,             /* a pose farther from the last accepted one than motion and drift allow */
    HIL_REJECT_RATE = 15,             /* its source above the channel's declared rate (common/hil_inflow.h) */
    HIL_REJECT_QUEUE = 16,            /* the oldest of a full channel queue (common/hil_inflow.h) */
    HIL_REJECT_BAD_MAC = 17,          /* authenticated bus: the MAC is missing or wrong (common/hil_auth.h) */
    HIL_REJECT_COV_FLOOR = 18, /* a camera pose's covariance below what the camera can have (camera/pose_floor.h) */
    HIL_REJECT_N = 19
} hil_reject_t;

/* A message stamped utime (us) is stale at now (us) when it is further
 * than max_age_s seconds from now, either way (another host's clock, a
 * replayed log). */
static inline int hil_is_stale(int64_t now, int64_t utime, double max_age_s)
{
    double age = (double)(now - utime) * 1e-6;
    return age > max_age_s || age < -max_age_s;
}

#ifdef __cplusplus
}
#endif
