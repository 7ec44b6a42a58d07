/* test_fqi.c: Fitted Q-Iteration, Q-value transfer and the policies, on transitions of the
 * grid world made with dfq_world_step. References: the optimal step table of docs/world.md
 * section 2 (typed in below, independent of dfq_world_optimal_steps), closed forms, and
 * tests/reference/fqi_reference.py (FQI written from the definitions in Python; its output
 * is tests/reference/fqi_reference.txt, the numbers below are copied from it).
 *
 * Data set D1 (as in the Python script): for every free non-goal cell, the 9 offsets
 * {0.2, 0.5, 0.8}^2 inside it and all 4 actions, one move each: 1080 transitions covering
 * every (cell, action). Features are the true state (x, y) or a warp of it. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kmeans.h"
#include "dfq_world.h"


/* docs/world.md: optimal steps, indexed [row][col]; -1 wall, 0 goal. */
static const int spec_steps[6][6] = {
    {10, 9, -1, 1, 0, 1}, {-1, 8, -1, 2, 1, 2}, {8, 7, -1, 3, 2, 3},
    {7, 6, 5, 4, 3, 4},   {8, 7, 6, 5, 4, 5},   {-1, 8, 7, 6, 5, 6},
};

typedef void (*feature_fn)(double x, double y, float *z);

static void identity(double x, double y, float *z)
{
    z[0] = (float)x;
    z[1] = (float)y;
}

/* The same warp as fqi_reference.py: a sheared, bent stand-in for a learned encoder. */
static void warp(double x, double y, float *z)
{
    z[0] = (float)((x + 0.35 * y + 0.04 * x * y) / 9.0);
    z[1] = (float)((y - 0.25 * x + 0.03 * x * x) / 7.0);
}

/* Mirror and scale: the same partition into cells, in another coordinate system. */
static void mirror(double x, double y, float *z)
{
    z[0] = (float)(1.0 - y / 6.0);
    z[1] = (float)(x / 6.0);
}

static const double d1_offsets[3] = {0.2, 0.5, 0.8};

/* D1 with features f and in-cell offsets off[3]; skip_goal drops the transitions that enter
 * the goal. */
static dfq_fqi_transitions *make_set(feature_fn f, const double *off, int skip_goal)
{
    dfq_fqi_transitions *set = NULL;
    ck_assert_int_eq(dfq_fqi_transitions_create(&set, 2, 64), DFQ_OK);
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            if (!dfq_world_cell_is_free(col, row) || dfq_world_cell_is_goal(col, row))
                continue;
            for (int oy = 0; oy < 3; oy++)
                for (int ox = 0; ox < 3; ox++)
                    for (int a = 0; a < 4; a++) {
                        dfq_state s = {col + off[ox], row + off[oy]};
                        double r;
                        int term;
                        dfq_state n = dfq_world_step(s, a, &r, &term);
                        if (skip_goal && term)
                            continue;
                        float z[2], zn[2];
                        f(s.x, s.y, z);
                        f(n.x, n.y, zn);
                        ck_assert_int_eq(dfq_fqi_transitions_add(set, z, a, r, zn,
                                                                 term ? DFQ_FQI_TERMINAL : 0),
                                         DFQ_OK);
                    }
        }
    return set;
}

static dfq_fqi_transitions *make_d1(feature_fn f, int skip_goal)
{
    return make_set(f, d1_offsets, skip_goal);
}

static dfq_approx *grid_over(size_t cells, float lo0, float lo1, float hi0, float hi1)
{
    size_t c[2] = {cells, cells};
    float lo[2] = {lo0, lo1}, hi[2] = {hi0, hi1};
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, c, lo, hi), DFQ_OK);
    return q;
}

static dfq_fqi_config config(double gamma, double tol, size_t cap)
{
    dfq_fqi_config cfg;
    dfq_fqi_config_default(&cfg);
    cfg.gamma = gamma;
    cfg.tolerance = tol;
    cfg.max_iterations = cap;
    return cfg;
}

/* Greedy rollouts from the 30 evaluation starts with features f, at most 20 steps each.
 * steps[30] gets the steps taken (20 and reached = 0 when the goal was not reached);
 * returns the number of starts from which the goal was reached in the optimal number. */
static int rollouts(const dfq_approx *q, feature_fn f, int *steps, int *total)
{
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    int optimal = 0;
    *total = 0;
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++) {
        dfq_state s = starts[k];
        int col, row, term = 0, n = 0;
        dfq_world_cell_of(s, &col, &row);
        while (!term && n < DFQ_WORLD_MAX_STEPS) {
            float z[2];
            f(s.x, s.y, z);
            int a = dfq_fqi_greedy(q, z, NULL);
            ck_assert_int_ge(a, 0);
            double r;
            s = dfq_world_step(s, a, &r, &term);
            n++;
        }
        steps[k] = n;
        *total += n;
        if (term && n == spec_steps[row][col])
            optimal++;
    }
    return optimal;
}

