/* dfq_plot.c: the figures of dfq_plot.h drawn with cairo: line plots and learning curves,
 * scatter plots, heat maps and image grids. A figure is drawn once on a cairo recording
 * surface and replayed onto a PNG image and an SVG document, so both show the same strokes. */
#include "dfq_plot_internal.h"

#include <cairo-svg.h>
#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

/* ---- the figure: a recording surface and what was drawn on it ---------------------------- */



#if defined(__SANITIZE_ADDRESS__)
/* LeakSanitizer's suppressions for every program that draws figures (ASan builds only; added
 * to those of LSAN_OPTIONS, e.g. tests/lsan-osmesa.supp). fontconfig keeps the font patterns
 * it resolved for cairo, unreachable, with cairo's font objects under them, for the life of
 * the process (about 1 kB direct, 125 kB indirect in test_plot); cairo_debug_reset_static_data
 * at exit would free them, but aborts on the toy font faces cairo itself still holds. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
    return "leak:libfontconfig.so\nleak:libcairo.so\n";
}
/* ... without the table of used suppressions on stderr, which the tests read. */
const char *__lsan_default_options(void);
const char *__lsan_default_options(void)
{
    return "print_suppressions=0";
}
#endif

int plot_figure_create(dfq_plot_figure **out)
{
    dfq_plot_figure *f = dfq_calloc(1, sizeof *f);
    if (!f)
        return DFQ_ERR_NOMEM;
    /* Bounded by the largest canvas: cairo 1.16 leaves the extents of an unbounded recording
     * surface uninitialised, and the SVG then came out shifted by them in some runs. */
    const cairo_rectangle_t canvas = {0.0, 0.0, CANVAS_MAX, CANVAS_MAX};
    f->rec = cairo_recording_surface_create(CAIRO_CONTENT_COLOR, &canvas);
    f->cr = cairo_create(f->rec);
    if (cairo_status(f->cr) != CAIRO_STATUS_SUCCESS) {
        dfq_plot_figure_destroy(f);
        return DFQ_ERR_NOMEM;
    }
    cairo_select_font_face(f->cr, FONT_FAMILY, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(f->cr, FONT_SIZE);
    *out = f;
    return DFQ_OK;
}

void dfq_plot_figure_destroy(dfq_plot_figure *f)
{
    if (!f)
        return;
    if (f->cr)
        cairo_destroy(f->cr);
    if (f->rec)
        cairo_surface_destroy(f->rec);
    dfq_free(f);
}

const dfq_plot_info *dfq_plot_figure_info(const dfq_plot_figure *f)
{
    return &f->info;
}

/* Hands the finished figure to *out, or frees it when drawing failed (cairo keeps its first
 * error in the context: out of memory, the only one our drawing can cause). */
int plot_figure_finish(dfq_plot_figure *f, int rc, dfq_plot_figure **out)
{
    if (rc == DFQ_OK && cairo_status(f->cr) != CAIRO_STATUS_SUCCESS)
        rc = DFQ_ERR_NOMEM;
    if (rc < 0) {
        dfq_plot_figure_destroy(f);
        return rc;
    }
    *out = f;
    return DFQ_OK;
}

int dfq_plot_vector_path(char *buf, size_t size, const char *png_path)
{
    size_t len = strlen(png_path);
    int has_png = len > 4 && strcmp(png_path + len - 4, ".png") == 0;
    int n = snprintf(buf, size, "%.*s.svg", (int)(has_png ? len - 4 : len), png_path);
    return n < 0 || (size_t)n >= size ? DFQ_ERR_SIZE : DFQ_OK;
}

static cairo_status_t write_to_file(void *closure, const unsigned char *data, unsigned int length)
{
    return fwrite(data, 1, length, closure) == length ? CAIRO_STATUS_SUCCESS
                                                      : CAIRO_STATUS_WRITE_ERROR;
}

/* Replays the figure onto a PNG (svg 0) or an SVG (svg 1) written to path.tmp, then renamed
 * to path. */
static int write_one(const dfq_plot_figure *f, const char *path, int svg)
{
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
        return DFQ_ERR_SIZE;
    FILE *file = fopen(tmp, "wb");
    if (!file)
        return DFQ_ERR_IO;
    int w = f->info.width, h = f->info.height;
    cairo_surface_t *s = svg ? cairo_svg_surface_create_for_stream(write_to_file, file, w, h)
                             : cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    if (svg)
        cairo_svg_surface_set_document_unit(s, CAIRO_SVG_UNIT_PX); /* width="800px", not pt */
    cairo_t *cr = cairo_create(s);
    cairo_set_source_surface(cr, f->rec, 0.0, 0.0);
    cairo_paint(cr);
    cairo_status_t st = cairo_status(cr);
    cairo_destroy(cr);
    if (st == CAIRO_STATUS_SUCCESS && !svg)
        st = cairo_surface_write_to_png_stream(s, write_to_file, file);
    cairo_surface_finish(s);
    if (st == CAIRO_STATUS_SUCCESS)
        st = cairo_surface_status(s);
    cairo_surface_destroy(s);
    int rc = st == CAIRO_STATUS_SUCCESS ? DFQ_OK
             : st == CAIRO_STATUS_NO_MEMORY ? DFQ_ERR_NOMEM
                                            : DFQ_ERR_IO;
    if (fclose(file) != 0 && rc == DFQ_OK)
        rc = DFQ_ERR_IO;
    if (rc == DFQ_OK && rename(tmp, path) != 0)
        rc = DFQ_ERR_IO;
    if (rc < 0)
        remove(tmp);
    return rc;
}

int dfq_plot_figure_write(const dfq_plot_figure *f, const char *png_path)
{
    if (!f || !png_path)
        return DFQ_ERR_INVALID;
    char svg_path[4096];
    int rc = dfq_plot_vector_path(svg_path, sizeof svg_path, png_path);
    if (rc == DFQ_OK)
        rc = write_one(f, png_path, 0);
    if (rc == DFQ_OK && (rc = write_one(f, svg_path, 1)) < 0)
        remove(png_path);
    return rc;
}

/* Writes the figure that a draw function made to path and frees it. */
int plot_write_and_destroy(dfq_plot_figure *f, int rc, const char *path)
{
    if (rc == DFQ_OK)
        rc = dfq_plot_figure_write(f, path);
    dfq_plot_figure_destroy(f);
    return rc;
}

/* ---- drawing ----------------------------------------------------------------------------- */

void plot_set_color(cairo_t *cr, dfq_plot_color k, double alpha)
{
    cairo_set_source_rgba(cr, k.r / 255.0, k.g / 255.0, k.b / 255.0, alpha);
}

void plot_fill_rect(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k,
                    double alpha)
{
    plot_set_color(cr, k, alpha);
    cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
    cairo_fill(cr);
}

/* A one-pixel line from (x0, y0) to (x1, y1) on pixel centres: crisp in the PNG. */
void plot_hairline(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k)
{
    plot_set_color(cr, k, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_SQUARE);
    cairo_move_to(cr, x0 + 0.5, y0 + 0.5);
    cairo_line_to(cr, x1 + 0.5, y1 + 0.5);
    cairo_stroke(cr);
}

/* Strokes the polyline through (x[i], y[i]), i < n; non-finite points break it. dash > 0:
 * dashes of `dash` pixels with gaps of `gap`, butt ends; otherwise round joins and ends. */
void plot_polyline(cairo_t *cr, const double *x, const double *y, size_t n, double width,
                   dfq_plot_color k, double dash, double gap)
{
    plot_set_color(cr, k, 1.0);
    cairo_set_line_width(cr, width);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_cap(cr, dash > 0.0 ? CAIRO_LINE_CAP_BUTT : CAIRO_LINE_CAP_ROUND);
    double pattern[2] = {dash, gap};
    cairo_set_dash(cr, pattern, dash > 0.0 ? 2 : 0, 0.0);
    int pen_down = 0;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i])) {
            pen_down = 0;
            continue;
        }
        if (pen_down)
            cairo_line_to(cr, x[i], y[i]);
        else
            cairo_move_to(cr, x[i], y[i]);
        pen_down = 1;
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, NULL, 0, 0.0);
}

