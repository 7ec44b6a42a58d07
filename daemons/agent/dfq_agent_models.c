/* dfq_agent_models.c: the agent's models: --model to start with, the trainer's models fetched
 * in chunks through dfq_transfer (or whole on DFQ_MODEL), kept pending once verified and
 * installed between episodes. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"

static void model_rejected(agent *a, const char *why)
{
    a->m.rejected++;
    a->ctr.dropped_malformed++;
    dfq_daemon_log_drop(NAME, a->ctr.dropped_malformed, "rejected a model: %s", why);
}

/* A verified model file becomes the pending policy (installed at the next episode start). */
static int accept_model(agent *a, const uint8_t *buf, size_t len, model_info info)
{
    dfq_policy *p = NULL;
    int gen = -1;
    int rc = dfq_policy_from_model(&p, buf, len, a->num_actions, (int)a->o.threads, &gen);
    if (rc) {
        char why[128];
        snprintf(why, sizeof why, "model %" PRId64 ": %s", info.id, dfq_strerror(rc));
        model_rejected(a, why);
        return rc;
    }
    if (dfq_policy_inputs(p) != a->inputs) {
        dfq_policy_destroy(p);
        model_rejected(a, "its encoder expects images of another size");
        return DFQ_ERR_TOPOLOGY;
    }
    info.generation = gen;
    dfq_model_meta meta;
    dfq_model_meta_read(buf, len, &meta);
    info.seq = meta.transitions;
    info.observations = meta.observations;
    dfq_policy_destroy(a->m.pending);
    a->m.pending = p;
    a->m.pend = info;
    return DFQ_OK;
}

void agent_install_pending(agent *a)
{
    if (!a->m.pending)
        return;
    dfq_policy_destroy(a->m.policy);
    a->m.policy = a->m.pending;
    a->ep.have_code = 0; /* another encoder: a change of code means nothing across it */
    a->m.cur = a->m.pend;
    a->m.pending = NULL;
    a->m.installed++;
}

/* --model: the policy to start with instead of pi_0. 0, or 1 with the reason printed. */
int agent_start_model(agent *a)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_read_file(a->o.model, &buf, &len);
    if (!rc)
        rc = accept_model(a, buf, len, (model_info){0, -1, -1, -1, 0});
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot use the model %s: %s\n", a->o.model, dfq_strerror(rc));
        return 1;
    }
    /* an encoder without a Q-function is generation 0's random policy (the trainer's
     * latest.dfq before its first training); a whole autoencoder is the wrong file */
    if (!dfq_policy_qfunction(a->m.pending) && dfq_policy_code_size(a->m.pending) == a->inputs) {
        fprintf(stderr, PROGRAM ": cannot use the model %s: it is an autoencoder without a "
                        "Q-function; --model needs a policy: encoder and Q-function, as "
                        "models/policy-genG.dfq of a run\n", a->o.model);
        return 1;
    }
    agent_install_pending(a);
    return 0;
}

static int64_t newest_model_id(const agent *a)
{
    return a->m.pending && a->m.pend.id > a->m.cur.id ? a->m.pend.id : a->m.cur.id;
}

static void publish_request(agent *a, dfq_model_request_t *r)
{
    r->utime = dfq_daemon_utime_now();
    if (dfq_model_request_t_publish(a->trainer_w->lcm, DFQ_CHANNEL_MODEL_REQUEST, r) == 0)
        a->ctr.published++;
}

/* Starts or keeps fetching the model the trainer announced. */
void agent_fetch_pump(agent *a, int64_t now)
{
    if (!a->tr.heard)
        return;
    const dfq_trainer_state_t *ts = &a->tr.ts;
    int64_t fetching = a->m.rx.id;
    dfq_model_request_t r;
    int v = dfq_transfer_rx_pump(&a->m.rx, ts->model_id, ts->model_size, (uint32_t)ts->model_checksum,
                                 newest_model_id(a), now, &r);
    if (v == DFQ_TRANSFER_BAD_SIZE)
        model_rejected(a, "announced with an impossible size");
    if (v != DFQ_TRANSFER_REQUEST)
        return;
    if (a->m.rx.id != fetching) /* a new fetch: what the trainer says of the model */
        a->m.fetch_info = (model_info){ts->model_id, ts->model_seq, ts->num_observations, ts->generation,
                                       ts->fqi_iterations};
    publish_request(a, &r);
}

void agent_on_chunk(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((agent_world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, DFQ_TRANSFER_CHUNK_BYTES + 256,
                           __dfq_model_chunk_t_get_hash()))
        return;
    dfq_proto_chunk c;
    if (dfq_proto_parse_chunk(rbuf->data, rbuf->data_size, &c)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode");
        return;
    }
    dfq_transfer_rx *rx = &a->m.rx;
    int64_t id = rx->id;
    dfq_model_request_t r;
    char why[96];
    switch (dfq_transfer_rx_chunk(rx, &c, dfq_daemon_monotonic_us(), &r)) {
    case DFQ_TRANSFER_MISFIT:
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "a chunk that does not fit the model being fetched");
        return;
    case DFQ_TRANSFER_REQUEST: /* the range asked for is complete: the next one */
        publish_request(a, &r);
        return;
    case DFQ_TRANSFER_CORRUPT:
        snprintf(why, sizeof why, "model %" PRId64 " does not match its announced checksum", id);
        model_rejected(a, why);
        return;
    case DFQ_TRANSFER_BAD_TRAILER:
        snprintf(why, sizeof why, "model %" PRId64 " fails its own checksum", id);
        model_rejected(a, why);
        return;
    case DFQ_TRANSFER_COMPLETE:
        if (accept_model(a, rx->buf, (size_t)rx->size, a->m.fetch_info))
            dfq_transfer_rx_give_up(rx);
        else
            dfq_transfer_rx_reset(rx);
        return;
    default: /* another model's, a duplicate, or stored */
        return;
    }
}

void agent_on_model(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((agent_world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, (size_t)DFQ_MODEL_T_MAX_SIZE + 256, __dfq_model_t_get_hash()))
        return;
    dfq_proto_model m;
    if (dfq_proto_parse_model(rbuf->data, rbuf->data_size, &m)) {
        model_rejected(a, "undecodable model_t");
        return;
    }
    if (dfq_crc32(0, m.data, (size_t)m.size) != (uint32_t)m.checksum || (m.checksum >> 32) != 0) {
        model_rejected(a, "model_t fails its checksum");
        return;
    }
    if (m.generation <= newest_model_id(a) || m.generation == a->m.rx.bad_id)
        return;
    model_info info = {m.generation, -1, m.num_observations, -1, 0};
    if (a->tr.heard && a->tr.ts.model_id == m.generation)
        info.fqi_iterations = a->tr.ts.fqi_iterations;
    if (accept_model(a, m.data, (size_t)m.size, info) == 0 && a->m.rx.id == m.generation)
        dfq_transfer_rx_reset(&a->m.rx);
}

void agent_models_free(agent *a)
{
    dfq_transfer_rx_reset(&a->m.rx);
    dfq_policy_destroy(a->m.policy);
    dfq_policy_destroy(a->m.pending);
    a->m.policy = a->m.pending = NULL;
}
