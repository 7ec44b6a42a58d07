/* dfq_transfer.c: the model transfer protocol's two ends (dfq_transfer.h). */
#include "dfq_transfer.h"

#include <stdlib.h>
#include <string.h>

#include "dfq_crc32.h"
#include "dfq_error.h"

uint32_t dfq_transfer_file_crc(const uint8_t *file, size_t size)
{
    return size >= 4 ? dfq_crc32(0, file, size - 4) : 0;
}

int dfq_transfer_serve(const dfq_transfer_model *m, const dfq_model_request_t *r, int64_t utime,
                       dfq_transfer_publish_fn publish, void *user, int *published)
{
    return dfq_transfer_serve_recent(m, NULL, r, utime, 0, publish, user, published);
}

int dfq_transfer_serve_recent(const dfq_transfer_model *m, dfq_transfer_recent *recent, const dfq_model_request_t *r,
                              int64_t utime, int64_t now_us, dfq_transfer_publish_fn publish, void *user,
                              int *published)
{
    if (published)
        *published = 0;
    if (r->offset < 0 || r->length < 1)
        return DFQ_TRANSFER_BAD_RANGE;
    if (!m || !m->data || r->model_id != m->id || r->offset >= (int64_t)m->size)
        return DFQ_TRANSFER_NOT_LATEST;
    if (recent && recent->id != m->id) {
        memset(recent->sent_us, 0, sizeof recent->sent_us);
        recent->id = m->id;
    }
    int64_t length = r->length < DFQ_MODEL_REQUEST_T_MAX_LENGTH ? r->length : DFQ_MODEL_REQUEST_T_MAX_LENGTH;
    int64_t end = r->offset + length;
    if (end > (int64_t)m->size)
        end = (int64_t)m->size;
    for (int64_t o = r->offset; o < end; o += DFQ_TRANSFER_CHUNK_BYTES) {
        int64_t n = end - o < DFQ_TRANSFER_CHUNK_BYTES ? end - o : DFQ_TRANSFER_CHUNK_BYTES;
        /* a chunk off the grid (an offset not a multiple of the chunk size) is never remembered */
        int64_t k = o % DFQ_TRANSFER_CHUNK_BYTES == 0 ? o / DFQ_TRANSFER_CHUNK_BYTES : -1;
        if (recent && k >= 0 && k < DFQ_TRANSFER_MAX_CHUNKS && recent->sent_us[k] &&
            now_us - recent->sent_us[k] < DFQ_TRANSFER_RESEND_US) {
            recent->skipped++;
            continue;
        }
        dfq_model_chunk_t c;
        memset(&c, 0, sizeof c);
        c.utime = utime;
        c.model_id = m->id;
        c.model_size = (int32_t)m->size;
        c.model_checksum = m->crc;
        c.offset = (int32_t)o;
        c.size = (int32_t)n;
        c.data = (uint8_t *)(m->data + o);
        if (publish(user, &c) != 0)
            continue;
        if (published)
            (*published)++;
        if (recent && k >= 0 && k < DFQ_TRANSFER_MAX_CHUNKS) {
            recent->sent_us[k] = now_us;
            recent->sent++;
        }
    }
    return DFQ_TRANSFER_SERVED;
}

void dfq_transfer_rx_init(dfq_transfer_rx *rx)
{
    memset(rx, 0, sizeof *rx);
}

void dfq_transfer_rx_reset(dfq_transfer_rx *rx)
{
    free(rx->buf);
    free(rx->have);
    rx->buf = rx->have = NULL;
    rx->id = 0;
    rx->got = rx->chunks = 0;
}

void dfq_transfer_rx_give_up(dfq_transfer_rx *rx)
{
    rx->bad_id = rx->id;
    dfq_transfer_rx_reset(rx);
}

/* The next range to ask for: from the first chunk still missing at or after next_request,
 * or once past the end from the first chunk still missing (chunks another receiver asked for
 * are not asked for again). */
static void next_range(dfq_transfer_rx *rx, int64_t now_us, dfq_model_request_t *req)
{
    int32_t k = rx->next_request;
    while (k < rx->chunks && rx->have[k])
        k++;
    if (k >= rx->chunks) {
        k = 0;
        while (k < rx->chunks && rx->have[k])
            k++;
    }
    rx->next_request = k;
    *req = (dfq_model_request_t){0, rx->id, rx->next_request * DFQ_TRANSFER_CHUNK_BYTES, DFQ_TRANSFER_REQUEST_BYTES};
    rx->next_request += DFQ_TRANSFER_REQUEST_CHUNKS;
    rx->progress_us = now_us;
}

