/* test_plot.c: tools/common/dfq_plot (cairo figures) checked by the data behind each figure,
 * not by its pixels: the ranges, ticks, points, legend entries and colour scale a figure
 * reports having drawn, nice ticks and learning-curve statistics against
 * tests/reference/plot_reference.py, the PNG (signature, size, read back by cairo) and the SVG
 * (XML prologue, an <svg> of the same size) written beside each other, never-hit heat-map
 * cells black, a scatter plot's points in the colour of their value (no value: black), a
 * learning curve's marks as pixel columns of their colours (and none, the picture unchanged),
 * and allocation failures that leak nothing. */
#include "dfq_check.h"

#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot.h"

#include "reference/plot_reference.inc"

static const dfq_plot_color white = {255, 255, 255};
static const dfq_plot_color black = {0, 0, 0};

static int same(dfq_plot_color a, dfq_plot_color b)
{
    return a.r == b.r && a.g == b.g && a.b == b.b;
}

/* The ticks a figure must have drawn on [lo, hi]: those of dfq_plot_nice_ticks for some
 * max_ticks from 3 to 10 (the figure picks it from the plot area's size). */
static void assert_ticks_of(const double *ticks, size_t n, double lo, double hi)
{
    ck_assert_uint_ge(n, 2);
    double want[DFQ_PLOT_MAX_TICKS];
    int found = 0;
    for (size_t m = 3; m <= 10 && !found; m++)
        if (dfq_plot_nice_ticks(lo, hi, m, want, DFQ_PLOT_MAX_TICKS, NULL) == n)
            found = memcmp(want, ticks, n * sizeof *ticks) == 0;
    ck_assert_msg(found, "the %zu ticks from %g are not nice ticks of [%g, %g]", n, ticks[0], lo,
                  hi);
}
/* ---- numbers ----------------------------------------------------------------------------- */

START_TEST(nice_ticks_of_known_ranges)
{
    double t[16], step;
    ck_assert_uint_eq(dfq_plot_nice_ticks(0, 732, 6, t, 16, &step), 4);
    ck_assert(t[0] == 0 && t[1] == 200 && t[2] == 400 && t[3] == 600 && step == 200);
    ck_assert_uint_eq(dfq_plot_nice_ticks(-17.3, -5.1, 6, t, 16, &step), 6);
    for (int k = 0; k < 6; k++)
        ck_assert_double_eq(t[k], -16 + 2 * k);
    ck_assert_uint_eq(dfq_plot_nice_ticks(0, 1, 6, t, 16, &step), 6);
    for (int k = 0; k < 6; k++)
        ck_assert_double_eq_tol(t[k], 0.2 * k, 1e-15);
    ck_assert_uint_eq(dfq_plot_nice_ticks(-1, 1, 5, t, 16, &step), 5);
    ck_assert(t[0] == -1 && t[1] == -0.5 && t[2] == 0 && !signbit(t[2]) && t[4] == 1);
    ck_assert_uint_eq(dfq_plot_nice_ticks(3, 3, 6, t, 16, &step), 0);
    ck_assert_uint_eq(dfq_plot_nice_ticks(NAN, 3, 6, t, 16, &step), 0);
    ck_assert_uint_eq(dfq_plot_nice_ticks(0, INFINITY, 6, t, 16, &step), 0);
    /* the count is returned even when cap is smaller; nothing beyond cap is written */
    t[2] = 12345;
    ck_assert_uint_eq(dfq_plot_nice_ticks(0, 732, 6, t, 2, NULL), 4);
    ck_assert_double_eq(t[2], 12345);
}
END_TEST

START_TEST(nice_ticks_match_the_exact_reference)
{
    for (size_t c = 0; c < sizeof tick_cases / sizeof tick_cases[0]; c++) {
        double t[16], step;
        size_t n = dfq_plot_nice_ticks(tick_cases[c].lo, tick_cases[c].hi, tick_cases[c].max_ticks,
                                       t, 16, &step);
        ck_assert_msg(n == tick_cases[c].n, "case %zu: %zu ticks, want %zu", c, n,
                      tick_cases[c].n);
        ck_assert_msg(fabs(step - tick_cases[c].step) <= 1e-12 * tick_cases[c].step,
                      "case %zu: step %g, want %g", c, step, tick_cases[c].step);
        for (size_t k = 0; k < n; k++)
            ck_assert_msg(fabs(t[k] - tick_cases[c].ticks[k]) <= 1e-9 * step,
                          "case %zu tick %zu: %.17g, want %.17g", c, k, t[k],
                          tick_cases[c].ticks[k]);
    }
}
END_TEST

