/* test_transfer.c: the model transfer protocol (daemons/protocol/dfq_transfer), both ends run
 * against each other without LCM: the server's chunks are encoded with lcm-gen's encoder,
 * pass a simulated network that loses, duplicates, reorders, truncates or forges datagrams,
 * and reach the receiver through dfq_proto_parse_chunk, as on the bus. The file the receiver
 * assembles must be the served one byte for byte, or nothing. */
#include "dfq_check.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_proto.h"
#include "dfq_transfer.h"

#define CHUNK DFQ_TRANSFER_CHUNK_BYTES
#define MAX_DGRAMS 4096

/* A model-like file: pseudo-random bytes and the CRC-32 trailer of every byte before it. */
static uint8_t *make_file(size_t size, uint32_t seed)
{
    uint8_t *f = malloc(size);
    ck_assert_ptr_nonnull(f);
    uint32_t x = seed * 2654435761u + 1;
    for (size_t i = 0; i + 4 < size; i++) {
        x = x * 1664525u + 1013904223u;
        f[i] = (uint8_t)(x >> 24);
    }
    uint32_t crc = dfq_crc32(0, f, size - 4);
    for (int i = 0; i < 4; i++)
        f[size - 4 + i] = (uint8_t)(crc >> (8 * i));
    return f;
}

enum { FAULT_NONE, FAULT_LOSE, FAULT_DUPLICATE, FAULT_REORDER, FAULT_TRUNCATE };

/* The network between the two ends: datagrams in flight, and what it does to them. */
typedef struct net {
    uint8_t *dgram[MAX_DGRAMS];
    int size[MAX_DGRAMS];
    int n;
    int fault, sent, requests, requests_lost, lose_every;
    int verdicts[DFQ_TRANSFER_COMPLETE + 1];
    int undecodable;
} net;

static int publish_chunk(void *user, const dfq_model_chunk_t *c)
{
    net *w = user;
    ck_assert_int_lt(w->n, MAX_DGRAMS);
    int size = dfq_model_chunk_t_encoded_size(c);
    uint8_t *b = malloc((size_t)size);
    ck_assert_ptr_nonnull(b);
    ck_assert_int_eq(dfq_model_chunk_t_encode(b, 0, size, c), size);
    w->dgram[w->n] = b;
    w->size[w->n++] = size;
    w->sent++;
    return 0;
}

/* One datagram reaches the receiver (through the hardened view, as on the bus). */
static int deliver(net *w, dfq_transfer_rx *rx, const uint8_t *b, int size, int64_t now, dfq_model_request_t *req)
{
    dfq_proto_chunk c;
    if (dfq_proto_parse_chunk(b, (size_t)size, &c)) {
        w->undecodable++;
        return -1;
    }
    int v = dfq_transfer_rx_chunk(rx, &c, now, req);
    ck_assert_int_ge(v, 0);
    ck_assert_int_le(v, DFQ_TRANSFER_COMPLETE);
    w->verdicts[v]++;
    return v;
}

static void serve(net *w, const dfq_transfer_model *m, const dfq_model_request_t *req)
{
    w->requests++;
    if (w->fault == FAULT_LOSE && w->requests % 3 == 1) { /* every third request is lost */
        w->requests_lost++;
        return;
    }
    int published = -1;
    ck_assert_int_eq(dfq_transfer_serve(m, req, 7, publish_chunk, w, &published), DFQ_TRANSFER_SERVED);
    ck_assert_int_gt(published, 0);
}

/* Delivers what is in flight, with the network's fault; new requests go to the server at
 * once. Returns the last verdict that ended the fetch (COMPLETE, CORRUPT, ...) or -1. */
static int flush(net *w, dfq_transfer_rx *rx, const dfq_transfer_model *m, int64_t now)
{
    int ended = -1;
    while (w->n > 0) {
        int n = w->n;
        uint8_t *d[MAX_DGRAMS];
        int s[MAX_DGRAMS];
        memcpy(d, w->dgram, (size_t)n * sizeof *d);
        memcpy(s, w->size, (size_t)n * sizeof *s);
        w->n = 0;
        for (int j = 0; j < n; j++) {
            int i = w->fault == FAULT_REORDER ? n - 1 - j : j;
            int copies = w->fault == FAULT_DUPLICATE ? 2 : 1;
            if (w->fault == FAULT_LOSE && (w->sent + i) % 3 == 0)
                copies = 0;
            for (int k = 0; k < copies; k++) {
                dfq_model_request_t req;
                int cut = w->fault == FAULT_TRUNCATE && i % 2 == 0;
                if (cut) /* a cut copy first; the whole datagram follows */
                    ck_assert_int_eq(deliver(w, rx, d[i], s[i] - 1 - (i % 7) * 100, now, &req), -1);
                int v = deliver(w, rx, d[i], s[i], now, &req);
                if (v == DFQ_TRANSFER_REQUEST)
                    serve(w, m, &req);
                if (v == DFQ_TRANSFER_COMPLETE || v == DFQ_TRANSFER_CORRUPT || v == DFQ_TRANSFER_BAD_TRAILER)
                    ended = v;
            }
        }
        for (int j = 0; j < n; j++)
            free(d[j]);
    }
    return ended;
}

