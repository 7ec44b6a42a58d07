/* dfq_encoder.h: fast encoding of images into feature vectors, for the agent (paper §IV:
 * every observation goes through the encoder before the Q-function sees it).
 *
 * An encoder object holds its own copy of an encoder network (for example the first half
 * of an autoencoder, dfq_autoencoder_encoder), its weights re-laid out for one image at a
 * time, and its own buffers, so encoding allocates nothing. One image runs on the calling
 * thread with the vector kernels of dfq_kernel.h: receptive-field and convolution layers
 * whose grids are at most 32 units wide keep the units of a grid row in the lanes of two
 * vectors and pick each output's inputs with permutes; dense layers run on transposed
 * weights; any other layer runs a plain loop over its connections. Batches of 16 images or
 * more go through a dfq_engine on the encoder's threads.
 *
 * The codes agree with dfq_engine_forward on the same network to float precision (the
 * summation order differs; tests/test_encoder.c states the bound). An encoder object is
 * not safe to use from two threads at once; create one per thread.
 */
#ifndef DFQ_ENCODER_H
#define DFQ_ENCODER_H

#include <stddef.h>

#include "dfq_kernel_isa.h"
#include "dfq_net.h"

typedef struct dfq_encoder dfq_encoder;

/* An encoder for `net` (copied: the net may change or be freed afterwards) using `threads`
 * threads for batches (0: one per processor) and the kernels of dfq_kernel_isa_best().
 * DFQ_ERR_INVALID, DFQ_ERR_NOMEM, DFQ_ERR_THREAD. */
int dfq_encoder_create(dfq_encoder **out, const dfq_net *net, int threads);
void dfq_encoder_destroy(dfq_encoder *encoder);
/* Switches the instruction set (DFQ_ERR_INVALID if isa is not supported). */
int dfq_encoder_set_isa(dfq_encoder *encoder, dfq_kernel_isa isa);
dfq_kernel_isa dfq_encoder_isa(const dfq_encoder *encoder);
/* Input units (pixels) and code units of the encoder. */
size_t dfq_encoder_inputs(const dfq_encoder *encoder);
size_t dfq_encoder_outputs(const dfq_encoder *encoder);

/* code[outputs] = the encoder's output for image[inputs]. DFQ_ERR_INVALID for NULLs. */
int dfq_encoder_encode(dfq_encoder *encoder, const float *image, float *code);
/* codes[count][outputs] for images[count][inputs]. */
int dfq_encoder_encode_batch(dfq_encoder *encoder, const float *images, size_t count,
                             float *codes);

#endif
