/* dfq_encoder.c: the single-image layout of an encoder's weights and the encode calls
 * (dfq_encoder.h). */
#include "dfq_encoder.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_kernel.h"

#define BATCH_MIN 16 /* batches at least this large go through the engine */
#define ROW 32       /* floats per grid row in the row layout */

typedef enum layer_path { PATH_GRID, PATH_DENSE, PATH_GENERIC } layer_path;
typedef enum layout { FLAT, ROWS } layout; /* activations: n floats, or rows of ROW floats */

typedef struct enc_layer {
    layer_path path;
    layout in, out;
    dfq_enc_grid grid;   /* PATH_GRID */
    dfq_enc_dense dense; /* PATH_DENSE */
    int32_t *iy_lo, *n_dy, *idx;
    float *w, *bias, *wt;
} enc_layer;

struct dfq_encoder {
    dfq_net *net; /* own copy */
    dfq_engine *engine;
    const dfq_kernel_ops *ops;
    enc_layer *layers; /* [n_layers] */
    float *buf[2];     /* ping-pong activations, `floats` each */
    float *flat;       /* layout conversions */
    size_t floats;
};

static void layer_release(enc_layer *E)
{
    dfq_free(E->iy_lo);
    dfq_free(E->n_dy);
    dfq_free(E->idx);
    dfq_free(E->w);
    dfq_free(E->bias);
    dfq_free(E->wt);
}

void dfq_encoder_destroy(dfq_encoder *e)
{
    if (!e)
        return;
    if (e->layers)
        for (int l = 0; l < e->net->n_layers; l++)
            layer_release(&e->layers[l]);
    dfq_free(e->layers);
    dfq_free(e->buf[0]);
    dfq_free(e->buf[1]);
    dfq_free(e->flat);
    dfq_engine_destroy(e->engine);
    dfq_net_destroy(e->net);
    dfq_free(e);
}

/* Receptive-field / convolution layer with grids at most ROW wide: lanes over the output
 * columns of a row, 16 per segment; step (oy, s, dy, dx) multiplies lane ox by the weight
 * from input (iy_lo[oy] + dy, centre(ox) - r + dx), 0 where that input is outside ox's
 * clipped window. */
static int build_grid(enc_layer *E, const dfq_layer *L, const float *params)
{
    const dfq_layer_spec *s = &L->spec;
    const int nw = s->window, r = nw / 2, n_seg = (s->out_w + 15) / 16;
    size_t steps = 0;
    E->iy_lo = dfq_alloc((size_t)s->out_h * sizeof *E->iy_lo);
    E->n_dy = dfq_alloc((size_t)s->out_h * sizeof *E->n_dy);
    E->idx = dfq_alloc((size_t)n_seg * (size_t)nw * 16 * sizeof *E->idx);
    E->bias = dfq_alloc((size_t)s->out_h * (size_t)n_seg * 16 * sizeof *E->bias);
    if (!E->iy_lo || !E->n_dy || !E->idx || !E->bias)
        return DFQ_ERR_NOMEM;
    for (int oy = 0; oy < s->out_h; oy++) {
        int lo, hi;
        dfq_layer_window(oy, s->out_h, s->in_h, nw, &lo, &hi);
        E->iy_lo[oy] = lo;
        E->n_dy[oy] = hi - lo + 1;
        steps += (size_t)(hi - lo + 1) * (size_t)nw;
    }
    if (!(E->w = dfq_alloc(steps * (size_t)n_seg * 16 * sizeof *E->w)))
        return DFQ_ERR_NOMEM;
    for (int sg = 0; sg < n_seg; sg++)
        for (int dx = 0; dx < nw; dx++)
            for (int j = 0; j < 16; j++) {
                int ox = 16 * sg + j, ix = -1;
                if (ox < s->out_w)
                    ix = dfq_layer_centre(ox, s->out_w, s->in_w) - r + dx;
                E->idx[((size_t)sg * (size_t)nw + (size_t)dx) * 16 + (size_t)j] =
                    ix >= 0 && ix < s->in_w ? ix : 0;
            }
    float *w = E->w;
    for (int oy = 0; oy < s->out_h; oy++)
        for (int sg = 0; sg < n_seg; sg++) {
            float *b = E->bias + ((size_t)oy * (size_t)n_seg + (size_t)sg) * 16;
            for (int j = 0; j < 16; j++) {
                int ox = 16 * sg + j;
                b[j] = ox < s->out_w ? params[L->n_weights + (size_t)oy * (size_t)s->out_w + (size_t)ox] : 0.0f;
            }
            for (int dy = 0; dy < E->n_dy[oy]; dy++) {
                int iy = E->iy_lo[oy] + dy;
                for (int dx = 0; dx < nw; dx++, w += 16)
                    for (int j = 0; j < 16; j++) {
                        int ox = 16 * sg + j;
                        w[j] = 0.0f;
                        if (ox >= s->out_w)
                            continue;
                        int xlo, xhi, ix = dfq_layer_centre(ox, s->out_w, s->in_w) - r + dx;
                        dfq_layer_window(ox, s->out_w, s->in_w, nw, &xlo, &xhi);
                        if (ix < xlo || ix > xhi)
                            continue;
                        size_t o = (size_t)oy * (size_t)s->out_w + (size_t)ox;
                        size_t k = L->row_start[o] + (size_t)dy * (size_t)(xhi - xlo + 1) + (size_t)(ix - xlo);
                        if (k >= L->row_start[o + 1] || L->row_input[k] != (uint32_t)(iy * s->in_w + ix))
                            return DFQ_ERR_TOPOLOGY; /* tables not in canonical order */
                        w[j] = params[L->row_weight[k]];
                    }
            }
        }
    E->grid = (dfq_enc_grid){.out_h = s->out_h, .n_seg = n_seg, .window = nw, .iy_lo = E->iy_lo,
                             .n_dy = E->n_dy, .idx = E->idx, .w = E->w, .bias = E->bias};
    return DFQ_OK;
}

