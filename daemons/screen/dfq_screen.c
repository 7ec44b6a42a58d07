/* dfq_screen.c: dfq-screen, the labyrinth server of the paper's camera experiment (section VI).
 * It holds the simulated grid world like dfq-render (episode_control_t starts episodes,
 * action_t moves the agent, the same checks, counters and random starts), but instead of
 * rendering observations it draws the current state on an X display (lib/dfq_screen's
 * picture, in a window at a fixed place) and publishes a drawn_t timing signal once the X
 * server has executed the drawing. A camera filming that screen (dfq-camera) pairs the first
 * frame it captures after the signal with it and publishes the observation.
 *
 * Drawing: the picture goes into a server-side pixmap, then one XCopyArea puts it in the
 * window, so a screen capture never sees half a picture; XSync waits until the server has
 * done it. Expose events repaint the window from the pixmap.
 *
 * A repeated action (the agent asks again for the step it already got) re-announces the
 * current drawing with a fresh drawn_t (same frame number) instead of being dropped, so a
 * frame lost between screen and camera does not cost the agent its episode.
 *
 * Random numbers as dfq-render: the seed seeds a dfq_rng `base`; random starts draw from
 * dfq_rng_split(&base, 1). (The screen adds no noise: the camera's sensor does.)
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <lcm/lcm.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_screen.h"
#include "dfq_world.h"
#include "dfq_world_server.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

#define NAME "screen"
#define PROGRAM "dfq-screen"
#define TICK_US 20000 /* X events are handled at least this often */

typedef struct screen_daemon {
    lcm_t *lcm;
    dfq_daemon_counters ctr;
    dfq_rng start_rng;
    dfq_screen_layout layout;
    uint8_t *picture; /* [height][width] grey */

    /* X */
    Display *dpy;
    Window win;
    Pixmap pix;
    GC gc;
    XImage *img;
    unsigned long lut[256]; /* grey -> pixel value of the visual */

    dfq_world_episode ep;
    int64_t episode; /* current episode number, 0 before the first */
    int running;
    int last_action;
    double last_reward;
    int64_t frame;   /* drawings so far */
    int64_t repeats; /* re-announced drawings */
    int64_t status_interval_us, next_status_us;
    char detail[160];
} screen_daemon;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " [options]\n"
            "The labyrinth server (paper section VI): the grid world of docs/world.md drawn on an\n"
            "X display for a camera to film. Listens on " DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION
            " and " DFQ_CHANNEL_STATUS_REQUEST ";\n"
            "draws every new state and publishes " DFQ_CHANNEL_DRAWN " when it is on screen, and "
            DFQ_CHANNEL_STATUS ".\n\n"
            "  --lcm-url URL          LCM provider (default: $LCM_DEFAULT_URL or LCM's default)\n"
            "  --display NAME         X display (default: $DISPLAY)\n"
            "  --x X, --y Y           the window's top-left corner on the screen (default 0 0)\n"
            "  --width W, --height H  the picture in screen pixels (default 320 x 240)\n"
            "  --ppm P                screen pixels per metre (default: the largest whose 6 m fit\n"
            "                         90 %% of the shorter side: 36 at 320 x 240), world centred\n"
            "  --background V         grey level 0..255 around the world (default 32)\n"
            "  --seed N               seed of the random starts (default 1)\n"
            "  --status-interval S    seconds between status heartbeats (default 1)\n"
            "  --help                 this text\n"
            "Capture the window with e.g. GStreamer's ximagesrc startx=X starty=Y endx=X+W-1 endy=Y+H-1.\n");
}

static int bad_arg(const char *opt, const char *val, const char *why)
{
    fprintf(stderr, PROGRAM ": bad %s '%s': %s (try --help)\n", opt, val ? val : "", why);
    return 2;
}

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

static int open_x(screen_daemon *d, const char *display, int x, int y)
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

static void close_x(screen_daemon *d)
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
static void show(screen_daemon *d)
{
    XCopyArea(d->dpy, d->pix, d->win, d->gc, 0, 0, (unsigned)d->layout.width, (unsigned)d->layout.height, 0, 0);
}

/* Draws the picture of the current state (no agent before the first episode) and waits until
 * the X server has put it on the screen. */
static void draw(screen_daemon *d)
{
    dfq_screen_render(&d->layout, d->running ? &d->ep.state : NULL, d->picture);
    const int w = d->layout.width, h = d->layout.height;
    for (int r = 0; r < h; r++)
        for (int c = 0; c < w; c++)
            XPutPixel(d->img, c, r, d->lut[d->picture[(size_t)r * (size_t)w + (size_t)c]]);
    XPutImage(d->dpy, d->pix, d->gc, d->img, 0, 0, 0, 0, (unsigned)w, (unsigned)h);
    show(d);
    XSync(d->dpy, False);
}

