/* dfq_approx.h: Q-function approximators that are averagers in Gordon's sense (the paper's
 * section III-C, "When using an averager [8] or kernel-based approximator [7] ..."), so that
 * Fitted Q-Iteration on them converges to a unique fixed point.
 *
 * A dfq_approx is a Q-function Q(z, a) over a d-dimensional feature space and A actions:
 *
 *     Q(z, a) = sum_k w_k(z, a) theta[k],   w_k >= 0,  sum_k w_k = 1,
 *
 * with parameters theta[] and weights fixed once the approximator is bound to a set of
 * transitions (dfq_approx_bind). Fitting sets every parameter to the plain mean of the
 * targets of the transitions bound to it (dfq_approx_fit), so every value is a convex
 * combination of targets: the fit is a non-expansion in the max norm, and the FQI operator
 * r + gamma max_a' Q(z', a') followed by the fit is a gamma-contraction.
 *
 * Three kinds:
 *
 * - Regular grid (DFQ_APPROX_GRID): cells[i] equal cells per dimension over [lo_i, hi_i);
 *   piecewise constant, one parameter per (cell, action); parameter index
 *   cell * A + a, cell = sum_i c_i * stride_i with dimension 0 fastest. Cell coordinate
 *   c_i = floor((z_i - lo_i) * cells[i] / (hi_i - lo_i)) computed in double; points
 *   outside the bounds belong to the nearest border cell (clamped). The paper uses 20x20
 *   (section VI) and 500x500 (section IV-C).
 * - Irregular grid (DFQ_APPROX_IRREGULAR): the Voronoi cells of k centres, found by k-means
 *   clustering of feature points (dfq_kmeans.h). A point belongs to its nearest centre
 *   (Euclidean, ties to the lowest index; found with a k-d tree, dfq_kdtree.h); piecewise
 *   constant, parameter index centre * A + a. The cells follow the data: dense clusters of the
 *   learned feature space get their own cell, empty space none.
 * - Kernel-based averager (DFQ_APPROX_KERNEL), Ormoneit & Sen's kernel-based RL: binding
 *   makes every bound transition t a support point (z_t, a_t) with its own parameter
 *   theta[t] = its target, and
 *       Q(z, a) = sum_{t: a_t = a} phi(|z - z_t|) theta[t] / sum_{t: a_t = a} phi(|z - z_t|),
 *   phi(d) = exp(-d^2 / (2 b^2)), bandwidth b. For speed the sum runs over the support
 *   points of action a within cutoff * b of z, and of those only the max_neighbours nearest
 *   (ties to the lowest index); if none lies within the cutoff, the single nearest support
 *   point of action a carries weight 1. Weights are still non-negative and normalised, so
 *   this is still an averager.
 *
 * Parameters no transition informs, two rules (dfq_approx_set_unhit; the rule travels with
 * the serialised Q-function):
 * - DFQ_UNHIT_ZERO, the paper's: a cell that no bound transition with action a hit keeps, for
 *   action a, Q_0 = 0 (section III-C: "starting with Q_0(z, a) = 0"). With rewards of -1 per
 *   step that is optimistic: the greedy policy tries an action it has not tried in a cell, and
 *   every bootstrap into such a cell sees value 0, which draws exploration to what is unknown
 *   until the data fills it. On noisy codes fresh noise keeps landing in cells with untried
 *   actions and the greedy policy chases them, so the DFQ loop's default is the other rule
 *   (the measurements behind the choice: docs/daemons.md, "Measured").
 * - DFQ_UNHIT_NEAREST (the default, and the rule of Q-functions serialised before the rule
 *   was stored):
 *   a grid cell or irregular cell that no bound transition with action a hit takes, for
 *   action a, the parameter of the nearest cell that was hit with action a: for the regular
 *   grid "nearest" counts face-adjacent cell steps (multi-source breadth-first search over
 *   the grid), for the irregular grid it is the Euclidean distance between centres; ties go
 *   to the lowest cell index: a feature point the data never reached is taken to be like its
 *   closest explored neighbour. The lookup is a fixed weight-1 average, so FQI converges
 *   under either rule.
 *   dfq_approx_fill() writes these values into theta[] so the table is self-contained;
 *   hits[] keeps the counts, so plots can still draw never-hit cells black (the paper's
 *   Fig. 12).
 * - An action that no bound transition took at all is "uninformed": Q(z, a) = 0 (the
 *   paper's initial Q_0) for it everywhere, and the greedy policy, the state value and
 *   every FQI bootstrap ignore it (they maximise over informed actions only).
 *
 * Objects are not thread-safe for writing; every const function may be called from many
 * threads at once on the same object (no hidden scratch state).
 */
#ifndef DFQ_APPROX_H
#define DFQ_APPROX_H

#include <stddef.h>
#include <stdint.h>

