/* dfq_kdtree.c: the k-d tree of dfq_kdtree.h (median splits along the axis of largest
 * spread, exact nearest-point search with ties to the lowest index). */
#include "dfq_kdtree.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

void dfq_kdtree_free(dfq_kdtree *t)
{
    dfq_free(t->nodes);
    dfq_free(t->perm);
    t->nodes = NULL;
    t->perm = NULL;
    t->count = 0;
    t->points = 0;
}

/* Reorders perm[lo, hi) so that perm[mid] holds the element of rank mid by key (point
 * coordinate `axis`), smaller-or-equal keys before it, greater-or-equal after. Three-way
 * partitioning, so runs of equal keys cost nothing extra. */
static void select_rank(uint32_t *perm, size_t lo, size_t hi, size_t mid, const float *c,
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

static uint32_t build_node(dfq_kdtree *t, const float *c, size_t dim, size_t begin, size_t end)
{
    uint32_t id = (uint32_t)t->count++;
    dfq_kdtree_node *nd = &t->nodes[id];
    nd->left = nd->right = UINT32_MAX;
    nd->begin = (uint32_t)begin;
    nd->end = (uint32_t)end;
    nd->axis = 0;
    nd->split = 0.0f;
    if (end - begin <= DFQ_KDTREE_LEAF)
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
    if (!(spread > 0.0f)) /* all points of the range coincide: keep them in one leaf */
        return id;
    size_t mid = begin + (end - begin) / 2;
    select_rank(t->perm, begin, end, mid, c, dim, axis);
    float split = c[(size_t)t->perm[mid] * dim + axis];
    uint32_t left = build_node(t, c, dim, begin, mid);
    uint32_t right = build_node(t, c, dim, mid, end);
    nd = &t->nodes[id];
    nd->axis = (uint32_t)axis;
    nd->split = split;
    nd->left = left;
    nd->right = right;
    return id;
}

int dfq_kdtree_reserve(dfq_kdtree *t, size_t k)
{
    t->nodes = dfq_alloc(2 * k * sizeof *t->nodes);
    t->perm = dfq_alloc(k * sizeof *t->perm);
    t->count = 0;
    t->points = k;
    if (!t->nodes || !t->perm) {
        dfq_kdtree_free(t);
        return DFQ_ERR_NOMEM;
    }
    return DFQ_OK;
}

void dfq_kdtree_build(dfq_kdtree *t, const float *points, size_t k, size_t dim)
{
    for (size_t i = 0; i < k; i++)
        t->perm[i] = (uint32_t)i;
    t->count = 0;
    build_node(t, points, dim, 0, k);
}

static void search(const dfq_kdtree *t, uint32_t id, const float *c, size_t dim,
                      const float *z, double *best_d2, uint32_t *best)
{
    const dfq_kdtree_node *nd = &t->nodes[id];
    if (nd->left == UINT32_MAX) {
        for (size_t k = nd->begin; k < nd->end; k++) {
            uint32_t i = t->perm[k];
            double d2 = dfq_kdtree_dist2(c + (size_t)i * dim, z, dim);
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
    search(t, near, c, dim, z, best_d2, best);
    if (diff * diff <= *best_d2) /* <=: an equally near point with a lower index counts */
        search(t, far, c, dim, z, best_d2, best);
}

size_t dfq_kdtree_nearest(const dfq_kdtree *t, const float *points, size_t dim, const float *z)
{
    double best_d2 = INFINITY;
    uint32_t best = UINT32_MAX;
    search(t, 0, points, dim, z, &best_d2, &best);
    return best;
}

int dfq_kdtree_clone(dfq_kdtree *dst, const dfq_kdtree *src)
{
    memset(dst, 0, sizeof *dst);
    if (!src->nodes)
        return DFQ_OK;
    dst->nodes = dfq_alloc(src->count * sizeof *dst->nodes);
    dst->perm = dfq_alloc(src->points * sizeof *dst->perm);
    if (!dst->nodes || !dst->perm) {
        dfq_kdtree_free(dst);
        return DFQ_ERR_NOMEM;
    }
    memcpy(dst->nodes, src->nodes, src->count * sizeof *dst->nodes);
    memcpy(dst->perm, src->perm, src->points * sizeof *dst->perm);
    dst->count = src->count;
    dst->points = src->points;
    return DFQ_OK;
}
