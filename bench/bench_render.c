/* bench_render.c: dfq-bench-render, the render daemon's round-trip rate over LCM: publish an
 * action, wait for the observation that answers it, repeat; episodes are restarted at random
 * starts as they end (their round trips count in the wall time but not as steps). Prints
 * steps/s and the min/median/max round-trip latency. Run it inside a private network
 * namespace (tools/dfq-netns), either beside a running dfq-render or with --render PATH so it
 * starts (and stops) the daemon itself. Target: >= 3000 steps/s (issue 4). */
#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_rng.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

typedef struct bench {
    lcm_t *lcm;
    int got_obs, got_status;
    int64_t episode;
    int32_t step;
    int terminal, timeout;
} bench;

static int64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int64_t utime_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void on_obs(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bench *b = user;
    dfq_observation_t m;
    if (dfq_observation_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    b->got_obs = 1;
    b->episode = m.episode;
    b->step = m.step;
    b->terminal = m.terminal;
    b->timeout = m.timeout;
    dfq_observation_t_decode_cleanup(&m);
}

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bench *b = user;
    dfq_status_t m;
    if (dfq_status_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    if (m.daemon && strcmp(m.daemon, "render") == 0)
        b->got_status = 1;
    dfq_status_t_decode_cleanup(&m);
}

/* Handles messages until *flag is set or timeout_us passes; returns 0 or -1 on timeout. */
static int wait_for(bench *b, int *flag, int64_t timeout_us)
{
    int64_t end = now_us() + timeout_us;
    while (!*flag) {
        int64_t left = end - now_us();
        if (left <= 0)
            return -1;
        int ms = (int)((left + 999) / 1000);
        if (lcm_handle_timeout(b->lcm, ms) < 0 && errno != EINTR)
            return -1;
    }
    return 0;
}

static int start_episode(bench *b)
{
    dfq_episode_control_t c;
    memset(&c, 0, sizeof c);
    c.utime = utime_now();
    c.mode = DFQ_EPISODE_CONTROL_T_START_RANDOM;
    b->got_obs = 0;
    if (dfq_episode_control_t_publish(b->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &c) != 0)
        return -1;
    return wait_for(b, &b->got_obs, 2000000);
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void usage(FILE *f)
{
    fprintf(f, "usage: dfq-bench-render [--render PATH] [--steps N] [--noise SIGMA] [--seed N]\n"
               "                        [--min-rate R] [--lcm-url URL]\n"
               "Round trips action -> observation with the render daemon over LCM; run inside\n"
               "tools/dfq-netns. --render PATH starts PATH (dfq-render) as a child with --noise and\n"
               "--seed, and stops it at the end. Exits 1 if the rate is below --min-rate.\n");
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-render");
    const char *render = NULL, *url = NULL, *noise = "0.1", *seed = "1";
    long steps = 20000;
    double min_rate = 0.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!v) {
            fprintf(stderr, "dfq-bench-render: bad option '%s' (try --help)\n", a);
            return 2;
        }
        i++;
        if (!strcmp(a, "--render"))
            render = v;
        else if (!strcmp(a, "--lcm-url"))
            url = v;
        else if (!strcmp(a, "--noise"))
            noise = v;
        else if (!strcmp(a, "--seed"))
            seed = v;
        else if (!strcmp(a, "--steps") && (steps = strtol(v, NULL, 10)) > 0)
            ;
        else if (!strcmp(a, "--min-rate") && (min_rate = strtod(v, NULL)) >= 0)
            ;
        else {
            fprintf(stderr, "dfq-bench-render: bad option '%s %s' (try --help)\n", a, v);
            return 2;
        }
    }

    pid_t child = -1;
    if (render) {
        child = fork();
        if (child == 0) {
            char *args[] = {(char *)render, "--noise", (char *)noise, "--seed", (char *)seed,
                            url ? "--lcm-url" : NULL, (char *)url, NULL};
            execv(render, args);
            fprintf(stderr, "dfq-bench-render: cannot run %s: %s\n", render, strerror(errno));
            _exit(127);
        }
        if (child < 0) {
            perror("dfq-bench-render: fork");
            return 1;
        }
    }
    int rc = 1;
    bench b;
    memset(&b, 0, sizeof b);
    int64_t *lat = malloc(sizeof(int64_t) * (size_t)steps);
    b.lcm = lcm_create(url);
    if (!b.lcm || !lat) {
        fprintf(stderr, "dfq-bench-render: cannot create LCM\n");
        goto out;
    }
    lcm_subscribe(b.lcm, DFQ_CHANNEL_OBSERVATION, on_obs, &b);
    lcm_subscribe(b.lcm, DFQ_CHANNEL_STATUS, on_status, &b);
    /* wait for the daemon: ask for its status until it answers (10 s at most) */
    for (int k = 0; k < 100 && !b.got_status; k++) {
        dfq_status_request_t q = {utime_now(), "render", 1};
        dfq_status_request_t_publish(b.lcm, DFQ_CHANNEL_STATUS_REQUEST, &q);
        wait_for(&b, &b.got_status, 100000);
    }
    if (!b.got_status) {
        fprintf(stderr, "dfq-bench-render: no render daemon answers\n");
        goto out;
    }
    dfq_rng rng;
    dfq_rng_seed(&rng, 7);
    long episodes = 0;
    /* warm-up: one episode, not measured */
    if (start_episode(&b)) {
        fprintf(stderr, "dfq-bench-render: no observation after an episode start\n");
        goto out;
    }
    int64_t t0 = now_us();
    for (long k = 0; k < steps; k++) {
        if (b.terminal || b.timeout) {
            if (start_episode(&b)) {
                fprintf(stderr, "dfq-bench-render: no observation after an episode start\n");
                goto out;
            }
            episodes++;
        }
        dfq_action_t a = {utime_now(), b.episode, b.step, (int8_t)dfq_rng_below(&rng, 4)};
        int32_t want = b.step + 1;
        b.got_obs = 0;
        int64_t s = now_us();
        dfq_action_t_publish(b.lcm, DFQ_CHANNEL_ACTION, &a);
        if (wait_for(&b, &b.got_obs, 2000000) || b.step != want) {
            fprintf(stderr, "dfq-bench-render: step %ld: no answer (or a wrong one) within 2 s\n", k);
            goto out;
        }
        lat[k] = now_us() - s;
    }
    double secs = (now_us() - t0) / 1e6;
    qsort(lat, (size_t)steps, sizeof lat[0], cmp_i64);
    double rate = steps / secs;
    printf("dfq-bench-render: %ld steps (%ld episode restarts) in %.3f s = %.0f steps/s "
           "(target >= 3000)\n",
           steps, episodes, secs, rate);
    printf("round-trip latency us: min %" PRId64 "  median %" PRId64 "  p99 %" PRId64 "  max %" PRId64 "\n",
           lat[0], lat[steps / 2], lat[(size_t)(steps * 0.99)], lat[steps - 1]);
    rc = rate >= min_rate ? 0 : 1;
    if (rc)
        fprintf(stderr, "dfq-bench-render: %.0f steps/s is below --min-rate %.0f\n", rate, min_rate);
out:
    if (b.lcm)
        lcm_destroy(b.lcm);
    free(lat);
    if (child > 0) {
        int st = 0;
        kill(child, SIGTERM);
        waitpid(child, &st, 0);
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            fprintf(stderr, "dfq-bench-render: the render daemon did not exit cleanly\n");
            rc = 1;
        }
    }
    return rc;
}