typedef enum dfq_approx_kind {
    DFQ_APPROX_GRID = 1,
    DFQ_APPROX_IRREGULAR = 2,
    DFQ_APPROX_KERNEL = 3
} dfq_approx_kind;

#define DFQ_APPROX_MAX_DIM 64            /* largest feature dimension */
#define DFQ_APPROX_MAX_ACTIONS 255       /* actions are stored as bytes */
#define DFQ_APPROX_MAX_NEIGHBOURS 256    /* largest kernel max_neighbours */
#define DFQ_APPROX_DEFAULT_CUTOFF 3.0    /* kernel support radius, in bandwidths */
#define DFQ_APPROX_DEFAULT_NEIGHBOURS 16 /* kernel max_neighbours */

typedef struct dfq_approx dfq_approx;

/* A regular grid of cells[0] x ... x cells[dim-1] cells over [lo_i, hi_i) (lo_i < hi_i,
 * finite) for `actions` actions. dim in 1..DFQ_APPROX_MAX_DIM, actions in
 * 1..DFQ_APPROX_MAX_ACTIONS, every cells[i] >= 1, cells * actions < 2^32.
 * All parameters start at 0 with no hits. */
int dfq_approx_create_grid(dfq_approx **out, size_t dim, size_t actions, const size_t *cells,
                           const float *lo, const float *hi);

/* An irregular grid: the Voronoi cells of centres[k x dim] (row-major, finite), k >= 1,
 * k * actions < 2^32. The centres are copied. */
int dfq_approx_create_irregular(dfq_approx **out, size_t dim, size_t actions, size_t k,
                                const float *centres);

/* A kernel-based averager with Gaussian bandwidth b > 0, support radius cutoff * b
 * (cutoff > 0; DFQ_APPROX_DEFAULT_CUTOFF), and at most max_neighbours
 * (1..DFQ_APPROX_MAX_NEIGHBOURS; DFQ_APPROX_DEFAULT_NEIGHBOURS) support points per value.
 * It has no support points (every action uninformed) until dfq_approx_bind. */
int dfq_approx_create_kernel(dfq_approx **out, size_t dim, size_t actions, double bandwidth,
                             double cutoff, size_t max_neighbours);

/* An independent copy (structure, binding, parameters, hits). */
int dfq_approx_clone(dfq_approx **out, const dfq_approx *q);

void dfq_approx_destroy(dfq_approx *q);

/* What unhit parameters of a grid or irregular grid hold (see above); the kernel averager
 * has no unhit parameters and ignores it. */
typedef enum dfq_approx_unhit {
    DFQ_UNHIT_NEAREST = 0, /* the nearest hit cell's value for the same action */
    DFQ_UNHIT_ZERO = 1     /* Q_0 = 0, the paper's initial approximation */
} dfq_approx_unhit;

/* Sets the rule (new approximators: DFQ_UNHIT_NEAREST) and rewrites the unhit parameters by
 * it (dfq_approx_fill). DFQ_ERR_INVALID for an unknown rule; DFQ_ERR_NOMEM. */
int dfq_approx_set_unhit(dfq_approx *q, dfq_approx_unhit rule);
dfq_approx_unhit dfq_approx_get_unhit(const dfq_approx *q);
/* The rule named "nearest" or "zero", or -1. */
int dfq_approx_unhit_parse(const char *text);

/* ---- structure ---- */
dfq_approx_kind dfq_approx_get_kind(const dfq_approx *q);
size_t dfq_approx_dim(const dfq_approx *q);
size_t dfq_approx_actions(const dfq_approx *q);
/* Number of parameters: cells * actions (grids), support points (kernel). */
size_t dfq_approx_params(const dfq_approx *q);
/* Grid and irregular grid: number of cells; kernel: number of support points. */
size_t dfq_approx_regions(const dfq_approx *q);
/* Irregular grid: its centres [regions x dim]; NULL for the other kinds. */
const float *dfq_approx_centres(const dfq_approx *q);
/* The parameter table theta[params] and its hit counts hits[params] (transitions averaged
 * into each parameter at the last bind). Writable theta is for dfq_fqi and tests; after
 * writing hit parameters by hand, call dfq_approx_fill. */
const double *dfq_approx_theta(const dfq_approx *q);
double *dfq_approx_theta_mut(dfq_approx *q);
const uint32_t *dfq_approx_hits(const dfq_approx *q);
/* The action a parameter belongs to. */
size_t dfq_approx_param_action(const dfq_approx *q, size_t param);
/* 1 if some bound transition took action a. */
int dfq_approx_action_informed(const dfq_approx *q, size_t action);

/* ---- binding and fitting (used by dfq_fqi; also usable by hand) ---- */