/* Dense layer: wt[i][16 n_vec] = W[o][i], outputs padded with zeros to 4 vectors' multiple. */
static int build_dense(enc_layer *E, const dfq_layer *L, const float *params)
{
    size_t n_vec = (L->n_out + 63) / 64 * 4, stride = 16 * n_vec;
    E->wt = dfq_calloc(L->n_in * stride, sizeof *E->wt);
    E->bias = dfq_calloc(stride, sizeof *E->bias);
    if (!E->wt || !E->bias)
        return DFQ_ERR_NOMEM;
    for (size_t o = 0; o < L->n_out; o++) {
        for (size_t i = 0; i < L->n_in; i++)
            E->wt[i * stride + o] = params[o * L->n_in + i];
        E->bias[o] = params[L->n_weights + o];
    }
    E->dense = (dfq_enc_dense){.n_in = L->n_in, .n_vec = n_vec, .wt = E->wt, .bias = E->bias};
    return DFQ_OK;
}

int dfq_encoder_create(dfq_encoder **out, const dfq_net *net, int threads)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!net || threads < 0)
        return DFQ_ERR_INVALID;
    dfq_encoder *e = dfq_calloc(1, sizeof *e);
    if (!e)
        return DFQ_ERR_NOMEM;
    e->ops = dfq_kernel_ops_get(DFQ_ISA_AUTO);
    int rc = dfq_net_slice(&e->net, net, 0, net->n_layers);
    if (rc) {
        dfq_free(e);
        return rc;
    }
    int n = e->net->n_layers;
    e->layers = dfq_calloc((size_t)n, sizeof *e->layers);
    if (!e->layers)
        rc = DFQ_ERR_NOMEM;
    size_t floats = 16;
    for (int l = 0; l < n && !rc; l++) {
        const dfq_layer *L = &e->net->layers[l];
        const dfq_layer_spec *s = &L->spec;
        enc_layer *E = &e->layers[l];
        const float *params = dfq_net_layer_params(e->net, l);
        if (s->kind != DFQ_LAYER_DENSE && s->in_w <= ROW && s->out_w <= ROW) {
            E->path = PATH_GRID;
            E->in = E->out = ROWS;
            rc = build_grid(E, L, params);
        } else if (s->kind == DFQ_LAYER_DENSE) {
            E->path = PATH_DENSE;
            E->in = E->out = FLAT;
            rc = build_dense(E, L, params);
        } else {
            E->path = PATH_GENERIC;
            E->in = E->out = FLAT;
        }
        size_t need_in = (size_t)(s->in_h + 1) * ROW + L->n_in, need_out = (size_t)(s->out_h + 1) * ROW + L->n_out + 64;
        floats = need_in > floats ? need_in : floats;
        floats = need_out > floats ? need_out : floats;
    }
    if (!rc) {
        e->floats = (floats + 15) / 16 * 16;
        e->buf[0] = dfq_calloc(e->floats, sizeof(float));
        e->buf[1] = dfq_calloc(e->floats, sizeof(float));
        e->flat = dfq_calloc(e->floats, sizeof(float));
        if (!e->buf[0] || !e->buf[1] || !e->flat)
            rc = DFQ_ERR_NOMEM;
    }
    if (!rc)
        rc = dfq_engine_create(&e->engine, e->net, threads, 0);
    if (rc) {
        dfq_encoder_destroy(e);
        return rc;
    }
    *out = e;
    return DFQ_OK;
}

