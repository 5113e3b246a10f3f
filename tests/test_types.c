/* Every generated LCM type, through its hil_msg_type_t descriptor
 * (build/gen/c/hil/hil_msgtypes.h): encode/decode round trip with every
 * field filled, every truncation rejected, a wrong fingerprint rejected. */
#include <check.h>
#include <glib.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_node.h"
#include "hil/hil_camera_image_t.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_clock_ack_t.h"
#include "hil/hil_clock_tick_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_rig_fault_t.h"

static uint8_t image_data[37];
static int32_t tag_ids[3] = {7, -12, 586};
static char name_a[] = "participant-a";
static char name_b[] = "why: RIG_STATE stale";
static char chan_a[] = "PLANT_TRUTH", chan_b[] = "JOINT_TORQUE";
static char *channels[] = {chan_a, chan_b};
static int64_t seqs[] = {41, 7};

/* Random bytes everywhere (every field non-zero, NaN bit patterns too: LCM
 * copies doubles bit for bit), then valid pointers and counts for the
 * variable-length fields. A new type with such fields must be added here,
 * or the encode below crashes on a random pointer. */
static void fill(const hil_msg_type_t *t, void *msg, GRand *rng)
{
    uint8_t *b = msg;
    for (size_t i = 0; i < t->size; i++)
        b[i] = (uint8_t)g_rand_int_range(rng, 1, 256);
    if (t == HIL_MSG(hil_camera_image_t)) {
        hil_camera_image_t *m = msg;
        for (size_t i = 0; i < sizeof image_data; i++)
            image_data[i] = (uint8_t)g_rand_int(rng);
        m->size = (int32_t)sizeof image_data;
        m->data = image_data;
    } else if (t == HIL_MSG(hil_camera_pose_t)) {
        hil_camera_pose_t *m = msg;
        m->n_tags = 3;
        m->tag_ids = tag_ids;
    } else if (t == HIL_MSG(hil_clock_ack_t)) {
        hil_clock_ack_t *m = msg;
        m->name = name_a;
        m->n_pub = 2;
        m->pub_channel = channels;
        m->pub_seq = seqs;
    } else if (t == HIL_MSG(hil_clock_tick_t)) {
        hil_clock_tick_t *m = msg;
        m->n_fence = 2;
        m->fence_channel = channels;
        m->fence_seq = seqs;
    } else if (t == HIL_MSG(hil_heartbeat_t)) {
        ((hil_heartbeat_t *)msg)->name = name_a;
        ((hil_heartbeat_t *)msg)->detail = name_b;
    } else if (t == HIL_MSG(hil_rig_fault_t)) {
        ((hil_rig_fault_t *)msg)->text = name_b;
    }
}

static uint8_t *encode(const hil_msg_type_t *t, const void *msg, int *n)
{
    *n = t->encoded_size(msg);
    ck_assert_int_gt(*n, 8);
    uint8_t *buf = g_malloc((gsize)*n);
    ck_assert_int_eq(t->encode(buf, 0, *n, msg), *n);
    return buf;
}

static int64_t field_i64(const void *msg, size_t off)
{
    int64_t v;
    memcpy(&v, (const char *)msg + off, sizeof v);
    return v;
}

START_TEST(descriptors_complete)
{
    ck_assert_int_eq(hil_msgtypes_count, 16);
    for (int i = 0; i < hil_msgtypes_count; i++) {
        const hil_msg_type_t *t = hil_msgtypes_all[i];
        ck_assert_ptr_nonnull(t->name);
        ck_assert_msg(strncmp(t->name, "hil_", 4) == 0, "%s", t->name);
        ck_assert_uint_eq(t->utime_offset, 0);
        ck_assert_uint_eq(t->seq_offset, 8);
        ck_assert_msg(t->get_hash() != 0, "%s", t->name);
        for (int j = 0; j < i; j++)
            ck_assert_msg(t->get_hash() != hil_msgtypes_all[j]->get_hash(), "%s", t->name);
    }
    ck_assert_ptr_eq(HIL_MSG(hil_clock_ack_t), &hil_msgtype_hil_clock_ack_t);
}
END_TEST

