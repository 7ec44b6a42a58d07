/* dfq_camera.c: dfq-camera, the camera daemon (paper section VI: the labyrinth filmed from a
 * computer screen). A capture thread grabs frames from whatever OpenCV opens (dfq_capture.h:
 * a V4L2 device, a video file, a network stream, a GStreamer pipeline such as ximagesrc on a
 * screen) as 8-bit grey and stamps each with its capture time; the main thread crops a
 * region, scales it to the configured size (80 x 60 by default) through lib/dfq_optics
 * (a plain area average for a real camera; with --emulate the screen-filming emulation:
 * barrel distortion, aliasing, vignetting, uneven lighting, sensor noise) and publishes
 * observation_t through the world server's bus side (daemons/world/dfq_world_bus.h: the
 * subscriptions, counters, status and observation publication of dfq-render), so the agent
 * cannot tell the difference; it announces the maze's task2_t in its observations' size
 * (world `camera` or --world) at its start and with every heartbeat.
 *
 * Modes: `screen` (default) pairs each drawn_t of the labyrinth server (dfq-screen) with the
 * first frame captured at least --settle after the signal arrived and publishes it with the
 * signal's episode, step, reward, flags and true state; `stream` publishes every frame at the
 * camera's rate (a file at its frame rate or --rate), numbered as dfq-dataset numbers images
 * (episode = frame number, step 0). A frame's capture time is its own timestamp from the
 * source (GStreamer's running time of the capture, V4L2's buffer time) mapped onto the local
 * clock, so a frame that reaches the daemon late (a busy machine) is not mistaken for a new
 * one; without timestamps, the time it arrived.
 *
 * A source that fails to open at start is an error (exit status 1). A source that stops
 * later (end of a file, a device unplugged, a pipeline error) is reported on the status
 * channel and opened again (after 0.2 s, then backing off to 5 s), while the daemon keeps
 * serving; a file thus plays in a loop.
 *
 * Timing: for every paired observation it records the pairing delay (signal -> frame), the
 * frame-to-action latency (capture time -> the utime of the agent's action_t answering it)
 * and the cycle (capture of step k -> capture of step k + 1 of the same episode), split by
 * whether the trainer's last status_t heartbeat said it was training; median and 99th
 * percentile go to the status detail, stderr at exit, --stats FILE, and every record to
 * --timing FILE (CSV).
 */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "dfq_camera_options.h"
#include "dfq_camera_timing.h"
#include "dfq_capture.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_optics.h"
#include "dfq_png.h"
#include "dfq_proto.h"
#include "dfq_rng.h"
#include "dfq_rundir.h"
#include "dfq_task.h"
#include "dfq_world_bus.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_t.h"

#define NAME "camera"
#define PROGRAM "dfq-camera"
#define RING 4                 /* frames between the capture thread and the main thread */
#define MAX_DRAWN_BYTES 512
#define MAX_ACTION_BYTES 256
#define MAX_STATUS_BYTES 4096
#define REOPEN_FIRST_US 200000
#define REOPEN_MAX_US 5000000

enum { MODE_SCREEN = DFQ_CAMERA_SCREEN, MODE_STREAM = DFQ_CAMERA_STREAM };
enum { SRC_OPEN = 0, SRC_LOST = 1 };

typedef dfq_camera_options options;

typedef struct slot {
    uint8_t *px;
    size_t cap;
    int w, h;
    int64_t t_us, utime; /* capture time: monotonic and epoch microseconds */
    int reliable;        /* its capture time is known well enough to pair it */
} slot;

