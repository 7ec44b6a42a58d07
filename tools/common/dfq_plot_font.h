/* dfq_plot_font.h: the plots' embedded bitmap font, drawn for this project: printable ASCII
 * plus a few symbols a plot needs (± × − σ ε μ), one-pixel strokes on a 7 x 12 cell. */
#ifndef DFQ_PLOT_FONT_H
#define DFQ_PLOT_FONT_H

#include <stdint.h>

/* The glyph cell: DFQ_PLOT_FONT_COLS columns by DFQ_PLOT_FONT_ROWS rows. Rows 0 ..
 * DFQ_PLOT_FONT_CAP-1 hold capitals and digits (the baseline lies under row DFQ_PLOT_FONT_CAP-1);
 * the rows below hold descenders. A line of text advances DFQ_PLOT_FONT_LINE rows. */
#define DFQ_PLOT_FONT_COLS 7
#define DFQ_PLOT_FONT_ROWS 12
#define DFQ_PLOT_FONT_CAP 9
#define DFQ_PLOT_FONT_LINE 15

/* One glyph: rows[r] is row r of the cell as a string of '#' (ink) and '.' (paper), possibly
 * shorter than the cell (the rest is paper); NULL rows at the end are paper. */
typedef struct dfq_plot_glyph {
    uint32_t codepoint;
    const char *rows[DFQ_PLOT_FONT_ROWS];
} dfq_plot_glyph;

/* The glyph of a Unicode code point, or the replacement glyph (a box) for one the font lacks. */
const dfq_plot_glyph *dfq_plot_font_glyph(uint32_t codepoint);

/* 1 if the glyph has ink at (col, row) of its cell, else 0 (also outside the cell). */
int dfq_plot_font_ink(const dfq_plot_glyph *g, int col, int row);

/* Horizontal metrics: the first column drawn (*left) and the pen advance in font pixels.
 * Glyphs are spaced by their ink plus one column; digits share one advance (aligned numbers). */
void dfq_plot_font_metrics(const dfq_plot_glyph *g, int *left, int *advance);

#endif
