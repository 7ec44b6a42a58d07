/* test_approx.c: the averagers of dfq_approx.h. Grid cells and clamping, the fill rule for
 * unhit cells (hand-worked cases), kernel weights against a hand formula and against a
 * brute-force search written here, the byte format (layout, round trips, every corrupted
 * byte and every truncation refused), allocation failures. The irregular grid's regions against a linear scan: test_kdtree.c;
 * k-means: test_kmeans.c. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_rng.h"

static dfq_approx *grid2(size_t nx, size_t ny, float x0, float y0, float x1, float y1,
                         size_t actions)
{
    size_t cells[2] = {nx, ny};
    float lo[2] = {x0, y0}, hi[2] = {x1, y1};
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, actions, cells, lo, hi), DFQ_OK);
    return q;
}

START_TEST(grid_cells_and_clamping)
{
    dfq_approx *q = grid2(4, 3, 0.0f, -1.0f, 4.0f, 2.0f, 2);
    ck_assert_uint_eq(dfq_approx_regions(q), 12);
    ck_assert_uint_eq(dfq_approx_params(q), 24);
    ck_assert_uint_eq(dfq_approx_max_weights(q), 1);
    static const struct {
        float x, y;
        int64_t cell;
    } cases[] = {
        {0.0f, -1.0f, 0},     {0.999f, -0.001f, 0}, {1.0f, -1.0f, 1},  {3.5f, 1.5f, 11},
        {4.0f, 2.0f, 11},     {-7.0f, 0.5f, 4},     {9.0f, -9.0f, 3},  {2.5f, 0.0f, 6},
        {NAN, 1.2f, 8},       {1.5f, INFINITY, 9},  {-INFINITY, -INFINITY, 0},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        float z[2] = {cases[c].x, cases[c].y};
        ck_assert_msg(dfq_approx_region(q, z) == cases[c].cell, "(%g, %g): cell %lld want %lld",
                      z[0], z[1], (long long)dfq_approx_region(q, z), (long long)cases[c].cell);
    }
    /* Before any binding nothing is informed. */
    float z[2] = {1, 1};
    double qv[2];
    uint8_t inf[2];
    uint32_t idx[1];
    double w[1];
    ck_assert_int_eq(dfq_approx_eval(q, z, qv, inf), 0);
    ck_assert_int_eq(inf[0] + inf[1], 0);
    ck_assert_int_eq(dfq_approx_weights(q, z, 0, idx, w), 0);
    ck_assert_int_eq(dfq_approx_weights(q, z, 2, idx, w), DFQ_ERR_INVALID);
    dfq_approx_destroy(q);
}
END_TEST

START_TEST(creation_checks_arguments)
{
    dfq_approx *q = (dfq_approx *)1;
    size_t cells[2] = {2, 2}, zero[2] = {2, 0}, huge[2] = {70000, 70000};
    float lo[2] = {0, 0}, hi[2] = {1, 1}, flat[2] = {1, 0}, inf[2] = {1, INFINITY};
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, zero, lo, hi), DFQ_ERR_INVALID);
    ck_assert_ptr_null(q);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, cells, lo, flat), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, cells, lo, inf), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, huge, lo, hi), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 0, 4, cells, lo, hi), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 0, cells, lo, hi), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 256, cells, lo, hi), DFQ_ERR_INVALID);
    float nanc[2] = {NAN, 0};
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 2, 4, 1, nanc), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 2, 4, 0, lo), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, 0.0, 3.0, 8), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, 0.1, -1.0, 8), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, 0.1, 3.0, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, 0.1, 3.0, 257), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 4, NAN, 3.0, 8), DFQ_ERR_INVALID);
    ck_assert_ptr_null(q);
    dfq_approx_destroy(NULL);
    /* Binding checks actions and features. */
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 2, cells, lo, hi), DFQ_OK);
    float z[4] = {0.1f, 0.1f, NAN, 0.2f};
    uint8_t a[2] = {0, 2}, a_ok[2] = {0, 1};
    uint32_t g[2];
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 1, g), DFQ_OK);
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 2, g), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_approx_bind(q, z, a_ok, 2, g), DFQ_ERR_INVALID);
    /* Fitting a parameter that no transition was bound to is refused. */
    uint32_t unhit = 3 * 2 + 1;
    double t = 1.0;
    ck_assert_int_eq(dfq_approx_fit(q, &unhit, &t, 1), DFQ_ERR_INVALID);
    dfq_approx_destroy(q);
}
END_TEST

