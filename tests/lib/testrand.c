/* The tests' PRNG state (tests/testrand.h). */
#include "tests/testrand.h"

uint64_t rng_state;
