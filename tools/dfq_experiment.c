/* dfq_experiment.c: dfq-experiment, the DFQ experiments of the paper in one process (no LCM):
 * the grid world of sections IV-C and VI (--task maze) seen through a sensor (lib/dfq_task.h):
 * the reference renderer with its noise (--sensor render, 30 x 30 images) or the camera
 * experiment's images (--sensor camera: the labyrinth server's picture through the
 * screen-filming emulation, tools/common/dfq_camsim.c, 80 x 60 images, the very images
 * dfq-screen and dfq-camera --emulate produce). Episodes with random starts (or the 30 cell
 * centres), epsilon-greedy acting on the current encoder and Q-function (lib/dfq_act), the DFQ
 * loop (lib/dfq_loop) after every episode, and the greedy evaluation from the 30 start states
 * after every episode (lib/dfq_eval). Writes a run folder: curve.csv, the model of every
 * generation, learning_curve, feature_space and value_function as .png and .svg (with their
 * CSV data; another task: feature_space_STATE for each true-state number; the camera also
 * observations, eight of its images), summary.txt (its last line says whether the run is
 * complete) and options.txt, from which --resume continues an incomplete run by replaying its
 * episodes from the seed. The daemons run the same loop over LCM (tools/dfq-run,
 * tools/dfq-camera-run); this tool is the reproducible reference. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_act.h"
#include "dfq_alloc.h"
#include "dfq_autoencoder_options.h"
#include "dfq_camsim.h"
#include "dfq_camsim_options.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_loop.h"
#include "dfq_loop_options.h"
#include "dfq_model.h"
#include "dfq_options.h"
#include "dfq_replay.h"
#include "dfq_report.h"
#include "dfq_rundir.h"
#include "dfq_slotcar.h"
#include "dfq_train_meter.h"
#include "dfq_world.h"

#define PROGRAM "dfq-experiment"

static volatile sig_atomic_t interrupted;

typedef enum sensor_kind { SENSOR_RENDER, SENSOR_CAMERA } sensor_kind;

/* What differs between the sensors beside their images: the option defaults (each measured
 * with its sensor) and the summary's threshold (the paper's figure for that experiment). */
typedef struct sensor_defaults {
    const char *name;
    long episodes;
    dfq_approx_kind approximator;
    const char *topology;
    long finetune_epochs;      /* < 0: the library's */
    double finetune_delta_max; /* <= 0: the library's */
    double noise;              /* the camera: the emulation's */
    double threshold;          /* summary.txt: "first >= threshold at episode E" */
} sensor_defaults;

static const sensor_defaults sensors[] = {
    [SENSOR_RENDER] = {"render", 1000, DFQ_APPROX_GRID, "lange2010", -1, 0, 0.1, -5.6},
    [SENSOR_CAMERA] = {"camera", 635, DFQ_APPROX_IRREGULAR, DFQ_CAMSIM_TOPOLOGY, 300, 50, 0.05, -6.13},
};

/* The options of the run (beside the DFQ loop's, tools/common/dfq_loop_options.c). */
typedef struct options {
    const char *out, *resume; /* --resume DIR: continue the run in DIR (then out = DIR) */
    const char *encoders_from; /* --encoders-from RUN: act with RUN's feature spaces */
    int print_topology;
    int task;
    int sensor; /* sensor_kind */
    long episodes, seed, threads;
    double noise, epsilon, stop_at;
    int centre_starts;
} options;

/* --stop-at R, or none (NaN: never) */
static int parse_stop_at(const char *text, void *field)
{
    if (!strcmp(text, "none"))
        return *(double *)field = NAN, 0;
    return dfq_cli_double(text, -100, 0, field) ? -1 : 0;
}

