/* bench_fleet.c: dfq-bench-fleet, the trainer's capacity (issue 18, docs/fleet.md): K fake
 * robots flood a running dfq-trainer with fleet_transition_t (30 x 30 images, one endless
 * episode each, so the trainer only stores and never trains), each as the agent sends: at
 * most --window unacknowledged, sent again from the first unacknowledged after 0.5 s without
 * progress. Counts what the trainer acknowledged (robot_ack_t: durably logged and synced) over
 * --seconds and prints the rate, in total and per robot.
 *
 *   dfq-bench-fleet --lcm-url URL [--robots K] [--seconds S] [--window W] [--name PREFIX]
 *
 * Start the trainer first, on a fresh run folder (bench/fleet-capacity does it all inside a
 * private network namespace). Output: one line per robot, then
 * "total ACKED transitions in S s: RATE/s, BYTES/s, RESENDS re-sends, K robots, window W". */
#include <inttypes.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/lcm.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_daemon.h"
#include "dfq_options.h"
#include "dfq_proto.h"
#include "dfq_task.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"

#define MAX_ROBOTS 64 /* DFQ_ROBOT_ACK_T_MAX_ROBOTS */

typedef struct robot {
    char name[32];
    uint8_t *msg; /* its encoded transition; robot_seq patched before each send */
    int size;
    size_t seq_at;
    int64_t next, acked, progress_us, resends;
} robot;

typedef struct bench {
    const char *url, *prefix;
    long robots, window;
    double seconds;
    robot r[MAX_ROBOTS];
} bench;

/* Robot i's transition: an observation of its own pixels, action i % 4, reward -1, from step
 * 1 to step 2 of episode 1 every time: never an episode's end nor its start (a step 0 after
 * an open episode would close it, dfq_proto_bounds_feed), so the trainer only stores. 0, or
 * -1 if out of memory. */
static int make_robot(robot *r, long i, const char *prefix)
{
    static uint8_t px[2][900];
    for (int k = 0; k < 900; k++) {
        px[0][k] = (uint8_t)(k * 7 + i);
        px[1][k] = (uint8_t)(k * 13 + i);
    }
    snprintf(r->name, sizeof r->name, "%s-%ld", prefix, i + 1);
    dfq_observation_t o[2];
    for (int k = 0; k < 2; k++)
        o[k] = (dfq_observation_t){1, 1, k + 1, (int8_t)(k ? i % 4 : -1), k ? -1.0 : 0.0, 0, 0, 30, 30, 900, px[k],
                                   0.1, 5, 0, 0, 0};
    dfq_fleet_transition_t f = {1, DFQ_FLEET_TRANSITION_T_VERSION, r->name, 1,
                                {1, 0, o[0], (int8_t)(i % 4), -1.0, o[1], 0, 0}};
    r->size = dfq_fleet_transition_t_encoded_size(&f);
    r->msg = malloc((size_t)r->size);
    if (!r->msg || dfq_fleet_transition_t_encode(r->msg, 0, r->size, &f) != r->size)
        return -1;
    r->seq_at = dfq_proto_fleet_robot_seq_offset(r->name);
    r->next = 1;
    return 0;
}

static void on_ack(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    bench *b = user;
    dfq_proto_robot_ack a;
    if (dfq_proto_parse_robot_ack(rbuf->data, rbuf->data_size, &a) || dfq_proto_robot_ack_check(&a))
        return;
    for (long i = 0; i < b->robots; i++) {
        robot *r = &b->r[i];
        int64_t s = dfq_proto_robot_ack_stored(&a, dfq_proto_robot_ack_find(&a, r->name));
        if (s > r->acked) {
            r->acked = s;
            r->progress_us = dfq_daemon_monotonic_us();
        }
    }
}

/* Sends what robot r's window allows (after 0.5 s without progress: from its first
 * unacknowledged again). */
static void pump(lcm_t *lcm, robot *r, long window, int64_t now)
{
    if (r->next > r->acked + 1 && now - r->progress_us > 500000) {
        r->next = r->acked + 1;
        r->progress_us = now;
        r->resends++;
    }
    for (; r->next <= r->acked + window; r->next++) {
        for (int k = 0; k < 8; k++)
            r->msg[r->seq_at + (size_t)k] = (uint8_t)((uint64_t)r->next >> (56 - 8 * k));
        lcm_publish(lcm, DFQ_CHANNEL_FLEET_TRANSITION, r->msg, (unsigned)r->size);
    }
}

