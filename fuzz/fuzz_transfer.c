/* fuzz_transfer.c: libFuzzer target for the receiving end of the model transfer
 * (daemons/protocol/dfq_transfer.h), the state an agent keeps while it fetches a model in
 * chunks from the bus, driven by a script of announcements and chunks, some served from a
 * real file by the serving end, some mutated, some raw bytes through dfq_proto_parse_chunk.
 *
 * Input: a 4-byte header, then operations until the input ends.
 *   header: u8 flags (bit 0: announce the file's true CRC, else the next 4 bytes' value;
 *           bit 1: write the file's CRC into its trailer), u8 fill (the file's bytes are
 *           generated from it), u16 size (the file has 1 + size % 8192 * 37 bytes: up to
 *           303 kB, 10 chunks) [, u32 announced CRC]
 *   0 A H T   pump: the announcement A % 4 (0: none; 1: another model of 100 bytes; 2: one
 *             of an impossible size; 3: the file), the receiver holding model H % 4,
 *             T * 10 ms later
 *   1 K M     chunk K % (chunks + 1) of the file (K = chunks: one past the end), mutated by M
 *             (0: as served; 1..6: offset, size, model, model size, CRC high bits, data)
 *   2 L B...  L raw bytes as a model_chunk_t (the type's fingerprint written over the first 8)
 *   3 O L     the serving end answers a request (offset O * 4096, length L * 8192) of the
 *             file; each chunk it publishes goes through the bus's encoder, the view, the
 *             receiver
 *   4         the receiver gives the fetch up; 5: resets it
 *
 * Checks: every verdict is one of the enum's or DFQ_ERR_NOMEM; the receiver's bookkeeping
 * holds after every call (a fetch has its buffer and a chunk map whose count is `got`, at
 * most `chunks`); a request asks for the model being fetched, on the chunk grid, inside it;
 * a model given up is never fetched again; COMPLETE only with both CRCs right, and, when every
 * chunk came from the file, with the file's bytes; the server's chunks lie inside the file.
 */
#include "dfq_error.h"
#include "dfq_proto.h"
#include "dfq_transfer.h"
#include "fuzz_common.h"
#include "lcmtypes/dfq_model_chunk_t.h"

#define MODEL_ID 3 /* the announced model (announcement 3), others: 1, 2 */

typedef struct fetch {
    dfq_transfer_rx rx;
    const uint8_t *file;
    int32_t size;
    uint32_t crc; /* announced */
    int foreign;  /* bytes not from the file were stored since the fetch began */
    int64_t now;
} fetch;

static void check_rx(const dfq_transfer_rx *rx)
{
    FUZZ_CHECK((rx->id == 0) == (rx->buf == NULL));
    if (!rx->buf)
        return;
    FUZZ_CHECK(rx->have && rx->size > 0);
    FUZZ_CHECK(rx->chunks == (rx->size + DFQ_TRANSFER_CHUNK_BYTES - 1) / DFQ_TRANSFER_CHUNK_BYTES);
    int32_t n = 0;
    for (int32_t k = 0; k < rx->chunks; k++)
        n += rx->have[k] != 0;
    FUZZ_CHECK(n == rx->got && rx->got <= rx->chunks);
}

static void check_request(const dfq_transfer_rx *rx, const dfq_model_request_t *q)
{
    FUZZ_CHECK(rx->id != 0 && q->model_id == rx->id);
    FUZZ_CHECK(q->offset >= 0 && q->offset < rx->size && q->offset % DFQ_TRANSFER_CHUNK_BYTES == 0);
    FUZZ_CHECK(q->length == DFQ_TRANSFER_REQUEST_BYTES);
}

