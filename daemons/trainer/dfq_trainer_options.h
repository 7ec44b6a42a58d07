/* dfq_trainer_options.h: the options of the trainer's training that the DFQ loop's shared table
 * (tools/common/dfq_loop_options) leaves to each program: --threads and --seed, over the same
 * dfq_loop_config. One table for dfq-trainer and dfq-log replay. */
#ifndef DFQ_TRAINER_OPTIONS_H
#define DFQ_TRAINER_OPTIONS_H

#include "dfq_loop.h"
#include "dfq_options.h"

/* The group for dfq_opts over the configuration at cfg (filled by dfq_loop_config_default). */
dfq_opt_group trainer_training_group(dfq_loop_config *cfg);

#endif
