/* dfq_loop.c: storage of observations and transitions, the re-training schedule, encoding,
 * FQI and Q transfer of the DFQ loop (dfq_loop.h); the held-out residual of
 * DFQ_LOOP_ACCEPT_RESIDUAL is in dfq_loop_residual.c. */
#include "dfq_loop.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_encoder.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_geometry.h"
#include "dfq_model.h"
#include "dfq_loop_internal.h"
#include "dfq_trial.h"
#include "dfq_world.h"

void dfq_loop_config_default(dfq_loop_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    snprintf(cfg->topology, sizeof cfg->topology, "lange2010");
    cfg->first_training = 100;
    cfg->growth = 2.0;
    dfq_autoencoder_config_default(&cfg->autoencoder);
    cfg->approximator = DFQ_APPROX_GRID;
    cfg->grid_cells = 20;
    cfg->grid_margin = 0.05;
    cfg->irregular_centres = 400;
    cfg->kernel_bandwidth = 0.02;
    dfq_fqi_config_default(&cfg->fqi);
    cfg->transfer = 1;
    cfg->unhit = DFQ_UNHIT_NEAREST;
    cfg->keep_better = 1;
    cfg->accept = DFQ_LOOP_ACCEPT_RECONSTRUCTION;
    cfg->holdout = 0.2;
    cfg->trial_episodes = 20;
    cfg->trial_margin = 1.0;
    cfg->candidates = 1;
    cfg->frames = 1;
    cfg->actions = 4;
    cfg->seed = 1;
}

void dfq_loop_destroy(dfq_loop *loop)
{
    if (!loop)
        return;
    dfq_free(loop->obs);
    dfq_free(loop->trans);
    dfq_encoder_destroy(loop->fast);
    dfq_net_destroy(loop->encoder);
    dfq_net_destroy(loop->ae);
    dfq_free(loop->codes);
    dfq_free(loop->old_codes);
    dfq_approx_destroy(loop->q);
    dfq_approx_destroy(loop->old_q);
    dfq_net_destroy(loop->trial_previous);
    dfq_trial_ledger_free(&loop->returns);
    dfq_free(loop);
}

/* Makes loop->ae the current autoencoder: new encoder half and its engine. */
static int install_encoder(dfq_loop *loop)
{
    dfq_net *encoder = NULL;
    dfq_encoder *fast = NULL;
    int rc = dfq_autoencoder_encoder(&encoder, loop->ae);
    if (!rc)
        rc = dfq_encoder_create(&fast, encoder, 1);
    if (rc) {
        dfq_net_destroy(encoder);
        return rc;
    }
    dfq_encoder_destroy(loop->fast);
    dfq_net_destroy(loop->encoder);
    loop->encoder = encoder;
    loop->fast = fast;
    loop->encoded = 0;
    return DFQ_OK;
}

int dfq_loop_create(dfq_loop **out, const dfq_loop_config *cfg)
{
    *out = NULL;
    if (!cfg || cfg->first_training < 1 || !(cfg->growth > 1.0) || cfg->actions < 1 ||
        cfg->actions > DFQ_APPROX_MAX_ACTIONS || cfg->grid_cells < 1 || cfg->grid_margin < 0 ||
        cfg->irregular_centres < 1 || !(cfg->kernel_bandwidth > 0) || cfg->candidates < 1 ||
        cfg->candidates > 64 || cfg->frames < 1 || cfg->frames > 2 || !(cfg->holdout > 0.0 && cfg->holdout < 1.0) || cfg->trial_episodes < 1 ||
        !isfinite(cfg->trial_margin) || !(cfg->refit_growth == 0.0 || (cfg->refit_growth >= 1.0 && isfinite(cfg->refit_growth))) ||
        memchr(cfg->topology, '\0', sizeof cfg->topology) == NULL)
        return DFQ_ERR_INVALID;
    if ((cfg->unhit != DFQ_UNHIT_NEAREST && cfg->unhit != DFQ_UNHIT_ZERO) ||
        (cfg->approximator != DFQ_APPROX_GRID && cfg->approximator != DFQ_APPROX_IRREGULAR &&
         cfg->approximator != DFQ_APPROX_KERNEL) ||
        (cfg->accept != DFQ_LOOP_ACCEPT_RECONSTRUCTION && cfg->accept != DFQ_LOOP_ACCEPT_RESIDUAL &&
         cfg->accept != DFQ_LOOP_ACCEPT_TRIAL))
        return DFQ_ERR_INVALID;
    dfq_loop *loop = dfq_calloc(1, sizeof *loop);
    if (!loop)
        return DFQ_ERR_NOMEM;
    loop->cfg = *cfg;
    dfq_trial_ledger_init(&loop->returns);
    int rc = dfq_autoencoder_create(&loop->ae, cfg->topology, cfg->seed);
    if (!rc)
        rc = install_encoder(loop);
    if (rc) {
        dfq_loop_destroy(loop);
        return rc;
    }
    loop->pixels = dfq_net_inputs(loop->ae) / cfg->frames;
    if (loop->pixels * cfg->frames != dfq_net_inputs(loop->ae)) {
        dfq_loop_destroy(loop);
        return DFQ_ERR_INVALID;
    }
    loop->code_dim = dfq_net_outputs(loop->encoder);
    loop->feature_dim = loop->cfg.velocity ? 2 * loop->code_dim : loop->code_dim;
    if (loop->feature_dim > DFQ_APPROX_MAX_DIM) {
        dfq_loop_destroy(loop);
        return DFQ_ERR_INVALID;
    }
    loop->next_training = cfg->first_training;
    *out = loop;
    return DFQ_OK;
}

