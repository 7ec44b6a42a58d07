/* dfq_render.c: dfq-render, the render daemon. It holds the simulated grid world
 * (lib/dfq_world), starts episodes on episode_control_t, applies action_t, and answers each
 * with an observation_t rendered off-screen (OSMesa or EGL) with seeded sensor noise. Malformed,
 * oversized, out-of-sequence and foreign messages are logged, counted in status_t and
 * dropped; the daemon keeps serving. SIGINT/SIGTERM stop it cleanly.
 *
 * Random numbers: the seed (--seed, or an episode_control_t with reseed) seeds a dfq_rng
 * `base`; random starts draw from dfq_rng_split(&base, 1), noise from
 * dfq_rng_split(&base, 2), one dfq_rng_normal per pixel in pixel order.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/lcm.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_world.h"
#include "dfq_world_server.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

#define NAME "render"
/* Size limits of the requests, far above their encoded sizes (action 21 bytes, control
 * 42, a status request with a short name ~ 30). */

typedef struct render_daemon {
    lcm_t *lcm;
    dfq_gl_render *gl;
    dfq_daemon_counters ctr;
    double sigma;
    dfq_rng start_rng, noise_rng;
    int width, height, ppm;
    uint8_t *bytes;
    dfq_world_episode ep;
    int64_t episode; /* current episode number, 0 before the first */
    int running;     /* an episode has been started */
    int last_action;
    double last_reward;
    int64_t status_interval_us;
    char detail[128];
} render_daemon;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: dfq-render [options]\n"
            "The render daemon: the grid world of docs/world.md, rendered off-screen with OpenGL;\n"
            "the environment variable DFQ_GL=osmesa|egl chooses the back end (now: %s).\n"
            "Listens on " DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION " and "
            DFQ_CHANNEL_STATUS_REQUEST ";\n"
            "publishes " DFQ_CHANNEL_OBSERVATION " (one per episode start and per action) and "
            DFQ_CHANNEL_STATUS ".\n\n"
            "  --lcm-url URL          LCM provider (default: $LCM_DEFAULT_URL or LCM's default)\n"
            "  --noise SIGMA          sensor noise standard deviation, 0..10 (default 0.1)\n"
            "  --seed N               seed of starts and noise (default 1)\n"
            "  --width W, --height H  image size in pixels, 1..4096 (default 30 x 30)\n"
            "  --ppm P                pixels per metre, 1..1000 (default 5)\n"
            "  --status-interval S    seconds between status heartbeats (default 1)\n"
            "  --help                 this text\n", dfq_gl_backend_chosen());
}

