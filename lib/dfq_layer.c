/* dfq_layer.c: connection tables of dense, receptive-field and convolution layers, and the
 * scalar logistic function; the batched kernels that run on these tables are dfq_kernel.c. */
#include "dfq_layer.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"


int dfq_layer_spec_check(const dfq_layer_spec *s)
{
    if (!s || s->in_w < 1 || s->in_h < 1 || s->out_w < 1 || s->out_h < 1)
        return DFQ_ERR_INVALID;
    if ((size_t)s->in_w * (size_t)s->in_h > (1u << 24) || (size_t)s->out_w * (size_t)s->out_h > (1u << 24))
        return DFQ_ERR_INVALID;
    switch (s->kind) {
    case DFQ_LAYER_DENSE:
        return s->window == 0 ? DFQ_OK : DFQ_ERR_INVALID;
    case DFQ_LAYER_RECEPTIVE:
    case DFQ_LAYER_CONV:
        return (s->window >= 1 && s->window % 2 == 1 && s->window <= 255) ? DFQ_OK : DFQ_ERR_INVALID;
    default:
        return DFQ_ERR_INVALID;
    }
}

/* Centre of output o's window: round(o (n_in - 1) / (n_out - 1)), halves rounded up. */
int dfq_layer_centre(int o, int n_out, int n_in)
{
    if (n_out == 1)
        return (n_in - 1) / 2;
    long num = 2L * o * (n_in - 1) + (n_out - 1);
    return (int)(num / (2L * (n_out - 1)));
}

void dfq_layer_window(int o, int n_out, int n_in, int window, int *lo, int *hi)
{
    int c = dfq_layer_centre(o, n_out, n_in), r = window / 2;
    *lo = c - r < 0 ? 0 : c - r;
    *hi = c + r > n_in - 1 ? n_in - 1 : c + r;
}

void dfq_layer_release(dfq_layer *layer)
{
    if (!layer)
        return;
    dfq_free(layer->row_start);
    dfq_free(layer->row_input);
    dfq_free(layer->row_weight);
    dfq_free(layer->col_start);
    dfq_free(layer->col_output);
    dfq_free(layer->col_weight);
    memset(layer, 0, sizeof *layer);
}

/* Number of connections of a checked spec (overflow-safe for checked sizes). A window's
 * size is its row span times its column span, so the sum over all outputs is the product
 * of the sums along each axis: O(out_w + out_h). */
static size_t count_connections(const dfq_layer_spec *s, size_t n_in, size_t n_out)
{
    if (s->kind == DFQ_LAYER_DENSE)
        return n_in * n_out;
    size_t rows = 0, cols = 0;
    for (int oy = 0; oy < s->out_h; oy++) {
        int ylo, yhi;
        dfq_layer_window(oy, s->out_h, s->in_h, s->window, &ylo, &yhi);
        rows += (size_t)(yhi - ylo + 1);
    }
    for (int ox = 0; ox < s->out_w; ox++) {
        int xlo, xhi;
        dfq_layer_window(ox, s->out_w, s->in_w, s->window, &xlo, &xhi);
        cols += (size_t)(xhi - xlo + 1);
    }
    return rows * cols;
}

int dfq_layer_spec_size(const dfq_layer_spec *spec, size_t *params, size_t *connections)
{
    *params = 0;
    *connections = 0;
    if (dfq_layer_spec_check(spec))
        return DFQ_ERR_INVALID;
    size_t n_in = (size_t)spec->in_w * (size_t)spec->in_h;
    size_t n_out = (size_t)spec->out_w * (size_t)spec->out_h;
    size_t n_conn = count_connections(spec, n_in, n_out);
    if (n_conn == 0 || n_conn >= UINT32_MAX)
        return DFQ_ERR_INVALID;
    size_t n_weights = spec->kind == DFQ_LAYER_CONV ? (size_t)spec->window * (size_t)spec->window : n_conn;
    *params = n_weights + n_out;
    *connections = n_conn;
    return DFQ_OK;
}

/* Fills the CSR tables (row_*) in canonical order. */
static void fill_rows(dfq_layer *L)
{
    const dfq_layer_spec *s = &L->spec;
    size_t k = 0;
    if (s->kind == DFQ_LAYER_DENSE) {
        for (size_t o = 0; o < L->n_out; o++) {
            L->row_start[o] = (uint32_t)k;
            for (size_t i = 0; i < L->n_in; i++, k++) {
                L->row_input[k] = (uint32_t)i;
                L->row_weight[k] = (uint32_t)k;
            }
        }
        L->row_start[L->n_out] = (uint32_t)k;
        return;
    }
    int r = s->window / 2;
    for (int oy = 0; oy < s->out_h; oy++) {
        int ylo, yhi, cy = dfq_layer_centre(oy, s->out_h, s->in_h);
        dfq_layer_window(oy, s->out_h, s->in_h, s->window, &ylo, &yhi);
        for (int ox = 0; ox < s->out_w; ox++) {
            int xlo, xhi, cx = dfq_layer_centre(ox, s->out_w, s->in_w);
            dfq_layer_window(ox, s->out_w, s->in_w, s->window, &xlo, &xhi);
            L->row_start[(size_t)oy * (size_t)s->out_w + (size_t)ox] = (uint32_t)k;
            for (int iy = ylo; iy <= yhi; iy++)
                for (int ix = xlo; ix <= xhi; ix++, k++) {
                    L->row_input[k] = (uint32_t)(iy * s->in_w + ix);
                    L->row_weight[k] = s->kind == DFQ_LAYER_CONV
                                           ? (uint32_t)((iy - cy + r) * s->window + (ix - cx + r))
                                           : (uint32_t)k;
                }
        }
    }
    L->row_start[L->n_out] = (uint32_t)k;
}

