/* dfq_camsim.c: simulated camera images of the labyrinth screen, their greedy evaluation and
 * feature-space pictures (dfq_camsim.h). */
#include "dfq_camsim.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_plot.h"

struct dfq_camsim {
    dfq_screen_layout layout;
    dfq_optics *optics;
    uint8_t *screen; /* [layout.height][layout.width] */
};

int dfq_camsim_create(dfq_camsim **out, const dfq_screen_layout *layout, const dfq_optics_config *optics)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (dfq_screen_layout_check(layout) || !optics)
        return DFQ_ERR_INVALID;
    if (optics->in_width != layout->width || optics->in_height != layout->height)
        return DFQ_ERR_SIZE;
    dfq_camsim *c = dfq_calloc(1, sizeof *c);
    if (!c)
        return DFQ_ERR_NOMEM;
    c->layout = *layout;
    c->screen = dfq_alloc((size_t)layout->width * (size_t)layout->height);
    int rc = c->screen ? dfq_optics_create(&c->optics, optics) : DFQ_ERR_NOMEM;
    if (rc) {
        dfq_camsim_destroy(c);
        return rc;
    }
    *out = c;
    return DFQ_OK;
}

void dfq_camsim_destroy(dfq_camsim *c)
{
    if (!c)
        return;
    dfq_optics_destroy(c->optics);
    dfq_free(c->screen);
    dfq_free(c);
}

size_t dfq_camsim_pixels(const dfq_camsim *c)
{
    const dfq_optics_config *o = dfq_optics_config_of(c->optics);
    return (size_t)o->out_width * (size_t)o->out_height;
}

const dfq_optics_config *dfq_camsim_optics(const dfq_camsim *c)
{
    return dfq_optics_config_of(c->optics);
}

int dfq_camsim_observe(dfq_camsim *c, dfq_state s, dfq_rng *rng, uint8_t *pixels)
{
    if (!c || !pixels)
        return DFQ_ERR_INVALID;
    int rc = dfq_screen_render(&c->layout, &s, c->screen);
    if (!rc)
        rc = dfq_optics_apply(c->optics, c->screen, (size_t)c->layout.width, rng, pixels);
    return rc;
}

static int camsim_observe(const dfq_sensor *sn, const dfq_task_state *s, dfq_rng *rng, uint8_t *pixels)
{
    return dfq_camsim_observe(sn->self, (dfq_state){s->v[0], s->v[1]}, rng, pixels);
}

dfq_sensor dfq_camsim_sensor(dfq_camsim *c)
{
    const dfq_optics_config *o = dfq_camsim_optics(c);
    return (dfq_sensor){o->out_width, o->out_height, camsim_observe, c, 0.0};
}

int dfq_camsim_scatter(const float *codes, size_t d, const dfq_state *states, size_t n, const char *title,
                       const char *csv_path, const char *png_path)
{
    if (!codes || !states || d < 2)
        return DFQ_ERR_INVALID;
    double *zx = dfq_alloc((n ? n : 1) * sizeof *zx), *zy = dfq_alloc((n ? n : 1) * sizeof *zy);
    int *cells = dfq_alloc((n ? n : 1) * sizeof *cells);
    int rc = (!zx || !zy || !cells) ? DFQ_ERR_NOMEM : DFQ_OK;
    size_t m = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        if (!isfinite(states[i].x) || !isfinite(states[i].y))
            continue;
        int col, row;
        dfq_world_cell_of(states[i], &col, &row);
        zx[m] = codes[i * d];
        zy[m] = codes[i * d + 1];
        cells[m++] = dfq_world_cell_is_free(col, row) ? row * DFQ_WORLD_CELLS + col : -1;
    }
    if (!rc && csv_path) {
        FILE *f = fopen(csv_path, "w");
        if (!f)
            rc = dfq_error_from_errno(errno);
        else {
            fprintf(f, "x,y,z1,z2,cell\n");
            for (size_t i = 0, k = 0; i < n; i++) {
                if (!isfinite(states[i].x) || !isfinite(states[i].y))
                    continue;
                fprintf(f, "%.3f,%.3f,%.6f,%.6f,%d\n", states[i].x, states[i].y, zx[k], zy[k], cells[k]);
                k++;
            }
            if (fclose(f) != 0)
                rc = dfq_error_from_errno(errno);
        }
    }
    if (!rc && png_path) {
        dfq_plot_opts opts = {.title = title, .xlabel = "z1", .ylabel = "z2"};
        rc = dfq_plot_scatter(png_path, zx, zy, cells, m, DFQ_WORLD_CELLS, DFQ_WORLD_CELLS, &opts);
    }
    dfq_free(zx);
    dfq_free(zy);
    dfq_free(cells);
    return rc;
}

