/* test_fuzz_regressions.c: one test per defect that fuzzing or the allocation-failure sweeps
 * found (docs/reliability.md), stated as the property that failed; the inputs that found them
 * are also in fuzz/corpus, replayed by the fuzz_replay_* tests.
 *
 * - A kernel averager in more dimensions than log2 of its support points built a bucket
 *   table of up to 2^dim entries (2 GB for a 34-dimensional Q-function in a 1 KB input,
 *   2^47 buckets in 48 dimensions): now at most twice as many buckets as points, and the
 *   same values.
 * - A network section declaring a net far larger than its bytes made the loader build the
 *   net (hundreds of MB of connection tables) before noticing the missing parameters: now
 *   the parameter count is checked first, from the specs alone.
 * - Inputs no window reaches, and the connections of shared weights, need no parameters:
 *   a receptive-field layer over 2.15 million inputs with 160 parameters (a 1.4 KB model)
 *   made the agent's policy loader allocate gigabytes of engine buffers (a libFuzzer
 *   timeout): now units and connections are bounded by the bytes too (dfq_model.h).
 * - A NaN weight (a model file holds any float) reached the scalar exp's float-to-int
 *   conversion, undefined behaviour (UBSan, in the policy loader's encoder).
 * - dfq_model_save_net_buffer left *out unset when encoding failed.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_crc32.h"
#include "dfq_encoder.h"
#include "dfq_error.h"
#include "dfq_layer.h"
#include "dfq_model.h"
#include "dfq_rng.h"

/* Q(z, a) of a kernel averager by brute force over its support (dfq_approx.h): the
 * max_neighbours nearest support points of action a within cutoff * b (ties to the lower
 * index), Gaussian weights; if none lies within, the nearest one alone. */
static double brute_kernel(const float *support, const uint8_t *act, const double *theta, size_t n,
                           size_t dim, const float *z, size_t a, double b, double cutoff,
                           size_t maxn)
{
    double d2[64];
    size_t idx[64], m = 0, best = SIZE_MAX;
    double best_d2 = INFINITY;
    for (size_t t = 0; t < n; t++) {
        if (act[t] != a)
            continue;
        double s = 0.0;
        for (size_t i = 0; i < dim; i++) {
            double d = (double)support[t * dim + i] - (double)z[i];
            s += d * d;
        }
        if (s < best_d2) {
            best_d2 = s;
            best = t;
        }
        if (s <= cutoff * b * cutoff * b) {
            d2[m] = s;
            idx[m++] = t;
        }
    }
    if (m == 0)
        return best == SIZE_MAX ? 0.0 : theta[best];
    for (size_t i = 1; i < m; i++) /* insertion sort by (d2, index) */
        for (size_t j = i; j > 0 && (d2[j] < d2[j - 1] || (d2[j] == d2[j - 1] && idx[j] < idx[j - 1])); j--) {
            double td = d2[j];
            d2[j] = d2[j - 1];
            d2[j - 1] = td;
            size_t ti = idx[j];
            idx[j] = idx[j - 1];
            idx[j - 1] = ti;
        }
    if (m > maxn)
        m = maxn;
    double num = 0.0, den = 0.0;
    for (size_t k = 0; k < m; k++) {
        double w = exp(-d2[k] / (2.0 * b * b));
        num += w * theta[idx[k]];
        den += w;
    }
    return num / den;
}

