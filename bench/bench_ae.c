/* bench_ae.c: dfq-bench-ae, the speed of the lange2010 autoencoder (issue 3) beside PyTorch.
 *
 * Measured, all on random images in [0, 1] (3100 by default, as the paper's data set):
 *  - full-batch RProp training of the whole 21-layer net (dfq_train_rprop, iRprop-), one
 *    epoch = forward + backward over all images + one update; seconds per epoch min / median /
 *    max over --epochs timed epochs after --warm, for each thread count; MCUPS (connections x
 *    images / s), GFLOP/s at 6 FLOP per connection per image (as bench/pytorch_ae.py counts)
 *    and their fraction of the SGEMM peak; in --rounds rounds, each round ours then PyTorch's
 *    (when it runs here), so that a change of the shared machine's speed falls on both: the
 *    ratio is reported per round and as the median of the rounds with its range;
 *  - the encoder (900 -> 2) forward pass: batch 1 (dfq_encoder_encode, one image at a time)
 *    and batch --count (dfq_encoder_encode_batch), images per second;
 *  - FQI throughput: 100,000 random grid-world transitions on a 20 x 20 regular grid,
 *    transition-updates per second to convergence;
 *  - the CPU's FP32 SGEMM peak: dfq-bench-peak (OpenBLAS sgemm, built when libopenblas-dev is
 *    installed), its best one-thread and two-thread numbers in wall clock and in CPU time (the
 *    fraction of the latter is the one that holds on a shared machine), else the README's
 *    figures; and
 *    the multiply-add peak of one core with the kernels' instruction set (a loop of
 *    independent vector FMAs, dfq_kernel_ops.fma_loop) in CPU time;
 *  - when bench/pytorch_ae.py is there and PyTorch imports (the interpreter is
 *    $DFQ_TORCH_PYTHON, else bench/.venv-torch/bin/python as bench/install-torch makes it,
 *    else python3), that script (the formulations of --torch-impl; the fastest is the
 *    reference) in the rounds above, and the ratios;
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
#include <unistd.h>

#include "bench_stats.h"
#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_cli.h"
#include "dfq_encoder.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kernel.h"
#include "dfq_options.h"
#include "dfq_world.h"

#ifndef DFQ_SOURCE_DIR
#define DFQ_SOURCE_DIR "."
#endif
#define MAX_THREADS BENCH_MAX_THREADS
#define MAX_EPOCHS 1000
#define MAX_ROUNDS 50
#define TORCH_SCRIPT DFQ_SOURCE_DIR "/bench/pytorch_ae.py"
#define TORCH_VENV_PYTHON DFQ_SOURCE_DIR "/bench/.venv-torch/bin/python"

static double now_s(void)
{
    return bench_clock_s(CLOCK_MONOTONIC);
}

static double cpu_s(void)
{
    return bench_clock_s(CLOCK_PROCESS_CPUTIME_ID);
}

typedef struct options {
    long epochs, warm, count, chunk, encode_reps, seed, rounds;
    bench_threads threads;
    int isa, torch, peak, fqi;
    char torch_impl[128];
} options;

static const dfq_opt_choice isa_choices[] = {
    {"auto", DFQ_ISA_AUTO}, {"portable", DFQ_ISA_PORTABLE}, {"avx2", DFQ_ISA_AVX2}, {"avx512", DFQ_ISA_AVX512},
    {NULL, 0}};

static const dfq_opt bench_table[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, epochs, "epochs", 1, MAX_EPOCHS, "N",
                      "timed training epochs per thread count and round"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, warm, "warm", 0, 100, "W", "untimed epochs first"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, count, "count", 1, 1000000, "N", "images"),
    DFQ_OPT_CUSTOM_ENTRY(options, threads, "threads", bench_threads_parse, bench_threads_format, "LIST",
                         "thread counts, comma-separated"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, chunk, "chunk", 0, 1 << 16, "C",
                      "samples per cache block (0: the engine's)"),
    DFQ_OPT_CHOICE_ENTRY(options, isa, "isa", isa_choices, "NAME", "instruction set (auto: the best the CPU has)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, encode_reps, "encode-reps", 10, 100000000, "R",
                      "batch-1 encodes timed per repetition"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, rounds, "rounds", 1, MAX_ROUNDS, "R",
                      "training rounds per thread count, ours then PyTorch's in each:\n"
                      "medians of the rounds with their range"),
    DFQ_OPT_UNFLAG_ENTRY(options, torch, "no-torch", "skip the PyTorch reference (bench/pytorch_ae.py)"),
    DFQ_OPT_TEXT_ENTRY(options, torch_impl, "torch-impl", "LIST",
                       "PyTorch formulations, comma-separated (bench/pytorch_ae.py --impl):\n"
                       "dense, band, dense-compile, band-compile, band-bf16, or all"),
    DFQ_OPT_UNFLAG_ENTRY(options, peak, "no-peak",
                         "skip the SGEMM peak measurement (fractions then use 159/323 GFLOP/s)"),
    DFQ_OPT_UNFLAG_ENTRY(options, fqi, "no-fqi", "skip the FQI measurement"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, options, seed, "seed", 0, 1099511627776.0, "S", "random seed"),
};

/* 0 and *o filled, or the exit status for --help (0) or a usage error (2) as 1 + status. */
static int parse_args(int argc, char **argv, options *o)
{
    *o = (options){.epochs = 10, .warm = 2, .count = 3100, .encode_reps = 20000, .seed = 1, .rounds = 3,
                   .threads = {{1, 2}, 2}, .isa = DFQ_ISA_AUTO, .torch = 1, .peak = 1, .fqi = 1,
                   .torch_impl = "all"};
    const dfq_opt_group groups[] = {{NULL, bench_table, DFQ_OPT_COUNT(bench_table), o}};
    dfq_opts opts = {.program = "dfq-bench-ae",
                     .about = "Training and encoding speed of the lange2010 autoencoder, beside PyTorch (issue 3).",
                     .groups = groups,
                     .ngroups = 1,
                     .no_config = 1};
    int rc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (rc != DFQ_OPTS_OK)
        return 1 + dfq_opts_exit_status(rc);
    /* the list goes into a shell command: names only */
    if (!o->torch_impl[0] || strspn(o->torch_impl, "abcdefghijklmnopqrstuvwxyz0123456789,-") != strlen(o->torch_impl)) {
        fprintf(stderr, "dfq-bench-ae: --torch-impl: a comma-separated list of names, not '%s'\n", o->torch_impl);
        return 1 + 2;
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
    return bench_clock_s(CLOCK_THREAD_CPUTIME_ID);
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

/* Runs dfq-bench-peak and takes its best GFLOP/s for 1 and 2 threads (lines "sgemm threads=T
 * ... best= X ... (free cores best= Y)"): peak[] in wall clock, peak_cpu[] per thread in CPU
 * time (0 if not printed). -1 when it is not built (no OpenBLAS) or says nothing. */
static int sgemm_peak(double peak[3], double peak_cpu[3])
{
#ifdef DFQ_BENCH_PEAK
    FILE *p = popen("'" DFQ_BENCH_PEAK "' --reps 3 --size 2048 --threads 1,2 2>/dev/null", "r");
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
        const char *f = strstr(line, "free cores best=");
        if (th >= 1 && th <= 2 && f && atof(f + 16) > peak_cpu[th])
            peak_cpu[th] = atof(f + 16);
        if (th >= 1 && th <= 2 && v > peak[th]) {
            peak[th] = v;
            found = 1;
        }
    }
    pclose(p);
    return found ? 0 : -1;
#else
    (void)peak;
    (void)peak_cpu;
    return -1;
#endif
}

/* ---- PyTorch ---- */

typedef struct torch_result {
    double train_med, train_cpu, b1_rate, big_rate; /* its fastest formulation's */
    char train_impl[32];
    int ok;
} torch_result;

/* The interpreter that runs bench/pytorch_ae.py: $DFQ_TORCH_PYTHON, else the venv of
 * bench/install-torch, else python3. */
static const char *torch_python(void)
{
    const char *env = getenv("DFQ_TORCH_PYTHON");
    if (env && env[0] && !strchr(env, '\''))
        return env;
    return access(TORCH_VENV_PYTHON, X_OK) == 0 ? TORCH_VENV_PYTHON : "python3";
}

static int have_torch(void)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' -c 'import torch' >/dev/null 2>&1", torch_python());
    return access(TORCH_SCRIPT, R_OK) == 0 && system(cmd) == 0;
}

