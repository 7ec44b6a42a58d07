/* dfq_train.h: full-batch training of a network with the RProp rule (paper §III-B).
 *
 * Each epoch computes the error and gradient over all samples (dfq_engine), then applies one
 * RProp update to the trainable layers. A progress callback sees every epoch and may stop
 * the training early; so may a stopping rule (dfq_train_stop), off by default.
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

/* A rule that ends a training which has converged. E_e is the error of epoch e (before its
 * update, the one the epoch's gradient pass computes anyway: the rule costs no pass of its
 * own). After the update of epoch e, with e >= min_epochs and e > patience, the training
 * stops when E_e has fallen below E_{e - patience} by less than rel * E_{e - patience}
 * (a rise stops it too). So the weights are those after e epochs of the same training
 * without the rule, bit for bit. rel = 0: off, every epoch runs. */
typedef struct dfq_train_stop {
    double rel;      /* >= 0, finite; 0: off */
    long patience;   /* >= 1 when rel > 0 */
    long min_epochs; /* >= 0: never stops before this epoch */
} dfq_train_stop;

/* 0 if stop is usable (off, or rel > 0 finite with patience >= 1, min_epochs >= 0);
 * DFQ_ERR_INVALID otherwise. */
int dfq_train_stop_check(const dfq_train_stop *stop);

typedef struct dfq_train_config {
    dfq_rprop_config rprop;
    long epochs;
    int first_trainable;          /* layers below it keep their weights */
    dfq_train_callback progress;  /* may be NULL */
    void *user;
    dfq_train_stop stop;          /* all 0: off */
} dfq_train_config;

/* iRprop- with its defaults, 100 epochs, all layers trainable, no callback, no stopping
 * rule. */
void dfq_train_config_default(dfq_train_config *cfg);

/* Why a training ended. */
typedef enum dfq_train_end {
    DFQ_TRAIN_END_EPOCHS,    /* all cfg->epochs ran */
    DFQ_TRAIN_END_CONVERGED, /* the stopping rule ended it */
    DFQ_TRAIN_END_CALLBACK   /* the progress callback did */
} dfq_train_end;

typedef struct dfq_train_result {
    long epochs; /* updates done */
    dfq_train_end end;
} dfq_train_result;

/* Trains net (the engine's network) on inputs [count][n_in] towards targets [count][n_out]
 * (NULL: reconstruct the inputs). *final_error (may be NULL) is the error per sample after
 * the last update. `stage` describes this run to the callback (NULL: a single stage). */
int dfq_train_rprop(dfq_engine *engine, dfq_net *net, const dfq_train_config *cfg,
                    const float *inputs, const float *targets, size_t count,
                    const dfq_train_progress *stage, double *final_error);
/* The same, and the epochs done and why the training ended in *result (may be NULL). */
int dfq_train_rprop_run(dfq_engine *engine, dfq_net *net, const dfq_train_config *cfg,
                        const float *inputs, const float *targets, size_t count,
                        const dfq_train_progress *stage, double *final_error,
                        dfq_train_result *result);

/* Seconds on a monotonic clock, for progress reports. */
double dfq_train_clock(void);

#endif
