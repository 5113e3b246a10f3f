/* Wire-level check and peek (common/hil_msg.h) against lcm-gen's own code,
 * for every project type: random well-formed encodings built from the
 * generated layout pass the check, decode to exactly their length and
 * re-encode byte for byte (so the layout is lcm-gen's); every truncation,
 * a trailing byte, a negative count, a negative or unterminated string
 * fails it; random damage never passes the check unless lcm-gen's decoder
 * also takes the buffer whole (run under ASan: no overrun either way). */
#include <check.h>
#include <glib.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_msg.h"
#include "common/hil_node.h"

/* xorshift64*, seeded per test: the same inputs every run */
static uint64_t tr_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

typedef struct wbuf {
    uint8_t *b;
    int len, cap;
    /* where each string length and variable count sits, for the mutations */
    int str_at[256];
    int n_str;
    int count_at[64], count_size[64];
    int n_count;
} wbuf_t;

static void put(wbuf_t *w, uint64_t v, int n)
{
    if (w->len + n > w->cap) {
        w->cap = (w->len + n) * 2 + 64;
        w->b = g_realloc(w->b, (gsize)w->cap);
    }
    for (int i = n - 1; i >= 0; i--)
        w->b[w->len++] = (uint8_t)(v >> (8 * i));
}

/* A random well-formed encoding of t: counts 0..4, strings 0..12 chars. */
static void build(const hil_msg_type_t *t, uint64_t *rng, wbuf_t *w)
{
    int64_t vals[64] = {0};
    w->len = 0;
    w->n_str = w->n_count = 0;
    put(w, (uint64_t)t->get_hash(), 8);
    /* members some array is sized by: keep them small */
    int is_count[64] = {0};
    for (int i = 0; i < t->n_fields; i++)
        for (int d = 0; d < t->fields[i].ndim; d++)
            if (t->fields[i].dim_ref[d] >= 0)
                is_count[t->fields[i].dim_ref[d]] = 1;
    for (int i = 0; i < t->n_fields; i++) {
        const hil_msg_field_t *f = &t->fields[i];
        int64_t count = 1;
        for (int d = 0; d < f->ndim; d++)
            count *= f->dim_ref[d] < 0 ? f->dim[d] : vals[f->dim_ref[d]];
        for (int64_t e = 0; e < count; e++) {
            if (f->kind == HIL_FIELD_STRING) {
                int sl = (int)(tr_next(rng) % 13);
                if (w->n_str < 256)
                    w->str_at[w->n_str++] = w->len;
                put(w, (uint64_t)(sl + 1), 4);
                for (int c = 0; c < sl; c++)
                    put(w, 'a' + tr_next(rng) % 26, 1);
                put(w, 0, 1);
            } else if (f->ndim == 0 && is_count[i]) {
                vals[i] = (int64_t)(tr_next(rng) % 5);
                w->count_at[w->n_count] = w->len;
                w->count_size[w->n_count++] = f->kind & 0x0f;
                put(w, (uint64_t)vals[i], f->kind & 0x0f);
            } else if (f->kind == HIL_FIELD_F64 || f->kind == HIL_FIELD_F32) {
                /* any bit pattern is a valid float on the wire */
                put(w, tr_next(rng), f->kind & 0x0f);
            } else {
                uint64_t v = tr_next(rng);
                if (f->ndim == 0)
                    vals[i] = 0; /* not a count: value irrelevant */
                put(w, v, f->kind & 0x0f);
            }
        }
    }
}

/* lcm-gen's decoder takes buf whole and re-encodes it identically. */
static void assert_lcm_roundtrip(const hil_msg_type_t *t, const wbuf_t *w)
{
    void *msg = g_malloc0(t->size);
    int n = t->decode(w->b, 0, w->len, msg);
    ck_assert_int_eq(n, w->len);
    int sz = t->encoded_size(msg);
    ck_assert_int_eq(sz, w->len);
    uint8_t *out = g_malloc((gsize)sz);
    ck_assert_int_eq(t->encode(out, 0, sz, msg), sz);
    ck_assert_msg(memcmp(out, w->b, (size_t)sz) == 0, "%s: re-encoding differs", t->name);
    g_free(out);
    t->decode_cleanup(msg);
    g_free(msg);
}

