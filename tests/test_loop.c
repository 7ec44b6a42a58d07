/* test_loop.c: the DFQ loop's schedule (autoencoders at exactly 100, 200, 400, ... observations),
 * observation storage (each image once), its model file against the agent's policy, resuming
 * from a saved autoencoder, reproducibility from the seed, the best of several autoencoder
 * candidates, the held-out Bellman residual that accepts a new feature space, and the trial
 * rule driven with constructed episodes whose trial returns are worse, equal or better than
 * before the change: a revert reinstates exactly the policy the previous generation would have
 * (byte for byte the model of a loop that never changed), a keep makes the candidate final,
 * and no autoencoder is trained while a trial runs; a loop given another's autoencoders at
 * the same updates (dfq_loop_update_given) ends with its model. */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_loop.h"
#include "dfq_policy.h"
#include "loop_walk.h"

START_TEST(autoencoders_at_every_doubling)
{
    dfq_loop_config cfg;
    small_config(&cfg, 3);
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, 4);
    dfq_state s = dfq_world_random_start(&rng);
    uint8_t prev[900];
    dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
    size_t trained_at[8];
    int n_trained = 0;
    ck_assert(dfq_loop_qfunction(loop) == NULL);
    while (dfq_loop_observations(loop) < 1700) {
        ck_assert_int_eq(feed_walk(loop, &rng, &s, prev, 1), 0);
        dfq_loop_report r;
        ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
        if (r.trained) {
            ck_assert_int_lt(n_trained, 8);
            trained_at[n_trained++] = r.observations;
            ck_assert_int_eq(r.generation, n_trained);
        }
        /* the random strategy pi_0 until the first encoder, a Q-function from then on */
        ck_assert_int_eq(dfq_loop_qfunction(loop) != NULL, n_trained > 0);
    }
    /* a goal reached mid-walk adds a fresh start image, so an update may see one extra */
    static const size_t schedule[5] = {100, 200, 400, 800, 1600};
    ck_assert_int_eq(n_trained, 5);
    for (int i = 0; i < 5; i++) {
        ck_assert_uint_ge(trained_at[i], schedule[i]);
        ck_assert_uint_le(trained_at[i], schedule[i] + 1);
    }
    ck_assert_uint_eq(dfq_loop_next_training(loop), 2 * trained_at[4]);
    /* each observation is stored once: transitions + 1 + goal restarts */
    ck_assert_uint_le(dfq_loop_observations(loop), dfq_loop_transitions(loop) + 1 + 100);
    dfq_loop_destroy(loop);
}
END_TEST

START_TEST(model_file_gives_the_same_policy)
{
    dfq_loop_config cfg;
    small_config(&cfg, 5);
    cfg.first_training = 50;
    dfq_loop *loop = loop_after_walk(&cfg, 6, 120);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.generation, 1);
    ck_assert_ptr_nonnull(dfq_loop_qfunction(loop));
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_loop_model(loop, &buf, &len), DFQ_OK);
    dfq_policy *from_file = NULL, *direct = NULL;
    int generation = -1;
    ck_assert_int_eq(dfq_policy_from_model(&from_file, buf, len, 4, 1, &generation), DFQ_OK);
    ck_assert_int_eq(generation, 1);
    ck_assert_int_eq(dfq_policy_create(&direct, dfq_loop_encoder(loop), dfq_loop_qfunction(loop), 4, 1),
                     DFQ_OK);
    size_t n = dfq_loop_observations(loop);
    int *a1 = dfq_alloc(n * sizeof *a1), *a2 = dfq_alloc(n * sizeof *a2);
    float *z1 = dfq_alloc(n * 2 * sizeof *z1), *z2 = dfq_alloc(n * 2 * sizeof *z2);
    dfq_rng r1, r2;
    dfq_rng_seed(&r1, 9);
    dfq_rng_seed(&r2, 9);
    ck_assert_int_eq(dfq_policy_act(from_file, dfq_loop_observation(loop, 0), n, 0.0, &r1, a1, z1, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_policy_act(direct, dfq_loop_observation(loop, 0), n, 0.0, &r2, a2, z2, NULL), DFQ_OK);
    ck_assert_int_eq(memcmp(a1, a2, n * sizeof *a1), 0);
    ck_assert_int_eq(memcmp(z1, z2, n * 2 * sizeof *z1), 0);
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(loop, &encoded);
    ck_assert_uint_eq(encoded, n);
    ck_assert_int_eq(memcmp(codes, z1, n * 2 * sizeof *z1), 0);
    /* a damaged model file is refused */
    buf[len / 2] ^= 1;
    dfq_policy *bad = NULL;
    ck_assert_int_eq(dfq_policy_from_model(&bad, buf, len, 4, 1, NULL), DFQ_ERR_CHECKSUM);
    ck_assert_ptr_null(bad);
    dfq_free(a1);
    dfq_free(a2);
    dfq_free(z1);
    dfq_free(z2);
    dfq_free(buf);
    dfq_policy_destroy(from_file);
    dfq_policy_destroy(direct);
    dfq_loop_destroy(loop);
}
END_TEST

