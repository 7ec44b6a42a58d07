/* dfq_fqi.c: feature-space transition sets, Fitted Q-Iteration compiled into sparse rows,
 * Q-value transfer, greedy and epsilon-greedy policies, value maps (see dfq_fqi.h).
 *
 * The compiled form of a transition set against an averager with parameters theta:
 *   for every hit parameter h (transitions t with group[t] = h, n_h of them)
 *       theta'[h] = rbar[h] + gamma * sum_j coef[h, j] * V[j],
 *       rbar[h] = mean of r_t,  coef[h, j] = (number of non-terminal t with successor j) / n_h
 *   for every distinct successor j
 *       V[j] = max over informed a' of sum_k w[j, a', k] * theta[idx[j, a', k]]
 * which is exactly "mean over the group of r_t + gamma max_a' Q(z'_t, a')": the DP step and
 * the fit of one FQI iteration, with the sum over transitions merged by successor. The
 * iterations run on the hit parameters packed into one dense array, plus one slot that
 * stays 0 for the unhit parameters weights may point at under DFQ_UNHIT_ZERO (under
 * DFQ_UNHIT_NEAREST they point at hit parameters only), which keeps a sparse 500 x 500 grid's
 * working set in cache; the result is scattered back into the approximator at the end.
 */
#include "dfq_fqi.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

#define NONE UINT32_MAX

/* ---------------------------------------------------------------------------------------
 * Transition sets
 */

/* Grows the set's five arrays to hold at least `cap` transitions (dfq_grow_arrays): exactly
 * `cap` from an empty set, by doubling later. */
static int set_reserve(dfq_fqi_transitions *s, size_t cap)
{
    const dfq_grow_array arrays[] = {
        {(void **)&s->z, s->dim * sizeof *s->z},
        {(void **)&s->z_next, s->dim * sizeof *s->z_next},
        {(void **)&s->action, sizeof *s->action},
        {(void **)&s->reward, sizeof *s->reward},
        {(void **)&s->flags, sizeof *s->flags},
    };
    return dfq_grow_arrays(arrays, 5, &s->capacity, cap, cap);
}

int dfq_fqi_transitions_create(dfq_fqi_transitions **out, size_t dim, size_t capacity)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (dim == 0)
        dim = DFQ_FQI_DEFAULT_DIM;
    if (dim > DFQ_APPROX_MAX_DIM)
        return DFQ_ERR_INVALID;
    dfq_fqi_transitions *s = dfq_calloc(1, sizeof *s);
    if (!s)
        return DFQ_ERR_NOMEM;
    s->dim = dim;
    int rc = set_reserve(s, capacity > 0 ? capacity : 16);
    if (rc < 0) {
        dfq_free(s);
        return rc;
    }
    *out = s;
    return DFQ_OK;
}

void dfq_fqi_transitions_destroy(dfq_fqi_transitions *set)
{
    if (!set)
        return;
    dfq_free(set->z);
    dfq_free(set->z_next);
    dfq_free(set->action);
    dfq_free(set->reward);
    dfq_free(set->flags);
    dfq_free(set);
}

int dfq_fqi_transitions_add(dfq_fqi_transitions *set, const float *z, int action, double reward,
                            const float *z_next, unsigned flags)
{
    if (!set || !z || !z_next || action < 0 || action >= DFQ_APPROX_MAX_ACTIONS ||
        !isfinite(reward) || (flags & ~(DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT)))
        return DFQ_ERR_INVALID;
    for (size_t i = 0; i < set->dim; i++)
        if (!isfinite(z[i]) || !isfinite(z_next[i]))
            return DFQ_ERR_INVALID;
    int rc = set_reserve(set, set->count + 1);
    if (rc < 0)
        return rc;
    size_t t = set->count;
    memcpy(set->z + t * set->dim, z, set->dim * sizeof *z);
    memcpy(set->z_next + t * set->dim, z_next, set->dim * sizeof *z_next);
    set->action[t] = (uint8_t)action;
    set->reward[t] = reward;
    set->flags[t] = (uint8_t)flags;
    set->count++;
    return DFQ_OK;
}

