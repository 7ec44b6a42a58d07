/* dfq_eval.c: the greedy evaluation and the maze's reference observation (dfq_eval.h). */
#include "dfq_eval.h"

#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_frames.h"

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

void dfq_eval_score(const dfq_task *t, int n, const int *steps, const int *reached, const double *returns,
                    dfq_eval_result *result)
{
    memset(result, 0, sizeof *result);
    result->num_starts = n;
    double total = 0;
    for (int i = 0; i < n; i++) {
        double r = returns ? returns[i] : -(double)steps[i];
        result->steps[i] = steps[i];
        result->reached[i] = reached[i];
        result->returns[i] = r;
        result->successes += reached[i] != 0;
        result->optimal += reached[i] && t->optimal_return && r >= t->optimal_return(t, i) - 1e-9;
        total += r;
    }
    result->mean_reward = n > 0 ? total / n : 0;
}

/* Steps the active episodes ep[active[k]] with actions[k]. */
static int step_all(const dfq_task *t, dfq_task_episode *ep, const int *active, const int *actions, int n,
                    dfq_rng *rng)
{
    int rc = DFQ_OK;
    for (int k = 0; k < n && !rc; k++)
        rc = dfq_task_episode_step(t, &ep[active[k]], actions[k], rng, NULL);
    return rc;
}

int dfq_eval_run(const dfq_task *t, const dfq_sensor *sn, dfq_policy *policy, dfq_rng *rng,
                 dfq_eval_result *result)
{
    if (!t || !sn || !policy || !result || t->num_eval_starts < 1 || t->num_eval_starts > DFQ_EVAL_MAX_STARTS ||
        !dfq_frames_per_input(dfq_policy_inputs(policy), (size_t)sn->width * (size_t)sn->height))
        return DFQ_ERR_INVALID;
    const int n_starts = t->num_eval_starts;
    const size_t px = (size_t)sn->width * (size_t)sn->height, d = dfq_policy_code_size(policy);
    /* two frames (dfq_frames.h): the batch's inputs are the pairs (episode's last image,
     * current image) built from `seen` [n][px], each episode's last image kept in `lastimg` */
    const size_t frames = dfq_frames_per_input(dfq_policy_inputs(policy), px);
    const int velocity = dfq_policy_velocity(policy);
    dfq_task_episode *ep = dfq_alloc((size_t)n_starts * sizeof *ep);
    int *active = dfq_alloc((size_t)n_starts * sizeof *active), *actions = dfq_alloc((size_t)n_starts * sizeof *actions);
    uint8_t *images = dfq_alloc((size_t)n_starts * px * frames);
    uint8_t *seen = frames == 2 ? dfq_alloc((size_t)n_starts * px) : NULL;
    uint8_t *lastimg = frames == 2 ? dfq_alloc((size_t)n_starts * px) : NULL;
    /* velocity features: each episode's last code, and the batch's previous and new codes */
    float *last = velocity ? dfq_alloc((size_t)n_starts * d * sizeof *last) : NULL;
    float *prev = velocity ? dfq_alloc((size_t)n_starts * d * sizeof *prev) : NULL;
    float *now = velocity ? dfq_alloc((size_t)n_starts * d * sizeof *now) : NULL;
    int rc = ep && active && actions && images && (!velocity || (last && prev && now)) &&
                     (frames == 1 || (seen && lastimg))
                 ? DFQ_OK
                 : DFQ_ERR_NOMEM;
    for (int i = 0; i < n_starts && !rc; i++) {
        dfq_task_state s;
        t->eval_start(t, i, &s);
        dfq_task_episode_begin(&ep[i], &s);
    }
    for (int step = 0; step < t->step_cap && !rc; step++) {
        int n = 0;
        for (int i = 0; i < n_starts && !rc; i++)
            if (!ep[i].terminal && !ep[i].timeout) {
                active[n] = i;
                rc = sn->observe(sn, &ep[i].state, rng, (frames == 2 ? seen : images) + (size_t)n * px);
                n++;
            }
        if (rc || n == 0)
            break;
        for (int k = 0; frames == 2 && k < n; k++) {
            uint8_t *cur = seen + (size_t)k * px, *mine = lastimg + (size_t)active[k] * px;
            dfq_frames_stack(step > 0 ? mine : NULL, cur, px, images + (size_t)k * 2 * px);
            memcpy(mine, cur, px);
        }
        for (int k = 0; velocity && step > 0 && k < n; k++)
            memcpy(prev + (size_t)k * d, last + (size_t)active[k] * d, d * sizeof *prev);
        rc = dfq_policy_act_after(policy, images, step > 0 ? prev : NULL, (size_t)n, 0.0, rng, actions, now, NULL);
        for (int k = 0; velocity && !rc && k < n; k++)
            memcpy(last + (size_t)active[k] * d, now + (size_t)k * d, d * sizeof *last);
        if (!rc)
            rc = step_all(t, ep, active, actions, n, rng);
    }
    if (!rc) {
        int *steps = active, *reached = actions; /* reused: every episode has ended */
        double *returns = dfq_alloc((size_t)n_starts * sizeof *returns);
        rc = returns ? DFQ_OK : DFQ_ERR_NOMEM;
        for (int i = 0; i < n_starts && !rc; i++) {
            steps[i] = ep[i].steps;
            reached[i] = t->success(t, ep[i].terminal, ep[i].timeout);
            returns[i] = ep[i].ret;
        }
        if (!rc)
            dfq_eval_score(t, n_starts, steps, reached, returns, result);
        dfq_free(returns);
    }
    dfq_free(now);
    dfq_free(prev);
    dfq_free(last);
    dfq_free(lastimg);
    dfq_free(seen);
    dfq_free(images);
    dfq_free(actions);
    dfq_free(active);
    dfq_free(ep);
    return rc;
}
