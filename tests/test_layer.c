/* test_layer.c: layer geometry, the lange2010 connection count, forward/backward values
 * against an independent numpy computation, and central-difference gradient checks for every
 * layer kind. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "ref_net.h"

#include "reference/net_reference.inc"

START_TEST(window_geometry_maps_corners_to_corners)
{
    int lo, hi;
    dfq_layer_window(0, 22, 30, 9, &lo, &hi);
    ck_assert_int_eq(lo, 0);
    ck_assert_int_eq(hi, 4);
    dfq_layer_window(21, 22, 30, 9, &lo, &hi);
    ck_assert_int_eq(lo, 25);
    ck_assert_int_eq(hi, 29);
    dfq_layer_window(10, 22, 30, 9, &lo, &hi); /* centre round(10 * 29 / 21) = 14 */
    ck_assert_int_eq(lo, 10);
    ck_assert_int_eq(hi, 18);
    dfq_layer_window(1, 3, 4, 3, &lo, &hi); /* centre round(1.5) = 2 (halves round up) */
    ck_assert_int_eq(lo, 1);
    ck_assert_int_eq(hi, 3);
    dfq_layer_window(0, 1, 5, 3, &lo, &hi); /* a single output sees the middle */
    ck_assert_int_eq(lo, 1);
    ck_assert_int_eq(hi, 3);
}
END_TEST

START_TEST(lange2010_has_329212_connections)
{
    dfq_net *ae = NULL, *enc = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "lange2010", 1), DFQ_OK);
    ck_assert_int_eq(ae->n_layers, 20);
    static const size_t units[21] = {900, 900, 484, 225, 121, 113, 57, 29, 15, 8, 2,
                                     8, 15, 29, 57, 113, 121, 225, 484, 900, 900};
    size_t weights = 0, biases = 0;
    for (int l = 0; l < ae->n_layers; l++) {
        ck_assert_uint_eq(dfq_net_units(ae, l), units[l]);
        weights += ae->layers[l].n_weights;
        biases += ae->layers[l].n_out;
        int local = l < 4 || l >= 16;
        ck_assert_int_eq(ae->layers[l].spec.kind, local ? DFQ_LAYER_RECEPTIVE : DFQ_LAYER_DENSE);
    }
    ck_assert_uint_eq(dfq_net_units(ae, 20), 900);
    ck_assert_uint_eq(weights, 324406);
    ck_assert_uint_eq(biases, 4806);
    ck_assert_uint_eq(ae->n_params, 329212);
    ck_assert_int_eq(dfq_autoencoder_encoder(&enc, ae), DFQ_OK);
    ck_assert_uint_eq(enc->n_params, 141205);
    ck_assert_uint_eq(dfq_net_outputs(enc), 2);
    dfq_net_destroy(enc);
    dfq_net_destroy(ae);
}
END_TEST

static void reference_inputs(float *x)
{
    for (int b = 0; b < 3; b++)
        for (int i = 0; i < 16; i++)
            x[b * 16 + i] = (float)((7 * b + 3 * i) % 11) / 10.0f;
}

static void check_against_numpy(const char *topology, size_t n_params, double ref_error,
                                const double *ref_output, const double *ref_grad)
{
    dfq_layer_spec specs[DFQ_TOPOLOGY_MAX_LAYERS];
    int n = 0;
    ck_assert_int_eq(dfq_topology_parse(topology, specs, DFQ_TOPOLOGY_MAX_LAYERS, &n), DFQ_OK);
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_net_create(&net, specs, n), DFQ_OK);
    ck_assert_uint_eq(net->n_params, n_params);
    for (size_t k = 0; k < n_params; k++)
        net->params[k] = (float)(0.3 * sin((double)k + 1.0));
    float x[48], y[48], grad[256];
    reference_inputs(x);
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, net, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_forward(engine, x, 3, n, y), DFQ_OK);
    double worst_y = 0, worst_g = 0, largest_g = 0, error = 0;
    for (int i = 0; i < 48; i++)
        worst_y = fmax(worst_y, fabs(y[i] - ref_output[i]));
    ck_assert_int_eq(dfq_engine_gradient(engine, x, NULL, 3, 0, grad, &error), DFQ_OK);
    for (size_t k = 0; k < n_params; k++) {
        worst_g = fmax(worst_g, fabs(grad[k] - ref_grad[k]));
        largest_g = fmax(largest_g, fabs(ref_grad[k]));
    }
    printf("%s vs numpy: max |dy| %.2e, |dE| %.2e, max |dgrad| %.2e (largest %.3f)\n", topology,
           worst_y, fabs(error - ref_error), worst_g, largest_g);
    ck_assert_double_le(worst_y, 2e-6);
    ck_assert_double_le(fabs(error - ref_error), 1e-5 * ref_error);
    ck_assert_double_le(worst_g, 2e-5 * largest_g);
    dfq_engine_destroy(engine);
    dfq_net_destroy(net);
}

START_TEST(receptive_net_matches_numpy)
{
    check_against_numpy("4x4,r3:3x3,2", REF_RF_N_PARAMS, ref_rf_error, ref_rf_output, ref_rf_grad);
}
END_TEST

START_TEST(conv_net_matches_numpy)
{
    check_against_numpy("4x4,c3:3x3,2", REF_CONV_N_PARAMS, ref_conv_error, ref_conv_output,
                        ref_conv_grad);
}
END_TEST

