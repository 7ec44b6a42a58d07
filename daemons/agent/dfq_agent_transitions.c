/* dfq_agent_transitions.c: the agent's transitions until the trainer acknowledges them as
 * durably stored (trainer_state_t): numbered from the trainer's count, published in a window,
 * sent again after 0.5 s without progress; and the spool (--spool) that keeps them across a
 * crash of the agent, synced in groups: once when a training episode ends, or after
 * SPOOL_GROUP transitions or SPOOL_GROUP_US, whichever comes first; only synced transitions
 * are published, so each is durable in the spool before the trainer can see it. */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_transition_t.h"

#define MAX_STATE_BYTES 512
#define WINDOW 16 /* unacknowledged transitions in flight (a burst of 16 fits a default 208 KiB
                     UDP receive buffer) */
#define SPOOL_GROUP 64        /* transitions appended to the spool per sync at most */
#define SPOOL_GROUP_US 100000 /* the oldest transition not yet synced waits this long at most */

/* Numbers an encoded transition in place: transition_t.seq, or a robot's robot_seq. */
static void patch_seq(const agent *a, uint8_t *raw, int64_t seq)
{
    size_t at = a->o.fleet ? dfq_proto_fleet_robot_seq_offset(a->o.world) : DFQ_PROTO_TRANSITION_SEQ_OFFSET;
    for (int i = 0; i < 8; i++)
        raw[at + (size_t)i] = (uint8_t)((uint64_t)seq >> (56 - 8 * i));
}

/* Appends a numbered transition to the spool (before it is ever published). */
static int spool_append(agent *a, const unacked *u)
{
    if (!a->tx.spool)
        return DFQ_OK;
    errno = 0; /* spool_failed reports the system's reason */
    const char *channel = a->o.fleet ? DFQ_CHANNEL_FLEET_TRANSITION : DFQ_CHANNEL_TRANSITION;
    int rc = dfq_eventlog_append(a->tx.spool, channel, dfq_daemon_utime_now(), u->raw, u->size);
    if (!rc)
        a->tx.spooled++;
    return rc;
}

static int spool_sync(agent *a)
{
    errno = 0;
    int rc = a->tx.spool ? dfq_eventlog_sync(a->tx.spool) : DFQ_OK;
    if (!rc && a->tx.seq_base)
        a->tx.spool_synced = a->tx.seq_base + a->tx.created - 1;
    return rc;
}

static void spool_failed(agent *a, int rc)
{
    agent_write_failed(a, a->o.spool, rc);
}

/* Group commit: one sync for every transition appended since the last, when forced, after
 * SPOOL_GROUP of them or once the oldest has waited SPOOL_GROUP_US. */
void agent_spool_commit(agent *a, int64_t now, int force)
{
    const agent_transitions *x = &a->tx;
    int64_t last = x->seq_base + x->created - 1;
    if (!x->spool || !x->seq_base || x->spool_synced >= last)
        return;
    if (!force && last - x->spool_synced < SPOOL_GROUP && now - x->spool_since_us < SPOOL_GROUP_US)
        return;
    int rc = spool_sync(a);
    if (rc)
        spool_failed(a, rc);
}

static int number_queue(agent *a)
{
    int rc = DFQ_OK;
    for (size_t i = a->tx.qhead; i < a->tx.qn && !rc; i++)
        if (!a->tx.q[i].seq) {
            a->tx.q[i].seq = a->tx.seq_base + (a->tx.created - (int64_t)(a->tx.qn - i));
            patch_seq(a, a->tx.q[i].raw, a->tx.q[i].seq);
            rc = spool_append(a, &a->tx.q[i]);
        }
    return rc ? rc : spool_sync(a);
}

/* A spooled transition of an earlier run (spool scan callback): kept by seq (a robot's: its
 * own, its name the agent's), last copy wins. */
static int spool_event(void *user, const dfq_eventlog_event *ev)
{
    agent *a = user;
    const uint8_t *data = ev->data;
    size_t size = ev->size;
    dfq_proto_transition v;
    const char *channel = a->o.fleet ? DFQ_CHANNEL_FLEET_TRANSITION : DFQ_CHANNEL_TRANSITION;
    if (strcmp(ev->channel, channel) || dfq_proto_parse_transition(data, size, &v) ||
        !agent_frames(a, v.obs.num_pixels) || dfq_proto_transition_check(&v, (size_t)v.obs.num_pixels) || (a->o.fleet && (!v.robot || strcmp(v.robot, a->o.world))))
        return 0;
    v.seq = v.robot_seq;
    if (a->tx.nrec && v.seq <= a->tx.rec[a->tx.nrec - 1].seq) { /* only ascending runs are kept */
        while (a->tx.nrec && a->tx.rec[a->tx.nrec - 1].seq >= v.seq)
            free(a->tx.rec[--a->tx.nrec].raw);
    }
    if (dfq_grow((void **)&a->tx.rec, &a->tx.reccap, a->tx.nrec + 1, 256, sizeof *a->tx.rec))
        return DFQ_ERR_NOMEM;
    uint8_t *raw = malloc(size);
    if (!raw)
        return DFQ_ERR_NOMEM;
    memcpy(raw, data, size);
    a->tx.rec[a->tx.nrec++] = (unacked){v.seq, raw, size};
    return 0;
}

