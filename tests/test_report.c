/* test_report.c: tools/common/dfq_report, the run folders' shared reading and pictures:
 * curve.csv's evaluations read back as written (the header skipped, a missing file an error
 * with nothing allocated), the code box of a value-function picture (exact bounds; a collapsed
 * or empty side widened to 1e-3 about its middle), the feature space refused for a sensor
 * whose images are not the policy's inputs, and the scatter's CSV (free cells numbered by
 * the 6 x 6 tiling, wall cells -1, states that are not finite skipped). */
#include "dfq_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_error.h"
#include "dfq_report.h"
#include "dfq_rundir.h"

static void temp_path(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "/tmp/dfq-test-report-%ld-%s", (long)getpid(), name);
}

START_TEST(curve_is_read_as_written)
{
    char path[256];
    temp_path(path, sizeof path, "curve.csv");
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(DFQ_RUNDIR_CURVE_HEADER, f);
    fputs("1,-17.3667,6,1,0,21,20,0,0.512\n2,-5.1,30,30,1,42,40,12,1.000\n10,-20,0,0,1,63,60,9,2.5\n", f);
    fclose(f);
    double *x = NULL, *y = NULL;
    size_t n = 99;
    ck_assert_int_eq(dfq_report_read_curve(path, &x, &y, &n), 0);
    ck_assert_uint_eq(n, 3);
    ck_assert_double_eq(x[0], 1);
    ck_assert_double_eq(y[0], -17.3667);
    ck_assert_double_eq(x[1], 2);
    ck_assert_double_eq(y[1], -5.1);
    ck_assert_double_eq(x[2], 10);
    ck_assert_double_eq(y[2], -20);
    free(x);
    free(y);
    unlink(path);
    ck_assert_int_lt(dfq_report_read_curve(path, &x, &y, &n), 0);
    ck_assert_ptr_null(x);
    ck_assert_ptr_null(y);
    ck_assert_uint_eq(n, 0);
}
END_TEST

START_TEST(code_box_is_exact_or_widened)
{
    const float codes[] = {0.25f, 0.5f, -0.75f, 0.5f, 0.125f, 0.5f}; /* z2 collapsed at 0.5 */
    float lo[2], hi[2];
    dfq_report_code_box(codes, 3, lo, hi);
    ck_assert_float_eq(lo[0], -0.75f);
    ck_assert_float_eq(hi[0], 0.25f);
    ck_assert_float_eq(lo[1], 0.5f - 5e-4f);
    ck_assert_float_eq(hi[1], 0.5f + 5e-4f);
    dfq_report_code_box(codes, 0, lo, hi); /* no codes: a box about 0.5 */
    for (int j = 0; j < 2; j++) {
        ck_assert_float_eq(lo[j], 0.5f - 5e-4f);
        ck_assert_float_eq(hi[j], 0.5f + 5e-4f);
    }
    float l[2] = {2.0f, -1.0f}, h[2] = {2.0004f, 3.0f};
    dfq_report_box_widen(l, h);
    ck_assert_float_eq(l[0], 0.5f * (2.0f + 2.0004f) - 5e-4f);
    ck_assert_float_eq(h[0], 0.5f * (2.0f + 2.0004f) + 5e-4f);
    ck_assert_float_eq(l[1], -1.0f);
    ck_assert_float_eq(h[1], 3.0f);
}
END_TEST

START_TEST(feature_space_needs_the_policys_images)
{
    dfq_sensor sn = dfq_task_maze_sensor(0.0);
    ck_assert_int_eq(dfq_report_feature_space(&sn, NULL, 1, "t", NULL, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_report_feature_space(NULL, NULL, 1, "t", NULL, NULL), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(scatter_csv_numbers_cells_by_the_tiling)
{
    char path[256];
    temp_path(path, sizeof path, "scatter.csv");
    /* the CSV's cell column: row * 6 + col of a free cell (dfq_world's tiling), -1 of a wall */
    const dfq_state states[3] = {{0.5, 0.5}, {NAN, 1.0}, {5.5, 5.5}};
    const float codes[6] = {0.1f, 0.2f, 9.0f, 9.0f, 0.3f, 0.4f};
    ck_assert_int_eq(dfq_report_scatter(codes, 2, states, 3, "t", path, NULL), 0);
    FILE *f = fopen(path, "r");
    ck_assert_ptr_nonnull(f);
    char line[256];
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    ck_assert_str_eq(line, "x,y,z1,z2,cell\n");
    int want[2];
    for (int k = 0; k < 2; k++) {
        dfq_state s = states[k == 0 ? 0 : 2];
        int col, row;
        dfq_world_cell_of(s, &col, &row);
        want[k] = dfq_world_cell_is_free(col, row) ? row * DFQ_WORLD_CELLS + col : -1;
    }
    char expect[256];
    snprintf(expect, sizeof expect, "0.500,0.500,0.100000,0.200000,%d\n", want[0]);
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    ck_assert_str_eq(line, expect);
    snprintf(expect, sizeof expect, "5.500,5.500,0.300000,0.400000,%d\n", want[1]);
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    ck_assert_str_eq(line, expect);
    ck_assert_ptr_null(fgets(line, sizeof line, f)); /* the NaN state skipped */
    fclose(f);
    unlink(path);
    ck_assert_int_eq(want[0], 0); /* the corner cell (0, 0) is free: the column is not all -1 */
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("report");
    TCase *tc = tcase_create("report");
    tcase_add_test(tc, curve_is_read_as_written);
    tcase_add_test(tc, code_box_is_exact_or_widened);
    tcase_add_test(tc, feature_space_needs_the_policys_images);
    tcase_add_test(tc, scatter_csv_numbers_cells_by_the_tiling);
    suite_add_tcase(s, tc);
    return s;
}
