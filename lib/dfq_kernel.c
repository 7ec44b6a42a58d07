/* dfq_kernel.c: run-time choice of instruction set, the panels of a layer (dfq_kernel.h),
 * and the kernel body compiled once per instruction set. */
#include "dfq_kernel.h"

#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define DFQ_KERNEL_X86 1
#include <immintrin.h>
#endif

/* ---- the kernels, once per instruction set -------------------------------------------- */

#define KISA 1
#define K(name) name##_portable
#include "dfq_kernel_body.inc"
#undef K
#undef KISA

#ifdef DFQ_KERNEL_X86
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#define KISA 2
#define K(name) name##_avx2
#include "dfq_kernel_body.inc"
#undef K
#undef KISA
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
#define KISA 3
#define K(name) name##_avx512
#include "dfq_kernel_body.inc"
#undef K
#undef KISA
#pragma GCC pop_options
#endif

/* ---- instruction sets ----------------------------------------------------------------- */

static const char *const isa_names[] = {"auto", "portable", "avx2", "avx512"};

const char *dfq_kernel_isa_name(dfq_kernel_isa isa)
{
    return (int)isa >= 0 && (int)isa < 4 ? isa_names[isa] : "unknown";
}

int dfq_kernel_isa_parse(const char *text)
{
    if (!text)
        return -1;
    for (int i = 0; i < 4; i++)
        if (strcmp(text, isa_names[i]) == 0)
            return i;
    return -1;
}

int dfq_kernel_isa_supported(dfq_kernel_isa isa)
{
    switch (isa) {
    case DFQ_ISA_AUTO:
    case DFQ_ISA_PORTABLE:
        return 1;
#ifdef DFQ_KERNEL_X86
    case DFQ_ISA_AVX2:
        return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case DFQ_ISA_AVX512:
        return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") &&
               __builtin_cpu_supports("fma");
#endif
    default:
        return 0;
    }
}

dfq_kernel_isa dfq_kernel_isa_best(void)
{
    int forced = dfq_kernel_isa_parse(getenv("DFQ_ISA"));
    if (forced > DFQ_ISA_AUTO && dfq_kernel_isa_supported((dfq_kernel_isa)forced))
        return (dfq_kernel_isa)forced;
    if (dfq_kernel_isa_supported(DFQ_ISA_AVX512))
        return DFQ_ISA_AVX512;
    if (dfq_kernel_isa_supported(DFQ_ISA_AVX2))
        return DFQ_ISA_AVX2;
    return DFQ_ISA_PORTABLE;
}

const dfq_kernel_ops *dfq_kernel_ops_get(dfq_kernel_isa isa)
{
    if (isa == DFQ_ISA_AUTO)
        isa = dfq_kernel_isa_best();
    if (!dfq_kernel_isa_supported(isa))
        return NULL;
    switch (isa) {
#ifdef DFQ_KERNEL_X86
    case DFQ_ISA_AVX2:
        return &ops_avx2;
    case DFQ_ISA_AVX512:
        return &ops_avx512;
#endif
    default:
        return &ops_portable;
    }
}

/* ---- panels ----------------------------------------------------------------------------- */

void dfq_panels_release(dfq_panels *P)
{
    if (!P)
        return;
    dfq_free(P->start);
    dfq_free(P->input);
    dfq_free(P->out);
    dfq_free(P->src);
    memset(P, 0, sizeof *P);
}

/* The connections of one "output" of the (possibly transposed) layer. */
typedef struct conn_view {
    const uint32_t *start, *other, *weight;
} conn_view;

/* Block shapes tried: (bw, bh) with bw * bh = 4. */
static const int shapes[3][2] = {{2, 2}, {4, 1}, {1, 4}};

/* Collects the outputs of block (bx, by) of shape (bw, bh) over a gw x gh grid into outs[4]
 * (DFQ_KERNEL_NONE for missing ones); returns how many exist. */
static int block_outputs(int bx, int by, int bw, int bh, int gw, int gh, uint32_t outs[4])
{
    int n = 0, r = 0;
    for (int y = 0; y < bh; y++)
        for (int x = 0; x < bw; x++, r++) {
            int ox = bx * bw + x, oy = by * bh + y;
            if (ox < gw && oy < gh) {
                outs[r] = (uint32_t)(oy * gw + ox);
                n++;
            } else
                outs[r] = DFQ_KERNEL_NONE;
        }
    return n;
}

/* The number of distinct inputs of the outputs outs[4], using stamp[n_inputs] (marks equal
 * to `mark` mean seen); the inputs are appended to list when list is not NULL. */
