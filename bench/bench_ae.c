/* bench_ae.c: dfq-bench-ae, the speed of the lange2010 autoencoder (issue 3) beside PyTorch.
 *
 * Measured, all on random images in [0, 1] (3100 by default, as the paper's data set):
 *  - full-batch RProp training of the whole 21-layer net (dfq_train_rprop, iRprop-), one
 *    epoch = forward + backward over all images + one update; seconds per epoch min / median /
 *    max over --epochs timed epochs after --warm, for each thread count; MCUPS (connections x
 *    images / s), GFLOP/s at 6 FLOP per connection per image (as ../shared/bench/pytorch_ae.py
 *    counts) and their fraction of the SGEMM peak;
 *  - the encoder (900 -> 2) forward pass: batch 1 (dfq_encoder_encode, one image at a time)
 *    and batch --count (dfq_encoder_encode_batch), images per second;
 *  - FQI throughput: 100,000 random grid-world transitions on a 20 x 20 regular grid,
 *    transition-updates per second to convergence;
 *  - the CPU's FP32 SGEMM peak: ../shared/bench/peak.py when numpy (and threadpoolctl) are
 *    installed, its best one-thread and two-thread numbers, else the README's figures; and
 *    the multiply-add peak of one core with the kernels' instruction set (a loop of
 *    independent vector FMAs, dfq_kernel_ops.fma_loop) in CPU time;
 *  - when `python3 -c 'import torch'` works, ../shared/bench/pytorch_ae.py (impl band) in the
 *    same session, and the ratios; then the same script again at 1 thread with its clock
 *    (time.perf_counter) replaced by the process CPU time, so that both sides are also
 *    compared in CPU time, which other processes on a shared machine do not inflate;
 *  - peak memory (getrusage ru_maxrss).
 * Beside every wall-clock time the process CPU time is printed (per thread: divided by the
 * thread count), and the load average at the start: on a shared machine the wall clock
 * includes time slices lost to other processes, the CPU time does not.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_cli.h"
#include "dfq_encoder.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kernel.h"
#include "dfq_world.h"

#ifndef DFQ_SOURCE_DIR
#define DFQ_SOURCE_DIR "."
#endif
#define MAX_THREADS 8
#define MAX_EPOCHS 1000

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct stats {
    double min, med, max;
} stats;

static stats summarize(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    stats s = {v[0], n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]), v[n - 1]};
    return s;
}

static void usage(FILE *out)
{
    fprintf(out,
            "usage: dfq-bench-ae [options]\n"
            "Training and encoding speed of the lange2010 autoencoder, beside PyTorch (issue 3).\n"
            "  --epochs N       timed training epochs per thread count (default 10)\n"
            "  --warm W         untimed epochs first (default 2)\n"
            "  --count N        images (default 3100)\n"
            "  --threads LIST   thread counts, comma-separated (default 1,2)\n"
            "  --chunk C        samples per cache block (default: the engine's)\n"
            "  --isa NAME       portable, avx2 or avx512 (default: the best the CPU has)\n"
            "  --encode-reps R  batch-1 encodes timed per repetition (default 20000)\n"
            "  --no-torch       skip the PyTorch reference\n"
            "  --no-torch-cpu   skip the PyTorch run timed in CPU time\n"
            "  --no-peak        skip the SGEMM peak measurement (fractions then use 159/323 GFLOP/s)\n"
            "  --no-fqi         skip the FQI measurement\n"
            "  --shared DIR     where bench/pytorch_ae.py and bench/peak.py are\n"
            "                   (default $DFQ_SHARED, else " DFQ_SOURCE_DIR "/../shared)\n"
            "  --seed S         random seed (default 1)\n"
            "  --help           this text\n");
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *end = NULL;
    long v = strtol(s, &end, 10);
    if (!s[0] || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

typedef struct options {
    long epochs, warm, count, chunk, encode_reps, seed;
    int threads[MAX_THREADS], n_threads;
    int isa, torch, torch_cpu, peak, fqi;
    const char *shared;
} options;

static int parse_args(int argc, char **argv, options *o)
{
    *o = (options){.epochs = 10, .warm = 2, .count = 3100, .encode_reps = 20000, .seed = 1,
                   .threads = {1, 2}, .n_threads = 2, .isa = DFQ_ISA_AUTO, .torch = 1, .torch_cpu = 1, .peak = 1,
                   .fqi = 1, .shared = getenv("DFQ_SHARED")};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        long x;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--no-torch"))
            o->torch = 0;
        else if (!strcmp(a, "--no-torch-cpu"))
            o->torch_cpu = 0;
        else if (!strcmp(a, "--no-peak"))
            o->peak = 0;
        else if (!strcmp(a, "--no-fqi"))
            o->fqi = 0;
        else if (!v)
            return -1;
        else if (!strcmp(a, "--epochs") && !parse_long(v, 1, MAX_EPOCHS, &x))
            o->epochs = x, i++;
        else if (!strcmp(a, "--warm") && !parse_long(v, 0, 100, &x))
            o->warm = x, i++;
        else if (!strcmp(a, "--count") && !parse_long(v, 1, 1000000, &x))
            o->count = x, i++;
        else if (!strcmp(a, "--chunk") && !parse_long(v, 1, 1 << 16, &x))
            o->chunk = x, i++;
        else if (!strcmp(a, "--encode-reps") && !parse_long(v, 10, 100000000, &x))
            o->encode_reps = x, i++;
        else if (!strcmp(a, "--seed") && !parse_long(v, 0, 1L << 40, &x))
            o->seed = x, i++;
        else if (!strcmp(a, "--shared"))
            o->shared = v, i++;
        else if (!strcmp(a, "--isa") && (o->isa = dfq_kernel_isa_parse(v)) > 0)
            i++;
        else if (!strcmp(a, "--threads")) {
            o->n_threads = 0;
            char buf[128];
            snprintf(buf, sizeof buf, "%s", v);
            for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
                if (o->n_threads == MAX_THREADS || parse_long(tok, 1, 64, &x))
                    return -1;
                o->threads[o->n_threads++] = (int)x;
            }
            if (!o->n_threads)
                return -1;
            i++;
        } else
            return -1;
    }
    return 0;
}

/* ---- training ---- */