void dfq_fqi_transitions_clear(dfq_fqi_transitions *set)
{
    if (set)
        set->count = 0;
}

int dfq_fqi_transitions_bounds(const dfq_fqi_transitions *set, float *lo, float *hi)
{
    if (!set || !lo || !hi)
        return DFQ_ERR_INVALID;
    if (set->count == 0)
        return DFQ_ERR_EMPTY;
    const size_t d = set->dim;
    for (size_t i = 0; i < d; i++) {
        float mn = set->z[i], mx = set->z[i];
        for (size_t t = 0; t < set->count; t++) {
            float a = set->z[t * d + i], b = set->z_next[t * d + i];
            mn = a < mn ? a : mn;
            mn = b < mn ? b : mn;
            mx = a > mx ? a : mx;
            mx = b > mx ? b : mx;
        }
        if (!(mn < mx)) {
            mn -= 0.5f;
            mx += 0.5f;
        }
        lo[i] = mn;
        hi[i] = mx;
    }
    return DFQ_OK;
}

/* ---------------------------------------------------------------------------------------
 * Compiled FQI
 */

void dfq_fqi_config_default(dfq_fqi_config *cfg)
{
    cfg->gamma = DFQ_FQI_DEFAULT_GAMMA;
    cfg->tolerance = DFQ_FQI_DEFAULT_TOLERANCE;
    cfg->max_iterations = DFQ_FQI_DEFAULT_MAX_ITERATIONS;
}

struct dfq_fqi {
    dfq_approx *q;
    size_t n, actions;
    uint32_t *group; /* n: parameter of each transition */
    size_t nhit;
    uint32_t *hit;      /* nhit: hit parameters, ascending */
    double *rbar;       /* nhit */
    size_t *row;        /* nhit + 1 */
    uint32_t *row_succ; /* nnz */
    double *row_coef;   /* nnz */
    size_t nsucc;
    size_t *succ_row;  /* nsucc * actions + 1 */
    uint32_t *succ_idx; /* succ_row[nsucc * actions] */
    double *succ_w;
    double *v;       /* nsucc */
    double *theta_c; /* nhit + 1: the hit parameters, packed (succ_idx indexes this), then 0 */
    double *next;    /* nhit */
    dfq_fqi_stats info;
};

void dfq_fqi_destroy(dfq_fqi *f)
{
    if (!f)
        return;
    dfq_free(f->group);
    dfq_free(f->hit);
    dfq_free(f->rbar);
    dfq_free(f->row);
    dfq_free(f->row_succ);
    dfq_free(f->row_coef);
    dfq_free(f->succ_row);
    dfq_free(f->succ_idx);
    dfq_free(f->succ_w);
    dfq_free(f->v);
    dfq_free(f->theta_c);
    dfq_free(f->next);
    dfq_free(f);
}

/* Distinct successors: succ_of[n] (NONE for terminal transitions) and rep[nsucc], the first
 * transition of each. key_map: regions scratch (grids) or NULL (kernel: every non-terminal
 * transition is its own successor). */
static size_t find_successors(const dfq_approx *q, const dfq_fqi_transitions *set,
                              uint32_t *key_map, uint32_t *succ_of, uint32_t *rep)
{
    size_t nsucc = 0;
    const size_t d = set->dim;
    for (size_t t = 0; t < set->count; t++) {
        if (set->flags[t] & DFQ_FQI_TERMINAL) {
            succ_of[t] = NONE;
            continue;
        }
        int64_t key = key_map ? dfq_approx_region(q, set->z_next + t * d) : -1;
        if (key >= 0 && key_map[key] != NONE) {
            succ_of[t] = key_map[key];
            continue;
        }
        if (key >= 0)
            key_map[key] = (uint32_t)nsucc;
        rep[nsucc] = (uint32_t)t;
        succ_of[t] = (uint32_t)nsucc++;
    }
    return nsucc;
}