/* Binds one transition per entry of (x, action) to a 1-D approximator. */
static void bind_1d(dfq_approx *q, const float *x, const uint8_t *a, size_t n, uint32_t *g)
{
    ck_assert_int_eq(dfq_approx_bind(q, x, a, n, g), DFQ_OK);
}

START_TEST(grid_fill_rule)
{
    /* 1-D, 5 cells over [0, 5), 2 actions. Action 0 hit in cells 0 and 3 (targets 10, 40):
     * cell 1 -> 0 (1 step vs 2), cell 2 -> 3 (1 vs 2), cell 4 -> 3. Action 1 hit only in cell
     * 4 (target 7): every cell reads it. */
    size_t cells[1] = {5};
    float lo[1] = {0}, hi[1] = {5};
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q, 1, 2, cells, lo, hi), DFQ_OK);
    float x[4] = {0.5f, 3.2f, 3.7f, 4.5f};
    uint8_t a[4] = {0, 0, 0, 1};
    uint32_t g[4];
    bind_1d(q, x, a, 4, g);
    ck_assert_uint_eq(g[0], 0);
    ck_assert_uint_eq(g[1], 6);
    ck_assert_uint_eq(g[2], 6);
    ck_assert_uint_eq(g[3], 9);
    ck_assert_uint_eq(dfq_approx_hits(q)[6], 2);
    double targets[4] = {10, 30, 50, 7}; /* cell 3 action 0: mean 40 */
    ck_assert_int_eq(dfq_approx_fit(q, g, targets, 4), DFQ_OK);
    static const double want0[5] = {10, 10, 40, 40, 40};
    for (int c = 0; c < 5; c++) {
        float z[1] = {c + 0.5f};
        double qv[2];
        ck_assert_int_eq(dfq_approx_eval(q, z, qv, NULL), 2);
        ck_assert_double_eq(qv[0], want0[c]);
        ck_assert_double_eq(qv[1], 7.0);
        ck_assert_double_eq(dfq_approx_theta(q)[2 * c], want0[c]); /* filled table */
        uint32_t idx[1];
        double w[1];
        ck_assert_int_eq(dfq_approx_weights(q, z, 0, idx, w), 1);
        ck_assert_uint_eq(idx[0], c <= 1 ? 0 : 6);
        ck_assert_double_eq(w[0], 1.0);
        ck_assert_uint_eq(dfq_approx_support(q, z), c == 0 ? 1 : c == 3 ? 2 : c == 4 ? 1 : 0);
    }
    /* Tie: action 0 hit in cells 0 and 2 only: cell 1 is one step from both -> cell 0. */
    float x2[2] = {0.5f, 2.5f};
    uint8_t a2[2] = {0, 0};
    bind_1d(q, x2, a2, 2, g);
    double t2[2] = {-1, -3};
    ck_assert_int_eq(dfq_approx_fit(q, g, t2, 2), DFQ_OK);
    float z1[1] = {1.5f};
    double qv[2];
    uint8_t inf[2];
    ck_assert_int_eq(dfq_approx_eval(q, z1, qv, inf), 1);
    ck_assert_double_eq(qv[0], -1.0);
    ck_assert_int_eq(inf[1], 0); /* action 1 no longer informed: value 0 */
    ck_assert_double_eq(qv[1], 0.0);
    ck_assert(!dfq_approx_action_informed(q, 1));
    dfq_approx_destroy(q);

    /* 2-D, 3 x 3 cells, action 0 hit in cells 0 = (0,0) and 8 = (2,2). Grid steps: (2,0)
     * and (1,1) and (0,2) are 2 from both -> 0; (2,1) and (1,2) are 1 from 8 -> 8. */
    q = grid2(3, 3, 0, 0, 3, 3, 1);
    float z[4] = {0.5f, 0.5f, 2.5f, 2.5f};
    uint8_t a0[2] = {0, 0};
    ck_assert_int_eq(dfq_approx_bind(q, z, a0, 2, g), DFQ_OK);
    double t3[2] = {1, 2};
    ck_assert_int_eq(dfq_approx_fit(q, g, t3, 2), DFQ_OK);
    static const double want[9] = {1, 1, 1, 1, 1, 2, 1, 2, 2};
    for (int c = 0; c < 9; c++)
        ck_assert_msg(dfq_approx_theta(q)[c] == want[c], "cell %d: %g", c,
                      dfq_approx_theta(q)[c]);
    dfq_approx_destroy(q);
}
END_TEST

