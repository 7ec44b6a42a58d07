/* dfq_evaluate_figures.c: the pictures of dfq-evaluate's report (PNG with an SVG beside each,
 * tools/common/dfq_plot.h), drawn from the sections' results: the fine-tuning curve, Fig. 5's
 * snapshots, Fig. 6's reconstructions and clouds, Fig. 7's principal components, Figs. 8-10
 * before and after adapting, and the check rates while adapting. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_plot.h"

const char *ev_path(const ev_run *run, const char *name, char *buf, size_t size)
{
    snprintf(buf, size, "%s/%s", run->o->out, name);
    return buf;
}

static int plot_failed(int rc, const char *file)
{
    return rc ? ev_fail(rc, file) : 0;
}

static int scatter2(const ev_run *run, const char *file, const float *codes, size_t stride,
                    const int *cls, size_t n, int tiles, const char *title, const char *xl,
                    const char *yl)
{
    char path[4096];
    double *x = ev_alloc(n * sizeof *x), *y = ev_alloc(n * sizeof *y);
    int rc = 1;
    if (x && y) {
        for (size_t i = 0; i < n; i++) {
            x[i] = codes[i * stride];
            y[i] = codes[i * stride + 1];
        }
        dfq_plot_opts po = {.title = title, .xlabel = xl, .ylabel = yl};
        rc = plot_failed(dfq_plot_scatter(ev_path(run, file, path, sizeof path), x, y, cls, n,
                                          tiles, tiles, &po), file);
    }
    dfq_free(x);
    dfq_free(y);
    return rc;
}

static int scatter_codes(const ev_run *run, const char *file, const float *codes, const int *cls,
                         size_t n, int tiles, const char *title)
{
    return scatter2(run, file, codes, 2, cls, n, tiles, title, "feature 1", "feature 2");
}

/* The grid of the free cells' centres over the figure: the centroid codes of the positions at
 * each cell centre, joined to the cells left, right, above and below. */
static void topology_grid(const ev_run *run, dfq_plot_figure *fig, const double *centroids)
{
    double nx[EV_TILES][EV_TILES], ny[EV_TILES][EV_TILES];
    int has[EV_TILES][EV_TILES];
    for (int j = 0; j < EV_TILES; j++)
        for (int i = 0; i < EV_TILES; i++) {
            has[j][i] = 0;
            int px = i * EV_PPM + EV_PPM / 2, py = j * EV_PPM + EV_PPM / 2;
            for (size_t p = 0; p < run->P.n; p++)
                if (run->P.px[p] == px && run->P.py[p] == py && isfinite(centroids[2 * p])) {
                    has[j][i] = 1;
                    nx[j][i] = centroids[2 * p];
                    ny[j][i] = centroids[2 * p + 1];
                }
        }
    dfq_plot_color ink = {20, 20, 20};
    for (int j = 0; j < EV_TILES; j++)
        for (int i = 0; i < EV_TILES; i++) {
            if (!has[j][i])
                continue;
            if (i + 1 < EV_TILES && has[j][i + 1])
                dfq_plot_figure_segment(fig, nx[j][i], ny[j][i], nx[j][i + 1], ny[j][i + 1], 2.0,
                                        ink);
            if (j + 1 < EV_TILES && has[j + 1][i])
                dfq_plot_figure_segment(fig, nx[j][i], ny[j][i], nx[j + 1][i], ny[j + 1][i], 2.0,
                                        ink);
        }
    for (int j = 0; j < EV_TILES; j++)
        for (int i = 0; i < EV_TILES; i++)
            if (has[j][i])
                dfq_plot_figure_marker(fig, nx[j][i], ny[j][i], DFQ_PLOT_CIRCLE, 6, ink);
}

/* Fig. 9's topology plots: the grid of cell centres over the test codes coloured by tile. */
static int topology_plot(const ev_run *run, const char *file, const float *codes, size_t n,
                         const int *tile, const double *centroids, const char *title)
{
    char path[4096];
    double *x = ev_alloc(n * sizeof *x), *y = ev_alloc(n * sizeof *y);
    dfq_plot_figure *fig = NULL;
    int rc = 1;
    if (x && y) {
        for (size_t i = 0; i < n; i++) {
            x[i] = codes[2 * i];
            y[i] = codes[2 * i + 1];
        }
        dfq_plot_opts po = {.title = title, .xlabel = "feature 1", .ylabel = "feature 2"};
        rc = plot_failed(dfq_plot_draw_scatter(&fig, x, y, tile, n, EV_TILES, EV_TILES, &po), file);
    }
    if (!rc) {
        topology_grid(run, fig, centroids);
        rc = plot_failed(dfq_plot_figure_write(fig, ev_path(run, file, path, sizeof path)), file);
    }
    dfq_plot_figure_destroy(fig);
    dfq_free(x);
    dfq_free(y);
    return rc;
}