static int compile(dfq_fqi *f, const dfq_fqi_transitions *set)
{
    dfq_approx *q = f->q;
    const size_t n = set->count, A = f->actions, P = dfq_approx_params(q), d = set->dim;
    const size_t maxw = dfq_approx_max_weights(q);
    int keyed = dfq_approx_get_kind(q) != DFQ_APPROX_KERNEL;
    size_t R = dfq_approx_regions(q);
    int rc = DFQ_ERR_NOMEM;

    uint32_t *hitpos = dfq_alloc(P * sizeof *hitpos);
    uint32_t *succ_of = dfq_alloc(n * sizeof *succ_of);
    uint32_t *rep = dfq_alloc(n * sizeof *rep);
    uint32_t *key_map = keyed ? dfq_alloc(R * sizeof *key_map) : NULL;
    size_t *order_start = NULL;
    uint32_t *order = dfq_alloc(n * sizeof *order);
    uint32_t *marker = NULL;
    if (!hitpos || !succ_of || !rep || (keyed && !key_map) || !order)
        goto out;

    /* Hit parameters, ascending. */
    const uint32_t *hits = dfq_approx_hits(q);
    f->nhit = 0;
    for (size_t p = 0; p < P; p++)
        f->nhit += hits[p] > 0;
    f->hit = dfq_alloc(f->nhit * sizeof *f->hit);
    f->rbar = dfq_alloc(f->nhit * sizeof *f->rbar);
    f->next = dfq_alloc(f->nhit * sizeof *f->next);
    f->theta_c = dfq_alloc((f->nhit + 1) * sizeof *f->theta_c); /* + the constant-0 slot */
    f->row = dfq_alloc((f->nhit + 1) * sizeof *f->row);
    order_start = dfq_calloc(f->nhit + 1, sizeof *order_start);
    if (!f->hit || !f->rbar || !f->next || !f->theta_c || !f->row || !order_start)
        goto out;
    for (size_t p = 0, h = 0; p < P; p++) {
        hitpos[p] = NONE;
        if (hits[p]) {
            f->hit[h] = (uint32_t)p;
            hitpos[p] = (uint32_t)h++;
        }
    }

    /* Distinct successors and their weight rows. */
    for (size_t r = 0; keyed && r < R; r++)
        key_map[r] = NONE;
    f->nsucc = find_successors(q, set, key_map, succ_of, rep);
    f->succ_row = dfq_alloc((f->nsucc * A + 1) * sizeof *f->succ_row);
    f->succ_idx = dfq_alloc(f->nsucc * A * maxw * sizeof *f->succ_idx);
    f->succ_w = dfq_alloc(f->nsucc * A * maxw * sizeof *f->succ_w);
    f->v = dfq_alloc(f->nsucc * sizeof *f->v);
    marker = dfq_alloc(f->nsucc * sizeof *marker);
    if (!f->succ_row || !f->succ_idx || !f->succ_w || !f->v || !marker)
        goto out;
    size_t nw = 0;
    for (size_t j = 0; j < f->nsucc; j++) {
        const float *zn = set->z_next + (size_t)rep[j] * d;
        for (size_t a = 0; a < A; a++) {
            f->succ_row[j * A + a] = nw;
            int m = dfq_approx_weights(q, zn, a, f->succ_idx + nw, f->succ_w + nw);
            if (m < 0) {
                rc = m;
                goto out;
            }
            for (int k = 0; k < m; k++) { /* parameter -> packed position; an unhit one
                                             (DFQ_UNHIT_ZERO) -> the slot nhit, always 0 */
                uint32_t p = f->succ_idx[nw + (size_t)k];
                f->succ_idx[nw + (size_t)k] = hitpos[p] != NONE ? hitpos[p] : (uint32_t)f->nhit;
            }
            nw += (size_t)m;
        }
        marker[j] = NONE;
    }
    f->succ_row[f->nsucc * A] = nw;

    /* Transitions grouped by hit parameter (counting sort), then the merged rows. */
    for (size_t t = 0; t < n; t++)
        order_start[hitpos[f->group[t]] + 1]++;
    for (size_t h = 0; h < f->nhit; h++)
        order_start[h + 1] += order_start[h];
    for (size_t t = 0; t < n; t++) /* order_start[h] is the fill cursor of group h */
        order[order_start[hitpos[f->group[t]]]++] = (uint32_t)t;
    /* The cursors now hold the group ends; shift them back to starts. */
    for (size_t h = f->nhit; h > 0; h--)
        order_start[h] = order_start[h - 1];
    order_start[0] = 0;

    size_t nnz_bound = 0;
    for (size_t t = 0; t < n; t++)
        nnz_bound += succ_of[t] != NONE;
    f->row_succ = dfq_alloc(nnz_bound * sizeof *f->row_succ);
    f->row_coef = dfq_alloc(nnz_bound * sizeof *f->row_coef);
    if (!f->row_succ || !f->row_coef)
        goto out;
    size_t nnz = 0;
    for (size_t h = 0; h < f->nhit; h++) {
        size_t begin = nnz, count = order_start[h + 1] - order_start[h];
        double rsum = 0.0;
        f->row[h] = begin;
        for (size_t k = order_start[h]; k < order_start[h + 1]; k++) {
            size_t t = order[k];
            rsum += set->reward[t];
            uint32_t j = succ_of[t];
            if (j == NONE)
                continue;
            if (marker[j] == NONE || marker[j] < begin) {
                marker[j] = (uint32_t)nnz;
                f->row_succ[nnz] = j;
                f->row_coef[nnz++] = 1.0;
            } else {
                f->row_coef[marker[j]] += 1.0;
            }
        }
        for (size_t k = begin; k < nnz; k++)
            f->row_coef[k] /= (double)count;
        f->rbar[h] = rsum / (double)count;
    }
    f->row[f->nhit] = nnz;

    f->info.transitions = n;
    f->info.non_terminal = nnz_bound;
    f->info.params_hit = f->nhit;
    f->info.successors = f->nsucc;
    f->info.nonzeros = nnz;
    rc = DFQ_OK;
out:
    dfq_free(hitpos);
    dfq_free(succ_of);
    dfq_free(rep);
    dfq_free(key_map);
    dfq_free(order_start);
    dfq_free(order);
    dfq_free(marker);
    return rc;
}