START_TEST(kernel_averager_in_many_dimensions)
{
    enum { N = 12, D = 48 };
    static float z[N * D];
    uint8_t act[N];
    uint32_t group[N];
    double target[N];
    dfq_rng rng;
    dfq_rng_seed(&rng, 77);
    for (size_t t = 0; t < N; t++) {
        for (size_t i = 0; i < D; i++)
            z[t * D + i] = dfq_rng_uniform_float(&rng, -1.0f, 1.0f);
        act[t] = (uint8_t)(t % 2);
        target[t] = -(double)t;
    }
    const double b = 0.1, cutoff = 3.0; /* radius 0.3 < the extent 2 on every axis */
    const size_t maxn = 4;
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_kernel(&q, D, 2, b, cutoff, maxn), DFQ_OK);
    /* before the fix: 2^47 buckets per action, so the bind failed with DFQ_ERR_NOMEM */
    long calls = dfq_alloc_calls();
    ck_assert_int_eq(dfq_approx_bind(q, z, act, N, group), DFQ_OK);
    ck_assert_int_lt(dfq_alloc_calls() - calls, 20);
    ck_assert_int_eq(dfq_approx_fit(q, group, target, N), DFQ_OK);
    const double *theta = dfq_approx_theta(q);
    float p[D];
    double qv[2];
    for (int k = 0; k < 20; k++) { /* near a support point, or anywhere */
        for (size_t i = 0; i < D; i++)
            p[i] = k < 10 ? z[(size_t)k * D + i] + dfq_rng_uniform_float(&rng, -0.02f, 0.02f)
                          : dfq_rng_uniform_float(&rng, -1.0f, 1.0f);
        ck_assert_int_eq(dfq_approx_eval(q, p, qv, NULL), 2);
        for (size_t a = 0; a < 2; a++) {
            double want = brute_kernel(z, act, theta, N, D, p, a, b, cutoff, maxn);
            ck_assert_msg(fabs(qv[a] - want) <= 1e-9 * (1.0 + fabs(want)),
                          "point %d action %zu: %.12g, brute force %.12g", k, a, qv[a], want);
        }
    }
    dfq_approx_destroy(q);
}
END_TEST

/* The parameter count from the specs equals the count of the built layer. */
START_TEST(spec_params_match_built_layers)
{
    const dfq_layer_spec specs[] = {
        {DFQ_LAYER_RECEPTIVE, 30, 30, 30, 30, 9}, {DFQ_LAYER_RECEPTIVE, 30, 30, 22, 22, 9},
        {DFQ_LAYER_RECEPTIVE, 22, 22, 15, 15, 9}, {DFQ_LAYER_RECEPTIVE, 15, 15, 11, 11, 9},
        {DFQ_LAYER_CONV, 11, 11, 7, 5, 3},        {DFQ_LAYER_RECEPTIVE, 7, 1, 1, 1, 5},
        {DFQ_LAYER_RECEPTIVE, 1, 1, 9, 4, 7},     {DFQ_LAYER_DENSE, 121, 1, 113, 1, 0},
        {DFQ_LAYER_DENSE, 2, 1, 8, 1, 0},         {DFQ_LAYER_CONV, 4, 9, 9, 4, 255},
    };
    size_t total = 0;
    for (size_t i = 0; i < sizeof specs / sizeof specs[0]; i++) {
        dfq_layer L;
        ck_assert_int_eq(dfq_layer_init(&L, &specs[i]), DFQ_OK);
        size_t params = 0, conns = 0;
        ck_assert_int_eq(dfq_layer_spec_size(&specs[i], &params, &conns), DFQ_OK);
        ck_assert_uint_eq(params, dfq_layer_n_params(&L));
        ck_assert_uint_eq(conns, L.n_conn);
        if (i < 4)
            total += dfq_layer_n_params(&L);
        dfq_layer_release(&L);
    }
    /* the encoder's four receptive-field layers of lange2010, as dfq_autoencoder.h counts */
    dfq_net *ae = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&ae, "lange2010", 1), DFQ_OK);
    ck_assert_uint_eq(total, ae->param_offset[4]);
    dfq_net_destroy(ae);
    const dfq_layer_spec bad[] = {{DFQ_LAYER_DENSE, 0, 1, 1, 1, 0}, {DFQ_LAYER_RECEPTIVE, 3, 3, 3, 3, 2},
                                  {DFQ_LAYER_DENSE, 4096, 4096, 4096, 256, 0}, {7, 1, 1, 1, 1, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        size_t params = 1, conns = 1;
        ck_assert_int_eq(dfq_layer_spec_size(&bad[i], &params, &conns), DFQ_ERR_INVALID);
        ck_assert_uint_eq(params + conns, 0);
    }
}
END_TEST

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* A model file whose network section, 36 bytes, declares one dense layer from 4096 x 4096
 * inputs to 150 x out_h outputs: 2.5e9 parameters (out_h 1), or 5e9 connections, more than
 * a layer may have (out_h 2). */
static size_t huge_net_file(uint8_t *file, int out_h)
{
    uint8_t payload[36];
    memset(payload, 0, sizeof payload);
    put32(payload, 1);
    const uint32_t f[6] = {DFQ_LAYER_DENSE, 4096, 4096, 150, (uint32_t)out_h, 0};
    for (int i = 0; i < 6; i++)
        put32(payload + 4 + 4 * i, f[i]);
    /* u64 n_params left 0, and no parameters at all */
    dfq_model_section s = {DFQ_MODEL_NET, payload, sizeof payload};
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_pack(&s, 1, &buf, &len), DFQ_OK);
    memcpy(file, buf, len);
    dfq_free(buf);
    return len;
}