/* Grows obs and codes to hold at least `need` observations. */
static int reserve_observations(dfq_loop *loop, size_t need)
{
    if (need <= loop->obs_cap)
        return DFQ_OK;
    if (need > UINT32_MAX)
        return DFQ_ERR_INVALID;
    const dfq_grow_array arrays[] = {
        {(void **)&loop->obs, loop->pixels},
        {(void **)&loop->codes, loop->code_dim * sizeof *loop->codes},
        {loop->old_codes ? (void **)&loop->old_codes : NULL, /* only once it exists */
         loop->code_dim * sizeof *loop->old_codes},
    };
    return dfq_grow_arrays(arrays, 3, &loop->obs_cap, need, 256);
}

int dfq_loop_add_observation(dfq_loop *loop, const uint8_t *pixels, size_t *id)
{
    if (!loop || !pixels)
        return DFQ_ERR_INVALID;
    int rc = reserve_observations(loop, loop->n_obs + 1);
    if (rc)
        return rc;
    memcpy(loop->obs + loop->n_obs * loop->pixels, pixels, loop->pixels);
    if (id)
        *id = loop->n_obs;
    loop->n_obs++;
    return DFQ_OK;
}

/* dfq_loop_add_transition; starts: from begins an episode, whatever the last transition. */
static int store_transition(dfq_loop *loop, size_t from, int action, double reward, size_t to, unsigned flags,
                            int starts)
{
    if (!loop || from >= loop->n_obs || to >= loop->n_obs || action < 0 ||
        (size_t)action >= loop->cfg.actions || !isfinite(reward) ||
        (flags & ~(unsigned)(DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT)))
        return DFQ_ERR_INVALID;
    int rc = dfq_grow((void **)&loop->trans, &loop->trans_cap, loop->n_trans + 1, 256,
                      sizeof *loop->trans);
    if (rc)
        return rc;
    /* the episode goes on if from is the last transition's successor and that did not end */
    const stored_transition *last = loop->n_trans ? &loop->trans[loop->n_trans - 1] : NULL;
    int continues = !starts && last && last->to == from && !(last->flags & (DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT));
    size_t prev = continues ? last->from : from;
    rc = loop->cfg.accept != DFQ_LOOP_ACCEPT_TRIAL
             ? DFQ_OK
             : dfq_trial_ledger_add(&loop->returns, loop->n_trans, continues, reward,
                                    (flags & (DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT)) != 0, loop->acting);
    if (rc)
        return rc;
    loop->trans[loop->n_trans++] = (stored_transition){(uint32_t)prev, (uint32_t)from, (uint32_t)to, (float)reward,
                                                       (uint8_t)action, (uint8_t)flags};
    return DFQ_OK;
}

int dfq_loop_add_transition(dfq_loop *loop, size_t from, int action, double reward, size_t to,
                            unsigned flags)
{
    return store_transition(loop, from, action, reward, to, flags, 0);
}

int dfq_loop_add_transition_images(dfq_loop *loop, const uint8_t *from, int action,
                                   double reward, const uint8_t *to, unsigned flags, size_t *seq)
{
    if (!loop || !from || !to || action < 0 || (size_t)action >= loop->cfg.actions)
        return DFQ_ERR_INVALID;
    size_t before_obs = loop->n_obs, id_from, id_to;
    int rc = DFQ_OK;
    /* with two frames an image equal to the last one after an episode's end (or marked as a
     * start) starts another episode and is stored again: its pair is (from, from), as dfq_act
     * and the agent act on it, while the stored one's is (its predecessor, it) */
    const int starts = (flags & DFQ_LOOP_EPISODE_START) != 0;
    flags &= ~DFQ_LOOP_EPISODE_START;
    const stored_transition *last = loop->n_trans ? &loop->trans[loop->n_trans - 1] : NULL;
    int new_episode = starts || (last && (last->flags & (DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT)));
    if (loop->n_obs && !(loop->cfg.frames == 2 && new_episode) &&
        memcmp(loop->obs + (loop->n_obs - 1) * loop->pixels, from, loop->pixels) == 0)
        id_from = loop->n_obs - 1;
    else
        rc = dfq_loop_add_observation(loop, from, &id_from);
    if (!rc)
        rc = dfq_loop_add_observation(loop, to, &id_to);
    if (!rc)
        rc = store_transition(loop, id_from, action, reward, id_to, flags, starts);
    if (rc) {
        loop->n_obs = before_obs; /* all or nothing */
        return rc;
    }
    if (seq)
        *seq = loop->n_trans - 1;
    return DFQ_OK;
}

