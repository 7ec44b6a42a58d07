/* test_kmeans.c: the k-means clustering of dfq_kmeans.h. Separated blobs (centres near the
 * true means, SSE near its expectation, with and without sampling); the result is a fixed
 * point of Lloyd's step checked by brute force here (every centre the mean of the points
 * nearest to it, SSE recomputed by a linear scan); more restarts never do worse; the same
 * seed gives the same centres; argument errors; allocation failures leak nothing. The warm
 * start dfq_kmeans_refine: from given centres it gives exactly the Lloyd steps computed by brute
 * force here, a converged clustering stays put, missing centres are seeded. */
#include "dfq_check.h"
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_kmeans.h"
#include "dfq_rng.h"

START_TEST(kmeans_on_blobs)
{
    enum { N = 3000 };
    static const float means[3][2] = {{0, 0}, {5, 1}, {2, 6}};
    float *pts = dfq_alloc(2 * N * sizeof *pts);
    ck_assert_ptr_nonnull(pts);
    dfq_rng rng;
    dfq_rng_seed(&rng, 5);
    for (int i = 0; i < N; i++) {
        pts[2 * i] = means[i % 3][0] + (float)(0.2 * dfq_rng_normal(&rng));
        pts[2 * i + 1] = means[i % 3][1] + (float)(0.2 * dfq_rng_normal(&rng));
    }
    for (int sub = 0; sub < 2; sub++) {
        dfq_kmeans_config kc;
        dfq_kmeans_config_default(&kc, 3);
        kc.sample = sub ? 150 : 0;
        float c[6];
        double sse;
        ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &rng, c, &sse), DFQ_OK);
        /* Each true mean has one centre within 0.05 (0.1 on the 150-point sample). */
        for (int m = 0; m < 3; m++) {
            int found = 0;
            for (int k = 0; k < 3; k++)
                found += hypot(c[2 * k] - means[m][0], c[2 * k + 1] - means[m][1]) <
                         (sub ? 0.1 : 0.05);
            ck_assert_int_eq(found, 1);
        }
        /* SSE ~ points * 2 * 0.2^2 */
        double want = (sub ? 150 : N) * 2 * 0.04;
        ck_assert_msg(fabs(sse - want) < 0.15 * want, "sse %g want ~%g", sse, want);
    }
    /* Same seed, same centres. */
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, 3);
    float c1[6], c2[6];
    dfq_rng r1, r2;
    dfq_rng_seed(&r1, 77);
    dfq_rng_seed(&r2, 77);
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &r1, c1, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &r2, c2, NULL), DFQ_OK);
    ck_assert_int_eq(memcmp(c1, c2, sizeof c1), 0);
    /* All points equal: k-means still returns k (duplicate) centres. */
    float same[8] = {1, 2, 1, 2, 1, 2, 1, 2};
    kc.k = 2;
    ck_assert_int_eq(dfq_kmeans(same, 4, 2, &kc, &r1, c1, NULL), DFQ_OK);
    ck_assert_float_eq(c1[2], 1.0f);
    ck_assert_float_eq(c1[3], 2.0f);
    /* Errors. */
    kc.k = 5;
    ck_assert_int_eq(dfq_kmeans(same, 4, 2, &kc, &r1, c1, NULL), DFQ_ERR_INVALID);
    kc.k = 2;
    kc.restarts = 0;
    ck_assert_int_eq(dfq_kmeans(same, 4, 2, &kc, &r1, c1, NULL), DFQ_ERR_INVALID);
    kc.restarts = 1;
    kc.sample = 1; /* fewer sampled points than centres */
    ck_assert_int_eq(dfq_kmeans(same, 4, 2, &kc, &r1, c1, NULL), DFQ_ERR_INVALID);
    dfq_free(pts);
}
END_TEST

/* n points in 2-D around `blobs` random means (sigma 0.3), into pts[2n]. */
static void blob_points(float *pts, int n, int blobs, dfq_rng *rng)
{
    float mean[16][2];
    for (int b = 0; b < blobs; b++) {
        mean[b][0] = (float)(10.0 * dfq_rng_uniform(rng));
        mean[b][1] = (float)(10.0 * dfq_rng_uniform(rng));
    }
    for (int i = 0; i < n; i++) {
        pts[2 * i] = mean[i % blobs][0] + (float)(0.3 * dfq_rng_normal(rng));
        pts[2 * i + 1] = mean[i % blobs][1] + (float)(0.3 * dfq_rng_normal(rng));
    }
}

