/* dfq_daemon.c: signals, clocks, the lcm_handle_timeout loop, message screening, drop
 * counting, the status-request handler and status counters shared by the daemons (see
 * dfq_daemon.h). */
#include "dfq_daemon.h"

#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "dfq_error.h"
#include "dfq_proto.h"

static volatile sig_atomic_t stop_flag = 0, signals_seen = 0;

static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
    if (signals_seen < 100)
        signals_seen++;
}

int64_t dfq_daemon_utime_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int64_t dfq_daemon_monotonic_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

void dfq_daemon_sleep_us(int64_t us)
{
    if (us <= 0)
        return;
    struct timespec ts = {(time_t)(us / 1000000), (long)(us % 1000000) * 1000};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR)
        ;
}

int dfq_daemon_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGINT, &sa, NULL) || sigaction(SIGTERM, &sa, NULL))
        return -1;
    signal(SIGPIPE, SIG_IGN);
    return 0;
}

int dfq_daemon_stop_requested(void)
{
    return stop_flag != 0;
}

void dfq_daemon_request_stop(void)
{
    stop_flag = 1;
}

int dfq_daemon_signals(void)
{
    return signals_seen;
}

int dfq_daemon_run(lcm_t *lcm, int64_t tick_us, dfq_daemon_tick_fn tick, void *user)
{
    int64_t next_tick = dfq_daemon_monotonic_us();
    while (!stop_flag) {
        int64_t now = dfq_daemon_monotonic_us();
        if (tick && now >= next_tick) {
            int rc = tick(user);
            if (rc)
                return rc;
            next_tick = now + (tick_us > 0 ? tick_us : 1000000);
        }
        int64_t wait_ms = tick ? (next_tick - now + 999) / 1000 : 100;
        if (wait_ms < 1)
            wait_ms = 1;
        if (wait_ms > 100) /* wake up often enough to notice a stop request */
            wait_ms = 100;
        int rc = lcm_handle_timeout(lcm, (int)wait_ms);
        if (rc < 0 && !stop_flag && errno != EINTR)
            return DFQ_ERR_LCM;
    }
    return 0;
}

void dfq_daemon_counters_init(dfq_daemon_counters *c)
{
    memset(c, 0, sizeof *c);
    c->start_us = dfq_daemon_monotonic_us();
}

dfq_daemon_screen dfq_daemon_screen_message(dfq_daemon_counters *c, const lcm_recv_buf_t *rbuf,
                                            size_t max_bytes, int64_t hash)
{
    c->received++;
    if (rbuf->data_size > max_bytes) {
        c->dropped_oversized++;
        return DFQ_SCREEN_OVERSIZED;
    }
    if (rbuf->data_size < 8) {
        c->unknown++;
        return DFQ_SCREEN_UNKNOWN;
    }
    const uint8_t *b = rbuf->data;
    uint64_t fp = 0;
    for (int i = 0; i < 8; i++)
        fp = (fp << 8) | b[i];
    if (fp != (uint64_t)hash) {
        c->unknown++;
        return DFQ_SCREEN_UNKNOWN;
    }
    return DFQ_SCREEN_OK;
}

int dfq_daemon_accept(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf, const char *channel,
                      size_t max_bytes, int64_t hash)
{
    dfq_daemon_screen v = dfq_daemon_screen_message(c, rbuf, max_bytes, hash);
    if (v == DFQ_SCREEN_OVERSIZED)
        dfq_daemon_log_drop(daemon, c->dropped_oversized, "dropped an oversized message on %s (%u bytes)", channel,
                            (unsigned)rbuf->data_size);
    else if (v == DFQ_SCREEN_UNKNOWN)
        dfq_daemon_log_drop(daemon, c->unknown, "dropped a message of an unknown type on %s (%u bytes)", channel,
                            (unsigned)rbuf->data_size);
    return v == DFQ_SCREEN_OK;
}

void dfq_daemon_drop_malformed(dfq_daemon_counters *c, const char *daemon, const char *channel, const char *why)
{
    c->dropped_malformed++;
    dfq_daemon_log_drop(daemon, c->dropped_malformed, "dropped a malformed message on %s: %s", channel, why);
}

void dfq_daemon_drop_out_of_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                     const char *why)
{
    c->dropped_out_of_sequence++;
    dfq_daemon_log_drop(daemon, c->dropped_out_of_sequence, "dropped an out-of-sequence message on %s: %s", channel,
                        why);
}

int dfq_daemon_status_request_for(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                                  const char *channel, int64_t *request_id)
{
    *request_id = 0;
    if (!dfq_daemon_accept(c, daemon, rbuf, channel, DFQ_DAEMON_MAX_STATUS_REQUEST_BYTES,
                           __dfq_status_request_t_get_hash()))
        return 0;
    dfq_proto_status_request r;
    if (dfq_proto_parse_status_request(rbuf->data, rbuf->data_size, &r) != 0) {
        dfq_daemon_drop_malformed(c, daemon, channel, "cannot decode");
        return 0;
    }
    *request_id = r.request_id;
    return r.daemon[0] == 0 || strcmp(r.daemon, daemon) == 0;
}

void dfq_daemon_fill_status(const dfq_daemon_counters *c, const char *daemon, const char *detail,
                            int64_t episode, int32_t step, dfq_status_t *msg)
{
    memset(msg, 0, sizeof *msg);
    msg->utime = dfq_daemon_utime_now();
    msg->daemon = (char *)daemon;
    msg->pid = (int32_t)getpid();
    msg->uptime_us = dfq_daemon_monotonic_us() - c->start_us;
    msg->received = c->received;
    msg->published = c->published;
    msg->dropped_malformed = c->dropped_malformed;
    msg->dropped_oversized = c->dropped_oversized;
    msg->dropped_out_of_sequence = c->dropped_out_of_sequence;
    msg->unknown = c->unknown;
    msg->episode = episode;
    msg->step = step;
    msg->detail = (char *)(detail ? detail : "");
}

void dfq_daemon_log_drop(const char *daemon, int64_t count, const char *fmt, ...)
{
    if (count > 20 && count % 1000 != 0)
        return;
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "dfq-%s: ", daemon);
    vfprintf(stderr, fmt, ap);
    if (count >= 20)
        fprintf(stderr, " (%lld so far; further reports every 1000th)", (long long)count);
    fputc('\n', stderr);
    va_end(ap);
}
