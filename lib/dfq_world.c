/* dfq_world.c: the continuous grid world of the paper's section IV-A (docs/world.md):
 * maze, dynamics, starts, optimal values by breadth-first search, and the reference
 * software image formation (render, sensor noise, 8-bit quantisation).
 *
 * Conventions beyond the header:
 * - A state already in the goal is absorbing: every action returns it unchanged with
 *   reward 0 and terminal 1 (the optimal value of the goal is 0).
 * - Moves work on cell indices: the agent keeps its offset inside the cell and changes cell
 *   by exactly one, so rounding can never carry it across a cell border.
 * - Rendering: image column c covers x in [c/ppm, (c+1)/ppm), image row r (from the top)
 *   covers y in [(height-1-r)/ppm, (height-r)/ppm); the world sits at the bottom-left corner
 *   of the image. Pixels outside the 6 m x 6 m world are floor (0). With the reference
 *   30 x 30 at 5 ppm the image is exactly the world.
 */
#include "dfq_world.h"

#include <math.h>

#include "dfq_error.h"

static const int wall_cells[][2] = {{2, 0}, {0, 1}, {2, 1}, {2, 2}, {0, 5}};
enum { GOAL_COL = 4, GOAL_ROW = 0 };

static int inside(int col, int row)
{
    return col >= 0 && col < DFQ_WORLD_CELLS && row >= 0 && row < DFQ_WORLD_CELLS;
}

int dfq_world_cell_is_wall(int col, int row)
{
    for (size_t k = 0; k < sizeof wall_cells / sizeof wall_cells[0]; k++)
        if (wall_cells[k][0] == col && wall_cells[k][1] == row)
            return 1;
    return 0;
}

int dfq_world_cell_is_goal(int col, int row)
{
    return col == GOAL_COL && row == GOAL_ROW;
}

int dfq_world_cell_is_free(int col, int row)
{
    return inside(col, row) && !dfq_world_cell_is_wall(col, row);
}

static int floor_to_int(double v)
{
    double f = floor(v);
    if (!(f >= -1.0)) /* NaN and far-out values all land outside the world */
        return -1;
    if (f > 2.0 * DFQ_WORLD_CELLS)
        return 2 * DFQ_WORLD_CELLS;
    return (int)f;
}

void dfq_world_cell_of(dfq_state s, int *col, int *row)
{
    *col = floor_to_int(s.x);
    *row = floor_to_int(s.y);
}

int dfq_world_in_goal(dfq_state s)
{
    int col, row;
    dfq_world_cell_of(s, &col, &row);
    return dfq_world_cell_is_goal(col, row);
}

/* cell + offset, kept strictly below cell + 1 (offset in [0, 1)). */
static double place(int cell, double offset)
{
    double v = (double)cell + offset;
    if (v >= (double)cell + 1.0)
        v = nextafter((double)cell + 1.0, 0.0);
    if (v < (double)cell)
        v = (double)cell;
    return v;
}

dfq_state dfq_world_step(dfq_state s, int action, double *reward, int *terminal)
{
    static const int dcol[DFQ_WORLD_ACTIONS] = {0, 0, 1, -1};
    static const int drow[DFQ_WORLD_ACTIONS] = {1, -1, 0, 0};
    if (action < 0 || action >= DFQ_WORLD_ACTIONS) {
        *reward = 0.0;
        *terminal = 0;
        return s;
    }
    int col, row;
    dfq_world_cell_of(s, &col, &row);
    if (dfq_world_cell_is_goal(col, row)) { /* absorbing */
        *reward = 0.0;
        *terminal = 1;
        return s;
    }
    *reward = -1.0;
    int ncol = col + dcol[action], nrow = row + drow[action];
    dfq_state next = s;
    if (inside(col, row) && dfq_world_cell_is_free(ncol, nrow)) {
        if (dcol[action] != 0)
            next.x = place(ncol, s.x - (double)col);
        else
            next.y = place(nrow, s.y - (double)row);
    }
    *terminal = dfq_world_in_goal(next);
    return next;
}

/* The free non-goal cells, row 0 first, then by column; returns their number (30). */
static int start_cells(int cols[DFQ_WORLD_EVAL_STARTS], int rows[DFQ_WORLD_EVAL_STARTS])
{
    int n = 0;
    for (int row = 0; row < DFQ_WORLD_CELLS; row++)
        for (int col = 0; col < DFQ_WORLD_CELLS; col++)
            if (dfq_world_cell_is_free(col, row) && !dfq_world_cell_is_goal(col, row)) {
                cols[n] = col;
                rows[n] = row;
                n++;
            }
    return n;
}

/* Draws: one dfq_rng_below(30) for the cell, then dfq_rng_uniform for x, then for y. */
dfq_state dfq_world_random_start(dfq_rng *rng)
{
    int cols[DFQ_WORLD_EVAL_STARTS], rows[DFQ_WORLD_EVAL_STARTS];
    int n = start_cells(cols, rows);
    int k = (int)dfq_rng_below(rng, (uint64_t)n);
    double u = dfq_rng_uniform(rng);
    double v = dfq_rng_uniform(rng);
    dfq_state s = {place(cols[k], u), place(rows[k], v)};
    return s;
}