/* Two loops fed the same walk: the same models, byte for byte; and a third loop that replays
 * the walk and restores the saved autoencoder continues exactly like the original. */
/* The two loops' model files are the same bytes. */
static void assert_same_model(const dfq_loop *a, const dfq_loop *b)
{
    uint8_t *m0, *m1;
    size_t l0, l1;
    ck_assert_int_eq(dfq_loop_model(a, &m0, &l0), DFQ_OK);
    ck_assert_int_eq(dfq_loop_model(b, &m1, &l1), DFQ_OK);
    ck_assert_uint_eq(l0, l1);
    ck_assert_int_eq(memcmp(m0, m1, l0), 0);
    dfq_free(m0);
    dfq_free(m1);
}

START_TEST(reproducible_and_resumable)
{
    dfq_loop *loops[3] = {NULL, NULL, NULL};
    dfq_loop_config cfg;
    small_config(&cfg, 7);
    for (int i = 0; i < 3; i++)
        ck_assert_int_eq(dfq_loop_create(&loops[i], &cfg), DFQ_OK);
    for (int i = 0; i < 2; i++) {
        dfq_rng rng;
        dfq_rng_seed(&rng, 8);
        dfq_state s = dfq_world_random_start(&rng);
        uint8_t prev[900];
        dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
        for (int k = 0; k < 250; k++) {
            ck_assert_int_eq(feed_walk(loops[i], &rng, &s, prev, 1), 0);
            ck_assert_int_eq(dfq_loop_update(loops[i], NULL), DFQ_OK);
        }
    }
    ck_assert_int_eq(dfq_loop_generation(loops[0]), 2);
    assert_same_model(loops[0], loops[1]);
    /* resume: the stored data again, then the last autoencoder */
    dfq_loop *orig = loops[0], *resumed = loops[2];
    for (size_t id = 0; id < dfq_loop_observations(orig); id++)
        ck_assert_int_eq(dfq_loop_add_observation(resumed, dfq_loop_observation(orig, id), NULL), DFQ_OK);
    ck_assert_int_eq(dfq_loop_restore(resumed, dfq_loop_autoencoder(orig), 2, 200), DFQ_OK);
    ck_assert_uint_eq(dfq_loop_next_training(resumed), 400);
    dfq_net *other = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&other, "30x30,r9:5x5,2", 1), DFQ_OK);
    ck_assert_int_eq(dfq_loop_restore(resumed, other, 2, 200), DFQ_ERR_INVALID);
    dfq_net_destroy(other);
    ck_assert_int_eq(dfq_loop_update(resumed, NULL), DFQ_OK);
    size_t e0, e2;
    const float *c0 = dfq_loop_codes(orig, &e0), *c2 = dfq_loop_codes(resumed, &e2);
    ck_assert_uint_eq(e0, e2);
    ck_assert_int_eq(memcmp(c0, c2, e0 * 2 * sizeof(float)), 0);
    for (int i = 0; i < 3; i++)
        dfq_loop_destroy(loops[i]);
}
END_TEST

/* dfq_loop_update_given: a loop given another loop's autoencoders at the updates that
 * installed them (the same transitions) ends byte for byte with its model, and trains none of
 * its own; bad changes and changes out of turn are refused. */
