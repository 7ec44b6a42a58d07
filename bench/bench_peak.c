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

void openblas_set_num_threads(int num_threads);

#define MAX_REPS 100

/* An int in [lo, hi] (dfq_cli_long's rules): 0, or -1 when text is not one. */
static int parse_int(const char *s, int lo, int hi, int *out)
{
    long v;
    if (dfq_cli_long(s, lo, hi, &v))
        return -1;
    *out = (int)v;
    return 0;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: dfq-bench-peak [--size N] [--reps R] [--threads LIST]\n"
               "The FP32 SGEMM peak (OpenBLAS cblas_sgemm, N x N, default 2048) at each thread count\n"
               "(default 1,2): best and median GFLOP/s over R calls (default 5) after one untimed call.\n");
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-peak");
    int n = 2048, reps = 5, threads[8] = {1, 2}, n_threads = 2;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        int ok = v != NULL;
        if (ok && !strcmp(a, "--size"))
            ok = !parse_int(v, 16, 8192, &n);
        else if (ok && !strcmp(a, "--reps"))
            ok = !parse_int(v, 1, MAX_REPS, &reps);
        else if (ok && !strcmp(a, "--threads")) {
            char buf[64];
            snprintf(buf, sizeof buf, "%s", v);
            n_threads = 0;
            for (char *tok = strtok(buf, ","); tok && ok; tok = strtok(NULL, ","))
                ok = n_threads < 8 && !parse_int(tok, 1, 64, &threads[n_threads++]);
            ok = ok && n_threads > 0;
        } else
            ok = 0;
        if (!ok) {
            fprintf(stderr, "dfq-bench-peak: bad argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
        i++;
    }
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
