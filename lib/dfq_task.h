/* dfq_task.h: what a task is to DFQ, and what a sensor is.
 *
 * A task (dfq_task) is a Markov decision process with a true state of up to
 * DFQ_TASK_MAX_STATE numbers that DFQ never sees: its actions (count and names), its
 * dynamics (one step: next state, reward, terminal; the step cap makes a timeout, which is
 * not terminal), its training starts (drawn at random), its evaluation starts (fixed, in
 * order) and, where one is known, the optimal return from each evaluation start.
 * A sensor (dfq_sensor) turns a true state into an 8-bit image: the reference renderer with
 * its noise, a simulated camera, or anything else with a fixed image size. DFQ learns from
 * the sensor's images; the true state is only for the evaluation's score and for pictures.
 *
 * The paper's grid world is the first task (dfq_task_maze) and its reference renderer the
 * first sensor (dfq_task_maze_sensor). docs/tasks.md says how to add one.
 */
#ifndef DFQ_TASK_H
#define DFQ_TASK_H

#include <stdint.h>

#include "dfq_rng.h"

#define DFQ_TASK_MAX_STATE 8
#define DFQ_TASK_MAX_ACTIONS 16

typedef struct dfq_task_state {
    double v[DFQ_TASK_MAX_STATE]; /* the first state_dim are used */
} dfq_task_state;

typedef struct dfq_task dfq_task;
struct dfq_task {
    const char *name;
    int state_dim;       /* 1..DFQ_TASK_MAX_STATE */
    int num_actions;     /* 1..DFQ_TASK_MAX_ACTIONS */
    int step_cap;        /* steps of an episode before its timeout */
    int num_eval_starts; /* evaluation episodes, from eval_start(0 .. num_eval_starts - 1) */
    const char *const *action_names; /* num_actions names */
    const char *const *state_names;  /* state_dim names (for CSV headers and plots) */
    /* A training episode's start, drawn from rng. */
    void (*random_start)(const dfq_task *t, dfq_rng *rng, dfq_task_state *s);
    /* Evaluation start i (0 <= i < num_eval_starts). */
    void (*eval_start)(const dfq_task *t, int i, dfq_task_state *s);
    /* One step from s with a valid action: *next, *reward, *terminal (an absorbing state
     * was entered). rng serves a task with noisy dynamics. */
    void (*step)(const dfq_task *t, const dfq_task_state *s, int action, dfq_rng *rng, dfq_task_state *next,
                 double *reward, int *terminal);
    /* 1 if an evaluation episode that ended so counts as a success (the maze: it reached
     * the goal). */
    int (*success)(const dfq_task *t, int terminal, int timeout);
    /* The optimal return from evaluation start i; NULL when no optimum is known. */
    double (*optimal_return)(const dfq_task *t, int i);
    /* 1 if s may start an episode (a start state asked for over the bus, which may be
     * anything); NULL: every state with finite numbers. The maze: a free cell. */
    int (*start_allowed)(const dfq_task *t, const dfq_task_state *s);
    const void *self; /* the implementation's data */
};

/* The paper's grid world (dfq_world.h): state (x, y), actions north, south, east, west,
 * 20 steps, the 30 cell centres as evaluation starts, optimal returns by breadth-first
 * search. */
const dfq_task *dfq_task_maze(void);

/* One episode of a task. */
typedef struct dfq_task_episode {
    dfq_task_state state;
    int steps;
    int terminal, timeout;
    double ret; /* the sum of its rewards */
} dfq_task_episode;

void dfq_task_episode_begin(dfq_task_episode *ep, const dfq_task_state *start);
/* One step: moves, sets *reward (may be NULL), updates steps / terminal / timeout / ret.
 * Returns 0, DFQ_ERR_INVALID for an action outside 0 .. num_actions - 1 (nothing changes)
 * or DFQ_ERR_STATE if the episode has already ended. */
int dfq_task_episode_step(const dfq_task *t, dfq_task_episode *ep, int action, dfq_rng *rng, double *reward);

/* A sensor: images of width x height 8-bit pixels, row 0 at the top. */
typedef struct dfq_sensor dfq_sensor;
struct dfq_sensor {
    int width, height;
    /* The image of s into pixels [height][width]; noise drawn from rng. 0 or a DFQ_ERR_*. */
    int (*observe)(const dfq_sensor *sn, const dfq_task_state *s, dfq_rng *rng, uint8_t *pixels);
    void *self;   /* the implementation's data */
    double sigma; /* the noise of the reference sensors */
};

/* The maze's reference sensor: dfq_world_render at 30 x 30 pixels, 5 pixels per metre,
 * N(0, sigma^2) noise per pixel (sigma 0: none, and no draws), 8-bit quantisation. */
dfq_sensor dfq_task_maze_sensor(double sigma);

#endif