START_TEST(irregular_fill_rule)
{
    /* Centres on a line at 0, 1, 5, 6 (and 2.9 between): action 0 hit at centres 0 and 3.
     * Centre 1 -> 0 (distance 1 vs 5), centre 2 -> 3 (1 vs 5), centre 4 at 2.9 -> 0 (2.9 vs
     * 3.1). A point belongs to its nearest centre, ties to the lower index. */
    float centres[10] = {0, 0, 1, 0, 5, 0, 6, 0, 2.9f, 0};
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_irregular(&q, 2, 1, 5, centres), DFQ_OK);
    float tie[2] = {0.5f, 0}, near3[2] = {5.6f, 3};
    ck_assert_int_eq(dfq_approx_region(q, tie), 0);
    ck_assert_int_eq(dfq_approx_region(q, near3), 3);
    float z[4] = {-0.2f, 0.1f, 6.3f, -0.1f};
    uint8_t a[2] = {0, 0};
    uint32_t g[2];
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 2, g), DFQ_OK);
    ck_assert_uint_eq(g[0], 0);
    ck_assert_uint_eq(g[1], 3);
    double t[2] = {-4, -8};
    ck_assert_int_eq(dfq_approx_fit(q, g, t, 2), DFQ_OK);
    static const double want[5] = {-4, -4, -8, -8, -4};
    for (int c = 0; c < 5; c++)
        ck_assert_double_eq(dfq_approx_theta(q)[c], want[c]);
    dfq_approx_destroy(q);
}
END_TEST

START_TEST(kernel_weights_by_hand)
{
    /* Support of action 0 at distance 0.1 (t0), 0.2 (t1, t3) and 0.5 (t2) from the query
     * (0, 0); t4 belongs to action 1. b = 0.2, cutoff 2: radius 0.4 excludes t2. */
    float z[10] = {0.1f, 0, 0, 0.2f, 0.5f, 0, -0.2f, 0, 3, 3};
    uint8_t a[5] = {0, 0, 0, 0, 1};
    uint32_t g[5];
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 2, 0.2, 2.0, 16), DFQ_OK);
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 5, g), DFQ_OK);
    ck_assert_uint_eq(dfq_approx_params(q), 5);
    ck_assert_int_eq(dfq_approx_region(q, z), -1);
    double *theta = dfq_approx_theta_mut(q);
    theta[0] = 1;
    theta[1] = 2;
    theta[2] = 100;
    theta[3] = 4;
    theta[4] = -5;
    float origin[2] = {0, 0};
    uint32_t idx[16];
    double w[16];
    ck_assert_int_eq(dfq_approx_weights(q, origin, 0, idx, w), 3);
    /* from the stored floats: a constant 0.1f may keep double precision (FLT_EVAL_METHOD 1) */
    double d0 = (double)z[0] * z[0], d1 = (double)z[3] * z[3];
    double p0 = exp(-d0 / 0.08), p1 = exp(-d1 / 0.08), s = p0 + 2 * p1;
    ck_assert_uint_eq(idx[0], 0);
    ck_assert_uint_eq(idx[1], 1);
    ck_assert_uint_eq(idx[2], 3);
    ck_assert_double_eq_tol(w[0], p0 / s, 1e-15);
    ck_assert_double_eq_tol(w[1], p1 / s, 1e-15);
    ck_assert_double_eq_tol(w[2], p1 / s, 1e-15);
    double qv[2];
    ck_assert_int_eq(dfq_approx_eval(q, origin, qv, NULL), 2);
    ck_assert_double_eq_tol(qv[0], (1 * p0 + 2 * p1 + 4 * p1) / s, 1e-14);
    /* Action 1's only support point is far away: the nearest one with weight 1. */
    ck_assert_double_eq(qv[1], -5.0);
    ck_assert_uint_eq(dfq_approx_support(q, origin), 3);
    dfq_approx_destroy(q);

    /* max_neighbours 2: the nearest (t0) and, of the tie at 0.2, the lower index (t1). */
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 2, 0.2, 2.0, 2), DFQ_OK);
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 5, g), DFQ_OK);
    ck_assert_int_eq(dfq_approx_weights(q, origin, 0, idx, w), 2);
    ck_assert_uint_eq(idx[0], 0);
    ck_assert_uint_eq(idx[1], 1);
    ck_assert_double_eq_tol(w[0], p0 / (p0 + p1), 1e-15);
    /* A tiny bandwidth with a huge cutoff must not underflow: weights relative to the
     * nearest. d2 differ by 0.03, b = 0.001: the far ones weigh exp(-15000) = 0. */
    dfq_approx_destroy(q);
    ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, 2, 0.001, 1000.0, 8), DFQ_OK);
    ck_assert_int_eq(dfq_approx_bind(q, z, a, 5, g), DFQ_OK);
    ck_assert_int_eq(dfq_approx_weights(q, origin, 0, idx, w), 4);
    ck_assert_double_eq(w[0], 1.0);
    ck_assert_double_eq(w[1], 0.0);
    dfq_approx_destroy(q);
}
END_TEST

