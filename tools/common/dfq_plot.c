/* dfq_plot.c: the figures of dfq_plot.h drawn with cairo: line plots and learning curves,
 * scatter plots, heat maps and image grids. A figure is drawn once on a cairo recording
 * surface and replayed onto a PNG image and an SVG document, so both show the same strokes. */
#include "dfq_plot.h"

#include <cairo-svg.h>
#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

/* ---- the figure: a recording surface and what was drawn on it ---------------------------- */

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

static int figure_create(dfq_plot_figure **out)
{
    dfq_plot_figure *f = dfq_calloc(1, sizeof *f);
    if (!f)
        return DFQ_ERR_NOMEM;
    f->rec = cairo_recording_surface_create(CAIRO_CONTENT_COLOR, NULL);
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
static int figure_finish(dfq_plot_figure *f, int rc, dfq_plot_figure **out)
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
static int write_and_destroy(dfq_plot_figure *f, int rc, const char *path)
{
    if (rc == DFQ_OK)
        rc = dfq_plot_figure_write(f, path);
    dfq_plot_figure_destroy(f);
    return rc;
}

/* ---- drawing ----------------------------------------------------------------------------- */

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static double clamp01(double v)
{
    return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}

static void set_color(cairo_t *cr, dfq_plot_color k, double alpha)
{
    cairo_set_source_rgba(cr, k.r / 255.0, k.g / 255.0, k.b / 255.0, alpha);
}

static void fill_rect(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k,
                      double alpha)
{
    set_color(cr, k, alpha);
    cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
    cairo_fill(cr);
}

/* A one-pixel line from (x0, y0) to (x1, y1) on pixel centres: crisp in the PNG. */
static void hairline(cairo_t *cr, double x0, double y0, double x1, double y1, dfq_plot_color k)
{
    set_color(cr, k, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_SQUARE);
    cairo_move_to(cr, x0 + 0.5, y0 + 0.5);
    cairo_line_to(cr, x1 + 0.5, y1 + 0.5);
    cairo_stroke(cr);
}

/* Strokes the polyline through (x[i], y[i]), i < n; non-finite points break it. dash > 0:
 * dashes of `dash` pixels with gaps of `gap`, butt ends; otherwise round joins and ends. */
static void polyline(cairo_t *cr, const double *x, const double *y, size_t n, double width,
                     dfq_plot_color k, double dash, double gap)
{
    set_color(cr, k, 1.0);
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
static void marker(cairo_t *cr, double x, double y, int shape, double size, dfq_plot_color k,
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
    set_color(cr, k, alpha);
    cairo_fill(cr);
}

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

static void text_font(cairo_t *cr, int flags)
{
    int title = (flags & T_TITLE) != 0;
    cairo_select_font_face(cr, FONT_FAMILY, CAIRO_FONT_SLANT_NORMAL,
                           title ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, title ? TITLE_SIZE : FONT_SIZE);
}

/* The advance width in pixels of one line of UTF-8 text. */
static double text_width(cairo_t *cr, const char *s, int flags)
{
    text_font(cr, flags);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s, &e);
    return e.x_advance;
}

static void text(cairo_t *cr, double x, double y, const char *s, dfq_plot_color k, int flags)
{
    double w = text_width(cr, s, flags);
    double cap = CAP * (flags & T_TITLE ? TITLE_SIZE : FONT_SIZE);
    double dx = flags & T_CENTER ? -w / 2 : flags & T_RIGHT ? -w : 0.0;
    double dy = flags & T_BASELINE ? 0.0 : flags & T_MIDDLE ? cap / 2 : cap;
    cairo_save(cr);
    cairo_translate(cr, x, y);
    if (flags & T_ROTATE)
        cairo_rotate(cr, -PI / 2.0);
    cairo_move_to(cr, dx, dy);
    set_color(cr, k, 1.0);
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

/* Data range [*lo, *hi] widened by the fraction pad on each side; an empty range opens up. */
static void pad_range(double *lo, double *hi, double pad)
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
static void axis_ranges(const dfq_plot_opts *o, double *x0, double *x1, double *y0, double *y1,
                        double xpad, double ypad)
{
    if (o && o->xmin < o->xmax) {
        *x0 = o->xmin;
        *x1 = o->xmax;
    } else {
        pad_range(x0, x1, xpad);
    }
    if (o && o->ymin < o->ymax) {
        *y0 = o->ymin;
        *y1 = o->ymax;
    } else {
        pad_range(y0, y1, ypad);
    }
}

static void widen(double *lo, double *hi, double v)
{
    if (isfinite(v)) {
        *lo = fmin(*lo, v);
        *hi = fmax(*hi, v);
    }
}

static double max_label_width(cairo_t *cr, const double *t, size_t n, double step)
{
    double w = 0.0;
    for (size_t i = 0; i < n; i++) {
        char buf[64];
        dfq_plot_format_tick(buf, sizeof buf, t[i], step);
        w = fmax(w, text_width(cr, buf, 0));
    }
    return w;
}

/* Creates a figure with data range [x0, x1] x [y0, y1], lays it out and paints it white.
 * extra_right: pixels reserved right of the plot (a key or colour bar). aspect > 0: the plot
 * area's width / height; the picture's width follows from it unless opts fixes it. */
static int fig_create(fig *f, const dfq_plot_opts *o, double x0, double x1, double y0, double y1,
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
    int rc = figure_create(&f->F);
    if (rc < 0)
        return rc;
    f->cr = f->F->cr;
    dfq_plot_info *in = &f->F->info;
    size_t ymax_ticks = (size_t)clampi(ph / 55, 3, 10);
    in->nyticks = dfq_plot_nice_ticks(y0, y1, ymax_ticks, in->yticks, DFQ_PLOT_MAX_TICKS,
                                      &f->ystep);
    int left = 14 + (o->ylabel ? LINE_H + 8 : 0) +
               (int)ceil(max_label_width(f->cr, in->yticks, in->nyticks, f->ystep)) + LABEL_GAP +
               TICK_LEN;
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
    fill_rect(f->cr, 0, 0, W, H, WHITE, 1.0);
    return DFQ_OK;
}

static double fig_px(const fig *f, double x)
{
    return f->L + (x - f->x0) / (f->x1 - f->x0) * (f->R - f->L);
}

static double fig_py(const fig *f, double y)
{
    return f->B - (y - f->y0) / (f->y1 - f->y0) * (f->B - f->T);
}

static void clip_to_plot(const fig *f)
{
    cairo_rectangle(f->cr, f->L, f->T, f->R - f->L, f->B - f->T);
    cairo_clip(f->cr);
}

static void fig_grid(fig *f)
{
    if (f->o->no_grid)
        return;
    const dfq_plot_info *in = &f->F->info;
    for (size_t i = 0; i < in->nxticks; i++) {
        int px = (int)floor(fig_px(f, in->xticks[i]));
        if (px > f->L && px < f->R - 1)
            hairline(f->cr, px, f->T, px, f->B - 1, GRID);
    }
    for (size_t i = 0; i < in->nyticks; i++) {
        int py = (int)floor(fig_py(f, in->yticks[i]));
        if (py > f->T && py < f->B - 1)
            hairline(f->cr, f->L, py, f->R - 1, py, GRID);
    }
}

/* The frame around the plot area, ticks and their labels, axis labels and the title. */
static void fig_frame(fig *f)
{
    cairo_t *cr = f->cr;
    const dfq_plot_opts *o = f->o;
    const dfq_plot_info *in = &f->F->info;
    cairo_reset_clip(cr);
    set_color(cr, INK, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, f->L - 0.5, f->T - 0.5, f->R - f->L + 1, f->B - f->T + 1);
    cairo_stroke(cr);
    char buf[64];
    for (size_t i = 0; i < in->nxticks; i++) {
        int px = clampi((int)floor(fig_px(f, in->xticks[i])), f->L, f->R - 1);
        hairline(cr, px, f->B + 1, px, f->B + TICK_LEN, INK);
        dfq_plot_format_tick(buf, sizeof buf, in->xticks[i], f->xstep);
        text(cr, px + 0.5, f->B + 1 + TICK_LEN + LABEL_GAP, buf, INK, T_CENTER);
    }
    int label_right = f->L - 1 - TICK_LEN - LABEL_GAP;
    for (size_t i = 0; i < in->nyticks; i++) {
        int py = clampi((int)floor(fig_py(f, in->yticks[i])), f->T, f->B - 1);
        hairline(cr, f->L - 1 - TICK_LEN, py, f->L - 2, py, INK);
        dfq_plot_format_tick(buf, sizeof buf, in->yticks[i], f->ystep);
        text(cr, label_right, py + 0.5, buf, INK, T_RIGHT | T_MIDDLE);
    }
    double cx = (f->L + f->R) / 2.0, cy = (f->T + f->B) / 2.0;
    if (o->xlabel)
        text(cr, cx, f->B + 1 + TICK_LEN + LABEL_GAP + FONT_CAP + 12, o->xlabel, INK, T_CENTER);
    if (o->ylabel)
        text(cr, 14, cy, o->ylabel, INK, T_ROTATE | T_CENTER);
    if (o->title)
        text(cr, cx, 18, o->title, INK, T_CENTER | T_TITLE);
}

enum { LEG_LINE, LEG_DASH, LEG_BAND, LEG_MARKER, LEG_LINE_MARKER };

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

static double legend_width(cairo_t *cr, const legend_entry *e, size_t n)
{
    double tw = 0.0;
    for (size_t i = 0; i < n; i++)
        tw = fmax(tw, text_width(cr, e[i].label, 0));
    return LEG_PAD + LEG_SWATCH + 8 + ceil(tw) + LEG_PAD;
}

/* Draws a legend box with its top-left corner at (x, y). */
static void draw_legend(fig *f, const legend_entry *e, size_t n, double x, double y)
{
    if (n == 0)
        return;
    cairo_t *cr = f->cr;
    double bw = legend_width(cr, e, n), bh = 2 * 5 + (double)n * LEG_ROW;
    cairo_reset_clip(cr);
    fill_rect(cr, x, y, x + bw, y + bh, WHITE, 0.9);
    set_color(cr, (dfq_plot_color){200, 200, 200}, 1.0);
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
            polyline(cr, lx, ly, 2, 2.0, e[i].color, 0, 0);
            if (e[i].kind == LEG_LINE_MARKER)
                marker(cr, (sx0 + sx1) / 2, cy, DFQ_PLOT_CIRCLE, 7, e[i].color, 1.0);
            break;
        case LEG_DASH:
            polyline(cr, lx, ly, 2, 1.5, e[i].color, 6, 4);
            break;
        case LEG_BAND:
            fill_rect(cr, sx0, cy - 5.5, sx1, cy + 5.5, e[i].color, BAND_ALPHA);
            break;
        default:
            marker(cr, (sx0 + sx1) / 2, cy, e[i].shape, 8, e[i].color, 1.0);
        }
        text(cr, sx1 + 8, cy, e[i].label, INK, T_MIDDLE);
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
                uint32_t p = ((const uint32_t *)(const void *)(data + (size_t)y * (size_t)stride))[x];
                uint32_t r = p >> 16 & 255, g = p >> 8 & 255, b = p & 255;
                ink[k] += !(r == g && g == b && (r == 255 || r == GRID.r));
            }
    }
    cairo_surface_destroy(img);
}

