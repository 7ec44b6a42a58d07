/* test_evaluate_tasknet.c: task nets attached to encoders (dfq_tasknet): the combined net's
 * layout and copied parameters, the tasks' labels and scaled targets by hand, the paper's
 * nearest-centre rule, fixed training equal to training with first_trainable, adapted
 * training moving the encoder, a task that must be learnt, and allocation failures. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_tasknet.h"
#include "dfq_train.h"

/* A small encoder 4x4 -> r3 3x3 -> 2, random weights. */
static dfq_net *small_encoder(void)
{
    dfq_net *ae = NULL, *enc = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "4x4,r3:3x3,2", 5), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_encoder(&enc, ae), DFQ_OK);
    dfq_net_destroy(ae);
    return enc;
}

START_TEST(create_appends_task_layers_to_the_encoder)
{
    dfq_net *enc = small_encoder(), *net = NULL;
    const int hidden[2] = {5, 4};
    ck_assert_int_eq(dfq_tasknet_create(&net, enc, 0, hidden, 2, 3, 9), DFQ_OK);
    ck_assert_int_eq(net->n_layers, enc->n_layers + 3);
    ck_assert_uint_eq(dfq_net_inputs(net), 16);
    ck_assert_uint_eq(dfq_net_units(net, enc->n_layers), 2);
    ck_assert_uint_eq(dfq_net_units(net, enc->n_layers + 1), 5);
    ck_assert_uint_eq(dfq_net_units(net, enc->n_layers + 2), 4);
    ck_assert_uint_eq(dfq_net_outputs(net), 3);
    ck_assert_int_eq(memcmp(net->params, enc->params, enc->n_params * sizeof(float)), 0);
    /* 2-5-4-3 dense: (2*5+5) + (5*4+4) + (4*3+3) task parameters */
    ck_assert_uint_eq(net->n_params, enc->n_params + 15 + 24 + 15);
    /* Task weights within +-1/sqrt(fan-in), not all zero; biases 0. */
    const float *w = dfq_net_layer_params(net, enc->n_layers);
    int nonzero = 0;
    for (int k = 0; k < 10; k++) {
        ck_assert(fabsf(w[k]) <= 1.0f / sqrtf(2.0f) + 1e-6f);
        nonzero += w[k] != 0.0f;
    }
    ck_assert_int_ge(nonzero, 9);
    for (int k = 10; k < 15; k++)
        ck_assert(w[k] == 0.0f);
    dfq_net_destroy(net);

    /* A bare task net on 7 features. */
    ck_assert_int_eq(dfq_tasknet_create(&net, NULL, 7, hidden, 1, 1, 9), DFQ_OK);
    ck_assert_int_eq(net->n_layers, 2);
    ck_assert_uint_eq(dfq_net_inputs(net), 7);
    dfq_net_destroy(net);
    const int bad[1] = {0};
    ck_assert_int_eq(dfq_tasknet_create(&net, NULL, 7, bad, 1, 1, 9), DFQ_ERR_INVALID);
    ck_assert_ptr_null(net);
    ck_assert_int_eq(dfq_tasknet_create(&net, NULL, 0, hidden, 1, 1, 9), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_tasknet_create(&net, enc, 0, hidden, 1, 0, 9), DFQ_ERR_INVALID);
    dfq_net_destroy(enc);
}
END_TEST

START_TEST(tasks_by_hand)
{
    ck_assert_int_eq(dfq_tasknet_tile_class(0.5, 0.5, 6, 6), 0);
    ck_assert_int_eq(dfq_tasknet_tile_class(5.99, 0.2, 6, 6), 5);
    ck_assert_int_eq(dfq_tasknet_tile_class(0.2, 5.99, 6, 6), 30);
    ck_assert_int_eq(dfq_tasknet_tile_class(2.5, 3.5, 6, 6), 20);
    ck_assert_int_eq(dfq_tasknet_tile_class(6.0, 6.0, 6, 6), 35); /* clamped */
    ck_assert_int_eq(dfq_tasknet_tile_class(-1.0, 1.5, 6, 6), 6);
    ck_assert_int_eq(dfq_tasknet_tile_class(4.0, 2.5, 2, 3), 3); /* tiles of 3 m x 2 m */
    float c[72];
    dfq_tasknet_tile_centres(6, 6, c);
    ck_assert_float_eq_tol(c[0], 0.1f + 0.8f * 0.5f / 6.0f, 1e-7f);
    ck_assert_float_eq_tol(c[1], 0.1f + 0.8f * 0.5f / 6.0f, 1e-7f);
    ck_assert_float_eq_tol(c[2 * 20], 0.1f + 0.8f * 2.5f / 6.0f, 1e-7f);
    ck_assert_float_eq_tol(c[2 * 20 + 1], 0.1f + 0.8f * 3.5f / 6.0f, 1e-7f);
    ck_assert_float_eq_tol(c[71], 0.1f + 0.8f * 5.5f / 6.0f, 1e-7f);
    /* The paper's two cells: (3.5, 0.5) one step, (1.5, 0.5) nine (docs/world.md). */
    ck_assert_int_eq(dfq_tasknet_value_class(3.5, 0.5), 1);
    ck_assert_int_eq(dfq_tasknet_value_class(1.5, 0.5), 9);
    ck_assert_int_eq(dfq_tasknet_value_class(0.5, 0.5), 10);
    ck_assert_int_eq(dfq_tasknet_value_class(4.5, 0.5), 0);  /* goal */
    ck_assert_int_eq(dfq_tasknet_value_class(2.5, 0.5), -1); /* wall */
    ck_assert_int_eq(dfq_tasknet_value_class(6.5, 0.5), -1);
    float lv[DFQ_TASKNET_VALUE_LEVELS];
    dfq_tasknet_value_levels(lv);
    ck_assert_float_eq_tol(lv[0], 0.1f, 1e-7f);
    ck_assert_float_eq_tol(lv[5], 0.5f, 1e-7f);
    ck_assert_float_eq_tol(lv[10], 0.9f, 1e-7f);
}
END_TEST

