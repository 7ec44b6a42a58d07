/* dfq_tasknet.c: task nets attached to encoders, trained with RProp on fixed or adapted
 * features, and the paper's nearest-centre rates (dfq_tasknet.h). */
#include "dfq_tasknet.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_world.h"

int dfq_tasknet_create(dfq_net **out, const dfq_net *encoder, size_t n_inputs, const int *hidden,
                       int n_hidden, size_t n_outputs, uint64_t seed)
{
    *out = NULL;
    int n_enc = encoder ? encoder->n_layers : 0;
    if (n_hidden < 0 || n_hidden > DFQ_TASKNET_MAX_HIDDEN || (n_hidden > 0 && !hidden) ||
        n_outputs < 1 || n_outputs > (1u << 24) || n_enc > 1000)
        return DFQ_ERR_INVALID;
    size_t in = encoder ? dfq_net_outputs(encoder) : n_inputs;
    if (in < 1 || in > (1u << 24))
        return DFQ_ERR_INVALID;
    dfq_layer_spec specs[1000 + DFQ_TASKNET_MAX_HIDDEN + 1];
    for (int l = 0; l < n_enc; l++)
        specs[l] = encoder->layers[l].spec;
    size_t prev = in;
    for (int h = 0; h <= n_hidden; h++) {
        size_t units = h < n_hidden ? (size_t)(hidden[h] > 0 ? hidden[h] : 0) : n_outputs;
        if (units < 1 || units > (1u << 24))
            return DFQ_ERR_INVALID;
        specs[n_enc + h] = (dfq_layer_spec){.kind = DFQ_LAYER_DENSE, .in_w = (int)prev, .in_h = 1,
                                            .out_w = (int)units, .out_h = 1, .window = 0};
        prev = units;
    }
    dfq_net *net = NULL;
    int rc = dfq_net_create(&net, specs, n_enc + n_hidden + 1);
    if (rc)
        return rc;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    dfq_net_init_random(net, &rng);
    if (encoder)
        memcpy(net->params, encoder->params, encoder->n_params * sizeof *net->params);
    *out = net;
    return DFQ_OK;
}

void dfq_tasknet_config_default(dfq_tasknet_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    dfq_rprop_config_default(&cfg->rprop);
    cfg->epochs = 2000;
}

/* Trains layers [first, n_layers) of net on inputs (all layers trainable when first == 0 and
 * adapting, else only those >= first). */
static int train_all(dfq_net *net, int first_trainable, const float *inputs, const float *targets,
                     size_t count, const dfq_tasknet_config *cfg, double *final_error)
{
    dfq_engine *engine = NULL;
    int rc = dfq_engine_create(&engine, net, cfg->threads, cfg->chunk);
    if (rc)
        return rc;
    dfq_train_config tc = {.rprop = cfg->rprop, .epochs = cfg->epochs,
                           .first_trainable = first_trainable, .progress = cfg->progress,
                           .user = cfg->user};
    rc = dfq_train_rprop(engine, net, &tc, inputs, targets, count, NULL, final_error);
    dfq_engine_destroy(engine);
    return rc;
}

int dfq_tasknet_train(dfq_net *net, int encoder_layers, const float *inputs, const float *targets,
                      size_t count, const dfq_tasknet_config *cfg, double *final_error)
{
    if (!net || !inputs || !targets || !cfg || encoder_layers < 0 ||
        encoder_layers >= net->n_layers || cfg->epochs < 0)
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    if (encoder_layers == 0 || cfg->adapt)
        return train_all(net, 0, inputs, targets, count, cfg, final_error);

    /* Fixed encoder: its codes once, then the task layers alone, copied back. */
    dfq_net *encoder = NULL, *head = NULL;
    dfq_engine *engine = NULL;
    float *codes = dfq_alloc(count * dfq_net_units(net, encoder_layers) * sizeof *codes);
    int rc = codes ? DFQ_OK : DFQ_ERR_NOMEM;
    if (!rc)
        rc = dfq_net_slice(&encoder, net, 0, encoder_layers);
    if (!rc)
        rc = dfq_engine_create(&engine, encoder, cfg->threads, cfg->chunk);
    if (!rc)
        rc = dfq_engine_forward(engine, inputs, count, encoder_layers, codes);
    if (!rc)
        rc = dfq_net_slice(&head, net, encoder_layers, net->n_layers - encoder_layers);
    if (!rc)
        rc = train_all(head, 0, codes, targets, count, cfg, final_error);
    if (!rc)
        memcpy(net->params + net->param_offset[encoder_layers], head->params,
               head->n_params * sizeof *head->params);
    dfq_engine_destroy(engine);
    dfq_net_destroy(head);
    dfq_net_destroy(encoder);
    dfq_free(codes);
    return rc;
}

float dfq_tasknet_scale(double v, double lo, double hi)
{
    return (float)(DFQ_TASKNET_LO + (DFQ_TASKNET_HI - DFQ_TASKNET_LO) * (v - lo) / (hi - lo));
}

