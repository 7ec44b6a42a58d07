/* dfq_trainer_models.c: the trainer's latest model: installed after each update, published
 * whole on request of --whole-models, and served in chunks (model_request_t ->
 * model_chunk_t) to the agents: a chunk sent less than DFQ_TRANSFER_RESEND_US before is not
 * sent again, as every robot of a fleet on the bus received it. */
#include <inttypes.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_trainer.h"
#include "dfq_transfer.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"

#define MAX_REQUEST_BYTES 256

void trainer_model_install(trainer *t, trainer_update *u)
{
    trainer_model *m = &t->model;
    dfq_free(m->bytes);
    m->bytes = u->model;
    u->model = NULL;
    m->size = u->model_size;
    m->crc = dfq_transfer_file_crc(m->bytes, m->size);
    m->seq = u->seq;
    m->generation = u->rep.generation;
    m->observations = (int64_t)u->rep.observations;
    m->fqi_iterations = (int)u->rep.fqi.iterations;
}

void trainer_model_publish_whole(trainer *t)
{
    trainer_model *m = &t->model;
    if (!t->o.whole_models || m->size > (size_t)DFQ_MODEL_T_MAX_SIZE)
        return;
    dfq_model_t msg = {dfq_daemon_utime_now(), m->id, m->observations, (int32_t)m->size, m->bytes,
                       (int64_t)dfq_crc32(0, m->bytes, m->size)}; /* model_t: CRC of the data */
    if (dfq_model_t_publish(t->bus.lcm, DFQ_CHANNEL_MODEL, &msg) == 0)
        t->bus.ctr.published++;
}

void trainer_model_free(trainer_model *m)
{
    dfq_free(m->bytes);
    memset(m, 0, sizeof *m);
}

/* Publishes one chunk of the model served (dfq_transfer_serve's callback). */
static int publish_chunk(void *user, const dfq_model_chunk_t *c)
{
    trainer *t = user;
    int rc = dfq_model_chunk_t_publish(t->bus.lcm, DFQ_CHANNEL_MODEL_CHUNK, c);
    if (rc == 0)
        t->bus.ctr.published++;
    return rc;
}

void trainer_on_model_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    dfq_daemon_counters *ctr = &t->bus.ctr;
    if (!dfq_daemon_accept(ctr, TRAINER_NAME, rbuf, channel, MAX_REQUEST_BYTES, __dfq_model_request_t_get_hash()))
        return;
    dfq_model_request_t m;
    if (dfq_proto_parse_model_request(rbuf->data, rbuf->data_size, &m)) {
        dfq_daemon_drop_malformed(ctr, TRAINER_NAME, channel, "cannot decode");
        return;
    }
    dfq_transfer_model served = {t->model.id, t->model.bytes, t->model.size, t->model.crc};
    int verdict = dfq_transfer_serve_recent(&served, &t->model.recent, &m, dfq_daemon_utime_now(),
                                            dfq_daemon_monotonic_us(), publish_chunk, t, NULL);
    if (verdict == DFQ_TRANSFER_BAD_RANGE) {
        dfq_daemon_drop_malformed(ctr, TRAINER_NAME, channel, "negative offset or empty range");
    } else if (verdict == DFQ_TRANSFER_NOT_LATEST) {
        ctr->dropped_out_of_sequence++;
        dfq_daemon_log_drop(TRAINER_NAME, ctr->dropped_out_of_sequence,
                            "request for model %" PRId64 " at %d: the latest is %" PRId64 " (%zu bytes)", m.model_id,
                            m.offset, t->model.id, t->model.size);
        trainer_publish_state(t);
    }
}
