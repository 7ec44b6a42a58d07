/* test_fqi_4d.c: Fitted Q-Iteration in 4-D, on the features DFQ's loop makes with velocity
 * (issue 17): (z_t, z_t - z_{t-1}), a code and its change since the episode's previous
 * observation (0 at an episode's first step), the successor's (z_{t+1}, z_{t+1} - z_t).
 * (test_fqi.c holds the 2-D cases.)
 *
 * Two kinds of check for each approximator (regular grid, irregular grid, kernel averager):
 * - embedding: with the velocity dimensions made irrelevant (the grid gives them one cell
 *   each; the irregular grid and the kernel get them constant) FQI in 4-D gives exactly,
 *   bit for bit, the Q-function of FQI in 2-D on the same codes;
 * - reference: the Q-function equals that of a plain FQI loop written here from the
 *   definitions in dfq_approx.h, with its own weights (cell coordinates by the floor rule,
 *   nearest centre and kernel neighbours by brute force), one pass over all transitions per
 *   iteration. The grids use the unhit rule DFQ_UNHIT_ZERO, whose reference is plain.
 *
 * Data: random-action episodes of the grid world (seeded), codes a smooth warp of the true
 * state plus Gaussian noise, one code per observation as in the loop. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_approx.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_rng.h"
#include "dfq_world.h"

#define ACTIONS 4
#define KERNEL_M 4 /* the kernel averager's max_neighbours in the reference test */

/* The code of true state s: a bent warp into about [0, 1]^2 plus noise. */
static void code_of(dfq_state s, double noise, dfq_rng *rng, float *z)
{
    z[0] = (float)((s.x + 0.35 * s.y + 0.04 * s.x * s.y) / 9.0 + noise * dfq_rng_normal(rng));
    z[1] = (float)((s.y - 0.25 * s.x + 0.03 * s.x * s.x) / 7.0 + noise * dfq_rng_normal(rng));
}

/* Features of code z whose predecessor is zp (z itself at an episode's start), out[4]:
 * velocity 1 gives (z, z - zp), velocity 0 gives (z, 0, 0). */
static void features(const float *zp, const float *z, int velocity, float *out)
{
    out[0] = z[0];
    out[1] = z[1];
    out[2] = velocity ? z[0] - zp[0] : 0.0f;
    out[3] = velocity ? z[1] - zp[1] : 0.0f;
}

/* n transitions of random episodes into set4 (4-D, with velocity features as given) and,
 * unless set2 is NULL, set2 (the same codes in 2-D). */
static void make_sets(size_t n, uint64_t seed, int velocity, dfq_fqi_transitions **set4,
                      dfq_fqi_transitions **set2)
{
    ck_assert_int_eq(dfq_fqi_transitions_create(set4, 4, n), DFQ_OK);
    if (set2)
        ck_assert_int_eq(dfq_fqi_transitions_create(set2, 2, n), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    while ((*set4)->count < n) {
        dfq_world_episode ep;
        dfq_world_episode_begin(&ep, dfq_world_random_start(&rng));
        float zp[2], z[2], zn[2], f[4], fn[4];
        code_of(ep.state, 0.02, &rng, z);
        memcpy(zp, z, sizeof zp);
        while (!ep.terminal && !ep.timeout && (*set4)->count < n) {
            int a = (int)dfq_rng_below(&rng, ACTIONS);
            double r;
            ck_assert_int_eq(dfq_world_episode_step(&ep, a, &r), DFQ_OK);
            unsigned flags = ep.terminal ? DFQ_FQI_TERMINAL : ep.timeout ? DFQ_FQI_TIMEOUT : 0;
            code_of(ep.state, 0.02, &rng, zn);
            features(zp, z, velocity, f);
            features(z, zn, velocity, fn);
            ck_assert_int_eq(dfq_fqi_transitions_add(*set4, f, a, r, fn, flags), DFQ_OK);
            if (set2)
                ck_assert_int_eq(dfq_fqi_transitions_add(*set2, f, a, r, fn, flags), DFQ_OK);
            memcpy(zp, z, sizeof zp);
            memcpy(z, zn, sizeof z);
        }
    }
}

/* Solves q2 on set2 and q4 on set4 (default config), asserts the same iterations and
 * bit-identical parameter tables, and destroys q2 and q4. */
static void assert_same_q(dfq_approx *q2, const dfq_fqi_transitions *set2, dfq_approx *q4,
                          const dfq_fqi_transitions *set4)
{
    dfq_fqi_stats st2, st4;
    ck_assert_int_eq(dfq_fqi_solve(q2, set2, NULL, &st2), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_solve(q4, set4, NULL, &st4), DFQ_OK);
    ck_assert_uint_gt(st2.iterations, 10);
    ck_assert_uint_eq(st4.iterations, st2.iterations);
    ck_assert_uint_eq(dfq_approx_params(q4), dfq_approx_params(q2));
    const double *t2 = dfq_approx_theta(q2), *t4 = dfq_approx_theta(q4);
    size_t nonzero = 0;
    for (size_t p = 0; p < dfq_approx_params(q2); p++) {
        ck_assert_msg(t4[p] == t2[p], "parameter %zu: 4-D %.17g, 2-D %.17g", p, t4[p], t2[p]);
        nonzero += t2[p] != 0.0;
    }
    ck_assert_uint_gt(nonzero, dfq_approx_params(q2) / 2);
    dfq_approx_destroy(q4);
    dfq_approx_destroy(q2);
}

START_TEST(grid_with_one_velocity_cell_is_the_2d_grid)
{
    dfq_fqi_transitions *set4 = NULL, *set2 = NULL;
    make_sets(3000, 7, 1, &set4, &set2);
    float lo[4], hi[4];
    ck_assert_int_eq(dfq_fqi_transitions_bounds(set4, lo, hi), DFQ_OK);
    ck_assert_float_lt(lo[2], -0.05f); /* the velocity dimensions do vary */
    ck_assert_float_gt(hi[3], 0.05f);
    size_t cells4[4] = {9, 9, 1, 1}, cells2[2] = {9, 9};
    dfq_approx *q4 = NULL, *q2 = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q4, 4, ACTIONS, cells4, lo, hi), DFQ_OK);
    ck_assert_int_eq(dfq_approx_create_grid(&q2, 2, ACTIONS, cells2, lo, hi), DFQ_OK);
    assert_same_q(q2, set2, q4, set4);
    dfq_fqi_transitions_destroy(set4);
    dfq_fqi_transitions_destroy(set2);
}
END_TEST