START_TEST(given_changes_replay_a_loop)
{
    enum { UPDATES = 250 };
    dfq_loop_config cfg;
    small_config(&cfg, 7);
    dfq_loop *loops[2] = {NULL, NULL};
    static dfq_net *installed[UPDATES];
    memset(installed, 0, sizeof installed);
    for (int i = 0; i < 2; i++) {
        ck_assert_int_eq(dfq_loop_create(&loops[i], &cfg), DFQ_OK);
        dfq_rng rng;
        dfq_rng_seed(&rng, 8);
        dfq_state s = dfq_world_random_start(&rng);
        uint8_t prev[900];
        dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
        for (int k = 0; k < UPDATES; k++) {
            ck_assert_int_eq(feed_walk(loops[i], &rng, &s, prev, 1), 0);
            dfq_loop_report r;
            if (i == 0) {
                ck_assert_int_eq(dfq_loop_update(loops[0], &r), DFQ_OK);
                if (r.trained && !r.kept_previous) {
                    const dfq_net *ae = dfq_loop_autoencoder(loops[0]);
                    ck_assert_int_eq(dfq_net_slice(&installed[k], ae, 0, ae->n_layers), DFQ_OK);
                }
                continue;
            }
            dfq_loop_change change = installed[k] ? DFQ_LOOP_CHANGE_FINAL : DFQ_LOOP_CHANGE_NONE;
            ck_assert_int_eq(dfq_loop_update_given(loops[1], change, installed[k], &r), DFQ_OK);
            ck_assert_int_eq(r.trained, installed[k] != NULL);
            ck_assert(!dfq_loop_training_due(loops[1]));
        }
    }
    ck_assert_int_eq(dfq_loop_generation(loops[0]), 2);
    ck_assert_int_eq(dfq_loop_generation(loops[1]), 2);
    ck_assert_uint_eq(dfq_loop_next_training(loops[1]), SIZE_MAX);
    assert_same_model(loops[0], loops[1]);
    /* refused: no trial to end, no autoencoder, another topology, an unknown change */
    dfq_net *other = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&other, "30x30,r9:5x5,2", 1), DFQ_OK);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_KEEP, NULL, NULL), DFQ_ERR_STATE);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_REVERT, NULL, NULL), DFQ_ERR_STATE);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_FINAL, NULL, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_TRIAL, other, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], (dfq_loop_change)9, NULL, NULL), DFQ_ERR_INVALID);
    /* a trial in progress takes no new candidate, then ends */
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_TRIAL, dfq_loop_autoencoder(loops[0]), NULL),
                     DFQ_OK);
    ck_assert(dfq_loop_trial_running(loops[1], NULL));
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_FINAL, dfq_loop_autoencoder(loops[0]), NULL),
                     DFQ_ERR_STATE);
    ck_assert_int_eq(dfq_loop_generation(loops[1]), 3);
    ck_assert_int_eq(dfq_loop_update_given(loops[1], DFQ_LOOP_CHANGE_REVERT, NULL, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_loop_generation(loops[1]), 2);
    ck_assert(!dfq_loop_trial_running(loops[1], NULL));
    dfq_net_destroy(other);
    for (int k = 0; k < UPDATES; k++)
        dfq_net_destroy(installed[k]);
    for (int i = 0; i < 2; i++)
        dfq_loop_destroy(loops[i]);
}
END_TEST

/* keep_better: a candidate that reconstructs worse (here: one trained for no epochs at all)
 * is discarded, the generation and its Q-function stay, the schedule moves on. The same with
 * --accept residual when the residuals cannot tell the spaces apart (one transition, no
 * goal: both are 0 or NaN): the reconstruction decides. */
START_TEST(a_worse_autoencoder_is_discarded)
{
    for (int rule = DFQ_LOOP_ACCEPT_RECONSTRUCTION; rule <= DFQ_LOOP_ACCEPT_RESIDUAL; rule++) {
        dfq_loop_config cfg;
        small_config(&cfg, 11);
        cfg.autoencoder.finetune_epochs = 60;
        dfq_loop *trained = NULL, *loop = NULL;
        ck_assert_int_eq(dfq_loop_create(&trained, &cfg), DFQ_OK);
        dfq_rng rng;
        dfq_rng_seed(&rng, 12);
        dfq_state s = dfq_world_random_start(&rng);
        uint8_t prev[900];
        dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
        ck_assert_int_eq(feed_walk(trained, &rng, &s, prev, 150), 0);
        ck_assert_int_eq(dfq_loop_update(trained, NULL), DFQ_OK);
        ck_assert_int_eq(dfq_loop_generation(trained), 1);
        cfg.keep_better = 1;
        cfg.accept = (dfq_loop_accept)rule;
        cfg.autoencoder.pretrain_epochs = 0;
        cfg.autoencoder.finetune_epochs = 0;
        ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
        for (size_t id = 0; id < dfq_loop_observations(trained); id++)
            ck_assert_int_eq(dfq_loop_add_observation(loop, dfq_loop_observation(trained, id), NULL), DFQ_OK);
        ck_assert_int_eq(dfq_loop_add_transition(loop, 0, 1, -1.0, 1, 0), DFQ_OK);
        size_t n = dfq_loop_observations(loop);
        ck_assert_int_eq(dfq_loop_restore(loop, dfq_loop_autoencoder(trained), 1, n / 2), DFQ_OK);
        dfq_loop_report r;
        ck_assert(dfq_loop_training_due(loop));
        ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
        ck_assert_int_eq(r.trained, 1);
        ck_assert_int_eq(r.kept_previous, 1);
        ck_assert_double_lt(r.previous_error, r.autoencoder.final_error);
        if (rule == DFQ_LOOP_ACCEPT_RECONSTRUCTION)
            ck_assert(isnan(r.residual_current) && isnan(r.residual_candidate));
        else /* no transition held out, or none left to fit: NaN; else the same 0 */
            ck_assert((isnan(r.residual_current) && isnan(r.residual_candidate)) ||
                      r.residual_current == r.residual_candidate);
        ck_assert_int_eq(dfq_loop_generation(loop), 1);
        ck_assert_uint_eq(dfq_loop_next_training(loop), 2 * n);
        ck_assert_int_eq(memcmp(dfq_loop_autoencoder(loop)->params, dfq_loop_autoencoder(trained)->params,
                                dfq_loop_autoencoder(loop)->n_params * sizeof(float)), 0);
        ck_assert_ptr_nonnull(dfq_loop_qfunction(loop));
        dfq_loop_destroy(loop);
        dfq_loop_destroy(trained);
    }
}
END_TEST

