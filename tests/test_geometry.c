/* test_geometry.c: the DFQ loop's approximator geometry refitted within a generation
 * (dfq_loop_config.refit_growth, lib/dfq_geometry): refits happen at exactly the updates whose
 * observations first exceed refit_growth x those of the last fit (a new feature space fits
 * afresh); the refitted irregular grid's centres are exactly a warm-started k-means
 * (dfq_kmeans_refine, recomputed here) of the current codes from the previous centres; the Q
 * that FQI starts from is the previous Q carried over by dfq_fqi_transfer (recomputed here,
 * with one FQI step so the start shows); the refitted regular grid is the box of the current
 * codes with the margin; with the option off nothing changes (a loop with
 * refit_growth 0 gives byte-identical models to one with the option on until its first refit);
 * a refit out of memory keeps the previous approximator and leaks nothing; invalid growth
 * factors are refused. */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_geometry.h"
#include "dfq_kmeans.h"
#include "dfq_loop.h"
#include "loop_walk.h"

static void refit_config(dfq_loop_config *cfg)
{
    small_config(cfg, 11);
    cfg->approximator = DFQ_APPROX_IRREGULAR;
    cfg->irregular_centres = 30;
    cfg->first_training = 50;
    cfg->refit_growth = 1.25;
}

static uint8_t *model_of(const dfq_loop *loop, size_t *len)
{
    uint8_t *buf = NULL;
    ck_assert_int_eq(dfq_loop_model(loop, &buf, len), DFQ_OK);
    return buf;
}

/* A loop of cfg after 50 steps of a walk from seed (w) and the update that makes generation 1. */
static dfq_loop *first_generation(const dfq_loop_config *cfg, uint64_t seed, walk *w)
{
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, cfg), DFQ_OK);
    walk_start(w, seed);
    ck_assert_int_eq(feed_walk(loop, &w->rng, &w->s, w->prev, 50), 0);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.generation, 1);
    return loop;
}

START_TEST(refits_at_the_growth_points)
{
    dfq_loop_config cfg;
    refit_config(&cfg);
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    walk w;
    walk_start(&w, 12);
    size_t fitted_at = 0, refits = 0, refit_at[8];
    while (dfq_loop_observations(loop) < 210) {
        ck_assert_int_eq(feed_walk(loop, &w.rng, &w.s, w.prev, 1), 0);
        dfq_loop_report r;
        ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
        int new_space = r.trained && !r.kept_previous;
        int due = !new_space && fitted_at > 0 && (double)r.observations > 1.25 * (double)fitted_at;
        ck_assert_msg(r.refitted == due, "at %zu observations: refitted %d, due %d (last fit at %zu)",
                      r.observations, r.refitted, due, fitted_at);
        if (new_space || r.refitted)
            fitted_at = r.observations;
        if (r.refitted) {
            ck_assert_uint_lt(refits, 8);
            refit_at[refits++] = r.observations;
            ck_assert(r.transferred); /* FQI starts from the carried Q */
        }
    }
    /* generations at 50, 100, 200 observations; refits after > 62.5, 78.1, 97.7 (the first
     * generation) and > 125, 156.3, 195.3 (the second), one observation more where a goal
     * reached mid-walk added a fresh start image */
    static const size_t want[6] = {63, 79, 99, 126, 158, 198};
    ck_assert_uint_eq(refits, 6);
    for (size_t i = 0; i < refits; i++) {
        ck_assert_uint_ge(refit_at[i], want[i]);
        ck_assert_uint_le(refit_at[i], want[i] + 2);
    }
    dfq_loop_destroy(loop);
}
END_TEST

/* The codes of every observation of the loop, as its last update encoded them. */
static const float *all_codes(const dfq_loop *loop)
{
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(loop, &encoded);
    ck_assert_uint_eq(encoded, dfq_loop_observations(loop));
    return codes;
}

