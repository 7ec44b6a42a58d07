/* dfq_plot.c: the canvas (anti-aliased lines, polygons, markers, bitmap text) and the
 * figures built on it: line plots and learning curves, scatter plots, heat maps, image grids.
 * See dfq_plot.h for the coordinate conventions. */
#include "dfq_plot.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot_font.h"
#include "dfq_png.h"

/* ---- canvas ------------------------------------------------------------------------------ */

#define CANVAS_MAX 16384

int dfq_plot_canvas_create(dfq_plot_canvas **out, int width, int height, dfq_plot_color background)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (width < 1 || height < 1 || width > CANVAS_MAX || height > CANVAS_MAX)
        return DFQ_ERR_INVALID;
    dfq_plot_canvas *c = dfq_calloc(1, sizeof *c);
    if (!c)
        return DFQ_ERR_NOMEM;
    size_t npix = (size_t)width * (size_t)height;
    c->rgb = dfq_alloc(npix * 3);
    if (!c->rgb) {
        dfq_free(c);
        return DFQ_ERR_NOMEM;
    }
    for (size_t i = 0; i < npix; i++) {
        c->rgb[3 * i] = background.r;
        c->rgb[3 * i + 1] = background.g;
        c->rgb[3 * i + 2] = background.b;
    }
    c->width = width;
    c->height = height;
    dfq_plot_unclip(c);
    *out = c;
    return DFQ_OK;
}

void dfq_plot_canvas_destroy(dfq_plot_canvas *c)
{
    if (!c)
        return;
    dfq_free(c->rgb);
    dfq_free(c);
}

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

void dfq_plot_clip(dfq_plot_canvas *c, int x0, int y0, int x1, int y1)
{
    c->clip_x0 = clampi(x0, 0, c->width);
    c->clip_y0 = clampi(y0, 0, c->height);
    c->clip_x1 = clampi(x1, c->clip_x0, c->width);
    c->clip_y1 = clampi(y1, c->clip_y0, c->height);
}

void dfq_plot_unclip(dfq_plot_canvas *c)
{
    c->clip_x0 = 0;
    c->clip_y0 = 0;
    c->clip_x1 = c->width;
    c->clip_y1 = c->height;
}

int dfq_plot_canvas_write(const dfq_plot_canvas *c, const char *path)
{
    if (!c || !path)
        return DFQ_ERR_INVALID;
    return dfq_png_write(path, c->rgb, c->width, c->height, 3) == 0 ? DFQ_OK : DFQ_ERR_IO;
}

dfq_plot_color dfq_plot_get(const dfq_plot_canvas *c, int x, int y)
{
    dfq_plot_color k = {0, 0, 0};
    if (x < 0 || y < 0 || x >= c->width || y >= c->height)
        return k;
    const uint8_t *p = c->rgb + 3 * ((size_t)y * (size_t)c->width + (size_t)x);
    k.r = p[0];
    k.g = p[1];
    k.b = p[2];
    return k;
}

static uint8_t mix(uint8_t dst, uint8_t src, double a)
{
    return (uint8_t)lround((double)dst + ((double)src - (double)dst) * a);
}

void dfq_plot_blend(dfq_plot_canvas *c, int x, int y, dfq_plot_color color, double alpha)
{
    if (x < c->clip_x0 || y < c->clip_y0 || x >= c->clip_x1 || y >= c->clip_y1 || !(alpha > 0.0))
        return;
    uint8_t *p = c->rgb + 3 * ((size_t)y * (size_t)c->width + (size_t)x);
    if (alpha >= 1.0) {
        p[0] = color.r;
        p[1] = color.g;
        p[2] = color.b;
        return;
    }
    p[0] = mix(p[0], color.r, alpha);
    p[1] = mix(p[1], color.g, alpha);
    p[2] = mix(p[2], color.b, alpha);
}

void dfq_plot_fill_rect(dfq_plot_canvas *c, int x0, int y0, int x1, int y1, dfq_plot_color color,
                        double alpha)
{
    x0 = clampi(x0, c->clip_x0, c->clip_x1);
    x1 = clampi(x1, c->clip_x0, c->clip_x1);
    y0 = clampi(y0, c->clip_y0, c->clip_y1);
    y1 = clampi(y1, c->clip_y0, c->clip_y1);
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++)
            dfq_plot_blend(c, x, y, color, alpha);
}

/* ---- coverage masks: shapes are rasterised into a float coverage buffer over their
 * bounding box (inside the clip), then mixed into the canvas once, so that overlapping
 * pieces of one shape (the segments of a polyline) do not darken each other. */

typedef struct mask {
    int x0, y0, w, h;
    float *a; /* [h][w] coverage in [0, 1] */
} mask;

static int mask_init(mask *m, const dfq_plot_canvas *c, double bx0, double by0, double bx1,
                     double by1)
{
    m->a = NULL;
    m->w = m->h = 0;
    int x0 = (int)floor(clampd(bx0, c->clip_x0, c->clip_x1));
    int y0 = (int)floor(clampd(by0, c->clip_y0, c->clip_y1));
    int x1 = (int)ceil(clampd(bx1, c->clip_x0, c->clip_x1));
    int y1 = (int)ceil(clampd(by1, c->clip_y0, c->clip_y1));
    m->x0 = x0;
    m->y0 = y0;
    if (x1 <= x0 || y1 <= y0)
        return DFQ_OK;
    m->a = dfq_calloc((size_t)(x1 - x0) * (size_t)(y1 - y0), sizeof *m->a);
    if (!m->a)
        return DFQ_ERR_NOMEM;
    m->w = x1 - x0;
    m->h = y1 - y0;
    return DFQ_OK;
}

static void mask_apply(dfq_plot_canvas *c, mask *m, dfq_plot_color color, double alpha)
{
    for (int j = 0; j < m->h; j++)
        for (int i = 0; i < m->w; i++) {
            float a = m->a[(size_t)j * (size_t)m->w + (size_t)i];
            if (a > 0.0f)
                dfq_plot_blend(c, m->x0 + i, m->y0 + j, color, alpha * (a > 1.0f ? 1.0 : a));
        }
    dfq_free(m->a);
    m->a = NULL;
}