/* One run of bench/pytorch_ae.py at one thread count, every formulation it has; its lines
 *   train IMPL threads=T: s/epoch min/med/max = a/b/c ...
 *   infer IMPL threads=T: batch1 X images/s; batch N: Y images/s
 * are echoed and the fastest of each kind kept. */
static void run_torch(const options *o, int threads, torch_result *r)
{
    memset(r, 0, sizeof *r);
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "'%s' '" TORCH_SCRIPT "' --mode all --impl %s --threads %d --epochs %ld --warm %ld --batch %ld 2>&1",
             torch_python(), o->torch_impl, threads, o->epochs, o->warm, o->count);
    FILE *p = popen(cmd, "r");
    if (!p)
        return;
    char line[1024];
    while (fgets(line, sizeof line, p)) {
        int train = !strncmp(line, "train ", 6), infer = !strncmp(line, "infer ", 6);
        if (!train && !infer && strncmp(line, "torch", 5))
            continue;
        printf("  | %s", line);
        const char *t = strstr(line, "threads=");
        if (!t || atoi(t + 8) != threads)
            continue;
        const char *m = strstr(line, "min/med/max = ");
        double a, b, c;
        if (train && m && sscanf(m + 14, "%lf/%lf/%lf", &a, &b, &c) == 3 && (!r->ok || b < r->train_med)) {
            r->train_med = b;
            const char *cp = strstr(line, "cpu/epoch med = ");
            r->train_cpu = cp ? atof(cp + 16) : 0.0;
            sscanf(line + 6, "%31s", r->train_impl);
            r->ok = 1;
        }
        const char *e1 = strstr(line, "batch1 "), *eb = strstr(line, "; batch ");
        if (infer && e1 && eb) {
            double b1 = atof(e1 + 7), big = 0;
            const char *colon = strchr(eb + 8, ':');
            if (colon)
                big = atof(colon + 1);
            r->b1_rate = b1 > r->b1_rate ? b1 : r->b1_rate;
            r->big_rate = big > r->big_rate ? big : r->big_rate;
        }
    }
    pclose(p);
}