START_TEST(net_bigger_than_its_bytes_is_refused_before_building)
{
    uint8_t file[256];
    for (int out_h = 1; out_h <= 2; out_h++) {
        size_t len = huge_net_file(file, out_h);
        long live = dfq_alloc_live();
        /* one allocation (the 24-byte spec table) is all the loader may make: before the
         * fix the second one, the network, failed here with DFQ_ERR_NOMEM */
        dfq_alloc_fail_after(2);
        dfq_net *net = NULL;
        int rc = dfq_model_load_net_buffer(file, len, NULL, &net);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(net);
        ck_assert_int_eq(dfq_alloc_live(), live);
    }
    /* the same section with its parameters present still loads */
    dfq_net *small = NULL, *back = NULL;
    const dfq_layer_spec spec = {DFQ_LAYER_DENSE, 3, 1, 2, 1, 0};
    ck_assert_int_eq(dfq_net_create(&small, &spec, 1), DFQ_OK);
    for (size_t k = 0; k < small->n_params; k++)
        small->params[k] = (float)k - 3.5f;
    uint8_t *buf = NULL;
    size_t len = 0;
    ck_assert_int_eq(dfq_model_save_net_buffer(small, &buf, &len), DFQ_OK);
    ck_assert_int_eq(dfq_model_load_net_buffer(buf, len, small, &back), DFQ_OK);
    ck_assert_int_eq(memcmp(back->params, small->params, small->n_params * sizeof(float)), 0);
    /* one parameter short, resealed: malformed */
    dfq_model_section sec;
    int n = 0;
    ck_assert_int_eq(dfq_model_unpack(buf, len, &sec, 1, &n), DFQ_OK);
    dfq_model_section cut = {DFQ_MODEL_NET, sec.data, sec.size - 4};
    uint8_t *shorter = NULL;
    size_t slen = 0;
    ck_assert_int_eq(dfq_model_pack(&cut, 1, &shorter, &slen), DFQ_OK);
    dfq_net *none = NULL;
    ck_assert_int_eq(dfq_model_load_net_buffer(shorter, slen, NULL, &none), DFQ_ERR_MALFORMED);
    ck_assert_ptr_null(none);
    dfq_free(shorter);
    dfq_free(buf);
    dfq_net_destroy(back);
    dfq_net_destroy(small);
}
END_TEST

/* A network payload of one layer with all its parameters present (zeros), packed. */
static uint8_t *one_layer_file(const dfq_layer_spec *spec, size_t *len)
{
    size_t params = 0, conns = 0;
    ck_assert_int_eq(dfq_layer_spec_size(spec, &params, &conns), DFQ_OK);
    size_t n = 4 + 24 + 8 + 4 * params;
    uint8_t *payload = calloc(1, n);
    ck_assert_ptr_nonnull(payload);
    put32(payload, 1);
    const int f[6] = {spec->kind, spec->in_w, spec->in_h, spec->out_w, spec->out_h, spec->window};
    for (int i = 0; i < 6; i++)
        put32(payload + 4 + 4 * i, (uint32_t)f[i]);
    put32(payload + 28, (uint32_t)params);
    dfq_model_section sec = {DFQ_MODEL_NET, payload, n};
    uint8_t *buf = NULL;
    ck_assert_int_eq(dfq_model_pack(&sec, 1, &buf, len), DFQ_OK);
    free(payload);
    return buf;
}

/* Shared weights decouple units and connections from parameters: a convolution from
 * 4096 x 4096 inputs to one output has 2 parameters, one from 256 x 256 to 256 x 256 with
 * 31 x 31 windows 5.9e7 connections for 66 497 parameters. Both are refused; a convolution
 * of the paper's size loads. */