/* A filled marker `size` pixels across centred at (x, y). */
void plot_marker(cairo_t *cr, double x, double y, int shape, double size, dfq_plot_color k,
                 double alpha)
{
    if (!isfinite(x) || !isfinite(y))
        return;
    double r = size / 2.0;
    switch (shape) {
    case DFQ_PLOT_SQUARE:
        r *= 0.88; /* the same ink as the circle */
        cairo_rectangle(cr, x - r, y - r, 2 * r, 2 * r);
        break;
    case DFQ_PLOT_TRIANGLE:
        r *= 1.25;
        cairo_move_to(cr, x, y - r);
        cairo_line_to(cr, x + r * 0.866, y + r * 0.5);
        cairo_line_to(cr, x - r * 0.866, y + r * 0.5);
        cairo_close_path(cr);
        break;
    case DFQ_PLOT_DIAMOND:
        r *= 1.2;
        cairo_move_to(cr, x, y - r);
        cairo_line_to(cr, x + r, y);
        cairo_line_to(cr, x, y + r);
        cairo_line_to(cr, x - r, y);
        cairo_close_path(cr);
        break;
    default:
        cairo_new_sub_path(cr);
        cairo_arc(cr, x, y, r, 0.0, 2.0 * PI);
    }
    plot_set_color(cr, k, alpha);
    cairo_fill(cr);
}


