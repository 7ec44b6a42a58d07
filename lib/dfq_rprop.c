/* dfq_rprop.c: the four published RProp variants (see dfq_rprop.h) as branchless loops.
 *
 * Notation of the papers, per weight: g_t = dE/dw at w_t, g_{t-1} the stored gradient,
 * D the step size, dw_{t-1} the previous weight step, E_t the full-batch error at w_t.
 *
 * Every variant first adapts the step size from the sign of g_{t-1} * g_t:
 *     > 0: D = min(D * eta_plus, delta_max)
 *     < 0: D = max(D * eta_minus, delta_min)
 *     = 0: D unchanged
 * then, with sign(0) = 0:
 *   Rprop+  (Riedmiller & Braun 1993)
 *     < 0: dw_t = -dw_{t-1} (backtrack), stored g := 0;  else dw_t = -sign(g_t) D, stored g := g_t
 *   Rprop-  (Igel & Huesken 2000)
 *     always: dw_t = -sign(g_t) D, stored g := g_t
 *   iRprop+ (Igel & Huesken 2000)
 *     < 0: dw_t = -dw_{t-1} if E_t > E_{t-1} else 0, stored g := 0;  else as Rprop+
 *   iRprop- (Igel & Huesken 2000)
 *     < 0: stored g := 0 and dw_t = 0 (no move);  else dw_t = -sign(g_t) D, stored g := g_t
 * and w_{t+1} = w_t + dw_t. In the sign-change cases of the "+" variants the papers leave
 * dw_t open; we store the change actually made, which only matters for reading the state:
 * the stored gradient is 0 then, so the next update of that weight never backtracks.
 *
 * The sign of g_{t-1} * g_t is taken as sign(g_{t-1}) * sign(g_t), so tiny gradients whose
 * float product would underflow to 0 (or huge ones that would overflow) still count by
 * their signs. The selects below are written as ternaries on values, not branches, so
 * GCC -O3 turns every loop into SIMD compares and blends.
 */
/* IEEE exception flags are never read here, so GCC may evaluate both sides of the selects;
 * without this its if-conversion refuses to speculate float operations and the loops stay
 * scalar. The results are unchanged: no operation is reordered or contracted. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-trapping-math")
#endif

#include "dfq_rprop.h"

#include <math.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

void dfq_rprop_config_default(dfq_rprop_config *cfg)
{
    if (!cfg)
        return;
    cfg->variant = DFQ_IRPROP_MINUS;
    cfg->eta_plus = 1.2f;
    cfg->eta_minus = 0.5f;
    cfg->delta0 = 0.1f;
    cfg->delta_min = 1e-6f;
    cfg->delta_max = 50.0f;
}

void dfq_rprop_config_bound(dfq_rprop_config *cfg, float delta_max)
{
    cfg->delta_max = delta_max;
    if (cfg->delta0 > delta_max)
        cfg->delta0 = delta_max;
}

int dfq_rprop_config_check(const dfq_rprop_config *cfg)
{
    if (!cfg)
        return DFQ_ERR_INVALID;
    switch (cfg->variant) {
    case DFQ_RPROP_PLUS:
    case DFQ_RPROP_MINUS:
    case DFQ_IRPROP_PLUS:
    case DFQ_IRPROP_MINUS:
        break;
    default:
        return DFQ_ERR_INVALID;
    }
    /* Written so that NaN fails every test. */
    if (!(cfg->eta_plus > 1.0f) || !isfinite(cfg->eta_plus))
        return DFQ_ERR_INVALID;
    if (!(cfg->eta_minus > 0.0f && cfg->eta_minus < 1.0f))
        return DFQ_ERR_INVALID;
    if (!(cfg->delta_min > 0.0f) || !isfinite(cfg->delta_max))
        return DFQ_ERR_INVALID;
    if (!(cfg->delta_min <= cfg->delta0 && cfg->delta0 <= cfg->delta_max))
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