/* Brute force: the K nearest support points of action a within r, by (d2, index). */
static size_t brute_weights(const float *sup, const uint8_t *sa, size_t n, const float *z,
                            size_t a, double b, double cutoff, size_t K, uint32_t *idx,
                            double *w)
{
    double r2 = (b * cutoff) * (b * cutoff);
    size_t m = 0;
    double d2s[256];
    int any = 0;
    double best = 0;
    uint32_t besti = 0;
    for (size_t t = 0; t < n; t++) {
        if (sa[t] != a)
            continue;
        double dx = (double)sup[2 * t] - z[0], dy = (double)sup[2 * t + 1] - z[1];
        double d2 = dx * dx + dy * dy;
        if (!any || d2 < best) {
            best = d2;
            besti = (uint32_t)t;
            any = 1;
        }
        if (d2 > r2)
            continue;
        /* insertion into the sorted list of at most K */
        size_t pos = m;
        while (pos > 0 && (d2s[pos - 1] > d2 || (d2s[pos - 1] == d2 && idx[pos - 1] > t)))
            pos--;
        if (pos >= K)
            continue;
        size_t end = m < K ? m : K - 1;
        for (size_t k = end; k > pos; k--) {
            d2s[k] = d2s[k - 1];
            idx[k] = idx[k - 1];
        }
        d2s[pos] = d2;
        idx[pos] = (uint32_t)t;
        if (m < K)
            m++;
    }
    if (!any)
        return 0;
    if (m == 0) {
        idx[0] = besti;
        w[0] = 1;
        return 1;
    }
    double s = 0;
    for (size_t k = 0; k < m; k++) {
        w[k] = exp(-(d2s[k] - d2s[0]) / (2 * b * b));
        s += w[k];
    }
    for (size_t k = 0; k < m; k++)
        w[k] /= s;
    return m;
}

