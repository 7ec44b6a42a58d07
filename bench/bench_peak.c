/* bench_peak.c: dfq-bench-peak, the CPU's FP32 SGEMM peak: OpenBLAS's cblas_sgemm on square
 * n x n matrices (C = A B, row-major, 2 n^3 FLOP per call) at each thread count, best and
 * median GFLOP/s over --reps calls after one untimed call, in wall clock and in process CPU
 * time. dfq-bench-ae runs it to state its kernels' fraction of the peak; lines look like
 *   sgemm threads=1 n=2048: GFLOP/s best= 160.1 median= 158.0 (free cores best= 161.0)
 * where "free cores" divides the FLOP by the process CPU time per thread: the rate the threads
 * reach while they run, which other processes on a shared machine do not lower.
 * Built only where CBLAS and OpenBLAS's openblas_set_num_threads are found (tools/install-deps
 * installs libopenblas-dev).
 */
#include <cblas.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_stats.h"
#include "dfq_cli.h"
#include "dfq_options.h"

void openblas_set_num_threads(int num_threads);

#define MAX_REPS 100

typedef struct peak_options {
    int size, reps;
    bench_threads threads;
} peak_options;

static const dfq_opt peak_table[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, peak_options, size, "size", 16, 8192, "N", "matrix side"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, peak_options, reps, "reps", 1, MAX_REPS, "R", "timed calls per thread count"),
    DFQ_OPT_CUSTOM_ENTRY(peak_options, threads, "threads", bench_threads_parse, bench_threads_format, "LIST",
                         "thread counts, comma-separated"),
};

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-peak");
    peak_options o = {2048, 5, {{1, 2}, 2}};
    const dfq_opt_group groups[] = {{NULL, peak_table, DFQ_OPT_COUNT(peak_table), &o}};
    dfq_opts opts = {.program = "dfq-bench-peak",
                     .about = "The FP32 SGEMM peak: OpenBLAS cblas_sgemm on N x N matrices at each thread count,\n"
                              "best and median GFLOP/s over R calls after one untimed call.",
                     .groups = groups,
                     .ngroups = 1,
                     .no_config = 1};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc != DFQ_OPTS_OK)
        return dfq_opts_exit_status(prc);
    int n = o.size, reps = o.reps, n_threads = o.threads.n;
    const int *threads = o.threads.v;
    size_t nn = (size_t)n * (size_t)n;
    float *m = malloc(3 * nn * sizeof *m);
    if (!m) {
        fprintf(stderr, "dfq-bench-peak: out of memory for %d x %d matrices\n", n, n);
        return 1;
    }
    for (size_t i = 0; i < 2 * nn; i++)
        m[i] = (float)((i * 2654435761u) % 1000u) * 1e-3f - 0.5f;
    const double flop = 2.0 * (double)n * (double)n * (double)n;
    for (int k = 0; k < n_threads; k++) {
        openblas_set_num_threads(threads[k]);
        double wall[MAX_REPS], cpu_best = 0;
        for (int r = -1; r < reps; r++) {
            double t0 = bench_clock_s(CLOCK_MONOTONIC), c0 = bench_clock_s(CLOCK_PROCESS_CPUTIME_ID);
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, n, n, 1.0f, m, n, m + nn, n, 0.0f,
                        m + 2 * nn, n);
            double t = bench_clock_s(CLOCK_MONOTONIC) - t0, c = bench_clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
            if (r < 0)
                continue; /* warm-up: thread start, page faults */
            wall[r] = flop / t * 1e-9;
            double g = flop / (c / threads[k]) * 1e-9; /* per thread's share of the CPU time */
            cpu_best = g > cpu_best ? g : cpu_best;
        }
        stats w = summarize(wall, (size_t)reps);
        printf("sgemm threads=%d n=%d: GFLOP/s best= %.1f median= %.1f (free cores best= %.1f)\n", threads[k], n,
               w.max, w.med, cpu_best);
        fflush(stdout);
    }
    free(m);
    return 0;
}
