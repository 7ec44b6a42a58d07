/* dfq_kernel.h: the fast layer kernels behind dfq_engine and dfq_encoder, and their run-time
 * choice of instruction set.
 *
 * Panels. A layer's connections are regrouped into panels of DFQ_KERNEL_R = 4 outputs (a
 * 2x2, 4x1 or 1x4 block of a grid, or 4 consecutive units of a flat layer) that share one
 * sorted list of inputs, the union of their windows; a panel stores a dense [entries][4]
 * block of weights, 0 where an output does not see an input. All three kernels run over
 * panels: the forward pass y = W x, the input delta dx = W^T ds (over the panels of the
 * transposed layer) and the weight gradient dW = ds x^T, with the batch (feature-major
 * columns, see dfq_layer.h) in the vector lanes. The zeros cost work (the panels of
 * lange2010 are 75-85 % full) but let 4 outputs share every load of an input.
 *
 * Instruction sets. The kernels are compiled three times: portable C (any C11 compiler;
 * separate multiply and add), AVX2 + FMA, and AVX-512F (both x86-64, GCC only). The best one
 * the CPU supports is used unless the environment variable DFQ_ISA (portable, avx2, avx512)
 * or an explicit choice (dfq_engine_set_isa, dfq_encoder_create) asks for another. The
 * vector paths fuse multiply-adds, use their own reciprocal for the sigmoid and another
 * summation order, so they agree with the portable path to about 1e-5 relative (the test
 * tests/test_kernel.c states and checks the bounds); each path is deterministic.
 */
#ifndef DFQ_KERNEL_H
#define DFQ_KERNEL_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_kernel_isa.h"
#include "dfq_layer.h"

#define DFQ_KERNEL_R 4                /* outputs per panel */
#define DFQ_KERNEL_NONE UINT32_MAX    /* "no weight" in a panel's weight map */

/* The panels of one layer (or of its transpose). The kernels read input rows x[input[e]]
 * and write output rows y[out[lane]] of [rows][ld] arrays; lanes without an output write
 * the spare rows n_out .. n_out + 3 of y, and entries added to round a panel up to a
 * multiple of 4 read the spare row n_in of x, so every activation array has 4 spare rows. */
typedef struct dfq_panels {
    size_t n_in, n_out;   /* units read and written (for a transpose: the layer's n_out, n_in) */
    size_t n_panels;
    size_t n_entries;     /* entries of all panels, each a multiple of 4 */
    uint32_t *start;      /* [n_panels + 1]: panel p's entries are start[p] .. start[p+1]-1 */
    uint32_t *input;      /* [n_entries]: input row of each entry */
    uint32_t *out;        /* [n_panels * 4]: output row of each lane */
    uint32_t *src;        /* [n_entries * 4]: the canonical weight index (dfq_layer.h) of
                             entry e, lane r at [4 e + r], or DFQ_KERNEL_NONE */
} dfq_panels;

/* Builds the panels of layer L (transposed: of W^T, mapping the layer's outputs to its
 * inputs), choosing per layer the block shape with the fewest entries. DFQ_ERR_NOMEM. */
int dfq_panels_build(dfq_panels *P, const dfq_layer *L, int transposed);
void dfq_panels_release(dfq_panels *P);
/* Wp[4 n_entries] <- the weights of params (a layer's parameters, dfq_layer.h) in panel
 * order, 0 where there is none; bias[4 n_panels] (may be NULL) <- each lane's bias (0 for
 * spare lanes; only for panels that are not transposed). */
void dfq_panels_pack(const dfq_panels *P, const dfq_layer *L, const float *params, float *Wp,
                     float *bias);
/* grad[n_weights] += the panel gradient gWp[4 n_entries], scattered to canonical order. */
void dfq_panels_unpack_add(const dfq_panels *P, const float *gWp, float *grad);

/* One encoder layer for a single image (dfq_encoder.c). Grid layers keep each row of units
 * in a row of 32 floats; see dfq_encoder.c for the tables. */
