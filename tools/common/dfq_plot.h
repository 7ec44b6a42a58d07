/* dfq_plot.h: the pictures of the paper as PNG files, drawn without any plotting program.
 *
 * Two layers. The canvas: an RGB image with anti-aliased lines, filled polygons, markers and
 * text in the embedded bitmap font (dfq_plot_font.h). The figures: learning curves (mean and
 * ±1 s.d. band over runs with a dashed reference line, the paper's Fig. 11), line plots of
 * several series, feature-space scatter plots coloured by a tiling (Fig. 5, 12), heat maps
 * with a colour bar (Fig. 12) and grids of small grey images (Fig. 6). Each figure comes as
 * dfq_plot_draw_X (returns a canvas) and dfq_plot_X (writes a PNG file).
 *
 * Pixel coordinates are continuous: pixel (i, j) covers [i, i+1) x [j, j+1), its centre is
 * (i + 0.5, j + 0.5), x grows to the right and y downwards. Functions that can fail return 0
 * or a negative DFQ_ERR_* code (lib/dfq_error.h); all memory comes from dfq_alloc.
 */
#ifndef DFQ_PLOT_H
#define DFQ_PLOT_H

#include <stddef.h>
#include <stdint.h>

typedef struct dfq_plot_color {
    uint8_t r, g, b;
} dfq_plot_color;

/* The mapping of one axes box: data (x, y) inside [x0, x1] x [y0, y1] to the pixel rectangle
 * [left, right] x [top, bottom]; y0 is at the bottom. */
typedef struct dfq_plot_axes {
    double left, top, right, bottom;
    double x0, x1, y0, y1;
} dfq_plot_axes;

typedef struct dfq_plot_canvas {
    int width, height;
    uint8_t *rgb;                       /* [height][width][3], row 0 at the top */
    int clip_x0, clip_y0, clip_x1, clip_y1; /* drawing is limited to [x0, x1) x [y0, y1) */
    dfq_plot_axes axes;                 /* the data axes of the last figure drawn on it */
} dfq_plot_canvas;

/* ---- canvas ------------------------------------------------------------------------------ */

/* A width x height canvas filled with `background` (1 <= width, height <= 16384). */
int dfq_plot_canvas_create(dfq_plot_canvas **out, int width, int height, dfq_plot_color background);
void dfq_plot_canvas_destroy(dfq_plot_canvas *c);
/* Limits drawing to [x0, x1) x [y0, y1) intersected with the canvas; dfq_plot_unclip undoes it. */
void dfq_plot_clip(dfq_plot_canvas *c, int x0, int y0, int x1, int y1);
void dfq_plot_unclip(dfq_plot_canvas *c);
/* Writes the canvas as an RGB PNG (atomically, through dfq_png). DFQ_ERR_IO on failure. */
int dfq_plot_canvas_write(const dfq_plot_canvas *c, const char *path);

/* The colour at pixel (x, y); black outside the canvas. */
dfq_plot_color dfq_plot_get(const dfq_plot_canvas *c, int x, int y);
/* Mixes `color` into pixel (x, y) with opacity alpha in [0, 1] (clipped; 1 replaces it). */
void dfq_plot_blend(dfq_plot_canvas *c, int x, int y, dfq_plot_color color, double alpha);
/* Fills the pixels [x0, x1) x [y0, y1) with opacity alpha. */
void dfq_plot_fill_rect(dfq_plot_canvas *c, int x0, int y0, int x1, int y1, dfq_plot_color color,
                        double alpha);

/* Anti-aliased polyline through (x[i], y[i]), i < n, `width` pixels wide with round joins.
 * dash > 0 draws dashes of `dash` pixels separated by gaps of `gap` pixels (butt ends).
 * Non-finite points break the line. DFQ_ERR_NOMEM, DFQ_ERR_INVALID for width <= 0. */
int dfq_plot_polyline(dfq_plot_canvas *c, const double *x, const double *y, size_t n, double width,
                      dfq_plot_color color, double dash, double gap);
/* Anti-aliased fill of the polygon (x[i], y[i]), i < n (non-zero winding), with opacity alpha. */
int dfq_plot_polygon(dfq_plot_canvas *c, const double *x, const double *y, size_t n,
                     dfq_plot_color color, double alpha);

