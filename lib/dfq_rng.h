/* dfq_rng.h: seeded, portable random numbers (xoshiro256** seeded through splitmix64).
 *
 * The same seed gives the same sequence on every platform and build; nothing here reads
 * a clock or global state. A generator is a plain value: copy it to fork a stream, or
 * derive independent streams with dfq_rng_split().
 */
#ifndef DFQ_RNG_H
#define DFQ_RNG_H

#include <stdint.h>

typedef struct dfq_rng {
    uint64_t s[4];
} dfq_rng;

/* Seeds the generator; every seed, 0 included, gives a valid distinct stream. */
void dfq_rng_seed(dfq_rng *rng, uint64_t seed);
/* An independent generator derived from rng's next output and a stream label. */
dfq_rng dfq_rng_split(dfq_rng *rng, uint64_t stream);
/* 64 random bits. */
uint64_t dfq_rng_next(dfq_rng *rng);
/* Uniform in [0, 1) with 53 random bits. */
double dfq_rng_uniform(dfq_rng *rng);
/* Uniform float in [lo, hi), 24 random bits. */
float dfq_rng_uniform_float(dfq_rng *rng, float lo, float hi);
/* Uniform integer in [0, n), unbiased (rejection); n must be >= 1 (returns 0 for n == 0). */
uint64_t dfq_rng_below(dfq_rng *rng, uint64_t n);
/* Standard normal N(0, 1) by the Marsaglia polar method; the spare value is not cached,
 * so each call consumes a whole number of draws and streams stay easy to reason about. */
double dfq_rng_normal(dfq_rng *rng);

#endif