static int format_stop_at(const void *field, char *buf, size_t size)
{
    double v = *(const double *)field;
    int n = isnan(v) ? snprintf(buf, size, "none") : snprintf(buf, size, "%.17g", v);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

typedef enum task_id { TASK_MAZE, TASK_SLOTCAR } task_id;
/* The tasks by name: the task, its reference sensor (--sensor render) and whether it is the
 * maze (the camera films the maze's screen; the feature-space picture marks its tiling). */
typedef struct task_kind {
    const dfq_task *(*task)(void);
    dfq_sensor (*render)(double sigma);
    int maze;
} task_kind;
static const task_kind task_kinds[] = {
    [TASK_MAZE] = {dfq_task_maze, dfq_task_maze_sensor, 1},
    [TASK_SLOTCAR] = {dfq_task_slotcar, dfq_slotcar_sensor, 0},
};
static const dfq_opt_choice tasks[] = {{"maze", TASK_MAZE}, {"slotcar", TASK_SLOTCAR}, {NULL, 0}};
static const dfq_opt_choice sensor_names[] = {{"render", SENSOR_RENDER}, {"camera", SENSOR_CAMERA}, {NULL, 0}};
static const dfq_opt_choice start_kinds[] = {{"random", 0}, {"centres", 1}, {NULL, 0}};

#define O options
/* What the command does; not written into the run's options.txt. */
static const dfq_opt command_options[] = {
    DFQ_OPT_STRING_ENTRY(O, out, "out", "DIR", "run folder to write (created; refused if it holds anything)"),
    DFQ_OPT_STRING_ENTRY(O, resume, "resume", "DIR",
                         "continue the run in DIR with its own options (DIR/options.txt)\n"
                         "up to its --episodes or a larger --episodes N (the only\n"
                         "option it takes): its episodes are computed again from the\n"
                         "seed, checked against its curve.csv, then the run goes on"),
    DFQ_OPT_FLAG_ENTRY(O, print_topology, "print-topology", "print the sensor's default topology and exit"),
};
/* The run's own options. */
static const dfq_opt run_options[] = {
    DFQ_OPT_CHOICE_ENTRY(O, task, "task", tasks, "maze|slotcar",
                         "the task: the paper's grid world, or the slot-car racer\n"
                         "(lib/dfq_slotcar.h: give --topology for its 48 x 32 images,\n"
                         "and --velocity)"),
    DFQ_OPT_CHOICE_ENTRY(O, sensor, "sensor", sensor_names, "render|camera",
                         "the images: the reference renderer's, 30 x 30 with noise,\n"
                         "or the labyrinth screen's picture through the screen-\n"
                         "filming emulation (the camera experiment, section VI)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, episodes, "episodes", 1, 10000000, "N", "training episodes"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, noise, "noise", 0, 10, "SIGMA",
                      "image noise, training and evaluation (the camera's\n"
                      "sensor noise: at most 1)"),
    DFQ_OPT_CHOICE_ENTRY(O, centre_starts, "starts", start_kinds, "random|centres",
                         "episode starts: the task's random ones, or its evaluation\n"
                         "starts in turn (the maze: the 30 cell centres, the noise-\n"
                         "free proof of concept)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, epsilon, "epsilon", 0, 1, "E", "exploration"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, threads, "threads", 0, 256, "N", "threads (0: one per processor)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 2147483647L, "S", "everything random in the run"),
    DFQ_OPT_CUSTOM_ENTRY(O, stop_at, "stop-at", parse_stop_at, format_stop_at, "R|none",
                         "stop once the evaluation reaches R (e.g. -5.1)"),
    DFQ_OPT_STRING_ENTRY(O, encoders_from, "encoders-from", "RUN",
                         "train no autoencoder: act in the feature spaces of the\n"
                         "earlier run folder RUN (of this task, sensor, topology and\n"
                         "seed), changed after the same episodes as there\n"
                         "(RUN/curve.csv, RUN/models/autoencoder-genG.dfq); the\n"
                         "approximator, FQI, refit ... as this run's options say, the\n"
                         "schedule, acceptance and training options unused"),
};
#undef O

/* The state of one run of the tool: its options, the task and its sensor, the DFQ loop and
 * the random streams, the curve so far and where the time went. */
typedef struct experiment {
    options o;
    dfq_camsim_options cam_o;
    dfq_loop_config cfg;
    dfq_optics_config optics; /* --sensor camera */
    dfq_screen_layout layout;
    const dfq_task *task;
    dfq_sensor sensor;
    dfq_camsim *cam; /* --sensor camera */
    dfq_report_states states; /* a task other than the maze: the true states of the stored */
    dfq_sensor recording;     /* observations, recorded through this sensor while acting */
    dfq_loop *loop;
    dfq_policy *policy;
    dfq_replay replay; /* --encoders-from */
    dfq_rng start_rng, noise_rng, act_rng, eval_rng;
    FILE *curve;
    int curve_marked; /* curve.csv has the candidate column (a run older than it has not) */
    int curve_refit;  /* and the refit column (a run with --refit-growth) */
    char **stored;   /* --resume: the rows' first 8 columns of curve.csv, replayed first */
    size_t n_stored;
    double stored_seconds; /* the seconds column of the last stored row */
    double *ep_x, *ep_y;
    size_t n_eval, n_marks;
    dfq_plot_mark *marks; /* the changes of feature space (the candidate column), to draw */
    long acted; /* images through the policy while acting */
    dfq_train_meter meter; /* the autoencoders' progress lines */
    double t_start, t_replayed, t_train, t_fqi, t_eval, t_act, t_policy;
    dfq_opts parsed; /* the command line's parse: the strings of a --config file live here */
} experiment;

/* The option groups: the command's (with_command), the run's, the DFQ loop's and, when
 * with_camera, the camera's; OPTION_GROUPS at most. */
enum { OPTION_GROUPS = 3 + DFQ_LOOP_OPTION_GROUPS };

static size_t option_groups(experiment *r, int with_command, int with_camera, dfq_opt_group *g)
{
    size_t n = 0;
    if (with_command)
        g[n++] = (dfq_opt_group){"The command", command_options, DFQ_OPT_COUNT(command_options), &r->o};
    g[n++] = (dfq_opt_group){"The run", run_options, DFQ_OPT_COUNT(run_options), &r->o};
    n += dfq_loop_options_groups(&r->cfg, g + n);
    if (with_camera)
        g[n++] = (dfq_opt_group){"The camera (--sensor camera)", dfq_camsim_option_table, DFQ_CAMSIM_OPTION_COUNT, &r->cam_o};
    return n;
}

/* The defaults of the sensor's experiment: the library's, the sensor's own over them. */
static void default_options(experiment *r, sensor_kind sensor)
{
    const sensor_defaults *d = &sensors[sensor];
    r->o = (options){.sensor = sensor, .episodes = d->episodes, .seed = 1, .noise = d->noise, .epsilon = 0.2,
                     .stop_at = NAN};
    dfq_loop_config_default(&r->cfg);
    snprintf(r->cfg.topology, sizeof r->cfg.topology, "%s", d->topology);
    r->cfg.approximator = d->approximator;
    if (d->finetune_epochs >= 0)
        r->cfg.autoencoder.finetune_epochs = d->finetune_epochs;
    if (d->finetune_delta_max > 0)
        dfq_rprop_config_bound(&r->cfg.autoencoder.finetune_rprop, (float)d->finetune_delta_max);
    dfq_camsim_options_default(&r->cam_o);
}

static const char help_about[] =
    "The DFQ grid-world experiment (paper sections IV-C and VI) in one process.";
static const char help_epilog[] =
    "--sensor camera: the defaults of the camera experiment, the figures were measured with\n"
    "them: --episodes 635, --approximator irregular, --finetune-epochs 300, --finetune-delta-max\n"
    "50 (RProp's own), --noise 0.05 (the emulation's; --plain: 0) and --topology\n"
    "  " DFQ_CAMSIM_TOPOLOGY "\n"
    "Ctrl-C ends the run after the current episode; the run folder is still written, its\n"
    "summary.txt says the run is incomplete, and --resume DIR continues it.";

/* argv into the options, in two passes when the sensor is not the renderer (its defaults
 * differ). p (dfq_opts_free it afterwards) tells which options were given. A DFQ_OPTS_*. */
static int parse_arguments(experiment *r, dfq_opts *p, dfq_opt_group *groups, int argc, char **argv)
{
    sensor_kind sensor = SENSOR_RENDER;
    for (int pass = 0;; pass++) {
        default_options(r, sensor);
        dfq_opts_free(p);
        *p = (dfq_opts){.program = PROGRAM, .usage = "--out DIR [options]", .about = help_about,
                        .epilog = help_epilog, .groups = groups, .ngroups = option_groups(r, 1, 1, groups)};
        int rc = dfq_opts_parse(p, argc, argv, NULL);
        if (rc || pass || r->o.sensor == (int)sensor)
            return rc;
        sensor = (sensor_kind)r->o.sensor;
    }
}

/* The arguments for the run in DIR from its options.txt: "--config PATH", or, for a folder
 * written before the options were a config file, its lines (one argument a line). 0, or 2
 * with the message printed. */
static int resume_arguments(const char *dir, char *path, size_t size, int *argc, char ***argv)
{
    enum { MAX_ARGS = 256 };
    static char text[65536];
    static char *args[MAX_ARGS + 1];
    if (snprintf(path, size, "%s/options.txt", dir) >= (int)size)
        return dfq_cli_bad(PROGRAM, "--resume", dir);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, PROGRAM ": cannot resume %s: %s: %s\n", dir, path, strerror(errno));
        return 2; /* no run to resume there: the command named the wrong folder */
    }
    size_t used = 0;
    int n = 0;
    args[n++] = PROGRAM;
    while (n < MAX_ARGS && fgets(text + used, (int)(sizeof text - used), f)) {
        char *line = text + used;
        size_t len = strlen(line);
        used += len + 1;
        if (len && line[len - 1] == '\n')
            line[--len] = '\0';
        if (len && line[0] != '#')
            args[n++] = line;
    }
    fclose(f);
    if (n == 1 || strncmp(args[1], "--", 2)) { /* a config file */
        args[1] = "--config";
        args[2] = path;
        n = 3;
    }
    args[n] = NULL;
    *argc = n;
    *argv = args;
    return 0;
}