typedef struct epoch_log {
    double t[MAX_EPOCHS + 101], cpu[MAX_EPOCHS + 101];
} epoch_log;

static int on_epoch(void *user, const dfq_train_progress *p)
{
    epoch_log *log = user;
    if (p->epoch <= MAX_EPOCHS + 100) {
        log->t[p->epoch] = p->elapsed;
        log->cpu[p->epoch] = cpu_s();
    }
    return 0;
}

static int bench_training(const options *o, const float *x, int threads, stats *s, stats *cpu,
                          double *loss0, double *loss1)
{
    dfq_net *ae = NULL;
    dfq_engine *engine = NULL;
    int rc = dfq_autoencoder_create(&ae, "lange2010", (uint64_t)o->seed);
    if (!rc)
        rc = dfq_engine_create(&engine, ae, threads, (size_t)o->chunk);
    if (!rc && o->isa > 0)
        rc = dfq_engine_set_isa(engine, (dfq_kernel_isa)o->isa);
    static epoch_log log;
    if (!rc) {
        dfq_train_config cfg;
        dfq_train_config_default(&cfg);
        cfg.epochs = o->warm + o->epochs;
        cfg.progress = on_epoch;
        cfg.user = &log;
        rc = dfq_engine_gradient(engine, x, NULL, (size_t)o->count, 0, NULL, loss0);
        log.t[0] = 0.0;
        log.cpu[0] = cpu_s();
        if (!rc)
            rc = dfq_train_rprop(engine, ae, &cfg, x, NULL, (size_t)o->count, NULL, loss1);
    }
    if (!rc) {
        double d[MAX_EPOCHS], c[MAX_EPOCHS];
        for (long e = 0; e < o->epochs; e++) {
            d[e] = log.t[o->warm + e + 1] - log.t[o->warm + e];
            c[e] = (log.cpu[o->warm + e + 1] - log.cpu[o->warm + e]) / threads;
        }
        *s = summarize(d, (size_t)o->epochs);
        *cpu = summarize(c, (size_t)o->epochs);
    }
    dfq_engine_destroy(engine);
    dfq_net_destroy(ae);
    return rc;
}

/* ---- encoder ---- */