static size_t block_union(const conn_view *cv, const uint32_t outs[4], uint32_t *stamp,
                          uint32_t mark, uint32_t *list)
{
    size_t n = 0;
    for (int r = 0; r < 4; r++) {
        if (outs[r] == DFQ_KERNEL_NONE)
            continue;
        for (uint32_t k = cv->start[outs[r]]; k < cv->start[outs[r] + 1]; k++) {
            uint32_t i = cv->other[k];
            if (stamp[i] != mark) {
                stamp[i] = mark;
                if (list)
                    list[n] = i;
                n++;
            }
        }
    }
    return n;
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

int dfq_panels_build(dfq_panels *P, const dfq_layer *L, int transposed)
{
    memset(P, 0, sizeof *P);
    const dfq_layer_spec *s = &L->spec;
    conn_view cv;
    int gw, gh;
    if (!transposed) {
        cv = (conn_view){L->row_start, L->row_input, L->row_weight};
        P->n_in = L->n_in;
        P->n_out = L->n_out;
        gw = s->out_w;
        gh = s->out_h;
    } else {
        cv = (conn_view){L->col_start, L->col_output, L->col_weight};
        P->n_in = L->n_out;
        P->n_out = L->n_in;
        gw = s->in_w;
        gh = s->in_h;
    }
    uint32_t *stamp = dfq_alloc((P->n_in + 1) * sizeof *stamp);
    uint32_t *slot = dfq_alloc((P->n_in + 1) * sizeof *slot);
    if (!stamp || !slot) {
        dfq_free(stamp);
        dfq_free(slot);
        return DFQ_ERR_NOMEM;
    }
    /* Pick the block shape with the fewest entries (rounded up to multiples of 4). */
    uint32_t mark = 0;
    memset(stamp, 0xff, (P->n_in + 1) * sizeof *stamp);
    int best = 0;
    size_t best_entries = SIZE_MAX, best_panels = 0;
    for (int sh = 0; sh < 3; sh++) {
        int bw = shapes[sh][0], bh = shapes[sh][1];
        int nbx = (gw + bw - 1) / bw, nby = (gh + bh - 1) / bh;
        size_t entries = 0, panels = 0;
        for (int by = 0; by < nby; by++)
            for (int bx = 0; bx < nbx; bx++) {
                uint32_t outs[4];
                block_outputs(bx, by, bw, bh, gw, gh, outs);
                size_t n = block_union(&cv, outs, stamp, mark++, NULL);
                entries += (n + 3) / 4 * 4;
                panels++;
            }
        if (entries < best_entries) {
            best_entries = entries;
            best_panels = panels;
            best = sh;
        }
    }
    P->n_panels = best_panels;
    P->n_entries = best_entries;
    P->start = dfq_alloc((P->n_panels + 1) * sizeof *P->start);
    P->input = dfq_alloc(P->n_entries * sizeof *P->input);
    P->out = dfq_alloc(P->n_panels * 4 * sizeof *P->out);
    P->src = dfq_alloc(P->n_entries * 4 * sizeof *P->src);
    if (!P->start || !P->input || !P->out || !P->src || P->n_entries >= UINT32_MAX / 4) {
        dfq_free(stamp);
        dfq_free(slot);
        dfq_panels_release(P);
        return DFQ_ERR_NOMEM;
    }
    int bw = shapes[best][0], bh = shapes[best][1];
    int nbx = (gw + bw - 1) / bw, nby = (gh + bh - 1) / bh;
    size_t p = 0, e = 0;
    memset(stamp, 0xff, (P->n_in + 1) * sizeof *stamp);
    for (int by = 0; by < nby; by++)
        for (int bx = 0; bx < nbx; bx++, p++) {
            uint32_t outs[4];
            block_outputs(bx, by, bw, bh, gw, gh, outs);
            P->start[p] = (uint32_t)e;
            size_t n = block_union(&cv, outs, stamp, mark++, P->input + e);
            qsort(P->input + e, n, sizeof *P->input, cmp_u32);
            size_t padded = (n + 3) / 4 * 4;
            for (size_t k = n; k < padded; k++)
                P->input[e + k] = (uint32_t)P->n_in; /* the spare row */
            for (size_t k = 0; k < n; k++)
                slot[P->input[e + k]] = (uint32_t)k;
            for (size_t k = 0; k < padded * 4; k++)
                P->src[4 * e + k] = DFQ_KERNEL_NONE;
            for (int r = 0; r < 4; r++) {
                P->out[4 * p + (size_t)r] = outs[r] != DFQ_KERNEL_NONE ? outs[r]
                                                                   : (uint32_t)(P->n_out + (size_t)r);
                if (outs[r] == DFQ_KERNEL_NONE)
                    continue;
                for (uint32_t k = cv.start[outs[r]]; k < cv.start[outs[r] + 1]; k++)
                    P->src[4 * (e + slot[cv.other[k]]) + (size_t)r] = cv.weight[k];
            }
            e += padded;
        }
    P->start[p] = (uint32_t)e;
    dfq_free(stamp);
    dfq_free(slot);
    return DFQ_OK;
}

void dfq_panels_pack(const dfq_panels *P, const dfq_layer *L, const float *params, float *Wp,
                     float *bias)
{
    const size_t n = 4 * P->n_entries;
    for (size_t k = 0; k < n; k++)
        Wp[k] = P->src[k] == DFQ_KERNEL_NONE ? 0.0f : params[P->src[k]];
    if (bias)
        for (size_t k = 0; k < 4 * P->n_panels; k++)
            bias[k] = P->out[k] < P->n_out ? params[L->n_weights + P->out[k]] : 0.0f;
}

void dfq_panels_unpack_add(const dfq_panels *P, const float *gWp, float *grad)
{
    const size_t n = 4 * P->n_entries;
    for (size_t k = 0; k < n; k++)
        if (P->src[k] != DFQ_KERNEL_NONE)
            grad[P->src[k]] += gWp[k];
}