/* The camera's optics from its options (dfq_camsim_options_resolve) and --noise, and their
 * values back into the options, as options.txt records them. 0, or 2 (message printed). */
static int resolve_camera(experiment *r, const dfq_opts *p)
{
    int rc = dfq_camsim_options_resolve(&r->cam_o, p, PROGRAM, &r->layout, &r->optics);
    if (!rc && dfq_opts_given(p, "noise") && r->o.noise > 1) {
        fprintf(stderr, PROGRAM ": --noise of --sensor camera is at most 1 (sensor noise in [0, 1])\n");
        rc = 2;
    }
    if (!rc && dfq_opts_given(p, "noise"))
        r->optics.noise_sigma = r->o.noise;
    r->o.noise = r->optics.noise_sigma;
    return rc;
}

/* The command line into r: the options of a new run, or (--resume DIR [--episodes N]) those of
 * the run in DIR. 0, or the exit status (help: -1, for 0). */
static int parse(experiment *r, int argc, char **argv)
{
    dfq_opt_group groups[OPTION_GROUPS];
    dfq_opts p = {0};
    int rc = parse_arguments(r, &p, groups, argc, argv);
    static const char *const resume_takes[] = {"resume", "episodes", NULL};
    const char *dir = r->o.resume;
    long episodes = dfq_opts_given(&p, "episodes") ? r->o.episodes : 0;
    if (!rc && dir && dfq_opts_given_besides(&p, resume_takes)) {
        fprintf(stderr, PROGRAM ": --resume DIR takes only --episodes N; the run's other options are in "
                                "DIR/options.txt (try --help)\n");
        rc = DFQ_OPTS_USAGE;
    }
    char path[4096];
    if (!rc && dir) {
        rc = resume_arguments(dir, path, sizeof path, &argc, &argv);
        if (!rc)
            rc = parse_arguments(r, &p, groups, argc, argv);
        r->o.out = r->o.resume = dir;
        r->o.episodes = episodes ? episodes : r->o.episodes;
    }
    for (size_t i = 0; !rc && r->o.sensor != SENSOR_CAMERA && i < DFQ_CAMSIM_OPTION_COUNT; i++)
        if (dfq_opts_given(&p, dfq_camsim_option_table[i].name)) {
            fprintf(stderr, PROGRAM ": --%s is an option of --sensor camera (try --help)\n",
                    dfq_camsim_option_table[i].name);
            rc = DFQ_OPTS_USAGE;
        }
    if (!rc && r->o.print_topology) {
        printf("%s\n", sensors[r->o.sensor].topology);
        rc = DFQ_OPTS_HELP;
    }
    if (!rc && !r->o.out) {
        fprintf(stderr, PROGRAM ": --out DIR is required (try --help)\n");
        rc = DFQ_OPTS_USAGE;
    }
    if (!rc && r->o.sensor == SENSOR_CAMERA)
        rc = resolve_camera(r, &p);
    p.groups = NULL; /* (the groups live only here) */
    p.ngroups = 0;
    r->parsed = p; /* freed by finish_run, after the last use of r->o */
    return rc == DFQ_OPTS_HELP ? -1 : rc ? dfq_opts_exit_status(rc) : 0;
}

