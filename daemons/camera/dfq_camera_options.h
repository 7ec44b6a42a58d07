/* dfq_camera_options.h: the options of dfq-camera as a table (tools/common/dfq_options.h):
 * the source and what to ask it for, the crop, the observation's size, the mode, the
 * emulation's effects, the timing files, the bus. */
#ifndef DFQ_CAMERA_OPTIONS_H
#define DFQ_CAMERA_OPTIONS_H

#include "dfq_capture.h"
#include "dfq_options.h"

enum { DFQ_CAMERA_SCREEN = 0, DFQ_CAMERA_STREAM = 1 };

typedef struct dfq_camera_crop {
    int x, y, w, h; /* w 0: the whole frame */
} dfq_camera_crop;

typedef struct dfq_camera_options {
    const char *url, *source, *stats, *timing, *snapshot, *world;
    int backend; /* a dfq_capture_backend */
    dfq_capture_request req;
    int mode, emulate;
    dfq_camera_crop crop;
    long width, height, samples, seed; /* samples -1: the mode's default */
    double rate, settle_ms, status_interval, stall_s; /* rate -1: a file's own rate */
    double barrel, vignetting, gradient, angle, noise; /* NaN: the mode's default */
} dfq_camera_options;

/* Parses argv into *o (the defaults first). Returns -1 to go on, or the program's exit
 * status: 0 after --help, 2 after a message. Strings in *o may point into `opts`' copies:
 * dfq_opts_free(opts) after their last use, in every case. */
int dfq_camera_options_parse(int argc, char **argv, dfq_camera_options *o, dfq_opts *opts);

#endif
