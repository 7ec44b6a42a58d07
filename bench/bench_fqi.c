/* bench_fqi.c: dfq-bench-fqi, the speed of Fitted Q-Iteration (issue 5): FQI to convergence
 * on 100,000 grid-world transitions with a 20 x 20 regular grid, from Q_0 = 0 and from a
 * transferred Q. Target: under 0.1 s to convergence on this machine.
 *
 * Data: random-action episodes of the grid world (uniform starts, 20-step cap, terminal at
 * the goal, timeout flags at the cap). Features stand in for a learned encoder: a smooth warp
 * of the true state into about [0, 1]^2 plus Gaussian noise (--noise, default 0.01), so
 * noisy features straddle grid cells as real encodings do. The grid spans the features'
 * bounding box.
 *
 * Measured: the compile step (dfq_fqi_create: binding the transitions to the grid, merging
 * successors) and the iterations (dfq_fqi_iterate), best of --repeat runs; time to
 * convergence = compile + iterate. Transition-updates per second = iterations x transitions
 * / time to convergence: each FQI iteration is one DP update per transition, whatever the
 * implementation does internally. A plain per-transition FQI loop (every iteration one pass
 * over all transitions) runs beside it as a baseline and must reach the same Q-function.
 * Peak memory: getrusage ru_maxrss; the approximator's own memory after binding (measured as
 * the heap bytes a clone of it takes, glibc's mallinfo2) and the compiled FQI's.
 *
 * --dim 4 (issue 17): the features DFQ's loop makes with `velocity` (lib/dfq_loop.c,
 * features_of): (z_t, z_t - z_{t-1}), the stand-in code and its change since the episode's
 * previous step (0 at the episode's first step), and for the successor (z'_t, z'_t - z_t).
 * As in 2-D every encoding is a fresh noisy draw, so the first two dimensions are exactly
 * the 2-D data of the same seed; z_{t-1} is the previous transition's start code. --cells C
 * gives C^4 cells; the old feature space of the transfer run gets velocity features too.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_cli.h"
#include "dfq_options.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kmeans.h"
#include "dfq_loop_options.h"
#include "dfq_rng.h"
#include "dfq_world.h"

#ifdef __GLIBC__
#include <malloc.h>
#endif

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The stand-in encoder: true state (x, y) -> about [0, 1]^2, plus noise. */
static void encode(dfq_state s, double noise, dfq_rng *rng, float *z)
{
    double u = (s.x + 0.35 * s.y + 0.04 * s.x * s.y) / 9.0;
    double v = (s.y - 0.25 * s.x + 0.03 * s.x * s.x) / 7.0;
    z[0] = (float)(u + noise * dfq_rng_normal(rng));
    z[1] = (float)(v + noise * dfq_rng_normal(rng));
}

/* The old feature space for the transfer run: the true state scaled to [0, 1]^2. */
static void encode_old(dfq_state s, double noise, dfq_rng *rng, float *z)
{
    z[0] = (float)(s.x / 6.0 + noise * dfq_rng_normal(rng));
    z[1] = (float)(s.y / 6.0 + noise * dfq_rng_normal(rng));
}

/* Bytes the heap holds (glibc: arena and mmapped blocks; the bench is single-threaded);
 * 0 without glibc, so the memory figures read 0. */
static size_t heap_in_use(void)
{
#ifdef __GLIBC__
    struct mallinfo2 mi = mallinfo2();
    return mi.uordblks + mi.hblkhd;
#else
    return 0;
#endif
}

/* The heap bytes of a bound approximator: those its clone takes. 0 when out of memory. */
static size_t approx_bytes(const dfq_approx *q)
{
    dfq_approx *c = NULL;
    size_t before = heap_in_use();
    if (dfq_approx_clone(&c, q) < 0)
        return 0;
    size_t bytes = heap_in_use() - before;
    dfq_approx_destroy(c);
    return bytes;
}

/* Appends the transition from code z (its episode predecessor's code zprev, z itself at the
 * episode's first step) to code zn into set: features z[2] in 2-D, (z, z - zprev) in 4-D
 * (dfq_loop's velocity features), the successor's (zn, zn - z) likewise. */
static int add_transition(dfq_fqi_transitions *set, const float *zprev, const float *z, int a,
                          double r, const float *zn, unsigned flags)
{
    float f[4] = {z[0], z[1], z[0] - zprev[0], z[1] - zprev[1]};
    float fn[4] = {zn[0], zn[1], zn[0] - z[0], zn[1] - z[1]};
    return dfq_fqi_transitions_add(set, f, a, r, fn, flags);
}