/* With two candidates the first training keeps the better of the two autoencoders, and
 * candidate 0 is the one-candidate loop's: the same data give an error at most as large. */
START_TEST(candidates_keep_the_better_autoencoder)
{
    double error[2];
    int kept = -1;
    for (int n = 1; n <= 2; n++) {
        dfq_loop_config cfg;
        small_config(&cfg, 9);
        cfg.candidates = (size_t)n;
        dfq_loop *loop = loop_after_walk(&cfg, 10, 100);
        dfq_loop_report r;
        ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
        ck_assert_int_eq(r.trained, 1);
        error[n - 1] = r.autoencoder.final_error;
        if (n == 1)
            ck_assert_int_eq(r.candidate, 0);
        else
            kept = r.candidate;
        dfq_loop_destroy(loop);
    }
    ck_assert(kept == 0 || kept == 1);
    ck_assert(error[1] <= error[0]);
    ck_assert(kept == 0 ? error[1] == error[0] : error[1] < error[0]);
}
END_TEST

/* A random walk as feed_walk's, recording the true state of every stored observation:
 * states [room] gets them by id. */
static void walk_with_states(dfq_loop *loop, uint64_t seed, int steps, dfq_state *states, size_t room)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    dfq_state s = dfq_world_random_start(&rng);
    uint8_t prev[900], next[900];
    dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
    for (int k = 0; k < steps; k++) {
        int action = (int)dfq_rng_below(&rng, 4), terminal;
        double reward;
        dfq_state n = dfq_world_step(s, action, &reward, &terminal);
        ck_assert_int_eq(dfq_eval_observe(n, 30, 30, 5, 0.1, &rng, next), 0);
        size_t before = dfq_loop_observations(loop);
        ck_assert_int_eq(dfq_loop_add_transition_images(loop, prev, action, reward, next,
                                                        terminal ? DFQ_FQI_TERMINAL : 0, NULL), 0);
        size_t after = dfq_loop_observations(loop);
        ck_assert_uint_le(after, room);
        states[after - 1] = n;
        if (after == before + 2)
            states[after - 2] = s;
        memcpy(prev, next, sizeof next);
        s = terminal ? dfq_world_random_start(&rng) : n;
        if (terminal)
            dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, prev);
    }
}

/* The measure of --accept residual: codes that are the true positions fit the held-out
 * transitions far better than the same codes given to the wrong observations (a feature
 * space that scatters the states), and the measure is a pure function of the codes. */
START_TEST(heldout_residual_prefers_codes_that_know_the_state)
{
    enum { STEPS = 1500, ROOM = 2 * STEPS + 2 };
    dfq_loop_config cfg;
    small_config(&cfg, 21);
    cfg.first_training = 100000; /* no training: only the measure */
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    dfq_state *states = dfq_alloc(ROOM * sizeof *states);
    float *good = dfq_alloc(ROOM * 2 * sizeof *good), *scrambled = dfq_alloc(ROOM * 2 * sizeof *scrambled);
    ck_assert(states && good && scrambled);
    walk_with_states(loop, 22, STEPS, states, ROOM);
    size_t n = dfq_loop_observations(loop);
    for (size_t k = 0; k < n; k++) {
        good[2 * k] = (float)states[k].x;
        good[2 * k + 1] = (float)states[k].y;
    }
    dfq_rng rng;
    dfq_rng_seed(&rng, 23);
    memcpy(scrambled, good, n * 2 * sizeof *good);
    for (size_t k = n - 1; k > 0; k--) { /* Fisher-Yates over the observations */
        size_t j = (size_t)dfq_rng_below(&rng, k + 1);
        float t0 = scrambled[2 * k], t1 = scrambled[2 * k + 1];
        scrambled[2 * k] = scrambled[2 * j];
        scrambled[2 * k + 1] = scrambled[2 * j + 1];
        scrambled[2 * j] = t0;
        scrambled[2 * j + 1] = t1;
    }
    double r_good, r_bad, again;
    size_t held_good, held_bad;
    ck_assert_int_eq(dfq_loop_heldout_residual(loop, good, &r_good, &held_good), DFQ_OK);
    ck_assert_int_eq(dfq_loop_heldout_residual(loop, scrambled, &r_bad, &held_bad), DFQ_OK);
    ck_assert_int_eq(dfq_loop_heldout_residual(loop, good, &again, NULL), DFQ_OK);
    ck_assert(again == r_good);
    /* about holdout (0.2) of the transitions, the same ones for both */
    ck_assert_uint_eq(held_good, held_bad);
    ck_assert_uint_gt(held_good, STEPS / 10);
    ck_assert_uint_lt(held_good, STEPS * 3 / 10);
    ck_assert(isfinite(r_good) && isfinite(r_bad));
    ck_assert_double_lt(r_good, 0.1 * r_bad);
    dfq_free(states);
    dfq_free(good);
    dfq_free(scrambled);
    dfq_loop_destroy(loop);
}
END_TEST