static int bench_encoder(const options *o, const float *x, int threads, double *b1, double *big,
                         double *b1_cpu, double *big_cpu)
{
    dfq_net *ae = NULL, *enc = NULL;
    dfq_encoder *e = NULL;
    int rc = dfq_autoencoder_create(&ae, "lange2010", (uint64_t)o->seed);
    if (!rc)
        rc = dfq_autoencoder_encoder(&enc, ae);
    if (!rc)
        rc = dfq_encoder_create(&e, enc, threads);
    if (!rc && o->isa > 0)
        rc = dfq_encoder_set_isa(e, (dfq_kernel_isa)o->isa);
    float *codes = rc ? NULL : dfq_alloc((size_t)o->count * 2 * sizeof *codes);
    if (!rc && !codes)
        rc = DFQ_ERR_NOMEM;
    if (!rc) {
        double t1[10], tb[10], c1[10], cb[10], sink = 0;
        for (int r = 0; r < 10; r++) { /* batch 1: cycle through the images */
            double t0 = now_s(), u0 = cpu_s();
            for (long i = 0; i < o->encode_reps; i++)
                dfq_encoder_encode(e, x + (size_t)(i % o->count) * 900, codes);
            t1[r] = (now_s() - t0) / (double)o->encode_reps;
            c1[r] = (cpu_s() - u0) / (double)o->encode_reps;
            sink += codes[0];
        }
        dfq_encoder_encode_batch(e, x, (size_t)o->count, codes); /* warm */
        for (int r = 0; r < 10; r++) {
            double t0 = now_s(), u0 = cpu_s();
            rc = dfq_encoder_encode_batch(e, x, (size_t)o->count, codes);
            tb[r] = now_s() - t0;
            cb[r] = (cpu_s() - u0) / threads;
        }
        *b1 = summarize(t1, 10).med;
        *big = summarize(tb, 10).med;
        *b1_cpu = summarize(c1, 10).med;
        *big_cpu = summarize(cb, 10).med;
        if (!(sink == sink))
            rc = DFQ_ERR_INVALID;
    }
    dfq_free(codes);
    dfq_encoder_destroy(e);
    dfq_net_destroy(enc);
    dfq_net_destroy(ae);
    return rc;
}

/* ---- FQI ---- */

/* 100,000 transitions of random-action episodes, features = the true state / 6 plus a small
 * jitter; FQI with a 20 x 20 grid to convergence, best of 3. */
static int bench_fqi(const options *o, double *seconds, double *updates_per_s, size_t *iterations)
{
    const size_t n = 100000;
    dfq_fqi_transitions *set = NULL;
    dfq_approx *q = NULL;
    int rc = dfq_fqi_transitions_create(&set, 2, n);
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o->seed);
    while (!rc && set->count < n) {
        dfq_state s = dfq_world_random_start(&rng);
        for (int step = 1; step <= DFQ_WORLD_MAX_STEPS && set->count < n && !rc; step++) {
            int a = (int)dfq_rng_below(&rng, DFQ_WORLD_ACTIONS), term;
            double r;
            dfq_state next = dfq_world_step(s, a, &r, &term);
            unsigned flags = term ? DFQ_FQI_TERMINAL : (step == DFQ_WORLD_MAX_STEPS ? DFQ_FQI_TIMEOUT : 0);
            float z[2] = {(float)(s.x / 6.0 + 0.002 * dfq_rng_normal(&rng)),
                          (float)(s.y / 6.0 + 0.002 * dfq_rng_normal(&rng))};
            float zn[2] = {(float)(next.x / 6.0 + 0.002 * dfq_rng_normal(&rng)),
                           (float)(next.y / 6.0 + 0.002 * dfq_rng_normal(&rng))};
            rc = dfq_fqi_transitions_add(set, z, a, r, zn, flags);
            if (term)
                break;
            s = next;
        }
    }
    float lo[2], hi[2];
    if (!rc)
        rc = dfq_fqi_transitions_bounds(set, lo, hi);
    double best = 1e30;
    dfq_fqi_stats st = {0};
    for (int rep = 0; rep < 3 && !rc; rep++) {
        const size_t cells[2] = {20, 20};
        rc = dfq_approx_create_grid(&q, 2, DFQ_WORLD_ACTIONS, cells, lo, hi);
        double t0 = now_s();
        if (!rc)
            rc = dfq_fqi_solve(q, set, NULL, &st);
        double t = now_s() - t0;
        best = t < best ? t : best;
        dfq_approx_destroy(q);
        q = NULL;
    }
    if (!rc) {
        *seconds = best;
        *iterations = st.iterations;
        *updates_per_s = (double)st.iterations * (double)n / best;
    }
    dfq_fqi_transitions_destroy(set);
    return rc;
}