/* n transitions of random-action episodes, encoded twice (new and old feature spaces), with
 * the sets' dimension (2, or 4 with velocity features). */
static int make_data(size_t n, double noise, uint64_t seed, dfq_fqi_transitions *set,
                     dfq_fqi_transitions *old)
{
    dfq_rng rng, enc;
    dfq_rng_seed(&rng, seed);
    dfq_rng_seed(&enc, seed ^ 0x5eedULL);
    size_t episodes = 0;
    while (set->count < n) {
        dfq_state s = dfq_world_random_start(&rng);
        episodes++;
        float zp[2], zop[2];
        for (int step = 1; step <= DFQ_WORLD_MAX_STEPS && set->count < n; step++) {
            int a = (int)dfq_rng_below(&rng, DFQ_WORLD_ACTIONS), term;
            double r;
            dfq_state next = dfq_world_step(s, a, &r, &term);
            unsigned flags = term ? DFQ_FQI_TERMINAL : 0;
            if (!term && step == DFQ_WORLD_MAX_STEPS)
                flags |= DFQ_FQI_TIMEOUT;
            float z[2], zn[2], zo[2], zon[2];
            encode(s, noise, &enc, z);
            encode(next, noise, &enc, zn);
            encode_old(s, noise, &enc, zo);
            encode_old(next, noise, &enc, zon);
            if (step == 1) {
                memcpy(zp, z, sizeof zp);
                memcpy(zop, zo, sizeof zop);
            }
            int rc = add_transition(set, zp, z, a, r, zn, flags);
            if (rc == DFQ_OK)
                rc = add_transition(old, zop, zo, a, r, zon, flags);
            if (rc < 0)
                return rc;
            memcpy(zp, z, sizeof zp);
            memcpy(zop, zo, sizeof zop);
            if (term)
                break;
            s = next;
        }
    }
    return (int)episodes;
}

/* Plain FQI, one pass over all transitions per iteration (the textbook loop, with the
 * averager's weights precomputed): group[n] from dfq_approx_bind, succ[n * A] the parameter
 * each successor reads per action (UINT32_MAX for terminal transitions). Returns the
 * iterations; theta ends at the result. */
static size_t plain_fqi(const dfq_fqi_transitions *set, dfq_approx *q, const uint32_t *group,
                        const uint32_t *succ, double gamma, double tol, size_t cap,
                        double *sum, uint32_t *count)
{
    const size_t n = set->count, A = dfq_approx_actions(q), P = dfq_approx_params(q);
    double *theta = dfq_approx_theta_mut(q);
    size_t it = 0;
    while (it < cap) {
        it++;
        memset(sum, 0, P * sizeof *sum);
        memset(count, 0, P * sizeof *count);
        for (size_t t = 0; t < n; t++) {
            double target = set->reward[t];
            if (succ[t * A] != UINT32_MAX) {
                double best = theta[succ[t * A]];
                for (size_t a = 1; a < A; a++) {
                    double v = theta[succ[t * A + a]];
                    best = v > best ? v : best;
                }
                target += gamma * best;
            }
            sum[group[t]] += target;
            count[group[t]]++;
        }
        double res = 0.0;
        for (size_t p = 0; p < P; p++) {
            if (!count[p])
                continue;
            double v = sum[p] / count[p];
            double d = fabs(v - theta[p]);
            res = d > res ? d : res;
            theta[p] = v;
        }
        if (res <= tol)
            break;
    }
    dfq_approx_fill(q);
    return it;
}

/* Runs the plain loop on q_plain (repeat times, best time) and prints it beside the
 * compiled result q. Returns max |Q_compiled - Q_plain| over the parameters, or -1. */
