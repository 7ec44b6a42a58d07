/* test_plot.c: tools/common/dfq_plot (canvas, font, ticks, figures) checked pixel by pixel:
 * lines through the expected pixels, bands over the expected region, glyph bitmaps, nice ticks
 * and learning-curve statistics against tests/reference/plot_reference.py, black "no data"
 * cells, PNG files read back with libpng, and allocation failures that leak nothing. */
#include "dfq_check.h"

#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot.h"
#include "dfq_plot_font.h"

#include "reference/plot_reference.inc"

static const dfq_plot_color white = {255, 255, 255};
static const dfq_plot_color black = {0, 0, 0};
static const dfq_plot_color red = {255, 0, 0};

static int same(dfq_plot_color a, dfq_plot_color b)
{
    return a.r == b.r && a.g == b.g && a.b == b.b;
}

static dfq_plot_canvas *blank(int w, int h)
{
    dfq_plot_canvas *c = NULL;
    ck_assert_int_eq(dfq_plot_canvas_create(&c, w, h, white), DFQ_OK);
    return c;
}

#define ASSERT_PIXEL(c, x, y, want)                                                            \
    do {                                                                                       \
        dfq_plot_color got_ = dfq_plot_get((c), (x), (y));                                     \
        ck_assert_msg(same(got_, (want)), "pixel (%d, %d) is (%d, %d, %d), want (%d, %d, %d)", \
                      (int)(x), (int)(y), got_.r, got_.g, got_.b, (want).r, (want).g, (want).b); \
    } while (0)

/* The pixel of data point (x, y) in the canvas's axes. */
static void data_px(const dfq_plot_canvas *c, double x, double y, int *px, int *py)
{
    const dfq_plot_axes *a = &c->axes;
    *px = (int)floor(a->left + (x - a->x0) / (a->x1 - a->x0) * (a->right - a->left));
    *py = (int)floor(a->bottom - (y - a->y0) / (a->y1 - a->y0) * (a->bottom - a->top));
}

/* ---- lines, bands, markers --------------------------------------------------------------- */

