/* dfq_loop_options.c: the DFQ loop's options (see dfq_loop_options.h): its own two tables
 * around the autoencoder's (tools/common/dfq_autoencoder_options.c). Ranges as the programs
 * checked them before the table existed. */
#include "dfq_loop_options.h"

#include <string.h>

#include "dfq_autoencoder_options.h"

const dfq_opt_choice dfq_loop_approximator_choices[] = {
    {"grid", DFQ_APPROX_GRID}, {"irregular", DFQ_APPROX_IRREGULAR}, {"kernel", DFQ_APPROX_KERNEL},
    {NULL, 0}};
static const dfq_opt_choice accept_rules[] = {
    {"reconstruction", DFQ_LOOP_ACCEPT_RECONSTRUCTION}, {"residual", DFQ_LOOP_ACCEPT_RESIDUAL},
    {"trial", DFQ_LOOP_ACCEPT_TRIAL}, {NULL, 0}};
const dfq_opt_choice dfq_loop_unhit_choices[] = {
    {"nearest", DFQ_UNHIT_NEAREST}, {"zero", DFQ_UNHIT_ZERO}, {NULL, 0}};

#define C dfq_loop_config
static const dfq_opt before_autoencoder[] = {
    DFQ_OPT_TEXT_ENTRY(C, topology, "topology", "T", "autoencoder topology"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, first_training, "first-training", 1, 100000000, "N",
                      "observations before the first autoencoder"),
};

static const dfq_opt after_autoencoder[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, candidates, "candidates", 1, 64, "N",
                      "autoencoders per generation from different initial\n"
                      "weights, the best reconstruction kept"),
    DFQ_OPT_FLAG_ENTRY(C, warm_start, "warm-start",
                       "train each new autoencoder from the previous weights"),
    DFQ_OPT_UNFLAG_ENTRY(C, keep_better, "always-replace",
                         "use every new autoencoder, even one that reconstructs\n"
                         "the observations worse than the current one"),
    DFQ_OPT_CHOICE_ENTRY(C, accept, "accept", accept_rules, "reconstruction|residual|trial",
                         "which new autoencoder replaces the current one: one that\n"
                         "reconstructs the observations better (see --always-\n"
                         "replace), or one whose feature space gives a lower FQI\n"
                         "Bellman residual on held-out stored transitions, or\n"
                         "(trial) one that reconstructs better, on trial: if its\n"
                         "first training episodes' mean return falls short of the\n"
                         "previous space's before it, the previous space is back"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, holdout, "holdout", 0.01, 0.9, "F",
                      "--accept residual: the fraction of transitions held out"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, trial_episodes, "trial-episodes", 1, 100000, "T",
                      "--accept trial: the training episodes of a trial, and\n"
                      "at most as many before it, compared"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, trial_margin, "trial-margin", -1000000, 1000000, "M",
                      "--accept trial: revert if the trial's mean return is\n"
                      "below the one before by more than M"),
    DFQ_OPT_CHOICE_ENTRY(C, approximator, "approximator", dfq_loop_approximator_choices, "grid|irregular|kernel",
                         "the Q-function's approximator"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, grid_cells, "grid", 1, 4096, "N",
                      "grid: cells per feature dimension"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, irregular_centres, "centres", 1, 1000000, "K",
                      "irregular grid: k-means centres"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, kernel_bandwidth, "bandwidth", 1e-4, 10, "B",
                      "kernel: the Gaussian's width, a fraction of the\n"
                      "codes' largest extent"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, refit_growth, "refit-growth", 0, 1000, "F",
                      "refit the approximator's cells to the current codes\n"
                      "within a generation whenever the observations exceed\n"
                      "F x those at the last fit (F >= 1; 0 = off; irregular:\n"
                      "k-means warm-started from its centres; not yet measured)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, fqi.gamma, "gamma", 0, 1, "G", "discount"),
    DFQ_OPT_CHOICE_ENTRY(C, unhit, "unhit", dfq_loop_unhit_choices, "zero|nearest",
                         "what a (cell, action) without data holds: the nearest\n"
                         "cell's value, or Q_0 = 0 (the paper's optimistic start)"),
    DFQ_OPT_UNFLAG_ENTRY(C, transfer, "no-transfer",
                         "FQI from Q = 0 after a new encoder (default: transfer Q)"),
    DFQ_OPT_FLAG_ENTRY(C, velocity, "velocity",
                       "state features (z_t, z_t - z_{t-1}): codes and their change"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, C, frames, "frames", 1, 2, "N",
                      "the autoencoder's input: 1 image, or 2: the episode's\n"
                      "previous and current image stacked vertically (the\n"
                      "topology takes W x 2H; the agent acts on the same\n"
                      "pairs; not yet measured)"),
};
#undef C

size_t dfq_loop_options_groups(dfq_loop_config *cfg, dfq_opt_group *groups)
{
    static const char title[] = "DFQ loop";
    groups[0] = (dfq_opt_group){title, before_autoencoder, DFQ_OPT_COUNT(before_autoencoder), cfg};
    groups[1] = dfq_autoencoder_options_group(title, &cfg->autoencoder);
    groups[2] = (dfq_opt_group){title, after_autoencoder, DFQ_OPT_COUNT(after_autoencoder), cfg};
    return DFQ_LOOP_OPTION_GROUPS;
}

const dfq_opt *dfq_loop_option(const char *name)
{
    const dfq_opt *tables[] = {before_autoencoder, after_autoencoder};
    const size_t counts[] = {DFQ_OPT_COUNT(before_autoencoder), DFQ_OPT_COUNT(after_autoencoder)};
    for (size_t t = 0; t < 2; t++)
        for (size_t i = 0; i < counts[t]; i++)
            if (!strcmp(tables[t][i].name, name))
                return &tables[t][i];
    return NULL;
}