int dfq_transfer_rx_pump(dfq_transfer_rx *rx, int64_t id, int32_t size, uint32_t crc, int64_t have_id,
                         int64_t now_us, dfq_model_request_t *req)
{
    if (id <= have_id || id == rx->bad_id)
        return DFQ_TRANSFER_IDLE;
    if (rx->id == id) {
        if (now_us - rx->progress_us <= DFQ_TRANSFER_RETRY_US)
            return DFQ_TRANSFER_IDLE;
        next_range(rx, now_us, req);
        return DFQ_TRANSFER_REQUEST;
    }
    dfq_transfer_rx_reset(rx);
    if (size < 1 || size > DFQ_MODEL_CHUNK_T_MAX_MODEL) {
        rx->bad_id = id;
        return DFQ_TRANSFER_BAD_SIZE;
    }
    rx->size = size;
    rx->crc = crc;
    rx->chunks = (size + DFQ_TRANSFER_CHUNK_BYTES - 1) / DFQ_TRANSFER_CHUNK_BYTES;
    rx->buf = malloc((size_t)size);
    rx->have = calloc((size_t)rx->chunks, 1);
    if (!rx->buf || !rx->have) {
        dfq_transfer_rx_reset(rx);
        return DFQ_ERR_NOMEM;
    }
    rx->id = id;
    rx->got = 0;
    rx->next_request = 0;
    rx->tries = 0;
    next_range(rx, now_us, req);
    return DFQ_TRANSFER_REQUEST;
}

/* Whole: both CRCs checked; a failed fetch starts again (or is given up). */
static int complete(dfq_transfer_rx *rx)
{
    if (rx->size < 4 || dfq_transfer_file_crc(rx->buf, (size_t)rx->size) != rx->crc) {
        if (++rx->tries >= DFQ_TRANSFER_TRIES) {
            dfq_transfer_rx_give_up(rx);
        } else {
            memset(rx->have, 0, (size_t)rx->chunks);
            rx->got = 0;
            rx->next_request = 0;
        }
        return DFQ_TRANSFER_CORRUPT;
    }
    const uint8_t *t = rx->buf + rx->size - 4;
    uint32_t trailer = (uint32_t)t[0] | (uint32_t)t[1] << 8 | (uint32_t)t[2] << 16 | (uint32_t)t[3] << 24;
    if (trailer != rx->crc) {
        dfq_transfer_rx_give_up(rx);
        return DFQ_TRANSFER_BAD_TRAILER;
    }
    return DFQ_TRANSFER_COMPLETE;
}

int dfq_transfer_rx_chunk(dfq_transfer_rx *rx, const dfq_proto_chunk *c, int64_t now_us, dfq_model_request_t *req)
{
    if (!rx->buf || c->model_id != rx->id)
        return DFQ_TRANSFER_OTHER;
    if (c->model_size != rx->size || (uint32_t)c->model_checksum != rx->crc || (c->model_checksum >> 32) != 0 ||
        c->offset < 0 || c->offset >= rx->size || c->offset % DFQ_TRANSFER_CHUNK_BYTES || !c->data)
        return DFQ_TRANSFER_MISFIT;
    int32_t rest = rx->size - c->offset; /* (only now: 1 .. size, no overflow) */
    if (c->size != (rest < DFQ_TRANSFER_CHUNK_BYTES ? rest : DFQ_TRANSFER_CHUNK_BYTES))
        return DFQ_TRANSFER_MISFIT;
    int32_t k = c->offset / DFQ_TRANSFER_CHUNK_BYTES;
    if (rx->have[k])
        return DFQ_TRANSFER_DUPLICATE;
    memcpy(rx->buf + c->offset, c->data, (size_t)c->size);
    rx->have[k] = 1;
    rx->got++;
    rx->progress_us = now_us;
    if (rx->got == rx->chunks)
        return complete(rx);
    /* the range asked for last is complete: ask for the next one */
    int32_t upto = rx->next_request < rx->chunks ? rx->next_request : rx->chunks;
    for (int32_t i = upto - DFQ_TRANSFER_REQUEST_CHUNKS; i < upto; i++)
        if (i >= 0 && !rx->have[i])
            return DFQ_TRANSFER_STORED;
    next_range(rx, now_us, req);
    return DFQ_TRANSFER_REQUEST;
}
