/* dfq_engine.c: the thread pool, per-thread workspaces and the chunked forward/backward
 * passes behind dfq_engine.h. */
#include "dfq_engine.h"

#include <string.h>
#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define DFQ_HAVE_MXCSR 1
#endif

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_pool.h"

typedef struct workspace {
    float **act;   /* [n_layers + 1]: act[l] is [units(l)][ld] */
    float **delta; /* [n_layers + 1]: delta[l] is [units(l)][ld] (delta[0] unused) */
    float *grad;   /* [n_params] */
    double error;
} workspace;

struct dfq_engine {
    const dfq_net *net;
    dfq_pool *pool;
    size_t chunk, ld;
    workspace *ws; /* [threads] */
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
    if (ws->delta)
        for (int l = 0; l <= n_layers; l++)
            dfq_free(ws->delta[l]);
    dfq_free(ws->act);
    dfq_free(ws->delta);
    dfq_free(ws->grad);
}

static int workspace_init(workspace *ws, const dfq_net *net, size_t ld)
{
    int L = net->n_layers;
    ws->act = dfq_calloc((size_t)L + 1, sizeof *ws->act);
    ws->delta = dfq_calloc((size_t)L + 1, sizeof *ws->delta);
    ws->grad = dfq_alloc(net->n_params * sizeof *ws->grad);
    if (!ws->act || !ws->delta || !ws->grad)
        return DFQ_ERR_NOMEM;
    for (int l = 0; l <= L; l++) {
        size_t floats = dfq_net_units(net, l) * ld;
        ws->act[l] = dfq_calloc(floats, sizeof(float));
        ws->delta[l] = l > 0 ? dfq_calloc(floats, sizeof(float)) : NULL;
        if (!ws->act[l] || (l > 0 && !ws->delta[l]))
            return DFQ_ERR_NOMEM;
    }
    return DFQ_OK;
}

