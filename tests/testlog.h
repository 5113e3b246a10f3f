/* Writing lcm-logger files in tests, for the tools that read a recorded run
 * (test_report, test_chainnoise): one event, or one message encoded through
 * its type's descriptor (HIL_MSG(T)). lcm_eventlog_write_event() numbers
 * the events itself. Header-only (static). */
#pragma once

#include <check.h>
#include <glib.h>
#include <lcm/eventlog.h>
#include <stdint.h>
#include <string.h>

#include "common/hil_node.h"
#include "hil/hil_msgtypes.h"
#include "hil/hil_plant_truth_t.h"

/* One event: channel, the encoded message, the log's timestamp (us). */
static inline void testlog_event(lcm_eventlog_t *log, const char *channel, const void *buf, int len, int64_t timestamp)
{
    lcm_eventlog_event_t ev = {.timestamp = timestamp,
                               .channellen = (int32_t)strlen(channel),
                               .datalen = len,
                               .channel = (char *)channel,
                               .data = (void *)buf};
    ck_assert_int_eq(lcm_eventlog_write_event(log, &ev), 0);
}

/* msg of type (HIL_MSG(T)) on channel, encoded, at the log's timestamp (us). */
static inline void testlog_msg(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg,
                               int64_t timestamp)
{
    int len = type->encoded_size(msg);
    char *buf = g_malloc((gsize)len);
    ck_assert_int_eq(type->encode(buf, 0, len, msg), len);
    testlog_event(log, channel, buf, len, timestamp);
    g_free(buf);
}

/* A PLANT_TRUTH message, logged at its own stamp. */
static inline void testlog_truth(lcm_eventlog_t *log, const hil_plant_truth_t *m)
{
    testlog_msg(log, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), m, m->utime);
}
