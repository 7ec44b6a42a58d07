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
 * CSV data; the camera also observations, eight of its images), summary.txt (its last line
 * says whether the run is complete) and options.txt, from which --resume continues an
 * incomplete run by replaying its episodes from the seed. The daemons run the same loop over
 * LCM (tools/dfq-run, tools/dfq-camera-run); this tool is the reproducible reference. */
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
#include "dfq_camsim.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_plot.h"
#include "dfq_report.h"
#include "dfq_rundir.h"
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
    long finetune_epochs;  /* < 0: the library's */
    double finetune_delta_max; /* <= 0: the library's */
    double noise;          /* NaN: the camera emulation's own */
    double threshold;      /* summary.txt: "first >= threshold at episode E" */
} sensor_defaults;

static const sensor_defaults sensors[] = {
    [SENSOR_RENDER] = {"render", 1000, DFQ_APPROX_GRID, "lange2010", -1, 0, 0.1, -5.6},
    [SENSOR_CAMERA] = {"camera", 635, DFQ_APPROX_IRREGULAR, DFQ_CAMSIM_TOPOLOGY, 300, 50, NAN, -6.13},
};

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --out DIR [options]\n"
            "The DFQ grid-world experiment (paper sections IV-C and VI) in one process.\n"
            "Defaults given as R / C are those of --sensor render / --sensor camera.\n\n"
            "  --out DIR              run folder to write (created; refused if it holds anything)\n"
            "  --resume DIR           continue the run in DIR with its own options (DIR/options.txt)\n"
            "                         up to its --episodes or a larger --episodes N (the only\n"
            "                         option it takes): its episodes are computed again from the\n"
            "                         seed, checked against its curve.csv, then the run goes on\n"
            "  --task maze            the task (default maze: the paper's grid world)\n"
            "  --sensor render|camera the images: the reference renderer, 30 x 30 with noise\n"
            "                         (default), or the labyrinth screen's picture through the\n"
            "                         screen-filming emulation (the camera experiment, section VI)\n"
            "  --episodes N           training episodes (default 1000 / 635)\n"
            "  --noise SIGMA          image noise, training and evaluation (default 0.1 / the\n"
            "                         emulation's 0.05; --plain: 0)\n"
            "  --starts random|centres  episode starts: uniform in the free cells (default) or\n"
            "                         the 30 cell centres in turn (the noise-free proof of concept)\n"
            "  --epsilon E            exploration (default 0.2)\n"
            "  --approximator A       grid, irregular, kernel (default grid / irregular)\n"
            "  --grid N               cells per feature dimension (default 20)\n"
            "  --centres K            irregular grid: k-means centres (default 400)\n"
            "  --gamma G              discount (default 0.95)\n"
            "  --unhit zero|nearest   what a (cell, action) without data holds: Q_0 = 0, the\n"
            "                         paper's optimistic start (the noise-free proof of concept),\n"
            "                         or the nearest cell's value (default: noisy images)\n"
            "  --first-training N     observations before the first autoencoder (default 100)\n"
            "  --no-transfer          FQI from Q = 0 after a new encoder (default: transfer Q)\n"
            "  --warm-start           train each new autoencoder from the previous weights\n"
            "  --always-replace       use every new autoencoder, even one that reconstructs the\n"
            "                         observations worse than the current one\n"
            "  --topology T           autoencoder (default lange2010 / the 80x60 topology below)\n"
            "  --print-topology       print the sensor's default topology and exit\n"
            "  --pretrain-epochs N    per layer pair (default 100)\n"
            "  --pretrain-epochs-local N  instead, for the receptive-field pairs (default 30;\n"
            "                         -1: --pretrain-epochs)\n"
            "  --finetune-epochs N    (default 800 / 300)\n"
            "  --finetune-delta-max D largest RProp step in fine-tuning (default 0.001 / 50,\n"
            "                         RProp's own: the camera figures were measured with it)\n"
            "  --candidates N         autoencoders per generation from different initial\n"
            "                         weights, the best reconstruction kept (default 1)\n"
            "  --threads N            (default 0: one per processor)\n"
            "  --seed S               everything random in the run (default 1)\n"
            "  --stop-at R            stop once the evaluation reaches R (e.g. -5.1)\n"
            "  -h, --help             this text\n"
            "Options of --sensor camera:\n"
            "  --screen WxH           the labyrinth server's picture (default 320x240, 40 px/m)\n"
            "  --size WxH             camera images (default 80x60)\n"
            "  --plain                no emulation: an ideal camera (area average, no noise)\n"
            "  --barrel K             barrel distortion (emulation default 0.08; 0: off)\n"
            "  --samples S            points per pixel and axis (emulation 1: aliasing; 4: smooth)\n"
            "  --vignetting V         (emulation 0.3; 0: off)\n"
            "  --gradient G           uneven lighting (emulation 0.15; 0: off)\n"
            "  --angle DEG            direction of the lighting gradient (default 30)\n"
            "Camera topology: " DFQ_CAMSIM_TOPOLOGY "\n"
            "Ctrl-C ends the run after the current episode; the run folder is still written, its\n"
            "summary.txt says the run is incomplete, and --resume DIR continues it.\n");
}

