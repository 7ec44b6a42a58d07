/* dfq_camera_experiment.c: dfq-camera-experiment, the paper's camera experiment (section VI:
 * the labyrinth drawn on a screen, filmed, 80 x 60 grey images, an irregular grid
 * approximator) in one process, without X or a camera: every observation is the labyrinth
 * server's picture (lib/dfq_screen) through the screen-filming emulation (lib/dfq_optics), the
 * very images dfq-screen and dfq-camera --emulate produce. Otherwise as dfq-experiment:
 * episodes from random starts, epsilon-greedy acting, the DFQ loop (lib/dfq_loop) after every
 * episode, the greedy evaluation from the 30 start states on fresh camera images after every
 * episode, and the same run folder (curve.csv, models/, learning_curve, feature_space,
 * value_function as .png and .svg with their CSV, summary.txt). It is the fast,
 * reproducible way to tune the 80 x 60 experiment before running it through real daemons and
 * a real screen capture (tools/dfq-camera-run). */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_camsim.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_plot.h"
#include "dfq_report.h"
#include "dfq_world.h"

#define PROGRAM "dfq-camera-experiment"

static volatile sig_atomic_t interrupted;
static void on_signal(int sig)
{
    (void)sig;
    interrupted = 1;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --out DIR [options]\n"
            "The DFQ camera experiment (paper section VI) in one process: the labyrinth screen's\n"
            "picture through the screen-filming emulation, 80 x 60 images, irregular grid.\n\n"
            "  --out DIR              run folder to write (created)\n"
            "  --episodes N           training episodes (default 635)\n"
            "  --screen WxH           the labyrinth server's picture (default 320x240, 40 px/m)\n"
            "  --size WxH             camera images (default 80x60)\n"
            "  --plain                no emulation: an ideal camera (area average, no noise)\n"
            "  --barrel K             barrel distortion (emulation default 0.08; 0: off)\n"
            "  --samples S            points per pixel and axis (emulation 1: aliasing; 4: smooth)\n"
            "  --vignetting V         (emulation 0.3; 0: off)\n"
            "  --gradient G           uneven lighting (emulation 0.15; 0: off)\n"
            "  --angle DEG            direction of the lighting gradient (default 30)\n"
            "  --noise SIGMA          sensor noise (emulation 0.05; 0: off)\n"
            "  --epsilon E            exploration (default 0.2)\n"
            "  --approximator A       irregular (default), grid, kernel\n"
            "  --centres K            irregular grid: k-means centres (default 400)\n"
            "  --grid N               grid: cells per feature dimension (default 20)\n"
            "  --gamma G              discount (default 0.95)\n"
            "  --first-training N     observations before the first autoencoder (default 100)\n"
            "  --no-transfer          FQI from Q = 0 after a new encoder (default: transfer Q)\n"
            "  --warm-start           train each new autoencoder from the previous weights\n"
            "  --always-replace       use every new autoencoder, even one that reconstructs the\n"
            "                         observations worse than the current one\n"
            "  --topology T           autoencoder (default the 80x60 topology below)\n"
            "  --pretrain-epochs N    per layer pair (default 100)\n"
            "  --pretrain-epochs-local N  instead, for the receptive-field pairs (default 30;\n"
            "                         -1: --pretrain-epochs)\n"
            "  --finetune-epochs N    (default 300)\n"
            "  --finetune-delta-max D largest RProp step in fine-tuning (default 50, RProp's own;\n"
            "                         the camera figures were measured with it)\n"
            "  --threads N            (default 0: one per processor)\n"
            "  --seed S               everything random in the run (default 1)\n"
            "  --stop-at R            stop once the evaluation reaches R (e.g. -5.1)\n"
            "  --print-topology       print the default topology and exit\n"
            "  --help                 this text\n"
            "Default topology: " DFQ_CAMSIM_TOPOLOGY "\n"
            "Ctrl-C ends the run after the current episode; the run folder is still written.\n");
}