/* Runs a whole fetch of m through the network: the receiver's pump every 50 ms of a
 * simulated clock. Returns the verdict that ended it, or -1 if it never ended. */
static int fetch(net *w, dfq_transfer_rx *rx, const dfq_transfer_model *m, int64_t have_id)
{
    int64_t now = 1000000;
    for (int round = 0; round < 1000; round++, now += 50000) {
        dfq_model_request_t req;
        int v = dfq_transfer_rx_pump(rx, m->id, (int32_t)m->size, m->crc, have_id, now, &req);
        if (v == DFQ_TRANSFER_REQUEST)
            serve(w, m, &req);
        else
            ck_assert_int_eq(v, DFQ_TRANSFER_IDLE);
        int ended = flush(w, rx, m, now);
        if (ended == DFQ_TRANSFER_COMPLETE || ended == DFQ_TRANSFER_BAD_TRAILER)
            return ended;
        if (ended == DFQ_TRANSFER_CORRUPT && rx->id == 0)
            return ended; /* given up */
    }
    return -1;
}

static void check_fetch(int fault, size_t size, int *requests)
{
    uint8_t *file = make_file(size, (uint32_t)size);
    dfq_transfer_model m = {5, file, size, dfq_transfer_file_crc(file, size)};
    net w = {.fault = fault};
    dfq_transfer_rx rx;
    dfq_transfer_rx_init(&rx);
    ck_assert_int_eq(fetch(&w, &rx, &m, 4), DFQ_TRANSFER_COMPLETE);
    ck_assert_int_eq(rx.size, (int32_t)size);
    ck_assert_int_eq(memcmp(rx.buf, file, size), 0);
    int chunks = (int)((size + CHUNK - 1) / CHUNK);
    ck_assert_int_eq(w.verdicts[DFQ_TRANSFER_STORED] + w.verdicts[DFQ_TRANSFER_REQUEST] + 1, chunks);
    ck_assert_int_eq(w.verdicts[DFQ_TRANSFER_MISFIT], 0);
    if (fault == FAULT_DUPLICATE)
        ck_assert_int_ge(w.verdicts[DFQ_TRANSFER_DUPLICATE], chunks - 1);
    if (fault == FAULT_TRUNCATE)
        ck_assert_int_eq(w.undecodable, (chunks + 1) / 2);
    else
        ck_assert_int_eq(w.undecodable, 0);
    *requests = w.requests;
    dfq_transfer_rx_reset(&rx);
    ck_assert_ptr_null(rx.buf);
    /* the model held now is not fetched again */
    dfq_model_request_t req;
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, m.id, (int32_t)size, m.crc, m.id, 1, &req), DFQ_TRANSFER_IDLE);
    free(file);
}

START_TEST(a_clean_fetch_asks_range_after_range)
{
    int requests;
    /* 20 chunks, the last one short: five ranges of four chunks, nothing asked twice */
    check_fetch(FAULT_NONE, 19 * CHUNK + 1234, &requests);
    ck_assert_int_eq(requests, 5);
    /* a file smaller than one chunk, and one of exactly two */
    check_fetch(FAULT_NONE, 3000, &requests);
    ck_assert_int_eq(requests, 1);
    check_fetch(FAULT_NONE, 2 * CHUNK, &requests);
    ck_assert_int_eq(requests, 1);
}
END_TEST

START_TEST(lost_duplicated_reordered_and_truncated_chunks)
{
    int requests;
    check_fetch(FAULT_LOSE, 19 * CHUNK + 1234, &requests);
    ck_assert_int_gt(requests, 5); /* lost requests and chunks were asked for again */
    check_fetch(FAULT_DUPLICATE, 19 * CHUNK + 1234, &requests);
    check_fetch(FAULT_REORDER, 19 * CHUNK + 1234, &requests);
    check_fetch(FAULT_TRUNCATE, 19 * CHUNK + 1234, &requests);
    check_fetch(FAULT_TRUNCATE, 777, &requests);
}
END_TEST

