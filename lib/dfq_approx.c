/* dfq_approx.c: the averagers of dfq_approx.h: creation of the regular and irregular grids,
 * cloning, accessors, regions, the fill rule for unhit parameters, binding to a transition
 * set, fitting and evaluation. The kernel averager's own parts are in dfq_approx_kernel.c,
 * the byte format in dfq_approx_serial.c, the representation in dfq_approx_internal.h.
 */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx_internal.h"
#include "dfq_error.h"
#include "dfq_kmeans.h"

_Static_assert(DFQ_KMEANS_MAX_DIM == DFQ_APPROX_MAX_DIM, "k-means centres fit an irregular grid");

dfq_approx *dfq_approx_new(dfq_approx_kind kind, size_t dim, size_t actions)
{
    dfq_approx *q = dfq_calloc(1, sizeof *q);
    if (!q)
        return NULL;
    q->kind = kind;
    q->dim = dim;
    q->actions = actions;
    return q;
}

void dfq_approx_destroy(dfq_approx *q)
{
    if (!q)
        return;
    dfq_free(q->theta);
    dfq_free(q->hits);
    dfq_free(q->src);
    dfq_free(q->centres);
    dfq_free(q->support);
    dfq_free(q->support_action);
    dfq_free(q->bucket_start);
    dfq_free(q->bucket_items);
    dfq_kdtree_free(&q->tree);
    dfq_free(q);
}

