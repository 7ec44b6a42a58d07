/* bench_truestate.c: dfq-bench-truestate, the true-state reference lines of the dynamic tasks
 * (issue 17): Fitted Q-Iteration with the library's FQI and averagers on a task's TRUE state
 * (no images, no encoder), batch RL as DFQ does it. Episodes are epsilon-greedy on the current
 * Q (uniformly random before the first fit); after every K episodes (--fit-every) FQI runs on
 * all the transitions so far, from Q_0 = 0, and the greedy policy of the new Q is scored on
 * the task's fixed evaluation starts. Each fit prints a line and adds a row to the CSV curve.
 *
 * Tasks: `mountaincar`, Gymnasium's MountainCar-v0 written again in C below (its step, its
 * start distribution, reward -1 a step, terminal at the flag, 200 steps), with the 100
 * evaluation starts that dfq-gym-world uses by default, reset(seed = 1000000 + i); and
 * `slotcar`, the library's slot car (dfq_task_slotcar: its step, its training starts, its 24
 * evaluation starts, each rolled out --eval-rollouts times with fresh motor noise).
 * --explore-starts draws the training starts uniformly over the state box instead.
 *
 * The averagers see the state scaled to the unit box: the regular grid's cells divide the box
 * evenly, the kernel averager's bandwidth is in those units, the irregular grid's k-means
 * centres come from the data at every fit. --features gives them instead what a perfect
 * encoder of the slot car's images would: the arc position alone, the car's point on the image
 * plane (in units of the track's width), or that point and its change since the episode's
 * previous step (the DFQ loop's velocity features), optionally snapped to the image's pixel
 * grid, noisy, or smoothed; each observation's features are computed once (an observer per
 * episode), so a transition's successor features are the next one's start features.
 *
 * --trace ACTIONS prints the trajectory of an action sequence from a given state and
 * --list-starts the evaluation starts (tests/test_bench_truestate.sh compares both with
 * Gymnasium); --constant A scores the constant action A (a baseline). The figures of the
 * measurements are in docs/tasks.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_kmeans.h"
#include "dfq_loop_options.h"
#include "dfq_options.h"
#include "dfq_rng.h"
#include "dfq_rundir.h"
#include "dfq_slotcar.h"
#include "dfq_task.h"

#define PROGRAM "dfq-bench-truestate"

/* ---- MountainCar-v0 (Gymnasium's classic_control/mountain_car.py) ---------------------- */

#define MC_MIN_POSITION (-1.2)
#define MC_MAX_POSITION 0.6
#define MC_MAX_SPEED 0.07
#define MC_GOAL_POSITION 0.5
#define MC_GOAL_VELOCITY 0.0
#define MC_FORCE 0.001
#define MC_GRAVITY 0.0025
#define MC_STEPS 200 /* the TimeLimit of gymnasium.make("MountainCar-v0") */
#define MC_EVAL_STARTS 100

/* Gymnasium's starting positions of reset(seed = 1000000 + i), i = 0 .. 99 (velocity 0):
 * dfq-gym-world's default evaluation starts (--eval-seed 1000000). Printed by
 * gymnasium.make("MountainCar-v0").reset(seed=...) with '%.17g' of env.unwrapped.state[0];
 * tests/test_bench_truestate.sh checks them against Gymnasium where its Python is there. */
static const double mc_eval_position[MC_EVAL_STARTS] = {
    -0.51786446107193906, -0.53194584816392598, -0.51952766721444787, -0.4723378696905135,
    -0.57804705578181437, -0.42990085279160761, -0.57212076103976561, -0.45289597953685534,
    -0.44791518347687409, -0.49820275415297555, -0.40054194639227092, -0.58908768820103019,
    -0.42770567035488771, -0.53883964658322192, -0.51070756635235193, -0.47628915417772549,
    -0.47818986654773465, -0.54764957114601764, -0.47357288667097652, -0.56119833369949179,
    -0.53260010472611319, -0.46800379135789749, -0.5392121468337675, -0.5558716554352634,
    -0.53635412482232159, -0.43661045332076825, -0.5181997928715798, -0.50683081555704401,
    -0.48961306158336981, -0.41468965659614909, -0.5563550993539037, -0.40469148120782966,
    -0.51595199244876055, -0.55156807608067959, -0.42213496724255795, -0.49997688792968925,
    -0.4796923797989025, -0.42442243927662093, -0.48279377858669564, -0.59045941708254557,
    -0.43963254521699457, -0.48764433100089399, -0.51474211270942449, -0.46157902104148052,
    -0.47778272899256907, -0.50197697596563862, -0.42106279290769988, -0.5699009870171714,
    -0.58842185238714573, -0.57725157777218139, -0.55049393111711009, -0.40043315699201043,
    -0.58620809161360887, -0.55402373022251117, -0.45112186779455349, -0.58898203261541326,
    -0.43622880137686681, -0.48443458940837703, -0.40085840471517181, -0.56157531443025288,
    -0.46449841155772709, -0.47254483411567749, -0.56868763492371333, -0.40823452074236882,
    -0.45623094301917844, -0.40954236010091644, -0.54133091367064079, -0.49441299018296275,
    -0.48016035191673018, -0.52179948140773957, -0.47903325545225361, -0.57852770308441537,
    -0.57284630607825704, -0.46464113631215498, -0.58177795969268398, -0.45233715553803,
    -0.50534763737163402, -0.42752112138304299, -0.41198799139997944, -0.43211706342028255,
    -0.52444009149512061, -0.50389233516124377, -0.4543002597462017, -0.47448813039853982,
    -0.4876598627572164, -0.52533874853479468, -0.42338862588582082, -0.57622645940208717,
    -0.50046418581817742, -0.57431488129354669, -0.58566861141262683, -0.57476235703776468,
    -0.51473495877399367, -0.43951658739681365, -0.5521893163628171, -0.45396458460464256,
    -0.46115318704553621, -0.58369220249563825, -0.42362568425627978, -0.4407047407807016,
};