/* Rows of Fig. 6 a-b: noisy test image, after pre-training, after fine-tuning, noise-free. */
static int reconstruction_picture(const ev_run *run, const char *file, const ev_results *r)
{
    const ev_dataset *test = &r->test;
    const float *pre = r->ae.ae.pre_recon;
    char path[4096];
    int cols = pre ? 4 : 3;
    float *grid = ev_alloc(3 * (size_t)cols * EV_NPIX * sizeof *grid);
    if (!grid)
        return 1;
    size_t px = EV_NPIX * sizeof(float);
    for (int k = 0; k < 3; k++) {
        float *row = grid + (size_t)k * (size_t)cols * EV_NPIX;
        size_t i = run->fig6_index[k];
        int c = 0;
        memcpy(row + (size_t)c++ * EV_NPIX, test->x + i * EV_NPIX, px);
        if (pre)
            memcpy(row + (size_t)c++ * EV_NPIX, pre + k * EV_NPIX, px);
        memcpy(row + (size_t)c++ * EV_NPIX, r->ae.recon + k * EV_NPIX, px);
        memcpy(row + (size_t)c * EV_NPIX, test->clean + i * EV_NPIX, px);
    }
    int rc = plot_failed(dfq_plot_image_grid(ev_path(run, file, path, sizeof path), grid,
                                             3 * (size_t)cols, EV_SIDE, EV_SIDE, (size_t)cols, 6,
                                             6, 128), file);
    dfq_free(grid);
    return rc;
}

int ev_fig5_name(const ev_run *run, const ev_ae_section *s, int k, char *file, size_t fsize,
                 char *title, size_t tsize)
{
    if (!s->track.snap_codes[k])
        return 0;
    if (s->track.snap_epoch[k] < 0) {
        snprintf(file, fsize, "fig5_model.png");
        snprintf(title, tsize, "Test images in the feature space of %s", run->o->model);
    } else {
        snprintf(file, fsize, "fig5_epoch_%04ld.png", s->track.snap_epoch[k]);
        snprintf(title, tsize, "Test images in the feature space, fine-tuning epoch %ld",
                 s->track.snap_epoch[k]);
    }
    return 1;
}

int ev_fig5_count(const ev_run *run)
{
    int n = run->o->snapshots.n;
    return run->o->model && n < 1 ? 1 : n; /* a loaded model's codes are snapshot 0 */
}

/* The reconstruction error during fine-tuning, training and test images. */
static int finetune_curve(const ev_run *run, const ev_finetune_track *tr)
{
    char path[4096];
    size_t n = tr->curve_n, m = 0;
    double *ex = ev_alloc(n * sizeof *ex), *ey = ev_alloc(n * sizeof *ey);
    double *tx = ev_alloc(n * sizeof *tx), *ty = ev_alloc(n * sizeof *ty);
    int rc = 1;
    if (ex && ey && tx && ty) {
        for (size_t i = 0; i < n; i++) {
            ex[i] = tr->curve[3 * i], ey[i] = tr->curve[3 * i + 1];
            if (isfinite(tr->curve[3 * i + 2]))
                tx[m] = tr->curve[3 * i], ty[m++] = tr->curve[3 * i + 2];
        }
        dfq_plot_series ser[2] = {
            {.x = ex, .y = ey, .n = n, .label = "training images", .color = dfq_plot_palette(0)},
            {.x = tx, .y = ty, .n = m, .label = "test images", .color = dfq_plot_palette(1),
             .markers = 1}};
        dfq_plot_refline ref = {PAPER_RE_FINAL, "paper: 7.3 on the test images", {120, 120, 120}};
        dfq_plot_opts po = {.title = "Reconstruction error per image during fine-tuning",
                            .xlabel = "fine-tuning epoch", .ylabel = "sum of squares per image"};
        rc = plot_failed(dfq_plot_lines(ev_path(run, "fig_finetune.png", path, sizeof path), ser,
                                        2, &ref, 1, &po), "fig_finetune.png");
    }
    dfq_free(ex), dfq_free(ey), dfq_free(tx), dfq_free(ty);
    return rc;
}

