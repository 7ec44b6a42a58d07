/* test_evaluate_featspace.c: the robustness and topology figures of dfq_featspace against an
 * independent numpy computation (tests/reference/evaluate_reference.py; the numbers below are
 * copied from evaluate_reference.txt), plus hand-checked small cases and failure paths. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_featspace.h"

#define NMAX 64

/* The reference's lattice: gx 0..7, gy 0..5 without gx == 3, gy 1..3; row by row. */
static size_t lattice(int *gx, int *gy)
{
    size_t n = 0;
    for (int y = 0; y < 6; y++)
        for (int x = 0; x < 8; x++) {
            if (x == 3 && y >= 1 && y <= 3)
                continue;
            gx[n] = x;
            gy[n] = y;
            n++;
        }
    return n;
}

static void base_code(size_t i, int gx, int gy, double *z)
{
    z[0] = gx + 0.6 * sin(1.3 * (double)i) + (gx > 5 ? 0.8 * gy : 0.0);
    z[1] = 0.8 * gy + 0.5 * cos(0.7 * (double)i);
}

START_TEST(grid_neighbours_follow_the_lattice)
{
    int gx[NMAX], gy[NMAX], nb[NMAX * 4];
    size_t n = lattice(gx, gy);
    ck_assert_uint_eq(n, 45);
    ck_assert_int_eq(dfq_featspace_grid_neighbours(gx, gy, n, nb), DFQ_OK);
    /* (0, 0) is point 0: neighbours (1, 0) = 1 and (0, 1) = 8. */
    ck_assert_int_eq(nb[0], 1);
    ck_assert_int_eq(nb[1], 8);
    ck_assert_int_eq(nb[2], -1);
    /* (2, 1) is point 10 (row 1: 0 1 2 4 5 6 7 -> indices 8..14): the wall at (3, 1) cuts it
     * off from (4, 1); neighbours (2, 0) = 2, (1, 1) = 9, (2, 2) = 17. */
    ck_assert_int_eq(gx[10], 2);
    ck_assert_int_eq(gy[10], 1);
    ck_assert_int_eq(nb[40], 2);
    ck_assert_int_eq(nb[41], 9);
    ck_assert_int_eq(nb[42], 17);
    ck_assert_int_eq(nb[43], -1);
    gx[1] = gx[0]; /* duplicate point */
    gy[1] = gy[0];
    ck_assert_int_eq(dfq_featspace_grid_neighbours(gx, gy, n, nb), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(robustness_matches_reference)
{
    int gx[NMAX], gy[NMAX], nb[NMAX * 4];
    size_t n = lattice(gx, gy);
    dfq_featspace_grid_neighbours(gx, gy, n, nb);
    const size_t m = 3, count = m * n + 1;
    float *codes = malloc(count * 2 * sizeof *codes);
    int *pos = malloc(count * sizeof *pos);
    for (size_t s = 0; s < m; s++)
        for (size_t i = 0; i < n; i++) {
            size_t k = s * n + i;
            double b[2];
            base_code(i, gx[i], gy[i], b);
            codes[2 * k] = (float)(b[0] + 0.25 * sin(0.91 * (double)k + (double)s));
            codes[2 * k + 1] = (float)(b[1] + 0.25 * cos(1.37 * (double)k + 2.0 * (double)s));
            pos[k] = (int)i;
        }
    codes[2 * (count - 1)] = 1e6f; /* a code of no valid position: ignored */
    codes[2 * (count - 1) + 1] = 1e6f;
    pos[count - 1] = (int)n;
    dfq_featspace_robustness r;
    ck_assert_int_eq(dfq_featspace_robustness_of(codes, count, 2, pos, n, nb, &r), DFQ_OK);
    ck_assert_uint_eq(r.positions, 45);
    ck_assert_double_eq_tol(r.ratio, 0.16926829347, 1e-6);
    ck_assert_double_eq_tol(r.spread, 0.206887794435, 1e-6);
    ck_assert_double_eq_tol(r.neighbour_distance, 1.26324954163, 1e-6);
    ck_assert_double_eq_tol(r.identification, 0.925925925926, 1e-9);

    /* Centroids: position 0's codes are k = 0, 45, 90. */
    double cen[NMAX * 2];
    size_t cnt[NMAX];
    ck_assert_int_eq(dfq_featspace_centroids(codes, count, 2, pos, n, cen, cnt), DFQ_OK);
    ck_assert_uint_eq(cnt[0], 3);
    double want = ((double)codes[0] + (double)codes[90] + (double)codes[180]) / 3.0;
    ck_assert_double_eq_tol(cen[0], want, 1e-12);

    /* One code per position: no spread can be measured. */
    ck_assert_int_eq(dfq_featspace_robustness_of(codes, n, 2, pos, n, nb, &r), DFQ_ERR_EMPTY);
    ck_assert_int_eq(dfq_featspace_robustness_of(NULL, n, 2, pos, n, nb, &r), DFQ_ERR_INVALID);
    free(codes);
    free(pos);
}
END_TEST

START_TEST(robustness_by_hand)
{
    /* Two neighbouring positions on a line, centroids at 0 and 1, codes +-0.1 and +-0.3
     * around them: spreads 0.1 and 0.3, neighbour distance 1, ratios 0.1 and 0.3 (median
     * 0.2); every code is nearer its own centroid. Moving position 1's codes to 0.3 +- 0.3
     * (centroid 0.3): its code at 0.0 is nearer centroid 0. */
    int gx[2] = {0, 1}, gy[2] = {0, 0}, nb[8];
    dfq_featspace_grid_neighbours(gx, gy, 2, nb);
    float codes[4] = {-0.1f, 0.1f, 0.7f, 1.3f};
    int pos[4] = {0, 0, 1, 1};
    dfq_featspace_robustness r;
    ck_assert_int_eq(dfq_featspace_robustness_of(codes, 4, 1, pos, 2, nb, &r), DFQ_OK);
    ck_assert_double_eq_tol(r.ratio, 0.2, 1e-6);
    ck_assert_double_eq_tol(r.spread, 0.2, 1e-6);
    ck_assert_double_eq_tol(r.neighbour_distance, 1.0, 1e-6);
    ck_assert_double_eq_tol(r.identification, 1.0, 1e-12);
    codes[2] = 0.0f;
    codes[3] = 0.6f;
    ck_assert_int_eq(dfq_featspace_robustness_of(codes, 4, 1, pos, 2, nb, &r), DFQ_OK);
    ck_assert_double_eq_tol(r.identification, 0.75, 1e-12);
}
END_TEST

START_TEST(topology_matches_reference)
{
    int gx[NMAX], gy[NMAX], nb[NMAX * 4];
    size_t n = lattice(gx, gy);
    dfq_featspace_grid_neighbours(gx, gy, n, nb);
    double codes[NMAX * 2], states[NMAX * 2];
    for (size_t i = 0; i < n; i++) {
        base_code(i, gx[i], gy[i], codes + 2 * i);
        states[2 * i] = gx[i] * 0.2 + 0.1;
        states[2 * i + 1] = gy[i] * 0.2 + 0.1;
    }
    dfq_featspace_topology t;
    ck_assert_int_eq(dfq_featspace_topology_of(codes, n, 2, states, nb, &t), DFQ_OK);
    ck_assert_uint_eq(t.positions, 45);
    ck_assert_double_eq_tol(t.knn_preservation, 0.585185185185, 1e-9);
    ck_assert_double_eq_tol(t.chance, 0.0727272727273, 1e-9);
    ck_assert_double_eq_tol(t.rank_correlation, 0.843606034957, 1e-9);

    /* The identity map preserves everything: codes = states. */
    ck_assert_int_eq(dfq_featspace_topology_of(states, n, 2, states, nb, &t), DFQ_OK);
    ck_assert_double_eq_tol(t.knn_preservation, 1.0, 1e-12);
    ck_assert_double_eq_tol(t.rank_correlation, 1.0, 1e-12);
    ck_assert_int_eq(dfq_featspace_topology_of(codes, 2, 2, states, nb, &t), DFQ_ERR_EMPTY);
}
END_TEST

START_TEST(allocation_failures_leak_nothing)
{
    int gx[NMAX], gy[NMAX], nb[NMAX * 4];
    size_t n = lattice(gx, gy);
    dfq_featspace_grid_neighbours(gx, gy, n, nb);
    double codes[NMAX * 2], states[NMAX * 2];
    float fcodes[NMAX * 4];
    int pos[NMAX * 2];
    for (size_t i = 0; i < n; i++) {
        base_code(i, gx[i], gy[i], codes + 2 * i);
        states[2 * i] = gx[i];
        states[2 * i + 1] = gy[i];
        for (int s = 0; s < 2; s++) {
            fcodes[4 * i + 2 * s] = (float)codes[2 * i] + 0.1f * (float)s;
            fcodes[4 * i + 2 * s + 1] = (float)codes[2 * i + 1];
            pos[2 * i + s] = (int)i;
        }
    }
    long live = dfq_alloc_live();
    int done_t = 0, done_r = 0;
    for (long k = 1; k < 40 && !(done_t && done_r); k++) {
        dfq_featspace_topology t;
        dfq_featspace_robustness r;
        dfq_alloc_fail_after(k);
        int rt = dfq_featspace_topology_of(codes, n, 2, states, nb, &t);
        dfq_alloc_fail_after(0);
        dfq_alloc_fail_after(k);
        int rr = dfq_featspace_robustness_of(fcodes, 2 * n, 2, pos, n, nb, &r);
        dfq_alloc_fail_after(0);
        ck_assert(rt == DFQ_OK || rt == DFQ_ERR_NOMEM);
        ck_assert(rr == DFQ_OK || rr == DFQ_ERR_NOMEM);
        done_t |= rt == DFQ_OK;
        done_r |= rr == DFQ_OK;
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    ck_assert(done_t && done_r);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("featspace");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, grid_neighbours_follow_the_lattice);
    tcase_add_test(tc, robustness_matches_reference);
    tcase_add_test(tc, robustness_by_hand);
    tcase_add_test(tc, topology_matches_reference);
    tcase_add_test(tc, allocation_failures_leak_nothing);
    suite_add_tcase(s, tc);
    return s;
}
