/* dfq_trainer_bus.c: the trainer's LCM side: transitions screened (hardened views of
 * daemons/protocol, the task's fit) and handed to the store, the task announcements
 * (dfq_trainer_task.c), acknowledgements (trainer_state_t) after each
 * group commit and as a heartbeat, status replies and heartbeats, each update announced
 * (update_t) once it is logged, and the main loop that drives it all. */
#include <errno.h>
#include <inttypes.h>
#include <poll.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_trainer.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

/* The acknowledgement of every robot of a fleet (none before the first robot's transition):
 * what each has stored and synced, and what the latest model covers of it. */
static void publish_robot_ack(trainer *t)
{
    trainer_robots *rs = &t->store.robots;
    if (rs->n == 0)
        return;
    char *names[DFQ_ROBOT_ACK_T_MAX_ROBOTS];
    int64_t stored[DFQ_ROBOT_ACK_T_MAX_ROBOTS], covered[DFQ_ROBOT_ACK_T_MAX_ROBOTS];
    for (size_t i = 0; i < rs->n; i++) {
        trainer_robot *r = &rs->v[i];
        if (t->model.bytes)
            trainer_robot_cover(r, t->model.seq);
        names[i] = r->name;
        stored[i] = r->acked;
        covered[i] = r->covered < r->acked ? r->covered : r->acked;
    }
    dfq_robot_ack_t a = {.utime = dfq_daemon_utime_now(),
                         .version = DFQ_ROBOT_ACK_T_VERSION,
                         .model_id = t->model.bytes ? t->model.id : 0,
                         .num_robots = (int32_t)rs->n,
                         .robots = names,
                         .stored_seq = stored,
                         .model_seq = covered};
    if (dfq_robot_ack_t_publish(t->bus.lcm, DFQ_CHANNEL_ROBOT_ACK, &a) == 0)
        t->bus.ctr.published++;
}

void trainer_publish_state(trainer *t)
{
    const trainer_model *m = &t->model;
    dfq_trainer_state_t s;
    memset(&s, 0, sizeof s);
    s.utime = dfq_daemon_utime_now();
    s.stored_seq = t->store.synced_seq;
    /* after a restart the ids go on from the log, but until the first update there is no model
     * to hand out: announce none (an id with size 0 is an impossible announcement) */
    s.model_id = m->bytes ? m->id : 0;
    s.model_seq = m->bytes ? m->seq : 0;
    s.model_size = (int32_t)m->size;
    s.model_checksum = m->crc;
    s.generation = m->generation;
    s.num_observations = m->observations;
    s.fqi_iterations = m->fqi_iterations;
    pthread_mutex_lock(&t->work.mu);
    s.training = t->work.busy;
    /* the queue holds what is synced and not yet in the loop: up to synced_seq */
    s.pending_seq = t->work.queue.n > t->work.queue.head ? t->store.synced_seq : m->seq;
    pthread_mutex_unlock(&t->work.mu);
    if (dfq_trainer_state_t_publish(t->bus.lcm, DFQ_CHANNEL_TRAINER_STATE, &s) == 0)
        t->bus.ctr.published++;
    publish_robot_ack(t);
    t->bus.state_due = 0;
}

static void publish_status(trainer *t, int64_t request_id)
{
    const trainer_store *st = &t->store;
    snprintf(t->bus.detail, sizeof t->bus.detail,
             "task %s, stored %" PRId64 ", model %" PRId64 " (gen %d) covers %" PRId64 ", %s, %" PRId64
             " duplicates, %" PRId64 " gaps (last: %" PRId64 " while %" PRId64 " expected), %zu missing, %" PRId64 " filled",
             trainer_task_label(t), st->synced_seq, t->model.id, t->model.generation, t->model.seq,
             trainer_worker_busy(t) ? "training" : "idle", st->duplicates, st->gaps, st->gap_seq, st->gap_expected,
             st->n_missing, st->filled);
    size_t used = strlen(t->bus.detail);
    for (size_t i = 0; i < st->robots.n && used < sizeof t->bus.detail; i++) { /* as room allows */
        const trainer_robot *r = &st->robots.v[i];
        int k = snprintf(t->bus.detail + used, sizeof t->bus.detail - used, "; %s %" PRId64, r->name, r->acked);
        used = k < 0 ? sizeof t->bus.detail : used + (size_t)k;
    }
    dfq_status_t s;
    dfq_daemon_fill_status(&t->bus.ctr, TRAINER_NAME, t->bus.detail, 0, 0, &s);
    s.request_id = request_id;
    if (dfq_status_t_publish(t->bus.lcm, DFQ_CHANNEL_STATUS, &s) == 0)
        t->bus.ctr.published++;
}

