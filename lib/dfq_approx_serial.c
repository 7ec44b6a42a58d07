/* dfq_approx_serial.c: the byte format of a dfq_approx (layout in dfq_approx.h): writing,
 * and reading with every field checked before anything is allocated. */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx_internal.h"
#include "dfq_crc32.h"
#include "dfq_error.h"

_Static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE 754 binary32/64 expected");

enum { HEADER_BYTES = 32, CRC_BYTES = 4 };
static const unsigned char magic[4] = {'D', 'F', 'Q', 'A'};

typedef struct writer {
    unsigned char *p;
} writer;

static void put_u32(writer *w, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        *w->p++ = (unsigned char)(v >> (8 * i));
}
static void put_u64(writer *w, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        *w->p++ = (unsigned char)(v >> (8 * i));
}
static void put_f32(writer *w, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    put_u32(w, u);
}
static void put_f64(writer *w, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    put_u64(w, u);
}

typedef struct reader {
    const unsigned char *p, *end;
    int bad;
} reader;

static int need(reader *r, uint64_t bytes)
{
    if (r->bad || (uint64_t)(r->end - r->p) < bytes) {
        r->bad = 1;
        return 0;
    }
    return 1;
}
static uint32_t get_u32(reader *r)
{
    if (!need(r, 4))
        return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)*r->p++ << (8 * i);
    return v;
}
static uint64_t get_u64(reader *r)
{
    if (!need(r, 8))
        return 0;
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v |= (uint64_t)*r->p++ << (8 * i);
    return v;
}
static float get_f32(reader *r)
{
    uint32_t u = get_u32(r);
    float v;
    memcpy(&v, &u, 4);
    return v;
}
static double get_f64(reader *r)
{
    uint64_t u = get_u64(r);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

size_t dfq_approx_serialized_size(const dfq_approx *q)
{
    size_t s = HEADER_BYTES;
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        s += q->dim * 12;
        break;
    case DFQ_APPROX_IRREGULAR:
        s += 8 + q->regions * q->dim * 4;
        break;
    case DFQ_APPROX_KERNEL:
        s += 32 + q->regions * q->dim * 4 + q->regions;
        break;
    }
    return s + q->params * 12 + CRC_BYTES;
}

int dfq_approx_serialize(const dfq_approx *q, void *buf, size_t cap, size_t *written)
{
    if (!q || !buf)
        return DFQ_ERR_INVALID;
    size_t size = dfq_approx_serialized_size(q);
    if (cap < size)
        return DFQ_ERR_SIZE;
    writer w = {buf};
    memcpy(w.p, magic, 4);
    w.p += 4;
    put_u32(&w, DFQ_APPROX_FORMAT_VERSION);
    put_u64(&w, size);
    put_u32(&w, (uint32_t)q->kind);
    put_u32(&w, (uint32_t)q->dim);
    put_u32(&w, (uint32_t)q->actions);
    put_u32(&w, (uint32_t)q->unhit);
    switch (q->kind) {
    case DFQ_APPROX_GRID:
        for (size_t i = 0; i < q->dim; i++)
            put_u32(&w, (uint32_t)q->cells[i]);
        for (size_t i = 0; i < q->dim; i++)
            put_f32(&w, q->lo[i]);
        for (size_t i = 0; i < q->dim; i++)
            put_f32(&w, q->hi[i]);
        break;
    case DFQ_APPROX_IRREGULAR:
        put_u64(&w, q->regions);
        for (size_t i = 0; i < q->regions * q->dim; i++)
            put_f32(&w, q->centres[i]);
        break;
    case DFQ_APPROX_KERNEL:
        put_f64(&w, q->bandwidth);
        put_f64(&w, q->cutoff);
        put_u32(&w, (uint32_t)q->max_neighbours);
        put_u32(&w, 0);
        put_u64(&w, q->regions);
        for (size_t i = 0; i < q->regions * q->dim; i++)
            put_f32(&w, q->support[i]);
        memcpy(w.p, q->support_action, q->regions);
        w.p += q->regions;
        break;
    }
    for (size_t p = 0; p < q->params; p++)
        put_f64(&w, q->theta[p]);
    for (size_t p = 0; p < q->params; p++)
        put_u32(&w, q->hits[p]);
    put_u32(&w, dfq_crc32(0, buf, size - CRC_BYTES));
    if (written)
        *written = size;
    return DFQ_OK;
}

