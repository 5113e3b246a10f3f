/* Seeded pseudo-random numbers for every noise source of the testbed, so
 * that a run is repeatable from its seed (lockstep runs byte-identical).
 *
 * Generator: xoshiro256** 1.0 (Blackman and Vigna, 2018), state seeded by
 * splitmix64; normal deviates by the Box-Muller transform (both values of a
 * pair used). A hil_rand_t is a plain value: embed it, copy it, no
 * create/destroy. Not for cryptography.
 */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_rand {
    uint64_t s[4];
    double spare; /* second Box-Muller value, valid when has_spare */
    int has_spare;
} hil_rand_t;

/* Seed r for one named use of a seed: distinct stream values give
 * independent-looking sequences from the same --seed (so that two processes
 * started with the same seed do not draw the same noise). */
void hil_rand_seed(hil_rand_t *r, uint64_t seed, uint64_t stream);

/* Uniform 64-bit integer. */
uint64_t hil_rand_u64(hil_rand_t *r);

/* Uniform on [0, 1), 53 random bits. */
double hil_rand_uniform(hil_rand_t *r);

/* Standard normal N(0, 1). */
double hil_rand_normal(hil_rand_t *r);

/* Stable 64-bit hash of a string (FNV-1a), e.g. to derive a stream from a name. */
uint64_t hil_rand_hash(const char *s);

#ifdef __cplusplus
}
#endif