int dfq_encoder_set_isa(dfq_encoder *e, dfq_kernel_isa isa)
{
    const dfq_kernel_ops *ops = e ? dfq_kernel_ops_get(isa) : NULL;
    if (!ops)
        return DFQ_ERR_INVALID;
    e->ops = ops;
    return dfq_engine_set_isa(e->engine, isa);
}

dfq_kernel_isa dfq_encoder_isa(const dfq_encoder *e)
{
    return e->ops->isa;
}

size_t dfq_encoder_inputs(const dfq_encoder *e)
{
    return dfq_net_inputs(e->net);
}

size_t dfq_encoder_outputs(const dfq_encoder *e)
{
    return dfq_net_outputs(e->net);
}

/* rows [h][ROW] <-> flat [h w] for a grid of w x h units */
static void flat_to_rows(const float *flat, float *rows, int w, int h)
{
    for (int y = 0; y < h; y++)
        memcpy(rows + (size_t)y * ROW, flat + (size_t)y * (size_t)w, (size_t)w * sizeof *rows);
}

static void rows_to_flat(const float *rows, float *flat, int w, int h)
{
    for (int y = 0; y < h; y++)
        memcpy(flat + (size_t)y * (size_t)w, rows + (size_t)y * ROW, (size_t)w * sizeof *flat);
}

/* y[n_out] = sigmoid(bias + W x) by the connection lists, x [n_in] */
static void generic_layer(const dfq_layer *L, const float *params, const float *x, float *y)
{
    for (size_t o = 0; o < L->n_out; o++) {
        float s = params[L->n_weights + o];
        for (uint32_t k = L->row_start[o]; k < L->row_start[o + 1]; k++)
            s += params[L->row_weight[k]] * x[L->row_input[k]];
        y[o] = s;
    }
    dfq_sigmoid_inplace(y, L->n_out);
}

int dfq_encoder_encode(dfq_encoder *e, const float *image, float *code)
{
    if (!e || !image || !code)
        return DFQ_ERR_INVALID;
    const dfq_net *net = e->net;
    const float *x = image;
    layout cur = FLAT;
    int b = 0;
    for (int l = 0; l < net->n_layers; l++) {
        const dfq_layer *L = &net->layers[l];
        const enc_layer *E = &e->layers[l];
        if (E->in != cur) { /* convert x into the layout this layer reads */
            float *dst = cur == FLAT ? e->buf[b] : e->flat;
            if (cur == FLAT)
                flat_to_rows(x, dst, L->spec.in_w, L->spec.in_h);
            else
                rows_to_flat(x, dst, L->spec.in_w, L->spec.in_h);
            if (cur == FLAT)
                b = 1 - b;
            x = dst;
        }
        float *y = e->buf[b];
        b = 1 - b;
        switch (E->path) {
        case PATH_GRID:
            e->ops->enc_grid(&E->grid, x, y);
            break;
        case PATH_DENSE:
            e->ops->enc_dense(&E->dense, x, y);
            break;
        default:
            generic_layer(L, dfq_net_layer_params(net, l), x, y);
        }
        x = y;
        cur = E->out;
    }
    const dfq_layer_spec *last = &net->layers[net->n_layers - 1].spec;
    if (cur == ROWS)
        rows_to_flat(x, code, last->out_w, last->out_h);
    else
        memcpy(code, x, dfq_net_outputs(net) * sizeof *code);
    return DFQ_OK;
}

int dfq_encoder_encode_batch(dfq_encoder *e, const float *images, size_t count, float *codes)
{
    if (!e || (count && (!images || !codes)))
        return DFQ_ERR_INVALID;
    if (count >= BATCH_MIN)
        return dfq_engine_forward(e->engine, images, count, e->net->n_layers, codes);
    size_t n_in = dfq_net_inputs(e->net), n_out = dfq_net_outputs(e->net);
    for (size_t i = 0; i < count; i++)
        dfq_encoder_encode(e, images + i * n_in, codes + i * n_out);
    return DFQ_OK;
}
