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
