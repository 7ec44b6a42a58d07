/* test_rprop.c: the four RProp variants of dfq_rprop against the independent Python
 * reference (tests/reference/rprop_reference.py, output in rprop_reference.txt), against a
 * branchy scalar transcription of the papers' pseudocode over many random weights, plus
 * clamping, range splitting across threads, config validation, the state's lifecycle and
 * the minimisation of quadratics. */
#include "dfq_check.h"
#include <math.h>
#include <pthread.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_rng.h"
#include "dfq_rprop.h"

/* ---- BEGIN verbatim output of tests/reference/rprop_reference.py ---- */
/* case seq: eta_plus 1.20000005f, eta_minus 0.5f, delta0 0.100000001f, delta_min 9.99999997e-07f, delta_max 50.0f */
static const float seq_cfg[5] = {1.20000005f, 0.5f, 0.100000001f, 9.99999997e-07f, 50.0f};
static const float seq_w0[5] = {0.5f, -0.25f, 1.0f, 2.0f, 0.0f};
static const float seq_grad[10][5] = {
    {1.0f, 1.0f, 0.5f, -2.0f, 1e-30f},
    {1.0f, -1.0f, 0.0f, -2.0f, -1e-30f},
    {1.0f, 1.0f, -0.5f, 3.0f, 1e-30f},
    {1.0f, -1.0f, 0.0f, 3.0f, 1e-30f},
    {1.0f, 1.0f, 0.0f, -1.0f, -1e-30f},
    {1.0f, -1.0f, 2.0f, -1.0f, -1e-30f},
    {1.0f, 1.0f, 2.0f, -1.0f, 1e-30f},
    {1.0f, -1.0f, -1.0f, 4.0f, 1e-30f},
    {1.0f, 1.0f, -1.0f, 4.0f, -1e-30f},
    {1.0f, -1.0f, 0.0f, 4.0f, 1e-30f},
};
static const double seq_error[10] = {10.0, 8.0, 9.0, 7.0, 7.5, 6.0, 6.0, 6.5, 5.0, 4.0};
/* [variant: Rprop+, Rprop-, iRprop+, iRprop-][update][0: delta, 1: w][weight] */
static const float seq_want[4][10][2][5] = {
    { /* RPROP_PLUS */
        {{0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f},
         {0.400000006f, -0.349999994f, 0.899999976f, 2.0999999f, -0.100000001f}}, /* after update 1 */
        {{0.120000005f, 0.0500000007f, 0.100000001f, 0.120000005f, 0.0500000007f},
         {0.280000001f, -0.25f, 0.899999976f, 2.21999979f, 0.0f}}, /* after update 2 */
        {{0.144000009f, 0.0500000007f, 0.100000001f, 0.0600000024f, 0.0500000007f},
         {0.135999992f, -0.300000012f, 1.0f, 2.0999999f, -0.0500000007f}}, /* after update 3 */
        {{0.172800019f, 0.0250000004f, 0.100000001f, 0.0600000024f, 0.0600000024f},
         {-0.0368000269f, -0.25f, 1.0f, 2.03999996f, -0.109999999f}}, /* after update 4 */
        {{0.207360029f, 0.0250000004f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.244160056f, -0.275000006f, 1.0f, 2.0999999f, -0.049999997f}}, /* after update 5 */
        {{0.248832047f, 0.0125000002f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.492992103f, -0.25f, 0.899999976f, 2.12999988f, -0.0199999958f}}, /* after update 6 */
        {{0.298598468f, 0.0125000002f, 0.120000005f, 0.0360000022f, 0.0150000006f},
         {-0.791590571f, -0.262499988f, 0.779999971f, 2.16599989f, -0.049999997f}}, /* after update 7 */
        {{0.35831818f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0150000006f},
         {-1.14990878f, -0.249999985f, 0.899999976f, 2.12999988f, -0.0649999976f}}, /* after update 8 */
        {{0.429981828f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0075000003f},
         {-1.57989061f, -0.256249994f, 0.959999979f, 2.11199999f, -0.049999997f}}, /* after update 9 */
        {{0.515978217f, 0.00312500005f, 0.0600000024f, 0.0216000024f, 0.0075000003f},
         {-2.09586883f, -0.25f, 0.959999979f, 2.09039998f, -0.0574999973f}}, /* after update 10 */
    },
    { /* RPROP_MINUS */
        {{0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f},
         {0.400000006f, -0.349999994f, 0.899999976f, 2.0999999f, -0.100000001f}}, /* after update 1 */
        {{0.120000005f, 0.0500000007f, 0.100000001f, 0.120000005f, 0.0500000007f},
         {0.280000001f, -0.299999982f, 0.899999976f, 2.21999979f, -0.0500000007f}}, /* after update 2 */
        {{0.144000009f, 0.0250000004f, 0.100000001f, 0.0600000024f, 0.0250000004f},
         {0.135999992f, -0.324999988f, 1.0f, 2.15999985f, -0.075000003f}}, /* after update 3 */
        {{0.172800019f, 0.0125000002f, 0.100000001f, 0.0720000044f, 0.0300000012f},
         {-0.0368000269f, -0.3125f, 1.0f, 2.08799982f, -0.105000004f}}, /* after update 4 */
        {{0.207360029f, 0.00625000009f, 0.100000001f, 0.0360000022f, 0.0150000006f},
         {-0.244160056f, -0.318749994f, 1.0f, 2.12399983f, -0.0900000036f}}, /* after update 5 */
        {{0.248832047f, 0.00312500005f, 0.100000001f, 0.0432000048f, 0.0180000011f},
         {-0.492992103f, -0.315624982f, 0.899999976f, 2.16719985f, -0.0720000044f}}, /* after update 6 */
        {{0.298598468f, 0.00156250002f, 0.120000005f, 0.0518400073f, 0.00900000054f},
         {-0.791590571f, -0.317187488f, 0.779999971f, 2.21903992f, -0.0810000077f}}, /* after update 7 */
        {{0.35831818f, 0.000781250012f, 0.0600000024f, 0.0259200037f, 0.0108000012f},
         {-1.14990878f, -0.31640625f, 0.839999974f, 2.19312f, -0.0918000117f}}, /* after update 8 */
        {{0.429981828f, 0.000390625006f, 0.0720000044f, 0.0311040059f, 0.00540000061f},
         {-1.57989061f, -0.316796869f, 0.912f, 2.16201591f, -0.0864000097f}}, /* after update 9 */
        {{0.515978217f, 0.000195312503f, 0.0720000044f, 0.0373248085f, 0.0027000003f},
         {-2.09586883f, -0.316601545f, 0.912f, 2.12469101f, -0.0891000107f}}, /* after update 10 */
    },
    { /* IRPROP_PLUS */
        {{0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f},
         {0.400000006f, -0.349999994f, 0.899999976f, 2.0999999f, -0.100000001f}}, /* after update 1 */
        {{0.120000005f, 0.0500000007f, 0.100000001f, 0.120000005f, 0.0500000007f},
         {0.280000001f, -0.349999994f, 0.899999976f, 2.21999979f, -0.100000001f}}, /* after update 2 */
        {{0.144000009f, 0.0500000007f, 0.100000001f, 0.0600000024f, 0.0500000007f},
         {0.135999992f, -0.400000006f, 1.0f, 2.0999999f, -0.150000006f}}, /* after update 3 */
        {{0.172800019f, 0.0250000004f, 0.100000001f, 0.0600000024f, 0.0600000024f},
         {-0.0368000269f, -0.400000006f, 1.0f, 2.03999996f, -0.210000008f}}, /* after update 4 */
        {{0.207360029f, 0.0250000004f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.244160056f, -0.425000012f, 1.0f, 2.0999999f, -0.150000006f}}, /* after update 5 */
        {{0.248832047f, 0.0125000002f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.492992103f, -0.425000012f, 0.899999976f, 2.12999988f, -0.120000005f}}, /* after update 6 */
        {{0.298598468f, 0.0125000002f, 0.120000005f, 0.0360000022f, 0.0150000006f},
         {-0.791590571f, -0.4375f, 0.779999971f, 2.16599989f, -0.120000005f}}, /* after update 7 */
        {{0.35831818f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0150000006f},
         {-1.14990878f, -0.425000012f, 0.899999976f, 2.12999988f, -0.135000005f}}, /* after update 8 */
        {{0.429981828f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0075000003f},
         {-1.57989061f, -0.431250006f, 0.959999979f, 2.11199999f, -0.135000005f}}, /* after update 9 */
        {{0.515978217f, 0.00312500005f, 0.0600000024f, 0.0216000024f, 0.0075000003f},
         {-2.09586883f, -0.431250006f, 0.959999979f, 2.09039998f, -0.142500013f}}, /* after update 10 */
    },
    { /* IRPROP_MINUS */
        {{0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f, 0.100000001f},
         {0.400000006f, -0.349999994f, 0.899999976f, 2.0999999f, -0.100000001f}}, /* after update 1 */
        {{0.120000005f, 0.0500000007f, 0.100000001f, 0.120000005f, 0.0500000007f},
         {0.280000001f, -0.349999994f, 0.899999976f, 2.21999979f, -0.100000001f}}, /* after update 2 */
        {{0.144000009f, 0.0500000007f, 0.100000001f, 0.0600000024f, 0.0500000007f},
         {0.135999992f, -0.400000006f, 1.0f, 2.21999979f, -0.150000006f}}, /* after update 3 */
        {{0.172800019f, 0.0250000004f, 0.100000001f, 0.0600000024f, 0.0600000024f},
         {-0.0368000269f, -0.400000006f, 1.0f, 2.15999985f, -0.210000008f}}, /* after update 4 */
        {{0.207360029f, 0.0250000004f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.244160056f, -0.425000012f, 1.0f, 2.15999985f, -0.210000008f}}, /* after update 5 */
        {{0.248832047f, 0.0125000002f, 0.100000001f, 0.0300000012f, 0.0300000012f},
         {-0.492992103f, -0.425000012f, 0.899999976f, 2.18999982f, -0.180000007f}}, /* after update 6 */
        {{0.298598468f, 0.0125000002f, 0.120000005f, 0.0360000022f, 0.0150000006f},
         {-0.791590571f, -0.4375f, 0.779999971f, 2.22599983f, -0.180000007f}}, /* after update 7 */
        {{0.35831818f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0150000006f},
         {-1.14990878f, -0.4375f, 0.779999971f, 2.22599983f, -0.195000008f}}, /* after update 8 */
        {{0.429981828f, 0.00625000009f, 0.0600000024f, 0.0180000011f, 0.0075000003f},
         {-1.57989061f, -0.443749994f, 0.839999974f, 2.20799994f, -0.195000008f}}, /* after update 9 */
        {{0.515978217f, 0.00312500005f, 0.0600000024f, 0.0216000024f, 0.0075000003f},
         {-2.09586883f, -0.443749994f, 0.839999974f, 2.18639994f, -0.202500015f}}, /* after update 10 */
    },
};
/* case clamp: eta_plus 2.0f, eta_minus 0.25f, delta0 1.0f, delta_min 0.100000001f, delta_max 4.0f */
static const float clamp_cfg[5] = {2.0f, 0.25f, 1.0f, 0.100000001f, 4.0f};
static const float clamp_w0[2] = {0.0f, 0.0f};
static const float clamp_grad[7][2] = {
    {-1.0f, 1.0f},
    {-1.0f, -1.0f},
    {-1.0f, 1.0f},
    {-1.0f, -1.0f},
    {-1.0f, 1.0f},
    {-1.0f, -1.0f},
    {-1.0f, 1.0f},
};
static const double clamp_error[7] = {5.0, 6.0, 4.0, 5.0, 3.0, 4.0, 2.0};
/* [variant: Rprop+, Rprop-, iRprop+, iRprop-][update][0: delta, 1: w][weight] */
static const float clamp_want[4][7][2][2] = {
    { /* RPROP_PLUS */
        {{1.0f, 1.0f},
         {1.0f, -1.0f}}, /* after update 1 */
        {{2.0f, 0.25f},
         {3.0f, 0.0f}}, /* after update 2 */
        {{4.0f, 0.25f},
         {7.0f, -0.25f}}, /* after update 3 */
        {{4.0f, 0.100000001f},
         {11.0f, 0.0f}}, /* after update 4 */
        {{4.0f, 0.100000001f},
         {15.0f, -0.100000001f}}, /* after update 5 */
        {{4.0f, 0.100000001f},
         {19.0f, 0.0f}}, /* after update 6 */
        {{4.0f, 0.100000001f},
         {23.0f, -0.100000001f}}, /* after update 7 */
    },
    { /* RPROP_MINUS */
        {{1.0f, 1.0f},
         {1.0f, -1.0f}}, /* after update 1 */
        {{2.0f, 0.25f},
         {3.0f, -0.75f}}, /* after update 2 */
        {{4.0f, 0.100000001f},
         {7.0f, -0.850000024f}}, /* after update 3 */
        {{4.0f, 0.100000001f},
         {11.0f, -0.75f}}, /* after update 4 */
        {{4.0f, 0.100000001f},
         {15.0f, -0.850000024f}}, /* after update 5 */
        {{4.0f, 0.100000001f},
         {19.0f, -0.75f}}, /* after update 6 */
        {{4.0f, 0.100000001f},
         {23.0f, -0.850000024f}}, /* after update 7 */
    },
    { /* IRPROP_PLUS */
        {{1.0f, 1.0f},
         {1.0f, -1.0f}}, /* after update 1 */
        {{2.0f, 0.25f},
         {3.0f, 0.0f}}, /* after update 2 */
        {{4.0f, 0.25f},
         {7.0f, -0.25f}}, /* after update 3 */
        {{4.0f, 0.100000001f},
         {11.0f, 0.0f}}, /* after update 4 */
        {{4.0f, 0.100000001f},
         {15.0f, -0.100000001f}}, /* after update 5 */
        {{4.0f, 0.100000001f},
         {19.0f, 0.0f}}, /* after update 6 */
        {{4.0f, 0.100000001f},
         {23.0f, -0.100000001f}}, /* after update 7 */
    },
    { /* IRPROP_MINUS */
        {{1.0f, 1.0f},
         {1.0f, -1.0f}}, /* after update 1 */
        {{2.0f, 0.25f},
         {3.0f, -1.0f}}, /* after update 2 */
        {{4.0f, 0.25f},
         {7.0f, -1.25f}}, /* after update 3 */
        {{4.0f, 0.100000001f},
         {11.0f, -1.25f}}, /* after update 4 */
        {{4.0f, 0.100000001f},
         {15.0f, -1.35000002f}}, /* after update 5 */
        {{4.0f, 0.100000001f},
         {19.0f, -1.35000002f}}, /* after update 6 */
        {{4.0f, 0.100000001f},
         {23.0f, -1.45000005f}}, /* after update 7 */
    },
};
/* ---- END verbatim output of tests/reference/rprop_reference.py ---- */

