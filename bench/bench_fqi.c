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
 * Peak memory: getrusage ru_maxrss.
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
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kmeans.h"
#include "dfq_rng.h"
#include "dfq_world.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void usage(FILE *out)
{
    fprintf(out,
            "usage: dfq-bench-fqi [options]\n"
            "FQI speed on random grid-world transitions with a regular grid (issue 5).\n"
            "  --transitions N   transitions (default 100000)\n"
            "  --approx KIND     grid, irregular or kernel (default grid)\n"
            "  --cells C         grid cells per feature dimension (default 20)\n"
            "  --centres K       irregular grid: k-means centres (default 400)\n"
            "  --bandwidth B     kernel averager: bandwidth (default 0.01)\n"
            "  --neighbours M    kernel averager: max neighbours (default 16)\n"
            "  --gamma G         discount (default 0.95)\n"
            "  --tolerance T     convergence tolerance (default 1e-6)\n"
            "  --noise S         feature noise standard deviation (default 0.01)\n"
            "  --repeat R        timed runs, the best is reported (default 5)\n"
            "  --seed S          random seed (default 1)\n"
            "  -h, --help        this text\n");
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (!*s || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (!*s || *end || !isfinite(v) || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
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

/* n transitions of random-action episodes, encoded twice (new and old feature spaces). */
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
            int rc = dfq_fqi_transitions_add(set, z, a, r, zn, flags);
            if (rc == DFQ_OK)
                rc = dfq_fqi_transitions_add(old, zo, a, r, zon, flags);
            if (rc < 0)
                return rc;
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
                else if (dfq_approx_weights(q_plain, set->z_next + 2 * t, a, &idx, &w) == 1)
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

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-fqi");
    long n = 100000, cells = 20, repeat = 5, seed = 1, centres = 400, neighbours = 16;
    double gamma = DFQ_FQI_DEFAULT_GAMMA, tol = DFQ_FQI_DEFAULT_TOLERANCE, noise = 0.01;
    double bandwidth = 0.01;
    const char *kind = "grid";
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        int bad = 0;
        if (!strcmp(opt, "--help") || !strcmp(opt, "-h")) {
            usage(stdout);
            return 0;
        } else if (!val) {
            bad = 1;
        } else if (!strcmp(opt, "--transitions")) {
            bad = parse_long(val, 1, 100000000, &n);
        } else if (!strcmp(opt, "--approx")) {
            kind = val;
            bad = strcmp(val, "grid") && strcmp(val, "irregular") && strcmp(val, "kernel");
        } else if (!strcmp(opt, "--centres")) {
            bad = parse_long(val, 1, 100000, &centres);
        } else if (!strcmp(opt, "--neighbours")) {
            bad = parse_long(val, 1, DFQ_APPROX_MAX_NEIGHBOURS, &neighbours);
        } else if (!strcmp(opt, "--bandwidth")) {
            bad = parse_double(val, 1e-9, 1e9, &bandwidth);
        } else if (!strcmp(opt, "--cells")) {
            bad = parse_long(val, 1, 2000, &cells);
        } else if (!strcmp(opt, "--repeat")) {
            bad = parse_long(val, 1, 1000, &repeat);
        } else if (!strcmp(opt, "--seed")) {
            bad = parse_long(val, 0, 0x7fffffffL, &seed);
        } else if (!strcmp(opt, "--gamma")) {
            bad = parse_double(val, 0.0, 1.0, &gamma);
        } else if (!strcmp(opt, "--tolerance")) {
            bad = parse_double(val, 0.0, 1e9, &tol);
        } else if (!strcmp(opt, "--noise")) {
            bad = parse_double(val, 0.0, 10.0, &noise);
        } else {
            bad = 1;
        }
        if (bad) {
            fprintf(stderr, "dfq-bench-fqi: bad option or value: %s %s (try --help)\n", opt,
                    val ? val : "");
            return 2;
        }
        i++;
    }

    dfq_fqi_transitions *set = NULL, *old = NULL;
    int rc = dfq_fqi_transitions_create(&set, 2, (size_t)n);
    if (rc == DFQ_OK)
        rc = dfq_fqi_transitions_create(&old, 2, (size_t)n);
    int episodes = rc < 0 ? rc : make_data((size_t)n, noise, (uint64_t)seed, set, old);
    if (episodes < 0) {
        fprintf(stderr, "dfq-bench-fqi: %s\n", dfq_strerror(episodes));
        return 1;
    }
    size_t terminal = 0, timeout = 0;
    for (size_t t = 0; t < set->count; t++) {
        terminal += (set->flags[t] & DFQ_FQI_TERMINAL) != 0;
        timeout += (set->flags[t] & DFQ_FQI_TIMEOUT) != 0;
    }
    float lo[2], hi[2], olo[2], ohi[2];
    dfq_fqi_transitions_bounds(set, lo, hi);
    dfq_fqi_transitions_bounds(old, olo, ohi);
    size_t grid[2] = {(size_t)cells, (size_t)cells};
    dfq_approx *q = NULL, *q_old = NULL, *q_plain = NULL;
    double kmeans_s = 0.0;
    if (!strcmp(kind, "grid")) {
        rc = dfq_approx_create_grid(&q, 2, 4, grid, lo, hi);
        if (rc == DFQ_OK)
            rc = dfq_approx_create_grid(&q_plain, 2, 4, grid, lo, hi);
    } else if (!strcmp(kind, "irregular")) {
        float *c = dfq_alloc((size_t)centres * 2 * sizeof *c);
        dfq_rng rng;
        dfq_rng_seed(&rng, (uint64_t)seed);
        dfq_kmeans_config kc;
        dfq_kmeans_config_default(&kc, (size_t)centres);
        double t0 = now_s();
        rc = c ? dfq_kmeans(set->z, set->count, 2, &kc, &rng, c, NULL) : DFQ_ERR_NOMEM;
        kmeans_s = now_s() - t0;
        if (rc == DFQ_OK)
            rc = dfq_approx_create_irregular(&q, 2, 4, (size_t)centres, c);
        if (rc == DFQ_OK)
            rc = dfq_approx_create_irregular(&q_plain, 2, 4, (size_t)centres, c);
        dfq_free(c);
    } else {
        rc = dfq_approx_create_kernel(&q, 2, 4, bandwidth, DFQ_APPROX_DEFAULT_CUTOFF,
                                      (size_t)neighbours);
    }
    if (rc == DFQ_OK)
        rc = dfq_approx_create_grid(&q_old, 2, 4, grid, olo, ohi);
    if (rc < 0) {
        fprintf(stderr, "dfq-bench-fqi: %s\n", dfq_strerror(rc));
        return 1;
    }
    dfq_fqi_config cfg;
    dfq_fqi_config_default(&cfg);
    cfg.gamma = gamma;
    cfg.tolerance = tol;

    printf("dfq-bench-fqi: %ld transitions (%d episodes, %zu terminal, %zu timeouts), "
           "gamma %g, tolerance %g, feature noise %g, best of %ld\n",
           n, episodes, terminal, timeout, gamma, tol, noise, repeat);
    if (!strcmp(kind, "grid"))
        printf("approximator: %ldx%ld regular grid\n", cells, cells);
    else if (!strcmp(kind, "irregular"))
        printf("approximator: irregular grid, %ld k-means centres (k-means took %.1f ms)\n",
               centres, 1e3 * kmeans_s);
    else
        printf("approximator: kernel averager, bandwidth %g, cutoff %g, %ld neighbours\n",
               bandwidth, DFQ_APPROX_DEFAULT_CUTOFF, neighbours);

    /* Compiled FQI from Q_0 = 0. */
    double best_compile = INFINITY, best_iter = INFINITY, best_total = INFINITY;
    dfq_fqi_stats st;
    memset(&st, 0, sizeof st);
    for (long r = 0; r < repeat; r++) {
        dfq_fqi *f = NULL;
        double t0 = now_s();
        rc = dfq_fqi_create(&f, q, set);
        double t1 = now_s();
        if (rc == DFQ_OK)
            rc = dfq_fqi_iterate(f, &cfg, &st);
        double t2 = now_s();
        dfq_fqi_destroy(f);
        if (rc < 0 && rc != DFQ_ERR_NOT_CONVERGED) {
            fprintf(stderr, "dfq-bench-fqi: %s\n", dfq_strerror(rc));
            return 1;
        }
        best_compile = fmin(best_compile, t1 - t0);
        best_iter = fmin(best_iter, t2 - t1);
        best_total = fmin(best_total, t2 - t0);
    }
    printf("FQI (compiled):   %zu iterations, %s, residual %.3g\n", st.iterations,
           st.converged ? "converged" : "NOT converged (cap reached)", st.residual);
    printf("  %zu parameters hit, %zu distinct successors, %zu nonzeros per DP step\n",
           st.params_hit, st.successors, st.nonzeros);
    printf("  compile %.2f ms + iterate %.2f ms = time to convergence %.2f ms\n",
           1e3 * best_compile, 1e3 * best_iter, 1e3 * best_total);
    printf("  %.3g transition-updates/s (iterations x transitions / time to convergence)\n",
           (double)st.iterations * (double)n / best_total);
    if (!strcmp(kind, "grid") && cells == 20 && n == 100000)
        printf("  target < 100 ms: %s\n", best_total < 0.1 ? "met" : "MISSED");

    /* The plain per-transition loop on the same grid (weight-1 approximators only). */
    double maxdiff = q_plain ? run_plain(set, q, q_plain, &cfg, repeat) : 0.0;
    if (maxdiff < 0)
        return 1;

    /* Transfer: Q solved in the old feature space, moved into the new one. */
    dfq_fqi *f = NULL;
    size_t zero_it = st.iterations;
    rc = dfq_fqi_solve(q_old, old, &cfg, NULL);
    if (rc == DFQ_OK)
        rc = dfq_fqi_create(&f, q, set);
    double t0 = now_s();
    if (rc == DFQ_OK)
        rc = dfq_fqi_transfer(f, q_old, old, gamma);
    double t1 = now_s();
    if (rc == DFQ_OK)
        rc = dfq_fqi_iterate(f, &cfg, &st);
    double t2 = now_s();
    dfq_fqi_destroy(f);
    if (rc < 0) {
        fprintf(stderr, "dfq-bench-fqi: transfer: %s\n", dfq_strerror(rc));
        return 1;
    }
    printf("Transfer from the old feature space: %zu iterations (vs %zu from zero), "
           "transfer %.2f ms + iterate %.2f ms\n",
           st.iterations, zero_it, 1e3 * (t1 - t0), 1e3 * (t2 - t1));

    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("Peak memory (ru_maxrss): %ld KiB\n", (long)ru.ru_maxrss);

    dfq_approx_destroy(q);
    dfq_approx_destroy(q_old);
    dfq_approx_destroy(q_plain);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old);
    /* Exit status: correctness only (the two loops agree), not the machine's speed. */
    return maxdiff <= 1e-9 ? 0 : 1;
}