START_TEST(tick_labels_are_formatted_for_their_step)
{
    char b[64];
    dfq_plot_format_tick(b, sizeof b, 200, 200);
    ck_assert_str_eq(b, "200");
    dfq_plot_format_tick(b, sizeof b, -16, 2);
    ck_assert_str_eq(b, "\xe2\x88\x92" "16"); /* a real minus sign */
    dfq_plot_format_tick(b, sizeof b, 3 * 0.2, 0.2);
    ck_assert_str_eq(b, "0.6");
    dfq_plot_format_tick(b, sizeof b, 0.0015, 0.0005);
    ck_assert_str_eq(b, "0.0015");
    dfq_plot_format_tick(b, sizeof b, -1e-17, 0.5); /* rounding error around zero */
    ck_assert_str_eq(b, "0.0");
    dfq_plot_format_tick(b, sizeof b, -5.5, 0.5);
    ck_assert_str_eq(b, "\xe2\x88\x92" "5.5");
}
END_TEST

START_TEST(curve_stats_match_the_reference)
{
    dfq_plot_run runs[4] = {
        {run0_x, run0_y, sizeof run0_x / sizeof run0_x[0]},
        {run1_x, run1_y, sizeof run1_x / sizeof run1_x[0]},
        {run2_x, run2_y, sizeof run2_x / sizeof run2_x[0]},
        {run3_x, run3_y, sizeof run3_x / sizeof run3_x[0]},
    };
    double x[64], mean[64], sd[64];
    size_t count[64], n;
    ck_assert_int_eq(dfq_plot_curve_stats(runs, 4, x, mean, sd, count, 64, &n), DFQ_OK);
    size_t want = sizeof stats_x / sizeof stats_x[0];
    ck_assert_uint_eq(n, want);
    for (size_t i = 0; i < n; i++) {
        ck_assert_double_eq(x[i], stats_x[i]);
        ck_assert_double_eq_tol(mean[i], stats_mean[i], 1e-12);
        ck_assert_double_eq_tol(sd[i], stats_sd[i], 1e-12);
        ck_assert_uint_eq(count[i], stats_count[i]);
    }
    ck_assert_int_eq(dfq_plot_curve_stats(runs, 4, x, mean, sd, NULL, 5, &n), DFQ_ERR_SIZE);
    double nan_y[2] = {NAN, NAN};
    dfq_plot_run empty = {run0_x, nan_y, 2};
    ck_assert_int_eq(dfq_plot_curve_stats(&empty, 1, x, mean, sd, NULL, 64, &n), DFQ_ERR_EMPTY);
}
END_TEST

START_TEST(neighbouring_tiles_never_share_a_colour)
{
    for (int a = 0; a < 36; a++) {
        dfq_plot_color ca;
        int sa;
        dfq_plot_tile_style(a, 6, &ca, &sa);
        for (int b = 0; b < 36; b++) {
            if (a == b)
                continue;
            dfq_plot_color cb;
            int sb;
            dfq_plot_tile_style(b, 6, &cb, &sb);
            int dc = abs(a % 6 - b % 6), dr = abs(a / 6 - b / 6);
            if (dc <= 1 && dr <= 1)
                ck_assert_msg(!same(ca, cb), "tiles %d and %d touch and share a colour", a, b);
            ck_assert_msg(!same(ca, cb) || sa != sb, "tiles %d and %d look alike", a, b);
        }
    }
}
END_TEST

/* ---- files ------------------------------------------------------------------------------- */

/* The size in a PNG file's IHDR chunk after checking its signature; 0 if it is no PNG. */
static int png_size(const char *path, unsigned *w, unsigned *h)
{
    unsigned char b[24];
    FILE *f = fopen(path, "rb");
    size_t got = f ? fread(b, 1, sizeof b, f) : 0;
    if (f)
        fclose(f);
    if (got != sizeof b || memcmp(b, "\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR", 16) != 0)
        return 0;
    *w = (unsigned)b[16] << 24 | (unsigned)b[17] << 16 | (unsigned)b[18] << 8 | b[19];
    *h = (unsigned)b[20] << 24 | (unsigned)b[21] << 16 | (unsigned)b[22] << 8 | b[23];
    return 1;
}

static char svg_text[1 << 20]; /* the last SVG svg_size read */

/* The size of an SVG file's <svg> element (in px) after checking that the file starts with the
 * XML declaration and ends by closing the element; 0 if it is no such file. (That the whole
 * file is well-formed XML is checked with xmllint in tests/test_plot_cli.sh.) */

static int svg_size(const char *path, unsigned *w, unsigned *h)
{
    char *buf = svg_text;
    FILE *f = fopen(path, "rb");
    size_t n = f ? fread(buf, 1, sizeof svg_text - 1, f) : 0;
    if (f)
        fclose(f);
    buf[n] = '\0';
    const char *svg = strstr(buf, "<svg ");
    const char *end = strstr(buf, "</svg>");
    if (strncmp(buf, "<?xml version=", 14) != 0 || !svg || !end ||
        strspn(end + 6, "\n") != strlen(end + 6))
        return 0;
    const char *wp = strstr(svg, " width=\""), *hp = strstr(svg, " height=\"");
    char wu[3] = "", hu[3] = "";
    return wp && hp && sscanf(wp, " width=\"%u%2[a-z]\"", w, wu) == 2 &&
           sscanf(hp, " height=\"%u%2[a-z]\"", h, hu) == 2 && strcmp(wu, "px") == 0 &&
           strcmp(hu, "px") == 0;
}