/* The reference's variant order. */
static const dfq_rprop_variant variants[4] = {DFQ_RPROP_PLUS, DFQ_RPROP_MINUS, DFQ_IRPROP_PLUS,
                                              DFQ_IRPROP_MINUS};
static const char *const variant_names[4] = {"Rprop+", "Rprop-", "iRprop+", "iRprop-"};

static dfq_rprop_config make_config(dfq_rprop_variant v, const float p[5])
{
    dfq_rprop_config cfg = {v, p[0], p[1], p[2], p[3], p[4]};
    return cfg;
}

/* Runs one reference case and asserts every delta and weight after every update, exactly
 * (every operation is a single correctly rounded float operation on both sides). */
static void check_case(const char *name, const float p[5], size_t n, size_t steps,
                       const float *w0, const float *grad, const double *error,
                       const float *want)
{
    for (int v = 0; v < 4; v++) {
        dfq_rprop_config cfg = make_config(variants[v], p);
        ck_assert_int_eq(dfq_rprop_config_check(&cfg), 0);
        dfq_rprop_state st;
        ck_assert_int_eq(dfq_rprop_state_init(&st, n, &cfg), 0);
        float w[8];
        ck_assert_uint_le(n, 8);
        memcpy(w, w0, n * sizeof *w);
        for (size_t t = 0; t < steps; t++) {
            ck_assert_int_eq(dfq_rprop_update(&cfg, &st, w, grad + t * n, error[t]), 0);
            ck_assert_int_eq(st.steps, (long)t + 1);
            ck_assert(st.prev_error == error[t]);
            const float *wd = want + (v * steps + t) * 2 * n;
            for (size_t i = 0; i < n; i++) {
                ck_assert_msg(st.delta[i] == wd[i],
                              "%s %s update %zu weight %zu: delta %.9g want %.9g", name,
                              variant_names[v], t + 1, i, st.delta[i], wd[i]);
                ck_assert_msg(w[i] == wd[n + i],
                              "%s %s update %zu weight %zu: w %.9g want %.9g", name,
                              variant_names[v], t + 1, i, w[i], wd[n + i]);
            }
        }
        dfq_rprop_state_free(&st);
    }
}

