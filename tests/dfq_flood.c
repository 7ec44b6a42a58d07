/* dfq_flood.c: dfq-flood, the sender of the flood test (daemons_flood: tests/test_daemons.sh flood,
 * issue 9).
 * Publishes bad messages at a fixed rate, round robin, on every channel a daemon subscribes to
 * (the world servers' DFQ_EPISODE_CONTROL, DFQ_ACTION; the trainer's DFQ_TRANSITION,
 * DFQ_FLEET_TRANSITION, DFQ_MODEL_REQUEST; the agent's DFQ_OBSERVATION, DFQ_TRAINER_STATE,
 * DFQ_MODEL_CHUNK, DFQ_MODEL and a fleet agent's DFQ_ROBOT_ACK; everyone's
 * DFQ_STATUS_REQUEST), or on the channels --channels names (also the camera's DFQ_DRAWN and
 * DFQ_STATUS: test_screen_camera; the fleet's two: fleet_flood, tests/test_fleet.sh), three
 * kinds on each:
 *   malformed  the channel's own type, cut short at a random length (fingerprint intact):
 *              no decoder accepts a truncated LCM encoding;
 *   oversized  the channel's own fingerprint followed by zeros, 1..256 bytes over the limit of
 *              every daemon that listens there (never decoded);
 *   wrong      a whole valid message of another channel's type (another fingerprint), one
 *              small enough for the channel's limit (the size is screened first).
 * None of them is ever valid, so each is exactly one drop in every daemon that subscribes to
 * the channel. Oversized messages on DFQ_OBSERVATION and DFQ_MODEL (limits 4 MiB and 64 MiB)
 * are not sent: a few of them fill every receive buffer on the bus.
 *
 *   dfq-flood --lcm-url URL --rate MSGS_PER_S [--seconds S] [--channels NAME,NAME...]
 *
 * Runs until SIGTERM/SIGINT (or S seconds), then prints one line per channel and kind,
 * "sent CHANNEL KIND COUNT", and "total COUNT SECONDS RATE". */
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "bus_samples.h"
#include "dfq_channels.h"
#include "dfq_options.h"

enum { MALFORMED, OVERSIZED, WRONG, KINDS };
static const char *kind_names[KINDS] = {"malformed", "oversized", "wrong"};

typedef struct channel {
    const char *name;
    size_t limit;  /* the smallest size limit of the daemons listening (0: no oversized) */
    const uint8_t *good; /* a valid encoding of the channel's own type */
    int size;
    int64_t sent[KINDS];
} channel;

static volatile sig_atomic_t stop_flag;
static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

typedef struct flood_options {
    const char *url;
    char only[480]; /* channel names, comma-separated; empty: all */
    double rate, seconds;
} flood_options;

#define O flood_options
static const dfq_opt flood_table[] = {
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM URL"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, rate, "rate", 1e-3, 1e9, "MSGS_PER_S", "messages per second"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, seconds, "seconds", 0, 1e6, "S", "how long (0: one round)"),
    DFQ_OPT_TEXT_ENTRY(O, only, "channels", "NAME,NAME...", "only these channels"),
};
#undef O