/* Builds the CSC tables (col_*) from the CSR ones; within an input, outputs ascend. */
static void fill_columns(dfq_layer *L)
{
    memset(L->col_start, 0, (L->n_in + 1) * sizeof *L->col_start);
    for (size_t k = 0; k < L->n_conn; k++)
        L->col_start[L->row_input[k] + 1]++;
    for (size_t i = 0; i < L->n_in; i++)
        L->col_start[i + 1] += L->col_start[i];
    for (size_t o = 0; o < L->n_out; o++)
        for (uint32_t k = L->row_start[o]; k < L->row_start[o + 1]; k++) {
            uint32_t slot = L->col_start[L->row_input[k]]++;
            L->col_output[slot] = (uint32_t)o;
            L->col_weight[slot] = L->row_weight[k];
        }
    for (size_t i = L->n_in; i > 0; i--) /* undo the shift left by the fill */
        L->col_start[i] = L->col_start[i - 1];
    L->col_start[0] = 0;
}

int dfq_layer_init(dfq_layer *L, const dfq_layer_spec *spec)
{
    memset(L, 0, sizeof *L);
    int rc = dfq_layer_spec_check(spec);
    if (rc)
        return rc;
    L->spec = *spec;
    L->n_in = (size_t)spec->in_w * (size_t)spec->in_h;
    L->n_out = (size_t)spec->out_w * (size_t)spec->out_h;
    L->n_conn = count_connections(spec, L->n_in, L->n_out);
    if (L->n_conn == 0 || L->n_conn >= UINT32_MAX)
        return DFQ_ERR_INVALID;
    L->n_weights = spec->kind == DFQ_LAYER_CONV ? (size_t)spec->window * (size_t)spec->window : L->n_conn;
    L->row_start = dfq_alloc((L->n_out + 1) * sizeof *L->row_start);
    L->row_input = dfq_alloc(L->n_conn * sizeof *L->row_input);
    L->row_weight = dfq_alloc(L->n_conn * sizeof *L->row_weight);
    L->col_start = dfq_alloc((L->n_in + 1) * sizeof *L->col_start);
    L->col_output = dfq_alloc(L->n_conn * sizeof *L->col_output);
    L->col_weight = dfq_alloc(L->n_conn * sizeof *L->col_weight);
    if (!L->row_start || !L->row_input || !L->row_weight || !L->col_start || !L->col_output ||
        !L->col_weight) {
        dfq_layer_release(L);
        return DFQ_ERR_NOMEM;
    }
    fill_rows(L);
    fill_columns(L);
    return DFQ_OK;
}

/* exp(x) for x in [-87, 87]: 2^n * p(r), r = x - n ln 2 in [-ln2/2, ln2/2], p the degree-6
 * Taylor polynomial (relative error < 2e-7). Written so that compilers vectorise it. The
 * clamp is min then max, as the vector kernels' (dfq_kernel_body.inc): a NaN becomes 87
 * (converting a NaN n to int below would be undefined). */
static inline float exp_approx(float x)
{
    x = x < 87.0f ? x : 87.0f;
    x = x > -87.0f ? x : -87.0f;
    /* round(x / ln 2): adding 1.5 * 2^23 rounds to an integer when the sum is a float; the
     * assignment to t makes it one where float arithmetic is done in double (FLT_EVAL_METHOD
     * 1, as on s390x; without it n kept the fraction and the encoder's codes were 1e-2 off) */
    float t = x * 1.44269504088896341f + 12582912.0f;
    float n = t - 12582912.0f;
    float r = x - n * 0.693145751953125f;
    r = r - n * 1.428606765330187e-06f;
    float p = 1.0f / 720.0f;
    p = p * r + 1.0f / 120.0f;
    p = p * r + 1.0f / 24.0f;
    p = p * r + 1.0f / 6.0f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    int32_t bits = ((int32_t)n + 127) << 23;
    float scale;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

/* v[n] <- 1 / (1 + exp(-v[n])) */
void dfq_sigmoid_inplace(float *restrict v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        v[i] = 1.0f / (1.0f + exp_approx(-v[i]));
}
