/* bench_stats.h: the clocks, the min / median / max summary and the --threads LIST option
 * (a dfq_options custom type) that the benchmarks of bench/ share (header only: each
 * benchmark is one program).
 */
#ifndef DFQ_BENCH_STATS_H
#define DFQ_BENCH_STATS_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dfq_cli.h"

#define BENCH_MAX_THREADS 8

/* A comma-separated list of thread counts, 1..64 each. */
typedef struct bench_threads {
    int v[BENCH_MAX_THREADS];
    int n;
} bench_threads;

static inline int bench_threads_parse(const char *text, void *field)
{
    bench_threads *t = field, r = {{0}, 0};
    char buf[128];
    if (snprintf(buf, sizeof buf, "%s", text) >= (int)sizeof buf)
        return -1;
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        long x;
        if (r.n == BENCH_MAX_THREADS || dfq_cli_long(tok, 1, 64, &x))
            return -1;
        r.v[r.n++] = (int)x;
    }
    if (!r.n)
        return -1;
    *t = r;
    return 0;
}

static inline int bench_threads_format(const void *field, char *buf, size_t size)
{
    const bench_threads *t = field;
    size_t used = 0;
    for (int i = 0; i < t->n; i++) {
        int w = snprintf(buf + used, size - used, i ? ",%d" : "%d", t->v[i]);
        if (w < 0 || (size_t)w >= size - used)
            return -1;
        used += (size_t)w;
    }
    return 0;
}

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