static void text_font(cairo_t *cr, int flags)
{
    int title = (flags & T_TITLE) != 0;
    cairo_select_font_face(cr, FONT_FAMILY, CAIRO_FONT_SLANT_NORMAL,
                           title ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, title ? TITLE_SIZE : FONT_SIZE);
}

/* The advance width in pixels of one line of UTF-8 text. */
double plot_text_width(cairo_t *cr, const char *s, int flags)
{
    text_font(cr, flags);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s, &e);
    return e.x_advance;
}

void plot_text(cairo_t *cr, double x, double y, const char *s, dfq_plot_color k, int flags)
{
    double w = plot_text_width(cr, s, flags);
    double cap = CAP * (flags & T_TITLE ? TITLE_SIZE : FONT_SIZE);
    double dx = flags & T_CENTER ? -w / 2 : flags & T_RIGHT ? -w : 0.0;
    double dy = flags & T_BASELINE ? 0.0 : flags & T_MIDDLE ? cap / 2 : cap;
    cairo_save(cr);
    cairo_translate(cr, x, y);
    if (flags & T_ROTATE)
        cairo_rotate(cr, -PI / 2.0);
    cairo_move_to(cr, dx, dy);
    plot_set_color(cr, k, 1.0);
    cairo_show_text(cr, s);
    cairo_new_path(cr);
    cairo_restore(cr);
}

/* ---- numbers and colours ----------------------------------------------------------------- */

size_t dfq_plot_nice_ticks(double lo, double hi, size_t max_ticks, double *ticks, size_t cap,
                           double *step)
{
    if (step)
        *step = 0.0;
    if (!isfinite(lo) || !isfinite(hi) || !(hi > lo) || max_ticks < 2)
        return 0;
    static const double mantissa[3] = {1.0, 2.0, 5.0};
    int e = (int)floor(log10((hi - lo) / (double)max_ticks)) - 1;
    for (;; e++) {
        double p = pow(10.0, fabs((double)e)); /* steps m * 10^e, computed as m * p or m / p */
        for (int i = 0; i < 3; i++) {
            double s = e >= 0 ? mantissa[i] * p : mantissa[i] / p;
            double kmin = ceil(lo / s - 1e-9), kmax = floor(hi / s + 1e-9);
            if (kmax - kmin + 1.0 > (double)max_ticks)
                continue;
            size_t count = kmax >= kmin ? (size_t)(kmax - kmin + 1.0) : 0;
            for (size_t k = 0; k < count && k < cap; k++) {
                double m = (kmin + (double)k) * mantissa[i];
                double t = e >= 0 ? m * p : m / p;
                ticks[k] = t == 0.0 ? 0.0 : t; /* no -0 */
            }
            if (step)
                *step = s;
            return count;
        }
    }
}

