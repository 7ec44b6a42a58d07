/* test_optics.c: the screen-filming emulation (lib/dfq_optics.c) against the independent
 * Python reference tests/reference/camera_reference.py (camera_reference.inc): plain area
 * sampling, barrel distortion, vignetting and a lighting gradient, all together, and the
 * emulation with sensor noise drawn from dfq_rng; strides; quantisation; the identity; noise
 * statistics and seeds; bad settings; allocation failures leave nothing behind. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_optics.h"
#include "dfq_world.h"

#include "reference/camera_reference.inc"

enum { IW = 40, IH = 30 };

/* the reference's test image: a ramp, a bright square, a dark column */
static void test_image(uint8_t *img, size_t stride)
{
    for (int y = 0; y < IH; y++)
        for (int x = 0; x < IW; x++) {
            int v = (x * 37 + y * 91) % 256;
            if (x >= 12 && x < 20 && y >= 8 && y < 15)
                v = 255;
            if (x == 30)
                v = 0;
            img[(size_t)y * stride + (size_t)x] = (uint8_t)v;
        }
}

static void case_config(size_t k, dfq_optics_config *c)
{
    const double *r = ref_optics_cases[k];
    *c = (dfq_optics_config){IW, IH, (int)r[0], (int)r[1], r[2], (int)r[3], r[4], r[5], r[6], r[7]};
}

START_TEST(outputs_match_the_reference)
{
    ck_assert_int_eq(ref_optics_input_size[0], IW);
    ck_assert_int_eq(ref_optics_input_size[1], IH);
    static uint8_t img[IH * 64], bytes[IW * IH];
    memset(img, 99, sizeof img);
    test_image(img, 64); /* rows 64 bytes apart: the stride is honoured */
    static float got[IW * IH], again[IW * IH];
    for (size_t k = 0; k < sizeof ref_optics_cases / sizeof ref_optics_cases[0]; k++) {
        dfq_optics_config c;
        case_config(k, &c);
        dfq_optics *o = NULL;
        ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_OK);
        dfq_rng rng, rng2;
        dfq_rng_seed(&rng, (uint64_t)ref_optics_cases[k][8]);
        rng2 = rng;
        ck_assert_int_eq(dfq_optics_apply_float(o, img, 64, &rng, got), DFQ_OK);
        double worst = 0;
        int n = c.out_width * c.out_height;
        for (int i = 0; i < n; i++)
            worst = fmax(worst, fabs(got[i] - ref_optics_out[k][i]));
        printf("optics case %zu (%dx%d, barrel %.2f, %d samples, vignetting %.2f, gradient %.2f, noise %.2f): "
               "largest difference %.2e\n", k, c.out_width, c.out_height, c.barrel, c.samples, c.vignetting,
               c.gradient, c.noise_sigma, worst);
        ck_assert_msg(worst < 1e-6, "case %zu: largest difference %g", k, worst);
        /* bytes are the quantised floats, drawing the same noise */
        ck_assert_int_eq(dfq_optics_apply(o, img, 64, &rng2, bytes), DFQ_OK);
        uint8_t want[IW * IH];
        dfq_world_quantize(got, (size_t)n, want);
        ck_assert_mem_eq(bytes, want, (size_t)n);
        /* the rng advanced by one draw per pixel exactly when there is noise */
        if (c.noise_sigma > 0) {
            dfq_rng_seed(&rng2, (uint64_t)ref_optics_cases[k][8]);
            for (int i = 0; i < n; i++)
                (void)dfq_rng_normal(&rng2);
            ck_assert(memcmp(&rng, &rng2, sizeof rng) == 0);
        }
        ck_assert_int_eq(dfq_optics_apply_float(o, img, 64, NULL, again), c.noise_sigma > 0 ? DFQ_ERR_INVALID : DFQ_OK);
        dfq_optics_destroy(o);
    }
}
END_TEST

START_TEST(one_sample_at_the_same_size_is_the_identity)
{
    uint8_t img[IW * IH], out[IW * IH];
    test_image(img, IW);
    dfq_optics_config c;
    dfq_optics_config_plain(&c, IW, IH, IW, IH);
    c.samples = 1;
    dfq_optics *o = NULL;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_OK);
    ck_assert_int_eq(dfq_optics_apply(o, img, IW, NULL, out), DFQ_OK);
    ck_assert_mem_eq(out, img, sizeof img);
    dfq_optics_destroy(o);
    /* a 4 x 4 block average of 4 x 4 blocks of one value gives the value back (plain resize) */
    static uint8_t big[IH * 4 * IW * 4];
    for (int y = 0; y < IH * 4; y++)
        for (int x = 0; x < IW * 4; x++)
            big[y * IW * 4 + x] = img[(y / 4) * IW + x / 4];
    dfq_optics_config_plain(&c, IW * 4, IH * 4, IW, IH);
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_OK);
    ck_assert_int_eq(dfq_optics_apply(o, big, IW * 4, NULL, out), DFQ_OK);
    ck_assert_mem_eq(out, img, sizeof img);
    ck_assert_int_eq(dfq_optics_config_of(o)->samples, 4);
    dfq_optics_destroy(o);
}
END_TEST

