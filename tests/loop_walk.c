/* loop_walk.c: small DFQ loops fed random walks through the grid world, for the tests of the
 * loop (test_loop.c) and of its geometry refits (test_geometry.c). */
#include "loop_walk.h"

#include <string.h>

#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_eval.h"

void small_config(dfq_loop_config *cfg, uint64_t seed)
{
    dfq_loop_config_default(cfg);
    strcpy(cfg->topology, SMALL_TOPOLOGY);
    cfg->autoencoder.pretrain_epochs = cfg->autoencoder.pretrain_epochs_local = 2;
    cfg->autoencoder.finetune_epochs = 3;
    cfg->autoencoder.threads = 1;
    cfg->keep_better = 0; /* every training a new generation: the schedule is the subject */
    cfg->seed = seed;
}

int feed_walk_recorded(dfq_loop *loop, dfq_rng *rng, dfq_state *s, uint8_t *prev, int steps, walk_step *record)
{
    uint8_t next[900];
    for (int k = 0; k < steps; k++) {
        int action = (int)dfq_rng_below(rng, 4);
        double reward;
        int terminal;
        dfq_state n = dfq_world_step(*s, action, &reward, &terminal);
        if (dfq_eval_observe(n, 30, 30, 5, 0.1, rng, next))
            return -1;
        unsigned flags = terminal ? DFQ_FQI_TERMINAL : 0;
        if (dfq_loop_add_transition_images(loop, prev, action, reward, next, flags, NULL))
            return -1;
        if (record)
            record[k] = (walk_step){action, reward, flags};
        memcpy(prev, next, sizeof next);
        *s = terminal ? dfq_world_random_start(rng) : n;
        if (terminal && dfq_eval_observe(*s, 30, 30, 5, 0.1, rng, prev))
            return -1;
    }
    return 0;
}

int feed_walk(dfq_loop *loop, dfq_rng *rng, dfq_state *s, uint8_t *prev, int steps)
{
    return feed_walk_recorded(loop, rng, s, prev, steps, NULL);
}

/* A new loop of cfg fed `steps` transitions of a random walk seeded walk_seed. */
void walk_start(walk *w, uint64_t seed)
{
    dfq_rng_seed(&w->rng, seed);
    w->s = dfq_world_random_start(&w->rng);
    dfq_eval_observe(w->s, 30, 30, 5, 0.1, &w->rng, w->prev);
}

dfq_loop *loop_after_walk(const dfq_loop_config *cfg, uint64_t walk_seed, int steps)
{
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, cfg), DFQ_OK);
    walk w;
    walk_start(&w, walk_seed);
    ck_assert_int_eq(feed_walk(loop, &w.rng, &w.s, w.prev, steps), 0);
    return loop;
}
