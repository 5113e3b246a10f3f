/* libFuzzer target: the robust log reader (common/hil_log.h) and what a log
 * reader does with each event (peek, then hil_msg_decode by fingerprint).
 * Invariants checked: events and damaged stretches tile the input exactly,
 * in order, and reading always ends. */
#include <stdint.h>
#include <string.h>

#include "common/hil_log.h"
#include "common/hil_msg.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    hil_log_t *log = hil_log_open_mem(data, size);
    hil_log_event_t ev;
    int64_t covered = 0;
    int rc;
    while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (rc == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            if (d->offset != covered || d->length <= 0)
                __builtin_trap();
            covered += d->length;
            continue;
        }
        if (ev.offset != covered || (int64_t)strlen(ev.channel) > ev.channellen)
            __builtin_trap();
        covered += HIL_LOG_HEADER_SIZE + ev.channellen + ev.datalen;
        hil_msg_peek_t pk;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) == 0) {
            void *msg = g_malloc0(pk.type->size);
            if (hil_msg_decode(pk.type, ev.data, ev.datalen, msg) == HIL_MSG_OK)
                pk.type->decode_cleanup(msg);
            g_free(msg);
        }
    }
    if (covered != (int64_t)size)
        __builtin_trap();
    hil_log_close(log);
    return 0;
}
