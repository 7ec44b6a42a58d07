/* dfq_rprop.h: the RProp learning rule (the paper's section III-B, its reference [16]) in
 * its four published variants, selectable per call:
 *
 *   DFQ_RPROP_PLUS    Rprop+  (Riedmiller & Braun 1993): after a sign change of the
 *                     gradient the previous weight step is reverted (weight-backtracking).
 *   DFQ_RPROP_MINUS   Rprop-  (Igel & Huesken 2000): no backtracking; after a sign change
 *                     the weight moves by the reduced step against the current gradient.
 *   DFQ_IRPROP_PLUS   iRprop+ (Igel & Huesken 2000): after a sign change the previous step
 *                     is reverted only if the error went up (E_t > E_{t-1}).
 *   DFQ_IRPROP_MINUS  iRprop- (Igel & Huesken 2000): after a sign change the weight does
 *                     not move in that step. (libfann's iRPROP- still moves it; we do not.)
 *
 * In every variant the step size of a weight grows to min(delta * eta_plus, delta_max) when
 * the gradient keeps its sign, shrinks to max(delta * eta_minus, delta_min) when it changes
 * sign, and stays when either gradient is zero; except in Rprop-, the stored gradient is
 * set to 0 after a sign change, so the next step neither grows nor shrinks.
 *
 * The update is a stateless function; the caller owns the state (one step size, previous
 * gradient and previous weight step per weight), so one state serves one weight vector.
 */
#ifndef DFQ_RPROP_H
#define DFQ_RPROP_H

#include <stddef.h>

typedef enum dfq_rprop_variant {
    DFQ_RPROP_PLUS,
    DFQ_RPROP_MINUS,
    DFQ_IRPROP_PLUS,
    DFQ_IRPROP_MINUS
} dfq_rprop_variant;

typedef struct dfq_rprop_config {
    dfq_rprop_variant variant;
    float eta_plus;  /* growth factor, > 1 (default 1.2) */
    float eta_minus; /* shrink factor, in (0, 1) (default 0.5) */
    float delta0;    /* initial step size, in [delta_min, delta_max] (default 0.1) */
    float delta_min; /* smallest step size, > 0 (default 1e-6) */
    float delta_max; /* largest step size, finite (default 50) */
} dfq_rprop_config;

/* Fills cfg with iRprop- and the defaults above. */
void dfq_rprop_config_default(dfq_rprop_config *cfg);
/* 0 if cfg is usable; DFQ_ERR_INVALID if cfg is NULL, the variant unknown, or a parameter
 * out of its range above (NaN and infinities included). */
int dfq_rprop_config_check(const dfq_rprop_config *cfg);
/* Bounds the steps: delta_max <- delta_max, and delta0 lowered to it if it was larger. */
void dfq_rprop_config_bound(dfq_rprop_config *cfg, float delta_max);

/* Per-weight state, arrays of n floats: delta (step sizes), prev_grad (the gradient of the
 * previous update, 0 after a sign change), prev_step (the weight change of the previous
 * update). prev_error is E_{t-1} (+infinity before the first update); steps counts updates. */
typedef struct dfq_rprop_state {
    size_t n;
    float *delta, *prev_grad, *prev_step;
    double prev_error;
    long steps;
} dfq_rprop_state;

/* Allocates the state of n weights (n may be 0) and resets it (dfq_rprop_state_reset).
 * Returns 0, DFQ_ERR_INVALID (NULL argument, invalid cfg) or DFQ_ERR_NOMEM; on failure
 * *st is left empty (all pointers NULL, n = 0) and nothing stays allocated. */
int dfq_rprop_state_init(dfq_rprop_state *st, size_t n, const dfq_rprop_config *cfg);
/* Back to the start of training without reallocating: every delta = cfg->delta0, prev_grad
 * and prev_step 0, prev_error +infinity, steps 0. Returns 0 or DFQ_ERR_INVALID. */
int dfq_rprop_state_reset(dfq_rprop_state *st, const dfq_rprop_config *cfg);
/* Frees the arrays and empties *st; st == NULL and an already empty state are allowed. */
void dfq_rprop_state_free(dfq_rprop_state *st);

/* One update of the n = st->n weights w[n] from grad[n] = dE/dw at w, where `error` is the
 * full-batch error E at w (read by iRprop+ only; pass anything for the other variants).
 * Equals dfq_rprop_update_range on [0, n) followed by dfq_rprop_finish(st, error).
 * Returns 0, or DFQ_ERR_INVALID (NULL argument, invalid cfg) with nothing changed. */
int dfq_rprop_update(const dfq_rprop_config *cfg, dfq_rprop_state *st, float *w,
                     const float *grad, double error);

/* The same update restricted to the weights [begin, end) of w[n] and grad[n] (full-length
 * arrays, not offset pointers), so threads can split one update into disjoint ranges; it
 * reads st->prev_error but changes no scalar field of st. After all ranges of one update
 * are done, call dfq_rprop_finish once. Returns 0, or DFQ_ERR_INVALID (NULL argument,
 * invalid cfg, begin > end or end > st->n) with nothing changed. */
int dfq_rprop_update_range(const dfq_rprop_config *cfg, dfq_rprop_state *st, float *w,
                           const float *grad, double error, size_t begin, size_t end);

/* Closes one update done by ranges: st->prev_error = error, st->steps++. */
void dfq_rprop_finish(dfq_rprop_state *st, double error);

#endif