typedef struct camera {
    options o;
    dfq_world_bus bus; /* LCM, counters, status, observations: the world server's bus side */

    /* shared with the capture thread (mu) */
    pthread_t thread;
    int thread_started;
    pthread_mutex_t mu;
    pthread_cond_t done_cv;
    int thread_done;
    int wake[2];
    dfq_capture *cap;
    slot ring[RING];
    uint64_t produced;
    int src_state, status_due;
    int64_t src_lost, src_reopened, src_last_frame_us;
    int src_w, src_h;
    double src_fps;
    char src_backend[32], src_error[256];

    /* main thread */
    uint64_t consumed;
    int64_t frames, skipped, bad_frames, superseded, last_stream_us;
    dfq_optics *optics;
    int optics_w, optics_h;
    dfq_rng noise_rng;
    uint8_t *crop_buf, *out;
    int stalled;

    /* the drawn signal waiting for its frame */
    int pending;
    dfq_drawn_t sig;
    int64_t sig_us;

    /* the last observation published */
    int have_last;
    int64_t last_episode, last_utime, last_t_us;
    int32_t last_step;
    size_t last_record;

    int trainer_busy;
    dfq_camera_timing timing;
} camera;

/* ---- the capture thread ----------------------------------------------------------------- */

static void wake_main(camera *c)
{
    char b = 1;
    ssize_t r = write(c->wake[1], &b, 1); /* non-blocking: a full pipe already wakes it */
    (void)r;
}

static void note_source(camera *c, const dfq_capture *cap)
{
    snprintf(c->src_backend, sizeof c->src_backend, "%s", dfq_capture_backend_name(cap));
    c->src_fps = dfq_capture_fps(cap);
}

/* Opens the source again after it stopped: 1 if it is open (the backoff back at its
 * start), or 0 after waiting `*backoff` (which then doubles, up to REOPEN_MAX_US). */
static int reopen_source(camera *c, int64_t *backoff)
{
    const options *o = &c->o;
    char err[256];
    dfq_capture *cap = NULL;
    if (dfq_capture_open(&cap, o->source, (dfq_capture_backend)o->backend, &o->req, err, sizeof err) == 0) {
        pthread_mutex_lock(&c->mu);
        c->cap = cap;
        c->src_state = SRC_OPEN;
        c->src_reopened++;
        c->src_last_frame_us = dfq_daemon_monotonic_us();
        note_source(c, cap);
        c->status_due = 1;
        pthread_mutex_unlock(&c->mu);
        fprintf(stderr, PROGRAM ": source re-opened (%s)\n", c->src_backend);
        *backoff = REOPEN_FIRST_US;
        wake_main(c);
        return 1;
    }
    pthread_mutex_lock(&c->mu);
    snprintf(c->src_error, sizeof c->src_error, "%s", err);
    pthread_mutex_unlock(&c->mu);
    for (int64_t t = 0; t < *backoff && !dfq_daemon_stop_requested(); t += 50000)
        dfq_daemon_sleep_us(50000);
    *backoff = *backoff * 2 > REOPEN_MAX_US ? REOPEN_MAX_US : *backoff * 2;
    return 0;
}