/* A transition_t (DFQ_TRANSITION) or a robot's fleet_transition_t (DFQ_FLEET_TRANSITION),
 * screened and handed to the store. */
static void on_transition(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    int fleet = !strcmp(channel, DFQ_CHANNEL_FLEET_TRANSITION);
    size_t max = 2 * (t->pixels + 128) + 256 + (fleet ? 96 : 0);
    int64_t hash = fleet ? __dfq_fleet_transition_t_get_hash() : __dfq_transition_t_get_hash();
    if (!dfq_daemon_accept(&t->bus.ctr, TRAINER_NAME, rbuf, channel, max, hash))
        return;
    dfq_proto_transition v;
    if (dfq_proto_parse_transition(rbuf->data, rbuf->data_size, &v)) {
        dfq_daemon_drop_malformed(&t->bus.ctr, TRAINER_NAME, channel, "cannot decode");
        return;
    }
    const char *why = dfq_proto_transition_check(&v, t->pixels);
    int late = 0;
    if (!why)
        why = trainer_task_admits(t, &v, &late);
    if (why && late) {
        dfq_daemon_drop_out_of_sequence(&t->bus.ctr, TRAINER_NAME, channel, why);
        return;
    }
    if (why) {
        dfq_daemon_drop_malformed(&t->bus.ctr, TRAINER_NAME, channel, why);
        return;
    }
    if (!fleet != !v.robot) { /* the fingerprint was screened: cannot happen */
        dfq_daemon_drop_malformed(&t->bus.ctr, TRAINER_NAME, channel, "another type than the channel's");
        return;
    }
    if (fleet)
        trainer_store_fleet_transition(t, &v, rbuf->data, rbuf->data_size, rbuf->recv_utime);
    else
        trainer_store_transition(t, &v, rbuf->data, rbuf->data_size, rbuf->recv_utime);
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    int64_t id;
    if (dfq_daemon_status_request_for(&t->bus.ctr, TRAINER_NAME, rbuf, channel, &id)) {
        trainer_store_commit(t); /* the status counts what was received before the request */
        publish_status(t, id);
    }
}

static void fill_update_msg(const trainer_update *r, int64_t update, int64_t model_id, dfq_update_t *u)
{
    memset(u, 0, sizeof *u);
    u->utime = dfq_daemon_utime_now();
    u->update = update;
    u->seq = r->seq;
    u->model_id = model_id;
    u->generation = r->rep.generation;
    u->trained = r->rep.trained && !r->rep.kept_previous;
    u->kept_previous = r->rep.kept_previous;
    u->transferred = r->rep.transferred;
    u->num_observations = (int64_t)r->rep.observations;
    u->fqi_iterations = (int32_t)r->rep.fqi.iterations;
    u->seconds_train = r->rep.seconds_train;
    u->seconds_encode = r->rep.seconds_encode;
    u->seconds_fqi = r->rep.seconds_fqi;
    u->seconds_total = r->seconds_total;
    u->reconstruction_error = r->rep.trained ? r->rep.autoencoder.final_error : 0.0;
}

/* Takes the worker's result: logs the update, makes its model the latest, announces it. */
static int take_result(trainer *t)
{
    trainer_update r;
    if (!trainer_worker_take(t, &r))
        return DFQ_OK;
    if (r.rc) {
        if (!dfq_daemon_stop_requested())
            fprintf(stderr, "%s: update failed: %s; stopping\n", TRAINER_PROGRAM, r.why[0] ? r.why : dfq_strerror(r.rc));
        return r.rc;
    }
    int64_t update = ++t->model.update_count, model_id = ++t->model.id;
    dfq_update_t u;
    fill_update_msg(&r, update, model_id, &u);
    int size = dfq_update_t_encoded_size(&u);
    uint8_t buf[512];
    int rc = size > (int)sizeof buf || dfq_update_t_encode(buf, 0, size, &u) < 0 ? DFQ_ERR_INVALID : DFQ_OK;
    if (!rc)
        rc = trainer_store_log_update(t, update, buf, (size_t)size, u.utime);
    if (rc) {
        dfq_free(r.model);
        return rc;
    }
    trainer_model_install(t, &r);
    trainer_run_record(&t->run, update, model_id, &r, t->model.crc);
    if (dfq_update_t_publish(t->bus.lcm, DFQ_CHANNEL_UPDATE, &u) == 0)
        t->bus.ctr.published++;
    trainer_model_publish_whole(t);
    trainer_publish_state(t);
    return DFQ_OK;
}