int dfq_approx_check_dims(size_t dim, size_t actions)
{
    if (dim < 1 || dim > DFQ_APPROX_MAX_DIM || actions < 1 || actions > DFQ_APPROX_MAX_ACTIONS)
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

/* Allocates theta, hits (and src for grids) for q->params parameters, all zero; src all
 * DFQ_APPROX_NO_SRC (nothing informed yet). */
int dfq_approx_alloc_params(dfq_approx *q, int with_src)
{
    q->theta = dfq_calloc(q->params, sizeof *q->theta);
    q->hits = dfq_calloc(q->params, sizeof *q->hits);
    if (with_src)
        q->src = dfq_alloc(q->params * sizeof *q->src);
    if (!q->theta || !q->hits || (with_src && !q->src))
        return DFQ_ERR_NOMEM;
    for (size_t p = 0; with_src && p < q->params; p++)
        q->src[p] = DFQ_APPROX_NO_SRC;
    return DFQ_OK;
}

static int grid_setup(dfq_approx *q, const size_t *cells, const float *lo, const float *hi)
{
    size_t total = 1;
    for (size_t i = 0; i < q->dim; i++) {
        if (cells[i] < 1 || !isfinite(lo[i]) || !isfinite(hi[i]) || !(lo[i] < hi[i]))
            return DFQ_ERR_INVALID;
        if (total > UINT32_MAX / cells[i])
            return DFQ_ERR_INVALID;
        q->stride[i] = total;
        total *= cells[i];
        q->cells[i] = cells[i];
        q->lo[i] = lo[i];
        q->hi[i] = hi[i];
        q->scale[i] = (double)cells[i] / ((double)hi[i] - (double)lo[i]);
        if (!isfinite(q->scale[i]))
            return DFQ_ERR_INVALID;
    }
    if (total > UINT32_MAX / q->actions)
        return DFQ_ERR_INVALID;
    q->regions = total;
    q->params = total * q->actions;
    return DFQ_OK;
}

int dfq_approx_create_grid(dfq_approx **out, size_t dim, size_t actions, const size_t *cells,
                           const float *lo, const float *hi)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    int rc = dfq_approx_check_dims(dim, actions);
    if (rc < 0 || !cells || !lo || !hi)
        return DFQ_ERR_INVALID;
    dfq_approx *q = dfq_approx_new(DFQ_APPROX_GRID, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    rc = grid_setup(q, cells, lo, hi);
    if (rc == DFQ_OK)
        rc = dfq_approx_alloc_params(q, 1);
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    *out = q;
    return DFQ_OK;
}

int dfq_approx_create_irregular(dfq_approx **out, size_t dim, size_t actions, size_t k,
                                const float *centres)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (dfq_approx_check_dims(dim, actions) < 0 || !centres || k < 1 || k > UINT32_MAX / actions)
        return DFQ_ERR_INVALID;
    if (!dfq_kdtree_finite(centres, k * dim))
        return DFQ_ERR_INVALID;
    dfq_approx *q = dfq_approx_new(DFQ_APPROX_IRREGULAR, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    q->regions = k;
    q->params = k * actions;
    int rc = dfq_approx_alloc_params(q, 1);
    if (rc == DFQ_OK) {
        q->centres = dfq_alloc(k * dim * sizeof *q->centres);
        if (!q->centres)
            rc = DFQ_ERR_NOMEM;
        else
            memcpy(q->centres, centres, k * dim * sizeof *q->centres);
    }
    if (rc == DFQ_OK)
        rc = dfq_kdtree_reserve(&q->tree, k);
    if (rc == DFQ_OK)
        dfq_kdtree_build(&q->tree, q->centres, k, dim);
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    *out = q;
    return DFQ_OK;
}
static void *dup_block(const void *src, size_t bytes, int *failed)
{
    if (!src)
        return NULL;
    void *p = dfq_alloc(bytes);
    if (!p)
        *failed = 1;
    else if (bytes)
        memcpy(p, src, bytes);
    return p;
}

int dfq_approx_clone(dfq_approx **out, const dfq_approx *q)
{
    if (!out || !q)
        return DFQ_ERR_INVALID;
    *out = NULL;
    dfq_approx *c = dfq_alloc(sizeof *c);
    if (!c)
        return DFQ_ERR_NOMEM;
    *c = *q;
    int failed = 0;
    c->theta = dup_block(q->theta, q->params * sizeof *q->theta, &failed);
    c->hits = dup_block(q->hits, q->params * sizeof *q->hits, &failed);
    c->src = dup_block(q->src, q->params * sizeof *q->src, &failed);
    c->centres = dup_block(q->centres, q->regions * q->dim * sizeof *q->centres, &failed);
    c->support = dup_block(q->support, q->regions * q->dim * sizeof *q->support, &failed);
    c->support_action = dup_block(q->support_action, q->regions, &failed);
    c->bucket_start =
        dup_block(q->bucket_start, (q->actions * q->buckets + 1) * sizeof(size_t), &failed);
    c->bucket_items = dup_block(q->bucket_items, q->regions * sizeof(uint32_t), &failed);
    if (dfq_kdtree_clone(&c->tree, &q->tree) < 0)
        failed = 1;
    if (failed) {
        dfq_approx_destroy(c);
        return DFQ_ERR_NOMEM;
    }
    *out = c;
    return DFQ_OK;
}

/* ---------------------------------------------------------------------------------------
 * Structure accessors
 */

dfq_approx_kind dfq_approx_get_kind(const dfq_approx *q)
{
    return q->kind;
}
size_t dfq_approx_dim(const dfq_approx *q)
{
    return q->dim;
}
size_t dfq_approx_actions(const dfq_approx *q)
{
    return q->actions;
}
size_t dfq_approx_params(const dfq_approx *q)
{
    return q->params;
}
size_t dfq_approx_regions(const dfq_approx *q)
{
    return q->regions;
}
const float *dfq_approx_centres(const dfq_approx *q)
{
    return q->kind == DFQ_APPROX_IRREGULAR ? q->centres : NULL;
}
const double *dfq_approx_theta(const dfq_approx *q)
{
    return q->theta;
}
double *dfq_approx_theta_mut(dfq_approx *q)
{
    return q->theta;
}
const uint32_t *dfq_approx_hits(const dfq_approx *q)
{
    return q->hits;
}

size_t dfq_approx_param_action(const dfq_approx *q, size_t param)
{
    if (q->kind == DFQ_APPROX_KERNEL)
        return q->support_action[param];
    return param % q->actions;
}

int dfq_approx_action_informed(const dfq_approx *q, size_t action)
{
    return action < q->actions && q->informed[action];
}

/* ---------------------------------------------------------------------------------------
 * Regions
 */

/* z: dim. The regular-grid cell of z (clamped to the border cells; NaN goes to cell 0). */
static size_t grid_cell(const dfq_approx *q, const float *z)
{
    size_t cell = 0;
    for (size_t i = 0; i < q->dim; i++) {
        double v = ((double)z[i] - (double)q->lo[i]) * q->scale[i];
        size_t c;
        if (!(v >= 0.0))
            c = 0;
        else if (v >= (double)q->cells[i])
            c = q->cells[i] - 1;
        else {
            c = (size_t)v;
            if (c >= q->cells[i])
                c = q->cells[i] - 1;
        }
        cell += c * q->stride[i];
    }
    return cell;
}
int64_t dfq_approx_region(const dfq_approx *q, const float *z)
{
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        return (int64_t)grid_cell(q, z);
    case DFQ_APPROX_IRREGULAR:
        return (int64_t)dfq_kdtree_nearest(&q->tree, q->centres, q->dim, z);
    default:
        return -1;
    }
}

