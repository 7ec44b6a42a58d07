/* dfq_screen_main.c: dfq-screen, the labyrinth server of the paper's camera experiment
 * (section VI): the world server (daemons/world/dfq_world_server.h: the task, its episodes,
 * the request checks, counters and random starts, as dfq-render) with an X display as its
 * front end. Instead of rendering observations it draws the current state on the display
 * (lib/dfq_screen's picture, in a window at a fixed place) and publishes a drawn_t timing
 * signal once the X server has executed the drawing. A camera filming that screen
 * (dfq-camera) pairs the first frame it captures after the signal with it and publishes the
 * observation.
 *
 * Drawing: the picture goes into a server-side pixmap, then one XCopyArea puts it in the
 * window, so a screen capture never sees half a picture; XSync waits until the server has
 * done it. Expose events repaint the window from the pixmap.
 *
 * A repeated action (the agent asks again for the step it already got) re-announces the
 * current drawing with a fresh drawn_t (same frame number) instead of being dropped, so a
 * frame lost between screen and camera does not cost the agent its episode.
 *
 * The screen adds no noise: the camera's sensor does.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_options.h"
#include "dfq_screen.h"
#include "dfq_task.h"
#include "dfq_world.h"
#include "dfq_world_server.h"

#define PROGRAM "dfq-screen"
#define TICK_US 20000 /* X events are handled at least this often */

typedef struct screen_front {
    dfq_screen_layout layout;
    uint8_t *picture; /* [height][width] grey */

    /* X */
    Display *dpy;
    Window win;
    Pixmap pix;
    GC gc;
    XImage *img;
    unsigned long lut[256]; /* grey -> pixel value of the visual */

    int64_t frame;   /* drawings so far */
    int64_t repeats; /* re-announced drawings */
} screen_front;

/* The options of dfq-screen. */
typedef struct screen_options {
    const char *lcm_url, *display, *world;
    int x, y, width, height, ppm, background;
    uint64_t seed;
    double status_interval;
} screen_options;

static const dfq_opt screen_table[] = {
    DFQ_OPT_STRING_ENTRY(screen_options, lcm_url, "lcm-url", "URL",
                         "LCM provider (default: $LCM_DEFAULT_URL or LCM's default)"),
    DFQ_OPT_STRING_ENTRY(screen_options, display, "display", "NAME", "X display (default: $DISPLAY)"),
    DFQ_OPT_STRING_ENTRY(screen_options, world, "world", "NAME",
                         "the world's identity in the task it announces, with the picture's size\n"
                         "(default: screen)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, x, "x", 0, 65535, "X", "the window's left edge on the screen"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, y, "y", 0, 65535, "Y", "the window's top edge on the screen"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, width, "width", 6, DFQ_SCREEN_MAX_SIDE, "W",
                      "the picture's width in screen pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, height, "height", 6, DFQ_SCREEN_MAX_SIDE, "H",
                      "the picture's height in screen pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, ppm, "ppm", 0, DFQ_SCREEN_MAX_SIDE, "P",
                      "screen pixels per metre, the world centred (0: the largest whose 6 m fit\n"
                      "90 % of the shorter side: 36 at 320 x 240)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, screen_options, background, "background", 0, 255, "V",
                      "grey level around the world"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_U64, screen_options, seed, "seed", 0, 2147483647.0, "N", "seed of the random starts"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, screen_options, status_interval, "status-interval", 0.001, 3600, "S",
                      "seconds between status heartbeats"),
};

static int io_error_handler(Display *dpy)
{
    (void)dpy;
    fprintf(stderr, PROGRAM ": lost the connection to the X display; exiting\n");
    exit(1);
}

/* ---- X ------------------------------------------------------------------------------- */

static int mask_shift(unsigned long mask, int *bits)
{
    int shift = 0, n = 0;
    while (mask && !(mask & 1)) {
        mask >>= 1;
        shift++;
    }
    while (mask & 1) {
        mask >>= 1;
        n++;
    }
    *bits = n;
    return shift;
}

/* grey level -> pixel of a TrueColor visual */
static unsigned long grey_pixel(const Visual *v, unsigned g)
{
    unsigned long p = 0;
    const unsigned long masks[3] = {v->red_mask, v->green_mask, v->blue_mask};
    for (int k = 0; k < 3; k++) {
        int bits, shift = mask_shift(masks[k], &bits);
        unsigned long c = bits >= 8 ? (unsigned long)g << (bits - 8) : (unsigned long)g >> (8 - bits);
        p |= c << shift;
    }
    return p;
}