/* After a verdict v of the receiver. */
static void after(fetch *f, int v, const dfq_model_request_t *q)
{
    FUZZ_CHECK(v == DFQ_ERR_NOMEM || (v >= DFQ_TRANSFER_IDLE && v <= DFQ_TRANSFER_COMPLETE));
    if (v == DFQ_TRANSFER_REQUEST)
        check_request(&f->rx, q);
    if (v == DFQ_TRANSFER_COMPLETE) {
        dfq_transfer_rx *rx = &f->rx;
        FUZZ_CHECK(rx->got == rx->chunks && rx->size >= 4);
        FUZZ_CHECK(dfq_transfer_file_crc(rx->buf, (size_t)rx->size) == rx->crc);
        FUZZ_CHECK(fuzz_get_u32(rx->buf + rx->size - 4) == rx->crc);
        if (!f->foreign && rx->id == MODEL_ID)
            FUZZ_CHECK(rx->size == f->size && memcmp(rx->buf, f->file, (size_t)f->size) == 0);
        dfq_transfer_rx_reset(rx);
    }
    if (v == DFQ_TRANSFER_BAD_SIZE || v == DFQ_TRANSFER_BAD_TRAILER)
        FUZZ_CHECK(f->rx.id == 0);
    check_rx(&f->rx);
}

/* A chunk message m through the bus's encoder and the view into the receiver. */
static void deliver(fetch *f, const dfq_model_chunk_t *m, int foreign)
{
    int n = dfq_model_chunk_t_encoded_size(m);
    uint8_t *b = n > 0 ? malloc((size_t)n) : NULL;
    if (!b)
        return;
    dfq_proto_chunk c;
    if (dfq_model_chunk_t_encode(b, 0, n, m) == n && dfq_proto_parse_chunk(b, (size_t)n, &c) == 0) {
        dfq_model_request_t q;
        int32_t got = f->rx.got;
        int v = dfq_transfer_rx_chunk(&f->rx, &c, f->now, &q);
        if (f->rx.got > got && foreign)
            f->foreign = 1;
        after(f, v, &q);
    }
    free(b);
}

static void chunk_of_file(fetch *f, int32_t k, unsigned how)
{
    int32_t off = k * DFQ_TRANSFER_CHUNK_BYTES, rest = f->size - off;
    dfq_model_chunk_t m = {1, MODEL_ID, f->size, f->crc, off, rest < DFQ_TRANSFER_CHUNK_BYTES ? rest : DFQ_TRANSFER_CHUNK_BYTES,
                           (uint8_t *)f->file + (off < f->size ? off : 0)};
    if (rest <= 0)
        m.size = 1; /* one past the end */
    uint8_t *copy = NULL;
    switch (how % 7) {
    case 1: m.offset += 1 + (int32_t)(how / 7); break;
    case 2: m.size -= m.size > 1 ? 1 : 0; break;
    case 3: m.model_id = 1 + how / 7 % 2; break;
    case 4: m.model_size += 1; break;
    case 5: m.model_checksum |= (int64_t)1 << 40; break;
    case 6:
        if ((copy = malloc((size_t)m.size))) {
            memcpy(copy, m.data, (size_t)m.size);
            copy[how % (unsigned)m.size] ^= 0x5a;
            m.data = copy;
        }
        break;
    }
    deliver(f, &m, how % 7 == 6); /* (m.data stays inside the file: the view judges the rest) */
    free(copy);
}

static int publish_to_rx(void *user, const dfq_model_chunk_t *c)
{
    fetch *f = user;
    FUZZ_CHECK(c->offset >= 0 && c->size > 0 && c->size <= DFQ_TRANSFER_CHUNK_BYTES);
    FUZZ_CHECK(c->offset + c->size <= f->size && c->data == f->file + c->offset);
    deliver(f, c, 0);
    return 0;
}