/* ---------------------------------------------------------------------------------------
 * The fill rule for unhit parameters
 */

/* Regular grid: src[params] from hits, by multi-source breadth-first search over
 * face-adjacent cells per action, ties to the lowest source cell. dist, queue: regions. */
static void grid_sources(const dfq_approx *q, const uint32_t *hits, const uint8_t *informed,
                         uint32_t *src, uint32_t *dist, uint32_t *queue)
{
    const size_t A = q->actions, C = q->regions;
    for (size_t a = 0; a < A; a++) {
        if (!informed[a]) {
            for (size_t c = 0; c < C; c++)
                src[c * A + a] = DFQ_APPROX_NO_SRC;
            continue;
        }
        size_t head = 0, tail = 0;
        for (size_t c = 0; c < C; c++) {
            if (hits[c * A + a]) {
                dist[c] = 0;
                src[c * A + a] = (uint32_t)(c * A + a);
                queue[tail++] = (uint32_t)c;
            } else {
                dist[c] = UINT32_MAX;
                src[c * A + a] = DFQ_APPROX_NO_SRC;
            }
        }
        while (head < tail) {
            size_t layer_end = tail;
            for (; head < layer_end; head++) {
                size_t u = queue[head];
                uint32_t su = src[u * A + a];
                for (size_t i = 0; i < q->dim; i++) {
                    size_t ci = (u / q->stride[i]) % q->cells[i];
                    for (int dir = -1; dir <= 1; dir += 2) {
                        if ((dir < 0 && ci == 0) || (dir > 0 && ci + 1 >= q->cells[i]))
                            continue;
                        size_t v = dir < 0 ? u - q->stride[i] : u + q->stride[i];
                        if (dist[v] == UINT32_MAX) {
                            dist[v] = dist[u] + 1;
                            src[v * A + a] = su;
                            queue[tail++] = (uint32_t)v;
                        } else if (dist[v] == dist[u] + 1 && su < src[v * A + a]) {
                            src[v * A + a] = su;
                        }
                    }
                }
            }
        }
    }
}

/* Irregular grid: src[params] from hits, nearest hit centre (Euclidean) per action, ties to
 * the lowest index. list: regions scratch. */
static void irregular_sources(const dfq_approx *q, const uint32_t *hits, const uint8_t *informed,
                              uint32_t *src, uint32_t *list)
{
    const size_t A = q->actions, K = q->regions, d = q->dim;
    for (size_t a = 0; a < A; a++) {
        size_t m = 0;
        for (size_t c = 0; c < K; c++)
            if (hits[c * A + a])
                list[m++] = (uint32_t)c;
        for (size_t c = 0; c < K; c++) {
            if (!informed[a]) {
                src[c * A + a] = DFQ_APPROX_NO_SRC;
            } else if (hits[c * A + a]) {
                src[c * A + a] = (uint32_t)(c * A + a);
            } else {
                size_t best = list[0];
                double bd = INFINITY;
                for (size_t j = 0; j < m; j++) {
                    const float *other = q->centres + (size_t)list[j] * d;
                    double dd = dfq_kdtree_dist2(q->centres + c * d, other, d);
                    if (dd < bd) {
                        bd = dd;
                        best = list[j];
                    }
                }
                src[c * A + a] = (uint32_t)(best * A + a);
            }
        }
    }
}

