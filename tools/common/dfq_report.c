/* dfq_report.c: the learning curve, feature-space and value-function pictures of a DFQ run
 * (dfq_report.h). */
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
#include "dfq_rundir.h"

int dfq_report_parse(dfq_opts *p, const char *program, const char *about, const dfq_opt *table, size_t count,
                     void *base, const char *const *run, int argc, char **argv)
{
    dfq_opt_group group = {NULL, table, count, base};
    *p = (dfq_opts){.program = program, .usage = "--run DIR [options]", .about = about, .groups = &group,
                    .ngroups = 1};
    int rc = dfq_opts_parse(p, argc, argv, NULL);
    p->groups = NULL; /* (the group lives only here) */
    p->ngroups = 0;
    if (rc) {
        rc = rc == DFQ_OPTS_HELP ? -1 : dfq_opts_exit_status(rc);
    } else if (!*run) {
        fprintf(stderr, "%s: --run DIR is required (try --help)\n", program);
        rc = 2;
    }
    if (rc)
        dfq_opts_free(p);
    return rc;
}

int dfq_report_begin(const char *program, const char *run, const char *curve, double **episodes,
                     double **rewards, size_t *n)
{
    static const char *const outputs[] = {"learning_curve.png", "summary.txt"};
    int rc = dfq_report_read_curve(curve, episodes, rewards, n), failed = rc || !*n;
    if (failed)
        fprintf(stderr, "%s: %s: %s\n", program, curve, rc ? dfq_strerror(rc) : "no evaluations");
    for (size_t k = 0; k < sizeof outputs / sizeof outputs[0] && !failed; k++) {
        char path[4096];
        failed = dfq_rundir_join(path, sizeof path, run, outputs[k]) ? 1 : dfq_rundir_check_writable(program, path);
    }
    if (failed) {
        dfq_free(*episodes);
        dfq_free(*rewards);
        *episodes = *rewards = NULL;
        *n = 0;
    }
    return failed;
}

int dfq_report_read_curve(const char *path, double **episodes, double **rewards, size_t *n)
{
    *episodes = *rewards = NULL;
    *n = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return dfq_error_from_errno(errno);
    size_t cap = 0;
    int rc = DFQ_OK;
    char line[1024];
    while (!rc && fgets(line, sizeof line, f)) {
        char *end;
        double e = strtod(line, &end);
        if (end == line || *end != ',')
            continue; /* the header */
        double r = strtod(end + 1, NULL);
        const dfq_grow_array columns[] = {{(void **)episodes, sizeof **episodes}, {(void **)rewards, sizeof **rewards}};
        rc = dfq_grow_arrays(columns, 2, &cap, *n + 1, 1024);
        if (rc)
            break;
        (*episodes)[*n] = e;
        (*rewards)[(*n)++] = r;
    }
    if (!rc && ferror(f))
        rc = DFQ_ERR_IO;
    fclose(f);
    if (rc) {
        dfq_free(*episodes);
        dfq_free(*rewards);
        *episodes = *rewards = NULL;
        *n = 0;
    }
    return rc;
}

int dfq_report_mark_kind(int candidate)
{
    switch (candidate) {
    case 1:
        return DFQ_PLOT_MARK_NEW;
    case -1:
        return DFQ_PLOT_MARK_DISCARDED;
    case 2:
        return DFQ_PLOT_MARK_KEPT;
    case -2:
        return DFQ_PLOT_MARK_REVERTED;
    default:
        return -1;
    }
}

/* Appends the mark {x, kind} to *marks [*n] (capacity *cap). */
static int add_mark(dfq_plot_mark **marks, size_t *n, size_t *cap, double x, int kind)
{
    int rc = dfq_grow((void **)marks, cap, *n + 1, 16, sizeof **marks);
    if (!rc)
        (*marks)[(*n)++] = (dfq_plot_mark){x, kind};
    return rc;
}

/* The marks of the changes of a curve's rows (as dfq_report_read_marks says). */
static int curve_marks(const dfq_rundir_changes *c, dfq_plot_mark **marks, size_t *n, size_t *cap)
{
    int rc = DFQ_OK;
    long before = 0;
    for (size_t k = 0; !rc && k < c->n; k++) {
        const dfq_rundir_change *r = &c->rows[k];
        int kind = c->marked                ? dfq_report_mark_kind((int)r->candidate)
                   : r->generation > before ? DFQ_PLOT_MARK_NEW
                   : r->generation < before ? DFQ_PLOT_MARK_REVERTED
                                            : -1;
        before = r->generation;
        if (kind >= 0)
            rc = add_mark(marks, n, cap, (double)r->episode, kind);
    }
    return rc;
}

/* The candidates updates.csv records as discarded (kept_previous, its column 18, is 1), each
 * marked at the first of the curve's rows whose transitions reach its own (column 8). */
static int discarded_marks(FILE *f, dfq_plot_mark **marks, size_t *n, size_t *cap, const dfq_rundir_changes *c)
{
    char line[1024];
    int rc = DFQ_OK;
    if (!fgets(line, sizeof line, f) || !strstr(line, ",transitions,") || !strstr(line, ",kept_previous"))
        return ferror(f) ? DFQ_ERR_IO : DFQ_OK; /* not the trainer's table: nothing to mark */
    while (!rc && fgets(line, sizeof line, f)) {
        long transitions, kept;
        if (dfq_rundir_int_column(line, 8, &transitions) || dfq_rundir_int_column(line, 18, &kept) || kept != 1)
            continue;
        size_t k = 0;
        while (k < c->n && c->rows[k].transitions < transitions)
            k++;
        if (k < c->n)
            rc = add_mark(marks, n, cap, (double)c->rows[k].episode, DFQ_PLOT_MARK_DISCARDED);
    }
    return !rc && ferror(f) ? DFQ_ERR_IO : rc;
}