typedef struct options {
    const char *out;
    int resume; /* continue the run in `out` (--resume) */
    sensor_kind sensor;
    long episodes, seed, threads, first_training, grid, centres, candidates;
    double noise, epsilon, gamma, stop_at;
    int centre_starts, transfer, warm_start, always_replace, approximator, unhit;
    const char *topology;
    long pretrain_epochs, pretrain_local, finetune_epochs;
    double finetune_delta_max;
    /* --sensor camera: the screen, the images and the emulation (NaN, -1: its own) */
    long screen_w, screen_h, width, height, samples;
    double barrel, vignetting, gradient, angle;
    int plain;
    const char *camera_option; /* the first of them given (refused with another sensor) */
} options;

static int parse_size(const char *v, long *w, long *h)
{
    char *end;
    errno = 0;
    long a = strtol(v, &end, 10);
    if (errno || end == v || *end != 'x')
        return -1;
    const char *p = end + 1;
    long b = strtol(p, &end, 10);
    if (errno || end == p || *end || a < 1 || b < 1 || a > DFQ_SCREEN_MAX_SIDE || b > DFQ_SCREEN_MAX_SIDE)
        return -1;
    *w = a;
    *h = b;
    return 0;
}

/* --sensor S anywhere in argv (the defaults of the other options depend on it): 0, or 2 for a
 * sensor it does not know. */
static int find_sensor(int argc, char **argv, sensor_kind *sensor)
{
    *sensor = SENSOR_RENDER;
    for (int i = 1; i + 1 < argc; i++)
        if (!strcmp(argv[i], "--sensor")) {
            if (!strcmp(argv[i + 1], "render"))
                *sensor = SENSOR_RENDER;
            else if (!strcmp(argv[i + 1], "camera"))
                *sensor = SENSOR_CAMERA;
            else
                return dfq_cli_bad(PROGRAM, argv[i], argv[i + 1]);
        }
    return 0;
}

/* The defaults of the sensor's experiment. */
static void default_options(options *o, sensor_kind sensor)
{
    dfq_autoencoder_config ad; /* the library's training defaults */
    dfq_autoencoder_config_default(&ad);
    const sensor_defaults *d = &sensors[sensor];
    *o = (options){.sensor = sensor, .episodes = d->episodes, .seed = 1, .threads = 0, .first_training = 100,
                   .grid = 20, .candidates = 1, .centres = 400, .noise = d->noise, .epsilon = 0.2, .gamma = 0.95,
                   .stop_at = NAN, .transfer = 1, .approximator = d->approximator, .unhit = DFQ_UNHIT_NEAREST,
                   .topology = d->topology, .pretrain_epochs = ad.pretrain_epochs,
                   .pretrain_local = ad.pretrain_epochs_local,
                   .finetune_epochs = d->finetune_epochs >= 0 ? d->finetune_epochs : ad.finetune_epochs,
                   .finetune_delta_max = d->finetune_delta_max > 0 ? d->finetune_delta_max
                                                                   : ad.finetune_rprop.delta_max,
                   .screen_w = 320, .screen_h = 240, .width = 80, .height = 60, .samples = -1, .barrel = NAN,
                   .vignetting = NAN, .gradient = NAN, .angle = NAN};
}

