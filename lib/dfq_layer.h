/* dfq_layer.h: layers of logistic sigmoid units (paper §III-B, §III-D); their batched forward,
 * backward and gradient kernels are dfq_kernel.h, run by dfq_engine.h.
 *
 * Three kinds of connection between a layer of inputs and a layer of outputs:
 *  - dense: every output sees every input;
 *  - receptive field: inputs and outputs are 2-D grids; output unit (ox, oy) sees the
 *    window x window square of the input grid centred at c = round(o (n_in - 1) / (n_out - 1))
 *    on each axis (corners map to corners), clipped at the borders; unshared weights;
 *  - convolution: the same windows, but one window x window kernel shared by all outputs
 *    (a clipped window uses the matching part of the kernel); one bias per output unit.
 * Every kind is stored as a list of connections (CSR by output, CSC by input), so one set of
 * kernels serves all three.
 *
 * Activations are feature-major: a layer's batch is a matrix [units][ld] of floats, one row per
 * unit, one column per sample, ld (the row stride) a multiple of DFQ_LAYER_TILE. Columns
 * beyond the batch are padding: they must hold finite values, and the deltas there must be 0.
 *
 * A layer's parameters are its weights (n_weights floats, canonical order below) followed by
 * its n_out biases. Canonical weight order: dense, W[o][i] row-major; receptive field, output
 * by output and within an output by ascending input index (window rows top to bottom, each
 * left to right); convolution, the kernel row-major, kernel row 0 = the window's top row.
 */
#ifndef DFQ_LAYER_H
#define DFQ_LAYER_H

#include <stddef.h>
#include <stdint.h>

#define DFQ_LAYER_TILE 64 /* batch columns processed per register tile; ld is a multiple */

typedef enum dfq_layer_kind {
    DFQ_LAYER_DENSE = 0,
    DFQ_LAYER_RECEPTIVE = 1,
    DFQ_LAYER_CONV = 2
} dfq_layer_kind;

typedef struct dfq_layer_spec {
    int kind;         /* dfq_layer_kind */
    int in_w, in_h;   /* input units as a grid (a flat layer of n units: n x 1) */
    int out_w, out_h; /* output units as a grid */
    int window;       /* receptive field / convolution: odd window side; dense: 0 */
} dfq_layer_spec;

typedef struct dfq_layer {
    dfq_layer_spec spec;
    size_t n_in, n_out;
    size_t n_weights;     /* weight parameters (then n_out biases) */
    size_t n_conn;        /* connections; = n_weights unless weights are shared */
    uint32_t *row_start;  /* [n_out + 1]: connections of output o are row_start[o] .. [o+1]-1 */
    uint32_t *row_input;  /* [n_conn]: the input unit of each connection */
    uint32_t *row_weight; /* [n_conn]: its weight index */
    uint32_t *col_start;  /* [n_in + 1]: the same connections grouped by input unit */
    uint32_t *col_output; /* [n_conn] */
    uint32_t *col_weight; /* [n_conn] */
} dfq_layer;

/* Checks a spec: positive sizes, odd window >= 1 for receptive/conv, grids given for them.
 * DFQ_OK or DFQ_ERR_INVALID. */
int dfq_layer_spec_check(const dfq_layer_spec *spec);
/* The input window [*lo, *hi] (inclusive) of output o along an axis of n_out outputs over
 * n_in inputs. */
void dfq_layer_window(int o, int n_out, int n_in, int window, int *lo, int *hi);
/* The unclipped centre of that window: round(o (n_in - 1) / (n_out - 1)), halves rounded up
 * ((n_in - 1) / 2 when n_out == 1). */
int dfq_layer_centre(int o, int n_out, int n_in);

/* The parameters (weights then biases) and connections a layer of this spec has, computed
 * without building it (O(out_w + out_h)). DFQ_ERR_INVALID (both 0) if dfq_layer_init would
 * reject the spec. */
int dfq_layer_spec_size(const dfq_layer_spec *spec, size_t *params, size_t *connections);
/* Builds the connection tables of a checked spec. DFQ_ERR_INVALID, DFQ_ERR_NOMEM. */
int dfq_layer_init(dfq_layer *layer, const dfq_layer_spec *spec);
void dfq_layer_release(dfq_layer *layer);
/* Parameters of the layer: weights then biases. */
static inline size_t dfq_layer_n_params(const dfq_layer *layer)
{
    return layer->n_weights + layer->n_out;
}

/* The logistic function applied in place to n floats (the kernels' own vectorised exp). */
void dfq_sigmoid_inplace(float *v, size_t n);

#endif