/* A chunk as a forger would send it, straight to the receiver. */
static int forged(dfq_transfer_rx *rx, int64_t id, int32_t model_size, int64_t crc, int32_t offset, int32_t size,
                  const uint8_t *data)
{
    dfq_proto_chunk c = {0, id, model_size, crc, offset, size, data};
    dfq_model_request_t req;
    return dfq_transfer_rx_chunk(rx, &c, 2000000, &req);
}

START_TEST(forged_chunks_are_refused)
{
    size_t size = 3 * CHUNK + 10;
    uint8_t *file = make_file(size, 11);
    uint32_t crc = dfq_transfer_file_crc(file, size);
    dfq_transfer_rx rx;
    dfq_transfer_rx_init(&rx);
    dfq_model_request_t req;
    /* nothing being fetched: any chunk is another's */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 0, CHUNK, file), DFQ_TRANSFER_OTHER);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 8, (int32_t)size, crc, 0, 1000, &req), DFQ_TRANSFER_REQUEST);
    ck_assert_int_eq(req.model_id, 8);
    ck_assert_int_eq(req.offset, 0);
    ck_assert_int_eq(req.length, DFQ_TRANSFER_REQUEST_BYTES);
    ck_assert_int_eq(forged(&rx, 7, (int32_t)size, crc, 0, CHUNK, file), DFQ_TRANSFER_OTHER);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size + 1, crc, 0, CHUNK, file), DFQ_TRANSFER_MISFIT);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc ^ 1, 0, CHUNK, file), DFQ_TRANSFER_MISFIT);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, (int64_t)crc | (1LL << 40), 0, CHUNK, file), DFQ_TRANSFER_MISFIT);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 100, CHUNK, file), DFQ_TRANSFER_MISFIT); /* off the grid */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 0, CHUNK - 1, file), DFQ_TRANSFER_MISFIT); /* short */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 3 * CHUNK, 9, file), DFQ_TRANSFER_MISFIT);  /* last, cut */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 4 * CHUNK, 10, file), DFQ_TRANSFER_MISFIT); /* past it */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, -CHUNK, CHUNK, file), DFQ_TRANSFER_MISFIT);
    /* no arithmetic on the forged numbers before they are checked (UBSan: no overflow) */
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, INT32_MIN, CHUNK, file), DFQ_TRANSFER_MISFIT);
    ck_assert_int_eq(forged(&rx, 8, INT32_MIN, crc, 1, CHUNK, file), DFQ_TRANSFER_MISFIT);
    ck_assert_int_eq(rx.got, 0);

    /* a chunk of the right shape with other bytes: the whole fails its CRC and is fetched
     * again from the start; the second time the right bytes make it whole */
    uint8_t wrong[CHUNK];
    memset(wrong, 0xA5, sizeof wrong);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 0, CHUNK, wrong), DFQ_TRANSFER_STORED);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 0, CHUNK, file), DFQ_TRANSFER_DUPLICATE);
    for (int k = 1; k < 3; k++)
        ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, k * CHUNK, CHUNK, file + k * CHUNK), DFQ_TRANSFER_STORED);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 3 * CHUNK, 10, file + 3 * CHUNK), DFQ_TRANSFER_CORRUPT);
    ck_assert_int_eq(rx.id, 8);
    ck_assert_int_eq(rx.got, 0);
    /* after the retry time it asks from the first chunk again */
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 8, (int32_t)size, crc, 0, 2000000 + DFQ_TRANSFER_RETRY_US, &req),
                     DFQ_TRANSFER_IDLE);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 8, (int32_t)size, crc, 0, 2000001 + DFQ_TRANSFER_RETRY_US, &req),
                     DFQ_TRANSFER_REQUEST);
    ck_assert_int_eq(req.offset, 0);
    for (int k = 0; k < 3; k++)
        ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, k * CHUNK, CHUNK, file + k * CHUNK), DFQ_TRANSFER_STORED);
    ck_assert_int_eq(forged(&rx, 8, (int32_t)size, crc, 3 * CHUNK, 10, file + 3 * CHUNK), DFQ_TRANSFER_COMPLETE);
    ck_assert_int_eq(memcmp(rx.buf, file, size), 0);
    dfq_transfer_rx_reset(&rx);

    /* forged twice: given up, never asked for again */
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 9, (int32_t)size, crc, 8, 3000000, &req), DFQ_TRANSFER_REQUEST);
    for (int t = 0; t < DFQ_TRANSFER_TRIES; t++) {
        /* (after a failed fetch nothing is asked for yet: the first chunk back asks from 0) */
        for (int k = 0; k < 3; k++)
            ck_assert_int_eq(forged(&rx, 9, (int32_t)size, crc, k * CHUNK, CHUNK, wrong),
                             t > 0 && k == 0 ? DFQ_TRANSFER_REQUEST : DFQ_TRANSFER_STORED);
        ck_assert_int_eq(forged(&rx, 9, (int32_t)size, crc, 3 * CHUNK, 10, wrong), DFQ_TRANSFER_CORRUPT);
    }
    ck_assert_int_eq(rx.bad_id, 9);
    ck_assert_ptr_null(rx.buf);
    ck_assert_int_eq(forged(&rx, 9, (int32_t)size, crc, 0, CHUNK, file), DFQ_TRANSFER_OTHER);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 9, (int32_t)size, crc, 8, 9000000, &req), DFQ_TRANSFER_IDLE);
    free(file);
}
END_TEST