/* The colour of pixel (x, y) of a PNG file, read back by cairo. */
static dfq_plot_color png_pixel(const char *path, int x, int y)
{
    cairo_surface_t *s = cairo_image_surface_create_from_png(path);
    ck_assert_int_eq(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
    ck_assert(x >= 0 && y >= 0 && x < cairo_image_surface_get_width(s) &&
              y < cairo_image_surface_get_height(s));
    size_t stride = (size_t)cairo_image_surface_get_stride(s);
    const unsigned char *row = cairo_image_surface_get_data(s) + (size_t)y * stride;
    uint32_t p = ((const uint32_t *)(const void *)row)[x];
    cairo_surface_destroy(s);
    dfq_plot_color k = {(uint8_t)(p >> 16), (uint8_t)(p >> 8), (uint8_t)p};
    return k;
}

/* A fresh temporary directory for a test's files; *path gets "DIR/name". */
static void temp_file(char *dir, char *path, size_t size, const char *name)
{
    if (dir[0] == '\0') {
        strcpy(dir, "/tmp/dfq_test_plot_XXXXXX");
        ck_assert_ptr_nonnull(mkdtemp(dir));
    }
    snprintf(path, size, "%s/%s", dir, name);
}

/* Checks that png_path and its SVG twin exist, are valid and have the figure's size, then
 * removes both. */
static void assert_written(const dfq_plot_figure *f, const char *png_path)
{
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    char svg[256];
    ck_assert_int_eq(dfq_plot_vector_path(svg, sizeof svg, png_path), DFQ_OK);
    unsigned w = 0, h = 0;
    ck_assert_msg(png_size(png_path, &w, &h), "%s is no PNG", png_path);
    ck_assert_uint_eq(w, (unsigned)in->width);
    ck_assert_uint_eq(h, (unsigned)in->height);
    w = h = 0;
    ck_assert_msg(svg_size(svg, &w, &h), "%s is no SVG", svg);
    ck_assert_uint_eq(w, (unsigned)in->width);
    ck_assert_uint_eq(h, (unsigned)in->height);
    /* drawn at the canvas's origin: the background fills exactly 0 0 .. W H (cairo 1.16 shifted
     * a replayed unbounded recording surface, background and all, by uninitialised extents) */
    char background[96];
    snprintf(background, sizeof background, "d=\"M 0 0 L %d 0 L %d %d L 0 %d Z", in->width, in->width,
             in->height, in->height);
    ck_assert_msg(strstr(svg_text, background), "%s: no background at the origin", svg);
    ck_assert_int_eq(remove(png_path), 0);
    ck_assert_int_eq(remove(svg), 0);
}

/* ---- figures ----------------------------------------------------------------------------- */

START_TEST(learning_curve_reports_its_mean_band_and_reference)
{
    double x[11], y1[11], y2[11];
    for (int i = 0; i < 11; i++) {
        x[i] = i;
        y1[i] = -10;
        y2[i] = -12 - (i == 4); /* the sd at x = 4 is sqrt(4.5) */
    }
    dfq_plot_run runs[2] = {{x, y1, 11}, {x, y2, 11}};
    dfq_plot_opts o = {.title = "test", .xlabel = "episode", .ylabel = "average reward"};
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_learning_curve(&f, runs, 2, -5.1, NULL, &o), DFQ_OK);
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    ck_assert_int_eq(in->width, 800);
    ck_assert_int_eq(in->height, 520);
    ck_assert_uint_eq(in->points, 11);  /* the mean at every x */
    ck_assert_uint_eq(in->legend, 3);   /* mean, band, reference */
    /* x: 0 .. 10 padded by 3 %; y: from the lowest band edge (at x = 4: mean -11.5, sd
     * sqrt 4.5) to the reference -5.1, padded by 6 % */
    ck_assert_double_eq_tol(in->axes.x0, -0.3, 1e-12);
    ck_assert_double_eq_tol(in->axes.x1, 10.3, 1e-12);
    double lo = -11.5 - sqrt(4.5), hi = -5.1, pad = 0.06 * (hi - lo);
    ck_assert_double_eq_tol(in->axes.y0, lo - pad, 1e-12);
    ck_assert_double_eq_tol(in->axes.y1, hi + pad, 1e-12);
    assert_ticks_of(in->xticks, in->nxticks, in->axes.x0, in->axes.x1);
    assert_ticks_of(in->yticks, in->nyticks, in->axes.y0, in->axes.y1);
    ck_assert(in->axes.left < in->axes.right && in->axes.right <= in->width);
    ck_assert(in->axes.top < in->axes.bottom && in->axes.bottom <= in->height);
    dfq_plot_figure_destroy(f);

    /* one run: no band, no band legend; the given ranges are kept */
    o.ymin = -20;
    o.ymax = 0;
    ck_assert_int_eq(dfq_plot_draw_learning_curve(&f, runs, 1, NAN, NULL, &o), DFQ_OK);
    in = dfq_plot_figure_info(f);
    ck_assert_uint_eq(in->legend, 1);
    ck_assert(in->axes.y0 == -20 && in->axes.y1 == 0);
    dfq_plot_figure_destroy(f);

    /* nothing to plot */
    double nan_y[2] = {NAN, NAN};
    dfq_plot_run none = {x, nan_y, 2};
    f = (dfq_plot_figure *)&none; /* must be reset to NULL */
    ck_assert_int_eq(dfq_plot_draw_learning_curve(&f, &none, 1, NAN, NULL, NULL), DFQ_ERR_EMPTY);
    ck_assert_ptr_null(f);
}
END_TEST

