/* dfq_fqi.h: Fitted Q-Iteration (Ernst, Geurts & Wehenkel 2005) on feature-space
 * transitions, Q-value transfer between feature spaces, and the policies derived from a
 * Q-function. The paper's section III-C step E (inner loop: FQI), III-D "Transfering
 * information", and the greedy / epsilon-greedy policies of step F.
 *
 * Transitions (z, a, r, z') live in a d-dimensional feature space (d = 2 by default: the
 * autoencoder's bottleneck). FQI iterates, from Q_0 = 0,
 *
 *     DP step:  q_t = r_t + gamma * max_a' Q_i(z'_t, a')   (q_t = r_t if t is terminal)
 *     fit:      Q_{i+1} = the averager of dfq_approx.h fitted to {(z_t, a_t; q_t)}
 *
 * until max |Q_{i+1} - Q_i| over the parameters is at most `tolerance`, or `max_iterations`
 * is reached. The max over a' runs over informed actions only (dfq_approx.h). A terminal
 * transition (z' is the goal: absorbing) does not bootstrap; a timeout (the episode was cut
 * after z', which is an ordinary state) does, so a 20-step cap never looks like a goal. A
 * transition with both flags set is terminal.
 *
 * Convergence: the averager makes the iteration a gamma-contraction, so for gamma < 1 it
 * reaches any tolerance; stopping at tolerance eps leaves the result within
 * eps * gamma / (1 - gamma) of the fixed point. With gamma = 1 it converges only when every
 * bootstrap chain of the data reaches a terminal transition; otherwise the values of cells
 * that never reach the goal fall by up to |r| per iteration, and dfq_fqi_iterate stops at
 * max_iterations with DFQ_ERR_NOT_CONVERGED (a clean, reported outcome; the Q-function is
 * left at the last iterate).
 *
 * Default discount gamma = 0.95 (DFQ_FQI_DEFAULT_GAMMA), because the grid-world task has
 * reward -1 per step and 20-step episodes whose timeouts bootstrap: (1) the greedy policy is
 * the shortest-path policy, as with gamma = 1, since V = -(1 - gamma^n) / (1 - gamma) falls
 * strictly with the number of steps n; (2) a cell from which the data never reaches the goal
 * converges to -1 / (1 - gamma) = -20, one full episode of -1 rewards, instead of diverging;
 * (3) from Q_0 = 0 the change of step i is at most gamma^(i-1) max |r|, so with |r| <= 1 the
 * iteration reaches the default tolerance 1e-6 within 271 steps, well under the default cap
 * of 1000.
 *
 * Speed: dfq_fqi_create compiles the transition set against the approximator once (the
 * encoder is fixed during FQI, so are all weights): transitions are grouped by the
 * parameter their target is averaged into, successors z' with identical weights (same grid
 * cell) are merged, and each iteration costs one pass over the merged successor rows:
 * O(parameters hit + distinct successors * A * weights) instead of O(transitions).
 */
#ifndef DFQ_FQI_H
#define DFQ_FQI_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_approx.h"
#include "dfq_rng.h"

#define DFQ_FQI_DEFAULT_DIM 2
#define DFQ_FQI_DEFAULT_GAMMA 0.95
#define DFQ_FQI_DEFAULT_TOLERANCE 1e-6
#define DFQ_FQI_DEFAULT_MAX_ITERATIONS 1000

/* Transition flags. */
#define DFQ_FQI_TERMINAL 1u /* z' is terminal (the goal): no bootstrapping */
#define DFQ_FQI_TIMEOUT 2u  /* the episode was cut after z': bootstrap through it */

/* A growable set of feature-space transitions; arrays are row-major and hold `count`
 * entries. Read the arrays directly; change them only through the functions below. */
typedef struct dfq_fqi_transitions {
    size_t dim;      /* feature dimension d >= 1 */
    size_t count;    /* transitions held */
    size_t capacity; /* transitions the arrays have room for */
    float *z;        /* count x dim: start features z_t */
    float *z_next;   /* count x dim: successor features z'_t */
    uint8_t *action; /* count: a_t */
    double *reward;  /* count: r_{t+1} */
    uint8_t *flags;  /* count: DFQ_FQI_TERMINAL | DFQ_FQI_TIMEOUT */
} dfq_fqi_transitions;

/* An empty set of dim-dimensional transitions (dim 0 selects DFQ_FQI_DEFAULT_DIM; at most
 * DFQ_APPROX_MAX_DIM) with room for capacity transitions (it grows as needed). */
int dfq_fqi_transitions_create(dfq_fqi_transitions **out, size_t dim, size_t capacity);
void dfq_fqi_transitions_destroy(dfq_fqi_transitions *set);
/* Appends (z[dim], action, reward, z_next[dim], flags). action in 0..254, reward and every
 * feature finite, flags only the two bits above; DFQ_ERR_INVALID otherwise. */
int dfq_fqi_transitions_add(dfq_fqi_transitions *set, const float *z, int action, double reward,
                            const float *z_next, unsigned flags);
/* Forgets every transition (keeps the memory). */
void dfq_fqi_transitions_clear(dfq_fqi_transitions *set);
/* The bounding box of every z and z' of the set: lo[dim], hi[dim]. A dimension whose
 * features are all equal is widened to [v - 0.5, v + 0.5], so the box always has lo < hi
 * and can be handed to dfq_approx_create_grid. DFQ_ERR_EMPTY for an empty set. */