/* The legend of a line plot inside the plot area where it hides the least: in a corner, or
 * just under the first reference line (which often runs along the top). */
static void place_legend(fig *f, const legend_entry *e, size_t n, const dfq_plot_refline *refs,
                         size_t nrefs)
{
    if (n == 0)
        return;
    double bw = legend_width(f->cr, e, n), bh = 2 * 5 + (double)n * LEG_ROW;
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
    draw_legend(f, e, n, cand[best][0], cand[best][1]);
}

/* The layout of a drawn figure, for drawing on it. */
static fig fig_of(dfq_plot_figure *F)
{
    const dfq_plot_axes *a = &F->info.axes;
    fig f = {.F = F, .cr = F->cr, .L = (int)a->left, .T = (int)a->top, .R = (int)a->right,
             .B = (int)a->bottom, .x0 = a->x0, .x1 = a->x1, .y0 = a->y0, .y1 = a->y1};
    return f;
}

void dfq_plot_figure_segment(dfq_plot_figure *F, double x0, double y0, double x1, double y1,
                             double width, dfq_plot_color color)
{
    fig f = fig_of(F);
    double lx[2] = {fig_px(&f, x0), fig_px(&f, x1)}, ly[2] = {fig_py(&f, y0), fig_py(&f, y1)};
    cairo_save(F->cr);
    clip_to_plot(&f);
    polyline(F->cr, lx, ly, 2, width, color, 0, 0);
    cairo_restore(F->cr);
}