void dfq_engine_destroy(dfq_engine *engine)
{
    if (!engine)
        return;
    if (engine->ws)
        for (int t = 0; t < dfq_pool_threads(engine->pool); t++)
            workspace_release(&engine->ws[t], engine->net->n_layers);
    dfq_free(engine->ws);
    dfq_pool_destroy(engine->pool);
    dfq_free(engine);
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
    e->chunk = chunk ? chunk : DFQ_ENGINE_DEFAULT_CHUNK;
    e->ld = (e->chunk + DFQ_LAYER_TILE - 1) / DFQ_LAYER_TILE * DFQ_LAYER_TILE;
    int rc = dfq_pool_create(&e->pool, threads);
    if (rc) {
        dfq_free(e);
        return rc;
    }
    int n = dfq_pool_threads(e->pool);
    e->ws = dfq_calloc((size_t)n, sizeof *e->ws);
    if (!e->ws) {
        dfq_engine_destroy(e);
        return DFQ_ERR_NOMEM;
    }
    for (int t = 0; t < n; t++)
        if ((rc = workspace_init(&e->ws[t], net, e->ld))) {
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

/* act [units][ld] <- columns 0..nb-1 from rows [nb][units] of src; padding columns zeroed. */
static void load_columns(float *restrict act, const float *restrict src, size_t nb, size_t units,
                         size_t ld)
{
    for (size_t i = 0; i < units; i++) {
        float *restrict row = act + i * ld;
        for (size_t b = 0; b < nb; b++)
            row[b] = src[b * units + i];
        for (size_t b = nb; b < ld; b++)
            row[b] = 0.0f;
    }
}

/* dst [nb][units] <- columns 0..nb-1 of act [units][ld]. */
static void store_columns(float *restrict dst, const float *restrict act, size_t nb, size_t units,
                          size_t ld)
{
    for (size_t b = 0; b < nb; b++)
        for (size_t i = 0; i < units; i++)
            dst[b * units + i] = act[i * ld + b];
}

/* delta [units][ld] = 2 (y - t) on columns < nb, 0 on padding; returns sum (y - t)^2.
 *   y [units][ld], targets [nb][units] */
static double output_delta(float *restrict delta, const float *restrict y,
                           const float *restrict targets, size_t nb, size_t units, size_t ld)
{
    double error = 0.0;
    for (size_t i = 0; i < units; i++) {
        const float *restrict yi = y + i * ld;
        float *restrict di = delta + i * ld;
        float row_error = 0.0f;
        for (size_t b = 0; b < nb; b++) {
            float diff = yi[b] - targets[b * units + i];
            di[b] = 2.0f * diff;
            row_error += diff * diff;
        }
        for (size_t b = nb; b < ld; b++)
            di[b] = 0.0f;
        error += row_error;
    }
    return error;
}

static void run_chunk(const job *J, workspace *ws, size_t first, size_t nb)
{
    const dfq_engine *e = J->engine;
    const dfq_net *net = e->net;
    const size_t ld = e->ld, n_in = dfq_net_inputs(net);
    int run = J->kind == JOB_FORWARD ? J->n_layers : net->n_layers;
    load_columns(ws->act[0], J->inputs + first * n_in, nb, n_in, ld);
    for (int l = 0; l < run; l++)
        dfq_layer_forward(&net->layers[l], dfq_net_layer_params(net, l), ws->act[l], ws->act[l + 1], ld);
    size_t n_out = dfq_net_units(net, run);
    if (J->kind == JOB_FORWARD) {
        store_columns(J->outputs + first * n_out, ws->act[run], nb, n_out, ld);
        return;
    }
    const float *targets = (J->targets ? J->targets : J->inputs) + first * n_out;
    ws->error += output_delta(ws->delta[run], ws->act[run], targets, nb, n_out, ld);
    if (!J->want_grad)
        return;
    for (int l = run - 1; l >= J->first_trainable; l--)
        dfq_layer_backward(&net->layers[l], dfq_net_layer_params(net, l), ws->act[l], ws->act[l + 1],
                           ws->delta[l + 1], l > J->first_trainable ? ws->delta[l] : NULL,
                           ws->grad + net->param_offset[l], ld);
}

static void engine_job(void *arg, int t, int n)
{
    const job *J = arg;
    dfq_engine *e = J->engine;
    workspace *ws = &e->ws[t];
#ifdef DFQ_HAVE_MXCSR
    unsigned int saved_csr = _mm_getcsr();
    _mm_setcsr(saved_csr | 0x8040); /* flush-to-zero | denormals-are-zero */
#endif
    size_t begin, end;
    dfq_pool_split(J->count, t, n, &begin, &end);
    if (J->kind == JOB_GRADIENT) {
        ws->error = 0.0;
        if (J->want_grad)
            memset(ws->grad, 0, e->net->n_params * sizeof *ws->grad);
    }
    for (size_t first = begin; first < end; first += e->chunk) {
        size_t nb = end - first < e->chunk ? end - first : e->chunk;
        run_chunk(J, ws, first, nb);
    }
#ifdef DFQ_HAVE_MXCSR
    _mm_setcsr(saved_csr);
#endif
}

int dfq_engine_forward(dfq_engine *engine, const float *inputs, size_t count, int n_layers,
                       float *outputs)
{
    if (!engine || !inputs || !outputs || n_layers < 1 || n_layers > engine->net->n_layers)
        return DFQ_ERR_INVALID;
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
    if (!targets && dfq_net_inputs(engine->net) != dfq_net_outputs(engine->net))
        return DFQ_ERR_SIZE;
    job J = {.engine = engine, .kind = JOB_GRADIENT, .inputs = inputs, .targets = targets,
             .count = count, .first_trainable = first_trainable, .want_grad = grad != NULL};
    dfq_pool_run(engine->pool, engine_job, &J);
    int n = dfq_pool_threads(engine->pool);
    double total = 0.0;
    for (int t = 0; t < n; t++)
        total += engine->ws[t].error;
    if (error)
        *error = total;
    if (grad) {
        size_t np = engine->net->n_params;
        memcpy(grad, engine->ws[0].grad, np * sizeof *grad);
        for (int t = 1; t < n; t++)
            for (size_t k = 0; k < np; k++)
                grad[k] += engine->ws[t].grad[k];
    }
    return DFQ_OK;
}