/* DIR/options.txt: the run's options as a config file (--resume and --config read it). */
static int write_options(experiment *r)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/options.txt", r->o.out);
    dfq_opt_group groups[OPTION_GROUPS];
    dfq_opts p = {.program = PROGRAM, .groups = groups,
                  .ngroups = option_groups(r, 0, r->o.sensor == SENSOR_CAMERA, groups)};
    FILE *f = fopen(path, "w");
    if (!f)
        return dfq_rundir_fail(PROGRAM, "cannot write", path, dfq_error_from_errno(errno));
    int bad = dfq_opts_write_config(&p, f);
    if (fclose(f) != 0 || bad)
        return dfq_rundir_fail(PROGRAM, "cannot write", path, bad ? DFQ_ERR_IO : dfq_error_from_errno(errno));
    return 0;
}

/* A line every AUTOENCODER_PROGRESS_INTERVAL seconds of a long training, and its end. */
#define AUTOENCODER_PROGRESS_INTERVAL 30.0 /* s */

static int autoencoder_progress(void *user, const dfq_train_progress *p)
{
    experiment *r = user;
    char line[256];
    if (dfq_train_meter_line(&r->meter, p, 0, line, sizeof line)) {
        printf("    autoencoder: %s\n", line);
        fflush(stdout);
    }
    if (p->epoch == p->epochs && p->stage == p->stages)
        printf("    autoencoder: %s done, error %.3f per image, %.1f s\n", p->stage_name, p->error,
               p->elapsed);
    return interrupted;
}

/* The sensor of the options: the reference renderer, or the simulated camera. 0, or 2
 * (message printed) for options the camera refuses. */
static int create_sensor(experiment *r)
{
    const task_kind *tk = &task_kinds[r->o.task];
    r->task = tk->task();
    if (r->o.sensor == SENSOR_RENDER) {
        r->sensor = tk->render(r->o.noise);
        return 0;
    }
    if (!tk->maze) {
        fprintf(stderr, PROGRAM ": --sensor camera films the maze's screen: --task %s takes --sensor render\n",
                r->task->name);
        return 2;
    }
    int rc = dfq_camsim_create(&r->cam, &r->layout, &r->optics);
    if (rc) {
        fprintf(stderr, PROGRAM ": camera emulation: %s\n", dfq_strerror(rc));
        return 2;
    }
    r->sensor = dfq_camsim_sensor(r->cam);
    return 0;
}

/* The run's pictures: its learning curve, the feature space of its encoder on the sensor's
 * images of every free position, and its state-value function over the codes it learnt on;
 * for another task the codes of its stored observations coloured by their true states and the
 * state value over the true state. */
static int write_pictures(const experiment *r)
{
    const options *o = &r->o;
    char path[4096], csv[4096], title[128];
    int rc = DFQ_OK;
    if (o->sensor == SENSOR_CAMERA)
        snprintf(title, sizeof title, "DFQ on %dx%d camera images, seed %ld", r->sensor.width, r->sensor.height,
                 o->seed);
    else if (!task_kinds[o->task].maze)
        snprintf(title, sizeof title, "DFQ, %s, sigma %.2f, seed %ld", r->task->name, o->noise, o->seed);
    else
        snprintf(title, sizeof title, "DFQ, sigma %.2f, seed %ld", o->noise, o->seed);
    if (r->n_eval && !dfq_rundir_join(path, sizeof path, o->out, "learning_curve.png"))
        rc = dfq_report_learning_curve(path, r->task, r->ep_x, r->ep_y, r->n_eval, r->marks, r->n_marks, title);
    snprintf(title, sizeof title, "feature space, generation %d", dfq_loop_generation(r->loop));
    /* the feature-space picture encodes single images: not with --frames 2 */
    if (!rc && task_kinds[o->task].maze && r->cfg.frames == 1 &&
        !dfq_rundir_join(path, sizeof path, o->out, "feature_space.png") &&
        !dfq_rundir_join(csv, sizeof csv, o->out, "feature_space.csv"))
        rc = dfq_report_feature_space(&r->sensor, r->policy, (uint64_t)o->seed + 77, title, csv, path);
    const dfq_approx *q = dfq_loop_qfunction(r->loop);
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(r->loop, &encoded);
    if (!task_kinds[o->task].maze) {
        dfq_report_states done = r->states; /* the observations the last update encoded */
        done.n = encoded < done.n ? encoded : done.n;
        if (rc || !encoded)
            return rc;
        return done.n < encoded ? DFQ_ERR_STATE
                                : dfq_report_task_pictures(o->out, &done, codes, dfq_policy_code_size(r->policy), q,
                                                           dfq_loop_generation(r->loop));
    }
    if (!rc && q && encoded && dfq_approx_dim(q) == 2) {
        float lo[2], hi[2];
        dfq_report_code_box(codes, encoded, lo, hi);
        snprintf(title, sizeof title, "state value, generation %d", dfq_loop_generation(r->loop));
        if (!dfq_rundir_join(path, sizeof path, o->out, "value_function.png") &&
            !dfq_rundir_join(csv, sizeof csv, o->out, "value_function.csv"))
            rc = dfq_report_value_function(q, lo, hi, 100, title, csv, path);
    }
    return rc;
}