/* ---- the report ---- */

#define CONNECTIONS 329212.0         /* of lange2010 */
#define ENCODER_CONNECTIONS 141205.0 /* of its encoder */

/* The machine's peaks: SGEMM in wall clock and per thread in CPU time ([1]: one thread, [2]:
 * two), and one core's multiply-add peak in CPU time. */
typedef struct peaks {
    double wall[3], cpu[3], core;
} peaks;

static void print_header(const options *o, dfq_kernel_isa isa)
{
    printf("dfq-bench-ae: lange2010 (%.0f connections, encoder %.0f), %ld random images, kernels %s\n",
           CONNECTIONS, ENCODER_CONNECTIONS, o->count, dfq_kernel_isa_name(isa));
    FILE *la = fopen("/proc/loadavg", "r");
    char load[128] = "";
    if (la) {
        if (fgets(load, sizeof load, la))
            printf("load average at start (other processes share the CPUs): %s", load);
        fclose(la);
    }
}

/* Measures (or with --no-peak assumes) the peaks and prints them. */
static void measure_peaks(const options *o, dfq_kernel_isa isa, peaks *pk)
{
    *pk = (peaks){{0, 0, 0}, {0, 0, 0}, fma_peak(isa)};
    const char *peak_src = "not measured (--no-peak); README figures 159 / 323 GFLOP/s";
    if (o->peak && sgemm_peak(pk->wall, pk->cpu) == 0)
        peak_src = "dfq-bench-peak (OpenBLAS sgemm 2048), wall clock";
    else if (o->peak)
        peak_src = "dfq-bench-peak needs libopenblas-dev; README figures 159 / 323 GFLOP/s";
    if (pk->wall[1] <= 0)
        pk->wall[1] = 159, pk->wall[2] = 323;
    if (pk->wall[2] <= 0)
        pk->wall[2] = 2 * pk->wall[1];
    printf("FP32 SGEMM peak: %.1f GFLOP/s (1 thread), %.1f GFLOP/s (2 threads) [%s]\n", pk->wall[1],
           pk->wall[2], peak_src);
    if (pk->cpu[1] > 0)
        printf("FP32 SGEMM peak in CPU time (per thread's CPU second): %.1f GFLOP/s (1 thread), %.1f GFLOP/s "
               "(2 threads)\n",
               pk->cpu[1], pk->cpu[2]);
    printf("FP32 multiply-add peak of one core, %s, in CPU time: %.1f GFLOP/s\n", dfq_kernel_isa_name(isa),
           pk->core);
}