/* The options of --sensor camera: 1 if `a` is one (its value parsed, *bad set), else 0. */
static int parse_camera_option(options *o, const char *a, const char *v, int *bad)
{
    if (!strcmp(a, "--samples"))
        *bad = dfq_cli_long(v, 1, DFQ_OPTICS_MAX_SAMPLES, &o->samples);
    else if (!strcmp(a, "--screen"))
        *bad = parse_size(v, &o->screen_w, &o->screen_h);
    else if (!strcmp(a, "--size"))
        *bad = parse_size(v, &o->width, &o->height);
    else if (!strcmp(a, "--barrel"))
        *bad = dfq_cli_double(v, 0, 1, &o->barrel);
    else if (!strcmp(a, "--vignetting"))
        *bad = dfq_cli_double(v, 0, 1, &o->vignetting);
    else if (!strcmp(a, "--gradient"))
        *bad = dfq_cli_double(v, 0, 1, &o->gradient);
    else if (!strcmp(a, "--angle"))
        *bad = dfq_cli_double(v, -360, 360, &o->angle);
    else
        return 0;
    if (!o->camera_option)
        o->camera_option = a;
    return 1;
}

static int parse(int argc, char **argv, options *o)
{
    sensor_kind sensor;
    int rc = find_sensor(argc, argv, &sensor);
    if (rc)
        return rc;
    default_options(o, sensor);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--print-topology")) {
            printf("%s\n", sensors[sensor].topology);
            exit(0);
        } else if (!strcmp(a, "--no-transfer")) {
            o->transfer = 0;
            continue;
        } else if (!strcmp(a, "--warm-start")) {
            o->warm_start = 1;
            continue;
        } else if (!strcmp(a, "--always-replace")) {
            o->always_replace = 1;
            continue;
        } else if (!strcmp(a, "--plain")) {
            o->plain = 1;
            o->camera_option = o->camera_option ? o->camera_option : a;
            continue;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        int bad = 0;
        if (!strcmp(a, "--out"))
            o->out = v;
        else if (!strcmp(a, "--resume")) {
            o->out = v;
            o->resume = 1;
        } else if (!strcmp(a, "--sensor"))
            ; /* find_sensor */
        else if (!strcmp(a, "--task"))
            bad = strcmp(v, "maze") != 0;
        else if (!strcmp(a, "--topology"))
            o->topology = v;
        else if (!strcmp(a, "--episodes"))
            bad = dfq_cli_long(v, 1, 10000000, &o->episodes);
        else if (!strcmp(a, "--seed"))
            bad = dfq_cli_long(v, 0, 2147483647L, &o->seed);
        else if (!strcmp(a, "--threads"))
            bad = dfq_cli_long(v, 0, 256, &o->threads);
        else if (!strcmp(a, "--first-training"))
            bad = dfq_cli_long(v, 1, 100000000, &o->first_training);
        else if (!strcmp(a, "--grid"))
            bad = dfq_cli_long(v, 1, 4096, &o->grid);
        else if (!strcmp(a, "--centres"))
            bad = dfq_cli_long(v, 1, 1000000, &o->centres);
        else if (!strcmp(a, "--pretrain-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->pretrain_epochs);
        else if (!strcmp(a, "--finetune-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->finetune_epochs);
        else if (!strcmp(a, "--finetune-delta-max"))
            bad = dfq_cli_double(v, 1e-6, 1000, &o->finetune_delta_max);
        else if (!strcmp(a, "--pretrain-epochs-local"))
            bad = dfq_cli_long(v, -1, 100000000, &o->pretrain_local);
        else if (!strcmp(a, "--candidates"))
            bad = dfq_cli_long(v, 1, 64, &o->candidates);
        else if (!strcmp(a, "--noise"))
            bad = dfq_cli_double(v, 0, sensor == SENSOR_CAMERA ? 1 : 10, &o->noise);
        else if (!strcmp(a, "--unhit"))
            bad = (o->unhit = dfq_approx_unhit_parse(v)) < 0;
        else if (!strcmp(a, "--epsilon"))
            bad = dfq_cli_double(v, 0, 1, &o->epsilon);
        else if (!strcmp(a, "--gamma"))
            bad = dfq_cli_double(v, 0, 1, &o->gamma);
        else if (!strcmp(a, "--stop-at"))
            bad = dfq_cli_double(v, -100, 0, &o->stop_at);
        else if (!strcmp(a, "--starts")) {
            if (!strcmp(v, "random"))
                o->centre_starts = 0;
            else if (!strcmp(v, "centres"))
                o->centre_starts = 1;
            else
                bad = 1;
        } else if (!strcmp(a, "--approximator")) {
            if (!strcmp(v, "grid"))
                o->approximator = DFQ_APPROX_GRID;
            else if (!strcmp(v, "irregular"))
                o->approximator = DFQ_APPROX_IRREGULAR;
            else if (!strcmp(v, "kernel"))
                o->approximator = DFQ_APPROX_KERNEL;
            else
                bad = 1;
        } else if (!parse_camera_option(o, a, v, &bad)) {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (o->camera_option && o->sensor != SENSOR_CAMERA) {
        fprintf(stderr, PROGRAM ": %s is an option of --sensor camera (try --help)\n", o->camera_option);
        return 2;
    }
    if (!o->out) {
        fprintf(stderr, PROGRAM ": --out DIR is required (try --help)\n");
        return 2;
    }
    return 0;
}

static int join(char *buf, size_t size, const char *dir, const char *name)
{
    int n = snprintf(buf, size, "%s/%s", dir, name);
    return n > 0 && (size_t)n < size ? 0 : -1;
}

/* The state of one run of the tool: its options, the task and its sensor, the DFQ loop and
 * the random streams, the curve so far and where the time went. */
typedef struct experiment {
    options o;
    const dfq_task *task;
    dfq_sensor sensor;
    dfq_camsim *cam; /* --sensor camera */
    dfq_screen_layout layout;
    dfq_loop_config cfg;
    dfq_loop *loop;
    dfq_policy *policy;
    dfq_rng start_rng, noise_rng, act_rng, eval_rng;
    FILE *curve;
    char **stored;   /* --resume: the rows of curve.csv without their seconds, replayed first */
    size_t n_stored;
    double stored_seconds; /* the seconds column of the last stored row */
    double *ep_x, *ep_y;
    size_t n_eval;
    long acted; /* images through the policy while acting */
    double t_start, t_replayed, t_train, t_fqi, t_eval, t_act, t_policy;
} experiment;

static int autoencoder_progress(void *user, const dfq_train_progress *p)
{
    (void)user;
    if (p->epoch == p->epochs && p->stage == p->stages)
        printf("    autoencoder: %s done, error %.3f per image, %.1f s\n", p->stage_name, p->error,
               p->elapsed);
    return interrupted;
}

/* The sensor of the options: the reference renderer, or the simulated camera (the screen's
 * layout and the emulation's optics, each option given overriding the emulation's default).
 * 0, or 2 (message printed) for options the camera refuses. */
static int create_sensor(experiment *r)
{
    const options *o = &r->o;
    r->task = dfq_task_maze();
    if (o->sensor == SENSOR_RENDER) {
        r->sensor = dfq_task_maze_sensor(o->noise);
        return 0;
    }
    dfq_optics_config optics;
    if (dfq_screen_layout_default(&r->layout, (int)o->screen_w, (int)o->screen_h)) {
        fprintf(stderr, PROGRAM ": --screen must be at least 6x6\n");
        return 2;
    }
    if (o->plain)
        dfq_optics_config_plain(&optics, r->layout.width, r->layout.height, (int)o->width, (int)o->height);
    else
        dfq_optics_config_emulate(&optics, r->layout.width, r->layout.height, (int)o->width, (int)o->height);
    if (!isnan(o->barrel))
        optics.barrel = o->barrel;
    if (o->samples > 0)
        optics.samples = (int)o->samples;
    if (!isnan(o->vignetting))
        optics.vignetting = o->vignetting;
    if (!isnan(o->gradient))
        optics.gradient = o->gradient;
    if (!isnan(o->angle))
        optics.angle = o->angle;
    if (!isnan(o->noise))
        optics.noise_sigma = o->noise;
    int rc = dfq_camsim_create(&r->cam, &r->layout, &optics);
    if (rc) {
        fprintf(stderr, PROGRAM ": camera emulation: %s\n", dfq_strerror(rc));
        return 2;
    }
    r->sensor = dfq_camsim_sensor(r->cam);
    return 0;
}

/* The run's pictures: its learning curve, the feature space of its encoder on the sensor's
 * images of every free position, and its state-value function over the codes it learnt on. */
static int write_pictures(const experiment *r)
{
    const options *o = &r->o;
    char path[4096], csv[4096], title[128];
    int rc = DFQ_OK;
    dfq_plot_run run = {r->ep_x, r->ep_y, r->n_eval};
    if (o->sensor == SENSOR_CAMERA)
        snprintf(title, sizeof title, "DFQ on %ldx%ld camera images, seed %ld", o->width, o->height, o->seed);
    else
        snprintf(title, sizeof title, "DFQ, sigma %.2f, seed %ld", o->noise, o->seed);
    dfq_plot_opts curve = {.title = title, .xlabel = "episode", .ylabel = "average reward (greedy, 30 starts)"};
    if (r->n_eval && !join(path, sizeof path, o->out, "learning_curve.png"))
        rc = dfq_plot_learning_curve(path, &run, 1, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, "optimal -5.1", &curve);
    snprintf(title, sizeof title, "feature space, generation %d", dfq_loop_generation(r->loop));
    if (!rc && !join(path, sizeof path, o->out, "feature_space.png") &&
        !join(csv, sizeof csv, o->out, "feature_space.csv"))
        rc = r->cam ? dfq_camsim_feature_space(r->cam, r->policy, (uint64_t)o->seed + 77, title, csv, path)
                    : dfq_report_feature_space(r->policy, o->noise, (uint64_t)o->seed + 77, title, csv, path);
    const dfq_approx *q = dfq_loop_qfunction(r->loop);
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(r->loop, &encoded);
    if (!rc && q && encoded && dfq_approx_dim(q) == 2) {
        float lo[2], hi[2];
        dfq_camsim_code_box(codes, encoded, lo, hi);
        snprintf(title, sizeof title, "state value, generation %d", dfq_loop_generation(r->loop));
        if (!join(path, sizeof path, o->out, "value_function.png") &&
            !join(csv, sizeof csv, o->out, "value_function.csv"))
            rc = dfq_report_value_function(q, lo, hi, 100, title, csv, path);
    }
    return rc;
}

/* --resume DIR [--episodes N]: the arguments of the run in DIR (DIR/options.txt, one a line)
 * followed by --out DIR and the new --episodes, into a new argv for parse(). 0, 1 (the file
 * cannot be read) or 2 (another option beside --resume). */
static int resume_arguments(int argc, char **argv, int *argc_out, char ***argv_out)
{
    const char *dir = NULL, *episodes = NULL;
    int resuming = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h"))
            return 0;
        resuming |= !strcmp(argv[i], "--resume");
    }
    for (int i = 1; resuming && i < argc; i++) {
        const char **slot = !strcmp(argv[i], "--resume") ? &dir
                            : !strcmp(argv[i], "--episodes") ? &episodes : NULL;
        if (!slot || *slot || i + 1 == argc) {
            fprintf(stderr, PROGRAM ": --resume DIR takes only --episodes N; the run's other options "
                                    "are in DIR/options.txt (try --help)\n");
            return 2;
        }
        *slot = argv[++i];
    }
    if (!dir)
        return 0;
    char path[4096];
    if (join(path, sizeof path, dir, "options.txt"))
        return dfq_cli_bad(PROGRAM, "--resume", dir);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, PROGRAM ": cannot resume %s: %s: %s\n", dir, path, strerror(errno));
        return 2; /* no run to resume there: the command named the wrong folder */
    }
    enum { MAX_ARGS = 256 };
    static char text[65536];
    static char *args[MAX_ARGS + 6];
    size_t used = 0;
    int n = 0;
    args[n++] = argv[0];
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
    args[n++] = "--out";
    args[n++] = (char *)dir;
    args[n++] = "--resume";
    args[n++] = (char *)dir;
    if (episodes) {
        args[n++] = "--episodes";
        args[n++] = (char *)episodes;
    }
    *argc_out = n;
    *argv_out = args;
    return 0;
}

/* DIR/options.txt: the run's arguments but --out, one a line, for --resume. */
static int write_options(const char *dir, int argc, char **argv)
{
    char path[4096];
    join(path, sizeof path, dir, "options.txt");
    FILE *f = fopen(path, "w");
    if (!f)
        return dfq_rundir_fail(PROGRAM, "cannot write", path, dfq_error_from_errno(errno));
    fprintf(f, "# the options of this run, one argument a line (" PROGRAM " --resume reads them)\n");
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--out")) {
            i++;
            continue;
        }
        fprintf(f, "%s\n", argv[i]);
    }
    if (fclose(f) != 0)
        return dfq_rundir_fail(PROGRAM, "cannot write", path, dfq_error_from_errno(errno));
    return 0;
}