START_TEST(irregular_and_kernel_with_constant_velocity_are_2d)
{
    dfq_fqi_transitions *set4 = NULL, *set2 = NULL;
    make_sets(1500, 8, 0, &set4, &set2);
    /* 30 centres: every 50th start code, (z, 0, 0) in 4-D */
    float c4[30 * 4], c2[30 * 2];
    for (size_t k = 0; k < 30; k++) {
        memcpy(c4 + 4 * k, set4->z + 4 * (50 * k), 4 * sizeof *c4);
        memcpy(c2 + 2 * k, set4->z + 4 * (50 * k), 2 * sizeof *c2);
    }
    dfq_approx *q4 = NULL, *q2 = NULL;
    ck_assert_int_eq(dfq_approx_create_irregular(&q4, 4, ACTIONS, 30, c4), DFQ_OK);
    ck_assert_int_eq(dfq_approx_create_irregular(&q2, 2, ACTIONS, 30, c2), DFQ_OK);
    assert_same_q(q2, set2, q4, set4);
    ck_assert_int_eq(dfq_approx_create_kernel(&q4, 4, ACTIONS, 0.03, 3.0, 16), DFQ_OK);
    ck_assert_int_eq(dfq_approx_create_kernel(&q2, 2, ACTIONS, 0.03, 3.0, 16), DFQ_OK);
    assert_same_q(q2, set2, q4, set4);
    dfq_fqi_transitions_destroy(set4);
    dfq_fqi_transitions_destroy(set2);
}
END_TEST

/* ---- the plain reference ---- */

/* Weights of one (point, action) of the reference: up to 16 (parameter, weight) pairs. */
typedef struct ref_weights {
    size_t m;
    uint32_t idx[16];
    double w[16];
} ref_weights;

static double dist2(const float *a, const float *b)
{
    double s = 0.0;
    for (int i = 0; i < 4; i++)
        s += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
    return s;
}

/* Regular grid cells[4] over [lo, hi): the cell of z (dimension 0 fastest, clamped). */
static size_t ref_cell(const size_t *cells, const float *lo, const float *hi, const float *z)
{
    size_t cell = 0, stride = 1;
    for (int i = 0; i < 4; i++) {
        double c = floor(((double)z[i] - lo[i]) * (double)cells[i] / ((double)hi[i] - lo[i]));
        c = c < 0 ? 0 : c > (double)cells[i] - 1 ? (double)cells[i] - 1 : c;
        cell += (size_t)c * stride;
        stride *= cells[i];
    }
    return cell;
}

/* Nearest of centres[k][4] to z by a linear scan, ties to the lowest index. */
static size_t ref_nearest(const float *centres, size_t k, const float *z)
{
    size_t best = 0;
    for (size_t c = 1; c < k; c++)
        if (dist2(centres + 4 * c, z) < dist2(centres + 4 * best, z))
            best = c;
    return best;
}