/* One training round's line: its epoch times in wall clock and CPU time against the peaks. */
static void print_round(const options *o, int t, long round, const peaks *pk, const stats *s,
                        const stats *cpu, double l0, double l1)
{
    double gflops = 6.0 * CONNECTIONS * (double)o->count / s->med * 1e-9;
    double core_gflops = 6.0 * CONNECTIONS * (double)o->count / cpu->med / t * 1e-9;
    double peak = t <= 2 ? pk->wall[t] : pk->wall[1] * t;
    printf("train threads=%d round %ld: s/epoch min/med/max = %.4f/%.4f/%.4f (n=%ld)  MCUPS=%.1f  "
           "GFLOP/s=%.1f (%.0f %% of SGEMM peak)  error/image %.1f -> %.1f\n"
           "                 CPU s/epoch per thread min/med/max = %.4f/%.4f/%.4f  "
           "GFLOP/s per core=%.1f (%.0f %% of the core's multiply-add peak)\n",
           t, round + 1, s->min, s->med, s->max, o->epochs, CONNECTIONS * (double)o->count / s->med * 1e-6,
           gflops, 100.0 * gflops / peak, l0 / (double)o->count, l1, cpu->min, cpu->med, cpu->max,
           core_gflops, 100.0 * core_gflops / pk->core);
    if (t <= 2 && pk->cpu[t] > 0) /* both per core in CPU time: what other processes do not lower */
        printf("                 %.0f %% of the SGEMM peak per core in CPU time (%.1f GFLOP/s)\n",
               100.0 * core_gflops / (pk->cpu[t] / t), pk->cpu[t] / t);
    fflush(stdout);
}

/* The --rounds training rounds at t threads, each ours then (torch) PyTorch's, and their
 * medians; *median gets ours, tr_last[t] (t <= 2) PyTorch's last run. 0, or 1 (printed). */
static int bench_thread_count(const options *o, const float *x, int t, const peaks *pk, int torch,
                              torch_result tr_last[3], double *median)
{
    double ours[MAX_ROUNDS], theirs[MAX_ROUNDS], ratio[MAX_ROUNDS], cpu_ratio[MAX_ROUNDS];
    long n_ratio = 0;
    for (long round = 0; round < o->rounds; round++) {
        stats s, cpu;
        double l0 = 0, l1 = 0;
        int rc = bench_training(o, x, t, &s, &cpu, &l0, &l1);
        if (rc) {
            fprintf(stderr, "dfq-bench-ae: training failed: %s\n", dfq_strerror(rc));
            return 1;
        }
        print_round(o, t, round, pk, &s, &cpu, l0, l1);
        ours[round] = s.med;
        if (!torch || t > 2)
            continue;
        torch_result tr;
        run_torch(o, t, &tr);
        if (!tr.ok)
            continue;
        theirs[n_ratio] = tr.train_med;
        cpu_ratio[n_ratio] = tr.train_cpu / cpu.med;
        ratio[n_ratio++] = tr.train_med / s.med;
        printf("ratio train threads=%d round %ld: PyTorch %s %.4f s / dfq %.4f s = %.2fx "
               "(CPU per thread %.4f / %.4f s = %.2fx)\n",
               t, round + 1, tr.train_impl, tr.train_med, s.med, tr.train_med / s.med, tr.train_cpu,
               cpu.med, tr.train_cpu / cpu.med);
        tr_last[t] = tr;
    }
    stats so = summarize(ours, (size_t)o->rounds);
    printf("train threads=%d over %ld rounds: dfq s/epoch median %.4f (%.4f-%.4f)", t, o->rounds, so.med,
           so.min, so.max);
    if (n_ratio) {
        stats st = summarize(theirs, (size_t)n_ratio), sr = summarize(ratio, (size_t)n_ratio);
        stats sc = summarize(cpu_ratio, (size_t)n_ratio);
        printf(", PyTorch's fastest %.4f (%.4f-%.4f), ratio median %.2fx (%.2f-%.2fx), in CPU time %.2fx "
               "(%.2f-%.2fx)", st.med, st.min, st.max, sr.med, sr.min, sr.max, sc.med, sc.min, sc.max);
    }
    printf("\n");
    *median = so.med;
    return 0;
}

/* The encoder at every thread count; rate_b1[t] and rate_big[t] (t <= 2) its images per
 * second at batch 1 and batch --count. 0, or 1 (printed). */
