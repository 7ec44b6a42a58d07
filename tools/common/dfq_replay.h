/* dfq_replay.h: the feature spaces of an earlier run folder, to act with again
 * (dfq-experiment --encoders-from RUN): which change of feature space the update after each of
 * its episodes made, read from RUN/curve.csv, and the autoencoders it installed, from
 * RUN/models/autoencoder-genG.dfq (dfq_rundir_model_path). The changes:
 *   - the generation column counts up: the next generation's autoencoder came in; on trial
 *     (DFQ_LOOP_CHANGE_TRIAL) when the run's next change is a trial's end, else final;
 *   - it counts back down: a trial's revert (the candidate column -2);
 *   - the candidate column 2: a trial ended with the candidate final;
 *   - anything else (0, and -1: a candidate discarded) changes nothing.
 * A reverted candidate of generation G is read from autoencoder-genG-revertedK.dfq (K: the
 * how-manieth reverted candidate of G), or in a run folder written before those names from
 * autoencoder-genG.dfq if no later candidate of G overwrote it. A run ending inside a trial
 * ends with its candidate, installed as final (the same models and results). Also the check
 * that RUN's options are this run's where they must be, the updates replayed, and the lines
 * the tool prints about them. */
#ifndef DFQ_REPLAY_H
#define DFQ_REPLAY_H

#include <stddef.h>
#include <stdio.h>

#include "dfq_loop.h"
#include "dfq_net.h"
#include "dfq_options.h"

/* The change the update after one episode made. */
typedef struct dfq_replay_step {
    dfq_loop_change change;
    int generation; /* the generation after it */
    dfq_net *ae;    /* FINAL and TRIAL: the autoencoder installed (owned), else NULL */
    int reverted;   /* the K of its model file's name, 0 for autoencoder-genG.dfq */
} dfq_replay_step;

typedef struct dfq_replay {
    dfq_replay_step *steps; /* [n]: steps[k] after episode k + 1 */
    size_t n;
} dfq_replay;

/* Reads the run folder dir: its curve.csv and the autoencoders it installed, each of the
 * topology of `like`. 0; or prints "PROGRAM: ..." naming the file and returns 2 (a run
 * folder that cannot be replayed: a missing or unreadable file, a curve.csv that is not a
 * run's, a model of another topology) or 1 (out of memory). Nothing is held on failure. */
int dfq_replay_open(dfq_replay *rp, const char *program, const char *dir, const dfq_net *like);

/* The step after episode `episode` (1-based); beyond the run's last episode a step of
 * DFQ_LOOP_CHANGE_NONE at its last generation. */
dfq_replay_step dfq_replay_at(const dfq_replay *rp, long episode);

void dfq_replay_free(dfq_replay *rp);

/* Before the replay: the options of the run folder `run` (its options.txt at path, parsed as
 * this tool's into `its`; `parsed` the dfq_opts_parse result) must be this run's (`mine`) in
 * every option named in `same` (NULL-terminated: those that make the images, the feature
 * spaces and the random streams the same). 0, or prints "PROGRAM: --encoders-from RUN: PATH
 * is not a run's options" or "... its NAME (PATH) is not this run's ..." and returns 2. */
int dfq_replay_check_options(const char *program, const char *run, const char *path, int parsed,
                             const dfq_opts *mine, const dfq_opts *its, const char *const *same);

/* The update after episode `episode` as the replayed run made it (dfq_loop_update_given). */
int dfq_replay_update(const dfq_replay *rp, dfq_loop *loop, long episode, dfq_loop_report *rep);

/* The line on f of the change the update after episode `episode` made, now at `generation`,
 * after `prefix`: "new generation G, as after episode E of RUN", "generation G on trial ...",
 * "generation G stays (its trial kept) ..." or "back to generation G (the trial reverted)
 * ..."; nothing after an episode that changed nothing. */
void dfq_replay_print_step(FILE *f, const char *prefix, const dfq_replay *rp, long episode, int generation,
                           const char *run);

/* The line on f that says the run acts in the feature spaces of `run`: how many episodes and
 * its last generation. */
void dfq_replay_print_banner(FILE *f, const dfq_replay *rp, const char *run);

#endif
