/* dfq_approx_kernel.c: the kernel-based averager of dfq_approx.h (Ormoneit & Sen): its
 * creation, its support points' bucket index, the neighbour search and weights, and its
 * binding to a transition set.
 *
 * The support points sit in a uniform bucket grid per action (items sorted by (action,
 * bucket)); a query scans the buckets overlapping the box [z - r, z + r] and keeps the
 * max_neighbours nearest in a small max-heap on the stack. The selected points are summed
 * in (distance, index) order, so the result does not depend on the bucket geometry.
 */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx_internal.h"
#include "dfq_error.h"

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
    if (dfq_approx_check_dims(dim, actions) < 0 || kernel_check(bandwidth, cutoff, max_neighbours) < 0)
        return DFQ_ERR_INVALID;
    dfq_approx *q = dfq_approx_new(DFQ_APPROX_KERNEL, dim, actions);
    if (!q)
        return DFQ_ERR_NOMEM;
    q->bandwidth = bandwidth;
    q->cutoff = cutoff;
    q->radius2 = (bandwidth * cutoff) * (bandwidth * cutoff);
    q->max_neighbours = max_neighbours;
    q->regions = 0;
    q->params = 0;
    int rc = dfq_approx_alloc_params(q, 0);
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
            double d2 = dfq_kdtree_dist2(q->support + (size_t)t * d, z, d);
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
size_t dfq_approx_kernel_weights(const dfq_approx *q, const float *z, size_t a, uint32_t *idx,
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
            double d2 = dfq_kdtree_dist2(q->support + (size_t)t * q->dim, z, q->dim);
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

int dfq_approx_kernel_bind(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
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

size_t dfq_approx_kernel_support(const dfq_approx *q, const float *z)
{
    size_t total = 0;
    for (size_t a = 0; a < q->actions; a++)
        kernel_scan(q, z, a, visit_count, &total);
    return total;
}