typedef struct dfq_enc_grid {
    int out_h, n_seg, window;   /* output rows, 16-lane segments per row, window side */
    const int32_t *iy_lo;       /* [out_h]: first input row of output row oy's windows */
    const int32_t *n_dy;        /* [out_h]: input rows seen by row oy */
    const int32_t *idx;         /* [n_seg][window][16]: input column of each lane and dx */
    const float *w;             /* weights, 16 per step, in the order oy, seg, dy, dx */
    const float *bias;          /* [out_h][n_seg][16] */
} dfq_enc_grid;

typedef struct dfq_enc_dense {
    size_t n_in, n_vec;         /* inputs, 16-lane output vectors (a multiple of 4) */
    const float *wt;            /* [n_in][16 n_vec]: transposed weights, outputs padded to 0 */
    const float *bias;          /* [16 n_vec] */
} dfq_enc_dense;

enum { DFQ_KERNEL_LINEAR = 0, DFQ_KERNEL_SIGMOID = 1, DFQ_KERNEL_DELTA = 2 }; /* modes */

/* The kernels of one instruction set. Shapes: x, y, d are feature-major [rows][ld] with the
 * spare rows of dfq_panels; ld a multiple of 16. */
typedef struct dfq_kernel_ops {
    dfq_kernel_isa isa;
    /* y[out rows][ld] = f(bias + Wp x) (bias NULL: none) on columns [0, width), width a
     * multiple of 64 <= ld; f by mode (DFQ_KERNEL_LINEAR, _SIGMOID, or _DELTA:
     * y = (Wp x) ya (1 - ya), the delta at the net input of the layer below, with
     * gbias[row] += its row sums for rows < n_out). Wp [4 n_entries], bias [4 n_panels],
     * x [n_in + 4][ld], y and ya [n_out + 4][ld]. */
    void (*panel_forward)(const dfq_panels *P, const float *Wp, const float *bias,
                          const float *x, float *y, size_t ld, size_t width, int mode,
                          const float *ya, float *gbias);
    /* gWp[4 n_entries] += sum over columns [0, width) of d[out row] * x[input row].
     *   d [n_out + 4][ld], x [n_in + 4][ld] */
    void (*panel_gradient)(const dfq_panels *P, const float *d, const float *x, float *gWp,
                           size_t ld, size_t width);
    /* d[n][ld] = 2 (y - t) y (1 - y) on columns < nb, 0 beyond, gbias[n] += its row sums
     * (gbias may be NULL); returns the sum of (y - t)^2 there.   y, t [n][ld] */
    double (*output_delta)(float *d, const float *y, const float *t, size_t n, size_t nb,
                           size_t ld, float *gbias);
    /* dst[c][r] = src[r][c] for r < rows, c < cols; src [rows][sstride], dst [cols][dstride] */
    void (*transpose)(float *dst, size_t dstride, const float *src, size_t sstride, size_t rows,
                      size_t cols);
    /* n rounds of fma_chains independent 16-lane multiply-adds (2 x 16 x fma_chains x n
     * floating-point operations): times the CPU's peak for these kernels. */
    void (*fma_loop)(long n, float *sink);
    int fma_chains;
    /* One grid layer of one image: x [rows][32] -> y [G->out_h][32]. */
    void (*enc_grid)(const dfq_enc_grid *G, const float *x, float *y);
    /* One dense layer of one image: x [n_in] -> y [16 n_vec] (sigmoid; outputs beyond the
     * layer's are padding). */
    void (*enc_dense)(const dfq_enc_dense *D, const float *x, float *y);
} dfq_kernel_ops;

/* The kernels of isa (DFQ_ISA_AUTO: dfq_kernel_isa_best()); NULL if it is not supported. */
const dfq_kernel_ops *dfq_kernel_ops_get(dfq_kernel_isa isa);

#endif