static void values_at_starts(const dfq_approx *q, feature_fn f, double *v, int *act)
{
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++) {
        float z[2];
        f(starts[k].x, starts[k].y, z);
        int a = dfq_fqi_greedy(q, z, &v[k]);
        ck_assert_int_ge(a, 0);
        if (act)
            act[k] = a;
    }
}

static void assert_values(const double *got, const double *want, double tol, const char *what)
{
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++)
        ck_assert_msg(fabs(got[k] - want[k]) <= tol, "%s: start %d: got %.17g want %.17g", what,
                      k, got[k], want[k]);
}

/* ---- the 6 x 6 grid aligned with the cells ---- */

START_TEST(grid6_reproduces_the_optimal_values)
{
    dfq_fqi_transitions *set = make_d1(identity, 0);
    ck_assert_uint_eq(set->count, 1080);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    dfq_fqi_config cfg = config(1.0, 1e-9, 1000);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, &st), DFQ_OK);
    /* Q values reach -11 (bumping into a wall from the 10-step cell): 11 changing steps and
     * one that changes nothing; the Python reference agrees. */
    ck_assert_uint_eq(st.iterations, 12);
    ck_assert(st.converged);
    ck_assert_double_eq(st.residual, 0.0);
    ck_assert_uint_eq(st.params_hit, 120);
    /* Every point of every free non-goal cell has V = -(optimal steps), exactly. */
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            if (spec_steps[row][col] <= 0)
                continue;
            ck_assert_int_eq(dfq_world_optimal_steps(col, row), spec_steps[row][col]);
            for (double o = 0.05; o < 1.0; o += 0.3) {
                float z[2] = {(float)(col + o), (float)(row + 0.95 - o)};
                double v;
                ck_assert_int_ge(dfq_fqi_greedy(q, z, &v), 0);
                ck_assert_msg(v == -spec_steps[row][col], "cell (%d,%d): V = %g, want %d", col,
                              row, v, -spec_steps[row][col]);
            }
        }
    /* The greedy policy reaches the goal from all 30 starts in the optimal number of steps:
     * 153 steps in all, mean reward -5.1. */
    int steps[30], total;
    ck_assert_int_eq(rollouts(q, identity, steps, &total), 30);
    ck_assert_int_eq(total, 153);
    ck_assert_double_eq_tol(-(double)total / 30.0, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, 1e-12);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(grid6_default_discount)
{
    dfq_fqi_transitions *set = make_d1(identity, 0);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 12); /* fqi_reference.txt */
    double v[30];
    values_at_starts(q, identity, v, NULL);
    dfq_state starts[30];
    dfq_world_eval_starts(starts);
    for (int k = 0; k < 30; k++) { /* closed form: -(1 - gamma^n) / (1 - gamma) */
        int col, row;
        dfq_world_cell_of(starts[k], &col, &row);
        double want = -(1.0 - pow(0.95, spec_steps[row][col])) / 0.05;
        ck_assert_msg(fabs(v[k] - want) < 1e-12, "start %d: %.17g vs %.17g", k, v[k], want);
    }
    static const double ref[30] = {
        -8.02526121523242,   -7.395011805507813,  -1.0, -1.0, -6.73159137421875,
        -1.9499999999999997, -1.0, -1.9499999999999997, -6.73159137421875, -6.033254078124998,
        -2.8524999999999996, -1.9499999999999997, -2.8524999999999996, -6.033254078124998,
        -5.298162187499998,  -4.5243812499999985, -3.709875, -2.8524999999999996, -3.709875,
        -6.73159137421875,   -6.033254078124998,  -5.298162187499998, -4.5243812499999985,
        -3.709875,           -4.5243812499999985, -6.73159137421875, -6.033254078124998,
        -5.298162187499998,  -4.5243812499999985, -5.298162187499998};
    assert_values(v, ref, 1e-12, "gamma 0.95");
    int steps[30], total;
    ck_assert_int_eq(rollouts(q, identity, steps, &total), 30);
    ck_assert_int_eq(total, 153);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(gamma_one_without_a_goal_is_reported_not_hung)
{
    /* No transition reaches the goal: every value falls by 1 per iteration under gamma = 1. */
    dfq_fqi_transitions *set = make_d1(identity, 1);
    ck_assert_uint_eq(set->count, 1080 - 3 * 9); /* (3,0) E, (5,0) W, (4,1) S */
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    dfq_fqi_config cfg = config(1.0, 1e-6, 50);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, &st), DFQ_ERR_NOT_CONVERGED);
    ck_assert_uint_eq(st.iterations, 50);
    ck_assert(!st.converged);
    ck_assert_double_eq(st.residual, 1.0);
    double v[30];
    values_at_starts(q, identity, v, NULL);
    for (int k = 0; k < 30; k++)
        ck_assert_double_eq(v[k], -50.0);
    /* The default gamma = 0.95 converges to -1 / (1 - gamma) = -20: the change of step i is
     * 0.95^(i-1), first <= 1e-6 at i = 271. */
    cfg = config(0.95, 1e-6, 1000);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 271);
    values_at_starts(q, identity, v, NULL);
    for (int k = 0; k < 30; k++)
        ck_assert_double_eq_tol(v[k], -20.0, 2e-5);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