START_TEST(kernel_matches_brute_force)
{
    enum { N = 600, A = 3 };
    float sup[2 * N];
    uint8_t sa[N];
    uint32_t g[N];
    dfq_rng rng;
    dfq_rng_seed(&rng, 42);
    for (int t = 0; t < N; t++) { /* clustered and spread points, some duplicates */
        int c = (int)dfq_rng_below(&rng, 5);
        sup[2 * t] = (float)(c + 0.3 * dfq_rng_normal(&rng));
        sup[2 * t + 1] = (float)(0.5 * c + 0.3 * dfq_rng_normal(&rng));
        if (t % 50 == 49) {
            sup[2 * t] = sup[2 * t - 2];
            sup[2 * t + 1] = sup[2 * t - 1];
        }
        sa[t] = (uint8_t)dfq_rng_below(&rng, A - 1); /* action 2 has no support */
    }
    static const struct {
        double b, cutoff;
        size_t K;
    } cfgs[] = {{0.1, 3.0, 16}, {0.01, 2.0, 4}, {2.0, 5.0, 32}, {0.3, 1.0, 1}, {0.05, 3.0, 256}};
    for (size_t c = 0; c < sizeof cfgs / sizeof cfgs[0]; c++) {
        dfq_approx *q = NULL;
        ck_assert_int_eq(dfq_approx_create_kernel(&q, 2, A, cfgs[c].b, cfgs[c].cutoff, cfgs[c].K),
                         DFQ_OK);
        ck_assert_int_eq(dfq_approx_bind(q, sup, sa, N, g), DFQ_OK);
        for (int i = 0; i < 300; i++) {
            float z[2] = {(float)(dfq_rng_uniform(&rng) * 7 - 1.5),
                          (float)(dfq_rng_uniform(&rng) * 4 - 1)};
            if (i % 10 == 0) { /* queries exactly at support points */
                z[0] = sup[2 * (i % N)];
                z[1] = sup[2 * (i % N) + 1];
            }
            for (size_t a = 0; a < A; a++) {
                uint32_t i1[256], i2[256];
                double w1[256], w2[256];
                int m1 = dfq_approx_weights(q, z, a, i1, w1);
                size_t m2 = brute_weights(sup, sa, N, z, a, cfgs[c].b, cfgs[c].cutoff,
                                          cfgs[c].K, i2, w2);
                ck_assert_int_eq(m1, (int)m2);
                for (size_t k = 0; k < m2; k++) {
                    ck_assert_uint_eq(i1[k], i2[k]);
                    ck_assert_double_eq_tol(w1[k], w2[k], 1e-12);
                }
            }
        }
        dfq_approx_destroy(q);
    }
}
END_TEST

/* ---- the byte format ---- */

/* One approximator of each kind, bound to random data with random targets; NULL and *rc
 * on failure (for the allocation-failure loop). */
static dfq_approx *make_kind_raw(int kind, dfq_rng *rng, int *rc)
{
    enum { N = 200 };
    float z[2 * N];
    uint8_t a[N];
    uint32_t g[N];
    double t[N];
    for (int i = 0; i < N; i++) {
        z[2 * i] = (float)dfq_rng_uniform(rng);
        z[2 * i + 1] = (float)dfq_rng_uniform(rng);
        a[i] = (uint8_t)dfq_rng_below(rng, 3);
        t[i] = -10 * dfq_rng_uniform(rng);
    }
    dfq_approx *q = NULL;
    size_t cells[2] = {7, 5};
    float lo[2] = {-0.1f, 0}, hi[2] = {1, 1.1f};
    size_t n = kind == DFQ_APPROX_GRID ? 20 : N; /* the grid keeps many cells unhit */
    if (kind == DFQ_APPROX_GRID)
        *rc = dfq_approx_create_grid(&q, 2, 3, cells, lo, hi);
    else if (kind == DFQ_APPROX_IRREGULAR)
        *rc = dfq_approx_create_irregular(&q, 2, 3, 9, z);
    else
        *rc = dfq_approx_create_kernel(&q, 2, 3, 0.07, 3.0, 12);
    if (*rc == DFQ_OK)
        *rc = dfq_approx_bind(q, z, a, n, g);
    if (*rc == DFQ_OK)
        *rc = dfq_approx_fit(q, g, t, n);
    if (*rc < 0) {
        dfq_approx_destroy(q);
        return NULL;
    }
    return q;
}

static dfq_approx *make_kind(int kind, dfq_rng *rng)
{
    int rc;
    dfq_approx *q = make_kind_raw(kind, rng, &rc);
    ck_assert_int_eq(rc, DFQ_OK);
    return q;
}

static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