START_TEST(sign_change_sequences_match_reference)
{
    check_case("seq", seq_cfg, 5, 10, seq_w0, &seq_grad[0][0], seq_error, &seq_want[0][0][0][0]);
}
END_TEST

START_TEST(step_sizes_clamp_at_delta_min_and_delta_max)
{
    check_case("clamp", clamp_cfg, 2, 7, clamp_w0, &clamp_grad[0][0], clamp_error,
               &clamp_want[0][0][0][0]);
    /* And the clamped values themselves, read off the reference table. */
    ck_assert_float_eq(clamp_want[1][6][0][0], 4.0f); /* Rprop-: delta_max */
    ck_assert_float_eq(clamp_want[1][6][0][1], clamp_cfg[3]); /* Rprop-: delta_min */
}
END_TEST

/* Hand-computed, one weight, defaults: gradients +1, +1, -1, +1 from w = 0.
 *   update 1: no previous gradient, delta 0.1, w = -0.1
 *   update 2: same sign, delta 0.12, w = -0.22
 *   update 3: sign change, delta 0.06; iRprop- does not move (libfann's would go to -0.16)
 *   update 4: stored gradient was zeroed, so delta stays 0.06, w = -0.28 */
START_TEST(irprop_minus_does_not_move_after_a_sign_change)
{
    dfq_rprop_config cfg;
    dfq_rprop_config_default(&cfg);
    ck_assert_int_eq(cfg.variant, DFQ_IRPROP_MINUS);
    dfq_rprop_state st;
    ck_assert_int_eq(dfq_rprop_state_init(&st, 1, &cfg), 0);
    const float g[4] = {1.0f, 1.0f, -1.0f, 1.0f};
    const double want_w[4] = {-0.1, -0.22, -0.22, -0.28};
    const double want_d[4] = {0.1, 0.12, 0.06, 0.06};
    float w = 0.0f;
    for (int t = 0; t < 4; t++) {
        ck_assert_int_eq(dfq_rprop_update(&cfg, &st, &w, &g[t], 1.0), 0);
        ck_assert_double_eq_tol(w, want_w[t], 1e-6);
        ck_assert_double_eq_tol(st.delta[0], want_d[t], 1e-7);
    }
    ck_assert_float_eq(st.prev_grad[0], 1.0f);
    dfq_rprop_state_free(&st);
}
END_TEST

