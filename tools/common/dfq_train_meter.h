/* dfq_train_meter.h: the progress lines of a long training (dfq_train_progress, from the
 * library's training callbacks), one home for every program that trains: a line every
 * `interval` seconds, and where asked at each stage's last epoch, with the stage's
 * estimated time left. */
#ifndef DFQ_TRAIN_METER_H
#define DFQ_TRAIN_METER_H

#include <stddef.h>

#include "dfq_train.h"

typedef struct dfq_train_meter {
    double interval;    /* seconds between lines (within a stage or across) */
    int stage_ends;     /* 1: a line at each stage's last epoch as well */
    double last_line;   /* elapsed at the last line */
    double prev_elapsed; /* the last progress taken: its elapsed time and epoch (a new */
    long prev_epoch;     /* training runs time or epochs of a stage backwards) */
    double stage_start; /* elapsed at the current stage's first epoch seen */
    long stage_epoch;   /* that epoch */
    int stage;          /* the current stage (0: none seen yet) */
} dfq_train_meter;

/* A meter that has printed nothing yet. */
void dfq_train_meter_init(dfq_train_meter *m, double interval, int stage_ends);

/* Takes the progress of one epoch (an elapsed time below the last progress's, or the same
 * stage at an epoch not after the last one's, starts a new training: the meter begins again);
 * 1 if it deserves a line (the interval has passed since the
 * last one, the stage's last epoch with stage_ends, or force), written into buf[size]:
 * "[NAME k/n] epoch e/E  error x  elapsed t s  stage eta s" (no newline; the estimate from the
 * stage's epochs seen so far, 0 before the second); else 0. */
int dfq_train_meter_line(dfq_train_meter *m, const dfq_train_progress *p, int force, char *buf,
                         size_t size);

#endif