void dfq_camsim_code_box(const float *codes, size_t n, float *lo, float *hi)
{
    for (int j = 0; j < 2; j++) {
        lo[j] = INFINITY;
        hi[j] = -INFINITY;
        for (size_t k = 0; k < n; k++) {
            lo[j] = fminf(lo[j], codes[2 * k + (size_t)j]);
            hi[j] = fmaxf(hi[j], codes[2 * k + (size_t)j]);
        }
        if (!(hi[j] - lo[j] >= 1e-3f)) {
            float mid = n ? 0.5f * (lo[j] + hi[j]) : 0.5f;
            lo[j] = mid - 5e-4f;
            hi[j] = mid + 5e-4f;
        }
    }
}

int dfq_camsim_feature_space(dfq_camsim *c, dfq_policy *policy, uint64_t seed, const char *title,
                             const char *csv_path, const char *png_path)
{
    enum { SIDE = DFQ_WORLD_IMAGE_SIDE, PPM = DFQ_WORLD_PIXELS_PER_METRE };
    if (!c || !policy || dfq_policy_inputs(policy) != dfq_camsim_pixels(c) || dfq_policy_code_size(policy) < 2)
        return DFQ_ERR_INVALID;
    const size_t px = dfq_camsim_pixels(c), d = dfq_policy_code_size(policy), cap = SIDE * SIDE;
    uint8_t *image = dfq_alloc(px);
    float *codes = dfq_alloc(cap * d * sizeof *codes);
    dfq_state *states = dfq_alloc(cap * sizeof *states);
    int rc = (!image || !codes || !states) ? DFQ_ERR_NOMEM : DFQ_OK;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    size_t n = 0;
    for (int py = 0; py < SIDE && !rc; py++)
        for (int px_ = 0; px_ < SIDE && !rc; px_++) {
            dfq_state s = {(px_ + 0.5) / PPM, (py + 0.5) / PPM};
            int col, row;
            dfq_world_cell_of(s, &col, &row);
            if (!dfq_world_cell_is_free(col, row))
                continue;
            rc = dfq_camsim_observe(c, s, &rng, image);
            if (!rc)
                rc = dfq_policy_encode(policy, image, 1, codes + n * d);
            states[n++] = s;
        }
    if (!rc)
        rc = dfq_camsim_scatter(codes, d, states, n, title, csv_path, png_path);
    dfq_free(image);
    dfq_free(codes);
    dfq_free(states);
    return rc;
}

int dfq_camsim_examples(dfq_camsim *c, uint64_t seed, const char *png_path)
{
    enum { N = 8 };
    const dfq_state states[N] = {{0.5, 0.5}, {1.5, 0.5}, {3.5, 0.5}, {5.5, 5.5},
                                 {2.5, 3.5}, {0.5, 4.5}, {4.5, 2.5}, {1.95, 2.3}};
    if (!c || !png_path)
        return DFQ_ERR_INVALID;
    const dfq_optics_config *o = dfq_camsim_optics(c);
    const size_t px = dfq_camsim_pixels(c);
    uint8_t *img = dfq_alloc(px);
    float *f = dfq_alloc(N * px * sizeof *f);
    int rc = (!img || !f) ? DFQ_ERR_NOMEM : DFQ_OK;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    for (int k = 0; k < N && !rc; k++) {
        rc = dfq_camsim_observe(c, states[k], &rng, img);
        for (size_t i = 0; i < px && !rc; i++)
            f[(size_t)k * px + i] = img[i] / 255.0f;
    }
    if (!rc)
        rc = dfq_plot_image_grid(png_path, f, N, (size_t)o->out_height, (size_t)o->out_width, 4, 4, 4, 96);
    dfq_free(img);
    dfq_free(f);
    return rc;
}
