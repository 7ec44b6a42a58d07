/* dfq_engine.c: the thread pool, per-thread workspaces and the chunked forward/backward
 * passes behind dfq_engine.h, running the panel kernels of dfq_kernel.h.
 *
 * Per call, the calling thread packs the current parameters into panel order (forward
 * panels, and the transposed panels for the input deltas); each thread then runs its
 * contiguous range of samples chunk by chunk through all layers, forward then backward,
 * accumulating panel-ordered gradients in its own buffers. At the end the buffers are summed
 * in thread order and scattered back into canonical parameter order. */
#include "dfq_engine.h"

#include <stdint.h>
#include <string.h>
#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_kernel.h"
#include "dfq_pool.h"

/* Denormals flushed to zero inside the kernels: x86 MXCSR FTZ | DAZ, AArch64 FPCR.FZ (which
 * flushes denormal inputs too); other targets keep them. fp_flush_end restores the mode. */
#if defined(__SSE__) || defined(__x86_64__)
typedef unsigned int fp_mode;
static fp_mode fp_flush_begin(void)
{
    fp_mode saved = _mm_getcsr();
    _mm_setcsr(saved | 0x8040);
    return saved;
}
static void fp_flush_end(fp_mode saved) { _mm_setcsr(saved); }
#elif defined(__aarch64__) && defined(__GNUC__)
typedef uint64_t fp_mode;
static fp_mode fp_flush_begin(void)
{
    fp_mode saved;
    __asm__ volatile("mrs %0, fpcr" : "=r"(saved));
    __asm__ volatile("msr fpcr, %0" : : "r"(saved | (UINT64_C(1) << 24)) : "memory");
    return saved;
}
static void fp_flush_end(fp_mode saved) { __asm__ volatile("msr fpcr, %0" : : "r"(saved) : "memory"); }
#else
typedef int fp_mode;
static fp_mode fp_flush_begin(void) { return 0; }
static void fp_flush_end(fp_mode saved) { (void)saved; }
#endif

#define SPARE DFQ_KERNEL_R /* spare rows after every activation array (dfq_kernel.h) */

typedef struct workspace {
    float **act;     /* [n_layers + 1]: act[l] is [units(l) + SPARE][ld] */
    float *delta[2]; /* ping-pong deltas, [max units + SPARE][ld] each */
    float *target;   /* [outputs + SPARE][ld]: explicit targets, transposed */
    float **gw;      /* [n_layers]: panel-ordered weight gradients [4 n_entries] */
    float *gbias;    /* [total units of layer outputs]: bias gradients, layer after layer */
    double error;
} workspace;

struct dfq_engine {
    const dfq_net *net;
    const dfq_kernel_ops *ops;
    dfq_pool *pool;
    size_t chunk, ld, max_units;
    dfq_panels *fwd, *bwd; /* [n_layers]: panels of each layer and of its transpose (bwd[0] unused) */
    float **wf, **bf, **wb; /* [n_layers]: packed forward weights, biases, transposed weights */
    size_t *bias_offset;    /* [n_layers]: layer l's biases in gbias */
    workspace *ws;          /* [threads] */
};

typedef enum job_kind { JOB_FORWARD, JOB_GRADIENT } job_kind;

typedef struct job {
    dfq_engine *engine;
    job_kind kind;
    const float *inputs, *targets;
    size_t count;
    int n_layers;        /* forward: layers to run */
    float *outputs;      /* forward */
    int first_trainable; /* gradient */
    int want_grad;
} job;

static void workspace_release(workspace *ws, int n_layers)
{
    if (ws->act)
        for (int l = 0; l <= n_layers; l++)
            dfq_free(ws->act[l]);
    if (ws->gw)
        for (int l = 0; l < n_layers; l++)
            dfq_free(ws->gw[l]);
    dfq_free(ws->act);
    dfq_free(ws->gw);
    dfq_free(ws->delta[0]);
    dfq_free(ws->delta[1]);
    dfq_free(ws->target);
    dfq_free(ws->gbias);
}