/* Two cells of a 1-D grid over [0, 2), two actions: cell 0 --a0, -1--> cell 1, and in cell 1
 * a1 stays in cell 1 (-1). (cell 1, a0) and (cell 0, a1) have no data. Values by hand, gamma
 * 0.9. DFQ_UNHIT_ZERO: Q(1, a0) = 0, so V(1) = 0, Q(1, a1) = -1 + 0.9 * 0 = -1 and
 * Q(0, a0) = -1 + 0.9 V(1) = -1. DFQ_UNHIT_NEAREST: Q(1, a0) = Q(0, a0) = x and
 * Q(0, a1) = Q(1, a1) = y with x = y = -1 + 0.9 max(x, y), so both are -1 / 0.1 = -10. */
START_TEST(unhit_rules_by_hand)
{
    ck_assert_int_eq(dfq_approx_unhit_parse("Zero"), -1);
    ck_assert_int_eq(dfq_approx_unhit_parse(NULL), -1);
    static const float z[] = {0.5f, 1.5f}, zn[] = {1.5f, 1.5f};
    static const int act[] = {0, 1};
    static const dfq_approx_unhit rules[] = {DFQ_UNHIT_ZERO, DFQ_UNHIT_NEAREST};
    static const double want[2][4] = {{-1.0, 0.0, 0.0, -1.0}, {-10.0, -10.0, -10.0, -10.0}};
    for (int k = 0; k < 2; k++) {
        dfq_fqi_transitions *set = NULL;
        ck_assert_int_eq(dfq_fqi_transitions_create(&set, 1, 2), DFQ_OK);
        for (int t = 0; t < 2; t++)
            ck_assert_int_eq(dfq_fqi_transitions_add(set, z + t, act[t], -1.0, zn + t, 0), DFQ_OK);
        size_t cells[1] = {2};
        float lo[1] = {0.0f}, hi[1] = {2.0f};
        dfq_approx *q = NULL;
        ck_assert_int_eq(dfq_approx_create_grid(&q, 1, 2, cells, lo, hi), DFQ_OK);
        ck_assert_int_eq(dfq_approx_get_unhit(q), DFQ_UNHIT_NEAREST); /* a new approximator's */
        ck_assert_int_eq(dfq_approx_set_unhit(q, rules[k]), DFQ_OK);
        dfq_fqi_config cfg = config(0.9, 1e-12, 2000);
        ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_OK);
        for (int c = 0; c < 2; c++) {
            double qv[2];
            uint8_t inf[2];
            float zc = 0.5f + (float)c;
            ck_assert_int_eq(dfq_approx_eval(q, &zc, qv, inf), 2);
            for (int a = 0; a < 2; a++)
                ck_assert_double_eq_tol(qv[a], want[k][2 * c + a], 1e-9);
        }
        /* The rule travels with the bytes. */
        size_t size = dfq_approx_serialized_size(q);
        unsigned char *buf = dfq_alloc(size);
        ck_assert_int_eq(dfq_approx_serialize(q, buf, size, NULL), DFQ_OK);
        dfq_approx *r = NULL;
        ck_assert_int_eq(dfq_approx_deserialize(&r, buf, size, NULL), DFQ_OK);
        ck_assert_int_eq(dfq_approx_get_unhit(r), rules[k]);
        float z1 = 1.5f;
        double qv[2];
        ck_assert_int_eq(dfq_approx_eval(r, &z1, qv, NULL), 2);
        ck_assert_double_eq_tol(qv[0], want[k][2], 1e-9);
        ck_assert_int_eq(dfq_approx_set_unhit(r, (dfq_approx_unhit)2), DFQ_ERR_INVALID);
        ck_assert_int_eq(dfq_approx_unhit_parse(k ? "nearest" : "zero"), rules[k]);
        dfq_approx_destroy(r);
        dfq_free(buf);
        dfq_approx_destroy(q);
        dfq_fqi_transitions_destroy(set);
    }
}
END_TEST

START_TEST(timeouts_bootstrap_terminals_do_not)
{
    /* Flag every transition out of cell (1,0) (9 steps from the goal) as a timeout, as if
     * each were the 20th step of an episode. FQI must still bootstrap through them. */
    dfq_fqi_transitions *set = make_d1(identity, 0);
    size_t flagged = 0;
    for (size_t t = 0; t < set->count; t++)
        if ((int)set->z[2 * t] == 1 && (int)set->z[2 * t + 1] == 0) {
            set->flags[t] |= DFQ_FQI_TIMEOUT;
            flagged++;
        }
    ck_assert_uint_eq(flagged, 36);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    dfq_fqi_config cfg = config(1.0, 1e-9, 1000);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_OK);
    float z10[2] = {1.5f, 0.5f}, z00[2] = {0.5f, 0.5f};
    double v10, v00;
    dfq_fqi_greedy(q, z10, &v10);
    dfq_fqi_greedy(q, z00, &v00);
    ck_assert_double_eq(v10, -9.0);
    ck_assert_double_eq(v00, -10.0);
    /* Treating the same transitions as terminal would make (1,0) look one step from a goal. */
    for (size_t t = 0; t < set->count; t++)
        if (set->flags[t] & DFQ_FQI_TIMEOUT)
            set->flags[t] = DFQ_FQI_TERMINAL;
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_OK);
    dfq_fqi_greedy(q, z10, &v10);
    dfq_fqi_greedy(q, z00, &v00);
    ck_assert_double_eq(v10, -1.0);
    ck_assert_double_eq(v00, -2.0);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

