/* dfq_act.h: acting, the paper's step B, in process: one training episode of a task seen
 * through a sensor, the agent epsilon-greedy on its current policy, every transition stored
 * in the DFQ loop. The experiment tools call it; the agent daemon acts the same way over LCM,
 * one step per observation message. */
#ifndef DFQ_ACT_H
#define DFQ_ACT_H

#include "dfq_loop.h"
#include "dfq_policy.h"
#include "dfq_task.h"

typedef struct dfq_act_stats {
    int steps;             /* steps of the episode */
    double ret;            /* its return */
    int terminal, timeout; /* how it ended */
    double seconds_policy; /* time in the policy (encoding and the Q-function) */
} dfq_act_stats;

/* Runs one episode of task t from start: observe through sn, act with policy (epsilon-greedy,
 * draws from act_rng; velocity features from the episode's previous code; with the loop's
 * frames = 2 its input is the pair of the episode's previous and current images, built as
 * the loop builds it, dfq_frames.h), step (the task's
 * noise from world_rng), store (o, a, r, o') in loop with its terminal and timeout flags,
 * until the episode ends. The sensor's noise comes from world_rng too, before and after each
 * step. stats may be NULL. Returns 0 or the first error. */
int dfq_act_episode(dfq_loop *loop, dfq_policy *policy, const dfq_task *t, const dfq_sensor *sn,
                    const dfq_task_state *start, double epsilon, dfq_rng *world_rng, dfq_rng *act_rng,
                    dfq_act_stats *stats);

#endif