static int workspace_init(workspace *ws, const dfq_engine *e)
{
    const dfq_net *net = e->net;
    int L = net->n_layers;
    size_t ld = e->ld;
    ws->act = dfq_calloc((size_t)L + 1, sizeof *ws->act);
    ws->gw = dfq_calloc((size_t)L, sizeof *ws->gw);
    ws->delta[0] = dfq_calloc((e->max_units + SPARE) * ld, sizeof(float));
    ws->delta[1] = dfq_calloc((e->max_units + SPARE) * ld, sizeof(float));
    ws->target = dfq_calloc((dfq_net_outputs(net) + SPARE) * ld, sizeof(float));
    ws->gbias = dfq_calloc(e->bias_offset[L - 1] + net->layers[L - 1].n_out, sizeof(float));
    if (!ws->act || !ws->gw || !ws->delta[0] || !ws->delta[1] || !ws->target || !ws->gbias)
        return DFQ_ERR_NOMEM;
    for (int l = 0; l <= L; l++)
        if (!(ws->act[l] = dfq_calloc((dfq_net_units(net, l) + SPARE) * ld, sizeof(float))))
            return DFQ_ERR_NOMEM;
    for (int l = 0; l < L; l++)
        if (!(ws->gw[l] = dfq_calloc(4 * e->fwd[l].n_entries, sizeof(float))))
            return DFQ_ERR_NOMEM;
    return DFQ_OK;
}

void dfq_engine_destroy(dfq_engine *engine)
{
    if (!engine)
        return;
    int L = engine->net->n_layers;
    if (engine->ws)
        for (int t = 0; t < dfq_pool_threads(engine->pool); t++)
            workspace_release(&engine->ws[t], L);
    for (int l = 0; l < L; l++) {
        if (engine->fwd)
            dfq_panels_release(&engine->fwd[l]);
        if (engine->bwd)
            dfq_panels_release(&engine->bwd[l]);
        if (engine->wf)
            dfq_free(engine->wf[l]);
        if (engine->bf)
            dfq_free(engine->bf[l]);
        if (engine->wb)
            dfq_free(engine->wb[l]);
    }
    dfq_free(engine->fwd);
    dfq_free(engine->bwd);
    dfq_free(engine->wf);
    dfq_free(engine->bf);
    dfq_free(engine->wb);
    dfq_free(engine->bias_offset);
    dfq_free(engine->ws);
    dfq_pool_destroy(engine->pool);
    dfq_free(engine);
}

/* Panels and packed-weight buffers of every layer. */
static int build_panels(dfq_engine *e)
{
    const dfq_net *net = e->net;
    size_t L = (size_t)net->n_layers;
    e->fwd = dfq_calloc(L, sizeof *e->fwd);
    e->bwd = dfq_calloc(L, sizeof *e->bwd);
    e->wf = dfq_calloc(L, sizeof *e->wf);
    e->bf = dfq_calloc(L, sizeof *e->bf);
    e->wb = dfq_calloc(L, sizeof *e->wb);
    e->bias_offset = dfq_calloc(L, sizeof *e->bias_offset);
    if (!e->fwd || !e->bwd || !e->wf || !e->bf || !e->wb || !e->bias_offset)
        return DFQ_ERR_NOMEM;
    int rc;
    for (size_t l = 0; l < L; l++) {
        const dfq_layer *layer = &net->layers[l];
        if ((rc = dfq_panels_build(&e->fwd[l], layer, 0)))
            return rc;
        if (l > 0 && (rc = dfq_panels_build(&e->bwd[l], layer, 1)))
            return rc;
        e->wf[l] = dfq_alloc(4 * e->fwd[l].n_entries * sizeof(float));
        e->bf[l] = dfq_alloc(4 * e->fwd[l].n_panels * sizeof(float));
        e->wb[l] = dfq_alloc(4 * e->bwd[l].n_entries * sizeof(float));
        if (!e->wf[l] || !e->bf[l] || !e->wb[l])
            return DFQ_ERR_NOMEM;
        if (l > 0)
            e->bias_offset[l] = e->bias_offset[l - 1] + net->layers[l - 1].n_out;
    }
    return DFQ_OK;
}