static double run_plain(const dfq_fqi_transitions *set, dfq_approx *q, dfq_approx *q_plain,
                        const dfq_fqi_config *cfg, long repeat)
{
    const size_t n = set->count;
    int rc = DFQ_OK;
    uint32_t *group = dfq_alloc(n * sizeof *group);
    uint32_t *succ = dfq_alloc(n * 4 * sizeof *succ);
    double *sum = dfq_alloc(dfq_approx_params(q_plain) * sizeof *sum);
    uint32_t *count = dfq_alloc(dfq_approx_params(q_plain) * sizeof *count);
    double best_plain = INFINITY, maxdiff = 0.0;
    if (!group || !succ || !sum || !count)
        rc = DFQ_ERR_NOMEM;
    size_t plain_it = 0;
    for (long r = 0; rc == DFQ_OK && r < repeat; r++) {
        double t0 = now_s();
        rc = dfq_approx_bind(q_plain, set->z, set->action, set->count, group);
        for (size_t t = 0; rc == DFQ_OK && t < set->count; t++)
            for (size_t a = 0; a < 4; a++) {
                uint32_t idx;
                double w;
                if (set->flags[t] & DFQ_FQI_TERMINAL)
                    succ[t * 4 + a] = UINT32_MAX;
                else if (dfq_approx_weights(q_plain, set->z_next + set->dim * t, a, &idx, &w) == 1)
                    succ[t * 4 + a] = idx;
                else
                    rc = DFQ_ERR_STATE;
            }
        if (rc < 0)
            break;
        dfq_approx_reset(q_plain);
        plain_it = plain_fqi(set, q_plain, group, succ, cfg->gamma, cfg->tolerance,
                             cfg->max_iterations, sum, count);
        best_plain = fmin(best_plain, now_s() - t0);
    }
    if (rc < 0) {
        fprintf(stderr, "dfq-bench-fqi: plain loop: %s\n", dfq_strerror(rc));
        maxdiff = -1.0;
    }
    for (size_t p = 0; rc == DFQ_OK && p < dfq_approx_params(q); p++)
        maxdiff = fmax(maxdiff, fabs(dfq_approx_theta(q)[p] - dfq_approx_theta(q_plain)[p]));
    if (rc == DFQ_OK)
        printf("FQI (plain loop): %zu iterations, time to convergence %.2f ms, %.3g "
               "transition-updates/s; max |Q_compiled - Q_plain| = %.3g\n",
               plain_it, 1e3 * best_plain, (double)plain_it * (double)n / best_plain, maxdiff);
    dfq_free(group);
    dfq_free(succ);
    dfq_free(sum);
    dfq_free(count);
    return maxdiff;
}

typedef struct bench_fqi_options {
    long transitions, cells, centres, neighbours, repeat, seed;
    int approximator, dim;
    double gamma, tolerance, noise, bandwidth;
} bench_fqi_options;

static const dfq_opt_choice dims[] = {{"2", 2}, {"4", 4}, {NULL, 0}};


#define O bench_fqi_options
static const dfq_opt bench_fqi_table[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, transitions, "transitions", 1, 100000000, "N", "transitions"),
    DFQ_OPT_CHOICE_ENTRY(O, dim, "dim", dims, "2|4",
                         "feature dimension: the code, or 4 with its velocity\n"
                         "(z, z - z_prev) as DFQ's loop makes them with velocity"),
    DFQ_OPT_CHOICE_ENTRY(O, approximator, "approx", dfq_loop_approximator_choices, "grid|irregular|kernel",
                         "the approximator"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, cells, "cells", 1, 2000, "C", "grid cells per feature dimension"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, centres, "centres", 1, 100000, "K", "irregular grid: k-means centres"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, bandwidth, "bandwidth", 1e-9, 1e9, "B", "kernel averager: bandwidth"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, neighbours, "neighbours", 1, DFQ_APPROX_MAX_NEIGHBOURS, "M",
                      "kernel averager: most neighbours"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, gamma, "gamma", 0, 1, "G", "discount"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, tolerance, "tolerance", 0, 1e9, "T", "convergence tolerance"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, noise, "noise", 0, 10, "S", "feature noise standard deviation"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, repeat, "repeat", 1, 1000, "R", "timed runs, the best is reported"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 0x7fffffffL, "S", "random seed"),
};
#undef O

/* The approximators of the run: q (and q_plain, a second of the same kind, for the plain
 * loop; none for the kernel averager) over the new feature space, q_old over the old one. */
static int make_approximators(const bench_fqi_options *o, const dfq_fqi_transitions *set,
                              const dfq_fqi_transitions *old, dfq_approx **q, dfq_approx **q_plain,
                              dfq_approx **q_old, double *kmeans_s)
{
    const size_t d = (size_t)o->dim;
    float lo[4], hi[4], olo[4], ohi[4];
    dfq_fqi_transitions_bounds(set, lo, hi);
    dfq_fqi_transitions_bounds(old, olo, ohi);
    size_t grid[4] = {(size_t)o->cells, (size_t)o->cells, (size_t)o->cells, (size_t)o->cells};
    int rc;
    if (o->approximator == DFQ_APPROX_GRID) {
        rc = dfq_approx_create_grid(q, d, 4, grid, lo, hi);
        if (rc == DFQ_OK)
            rc = dfq_approx_create_grid(q_plain, d, 4, grid, lo, hi);
    } else if (o->approximator == DFQ_APPROX_IRREGULAR) {
        float *c = dfq_alloc((size_t)o->centres * d * sizeof *c);
        dfq_rng rng;
        dfq_rng_seed(&rng, (uint64_t)o->seed);
        dfq_kmeans_config kc;
        dfq_kmeans_config_default(&kc, (size_t)o->centres);
        double t0 = now_s();
        rc = c ? dfq_kmeans(set->z, set->count, d, &kc, &rng, c, NULL) : DFQ_ERR_NOMEM;
        *kmeans_s = now_s() - t0;
        if (rc == DFQ_OK)
            rc = dfq_approx_create_irregular(q, d, 4, (size_t)o->centres, c);
        if (rc == DFQ_OK)
            rc = dfq_approx_create_irregular(q_plain, d, 4, (size_t)o->centres, c);
        dfq_free(c);
    } else {
        rc = dfq_approx_create_kernel(q, d, 4, o->bandwidth, DFQ_APPROX_DEFAULT_CUTOFF,
                                      (size_t)o->neighbours);
    }
    if (rc == DFQ_OK)
        rc = dfq_approx_create_grid(q_old, d, 4, grid, olo, ohi);
    return rc;
}