START_TEST(serialisation_round_trip)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 8);
    for (int kind = DFQ_APPROX_GRID; kind <= DFQ_APPROX_KERNEL; kind++) {
        dfq_approx *q = make_kind(kind, &rng);
        size_t size = dfq_approx_serialized_size(q);
        unsigned char *buf = dfq_alloc(size + 16), *buf2 = dfq_alloc(size + 16);
        ck_assert_ptr_nonnull(buf);
        ck_assert_ptr_nonnull(buf2);
        size_t written = 0;
        ck_assert_int_eq(dfq_approx_serialize(q, buf, size - 1, &written), DFQ_ERR_SIZE);
        ck_assert_int_eq(dfq_approx_serialize(q, buf, size + 16, &written), DFQ_OK);
        ck_assert_uint_eq(written, size);
        /* Layout: magic, version 1, total size, kind, dim, actions, all little-endian. */
        ck_assert_int_eq(memcmp(buf, "DFQA", 4), 0);
        ck_assert_uint_eq(le32(buf + 4), 1);
        ck_assert_uint_eq(le32(buf + 8), size);
        ck_assert_uint_eq(le32(buf + 12), 0);
        ck_assert_uint_eq(le32(buf + 16), (uint32_t)kind);
        ck_assert_uint_eq(le32(buf + 20), 2);
        ck_assert_uint_eq(le32(buf + 24), 3);
        ck_assert_uint_eq(le32(buf + size - 4), dfq_crc32(0, buf, size - 4));
        if (kind == DFQ_APPROX_GRID) {
            ck_assert_uint_eq(le32(buf + 32), 7);
            ck_assert_uint_eq(le32(buf + 36), 5);
            float lo0;
            uint32_t bits = le32(buf + 40);
            memcpy(&lo0, &bits, 4);
            ck_assert_float_eq(lo0, -0.1f);
        }
        /* Trailing bytes are allowed and not consumed. */
        memset(buf + size, 0xAB, 16);
        dfq_approx *r = NULL;
        size_t consumed = 0;
        ck_assert_int_eq(dfq_approx_deserialize(&r, buf, size + 16, &consumed), DFQ_OK);
        ck_assert_uint_eq(consumed, size);
        ck_assert_int_eq(dfq_approx_get_kind(r), kind);
        ck_assert_uint_eq(dfq_approx_params(r), dfq_approx_params(q));
        ck_assert_int_eq(memcmp(dfq_approx_theta(r), dfq_approx_theta(q),
                                dfq_approx_params(q) * sizeof(double)),
                         0);
        ck_assert_int_eq(memcmp(dfq_approx_hits(r), dfq_approx_hits(q),
                                dfq_approx_params(q) * sizeof(uint32_t)),
                         0);
        ck_assert_int_eq(dfq_approx_serialize(r, buf2, size, NULL), DFQ_OK);
        ck_assert_int_eq(memcmp(buf, buf2, size), 0);
        /* The loaded and the cloned Q-function give the same values everywhere. */
        dfq_approx *c = NULL;
        ck_assert_int_eq(dfq_approx_clone(&c, q), DFQ_OK);
        for (int i = 0; i < 500; i++) {
            float z[2] = {(float)(dfq_rng_uniform(&rng) * 1.4 - 0.2),
                          (float)(dfq_rng_uniform(&rng) * 1.4 - 0.2)};
            double v1[3], v2[3], v3[3];
            uint8_t i1[3], i2[3];
            ck_assert_int_eq(dfq_approx_eval(q, z, v1, i1), dfq_approx_eval(r, z, v2, i2));
            dfq_approx_eval(c, z, v3, NULL);
            for (int a = 0; a < 3; a++) {
                ck_assert_double_eq(v1[a], v2[a]);
                ck_assert_double_eq(v1[a], v3[a]);
                ck_assert_int_eq(i1[a], i2[a]);
            }
            ck_assert_uint_eq(dfq_approx_support(q, z), dfq_approx_support(r, z));
        }
        /* A clone is independent. */
        dfq_approx_theta_mut(c)[0] += 1.0;
        ck_assert_double_ne(dfq_approx_theta(c)[0], dfq_approx_theta(q)[0]);
        dfq_approx_destroy(c);
        dfq_approx_destroy(r);
        dfq_approx_destroy(q);
        dfq_free(buf);
        dfq_free(buf2);
    }
}
END_TEST

