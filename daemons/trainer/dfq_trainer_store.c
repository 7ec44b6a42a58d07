/* dfq_trainer_store.c: the trainer's durable storage. Every accepted transition is appended to
 * the run folder's log (daemons/protocol/dfq_eventlog: sealed events) and, after the waiting
 * messages are handled, synced once for all of them (group commit) before it is acknowledged
 * or handed to the worker; each update_t is logged before its model is published. A restart
 * recovers the log (damage quarantined), reads it back in the same scan, puts every complete
 * episode into the loop, restores the newest autoencoder and schedules one update. The
 * transitions missing from a recovered log are remembered: a copy that arrives fills the gap.
 * A fleet's transitions (fleet_transition_t) are kept contiguous per robot: each robot's next
 * (or one its log lacks) is appended at the trainer's next seq, in the order they arrive. */
#include <errno.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_trainer.h"

/* ---- the restart ---------------------------------------------------------------------- */

/* META "observations=" of a model file, or -1. */
static long model_observations(const char *path)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    if (dfq_model_read_file(path, &buf, &len))
        return -1;
    dfq_model_meta meta;
    dfq_model_meta_read(buf, len, &meta);
    dfq_free(buf);
    return meta.observations;
}

/* Installs the newest autoencoder of the run folder whose generation's first model tells at
 * how many observations it was trained, if the loop holds that many and the log records an
 * update that made it (logged_generation: the one the log's last update reports). A
 * generation written but not logged (the trainer killed between its model files and its
 * update_t) is not used: a replay of the log would not make it, and the next generation the
 * restarted trainer trains replaces its files; nor is one that --accept trial reverted (its
 * files stay until the next candidate's replace them). A trial under way is not resumed:
 * its candidate is restored as final (dfq_loop_restore). */
static int restore_autoencoder(const trainer_run *run, dfq_loop *loop, int32_t logged_generation)
{
    for (int g = 64; g >= 1; g--) {
        char path[4096], name[64];
        snprintf(name, sizeof name, "policy-gen%d.dfq", g);
        if (trainer_join(path, sizeof path, run->dir_models, name))
            return DFQ_ERR_INVALID;
        long trained_at = model_observations(path);
        if (trained_at < 1)
            continue;
        if (g > logged_generation) {
            fprintf(stderr, "%s: %s is of generation %d, newer than the %d of the log's last update; not used\n",
                    run->program, path, g, logged_generation);
            continue;
        }
        snprintf(name, sizeof name, "autoencoder-gen%d.dfq", g);
        trainer_join(path, sizeof path, run->dir_models, name);
        dfq_net *ae = NULL;
        int rc = dfq_model_load_net(path, dfq_loop_autoencoder(loop), &ae);
        if (rc) {
            fprintf(stderr, "%s: cannot use %s: %s\n", run->program, path, dfq_strerror(rc));
            continue;
        }
        if ((size_t)trained_at > dfq_loop_observations(loop)) {
            fprintf(stderr, "%s: %s was trained on %ld observations but the log holds %zu; not used\n",
                    run->program, path, trained_at, dfq_loop_observations(loop));
            dfq_net_destroy(ae);
            continue;
        }
        rc = dfq_loop_restore(loop, ae, g, (size_t)trained_at);
        dfq_net_destroy(ae);
        if (rc)
            return rc;
        fprintf(stderr, "%s: resumed with autoencoder generation %d (trained on %ld observations)\n", run->program,
                g, trained_at);
        return DFQ_OK;
    }
    return DFQ_OK;
}

/* The seqs 1..s->max_seq that the log lacks, into the store. */
static int note_missing(trainer_store *st, const trainer_scan *s, size_t present)
{
    size_t n = (size_t)s->max_seq - present;
    if (n == 0)
        return DFQ_OK;
    if (!(st->missing = malloc(n * sizeof *st->missing)))
        return DFQ_ERR_NOMEM;
    for (int64_t q = 0; q < s->max_seq; q++)
        if (!s->by_seq[q].raw)
            st->missing[st->n_missing++] = q + 1;
    return DFQ_OK;
}

