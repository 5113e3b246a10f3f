/* libFuzzer target: every decoder path of the node library (common/hil_node.c)
 * on hostile bytes. One node per path, on memq:// (in-process):
 *  - typed subscriptions of every project type, no fence (hil_msg_check,
 *    lcm-gen's decoder, the future-stamp check, sequence tracking);
 *  - the same with the lockstep fence on and a raw subscription (held
 *    back, released by fence_allow with fuzzed seqs, dropped as stale,
 *    bounded hold-back).
 * Input: byte 0 picks the type/channel, byte 1 the path and options, the
 * rest is the message (with bit 0x4 of byte 1 its fingerprint is forced to
 * the type's, so that the fuzzer reaches the members quickly). Handlers
 * re-encode what they get: an unterminated string or a count that does not
 * match its array would show under ASan. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_msg.h"
#include "common/hil_fence.h"
#include "common/hil_node.h"

static hil_node_t *plain, *fenced;
static int64_t fake_now = 1000000000;
static int64_t tick;

static int64_t now_cb(void *user) { return *(int64_t *)user; }

static hil_reject_t on_msg(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_msg_type_t *t = user;
    int n = t->encoded_size(msg);
    if (n > 0 && n < (1 << 24)) {
        uint8_t *b = g_malloc((gsize)n);
        if (t->encode(b, 0, n, msg) != n)
            __builtin_trap(); /* what decoded must encode */
        g_free(b);
    }
    return (n & 1) ? HIL_ACCEPT : HIL_REJECT_RANGE;
}

static void on_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    (void)user;
    hil_msg_peek_t pk;
    (void)hil_msg_peek(rbuf->data, rbuf->data_size, &pk);
}

static char chan[64][16];

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    plain = hil_node_create("fuzz-node", "memq://", NULL);
    fenced = hil_node_create("fuzz-fence", "memq://", NULL);
    if (!plain || !fenced)
        return 1;
    for (int i = 0; i < hil_msgtypes_count && i < 64; i++) {
        snprintf(chan[i], sizeof chan[i], "T%d", i);
        const hil_msg_type_t *t = hil_msgtypes_all[i];
        hil_node_subscribe(plain, chan[i], t, on_msg, (void *)t);
        hil_node_subscribe_flags(plain, chan[i], t, HIL_SUB_NO_SEQ_CHECK, on_msg, (void *)t);
        hil_node_subscribe(fenced, chan[i], t, on_msg, (void *)t);
    }
    hil_node_subscribe_raw(fenced, "T.*", on_raw, NULL);
    hil_node_set_clock(plain, now_cb, &fake_now);
    hil_node_set_clock(fenced, now_cb, &fake_now);
    hil_node_set_hold_limit(fenced, 64, 1 << 16);
    hil_node_fence_enable(fenced);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2 || !plain)
        return 0;
    int k = data[0] % hil_msgtypes_count;
    uint8_t mode = data[1];
    size_t n = size - 2;
    uint8_t *msg = g_malloc(n ? n : 1);
    memcpy(msg, data + 2, n);
    if ((mode & 0x4) && n >= 8) {
        uint64_t h = (uint64_t)hil_msgtypes_all[k]->get_hash();
        for (int i = 0; i < 8; i++)
            msg[i] = (uint8_t)(h >> (56 - 8 * i));
    }
    hil_node_t *node = (mode & 0x1) ? fenced : plain;
    lcm_publish(hil_node_lcm(node), chan[k], msg, (unsigned)n);
    while (hil_node_handle(node, 0) > 0)
        ;
    if (mode & 0x1) {
        /* a tick: allow the channel up to the message's own seq (or not) */
        hil_msg_peek_t pk;
        int64_t seq = hil_msg_peek(msg, n, &pk) == 0 ? pk.seq : (int64_t)mode;
        if ((mode & 0x8) && seq > INT64_MIN) /* the harness's own arithmetic must not overflow */
            seq -= 1;
        char *chs[] = {chan[k]};
        hil_node_fence_allow(fenced, (mode & 0x10) ? 1 : 0, chs, &seq, ++tick);
        (void)hil_node_fence_satisfied(fenced, 1, chs, &seq, NULL);
    }
    if (mode & 0x20)
        fake_now += 1000;
    g_free(msg);
    return 0;
}