static void *capture_main(void *user)
{
    camera *c = user;
    const options *o = &c->o;
    int64_t backoff = REOPEN_FIRST_US, next_frame_us = 0;
    /* Capture times: a frame's own stamp s (ms, on the source's clock) maps to the monotonic
     * clock as s + offset, offset = the least (delivery time - s) seen since the source was
     * opened: the source's clock origin plus the pipeline's quickest delivery. So a frame
     * delivered late (a busy machine, a descheduled thread) keeps the time it was taken.
     * Without stamps the delivery time is the capture time. */
    int64_t offset = 0, last_stamp = INT64_MIN;
    long since_open = 0;
    while (!dfq_daemon_stop_requested()) {
        if (!c->cap) {
            if (!reopen_source(c, &backoff))
                continue;
            since_open = 0;
        }
        const uint8_t *px;
        int w, h;
        size_t stride;
        double stamp_ms;
        if (!dfq_capture_read(c->cap, &px, &w, &h, &stride, &stamp_ms)) {
            pthread_mutex_lock(&c->mu);
            dfq_capture *dead = c->cap;
            c->cap = NULL;
            c->src_state = SRC_LOST;
            c->src_lost++;
            snprintf(c->src_error, sizeof c->src_error, "the source stopped (end of stream or read error)");
            c->status_due = 1;
            pthread_mutex_unlock(&c->mu);
            dfq_capture_close(dead);
            fprintf(stderr, PROGRAM ": the source stopped (%" PRId64 " time%s); re-opening it\n", c->src_lost,
                    c->src_lost == 1 ? "" : "s");
            wake_main(c);
            for (int64_t t = 0; t < backoff && !dfq_daemon_stop_requested(); t += 50000)
                dfq_daemon_sleep_us(50000);
            continue;
        }
        int64_t t = dfq_daemon_monotonic_us(), ut = dfq_daemon_utime_now();
        /* a file plays at its frame rate (or --rate): a camera's pace */
        if (dfq_capture_is_file(c->cap)) {
            double fps = o->rate >= 0 ? o->rate : (dfq_capture_fps(c->cap) > 0 ? dfq_capture_fps(c->cap) : 25.0);
            if (fps > 0) {
                int64_t period = (int64_t)(1e6 / fps);
                if (next_frame_us > t) {
                    dfq_daemon_sleep_us(next_frame_us - t);
                    int64_t now = dfq_daemon_monotonic_us();
                    ut += now - t;
                    t = now;
                }
                /* keep the schedule unless more than a period late */
                next_frame_us = next_frame_us && t - next_frame_us < period ? next_frame_us + period : t + period;
            }
        }
        int64_t cap_t = t;
        int stamped = isfinite(stamp_ms) && !dfq_capture_is_file(c->cap);
        if (stamped) {
            int64_t st = (int64_t)(stamp_ms * 1000.0);
            if (since_open == 0 || st <= last_stamp) /* a new pipeline, or its clock went back */
                offset = t - st, since_open = 0;
            else if (t - st < offset)
                offset = t - st;
            last_stamp = st;
            cap_t = st + offset;
        }
        since_open++;
        pthread_mutex_lock(&c->mu);
        slot *s = &c->ring[c->produced % RING];
        size_t need = (size_t)w * (size_t)h;
        if (s->cap < need) {
            uint8_t *p = realloc(s->px, need);
            if (!p) {
                pthread_mutex_unlock(&c->mu);
                continue;
            }
            s->px = p;
            s->cap = need;
        }
        for (int r = 0; r < h; r++)
            memcpy(s->px + (size_t)r * (size_t)w, px + (size_t)r * stride, (size_t)w);
        s->w = w;
        s->h = h;
        s->t_us = cap_t;
        s->utime = ut - (t - cap_t);
        s->reliable = !stamped || since_open > 5; /* the offset needs a few frames to settle */
        c->produced++;
        c->src_w = w;
        c->src_h = h;
        c->src_last_frame_us = t;
        pthread_mutex_unlock(&c->mu);
        wake_main(c);
    }
    pthread_mutex_lock(&c->mu);
    c->thread_done = 1;
    pthread_cond_signal(&c->done_cv);
    pthread_mutex_unlock(&c->mu);
    return NULL;
}

/* ---- statistics --------------------------------------------------------------------------- */

/* The summary lines (also the stats file). */
static void write_stats(const camera *c, FILE *f)
{
    fprintf(f, "frames %" PRId64 ", observations %" PRId64 ", skipped frames %" PRId64 ", superseded signals %" PRId64
               ", source stopped %" PRId64 " times\n",
            c->frames, c->bus.ctr.published, c->skipped, c->superseded, c->src_lost);
    dfq_camera_timing_write_summary(&c->timing, f);
}

/* ---- the main thread ---------------------------------------------------------------------- */

static int form_image(camera *c, const slot *s);

/* --snapshot: the tenth frame (a camera's exposure settles first) as it comes, with the crop
 * outlined, and the observation made of it. 0, or 1 with a message. */