int dfq_loop_training_due(const dfq_loop *loop)
{
    return loop->n_obs >= loop->next_training && !loop->trial_previous;
}

/* frames 2: each observation's predecessor [n_obs], the `from` of the transition that led to
 * it (itself if none: an episode's start; dfq_loop_add_transition_images stores an episode's
 * start anew, but an observation given twice to dfq_loop_add_transition keeps its first
 * role). Built from the stored transitions when needed, not kept. */
static uint32_t *observation_predecessors(const dfq_loop *loop)
{
    uint32_t *pred = dfq_alloc((loop->n_obs ? loop->n_obs : 1) * sizeof *pred);
    if (!pred)
        return NULL;
    for (size_t k = 0; k < loop->n_obs; k++)
        pred[k] = (uint32_t)k;
    for (size_t t = loop->n_trans; t-- > 0;) /* backwards: the first transition to an id wins */
        pred[loop->trans[t].to] = loop->trans[t].from;
    return pred;
}

/* The autoencoder's input for observation k as bytes: the stored image (frames 1), or the pair
 * (predecessor pred[k], k) stacked into scratch [2 x pixels] (frames 2). */
static const uint8_t *observation_input(const dfq_loop *loop, const uint32_t *pred, size_t k, uint8_t *scratch)
{
    const uint8_t *cur = loop->obs + k * loop->pixels;
    if (loop->cfg.frames == 1)
        return cur;
    dfq_frames_stack(loop->obs + (size_t)pred[k] * loop->pixels, cur, loop->pixels, scratch);
    return scratch;
}

/* The autoencoder's inputs of observations first .. n_obs - 1 (floats [n][inputs] in [0, 1])
 * through `each`; stops at its first error. */
static int for_each_input(const dfq_loop *loop, size_t first, int (*each)(void *, size_t, const float *),
                          void *arg)
{
    const size_t inputs = loop->pixels * loop->cfg.frames;
    uint32_t *pred = loop->cfg.frames == 1 ? NULL : observation_predecessors(loop);
    uint8_t *scratch = dfq_alloc(inputs);
    float *x = dfq_alloc(inputs * sizeof *x);
    int rc = x && scratch && (loop->cfg.frames == 1 || pred) ? DFQ_OK : DFQ_ERR_NOMEM;
    for (size_t k = first; k < loop->n_obs && !rc; k++) {
        dfq_world_unquantize(observation_input(loop, pred, k, scratch), inputs, x);
        rc = each(arg, k, x);
    }
    dfq_free(x);
    dfq_free(scratch);
    dfq_free(pred);
    return rc;
}

typedef struct input_copy {
    float *x;
    size_t inputs;
} input_copy;

static int copy_input(void *arg, size_t k, const float *x)
{
    input_copy *c = arg;
    memcpy(c->x + k * c->inputs, x, c->inputs * sizeof *x);
    return DFQ_OK;
}

/* The autoencoder's training set: floats [n_obs][inputs] in [0, 1] from the stored bytes */
static float *observations_as_floats(const dfq_loop *loop)
{
    input_copy c = {NULL, loop->pixels * loop->cfg.frames};
    c.x = dfq_alloc((loop->n_obs ? loop->n_obs : 1) * c.inputs * sizeof *c.x);
    if (c.x && for_each_input(loop, 0, copy_input, &c)) {
        dfq_free(c.x);
        c.x = NULL;
    }
    return c.x;
}

/* Makes the candidate `ae` (taken over: destroyed on failure) the current feature space, the
 * next generation, in an update whose observations all have their codes in the current one:
 * those codes and the approximator are kept for the transfer (old_codes, old_q). With
 * on_trial the previous autoencoder is kept alongside (trial_previous) until the trial ends,
 * else destroyed. */