START_TEST(a_file_with_a_wrong_trailer_is_given_up)
{
    size_t size = 2 * CHUNK + 100;
    uint8_t *file = make_file(size, 3);
    file[size - 1] ^= 0x40; /* the served file is broken; the announcement is of its body */
    dfq_transfer_model m = {4, file, size, dfq_transfer_file_crc(file, size)};
    net w = {.fault = FAULT_NONE};
    dfq_transfer_rx rx;
    dfq_transfer_rx_init(&rx);
    ck_assert_int_eq(fetch(&w, &rx, &m, 0), DFQ_TRANSFER_BAD_TRAILER);
    ck_assert_int_eq(rx.bad_id, 4);
    ck_assert_ptr_null(rx.buf);
    /* too short to hold a trailer, and an impossible announced size */
    dfq_model_request_t req;
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 5, 3, 0, 0, 1, &req), DFQ_TRANSFER_REQUEST);
    uint8_t three[3] = {1, 2, 3};
    ck_assert_int_eq(forged(&rx, 5, 3, 0, 0, 3, three), DFQ_TRANSFER_CORRUPT);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 6, 0, 0, 0, 1, &req), DFQ_TRANSFER_BAD_SIZE);
    ck_assert_int_eq(rx.bad_id, 6);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 7, DFQ_MODEL_CHUNK_T_MAX_MODEL + 1, 0, 0, 1, &req),
                     DFQ_TRANSFER_BAD_SIZE);
    free(file);
}
END_TEST

START_TEST(a_newer_announcement_replaces_the_fetch)
{
    dfq_transfer_rx rx;
    dfq_transfer_rx_init(&rx);
    dfq_model_request_t req;
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 3, 10 * CHUNK, 1, 0, 1000, &req), DFQ_TRANSFER_REQUEST);
    ck_assert_int_eq(req.offset, 0);
    uint8_t data[CHUNK] = {0};
    ck_assert_int_eq(forged(&rx, 3, 10 * CHUNK, 1, 0, CHUNK, data), DFQ_TRANSFER_STORED);
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 4, 5 * CHUNK, 2, 0, 1001, &req), DFQ_TRANSFER_REQUEST);
    ck_assert_int_eq(req.model_id, 4);
    ck_assert_int_eq(req.offset, 0);
    ck_assert_int_eq(rx.got, 0);
    ck_assert_int_eq(rx.chunks, 5);
    ck_assert_int_eq(forged(&rx, 3, 10 * CHUNK, 1, CHUNK, CHUNK, data), DFQ_TRANSFER_OTHER);
    /* an announcement of a model no newer than the one held changes nothing */
    ck_assert_int_eq(dfq_transfer_rx_pump(&rx, 2, 5 * CHUNK, 2, 2, 500000, &req), DFQ_TRANSFER_IDLE);
    ck_assert_int_eq(rx.id, 4);
    dfq_transfer_rx_reset(&rx);
}
END_TEST

static int count_chunk(void *user, const dfq_model_chunk_t *c)
{
    int *n = user;
    ck_assert_int_eq(c->offset, n[1]);
    n[1] += c->size;
    n[0]++;
    return n[0] == 3 ? -1 : 0; /* the third one fails to go out */
}

