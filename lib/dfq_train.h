/* dfq_train.h: full-batch training of a network with the RProp rule (paper §III-B).
 *
 * Each epoch computes the error and gradient over all samples (dfq_engine), then applies one
 * RProp update to the trainable layers. A progress callback sees every epoch and may stop
 * the training early.
 */
#ifndef DFQ_TRAIN_H
#define DFQ_TRAIN_H

#include <stddef.h>

#include "dfq_engine.h"
#include "dfq_rprop.h"

typedef struct dfq_train_progress {
    int stage, stages;   /* stage of a multi-stage training (e.g. pre-training layer k), 1-based */
    const char *stage_name;
    long epoch, epochs;  /* 1-based epoch of this stage and the stage's epoch count */
    double error;        /* error per sample (sum of squares) before this epoch's update */
    double elapsed;      /* seconds since the whole training started */
} dfq_train_progress;

/* Called after every epoch; a non-zero return stops the training (DFQ_OK is still returned,
 * with the epochs done so far). */
typedef int (*dfq_train_callback)(void *user, const dfq_train_progress *progress);

typedef struct dfq_train_config {
    dfq_rprop_config rprop;
    long epochs;
    int first_trainable;          /* layers below it keep their weights */
    dfq_train_callback progress;  /* may be NULL */
    void *user;
} dfq_train_config;

/* iRprop- with its defaults, 100 epochs, all layers trainable, no callback. */
void dfq_train_config_default(dfq_train_config *cfg);

/* Trains net (the engine's network) on inputs [count][n_in] towards targets [count][n_out]
 * (NULL: reconstruct the inputs). *final_error (may be NULL) is the error per sample after
 * the last update. `stage` describes this run to the callback (NULL: a single stage). */
int dfq_train_rprop(dfq_engine *engine, dfq_net *net, const dfq_train_config *cfg,
                    const float *inputs, const float *targets, size_t count,
                    const dfq_train_progress *stage, double *final_error);

/* Seconds on a monotonic clock, for progress reports. */
double dfq_train_clock(void);

#endif