START_TEST(refit_is_a_warm_kmeans_and_starts_from_the_transfer)
{
    dfq_loop_config cfg;
    refit_config(&cfg);
    cfg.fqi.max_iterations = 1; /* one step after the start: the start shows in the result */
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    walk_step steps[70];
    walk w;
    walk_start(&w, 13);
    ck_assert_int_eq(feed_walk_recorded(loop, &w.rng, &w.s, w.prev, 50, steps), 0);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.generation, 1);
    ck_assert_int_eq(r.refitted, 0);
    dfq_approx *old_q = NULL;
    ck_assert_int_eq(dfq_approx_clone(&old_q, dfq_loop_qfunction(loop)), DFQ_OK);
    ck_assert_int_eq(feed_walk_recorded(loop, &w.rng, &w.s, w.prev, 20, steps + 50), 0); /* > 62.5: due */
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.refitted, 1);
    ck_assert_int_eq(r.generation, 1);
    const dfq_approx *q = dfq_loop_qfunction(loop);
    size_t n = dfq_loop_observations(loop), k = dfq_approx_regions(q);
    ck_assert_uint_eq(k, 30);
    ck_assert_uint_eq(dfq_approx_regions(old_q), 30);
    /* the centres: k-means of the current codes from the previous centres */
    float *centres = dfq_alloc(k * 2 * sizeof *centres);
    ck_assert_ptr_nonnull(centres);
    memcpy(centres, dfq_approx_centres(old_q), k * 2 * sizeof *centres);
    dfq_kmeans_config kc;
    dfq_kmeans_config_default(&kc, k);
    kc.iterations = DFQ_GEOMETRY_REFIT_ITERATIONS;
    dfq_rng krng;
    dfq_geometry_refit_rng(cfg.seed, 1, n, &krng);
    ck_assert_int_eq(dfq_kmeans_refine(all_codes(loop), n, 2, &kc, &krng, k, centres, NULL), DFQ_OK);
    ck_assert_int_eq(memcmp(centres, dfq_approx_centres(q), k * 2 * sizeof *centres), 0);
    ck_assert_int_ne(memcmp(centres, dfq_approx_centres(old_q), k * 2 * sizeof *centres), 0);
    /* the Q-function: one FQI step from the old Q transferred into the new cells (old and
     * new features the same codes), not from Q_0 */
    size_t t_n = dfq_loop_transitions(loop);
    ck_assert_uint_eq(t_n, 70);
    dfq_fqi_transitions *set = NULL;
    ck_assert_int_eq(dfq_fqi_transitions_create(&set, 2, t_n), DFQ_OK);
    for (size_t t = 0; t < t_n; t++) {
        float from[2], to[2];
        ck_assert_int_eq(dfq_loop_transition_features(loop, t, from, to), DFQ_OK);
        ck_assert_int_eq(dfq_fqi_transitions_add(set, from, steps[t].action, steps[t].reward, to, steps[t].flags),
                         DFQ_OK);
    }
    dfq_approx *want = NULL;
    dfq_fqi *fqi = NULL;
    ck_assert_int_eq(dfq_approx_create_irregular(&want, 2, 4, k, centres), DFQ_OK);
    ck_assert_int_eq(dfq_approx_set_unhit(want, cfg.unhit), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_create(&fqi, want, set), DFQ_OK);
    ck_assert_int_eq(dfq_fqi_transfer(fqi, old_q, set, cfg.fqi.gamma), DFQ_OK);
    int rc = dfq_fqi_iterate(fqi, &cfg.fqi, NULL);
    ck_assert(rc == DFQ_OK || rc == DFQ_ERR_NOT_CONVERGED);
    size_t params = dfq_approx_params(q);
    ck_assert_uint_eq(dfq_approx_params(want), params);
    ck_assert_int_eq(memcmp(dfq_approx_theta(want), dfq_approx_theta(q), params * sizeof(double)), 0);
    dfq_fqi_reset(fqi); /* from Q_0 the same step gives another Q: the start mattered */
    rc = dfq_fqi_iterate(fqi, &cfg.fqi, NULL);
    ck_assert(rc == DFQ_OK || rc == DFQ_ERR_NOT_CONVERGED);
    ck_assert_int_ne(memcmp(dfq_approx_theta(want), dfq_approx_theta(q), params * sizeof(double)), 0);
    dfq_fqi_destroy(fqi);
    dfq_approx_destroy(want);
    dfq_free(centres);
    dfq_fqi_transitions_destroy(set);
    dfq_approx_destroy(old_q);
    dfq_loop_destroy(loop);
}
END_TEST

START_TEST(grid_refit_is_the_box_of_the_current_codes)
{
    dfq_loop_config cfg;
    refit_config(&cfg);
    cfg.approximator = DFQ_APPROX_GRID;
    walk w;
    dfq_loop *loop = first_generation(&cfg, 16, &w);
    dfq_loop_report r;
    dfq_approx *old_q = NULL;
    ck_assert_int_eq(dfq_approx_clone(&old_q, dfq_loop_qfunction(loop)), DFQ_OK);
    ck_assert_int_eq(feed_walk(loop, &w.rng, &w.s, w.prev, 40), 0);
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.refitted, 1);
    /* the box of every current code, widened by the margin on each side */
    size_t n = dfq_loop_observations(loop);
    const float *z = all_codes(loop);
    float lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int d = 0; d < 2; d++) {
            lo[d] = fminf(lo[d], z[2 * i + d]);
            hi[d] = fmaxf(hi[d], z[2 * i + d]);
        }
    for (int d = 0; d < 2; d++) {
        float width = hi[d] - lo[d], m = (float)cfg.grid_margin * width;
        lo[d] -= m;
        hi[d] = lo[d] + width + 2.0f * m;
    }
    dfq_approx *want = NULL;
    size_t cells[2] = {cfg.grid_cells, cfg.grid_cells};
    ck_assert_int_eq(dfq_approx_create_grid(&want, 2, 4, cells, lo, hi), DFQ_OK);
    size_t moved = 0;
    for (size_t i = 0; i < n; i++) {
        ck_assert_int_eq(dfq_approx_region(dfq_loop_qfunction(loop), z + 2 * i), dfq_approx_region(want, z + 2 * i));
        moved += dfq_approx_region(old_q, z + 2 * i) != dfq_approx_region(want, z + 2 * i);
    }
    ck_assert_uint_gt(moved, 0); /* the data outgrew the first box */
    dfq_approx_destroy(want);
    dfq_approx_destroy(old_q);
    dfq_loop_destroy(loop);
}
END_TEST

