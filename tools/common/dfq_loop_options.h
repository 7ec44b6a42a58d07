/* dfq_loop_options.h: the options of the DFQ loop's configuration (dfq_loop_config:
 * autoencoder, approximator, FQI, re-training), the one list of these options for every
 * program that runs the loop (dfq-experiment, dfq-trainer, ...): the loop's own tables and,
 * between them, the autoencoder's (dfq_autoencoder_options.h, over cfg->autoencoder), all
 * under one heading in --help. Fill the structure with dfq_loop_config_default before
 * parsing: --help shows its values as the defaults. */
#ifndef DFQ_LOOP_OPTIONS_H
#define DFQ_LOOP_OPTIONS_H

#include <stddef.h>

#include "dfq_loop.h"
#include "dfq_options.h"

enum { DFQ_LOOP_OPTION_GROUPS = 3 };

/* The groups for dfq_opts over the structure at `cfg` into groups[DFQ_LOOP_OPTION_GROUPS];
 * returns their number. */
size_t dfq_loop_options_groups(dfq_loop_config *cfg, dfq_opt_group *groups);

/* The names of the approximators (dfq_approx_kind: grid, irregular, kernel) and of the rules
 * for unhit parameters (dfq_approx_unhit: nearest, zero), each list in the enum's order and
 * ended by {NULL, 0}: for the other programs that take the same choices (the benchmarks). */
extern const dfq_opt_choice dfq_loop_approximator_choices[];
extern const dfq_opt_choice dfq_loop_unhit_choices[];

/* The entry of the loop's own tables named `name` (not the autoencoder's), or NULL. */
const dfq_opt *dfq_loop_option(const char *name);

#endif
