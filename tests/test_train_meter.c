/* test_train_meter.c: the progress lines of a long training (tools/common/dfq_train_meter.h):
 * a line when the interval has passed, at each stage's last epoch only where asked, the
 * stage's time left from its own epochs, and a new training (its elapsed time starting
 * again) beginning the meter again. */
#include "dfq_check.h"
#include <string.h>

#include "dfq_train_meter.h"

static dfq_train_progress at(int stage, long epoch, long epochs, double elapsed)
{
    return (dfq_train_progress){stage, 2, stage == 1 ? "pre-training" : "fine-tuning", epoch, epochs,
                                0.5, elapsed};
}

START_TEST(lines_at_the_interval_and_stage_ends)
{
    dfq_train_meter m;
    char line[256];
    dfq_train_meter_init(&m, 30.0, 0);
    /* stage 1: 10 epochs, 4 s each; 30 s pass at epoch 8 (32 s) */
    int lines = 0;
    char at8[256] = "";
    for (long e = 1; e <= 10; e++) {
        dfq_train_progress p = at(1, e, 10, 4.0 * (double)e);
        int printed = dfq_train_meter_line(&m, &p, 0, line, sizeof line);
        lines += printed;
        ck_assert_int_eq(printed, e == 8);
        if (printed)
            strcpy(at8, line);
    }
    ck_assert_int_eq(lines, 1);
    /* the line of epoch 8: 4 s an epoch, 2 left: 8 s */
    ck_assert_str_eq(at8, "[pre-training 1/2] epoch 8/10  error 0.5000  elapsed 32.0 s  stage eta 8.0 s");
    /* stage 2 starts at 40 s: its estimate counts only its own epochs (1 s each) */
    dfq_train_meter_init(&m, 30.0, 0);
    dfq_train_progress q = at(1, 10, 10, 40.0);
    dfq_train_meter_line(&m, &q, 0, line, sizeof line);
    long printed_at[4], n = 0;
    for (long e = 1; e <= 100; e++) {
        q = at(2, e, 100, 40.0 + (double)e);
        if (dfq_train_meter_line(&m, &q, 0, line, sizeof line)) {
            ck_assert_int_lt(n, 4);
            printed_at[n++] = e;
            if (e == 30) /* 70 s: 30 s after the line at 40 s; 1 s an epoch, 70 left */
                ck_assert_str_eq(line, "[fine-tuning 2/2] epoch 30/100  error 0.5000  elapsed 70.0 s  stage eta 70.0 s");
        }
    }
    ck_assert_int_eq(n, 3); /* 70, 100 and 130 s */
    ck_assert(printed_at[0] == 30 && printed_at[1] == 60 && printed_at[2] == 90);
    /* stage ends where asked; force */
    dfq_train_meter_init(&m, 1000.0, 1);
    q = at(1, 9, 10, 1.0);
    ck_assert(!dfq_train_meter_line(&m, &q, 0, line, sizeof line));
    ck_assert(dfq_train_meter_line(&m, &q, 1, line, sizeof line));
    q = at(1, 10, 10, 2.0);
    ck_assert(dfq_train_meter_line(&m, &q, 0, line, sizeof line));
}
END_TEST

START_TEST(a_new_training_begins_again)
{
    dfq_train_meter m;
    char line[256];
    dfq_train_meter_init(&m, 30.0, 0);
    dfq_train_progress p = at(2, 50, 100, 100.0);
    ck_assert(dfq_train_meter_line(&m, &p, 0, line, sizeof line)); /* 100 s after 0 */
    /* the next training: elapsed from 0 again, the same stage number */
    p = at(2, 1, 100, 2.0);
    ck_assert(!dfq_train_meter_line(&m, &p, 0, line, sizeof line));
    p = at(2, 20, 100, 40.0);
    ck_assert(dfq_train_meter_line(&m, &p, 0, line, sizeof line));
    /* the stage was first seen at 2 s (epoch 1) in the new training: 38 s for 19 epochs, 80
     * left */
    ck_assert_str_eq(line, "[fine-tuning 2/2] epoch 20/100  error 0.5000  elapsed 40.0 s  stage eta 160.0 s");
}
END_TEST

/* A short training that printed nothing, then a long one in the same stage (a warm-started
 * generation fine-tunes only): the second's estimate counts its own epochs only. */
START_TEST(a_new_training_after_a_silent_one)
{
    dfq_train_meter m;
    char line[256];
    dfq_train_meter_init(&m, 30.0, 0);
    dfq_train_progress p;
    for (long e = 1; e <= 10; e++) {
        p = at(2, e, 10, 10.0 + (double)e); /* 11-20 s: no line */
        ck_assert(!dfq_train_meter_line(&m, &p, 0, line, sizeof line));
    }
    int printed = 0;
    for (long e = 1; e <= 100 && !printed; e++) {
        p = at(2, e, 100, 2.0 * (double)e); /* the next training: 2 s an epoch */
        printed = dfq_train_meter_line(&m, &p, 0, line, sizeof line);
    }
    ck_assert(printed); /* at 30 s: epoch 15, 28 s for the 14 after the first, 85 left */
    ck_assert_str_eq(line, "[fine-tuning 2/2] epoch 15/100  error 0.5000  elapsed 30.0 s  stage eta 170.0 s");
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("train_meter");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, lines_at_the_interval_and_stage_ends);
    tcase_add_test(tc, a_new_training_begins_again);
    tcase_add_test(tc, a_new_training_after_a_silent_one);
    suite_add_tcase(s, tc);
    return s;
}