/* --accept residual at a training: the loop of `cfg` fed the walk of walk_seed, with
 * `current` installed as generation 1 so that a training is due; its report. */
static dfq_loop *residual_decision(const dfq_loop_config *cfg, const dfq_net *current, dfq_loop_report *r)
{
    dfq_loop *loop = loop_after_walk(cfg, 12, 400);
    size_t n = dfq_loop_observations(loop);
    ck_assert_int_eq(dfq_loop_restore(loop, current, 1, n / 2), DFQ_OK);
    ck_assert(dfq_loop_training_due(loop));
    ck_assert_int_eq(dfq_loop_update(loop, r), DFQ_OK);
    ck_assert_int_eq(r->trained, 1);
    ck_assert(isfinite(r->residual_current) && isfinite(r->residual_candidate));
    ck_assert(isnan(r->previous_error)); /* the reconstruction is not the criterion */
    ck_assert_ptr_nonnull(dfq_loop_qfunction(loop));
    return loop;
}

/* --accept residual keeps a trained feature space against an untrained candidate (random
 * weights: no epochs), and takes a trained candidate over an untrained current space. */
START_TEST(residual_rule_rejects_and_accepts)
{
    dfq_loop_config cfg;
    small_config(&cfg, 11);
    cfg.autoencoder.pretrain_epochs = cfg.autoencoder.pretrain_epochs_local = 10;
    cfg.autoencoder.finetune_epochs = 300;
    dfq_loop *trained = loop_after_walk(&cfg, 12, 400);
    ck_assert_int_eq(dfq_loop_update(trained, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_loop_generation(trained), 1);
    dfq_loop_config untrained = cfg;
    untrained.autoencoder.pretrain_epochs = untrained.autoencoder.pretrain_epochs_local = 0;
    untrained.autoencoder.finetune_epochs = 0;
    dfq_loop *random_net = NULL;
    ck_assert_int_eq(dfq_loop_create(&random_net, &untrained), DFQ_OK);

    /* must reject: the candidate is a net of random weights */
    untrained.accept = DFQ_LOOP_ACCEPT_RESIDUAL;
    dfq_loop_report r;
    dfq_loop *loop = residual_decision(&untrained, dfq_loop_autoencoder(trained), &r);
    ck_assert_int_eq(r.kept_previous, 1);
    ck_assert_double_gt(r.residual_candidate, r.residual_current);
    ck_assert_int_eq(dfq_loop_generation(loop), 1);
    const dfq_net *kept = dfq_loop_autoencoder(loop), *want = dfq_loop_autoencoder(trained);
    ck_assert_int_eq(memcmp(kept->params, want->params, kept->n_params * sizeof(float)), 0);
    dfq_loop_destroy(loop);

    /* must accept: a trained candidate against the random net as the current space */
    cfg.accept = DFQ_LOOP_ACCEPT_RESIDUAL;
    loop = residual_decision(&cfg, dfq_loop_autoencoder(random_net), &r);
    ck_assert_int_eq(r.kept_previous, 0);
    ck_assert_double_lt(r.residual_candidate, r.residual_current);
    ck_assert_int_eq(dfq_loop_generation(loop), 2);
    kept = dfq_loop_autoencoder(loop);
    want = dfq_loop_autoencoder(random_net);
    ck_assert_int_ne(memcmp(kept->params, want->params, kept->n_params * sizeof(float)), 0);
    dfq_loop_destroy(loop);
    dfq_loop_destroy(random_net);
    dfq_loop_destroy(trained);
}
END_TEST

/* --accept residual with residuals that cannot tell the spaces apart (one stored transition:
 * nothing to fit or nothing held out): a candidate that reconstructs better than the current
 * net (random weights) is taken, as the reconstruction rule would. */
START_TEST(a_residual_tie_is_decided_by_the_reconstruction)
{
    dfq_loop_config cfg;
    small_config(&cfg, 11);
    cfg.autoencoder.finetune_epochs = 60;
    cfg.keep_better = 1;
    cfg.accept = DFQ_LOOP_ACCEPT_RESIDUAL;
    dfq_loop *walked = loop_after_walk(&cfg, 12, 150), *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    for (size_t id = 0; id < dfq_loop_observations(walked); id++)
        ck_assert_int_eq(dfq_loop_add_observation(loop, dfq_loop_observation(walked, id), NULL), DFQ_OK);
    ck_assert_int_eq(dfq_loop_add_transition(loop, 0, 1, -1.0, 1, 0), DFQ_OK);
    size_t n = dfq_loop_observations(loop);
    /* generation 1 is the loop's own random net (generation 0's weights) */
    ck_assert_int_eq(dfq_loop_restore(loop, dfq_loop_autoencoder(walked), 1, n / 2), DFQ_OK);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.trained, 1);
    ck_assert(isnan(r.residual_current) && isnan(r.residual_candidate));
    ck_assert_double_gt(r.previous_error, r.autoencoder.final_error);
    ck_assert_int_eq(r.kept_previous, 0);
    ck_assert_int_eq(dfq_loop_generation(loop), 2);
    dfq_loop_destroy(loop);
    dfq_loop_destroy(walked);
}
END_TEST