static double clip(double x, double lo, double hi)
{
    return fmin(fmax(x, lo), hi);
}

/* Gymnasium's MountainCarEnv.step in double precision (numpy float64 there), term by term
 * in its order: velocity += (action - 1) * force + cos(3 * position) * (-gravity), clipped to
 * the speed limit; position += velocity, clipped to the track; a car at the left wall
 * stops; terminated at the flag (position >= 0.5 and velocity >= 0). */
static void mc_step(const dfq_task *t, const dfq_task_state *s, int action, dfq_rng *rng,
                    dfq_task_state *next, double *reward, int *terminal)
{
    (void)t;
    (void)rng;
    double position = s->v[0], velocity = s->v[1];
    velocity += (action - 1) * MC_FORCE + cos(3 * position) * (-MC_GRAVITY);
    velocity = clip(velocity, -MC_MAX_SPEED, MC_MAX_SPEED);
    position += velocity;
    position = clip(position, MC_MIN_POSITION, MC_MAX_POSITION);
    if (position == MC_MIN_POSITION && velocity < 0)
        velocity = 0;
    memset(next, 0, sizeof *next);
    next->v[0] = position;
    next->v[1] = velocity;
    *reward = -1.0;
    *terminal = position >= MC_GOAL_POSITION && velocity >= MC_GOAL_VELOCITY;
}

/* Gymnasium's reset: position uniform on [-0.6, -0.4], velocity 0. */
static void mc_random_start(const dfq_task *t, dfq_rng *rng, dfq_task_state *s)
{
    (void)t;
    memset(s, 0, sizeof *s);
    s->v[0] = -0.6 + 0.2 * dfq_rng_uniform(rng);
}

static void mc_eval_start(const dfq_task *t, int i, dfq_task_state *s)
{
    (void)t;
    memset(s, 0, sizeof *s);
    s->v[0] = mc_eval_position[i];
}

static int mc_success(const dfq_task *t, int terminal, int timeout)
{
    (void)t;
    (void)timeout;
    return terminal;
}

static const char *const mc_action_names[] = {"left", "none", "right"};
static const char *const mc_state_names[] = {"position", "velocity"};

static const dfq_task mountaincar = {
    .name = "mountaincar",
    .state_dim = 2,
    .num_actions = 3,
    .step_cap = MC_STEPS,
    .num_eval_starts = MC_EVAL_STARTS,
    .action_names = mc_action_names,
    .state_names = mc_state_names,
    .random_start = mc_random_start,
    .eval_start = mc_eval_start,
    .step = mc_step,
    .success = mc_success,
};

/* ---- options ------------------------------------------------------------------------- */

enum { TASK_MOUNTAINCAR = 1, TASK_SLOTCAR = 2 };

/* Cells per dimension: "C" (both) or "CxD". */
typedef struct grid_cells {
    long c[2];
} grid_cells;

typedef struct truestate_options {
    int task, approximator, unhit, explore_starts, list_starts, constant, features, point_pixel;
    grid_cells grid;
    long episodes, fit_every, seed, eval_seed, eval_rollouts, centres, neighbours, max_iterations,
        samples;
    double epsilon, gamma, tolerance, bandwidth, trace_position, trace_velocity, velocity_gain,
        point_noise, velocity_smoothing;
    const char *out, *trace;
} truestate_options;

static int parse_grid(const char *text, void *field)
{
    grid_cells *g = field;
    char head[32];
    const char *x = strchr(text, 'x');
    size_t n = x ? (size_t)(x - text) : strlen(text);
    if (n == 0 || n >= sizeof head)
        return -1;
    memcpy(head, text, n);
    head[n] = '\0';
    long a, b;
    if (dfq_cli_long(head, 1, 100000, &a) < 0 || dfq_cli_long(x ? x + 1 : head, 1, 100000, &b) < 0)
        return -1;
    g->c[0] = a;
    g->c[1] = b;
    return 0;
}

