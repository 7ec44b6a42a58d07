/* test_kdtree.c: the k-d tree of dfq_kdtree.h against a brute-force linear scan written
 * here (nearest point, ties to the lowest index) on random points, on integer lattices
 * full of ties and duplicates, in 1, 2, 5 and 64 dimensions and for queries far outside the
 * points, directly and through the irregular grid's regions (dfq_approx_region); clones
 * answer alike; allocation failures leave nothing allocated. */
#include "dfq_check.h"
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_error.h"
#include "dfq_kdtree.h"
#include "dfq_rng.h"

/* The nearest of points[k x dim] to z by a linear scan: strict < keeps the lowest index. */
static size_t brute_nearest(const float *points, size_t k, size_t dim, const float *z)
{
    size_t best = 0;
    double bd = INFINITY;
    for (size_t i = 0; i < k; i++) {
        double d = 0.0;
        for (size_t j = 0; j < dim; j++) {
            double e = (double)points[i * dim + j] - (double)z[j];
            d += e * e;
        }
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    return best;
}

/* k points in dim dimensions: uniform in [-1, 1), or (lattice) integers in 0..3, so that
 * many points coincide and many queries are equally near several points. */
static void make_points(float *p, size_t k, size_t dim, int lattice, dfq_rng *rng)
{
    for (size_t i = 0; i < k * dim; i++)
        p[i] = lattice ? (float)dfq_rng_below(rng, 4) : (float)(2.0 * dfq_rng_uniform(rng) - 1.0);
}

START_TEST(nearest_matches_a_linear_scan)
{
    static const size_t dims[] = {1, 2, 5, 64};
    static const size_t counts[] = {1, 2, 7, 8, 9, 33, 200};
    enum { QUERIES = 300 };
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    size_t checked = 0, ties = 0;
    for (size_t di = 0; di < sizeof dims / sizeof dims[0]; di++) {
        for (size_t ci = 0; ci < sizeof counts / sizeof counts[0]; ci++) {
            for (int lattice = 0; lattice <= 1; lattice++) {
                const size_t dim = dims[di], k = counts[ci];
                float *pts = dfq_alloc(k * dim * sizeof *pts);
                float *z = dfq_alloc(dim * sizeof *z);
                ck_assert_ptr_nonnull(pts);
                ck_assert_ptr_nonnull(z);
                make_points(pts, k, dim, lattice, &rng);
                dfq_kdtree t = {0};
                ck_assert_int_eq(dfq_kdtree_reserve(&t, k), DFQ_OK);
                dfq_kdtree_build(&t, pts, k, dim);
                ck_assert_uint_le(t.count, 2 * k);
                for (int q = 0; q < QUERIES; q++) {
                    /* lattice queries sit on half-integers: equidistant from many points;
                     * every tenth query lies far outside the points */
                    double spread = q % 10 == 0 ? 50.0 : 2.5;
                    for (size_t j = 0; j < dim; j++)
                        z[j] = lattice ? (float)(0.5 * (double)dfq_rng_below(&rng, 9) - 0.5)
                                       : (float)(spread * (2.0 * dfq_rng_uniform(&rng) - 1.0));
                    size_t want = brute_nearest(pts, k, dim, z);
                    size_t got = dfq_kdtree_nearest(&t, pts, dim, z);
                    ck_assert_msg(got == want, "dim %zu k %zu lattice %d query %d: %zu, want %zu",
                                  dim, k, lattice, q, got, want);
                    double dw = dfq_kdtree_dist2(pts + want * dim, z, dim);
                    for (size_t i = want + 1; i < k; i++)
                        if (dfq_kdtree_dist2(pts + i * dim, z, dim) == dw) {
                            ties++; /* an equally near point of higher index was passed over */
                            break;
                        }
                    checked++;
                }
                dfq_kdtree_free(&t);
                ck_assert_ptr_null(t.nodes);
                dfq_free(pts);
                dfq_free(z);
            }
        }
    }
    ck_assert_uint_eq(checked, 4 * 7 * 2 * QUERIES);
    /* the lattices exercised ties: many queries had several equally near points */
    ck_assert_uint_gt(ties, 1000);
}
END_TEST

START_TEST(irregular_regions_match_a_linear_scan)
{
    /* The irregular grid's regions (its k-d tree) must give exactly the linear scan's
     * answer, ties to the lowest index: random centres with duplicates and lattice points
     * (many exact ties), in 1 to 3 dimensions, queries anywhere (also exactly on centres and
     * on split planes). */
    dfq_rng rng;
    dfq_rng_seed(&rng, 21);
    for (size_t dim = 1; dim <= 3; dim++)
        for (size_t k = 1; k <= 300; k = k * 3 + 1) {
            float c[300 * 3];
            for (size_t i = 0; i < k * dim; i++)
                c[i] = (i % 7 == 3) ? (float)(dfq_rng_below(&rng, 4)) /* lattice: ties */
                                    : (float)dfq_rng_uniform(&rng) * 4;
            if (k > 2)
                memcpy(c + dim, c, dim * sizeof *c); /* a duplicate of centre 0 */
            dfq_approx *q = NULL;
            ck_assert_int_eq(dfq_approx_create_irregular(&q, dim, 2, k, c), DFQ_OK);
            for (int t = 0; t < 2000; t++) {
                float z[3];
                for (size_t i = 0; i < dim; i++)
                    z[i] = t % 3 == 0 ? (float)dfq_rng_below(&rng, 5) - 0.5f
                                      : (float)(dfq_rng_uniform(&rng) * 5 - 0.5);
                if (t % 11 == 0)
                    memcpy(z, c + dfq_rng_below(&rng, k) * dim, dim * sizeof *z);
                size_t best = brute_nearest(c, k, dim, z);
                ck_assert_msg(dfq_approx_region(q, z) == (int64_t)best,
                              "dim %zu k %zu query %d: %lld vs %zu", dim, k, t,
                              (long long)dfq_approx_region(q, z), best);
            }
            dfq_approx_destroy(q);
        }
}
END_TEST

START_TEST(ties_go_to_the_lowest_index)
{
    /* Four points at the corners of a square, the query at its centre: all at distance
     * 0.5; the answer is index 0 whatever the order the tree keeps them in. Then duplicates
     * of one point: the first copy. */
    const float sq[8] = {1, 1, 0, 0, 1, 0, 0, 1};
    const float mid[2] = {0.5f, 0.5f};
    dfq_kdtree t = {0};
    ck_assert_int_eq(dfq_kdtree_reserve(&t, 4), DFQ_OK);
    dfq_kdtree_build(&t, sq, 4, 2);
    ck_assert_uint_eq(dfq_kdtree_nearest(&t, sq, 2, mid), 0);
    const float near_second[2] = {0.1f, 0.0f};
    ck_assert_uint_eq(dfq_kdtree_nearest(&t, sq, 2, near_second), 1);
    dfq_kdtree_free(&t);
    enum { K = 20 };
    float dup[K];
    for (int i = 0; i < K; i++)
        dup[i] = i < 5 ? (float)(10 + i) : 3.0f; /* 15 copies of 3 from index 5 on */
    ck_assert_int_eq(dfq_kdtree_reserve(&t, K), DFQ_OK);
    dfq_kdtree_build(&t, dup, K, 1);
    const float z = 2.0f;
    ck_assert_uint_eq(dfq_kdtree_nearest(&t, dup, 1, &z), 5);
    const float z2 = 11.6f;
    ck_assert_uint_eq(dfq_kdtree_nearest(&t, dup, 1, &z2), 2);
    dfq_kdtree_free(&t);
}
END_TEST

START_TEST(clone_and_rebuild)
{
    enum { K = 150, DIM = 3 };
    float pts[K * DIM], moved[K * DIM];
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    make_points(pts, K, DIM, 0, &rng);
    make_points(moved, K, DIM, 0, &rng);
    dfq_kdtree t = {0}, c = {0};
    ck_assert_int_eq(dfq_kdtree_clone(&c, &t), DFQ_OK); /* an empty tree clones to empty */
    ck_assert_ptr_null(c.nodes);
    ck_assert_int_eq(dfq_kdtree_reserve(&t, K), DFQ_OK);
    dfq_kdtree_build(&t, pts, K, DIM);
    ck_assert_int_eq(dfq_kdtree_clone(&c, &t), DFQ_OK);
    /* the same tree rebuilt over other points answers for those (as k-means reuses it) */
    dfq_kdtree_build(&t, moved, K, DIM);
    for (int q = 0; q < 200; q++) {
        float z[DIM];
        make_points(z, 1, DIM, 0, &rng);
        ck_assert_uint_eq(dfq_kdtree_nearest(&c, pts, DIM, z), brute_nearest(pts, K, DIM, z));
        ck_assert_uint_eq(dfq_kdtree_nearest(&t, moved, DIM, z), brute_nearest(moved, K, DIM, z));
    }
    dfq_kdtree_free(&t);
    dfq_kdtree_free(&c);
    dfq_kdtree_free(&c); /* a freed tree is zeroed: freeing again is harmless */
}
END_TEST

START_TEST(allocation_failures)
{
    const long base = dfq_alloc_live();
    float pts[20];
    for (int i = 0; i < 20; i++)
        pts[i] = (float)(i * 7 % 5);
    for (long n = 1; n <= 2; n++) {
        dfq_kdtree t = {0};
        dfq_alloc_fail_after(n);
        int rc = dfq_kdtree_reserve(&t, 10);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(t.nodes);
        ck_assert_ptr_null(t.perm);
        ck_assert_int_eq(dfq_alloc_live(), base);
    }
    dfq_kdtree t = {0};
    ck_assert_int_eq(dfq_kdtree_reserve(&t, 10), DFQ_OK);
    dfq_kdtree_build(&t, pts, 10, 2);
    for (long n = 1; n <= 2; n++) {
        dfq_kdtree c;
        dfq_alloc_fail_after(n);
        int rc = dfq_kdtree_clone(&c, &t);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(c.nodes);
        ck_assert_ptr_null(c.perm);
    }
    dfq_kdtree_free(&t);
    ck_assert_int_eq(dfq_alloc_live(), base);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("kdtree");
    TCase *tc = tcase_create("nearest");
    tcase_add_test(tc, nearest_matches_a_linear_scan);
    tcase_add_test(tc, irregular_regions_match_a_linear_scan);
    tcase_add_test(tc, ties_go_to_the_lowest_index);
    tcase_add_test(tc, clone_and_rebuild);
    tcase_add_test(tc, allocation_failures);
    suite_add_tcase(s, tc);
    return s;
}
