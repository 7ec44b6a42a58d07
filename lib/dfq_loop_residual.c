/* dfq_loop_residual.c: the measure of DFQ_LOOP_ACCEPT_RESIDUAL (dfq_loop.h): FQI on part of
 * the stored transitions in a feature space, its Bellman residual on the others. */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_loop_internal.h"
#include "dfq_rng.h"

/* 1 if the held-out residuals do not tell the feature spaces apart: either is NaN, or they
 * are equal to 1e-6 of the larger (before the data reach the goal every Q-function is the
 * constant -1 / (1 - gamma), whatever the space, and both residuals are 0). */
int dfq_loop_residuals_tie(const dfq_loop_report *r)
{
    double a = r->residual_current, b = r->residual_candidate;
    if (isnan(a) || isnan(b))
        return 1;
    double scale = fabs(a) > fabs(b) ? fabs(a) : fabs(b);
    return fabs(a - b) <= 1e-6 * scale + 1e-12;
}

/* The held-out transitions of DFQ_LOOP_ACCEPT_RESIDUAL: mask[t] = 1 for a fraction holdout,
 * drawn from the seed and the generation. [n_trans], NULL when out of memory. */
static uint8_t *holdout_mask(const dfq_loop *loop)
{
    uint8_t *mask = dfq_alloc(loop->n_trans ? loop->n_trans : 1);
    dfq_rng base, rng;
    dfq_rng_seed(&base, loop->cfg.seed);
    rng = dfq_rng_split(&base, 0x686f6c64u + (uint64_t)loop->generation); /* "hold" */
    for (size_t t = 0; mask && t < loop->n_trans; t++)
        mask[t] = dfq_rng_uniform(&rng) < loop->cfg.holdout;
    return mask;
}

/* The mean squared Bellman residual of q on the transitions of set; *held gets how many were
 * measured (those whose action q is informed about). NaN when none. */
static double bellman_residual(const dfq_approx *q, const dfq_fqi_transitions *set, double gamma,
                               size_t *held)
{
    double sum = 0.0, qv[DFQ_APPROX_MAX_ACTIONS];
    uint8_t informed[DFQ_APPROX_MAX_ACTIONS];
    size_t n = 0, d = set->dim;
    for (size_t t = 0; t < set->count; t++) {
        dfq_approx_eval(q, set->z + t * d, qv, informed);
        if (!informed[set->action[t]])
            continue;
        double target = set->reward[t], next = 0.0;
        if (!(set->flags[t] & DFQ_FQI_TERMINAL) && dfq_fqi_greedy(q, set->z_next + t * d, &next) >= 0)
            target += gamma * next;
        double e = qv[set->action[t]] - target;
        sum += e * e;
        n++;
    }
    *held = n;
    return n ? sum / (double)n : NAN;
}

int dfq_loop_heldout_residual(const dfq_loop *loop, const float *codes, double *residual, size_t *held)
{
    if (!loop || !codes || !residual)
        return DFQ_ERR_INVALID;
    *residual = NAN;
    size_t measured = 0;
    uint8_t *mask = holdout_mask(loop);
    dfq_fqi_transitions *fit = NULL, *test = NULL;
    dfq_approx *q = NULL;
    int rc = mask ? DFQ_OK : DFQ_ERR_NOMEM;
    if (!rc)
        rc = dfq_loop_build_subset(loop, codes, mask, 0, &fit);
    if (!rc)
        rc = dfq_loop_build_subset(loop, codes, mask, 1, &test);
    if (!rc && fit->count > 0 && test->count > 0) {
        rc = dfq_loop_create_approximator(loop, codes, NULL, &q);
        if (!rc) {
            rc = dfq_fqi_solve(q, fit, &loop->cfg.fqi, NULL);
            if (rc == DFQ_ERR_NOT_CONVERGED)
                rc = DFQ_OK; /* the last iterate, as step E uses it */
        }
        if (!rc)
            *residual = bellman_residual(q, test, loop->cfg.fqi.gamma, &measured);
    }
    if (held)
        *held = measured;
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(fit);
    dfq_fqi_transitions_destroy(test);
    dfq_free(mask);
    return rc;
}

/* DFQ_LOOP_ACCEPT_RESIDUAL: the held-out residuals of the current feature space and of the
 * candidate autoencoder's (every observation encoded by it) into r. */
int dfq_loop_compare_residuals(const dfq_loop *loop, const dfq_net *candidate, dfq_loop_report *r)
{
    dfq_net *encoder = NULL;
    dfq_encoder *fast = NULL;
    float *codes = dfq_alloc((loop->n_obs ? loop->n_obs : 1) * loop->code_dim * sizeof *codes);
    size_t done;
    int rc = codes ? dfq_autoencoder_encoder(&encoder, candidate) : DFQ_ERR_NOMEM;
    if (!rc)
        rc = dfq_encoder_create(&fast, encoder, 1);
    if (!rc)
        rc = dfq_loop_encode_observations(loop, fast, 0, codes, &done);
    if (!rc)
        rc = dfq_loop_heldout_residual(loop, loop->codes, &r->residual_current, NULL);
    if (!rc)
        rc = dfq_loop_heldout_residual(loop, codes, &r->residual_candidate, NULL);
    dfq_encoder_destroy(fast);
    dfq_net_destroy(encoder);
    dfq_free(codes);
    return rc;
}