void dfq_plot_figure_marker(dfq_plot_figure *F, double x, double y, int shape, double size,
                            dfq_plot_color color)
{
    fig f = fig_of(F);
    cairo_save(F->cr);
    clip_to_plot(&f);
    marker(F->cr, fig_px(&f, x), fig_py(&f, y), shape, size, color, 1.0);
    cairo_restore(F->cr);
}


/* ---- line plots and learning curves ------------------------------------------------------ */

/* Shades the band of a series: one polygon per run of finite points. */
static void draw_band(fig *f, const dfq_plot_series *s)
{
    size_t i = 0;
    while (i < s->n) {
        while (i < s->n && !(isfinite(s->x[i]) && isfinite(s->lo[i]) && isfinite(s->hi[i])))
            i++;
        size_t start = i;
        while (i < s->n && isfinite(s->x[i]) && isfinite(s->lo[i]) && isfinite(s->hi[i]))
            i++;
        if (i - start < 2)
            continue;
        for (size_t k = start; k < i; k++) /* upper edge forwards, lower edge backwards */
            cairo_line_to(f->cr, fig_px(f, s->x[k]), fig_py(f, s->hi[k]));
        for (size_t k = i; k-- > start;)
            cairo_line_to(f->cr, fig_px(f, s->x[k]), fig_py(f, s->lo[k]));
        cairo_close_path(f->cr);
        set_color(f->cr, s->color, BAND_ALPHA);
        cairo_fill(f->cr);
    }
}

/* The line of one series (and its markers); counts the finite points drawn. */
static void draw_series(fig *f, const dfq_plot_series *S, double *xs, double *ys)
{
    for (size_t i = 0; i < S->n; i++) {
        int ok = isfinite(S->x[i]) && isfinite(S->y[i]);
        xs[i] = ok ? fig_px(f, S->x[i]) : NAN;
        ys[i] = ok ? fig_py(f, S->y[i]) : NAN;
        f->F->info.points += (size_t)ok;
    }
    double w = S->width > 0.0 ? S->width : 2.0;
    polyline(f->cr, xs, ys, S->n, w, S->color, S->dashed ? 8 : 0, 5);
    if (S->markers)
        for (size_t i = 0; i < S->n; i++)
            marker(f->cr, xs[i], ys[i], DFQ_PLOT_CIRCLE, 2.5 * w + 2, S->color, 1.0);
}

