/* dfq_camsim_options.c: the options of the camera emulation (dfq_camsim_options.h). */
#include "dfq_camsim_options.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

static int parse_extent(const char *text, void *field)
{
    dfq_camsim_extent *e = field;
    char *end;
    errno = 0;
    long a = strtol(text, &end, 10);
    if (errno || end == text || *end != 'x')
        return -1;
    const char *p = end + 1;
    long b = strtol(p, &end, 10);
    if (errno || end == p || *end || a < 1 || b < 1 || a > DFQ_SCREEN_MAX_SIDE || b > DFQ_SCREEN_MAX_SIDE)
        return -1;
    *e = (dfq_camsim_extent){a, b};
    return 0;
}

static int format_extent(const void *field, char *buf, size_t size)
{
    const dfq_camsim_extent *e = field;
    int n = snprintf(buf, size, "%ldx%ld", e->w, e->h);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

#define C dfq_camsim_options
const dfq_opt dfq_camsim_option_table[DFQ_CAMSIM_OPTION_COUNT] = {
    DFQ_OPT_CUSTOM_ENTRY(C, screen, "screen", parse_extent, format_extent, "WxH",
                         "the labyrinth server's picture (40 px/m at 320x240)"),
    DFQ_OPT_CUSTOM_ENTRY(C, size, "size", parse_extent, format_extent, "WxH", "camera images"),
    DFQ_OPT_FLAG_ENTRY(C, plain, "plain", "no emulation: an ideal camera (area average, no noise)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, barrel, "barrel", 0, 1, "K", "barrel distortion (0: off)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, C, samples, "samples", 1, DFQ_OPTICS_MAX_SAMPLES, "S",
                      "points per pixel and axis (1: aliasing; 4: smooth)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, vignetting, "vignetting", 0, 1, "V", "(0: off)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, gradient, "gradient", 0, 1, "G", "uneven lighting (0: off)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, angle, "angle", -360, 360, "DEG", "direction of the lighting gradient"),
};
#undef C

void dfq_camsim_options_default(dfq_camsim_options *c)
{
    dfq_optics_config e;
    dfq_optics_config_emulate(&e, 320, 240, 80, 60);
    *c = (dfq_camsim_options){{320, 240}, {80, 60}, 0, e.samples, e.barrel, e.vignetting, e.gradient, e.angle};
}

int dfq_camsim_options_resolve(dfq_camsim_options *c, const dfq_opts *p, const char *program,
                               dfq_screen_layout *layout, dfq_optics_config *op)
{
    if (dfq_screen_layout_default(layout, (int)c->screen.w, (int)c->screen.h)) {
        fprintf(stderr, "%s: --screen must be at least 6x6\n", program);
        return 2;
    }
    if (c->plain)
        dfq_optics_config_plain(op, layout->width, layout->height, (int)c->size.w, (int)c->size.h);
    else
        dfq_optics_config_emulate(op, layout->width, layout->height, (int)c->size.w, (int)c->size.h);
    if (dfq_opts_given(p, "barrel"))
        op->barrel = c->barrel;
    if (dfq_opts_given(p, "samples"))
        op->samples = c->samples;
    if (dfq_opts_given(p, "vignetting"))
        op->vignetting = c->vignetting;
    if (dfq_opts_given(p, "gradient"))
        op->gradient = c->gradient;
    if (dfq_opts_given(p, "angle"))
        op->angle = c->angle;
    *c = (dfq_camsim_options){c->screen, c->size, c->plain, op->samples, op->barrel, op->vignetting, op->gradient,
                              op->angle};
    return 0;
}
