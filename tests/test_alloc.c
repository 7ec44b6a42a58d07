/* test_alloc.c: the replaceable allocator fails exactly when told to and counts live blocks;
 * dfq_grow doubles an array's capacity (from the first capacity given) as it is needed, keeps
 * the elements, refuses capacities whose size overflows size_t without allocating, and leaves
 * the array as it was when the allocation fails; dfq_grow_arrays grows all arrays or none. */
#include "dfq_check.h"
#include <stdint.h>
#include <stdlib.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

START_TEST(allocator_fails_on_request)
{
    long live = dfq_alloc_live();
    void *a = dfq_alloc(100);
    ck_assert_ptr_nonnull(a);
    ck_assert_uint_eq((uintptr_t)a % 64, 0);
    ck_assert_int_eq(dfq_alloc_live(), live + 1);
    dfq_alloc_fail_after(2);
    void *b = dfq_alloc(10);
    ck_assert_ptr_nonnull(b);
    ck_assert_ptr_null(dfq_alloc(10));
    ck_assert_ptr_null(dfq_calloc(3, 4));
    dfq_alloc_fail_after(0);
    unsigned char *c = dfq_calloc(5, 7);
    ck_assert_ptr_nonnull(c);
    for (int i = 0; i < 35; i++)
        ck_assert_uint_eq(c[i], 0);
    ck_assert_ptr_null(dfq_calloc(SIZE_MAX / 2, 4));
    dfq_free(a);
    dfq_free(b);
    dfq_free(c);
    dfq_free(NULL);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

/* An int array of capacity `cap` grown by dfq_grow, elements 0 .. cap - 1 holding 3 * i. */
static int *filled(size_t *cap, size_t n, size_t first)
{
    int *v = NULL;
    *cap = 0;
    ck_assert_int_eq(dfq_grow((void **)&v, cap, n, first, sizeof *v), DFQ_OK);
    for (size_t i = 0; i < *cap; i++)
        v[i] = 3 * (int)i;
    return v;
}

static void assert_filled(const int *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        ck_assert_int_eq(v[i], 3 * (int)i);
}

START_TEST(grow_doubles_and_keeps_the_elements)
{
    long live = dfq_alloc_live();
    size_t cap;
    int *v = filled(&cap, 1, 4);
    ck_assert_uint_eq(cap, 4); /* the first capacity */
    long calls = dfq_alloc_calls();
    int *same = v;
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, 4, 4, sizeof *v), DFQ_OK);
    ck_assert_ptr_eq(v, same); /* room enough: nothing happens */
    ck_assert_uint_eq(cap, 4);
    ck_assert_int_eq(dfq_alloc_calls(), calls);
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, 5, 4, sizeof *v), DFQ_OK);
    ck_assert_uint_eq(cap, 8);
    assert_filled(v, 4);
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, 100, 4, sizeof *v), DFQ_OK);
    ck_assert_uint_eq(cap, 128); /* 8 doubled until it holds 100 */
    assert_filled(v, 4);
    ck_assert_int_eq(dfq_alloc_live(), live + 1);
    dfq_free(v);

    /* appending one at a time: 1000 elements from 16 take 7 allocations (16 .. 1024) */
    v = NULL;
    cap = 0;
    calls = dfq_alloc_calls();
    for (size_t n = 0; n < 1000; n++) {
        ck_assert_int_eq(dfq_grow((void **)&v, &cap, n + 1, 16, sizeof *v), DFQ_OK);
        v[n] = 3 * (int)n;
    }
    ck_assert_uint_eq(cap, 1024);
    ck_assert_int_eq(dfq_alloc_calls() - calls, 7);
    assert_filled(v, 1000);
    dfq_free(v);

    v = filled(&cap, 3, 0); /* first 0 counts as 1 */
    ck_assert_uint_eq(cap, 4);
    dfq_free(v);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

/* A refused dfq_grow left the array v of capacity cap (filled by `filled`) as it was. */
static void assert_kept(const int *v, const int *before, size_t cap, size_t cap_before)
{
    ck_assert_ptr_eq(v, before);
    ck_assert_uint_eq(cap, cap_before);
    assert_filled(v, cap);
}

