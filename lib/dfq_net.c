/* dfq_net.c: creation, slicing and initialisation of networks (dfq_net.h). */
#include "dfq_net.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

void dfq_net_destroy(dfq_net *net)
{
    if (!net)
        return;
    if (net->layers)
        for (int l = 0; l < net->n_layers; l++)
            dfq_layer_release(&net->layers[l]);
    dfq_free(net->layers);
    dfq_free(net->param_offset);
    dfq_free(net->params);
    dfq_free(net);
}

int dfq_net_create(dfq_net **out, const dfq_layer_spec *specs, int n_layers)
{
    *out = NULL;
    if (!specs || n_layers < 1 || n_layers > 1024)
        return DFQ_ERR_INVALID;
    for (int l = 0; l < n_layers; l++)
        if (dfq_layer_spec_check(&specs[l]))
            return DFQ_ERR_INVALID;
    for (int l = 0; l + 1 < n_layers; l++)
        if ((size_t)specs[l].out_w * (size_t)specs[l].out_h !=
            (size_t)specs[l + 1].in_w * (size_t)specs[l + 1].in_h)
            return DFQ_ERR_TOPOLOGY;
    dfq_net *net = dfq_calloc(1, sizeof *net);
    if (!net)
        return DFQ_ERR_NOMEM;
    net->layers = dfq_calloc((size_t)n_layers, sizeof *net->layers);
    net->param_offset = dfq_calloc((size_t)n_layers + 1, sizeof *net->param_offset);
    if (!net->layers || !net->param_offset) {
        dfq_net_destroy(net);
        return DFQ_ERR_NOMEM;
    }
    net->n_layers = n_layers;
    for (int l = 0; l < n_layers; l++) {
        int rc = dfq_layer_init(&net->layers[l], &specs[l]);
        if (rc) {
            dfq_net_destroy(net);
            return rc;
        }
        net->param_offset[l + 1] = net->param_offset[l] + dfq_layer_n_params(&net->layers[l]);
    }
    net->n_params = net->param_offset[n_layers];
    net->params = dfq_calloc(net->n_params, sizeof *net->params);
    if (!net->params) {
        dfq_net_destroy(net);
        return DFQ_ERR_NOMEM;
    }
    *out = net;
    return DFQ_OK;
}

int dfq_net_slice(dfq_net **out, const dfq_net *src, int first, int count)
{
    *out = NULL;
    if (!src || first < 0 || count < 1 || first + count > src->n_layers)
        return DFQ_ERR_INVALID;
    dfq_layer_spec specs[1024];
    for (int l = 0; l < count; l++)
        specs[l] = src->layers[first + l].spec;
    int rc = dfq_net_create(out, specs, count);
    if (rc)
        return rc;
    memcpy((*out)->params, src->params + src->param_offset[first],
           (*out)->n_params * sizeof *src->params);
    return DFQ_OK;
}

int dfq_net_same_topology(const dfq_net *a, const dfq_net *b)
{
    if (!a || !b || a->n_layers != b->n_layers)
        return 0;
    for (int l = 0; l < a->n_layers; l++) {
        const dfq_layer_spec *x = &a->layers[l].spec, *y = &b->layers[l].spec;
        if (x->kind != y->kind || x->in_w != y->in_w || x->in_h != y->in_h || x->out_w != y->out_w ||
            x->out_h != y->out_h || x->window != y->window)
            return 0;
    }
    return 1;
}

size_t dfq_net_units(const dfq_net *net, int l)
{
    if (l < net->n_layers)
        return net->layers[l].n_in;
    return net->layers[net->n_layers - 1].n_out;
}

void dfq_net_init_random(dfq_net *net, dfq_rng *rng)
{
    for (int l = 0; l < net->n_layers; l++) {
        const dfq_layer *L = &net->layers[l];
        float *w = dfq_net_layer_params(net, l);
        if (L->spec.kind == DFQ_LAYER_CONV) {
            float bound = 1.0f / sqrtf((float)L->n_weights);
            for (size_t k = 0; k < L->n_weights; k++)
                w[k] = dfq_rng_uniform_float(rng, -bound, bound);
        } else {
            for (size_t o = 0; o < L->n_out; o++) {
                uint32_t k0 = L->row_start[o], k1 = L->row_start[o + 1];
                float bound = 1.0f / sqrtf((float)(k1 - k0));
                for (uint32_t k = k0; k < k1; k++)
                    w[L->row_weight[k]] = dfq_rng_uniform_float(rng, -bound, bound);
            }
        }
        memset(w + L->n_weights, 0, L->n_out * sizeof *w);
    }
}
