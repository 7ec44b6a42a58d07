/* dfq_plot_maps.c: heat maps and scatter plots coloured by a value, each with a colour bar,
 * and grids of grey images (dfq_plot.h), drawn with the helpers of dfq_plot.c. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot_internal.h"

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
                plot_fill_rect(cr, f->L + (double)start * cw, y1 - ch, f->L + (double)c * cw, y1,
                               run, 1.0);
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
    plot_set_color(cr, INK, 1.0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, bx - 0.5, bt0 - 0.5, BAR_W + 1, bb - bt0 + 1);
    cairo_stroke(cr);
    char buf[64];
    for (size_t i = 0; i < nbt; i++) {
        double t = (bt[i] - in->vmin) / (in->vmax - in->vmin);
        int py = clampi((int)floor(bb - t * (bb - bt0)), (int)bt0, (int)bb - 1);
        plot_hairline(cr, bx + BAR_W + 1, py, bx + BAR_W + TICK_LEN, py, INK);
        dfq_plot_format_tick(buf, sizeof buf, bt[i], bstep);
        plot_text(cr, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP, py + 0.5, buf, INK, T_MIDDLE);
    }
    if (missing) {
        plot_fill_rect(cr, bx, f->B - 12, bx + BAR_W, f->B, BLACK, 1.0);
        plot_set_color(cr, INK, 1.0);
        cairo_rectangle(cr, bx - 0.5, f->B - 12.5, BAR_W + 1, 13);
        cairo_stroke(cr);
        plot_text(cr, bx + BAR_W + 1 + LABEL_GAP, f->B - 6, NO_DATA, INK, T_MIDDLE);
    }
    if (bar_label)
        plot_text(cr, bx + BAR_W + 1 + TICK_LEN + LABEL_GAP + bar_text + 10 + FONT_CAP,
                  (bt0 + bb) / 2, bar_label, INK, T_ROTATE | T_CENTER);
}

/* The colour scale from the range vmin .. vmax of the finite values (vmin > vmax: none), or
 * that of opts. */
static void finish_scale(const dfq_plot_opts *opts, double *vmin, double *vmax)
{
    if (opts && opts->vmin < opts->vmax) {
        *vmin = opts->vmin;
        *vmax = opts->vmax;
    } else if (*vmin > *vmax) { /* no data at all */
        *vmin = 0.0;
        *vmax = 1.0;
    } else if (*vmin == *vmax) {
        plot_pad_range(vmin, vmax, 0.0);
    }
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
            plot_widen(vmin, vmax, v[i]);
        else
            *missing = 1;
    }
    finish_scale(opts, vmin, vmax);
}

/* The colour bar's ticks for a figure H pixels high and the width the bar, its labels and its
 * title take right of the plot. */
typedef struct bar_layout {
    double ticks[DFQ_PLOT_MAX_TICKS], step, text, extra;
    size_t nticks;
} bar_layout;

static int measure_bar(bar_layout *b, int H, double vmin, double vmax, int missing, const char *bar_label)
{
    b->nticks = dfq_plot_nice_ticks(vmin, vmax, (size_t)clampi((H - 100) / 55, 3, 10), b->ticks,
                                    DFQ_PLOT_MAX_TICKS, &b->step);
    dfq_plot_figure *scratch;
    int rc = plot_figure_create(&scratch);
    if (rc < 0)
        return rc;
    b->text = plot_max_label_width(scratch->cr, b->ticks, b->nticks, b->step);
    if (missing)
        b->text = fmax(b->text, plot_text_width(scratch->cr, NO_DATA, 0) - TICK_LEN);
    dfq_plot_figure_destroy(scratch);
    b->extra = 26 + BAR_W + TICK_LEN + LABEL_GAP + b->text + (bar_label ? 12 + LINE_H : 0);
    return 0;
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
    int H = opts && opts->height > 0 ? opts->height : 560;
    bar_layout bar;
    int rc = measure_bar(&bar, H, vmin, vmax, missing, bar_label);
    if (rc < 0)
        return rc;
    double aspect = clampd((ex[1] - ex[0]) / (ex[3] - ex[2]), 0.25, 4.0);
    fig f;
    rc = plot_fig_create(&f, opts, ex[0], ex[1], ex[2], ex[3], 0, H, bar.extra, aspect);
    if (rc < 0)
        return rc;
    f.F->info.vmin = vmin;
    f.F->info.vmax = vmax;
    heat_cells(&f, v, rows, cols, cmap, vmin, vmax);
    plot_fig_frame(&f);
    colour_bar(&f, cmap, bar.ticks, bar.nticks, bar.step, bar.text, bar_label);
    return plot_figure_finish(f.F, DFQ_OK, out);
}