/* ---- the irregular grid and the kernel averager on the same data ---- */

static dfq_approx *kmeans_grid(const dfq_fqi_transitions *set, size_t k, uint64_t seed)
{
    float centres[2 * 64];
    ck_assert_uint_le(k, 64);
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, k);
    ck_assert_int_eq(dfq_kmeans(set->z, set->count, 2, &kc, &rng, centres, NULL), DFQ_OK);
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 2, 4, k, centres), DFQ_OK);
    return q;
}

START_TEST(irregular_grid_on_d1)
{
    /* D1's 270 distinct positions form an almost uniform lattice (spacing 0.3 inside a cell,
     * 0.4 across a border), so k-means cells do not follow the maze's cells exactly. With
     * 30 centres the greedy policy is still optimal from all 30 starts, for every seed
     * tried. With 12 centres cells merge across walls and the policy fails from some. */
    dfq_fqi_transitions *set = make_d1(identity, 0);
    for (uint64_t seed = 1; seed <= 5; seed++) {
        dfq_approx *q = kmeans_grid(set, 30, seed);
        dfq_fqi_stats st;
        ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, &st), DFQ_OK);
        ck_assert(st.converged);
        ck_assert_uint_lt(st.iterations, 100);
        int steps[30], total;
        ck_assert_int_eq(rollouts(q, identity, steps, &total), 30);
        ck_assert_int_eq(total, 153);
        dfq_approx_destroy(q);
    }
    dfq_approx *q = kmeans_grid(set, 12, 1);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, &st), DFQ_OK);
    int steps[30], total;
    ck_assert_int_lt(rollouts(q, identity, steps, &total), 30);
    ck_assert_int_gt(total, 153);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(irregular_grid_finds_separated_cells)
{
    /* Offsets {0.4, 0.5, 0.6}: 30 tight clusters 0.8 apart. k-means with 30 centres puts
     * one centre at the middle of each free non-goal cell, and FQI on its Voronoi cells
     * gives the exact optimal values under gamma = 1. */
    static const double tight[3] = {0.4, 0.5, 0.6};
    dfq_fqi_transitions *set = make_set(identity, tight, 0);
    float centres[30 * 2];
    dfq_rng rng;
    dfq_rng_seed(&rng, 1);
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, 30);
    double sse;
    ck_assert_int_eq(dfq_kmeans(set->z, set->count, 2, &kc, &rng, centres, &sse), DFQ_OK);
    /* 30 cells x 4 actions x (4 offsets at distance^2 0.01, 4 at 0.02): 30 * 4 * 0.12. */
    ck_assert_double_eq_tol(sse, 14.4, 1e-4);
    int seen[6][6] = {{0}};
    for (int c = 0; c < 30; c++) {
        int col = (int)floorf(centres[2 * c]), row = (int)floorf(centres[2 * c + 1]);
        ck_assert_msg(spec_steps[row][col] > 0, "centre %d in cell (%d,%d)", c, col, row);
        ck_assert_int_eq(seen[row][col]++, 0);
        ck_assert_float_eq_tol(centres[2 * c], col + 0.5f, 1e-5f);
        ck_assert_float_eq_tol(centres[2 * c + 1], row + 0.5f, 1e-5f);
    }
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 2, 4, 30, centres), DFQ_OK);
    dfq_fqi_config cfg = config(1.0, 1e-9, 1000);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 12);
    double v[30];
    values_at_starts(q, identity, v, NULL);
    dfq_state starts[30];
    dfq_world_eval_starts(starts);
    for (int k = 0; k < 30; k++) {
        int col, row;
        dfq_world_cell_of(starts[k], &col, &row);
        ck_assert_double_eq(v[k], -spec_steps[row][col]);
    }
    int steps[30], total;
    ck_assert_int_eq(rollouts(q, identity, steps, &total), 30);
    ck_assert_int_eq(total, 153);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(kernel_averager_matches_reference)
{
    dfq_fqi_transitions *set = make_d1(identity, 0);
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, 0.3, 3.0, 16), DFQ_OK);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 24); /* fqi_reference.txt */
    ck_assert_uint_eq(dfq_approx_params(q), 1080);
    static const double ref[30] = {
        -8.367636680601914,  -7.724426069594644,  -1.0322163554003005, -1.0322163543206229,
        -7.052577173436289,  -2.020264444710907,  -1.0709713230082414, -2.0202696426699327,
        -6.9869269370311935, -6.305302484564242,  -2.8819428648490595, -2.1811782881022563,
        -2.8807295417237175, -6.265210389405426,  -5.443588621384045,  -4.611224233366157,
        -3.7351582970918047, -3.142067004847766,  -3.7081936740777923, -6.764124740889791,
        -6.104295401437331,  -5.3684460252532045, -4.5881835025732824, -4.0377880964269774,
        -4.487710297425182,  -6.712283715109612,  -6.0610629372550155, -5.340168921427419,
        -4.8562390674014075, -5.212162062491087};
    static const int ref_act[30] = {2, 0, 2, 3, 0, 1, 1, 1, 0, 0, 1, 1, 1, 2, 2,
                                    2, 1, 1, 1, 2, 2, 2, 1, 1, 1, 2, 2, 1, 1, 1};
    double v[30];
    int act[30];
    values_at_starts(q, identity, v, act);
    assert_values(v, ref, 1e-9, "kernel");
    for (int k = 0; k < 30; k++)
        ck_assert_int_eq(act[k], ref_act[k]);
    /* Its greedy policy: smoothing across cell borders blurs the values, but the greedy
     * policy still reaches the goal optimally from all 30 starts. */
    int steps[30], total;
    ck_assert_int_eq(rollouts(q, identity, steps, &total), 30);
    ck_assert_int_eq(total, 153);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