static int snapshot(camera *c)
{
    const uint8_t *px = NULL;
    int w = 0, h = 0;
    size_t stride = 0;
    double stamp;
    for (int k = 0; k < 10; k++)
        if (!dfq_capture_read(c->cap, &px, &w, &h, &stride, &stamp)) {
            fprintf(stderr, PROGRAM ": the source gave no frame to take\n");
            return 1;
        }
    slot s = {malloc((size_t)w * (size_t)h), 0, w, h, 0, 0, 1};
    uint8_t *rgb = malloc((size_t)w * (size_t)h * 3), *big = malloc((size_t)c->o.width * (size_t)c->o.height * 16);
    if (!s.px || !rgb || !big) {
        free(s.px);
        free(rgb);
        free(big);
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    for (int r = 0; r < h; r++)
        memcpy(s.px + (size_t)r * (size_t)w, px + (size_t)r * stride, (size_t)w);
    int cx = 0, cy = 0, cw = w, ch = h;
    if (c->o.crop.w > 0) {
        cx = c->o.crop.x;
        cy = c->o.crop.y;
        cw = c->o.crop.w;
        ch = c->o.crop.h;
    }
    for (int r = 0; r < h; r++)
        for (int q = 0; q < w; q++) {
            uint8_t *d = rgb + ((size_t)r * (size_t)w + (size_t)q) * 3;
            int edge = ((r == cy || r == cy + ch - 1) && q >= cx && q < cx + cw) ||
                       ((q == cx || q == cx + cw - 1) && r >= cy && r < cy + ch);
            d[0] = edge ? 255 : s.px[(size_t)r * (size_t)w + (size_t)q];
            d[1] = d[2] = edge ? 0 : d[0];
        }
    char path[4096];
    int rc = 0;
    snprintf(path, sizeof path, "%s-frame.png", c->o.snapshot);
    if (dfq_png_write(path, rgb, w, h, 3)) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
        rc = 1;
    } else {
        printf("%s: the whole %dx%d frame, the crop %d,%d,%d,%d in red\n", path, w, h, cx, cy, cw, ch);
    }
    if (!rc && form_image(c, &s)) {
        fprintf(stderr, PROGRAM ": the %dx%d frame does not hold the crop\n", w, h);
        rc = 1;
    }
    const int ow = (int)c->o.width, oh = (int)c->o.height;
    for (int r = 0; !rc && r < 4 * oh; r++)
        for (int q = 0; q < 4 * ow; q++)
            big[(size_t)r * (size_t)(4 * ow) + (size_t)q] = c->out[(size_t)(r / 4) * (size_t)ow + (size_t)(q / 4)];
    snprintf(path, sizeof path, "%s-observation.png", c->o.snapshot);
    if (!rc && dfq_png_write(path, big, 4 * ow, 4 * oh, 1)) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
        rc = 1;
    } else if (!rc) {
        printf("%s: the %dx%d observation, enlarged 4 times\n", path, ow, oh);
    }
    free(s.px);
    free(rgb);
    free(big);
    return rc;
}

/* The status detail and position (dfq_world_bus_status_fn). */
static void camera_status(void *user, char *detail, size_t n, int64_t *episode, int32_t *step)
{
    camera *c = user;
    pthread_mutex_lock(&c->mu);
    int state = c->src_state, w = c->src_w, h = c->src_h;
    double fps = c->src_fps;
    int64_t lost = c->src_lost;
    char err[256], backend[32];
    snprintf(err, sizeof err, "%s", c->src_error);
    snprintf(backend, sizeof backend, "%s", c->src_backend);
    pthread_mutex_unlock(&c->mu);
    double med = NAN, p99 = NAN, mean = NAN, cmed = NAN, cp99 = NAN, cmean = NAN;
    dfq_camera_timing_percentiles(&c->timing, DFQ_TIMING_LATENCY, -2, &med, &p99, &mean);
    dfq_camera_timing_percentiles(&c->timing, DFQ_TIMING_CYCLE, -2, &cmed, &cp99, &cmean);
    if (state == SRC_LOST)
        snprintf(detail, n, "source lost (%" PRId64 " times): %s; re-opening", lost, err);
    else if (c->stalled)
        snprintf(detail, n, "source stalled: no frame for %.1f s", c->o.stall_s);
    else
        snprintf(detail, n,
                 "%s %dx%d%s%.1f fps, %s mode; %" PRId64 " frames, %zu paired; frame-to-action median %.1f ms p99 %.1f "
                 "ms; %.1f images/s; source stopped %" PRId64 " times",
                 backend, w, h, fps > 0 ? " at " : "", fps > 0 ? fps : 0.0,
                 c->o.mode == MODE_SCREEN ? "screen" : "stream", c->frames, c->timing.nrec, med, p99,
                 cmean > 0 ? 1000.0 / cmean : 0.0, lost);
    *episode = c->have_last ? c->last_episode : 0;
    *step = c->have_last ? c->last_step : 0;
}

