/* test_autoencoder.c: topology parsing, the whole lange2010 net's gradient against central
 * differences, the encoder half, determinism, and learning: a 2-unit bottleneck autoencoder on
 * images generated here reaches a stated error, and fine-tuning improves on pre-training;
 * the best of several candidates is the one with the lowest error. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "ref_net.h"

START_TEST(topology_parses_and_mirrors)
{
    dfq_layer_spec s[DFQ_TOPOLOGY_MAX_LAYERS];
    int n = 0;
    ck_assert_int_eq(dfq_topology_parse("lange2010", s, DFQ_TOPOLOGY_MAX_LAYERS, &n), DFQ_OK);
    ck_assert_int_eq(n, 20);
    ck_assert_int_eq(s[1].kind, DFQ_LAYER_RECEPTIVE);
    ck_assert_int_eq(s[1].in_w, 30);
    ck_assert_int_eq(s[1].out_w, 22);
    ck_assert_int_eq(s[1].window, 9);
    ck_assert_int_eq(s[18].kind, DFQ_LAYER_RECEPTIVE); /* mirror of layer 1 */
    ck_assert_int_eq(s[18].in_w, 22);
    ck_assert_int_eq(s[18].out_w, 30);
    ck_assert_int_eq(s[9].kind, DFQ_LAYER_DENSE);
    ck_assert_int_eq(s[9].in_w * s[9].in_h, 8);
    ck_assert_int_eq(s[9].out_w * s[9].out_h, 2);
    ck_assert_int_eq(s[10].in_w * s[10].in_h, 2);
    ck_assert_int_eq(dfq_topology_parse("8x6,c3:4x3,5,2", s, DFQ_TOPOLOGY_MAX_LAYERS, &n), DFQ_OK);
    ck_assert_int_eq(n, 6);
    ck_assert_int_eq(s[0].kind, DFQ_LAYER_CONV);
    ck_assert_int_eq(s[5].kind, DFQ_LAYER_CONV);
    ck_assert_int_eq(s[5].out_w, 8);
    ck_assert_int_eq(s[5].out_h, 6);
    static const char *bad[] = {"", "30x30", "r9:30x30,2", "30x30,r8:22x22", "30x30,r9:22",
                                "30x30,,2", "30x30,2,", "3x0,2", "a,b", "30x30;2", "30x30,r9x:2x2"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        ck_assert_msg(dfq_topology_parse(bad[i], s, DFQ_TOPOLOGY_MAX_LAYERS, &n) == DFQ_ERR_INVALID,
                      "accepted '%s'", bad[i]);
    ck_assert_int_eq(dfq_topology_parse("lange2010", s, 10, &n), DFQ_ERR_INVALID); /* too many */
}
END_TEST

START_TEST(lange2010_gradient_check)
{
    dfq_net *ae = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "lange2010", 5), DFQ_OK);
    size_t count = 2;
    float *x = dfq_alloc(count * 900 * sizeof *x), *grad = dfq_alloc(ae->n_params * sizeof *grad);
    dfq_rng rng;
    dfq_rng_seed(&rng, 6);
    for (size_t i = 0; i < count * 900; i++)
        x[i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
    dfq_engine *engine = NULL;
    double error = 0, per_layer[20];
    ck_assert_int_eq(dfq_engine_create(&engine, ae, 2, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_gradient(engine, x, NULL, count, 0, grad, &error), DFQ_OK);
    double ref = ref_net_error(ae, x, NULL, count);
    double worst = ref_net_gradient_check(ae, x, NULL, count, grad, 200, per_layer);
    printf("lange2010 gradient check: error %.6f vs ref %.6f; worst relative error %.2e; per layer:",
           error, ref, worst);
    for (int l = 0; l < 20; l++)
        printf(" %.1e", per_layer[l]);
    printf("\n");
    ck_assert_double_le(fabs(error - ref), 1e-5 * ref);
    ck_assert_double_le(worst, 2e-2);
    dfq_engine_destroy(engine);
    dfq_free(x);
    dfq_free(grad);
    dfq_net_destroy(ae);
}
END_TEST

START_TEST(encoder_is_the_first_half)
{
    dfq_net *ae = NULL, *enc = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "12x12,r5:8x8,20,2", 8), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_encoder(&enc, ae), DFQ_OK);
    ck_assert_int_eq(enc->n_layers, 3);
    size_t count = 70;
    float x[70 * 144], code_ae[140], code_enc[140];
    for (size_t i = 0; i < count * 144; i++)
        x[i] = (float)((i * 37) % 101) / 100.0f;
    dfq_engine *e1 = NULL, *e2 = NULL;
    ck_assert_int_eq(dfq_engine_create(&e1, ae, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_create(&e2, enc, 1, 0), DFQ_OK);
    ck_assert_int_eq(dfq_engine_forward(e1, x, count, 3, code_ae), DFQ_OK);
    ck_assert_int_eq(dfq_engine_forward(e2, x, count, 3, code_enc), DFQ_OK);
    ck_assert_int_eq(memcmp(code_ae, code_enc, sizeof code_ae), 0);
    dfq_engine_destroy(e1);
    dfq_engine_destroy(e2);
    dfq_net_destroy(enc);
    dfq_net_destroy(ae);
}
END_TEST