/* Reads the scanned log back (a restart): the loop gets every complete episode, the newest
 * autoencoder is restored and one update over them is scheduled; the rest waits in the
 * worker's queue. Transitions missing from the log (damaged, quarantined by the recovery) are
 * reported and remembered: every intact one is used, and new ones continue after the
 * highest. */
static int resume(trainer *t, trainer_scan *s)
{
    trainer_store *st = &t->store;
    size_t n = 0;
    trainer_item **v = trainer_scan_present(s, &n);
    if (!v)
        return DFQ_ERR_NOMEM;
    int64_t k = trainer_scan_contiguous(s);
    if (k < s->max_seq)
        fprintf(stderr, "%s: %s misses %" PRId64 " of transitions 1..%" PRId64 " (the first: %" PRId64
                        "); using the %zu present (a copy that arrives fills the gap)\n",
                TRAINER_PROGRAM, t->run.path_log, s->max_seq - (int64_t)n, s->max_seq, k + 1, n);
    int64_t last_end = 0;
    int rc = note_missing(st, s, n);
    st->robots = s->robots; /* the fleet's robots: their numbers, and their bounds from here */
    memset(&s->robots, 0, sizeof s->robots);
    for (size_t r = 0; r < st->robots.n; r++)
        st->robots.v[r].acked = st->robots.v[r].contiguous;
    if (!rc)
        rc = trainer_episode_ends(v, n, &st->bounds, &st->robots, NULL, &last_end);
    size_t i = 0;
    for (; i < n && v[i]->seq <= last_end && !rc; i++)
        rc = trainer_add_transition(t->work.loop, v[i]->raw, v[i]->size);
    if (!rc && last_end > 0)
        rc = restore_autoencoder(&t->run, t->work.loop, s->last_generation);
    if (!rc && last_end > 0)
        rc = trainer_points_push(&t->work.points, last_end);
    for (; i < n && !rc; i++) {
        rc = trainer_items_push(&t->work.queue, *v[i]);
        if (!rc)
            v[i]->raw = NULL; /* now the queue's */
    }
    if (!rc) {
        st->stored_seq = st->synced_seq = s->max_seq;
        t->model.update_count = s->last_update;
        t->model.id = s->last_model_id;
        fprintf(stderr,
                "%s: resumed from %s: %zu transitions (%ld unusable events), %" PRId64
                " updates so far; updating over 1..%" PRId64 "\n",
                TRAINER_PROGRAM, t->run.path_log, n, s->bad, s->last_update, last_end);
    }
    free(v);
    return rc;
}

int trainer_store_open(trainer *t)
{
    trainer_store *st = &t->store;
    dfq_proto_bounds_init(&st->bounds);
    dfq_eventlog_report recovered;
    char quarantine[4200];
    trainer_scan s;
    memset(&s, 0, sizeof s);
    s.pixels = t->pixels;
    /* one scan: the recovery's, which hands every intact event (those the log keeps) to s */
    int rc = dfq_eventlog_open_scan(t->run.path_log, trainer_scan_event, &s, &st->log, &recovered, quarantine,
                                    sizeof quarantine);
    if (rc) {
        fprintf(stderr, "%s: cannot open %s: %s\n", TRAINER_PROGRAM, t->run.path_log,
                rc == DFQ_ERR_IO ? strerror(errno) : dfq_strerror(rc));
        trainer_scan_free(&s);
        return 1;
    }
    dfq_eventlog_describe(stderr, TRAINER_PROGRAM, t->run.path_log, &recovered, quarantine);
    int status = trainer_task_from_log(t, &s);
    if (status) {
        trainer_scan_free(&s);
        return status;
    }
    rc = recovered.events > 0 ? resume(t, &s) : DFQ_OK;
    trainer_scan_free(&s);
    if (rc) {
        fprintf(stderr, "%s: cannot resume from %s: %s\n", TRAINER_PROGRAM, t->run.path_log, dfq_strerror(rc));
        return 1;
    }
    return 0;
}

/* ---- storing ---------------------------------------------------------------------------- */

/* The index of seq in the missing list, or -1. */
static long find_missing(const trainer_store *st, int64_t seq)
{
    size_t lo = 0, hi = st->n_missing;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (st->missing[mid] < seq)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < st->n_missing && st->missing[lo] == seq ? (long)lo : -1;
}

/* Appends the transition (of channel's type) to the log and to the unsynced list. 0, or
 * stops the daemon. */