/* ---- SGEMM peak ---- */

static double thread_cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The FP32 multiply-add peak of one core with the kernels' instruction set, timed in thread CPU
 * time (so other processes do not lower it): GFLOP/s, best of 5. */
static double fma_peak(dfq_kernel_isa isa)
{
    const dfq_kernel_ops *ops = dfq_kernel_ops_get(isa);
    double best = 0;
    float sink = 0;
    for (int r = 0; r < 5; r++) {
        const long n = 2000000;
        double t0 = thread_cpu_s();
        ops->fma_loop(n, &sink);
        double t = thread_cpu_s() - t0, g = 2.0 * 16.0 * ops->fma_chains * (double)n / t * 1e-9;
        best = g > best ? g : best;
    }
    return best + (sink < 0 ? 1e-9 : 0);
}

/* Runs peak.py and takes its best GFLOP/s for 1 and 2 threads (lines "... threads=T  GFLOP/s best= X"). */
static int python_peak(const char *shared, double peak[3])
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd,
             "python3 -c 'import numpy' 2>/dev/null && env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "
             "python3 '%s/bench/peak.py' --reps 3 --sizes 2048 2>/dev/null",
             shared);
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
    char line[512];
    int found = 0;
    while (fgets(line, sizeof line, p)) {
        const char *t = strstr(line, "threads="), *g = strstr(line, "best=");
        if (!t || !g)
            continue;
        int th = atoi(t + 8);
        double v = atof(g + 5);
        if (th >= 1 && th <= 2 && v > peak[th]) {
            peak[th] = v;
            found = 1;
        }
    }
    pclose(p);
    return found ? 0 : -1;
}

/* ---- PyTorch ---- */

typedef struct torch_result {
    double train_med[3], b1_rate[3], big_rate[3];
    int ok;
} torch_result;