/* 64 noise-free 10 x 10 images of a Gaussian blob (sigma 1.2 px) at each of 8 x 8 positions:
 * a 2-D manifold, so a 2-unit code suffices. *trivial is the error per image of the best
 * constant answer, the mean image. */
#define SIDE 10
#define POSITIONS 8
static float *blob_images(size_t *count, double *trivial)
{
    *count = POSITIONS * POSITIONS;
    float *x = dfq_calloc(*count * SIDE * SIDE, sizeof *x);
    double mean[SIDE * SIDE] = {0};
    for (int py = 0; py < POSITIONS; py++)
        for (int px = 0; px < POSITIONS; px++) {
            float *img = x + (size_t)(py * POSITIONS + px) * SIDE * SIDE;
            for (int y = 0; y < SIDE; y++)
                for (int c = 0; c < SIDE; c++) {
                    double d2 = (c - 1.0 - px) * (c - 1.0 - px) + (y - 1.0 - py) * (y - 1.0 - py);
                    img[y * SIDE + c] = (float)exp(-d2 / (2 * 1.2 * 1.2));
                    mean[y * SIDE + c] += img[y * SIDE + c] / (double)*count;
                }
        }
    *trivial = 0;
    for (size_t i = 0; i < *count * SIDE * SIDE; i++)
        *trivial += (x[i] - mean[i % (SIDE * SIDE)]) * (x[i] - mean[i % (SIDE * SIDE)]);
    *trivial /= (double)*count;
    return x;
}

#define LEARN_TOPOLOGY "10x10,r5:6x6,16,2"

static double train_blobs(long pretrain, long finetune, dfq_autoencoder_report *report, uint64_t seed,
                          dfq_net **keep, double *trivial_error)
{
    size_t count;
    double trivial;
    float *x = blob_images(&count, &trivial);
    dfq_net *ae = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, LEARN_TOPOLOGY, seed), DFQ_OK);
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = cfg.pretrain_epochs_local = pretrain;
    cfg.finetune_epochs = finetune;
    cfg.threads = 1;
    ck_assert_int_eq(dfq_autoencoder_train(ae, x, count, &cfg, report), DFQ_OK);
    double error = 0;
    ck_assert_int_eq(dfq_autoencoder_error(ae, x, NULL, count, 1, &error), DFQ_OK);
    ck_assert_double_eq_tol(error, report->final_error, 1e-9);
    dfq_free(x);
    if (trivial_error)
        *trivial_error = trivial;
    if (keep)
        *keep = ae;
    else
        dfq_net_destroy(ae);
    return error;
}

START_TEST(bottleneck_autoencoder_learns_blobs)
{
    dfq_autoencoder_report r;
    double trivial;
    double error = train_blobs(200, 2000, &r, 1, NULL, &trivial);
    printf("blobs %s: error per image: mean image %.3f, after pre-training %.3f, after fine-tuning "
           "%.4f (%.2f s + %.2f s)\n", LEARN_TOPOLOGY, trivial, r.pretrain_error, r.final_error,
           r.pretrain_seconds, r.finetune_seconds);
    ck_assert_double_lt(r.pretrain_error, 0.6 * trivial);
    ck_assert_double_lt(r.final_error, 0.1 * r.pretrain_error);
    ck_assert_double_le(error, 0.1); /* measured 0.025 */
}
END_TEST