static int install_candidate(dfq_loop *loop, dfq_net *ae, int on_trial)
{
    if (!loop->old_codes) {
        loop->old_codes = dfq_alloc(loop->obs_cap * loop->code_dim * sizeof(float));
        if (!loop->old_codes) {
            dfq_net_destroy(ae);
            return DFQ_ERR_NOMEM;
        }
    }
    dfq_net *previous = loop->ae;
    loop->ae = ae;
    int rc = install_encoder(loop);
    if (rc) {
        loop->ae = previous;
        dfq_net_destroy(ae);
        return rc;
    }
    if (on_trial) {
        loop->trial_previous = previous;
        loop->trial_previous_stamp = loop->acting;
    } else
        dfq_net_destroy(previous);
    loop->acting = ++loop->stamps;
    memcpy(loop->old_codes, loop->codes, loop->n_obs * loop->code_dim * sizeof(float));
    dfq_approx_destroy(loop->old_q);
    loop->old_q = loop->q; /* NULL if no FQI ran in the previous generation */
    loop->old_geometry_at = loop->geometry_at;
    loop->q = NULL;
    loop->generation++;
    loop->trained_at = loop->n_obs;
    return DFQ_OK;
}

static int train_autoencoder(dfq_loop *loop, dfq_loop_report *r)
{
    dfq_net *ae = NULL;
    float *x = observations_as_floats(loop);
    int rc = x ? DFQ_OK : DFQ_ERR_NOMEM;
    dfq_autoencoder_config ac = loop->cfg.autoencoder;
    r->candidate = 0;
    if (!rc && loop->cfg.warm_start) {
        if (loop->generation > 0)
            ac.pretrain_epochs = 0; /* a warm start fine-tunes the previous, pre-trained net */
        rc = dfq_net_slice(&ae, loop->ae, 0, loop->ae->n_layers);
        if (!rc)
            rc = dfq_autoencoder_train(ae, x, loop->n_obs, &ac, &r->autoencoder);
    } else if (!rc) {
        rc = dfq_autoencoder_train_best(&ae, loop->cfg.topology,
                                        loop->cfg.seed + (uint64_t)loop->generation + 1,
                                        (int)loop->cfg.candidates, x, loop->n_obs, &ac,
                                        &r->autoencoder, &r->candidate);
    }
    int by_residual = loop->cfg.accept == DFQ_LOOP_ACCEPT_RESIDUAL;
    r->previous_error = r->residual_current = r->residual_candidate = NAN;
    if (!rc && loop->cfg.keep_better && loop->generation > 0)
        rc = dfq_autoencoder_error(loop->ae, x, NULL, loop->n_obs, ac.threads, &r->previous_error);
    dfq_free(x);
    if (!rc && by_residual && loop->generation > 0)
        rc = dfq_loop_compare_residuals(loop, ae, r);
    if (rc) {
        dfq_net_destroy(ae);
        return rc;
    }
    r->trained = 1;
    double next = ceil((double)loop->n_obs * loop->cfg.growth);
    int worse_reconstruction = loop->cfg.keep_better && !(r->previous_error > r->autoencoder.final_error);
    int discard = loop->generation > 0 &&
                  (by_residual && !dfq_loop_residuals_tie(r) ? !(r->residual_candidate < r->residual_current)
                                                    : worse_reconstruction);
    if (discard) {
        /* the candidate reconstructs the data worse than the current net, or fits their
         * held-out transitions worse: keep the current feature space (and its Q-function);
         * the schedule moves on all the same */
        dfq_net_destroy(ae);
        r->kept_previous = 1;
        loop->trained_at = loop->n_obs;
        loop->next_training = next > (double)SIZE_MAX / 2 ? SIZE_MAX / 2 : (size_t)next;
        return DFQ_OK;
    }
    /* DFQ_LOOP_ACCEPT_TRIAL: on trial if the previous feature space (not the random
     * encoder) acted in a complete episode; it is kept alongside until the trial ends */
    size_t before = loop->generation > 0 && loop->cfg.accept == DFQ_LOOP_ACCEPT_TRIAL
                        ? dfq_trial_ledger_count(&loop->returns, loop->acting)
                        : 0;
    if ((rc = install_candidate(loop, ae, before > 0)))
        return rc;
    if (before) {
        r->trial = DFQ_LOOP_TRIAL_STARTED;
        r->trial_before = dfq_trial_ledger_mean(&loop->returns, loop->trial_previous_stamp,
                                                loop->cfg.trial_episodes, 1, &r->trial_n_before);
    }
    loop->next_training = next > (double)SIZE_MAX / 2 ? SIZE_MAX / 2 : (size_t)next;
    return DFQ_OK;
}

/* Encodes observations first .. n_obs - 1 with `fast` into codes [n_obs][code_dim], one
 * image at a time (10 us each), exactly as dfq_policy does; *done gets the index after the
 * last one encoded. */
