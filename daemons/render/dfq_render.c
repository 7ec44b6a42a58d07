/* dfq_render.c: dfq-render, the world server (daemons/world/dfq_world_server.h) with the
 * OpenGL renderer as its sensor: it holds the task (the maze of lib/dfq_task; --task slotcar
 * the slot-car racer of lib/dfq_slotcar, seen through lib's reference sensor, which has no
 * OpenGL rendering yet), starts episodes on episode_control_t, applies action_t, and answers
 * each with an observation_t rendered off-screen (OSMesa or EGL) with seeded sensor noise,
 * one dfq_rng_normal per pixel in pixel order from the server's noise stream; an action that
 * asks again for the step the agent already got (its observation was lost) is answered with
 * the same image. Malformed, oversized, out-of-sequence and foreign messages are logged,
 * counted in status_t and dropped (the world server); SIGINT/SIGTERM stop it cleanly.
 */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_options.h"
#include "dfq_slotcar.h"
#include "dfq_task.h"
#include "dfq_world.h"
#include "dfq_world_server.h"

/* The options of dfq-render. */
enum { TASK_MAZE, TASK_SLOTCAR };
static const dfq_opt_choice tasks[] = {{"maze", TASK_MAZE}, {"slotcar", TASK_SLOTCAR}, {NULL, 0}};

typedef struct render_options {
    const char *lcm_url, *world;
    int task;
    double noise;
    uint64_t seed;
    int width, height, ppm;
    double status_interval, step_period;
    long first_episode;
} render_options;

static const dfq_opt render_table[] = {
    DFQ_OPT_STRING_ENTRY(render_options, lcm_url, "lcm-url", "URL",
                         "LCM provider (default: $LCM_DEFAULT_URL or LCM's default)"),
    DFQ_OPT_STRING_ENTRY(render_options, world, "world", "NAME",
                         "the world's identity in the task it announces (default: render)"),
    DFQ_OPT_CHOICE_ENTRY(render_options, task, "task", tasks, "maze|slotcar",
                         "the task: the grid world (OpenGL), or the slot-car racer\n"
                         "(lib's reference sensor, 48 x 32 images; --width, --height\n"
                         "and --ppm are the maze's)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, render_options, noise, "noise", 0, 10, "SIGMA",
                      "sensor noise standard deviation"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_U64, render_options, seed, "seed", 0, 2147483647.0, "N", "seed of starts and noise"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, render_options, width, "width", 1, DFQ_GL_RENDER_MAX_SIDE, "W",
                      "image width in pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, render_options, height, "height", 1, DFQ_GL_RENDER_MAX_SIDE, "H",
                      "image height in pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, render_options, ppm, "ppm", 1, 1000, "P", "pixels per metre"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, render_options, status_interval, "status-interval", 0.001, 3600, "S",
                      "seconds between status heartbeats"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, render_options, step_period, "step-period", 0, 1, "S",
                      "answer a step no sooner than S seconds after the previous\n"
                      "observation: a robot that takes real time (results unchanged;\n"
                      "at most 1 s, as the server waits in its handler)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, render_options, first_episode, "first-episode", 1, 1e15, "N",
                      "number the episodes the agent leaves unnumbered from N on, and\n"
                      "for N > 1 (a resumed run's world) draw starts, noise and motor\n"
                      "noise from streams of their own, not the first world's again"),
};

