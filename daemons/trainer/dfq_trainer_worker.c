/* dfq_trainer_worker.c: the trainer's worker thread: it takes the next update point (the next
 * episode end, or with --updates latest the last one), adds the synced transitions up to it
 * to the loop, runs the update (dfq_trainer_run) and hands the result to the LCM thread,
 * waking it through a pipe. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_trainer.h"

/* Under w->mu: takes the next update point and the queued transitions up to it (moved into
 * *batch, *n of them). Returns the point, or -1 if out of memory. */
static int64_t take_batch(trainer_work *w, trainer_item **batch, size_t *n)
{
    int64_t target = w->updates == UPDATES_LATEST ? w->points.v[w->points.n - 1] : w->points.v[0];
    size_t drop = 0;
    while (drop < w->points.n && w->points.v[drop] <= target)
        drop++;
    memmove(w->points.v, w->points.v + drop, (w->points.n - drop) * sizeof *w->points.v);
    w->points.n -= drop;
    size_t first = w->queue.head, last = first;
    while (last < w->queue.n && w->queue.v[last].seq <= target)
        last++;
    *n = last - first;
    *batch = malloc((*n ? *n : 1) * sizeof **batch);
    if (!*batch)
        return -1;
    if (*n) /* none after a restart's first update: they are in the loop already */
        memcpy(*batch, w->queue.v + first, *n * sizeof **batch);
    w->queue.head = last;
    return target;
}

static void *worker_main(void *arg)
{
    trainer *t = arg;
    trainer_work *w = &t->work;
    pthread_mutex_lock(&w->mu);
    while (!w->stop) {
        if (w->points.n == 0 || w->has_result) {
            pthread_cond_wait(&w->cv, &w->mu);
            continue;
        }
        trainer_item *batch;
        size_t n;
        int64_t target = take_batch(w, &batch, &n);
        if (target < 0) {
            w->res.rc = DFQ_ERR_NOMEM;
            w->has_result = 1;
            break;
        }
        w->busy = 1;
        pthread_mutex_unlock(&w->mu);

        int rc = DFQ_OK;
        for (size_t i = 0; i < n; i++) {
            if (!rc)
                rc = trainer_add_transition(w->loop, batch[i].raw, batch[i].size);
            free(batch[i].raw);
        }
        free(batch);
        trainer_update r;
        if (!rc)
            rc = trainer_run_update(&t->run, w->loop, target, &r);
        else
            memset(&r, 0, sizeof r);
        r.rc = rc;
        r.seq = target;

        pthread_mutex_lock(&w->mu);
        w->res = r;
        w->has_result = 1;
        w->busy = 0;
        char one = 1;
        if (write(w->wake[1], &one, 1) < 0) { /* the main loop also polls on a timeout */
        }
        if (rc)
            break;
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

int trainer_worker_start(trainer *t)
{
    trainer_work *w = &t->work;
    w->updates = t->o.updates;
    if (pipe(w->wake) != 0)
        return DFQ_ERR_IO;
    if (pthread_create(&w->thread, NULL, worker_main, t) != 0)
        return DFQ_ERR_THREAD;
    return DFQ_OK;
}

void trainer_worker_join(trainer *t)
{
    trainer_work *w = &t->work;
    pthread_mutex_lock(&w->mu);
    w->stop = 1;
    pthread_cond_broadcast(&w->cv);
    pthread_mutex_unlock(&w->mu);
    dfq_daemon_request_stop(); /* a training in progress stops at its next epoch */
    pthread_join(w->thread, NULL);
}

void trainer_worker_free(trainer *t)
{
    trainer_work *w = &t->work;
    if (w->has_result)
        dfq_free(w->res.model);
    w->has_result = 0;
    trainer_items_free(&w->queue);
    trainer_points_free(&w->points);
    close(w->wake[0]);
    close(w->wake[1]);
}

int trainer_worker_take(trainer *t, trainer_update *out)
{
    trainer_work *w = &t->work;
    pthread_mutex_lock(&w->mu);
    int got = w->has_result;
    if (got) {
        *out = w->res;
        w->has_result = 0;
        pthread_cond_signal(&w->cv);
    }
    pthread_mutex_unlock(&w->mu);
    return got;
}

int trainer_worker_busy(trainer *t)
{
    pthread_mutex_lock(&t->work.mu);
    int busy = t->work.busy;
    pthread_mutex_unlock(&t->work.mu);
    return busy;
}
