/* dfq_trainer_run.h: a trainer's run folder and one update of the DFQ loop, for the daemon
 * and for dfq-log replay: the folder's files (models/, updates.csv, trainer-config.txt), an
 * update that writes the models of its generation and models/latest.dfq, and the progress
 * and update lines it prints. */
#ifndef DFQ_TRAINER_RUN_H
#define DFQ_TRAINER_RUN_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "dfq_loop.h"
#include "dfq_train_meter.h"

/* The run folder and where its messages go. */
typedef struct trainer_run {
    const char *program; /* prefix of every message, e.g. "dfq-trainer" */
    const char *dir;
    char dir_models[4096], path_log[4096], path_updates[4096];
    FILE *updates_csv;   /* NULL until trainer_run_open_updates */
    int refit_column;    /* updates.csv has the last column "refitted" */
    int finetune_column; /* updates.csv has the column "finetune_epochs" (not in runs of older
                            builds, which a resume continues with their own columns) */
    int quiet;           /* no progress or update lines */
    dfq_train_meter meter; /* the progress lines of a long training (the worker's) */
} trainer_run;

/* What one update gives (the worker hands it to the LCM thread). */
typedef struct trainer_update {
    int rc;
    int64_t seq; /* the update covers the transitions up to it */
    dfq_loop_report rep;
    uint8_t *model;
    size_t model_size;
    double seconds_total;
    char why[4200]; /* a failed model file: "cannot write PATH: the system's reason" */
} trainer_update;

/* DIR/NAME into buf; -1 if it does not fit. */
int trainer_join(char *buf, size_t size, const char *dir, const char *name);
/* The reason of a failure RC of a file operation: the system's (errno, cleared before the
 * operation) for DFQ_ERR_IO, e.g. "No space left on device". */
const char *trainer_io_reason(int rc);

/* Creates the run folder DIR and DIR/models (if needed) and sets the paths. A folder that
 * holds a run of dfq-experiment (its options.txt) is refused, and when fresh (a replay, which
 * writes every file anew) one that holds a trainer's run too (updates.csv, trainer-config.txt,
 * transitions.lcmlog, models). Prints why not; returns 0, 1 (cannot create or write in it) or
 * 2 (a path too long, a folder refused). */
int trainer_run_open(trainer_run *r, const char *program, const char *dir, int quiet, int fresh);
/* Opens updates.csv, truncated or appended to (its header when it is new). A new file gets a
 * last column "refitted" (1: the update refitted the approximator's geometry within the
 * generation) when with_refit (the loop's refit_growth > 0); an existing one keeps the
 * columns of its header. DFQ_ERR_IO. */
int trainer_run_open_updates(trainer_run *r, int truncate_it, int with_refit);
/* Writes trainer-config.txt: the loop's configuration and the update mode UPDATES as key=value
 * lines. With check, an existing file must hold the same (else every difference is printed
 * and 2 returned, unless force: then it is rewritten). 0, 1 (cannot write) or 2. */
int trainer_run_write_config(const trainer_run *r, const dfq_loop_config *c, const char *updates, int check,
                             int force);
void trainer_run_close(trainer_run *r);

/* Makes the loop's autoencoder training print its stages to r (unless quiet) and stop when
 * the daemon is asked to stop (dfq_daemon_stop_requested). */
void trainer_watch_training(dfq_loop_config *c, trainer_run *r);
/* Adds a stored transition (its logged bytes) to the loop. */
int trainer_add_transition(dfq_loop *loop, const uint8_t *raw, size_t size);
/* An update of the loop over what it holds and its model, and the files it leaves: the
 * autoencoder and first model of a new generation, models/latest.dfq. u->why describes a
 * failed file. */
int trainer_run_update(const trainer_run *r, dfq_loop *loop, int64_t seq, trainer_update *u);
/* Records update UPDATE (model MODEL_ID, its file CRC) in updates.csv and prints its line. */
void trainer_run_record(const trainer_run *r, int64_t update, int64_t model_id, const trainer_update *u,
                        uint32_t crc);

#endif