START_TEST(wellformed_pass_and_roundtrip)
{
    uint64_t rng = 0x9e3779b97f4a7c15ULL;
    wbuf_t w = {0};
    int checked = 0;
    for (int k = 0; k < hil_msgtypes_count; k++) {
        const hil_msg_type_t *t = hil_msgtypes_all[k];
        ck_assert_int_gt(t->n_fields, 2);
        ck_assert_str_eq(t->fields[0].name, "utime");
        ck_assert_str_eq(t->fields[1].name, "seq");
        for (int it = 0; it < 300; it++) {
            build(t, &rng, &w);
            int bad = -1;
            ck_assert_msg(hil_msg_check_at(t, w.b, w.len, &bad) == HIL_MSG_OK, "%s: %s at %d", t->name,
                          hil_msg_error_name(hil_msg_check(t, w.b, w.len)), bad);
            assert_lcm_roundtrip(t, &w);
            hil_msg_peek_t pk;
            ck_assert_int_eq(hil_msg_peek(w.b, (size_t)w.len, &pk), 0);
            ck_assert_ptr_eq(pk.type, t);
            ck_assert_int_eq(pk.fingerprint, (uint64_t)t->get_hash());
            /* other types' fingerprints are refused */
            const hil_msg_type_t *other = hil_msgtypes_all[(k + 1) % hil_msgtypes_count];
            ck_assert_int_eq(hil_msg_check(other, w.b, w.len), HIL_MSG_ERR_FINGERPRINT);
            checked++;
        }
    }
    ck_assert_int_eq(checked, 300 * hil_msgtypes_count);
    g_free(w.b);
}
END_TEST

START_TEST(truncated_and_trailing_fail)
{
    uint64_t rng = 12345;
    wbuf_t w = {0};
    for (int k = 0; k < hil_msgtypes_count; k++) {
        const hil_msg_type_t *t = hil_msgtypes_all[k];
        for (int it = 0; it < 20; it++) {
            build(t, &rng, &w);
            for (int len = 0; len < w.len; len++)
                ck_assert_msg(hil_msg_check(t, w.b, len) != HIL_MSG_OK, "%s: %d of %d bytes passed", t->name, len,
                              w.len);
            put(&w, tr_next(&rng), 1);
            ck_assert_int_eq(hil_msg_check(t, w.b, w.len), HIL_MSG_ERR_TRAILING);
        }
    }
    g_free(w.b);
}
END_TEST

/* The crash of issue 7 defect 1: negative (and zero, and unterminated)
 * string lengths, and negative counts, in every type that has them. */
START_TEST(negative_lengths_fail)
{
    uint64_t rng = 777;
    wbuf_t w = {0};
    int strings = 0, counts = 0;
    for (int k = 0; k < hil_msgtypes_count; k++) {
        const hil_msg_type_t *t = hil_msgtypes_all[k];
        for (int it = 0; it < 50; it++) {
            build(t, &rng, &w);
            if (w.n_str > 0) {
                int at = w.str_at[tr_next(&rng) % (uint64_t)w.n_str];
                uint8_t keep[4];
                memcpy(keep, w.b + at, 4);
                int32_t bad[] = {-100, -1, 0, INT32_MIN};
                for (int b = 0; b < 4; b++) {
                    uint32_t v = (uint32_t)bad[b];
                    for (int i = 0; i < 4; i++)
                        w.b[at + i] = (uint8_t)(v >> (24 - 8 * i));
                    ck_assert_int_eq(hil_msg_check(t, w.b, w.len), HIL_MSG_ERR_STRING);
                }
                memcpy(w.b + at, keep, 4);
                /* unterminated: the NUL replaced */
                uint32_t sl =
                    (uint32_t)w.b[at] << 24 | (uint32_t)w.b[at + 1] << 16 | (uint32_t)w.b[at + 2] << 8 | w.b[at + 3];
                w.b[at + 4 + sl - 1] = 'x';
                ck_assert_int_eq(hil_msg_check(t, w.b, w.len), HIL_MSG_ERR_STRING);
                strings++;
            }
            build(t, &rng, &w);
            if (w.n_count > 0) {
                int c = (int)(tr_next(&rng) % (uint64_t)w.n_count);
                for (int i = 0; i < w.count_size[c]; i++)
                    w.b[w.count_at[c] + i] = 0xff; /* -1 */
                ck_assert_int_eq(hil_msg_check(t, w.b, w.len), HIL_MSG_ERR_COUNT);
                counts++;
            }
        }
    }
    ck_assert_int_gt(strings, 0);
    ck_assert_int_gt(counts, 0);
    g_free(w.b);
}
END_TEST

/* Random damage: the check never lets through what lcm-gen's decoder
 * would not take whole; where it passes, the decode is exact. */
START_TEST(random_damage_consistent)
{
    uint64_t rng = 4242;
    wbuf_t w = {0};
    int passed = 0, failed = 0;
    for (int k = 0; k < hil_msgtypes_count; k++) {
        const hil_msg_type_t *t = hil_msgtypes_all[k];
        for (int it = 0; it < 400; it++) {
            build(t, &rng, &w);
            int flips = 1 + (int)(tr_next(&rng) % 3);
            for (int f = 0; f < flips; f++)
                w.b[8 + tr_next(&rng) % (uint64_t)(w.len - 8)] ^= (uint8_t)(1u << (tr_next(&rng) % 8));
            void *msg = g_malloc0(t->size);
            int rc = hil_msg_decode(t, w.b, w.len, msg);
            if (rc == HIL_MSG_OK) {
                passed++;
                t->decode_cleanup(msg);
            } else {
                ck_assert_int_ne(rc, HIL_MSG_ERR_DECODE); /* the check caught it, not the decoder */
                failed++;
            }
            g_free(msg);
        }
    }
    ck_assert_int_gt(passed, 0); /* float bits: most flips are harmless */
    ck_assert_int_gt(failed, 0);
    g_free(w.b);
}
END_TEST

