/* dfq_flood.c: dfq-flood, the sender of the flood test (daemons_flood: tests/test_daemons.sh flood,
 * issue 9).
 * Publishes bad messages at a fixed rate, round robin, on every channel a daemon subscribes to
 * (the world servers' DFQ_EPISODE_CONTROL, DFQ_ACTION; the trainer's DFQ_TRANSITION,
 * DFQ_FLEET_TRANSITION, DFQ_MODEL_REQUEST; the agent's DFQ_OBSERVATION, DFQ_TRAINER_STATE,
 * DFQ_MODEL_CHUNK, DFQ_MODEL and a fleet agent's DFQ_ROBOT_ACK; the agent's and the trainer's
 * DFQ_TASK; everyone's DFQ_STATUS_REQUEST), or on the channels --channels names (also the
 * camera's DFQ_DRAWN and DFQ_STATUS: test_screen_camera; the fleet's two: fleet_flood,
 * tests/test_fleet.sh), three kinds on each:
 *   malformed  the channel's own type, cut short at a random length (fingerprint intact):
 *              no decoder accepts a truncated LCM encoding;
 *   oversized  the channel's own fingerprint followed by zeros, 1..256 bytes over the limit of
 *              every daemon that listens there (never decoded);
 *   wrong      a whole valid message of another channel's type (another fingerprint, none of
 *              those the channel takes: on DFQ_TASK neither task2_t's nor task_t's), one
 *              small enough for the channel's limit (the size is screened first);
 * and on DFQ_TASK a fourth:
 *   impossible a well-formed task2_t of the world's own task (the first possible one on the
 *              bus, awaited for --task-wait seconds before the flood starts) with one thing
 *              changed, in turn: no actions, twice its image width (not what the trainer's
 *              topology takes), MAX_EVAL_STARTS + 1 evaluation starts, an unknown success
 *              rule, and a step cap one more (a valid task, but another one from the same
 *              world). The agent and the trainer refuse each (dfq_proto_task_check, or a task
 *              other than the one they hold) and count it as malformed; so the flood must
 *              start after both hold the world's task, which a daemon would otherwise take
 *              the valid ones for.
 * None of them is ever valid, so each is exactly one drop in every daemon that subscribes to
 * the channel. Oversized messages on DFQ_OBSERVATION and DFQ_MODEL (limits 4 MiB and 64 MiB)
 * are not sent: a few of them fill every receive buffer on the bus.
 *
 *   dfq-flood --lcm-url URL --rate MSGS_PER_S [--seconds S] [--channels NAME,NAME...]
 *             [--task-wait S]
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
#include "bus_wait.h"
#include "dfq_channels.h"
#include "dfq_options.h"
#include "dfq_proto.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_task_t.h"

enum { MALFORMED, OVERSIZED, WRONG, IMPOSSIBLE, KINDS };
static const char *kind_names[KINDS] = {"malformed", "oversized", "wrong", "impossible"};

/* The impossible tasks sent on DFQ_TASK, in turn (see the header comment). */
enum { NO_ACTIONS, WIDER_IMAGES, TOO_MANY_STARTS, UNKNOWN_RULE, CHANGED_STEP_CAP, FORGERIES };

typedef struct channel {
    const char *name;
    size_t limit;  /* the smallest size limit of the daemons listening (0: no oversized) */
    const uint8_t *good; /* a valid encoding of the channel's own type */
    int size;
    int64_t also;  /* another fingerprint the channel takes (DFQ_TASK: task_t's), or 0 */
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
    return (double)bus_wait_clock_us() * 1e-6;
}

static int64_t fingerprint(const uint8_t *b)
{
    uint64_t fp = 0;
    for (int i = 0; i < 8; i++)
        fp = (fp << 8) | b[i];
    return (int64_t)fp;
}

/* 1 if message m (8 bytes at least) has a fingerprint channel k takes. */
static int takes(const channel *k, const uint8_t *m)
{
    int64_t fp = fingerprint(m);
    return fp == fingerprint(k->good) || (k->also && fp == k->also);
}

typedef struct flood_options {
    const char *url;
    char only[480]; /* channel names, comma-separated; empty: all */
    double rate, seconds, task_wait;
} flood_options;

#define O flood_options
static const dfq_opt flood_table[] = {
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM URL"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, rate, "rate", 1e-3, 1e9, "MSGS_PER_S", "messages per second"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, seconds, "seconds", 0, 1e6, "S", "how long (0: one round)"),
    DFQ_OPT_TEXT_ENTRY(O, only, "channels", "NAME,NAME...", "only these channels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, task_wait, "task-wait", 0.1, 3600, "S",
                      "how long to wait for the world's task when flooding DFQ_TASK (default 10)"),
};
#undef O