START_TEST(serialisation_refuses_damage)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 9);
    long base = dfq_alloc_live();
    for (int kind = DFQ_APPROX_GRID; kind <= DFQ_APPROX_KERNEL; kind++) {
        dfq_approx *q = make_kind(kind, &rng);
        size_t size = dfq_approx_serialized_size(q);
        unsigned char *buf = dfq_alloc(size);
        ck_assert_int_eq(dfq_approx_serialize(q, buf, size, NULL), DFQ_OK);
        long live = dfq_alloc_live();
        dfq_approx *r = (dfq_approx *)1;
        /* Every truncation. */
        for (size_t len = 0; len < size; len++) {
            int rc = dfq_approx_deserialize(&r, buf, len, NULL);
            ck_assert_msg(rc == DFQ_ERR_TRUNCATED, "len %zu: %s", len, dfq_error_name(rc));
            ck_assert_ptr_null(r);
        }
        /* Every flipped byte. */
        for (size_t i = 0; i < size; i++) {
            buf[i] ^= 0x5A;
            int rc = dfq_approx_deserialize(&r, buf, size, NULL);
            ck_assert_msg(rc == DFQ_ERR_CHECKSUM || rc == DFQ_ERR_BAD_MAGIC ||
                              rc == DFQ_ERR_VERSION || rc == DFQ_ERR_TRUNCATED ||
                              rc == DFQ_ERR_MALFORMED,
                          "byte %zu: %s", i, dfq_error_name(rc));
            ck_assert_ptr_null(r);
            buf[i] ^= 0x5A;
        }
        ck_assert_int_eq(dfq_alloc_live(), live);
        /* Damage with a valid CRC: each field checked for itself. */
        unsigned char *bad = dfq_alloc(size);
        static const struct {
            size_t offset;
            uint32_t value;
            int rc;
        } edits[] = {
            {4, 2, DFQ_ERR_VERSION},    {12, 1, DFQ_ERR_TRUNCATED}, {16, 7, DFQ_ERR_MALFORMED},
            {20, 0, DFQ_ERR_MALFORMED}, {24, 0, DFQ_ERR_MALFORMED}, {24, 300, DFQ_ERR_MALFORMED},
            {28, 2, DFQ_ERR_MALFORMED}, {20, 1, DFQ_ERR_MALFORMED}, /* 28: no unhit rule 2 */
        };
        for (size_t e = 0; e < sizeof edits / sizeof edits[0]; e++) {
            memcpy(bad, buf, size);
            for (int k = 0; k < 4; k++)
                bad[edits[e].offset + k] = (unsigned char)(edits[e].value >> (8 * k));
            uint32_t crc = dfq_crc32(0, bad, size - 4);
            for (int k = 0; k < 4; k++)
                bad[size - 4 + k] = (unsigned char)(crc >> (8 * k));
            int rc = dfq_approx_deserialize(&r, bad, size, NULL);
            ck_assert_msg(rc == edits[e].rc, "kind %d edit %zu: %s", kind, e, dfq_error_name(rc));
        }
        /* A NaN parameter: theta[0] starts at size - 4 - params * 12. */
        memcpy(bad, buf, size);
        size_t theta0 = size - 4 - dfq_approx_params(q) * 12;
        double nan = NAN;
        uint64_t nan_bits;
        memcpy(&nan_bits, &nan, 8);
        for (int k = 0; k < 8; k++) /* little-endian, as the format */
            bad[theta0 + k] = (unsigned char)(nan_bits >> (8 * k));
        uint32_t crc = dfq_crc32(0, bad, size - 4);
        for (int k = 0; k < 4; k++)
            bad[size - 4 + k] = (unsigned char)(crc >> (8 * k));
        ck_assert_int_eq(dfq_approx_deserialize(&r, bad, size, NULL), DFQ_ERR_MALFORMED);
        /* Kind-specific: an out-of-range grid size, a kernel support action >= actions. */
        memcpy(bad, buf, size);
        if (kind == DFQ_APPROX_GRID)
            bad[32] = 0; /* cells[0] = 0 */
        else if (kind == DFQ_APPROX_IRREGULAR)
            bad[32] = 8; /* k = 8 instead of 9: the sizes no longer add up */
        else
            bad[32 + 32 + 200 * 8] = 3; /* support_action[0] = 3 */
        crc = dfq_crc32(0, bad, size - 4);
        for (int k = 0; k < 4; k++)
            bad[size - 4 + k] = (unsigned char)(crc >> (8 * k));
        ck_assert_int_eq(dfq_approx_deserialize(&r, bad, size, NULL), DFQ_ERR_MALFORMED);
        ck_assert_int_eq(dfq_approx_deserialize(&r, "XXXX", 4, NULL), DFQ_ERR_BAD_MAGIC);
        /* A header that claims far more parameters than the bytes hold is refused before
         * anything is allocated for them (60000 x 60000 cells would be 43 GB). */
        if (kind == DFQ_APPROX_GRID) {
            memcpy(bad, buf, size);
            for (int k = 0; k < 4; k++) {
                bad[32 + k] = (unsigned char)(60000u >> (8 * k));
                bad[36 + k] = (unsigned char)(60000u >> (8 * k));
            }
            bad[24] = 1; /* one action */
            crc = dfq_crc32(0, bad, size - 4);
            for (int k = 0; k < 4; k++)
                bad[size - 4 + k] = (unsigned char)(crc >> (8 * k));
            long before = dfq_alloc_live();
            dfq_alloc_fail_after(1); /* any allocation would fail the test with NOMEM */
            int rc = dfq_approx_deserialize(&r, bad, size, NULL);
            dfq_alloc_fail_after(0);
            ck_assert_int_eq(rc, DFQ_ERR_MALFORMED);
            ck_assert_int_eq(dfq_alloc_live(), before);
        }
        dfq_free(bad);
        dfq_free(buf);
        dfq_approx_destroy(q);
        ck_assert_int_eq(dfq_alloc_live(), base);
    }
}
END_TEST