static void state_clear(dfq_rprop_state *st)
{
    st->n = 0;
    st->delta = st->prev_grad = st->prev_step = NULL;
    st->prev_error = HUGE_VAL;
    st->steps = 0;
}

int dfq_rprop_state_init(dfq_rprop_state *st, size_t n, const dfq_rprop_config *cfg)
{
    if (!st)
        return DFQ_ERR_INVALID;
    state_clear(st);
    int rc = dfq_rprop_config_check(cfg);
    if (rc < 0)
        return rc;
    float *delta = dfq_calloc(n, sizeof *delta);
    float *prev_grad = dfq_calloc(n, sizeof *prev_grad);
    float *prev_step = dfq_calloc(n, sizeof *prev_step);
    if (!delta || !prev_grad || !prev_step) {
        dfq_free(delta);
        dfq_free(prev_grad);
        dfq_free(prev_step);
        return DFQ_ERR_NOMEM;
    }
    st->n = n;
    st->delta = delta;
    st->prev_grad = prev_grad;
    st->prev_step = prev_step;
    return dfq_rprop_state_reset(st, cfg);
}

int dfq_rprop_state_reset(dfq_rprop_state *st, const dfq_rprop_config *cfg)
{
    if (!st || dfq_rprop_config_check(cfg) < 0)
        return DFQ_ERR_INVALID;
    if (st->n > 0 && (!st->delta || !st->prev_grad || !st->prev_step))
        return DFQ_ERR_INVALID;
    for (size_t i = 0; i < st->n; i++) {
        st->delta[i] = cfg->delta0;
        st->prev_grad[i] = 0.0f;
        st->prev_step[i] = 0.0f;
    }
    st->prev_error = HUGE_VAL;
    st->steps = 0;
    return DFQ_OK;
}

void dfq_rprop_state_free(dfq_rprop_state *st)
{
    if (!st)
        return;
    dfq_free(st->delta);
    dfq_free(st->prev_grad);
    dfq_free(st->prev_step);
    state_clear(st);
}

/* sign(x) in {-1, 0, +1} as a float; 0 for +-0 and NaN. */
static inline float sign_of(float x)
{
    return (float)(x > 0.0f) - (float)(x < 0.0f);
}

/* The step size after the adaptation, given s = sign(g_{t-1}) * sign(g_t). */
static inline float adapt(float d, float s, float eta_plus, float eta_minus, float dmin,
                          float dmax)
{
    float up = d * eta_plus;
    float down = d * eta_minus;
    up = up < dmax ? up : dmax;
    down = down > dmin ? down : dmin;
    d = s > 0.0f ? up : d;
    return s < 0.0f ? down : d;
}

/* The four kernels. Shapes: w, grad, delta, prev_grad, prev_step are float[n]; each
 * loop touches only the indices [begin, end). The arrays must not overlap. */

static void rprop_plus(size_t begin, size_t end, float *restrict w, const float *restrict grad,
                       float *restrict delta, float *restrict prev_grad,
                       float *restrict prev_step, float ep, float em, float dmin, float dmax)
{
    for (size_t i = begin; i < end; i++) {
        float g = grad[i];
        float sg = sign_of(g);
        float s = sg * sign_of(prev_grad[i]);
        float d = adapt(delta[i], s, ep, em, dmin, dmax);
        float back = -prev_step[i];
        float step = s < 0.0f ? back : -sg * d;
        w[i] += step;
        delta[i] = d;
        prev_step[i] = step;
        prev_grad[i] = s < 0.0f ? 0.0f : g;
    }
}

static void rprop_minus(size_t begin, size_t end, float *restrict w, const float *restrict grad,
                        float *restrict delta, float *restrict prev_grad,
                        float *restrict prev_step, float ep, float em, float dmin, float dmax)
{
    for (size_t i = begin; i < end; i++) {
        float g = grad[i];
        float sg = sign_of(g);
        float s = sg * sign_of(prev_grad[i]);
        float d = adapt(delta[i], s, ep, em, dmin, dmax);
        float step = -sg * d;
        w[i] += step;
        delta[i] = d;
        prev_step[i] = step;
        prev_grad[i] = g;
    }
}

