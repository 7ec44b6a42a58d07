/* dfq_eventlog.h: LCM event logs that lose nothing: the one reader, recovery and sealed
 * writer of every log the project keeps (the trainer's transitions.lcmlog, the agent's spool;
 * lcm-logger's logs are read by the same scanner).
 *
 * The file format is LCM's (so lcm-logplayer replays our logs): events of a 28-byte header
 * (magic 0xEDA1DA01, event number, timestamp, channel length, data length; big-endian), the
 * channel name and the data. LCM's format carries no checksum, so every event we write is
 * followed by a seal, an event on DFQ_CHANNEL_LOG_SEAL holding a dfq_log_seal_t: the CRC-32 of
 * the event's bytes and a CRC-32 of the seal itself.
 *
 * Reading (dfq_eventlog_scan) walks the file once and judges each event:
 *   - intact, sealed: its seal follows and matches;
 *   - intact, unsealed (lcm-logger's logs, logs of earlier versions, or an event whose seal
 *     was damaged): its header is plausible and it ends where the next event's magic
 *     starts, or at the end of the file;
 *   - damaged otherwise (a sealed event whose seal disagrees, a header whose lengths do not
 *     fit, bytes that are no event at all): the damaged bytes form a region that ends at
 *     the next offset where an intact event starts (resynchronisation), so damage costs the
 *     damaged bytes only, never the events after them.
 * A damaged region that runs to the end of the file and starts with (a prefix of) the magic
 * is a torn tail: the last write was cut short by a crash. A non-empty file in which no
 * intact event is found (and that is not one torn event) is not an LCM log.
 *
 * In a log of sealed events, an event followed only by its seal cut short is the last append,
 * cut short before it was synced (so never acknowledged): it belongs to the torn tail. A seal
 * that does not check is a damaged region of its own; its event, judged by its framing, stays
 * (unsealed, which dfq-log check reports).
 *
 * Recovery (dfq_eventlog_recover, also run by dfq_eventlog_open) never discards a byte: it
 * copies every damaged region into a quarantine file beside the log
 * (LOG.damaged-N, with LOG.damaged-N.txt listing offset, length and kind of each region,
 * both synced) and only then removes them from the log: a torn tail by truncation, damage
 * in the middle by writing the intact events to LOG.recovering, syncing it and renaming it
 * over LOG. A file that is not an LCM log is refused and left untouched.
 */
#ifndef DFQ_EVENTLOG_H
#define DFQ_EVENTLOG_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* Longest channel name accepted in a log (LCM's own limit is 63). */
#define DFQ_EVENTLOG_MAX_CHANNEL 255
/* Damaged regions listed one by one in a report (all are counted). */
#define DFQ_EVENTLOG_LISTED 16

/* One intact event. channel and data point into the scanner's buffers: valid during the
 * callback only. */
typedef struct dfq_eventlog_event {
    const char *channel; /* NUL-terminated */
    int64_t number, timestamp;
    const uint8_t *data;
    size_t size;
    long offset;  /* of its header in the file */
    size_t bytes; /* it and its seal, in the file */
    int sealed;   /* 1: its seal matched */
} dfq_eventlog_event;

typedef struct dfq_eventlog_region {
    long offset, length;
    int torn; /* 1: the torn tail (an interrupted last write) */
} dfq_eventlog_region;

typedef struct dfq_eventlog_report {
    long size;          /* bytes of the file */
    long events;        /* intact events (seals not counted) */
    long sealed;        /* of which confirmed by their seal */
    long damaged;       /* damaged regions, the torn tail included */
    long damaged_bytes; /* their bytes */
    long torn_bytes;    /* bytes of the torn tail (0: none) */
    long good_end;      /* offset just after the last intact event */
    int64_t next_number; /* one past the highest event number seen (0 for an empty log) */
    dfq_eventlog_region region[DFQ_EVENTLOG_LISTED]; /* the first damaged regions */
    size_t listed;
} dfq_eventlog_report;

/* Called for every intact event in file order; a non-zero return stops the scan and is
 * returned by it. */
typedef int (*dfq_eventlog_fn)(void *user, const dfq_eventlog_event *ev);

/* Scans the log at path (read only). fn may be NULL; rep (may be NULL) gets the verdict.
 * Returns 0, fn's non-zero value, DFQ_ERR_IO (errno says why; a missing file too),
 * DFQ_ERR_NOT_A_LOG or DFQ_ERR_NOMEM. */
int dfq_eventlog_scan(const char *path, dfq_eventlog_fn fn, void *user, dfq_eventlog_report *rep);
/* The same over bytes in memory (for the fuzz target and tests). */
int dfq_eventlog_scan_buffer(const uint8_t *bytes, size_t n, dfq_eventlog_fn fn, void *user,
                             dfq_eventlog_report *rep);

/* Recovers the log at path in place as described above; a missing file is an empty log
 * (rep zeroed, 0). quarantine (may be NULL, cap bytes) gets the quarantine file's path, or
 * "" if nothing was damaged. Returns 0, DFQ_ERR_IO (errno), DFQ_ERR_NOT_A_LOG (the file
 * is left as it was) or DFQ_ERR_NOMEM. */
int dfq_eventlog_recover(const char *path, dfq_eventlog_report *rep, char *quarantine, size_t cap);

/* Writes to f, as "PROGRAM: PATH: ..." lines, the damaged regions of rep (nothing if there
 * are none) and, if quarantine is a path, where their bytes are kept. */
void dfq_eventlog_describe(FILE *f, const char *program, const char *path, const dfq_eventlog_report *rep,
                           const char *quarantine);

/* A sealed log open for appending. */
typedef struct dfq_eventlog dfq_eventlog;

/* Recovers path (dfq_eventlog_recover: rep, quarantine as there; both may be NULL) and
 * opens it for appending, creating it if needed. Returns 0 and *out, or the recovery's
 * error, DFQ_ERR_IO or DFQ_ERR_NOMEM (then *out is NULL). */
int dfq_eventlog_open(const char *path, dfq_eventlog **out, dfq_eventlog_report *rep, char *quarantine,
                      size_t cap);
/* dfq_eventlog_open that also hands every intact event to fn (in file order, as
 * dfq_eventlog_scan: the events the recovered log keeps), so that a program reads its log back
 * in the recovery's one pass. A non-zero return of fn stops it before anything is changed
 * and is returned. */
int dfq_eventlog_open_scan(const char *path, dfq_eventlog_fn fn, void *user, dfq_eventlog **out,
                           dfq_eventlog_report *rep, char *qname, size_t cap);
/* Appends an event and its seal (buffered: durable only after dfq_eventlog_sync).
 * DFQ_ERR_INVALID (a channel name that is empty, too long or not printable ASCII, data over
 * 2 GiB), DFQ_ERR_IO. */
int dfq_eventlog_append(dfq_eventlog *log, const char *channel, int64_t timestamp, const void *data,
                        size_t size);
/* fflush + fdatasync: every appended event is on disk when this returns 0. DFQ_ERR_IO. */
int dfq_eventlog_sync(dfq_eventlog *log);
/* Syncs and closes; returns the sync's result. NULL is allowed. */
int dfq_eventlog_close(dfq_eventlog *log);

#endif