/* Compiled FQI from Q_0 = 0, best of o->repeat; the stats of the last run in *st. */
static int run_compiled(const bench_fqi_options *o, dfq_approx *q, const dfq_fqi_transitions *set,
                        const dfq_fqi_config *cfg, dfq_fqi_stats *st)
{
    double best_compile = INFINITY, best_iter = INFINITY, best_total = INFINITY;
    size_t fqi_bytes = 0;
    memset(st, 0, sizeof *st);
    for (long r = 0; r < o->repeat; r++) {
        dfq_fqi *f = NULL;
        double t0 = now_s();
        int rc = dfq_fqi_create(&f, q, set);
        double t1 = now_s();
        if (rc == DFQ_OK)
            rc = dfq_fqi_iterate(f, cfg, st);
        double t2 = now_s();
        size_t with_fqi = heap_in_use();
        dfq_fqi_destroy(f);
        fqi_bytes = with_fqi - heap_in_use();
        if (rc < 0 && rc != DFQ_ERR_NOT_CONVERGED)
            return rc;
        best_compile = fmin(best_compile, t1 - t0);
        best_iter = fmin(best_iter, t2 - t1);
        best_total = fmin(best_total, t2 - t0);
    }
    printf("FQI (compiled):   %zu iterations, %s, residual %.3g\n", st->iterations,
           st->converged ? "converged" : "NOT converged (cap reached)", st->residual);
    printf("  %zu parameters hit, %zu distinct successors, %zu nonzeros per DP step\n",
           st->params_hit, st->successors, st->nonzeros);
    printf("  compile %.2f ms + iterate %.2f ms = time to convergence %.2f ms\n",
           1e3 * best_compile, 1e3 * best_iter, 1e3 * best_total);
    printf("  %.3g transition-updates/s (iterations x transitions / time to convergence)\n",
           (double)st->iterations * (double)o->transitions / best_total);
    if (o->approximator == DFQ_APPROX_GRID && o->cells == 20 && o->transitions == 100000 &&
        o->dim == 2)
        printf("  target < 100 ms: %s\n", best_total < 0.1 ? "met" : "MISSED");
    printf("  per iteration %.3f ms; memory: approximator %.1f KiB (%zu parameters), "
           "compiled FQI %.1f KiB\n",
           1e3 * best_iter / (double)(st->iterations ? st->iterations : 1),
           (double)approx_bytes(q) / 1024.0, dfq_approx_params(q), (double)fqi_bytes / 1024.0);
    return DFQ_OK;
}

/* Transfer: Q solved in the old feature space, moved into the new one, then iterated. */
static int run_transfer(dfq_approx *q, dfq_approx *q_old, const dfq_fqi_transitions *set,
                        const dfq_fqi_transitions *old, const dfq_fqi_config *cfg, size_t zero_it)
{
    dfq_fqi *f = NULL;
    dfq_fqi_stats st;
    memset(&st, 0, sizeof st);
    int rc = dfq_fqi_solve(q_old, old, cfg, NULL);
    if (rc == DFQ_OK)
        rc = dfq_fqi_create(&f, q, set);
    double t0 = now_s();
    if (rc == DFQ_OK)
        rc = dfq_fqi_transfer(f, q_old, old, cfg->gamma);
    double t1 = now_s();
    if (rc == DFQ_OK)
        rc = dfq_fqi_iterate(f, cfg, &st);
    double t2 = now_s();
    dfq_fqi_destroy(f);
    if (rc == DFQ_OK)
        printf("Transfer from the old feature space: %zu iterations (vs %zu from zero), "
               "transfer %.2f ms + iterate %.2f ms\n",
               st.iterations, zero_it, 1e3 * (t1 - t0), 1e3 * (t2 - t1));
    return rc;
}