int dfq_engine_create(dfq_engine **out, const dfq_net *net, int threads, size_t chunk)
{
    *out = NULL;
    if (!net || threads < 0)
        return DFQ_ERR_INVALID;
    dfq_engine *e = dfq_calloc(1, sizeof *e);
    if (!e)
        return DFQ_ERR_NOMEM;
    e->net = net;
    e->ops = dfq_kernel_ops_get(DFQ_ISA_AUTO);
    e->chunk = chunk ? chunk : DFQ_ENGINE_DEFAULT_CHUNK;
    /* one 16-float vector more than the columns computed: a row stride of an odd number of
     * cache lines, so that the rows a panel reads do not all fall into the same few sets of
     * the L1 cache (a stride of 512 bytes uses 8 of its 64 sets; measured 12 % of an epoch) */
    e->ld = (e->chunk + DFQ_LAYER_TILE - 1) / DFQ_LAYER_TILE * DFQ_LAYER_TILE + 16;
    for (int l = 0; l <= net->n_layers; l++)
        if (dfq_net_units(net, l) > e->max_units)
            e->max_units = dfq_net_units(net, l);
    int rc = dfq_pool_create(&e->pool, threads);
    if (rc) {
        dfq_free(e);
        return rc;
    }
    if ((rc = build_panels(e))) {
        dfq_engine_destroy(e);
        return rc;
    }
    int n = dfq_pool_threads(e->pool);
    e->ws = dfq_calloc((size_t)n, sizeof *e->ws);
    if (!e->ws) {
        dfq_engine_destroy(e);
        return DFQ_ERR_NOMEM;
    }
    for (int t = 0; t < n; t++)
        if ((rc = workspace_init(&e->ws[t], e))) {
            dfq_engine_destroy(e);
            return rc;
        }
    *out = e;
    return DFQ_OK;
}

int dfq_engine_threads(const dfq_engine *engine)
{
    return dfq_pool_threads(engine->pool);
}

int dfq_engine_set_isa(dfq_engine *engine, dfq_kernel_isa isa)
{
    const dfq_kernel_ops *ops = engine ? dfq_kernel_ops_get(isa) : NULL;
    if (!ops)
        return DFQ_ERR_INVALID;
    engine->ops = ops;
    return DFQ_OK;
}

dfq_kernel_isa dfq_engine_isa(const dfq_engine *engine)
{
    return engine->ops->isa;
}

/* act [units][ld] <- columns 0..nb-1 from rows [nb][units] of src; padding columns zeroed. */
static void load_columns(const dfq_kernel_ops *ops, float *act, const float *src, size_t nb,
                         size_t units, size_t ld)
{
    ops->transpose(act, ld, src, units, nb, units);
    if (nb < ld)
        for (size_t i = 0; i < units; i++)
            memset(act + i * ld + nb, 0, (ld - nb) * sizeof *act);
}

