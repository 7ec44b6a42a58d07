/* dfq_probe.c: dfq-probe, the hostile-input probe of the daemons (test daemons_probe:
 * tests/test_daemons.sh probe; docs/reliability.md, "Hostile input: every daemon").
 * For each channel any daemon subscribes to it publishes, from a valid encoding of the
 * channel's own type, every kind of malformed datagram at once:
 *   empty and 1..7 bytes (no whole fingerprint); another fingerprint (one bit flipped);
 *   every cut (the fingerprint intact); the 32-bit values -16, -1, 0, INT32_MIN, INT32_MAX
 *   and 65536 written at every byte offset behind the fingerprint (every length field of the
 *   type negative, zero and huge); every NUL byte replaced by 'X' (strings without their
 *   terminator, one at a time and all at once); the valid message with trailing bytes; the
 *   fingerprint followed by pseudo-random garbage (16, 64, 200, 4000 bytes); the fingerprint
 *   followed by 1 MB (oversized for every channel but DFQ_MODEL).
 * Not one of them is a valid message of the channel, so every one is a drop in every daemon
 * that listens (a cut or value that happens to decode is judged by the daemon's checks).
 *
 *   dfq-probe --lcm-url URL [--channel NAME] [--status DAEMON,...] [--pause MS]
 *
 * Prints "sent CHANNEL COUNT" per channel (pausing MS milliseconds, default 200, after each
 * channel so that a crash points at it), then with --status asks every daemon for its status
 * and prints "status DAEMON received R malformed M oversized O out_of_sequence S unknown U"
 * for each named daemon; exits 1 if one of them does not answer within 3 s. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "bus_samples.h"
#include "bus_wait.h"
#include "dfq_channels.h"
#include "dfq_options.h"
#include "dfq_proto.h"
#include "lcmtypes/dfq_status_request_t.h"

#define BIG (1 << 20)
static uint8_t scratch[BIG + 64];

static int64_t mono_ms(void)
{
    return bus_wait_clock_us() / 1000;
}

static void sleep_ms(int ms)
{
    struct timespec d = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&d, NULL);
}

static long sent;
static void send_bytes(lcm_t *lcm, const char *name, const uint8_t *b, size_t n)
{
    if (lcm_publish(lcm, name, b, (unsigned)n) == 0)
        sent++;
    if (sent % 64 == 0)
        sleep_ms(2); /* let the daemons' sockets drain: the probe is about content, not rate */
}

static void put_be32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (24 - 8 * i));
}

/* Every hostile variant of ch (see the header comment). */
static void probe_channel(lcm_t *lcm, const bus_sample *ch)
{
    const uint8_t *g = ch->bytes;
    size_t n = (size_t)ch->size;
    uint8_t *b = scratch;
    for (size_t k = 0; k < 8; k++)
        send_bytes(lcm, ch->channel, g, k);
    memcpy(b, g, n);
    b[7] ^= 1;
    send_bytes(lcm, ch->channel, b, n);
    for (size_t k = 8; k < n; k++)
        send_bytes(lcm, ch->channel, g, k);
    static const uint32_t values[] = {(uint32_t)-16, (uint32_t)-1, 0, 0x80000000u, 0x7fffffffu, 65536};
    for (size_t at = 8; at + 4 <= n; at++)
        for (size_t v = 0; v < sizeof values / sizeof values[0]; v++) {
            memcpy(b, g, n);
            put_be32(b + at, values[v]);
            send_bytes(lcm, ch->channel, b, n);
        }
    memcpy(b, g, n);
    int nuls = 0;
    for (size_t at = 8; at < n; at++)
        if (g[at] == 0) {
            uint8_t one[4096 + 64];
            if (n <= sizeof one) {
                memcpy(one, g, n);
                one[at] = 'X';
                send_bytes(lcm, ch->channel, one, n);
            }
            b[at] = 'X';
            nuls++;
        }
    if (nuls)
        send_bytes(lcm, ch->channel, b, n);
    memcpy(b, g, n);
    memset(b + n, 0xA5, 16);
    send_bytes(lcm, ch->channel, b, n + 16);
    static const size_t garbage[] = {16, 64, 200, 4000};
    uint32_t x = 12345;
    for (size_t k = 0; k < sizeof garbage / sizeof garbage[0]; k++) {
        memcpy(b, g, 8);
        for (size_t i = 8; i < 8 + garbage[k]; i++) {
            x = x * 1103515245u + 12345u;
            b[i] = (uint8_t)(x >> 16);
        }
        send_bytes(lcm, ch->channel, b, 8 + garbage[k]);
    }
    if (strcmp(ch->channel, DFQ_CHANNEL_MODEL) != 0) {
        memcpy(b, g, 8);
        memset(b + 8, 0xFF, BIG - 8);
        send_bytes(lcm, ch->channel, b, BIG);
    }
}