/* Binds the approximator to n transitions with start features z[n x dim] and actions
 * action[n] (< actions): recounts hits, recomputes the rule for unhit parameters, and writes
 * group[n], the parameter each transition's target is averaged into. A kernel averager
 * takes the n points as its support (its parameters are reset to 0 when n changes); grids
 * keep theta. On failure the approximator is unchanged. */
int dfq_approx_bind(dfq_approx *q, const float *z, const uint8_t *action, size_t n,
                    uint32_t *group);
/* Fit: theta[p] = mean of targets[t] over the t with group[t] == p, for every parameter
 * with hits, then dfq_approx_fill. group, targets: n (as written by dfq_approx_bind). */
int dfq_approx_fit(dfq_approx *q, const uint32_t *group, const double *targets, size_t n);
/* Writes every unhit parameter by the rule: the value of the hit parameter it is assigned
 * (DFQ_UNHIT_NEAREST) or 0 (DFQ_UNHIT_ZERO); 0 for uninformed actions either way. */
void dfq_approx_fill(dfq_approx *q);
/* Sets every parameter to 0 (the paper's Q_0), keeping the binding. */
void dfq_approx_reset(dfq_approx *q);

/* ---- evaluation ---- */

/* Largest number of weights dfq_approx_weights can return (1 for grids). */
size_t dfq_approx_max_weights(const dfq_approx *q);
/* The weights of Q(z, a): writes m <= dfq_approx_max_weights entries idx[m] (parameter
 * indices: hit ones, or under DFQ_UNHIT_ZERO an unhit one, which holds 0) and w[m]
 * (non-negative, summing to 1) and returns m; 0 if action
 * a is uninformed; DFQ_ERR_INVALID if a >= actions. */
int dfq_approx_weights(const dfq_approx *q, const float *z, size_t a, uint32_t *idx,
                       double *w);
/* A region key: two points with the same key have the same weights for every action
 * (grid: cell index; irregular: centre index). -1 for the kernel averager. */
int64_t dfq_approx_region(const dfq_approx *q, const float *z);
/* All action values at z: qvalues[actions]; informed[actions] (may be NULL) gets 1 for
 * informed actions, 0 for uninformed ones (whose value is 0). Returns the number of
 * informed actions. */
int dfq_approx_eval(const dfq_approx *q, const float *z, double *qvalues, uint8_t *informed);
/* Number of bound transitions behind the value at z, over all actions: grids sum the hits
 * of z's cell; the kernel averager counts support points within the cutoff radius. A plot
 * draws points with support 0 as "never hit". */
size_t dfq_approx_support(const dfq_approx *q, const float *z);

/* ---- serialisation: the Q-function as bytes (it travels inside model files/messages) ----
 *
 * Layout, all little-endian, floats as IEEE 754 binary32/binary64:
 *   0  u8[4]  magic "DFQA"
 *   4  u32    format version (1)
 *   8  u64    total size in bytes, CRC included
 *  16  u32    kind, u32 dim, u32 actions, u32 unhit rule (dfq_approx_unhit: 0 or 1; 0 in
 *             files written before the rule existed)
 *  32  kind-specific structure:
 *        grid:      u32 cells[dim], f32 lo[dim], f32 hi[dim]
 *        irregular: u64 k, f32 centres[k * dim]
 *        kernel:    f64 bandwidth, f64 cutoff, u32 max_neighbours, u32 reserved (0),
 *                   u64 n, f32 support[n * dim], u8 support_action[n]
 *      f64 theta[params], u32 hits[params]
 *  end-4 u32  CRC-32 (dfq_crc32) of every byte before it
 */
#define DFQ_APPROX_FORMAT_VERSION 1u

/* Bytes that dfq_approx_serialize writes for q. */
size_t dfq_approx_serialized_size(const dfq_approx *q);
/* Writes q into buf[cap]; *written (may be NULL) gets the size. DFQ_ERR_SIZE if cap is too
 * small (nothing written). */
int dfq_approx_serialize(const dfq_approx *q, void *buf, size_t cap, size_t *written);
/* Reads an approximator from buf[len] (len may exceed the encoded size; *consumed, may be
 * NULL, gets the bytes used). Checks magic, version, size and CRC, then every field, and
 * allocates nothing that the bytes cannot back. The values of unhit parameters are derived
 * data: the loader recomputes them by the fill rule (for bytes written by
 * dfq_approx_serialize this changes nothing, so round trips are byte-exact). Errors:
 * DFQ_ERR_TRUNCATED, DFQ_ERR_BAD_MAGIC, DFQ_ERR_VERSION, DFQ_ERR_CHECKSUM,
 * DFQ_ERR_MALFORMED, DFQ_ERR_NOMEM; on error *out is NULL and nothing is allocated. */
int dfq_approx_deserialize(dfq_approx **out, const void *buf, size_t len, size_t *consumed);

#endif