/* The trainer stores 1..stored: the spooled transitions after it (stored + 1 onwards, without
 * a gap) go to the head of the queue, to be sent before anything new. Returns their count. */
static size_t recover_spool(agent *a, int64_t stored)
{
    size_t first = 0, n = 0;
    while (first < a->tx.nrec && a->tx.rec[first].seq <= stored)
        first++;
    while (first + n < a->tx.nrec && a->tx.rec[first + n].seq == stored + 1 + (int64_t)n)
        n++;
    if (first + n < a->tx.nrec || (n == 0 && first < a->tx.nrec))
        fprintf(stderr, PROGRAM ": the spool holds transitions %" PRId64 "..%" PRId64 " but the trainer stores 1..%" PRId64
                        "; %zu cannot follow and are not sent\n",
                a->tx.rec[0].seq, a->tx.rec[a->tx.nrec - 1].seq, stored, a->tx.nrec - first - n);
    size_t live = a->tx.qn - a->tx.qhead;
    unacked *q = n ? dfq_alloc((n + live + 1024) * sizeof *q) : NULL;
    if (n && !q) {
        fprintf(stderr, PROGRAM ": out of memory; the spooled transitions are not sent\n");
        n = 0;
    }
    if (n) {
        memcpy(q, a->tx.rec + first, n * sizeof *q);
        if (live)
            memcpy(q + n, a->tx.q + a->tx.qhead, live * sizeof *q);
        dfq_free(a->tx.q);
        a->tx.q = q;
        a->tx.qhead = 0;
        a->tx.qn = n + live;
        a->tx.qcap = n + live + 1024;
    }
    for (size_t i = 0; i < a->tx.nrec; i++)
        if (i < first || i >= first + n)
            free(a->tx.rec[i].raw);
    dfq_free(a->tx.rec);
    a->tx.rec = NULL;
    a->tx.nrec = a->tx.reccap = 0;
    a->tx.recovered = (int64_t)n;
    return n;
}

static void publish_transition(agent *a, const unacked *u)
{
    const char *channel = a->o.fleet ? DFQ_CHANNEL_FLEET_TRANSITION : DFQ_CHANNEL_TRANSITION;
    if (lcm_publish(a->trainer_w->lcm, channel, u->raw, (unsigned)u->size) == 0)
        a->ctr.published++;
}

/* Sends what fits the window; after 0.5 s without progress, goes back and sends again. */
void agent_transitions_pump(agent *a, int64_t now)
{
    if (!a->tx.seq_base || a->tx.qhead == a->tx.qn)
        return;
    agent_spool_commit(a, now, 0);
    if (a->tx.sent_upto > a->tx.acked && now - a->tx.ack_progress_us > 500000) {
        a->tx.sent_upto = a->tx.acked;
        a->tx.ack_progress_us = now;
        a->tx.resends++;
    }
    for (size_t i = a->tx.qhead; i < a->tx.qn; i++) {
        const unacked *u = &a->tx.q[i];
        if (u->seq > a->tx.acked + WINDOW || (a->tx.spool && u->seq > a->tx.spool_synced))
            break;
        if (u->seq > a->tx.sent_upto) {
            if (a->tx.sent_upto == a->tx.acked)
                a->tx.ack_progress_us = now; /* nothing was in flight: the timer starts now */
            publish_transition(a, u);
            a->tx.sent_upto = u->seq;
        }
    }
}

/* The trainer acknowledges 1..stored of this agent's transitions (trainer_state_t's
 * stored_seq, or a robot's count in robot_ack_t): the first time, the numbering starts after
 * it (after the spool's transitions it lacks, which go first); later ones drop what is
 * acknowledged from the queue. */
