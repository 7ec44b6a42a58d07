/* dfq_pool.h: a fixed set of worker threads that run one parallel job at a time.
 *
 * dfq_pool_run(pool, job, arg) calls job(arg, t, n) once for every t in [0, n), where n is the
 * pool's thread count; t = 0 runs on the calling thread, the others on persistent workers, and
 * the call returns when all n calls have returned. A pool of 1 thread starts no thread at all.
 * Work is split by the job itself from (t, n), so results depend only on n, never on timing.
 */
#ifndef DFQ_POOL_H
#define DFQ_POOL_H

#include <stddef.h>

typedef struct dfq_pool dfq_pool;
typedef void (*dfq_pool_job)(void *arg, int thread, int n_threads);

/* threads >= 1; 0 means the number of online processors. DFQ_ERR_THREAD, DFQ_ERR_NOMEM. */
int dfq_pool_create(dfq_pool **out, int threads);
void dfq_pool_destroy(dfq_pool *pool);
int dfq_pool_threads(const dfq_pool *pool);
void dfq_pool_run(dfq_pool *pool, dfq_pool_job job, void *arg);

/* Splits [0, total) into n near-equal contiguous parts; part t is [*begin, *end). */
void dfq_pool_split(size_t total, int t, int n, size_t *begin, size_t *end);

#endif