/* revert = 1 if E_t > E_{t-1}, else 0: the same for every weight of one update. */
static void irprop_plus(size_t begin, size_t end, float *restrict w, const float *restrict grad,
                        float *restrict delta, float *restrict prev_grad,
                        float *restrict prev_step, float ep, float em, float dmin, float dmax,
                        float revert)
{
    for (size_t i = begin; i < end; i++) {
        float g = grad[i];
        float sg = sign_of(g);
        float s = sg * sign_of(prev_grad[i]);
        float d = adapt(delta[i], s, ep, em, dmin, dmax);
        float back = -revert * prev_step[i];
        float step = s < 0.0f ? back : -sg * d;
        w[i] += step;
        delta[i] = d;
        prev_step[i] = step;
        prev_grad[i] = s < 0.0f ? 0.0f : g;
    }
}

static void irprop_minus(size_t begin, size_t end, float *restrict w,
                         const float *restrict grad, float *restrict delta,
                         float *restrict prev_grad, float *restrict prev_step, float ep,
                         float em, float dmin, float dmax)
{
    for (size_t i = begin; i < end; i++) {
        float g = grad[i];
        float sg = sign_of(g);
        float s = sg * sign_of(prev_grad[i]);
        float d = adapt(delta[i], s, ep, em, dmin, dmax);
        float step = s < 0.0f ? 0.0f : -sg * d;
        w[i] += step;
        delta[i] = d;
        prev_step[i] = step;
        prev_grad[i] = s < 0.0f ? 0.0f : g;
    }
}

int dfq_rprop_update_range(const dfq_rprop_config *cfg, dfq_rprop_state *st, float *w,
                           const float *grad, double error, size_t begin, size_t end)
{
    if (!st || !w || !grad || begin > end || end > st->n || dfq_rprop_config_check(cfg) < 0)
        return DFQ_ERR_INVALID;
    if (begin == end)
        return DFQ_OK;
    if (!st->delta || !st->prev_grad || !st->prev_step)
        return DFQ_ERR_INVALID;
    const float ep = cfg->eta_plus, em = cfg->eta_minus;
    const float dmin = cfg->delta_min, dmax = cfg->delta_max;
    switch (cfg->variant) {
    case DFQ_RPROP_PLUS:
        rprop_plus(begin, end, w, grad, st->delta, st->prev_grad, st->prev_step, ep, em, dmin,
                   dmax);
        break;
    case DFQ_RPROP_MINUS:
        rprop_minus(begin, end, w, grad, st->delta, st->prev_grad, st->prev_step, ep, em, dmin,
                    dmax);
        break;
    case DFQ_IRPROP_PLUS:
        irprop_plus(begin, end, w, grad, st->delta, st->prev_grad, st->prev_step, ep, em, dmin,
                    dmax, error > st->prev_error ? 1.0f : 0.0f);
        break;
    case DFQ_IRPROP_MINUS:
        irprop_minus(begin, end, w, grad, st->delta, st->prev_grad, st->prev_step, ep, em,
                     dmin, dmax);
        break;
    }
    return DFQ_OK;
}

void dfq_rprop_finish(dfq_rprop_state *st, double error)
{
    if (!st)
        return;
    st->prev_error = error;
    st->steps++;
}

int dfq_rprop_update(const dfq_rprop_config *cfg, dfq_rprop_state *st, float *w,
                     const float *grad, double error)
{
    if (!st)
        return DFQ_ERR_INVALID;
    int rc = dfq_rprop_update_range(cfg, st, w, grad, error, 0, st->n);
    if (rc < 0)
        return rc;
    dfq_rprop_finish(st, error);
    return DFQ_OK;
}
