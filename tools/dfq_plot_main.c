/* dfq_plot_main.c: dfq-plot, the command-line front end of tools/common/dfq_plot.h: learning
 * curves, line plots, feature-space scatter plots, heat maps and image grids from CSV files,
 * written as PNG and SVG. Exit status 0 on success, 1 when an input cannot be read or a
 * picture cannot be written, 2 for bad arguments. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_plot.h"

static const char usage_text[] =
    "usage: dfq-plot COMMAND [--out FILE.png] [options] INPUT...\n"
    "\n"
    "Draws a figure from CSV files (comma-separated, '#' starts a comment line) as a PNG and,\n"
    "beside it, the same figure as an SVG (FILE.svg).\n"
    "\n"
    "commands:\n"
    "  curve    learning curve: one CSV per run, with a header line; the mean over the runs\n"
    "           at each x as a line and the +-1 standard deviation band (the paper's Fig. 11)\n"
    "  lines    one line per y column of every CSV (e.g. reconstruction error per epoch)\n"
    "  scatter  feature-space scatter plot of one CSV with columns z1,z2,class (Fig. 5, 12)\n"
    "  heatmap  heat map of a CSV grid of numbers with a colour bar (Fig. 12); 'nan' or an\n"
    "           empty cell means no data and is drawn black\n"
    "  images   grid of grey images, one CSV line per image, intensities in [0, max] (Fig. 6)\n"
    "\n"
    "options for every command:\n"
    "  --out FILE.png      the picture to write, and FILE.svg beside it (default:\n"
    "                      COMMAND.png and COMMAND.svg in the current directory)\n"
    "  --title TEXT        title above the plot\n"
    "  --xlabel TEXT       x axis label (curve, lines, scatter: default the column name)\n"
    "  --ylabel TEXT       y axis label\n"
    "  --size WxH          picture size in pixels (default: chosen per figure)\n"
    "  --xrange A,B        x axis range (default: from the data)\n"
    "  --yrange A,B        y axis range\n"
    "  --help              this text\n"
    "curve:\n"
    "  --x NAME            x column (default: the first column)\n"
    "  --y NAME            y column (default: the second column)\n"
    "  --ref V             dashed reference line at y = V, e.g. --ref -5.1 (the optimum)\n"
    "  --ref-label TEXT    its legend entry (default: 'optimum V')\n"
    "lines:\n"
    "  --x NAME            x column (default: the first column)\n"
    "  --y NAME[,NAME...]  y columns (default: all other columns)\n"
    "  --markers           a dot at every point\n"
    "scatter:\n"
    "  --x NAME --y NAME   feature columns (default: z1, z2)\n"
    "  --class NAME        class column (default: class); classes < 0 are left out\n"
    "  --tiles CxR         classes are tiles class = row*C + col of a C x R tiling, row 0 at\n"
    "                      the bottom (default: 6x6, the maze); --tiles 0: plain classes\n"
    "heatmap:\n"
    "  --extent X0,X1,Y0,Y1  the data rectangle of the grid (default: 0,cols,0,rows)\n"
    "  --top-first         the first line of the grid is the top row (default: the bottom)\n"
    "  --cmap color|grey   colour map (default color; grey: brightness = value, as the paper)\n"
    "  --vrange A,B        colour scale range (default: the finite values)\n"
    "  --label TEXT        colour bar label\n"
    "images:\n"
    "  --image-width W     pixels per image row (required); the height is the line length / W\n"
    "  --cols N            images per row of the grid (default 10)\n"
    "  --scale K           magnification (default 4)\n"
    "  --spacing S         pixels between images (default 2)\n"
    "  --max M             intensity of white (default 1; 255 for 8-bit values)\n"
    "\n"
    "examples:\n"
    "  dfq-plot curve --ref -5.1 --x episode --y eval_reward RUN*/curve.csv  (curve.png)\n"
    "  dfq-plot curve --out curve.png --title 'DFQ, 5 runs' --ref -5.1 run1.csv run2.csv\n"
    "  dfq-plot scatter --out features.png features.csv\n"
    "  dfq-plot heatmap --out value.png --extent 0,1,0,1 --label 'V(z)' value.csv\n";