/* Recomputes informed[] and src[] of a grid from hits[]. */
int dfq_approx_refresh_cells(dfq_approx *q, const uint32_t *hits, uint8_t *informed,
                             uint32_t *src)
{
    const size_t A = q->actions;
    memset(informed, 0, DFQ_APPROX_MAX_ACTIONS);
    for (size_t p = 0; p < q->params; p++)
        if (hits[p])
            informed[p % A] = 1;
    uint32_t *scratch = dfq_alloc(2 * q->regions * sizeof *scratch);
    if (!scratch)
        return DFQ_ERR_NOMEM;
    if (q->kind == DFQ_APPROX_GRID)
        grid_sources(q, hits, informed, src, scratch, scratch + q->regions);
    else
        irregular_sources(q, hits, informed, src, scratch);
    dfq_free(scratch);
    if (q->unhit == DFQ_UNHIT_ZERO) /* an unhit parameter of an informed action is its own */
        for (size_t p = 0; p < q->params; p++)
            if (!hits[p] && src[p] != DFQ_APPROX_NO_SRC)
                src[p] = (uint32_t)p;
    return DFQ_OK;
}

void dfq_approx_fill(dfq_approx *q)
{
    if (q->kind == DFQ_APPROX_KERNEL)
        return; /* every parameter is a support point with its own target */
    for (size_t p = 0; p < q->params; p++) {
        if (q->hits[p])
            continue;
        uint32_t s = q->src[p];
        q->theta[p] = s == DFQ_APPROX_NO_SRC || s == p ? 0.0 : q->theta[s];
    }
}

int dfq_approx_set_unhit(dfq_approx *q, dfq_approx_unhit rule)
{
    if (!q || (rule != DFQ_UNHIT_NEAREST && rule != DFQ_UNHIT_ZERO))
        return DFQ_ERR_INVALID;
    if (q->kind == DFQ_APPROX_KERNEL || rule == q->unhit) {
        q->unhit = rule;
        return DFQ_OK;
    }
    dfq_approx_unhit old = q->unhit;
    q->unhit = rule;
    int rc = dfq_approx_refresh_cells(q, q->hits, q->informed, q->src);
    if (rc < 0) {
        q->unhit = old;
        return rc;
    }
    dfq_approx_fill(q);
    return DFQ_OK;
}

dfq_approx_unhit dfq_approx_get_unhit(const dfq_approx *q)
{
    return q->unhit;
}

int dfq_approx_unhit_parse(const char *text)
{
    if (text && !strcmp(text, "nearest"))
        return DFQ_UNHIT_NEAREST;
    if (text && !strcmp(text, "zero"))
        return DFQ_UNHIT_ZERO;
    return -1;
}

void dfq_approx_reset(dfq_approx *q)
{
    for (size_t p = 0; p < q->params; p++)
        q->theta[p] = 0.0;
}
/* ---------------------------------------------------------------------------------------
 * Binding and fitting
 */

static int bind_cells(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
                      uint32_t *group)
{
    const size_t A = q->actions;
    uint32_t *hits = dfq_calloc(q->params, sizeof *hits);
    uint32_t *src = dfq_alloc(q->params * sizeof *src);
    if (!hits || !src) {
        dfq_free(hits);
        dfq_free(src);
        return DFQ_ERR_NOMEM;
    }
    for (size_t t = 0; t < n; t++) {
        size_t r = (size_t)dfq_approx_region(q, z + t * q->dim);
        size_t p = r * A + action[t];
        group[t] = (uint32_t)p;
        if (hits[p] < UINT32_MAX)
            hits[p]++;
    }
    uint8_t informed[DFQ_APPROX_MAX_ACTIONS];
    int rc = dfq_approx_refresh_cells(q, hits, informed, src);
    if (rc < 0) {
        dfq_free(hits);
        dfq_free(src);
        return rc;
    }
    dfq_free(q->hits);
    dfq_free(q->src);
    q->hits = hits;
    q->src = src;
    memcpy(q->informed, informed, sizeof informed);
    return DFQ_OK;
}
int dfq_approx_bind(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
                    uint32_t *group)
{
    if (!q || (n && (!z || !action || !group)) || n > UINT32_MAX)
        return DFQ_ERR_INVALID;
    for (size_t t = 0; t < n; t++)
        if (action[t] >= q->actions)
            return DFQ_ERR_INVALID;
    if (!dfq_kdtree_finite(z, n * q->dim))
        return DFQ_ERR_INVALID;
    if (q->kind == DFQ_APPROX_KERNEL)
        return dfq_approx_kernel_bind(q, z, action, n, group);
    return bind_cells(q, z, action, n, group);
}