/* ---- transfer ---- */

/* Old Q: the 6 x 6 grid on (x, y), solved with gamma 0.95. */
static dfq_approx *solved_grid6(dfq_fqi_transitions **old_set)
{
    *old_set = make_d1(identity, 0);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    ck_assert_int_eq(dfq_fqi_solve(q, *old_set, NULL, NULL), DFQ_OK);
    return q;
}

START_TEST(transfer_into_the_same_partition_is_already_converged)
{
    dfq_fqi_transitions *old_set;
    dfq_approx *q_old = solved_grid6(&old_set);
    dfq_fqi_transitions *set = make_d1(mirror, 0);
    dfq_approx *q = grid_over(6, 0, 0, 1, 1);
    dfq_fqi *f = NULL;
    ck_assert_int_eq(dfq_fqi_create(&f, q, set), DFQ_OK);
    dfq_fqi_config cfg = config(0.95, 1e-6, 1000);
    dfq_fqi_stats st;
    ck_assert_int_eq(dfq_fqi_iterate(f, &cfg, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 12);
    double vz[30], vt[30];
    values_at_starts(q, mirror, vz, NULL);
    ck_assert_int_eq(dfq_fqi_transfer(f, q_old, old_set, 0.95), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_iterate(f, &cfg, &st), DFQ_OK);
    ck_assert_uint_eq(st.iterations, 1); /* one DP step from the fixed point is the fixed point */
    values_at_starts(q, mirror, vt, NULL);
    assert_values(vt, vz, 1e-12, "mirror transfer");
    dfq_fqi_destroy(f);
    dfq_approx_destroy(q);
    dfq_approx_destroy(q_old);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old_set);
}
END_TEST

START_TEST(transfer_needs_fewer_iterations)
{
    /* New feature space: the warp, with an 8 x 8 and a 12 x 12 grid over its bounding box,
     * cells no longer aligned with the maze. Iteration counts and values from
     * fqi_reference.txt: 24 from zero vs 18 from transfer (8 x 8), 21 vs 15 (12 x 12). */
    static const size_t grids[2] = {8, 12}, from_zero[2] = {24, 21}, from_transfer[2] = {18, 15};
    static const double ref8[30] = {
        -8.471556729339802,  -7.561416591323085,  -1.0, -1.0, -6.78102889016168, -1.95, -1.0,
        -1.95,               -6.324227803537098,  -5.92600407862734, -2.648577976190476,
        -2.648577976190476,  -2.646930555555556,  -6.015778003294621, -4.901770846974206,
        -4.245326101190476,  -3.416132738095238,  -3.257642516534392, -3.5389953993055556,
        -6.6479895340998745, -6.183496184037075,  -4.867635720193452, -4.507903999503967,
        -4.144948960868606,  -4.362045629340278,  -6.298827351287672, -5.771385607452604,
        -5.368890257989131,  -5.132150926874579,  -5.306246211486408};
    static const double ref12[30] = {
        -8.073362260188658, -7.489494831113,     -1.0, -1.0, -6.611564651452636, -1.95, -1.0,
        -1.95,              -6.600653131201171,  -5.837995294677734, -2.626875, -2.085375,
        -2.6832812500000003, -5.837995294677734, -5.273981533203125, -4.3207546875,
        -3.6241375,         -2.98110625,         -3.5812687500000004, -6.67112177090705,
        -5.796928483463541, -5.182095046874999,  -4.351298671875, -4.01531484375, -4.4266405,
        -6.69326226645823,  -6.016918702777777,  -5.334433168945312, -4.816161145182292,
        -5.205308475};
    dfq_fqi_transitions *old_set;
    dfq_approx *q_old = solved_grid6(&old_set);
    dfq_fqi_transitions *set = make_d1(warp, 0);
    float lo[2], hi[2];
    ck_assert_int_eq(dfq_fqi_transitions_bounds(set, lo, hi), DFQ_OK);
    ck_assert_float_eq(lo[0], 0.030177777633070946f);
    ck_assert_float_eq(lo[1], -0.04582856968045235f);
    ck_assert_float_eq(hi[0], 1.019511103630066f);
    ck_assert_float_eq(hi[1], 0.7918857336044312f);
    for (int g = 0; g < 2; g++) {
        dfq_approx *q = grid_over(grids[g], lo[0], lo[1], hi[0], hi[1]);
        dfq_fqi *f = NULL;
        ck_assert_int_eq(dfq_fqi_create(&f, q, set), DFQ_OK);
        dfq_fqi_config cfg = config(0.95, 1e-6, 1000);
        dfq_fqi_stats st;
        ck_assert_int_eq(dfq_fqi_iterate(f, &cfg, &st), DFQ_OK);
        size_t zero_iterations = st.iterations;
        double vz[30], vt[30];
        values_at_starts(q, warp, vz, NULL);
        assert_values(vz, g == 0 ? ref8 : ref12, 1e-9, "warp from zero");
        ck_assert_int_eq(dfq_fqi_transfer(f, q_old, old_set, 0.95), DFQ_OK);
        ck_assert_int_eq(dfq_fqi_iterate(f, &cfg, &st), DFQ_OK);
        ck_assert_uint_eq(zero_iterations, from_zero[g]);
        ck_assert_uint_eq(st.iterations, from_transfer[g]);
        ck_assert_uint_lt(st.iterations, zero_iterations);
        values_at_starts(q, warp, vt, NULL);
        /* Same fixed point, up to the stopping tolerance eps * gamma / (1 - gamma). */
        assert_values(vt, vz, 2e-5, "warp transfer vs zero");
        dfq_fqi_destroy(f);
        dfq_approx_destroy(q);
    }
    dfq_approx_destroy(q_old);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old_set);
}
END_TEST