int dfq_fqi_create(dfq_fqi **out, dfq_approx *q, const dfq_fqi_transitions *set)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!q || !set)
        return DFQ_ERR_INVALID;
    if (set->count == 0)
        return DFQ_ERR_EMPTY;
    if (set->dim != dfq_approx_dim(q))
        return DFQ_ERR_SIZE;
    if (set->count > UINT32_MAX - 1)
        return DFQ_ERR_INVALID;
    for (size_t t = 0; t < set->count; t++)
        if (set->action[t] >= dfq_approx_actions(q))
            return DFQ_ERR_INVALID;
    dfq_fqi *f = dfq_calloc(1, sizeof *f);
    if (!f)
        return DFQ_ERR_NOMEM;
    f->q = q;
    f->n = set->count;
    f->actions = dfq_approx_actions(q);
    f->group = dfq_alloc(f->n * sizeof *f->group);
    if (!f->group) {
        dfq_fqi_destroy(f);
        return DFQ_ERR_NOMEM;
    }
    int rc = dfq_approx_bind(q, set->z, set->action, set->count, f->group);
    if (rc == DFQ_OK)
        rc = compile(f, set);
    if (rc < 0) {
        dfq_fqi_destroy(f);
        return rc;
    }
    dfq_approx_reset(q);
    *out = f;
    return DFQ_OK;
}

void dfq_fqi_reset(dfq_fqi *f)
{
    if (f)
        dfq_approx_reset(f->q);
}

static int check_gamma(double gamma)
{
    return isfinite(gamma) && gamma >= 0.0 && gamma <= 1.0;
}