/* The pixel index range [*lo, *hi) of the mask that the interval [a, b] touches. */
static void mask_span(int origin, int size, double a, double b, int *lo, int *hi)
{
    *lo = (int)floor(clampd(a, origin, origin + size)) - origin;
    *hi = (int)ceil(clampd(b, origin, origin + size)) - origin;
}

/* Max-accumulates the coverage of the segment (ax, ay)-(bx, by), half width hw (>= 0.5),
 * times gain: round ends, or butt ends when `butt`. */
static void mask_segment(mask *m, double ax, double ay, double bx, double by, double hw,
                         double gain, int butt)
{
    if (!m->a)
        return;
    double dx = bx - ax, dy = by - ay, len = hypot(dx, dy);
    double ux = len > 0.0 ? dx / len : 1.0, uy = len > 0.0 ? dy / len : 0.0;
    double r = hw + 1.0;
    int i0, i1, j0, j1;
    mask_span(m->x0, m->w, fmin(ax, bx) - r, fmax(ax, bx) + r, &i0, &i1);
    mask_span(m->y0, m->h, fmin(ay, by) - r, fmax(ay, by) + r, &j0, &j1);
    for (int j = j0; j < j1; j++)
        for (int i = i0; i < i1; i++) {
            double cx = m->x0 + i + 0.5 - ax, cy = m->y0 + j + 0.5 - ay;
            double t = cx * ux + cy * uy;
            double cov;
            if (butt) {
                double perp = fabs(cy * ux - cx * uy);
                cov = clamp01(hw + 0.5 - perp) * clamp01(fmin(t, len - t) + 0.5);
            } else {
                double tc = clampd(t, 0.0, len);
                double d = hypot(cx - ux * tc, cy - uy * tc);
                cov = clamp01(hw + 0.5 - d);
            }
            cov *= gain;
            float *p = &m->a[(size_t)j * (size_t)m->w + (size_t)i];
            if (cov > *p)
                *p = (float)cov;
        }
}

int dfq_plot_polyline(dfq_plot_canvas *c, const double *x, const double *y, size_t n, double width,
                      dfq_plot_color color, double dash, double gap)
{
    if (!c || (n > 0 && (!x || !y)) || !(width > 0.0) || !isfinite(width) || dash < 0.0 ||
        gap < 0.0)
        return DFQ_ERR_INVALID;
    /* Lines thinner than a pixel are drawn one pixel wide and proportionally fainter. */
    double hw = fmax(width, 1.0) / 2.0, gain = fmin(width, 1.0);
    double bx0 = INFINITY, by0 = INFINITY, bx1 = -INFINITY, by1 = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (isfinite(x[i]) && isfinite(y[i])) {
            bx0 = fmin(bx0, x[i]);
            bx1 = fmax(bx1, x[i]);
            by0 = fmin(by0, y[i]);
            by1 = fmax(by1, y[i]);
        }
    if (bx0 > bx1)
        return DFQ_OK;
    mask m;
    int rc = mask_init(&m, c, bx0 - hw - 1.0, by0 - hw - 1.0, bx1 + hw + 1.0, by1 + hw + 1.0);
    if (rc < 0)
        return rc;
    if (!m.a)
        return DFQ_OK;
    int dashed = dash > 0.0 && gap > 0.0;
    double period = dash + gap, pos = 0.0; /* position inside the dash pattern */
    size_t run = 0;                        /* points in the current unbroken run */
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i])) {
            run = 0;
            pos = 0.0;
            continue;
        }
        if (run++ == 0) {
            if (!dashed) /* a lone point shows as a dot */
                mask_segment(&m, x[i], y[i], x[i], y[i], hw, gain, 0);
            continue;
        }
        double ax = x[i - 1], ay = y[i - 1], bx = x[i], by = y[i];
        if (!dashed) {
            mask_segment(&m, ax, ay, bx, by, hw, gain, 0);
            continue;
        }
        double len = hypot(bx - ax, by - ay), s = 0.0;
        while (s < len) {
            double step;
            if (pos < dash) {
                step = fmin(len - s, dash - pos);
                double t0 = s / len, t1 = (s + step) / len;
                mask_segment(&m, ax + (bx - ax) * t0, ay + (by - ay) * t0, ax + (bx - ax) * t1,
                             ay + (by - ay) * t1, hw, gain, 1);
            } else {
                step = fmin(len - s, period - pos);
            }
            s += step;
            pos += step;
            if (pos >= period)
                pos -= period;
        }
    }
    mask_apply(c, &m, color, 1.0);
    return DFQ_OK;
}

/* Vertical sub-samples per pixel row in polygon filling (horizontal coverage is exact). */
#define POLY_SUB 4

int dfq_plot_polygon(dfq_plot_canvas *c, const double *x, const double *y, size_t n,
                     dfq_plot_color color, double alpha)
{
    if (!c || (n > 0 && (!x || !y)))
        return DFQ_ERR_INVALID;
    if (n < 3)
        return DFQ_OK;
    double bx0 = INFINITY, by0 = INFINITY, bx1 = -INFINITY, by1 = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return DFQ_ERR_INVALID;
        bx0 = fmin(bx0, x[i]);
        bx1 = fmax(bx1, x[i]);
        by0 = fmin(by0, y[i]);
        by1 = fmax(by1, y[i]);
    }
    mask m;
    int rc = mask_init(&m, c, bx0, by0, bx1, by1);
    if (rc < 0 || !m.a)
        return rc;
    double *cx = dfq_alloc(n * sizeof *cx);
    int *cw = dfq_alloc(n * sizeof *cw);
    if (!cx || !cw) {
        dfq_free(cx);
        dfq_free(cw);
        dfq_free(m.a);
        return DFQ_ERR_NOMEM;
    }
    for (int j = 0; j < m.h; j++)
        for (int s = 0; s < POLY_SUB; s++) {
            double sy = m.y0 + j + (s + 0.5) / POLY_SUB;
            size_t nc = 0;
            for (size_t e = 0; e < n; e++) { /* crossings of the edges with y = sy */
                size_t f = e + 1 == n ? 0 : e + 1;
                double ya = y[e], yb = y[f];
                if (ya == yb || sy < fmin(ya, yb) || sy >= fmax(ya, yb))
                    continue;
                double xc = x[e] + (sy - ya) * (x[f] - x[e]) / (yb - ya);
                int w = yb > ya ? 1 : -1;
                size_t k = nc++; /* insertion sort by x */
                while (k > 0 && cx[k - 1] > xc) {
                    cx[k] = cx[k - 1];
                    cw[k] = cw[k - 1];
                    k--;
                }
                cx[k] = xc;
                cw[k] = w;
            }
            int wind = 0;
            for (size_t k = 0; k + 1 < nc; k++) {
                wind += cw[k];
                if (wind == 0)
                    continue;
                double xa = cx[k] - m.x0, xb = cx[k + 1] - m.x0; /* span [xa, xb) in mask x */
                int i0 = (int)floor(clampd(xa, 0, m.w)), i1 = (int)ceil(clampd(xb, 0, m.w));
                float *row = m.a + (size_t)j * (size_t)m.w;
                for (int i = i0; i < i1; i++) {
                    double cov = fmin(xb, i + 1.0) - fmax(xa, (double)i);
                    if (cov > 0.0)
                        row[i] += (float)(cov / POLY_SUB);
                }
            }
        }
    dfq_free(cx);
    dfq_free(cw);
    mask_apply(c, &m, color, alpha);
    return DFQ_OK;
}