START_TEST(the_server_answers_only_its_latest_model)
{
    size_t size = 20 * CHUNK + 5;
    uint8_t *file = make_file(size, 2);
    dfq_transfer_model m = {6, file, size, dfq_transfer_file_crc(file, size)};
    int n[2] = {0, 0}, published = -1;
    dfq_model_request_t r = {0, 6, 0, 1 << 30}; /* capped at MAX_LENGTH */
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, &published), DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(n[0], DFQ_MODEL_REQUEST_T_MAX_LENGTH / CHUNK);
    ck_assert_int_eq(published, n[0] - 1);
    n[0] = 0;
    n[1] = 19 * CHUNK;
    r = (dfq_model_request_t){0, 6, 19 * CHUNK, 4 * CHUNK}; /* capped at the file's end */
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, &published), DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(n[0], 2);
    ck_assert_int_eq(n[1], (int)size);
    r = (dfq_model_request_t){0, 6, -1, 10};
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, NULL), DFQ_TRANSFER_BAD_RANGE);
    r = (dfq_model_request_t){0, 6, 0, 0};
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, NULL), DFQ_TRANSFER_BAD_RANGE);
    r = (dfq_model_request_t){0, 5, 0, 10};
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, NULL), DFQ_TRANSFER_NOT_LATEST);
    r = (dfq_model_request_t){0, 6, (int32_t)size, 10};
    ck_assert_int_eq(dfq_transfer_serve(&m, &r, 1, count_chunk, n, NULL), DFQ_TRANSFER_NOT_LATEST);
    dfq_transfer_model none = {0, NULL, 0, 0};
    r = (dfq_model_request_t){0, 0, 0, 10};
    ck_assert_int_eq(dfq_transfer_serve(&none, &r, 1, count_chunk, n, &published), DFQ_TRANSFER_NOT_LATEST);
    ck_assert_int_eq(published, 0);
    ck_assert_int_eq(dfq_transfer_file_crc(file, 3), 0);
    free(file);
}
END_TEST

/* Receivers on one bus (every chunk reaches each of them) fetching m from a server that
 * keeps a dfq_transfer_recent; receiver i hears the announcement from round start[i] on (a
 * round: 10 ms of a simulated clock, the receivers' pump each round). Each must end with the
 * file; *sent gets the chunks the server published, *skipped those it did not send again. */
static void fetch_together(int receivers, const int *start, size_t size, int *sent, int64_t *skipped)
{
    uint8_t *file = make_file(size, 3);
    dfq_transfer_model m = {5, file, size, dfq_transfer_file_crc(file, size)};
    static dfq_transfer_recent recent;
    memset(&recent, 0, sizeof recent);
    static net w;
    memset(&w, 0, sizeof w);
    dfq_transfer_rx rx[4];
    int done[4] = {0}, left = receivers;
    ck_assert_int_le(receivers, 4);
    for (int i = 0; i < receivers; i++)
        dfq_transfer_rx_init(&rx[i]);
    int64_t now = 1000000;
    for (int round = 0; round < 1000 && left > 0; round++, now += 10000) {
        dfq_model_request_t req;
        for (int i = 0; i < receivers; i++)
            if (round >= start[i] && !done[i] &&
                dfq_transfer_rx_pump(&rx[i], m.id, (int32_t)size, m.crc, 4, now, &req) == DFQ_TRANSFER_REQUEST)
                ck_assert_int_eq(dfq_transfer_serve_recent(&m, &recent, &req, 7, now, publish_chunk, &w, NULL),
                                 DFQ_TRANSFER_SERVED);
        while (w.n > 0) { /* each datagram to every receiver listening, in order */
            int n = w.n;
            uint8_t *d[MAX_DGRAMS];
            int sz[MAX_DGRAMS];
            memcpy(d, w.dgram, (size_t)n * sizeof *d);
            memcpy(sz, w.size, (size_t)n * sizeof *sz);
            w.n = 0;
            for (int j = 0; j < n; j++) {
                for (int i = 0; i < receivers; i++) {
                    if (round < start[i] || done[i])
                        continue;
                    int v = deliver(&w, &rx[i], d[j], sz[j], now, &req);
                    if (v == DFQ_TRANSFER_REQUEST)
                        ck_assert_int_eq(
                            dfq_transfer_serve_recent(&m, &recent, &req, 7, now, publish_chunk, &w, NULL),
                            DFQ_TRANSFER_SERVED);
                    if (v == DFQ_TRANSFER_COMPLETE) {
                        ck_assert_int_eq(memcmp(rx[i].buf, file, size), 0);
                        dfq_transfer_rx_reset(&rx[i]);
                        done[i] = 1;
                        left--;
                    }
                }
                free(d[j]);
            }
        }
    }
    ck_assert_int_eq(left, 0);
    ck_assert_int_eq(recent.sent, w.sent);
    *sent = w.sent;
    *skipped = recent.skipped;
    free(file);
}

