/* dfq_camsim_options.h: the command-line options of the camera emulation in process
 * (dfq_camsim.h; dfq-experiment --sensor camera): the labyrinth server's picture (--screen),
 * the camera images (--size) and the screen-filming emulation (--plain, --barrel, --samples,
 * --vignetting, --gradient, --angle), each given one over the emulation's or --plain's value. */
#ifndef DFQ_CAMSIM_OPTIONS_H
#define DFQ_CAMSIM_OPTIONS_H

#include <stddef.h>

#include "dfq_optics.h"
#include "dfq_options.h"
#include "dfq_screen.h"

/* --screen WxH, --size WxH */
typedef struct dfq_camsim_extent {
    long w, h;
} dfq_camsim_extent;

typedef struct dfq_camsim_options {
    dfq_camsim_extent screen, size;
    int plain, samples;
    double barrel, vignetting, gradient, angle;
} dfq_camsim_options;

/* The table over a dfq_camsim_options, DFQ_CAMSIM_OPTION_COUNT entries. */
enum { DFQ_CAMSIM_OPTION_COUNT = 8 };
extern const dfq_opt dfq_camsim_option_table[DFQ_CAMSIM_OPTION_COUNT];

/* The defaults: a 320 x 240 picture, 80 x 60 images, the emulation's optics. */
void dfq_camsim_options_default(dfq_camsim_options *c);

/* The picture's layout and the camera's optics from the options (p tells which were given:
 * those override the emulation's or --plain's values), and the optics' values back into c,
 * as a config file records them. 0, or prints "PROGRAM: --screen must be at least 6x6" and
 * returns 2. */
int dfq_camsim_options_resolve(dfq_camsim_options *c, const dfq_opts *p, const char *program,
                               dfq_screen_layout *layout, dfq_optics_config *optics);

#endif
