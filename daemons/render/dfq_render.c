/* dfq_render.c: dfq-render, the world server (daemons/world/dfq_world_server.h) with the
 * OpenGL renderer as its sensor: it holds the task (the maze of lib/dfq_task), starts episodes
 * on episode_control_t, applies action_t, and answers each with an observation_t rendered
 * off-screen (OSMesa or EGL) with seeded sensor noise, one dfq_rng_normal per pixel in
 * pixel order from the server's noise stream. Malformed, oversized, out-of-sequence and
 * foreign messages are logged, counted in status_t and dropped (the world server);
 * SIGINT/SIGTERM stop it cleanly.
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_task.h"
#include "dfq_world.h"
#include "dfq_world_server.h"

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

/* The renderer as a sensor of the maze's state (x, y). */
typedef struct render_front {
    dfq_gl_render *gl;
    dfq_sensor sensor;
    uint8_t *bytes;
    int ppm;
} render_front;

static int gl_observe(const dfq_sensor *sn, const dfq_task_state *s, dfq_rng *rng, uint8_t *pixels)
{
    return dfq_gl_render_observe(sn->self, (dfq_state){s->v[0], s->v[1]}, sn->sigma, rng, pixels);
}

static int present(dfq_world_server *s, void *self)
{
    render_front *f = self;
    return dfq_world_server_publish_observed(s, &f->sensor, f->bytes, f->ppm);
}

static void describe(const dfq_world_server *s, void *self, char *buf, size_t n)
{
    (void)s;
    const render_front *f = self;
    snprintf(buf, n, "%dx%d %d px/m noise %g, GL back end %s", f->sensor.width, f->sensor.height, f->ppm,
             f->sensor.sigma, dfq_gl_backend_name(dfq_gl_render_backend(f->gl)));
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

    render_front f;
    memset(&f, 0, sizeof f);
    f.ppm = (int)ppm;
    int rc = dfq_gl_render_create((int)width, (int)height, f.ppm, &f.gl);
    if (rc) {
        fprintf(stderr, "dfq-render: cannot create the renderer (%s): %s\n", dfq_gl_backend_chosen(),
                dfq_strerror(rc));
        return 1;
    }
    f.sensor = (dfq_sensor){(int)width, (int)height, gl_observe, f.gl, sigma};
    f.bytes = malloc((size_t)width * (size_t)height);
    if (!f.bytes) {
        fprintf(stderr, "dfq-render: out of memory\n");
        dfq_gl_render_destroy(f.gl);
        return 1;
    }
    const dfq_world_server_config cfg = {"render", "dfq-render", url, dfq_task_maze(), seed, interval};
    const dfq_world_front front = {.present = present, .describe = describe, .self = &f};
    rc = dfq_world_server_run(&cfg, &front);
    dfq_gl_render_destroy(f.gl);
    free(f.bytes);
    return rc;
}