static void handle_x_events(screen_daemon *d)
{
    while (XPending(d->dpy)) {
        XEvent ev;
        XNextEvent(d->dpy, &ev);
        if (ev.type == Expose && ev.xexpose.count == 0)
            show(d);
    }
    XFlush(d->dpy);
}

/* ---- LCM ----------------------------------------------------------------------------- */

static void publish_status(screen_daemon *d, int64_t request_id)
{
    dfq_status_t st;
    snprintf(d->detail, sizeof d->detail, "%dx%d picture, %d px/m; %" PRId64 " drawings, %" PRId64 " re-announced%s",
             d->layout.width, d->layout.height, d->layout.ppm, d->frame, d->repeats,
             d->running ? "" : ", no episode yet");
    dfq_daemon_fill_status(&d->ctr, NAME, d->detail, d->episode, d->running ? d->ep.steps : 0, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(d->lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        d->ctr.published++;
}

static void announce(screen_daemon *d)
{
    dfq_drawn_t m;
    memset(&m, 0, sizeof m);
    m.utime = dfq_daemon_utime_now();
    m.frame = d->frame;
    m.episode = d->episode;
    m.step = d->ep.steps;
    m.last_action = (int8_t)d->last_action;
    m.reward = d->last_reward;
    m.terminal = (int8_t)d->ep.terminal;
    m.timeout = (int8_t)d->ep.timeout;
    m.screen_width = d->layout.width;
    m.screen_height = d->layout.height;
    m.pixels_per_metre = d->layout.ppm;
    m.has_true_state = 1;
    m.true_x = d->ep.state.x;
    m.true_y = d->ep.state.y;
    if (dfq_drawn_t_publish(d->lcm, DFQ_CHANNEL_DRAWN, &m) == 0)
        d->ctr.published++;
    else
        fprintf(stderr, PROGRAM ": publishing a drawn signal failed\n");
}

static void on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    screen_daemon *d = user;
    dfq_episode_control_t m;
    if (!dfq_world_server_control(&d->ctr, NAME, rbuf, channel, d->episode, &m))
        return;
    if (m.reseed) {
        dfq_rng base;
        dfq_rng_seed(&base, (uint64_t)m.seed);
        d->start_rng = dfq_rng_split(&base, 1);
    }
    dfq_state s = m.mode == DFQ_EPISODE_CONTROL_T_START_RANDOM ? dfq_world_random_start(&d->start_rng)
                                                               : (dfq_state){m.x, m.y};
    d->episode = m.episode ? m.episode : d->episode + 1;
    d->running = 1;
    d->last_action = -1;
    d->last_reward = 0.0;
    dfq_world_episode_begin(&d->ep, s);
    d->frame++;
    draw(d);
    announce(d);
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    screen_daemon *d = user;
    dfq_action_t m;
    if (!dfq_world_server_action(&d->ctr, NAME, rbuf, channel, &m))
        return;
    if (d->running && m.episode == d->episode && d->ep.steps > 0 && m.step == d->ep.steps - 1 &&
        m.action == d->last_action) {
        d->repeats++; /* asked again for the step it already got: say again that it is on screen */
        show(d);
        XSync(d->dpy, False);
        announce(d);
        return;
    }
    if (!dfq_world_server_in_sequence(&d->ctr, NAME, channel, &m, d->running, d->episode, &d->ep))
        return;
    double reward;
    dfq_world_episode_step(&d->ep, m.action, &reward);
    d->last_action = m.action;
    d->last_reward = reward;
    d->frame++;
    draw(d);
    announce(d);
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    screen_daemon *d = user;
    int64_t id;
    if (dfq_daemon_status_request_for(&d->ctr, NAME, rbuf, channel, &id))
        publish_status(d, id);
}

static int tick(void *user)
{
    screen_daemon *d = user;
    handle_x_events(d);
    int64_t now = dfq_daemon_monotonic_us();
    if (now >= d->next_status_us) {
        publish_status(d, 0);
        d->next_status_us = now + d->status_interval_us;
    }
    return 0;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-screen");
    const char *url = NULL, *display = NULL;
    double interval = 1.0;
    long seed = 1, x = 0, y = 0, width = 320, height = 240, ppm = 0, background = 32;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--lcm-url") || !strcmp(a, "--display") || !strcmp(a, "--x") || !strcmp(a, "--y") ||
            !strcmp(a, "--width") || !strcmp(a, "--height") || !strcmp(a, "--ppm") || !strcmp(a, "--background") ||
            !strcmp(a, "--seed") || !strcmp(a, "--status-interval")) {
            if (!v)
                return bad_arg(a, "", "needs a value");
            i++;
        } else {
            return bad_arg("option", a, "unknown");
        }
        if (!strcmp(a, "--lcm-url"))
            url = v;
        else if (!strcmp(a, "--display"))
            display = v;
        else if (!strcmp(a, "--x") && dfq_cli_long(v, 0, 65535, &x))
            return bad_arg(a, v, "must be an integer in 0..65535");
        else if (!strcmp(a, "--y") && dfq_cli_long(v, 0, 65535, &y))
            return bad_arg(a, v, "must be an integer in 0..65535");
        else if (!strcmp(a, "--width") && dfq_cli_long(v, 6, DFQ_SCREEN_MAX_SIDE, &width))
            return bad_arg(a, v, "must be an integer in 6..4096");
        else if (!strcmp(a, "--height") && dfq_cli_long(v, 6, DFQ_SCREEN_MAX_SIDE, &height))
            return bad_arg(a, v, "must be an integer in 6..4096");
        else if (!strcmp(a, "--ppm") && dfq_cli_long(v, 1, DFQ_SCREEN_MAX_SIDE, &ppm))
            return bad_arg(a, v, "must be an integer in 1..4096");
        else if (!strcmp(a, "--background") && dfq_cli_long(v, 0, 255, &background))
            return bad_arg(a, v, "must be an integer in 0..255");
        else if (!strcmp(a, "--seed") && dfq_cli_long(v, 0, 2147483647L, &seed))
            return bad_arg(a, v, "must be a non-negative integer");
        else if (!strcmp(a, "--status-interval") && dfq_cli_double(v, 0.001, 3600.0, &interval))
            return bad_arg(a, v, "must be seconds in 0.001..3600");
    }

    screen_daemon d;
    memset(&d, 0, sizeof d);
    dfq_screen_layout_default(&d.layout, (int)width, (int)height);
    if (ppm > 0) {
        d.layout.ppm = (int)ppm;
        d.layout.left = ((int)width - DFQ_WORLD_CELLS * (int)ppm) / 2;
        d.layout.top = ((int)height - DFQ_WORLD_CELLS * (int)ppm) / 2;
    }
    d.layout.background = (uint8_t)background;
    d.status_interval_us = (int64_t)(interval * 1e6);
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)seed);
    d.start_rng = dfq_rng_split(&base, 1);
    dfq_daemon_counters_init(&d.ctr);
    d.last_action = -1;

    d.picture = malloc((size_t)d.layout.width * (size_t)d.layout.height);
    if (!d.picture) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    if (open_x(&d, display, (int)x, (int)y) != 0) {
        close_x(&d);
        free(d.picture);
        return 1;
    }
    d.lcm = lcm_create(url);
    if (!d.lcm) {
        fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --lcm-url)\n");
        close_x(&d);
        free(d.picture);
        return 1;
    }
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, PROGRAM ": cannot install signal handlers\n");
        return 1;
    }
    draw(&d); /* the maze without the agent until the first episode */
    lcm_subscription_t *s1 = lcm_subscribe(d.lcm, DFQ_CHANNEL_EPISODE_CONTROL, on_control, &d);
    lcm_subscription_t *s2 = lcm_subscribe(d.lcm, DFQ_CHANNEL_ACTION, on_action, &d);
    lcm_subscription_t *s3 = lcm_subscribe(d.lcm, DFQ_CHANNEL_STATUS_REQUEST, on_status_request, &d);
    int rc;
    if (s1 && s2 && s3) {
        lcm_subscription_set_queue_capacity(s1, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s2, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s3, DFQ_DAEMON_QUEUE_CAPACITY);
    }
    if (!s1 || !s2 || !s3) {
        fprintf(stderr, PROGRAM ": cannot subscribe\n");
        rc = DFQ_ERR_LCM;
    } else {
        fprintf(stderr,
                PROGRAM ": drawing a %dx%d picture (%d px/m, world at %d,%d) at %ld,%ld on display %s, seed %ld\n",
                d.layout.width, d.layout.height, d.layout.ppm, d.layout.left, d.layout.top, x, y,
                DisplayString(d.dpy), seed);
        rc = dfq_daemon_run(d.lcm, TICK_US, tick, &d);
    }
    if (s1)
        lcm_unsubscribe(d.lcm, s1);
    if (s2)
        lcm_unsubscribe(d.lcm, s2);
    if (s3)
        lcm_unsubscribe(d.lcm, s3);
    fprintf(stderr,
            PROGRAM ": stopping: %" PRId64 " received, %" PRId64 " published, %" PRId64 " drawings (%" PRId64
                    " re-announced), dropped %" PRId64 " malformed, %" PRId64 " oversized, %" PRId64
                    " out of sequence, %" PRId64 " unknown\n",
            d.ctr.received, d.ctr.published, d.frame, d.repeats, d.ctr.dropped_malformed, d.ctr.dropped_oversized,
            d.ctr.dropped_out_of_sequence, d.ctr.unknown);
    lcm_destroy(d.lcm);
    close_x(&d);
    free(d.picture);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    return 0;
}