static int format_grid(const void *field, char *buf, size_t size)
{
    const grid_cells *g = field;
    int n = g->c[0] == g->c[1] ? snprintf(buf, size, "%ld", g->c[0])
                               : snprintf(buf, size, "%ldx%ld", g->c[0], g->c[1]);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

static const dfq_opt_choice tasks[] = {
    {"mountaincar", TASK_MOUNTAINCAR}, {"slotcar", TASK_SLOTCAR}, {NULL, 0}};

/* What the averager sees of the state (the slot car's feature spaces of an ideal encoder). */
enum { FEATURES_STATE = 1, FEATURES_POSITION, FEATURES_POINT, FEATURES_POINT_VELOCITY };
static const dfq_opt_choice feature_kinds[] = {{"state", FEATURES_STATE},
                                               {"position", FEATURES_POSITION},
                                               {"point", FEATURES_POINT},
                                               {"point-velocity", FEATURES_POINT_VELOCITY},
                                               {NULL, 0}};
#define MAX_FEATURES 4

#define O truestate_options
static const dfq_opt truestate_table[] = {
    DFQ_OPT_CHOICE_ENTRY(O, task, "task", tasks, "mountaincar|slotcar", "the task"),
    DFQ_OPT_CHOICE_ENTRY(O, features, "features", feature_kinds, "state|position|point|point-velocity",
                         "what the averager sees: the state scaled to the unit box; the first\n"
                         "state number only (velocity-blind); the slot car's position on the\n"
                         "image plane (x, y, in units of the track's width), a perfect encoder's\n"
                         "2-D code; that and its change since the episode's previous step\n"
                         "(x, y, dx, dy; dx and dy times --velocity-gain): the velocity\n"
                         "features of a perfect encoder"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, velocity_gain, "velocity-gain", 1e-6, 1e6, "G",
                      "point-velocity: the factor of the change (dx, dy)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, point_noise, "point-noise", 0, 100, "M",
                      "point, point-velocity: Gaussian noise of this deviation (m) on each\n"
                      "observation's point, as an encoder's error (dfq-bench-codes measures it)"),
    DFQ_OPT_FLAG_ENTRY(O, point_pixel, "point-pixel",
                       "point, point-velocity: the point snapped to the slot car image's pixel\n"
                       "grid (the pixel its car is drawn around), before --point-noise"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, velocity_smoothing, "velocity-smoothing", 0, 0.999, "B",
                      "point-velocity: the change is smoothed, m_t = B m_{t-1} + (1 - B)\n"
                      "(p_t - p_{t-1}), m = 0 at an episode's first step (0: the change itself)"),
    DFQ_OPT_CHOICE_ENTRY(O, approximator, "approximator", dfq_loop_approximator_choices, "grid|irregular|kernel",
                         "the averager"),
    DFQ_OPT_CUSTOM_ENTRY(O, grid, "grid", parse_grid, format_grid, "C|CxD",
                         "regular grid: cells per dimension (position x velocity);\n"
                         "default 20 (mountaincar), 116x40 (slotcar); other --features\n"
                         "take C (in each of their dimensions, over their bounding box),\n"
                         "default 116 (position), 12 (point, point-velocity)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, centres, "centres", 1, 100000, "K",
                      "irregular grid: k-means centres"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, bandwidth, "bandwidth", 1e-6, 10, "B",
                      "kernel averager: bandwidth in units of the state box (of the\n"
                      "track's width for point features)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, neighbours, "neighbours", 1, DFQ_APPROX_MAX_NEIGHBOURS, "M",
                      "kernel averager: most neighbours"),
    DFQ_OPT_CHOICE_ENTRY(O, unhit, "unhit", dfq_loop_unhit_choices, "nearest|zero",
                         "what parameters no transition hit hold (dfq_approx.h)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, episodes, "episodes", 1, 10000000, "N", "training episodes"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, fit_every, "fit-every", 1, 10000000, "K",
                      "episodes between fits (and evaluations)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, epsilon, "epsilon", 0, 1, "E",
                      "exploration of the training episodes after the first fit"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, gamma, "gamma", 0, 1, "G",
                      "discount; default 0.99 (mountaincar), 0.95 (slotcar)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, tolerance, "tolerance", 0, 1e9, "T", "FQI tolerance"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, max_iterations, "max-iterations", 1, 10000000, "N",
                      "FQI iterations at most per fit"),
    DFQ_OPT_FLAG_ENTRY(O, explore_starts, "explore-starts",
                       "training starts uniform over the state box (mountaincar: position\n"
                       "[-1.2, 0.6], velocity [-0.07, 0.07]; slotcar: [0, L) x [0, 4] m/s)\n"
                       "instead of the task's own"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 0x7fffffffL, "S",
                      "training episodes, exploration, k-means"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, eval_rollouts, "eval-rollouts", 1, 100000, "R",
                      "evaluation episodes per start; default 1 (mountaincar: deterministic),\n"
                      "10 (slotcar)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, eval_seed, "eval-seed", 0, 0x7fffffffL, "S",
                      "the evaluation's noise, the same at every evaluation"),
    DFQ_OPT_STRING_ENTRY(O, out, "out", "CSV",
                         "write the curve: episodes, transitions, mean return, successes,\n"
                         "FQI iterations, seconds (a file that holds anything is refused)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, O, constant, "constant", -1, DFQ_TASK_MAX_ACTIONS - 1, "A",
                      "score the constant action A on the evaluation starts and end\n"
                      "(-1: learn)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, samples, "samples", 0, 100000000, "N",
                      "instead of episodes: N one-step transitions from states and actions\n"
                      "drawn uniformly (over the state box), one fit, one evaluation\n"
                      "(the curve's one row: episodes 0)"),
    DFQ_OPT_FLAG_ENTRY(O, list_starts, "list-starts", "print the evaluation starts and end"),
    DFQ_OPT_STRING_ENTRY(O, trace, "trace", "ACTIONS",
                         "print the states after each action of ACTIONS (digits) from\n"
                         "(--trace-position, --trace-velocity) and end"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, trace_position, "trace-position", -1e9, 1e9, "X",
                      "--trace: the first state number"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, trace_velocity, "trace-velocity", -1e9, 1e9, "V",
                      "--trace: the second state number"),
};
#undef O

/* ---- the run ------------------------------------------------------------------------- */

typedef struct truestate_run {
    const truestate_options *o;
    const dfq_task *task;
    double lo[2], hi[2]; /* the state box */
    size_t dim;          /* the averager's input: the number of features */
} truestate_run;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* What the averager sees along one episode: the features of each observation, computed once
 * (an observation's noise is drawn once, its features are the start of one transition and the
 * successor of the one before). */
typedef struct observer {
    const truestate_run *run;
    dfq_rng *noise; /* the points' noise */
    int started;
    double point[2], change[2]; /* the last observation's noisy point, its smoothed change */
} observer;

/* The features z[run->dim] of the episode's next observation s. */
static void observe(observer *ob, const dfq_task_state *s, float *z)
{
    const truestate_run *run = ob->run;
    const truestate_options *o = run->o;
    if (o->features == FEATURES_STATE || o->features == FEATURES_POSITION) {
        for (size_t i = 0; i < run->dim; i++)
            z[i] = (float)((s->v[i] - run->lo[i]) / (run->hi[i] - run->lo[i]));
        return;
    }
    double p[2];
    dfq_slotcar_point(s->v[0], &p[0], &p[1]);
    for (int i = 0; i < 2; i++) {
        if (o->point_pixel) /* the centre of the pixel dfq_slotcar_render draws the car around */
            p[i] = (floor(DFQ_SLOTCAR_PIXELS_PER_METRE * p[i]) + 0.5) / DFQ_SLOTCAR_PIXELS_PER_METRE;
        if (o->point_noise > 0)
            p[i] += o->point_noise * dfq_rng_normal(ob->noise);
        p[i] /= DFQ_SLOTCAR_WIDTH; /* in units of the track's width */
        double step = ob->started ? p[i] - ob->point[i] : 0.0; /* none at the first step */
        ob->change[i] = ob->started ? o->velocity_smoothing * ob->change[i] +
                                          (1.0 - o->velocity_smoothing) * step
                                    : 0.0;
        ob->point[i] = p[i];
        z[i] = (float)p[i];
        if (o->features == FEATURES_POINT_VELOCITY)
            z[2 + i] = (float)(o->velocity_gain * ob->change[i]);
    }
    ob->started = 1;
}

/* A state drawn uniformly over the box. */
static void uniform_state(const truestate_run *run, dfq_rng *rng, dfq_task_state *s)
{
    memset(s, 0, sizeof *s);
    for (int i = 0; i < 2; i++)
        s->v[i] = run->lo[i] + (run->hi[i] - run->lo[i]) * dfq_rng_uniform(rng);
}

/* A training start: the task's own, or uniform over the box. */
static void training_start(const truestate_run *run, dfq_rng *rng, dfq_task_state *s)
{
    if (run->o->explore_starts)
        uniform_state(run, rng, s);
    else
        run->task->random_start(run->task, rng, s);
}

/* The action at the episode's next observation s: the constant one (q NULL), or q's greedy
 * action. */
static int act(observer *ob, const dfq_approx *q, const dfq_task_state *s)
{
    if (!q)
        return ob->run->o->constant;
    float z[MAX_FEATURES];
    observe(ob, s, z);
    return dfq_fqi_greedy(q, z, NULL);
}

/* The mean return of q's greedy policy (q NULL: the constant action) over every evaluation
 * start, eval_rollouts episodes each, noise from a fresh rng of eval_seed; *successes the
 * episodes the task counts a success. Returns 0 or a DFQ_ERR_*. */
static int evaluate(const truestate_run *run, const dfq_approx *q, double *mean, int *successes)
{
    const dfq_task *t = run->task;
    dfq_rng rng, noise; /* the motor's, the points' (--point-noise) */
    dfq_rng_seed(&rng, (uint64_t)run->o->eval_seed);
    dfq_rng_seed(&noise, (uint64_t)run->o->eval_seed);
    noise = dfq_rng_split(&noise, 1);
    double sum = 0.0;
    *successes = 0;
    for (int i = 0; i < t->num_eval_starts; i++)
        for (long r = 0; r < run->o->eval_rollouts; r++) {
            dfq_task_state start;
            dfq_task_episode ep;
            observer ob = {.run = run, .noise = &noise};
            t->eval_start(t, i, &start);
            dfq_task_episode_begin(&ep, &start);
            while (!ep.terminal && !ep.timeout) {
                int a = act(&ob, q, &ep.state);
                int rc = a < 0 ? a : dfq_task_episode_step(t, &ep, a, &rng, NULL);
                if (rc < 0)
                    return rc;
            }
            sum += ep.ret;
            *successes += t->success(t, ep.terminal, ep.timeout);
        }
    *mean = sum / ((double)t->num_eval_starts * (double)run->o->eval_rollouts);
    return DFQ_OK;
}

/* One training episode, epsilon-greedy on q (uniformly random while q is NULL), its
 * transitions appended to set. */
static int train_episode(const truestate_run *run, const dfq_approx *q, dfq_rng *rng,
                         dfq_fqi_transitions *set)
{
    const dfq_task *t = run->task;
    dfq_task_state start;
    dfq_task_episode ep;
    observer ob = {.run = run, .noise = rng};
    float z[MAX_FEATURES], zn[MAX_FEATURES];
    training_start(run, rng, &start);
    dfq_task_episode_begin(&ep, &start);
    observe(&ob, &ep.state, z);
    while (!ep.terminal && !ep.timeout) {
        double r;
        int a = q ? dfq_fqi_epsilon_greedy(q, z, run->o->epsilon, rng)
                  : (int)dfq_rng_below(rng, (uint64_t)t->num_actions);
        int rc = a < 0 ? a : dfq_task_episode_step(t, &ep, a, rng, &r);
        if (rc < 0)
            return rc;
        observe(&ob, &ep.state, zn);
        unsigned flags = ep.terminal ? DFQ_FQI_TERMINAL : ep.timeout ? DFQ_FQI_TIMEOUT : 0u;
        rc = dfq_fqi_transitions_add(set, z, a, r, zn, flags);
        if (rc < 0)
            return rc;
        memcpy(z, zn, sizeof z);
    }
    return DFQ_OK;
}

/* A fresh averager for the data of set (the irregular grid's centres: k-means of its
 * start features). */
static int make_approximator(const truestate_run *run, const dfq_fqi_transitions *set,
                             dfq_rng *rng, dfq_approx **q)
{
    const truestate_options *o = run->o;
    const size_t A = (size_t)run->task->num_actions, d = run->dim;
    int rc;
    if (o->approximator == DFQ_APPROX_GRID) {
        /* the state: the unit box, CxD cells; an encoder's features: their bounding box, C
         * cells a dimension (as the DFQ loop's grid) */
        size_t cells[MAX_FEATURES];
        float lo[MAX_FEATURES] = {0.0f, 0.0f}, hi[MAX_FEATURES] = {1.0f, 1.0f};
        for (size_t i = 0; i < d; i++)
            cells[i] = (size_t)o->grid.c[o->features == FEATURES_STATE ? i : 0];
        rc = o->features == FEATURES_STATE || o->features == FEATURES_POSITION
                 ? DFQ_OK
                 : dfq_fqi_transitions_bounds(set, lo, hi);
        if (rc == DFQ_OK)
            rc = dfq_approx_create_grid(q, d, A, cells, lo, hi);
    } else if (o->approximator == DFQ_APPROX_IRREGULAR) {
        size_t k = (size_t)o->centres < set->count ? (size_t)o->centres : set->count;
        float *c = dfq_alloc(k * d * sizeof *c);
        dfq_kmeans_config kc;
        dfq_kmeans_config_default(&kc, k);
        rc = c ? dfq_kmeans(set->z, set->count, d, &kc, rng, c, NULL) : DFQ_ERR_NOMEM;
        if (rc == DFQ_OK)
            rc = dfq_approx_create_irregular(q, d, A, k, c);
        dfq_free(c);
    } else {
        rc = dfq_approx_create_kernel(q, d, A, o->bandwidth, DFQ_APPROX_DEFAULT_CUTOFF,
                                      (size_t)o->neighbours);
    }
    if (rc == DFQ_OK)
        rc = dfq_approx_set_unhit(*q, (dfq_approx_unhit)o->unhit);
    return rc;
}

/* FQI on all of set into a new averager *q (the old one destroyed); NOT_CONVERGED at the
 * iteration cap is reported in st, not an error. */
static int fit(const truestate_run *run, const dfq_fqi_transitions *set, dfq_rng *rng,
               dfq_approx **q, dfq_fqi_stats *st)
{
    dfq_approx *fresh = NULL;
    dfq_fqi_config cfg;
    dfq_fqi_config_default(&cfg);
    cfg.gamma = run->o->gamma;
    cfg.tolerance = run->o->tolerance;
    cfg.max_iterations = (size_t)run->o->max_iterations;
    int rc = make_approximator(run, set, rng, &fresh);
    if (rc == DFQ_OK)
        rc = dfq_fqi_solve(fresh, set, &cfg, st);
    if (rc < 0 && rc != DFQ_ERR_NOT_CONVERGED) {
        dfq_approx_destroy(fresh);
        return rc;
    }
    dfq_approx_destroy(*q);
    *q = fresh;
    return DFQ_OK;
}

static void print_setup(const truestate_run *run)
{
    const truestate_options *o = run->o;
    printf("%s: task %s, %s training starts, %ld episodes, a fit every %ld, epsilon %g, "
           "gamma %g, seed %ld\n",
           PROGRAM, run->task->name, o->explore_starts ? "exploring" : "the task's", o->episodes,
           o->fit_every, o->epsilon, o->gamma, o->seed);
    if (o->approximator == DFQ_APPROX_GRID && o->features == FEATURES_STATE)
        printf("approximator: %ld x %ld regular grid over the state box, unhit %s\n",
               o->grid.c[0], o->grid.c[1], dfq_loop_unhit_choices[o->unhit].name);
    else if (o->approximator == DFQ_APPROX_GRID)
        printf("approximator: regular grid of %ld cells in each of %zu dimensions over the %s, "
               "unhit %s\n", o->grid.c[0], run->dim,
               o->features == FEATURES_POSITION ? "unit interval" : "features' bounding box",
               dfq_loop_unhit_choices[o->unhit].name);
    else if (o->approximator == DFQ_APPROX_IRREGULAR)
        printf("approximator: irregular grid, %ld k-means centres, unhit %s\n", o->centres,
               dfq_loop_unhit_choices[o->unhit].name);
    else
        printf("approximator: kernel averager, bandwidth %g of the box, %ld neighbours\n",
               o->bandwidth, o->neighbours);
    printf("features: %s (%zu)", feature_kinds[o->features - 1].name, run->dim);
    if (o->features >= FEATURES_POINT)
        printf(", point noise %g m%s", o->point_noise, o->point_pixel ? ", on the pixel grid" : "");
    if (o->features == FEATURES_POINT_VELOCITY)
        printf(", velocity gain %g, smoothing %g", o->velocity_gain, o->velocity_smoothing);
    printf("\n");
    printf("evaluation: %d starts x %ld rollouts, eval seed %ld\n", run->task->num_eval_starts,
           o->eval_rollouts, o->eval_seed);
}

/* --samples: n one-step transitions from states drawn uniformly over the box with uniformly
 * drawn actions (no episodes: a timeout never cuts them). */
static int add_uniform_samples(const truestate_run *run, dfq_rng *rng, long n,
                               dfq_fqi_transitions *set)
{
    const dfq_task *t = run->task;
    for (long i = 0; i < n; i++) {
        dfq_task_state s, next;
        float z[MAX_FEATURES], zn[MAX_FEATURES];
        double r;
        int terminal;
        int a = (int)dfq_rng_below(rng, (uint64_t)t->num_actions);
        uniform_state(run, rng, &s);
        t->step(t, &s, a, rng, &next, &r, &terminal);
        observer ob = {.run = run, .noise = rng};
        observe(&ob, &s, z);
        observe(&ob, &next, zn);
        int rc = dfq_fqi_transitions_add(set, z, a, r, zn, terminal ? DFQ_FQI_TERMINAL : 0u);
        if (rc < 0)
            return rc;
    }
    return DFQ_OK;
}

/* The best evaluation of a run so far. */
typedef struct truestate_best {
    double mean;
    long episode;
} truestate_best;

/* A fit on all of set after `episodes` episodes, its evaluation, a line on stdout and a row
 * of the curve (csv may be NULL). */
static int fit_and_score(const truestate_run *run, const dfq_fqi_transitions *set, dfq_rng *rng,
                         dfq_approx **q, long episodes, double t0, FILE *csv,
                         truestate_best *best)
{
    dfq_fqi_stats st;
    double mean = 0.0;
    int successes = 0;
    int rc = fit(run, set, rng, q, &st);
    if (rc == DFQ_OK)
        rc = evaluate(run, *q, &mean, &successes);
    if (rc < 0)
        return rc;
    double secs = now_s() - t0;
    if (mean > best->mean)
        *best = (truestate_best){mean, episodes};
    printf("episodes %ld, transitions %zu: mean return %.2f, %d of %ld successes "
           "(FQI %zu iterations%s, %.1f s)\n",
           episodes, set->count, mean, successes,
           (long)run->task->num_eval_starts * run->o->eval_rollouts, st.iterations,
           st.converged ? "" : ", NOT converged", secs);
    if (csv)
        fprintf(csv, "%ld,%zu,%.4f,%d,%zu,%.3f\n", episodes, set->count, mean, successes,
                st.iterations, secs);
    fflush(stdout);
    return DFQ_OK;
}

/* The learning run (--samples: one fit on uniform samples instead of episodes); the curve to
 * csv (may be NULL). */
static int learn(const truestate_run *run, FILE *csv)
{
    const truestate_options *o = run->o;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o->seed);
    dfq_rng kmeans_rng = dfq_rng_split(&rng, 1);
    dfq_fqi_transitions *set = NULL;
    dfq_approx *q = NULL;
    truestate_best best = {-INFINITY, 0};
    int rc = dfq_fqi_transitions_create(&set, run->dim, 4096);
    double t0 = now_s();
    print_setup(run);
    if (csv)
        fprintf(csv, "episodes,transitions,mean_return,successes,fqi_iterations,seconds\n");
    if (rc == DFQ_OK && o->samples > 0) {
        rc = add_uniform_samples(run, &rng, o->samples, set);
        if (rc == DFQ_OK)
            rc = fit_and_score(run, set, &kmeans_rng, &q, 0, t0, csv, &best);
    }
    for (long e = 1; rc == DFQ_OK && o->samples == 0 && e <= o->episodes; e++) {
        rc = train_episode(run, q, &rng, set);
        if (rc == DFQ_OK && (e % o->fit_every == 0 || e == o->episodes))
            rc = fit_and_score(run, set, &kmeans_rng, &q, e, t0, csv, &best);
    }
    if (rc == DFQ_OK)
        printf("best mean return %.2f after %ld episodes\n", best.mean, best.episode);
    dfq_approx_destroy(q);
    dfq_fqi_transitions_destroy(set);
    return rc;
}