/* Parses the body after the header (CRC already verified). */
static int parse_body(reader *r, dfq_approx_kind kind, size_t dim, size_t actions,
                      dfq_approx_unhit unhit, uint64_t total, dfq_approx **out)
{
    dfq_approx *q = NULL;
    int rc = DFQ_OK;
    if (kind == DFQ_APPROX_GRID) {
        size_t cells[DFQ_APPROX_MAX_DIM];
        float lo[DFQ_APPROX_MAX_DIM], hi[DFQ_APPROX_MAX_DIM];
        for (size_t i = 0; i < dim; i++)
            cells[i] = get_u32(r);
        for (size_t i = 0; i < dim; i++)
            lo[i] = get_f32(r);
        for (size_t i = 0; i < dim; i++)
            hi[i] = get_f32(r);
        if (r->bad)
            return DFQ_ERR_MALFORMED;
        /* The parameters must fit in the bytes that follow: no allocation beyond what the
         * input itself can justify. */
        uint64_t params = actions;
        for (size_t i = 0; i < dim; i++) {
            if (cells[i] < 1 || params > UINT32_MAX / cells[i])
                return DFQ_ERR_MALFORMED;
            params *= cells[i];
        }
        if (!need(r, params * 12))
            return DFQ_ERR_MALFORMED;
        rc = dfq_approx_create_grid(&q, dim, actions, cells, lo, hi);
    } else if (kind == DFQ_APPROX_IRREGULAR) {
        uint64_t k = get_u64(r);
        if (r->bad || k < 1 || k > UINT32_MAX / actions ||
            !need(r, k * dim * 4 + k * actions * 12))
            return DFQ_ERR_MALFORMED;
        float *centres = dfq_alloc((size_t)k * dim * sizeof *centres);
        if (!centres)
            return DFQ_ERR_NOMEM;
        for (size_t i = 0; i < k * dim; i++)
            centres[i] = get_f32(r);
        rc = dfq_approx_create_irregular(&q, dim, actions, (size_t)k, centres);
        dfq_free(centres);
    } else {
        double bandwidth = get_f64(r), cutoff = get_f64(r);
        uint32_t maxn = get_u32(r), reserved = get_u32(r);
        uint64_t n = get_u64(r);
        if (r->bad || reserved != 0 || n > UINT32_MAX || !need(r, n * dim * 4 + n + n * 12))
            return DFQ_ERR_MALFORMED;
        rc = dfq_approx_create_kernel(&q, dim, actions, bandwidth, cutoff, maxn);
        if (rc == DFQ_OK) {
            float *z = dfq_alloc((size_t)n * dim * sizeof *z);
            uint8_t *a = dfq_alloc((size_t)n);
            uint32_t *group = dfq_alloc((size_t)n * sizeof *group);
            if (!z || !a || !group)
                rc = DFQ_ERR_NOMEM;
            for (size_t i = 0; rc == DFQ_OK && i < n * dim; i++)
                z[i] = get_f32(r);
            if (rc == DFQ_OK) {
                memcpy(a, r->p, (size_t)n);
                r->p += n;
                rc = dfq_approx_bind(q, z, a, (size_t)n, group);
            }
            dfq_free(z);
            dfq_free(a);
            dfq_free(group);
        }
    }
    if (rc == DFQ_ERR_INVALID)
        rc = DFQ_ERR_MALFORMED;
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    if (dfq_approx_serialized_size(q) != total || !need(r, (uint64_t)q->params * 12)) {
        dfq_approx_destroy(q);
        return DFQ_ERR_MALFORMED;
    }
    for (size_t p = 0; p < q->params; p++) {
        q->theta[p] = get_f64(r);
        if (!isfinite(q->theta[p]))
            rc = DFQ_ERR_MALFORMED;
    }
    for (size_t p = 0; p < q->params; p++) {
        uint32_t h = get_u32(r);
        if (q->kind == DFQ_APPROX_KERNEL && h != 1)
            rc = DFQ_ERR_MALFORMED;
        q->hits[p] = h;
    }
    q->unhit = unhit;
    if (rc == DFQ_OK && q->kind != DFQ_APPROX_KERNEL)
        rc = dfq_approx_refresh_cells(q, q->hits, q->informed, q->src);
    if (rc < 0) {
        dfq_approx_destroy(q);
        return rc;
    }
    dfq_approx_fill(q);
    *out = q;
    return DFQ_OK;
}

int dfq_approx_deserialize(dfq_approx **out, const void *buf, size_t len, size_t *consumed)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!buf)
        return DFQ_ERR_INVALID;
    const unsigned char *b = buf;
    if (len < 4)
        return DFQ_ERR_TRUNCATED;
    if (memcmp(b, magic, 4) != 0)
        return DFQ_ERR_BAD_MAGIC;
    if (len < 16)
        return DFQ_ERR_TRUNCATED;
    reader r = {b + 4, b + len, 0};
    uint32_t version = get_u32(&r);
    uint64_t total = get_u64(&r);
    if (version != DFQ_APPROX_FORMAT_VERSION)
        return DFQ_ERR_VERSION;
    if (total < HEADER_BYTES + CRC_BYTES)
        return DFQ_ERR_MALFORMED;
    if (total > len)
        return DFQ_ERR_TRUNCATED;
    uint32_t stored = (uint32_t)b[total - 4] | (uint32_t)b[total - 3] << 8 |
                      (uint32_t)b[total - 2] << 16 | (uint32_t)b[total - 1] << 24;
    if (dfq_crc32(0, b, (size_t)total - CRC_BYTES) != stored)
        return DFQ_ERR_CHECKSUM;
    r.end = b + total - CRC_BYTES;
    uint32_t kind = get_u32(&r), dim = get_u32(&r), actions = get_u32(&r);
    uint32_t unhit = get_u32(&r);
    if (r.bad || (unhit != DFQ_UNHIT_NEAREST && unhit != DFQ_UNHIT_ZERO) ||
        dfq_approx_check_dims(dim, actions) < 0 ||
        (kind != DFQ_APPROX_GRID && kind != DFQ_APPROX_IRREGULAR && kind != DFQ_APPROX_KERNEL))
        return DFQ_ERR_MALFORMED;
    dfq_approx *q = NULL;
    int rc = parse_body(&r, (dfq_approx_kind)kind, dim, actions, (dfq_approx_unhit)unhit, total, &q);
    if (rc < 0)
        return rc;
    if (r.bad || r.p != r.end) {
        dfq_approx_destroy(q);
        return DFQ_ERR_MALFORMED;
    }
    *out = q;
    if (consumed)
        *consumed = (size_t)total;
    return DFQ_OK;
}
