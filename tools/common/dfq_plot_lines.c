/* dfq_plot_lines.c: line plots and learning curves (dfq_plot.h), drawn on the axes of
 * dfq_plot.c. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot_internal.h"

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
        plot_set_color(f->cr, s->color, BAND_ALPHA);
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
    plot_polyline(f->cr, xs, ys, S->n, w, S->color, S->dashed ? 8 : 0, 5);
    if (S->markers)
        for (size_t i = 0; i < S->n; i++)
            plot_marker(f->cr, xs[i], ys[i], DFQ_PLOT_CIRCLE, 2.5 * w + 2, S->color, 1.0);
}

void dfq_plot_mark_style(int kind, dfq_plot_color *color, double *dash, double *gap)
{
    static const struct {
        dfq_plot_color color;
        double dash, gap;
    } style[DFQ_PLOT_MARK_KINDS] = {
        [DFQ_PLOT_MARK_NEW] = {{110, 110, 110}, 0, 0},
        [DFQ_PLOT_MARK_DISCARDED] = {{140, 140, 140}, 2, 3},
        [DFQ_PLOT_MARK_KEPT] = {{44, 160, 44}, 6, 4},
        [DFQ_PLOT_MARK_REVERTED] = {{214, 39, 40}, 6, 4},
    };
    int k = kind >= 0 && kind < DFQ_PLOT_MARK_KINDS ? kind : DFQ_PLOT_MARK_NEW;
    *color = style[k].color;
    *dash = style[k].dash;
    *gap = style[k].gap;
}

static int mark_drawable(const fig *f, const dfq_plot_mark *m)
{
    return m->kind >= 0 && m->kind < DFQ_PLOT_MARK_KINDS && isfinite(m->x) && m->x >= f->x0 &&
           m->x <= f->x1;
}

/* The vertical marks of the options, one pixel wide on the column of their x, across the
 * plot area; counts them and records which kinds were drawn in seen[]. */
static void draw_marks(fig *f, int *seen)
{
    for (size_t i = 0; i < f->o->nmarks; i++) {
        const dfq_plot_mark *m = &f->o->marks[i];
        if (!mark_drawable(f, m))
            continue;
        dfq_plot_color k;
        double dash, gap, px = floor(fig_px(f, m->x)) + 0.5;
        double lx[2] = {px, px}, ly[2] = {f->T, f->B};
        dfq_plot_mark_style(m->kind, &k, &dash, &gap);
        plot_polyline(f->cr, lx, ly, 2, 1.0, k, dash, gap);
        seen[m->kind] = 1;
        f->F->info.marks++;
    }
}

static const char *const mark_labels[DFQ_PLOT_MARK_KINDS] = {
    "new feature space", "candidate discarded", "trial kept", "trial reverted"};

/* The legend entries of the series, reference lines and kinds of mark drawn (seen[kind]);
 * returns their number. */
static size_t line_legend(legend_entry *leg, const dfq_plot_series *series, size_t nseries,
                          const dfq_plot_refline *refs, size_t nrefs, const int *seen)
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
    for (int k = 0; k < DFQ_PLOT_MARK_KINDS; k++)
        if (seen[k])
            leg[n++] = (legend_entry){LEG_VMARK, INK, k, mark_labels[k]};
    return n;
}

int dfq_plot_draw_lines(dfq_plot_figure **out, const dfq_plot_series *series, size_t nseries,
                        const dfq_plot_refline *refs, size_t nrefs, const dfq_plot_opts *opts)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if ((nseries > 0 && !series) || (nrefs > 0 && !refs) || (opts && opts->nmarks > 0 && !opts->marks))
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
            plot_widen(&x0, &x1, S->x[i]);
            plot_widen(&y0, &y1, S->y[i]);
            if (S->lo) {
                plot_widen(&y0, &y1, S->lo[i]);
                plot_widen(&y0, &y1, S->hi[i]);
            }
        }
    }
    for (size_t r = 0; r < nrefs; r++)
        plot_widen(&y0, &y1, refs[r].y);
    plot_axis_ranges(opts, &x0, &x1, &y0, &y1, 0.03, 0.06);
    double *xs = dfq_alloc((maxn + 1) * sizeof *xs), *ys = dfq_alloc((maxn + 1) * sizeof *ys);
    legend_entry *leg = dfq_alloc((2 * nseries + nrefs + DFQ_PLOT_MARK_KINDS) * sizeof *leg);
    int seen[DFQ_PLOT_MARK_KINDS] = {0};
    fig f;
    int rc = !xs || !ys || !leg ? DFQ_ERR_NOMEM
                                : plot_fig_create(&f, opts, x0, x1, y0, y1, 800, 520, 0, 0.0);
    if (rc == DFQ_OK) {
        plot_fig_grid(&f);
        plot_clip_to_plot(&f);
        draw_marks(&f, seen);
        for (size_t s = 0; s < nseries; s++)
            if (series[s].lo)
                draw_band(&f, &series[s]);
        for (size_t r = 0; r < nrefs; r++) {
            double lx[2] = {f.L, f.R}, ly[2];
            ly[0] = ly[1] = floor(fig_py(&f, refs[r].y)) + 0.5;
            plot_polyline(f.cr, lx, ly, 2, 1.5, refs[r].color, 7, 4);
        }
        for (size_t s = 0; s < nseries; s++)
            draw_series(&f, &series[s], xs, ys);
        cairo_reset_clip(f.cr);
        plot_place_legend(&f, leg, line_legend(leg, series, nseries, refs, nrefs, seen), refs,
                          nrefs);
        plot_fig_frame(&f);
        rc = plot_figure_finish(f.F, rc, out);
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
    return plot_write_and_destroy(f, rc, path);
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
    return plot_write_and_destroy(f, rc, path);
}