static int append(trainer *t, const char *channel, int64_t seq, const uint8_t *data, size_t size, int64_t recv_utime)
{
    trainer_store *st = &t->store;
    trainer_item it = {seq, malloc(size), size};
    if (!it.raw || trainer_items_push(&st->unsynced, it)) {
        free(it.raw);
        fprintf(stderr, "%s: out of memory; transition %" PRId64 " not stored\n", TRAINER_PROGRAM, seq);
        return DFQ_ERR_NOMEM;
    }
    memcpy(it.raw, data, size);
    errno = 0;
    int rc = dfq_eventlog_append(st->log, channel, recv_utime, data, size);
    if (rc) {
        fprintf(stderr, "%s: cannot append to %s: %s; stopping\n", TRAINER_PROGRAM, t->run.path_log,
                trainer_io_reason(rc));
        st->unsynced.n--;
        free(it.raw);
        dfq_daemon_request_stop();
    }
    return rc;
}

/* A transition at or below the highest stored: a copy of a missing one fills its gap (it
 * goes to the worker with the next update), any other is a re-send, acknowledged again. */
static void store_earlier(trainer *t, const dfq_proto_transition *v, const uint8_t *data, size_t size,
                          int64_t recv_utime)
{
    trainer_store *st = &t->store;
    long at = find_missing(st, v->seq);
    if (at < 0) {
        st->duplicates++;
        t->bus.state_due = 1;
        return;
    }
    if (append(t, DFQ_CHANNEL_TRANSITION, v->seq, data, size, recv_utime))
        return;
    memmove(st->missing + at, st->missing + at + 1, (st->n_missing - (size_t)at - 1) * sizeof *st->missing);
    st->n_missing--;
    st->filled++;
    fprintf(stderr, "%s: transition %" PRId64 " fills a gap of %s (%zu missing)\n", TRAINER_PROGRAM, v->seq,
            t->run.path_log, st->n_missing);
}

/* Feeds a stored transition (at the trainer's seq v->seq) to the bounds b: the update
 * points of the episodes it ends. */
static void feed_bounds(trainer_store *st, dfq_proto_bounds *b, const dfq_proto_transition *v)
{
    int64_t previous = b->last_seq;
    int closes = 0;
    int ends = dfq_proto_bounds_feed(b, v, &closes);
    if (closes)
        trainer_points_push(&st->unsynced_points, previous);
    if (ends)
        trainer_points_push(&st->unsynced_points, v->seq);
}

void trainer_store_transition(trainer *t, const dfq_proto_transition *v, const uint8_t *data, size_t size,
                              int64_t recv_utime)
{
    trainer_store *st = &t->store;
    if (v->seq <= st->stored_seq) {
        store_earlier(t, v, data, size, recv_utime);
        return;
    }
    if (v->seq != st->stored_seq + 1) {
        dfq_daemon_counters *ctr = &t->bus.ctr;
        ctr->dropped_out_of_sequence++;
        st->gaps++;
        st->gap_seq = v->seq;
        st->gap_expected = st->stored_seq + 1;
        dfq_daemon_log_drop(TRAINER_NAME, ctr->dropped_out_of_sequence,
                            "dropped transition %" PRId64 ": expected %" PRId64 " (it will be sent again)", v->seq,
                            st->stored_seq + 1);
        t->bus.state_due = 1;
        return;
    }
    if (append(t, DFQ_CHANNEL_TRANSITION, v->seq, data, size, recv_utime))
        return;
    st->stored_seq = v->seq;
    feed_bounds(st, &st->bounds, v);
}