int dfq_report_read_marks(const char *curve_path, const char *updates_path, dfq_plot_mark **marks,
                          size_t *n)
{
    *marks = NULL;
    *n = 0;
    FILE *f = fopen(curve_path, "r");
    if (!f)
        return dfq_error_from_errno(errno);
    dfq_rundir_changes c;
    size_t cap = 0;
    int rc = dfq_rundir_read_changes(f, DFQ_RUNDIR_LENIENT, &c);
    fclose(f);
    if (!rc)
        rc = curve_marks(&c, marks, n, &cap);
    FILE *u = !rc && !c.marked && updates_path ? fopen(updates_path, "r") : NULL;
    if (u) {
        rc = discarded_marks(u, marks, n, &cap, &c);
        fclose(u);
    }
    dfq_free(c.rows);
    if (rc) {
        dfq_free(*marks);
        *marks = NULL;
        *n = 0;
    }
    return rc;
}

int dfq_report_learning_curve(const char *png_path, const dfq_task *task, const double *episodes,
                              const double *rewards, size_t n, const dfq_plot_mark *marks,
                              size_t nmarks, const char *title)
{
    dfq_plot_run run = {episodes, rewards, n};
    char ylabel[64];
    snprintf(ylabel, sizeof ylabel, "average reward (greedy, %d starts)", task->num_eval_starts);
    dfq_plot_opts opts = {.title = title, .xlabel = "episode", .ylabel = ylabel, .marks = marks,
                          .nmarks = nmarks};
    int maze = task == dfq_task_maze();
    return dfq_plot_learning_curve(png_path, &run, 1, maze ? -DFQ_WORLD_OPTIMAL_MEAN_STEPS : NAN,
                                   maze ? "optimal -5.1" : NULL, &opts);
}

int dfq_report_feature_space(const dfq_sensor *sensor, dfq_policy *policy, uint64_t seed, const char *title,
                             const char *csv_path, const char *png_path)
{
    enum { SIDE = DFQ_WORLD_IMAGE_SIDE, PPM = DFQ_WORLD_PIXELS_PER_METRE };
    if (!sensor || !policy || dfq_policy_inputs(policy) != (size_t)sensor->width * (size_t)sensor->height ||
        dfq_policy_code_size(policy) < 2)
        return DFQ_ERR_INVALID;
    const size_t px = dfq_policy_inputs(policy), d = dfq_policy_code_size(policy), cap = SIDE * SIDE;
    uint8_t *images = dfq_alloc(cap * px);
    float *codes = dfq_alloc(cap * d * sizeof *codes);
    dfq_state *states = dfq_alloc(cap * sizeof *states);
    int rc = (!images || !codes || !states) ? DFQ_ERR_NOMEM : DFQ_OK;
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
            dfq_task_state ts = {{s.x, s.y}};
            rc = sensor->observe(sensor, &ts, &rng, images + n * px);
            states[n++] = s;
        }
    if (!rc)
        rc = dfq_policy_encode(policy, images, n, codes);
    if (!rc)
        rc = dfq_report_scatter(codes, d, states, n, title, csv_path, png_path);
    dfq_free(images);
    dfq_free(codes);
    dfq_free(states);
    return rc;
}

int dfq_report_scatter(const float *codes, size_t d, const dfq_state *states, size_t n, const char *title,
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

void dfq_report_code_box(const float *codes, size_t n, float *lo, float *hi)
{
    for (int j = 0; j < 2; j++) {
        lo[j] = INFINITY;
        hi[j] = -INFINITY;
        for (size_t k = 0; k < n; k++) {
            lo[j] = fminf(lo[j], codes[2 * k + (size_t)j]);
            hi[j] = fmaxf(hi[j], codes[2 * k + (size_t)j]);
        }
        if (!n)
            lo[j] = hi[j] = 0.5f;
    }
}

void dfq_report_box_widen(float *lo, float *hi)
{
    for (int j = 0; j < 2; j++)
        if (!(hi[j] - lo[j] >= 1e-3f)) {
            float mid = lo[j] <= hi[j] ? 0.5f * (lo[j] + hi[j]) : 0.5f;
            lo[j] = mid - 5e-4f;
            hi[j] = mid + 5e-4f;
        }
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
        float wlo[2] = {lo[0], lo[1]}, whi[2] = {hi[0], hi[1]};
        dfq_report_box_widen(wlo, whi); /* a collapsed feature space still gets a picture */
        double extent[4] = {wlo[0], whi[0], wlo[1], whi[1]};
        dfq_plot_opts opts = {.title = title, .xlabel = "z1", .ylabel = "z2"};
        rc = dfq_plot_heatmap(png_path, values, n, n, extent, DFQ_PLOT_CMAP_GREY, "V(z)", &opts);
    }
    dfq_free(values);
    dfq_free(support);
    return rc;
}
