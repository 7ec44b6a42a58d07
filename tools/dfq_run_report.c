/* dfq_run_report.c: dfq-run-report, the pictures and the summary of a run folder written by
 * the daemons (tools/dfq-run): the learning curve from curve.csv (the paper's Fig. 11 for one
 * run), the feature space of the latest encoder with one noisy image of every agent position
 * marked by the 6 x 6 tiling (Figs. 5 and 12) and the state-value function over the feature
 * space (Fig. 12) from models/latest.dfq, and summary.txt from curve.csv and updates.csv. The
 * value function spans the codes of every observation in the trainer's log, as dfq-experiment
 * spans the codes of its stored observations, so the two tools draw the same pictures. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_cli.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_model.h"
#include "dfq_plot.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_report.h"
#include "dfq_world.h"

#define PROGRAM "dfq-run-report"

static void usage(FILE *f)
{
    fprintf(f, "usage: " PROGRAM " --run DIR [--noise SIGMA] [--seed S] [--title TEXT]\n"
               "Writes DIR/learning_curve.png (from DIR/curve.csv), DIR/feature_space.png and\n"
               "DIR/value_function.png (with their CSV data, from DIR/models/latest.dfq and the codes of\n"
               "the observations in DIR/transitions.lcmlog), each with its .svg, and DIR/summary.txt.\n"
               "  --noise SIGMA   noise of the feature-space images (default 0.1)\n"
               "  --seed S        their noise seed (default 1; the image noise uses S + 77)\n"
               "  --title TEXT    title of the learning curve\n");
}

static int join(char *buf, size_t size, const char *dir, const char *name)
{
    int n = snprintf(buf, size, "%s/%.200s", dir, name);
    return n > 0 && (size_t)n < size ? 0 : -1;
}

/* Column `col` (0-based) of every data line of a CSV with a header. */
typedef struct table {
    double *v; /* rows x cols */
    size_t rows, cols;
} table;

static int read_csv(const char *path, table *t)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(path, "r");
    if (!f)
        return DFQ_ERR_IO;
    char line[4096];
    size_t cap = 0;
    int header = 1, rc = DFQ_OK;
    while (fgets(line, sizeof line, f)) {
        if (header) {
            t->cols = 1;
            for (char *p = line; *p; p++)
                t->cols += *p == ',';
            header = 0;
            continue;
        }
        if (t->rows == cap) {
            cap = cap ? 2 * cap : 1024;
            double *v = realloc(t->v, cap * t->cols * sizeof *v);
            if (!v) {
                rc = DFQ_ERR_NOMEM;
                break;
            }
            t->v = v;
        }
        char *p = line;
        for (size_t c = 0; c < t->cols; c++) {
            char *end;
            double d = strtod(p, &end);
            if (end == p) /* hexadecimal CRCs and empty cells */
                d = NAN;
            t->v[t->rows * t->cols + c] = d;
            p = strchr(end, ',');
            if (!p)
                p = end;
            else
                p++;
        }
        t->rows++;
    }
    fclose(f);
    return rc;
}

static double cell(const table *t, size_t row, size_t col) { return t->v[row * t->cols + col]; }

/* Codes of the log's observations, stored once per image as the loop stores them. */
typedef struct codes {
    dfq_policy *policy;
    size_t pixels, n, cap;
    uint8_t *batch, last[4096];
    int have_last;
    float lo[2], hi[2];
    int rc;
} codes;

static void flush_batch(codes *c)
{
    if (!c->n || c->rc)
        return;
    float *z = malloc(c->n * 2 * sizeof *z);
    if (!z) {
        c->rc = DFQ_ERR_NOMEM;
        return;
    }
    c->rc = dfq_policy_encode(c->policy, c->batch, c->n, z);
    for (size_t k = 0; k < c->n && !c->rc; k++)
        for (int i = 0; i < 2; i++) {
            c->lo[i] = fminf(c->lo[i], z[2 * k + i]);
            c->hi[i] = fmaxf(c->hi[i], z[2 * k + i]);
        }
    free(z);
    c->n = 0;
}

static void add_image(codes *c, const uint8_t *px)
{
    memcpy(c->batch + c->n * c->pixels, px, c->pixels);
    if (++c->n == c->cap)
        flush_batch(c);
}