/* (Re)creates the optics for a w x h input (the crop, or the whole frame). */
static int ensure_optics(camera *c, int w, int h)
{
    if (c->optics && c->optics_w == w && c->optics_h == h)
        return 0;
    dfq_optics_destroy(c->optics);
    c->optics = NULL;
    const options *o = &c->o;
    dfq_optics_config cfg;
    if (o->emulate)
        dfq_optics_config_emulate(&cfg, w, h, (int)o->width, (int)o->height);
    else
        dfq_optics_config_plain(&cfg, w, h, (int)o->width, (int)o->height);
    if (!isnan(o->barrel))
        cfg.barrel = o->barrel;
    if (o->samples > 0)
        cfg.samples = (int)o->samples;
    if (!isnan(o->vignetting))
        cfg.vignetting = o->vignetting;
    if (!isnan(o->gradient))
        cfg.gradient = o->gradient;
    if (!isnan(o->angle))
        cfg.angle = o->angle;
    if (!isnan(o->noise))
        cfg.noise_sigma = o->noise;
    int rc = dfq_optics_create(&c->optics, &cfg);
    if (rc)
        return rc;
    c->optics_w = w;
    c->optics_h = h;
    return 0;
}

/* Crops and scales a frame into c->out. Returns 0, or -1 if the frame is smaller than the crop. */
static int form_image(camera *c, const slot *s)
{
    const options *o = &c->o;
    int x = 0, y = 0, w = s->w, h = s->h;
    if (o->crop.w > 0) {
        if (o->crop.x + o->crop.w > s->w || o->crop.y + o->crop.h > s->h)
            return -1;
        x = o->crop.x;
        y = o->crop.y;
        w = o->crop.w;
        h = o->crop.h;
    }
    if (ensure_optics(c, w, h))
        return -1;
    return dfq_optics_apply(c->optics, s->px + (size_t)y * (size_t)s->w + (size_t)x, (size_t)s->w, &c->noise_rng,
                            c->out) ? -1 : 0;
}

/* The observation of frame s: the signal's position (screen mode) or the frame's number
 * (stream mode). */
static void publish_observation(camera *c, const slot *s, const dfq_drawn_t *sig)
{
    dfq_world_position p = {.episode = c->frames, .last_action = -1};
    if (sig)
        p = (dfq_world_position){.episode = sig->episode,
                                 .step = sig->step,
                                 .last_action = sig->last_action,
                                 .reward = sig->reward,
                                 .terminal = sig->terminal,
                                 .timeout = sig->timeout,
                                 .has_true_state = sig->has_true_state,
                                 .true_x = sig->true_x,
                                 .true_y = sig->true_y};
    /* a camera's scale is not known: pixels_per_metre 0 */
    if (dfq_world_bus_publish_observation(&c->bus, &p, s->utime, c->out, (int)c->o.width, (int)c->o.height,
                                          dfq_optics_config_of(c->optics)->noise_sigma, 0) != 0 ||
        !sig)
        return;
    dfq_camera_record r = {s->utime, sig->episode, sig->step, s->t_us - c->sig_us, -1, -1, c->trainer_busy};
    if (c->have_last && c->last_episode == sig->episode && sig->step == c->last_step + 1)
        r.cycle_us = s->t_us - c->last_t_us;
    c->have_last = 1;
    c->last_episode = sig->episode;
    c->last_step = sig->step;
    c->last_utime = s->utime;
    c->last_t_us = s->t_us;
    dfq_camera_timing_add(&c->timing, &r);
    c->last_record = c->timing.nrec - 1;
}

