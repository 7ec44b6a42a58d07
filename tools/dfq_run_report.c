/* dfq_run_report.c: dfq-run-report, the pictures and the summary of a run folder written by
 * the daemons (tools/dfq-run): the learning curve from curve.csv (the paper's Fig. 11 for one
 * run), the feature space of the latest encoder with one noisy image of every agent position
 * marked by the 6 x 6 tiling (Figs. 5 and 12) and the state-value function over the feature
 * space (Fig. 12) from models/latest.dfq, and summary.txt from curve.csv and updates.csv. The
 * value function spans the codes of every observation in the trainer's log, as dfq-experiment
 * spans the codes of its stored observations, so the two tools draw the same pictures. For a
 * task other than the maze (the task_t the trainer recorded in its log) the codes of those
 * observations coloured by each number of their true state and the state value over the true
 * state (dfq_report_task_pictures, as dfq-experiment draws them). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_cli.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_eventlog.h"
#include "dfq_model.h"
#include "dfq_options.h"
#include "dfq_plot.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_report.h"
#include "dfq_rundir.h"
#include "dfq_world.h"

#define PROGRAM "dfq-run-report"

/* The command line. */
typedef struct options {
    const char *run, *title;
    double noise;
    long seed;
} options;

static const char about[] =
    "Writes DIR/learning_curve.png (from DIR/curve.csv), DIR/feature_space.png and\n"
    "DIR/value_function.png (with their CSV data, from DIR/models/latest.dfq and the\n"
    "codes of the observations in DIR/transitions.lcmlog), each with its .svg, and\n"
    "DIR/summary.txt. For a task other than the maze: DIR/feature_space_STATE.png for\n"
    "each true-state number and DIR/value_function.png over the true state.";

#define O options
static const dfq_opt option_table[] = {
    DFQ_OPT_STRING_ENTRY(O, run, "run", "DIR", "the run folder"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, noise, "noise", 0, 10, "SIGMA", "noise of the feature-space images"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 2147483647L, "S",
                      "their noise seed (the image noise uses S + 77)"),
    DFQ_OPT_STRING_ENTRY(O, title, "title", "TEXT", "title of the learning curve"),
};
#undef O

/* Column `col` (0-based) of every data line of a CSV with a header. */
typedef struct table {
    double *v; /* rows x cols */
    size_t rows, cols;
} table;

static int read_csv(const char *path, table *t)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(path, "r");
    if (!f)
        return DFQ_ERR_IO;
    char line[4096];
    size_t cap = 0;
    int header = 1, rc = DFQ_OK;
    while (fgets(line, sizeof line, f)) {
        if (header) {
            t->cols = 1;
            for (char *p = line; *p; p++)
                t->cols += *p == ',';
            header = 0;
            continue;
        }
        rc = dfq_grow((void **)&t->v, &cap, t->rows + 1, 1024, t->cols * sizeof *t->v);
        if (rc)
            break;
        char *p = line;
        for (size_t c = 0; c < t->cols; c++) {
            char *end;
            double d = strtod(p, &end);
            if (end == p) /* hexadecimal CRCs and empty cells */
                d = NAN;
            t->v[t->rows * t->cols + c] = d;
            p = strchr(end, ',');
            if (!p)
                p = end;
            else
                p++;
        }
        t->rows++;
    }
    fclose(f);
    return rc;
}

static double cell(const table *t, size_t row, size_t col) { return t->v[row * t->cols + col]; }

/* The log's observations, stored once per image as the loop stores them: their codes under
 * the latest encoder (of the pairs of frames the loop builds if it takes two, dfq_frames.h),
 * their true states and predecessors, and the task the log recorded. */
typedef struct codes {
    dfq_policy *policy;
    size_t pixels, d, n, cap, encoded, z_cap; /* pixels: the encoder's inputs */
    uint8_t *batch, last[4096];
    int have_last, last_ended;
    float *z; /* [encoded][d] */
    dfq_report_states states;
    int have_task, maze;
    char names[2][64];
    const char *name_ptrs[2];
    int rc;
} codes;