/* A branchy scalar transcription of the published pseudocode (sign of the product in
 * double), to check the vectorised loops over many weights, tails and all branches. */
static void scalar_rule(const dfq_rprop_config *c, size_t n, float *w, const float *grad,
                        float *delta, float *pg, float *ps, double error, double prev_error)
{
    for (size_t i = 0; i < n; i++) {
        float g = grad[i];
        double prod = (double)pg[i] * (double)g;
        float sgn = (float)((g > 0) - (g < 0));
        float step;
        if (prod > 0) {
            delta[i] = fminf(delta[i] * c->eta_plus, c->delta_max);
        } else if (prod < 0) {
            delta[i] = fmaxf(delta[i] * c->eta_minus, c->delta_min);
        }
        if (prod < 0 && c->variant == DFQ_RPROP_PLUS) {
            step = -ps[i];
            g = 0.0f;
        } else if (prod < 0 && c->variant == DFQ_IRPROP_PLUS) {
            step = error > prev_error ? -ps[i] : 0.0f;
            g = 0.0f;
        } else if (prod < 0 && c->variant == DFQ_IRPROP_MINUS) {
            step = 0.0f;
            g = 0.0f;
        } else {
            step = -sgn * delta[i];
        }
        w[i] += step;
        ps[i] = step;
        pg[i] = g;
    }
}