START_TEST(bad_arguments_are_refused)
{
    dfq_loop_config cfg;
    small_config(&cfg, 1);
    dfq_loop *loop = NULL;
    cfg.growth = 1.0;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    small_config(&cfg, 1);
    strcpy(cfg.topology, "30x30,r8:6x6,2");
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    small_config(&cfg, 1);
    cfg.candidates = 0;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    small_config(&cfg, 1);
    cfg.holdout = 0.0;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    small_config(&cfg, 1);
    cfg.accept = (dfq_loop_accept)7;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    small_config(&cfg, 1);
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    uint8_t img[900] = {0};
    size_t id;
    ck_assert_int_eq(dfq_loop_add_observation(loop, img, &id), DFQ_OK);
    ck_assert_int_eq(dfq_loop_add_transition(loop, id, 4, -1, id, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_loop_add_transition(loop, id, 0, -1, id + 1, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_loop_add_transition(loop, id, 0, -1, id, 8), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_loop_add_transition(loop, id, 0, -1, id, DFQ_FQI_TIMEOUT), DFQ_OK);
    ck_assert_uint_eq(dfq_loop_transitions(loop), 1);
    dfq_loop_destroy(loop);
}
END_TEST

/* Velocity features: (z_t, z_t - z_{t-1}), the change 0 at an episode's first step and
 * after a timeout or a terminal step; the Q-function has twice the code's dimensions; the
 * agent's policy acts on the same features, given the previous codes. */
START_TEST(velocity_features_are_code_and_change)
{
    dfq_loop_config cfg;
    small_config(&cfg, 5);
    cfg.velocity = 1;
    cfg.first_training = 60;
    dfq_loop *loop = loop_after_walk(&cfg, 6, 80);
    ck_assert_int_eq(dfq_loop_update(loop, NULL), DFQ_OK);
    ck_assert_uint_eq(dfq_loop_feature_size(loop), 4);
    const dfq_approx *q = dfq_loop_qfunction(loop);
    ck_assert_ptr_nonnull(q);
    ck_assert_uint_eq(dfq_approx_dim(q), 4);
    size_t encoded = 0;
    const float *z = dfq_loop_codes(loop, &encoded);
    ck_assert_uint_eq(encoded, dfq_loop_observations(loop));
    /* the walk: transition t goes from observation t to t + 1, except after a terminal step,
     * which starts a new episode at a new observation */
    int starts = 0, continued = 0;
    size_t obs = 0;
    for (size_t t = 0; t < dfq_loop_transitions(loop); t++) {
        float from[4], to[4];
        ck_assert_int_eq(dfq_loop_transition_features(loop, t, from, to), 0);
        /* to = (z(next), z(next) - z(this)); from's code is this observation's */
        for (int i = 0; i < 2; i++) {
            ck_assert_float_eq(to[2 + i], to[i] - from[i]);
            ck_assert_float_eq(from[i], z[obs * 2 + i]);
        }
        if (from[2] == 0.0f && from[3] == 0.0f)
            starts++;
        else
            continued++;
        /* from's change is this code minus the previous observation's */
        if (t > 0 && (from[2] != 0.0f || from[3] != 0.0f))
            for (int i = 0; i < 2; i++)
                ck_assert_float_eq(from[2 + i], z[obs * 2 + i] - z[(obs - 1) * 2 + i]);
        float next_from[4], next_to[4];
        if (t + 1 < dfq_loop_transitions(loop) &&
            dfq_loop_transition_features(loop, t + 1, next_from, next_to) == 0 &&
            next_from[0] == to[0] && next_from[1] == to[1])
            obs++; /* the episode goes on from this transition's successor */
        else
            obs += 2; /* a new episode: its first observation is a new one */
    }
    ck_assert_int_ge(starts, 1);
    ck_assert_int_ge(continued, 70);
    ck_assert_int_eq(dfq_loop_transition_features(loop, dfq_loop_transitions(loop), (float[4]){0}, (float[4]){0}),
                     DFQ_ERR_INVALID);
    /* the agent's policy from the model file acts on the same features */
    uint8_t *model = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_loop_model(loop, &model, &len), DFQ_OK);
    dfq_policy *pol = NULL;
    ck_assert_int_eq(dfq_policy_from_model(&pol, model, len, 4, 1, NULL), DFQ_OK);
    ck_assert(dfq_policy_velocity(pol));
    dfq_rng rng;
    dfq_rng_seed(&rng, 1);
    for (size_t k = 1; k < 20; k++) {
        const uint8_t *img = dfq_loop_observation(loop, k);
        float prev[2] = {z[(k - 1) * 2], z[(k - 1) * 2 + 1]}, code[2];
        int a = -1;
        ck_assert_int_eq(dfq_policy_act_after(pol, img, prev, 1, 0.0, &rng, &a, code, NULL), 0);
        float f[4] = {z[k * 2], z[k * 2 + 1], z[k * 2] - prev[0], z[k * 2 + 1] - prev[1]};
        double v;
        ck_assert_int_eq(a, dfq_fqi_greedy(q, f, &v));
        ck_assert_float_eq(code[0], z[k * 2]);
    }
    dfq_policy_destroy(pol);
    dfq_free(model);
    dfq_loop_destroy(loop);
}
END_TEST

/* --accept trial: trials of TRIAL episodes; without keep_better every candidate goes on trial */
#define TRIAL 4

static void trial_config(dfq_loop_config *cfg)
{
    small_config(cfg, 11);
    cfg->accept = DFQ_LOOP_ACCEPT_TRIAL;
    cfg->trial_episodes = TRIAL;
    cfg->first_training = 50;
}

/* One episode of at most 5 random steps in the grid world (fewer if it reaches the goal),
 * its return `ret` spread over its transitions. */
static void feed_episode(dfq_loop *loop, dfq_rng *rng, double ret)
{
    uint8_t img[6][900];
    int actions[5], n = 0, terminal = 0;
    dfq_state s = dfq_world_random_start(rng);
    ck_assert_int_eq(dfq_eval_observe(s, 30, 30, 5, 0.1, rng, img[0]), 0);
    for (; n < 5 && !terminal; n++) {
        double reward;
        actions[n] = (int)dfq_rng_below(rng, 4);
        s = dfq_world_step(s, actions[n], &reward, &terminal);
        ck_assert_int_eq(dfq_eval_observe(s, 30, 30, 5, 0.1, rng, img[n + 1]), 0);
    }
    for (int k = 0; k < n; k++) {
        unsigned flags = k + 1 < n ? 0 : terminal ? DFQ_FQI_TERMINAL : DFQ_FQI_TIMEOUT;
        ck_assert_int_eq(dfq_loop_add_transition_images(loop, img[k], actions[k], ret / n, img[k + 1], flags, NULL),
                         DFQ_OK);
    }
}

/* What drive() saw. */
typedef struct drive_result {
    int episodes;                    /* fed */
    dfq_loop_report started, ended;  /* the updates that started and decided the trial */
    int decided;
    double returns[200];             /* of each episode fed */
} drive_result;

/* Episodes from seed, an update after each (as dfq-experiment does), until the update that
 * decides a trial or `max` episodes. Their returns: given[e] if given, else -5 outside a
 * trial and trial_return inside one. No training while a trial runs or in the update that
 * decides it; none of the first generation goes on trial. */
static void drive(dfq_loop *loop, uint64_t seed, int max, double trial_return, const double *given,
                  drive_result *d)
{
    memset(d, 0, sizeof *d);
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    for (int e = 0; e < max && !d->decided; e++) {
        int on_trial = dfq_loop_trial_running(loop, NULL);
        d->returns[e] = given ? given[e] : on_trial ? trial_return : -5.0;
        feed_episode(loop, &rng, d->returns[e]);
        int due = dfq_loop_training_due(loop);
        ck_assert(!due || !on_trial);
        dfq_loop_report r;
        ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
        ck_assert_int_eq(r.trained, due);
        if (r.trained && r.generation == 1)
            ck_assert_int_eq(r.trial, DFQ_LOOP_TRIAL_NONE); /* the first: nothing to compare */
        if (r.trial == DFQ_LOOP_TRIAL_STARTED)
            d->started = r;
        d->decided = r.trial == DFQ_LOOP_TRIAL_KEPT || r.trial == DFQ_LOOP_TRIAL_REVERTED;
        if (d->decided)
            d->ended = r;
        d->episodes = e + 1;
    }
}

/* The returns of the trial, against -5 before it: a revert exactly when worse by more than
 * the margin (1.0). A revert gives generation 1 back with the very model of a loop that
 * never trained generation 2 and was fed the same episodes; a keep leaves generation 2. */
START_TEST(trial_reverts_a_worse_candidate_and_keeps_the_others)
{
    static const struct {
        double trial_return;
        int reverts;
    } cases[] = {{-10.0, 1}, {-6.5, 1}, {-5.5, 0}, {-5.0, 0}, {-3.0, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        dfq_loop_config cfg;
        trial_config(&cfg);
        dfq_loop *loop = NULL;
        ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
        static drive_result d;
        drive(loop, 21, 200, cases[c].trial_return, NULL, &d);
        ck_assert_msg(d.decided, "case %zu: no trial decided in %d episodes", c, d.episodes);
        ck_assert_int_eq(d.started.generation, 2);
        ck_assert_uint_eq(d.started.trial_n_before, TRIAL);
        ck_assert(fabs(d.started.trial_before + 5.0) < 1e-5);
        ck_assert_uint_eq(d.ended.trial_n_after, TRIAL);
        ck_assert_uint_eq(d.ended.trial_n_before, TRIAL);
        ck_assert(fabs(d.ended.trial_after - cases[c].trial_return) < 1e-5);
        ck_assert_int_eq(d.ended.trial, cases[c].reverts ? DFQ_LOOP_TRIAL_REVERTED : DFQ_LOOP_TRIAL_KEPT);
        ck_assert_int_eq(d.ended.generation, cases[c].reverts ? 1 : 2);
        ck_assert_int_eq(dfq_loop_generation(loop), d.ended.generation);
        ck_assert(!dfq_loop_trial_running(loop, NULL));
        ck_assert(!d.ended.transferred);
        if (cases[c].reverts) {
            /* the control: the same episodes, generation 2 never due */
            dfq_loop_config never = cfg;
            never.growth = 1000.0;
            dfq_loop *control = NULL;
            ck_assert_int_eq(dfq_loop_create(&control, &never), DFQ_OK);
            static drive_result dc;
            drive(control, 21, d.episodes, 0.0, d.returns, &dc);
            ck_assert_int_eq(dfq_loop_generation(control), 1);
            uint8_t *m0, *m1;
            size_t l0, l1;
            ck_assert_int_eq(dfq_loop_model(loop, &m0, &l0), DFQ_OK);
            ck_assert_int_eq(dfq_loop_model(control, &m1, &l1), DFQ_OK);
            ck_assert_uint_eq(l0, l1);
            ck_assert_msg(memcmp(m0, m1, l0) == 0, "case %zu: the reverted model is not generation 1's", c);
            dfq_free(m0);
            dfq_free(m1);
            dfq_loop_destroy(control);
        }
        dfq_loop_destroy(loop);
    }
}
END_TEST

/* A training that falls due during a trial (growth 1.05: due at once) waits: the update
 * after the one that decided the trial trains it; a run may end inside a trial, and
 * dfq_loop_restore ends one (the restored generation final). */
START_TEST(a_training_due_in_a_trial_waits_for_its_end)
{
    dfq_loop_config cfg;
    trial_config(&cfg);
    cfg.growth = 1.05;
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    static drive_result d;
    drive(loop, 22, 200, -5.0, NULL, &d);
    ck_assert(d.decided && d.ended.trial == DFQ_LOOP_TRIAL_KEPT && !d.ended.trained);
    ck_assert_uint_ge(dfq_loop_observations(loop), dfq_loop_next_training(loop)); /* overdue */
    ck_assert(dfq_loop_training_due(loop));
    dfq_rng rng;
    dfq_rng_seed(&rng, 23);
    feed_episode(loop, &rng, -5.0);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert(r.trained && r.trial == DFQ_LOOP_TRIAL_STARTED && r.generation == 3);
    ck_assert_uint_eq(r.trial_n_before, TRIAL); /* generation 2's own trial episodes */
    size_t episodes = 9;
    feed_episode(loop, &rng, -5.0);
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert(dfq_loop_trial_running(loop, &episodes) && episodes == 1 && !r.trained);
    /* a restore: no trial, the restored generation acts */
    ck_assert_int_eq(dfq_loop_restore(loop, dfq_loop_autoencoder(loop), 3, r.observations), DFQ_OK);
    ck_assert(!dfq_loop_trial_running(loop, &episodes) && episodes == 0);
    dfq_loop_destroy(loop);
}
END_TEST

START_TEST(bad_trial_settings_are_refused)
{
    dfq_loop_config cfg;
    trial_config(&cfg);
    dfq_loop *loop = NULL;
    cfg.trial_episodes = 0;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    trial_config(&cfg);
    cfg.trial_margin = NAN;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    trial_config(&cfg);
    cfg.accept = (dfq_loop_accept)3;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    ck_assert_ptr_null(loop);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("loop");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, autoencoders_at_every_doubling);
    tcase_add_test(tc, model_file_gives_the_same_policy);
    tcase_add_test(tc, reproducible_and_resumable);
    tcase_add_test(tc, given_changes_replay_a_loop);
    tcase_add_test(tc, a_worse_autoencoder_is_discarded);
    tcase_add_test(tc, heldout_residual_prefers_codes_that_know_the_state);
    tcase_add_test(tc, residual_rule_rejects_and_accepts);
    tcase_add_test(tc, a_residual_tie_is_decided_by_the_reconstruction);
    tcase_add_test(tc, bad_arguments_are_refused);
    tcase_add_test(tc, candidates_keep_the_better_autoencoder);
    tcase_add_test(tc, velocity_features_are_code_and_change);
    tcase_add_test(tc, trial_reverts_a_worse_candidate_and_keeps_the_others);
    tcase_add_test(tc, a_training_due_in_a_trial_waits_for_its_end);
    tcase_add_test(tc, bad_trial_settings_are_refused);
    suite_add_tcase(s, tc);
    return s;
}
