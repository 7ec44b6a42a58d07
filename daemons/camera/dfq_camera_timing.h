/* dfq_camera_timing.h: the timing records of dfq-camera: for every paired observation the
 * pairing delay (drawn signal -> frame), the frame-to-action latency (capture -> the agent's
 * action_t) and the cycle (capture of step k -> capture of step k + 1), split by whether the
 * trainer was training; their medians and 99th percentiles (the status detail, stderr and
 * --stats) and every record as CSV (--timing). */
#ifndef DFQ_CAMERA_TIMING_H
#define DFQ_CAMERA_TIMING_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* One paired observation's timing (microseconds; -1: not measured). */
typedef struct dfq_camera_record {
    int64_t utime, episode;
    int32_t step;
    int64_t pair_us, latency_us, cycle_us;
    int busy; /* trainer training: 1, idle: 0, unknown: -1 */
} dfq_camera_record;

typedef enum { DFQ_TIMING_PAIR = 0, DFQ_TIMING_LATENCY = 1, DFQ_TIMING_CYCLE = 2 } dfq_camera_timing_field;

typedef struct dfq_camera_timing {
    dfq_camera_record *rec;
    size_t nrec, caprec;
} dfq_camera_timing;

/* Appends a record (best effort: dropped when memory runs out). */
void dfq_camera_timing_add(dfq_camera_timing *t, const dfq_camera_record *r);
/* Median and 99th percentile (nearest rank) and mean, in ms, of a field over the records
 * with busy == want (want -2: all); returns the count (0: the figures are NaN). */
size_t dfq_camera_timing_percentiles(const dfq_camera_timing *t, dfq_camera_timing_field field, int want,
                                     double *median_ms, double *p99_ms, double *mean_ms);
/* The summary lines of every field, all records and split by the trainer's state. */
void dfq_camera_timing_write_summary(const dfq_camera_timing *t, FILE *f);
/* Every record as CSV; empty fields were not measured. 0, or -1 (errno set). */
int dfq_camera_timing_write_csv(const dfq_camera_timing *t, const char *path);
void dfq_camera_timing_free(dfq_camera_timing *t);

#endif
