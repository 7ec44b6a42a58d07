/* dfq_camsim.c: simulated camera images of the labyrinth screen (dfq_camsim.h). */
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