static int bad_arg(const char *opt, const char *val, const char *why)
{
    fprintf(stderr, "dfq-render: bad %s '%s': %s (try --help)\n", opt, val ? val : "", why);
    return 2;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

static int parse_int(const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_u64(const char *s, uint64_t *out)
{
    char *end;
    errno = 0;
    if (*s == '-')
        return -1;
    unsigned long long v = strtoull(s, &end, 0);
    if (errno || end == s || *end)
        return -1;
    *out = (uint64_t)v;
    return 0;
}

static void seed_streams(render_daemon *d, uint64_t seed)
{
    dfq_rng base;
    dfq_rng_seed(&base, seed);
    d->start_rng = dfq_rng_split(&base, 1);
    d->noise_rng = dfq_rng_split(&base, 2);
}

static void publish_status(render_daemon *d, int64_t request_id)
{
    dfq_status_t st;
    snprintf(d->detail, sizeof d->detail, "%dx%d %d px/m noise %g%s", d->width, d->height, d->ppm,
             d->sigma, d->running ? "" : ", no episode yet");
    dfq_daemon_fill_status(&d->ctr, NAME, d->detail, d->episode, d->running ? d->ep.steps : 0, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(d->lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        d->ctr.published++;
}

static void publish_observation(render_daemon *d)
{
    if (dfq_gl_render_observe(d->gl, d->ep.state, d->sigma, &d->noise_rng, d->bytes) != 0) {
        fprintf(stderr, "dfq-render: rendering failed; stopping\n");
        dfq_daemon_request_stop();
        return;
    }
    dfq_observation_t obs;
    memset(&obs, 0, sizeof obs);
    obs.utime = dfq_daemon_utime_now();
    obs.episode = d->episode;
    obs.step = d->ep.steps;
    obs.last_action = (int8_t)d->last_action;
    obs.reward = d->last_reward;
    obs.terminal = d->ep.terminal;
    obs.timeout = d->ep.timeout;
    obs.width = d->width;
    obs.height = d->height;
    obs.num_pixels = d->width * d->height;
    obs.pixels = d->bytes;
    obs.noise_sigma = d->sigma;
    obs.pixels_per_metre = d->ppm;
    obs.has_true_state = 1;
    obs.true_x = d->ep.state.x;
    obs.true_y = d->ep.state.y;
    if (dfq_observation_t_publish(d->lcm, DFQ_CHANNEL_OBSERVATION, &obs) == 0)
        d->ctr.published++;
    else
        fprintf(stderr, "dfq-render: publishing an observation failed\n");
}

static void on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    render_daemon *d = user;
    dfq_episode_control_t m;
    if (!dfq_world_server_control(&d->ctr, NAME, rbuf, channel, d->episode, &m))
        return;
    if (m.reseed)
        seed_streams(d, (uint64_t)m.seed);
    dfq_state s = m.mode == DFQ_EPISODE_CONTROL_T_START_RANDOM ? dfq_world_random_start(&d->start_rng)
                                                               : (dfq_state){m.x, m.y};
    d->episode = m.episode ? m.episode : d->episode + 1;
    d->running = 1;
    d->last_action = -1;
    d->last_reward = 0.0;
    dfq_world_episode_begin(&d->ep, s);
    publish_observation(d);
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    render_daemon *d = user;
    dfq_action_t m;
    if (!dfq_world_server_action(&d->ctr, NAME, rbuf, channel, &m) ||
        !dfq_world_server_in_sequence(&d->ctr, NAME, channel, &m, d->running, d->episode, &d->ep))
        return;
    double reward;
    dfq_world_episode_step(&d->ep, m.action, &reward);
    d->last_action = m.action;
    d->last_reward = reward;
    publish_observation(d);
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    render_daemon *d = user;
    int64_t id;
    if (dfq_daemon_status_request_for(&d->ctr, NAME, rbuf, channel, &id))
        publish_status(d, id);
}

static int heartbeat(void *user)
{
    publish_status(user, 0);
    return 0;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-render");
    const char *url = NULL;
    double sigma = 0.1, interval = 1.0;
    uint64_t seed = 1;
    long width = DFQ_WORLD_IMAGE_SIDE, height = DFQ_WORLD_IMAGE_SIDE, ppm = DFQ_WORLD_PIXELS_PER_METRE;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--lcm-url") || !strcmp(a, "--noise") || !strcmp(a, "--seed") ||
            !strcmp(a, "--width") || !strcmp(a, "--height") || !strcmp(a, "--ppm") ||
            !strcmp(a, "--status-interval")) {
            if (!v)
                return bad_arg(a, "", "needs a value");
            i++;
        } else {
            return bad_arg("option", a, "unknown");
        }
        if (!strcmp(a, "--lcm-url"))
            url = v;
        else if (!strcmp(a, "--noise") && parse_double(v, 0.0, 10.0, &sigma))
            return bad_arg(a, v, "must be a number in 0..10");
        else if (!strcmp(a, "--seed") && parse_u64(v, &seed))
            return bad_arg(a, v, "must be a non-negative integer");
        else if (!strcmp(a, "--width") && parse_int(v, 1, DFQ_GL_RENDER_MAX_SIDE, &width))
            return bad_arg(a, v, "must be an integer in 1..4096");
        else if (!strcmp(a, "--height") && parse_int(v, 1, DFQ_GL_RENDER_MAX_SIDE, &height))
            return bad_arg(a, v, "must be an integer in 1..4096");
        else if (!strcmp(a, "--ppm") && parse_int(v, 1, 1000, &ppm))
            return bad_arg(a, v, "must be an integer in 1..1000");
        else if (!strcmp(a, "--status-interval") && parse_double(v, 0.001, 3600.0, &interval))
            return bad_arg(a, v, "must be seconds in 0.001..3600");
    }

    render_daemon d;
    memset(&d, 0, sizeof d);
    d.sigma = sigma;
    d.width = (int)width;
    d.height = (int)height;
    d.ppm = (int)ppm;
    d.status_interval_us = (int64_t)(interval * 1e6);
    seed_streams(&d, seed);
    dfq_daemon_counters_init(&d.ctr);

    int rc = dfq_gl_render_create(d.width, d.height, d.ppm, &d.gl);
    if (rc) {
        fprintf(stderr, "dfq-render: cannot create the renderer (%s): %s\n", dfq_gl_backend_chosen(),
                dfq_strerror(rc));
        return 1;
    }
    d.bytes = malloc((size_t)d.width * (size_t)d.height);
    d.lcm = lcm_create(url);
    if (!d.bytes || !d.lcm) {
        fprintf(stderr, "dfq-render: %s\n", d.bytes ? "cannot create the LCM instance (check --lcm-url)"
                                                    : "out of memory");
        free(d.bytes);
        dfq_gl_render_destroy(d.gl);
        return 1;
    }
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, "dfq-render: cannot install signal handlers\n");
        return 1;
    }
    lcm_subscription_t *s1 = lcm_subscribe(d.lcm, DFQ_CHANNEL_EPISODE_CONTROL, on_control, &d);
    lcm_subscription_t *s2 = lcm_subscribe(d.lcm, DFQ_CHANNEL_ACTION, on_action, &d);
    lcm_subscription_t *s3 = lcm_subscribe(d.lcm, DFQ_CHANNEL_STATUS_REQUEST, on_status_request, &d);
    if (!s1 || !s2 || !s3) {
        fprintf(stderr, "dfq-render: cannot subscribe\n");
        rc = DFQ_ERR_LCM;
    } else {
        lcm_subscription_set_queue_capacity(s1, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s2, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s3, DFQ_DAEMON_QUEUE_CAPACITY);
        fprintf(stderr, "dfq-render: serving %dx%d images at %d px/m, noise %g, seed %" PRIu64
                ", GL back end %s\n", d.width, d.height, d.ppm, d.sigma, seed,
                dfq_gl_backend_name(dfq_gl_render_backend(d.gl)));
        rc = dfq_daemon_run(d.lcm, d.status_interval_us, heartbeat, &d);
    }
    if (s1)
        lcm_unsubscribe(d.lcm, s1);
    if (s2)
        lcm_unsubscribe(d.lcm, s2);
    if (s3)
        lcm_unsubscribe(d.lcm, s3);
    fprintf(stderr,
            "dfq-render: stopping: %" PRId64 " received, %" PRId64 " published, dropped %" PRId64
            " malformed, %" PRId64 " oversized, %" PRId64 " out of sequence, %" PRId64 " unknown\n",
            d.ctr.received, d.ctr.published, d.ctr.dropped_malformed, d.ctr.dropped_oversized,
            d.ctr.dropped_out_of_sequence, d.ctr.unknown);
    lcm_destroy(d.lcm);
    dfq_gl_render_destroy(d.gl);
    free(d.bytes);
    if (rc) {
        fprintf(stderr, "dfq-render: %s\n", dfq_strerror(rc));
        return 1;
    }
    return 0;
}