START_TEST(nearest_centre_rule)
{
    const float centres[6] = {0, 0, 1, 0, 0, 1};
    const float out[10] = {0.1f, 0.1f, 0.9f, 0.2f, 0.2f, 0.6f, 0.6f, 0.6f, 0.6f, 0.59f};
    int nearest[5];
    ck_assert_int_eq(dfq_tasknet_nearest(out, 5, 2, centres, 3, nearest), DFQ_OK);
    ck_assert_int_eq(nearest[0], 0);
    ck_assert_int_eq(nearest[1], 1);
    ck_assert_int_eq(nearest[2], 2);
    ck_assert_int_eq(nearest[3], 1); /* a tie between 1 and 2 goes to the lower index */
    ck_assert_int_eq(nearest[4], 1);
    ck_assert_int_eq(dfq_tasknet_nearest(out, 5, 2, centres, 0, nearest), DFQ_ERR_INVALID);

    /* A one-layer net 2 -> 2 with y = sigmoid(x) (identity weights, zero biases): inputs
     * logit(p) give outputs p; 3 of 4 are nearest their labelled centre. */
    dfq_layer_spec spec = {DFQ_LAYER_DENSE, 2, 1, 2, 1, 0};
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_net_create(&net, &spec, 1), DFQ_OK);
    float *p = net->params;
    p[0] = 1, p[1] = 0, p[2] = 0, p[3] = 1, p[4] = 0, p[5] = 0;
    float x[8];
    const float target[8] = {0.1f, 0.1f, 0.9f, 0.2f, 0.2f, 0.6f, 0.8f, 0.8f};
    for (int k = 0; k < 8; k++)
        x[k] = logf(target[k] / (1 - target[k]));
    const int labels[4] = {0, 1, 2, 0};
    double rate = 0;
    float y[8];
    ck_assert_int_eq(dfq_tasknet_rate(net, x, labels, 4, centres, 3, 2, 1, &rate, y), DFQ_OK);
    ck_assert_double_eq_tol(rate, 0.75, 1e-12);
    ck_assert_float_eq_tol(y[2], 0.9f, 1e-5f);
    ck_assert_int_eq(dfq_tasknet_rate(net, x, labels, 4, centres, 3, 1, 1, &rate, NULL), DFQ_ERR_SIZE);
    ck_assert_int_eq(dfq_tasknet_rate(net, x, labels, 0, centres, 3, 2, 1, &rate, NULL), DFQ_ERR_EMPTY);
    const int bad_labels[4] = {0, 1, 7, -1}; /* out of range: never correct */
    ck_assert_int_eq(dfq_tasknet_rate(net, x, bad_labels, 4, centres, 3, 2, 1, &rate, NULL), DFQ_OK);
    ck_assert_double_eq_tol(rate, 0.5, 1e-12);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(moments_and_standardize)
{
    const float x0[8] = {1, 5, 2, 5, 3, 5, 4, 5};
    float x[8];
    memcpy(x, x0, sizeof x);
    double mean[2], sd[2];
    ck_assert_int_eq(dfq_tasknet_moments(x, 4, 2, mean, sd), DFQ_OK);
    ck_assert_double_eq_tol(mean[0], 2.5, 1e-12);
    ck_assert_double_eq_tol(sd[0], sqrt(1.25), 1e-12);
    ck_assert_double_eq_tol(mean[1], 5.0, 1e-12);
    ck_assert_double_eq_tol(sd[1], 1.0, 1e-12); /* constant feature */
    dfq_tasknet_standardize(x, 4, 2, mean, sd);
    ck_assert_float_eq_tol(x[0], (float)(-1.5 / sqrt(1.25)), 1e-6f);
    ck_assert_float_eq_tol(x[6], (float)(1.5 / sqrt(1.25)), 1e-6f);
    ck_assert_float_eq_tol(x[1], 0.0f, 1e-7f);
    ck_assert_int_eq(dfq_tasknet_moments(x, 0, 2, mean, sd), DFQ_ERR_EMPTY);
}
END_TEST