START_TEST(round_trip)
{
    const hil_msg_type_t *t = hil_msgtypes_all[_i];
    GRand *rng = g_rand_new_with_seed(1383u + (guint32)_i);
    void *msg = g_malloc0(t->size);
    fill(t, msg, rng);
    int n;
    uint8_t *buf = encode(t, msg, &n);

    void *back = g_malloc0(t->size);
    ck_assert_int_eq(t->decode(buf, 0, n, back), n);
    ck_assert_int_eq(field_i64(back, t->utime_offset), field_i64(msg, t->utime_offset));
    ck_assert_int_eq(field_i64(back, t->seq_offset), field_i64(msg, t->seq_offset));
    int n2;
    uint8_t *buf2 = encode(t, back, &n2);
    ck_assert_int_eq(n2, n);
    ck_assert_msg(memcmp(buf, buf2, (size_t)n) == 0, "%s: re-encoding differs", t->name);

    t->decode_cleanup(back);
    g_free(buf);
    g_free(buf2);
    g_free(back);
    g_free(msg);
    g_rand_free(rng);
}
END_TEST

START_TEST(every_truncation_rejected)
{
    const hil_msg_type_t *t = hil_msgtypes_all[_i];
    GRand *rng = g_rand_new_with_seed(77u + (guint32)_i);
    void *msg = g_malloc0(t->size);
    fill(t, msg, rng);
    int n;
    uint8_t *buf = encode(t, msg, &n);
    void *back = g_malloc0(t->size);
    for (int len = 0; len < n; len++) {
        /* an exact-size copy, so that ASan sees any read past the end */
        uint8_t *cut = g_memdup2(buf, (gsize)len);
        ck_assert_msg(t->decode(cut, 0, len, back) < 0, "%s: decoded from %d of %d bytes", t->name, len, n);
        g_free(cut);
    }
    g_free(back);
    g_free(buf);
    g_free(msg);
    g_rand_free(rng);
}
END_TEST

START_TEST(wrong_fingerprint_rejected)
{
    const hil_msg_type_t *t = hil_msgtypes_all[_i];
    GRand *rng = g_rand_new_with_seed(5u + (guint32)_i);
    void *msg = g_malloc0(t->size);
    fill(t, msg, rng);
    int n;
    uint8_t *buf = encode(t, msg, &n);
    void *back = g_malloc0(t->size);
    for (int byte = 0; byte < 8; byte++) {
        buf[byte] ^= 0x10;
        ck_assert_msg(t->decode(buf, 0, n, back) < 0, "%s: fingerprint byte %d", t->name, byte);
        buf[byte] ^= 0x10;
    }
    /* another type's fingerprint on this body */
    const hil_msg_type_t *other = hil_msgtypes_all[(_i + 1) % hil_msgtypes_count];
    uint64_t h = (uint64_t)other->get_hash();
    for (int byte = 0; byte < 8; byte++)
        buf[byte] = (uint8_t)(h >> (56 - 8 * byte));
    ck_assert_int_lt(t->decode(buf, 0, n, back), 0);
    g_free(back);
    g_free(buf);
    g_free(msg);
    g_rand_free(rng);
}
END_TEST

/* A variable-length count larger than the buffer: rejected, nothing leaks
 * (ASan build). */
START_TEST(bad_array_length_rejected)
{
    hil_camera_pose_t m;
    memset(&m, 0, sizeof m);
    m.n_tags = 3;
    m.tag_ids = tag_ids;
    int n;
    uint8_t *buf = encode(HIL_MSG(hil_camera_pose_t), &m, &n);
    /* n_tags sits after the 72-byte header (common/hil_msg.h), frame_seq(8), status(1), big-endian int16 */
    buf[81] = 0x7f;
    buf[82] = 0xff;
    hil_camera_pose_t back;
    ck_assert_int_lt(HIL_MSG(hil_camera_pose_t)->decode(buf, 0, n, &back), 0);
    g_free(buf);

    hil_clock_ack_t a = {.utime = 1, .seq = 2, .name = name_a, .next_utime = 3};
    buf = encode(HIL_MSG(hil_clock_ack_t), &a, &n);
    buf[72 + 3] = 0x60; /* string length (incl. NUL) now 0x60 + ... > remaining */
    hil_clock_ack_t aback;
    ck_assert_int_lt(HIL_MSG(hil_clock_ack_t)->decode(buf, 0, n, &aback), 0);
    g_free(buf);
}
END_TEST

static Suite *types_suite(void)
{
    Suite *s = suite_create("types");
    TCase *tc = tcase_create("descriptors");
    tcase_add_test(tc, descriptors_complete);
    tcase_add_loop_test(tc, round_trip, 0, hil_msgtypes_count);
    tcase_add_loop_test(tc, every_truncation_rejected, 0, hil_msgtypes_count);
    tcase_add_loop_test(tc, wrong_fingerprint_rejected, 0, hil_msgtypes_count);
    tcase_add_test(tc, bad_array_length_rejected);
    tcase_set_timeout(tc, 30);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(types_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