/* The world's task, awaited on DFQ_TASK: the first task2_t that decodes and passes the check. */
typedef struct world_task {
    dfq_task2_t msg;
    int have;
} world_task;

static void on_world_task(const lcm_recv_buf_t *rbuf, const char *chan, void *user)
{
    (void)chan;
    world_task *w = user;
    dfq_proto_task v;
    if (w->have || dfq_proto_parse_task(rbuf->data, rbuf->data_size, &v) || v.type_version != DFQ_TASK2_T_VERSION ||
        dfq_proto_task_check(&v))
        return;
    w->have = dfq_task2_t_decode(rbuf->data, 0, (int)rbuf->data_size, &w->msg) == (int)rbuf->data_size;
}

/* Forgery f of the world's task: one field of *t changed (t itself is left as it was). */
static dfq_task2_t forge(const dfq_task2_t *t, int f)
{
    dfq_task2_t v = *t; /* its arrays shared, only numbers change */
    switch (f) {
    case NO_ACTIONS: v.num_actions = 0; break;
    case WIDER_IMAGES: v.width = 2 * t->width; break;
    case TOO_MANY_STARTS: v.num_eval_starts = DFQ_TASK2_T_MAX_EVAL_STARTS + 1; break;
    case UNKNOWN_RULE: v.success = DFQ_TASK2_T_SUCCESS_RETURN + 1; break;
    default: v.step_cap = t->step_cap + 1; break; /* CHANGED_STEP_CAP */
    }
    return v;
}

/* Encodes the forgeries of the world's task into out[] (sizes in size[]) and checks that each
 * decodes, is another task than the world's, and that the check refuses the first three and
 * the unknown rule; 0, or 1 after a message. */
static int encode_forgeries(const dfq_task2_t *t, uint8_t *out[FORGERIES], int size[FORGERIES])
{
    int n = dfq_task2_t_encoded_size(t);
    uint8_t *mine = malloc((size_t)n);
    dfq_proto_task world, v;
    if (!mine || dfq_task2_t_encode(mine, 0, n, t) != n || dfq_proto_parse_task(mine, (size_t)n, &world)) {
        fprintf(stderr, "dfq-flood: cannot encode the world's task again\n");
        free(mine);
        return 1;
    }
    int rc = 0;
    for (int f = 0; f < FORGERIES && !rc; f++) {
        dfq_task2_t m = forge(t, f);
        size[f] = dfq_task2_t_encoded_size(&m);
        out[f] = malloc((size_t)size[f]);
        rc = !out[f] || dfq_task2_t_encode(out[f], 0, size[f], &m) != size[f] ||
             dfq_proto_parse_task(out[f], (size_t)size[f], &v) || dfq_proto_task_same(&world, &v) ||
             (f != WIDER_IMAGES && f != CHANGED_STEP_CAP && !dfq_proto_task_check(&v)) ||
             (f == CHANGED_STEP_CAP && dfq_proto_task_check(&v));
        if (rc)
            fprintf(stderr, "dfq-flood: forgery %d of the world's task is not what it should be\n", f);
    }
    free(mine);
    return rc;
}

/* Waits up to `wait` seconds for the world's task on DFQ_TASK and forges from it. 0 or 1. */
static int task_forgeries(lcm_t *lcm, double wait, uint8_t *out[FORGERIES], int size[FORGERIES])
{
    world_task w;
    memset(&w, 0, sizeof w);
    lcm_subscription_t *sub = lcm_subscribe(lcm, DFQ_CHANNEL_TASK, on_world_task, &w);
    double t0 = now_s();
    while (sub && !w.have && !stop_flag && now_s() - t0 < wait)
        lcm_handle_timeout(lcm, 100);
    if (sub)
        lcm_unsubscribe(lcm, sub);
    if (!w.have) {
        fprintf(stderr, "dfq-flood: no possible task2_t on " DFQ_CHANNEL_TASK " within %.1f s (is a world running?)\n",
                wait);
        return 1;
    }
    fprintf(stderr, "dfq-flood: the task '%s' of world '%s': forging impossible ones from it\n", w.msg.name,
            w.msg.world);
    int rc = encode_forgeries(&w.msg, out, size);
    dfq_task2_t_decode_cleanup(&w.msg);
    return rc;
}

/* Publishes the next bad message of kind `kind` on channel k of ch[n]; 1 if sent, 0 if the
 * channel has no such kind or publishing failed. */