/* A one-line complaint about the arguments, exit status 2. */
static void usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("dfq-plot: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputs(" (see dfq-plot --help)\n", stderr);
    va_end(ap);
    exit(2);
}

/* A one-line failure report, exit status 1. */
static void fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("dfq-plot: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(1);
}

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p)
        fail("out of memory");
    return p;
}

static void *xrealloc(void *p, size_t n)
{
    p = realloc(p, n ? n : 1);
    if (!p)
        fail("out of memory");
    return p;
}

/* ---- arguments --------------------------------------------------------------------------- */

typedef struct args {
    const char *command, *out, *title, *xlabel, *ylabel;
    int width, height;
    double xr[2], yr[2], vr[2];
    const char *xcol, *ycol, *classcol;
    double ref;
    const char *ref_label;
    int markers;
    int tile_cols, tile_rows;
    double extent[4];
    int have_extent, top_first, cmap;
    const char *bar_label;
    long image_width, cols, scale, spacing;
    double max;
    const char **inputs;
    size_t ninputs;
    char default_out[16]; /* COMMAND.png when --out is not given */
} args;

static double parse_number(const char *opt, const char *s)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
        usage_error("%s needs a number, not '%s'", opt, s);
    return v;
}

static long parse_long(const char *opt, const char *s, long lo, long hi)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        usage_error("%s needs an integer from %ld to %ld, not '%s'", opt, lo, hi, s);
    return v;
}

/* Parses exactly n comma-separated numbers of s into v. */
static void parse_list(const char *opt, const char *s, double *v, int n)
{
    const char *p = s;
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        v[i] = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v[i]) ||
            (i + 1 < n ? *end != ',' : *end != '\0'))
            usage_error("%s needs %d comma-separated numbers, not '%s'", opt, n, s);
        p = end + 1;
    }
}

static void parse_size(const char *opt, const char *s, int *w, int *h)
{
    char *end;
    long a = strtol(s, &end, 10), b = 0;
    if (end != s && (*end == 'x' || *end == 'X')) {
        const char *q = end + 1;
        b = strtol(q, &end, 10);
        if (end == q)
            b = 0;
    }
    if (*end != '\0' || a < 100 || b < 100 || a > 8000 || b > 8000)
        usage_error("%s needs WIDTHxHEIGHT in pixels, 100 to 8000 each, not '%s'", opt, s);
    *w = (int)a;
    *h = (int)b;
}