static void take_ack(agent *a, int64_t stored, int64_t model_id, int64_t now)
{
    if (!a->tx.ack_heard) {
        a->tx.ack_heard = 1;
        size_t r = recover_spool(a, stored);
        /* the first transition created gets stored + 1, after what the spool brought back */
        a->tx.seq_base = stored + 1 + (int64_t)r;
        a->tx.acked = a->tx.sent_upto = stored;
        a->tx.ack_progress_us = now;
        int rc = number_queue(a);
        if (rc)
            spool_failed(a, rc);
        fprintf(stderr, PROGRAM ": trainer heard: %" PRId64 " transitions %s, model %" PRId64 "; numbering from %" PRId64
                        "%s\n",
                stored, a->o.fleet ? "of this robot stored" : "stored", model_id, a->tx.seq_base,
                r ? " (after the spooled ones, sent first)" : "");
        if (r)
            fprintf(stderr, PROGRAM ": %zu transitions of the spool (%" PRId64 "..%" PRId64 ") are sent again\n", r,
                    stored + 1, stored + (int64_t)r);
    }
    int64_t last = a->tx.seq_base + a->tx.created - 1;
    int64_t ack = stored < last ? stored : last;
    if (stored < a->tx.acked) {
        a->ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_out_of_sequence,
                            "the trainer stores %" PRId64 " transitions but acknowledged %" PRId64
                            " before (another log?)",
                            stored, a->tx.acked);
    }
    if (ack > a->tx.acked) {
        a->tx.acked = ack;
        a->tx.ack_progress_us = now;
        while (a->tx.qhead < a->tx.qn && a->tx.q[a->tx.qhead].seq && a->tx.q[a->tx.qhead].seq <= ack) {
            free(a->tx.q[a->tx.qhead].raw);
            a->tx.qhead++;
        }
        if (a->tx.qhead == a->tx.qn)
            a->tx.qhead = a->tx.qn = 0;
        if (a->tx.sent_upto < a->tx.acked)
            a->tx.sent_upto = a->tx.acked;
    }
}

void agent_on_trainer_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((agent_world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, MAX_STATE_BYTES, __dfq_trainer_state_t_get_hash()))
        return;
    dfq_trainer_state_t s;
    if (dfq_proto_parse_trainer_state(rbuf->data, rbuf->data_size, &s) || s.stored_seq < 0 || s.model_id < 0) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode, or a negative sequence number");
        return;
    }
    int64_t now = dfq_daemon_monotonic_us();
    if (a->tr.heard && a->tr.silent_logged_us)
        fprintf(stderr, PROGRAM ": trainer heard again\n");
    a->tr.heard = 1;
    a->tr.heard_us = now;
    a->tr.silent_logged_us = 0;
    a->tr.ts = s;
    if (!a->o.fleet) {
        take_ack(a, s.stored_seq, s.model_id, now);
        return;
    }
    /* a robot: the trainer sends a robot_ack_t after each state once it knows a robot; two
     * states without one between them: it knows none, so none of this robot's is stored (a
     * spool's transitions are sent from 1; the trainer keeps each robot's once) */
    if (++a->tx.states_since_robot_ack >= 2 && !a->tx.ack_heard)
        take_ack(a, 0, s.model_id, now);
}

void agent_on_robot_ack(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((agent_world *)user)->a;
    size_t max = 64 + (size_t)DFQ_ROBOT_ACK_T_MAX_ROBOTS * (DFQ_PROTO_ROBOT_NAME_MAX + 1 + 4 + 16);
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, max, __dfq_robot_ack_t_get_hash()))
        return;
    dfq_proto_robot_ack ack;
    const char *why = dfq_proto_parse_robot_ack(rbuf->data, rbuf->data_size, &ack) ? "cannot decode"
                                                                                     : dfq_proto_robot_ack_check(&ack);
    if (why) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, why);
        return;
    }
    a->tx.states_since_robot_ack = 0;
    int32_t i = dfq_proto_robot_ack_find(&ack, a->o.world);
    a->tx.fleet_model_id = ack.model_id;
    a->tx.fleet_covered = dfq_proto_robot_ack_model_seq(&ack, i);
    take_ack(a, dfq_proto_robot_ack_stored(&ack, i), ack.model_id, dfq_daemon_monotonic_us());
}

int agent_model_covers(const agent *a, int64_t seq)
{
    const agent_models *m = &a->m;
    if (!a->o.fleet)
        return (m->pending && m->pend.seq >= seq) || m->cur.seq >= seq;
    int64_t newest = m->pending && m->pend.id > m->cur.id ? m->pend.id : m->cur.id;
    return a->tx.fleet_covered >= seq && newest >= a->tx.fleet_model_id;
}

