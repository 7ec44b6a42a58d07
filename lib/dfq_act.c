/* dfq_act.c: one training episode in process (dfq_act.h). */
#include "dfq_act.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_train.h"

int dfq_act_episode(dfq_loop *loop, dfq_policy *policy, const dfq_task *t, const dfq_sensor *sn,
                    const dfq_task_state *start, double epsilon, dfq_rng *world_rng, dfq_rng *act_rng,
                    dfq_act_stats *stats)
{
    if (!loop || !policy || !t || !sn || !start ||
        dfq_policy_inputs(policy) != dfq_loop_frames(loop) * (size_t)sn->width * (size_t)sn->height)
        return DFQ_ERR_INVALID;
    const size_t px = (size_t)sn->width * (size_t)sn->height, d = dfq_policy_code_size(policy);
    const size_t frames = dfq_loop_frames(loop);
    uint8_t *before = dfq_alloc(px), *after = dfq_alloc(px);
    /* frames 2: the policy's input, the pair (earlier, before) as the loop builds it */
    uint8_t *earlier = frames == 2 ? dfq_alloc(px) : NULL, *pair = frames == 2 ? dfq_alloc(2 * px) : NULL;
    float *prev = dfq_alloc(d * sizeof *prev), *code = dfq_alloc(d * sizeof *code);
    int rc = before && after && prev && code && (frames == 1 || (earlier && pair)) ? DFQ_OK : DFQ_ERR_NOMEM;
    dfq_act_stats st = {0};
    dfq_task_episode ep;
    dfq_task_episode_begin(&ep, start);
    if (!rc)
        rc = sn->observe(sn, &ep.state, world_rng, before);
    while (!rc && !ep.terminal && !ep.timeout) {
        int action;
        double reward, t0 = dfq_train_clock();
        if (frames == 2)
            dfq_frames_stack(ep.steps > 0 ? earlier : NULL, before, px, pair);
        rc = dfq_policy_act_after(policy, frames == 2 ? pair : before, ep.steps > 0 ? prev : NULL, 1, epsilon,
                                  act_rng, &action, code, NULL);
        st.seconds_policy += dfq_train_clock() - t0;
        if (!rc)
            memcpy(prev, code, d * sizeof *prev);
        if (!rc)
            rc = dfq_task_episode_step(t, &ep, action, world_rng, &reward);
        if (!rc)
            rc = sn->observe(sn, &ep.state, world_rng, after);
        unsigned flags = (ep.terminal ? DFQ_FQI_TERMINAL : 0) | (ep.timeout ? DFQ_FQI_TIMEOUT : 0);
        if (!rc)
            rc = dfq_loop_add_transition_images(loop, before, action, reward, after, flags, NULL);
        if (frames == 2)
            memcpy(earlier, before, px);
        memcpy(before, after, px);
    }
    st.steps = ep.steps;
    st.ret = ep.ret;
    st.terminal = ep.terminal;
    st.timeout = ep.timeout;
    if (stats)
        *stats = st;
    dfq_free(pair);
    dfq_free(earlier);
    dfq_free(code);
    dfq_free(prev);
    dfq_free(after);
    dfq_free(before);
    return rc;
}