void trainer_store_fleet_transition(trainer *t, const dfq_proto_transition *v, const uint8_t *data, size_t size,
                                    int64_t recv_utime)
{
    trainer_store *st = &t->store;
    dfq_daemon_counters *ctr = &t->bus.ctr;
    trainer_robot *r = trainer_robots_find(&st->robots, v->robot, 1);
    if (!r) {
        st->robots_refused++;
        dfq_daemon_drop_malformed(ctr, TRAINER_NAME, DFQ_CHANNEL_FLEET_TRANSITION,
                                  "more robots than an acknowledgement lists (or out of memory)");
        return;
    }
    t->bus.state_due = 1; /* a robot re-sending (or a new one) hears where it stands */
    if (trainer_robot_has(r, v->robot_seq)) {
        r->duplicates++;
        st->duplicates++;
        return;
    }
    if (v->robot_seq > r->high + 1) {
        r->gaps++;
        ctr->dropped_out_of_sequence++;
        dfq_daemon_log_drop(TRAINER_NAME, ctr->dropped_out_of_sequence,
                            "dropped transition %" PRId64 " of robot %s: expected %" PRId64 " (it will be sent again)",
                            v->robot_seq, r->name, r->contiguous + 1);
        return;
    }
    int fills = v->robot_seq <= r->high;
    int64_t seq = st->stored_seq + 1;
    uint8_t *copy = malloc(size);
    if (!copy || trainer_robot_put(r, v->robot_seq, seq)) {
        free(copy);
        fprintf(stderr, "%s: out of memory; transition %" PRId64 " of robot %s not stored\n", TRAINER_PROGRAM,
                v->robot_seq, v->robot);
        dfq_daemon_request_stop();
        return;
    }
    memcpy(copy, data, size);
    for (int i = 0; i < 8; i++) /* its place in the trainer's order */
        copy[v->seq_offset + (size_t)i] = (uint8_t)((uint64_t)seq >> (56 - 8 * i));
    int rc = append(t, DFQ_CHANNEL_FLEET_TRANSITION, seq, copy, size, recv_utime);
    free(copy);
    if (rc) {
        r->global[v->robot_seq - 1] = 0;
        return;
    }
    st->stored_seq = seq;
    if (fills)
        st->filled++;
    dfq_proto_transition placed = *v;
    placed.seq = seq;
    feed_bounds(st, &r->bounds, &placed);
}

int trainer_store_commit(trainer *t)
{
    trainer_store *st = &t->store;
    trainer_work *w = &t->work;
    if (st->unsynced.n == st->unsynced.head)
        return DFQ_OK;
    errno = 0;
    int rc = dfq_eventlog_sync(st->log);
    if (rc) {
        fprintf(stderr, "%s: cannot sync %s: %s; stopping\n", TRAINER_PROGRAM, t->run.path_log,
                trainer_io_reason(rc));
        return rc;
    }
    pthread_mutex_lock(&w->mu);
    for (size_t i = st->unsynced.head; i < st->unsynced.n && !rc; i++)
        rc = trainer_items_push(&w->queue, st->unsynced.v[i]);
    for (size_t i = 0; i < st->unsynced_points.n && !rc; i++)
        rc = trainer_points_push(&w->points, st->unsynced_points.v[i]);
    pthread_cond_signal(&w->cv);
    pthread_mutex_unlock(&w->mu);
    if (rc) {
        fprintf(stderr, "%s: out of memory; stopping\n", TRAINER_PROGRAM);
        return rc;
    }
    st->unsynced.n = st->unsynced.head = 0;
    st->unsynced_points.n = 0;
    st->synced_seq = st->stored_seq;
    for (size_t i = 0; i < st->robots.n; i++)
        st->robots.v[i].acked = st->robots.v[i].contiguous;
    trainer_publish_state(t);
    return DFQ_OK;
}

int trainer_store_log_update(trainer *t, int64_t update, const uint8_t *buf, size_t size, int64_t utime)
{
    errno = 0;
    int rc = dfq_eventlog_append(t->store.log, DFQ_CHANNEL_UPDATE, utime, buf, size);
    if (!rc)
        rc = dfq_eventlog_sync(t->store.log);
    if (rc)
        fprintf(stderr, "%s: cannot log update %" PRId64 " in %s: %s; stopping\n", TRAINER_PROGRAM, update,
                t->run.path_log, trainer_io_reason(rc));
    return rc;
}

int trainer_store_close(trainer *t)
{
    trainer_store *st = &t->store;
    int rc = dfq_eventlog_close(st->log);
    st->log = NULL;
    /* the unsynced list is empty after the last commit; its items would be the queue's */
    trainer_items_free(&st->unsynced);
    trainer_points_free(&st->unsynced_points);
    free(st->missing);
    st->missing = NULL;
    st->n_missing = 0;
    trainer_robots_free(&st->robots);
    return rc;
}