/* max over informed actions of Q(z, .); 0 if none is informed. */
static double state_value(const dfq_approx *q, const float *z)
{
    double qv[DFQ_APPROX_MAX_ACTIONS];
    uint8_t inf[DFQ_APPROX_MAX_ACTIONS];
    dfq_approx_eval(q, z, qv, inf);
    double best = 0.0;
    int any = 0;
    for (size_t a = 0; a < dfq_approx_actions(q); a++) {
        if (inf[a] && (!any || qv[a] > best)) {
            best = qv[a];
            any = 1;
        }
    }
    return best;
}

int dfq_fqi_transfer(dfq_fqi *f, const dfq_approx *q_old, const dfq_fqi_transitions *old_set,
                     double gamma)
{
    if (!f || !q_old || !old_set || !check_gamma(gamma))
        return DFQ_ERR_INVALID;
    if (old_set->count != f->n || old_set->dim != dfq_approx_dim(q_old) ||
        dfq_approx_actions(q_old) != f->actions)
        return DFQ_ERR_SIZE;
    for (size_t t = 0; t < f->n; t++)
        if (dfq_approx_param_action(f->q, f->group[t]) != old_set->action[t])
            return DFQ_ERR_INVALID;
    double *targets = dfq_alloc(f->n * sizeof *targets);
    if (!targets)
        return DFQ_ERR_NOMEM;
    const size_t d = old_set->dim;
    for (size_t t = 0; t < f->n; t++) {
        double target = old_set->reward[t];
        if (!(old_set->flags[t] & DFQ_FQI_TERMINAL))
            target += gamma * state_value(q_old, old_set->z_next + t * d);
        targets[t] = target;
    }
    int rc = dfq_approx_fit(f->q, f->group, targets, f->n);
    dfq_free(targets);
    return rc;
}

/* One FQI step on the compiled rows; returns max |theta' - theta| over hit parameters.
 * f->theta_c: nhit packed hit parameters, read, then overwritten by the new values. */
static double fqi_step(dfq_fqi *f, double gamma)
{
    const size_t A = f->actions;
    const double *theta = f->theta_c;
    for (size_t j = 0; j < f->nsucc; j++) {
        double best = 0.0;
        int any = 0;
        for (size_t a = 0; a < A; a++) {
            size_t b = f->succ_row[j * A + a], e = f->succ_row[j * A + a + 1];
            if (b == e)
                continue;
            double s = 0.0;
            for (size_t k = b; k < e; k++)
                s += f->succ_w[k] * theta[f->succ_idx[k]];
            if (!any || s > best) {
                best = s;
                any = 1;
            }
        }
        f->v[j] = best;
    }
    double residual = 0.0;
    for (size_t h = 0; h < f->nhit; h++) {
        double s = 0.0;
        for (size_t k = f->row[h]; k < f->row[h + 1]; k++)
            s += f->row_coef[k] * f->v[f->row_succ[k]];
        double nv = f->rbar[h] + gamma * s;
        double diff = fabs(nv - theta[h]);
        if (!(diff <= residual)) /* also catches NaN */
            residual = diff;
        f->next[h] = nv;
    }
    memcpy(f->theta_c, f->next, f->nhit * sizeof *f->next);
    return residual;
}

int dfq_fqi_iterate(dfq_fqi *f, const dfq_fqi_config *cfg, dfq_fqi_stats *stats)
{
    if (!f || !cfg || !check_gamma(cfg->gamma) || !isfinite(cfg->tolerance) ||
        cfg->tolerance < 0.0 || cfg->max_iterations < 1)
        return DFQ_ERR_INVALID;
    double *theta = dfq_approx_theta_mut(f->q);
    for (size_t h = 0; h < f->nhit; h++)
        f->theta_c[h] = theta[f->hit[h]];
    f->theta_c[f->nhit] = 0.0; /* what unhit parameters hold under DFQ_UNHIT_ZERO */
    double residual = INFINITY;
    size_t it = 0;
    int converged = 0;
    while (it < cfg->max_iterations) {
        residual = fqi_step(f, cfg->gamma);
        it++;
        if (residual <= cfg->tolerance) {
            converged = 1;
            break;
        }
    }
    for (size_t h = 0; h < f->nhit; h++)
        theta[f->hit[h]] = f->theta_c[h];
    dfq_approx_fill(f->q);
    f->info.iterations = it;
    f->info.converged = converged;
    f->info.residual = residual;
    if (stats)
        *stats = f->info;
    return converged ? DFQ_OK : DFQ_ERR_NOT_CONVERGED;
}

