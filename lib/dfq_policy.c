/* dfq_policy.c: encoder + Q-function -> actions (dfq_policy.h). */
#include "dfq_policy.h"

#include <limits.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_encoder.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_model.h"
#include "dfq_world.h"

struct dfq_policy {
    dfq_net *encoder;
    dfq_encoder *fast;  /* one image at a time: codes independent of the batch */
    dfq_approx *q;
    size_t actions, inputs, code_size;
    size_t feature_size; /* the Q-function's input: code_size, or 2 x with velocity features */
    float *x, *z, *f;    /* scratch for `capacity` images: pixels, codes, features */
    size_t capacity;
};

void dfq_policy_destroy(dfq_policy *p)
{
    if (!p)
        return;
    dfq_encoder_destroy(p->fast);
    dfq_net_destroy(p->encoder);
    dfq_approx_destroy(p->q);
    dfq_free(p->x);
    dfq_free(p->z);
    dfq_free(p->f);
    dfq_free(p);
}

int dfq_policy_create(dfq_policy **out, const dfq_net *encoder, const dfq_approx *q,
                      size_t actions, int threads)
{
    *out = NULL;
    /* the Q-function's input: the code, or the code and its change (velocity features) */
    if (!encoder || (q && dfq_approx_dim(q) != dfq_net_outputs(encoder) &&
                     dfq_approx_dim(q) != 2 * dfq_net_outputs(encoder)))
        return DFQ_ERR_INVALID;
    if (q)
        actions = dfq_approx_actions(q);
    if (actions < 1)
        return DFQ_ERR_INVALID;
    dfq_policy *p = dfq_calloc(1, sizeof *p);
    if (!p)
        return DFQ_ERR_NOMEM;
    p->actions = actions;
    int rc = dfq_net_slice(&p->encoder, encoder, 0, encoder->n_layers);
    if (!rc)
        rc = dfq_encoder_create(&p->fast, p->encoder, 1);
    if (!rc && q)
        rc = dfq_approx_clone(&p->q, q);
    if (rc) {
        dfq_policy_destroy(p);
        return rc;
    }
    p->inputs = dfq_net_inputs(p->encoder);
    p->code_size = dfq_net_outputs(p->encoder);
    p->feature_size = q ? dfq_approx_dim(q) : p->code_size;
    *out = p;
    return DFQ_OK;
}

int dfq_policy_from_model(dfq_policy **out, const uint8_t *buf, size_t len, size_t actions,
                          int threads, int *generation)
{
    *out = NULL;
    if (generation)
        *generation = -1;
    dfq_model_section sections[DFQ_MODEL_MAX_SECTIONS];
    int n = 0;
    int rc = dfq_model_unpack(buf, len, sections, DFQ_MODEL_MAX_SECTIONS, &n);
    if (rc)
        return rc;
    const dfq_model_section *net_s = dfq_model_find(sections, n, DFQ_MODEL_NET);
    const dfq_model_section *q_s = dfq_model_find(sections, n, DFQ_MODEL_QFUNCTION);
    const dfq_model_section *meta = dfq_model_find(sections, n, DFQ_MODEL_META);
    if (!net_s)
        return DFQ_ERR_MALFORMED;
    dfq_net *encoder = NULL;
    dfq_approx *q = NULL;
    rc = dfq_model_net_decode(net_s->data, net_s->size, NULL, &encoder);
    if (!rc && q_s) {
        size_t used = 0;
        rc = dfq_approx_deserialize(&q, q_s->data, q_s->size, &used);
        if (!rc && used != q_s->size)
            rc = DFQ_ERR_MALFORMED;
    }
    if (!rc)
        rc = dfq_policy_create(out, encoder, q, actions, threads);
    if (!rc && generation && meta) {
        long g = dfq_model_meta_value(meta->data, meta->size, "generation");
        *generation = g <= INT_MAX ? (int)g : -1;
    }
    dfq_net_destroy(encoder);
    dfq_approx_destroy(q);
    return rc;
}