void dfq_world_eval_starts(dfq_state starts[DFQ_WORLD_EVAL_STARTS])
{
    int cols[DFQ_WORLD_EVAL_STARTS], rows[DFQ_WORLD_EVAL_STARTS];
    int n = start_cells(cols, rows);
    for (int k = 0; k < n; k++) {
        starts[k].x = cols[k] + 0.5;
        starts[k].y = rows[k] + 0.5;
    }
}

int dfq_world_optimal_steps(int col, int row)
{
    if (!dfq_world_cell_is_free(col, row))
        return -1;
    /* Breadth-first search from the goal over free cells (moves are symmetric). */
    enum { N = DFQ_WORLD_CELLS * DFQ_WORLD_CELLS };
    int dist[N], queue[N];
    for (int i = 0; i < N; i++)
        dist[i] = -1;
    int head = 0, tail = 0;
    dist[GOAL_ROW * DFQ_WORLD_CELLS + GOAL_COL] = 0;
    queue[tail++] = GOAL_ROW * DFQ_WORLD_CELLS + GOAL_COL;
    while (head < tail) {
        int cur = queue[head++];
        int c = cur % DFQ_WORLD_CELLS, r = cur / DFQ_WORLD_CELLS;
        static const int dc[4] = {0, 0, 1, -1}, dr[4] = {1, -1, 0, 0};
        for (int a = 0; a < 4; a++) {
            int nc = c + dc[a], nr = r + dr[a];
            if (!dfq_world_cell_is_free(nc, nr))
                continue;
            int idx = nr * DFQ_WORLD_CELLS + nc;
            if (dist[idx] < 0) {
                dist[idx] = dist[cur] + 1;
                queue[tail++] = idx;
            }
        }
    }
    return dist[row * DFQ_WORLD_CELLS + col];
}

/* pixels: height x width floats, row-major, row 0 at the top. */
int dfq_world_render(dfq_state s, int width, int height, int pixels_per_metre, float *pixels)
{
    if (width <= 0 || height <= 0 || pixels_per_metre <= 0 || !pixels)
        return DFQ_ERR_INVALID;
    const int ppm = pixels_per_metre;
    for (int r = 0; r < height; r++) {
        int pyb = height - 1 - r; /* pixel row counted from the bottom */
        int row = pyb / ppm;
        for (int c = 0; c < width; c++) {
            int col = c / ppm;
            float v = DFQ_WORLD_FLOOR;
            if (dfq_world_cell_is_wall(col, row))
                v = DFQ_WORLD_WALL;
            else if (dfq_world_cell_is_goal(col, row))
                v = DFQ_WORLD_GOAL;
            pixels[(size_t)r * (size_t)width + (size_t)c] = v;
        }
    }
    double fx = floor((double)ppm * s.x), fy = floor((double)ppm * s.y);
    if (!(fx > -2.0 && fx < (double)width + 1.0 && fy > -2.0 && fy < (double)height + 1.0))
        return 0; /* the agent square lies wholly outside the image (or the state is NaN) */
    int ax = (int)fx, ay = (int)fy;
    for (int pyb = ay - 1; pyb <= ay + 1; pyb++) {
        if (pyb < 0 || pyb >= height)
            continue;
        for (int c = ax - 1; c <= ax + 1; c++) {
            if (c < 0 || c >= width)
                continue;
            pixels[(size_t)(height - 1 - pyb) * (size_t)width + (size_t)c] = DFQ_WORLD_AGENT;
        }
    }
    return 0;
}

/* pixels: n floats; one dfq_rng_normal draw per pixel in index order. sigma <= 0 (or NaN)
 * adds nothing and draws nothing; the pixels are still clipped to [0, 1]. */
void dfq_world_add_noise(float *pixels, size_t n, double sigma, dfq_rng *rng)
{
    int noisy = sigma > 0.0;
    for (size_t i = 0; i < n; i++) {
        double v = pixels[i];
        if (noisy)
            v += sigma * dfq_rng_normal(rng);
        if (!(v > 0.0))
            v = 0.0;
        else if (v > 1.0)
            v = 1.0;
        pixels[i] = (float)v;
    }
}

/* pixels: n floats -> bytes: n bytes. NaN maps to 0. */
void dfq_world_quantize(const float *pixels, size_t n, uint8_t *bytes)
{
    for (size_t i = 0; i < n; i++) {
        double v = pixels[i];
        if (!(v > 0.0))
            v = 0.0;
        else if (v > 1.0)
            v = 1.0;
        bytes[i] = (uint8_t)floor(255.0 * v + 0.5);
    }
}

void dfq_world_unquantize(const uint8_t *bytes, size_t n, float *pixels)
{
    for (size_t i = 0; i < n; i++)
        pixels[i] = (float)bytes[i] * (1.0f / 255.0f);
}

void dfq_world_episode_begin(dfq_world_episode *ep, dfq_state s)
{
    ep->state = s;
    ep->steps = 0;
    ep->terminal = dfq_world_in_goal(s);
    ep->timeout = 0;
}

int dfq_world_episode_step(dfq_world_episode *ep, int action, double *reward)
{
    if (action < 0 || action >= DFQ_WORLD_ACTIONS)
        return DFQ_ERR_INVALID;
    if (ep->terminal || ep->timeout)
        return DFQ_ERR_STATE;
    int terminal;
    ep->state = dfq_world_step(ep->state, action, reward, &terminal);
    ep->steps++;
    ep->terminal = terminal;
    ep->timeout = !terminal && ep->steps >= DFQ_WORLD_MAX_STEPS;
    return 0;
}