/* Is (dx, dy), relative to the centre, inside the marker of radius r? */
static int marker_inside(int shape, double dx, double dy, double r)
{
    switch (shape) {
    case DFQ_PLOT_SQUARE:
        return fabs(dx) <= 0.85 * r && fabs(dy) <= 0.85 * r;
    case DFQ_PLOT_TRIANGLE: { /* equilateral, pointing up: apex (0, -R), base at y = R / 2 */
        double R = 1.25 * r;
        if (dy > 0.5 * R || dy < -R)
            return 0;
        return fabs(dx) <= (dy + R) / (1.5 * R) * (0.866 * R); /* half width at this height */
    }
    case DFQ_PLOT_DIAMOND:
        return fabs(dx) + fabs(dy) <= 1.2 * r;
    default:
        return dx * dx + dy * dy <= r * r;
    }
}

void dfq_plot_marker(dfq_plot_canvas *c, double x, double y, int shape, double size,
                     dfq_plot_color color, double alpha)
{
    if (!c || !isfinite(x) || !isfinite(y) || !(size > 0.0))
        return;
    double r = size / 2.0, ext = 1.3 * r + 1.0;
    if (x + ext < c->clip_x0 || x - ext > c->clip_x1 || y + ext < c->clip_y0 ||
        y - ext > c->clip_y1)
        return;
    int i0 = (int)floor(x - ext), i1 = (int)ceil(x + ext);
    int j0 = (int)floor(y - ext), j1 = (int)ceil(y + ext);
    enum { SS = 4 };
    for (int j = j0; j < j1; j++)
        for (int i = i0; i < i1; i++) {
            int hits = 0;
            for (int sj = 0; sj < SS; sj++)
                for (int si = 0; si < SS; si++)
                    hits += marker_inside(shape, i + (si + 0.5) / SS - x,
                                          j + (sj + 0.5) / SS - y, r);
            if (hits)
                dfq_plot_blend(c, i, j, color, alpha * hits / (SS * SS));
        }
}

/* ---- text -------------------------------------------------------------------------------- */

/* Decodes the next UTF-8 character of *s and advances *s; invalid bytes give U+FFFD. */
static uint32_t utf8_next(const char **s)
{
    const unsigned char *p = (const unsigned char *)*s;
    uint32_t cp = 0xFFFD;
    size_t len = 1;
    if (p[0] < 0x80) {
        cp = p[0];
    } else if ((p[0] & 0xE0) == 0xC0 && (p[1] & 0xC0) == 0x80) {
        cp = ((uint32_t)(p[0] & 0x1F) << 6) | (p[1] & 0x3F);
        len = 2;
    } else if ((p[0] & 0xF0) == 0xE0 && (p[1] & 0xC0) == 0x80 && (p[2] & 0xC0) == 0x80) {
        cp = ((uint32_t)(p[0] & 0x0F) << 12) | ((uint32_t)(p[1] & 0x3F) << 6) | (p[2] & 0x3F);
        len = 3;
    } else if ((p[0] & 0xF8) == 0xF0 && (p[1] & 0xC0) == 0x80 && (p[2] & 0xC0) == 0x80 &&
               (p[3] & 0xC0) == 0x80) {
        cp = ((uint32_t)(p[0] & 0x07) << 18) | ((uint32_t)(p[1] & 0x3F) << 12) |
             ((uint32_t)(p[2] & 0x3F) << 6) | (p[3] & 0x3F);
        len = 4;
    }
    *s += len;
    return cp;
}

int dfq_plot_text_width(const char *text, int scale, int flags)
{
    if (!text || !*text)
        return 0;
    if (scale < 1)
        scale = 1;
    int w = 0;
    while (*text) {
        int left, advance;
        dfq_plot_font_metrics(dfq_plot_font_glyph(utf8_next(&text)), &left, &advance);
        w += advance * scale + ((flags & DFQ_PLOT_BOLD) ? 1 : 0);
    }
    return w - scale; /* no gap after the last glyph */
}

