/* test_kernel.c: the fast kernels (dfq_kernel.h) against the portable ones, panel coverage of
 * every connection, instruction-set selection, and determinism of training.
 *
 * Stated tolerance between instruction sets (fused multiply-adds, the vector reciprocal in
 * the sigmoid and a different summation order are the only differences): on lange2010 and a
 * mixed net, outputs within 1e-5 absolute, errors within 1e-5 relative, and every gradient
 * entry within 1e-4 of the largest gradient magnitude. The portable path itself is checked
 * against numpy and central differences in test_layer.c and test_autoencoder.c. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_kernel.h"

START_TEST(isa_names_and_selection)
{
    for (int i = 0; i < 4; i++)
        ck_assert_int_eq(dfq_kernel_isa_parse(dfq_kernel_isa_name((dfq_kernel_isa)i)), i);
    ck_assert_int_eq(dfq_kernel_isa_parse("sse9"), -1);
    ck_assert_int_eq(dfq_kernel_isa_parse(NULL), -1);
    ck_assert(dfq_kernel_isa_supported(DFQ_ISA_PORTABLE));
    ck_assert_ptr_null(dfq_kernel_ops_get((dfq_kernel_isa)7));
    const char *old = getenv("DFQ_ISA"); /* the CPU's best, whatever the caller's DFQ_ISA */
    char saved[32] = "";
    if (old)
        snprintf(saved, sizeof saved, "%s", old);
    unsetenv("DFQ_ISA");
    dfq_kernel_isa best = dfq_kernel_isa_best();
    ck_assert(dfq_kernel_isa_supported(best));
    ck_assert_int_ne(best, DFQ_ISA_AUTO);
    printf("best instruction set: %s\n", dfq_kernel_isa_name(best));
    /* DFQ_ISA forces the portable path for engines created afterwards */
    setenv("DFQ_ISA", "portable", 1);
    ck_assert_int_eq(dfq_kernel_isa_best(), DFQ_ISA_PORTABLE);
    dfq_net *net = NULL;
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, "6x6,r3:4x4,2", 1), DFQ_OK);
    ck_assert_int_eq(dfq_engine_create(&engine, net, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_isa(engine), DFQ_ISA_PORTABLE);
    ck_assert_int_eq(dfq_engine_set_isa(engine, (dfq_kernel_isa)9), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_engine_set_isa(engine, best), DFQ_OK);
    ck_assert_int_eq(dfq_engine_isa(engine), best);
    setenv("DFQ_ISA", "nonsense", 1); /* unknown names fall back to the best set */
    ck_assert_int_eq(dfq_kernel_isa_best(), best);
    if (old)
        setenv("DFQ_ISA", saved, 1);
    else
        unsetenv("DFQ_ISA");
    dfq_engine_destroy(engine);
    dfq_net_destroy(net);
}
END_TEST

/* Every connection of every layer of lange2010 appears exactly once in its panels and in the
 * panels of its transpose, with the right input and output; the panels are mostly full. */
START_TEST(panels_cover_every_connection_once)
{
    dfq_net *ae = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "lange2010", 1), DFQ_OK);
    size_t conn = 0, entries = 0;
    for (int l = 0; l < ae->n_layers; l++) {
        const dfq_layer *L = &ae->layers[l];
        for (int tr = 0; tr < 2; tr++) {
            dfq_panels P;
            ck_assert_int_eq(dfq_panels_build(&P, L, tr), DFQ_OK);
            unsigned char *seen = dfq_calloc(L->n_weights, 1);
            size_t found = 0;
            for (size_t p = 0; p < P.n_panels; p++) {
                ck_assert_uint_eq((P.start[p + 1] - P.start[p]) % 4, 0);
                for (uint32_t e = P.start[p]; e < P.start[p + 1]; e++)
                    for (int r = 0; r < 4; r++) {
                        uint32_t w = P.src[4 * e + (uint32_t)r];
                        if (w == DFQ_KERNEL_NONE)
                            continue;
                        ck_assert_uint_lt(w, L->n_weights);
                        ck_assert_int_eq(seen[w], 0);
                        seen[w] = 1;
                        found++;
                        /* canonical weight w is connection w (unshared): check its ends */
                        size_t out = P.out[4 * p + (size_t)r], in = P.input[e];
                        size_t o = tr ? in : out, i = tr ? out : in;
                        ck_assert_uint_lt(o, L->n_out);
                        ck_assert(L->row_start[o] <= w && w < L->row_start[o + 1]);
                        ck_assert_uint_eq(L->row_input[w], i);
                    }
            }
            ck_assert_uint_eq(found, L->n_conn);
            if (!tr) {
                conn += L->n_conn;
                entries += 4 * P.n_entries;
            }
            dfq_free(seen);
            dfq_panels_release(&P);
        }
    }
    printf("lange2010 panels: %zu connections in %zu panel slots (%.1f %% full)\n", conn, entries,
           100.0 * (double)conn / (double)entries);
    ck_assert_uint_eq(conn, 324406);
    ck_assert_double_gt((double)conn / (double)entries, 0.75);
    dfq_net_destroy(ae);
}
END_TEST

typedef struct run_result {
    float *out, *grad;
    double error;
} run_result;

