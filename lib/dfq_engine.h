/* dfq_engine.h: runs a network over large batches on a thread pool.
 *
 * The batch is split into one contiguous range of samples per thread, and each range into
 * chunks of `chunk` samples that fit the caches; each thread has its own activations and its
 * own gradient buffer, summed in thread order at the end. Results therefore depend on the
 * thread count and chunk size but never on timing: the same inputs, threads and chunk give
 * bit-identical outputs. Denormals are flushed to zero inside the kernels (x86 MXCSR FTZ/DAZ,
 * AArch64 FPCR.FZ; other targets keep them). The kernels are the panel kernels of
 * dfq_kernel.h, vectorised for the CPU found at run time.
 *
 * Inputs, targets and outputs are batch-major: sample after sample, count x units floats.
 * The error is the sum over samples and output units of (y - t)^2.
 */
#ifndef DFQ_ENGINE_H
#define DFQ_ENGINE_H

#include <stddef.h>

#include "dfq_kernel_isa.h"
#include "dfq_net.h"

#define DFQ_ENGINE_DEFAULT_CHUNK 128 /* measured best for lange2010 (docs/speed.md) */

typedef struct dfq_engine dfq_engine;

/* An engine for `net` (borrowed: it must outlive the engine and keep its topology; its
 * parameters may change between calls) with `threads` threads (0: one per processor) and
 * chunks of `chunk` samples (0: DFQ_ENGINE_DEFAULT_CHUNK). */
int dfq_engine_create(dfq_engine **out, const dfq_net *net, int threads, size_t chunk);
void dfq_engine_destroy(dfq_engine *engine);
int dfq_engine_threads(const dfq_engine *engine);
/* The instruction set of the engine's kernels (dfq_kernel.h): chosen at creation as
 * dfq_kernel_isa_best(); set_isa switches it (DFQ_ERR_INVALID if isa is not supported). */
int dfq_engine_set_isa(dfq_engine *engine, dfq_kernel_isa isa);
dfq_kernel_isa dfq_engine_isa(const dfq_engine *engine);

/* Runs layers [0, n_layers) of the net on inputs [count][units(0)] and writes the activations
 * of layer n_layers, outputs [count][units(n_layers)]. n_layers in 1 .. net->n_layers. */
int dfq_engine_forward(dfq_engine *engine, const float *inputs, size_t count, int n_layers,
                       float *outputs);

/* The error of the whole net on inputs [count][n_in] against targets [count][n_out]
 * (targets NULL: the inputs themselves, for an autoencoder), and, when grad is not NULL,
 * its gradient grad [n_params] = dE/dparams (overwritten). Only layers >= first_trainable
 * get gradients (the others' entries are 0 and no delta is propagated below them). */
int dfq_engine_gradient(dfq_engine *engine, const float *inputs, const float *targets,
                        size_t count, int first_trainable, float *grad, double *error);

#endif