void dfq_plot_text(dfq_plot_canvas *c, int x, int y, const char *text, dfq_plot_color color,
                   int scale, int flags)
{
    if (!c || !text)
        return;
    if (scale < 1)
        scale = 1;
    int w = dfq_plot_text_width(text, scale, flags), h = DFQ_PLOT_FONT_CAP * scale;
    int u0 = (flags & DFQ_PLOT_CENTER) ? -w / 2 : (flags & DFQ_PLOT_RIGHT) ? -w : 0;
    int v0 = (flags & DFQ_PLOT_MIDDLE) ? -h / 2 : (flags & DFQ_PLOT_BASELINE) ? -h : 0;
    int bold = (flags & DFQ_PLOT_BOLD) ? 1 : 0, rotate = (flags & DFQ_PLOT_ROTATE) != 0;
    int pen = u0;
    while (*text) {
        const dfq_plot_glyph *g = dfq_plot_font_glyph(utf8_next(&text));
        int left, advance;
        dfq_plot_font_metrics(g, &left, &advance);
        for (int row = 0; row < DFQ_PLOT_FONT_ROWS; row++)
            for (int col = 0; col < DFQ_PLOT_FONT_COLS; col++) {
                if (!dfq_plot_font_ink(g, col, row))
                    continue;
                for (int sy = 0; sy < scale; sy++)
                    for (int sx = 0; sx < scale + bold; sx++) {
                        /* (u, v): the pixel in text space, u along the line, v downwards */
                        int u = pen + (col - left) * scale + sx, v = v0 + row * scale + sy;
                        if (rotate)
                            dfq_plot_blend(c, x + v, y - u - 1, color, 1.0);
                        else
                            dfq_plot_blend(c, x + u, y + v, color, 1.0);
                    }
            }
        pen += advance * scale + bold;
    }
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

#define MAX_TICKS 16
#define TICK_LEN 5
#define LABEL_GAP 6

static const dfq_plot_color WHITE = {255, 255, 255};
static const dfq_plot_color BLACK = {0, 0, 0};
static const dfq_plot_color INK = {34, 34, 34};     /* frame, ticks, text */
static const dfq_plot_color GRID = {232, 232, 232}; /* grid lines */

typedef struct fig {
    dfq_plot_canvas *c;
    const dfq_plot_opts *o;
    int L, T, R, B; /* plot area [L, R) x [T, B) in pixels */
    double x0, x1, y0, y1;
    double xt[MAX_TICKS], yt[MAX_TICKS], xstep, ystep;
    size_t nxt, nyt;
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

static int max_label_width(const double *t, size_t n, double step)
{
    int w = 0;
    for (size_t i = 0; i < n; i++) {
        char buf[64];
        dfq_plot_format_tick(buf, sizeof buf, t[i], step);
        int tw = dfq_plot_text_width(buf, 1, 0);
        if (tw > w)
            w = tw;
    }
    return w;
}

/* Lays out a figure with data range [x0, x1] x [y0, y1] and creates its white canvas.
 * extra_right: pixels reserved right of the plot (a key or colour bar). aspect > 0: the plot
 * area's width / height; the canvas width follows from it unless opts fixes it. */
static int fig_create(fig *f, const dfq_plot_opts *o, double x0, double x1, double y0, double y1,
                      int def_w, int def_h, int extra_right, double aspect)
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
    int top = o->title ? 18 + DFQ_PLOT_FONT_LINE + 8 : 18;
    int bottom = TICK_LEN + LABEL_GAP + DFQ_PLOT_FONT_CAP + 14 +
                 (o->xlabel ? DFQ_PLOT_FONT_LINE + 6 : 0);
    int ph = H - top - bottom;
    if (ph < 40)
        return DFQ_ERR_INVALID;
    size_t ymax_ticks = (size_t)clampi(ph / 55, 3, 10);
    f->nyt = dfq_plot_nice_ticks(y0, y1, ymax_ticks, f->yt, MAX_TICKS, &f->ystep);
    int left = 14 + (o->ylabel ? DFQ_PLOT_FONT_ROWS + 10 : 0) +
               max_label_width(f->yt, f->nyt, f->ystep) + LABEL_GAP + TICK_LEN;
    int right = 24 + extra_right;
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
    if (pw < 40 || ph < 40)
        return DFQ_ERR_INVALID;
    f->L = left;
    f->T = top;
    f->R = left + pw;
    f->B = top + ph;
    size_t xmax_ticks = (size_t)clampi(pw / 75, 3, 10);
    f->nxt = dfq_plot_nice_ticks(x0, x1, xmax_ticks, f->xt, MAX_TICKS, &f->xstep);
    int rc = dfq_plot_canvas_create(&f->c, W, H, WHITE);
    if (rc < 0)
        return rc;
    dfq_plot_axes ax = {f->L, f->T, f->R, f->B, x0, x1, y0, y1};
    f->c->axes = ax;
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

static void fig_grid(fig *f)
{
    if (f->o->no_grid)
        return;
    for (size_t i = 0; i < f->nxt; i++) {
        int px = (int)floor(fig_px(f, f->xt[i]));
        if (px > f->L && px < f->R - 1)
            dfq_plot_fill_rect(f->c, px, f->T, px + 1, f->B, GRID, 1.0);
    }
    for (size_t i = 0; i < f->nyt; i++) {
        int py = (int)floor(fig_py(f, f->yt[i]));
        if (py > f->T && py < f->B - 1)
            dfq_plot_fill_rect(f->c, f->L, py, f->R, py + 1, GRID, 1.0);
    }
}

/* The frame around the plot area, ticks and their labels, axis labels and the title. */
static void fig_frame(fig *f)
{
    dfq_plot_canvas *c = f->c;
    const dfq_plot_opts *o = f->o;
    dfq_plot_unclip(c);
    dfq_plot_fill_rect(c, f->L - 1, f->T - 1, f->R + 1, f->T, INK, 1.0);
    dfq_plot_fill_rect(c, f->L - 1, f->B, f->R + 1, f->B + 1, INK, 1.0);
    dfq_plot_fill_rect(c, f->L - 1, f->T, f->L, f->B, INK, 1.0);
    dfq_plot_fill_rect(c, f->R, f->T, f->R + 1, f->B, INK, 1.0);
    char buf[64];
    for (size_t i = 0; i < f->nxt; i++) {
        int px = clampi((int)floor(fig_px(f, f->xt[i])), f->L, f->R - 1);
        dfq_plot_fill_rect(c, px, f->B + 1, px + 1, f->B + 1 + TICK_LEN, INK, 1.0);
        dfq_plot_format_tick(buf, sizeof buf, f->xt[i], f->xstep);
        dfq_plot_text(c, px + 1, f->B + 1 + TICK_LEN + LABEL_GAP, buf, INK, 1, DFQ_PLOT_CENTER);
    }
    int label_right = f->L - 1 - TICK_LEN - LABEL_GAP;
    for (size_t i = 0; i < f->nyt; i++) {
        int py = clampi((int)floor(fig_py(f, f->yt[i])), f->T, f->B - 1);
        dfq_plot_fill_rect(c, f->L - 1 - TICK_LEN, py, f->L - 1, py + 1, INK, 1.0);
        dfq_plot_format_tick(buf, sizeof buf, f->yt[i], f->ystep);
        dfq_plot_text(c, label_right, py + 1, buf, INK, 1, DFQ_PLOT_RIGHT | DFQ_PLOT_MIDDLE);
    }
    int cx = (f->L + f->R) / 2, cy = (f->T + f->B) / 2;
    if (o->xlabel)
        dfq_plot_text(c, cx, f->B + 1 + TICK_LEN + LABEL_GAP + DFQ_PLOT_FONT_CAP + 12, o->xlabel,
                      INK, 1, DFQ_PLOT_CENTER);
    if (o->ylabel)
        dfq_plot_text(c, 14, cy, o->ylabel, INK, 1, DFQ_PLOT_ROTATE | DFQ_PLOT_CENTER);
    if (o->title)
        dfq_plot_text(c, cx, 18, o->title, INK, 1, DFQ_PLOT_CENTER | DFQ_PLOT_BOLD);
}

enum { LEG_LINE, LEG_DASH, LEG_BAND, LEG_MARKER, LEG_LINE_MARKER };

typedef struct legend_entry {
    int kind;
    dfq_plot_color color;
    int shape;
    const char *label;
} legend_entry;

#define LEG_ROW 18
#define LEG_PAD 8
#define LEG_SWATCH 28
#define BAND_ALPHA 0.22

/* Number of pixels in [x0, x1) x [y0, y1) that hold something other than paper or grid. */
static long ink_in(const dfq_plot_canvas *c, int x0, int y0, int x1, int y1)
{
    long n = 0;
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++) {
            dfq_plot_color k = dfq_plot_get(c, x, y);
            if (!(k.r == k.g && k.g == k.b && (k.r == 255 || k.r == GRID.r)))
                n++;
        }
    return n;
}

/* Draws a legend box with its top-left corner at (x, y), or (x < 0) inside the plot area in
 * the corner where it hides the least of what is drawn. */
static int draw_legend(fig *f, const legend_entry *e, size_t n, int x, int y)
{
    if (n == 0)
        return DFQ_OK;
    int tw = 0;
    for (size_t i = 0; i < n; i++) {
        int w = dfq_plot_text_width(e[i].label, 1, 0);
        if (w > tw)
            tw = w;
    }
    int bw = LEG_PAD + LEG_SWATCH + 8 + tw + LEG_PAD, bh = 2 * 5 + (int)n * LEG_ROW;
    if (x < 0) {
        const int m = 10;
        int cand[4][2] = {{f->R - m - bw, f->T + m}, {f->R - m - bw, f->B - m - bh},
                          {f->L + m, f->T + m}, {f->L + m, f->B - m - bh}};
        long best = -1;
        for (int k = 0; k < 4; k++) {
            long ink = ink_in(f->c, cand[k][0] - 4, cand[k][1] - 4, cand[k][0] + bw + 4,
                              cand[k][1] + bh + 4);
            if (best < 0 || ink < best) {
                best = ink;
                x = cand[k][0];
                y = cand[k][1];
            }
        }
    }
    dfq_plot_canvas *c = f->c;
    dfq_plot_unclip(c);
    dfq_plot_fill_rect(c, x, y, x + bw, y + bh, WHITE, 0.9);
    dfq_plot_color edge = {200, 200, 200};
    dfq_plot_fill_rect(c, x, y, x + bw, y + 1, edge, 1.0);
    dfq_plot_fill_rect(c, x, y + bh - 1, x + bw, y + bh, edge, 1.0);
    dfq_plot_fill_rect(c, x, y, x + 1, y + bh, edge, 1.0);
    dfq_plot_fill_rect(c, x + bw - 1, y, x + bw, y + bh, edge, 1.0);
    for (size_t i = 0; i < n; i++) {
        int cy = y + 5 + (int)i * LEG_ROW + LEG_ROW / 2;
        /* a 2-pixel line centred on a pixel edge covers two rows fully */
        double sx0 = x + LEG_PAD, sx1 = x + LEG_PAD + LEG_SWATCH, sy = cy + 0.5;
        double lx[2] = {sx0, sx1}, ly[2] = {cy + 1.0, cy + 1.0};
        int rc = DFQ_OK;
        switch (e[i].kind) {
        case LEG_LINE:
        case LEG_LINE_MARKER:
            rc = dfq_plot_polyline(c, lx, ly, 2, 2.0, e[i].color, 0, 0);
            if (e[i].kind == LEG_LINE_MARKER)
                dfq_plot_marker(c, (sx0 + sx1) / 2, cy + 1.0, DFQ_PLOT_CIRCLE, 7, e[i].color, 1.0);
            break;
        case LEG_DASH:
            ly[0] = ly[1] = sy;
            rc = dfq_plot_polyline(c, lx, ly, 2, 1.5, e[i].color, 6, 4);
            break;
        case LEG_BAND:
            dfq_plot_fill_rect(c, (int)sx0, cy - 5, (int)sx1, cy + 6, e[i].color, BAND_ALPHA);
            break;
        default:
            dfq_plot_marker(c, (sx0 + sx1) / 2, sy, e[i].shape, 8, e[i].color, 1.0);
        }
        if (rc < 0)
            return rc;
        dfq_plot_text(c, (int)sx1 + 8, cy + 1, e[i].label, INK, 1, DFQ_PLOT_MIDDLE);
    }
    return DFQ_OK;
}

/* Writes the canvas that `draw` made to path and frees it. */
static int write_and_destroy(dfq_plot_canvas *c, int rc, const char *path)
{
    if (rc == DFQ_OK)
        rc = dfq_plot_canvas_write(c, path);
    dfq_plot_canvas_destroy(c);
    return rc;
}

/* ---- line plots and learning curves ------------------------------------------------------ */

/* Shades the band of a series: one polygon per run of finite points. xs, ys: scratch of 2n. */
static int draw_band(fig *f, const dfq_plot_series *s, double *xs, double *ys)
{
    size_t i = 0;
    while (i < s->n) {
        while (i < s->n && !(isfinite(s->x[i]) && isfinite(s->lo[i]) && isfinite(s->hi[i])))
            i++;
        size_t start = i;
        while (i < s->n && isfinite(s->x[i]) && isfinite(s->lo[i]) && isfinite(s->hi[i]))
            i++;
        size_t m = i - start;
        if (m < 2)
            continue;
        for (size_t k = 0; k < m; k++) { /* upper edge forwards, lower edge backwards */
            xs[k] = fig_px(f, s->x[start + k]);
            ys[k] = fig_py(f, s->hi[start + k]);
            xs[2 * m - 1 - k] = xs[k];
            ys[2 * m - 1 - k] = fig_py(f, s->lo[start + k]);
        }
        int rc = dfq_plot_polygon(f->c, xs, ys, 2 * m, s->color, BAND_ALPHA);
        if (rc < 0)
            return rc;
    }
    return DFQ_OK;
}

int dfq_plot_draw_lines(dfq_plot_canvas **out, const dfq_plot_series *series, size_t nseries,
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
    fig f;
    int rc = fig_create(&f, opts, x0, x1, y0, y1, 800, 520, 0, 0.0);
    if (rc < 0)
        return rc;
    double *xs = dfq_alloc((2 * maxn + 2) * sizeof *xs);
    double *ys = dfq_alloc((2 * maxn + 2) * sizeof *ys);
    legend_entry *leg = dfq_alloc((2 * nseries + nrefs + 1) * sizeof *leg);
    size_t nleg = 0;
    if (!xs || !ys || !leg) {
        rc = DFQ_ERR_NOMEM;
        goto done;
    }
    fig_grid(&f);
    dfq_plot_clip(f.c, f.L, f.T, f.R, f.B);
    for (size_t s = 0; s < nseries && rc == DFQ_OK; s++)
        if (series[s].lo)
            rc = draw_band(&f, &series[s], xs, ys);
    for (size_t r = 0; r < nrefs && rc == DFQ_OK; r++) {
        if (!isfinite(refs[r].y))
            continue;
        double lx[2] = {f.L, f.R}, ly[2];
        ly[0] = ly[1] = floor(fig_py(&f, refs[r].y)) + 0.5;
        rc = dfq_plot_polyline(f.c, lx, ly, 2, 1.5, refs[r].color, 7, 4);
    }
    for (size_t s = 0; s < nseries && rc == DFQ_OK; s++) {
        const dfq_plot_series *S = &series[s];
        for (size_t i = 0; i < S->n; i++) {
            xs[i] = isfinite(S->x[i]) && isfinite(S->y[i]) ? fig_px(&f, S->x[i]) : NAN;
            ys[i] = isfinite(S->x[i]) && isfinite(S->y[i]) ? fig_py(&f, S->y[i]) : NAN;
        }
        double w = S->width > 0.0 ? S->width : 2.0;
        rc = dfq_plot_polyline(f.c, xs, ys, S->n, w, S->color, S->dashed ? 8 : 0, 5);
        if (S->markers)
            for (size_t i = 0; i < S->n; i++)
                dfq_plot_marker(f.c, xs[i], ys[i], DFQ_PLOT_CIRCLE, 2.5 * w + 2, S->color, 1.0);
    }
    dfq_plot_unclip(f.c);
    if (rc < 0)
        goto done;
    for (size_t s = 0; s < nseries; s++) {
        if (series[s].label) {
            int kind = series[s].markers  ? LEG_LINE_MARKER
                       : series[s].dashed ? LEG_DASH
                                          : LEG_LINE;
            legend_entry e = {kind, series[s].color, DFQ_PLOT_CIRCLE, series[s].label};
            leg[nleg++] = e;
        }
        if (series[s].lo && series[s].band_label) {
            legend_entry e = {LEG_BAND, series[s].color, 0, series[s].band_label};
            leg[nleg++] = e;
        }
    }
    for (size_t r = 0; r < nrefs; r++)
        if (refs[r].label && isfinite(refs[r].y)) {
            legend_entry e = {LEG_DASH, refs[r].color, 0, refs[r].label};
            leg[nleg++] = e;
        }
    rc = draw_legend(&f, leg, nleg, -1, -1);
    fig_frame(&f);
done:
    dfq_free(xs);
    dfq_free(ys);
    dfq_free(leg);
    if (rc < 0) {
        dfq_plot_canvas_destroy(f.c);
        return rc;
    }
    *out = f.c;
    return DFQ_OK;
}

int dfq_plot_lines(const char *path, const dfq_plot_series *series, size_t nseries,
                   const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts)
{
    dfq_plot_canvas *c;
    int rc = dfq_plot_draw_lines(&c, series, nseries, refs, nrefs, opts);
    return write_and_destroy(c, rc, path);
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

int dfq_plot_draw_learning_curve(dfq_plot_canvas **out, const dfq_plot_run *runs, size_t nruns,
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
    dfq_plot_canvas *c;
    int rc = dfq_plot_draw_learning_curve(&c, runs, nruns, reference, ref_label, opts);
    return write_and_destroy(c, rc, path);
}

/* ---- scatter plots ----------------------------------------------------------------------- */

#define KEY_CELL 18

/* The key of a tiling: a cols x rows grid with each tile's marker, row 0 at the bottom. */
static void draw_tile_key(dfq_plot_canvas *c, int x, int y, int cols, int rows)
{
    dfq_plot_color line = {205, 205, 205};
    dfq_plot_text(c, x + cols * KEY_CELL / 2, y, "tile = class", INK, 1, DFQ_PLOT_CENTER);
    int gy = y + DFQ_PLOT_FONT_LINE + 4;
    for (int r = 0; r < rows; r++)
        for (int col = 0; col < cols; col++) {
            int cx = x + col * KEY_CELL, cy = gy + (rows - 1 - r) * KEY_CELL;
            dfq_plot_color k;
            int shape;
            dfq_plot_tile_style(r * cols + col, cols, &k, &shape);
            dfq_plot_marker(c, cx + KEY_CELL / 2.0, cy + KEY_CELL / 2.0, shape, 9, k, 1.0);
        }
    for (int i = 0; i <= cols; i++)
        dfq_plot_fill_rect(c, x + i * KEY_CELL, gy, x + i * KEY_CELL + 1, gy + rows * KEY_CELL + 1,
                           line, 1.0);
    for (int j = 0; j <= rows; j++)
        dfq_plot_fill_rect(c, x, gy + j * KEY_CELL, x + cols * KEY_CELL + 1, gy + j * KEY_CELL + 1,
                           line, 1.0);
    char buf[16];
    for (int i = 0; i < cols; i++) {
        snprintf(buf, sizeof buf, "%d", i);
        dfq_plot_text(c, x + i * KEY_CELL + KEY_CELL / 2 + 1, gy + rows * KEY_CELL + 5, buf, INK, 1,
                      DFQ_PLOT_CENTER);
    }
    for (int j = 0; j < rows; j++) {
        snprintf(buf, sizeof buf, "%d", j);
        dfq_plot_text(c, x - 4, gy + (rows - 1 - j) * KEY_CELL + KEY_CELL / 2 + 1, buf, INK, 1,
                      DFQ_PLOT_RIGHT | DFQ_PLOT_MIDDLE);
    }
    int ty = gy + rows * KEY_CELL + 5 + DFQ_PLOT_FONT_LINE + 2;
    dfq_plot_text(c, x + cols * KEY_CELL / 2, ty, "column", INK, 1, DFQ_PLOT_CENTER);
    dfq_plot_text(c, x + cols * KEY_CELL / 2, ty + DFQ_PLOT_FONT_LINE, "(row 0 at the bottom)",
                  INK, 1, DFQ_PLOT_CENTER);
}

#define MAX_LIST_CLASSES 12

int dfq_plot_draw_scatter(dfq_plot_canvas **out, const double *x, const double *y, const int *cls,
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
    int extra = 0;
    if (tiling) {
        int kw = tile_cols * KEY_CELL + 1, cw = dfq_plot_text_width("(row 0 at the bottom)", 1, 0);
        extra = 36 + (kw > cw ? kw : cw);
    } else if (list) {
        extra = 30 + LEG_PAD + LEG_SWATCH + 8 + dfq_plot_text_width("class 10", 1, 0) + LEG_PAD;
    }
    fig f;
    int rc = fig_create(&f, opts, x0, x1, y0, y1, 0, 600, extra, 1.0);
    if (rc < 0)
        return rc;
    fig_grid(&f);
    dfq_plot_clip(f.c, f.L, f.T, f.R, f.B);
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]) || (cls && cls[i] < 0))
            continue;
        dfq_plot_color k = dfq_plot_palette(0);
        int shape = DFQ_PLOT_CIRCLE;
        if (tiling && cls)
            dfq_plot_tile_style(cls[i], tile_cols, &k, &shape);
        else if (cls)
            k = dfq_plot_palette((size_t)cls[i]);
        dfq_plot_marker(f.c, fig_px(&f, x[i]), fig_py(&f, y[i]), shape, 7, k, 0.85);
    }
    dfq_plot_unclip(f.c);
    int kx = f.R + 30;
    if (tiling) {
        int cw = dfq_plot_text_width("(row 0 at the bottom)", 1, 0), kw = tile_cols * KEY_CELL;
        draw_tile_key(f.c, kx + (cw > kw ? (cw - kw) / 2 : 0) + 8, f.T, tile_cols, tile_rows);
    } else if (list) {
        legend_entry leg[MAX_LIST_CLASSES];
        char names[MAX_LIST_CLASSES][24];
        for (int k = 0; k <= maxcls; k++) {
            snprintf(names[k], sizeof names[k], "class %d", k);
            legend_entry e = {LEG_MARKER, dfq_plot_palette((size_t)k), DFQ_PLOT_CIRCLE, names[k]};
            leg[k] = e;
        }
        rc = draw_legend(&f, leg, (size_t)maxcls + 1, kx, f.T);
    }
    fig_frame(&f);
    if (rc < 0) {
        dfq_plot_canvas_destroy(f.c);
        return rc;
    }
    *out = f.c;
    return DFQ_OK;
}