enum dfq_plot_marker {
    DFQ_PLOT_CIRCLE,
    DFQ_PLOT_SQUARE,
    DFQ_PLOT_TRIANGLE,
    DFQ_PLOT_DIAMOND,
    DFQ_PLOT_MARKERS /* count */
};
/* A filled, anti-aliased marker of the given shape, `size` pixels across, centred at (x, y). */
void dfq_plot_marker(dfq_plot_canvas *c, double x, double y, int shape, double size,
                     dfq_plot_color color, double alpha);

/* Text flags: the anchor (x, y) is the LEFT/CENTER/RIGHT end and the TOP (cap line) /
 * MIDDLE / BASELINE of the text; ROTATE turns it 90 degrees counter-clockwise (reading upwards,
 * anchors refer to the unrotated text); BOLD doubles the strokes. */
enum {
    DFQ_PLOT_LEFT = 0,
    DFQ_PLOT_CENTER = 1,
    DFQ_PLOT_RIGHT = 2,
    DFQ_PLOT_TOP = 0,
    DFQ_PLOT_MIDDLE = 4,
    DFQ_PLOT_BASELINE = 8,
    DFQ_PLOT_ROTATE = 16,
    DFQ_PLOT_BOLD = 32
};
/* Draws one line of UTF-8 text in the bitmap font magnified by the integer `scale` (>= 1).
 * Unknown characters show as a box. */
void dfq_plot_text(dfq_plot_canvas *c, int x, int y, const char *text, dfq_plot_color color,
                   int scale, int flags);
/* The advance width in pixels of `text` drawn with dfq_plot_text (without rotation). */
int dfq_plot_text_width(const char *text, int scale, int flags);

/* ---- numbers and colours ----------------------------------------------------------------- */

/* Axis ticks: the multiples k * step inside [lo, hi], for the smallest step in
 * {1, 2, 5} x 10^e that gives at most max_ticks of them (max_ticks >= 2). Writes up to `cap`
 * ticks, stores the step in *step (may be NULL) and returns the number of ticks (0 when the
 * range is empty or not finite). Example: 0 .. 732 with max_ticks 6 gives 0, 200, 400, 600. */
size_t dfq_plot_nice_ticks(double lo, double hi, size_t max_ticks, double *ticks, size_t cap,
                           double *step);
/* Formats a tick value with the decimals its step needs ("0.5", "-16", "200"), never "-0". */
void dfq_plot_format_tick(char *buf, size_t size, double value, double step);

/* The i-th colour of the qualitative palette for series (cycles after 10). */
dfq_plot_color dfq_plot_palette(size_t i);

enum dfq_plot_cmap {
    DFQ_PLOT_CMAP_COLOR, /* sequential dark blue - teal - yellow, perceptually ordered */
    DFQ_PLOT_CMAP_GREY   /* dark grey to white: brightness proportional to the value (the paper) */
};
/* The colour of t in [0, 1] (clamped) in the colour map. Neither map reaches black, which
 * marks "no data" in heat maps. */
dfq_plot_color dfq_plot_colormap(int cmap, double t);

/* The style of class `cls` of a cols x rows tiling, class = row * cols + col, row 0 at the
 * bottom: a colour from a 3 x 3 repeating pattern (tiles that touch, diagonally too, never
 * share one) and a marker shape per 3 x 3 block, so that every tile of a 6 x 6 tiling has its
 * own colour-and-shape pair. */
void dfq_plot_tile_style(int cls, int cols, dfq_plot_color *color, int *shape);

/* ---- figures ----------------------------------------------------------------------------- */

/* Options shared by the figures. Zero-initialised means: default size, no title or labels,
 * ranges from the data (a range applies when min < max), light grid on. */
typedef struct dfq_plot_opts {
    int width, height;
    const char *title, *xlabel, *ylabel;
    double xmin, xmax, ymin, ymax;
    double vmin, vmax; /* the colour scale of a heat map */
    int no_grid;
} dfq_plot_opts;

/* One line of a line plot: points (x[i], y[i]), i < n (non-finite y leave a gap). With lo and
 * hi (both or neither) a band from lo[i] to hi[i] is shaded under the line. */
typedef struct dfq_plot_series {
    const double *x, *y; /* [n] */
    const double *lo, *hi; /* [n] or NULL */
    size_t n;
    const char *label;      /* legend entry of the line, or NULL */
    const char *band_label; /* legend entry of the band, or NULL */
    dfq_plot_color color;
    double width;  /* line width in pixels; 0 means 2 */
    int dashed;
    int markers;   /* 1: a circle at every point */
} dfq_plot_series;

