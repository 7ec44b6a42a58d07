/* dfq_transfer.h: the model transfer protocol, both ends, without LCM. The trainer announces
 * its latest model in trainer_state_t (id, size, the model file's own CRC-32: that of every
 * byte before its 4-byte trailer); an agent that lacks it asks for ranges of the file
 * (model_request_t) and the trainer answers each with the model_chunk_t datagrams that cover
 * it. The receiver keeps every chunk that fits the announcement exactly (model, size, CRC,
 * an offset on the chunk grid, the chunk's exact length), asks for the next range once the
 * last one is complete, asks again after DFQ_TRANSFER_RETRY_US without progress, and hands
 * the file over only whole, with the announced CRC and the file's own trailer both right.
 *
 * The bus delivers every chunk to every receiver, so receivers fetching the same model (a
 * fleet's robots after an announcement) take the chunks whoever asked for them, and a server
 * that keeps a dfq_transfer_recent does not send a chunk again that it sent less than
 * DFQ_TRANSFER_RESEND_US before: N receivers cost about one file, not N.
 *
 * Neither end calls LCM: the server hands each chunk to a publish callback, the receiver fills
 * the request to publish; the daemons do the bus, the counting and the logging. */
#ifndef DFQ_TRANSFER_H
#define DFQ_TRANSFER_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_proto.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"

#define DFQ_TRANSFER_CHUNK_BYTES DFQ_MODEL_CHUNK_T_MAX_DATA /* bytes per chunk (the last: fewer) */
#define DFQ_TRANSFER_REQUEST_CHUNKS 4 /* chunks asked for per request: 4 datagrams in flight */
#define DFQ_TRANSFER_REQUEST_BYTES (DFQ_TRANSFER_REQUEST_CHUNKS * DFQ_TRANSFER_CHUNK_BYTES)
#define DFQ_TRANSFER_RETRY_US 100000 /* 0.1 s without a chunk: the request was lost; ask again */
#define DFQ_TRANSFER_TRIES 2         /* fetches of a model that fails its CRC before it is given up */
/* a chunk sent less than this before is not sent again (every receiver on the bus got it);
 * below DFQ_TRANSFER_RETRY_US, so that a receiver's retry after a loss is always answered */
#define DFQ_TRANSFER_RESEND_US 50000
#define DFQ_TRANSFER_MAX_CHUNKS (DFQ_MODEL_CHUNK_T_MAX_MODEL / DFQ_TRANSFER_CHUNK_BYTES)

/* The model file's own CRC: of every byte before its trailer (0 for fewer than 4 bytes). */
uint32_t dfq_transfer_file_crc(const uint8_t *file, size_t size);

/* ---- the serving end (the trainer) ---- */

/* The model a trainer serves: its id, the file's bytes (NULL: none yet) and dfq_transfer_file_crc. */
typedef struct dfq_transfer_model {
    int64_t id;
    const uint8_t *data;
    size_t size;
    uint32_t crc;
} dfq_transfer_model;

/* Publishes one chunk (its data points into the served file); 0 if it was sent. */
typedef int (*dfq_transfer_publish_fn)(void *user, const dfq_model_chunk_t *chunk);

enum dfq_transfer_served {
    DFQ_TRANSFER_SERVED = 0,    /* the chunks of the range were handed to publish */
    DFQ_TRANSFER_BAD_RANGE = 1, /* a negative offset or an empty range: a malformed request */
    DFQ_TRANSFER_NOT_LATEST = 2 /* no model, another one, or an offset past its end: the asker
                                   needs the latest trainer state */
};

/* Answers request r from model m: the chunks covering [offset, offset + length) (length
 * capped at model_request_t.MAX_LENGTH, the range at the file's end), stamped utime, each
 * handed to publish(user, chunk) in order. *published (may be NULL) gets how many publish
 * accepted. Returns an enum dfq_transfer_served. */
int dfq_transfer_serve(const dfq_transfer_model *m, const dfq_model_request_t *r, int64_t utime,
                       dfq_transfer_publish_fn publish, void *user, int *published);

