/* dfq_screen.h: the labyrinth server's picture of the world (paper section VI): the maze as a
 * computer screen shows it for a camera to film, at screen resolution, with the agent at its
 * continuous position. The screen daemon puts this picture on an X display; the in-process
 * camera experiment feeds it straight into the optics emulation (dfq_optics.h).
 *
 * Geometry: the picture is width x height screen pixels, row 0 at the top. The world (6 m x
 * 6 m) covers the 6 ppm x 6 ppm pixels whose top-left pixel is (left, top); everything else is
 * `background`. Pixel (c, r) shows the world point at its centre, x = (c + 0.5 - left) / ppm,
 * y = 6 - (r + 0.5 - top) / ppm: floor, walls and goal in the world's intensities (docs/world.md
 * section 2), quantised as dfq_world_quantize does (0, 128, 64), and the agent, 255, on the
 * pixels whose centres lie in [x - a/2, x + a/2) x [y - a/2, y + a/2) inside the world, a the
 * agent's side in metres (0.6 m: the reference's 3 pixels at 5 pixels per metre). For that
 * test a centre is computed from the world pixel's indices, (c - left + 0.5) / ppm and
 * (6 ppm - 1 - (r - top) + 0.5) / ppm, in double precision.
 */
#ifndef DFQ_SCREEN_H
#define DFQ_SCREEN_H

#include <stdint.h>

#include "dfq_world.h"

#define DFQ_SCREEN_MAX_SIDE 4096
#define DFQ_SCREEN_AGENT_SIZE 0.6 /* metres */

typedef struct dfq_screen_layout {
    int width, height; /* the picture in screen pixels, 1..DFQ_SCREEN_MAX_SIDE */
    int ppm;           /* screen pixels per metre, >= 1 */
    int left, top;     /* picture pixel of the world's top-left corner (may lie outside) */
    double agent_size; /* side of the agent's square in metres, > 0 */
    uint8_t background;/* grey outside the world */
} dfq_screen_layout;

/* The default layout of a width x height picture: the largest whole number of pixels per
 * metre (at least 1) whose 6 m fit 90 % of the shorter side, so that a camera framing the
 * whole picture sees a margin around the world; the world centred (left = (width - 6 ppm) / 2,
 * rounded down, top likewise), the agent DFQ_SCREEN_AGENT_SIZE, background 32. 320 x 240
 * gives 36 px/m at (52, 12). DFQ_ERR_INVALID if a side is outside 6..DFQ_SCREEN_MAX_SIDE. */
int dfq_screen_layout_default(dfq_screen_layout *layout, int width, int height);

/* 0 if the layout is usable, else DFQ_ERR_INVALID. */
int dfq_screen_layout_check(const dfq_screen_layout *layout);

/* The picture of state s (NULL: the maze without the agent) into pixels [height][width].
 * DFQ_ERR_INVALID for a bad layout or NULL pixels. */
int dfq_screen_render(const dfq_screen_layout *layout, const dfq_state *s, uint8_t *pixels);

#endif
