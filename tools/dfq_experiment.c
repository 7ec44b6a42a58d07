/* dfq_experiment.c: dfq-experiment, the DFQ grid-world experiment of the paper's sections IV-C
 * and VI in one process (no LCM): episodes with random starts (or the 30 cell centres),
 * epsilon-greedy acting on the current encoder and Q-function, the DFQ loop (lib/dfq_loop)
 * after every episode, and the greedy evaluation from the 30 start states after every episode.
 * Writes a run folder: curve.csv, the model of every generation, learning_curve,
 * feature_space and value_function as .png and .svg (with their CSV data) and summary.txt. The daemons
 * run the same loop over LCM (tools/dfq-run); this tool is the reproducible reference. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_plot.h"
#include "dfq_report.h"
#include "dfq_world.h"

#define PROGRAM "dfq-experiment"

static volatile sig_atomic_t interrupted;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --out DIR [options]\n"
            "The DFQ grid-world experiment (paper sections IV-C and VI) in one process.\n\n"
            "  --out DIR              run folder to write (created)\n"
            "  --episodes N           training episodes (default 1000)\n"
            "  --noise SIGMA          image noise, training and evaluation (default 0.1)\n"
            "  --starts random|centres  episode starts: uniform in the free cells (default) or\n"
            "                         the 30 cell centres in turn (the noise-free proof of concept)\n"
            "  --epsilon E            exploration (default 0.2)\n"
            "  --approximator A       grid (default), irregular, kernel\n"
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
            "  --topology T           autoencoder (default lange2010)\n"
            "  --pretrain-epochs N    per layer pair (default 100)\n"
            "  --pretrain-epochs-local N  instead, for the receptive-field pairs (default 30;\n"
            "                         -1: --pretrain-epochs)\n"
            "  --finetune-epochs N    (default 800)\n"
            "  --finetune-delta-max D largest RProp step in fine-tuning (default 0.001)\n"
            "  --candidates N         autoencoders per generation from different initial\n"
            "                         weights, the best reconstruction kept (default 1)\n"
            "  --threads N            (default 0: one per processor)\n"
            "  --seed S               everything random in the run (default 1)\n"
            "  --stop-at R            stop once the evaluation reaches R (e.g. -5.1)\n"
            "  --help                 this text\n"
            "Ctrl-C ends the run after the current episode; the run folder is still written.\n");
}

typedef struct options {
    const char *out;
    long episodes, seed, threads, first_training, grid, centres, candidates;
    double noise, epsilon, gamma, stop_at;
    int centre_starts, transfer, warm_start, always_replace, approximator, unhit;
    const char *topology;
    long pretrain_epochs, pretrain_local, finetune_epochs;
    double finetune_delta_max;
} options;

static int parse(int argc, char **argv, options *o)
{
    dfq_autoencoder_config ad; /* the library's training defaults */
    dfq_autoencoder_config_default(&ad);
    *o = (options){.episodes = 1000, .seed = 1, .threads = 0, .first_training = 100, .grid = 20,
                   .candidates = 1,
                   .centres = 400, .noise = 0.1, .epsilon = 0.2, .gamma = 0.95, .stop_at = NAN,
                   .transfer = 1, .approximator = DFQ_APPROX_GRID, .topology = "lange2010",
                   .pretrain_epochs = ad.pretrain_epochs,
                   .pretrain_local = ad.pretrain_epochs_local, .finetune_epochs = ad.finetune_epochs,
                   .finetune_delta_max = ad.finetune_rprop.delta_max};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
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
        else if (!strcmp(a, "--finetune-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->finetune_epochs);
        else if (!strcmp(a, "--finetune-delta-max"))
            bad = dfq_cli_double(v, 1e-6, 1000, &o->finetune_delta_max);
        else if (!strcmp(a, "--pretrain-epochs-local"))
            bad = dfq_cli_long(v, -1, 100000000, &o->pretrain_local);
        else if (!strcmp(a, "--candidates"))
            bad = dfq_cli_long(v, 1, 64, &o->candidates);
        else if (!strcmp(a, "--noise"))
            bad = dfq_cli_double(v, 0, 10, &o->noise);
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

/* One training episode: observe, act epsilon-greedily, step, store the transitions. */
static int run_episode(dfq_loop *loop, dfq_policy *policy, dfq_state start, const options *o,
                       dfq_rng *noise_rng, dfq_rng *act_rng, int *steps)
{
    enum { SIDE = DFQ_WORLD_IMAGE_SIDE, PPM = DFQ_WORLD_PIXELS_PER_METRE };
    uint8_t before[SIDE * SIDE], after[SIDE * SIDE];
    dfq_world_episode ep;
    dfq_world_episode_begin(&ep, start);
    int rc = dfq_eval_observe(ep.state, SIDE, SIDE, PPM, o->noise, noise_rng, before);
    while (!rc && !ep.terminal && !ep.timeout) {
        int action;
        double reward;
        rc = dfq_policy_act(policy, before, 1, o->epsilon, act_rng, &action, NULL, NULL);
        if (!rc)
            rc = dfq_world_episode_step(&ep, action, &reward);
        if (!rc)
            rc = dfq_eval_observe(ep.state, SIDE, SIDE, PPM, o->noise, noise_rng, after);
        unsigned flags = (ep.terminal ? DFQ_FQI_TERMINAL : 0) | (ep.timeout ? DFQ_FQI_TIMEOUT : 0);
        if (!rc)
            rc = dfq_loop_add_transition_images(loop, before, action, reward, after, flags, NULL);
        memcpy(before, after, sizeof before);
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

static int write_pictures(const options *o, dfq_loop *loop, dfq_policy *policy, const double *ep_x,
                          const double *ep_y, size_t n_eval)
{
    char path[4096], csv[4096];
    char title[128];
    int rc = DFQ_OK;
    dfq_plot_run run = {ep_x, ep_y, n_eval};
    snprintf(title, sizeof title, "DFQ, sigma %.2f, seed %ld", o->noise, o->seed);
    dfq_plot_opts curve = {.title = title, .xlabel = "episode", .ylabel = "average reward (greedy, 30 starts)"};
    if (n_eval && !join(path, sizeof path, o->out, "learning_curve.png"))
        rc = dfq_plot_learning_curve(path, &run, 1, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, "optimal -5.1", &curve);
    snprintf(title, sizeof title, "feature space, generation %d", dfq_loop_generation(loop));
    if (!rc && !join(path, sizeof path, o->out, "feature_space.png") &&
        !join(csv, sizeof csv, o->out, "feature_space.csv"))
        rc = dfq_report_feature_space(policy, o->noise, (uint64_t)o->seed + 77, title, csv, path);
    const dfq_approx *q = dfq_loop_qfunction(loop);
    size_t encoded = 0;
    const float *codes = dfq_loop_codes(loop, &encoded);
    if (!rc && q && encoded && dfq_approx_dim(q) == 2) {
        float lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
        for (size_t k = 0; k < encoded; k++)
            for (int i = 0; i < 2; i++) {
                lo[i] = fminf(lo[i], codes[2 * k + i]);
                hi[i] = fmaxf(hi[i], codes[2 * k + i]);
            }
        snprintf(title, sizeof title, "state value, generation %d", dfq_loop_generation(loop));
        if (!join(path, sizeof path, o->out, "value_function.png") &&
            !join(csv, sizeof csv, o->out, "value_function.csv"))
            rc = dfq_report_value_function(q, lo, hi, 100, title, csv, path);
    }
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-experiment");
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

    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    if (snprintf(cfg.topology, sizeof cfg.topology, "%s", o.topology) >= (int)sizeof cfg.topology) {
        fprintf(stderr, PROGRAM ": topology too long\n");
        return 2;
    }
    cfg.first_training = (size_t)o.first_training;
    cfg.warm_start = o.warm_start;
    cfg.keep_better = !o.always_replace;
    cfg.candidates = (size_t)o.candidates;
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
    cfg.unhit = (dfq_approx_unhit)o.unhit;
    cfg.seed = (uint64_t)o.seed;
    dfq_loop *loop = NULL;
    if ((rc = dfq_loop_create(&loop, &cfg))) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID ? 2 : 1;
    }
    dfq_policy *policy = NULL;
    if ((rc = dfq_policy_create(&policy, dfq_loop_encoder(loop), NULL, cfg.actions, (int)o.threads))) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    dfq_cli_catch_interrupts(&interrupted);

    dfq_rng base, start_rng, noise_rng, act_rng, eval_rng;
    dfq_rng_seed(&base, (uint64_t)o.seed);
    start_rng = dfq_rng_split(&base, 1);
    noise_rng = dfq_rng_split(&base, 2);
    act_rng = dfq_rng_split(&base, 3);
    eval_rng = dfq_rng_split(&base, 4);
    dfq_state centres[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(centres);

    FILE *curve = NULL;
    join(path, sizeof path, o.out, "curve.csv");
    if (!(curve = fopen(path, "w"))) {
        fprintf(stderr, PROGRAM ": cannot write %s\n", path);
        return 1;
    }
    fprintf(curve, "episode,eval_reward,successes,optimal,generation,observations,transitions,"
                   "fqi_iterations,seconds\n");
    double *ep_x = dfq_alloc((size_t)o.episodes * sizeof *ep_x);
    double *ep_y = dfq_alloc((size_t)o.episodes * sizeof *ep_y);
    if (!ep_x || !ep_y) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    double t_start = dfq_train_clock(), t_train = 0, t_fqi = 0, t_eval = 0, t_act = 0, best = -1e9;
    long first_at_5_6 = -1, first_at_best = -1;
    size_t n_eval = 0;
    printf("%s: %ld episodes, noise %.2f, %s starts, %s approximator (%ld cells/dim), seed %ld -> %s\n",
           PROGRAM, o.episodes, o.noise, o.centre_starts ? "cell-centre" : "random",
           o.approximator == DFQ_APPROX_GRID ? "grid" : o.approximator == DFQ_APPROX_IRREGULAR ? "irregular" : "kernel",
           o.grid, o.seed, o.out);
    for (long episode = 1; episode <= o.episodes && !rc && !interrupted; episode++) {
        dfq_state start = o.centre_starts ? centres[(episode - 1) % DFQ_WORLD_EVAL_STARTS]
                                          : dfq_world_random_start(&start_rng);
        int steps = 0;
        double t0 = dfq_train_clock();
        rc = run_episode(loop, policy, start, &o, &noise_rng, &act_rng, &steps);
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
        if (!rc && rep.trained && o.candidates > 1)
            printf("    kept candidate %d of %ld: error %.3f per image\n", rep.candidate + 1, o.candidates,
                   rep.autoencoder.final_error);
        if (!rc && rep.kept_previous)
            printf("    kept generation %d: the candidate's error %.3f is not below its %.3f\n",
                   rep.generation, rep.autoencoder.final_error, rep.previous_error);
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
        dfq_sensor sensor = dfq_task_maze_sensor(o.noise);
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
        if (first_at_5_6 < 0 && ev.mean_reward >= -5.6)
            first_at_5_6 = episode;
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
    int prc = write_pictures(&o, loop, policy, ep_x, ep_y, n_eval);
    if (prc)
        fprintf(stderr, PROGRAM ": pictures: %s\n", dfq_strerror(prc));
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double total = dfq_train_clock() - t_start;
    join(path, sizeof path, o.out, "summary.txt");
    FILE *s = fopen(path, "w");
    for (FILE *f = stdout; f; f = (f == stdout ? s : NULL)) {
        fprintf(f, "episodes %zu, final evaluation %.2f, best %.2f (first at episode %ld), "
                   "first >= -5.6 at episode %ld\n",
                n_eval, n_eval ? ep_y[n_eval - 1] : NAN, best, first_at_best, first_at_5_6);
        fprintf(f, "generations %d, observations %zu, transitions %zu\n", dfq_loop_generation(loop),
                dfq_loop_observations(loop), dfq_loop_transitions(loop));
        fprintf(f, "time %.1f s: autoencoders %.1f s, FQI %.1f s, evaluation %.1f s, acting %.1f s; "
                   "peak memory %.0f MB\n",
                total, t_train, t_fqi, t_eval, t_act, (double)ru.ru_maxrss / 1024.0);
        if (f == stdout)
            printf("run folder: %s\n", o.out);
    }
    if (s)
        fclose(s);
    dfq_free(ep_x);
    dfq_free(ep_y);
    dfq_policy_destroy(policy);
    dfq_loop_destroy(loop);
    return rc ? 1 : 0;
}