static int send_one(lcm_t *lcm, channel *ch, int n, channel *k, int kind, uint8_t *buf, uint8_t *forged[FORGERIES],
                    const int forged_size[FORGERIES])
{
    int rc;
    if ((kind == OVERSIZED && !k->limit) || (kind == IMPOSSIBLE && strcmp(k->name, DFQ_CHANNEL_TASK)))
        return 0;
    if (kind == MALFORMED) {
        int len = 8 + rand() % (k->size - 8); /* 8 .. size - 1 bytes */
        rc = lcm_publish(lcm, k->name, k->good, (unsigned)len);
    } else if (kind == OVERSIZED) {
        size_t len = k->limit + 1 + (size_t)(rand() % 256);
        memset(buf, 0, len);
        memcpy(buf, k->good, 8);
        rc = lcm_publish(lcm, k->name, buf, (unsigned)len);
    } else if (kind == WRONG) { /* another type that fits the channel's limit (a larger one is oversized) */
        const channel *other;
        do
            other = &ch[(k - ch + 1 + rand() % (n - 1)) % n];
        while ((k->limit && (size_t)other->size > k->limit) || takes(k, other->good));
        rc = lcm_publish(lcm, k->name, other->good, (unsigned)other->size);
    } else {
        int f = (int)(k->sent[IMPOSSIBLE] % FORGERIES);
        rc = lcm_publish(lcm, k->name, forged[f], (unsigned)forged_size[f]);
    }
    if (rc != 0)
        return 0;
    k->sent[kind]++;
    return 1;
}

int main(int argc, char **argv)
{
    flood_options o = {.rate = 0, .task_wait = 10};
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
        {DFQ_CHANNEL_EPISODE_CONTROL, 256, NULL, 0, 0, {0}}, {DFQ_CHANNEL_ACTION, 256, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_STATUS_REQUEST, 1024, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_TRANSITION, 2 * (900 + 128) + 256, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_MODEL_REQUEST, 256, NULL, 0, 0, {0}},   {DFQ_CHANNEL_OBSERVATION, 0, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_TRAINER_STATE, 512, NULL, 0, 0, {0}},   {DFQ_CHANNEL_MODEL_CHUNK, 32768 + 256, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_MODEL, 0, NULL, 0, 0, {0}},
        /* the fleet's: the trainer's limit a transition's + 96, a fleet agent's 64 robots' */
        {DFQ_CHANNEL_FLEET_TRANSITION, 2 * (900 + 128) + 256 + 96, NULL, 0, 0, {0}},
        {DFQ_CHANNEL_ROBOT_ACK, 64 + 64 * (63 + 1 + 4 + 16), NULL, 0, 0, {0}},
        /* the agent's and the trainer's: task2_t, and task_t of older worlds */
        {DFQ_CHANNEL_TASK, DFQ_PROTO_TASK_MAX_BYTES, NULL, 0, __dfq_task_t_get_hash(), {0}},
        {DFQ_CHANNEL_DRAWN, 512, NULL, 0, 0, {0}},           {DFQ_CHANNEL_STATUS, 4096, NULL, 0, 0, {0}},
    };
    const int n_all = (int)(sizeof all / sizeof all[0]), n_default = 12;
    channel ch[sizeof all / sizeof all[0]];
    int n = 0, task = 0;
    size_t biggest = 0;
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
        task |= !strcmp(all[i].name, DFQ_CHANNEL_TASK);
        biggest = all[i].limit > biggest ? all[i].limit : biggest;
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
    uint8_t *forged[FORGERIES] = {NULL};
    int forged_size[FORGERIES] = {0};
    uint8_t *buf = calloc(1, biggest + 256 + 8);
    if (!buf || (task && task_forgeries(lcm, o.task_wait, forged, forged_size)))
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
            total += send_one(lcm, ch, n, k, kind, buf, forged, forged_size);
        }
        struct timespec d = {0, 1000000};
        nanosleep(&d, NULL);
    }
    double dt = now_s() - t0;
    for (int i = 0; i < n; i++)
        for (int kind = 0; kind < KINDS; kind++)
            if (kind != IMPOSSIBLE || !strcmp(ch[i].name, DFQ_CHANNEL_TASK))
                printf("sent %s %s %" PRId64 "\n", ch[i].name, kind_names[kind], ch[i].sent[kind]);
    printf("total %" PRId64 " %.2f %.0f\n", total, dt, dt > 0 ? (double)total / dt : 0.0);
    bus_samples_free(samples);
    for (int f = 0; f < FORGERIES; f++)
        free(forged[f]);
    free(buf);
    lcm_destroy(lcm);
    return 0;
}
