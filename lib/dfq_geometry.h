/* dfq_geometry.h: the geometry of the DFQ loop's approximator (dfq_loop.h): fitted to the
 * points of a feature space when it is new, and, with dfq_loop_config.refit_growth, refitted
 * to the points of the same feature space within a generation as the data grow.
 *
 * The geometry of points [n][d] (dfq_geometry_fit), by the configured kind:
 * - regular grid: grid_cells cells per dimension over the points' bounding box widened by
 *   grid_margin of its extent on each side (an extent below 1e-6 counts as 1e-6);
 * - irregular grid: min(irregular_centres, n) k-means centres (dfq_kmeans with its default
 *   configuration and the caller's rng), or with a warm approximator (an irregular grid of
 *   the same dimension) the warm start dfq_kmeans_refine from its centres with at most
 *   DFQ_GEOMETRY_REFIT_ITERATIONS Lloyd steps (the missing centres, if it has fewer than
 *   wanted, seeded by k-means++; if it has more, its first min(irregular_centres, n) ones);
 * - kernel averager: bandwidth kernel_bandwidth times the box's largest extent.
 * The regular grid and the kernel take no warm start: their refit is the box of the points.
 */
#ifndef DFQ_GEOMETRY_H
#define DFQ_GEOMETRY_H

#include <stddef.h>

#include "dfq_approx.h"
#include "dfq_loop.h"
#include "dfq_rng.h"

#define DFQ_GEOMETRY_REFIT_ITERATIONS 25 /* Lloyd steps of a warm-started refit */

/* The approximator of cfg->approximator fitted to points [n][d] (n >= 1), as above. warm may
 * be NULL. Parameters 0, no hits, the unhit rule DFQ_UNHIT_NEAREST. 0 or a DFQ_ERR_*. */
int dfq_geometry_fit(const dfq_loop_config *cfg, const float *points, size_t n, size_t d, dfq_rng *rng,
                     const dfq_approx *warm, dfq_approx **out);

/* 1 if a refit is due: growth >= 1 and observations > growth x fitted_at (growth 0: never). */
int dfq_geometry_refit_due(double growth, size_t observations, size_t fitted_at);

/* The random numbers of a refit in generation `generation` at `observations` observations
 * (the k-means sample and seeding): dfq_rng_split of a generator seeded seed ^ "refi" by the
 * stream (generation << 40) + observations, so a run is reproducible from its seed. */
void dfq_geometry_refit_rng(uint64_t seed, int generation, size_t observations, dfq_rng *rng);

#endif