/* The legend entries of the series and reference lines; returns their number. */
static size_t line_legend(legend_entry *leg, const dfq_plot_series *series, size_t nseries,
                          const dfq_plot_refline *refs, size_t nrefs)
{
    size_t n = 0;
    for (size_t s = 0; s < nseries; s++) {
        if (series[s].label) {
            int kind = series[s].markers  ? LEG_LINE_MARKER
                       : series[s].dashed ? LEG_DASH
                                          : LEG_LINE;
            leg[n++] = (legend_entry){kind, series[s].color, DFQ_PLOT_CIRCLE, series[s].label};
        }
        if (series[s].lo && series[s].band_label)
            leg[n++] = (legend_entry){LEG_BAND, series[s].color, 0, series[s].band_label};
    }
    for (size_t r = 0; r < nrefs; r++)
        if (refs[r].label && isfinite(refs[r].y))
            leg[n++] = (legend_entry){LEG_DASH, refs[r].color, 0, refs[r].label};
    return n;
}

int dfq_plot_draw_lines(dfq_plot_figure **out, const dfq_plot_series *series, size_t nseries,
                        const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if ((nseries > 0 && !series) || (nrefs > 0 && !refs))
        return DFQ_ERR_INVALID;
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    size_t maxn = 0;
    for (size_t s = 0; s < nseries; s++) {
        const dfq_plot_series *S = &series[s];
        if (S->n > 0 && (!S->x || !S->y || (!S->lo) != (!S->hi)))
            return DFQ_ERR_INVALID;
        maxn = S->n > maxn ? S->n : maxn;
        for (size_t i = 0; i < S->n; i++) {
            if (!isfinite(S->x[i]))
                continue;
            widen(&x0, &x1, S->x[i]);
            widen(&y0, &y1, S->y[i]);
            if (S->lo) {
                widen(&y0, &y1, S->lo[i]);
                widen(&y0, &y1, S->hi[i]);
            }
        }
    }
    for (size_t r = 0; r < nrefs; r++)
        widen(&y0, &y1, refs[r].y);
    axis_ranges(opts, &x0, &x1, &y0, &y1, 0.03, 0.06);
    double *xs = dfq_alloc((maxn + 1) * sizeof *xs), *ys = dfq_alloc((maxn + 1) * sizeof *ys);
    legend_entry *leg = dfq_alloc((2 * nseries + nrefs + 1) * sizeof *leg);
    fig f;
    int rc = !xs || !ys || !leg ? DFQ_ERR_NOMEM
                                : fig_create(&f, opts, x0, x1, y0, y1, 800, 520, 0, 0.0);
    if (rc == DFQ_OK) {
        fig_grid(&f);
        clip_to_plot(&f);
        for (size_t s = 0; s < nseries; s++)
            if (series[s].lo)
                draw_band(&f, &series[s]);
        for (size_t r = 0; r < nrefs; r++) {
            double lx[2] = {f.L, f.R}, ly[2];
            ly[0] = ly[1] = floor(fig_py(&f, refs[r].y)) + 0.5;
            polyline(f.cr, lx, ly, 2, 1.5, refs[r].color, 7, 4);
        }
        for (size_t s = 0; s < nseries; s++)
            draw_series(&f, &series[s], xs, ys);
        cairo_reset_clip(f.cr);
        place_legend(&f, leg, line_legend(leg, series, nseries, refs, nrefs), refs, nrefs);
        fig_frame(&f);
        rc = figure_finish(f.F, rc, out);
    }
    dfq_free(xs);
    dfq_free(ys);
    dfq_free(leg);
    return rc;
}

int dfq_plot_lines(const char *path, const dfq_plot_series *series, size_t nseries,
                   const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_lines(&f, series, nseries, refs, nrefs, opts);
    return write_and_destroy(f, rc, path);
}

/* Sorts a[0..n) ascending (shell sort: no allocation, inputs of a few thousand). */
static void sort_doubles(double *a, size_t n)
{
    static const size_t gaps[] = {701, 301, 132, 57, 23, 10, 4, 1};
    for (size_t g = 0; g < sizeof gaps / sizeof gaps[0]; g++)
        for (size_t i = gaps[g]; i < n; i++) {
            double v = a[i];
            size_t j = i;
            for (; j >= gaps[g] && a[j - gaps[g]] > v; j -= gaps[g])
                a[j] = a[j - gaps[g]];
            a[j] = v;
        }
}

