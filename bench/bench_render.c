/* bench_render.c: dfq-bench-render, the render daemon's round-trip rate over LCM: publish an
 * action, wait for the observation that answers it, repeat; episodes are restarted at random
 * starts as they end (their round trips count in the wall time but not as steps). Prints
 * steps/s and the min/median/max round-trip latency. Run it inside a private network
 * namespace (tools/dfq-netns), either beside a running dfq-render or with --render PATH so it
 * starts (and stops) the daemon itself (with --gl NAME as its DFQ_GL). Target: >= 3000
 * steps/s (issue 4).
 *
 * --images N instead renders N noisy 30 x 30 observations in this process with each GL back
 * end built (dfq_gl_render_observe, no LCM), and prints images/s of each and their ratio. */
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
#include "dfq_daemon.h"
#include "dfq_options.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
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
    int64_t end = dfq_daemon_monotonic_us() + timeout_us;
    while (!*flag) {
        int64_t left = end - dfq_daemon_monotonic_us();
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
    c.utime = dfq_daemon_utime_now();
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

static double seconds_since(int64_t t0_us) { return (dfq_daemon_monotonic_us() - t0_us) / 1e6; }

/* This process's CPU time in microseconds (llvmpipe draws in the calling thread for small
 * images: LP_NUM_THREADS=0), a rate less at the mercy of other processes than wall time. */
static int64_t cpu_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* --images: n observations with each back end built, the same states and noise for each, in
 * 5 rounds that alternate the back ends (so a change in the machine's load hits both); the
 * best round counts, by wall and by CPU time. Returns the lower of the two best wall-time
 * rates in images/s, -1 on a failure. */
static double bench_images(long n, double sigma)
{
    enum { ROUNDS = 5 };
    static const dfq_gl_backend all[] = {DFQ_GL_OSMESA, DFQ_GL_EGL};
    dfq_gl_render *gl[2] = {NULL, NULL};
    double best[2] = {0, 0}, best_cpu[2] = {0, 0}, lowest = -1;
    uint8_t bytes[900];
    int rc = 0;
    for (int k = 0; k < 2 && !rc; k++)
        if (dfq_gl_backend_built(all[k]) && (rc = dfq_gl_render_create_with(all[k], 30, 30, 5, &gl[k])))
            fprintf(stderr, "dfq-bench-render: cannot create the %s renderer: %s\n",
                    dfq_gl_backend_name(all[k]), dfq_strerror(rc));
    long per_round = n / ROUNDS > 0 ? n / ROUNDS : 1;
    for (int round = 0; round < ROUNDS && !rc; round++)
        for (int k = 0; k < 2 && !rc; k++) {
            if (!gl[k])
                continue;
            dfq_rng rng;
            dfq_rng_seed(&rng, 7);
            for (int w = 0; w < 100 && !rc; w++) /* warm-up: the context is made current again */
                rc = dfq_gl_render_observe(gl[k], (dfq_state){0.5, 0.5}, sigma, &rng, bytes);
            int64_t t0 = dfq_daemon_monotonic_us(), c0 = cpu_us();
            for (long i = 0; i < per_round && !rc; i++) {
                dfq_state s = {6.0 * dfq_rng_uniform(&rng), 6.0 * dfq_rng_uniform(&rng)};
                rc = dfq_gl_render_observe(gl[k], s, sigma, &rng, bytes);
            }
            double rate = per_round / seconds_since(t0), cpu_rate = per_round * 1e6 / (cpu_us() - c0 + 1);
            best[k] = rate > best[k] ? rate : best[k];
            best_cpu[k] = cpu_rate > best_cpu[k] ? cpu_rate : best_cpu[k];
        }
    for (int k = 0; k < 2; k++) {
        dfq_gl_render_destroy(gl[k]);
        if (!rc && best[k] > 0) {
            printf("dfq-bench-render: %-6s %.0f images/s, %.0f per CPU second (30 x 30, noise %g; "
                   "best of %d rounds of %ld)\n", dfq_gl_backend_name(all[k]), best[k], best_cpu[k],
                   sigma, ROUNDS, per_round);
            lowest = lowest < 0 || best[k] < lowest ? best[k] : lowest;
        }
    }
    if (rc) {
        fprintf(stderr, "dfq-bench-render: rendering failed: %s\n", dfq_strerror(rc));
        return -1;
    }
    if (best[0] > 0 && best[1] > 0)
        printf("dfq-bench-render: egl / osmesa = %.2f (wall), %.2f (CPU)\n", best[1] / best[0],
               best_cpu[1] / best_cpu[0]);
    return lowest;
}

/* Starts the render daemon at path as a child (DFQ_GL=gl unless gl is NULL); its pid or -1. */
static pid_t start_render(const char *path, const char *noise, const char *seed, const char *url,
                          const char *gl)
{
    pid_t child = fork();
    if (child == 0) {
        if (gl)
            setenv("DFQ_GL", gl, 1);
        char *args[] = {(char *)path, "--noise", (char *)noise, "--seed", (char *)seed,
                        url ? "--lcm-url" : NULL, (char *)url, NULL};
        execv(path, args);
        fprintf(stderr, "dfq-bench-render: cannot run %s: %s\n", path, strerror(errno));
        _exit(127);
    }
    if (child < 0)
        perror("dfq-bench-render: fork");
    return child;
}

typedef struct bench_render_options {
    const char *render, *url, *noise, *seed;
    int gl; /* index into gl_names: 0 none, 1 osmesa, 2 egl */
    long steps, images;
    double min_rate;
} bench_render_options;

static const char *const gl_names[] = {NULL, "osmesa", "egl"};
static const dfq_opt_choice gl_choices[] = {{"osmesa", 1}, {"egl", 2}, {NULL, 0}};

#define O bench_render_options
static const dfq_opt bench_render_table[] = {
    DFQ_OPT_STRING_ENTRY(O, render, "render", "PATH",
                         "start PATH (dfq-render) as a child with --noise and --seed,\n"
                         "and stop it at the end"),
    DFQ_OPT_CHOICE_ENTRY(O, gl, "gl", gl_choices, "osmesa|egl", "the child's DFQ_GL"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, steps, "steps", 1, 100000000, "N", "round trips"),
    DFQ_OPT_STRING_ENTRY(O, noise, "noise", "SIGMA", "the image noise"),
    DFQ_OPT_STRING_ENTRY(O, seed, "seed", "N", "the child's seed"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, images, "images", 0, 100000000, "N",
                      "instead, render N noisy 30 x 30 observations in this process\n"
                      "with each GL back end built (0: round trips)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, min_rate, "min-rate", 0, 1e12, "R",
                      "exit 1 if the rate (steps/s, or images/s of the slowest\n"
                      "back end) is below R"),
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM URL (default: LCM's own)"),
};
#undef O

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-bench-render");
    bench_render_options o = {.noise = "0.1", .seed = "1", .steps = 20000};
    dfq_opt_group group = {NULL, bench_render_table, DFQ_OPT_COUNT(bench_render_table), &o};
    dfq_opts opts = {.program = "dfq-bench-render", .usage = "[options]",
                     .about = "Round trips action -> observation with the render daemon over LCM (run\n"
                              "inside tools/dfq-netns), or --images N renders in this process.",
                     .groups = &group, .ngroups = 1};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);
    const char *render = o.render, *url = o.url, *noise = o.noise, *seed = o.seed, *gl = gl_names[o.gl];
    long steps = o.steps, images = o.images;
    double min_rate = o.min_rate;

    if (images > 0) {
        double lowest = bench_images(images, strtod(noise, NULL));
        if (lowest >= 0 && lowest < min_rate)
            fprintf(stderr, "dfq-bench-render: %.0f images/s is below --min-rate %.0f\n", lowest,
                    min_rate);
        return lowest >= min_rate ? 0 : 1;
    }
    pid_t child = -1;
    if (render && (child = start_render(render, noise, seed, url, gl)) < 0)
        return 1;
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
        dfq_status_request_t q = {dfq_daemon_utime_now(), "render", 1};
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
    int64_t t0 = dfq_daemon_monotonic_us();
    for (long k = 0; k < steps; k++) {
        if (b.terminal || b.timeout) {
            if (start_episode(&b)) {
                fprintf(stderr, "dfq-bench-render: no observation after an episode start\n");
                goto out;
            }
            episodes++;
        }
        dfq_action_t a = {dfq_daemon_utime_now(), b.episode, b.step, (int8_t)dfq_rng_below(&rng, 4)};
        int32_t want = b.step + 1;
        b.got_obs = 0;
        int64_t s = dfq_daemon_monotonic_us();
        dfq_action_t_publish(b.lcm, DFQ_CHANNEL_ACTION, &a);
        if (wait_for(&b, &b.got_obs, 2000000) || b.step != want) {
            fprintf(stderr, "dfq-bench-render: step %ld: no answer (or a wrong one) within 2 s\n", k);
            goto out;
        }
        lat[k] = dfq_daemon_monotonic_us() - s;
    }
    double secs = seconds_since(t0);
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
