/* dfq_featspace.c: robustness and topology figures of a feature space (dfq_featspace.h). */
#include "dfq_featspace.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

int dfq_featspace_grid_neighbours(const int *gx, const int *gy, size_t n, int *neighbours)
{
    if (!gx || !gy || !neighbours || n > 0x7fffffff)
        return DFQ_ERR_INVALID;
    for (size_t i = 0; i < n; i++) {
        int k = 0;
        for (size_t j = 0; j < n; j++) {
            int dx = abs(gx[i] - gx[j]), dy = abs(gy[i] - gy[j]);
            if (j != i && dx + dy == 0)
                return DFQ_ERR_INVALID; /* not distinct */
            if (dx + dy == 1)
                neighbours[4 * i + (size_t)k++] = (int)j;
        }
        for (; k < 4; k++)
            neighbours[4 * i + (size_t)k] = -1;
    }
    return DFQ_OK;
}

/* Kernel: codes [count][dim], position [count] -> centroids [n_positions][dim], counts. */
int dfq_featspace_centroids(const float *codes, size_t count, size_t dim, const int *position,
                            size_t n_positions, double *centroids, size_t *counts)
{
    if ((count && (!codes || !position)) || !centroids || dim == 0)
        return DFQ_ERR_INVALID;
    size_t *c = counts ? counts : dfq_calloc(n_positions ? n_positions : 1, sizeof *c);
    if (!c)
        return DFQ_ERR_NOMEM;
    for (size_t p = 0; p < n_positions; p++) {
        c[p] = 0;
        for (size_t j = 0; j < dim; j++)
            centroids[p * dim + j] = 0.0;
    }
    for (size_t i = 0; i < count; i++) {
        if (position[i] < 0 || (size_t)position[i] >= n_positions)
            continue;
        size_t p = (size_t)position[i];
        c[p]++;
        for (size_t j = 0; j < dim; j++)
            centroids[p * dim + j] += codes[i * dim + j];
    }
    for (size_t p = 0; p < n_positions; p++)
        for (size_t j = 0; j < dim; j++)
            centroids[p * dim + j] = c[p] ? centroids[p * dim + j] / (double)c[p] : NAN;
    if (c != counts)
        dfq_free(c);
    return DFQ_OK;
}

static double dist_fd(const float *z, const double *c, size_t dim)
{
    double s = 0.0;
    for (size_t j = 0; j < dim; j++) {
        double e = (double)z[j] - c[j];
        s += e * e;
    }
    return sqrt(s);
}