/* The fraction of the plot area's rows whose pixel in column col of the PNG is exactly k. */
static double column_share(const char *path, const dfq_plot_info *in, int col, dfq_plot_color k)
{
    int hit = 0, rows = 0;
    for (int y = (int)in->axes.top + 1; y < (int)in->axes.bottom - 1; y++, rows++)
        hit += same(png_pixel(path, col, y), k);
    return (double)hit / rows;
}

/* The pixel column of data x in a figure. */
static int column_of(const dfq_plot_info *in, double x)
{
    const dfq_plot_axes *a = &in->axes;
    return (int)floor(a->left + (x - a->x0) / (a->x1 - a->x0) * (a->right - a->left));
}

START_TEST(learning_curve_marks_the_changes_of_feature_space)
{
    double x[11], y[11];
    for (int i = 0; i < 11; i++) {
        x[i] = i;
        y[i] = -10 + 0.3 * i;
    }
    dfq_plot_run run = {x, y, 11};
    const dfq_plot_mark marks[] = {{2.5, DFQ_PLOT_MARK_NEW},        {5.5, DFQ_PLOT_MARK_REVERTED},
                                   {7.5, DFQ_PLOT_MARK_DISCARDED},  {99, DFQ_PLOT_MARK_KEPT},
                                   {NAN, DFQ_PLOT_MARK_NEW},        {4.5, DFQ_PLOT_MARK_KINDS}};
    dfq_plot_opts with = {.title = "marks", .marks = marks, .nmarks = 6};
    dfq_plot_opts unseen = {.title = "marks", .marks = marks + 3, .nmarks = 3}; /* none drawable */
    dfq_plot_opts none = {.title = "marks"};
    char dir[64] = "", png[3][256];
    temp_file(dir, png[0], sizeof png[0], "with.png");
    temp_file(dir, png[1], sizeof png[1], "unseen.png");
    temp_file(dir, png[2], sizeof png[2], "none.png");
    const dfq_plot_opts *opts[3] = {&with, &unseen, &none};
    dfq_plot_figure *f[3];
    for (int k = 0; k < 3; k++) {
        ck_assert_int_eq(dfq_plot_draw_learning_curve(&f[k], &run, 1, NAN, NULL, opts[k]), DFQ_OK);
        ck_assert_int_eq(dfq_plot_figure_write(f[k], png[k]), DFQ_OK);
    }
    const dfq_plot_info *in = dfq_plot_figure_info(f[0]);
    ck_assert_uint_eq(in->marks, 3); /* outside the range, at NaN, of no kind: not drawn */
    ck_assert_uint_eq(in->legend, 4); /* the curve and the three kinds drawn */
    ck_assert_uint_eq(dfq_plot_figure_info(f[1])->marks, 0);
    ck_assert_uint_eq(dfq_plot_figure_info(f[1])->legend, 1);
    ck_assert(in->axes.x0 == dfq_plot_figure_info(f[2])->axes.x0); /* marks never widen x */
    ck_assert(in->axes.x1 == dfq_plot_figure_info(f[2])->axes.x1);
    dfq_plot_color grey, red, dotted;
    double dash, gap;
    dfq_plot_mark_style(DFQ_PLOT_MARK_NEW, &grey, &dash, &gap);
    ck_assert(dash == 0);
    dfq_plot_mark_style(DFQ_PLOT_MARK_REVERTED, &red, &dash, &gap);
    ck_assert(dash > 0 && red.r > 2 * red.g);
    dfq_plot_mark_style(DFQ_PLOT_MARK_DISCARDED, &dotted, &dash, &gap);
    ck_assert(dash > 0 && !same(dotted, grey));
    /* each mark a column of its colour (the legend may hide a part), solid, dashed, dotted */
    ck_assert_double_ge(column_share(png[0], in, column_of(in, 2.5), grey), 0.7);
    double r = column_share(png[0], in, column_of(in, 5.5), red);
    ck_assert(r >= 0.35 && r <= 0.7);
    double d = column_share(png[0], in, column_of(in, 7.5), dotted);
    ck_assert(d >= 0.2 && d <= 0.5);
    /* without marks the columns hold none of them */
    ck_assert_double_eq(column_share(png[2], in, column_of(in, 2.5), grey), 0);
    ck_assert_double_eq(column_share(png[2], in, column_of(in, 5.5), red), 0);
    /* marks that are not drawn leave the picture exactly as without marks */
    static unsigned char bytes[2][1 << 20];
    size_t n[2];
    for (int k = 0; k < 2; k++) {
        FILE *file = fopen(png[k + 1], "rb");
        ck_assert_ptr_nonnull(file);
        n[k] = fread(bytes[k], 1, sizeof bytes[k], file);
        fclose(file);
        ck_assert_uint_lt(n[k], sizeof bytes[k]);
    }
    ck_assert_uint_eq(n[0], n[1]);
    ck_assert_int_eq(memcmp(bytes[0], bytes[1], n[0]), 0);
    for (int k = 0; k < 3; k++) {
        assert_written(f[k], png[k]);
        dfq_plot_figure_destroy(f[k]);
    }
    ck_assert_int_eq(rmdir(dir), 0);
}
END_TEST

