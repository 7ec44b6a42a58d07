/* test_report.c: tools/common/dfq_report, the run folders' shared reading and pictures:
 * curve.csv's evaluations read back as written (the header skipped, a missing file an error
 * with nothing allocated), its change columns read strictly (each refusal at its line, a row
 * a kill cut left out) or leniently (unreadable rows skipped), the code box of a
 * value-function picture (exact bounds; a collapsed or empty side widened to 1e-3 about its
 * middle only to draw it), the value function of a feature space collapsed to a point (the
 * value learnt there in every cell, not NaN), the
 * feature space refused for a sensor whose images are not the policy's inputs, the scatter's
 * CSV (free cells numbered by the 6 x 6 tiling, wall cells -1, states that are not finite
 * skipped), and a task's own pictures after three slot-car episodes with velocity features:
 * one CSV row per stored observation, the recorded true states those of the stored images
 * (each image rendered again from its state; every step's distance the mean of its two speeds
 * times the step time; every episode opens at its start) and V that of the policy acting on
 * the images. */
#include "dfq_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_act.h"
#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_geometry.h"
#include "dfq_loop.h"
#include "dfq_report.h"
#include "dfq_rundir.h"
#include "dfq_slotcar.h"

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
    dfq_free(x);
    dfq_free(y);
    unlink(path);
    ck_assert_int_lt(dfq_report_read_curve(path, &x, &y, &n), 0);
    ck_assert_ptr_null(x);
    ck_assert_ptr_null(y);
    ck_assert_uint_eq(n, 0);
}
END_TEST

/* The marks m [n] read are want [nwant], in order; frees m. */
static void assert_marks(dfq_plot_mark *m, size_t n, const dfq_plot_mark *want, size_t nwant)
{
    ck_assert_uint_eq(n, nwant);
    for (size_t k = 0; k < n; k++) {
        ck_assert_double_eq(m[k].x, want[k].x);
        ck_assert_int_eq(m[k].kind, want[k].kind);
    }
    dfq_free(m);
}

START_TEST(changes_of_feature_space_are_read_as_marks)
{
    char path[256], updates[256];
    temp_path(path, sizeof path, "marks-curve.csv");
    temp_path(updates, sizeof updates, "marks-updates.csv");
    /* dfq-experiment's curve: the candidate column says it all (the generation column too, but
     * a discarded candidate (-1) and a trial kept (2) only there) */
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(DFQ_RUNDIR_CURVE_HEADER_MARKED, f);
    fputs("1,-18,0,0,0,21,20,0,0.5,0\n2,-17,0,0,1,42,40,3,1.0,1\n3,-16,0,0,1,63,60,3,1.5,-1\n"
          "4,-15,0,0,2,84,80,3,2.0,1\n5,-14,0,0,1,99,95,3,2.5,-2\n6,-13,0,0,2,120,110,3,3.0,1\n"
          "7,-12,0,0,2,140,130,3,3.5,2\n",
          f);
    fclose(f);
    dfq_plot_mark *m = NULL;
    size_t n = 99;
    ck_assert_int_eq(dfq_report_read_marks(path, NULL, &m, &n), 0);
    const dfq_plot_mark want[] = {{2, DFQ_PLOT_MARK_NEW},      {3, DFQ_PLOT_MARK_DISCARDED},
                                  {4, DFQ_PLOT_MARK_NEW},      {5, DFQ_PLOT_MARK_REVERTED},
                                  {6, DFQ_PLOT_MARK_NEW},      {7, DFQ_PLOT_MARK_KEPT}};
    assert_marks(m, n, want, 6);

    /* the daemons' curve: the generation column, and the trainer's discarded candidates from
     * updates.csv at the first evaluation that covers their transitions */
    f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(DFQ_RUNDIR_CURVE_HEADER, f);
    fputs("1,-18,0,0,0,21,20,0,0.5\n2,-17,0,0,1,42,40,3,1.0\n3,-16,0,0,1,63,60,3,1.5\n"
          "4,-15,0,0,2,84,80,3,2.0\n5,-14,0,0,1,99,95,3,2.5\n",
          f);
    fclose(f);
    f = fopen(updates, "w");
    ck_assert_ptr_nonnull(f);
    fputs("update,seq,model_id,generation,trained,transferred,observations,transitions,fqi_iterations,"
          "fqi_converged,reconstruction_error,seconds_train,seconds_encode,seconds_fqi,seconds_total,"
          "model_size,model_crc,kept_previous,finetune_epochs\n",
          f);
    fputs("1,40,1,1,1,0,42,40,3,1,0.1,1,0,0,1,5,00000000,0,40\n"
          "2,58,2,1,1,0,60,58,3,1,0.1,1,0,0,1,5,00000000,1,40\n"  /* discarded: at episode 3 */
          "3,95,3,1,1,0,99,95,3,1,0.1,1,0,0,1,5,00000000,2,40\n", /* reverted: the curve has it */
          f);
    fclose(f);
    ck_assert_int_eq(dfq_report_read_marks(path, updates, &m, &n), 0);
    const dfq_plot_mark daemons[] = {{2, DFQ_PLOT_MARK_NEW}, {4, DFQ_PLOT_MARK_NEW},
                                     {5, DFQ_PLOT_MARK_REVERTED}, {3, DFQ_PLOT_MARK_DISCARDED}};
    assert_marks(m, n, daemons, 4);
    unlink(updates); /* no updates.csv: only the curve's changes */
    ck_assert_int_eq(dfq_report_read_marks(path, updates, &m, &n), 0);
    ck_assert_uint_eq(n, 3);
    dfq_free(m);
    unlink(path);
    ck_assert_int_lt(dfq_report_read_marks(path, NULL, &m, &n), 0);
    ck_assert_ptr_null(m);
    ck_assert_uint_eq(n, 0);
}
END_TEST

