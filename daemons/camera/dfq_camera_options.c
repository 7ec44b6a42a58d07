/* dfq_camera_options.c: dfq-camera's option table and its parsing (dfq_camera_options.h). */
#include "dfq_camera_options.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_optics.h"
#include "lcmtypes/dfq_observation_t.h"

#define PROGRAM "dfq-camera"

typedef dfq_camera_options O;

static int formatted(int n, size_t size)
{
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

/* --request-size WxH, or none (the device's size). */
static int parse_size(const char *v, void *field)
{
    dfq_capture_request *r = field;
    if (!strcmp(v, "none"))
        return r->width = r->height = 0, 0;
    long a, b;
    char buf[64];
    const char *x = strchr(v, 'x');
    if (!x || (size_t)(x - v) >= sizeof buf)
        return -1;
    memcpy(buf, v, (size_t)(x - v));
    buf[x - v] = 0;
    if (dfq_cli_long(buf, 1, 65535, &a) || dfq_cli_long(x + 1, 1, 65535, &b))
        return -1;
    r->width = (int)a;
    r->height = (int)b;
    return 0;
}

static int format_size(const void *field, char *buf, size_t size)
{
    const dfq_capture_request *r = field;
    return formatted(r->width ? snprintf(buf, size, "%dx%d", r->width, r->height) : snprintf(buf, size, "none"),
                     size);
}

/* --request-fourcc: four characters, or none. */
static int parse_fourcc(const char *v, void *field)
{
    char *f = field;
    if (!strcmp(v, "none"))
        return f[0] = 0, 0;
    if (strlen(v) != 4)
        return -1;
    memcpy(f, v, 5);
    return 0;
}

static int format_fourcc(const void *field, char *buf, size_t size)
{
    const char *f = field;
    return formatted(snprintf(buf, size, "%s", f[0] ? f : "none"), size);
}

/* --crop X,Y,W,H, or all. */
static int parse_crop(const char *v, void *field)
{
    dfq_camera_crop *c = field;
    if (!strcmp(v, "all"))
        return *c = (dfq_camera_crop){0, 0, 0, 0}, 0;
    long n[4];
    const char *p = v;
    for (int k = 0; k < 4; k++) {
        char buf[32];
        const char *e = strchr(p, ',');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if ((k < 3) != (e != NULL) || len == 0 || len >= sizeof buf)
            return -1;
        memcpy(buf, p, len);
        buf[len] = 0;
        if (dfq_cli_long(buf, k < 2 ? 0 : 1, 65535, &n[k]))
            return -1;
        p = e ? e + 1 : p + len;
    }
    *c = (dfq_camera_crop){(int)n[0], (int)n[1], (int)n[2], (int)n[3]};
    return 0;
}

static int format_crop(const void *field, char *buf, size_t size)
{
    const dfq_camera_crop *c = field;
    return formatted(c->w ? snprintf(buf, size, "%d,%d,%d,%d", c->x, c->y, c->w, c->h) : snprintf(buf, size, "all"),
                     size);
}

/* An effect of the optics: a number in [lo, hi], or default (NaN: the mode's). */
static int parse_effect(const char *v, double lo, double hi, double *out)
{
    if (!strcmp(v, "default"))
        return *out = NAN, 0;
    return dfq_cli_double(v, lo, hi, out);
}

static int parse_unit(const char *v, void *field)
{
    return parse_effect(v, 0, 1, field);
}

static int parse_angle(const char *v, void *field)
{
    return parse_effect(v, -360, 360, field);
}

static int format_effect(const void *field, char *buf, size_t size)
{
    double v = *(const double *)field;
    return formatted(isnan(v) ? snprintf(buf, size, "default") : snprintf(buf, size, "%.17g", v), size);
}

/* --samples: 1 .. DFQ_OPTICS_MAX_SAMPLES per axis, or default (-1: the mode's). */
static int parse_samples(const char *v, void *field)
{
    if (!strcmp(v, "default"))
        return *(long *)field = -1, 0;
    return dfq_cli_long(v, 1, DFQ_OPTICS_MAX_SAMPLES, field);
}

static int format_samples(const void *field, char *buf, size_t size)
{
    long v = *(const long *)field;
    return formatted(v < 0 ? snprintf(buf, size, "default") : snprintf(buf, size, "%ld", v), size);
}

/* --rate: observations per second in stream mode, or file (-1: a file's own rate). */
static int parse_rate(const char *v, void *field)
{
    if (!strcmp(v, "file"))
        return *(double *)field = -1, 0;
    return dfq_cli_double(v, 0, 10000, field);
}

static int format_rate(const void *field, char *buf, size_t size)
{
    double v = *(const double *)field;
    return formatted(v < 0 ? snprintf(buf, size, "file") : snprintf(buf, size, "%.17g", v), size);
}

static const dfq_opt_choice backends[] = {{"auto", DFQ_CAPTURE_AUTO},
                                          {"v4l2", DFQ_CAPTURE_V4L2},
                                          {"gstreamer", DFQ_CAPTURE_GSTREAMER},
                                          {"ffmpeg", DFQ_CAPTURE_FFMPEG},
                                          {NULL, 0}};
static const dfq_opt_choice modes[] = {{"screen", DFQ_CAMERA_SCREEN}, {"stream", DFQ_CAMERA_STREAM}, {NULL, 0}};

static const dfq_opt source_table[] = {
    DFQ_OPT_STRING_ENTRY(O, source, "source", "SRC",
                         "a V4L2 device index (0) or path (/dev/video0), a video file, a URL,\n"
                         "or a GStreamer pipeline (anything with '!'; ending in appsink, or\n"
                         "' ! videoconvert ! appsink' is appended); required"),
    DFQ_OPT_CHOICE_ENTRY(O, backend, "backend", backends, "B", "auto, v4l2, gstreamer or ffmpeg"),
    DFQ_OPT_CUSTOM_ENTRY(O, req, "request-size", parse_size, format_size, "WxH",
                         "ask the device for this frame size (none: its own)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, req.fps, "request-fps", 0, 10000, "F",
                      "ask the device for this frame rate (0: its own)"),
    DFQ_OPT_CUSTOM_ENTRY(O, req.fourcc, "request-fourcc", parse_fourcc, format_fourcc, "CODE",
                         "ask the device for this pixel format (e.g. MJPG; none: its own)"),
    DFQ_OPT_CUSTOM_ENTRY(O, crop, "crop", parse_crop, format_crop, "X,Y,W,H", "region of the frame to use (all: all of it)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, width, "width", 1, DFQ_OBSERVATION_T_MAX_SIDE, "W", "observation width"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, height, "height", 1, DFQ_OBSERVATION_T_MAX_SIDE, "H", "observation height"),
    DFQ_OPT_CHOICE_ENTRY(O, mode, "mode", modes, "screen|stream",
                         "screen: pair frames with drawn signals; stream: every frame"),
    DFQ_OPT_CUSTOM_ENTRY(O, rate, "rate", parse_rate, format_rate, "FPS",
                         "stream mode: at most FPS observations/s (file: a file's own rate;\n"
                         "0: as fast as it decodes)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, settle_ms, "settle", 0, 10000, "MS",
                      "pair only frames taken at least MS after a signal (a real screen and\n"
                      "camera: the display's delay plus the exposure)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, stall_s, "stall", 0.1, 3600, "S",
                      "report the source as stalled after S s without a frame"),
};

static const dfq_opt optics_table[] = {
    DFQ_OPT_FLAG_ENTRY(O, emulate, "emulate",
                       "emulate filming a screen (barrel 0.08, 1 sample per pixel: aliasing,\n"
                       "vignetting 0.3, gradient 0.15 at 30 degrees, noise 0.05); without it\n"
                       "a plain area-averaging resize"),
    DFQ_OPT_CUSTOM_ENTRY(O, barrel, "barrel", parse_unit, format_effect, "K", "barrel distortion, 0..1"),
    DFQ_OPT_CUSTOM_ENTRY(O, samples, "samples", parse_samples, format_samples, "S", "samples per pixel and axis"),
    DFQ_OPT_CUSTOM_ENTRY(O, vignetting, "vignetting", parse_unit, format_effect, "V", "vignetting, 0..1"),
    DFQ_OPT_CUSTOM_ENTRY(O, gradient, "gradient", parse_unit, format_effect, "G", "lighting gradient, 0..1"),
    DFQ_OPT_CUSTOM_ENTRY(O, angle, "angle", parse_angle, format_effect, "DEG", "the gradient's direction"),
    DFQ_OPT_CUSTOM_ENTRY(O, noise, "noise", parse_unit, format_effect, "SIGMA", "sensor noise, 0..1"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 2147483647.0, "N", "seed of the emulated sensor noise"),
};

static const dfq_opt output_table[] = {
    DFQ_OPT_STRING_ENTRY(O, stats, "stats", "FILE", "write the timing summary to FILE at exit"),
    DFQ_OPT_STRING_ENTRY(O, timing, "timing", "FILE", "write every paired observation's timing as CSV"),
    DFQ_OPT_STRING_ENTRY(O, snapshot, "snapshot", "PREFIX",
                         "write PREFIX-frame.png (a whole frame, the crop outlined in red)\n"
                         "and PREFIX-observation.png (what would be published, 4x), then exit"),
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM provider (default: $LCM_DEFAULT_URL or LCM's default)"),
    DFQ_OPT_STRING_ENTRY(O, world, "world", "NAME",
                         "the world's identity in the task it announces: the maze in\n"
                         "observations of --width x --height (default: camera)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, status_interval, "status-interval", 0.001, 3600, "S",
                      "seconds between status heartbeats"),
};

int dfq_camera_options_parse(int argc, char **argv, dfq_camera_options *o, dfq_opts *opts)
{
    *o = (dfq_camera_options){.width = 80, .height = 60, .samples = -1, .seed = 1, .rate = -1, .settle_ms = 1.0,
                              .status_interval = 1.0, .stall_s = 5.0, .barrel = NAN, .vignetting = NAN,
                              .gradient = NAN, .angle = NAN, .noise = NAN};
    static dfq_opt_group groups[3];
    groups[0] = (dfq_opt_group){"The source", source_table, DFQ_OPT_COUNT(source_table), o};
    groups[1] = (dfq_opt_group){"The optics (docs/camera.md; 0 turns an effect off, default: the mode's)",
                                optics_table, DFQ_OPT_COUNT(optics_table), o};
    groups[2] = (dfq_opt_group){"Output", output_table, DFQ_OPT_COUNT(output_table), o};
    *opts = (dfq_opts){
        .program = PROGRAM,
        .usage = "--source SRC [options]",
        .about = "The camera daemon (paper section VI): frames from OpenCV, grey, cropped, scaled, published\n"
                 "as " DFQ_CHANNEL_OBSERVATION ". Listens on " DFQ_CHANNEL_DRAWN " (screen mode), " DFQ_CHANNEL_ACTION
                 " (latency), " DFQ_CHANNEL_STATUS " (the trainer's)\nand " DFQ_CHANNEL_STATUS_REQUEST
                 "; publishes " DFQ_CHANNEL_OBSERVATION " and " DFQ_CHANNEL_STATUS ".",
        .groups = groups,
        .ngroups = 3,
    };
    int rc = dfq_opts_parse(opts, argc, argv, NULL);
    if (rc != DFQ_OPTS_OK)
        return dfq_opts_exit_status(rc);
    if (!o->source) {
        fprintf(stderr, PROGRAM ": --source SRC is required (try --help)\n");
        return 2;
    }
    return -1;
}