static void flush_batch(codes *c)
{
    if (!c->n || c->rc)
        return;
    c->rc = dfq_grow((void **)&c->z, &c->z_cap, c->encoded + c->n, c->n, c->d * sizeof *c->z);
    if (!c->rc)
        c->rc = dfq_policy_encode(c->policy, c->batch, c->n, c->z + c->encoded * c->d);
    c->encoded += c->n;
    c->n = 0;
}

/* Stores an image with its state (NULL: none) and predecessor; with two frames the encoder's
 * input is the pair (previous, px) (previous NULL: an episode's start, px twice). */
static void add_image(codes *c, const uint8_t *previous, const uint8_t *px, const dfq_proto_obs *o, size_t pred)
{
    double state[2] = {o->true_x, o->true_y};
    if (!c->rc)
        c->rc = dfq_report_states_add(&c->states, o->has_true_state ? state : NULL, pred);
    if (dfq_frames_per_input(c->pixels, (size_t)o->num_pixels) == 2)
        dfq_frames_stack(previous, px, (size_t)o->num_pixels, c->batch + c->n * c->pixels);
    else
        memcpy(c->batch + c->n * c->pixels, px, c->pixels);
    if (++c->n == c->cap)
        flush_batch(c);
}

/* The first possible task_t of the log: whether it is the maze, its state names (the states are
 * the two numbers an observation_t carries). */
static void take_task(codes *c, const dfq_eventlog_event *ev)
{
    dfq_proto_task t;
    if (c->have_task || dfq_proto_parse_task(ev->data, ev->size, &t) || dfq_proto_task_check(&t))
        return;
    c->have_task = 1;
    c->maze = !strcmp(t.name, "maze");
    for (int j = 0; j < 2; j++) {
        snprintf(c->names[j], sizeof c->names[j], "%s", j < t.state_dim && t.state_names[j] ? t.state_names[j] : j ? "y" : "x");
        c->name_ptrs[j] = c->names[j];
    }
}

static int on_event(void *user, const dfq_eventlog_event *ev)
{
    codes *c = user;
    dfq_proto_transition t;
    if (!strcmp(ev->channel, DFQ_CHANNEL_TASK))
        take_task(c, ev);
    int ours = !strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || !strcmp(ev->channel, DFQ_CHANNEL_FLEET_TRANSITION);
    if (!ours || dfq_proto_parse_transition(ev->data, ev->size, &t) || t.obs.num_pixels < 0)
        return 0;
    size_t frames = dfq_frames_per_input(c->pixels, (size_t)t.obs.num_pixels), px = c->pixels / (frames ? frames : 1);
    if (!frames || dfq_proto_transition_check(&t, px))
        return 0;
    /* an episode's start, stored anew unless it is the last image (with two frames: only
     * while the episode goes on, not at a step 0), as the trainer stores it */
    if (!c->have_last || memcmp(c->last, t.obs.pixels, px) != 0 || (frames == 2 && (c->last_ended || t.obs.step == 0)))
        add_image(c, NULL, t.obs.pixels, &t.obs, c->states.n);
    add_image(c, t.obs.pixels, t.next.pixels, &t.next, c->states.n - 1);
    memcpy(c->last, t.next.pixels, px);
    c->have_last = 1;
    c->last_ended = t.terminal || t.timeout;
    return c->rc;
}

/* The codes, states and task of the observations in the trainer's log. 0, or 1 (c->rc says
 * why) with the reason printed ("PROGRAM: DIR/transitions.lcmlog: REASON" for the log's). */