static void parse_args(int argc, char **argv, args *a)
{
    memset(a, 0, sizeof *a);
    a->ref = NAN;
    a->tile_cols = a->tile_rows = 6;
    a->cols = 10;
    a->scale = 4;
    a->spacing = 2;
    a->max = 1.0;
    a->inputs = xmalloc((size_t)argc * sizeof *a->inputs);
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(usage_text, stdout);
            exit(0);
        }
    if (argc < 2)
        usage_error("no command given");
    a->command = argv[1];
    static const char *const commands[] = {"curve", "lines", "scatter", "heatmap", "images"};
    int known = 0;
    for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
        known |= strcmp(a->command, commands[k]) == 0;
    if (!known)
        usage_error("unknown command '%s'", a->command);
    for (int i = 2; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--") == 0) {
            while (++i < argc)
                a->inputs[a->ninputs++] = argv[i];
            break;
        }
        if (strncmp(opt, "--", 2) != 0 || opt[2] == '\0') {
            a->inputs[a->ninputs++] = opt;
            continue;
        }
        if (strcmp(opt, "--markers") == 0) {
            a->markers = 1;
            continue;
        }
        if (strcmp(opt, "--top-first") == 0) {
            a->top_first = 1;
            continue;
        }
        if (i + 1 >= argc)
            usage_error("%s needs a value", opt);
        const char *val = argv[++i];
        if (strcmp(opt, "--out") == 0)
            a->out = val;
        else if (strcmp(opt, "--title") == 0)
            a->title = val;
        else if (strcmp(opt, "--xlabel") == 0)
            a->xlabel = val;
        else if (strcmp(opt, "--ylabel") == 0)
            a->ylabel = val;
        else if (strcmp(opt, "--size") == 0)
            parse_size(opt, val, &a->width, &a->height);
        else if (strcmp(opt, "--xrange") == 0)
            parse_list(opt, val, a->xr, 2);
        else if (strcmp(opt, "--yrange") == 0)
            parse_list(opt, val, a->yr, 2);
        else if (strcmp(opt, "--vrange") == 0)
            parse_list(opt, val, a->vr, 2);
        else if (strcmp(opt, "--x") == 0)
            a->xcol = val;
        else if (strcmp(opt, "--y") == 0)
            a->ycol = val;
        else if (strcmp(opt, "--class") == 0)
            a->classcol = val;
        else if (strcmp(opt, "--ref") == 0)
            a->ref = parse_number(opt, val);
        else if (strcmp(opt, "--ref-label") == 0)
            a->ref_label = val;
        else if (strcmp(opt, "--tiles") == 0) {
            if (strcmp(val, "0") == 0) {
                a->tile_cols = a->tile_rows = 0;
            } else {
                char *end;
                long c = strtol(val, &end, 10), r = 0;
                if (end != val && (*end == 'x' || *end == 'X')) {
                    const char *q = end + 1;
                    r = strtol(q, &end, 10);
                    if (end == q)
                        r = 0;
                }
                if (*end != '\0' || c < 1 || r < 1 || c > 64 || r > 64)
                    usage_error("--tiles needs COLSxROWS (1 to 64 each) or 0, not '%s'", val);
                a->tile_cols = (int)c;
                a->tile_rows = (int)r;
            }
        } else if (strcmp(opt, "--extent") == 0) {
            parse_list(opt, val, a->extent, 4);
            if (!(a->extent[1] > a->extent[0]) || !(a->extent[3] > a->extent[2]))
                usage_error("--extent needs X0 < X1 and Y0 < Y1, not '%s'", val);
            a->have_extent = 1;
        } else if (strcmp(opt, "--cmap") == 0) {
            if (strcmp(val, "color") == 0 || strcmp(val, "colour") == 0)
                a->cmap = DFQ_PLOT_CMAP_COLOR;
            else if (strcmp(val, "grey") == 0 || strcmp(val, "gray") == 0)
                a->cmap = DFQ_PLOT_CMAP_GREY;
            else
                usage_error("--cmap is 'color' or 'grey', not '%s'", val);
        } else if (strcmp(opt, "--label") == 0)
            a->bar_label = val;
        else if (strcmp(opt, "--image-width") == 0)
            a->image_width = parse_long(opt, val, 1, 4096);
        else if (strcmp(opt, "--cols") == 0)
            a->cols = parse_long(opt, val, 1, 1000);
        else if (strcmp(opt, "--scale") == 0)
            a->scale = parse_long(opt, val, 1, 64);
        else if (strcmp(opt, "--spacing") == 0)
            a->spacing = parse_long(opt, val, 0, 100);
        else if (strcmp(opt, "--max") == 0) {
            a->max = parse_number(opt, val);
            if (!(a->max > 0.0))
                usage_error("--max needs a positive number, not '%s'", val);
        } else
            usage_error("unknown option '%s'", opt);
    }
    if (!a->out) {
        snprintf(a->default_out, sizeof a->default_out, "%s.png", a->command);
        a->out = a->default_out;
    }
    if (a->ninputs == 0)
        usage_error("%s needs an input CSV file", a->command);
    int single = strcmp(a->command, "curve") != 0 && strcmp(a->command, "lines") != 0;
    if (single && a->ninputs > 1)
        usage_error("%s takes one input file, not %zu", a->command, a->ninputs);
    if (strcmp(a->command, "images") == 0 && a->image_width == 0)
        usage_error("images needs --image-width W");
}

/* ---- CSV --------------------------------------------------------------------------------- */

typedef struct table {
    const char *path;
    char **names; /* [ncols], or NULL without a header */
    double *v;    /* [nrows][ncols] */
    size_t ncols, nrows;
} table;

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r'))
        s[--n] = '\0';
    return s;
}

/* A cell's number: empty, "nan" or "NA" mean no data (NaN). Returns 0 if it is no number. */
static int cell_number(const char *s, double *v)
{
    if (*s == '\0' || strcmp(s, "NA") == 0) {
        *v = NAN;
        return 1;
    }
    char *end;
    *v = strtod(s, &end);
    return end != s && *end == '\0';
}