int dfq_plot_scatter(const char *path, const double *x, const double *y, const int *cls, size_t n,
                     int tile_cols, int tile_rows, const dfq_plot_opts *opts)
{
    dfq_plot_canvas *c;
    int rc = dfq_plot_draw_scatter(&c, x, y, cls, n, tile_cols, tile_rows, opts);
    return write_and_destroy(c, rc, path);
}

/* ---- heat maps --------------------------------------------------------------------------- */

#define BAR_W 18

int dfq_plot_draw_heatmap(dfq_plot_canvas **out, const double *v, size_t rows, size_t cols,
                          const double *extent, int cmap, const char *bar_label,
                          const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!v || rows == 0 || cols == 0 || rows > 65536 || cols > 65536)
        return DFQ_ERR_INVALID;
    double ex[4] = {0.0, (double)cols, 0.0, (double)rows};
    if (extent)
        memcpy(ex, extent, sizeof ex);
    if (!(ex[1] > ex[0]) || !(ex[3] > ex[2]) || !isfinite(ex[0] + ex[1] + ex[2] + ex[3]))
        return DFQ_ERR_INVALID;
    double vmin = INFINITY, vmax = -INFINITY;
    int missing = 0;
    for (size_t i = 0; i < rows * cols; i++) {
        if (isfinite(v[i]))
            widen(&vmin, &vmax, v[i]);
        else
            missing = 1;
    }
    if (opts && opts->vmin < opts->vmax) {
        vmin = opts->vmin;
        vmax = opts->vmax;
    } else if (vmin > vmax) { /* no data at all */
        vmin = 0.0;
        vmax = 1.0;
    } else if (vmin == vmax) {
        pad_range(&vmin, &vmax, 0.0);
    }
    /* The colour bar's ticks, so that the space for their labels can be reserved. */
    int H = opts && opts->height > 0 ? opts->height : 560;
    double bt[MAX_TICKS], bstep;
    size_t nbt = dfq_plot_nice_ticks(vmin, vmax, (size_t)clampi((H - 100) / 55, 3, 10), bt,
                                     MAX_TICKS, &bstep);
    int bar_text = max_label_width(bt, nbt, bstep);
    if (missing) {
        int w = dfq_plot_text_width("no data", 1, 0) - TICK_LEN;
        bar_text = w > bar_text ? w : bar_text;
    }
    int extra = 26 + BAR_W + TICK_LEN + LABEL_GAP + bar_text +
                (bar_label ? 10 + DFQ_PLOT_FONT_ROWS : 0);
    double aspect = (ex[1] - ex[0]) / (ex[3] - ex[2]);
    aspect = clampd(aspect, 0.25, 4.0);
    fig f;
    int rc = fig_create(&f, opts, ex[0], ex[1], ex[2], ex[3], 0, H, extra, aspect);
    if (rc < 0)
        return rc;
    double range = vmax - vmin;
    for (int py = f.T; py < f.B; py++) {
        double fy = (f.B - (py + 0.5)) / (f.B - f.T); /* 0 at the bottom edge, 1 at the top */
        size_t r = (size_t)clampd(floor(fy * (double)rows), 0.0, (double)rows - 1.0);
        for (int px = f.L; px < f.R; px++) {
            double fx = (px + 0.5 - f.L) / (f.R - f.L);
            size_t col = (size_t)clampd(floor(fx * (double)cols), 0.0, (double)cols - 1.0);
            double val = v[r * cols + col];
            dfq_plot_color k =
                isfinite(val) ? dfq_plot_colormap(cmap, (val - vmin) / range) : BLACK;
            dfq_plot_blend(f.c, px, py, k, 1.0);
        }
    }
    fig_frame(&f);
    /* The colour bar: the full height of the plot, less a "no data" swatch when needed. */
    dfq_plot_canvas *c = f.c;
    int bx = f.R + 26, bt0 = f.T, bb = missing ? f.B - 26 : f.B;
    for (int py = bt0; py < bb; py++) {
        double t = (bb - (py + 0.5)) / (bb - bt0);
        dfq_plot_fill_rect(c, bx, py, bx + BAR_W, py + 1, dfq_plot_colormap(cmap, t), 1.0);
    }
    dfq_plot_fill_rect(c, bx - 1, bt0 - 1, bx + BAR_W + 1, bt0, INK, 1.0);
    dfq_plot_fill_rect(c, bx - 1, bb, bx + BAR_W + 1, bb + 1, INK, 1.0);
    dfq_plot_fill_rect(c, bx - 1, bt0, bx, bb, INK, 1.0);
    dfq_plot_fill_rect(c, bx + BAR_W, bt0, bx + BAR_W + 1, bb, INK, 1.0);
    char buf[64];
    for (size_t i = 0; i < nbt; i++) {
        double t = (bt[i] - vmin) / range;
        int py = clampi((int)floor(bb - t * (bb - bt0)), bt0, bb - 1);
        dfq_plot_fill_rect(c, bx + BAR_W + 1, py, bx + BAR_W + 1 + TICK_LEN, py + 1, INK, 1.0);
        dfq_plot_format_tick(buf, sizeof buf, bt[i], bstep);
        dfq_plot_text(c, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP, py + 1, buf, INK, 1,
                      DFQ_PLOT_MIDDLE);
    }
    if (missing) {
        dfq_plot_fill_rect(c, bx - 1, f.B - 13, bx + BAR_W + 1, f.B + 1, INK, 1.0);
        dfq_plot_fill_rect(c, bx, f.B - 12, bx + BAR_W, f.B, BLACK, 1.0);
        dfq_plot_text(c, bx + BAR_W + 1 + LABEL_GAP, f.B - 5, "no data", INK, 1, DFQ_PLOT_MIDDLE);
    }
    if (bar_label)
        dfq_plot_text(c, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP + bar_text + 10, (bt0 + bb) / 2,
                      bar_label, INK, 1, DFQ_PLOT_ROTATE | DFQ_PLOT_CENTER);
    *out = c;
    return DFQ_OK;
}

