/* dfq_approx.c: the three averagers of dfq_approx.h (regular grid, irregular k-means grid,
 * Ormoneit & Sen kernel averager), their binding to a transition set, the fill rule for
 * unhit parameters, k-means, and the byte format.
 *
 * Implementation notes:
 * - Grids keep src[params]: for each (cell, action) parameter the hit parameter its value
 *   is read from (itself when hit; NO_SRC when the action is uninformed). Evaluating a grid
 *   is one cell lookup plus src; the weights are {src: 1}.
 * - The kernel averager keeps its support points in a uniform bucket grid per action
 *   (items sorted by (action, bucket)); a query scans the buckets overlapping the box
 *   [z - r, z + r] and keeps the max_neighbours nearest in a small max-heap on the stack.
 *   The selected points are summed in (distance, index) order, so the result does not depend
 *   on the bucket geometry.
 */
#include "dfq_approx.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_crc32.h"
#include "dfq_error.h"

#define NO_SRC UINT32_MAX

_Static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE 754 binary32/64 expected");

/* k-d tree over centres (see "k-d tree" below). */
enum { KD_LEAF = 8 };

typedef struct kd_node {
    uint32_t left, right; /* children; UINT32_MAX for a leaf */
    uint32_t begin, end;  /* the node's range in perm */
    uint32_t axis;
    float split;
} kd_node;

typedef struct kd_tree {
    kd_node *nodes; /* at most 2k nodes */
    uint32_t *perm; /* k centre indices */
    size_t count;
} kd_tree;

struct dfq_approx {
    dfq_approx_kind kind;
    size_t dim, actions;
    size_t regions; /* cells, centres, or support points */
    size_t params;
    double *theta;  /* params */
    uint32_t *hits; /* params */
    uint32_t *src;  /* params (grids only) */
    uint8_t informed[DFQ_APPROX_MAX_ACTIONS];
    dfq_approx_unhit unhit; /* what unhit parameters hold */
    /* regular grid */
    size_t cells[DFQ_APPROX_MAX_DIM];
    size_t stride[DFQ_APPROX_MAX_DIM];
    float lo[DFQ_APPROX_MAX_DIM], hi[DFQ_APPROX_MAX_DIM];
    double scale[DFQ_APPROX_MAX_DIM]; /* cells[i] / (hi[i] - lo[i]) */
    /* irregular grid */
    float *centres; /* regions x dim */
    kd_tree tree;   /* over centres */
    /* kernel averager */
    double bandwidth, cutoff, radius2;
    size_t max_neighbours;
    float *support;          /* regions x dim */
    uint8_t *support_action; /* regions */
    size_t nb[DFQ_APPROX_MAX_DIM], bstride[DFQ_APPROX_MAX_DIM];
    double blo[DFQ_APPROX_MAX_DIM], binv[DFQ_APPROX_MAX_DIM];
    size_t buckets;
    size_t *bucket_start;   /* actions * buckets + 1 */
    uint32_t *bucket_items; /* regions, sorted by (action, bucket) */
};

static int kd_alloc(kd_tree *t, size_t k);
static void kd_fill(kd_tree *t, const float *centres, size_t k, size_t dim);
static size_t kd_nearest(const kd_tree *t, const float *centres, size_t dim, const float *z);

static int all_finite_f(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static dfq_approx *approx_new(dfq_approx_kind kind, size_t dim, size_t actions)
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
    dfq_free(q->tree.nodes);
    dfq_free(q->tree.perm);
    dfq_free(q);
}

