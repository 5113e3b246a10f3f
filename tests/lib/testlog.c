/* Writing lcm-logger files in tests (tests/testlog.h). */
#include "tests/testlog.h"

void testlog_event(lcm_eventlog_t *log, const char *channel, const void *buf, int len, int64_t timestamp)
{
    lcm_eventlog_event_t ev = {.timestamp = timestamp,
                               .channellen = (int32_t)strlen(channel),
                               .datalen = len,
                               .channel = (char *)channel,
                               .data = (void *)buf};
    ck_assert_int_eq(lcm_eventlog_write_event(log, &ev), 0);
}

void testlog_msg(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg,
                 int64_t timestamp)
{
    int len = type->encoded_size(msg);
    char *buf = g_malloc((gsize)len);
    ck_assert_int_eq(type->encode(buf, 0, len, msg), len);
    testlog_event(log, channel, buf, len, timestamp);
    g_free(buf);
}

void testlog_truth(lcm_eventlog_t *log, const hil_plant_truth_t *m)
{
    testlog_msg(log, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), m, m->utime);
}
