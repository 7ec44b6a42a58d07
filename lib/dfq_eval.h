/* dfq_eval.h: the greedy evaluation of a policy on a task (the paper's section VI for the
 * maze: the greedy policy from each of the 30 start states, at most 20 steps, fresh noise;
 * the score is the average return, minus the mean number of steps there, an episode that
 * misses the goal scoring -20), and the maze's reference observation of a state. One
 * implementation for the in-process runs, the camera runs and the agent daemon. */
#ifndef DFQ_EVAL_H
#define DFQ_EVAL_H

#include <stdint.h>

#include "dfq_policy.h"
#include "dfq_task.h"
#include "dfq_world.h"

/* Evaluation episodes a result holds at most (the evaluation message's limit). */
#define DFQ_EVAL_MAX_STARTS 1024

/* 8-bit observation of the maze state s: width x height pixels at ppm pixels per metre,
 * noise sigma drawn from rng (sigma 0: no draws). */
int dfq_eval_observe(dfq_state s, int width, int height, int ppm, double sigma, dfq_rng *rng,
                     uint8_t *pixels);

typedef struct dfq_eval_result {
    int num_starts;                        /* evaluation episodes */
    double mean_reward;                    /* their average return */
    int steps[DFQ_EVAL_MAX_STARTS];        /* steps of each episode */
    int reached[DFQ_EVAL_MAX_STARTS];      /* 1 if the task counts it a success */
    double returns[DFQ_EVAL_MAX_STARTS];   /* the return of each */
    int optimal;                           /* successes with the optimal return (if known) */
    int successes;
} dfq_eval_result;

/* Scores n evaluation episodes of task t from their steps, successes and returns (NULL: -1
 * per step, the maze's rewards): fills result. */
void dfq_eval_score(const dfq_task *t, int n, const int *steps, const int *reached, const double *returns,
                    dfq_eval_result *result);

/* Greedy evaluation of the policy on task t seen through sensor sn: one episode from each
 * evaluation start, all advancing together (one batch of images per step), noise and noisy
 * dynamics drawn from rng. The policy must take the sensor's width x height inputs, or twice
 * that: two frames (dfq_loop_config.frames = 2), each episode's previous and current image
 * stacked (dfq_frames.h; its first image repeated at its start). */
int dfq_eval_run(const dfq_task *t, const dfq_sensor *sn, dfq_policy *policy, dfq_rng *rng,
                 dfq_eval_result *result);

#endif