/* --resume: reads the whole rows of DIR/curve.csv (a row cut by a kill is dropped from the
 * file) for the replay and opens it for appending. A new run: creates it with its header. */
static int open_curve(experiment *r)
{
    char path[4096];
    join(path, sizeof path, r->o.out, "curve.csv");
    if (!r->o.resume) {
        if (!(r->curve = fopen(path, "w")))
            return dfq_rundir_fail(PROGRAM, "cannot write", path, dfq_error_from_errno(errno));
        fputs(DFQ_RUNDIR_CURVE_HEADER, r->curve);
        return 0;
    }
    FILE *f = fopen(path, "r");
    if (!f)
        return dfq_rundir_fail(PROGRAM, "cannot resume from", path, dfq_error_from_errno(errno));
    r->stored = dfq_calloc((size_t)r->o.episodes + 1, sizeof *r->stored);
    char line[512];
    long whole = 0;
    int header = 1, rc = r->stored ? 0 : dfq_rundir_fail(PROGRAM, "cannot read", path, DFQ_ERR_NOMEM);
    while (!rc && fgets(line, sizeof line, f)) {
        size_t len = strlen(line);
        char *seconds = strrchr(line, ',');
        if (!len || line[len - 1] != '\n' || !seconds)
            break; /* the row a kill cut */
        whole = ftell(f);
        if (header) {
            header = 0;
            continue;
        }
        if (r->n_stored == (size_t)r->o.episodes) {
            r->n_stored++; /* one more than asked for: refused below */
            break;
        }
        *seconds = '\0';
        r->stored_seconds = atof(seconds + 1);
        size_t n = strlen(line) + 1;
        if (!(r->stored[r->n_stored] = dfq_alloc(n)))
            rc = dfq_rundir_fail(PROGRAM, "cannot read", path, DFQ_ERR_NOMEM);
        else
            memcpy(r->stored[r->n_stored++], line, n);
    }
    fclose(f);
    if (!rc && r->n_stored >= (size_t)r->o.episodes) {
        fprintf(stderr, PROGRAM ": %s already holds %ld episodes or more; give --episodes N beyond "
                                "them to continue it\n", r->o.out, r->o.episodes);
        rc = 2;
    }
    if (!rc && (header || truncate(path, whole) != 0 || !(r->curve = fopen(path, "a"))))
        rc = dfq_rundir_fail(PROGRAM, "cannot resume from", path,
                             header ? DFQ_ERR_EMPTY : dfq_error_from_errno(errno));
    if (!rc && r->n_stored == 0)
        printf(PROGRAM ": %s holds no episode yet: the run starts again\n", r->o.out);
    return rc;
}

