/* dfq_plot_scatter.c: scatter plots with a tiling key or a class list (dfq_plot.h), drawn on
 * the axes of dfq_plot.c. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot_internal.h"

/* ---- scatter plots ----------------------------------------------------------------------- */

#define KEY_CELL 18
#define KEY_NOTE "(row 0 at the bottom)"

/* The key of a tiling: a cols x rows grid with each tile's marker, row 0 at the bottom. */
static void draw_tile_key(fig *f, double x, double y, int cols, int rows)
{
    cairo_t *cr = f->cr;
    dfq_plot_color line = {205, 205, 205};
    plot_text(cr, x + cols * KEY_CELL / 2.0, y, "tile = class", INK, T_CENTER);
    double gy = y + LINE_H + 4;
    for (int i = 0; i <= cols; i++)
        plot_hairline(cr, x + i * KEY_CELL, gy, x + i * KEY_CELL, gy + rows * KEY_CELL, line);
    for (int j = 0; j <= rows; j++)
        plot_hairline(cr, x, gy + j * KEY_CELL, x + cols * KEY_CELL, gy + j * KEY_CELL, line);
    for (int r = 0; r < rows; r++)
        for (int col = 0; col < cols; col++) {
            double cx = x + col * KEY_CELL, cy = gy + (rows - 1 - r) * KEY_CELL;
            dfq_plot_color k;
            int shape;
            dfq_plot_tile_style(r * cols + col, cols, &k, &shape);
            plot_marker(cr, cx + KEY_CELL / 2.0 + 0.5, cy + KEY_CELL / 2.0 + 0.5, shape, 9, k, 1.0);
        }
    char buf[16];
    for (int i = 0; i < cols; i++) {
        snprintf(buf, sizeof buf, "%d", i);
        plot_text(cr, x + i * KEY_CELL + KEY_CELL / 2.0 + 0.5, gy + rows * KEY_CELL + 5, buf, INK,
                  T_CENTER);
    }
    for (int j = 0; j < rows; j++) {
        snprintf(buf, sizeof buf, "%d", j);
        plot_text(cr, x - 4, gy + (rows - 1 - j) * KEY_CELL + KEY_CELL / 2.0 + 0.5, buf, INK,
                  T_RIGHT | T_MIDDLE);
    }
    double ty = gy + rows * KEY_CELL + 5 + LINE_H + 2;
    plot_text(cr, x + cols * KEY_CELL / 2.0, ty, "column", INK, T_CENTER);
    plot_text(cr, x + cols * KEY_CELL / 2.0, ty + LINE_H, KEY_NOTE, INK, T_CENTER);
    f->F->info.legend += (size_t)(cols * rows);
}

#define MAX_LIST_CLASSES 12

/* The key beside a scatter plot: the tiling's, or a list of up to 12 classes. */
static void scatter_key(fig *f, int tile_cols, int tile_rows, int list, int maxcls)
{
    double kx = f->R + 30;
    if (tile_cols > 0 && tile_rows > 0) {
        double cw = plot_text_width(f->cr, KEY_NOTE, 0), kw = tile_cols * KEY_CELL;
        draw_tile_key(f, kx + (cw > kw ? (cw - kw) / 2 : 0) + 8, f->T, tile_cols, tile_rows);
    } else if (list) {
        legend_entry leg[MAX_LIST_CLASSES];
        char names[MAX_LIST_CLASSES][24];
        for (int k = 0; k <= maxcls; k++) {
            snprintf(names[k], sizeof names[k], "class %d", k);
            leg[k] = (legend_entry){LEG_MARKER, dfq_plot_palette((size_t)k), DFQ_PLOT_CIRCLE,
                                    names[k]};
        }
        plot_draw_legend(f, leg, (size_t)maxcls + 1, kx, f->T);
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
        plot_widen(&x0, &x1, x[i]);
        plot_widen(&y0, &y1, y[i]);
        if (cls && cls[i] > maxcls)
            maxcls = cls[i];
    }
    plot_axis_ranges(opts, &x0, &x1, &y0, &y1, 0.04, 0.04);
    int list = !tiling && cls && maxcls >= 0 && maxcls < MAX_LIST_CLASSES;
    /* the key's width, measured with the figure's font on a scratch figure */
    dfq_plot_figure *scratch;
    int rc = plot_figure_create(&scratch);
    if (rc < 0)
        return rc;
    double extra = 0.0;
    if (tiling)
        extra = 36 + fmax(tile_cols * KEY_CELL + 1, plot_text_width(scratch->cr, KEY_NOTE, 0));
    else if (list)
        extra = 30 + plot_legend_width(scratch->cr, &(legend_entry){0, BLACK, 0, "class 10"}, 1);
    dfq_plot_figure_destroy(scratch);
    fig f;
    rc = plot_fig_create(&f, opts, x0, x1, y0, y1, 0, 600, extra, 1.0);
    if (rc < 0)
        return rc;
    plot_fig_grid(&f);
    plot_clip_to_plot(&f);
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]) || (cls && cls[i] < 0))
            continue;
        dfq_plot_color k = dfq_plot_palette(0);
        int shape = DFQ_PLOT_CIRCLE;
        if (tiling && cls)
            dfq_plot_tile_style(cls[i], tile_cols, &k, &shape);
        else if (cls)
            k = dfq_plot_palette((size_t)cls[i]);
        plot_marker(f.cr, fig_px(&f, x[i]), fig_py(&f, y[i]), shape, 7, k, 0.85);
        f.F->info.points++;
    }
    cairo_reset_clip(f.cr);
    scatter_key(&f, tile_cols, tile_rows, list, maxcls);
    plot_fig_frame(&f);
    return plot_figure_finish(f.F, DFQ_OK, out);
}

int dfq_plot_scatter(const char *path, const double *x, const double *y, const int *cls, size_t n,
                     int tile_cols, int tile_rows, const dfq_plot_opts *opts)
{
    dfq_plot_figure *f;
    int rc = dfq_plot_draw_scatter(&f, x, y, cls, n, tile_cols, tile_rows, opts);
    return plot_write_and_destroy(f, rc, path);
}