static run_result run_isa(const dfq_net *net, dfq_kernel_isa isa, const float *x, const float *t,
                          size_t count, int first_trainable, int threads)
{
    run_result r = {dfq_alloc(count * dfq_net_outputs(net) * sizeof(float)),
                    dfq_alloc(net->n_params * sizeof(float)), 0};
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, net, threads, 64), DFQ_OK);
    ck_assert_int_eq(dfq_engine_set_isa(engine, isa), DFQ_OK);
    ck_assert_int_eq(dfq_engine_forward(engine, x, count, net->n_layers, r.out), DFQ_OK);
    ck_assert_int_eq(dfq_engine_gradient(engine, x, t, count, first_trainable, r.grad, &r.error), DFQ_OK);
    dfq_engine_destroy(engine);
    return r;
}

static void compare_isas(const char *topology, int use_targets, int first_trainable)
{
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, topology, 11), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, 12);
    for (size_t k = 0; k < net->n_params; k++) /* larger weights and non-zero biases */
        net->params[k] *= 2.0f, net->params[k] += dfq_rng_uniform_float(&rng, -0.1f, 0.1f);
    size_t count = 77, n_in = dfq_net_inputs(net), n_out = dfq_net_outputs(net);
    float *x = dfq_alloc(count * n_in * sizeof *x), *t = dfq_alloc(count * n_out * sizeof *t);
    for (size_t i = 0; i < count * n_in; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    for (size_t i = 0; i < count * n_out; i++)
        t[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    run_result ref = run_isa(net, DFQ_ISA_PORTABLE, x, use_targets ? t : NULL, count, first_trainable, 1);
    double largest = 0;
    for (size_t k = 0; k < net->n_params; k++)
        largest = fmax(largest, fabs(ref.grad[k]));
    ck_assert_double_gt(largest, 0.0);
    for (int isa = DFQ_ISA_AVX2; isa <= DFQ_ISA_AVX512; isa++) {
        if (!dfq_kernel_isa_supported((dfq_kernel_isa)isa))
            continue;
        run_result r = run_isa(net, (dfq_kernel_isa)isa, x, use_targets ? t : NULL, count, first_trainable, 2);
        double dy = 0, dg = 0;
        for (size_t i = 0; i < count * n_out; i++)
            dy = fmax(dy, fabs(r.out[i] - ref.out[i]));
        for (size_t k = 0; k < net->n_params; k++)
            dg = fmax(dg, fabs(r.grad[k] - ref.grad[k]));
        for (size_t k = 0; k < net->param_offset[first_trainable]; k++)
            ck_assert(r.grad[k] == 0.0f);
        printf("%s %s vs portable: max |dy| %.2e, |dE|/E %.2e, max |dgrad| %.2e of %.3e\n", topology,
               dfq_kernel_isa_name((dfq_kernel_isa)isa), dy, fabs(r.error - ref.error) / ref.error, dg, largest);
        ck_assert_double_le(dy, 1e-5);
        ck_assert_double_le(fabs(r.error - ref.error), 1e-5 * ref.error);
        ck_assert_double_le(dg, 1e-4 * largest);
        dfq_free(r.out);
        dfq_free(r.grad);
    }
    dfq_free(ref.out);
    dfq_free(ref.grad);
    dfq_free(x);
    dfq_free(t);
    dfq_net_destroy(net);
}

START_TEST(fast_kernels_match_portable_lange2010)
{
    compare_isas("lange2010", 0, 0);
}
END_TEST

START_TEST(fast_kernels_match_portable_mixed)
{
    compare_isas("13x11,r5:7x6,c3:5x5,9,3", 1, 1);
    compare_isas("5x4,c3:9x7,r3:17x2,3", 0, 0);
}
END_TEST

/* Same seed, same threads: bit-identical training, also across repeated engines. */
START_TEST(training_is_bit_identical_for_equal_threads)
{
    size_t count = 150;
    float *x = dfq_alloc(count * 900 * sizeof *x);
    dfq_rng rng;
    dfq_rng_seed(&rng, 21);
    for (size_t i = 0; i < count * 900; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    for (int threads = 1; threads <= 2; threads++) {
        dfq_net *a[2];
        double err[2];
        for (int run = 0; run < 2; run++) {
            ck_assert_int_eq(dfq_autoencoder_create(&a[run], "lange2010", 4), DFQ_OK);
            dfq_engine *engine = NULL;
            ck_assert_int_eq(dfq_engine_create(&engine, a[run], threads, 64), DFQ_OK);
            dfq_train_config cfg;
            dfq_train_config_default(&cfg);
            cfg.epochs = 3;
            ck_assert_int_eq(dfq_train_rprop(engine, a[run], &cfg, x, NULL, count, NULL, &err[run]), DFQ_OK);
            dfq_engine_destroy(engine);
        }
        ck_assert(err[0] == err[1]);
        ck_assert_int_eq(memcmp(a[0]->params, a[1]->params, a[0]->n_params * sizeof(float)), 0);
        dfq_net *init = NULL;
        ck_assert_int_eq(dfq_autoencoder_create(&init, "lange2010", 4), DFQ_OK);
        ck_assert_int_ne(memcmp(init->params, a[0]->params, init->n_params * sizeof(float)), 0);
        dfq_net_destroy(init);
        dfq_net_destroy(a[0]);
        dfq_net_destroy(a[1]);
    }
    dfq_free(x);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("kernel");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, isa_names_and_selection);
    tcase_add_test(tc, panels_cover_every_connection_once);
    tcase_add_test(tc, fast_kernels_match_portable_lange2010);
    tcase_add_test(tc, fast_kernels_match_portable_mixed);
    tcase_add_test(tc, training_is_bit_identical_for_equal_threads);
    suite_add_tcase(s, tc);
    return s;
}