START_TEST(scatter_reports_its_points_and_key)
{
    double x[5] = {0.1, 0.5, 0.9, 0.3, NAN}, y[5] = {0.2, 0.5, 0.8, 0.3, 0.4};
    int cls[5] = {0, 14, 35, -1, 2};
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_scatter(&f, x, y, cls, 5, 6, 6, NULL), DFQ_OK);
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    ck_assert_uint_eq(in->points, 3);  /* class -1 and the NaN point are left out */
    ck_assert_uint_eq(in->legend, 36); /* the key of the 6 x 6 tiling */
    ck_assert_double_eq_tol(in->axes.x0, 0.1 - 0.04 * 0.8, 1e-12);
    ck_assert_double_eq_tol(in->axes.x1, 0.9 + 0.04 * 0.8, 1e-12);
    ck_assert_double_eq_tol(in->axes.y0, 0.2 - 0.04 * 0.6, 1e-12);
    ck_assert_double_eq_tol(in->axes.y1, 0.8 + 0.04 * 0.6, 1e-12);
    /* the plot area is square, the key right of it */
    ck_assert_double_eq_tol(in->axes.right - in->axes.left, in->axes.bottom - in->axes.top, 1.0);
    ck_assert(in->width > in->axes.right + 6 * 18);
    dfq_plot_figure_destroy(f);
    /* plain classes 0 .. 35 are too many for a list legend; 0 .. 2 get one */
    ck_assert_int_eq(dfq_plot_draw_scatter(&f, x, y, cls, 5, 0, 0, NULL), DFQ_OK);
    ck_assert_uint_eq(dfq_plot_figure_info(f)->legend, 0);
    dfq_plot_figure_destroy(f);
    int few[5] = {0, 1, 2, 1, 0};
    ck_assert_int_eq(dfq_plot_draw_scatter(&f, x, y, few, 5, 0, 0, NULL), DFQ_OK);
    ck_assert_uint_eq(dfq_plot_figure_info(f)->legend, 3);
    ck_assert_uint_eq(dfq_plot_figure_info(f)->points, 4);
    dfq_plot_figure_destroy(f);
    for (int a = 0; a < 36; a++) { /* every tile its own colour and shape */
        dfq_plot_color k;
        int shape = -1;
        dfq_plot_tile_style(a, 6, &k, &shape);
        ck_assert(shape >= 0 && shape < DFQ_PLOT_MARKERS);
    }
}
END_TEST