/* 64 random 4x4 images and targets [64][2] that depend on them. */
static void toy_data(float *x, float *t, int *labels)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    for (int i = 0; i < 64; i++) {
        double a = 0, b = 0;
        for (int k = 0; k < 16; k++) {
            x[i * 16 + k] = (float)dfq_rng_uniform(&rng);
            a += (k % 4 < 2 ? 1 : -1) * x[i * 16 + k];
            b += (k < 8 ? 1 : -1) * x[i * 16 + k];
        }
        int q = (a > 0) + 2 * (b > 0);
        labels[i] = q;
        t[2 * i] = q % 2 ? 0.8f : 0.2f;
        t[2 * i + 1] = q / 2 ? 0.8f : 0.2f;
    }
}

START_TEST(fixed_training_equals_first_trainable)
{
    float x[64 * 16], t[128];
    int labels[64];
    toy_data(x, t, labels);
    dfq_net *enc = small_encoder(), *a = NULL, *b = NULL;
    const int hidden[1] = {6};
    ck_assert_int_eq(dfq_tasknet_create(&a, enc, 0, hidden, 1, 2, 4), DFQ_OK);
    ck_assert_int_eq(dfq_tasknet_create(&b, enc, 0, hidden, 1, 2, 4), DFQ_OK);
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.epochs = 60;
    cfg.threads = 1;
    double ea = 0, eb = 0;
    ck_assert_int_eq(dfq_tasknet_train(a, enc->n_layers, x, t, 64, &cfg, &ea), DFQ_OK);
    /* The same by hand: the whole combined net with its encoder layers frozen. */
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, b, 1, 0), DFQ_OK);
    dfq_train_config tc;
    dfq_train_config_default(&tc);
    tc.epochs = 60;
    tc.first_trainable = enc->n_layers;
    ck_assert_int_eq(dfq_train_rprop(engine, b, &tc, x, t, 64, NULL, &eb), DFQ_OK);
    dfq_engine_destroy(engine);
    ck_assert_int_eq(memcmp(a->params, enc->params, enc->n_params * sizeof(float)), 0);
    double maxdiff = 0;
    for (size_t k = 0; k < a->n_params; k++)
        maxdiff = fmax(maxdiff, fabs((double)a->params[k] - (double)b->params[k]));
    ck_assert_msg(maxdiff < 1e-4, "fixed training differs from first_trainable by %g", maxdiff);
    ck_assert_double_eq_tol(ea, eb, 1e-4);
    /* The task layers did move from their initial weights. */
    dfq_net *c = NULL;
    ck_assert_int_eq(dfq_tasknet_create(&c, enc, 0, hidden, 1, 2, 4), DFQ_OK);
    ck_assert_int_ne(memcmp(a->params + enc->n_params, c->params + enc->n_params,
                            (a->n_params - enc->n_params) * sizeof(float)), 0);
    dfq_net_destroy(c);
    dfq_net_destroy(a);
    dfq_net_destroy(b);
    dfq_net_destroy(enc);
}
END_TEST

START_TEST(adapted_training_moves_the_encoder_and_learns_more)
{
    float x[64 * 16], t[128];
    int labels[64];
    toy_data(x, t, labels);
    dfq_net *enc = small_encoder(), *fixed = NULL, *adapt = NULL;
    const int hidden[1] = {3};
    ck_assert_int_eq(dfq_tasknet_create(&fixed, enc, 0, hidden, 1, 2, 4), DFQ_OK);
    ck_assert_int_eq(dfq_tasknet_create(&adapt, enc, 0, hidden, 1, 2, 4), DFQ_OK);
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.epochs = 400;
    cfg.threads = 1;
    double ef = 0, ea = 0;
    ck_assert_int_eq(dfq_tasknet_train(fixed, enc->n_layers, x, t, 64, &cfg, &ef), DFQ_OK);
    cfg.adapt = 1;
    ck_assert_int_eq(dfq_tasknet_train(adapt, enc->n_layers, x, t, 64, &cfg, &ea), DFQ_OK);
    ck_assert_int_ne(memcmp(adapt->params, enc->params, enc->n_params * sizeof(float)), 0);
    ck_assert_msg(ea < 0.5 * ef, "adapted error %g, fixed %g", ea, ef);
    const float centres[8] = {0.2f, 0.2f, 0.8f, 0.2f, 0.2f, 0.8f, 0.8f, 0.8f};
    double rate = 0;
    ck_assert_int_eq(dfq_tasknet_rate(adapt, x, labels, 64, centres, 4, 2, 1, &rate, NULL), DFQ_OK);
    ck_assert_msg(rate >= 0.9, "adapted training rate %g", rate);
    dfq_net_destroy(fixed);
    dfq_net_destroy(adapt);
    dfq_net_destroy(enc);
}
END_TEST