START_TEST(grow_refuses_overflowing_sizes)
{
    long live = dfq_alloc_live();
    size_t cap;
    int *v = filled(&cap, 8, 8), *before = v;
    long calls = dfq_alloc_calls();
    /* the capacity in bytes overflows: refused before any allocation */
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, SIZE_MAX / sizeof *v + 1, 8, sizeof *v),
                     DFQ_ERR_NOMEM);
    /* doubling 8 cannot reach SIZE_MAX without overflowing the count itself */
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, SIZE_MAX, 8, 1), DFQ_ERR_NOMEM);
    ck_assert_int_eq(dfq_alloc_calls(), calls);
    assert_kept(v, before, cap, 8);
    dfq_free(v);

    char *bytes = NULL; /* the largest count doubling reaches is still refused in bytes */
    size_t n = 0;
    ck_assert_int_eq(dfq_grow((void **)&bytes, &n, (SIZE_MAX / 2) + 1, 1, 2), DFQ_ERR_NOMEM);
    ck_assert_ptr_null(bytes);
    ck_assert_uint_eq(n, 0);
    ck_assert_int_eq(dfq_alloc_calls(), calls);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

START_TEST(grow_failure_leaves_the_array)
{
    long live = dfq_alloc_live();
    size_t cap;
    int *v = filled(&cap, 16, 16), *before = v;
    dfq_alloc_fail_after(1);
    int rc = dfq_grow((void **)&v, &cap, 17, 16, sizeof *v);
    dfq_alloc_fail_after(0);
    ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
    assert_kept(v, before, cap, 16);
    ck_assert_int_eq(dfq_alloc_live(), live + 1); /* the old block, nothing else */
    ck_assert_int_eq(dfq_grow((void **)&v, &cap, 17, 16, sizeof *v), DFQ_OK); /* and again */
    ck_assert_uint_eq(cap, 32);
    assert_filled(v, 16);
    dfq_free(v);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

START_TEST(grow_arrays_all_or_none)
{
    long live = dfq_alloc_live();
    size_t cap = 0;
    int *a = NULL;
    double *b = NULL, *absent = NULL;
    char *c = NULL;
    const dfq_grow_array arrays[] = {
        {(void **)&a, sizeof *a}, {NULL, sizeof *absent}, {(void **)&b, sizeof *b}, {(void **)&c, 1}};
    long calls = dfq_alloc_calls();
    ck_assert_int_eq(dfq_grow_arrays(arrays, 4, &cap, 5, 5), DFQ_OK);
    ck_assert_int_eq(dfq_alloc_calls() - calls, 3); /* the absent one is skipped */
    ck_assert_ptr_null(absent);
    ck_assert_uint_eq(cap, 5);
    for (int i = 0; i < 5; i++) {
        a[i] = i;
        b[i] = 0.5 * i;
        c[i] = (char)('a' + i);
    }
    /* the third new block fails: the first two are freed again, the old ones kept */
    int *a0 = a;
    double *b0 = b;
    char *c0 = c;
    dfq_alloc_fail_after(3);
    int rc = dfq_grow_arrays(arrays, 4, &cap, 6, 5);
    dfq_alloc_fail_after(0);
    ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
    ck_assert_ptr_eq(a, a0);
    ck_assert_ptr_eq(b, b0);
    ck_assert_ptr_eq(c, c0);
    ck_assert_uint_eq(cap, 5);
    ck_assert_int_eq(dfq_alloc_live(), live + 3);
    ck_assert_int_eq(dfq_grow_arrays(arrays, 4, &cap, 6, 5), DFQ_OK);
    ck_assert_uint_eq(cap, 10);
    for (int i = 0; i < 5; i++) {
        ck_assert_int_eq(a[i], i);
        ck_assert(b[i] == 0.5 * i);
        ck_assert_int_eq(c[i], 'a' + i);
    }
    dfq_free(a);
    dfq_free(b);
    dfq_free(c);
    ck_assert_int_eq(dfq_alloc_live(), live);
    dfq_grow_array many[DFQ_GROW_MAX_ARRAYS + 1] = {{NULL, 1}}; /* more than it takes */
    ck_assert_int_eq(dfq_grow_arrays(many, DFQ_GROW_MAX_ARRAYS + 1, &cap, 100, 5), DFQ_ERR_INVALID);
    ck_assert_uint_eq(cap, 10);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("alloc");
    TCase *alloc = tcase_create("allocator"), *grow = tcase_create("grow");
    tcase_add_test(alloc, allocator_fails_on_request);
    suite_add_tcase(s, alloc);
    tcase_add_test(grow, grow_doubles_and_keeps_the_elements);
    tcase_add_test(grow, grow_refuses_overflowing_sizes);
    tcase_add_test(grow, grow_failure_leaves_the_array);
    tcase_add_test(grow, grow_arrays_all_or_none);
    suite_add_tcase(s, grow);
    return s;
}
