/* dfq_tasknet.h: task nets on a learned feature space (paper §V-C, §V-E, §V-F).
 *
 * A task net is a small network of dense sigmoid layers trained with RProp on a supervised
 * task, either on fixed feature vectors or attached to an encoder: the combined net is the
 * encoder's layers followed by the task layers, with the encoder's parameters copied in.
 * "Fixed encoder" trains only the task layers (the encoder's codes are computed once, which
 * gives the same updates as first_trainable = encoder layers at a fraction of the cost);
 * "adapted" back-propagates the error through the whole encoder.
 *
 * The tasks of the paper, on the grid world (docs/world.md):
 *  - classification on a cols x rows tiling of the world: the outputs are trained on the
 *    coordinates of the tile's centre, and an output counts as correct when it is closer to
 *    the centre of the correct tile than to the centre of any other tile (§V-C);
 *  - regression on the optimal state value (minus the optimal number of steps of the cell);
 *    an output counts as correct when it is closer to the correct value than to any other
 *    possible value (0, -1, ..., -10), the same nearest-centre rule in one dimension (§V-F).
 * Outputs are sigmoid units, so targets are scaled linearly into [DFQ_TASKNET_LO,
 * DFQ_TASKNET_HI]: a coordinate c in [0, 6] becomes LO + (HI - LO) c / 6, a value v in
 * [-10, 0] becomes LO + (HI - LO) (-v) / 10.
 */
#ifndef DFQ_TASKNET_H
#define DFQ_TASKNET_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_net.h"
#include "dfq_train.h"

#define DFQ_TASKNET_LO 0.1f
#define DFQ_TASKNET_HI 0.9f
#define DFQ_TASKNET_MAX_HIDDEN 16 /* hidden layers of a task net */

/* A combined net: the layers of `encoder` (NULL: none, the task net reads n_inputs features
 * directly; otherwise n_inputs is ignored) followed by dense layers of hidden[0 .. n_hidden-1]
 * units and one of n_outputs units. The encoder's parameters are copied; the task layers get
 * random weights (dfq_net_init_random's rule) from seed. DFQ_ERR_INVALID, DFQ_ERR_TOPOLOGY,
 * DFQ_ERR_NOMEM; on failure *out is NULL. */
int dfq_tasknet_create(dfq_net **out, const dfq_net *encoder, size_t n_inputs, const int *hidden,
                       int n_hidden, size_t n_outputs, uint64_t seed);

typedef struct dfq_tasknet_config {
    dfq_rprop_config rprop;
    long epochs;
    int adapt;                   /* 0: encoder layers fixed; 1: the whole net is trained */
    int threads;                 /* 0: one per processor */
    size_t chunk;                /* 0: the engine's default */
    dfq_train_callback progress; /* may be NULL */
    void *user;
} dfq_tasknet_config;

/* iRprop- with its defaults, 2000 epochs, encoder fixed, all processors. */
void dfq_tasknet_config_default(dfq_tasknet_config *cfg);

/* Trains the combined net `net`, whose first encoder_layers layers are the encoder (0: a bare
 * task net), on inputs [count][inputs of net] towards targets [count][outputs of net].
 * final_error (may be NULL) gets the error per sample (sum of squares) after training.
 * DFQ_ERR_INVALID (also encoder_layers >= net->n_layers), DFQ_ERR_EMPTY, DFQ_ERR_NOMEM. */
int dfq_tasknet_train(dfq_net *net, int encoder_layers, const float *inputs, const float *targets,
                      size_t count, const dfq_tasknet_config *cfg, double *final_error);

/* ---- the tasks ------------------------------------------------------------------------- */

/* LO + (HI - LO) (v - lo) / (hi - lo): v in [lo, hi] into the sigmoid targets' range. */
float dfq_tasknet_scale(double v, double lo, double hi);

/* The tile of (x, y) in a cols x rows tiling of the 6 m x 6 m world: row * cols + col, row 0
 * at the bottom; coordinates outside [0, 6) are clamped to the border tiles. */
int dfq_tasknet_tile_class(double x, double y, int cols, int rows);
/* The scaled centres of all tiles, centres[cols * rows][2] (x then y), indexed by class. */
void dfq_tasknet_tile_centres(int cols, int rows, float *centres);

#define DFQ_TASKNET_VALUE_LEVELS 11 /* optimal values 0, -1, ..., -10 */
/* The optimal value of the cell of (x, y) as a class: the optimal number of steps (0 .. 10),
 * or -1 for a wall cell or a point outside the world. */
int dfq_tasknet_value_class(double x, double y);
/* The scaled values of the DFQ_TASKNET_VALUE_LEVELS classes, levels[k] = scale(-k). */
void dfq_tasknet_value_levels(float *levels);

/* For each of count outputs [count][dim], the index of the nearest of n_centres centres
 * [n_centres][dim] (Euclidean; ties go to the lower index). DFQ_ERR_INVALID. */
int dfq_tasknet_nearest(const float *outputs, size_t count, size_t dim, const float *centres,
                        size_t n_centres, int *nearest);

/* Runs net on inputs [count][inputs] and returns in *rate the fraction of samples whose output
 * is nearest to centres[labels[i]] (labels outside 0 .. n_centres - 1 are never correct);
 * outputs (may be NULL) receives the outputs [count][dim]. DFQ_ERR_INVALID, DFQ_ERR_SIZE
 * (centres of another dimension than the net's outputs: pass dim = outputs of net),
 * DFQ_ERR_EMPTY, DFQ_ERR_NOMEM. */
int dfq_tasknet_rate(const dfq_net *net, const float *inputs, const int *labels, size_t count,
                     const float *centres, size_t n_centres, size_t dim, int threads,
                     double *rate, float *outputs);

/* Per-feature standardisation: mean[dim] and sd[dim] of x [count][dim] (sd 1 where a feature
 * is constant), then dfq_tasknet_standardize applies (x - mean) / sd in place to any array
 * [n][dim]. DFQ_ERR_INVALID, DFQ_ERR_EMPTY. */
int dfq_tasknet_moments(const float *x, size_t count, size_t dim, double *mean, double *sd);
void dfq_tasknet_standardize(float *x, size_t n, size_t dim, const double *mean, const double *sd);

#endif
