/* dfq_obslog.h: LCM event logs of dfq_observation_t (the lcm_eventlog_* file format, so
 * lcm-logplayer can replay them): the data-set tool writes them, the training tools and
 * tests read them whole into memory. */
#ifndef DFQ_OBSLOG_H
#define DFQ_OBSLOG_H

#include <stddef.h>
#include <stdint.h>

#include "lcmtypes/dfq_observation_t.h"

typedef struct dfq_obslog {
    size_t count;       /* observations read */
    int width, height;  /* of every observation (the first one's; others are skipped) */
    uint8_t *pixels;    /* count * width * height, image after image, row 0 at the top */
    double *states;     /* count * 2: true (x, y), evaluation only; NaN where not known */
    size_t malformed;   /* events on the channel that were skipped: undecodable, an
                           inconsistent size, or another image size than the first */
    size_t damaged_regions, damaged_bytes; /* damage in the file (dfq_eventlog_scan) */
} dfq_obslog;

/* Reads every observation on `channel` (NULL: DFQ_CHANNEL_OBSERVATION) of the LCM log at
 * path (through dfq_eventlog_scan: damaged regions are skipped and counted in *out);
 * events on other channels are ignored. Returns 0, the operating system's reason if the file
 * cannot be read (dfq_error_from_errno: DFQ_ERR_NOT_FOUND, DFQ_ERR_IS_DIRECTORY for a
 * folder, ...), DFQ_ERR_NOT_A_LOG, DFQ_ERR_EMPTY if it holds no valid observation, or
 * DFQ_ERR_NOMEM. *out is always initialised, also on failure (the counts
 * are kept), so dfq_obslog_free(out) is always safe. */
int dfq_obslog_read(const char *path, const char *channel, dfq_obslog *out);
/* dfq_obslog_read for a tool that needs every observation of the log: a file that cannot be
 * read or holds bytes in no whole event (truncated, corrupt) is refused. 0, or prints
 * "PROGRAM: cannot read observations from PATH: REASON" or "PROGRAM: PATH is damaged: N bytes
 * in R regions are no whole LCM event (...)" on stderr and returns 1 (*out freed). */
int dfq_obslog_read_whole(const char *program, const char *path, const char *channel, dfq_obslog *out);
/* Frees the arrays of a log filled by dfq_obslog_read and zeroes it; NULL is allowed. */
void dfq_obslog_free(dfq_obslog *log);

/* Decodes an observation_t from untrusted bytes. Unlike the bare generated decoder it checks
 * num_pixels (1..MAX_PIXELS, and no more than the bytes at hand) before anything is allocated
 * and frees what a failed decode allocated. Returns 0 (free msg with
 * dfq_observation_t_decode_cleanup) or DFQ_ERR_MALFORMED (nothing to free). */
int dfq_obslog_decode(const void *data, size_t size, dfq_observation_t *msg);

typedef struct dfq_obslog_writer dfq_obslog_writer;

/* Creates (truncates) an LCM log at path for writing. Returns 0 and *out, the operating
 * system's reason (dfq_error_from_errno) or DFQ_ERR_NOMEM (then *out is NULL). */
int dfq_obslog_writer_open(const char *path, dfq_obslog_writer **out);
/* Appends msg on channel (NULL: DFQ_CHANNEL_OBSERVATION), timestamped with msg->utime.
 * Returns 0, DFQ_ERR_MALFORMED if msg cannot be encoded, DFQ_ERR_NOMEM or DFQ_ERR_IO. */
int dfq_obslog_writer_write(dfq_obslog_writer *w, const char *channel,
                            const dfq_observation_t *msg);
/* Appends an already encoded event as is (tests use it to plant bad events). */
int dfq_obslog_writer_write_raw(dfq_obslog_writer *w, const char *channel, int64_t timestamp,
                                const void *data, int32_t size);
/* Flushes, closes and frees the writer; returns 0 or DFQ_ERR_IO if the data did not reach
 * the file (the reason's code: DFQ_ERR_NO_SPACE ...). NULL is allowed (returns 0). */
int dfq_obslog_writer_close(dfq_obslog_writer *w);

#endif
