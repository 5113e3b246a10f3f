/* Forced into lcm-gen's C output only (Makefile GENFLAGS, -include).
 *
 * LCM 1.3.1's generated decoders allocate a variable-length array of strings
 * with malloc and decode into it element by element; when a truncated buffer
 * makes one fail part-way, the decode cleanup frees every element, including
 * those never decoded: uninitialised pointers (seen: SIGSEGV in
 * tests/test_types.c on truncated clock_ack_t). Zeroed allocation leaves
 * those NULL, and free(NULL) does nothing. */
#pragma once
#include <stdlib.h> /* declared before the macro, so later includes keep it intact */
#define malloc(n) calloc(1, (n))

/* lcm_malloc(0) returns NULL, and the byte-array decoder then calls
 * memcpy(NULL, buf, 0): undefined behaviour that UBSan stops a sanitized
 * process on (found by fuzz/fuzz_node.c with a camera_image_t of size 0).
 * A zero-size array gets a 1-byte block instead; decode_cleanup frees it. */
#include <lcm/lcm_coretypes.h> /* its lcm_malloc defined before the macro */
static inline void *hil_lcm_malloc_nonnull(size_t sz) { return calloc(1, sz ? sz : 1); }
#define lcm_malloc(n) hil_lcm_malloc_nonnull(n)
