/* dfq_kdtree.h: a k-d tree over a set of points for the exact nearest point (Euclidean, ties
 * to the lowest index) in O(log k) typical instead of O(k), and the two point helpers its
 * users share (squared distance, finiteness). The irregular grid (dfq_approx) and k-means
 * (dfq_kmeans) find nearest centres with it.
 *
 * The tree does not own the points: it holds indices into a points[k x dim] array
 * (row-major) that the caller keeps, unchanged, for as long as it queries the tree, and
 * passes again to every query. Leaves hold up to DFQ_KDTREE_LEAF points; an internal node
 * splits its range at the median along the axis of largest spread, so every point of the
 * left child has coordinate <= split and every one of the right child >= split. A range
 * whose points all coincide stays one leaf.
 *
 * A tree is a plain structure: zero it (or dfq_kdtree_reserve it) before use, release it
 * with dfq_kdtree_free. Queries are const and may run on many threads at once.
 */
#ifndef DFQ_KDTREE_H
#define DFQ_KDTREE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define DFQ_KDTREE_LEAF 8 /* most points in a leaf */

typedef struct dfq_kdtree_node {
    uint32_t left, right; /* children; UINT32_MAX for a leaf */
    uint32_t begin, end;  /* the node's range in perm */
    uint32_t axis;
    float split;
} dfq_kdtree_node;

typedef struct dfq_kdtree {
    dfq_kdtree_node *nodes; /* at most 2 * points nodes */
    uint32_t *perm;         /* points: point indices, grouped by node */
    size_t count;           /* nodes in use */
    size_t points;          /* points the tree has room for */
} dfq_kdtree;

/* Room for a tree of k points (k >= 1, k <= UINT32_MAX); the tree is empty until
 * dfq_kdtree_build. DFQ_ERR_NOMEM leaves *t zeroed. */
int dfq_kdtree_reserve(dfq_kdtree *t, size_t k);
/* (Re)builds the tree over points[k x dim] (k as reserved, finite coordinates). */
void dfq_kdtree_build(dfq_kdtree *t, const float *points, size_t k, size_t dim);
/* The index of the point nearest z[dim] (ties to the lowest index): the answer of a linear
 * scan with dfq_kdtree_dist2. points: the array the tree was built over. */
size_t dfq_kdtree_nearest(const dfq_kdtree *t, const float *points, size_t dim, const float *z);
/* An independent copy of src's built nodes into *dst (a zeroed dfq_kdtree when src holds
 * nothing). DFQ_ERR_NOMEM leaves *dst zeroed. */
int dfq_kdtree_clone(dfq_kdtree *dst, const dfq_kdtree *src);
/* Releases the tree's memory and zeroes it; a zeroed tree is fine. */
void dfq_kdtree_free(dfq_kdtree *t);

/* a, b: dim. Squared Euclidean distance, accumulated in double in index order. */
static inline double dfq_kdtree_dist2(const float *a, const float *b, size_t dim)
{
    double s = 0.0;
    for (size_t i = 0; i < dim; i++) {
        double d = (double)a[i] - (double)b[i];
        s += d * d;
    }
    return s;
}

/* 1 if every v[i] (n of them) is finite. */
static inline int dfq_kdtree_finite(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

#endif