START_TEST(receivers_fetching_at_once_get_each_chunk_once)
{
    size_t size = 19 * CHUNK + 1234; /* 20 chunks */
    int sent;
    int64_t skipped;
    /* one receiver: as without the memory, every chunk once, nothing left out */
    fetch_together(1, (int[]){0}, size, &sent, &skipped);
    ck_assert_int_eq(sent, 20);
    ck_assert_int_eq(skipped, 0);
    /* three at once: the file once; the two others' requests (5 ranges each) left out */
    fetch_together(3, (int[]){0, 0, 0}, size, &sent, &skipped);
    ck_assert_int_eq(sent, 20);
    ck_assert_int_eq(skipped, 2 * 20);
    /* four, one of them 30 ms late (the chunks it asks for went out less than 50 ms before,
     * and it missed them): its retry after DFQ_TRANSFER_RETRY_US is answered, it ends too */
    fetch_together(4, (int[]){0, 0, 0, 3}, size, &sent, &skipped);
    ck_assert_int_eq(sent, 2 * 20);
    ck_assert_int_eq(skipped, 2 * 20 + 4);
}
END_TEST

START_TEST(the_memory_of_sent_chunks_is_per_model_and_short)
{
    size_t size = 6 * CHUNK;
    uint8_t *file = make_file(size, 4);
    dfq_transfer_model m = {6, file, size, dfq_transfer_file_crc(file, size)};
    static dfq_transfer_recent recent;
    memset(&recent, 0, sizeof recent);
    int n[2] = {0, 0}, published = -1;
    dfq_model_request_t r = {0, 6, 0, 2 * CHUNK};
    ck_assert_int_eq(dfq_transfer_serve_recent(&m, &recent, &r, 1, 1000000, count_chunk, n, &published),
                     DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(published, 2);
    /* again at once: nothing; a range overlapping it: only the new chunks */
    n[1] = 0;
    ck_assert_int_eq(dfq_transfer_serve_recent(&m, &recent, &r, 1, 1000000 + DFQ_TRANSFER_RESEND_US - 1, count_chunk,
                                               n, &published),
                     DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(published, 0);
    r.length = 3 * CHUNK;
    n[1] = 2 * CHUNK;
    ck_assert_int_eq(dfq_transfer_serve_recent(&m, &recent, &r, 1, 1000001, count_chunk, n, &published),
                     DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(published, 0); /* the third publish fails (count_chunk): not remembered */
    ck_assert_int_eq(recent.sent, 2);
    ck_assert_int_eq(recent.skipped, 4);
    /* the window over: sent again */
    n[0] = 10;
    n[1] = 0;
    r.length = 2 * CHUNK;
    ck_assert_int_eq(dfq_transfer_serve_recent(&m, &recent, &r, 1, 1000000 + DFQ_TRANSFER_RESEND_US, count_chunk, n,
                                               &published),
                     DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(published, 2);
    /* another model: its chunks are new */
    dfq_transfer_model next = {7, file, size, m.crc};
    r.model_id = 7;
    n[1] = 0;
    ck_assert_int_eq(dfq_transfer_serve_recent(&next, &recent, &r, 1, 1000000 + DFQ_TRANSFER_RESEND_US, count_chunk,
                                               n, &published),
                     DFQ_TRANSFER_SERVED);
    ck_assert_int_eq(published, 2);
    ck_assert_int_eq(recent.id, 7);
    free(file);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("transfer");
    TCase *tc = tcase_create("transfer");
    tcase_add_test(tc, a_clean_fetch_asks_range_after_range);
    tcase_add_test(tc, lost_duplicated_reordered_and_truncated_chunks);
    tcase_add_test(tc, forged_chunks_are_refused);
    tcase_add_test(tc, a_file_with_a_wrong_trailer_is_given_up);
    tcase_add_test(tc, a_newer_announcement_replaces_the_fetch);
    tcase_add_test(tc, the_server_answers_only_its_latest_model);
    tcase_add_test(tc, receivers_fetching_at_once_get_each_chunk_once);
    tcase_add_test(tc, the_memory_of_sent_chunks_is_per_model_and_short);
    suite_add_tcase(s, tc);
    return s;
}