/* --trace: the states after each action from the given state, and the rewards. */
static int trace(const truestate_run *run)
{
    const dfq_task *t = run->task;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)run->o->seed);
    dfq_task_state s;
    memset(&s, 0, sizeof s);
    s.v[0] = run->o->trace_position;
    s.v[1] = run->o->trace_velocity;
    for (const char *c = run->o->trace; *c; c++) {
        int a = *c - '0';
        if (a < 0 || a >= t->num_actions) {
            fprintf(stderr, "%s: bad action '%c' in --trace (0..%d)\n", PROGRAM, *c,
                    t->num_actions - 1);
            return DFQ_ERR_INVALID;
        }
        double r;
        int terminal;
        t->step(t, &s, a, &rng, &s, &r, &terminal);
        printf("%d %.17g %.17g %.17g %d\n", a, s.v[0], s.v[1], r, terminal);
        if (terminal)
            break;
    }
    return DFQ_OK;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    truestate_options o = {.task = TASK_MOUNTAINCAR, .approximator = DFQ_APPROX_GRID,
                           .unhit = DFQ_UNHIT_NEAREST, .constant = -1, .grid = {{20, 20}},
                           .episodes = 300, .fit_every = 20, .seed = 1, .eval_seed = 7,
                           .eval_rollouts = 1, .centres = 400, .neighbours = 16,
                           .max_iterations = 10000, .epsilon = 0.2, .gamma = 0.99,
                           .tolerance = DFQ_FQI_DEFAULT_TOLERANCE, .bandwidth = 0.02,
                           .trace_position = -0.5, .features = FEATURES_STATE,
                           .velocity_gain = 1.0};
    int check_only = 0;
    dfq_opt_group group = {NULL, truestate_table, DFQ_OPT_COUNT(truestate_table), &o};
    dfq_opts opts = {.program = PROGRAM,
                     .about = "FQI with the library's averagers on a task's true state, batch "
                              "RL as DFQ does it: the true-state reference of the dynamic tasks.",
                     .groups = &group, .ngroups = 1, .checks_after = &check_only};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    int given_grid = dfq_opts_given(&opts, "grid"), given_gamma = dfq_opts_given(&opts, "gamma"),
        given_rollouts = dfq_opts_given(&opts, "eval-rollouts");
    /* the options of the image plane's features, and the first of them given without them */
    static const struct {
        const char *name;
        int features; /* the first kind of --features that has it */
    } point_options[] = {{"point-noise", FEATURES_POINT},
                         {"point-pixel", FEATURES_POINT},
                         {"velocity-gain", FEATURES_POINT_VELOCITY},
                         {"velocity-smoothing", FEATURES_POINT_VELOCITY}};
    int stray = -1;
    for (int i = 0; i < (int)(sizeof point_options / sizeof *point_options); i++)
        if (stray < 0 && dfq_opts_given(&opts, point_options[i].name) && o.features < point_options[i].features)
            stray = i;
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);

    truestate_run run = {.o = &o};
    if (o.task == TASK_SLOTCAR) {
        run.task = dfq_task_slotcar();
        run.hi[0] = dfq_slotcar_length();
        run.hi[1] = DFQ_SLOTCAR_MAX_SPEED;
        if (!given_grid)
            o.grid = o.features == FEATURES_STATE ? (grid_cells){{116, 40}}
                     : o.features == FEATURES_POSITION ? (grid_cells){{116, 116}}
                                                       : (grid_cells){{12, 12}};
        if (!given_gamma)
            o.gamma = 0.95;
        if (!given_rollouts)
            o.eval_rollouts = 10;
    } else {
        run.task = &mountaincar;
        run.lo[0] = MC_MIN_POSITION;
        run.hi[0] = MC_MAX_POSITION;
        run.lo[1] = -MC_MAX_SPEED;
        run.hi[1] = MC_MAX_SPEED;
    }
    if (o.task != TASK_SLOTCAR && o.features >= FEATURES_POINT) {
        fprintf(stderr, "%s: --features %s: the slot car's only (try --help)\n", PROGRAM,
                feature_kinds[o.features - 1].name);
        return 2;
    }
    if (stray >= 0) {
        fprintf(stderr, "%s: --%s: only with --features %s (try --help)\n", PROGRAM,
                point_options[stray].name,
                point_options[stray].features == FEATURES_POINT ? "point or point-velocity" : "point-velocity");
        return 2;
    }
    if (o.features != FEATURES_STATE && given_grid && o.grid.c[0] != o.grid.c[1]) {
        fprintf(stderr, "%s: --grid CxD is the state's (position x velocity): --features %s takes "
                        "C, cells in every dimension (try --help)\n",
                PROGRAM, feature_kinds[o.features - 1].name);
        return 2;
    }
    if (o.samples > 0 && o.features == FEATURES_POINT_VELOCITY) {
        fprintf(stderr, "%s: --samples: one-step samples have no previous step for --features "
                        "point-velocity (try --help)\n", PROGRAM);
        return 2;
    }
    run.dim = o.features == FEATURES_POSITION ? 1 : o.features == FEATURES_POINT_VELOCITY ? 4 : 2;
    if (o.constant >= run.task->num_actions) {
        fprintf(stderr, "%s: --constant %d: the task has actions 0..%d (try --help)\n", PROGRAM,
                o.constant, run.task->num_actions - 1);
        return 2;
    }
    if (o.out && (o.list_starts || o.trace || o.constant >= 0)) {
        fprintf(stderr, "%s: --out is the curve of a learning run: not with --list-starts, --trace or "
                        "--constant (try --help)\n", PROGRAM);
        return 2;
    }
    if (check_only)
        return 0;
    if (o.list_starts) {
        for (int i = 0; i < run.task->num_eval_starts; i++) {
            dfq_task_state s;
            run.task->eval_start(run.task, i, &s);
            printf("%d %.17g %.17g\n", i, s.v[0], s.v[1]);
        }
        return 0;
    }
    if (o.trace)
        return trace(&run) < 0 ? 2 : 0;
    if (o.constant >= 0) {
        double mean;
        int successes;
        int rc = evaluate(&run, NULL, &mean, &successes);
        if (rc < 0) {
            fprintf(stderr, "%s: %s\n", PROGRAM, dfq_strerror(rc));
            return 1;
        }
        printf("constant action %d (%s): mean return %.2f, %d of %ld successes\n", o.constant,
               run.task->action_names[o.constant], mean, successes,
               (long)run.task->num_eval_starts * o.eval_rollouts);
        return 0;
    }
    FILE *csv = NULL;
    if (o.out && dfq_rundir_refuse_existing(PROGRAM, o.out, "choose another --out or remove it"))
        return 2; /* a curve a user kept is never overwritten */
    if (o.out && !(csv = fopen(o.out, "w"))) {
        fprintf(stderr, "%s: %s: %s\n", PROGRAM, o.out, strerror(errno));
        return 1;
    }
    int rc = learn(&run, csv);
    if (rc < 0)
        fprintf(stderr, "%s: %s\n", PROGRAM, dfq_strerror(rc));
    if (csv) {
        errno = 0;
        int bad = ferror(csv);
        int closed = fclose(csv);
        if (bad || closed) {
            fprintf(stderr, "%s: %s: %s\n", PROGRAM, o.out, errno ? strerror(errno) : "write error");
            return 1;
        }
    }
    return rc < 0 ? 1 : 0;
}