static int scan_log(const options *o, dfq_policy *policy, codes *c)
{
    char path[4096];
    *c = (codes){.policy = policy, .pixels = dfq_policy_inputs(policy), .d = dfq_policy_code_size(policy),
                 .cap = 1024, .maze = 1, .name_ptrs = {"x", "y"}};
    dfq_report_states_init(&c->states, 2, c->name_ptrs);
    dfq_rundir_join(path, sizeof path, o->run, "transitions.lcmlog");
    if (c->pixels > sizeof c->last) {
        c->rc = DFQ_ERR_SIZE;
        fprintf(stderr, PROGRAM ": the model takes %zu inputs, the pictures at most %zu: %s\n", c->pixels,
                sizeof c->last, dfq_strerror(c->rc));
        return 1;
    }
    c->batch = malloc(c->cap * c->pixels);
    int rc = c->batch ? dfq_eventlog_scan(path, on_event, c, NULL) : DFQ_ERR_NOMEM;
    int err = errno; /* the scanner's reason for DFQ_ERR_IO */
    flush_batch(c);
    free(c->batch);
    c->batch = NULL;
    if (rc && !c->rc)
        c->rc = rc;
    else if (!c->rc && !c->encoded)
        c->rc = DFQ_ERR_EMPTY;
    if (!c->rc)
        return 0;
    if (c->rc == DFQ_ERR_EMPTY)
        fprintf(stderr, PROGRAM ": %s holds no transitions to draw the model's pictures from\n", path);
    else
        fprintf(stderr, PROGRAM ": %s: %s\n", path, c->rc == DFQ_ERR_IO ? strerror(err) : dfq_strerror(c->rc));
    return 1;
}

/* The maze's pictures: the feature space of one noisy image of every position, and the value
 * function over the codes of every observation in the trainer's log (c; not if it could not
 * be read). 0 or 1. */
static int maze_pictures(const options *o, dfq_policy *policy, const codes *c, int generation)
{
    char path[4096], csv[4096], text[256];
    int failed = 0, rc;
    snprintf(text, sizeof text, "feature space, generation %d", generation);
    dfq_rundir_join(path, sizeof path, o->run, "feature_space.png");
    dfq_rundir_join(csv, sizeof csv, o->run, "feature_space.csv");
    dfq_sensor sensor = dfq_task_maze_sensor(o->noise);
    /* the feature space encodes single images: not with two frames (as dfq-experiment) */
    int single = dfq_policy_inputs(policy) == (size_t)sensor.width * (size_t)sensor.height;
    if (single && (rc = dfq_report_feature_space(&sensor, policy, (uint64_t)o->seed + 77, text, csv, path))) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
        failed = 1;
    }
    const dfq_approx *q = dfq_policy_qfunction(policy);
    if (q && c->d == 2 && !c->rc) {
        float lo[2], hi[2];
        dfq_report_code_box(c->z, c->encoded, lo, hi);
        snprintf(text, sizeof text, "state value, generation %d", generation);
        dfq_rundir_join(path, sizeof path, o->run, "value_function.png");
        dfq_rundir_join(csv, sizeof csv, o->run, "value_function.csv");
        if ((rc = dfq_report_value_function(q, lo, hi, 100, text, csv, path))) {
            fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
            failed = 1;
        }
    }
    return failed;
}

/* The latest model's pictures: the maze's (maze_pictures), or another task's feature space by
 * its true states and value over them (dfq_report_task_pictures) from the codes of every
 * observation in the trainer's log. *maze: whether the log's task is the maze (1 when the log
 * was not read). 0 or 1 (message printed). */
static int write_model_pictures(const options *o, int *maze)
{
    char path[4096];
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_policy *policy = NULL;
    int generation = -1, failed = 0;
    dfq_rundir_join(path, sizeof path, o->run, "models/latest.dfq");
    int rc = dfq_model_read_file(path, &buf, &len);
    if (!rc)
        rc = dfq_policy_from_model(&policy, buf, len, DFQ_WORLD_ACTIONS, 0, &generation);
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
        return 1;
    }
    codes c;
    failed = scan_log(o, policy, &c);
    *maze = c.maze;
    if (c.maze)
        failed |= maze_pictures(o, policy, &c, generation);
    else if (!failed) {
        rc = c.encoded != c.states.n ? DFQ_ERR_STATE : 0;
        if (!rc)
            rc = dfq_report_task_pictures(o->run, &c.states, c.z, c.d, dfq_policy_qfunction(policy), generation);
        if (rc) {
            fprintf(stderr, PROGRAM ": the task's pictures in %s: %s\n", o->run, dfq_strerror(rc));
            failed = 1;
        }
    }
    dfq_free(c.z);
    dfq_report_states_free(&c.states);
    dfq_policy_destroy(policy);
    return failed;
}