/* The check rates while adapting, the kept start of each net. */
static int adapt_curve(const ev_run *run, const ev_adapted_section *ad)
{
    char path[4096];
    const ev_adapted *a[2] = {&ad->cls, &ad->val};
    const char *label[2] = {"6x6 classification, 2-3-2", "optimal value, 2-12-1"};
    dfq_plot_series ser[2];
    double *xs[2] = {NULL, NULL}, *ys[2] = {NULL, NULL};
    int n_ser = 0, rc = 0;
    for (int k = 0; k < 2 && !rc; k++) {
        size_t n = a[k]->check_n;
        if (!n)
            continue;
        xs[k] = ev_alloc(n * sizeof *xs[k]);
        ys[k] = ev_alloc(n * sizeof *ys[k]);
        if (!xs[k] || !ys[k]) {
            rc = 1;
            break;
        }
        for (size_t i = 0; i < n; i++)
            xs[k][i] = a[k]->check_curve[2 * i], ys[k][i] = 100 * a[k]->check_curve[2 * i + 1];
        ser[n_ser++] = (dfq_plot_series){.x = xs[k], .y = ys[k], .n = n, .label = label[k],
                                         .color = dfq_plot_palette((size_t)k), .markers = 1};
    }
    dfq_plot_refline ref = {100 * PAPER_CR_ADAPTED, "paper: 99.46 % / 99.45 % on test images",
                            {120, 120, 120}};
    dfq_plot_opts po = {.title = "Rate on the check images while adapting the encoder",
                        .xlabel = "adapting epoch", .ylabel = "correct (%)"};
    if (!rc)
        rc = plot_failed(dfq_plot_lines(ev_path(run, "fig_adapt.png", path, sizeof path), ser,
                                        (size_t)n_ser, &ref, 1, &po), "fig_adapt.png");
    for (int k = 0; k < 2; k++)
        dfq_free(xs[k]), dfq_free(ys[k]);
    return rc;
}

/* V-A, V-B: reconstructions, snapshots, the fine-tuning curve; Fig. 7. */
static int figures_autoencoder(const ev_run *run, const ev_results *r)
{
    const ev_dataset *test = &r->test;
    if (reconstruction_picture(run, "fig6ab_reconstructions.png", r))
        return 1;
    for (int k = 0; k < ev_fig5_count(run); k++) {
        char file[64], title[128];
        if (ev_fig5_name(run, &r->ae, k, file, sizeof file, title, sizeof title) &&
            scatter_codes(run, file, r->ae.track.snap_codes[k], test->tile, test->n, EV_TILES,
                          title))
            return 1;
    }
    if (r->ae.track.curve_n > 1 && finetune_curve(run, &r->ae.track))
        return 1;
    return scatter2(run, "fig7_pca.png", r->fixed.ptest, EV_PCA_MAX, test->tile, test->n,
                    EV_TILES, "Test images on the first two principal components", "PC 1",
                    "PC 2");
}

int ev_figures_write(const ev_run *run, const ev_results *r)
{
    const ev_dataset *test = &r->test;
    const ev_adapted_section *ad = &r->adapted;
    const ev_criteria_section *cr = &r->criteria;
    if (figures_autoencoder(run, r) ||
        scatter_codes(run, "fig8_class_before.png", r->ae.ztest, test->tile, test->n, EV_TILES,
                      "Feature space before adapting (test images by tile)") ||
        scatter_codes(run, "fig8_class_after.png", ad->zcls, test->tile, test->n, EV_TILES,
                      "Encoder adapted to the 6x6 classification (test images by tile)") ||
        scatter_codes(run, "fig10_value_before.png", r->ae.ztest, test->value, test->n, 0,
                      "Feature space before adapting (class k: optimal value -k)") ||
        scatter_codes(run, "fig10_value_after.png", ad->zval, test->value, test->n, 0,
                      "Encoder adapted to the optimal values (class k: value -k)") ||
        scatter_codes(run, "fig6c_noisy_encoder.png", cr->zcloud, cr->cloud.tile, cr->cloud.n, 0,
                      "Noisy images of 4 neighbouring positions, encoder trained on noisy images"))
        return 1;
    if (cr->have_nf &&
        scatter_codes(run, "fig6c_noise_free_encoder.png", cr->zcloud_nf, cr->cloud.tile,
                      cr->cloud.n, 0,
                      "Noisy images of 4 neighbouring positions, encoder trained on noise-free "
                      "images"))
        return 1;
    if (topology_plot(run, "fig9_topology_before.png", r->ae.ztest, test->n, test->tile,
                      cr->crit[0].centroids,
                      "Grid of cell centres in the feature space before adapting") ||
        topology_plot(run, "fig9_topology_after.png", ad->zcls, test->n, test->tile,
                      cr->crit[cr->adapted_cls].centroids,
                      "Grid of cell centres after adapting to the classification"))
        return 1;
    if ((ad->cls.check_n > 0 || ad->val.check_n > 0) && adapt_curve(run, ad))
        return 1;
    return 0;
}
