/* Wire-level check and peek of the project's messages (common/hil_msg.h). */
#include "common/hil_msg.h"

#include <string.h>

static uint64_t be_u(const uint8_t *b, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v = (v << 8) | b[i];
    return v;
}

/* A big-endian signed integer of n bytes. */
static int64_t be_s(const uint8_t *b, int n)
{
    uint64_t v = be_u(b, n);
    if (n < 8 && (v >> (8 * n - 1)) & 1)
        v |= ~(uint64_t)0 << (8 * n);
    return (int64_t)v;
}

static int kind_size(int kind) { return kind == HIL_FIELD_STRING ? 0 : (kind & 0x0f); }

static int fail(int *bad_offset, int at, int err)
{
    if (bad_offset)
        *bad_offset = at;
    return err;
}

int hil_msg_check_at(const hil_msg_type_t *t, const void *buf, int len, int *bad_offset)
{
    if (!t || !buf || len < 0)
        return fail(bad_offset, 0, HIL_MSG_ERR_ARGS);
    const uint8_t *b = buf;
    if (len < 8)
        return fail(bad_offset, 0, HIL_MSG_ERR_TRUNCATED);
    if (be_u(b, 8) != (uint64_t)t->get_hash())
        return fail(bad_offset, 0, HIL_MSG_ERR_FINGERPRINT);

    /* values of the integer scalars so far: array counts refer to them */
    int64_t vals[64];
    if (t->n_fields > (int)(sizeof vals / sizeof vals[0]))
        return fail(bad_offset, 0, HIL_MSG_ERR_ARGS);
    int pos = 8;
    for (int i = 0; i < t->n_fields; i++) {
        const hil_msg_field_t *f = &t->fields[i];
        int64_t count = 1;
        for (int d = 0; d < f->ndim; d++) {
            int64_t n = f->dim_ref[d] < 0 ? f->dim[d] : vals[f->dim_ref[d]];
            if (n < 0)
                return fail(bad_offset, pos, HIL_MSG_ERR_COUNT);
            count *= n;
            if (count > len) /* every element takes at least one byte */
                return fail(bad_offset, pos, HIL_MSG_ERR_TRUNCATED);
        }
        vals[i] = 0;
        if (f->kind == HIL_FIELD_STRING) {
            for (int64_t e = 0; e < count; e++) {
                if (len - pos < 4)
                    return fail(bad_offset, pos, HIL_MSG_ERR_TRUNCATED);
                int64_t sl = be_s(b + pos, 4);
                if (sl < 1)
                    return fail(bad_offset, pos, HIL_MSG_ERR_STRING);
                if (sl > len - pos - 4)
                    return fail(bad_offset, pos, HIL_MSG_ERR_TRUNCATED);
                if (b[pos + 4 + sl - 1] != 0)
                    return fail(bad_offset, pos, HIL_MSG_ERR_STRING);
                pos += 4 + (int)sl;
            }
            continue;
        }
        int es = kind_size(f->kind);
        if (count * es > len - pos)
            return fail(bad_offset, pos, HIL_MSG_ERR_TRUNCATED);
        if (f->ndim == 0 && f->kind <= HIL_FIELD_I64)
            vals[i] = be_s(b + pos, es);
        pos += (int)(count * es);
    }
    if (pos != len)
        return fail(bad_offset, pos, HIL_MSG_ERR_TRAILING);
    return HIL_MSG_OK;
}

int hil_msg_check(const hil_msg_type_t *t, const void *buf, int len) { return hil_msg_check_at(t, buf, len, NULL); }

const char *hil_msg_error_name(int err)
{
    switch (err) {
    case HIL_MSG_OK: return "ok";
    case HIL_MSG_ERR_TRUNCATED: return "truncated";
    case HIL_MSG_ERR_FINGERPRINT: return "fingerprint";
    case HIL_MSG_ERR_COUNT: return "count";
    case HIL_MSG_ERR_STRING: return "string";
    case HIL_MSG_ERR_TRAILING: return "trailing";
    case HIL_MSG_ERR_DECODE: return "decode";
    case HIL_MSG_ERR_ARGS: return "args";
    default: return "unknown";
    }
}

int hil_msg_decode(const hil_msg_type_t *t, const void *buf, int len, void *msg)
{
    int rc = hil_msg_check(t, buf, len);
    if (rc != HIL_MSG_OK)
        return rc;
    int n = t->decode(buf, 0, len, msg);
    if (n < 0)
        return HIL_MSG_ERR_DECODE;
    if (n != len) {
        t->decode_cleanup(msg);
        return HIL_MSG_ERR_TRAILING;
    }
    return HIL_MSG_OK;
}

const hil_msg_type_t *hil_msg_type_by_fingerprint(uint64_t fingerprint)
{
    for (int i = 0; i < hil_msgtypes_count; i++)
        if ((uint64_t)hil_msgtypes_all[i]->get_hash() == fingerprint)
            return hil_msgtypes_all[i];
    return NULL;
}

int hil_msg_peek(const void *buf, size_t len, hil_msg_peek_t *out)
{
    memset(out, 0, sizeof *out);
    if (!buf || len < 8)
        return -1;
    const uint8_t *b = buf;
    out->fingerprint = be_u(b, 8);
    if (len < HIL_MSG_HEADER_BYTES)
        return -1;
    out->type = hil_msg_type_by_fingerprint(out->fingerprint);
    if (!out->type)
        return -1;
    out->utime = be_s(b + HIL_MSG_OFF_UTIME, 8);
    out->seq = be_s(b + HIL_MSG_OFF_SEQ, 8);
    out->run_id = be_s(b + HIL_MSG_OFF_RUN_ID, 8);
    out->sender = be_s(b + HIL_MSG_OFF_SENDER, 8);
    out->mac = b + HIL_MSG_OFF_MAC;
    return 0;
}

static void put_be64(uint8_t *b, uint64_t v)
{
    for (int i = 7; i >= 0; i--, v >>= 8)
        b[i] = (uint8_t)v;
}

void hil_msg_put_identity(void *buf, int64_t run_id, int64_t sender)
{
    uint8_t *b = buf;
    put_be64(b + HIL_MSG_OFF_RUN_ID, (uint64_t)run_id);
    put_be64(b + HIL_MSG_OFF_SENDER, (uint64_t)sender);
}

void hil_msg_masked_spans(const void *buf, size_t len, size_t *len1, size_t *off2)
{
    hil_msg_peek_t pk;
    if (hil_msg_peek(buf, len, &pk) == 0) {
        *len1 = HIL_MSG_OFF_RUN_ID;
        *off2 = HIL_MSG_HEADER_BYTES;
    } else {
        *len1 = len;
        *off2 = len;
    }
}

int hil_msg_same_masked(const void *a, size_t alen, const void *b, size_t blen)
{
    size_t a1, a2, b1, b2;
    hil_msg_masked_spans(a, alen, &a1, &a2);
    hil_msg_masked_spans(b, blen, &b1, &b2);
    const uint8_t *x = a, *y = b;
    return alen == blen && a1 == b1 && a2 == b2 && memcmp(x, y, a1) == 0 && memcmp(x + a2, y + b2, alen - a2) == 0;
}