/* --resume: DIR/curve.csv read strictly (dfq_rundir_read_changes): a damaged row anywhere is
 * refused with the folder left as it was; only a last row a kill cut (no newline) is dropped
 * from the file, to be computed again. The rows' first 8 columns are kept for the replay, the
 * file opened for appending. A new run: creates it with its header. 0, or the exit status
 * (message printed). */
static int open_curve(experiment *r)
{
    char path[4096];
    dfq_rundir_join(path, sizeof path, r->o.out, "curve.csv");
    if (!r->o.resume) {
        if (!(r->curve = fopen(path, "w")))
            return dfq_rundir_fail(PROGRAM, "cannot write", path, dfq_error_from_errno(errno));
        r->curve_marked = 1;
        r->curve_refit = r->cfg.refit_growth > 0;
        if (r->curve_refit)
            fputs(DFQ_RUNDIR_CURVE_COLUMNS DFQ_RUNDIR_CURVE_MARK_COLUMN DFQ_RUNDIR_CURVE_REFIT_COLUMN "\n", r->curve);
        else
            fputs(DFQ_RUNDIR_CURVE_HEADER_MARKED, r->curve);
        fflush(r->curve); /* a run killed in its first episode leaves a header to resume from */
        return 0;
    }
    FILE *f = fopen(path, "r");
    if (!f)
        return dfq_rundir_fail(PROGRAM, "cannot resume from", path, dfq_error_from_errno(errno));
    dfq_rundir_changes c;
    int rc = dfq_rundir_read_changes(f, DFQ_RUNDIR_STRICT, &c), err = errno;
    dfq_free(c.rows); /* only their count is needed: the rows are compared as text */
    if (rc == DFQ_ERR_MALFORMED)
        fprintf(stderr, PROGRAM ": cannot resume from %s: line %zu is damaged (%s); %s is left as it was\n",
                path, c.bad_line, c.why, r->o.out);
    else if (rc)
        fprintf(stderr, PROGRAM ": cannot resume from %s: %s\n", path,
                rc == DFQ_ERR_IO ? strerror(err) : dfq_strerror(rc));
    else if (c.n >= (size_t)r->o.episodes)
        fprintf(stderr, PROGRAM ": %s already holds %ld episodes or more; give --episodes N beyond "
                                "them to continue it\n", r->o.out, r->o.episodes);
    if (rc || c.n >= (size_t)r->o.episodes) {
        fclose(f);
        return rc ? 1 : 2;
    }
    if (!(r->stored = dfq_calloc(c.n + 1, sizeof *r->stored)))
        rc = dfq_rundir_fail(PROGRAM, "cannot read", path, DFQ_ERR_NOMEM);
    char line[1024];
    rewind(f);
    for (size_t k = 0; !rc && k <= c.n && fgets(line, sizeof line, f); k++) {
        if (k == 0)
            continue; /* the header */
        char *seconds = line; /* the comma before the ninth column: the rows read have them all */
        for (int col = 0; col < 8 && seconds; col++)
            seconds = strchr(seconds + (col > 0), ',');
        if (!seconds)
            break; /* the file changed since: refused below */
        *seconds = '\0';
        r->stored_seconds = atof(seconds + 1);
        size_t n = (size_t)(seconds - line) + 1;
        if (!(r->stored[r->n_stored] = dfq_alloc(n)))
            rc = dfq_rundir_fail(PROGRAM, "cannot read", path, DFQ_ERR_NOMEM);
        else
            memcpy(r->stored[r->n_stored++], line, n);
    }
    if (!rc && r->n_stored != c.n)
        rc = dfq_rundir_fail(PROGRAM, "cannot resume from", path, DFQ_ERR_IO); /* changed while read */
    int cut = !rc && fgetc(f) != EOF;
    fclose(f);
    if (rc)
        return 1;
    r->curve_marked = c.marked; /* else: older */
    r->curve_refit = c.refit;
    if (cut)
        printf(PROGRAM ": %s: its last row, cut by a kill, is computed again\n", path);
    if (truncate(path, c.whole) != 0 || !(r->curve = fopen(path, "a")))
        return dfq_rundir_fail(PROGRAM, "cannot resume from", path, dfq_error_from_errno(errno));
    if (r->n_stored == 0)
        printf(PROGRAM ": %s holds no episode yet: the run starts again\n", r->o.out);
    return 0;
}

/* What the loop's configuration takes from the run's options. */
static void configure(experiment *r)
{
    r->cfg.autoencoder.threads = (int)r->o.threads;
    r->cfg.autoencoder.progress = autoencoder_progress;
    r->cfg.autoencoder.user = r;
    dfq_train_meter_init(&r->meter, AUTOENCODER_PROGRESS_INTERVAL, 0);
    r->cfg.seed = (uint64_t)r->o.seed;
}

/* The update after episode `episode`: the loop's own (step C by its schedule and acceptance
 * rule) or, with --encoders-from, RUN's change of feature space after that episode. */
static int update(experiment *r, long episode, dfq_loop_report *rep)
{
    if (r->o.encoders_from)
        return dfq_replay_update(&r->replay, r->loop, episode, rep);
    if (dfq_loop_training_due(r->loop))
        printf("  episode %ld: training autoencoder generation %d on %zu observations\n", episode,
               dfq_loop_generation(r->loop) + 1, dfq_loop_observations(r->loop));
    return dfq_loop_update(r->loop, rep);
}