/* What a server sent lately: for the model id, when each chunk was last handed to publish. */
typedef struct dfq_transfer_recent {
    int64_t id;                               /* the model (0: none yet) */
    int64_t sent_us[DFQ_TRANSFER_MAX_CHUNKS]; /* chunk k's time (the caller's monotonic clock; 0: never) */
    int64_t sent, skipped;                    /* chunks handed to publish, and not sent again, all told */
} dfq_transfer_recent;

/* As dfq_transfer_serve, but a chunk of the range that recent (not NULL) says was handed to
 * publish less than DFQ_TRANSFER_RESEND_US before now_us is left out (recent->skipped); the
 * others are recorded at now_us once publish accepted them. A request for another model than
 * recent's starts it afresh (model ids only grow). */
int dfq_transfer_serve_recent(const dfq_transfer_model *m, dfq_transfer_recent *recent, const dfq_model_request_t *r,
                              int64_t utime, int64_t now_us, dfq_transfer_publish_fn publish, void *user,
                              int *published);

/* ---- the receiving end (the agent) ---- */

typedef struct dfq_transfer_rx {
    int64_t id;          /* the model being fetched (0: none) */
    int64_t bad_id;      /* the last model given up on: never fetched again */
    int32_t size;        /* its announced size */
    uint32_t crc;        /* and CRC */
    uint8_t *buf, *have; /* [size] the file; [chunks] 1 for each chunk stored */
    int32_t chunks, got; /* chunks of the file, chunks stored */
    int32_t next_request; /* the next chunk to ask for */
    int64_t progress_us; /* when the last request went out or the last chunk came in */
    int tries;           /* fetches of this model that failed the CRC */
} dfq_transfer_rx;

enum dfq_transfer_verdict {
    DFQ_TRANSFER_IDLE = 0,     /* nothing to do */
    DFQ_TRANSFER_REQUEST,      /* publish the request filled in */
    DFQ_TRANSFER_BAD_SIZE,     /* announced with a size no model file can have: given up */
    DFQ_TRANSFER_OTHER,        /* a chunk of another model (an older answer, another's fetch) */
    DFQ_TRANSFER_MISFIT,       /* a chunk that does not fit the announcement: malformed */
    DFQ_TRANSFER_DUPLICATE,    /* a chunk already stored */
    DFQ_TRANSFER_STORED,       /* a chunk stored, more to come */
    DFQ_TRANSFER_CORRUPT,      /* whole, but not the announced CRC: fetched again, or given
                                  up after DFQ_TRANSFER_TRIES */
    DFQ_TRANSFER_BAD_TRAILER,  /* whole with the announced CRC, but the file's own trailer
                                  does not hold it: a broken file, given up */
    DFQ_TRANSFER_COMPLETE      /* whole and both CRCs right: rx->buf holds rx->size bytes */
};

void dfq_transfer_rx_init(dfq_transfer_rx *rx);
/* Frees the fetch (rx->buf included); bad_id stays. */
void dfq_transfer_rx_reset(dfq_transfer_rx *rx);
/* Gives the model being fetched up (bad_id), then resets. */
void dfq_transfer_rx_give_up(dfq_transfer_rx *rx);

/* Called regularly with the trainer's latest announcement (id, size, crc; id 0: none) and
 * the newest model the receiver holds: starts fetching a newer announced model (another one
 * being fetched is dropped), or asks again after DFQ_TRANSFER_RETRY_US without a chunk.
 * Returns DFQ_TRANSFER_IDLE, _REQUEST (*req filled but for utime), _BAD_SIZE, or
 * DFQ_ERR_NOMEM (tried again at the next call). */
int dfq_transfer_rx_pump(dfq_transfer_rx *rx, int64_t id, int32_t size, uint32_t crc, int64_t have_id,
                         int64_t now_us, dfq_model_request_t *req);

/* A chunk from the bus (its structure checked by dfq_proto_parse_chunk): returns _OTHER,
 * _MISFIT, _DUPLICATE, _STORED, _REQUEST (stored, and the next range is due: *req filled but
 * for utime), _CORRUPT, _BAD_TRAILER or _COMPLETE. After _COMPLETE the caller uses rx->buf
 * and then calls dfq_transfer_rx_reset, or dfq_transfer_rx_give_up if it cannot use it. */
int dfq_transfer_rx_chunk(dfq_transfer_rx *rx, const dfq_proto_chunk *c, int64_t now_us, dfq_model_request_t *req);

#endif