/* dfq_rundir_read_changes of the text `csv` in `mode`: its result, *c filled. */
static int read_changes_of(const char *csv, dfq_rundir_read_mode mode, dfq_rundir_changes *c)
{
    FILE *f = fmemopen((void *)csv, strlen(csv), "r");
    ck_assert_ptr_nonnull(f);
    int rc = dfq_rundir_read_changes(f, mode, c);
    fclose(f);
    return rc;
}

START_TEST(change_columns_are_read_strictly_or_leniently)
{
    /* a run's curve (with the refit column), its last row cut by a kill */
    const char *curve = DFQ_RUNDIR_CURVE_COLUMNS ",candidate,refit\n"
                        "1,-18,0,0,0,21,20,0,0.5,0,0\n2,-17,0,0,1,42,40,3,1.0,1,0\n3,-16,0,0,1,63,60,3,1.5,-1,1\n"
                        "4,-15,0,0,0,84,80,3,2.0,-2,0\n5,-14,0,0,0,99,95";
    dfq_rundir_changes c;
    ck_assert_int_eq(read_changes_of(curve, DFQ_RUNDIR_STRICT, &c), 0);
    ck_assert_int_eq(c.marked, 1);
    ck_assert_int_eq(c.refit, 1);
    ck_assert_uint_eq(c.columns, 11);
    ck_assert_uint_eq(c.n, 4);
    ck_assert_int_eq(c.whole, strstr(curve, "5,-14") - curve); /* where the cut row starts */
    const long want[4][4] = {{1, 0, 20, 0}, {2, 1, 40, 1}, {3, 1, 60, -1}, {4, 0, 80, -2}};
    for (size_t k = 0; k < 4; k++) {
        const dfq_rundir_change *r = &c.rows[k];
        ck_assert_int_eq(r->episode, want[k][0]);
        ck_assert_int_eq(r->generation, want[k][1]);
        ck_assert_int_eq(r->transitions, want[k][2]);
        ck_assert_int_eq(r->candidate, want[k][3]);
    }
    dfq_free(c.rows);
    /* a whole file: nothing cut */
    ck_assert_int_eq(read_changes_of(DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5\n", DFQ_RUNDIR_STRICT, &c), 0);
    ck_assert_int_eq(c.marked, 0);
    ck_assert_int_eq(c.whole, strlen(DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5\n"));
    dfq_free(c.rows);
    /* leniently: the rows without transitions skipped, and the cut row (no candidate column) */
    const char *gaps = DFQ_RUNDIR_CURVE_COLUMNS ",candidate\n"
                       "1,-18,0,0,0,21,20,0,0.5,0\n2,-17,0,0,1,42,40,3,1.0,1\n3,-16,0,0,1,63,60,3,1.5,-1\n"
                       "4,-15,0,0,0,84,,3,2.0,-2\n5,-14,0,0,0,99,95";
    ck_assert_int_eq(read_changes_of(gaps, DFQ_RUNDIR_LENIENT, &c), 0);
    ck_assert_uint_eq(c.n, 3);
    ck_assert_int_eq(c.rows[2].episode, 3);
    dfq_free(c.rows);

    /* what the strict read refuses, at which line */
    static const struct {
        const char *csv;
        size_t line;
        const char *why;
    } refused[] = {
        {"", 1, "its header is not"},
        {"round,eval_reward\n1,-18,0,0,0,21,20,0,0.5\n", 1, "its header is not"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5\n3,-18,0,0,0,21,20,0,0.5\n", 3, "the episodes do not"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,x,21,20,0,0.5\n", 2, "a row without its episode"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,2,21,20,0,0.5\n", 2, "the generation changes by more"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,-1,21,20,0,0.5\n", 2, "the generation changes by more"},
        {DFQ_RUNDIR_CURVE_HEADER_MARKED "1,-18,0,0,0,21,20,0,0.5\n", 2, "a row without its episode"},
        {DFQ_RUNDIR_CURVE_HEADER_MARKED "1,-18,0,0,1,21,20,0,0.5,-1\n", 2, "the candidate column does not"},
        {DFQ_RUNDIR_CURVE_HEADER_MARKED "1,-18,0,0,0,21,20,0,0.5,3\n", 2, "the candidate column does not"},
        /* a damaged row before whole ones: not a row a kill cut (--resume keeps every row) */
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5\n2,-20.0000,0\n3,-18,0,0,0,21,20,0,0.5\n", 3,
         "a row without its episode"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5\n2,-18,0,0,0,21,,0,0.5\n", 3, "a row without its episode"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5zz\n", 2, "a row that is not a number for each"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0,0.5,1\n", 2, "a row that is not a number for each"},
        {DFQ_RUNDIR_CURVE_HEADER "1,-18,0,0,0,21,20,0\n2,-18,0,0,0,21,20,0,0.5\n", 2,
         "a row that is not a number for each"},
        {DFQ_RUNDIR_CURVE_HEADER_MARKED "1,-18,0,0,0,21,20,0,,0\n", 2, "a row that is not a number for each"},
    };
    for (size_t k = 0; k < sizeof refused / sizeof refused[0]; k++) {
        ck_assert_int_eq(read_changes_of(refused[k].csv, DFQ_RUNDIR_STRICT, &c), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(c.rows);
        ck_assert_uint_eq(c.n, 0);
        ck_assert_uint_eq(c.bad_line, refused[k].line);
        ck_assert_msg(!strncmp(c.why, refused[k].why, strlen(refused[k].why)), "case %zu: %s", k, c.why);
    }
    /* ... and the lenient read takes: what it can read, the candidate column anywhere */
    ck_assert_int_eq(read_changes_of("episode,x,candidate\n1,-18,0,0,x,21,20,0,0.5,1\n2,-18,0,0,1,21,20,0,0.5,1\n",
                                     DFQ_RUNDIR_LENIENT, &c),
                     0);
    ck_assert_int_eq(c.marked, 1);
    ck_assert_uint_eq(c.n, 1);
    ck_assert_int_eq(c.rows[0].episode, 2);
    dfq_free(c.rows);
    ck_assert_int_eq(read_changes_of("", DFQ_RUNDIR_LENIENT, &c), 0);
    ck_assert_uint_eq(c.n, 0);
}
END_TEST

/* Writes the text `what` into DIR/models/KIND-genG(-revertedK).dfq. */
static void write_model(const char *dir, const char *kind, int k, const char *what)
{
    char path[512];
    ck_assert_int_eq(dfq_rundir_model_path(path, sizeof path, dir, kind, 2, k), 0);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(what, f);
    fclose(f);
}

/* The text of DIR/models/KIND-genG(-revertedK).dfq, "" if there is none. */
static const char *model_text(const char *dir, const char *kind, int k)
{
    static char text[64];
    char path[512];
    ck_assert_int_eq(dfq_rundir_model_path(path, sizeof path, dir, kind, 2, k), 0);
    FILE *f = fopen(path, "r");
    text[0] = '\0';
    if (f) {
        ck_assert_ptr_nonnull(fgets(text, sizeof text, f));
        fclose(f);
    }
    return text;
}

START_TEST(reverted_candidates_are_kept_again_after_a_kill)
{
    char dir[256], models[512];
    temp_path(dir, sizeof dir, "reverted");
    snprintf(models, sizeof models, "%s/models", dir);
    ck_assert_int_eq(mkdir(dir, 0755), 0);
    ck_assert_int_eq(mkdir(models, 0755), 0);
    write_model(dir, "autoencoder", 0, "a1");
    write_model(dir, "policy", 0, "p1");
    ck_assert_int_eq(dfq_rundir_keep_reverted("test", dir, 2), 0);
    ck_assert_str_eq(model_text(dir, "autoencoder", 1), "a1");
    ck_assert_str_eq(model_text(dir, "policy", 1), "p1");
    /* the same revert again (its episode computed again after a kill): nothing to do */
    ck_assert_int_eq(dfq_rundir_keep_reverted("test", dir, 2), 0);
    ck_assert_str_eq(model_text(dir, "autoencoder", 1), "a1");
    ck_assert_str_eq(model_text(dir, "policy", 1), "p1");
    ck_assert_str_eq(model_text(dir, "autoencoder", 2), "");
    /* the next candidate of generation 2 reverted: its own K; a kill between its renames */
    write_model(dir, "autoencoder", 0, "a2");
    write_model(dir, "policy", 0, "p2");
    ck_assert_int_eq(dfq_rundir_keep_reverted("test", dir, 2), 0);
    ck_assert_str_eq(model_text(dir, "autoencoder", 2), "a2");
    ck_assert_str_eq(model_text(dir, "policy", 2), "p2");
    write_model(dir, "autoencoder", 3, "a3"); /* the autoencoder renamed, the policy not */
    write_model(dir, "policy", 0, "p3");
    ck_assert_int_eq(dfq_rundir_keep_reverted("test", dir, 2), 0);
    ck_assert_str_eq(model_text(dir, "policy", 3), "p3");
    ck_assert_str_eq(model_text(dir, "policy", 0), "");
    ck_assert_str_eq(model_text(dir, "autoencoder", 4), "");
    /* no candidate at all: an error */
    ck_assert_int_eq(dfq_rundir_keep_reverted("test", models, 2), 1);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -r '%s'", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

START_TEST(code_box_is_exact_and_widened_to_draw)
{
    const float codes[] = {0.25f, 0.5f, -0.75f, 0.5f, 0.125f, 0.5f}; /* z2 collapsed at 0.5 */
    float lo[2], hi[2];
    dfq_report_code_box(codes, 3, lo, hi);
    ck_assert_float_eq(lo[0], -0.75f);
    ck_assert_float_eq(hi[0], 0.25f);
    ck_assert_float_eq(lo[1], 0.5f); /* the raster samples the collapsed side itself */
    ck_assert_float_eq(hi[1], 0.5f);
    dfq_report_code_box(codes, 0, lo, hi); /* no codes: the point 0.5, 0.5 */
    for (int j = 0; j < 2; j++) {
        ck_assert_float_eq(lo[j], 0.5f);
        ck_assert_float_eq(hi[j], 0.5f);
    }
    float l[2] = {2.0f, -1.0f}, h[2] = {2.0004f, 3.0f};
    dfq_report_box_widen(l, h);
    ck_assert_float_eq(l[0], 0.5f * (2.0f + 2.0004f) - 5e-4f);
    ck_assert_float_eq(h[0], 0.5f * (2.0f + 2.0004f) + 5e-4f);
    ck_assert_float_eq(l[1], -1.0f);
    ck_assert_float_eq(h[1], 3.0f);
}
END_TEST

/* Every code at one point, as a short run's encoder may leave them: the loop's grid is fitted
 * to a box 1e-6 wide about it (dfq_geometry), far inside the 1e-3 the picture is drawn over.
 * The raster samples the codes' own box, so every cell has the value learnt at the point
 * (two terminal transitions: V = max(-1, -3)), and the picture is still drawn. */
START_TEST(value_function_of_a_collapsed_feature_space)
{
    const float point[2] = {0.3f, 0.7f};
    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    ck_assert_int_eq(cfg.approximator, DFQ_APPROX_GRID);
    dfq_rng rng;
    dfq_rng_seed(&rng, 1);
    dfq_approx *q;
    ck_assert_int_eq(dfq_geometry_fit(&cfg, point, 1, 2, &rng, NULL, &q), 0);
    dfq_fqi_transitions *set;
    ck_assert_int_eq(dfq_fqi_transitions_create(&set, 2, 2), 0);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, point, 0, -1.0, point, DFQ_FQI_TERMINAL), 0);
    ck_assert_int_eq(dfq_fqi_transitions_add(set, point, 1, -3.0, point, DFQ_FQI_TERMINAL), 0);
    ck_assert_int_eq(dfq_fqi_solve(q, set, NULL, NULL), 0);
    float lo[2], hi[2];
    dfq_report_code_box(point, 1, lo, hi);
    char csv[256], png[256];
    temp_path(csv, sizeof csv, "value.csv");
    temp_path(png, sizeof png, "value.png");
    ck_assert_int_eq(dfq_report_value_function(q, lo, hi, 100, "t", csv, png), 0);
    FILE *f = fopen(csv, "r");
    ck_assert_ptr_nonnull(f);
    char cell[32];
    size_t cells = 0;
    while (fscanf(f, "%31[^,\n]%*c", cell) == 1) {
        ck_assert_str_eq(cell, "-1.0000");
        cells++;
    }
    fclose(f);
    ck_assert_uint_eq(cells, 100 * 100);
    ck_assert_int_eq(access(png, R_OK), 0);
    unlink(csv);
    unlink(png);
    png[strlen(png) - 3] = '\0';
    strcat(png, "svg");
    unlink(png);
    dfq_fqi_transitions_destroy(set);
    dfq_approx_destroy(q);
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

/* The rows "observation,a,b,c" of a CSV after its header into rows [cap][3]; their count. */
static size_t read_rows(const char *path, const char *header, double (*rows)[3], size_t cap)
{
    FILE *f = fopen(path, "r");
    ck_assert_msg(f != NULL, "%s missing", path);
    char line[256];
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    ck_assert_str_eq(line, header);
    size_t n = 0, id;
    while (fgets(line, sizeof line, f)) {
        ck_assert_uint_lt(n, cap);
        ck_assert_int_eq(sscanf(line, "%zu,%lf,%lf,%lf", &id, &rows[n][0], &rows[n][1], &rows[n][2]), 4);
        ck_assert_uint_eq(id, n);
        n++;
    }
    fclose(f);
    return n;
}

enum { CAR_EPISODES = 3, MAX_OBS = 3 * 101 };

START_TEST(task_pictures_follow_the_stored_observations)
{
    const dfq_task *car = dfq_task_slotcar();
    dfq_sensor sensor = dfq_slotcar_sensor(0.0);
    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    snprintf(cfg.topology, sizeof cfg.topology, "48x32,20,2");
    cfg.first_training = 60;
    cfg.autoencoder.pretrain_epochs = 30;
    cfg.autoencoder.finetune_epochs = 30;
    cfg.autoencoder.threads = 1;
    cfg.velocity = 1;
    cfg.approximator = DFQ_APPROX_KERNEL; /* V varies with every feature, the velocity ones too */
    cfg.seed = 3;
    dfq_loop *loop;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), 0);
    dfq_policy *policy;
    ck_assert_int_eq(dfq_policy_create(&policy, dfq_loop_encoder(loop), NULL, cfg.actions, 1), 0);
    dfq_report_states st;
    dfq_report_states_init(&st, car->state_dim, car->state_names);
    dfq_sensor recording = dfq_report_states_sensor(&st, &sensor);
    dfq_rng world, act;
    dfq_rng_seed(&world, 5);
    dfq_rng_seed(&act, 6);
    size_t first[CAR_EPISODES + 1] = {0}; /* each episode's first observation */
    dfq_task_state starts[CAR_EPISODES];
    for (int e = 0; e < CAR_EPISODES; e++) {
        car->random_start(car, &world, &starts[e]);
        ck_assert_int_eq(dfq_act_episode(loop, policy, car, &recording, &starts[e], 0.2, &world, &act, NULL), 0);
        ck_assert_int_eq(dfq_report_states_episode(&st, dfq_loop_observations(loop)), 0);
        first[e + 1] = dfq_loop_observations(loop);
        ck_assert_int_eq(dfq_loop_update(loop, NULL), 0);
        dfq_policy_destroy(policy);
        ck_assert_int_eq(dfq_policy_create(&policy, dfq_loop_encoder(loop), dfq_loop_qfunction(loop), cfg.actions, 1), 0);
    }
    size_t n = dfq_loop_observations(loop), encoded;
    const float *codes = dfq_loop_codes(loop, &encoded);
    ck_assert_uint_eq(st.n, n);
    ck_assert_uint_eq(encoded, n);
    ck_assert_int_ge(dfq_loop_generation(loop), 1);
    ck_assert_uint_eq(dfq_approx_dim(dfq_loop_qfunction(loop)), 4); /* (z, z - z_prev) */
    char dir[256], path[512];
    temp_path(dir, sizeof dir, "task");
    ck_assert_int_eq(mkdir(dir, 0755), 0);
    ck_assert_int_eq(dfq_report_task_pictures(dir, &st, codes, 2, dfq_loop_qfunction(loop), 1), 0);
    static double pos[MAX_OBS][3], speed[MAX_OBS][3], value[MAX_OBS][3];
    ck_assert_uint_le(n, MAX_OBS);
    snprintf(path, sizeof path, "%s/feature_space_position.csv", dir);
    ck_assert_uint_eq(read_rows(path, "observation,z1,z2,position\n", pos, MAX_OBS), n);
    snprintf(path, sizeof path, "%s/feature_space_speed.csv", dir);
    ck_assert_uint_eq(read_rows(path, "observation,z1,z2,speed\n", speed, MAX_OBS), n);
    snprintf(path, sizeof path, "%s/value_function.csv", dir);
    ck_assert_uint_eq(read_rows(path, "observation,position,speed,V\n", value, MAX_OBS), n);
    const size_t px = (size_t)sensor.width * (size_t)sensor.height;
    uint8_t image[DFQ_SLOTCAR_IMAGE_WIDTH * DFQ_SLOTCAR_IMAGE_HEIGHT];
    float prev[2], code[2];
    size_t finite = 0, moving = 0, velocity_matters = 0;
    dfq_rng unused;
    dfq_rng_seed(&unused, 1);
    for (int e = 0; e < CAR_EPISODES; e++)
        for (size_t k = first[e]; k < first[e + 1]; k++) {
            const double *s = st.v + 2 * k;
            /* the state is the stored image's: rendered again it gives the same bytes */
            dfq_task_state ts = {{s[0], s[1]}};
            ck_assert_int_eq(sensor.observe(&sensor, &ts, &unused, image), 0);
            ck_assert_int_eq(memcmp(image, dfq_loop_observation(loop, k), px), 0);
            if (k == first[e]) { /* the episode's start, both numbers */
                ck_assert_double_eq_tol(s[0], starts[e].v[0], 1e-12);
                ck_assert_double_eq_tol(s[1], starts[e].v[1], 1e-12);
            } else { /* the step's distance: the mean of the two speeds times 0.1 s */
                double d = fmod(s[0] - s[-2] + dfq_slotcar_length(), dfq_slotcar_length());
                ck_assert_double_eq_tol(d, 0.5 * (s[-1] + s[1]) * DFQ_SLOTCAR_DT, 1e-9);
                moving += d > 1e-3;
            }
            ck_assert_double_eq_tol(pos[k][2], s[0], 1e-6);
            ck_assert_double_eq_tol(speed[k][2], s[1], 1e-6);
            ck_assert_double_eq_tol(value[k][0], s[0], 1e-6);
            ck_assert_double_eq_tol(value[k][1], s[1], 1e-6);
            ck_assert_double_eq_tol(pos[k][0], codes[2 * k], 1e-6);
            ck_assert_double_eq_tol(speed[k][1], codes[2 * k + 1], 1e-6);
            /* V as the policy computes it acting on the image after its predecessor's */
            int a;
            double v;
            ck_assert_int_eq(dfq_policy_act_after(policy, dfq_loop_observation(loop, k), k == first[e] ? NULL : prev,
                                                  1, 0.0, &unused, &a, code, &v), 0);
            double v0;
            ck_assert_int_eq(dfq_policy_act_after(policy, dfq_loop_observation(loop, k), NULL, 1, 0.0, &unused, &a,
                                                  code, &v0), 0);
            memcpy(prev, code, sizeof prev);
            velocity_matters += v0 != v;
            if (!isnan(value[k][2])) {
                ck_assert_double_eq_tol(value[k][2], v, 1e-5);
                finite++;
            }
        }
    ck_assert_uint_gt(finite, n / 2);
    ck_assert_uint_gt(moving, n / 2);
    ck_assert_uint_gt(velocity_matters, n / 10); /* (the check of V sees the velocity features) */
    const char *pictures[] = {"feature_space_position", "feature_space_speed", "value_function"};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            snprintf(path, sizeof path, "%s/%s.%s", dir, pictures[i], (const char *[]){"png", "svg", "csv"}[j]);
            ck_assert_msg(access(path, R_OK) == 0, "%s missing", path);
            unlink(path);
        }
    rmdir(dir);
    dfq_report_states_free(&st);
    dfq_policy_destroy(policy);
    dfq_loop_destroy(loop);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("report");
    TCase *tc = tcase_create("report");
    tcase_add_test(tc, curve_is_read_as_written);
    tcase_add_test(tc, changes_of_feature_space_are_read_as_marks);
    tcase_add_test(tc, change_columns_are_read_strictly_or_leniently);
    tcase_add_test(tc, reverted_candidates_are_kept_again_after_a_kill);
    tcase_add_test(tc, code_box_is_exact_and_widened_to_draw);
    tcase_add_test(tc, value_function_of_a_collapsed_feature_space);
    tcase_add_test(tc, feature_space_needs_the_policys_images);
    tcase_add_test(tc, scatter_csv_numbers_cells_by_the_tiling);
    tcase_add_test(tc, task_pictures_follow_the_stored_observations);
    suite_add_tcase(s, tc);
    return s;
}
