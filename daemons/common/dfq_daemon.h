/* dfq_daemon.h: the small pieces every DFQ daemon shares: a stop flag set by SIGINT and
 * SIGTERM, the time in microseconds, a loop over lcm_handle_timeout with a periodic tick,
 * screening of received raw messages (size limit, type fingerprint), the drop counting and
 * status-request handling every subscription shares, and the counters that fill a
 * dfq_status_t. */
#ifndef DFQ_DAEMON_H
#define DFQ_DAEMON_H

#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

/* Microseconds since the Unix epoch (CLOCK_REALTIME), the `utime` of every message. */
int64_t dfq_daemon_utime_now(void);
/* Microseconds of a monotonic clock, for intervals. */
int64_t dfq_daemon_monotonic_us(void);
/* Sleeps us microseconds (nothing if us <= 0), going on after a signal handler ran. */
void dfq_daemon_sleep_us(int64_t us);

/* Installs SIGINT and SIGTERM handlers that only set the stop flag (and ignores SIGPIPE).
 * Returns 0 or -1 (errno set). */
int dfq_daemon_install_signals(void);
/* 1 once SIGINT/SIGTERM arrived or dfq_daemon_request_stop() was called. */
int dfq_daemon_stop_requested(void);
void dfq_daemon_request_stop(void);
/* How many SIGINT/SIGTERM arrived (a second one may mean "now"). */
int dfq_daemon_signals(void);

/* Called about every tick_us microseconds from dfq_daemon_run(); a non-zero return stops
 * the loop and becomes run's return value. */
typedef int (*dfq_daemon_tick_fn)(void *user);

/* Handles LCM messages until the stop flag is set, calling tick (may be NULL) every
 * tick_us microseconds (and once at the start). Returns 0 after a stop request, the tick's
 * non-zero value, or DFQ_ERR_LCM if lcm_handle_timeout fails. */
int dfq_daemon_run(lcm_t *lcm, int64_t tick_us, dfq_daemon_tick_fn tick, void *user);

/* Messages LCM may hold for one subscription before the daemon's handler has seen them. LCM
 * drops what does not fit (its default is 30) before the handler runs, so nothing counts it:
 * a flood of bad messages during a short stall (a disk sync, an evaluation) would push out
 * good ones uncounted. 4000 covers about 2 s of a 20 000 messages/s flood spread over the
 * channels (test daemons_flood); LCM keeps one buffer per queued message. */
#define DFQ_DAEMON_QUEUE_CAPACITY 4000

/* Counters of one daemon; they map one to one onto dfq_status_t. */
typedef struct dfq_daemon_counters {
    int64_t start_us;   /* dfq_daemon_monotonic_us() at start */
    int64_t received, published;
    int64_t dropped_malformed, dropped_oversized, dropped_out_of_sequence, unknown;
} dfq_daemon_counters;

void dfq_daemon_counters_init(dfq_daemon_counters *c);

/* The verdict on a raw message before it is decoded. */
typedef enum dfq_daemon_screen {
    DFQ_SCREEN_OK = 0,
    DFQ_SCREEN_OVERSIZED, /* more than max_bytes: counted in dropped_oversized */
    DFQ_SCREEN_UNKNOWN,   /* shorter than a fingerprint or another type's: counted in unknown */
} dfq_daemon_screen;

/* Counts the message as received and screens it: size first, then the 8-byte big-endian
 * LCM fingerprint against `hash` (the type's __dfq_X_t_get_hash()). Counts the drops. */
dfq_daemon_screen dfq_daemon_screen_message(dfq_daemon_counters *c, const lcm_recv_buf_t *rbuf,
                                            size_t max_bytes, int64_t hash);

/* The skeleton of every subscription handler of every daemon, one screening and counting
 * path: dfq_daemon_accept screens a raw message (dfq_daemon_screen_message) and logs a drop;
 * then the handler decodes through a view of daemons/protocol (dfq_proto.h) and drops what
 * the view refuses or the daemon judges impossible (dfq_daemon_drop_malformed) or stale
 * (dfq_daemon_drop_out_of_sequence). Logs are rate-limited, "dfq-DAEMON: ...". */
int dfq_daemon_accept(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf, const char *channel,
                      size_t max_bytes, int64_t hash);
void dfq_daemon_drop_malformed(dfq_daemon_counters *c, const char *daemon, const char *channel, const char *why);
void dfq_daemon_drop_out_of_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                     const char *why);

/* The largest status_request_t a daemon decodes. */
#define DFQ_DAEMON_MAX_STATUS_REQUEST_BYTES 1024

/* The status-request handler every daemon shares: accepts the message (at most
 * DFQ_DAEMON_MAX_STATUS_REQUEST_BYTES), decodes it through dfq_proto_parse_status_request
 * (never lcm-gen's decoder: a negative string length made it memcpy gigabytes) and counts a
 * malformed one. Returns 1 and sets *request_id if the request asks `daemon` for its status
 * (names it, or names none), else 0. */
int dfq_daemon_status_request_for(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                                  const char *channel, int64_t *request_id);

/* Fills msg from the counters; `daemon` and `detail` are borrowed (not copied) and must
 * outlive the message's use. `episode`/`step` are the daemon's current position. */
void dfq_daemon_fill_status(const dfq_daemon_counters *c, const char *daemon, const char *detail,
                            int64_t episode, int32_t step, dfq_status_t *msg);

/* Rate-limited logging to stderr ("dfq-NAME: message"): the first 20 reports of a kind,
 * then every 1000th; `count` is the running count of that kind. */
void dfq_daemon_log_drop(const char *daemon, int64_t count, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#endif
