/* dfq_trainer_options.h: the DFQ-loop options of dfq-trainer and dfq-log (replay), parsed
 * once for both, and the loop configuration they give. */
#ifndef DFQ_TRAINER_OPTIONS_H
#define DFQ_TRAINER_OPTIONS_H

#include <stdio.h>

#include "dfq_loop.h"

typedef struct trainer_loop_options {
    const char *topology;
    long first_training, threads, grid, centres, seed;
    long pretrain_epochs, pretrain_local, finetune_epochs, candidates;
    double gamma, finetune_delta_max;
    int transfer, warm_start, always_replace, approximator, unhit;
} trainer_loop_options;

/* The defaults (those of the library's dfq_autoencoder_config_default for the training). */
void trainer_loop_options_default(trainer_loop_options *o);
/* Takes argv[*i] if it is a DFQ-loop option (and its value, advancing *i): 1 taken, 0 not
 * one of them, 2 a usage error (printed as "PROGRAM: ..."). */
int trainer_loop_option(const char *program, int argc, char **argv, int *i, trainer_loop_options *o);
/* The configuration; DFQ_ERR_INVALID for a topology name too long. */
int trainer_loop_configure(const trainer_loop_options *o, dfq_loop_config *c);
/* The options' lines of --help. */
void trainer_loop_usage(FILE *f);

#endif
