/* dfq_plot_internal.h: what the files of the figures (dfq_plot.c: the figure, drawing, axes
 * and legends; dfq_plot_lines.c, dfq_plot_scatter.c, dfq_plot_maps.c: each kind of figure)
 * share: the layout constants, the figure and its axes, the colours, the drawing helpers. Not
 * a public interface: programs use dfq_plot.h. */
#ifndef DFQ_PLOT_INTERNAL_H
#define DFQ_PLOT_INTERNAL_H

#include <cairo.h>
#include <math.h>

#include "dfq_plot.h"

#define CANVAS_MAX 16384
#define FONT_FAMILY "DejaVu Sans" /* fonts-dejavu-core; fontconfig substitutes if missing */
#define FONT_SIZE 13.0            /* pixels per em: capitals 9.5 pixels high */
#define TITLE_SIZE 15.0
#define CAP 0.73                  /* DejaVu Sans: cap height per em */
#define LINE_H 17                 /* pixels per line of text */
#define PI 3.14159265358979323846

struct dfq_plot_figure {
    cairo_surface_t *rec;
    cairo_t *cr;
    dfq_plot_info info;
};

/* Text flags: the anchor (x, y) is the LEFT/CENTER/RIGHT end and the TOP (cap line) /
 * MIDDLE / BASELINE of the text; ROTATE turns it 90 degrees counter-clockwise (reading
 * upwards, anchors refer to the unrotated text); BOLD is the bold face, TITLE its size. */
enum {
    T_LEFT = 0,
    T_CENTER = 1,
    T_RIGHT = 2,
    T_TOP = 0,
    T_MIDDLE = 4,
    T_BASELINE = 8,
    T_ROTATE = 16,
    T_TITLE = 32
};

#define TICK_LEN 5
#define LABEL_GAP 6
#define FONT_CAP (CAP * FONT_SIZE)

static const dfq_plot_color WHITE = {255, 255, 255};
static const dfq_plot_color BLACK = {0, 0, 0};
static const dfq_plot_color INK = {34, 34, 34};     /* frame, ticks, text */
static const dfq_plot_color GRID = {232, 232, 232}; /* grid lines */

typedef struct fig {
    dfq_plot_figure *F;
    cairo_t *cr;
    const dfq_plot_opts *o;
    int L, T, R, B; /* plot area [L, R) x [T, B) in pixels */
    double x0, x1, y0, y1;
    double xstep, ystep;
} fig;

enum { LEG_LINE, LEG_DASH, LEG_BAND, LEG_MARKER, LEG_LINE_MARKER, LEG_VMARK /* shape: its kind */ };

typedef struct legend_entry {
    int kind;
    dfq_plot_color color;
    int shape;
    const char *label;
} legend_entry;

#define LEG_ROW 19
#define LEG_PAD 8
#define LEG_SWATCH 28
#define BAND_ALPHA 0.22

static inline int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}


static inline double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}


static inline double clamp01(double v)
{
    return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}


static inline double fig_px(const fig *f, double x)
{
    return f->L + (x - f->x0) / (f->x1 - f->x0) * (f->R - f->L);
}


static inline double fig_py(const fig *f, double y)
{
    return f->B - (y - f->y0) / (f->y1 - f->y0) * (f->B - f->T);
}

/* ---- shared by the kinds of figure (dfq_plot.c) ------------------------------------------ */

int plot_figure_create(dfq_plot_figure **out);
int plot_figure_finish(dfq_plot_figure *f, int rc, dfq_plot_figure **out);
int plot_write_and_destroy(dfq_plot_figure *f, int rc, const char *path);
void plot_set_color(cairo_t *cr, dfq_plot_color k, double alpha);
void plot_fill_rect(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k,
                    double alpha);
void plot_hairline(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k);
void plot_polyline(cairo_t *cr, const double *x, const double *y, size_t n, double width,
                   dfq_plot_color k, double dash, double gap);
void plot_marker(cairo_t *cr, double x, double y, int shape, double size, dfq_plot_color k,
                 double alpha);
double plot_text_width(cairo_t *cr, const char *s, int flags);
void plot_text(cairo_t *cr, double x, double y, const char *s, dfq_plot_color k, int flags);
void plot_pad_range(double *lo, double *hi, double pad);
void plot_axis_ranges(const dfq_plot_opts *o, double *x0, double *x1, double *y0, double *y1,
                      double xpad, double ypad);
void plot_widen(double *lo, double *hi, double v);
double plot_max_label_width(cairo_t *cr, const double *t, size_t n, double step);
int plot_fig_create(fig *f, const dfq_plot_opts *o, double x0, double x1, double y0, double y1,
                    int def_w, int def_h, double extra_right, double aspect);
void plot_clip_to_plot(const fig *f);
void plot_fig_grid(fig *f);
void plot_fig_frame(fig *f);
double plot_legend_width(cairo_t *cr, const legend_entry *e, size_t n);
void plot_draw_legend(fig *f, const legend_entry *e, size_t n, double x, double y);
void plot_place_legend(fig *f, const legend_entry *e, size_t n, const dfq_plot_refline *refs,
                       size_t nrefs);

#endif