/* Random gradients with about a third zeros and a wide range of magnitudes. */
static void random_grad(dfq_rng *rng, float *g, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint64_t k = dfq_rng_below(rng, 3);
        float mag = ldexpf(1.0f + (float)dfq_rng_uniform(rng), (int)dfq_rng_below(rng, 200) - 140);
        g[i] = k == 0 ? 0.0f : (k == 1 ? mag : -mag);
    }
}

START_TEST(vector_loops_match_scalar_rule)
{
    const size_t n = 1003; /* not a multiple of any vector width */
    float *w = dfq_calloc(n, sizeof *w), *w_ref = dfq_calloc(n, sizeof *w);
    float *g = dfq_calloc(n, sizeof *g), *d_ref = dfq_calloc(n, sizeof *g);
    float *pg_ref = dfq_calloc(n, sizeof *g), *ps_ref = dfq_calloc(n, sizeof *g);
    ck_assert(w && w_ref && g && d_ref && pg_ref && ps_ref);
    for (int v = 0; v < 4; v++) {
        dfq_rprop_config cfg;
        dfq_rprop_config_default(&cfg);
        cfg.variant = variants[v];
        cfg.delta_max = 2.0f;   /* reachable within the run */
        cfg.delta_min = 0.01f;
        dfq_rprop_state st;
        ck_assert_int_eq(dfq_rprop_state_init(&st, n, &cfg), 0);
        dfq_rng rng;
        dfq_rng_seed(&rng, 100 + (uint64_t)v);
        for (size_t i = 0; i < n; i++) {
            w[i] = w_ref[i] = dfq_rng_uniform_float(&rng, -1.0f, 1.0f);
            d_ref[i] = cfg.delta0;
            pg_ref[i] = ps_ref[i] = 0.0f;
        }
        double prev_error = HUGE_VAL;
        long backtracked = 0, held = 0;
        for (int t = 0; t < 60; t++) {
            random_grad(&rng, g, n);
            double error = dfq_rng_uniform(&rng);
            scalar_rule(&cfg, n, w_ref, g, d_ref, pg_ref, ps_ref, error, prev_error);
            prev_error = error;
            ck_assert_int_eq(dfq_rprop_update(&cfg, &st, w, g, error), 0);
            for (size_t i = 0; i < n; i++) {
                ck_assert_msg(w[i] == w_ref[i] && st.delta[i] == d_ref[i] &&
                                  st.prev_grad[i] == pg_ref[i] && st.prev_step[i] == ps_ref[i],
                              "%s update %d weight %zu: w %.9g/%.9g delta %.9g/%.9g",
                              variant_names[v], t, i, w[i], w_ref[i], st.delta[i], d_ref[i]);
                backtracked += st.prev_grad[i] == 0.0f && g[i] != 0.0f;
                held += st.delta[i] == cfg.delta_max || st.delta[i] == cfg.delta_min;
            }
        }
        /* The run must have exercised sign changes and both clamps. */
        if (variants[v] != DFQ_RPROP_MINUS)
            ck_assert_int_gt(backtracked, 1000);
        ck_assert_int_gt(held, 100);
        dfq_rprop_state_free(&st);
    }
    dfq_free(w), dfq_free(w_ref), dfq_free(g), dfq_free(d_ref), dfq_free(pg_ref);
    dfq_free(ps_ref);
}
END_TEST

struct range_job {
    const dfq_rprop_config *cfg;
    dfq_rprop_state *st;
    float *w;
    const float *g;
    double error;
    size_t begin, end;
    int rc;
};

static void *range_worker(void *arg)
{
    struct range_job *j = arg;
    j->rc = dfq_rprop_update_range(j->cfg, j->st, j->w, j->g, j->error, j->begin, j->end);
    return NULL;
}