/* Splits line (modified in place) at commas into at most cap trimmed fields. */
static size_t split(char *line, char **fields, size_t cap)
{
    size_t n = 0;
    for (char *p = line;;) {
        char *comma = strchr(p, ',');
        if (comma)
            *comma = '\0';
        if (n < cap)
            fields[n] = trim(p);
        n++;
        if (!comma)
            return n;
        p = comma + 1;
    }
}

/* Reads a CSV file; the first line is a header when one of its cells is not a number. */
static void read_table(const char *path, table *t)
{
    memset(t, 0, sizeof *t);
    t->path = path;
    FILE *f = fopen(path, "r");
    if (!f)
        fail("cannot open %s: %s", path, strerror(errno));
    char *line = NULL;
    size_t cap = 0, len = 0, lineno = 0, vcap = 0;
    char **fields = NULL;
    size_t fcap = 0;
    int c;
    for (;;) {
        len = 0;
        while ((c = fgetc(f)) != EOF && c != '\n') {
            if (len + 2 > cap) {
                cap = cap ? 2 * cap : 256;
                line = xrealloc(line, cap);
            }
            line[len++] = (char)c;
        }
        if (c == EOF && len == 0)
            break;
        lineno++;
        if (!line)
            line = xrealloc(line, cap = 256);
        line[len] = '\0';
        char *s = trim(line);
        if (*s == '\0' || *s == '#')
            continue;
        size_t nf = 1;
        for (const char *p = s; *p; p++)
            nf += *p == ',';
        if (nf > fcap) {
            fcap = nf;
            fields = xrealloc(fields, fcap * sizeof *fields);
        }
        split(s, fields, fcap);
        if (t->ncols == 0) {
            t->ncols = nf;
            int header = 0;
            for (size_t k = 0; k < nf; k++) {
                double v;
                header |= !cell_number(fields[k], &v);
            }
            if (header) {
                t->names = xmalloc(nf * sizeof *t->names);
                for (size_t k = 0; k < nf; k++) {
                    t->names[k] = xmalloc(strlen(fields[k]) + 1);
                    strcpy(t->names[k], fields[k]);
                }
                continue;
            }
        }
        if (nf != t->ncols)
            fail("%s:%zu: %zu fields where the first line has %zu", path, lineno, nf, t->ncols);
        if ((t->nrows + 1) * t->ncols > vcap) {
            vcap = vcap ? 2 * vcap : 64 * t->ncols;
            t->v = xrealloc(t->v, vcap * sizeof *t->v);
        }
        for (size_t k = 0; k < nf; k++)
            if (!cell_number(fields[k], &t->v[t->nrows * t->ncols + k]))
                fail("%s:%zu: not a number: '%s'", path, lineno, fields[k]);
        t->nrows++;
    }
    int err = ferror(f);
    fclose(f);
    free(line);
    free(fields);
    if (err)
        fail("cannot read %s", path);
    if (t->nrows == 0)
        fail("%s has no data lines", path);
}

static void free_table(table *t)
{
    if (t->names)
        for (size_t k = 0; k < t->ncols; k++)
            free(t->names[k]);
    free(t->names);
    free(t->v);
}

/* The index of column `name`, or `fallback` when name is NULL. */
static size_t column(const table *t, const char *name, size_t fallback)
{
    if (!t->names)
        fail("%s needs a header line with the column names", t->path);
    if (!name) {
        if (fallback >= t->ncols)
            fail("%s has %zu column(s), not enough", t->path, t->ncols);
        return fallback;
    }
    for (size_t k = 0; k < t->ncols; k++)
        if (strcmp(t->names[k], name) == 0)
            return k;
    fail("%s has no column '%s'", t->path, name);
    return 0;
}

/* Column k of the table as a fresh array. */
static double *column_values(const table *t, size_t k)
{
    double *v = xmalloc(t->nrows * sizeof *v);
    for (size_t i = 0; i < t->nrows; i++)
        v[i] = t->v[i * t->ncols + k];
    return v;
}