/* What the update after episode `episode` did to the feature space, on stdout. */
static void print_update(const experiment *r, long episode, const dfq_loop_report *rep)
{
    if (r->o.encoders_from) {
        dfq_replay_print_step(stdout, "    ", &r->replay, episode, rep->generation, r->o.encoders_from);
        return;
    }
    if (rep->trained && rep->autoencoder.finetune_end == DFQ_TRAIN_END_CONVERGED)
        printf("    fine-tuning converged after %ld of %ld epochs (--finetune-stop)\n",
               rep->autoencoder.finetune_epochs_run, r->cfg.autoencoder.finetune_epochs);
    if (rep->trained && r->cfg.candidates > 1)
        printf("    kept candidate %d of %zu: error %.3f per image\n", rep->candidate + 1, r->cfg.candidates,
               rep->autoencoder.final_error);
    if (rep->kept_previous && rep->residual_candidate != rep->residual_current &&
        !isnan(rep->residual_current))
        printf("    kept generation %d: the candidate's held-out residual %.6f is not below its %.6f\n",
               rep->generation, rep->residual_candidate, rep->residual_current);
    else if (rep->kept_previous)
        printf("    kept generation %d: the candidate's error %.3f is not below its %.3f\n",
               rep->generation, rep->autoencoder.final_error, rep->previous_error);
    else if (rep->trained && !isnan(rep->residual_current))
        printf("    new generation %d: its held-out residual %.6f against the previous %.6f\n",
               rep->generation, rep->residual_candidate, rep->residual_current);
    dfq_rundir_print_trial(stdout, "    ", rep);
}

/* The models of a new generation; a reverted one's renamed (dfq_rundir_keep_reverted). 0, or 1
 * (message printed). */
static int save_models(const experiment *r, const dfq_loop_report *rep)
{
    if (rep->trained && !rep->kept_previous &&
        dfq_rundir_save_generation(PROGRAM, r->o.out, r->loop, rep->generation))
        return 1;
    if (rep->trial == DFQ_LOOP_TRIAL_REVERTED && dfq_rundir_keep_reverted(PROGRAM, r->o.out, rep->generation + 1))
        return 1;
    return 0;
}

/* Episode `episode` of the run: act, the DFQ loop, the models of a new generation, the greedy
 * evaluation, its row of curve.csv (or, while replaying, the check against the stored row).
 * 0, 1 on failure (message printed); *stop when --stop-at is reached. */
static int one_episode(experiment *r, long episode, int *stop)
{
    const options *o = &r->o;
    dfq_task_state s0;
    if (o->centre_starts)
        r->task->eval_start(r->task, (int)((episode - 1) % r->task->num_eval_starts), &s0);
    else
        r->task->random_start(r->task, &r->start_rng, &s0);
    int replaying = (size_t)episode <= r->n_stored;
    double t0 = dfq_train_clock();
    dfq_act_stats act;
    const dfq_sensor *acting = task_kinds[o->task].maze ? &r->sensor : &r->recording;
    int rc = dfq_act_episode(r->loop, r->policy, r->task, acting, &s0, o->epsilon, &r->noise_rng, &r->act_rng,
                             &act);
    if (!rc && acting == &r->recording)
        rc = dfq_report_states_episode(&r->states, dfq_loop_observations(r->loop));
    double t1 = dfq_train_clock();
    dfq_loop_report rep;
    if (!rc)
        rc = update(r, episode, &rep);
    if (!rc && interrupted)
        return 0; /* the training it cut short makes this episode another one's: not recorded */
    double t2 = dfq_train_clock();
    dfq_policy *next = NULL;
    if (!rc)
        rc = dfq_policy_create(&next, dfq_loop_encoder(r->loop), dfq_loop_qfunction(r->loop),
                               r->cfg.actions, (int)o->threads);
    if (!rc) {
        dfq_policy_destroy(r->policy);
        r->policy = next;
    }
    if (!rc)
        print_update(r, episode, &rep);
    dfq_eval_result ev;
    if (!rc)
        rc = dfq_eval_run(r->task, &r->sensor, r->policy, &r->eval_rng, &ev);
    if (rc) {
        fprintf(stderr, PROGRAM ": episode %ld: %s\n", episode, dfq_strerror(rc));
        return 1;
    }
    if (!replaying && save_models(r, &rep))
        return 1;
    double t3 = dfq_train_clock();
    r->t_act += t1 - t0;
    r->t_policy += act.seconds_policy;
    r->acted += act.steps;
    r->t_train += rep.seconds_train + rep.seconds_encode;
    r->t_fqi += rep.seconds_fqi;
    r->t_eval += t3 - t2;
    r->ep_x[r->n_eval] = (double)episode;
    r->ep_y[r->n_eval++] = ev.mean_reward;
    int mark = dfq_report_mark_kind(dfq_rundir_curve_candidate(&rep));
    if (mark >= 0)
        r->marks[r->n_marks++] = (dfq_plot_mark){(double)episode, mark};
    char row[256];
    dfq_rundir_curve_row(row, sizeof row, episode, &ev, &rep);
    if (replaying && strcmp(row, r->stored[episode - 1])) {
        fprintf(stderr, PROGRAM ": cannot resume %s exactly: episode %ld computed again gives '%s', "
                                "its curve.csv holds '%s' (another build, processor or --threads?)\n",
                o->out, episode, row, r->stored[episode - 1]);
        return 1;
    }
    if ((size_t)episode == r->n_stored)
        r->t_replayed = t3;
    if (!replaying) {
        fprintf(r->curve, "%s,%.3f", row, r->stored_seconds + t3 - r->t_replayed);
        if (r->curve_marked)
            fprintf(r->curve, ",%d", dfq_rundir_curve_candidate(&rep));
        if (r->curve_refit)
            fprintf(r->curve, ",%d", rep.refitted);
        fputc('\n', r->curve);
        fflush(r->curve);
    }
    double elapsed = t3 - r->t_start;
    printf("episode %4ld: %2d steps | eval %6.2f (%2d/%d successes, %2d optimal) | gen %d, %zu obs, "
           "FQI %zu it%s%s | %.0f s, eta %.0f s%s\n",
           episode, act.steps, ev.mean_reward, ev.successes, r->task->num_eval_starts, ev.optimal, rep.generation, rep.observations,
           rep.fqi.iterations, rep.transferred ? " (transferred)" : "", rep.refitted ? " (refitted)" : "", elapsed,
           elapsed / (double)episode * (double)(o->episodes - episode),
           replaying ? " (replayed, as stored)" : "");
    fflush(stdout);
    *stop = !isnan(o->stop_at) && ev.mean_reward >= o->stop_at;
    return 0;
}

