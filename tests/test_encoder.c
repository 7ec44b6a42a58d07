/* test_encoder.c: the single-image encoder (dfq_encoder.h) against dfq_engine_forward on the
 * same network, for every instruction set and every layer path (grid, dense, generic);
 * batches, the copy of the network, and allocation failures.
 *
 * Stated tolerance: codes within 2e-6 of the engine's (sigmoid outputs in (0, 1); the two
 * differ only in summation order), and the portable and vector paths within 2e-6 of each
 * other. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_encoder.h"
#include "dfq_engine.h"
#include "dfq_error.h"

static dfq_net *make_encoder(const char *topology, uint64_t seed)
{
    dfq_net *ae = NULL, *enc = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, topology, seed), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_encoder(&enc, ae), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, seed + 100);
    for (size_t k = 0; k < enc->n_params; k++) /* larger weights, non-zero biases */
        enc->params[k] = 3.0f * enc->params[k] + dfq_rng_uniform_float(&rng, -0.2f, 0.2f);
    dfq_net_destroy(ae);
    return enc;
}

static float *random_images(size_t count, size_t n, uint64_t seed)
{
    float *x = dfq_alloc(count * n * sizeof *x);
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    for (size_t i = 0; i < count * n; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    return x;
}

static void check_against_engine(const char *topology)
{
    dfq_net *enc = make_encoder(topology, 3);
    size_t count = 20, n_in = dfq_net_inputs(enc), n_out = dfq_net_outputs(enc);
    float *x = random_images(count, n_in, 5);
    float *ref = dfq_alloc(count * n_out * sizeof *ref), *code = dfq_alloc(n_out * sizeof *code);
    float *portable = dfq_alloc(count * n_out * sizeof *portable);
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, enc, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_set_isa(engine, DFQ_ISA_PORTABLE), DFQ_OK);
    ck_assert_int_eq(dfq_engine_forward(engine, x, count, enc->n_layers, ref), DFQ_OK);
    double spread = 0; /* codes must differ between images by far more than the tolerance */
    for (size_t i = 1; i < count; i++)
        spread = fmax(spread, fabs(ref[i * n_out] - ref[0]));
    ck_assert_double_gt(spread, 4e-5);
    for (int isa = DFQ_ISA_PORTABLE; isa <= DFQ_ISA_AVX512; isa++) {
        if (!dfq_kernel_isa_supported((dfq_kernel_isa)isa))
            continue;
        dfq_encoder *e = NULL;
        ck_assert_int_eq(dfq_encoder_create(&e, enc, 1), DFQ_OK);
        ck_assert_int_eq(dfq_encoder_set_isa(e, (dfq_kernel_isa)isa), DFQ_OK);
        ck_assert_uint_eq(dfq_encoder_inputs(e), n_in);
        ck_assert_uint_eq(dfq_encoder_outputs(e), n_out);
        double worst = 0, worst_portable = 0;
        for (size_t i = 0; i < count; i++) {
            ck_assert_int_eq(dfq_encoder_encode(e, x + i * n_in, code), DFQ_OK);
            for (size_t j = 0; j < n_out; j++) {
                worst = fmax(worst, fabs(code[j] - ref[i * n_out + j]));
                if (isa == DFQ_ISA_PORTABLE)
                    portable[i * n_out + j] = code[j];
                else
                    worst_portable = fmax(worst_portable, fabs(code[j] - portable[i * n_out + j]));
            }
        }
        printf("%s encoder %s: max |code - engine| %.2e, vs portable encoder %.2e\n", topology,
               dfq_kernel_isa_name((dfq_kernel_isa)isa), worst, worst_portable);
        ck_assert_double_le(worst, 2e-6);
        ck_assert_double_le(worst_portable, 2e-6);
        dfq_encoder_destroy(e);
    }
    dfq_engine_destroy(engine);
    dfq_free(x);
    dfq_free(ref);
    dfq_free(code);
    dfq_free(portable);
    dfq_net_destroy(enc);
}

START_TEST(lange2010_codes_match_the_engine)
{
    check_against_engine("lange2010");
}
END_TEST

START_TEST(every_layer_path_matches_the_engine)
{
    check_against_engine("12x10,c3:8x7,r5:6x6,7,2");   /* grid paths, conv and receptive */
    check_against_engine("40x6,r3:36x5,r3:9x4,7,3");   /* wider than 32: generic path */
    check_against_engine("5x4,r3:9x7,c5:20x3,11,4,1"); /* upsampling windows */
}
END_TEST

START_TEST(batches_match_single_images_and_the_net_is_copied)
{
    dfq_net *enc = make_encoder("lange2010", 8);
    size_t count = 40, n_out = dfq_net_outputs(enc);
    float *x = random_images(count, 900, 9);
    float single[80], batch[80], small[10];
    dfq_encoder *e = NULL;
    ck_assert_int_eq(dfq_encoder_create(&e, enc, 2), DFQ_OK);
    for (size_t i = 0; i < count; i++)
        ck_assert_int_eq(dfq_encoder_encode(e, x + i * 900, single + i * n_out), DFQ_OK);
    ck_assert_int_eq(dfq_encoder_encode_batch(e, x, count, batch), DFQ_OK); /* the engine */
    double worst = 0;
    for (size_t i = 0; i < count * n_out; i++)
        worst = fmax(worst, fabs(single[i] - batch[i]));
    ck_assert_double_le(worst, 2e-6);
    ck_assert_int_eq(dfq_encoder_encode_batch(e, x, 5, small), DFQ_OK); /* one by one */
    ck_assert_int_eq(memcmp(small, single, sizeof small), 0);
    memset(enc->params, 0, enc->n_params * sizeof(float)); /* the encoder keeps its copy */
    ck_assert_int_eq(dfq_encoder_encode(e, x, small), DFQ_OK);
    ck_assert_int_eq(memcmp(small, single, 2 * sizeof(float)), 0);
    ck_assert_int_eq(dfq_encoder_encode(e, NULL, small), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_encoder_set_isa(e, (dfq_kernel_isa)8), DFQ_ERR_INVALID);
    dfq_encoder_destroy(e);
    dfq_encoder_destroy(NULL);
    dfq_free(x);
    dfq_net_destroy(enc);
}
END_TEST

START_TEST(allocation_failures_leave_nothing)
{
    dfq_net *enc = make_encoder("12x10,c3:8x7,r5:6x6,7,2", 4);
    long live = dfq_alloc_live();
    int failures = 0;
    for (long n = 1;; n++) {
        dfq_encoder *e = NULL;
        dfq_alloc_fail_after(n);
        int rc = dfq_encoder_create(&e, enc, 2);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK) {
            dfq_encoder_destroy(e);
            break;
        }
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(e);
        ck_assert_int_eq(dfq_alloc_live(), live);
        failures++;
    }
    ck_assert_int_gt(failures, 10);
    ck_assert_int_eq(dfq_alloc_live(), live);
    dfq_net_destroy(enc);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("encoder");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, lange2010_codes_match_the_engine);
    tcase_add_test(tc, every_layer_path_matches_the_engine);
    tcase_add_test(tc, batches_match_single_images_and_the_net_is_copied);
    tcase_add_test(tc, allocation_failures_leave_nothing);
    suite_add_tcase(s, tc);
    return s;
}