int dfq_plot_curve_stats(const dfq_plot_run *runs, size_t nruns, double *x, double *mean,
                         double *sd, size_t *count, size_t cap, size_t *n)
{
    if (!n || (nruns > 0 && !runs) || !x || !mean || !sd)
        return DFQ_ERR_INVALID;
    *n = 0;
    size_t m = 0;
    for (size_t r = 0; r < nruns; r++) {
        if (runs[r].n > 0 && (!runs[r].x || !runs[r].y))
            return DFQ_ERR_INVALID;
        for (size_t i = 0; i < runs[r].n; i++)
            if (isfinite(runs[r].x[i]) && isfinite(runs[r].y[i])) {
                if (m == cap)
                    return DFQ_ERR_SIZE;
                x[m++] = runs[r].x[i];
            }
    }
    if (m == 0)
        return DFQ_ERR_EMPTY;
    sort_doubles(x, m);
    size_t u = 0;
    for (size_t i = 0; i < m; i++)
        if (u == 0 || x[i] != x[u - 1])
            x[u++] = x[i];
    size_t *cnt = count ? count : dfq_alloc(u * sizeof *cnt);
    if (!cnt)
        return DFQ_ERR_NOMEM;
    for (size_t k = 0; k < u; k++) {
        mean[k] = sd[k] = 0.0;
        cnt[k] = 0;
    }
    /* Two passes (sums, then squared deviations from the mean), each point found in x by
     * binary search. */
    for (int pass = 0; pass < 2; pass++) {
        for (size_t r = 0; r < nruns; r++)
            for (size_t i = 0; i < runs[r].n; i++) {
                double xi = runs[r].x[i], yi = runs[r].y[i];
                if (!isfinite(xi) || !isfinite(yi))
                    continue;
                size_t a = 0, b = u; /* x[a] <= xi < x[b] */
                while (b - a > 1) {
                    size_t mid = a + (b - a) / 2;
                    if (x[mid] <= xi)
                        a = mid;
                    else
                        b = mid;
                }
                if (pass == 0) {
                    mean[a] += yi;
                    cnt[a]++;
                } else {
                    sd[a] += (yi - mean[a]) * (yi - mean[a]);
                }
            }
        for (size_t k = 0; k < u; k++) {
            if (pass == 0)
                mean[k] /= (double)cnt[k];
            else
                sd[k] = cnt[k] > 1 ? sqrt(sd[k] / (double)(cnt[k] - 1)) : 0.0;
        }
    }
    if (cnt != count)
        dfq_free(cnt);
    *n = u;
    return DFQ_OK;
}


int dfq_plot_draw_learning_curve(dfq_plot_figure **out, const dfq_plot_run *runs, size_t nruns,
                                 double reference, const char *ref_label,
                                 const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (nruns == 0 || !runs)
        return DFQ_ERR_INVALID;
    size_t total = 0;
    for (size_t r = 0; r < nruns; r++)
        total += runs[r].n;
    if (total == 0)
        return DFQ_ERR_EMPTY;
    double *buf = dfq_alloc(5 * total * sizeof *buf);
    if (!buf)
        return DFQ_ERR_NOMEM;
    double *x = buf, *mean = buf + total, *sd = buf + 2 * total, *lo = buf + 3 * total,
           *hi = buf + 4 * total;
    size_t n;
    int rc = dfq_plot_curve_stats(runs, nruns, x, mean, sd, NULL, total, &n);
    if (rc == DFQ_OK) {
        for (size_t i = 0; i < n; i++) {
            lo[i] = mean[i] - sd[i];
            hi[i] = mean[i] + sd[i];
        }
        char label[64], reflabel[64];
        if (nruns > 1)
            snprintf(label, sizeof label, "mean of %zu runs", nruns);
        else
            snprintf(label, sizeof label, "greedy evaluation");
        dfq_plot_series s = {x, mean, nruns > 1 ? lo : NULL, nruns > 1 ? hi : NULL, n, label,
                             "\xc2\xb1" "1 s.d.", dfq_plot_palette(0), 2.0, 0, 0};
        if (!ref_label) {
            char num[32];
            snprintf(num, sizeof num, "%g", reference);
            snprintf(reflabel, sizeof reflabel, "optimum %s%s", reference < 0 ? "\xe2\x88\x92" : "",
                     num[0] == '-' ? num + 1 : num);
            ref_label = reflabel;
        }
        dfq_plot_refline ref = {reference, ref_label, {60, 60, 60}};
        rc = dfq_plot_draw_lines(out, &s, 1, &ref, isnan(reference) ? 0 : 1, opts);
    }
    dfq_free(buf);
    return rc;
}

int dfq_plot_learning_curve(const char *path, const dfq_plot_run *runs, size_t nruns,
                            double reference, const char *ref_label, const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_learning_curve(&f, runs, nruns, reference, ref_label, opts);
    return write_and_destroy(f, rc, path);
}

/* ---- scatter plots ----------------------------------------------------------------------- */

#define KEY_CELL 18
#define KEY_NOTE "(row 0 at the bottom)"

/* The key of a tiling: a cols x rows grid with each tile's marker, row 0 at the bottom. */
static void draw_tile_key(fig *f, double x, double y, int cols, int rows)
{
    cairo_t *cr = f->cr;
    dfq_plot_color line = {205, 205, 205};
    text(cr, x + cols * KEY_CELL / 2.0, y, "tile = class", INK, T_CENTER);
    double gy = y + LINE_H + 4;
    for (int i = 0; i <= cols; i++)
        hairline(cr, x + i * KEY_CELL, gy, x + i * KEY_CELL, gy + rows * KEY_CELL, line);
    for (int j = 0; j <= rows; j++)
        hairline(cr, x, gy + j * KEY_CELL, x + cols * KEY_CELL, gy + j * KEY_CELL, line);
    for (int r = 0; r < rows; r++)
        for (int col = 0; col < cols; col++) {
            double cx = x + col * KEY_CELL, cy = gy + (rows - 1 - r) * KEY_CELL;
            dfq_plot_color k;
            int shape;
            dfq_plot_tile_style(r * cols + col, cols, &k, &shape);
            marker(cr, cx + KEY_CELL / 2.0 + 0.5, cy + KEY_CELL / 2.0 + 0.5, shape, 9, k, 1.0);
        }
    char buf[16];
    for (int i = 0; i < cols; i++) {
        snprintf(buf, sizeof buf, "%d", i);
        text(cr, x + i * KEY_CELL + KEY_CELL / 2.0 + 0.5, gy + rows * KEY_CELL + 5, buf, INK,
             T_CENTER);
    }
    for (int j = 0; j < rows; j++) {
        snprintf(buf, sizeof buf, "%d", j);
        text(cr, x - 4, gy + (rows - 1 - j) * KEY_CELL + KEY_CELL / 2.0 + 0.5, buf, INK,
             T_RIGHT | T_MIDDLE);
    }
    double ty = gy + rows * KEY_CELL + 5 + LINE_H + 2;
    text(cr, x + cols * KEY_CELL / 2.0, ty, "column", INK, T_CENTER);
    text(cr, x + cols * KEY_CELL / 2.0, ty + LINE_H, KEY_NOTE, INK, T_CENTER);
    f->F->info.legend += (size_t)(cols * rows);
}

