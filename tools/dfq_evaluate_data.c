/* dfq_evaluate_data.c: what every part of dfq-evaluate shares: the run (positions, task
 * centres, progress lines, error messages) and the data, noisy images of the grid world by
 * perfect sampling as dfq-dataset makes them, with their tiles and optimal values. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"

/* ---- the run ----------------------------------------------------------------------------- */

void ev_say(const ev_run *run, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("[%7.1f s] ", dfq_train_clock() - run->t_start);
    vprintf(fmt, ap);
    printf("\n");
    fflush(stdout);
    va_end(ap);
}

int ev_fail(int rc, const char *what)
{
    fprintf(stderr, EV_PROGRAM ": %s: %s\n", what, dfq_strerror(rc));
    return 1;
}

void *ev_alloc(size_t bytes)
{
    void *p = dfq_alloc(bytes ? bytes : 1);
    if (!p)
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
    return p;
}

dfq_state ev_position_state(const ev_run *run, size_t p)
{
    return (dfq_state){(run->P.px[p] + 0.5) / EV_PPM, (run->P.py[p] + 0.5) / EV_PPM};
}

static int positions_init(ev_positions *P)
{
    P->n = 0;
    for (int py = 0; py < EV_SIDE; py++)
        for (int px = 0; px < EV_SIDE; px++) {
            int col, row;
            dfq_world_cell_of((dfq_state){(px + 0.5) / EV_PPM, (py + 0.5) / EV_PPM}, &col, &row);
            if (dfq_world_cell_is_free(col, row)) {
                P->px[P->n] = px;
                P->py[P->n] = py;
                P->n++;
            }
        }
    int rc = dfq_featspace_grid_neighbours(P->px, P->py, P->n, P->neighbours);
    return rc ? ev_fail(rc, "grid neighbours") : 0;
}

int ev_run_init(ev_run *run, const ev_options *o)
{
    run->o = o;
    run->t_start = dfq_train_clock();
    dfq_tasknet_tile_centres(EV_TILES, EV_TILES, run->tile_centres);
    dfq_tasknet_value_levels(run->value_levels);
    run->tiles = (ev_task){"6x6 tiles", 2, run->tile_centres, EV_TILES * EV_TILES};
    run->value = (ev_task){"optimal value", 1, run->value_levels, DFQ_TASKNET_VALUE_LEVELS};
    run->adapt_csv = open_memstream(&run->adapt_text, &run->adapt_len);
    if (!run->adapt_csv) {
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
        return 1;
    }
    return positions_init(&run->P);
}

void ev_run_free(ev_run *run)
{
    if (run->adapt_csv)
        fclose(run->adapt_csv);
    free(run->adapt_text); /* open_memstream's buffer comes from malloc */
    run->adapt_csv = NULL;
    run->adapt_text = NULL;
}

/* ---- data: perfect sampling -------------------------------------------------------------- */

void ev_wire_image(float *x, double sigma, dfq_rng *rng)
{
    uint8_t bytes[EV_NPIX];
    if (sigma > 0)
        dfq_world_add_noise(x, EV_NPIX, sigma, rng);
    dfq_world_quantize(x, EV_NPIX, bytes);
    for (size_t k = 0; k < EV_NPIX; k++)
        x[k] = (float)bytes[k] / 255.0f;
}

int ev_dataset_make(const ev_run *run, ev_dataset *d, size_t n, const int *pos, double sigma,
                    dfq_rng *rng)
{
    memset(d, 0, sizeof *d);
    d->n = n;
    d->x = ev_alloc(n * EV_NPIX * sizeof *d->x);
    d->clean = ev_alloc(n * EV_NPIX * sizeof *d->clean);
    d->pos = ev_alloc(n * sizeof *d->pos);
    d->tile = ev_alloc(n * sizeof *d->tile);
    d->value = ev_alloc(n * sizeof *d->value);
    if (!d->x || !d->clean || !d->pos || !d->tile || !d->value)
        return 1;
    for (size_t i = 0; i < n; i++) {
        dfq_state s = ev_position_state(run, (size_t)pos[i]);
        float *c = d->clean + i * EV_NPIX, *x = d->x + i * EV_NPIX;
        int rc = dfq_world_render(s, EV_SIDE, EV_SIDE, EV_PPM, c);
        if (rc)
            return ev_fail(rc, "render");
        memcpy(x, c, EV_NPIX * sizeof *x);
        ev_wire_image(x, sigma, rng);
        d->pos[i] = pos[i];
        d->tile[i] = dfq_tasknet_tile_class(s.x, s.y, EV_TILES, EV_TILES);
        d->value[i] = dfq_tasknet_value_class(s.x, s.y);
    }
    return 0;
}