int main(int argc, char **argv)
{
    flood_options o = {.rate = 0};
    dfq_opt_group group = {NULL, flood_table, DFQ_OPT_COUNT(flood_table), &o};
    dfq_opts opts = {.program = "dfq-flood", .usage = "--lcm-url URL --rate MSGS_PER_S [options]",
                     .groups = &group, .ngroups = 1, .no_config = 1};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);
    if (!(o.rate > 0)) {
        fprintf(stderr, "dfq-flood: --rate is required (try --help)\n");
        return 2;
    }
    const char *url = o.url;
    char *only = o.only[0] ? o.only : NULL;
    double rate = o.rate, seconds = o.seconds;
    /* the limit: the smallest size limit of the daemons listening (0: no oversized) */
    channel all[] = {
        {DFQ_CHANNEL_EPISODE_CONTROL, 256, NULL, 0, {0}}, {DFQ_CHANNEL_ACTION, 256, NULL, 0, {0}},
        {DFQ_CHANNEL_STATUS_REQUEST, 1024, NULL, 0, {0}}, {DFQ_CHANNEL_TRANSITION, 2 * (900 + 128) + 256, NULL, 0, {0}},
        {DFQ_CHANNEL_MODEL_REQUEST, 256, NULL, 0, {0}},   {DFQ_CHANNEL_OBSERVATION, 0, NULL, 0, {0}},
        {DFQ_CHANNEL_TRAINER_STATE, 512, NULL, 0, {0}},   {DFQ_CHANNEL_MODEL_CHUNK, 32768 + 256, NULL, 0, {0}},
        {DFQ_CHANNEL_MODEL, 0, NULL, 0, {0}},
        /* the fleet's: the trainer's limit a transition's + 96, a fleet agent's 64 robots' */
        {DFQ_CHANNEL_FLEET_TRANSITION, 2 * (900 + 128) + 256 + 96, NULL, 0, {0}},
        {DFQ_CHANNEL_ROBOT_ACK, 64 + 64 * (63 + 1 + 4 + 16), NULL, 0, {0}},
        {DFQ_CHANNEL_DRAWN, 512, NULL, 0, {0}},           {DFQ_CHANNEL_STATUS, 4096, NULL, 0, {0}},
    };
    const int n_all = (int)(sizeof all / sizeof all[0]), n_default = 11;
    channel ch[sizeof all / sizeof all[0]];
    int n = 0;
    bus_sample samples[BUS_SAMPLES];
    bus_samples_make(samples);
    char list[512];
    snprintf(list, sizeof list, ",%s,", only ? only : "");
    for (int i = 0; i < n_all; i++) {
        char name[64];
        snprintf(name, sizeof name, ",%s,", all[i].name);
        if (only ? strstr(list, name) == NULL : i >= n_default)
            continue;
        const bus_sample *g = bus_sample_of(samples, all[i].name);
        all[i].good = g->bytes;
        all[i].size = g->size;
        ch[n++] = all[i];
    }
    if (n < 2) {
        fprintf(stderr, "dfq-flood: --channels must name two or more of the flooded channels\n");
        return 2;
    }

    lcm_t *lcm = lcm_create(url);
    if (!lcm) {
        fprintf(stderr, "dfq-flood: cannot create the LCM instance\n");
        return 1;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    uint8_t *buf = calloc(1, 32768 + 512 + 8);
    if (!buf)
        return 1;
    srand(9);
    double t0 = now_s();
    int64_t total = 0;
    int next = 0; /* round robin over channel x kind */
    while (!stop_flag && (seconds == 0 || now_s() - t0 < seconds)) {
        /* pace: send what the rate allows by now, then sleep 1 ms */
        int64_t due = (int64_t)((now_s() - t0) * rate);
        while (total < due && !stop_flag) {
            channel *k = &ch[next / KINDS];
            int kind = next % KINDS;
            next = (next + 1) % (n * KINDS);
            int rc;
            if (kind == OVERSIZED && !k->limit)
                continue;
            if (kind == MALFORMED) {
                int len = 8 + rand() % (k->size - 8); /* 8 .. size - 1 bytes */
                rc = lcm_publish(lcm, k->name, k->good, (unsigned)len);
            } else if (kind == OVERSIZED) {
                size_t len = k->limit + 1 + (size_t)(rand() % 256);
                memset(buf, 0, len);
                memcpy(buf, k->good, 8);
                rc = lcm_publish(lcm, k->name, buf, (unsigned)len);
            } else { /* another type that fits the channel's limit (a larger one is oversized) */
                const channel *other;
                do
                    other = &ch[(k - ch + 1 + rand() % (n - 1)) % n];
                while (k->limit && (size_t)other->size > k->limit);
                rc = lcm_publish(lcm, k->name, other->good, (unsigned)other->size);
            }
            if (rc == 0) {
                k->sent[kind]++;
                total++;
            }
        }
        struct timespec d = {0, 1000000};
        nanosleep(&d, NULL);
    }
    double dt = now_s() - t0;
    for (int i = 0; i < n; i++)
        for (int kind = 0; kind < KINDS; kind++)
            printf("sent %s %s %" PRId64 "\n", ch[i].name, kind_names[kind], ch[i].sent[kind]);
    printf("total %" PRId64 " %.2f %.0f\n", total, dt, dt > 0 ? (double)total / dt : 0.0);
    bus_samples_free(samples);
    free(buf);
    lcm_destroy(lcm);
    return 0;
}