START_TEST(training_is_deterministic)
{
    dfq_autoencoder_report r1, r2;
    dfq_net *a = NULL, *b = NULL;
    train_blobs(20, 30, &r1, 7, &a, NULL);
    train_blobs(20, 30, &r2, 7, &b, NULL);
    ck_assert_int_eq(memcmp(a->params, b->params, a->n_params * sizeof(float)), 0);
    ck_assert(r1.final_error == r2.final_error);
    dfq_net_destroy(a);
    dfq_net_destroy(b);
}
END_TEST

/* Candidates: independent seeds, each trained as on its own, the lowest error kept. */
START_TEST(best_candidate_is_kept)
{
    ck_assert(dfq_autoencoder_candidate_seed(5, 0) == 5);
    uint64_t s1 = dfq_autoencoder_candidate_seed(5, 1), s2 = dfq_autoencoder_candidate_seed(5, 2);
    ck_assert(s1 != 5 && s2 != 5 && s1 != s2 && dfq_autoencoder_candidate_seed(6, 1) != s1);
    size_t count;
    double trivial;
    float *x = blob_images(&count, &trivial);
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = cfg.pretrain_epochs_local = 20;
    cfg.finetune_epochs = 30;
    cfg.threads = 1;
    enum { N = 3 };
    dfq_net *single[N];
    double err[N];
    int want = 0;
    for (int k = 0; k < N; k++) {
        dfq_autoencoder_report r;
        ck_assert_int_eq(dfq_autoencoder_create(&single[k], LEARN_TOPOLOGY,
                                                dfq_autoencoder_candidate_seed(5, k)), DFQ_OK);
        ck_assert_int_eq(dfq_autoencoder_train(single[k], x, count, &cfg, &r), DFQ_OK);
        err[k] = r.final_error;
        if (err[k] < err[want])
            want = k;
    }
    ck_assert(err[0] != err[1] && err[1] != err[2]); /* the choice matters */
    dfq_net *best = NULL;
    dfq_autoencoder_report r;
    int kept = -1;
    ck_assert_int_eq(dfq_autoencoder_train_best(&best, LEARN_TOPOLOGY, 5, N, x, count, &cfg, &r, &kept),
                     DFQ_OK);
    ck_assert_int_eq(kept, want);
    ck_assert(r.final_error == err[want]);
    ck_assert_int_eq(memcmp(best->params, single[want]->params, best->n_params * sizeof(float)), 0);
    dfq_net_destroy(best);
    /* one candidate is the plain training from the seed itself */
    ck_assert_int_eq(dfq_autoencoder_train_best(&best, LEARN_TOPOLOGY, 5, 1, x, count, &cfg, NULL, &kept),
                     DFQ_OK);
    ck_assert_int_eq(kept, 0);
    ck_assert_int_eq(memcmp(best->params, single[0]->params, best->n_params * sizeof(float)), 0);
    dfq_net_destroy(best);
    best = (dfq_net *)1;
    ck_assert_int_eq(dfq_autoencoder_train_best(&best, LEARN_TOPOLOGY, 5, 0, x, count, &cfg, NULL, NULL),
                     DFQ_ERR_INVALID);
    ck_assert_ptr_null(best);
    ck_assert_int_eq(dfq_autoencoder_train_best(&best, NULL, 5, 1, x, count, &cfg, NULL, NULL),
                     DFQ_ERR_INVALID);
    for (int k = 0; k < N; k++)
        dfq_net_destroy(single[k]);
    dfq_free(x);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("autoencoder");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 240);
    tcase_add_test(tc, topology_parses_and_mirrors);
    tcase_add_test(tc, lange2010_gradient_check);
    tcase_add_test(tc, encoder_is_the_first_half);
    tcase_add_test(tc, bottleneck_autoencoder_learns_blobs);
    tcase_add_test(tc, training_is_deterministic);
    tcase_add_test(tc, best_candidate_is_kept);
    suite_add_tcase(s, tc);
    return s;
}