/* New frames from the capture thread, oldest first. */
static void take_frames(camera *c)
{
    char drain[64];
    while (read(c->wake[0], drain, sizeof drain) > 0)
        ;
    for (;;) {
        pthread_mutex_lock(&c->mu);
        if (c->consumed == c->produced) {
            pthread_mutex_unlock(&c->mu);
            return;
        }
        if (c->produced - c->consumed > RING) { /* fell behind: the oldest were overwritten */
            c->skipped += (int64_t)(c->produced - c->consumed - RING);
            c->consumed = c->produced - RING;
        }
        slot s = c->ring[c->consumed % RING];
        /* the slot's pixels are copied out under the lock: the thread may overwrite it next */
        size_t n = (size_t)s.w * (size_t)s.h;
        uint8_t *copy = c->crop_buf ? realloc(c->crop_buf, n) : malloc(n);
        if (copy) {
            memcpy(copy, s.px, n);
            c->crop_buf = copy;
        }
        c->consumed++;
        pthread_mutex_unlock(&c->mu);
        if (!copy)
            continue;
        s.px = copy;
        c->frames++;
        c->stalled = 0;
        int want = 0;
        if (c->o.mode == MODE_SCREEN)
            want = c->pending && s.reliable && s.t_us >= c->sig_us + (int64_t)(c->o.settle_ms * 1000.0);
        else if (c->o.rate > 0)
            want = s.t_us - c->last_stream_us >= (int64_t)(0.75e6 / c->o.rate); /* a quarter period of jitter */
        else
            want = 1;
        if (!want)
            continue;
        if (form_image(c, &s)) {
            c->bad_frames++;
            dfq_daemon_log_drop(NAME, c->bad_frames, "a %dx%d frame does not hold the crop %d,%d,%d,%d; skipped", s.w,
                                s.h, c->o.crop.x, c->o.crop.y, c->o.crop.w, c->o.crop.h);
            continue;
        }
        if (c->o.mode == MODE_SCREEN) {
            c->pending = 0;
            publish_observation(c, &s, &c->sig);
        } else {
            c->last_stream_us = s.t_us;
            publish_observation(c, &s, NULL);
        }
    }
}

static void on_drawn(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    camera *c = user;
    int64_t now = dfq_daemon_monotonic_us();
    if (!dfq_daemon_accept(&c->bus.ctr, NAME, rbuf, channel, MAX_DRAWN_BYTES, __dfq_drawn_t_get_hash()))
        return;
    dfq_drawn_t m;
    if (dfq_proto_parse_drawn(rbuf->data, rbuf->data_size, &m) != 0) {
        dfq_daemon_drop_malformed(&c->bus.ctr, NAME, channel, "cannot decode");
        return;
    }
    if (m.episode < 0 || m.step < 0 || m.last_action < -1 || m.last_action > 3 || !isfinite(m.reward) ||
        (m.terminal && m.timeout)) {
        dfq_daemon_drop_malformed(&c->bus.ctr, NAME, channel, "impossible fields");
        return;
    }
    if (c->o.mode != MODE_SCREEN)
        return;
    if (c->pending) {
        c->superseded++; /* the screen moved on before a frame came: that state is gone */
        c->bus.ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, c->bus.ctr.dropped_out_of_sequence,
                            "a drawn signal (episode %" PRId64 " step %d) was superseded before a frame came",
                            c->sig.episode, c->sig.step);
    }
    c->sig = m;
    c->sig_us = now;
    c->pending = 1;
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    camera *c = user;
    int64_t now = dfq_daemon_utime_now();
    if (!dfq_daemon_accept(&c->bus.ctr, NAME, rbuf, channel, MAX_ACTION_BYTES, __dfq_action_t_get_hash()))
        return;
    dfq_action_t m;
    if (dfq_proto_parse_action(rbuf->data, rbuf->data_size, &m) != 0) {
        dfq_daemon_drop_malformed(&c->bus.ctr, NAME, channel, "cannot decode");
        return;
    }
    if (!c->have_last || m.episode != c->last_episode || m.step != c->last_step || c->last_record >= c->timing.nrec ||
        c->timing.rec[c->last_record].latency_us >= 0)
        return; /* not an answer to the last observation, or a repeat */
    int64_t t = m.utime > 0 && m.utime - c->last_utime >= 0 && m.utime - c->last_utime < 60000000 ? m.utime : now;
    c->timing.rec[c->last_record].latency_us = t - c->last_utime;
}