START_TEST(two_threads_on_ranges_equal_one_update)
{
    const size_t n = 4099, split = 1537;
    float *w1 = dfq_calloc(n, sizeof(float)), *w2 = dfq_calloc(n, sizeof(float));
    float *g = dfq_calloc(n, sizeof(float));
    ck_assert(w1 && w2 && g);
    for (int v = 0; v < 4; v++) {
        dfq_rprop_config cfg;
        dfq_rprop_config_default(&cfg);
        cfg.variant = variants[v];
        dfq_rprop_state a, b;
        ck_assert_int_eq(dfq_rprop_state_init(&a, n, &cfg), 0);
        ck_assert_int_eq(dfq_rprop_state_init(&b, n, &cfg), 0);
        dfq_rng rng;
        dfq_rng_seed(&rng, 7);
        for (size_t i = 0; i < n; i++)
            w1[i] = w2[i] = dfq_rng_uniform_float(&rng, -1.0f, 1.0f);
        for (int t = 0; t < 25; t++) {
            random_grad(&rng, g, n);
            double error = dfq_rng_uniform(&rng);
            ck_assert_int_eq(dfq_rprop_update(&cfg, &a, w1, g, error), 0);
            struct range_job jobs[2] = {{&cfg, &b, w2, g, error, 0, split, -1},
                                        {&cfg, &b, w2, g, error, split, n, -1}};
            pthread_t th;
            ck_assert_int_eq(pthread_create(&th, NULL, range_worker, &jobs[1]), 0);
            range_worker(&jobs[0]);
            ck_assert_int_eq(pthread_join(th, NULL), 0);
            ck_assert_int_eq(jobs[0].rc, 0);
            ck_assert_int_eq(jobs[1].rc, 0);
            ck_assert_int_eq(b.steps, t); /* ranges leave the scalars alone */
            dfq_rprop_finish(&b, error);
            ck_assert_int_eq(b.steps, a.steps);
            ck_assert(b.prev_error == a.prev_error);
            ck_assert_int_eq(memcmp(w1, w2, n * sizeof(float)), 0);
            ck_assert_int_eq(memcmp(a.delta, b.delta, n * sizeof(float)), 0);
            ck_assert_int_eq(memcmp(a.prev_grad, b.prev_grad, n * sizeof(float)), 0);
            ck_assert_int_eq(memcmp(a.prev_step, b.prev_step, n * sizeof(float)), 0);
        }
        dfq_rprop_state_free(&a);
        dfq_rprop_state_free(&b);
    }
    dfq_free(w1), dfq_free(w2), dfq_free(g);
}
END_TEST