#define MAX_LIST_CLASSES 12

/* The key beside a scatter plot: the tiling's, or a list of up to 12 classes. */
static void scatter_key(fig *f, int tile_cols, int tile_rows, int list, int maxcls)
{
    double kx = f->R + 30;
    if (tile_cols > 0 && tile_rows > 0) {
        double cw = text_width(f->cr, KEY_NOTE, 0), kw = tile_cols * KEY_CELL;
        draw_tile_key(f, kx + (cw > kw ? (cw - kw) / 2 : 0) + 8, f->T, tile_cols, tile_rows);
    } else if (list) {
        legend_entry leg[MAX_LIST_CLASSES];
        char names[MAX_LIST_CLASSES][24];
        for (int k = 0; k <= maxcls; k++) {
            snprintf(names[k], sizeof names[k], "class %d", k);
            leg[k] = (legend_entry){LEG_MARKER, dfq_plot_palette((size_t)k), DFQ_PLOT_CIRCLE,
                                    names[k]};
        }
        draw_legend(f, leg, (size_t)maxcls + 1, kx, f->T);
    }
}

int dfq_plot_draw_scatter(dfq_plot_figure **out, const double *x, const double *y, const int *cls,
                          size_t n, int tile_cols, int tile_rows, const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (n > 0 && (!x || !y))
        return DFQ_ERR_INVALID;
    int tiling = tile_cols > 0 && tile_rows > 0;
    if (tiling && (tile_cols > 64 || tile_rows > 64))
        return DFQ_ERR_INVALID;
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    int maxcls = -1;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]) || (cls && cls[i] < 0))
            continue;
        widen(&x0, &x1, x[i]);
        widen(&y0, &y1, y[i]);
        if (cls && cls[i] > maxcls)
            maxcls = cls[i];
    }
    axis_ranges(opts, &x0, &x1, &y0, &y1, 0.04, 0.04);
    int list = !tiling && cls && maxcls >= 0 && maxcls < MAX_LIST_CLASSES;
    /* the key's width, measured with the figure's font on a scratch figure */
    dfq_plot_figure *scratch;
    int rc = figure_create(&scratch);
    if (rc < 0)
        return rc;
    double extra = 0.0;
    if (tiling)
        extra = 36 + fmax(tile_cols * KEY_CELL + 1, text_width(scratch->cr, KEY_NOTE, 0));
    else if (list)
        extra = 30 + legend_width(scratch->cr, &(legend_entry){0, BLACK, 0, "class 10"}, 1);
    dfq_plot_figure_destroy(scratch);
    fig f;
    rc = fig_create(&f, opts, x0, x1, y0, y1, 0, 600, extra, 1.0);
    if (rc < 0)
        return rc;
    fig_grid(&f);
    clip_to_plot(&f);
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]) || (cls && cls[i] < 0))
            continue;
        dfq_plot_color k = dfq_plot_palette(0);
        int shape = DFQ_PLOT_CIRCLE;
        if (tiling && cls)
            dfq_plot_tile_style(cls[i], tile_cols, &k, &shape);
        else if (cls)
            k = dfq_plot_palette((size_t)cls[i]);
        marker(f.cr, fig_px(&f, x[i]), fig_py(&f, y[i]), shape, 7, k, 0.85);
        f.F->info.points++;
    }
    cairo_reset_clip(f.cr);
    scatter_key(&f, tile_cols, tile_rows, list, maxcls);
    fig_frame(&f);
    return figure_finish(f.F, DFQ_OK, out);
}

int dfq_plot_scatter(const char *path, const double *x, const double *y, const int *cls, size_t n,
                     int tile_cols, int tile_rows, const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_scatter(&f, x, y, cls, n, tile_cols, tile_rows, opts);
    return write_and_destroy(f, rc, path);
}

/* ---- heat maps --------------------------------------------------------------------------- */

#define BAR_W 18
#define NO_DATA "no data"

/* The cells of a heat map, row 0 at the bottom, as rectangles (runs of equal colour in a row
 * merged; without anti-aliasing, so that each pixel takes the colour of the cell under its
 * centre and neighbouring cells leave no seam); counts cells with and without data. */