int trainer_serve_finish(trainer *t)
{
    int rc = take_result(t);
    return rc == DFQ_ERR_STATE ? DFQ_OK : rc; /* a training stopped by the request */
}

static int heartbeat_due(int64_t *next, double interval, int64_t now)
{
    if (now < *next)
        return 0;
    *next = now + (int64_t)(interval * 1e6);
    return 1;
}

/* Handles what is waiting on the bus (up to 512 messages, then the commit comes first). */
static int drain_bus(trainer *t, int fd)
{
    for (int k = 0; k < 512; k++) {
        if (lcm_handle(t->bus.lcm) != 0)
            return DFQ_ERR_LCM;
        struct pollfd q = {fd, POLLIN, 0};
        if (poll(&q, 1, 0) <= 0)
            break;
    }
    return DFQ_OK;
}

/* The main loop: heartbeats, the bus drained and then one durable write for all of it (group
 * commit), the worker's results taken; until a stop request or an error. */
static int serve_loop(trainer *t)
{
    int fd = lcm_get_fileno(t->bus.lcm), rc = DFQ_OK;
    int64_t next_status = 0, next_state = 0;
    while (!rc && !dfq_daemon_stop_requested()) {
        int64_t now = dfq_daemon_monotonic_us();
        if (heartbeat_due(&next_status, t->o.status_interval, now))
            publish_status(t, 0);
        if (heartbeat_due(&next_state, t->o.state_interval, now))
            t->bus.state_due = 1;
        if (t->bus.state_due)
            trainer_publish_state(t);
        struct pollfd p[2] = {{fd, POLLIN, 0}, {t->work.wake[0], POLLIN, 0}};
        int n = poll(p, 2, 50);
        if (n < 0 && errno != EINTR)
            return DFQ_ERR_LCM;
        if (n > 0 && (p[0].revents & POLLIN))
            rc = drain_bus(t, fd);
        if (!rc)
            rc = trainer_store_commit(t);
        if (!rc && n > 0 && (p[1].revents & POLLIN)) {
            char buf[64];
            if (read(t->work.wake[0], buf, sizeof buf) < 0) { /* nothing to do: take_result checks */
            }
        }
        if (!rc)
            rc = take_result(t);
    }
    return rc;
}

int trainer_serve(trainer *t)
{
    lcm_t *lcm = t->bus.lcm;
    /* transitions queue deep (a fleet's or a re-sending agent's bursts), the rest as usual */
    struct {
        const char *channel;
        lcm_msg_handler_t handler;
        int capacity;
    } subs[] = {{DFQ_CHANNEL_TRANSITION, on_transition, 100000},
                {DFQ_CHANNEL_FLEET_TRANSITION, on_transition, 100000},
                {DFQ_CHANNEL_MODEL_REQUEST, trainer_on_model_request, DFQ_DAEMON_QUEUE_CAPACITY},
                {DFQ_CHANNEL_STATUS_REQUEST, on_status_request, DFQ_DAEMON_QUEUE_CAPACITY},
                {DFQ_CHANNEL_TASK, trainer_on_task, DFQ_DAEMON_QUEUE_CAPACITY}};
    enum { N_SUBS = sizeof subs / sizeof subs[0] };
    lcm_subscription_t *sub[N_SUBS];
    int rc = DFQ_OK;
    for (int i = 0; i < N_SUBS; i++) {
        sub[i] = lcm_subscribe(lcm, subs[i].channel, subs[i].handler, t);
        if (sub[i])
            lcm_subscription_set_queue_capacity(sub[i], subs[i].capacity);
        else
            rc = DFQ_ERR_LCM;
    }
    if (!rc)
        rc = serve_loop(t);
    for (int i = 0; i < N_SUBS; i++)
        if (sub[i])
            lcm_unsubscribe(lcm, sub[i]);
    return rc;
}