int dfq_plot_heatmap(const char *path, const double *v, size_t rows, size_t cols,
                     const double *extent, int cmap, const char *bar_label,
                     const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_heatmap(&f, v, rows, cols, extent, cmap, bar_label, opts);
    return plot_write_and_destroy(f, rc, path);
}

/* ---- scatter plots coloured by a value ---------------------------------------------------- */

int dfq_plot_draw_value_scatter(dfq_plot_figure **out, const double *x, const double *y, const double *v,
                                size_t n, int cmap, const char *bar_label, const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (n > 0 && (!x || !y || !v))
        return DFQ_ERR_INVALID;
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    int missing = 0;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]))
            continue;
        plot_widen(&x0, &x1, x[i]);
        plot_widen(&y0, &y1, y[i]);
        if (isfinite(v[i]))
            plot_widen(&vmin, &vmax, v[i]);
        else
            missing = 1;
    }
    finish_scale(opts, &vmin, &vmax);
    plot_axis_ranges(opts, &x0, &x1, &y0, &y1, 0.04, 0.04);
    int H = opts && opts->height > 0 ? opts->height : 560;
    bar_layout bar;
    int rc = measure_bar(&bar, H, vmin, vmax, missing, bar_label);
    fig f;
    if (!rc)
        rc = plot_fig_create(&f, opts, x0, x1, y0, y1, 0, H, bar.extra, 1.0);
    if (rc < 0)
        return rc;
    dfq_plot_info *in = &f.F->info;
    in->vmin = vmin;
    in->vmax = vmax;
    plot_fig_grid(&f);
    plot_clip_to_plot(&f);
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]))
            continue;
        int ok = isfinite(v[i]);
        dfq_plot_color k = ok ? dfq_plot_colormap(cmap, (v[i] - vmin) / (vmax - vmin)) : BLACK;
        plot_marker(f.cr, fig_px(&f, x[i]), fig_py(&f, y[i]), DFQ_PLOT_CIRCLE, 6, k, 0.85);
        in->points += (size_t)ok;
        in->missing += (size_t)!ok;
    }
    cairo_reset_clip(f.cr);
    plot_fig_frame(&f);
    colour_bar(&f, cmap, bar.ticks, bar.nticks, bar.step, bar.text, bar_label);
    return plot_figure_finish(f.F, DFQ_OK, out);
}

int dfq_plot_value_scatter(const char *path, const double *x, const double *y, const double *v, size_t n,
                           int cmap, const char *bar_label, const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_value_scatter(&f, x, y, v, n, cmap, bar_label, opts);
    return plot_write_and_destroy(f, rc, path);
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
    int rc = plot_figure_create(&F);
    if (rc < 0)
        return rc;
    F->info.width = (int)W;
    F->info.height = (int)H;
    plot_fill_rect(F->cr, 0, 0, W, H, (dfq_plot_color){background, background, background}, 1.0);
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
    return plot_figure_finish(F, rc, out);
}

int dfq_plot_image_grid(const char *path, const float *img, size_t n, size_t h, size_t w,
                        size_t cols, int scale, int spacing, uint8_t background)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_image_grid(&f, img, n, h, w, cols, scale, spacing, background);
    return plot_write_and_destroy(f, rc, path);
}