static void heat_cells(fig *f, const double *v, size_t rows, size_t cols, int cmap, double vmin,
                       double vmax)
{
    cairo_t *cr = f->cr;
    dfq_plot_info *in = &f->F->info;
    double cw = (double)(f->R - f->L) / (double)cols, ch = (double)(f->B - f->T) / (double)rows;
    cairo_save(cr);
    cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
    for (size_t r = 0; r < rows; r++) {
        size_t start = 0;
        dfq_plot_color run = BLACK;
        for (size_t c = 0; c <= cols; c++) {
            dfq_plot_color k = BLACK;
            if (c < cols) {
                double val = v[r * cols + c];
                int ok = isfinite(val);
                if (ok)
                    k = dfq_plot_colormap(cmap, (val - vmin) / (vmax - vmin));
                in->points += (size_t)ok;
                in->missing += (size_t)!ok;
            }
            if (c > 0 && (c == cols || k.r != run.r || k.g != run.g || k.b != run.b)) {
                double y1 = f->B - (double)r * ch;
                fill_rect(cr, f->L + (double)start * cw, y1 - ch, f->L + (double)c * cw, y1, run,
                          1.0);
                start = c;
            }
            run = c == 0 || c == start ? k : run;
        }
    }
    cairo_restore(cr);
}

/* The colour bar right of the plot: the full height of the plot, less a "no data" swatch. */
static void colour_bar(fig *f, int cmap, const double *bt, size_t nbt, double bstep,
                       double bar_text, const char *bar_label)
{
    cairo_t *cr = f->cr;
    const dfq_plot_info *in = &f->F->info;
    int missing = in->missing > 0;
    double bx = f->R + 26, bt0 = f->T, bb = missing ? f->B - 26 : f->B;
    cairo_pattern_t *grad = cairo_pattern_create_linear(0.0, bb, 0.0, bt0);
    for (int i = 0; i <= 32; i++) {
        dfq_plot_color k = dfq_plot_colormap(cmap, i / 32.0);
        cairo_pattern_add_color_stop_rgb(grad, i / 32.0, k.r / 255.0, k.g / 255.0, k.b / 255.0);
    }
    cairo_rectangle(cr, bx, bt0, BAR_W, bb - bt0);
    cairo_set_source(cr, grad);
    cairo_fill(cr);
    cairo_pattern_destroy(grad);
    set_color(cr, INK, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, bx - 0.5, bt0 - 0.5, BAR_W + 1, bb - bt0 + 1);
    cairo_stroke(cr);
    char buf[64];
    for (size_t i = 0; i < nbt; i++) {
        double t = (bt[i] - in->vmin) / (in->vmax - in->vmin);
        int py = clampi((int)floor(bb - t * (bb - bt0)), (int)bt0, (int)bb - 1);
        hairline(cr, bx + BAR_W + 1, py, bx + BAR_W + TICK_LEN, py, INK);
        dfq_plot_format_tick(buf, sizeof buf, bt[i], bstep);
        text(cr, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP, py + 0.5, buf, INK, T_MIDDLE);
    }
    if (missing) {
        fill_rect(cr, bx, f->B - 12, bx + BAR_W, f->B, BLACK, 1.0);
        set_color(cr, INK, 1.0);
        cairo_rectangle(cr, bx - 0.5, f->B - 12.5, BAR_W + 1, 13);
        cairo_stroke(cr);
        text(cr, bx + BAR_W + 1 + LABEL_GAP, f->B - 6, NO_DATA, INK, T_MIDDLE);
    }
    if (bar_label)
        text(cr, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP + bar_text + 10 + FONT_CAP,
             (bt0 + bb) / 2, bar_label, INK, T_ROTATE | T_CENTER);
}

/* The colour scale of a heat map: the finite values' range, or that of opts; *missing: 1 if a
 * cell has no data. */
static void heat_scale(const double *v, size_t cells, const dfq_plot_opts *opts, double *vmin,
                       double *vmax, int *missing)
{
    *vmin = INFINITY;
    *vmax = -INFINITY;
    *missing = 0;
    for (size_t i = 0; i < cells; i++) {
        if (isfinite(v[i]))
            widen(vmin, vmax, v[i]);
        else
            *missing = 1;
    }
    if (opts && opts->vmin < opts->vmax) {
        *vmin = opts->vmin;
        *vmax = opts->vmax;
    } else if (*vmin > *vmax) { /* no data at all */
        *vmin = 0.0;
        *vmax = 1.0;
    } else if (*vmin == *vmax) {
        pad_range(vmin, vmax, 0.0);
    }
}