typedef struct options {
    const char *out, *topology;
    long episodes, seed, threads, first_training, grid, centres, pretrain_epochs, finetune_epochs;
    long pretrain_local;
    long screen_w, screen_h, width, height, samples;
    double epsilon, gamma, stop_at, barrel, vignetting, gradient, angle, noise, finetune_delta_max;
    int transfer, warm_start, always_replace, approximator, plain;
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

static int parse(int argc, char **argv, options *o)
{
    *o = (options){.episodes = 635, .seed = 1, .first_training = 100, .grid = 20, .centres = 400,
                   .pretrain_epochs = 100, .pretrain_local = 30, .finetune_epochs = 300, .screen_w = 320, .screen_h = 240,
                   .width = 80, .height = 60, .samples = -1, .epsilon = 0.2, .gamma = 0.95, .stop_at = NAN,
                   .finetune_delta_max = 50, .barrel = NAN, .vignetting = NAN, .gradient = NAN, .angle = NAN, .noise = NAN,
                   .transfer = 1, .approximator = DFQ_APPROX_IRREGULAR, .topology = DFQ_CAMSIM_TOPOLOGY};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--print-topology")) {
            printf("%s\n", DFQ_CAMSIM_TOPOLOGY);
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
        else if (!strcmp(a, "--pretrain-epochs-local"))
            bad = dfq_cli_long(v, -1, 100000000, &o->pretrain_local);
        else if (!strcmp(a, "--finetune-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->finetune_epochs);
        else if (!strcmp(a, "--samples"))
            bad = dfq_cli_long(v, 1, DFQ_OPTICS_MAX_SAMPLES, &o->samples);
        else if (!strcmp(a, "--screen"))
            bad = parse_size(v, &o->screen_w, &o->screen_h);
        else if (!strcmp(a, "--size"))
            bad = parse_size(v, &o->width, &o->height);
        else if (!strcmp(a, "--epsilon"))
            bad = dfq_cli_double(v, 0, 1, &o->epsilon);
        else if (!strcmp(a, "--gamma"))
            bad = dfq_cli_double(v, 0, 1, &o->gamma);
        else if (!strcmp(a, "--stop-at"))
            bad = dfq_cli_double(v, -100, 0, &o->stop_at);
        else if (!strcmp(a, "--finetune-delta-max"))
            bad = dfq_cli_double(v, 1e-6, 1000, &o->finetune_delta_max);
        else if (!strcmp(a, "--barrel"))
            bad = dfq_cli_double(v, 0, 1, &o->barrel);
        else if (!strcmp(a, "--vignetting"))
            bad = dfq_cli_double(v, 0, 1, &o->vignetting);
        else if (!strcmp(a, "--gradient"))
            bad = dfq_cli_double(v, 0, 1, &o->gradient);
        else if (!strcmp(a, "--angle"))
            bad = dfq_cli_double(v, -360, 360, &o->angle);
        else if (!strcmp(a, "--noise"))
            bad = dfq_cli_double(v, 0, 1, &o->noise);
        else if (!strcmp(a, "--approximator")) {
            if (!strcmp(v, "grid"))
                o->approximator = DFQ_APPROX_GRID;
            else if (!strcmp(v, "irregular"))
                o->approximator = DFQ_APPROX_IRREGULAR;
            else if (!strcmp(v, "kernel"))
                o->approximator = DFQ_APPROX_KERNEL;
            else
                bad = 1;
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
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

/* One training episode: observe, act epsilon-greedily, step, store the transitions.
 * before/after: scratch images of the camera's size. *act_seconds gets the time spent in
 * the policy (encoding and the Q-function). */
static int run_episode(dfq_loop *loop, dfq_policy *policy, dfq_camsim *cam, dfq_state start, const options *o,
                       dfq_rng *noise_rng, dfq_rng *act_rng, uint8_t *before, uint8_t *after, int *steps,
                       double *act_seconds)
{
    const size_t px = dfq_camsim_pixels(cam);
    dfq_world_episode ep;
    dfq_world_episode_begin(&ep, start);
    int rc = dfq_camsim_observe(cam, ep.state, noise_rng, before);
    while (!rc && !ep.terminal && !ep.timeout) {
        int action;
        double reward, t0 = dfq_train_clock();
        rc = dfq_policy_act(policy, before, 1, o->epsilon, act_rng, &action, NULL, NULL);
        *act_seconds += dfq_train_clock() - t0;
        if (!rc)
            rc = dfq_world_episode_step(&ep, action, &reward);
        if (!rc)
            rc = dfq_camsim_observe(cam, ep.state, noise_rng, after);
        unsigned flags = (ep.terminal ? DFQ_FQI_TERMINAL : 0) | (ep.timeout ? DFQ_FQI_TIMEOUT : 0);
        if (!rc)
            rc = dfq_loop_add_transition_images(loop, before, action, reward, after, flags, NULL);
        memcpy(before, after, px);
    }
    *steps = ep.steps;
    return rc;
}

static int autoencoder_progress(void *user, const dfq_train_progress *p)
{
    (void)user;
    if (p->epoch == p->epochs && p->stage == p->stages)
        printf("    autoencoder: %s done, error %.3f per image, %.1f s\n", p->stage_name, p->error,
               p->elapsed);
    return interrupted;
}

static int write_pictures(const options *o, dfq_loop *loop, dfq_policy *policy, dfq_camsim *cam, const double *ep_x,
                          const double *ep_y, size_t n_eval)
{
    char path[4096], csv[4096], title[128];
    int rc = DFQ_OK;
    dfq_plot_run run = {ep_x, ep_y, n_eval};
    snprintf(title, sizeof title, "DFQ on %ldx%ld camera images, seed %ld", o->width, o->height, o->seed);
    dfq_plot_opts curve = {.title = title, .xlabel = "episode", .ylabel = "average reward (greedy, 30 starts)"};
    if (n_eval && !join(path, sizeof path, o->out, "learning_curve.png"))
        rc = dfq_plot_learning_curve(path, &run, 1, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, "optimal -5.1", &curve);
    snprintf(title, sizeof title, "feature space, generation %d", dfq_loop_generation(loop));
    if (!rc && !join(path, sizeof path, o->out, "feature_space.png") &&
        !join(csv, sizeof csv, o->out, "feature_space.csv"))
        rc = dfq_camsim_feature_space(cam, policy, (uint64_t)o->seed + 77, title, csv, path);
    const dfq_approx *q = dfq_loop_qfunction(loop);
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(loop, &encoded);
    if (!rc && q && encoded && dfq_approx_dim(q) == 2) {
        float lo[2], hi[2];
        dfq_camsim_code_box(codes, encoded, lo, hi);
        snprintf(title, sizeof title, "state value, generation %d", dfq_loop_generation(loop));
        if (!join(path, sizeof path, o->out, "value_function.png") &&
            !join(csv, sizeof csv, o->out, "value_function.csv"))
            rc = dfq_report_value_function(q, lo, hi, 100, title, csv, path);
    }
    return rc;
}

/* A few example observations as a PNG grid (the paper's Fig. 13, left). */
static int write_examples(const options *o, dfq_camsim *cam)
{
    enum { N = 8 };
    const dfq_state states[N] = {{0.5, 0.5}, {1.5, 0.5}, {3.5, 0.5}, {5.5, 5.5},
                                 {2.5, 3.5}, {0.5, 4.5}, {4.5, 2.5}, {1.95, 2.3}};
    const size_t px = dfq_camsim_pixels(cam);
    uint8_t *img = dfq_alloc(px);
    float *f = dfq_alloc(N * px * sizeof *f);
    int rc = (!img || !f) ? DFQ_ERR_NOMEM : DFQ_OK;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o->seed + 99);
    for (int k = 0; k < N && !rc; k++) {
        rc = dfq_camsim_observe(cam, states[k], &rng, img);
        for (size_t i = 0; i < px && !rc; i++)
            f[(size_t)k * px + i] = img[i] / 255.0f;
    }
    char path[4096];
    if (!rc && !join(path, sizeof path, o->out, "observations.png"))
        rc = dfq_plot_image_grid(path, f, N, (size_t)o->height, (size_t)o->width, 4, 4, 4, 96);
    dfq_free(img);
    dfq_free(f);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-camera-experiment");
    options o;
    int rc = parse(argc, argv, &o);
    if (rc)
        return rc;
    if (mkdir(o.out, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, PROGRAM ": cannot create %s: %s\n", o.out, strerror(errno));
        return 1;
    }
    char path[4096];
    join(path, sizeof path, o.out, "models");
    mkdir(path, 0755);

    dfq_screen_layout layout;
    dfq_optics_config optics;
    if (dfq_screen_layout_default(&layout, (int)o.screen_w, (int)o.screen_h)) {
        fprintf(stderr, PROGRAM ": --screen must be at least 6x6\n");
        return 2;
    }
    if (o.plain)
        dfq_optics_config_plain(&optics, layout.width, layout.height, (int)o.width, (int)o.height);
    else
        dfq_optics_config_emulate(&optics, layout.width, layout.height, (int)o.width, (int)o.height);
    if (!isnan(o.barrel))
        optics.barrel = o.barrel;
    if (o.samples > 0)
        optics.samples = (int)o.samples;
    if (!isnan(o.vignetting))
        optics.vignetting = o.vignetting;
    if (!isnan(o.gradient))
        optics.gradient = o.gradient;
    if (!isnan(o.angle))
        optics.angle = o.angle;
    if (!isnan(o.noise))
        optics.noise_sigma = o.noise;
    dfq_camsim *cam = NULL;
    if ((rc = dfq_camsim_create(&cam, &layout, &optics))) {
        fprintf(stderr, PROGRAM ": camera emulation: %s\n", dfq_strerror(rc));
        return 2;
    }

    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    if (snprintf(cfg.topology, sizeof cfg.topology, "%s", o.topology) >= (int)sizeof cfg.topology) {
        fprintf(stderr, PROGRAM ": topology too long\n");
        return 2;
    }
    cfg.first_training = (size_t)o.first_training;
    cfg.warm_start = o.warm_start;
    cfg.keep_better = !o.always_replace;
    cfg.autoencoder.pretrain_epochs = o.pretrain_epochs;
    cfg.autoencoder.pretrain_epochs_local = o.pretrain_local;
    cfg.autoencoder.finetune_epochs = o.finetune_epochs;
    dfq_rprop_config_bound(&cfg.autoencoder.finetune_rprop, (float)o.finetune_delta_max);
    cfg.autoencoder.threads = (int)o.threads;
    cfg.autoencoder.progress = autoencoder_progress;
    cfg.approximator = o.approximator;
    cfg.grid_cells = (size_t)o.grid;
    cfg.irregular_centres = (size_t)o.centres;
    cfg.fqi.gamma = o.gamma;
    cfg.transfer = o.transfer;
    cfg.seed = (uint64_t)o.seed;
    dfq_loop *loop = NULL;
    if ((rc = dfq_loop_create(&loop, &cfg))) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID ? 2 : 1;
    }
    if (dfq_net_inputs(dfq_loop_autoencoder(loop)) != dfq_camsim_pixels(cam)) {
        fprintf(stderr, PROGRAM ": the topology takes %zu inputs, the camera gives %ldx%ld = %zu pixels\n",
                dfq_net_inputs(dfq_loop_autoencoder(loop)), o.width, o.height, dfq_camsim_pixels(cam));
        return 2;
    }
    dfq_policy *policy = NULL;
    if ((rc = dfq_policy_create(&policy, dfq_loop_encoder(loop), NULL, cfg.actions, (int)o.threads))) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    /* the same streams as dfq-experiment: 1 starts, 2 image noise, 3 exploration, 4 evaluation */
    dfq_rng base, start_rng, noise_rng, act_rng, eval_rng;
    dfq_rng_seed(&base, (uint64_t)o.seed);
    start_rng = dfq_rng_split(&base, 1);
    noise_rng = dfq_rng_split(&base, 2);
    act_rng = dfq_rng_split(&base, 3);
    eval_rng = dfq_rng_split(&base, 4);

    FILE *curve = NULL;
    join(path, sizeof path, o.out, "curve.csv");
    if (!(curve = fopen(path, "w"))) {
        fprintf(stderr, PROGRAM ": cannot write %s\n", path);
        return 1;
    }
    fprintf(curve, "episode,eval_reward,successes,optimal,generation,observations,transitions,"
                   "fqi_iterations,seconds\n");
    const size_t px = dfq_camsim_pixels(cam);
    double *ep_x = dfq_alloc((size_t)o.episodes * sizeof *ep_x);
    double *ep_y = dfq_alloc((size_t)o.episodes * sizeof *ep_y);
    uint8_t *before = dfq_alloc(px), *after = dfq_alloc(px);
    if (!ep_x || !ep_y || !before || !after) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    if ((rc = write_examples(&o, cam)))
        fprintf(stderr, PROGRAM ": observations.png: %s\n", dfq_strerror(rc));
    rc = 0;
    double t_start = dfq_train_clock(), t_train = 0, t_fqi = 0, t_eval = 0, t_act = 0, t_policy = 0,
           best = -1e9;
    long first_at_613 = -1, first_at_best = -1, acted = 0;
    size_t n_eval = 0;
    printf("%s: %ld episodes, %ldx%ld images of a %dx%d screen (%d px/m); barrel %.2f, %d sample%s/px, "
           "vignetting %.2f, gradient %.2f at %.0f deg, noise %.3f; %s approximator, seed %ld -> %s\n",
           PROGRAM, o.episodes, o.width, o.height, layout.width, layout.height, layout.ppm, optics.barrel,
           optics.samples, optics.samples == 1 ? "" : "s", optics.vignetting, optics.gradient, optics.angle,
           optics.noise_sigma,
           o.approximator == DFQ_APPROX_GRID ? "grid" : o.approximator == DFQ_APPROX_IRREGULAR ? "irregular" : "kernel",
           o.seed, o.out);
    printf("topology %s\n", o.topology);
    for (long episode = 1; episode <= o.episodes && !rc && !interrupted; episode++) {
        dfq_state start = dfq_world_random_start(&start_rng);
        int steps = 0;
        double t0 = dfq_train_clock();
        rc = run_episode(loop, policy, cam, start, &o, &noise_rng, &act_rng, before, after, &steps, &t_policy);
        acted += steps;
        double t1 = dfq_train_clock();
        dfq_loop_report rep;
        if (!rc && dfq_loop_training_due(loop))
            printf("  episode %ld: training autoencoder generation %d on %zu observations\n", episode,
                   dfq_loop_generation(loop) + 1, dfq_loop_observations(loop));
        if (!rc)
            rc = dfq_loop_update(loop, &rep);
        double t2 = dfq_train_clock();
        if (!rc) {
            dfq_policy *next = NULL;
            rc = dfq_policy_create(&next, dfq_loop_encoder(loop), dfq_loop_qfunction(loop), cfg.actions,
                                   (int)o.threads);
            if (!rc) {
                dfq_policy_destroy(policy);
                policy = next;
            }
        }
        if (!rc && rep.kept_previous)
            printf("    kept generation %d: the candidate's error %.3f is not below its %.3f\n", rep.generation,
                   rep.autoencoder.final_error, rep.previous_error);
        if (!rc && rep.trained && !rep.kept_previous) {
            uint8_t *buf = NULL;
            size_t len = 0;
            char name[64];
            snprintf(name, sizeof name, "models/autoencoder-gen%d.dfq", rep.generation);
            join(path, sizeof path, o.out, name);
            rc = dfq_model_save_net(dfq_loop_autoencoder(loop), path);
            if (!rc)
                rc = dfq_loop_model(loop, &buf, &len);
            snprintf(name, sizeof name, "models/policy-gen%d.dfq", rep.generation);
            join(path, sizeof path, o.out, name);
            if (!rc)
                rc = dfq_model_write_file(path, buf, len);
            dfq_free(buf);
        }
        dfq_eval_result ev;
        dfq_sensor sensor = dfq_camsim_sensor(cam);
        if (!rc)
            rc = dfq_eval_run(dfq_task_maze(), &sensor, policy, &eval_rng, &ev);
        double t3 = dfq_train_clock();
        if (rc)
            break;
        t_act += t1 - t0;
        t_train += rep.seconds_train + rep.seconds_encode;
        t_fqi += rep.seconds_fqi;
        t_eval += t3 - t2;
        ep_x[n_eval] = (double)episode;
        ep_y[n_eval++] = ev.mean_reward;
        if (ev.mean_reward > best) {
            best = ev.mean_reward;
            first_at_best = episode;
        }
        if (first_at_613 < 0 && ev.mean_reward >= -6.13)
            first_at_613 = episode;
        fprintf(curve, "%ld,%.4f,%d,%d,%d,%zu,%zu,%zu,%.3f\n", episode, ev.mean_reward, ev.successes,
                ev.optimal, rep.generation, rep.observations, rep.transitions, rep.fqi.iterations,
                t3 - t_start);
        fflush(curve);
        double elapsed = t3 - t_start;
        printf("episode %4ld: %2d steps | eval %6.2f (%2d/30 reach, %2d optimal) | gen %d, %zu obs, "
               "FQI %zu it%s | %.0f s, eta %.0f s\n",
               episode, steps, ev.mean_reward, ev.successes, ev.optimal, rep.generation, rep.observations,
               rep.fqi.iterations, rep.transferred ? " (transferred)" : "", elapsed,
               elapsed / (double)episode * (double)(o.episodes - episode));
        fflush(stdout);
        if (!isnan(o.stop_at) && ev.mean_reward >= o.stop_at)
            break;
    }
    fclose(curve);
    if (rc)
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
    int prc = write_pictures(&o, loop, policy, cam, ep_x, ep_y, n_eval);
    if (prc)
        fprintf(stderr, PROGRAM ": pictures: %s\n", dfq_strerror(prc));
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double total = dfq_train_clock() - t_start;
    join(path, sizeof path, o.out, "summary.txt");
    FILE *s = fopen(path, "w");
    for (FILE *f = stdout; f; f = (f == stdout ? s : NULL)) {
        double tail = 0;
        size_t nt = n_eval < 50 ? n_eval : 50;
        for (size_t k = n_eval - nt; k < n_eval; k++)
            tail += ep_y[k] / (double)nt;
        fprintf(f, "episodes %zu, final evaluation %.2f, best %.2f (first at episode %ld), "
                   "first >= -6.13 at episode %ld, mean of the last %zu evaluations %.2f\n",
                n_eval, n_eval ? ep_y[n_eval - 1] : NAN, best, first_at_best, first_at_613, nt, nt ? tail : NAN);
        fprintf(f, "generations %d, observations %zu, transitions %zu\n", dfq_loop_generation(loop),
                dfq_loop_observations(loop), dfq_loop_transitions(loop));
        fprintf(f, "time %.1f s: autoencoders %.1f s, FQI %.1f s, evaluation %.1f s, acting %.1f s; "
                   "peak memory %.0f MB\n",
                total, t_train, t_fqi, t_eval, t_act, (double)ru.ru_maxrss / 1024.0);
        fprintf(f, "acting: %ld images through the encoder and Q-function one at a time, %.0f images/s\n", acted,
                t_policy > 0 ? (double)acted / t_policy : 0.0);
        if (f == stdout)
            printf("run folder: %s\n", o.out);
    }
    if (s)
        fclose(s);
    dfq_free(before);
    dfq_free(after);
    dfq_free(ep_x);
    dfq_free(ep_y);
    dfq_policy_destroy(policy);
    dfq_loop_destroy(loop);
    dfq_camsim_destroy(cam);
    return rc ? 1 : 0;
}