typedef struct encoding {
    dfq_encoder *fast;
    float *codes;
    size_t code_dim, done;
} encoding;

static int encode_input(void *arg, size_t k, const float *x)
{
    encoding *e = arg;
    int rc = dfq_encoder_encode(e->fast, x, e->codes + k * e->code_dim);
    if (!rc)
        e->done = k + 1;
    return rc;
}

int dfq_loop_encode_observations(const dfq_loop *loop, dfq_encoder *fast, size_t first, float *codes,
                                 size_t *done)
{
    encoding e = {fast, codes, loop->code_dim, first};
    int rc = for_each_input(loop, first, encode_input, &e);
    *done = e.done; /* the failed one is not encoded */
    return rc;
}

/* Encodes the observations not yet encoded with the current encoder. */
static int encode_new(dfq_loop *loop)
{
    return dfq_loop_encode_observations(loop, loop->fast, loop->encoded, loop->codes, &loop->encoded);
}

/* The state features of observation `cur` whose predecessor is `prev` (cur itself at an
 * episode's start): its code z, and with velocity features also z - z_prev.
 * out [feature_dim]. */
static void features_of(const dfq_loop *loop, const float *codes, size_t prev, size_t cur, float *out)
{
    size_t d = loop->code_dim;
    const float *z = codes + cur * d, *zp = codes + prev * d;
    for (size_t i = 0; i < d; i++)
        out[i] = z[i];
    for (size_t i = 0; loop->feature_dim > d && i < d; i++)
        out[d + i] = z[i] - zp[i];
}

/* Feature-space transitions from stored ones with the given codes: every one, or with a
 * mask [n_trans] those whose mask is `want`. */
int dfq_loop_build_subset(const dfq_loop *loop, const float *codes, const uint8_t *mask, uint8_t want,
                          dfq_fqi_transitions **out)
{
    int rc = dfq_fqi_transitions_create(out, loop->feature_dim, loop->n_trans);
    float zf[DFQ_APPROX_MAX_DIM], zt[DFQ_APPROX_MAX_DIM];
    for (size_t t = 0; t < loop->n_trans && !rc; t++) {
        const stored_transition *s = &loop->trans[t];
        if (mask && mask[t] != want)
            continue;
        features_of(loop, codes, s->prev, s->from, zf);
        features_of(loop, codes, s->from, s->to, zt);
        rc = dfq_fqi_transitions_add(*out, zf, s->action, s->reward, zt, s->flags);
    }
    if (rc) {
        dfq_fqi_transitions_destroy(*out);
        *out = NULL;
    }
    return rc;
}

/* Feature-space transitions from every stored one with the given codes. */
static int build_set(const dfq_loop *loop, const float *codes, dfq_fqi_transitions **out)
{
    return dfq_loop_build_subset(loop, codes, NULL, 0, out);
}

/* The points a new feature space's geometry is fitted to: the codes of the observations, or
 * with velocity features the start features of the transitions ([*n][feature_dim]; *owned
 * says whether the caller frees them). NULL when out of memory. */
static const float *geometry_points(const dfq_loop *loop, const float *codes, size_t *n, int *owned)
{
    *owned = loop->feature_dim > loop->code_dim;
    if (!*owned) {
        *n = loop->n_obs;
        return codes;
    }
    *n = loop->n_trans;
    float *p = dfq_alloc((loop->n_trans ? loop->n_trans : 1) * loop->feature_dim * sizeof *p);
    for (size_t t = 0; p && t < loop->n_trans; t++)
        features_of(loop, codes, loop->trans[t].prev, loop->trans[t].from, p + t * loop->feature_dim);
    return p;
}

/* The approximator of a new feature space, its geometry from the codes [n_obs][code_dim]
 * (dfq_geometry_fit); with warm, a refit of the current space's within the generation. */
static int create_geometry(const dfq_loop *loop, const float *codes, const dfq_approx *warm, dfq_approx **out)
{
    size_t d = loop->feature_dim, n;
    int owned;
    const float *points = geometry_points(loop, codes, &n, &owned);
    if (!points)
        return DFQ_ERR_NOMEM;
    dfq_rng rng;
    if (warm)
        dfq_geometry_refit_rng(loop->cfg.seed, loop->generation, loop->n_obs, &rng);
    else
        dfq_rng_seed(&rng, loop->cfg.seed ^ (0x9e37u + (uint64_t)loop->generation));
    int rc = dfq_geometry_fit(&loop->cfg, points, n, d, &rng, warm, out);
    if (owned)
        dfq_free((void *)points);
    return rc;
}

/* The approximator of a new feature space with codes [n_obs][code_dim] (or with warm, the
 * refit of the current one): its geometry, and the unhit rule of the config. */