int dfq_fqi_solve(dfq_approx *q, const dfq_fqi_transitions *set, const dfq_fqi_config *cfg,
                  dfq_fqi_stats *stats)
{
    dfq_fqi_config def;
    if (!cfg) {
        dfq_fqi_config_default(&def);
        cfg = &def;
    }
    dfq_fqi *f = NULL;
    int rc = dfq_fqi_create(&f, q, set);
    if (rc < 0)
        return rc;
    rc = dfq_fqi_iterate(f, cfg, stats);
    dfq_fqi_destroy(f);
    return rc;
}

/* ---------------------------------------------------------------------------------------
 * Policies and value maps
 */

int dfq_fqi_greedy(const dfq_approx *q, const float *z, double *value)
{
    if (!q || !z)
        return DFQ_ERR_INVALID;
    double qv[DFQ_APPROX_MAX_ACTIONS];
    uint8_t inf[DFQ_APPROX_MAX_ACTIONS];
    dfq_approx_eval(q, z, qv, inf);
    int best = -1;
    for (size_t a = 0; a < dfq_approx_actions(q); a++)
        if (inf[a] && (best < 0 || qv[a] > qv[best]))
            best = (int)a;
    if (best < 0)
        return DFQ_ERR_EMPTY;
    if (value)
        *value = qv[best];
    return best;
}

int dfq_fqi_epsilon_greedy(const dfq_approx *q, const float *z, double epsilon, dfq_rng *rng)
{
    if (!q || !z || !rng || !(epsilon >= 0.0 && epsilon <= 1.0))
        return DFQ_ERR_INVALID;
    double u = dfq_rng_uniform(rng);
    int g = u < epsilon ? DFQ_ERR_EMPTY : dfq_fqi_greedy(q, z, NULL);
    if (g >= 0)
        return g;
    return (int)dfq_rng_below(rng, dfq_approx_actions(q));
}

int dfq_fqi_value_map(const dfq_approx *q, const float *lo, const float *hi, const size_t *n,
                      double *values, int *actions, size_t *support)
{
    if (!q || !lo || !hi || !n)
        return DFQ_ERR_INVALID;
    const size_t d = dfq_approx_dim(q);
    size_t total = 1;
    for (size_t i = 0; i < d; i++) {
        if (n[i] < 1 || !isfinite(lo[i]) || !isfinite(hi[i]) || !(lo[i] <= hi[i]) ||
            total > SIZE_MAX / n[i])
            return DFQ_ERR_INVALID;
        total *= n[i];
    }
    size_t k[DFQ_APPROX_MAX_DIM] = {0};
    float z[DFQ_APPROX_MAX_DIM];
    for (size_t p = 0; p < total; p++) {
        for (size_t i = 0; i < d; i++)
            z[i] = (float)((double)lo[i] +
                           ((double)k[i] + 0.5) * ((double)hi[i] - (double)lo[i]) / (double)n[i]);
        double v = 0.0;
        int a = dfq_fqi_greedy(q, z, &v);
        if (a < 0) {
            a = -1;
            v = 0.0;
        }
        if (values)
            values[p] = v;
        if (actions)
            actions[p] = a;
        if (support)
            support[p] = dfq_approx_support(q, z);
        for (size_t i = 0; i < d && ++k[i] == n[i]; i++)
            k[i] = 0;
    }
    return DFQ_OK;
}