START_TEST(allocation_failures)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 10);
    long base = dfq_alloc_live();
    for (int kind = DFQ_APPROX_GRID; kind <= DFQ_APPROX_KERNEL; kind++) {
        dfq_approx *src = make_kind(kind, &rng);
        size_t size = dfq_approx_serialized_size(src);
        unsigned char *buf = dfq_alloc(size);
        ck_assert_int_eq(dfq_approx_serialize(src, buf, size, NULL), DFQ_OK);
        long live = dfq_alloc_live();
        int done = 0;
        for (long n = 1; !done; n++) {
            dfq_rng r = rng;
            dfq_approx *q = NULL, *c = NULL, *d = NULL;
            dfq_alloc_fail_after(n);
            int rc = dfq_approx_deserialize(&d, buf, size, NULL);
            if (rc == DFQ_OK)
                rc = dfq_approx_clone(&c, d);
            if (rc == DFQ_OK)
                q = make_kind_raw(kind, &r, &rc);
            dfq_alloc_fail_after(0);
            ck_assert_msg(rc == DFQ_OK || rc == DFQ_ERR_NOMEM, "n=%ld %s", n, dfq_error_name(rc));
            done = rc == DFQ_OK;
            dfq_approx_destroy(q);
            dfq_approx_destroy(c);
            dfq_approx_destroy(d);
            ck_assert_int_eq(dfq_alloc_live(), live);
            ck_assert_int_lt(n, 500);
        }
        /* A failing re-bind leaves the approximator as it was. */
        float z[4] = {0.5f, 0.5f, 0.25f, 0.75f};
        uint8_t a[2] = {0, 1};
        uint32_t g[2];
        double before[3];
        float probe[2] = {0.3f, 0.6f};
        dfq_approx_eval(src, probe, before, NULL);
        for (long n = 1; n < 4; n++) {
            dfq_alloc_fail_after(n);
            int rc = dfq_approx_bind(src, z, a, 2, g);
            dfq_alloc_fail_after(0);
            if (rc == DFQ_OK)
                break;
            ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
            double after[3];
            dfq_approx_eval(src, probe, after, NULL);
            ck_assert_int_eq(memcmp(before, after, sizeof before), 0);
        }
        dfq_free(buf);
        dfq_approx_destroy(src);
    }
    ck_assert_int_eq(dfq_alloc_live(), base);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("approx");
    TCase *tc = tcase_create("structure");
    tcase_add_test(tc, grid_cells_and_clamping);
    tcase_add_test(tc, creation_checks_arguments);
    tcase_add_test(tc, grid_fill_rule);
    tcase_add_test(tc, irregular_fill_rule);
    tcase_add_test(tc, kernel_weights_by_hand);
    tcase_add_test(tc, kernel_matches_brute_force);
    suite_add_tcase(s, tc);
    tc = tcase_create("bytes");
    tcase_add_test(tc, serialisation_round_trip);
    tcase_add_test(tc, serialisation_refuses_damage);
    tcase_add_test(tc, allocation_failures);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