/* summary.txt (and stdout): the scores of the curve (for the maze the first episode at -5.6 or
 * better; another task has no such mark), the trainer's figures from updates.csv. 0 or 1. */
static int write_summary(const char *run, const double *ex, const double *ey, size_t ne, int maze)
{
    char path[4096];
    table up;
    dfq_rundir_join(path, sizeof path, run, "updates.csv");
    int urc = read_csv(path, &up), failed = 0;
    dfq_rundir_join(path, sizeof path, run, "summary.txt");
    FILE *s = fopen(path, "w");
    if (!s) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
        failed = 1;
    }
    for (FILE *f = stdout; f; f = f == stdout ? s : NULL) {
        if (ne) {
            dfq_rundir_print_scores(f, ex, ey, ne, maze ? -5.6 : NAN);
            fprintf(f, "\n");
        }
        if (!urc && up.rows && up.cols >= 17) {
            double train = 0, encode = 0, fqi = 0, total = 0;
            for (size_t r = 0; r < up.rows; r++) {
                train += cell(&up, r, 11);
                encode += cell(&up, r, 12);
                fqi += cell(&up, r, 13);
                total += cell(&up, r, 14);
            }
            size_t l = up.rows - 1;
            fprintf(f, "generations %.0f, observations %.0f, transitions %.0f, updates %zu\n", cell(&up, l, 3),
                    cell(&up, l, 6), cell(&up, l, 7), up.rows);
            fprintf(f, "trainer %.1f s: autoencoders %.1f s, encoding %.1f s, FQI %.1f s, models and disk %.1f s\n",
                    total, train, encode, fqi, total - train - encode - fqi);
        }
    }
    if (s && fclose(s) != 0)
        failed = 1;
    dfq_free(up.v);
    return failed;
}

/* learning_curve.png of the curve's evaluations (ex, ey [ne]), the changes of feature space
 * marked (from curve.csv and updates.csv). 0 or 1 (message printed). */
static int write_learning_curve(const options *o, const double *ex, const double *ey, size_t ne)
{
    char path[4096], updates[4096], text[256];
    dfq_plot_mark *marks = NULL;
    size_t nmarks = 0;
    dfq_rundir_join(path, sizeof path, o->run, "curve.csv");
    dfq_rundir_join(updates, sizeof updates, o->run, "updates.csv");
    int rc = dfq_report_read_marks(path, updates, &marks, &nmarks), failed = 0;
    if (rc)
        fprintf(stderr, PROGRAM ": %s: %s (drawn without its changes of feature space)\n", path, dfq_strerror(rc));
    snprintf(text, sizeof text, "DFQ through the daemons, sigma %.2f, seed %ld", o->noise, o->seed);
    dfq_rundir_join(path, sizeof path, o->run, "learning_curve.png");
    if ((rc = dfq_report_learning_curve(path, dfq_task_maze(), ex, ey, ne, marks, nmarks, o->title ? o->title : text))) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
        failed = 1;
    }
    dfq_free(marks);
    return failed;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    options o = {.noise = 0.1, .seed = 1};
    dfq_opts parsed; /* holds the values of a --config file: freed after their last use */
    int rc = dfq_report_parse(&parsed, PROGRAM, about, option_table, DFQ_OPT_COUNT(option_table), &o, &o.run,
                              argc, argv);
    if (rc)
        return rc < 0 ? 0 : rc;
    char path[4096];
    double *ex = NULL, *ey = NULL;
    size_t ne = 0;
    /* the curve read and the outputs checked before anything is written */
    dfq_rundir_join(path, sizeof path, o.run, "curve.csv");
    int failed = dfq_report_begin(PROGRAM, o.run, path, &ex, &ey, &ne);
    if (!failed) {
        int maze = 1;
        failed = write_learning_curve(&o, ex, ey, ne);
        failed |= write_model_pictures(&o, &maze);
        failed |= write_summary(o.run, ex, ey, ne, maze);
    }
    dfq_free(ex);
    dfq_free(ey);
    dfq_opts_free(&parsed);
    return failed;
}