START_TEST(net_whose_units_or_connections_outgrow_its_bytes)
{
    const dfq_layer_spec wide = {DFQ_LAYER_CONV, 4096, 4096, 1, 1, 1};
    const dfq_layer_spec dense_conns = {DFQ_LAYER_CONV, 256, 256, 256, 256, 31};
    const dfq_layer_spec paper = {DFQ_LAYER_CONV, 30, 30, 30, 30, 9};
    const dfq_layer_spec *specs[3] = {&wide, &dense_conns, &paper};
    for (int k = 0; k < 3; k++) {
        size_t len = 0;
        uint8_t *file = one_layer_file(specs[k], &len);
        long live = dfq_alloc_live();
        dfq_alloc_fail_after(k < 2 ? 2 : 0); /* refused: with no allocation but the specs */
        dfq_net *net = NULL;
        int rc = dfq_model_load_net_buffer(file, len, NULL, &net);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, k < 2 ? DFQ_ERR_MALFORMED : DFQ_OK);
        if (k == 2)
            ck_assert_uint_eq(net->layers[0].n_conn, 62500); /* 250^2: 9-wide windows, clipped */
        dfq_net_destroy(net);
        ck_assert_int_eq(dfq_alloc_live(), live);
        dfq_free(file);
    }
}
END_TEST

/* A NaN reached the scalar exp's float-to-int conversion (undefined; on x86 the sigmoid came
 * out NaN). Now NaN is clamped like the vector kernels clamp it: every sigmoid lies in
 * [0, 1], and a network with NaN weights still encodes to codes in [0, 1]. */
START_TEST(sigmoid_of_nan_is_defined)
{
    float v[6] = {NAN, -NAN, INFINITY, -INFINITY, 0.0f, 1e30f};
    dfq_sigmoid_inplace(v, 6);
    for (int i = 0; i < 6; i++)
        ck_assert_msg(v[i] >= 0.0f && v[i] <= 1.0f, "sigmoid %d gave %g", i, (double)v[i]);
    ck_assert_float_eq(v[4], 0.5f);
    ck_assert(v[2] > 0.999f && v[3] < 0.001f);
    /* a 6x6 -> 4x4 receptive-field layer and a dense layer, one weight of each NaN */
    dfq_net *net = NULL;
    const dfq_layer_spec specs[2] = {{DFQ_LAYER_RECEPTIVE, 6, 6, 4, 4, 3}, {DFQ_LAYER_DENSE, 16, 1, 2, 1, 0}};
    ck_assert_int_eq(dfq_net_create(&net, specs, 2), DFQ_OK);
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    dfq_net_init_random(net, &rng);
    net->params[5] = NAN;
    net->params[net->param_offset[1] + 3] = NAN;
    float image[36], fast[2];
    for (int i = 0; i < 36; i++)
        image[i] = (float)i / 36.0f;
    dfq_encoder *enc = NULL;
    ck_assert_int_eq(dfq_encoder_create(&enc, net, 1), DFQ_OK);
    ck_assert_int_eq(dfq_encoder_encode(enc, image, fast), DFQ_OK);
    for (int i = 0; i < 2; i++) /* what NaN weights give is not specified, but it is a code */
        ck_assert_msg(fast[i] >= 0.0f && fast[i] <= 1.0f, "code %d: %g", i, (double)fast[i]);
    dfq_encoder_destroy(enc);
    dfq_net_destroy(net);
}
END_TEST

START_TEST(save_net_buffer_clears_its_output_on_failure)
{
    dfq_net *net = NULL;
    const dfq_layer_spec spec = {DFQ_LAYER_DENSE, 3, 1, 2, 1, 0};
    ck_assert_int_eq(dfq_net_create(&net, &spec, 1), DFQ_OK);
    for (long n = 1; n <= 2; n++) {
        uint8_t *buf = (uint8_t *)&n;
        size_t len = 99;
        dfq_alloc_fail_after(n);
        int rc = dfq_model_save_net_buffer(net, &buf, &len);
        dfq_alloc_fail_after(0);
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert_ptr_null(buf);
        ck_assert_uint_eq(len, 0);
    }
    dfq_net_destroy(net);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("fuzz_regressions");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, kernel_averager_in_many_dimensions);
    tcase_add_test(tc, spec_params_match_built_layers);
    tcase_add_test(tc, net_bigger_than_its_bytes_is_refused_before_building);
    tcase_add_test(tc, net_whose_units_or_connections_outgrow_its_bytes);
    tcase_add_test(tc, sigmoid_of_nan_is_defined);
    tcase_add_test(tc, save_net_buffer_clears_its_output_on_failure);
    suite_add_tcase(s, tc);
    return s;
}
