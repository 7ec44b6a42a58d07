/* fuzz_policy.c: libFuzzer target for the agent's model loader dfq_policy_from_model
 * (lib/dfq_policy.h): a model file with an encoder, an optional Q-function and metadata, on
 * the input as it is and resealed (fuzz_common.h, which also reseals the Q-function inside).
 *
 * Checks: 0 or a DFQ_ERR_* code, nothing allocated on failure; a loaded policy encodes an
 * image made of the input's bytes and chooses an action in range, greedily and
 * epsilon-greedily, and its code size matches its Q-function's dimension.
 */
#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_policy.h"
#include "fuzz_common.h"

#define ACTIONS 4
#define MAX_INPUTS 65536 /* larger encoders load but are not run (time per input) */

static int known_code(int rc)
{
    return rc == DFQ_OK || strcmp(dfq_error_name(rc), "DFQ_ERR_UNKNOWN") != 0;
}

static void check_act(dfq_policy *p, const uint8_t *data, size_t size)
{
    size_t inputs = dfq_policy_inputs(p), code = dfq_policy_code_size(p);
    const dfq_approx *q = dfq_policy_qfunction(p);
    size_t actions = q ? dfq_approx_actions(q) : ACTIONS;
    FUZZ_CHECK(inputs >= 1 && code >= 1);
    if (q)
        FUZZ_CHECK(dfq_approx_dim(q) == code);
    if (inputs > MAX_INPUTS)
        return;
    uint8_t *img = malloc(inputs);
    float *codes = malloc(code * sizeof *codes);
    if (!img || !codes)
        goto done;
    for (size_t i = 0; i < inputs; i++)
        img[i] = size ? data[i % size] : 0;
    dfq_rng rng;
    dfq_rng_seed(&rng, size);
    for (int k = 0; k < 2; k++) {
        int a = -1;
        double v = 0.0;
        int rc = dfq_policy_act(p, img, 1, k ? 0.5 : 0.0, &rng, &a, codes, &v);
        FUZZ_CHECK(known_code(rc) && rc <= 0);
        if (rc == DFQ_OK)
            FUZZ_CHECK(a >= 0 && (size_t)a < actions);
    }
done:
    free(img);
    free(codes);
}

static void check(const uint8_t *b, size_t len)
{
    long live = dfq_alloc_live();
    dfq_policy *p = (dfq_policy *)1;
    int generation = 7;
    int rc = dfq_policy_from_model(&p, b, len, ACTIONS, 1, &generation);
    FUZZ_CHECK(known_code(rc) && rc <= 0);
    if (rc) {
        FUZZ_CHECK(p == NULL && dfq_alloc_live() == live);
        return;
    }
    FUZZ_CHECK(p != NULL);
    check_act(p, b, len);
    dfq_policy_destroy(p);
    FUZZ_CHECK(dfq_alloc_live() == live);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_check_as_is_and_resealed(data, size, check, fuzz_reseal_model);
    return 0;
}