static double dist_dd(const double *a, const double *b, size_t dim)
{
    double s = 0.0;
    for (size_t j = 0; j < dim; j++) {
        double e = a[j] - b[j];
        s += e * e;
    }
    return sqrt(s);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int dfq_featspace_robustness_of(const float *codes, size_t count, size_t dim, const int *position,
                                size_t n_positions, const int *neighbours,
                                dfq_featspace_robustness *out)
{
    if (!codes || !position || !neighbours || !out || dim == 0 || n_positions == 0)
        return DFQ_ERR_INVALID;
    double *cen = dfq_alloc(n_positions * dim * sizeof *cen);
    double *ss = dfq_calloc(n_positions, sizeof *ss);     /* sum of squared radii */
    double *ratios = dfq_alloc(n_positions * sizeof *ratios);
    size_t *cnt = dfq_alloc(n_positions * sizeof *cnt);
    int rc = (!cen || !ss || !ratios || !cnt) ? DFQ_ERR_NOMEM : DFQ_OK;
    if (!rc)
        rc = dfq_featspace_centroids(codes, count, dim, position, n_positions, cen, cnt);
    if (!rc) {
        size_t counted_codes = 0, hits = 0;
        for (size_t i = 0; i < count; i++) {
            if (position[i] < 0 || (size_t)position[i] >= n_positions)
                continue;
            size_t p = (size_t)position[i];
            double r = dist_fd(codes + i * dim, cen + p * dim, dim);
            ss[p] += r * r;
            int has = 0, own = 1;
            for (int k = 0; k < 4; k++) {
                int q = neighbours[4 * p + (size_t)k];
                if (q < 0 || (size_t)q >= n_positions || !cnt[q])
                    continue;
                has = 1;
                if (dist_fd(codes + i * dim, cen + (size_t)q * dim, dim) <= r)
                    own = 0;
            }
            if (has && cnt[p] >= 2) {
                counted_codes++;
                hits += (size_t)own;
            }
        }
        size_t m = 0;
        double spread = 0.0, nd = 0.0;
        for (size_t p = 0; p < n_positions; p++) {
            if (cnt[p] < 2)
                continue;
            double d = 0.0;
            int k_used = 0;
            for (int k = 0; k < 4; k++) {
                int q = neighbours[4 * p + (size_t)k];
                if (q < 0 || (size_t)q >= n_positions || !cnt[q])
                    continue;
                d += dist_dd(cen + p * dim, cen + (size_t)q * dim, dim);
                k_used++;
            }
            if (!k_used)
                continue;
            d /= k_used;
            double s = sqrt(ss[p] / (double)cnt[p]);
            ratios[m++] = d > 0.0 ? s / d : INFINITY;
            spread += s;
            nd += d;
        }
        if (m == 0) {
            rc = DFQ_ERR_EMPTY;
        } else {
            qsort(ratios, m, sizeof *ratios, cmp_double);
            out->ratio = m % 2 ? ratios[m / 2] : 0.5 * (ratios[m / 2 - 1] + ratios[m / 2]);
            out->spread = spread / (double)m;
            out->neighbour_distance = nd / (double)m;
            out->identification = (double)hits / (double)counted_codes;
            out->positions = m;
        }
    }
    dfq_free(cen);
    dfq_free(ss);
    dfq_free(ratios);
    dfq_free(cnt);
    return rc;
}

typedef struct keyed {
    double value;
    uint32_t index;
} keyed;

static int cmp_keyed(const void *a, const void *b)
{
    const keyed *x = a, *y = b;
    if (x->value != y->value)
        return x->value < y->value ? -1 : 1;
    return (x->index > y->index) - (x->index < y->index);
}

/* Average ranks (1-based) of v [m] into rank [m], using the scratch array k [m]. */
static void average_ranks(const double *v, size_t m, keyed *k, double *rank)
{
    for (size_t i = 0; i < m; i++)
        k[i] = (keyed){v[i], (uint32_t)i};
    qsort(k, m, sizeof *k, cmp_keyed);
    for (size_t i = 0; i < m;) {
        size_t j = i + 1;
        while (j < m && k[j].value == k[i].value)
            j++;
        double r = 0.5 * (double)(i + 1 + j); /* mean of ranks i+1 .. j */
        for (size_t t = i; t < j; t++)
            rank[k[t].index] = r;
        i = j;
    }
}

int dfq_featspace_topology_of(const double *codes, size_t n, size_t dim, const double *states,
                              const int *neighbours, dfq_featspace_topology *out)
{
    if (!codes || !states || !neighbours || !out || dim == 0 || n > 65536)
        return DFQ_ERR_INVALID;
    if (n < 3)
        return DFQ_ERR_EMPTY;
    size_t pairs = n * (n - 1) / 2;
    double *dw = dfq_alloc(pairs * sizeof *dw), *df = dfq_alloc(pairs * sizeof *df);
    double *rw = dfq_alloc(pairs * sizeof *rw), *rf = dfq_alloc(pairs * sizeof *rf);
    keyed *scratch = dfq_alloc(pairs * sizeof *scratch);
    double *row = dfq_alloc(n * sizeof *row);
    int rc = (!dw || !df || !rw || !rf || !scratch || !row) ? DFQ_ERR_NOMEM : DFQ_OK;
    if (!rc) {
        size_t t = 0;
        for (size_t i = 0; i < n; i++)
            for (size_t j = i + 1; j < n; j++, t++) {
                dw[t] = dist_dd(states + 2 * i, states + 2 * j, 2);
                df[t] = dist_dd(codes + i * dim, codes + j * dim, dim);
            }
        /* k-NN preservation: for p, the n_p nearest others in feature space. */
        double pres = 0.0, chance = 0.0;
        size_t counted = 0;
        for (size_t p = 0; p < n; p++) {
            int np = 0;
            for (int k = 0; k < 4; k++)
                np += neighbours[4 * p + (size_t)k] >= 0;
            if (!np)
                continue;
            for (size_t q = 0; q < n; q++)
                row[q] = q == p ? INFINITY : dist_dd(codes + p * dim, codes + q * dim, dim);
            int hit = 0;
            for (int k = 0; k < 4; k++) {
                int q = neighbours[4 * p + (size_t)k];
                if (q < 0 || (size_t)q >= n)
                    continue;
                /* q is among the np nearest when fewer than np others are strictly nearer
                 * (ties at the boundary count for q). */
                size_t nearer = 0;
                for (size_t r = 0; r < n; r++)
                    nearer += row[r] < row[q];
                hit += nearer < (size_t)np;
            }
            pres += (double)hit / np;
            chance += (double)np / (double)(n - 1);
            counted++;
        }
        if (!counted) {
            rc = DFQ_ERR_EMPTY;
        } else {
            average_ranks(dw, pairs, scratch, rw);
            average_ranks(df, pairs, scratch, rf);
            double mean = 0.5 * (double)(pairs + 1); /* mean of ranks 1 .. pairs either way */
            double sab = 0.0, saa = 0.0, sbb = 0.0;
            for (size_t i = 0; i < pairs; i++) {
                double a = rw[i] - mean, b = rf[i] - mean;
                sab += a * b;
                saa += a * a;
                sbb += b * b;
            }
            out->knn_preservation = pres / (double)counted;
            out->chance = chance / (double)counted;
            out->rank_correlation = saa > 0.0 && sbb > 0.0 ? sab / sqrt(saa * sbb) : 0.0;
            out->positions = counted;
        }
    }
    dfq_free(dw);
    dfq_free(df);
    dfq_free(rw);
    dfq_free(rf);
    dfq_free(scratch);
    dfq_free(row);
    return rc;
}