START_TEST(a_bare_task_net_learns_the_tiling)
{
    /* 2-D points on a 3 x 3 tiling of the world, learnt by a 2-12-12-2 task net. */
    enum { N = 450 };
    float *x = malloc(N * 2 * sizeof *x), *t = malloc(N * 2 * sizeof *t);
    int *labels = malloc(N * sizeof *labels);
    float centres[18];
    dfq_tasknet_tile_centres(3, 3, centres);
    dfq_rng rng;
    dfq_rng_seed(&rng, 8);
    for (int i = 0; i < N; i++) {
        double px = 6 * dfq_rng_uniform(&rng), py = 6 * dfq_rng_uniform(&rng);
        x[2 * i] = (float)(px / 6), x[2 * i + 1] = (float)(py / 6);
        labels[i] = dfq_tasknet_tile_class(px, py, 3, 3);
        t[2 * i] = centres[2 * labels[i]];
        t[2 * i + 1] = centres[2 * labels[i] + 1];
    }
    dfq_net *net = NULL;
    const int hidden[2] = {12, 12};
    ck_assert_int_eq(dfq_tasknet_create(&net, NULL, 2, hidden, 2, 2, 1), DFQ_OK);
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.epochs = 1500;
    cfg.threads = 1;
    double rate_before = 0, rate = 0;
    ck_assert_int_eq(dfq_tasknet_rate(net, x, labels, N, centres, 9, 2, 1, &rate_before, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_tasknet_train(net, 0, x, t, N, &cfg, NULL), DFQ_OK);
    ck_assert_int_eq(dfq_tasknet_rate(net, x, labels, N, centres, 9, 2, 1, &rate, NULL), DFQ_OK);
    ck_assert_msg(rate_before < 0.4 && rate > 0.95, "rate %g before, %g after", rate_before, rate);
    dfq_net_destroy(net);
    free(x);
    free(t);
    free(labels);
}
END_TEST

START_TEST(allocation_failures_leak_nothing)
{
    float x[64 * 16], t[128];
    int labels[64];
    toy_data(x, t, labels);
    dfq_net *enc = small_encoder();
    const int hidden[1] = {3};
    long live = dfq_alloc_live();
    int created = 0, trained = 0;
    for (long k = 1; k < 200 && !trained; k++) {
        dfq_net *net = NULL;
        dfq_alloc_fail_after(k);
        int rc = dfq_tasknet_create(&net, enc, 0, hidden, 1, 2, 4);
        dfq_alloc_fail_after(0);
        ck_assert(rc == DFQ_OK || rc == DFQ_ERR_NOMEM);
        if (rc) {
            ck_assert_ptr_null(net);
            ck_assert_int_eq(dfq_alloc_live(), live);
            continue;
        }
        created = 1;
        dfq_tasknet_config cfg;
        dfq_tasknet_config_default(&cfg);
        cfg.epochs = 2;
        cfg.threads = 1;
        dfq_alloc_fail_after(k);
        rc = dfq_tasknet_train(net, enc->n_layers, x, t, 64, &cfg, NULL);
        dfq_alloc_fail_after(0);
        ck_assert(rc == DFQ_OK || rc == DFQ_ERR_NOMEM || rc == DFQ_ERR_THREAD);
        trained = rc == DFQ_OK;
        dfq_net_destroy(net);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    ck_assert(created && trained);
    dfq_net_destroy(enc);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("tasknet");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, create_appends_task_layers_to_the_encoder);
    tcase_add_test(tc, tasks_by_hand);
    tcase_add_test(tc, nearest_centre_rule);
    tcase_add_test(tc, moments_and_standardize);
    tcase_add_test(tc, fixed_training_equals_first_trainable);
    tcase_add_test(tc, adapted_training_moves_the_encoder_and_learns_more);
    tcase_add_test(tc, a_bare_task_net_learns_the_tiling);
    tcase_add_test(tc, allocation_failures_leak_nothing);
    suite_add_tcase(s, tc);
    return s;
}