int dfq_fqi_transitions_bounds(const dfq_fqi_transitions *set, float *lo, float *hi);

typedef struct dfq_fqi_config {
    double gamma;          /* discount in [0, 1] */
    double tolerance;      /* stop when max |Q_{i+1} - Q_i| <= tolerance (>= 0) */
    size_t max_iterations; /* cap on DP + fit steps (>= 1) */
} dfq_fqi_config;

/* gamma 0.95, tolerance 1e-6, max_iterations 1000. */
void dfq_fqi_config_default(dfq_fqi_config *cfg);

typedef struct dfq_fqi_stats {
    size_t iterations;   /* DP + fit steps performed by the last dfq_fqi_iterate */
    int converged;       /* 1 if the last step changed no parameter by more than tolerance */
    double residual;     /* max |Q_{i+1} - Q_i| of the last step */
    size_t transitions;  /* transitions compiled */
    size_t non_terminal; /* of which bootstrap */
    size_t params_hit;   /* parameters that some transition is averaged into */
    size_t successors;   /* distinct successor rows after merging */
    size_t nonzeros;     /* (parameter, successor) pairs: the work of one DP step */
} dfq_fqi_stats;

/* A transition set compiled against an approximator. */
typedef struct dfq_fqi dfq_fqi;

/* Binds q to set (dfq_approx_bind: a kernel averager takes the set's z as its support),
 * compiles the weights, and sets Q = Q_0 = 0. q must outlive the dfq_fqi and is the object
 * the iterations write; the set may be freed after this call. Errors: DFQ_ERR_EMPTY (no
 * transitions), DFQ_ERR_SIZE (dimensions differ), DFQ_ERR_INVALID (an action >= the
 * approximator's actions), DFQ_ERR_NOMEM. */
int dfq_fqi_create(dfq_fqi **out, dfq_approx *q, const dfq_fqi_transitions *set);
void dfq_fqi_destroy(dfq_fqi *f);
/* Q = Q_0 = 0. */
void dfq_fqi_reset(dfq_fqi *f);

/* Q-value transfer (section III-D): one DP update that reads the old Q-function at the
 * old successor features and writes the targets at the new start features,
 *     q_t = r_t + gamma * max_a' q_old(z'_old_t, a'),   Q = fit of {(z_new_t, a_t; q_t)},
 * giving the initial Q in the new feature space. old_set holds the same transitions as the
 * set f was compiled from, in the same order, encoded by the old encoder (its dimension
 * is q_old's, which may differ from the new one). Follow with dfq_fqi_iterate.
 * Errors: DFQ_ERR_SIZE (counts, dimensions or action counts differ), DFQ_ERR_INVALID (an
 * action differs, or a bad gamma), DFQ_ERR_NOMEM. */
int dfq_fqi_transfer(dfq_fqi *f, const dfq_approx *q_old, const dfq_fqi_transitions *old_set,
                     double gamma);

/* FQI from the current Q (Q_0 after create or reset, the transferred Q after
 * dfq_fqi_transfer) until convergence or the cap. Returns 0 when converged,
 * DFQ_ERR_NOT_CONVERGED at the cap (Q holds the last iterate), DFQ_ERR_INVALID for a bad
 * config. stats may be NULL. On return every unhit parameter is filled (dfq_approx_fill),
 * so q can be evaluated, serialised or cloned at once. */
int dfq_fqi_iterate(dfq_fqi *f, const dfq_fqi_config *cfg, dfq_fqi_stats *stats);

/* Create, iterate from Q_0, destroy: the whole of step E in one call. cfg NULL = default. */
int dfq_fqi_solve(dfq_approx *q, const dfq_fqi_transitions *set, const dfq_fqi_config *cfg,
                  dfq_fqi_stats *stats);

/* ---- policies ---- */

/* The greedy action at z: argmax over informed actions of Q(z, a), ties to the lowest
 * action index; *value (may be NULL) gets V(z) = that maximum. DFQ_ERR_EMPTY if no action
 * is informed (nothing fitted yet). */
int dfq_fqi_greedy(const dfq_approx *q, const float *z, double *value);
/* Epsilon-greedy: draws u = dfq_rng_uniform(rng); if u < epsilon (or no action is
 * informed: the initial random strategy pi_0) returns dfq_rng_below(rng, actions), else the
 * greedy action. epsilon in [0, 1]. Returns the action or DFQ_ERR_INVALID. */
int dfq_fqi_epsilon_greedy(const dfq_approx *q, const float *z, double epsilon, dfq_rng *rng);

/* The state-value function and the greedy action over a regular raster of feature points,
 * for plots: n[0] x ... x n[dim-1] points at the centres of the cells of the box [lo, hi]
 * (lo[i] <= hi[i]), point k_0 + n_0 * (k_1 + n_1 * (k_2 ...)) at
 * z_i = lo_i + (k_i + 0.5) * (hi_i - lo_i) / n_i (dimension 0 fastest: for an image, x along
 * a row). Outputs (each may be NULL, each one entry per point): values = V(z) (0 where no
 * action is informed), actions = greedy action (-1 where none), support =
 * dfq_approx_support (0 = never hit: draw black). */
int dfq_fqi_value_map(const dfq_approx *q, const float *lo, const float *hi, const size_t *n,
                      double *values, int *actions, size_t *support);

#endif
