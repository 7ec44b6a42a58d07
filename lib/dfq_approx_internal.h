/* dfq_approx_internal.h: the representation of a dfq_approx, shared by the files of the
 * approximator module only (dfq_approx.c: grids, binding, fitting, evaluation;
 * dfq_approx_kernel.c: the kernel averager; dfq_approx_serial.c: the byte format). Not a
 * public header (not installed); nothing outside these three files includes it.
 *
 * - Grids keep src[params]: for each (cell, action) parameter the hit parameter its value
 *   is read from (itself when hit; DFQ_APPROX_NO_SRC when the action is uninformed).
 *   Evaluating a grid is one cell lookup plus src; the weights are {src: 1}.
 * - The kernel averager keeps its support points in a uniform bucket grid per action
 *   (items sorted by (action, bucket)).
 */
#ifndef DFQ_APPROX_INTERNAL_H
#define DFQ_APPROX_INTERNAL_H

#include "dfq_approx.h"
#include "dfq_kdtree.h"

#define DFQ_APPROX_NO_SRC UINT32_MAX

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
    float *centres;  /* regions x dim */
    dfq_kdtree tree; /* over centres */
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

/* ---- dfq_approx.c ---- */
/* DFQ_ERR_INVALID unless dim in 1..DFQ_APPROX_MAX_DIM and actions in
 * 1..DFQ_APPROX_MAX_ACTIONS. */
int dfq_approx_check_dims(size_t dim, size_t actions);
/* A zeroed approximator of a kind, or NULL (out of memory). */
dfq_approx *dfq_approx_new(dfq_approx_kind kind, size_t dim, size_t actions);
/* Allocates theta, hits (and src for grids) for q->params parameters, all zero; src all
 * DFQ_APPROX_NO_SRC (nothing informed yet). */
int dfq_approx_alloc_params(dfq_approx *q, int with_src);
/* Recomputes informed[] and src[] of a grid or irregular grid from hits[] (the fill rule). */
int dfq_approx_refresh_cells(dfq_approx *q, const uint32_t *hits, uint8_t *informed,
                             uint32_t *src);

/* ---- dfq_approx_kernel.c ---- */
/* Binds a kernel averager to n transitions (dfq_approx_bind, arguments checked). */
int dfq_approx_kernel_bind(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
                           uint32_t *group);
/* Kernel weights of Q(z, a) into idx[m], w[m] (m <= max_neighbours); returns m, 0 when a
 * has no support point. */
size_t dfq_approx_kernel_weights(const dfq_approx *q, const float *z, size_t a, uint32_t *idx,
                                 double *w);
/* Support points of every action within the cutoff radius of z. */
size_t dfq_approx_kernel_support(const dfq_approx *q, const float *z);

#endif