/* The renderer as a sensor of the maze's state (x, y). */
typedef struct render_front {
    dfq_gl_render *gl;
    dfq_sensor sensor;
    uint8_t *bytes; /* the last image published */
    int ppm;
    int64_t repeats; /* observations published again for an agent that asked again */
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

/* The agent lost the observation of this step and asked again: the same image. */
static int repeat(dfq_world_server *s, void *self)
{
    render_front *f = self;
    f->repeats++;
    return dfq_world_server_publish_again(s, &f->sensor, f->bytes, f->ppm);
}

static void describe(const dfq_world_server *s, void *self, char *buf, size_t n)
{
    (void)s;
    const render_front *f = self;
    snprintf(buf, n, "%dx%d %d px/m noise %g, %" PRId64 " observations sent again, %s%s", f->sensor.width,
             f->sensor.height, f->ppm, f->sensor.sigma, f->repeats, f->gl ? "GL back end " : "lib's reference sensor",
             f->gl ? dfq_gl_backend_name(dfq_gl_render_backend(f->gl)) : "");
}

/* Serves the slot car through lib's reference sensor. 0, or 1 after a message. */
static int serve_slotcar(const render_options *o)
{
    render_front f;
    memset(&f, 0, sizeof f);
    f.ppm = DFQ_SLOTCAR_PIXELS_PER_METRE;
    f.sensor = dfq_slotcar_sensor(o->noise);
    f.bytes = malloc((size_t)f.sensor.width * (size_t)f.sensor.height);
    if (!f.bytes) {
        fprintf(stderr, "dfq-render: out of memory\n");
        return 1;
    }
    const dfq_world_server_config cfg = {"render", "dfq-render", o->lcm_url, dfq_task_slotcar(), o->seed,
                                         o->status_interval, o->world, f.sensor.width, f.sensor.height, o->step_period,
                                         o->first_episode};
    const dfq_world_front front = {.present = present, .repeat = repeat, .describe = describe, .self = &f};
    int rc = dfq_world_server_run(&cfg, &front);
    free(f.bytes);
    return rc;
}

/* Creates the renderer and serves the maze with it. 0, or 1 after a message. */
static int serve(const render_options *o)
{
    if (o->task == TASK_SLOTCAR)
        return serve_slotcar(o);
    render_front f;
    memset(&f, 0, sizeof f);
    f.ppm = o->ppm;
    int rc = dfq_gl_render_create(o->width, o->height, f.ppm, &f.gl);
    if (rc) {
        fprintf(stderr, "dfq-render: cannot create the renderer (%s): %s\n", dfq_gl_backend_chosen(),
                dfq_strerror(rc));
        return 1;
    }
    f.sensor = (dfq_sensor){o->width, o->height, gl_observe, f.gl, o->noise};
    f.bytes = malloc((size_t)o->width * (size_t)o->height);
    if (!f.bytes) {
        fprintf(stderr, "dfq-render: out of memory\n");
        dfq_gl_render_destroy(f.gl);
        return 1;
    }
    const dfq_world_server_config cfg = {"render", "dfq-render", o->lcm_url, dfq_task_maze(), o->seed,
                                         o->status_interval, o->world, o->width, o->height, o->step_period,
                                         o->first_episode};
    const dfq_world_front front = {.present = present, .repeat = repeat, .describe = describe, .self = &f};
    rc = dfq_world_server_run(&cfg, &front);
    dfq_gl_render_destroy(f.gl);
    free(f.bytes);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-render");
    render_options o = {NULL, NULL, TASK_MAZE, 0.1, 1, DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_PIXELS_PER_METRE, 1.0, 0.0, 1};
    char about[512];
    snprintf(about, sizeof about,
             "The render daemon: the world server with the grid world of docs/world.md, rendered\n"
             "off-screen with OpenGL; the environment variable DFQ_GL=osmesa|egl chooses the back end\n"
             "(now: %s). Listens on " DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION " and "
             DFQ_CHANNEL_STATUS_REQUEST ";\npublishes " DFQ_CHANNEL_OBSERVATION
             " (one per episode start and per action), " DFQ_CHANNEL_TASK " (its task, at the start\n"
             "and with every heartbeat) and " DFQ_CHANNEL_STATUS ".",
             dfq_gl_backend_chosen());
    const dfq_opt_group groups[] = {{NULL, render_table, DFQ_OPT_COUNT(render_table), &o}};
    dfq_opts opts = {.program = "dfq-render", .about = about, .groups = groups, .ngroups = 1};
    int rc = dfq_opts_parse(&opts, argc, argv, NULL);
    if (rc == DFQ_OPTS_OK)
        rc = serve(&o);
    else
        rc = dfq_opts_exit_status(rc);
    dfq_opts_free(&opts);
    return rc;
}
