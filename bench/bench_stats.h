/* bench_stats.h: the clocks and the min / median / max summary that the benchmarks of bench/
 * share (header only: each benchmark is one program).
 */
#ifndef DFQ_BENCH_STATS_H
#define DFQ_BENCH_STATS_H

#include <stdlib.h>
#include <time.h>

/* Seconds on the given clock (CLOCK_MONOTONIC: wall; CLOCK_PROCESS_CPUTIME_ID: CPU time). */
static inline double bench_clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct stats {
    double min, med, max;
} stats;

/* Sorts v[n] (n >= 1) and returns its minimum, median and maximum. */
static inline stats summarize(double *v, size_t n)
{
    qsort(v, n, sizeof *v, bench_cmp_double);
    stats s = {v[0], n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]), v[n - 1]};
    return s;
}

#endif
