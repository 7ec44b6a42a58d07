/* dfq_loop_options.h: the option table of the DFQ loop's configuration (dfq_loop_config:
 * autoencoder, approximator, FQI, re-training), the one list of these options for every
 * program that runs the loop (dfq-experiment, dfq-trainer, ...). Fill the structure with
 * dfq_loop_config_default before parsing: --help shows its values as the defaults. */
#ifndef DFQ_LOOP_OPTIONS_H
#define DFQ_LOOP_OPTIONS_H

#include "dfq_loop.h"
#include "dfq_options.h"

extern const dfq_opt dfq_loop_options[];
extern const size_t dfq_loop_options_count;

/* The group for dfq_opts: the table over the structure at `cfg`. */
dfq_opt_group dfq_loop_options_group(dfq_loop_config *cfg);

#endif
