/* portable_fixture.c: the fixed observations of the cross-target model test and their results
 * through a policy (portable_fixture.h). */
#include "portable_fixture.h"

#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_world.h"

int portable_result_of(dfq_policy *p, int i, portable_result *out)
{
    enum { SIDE = DFQ_WORLD_IMAGE_SIDE };
    if (i < 0 || i >= PORTABLE_IMAGES || dfq_policy_code_size(p) > PORTABLE_MAX_CODE ||
        dfq_policy_inputs(p) != SIDE * SIDE)
        return DFQ_ERR_INVALID;
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    dfq_state s = starts[4 * i];
    dfq_rng rng;
    dfq_rng_seed(&rng, 100 + (uint64_t)i);
    uint8_t image[SIDE * SIDE];
    out->x = s.x;
    out->y = s.y;
    out->sigma = i % 2 ? 0.1 : 0.0;
    int rc = dfq_eval_observe(s, SIDE, SIDE, DFQ_WORLD_PIXELS_PER_METRE, out->sigma, &rng, image);
    if (rc)
        return rc;
    out->crc = dfq_crc32(0, image, sizeof image);
    return dfq_policy_act(p, image, 1, 0.0, &rng, &out->action, out->code, &out->value);
}
