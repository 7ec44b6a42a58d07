/* dfq_plot.h: the pictures of the paper, drawn with cairo (real fonts through fontconfig, vector
 * output), each written as a PNG and as an SVG beside it.
 *
 * The figures: learning curves (mean and ±1 s.d. band over runs with a dashed reference line,
 * the paper's Fig. 11), line plots of several series (both with vertical marks of the changes
 * of feature space), feature-space scatter plots coloured by a
 * tiling (Fig. 5, 12), heat maps with a colour bar and never-hit cells black (Fig. 12), scatter
 * plots coloured by a value with a colour bar (a task's own states) and grids of small grey
 * images (Fig. 6). Each figure comes as dfq_plot_draw_X (a figure in memory, on a
 * cairo recording surface, that can be drawn on and tells what it drew) and dfq_plot_X (draws
 * it and writes it). Why cairo and not a plotting program: docs/plots.md.
 *
 * Pixel coordinates: x grows to the right and y downwards from the top-left corner. Functions
 * that can fail return 0 or a negative DFQ_ERR_* code (lib/dfq_error.h).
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

#define DFQ_PLOT_MAX_TICKS 16

/* What a figure drew, for the tests (which check the data behind a figure, not its pixels) and
 * for drawing on top of it. */
typedef struct dfq_plot_info {
    int width, height;     /* of the picture, in pixels */
    dfq_plot_axes axes;    /* the plot area and its data ranges (image grids: all zero) */
    double xticks[DFQ_PLOT_MAX_TICKS], yticks[DFQ_PLOT_MAX_TICKS];
    size_t nxticks, nyticks;
    size_t points;         /* finite points drawn: line vertices, scatter markers, heat map
                              cells with data, image pixels */
    size_t legend;         /* legend entries (a tiling's key counts one per tile) */
    size_t marks;          /* line plots: vertical marks drawn (dfq_plot_opts.marks) */
    double vmin, vmax;     /* heat map: the colour scale */
    size_t missing;        /* heat map: cells without data, drawn black */
} dfq_plot_info;

/* A drawn figure (opaque: cairo stays inside dfq_plot.c). */
typedef struct dfq_plot_figure dfq_plot_figure;

const dfq_plot_info *dfq_plot_figure_info(const dfq_plot_figure *f);
void dfq_plot_figure_destroy(dfq_plot_figure *f);
/* Writes the figure as a PNG at png_path and as an SVG at dfq_plot_vector_path(png_path),
 * each to PATH.tmp first and renamed into place (nothing is left behind on failure).
 * DFQ_ERR_IO when a file cannot be written. */
int dfq_plot_figure_write(const dfq_plot_figure *f, const char *png_path);
/* The vector twin of a picture's path: "x.png" gives "x.svg", any other name gets ".svg"
 * appended. DFQ_ERR_SIZE when it does not fit in size bytes. */
int dfq_plot_vector_path(char *buf, size_t size, const char *png_path);

/* Drawing on a figure in its data coordinates, clipped to the plot area: a line segment
 * `width` pixels wide and a filled marker `size` pixels across. */
enum dfq_plot_marker {
    DFQ_PLOT_CIRCLE,
    DFQ_PLOT_SQUARE,
    DFQ_PLOT_TRIANGLE,
    DFQ_PLOT_DIAMOND,
    DFQ_PLOT_MARKERS /* count */
};
void dfq_plot_figure_segment(dfq_plot_figure *f, double x0, double y0, double x1, double y1,
                             double width, dfq_plot_color color);
void dfq_plot_figure_marker(dfq_plot_figure *f, double x, double y, int shape, double size,
                            dfq_plot_color color);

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

/* A vertical mark across a line plot at data x: a change of feature space during a run
 * (the candidate column of curve.csv, docs/daemons.md). Each kind has its style and legend
 * entry: NEW "new feature space" solid grey, DISCARDED "candidate discarded" dotted grey,
 * KEPT "trial kept" dashed green, REVERTED "trial reverted" dashed red; each one pixel wide
 * on a pixel column, under the lines. */
enum dfq_plot_mark_kind {
    DFQ_PLOT_MARK_NEW,
    DFQ_PLOT_MARK_DISCARDED,
    DFQ_PLOT_MARK_KEPT,
    DFQ_PLOT_MARK_REVERTED,
    DFQ_PLOT_MARK_KINDS /* count */
};
typedef struct dfq_plot_mark {
    double x;
    int kind; /* enum dfq_plot_mark_kind */
} dfq_plot_mark;