static int have_torch(void)
{
    return system("python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

/* cpu_clock: time the script with the process CPU time instead of time.perf_counter, at one
 * thread (its own file is not changed: a wrapper replaces the clock before running it). */
static void run_torch(const options *o, const char *shared, int cpu_clock, torch_result *r)
{
    memset(r, 0, sizeof *r);
    char cmd[2048];
    if (!cpu_clock)
        snprintf(cmd, sizeof cmd,
                 "python3 '%s/bench/pytorch_ae.py' --mode all --impl band --threads 1,2 --epochs %ld "
                 "--warm %ld --batch %ld 2>&1",
                 shared, o->epochs, o->warm, o->count);
    else
        snprintf(cmd, sizeof cmd,
                 "python3 -c \"import sys, time; sys.path.insert(0, '%s/bench'); import pytorch_ae; "
                 "time.perf_counter = time.process_time; sys.argv = ['pytorch_ae.py', '--mode', 'all', "
                 "'--impl', 'band', '--threads', '1', '--epochs', '%ld', '--warm', '%ld', '--batch', "
                 "'%ld']; pytorch_ae.main()\" 2>&1",
                 shared, o->epochs, o->warm, o->count);
    printf("PyTorch reference, same session%s: %s\n", cpu_clock ? ", timed in process CPU time" : "", cmd);
    fflush(stdout);
    FILE *p = popen(cmd, "r");
    if (!p)
        return;
    char line[1024];
    while (fgets(line, sizeof line, p)) {
        if (strncmp(line, "train ", 6) && strncmp(line, "infer ", 6) && strncmp(line, "torch", 5) &&
            strncmp(line, "check", 5))
            continue;
        printf("  | %s", line);
        const char *t = strstr(line, "threads=");
        int th = t ? atoi(t + 8) : 0;
        if (th < 1 || th > 2)
            continue;
        const char *m = strstr(line, "min/med/max = ");
        double a, b, c;
        if (!strncmp(line, "train band", 10) && m && sscanf(m + 14, "%lf/%lf/%lf", &a, &b, &c) == 3) {
            r->train_med[th] = b;
            r->ok = 1;
        }
        const char *e1 = strstr(line, "batch1 "), *eb = strstr(line, "; batch ");
        if (!strncmp(line, "infer band", 10) && e1 && eb) {
            r->b1_rate[th] = atof(e1 + 7);
            const char *colon = strchr(eb + 8, ':');
            if (colon)
                r->big_rate[th] = atof(colon + 1);
        }
    }
    pclose(p);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-ae");
    options o;
    if (parse_args(argc, argv, &o)) {
        usage(stderr);
        return 2;
    }
    char shared[512];
    snprintf(shared, sizeof shared, "%s", o.shared ? o.shared : DFQ_SOURCE_DIR "/../shared");
    dfq_kernel_isa isa = o.isa > 0 ? (dfq_kernel_isa)o.isa : dfq_kernel_isa_best();
    if (!dfq_kernel_isa_supported(isa)) {
        fprintf(stderr, "dfq-bench-ae: instruction set %s not supported here\n", dfq_kernel_isa_name(isa));
        return 2;
    }
    const double conns = 329212.0, enc_conns = 141205.0;
    printf("dfq-bench-ae: lange2010 (%.0f connections, encoder %.0f), %ld random images, kernels %s\n",
           conns, enc_conns, o.count, dfq_kernel_isa_name(isa));
    FILE *la = fopen("/proc/loadavg", "r");
    char load[128] = "";
    if (la) {
        if (fgets(load, sizeof load, la))
            printf("load average at start (other processes share the CPUs): %s", load);
        fclose(la);
    }

    double peak[3] = {0, 0, 0}, core_peak = fma_peak(isa);
    const char *peak_src = "not measured (--no-peak); README figures 159 / 323 GFLOP/s";
    if (o.peak && python_peak(shared, peak) == 0)
        peak_src = "peak.py (numpy/torch SGEMM), wall clock";
    else if (o.peak)
        peak_src = "peak.py needs numpy and threadpoolctl; README figures 159 / 323 GFLOP/s";
    if (peak[1] <= 0)
        peak[1] = 159, peak[2] = 323;
    if (peak[2] <= 0)
        peak[2] = 2 * peak[1];
    printf("FP32 SGEMM peak: %.1f GFLOP/s (1 thread), %.1f GFLOP/s (2 threads) [%s]\n", peak[1], peak[2], peak_src);
    printf("FP32 multiply-add peak of one core, %s, in CPU time: %.1f GFLOP/s\n", dfq_kernel_isa_name(isa),
           core_peak);

    float *x = dfq_alloc((size_t)o.count * 900 * sizeof *x);
    if (!x)
        return 1;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o.seed);
    for (size_t i = 0; i < (size_t)o.count * 900; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);

    double train_med[MAX_THREADS + 1] = {0}, train_cpu[MAX_THREADS + 1] = {0};
    for (int k = 0; k < o.n_threads; k++) {
        int t = o.threads[k];
        stats s, cpu;
        double l0 = 0, l1 = 0;
        int rc = bench_training(&o, x, t, &s, &cpu, &l0, &l1);
        if (rc) {
            fprintf(stderr, "dfq-bench-ae: training failed: %s\n", dfq_strerror(rc));
            return 1;
        }
        double gflops = 6.0 * conns * (double)o.count / s.med * 1e-9;
        double pk = t <= 2 ? peak[t] : peak[1] * t;
        printf("train threads=%d: s/epoch min/med/max = %.4f/%.4f/%.4f (n=%ld)  MCUPS=%.1f  "
               "GFLOP/s=%.1f (%.0f %% of SGEMM peak)  error/image %.1f -> %.1f\n"
               "                 CPU s/epoch per thread min/med/max = %.4f/%.4f/%.4f  "
               "GFLOP/s per core=%.1f (%.0f %% of the core's multiply-add peak)\n",
               t, s.min, s.med, s.max, o.epochs, conns * (double)o.count / s.med * 1e-6, gflops,
               100.0 * gflops / pk, l0 / (double)o.count, l1, cpu.min, cpu.med, cpu.max,
               6.0 * conns * (double)o.count / cpu.med / t * 1e-9,
               100.0 * 6.0 * conns * (double)o.count / cpu.med / t * 1e-9 / core_peak);
        if (t <= MAX_THREADS) {
            train_med[t] = s.med;
            train_cpu[t] = cpu.med;
        }
    }
    if (train_med[1] > 0 && train_med[2] > 0)
        printf("train speed-up 2 threads / 1 thread: %.2fx\n", train_med[1] / train_med[2]);

    double enc_b1[3] = {0}, enc_big[3] = {0}, enc_b1_cpu[3] = {0}, enc_big_cpu[3] = {0};
    for (int k = 0; k < o.n_threads; k++) {
        int t = o.threads[k];
        double b1 = 0, big = 0, b1_cpu = 0, big_cpu = 0;
        int rc = bench_encoder(&o, x, t, &b1, &big, &b1_cpu, &big_cpu);
        if (rc) {
            fprintf(stderr, "dfq-bench-ae: encoder failed: %s\n", dfq_strerror(rc));
            return 1;
        }
        printf("encode threads=%d: batch 1 %.0f images/s (%.2f us/image); batch %ld %.0f images/s (%.2f ms)\n"
               "                  CPU per thread: batch 1 %.2f us/image; batch %ld %.2f ms\n",
               t, 1.0 / b1, b1 * 1e6, o.count, (double)o.count / big, big * 1e3, b1_cpu * 1e6,
               o.count, big_cpu * 1e3);
        if (t <= 2) {
            enc_b1[t] = 1.0 / b1;
            enc_big[t] = (double)o.count / big;
            enc_b1_cpu[t] = 1.0 / b1_cpu;
            enc_big_cpu[t] = (double)o.count / (big_cpu * t); /* all threads' CPU time */
        }
    }

    if (o.fqi) {
        double sec = 0, ups = 0;
        size_t it = 0;
        int rc = bench_fqi(&o, &sec, &ups, &it);
        if (rc)
            printf("FQI: failed: %s\n", dfq_strerror(rc));
        else
            printf("FQI: 100000 transitions, 20x20 grid: %zu iterations to convergence in %.4f s, "
                   "%.1f M transition-updates/s\n", it, sec, ups * 1e-6);
    }

    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("peak memory (ru_maxrss): %.1f MB\n", (double)ru.ru_maxrss / 1024.0);

    if (o.torch && !have_torch())
        printf("PyTorch: not installed (pip install torch), no side-by-side reference\n");
    else if (o.torch) {
        for (int cpu_clock = 0; cpu_clock <= o.torch_cpu; cpu_clock++) {
            torch_result tr;
            run_torch(&o, shared, cpu_clock, &tr);
            const double *ours_train = cpu_clock ? train_cpu : train_med;
            const double *ours_b1 = cpu_clock ? enc_b1_cpu : enc_b1, *ours_big = cpu_clock ? enc_big_cpu : enc_big;
            const char *clock = cpu_clock ? "CPU time" : "wall clock";
            for (int t = 1; t <= 2 - cpu_clock && tr.ok; t++) {
                if (tr.train_med[t] > 0 && ours_train[t] > 0)
                    printf("ratio train threads=%d (%s): PyTorch band %.4f s / dfq %.4f s = %.2fx\n", t, clock,
                           tr.train_med[t], ours_train[t], tr.train_med[t] / ours_train[t]);
                if (tr.b1_rate[t] > 0 && ours_b1[t] > 0)
                    printf("ratio encode batch 1 threads=%d (%s): dfq %.0f / PyTorch %.0f images/s = %.1fx\n", t,
                           clock, ours_b1[t], tr.b1_rate[t], ours_b1[t] / tr.b1_rate[t]);
                if (tr.big_rate[t] > 0 && ours_big[t] > 0)
                    printf("ratio encode batch %ld threads=%d (%s): dfq %.0f / PyTorch %.0f images/s = %.1fx\n",
                           o.count, t, clock, ours_big[t], tr.big_rate[t], ours_big[t] / tr.big_rate[t]);
            }
        }
    }
    dfq_free(x);
    return 0;
}