/* summary.txt (and stdout): scores, how the run ended, where the time went. */
static void write_summary(const experiment *r, dfq_run_end end)
{
    char path[4096], hint[4200];
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double total = dfq_train_clock() - r->t_start;
    snprintf(hint, sizeof hint, "; " PROGRAM " --resume %s continues it", r->o.out);
    dfq_rundir_join(path, sizeof path, r->o.out, "summary.txt");
    FILE *s = fopen(path, "w");
    if (!s)
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
    for (FILE *f = end == DFQ_RUN_RUNNING ? s : stdout; f; f = (f == stdout ? s : NULL)) {
        double tail = 0;
        size_t nt = r->n_eval < 50 ? r->n_eval : 50;
        for (size_t k = r->n_eval - nt; k < r->n_eval; k++)
            tail += r->ep_y[k] / (double)nt;
        dfq_rundir_print_scores(f, r->ep_x, r->ep_y, r->n_eval,
                                task_kinds[r->o.task].maze ? sensors[r->o.sensor].threshold : NAN);
        fprintf(f, ", mean of the last %zu evaluations %.2f\n", nt, nt ? tail : NAN);
        fprintf(f, "generations %d, observations %zu, transitions %zu\n",
                dfq_loop_generation(r->loop), dfq_loop_observations(r->loop),
                dfq_loop_transitions(r->loop));
        size_t tried;
        if (dfq_loop_trial_running(r->loop, &tried))
            fprintf(f, "generation %d still on trial (%zu of %zu episodes): it is the run's last policy\n",
                    dfq_loop_generation(r->loop), tried, r->cfg.trial_episodes);
        fprintf(f, "time %.1f s: autoencoders %.1f s, FQI %.1f s, evaluation %.1f s, acting %.1f s; "
                   "peak memory %.0f MB\n",
                total, r->t_train, r->t_fqi, r->t_eval, r->t_act, (double)ru.ru_maxrss / 1024.0);
        fprintf(f, "acting: %ld images through the encoder and Q-function one at a time, %.0f images/s\n",
                r->acted, r->t_policy > 0 ? (double)r->acted / r->t_policy : 0.0);
        dfq_rundir_print_status(f, end, r->n_eval, r->o.episodes, hint);
        if (f == stdout)
            printf("run folder: %s\n", r->o.out);
    }
    if (s && fclose(s) != 0)
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
}

/* --encoders-from RUN: RUN's options (RUN/options.txt, read as this run's) must be of this
 * run's task, sensor, topology and seed (the images, the feature spaces and every random
 * stream the same); then its feature spaces (dfq_replay_open). 0, or 1 or 2 with the message
 * printed. */
static int open_encoders_run(experiment *r)
{
    static const char *const same[] = {"task", "sensor", "topology", "seed", NULL};
    char path[4096];
    snprintf(path, sizeof path, "%s/options.txt", r->o.encoders_from);
    char *args[] = {PROGRAM, "--config", path, NULL};
    dfq_opt_group groups[OPTION_GROUPS], own[OPTION_GROUPS];
    dfq_opts its = {0}, mine = {.groups = own, .ngroups = option_groups(r, 1, 1, own)};
    experiment *run = dfq_calloc(1, sizeof *run);
    int rc = 1;
    if (run)
        rc = dfq_replay_check_options(PROGRAM, r->o.encoders_from, path, parse_arguments(run, &its, groups, 3, args),
                                      &mine, &its, same);
    else
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(DFQ_ERR_NOMEM));
    dfq_opts_free(&its);
    dfq_free(run);
    return rc ? rc : dfq_replay_open(&r->replay, PROGRAM, r->o.encoders_from, dfq_loop_autoencoder(r->loop));
}

/* The sensor, the run folder (new, or the one to resume), the loop, the policy and the random
 * streams. */