void dfq_plot_format_tick(char *buf, size_t size, double value, double step)
{
    if (size == 0)
        return;
    int decimals = 0;
    if (step > 0.0 && step < 1.0)
        decimals = (int)ceil(-log10(step) - 1e-9);
    char tmp[40];
    if (fabs(value) >= 1e7 || decimals > 8)
        snprintf(tmp, sizeof tmp, "%g", value);
    else
        snprintf(tmp, sizeof tmp, "%.*f", decimals, value);
    const char *digits = tmp;
    int negative = tmp[0] == '-';
    if (negative) { /* "-0.00" is zero: drop the sign; otherwise use a real minus sign */
        digits = tmp + 1;
        negative = strspn(digits, "0.") != strlen(digits);
    }
    snprintf(buf, size, "%s%s", negative ? "\xe2\x88\x92" : "", digits);
}

dfq_plot_color dfq_plot_palette(size_t i)
{
    static const dfq_plot_color colors[10] = {
        {33, 102, 172}, /* blue */
        {222, 110, 20}, /* orange */
        {40, 150, 60},  /* green */
        {200, 40, 45},  /* red */
        {130, 90, 180}, /* purple */
        {140, 86, 70},  /* brown */
        {220, 110, 180}, /* pink */
        {110, 110, 110}, /* grey */
        {170, 170, 30}, /* olive */
        {20, 170, 190}, /* cyan */
    };
    return colors[i % 10];
}

dfq_plot_color dfq_plot_colormap(int cmap, double t)
{
    t = isnan(t) ? 0.0 : clamp01(t);
    dfq_plot_color k;
    if (cmap == DFQ_PLOT_CMAP_GREY) {
        uint8_t v = (uint8_t)lround(40.0 + 215.0 * t);
        k.r = k.g = k.b = v;
        return k;
    }
    /* Control points at t = 0, 1/4, 1/2, 3/4, 1, lightness rising monotonically. */
    static const double pts[5][3] = {
        {45, 20, 85}, {45, 85, 155}, {30, 145, 140}, {115, 195, 85}, {250, 230, 55}};
    double s = t * 4.0;
    int i = s >= 4.0 ? 3 : (int)s;
    double f = s - i;
    k.r = (uint8_t)lround(pts[i][0] + (pts[i + 1][0] - pts[i][0]) * f);
    k.g = (uint8_t)lround(pts[i][1] + (pts[i + 1][1] - pts[i][1]) * f);
    k.b = (uint8_t)lround(pts[i][2] + (pts[i + 1][2] - pts[i][2]) * f);
    return k;
}

void dfq_plot_tile_style(int cls, int cols, dfq_plot_color *color, int *shape)
{
    static const dfq_plot_color nine[9] = {
        {31, 90, 200},   /* blue */
        {235, 100, 20},  /* orange */
        {30, 160, 60},   /* green */
        {205, 30, 40},   /* red */
        {130, 70, 190},  /* purple */
        {20, 175, 190},  /* cyan */
        {150, 90, 50},   /* brown */
        {230, 90, 190},  /* pink */
        {60, 60, 60},    /* dark grey */
    };
    if (cols < 1)
        cols = 1;
    if (cls < 0)
        cls = 0;
    int col = cls % cols, row = cls / cols;
    int blocks_per_row = (cols + 2) / 3;
    if (color)
        *color = nine[(col % 3) + 3 * (row % 3)];
    if (shape)
        *shape = ((col / 3) + blocks_per_row * (row / 3)) % DFQ_PLOT_MARKERS;
}


