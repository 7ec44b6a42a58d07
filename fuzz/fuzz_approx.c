/* fuzz_approx.c: libFuzzer target for the Q-function deserialiser dfq_approx_deserialize
 * (lib/dfq_approx.h), on the input as it is and resealed (fuzz_common.h).
 *
 * Checks: 0 or a DFQ_ERR_* code, nothing allocated on failure, *consumed within the input;
 * a loaded Q-function evaluates at points taken from the input without faults (weights
 * non-negative, summing to 1, parameter indices in range), serialises to exactly
 * dfq_approx_serialized_size bytes, and that serialisation loads back and serialises again
 * to the same bytes.
 */
#include <math.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_error.h"
#include "fuzz_common.h"

static int known_code(int rc)
{
    return rc == DFQ_OK || strcmp(dfq_error_name(rc), "DFQ_ERR_UNKNOWN") != 0;
}

/* Evaluates q at a few points made of the input's bytes. */
static void check_eval(const dfq_approx *q, const uint8_t *data, size_t size)
{
    size_t dim = dfq_approx_dim(q), actions = dfq_approx_actions(q);
    size_t maxw = dfq_approx_max_weights(q), params = dfq_approx_params(q);
    FUZZ_CHECK(dim >= 1 && dim <= DFQ_APPROX_MAX_DIM && actions >= 1 &&
               actions <= DFQ_APPROX_MAX_ACTIONS);
    float z[DFQ_APPROX_MAX_DIM];
    double qv[DFQ_APPROX_MAX_ACTIONS];
    uint32_t *idx = malloc((maxw ? maxw : 1) * sizeof *idx);
    double *w = malloc((maxw ? maxw : 1) * sizeof *w);
    if (!idx || !w) {
        free(idx);
        free(w);
        return;
    }
    for (int p = 0; p < 4; p++) {
        for (size_t i = 0; i < dim; i++) { /* bytes of the input as a signed offset, or 0 */
            size_t at = (size_t)p * dim + i;
            z[i] = at < size ? ((float)data[at] - 128.0f) / 16.0f : 0.0f;
        }
        int informed = dfq_approx_eval(q, z, qv, NULL);
        FUZZ_CHECK(informed >= 0 && (size_t)informed <= actions);
        for (size_t a = 0; a < actions && a < 8; a++) {
            int m = dfq_approx_weights(q, z, a, idx, w);
            FUZZ_CHECK(m >= 0 && (size_t)m <= maxw);
            double sum = 0.0;
            for (int k = 0; k < m; k++) {
                FUZZ_CHECK(idx[k] < params && w[k] >= 0.0);
                sum += w[k];
            }
            FUZZ_CHECK(m == 0 || fabs(sum - 1.0) < 1e-6);
        }
        (void)dfq_approx_support(q, z);
        (void)dfq_approx_region(q, z);
    }
    free(idx);
    free(w);
}

static void check_round_trip(const dfq_approx *q)
{
    size_t n = dfq_approx_serialized_size(q);
    uint8_t *a = malloc(n), *b = malloc(n);
    size_t wa = 0, wb = 0, used = 0;
    dfq_approx *back = NULL;
    if (!a || !b)
        goto done;
    FUZZ_CHECK(dfq_approx_serialize(q, a, n, &wa) == DFQ_OK && wa == n);
    int rc = dfq_approx_deserialize(&back, a, n, &used);
    if (rc == DFQ_ERR_NOMEM)
        goto done;
    FUZZ_CHECK(rc == DFQ_OK && used == n);
    FUZZ_CHECK(dfq_approx_serialize(back, b, n, &wb) == DFQ_OK && wb == n);
    FUZZ_CHECK(memcmp(a, b, n) == 0);
done:
    dfq_approx_destroy(back);
    free(a);
    free(b);
}

static void check(const uint8_t *b, size_t len)
{
    long live = dfq_alloc_live();
    dfq_approx *q = (dfq_approx *)1;
    size_t used = (size_t)-1;
    int rc = dfq_approx_deserialize(&q, b, len, &used);
    FUZZ_CHECK(known_code(rc) && rc <= 0);
    if (rc) {
        FUZZ_CHECK(q == NULL && dfq_alloc_live() == live);
        return;
    }
    FUZZ_CHECK(q != NULL && used <= len);
    check_eval(q, b, len);
    check_round_trip(q);
    dfq_approx *c = NULL;
    if (dfq_approx_clone(&c, q) == DFQ_OK)
        check_eval(c, b + len / 2, len - len / 2);
    dfq_approx_destroy(c);
    dfq_approx_destroy(q);
    FUZZ_CHECK(dfq_alloc_live() == live);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_check_as_is_and_resealed(data, size, check, fuzz_reseal_approx);
    return 0;
}
