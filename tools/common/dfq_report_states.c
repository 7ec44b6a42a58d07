/* dfq_report_states.c: the pictures of a task other than the maze (dfq_report.h): the true
 * states of a run's stored observations, recorded from the trainer's log or through a sensor
 * that remembers what it observed, and the feature space coloured by each state number and
 * the state value over the true state drawn from them. */
#include "dfq_report.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_plot.h"

void dfq_report_states_init(dfq_report_states *s, int dim, const char *const *names)
{
    memset(s, 0, sizeof *s);
    s->dim = dim;
    s->names = names;
}

void dfq_report_states_free(dfq_report_states *s)
{
    dfq_free(s->v);
    dfq_free(s->pred);
    dfq_free(s->seen);
    s->v = s->seen = NULL;
    s->pred = NULL;
    s->n = s->cap = s->nseen = s->seen_cap = 0;
}

/* The first capacity of the arrays of rows. */
#define ROWS_FIRST 1024

int dfq_report_states_add(dfq_report_states *s, const double *state, size_t pred)
{
    if (s->dim < 1 || s->dim > DFQ_TASK_MAX_STATE || pred > s->n)
        return DFQ_ERR_INVALID;
    const dfq_grow_array rows[] = {{(void **)&s->v, (size_t)s->dim * sizeof *s->v},
                                   {(void **)&s->pred, sizeof *s->pred}};
    int rc = dfq_grow_arrays(rows, 2, &s->cap, s->n + 1, ROWS_FIRST);
    if (rc)
        return rc;
    for (int j = 0; j < s->dim; j++)
        s->v[s->n * (size_t)s->dim + (size_t)j] = state ? state[j] : NAN;
    s->pred[s->n++] = pred;
    return 0;
}

static int recording_observe(const dfq_sensor *sn, const dfq_task_state *state, dfq_rng *rng, uint8_t *pixels)
{
    dfq_report_states *s = sn->self;
    int rc = s->inner->observe(s->inner, state, rng, pixels);
    if (!rc)
        rc = dfq_grow((void **)&s->seen, &s->seen_cap, s->nseen + 1, ROWS_FIRST, (size_t)s->dim * sizeof *s->seen);
    if (!rc)
        memcpy(s->seen + s->nseen++ * (size_t)s->dim, state->v, (size_t)s->dim * sizeof *s->seen);
    return rc;
}

dfq_sensor dfq_report_states_sensor(dfq_report_states *s, const dfq_sensor *inner)
{
    s->inner = inner;
    s->nseen = 0;
    dfq_sensor sn = *inner;
    sn.observe = recording_observe;
    sn.self = s;
    return sn;
}

int dfq_report_states_episode(dfq_report_states *s, size_t stored)
{
    size_t seen = s->nseen;
    s->nseen = 0;
    if (stored < s->n)
        return DFQ_ERR_STATE;
    size_t added = stored - s->n;
    if (added != seen && added + 1 != seen)
        return DFQ_ERR_STATE;
    /* the episode's first image was not stored again: it continues the last stored one */
    size_t skip = seen - added;
    int rc = 0;
    for (size_t k = skip; k < seen && !rc; k++)
        rc = dfq_report_states_add(s, s->seen + k * (size_t)s->dim, k == 0 ? s->n : s->n - 1);
    return rc;
}

/* A state number's name as part of a file name: letters, digits, '-' and '_' kept, others '_'. */
static void file_part(char *buf, size_t size, const char *name)
{
    size_t k = 0;
    for (const char *p = name ? name : ""; *p && k + 1 < size && k < 40; p++) {
        char c = *p;
        int keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
        buf[k++] = keep ? c : '_';
    }
    if (k == 0 && size > 1)
        buf[k++] = '_';
    buf[k] = '\0';
}

/* dir/STEM.EXT */
static int out_path(char *buf, size_t size, const char *dir, const char *stem, const char *ext)
{
    int n = snprintf(buf, size, "%s/%s.%s", dir, stem, ext);
    return n > 0 && (size_t)n < size ? 0 : DFQ_ERR_SIZE;
}

/* "NAME, LO .. HI" (the range of its finite values) for a colour bar. */
static void range_label(char *buf, size_t size, const char *name, const double *v, size_t n, size_t stride)
{
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (isfinite(v[i * stride])) {
            lo = fmin(lo, v[i * stride]);
            hi = fmax(hi, v[i * stride]);
        }
    if (lo <= hi)
        snprintf(buf, size, "%s, %.6g .. %.6g", name, lo, hi);
    else
        snprintf(buf, size, "%s (no data)", name);
}

/* feature_space_NAME.*: the first two code numbers of every observation coloured by state
 * number j. */