/* ---- figures: the axes box, its ticks, labels, grid and legend --------------------------- */




/* Data range [*lo, *hi] widened by the fraction pad on each side; an empty range opens up. */
void plot_pad_range(double *lo, double *hi, double pad)
{
    if (!isfinite(*lo) || !isfinite(*hi) || *lo > *hi) {
        *lo = 0.0;
        *hi = 1.0;
    } else if (*hi == *lo) {
        double d = *lo == 0.0 ? 1.0 : 0.1 * fabs(*lo);
        *lo -= d;
        *hi += d;
    } else {
        double d = (*hi - *lo) * pad;
        *lo -= d;
        *hi += d;
    }
}

/* The axes' ranges: those of opts where given (min < max), else the data's [*x0, *x1] and
 * [*y0, *y1] widened by the fractions xpad and ypad. */
void plot_axis_ranges(const dfq_plot_opts *o, double *x0, double *x1, double *y0, double *y1,
                      double xpad, double ypad)
{
    if (o && o->xmin < o->xmax) {
        *x0 = o->xmin;
        *x1 = o->xmax;
    } else {
        plot_pad_range(x0, x1, xpad);
    }
    if (o && o->ymin < o->ymax) {
        *y0 = o->ymin;
        *y1 = o->ymax;
    } else {
        plot_pad_range(y0, y1, ypad);
    }
}

void plot_widen(double *lo, double *hi, double v)
{
    if (isfinite(v)) {
        *lo = fmin(*lo, v);
        *hi = fmax(*hi, v);
    }
}

double plot_max_label_width(cairo_t *cr, const double *t, size_t n, double step)
{
    double w = 0.0;
    for (size_t i = 0; i < n; i++) {
        char buf[64];
        dfq_plot_format_tick(buf, sizeof buf, t[i], step);
        w = fmax(w, plot_text_width(cr, buf, 0));
    }
    return w;
}

/* Creates a figure with data range [x0, x1] x [y0, y1], lays it out and paints it white.
 * extra_right: pixels reserved right of the plot (a key or colour bar). aspect > 0: the plot
 * area's width / height; the picture's width follows from it unless opts fixes it. */
int plot_fig_create(fig *f, const dfq_plot_opts *o, double x0, double x1, double y0, double y1,
                    int def_w, int def_h, double extra_right, double aspect)
{
    static const dfq_plot_opts none;
    memset(f, 0, sizeof *f);
    f->o = o ? o : &none;
    o = f->o;
    f->x0 = x0;
    f->x1 = x1;
    f->y0 = y0;
    f->y1 = y1;
    int W = o->width > 0 ? o->width : def_w, H = o->height > 0 ? o->height : def_h;
    int top = o->title ? 18 + LINE_H + 8 : 18;
    int bottom = TICK_LEN + LABEL_GAP + (int)ceil(FONT_CAP) + 14 + (o->xlabel ? LINE_H + 6 : 0);
    int ph = H - top - bottom;
    if (ph < 40 || W > CANVAS_MAX || H > CANVAS_MAX)
        return DFQ_ERR_INVALID;
    int rc = plot_figure_create(&f->F);
    if (rc < 0)
        return rc;
    f->cr = f->F->cr;
    dfq_plot_info *in = &f->F->info;
    size_t ymax_ticks = (size_t)clampi(ph / 55, 3, 10);
    in->nyticks = dfq_plot_nice_ticks(y0, y1, ymax_ticks, in->yticks, DFQ_PLOT_MAX_TICKS,
                                      &f->ystep);
    int left = 14 + (o->ylabel ? LINE_H + 8 : 0) +
               (int)ceil(plot_max_label_width(f->cr, in->yticks, in->nyticks, f->ystep)) +
               LABEL_GAP + TICK_LEN;
    int right = 24 + (int)ceil(extra_right);
    int pw = W - left - right;
    if (aspect > 0.0) {
        if (o->width <= 0) {
            pw = (int)lround(ph * aspect);
            W = left + pw + right;
        } else if (pw > ph * aspect) {
            pw = (int)lround(ph * aspect);
        } else {
            ph = (int)lround(pw / aspect);
        }
    }
    if (pw < 40 || ph < 40 || W > CANVAS_MAX) {
        dfq_plot_figure_destroy(f->F);
        f->F = NULL;
        return DFQ_ERR_INVALID;
    }
    f->L = left;
    f->T = top;
    f->R = left + pw;
    f->B = top + ph;
    size_t xmax_ticks = (size_t)clampi(pw / 75, 3, 10);
    in->nxticks = dfq_plot_nice_ticks(x0, x1, xmax_ticks, in->xticks, DFQ_PLOT_MAX_TICKS,
                                      &f->xstep);
    in->width = W;
    in->height = H;
    dfq_plot_axes ax = {f->L, f->T, f->R, f->B, x0, x1, y0, y1};
    in->axes = ax;
    plot_fill_rect(f->cr, 0, 0, W, H, WHITE, 1.0);
    return DFQ_OK;
}