/* The style of a kind of mark: its colour and its dash pattern (dash 0: solid). */
void dfq_plot_mark_style(int kind, dfq_plot_color *color, double *dash, double *gap);

/* Options shared by the figures. Zero-initialised means: default size, no title or labels,
 * ranges from the data (a range applies when min < max), light grid on, no marks. */
typedef struct dfq_plot_opts {
    int width, height;
    const char *title, *xlabel, *ylabel;
    double xmin, xmax, ymin, ymax;
    double vmin, vmax; /* the colour scale of a heat map */
    int no_grid;
    /* line plots and learning curves: nmarks vertical marks (those outside the x range, of
     * an unknown kind or at a non-finite x are not drawn; they never widen the range) */
    const dfq_plot_mark *marks;
    size_t nmarks;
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

/* Lines of several series, with reference lines and a legend in the corner where it covers the
 * fewest data points. */
int dfq_plot_draw_lines(dfq_plot_figure **out, const dfq_plot_series *series, size_t nseries,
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
int dfq_plot_draw_learning_curve(dfq_plot_figure **out, const dfq_plot_run *runs, size_t nruns,
                                 double reference, const char *ref_label,
                                 const dfq_plot_opts *opts);
int dfq_plot_learning_curve(const char *path, const dfq_plot_run *runs, size_t nruns,
                            double reference, const char *ref_label, const dfq_plot_opts *opts);

/* Feature-space scatter plot of the points (x[i], y[i]), i < n, coloured by cls[i].
 * tile_cols, tile_rows > 0: the classes are tiles of a tiling (dfq_plot_tile_style) and a key
 * of the tiling is drawn beside the plot; otherwise class k gets palette colour k with a list
 * legend for up to 12 classes. cls NULL: all points one colour. Negative classes are skipped. */
int dfq_plot_draw_scatter(dfq_plot_figure **out, const double *x, const double *y, const int *cls,
                          size_t n, int tile_cols, int tile_rows, const dfq_plot_opts *opts);
int dfq_plot_scatter(const char *path, const double *x, const double *y, const int *cls, size_t n,
                     int tile_cols, int tile_rows, const dfq_plot_opts *opts);

/* Heat map of v[row * cols + col] (rows x cols cells, row 0 at the bottom) over the data
 * rectangle extent = {x0, x1, y0, y1} (NULL: 0..cols by 0..rows), with a colour bar labelled
 * bar_label. Non-finite cells (no data) are black. The colour scale spans the finite values,
 * or opts->vmin .. opts->vmax when vmin < vmax (values outside take the end colours). */
int dfq_plot_draw_heatmap(dfq_plot_figure **out, const double *v, size_t rows, size_t cols,
                          const double *extent, int cmap, const char *bar_label,
                          const dfq_plot_opts *opts);
int dfq_plot_heatmap(const char *path, const double *v, size_t rows, size_t cols,
                     const double *extent, int cmap, const char *bar_label,
                     const dfq_plot_opts *opts);

/* Scatter plot of the points (x[i], y[i]), i < n, each coloured by its value v[i] in the colour
 * map, with a colour bar labelled bar_label (the true state of a task's observations coloured
 * by one of its numbers, or by the state value). Points whose value is not finite are drawn
 * black ("no data"), those whose x or y is not finite are skipped. The colour scale spans the
 * finite values of the points drawn, or opts->vmin .. opts->vmax when vmin < vmax. */
int dfq_plot_draw_value_scatter(dfq_plot_figure **out, const double *x, const double *y, const double *v,
                                size_t n, int cmap, const char *bar_label, const dfq_plot_opts *opts);
int dfq_plot_value_scatter(const char *path, const double *x, const double *y, const double *v, size_t n,
                           int cmap, const char *bar_label, const dfq_plot_opts *opts);

/* A grid of n grey images img[k][h][w] (intensities in [0, 1], clamped), image k at row k / cols
 * and column k % cols, each pixel magnified to scale x scale, `spacing` pixels of grey level
 * `background` between and around them. */
int dfq_plot_draw_image_grid(dfq_plot_figure **out, const float *img, size_t n, size_t h, size_t w,
                             size_t cols, int scale, int spacing, uint8_t background);
int dfq_plot_image_grid(const char *path, const float *img, size_t n, size_t h, size_t w,
                        size_t cols, int scale, int spacing, uint8_t background);

#endif
