/* dfq_geometry.c: the DFQ loop's approximator geometry, fitted or refitted to a feature
 * space's points (dfq_geometry.h). */
#include "dfq_geometry.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_kmeans.h"

/* The irregular grid of k-means centres of points [n][d]; from warm's centres if given. */
static int irregular_from(const dfq_loop_config *cfg, const float *points, size_t n, size_t d, dfq_rng *rng,
                          const dfq_approx *warm, dfq_approx **out)
{
    size_t k = cfg->irregular_centres < n ? cfg->irregular_centres : n;
    float *centres = dfq_alloc(k * d * sizeof *centres);
    if (!centres)
        return DFQ_ERR_NOMEM;
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, k);
    int rc;
    if (warm) {
        size_t given = dfq_approx_regions(warm) < k ? dfq_approx_regions(warm) : k;
        memcpy(centres, dfq_approx_centres(warm), given * d * sizeof *centres);
        kc.iterations = DFQ_GEOMETRY_REFIT_ITERATIONS;
        rc = dfq_kmeans_refine(points, n, d, &kc, rng, given, centres, NULL);
    } else
        rc = dfq_kmeans(points, n, d, &kc, rng, centres, NULL);
    if (!rc)
        rc = dfq_approx_create_irregular(out, d, cfg->actions, k, centres);
    dfq_free(centres);
    return rc;
}

int dfq_geometry_fit(const dfq_loop_config *cfg, const float *points, size_t n, size_t d, dfq_rng *rng,
                     const dfq_approx *warm, dfq_approx **out)
{
    if (warm && (dfq_approx_get_kind(warm) != DFQ_APPROX_IRREGULAR || dfq_approx_dim(warm) != d))
        warm = NULL; /* nothing to start from: a grid's or a kernel's refit is its box */
    if (cfg->approximator == DFQ_APPROX_IRREGULAR)
        return irregular_from(cfg, points, n, d, rng, warm, out);
    float lo[DFQ_APPROX_MAX_DIM], hi[DFQ_APPROX_MAX_DIM];
    for (size_t i = 0; i < d; i++) {
        lo[i] = INFINITY;
        hi[i] = -INFINITY;
    }
    for (size_t k = 0; k < n; k++)
        for (size_t i = 0; i < d; i++) {
            float v = points[k * d + i];
            lo[i] = v < lo[i] ? v : lo[i];
            hi[i] = v > hi[i] ? v : hi[i];
        }
    float extent = 0.0f;
    for (size_t i = 0; i < d; i++) {
        float w = hi[i] - lo[i];
        if (!(w > 1e-6f))
            w = 1e-6f;
        float m = (float)cfg->grid_margin * w;
        lo[i] -= m;
        hi[i] = lo[i] + w + 2.0f * m;
        extent = w > extent ? w : extent;
    }
    if (cfg->approximator == DFQ_APPROX_GRID) {
        size_t cells[DFQ_APPROX_MAX_DIM];
        for (size_t i = 0; i < d; i++)
            cells[i] = cfg->grid_cells;
        return dfq_approx_create_grid(out, d, cfg->actions, cells, lo, hi);
    }
    return dfq_approx_create_kernel(out, d, cfg->actions, cfg->kernel_bandwidth * (double)extent,
                                    DFQ_APPROX_DEFAULT_CUTOFF, DFQ_APPROX_DEFAULT_NEIGHBOURS);
}

int dfq_geometry_refit_due(double growth, size_t observations, size_t fitted_at)
{
    return growth >= 1.0 && (double)observations > growth * (double)fitted_at;
}

void dfq_geometry_refit_rng(uint64_t seed, int generation, size_t observations, dfq_rng *rng)
{
    dfq_rng base;
    dfq_rng_seed(&base, seed ^ 0x72656669u); /* "refi" */
    *rng = dfq_rng_split(&base, ((uint64_t)generation << 40) + (uint64_t)observations);
}