static int clamp_index(double v, int n)
{
    double t = floor(v);
    if (!(t >= 0.0)) /* NaN too */
        return 0;
    return t >= (double)n ? n - 1 : (int)t;
}

int dfq_tasknet_tile_class(double x, double y, int cols, int rows)
{
    if (cols < 1 || rows < 1)
        return -1;
    double w = (double)DFQ_WORLD_CELLS;
    return clamp_index(y * rows / w, rows) * cols + clamp_index(x * cols / w, cols);
}

void dfq_tasknet_tile_centres(int cols, int rows, float *centres)
{
    double w = (double)DFQ_WORLD_CELLS;
    for (int r = 0; r < rows; r++)
        for (int c = 0; c < cols; c++) {
            float *p = centres + 2 * ((size_t)r * (size_t)cols + (size_t)c);
            p[0] = dfq_tasknet_scale((c + 0.5) * w / cols, 0.0, w);
            p[1] = dfq_tasknet_scale((r + 0.5) * w / rows, 0.0, w);
        }
}

int dfq_tasknet_value_class(double x, double y)
{
    if (!(x >= 0.0 && y >= 0.0 && x < DFQ_WORLD_CELLS && y < DFQ_WORLD_CELLS))
        return -1;
    int col, row;
    dfq_world_cell_of((dfq_state){x, y}, &col, &row);
    int steps = dfq_world_optimal_steps(col, row);
    return steps >= 0 && steps < DFQ_TASKNET_VALUE_LEVELS ? steps : -1;
}

void dfq_tasknet_value_levels(float *levels)
{
    for (int k = 0; k < DFQ_TASKNET_VALUE_LEVELS; k++)
        levels[k] = dfq_tasknet_scale((double)k, 0.0, (double)(DFQ_TASKNET_VALUE_LEVELS - 1));
}

/* Kernel: outputs [count][dim], centres [n_centres][dim] -> nearest [count]. */
int dfq_tasknet_nearest(const float *outputs, size_t count, size_t dim, const float *centres,
                        size_t n_centres, int *nearest)
{
    if ((count && (!outputs || !nearest)) || !centres || dim == 0 || n_centres == 0 ||
        n_centres > 0x7fffffff)
        return DFQ_ERR_INVALID;
    for (size_t i = 0; i < count; i++) {
        const float *o = outputs + i * dim;
        double best = INFINITY;
        int arg = 0;
        for (size_t k = 0; k < n_centres; k++) {
            double d = 0.0;
            for (size_t j = 0; j < dim; j++) {
                double e = (double)o[j] - (double)centres[k * dim + j];
                d += e * e;
            }
            if (d < best) {
                best = d;
                arg = (int)k;
            }
        }
        nearest[i] = arg;
    }
    return DFQ_OK;
}

int dfq_tasknet_rate(const dfq_net *net, const float *inputs, const int *labels, size_t count,
                     const float *centres, size_t n_centres, size_t dim, int threads,
                     double *rate, float *outputs)
{
    if (!net || !inputs || !labels || !centres || !rate || n_centres == 0)
        return DFQ_ERR_INVALID;
    if (dim != dfq_net_outputs(net))
        return DFQ_ERR_SIZE;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    float *y = outputs ? outputs : dfq_alloc(count * dim * sizeof *y);
    int *nearest = dfq_alloc(count * sizeof *nearest);
    dfq_engine *engine = NULL;
    int rc = (!y || !nearest) ? DFQ_ERR_NOMEM : dfq_engine_create(&engine, net, threads, 0);
    if (!rc)
        rc = dfq_engine_forward(engine, inputs, count, net->n_layers, y);
    if (!rc)
        rc = dfq_tasknet_nearest(y, count, dim, centres, n_centres, nearest);
    if (!rc) {
        size_t correct = 0;
        for (size_t i = 0; i < count; i++)
            correct += labels[i] >= 0 && (size_t)labels[i] < n_centres && nearest[i] == labels[i];
        *rate = (double)correct / (double)count;
    }
    dfq_engine_destroy(engine);
    dfq_free(nearest);
    if (y != outputs)
        dfq_free(y);
    return rc;
}

int dfq_tasknet_moments(const float *x, size_t count, size_t dim, double *mean, double *sd)
{
    if (!x || !mean || !sd || dim == 0)
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    for (size_t j = 0; j < dim; j++) {
        double m = 0.0, s = 0.0;
        for (size_t i = 0; i < count; i++)
            m += x[i * dim + j];
        m /= (double)count;
        for (size_t i = 0; i < count; i++) {
            double e = x[i * dim + j] - m;
            s += e * e;
        }
        s = sqrt(s / (double)count);
        mean[j] = m;
        sd[j] = s > 0.0 ? s : 1.0;
    }
    return DFQ_OK;
}

void dfq_tasknet_standardize(float *x, size_t n, size_t dim, const double *mean, const double *sd)
{
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < dim; j++)
            x[i * dim + j] = (float)((x[i * dim + j] - mean[j]) / sd[j]);
}