/* Gradient check of a one-layer net towards random targets, every parameter checked. */
static void gradient_check_single(dfq_layer_spec spec, const char *name)
{
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_net_create(&net, &spec, 1), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    dfq_net_init_random(net, &rng);
    for (size_t k = 0; k < net->n_params; k++) /* biases too, and larger weights */
        net->params[k] = dfq_rng_uniform_float(&rng, -1.0f, 1.0f);
    size_t count = 5, n_in = dfq_net_inputs(net), n_out = dfq_net_outputs(net);
    float *x = dfq_alloc(count * n_in * sizeof *x), *t = dfq_alloc(count * n_out * sizeof *t);
    float *grad = dfq_alloc(net->n_params * sizeof *grad);
    for (size_t i = 0; i < count * n_in; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    for (size_t i = 0; i < count * n_out; i++)
        t[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    dfq_engine *engine = NULL;
    double error = 0;
    ck_assert_int_eq(dfq_engine_create(&engine, net, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_gradient(engine, x, t, count, 0, grad, &error), DFQ_OK);
    double ref = ref_net_error(net, x, t, count);
    double worst = ref_net_gradient_check(net, x, t, count, grad, net->n_params, NULL);
    printf("gradient check %s: %zu params, error %.6f vs ref %.6f, worst relative error %.2e\n",
           name, net->n_params, error, ref, worst);
    ck_assert_double_le(fabs(error - ref), 1e-5 * ref);
    ck_assert_double_le(worst, 1e-4);
    dfq_engine_destroy(engine);
    dfq_free(x);
    dfq_free(t);
    dfq_free(grad);
    dfq_net_destroy(net);
}

START_TEST(gradient_check_dense)
{
    gradient_check_single((dfq_layer_spec){DFQ_LAYER_DENSE, 7, 1, 5, 1, 0}, "dense 7->5");
}
END_TEST

START_TEST(gradient_check_receptive)
{
    gradient_check_single((dfq_layer_spec){DFQ_LAYER_RECEPTIVE, 6, 5, 4, 3, 3}, "receptive 6x5->4x3 w3");
}
END_TEST

START_TEST(gradient_check_conv)
{
    gradient_check_single((dfq_layer_spec){DFQ_LAYER_CONV, 6, 5, 4, 3, 3}, "conv 6x5->4x3 w3");
}
END_TEST

/* Chunking and threads change only the summation order: results agree to float precision,
 * and a repeated run with the same settings is bit-identical. */
START_TEST(chunks_and_threads_agree)
{
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, "12x12,r5:8x8,c3:6x6,10,2", 9), DFQ_OK);
    size_t count = 300, n_in = dfq_net_inputs(net);
    float *x = dfq_alloc(count * n_in * sizeof *x);
    dfq_rng rng;
    dfq_rng_seed(&rng, 4);
    for (size_t i = 0; i < count * n_in; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    float *g[3];
    double e[3];
    const int threads[3] = {1, 2, 2};
    const size_t chunks[3] = {256, 64, 64};
    for (int r = 0; r < 3; r++) {
        dfq_engine *engine = NULL;
        g[r] = dfq_alloc(net->n_params * sizeof(float));
        ck_assert_int_eq(dfq_engine_create(&engine, net, threads[r], chunks[r]), DFQ_OK);
        ck_assert_int_eq(dfq_engine_gradient(engine, x, NULL, count, 0, g[r], &e[r]), DFQ_OK);
        dfq_engine_destroy(engine);
    }
    double largest = 0, worst = 0;
    for (size_t k = 0; k < net->n_params; k++) {
        largest = fmax(largest, fabs(g[0][k]));
        worst = fmax(worst, fabs(g[0][k] - g[1][k]));
    }
    ck_assert_double_le(worst, 1e-5 * largest);
    ck_assert_double_le(fabs(e[0] - e[1]), 1e-5 * e[0]);
    ck_assert_int_eq(memcmp(g[1], g[2], net->n_params * sizeof(float)), 0);
    ck_assert(e[1] == e[2]);
    for (int r = 0; r < 3; r++)
        dfq_free(g[r]);
    dfq_free(x);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(invalid_specs_are_rejected)
{
    dfq_layer L;
    ck_assert_int_eq(dfq_layer_init(&L, &(dfq_layer_spec){DFQ_LAYER_RECEPTIVE, 6, 6, 4, 4, 4}),
                     DFQ_ERR_INVALID); /* even window */
    ck_assert_int_eq(dfq_layer_init(&L, &(dfq_layer_spec){DFQ_LAYER_DENSE, 0, 1, 4, 1, 0}),
                     DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_layer_init(&L, &(dfq_layer_spec){7, 2, 1, 4, 1, 0}), DFQ_ERR_INVALID);
    dfq_net *net = NULL;
    dfq_layer_spec chain[2] = {{DFQ_LAYER_DENSE, 4, 1, 3, 1, 0}, {DFQ_LAYER_DENSE, 4, 1, 3, 1, 0}};
    ck_assert_int_eq(dfq_net_create(&net, chain, 2), DFQ_ERR_TOPOLOGY);
    ck_assert_ptr_null(net);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("layer");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, window_geometry_maps_corners_to_corners);
    tcase_add_test(tc, lange2010_has_329212_connections);
    tcase_add_test(tc, receptive_net_matches_numpy);
    tcase_add_test(tc, conv_net_matches_numpy);
    tcase_add_test(tc, gradient_check_dense);
    tcase_add_test(tc, gradient_check_receptive);
    tcase_add_test(tc, gradient_check_conv);
    tcase_add_test(tc, chunks_and_threads_agree);
    tcase_add_test(tc, invalid_specs_are_rejected);
    suite_add_tcase(s, tc);
    return s;
}