START_TEST(transfer_checks_its_inputs)
{
    dfq_fqi_transitions *old_set;
    dfq_approx *q_old = solved_grid6(&old_set);
    dfq_fqi_transitions *set = make_d1(mirror, 1); /* fewer transitions */
    dfq_approx *q = grid_over(6, 0, 0, 1, 1);
    dfq_fqi *f = NULL;
    ck_assert_int_eq(dfq_fqi_create(&f, q, set), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_transfer(f, q_old, old_set, 0.95), DFQ_ERR_SIZE);
    ck_assert_int_eq(dfq_fqi_transfer(f, q_old, old_set, 1.5), DFQ_ERR_INVALID);
    dfq_fqi_destroy(f);
    dfq_fqi_transitions_destroy(set);
    set = make_d1(mirror, 0);
    set->action[5] = (uint8_t)((set->action[5] + 1) % 4); /* not the same transitions */
    ck_assert_int_eq(dfq_fqi_create(&f, q, set), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_transfer(f, q_old, old_set, 0.95), DFQ_ERR_INVALID);
    dfq_fqi_destroy(f);
    dfq_approx_destroy(q);
    dfq_approx_destroy(q_old);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old_set);
}
END_TEST

/* ---- policies and value maps ---- */

START_TEST(epsilon_greedy)
{
    dfq_fqi_transitions *set = make_d1(identity, 0);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    float z[2] = {1.5f, 0.5f}; /* greedy: north (the only optimal move) */
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    /* Before any fit nothing is informed: greedy has no answer, epsilon-greedy is the
     * random strategy pi_0. */
    ck_assert_int_eq(dfq_fqi_greedy(q, z, NULL), DFQ_ERR_EMPTY);
    long counts[4] = {0};
    for (int i = 0; i < 40000; i++)
        counts[dfq_fqi_epsilon_greedy(q, z, 0.0, &rng)]++;
    for (int a = 0; a < 4; a++)
        ck_assert_msg(labs(counts[a] - 10000) < 400, "pi_0 action %d: %ld", a, counts[a]);
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_greedy(q, z, NULL), DFQ_ACTION_NORTH);
    for (int i = 0; i < 1000; i++)
        ck_assert_int_eq(dfq_fqi_epsilon_greedy(q, z, 0.0, &rng), DFQ_ACTION_NORTH);
    /* epsilon = 0.3: north with probability 0.7 + 0.3 / 4 = 0.775, others 0.075 each. */
    memset(counts, 0, sizeof counts);
    const int n = 100000;
    for (int i = 0; i < n; i++)
        counts[dfq_fqi_epsilon_greedy(q, z, 0.3, &rng)]++;
    ck_assert_msg(labs(counts[0] - 77500) < 700, "north %ld", counts[0]); /* sd ~ 132 */
    for (int a = 1; a < 4; a++)
        ck_assert_msg(labs(counts[a] - 7500) < 450, "action %d: %ld", a, counts[a]);
    /* The same seed gives the same actions. */
    dfq_rng r1, r2;
    dfq_rng_seed(&r1, 9);
    dfq_rng_seed(&r2, 9);
    for (int i = 0; i < 100; i++)
        ck_assert_int_eq(dfq_fqi_epsilon_greedy(q, z, 0.5, &r1),
                         dfq_fqi_epsilon_greedy(q, z, 0.5, &r2));
    ck_assert_int_eq(dfq_fqi_epsilon_greedy(q, z, 1.5, &rng), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_fqi_epsilon_greedy(q, z, NAN, &rng), DFQ_ERR_INVALID);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

