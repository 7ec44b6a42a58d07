/* test_gl_render.c: the renderer (daemons/common/dfq_gl_render) against lib's reference
 * dfq_world_render, which test_world checks against the Python reference, once for each back
 * end built (OSMesa, EGL): every agent pixel position, random and border states, larger and
 * non-square images, the noisy sensor pipeline, bad arguments and allocation failures; then
 * renderers of both back ends used in turn in one process, and the choice by DFQ_GL. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_world.h"

/* The back ends built into this test, the loop tests' _i indexes them. */
static dfq_gl_backend backends[2];
static int num_backends;

/* A renderer of back end backends[i] (asserted to be that one). */
static dfq_gl_render *make(int i, int w, int h, int ppm)
{
    dfq_gl_render *r;
    int rc = dfq_gl_render_create_with(backends[i], w, h, ppm, &r);
    ck_assert_msg(rc == 0, "%s %dx%d@%d: %s", dfq_gl_backend_name(backends[i]), w, h, ppm,
                  dfq_strerror(rc));
    ck_assert_int_eq(dfq_gl_render_backend(r), backends[i]);
    return r;
}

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
    dfq_gl_render *r = make(_i, 30, 30, 5);
    float gl[900], ref[900];
    int checked = 0;
    for (int py = 0; py < 30; py++)
        for (int px = 0; px < 30; px++) {
            dfq_state s = {(px + 0.5) / 5.0, (py + 0.5) / 5.0};
            long d = compare(r, s, gl, ref);
            ck_assert_msg(d < 0, "%s: state (%g,%g): pixel %ld: GL %g, reference %g",
                          dfq_gl_backend_name(backends[_i]), s.x, s.y, d,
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
    dfq_gl_render *r = make(_i, 30, 30, 5);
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
        dfq_gl_render *r = make(_i, w, h, ppm);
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
    dfq_gl_render *r = make(_i, 30, 30, 5);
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

START_TEST(bad_arguments_and_allocation_failures)
{
    dfq_gl_backend b = backends[_i];
    dfq_gl_render *r = (dfq_gl_render *)&r;
    ck_assert_int_eq(dfq_gl_render_create_with(b, 0, 30, 5, &r), DFQ_ERR_INVALID);
    ck_assert_ptr_null(r);
    ck_assert_int_eq(dfq_gl_render_create_with(b, 30, -1, 5, &r), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_gl_render_create_with(b, 30, 30, 0, &r), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_gl_render_create_with(b, DFQ_GL_RENDER_MAX_SIDE + 1, 30, 5, &r),
                     DFQ_ERR_INVALID);
    dfq_gl_render_destroy(NULL);
    /* every allocation of a create fails once: DFQ_ERR_NOMEM, nothing left behind */
    long live = dfq_alloc_live(), calls = dfq_alloc_calls();
    dfq_gl_render_destroy(make(_i, 30, 30, 5));
    long count = dfq_alloc_calls() - calls;
    ck_assert_int_ge(count, 3);
    for (long n = 1; n <= count; n++) {
        dfq_alloc_fail_after(n);
        int rc = dfq_gl_render_create_with(b, 30, 30, 5, &r);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(r);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    /* two renderers of different sizes used in turn */
    dfq_gl_render *r1 = make(_i, 30, 30, 5), *r2 = make(_i, 60, 60, 10);
    float a[900], ref[900], *big = malloc(sizeof(float) * 3600), *bigref = malloc(sizeof(float) * 3600);
    ck_assert(big && bigref);
    for (int k = 0; k < 3; k++) {
        ck_assert(compare(r1, (dfq_state){1.5 + k, 3.5}, a, ref) < 0);
        ck_assert(compare(r2, (dfq_state){2.5, 4.5 - k}, big, bigref) < 0);
    }
    free(big);
    free(bigref);
    dfq_gl_render_destroy(r1);
    dfq_gl_render_destroy(r2);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

/* (Registered when both are built.) OSMesa and EGL share Mesa's current-context slot: renderers of both, of different sizes,
 * used in turn and destroyed in between, each still draws into its own framebuffer. */
START_TEST(both_back_ends_in_one_process)
{
    dfq_gl_render *o = make(0, 30, 30, 5), *e = make(1, 60, 60, 10);
    dfq_gl_render *e2 = make(1, 31, 29, 5);
    float a[900], ref[900], *big = malloc(sizeof(float) * 3600), *bigref = malloc(sizeof(float) * 3600);
    ck_assert(big && bigref);
    for (int k = 0; k < 6; k++) {
        ck_assert_msg(compare(o, (dfq_state){0.5 + k, 3.5}, a, ref) < 0, "osmesa, round %d", k);
        ck_assert_msg(compare(e, (dfq_state){2.5, 5.5 - k}, big, bigref) < 0, "egl, round %d", k);
        if (e2)
            ck_assert_msg(compare(e2, (dfq_state){k, k}, big, bigref) < 0, "egl 2, round %d", k);
        if (k == 2) { /* the last EGL renderer but one goes; then OSMesa's is made anew */
            dfq_gl_render_destroy(e2);
            e2 = NULL;
            dfq_gl_render_destroy(o);
            o = make(0, 30, 30, 5);
        }
    }
    dfq_gl_render_destroy(e); /* no EGL renderer left for a while */
    ck_assert(compare(o, (dfq_state){4.5, 4.5}, a, ref) < 0);
    e = make(1, 30, 30, 5);
    ck_assert(compare(e, (dfq_state){1.5, 1.5}, a, ref) < 0);
    ck_assert(compare(o, (dfq_state){2.5, 0.5}, a, ref) < 0);
    free(big);
    free(bigref);
    dfq_gl_render_destroy(o);
    dfq_gl_render_destroy(e);
}
END_TEST

/* DFQ_GL=<name> |unset| empty chooses; a name of no built back end is DFQ_ERR_INVALID. */
START_TEST(dfq_gl_chooses_the_back_end)
{
    static const struct {
        const char *value; /* NULL: unset */
        dfq_gl_backend want;
    } cases[] = {{NULL, DFQ_GL_AUTO}, {"", DFQ_GL_AUTO}, {"osmesa", DFQ_GL_OSMESA},
                 {"egl", DFQ_GL_EGL}, {"EGL", DFQ_GL_AUTO}, {"vulkan", DFQ_GL_AUTO}};
    const char *saved = getenv("DFQ_GL");
    char *keep = saved ? strdup(saved) : NULL;
    dfq_gl_backend fallback = dfq_gl_backend_built(DFQ_GL_OSMESA) ? DFQ_GL_OSMESA : DFQ_GL_EGL;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        if (cases[k].value)
            setenv("DFQ_GL", cases[k].value, 1);
        else
            unsetenv("DFQ_GL");
        int default_case = !cases[k].value || !*cases[k].value;
        dfq_gl_backend want = default_case ? fallback : cases[k].want;
        int ok = want != DFQ_GL_AUTO && dfq_gl_backend_built(want);
        dfq_gl_render *r;
        int rc = dfq_gl_render_create(30, 30, 5, &r);
        ck_assert_msg(rc == (ok ? 0 : DFQ_ERR_INVALID), "DFQ_GL=%s: %d", cases[k].value, rc);
        dfq_gl_backend got;
        ck_assert_int_eq(dfq_gl_backend_resolve(DFQ_GL_AUTO, &got), ok ? 0 : DFQ_ERR_INVALID);
        if (ok) {
            ck_assert_int_eq(dfq_gl_render_backend(r), want);
            ck_assert_int_eq(got, want);
            ck_assert_str_eq(dfq_gl_backend_chosen(), dfq_gl_backend_name(want));
            dfq_gl_render_destroy(r);
        } else {
            ck_assert_ptr_null(r);
            ck_assert_int_eq(got, DFQ_GL_AUTO);
            ck_assert_ptr_nonnull(strstr(dfq_gl_backend_chosen(), "DFQ_GL names no back end"));
        }
    }
    if (keep)
        setenv("DFQ_GL", keep, 1);
    else
        unsetenv("DFQ_GL");
    free(keep);
    ck_assert_str_eq(dfq_gl_backend_name(DFQ_GL_OSMESA), "osmesa");
    ck_assert_str_eq(dfq_gl_backend_name(DFQ_GL_EGL), "egl");
    ck_assert_int_eq(dfq_gl_backend_built(DFQ_GL_AUTO), 0);
}
END_TEST

Suite *dfq_test_suite(void)
{
    static const dfq_gl_backend all[] = {DFQ_GL_OSMESA, DFQ_GL_EGL};
    for (size_t k = 0; k < 2; k++)
        if (dfq_gl_backend_built(all[k]))
            backends[num_backends++] = all[k];
    Suite *s = suite_create("gl_render");
    TCase *tc = tcase_create("core");
    tcase_add_loop_test(tc, every_pixel_position_matches_reference, 0, num_backends);
    tcase_add_loop_test(tc, random_and_border_states_match_reference, 0, num_backends);
    tcase_add_loop_test(tc, larger_and_non_square_images_match_reference, 0, num_backends);
    tcase_add_loop_test(tc, observe_is_render_noise_quantise, 0, num_backends);
    tcase_add_loop_test(tc, bad_arguments_and_allocation_failures, 0, num_backends);
    if (num_backends == 2)
        tcase_add_test(tc, both_back_ends_in_one_process);
    tcase_add_test(tc, dfq_gl_chooses_the_back_end);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