START_TEST(value_scatter_colours_points_by_their_value)
{
    /* the last point has no position (skipped: its value does not stretch the scale), the third
     * no value (black, "no data") */
    const double x[4] = {0, 1, 2, NAN}, y[4] = {0, 2, 1, 1}, v[4] = {1, 3, NAN, 5};
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_value_scatter(&f, x, y, v, 4, DFQ_PLOT_CMAP_COLOR, "speed", NULL), DFQ_OK);
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    ck_assert_uint_eq(in->points, 2);
    ck_assert_uint_eq(in->missing, 1);
    ck_assert(in->vmin == 1 && in->vmax == 3);
    ck_assert(in->axes.x0 < 0 && in->axes.x1 > 2 && in->axes.y0 < 0 && in->axes.y1 > 2);
    char dir[32] = "", path[96];
    temp_file(dir, path, sizeof path, "values.png");
    ck_assert_int_eq(dfq_plot_figure_write(f, path), DFQ_OK);
    const dfq_plot_axes *a = &in->axes;
    for (int i = 0; i < 3; i++) { /* each marker's centre: its colour at alpha 0.85 over white */
        int px = (int)(a->left + (x[i] - a->x0) / (a->x1 - a->x0) * (a->right - a->left));
        int py = (int)(a->bottom - (y[i] - a->y0) / (a->y1 - a->y0) * (a->bottom - a->top));
        dfq_plot_color k = isnan(v[i]) ? black : dfq_plot_colormap(DFQ_PLOT_CMAP_COLOR, (v[i] - 1) / 2);
        dfq_plot_color got = png_pixel(path, px, py);
        int want[3] = {k.r, k.g, k.b}, have[3] = {got.r, got.g, got.b};
        for (int c = 0; c < 3; c++)
            ck_assert_msg(abs(have[c] - (int)lround(0.85 * want[c] + 0.15 * 255)) <= 6, "point %d: channel %d is %d",
                          i, c, have[c]);
    }
    assert_written(f, path);
    ck_assert_int_eq(rmdir(dir), 0);
    dfq_plot_figure_destroy(f);
    ck_assert_int_eq(dfq_plot_draw_value_scatter(&f, NULL, y, v, 4, 0, NULL, NULL), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(heatmap_reports_its_scale_and_black_cells)
{
    double v[3 * 4];
    for (int i = 0; i < 12; i++)
        v[i] = i;
    v[1 * 4 + 2] = NAN; /* row 1, column 2 */
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_heatmap(&f, v, 3, 4, NULL, DFQ_PLOT_CMAP_COLOR, "V", NULL),
                     DFQ_OK);
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    ck_assert_uint_eq(in->points, 11);
    ck_assert_uint_eq(in->missing, 1);
    ck_assert(in->vmin == 0 && in->vmax == 11);
    ck_assert(in->axes.x0 == 0 && in->axes.x1 == 4 && in->axes.y0 == 0 && in->axes.y1 == 3);
    /* the plot area has the extent's aspect 4:3 */
    ck_assert_double_eq_tol((in->axes.right - in->axes.left) / (in->axes.bottom - in->axes.top),
                            4.0 / 3.0, 0.01);
    /* written: the centre of every cell has its colour, the one without data is black */
    char dir[32] = "", path[96];
    temp_file(dir, path, sizeof path, "heat.png");
    ck_assert_int_eq(dfq_plot_figure_write(f, path), DFQ_OK);
    double cw = (in->axes.right - in->axes.left) / 4, ch = (in->axes.bottom - in->axes.top) / 3;
    for (int r = 0; r < 3; r++)
        for (int q = 0; q < 4; q++) {
            int px = (int)(in->axes.left + (q + 0.5) * cw);
            int py = (int)(in->axes.bottom - (r + 0.5) * ch);
            double val = v[r * 4 + q];
            dfq_plot_color want =
                isnan(val) ? black : dfq_plot_colormap(DFQ_PLOT_CMAP_COLOR, val / 11.0);
            dfq_plot_color got = png_pixel(path, px, py);
            ck_assert_msg(same(got, want), "cell (%d, %d): (%d, %d, %d), want (%d, %d, %d)", r, q,
                          got.r, got.g, got.b, want.r, want.g, want.b);
        }
    assert_written(f, path);
    ck_assert_int_eq(rmdir(dir), 0);
    dfq_plot_figure_destroy(f);
    /* a given colour scale is kept */
    dfq_plot_opts o = {.vmin = -1, .vmax = 20};
    ck_assert_int_eq(dfq_plot_draw_heatmap(&f, v, 3, 4, NULL, DFQ_PLOT_CMAP_GREY, NULL, &o),
                     DFQ_OK);
    ck_assert(dfq_plot_figure_info(f)->vmin == -1 && dfq_plot_figure_info(f)->vmax == 20);
    dfq_plot_figure_destroy(f);
    ck_assert(same(dfq_plot_colormap(DFQ_PLOT_CMAP_COLOR, 0.0), (dfq_plot_color){45, 20, 85}));
    ck_assert(same(dfq_plot_colormap(DFQ_PLOT_CMAP_GREY, 1.0), white));
    for (int k = 0; k <= 100; k++) /* no colour of either map is black */
        for (int m = 0; m < 2; m++) {
            dfq_plot_color p = dfq_plot_colormap(m, k / 100.0);
            ck_assert(p.r + p.g + p.b >= 100);
        }
}
END_TEST

