/* dfq_loop_internal.h: the representation of a dfq_loop, shared by the files of the loop
 * module only (dfq_loop.c: storage, schedule, encoding, FQI; dfq_loop_residual.c: the held-out
 * residual of DFQ_LOOP_ACCEPT_RESIDUAL). Not a public header (not installed). */
#ifndef DFQ_LOOP_INTERNAL_H
#define DFQ_LOOP_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_encoder.h"
#include "dfq_fqi.h"
#include "dfq_loop.h"
#include "dfq_trial.h"

typedef struct stored_transition {
    uint32_t prev, from, to; /* prev: from's predecessor in its episode (from at its start) */
    float reward;
    uint8_t action, flags;
} stored_transition;

struct dfq_loop {
    dfq_loop_config cfg;
    size_t pixels;          /* per observation */
    size_t code_dim;
    size_t feature_dim;     /* code_dim, or 2 x code_dim with velocity features */
    uint8_t *obs;           /* [obs_cap][pixels] */
    size_t n_obs, obs_cap;
    stored_transition *trans;
    size_t n_trans, trans_cap;
    dfq_net *ae, *encoder;
    dfq_encoder *fast;      /* the encoder, one image at a time (as the agent's policy) */
    int generation;
    size_t trained_at, next_training;
    float *codes;           /* [obs_cap][code_dim] */
    size_t encoded;
    float *old_codes;       /* codes of the previous generation, for transfer */
    dfq_approx *q, *old_q;
    size_t geometry_at, old_geometry_at; /* observations when q's, old_q's geometry was fitted */
    /* DFQ_LOOP_ACCEPT_TRIAL: the training episodes' returns, stamped with the feature space
     * that acted (`acting`; a new stamp for each one installed); during a trial the previous
     * autoencoder (its approximator is old_q) and its stamp */
    dfq_trial_ledger returns;
    uint32_t acting, stamps;
    dfq_net *trial_previous;
    uint32_t trial_previous_stamp;
};

/* Encodes observations first .. n_obs - 1 with `fast` into codes [n_obs][code_dim], one image
 * at a time, exactly as dfq_policy does; *done gets the index after the last one encoded. */
int dfq_loop_encode_observations(const dfq_loop *loop, dfq_encoder *fast, size_t first, float *codes,
                                 size_t *done);
/* Feature-space transitions from stored ones with the given codes [n_obs][code_dim]: every
 * one (mask NULL), or those whose mask [n_trans] is `want`. */
int dfq_loop_build_subset(const dfq_loop *loop, const float *codes, const uint8_t *mask, uint8_t want,
                          dfq_fqi_transitions **out);
/* The approximator of a new feature space with codes [n_obs][code_dim] (or with warm, the
 * refit of the current one): its geometry, and the unhit rule of the config. */
int dfq_loop_create_approximator(const dfq_loop *loop, const float *codes, const dfq_approx *warm,
                                 dfq_approx **out);

/* DFQ_LOOP_ACCEPT_RESIDUAL (dfq_loop_residual.c): the held-out residuals of the current
 * feature space and of the candidate autoencoder's into r->residual_current and
 * r->residual_candidate; and whether they tie (do not tell the spaces apart). */
int dfq_loop_compare_residuals(const dfq_loop *loop, const dfq_net *candidate, dfq_loop_report *r);
int dfq_loop_residuals_tie(const dfq_loop_report *r);

#endif