START_TEST(horizontal_line_covers_exactly_its_row)
{
    dfq_plot_canvas *c = blank(64, 48);
    double x[2] = {10.0, 50.0}, y[2] = {20.5, 20.5};
    ck_assert_int_eq(dfq_plot_polyline(c, x, y, 2, 1.0, red, 0, 0), DFQ_OK);
    for (int i = 10; i < 50; i++) {
        ASSERT_PIXEL(c, i, 20, red);
        ASSERT_PIXEL(c, i, 19, white);
        ASSERT_PIXEL(c, i, 21, white);
    }
    /* round caps: the pixels beyond each end are half covered (centre 0.5 px from the end) */
    dfq_plot_color half = {255, 128, 128};
    ASSERT_PIXEL(c, 9, 20, half);
    ASSERT_PIXEL(c, 50, 20, half);
    ASSERT_PIXEL(c, 8, 20, white);
    ASSERT_PIXEL(c, 51, 20, white);
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(diagonal_and_wide_lines_hit_the_expected_pixels)
{
    dfq_plot_canvas *c = blank(64, 48);
    double x[2] = {0.5, 30.5}, y[2] = {0.5, 30.5};
    ck_assert_int_eq(dfq_plot_polyline(c, x, y, 2, 1.0, black, 0, 0), DFQ_OK);
    for (int k = 0; k <= 30; k++) {
        ASSERT_PIXEL(c, k, k, black);   /* centre on the line */
        if (k + 2 < 64)
            ASSERT_PIXEL(c, k + 2, k, white); /* 1.41 px away: untouched */
        if (k >= 2)
            ASSERT_PIXEL(c, k - 2, k, white);
        if (k + 1 <= 30) { /* 0.71 px away: partly covered, so neither black nor white */
            dfq_plot_color p = dfq_plot_get(c, k + 1, k);
            ck_assert(p.r > 0 && p.r < 255);
        }
    }
    double vx[2] = {50.5, 50.5}, vy[2] = {5.0, 40.0};
    ck_assert_int_eq(dfq_plot_polyline(c, vx, vy, 2, 3.0, red, 0, 0), DFQ_OK);
    for (int j = 5; j < 40; j++) {
        ASSERT_PIXEL(c, 48, j, white);
        ASSERT_PIXEL(c, 49, j, red);
        ASSERT_PIXEL(c, 50, j, red);
        ASSERT_PIXEL(c, 51, j, red);
        ASSERT_PIXEL(c, 52, j, white);
    }
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(dashed_line_alternates_dashes_and_gaps)
{
    dfq_plot_canvas *c = blank(64, 20);
    double x[2] = {0.0, 60.0}, y[2] = {10.5, 10.5};
    ck_assert_int_eq(dfq_plot_polyline(c, x, y, 2, 1.0, black, 6, 4), DFQ_OK);
    for (int i = 0; i < 60; i++) {
        int on = i % 10 < 6;
        ASSERT_PIXEL(c, i, 10, on ? black : white);
        ASSERT_PIXEL(c, i, 9, white);
    }
    /* a NaN point breaks the line */
    double bx[3] = {0.0, NAN, 60.0}, by[3] = {3.5, 3.5, 3.5};
    ck_assert_int_eq(dfq_plot_polyline(c, bx, by, 3, 1.0, black, 0, 0), DFQ_OK);
    ASSERT_PIXEL(c, 30, 3, white);
    ck_assert_int_eq(dfq_plot_polyline(c, x, y, 2, 0.0, black, 0, 0), DFQ_ERR_INVALID);
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(filled_band_covers_the_expected_region)
{
    dfq_plot_canvas *c = blank(64, 48);
    double x[4] = {10, 30, 30, 10}, y[4] = {5, 5, 15, 15};
    ck_assert_int_eq(dfq_plot_polygon(c, x, y, 4, red, 1.0), DFQ_OK);
    for (int j = 0; j < 48; j++)
        for (int i = 0; i < 64; i++)
            ASSERT_PIXEL(c, i, j, (i >= 10 && i < 30 && j >= 5 && j < 15) ? red : white);
    dfq_plot_canvas_destroy(c);

    /* A slanted band y in (10 + x/2, 20 + x/2), x in [0, 40]: pixels more than a pixel
     * inside are fully covered, those more than a pixel outside untouched, and the total
     * coverage is the area 40 x 10. */
    c = blank(64, 48);
    double bx[4] = {0, 40, 40, 0}, by[4] = {10, 30, 40, 20};
    ck_assert_int_eq(dfq_plot_polygon(c, bx, by, 4, black, 1.0), DFQ_OK);
    double area = 0.0;
    for (int j = 0; j < 48; j++)
        for (int i = 0; i < 64; i++) {
            double cx = i + 0.5, cy = j + 0.5;
            double lo = 10 + cx / 2, hi = 20 + cx / 2, d = 1.0 * sqrt(1.25); /* 1 px normal */
            dfq_plot_color p = dfq_plot_get(c, i, j);
            area += (255 - p.r) / 255.0;
            int inside = cx > 1 && cx < 39 && cy > lo + d && cy < hi - d;
            int outside = cx < -1 || cx > 41 || cy < lo - d || cy > hi + d;
            if (inside)
                ASSERT_PIXEL(c, i, j, black);
            if (outside)
                ASSERT_PIXEL(c, i, j, white);
        }
    ck_assert_msg(fabs(area - 400.0) < 2.0, "covered area %.3f, want 400", area);
    dfq_plot_canvas_destroy(c);

    /* edges inside a pixel row: rows 5 and 14 are covered 3/4 and 1/2 */
    c = blank(40, 24);
    double fx[4] = {10, 30, 30, 10}, fy[4] = {5.25, 5.25, 14.5, 14.5};
    ck_assert_int_eq(dfq_plot_polygon(c, fx, fy, 4, black, 1.0), DFQ_OK);
    dfq_plot_color three_quarters = {64, 64, 64}, half_grey = {128, 128, 128};
    for (int i = 10; i < 30; i++) {
        ASSERT_PIXEL(c, i, 4, white);
        ASSERT_PIXEL(c, i, 5, three_quarters);
        ASSERT_PIXEL(c, i, 6, black);
        ASSERT_PIXEL(c, i, 13, black);
        ASSERT_PIXEL(c, i, 14, half_grey);
        ASSERT_PIXEL(c, i, 15, white);
    }
    dfq_plot_canvas_destroy(c);

    /* half transparent: the exact blend over white */
    c = blank(16, 16);
    double sx[4] = {2, 12, 12, 2}, sy[4] = {2, 2, 12, 12};
    ck_assert_int_eq(dfq_plot_polygon(c, sx, sy, 4, red, 0.5), DFQ_OK);
    dfq_plot_color pink = {255, 128, 128};
    ASSERT_PIXEL(c, 7, 7, pink);
    ASSERT_PIXEL(c, 1, 7, white);
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(markers_have_their_shapes)
{
    dfq_plot_canvas *c = blank(80, 20);
    for (int s = 0; s < DFQ_PLOT_MARKERS; s++)
        dfq_plot_marker(c, 10 + 20 * s, 10, s, 12, black, 1.0);
    for (int s = 0; s < DFQ_PLOT_MARKERS; s++) {
        int cx = 10 + 20 * s;
        ASSERT_PIXEL(c, cx, 10, black);
        ASSERT_PIXEL(c, cx - 1, 9, black);
        ASSERT_PIXEL(c, cx + 9, 10, white);
        long upper = 0, lower = 0;
        for (int j = 0; j < 20; j++)
            for (int i = cx - 9; i < cx + 9; i++)
                *(j < 10 ? &upper : &lower) += 255 - dfq_plot_get(c, i, j).r;
        if (s == DFQ_PLOT_TRIANGLE) { /* area above the centroid : below = 4 : 5 */
            ck_assert_msg(upper * 10 < lower * 9, "triangle points up: %ld above, %ld below",
                          upper, lower);
            ASSERT_PIXEL(c, cx - 3, 4, white); /* narrow near the apex ... */
            ASSERT_PIXEL(c, cx - 5, 12, black); /* ... wide at the base */
        } else
            ck_assert_msg(labs(upper - lower) * 10 < upper + lower, "shape %d is symmetric", s);
    }
    /* the square fills its corners, the diamond and the circle do not */
    ASSERT_PIXEL(c, 30 - 5, 10 - 5, black);
    ASSERT_PIXEL(c, 70 - 5, 10 - 5, white);
    ASSERT_PIXEL(c, 10 - 6, 10 - 6, white);
    dfq_plot_canvas_destroy(c);
}
END_TEST

/* ---- text -------------------------------------------------------------------------------- */

/* The font's 'A' and '4', drawn again here as the test's own expectation. */
static const char *const glyph_A[9] = {"...#...", "..#.#..", "..#.#..", ".#...#.", ".#...#.",
                                       ".#####.", "#.....#", "#.....#", "#.....#"};
static const char *const glyph_4[9] = {"....#.", "...##.", "..#.#.", ".#..#.", "#...#.",
                                       "######", "....#.", "....#.", "....#."};

START_TEST(glyph_renders_the_expected_bitmap)
{
    dfq_plot_canvas *c = blank(40, 30);
    dfq_plot_text(c, 10, 5, "A", black, 1, 0);
    for (int j = 0; j < 30; j++)
        for (int i = 0; i < 40; i++) {
            int r = j - 5, q = i - 10;
            int ink = r >= 0 && r < 9 && q >= 0 && q < 7 && glyph_A[r][q] == '#';
            ASSERT_PIXEL(c, i, j, ink ? black : white);
        }
    dfq_plot_canvas_destroy(c);

    /* scale 2: every font pixel becomes a 2 x 2 block; anchored at its baseline, centred */
    c = blank(40, 40);
    dfq_plot_text(c, 20, 30, "4", red, 2, DFQ_PLOT_CENTER | DFQ_PLOT_BASELINE);
    int w = dfq_plot_text_width("4", 2, 0); /* 7 columns advance, less the 1-column gap */
    ck_assert_int_eq(w, 12);
    int x0 = 20 - w / 2, y0 = 30 - 18;
    for (int j = 0; j < 40; j++)
        for (int i = 0; i < 40; i++) {
            int r = (j - y0) >> 1, q = (i - x0) >> 1;
            int ink = j >= y0 && i >= x0 && r < 9 && q < 6 && glyph_4[r][q] == '#';
            ASSERT_PIXEL(c, i, j, ink ? red : white);
        }
    dfq_plot_canvas_destroy(c);

    /* rotated: text space (u, v) goes to canvas (x + v, y - 1 - u), reading upwards */
    c = blank(30, 30);
    dfq_plot_text(c, 10, 20, "A", black, 1, DFQ_PLOT_ROTATE);
    for (int r = 0; r < 9; r++)
        for (int q = 0; q < 7; q++)
            ASSERT_PIXEL(c, 10 + r, 20 - 1 - q, glyph_A[r][q] == '#' ? black : white);
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(font_table_is_complete_and_well_formed)
{
    for (uint32_t cp = 0x20; cp <= 0x7E; cp++) {
        const dfq_plot_glyph *g = dfq_plot_font_glyph(cp);
        ck_assert_msg(g->codepoint == cp, "glyph for 0x%02x is 0x%02x", cp, g->codepoint);
        int ink = 0;
        for (int r = 0; r < DFQ_PLOT_FONT_ROWS; r++) {
            const char *row = g->rows[r];
            if (!row)
                continue;
            ck_assert_msg(strlen(row) <= DFQ_PLOT_FONT_COLS, "'%c' row %d too wide", cp, r);
            ck_assert_msg(strspn(row, "#.") == strlen(row), "'%c' row %d: bad character", cp, r);
            ink += (int)(strlen(row) - strspn(row, "."));
        }
        ck_assert_msg((ink > 0) == (cp != ' '), "'%c' has %d ink pixels", cp, ink);
        /* capitals and digits sit on the baseline: ink in the last cap row */
        if ((cp >= 'A' && cp <= 'Z') || (cp >= '0' && cp <= '9'))
            ck_assert_msg(strchr(g->rows[DFQ_PLOT_FONT_CAP - 1], '#'), "'%c' off the baseline", cp);
    }
    ck_assert_uint_eq(dfq_plot_font_glyph(0x00B1)->codepoint, 0x00B1); /* ± */
    ck_assert_uint_eq(dfq_plot_font_glyph(0x2212)->codepoint, 0x2212); /* − */
    ck_assert_uint_eq(dfq_plot_font_glyph(0x4E00)->codepoint, 0xFFFD); /* not in the font */
    /* digits share one advance so that numbers line up */
    ck_assert_int_eq(dfq_plot_text_width("111", 1, 0), dfq_plot_text_width("888", 1, 0));
    ck_assert_int_eq(dfq_plot_text_width("", 1, 0), 0);
}
END_TEST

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

/* ---- figures ----------------------------------------------------------------------------- */

START_TEST(learning_curve_draws_mean_band_and_reference)
{
    double x[11], y1[11], y2[11];
    for (int i = 0; i < 11; i++) {
        x[i] = i;
        y1[i] = -10;
        y2[i] = -12;
    }
    dfq_plot_run runs[2] = {{x, y1, 11}, {x, y2, 11}};
    dfq_plot_opts o = {0};
    o.no_grid = 1;
    o.ymin = -20;
    o.ymax = 0;
    o.title = "test";
    o.xlabel = "episode";
    o.ylabel = "average reward";
    dfq_plot_canvas *c;
    ck_assert_int_eq(dfq_plot_draw_learning_curve(&c, runs, 2, -5.1, NULL, &o), DFQ_OK);
    dfq_plot_color blue = dfq_plot_palette(0);
    int px, py;
    data_px(c, 5.0, -11.0, &px, &py); /* the mean */
    ASSERT_PIXEL(c, px, py, blue);
    /* inside the band (sd = sqrt 2 = 1.41): the band colour over white */
    dfq_plot_color band = {(uint8_t)lround(255 + (blue.r - 255) * 0.22),
                           (uint8_t)lround(255 + (blue.g - 255) * 0.22),
                           (uint8_t)lround(255 + (blue.b - 255) * 0.22)};
    data_px(c, 5.0, -11.0 + 1.2, &px, &py);
    ASSERT_PIXEL(c, px, py, band);
    data_px(c, 5.0, -11.0 - 1.2, &px, &py);
    ASSERT_PIXEL(c, px, py, band);
    data_px(c, 5.0, -11.0 + 1.7, &px, &py);
    ASSERT_PIXEL(c, px, py, white);
    /* the reference line is dashed: along its row, dark dashes alternate with paper */
    data_px(c, 0.0, -5.1, &px, &py);
    int dark = 0, light = 0;
    for (int i = (int)c->axes.left + 2; i < (int)c->axes.right - 2; i++) {
        dfq_plot_color p = dfq_plot_get(c, i, py);
        dark += p.r < 100;
        light += p.r == 255;
    }
    double frac = (double)dark / (dark + light);
    ck_assert_msg(dark > 0 && frac > 0.5 && frac < 0.75, "dashes: %d dark, %d light", dark, light);
    dfq_plot_canvas_destroy(c);

    /* nothing to plot */
    double nan_y[2] = {NAN, NAN};
    dfq_plot_run none = {x, nan_y, 2};
    c = (dfq_plot_canvas *)&none; /* must be reset to NULL */
    ck_assert_int_eq(dfq_plot_draw_learning_curve(&c, &none, 1, NAN, NULL, NULL), DFQ_ERR_EMPTY);
    ck_assert_ptr_null(c);
}
END_TEST

START_TEST(scatter_points_take_their_tile_style)
{
    double x[3] = {0.1, 0.5, 0.9}, y[3] = {0.1, 0.5, 0.9};
    int cls[3] = {0, 14, 35};
    dfq_plot_opts o = {0};
    o.xmin = o.ymin = 0;
    o.xmax = o.ymax = 1;
    o.no_grid = 1;
    dfq_plot_canvas *c;
    ck_assert_int_eq(dfq_plot_draw_scatter(&c, x, y, cls, 3, 6, 6, &o), DFQ_OK);
    for (int i = 0; i < 3; i++) {
        dfq_plot_color k;
        dfq_plot_tile_style(cls[i], 6, &k, NULL);
        dfq_plot_color want = {(uint8_t)lround(255 + (k.r - 255) * 0.85),
                               (uint8_t)lround(255 + (k.g - 255) * 0.85),
                               (uint8_t)lround(255 + (k.b - 255) * 0.85)};
        int px, py;
        data_px(c, x[i], y[i], &px, &py);
        ASSERT_PIXEL(c, px, py, want);
    }
    int px, py;
    data_px(c, 0.3, 0.7, &px, &py);
    ASSERT_PIXEL(c, px, py, white);
    /* the plot area is square */
    ck_assert_double_eq_tol(c->axes.right - c->axes.left, c->axes.bottom - c->axes.top, 1.0);
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(heatmap_cells_without_data_are_black)
{
    double v[3 * 4];
    for (int i = 0; i < 12; i++)
        v[i] = i;
    v[1 * 4 + 2] = NAN; /* row 1, column 2 */
    dfq_plot_canvas *c;
    ck_assert_int_eq(dfq_plot_draw_heatmap(&c, v, 3, 4, NULL, DFQ_PLOT_CMAP_COLOR, "V", NULL),
                     DFQ_OK);
    for (int r = 0; r < 3; r++)
        for (int q = 0; q < 4; q++) {
            int x0, y0, x1, y1; /* the cell's pixels, less a one-pixel border */
            data_px(c, q, r + 1, &x0, &y0);
            data_px(c, q + 1, r, &x1, &y1);
            double val = v[r * 4 + q];
            dfq_plot_color want =
                isnan(val) ? black : dfq_plot_colormap(DFQ_PLOT_CMAP_COLOR, (val - 0.0) / 11.0);
            for (int j = y0 + 1; j < y1 - 1; j++)
                for (int i = x0 + 1; i < x1 - 1; i++)
                    ASSERT_PIXEL(c, i, j, want);
        }
    ck_assert(same(dfq_plot_colormap(DFQ_PLOT_CMAP_COLOR, 0.0), (dfq_plot_color){45, 20, 85}));
    ck_assert(same(dfq_plot_colormap(DFQ_PLOT_CMAP_GREY, 1.0), white));
    for (int k = 0; k <= 100; k++) /* no colour of either map is black */
        for (int m = 0; m < 2; m++) {
            dfq_plot_color p = dfq_plot_colormap(m, k / 100.0);
            ck_assert(p.r + p.g + p.b >= 100);
        }
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(image_grid_places_and_scales_images)
{
    float img[3][2][2] = {{{0, 1}, {0.5f, 0.25f}}, {{1, 1}, {1, 1}}, {{0, 0}, {0, 2}}};
    dfq_plot_canvas *c;
    ck_assert_int_eq(dfq_plot_draw_image_grid(&c, &img[0][0][0], 3, 2, 2, 2, 3, 1, 128), DFQ_OK);
    ck_assert_int_eq(c->width, 1 + 2 * (6 + 1));
    ck_assert_int_eq(c->height, 1 + 2 * (6 + 1));
    dfq_plot_color bg = {128, 128, 128};
    for (int k = 0; k < 4; k++) { /* slot 3 is empty */
        int ox = 1 + (k % 2) * 7, oy = 1 + (k / 2) * 7;
        for (int j = 0; j < 6; j++)
            for (int i = 0; i < 6; i++) {
                uint8_t g = 128;
                if (k < 3) {
                    double val = img[k][j / 3][i / 3];
                    g = (uint8_t)lround(255 * (val > 1 ? 1 : val));
                }
                dfq_plot_color want = {g, g, g};
                ASSERT_PIXEL(c, ox + i, oy + j, want);
            }
        ASSERT_PIXEL(c, ox - 1, oy + 2, bg);
        ASSERT_PIXEL(c, ox + 2, oy - 1, bg);
    }
    dfq_plot_canvas_destroy(c);
}
END_TEST

/* ---- files and failures ------------------------------------------------------------------ */

START_TEST(png_reads_back_with_the_same_bytes)
{
    double x[5] = {0, 1, 2, 3, 4}, y[5] = {-17.3, -9, -7, -6, -5.6};
    dfq_plot_series s = {x, y, NULL, NULL, 5, "run", NULL, dfq_plot_palette(1), 0, 0, 1};
    dfq_plot_opts o = {0};
    o.width = 320;
    o.height = 240;
    o.title = "round trip";
    dfq_plot_canvas *c;
    ck_assert_int_eq(dfq_plot_draw_lines(&c, &s, 1, NULL, 0, &o), DFQ_OK);
    char dir[] = "/tmp/dfq_test_plot_XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char path[128];
    snprintf(path, sizeof path, "%s/plot.png", dir);
    ck_assert_int_eq(dfq_plot_canvas_write(c, path), DFQ_OK);

    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    ck_assert_msg(png_image_begin_read_from_file(&im, path), "libpng: %s", im.message);
    ck_assert_uint_eq(im.width, 320);
    ck_assert_uint_eq(im.height, 240);
    im.format = PNG_FORMAT_RGB;
    size_t bytes = PNG_IMAGE_SIZE(im);
    ck_assert_uint_eq(bytes, (size_t)320 * 240 * 3);
    unsigned char *buf = malloc(bytes);
    ck_assert_ptr_nonnull(buf);
    ck_assert(png_image_finish_read(&im, NULL, buf, 0, NULL));
    ck_assert_int_eq(memcmp(buf, c->rgb, bytes), 0);
    free(buf);

    /* the high-level call writes the same picture */
    char path2[128];
    snprintf(path2, sizeof path2, "%s/plot2.png", dir);
    ck_assert_int_eq(dfq_plot_lines(path2, &s, 1, NULL, 0, &o), DFQ_OK);
    FILE *f1 = fopen(path, "rb"), *f2 = fopen(path2, "rb");
    ck_assert(f1 && f2);
    int d1, d2, differ = 0;
    do {
        d1 = fgetc(f1);
        d2 = fgetc(f2);
        differ |= d1 != d2;
    } while (d1 != EOF && d2 != EOF);
    fclose(f1);
    fclose(f2);
    ck_assert_msg(!differ, "dfq_plot_lines wrote a different file");

    /* an unwritable path fails cleanly and leaves nothing behind */
    char bad[160];
    snprintf(bad, sizeof bad, "%s/missing/plot.png", dir);
    ck_assert_int_eq(dfq_plot_canvas_write(c, bad), DFQ_ERR_IO);
    remove(path);
    remove(path2);
    ck_assert_int_eq(rmdir(dir), 0); /* empty: no temporary file left either */
    dfq_plot_canvas_destroy(c);
}
END_TEST

START_TEST(bad_arguments_are_rejected)
{
    dfq_plot_canvas *c = (dfq_plot_canvas *)&c;
    ck_assert_int_eq(dfq_plot_canvas_create(&c, 0, 10, white), DFQ_ERR_INVALID);
    ck_assert_ptr_null(c);
    ck_assert_int_eq(dfq_plot_canvas_create(NULL, 10, 10, white), DFQ_ERR_INVALID);
    double v[4] = {1, 2, 3, 4}, bad_extent[4] = {1, 0, 0, 1};
    ck_assert_int_eq(dfq_plot_draw_heatmap(&c, v, 2, 2, bad_extent, 0, NULL, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_plot_draw_heatmap(&c, NULL, 2, 2, NULL, 0, NULL, NULL), DFQ_ERR_INVALID);
    float img[4] = {0};
    ck_assert_int_eq(dfq_plot_draw_image_grid(&c, img, 1, 2, 2, 1, 0, 1, 0), DFQ_ERR_INVALID);
    dfq_plot_opts tiny = {0};
    tiny.width = 50;
    tiny.height = 50;
    dfq_plot_series s = {v, v, NULL, NULL, 4, NULL, NULL, black, 0, 0, 0};
    ck_assert_int_eq(dfq_plot_draw_lines(&c, &s, 1, NULL, 0, &tiny), DFQ_ERR_INVALID);
    ck_assert_ptr_null(c);
    dfq_plot_canvas_destroy(NULL);
}
END_TEST

/* Runs draw() with the k-th allocation failing, k = 1, 2, ... until it succeeds: every
 * failure must report DFQ_ERR_NOMEM and leave no block allocated. */
static void fail_each_allocation(int (*draw)(dfq_plot_canvas **), const char *what)
{
    long base = dfq_alloc_live();
    for (long k = 1;; k++) {
        dfq_plot_canvas *c = NULL;
        dfq_alloc_fail_after(k);
        int rc = draw(&c);
        dfq_alloc_fail_after(0);
        if (rc == DFQ_OK) {
            ck_assert_msg(k > 1, "%s allocated nothing", what);
            dfq_plot_canvas_destroy(c);
            break;
        }
        ck_assert_msg(rc == DFQ_ERR_NOMEM, "%s, allocation %ld failing: %s", what, k,
                      dfq_error_name(rc));
        ck_assert_ptr_null(c);
        ck_assert_msg(dfq_alloc_live() == base, "%s leaks after allocation %ld fails", what, k);
    }
    ck_assert_int_eq(dfq_alloc_live(), base);
}

static int draw_curve(dfq_plot_canvas **c)
{
    dfq_plot_run runs[2] = {{run0_x, run0_y, 10}, {run1_x, run1_y, 7}};
    return dfq_plot_draw_learning_curve(c, runs, 2, -5.1, NULL, NULL);
}

static int draw_scatter(dfq_plot_canvas **c)
{
    static const int cls[7] = {0, 1, 2, 3, 40, -1, 5};
    return dfq_plot_draw_scatter(c, run1_x, run1_y, cls, 7, 0, 0, NULL);
}

static int draw_heatmap(dfq_plot_canvas **c)
{
    return dfq_plot_draw_heatmap(c, run0_y, 2, 5, NULL, DFQ_PLOT_CMAP_GREY, "v", NULL);
}

static int draw_images(dfq_plot_canvas **c)
{
    static const float img[8] = {0, 0.5f, 1, 0.25f, 1, 1, 0, 0};
    return dfq_plot_draw_image_grid(c, img, 2, 2, 2, 2, 2, 1, 255);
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
    TCase *canvas = tcase_create("canvas");
    tcase_add_test(canvas, horizontal_line_covers_exactly_its_row);
    tcase_add_test(canvas, diagonal_and_wide_lines_hit_the_expected_pixels);
    tcase_add_test(canvas, dashed_line_alternates_dashes_and_gaps);
    tcase_add_test(canvas, filled_band_covers_the_expected_region);
    tcase_add_test(canvas, markers_have_their_shapes);
    tcase_add_test(canvas, glyph_renders_the_expected_bitmap);
    tcase_add_test(canvas, font_table_is_complete_and_well_formed);
    suite_add_tcase(s, canvas);
    TCase *numbers = tcase_create("numbers");
    tcase_add_test(numbers, nice_ticks_of_known_ranges);
    tcase_add_test(numbers, nice_ticks_match_the_exact_reference);
    tcase_add_test(numbers, tick_labels_are_formatted_for_their_step);
    tcase_add_test(numbers, curve_stats_match_the_reference);
    tcase_add_test(numbers, neighbouring_tiles_never_share_a_colour);
    suite_add_tcase(s, numbers);
    TCase *figures = tcase_create("figures");
    tcase_add_test(figures, learning_curve_draws_mean_band_and_reference);
    tcase_add_test(figures, scatter_points_take_their_tile_style);
    tcase_add_test(figures, heatmap_cells_without_data_are_black);
    tcase_add_test(figures, image_grid_places_and_scales_images);
    tcase_add_test(figures, png_reads_back_with_the_same_bytes);
    tcase_add_test(figures, bad_arguments_are_rejected);
    tcase_add_test(figures, allocation_failures_leak_nothing);
    tcase_set_timeout(figures, 120);
    suite_add_tcase(s, figures);
    return s;
}
