/* dfq_world.h: the continuous grid world of the paper's section IV-A (docs/world.md).
 *
 * A 6 m x 6 m maze, state s = (x, y) in [0, 6)^2, 36 cells of 1 m; cell (col i, row j)
 * covers [i, i+1) x [j, j+1), row 0 at the bottom. Walls (2,0) (0,1) (2,1) (2,2) (0,5),
 * goal (4,0). Four actions move exactly 1 m; a move into a wall or out of the world
 * leaves the agent where it is. Reward -1 per step, the step entering the goal included;
 * the goal is absorbing and terminal. Episodes end at the goal or after 20 steps; the
 * timeout is not a terminal state.
 *
 * Also the reference (software) image formation: the noise-free picture of a state, the
 * seeded sensor noise and the 8-bit quantisation. The OpenGL renderer of the daemons
 * must produce exactly the same noise-free pixels.
 */
#ifndef DFQ_WORLD_H
#define DFQ_WORLD_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_rng.h"

#define DFQ_WORLD_CELLS 6          /* cells per axis; also the size in metres */
#define DFQ_WORLD_ACTIONS 4
#define DFQ_WORLD_MAX_STEPS 20     /* episode cap; reaching it is a timeout, not terminal */
#define DFQ_WORLD_EVAL_STARTS 30   /* free non-goal cells: their centres are the eval starts */
#define DFQ_WORLD_OPTIMAL_MEAN_STEPS 5.1

/* Reference rendering: 30 x 30 pixels, 5 pixels per metre. */
#define DFQ_WORLD_IMAGE_SIDE 30
#define DFQ_WORLD_PIXELS_PER_METRE 5
#define DFQ_WORLD_FLOOR 0.0f
#define DFQ_WORLD_WALL 0.5f
#define DFQ_WORLD_GOAL 0.25f
#define DFQ_WORLD_AGENT 1.0f

typedef enum dfq_action {
    DFQ_ACTION_NORTH = 0, /* +y */
    DFQ_ACTION_SOUTH = 1, /* -y */
    DFQ_ACTION_EAST = 2,  /* +x */
    DFQ_ACTION_WEST = 3   /* -x */
} dfq_action;

typedef struct dfq_state {
    double x, y;
} dfq_state;

/* Cell classification; (col, row) outside 0..5 is neither free nor wall nor goal. */
int dfq_world_cell_is_wall(int col, int row);
int dfq_world_cell_is_goal(int col, int row);
int dfq_world_cell_is_free(int col, int row); /* inside the world and not a wall (goal included) */
/* The cell a state lies in. */
void dfq_world_cell_of(dfq_state s, int *col, int *row);
/* 1 if s lies in the goal cell. */
int dfq_world_in_goal(dfq_state s);

/* One move. Returns the next state; *reward = -1; *terminal = 1 if the next state is in
 * the goal. An action outside 0..3 returns s unchanged with *reward = 0, *terminal = 0.
 * A state already in the goal is absorbing: it stays, *reward = 0, *terminal = 1. */
dfq_state dfq_world_step(dfq_state s, int action, double *reward, int *terminal);

/* A uniformly random position inside a uniformly chosen free non-goal cell. */
dfq_state dfq_world_random_start(dfq_rng *rng);
/* The 30 evaluation starts: centres of the free non-goal cells, row 0 first, then by column. */
void dfq_world_eval_starts(dfq_state starts[DFQ_WORLD_EVAL_STARTS]);
/* Optimal number of steps from a cell to the goal (breadth-first search over the maze):
 * 0 for the goal, -1 for a wall or a cell outside the world. */
int dfq_world_optimal_steps(int col, int row);

/* Noise-free image of state s: width x height floats in [0, 1], row 0 at the top of the
 * world (y near 6), `pixels_per_metre` pixels per metre. Floor, walls, goal as the
 * DFQ_WORLD_* intensities; the agent a 3 x 3 square centred on pixel
 * (floor(ppm * x), floor(ppm * y)) counted from the bottom, clipped, drawn last.
 * Returns DFQ_ERR_INVALID for non-positive sizes. */
int dfq_world_render(dfq_state s, int width, int height, int pixels_per_metre, float *pixels);
/* Adds independent N(0, sigma^2) noise to each of n pixels and clips to [0, 1]. */
void dfq_world_add_noise(float *pixels, size_t n, double sigma, dfq_rng *rng);
/* 8-bit grey: byte = floor(255 * v + 0.5) of v clipped to [0, 1]. */
void dfq_world_quantize(const float *pixels, size_t n, uint8_t *bytes);
/* Back to [0, 1]: pixels[i] = bytes[i] * (1 / 255) in float, the inputs an encoder is given
 * (the DFQ loop's training and a policy's encoding alike). */
void dfq_world_unquantize(const uint8_t *bytes, size_t n, float *pixels);

/* An episode of at most DFQ_WORLD_MAX_STEPS steps. `terminal` is set when a step enters
 * the goal; `timeout` when the cap is reached outside the goal (not a terminal state:
 * learners must bootstrap through it). `steps` counts the steps taken. */
typedef struct dfq_world_episode {
    dfq_state state;
    int steps;
    int terminal;
    int timeout;
} dfq_world_episode;

/* Starts an episode at s (s must lie in a free cell; a goal start is terminal at once). */
void dfq_world_episode_begin(dfq_world_episode *ep, dfq_state s);
/* One step of the episode: moves, sets *reward, updates steps/terminal/timeout.
 * Returns 0, DFQ_ERR_INVALID for an action outside 0..3 (nothing changes), or
 * DFQ_ERR_STATE if the episode has already ended (terminal or timeout). */
int dfq_world_episode_step(dfq_world_episode *ep, int action, double *reward);

#endif