static int open_x(screen_front *d, const char *display, int x, int y)
{
    d->dpy = XOpenDisplay(display);
    if (!d->dpy) {
        fprintf(stderr, PROGRAM ": cannot open the X display '%s'\n",
                display ? display : (getenv("DISPLAY") ? getenv("DISPLAY") : "(DISPLAY not set)"));
        return -1;
    }
    XSetIOErrorHandler(io_error_handler);
    int scr = DefaultScreen(d->dpy);
    Visual *vis = DefaultVisual(d->dpy, scr);
    int depth = DefaultDepth(d->dpy, scr);
    if (vis->class != TrueColor || depth < 15) {
        fprintf(stderr, PROGRAM ": the display needs a TrueColor visual of depth 15 or more (has class %d, depth %d)\n",
                vis->class, depth);
        return -1;
    }
    for (unsigned g = 0; g < 256; g++)
        d->lut[g] = grey_pixel(vis, g);
    const unsigned w = (unsigned)d->layout.width, h = (unsigned)d->layout.height;
    XSetWindowAttributes wa;
    memset(&wa, 0, sizeof wa);
    wa.override_redirect = True; /* no window manager moves or decorates it */
    wa.background_pixel = d->lut[d->layout.background];
    wa.event_mask = ExposureMask | StructureNotifyMask;
    d->win = XCreateWindow(d->dpy, RootWindow(d->dpy, scr), x, y, w, h, 0, depth, InputOutput, vis,
                           CWOverrideRedirect | CWBackPixel | CWEventMask, &wa);
    XStoreName(d->dpy, d->win, "dfq-screen: the labyrinth");
    d->pix = XCreatePixmap(d->dpy, d->win, w, h, (unsigned)depth);
    d->gc = XCreateGC(d->dpy, d->win, 0, NULL);
    char *data = malloc((size_t)w * h * 4);
    d->img = data ? XCreateImage(d->dpy, vis, (unsigned)depth, ZPixmap, 0, data, w, h, 32, 0) : NULL;
    if (!d->img) {
        free(data);
        fprintf(stderr, PROGRAM ": cannot create the image (out of memory)\n");
        return -1;
    }
    XMapRaised(d->dpy, d->win);
    /* wait until the window is mapped, so the first drawing is visible */
    for (;;) {
        XEvent ev;
        XNextEvent(d->dpy, &ev);
        if (ev.type == MapNotify)
            break;
    }
    return 0;
}

static void close_x(screen_front *d)
{
    if (!d->dpy)
        return;
    if (d->img)
        XDestroyImage(d->img); /* frees the data too */
    if (d->gc)
        XFreeGC(d->dpy, d->gc);
    if (d->pix)
        XFreePixmap(d->dpy, d->pix);
    if (d->win)
        XDestroyWindow(d->dpy, d->win);
    XCloseDisplay(d->dpy);
    d->dpy = NULL;
}

/* Repaints the window from the pixmap (one request: a capture sees all of it or none). */
static void show(screen_front *d)
{
    XCopyArea(d->dpy, d->pix, d->win, d->gc, 0, 0, (unsigned)d->layout.width, (unsigned)d->layout.height, 0, 0);
}

/* Draws the picture of state (NULL: the maze without the agent) and waits until the X
 * server has put it on the screen. */
static void draw(screen_front *d, const dfq_state *state)
{
    dfq_screen_render(&d->layout, state, d->picture);
    const int w = d->layout.width, h = d->layout.height;
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++)
            XPutPixel(d->img, c, r, d->lut[d->picture[(size_t)r * (size_t)w + (size_t)c]]);
    XPutImage(d->dpy, d->pix, d->gc, d->img, 0, 0, 0, 0, (unsigned)w, (unsigned)h);
    show(d);
    XSync(d->dpy, False);
}

static void handle_x_events(screen_front *d)
{
    while (XPending(d->dpy)) {
        XEvent ev;
        XNextEvent(d->dpy, &ev);
        if (ev.type == Expose && ev.xexpose.count == 0)
            show(d);
    }
    XFlush(d->dpy);
}

/* ---- the world server's front end ------------------------------------------------------ */

