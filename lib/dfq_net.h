/* dfq_net.h: a feed-forward network of sigmoid layers with all parameters in one buffer.
 *
 * Layer l maps the units of layer l to those of layer l + 1 (dfq_layer.h); the parameters of
 * all layers are one contiguous float buffer, layer after layer, each layer's weights then its
 * biases, at offsets param_offset[l]. Gradients and optimiser state are parallel buffers of
 * the same length, so an update is one loop and a model file is one array.
 */
#ifndef DFQ_NET_H
#define DFQ_NET_H

#include <stddef.h>

#include "dfq_layer.h"
#include "dfq_rng.h"

typedef struct dfq_net {
    int n_layers;
    dfq_layer *layers;    /* [n_layers] */
    size_t *param_offset; /* [n_layers + 1]: layer l's parameters are [offset[l], offset[l+1]) */
    size_t n_params;
    float *params;        /* [n_params] */
} dfq_net;

/* A network of n_layers >= 1 layers; layer l + 1's input size must equal layer l's output
 * size. Parameters start at 0. DFQ_ERR_INVALID, DFQ_ERR_TOPOLOGY (sizes do not chain),
 * DFQ_ERR_NOMEM. */
int dfq_net_create(dfq_net **out, const dfq_layer_spec *specs, int n_layers);
void dfq_net_destroy(dfq_net *net);
/* A new network made of layers [first, first + count) of src, with their parameters. */
int dfq_net_slice(dfq_net **out, const dfq_net *src, int first, int count);
/* 1 if both have the same layer specs (parameters not compared). */
int dfq_net_same_topology(const dfq_net *a, const dfq_net *b);

/* Input units of layer l (l == n_layers: the network's output units). */
size_t dfq_net_units(const dfq_net *net, int l);
static inline size_t dfq_net_inputs(const dfq_net *net) { return dfq_net_units(net, 0); }
static inline size_t dfq_net_outputs(const dfq_net *net) { return dfq_net_units(net, net->n_layers); }
/* Parameters of layer l: weights then biases. */
static inline float *dfq_net_layer_params(const dfq_net *net, int l)
{
    return net->params + net->param_offset[l];
}

/* Random initial weights: uniform in +-1/sqrt(fan-in) of each output unit (for a shared
 * kernel, the window's size), biases 0. */
void dfq_net_init_random(dfq_net *net, dfq_rng *rng);

#endif
