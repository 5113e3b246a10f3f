/* xoshiro256** with splitmix64 seeding, and Box-Muller normals (hil_rand.h). */
#include "common/hil_rand.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void hil_rand_seed(hil_rand_t *r, uint64_t seed, uint64_t stream)
{
    /* Mix the stream in through splitmix64 itself, so that seed + stream
     * collisions (seed 1 stream 2 vs seed 2 stream 1) do not coincide. */
    uint64_t x = seed;
    uint64_t h = splitmix64(&x) ^ (stream * 0xd1342543de82ef95ULL + 0x2545f4914f6cdd1dULL);
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&h);
    r->has_spare = 0;
    r->spare = 0.0;
}

uint64_t hil_rand_u64(hil_rand_t *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double hil_rand_uniform(hil_rand_t *r) { return (double)(hil_rand_u64(r) >> 11) * 0x1.0p-53; }

double hil_rand_normal(hil_rand_t *r)
{
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    /* u1 in (0, 1] so that log(u1) is finite. */
    double u1 = 1.0 - hil_rand_uniform(r);
    double u2 = hil_rand_uniform(r);
    double rad = sqrt(-2.0 * log(u1));
    double a = 2.0 * M_PI * u2;
    r->spare = rad * sin(a);
    r->has_spare = 1;
    return rad * cos(a);
}

uint64_t hil_rand_hash(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ULL;
    for (; *s; s++) {
        h ^= (unsigned char)*s;
        h *= 0x100000001b3ULL;
    }
    return h;
}