static void pump(fetch *f, unsigned a, unsigned h, unsigned t)
{
    int64_t id = a % 4, bad = f->rx.bad_id;
    f->now += (int64_t)t * 10000;
    dfq_model_request_t q;
    int32_t size = id == MODEL_ID ? f->size : id == 2 ? DFQ_MODEL_CHUNK_T_MAX_MODEL + 1 : 100;
    int64_t before = f->rx.id;
    int v = dfq_transfer_rx_pump(&f->rx, id, size, id == MODEL_ID ? f->crc : 7, (int64_t)(h % 4), f->now, &q);
    if (id != 0 && id == bad)
        FUZZ_CHECK(v == DFQ_TRANSFER_IDLE); /* given up: never again */
    if (f->rx.id != before)
        f->foreign = 0;
    after(f, v, &q);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 4)
        return 0;
    unsigned flags = data[0], fill = data[1];
    int32_t fsize = 1 + (int32_t)((data[2] | data[3] << 8) % 8192) * 37;
    size_t at = 4;
    uint32_t announced = 0;
    if (!(flags & 1)) {
        if (size < 8)
            return 0;
        announced = fuzz_get_u32(data + 4);
        at = 8;
    }
    uint8_t *file = malloc((size_t)fsize);
    if (!file)
        return 0;
    for (int32_t i = 0; i < fsize; i++)
        file[i] = (uint8_t)(fill + i * 131 + (i >> 8));
    uint32_t crc = dfq_transfer_file_crc(file, (size_t)fsize);
    if ((flags & 2) && fsize >= 4)
        fuzz_put_u32(file + fsize - 4, crc);
    fetch f = {.file = file, .size = fsize, .crc = flags & 1 ? crc : announced};
    dfq_transfer_rx_init(&f.rx);
    int32_t chunks = (fsize + DFQ_TRANSFER_CHUNK_BYTES - 1) / DFQ_TRANSFER_CHUNK_BYTES;
    dfq_transfer_model served = {MODEL_ID, file, (size_t)fsize, f.crc};
    while (at < size) {
        unsigned op = data[at++] % 6;
        unsigned a = at < size ? data[at] : 0, b = at + 1 < size ? data[at + 1] : 0;
        if (op == 0) {
            pump(&f, a, b, at + 2 < size ? data[at + 2] : 0);
            at += 3;
        } else if (op == 1) {
            chunk_of_file(&f, (int32_t)(a % (unsigned)(chunks + 1)), b);
            at += 2;
        } else if (op == 2) {
            size_t n = a < size - at - 1 ? a : size - at - 1;
            uint8_t *m = fuzz_copy(data + at + 1, n);
            if (m && n >= 8)
                fuzz_put_u64(m, (uint64_t)__dfq_model_chunk_t_get_hash());
            dfq_proto_chunk c;
            if (m && dfq_proto_parse_chunk(m, n, &c) == 0) {
                FUZZ_CHECK(c.data >= m && c.data + c.size <= m + n);
                dfq_model_request_t q;
                int32_t got = f.rx.got;
                int v = dfq_transfer_rx_chunk(&f.rx, &c, f.now, &q);
                f.foreign |= f.rx.got > got;
                after(&f, v, &q);
            }
            free(m);
            at += 1 + n;
        } else if (op == 3) {
            dfq_model_request_t r = {1, MODEL_ID, (int32_t)a * 4096, (int32_t)b * 8192};
            int published = 0;
            int v = dfq_transfer_serve(&served, &r, 1, publish_to_rx, &f, &published);
            FUZZ_CHECK(v == DFQ_TRANSFER_SERVED || v == DFQ_TRANSFER_BAD_RANGE || v == DFQ_TRANSFER_NOT_LATEST);
            FUZZ_CHECK(v == DFQ_TRANSFER_SERVED || published == 0);
            at += 2;
        } else if (op == 4) {
            dfq_transfer_rx_give_up(&f.rx);
            check_rx(&f.rx);
        } else {
            dfq_transfer_rx_reset(&f.rx);
            check_rx(&f.rx);
        }
    }
    dfq_transfer_rx_reset(&f.rx);
    free(file);
    return 0;
}