int dfq_plot_heatmap(const char *path, const double *v, size_t rows, size_t cols,
                     const double *extent, int cmap, const char *bar_label,
                     const dfq_plot_opts *opts)
{
    dfq_plot_canvas *c;
    int rc = dfq_plot_draw_heatmap(&c, v, rows, cols, extent, cmap, bar_label, opts);
    return write_and_destroy(c, rc, path);
}

/* ---- image grids ------------------------------------------------------------------------- */

int dfq_plot_draw_image_grid(dfq_plot_canvas **out, const float *img, size_t n, size_t h, size_t w,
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
    dfq_plot_color bg = {background, background, background};
    dfq_plot_canvas *c;
    int rc = dfq_plot_canvas_create(&c, (int)W, (int)H, bg);
    if (rc < 0)
        return rc;
    for (size_t k = 0; k < n; k++) {
        int ox = spacing + (int)(k % cols) * ((int)w * scale + spacing);
        int oy = spacing + (int)(k / cols) * ((int)h * scale + spacing);
        const float *im = img + k * h * w;
        for (size_t r = 0; r < h; r++)
            for (size_t q = 0; q < w; q++) {
                float val = im[r * w + q];
                uint8_t g = (uint8_t)lround(255.0 * clamp01(isnan(val) ? 0.0 : (double)val));
                dfq_plot_color k8 = {g, g, g};
                int px = ox + (int)q * scale, py = oy + (int)r * scale;
                dfq_plot_fill_rect(c, px, py, px + scale, py + scale, k8, 1.0);
            }
    }
    *out = c;
    return DFQ_OK;
}

int dfq_plot_image_grid(const char *path, const float *img, size_t n, size_t h, size_t w,
                        size_t cols, int scale, int spacing, uint8_t background)
{
    dfq_plot_canvas *c;
    int rc = dfq_plot_draw_image_grid(&c, img, n, h, w, cols, scale, spacing, background);
    return write_and_destroy(c, rc, path);
}
