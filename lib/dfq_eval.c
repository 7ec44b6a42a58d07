/* dfq_eval.c: in-process observation and greedy evaluation (dfq_eval.h). */
#include "dfq_eval.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

int dfq_eval_observe(dfq_state s, int width, int height, int ppm, double sigma, dfq_rng *rng,
                     uint8_t *pixels)
{
    if (width < 1 || height < 1 || !pixels || (sigma > 0 && !rng))
        return DFQ_ERR_INVALID;
    size_t n = (size_t)width * (size_t)height;
    float *f = dfq_alloc(n * sizeof *f);
    if (!f)
        return DFQ_ERR_NOMEM;
    int rc = dfq_world_render(s, width, height, ppm, f);
    if (!rc) {
        if (sigma > 0)
            dfq_world_add_noise(f, n, sigma, rng);
        dfq_world_quantize(f, n, pixels);
    }
    dfq_free(f);
    return rc;
}

int dfq_eval_greedy(dfq_policy *policy, double sigma, dfq_rng *rng, dfq_eval_result *result)
{
    enum { N = DFQ_WORLD_EVAL_STARTS, SIDE = DFQ_WORLD_IMAGE_SIDE };
    if (!policy || !result || dfq_policy_inputs(policy) != SIDE * SIDE)
        return DFQ_ERR_INVALID;
    dfq_state starts[N];
    dfq_world_eval_starts(starts);
    dfq_world_episode ep[N];
    int active[N], actions[N];
    uint8_t *images = dfq_alloc((size_t)N * SIDE * SIDE);
    if (!images)
        return DFQ_ERR_NOMEM;
    memset(result, 0, sizeof *result);
    for (int i = 0; i < N; i++)
        dfq_world_episode_begin(&ep[i], starts[i]);
    int rc = DFQ_OK;
    for (int step = 0; step < DFQ_WORLD_MAX_STEPS && !rc; step++) {
        int n = 0;
        for (int i = 0; i < N && !rc; i++)
            if (!ep[i].terminal && !ep[i].timeout) {
                active[n] = i;
                rc = dfq_eval_observe(ep[i].state, SIDE, SIDE, DFQ_WORLD_PIXELS_PER_METRE, sigma, rng,
                                      images + (size_t)n * SIDE * SIDE);
                n++;
            }
        if (rc || n == 0)
            break;
        rc = dfq_policy_act(policy, images, (size_t)n, 0.0, rng, actions, NULL, NULL);
        for (int k = 0; k < n && !rc; k++) {
            double reward;
            rc = dfq_world_episode_step(&ep[active[k]], actions[k], &reward);
        }
    }
    dfq_free(images);
    if (rc)
        return rc;
    double total = 0;
    for (int i = 0; i < N; i++) {
        int col, row;
        dfq_world_cell_of(starts[i], &col, &row);
        result->steps[i] = ep[i].steps;
        result->reached[i] = ep[i].terminal;
        result->successes += ep[i].terminal;
        result->optimal += ep[i].terminal && ep[i].steps == dfq_world_optimal_steps(col, row);
        total -= ep[i].steps;
    }
    result->mean_reward = total / N;
    return DFQ_OK;
}