START_TEST(peek_refuses_short_and_unknown)
{
    uint8_t b[HIL_MSG_HEADER_BYTES] = {0};
    hil_msg_peek_t pk;
    ck_assert_int_eq(hil_msg_peek(b, sizeof b, &pk), -1); /* fingerprint 0: nobody's */
    ck_assert_ptr_null(pk.type);
    ck_assert_int_eq(hil_msg_peek(b, 7, &pk), -1);
    ck_assert_int_eq(hil_msg_peek(NULL, sizeof b, &pk), -1);
    uint64_t fp = (uint64_t)HIL_MSG(hil_joint_cmd_t)->get_hash();
    for (int i = 0; i < 8; i++)
        b[i] = (uint8_t)(fp >> (56 - 8 * i));
    b[8 + 7] = 5; /* utime 5 */
    b[16] = 0xff; /* seq negative */
    hil_msg_put_identity(b, INT64_C(0x0123456789abcdef), INT64_MIN + 7);
    ck_assert_int_eq(b[24], 0x01);
    ck_assert_int_eq(b[31], 0xef);
    ck_assert_int_eq(b[32], 0x80);
    ck_assert_int_eq(b[39], 7);
    ck_assert_int_eq(hil_msg_peek(b, sizeof b - 1, &pk), -1); /* the header is 72 bytes */
    ck_assert_int_eq(pk.fingerprint, fp);
    ck_assert_ptr_null(pk.mac);
    ck_assert_int_eq(hil_msg_peek(b, sizeof b, &pk), 0);
    ck_assert_ptr_eq(pk.type, HIL_MSG(hil_joint_cmd_t));
    ck_assert_int_eq(pk.utime, 5);
    ck_assert_int_lt(pk.seq, 0);
    ck_assert_int_eq(pk.run_id, INT64_C(0x0123456789abcdef));
    ck_assert_int_eq(pk.sender, INT64_MIN + 7);
    ck_assert_ptr_eq(pk.mac, b + HIL_MSG_OFF_MAC);
    ck_assert_int_eq(hil_msg_check(NULL, b, 24), HIL_MSG_ERR_ARGS);
    ck_assert_int_eq(hil_msg_check(HIL_MSG(hil_joint_cmd_t), b, -1), HIL_MSG_ERR_ARGS);
}
END_TEST

/* The header every type shares is where hil_msg_peek() reads it: for every
 * type, a message whose struct fields hold random identity values encodes
 * them at the offsets peek uses. */
START_TEST(header_offsets_match_every_type)
{
    uint64_t rng = 0x243f6a8885a308d3ULL;
    wbuf_t w = {0};
    for (int k = 0; k < hil_msgtypes_count; k++) {
        const hil_msg_type_t *t = hil_msgtypes_all[k];
        ck_assert_int_ge(t->n_fields, 5);
        ck_assert_str_eq(t->fields[2].name, "run_id");
        ck_assert_str_eq(t->fields[3].name, "sender");
        ck_assert_str_eq(t->fields[4].name, "mac");
        ck_assert_int_eq(t->fields[4].dim[0], HIL_MSG_MAC_BYTES);
        for (int it = 0; it < 20; it++) {
            build(t, &rng, &w);
            void *msg = g_malloc0(t->size);
            ck_assert_int_eq(hil_msg_decode(t, w.b, w.len, msg), 0);
            hil_msg_peek_t pk;
            ck_assert_int_eq(hil_msg_peek(w.b, (size_t)w.len, &pk), 0);
            /* the struct: utime, seq, run_id, sender follow one another */
            int64_t v[4];
            memcpy(v, (const char *)msg + t->utime_offset, sizeof v);
            ck_assert_int_eq(v[0], pk.utime);
            ck_assert_int_eq(v[1], pk.seq);
            ck_assert_int_eq(v[2], pk.run_id);
            ck_assert_int_eq(v[3], pk.sender);
            ck_assert_int_eq(memcmp((const char *)msg + t->utime_offset + sizeof v, pk.mac, HIL_MSG_MAC_BYTES), 0);
            t->decode_cleanup(msg);
            g_free(msg);
        }
    }
    g_free(w.b);
}
END_TEST

static Suite *msg_suite(void)
{
    Suite *s = suite_create("msg");
    TCase *tc = tcase_create("wire");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, wellformed_pass_and_roundtrip);
    tcase_add_test(tc, truncated_and_trailing_fail);
    tcase_add_test(tc, negative_lengths_fail);
    tcase_add_test(tc, random_damage_consistent);
    tcase_add_test(tc, peek_refuses_short_and_unknown);
    tcase_add_test(tc, header_offsets_match_every_type);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(msg_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