static int bench_encoders(const options *o, const float *x, double rate_b1[3], double rate_big[3])
{
    for (int k = 0; k < o->threads.n; k++) {
        int t = o->threads.v[k];
        double b1 = 0, big = 0, b1_cpu = 0, big_cpu = 0;
        int rc = bench_encoder(o, x, t, &b1, &big, &b1_cpu, &big_cpu);
        if (rc) {
            fprintf(stderr, "dfq-bench-ae: encoder failed: %s\n", dfq_strerror(rc));
            return 1;
        }
        printf("encode threads=%d: batch 1 %.0f images/s (%.2f us/image); batch %ld %.0f images/s (%.2f ms)\n"
               "                  CPU per thread: batch 1 %.2f us/image; batch %ld %.2f ms\n",
               t, 1.0 / b1, b1 * 1e6, o->count, (double)o->count / big, big * 1e3, b1_cpu * 1e6,
               o->count, big_cpu * 1e3);
        if (t <= 2) {
            rate_b1[t] = 1.0 / b1;
            rate_big[t] = (double)o->count / big;
        }
    }
    return 0;
}

static void report_fqi(const options *o)
{
    double sec = 0, ups = 0;
    size_t it = 0;
    int rc = bench_fqi(o, &sec, &ups, &it);
    if (rc)
        printf("FQI: failed: %s\n", dfq_strerror(rc));
    else
        printf("FQI: 100000 transitions, 20x20 grid: %zu iterations to convergence in %.4f s, "
               "%.1f M transition-updates/s\n", it, sec, ups * 1e-6);
}

/* The encoder beside the last round's PyTorch run. */
static void print_encoder_ratios(const options *o, const torch_result tr_last[3], const double rate_b1[3],
                                 const double rate_big[3])
{
    for (int t = 1; t <= 2; t++) {
        const torch_result *tr = &tr_last[t];
        if (tr->b1_rate > 0 && rate_b1[t] > 0)
            printf("ratio encode batch 1 threads=%d: dfq %.0f / PyTorch %.0f images/s = %.1fx\n", t, rate_b1[t],
                   tr->b1_rate, rate_b1[t] / tr->b1_rate);
        if (tr->big_rate > 0 && rate_big[t] > 0)
            printf("ratio encode batch %ld threads=%d: dfq %.0f / PyTorch %.0f images/s = %.1fx\n", o->count, t,
                   rate_big[t], tr->big_rate, rate_big[t] / tr->big_rate);
    }
}

/* Training at every thread count, then the encoder, FQI and memory: 0, or 1 (printed). */
static int run_benchmarks(const options *o, const float *x, const peaks *pk)
{
    int torch = o->torch && have_torch();
    if (o->torch && !torch)
        printf("PyTorch: %s or `import torch` (%s) fails: no side-by-side reference (bench/install-torch)\n",
               TORCH_SCRIPT, torch_python());
    torch_result tr_last[3];
    memset(tr_last, 0, sizeof tr_last);
    double train_med[MAX_THREADS + 1] = {0};
    for (int k = 0; k < o->threads.n; k++) {
        int t = o->threads.v[k];
        double median = 0;
        if (bench_thread_count(o, x, t, pk, torch, tr_last, &median))
            return 1;
        if (t <= MAX_THREADS)
            train_med[t] = median;
    }
    if (train_med[1] > 0 && train_med[2] > 0)
        printf("train speed-up 2 threads / 1 thread: %.2fx\n", train_med[1] / train_med[2]);

    double rate_b1[3] = {0}, rate_big[3] = {0};
    if (bench_encoders(o, x, rate_b1, rate_big))
        return 1;
    if (o->fqi)
        report_fqi(o);
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("peak memory (ru_maxrss): %.1f MB\n", (double)ru.ru_maxrss / 1024.0);
    print_encoder_ratios(o, tr_last, rate_b1, rate_big);
    return 0;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-ae");
    options o;
    int prc = parse_args(argc, argv, &o);
    if (prc)
        return prc - 1;
    dfq_kernel_isa isa = o.isa > 0 ? (dfq_kernel_isa)o.isa : dfq_kernel_isa_best();
    if (!dfq_kernel_isa_supported(isa)) {
        fprintf(stderr, "dfq-bench-ae: instruction set %s not supported here\n", dfq_kernel_isa_name(isa));
        return 2;
    }
    print_header(&o, isa);
    peaks pk;
    measure_peaks(&o, isa, &pk);

    float *x = dfq_alloc((size_t)o.count * 900 * sizeof *x);
    if (!x)
        return 1;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o.seed);
    for (size_t i = 0; i < (size_t)o.count * 900; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    int rc = run_benchmarks(&o, x, &pk);
    dfq_free(x);
    return rc;
}