/* Kernel weights at z for action a over the support (the set's start points): the (at most
 * KERNEL_M) nearest support points of action a within 3 bandwidths by (distance, index), weights
 * exp(-d^2 / 2b^2) normalised; else the nearest one alone. *fallback counts the latter. */
static void ref_kernel(const dfq_fqi_transitions *set, double b, const float *z, size_t a,
                       ref_weights *out, size_t *fallback)
{
    double d2best[KERNEL_M];
    size_t nearest = SIZE_MAX;
    double dnearest = INFINITY;
    out->m = 0;
    for (size_t t = 0; t < set->count; t++) {
        if (set->action[t] != a)
            continue;
        double d2 = dist2(set->z + 4 * t, z);
        if (d2 < dnearest) {
            dnearest = d2;
            nearest = t;
        }
        if (d2 > (3.0 * b) * (3.0 * b))
            continue;
        size_t pos = out->m < KERNEL_M ? out->m++ : KERNEL_M; /* insert into the sorted best */
        while (pos > 0 && d2best[pos - 1] > d2) {
            if (pos < KERNEL_M) {
                d2best[pos] = d2best[pos - 1];
                out->idx[pos] = out->idx[pos - 1];
            }
            pos--;
        }
        if (pos < KERNEL_M) {
            d2best[pos] = d2;
            out->idx[pos] = (uint32_t)t;
        }
    }
    ck_assert_uint_ne(nearest, SIZE_MAX);
    if (out->m == 0) {
        out->m = 1;
        out->idx[0] = (uint32_t)nearest;
        out->w[0] = 1.0;
        ++*fallback;
        return;
    }
    double sum = 0.0;
    for (size_t j = 0; j < out->m; j++)
        sum += out->w[j] = exp(-d2best[j] / (2.0 * b * b));
    for (size_t j = 0; j < out->m; j++)
        out->w[j] /= sum;
}

/* Plain FQI over P parameters: group[n] the parameter of each transition, succ[n * A] the
 * weights of each successor and action (unused for terminal transitions), gamma 0.95,
 * tolerance 1e-6, from theta = 0. An action no transition took is ignored in the max.
 * Returns the iterations; theta[P] gets the result (unhit parameters 0). */
static size_t ref_fqi(const dfq_fqi_transitions *set, const uint32_t *group,
                      const ref_weights *succ, size_t P, double *theta)
{
    const size_t n = set->count;
    double *sum = calloc(P, sizeof *sum), *target = calloc(n, sizeof *target);
    size_t *count = calloc(P, sizeof *count);
    ck_assert(sum && target && count);
    int informed[ACTIONS] = {0};
    for (size_t t = 0; t < n; t++)
        informed[set->action[t]] = 1;
    memset(theta, 0, P * sizeof *theta);
    size_t it = 0;
    for (double change = INFINITY; change > 1e-6 && it < 1000; it++) {
        for (size_t t = 0; t < n; t++) {
            double best = -INFINITY;
            for (size_t a = 0; a < ACTIONS && !(set->flags[t] & DFQ_FQI_TERMINAL); a++) {
                const ref_weights *w = &succ[t * ACTIONS + a];
                double q = 0.0;
                for (size_t j = 0; j < w->m; j++)
                    q += w->w[j] * theta[w->idx[j]];
                if (informed[a] && q > best)
                    best = q;
            }
            target[t] = set->reward[t] + (best > -INFINITY ? 0.95 * best : 0.0);
        }
        memset(sum, 0, P * sizeof *sum);
        memset(count, 0, P * sizeof *count);
        for (size_t t = 0; t < n; t++) {
            sum[group[t]] += target[t];
            count[group[t]]++;
        }
        change = 0.0;
        for (size_t p = 0; p < P; p++)
            if (count[p]) {
                change = fmax(change, fabs(sum[p] / (double)count[p] - theta[p]));
                theta[p] = sum[p] / (double)count[p];
            }
    }
    free(sum);
    free(target);
    free(count);
    return it;
}

/* Solves q on set and compares its parameters with the reference's (group[n] in
 * 0..params - 1, succ). */
static void assert_matches_reference(dfq_approx *q, const dfq_fqi_transitions *set,
                                     const uint32_t *group, const ref_weights *succ)
{
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, &st), DFQ_OK);
    const size_t P = dfq_approx_params(q); /* a kernel averager has them once bound */
    double *theta = malloc(P * sizeof *theta);
    ck_assert_ptr_nonnull(theta);
    size_t it = ref_fqi(set, group, succ, P, theta);
    ck_assert_uint_gt(it, 10);
    ck_assert_uint_eq(st.iterations, it);
    size_t nonzero = 0;
    for (size_t p = 0; p < P; p++) {
        ck_assert_msg(fabs(dfq_approx_theta(q)[p] - theta[p]) <= 1e-9,
                      "parameter %zu: FQI %.17g, reference %.17g", p, dfq_approx_theta(q)[p],
                      theta[p]);
        nonzero += theta[p] != 0.0;
    }
    ck_assert_uint_gt(nonzero, 20);
    free(theta);
}