int dfq_loop_create_approximator(const dfq_loop *loop, const float *codes, const dfq_approx *warm,
                                 dfq_approx **out)
{
    int rc = create_geometry(loop, codes, warm, out);
    if (!rc && (rc = dfq_approx_set_unhit(*out, loop->cfg.unhit))) {
        dfq_approx_destroy(*out);
        *out = NULL;
    }
    return rc;
}

/* FQI on all transitions into loop->q, from Q_0, or (from != NULL) from the Q transferred
 * out of `from`, whose features come from from_codes [n_obs][code_dim] (section III-D). */
static int run_fqi(dfq_loop *loop, const dfq_approx *from, const float *from_codes, dfq_loop_report *r)
{
    dfq_fqi_transitions *set = NULL, *old_set = NULL;
    dfq_fqi *fqi = NULL;
    int rc = build_set(loop, loop->codes, &set);
    if (!rc)
        rc = dfq_fqi_create(&fqi, loop->q, set);
    if (!rc && from) {
        rc = build_set(loop, from_codes, &old_set);
        if (!rc)
            rc = dfq_fqi_transfer(fqi, from, old_set, loop->cfg.fqi.gamma);
        if (!rc)
            r->transferred = 1;
    }
    if (!rc) {
        rc = dfq_fqi_iterate(fqi, &loop->cfg.fqi, &r->fqi);
        r->fqi_converged = rc == DFQ_OK;
        if (rc == DFQ_ERR_NOT_CONVERGED)
            rc = DFQ_OK; /* Q holds the last iterate: usable, and reported */
    }
    dfq_fqi_destroy(fqi);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old_set);
    return rc;
}

/* Step E. A new feature space: a new approximator, FQI from the Q transferred out of the
 * previous space (with transfer). The same space whose data grew by refit_growth since its
 * geometry was fitted (not in an update that reinstated it: `may_refit` 0): the geometry
 * refitted to the current codes and FQI from the Q carried over from the previous geometry
 * (with transfer; the same dfq_fqi_transfer, within one feature space). Otherwise FQI from
 * Q_0 in the current approximator. */
static int fit_q(dfq_loop *loop, int may_refit, dfq_loop_report *r)
{
    dfq_approx *previous = loop->q;
    int rc;
    if (!previous) {
        rc = dfq_loop_create_approximator(loop, loop->codes, NULL, &loop->q);
        int transfer = loop->cfg.transfer && loop->old_q && loop->generation > 0;
        if (!rc)
            rc = run_fqi(loop, transfer ? loop->old_q : NULL, loop->old_codes, r);
    } else if (may_refit && dfq_geometry_refit_due(loop->cfg.refit_growth, loop->n_obs, loop->geometry_at)) {
        dfq_approx *refitted = NULL;
        rc = dfq_loop_create_approximator(loop, loop->codes, previous, &refitted);
        if (rc)
            return rc;
        loop->q = refitted;
        rc = run_fqi(loop, loop->cfg.transfer ? previous : NULL, loop->codes, r);
        if (rc) {
            dfq_approx_destroy(refitted); /* the previous geometry stays */
            loop->q = previous;
            return rc;
        }
        dfq_approx_destroy(previous);
        r->refitted = 1;
    } else
        return run_fqi(loop, NULL, NULL, r);
    if (rc) {
        dfq_approx_destroy(loop->q);
        loop->q = NULL;
        return rc;
    }
    loop->geometry_at = loop->n_obs;
    return DFQ_OK;
}

/* The end of a trial (decide_trial, or a given change). keep: the candidate is final (the
 * previous autoencoder is released). Else the revert: the previous autoencoder and its
 * approximator are reinstated (every observation encoded again by it, FQI from Q_0 then re-fits
 * its Q on all transitions) and the candidate is discarded; on failure the trial goes on. */
static int end_trial(dfq_loop *loop, int keep, dfq_loop_report *r)
{
    if (keep) {
        dfq_net_destroy(loop->trial_previous);
        loop->trial_previous = NULL;
        r->trial = DFQ_LOOP_TRIAL_KEPT;
        return DFQ_OK;
    }
    dfq_net *candidate = loop->ae;
    loop->ae = loop->trial_previous;
    int rc = install_encoder(loop);
    if (rc) {
        loop->ae = candidate; /* as it was: the trial goes on */
        return rc;
    }
    dfq_net_destroy(candidate);
    loop->trial_previous = NULL;
    dfq_approx_destroy(loop->q);
    loop->q = loop->old_q; /* its geometry; step E fits its values from Q_0 */
    loop->geometry_at = loop->old_geometry_at;
    loop->old_q = NULL;
    loop->generation--;
    loop->acting = loop->trial_previous_stamp;
    r->trial = DFQ_LOOP_TRIAL_REVERTED;
    return DFQ_OK;
}

