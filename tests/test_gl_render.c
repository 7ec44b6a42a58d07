/* test_gl_render.c: the OSMesa renderer (daemons/common/dfq_gl_render) against lib's
 * reference dfq_world_render, which test_world checks against the Python reference: every
 * agent pixel position, random and border states, larger and non-square images, the noisy
 * sensor pipeline, and bad arguments. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_world.h"

/* GL and reference renders of s must agree exactly; returns the first differing index or -1. */
static long compare(dfq_gl_render *r, dfq_state s, float *gl, float *ref)
{
    int w = dfq_gl_render_width(r), h = dfq_gl_render_height(r), ppm = dfq_gl_render_ppm(r);
    ck_assert_int_eq(dfq_gl_render_draw(r, s, gl), 0);
    ck_assert_int_eq(dfq_world_render(s, w, h, ppm, ref), 0);
    for (long i = 0; i < (long)w * h; i++)
        if (gl[i] != ref[i])
            return i;
    return -1;
}

START_TEST(every_pixel_position_matches_reference)
{
    dfq_gl_render *r;
    ck_assert_int_eq(dfq_gl_render_create(30, 30, 5, &r), 0);
    float gl[900], ref[900];
    int checked = 0;
    for (int py = 0; py < 30; py++)
        for (int px = 0; px < 30; px++) {
            dfq_state s = {(px + 0.5) / 5.0, (py + 0.5) / 5.0};
            long d = compare(r, s, gl, ref);
            ck_assert_msg(d < 0, "state (%g,%g): pixel %ld: GL %g, reference %g", s.x, s.y, d,
                          d < 0 ? 0.0 : gl[d], d < 0 ? 0.0 : ref[d]);
            checked++;
        }
    ck_assert_int_eq(checked, 900);
    /* the images are docs/world.md's, not just equal to each other: spot checks */
    ck_assert_int_eq(dfq_gl_render_draw(r, (dfq_state){3.5, 0.5}, gl), 0);
    ck_assert_float_eq(gl[0], 0.5f);            /* wall (0,5) top-left */
    ck_assert_float_eq(gl[29 * 30 + 20], 0.25f); /* goal, bottom row */
    ck_assert_float_eq(gl[27 * 30 + 17], 1.0f);  /* agent centre (17, 2) from the bottom */
    ck_assert_float_eq(gl[27 * 30 + 19], 0.0f);
    dfq_gl_render_destroy(r);
}
END_TEST

START_TEST(random_and_border_states_match_reference)
{
    dfq_gl_render *r;
    ck_assert_int_eq(dfq_gl_render_create(30, 30, 5, &r), 0);
    float gl[900], ref[900];
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    for (int k = 0; k < 3000; k++) {
        dfq_state s = {6.0 * dfq_rng_uniform(&rng), 6.0 * dfq_rng_uniform(&rng)};
        ck_assert_msg(compare(r, s, gl, ref) < 0, "state (%.17g, %.17g)", s.x, s.y);
    }
    static const dfq_state edge[] = {{0, 0}, {5.999999, 5.999999}, {0, 5.99}, {5.99, 0}, {0.2, 0.2},
                                     {0.19999999, 0.4}, {-0.3, 1}, {6.3, 2}, {3, -0.2}, {3, 6.2},
                                     {100, 100}, {-100, 3}};
    for (size_t k = 0; k < sizeof edge / sizeof edge[0]; k++)
        ck_assert_msg(compare(r, edge[k], gl, ref) < 0, "state (%g, %g)", edge[k].x, edge[k].y);
    dfq_gl_render_destroy(r);
}
END_TEST

START_TEST(larger_and_non_square_images_match_reference)
{
    static const int sizes[][3] = {{60, 60, 10}, {80, 60, 10}, {31, 29, 5}, {12, 12, 2}, {300, 300, 50}};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        int w = sizes[k][0], h = sizes[k][1], ppm = sizes[k][2];
        dfq_gl_render *r;
        ck_assert_int_eq(dfq_gl_render_create(w, h, ppm, &r), 0);
        float *gl = malloc(sizeof(float) * w * h), *ref = malloc(sizeof(float) * w * h);
        ck_assert(gl && ref);
        dfq_rng rng;
        dfq_rng_seed(&rng, 100 + k);
        for (int i = 0; i < 200; i++) {
            dfq_state s = {6.5 * dfq_rng_uniform(&rng) - 0.2, 6.5 * dfq_rng_uniform(&rng) - 0.2};
            long d = compare(r, s, gl, ref);
            ck_assert_msg(d < 0, "%dx%d@%d state (%g,%g) pixel %ld", w, h, ppm, s.x, s.y, d);
        }
        free(gl);
        free(ref);
        dfq_gl_render_destroy(r);
    }
}
END_TEST

