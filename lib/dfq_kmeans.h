/* dfq_kmeans.h: k-means clustering of feature points, the centres of the irregular grid
 * (dfq_approx_create_irregular, the paper's section III-C averagers over a learned feature
 * space): greedy k-means++ seeding, Lloyd's iterations, best of several restarts; and a
 * warm start from given centres (the DFQ loop's refit within a generation).
 */
#ifndef DFQ_KMEANS_H
#define DFQ_KMEANS_H

#include <stddef.h>

#include "dfq_rng.h"

#define DFQ_KMEANS_MAX_DIM 64 /* largest point dimension (that of dfq_approx) */

typedef struct dfq_kmeans_config {
    size_t k;          /* centres, >= 1 and <= the number of clustered points */
    size_t iterations; /* Lloyd steps per run (default 100) */
    size_t restarts;   /* independent runs (>= 1, default 4); the lowest SSE wins */
    size_t sample;     /* if 0 < sample < n, cluster a uniform subset of this many points
                          (default 20000; 0 = all points) */
} dfq_kmeans_config;

/* k centres, 100 iterations, 4 restarts, a sample of at most 20000 points. */
void dfq_kmeans_config_default(dfq_kmeans_config *cfg, size_t k);

/* k-means clustering. points: n x dim (row-major, finite, dim 1..DFQ_KMEANS_MAX_DIM);
 * centres: k x dim output; *sse (may be NULL) gets the winning run's sum of squared
 * distances of the clustered points to their nearest centre. If 0 < sample < n, clusters a
 * uniformly drawn subset of `sample` points (without replacement; the same subset for every
 * restart), else all n. Each run: greedy k-means++ seeding (first centre uniform; for each
 * next one, 2 + floor(ln k) candidates drawn with probability proportional to the squared
 * distance to the nearest chosen centre, uniform if every distance is 0, and the candidate
 * that lowers the sum of those squared distances most is kept), then at most `iterations`
 * Lloyd steps (assign each point to its nearest centre, ties to the lowest index; move each
 * centre to the mean of its points, an empty cluster keeps its centre), stopping early when
 * no assignment changes. Of the `restarts` runs the one with the lowest SSE is returned
 * (ties: the earliest). Nearest centres come from a k-d tree (dfq_kdtree: exact, same
 * ties), so a Lloyd step costs about O(points * log k * dim); seeding costs
 * O(points * k * dim * log k). All randomness from rng. DFQ_ERR_INVALID for bad arguments
 * (non-finite points, k above the clustered points, ...), DFQ_ERR_NOMEM. */
int dfq_kmeans(const float *points, size_t n, size_t dim, const dfq_kmeans_config *cfg,
               dfq_rng *rng, float *centres, double *sse);

/* Warm-started k-means: one run (cfg->restarts is not used) from the `given` centres
 * centres[0 .. given-1] (1 <= given <= k, finite), e.g. a previous clustering of points that
 * have since grown. Centres given .. k-1 are seeded by the greedy k-means++ rule above against
 * the given ones (the D^2 distances to the nearest given centre), then at most `iterations`
 * Lloyd steps move all k, as in dfq_kmeans; the sample (cfg->sample) is drawn as there. With
 * given == k no seeding draws: only the sample uses rng. centres [k x dim] in and out. */
int dfq_kmeans_refine(const float *points, size_t n, size_t dim, const dfq_kmeans_config *cfg,
                      dfq_rng *rng, size_t given, float *centres, double *sse);

#endif