/* DFQ_LOOP_ACCEPT_TRIAL: a trial whose candidate acted in trial_episodes complete episodes
 * is decided by dfq_trial_verdict (end_trial). */
static int decide_trial(dfq_loop *loop, dfq_loop_report *r)
{
    size_t n = loop->cfg.trial_episodes;
    if (dfq_trial_ledger_count(&loop->returns, loop->acting) < n)
        return DFQ_OK;
    r->trial_before = dfq_trial_ledger_mean(&loop->returns, loop->trial_previous_stamp, n, 1, &r->trial_n_before);
    r->trial_after = dfq_trial_ledger_mean(&loop->returns, loop->acting, n, 0, &r->trial_n_after);
    return end_trial(loop, !dfq_trial_verdict(r->trial_before, r->trial_after, loop->cfg.trial_margin), r);
}

/* A report with nothing measured yet. */
static void report_start(dfq_loop_report *r)
{
    memset(r, 0, sizeof *r);
    r->trial_before = r->trial_after = NAN;
}

/* Steps D and E after step C (r->trial says whether it reinstated a feature space, which gets
 * no refit), which ran from t0 and failed with rc (then nothing more is done); the report's
 * counts and times into *report (may be NULL). */
static int finish_update(dfq_loop *loop, int rc, dfq_loop_report *r, double t0, dfq_loop_report *report)
{
    double t1 = dfq_train_clock();
    if (!rc)
        rc = encode_new(loop);
    double t2 = dfq_train_clock();
    if (!rc && loop->n_trans > 0 && loop->generation > 0)
        rc = fit_q(loop, r->trial != DFQ_LOOP_TRIAL_REVERTED, r);
    double t3 = dfq_train_clock();
    r->generation = loop->generation;
    r->observations = loop->n_obs;
    r->transitions = loop->n_trans;
    r->seconds_train = t1 - t0;
    r->seconds_encode = t2 - t1;
    r->seconds_fqi = t3 - t2;
    if (report)
        *report = *r;
    return rc;
}

int dfq_loop_update(dfq_loop *loop, dfq_loop_report *report)
{
    if (!loop)
        return DFQ_ERR_INVALID;
    dfq_loop_report r;
    report_start(&r);
    int rc = DFQ_OK;
    double t0 = dfq_train_clock();
    if (loop->trial_previous) {
        rc = decide_trial(loop, &r); /* a training due waits for the next update */
    } else if (dfq_loop_training_due(loop)) {
        rc = encode_new(loop); /* every observation gets its old code, for the transfer */
        if (!rc)
            rc = train_autoencoder(loop, &r);
    }
    return finish_update(loop, rc, &r, t0, report);
}

int dfq_loop_update_given(dfq_loop *loop, dfq_loop_change change, const dfq_net *ae, dfq_loop_report *report)
{
    int installs = change == DFQ_LOOP_CHANGE_FINAL || change == DFQ_LOOP_CHANGE_TRIAL;
    int ends = change == DFQ_LOOP_CHANGE_KEEP || change == DFQ_LOOP_CHANGE_REVERT;
    if (!loop || (!installs && !ends && change != DFQ_LOOP_CHANGE_NONE) ||
        (installs && (!ae || !dfq_net_same_topology(ae, loop->ae))))
        return DFQ_ERR_INVALID;
    if ((installs || ends) && (loop->trial_previous != NULL) != ends)
        return DFQ_ERR_STATE; /* a change while a trial runs, or a trial's end without one */
    dfq_loop_report r;
    report_start(&r);
    loop->next_training = SIZE_MAX; /* no training of its own from now on */
    double t0 = dfq_train_clock();
    int rc = DFQ_OK;
    if (installs) {
        dfq_net *copy = NULL;
        rc = encode_new(loop); /* every observation gets its old code, for the transfer */
        if (!rc)
            rc = dfq_net_slice(&copy, ae, 0, ae->n_layers);
        if (!rc)
            rc = install_candidate(loop, copy, change == DFQ_LOOP_CHANGE_TRIAL);
        r.trained = !rc;
        r.trial = !rc && change == DFQ_LOOP_CHANGE_TRIAL ? DFQ_LOOP_TRIAL_STARTED : DFQ_LOOP_TRIAL_NONE;
    } else if (ends)
        rc = end_trial(loop, change == DFQ_LOOP_CHANGE_KEEP, &r);
    return finish_update(loop, rc, &r, t0, report);
}

int dfq_loop_generation(const dfq_loop *loop) { return loop->generation; }