START_TEST(image_grid_places_and_scales_images)
{
    float img[3][2][2] = {{{0, 1}, {0.5f, 0.25f}}, {{1, 1}, {1, 1}}, {{0, 0}, {0, 2}}};
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_image_grid(&f, &img[0][0][0], 3, 2, 2, 2, 3, 1, 128), DFQ_OK);
    const dfq_plot_info *in = dfq_plot_figure_info(f);
    ck_assert_int_eq(in->width, 1 + 2 * (6 + 1));
    ck_assert_int_eq(in->height, 1 + 2 * (6 + 1));
    ck_assert_uint_eq(in->points, 12);
    char dir[32] = "", path[96];
    /* without axes, drawing on it leaves it as it is */
    dfq_plot_figure_segment(f, 0, 0, 1, 1, 3.0, (dfq_plot_color){255, 0, 0});
    dfq_plot_figure_marker(f, 0.5, 0.5, DFQ_PLOT_SQUARE, 20, (dfq_plot_color){255, 0, 0});
    temp_file(dir, path, sizeof path, "images.png");
    ck_assert_int_eq(dfq_plot_figure_write(f, path), DFQ_OK);
    /* the raster is exact: every image pixel a 3 x 3 block of its grey, slot 3 empty */
    dfq_plot_color bg = {128, 128, 128};
    for (int k = 0; k < 4; k++) {
        int ox = 1 + (k % 2) * 7, oy = 1 + (k / 2) * 7;
        for (int j = 0; j < 6; j++)
            for (int i = 0; i < 6; i++) {
                uint8_t g = 128;
                if (k < 3) {
                    double val = img[k][j / 3][i / 3];
                    g = (uint8_t)lround(255 * (val > 1 ? 1 : val));
                }
                dfq_plot_color want = {g, g, g};
                ck_assert(same(png_pixel(path, ox + i, oy + j), want));
            }
        ck_assert(same(png_pixel(path, ox - 1, oy + 2), bg));
        ck_assert(same(png_pixel(path, ox + 2, oy - 1), bg));
    }
    assert_written(f, path);
    ck_assert_int_eq(rmdir(dir), 0);
    dfq_plot_figure_destroy(f);
}
END_TEST

START_TEST(figures_are_written_as_png_and_svg)
{
    double x[5] = {0, 1, 2, 3, 4}, y[5] = {-17.3, -9, -7, -6, -5.6};
    dfq_plot_series s = {x, y, NULL, NULL, 5, "run", NULL, dfq_plot_palette(1), 0, 0, 1};
    dfq_plot_refline ref = {-5.1, "optimum", {60, 60, 60}};
    dfq_plot_opts o = {.width = 320, .height = 240, .title = "round trip"};
    dfq_plot_figure *f;
    ck_assert_int_eq(dfq_plot_draw_lines(&f, &s, 1, &ref, 1, &o), DFQ_OK);
    ck_assert_uint_eq(dfq_plot_figure_info(f)->points, 5);
    ck_assert_uint_eq(dfq_plot_figure_info(f)->legend, 2);
    dfq_plot_figure_segment(f, 0, -17.3, 4, -5.6, 2.0, black); /* drawing on top of it */
    dfq_plot_figure_marker(f, 2, -7, DFQ_PLOT_DIAMOND, 8, black);
    char dir[32] = "", path[96];
    temp_file(dir, path, sizeof path, "plot.png");
    ck_assert_int_eq(dfq_plot_figure_write(f, path), DFQ_OK);
    assert_written(f, path);
    /* the high-level call writes both files too */
    ck_assert_int_eq(dfq_plot_lines(path, &s, 1, NULL, 0, &o), DFQ_OK);
    assert_written(f, path);
    /* an unwritable path fails cleanly and leaves nothing behind */
    char bad[160];
    snprintf(bad, sizeof bad, "%s/missing/plot.png", dir);
    ck_assert_int_eq(dfq_plot_figure_write(f, bad), DFQ_ERR_IO);
    ck_assert_int_eq(rmdir(dir), 0); /* empty: no temporary file left either */
    dfq_plot_figure_destroy(f);

    char v[16];
    ck_assert_int_eq(dfq_plot_vector_path(v, sizeof v, "a/fig.png"), DFQ_OK);
    ck_assert_str_eq(v, "a/fig.svg");
    ck_assert_int_eq(dfq_plot_vector_path(v, sizeof v, "fig"), DFQ_OK);
    ck_assert_str_eq(v, "fig.svg");
    ck_assert_int_eq(dfq_plot_vector_path(v, sizeof v, ".png"), DFQ_OK);
    ck_assert_str_eq(v, ".png.svg");
    ck_assert_int_eq(dfq_plot_vector_path(v, 8, "abcdefgh.png"), DFQ_ERR_SIZE);
}
END_TEST