int ev_dataset_perfect(const ev_run *run, ev_dataset *d, size_t n, double sigma, dfq_rng *rng)
{
    int *pos = ev_alloc(n * sizeof *pos);
    if (!pos)
        return 1;
    for (size_t i = 0; i < n; i++)
        pos[i] = (int)(i % run->P.n);
    int rc = ev_dataset_make(run, d, n, pos, sigma, rng);
    dfq_free(pos);
    return rc;
}

int ev_dataset_random(const ev_run *run, ev_dataset *d, size_t n, double sigma, dfq_rng *rng)
{
    int *pos = ev_alloc(n * sizeof *pos);
    if (!pos)
        return 1;
    for (size_t i = 0; i < n; i++)
        pos[i] = (int)dfq_rng_below(rng, run->P.n);
    int rc = ev_dataset_make(run, d, n, pos, sigma, rng);
    dfq_free(pos);
    return rc;
}

void ev_dataset_free(ev_dataset *d)
{
    dfq_free(d->x);
    dfq_free(d->clean);
    dfq_free(d->pos);
    dfq_free(d->tile);
    dfq_free(d->value);
    memset(d, 0, sizeof *d);
}

float *ev_noisy_training_images(const ev_run *run, const ev_dataset *train, double sigma,
                                size_t total, size_t n_plain, uint64_t stream)
{
    size_t n = train->n;
    float *x = ev_alloc(total * EV_NPIX * sizeof *x);
    if (!x)
        return NULL;
    dfq_rng base, rng;
    dfq_rng_seed(&base, (uint64_t)run->o->seed);
    rng = dfq_rng_split(&base, stream);
    for (size_t k = 0; k < total; k++) {
        float *xk = x + k * EV_NPIX;
        memcpy(xk, train->x + (k % n) * EV_NPIX, EV_NPIX * sizeof *xk);
        if (k >= n_plain && sigma > 0)
            ev_wire_image(xk, sigma, &rng);
    }
    return x;
}

const int *ev_labels_of(const ev_task *t, const ev_dataset *d)
{
    return t->out_dim == 2 ? d->tile : d->value;
}

/* Targets [n][2] (scaled tile centres) or [n][1] (scaled optimal value) of a data set. */
float *ev_targets_of(const ev_run *run, const ev_task *t, const ev_dataset *d)
{
    float *y = ev_alloc(d->n * t->out_dim * sizeof *y);
    if (!y)
        return NULL;
    for (size_t i = 0; i < d->n; i++) {
        if (t->out_dim == 2) {
            y[2 * i] = run->tile_centres[2 * d->tile[i]];
            y[2 * i + 1] = run->tile_centres[2 * d->tile[i] + 1];
        } else {
            y[i] = run->value_levels[d->value[i]];
        }
    }
    return y;
}

int ev_forward(const dfq_net *net, int layers, const float *x, size_t n, int threads, float **out)
{
    dfq_engine *e = NULL;
    *out = ev_alloc(n * dfq_net_units(net, layers) * sizeof **out);
    if (!*out)
        return 1;
    int rc = dfq_engine_create(&e, net, threads, 0);
    if (rc)
        return ev_fail(rc, "engine");
    rc = dfq_engine_forward(e, x, n, layers, *out);
    dfq_engine_destroy(e);
    return rc ? ev_fail(rc, "forward pass") : 0;
}