/* A horizontal reference line across the plot, dashed, with an optional legend entry. */
typedef struct dfq_plot_refline {
    double y;
    const char *label;
    dfq_plot_color color;
} dfq_plot_refline;

/* Lines of several series, with reference lines and a legend placed in the emptiest corner. */
int dfq_plot_draw_lines(dfq_plot_canvas **out, const dfq_plot_series *series, size_t nseries,
                        const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts);
int dfq_plot_lines(const char *path, const dfq_plot_series *series, size_t nseries,
                   const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts);

/* One run of a learning curve: y[i] measured at x[i], i < n. */
typedef struct dfq_plot_run {
    const double *x, *y;
    size_t n;
} dfq_plot_run;

/* Combines runs point by point: every distinct x of any run (exact equality; non-finite x or y
 * are skipped) in increasing order, with the mean and the sample standard deviation (divisor
 * count - 1; 0 for a single value) of the runs' y at that x and the number of runs that have
 * it. The outputs hold `cap` values (the total of the runs' n always suffices; count may be
 * NULL); *n gets their number. DFQ_ERR_SIZE when cap is too small, DFQ_ERR_EMPTY when no
 * point is left. */
int dfq_plot_curve_stats(const dfq_plot_run *runs, size_t nruns, double *x, double *mean,
                         double *sd, size_t *count, size_t cap, size_t *n);

/* The learning curve of the paper's Fig. 11: the mean over the runs as a line, the ±1 s.d.
 * band shaded (when there are two runs or more), and a dashed reference line at `reference`
 * (none if it is NaN) with legend entry ref_label (NULL: "optimum" and the value). */
int dfq_plot_draw_learning_curve(dfq_plot_canvas **out, const dfq_plot_run *runs, size_t nruns,
                                 double reference, const char *ref_label,
                                 const dfq_plot_opts *opts);
int dfq_plot_learning_curve(const char *path, const dfq_plot_run *runs, size_t nruns,
                            double reference, const char *ref_label, const dfq_plot_opts *opts);

/* Feature-space scatter plot of the points (x[i], y[i]), i < n, coloured by cls[i].
 * tile_cols, tile_rows > 0: the classes are tiles of a tiling (dfq_plot_tile_style) and a key
 * of the tiling is drawn beside the plot; otherwise class k gets palette colour k with a list
 * legend for up to 12 classes. cls NULL: all points one colour. Negative classes are skipped. */
int dfq_plot_draw_scatter(dfq_plot_canvas **out, const double *x, const double *y, const int *cls,
                          size_t n, int tile_cols, int tile_rows, const dfq_plot_opts *opts);
int dfq_plot_scatter(const char *path, const double *x, const double *y, const int *cls, size_t n,
                     int tile_cols, int tile_rows, const dfq_plot_opts *opts);

/* Heat map of v[row * cols + col] (rows x cols cells, row 0 at the bottom) over the data
 * rectangle extent = {x0, x1, y0, y1} (NULL: 0..cols by 0..rows), with a colour bar labelled
 * bar_label. Non-finite cells (no data) are black. The colour scale spans the finite values,
 * or opts->vmin .. opts->vmax when vmin < vmax (values outside take the end colours). */
int dfq_plot_draw_heatmap(dfq_plot_canvas **out, const double *v, size_t rows, size_t cols,
                          const double *extent, int cmap, const char *bar_label,
                          const dfq_plot_opts *opts);
int dfq_plot_heatmap(const char *path, const double *v, size_t rows, size_t cols,
                     const double *extent, int cmap, const char *bar_label,
                     const dfq_plot_opts *opts);

/* A grid of n grey images img[k][h][w] (intensities in [0, 1], clamped), image k at row k / cols
 * and column k % cols, each pixel magnified to scale x scale, `spacing` pixels of grey level
 * `background` between and around them. */
int dfq_plot_draw_image_grid(dfq_plot_canvas **out, const float *img, size_t n, size_t h, size_t w,
                             size_t cols, int scale, int spacing, uint8_t background);
int dfq_plot_image_grid(const char *path, const float *img, size_t n, size_t h, size_t w,
                        size_t cols, int scale, int spacing, uint8_t background);

#endif