int dfq_loop_trial_running(const dfq_loop *loop, size_t *episodes)
{
    if (episodes)
        *episodes = loop->trial_previous ? dfq_trial_ledger_count(&loop->returns, loop->acting) : 0;
    return loop->trial_previous != NULL;
}
size_t dfq_loop_observations(const dfq_loop *loop) { return loop->n_obs; }
size_t dfq_loop_pixels(const dfq_loop *loop) { return loop->pixels; }
size_t dfq_loop_frames(const dfq_loop *loop) { return loop->cfg.frames; }
size_t dfq_loop_transitions(const dfq_loop *loop) { return loop->n_trans; }
size_t dfq_loop_next_training(const dfq_loop *loop) { return loop->next_training; }
const dfq_net *dfq_loop_autoencoder(const dfq_loop *loop) { return loop->ae; }
const dfq_net *dfq_loop_encoder(const dfq_loop *loop) { return loop->encoder; }
const dfq_approx *dfq_loop_qfunction(const dfq_loop *loop) { return loop->q; }

const uint8_t *dfq_loop_observation(const dfq_loop *loop, size_t id)
{
    return id < loop->n_obs ? loop->obs + id * loop->pixels : NULL;
}

const float *dfq_loop_codes(const dfq_loop *loop, size_t *encoded)
{
    if (encoded)
        *encoded = loop->encoded;
    return loop->codes;
}

int dfq_loop_transition_features(const dfq_loop *loop, size_t t, float *from, float *to)
{
    if (!loop || t >= loop->n_trans || !from || !to || loop->trans[t].to >= loop->encoded)
        return DFQ_ERR_INVALID;
    const stored_transition *s = &loop->trans[t];
    features_of(loop, loop->codes, s->prev, s->from, from);
    features_of(loop, loop->codes, s->from, s->to, to);
    return DFQ_OK;
}

size_t dfq_loop_feature_size(const dfq_loop *loop)
{
    return loop->feature_dim;
}

int dfq_loop_model(const dfq_loop *loop, uint8_t **out, size_t *out_len)
{
    *out = NULL;
    *out_len = 0;
    uint8_t *net = NULL, *q = NULL;
    size_t net_len = 0, q_len = 0;
    int rc = dfq_model_net_encode(loop->encoder, &net, &net_len);
    if (!rc && loop->q) {
        q_len = dfq_approx_serialized_size(loop->q);
        q = dfq_alloc(q_len);
        rc = q ? dfq_approx_serialize(loop->q, q, q_len, NULL) : DFQ_ERR_NOMEM;
    }
    char meta[DFQ_MODEL_META_MAX];
    const dfq_model_meta fields = {loop->generation, (long)loop->n_obs, (long)loop->n_trans};
    int meta_len = dfq_model_meta_format(&fields, meta, sizeof meta);
    if (!rc && meta_len < 0)
        rc = meta_len;
    if (!rc) {
        dfq_model_section sections[3] = {{DFQ_MODEL_NET, net, net_len},
                                         {DFQ_MODEL_META, (const uint8_t *)meta, (size_t)meta_len},
                                         {DFQ_MODEL_QFUNCTION, q, q_len}};
        rc = dfq_model_pack(sections, loop->q ? 3 : 2, out, out_len);
    }
    dfq_free(net);
    dfq_free(q);
    return rc;
}

int dfq_loop_restore(dfq_loop *loop, const dfq_net *ae, int generation, size_t trained_at)
{
    if (!loop || !ae || generation < 0 || !dfq_net_same_topology(ae, loop->ae))
        return DFQ_ERR_INVALID;
    dfq_net *copy = NULL;
    int rc = dfq_net_slice(&copy, ae, 0, ae->n_layers);
    if (rc)
        return rc;
    dfq_net *previous = loop->ae;
    loop->ae = copy;
    if ((rc = install_encoder(loop))) {
        loop->ae = previous;
        dfq_net_destroy(copy);
        return rc;
    }
    dfq_net_destroy(previous);
    dfq_approx_destroy(loop->q);
    dfq_approx_destroy(loop->old_q);
    loop->q = loop->old_q = NULL;
    dfq_net_destroy(loop->trial_previous); /* no trial is resumed */
    loop->trial_previous = NULL;
    size_t first = 0; /* the episodes from observation trained_at on are this generation's */
    while (first < loop->n_trans && loop->trans[first].from < trained_at)
        first++;
    loop->acting = ++loop->stamps;
    dfq_trial_ledger_restamp(&loop->returns, first, loop->acting);
    loop->generation = generation;
    loop->trained_at = trained_at;
    double next = generation == 0 ? (double)loop->cfg.first_training
                                  : ceil((double)trained_at * loop->cfg.growth);
    loop->next_training = (size_t)next;
    return DFQ_OK;
}