typedef struct answers {
    int n;
    const char *want[8];
    int got[8];
} answers;

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    answers *a = user;
    (void)channel;
    dfq_proto_status s;
    if (dfq_proto_parse_status(rbuf->data, rbuf->data_size, &s) != 0 || s.request_id != 4242)
        return;
    for (int i = 0; i < a->n; i++)
        if (!a->got[i] && strcmp(s.daemon, a->want[i]) == 0) {
            a->got[i] = 1;
            printf("status %s received %" PRId64 " malformed %" PRId64 " oversized %" PRId64 " out_of_sequence %" PRId64
                   " unknown %" PRId64 "\n",
                   s.daemon, s.received, s.dropped_malformed, s.dropped_oversized, s.dropped_out_of_sequence, s.unknown);
        }
}

/* Asks every daemon for its status until each of a->want answered or 3 s passed. */
static int ask_status(lcm_t *lcm, answers *a)
{
    lcm_subscription_t *sub = lcm_subscribe(lcm, DFQ_CHANNEL_STATUS, on_status, a);
    static char every[] = "";
    dfq_status_request_t r = {1, every, 4242};
    int64_t end = mono_ms() + 3000, next = 0;
    int missing = a->n;
    while (missing && mono_ms() < end) {
        if (mono_ms() >= next) {
            dfq_status_request_t_publish(lcm, DFQ_CHANNEL_STATUS_REQUEST, &r);
            next = mono_ms() + 500;
        }
        lcm_handle_timeout(lcm, 50);
        missing = 0;
        for (int i = 0; i < a->n; i++)
            missing += !a->got[i];
    }
    lcm_unsubscribe(lcm, sub);
    for (int i = 0; i < a->n; i++)
        if (!a->got[i])
            printf("status %s MISSING\n", a->want[i]);
    return missing ? 1 : 0;
}

typedef struct probe_options {
    const char *url, *only;
    char status[1024]; /* daemons, comma-separated */
    int pause;
} probe_options;

#define O probe_options
static const dfq_opt probe_table[] = {
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM URL"),
    DFQ_OPT_STRING_ENTRY(O, only, "channel", "NAME", "only this channel"),
    DFQ_OPT_TEXT_ENTRY(O, status, "status", "DAEMON,...", "daemons that must answer afterwards"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, O, pause, "pause", 0, 600000, "MS", "pause between channels"),
};
#undef O

int main(int argc, char **argv)
{
    probe_options o = {.pause = 200};
    dfq_opt_group group = {NULL, probe_table, DFQ_OPT_COUNT(probe_table), &o};
    dfq_opts opts = {.program = "dfq-probe", .usage = "--lcm-url URL [options]", .groups = &group,
                     .ngroups = 1, .no_config = 1};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);
    const char *url = o.url, *only = o.only;
    char *status = o.status[0] ? o.status : NULL;
    int pause = o.pause;
    bus_sample ch[BUS_SAMPLES];
    bus_samples_make(ch);
    lcm_t *lcm = lcm_create(url);
    if (!lcm) {
        fprintf(stderr, "dfq-probe: cannot create the LCM instance\n");
        return 1;
    }
    int rc = 0;
    for (int i = 0; i < BUS_SAMPLES; i++) {
        if (only && strcmp(only, ch[i].channel))
            continue;
        long before = sent;
        probe_channel(lcm, &ch[i]);
        printf("sent %s %ld\n", ch[i].channel, sent - before);
        fflush(stdout);
        sleep_ms(pause);
    }
    if (status) {
        answers ans;
        memset(&ans, 0, sizeof ans);
        for (char *tok = strtok(status, ","); tok && ans.n < 8; tok = strtok(NULL, ","))
            ans.want[ans.n++] = tok;
        rc = ask_status(lcm, &ans);
    }
    bus_samples_free(ch);
    lcm_destroy(lcm);
    return rc;
}