START_TEST(value_map_over_the_maze)
{
    dfq_fqi_transitions *set = make_d1(identity, 0);
    dfq_approx *q = grid_over(6, 0, 0, 6, 6);
    dfq_fqi_config cfg = config(1.0, 1e-9, 1000);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_OK);
    /* A 12 x 12 raster over the world: point (kx, ky) at ((kx + 0.5) / 2, (ky + 0.5) / 2). */
    float lo[2] = {0, 0}, hi[2] = {6, 6};
    size_t n[2] = {12, 12};
    double values[144];
    int actions[144];
    size_t support[144];
    ck_assert_int_eq(dfq_fqi_value_map(q, lo, hi, n, values, actions, support), DFQ_OK);
    for (int ky = 0; ky < 12; ky++)
        for (int kx = 0; kx < 12; kx++) {
            int p = ky * 12 + kx, col = kx / 2, row = ky / 2, s = spec_steps[row][col];
            if (s > 0) {
                ck_assert_double_eq(values[p], -s);
                ck_assert_uint_eq(support[p], 36); /* 9 offsets x 4 actions */
                float z[2] = {(kx + 0.5f) / 2, (ky + 0.5f) / 2};
                ck_assert_int_eq(actions[p], dfq_fqi_greedy(q, z, NULL));
            } else {
                ck_assert_uint_eq(support[p], 0); /* walls and the goal: never hit (black) */
            }
        }
    /* The wall cell (2, 0) lies between (1, 0) (9 steps) and (3, 0) (1 step), both one grid
     * step away; the tie goes to the lower cell index, so the wall shows (1, 0)'s value. */
    ck_assert_double_eq(values[0 * 12 + 4], -9.0);
    /* Errors. */
    size_t bad[2] = {0, 3};
    ck_assert_int_eq(dfq_fqi_value_map(q, lo, hi, bad, values, NULL, NULL), DFQ_ERR_INVALID);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
}
END_TEST

/* ---- the API's edges ---- */

START_TEST(transition_sets)
{
    dfq_fqi_transitions *set = NULL;
    ck_assert_int_eq(dfq_fqi_transitions_create(&set, 0, 1), DFQ_OK);
    ck_assert_uint_eq(set->dim, DFQ_FQI_DEFAULT_DIM);
    float lo[2], hi[2];
    ck_assert_int_eq(dfq_fqi_transitions_bounds(set, lo, hi), DFQ_ERR_EMPTY);
    float z[2] = {0.25f, 1.0f}, zn[2] = {0.75f, 1.0f}, nanz[2] = {NAN, 0};
    ck_assert_int_eq(dfq_fqi_transitions_add(set, z, 1, -1.0, zn, 0), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, z, -1, -1.0, zn, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, z, 255, -1.0, zn, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, z, 1, INFINITY, zn, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, nanz, 1, -1.0, zn, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, z, 1, -1.0, zn, 4), DFQ_ERR_INVALID);
    for (int i = 0; i < 100; i++) /* grows past its capacity of 1 */
        ck_assert_int_eq(dfq_fqi_transitions_add(set, zn, i % 4, -1.0, z, DFQ_FQI_TIMEOUT),
                         DFQ_OK);
    ck_assert_uint_eq(set->count, 101);
    ck_assert_float_eq(set->z[0], 0.25f);
    ck_assert_float_eq(set->z[2 * 100], 0.75f);
    ck_assert_uint_eq(set->flags[100], DFQ_FQI_TIMEOUT);
    ck_assert_int_eq(dfq_fqi_transitions_bounds(set, lo, hi), DFQ_OK);
    ck_assert_float_eq(lo[0], 0.25f);
    ck_assert_float_eq(hi[0], 0.75f);
    ck_assert_float_eq(lo[1], 0.5f); /* all equal: widened by 0.5 each way */
    ck_assert_float_eq(hi[1], 1.5f);
    /* FQI's argument checks. */
    dfq_approx *q = grid_over(4, 0, 0, 1, 2), *q3 = NULL;
    size_t cells3[3] = {2, 2, 2};
    float lo3[3] = {0, 0, 0}, hi3[3] = {1, 1, 1};
    ck_assert_int_eq(dfq_approx_create_grid(&q3, 3, 4, cells3, lo3, hi3), DFQ_OK);
    dfq_fqi *f = NULL;
    ck_assert_int_eq(dfq_fqi_create(&f, q3, set), DFQ_ERR_SIZE);
    ck_assert_ptr_null(f);
    dfq_approx *q2 = NULL; /* 2 actions: action 3 is out of range */
    size_t c2[2] = {2, 2};
    ck_assert_int_eq(dfq_approx_create_grid(&q2, 2, 2, c2, lo, hi), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_create(&f, q2, set), DFQ_ERR_INVALID);
    dfq_fqi_config cfg = config(0.9, 1e-6, 0);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_ERR_INVALID);
    cfg = config(-0.1, 1e-6, 10);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_ERR_INVALID);
    cfg = config(0.9, -1.0, 10);
    ck_assert_int_eq(dfq_fqi_solve(q, set, &cfg, NULL), DFQ_ERR_INVALID);
    dfq_fqi_transitions_clear(set);
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, NULL), DFQ_ERR_EMPTY);
    dfq_approx_destroy(q);
    dfq_approx_destroy(q2);
    dfq_approx_destroy(q3);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(NULL);
    dfq_fqi_destroy(NULL);
}
END_TEST

