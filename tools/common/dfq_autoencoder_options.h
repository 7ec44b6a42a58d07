/* dfq_autoencoder_options.h: the options of an autoencoder's training (dfq_autoencoder_config),
 * the one list of them for every program that trains one: dfq-train-ae, dfq-evaluate, and
 * through the DFQ loop's options (dfq_loop_options.h) dfq-experiment, dfq-trainer, ... Each
 * table is a group of its own over the program's dfq_autoencoder_config; fill that with
 * dfq_autoencoder_config_default (or the program's own defaults) before parsing. */
#ifndef DFQ_AUTOENCODER_OPTIONS_H
#define DFQ_AUTOENCODER_OPTIONS_H

#include "dfq_autoencoder.h"
#include "dfq_options.h"

/* --pretrain-epochs, --pretrain-epochs-local, --finetune-epochs and --finetune-delta-max,
 * which bounds the fine-tuning's steps: delta_max, and delta0 lowered to it if it is larger
 * (dfq_rprop_config_bound); the stopping rules (dfq_train_stop): --finetune-stop,
 * --finetune-patience, --finetune-min-epochs, --pretrain-stop, --pretrain-patience. Every
 * program that trains an autoencoder takes these. */
dfq_opt_group dfq_autoencoder_options_group(const char *title, dfq_autoencoder_config *cfg);

/* --rprop (the variant of pre-training and fine-tuning alike), --delta0 (pre-training's
 * initial step) and --finetune-delta0: for the programs that let RProp itself be chosen. */
dfq_opt_group dfq_autoencoder_rprop_group(const char *title, dfq_autoencoder_config *cfg);

/* 0 if each phase's initial step lies within its bounds; else 2 (a usage error), the steps
 * named on stderr after "program: ". */
int dfq_autoencoder_options_check(const char *program, const dfq_autoencoder_config *cfg);

/* Checks --topology before anything is made: 0 if it makes an autoencoder (the check of
 * dfq_autoencoder_create: dfq_topology_parse and the layers), with *inputs (may be NULL) its
 * number of inputs; else 2 (a usage error) with "program: bad --topology 'T': REASON" on
 * stderr, 1 out of memory. */
int dfq_autoencoder_topology_check(const char *program, const char *topology, size_t *inputs);

#endif