int dfq_plot_draw_heatmap(dfq_plot_figure **out, const double *v, size_t rows, size_t cols,
                          const double *extent, int cmap, const char *bar_label,
                          const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!v || rows == 0 || cols == 0 || rows > 16384 || cols > 16384)
        return DFQ_ERR_INVALID;
    double ex[4] = {0.0, (double)cols, 0.0, (double)rows};
    if (extent)
        memcpy(ex, extent, sizeof ex);
    if (!(ex[1] > ex[0]) || !(ex[3] > ex[2]) || !isfinite(ex[0] + ex[1] + ex[2] + ex[3]))
        return DFQ_ERR_INVALID;
    double vmin, vmax;
    int missing;
    heat_scale(v, rows * cols, opts, &vmin, &vmax, &missing);
    /* The colour bar's ticks, so that the space for their labels can be reserved. */
    int H = opts && opts->height > 0 ? opts->height : 560;
    double bt[DFQ_PLOT_MAX_TICKS], bstep;
    size_t nbt = dfq_plot_nice_ticks(vmin, vmax, (size_t)clampi((H - 100) / 55, 3, 10), bt,
                                     DFQ_PLOT_MAX_TICKS, &bstep);
    dfq_plot_figure *scratch;
    int rc = figure_create(&scratch);
    if (rc < 0)
        return rc;
    double bar_text = max_label_width(scratch->cr, bt, nbt, bstep);
    if (missing)
        bar_text = fmax(bar_text, text_width(scratch->cr, NO_DATA, 0) - TICK_LEN);
    dfq_plot_figure_destroy(scratch);
    double extra = 26 + BAR_W + TICK_LEN + LABEL_GAP + bar_text + (bar_label ? 12 + LINE_H : 0);
    double aspect = clampd((ex[1] - ex[0]) / (ex[3] - ex[2]), 0.25, 4.0);
    fig f;
    rc = fig_create(&f, opts, ex[0], ex[1], ex[2], ex[3], 0, H, extra, aspect);
    if (rc < 0)
        return rc;
    f.F->info.vmin = vmin;
    f.F->info.vmax = vmax;
    heat_cells(&f, v, rows, cols, cmap, vmin, vmax);
    fig_frame(&f);
    colour_bar(&f, cmap, bt, nbt, bstep, bar_text, bar_label);
    return figure_finish(f.F, DFQ_OK, out);
}

int dfq_plot_heatmap(const char *path, const double *v, size_t rows, size_t cols,
                     const double *extent, int cmap, const char *bar_label,
                     const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_heatmap(&f, v, rows, cols, extent, cmap, bar_label, opts);
    return write_and_destroy(f, rc, path);
}

/* ---- image grids ------------------------------------------------------------------------- */

/* One grey image im[h][w] of a grid as an RGB24 image magnified scale times (each pixel a
 * scale x scale block: the SVG embeds it at its size, so no viewer blurs it). */
static cairo_surface_t *grey_image(const float *im, size_t h, size_t w, int scale)
{
    int W = (int)w * scale, H = (int)h * scale;
    cairo_surface_t *img = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
    if (cairo_surface_status(img) != CAIRO_STATUS_SUCCESS)
        return img;
    cairo_surface_flush(img);
    unsigned char *data = cairo_image_surface_get_data(img);
    int stride = cairo_image_surface_get_stride(img);
    for (int y = 0; y < H; y++) {
        uint32_t *row = (uint32_t *)(void *)(data + (size_t)y * (size_t)stride);
        for (int x = 0; x < W; x++) {
            float val = im[(size_t)(y / scale) * w + (size_t)(x / scale)];
            uint32_t g = (uint32_t)lround(255.0 * clamp01(isnan(val) ? 0.0 : (double)val));
            row[x] = g << 16 | g << 8 | g;
        }
    }
    cairo_surface_mark_dirty(img);
    return img;
}

int dfq_plot_draw_image_grid(dfq_plot_figure **out, const float *img, size_t n, size_t h, size_t w,
                             size_t cols, int scale, int spacing, uint8_t background)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!img || n == 0 || h == 0 || w == 0 || cols == 0 || scale < 1 || spacing < 0)
        return DFQ_ERR_INVALID;
    if (cols > n)
        cols = n;
    size_t grid_rows = (n + cols - 1) / cols;
    double W = (double)spacing + (double)cols * ((double)w * scale + spacing);
    double H = (double)spacing + (double)grid_rows * ((double)h * scale + spacing);
    if (W > CANVAS_MAX || H > CANVAS_MAX)
        return DFQ_ERR_INVALID;
    dfq_plot_figure *F;
    int rc = figure_create(&F);
    if (rc < 0)
        return rc;
    F->info.width = (int)W;
    F->info.height = (int)H;
    fill_rect(F->cr, 0, 0, W, H, (dfq_plot_color){background, background, background}, 1.0);
    for (size_t k = 0; k < n && rc == DFQ_OK; k++) {
        double ox = spacing + (double)(k % cols) * ((double)w * scale + spacing);
        double oy = spacing + (double)(k / cols) * ((double)h * scale + spacing);
        cairo_surface_t *im = grey_image(img + k * h * w, h, w, scale);
        if (cairo_surface_status(im) != CAIRO_STATUS_SUCCESS) {
            rc = DFQ_ERR_NOMEM;
        } else {
            cairo_set_source_surface(F->cr, im, ox, oy);
            cairo_paint(F->cr);
        }
        cairo_surface_destroy(im);
        F->info.points += h * w;
    }
    return figure_finish(F, rc, out);
}

int dfq_plot_image_grid(const char *path, const float *img, size_t n, size_t h, size_t w,
                        size_t cols, int scale, int spacing, uint8_t background)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_image_grid(&f, img, n, h, w, cols, scale, spacing, background);
    return write_and_destroy(f, rc, path);
}
