/* Writing lcm-logger files in tests, for the tools that read a recorded run
 * (test_report, test_chainnoise): one event, or one message encoded through
 * its type's descriptor (HIL_MSG(T)). lcm_eventlog_write_event() numbers
 * the events itself. The bodies: tests/lib/testlog.c (libtesthelp.a). */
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
void testlog_event(lcm_eventlog_t *log, const char *channel, const void *buf, int len, int64_t timestamp);

/* msg of type (HIL_MSG(T)) on channel, encoded, at the log's timestamp (us). */
void testlog_msg(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg,
                 int64_t timestamp);

/* A PLANT_TRUTH message, logged at its own stamp. */
void testlog_truth(lcm_eventlog_t *log, const hil_plant_truth_t *m);