static void run_chunk(const job *J, workspace *ws, size_t first, size_t nb)
{
    const dfq_engine *e = J->engine;
    const dfq_net *net = e->net;
    const dfq_kernel_ops *ops = e->ops;
    const size_t ld = e->ld, n_in = dfq_net_inputs(net);
    /* columns computed: the chunk rounded up to whole 64-column tiles (a short last chunk
     * costs no more than its tiles); the padding columns inside them stay well defined */
    const size_t width = (nb + DFQ_LAYER_TILE - 1) / DFQ_LAYER_TILE * DFQ_LAYER_TILE;
    int run = J->kind == JOB_FORWARD ? J->n_layers : net->n_layers;
    load_columns(ops, ws->act[0], J->inputs + first * n_in, nb, n_in, ld);
    for (int l = 0; l < run; l++)
        ops->panel_forward(&e->fwd[l], e->wf[l], e->bf[l], ws->act[l], ws->act[l + 1], ld, width,
                           DFQ_KERNEL_SIGMOID, NULL, NULL);
    size_t n_out = dfq_net_units(net, run);
    if (J->kind == JOB_FORWARD) { /* outputs [nb][n_out] <- act [n_out][ld] */
        ops->transpose(J->outputs + first * n_out, n_out, ws->act[run], ld, n_out, nb);
        return;
    }
    const float *t = ws->act[0];
    if (J->targets) {
        load_columns(ops, ws->target, J->targets + first * n_out, nb, n_out, ld);
        t = ws->target;
    }
    int cur = 0, top = run - 1;
    float *gbias_top = J->want_grad ? ws->gbias + e->bias_offset[top] : NULL;
    ws->error += ops->output_delta(ws->delta[cur], ws->act[run], t, n_out, nb, ld, gbias_top);
    if (!J->want_grad)
        return;
    /* delta[cur] holds dE/ds of layer l's outputs; the transposed panels turn it into dE/ds of
     * layer l - 1's outputs (fused with their sigmoid derivative and bias sums). */
    for (int l = top; l >= J->first_trainable; l--) {
        float *d = ws->delta[cur];
        ops->panel_gradient(&e->fwd[l], d, ws->act[l], ws->gw[l], ld, width);
        if (l > J->first_trainable) {
            ops->panel_forward(&e->bwd[l], e->wb[l], NULL, d, ws->delta[1 - cur], ld, width,
                               DFQ_KERNEL_DELTA, ws->act[l], ws->gbias + e->bias_offset[l - 1]);
            cur = 1 - cur;
        }
    }
}

static void engine_job(void *arg, int t, int n)
{
    const job *J = arg;
    dfq_engine *e = J->engine;
    const dfq_net *net = e->net;
    workspace *ws = &e->ws[t];
    fp_mode saved_mode = fp_flush_begin();
    size_t begin, end;
    dfq_pool_split(J->count, t, n, &begin, &end);
    if (J->kind == JOB_GRADIENT) {
        ws->error = 0.0;
        if (J->want_grad) {
            for (int l = J->first_trainable; l < net->n_layers; l++)
                memset(ws->gw[l], 0, 4 * e->fwd[l].n_entries * sizeof(float));
            int L = net->n_layers;
            memset(ws->gbias, 0, (e->bias_offset[L - 1] + net->layers[L - 1].n_out) * sizeof(float));
        }
    }
    for (size_t first = begin; first < end; first += e->chunk) {
        size_t nb = end - first < e->chunk ? end - first : e->chunk;
        run_chunk(J, ws, first, nb);
    }
    fp_flush_end(saved_mode);
}

/* Packing the parameters into panel order and summing the threads' gradients are split
 * over the pool by layers: thread t takes the layers whose cumulative panel sizes fall in
 * its share (the work of one layer stays on one thread, so results do not depend on it). */
typedef struct layer_job {
    dfq_engine *engine;
    int n_layers, first; /* pack: layers [0, n_layers), transposes above `first`;
                            reduce: layers [first, n_layers) */
    float *grad;         /* reduce: NULL for a pack */
} layer_job;

/* The owner of a layer is the thread whose share of the total size holds the layer's centre;
 * owners do not decrease with l, so thread t's layers are the range [*begin, *end). */
static void layer_share(const dfq_engine *e, int lo, int hi, int t, int n, int *begin, int *end)
{
    size_t total = 0, acc = 0;
    for (int l = lo; l < hi; l++)
        total += e->fwd[l].n_entries + e->bwd[l].n_entries;
    *begin = *end = hi;
    for (int l = lo; l < hi; l++) {
        size_t size = e->fwd[l].n_entries + e->bwd[l].n_entries;
        size_t owner = total ? (acc + size / 2) * (size_t)n / total : 0;
        acc += size;
        if (owner >= (size_t)t && *begin == hi)
            *begin = l;
        if (owner > (size_t)t) {
            *end = l;
            return;
        }
    }
}

