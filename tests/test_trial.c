/* test_trial.c: the bookkeeping of the trial acceptance rule (--accept trial, lib/dfq_trial.h):
 * the returns of the complete episodes in a stream of stored transitions, by stamp, and the
 * verdict. The loop driven through trials is in test_loop.c. */
#include <math.h>

#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_trial.h"

START_TEST(ledger_counts_complete_episodes)
{
    dfq_trial_ledger l;
    dfq_trial_ledger_init(&l);
    /* stamp 1: -3 (3 steps, ends), a run cut after 2 steps (not counted), -1 (1 step) */
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 0, 0, -1.0, 0, 1), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 1, 1, -1.0, 0, 1), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 2, 1, -1.0, 1, 1), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 3, 0, -1.0, 0, 1), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 4, 1, -1.0, 0, 1), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 5, 0, -1.0, 1, 1), DFQ_OK);
    /* stamp 2: -2, -4, -6 (one step each); the stamp given with a continuing step is not used */
    for (int k = 0; k < 3; k++)
        ck_assert_int_eq(dfq_trial_ledger_add(&l, 6 + (size_t)k, 0, -2.0 * (k + 1), 1, 2), DFQ_OK);
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 9, 0, -10.0, 0, 3), DFQ_OK); /* open: not counted */
    ck_assert_int_eq(dfq_trial_ledger_add(&l, 10, 1, -10.0, 1, 2), DFQ_OK); /* ends the stamp-3 one */
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 1), 2);
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 2), 3);
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 3), 1);
    size_t n;
    ck_assert(dfq_trial_ledger_mean(&l, 1, 20, 0, &n) == -2.0 && n == 2);
    ck_assert(dfq_trial_ledger_mean(&l, 2, 2, 0, &n) == -3.0 && n == 2); /* the first two */
    ck_assert(dfq_trial_ledger_mean(&l, 2, 2, 1, &n) == -5.0 && n == 2); /* the last two */
    ck_assert(dfq_trial_ledger_mean(&l, 3, 5, 1, &n) == -20.0 && n == 1);
    ck_assert(isnan(dfq_trial_ledger_mean(&l, 4, 5, 1, &n)) && n == 0);
    dfq_trial_ledger_restamp(&l, 6, 7); /* every episode from transition 6 on */
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 7), 4);
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 1), 2);
    dfq_trial_ledger_free(&l);
    dfq_trial_ledger_free(NULL);
}
END_TEST

START_TEST(verdict_reverts_only_beyond_the_margin)
{
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -9.4, 1.0), 1);  /* worse */
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -6.0, 1.0), 0);  /* equal */
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -5.0, 1.0), 0);  /* better */
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -7.0, 1.0), 0);  /* worse by the margin exactly */
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -7.01, 1.0), 1);
    ck_assert_int_eq(dfq_trial_verdict(-6.0, -6.0, -0.5), 1); /* a negative margin: must gain */
    ck_assert_int_eq(dfq_trial_verdict(NAN, -9.0, 1.0), 0);
    ck_assert_int_eq(dfq_trial_verdict(-6.0, NAN, 1.0), 0);
}
END_TEST

/* 200 episodes of 2 steps: the ledger grows past its first block and keeps every one */
START_TEST(ledger_grows_and_keeps_every_episode)
{
    dfq_trial_ledger l;
    dfq_trial_ledger_init(&l);
    for (size_t e = 0; e < 200; e++) {
        ck_assert_int_eq(dfq_trial_ledger_add(&l, 2 * e, 0, -1.0, 0, (uint32_t)(e % 2)), DFQ_OK);
        ck_assert_int_eq(dfq_trial_ledger_add(&l, 2 * e + 1, 1, -(double)e, 1, 9), DFQ_OK);
    }
    ck_assert_uint_eq(l.n, 200);
    ck_assert_uint_eq(dfq_trial_ledger_count(&l, 0), 100);
    size_t n;
    /* stamp 0: episodes 0, 2, ..., 198 return -1 - e; the first five -5 on average, the last five -195 */
    ck_assert(dfq_trial_ledger_mean(&l, 0, 5, 0, &n) == -5.0 && n == 5);
    ck_assert(dfq_trial_ledger_mean(&l, 0, 5, 1, &n) == -195.0 && n == 5);
    ck_assert(dfq_trial_ledger_mean(&l, 1, 1000, 0, &n) == -101.0 && n == 100);
    dfq_trial_ledger_free(&l);
    ck_assert_uint_eq(l.n, 0);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("trial");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, ledger_counts_complete_episodes);
    tcase_add_test(tc, verdict_reverts_only_beyond_the_margin);
    tcase_add_test(tc, ledger_grows_and_keeps_every_episode);
    suite_add_tcase(s, tc);
    return s;
}