static int start_run(experiment *r)
{
    options *o = &r->o;
    char path[4096];
    int rc = create_sensor(r);
    if (rc)
        return rc;
    if (!task_kinds[o->task].maze) {
        dfq_report_states_init(&r->states, r->task->state_dim, r->task->state_names);
        r->recording = dfq_report_states_sensor(&r->states, &r->sensor);
    }
    configure(r);
    if ((rc = dfq_autoencoder_topology_check(PROGRAM, r->cfg.topology, NULL)))
        return rc;
    rc = dfq_loop_create(&r->loop, &r->cfg);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID ? 2 : 1;
    }
    size_t pixels = (size_t)r->sensor.width * (size_t)r->sensor.height;
    if (dfq_net_inputs(dfq_loop_autoencoder(r->loop)) != r->cfg.frames * pixels) {
        fprintf(stderr, PROGRAM ": the topology takes %zu inputs, the %s sensor gives %dx%d = %zu pixels%s\n",
                dfq_net_inputs(dfq_loop_autoencoder(r->loop)), sensors[o->sensor].name, r->sensor.width,
                r->sensor.height, pixels, r->cfg.frames == 2 ? " (--frames 2: the topology takes twice that)" : "");
        return 2;
    }
    if (o->encoders_from && (rc = open_encoders_run(r)))
        return rc;
    if (!o->resume) {
        int refused = dfq_rundir_create(PROGRAM, o->out, NULL);
        if (refused || (refused = write_options(r)))
            return refused;
        dfq_rundir_join(path, sizeof path, o->out, "models");
        if (mkdir(path, 0755) != 0)
            return dfq_rundir_fail(PROGRAM, "cannot create", path, dfq_error_from_errno(errno));
    }
    rc = dfq_policy_create(&r->policy, dfq_loop_encoder(r->loop), NULL, r->cfg.actions, (int)o->threads);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    r->ep_x = dfq_alloc((size_t)o->episodes * sizeof *r->ep_x);
    r->ep_y = dfq_alloc((size_t)o->episodes * sizeof *r->ep_y);
    r->marks = dfq_alloc((size_t)o->episodes * sizeof *r->marks);
    if (!r->ep_x || !r->ep_y || !r->marks) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    if ((rc = open_curve(r)))
        return rc;
    if (r->cam && !dfq_rundir_join(path, sizeof path, o->out, "observations.png") &&
        (rc = dfq_camsim_examples(r->cam, (uint64_t)o->seed + 99, path)))
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
    /* the random streams: 1 starts, 2 image noise, 3 exploration, 4 evaluation */
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)o->seed);
    r->start_rng = dfq_rng_split(&base, 1);
    r->noise_rng = dfq_rng_split(&base, 2);
    r->act_rng = dfq_rng_split(&base, 3);
    r->eval_rng = dfq_rng_split(&base, 4);
    r->t_start = r->t_replayed = dfq_train_clock();
    write_summary(r, DFQ_RUN_RUNNING);
    return 0;
}

/* The run's first line on stdout: what it does. */
static void print_banner(const experiment *r)
{
    const options *o = &r->o;
    const dfq_loop_config *cfg = &r->cfg;
    const char *approximator = cfg->approximator == DFQ_APPROX_GRID        ? "grid"
                               : cfg->approximator == DFQ_APPROX_IRREGULAR ? "irregular"
                                                                           : "kernel";
    if (r->cam) {
        const dfq_optics_config *op = &r->optics;
        printf("%s: %ld episodes, %dx%d images of a %dx%d screen (%d px/m); barrel %.2f, %d sample%s/px, "
               "vignetting %.2f, gradient %.2f at %.0f deg, noise %.3f; %s starts, %s approximator, seed %ld "
               "-> %s\n",
               PROGRAM, o->episodes, op->out_width, op->out_height, r->layout.width, r->layout.height,
               r->layout.ppm, op->barrel, op->samples, op->samples == 1 ? "" : "s", op->vignetting, op->gradient,
               op->angle, op->noise_sigma, o->centre_starts ? "cell-centre" : "random", approximator, o->seed,
               o->out);
        printf("topology %s\n", cfg->topology);
    } else
        printf("%s: %ld episodes, noise %.2f, %s starts, %s approximator (%zu cells/dim), seed %ld -> %s\n",
               PROGRAM, o->episodes, o->noise, o->centre_starts ? "cell-centre" : "random", approximator,
               cfg->grid_cells, o->seed, o->out);
    if (o->encoders_from)
        dfq_replay_print_banner(stdout, &r->replay, o->encoders_from);
    if (r->n_stored)
        printf("resuming %s: its %zu episodes are computed again and checked against its curve.csv\n",
               o->out, r->n_stored);
}

static void finish_run(experiment *r)
{
    if (r->curve)
        fclose(r->curve);
    for (size_t k = 0; r->stored && k < r->n_stored; k++)
        dfq_free(r->stored[k]);
    dfq_free(r->stored);
    dfq_free(r->ep_x);
    dfq_free(r->ep_y);
    dfq_free(r->marks);
    dfq_policy_destroy(r->policy);
    dfq_replay_free(&r->replay);
    dfq_loop_destroy(r->loop);
    dfq_camsim_destroy(r->cam);
    dfq_report_states_free(&r->states);
    dfq_opts_free(&r->parsed); /* last: a --config file's strings */
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    experiment r;
    memset(&r, 0, sizeof r);
    int rc = parse(&r, argc, argv);
    if (rc) {
        dfq_opts_free(&r.parsed);
        return rc < 0 ? 0 : rc;
    }
    rc = start_run(&r);
    if (rc) {
        finish_run(&r);
        return rc;
    }
    const options *o = &r.o;
    dfq_cli_catch_interrupts(&interrupted);
    print_banner(&r);
    int stop = 0;
    for (long episode = 1; episode <= o->episodes && !rc && !interrupted && !stop; episode++)
        rc = one_episode(&r, episode, &stop);
    if (interrupted && r.n_eval < r.n_stored) {
        printf(PROGRAM ": interrupted while replaying: %s is as it was\n", o->out);
        write_summary(&r, DFQ_RUN_INTERRUPTED);
        finish_run(&r);
        return 1;
    }
    int prc = write_pictures(&r);
    if (prc)
        fprintf(stderr, PROGRAM ": pictures in %s: %s\n", o->out, dfq_strerror(prc));
    dfq_run_end end = rc ? DFQ_RUN_FAILED
                      : stop ? DFQ_RUN_STOPPED
                      : (long)r.n_eval == o->episodes ? DFQ_RUN_COMPLETE
                                                      : DFQ_RUN_INTERRUPTED;
    write_summary(&r, end);
    finish_run(&r);
    return rc ? 1 : 0;
}