void plot_clip_to_plot(const fig *f)
{
    cairo_rectangle(f->cr, f->L, f->T, f->R - f->L, f->B - f->T);
    cairo_clip(f->cr);
}

void plot_fig_grid(fig *f)
{
    if (f->o->no_grid)
        return;
    const dfq_plot_info *in = &f->F->info;
    for (size_t i = 0; i < in->nxticks; i++) {
        int px = (int)floor(fig_px(f, in->xticks[i]));
        if (px > f->L && px < f->R - 1)
            plot_hairline(f->cr, px, f->T, px, f->B - 1, GRID);
    }
    for (size_t i = 0; i < in->nyticks; i++) {
        int py = (int)floor(fig_py(f, in->yticks[i]));
        if (py > f->T && py < f->B - 1)
            plot_hairline(f->cr, f->L, py, f->R - 1, py, GRID);
    }
}

/* The frame around the plot area, ticks and their labels, axis labels and the title. */
void plot_fig_frame(fig *f)
{
    cairo_t *cr = f->cr;
    const dfq_plot_opts *o = f->o;
    const dfq_plot_info *in = &f->F->info;
    cairo_reset_clip(cr);
    plot_set_color(cr, INK, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, f->L - 0.5, f->T - 0.5, f->R - f->L + 1, f->B - f->T + 1);
    cairo_stroke(cr);
    char buf[64];
    for (size_t i = 0; i < in->nxticks; i++) {
        int px = clampi((int)floor(fig_px(f, in->xticks[i])), f->L, f->R - 1);
        plot_hairline(cr, px, f->B + 1, px, f->B + TICK_LEN, INK);
        dfq_plot_format_tick(buf, sizeof buf, in->xticks[i], f->xstep);
        plot_text(cr, px + 0.5, f->B + 1 + TICK_LEN + LABEL_GAP, buf, INK, T_CENTER);
    }
    int label_right = f->L - 1 - TICK_LEN - LABEL_GAP;
    for (size_t i = 0; i < in->nyticks; i++) {
        int py = clampi((int)floor(fig_py(f, in->yticks[i])), f->T, f->B - 1);
        plot_hairline(cr, f->L - 1 - TICK_LEN, py, f->L - 2, py, INK);
        dfq_plot_format_tick(buf, sizeof buf, in->yticks[i], f->ystep);
        plot_text(cr, label_right, py + 0.5, buf, INK, T_RIGHT | T_MIDDLE);
    }
    double cx = (f->L + f->R) / 2.0, cy = (f->T + f->B) / 2.0;
    if (o->xlabel)
        plot_text(cr, cx, f->B + 1 + TICK_LEN + LABEL_GAP + FONT_CAP + 12, o->xlabel, INK,
                  T_CENTER);
    if (o->ylabel)
        plot_text(cr, 14, cy, o->ylabel, INK, T_ROTATE | T_CENTER);
    if (o->title)
        plot_text(cr, cx, 18, o->title, INK, T_CENTER | T_TITLE);
}


