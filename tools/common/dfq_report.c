/* dfq_report.c: feature-space and value-function pictures of a DFQ run (dfq_report.h). */
#include "dfq_report.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_fqi.h"
#include "dfq_plot.h"
#include "dfq_world.h"

int dfq_report_feature_space(dfq_policy *policy, double sigma, uint64_t seed, const char *title,
                             const char *csv_path, const char *png_path)
{
    enum { SIDE = DFQ_WORLD_IMAGE_SIDE, PPM = DFQ_WORLD_PIXELS_PER_METRE };
    if (!policy || dfq_policy_inputs(policy) != SIDE * SIDE || dfq_policy_code_size(policy) < 2)
        return DFQ_ERR_INVALID;
    size_t d = dfq_policy_code_size(policy), cap = SIDE * SIDE, n = 0;
    uint8_t *images = dfq_alloc(cap * SIDE * SIDE);
    float *codes = dfq_alloc(cap * d * sizeof *codes);
    double *zx = dfq_alloc(cap * sizeof *zx), *zy = dfq_alloc(cap * sizeof *zy);
    dfq_state *states = dfq_alloc(cap * sizeof *states);
    int *cells = dfq_alloc(cap * sizeof *cells);
    int rc = (!images || !codes || !zx || !zy || !states || !cells) ? DFQ_ERR_NOMEM : DFQ_OK;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    for (int py = 0; py < SIDE && !rc; py++)
        for (int px = 0; px < SIDE && !rc; px++) {
            dfq_state s = {(px + 0.5) / PPM, (py + 0.5) / PPM};
            int col, row;
            dfq_world_cell_of(s, &col, &row);
            if (!dfq_world_cell_is_free(col, row))
                continue;
            rc = dfq_eval_observe(s, SIDE, SIDE, PPM, sigma, &rng, images + n * SIDE * SIDE);
            states[n] = s;
            cells[n] = row * DFQ_WORLD_CELLS + col;
            n++;
        }
    if (!rc)
        rc = dfq_policy_encode(policy, images, n, codes);
    if (!rc && csv_path) {
        FILE *f = fopen(csv_path, "w");
        if (!f)
            rc = dfq_error_from_errno(errno);
        else {
            fprintf(f, "x,y,z1,z2,cell\n");
            for (size_t i = 0; i < n; i++)
                fprintf(f, "%.3f,%.3f,%.6f,%.6f,%d\n", states[i].x, states[i].y, codes[i * d],
                        codes[i * d + 1], cells[i]);
            if (fclose(f) != 0)
                rc = dfq_error_from_errno(errno);
        }
    }
    if (!rc && png_path) {
        for (size_t i = 0; i < n; i++) {
            zx[i] = codes[i * d];
            zy[i] = codes[i * d + 1];
        }
        dfq_plot_opts opts = {.title = title, .xlabel = "z1", .ylabel = "z2"};
        rc = dfq_plot_scatter(png_path, zx, zy, cells, n, DFQ_WORLD_CELLS, DFQ_WORLD_CELLS, &opts);
    }
    dfq_free(images);
    dfq_free(codes);
    dfq_free(zx);
    dfq_free(zy);
    dfq_free(states);
    dfq_free(cells);
    return rc;
}

int dfq_report_value_function(const dfq_approx *q, const float *lo, const float *hi, size_t n,
                              const char *title, const char *csv_path, const char *png_path)
{
    if (!q || dfq_approx_dim(q) != 2 || n < 1 || n > 4096)
        return DFQ_ERR_INVALID;
    size_t raster[2] = {n, n};
    double *values = dfq_alloc(n * n * sizeof *values);
    size_t *support = dfq_alloc(n * n * sizeof *support);
    int rc = (!values || !support) ? DFQ_ERR_NOMEM
                                   : dfq_fqi_value_map(q, lo, hi, raster, values, NULL, support);
    if (!rc)
        for (size_t k = 0; k < n * n; k++)
            if (support[k] == 0)
                values[k] = NAN;
    if (!rc && csv_path) {
        FILE *f = fopen(csv_path, "w");
        if (!f)
            rc = dfq_error_from_errno(errno);
        else {
            for (size_t r = 0; r < n; r++)
                for (size_t c = 0; c < n; c++)
                    fprintf(f, "%.4f%c", values[r * n + c], c + 1 < n ? ',' : '\n');
            if (fclose(f) != 0)
                rc = dfq_error_from_errno(errno);
        }
    }
    if (!rc && png_path) {
        double extent[4] = {lo[0], hi[0], lo[1], hi[1]};
        dfq_plot_opts opts = {.title = title, .xlabel = "z1", .ylabel = "z2"};
        rc = dfq_plot_heatmap(png_path, values, n, n, extent, DFQ_PLOT_CMAP_GREY, "V(z)", &opts);
    }
    dfq_free(values);
    dfq_free(support);
    return rc;
}