START_TEST(config_defaults_and_validation)
{
    dfq_rprop_config c;
    memset(&c, 0xff, sizeof c);
    dfq_rprop_config_default(&c);
    ck_assert_int_eq(c.variant, DFQ_IRPROP_MINUS);
    ck_assert_float_eq(c.eta_plus, 1.2f);
    ck_assert_float_eq(c.eta_minus, 0.5f);
    ck_assert_float_eq(c.delta0, 0.1f);
    ck_assert_float_eq(c.delta_min, 1e-6f);
    ck_assert_float_eq(c.delta_max, 50.0f);
    ck_assert_int_eq(dfq_rprop_config_check(&c), 0);
    ck_assert_int_eq(dfq_rprop_config_check(NULL), DFQ_ERR_INVALID);
    for (int v = 0; v < 4; v++) {
        dfq_rprop_config ok = c;
        ok.variant = variants[v];
        ck_assert_int_eq(dfq_rprop_config_check(&ok), 0);
    }
    /* Boundary values that are allowed. */
    dfq_rprop_config edge = c;
    edge.delta0 = edge.delta_min;
    ck_assert_int_eq(dfq_rprop_config_check(&edge), 0);
    edge.delta0 = edge.delta_max;
    ck_assert_int_eq(dfq_rprop_config_check(&edge), 0);

    struct {
        int field; /* 0 eta_plus, 1 eta_minus, 2 delta0, 3 delta_min, 4 delta_max */
        float value;
    } bad[] = {
        {0, 1.0f},  {0, 0.9f},   {0, NAN},    {0, INFINITY}, {1, 1.0f},  {1, 0.0f},
        {1, -0.5f}, {1, NAN},    {1, 1.5f},   {2, 1e-7f},    {2, 51.0f}, {2, NAN},
        {3, 0.0f},  {3, -1e-6f}, {3, NAN},    {3, 0.2f},     {4, 0.05f}, {4, INFINITY},
        {4, NAN},   {2, -0.1f},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        dfq_rprop_config b = c;
        float *f[5] = {&b.eta_plus, &b.eta_minus, &b.delta0, &b.delta_min, &b.delta_max};
        *f[bad[k].field] = bad[k].value;
        ck_assert_msg(dfq_rprop_config_check(&b) == DFQ_ERR_INVALID, "case %zu accepted", k);
    }
    dfq_rprop_config b = c;
    b.variant = (dfq_rprop_variant)4;
    ck_assert_int_eq(dfq_rprop_config_check(&b), DFQ_ERR_INVALID);
    b.variant = (dfq_rprop_variant)-1;
    ck_assert_int_eq(dfq_rprop_config_check(&b), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(config_bound_lowers_only_what_is_above)
{
    dfq_rprop_config cfg;
    dfq_rprop_config_default(&cfg); /* delta0 0.1 */
    dfq_rprop_config_bound(&cfg, 1e-3f);
    ck_assert_float_eq(cfg.delta_max, 1e-3f);
    ck_assert_float_eq(cfg.delta0, 1e-3f); /* lowered to the bound */
    ck_assert_int_eq(dfq_rprop_config_check(&cfg), DFQ_OK);
    cfg.delta0 = 1e-4f;
    dfq_rprop_config_bound(&cfg, 50.0f);
    ck_assert_float_eq(cfg.delta_max, 50.0f);
    ck_assert_float_eq(cfg.delta0, 1e-4f); /* below the bound: kept */
}
END_TEST

START_TEST(state_init_reset_free)
{
    dfq_rprop_config c;
    dfq_rprop_config_default(&c);
    c.delta0 = 0.25f;
    long live = dfq_alloc_live();
    dfq_rprop_state st;
    ck_assert_int_eq(dfq_rprop_state_init(&st, 33, &c), 0);
    ck_assert_uint_eq(st.n, 33);
    ck_assert_int_eq(dfq_alloc_live(), live + 3);
    for (size_t i = 0; i < 33; i++) {
        ck_assert_float_eq(st.delta[i], 0.25f);
        ck_assert_float_eq(st.prev_grad[i], 0.0f);
        ck_assert_float_eq(st.prev_step[i], 0.0f);
    }
    ck_assert(isinf(st.prev_error) && st.prev_error > 0);
    ck_assert_int_eq(st.steps, 0);

    float w[33] = {0}, g[33];
    for (int i = 0; i < 33; i++)
        g[i] = (float)(i % 3) - 1.0f;
    ck_assert_int_eq(dfq_rprop_update(&c, &st, w, g, 3.0), 0);
    ck_assert_int_eq(dfq_rprop_update(&c, &st, w, g, 2.0), 0);
    ck_assert_float_eq(st.delta[0], 0.25f * 1.2f);
    ck_assert_int_eq(dfq_rprop_state_reset(&st, &c), 0);
    ck_assert_float_eq(st.delta[0], 0.25f);
    ck_assert_float_eq(st.prev_grad[0], 0.0f);
    ck_assert_float_eq(st.prev_step[0], 0.0f);
    ck_assert(isinf(st.prev_error));
    ck_assert_int_eq(st.steps, 0);
    ck_assert_int_eq(dfq_rprop_state_reset(NULL, &c), DFQ_ERR_INVALID);

    dfq_rprop_state_free(&st);
    ck_assert_int_eq(dfq_alloc_live(), live);
    ck_assert(st.n == 0 && !st.delta && !st.prev_grad && !st.prev_step);
    dfq_rprop_state_free(&st); /* twice is fine */
    dfq_rprop_state_free(NULL);

    /* Invalid arguments leave an empty state. */
    dfq_rprop_config badc = c;
    badc.eta_plus = 0.5f;
    ck_assert_int_eq(dfq_rprop_state_init(&st, 10, &badc), DFQ_ERR_INVALID);
    ck_assert(st.n == 0 && !st.delta);
    ck_assert_int_eq(dfq_rprop_state_init(&st, 10, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_state_init(NULL, 10, &c), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_alloc_live(), live);

    /* n = 0 is a valid, empty state. */
    ck_assert_int_eq(dfq_rprop_state_init(&st, 0, &c), 0);
    ck_assert_int_eq(dfq_rprop_update(&c, &st, w, g, 1.0), 0);
    ck_assert_int_eq(st.steps, 1);
    dfq_rprop_state_free(&st);

    /* Every allocation failure returns NOMEM and leaks nothing. */
    int failures = 0;
    for (long k = 1;; k++) {
        dfq_alloc_fail_after(k);
        int rc = dfq_rprop_state_init(&st, 1000, &c);
        dfq_alloc_fail_after(0);
        if (rc == 0) {
            dfq_rprop_state_free(&st);
            break;
        }
        ck_assert_int_eq(rc, DFQ_ERR_NOMEM);
        ck_assert(st.n == 0 && !st.delta && !st.prev_grad && !st.prev_step);
        ck_assert_int_eq(dfq_alloc_live(), live);
        failures++;
    }
    ck_assert_int_eq(failures, 3);
    ck_assert_int_eq(dfq_alloc_live(), live);
}
END_TEST

START_TEST(update_rejects_bad_arguments)
{
    dfq_rprop_config c;
    dfq_rprop_config_default(&c);
    dfq_rprop_state st;
    ck_assert_int_eq(dfq_rprop_state_init(&st, 4, &c), 0);
    float w[4] = {1, 2, 3, 4};
    const float g[4] = {1, 1, 1, 1};
    ck_assert_int_eq(dfq_rprop_update(NULL, &st, w, g, 0.0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_update(&c, NULL, w, g, 0.0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_update(&c, &st, NULL, g, 0.0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_update(&c, &st, w, NULL, 0.0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_update_range(&c, &st, w, g, 0.0, 3, 2), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_rprop_update_range(&c, &st, w, g, 0.0, 0, 5), DFQ_ERR_INVALID);
    dfq_rprop_config badc = c;
    badc.delta_max = -1.0f;
    ck_assert_int_eq(dfq_rprop_update(&badc, &st, w, g, 0.0), DFQ_ERR_INVALID);
    /* Nothing changed. */
    ck_assert_int_eq(st.steps, 0);
    for (int i = 0; i < 4; i++) {
        ck_assert_float_eq(w[i], (float)(i + 1));
        ck_assert_float_eq(st.delta[i], c.delta0);
    }
    /* A range moves only its own weights. */
    ck_assert_int_eq(dfq_rprop_update_range(&c, &st, w, g, 0.0, 1, 3), 0);
    ck_assert_float_eq(w[0], 1.0f);
    ck_assert_float_eq(w[1], 2.0f - 0.1f);
    ck_assert_float_eq(w[2], 3.0f - 0.1f);
    ck_assert_float_eq(w[3], 4.0f);
    ck_assert_int_eq(dfq_rprop_update_range(&c, &st, w, g, 0.0, 4, 4), 0);
    dfq_rprop_state_free(&st);
}
END_TEST

/* Quadratics E(w) = 1/2 (w - c)^T A (w - c) from w = 0, default parameters:
 *  - separable, curvatures 1e-2 ... 1e2: every variant must come within 2e-6 of c in every
 *    coordinate (a few delta_min) and E < 1e-10 in 100 updates (measured: 32 to 51 updates);
 *  - coupled, A = B^T B + I/10 with a random 8 x 8 B: within 1e-4 and E < 1e-9 in 1000
 *    updates (measured: 368 to 502; float gradients then hold the error near 1e-5). */
#define QN 8
static double quadratic(int coupled, const double A[QN][QN], const double *a, const double *c,
                        const float *w, float *grad)
{
    double r[QN], e = 0.0;
    for (int i = 0; i < QN; i++)
        r[i] = (double)w[i] - c[i];
    for (int i = 0; i < QN; i++) {
        double gi = 0.0;
        if (coupled) {
            for (int j = 0; j < QN; j++)
                gi += A[i][j] * r[j];
        } else {
            gi = a[i] * r[i];
        }
        grad[i] = (float)gi;
        e += 0.5 * r[i] * gi;
    }
    return e;
}

START_TEST(minimises_quadratics)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, 2010);
    double a[QN], c[QN], A[QN][QN], B[QN][QN];
    for (int i = 0; i < QN; i++) {
        a[i] = pow(10.0, -2.0 + 4.0 * i / (QN - 1));
        c[i] = 4.0 * dfq_rng_uniform(&rng) - 2.0;
        for (int j = 0; j < QN; j++)
            B[i][j] = dfq_rng_normal(&rng);
    }
    for (int i = 0; i < QN; i++)
        for (int j = 0; j < QN; j++) {
            A[i][j] = i == j ? 0.1 : 0.0;
            for (int k = 0; k < QN; k++)
                A[i][j] += B[k][i] * B[k][j];
        }
    for (int coupled = 0; coupled < 2; coupled++) {
        for (int v = 0; v < 4; v++) {
            dfq_rprop_config cfg;
            dfq_rprop_config_default(&cfg);
            cfg.variant = variants[v];
            dfq_rprop_state st;
            ck_assert_int_eq(dfq_rprop_state_init(&st, QN, &cfg), 0);
            float w[QN] = {0}, g[QN];
            double e0 = quadratic(coupled, A, a, c, w, g), e = e0;
            const int updates = coupled ? 1000 : 100;
            const double tol_w = coupled ? 1e-4 : 2e-6, tol_e = coupled ? 1e-9 : 1e-10;
            for (int t = 0; t < updates; t++) {
                ck_assert_int_eq(dfq_rprop_update(&cfg, &st, w, g, e), 0);
                e = quadratic(coupled, A, a, c, w, g);
            }
            double maxdev = 0.0;
            for (int i = 0; i < QN; i++)
                maxdev = fmax(maxdev, fabs((double)w[i] - c[i]));
            ck_assert_msg(maxdev < tol_w && e < tol_e,
                          "%s on the %s quadratic: max |w - c| %.3g, E %.3g (from %.3g)",
                          variant_names[v], coupled ? "coupled" : "separable", maxdev, e, e0);
            dfq_rprop_state_free(&st);
        }
    }
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("rprop");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, sign_change_sequences_match_reference);
    tcase_add_test(tc, step_sizes_clamp_at_delta_min_and_delta_max);
    tcase_add_test(tc, irprop_minus_does_not_move_after_a_sign_change);
    tcase_add_test(tc, vector_loops_match_scalar_rule);
    tcase_add_test(tc, two_threads_on_ranges_equal_one_update);
    tcase_add_test(tc, config_defaults_and_validation);
    tcase_add_test(tc, config_bound_lowers_only_what_is_above);
    tcase_add_test(tc, state_init_reset_free);
    tcase_add_test(tc, update_rejects_bad_arguments);
    tcase_add_test(tc, minimises_quadratics);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
