/* dfq_pool.c: persistent pthread workers woken by a generation counter. */
#include "dfq_pool.h"

#include <pthread.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

struct dfq_pool {
    int n_threads;
    pthread_t *workers;
    pthread_mutex_t lock;
    pthread_cond_t wake;    /* a new job (or shutdown) is posted */
    pthread_cond_t done;    /* the last worker finished the job */
    unsigned long generation;
    int pending;            /* workers still running the current job */
    int shutdown;
    dfq_pool_job job;
    void *arg;
};

typedef struct worker_start {
    dfq_pool *pool;
    int index;
} worker_start;

static void *worker_main(void *p)
{
    dfq_pool *pool = ((worker_start *)p)->pool;
    int index = ((worker_start *)p)->index;
    dfq_free(p);
    unsigned long seen = 0;
    pthread_mutex_lock(&pool->lock);
    for (;;) {
        while (pool->generation == seen && !pool->shutdown)
            pthread_cond_wait(&pool->wake, &pool->lock);
        if (pool->shutdown)
            break;
        seen = pool->generation;
        dfq_pool_job job = pool->job;
        void *arg = pool->arg;
        pthread_mutex_unlock(&pool->lock);
        job(arg, index, pool->n_threads);
        pthread_mutex_lock(&pool->lock);
        if (--pool->pending == 0)
            pthread_cond_signal(&pool->done);
    }
    pthread_mutex_unlock(&pool->lock);
    return NULL;
}

static void stop_workers(dfq_pool *pool, int started)
{
    pthread_mutex_lock(&pool->lock);
    pool->shutdown = 1;
    pthread_cond_broadcast(&pool->wake);
    pthread_mutex_unlock(&pool->lock);
    for (int i = 0; i < started; i++)
        pthread_join(pool->workers[i], NULL);
}

int dfq_pool_create(dfq_pool **out, int threads)
{
    *out = NULL;
    if (threads < 0)
        return DFQ_ERR_INVALID;
    if (threads == 0) {
        long online = sysconf(_SC_NPROCESSORS_ONLN);
        threads = online > 0 ? (int)online : 1;
    }
    dfq_pool *pool = dfq_calloc(1, sizeof *pool);
    if (!pool)
        return DFQ_ERR_NOMEM;
    pool->n_threads = threads;
    pool->workers = dfq_calloc((size_t)threads, sizeof *pool->workers);
    if (!pool->workers) {
        dfq_free(pool);
        return DFQ_ERR_NOMEM;
    }
    pthread_mutex_init(&pool->lock, NULL);
    pthread_cond_init(&pool->wake, NULL);
    pthread_cond_init(&pool->done, NULL);
    for (int i = 1; i < threads; i++) {
        worker_start *start = dfq_alloc(sizeof *start);
        int rc = start ? 0 : DFQ_ERR_NOMEM;
        if (start) {
            start->pool = pool;
            start->index = i;
            if (pthread_create(&pool->workers[i - 1], NULL, worker_main, start) != 0) {
                dfq_free(start);
                rc = DFQ_ERR_THREAD;
            }
        }
        if (rc) {
            stop_workers(pool, i - 1);
            pool->n_threads = 1;
            dfq_pool_destroy(pool);
            return rc;
        }
    }
    *out = pool;
    return DFQ_OK;
}

void dfq_pool_destroy(dfq_pool *pool)
{
    if (!pool)
        return;
    stop_workers(pool, pool->n_threads - 1);
    pthread_cond_destroy(&pool->done);
    pthread_cond_destroy(&pool->wake);
    pthread_mutex_destroy(&pool->lock);
    dfq_free(pool->workers);
    dfq_free(pool);
}

int dfq_pool_threads(const dfq_pool *pool)
{
    return pool ? pool->n_threads : 1;
}

void dfq_pool_run(dfq_pool *pool, dfq_pool_job job, void *arg)
{
    if (!pool || pool->n_threads == 1) {
        job(arg, 0, 1);
        return;
    }
    pthread_mutex_lock(&pool->lock);
    pool->job = job;
    pool->arg = arg;
    pool->pending = pool->n_threads - 1;
    pool->generation++;
    pthread_cond_broadcast(&pool->wake);
    pthread_mutex_unlock(&pool->lock);
    job(arg, 0, pool->n_threads);
    pthread_mutex_lock(&pool->lock);
    while (pool->pending > 0)
        pthread_cond_wait(&pool->done, &pool->lock);
    pthread_mutex_unlock(&pool->lock);
}

void dfq_pool_split(size_t total, int t, int n, size_t *begin, size_t *end)
{
    size_t nn = (size_t)(n > 0 ? n : 1), tt = (size_t)t;
    *begin = total * tt / nn;
    *end = total * (tt + 1) / nn;
}
