/* dfq_screen.c: the labyrinth server's picture of the world (dfq_screen.h). */
#include "dfq_screen.h"

#include <math.h>
#include <string.h>

#include "dfq_error.h"

int dfq_screen_layout_default(dfq_screen_layout *layout, int width, int height)
{
    if (!layout || width < DFQ_WORLD_CELLS || height < DFQ_WORLD_CELLS || width > DFQ_SCREEN_MAX_SIDE ||
        height > DFQ_SCREEN_MAX_SIDE)
        return DFQ_ERR_INVALID;
    int side = width < height ? width : height;
    layout->width = width;
    layout->height = height;
    layout->ppm = (int)(0.9 * side) / DFQ_WORLD_CELLS;
    if (layout->ppm < 1)
        layout->ppm = 1;
    layout->left = (width - DFQ_WORLD_CELLS * layout->ppm) / 2;
    layout->top = (height - DFQ_WORLD_CELLS * layout->ppm) / 2;
    layout->agent_size = DFQ_SCREEN_AGENT_SIZE;
    layout->background = 32;
    return DFQ_OK;
}

int dfq_screen_layout_check(const dfq_screen_layout *l)
{
    if (!l || l->width < 1 || l->height < 1 || l->width > DFQ_SCREEN_MAX_SIDE || l->height > DFQ_SCREEN_MAX_SIDE ||
        l->ppm < 1 || l->ppm > DFQ_SCREEN_MAX_SIDE || !(l->agent_size > 0.0 && l->agent_size <= DFQ_WORLD_CELLS))
        return DFQ_ERR_INVALID;
    /* the world's corners must be representable: |left|, |top| no larger than a few screens */
    if (l->left < -8 * DFQ_SCREEN_MAX_SIDE || l->left > 8 * DFQ_SCREEN_MAX_SIDE ||
        l->top < -8 * DFQ_SCREEN_MAX_SIDE || l->top > 8 * DFQ_SCREEN_MAX_SIDE)
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

/* The quantised intensity of the world at cell (col, row), which lies inside the world. */
static uint8_t cell_value(int col, int row)
{
    if (dfq_world_cell_is_wall(col, row))
        return 128; /* DFQ_WORLD_WALL 0.5 quantised */
    if (dfq_world_cell_is_goal(col, row))
        return 64;  /* DFQ_WORLD_GOAL 0.25 */
    return 0;       /* DFQ_WORLD_FLOOR */
}

/* pixels: [height][width] bytes, row 0 at the top. */
int dfq_screen_render(const dfq_screen_layout *l, const dfq_state *s, uint8_t *pixels)
{
    if (dfq_screen_layout_check(l) || !pixels)
        return DFQ_ERR_INVALID;
    const int side = DFQ_WORLD_CELLS * l->ppm; /* the world in pixels per axis */
    for (int r = 0; r < l->height; r++) {
        uint8_t *dst = pixels + (size_t)r * (size_t)l->width;
        int wr = r - l->top; /* world pixel row from the top */
        if (wr < 0 || wr >= side) {
            memset(dst, l->background, (size_t)l->width);
            continue;
        }
        int cell_row = (side - 1 - wr) / l->ppm; /* counted from the bottom */
        for (int c = 0; c < l->width; c++) {
            int wc = c - l->left;
            dst[c] = (wc < 0 || wc >= side) ? l->background : cell_value(wc / l->ppm, cell_row);
        }
    }
    if (!s || !isfinite(s->x) || !isfinite(s->y))
        return DFQ_OK;
    /* The agent: world pixels whose centres lie in [x - a/2, x + a/2) x [y - a/2, y + a/2).
     * The loops cover a slightly larger range; the test per pixel decides. */
    const double ppm = l->ppm, half = 0.5 * l->agent_size;
    const double x0 = s->x - half, x1 = s->x + half, y0 = s->y - half, y1 = s->y + half;
    if (!(x1 > 0.0 && x0 < DFQ_WORLD_CELLS && y1 > 0.0 && y0 < DFQ_WORLD_CELLS))
        return DFQ_OK; /* entirely outside the world */
    int c_lo = (int)floor(x0 * ppm) - 1, c_hi = (int)ceil(x1 * ppm) + 1;
    int b_lo = (int)floor(y0 * ppm) - 1, b_hi = (int)ceil(y1 * ppm) + 1; /* rows from the bottom */
    if (c_lo < 0)
        c_lo = 0;
    if (c_hi > side - 1)
        c_hi = side - 1;
    if (b_lo < 0)
        b_lo = 0;
    if (b_hi > side - 1)
        b_hi = side - 1;
    for (int b = b_lo; b <= b_hi; b++) {
        double wy = (b + 0.5) / ppm;
        if (!(wy >= y0 && wy < y1))
            continue;
        int r = l->top + side - 1 - b;
        if (r < 0 || r >= l->height)
            continue;
        for (int wc = c_lo; wc <= c_hi; wc++) {
            double wx = (wc + 0.5) / ppm;
            int c = l->left + wc;
            if (wx >= x0 && wx < x1 && c >= 0 && c < l->width)
                pixels[(size_t)r * (size_t)l->width + (size_t)c] = 255;
        }
    }
    return DFQ_OK;
}