int dfq_approx_fit(dfq_approx *q, const uint32_t *group, const double *targets, size_t n)
{
    if (!q || (n && (!group || !targets)))
        return DFQ_ERR_INVALID;
    for (size_t t = 0; t < n; t++)
        if (group[t] >= q->params || !q->hits[group[t]])
            return DFQ_ERR_INVALID;
    double *sum = dfq_calloc(q->params, sizeof *sum);
    uint32_t *count = dfq_calloc(q->params, sizeof *count);
    if (!sum || !count) {
        dfq_free(sum);
        dfq_free(count);
        return DFQ_ERR_NOMEM;
    }
    for (size_t t = 0; t < n; t++) {
        sum[group[t]] += targets[t];
        count[group[t]]++;
    }
    for (size_t p = 0; p < q->params; p++)
        if (count[p])
            q->theta[p] = sum[p] / (double)count[p];
    dfq_free(sum);
    dfq_free(count);
    dfq_approx_fill(q);
    return DFQ_OK;
}

/* ---------------------------------------------------------------------------------------
 * Evaluation
 */

size_t dfq_approx_max_weights(const dfq_approx *q)
{
    return q->kind == DFQ_APPROX_KERNEL ? q->max_neighbours : 1;
}

int dfq_approx_weights(const dfq_approx *q, const float *z, size_t a, uint32_t *idx, double *w)
{
    if (!q || !z || !idx || !w || a >= q->actions)
        return DFQ_ERR_INVALID;
    if (!q->informed[a])
        return 0;
    if (q->kind == DFQ_APPROX_KERNEL)
        return (int)dfq_approx_kernel_weights(q, z, a, idx, w);
    size_t r = (size_t)dfq_approx_region(q, z);
    idx[0] = q->src[r * q->actions + a];
    w[0] = 1.0;
    return 1;
}

int dfq_approx_eval(const dfq_approx *q, const float *z, double *qvalues, uint8_t *informed)
{
    if (!q || !z || !qvalues)
        return DFQ_ERR_INVALID;
    int count = 0;
    if (q->kind != DFQ_APPROX_KERNEL) {
        size_t r = (size_t)dfq_approx_region(q, z);
        for (size_t a = 0; a < q->actions; a++) {
            uint32_t s = q->src[r * q->actions + a];
            qvalues[a] = s == DFQ_APPROX_NO_SRC ? 0.0 : q->theta[s];
            if (informed)
                informed[a] = s != DFQ_APPROX_NO_SRC;
            count += s != DFQ_APPROX_NO_SRC;
        }
        return count;
    }
    uint32_t idx[DFQ_APPROX_MAX_NEIGHBOURS];
    double w[DFQ_APPROX_MAX_NEIGHBOURS];
    for (size_t a = 0; a < q->actions; a++) {
        size_t m = q->informed[a] ? dfq_approx_kernel_weights(q, z, a, idx, w) : 0;
        double v = 0.0;
        for (size_t k = 0; k < m; k++)
            v += w[k] * q->theta[idx[k]];
        qvalues[a] = v;
        if (informed)
            informed[a] = m > 0;
        count += m > 0;
    }
    return count;
}

size_t dfq_approx_support(const dfq_approx *q, const float *z)
{
    if (q->kind == DFQ_APPROX_KERNEL)
        return dfq_approx_kernel_support(q, z);
    size_t total = 0;
    size_t r = (size_t)dfq_approx_region(q, z);
    for (size_t a = 0; a < q->actions; a++)
        total += q->hits[r * q->actions + a];
    return total;
}