static int on_event(void *user, const dfq_eventlog_event *ev)
{
    codes *c = user;
    dfq_proto_transition t;
    if (strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || dfq_proto_parse_transition(ev->data, ev->size, &t) ||
        dfq_proto_transition_check(&t, c->pixels))
        return 0;
    if (!c->have_last || memcmp(c->last, t.obs.pixels, c->pixels) != 0)
        add_image(c, t.obs.pixels);
    add_image(c, t.next.pixels);
    memcpy(c->last, t.next.pixels, c->pixels);
    c->have_last = 1;
    return c->rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-run-report");
    const char *run = NULL, *title = NULL;
    double noise = 0.1;
    long seed = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        if (!strcmp(a, "--run"))
            run = v;
        else if (!strcmp(a, "--title"))
            title = v;
        else if (!strcmp(a, "--noise")) {
            if (dfq_cli_double(v, 0, 10, &noise))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--seed")) {
            if (dfq_cli_long(v, 0, 2147483647L, &seed))
                return dfq_cli_bad(PROGRAM, a, v);
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
    }
    if (!run) {
        fprintf(stderr, PROGRAM ": --run DIR is required (try --help)\n");
        return 2;
    }
    char path[4096], csv[4096], text[256];
    int failed = 0;

    /* the learning curve */
    table curve;
    join(path, sizeof path, run, "curve.csv");
    int rc = read_csv(path, &curve);
    if (rc || curve.rows == 0 || curve.cols < 9) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, rc ? dfq_strerror(rc) : "no evaluations");
        failed = 1;
    } else {
        double *x = malloc(curve.rows * sizeof *x), *y = malloc(curve.rows * sizeof *y);
        if (!x || !y)
            return 1;
        for (size_t r = 0; r < curve.rows; r++) {
            x[r] = cell(&curve, r, 0);
            y[r] = cell(&curve, r, 1);
        }
        dfq_plot_run pr = {x, y, curve.rows};
        snprintf(text, sizeof text, "DFQ through the daemons, sigma %.2f, seed %ld", noise, seed);
        dfq_plot_opts o = {.title = title ? title : text, .xlabel = "episode",
                           .ylabel = "average reward (greedy, 30 starts)"};
        join(path, sizeof path, run, "learning_curve.png");
        if ((rc = dfq_plot_learning_curve(path, &pr, 1, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, "optimal -5.1", &o))) {
            fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
            failed = 1;
        }
        free(x);
        free(y);
    }

    /* the latest model's feature space and value function */
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_policy *policy = NULL;
    int generation = -1;
    join(path, sizeof path, run, "models/latest.dfq");
    rc = dfq_model_read_file(path, &buf, &len);
    if (!rc)
        rc = dfq_policy_from_model(&policy, buf, len, DFQ_WORLD_ACTIONS, 0, &generation);
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
        failed = 1;
    } else {
        snprintf(text, sizeof text, "feature space, generation %d", generation);
        join(path, sizeof path, run, "feature_space.png");
        join(csv, sizeof csv, run, "feature_space.csv");
        if ((rc = dfq_report_feature_space(policy, noise, (uint64_t)seed + 77, text, csv, path))) {
            fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
            failed = 1;
        }
        const dfq_approx *q = dfq_policy_qfunction(policy);
        if (q && dfq_policy_code_size(policy) == 2 && dfq_policy_inputs(policy) <= sizeof((codes *)0)->last) {
            codes c = {.policy = policy, .pixels = dfq_policy_inputs(policy), .cap = 1024,
                       .lo = {INFINITY, INFINITY}, .hi = {-INFINITY, -INFINITY}};
            c.batch = malloc(c.cap * c.pixels);
            join(path, sizeof path, run, "transitions.lcmlog");
            rc = c.batch ? dfq_eventlog_scan(path, on_event, &c, NULL) : DFQ_ERR_NOMEM;
            flush_batch(&c);
            free(c.batch);
            if (!rc)
                rc = c.rc;
            if (!rc && !(c.lo[0] <= c.hi[0]))
                rc = DFQ_ERR_EMPTY;
            snprintf(text, sizeof text, "state value, generation %d", generation);
            join(path, sizeof path, run, "value_function.png");
            join(csv, sizeof csv, run, "value_function.csv");
            if (!rc)
                rc = dfq_report_value_function(q, c.lo, c.hi, 100, text, csv, path);
            if (rc) {
                fprintf(stderr, PROGRAM ": value function: %s\n", dfq_strerror(rc));
                failed = 1;
            }
        }
    }
    dfq_policy_destroy(policy);

    /* summary.txt */
    table up;
    join(path, sizeof path, run, "updates.csv");
    int urc = read_csv(path, &up);
    join(path, sizeof path, run, "summary.txt");
    FILE *s = fopen(path, "w");
    for (FILE *f = stdout; f; f = f == stdout ? s : NULL) {
        if (curve.rows) {
            double best = -1e9, last = cell(&curve, curve.rows - 1, 1);
            long best_at = -1, at_5_6 = -1;
            for (size_t r = 0; r < curve.rows; r++) {
                double y = cell(&curve, r, 1);
                if (y > best) {
                    best = y;
                    best_at = (long)cell(&curve, r, 0);
                }
                if (at_5_6 < 0 && y >= -5.6)
                    at_5_6 = (long)cell(&curve, r, 0);
            }
            fprintf(f, "episodes %zu, final evaluation %.2f, best %.2f (first at episode %ld), "
                       "first >= -5.6 at episode %ld\n",
                    curve.rows, last, best, best_at, at_5_6);
        }
        if (!urc && up.rows && up.cols >= 17) {
            double train = 0, encode = 0, fqi = 0, total = 0;
            for (size_t r = 0; r < up.rows; r++) {
                train += cell(&up, r, 11);
                encode += cell(&up, r, 12);
                fqi += cell(&up, r, 13);
                total += cell(&up, r, 14);
            }
            size_t l = up.rows - 1;
            fprintf(f, "generations %.0f, observations %.0f, transitions %.0f, updates %zu\n", cell(&up, l, 3),
                    cell(&up, l, 6), cell(&up, l, 7), up.rows);
            fprintf(f, "trainer %.1f s: autoencoders %.1f s, encoding %.1f s, FQI %.1f s, models and disk %.1f s\n",
                    total, train, encode, fqi, total - train - encode - fqi);
        }
    }
    if (s)
        fclose(s);
    free(curve.v);
    free(up.v);
    return failed;
}