/* blob_points from a generator seeded `seed` (left in *rng), and the default configuration for
 * k centres over all points (no sample) in *kc. */
static void blobs_and_config(float *pts, int n, int blobs, uint64_t seed, dfq_rng *rng, dfq_kmeans_config *kc,
                             size_t k)
{
    dfq_rng_seed(rng, seed);
    blob_points(pts, n, blobs, rng);
    dfq_kmeans_config_default(kc, k);
    kc->sample = 0;
}

START_TEST(result_is_a_lloyd_fixed_point)
{
    enum { N = 1200, K = 12 };
    static float pts[2 * N];
    dfq_rng rng;
    dfq_kmeans_config kc;
    blobs_and_config(pts, N, 8, 21, &rng, &kc, K);
    float c[2 * K];
    double sse = -1.0;
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &rng, c, &sse), DFQ_OK);
    /* Brute force: nearest centre of every point (ties to the lowest index), the SSE, and
     * each centre's mean, summed in double in point order as Lloyd's step does. */
    double sums[2 * K] = {0}, brute_sse = 0.0;
    size_t counts[K] = {0};
    for (int i = 0; i < N; i++) {
        int best = 0;
        double bd = INFINITY;
        for (int k = 0; k < K; k++) {
            double dx = (double)pts[2 * i] - c[2 * k], dy = (double)pts[2 * i + 1] - c[2 * k + 1];
            double d = dx * dx + dy * dy;
            if (d < bd) {
                bd = d;
                best = k;
            }
        }
        brute_sse += bd;
        sums[2 * best] += pts[2 * i];
        sums[2 * best + 1] += pts[2 * i + 1];
        counts[best]++;
    }
    ck_assert_double_eq_tol(sse, brute_sse, 1e-9 * brute_sse);
    size_t used = 0;
    for (int k = 0; k < K; k++) {
        if (!counts[k])
            continue; /* an empty cluster keeps its centre */
        used++;
        ck_assert_float_eq(c[2 * k], (float)(sums[2 * k] / (double)counts[k]));
        ck_assert_float_eq(c[2 * k + 1], (float)(sums[2 * k + 1] / (double)counts[k]));
    }
    ck_assert_uint_ge(used, K - 1);
    /* 12 centres on 8 blobs of sigma 0.3: SSE well below one blob-wide spread per point. */
    ck_assert_double_lt(sse, N * 2 * 0.09);
    /* Best of 4 restarts never loses to its own first run (same seed, no sampling). */
    dfq_rng r1, r4;
    dfq_rng_seed(&r1, 5);
    dfq_rng_seed(&r4, 5);
    double sse1, sse4;
    kc.restarts = 1;
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &r1, c, &sse1), DFQ_OK);
    kc.restarts = 4;
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &r4, c, &sse4), DFQ_OK);
    ck_assert_double_le(sse4, sse1);
}
END_TEST

/* Brute-force Lloyd from c[2k] on pts[2n]: at most `iterations` steps (nearest centre, ties to
 * the lowest index; each centre the mean of its points, summed in double in point order; an
 * empty cluster keeps its centre), stopping when no assignment changes. */
static void brute_lloyd(const float *pts, int n, float *c, int k, int iterations)
{
    int *assign = dfq_alloc((size_t)n * sizeof *assign);
    ck_assert_ptr_nonnull(assign);
    for (int i = 0; i < n; i++)
        assign[i] = -1;
    for (int it = 0; it < iterations; it++) {
        int changed = 0;
        for (int i = 0; i < n; i++) {
            int best = 0;
            double bd = INFINITY;
            for (int j = 0; j < k; j++) {
                double dx = (double)pts[2 * i] - c[2 * j], dy = (double)pts[2 * i + 1] - c[2 * j + 1];
                if (dx * dx + dy * dy < bd) {
                    bd = dx * dx + dy * dy;
                    best = j;
                }
            }
            changed += assign[i] != best;
            assign[i] = best;
        }
        if (!changed)
            break;
        for (int j = 0; j < k; j++) {
            double sx = 0, sy = 0;
            int m = 0;
            for (int i = 0; i < n; i++)
                if (assign[i] == j) {
                    sx += pts[2 * i];
                    sy += pts[2 * i + 1];
                    m++;
                }
            if (m) {
                c[2 * j] = (float)(sx / m);
                c[2 * j + 1] = (float)(sy / m);
            }
        }
    }
    dfq_free(assign);
}