static const char *base_name(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

/* ---- commands ---------------------------------------------------------------------------- */

static void fill_opts(const args *a, dfq_plot_opts *o, const char *xname, const char *yname)
{
    memset(o, 0, sizeof *o);
    o->width = a->width;
    o->height = a->height;
    o->title = a->title;
    o->xlabel = a->xlabel ? a->xlabel : xname;
    o->ylabel = a->ylabel ? a->ylabel : yname;
    o->xmin = a->xr[0];
    o->xmax = a->xr[1];
    o->ymin = a->yr[0];
    o->ymax = a->yr[1];
    o->vmin = a->vr[0];
    o->vmax = a->vr[1];
}

static void check(int rc, const args *a)
{
    if (rc == DFQ_ERR_IO)
        fail("cannot write %s", a->out);
    if (rc < 0)
        fail("%s: %s", a->out, dfq_strerror(rc));
}

static void cmd_curve(const args *a)
{
    table *t = xmalloc(a->ninputs * sizeof *t);
    dfq_plot_run *runs = xmalloc(a->ninputs * sizeof *runs);
    for (size_t r = 0; r < a->ninputs; r++) {
        read_table(a->inputs[r], &t[r]);
        runs[r].x = column_values(&t[r], column(&t[r], a->xcol, 0));
        runs[r].y = column_values(&t[r], column(&t[r], a->ycol, 1));
        runs[r].n = t[r].nrows;
    }
    dfq_plot_opts o;
    fill_opts(a, &o, t[0].names[column(&t[0], a->xcol, 0)], t[0].names[column(&t[0], a->ycol, 1)]);
    check(dfq_plot_learning_curve(a->out, runs, a->ninputs, a->ref, a->ref_label, &o), a);
    for (size_t r = 0; r < a->ninputs; r++) {
        free((void *)runs[r].x);
        free((void *)runs[r].y);
        free_table(&t[r]);
    }
    free(runs);
    free(t);
}

static void cmd_lines(const args *a)
{
    table *t = xmalloc(a->ninputs * sizeof *t);
    size_t ns = 0, scap = 0;
    dfq_plot_series *s = NULL;
    char **labels = NULL;
    const char *yname = NULL;
    for (size_t f = 0; f < a->ninputs; f++) {
        read_table(a->inputs[f], &t[f]);
        size_t xc = column(&t[f], a->xcol, 0);
        /* the y columns: the --y list, or every column but x */
        size_t ny = 0;
        size_t *yc = xmalloc(t[f].ncols * sizeof *yc);
        if (a->ycol) {
            char *list = xmalloc(strlen(a->ycol) + 1);
            strcpy(list, a->ycol);
            for (char *name = strtok(list, ","); name; name = strtok(NULL, ","))
                if (ny < t[f].ncols)
                    yc[ny++] = column(&t[f], trim(name), 0);
            free(list);
        } else {
            for (size_t k = 0; k < t[f].ncols; k++)
                if (k != xc)
                    yc[ny++] = k;
        }
        if (ny == 0)
            fail("%s has no y column", t[f].path);
        for (size_t j = 0; j < ny; j++) {
            if (ns == scap) {
                scap = scap ? 2 * scap : 8;
                s = xrealloc(s, scap * sizeof *s);
                labels = xrealloc(labels, scap * sizeof *labels);
            }
            const char *col = t[f].names[yc[j]];
            const char *file = base_name(t[f].path);
            size_t len = strlen(col) + strlen(file) + 4;
            labels[ns] = xmalloc(len);
            if (a->ninputs == 1)
                snprintf(labels[ns], len, "%s", col);
            else if (ny == 1)
                snprintf(labels[ns], len, "%s", file);
            else
                snprintf(labels[ns], len, "%s: %s", file, col);
            memset(&s[ns], 0, sizeof s[ns]);
            s[ns].x = column_values(&t[f], xc);
            s[ns].y = column_values(&t[f], yc[j]);
            s[ns].n = t[f].nrows;
            s[ns].label = labels[ns];
            s[ns].color = dfq_plot_palette(ns);
            s[ns].markers = a->markers;
            yname = ns == 0 ? col : yname && strcmp(yname, col) == 0 ? yname : NULL;
            ns++;
        }
        free(yc);
    }
    dfq_plot_opts o;
    fill_opts(a, &o, t[0].names[column(&t[0], a->xcol, 0)], yname);
    check(dfq_plot_lines(a->out, s, ns, NULL, 0, &o), a);
    for (size_t k = 0; k < ns; k++) {
        free((void *)s[k].x);
        free((void *)s[k].y);
        free(labels[k]);
    }
    for (size_t f = 0; f < a->ninputs; f++)
        free_table(&t[f]);
    free(s);
    free(labels);
    free(t);
}

static void cmd_scatter(const args *a)
{
    table t;
    read_table(a->inputs[0], &t);
    const char *xn = a->xcol ? a->xcol : "z1", *yn = a->ycol ? a->ycol : "z2";
    const char *cn = a->classcol ? a->classcol : "class";
    size_t xc = column(&t, xn, 0), yc = column(&t, yn, 0), cc = column(&t, cn, 0);
    int ncls = a->tile_cols * a->tile_rows;
    int *cls = xmalloc(t.nrows * sizeof *cls);
    for (size_t i = 0; i < t.nrows; i++) {
        double c = t.v[i * t.ncols + cc];
        cls[i] = isfinite(c) && c >= 0.0 && c < 1e6 ? (int)lround(c) : -1;
        if (ncls > 0 && cls[i] >= ncls) {
            int bad = cls[i];
            free(cls);
            fail("%s: class %d on data line %zu is outside the %dx%d tiling", t.path, bad, i + 1,
                 a->tile_cols, a->tile_rows);
        }
    }
    double *x = column_values(&t, xc), *y = column_values(&t, yc);
    dfq_plot_opts o;
    fill_opts(a, &o, t.names[xc], t.names[yc]);
    check(dfq_plot_scatter(a->out, x, y, cls, t.nrows, a->tile_cols, a->tile_rows, &o), a);
    free(x);
    free(y);
    free(cls);
    free_table(&t);
}

static void cmd_heatmap(const args *a)
{
    table t;
    read_table(a->inputs[0], &t);
    if (t.names)
        fail("%s: a heat map grid is numbers only, without a header line", t.path);
    double *v = xmalloc(t.nrows * t.ncols * sizeof *v);
    for (size_t r = 0; r < t.nrows; r++) {
        size_t src = a->top_first ? t.nrows - 1 - r : r;
        memcpy(v + r * t.ncols, t.v + src * t.ncols, t.ncols * sizeof *v);
    }
    dfq_plot_opts o;
    fill_opts(a, &o, NULL, NULL);
    check(dfq_plot_heatmap(a->out, v, t.nrows, t.ncols, a->have_extent ? a->extent : NULL, a->cmap,
                           a->bar_label, &o),
          a);
    free(v);
    free_table(&t);
}

static void cmd_images(const args *a)
{
    table t;
    read_table(a->inputs[0], &t);
    if (t.names)
        fail("%s: an image file is numbers only, without a header line", t.path);
    size_t w = (size_t)a->image_width;
    if (t.ncols % w != 0)
        fail("%s: lines of %zu values are not images %zu pixels wide", t.path, t.ncols, w);
    float *img = xmalloc(t.nrows * t.ncols * sizeof *img);
    for (size_t i = 0; i < t.nrows * t.ncols; i++)
        img[i] = (float)(t.v[i] / a->max);
    check(dfq_plot_image_grid(a->out, img, t.nrows, t.ncols / w, w, (size_t)a->cols, (int)a->scale,
                              (int)a->spacing, 255),
          a);
    free(img);
    free_table(&t);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-plot");
    /* static: the failure paths exit() from deep inside, and what they leave allocated stays
     * reachable from here (no leak report under LeakSanitizer) */
    static args a;
    parse_args(argc, argv, &a);
    if (strcmp(a.command, "curve") == 0)
        cmd_curve(&a);
    else if (strcmp(a.command, "lines") == 0)
        cmd_lines(&a);
    else if (strcmp(a.command, "scatter") == 0)
        cmd_scatter(&a);
    else if (strcmp(a.command, "heatmap") == 0)
        cmd_heatmap(&a);
    else
        cmd_images(&a);
    free(a.inputs);
    return 0;
}