double plot_legend_width(cairo_t *cr, const legend_entry *e, size_t n)
{
    double tw = 0.0;
    for (size_t i = 0; i < n; i++)
        tw = fmax(tw, plot_text_width(cr, e[i].label, 0));
    return LEG_PAD + LEG_SWATCH + 8 + ceil(tw) + LEG_PAD;
}

/* Draws a legend box with its top-left corner at (x, y). */
void plot_draw_legend(fig *f, const legend_entry *e, size_t n, double x, double y)
{
    if (n == 0)
        return;
    cairo_t *cr = f->cr;
    double bw = plot_legend_width(cr, e, n), bh = 2 * 5 + (double)n * LEG_ROW;
    cairo_reset_clip(cr);
    plot_fill_rect(cr, x, y, x + bw, y + bh, WHITE, 0.9);
    plot_set_color(cr, (dfq_plot_color){200, 200, 200}, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, x + 0.5, y + 0.5, bw - 1, bh - 1);
    cairo_stroke(cr);
    for (size_t i = 0; i < n; i++) {
        double cy = y + 5 + (double)i * LEG_ROW + LEG_ROW / 2.0;
        double sx0 = x + LEG_PAD, sx1 = x + LEG_PAD + LEG_SWATCH;
        double lx[2] = {sx0, sx1}, ly[2] = {cy, cy};
        switch (e[i].kind) {
        case LEG_LINE:
        case LEG_LINE_MARKER:
            plot_polyline(cr, lx, ly, 2, 2.0, e[i].color, 0, 0);
            if (e[i].kind == LEG_LINE_MARKER)
                plot_marker(cr, (sx0 + sx1) / 2, cy, DFQ_PLOT_CIRCLE, 7, e[i].color, 1.0);
            break;
        case LEG_DASH:
            plot_polyline(cr, lx, ly, 2, 1.5, e[i].color, 6, 4);
            break;
        case LEG_BAND:
            plot_fill_rect(cr, sx0, cy - 5.5, sx1, cy + 5.5, e[i].color, BAND_ALPHA);
            break;
        case LEG_VMARK: { /* a short line in the mark's style, on a pixel row */
            double dash, gap, my[2] = {floor(cy) + 0.5, floor(cy) + 0.5};
            dfq_plot_color k;
            dfq_plot_mark_style(e[i].shape, &k, &dash, &gap);
            plot_polyline(cr, lx, my, 2, 1.5, k, dash, gap);
            break;
        }
        default:
            plot_marker(cr, (sx0 + sx1) / 2, cy, e[i].shape, 8, e[i].color, 1.0);
        }
        plot_text(cr, sx1 + 8, cy, e[i].label, INK, T_MIDDLE);
    }
    f->F->info.legend += n;
}

/* The number of pixels in each of the nbox boxes box[k] = {x0, y0, x1, y1} that hold something
 * other than paper or grid in what is drawn so far (rendered once for the count), or -1 each
 * when the rendering fails. */