/* The trainer's heartbeat says whether it is training ("..., training, ..." in its detail). */
static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    camera *c = user;
    if (!dfq_daemon_accept(&c->bus.ctr, NAME, rbuf, channel, MAX_STATUS_BYTES, __dfq_status_t_get_hash()))
        return;
    dfq_proto_status m;
    if (dfq_proto_parse_status(rbuf->data, rbuf->data_size, &m) != 0) {
        dfq_daemon_drop_malformed(&c->bus.ctr, NAME, channel, "cannot decode");
        return;
    }
    if (!strcmp(m.daemon, "trainer"))
        c->trainer_busy = strstr(m.detail, "training") != NULL;
}

static int run(camera *c)
{
    int lfd = lcm_get_fileno(c->bus.lcm);
    while (!dfq_daemon_stop_requested()) {
        int64_t now = dfq_daemon_monotonic_us();
        pthread_mutex_lock(&c->mu);
        int due = c->status_due;
        c->status_due = 0;
        int64_t last = c->src_last_frame_us;
        int open = c->src_state == SRC_OPEN;
        pthread_mutex_unlock(&c->mu);
        if (open && !c->stalled && now - last > (int64_t)(c->o.stall_s * 1e6)) {
            c->stalled = 1;
            fprintf(stderr, PROGRAM ": no frame from the source for %.1f s\n", c->o.stall_s);
            due = 1;
        }
        int64_t wait = dfq_world_bus_heartbeat(&c->bus, due) / 1000;
        struct pollfd p[2] = {{lfd, POLLIN, 0}, {c->wake[0], POLLIN, 0}};
        int r = poll(p, 2, (int)(wait < 1 ? 1 : wait > 100 ? 100 : wait));
        if (r < 0 && errno != EINTR)
            return DFQ_ERR_LCM;
        if (r > 0 && (p[1].revents & POLLIN))
            take_frames(c);
        if (r > 0 && (p[0].revents & POLLIN) && lcm_handle(c->bus.lcm) != 0)
            return DFQ_ERR_LCM;
    }
    return 0;
}

/* Starts the capture thread, serves until a stop request, and stops the thread (waiting at
 * most 3 s: it may sit in a read of a source that stalled). Returns run's value; *joined
 * says whether the thread has ended (and its source and ring may be freed). */
static int serve(camera *c, int *joined)
{
    *joined = 0;
    if (pthread_create(&c->thread, NULL, capture_main, c) != 0) {
        fprintf(stderr, PROGRAM ": cannot start the capture thread\n");
        *joined = 1;
        return DFQ_ERR_THREAD;
    }
    fprintf(stderr, PROGRAM ": %s from '%s' (%s%s%.1f fps) -> %ldx%ld observations, %s\n",
            c->o.mode == MODE_SCREEN ? "pairing frames with drawn signals" : "streaming frames", c->o.source,
            c->src_backend, c->src_fps > 0 ? ", " : ", rate unknown ", c->src_fps, c->o.width, c->o.height,
            c->o.emulate ? "emulating a camera filming a screen" : "plain resize");
    int rc = run(c);
    dfq_daemon_request_stop();
    struct timespec dl;
    clock_gettime(CLOCK_REALTIME, &dl);
    dl.tv_sec += 3;
    pthread_mutex_lock(&c->mu);
    while (!c->thread_done)
        if (pthread_cond_timedwait(&c->done_cv, &c->mu, &dl) != 0)
            break;
    *joined = c->thread_done;
    pthread_mutex_unlock(&c->mu);
    if (*joined)
        pthread_join(c->thread, NULL);
    else
        fprintf(stderr, PROGRAM ": the capture thread did not stop (a stalled source); leaving it\n");
    return rc;
}

