/* test_rng.c: dfq_rng against an independent Python implementation (tests/reference/
 * rng_reference.py), plus distribution checks of the derived draws. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>

#include "dfq_rng.h"

START_TEST(matches_python_reference)
{
    static const struct {
        uint64_t seed;
        uint64_t first[4];
    } cases[] = {
        {0, {0x99ec5f36cb75f2b4ULL, 0xbf6e1f784956452aULL, 0x1a5f849d4933e6e0ULL, 0x6aa594f1262d2d2cULL}},
        {1, {0xb3f2af6d0fc710c5ULL, 0x853b559647364ceaULL, 0x92f89756082a4514ULL, 0x642e1c7bc266a3a7ULL}},
        {20101, {0xb8ea6b95fce231c6ULL, 0xfdf7cc174892ab84ULL, 0x35406f1e042490a0ULL, 0xa0178c74e66c8f87ULL}},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        dfq_rng rng;
        dfq_rng_seed(&rng, cases[c].seed);
        for (int i = 0; i < 4; i++) {
            uint64_t got = dfq_rng_next(&rng);
            ck_assert_msg(got == cases[c].first[i], "seed %llu draw %d: got %016llx want %016llx",
                          (unsigned long long)cases[c].seed, i, (unsigned long long)got,
                          (unsigned long long)cases[c].first[i]);
        }
    }
}
END_TEST

START_TEST(uniform_and_below_are_in_range_and_unbiased)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 7);
    long counts[6] = {0};
    const int n = 600000;
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        double u = dfq_rng_uniform(&rng);
        ck_assert(u >= 0.0 && u < 1.0);
        sum += u;
        float f = dfq_rng_uniform_float(&rng, -2.0f, 3.0f);
        ck_assert(f >= -2.0f && f < 3.0f);
        counts[dfq_rng_below(&rng, 6)]++;
    }
    ck_assert_double_eq_tol(sum / n, 0.5, 0.002);
    for (int k = 0; k < 6; k++) /* expected 100000 each, sd ~ 290 */
        ck_assert_msg(labs(counts[k] - 100000) < 1500, "bucket %d has %ld", k, counts[k]);
    ck_assert_uint_eq(dfq_rng_below(&rng, 1), 0);
}
END_TEST

START_TEST(normal_has_unit_moments)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    const int n = 400000;
    double s1 = 0, s2 = 0, s4 = 0;
    for (int i = 0; i < n; i++) {
        double x = dfq_rng_normal(&rng);
        s1 += x;
        s2 += x * x;
        s4 += x * x * x * x;
    }
    ck_assert_double_eq_tol(s1 / n, 0.0, 0.01);
    ck_assert_double_eq_tol(s2 / n, 1.0, 0.01);
    ck_assert_double_eq_tol(s4 / n, 3.0, 0.05); /* kurtosis of a Gaussian */
}
END_TEST

START_TEST(split_streams_differ_and_repeat)
{
    dfq_rng a, b;
    dfq_rng_seed(&a, 5);
    dfq_rng_seed(&b, 5);
    dfq_rng a1 = dfq_rng_split(&a, 1), b1 = dfq_rng_split(&b, 1);
    dfq_rng a2 = dfq_rng_split(&a, 2);
    uint64_t x = dfq_rng_next(&a1);
    ck_assert_uint_eq(x, dfq_rng_next(&b1));
    ck_assert_uint_ne(x, dfq_rng_next(&a2));
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("rng");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, matches_python_reference);
    tcase_add_test(tc, uniform_and_below_are_in_range_and_unbiased);
    tcase_add_test(tc, normal_has_unit_moments);
    tcase_add_test(tc, split_streams_differ_and_repeat);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