/* Every allocation of create, transfer and iterate can fail, cleanly, without leaks. */
START_TEST(allocation_failures)
{
    dfq_fqi_transitions *old_set;
    dfq_approx *q_old = solved_grid6(&old_set);
    dfq_fqi_transitions *set = make_d1(warp, 0);
    long base = dfq_alloc_live();
    for (int kind = 0; kind < 2; kind++) {
        int succeeded = 0;
        for (long n = 1; !succeeded; n++) {
            dfq_approx *q = NULL;
            dfq_fqi *f = NULL;
            dfq_alloc_fail_after(n);
            int rc = kind == 0 ? dfq_approx_create_kernel(&q, 2, 4, 0.05, 3.0, 8)
                               : dfq_approx_create_irregular(&q, 2, 4, 3, set->z);
            if (rc == DFQ_OK)
                rc = dfq_fqi_create(&f, q, set);
            if (rc == DFQ_OK)
                rc = dfq_fqi_transfer(f, q_old, old_set, 0.95);
            if (rc == DFQ_OK) {
                dfq_fqi_config cfg = config(0.95, 1e-6, 1000);
                rc = dfq_fqi_iterate(f, &cfg, NULL);
            }
            dfq_alloc_fail_after(0);
            ck_assert_msg(rc == DFQ_OK || rc == DFQ_ERR_NOMEM, "n=%ld rc=%d", n, rc);
            succeeded = rc == DFQ_OK;
            dfq_fqi_destroy(f);
            dfq_approx_destroy(q);
            ck_assert_int_eq(dfq_alloc_live(), base);
            ck_assert_int_lt(n, 1000);
        }
    }
    /* Growing a transition set: a failed add leaves the set as it was. */
    for (long n = 1;; n++) {
        dfq_fqi_transitions *s = NULL;
        float z[2] = {0.5f, 0.25f};
        dfq_alloc_fail_after(n);
        int rc = dfq_fqi_transitions_create(&s, 2, 2);
        size_t added = 0;
        for (int i = 0; rc == DFQ_OK && i < 40; i++) {
            rc = dfq_fqi_transitions_add(s, z, i % 4, -1.0, z, 0);
            added += rc == DFQ_OK;
        }
        dfq_alloc_fail_after(0);
        ck_assert(rc == DFQ_OK || rc == DFQ_ERR_NOMEM);
        if (s) {
            ck_assert_uint_eq(s->count, added);
            for (size_t t = 0; t < s->count; t++)
                ck_assert_uint_eq(s->action[t], t % 4);
        }
        dfq_fqi_transitions_destroy(s);
        ck_assert_int_eq(dfq_alloc_live(), base);
        if (rc == DFQ_OK)
            break;
    }
    dfq_approx_destroy(q_old);
    dfq_fqi_transitions_destroy(set);
    dfq_fqi_transitions_destroy(old_set);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("fqi");
    TCase *tc = tcase_create("grid");
    tcase_add_test(tc, grid6_reproduces_the_optimal_values);
    tcase_add_test(tc, grid6_default_discount);
    tcase_add_test(tc, gamma_one_without_a_goal_is_reported_not_hung);
    tcase_add_test(tc, timeouts_bootstrap_terminals_do_not);
    suite_add_tcase(s, tc);
    tc = tcase_create("averagers");
    tcase_add_test(tc, irregular_grid_on_d1);
    tcase_add_test(tc, irregular_grid_finds_separated_cells);
    tcase_add_test(tc, kernel_averager_matches_reference);
    suite_add_tcase(s, tc);
    tc = tcase_create("transfer");
    tcase_add_test(tc, transfer_into_the_same_partition_is_already_converged);
    tcase_add_test(tc, transfer_needs_fewer_iterations);
    tcase_add_test(tc, transfer_checks_its_inputs);
    tcase_add_test(tc, unhit_rules_by_hand);
    suite_add_tcase(s, tc);
    tc = tcase_create("policy");
    tcase_add_test(tc, epsilon_greedy);
    tcase_add_test(tc, value_map_over_the_maze);
    tcase_add_test(tc, transition_sets);
    tcase_add_test(tc, allocation_failures);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
