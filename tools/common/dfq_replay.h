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
 * ends with its candidate, installed as final (the same models and results). */
#ifndef DFQ_REPLAY_H
#define DFQ_REPLAY_H

#include <stddef.h>

#include "dfq_loop.h"
#include "dfq_net.h"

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

#endif
