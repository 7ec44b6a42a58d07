/* dfq_eval.h: running the grid world in process: observing a state (reference renderer, noise,
 * 8-bit quantisation) and the paper's evaluation (section VI): the greedy policy from each of
 * the 30 start states (cell centres), at most 20 steps, fresh noise; the score is the average
 * reward, minus the mean number of steps (an episode that misses the goal scores -20). */
#ifndef DFQ_EVAL_H
#define DFQ_EVAL_H

#include <stdint.h>

#include "dfq_policy.h"
#include "dfq_world.h"

/* 8-bit observation of s: width x height pixels at ppm pixels per metre, noise sigma drawn
 * from rng (sigma 0: no draws). */
int dfq_eval_observe(dfq_state s, int width, int height, int ppm, double sigma, dfq_rng *rng,
                     uint8_t *pixels);

typedef struct dfq_eval_result {
    double mean_reward;                   /* average over the 30 starts */
    int steps[DFQ_WORLD_EVAL_STARTS];     /* steps of each start's episode (20: missed) */
    int reached[DFQ_WORLD_EVAL_STARTS];   /* 1 if it ended in the goal */
    int optimal;                          /* starts that needed exactly the optimal steps */
    int successes;                        /* starts that reached the goal */
} dfq_eval_result;

/* Greedy evaluation of the policy from the 30 starts (all episodes advance together, one
 * batch of images per step), images of the policy's input size (30 x 30, 5 px/m). */
int dfq_eval_greedy(dfq_policy *policy, double sigma, dfq_rng *rng, dfq_eval_result *result);

#endif