/* The loop's configuration from the options. */
static void configure(experiment *r)
{
    const options *o = &r->o;
    dfq_loop_config *cfg = &r->cfg;
    dfq_loop_config_default(cfg);
    snprintf(cfg->topology, sizeof cfg->topology, "%s", o->topology);
    cfg->first_training = (size_t)o->first_training;
    cfg->warm_start = o->warm_start;
    cfg->keep_better = !o->always_replace;
    cfg->candidates = (size_t)o->candidates;
    cfg->autoencoder.pretrain_epochs = o->pretrain_epochs;
    cfg->autoencoder.pretrain_epochs_local = o->pretrain_local;
    cfg->autoencoder.finetune_epochs = o->finetune_epochs;
    dfq_rprop_config_bound(&cfg->autoencoder.finetune_rprop, (float)o->finetune_delta_max);
    cfg->autoencoder.threads = (int)o->threads;
    cfg->autoencoder.progress = autoencoder_progress;
    cfg->approximator = o->approximator;
    cfg->grid_cells = (size_t)o->grid;
    cfg->irregular_centres = (size_t)o->centres;
    cfg->fqi.gamma = o->gamma;
    cfg->transfer = o->transfer;
    cfg->unhit = (dfq_approx_unhit)o->unhit;
    cfg->seed = (uint64_t)o->seed;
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
    int rc = dfq_act_episode(r->loop, r->policy, r->task, &r->sensor, &s0, o->epsilon, &r->noise_rng,
                             &r->act_rng, &act);
    double t1 = dfq_train_clock();
    dfq_loop_report rep;
    if (!rc && dfq_loop_training_due(r->loop))
        printf("  episode %ld: training autoencoder generation %d on %zu observations\n", episode,
               dfq_loop_generation(r->loop) + 1, dfq_loop_observations(r->loop));
    if (!rc)
        rc = dfq_loop_update(r->loop, &rep);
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
    if (!rc && rep.trained && o->candidates > 1)
        printf("    kept candidate %d of %ld: error %.3f per image\n", rep.candidate + 1, o->candidates,
               rep.autoencoder.final_error);
    if (!rc && rep.kept_previous)
        printf("    kept generation %d: the candidate's error %.3f is not below its %.3f\n",
               rep.generation, rep.autoencoder.final_error, rep.previous_error);
    dfq_eval_result ev;
    if (!rc)
        rc = dfq_eval_run(r->task, &r->sensor, r->policy, &r->eval_rng, &ev);
    if (rc) {
        fprintf(stderr, PROGRAM ": episode %ld: %s\n", episode, dfq_strerror(rc));
        return 1;
    }
    if (rep.trained && !rep.kept_previous && !replaying &&
        dfq_rundir_save_generation(PROGRAM, o->out, r->loop, rep.generation))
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
        fprintf(r->curve, "%s,%.3f\n", row, r->stored_seconds + t3 - r->t_replayed);
        fflush(r->curve);
    }
    double elapsed = t3 - r->t_start;
    printf("episode %4ld: %2d steps | eval %6.2f (%2d/30 reach, %2d optimal) | gen %d, %zu obs, "
           "FQI %zu it%s | %.0f s, eta %.0f s%s\n",
           episode, act.steps, ev.mean_reward, ev.successes, ev.optimal, rep.generation, rep.observations,
           rep.fqi.iterations, rep.transferred ? " (transferred)" : "", elapsed,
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
    join(path, sizeof path, r->o.out, "summary.txt");
    FILE *s = fopen(path, "w");
    if (!s)
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
    for (FILE *f = end == DFQ_RUN_RUNNING ? s : stdout; f; f = (f == stdout ? s : NULL)) {
        double tail = 0;
        size_t nt = r->n_eval < 50 ? r->n_eval : 50;
        for (size_t k = r->n_eval - nt; k < r->n_eval; k++)
            tail += r->ep_y[k] / (double)nt;
        dfq_rundir_print_scores(f, r->ep_x, r->ep_y, r->n_eval, sensors[r->o.sensor].threshold);
        fprintf(f, ", mean of the last %zu evaluations %.2f\n", nt, nt ? tail : NAN);
        fprintf(f, "generations %d, observations %zu, transitions %zu\n",
                dfq_loop_generation(r->loop), dfq_loop_observations(r->loop),
                dfq_loop_transitions(r->loop));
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

/* The sensor, the run folder (new, or the one to resume), the loop, the policy and the random
 * streams. */
static int start_run(experiment *r, int argc, char **argv)
{
    options *o = &r->o;
    char path[4096];
    int rc = create_sensor(r);
    if (rc)
        return rc;
    configure(r);
    if (strlen(o->topology) >= sizeof r->cfg.topology) {
        fprintf(stderr, PROGRAM ": topology too long\n");
        return 2;
    }
    rc = dfq_loop_create(&r->loop, &r->cfg);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID ? 2 : 1;
    }
    size_t pixels = (size_t)r->sensor.width * (size_t)r->sensor.height;
    if (dfq_net_inputs(dfq_loop_autoencoder(r->loop)) != pixels) {
        fprintf(stderr, PROGRAM ": the topology takes %zu inputs, the %s sensor gives %dx%d = %zu pixels\n",
                dfq_net_inputs(dfq_loop_autoencoder(r->loop)), sensors[o->sensor].name, r->sensor.width,
                r->sensor.height, pixels);
        return 2;
    }
    if (!o->resume) {
        int refused = dfq_rundir_create(PROGRAM, o->out, NULL);
        if (refused || (refused = write_options(o->out, argc, argv)))
            return refused;
        join(path, sizeof path, o->out, "models");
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
    if (!r->ep_x || !r->ep_y) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    if ((rc = open_curve(r)))
        return rc;
    if (r->cam && !join(path, sizeof path, o->out, "observations.png") &&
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
    const char *approximator = o->approximator == DFQ_APPROX_GRID        ? "grid"
                               : o->approximator == DFQ_APPROX_IRREGULAR ? "irregular"
                                                                         : "kernel";
    if (r->cam) {
        const dfq_optics_config *op = dfq_camsim_optics(r->cam);
        printf("%s: %ld episodes, %ldx%ld images of a %dx%d screen (%d px/m); barrel %.2f, %d sample%s/px, "
               "vignetting %.2f, gradient %.2f at %.0f deg, noise %.3f; %s starts, %s approximator, seed %ld "
               "-> %s\n",
               PROGRAM, o->episodes, o->width, o->height, r->layout.width, r->layout.height, r->layout.ppm,
               op->barrel, op->samples, op->samples == 1 ? "" : "s", op->vignetting, op->gradient, op->angle,
               op->noise_sigma, o->centre_starts ? "cell-centre" : "random", approximator, o->seed, o->out);
        printf("topology %s\n", o->topology);
    } else
        printf("%s: %ld episodes, noise %.2f, %s starts, %s approximator (%ld cells/dim), seed %ld -> %s\n",
               PROGRAM, o->episodes, o->noise, o->centre_starts ? "cell-centre" : "random", approximator,
               o->grid, o->seed, o->out);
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
    dfq_policy_destroy(r->policy);
    dfq_loop_destroy(r->loop);
    dfq_camsim_destroy(r->cam);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    experiment r;
    memset(&r, 0, sizeof r);
    int rc = resume_arguments(argc, argv, &argc, &argv);
    if (!rc)
        rc = parse(argc, argv, &r.o);
    if (!rc)
        rc = start_run(&r, argc, argv);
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
