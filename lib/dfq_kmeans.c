/* dfq_kmeans.c: the k-means clustering of dfq_kmeans.h (greedy k-means++ seeding, Lloyd's
 * iterations with nearest centres from a k-d tree, best of several restarts; or one warm run
 * from given centres). */
#include "dfq_kmeans.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_kdtree.h"

/* points: n x dim, sel: the m clustered indices (NULL: 0..m-1). */
static const float *point_at(const float *points, const size_t *sel, size_t i, size_t dim)
{
    return points + (sel ? sel[i] : i) * dim;
}

void dfq_kmeans_config_default(dfq_kmeans_config *cfg, size_t k)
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
    dfq_kdtree tree; /* over the current centres */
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

/* Greedy k-means++ seeding of centres given..k-1 [k x dim], w->d2 holding each point's
 * squared distance to its nearest of the given centres 0..given-1: draw `trials` candidates
 * by D^2 sampling and keep the one that lowers the potential sum_i d2[i] most (ties: the
 * first drawn). */
static void seed_centres(kmeans_work *w, dfq_rng *rng, float *centres, size_t given)
{
    const size_t m = w->m, dim = w->dim, k = w->k;
    size_t trials = 2 + (size_t)log((double)k);
    for (size_t c = given; c < k; c++) {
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
                double dd = dfq_kdtree_dist2(point_at(w->points, w->sel, i, dim), cand, dim);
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
            double dd = dfq_kdtree_dist2(point_at(w->points, w->sel, i, dim), cc, dim);
            if (dd < w->d2[i])
                w->d2[i] = dd;
        }
    }
}

/* At most w->iterations Lloyd steps from centres[k x dim]; returns the SSE. */
static double lloyd(kmeans_work *w, float *centres)
{
    const size_t m = w->m, dim = w->dim, k = w->k;
    for (size_t i = 0; i < m; i++)
        w->assign[i] = UINT32_MAX;
    for (size_t it = 0; it < w->iterations; it++) {
        size_t changed = 0;
        dfq_kdtree_build(&w->tree, centres, k, dim);
        for (size_t i = 0; i < m; i++) {
            const float *p = point_at(w->points, w->sel, i, dim);
            uint32_t c = (uint32_t)dfq_kdtree_nearest(&w->tree, centres, dim, p);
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
    dfq_kdtree_build(&w->tree, centres, k, dim);
    for (size_t i = 0; i < m; i++) {
        const float *p = point_at(w->points, w->sel, i, dim);
        size_t c = dfq_kdtree_nearest(&w->tree, centres, dim, p);
        sse += dfq_kdtree_dist2(p, centres + c * dim, dim);
    }
    return sse;
}

/* One k-means++ seeding and Lloyd run into centres[k x dim]; returns its SSE. */
static double kmeans_run(kmeans_work *w, dfq_rng *rng, float *centres)
{
    const size_t m = w->m, dim = w->dim;
    size_t first = (size_t)dfq_rng_below(rng, m);
    memcpy(centres, point_at(w->points, w->sel, first, dim), dim * sizeof *centres);
    for (size_t i = 0; i < m; i++)
        w->d2[i] = dfq_kdtree_dist2(point_at(w->points, w->sel, i, dim), centres, dim);
    seed_centres(w, rng, centres, 1);
    return lloyd(w, centres);
}

/* A warm run: the given centres, the rest seeded, then Lloyd (dfq_kmeans_refine). */
static double warm_run(kmeans_work *w, dfq_rng *rng, float *centres, size_t given)
{
    dfq_kdtree_build(&w->tree, centres, given, w->dim);
    for (size_t i = 0; i < w->m; i++) {
        const float *p = point_at(w->points, w->sel, i, w->dim);
        size_t c = dfq_kdtree_nearest(&w->tree, centres, w->dim, p);
        w->d2[i] = dfq_kdtree_dist2(p, centres + c * w->dim, w->dim);
    }
    seed_centres(w, rng, centres, given);
    return lloyd(w, centres);
}

/* dfq_kmeans (given 0) and dfq_kmeans_refine (given >= 1 centres, one warm run). */
static int kmeans(const float *points, size_t n, size_t dim, const dfq_kmeans_config *cfg, dfq_rng *rng,
                  float *centres, size_t given, double *sse)
{
    if (!points || !cfg || !rng || !centres || n < 1 || dim < 1 || dim > DFQ_KMEANS_MAX_DIM ||
        cfg->k < 1 || cfg->restarts < 1 || n > UINT32_MAX || given > cfg->k)
        return DFQ_ERR_INVALID;
    if (!dfq_kdtree_finite(points, n * dim) || !dfq_kdtree_finite(centres, given * dim))
        return DFQ_ERR_INVALID;
    const size_t k = cfg->k;
    size_t m = (cfg->sample > 0 && cfg->sample < n) ? cfg->sample : n;
    if (k > m)
        return DFQ_ERR_INVALID;
    kmeans_work w = {.points = points, .m = m, .dim = dim, .k = k, .iterations = cfg->iterations};
    size_t *sel = m < n ? dfq_alloc(n * sizeof *sel) : NULL;
    float *trial = cfg->restarts > 1 && !given ? dfq_alloc(k * dim * sizeof *trial) : NULL;
    w.d2 = dfq_alloc(m * sizeof *w.d2);
    w.sums = dfq_alloc(k * dim * sizeof *w.sums);
    w.counts = dfq_alloc(k * sizeof *w.counts);
    w.assign = dfq_alloc(m * sizeof *w.assign);
    int rc = DFQ_OK;
    int tree_rc = dfq_kdtree_reserve(&w.tree, k);
    if (!w.d2 || !w.sums || !w.counts || !w.assign || (m < n && !sel) ||
        (cfg->restarts > 1 && !given && !trial) || tree_rc < 0) {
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
    double best = given ? warm_run(&w, rng, centres, given) : kmeans_run(&w, rng, centres);
    for (size_t r = 1; r < cfg->restarts && !given; r++) {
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
    dfq_kdtree_free(&w.tree);
    return rc;
}

int dfq_kmeans(const float *points, size_t n, size_t dim, const dfq_kmeans_config *cfg,
               dfq_rng *rng, float *centres, double *sse)
{
    return kmeans(points, n, dim, cfg, rng, centres, 0, sse);
}

int dfq_kmeans_refine(const float *points, size_t n, size_t dim, const dfq_kmeans_config *cfg,
                      dfq_rng *rng, size_t given, float *centres, double *sse)
{
    if (given < 1)
        return DFQ_ERR_INVALID;
    return kmeans(points, n, dim, cfg, rng, centres, given, sse);
}