size_t dfq_policy_inputs(const dfq_policy *p) { return p->inputs; }
size_t dfq_policy_actions(const dfq_policy *p) { return p->actions; }
size_t dfq_policy_code_size(const dfq_policy *p) { return p->code_size; }
const dfq_net *dfq_policy_encoder(const dfq_policy *p) { return p->encoder; }
const dfq_approx *dfq_policy_qfunction(const dfq_policy *p) { return p->q; }

static int reserve(dfq_policy *p, size_t n)
{
    if (n <= p->capacity)
        return DFQ_OK;
    float *x = dfq_alloc(n * p->inputs * sizeof *x), *z = dfq_alloc(n * p->code_size * sizeof *z);
    float *f = dfq_alloc(n * p->feature_size * sizeof *f);
    if (!x || !z || !f) {
        dfq_free(x);
        dfq_free(z);
        dfq_free(f);
        return DFQ_ERR_NOMEM;
    }
    dfq_free(p->x);
    dfq_free(p->z);
    dfq_free(p->f);
    p->x = x;
    p->z = z;
    p->f = f;
    p->capacity = n;
    return DFQ_OK;
}

int dfq_policy_encode(dfq_policy *p, const uint8_t *images, size_t n, float *codes)
{
    if (!p || !images || !codes)
        return DFQ_ERR_INVALID;
    int rc = reserve(p, n);
    if (rc)
        return rc;
    dfq_world_unquantize(images, n * p->inputs, p->x);
    for (size_t i = 0; i < n && !rc; i++)
        rc = dfq_encoder_encode(p->fast, p->x + i * p->inputs, codes + i * p->code_size);
    return rc;
}

int dfq_policy_act(dfq_policy *p, const uint8_t *images, size_t n, double epsilon, dfq_rng *rng,
                   int *actions, float *codes, double *values)
{
    return dfq_policy_act_after(p, images, NULL, n, epsilon, rng, actions, codes, values);
}

int dfq_policy_velocity(const dfq_policy *p)
{
    return p->feature_size > p->code_size;
}

/* The Q-function's inputs of the n images whose codes are in p->z: the codes, or with
 * velocity features (z, z - z_prev), z_prev = prev [n][code size] (NULL: z, a start). */
static const float *features(dfq_policy *p, const float *prev, size_t n)
{
    if (p->feature_size == p->code_size)
        return p->z;
    size_t d = p->code_size;
    for (size_t i = 0; i < n; i++) {
        const float *z = p->z + i * d, *zp = prev ? prev + i * d : z;
        float *f = p->f + i * 2 * d;
        for (size_t k = 0; k < d; k++) {
            f[k] = z[k];
            f[d + k] = z[k] - zp[k];
        }
    }
    return p->f;
}

int dfq_policy_act_after(dfq_policy *p, const uint8_t *images, const float *prev_codes, size_t n,
                         double epsilon, dfq_rng *rng, int *actions, float *codes, double *values)
{
    if (!p || !images || !rng || !actions || !(epsilon >= 0.0 && epsilon <= 1.0))
        return DFQ_ERR_INVALID;
    int rc = reserve(p, n);
    if (!rc)
        rc = dfq_policy_encode(p, images, n, p->z);
    const float *feat = rc ? NULL : features(p, prev_codes, n);
    for (size_t i = 0; i < n && !rc; i++) {
        const float *z = feat + i * p->feature_size;
        double v = 0.0;
        int a;
        if (!p->q)
            a = (int)dfq_rng_below(rng, p->actions);
        else if (epsilon > 0.0)
            a = dfq_fqi_epsilon_greedy(p->q, z, epsilon, rng);
        else if ((a = dfq_fqi_greedy(p->q, z, &v)) == DFQ_ERR_EMPTY)
            a = (int)dfq_rng_below(rng, p->actions);
        if (a < 0)
            return a;
        if (p->q && values && epsilon > 0.0)
            dfq_fqi_greedy(p->q, z, &v);
        actions[i] = a;
        if (values)
            values[i] = v;
        if (codes)
            memcpy(codes + i * p->code_size, p->z + i * p->code_size, p->code_size * sizeof *z);
    }
    return rc;
}