#define O bench
static const dfq_opt bench_opts[] = {
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM provider (the trainer's bus)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, robots, "robots", 1, MAX_ROBOTS, "K", "fake robots"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, seconds, "seconds", 0.5, 3600, "S", "how long to flood"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, window, "window", 1, 4096, "W",
                      "unacknowledged transitions per robot in flight (the agent's: 16)"),
    DFQ_OPT_STRING_ENTRY(O, prefix, "name", "PREFIX", "the robots' names: PREFIX-1, PREFIX-2, ..."),
};
#undef O

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-fleet");
    static bench b = {.robots = 4, .window = 16, .seconds = 10, .prefix = "bench"};
    dfq_opt_group g = {NULL, bench_opts, DFQ_OPT_COUNT(bench_opts), &b};
    dfq_opts p = {.program = "dfq-bench-fleet", .usage = "[options]",
                  .about = "K fake robots flood a running dfq-trainer with " DFQ_CHANNEL_FLEET_TRANSITION
                           "; the rate it\nacknowledges (" DFQ_CHANNEL_ROBOT_ACK ": stored durably).",
                  .groups = &g, .ngroups = 1};
    int rc = dfq_opts_parse(&p, argc, argv, NULL);
    if (rc != DFQ_OPTS_OK) {
        dfq_opts_free(&p);
        return dfq_opts_exit_status(rc);
    }
    lcm_t *lcm = lcm_create(b.url);
    if (!lcm) {
        fprintf(stderr, "dfq-bench-fleet: cannot create the LCM instance (check --lcm-url)\n");
        dfq_opts_free(&p);
        return 1;
    }
    for (long i = 0; i < b.robots; i++)
        if (make_robot(&b.r[i], i, b.prefix)) {
            fprintf(stderr, "dfq-bench-fleet: out of memory\n");
            return 1;
        }
    lcm_subscribe(lcm, DFQ_CHANNEL_ROBOT_ACK, on_ack, &b);
    /* the maze's task, as a world announces it: the trainer stores no transition before it */
    dfq_proto_task_message task;
    if (dfq_proto_task_describe(&task, dfq_task_maze(), 30, 30, b.prefix)) {
        fprintf(stderr, "dfq-bench-fleet: cannot describe the maze's task\n");
        return 1;
    }
    int64_t t0 = dfq_daemon_monotonic_us(), end = t0 + (int64_t)(b.seconds * 1e6), announced = 0;
    for (long i = 0; i < b.robots; i++)
        b.r[i].progress_us = t0;
    int fd = lcm_get_fileno(lcm);
    int64_t now;
    while ((now = dfq_daemon_monotonic_us()) < end) {
        if (now - announced > 200000) { /* every 0.2 s, as a heartbeat */
            dfq_task2_t_publish(lcm, DFQ_CHANNEL_TASK, &task.msg);
            announced = now;
        }
        for (long i = 0; i < b.robots; i++)
            pump(lcm, &b.r[i], b.window, now);
        struct pollfd q = {fd, POLLIN, 0};
        if (poll(&q, 1, 1) > 0)
            lcm_handle(lcm);
    }
    double secs = (double)(now - t0) / 1e6;
    int64_t total = 0, resends = 0;
    for (long i = 0; i < b.robots; i++) {
        robot *r = &b.r[i];
        printf("%s: %" PRId64 " acknowledged (%.0f/s), %" PRId64 " re-sends\n", r->name, r->acked,
               (double)r->acked / secs, r->resends);
        total += r->acked;
        resends += r->resends;
        free(r->msg);
    }
    printf("total %" PRId64 " transitions in %.1f s: %.0f/s, %.0f bytes/s, %" PRId64 " re-sends, %ld robots, window %ld\n",
           total, secs, (double)total / secs, (double)total * b.r[0].size / secs, resends, b.robots, b.window);
    lcm_destroy(lcm);
    dfq_opts_free(&p);
    return 0;
}