/* Stores the transition prev --action--> o (pixels of o copied in the encoding). */
int agent_make_transition(agent *a, const dfq_proto_obs *o)
{
    dfq_transition_t t;
    memset(&t, 0, sizeof t);
    dfq_observation_t *m[2] = {&t.observation, &t.next_observation};
    const dfq_proto_obs *src[2] = {&a->ep.prev, o};
    for (int i = 0; i < 2; i++) {
        const dfq_proto_obs *s = src[i];
        *m[i] = (dfq_observation_t){s->utime, s->episode, s->step, s->last_action, s->reward, (int8_t)s->terminal,
                                    (int8_t)s->timeout, s->width, s->height, s->num_pixels,
                                    (uint8_t *)(i == 0 ? a->ep.prev_pixels : s->pixels), s->noise_sigma,
                                    s->pixels_per_metre, (int8_t)s->has_true_state, s->true_x, s->true_y};
    }
    t.utime = dfq_daemon_utime_now();
    t.action = (int8_t)a->ep.action;
    t.reward = o->reward;
    t.terminal = (int8_t)o->terminal;
    t.timeout = (int8_t)o->timeout;
    a->tx.created++;
    int64_t seq = a->tx.seq_base ? a->tx.seq_base + a->tx.created - 1 : 0;
    /* a robot's: its name and its own number, the trainer's seq 0 (the trainer sets it) */
    dfq_fleet_transition_t f = {t.utime, DFQ_FLEET_TRANSITION_T_VERSION, (char *)a->o.world, seq, t};
    t.seq = a->o.fleet ? 0 : seq;
    f.transition.seq = 0;
    int size = a->o.fleet ? dfq_fleet_transition_t_encoded_size(&f) : dfq_transition_t_encoded_size(&t);
    uint8_t *raw = malloc((size_t)size);
    int done = !raw ? -1
               : a->o.fleet ? dfq_fleet_transition_t_encode(raw, 0, size, &f)
                            : dfq_transition_t_encode(raw, 0, size, &t);
    if (done != size) {
        free(raw);
        a->tx.created--;
        return DFQ_ERR_NOMEM;
    }
    if (a->tx.qn == a->tx.qcap && a->tx.qhead > 0) { /* compact first */
        memmove(a->tx.q, a->tx.q + a->tx.qhead, (a->tx.qn - a->tx.qhead) * sizeof *a->tx.q);
        a->tx.qn -= a->tx.qhead;
        a->tx.qhead = 0;
    }
    if (dfq_grow((void **)&a->tx.q, &a->tx.qcap, a->tx.qn + 1, 1024, sizeof *a->tx.q)) {
        free(raw);
        a->tx.created--;
        return DFQ_ERR_NOMEM;
    }
    a->tx.q[a->tx.qn++] = (unacked){seq, raw, (size_t)size};
    if (seq) { /* numbered: in the spool before it is published (synced by agent_spool_commit) */
        if (a->tx.spool && a->tx.spool_synced == seq - 1)
            a->tx.spool_since_us = dfq_daemon_monotonic_us();
        int rc = spool_append(a, &a->tx.q[a->tx.qn - 1]);
        if (rc) {
            spool_failed(a, rc);
            return DFQ_OK;
        }
    }
    agent_transitions_pump(a, dfq_daemon_monotonic_us());
    return DFQ_OK;
}

/* --spool FILE: opens it (a torn end recovered) and keeps what an earlier run numbered, to
 * be sent first. 0, or 1 with the reason printed. */
int agent_open_spool(agent *a)
{
    if (!a->o.spool)
        return 0;
    dfq_eventlog_report recovered;
    char quarantine[4200];
    int rc;
    if ((rc = dfq_eventlog_open(a->o.spool, &a->tx.spool, &recovered, quarantine, sizeof quarantine)) != 0 ||
        (rc = dfq_eventlog_scan(a->o.spool, spool_event, a, NULL)) != 0) {
        fprintf(stderr, PROGRAM ": cannot use the spool %s: %s\n", a->o.spool,
                rc == DFQ_ERR_IO ? strerror(errno) : dfq_strerror(rc));
        return 1;
    }
    dfq_eventlog_describe(stderr, PROGRAM, a->o.spool, &recovered, quarantine);
    if (a->tx.nrec)
        fprintf(stderr, PROGRAM ": the spool %s holds transitions %" PRId64 "..%" PRId64
                        " of an earlier run; those the trainer lacks go first\n",
                a->o.spool, a->tx.rec[0].seq, a->tx.rec[a->tx.nrec - 1].seq);
    return 0;
}

size_t agent_unacknowledged(const agent *a)
{
    return a->tx.qn - a->tx.qhead + a->tx.nrec;
}

void agent_transitions_free(agent *a)
{
    if (a->tx.spool)
        fprintf(stderr, PROGRAM ": spool: %" PRId64 " transitions appended, %" PRId64 " brought back from it\n",
                a->tx.spooled, a->tx.recovered);
    dfq_eventlog_close(a->tx.spool);
    a->tx.spool = NULL;
    for (size_t i = 0; i < a->tx.nrec; i++)
        free(a->tx.rec[i].raw);
    dfq_free(a->tx.rec);
    a->tx.rec = NULL;
    a->tx.nrec = a->tx.reccap = 0;
    for (size_t i = a->tx.qhead; i < a->tx.qn; i++)
        free(a->tx.q[i].raw);
    dfq_free(a->tx.q);
    a->tx.q = NULL;
    a->tx.qn = a->tx.qhead = a->tx.qcap = 0;
}