static void announce(dfq_world_server *s, const screen_front *d)
{
    dfq_world_position p;
    dfq_world_server_position(s, &p);
    dfq_world_bus_publish_drawn(&s->bus, &p, d->frame, d->layout.width, d->layout.height, d->layout.ppm);
}

/* A new state: drawn and announced (before the first episode: the maze alone, silently). */
static int present(dfq_world_server *s, void *self)
{
    screen_front *d = self;
    if (!s->running) {
        draw(d, NULL);
        return 0;
    }
    d->frame++;
    draw(d, &(dfq_state){s->ep.state.v[0], s->ep.state.v[1]});
    announce(s, d);
    return 0;
}

/* Asked again for the step it already got: say again that it is on screen. */
static int repeat(dfq_world_server *s, void *self)
{
    screen_front *d = self;
    d->repeats++;
    show(d);
    XSync(d->dpy, False);
    announce(s, d);
    return 0;
}

static void describe(const dfq_world_server *s, void *self, char *buf, size_t n)
{
    (void)s;
    const screen_front *d = self;
    snprintf(buf, n, "%dx%d picture, %d px/m; %" PRId64 " drawings, %" PRId64 " re-announced", d->layout.width,
             d->layout.height, d->layout.ppm, d->frame, d->repeats);
}

static void tick(dfq_world_server *s, void *self)
{
    (void)s;
    handle_x_events(self);
}

/* Opens the window and serves the maze on it. 0, or 1 after a message. */
static int serve(const screen_options *o)
{
    screen_front d;
    memset(&d, 0, sizeof d);
    dfq_screen_layout_default(&d.layout, o->width, o->height);
    if (o->ppm > 0) {
        d.layout.ppm = o->ppm;
        d.layout.left = (o->width - DFQ_WORLD_CELLS * o->ppm) / 2;
        d.layout.top = (o->height - DFQ_WORLD_CELLS * o->ppm) / 2;
    }
    d.layout.background = (uint8_t)o->background;
    d.picture = malloc((size_t)d.layout.width * (size_t)d.layout.height);
    if (!d.picture) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    if (open_x(&d, o->display, o->x, o->y) != 0) {
        close_x(&d);
        free(d.picture);
        return 1;
    }
    fprintf(stderr, PROGRAM ": drawing a %dx%d picture (%d px/m, world at %d,%d) at %d,%d on display %s\n",
            d.layout.width, d.layout.height, d.layout.ppm, d.layout.left, d.layout.top, o->x, o->y,
            DisplayString(d.dpy));
    const dfq_world_server_config cfg = {"screen", PROGRAM, o->lcm_url, dfq_task_maze(), o->seed,
                                         o->status_interval, o->world, d.layout.width, d.layout.height, 0.0, 1};
    /* the maze without the agent until the first episode */
    const dfq_world_front front = {.present = present, .show_at_start = 1, .repeat = repeat, .describe = describe,
                                   .tick = tick, .tick_us = TICK_US, .self = &d};
    int rc = dfq_world_server_run(&cfg, &front);
    close_x(&d);
    free(d.picture);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    screen_options o = {NULL, NULL, NULL, 0, 0, 320, 240, 0, 32, 1, 1.0};
    const dfq_opt_group groups[] = {{NULL, screen_table, DFQ_OPT_COUNT(screen_table), &o}};
    dfq_opts opts = {
        .program = PROGRAM,
        .about = "The labyrinth server (paper section VI): the world server with the grid world of\n"
                 "docs/world.md drawn on an X display for a camera to film. Listens on\n" DFQ_CHANNEL_EPISODE_CONTROL
                 ", " DFQ_CHANNEL_ACTION " and " DFQ_CHANNEL_STATUS_REQUEST "; draws every new state and\n"
                 "publishes " DFQ_CHANNEL_DRAWN " when it is on screen, and " DFQ_CHANNEL_STATUS ".",
        .epilog = "Capture the window with e.g. GStreamer's ximagesrc startx=X starty=Y endx=X+W-1 endy=Y+H-1.",
        .groups = groups,
        .ngroups = 1,
    };
    int rc = dfq_opts_parse(&opts, argc, argv, NULL);
    rc = rc == DFQ_OPTS_OK ? serve(&o) : dfq_opts_exit_status(rc);
    dfq_opts_free(&opts);
    return rc;
}
