/* dfq_rng.c: xoshiro256** (Blackman & Vigna) with splitmix64 seeding. */
#include "dfq_rng.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

void dfq_rng_seed(dfq_rng *rng, uint64_t seed)
{
    uint64_t sm = seed;
    for (int i = 0; i < 4; i++)
        rng->s[i] = splitmix64(&sm);
}

dfq_rng dfq_rng_split(dfq_rng *rng, uint64_t stream)
{
    dfq_rng child;
    dfq_rng_seed(&child, dfq_rng_next(rng) ^ (stream * 0xd1342543de82ef95ULL));
    return child;
}

uint64_t dfq_rng_next(dfq_rng *rng)
{
    uint64_t *s = rng->s;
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

double dfq_rng_uniform(dfq_rng *rng)
{
    return (double)(dfq_rng_next(rng) >> 11) * 0x1.0p-53;
}

float dfq_rng_uniform_float(dfq_rng *rng, float lo, float hi)
{
    float u = (float)(dfq_rng_next(rng) >> 40) * 0x1.0p-24f;
    return lo + (hi - lo) * u;
}

uint64_t dfq_rng_below(dfq_rng *rng, uint64_t n)
{
    if (n == 0)
        return 0;
    uint64_t limit = UINT64_MAX - UINT64_MAX % n; /* accept draws below a multiple of n */
    uint64_t x;
    do
        x = dfq_rng_next(rng);
    while (x >= limit);
    return x % n;
}

double dfq_rng_normal(dfq_rng *rng)
{
    double u, v, s;
    do {
        u = 2.0 * dfq_rng_uniform(rng) - 1.0;
        v = 2.0 * dfq_rng_uniform(rng) - 1.0;
        s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    return u * sqrt(-2.0 * log(s) / s);
}