START_TEST(refine_from_given_centres)
{
    enum { N = 900, K = 10 };
    static float pts[2 * N];
    float warm[2 * K], want[2 * K];
    dfq_rng rng;
    dfq_kmeans_config kc;
    blobs_and_config(pts, N, 6, 31, &rng, &kc, K);
    kc.iterations = 3; /* fewer steps than convergence takes from this start */
    for (int j = 0; j < K; j++) { /* a poor start: points 0..K-1 moved aside */
        warm[2 * j] = pts[2 * j] + 1.0f;
        warm[2 * j + 1] = pts[2 * j + 1] - 0.5f;
    }
    memcpy(want, warm, sizeof want);
    brute_lloyd(pts, N, want, K, 3);
    ck_assert_int_ne(memcmp(want, warm, sizeof want), 0); /* the steps moved the centres */
    float got[2 * K];
    memcpy(got, warm, sizeof got);
    double sse;
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, K, got, &sse), DFQ_OK);
    for (int i = 0; i < 2 * K; i++)
        ck_assert_float_eq(got[i], want[i]);
    /* A converged clustering is a fixed point of the warm start. */
    kc.iterations = 100;
    float conv[2 * K], again[2 * K];
    ck_assert_int_eq(dfq_kmeans(pts, N, 2, &kc, &rng, conv, &sse), DFQ_OK);
    memcpy(again, conv, sizeof again);
    double sse2;
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, K, again, &sse2), DFQ_OK);
    ck_assert_int_eq(memcmp(again, conv, sizeof conv), 0);
    ck_assert_double_eq(sse2, sse);
    /* Three given centres, seven seeded: a Lloyd fixed point of all ten, better than the
     * three alone. */
    float three[2 * K];
    memcpy(three, conv, 3 * 2 * sizeof *three);
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, 3, three, &sse2), DFQ_OK);
    memcpy(again, three, sizeof again);
    brute_lloyd(pts, N, again, K, 1);
    ck_assert_int_eq(memcmp(again, three, sizeof again), 0);
    double sse3;
    kc.k = 3;
    float only[6];
    memcpy(only, conv, sizeof only);
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, 3, only, &sse3), DFQ_OK);
    ck_assert_double_lt(sse2, sse3);
    /* Errors: no given centre, more given than k, a non-finite one. */
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, 0, only, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, 4, three, NULL), DFQ_ERR_INVALID);
    only[1] = NAN;
    ck_assert_int_eq(dfq_kmeans_refine(pts, N, 2, &kc, &rng, 3, only, NULL), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(allocation_failures)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 10);
    const long live = dfq_alloc_live();
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, 4);
    kc.sample = 50;
    float pts[200], cen[8];
    for (int i = 0; i < 200; i++)
        pts[i] = (float)dfq_rng_uniform(&rng);
    long n = 1;
    for (;; n++) {
        dfq_alloc_fail_after(n);
        int rc = dfq_kmeans(pts, 100, 2, &kc, &rng, cen, NULL);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(dfq_alloc_live(), live);
        if (rc == DFQ_OK)
            break;
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
    }
    ck_assert_int_gt(n, 1); /* it allocates: the failures above were exercised */
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("kmeans");
    TCase *tc = tcase_create("clustering");
    tcase_add_test(tc, kmeans_on_blobs);
    tcase_add_test(tc, result_is_a_lloyd_fixed_point);
    tcase_add_test(tc, refine_from_given_centres);
    tcase_add_test(tc, allocation_failures);
    suite_add_tcase(s, tc);
    return s;
}