static int check_dims(size_t dim, size_t actions)
{
    if (dim < 1 || dim > DFQ_APPROX_MAX_DIM || actions < 1 || actions > DFQ_APPROX_MAX_ACTIONS)
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

/* Allocates theta, hits (and src for grids) for q->params parameters, all zero; src all
 * NO_SRC (nothing informed yet). */
static int alloc_params(dfq_approx *q, int with_src)
{
    q->theta = dfq_calloc(q->params, sizeof *q->theta);
    q->hits = dfq_calloc(q->params, sizeof *q->hits);
    if (with_src)
        q->src = dfq_alloc(q->params * sizeof *q->src);
    if (!q->theta || !q->hits || (with_src && !q->src))
        return DFQ_ERR_NOMEM;
    for (size_t p = 0; with_src && p < q->params; p++)
        q->src[p] = NO_SRC;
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
    int rc = check_dims(dim, actions);
    if (rc < 0 || !cells || !lo || !hi)
        return DFQ_ERR_INVALID;
    dfq_approx *q = approx_new(DFQ_APPROX_GRID, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    rc = grid_setup(q, cells, lo, hi);
    if (rc == DFQ_OK)
        rc = alloc_params(q, 1);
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
    if (check_dims(dim, actions) < 0 || !centres || k < 1 || k > UINT32_MAX / actions)
        return DFQ_ERR_INVALID;
    if (!all_finite_f(centres, k * dim))
        return DFQ_ERR_INVALID;
    dfq_approx *q = approx_new(DFQ_APPROX_IRREGULAR, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    q->regions = k;
    q->params = k * actions;
    int rc = alloc_params(q, 1);
    if (rc == DFQ_OK) {
        q->centres = dfq_alloc(k * dim * sizeof *q->centres);
        if (!q->centres)
            rc = DFQ_ERR_NOMEM;
        else
            memcpy(q->centres, centres, k * dim * sizeof *q->centres);
    }
    if (rc == DFQ_OK)
        rc = kd_alloc(&q->tree, k);
    if (rc == DFQ_OK)
        kd_fill(&q->tree, q->centres, k, dim);
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    *out = q;
    return DFQ_OK;
}

static int kernel_check(double bandwidth, double cutoff, size_t max_neighbours)
{
    if (!isfinite(bandwidth) || !(bandwidth > 0.0) || !isfinite(cutoff) || !(cutoff > 0.0) ||
        max_neighbours < 1 || max_neighbours > DFQ_APPROX_MAX_NEIGHBOURS)
        return DFQ_ERR_INVALID;
    double r = bandwidth * cutoff;
    if (!isfinite(r * r))
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

static int kernel_index(dfq_approx *q);

int dfq_approx_create_kernel(dfq_approx **out, size_t dim, size_t actions, double bandwidth,
                             double cutoff, size_t max_neighbours)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (check_dims(dim, actions) < 0 || kernel_check(bandwidth, cutoff, max_neighbours) < 0)
        return DFQ_ERR_INVALID;
    dfq_approx *q = approx_new(DFQ_APPROX_KERNEL, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    q->bandwidth = bandwidth;
    q->cutoff = cutoff;
    q->radius2 = (bandwidth * cutoff) * (bandwidth * cutoff);
    q->max_neighbours = max_neighbours;
    q->regions = 0;
    q->params = 0;
    int rc = alloc_params(q, 0);
    if (rc == DFQ_OK) {
        q->support = dfq_alloc(0);
        q->support_action = dfq_alloc(0);
        if (!q->support || !q->support_action)
            rc = DFQ_ERR_NOMEM;
    }
    if (rc == DFQ_OK)
        rc = kernel_index(q);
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
    c->tree.nodes = dup_block(q->tree.nodes, q->tree.count * sizeof(kd_node), &failed);
    c->tree.perm = dup_block(q->tree.perm, q->regions * sizeof(uint32_t), &failed);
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

/* a, b: dim. Squared Euclidean distance, in double. */
static double dist2(const float *a, const float *b, size_t dim)
{
    double s = 0.0;
    for (size_t i = 0; i < dim; i++) {
        double d = (double)a[i] - (double)b[i];
        s += d * d;
    }
    return s;
}

/* ---------------------------------------------------------------------------------------
 * k-d tree over a set of centres: exact nearest centre (ties to the lowest index) in
 * O(log k) typical instead of O(k). Leaves hold up to KD_LEAF centres; an internal node
 * splits its range at the median along the axis of largest spread, so every centre of the
 * left child has coordinate <= split and every one of the right child >= split.
 */
static void kd_free(kd_tree *t)
{
    dfq_free(t->nodes);
    dfq_free(t->perm);
    t->nodes = NULL;
    t->perm = NULL;
    t->count = 0;
}

/* Reorders perm[lo, hi) so that perm[mid] holds the element of rank mid by key (centre
 * coordinate `axis`), smaller-or-equal keys before it, greater-or-equal after. Three-way
 * partitioning, so runs of equal keys cost nothing extra. */
static void kd_select(uint32_t *perm, size_t lo, size_t hi, size_t mid, const float *c,
                      size_t dim, size_t axis)
{
    while (hi - lo > 1) {
        float pivot = c[(size_t)perm[lo + (hi - lo) / 2] * dim + axis];
        size_t lt = lo, i = lo, gt = hi;
        while (i < gt) {
            float v = c[(size_t)perm[i] * dim + axis];
            uint32_t tmp;
            if (v < pivot) {
                tmp = perm[lt];
                perm[lt++] = perm[i];
                perm[i++] = tmp;
            } else if (v > pivot) {
                tmp = perm[--gt];
                perm[gt] = perm[i];
                perm[i] = tmp;
            } else {
                i++;
            }
        }
        if (mid < lt)
            hi = lt;
        else if (mid >= gt)
            lo = gt;
        else
            return;
    }
}

static uint32_t kd_build_node(kd_tree *t, const float *c, size_t dim, size_t begin, size_t end)
{
    uint32_t id = (uint32_t)t->count++;
    kd_node *nd = &t->nodes[id];
    nd->left = nd->right = UINT32_MAX;
    nd->begin = (uint32_t)begin;
    nd->end = (uint32_t)end;
    nd->axis = 0;
    nd->split = 0.0f;
    if (end - begin <= KD_LEAF)
        return id;
    size_t axis = 0;
    float spread = -1.0f;
    for (size_t i = 0; i < dim; i++) {
        float mn = c[(size_t)t->perm[begin] * dim + i], mx = mn;
        for (size_t k = begin + 1; k < end; k++) {
            float v = c[(size_t)t->perm[k] * dim + i];
            mn = v < mn ? v : mn;
            mx = v > mx ? v : mx;
        }
        if (mx - mn > spread) {
            spread = mx - mn;
            axis = i;
        }
    }
    if (!(spread > 0.0f)) /* all centres of the range coincide: keep them in one leaf */
        return id;
    size_t mid = begin + (end - begin) / 2;
    kd_select(t->perm, begin, end, mid, c, dim, axis);
    float split = c[(size_t)t->perm[mid] * dim + axis];
    uint32_t left = kd_build_node(t, c, dim, begin, mid);
    uint32_t right = kd_build_node(t, c, dim, mid, end);
    nd = &t->nodes[id];
    nd->axis = (uint32_t)axis;
    nd->split = split;
    nd->left = left;
    nd->right = right;
    return id;
}

/* Room for a tree of k centres. */
static int kd_alloc(kd_tree *t, size_t k)
{
    t->nodes = dfq_alloc(2 * k * sizeof *t->nodes);
    t->perm = dfq_alloc(k * sizeof *t->perm);
    t->count = 0;
    if (!t->nodes || !t->perm) {
        kd_free(t);
        return DFQ_ERR_NOMEM;
    }
    return DFQ_OK;
}

/* (Re)builds the tree of centres[k x dim] in memory from kd_alloc(t, k). */
static void kd_fill(kd_tree *t, const float *centres, size_t k, size_t dim)
{
    for (size_t i = 0; i < k; i++)
        t->perm[i] = (uint32_t)i;
    t->count = 0;
    kd_build_node(t, centres, dim, 0, k);
}

static void kd_search(const kd_tree *t, uint32_t id, const float *c, size_t dim,
                      const float *z, double *best_d2, uint32_t *best)
{
    const kd_node *nd = &t->nodes[id];
    if (nd->left == UINT32_MAX) {
        for (size_t k = nd->begin; k < nd->end; k++) {
            uint32_t i = t->perm[k];
            double d2 = dist2(c + (size_t)i * dim, z, dim);
            if (d2 < *best_d2 || (d2 == *best_d2 && i < *best)) {
                *best_d2 = d2;
                *best = i;
            }
        }
        return;
    }
    double diff = (double)z[nd->axis] - (double)nd->split;
    uint32_t near = diff <= 0.0 ? nd->left : nd->right;
    uint32_t far = diff <= 0.0 ? nd->right : nd->left;
    kd_search(t, near, c, dim, z, best_d2, best);
    if (diff * diff <= *best_d2) /* <=: an equally near centre with a lower index counts */
        kd_search(t, far, c, dim, z, best_d2, best);
}

/* Nearest centre of z (ties to the lowest index), the same answer as a linear scan. */
static size_t kd_nearest(const kd_tree *t, const float *centres, size_t dim, const float *z)
{
    double best_d2 = INFINITY;
    uint32_t best = UINT32_MAX;
    kd_search(t, 0, centres, dim, z, &best_d2, &best);
    return best;
}

int64_t dfq_approx_region(const dfq_approx *q, const float *z)
{
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        return (int64_t)grid_cell(q, z);
    case DFQ_APPROX_IRREGULAR:
        return (int64_t)kd_nearest(&q->tree, q->centres, q->dim, z);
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
                src[c * A + a] = NO_SRC;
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
                src[c * A + a] = NO_SRC;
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
                src[c * A + a] = NO_SRC;
            } else if (hits[c * A + a]) {
                src[c * A + a] = (uint32_t)(c * A + a);
            } else {
                size_t best = list[0];
                double bd = INFINITY;
                for (size_t j = 0; j < m; j++) {
                    double dd = dist2(q->centres + c * d, q->centres + (size_t)list[j] * d, d);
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
static int cells_refresh(dfq_approx *q, const uint32_t *hits, uint8_t *informed, uint32_t *src)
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
            if (!hits[p] && src[p] != NO_SRC)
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
        q->theta[p] = q->src[p] == NO_SRC || q->src[p] == p ? 0.0 : q->theta[q->src[p]];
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
    int rc = cells_refresh(q, q->hits, q->informed, q->src);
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
 * Kernel bucket index
 */

/* Bucket coordinate of value v on axis i (clamped; monotone in v). */
static size_t bucket_coord(const dfq_approx *q, size_t i, double v)
{
    double u = (v - q->blo[i]) * q->binv[i];
    if (!(u >= 0.0))
        return 0;
    if (u >= (double)q->nb[i])
        return q->nb[i] - 1;
    size_t c = (size_t)u;
    return c < q->nb[i] ? c : q->nb[i] - 1;
}

static size_t bucket_of(const dfq_approx *q, const float *z)
{
    size_t b = 0;
    for (size_t i = 0; i < q->dim; i++)
        b += bucket_coord(q, i, (double)z[i]) * q->bstride[i];
    return b;
}

/* Builds bucket_start/bucket_items for q->support (regions points); on failure (out of
 * memory) q keeps its old index and geometry. */
static int kernel_index(dfq_approx *q)
{
    const size_t n = q->regions, d = q->dim, A = q->actions;
    double r = sqrt(q->radius2);
    size_t per_axis = (size_t)ceil(pow((double)(n > 0 ? n : 1), 1.0 / (double)d));
    if (per_axis < 1)
        per_axis = 1;
    size_t nb[DFQ_APPROX_MAX_DIM], bstride[DFQ_APPROX_MAX_DIM];
    double blo[DFQ_APPROX_MAX_DIM], binv[DFQ_APPROX_MAX_DIM];
    size_t total = 1;
    /* At most twice as many buckets as points: per_axis^d alone reaches 2^d for d above
     * log2(n), a table (and a query box) of 2^64 buckets in 64 dimensions. */
    const size_t cap = 2 * (n > 0 ? n : 1);
    for (size_t i = 0; i < d; i++) {
        double mn = INFINITY, mx = -INFINITY;
        for (size_t t = 0; t < n; t++) {
            double v = q->support[t * d + i];
            mn = v < mn ? v : mn;
            mx = v > mx ? v : mx;
        }
        if (n == 0)
            mn = mx = 0.0;
        double extent = mx - mn;
        size_t want = per_axis;
        double by_radius = floor(extent / r) + 1.0;
        if (by_radius < (double)want)
            want = (size_t)by_radius;
        if (want < 1)
            want = 1;
        if (want > cap / total)
            want = cap / total > 1 ? cap / total : 1;
        nb[i] = want;
        blo[i] = mn;
        binv[i] = extent > 0.0 ? (double)want / extent : 1.0;
        bstride[i] = total;
        total *= want;
    }
    size_t *start = dfq_calloc(A * total + 1, sizeof *start);
    uint32_t *items = dfq_alloc(n * sizeof *items);
    size_t *cursor = dfq_alloc(A * total * sizeof *cursor);
    if (!start || !items || !cursor) {
        dfq_free(start);
        dfq_free(items);
        dfq_free(cursor);
        return DFQ_ERR_NOMEM;
    }
    /* Nothing can fail from here: install the geometry (bucket_of reads it), then
     * counting-sort the points by (action, bucket). */
    memcpy(q->nb, nb, sizeof nb);
    memcpy(q->bstride, bstride, sizeof bstride);
    memcpy(q->blo, blo, sizeof blo);
    memcpy(q->binv, binv, sizeof binv);
    q->buckets = total;
    for (size_t t = 0; t < n; t++)
        start[(size_t)q->support_action[t] * total + bucket_of(q, q->support + t * d) + 1]++;
    for (size_t b = 0; b < A * total; b++)
        start[b + 1] += start[b];
    memcpy(cursor, start, A * total * sizeof *cursor);
    for (size_t t = 0; t < n; t++) {
        size_t key = (size_t)q->support_action[t] * total + bucket_of(q, q->support + t * d);
        items[cursor[key]++] = (uint32_t)t;
    }
    dfq_free(cursor);
    dfq_free(q->bucket_start);
    dfq_free(q->bucket_items);
    q->bucket_start = start;
    q->bucket_items = items;
    return DFQ_OK;
}

/* A max-heap of (d2, idx) keeping the m smallest keys, ordered lexicographically. */
typedef struct nb_heap {
    size_t size, cap;
    double d2[DFQ_APPROX_MAX_NEIGHBOURS];
    uint32_t idx[DFQ_APPROX_MAX_NEIGHBOURS];
} nb_heap;

static int key_less(double da, uint32_t ia, double db, uint32_t ib)
{
    return da < db || (da == db && ia < ib);
}

static void heap_swap(nb_heap *h, size_t a, size_t b)
{
    double td = h->d2[a];
    uint32_t ti = h->idx[a];
    h->d2[a] = h->d2[b];
    h->idx[a] = h->idx[b];
    h->d2[b] = td;
    h->idx[b] = ti;
}

static void heap_push(nb_heap *h, double d2, uint32_t idx)
{
    if (h->size < h->cap) {
        size_t i = h->size++;
        h->d2[i] = d2;
        h->idx[i] = idx;
        while (i > 0) {
            size_t parent = (i - 1) / 2;
            if (!key_less(h->d2[parent], h->idx[parent], h->d2[i], h->idx[i]))
                break;
            heap_swap(h, parent, i);
            i = parent;
        }
        return;
    }
    if (!key_less(d2, idx, h->d2[0], h->idx[0]))
        return;
    h->d2[0] = d2;
    h->idx[0] = idx;
    size_t i = 0;
    for (;;) {
        size_t l = 2 * i + 1, r = l + 1, big = i;
        if (l < h->size && key_less(h->d2[big], h->idx[big], h->d2[l], h->idx[l]))
            big = l;
        if (r < h->size && key_less(h->d2[big], h->idx[big], h->d2[r], h->idx[r]))
            big = r;
        if (big == i)
            break;
        heap_swap(h, i, big);
        i = big;
    }
}

/* Visits every support point of action a (a < actions) in the buckets overlapping the box
 * [z - r, z + r]; calls visit(ctx, t, d2) for those with d2 <= radius2. */
typedef void (*visit_fn)(void *ctx, uint32_t t, double d2);

static void kernel_scan(const dfq_approx *q, const float *z, size_t a, visit_fn visit, void *ctx)
{
    const size_t d = q->dim;
    double r = sqrt(q->radius2);
    size_t lo[DFQ_APPROX_MAX_DIM], hi[DFQ_APPROX_MAX_DIM], at[DFQ_APPROX_MAX_DIM];
    for (size_t i = 0; i < d; i++) {
        lo[i] = bucket_coord(q, i, (double)z[i] - r);
        hi[i] = bucket_coord(q, i, (double)z[i] + r);
        at[i] = lo[i];
    }
    const size_t base = a * q->buckets;
    for (;;) {
        size_t b = 0;
        for (size_t i = 0; i < d; i++)
            b += at[i] * q->bstride[i];
        for (size_t k = q->bucket_start[base + b]; k < q->bucket_start[base + b + 1]; k++) {
            uint32_t t = q->bucket_items[k];
            double d2 = dist2(q->support + (size_t)t * d, z, d);
            if (d2 <= q->radius2)
                visit(ctx, t, d2);
        }
        size_t i = 0;
        while (i < d && at[i] == hi[i]) {
            at[i] = lo[i];
            i++;
        }
        if (i == d)
            break;
        at[i]++;
    }
}

static void visit_heap(void *ctx, uint32_t t, double d2)
{
    heap_push(ctx, d2, t);
}

static void visit_count(void *ctx, uint32_t t, double d2)
{
    (void)t;
    (void)d2;
    (*(size_t *)ctx)++;
}

/* Kernel weights of Q(z, a); returns their number (0 when a has no support point). */
static size_t kernel_weights(const dfq_approx *q, const float *z, size_t a, uint32_t *idx,
                             double *w)
{
    const size_t first = q->bucket_start[a * q->buckets];
    const size_t last = q->bucket_start[(a + 1) * q->buckets];
    if (first == last)
        return 0;
    nb_heap h;
    h.size = 0;
    h.cap = q->max_neighbours;
    kernel_scan(q, z, a, visit_heap, &h);
    if (h.size == 0) { /* nothing within the cutoff: the nearest support point, weight 1 */
        double bd = INFINITY;
        uint32_t best = UINT32_MAX;
        for (size_t k = first; k < last; k++) {
            uint32_t t = q->bucket_items[k];
            double d2 = dist2(q->support + (size_t)t * q->dim, z, q->dim);
            if (best == UINT32_MAX || key_less(d2, t, bd, best)) {
                bd = d2;
                best = t;
            }
        }
        idx[0] = best;
        w[0] = 1.0;
        return 1;
    }
    /* Sort ascending by (d2, idx): heap-sort out of the max-heap. */
    size_t m = h.size;
    while (h.size > 1) {
        heap_swap(&h, 0, h.size - 1);
        h.size--;
        size_t i = 0;
        for (;;) {
            size_t l = 2 * i + 1, r = l + 1, big = i;
            if (l < h.size && key_less(h.d2[big], h.idx[big], h.d2[l], h.idx[l]))
                big = l;
            if (r < h.size && key_less(h.d2[big], h.idx[big], h.d2[r], h.idx[r]))
                big = r;
            if (big == i)
                break;
            heap_swap(&h, i, big);
            i = big;
        }
    }
    /* phi relative to the nearest point: the ratios are those of exp(-d2 / 2b^2), and the
     * nearest weighs 1 before normalising, so the sum never underflows. */
    double inv = 1.0 / (2.0 * q->bandwidth * q->bandwidth), sum = 0.0;
    for (size_t k = 0; k < m; k++) {
        w[k] = exp(-(h.d2[k] - h.d2[0]) * inv);
        idx[k] = h.idx[k];
        sum += w[k];
    }
    for (size_t k = 0; k < m; k++)
        w[k] /= sum;
    return m;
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
    int rc = cells_refresh(q, hits, informed, src);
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

static int bind_kernel(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
                       uint32_t *group)
{
    const size_t d = q->dim;
    float *support = dfq_alloc(n * d * sizeof *support);
    uint8_t *sa = dfq_alloc(n);
    uint32_t *hits = dfq_alloc(n * sizeof *hits);
    double *theta = n == q->params ? NULL : dfq_calloc(n, sizeof *theta);
    if (!support || !sa || !hits || (n != q->params && !theta)) {
        dfq_free(support);
        dfq_free(sa);
        dfq_free(hits);
        dfq_free(theta);
        return DFQ_ERR_NOMEM;
    }
    if (n) {
        memcpy(support, z, n * d * sizeof *support);
        memcpy(sa, action, n);
    }
    /* Swap in, build the index; on failure swap back (kernel_index leaves the old index). */
    float *old_support = q->support;
    uint8_t *old_sa = q->support_action;
    size_t old_regions = q->regions;
    q->support = support;
    q->support_action = sa;
    q->regions = n;
    int rc = kernel_index(q);
    if (rc < 0) {
        q->support = old_support;
        q->support_action = old_sa;
        q->regions = old_regions;
        dfq_free(support);
        dfq_free(sa);
        dfq_free(hits);
        dfq_free(theta);
        return rc;
    }
    dfq_free(old_support);
    dfq_free(old_sa);
    memset(q->informed, 0, sizeof q->informed);
    for (size_t t = 0; t < n; t++) {
        hits[t] = 1;
        group[t] = (uint32_t)t;
        q->informed[action[t]] = 1;
    }
    dfq_free(q->hits);
    q->hits = hits;
    if (theta) {
        dfq_free(q->theta);
        q->theta = theta;
    }
    q->params = n;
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
    if (!all_finite_f(z, n * q->dim))
        return DFQ_ERR_INVALID;
    if (q->kind == DFQ_APPROX_KERNEL)
        return bind_kernel(q, z, action, n, group);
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
        return (int)kernel_weights(q, z, a, idx, w);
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
            qvalues[a] = s == NO_SRC ? 0.0 : q->theta[s];
            if (informed)
                informed[a] = s != NO_SRC;
            count += s != NO_SRC;
        }
        return count;
    }
    uint32_t idx[DFQ_APPROX_MAX_NEIGHBOURS];
    double w[DFQ_APPROX_MAX_NEIGHBOURS];
    for (size_t a = 0; a < q->actions; a++) {
        size_t m = q->informed[a] ? kernel_weights(q, z, a, idx, w) : 0;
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
    size_t total = 0;
    if (q->kind != DFQ_APPROX_KERNEL) {
        size_t r = (size_t)dfq_approx_region(q, z);
        for (size_t a = 0; a < q->actions; a++)
            total += q->hits[r * q->actions + a];
        return total;
    }
    for (size_t a = 0; a < q->actions; a++)
        kernel_scan(q, z, a, visit_count, &total);
    return total;
}

/* ---------------------------------------------------------------------------------------
 * k-means
 */

/* points: n x dim, sel: the m clustered indices (NULL: 0..m-1). */
static const float *point_at(const float *points, const size_t *sel, size_t i, size_t dim)
{
    return points + (sel ? sel[i] : i) * dim;
}

void dfq_approx_kmeans_config_default(dfq_approx_kmeans_config *cfg, size_t k)
{
    cfg->k = k;
    cfg->iterations = 100;
    cfg->restarts = 4;
    cfg->sample = 20000;
}

typedef struct kmeans_work {
    const float *points;
    const size_t *sel;
    size_t m, dim, k, iterations;
    double *d2;       /* m */
    double *sums;     /* k x dim */
    size_t *counts;   /* k */
    uint32_t *assign; /* m */
    kd_tree tree;     /* over the current centres */
} kmeans_work;

/* An index drawn with probability d2[i] / total (d2: m, total = its sum); uniform when
 * total is 0. */
static size_t d2_sample(const double *d2, size_t m, double total, dfq_rng *rng)
{
    if (!(total > 0.0))
        return (size_t)dfq_rng_below(rng, m);
    double u = dfq_rng_uniform(rng) * total, acc = 0.0;
    size_t last_positive = 0;
    for (size_t i = 0; i < m; i++) {
        if (d2[i] > 0.0)
            last_positive = i;
        acc += d2[i];
        if (acc > u && d2[i] > 0.0)
            return i;
    }
    return last_positive; /* rounding left u beyond the last partial sum */
}

/* One k-means++ seeding and Lloyd run into centres[k x dim]; returns its SSE. */
static double kmeans_run(kmeans_work *w, dfq_rng *rng, float *centres)
{
    const size_t m = w->m, dim = w->dim, k = w->k;
    size_t first = (size_t)dfq_rng_below(rng, m);
    memcpy(centres, point_at(w->points, w->sel, first, dim), dim * sizeof *centres);
    for (size_t i = 0; i < m; i++)
        w->d2[i] = dist2(point_at(w->points, w->sel, i, dim), centres, dim);
    /* Greedy k-means++: draw `trials` candidates by D^2 sampling and keep the one that
     * lowers the potential sum_i d2[i] most (ties: the first drawn). */
    size_t trials = 2 + (size_t)log((double)k);
    for (size_t c = 1; c < k; c++) {
        double total = 0.0;
        for (size_t i = 0; i < m; i++)
            total += w->d2[i];
        double best_pot = INFINITY;
        size_t best = 0;
        for (size_t trial = 0; trial < trials; trial++) {
            size_t pick = d2_sample(w->d2, m, total, rng);
            const float *cand = point_at(w->points, w->sel, pick, dim);
            double pot = 0.0;
            for (size_t i = 0; i < m; i++) {
                double dd = dist2(point_at(w->points, w->sel, i, dim), cand, dim);
                pot += dd < w->d2[i] ? dd : w->d2[i];
            }
            if (pot < best_pot) {
                best_pot = pot;
                best = pick;
            }
        }
        float *cc = centres + c * dim;
        memcpy(cc, point_at(w->points, w->sel, best, dim), dim * sizeof *cc);
        for (size_t i = 0; i < m; i++) {
            double dd = dist2(point_at(w->points, w->sel, i, dim), cc, dim);
            if (dd < w->d2[i])
                w->d2[i] = dd;
        }
    }
    for (size_t i = 0; i < m; i++)
        w->assign[i] = UINT32_MAX;
    for (size_t it = 0; it < w->iterations; it++) {
        size_t changed = 0;
        kd_fill(&w->tree, centres, k, dim);
        for (size_t i = 0; i < m; i++) {
            const float *p = point_at(w->points, w->sel, i, dim);
            uint32_t c = (uint32_t)kd_nearest(&w->tree, centres, dim, p);
            if (c != w->assign[i]) {
                w->assign[i] = c;
                changed++;
            }
        }
        if (changed == 0)
            break;
        memset(w->sums, 0, k * dim * sizeof *w->sums);
        memset(w->counts, 0, k * sizeof *w->counts);
        for (size_t i = 0; i < m; i++) {
            const float *p = point_at(w->points, w->sel, i, dim);
            for (size_t j = 0; j < dim; j++)
                w->sums[(size_t)w->assign[i] * dim + j] += p[j];
            w->counts[w->assign[i]]++;
        }
        for (size_t c = 0; c < k; c++)
            if (w->counts[c])
                for (size_t j = 0; j < dim; j++)
                    centres[c * dim + j] = (float)(w->sums[c * dim + j] / (double)w->counts[c]);
    }
    double sse = 0.0;
    kd_fill(&w->tree, centres, k, dim);
    for (size_t i = 0; i < m; i++) {
        const float *p = point_at(w->points, w->sel, i, dim);
        sse += dist2(p, centres + kd_nearest(&w->tree, centres, dim, p) * dim, dim);
    }
    return sse;
}

int dfq_approx_kmeans(const float *points, size_t n, size_t dim,
                      const dfq_approx_kmeans_config *cfg, dfq_rng *rng, float *centres,
                      double *sse)
{
    if (!points || !cfg || !rng || !centres || n < 1 || dim < 1 || dim > DFQ_APPROX_MAX_DIM ||
        cfg->k < 1 || cfg->restarts < 1 || n > UINT32_MAX)
        return DFQ_ERR_INVALID;
    if (!all_finite_f(points, n * dim))
        return DFQ_ERR_INVALID;
    const size_t k = cfg->k;
    size_t m = (cfg->sample > 0 && cfg->sample < n) ? cfg->sample : n;
    if (k > m)
        return DFQ_ERR_INVALID;
    kmeans_work w = {points, NULL, m, dim, k, cfg->iterations, NULL, NULL, NULL, NULL,
                     {NULL, NULL, 0}};
    size_t *sel = m < n ? dfq_alloc(n * sizeof *sel) : NULL;
    float *trial = cfg->restarts > 1 ? dfq_alloc(k * dim * sizeof *trial) : NULL;
    w.d2 = dfq_alloc(m * sizeof *w.d2);
    w.sums = dfq_alloc(k * dim * sizeof *w.sums);
    w.counts = dfq_alloc(k * sizeof *w.counts);
    w.assign = dfq_alloc(m * sizeof *w.assign);
    int rc = DFQ_OK;
    int tree_rc = kd_alloc(&w.tree, k);
    if (!w.d2 || !w.sums || !w.counts || !w.assign || (m < n && !sel) ||
        (cfg->restarts > 1 && !trial) || tree_rc < 0) {
        rc = DFQ_ERR_NOMEM;
        goto out;
    }
    if (sel) { /* partial Fisher-Yates: the first m entries are a uniform sample */
        for (size_t i = 0; i < n; i++)
            sel[i] = i;
        for (size_t i = 0; i < m; i++) {
            size_t j = i + (size_t)dfq_rng_below(rng, n - i);
            size_t t = sel[i];
            sel[i] = sel[j];
            sel[j] = t;
        }
        w.sel = sel;
    }
    double best = kmeans_run(&w, rng, centres);
    for (size_t r = 1; r < cfg->restarts; r++) {
        double s = kmeans_run(&w, rng, trial);
        if (s < best) {
            best = s;
            memcpy(centres, trial, k * dim * sizeof *trial);
        }
    }
    if (sse)
        *sse = best;
out:
    dfq_free(sel);
    dfq_free(trial);
    dfq_free(w.d2);
    dfq_free(w.sums);
    dfq_free(w.counts);
    dfq_free(w.assign);
    kd_free(&w.tree);
    return rc;
}

/* ---------------------------------------------------------------------------------------
 * Serialisation
 */

enum { HEADER_BYTES = 32, CRC_BYTES = 4 };
static const unsigned char magic[4] = {'D', 'F', 'Q', 'A'};

typedef struct writer {
    unsigned char *p;
} writer;

static void put_u32(writer *w, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        *w->p++ = (unsigned char)(v >> (8 * i));
}
static void put_u64(writer *w, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        *w->p++ = (unsigned char)(v >> (8 * i));
}
static void put_f32(writer *w, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    put_u32(w, u);
}
static void put_f64(writer *w, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    put_u64(w, u);
}

typedef struct reader {
    const unsigned char *p, *end;
    int bad;
} reader;

static int need(reader *r, uint64_t bytes)
{
    if (r->bad || (uint64_t)(r->end - r->p) < bytes) {
        r->bad = 1;
        return 0;
    }
    return 1;
}
static uint32_t get_u32(reader *r)
{
    if (!need(r, 4))
        return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)*r->p++ << (8 * i);
    return v;
}
static uint64_t get_u64(reader *r)
{
    if (!need(r, 8))
        return 0;
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v |= (uint64_t)*r->p++ << (8 * i);
    return v;
}
static float get_f32(reader *r)
{
    uint32_t u = get_u32(r);
    float v;
    memcpy(&v, &u, 4);
    return v;
}
static double get_f64(reader *r)
{
    uint64_t u = get_u64(r);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

size_t dfq_approx_serialized_size(const dfq_approx *q)
{
    size_t s = HEADER_BYTES;
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        s += q->dim * 12;
        break;
    case DFQ_APPROX_IRREGULAR:
        s += 8 + q->regions * q->dim * 4;
        break;
    case DFQ_APPROX_KERNEL:
        s += 32 + q->regions * q->dim * 4 + q->regions;
        break;
    }
    return s + q->params * 12 + CRC_BYTES;
}

int dfq_approx_serialize(const dfq_approx *q, void *buf, size_t cap, size_t *written)
{
    if (!q || !buf)
        return DFQ_ERR_INVALID;
    size_t size = dfq_approx_serialized_size(q);
    if (cap < size)
        return DFQ_ERR_SIZE;
    writer w = {buf};
    memcpy(w.p, magic, 4);
    w.p += 4;
    put_u32(&w, DFQ_APPROX_FORMAT_VERSION);
    put_u64(&w, size);
    put_u32(&w, (uint32_t)q->kind);
    put_u32(&w, (uint32_t)q->dim);
    put_u32(&w, (uint32_t)q->actions);
    put_u32(&w, (uint32_t)q->unhit);
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        for (size_t i = 0; i < q->dim; i++)
            put_u32(&w, (uint32_t)q->cells[i]);
        for (size_t i = 0; i < q->dim; i++)
            put_f32(&w, q->lo[i]);
        for (size_t i = 0; i < q->dim; i++)
            put_f32(&w, q->hi[i]);
        break;
    case DFQ_APPROX_IRREGULAR:
        put_u64(&w, q->regions);
        for (size_t i = 0; i < q->regions * q->dim; i++)
            put_f32(&w, q->centres[i]);
        break;
    case DFQ_APPROX_KERNEL:
        put_f64(&w, q->bandwidth);
        put_f64(&w, q->cutoff);
        put_u32(&w, (uint32_t)q->max_neighbours);
        put_u32(&w, 0);
        put_u64(&w, q->regions);
        for (size_t i = 0; i < q->regions * q->dim; i++)
            put_f32(&w, q->support[i]);
        memcpy(w.p, q->support_action, q->regions);
        w.p += q->regions;
        break;
    }
    for (size_t p = 0; p < q->params; p++)
        put_f64(&w, q->theta[p]);
    for (size_t p = 0; p < q->params; p++)
        put_u32(&w, q->hits[p]);
    put_u32(&w, dfq_crc32(0, buf, size - CRC_BYTES));
    if (written)
        *written = size;
    return DFQ_OK;
}

/* Parses the body after the header (CRC already verified). */
static int parse_body(reader *r, dfq_approx_kind kind, size_t dim, size_t actions,
                      dfq_approx_unhit unhit, uint64_t total, dfq_approx **out)
{
    dfq_approx *q = NULL;
    int rc = DFQ_OK;
    if (kind == DFQ_APPROX_GRID) {
        size_t cells[DFQ_APPROX_MAX_DIM];
        float lo[DFQ_APPROX_MAX_DIM], hi[DFQ_APPROX_MAX_DIM];
        for (size_t i = 0; i < dim; i++)
            cells[i] = get_u32(r);
        for (size_t i = 0; i < dim; i++)
            lo[i] = get_f32(r);
        for (size_t i = 0; i < dim; i++)
            hi[i] = get_f32(r);
        if (r->bad)
            return DFQ_ERR_MALFORMED;
        /* The parameters must fit in the bytes that follow: no allocation beyond what the
         * input itself can justify. */
        uint64_t params = actions;
        for (size_t i = 0; i < dim; i++) {
            if (cells[i] < 1 || params > UINT32_MAX / cells[i])
                return DFQ_ERR_MALFORMED;
            params *= cells[i];
        }
        if (!need(r, params * 12))
            return DFQ_ERR_MALFORMED;
        rc = dfq_approx_create_grid(&q, dim, actions, cells, lo, hi);
    } else if (kind == DFQ_APPROX_IRREGULAR) {
        uint64_t k = get_u64(r);
        if (r->bad || k < 1 || k > UINT32_MAX / actions ||
            !need(r, k * dim * 4 + k * actions * 12))
            return DFQ_ERR_MALFORMED;
        float *centres = dfq_alloc((size_t)k * dim * sizeof *centres);
        if (!centres)
            return DFQ_ERR_NOMEM;
        for (size_t i = 0; i < k * dim; i++)
            centres[i] = get_f32(r);
        rc = dfq_approx_create_irregular(&q, dim, actions, (size_t)k, centres);
        dfq_free(centres);
    } else {
        double bandwidth = get_f64(r), cutoff = get_f64(r);
        uint32_t maxn = get_u32(r), reserved = get_u32(r);
        uint64_t n = get_u64(r);
        if (r->bad || reserved != 0 || n > UINT32_MAX || !need(r, n * dim * 4 + n + n * 12))
            return DFQ_ERR_MALFORMED;
        rc = dfq_approx_create_kernel(&q, dim, actions, bandwidth, cutoff, maxn);
        if (rc == DFQ_OK) {
            float *z = dfq_alloc((size_t)n * dim * sizeof *z);
            uint8_t *a = dfq_alloc((size_t)n);
            uint32_t *group = dfq_alloc((size_t)n * sizeof *group);
            if (!z || !a || !group)
                rc = DFQ_ERR_NOMEM;
            for (size_t i = 0; rc == DFQ_OK && i < n * dim; i++)
                z[i] = get_f32(r);
            if (rc == DFQ_OK) {
                memcpy(a, r->p, (size_t)n);
                r->p += n;
                rc = dfq_approx_bind(q, z, a, (size_t)n, group);
            }
            dfq_free(z);
            dfq_free(a);
            dfq_free(group);
        }
    }
    if (rc == DFQ_ERR_INVALID)
        rc = DFQ_ERR_MALFORMED;
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    if (dfq_approx_serialized_size(q) != total || !need(r, (uint64_t)q->params * 12)) {
        dfq_approx_destroy(q);
        return DFQ_ERR_MALFORMED;
    }
    for (size_t p = 0; p < q->params; p++) {
        q->theta[p] = get_f64(r);
        if (!isfinite(q->theta[p]))
            rc = DFQ_ERR_MALFORMED;
    }
    for (size_t p = 0; p < q->params; p++) {
        uint32_t h = get_u32(r);
        if (q->kind == DFQ_APPROX_KERNEL && h != 1)
            rc = DFQ_ERR_MALFORMED;
        q->hits[p] = h;
    }
    q->unhit = unhit;
    if (rc == DFQ_OK && q->kind != DFQ_APPROX_KERNEL)
        rc = cells_refresh(q, q->hits, q->informed, q->src);
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    dfq_approx_fill(q);
    *out = q;
    return DFQ_OK;
}

int dfq_approx_deserialize(dfq_approx **out, const void *buf, size_t len, size_t *consumed)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!buf)
        return DFQ_ERR_INVALID;
    const unsigned char *b = buf;
    if (len < 4)
        return DFQ_ERR_TRUNCATED;
    if (memcmp(b, magic, 4) != 0)
        return DFQ_ERR_BAD_MAGIC;
    if (len < 16)
        return DFQ_ERR_TRUNCATED;
    reader r = {b + 4, b + len, 0};
    uint32_t version = get_u32(&r);
    uint64_t total = get_u64(&r);
    if (version != DFQ_APPROX_FORMAT_VERSION)
        return DFQ_ERR_VERSION;
    if (total < HEADER_BYTES + CRC_BYTES)
        return DFQ_ERR_MALFORMED;
    if (total > len)
        return DFQ_ERR_TRUNCATED;
    uint32_t stored = (uint32_t)b[total - 4] | (uint32_t)b[total - 3] << 8 |
                      (uint32_t)b[total - 2] << 16 | (uint32_t)b[total - 1] << 24;
    if (dfq_crc32(0, b, (size_t)total - CRC_BYTES) != stored)
        return DFQ_ERR_CHECKSUM;
    r.end = b + total - CRC_BYTES;
    uint32_t kind = get_u32(&r), dim = get_u32(&r), actions = get_u32(&r);
    uint32_t unhit = get_u32(&r);
    if (r.bad || (unhit != DFQ_UNHIT_NEAREST && unhit != DFQ_UNHIT_ZERO) ||
        check_dims(dim, actions) < 0 ||
        (kind != DFQ_APPROX_GRID && kind != DFQ_APPROX_IRREGULAR && kind != DFQ_APPROX_KERNEL))
        return DFQ_ERR_MALFORMED;
    dfq_approx *q = NULL;
    int rc = parse_body(&r, (dfq_approx_kind)kind, dim, actions, (dfq_approx_unhit)unhit, total, &q);
    if (rc < 0)
        return rc;
    if (r.bad || r.p != r.end) {
        dfq_approx_destroy(q);
        return DFQ_ERR_MALFORMED;
    }
    *out = q;
    if (consumed)
        *consumed = (size_t)total;
    return DFQ_OK;
}