START_TEST(noise_statistics_and_seeds)
{
    enum { W = 80, H = 60, N = W * H };
    static uint8_t grey[N];
    memset(grey, 128, sizeof grey);
    dfq_optics_config c;
    dfq_optics_config_plain(&c, W, H, W, H);
    c.noise_sigma = 0.1;
    dfq_optics *o = NULL;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_OK);
    static float a[N], b[N];
    dfq_rng r1, r2;
    dfq_rng_seed(&r1, 42);
    ck_assert_int_eq(dfq_optics_apply_float(o, grey, W, &r1, a), DFQ_OK);
    double sum = 0, sq = 0;
    for (int i = 0; i < N; i++) {
        sum += a[i];
        sq += (a[i] - 128.0 / 255.0) * (a[i] - 128.0 / 255.0);
    }
    double mean = sum / N, sd = sqrt(sq / N);
    /* 4800 draws: the mean within 4 standard errors (0.1 / sqrt(4800) = 0.0014), the s.d. within 5 % */
    ck_assert_msg(fabs(mean - 128.0 / 255.0) < 0.006, "mean %g", mean);
    ck_assert_msg(fabs(sd - 0.1) < 0.005, "sd %g", sd);
    dfq_rng_seed(&r2, 42);
    ck_assert_int_eq(dfq_optics_apply_float(o, grey, W, &r2, b), DFQ_OK);
    ck_assert_mem_eq(a, b, sizeof a);
    dfq_rng_seed(&r2, 43);
    ck_assert_int_eq(dfq_optics_apply_float(o, grey, W, &r2, b), DFQ_OK);
    ck_assert(memcmp(a, b, sizeof a) != 0);
    dfq_optics_destroy(o);
}
END_TEST

START_TEST(the_emulation_defaults)
{
    dfq_optics_config c;
    dfq_optics_config_emulate(&c, 320, 240, 80, 60);
    ck_assert(c.in_width == 320 && c.in_height == 240 && c.out_width == 80 && c.out_height == 60);
    ck_assert_double_eq(c.barrel, 0.08);
    ck_assert_int_eq(c.samples, 1);
    ck_assert_double_eq(c.vignetting, 0.3);
    ck_assert_double_eq(c.gradient, 0.15);
    ck_assert_double_eq(c.angle, 30.0);
    ck_assert_double_eq(c.noise_sigma, 0.05);
    dfq_optics_config_plain(&c, 320, 240, 80, 60);
    ck_assert(c.barrel == 0 && c.samples == 4 && c.vignetting == 0 && c.gradient == 0 && c.noise_sigma == 0);
    /* vignetting and the gradient by hand: a white picture, no distortion, no noise; the
     * corner pixel (0, 0) of 80 x 60 has its centre at r^2 = (39.5^2 + 29.5^2) / 50^2 */
    static uint8_t white[320 * 240];
    memset(white, 255, sizeof white);
    c.vignetting = 0.3;
    c.gradient = 0.15;
    c.angle = 0.0; /* brighter to the right: at column 0, u' = -79 / 80 */
    dfq_optics *o = NULL;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_OK);
    static float out[80 * 60];
    ck_assert_int_eq(dfq_optics_apply_float(o, white, 320, NULL, out), DFQ_OK);
    double r2 = (39.5 * 39.5 + 29.5 * 29.5) / 2500.0;
    double want = (1 - 0.3 * r2) * (1 - 0.15 * 79.0 / 80.0);
    ck_assert_msg(fabs(out[0] - want) < 1e-6, "corner %g want %g", out[0], want);
    dfq_optics_destroy(o);
}
END_TEST

START_TEST(bad_settings_are_refused)
{
    dfq_optics_config good, c;
    dfq_optics_config_emulate(&good, 64, 48, 16, 12);
    dfq_optics *o = (dfq_optics *)&good; /* must become NULL */
    c = good;
    c.samples = 0;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    ck_assert_ptr_null(o);
    c.samples = DFQ_OPTICS_MAX_SAMPLES + 1;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.barrel = -0.1;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c.barrel = 1.5;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.vignetting = 2;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.noise_sigma = NAN;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.angle = INFINITY;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.out_width = 0;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    c = good;
    c.in_height = DFQ_OPTICS_MAX_SIDE + 1;
    ck_assert_int_eq(dfq_optics_create(&o, &c), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_create(&o, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_create(NULL, &good), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_create(&o, &good), DFQ_OK);
    uint8_t in[64 * 48] = {0}, out[16 * 12];
    dfq_rng rng;
    dfq_rng_seed(&rng, 1);
    ck_assert_int_eq(dfq_optics_apply(o, in, 63, &rng, out), DFQ_ERR_INVALID); /* stride < width */
    ck_assert_int_eq(dfq_optics_apply(o, NULL, 64, &rng, out), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_apply(o, in, 64, &rng, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_apply(NULL, in, 64, &rng, out), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_optics_apply(o, in, 64, &rng, out), DFQ_OK);
    dfq_optics_destroy(o);
    dfq_optics_destroy(NULL);
}
END_TEST

START_TEST(allocation_failures_leave_nothing)
{
    dfq_optics_config c;
    dfq_optics_config_emulate(&c, 64, 48, 16, 12);
    long live = dfq_alloc_live();
    int failures = 0;
    for (long n = 1;; n++) {
        dfq_optics *o = NULL;
        dfq_alloc_fail_after(n);
        int rc = dfq_optics_create(&o, &c);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK) {
            dfq_optics_destroy(o);
            break;
        }
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(o);
        ck_assert_int_eq(dfq_alloc_live(), live);
        failures++;
    }
    ck_assert_int_eq(failures, 3); /* the object, the samples, the gains */
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("optics");
    TCase *tc = tcase_create("optics");
    tcase_add_test(tc, outputs_match_the_reference);
    tcase_add_test(tc, one_sample_at_the_same_size_is_the_identity);
    tcase_add_test(tc, noise_statistics_and_seeds);
    tcase_add_test(tc, the_emulation_defaults);
    tcase_add_test(tc, bad_settings_are_refused);
    tcase_add_test(tc, allocation_failures_leave_nothing);
    suite_add_tcase(s, tc);
    return s;
}