/* A piecewise-constant approximator's geometry for the reference: a regular grid
 * (cells[4] over [lo, hi)) or the Voronoi cells of centres[k][4]. */
typedef struct ref_geometry {
    size_t cells[4];
    float lo[4], hi[4];
    const float *centres;
    size_t k;
} ref_geometry;

static size_t ref_region(const ref_geometry *g, const float *z)
{
    return g->centres ? ref_nearest(g->centres, g->k, z) : ref_cell(g->cells, g->lo, g->hi, z);
}

/* q (a grid or irregular grid with geometry g) under DFQ_UNHIT_ZERO against the plain loop:
 * every transition averaged into (its start's region, its action), every successor read
 * from (its region, a') with weight 1. */
static void assert_piecewise_matches(dfq_approx *q, const dfq_fqi_transitions *set,
                                     const ref_geometry *g)
{
    ck_assert_int_eq(dfq_approx_set_unhit(q, DFQ_UNHIT_ZERO), DFQ_OK);
    uint32_t *group = malloc(set->count * sizeof *group);
    ref_weights *succ = calloc(set->count * ACTIONS, sizeof *succ);
    ck_assert(group && succ);
    for (size_t t = 0; t < set->count; t++) {
        group[t] = (uint32_t)(ref_region(g, set->z + 4 * t) * ACTIONS + set->action[t]);
        size_t region = ref_region(g, set->z_next + 4 * t);
        for (size_t a = 0; a < ACTIONS; a++)
            succ[t * ACTIONS + a] = (ref_weights){1, {(uint32_t)(region * ACTIONS + a)}, {1.0}};
    }
    assert_matches_reference(q, set, group, succ);
    free(group);
    free(succ);
}

START_TEST(grids_4d_match_the_plain_loop)
{
    dfq_fqi_transitions *set = NULL;
    make_sets(2000, 11, 1, &set, NULL);
    /* a regular grid of 6 x 5 x 4 x 3 cells over the data's box */
    ref_geometry grid = {.cells = {6, 5, 4, 3}};
    ck_assert_int_eq(dfq_fqi_transitions_bounds(set, grid.lo, grid.hi), DFQ_OK);
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q, 4, ACTIONS, grid.cells, grid.lo, grid.hi), DFQ_OK);
    assert_piecewise_matches(q, set, &grid);
    dfq_approx_destroy(q);
    /* 40 centres: every 50th start feature (some coincide: ties go to the lowest index) */
    float centres[40 * 4];
    for (size_t k = 0; k < 40; k++)
        memcpy(centres + 4 * k, set->z + 4 * (50 * k), 4 * sizeof *centres);
    ref_geometry voronoi = {.centres = centres, .k = 40};
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 4, ACTIONS, 40, centres), DFQ_OK);
    assert_piecewise_matches(q, set, &voronoi);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(kernel_4d_matches_the_plain_loop)
{
    dfq_fqi_transitions *set = NULL;
    make_sets(1200, 13, 1, &set, NULL);
    const double b = 0.03;
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 4, ACTIONS, b, 3.0, KERNEL_M), DFQ_OK);
    uint32_t *group = malloc(set->count * sizeof *group);
    ref_weights *succ = calloc(set->count * ACTIONS, sizeof *succ);
    ck_assert(group && succ);
    size_t fallback = 0, full = 0;
    for (size_t t = 0; t < set->count; t++) {
        group[t] = (uint32_t)t; /* every support point has its own parameter */
        for (size_t a = 0; a < ACTIONS; a++) {
            ref_kernel(set, b, set->z_next + 4 * t, a, &succ[t * ACTIONS + a], &fallback);
            full += succ[t * ACTIONS + a].m == KERNEL_M;
        }
    }
    /* both branches of the definition occur: no neighbour in range, and more than KERNEL_M */
    ck_assert_uint_gt(fallback, 50);
    ck_assert_uint_gt(full, 50);
    assert_matches_reference(q, set, group, succ);
    free(group);
    free(succ);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("fqi_4d");
    TCase *tc = tcase_create("embedding");
    tcase_add_test(tc, grid_with_one_velocity_cell_is_the_2d_grid);
    tcase_add_test(tc, irregular_and_kernel_with_constant_velocity_are_2d);
    suite_add_tcase(s, tc);
    tc = tcase_create("reference");
    tcase_add_test(tc, grids_4d_match_the_plain_loop);
    tcase_add_test(tc, kernel_4d_matches_the_plain_loop);
    suite_add_tcase(s, tc);
    return s;
}
