/* dfq_trainer_options.c: --threads and --seed of dfq-trainer and dfq-log
 * (dfq_trainer_options.h). */
#include "dfq_trainer_options.h"

#define C dfq_loop_config
static const dfq_opt training_options[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, C, autoencoder.threads, "threads", 0, 256, "N",
                      "training threads (0: one per processor)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_U64, C, seed, "seed", 0, 2147483647.0, "S", "autoencoder weights and k-means"),
};
#undef C

dfq_opt_group trainer_training_group(dfq_loop_config *cfg)
{
    return (dfq_opt_group){"Training", training_options, DFQ_OPT_COUNT(training_options), cfg};
}