START_TEST(bad_arguments_are_rejected)
{
    dfq_plot_figure *f = (dfq_plot_figure *)&f;
    double v[4] = {1, 2, 3, 4}, bad_extent[4] = {1, 0, 0, 1};
    ck_assert_int_eq(dfq_plot_draw_heatmap(&f, v, 2, 2, bad_extent, 0, NULL, NULL),
                     DFQ_ERR_INVALID);
    ck_assert_ptr_null(f);
    ck_assert_int_eq(dfq_plot_draw_heatmap(&f, NULL, 2, 2, NULL, 0, NULL, NULL), DFQ_ERR_INVALID);
    float img[4] = {0};
    ck_assert_int_eq(dfq_plot_draw_image_grid(&f, img, 1, 2, 2, 1, 0, 1, 0), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_plot_draw_image_grid(&f, img, 1, 2, 2, 1, 10000, 1, 0), DFQ_ERR_INVALID);
    dfq_plot_opts tiny = {.width = 50, .height = 50};
    dfq_plot_series s = {v, v, NULL, NULL, 4, NULL, NULL, black, 0, 0, 0};
    ck_assert_int_eq(dfq_plot_draw_lines(&f, &s, 1, NULL, 0, &tiny), DFQ_ERR_INVALID);
    ck_assert_ptr_null(f);
    ck_assert_int_eq(dfq_plot_draw_scatter(&f, v, v, NULL, 4, 65, 6, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_plot_figure_write(NULL, "x.png"), DFQ_ERR_INVALID);
    dfq_plot_figure_destroy(NULL);
}
END_TEST

/* Runs draw() with the k-th allocation failing, k = 1, 2, ... until it succeeds: every
 * failure must report DFQ_ERR_NOMEM and leave no block allocated. */
static void fail_each_allocation(int (*draw)(dfq_plot_figure **), const char *what)
{
    long base = dfq_alloc_live();
    for (long k = 1;; k++) {
        dfq_plot_figure *f = NULL;
        dfq_alloc_fail_after(k);
        int rc = draw(&f);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK) {
            ck_assert_msg(k > 1, "%s allocated nothing", what);
            dfq_plot_figure_destroy(f);
            break;
        }
        ck_assert_msg(rc == DFQ_ERR_NOMEM, "%s, allocation %ld failing: %s", what, k,
                      dfq_error_name(rc));
        ck_assert_ptr_null(f);
        ck_assert_msg(dfq_alloc_live() == base, "%s leaks after allocation %ld fails", what, k);
    }
    ck_assert_int_eq(dfq_alloc_live(), base);
}

static int draw_curve(dfq_plot_figure **f)
{
    dfq_plot_run runs[2] = {{run0_x, run0_y, 10}, {run1_x, run1_y, 7}};
    return dfq_plot_draw_learning_curve(f, runs, 2, -5.1, NULL, NULL);
}

static int draw_scatter(dfq_plot_figure **f)
{
    static const int cls[7] = {0, 1, 2, 3, 40, -1, 5};
    return dfq_plot_draw_scatter(f, run1_x, run1_y, cls, 7, 0, 0, NULL);
}

static int draw_heatmap(dfq_plot_figure **f)
{
    return dfq_plot_draw_heatmap(f, run0_y, 2, 5, NULL, DFQ_PLOT_CMAP_GREY, "v", NULL);
}

static int draw_images(dfq_plot_figure **f)
{
    static const float img[8] = {0, 0.5f, 1, 0.25f, 1, 1, 0, 0};
    return dfq_plot_draw_image_grid(f, img, 2, 2, 2, 2, 2, 1, 255);
}

START_TEST(allocation_failures_leak_nothing)
{
    fail_each_allocation(draw_curve, "learning curve");
    fail_each_allocation(draw_scatter, "scatter");
    fail_each_allocation(draw_heatmap, "heat map");
    fail_each_allocation(draw_images, "image grid");
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("plot");
    TCase *numbers = tcase_create("numbers");
    tcase_add_test(numbers, nice_ticks_of_known_ranges);
    tcase_add_test(numbers, nice_ticks_match_the_exact_reference);
    tcase_add_test(numbers, tick_labels_are_formatted_for_their_step);
    tcase_add_test(numbers, curve_stats_match_the_reference);
    tcase_add_test(numbers, neighbouring_tiles_never_share_a_colour);
    suite_add_tcase(s, numbers);
    TCase *figures = tcase_create("figures");
    tcase_add_test(figures, learning_curve_reports_its_mean_band_and_reference);
    tcase_add_test(figures, learning_curve_marks_the_changes_of_feature_space);
    tcase_add_test(figures, scatter_reports_its_points_and_key);
    tcase_add_test(figures, heatmap_reports_its_scale_and_black_cells);
    tcase_add_test(figures, value_scatter_colours_points_by_their_value);
    tcase_add_test(figures, image_grid_places_and_scales_images);
    tcase_add_test(figures, figures_are_written_as_png_and_svg);
    tcase_add_test(figures, bad_arguments_are_rejected);
    tcase_add_test(figures, allocation_failures_leak_nothing);
    tcase_set_timeout(figures, 120);
    suite_add_tcase(s, figures);
    return s;
}
