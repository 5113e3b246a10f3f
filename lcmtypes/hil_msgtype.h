/* The types layer, below common: what every generated message type
 * describes of itself (tools/gen-msgtypes.sh writes one hil_msg_type_t per
 * lcmtypes/X.lcm into build/gen/c/hil_msgtypes.c, declared in
 * hil/hil_msgtypes.h). The generated code needs nothing but this header
 * and lcm-gen's; the node library (common/hil_node.h) and the wire check
 * (common/hil_msg.h) build on it. */
#pragma once

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Wire kinds of a member (LCM: byte and boolean are one byte). */
typedef enum hil_field_kind {
    HIL_FIELD_I8 = 1,
    HIL_FIELD_I16 = 2,
    HIL_FIELD_I32 = 4,
    HIL_FIELD_I64 = 8,
    HIL_FIELD_F32 = 0x14,
    HIL_FIELD_F64 = 0x18,
    HIL_FIELD_STRING = 0x20,
} hil_field_kind_t;

#define HIL_FIELD_MAX_DIMS 4

/* One member of a type, in wire order. dim[i] is a fixed size when
 * dim_ref[i] < 0, else the size is the value of member dim_ref[i] (an
 * integer scalar earlier in the type). */
typedef struct hil_msg_field {
    const char *name;
    int kind;
    int ndim;
    int32_t dim[HIL_FIELD_MAX_DIMS];
    int16_t dim_ref[HIL_FIELD_MAX_DIMS];
} hil_msg_field_t;

/* An lcm-gen C type, described for generic decoding and encoding. The
 * descriptors are generated per type at build time (tools/gen-msgtypes.sh,
 * build/gen/c/hil/hil_msgtypes.h) with properly typed wrappers, so nothing
 * is called through a cast function pointer. Use HIL_MSG(hil_joint_cmd_t)
 * (common/hil_node.h).
 *
 * decode() zeroes *msg first and, when it fails, releases what it had
 * allocated: after a failure there is nothing to clean up; after a success
 * the caller must call decode_cleanup(). */
typedef struct hil_msg_type {
    const char *name;
    size_t size;
    int (*decode)(const void *buf, int offset, int maxlen, void *msg);
    int (*decode_cleanup)(void *msg);
    int (*encode)(void *buf, int offset, int maxlen, const void *msg);
    int (*encoded_size)(const void *msg);
    int64_t (*get_hash)(void);
    size_t utime_offset; /* every project type starts with int64_t utime, seq */
    size_t seq_offset;
    const hil_msg_field_t *fields; /* wire layout, for hil_msg_check() (common/hil_msg.h) */
    int n_fields;
} hil_msg_type_t;

#ifdef __cplusplus
}
#endif