static void ink_in(const fig *f, const double (*box)[4], size_t nbox, long *ink)
{
    int W = f->F->info.width, H = f->F->info.height;
    cairo_surface_t *img = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
    cairo_t *cr = cairo_create(img);
    cairo_set_source_surface(cr, f->F->rec, 0.0, 0.0);
    cairo_paint(cr);
    cairo_destroy(cr);
    cairo_surface_flush(img);
    const unsigned char *data = cairo_image_surface_get_data(img);
    int stride = cairo_image_surface_get_stride(img);
    for (size_t k = 0; k < nbox; k++) {
        ink[k] = data ? 0 : -1;
        for (int y = clampi((int)box[k][1], 0, H); data && y < clampi((int)box[k][3], 0, H); y++)
            for (int x = clampi((int)box[k][0], 0, W); x < clampi((int)box[k][2], 0, W); x++) {
                const uint32_t *row = (const void *)(data + (size_t)y * (size_t)stride);
                uint32_t r = row[x] >> 16 & 255, g = row[x] >> 8 & 255, b = row[x] & 255;
                ink[k] += !(r == g && g == b && (r == 255 || r == GRID.r));
            }
    }
    cairo_surface_destroy(img);
}

/* The legend of a line plot inside the plot area where it hides the least: in a corner, or
 * just under the first reference line (which often runs along the top). */
void plot_place_legend(fig *f, const legend_entry *e, size_t n, const dfq_plot_refline *refs,
                       size_t nrefs)
{
    if (n == 0)
        return;
    double bw = plot_legend_width(f->cr, e, n), bh = 2 * 5 + (double)n * LEG_ROW;
    const double m = 10;
    double under = nrefs > 0 ? fig_py(f, refs[0].y) + m : f->T + m;
    if (!(under > f->T + m && under + bh < f->B - m))
        under = f->T + m;
    double cand[6][2] = {{f->R - m - bw, f->T + m}, {f->R - m - bw, f->B - m - bh},
                         {f->L + m, f->T + m}, {f->L + m, f->B - m - bh},
                         {f->R - m - bw, under}, {f->L + m, under}};
    double box[6][4];
    for (size_t k = 0; k < 6; k++) {
        box[k][0] = cand[k][0] - 4;
        box[k][1] = cand[k][1] - 4;
        box[k][2] = cand[k][0] + bw + 4;
        box[k][3] = cand[k][1] + bh + 4;
    }
    long ink[6];
    ink_in(f, box, 6, ink);
    size_t best = 0;
    for (size_t k = 1; k < 6; k++)
        if (ink[k] < ink[best])
            best = k;
    plot_draw_legend(f, e, n, cand[best][0], cand[best][1]);
}

/* The layout of a drawn figure, for drawing on it (a figure without axes, an image grid,
 * gets an empty plot area: nothing drawn on it shows). */
static fig fig_of(dfq_plot_figure *F)
{
    const dfq_plot_axes *a = &F->info.axes;
    fig f = {.F = F, .cr = F->cr, .L = (int)a->left, .T = (int)a->top, .R = (int)a->right,
             .B = (int)a->bottom, .x0 = a->x0, .x1 = a->x1, .y0 = a->y0, .y1 = a->y1};
    if (!(a->x1 > a->x0) || !(a->y1 > a->y0)) { /* no axes: a unit range, clipped away */
        f.x1 = f.x0 + 1.0;
        f.y1 = f.y0 + 1.0;
    }
    return f;
}

void dfq_plot_figure_segment(dfq_plot_figure *F, double x0, double y0, double x1, double y1,
                             double width, dfq_plot_color color)
{
    fig f = fig_of(F);
    double lx[2] = {fig_px(&f, x0), fig_px(&f, x1)}, ly[2] = {fig_py(&f, y0), fig_py(&f, y1)};
    cairo_save(F->cr);
    plot_clip_to_plot(&f);
    plot_polyline(F->cr, lx, ly, 2, width, color, 0, 0);
    cairo_restore(F->cr);
}

void dfq_plot_figure_marker(dfq_plot_figure *F, double x, double y, int shape, double size,
                            dfq_plot_color color)
{
    fig f = fig_of(F);
    cairo_save(F->cr);
    plot_clip_to_plot(&f);
    plot_marker(F->cr, fig_px(&f, x), fig_py(&f, y), shape, size, color, 1.0);
    cairo_restore(F->cr);
}