START_TEST(observe_is_render_noise_quantise)
{
    dfq_gl_render *r;
    ck_assert_int_eq(dfq_gl_render_create(30, 30, 5, &r), 0);
    uint8_t got[900], want[900];
    float ref[900];
    /* noise-free: the reference intensities as bytes 0, 64, 128, 255 */
    ck_assert_int_eq(dfq_gl_render_observe(r, (dfq_state){1.5, 3.5}, 0.0, NULL, got), 0);
    ck_assert_int_eq(dfq_world_render((dfq_state){1.5, 3.5}, 30, 30, 5, ref), 0);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(got, want, 900);
    int seen[256] = {0};
    for (int i = 0; i < 900; i++)
        seen[got[i]] = 1;
    ck_assert(seen[0] && seen[64] && seen[128] && seen[255]);
    for (int v = 0; v < 256; v++)
        if (v != 0 && v != 64 && v != 128 && v != 255)
            ck_assert_int_eq(seen[v], 0);
    /* noisy: the same draws as lib's pipeline from the same seed */
    dfq_rng a, b;
    dfq_rng_seed(&a, 77);
    dfq_rng_seed(&b, 77);
    for (int k = 0; k < 5; k++) {
        dfq_state s = {0.5 + k, 4.5};
        ck_assert_int_eq(dfq_gl_render_observe(r, s, 0.1, &a, got), 0);
        ck_assert_int_eq(dfq_world_render(s, 30, 30, 5, ref), 0);
        dfq_world_add_noise(ref, 900, 0.1, &b);
        dfq_world_quantize(ref, 900, want);
        ck_assert_mem_eq(got, want, 900);
    }
    dfq_gl_render_destroy(r);
}
END_TEST

START_TEST(bad_arguments)
{
    dfq_gl_render *r = (dfq_gl_render *)&r;
    ck_assert_int_eq(dfq_gl_render_create(0, 30, 5, &r), DFQ_ERR_INVALID);
    ck_assert_ptr_null(r);
    ck_assert_int_eq(dfq_gl_render_create(30, -1, 5, &r), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_gl_render_create(30, 30, 0, &r), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_gl_render_create(DFQ_GL_RENDER_MAX_SIDE + 1, 30, 5, &r), DFQ_ERR_INVALID);
    dfq_gl_render_destroy(NULL);
    /* allocation failures leave nothing behind */
    long live = dfq_alloc_live();
    for (long n = 1; n <= 3; n++) {
        dfq_alloc_fail_after(n);
        int rc = dfq_gl_render_create(30, 30, 5, &r);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(r);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    /* two renderers of different sizes used in turn */
    dfq_gl_render *r1, *r2;
    ck_assert_int_eq(dfq_gl_render_create(30, 30, 5, &r1), 0);
    ck_assert_int_eq(dfq_gl_render_create(60, 60, 10, &r2), 0);
    float a[900], ref[900], *b = malloc(sizeof(float) * 3600), *bref = malloc(sizeof(float) * 3600);
    ck_assert(b && bref);
    for (int k = 0; k < 3; k++) {
        ck_assert(compare(r1, (dfq_state){1.5 + k, 3.5}, a, ref) < 0);
        ck_assert(compare(r2, (dfq_state){2.5, 4.5 - k}, b, bref) < 0);
    }
    free(b);
    free(bref);
    dfq_gl_render_destroy(r1);
    dfq_gl_render_destroy(r2);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("gl_render");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, every_pixel_position_matches_reference);
    tcase_add_test(tc, random_and_border_states_match_reference);
    tcase_add_test(tc, larger_and_non_square_images_match_reference);
    tcase_add_test(tc, observe_is_render_noise_quantise);
    tcase_add_test(tc, bad_arguments);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
