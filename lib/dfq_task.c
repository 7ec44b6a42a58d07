/* dfq_task.c: task episodes, and the paper's grid world as a task with its reference
 * sensor (dfq_task.h). */
#include "dfq_task.h"

#include <math.h>
#include <string.h>

#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_world.h"

void dfq_task_episode_begin(dfq_task_episode *ep, const dfq_task_state *start)
{
    memset(ep, 0, sizeof *ep);
    ep->state = *start;
}

int dfq_task_episode_step(const dfq_task *t, dfq_task_episode *ep, int action, dfq_rng *rng, double *reward)
{
    if (action < 0 || action >= t->num_actions)
        return DFQ_ERR_INVALID;
    if (ep->terminal || ep->timeout)
        return DFQ_ERR_STATE;
    dfq_task_state next;
    double r = 0;
    int terminal = 0;
    t->step(t, &ep->state, action, rng, &next, &r, &terminal);
    ep->state = next;
    ep->steps++;
    ep->ret += r;
    ep->terminal = terminal;
    ep->timeout = !terminal && ep->steps >= t->step_cap;
    if (reward)
        *reward = r;
    return DFQ_OK;
}

/* ---- the grid world ---------------------------------------------------------------------- */

static dfq_state maze_point(const dfq_task_state *s)
{
    return (dfq_state){s->v[0], s->v[1]};
}

static void maze_set(dfq_task_state *s, dfq_state p)
{
    memset(s, 0, sizeof *s);
    s->v[0] = p.x;
    s->v[1] = p.y;
}

static void maze_random_start(const dfq_task *t, dfq_rng *rng, dfq_task_state *s)
{
    (void)t;
    maze_set(s, dfq_world_random_start(rng));
}

static void maze_eval_start(const dfq_task *t, int i, dfq_task_state *s)
{
    (void)t;
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    maze_set(s, starts[i]);
}

static void maze_step(const dfq_task *t, const dfq_task_state *s, int action, dfq_rng *rng, dfq_task_state *next,
                      double *reward, int *terminal)
{
    (void)t, (void)rng;
    maze_set(next, dfq_world_step(maze_point(s), action, reward, terminal));
}

static int maze_success(const dfq_task *t, int terminal, int timeout)
{
    (void)t, (void)timeout;
    return terminal;
}

static double maze_optimal_return(const dfq_task *t, int i)
{
    dfq_task_state s;
    maze_eval_start(t, i, &s);
    int col, row;
    dfq_world_cell_of(maze_point(&s), &col, &row);
    return -(double)dfq_world_optimal_steps(col, row);
}

static int maze_start_allowed(const dfq_task *t, const dfq_task_state *s)
{
    (void)t;
    if (!isfinite(s->v[0]) || !isfinite(s->v[1]))
        return 0;
    int col, row;
    dfq_world_cell_of(maze_point(s), &col, &row);
    return dfq_world_cell_is_free(col, row);
}

static const char *const maze_actions[DFQ_WORLD_ACTIONS] = {"north", "south", "east", "west"};
static const char *const maze_states[2] = {"x", "y"};

static const dfq_task maze = {
    .name = "maze",
    .state_dim = 2,
    .num_actions = DFQ_WORLD_ACTIONS,
    .step_cap = DFQ_WORLD_MAX_STEPS,
    .num_eval_starts = DFQ_WORLD_EVAL_STARTS,
    .action_names = maze_actions,
    .state_names = maze_states,
    .random_start = maze_random_start,
    .eval_start = maze_eval_start,
    .step = maze_step,
    .success = maze_success,
    .optimal_return = maze_optimal_return,
    .start_allowed = maze_start_allowed,
    .self = NULL,
};

const dfq_task *dfq_task_maze(void)
{
    return &maze;
}

static int maze_observe(const dfq_sensor *sn, const dfq_task_state *s, dfq_rng *rng, uint8_t *pixels)
{
    return dfq_eval_observe(maze_point(s), sn->width, sn->height, DFQ_WORLD_PIXELS_PER_METRE, sn->sigma, rng,
                            pixels);
}

dfq_sensor dfq_task_maze_sensor(double sigma)
{
    return (dfq_sensor){DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_IMAGE_SIDE, maze_observe, NULL, sigma};
}
