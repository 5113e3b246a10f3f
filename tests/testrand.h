/* The tests' own small PRNG (xorshift64*), shared so that every test that
 * draws random inputs repeats them from its seed. One state per test binary
 * (tests/lib/testrand.c), shared with the helpers of libtesthelp.a that draw
 * (tests/rig_place.h, tests/test_rig_sup.h). */
#pragma once

#include <stdint.h>

extern uint64_t rng_state;

static inline void rng_seed(uint64_t s) { rng_state = s ? s : 1; }

/* xorshift64*: uniform in [-1, 1) */
static inline double rnd(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    uint64_t r = rng_state * 2685821657736338717ULL;
    return (double)(r >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}
