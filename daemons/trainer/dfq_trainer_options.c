/* dfq_trainer_options.c: the DFQ-loop options of dfq-trainer and dfq-log
 * (dfq_trainer_options.h). */
#include "dfq_trainer_options.h"

#include <stddef.h>
#include <string.h>

#include "dfq_autoencoder.h"
#include "dfq_cli.h"
#include "dfq_error.h"

void trainer_loop_options_default(trainer_loop_options *o)
{
    dfq_autoencoder_config ad; /* the library's training defaults */
    dfq_autoencoder_config_default(&ad);
    *o = (trainer_loop_options){.topology = "lange2010", .first_training = 100, .grid = 20, .centres = 400,
                                .pretrain_epochs = ad.pretrain_epochs, .pretrain_local = ad.pretrain_epochs_local,
                                .candidates = 1, .finetune_epochs = ad.finetune_epochs,
                                .finetune_delta_max = ad.finetune_rprop.delta_max, .seed = 1, .gamma = 0.95,
                                .transfer = 1, .approximator = DFQ_APPROX_GRID};
}

/* A flag among the options: 1 (set), 0 not one. */
static int loop_flag(const char *a, trainer_loop_options *o)
{
    if (!strcmp(a, "--no-transfer"))
        o->transfer = 0;
    else if (!strcmp(a, "--warm-start"))
        o->warm_start = 1;
    else if (!strcmp(a, "--always-replace"))
        o->always_replace = 1;
    else
        return 0;
    return 1;
}

/* An option with the value v: 0 parsed, 1 a bad value, -1 not one of them. */
static int loop_value(const char *a, const char *v, trainer_loop_options *o)
{
    if (!strcmp(a, "--topology")) {
        o->topology = v;
        return 0;
    }
    if (!strcmp(a, "--unhit"))
        return (o->unhit = dfq_approx_unhit_parse(v)) < 0;
    if (!strcmp(a, "--approximator")) {
        if (!strcmp(v, "grid"))
            o->approximator = DFQ_APPROX_GRID;
        else if (!strcmp(v, "irregular"))
            o->approximator = DFQ_APPROX_IRREGULAR;
        else if (!strcmp(v, "kernel"))
            o->approximator = DFQ_APPROX_KERNEL;
        else
            return 1;
        return 0;
    }
    static const struct {
        const char *name;
        long lo, hi;
        size_t at;
    } longs[] = {{"--first-training", 1, 100000000, offsetof(trainer_loop_options, first_training)},
                 {"--threads", 0, 256, offsetof(trainer_loop_options, threads)},
                 {"--grid", 1, 4096, offsetof(trainer_loop_options, grid)},
                 {"--centres", 1, 1000000, offsetof(trainer_loop_options, centres)},
                 {"--pretrain-epochs", 0, 100000000, offsetof(trainer_loop_options, pretrain_epochs)},
                 {"--pretrain-epochs-local", -1, 100000000, offsetof(trainer_loop_options, pretrain_local)},
                 {"--candidates", 1, 64, offsetof(trainer_loop_options, candidates)},
                 {"--finetune-epochs", 0, 100000000, offsetof(trainer_loop_options, finetune_epochs)},
                 {"--seed", 0, 2147483647L, offsetof(trainer_loop_options, seed)}};
    for (size_t k = 0; k < sizeof longs / sizeof longs[0]; k++)
        if (!strcmp(a, longs[k].name))
            return dfq_cli_long(v, longs[k].lo, longs[k].hi, (long *)((char *)o + longs[k].at)) != 0;
    if (!strcmp(a, "--finetune-delta-max"))
        return dfq_cli_double(v, 1e-6, 1000, &o->finetune_delta_max) != 0;
    if (!strcmp(a, "--gamma"))
        return dfq_cli_double(v, 0, 1, &o->gamma) != 0;
    return -1;
}

int trainer_loop_option(const char *program, int argc, char **argv, int *i, trainer_loop_options *o)
{
    const char *a = argv[*i];
    if (loop_flag(a, o))
        return 1;
    const char *v = *i + 1 < argc ? argv[*i + 1] : NULL;
    trainer_loop_options probe = *o;
    if (loop_value(a, v ? v : "", &probe) < 0)
        return 0;
    if (!v) {
        fprintf(stderr, "%s: missing value: %s (try --help)\n", program, a);
        return 2;
    }
    (*i)++;
    if (loop_value(a, v, o))
        return dfq_cli_bad(program, a, v);
    return 1;
}

int trainer_loop_configure(const trainer_loop_options *o, dfq_loop_config *c)
{
    dfq_loop_config_default(c);
    if (snprintf(c->topology, sizeof c->topology, "%s", o->topology) >= (int)sizeof c->topology)
        return DFQ_ERR_INVALID;
    c->first_training = (size_t)o->first_training;
    c->warm_start = o->warm_start;
    c->keep_better = !o->always_replace;
    c->autoencoder.pretrain_epochs = o->pretrain_epochs;
    c->autoencoder.pretrain_epochs_local = o->pretrain_local;
    c->candidates = (size_t)o->candidates;
    c->autoencoder.finetune_epochs = o->finetune_epochs;
    dfq_rprop_config_bound(&c->autoencoder.finetune_rprop, (float)o->finetune_delta_max);
    c->autoencoder.threads = (int)o->threads;
    c->approximator = o->approximator;
    c->grid_cells = (size_t)o->grid;
    c->irregular_centres = (size_t)o->centres;
    c->fqi.gamma = o->gamma;
    c->transfer = o->transfer;
    c->unhit = (dfq_approx_unhit)o->unhit;
    c->seed = (uint64_t)o->seed;
    return DFQ_OK;
}

void trainer_loop_usage(FILE *f)
{
    fputs("  --topology T           autoencoder (default lange2010)\n"
          "  --first-training N     observations before the first autoencoder (default 100)\n"
          "  --warm-start           train each new autoencoder from the previous weights\n"
          "  --always-replace       use every new autoencoder, even one that reconstructs the\n"
          "                         observations worse than the current one\n"
          "  --pretrain-epochs N    per layer pair (default 100)\n"
          "  --pretrain-epochs-local N  instead, for the receptive-field pairs (default 30;\n"
          "                         -1: --pretrain-epochs)\n"
          "  --candidates N         autoencoders per generation from different initial\n"
          "                         weights, the best reconstruction kept (default 1)\n"
          "  --finetune-epochs N    (default 800)\n"
          "  --finetune-delta-max D largest RProp step in fine-tuning (default 0.001)\n"
          "  --threads N            (default 0: one per processor)\n"
          "  --approximator A       grid (default), irregular, kernel\n"
          "  --grid N               cells per feature dimension (default 20)\n"
          "  --centres K            irregular grid: k-means centres (default 400)\n"
          "  --gamma G              discount (default 0.95)\n"
          "  --unhit zero|nearest   a (cell, action) without data: Q_0 = 0 (the paper's, for the\n"
          "                         noise-free proof of concept) or the nearest cell's (default)\n"
          "  --no-transfer          FQI from Q = 0 after a new encoder (default: transfer Q)\n"
          "  --seed S               autoencoder weights and k-means (default 1)\n",
          f);
}