static void print_setup(const bench_fqi_options *o, const dfq_fqi_transitions *set, int episodes,
                        double kmeans_s)
{
    size_t terminal = 0, timeout = 0;
    for (size_t t = 0; t < set->count; t++) {
        terminal += (set->flags[t] & DFQ_FQI_TERMINAL) != 0;
        timeout += (set->flags[t] & DFQ_FQI_TIMEOUT) != 0;
    }
    printf("dfq-bench-fqi: %ld transitions (%d episodes, %zu terminal, %zu timeouts), "
           "gamma %g, tolerance %g, feature noise %g, best of %ld\n",
           o->transitions, episodes, terminal, timeout, o->gamma, o->tolerance, o->noise, o->repeat);
    if (o->dim == 4)
        printf("features: 4-D, (z, z - z_prev) (DFQ's velocity features)\n");
    if (o->approximator == DFQ_APPROX_GRID && o->dim == 4)
        printf("approximator: %ldx%ldx%ldx%ld regular grid (%ld cells)\n", o->cells, o->cells,
               o->cells, o->cells, o->cells * o->cells * o->cells * o->cells);
    else if (o->approximator == DFQ_APPROX_GRID)
        printf("approximator: %ldx%ld regular grid\n", o->cells, o->cells);
    else if (o->approximator == DFQ_APPROX_IRREGULAR)
        printf("approximator: irregular grid, %ld k-means centres (k-means took %.1f ms)\n",
               o->centres, 1e3 * kmeans_s);
    else
        printf("approximator: kernel averager, bandwidth %g, cutoff %g, %ld neighbours\n",
               o->bandwidth, DFQ_APPROX_DEFAULT_CUTOFF, o->neighbours);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-fqi");
    bench_fqi_options o = {.transitions = 100000, .cells = 20, .centres = 400, .neighbours = 16,
                           .repeat = 5, .seed = 1, .approximator = DFQ_APPROX_GRID, .dim = 2,
                           .gamma = DFQ_FQI_DEFAULT_GAMMA, .tolerance = DFQ_FQI_DEFAULT_TOLERANCE,
                           .noise = 0.01, .bandwidth = 0.01};
    dfq_opt_group group = {NULL, bench_fqi_table, DFQ_OPT_COUNT(bench_fqi_table), &o};
    dfq_opts opts = {.program = "dfq-bench-fqi", .about = "FQI speed on random grid-world transitions.",
                     .groups = &group, .ngroups = 1};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);

    size_t n = (size_t)o.transitions;
    dfq_fqi_transitions *set = NULL, *old = NULL;
    dfq_approx *q = NULL, *q_old = NULL, *q_plain = NULL;
    double kmeans_s = 0.0, maxdiff = -1.0;
    dfq_fqi_stats st;
    dfq_fqi_config cfg;
    dfq_fqi_config_default(&cfg);
    cfg.gamma = o.gamma;
    cfg.tolerance = o.tolerance;
    int rc = dfq_fqi_transitions_create(&set, (size_t)o.dim, n);
    if (rc == DFQ_OK)
        rc = dfq_fqi_transitions_create(&old, (size_t)o.dim, n);
    int episodes = rc < 0 ? rc : make_data(n, o.noise, (uint64_t)o.seed, set, old);
    rc = episodes < 0 ? episodes : make_approximators(&o, set, old, &q, &q_plain, &q_old, &kmeans_s);
    if (rc == DFQ_OK) {
        print_setup(&o, set, episodes, kmeans_s);
        rc = run_compiled(&o, q, set, &cfg, &st);
    }
    if (rc == DFQ_OK) {
        /* the plain per-transition loop on the same grid (weight-1 approximators only) */
        maxdiff = q_plain ? run_plain(set, q, q_plain, &cfg, o.repeat) : 0.0;
        if (maxdiff >= 0)
            rc = run_transfer(q, q_old, set, old, &cfg, st.iterations);
    }
    if (rc < 0)
        fprintf(stderr, "dfq-bench-fqi: %s\n", dfq_strerror(rc));
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("Peak memory (ru_maxrss): %ld KiB\n", (long)ru.ru_maxrss);
    dfq_approx_destroy(q);
    dfq_approx_destroy(q_old);
    dfq_approx_destroy(q_plain);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old);
    /* Exit status: correctness only (the two loops agree), not the machine's speed. */
    return rc == DFQ_OK && maxdiff >= 0 && maxdiff <= 1e-9 ? 0 : 1;
}