static int feature_space(const char *dir, const dfq_report_states *s, const float *codes, size_t d, int j,
                         int generation, double *zx, double *zy, double *val)
{
    const char *name = s->names && s->names[j] ? s->names[j] : "state";
    char part[48], stem[64], path[4096], title[160], bar[160];
    file_part(part, sizeof part, name);
    snprintf(stem, sizeof stem, "feature_space_%s", part);
    int rc = out_path(path, sizeof path, dir, stem, "csv");
    FILE *f = rc ? NULL : fopen(path, "w");
    if (!rc && !f)
        rc = dfq_error_from_errno(errno);
    if (f)
        fprintf(f, "observation,z1,z2,%s\n", name);
    for (size_t i = 0; i < s->n; i++) {
        zx[i] = codes[i * d];
        zy[i] = codes[i * d + 1];
        val[i] = s->v[i * (size_t)s->dim + (size_t)j];
        if (f)
            fprintf(f, "%zu,%.6f,%.6f,%.6f\n", i, zx[i], zy[i], val[i]);
    }
    if (f && fclose(f) != 0 && !rc)
        rc = dfq_error_from_errno(errno);
    if (!rc)
        rc = out_path(path, sizeof path, dir, stem, "png");
    if (!rc) {
        snprintf(title, sizeof title, "feature space by %s, generation %d", name, generation);
        range_label(bar, sizeof bar, name, val, s->n, 1);
        dfq_plot_opts opts = {.title = title, .xlabel = "z1", .ylabel = "z2"};
        rc = dfq_plot_value_scatter(path, zx, zy, val, s->n, DFQ_PLOT_CMAP_COLOR, bar, &opts);
    }
    return rc;
}

/* V = max_a Q(features, a) at every observation into v [n] (NaN where no action is informed). */
static int state_values(const dfq_report_states *s, const float *codes, size_t d, const dfq_approx *q, double *v)
{
    size_t dim = dfq_approx_dim(q);
    if ((dim != d && dim != 2 * d) || dim > DFQ_APPROX_MAX_DIM)
        return DFQ_ERR_INVALID;
    float feat[DFQ_APPROX_MAX_DIM];
    for (size_t i = 0; i < s->n; i++) {
        const float *z = codes + i * d, *zp = codes + s->pred[i] * d;
        for (size_t k = 0; k < d; k++) {
            feat[k] = z[k];
            if (dim > d)
                feat[d + k] = z[k] - zp[k];
        }
        int a = dfq_fqi_greedy(q, feat, &v[i]);
        if (a == DFQ_ERR_EMPTY)
            v[i] = NAN;
        else if (a < 0)
            return a;
    }
    return 0;
}

/* value_function.*: V at every observation over its first two state numbers. */
static int value_function(const char *dir, const dfq_report_states *s, const float *codes, size_t d,
                          const dfq_approx *q, int generation, double *sx, double *sy, double *val)
{
    const char *nx = s->names && s->names[0] ? s->names[0] : "state 0";
    const char *ny = s->names && s->names[1] ? s->names[1] : "state 1";
    char path[4096], title[160], bar[160];
    int rc = state_values(s, codes, d, q, val);
    if (!rc)
        rc = out_path(path, sizeof path, dir, "value_function", "csv");
    FILE *f = rc ? NULL : fopen(path, "w");
    if (!rc && !f)
        rc = dfq_error_from_errno(errno);
    if (f)
        fprintf(f, "observation,%s,%s,V\n", nx, ny);
    for (size_t i = 0; i < s->n && !rc; i++) {
        sx[i] = s->v[i * (size_t)s->dim];
        sy[i] = s->v[i * (size_t)s->dim + 1];
        fprintf(f, "%zu,%.6f,%.6f,%.6f\n", i, sx[i], sy[i], val[i]);
    }
    if (f && fclose(f) != 0 && !rc)
        rc = dfq_error_from_errno(errno);
    if (!rc)
        rc = out_path(path, sizeof path, dir, "value_function", "png");
    if (!rc) {
        snprintf(title, sizeof title, "state value over the true state, generation %d", generation);
        range_label(bar, sizeof bar, "V = max_a Q", val, s->n, 1);
        dfq_plot_opts opts = {.title = title, .xlabel = nx, .ylabel = ny};
        rc = dfq_plot_value_scatter(path, sx, sy, val, s->n, DFQ_PLOT_CMAP_COLOR, bar, &opts);
    }
    return rc;
}

int dfq_report_task_pictures(const char *dir, const dfq_report_states *s, const float *codes, size_t code_size,
                             const dfq_approx *q, int generation)
{
    if (!dir || !s || (s->n && !codes) || code_size < 2 || s->dim < 1)
        return DFQ_ERR_INVALID;
    size_t m = s->n ? s->n : 1;
    double *x = malloc(m * sizeof *x), *y = malloc(m * sizeof *y), *v = malloc(m * sizeof *v);
    int rc = x && y && v ? 0 : DFQ_ERR_NOMEM;
    for (int j = 0; j < s->dim && !rc; j++)
        rc = feature_space(dir, s, codes, code_size, j, generation, x, y, v);
    if (!rc && q && s->dim >= 2)
        rc = value_function(dir, s, codes, code_size, q, generation, x, y, v);
    free(x);
    free(y);
    free(v);
    return rc;
}
