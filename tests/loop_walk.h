/* loop_walk.h: small DFQ loops fed random walks through the grid world (tests only). */
#ifndef LOOP_WALK_H
#define LOOP_WALK_H

#include <stdint.h>

#include "dfq_eval.h"
#include "dfq_loop.h"

#define SMALL_TOPOLOGY "30x30,r9:6x6,2"

/* The loop's defaults with a small autoencoder (few epochs, one thread), every training a new
 * generation (keep_better 0), the given seed. */
void small_config(dfq_loop_config *cfg, uint64_t seed);
/* A random walk through the world: transition t goes from image t to image t + 1, so every
 * transition after the first adds exactly one observation. 0, or -1 on a failure. */
int feed_walk(dfq_loop *loop, dfq_rng *rng, dfq_state *s, uint8_t *prev, int steps);
/* What one step of the walk stored: its action, reward and flags (DFQ_FQI_TERMINAL). */
typedef struct walk_step {
    int action;
    double reward;
    unsigned flags;
} walk_step;
/* feed_walk, writing each step into record[steps] (may be NULL). */
int feed_walk_recorded(dfq_loop *loop, dfq_rng *rng, dfq_state *s, uint8_t *prev, int steps, walk_step *record);
/* A walk's generator, state and last image, started from a random start drawn from seed. */
typedef struct walk {
    dfq_rng rng;
    dfq_state s;
    uint8_t prev[900];
} walk;
void walk_start(walk *w, uint64_t seed);
/* A new loop of cfg fed `steps` transitions of a random walk seeded walk_seed. */
dfq_loop *loop_after_walk(const dfq_loop_config *cfg, uint64_t walk_seed, int steps);

#endif