START_TEST(off_changes_nothing_until_the_first_refit)
{
    dfq_loop_config on, off;
    refit_config(&on);
    off = on;
    off.refit_growth = 0.0;
    dfq_loop *a = NULL, *b = NULL;
    ck_assert_int_eq(dfq_loop_create(&a, &on), DFQ_OK);
    ck_assert_int_eq(dfq_loop_create(&b, &off), DFQ_OK);
    walk wa, wb;
    walk_start(&wa, 15);
    walk_start(&wb, 15);
    int refitted = 0, compared = 0;
    while (!refitted) {
        ck_assert_int_eq(feed_walk(a, &wa.rng, &wa.s, wa.prev, 1), 0);
        ck_assert_int_eq(feed_walk(b, &wb.rng, &wb.s, wb.prev, 1), 0);
        dfq_loop_report r1, r2;
        ck_assert_int_eq(dfq_loop_update(a, &r1), DFQ_OK);
        ck_assert_int_eq(dfq_loop_update(b, &r2), DFQ_OK);
        ck_assert_int_eq(r2.refitted, 0);
        refitted = r1.refitted;
        size_t la, lb;
        uint8_t *ma = model_of(a, &la), *mb = model_of(b, &lb);
        int same = la == lb && memcmp(ma, mb, la) == 0;
        ck_assert_int_eq(same, !refitted);
        compared += !refitted && dfq_loop_qfunction(a) != NULL;
        dfq_free(ma);
        dfq_free(mb);
    }
    ck_assert_int_gt(compared, 5); /* models with Q-functions compared before the refit */
    dfq_loop_destroy(a);
    dfq_loop_destroy(b);
}
END_TEST

/* A refit that runs out of memory at any allocation keeps the previous approximator: the loop
 * goes on (the next update refits), and nothing leaks. */
START_TEST(refit_out_of_memory_keeps_the_previous_geometry)
{
    dfq_loop_config cfg;
    refit_config(&cfg);
    const long live = dfq_alloc_live();
    long n = 1;
    for (;; n++) {
        walk w;
        dfq_loop *loop = first_generation(&cfg, 17, &w);
        dfq_loop_report r;
        ck_assert_int_eq(feed_walk(loop, &w.rng, &w.s, w.prev, 20), 0);
        dfq_alloc_fail_after(n);
        int rc = dfq_loop_update(loop, &r);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK)
            ck_assert_int_eq(r.refitted, 1);
        else {
            ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
            ck_assert_ptr_nonnull(dfq_loop_qfunction(loop));
            ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK); /* the refit comes now */
            ck_assert_int_eq(r.refitted, 1);
        }
        size_t len;
        dfq_free(model_of(loop, &len));
        dfq_loop_destroy(loop);
        ck_assert_int_eq(dfq_alloc_live(), live);
        if (rc == DFQ_OK)
            break;
    }
    ck_assert_int_gt(n, 5); /* the update allocates: failures were exercised */
}
END_TEST

START_TEST(invalid_growth_is_refused)
{
    static const double bad[] = {0.5, 0.999, -1.0, NAN, INFINITY};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        dfq_loop_config cfg;
        refit_config(&cfg);
        cfg.refit_growth = bad[i];
        dfq_loop *loop = NULL;
        ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
        ck_assert_ptr_null(loop);
    }
    ck_assert_int_eq(dfq_geometry_refit_due(0.0, 1000, 10), 0);
    ck_assert_int_eq(dfq_geometry_refit_due(1.25, 125, 100), 0); /* exceeds, not reaches */
    ck_assert_int_eq(dfq_geometry_refit_due(1.25, 126, 100), 1);
    ck_assert_int_eq(dfq_geometry_refit_due(1.0, 101, 100), 1);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("geometry");
    TCase *tc = tcase_create("refit");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, refits_at_the_growth_points);
    tcase_add_test(tc, refit_is_a_warm_kmeans_and_starts_from_the_transfer);
    tcase_add_test(tc, grid_refit_is_the_box_of_the_current_codes);
    tcase_add_test(tc, off_changes_nothing_until_the_first_refit);
    tcase_add_test(tc, refit_out_of_memory_keeps_the_previous_geometry);
    tcase_add_test(tc, invalid_growth_is_refused);
    suite_add_tcase(s, tc);
    return s;
}