static void layer_job_run(void *arg, int t, int n)
{
    const layer_job *J = arg;
    dfq_engine *e = J->engine;
    const dfq_net *net = e->net;
    int begin, end;
    if (!J->grad) {
        layer_share(e, 0, J->n_layers, t, n, &begin, &end);
        for (int l = begin; l < end; l++) {
            const float *params = dfq_net_layer_params(net, l);
            dfq_panels_pack(&e->fwd[l], &net->layers[l], params, e->wf[l], e->bf[l]);
            if (l > J->first)
                dfq_panels_pack(&e->bwd[l], &net->layers[l], params, e->wb[l], NULL);
        }
        return;
    }
    layer_share(e, J->first, J->n_layers, t, n, &begin, &end);
    workspace *w0 = &e->ws[0];
    int threads = dfq_pool_threads(e->pool);
    for (int l = begin; l < end; l++) {
        const dfq_layer *layer = &net->layers[l];
        size_t ne = 4 * e->fwd[l].n_entries;
        float *gb = w0->gbias + e->bias_offset[l];
        for (int k = 1; k < threads; k++) { /* thread order: ((t0 + t1) + t2) ... */
            const float *src = e->ws[k].gw[l], *srcb = e->ws[k].gbias + e->bias_offset[l];
            for (size_t i = 0; i < ne; i++)
                w0->gw[l][i] += src[i];
            for (size_t o = 0; o < layer->n_out; o++)
                gb[o] += srcb[o];
        }
        float *g = J->grad + net->param_offset[l];
        memset(g, 0, layer->n_weights * sizeof *g);
        dfq_panels_unpack_add(&e->fwd[l], w0->gw[l], g);
        memcpy(g + layer->n_weights, gb, layer->n_out * sizeof *g);
    }
}

/* Packs the parameters of layers [0, n_layers) (and the transposes of layers above
 * first_transposed) into panel order. */
static void pack_weights(dfq_engine *e, int n_layers, int first_transposed)
{
    layer_job J = {.engine = e, .n_layers = n_layers, .first = first_transposed, .grad = NULL};
    dfq_pool_run(e->pool, layer_job_run, &J);
}

int dfq_engine_forward(dfq_engine *engine, const float *inputs, size_t count, int n_layers,
                       float *outputs)
{
    if (!engine || !inputs || !outputs || n_layers < 1 || n_layers > engine->net->n_layers)
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_OK;
    pack_weights(engine, n_layers, engine->net->n_layers);
    job J = {.engine = engine, .kind = JOB_FORWARD, .inputs = inputs, .count = count,
             .n_layers = n_layers, .outputs = outputs};
    dfq_pool_run(engine->pool, engine_job, &J);
    return DFQ_OK;
}

int dfq_engine_gradient(dfq_engine *engine, const float *inputs, const float *targets,
                        size_t count, int first_trainable, float *grad, double *error)
{
    if (!engine || !inputs || first_trainable < 0 || first_trainable >= engine->net->n_layers)
        return DFQ_ERR_INVALID;
    const dfq_net *net = engine->net;
    if (!targets && dfq_net_inputs(net) != dfq_net_outputs(net))
        return DFQ_ERR_SIZE;
    pack_weights(engine, net->n_layers, grad ? first_trainable : net->n_layers);
    job J = {.engine = engine, .kind = JOB_GRADIENT, .inputs = inputs, .targets = targets,
             .count = count, .first_trainable = first_trainable, .want_grad = grad != NULL};
    if (count > 0)
        dfq_pool_run(engine->pool, engine_job, &J);
    int n = dfq_pool_threads(engine->pool);
    double total = 0.0;
    for (int t = 0; t < n && count > 0; t++)
        total += engine->ws[t].error;
    if (error)
        *error = total;
    if (!grad)
        return DFQ_OK;
    if (count == 0) {
        memset(grad, 0, net->n_params * sizeof *grad);
        return DFQ_OK;
    }
    memset(grad, 0, net->param_offset[first_trainable] * sizeof *grad);
    layer_job R = {.engine = engine, .n_layers = net->n_layers, .first = first_trainable, .grad = grad};
    dfq_pool_run(engine->pool, layer_job_run, &R);
    return DFQ_OK;
}