/* The summary on stderr and in --stats, every record in --timing. */
static void write_results(const camera *c)
{
    write_stats(c, stderr);
    if (c->o.stats) {
        FILE *f = fopen(c->o.stats, "w");
        if (f) {
            write_stats(c, f);
            fclose(f);
        } else {
            fprintf(stderr, PROGRAM ": cannot write %s: %s\n", c->o.stats, strerror(errno));
        }
    }
    if (c->o.timing && dfq_camera_timing_write_csv(&c->timing, c->o.timing) != 0)
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", c->o.timing, strerror(errno));
}

/* The noise stream of the emulated sensor: dfq_rng_split(seed, 2), as the world server's. */
static void seed_noise(camera *c)
{
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)c->o.seed);
    c->noise_rng = dfq_rng_split(&base, 2);
}

/* The daemon after its options: 0 or 1 (after a message). */
static int camera_main(camera *c)
{
    int rc = 0;
    /* the files written at the end, checked before the capture starts */
    if ((c->o.stats && dfq_rundir_check_writable(PROGRAM, c->o.stats)) ||
        (c->o.timing && dfq_rundir_check_writable(PROGRAM, c->o.timing)))
        return 1;
    dfq_capture_quiet();
    char err[256];
    if (dfq_capture_open(&c->cap, c->o.source, (dfq_capture_backend)c->o.backend, &c->o.req, err, sizeof err) != 0) {
        fprintf(stderr, PROGRAM ": cannot open the source '%s': %s\n", c->o.source, err);
        return 1;
    }
    note_source(c, c->cap);
    seed_noise(c);
    c->out = malloc((size_t)c->o.width * (size_t)c->o.height);
    if (!c->out || c->o.snapshot) {
        rc = !c->out ? (fprintf(stderr, PROGRAM ": out of memory\n"), 1) : snapshot(c);
        dfq_capture_close(c->cap);
        dfq_optics_destroy(c->optics);
        free(c->out);
        return rc;
    }
    c->trainer_busy = -1;
    c->src_last_frame_us = dfq_daemon_monotonic_us();
    pthread_mutex_init(&c->mu, NULL);
    pthread_cond_init(&c->done_cv, NULL);
    int joined = 1;
    if (dfq_world_bus_open(&c->bus, NAME, PROGRAM, c->o.url, c->o.status_interval, camera_status, c) != 0)
        rc = 1;
    else if (dfq_world_bus_announce(&c->bus, dfq_task_maze(), (int)c->o.width, (int)c->o.height,
                                    c->o.world ? c->o.world : NAME))
        rc = 1;
    else if (pipe(c->wake) != 0) {
        fprintf(stderr, PROGRAM ": cannot make a pipe: %s\n", strerror(errno));
        rc = 1;
    } else {
        fcntl(c->wake[0], F_SETFL, O_NONBLOCK);
        fcntl(c->wake[1], F_SETFL, O_NONBLOCK);
        if (dfq_world_bus_subscribe(&c->bus, DFQ_CHANNEL_DRAWN, on_drawn, c) ||
            dfq_world_bus_subscribe(&c->bus, DFQ_CHANNEL_ACTION, on_action, c) ||
            dfq_world_bus_subscribe(&c->bus, DFQ_CHANNEL_STATUS, on_status, c))
            rc = DFQ_ERR_LCM;
        else
            rc = serve(c, &joined);
        char extra[96];
        snprintf(extra, sizeof extra, "%" PRId64 " frames, %" PRId64 " superseded signals", c->frames, c->superseded);
        dfq_world_bus_close(&c->bus, extra);
        write_results(c);
    }
    if (joined) {
        dfq_capture_close(c->cap);
        for (int k = 0; k < RING; k++)
            free(c->ring[k].px);
    }
    dfq_optics_destroy(c->optics);
    free(c->out);
    free(c->crop_buf);
    dfq_camera_timing_free(&c->timing);
    if (rc < 0) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-camera");
    camera c;
    memset(&c, 0, sizeof c);
    dfq_opts opts;
    int rc = dfq_camera_options_parse(argc, argv, &c.o, &opts);
    if (rc < 0)
        rc = camera_main(&c);
    dfq_opts_free(&opts);
    return rc;
}
