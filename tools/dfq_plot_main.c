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

#include "dfq_alloc.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_options.h"
#include "dfq_plot.h"

static const char about_text[] =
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
    "'dfq-plot COMMAND --help' lists the options of one command.";

static const char examples_text[] =
    "examples:\n"
    "  dfq-plot curve --ref -5.1 --x episode --y eval_reward RUN*/curve.csv  (curve.png)\n"
    "  dfq-plot curve --out curve.png --title 'DFQ, 5 runs' --ref -5.1 run1.csv run2.csv\n"
    "  dfq-plot scatter --out features.png features.csv\n"
    "  dfq-plot heatmap --out value.png --extent 0,1,0,1 --label 'V(z)' value.csv";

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

/* dfq_grow of an array read from or made for `what` (a file name); out of memory exits. The
 * array is released with dfq_free. */
static void grow(void **array, size_t *cap, size_t needed, size_t first, size_t elem_size,
                 const char *what)
{
    int rc = dfq_grow(array, cap, needed, first, elem_size);
    if (rc < 0)
        fail("%s: %s", what, dfq_strerror(rc));
}

/* ---- arguments --------------------------------------------------------------------------- */

typedef struct args {
    const char *command, *out, *title, *xlabel, *ylabel;
    int size[2];                 /* width, height; 0: chosen per figure */
    double xr[2], yr[2], vr[2];  /* axis and colour ranges; 0,0: from the data */
    const char *xcol, *ycol, *classcol;
    double ref;
    const char *ref_label;
    int markers;
    int tiles[2];                /* columns, rows; 0,0: plain classes */
    double extent[4];            /* X0,X1,Y0,Y1; all 0: the grid's own */
    int top_first, cmap;
    const char *bar_label;
    long image_width, cols, scale, spacing;
    double max;
    char **inputs;
    size_t ninputs;
    char default_out[16]; /* COMMAND.png when --out is not given */
    dfq_opts opts;        /* holds the values read from --config files */
} args;

/* n comma-separated finite numbers of text into v[n]: 0 or -1. */
static int parse_numbers(const char *text, double *v, int n)
{
    const char *p = text;
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        v[i] = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v[i]) ||
            (i + 1 < n ? *end != ',' : *end != '\0'))
            return -1;
        p = end + 1;
    }
    return 0;
}

static int format_numbers(const double *v, int n, char *buf, size_t size)
{
    size_t used = 0;
    for (int i = 0; i < n; i++) {
        int k = snprintf(buf + used, size - used, "%s%g", i ? "," : "", v[i]);
        if (k < 0 || (size_t)k >= size - used)
            return -1;
        used += (size_t)k;
    }
    return 0;
}

/* --xrange, --yrange, --vrange: A,B with A < B into double[2] (as --extent's). */
static int parse_range(const char *text, void *field)
{
    double *r = field, v[2];
    if (parse_numbers(text, v, 2) || !(v[1] > v[0]))
        return -1;
    memcpy(r, v, sizeof v);
    return 0;
}

static int format_range(const void *field, char *buf, size_t size)
{
    const double *v = field;
    if (v[0] == 0.0 && v[1] == 0.0)
        return snprintf(buf, size, "from the data") < (int)size ? 0 : -1;
    return format_numbers(v, 2, buf, size);
}

/* --extent: X0,X1,Y0,Y1 with X0 < X1 and Y0 < Y1 into double[4]. */
static int parse_extent(const char *text, void *field)
{
    double *e = field, v[4];
    if (parse_numbers(text, v, 4) || !(v[1] > v[0]) || !(v[3] > v[2]))
        return -1;
    memcpy(e, v, sizeof v);
    return 0;
}

static int format_extent(const void *field, char *buf, size_t size)
{
    const double *e = field;
    if (!(e[1] > e[0]))
        return snprintf(buf, size, "0,cols,0,rows") < (int)size ? 0 : -1;
    return format_numbers(e, 4, buf, size);
}

/* AxB with lo <= A, B <= hi into int[2]: 0 or -1. */
static int parse_pair(const char *text, int *out, long lo, long hi)
{
    char *end;
    long a = strtol(text, &end, 10), b = 0;
    if (end != text && (*end == 'x' || *end == 'X')) {
        const char *q = end + 1;
        b = strtol(q, &end, 10);
        if (end == q)
            b = 0;
    }
    if (*end != '\0' || a < lo || b < lo || a > hi || b > hi)
        return -1;
    out[0] = (int)a;
    out[1] = (int)b;
    return 0;
}

static int format_pair(const int *v, const char *zero, char *buf, size_t size)
{
    int n = v[0] ? snprintf(buf, size, "%dx%d", v[0], v[1]) : snprintf(buf, size, "%s", zero);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

/* --size WxH, 100 to 8000 pixels each. */
static int parse_size(const char *text, void *field)
{
    return parse_pair(text, field, 100, 8000);
}

static int format_size(const void *field, char *buf, size_t size)
{
    return format_pair(field, "chosen per figure", buf, size);
}

/* --tiles CxR (1 to 64 each) or 0 (plain classes). */
static int parse_tiles(const char *text, void *field)
{
    int *t = field;
    if (!strcmp(text, "0")) {
        t[0] = t[1] = 0;
        return 0;
    }
    return parse_pair(text, t, 1, 64);
}

static int format_tiles(const void *field, char *buf, size_t size)
{
    return format_pair(field, "0", buf, size);
}

/* --help names a choice by its last entry: the aliases come first */
static const dfq_opt_choice cmaps[] = {{"colour", DFQ_PLOT_CMAP_COLOR}, {"color", DFQ_PLOT_CMAP_COLOR},
                                       {"gray", DFQ_PLOT_CMAP_GREY},    {"grey", DFQ_PLOT_CMAP_GREY},
                                       {NULL, 0}};

/* --ref V: a finite number; NaN (the default) draws no reference line. */
static int parse_ref(const char *text, void *field)
{
    return dfq_cli_double(text, -1e300, 1e300, field);
}

static int format_ref(const void *field, char *buf, size_t size)
{
    const double *v = field;
    int n = isnan(*v) ? snprintf(buf, size, "none") : snprintf(buf, size, "%g", *v);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

#define S args
static const dfq_opt common_table[] = {
    DFQ_OPT_STRING_ENTRY(S, out, "out", "FILE.png",
                         "the picture to write, and FILE.svg beside it (default:\n"
                         "COMMAND.png and COMMAND.svg in the current directory)"),
    DFQ_OPT_STRING_ENTRY(S, title, "title", "TEXT", "title above the plot"),
    DFQ_OPT_STRING_ENTRY(S, xlabel, "xlabel", "TEXT",
                         "x axis label (curve, lines, scatter: default the column name)"),
    DFQ_OPT_STRING_ENTRY(S, ylabel, "ylabel", "TEXT", "y axis label"),
    DFQ_OPT_CUSTOM_ENTRY(S, size, "size", parse_size, format_size, "WxH", "picture size in pixels"),
    DFQ_OPT_CUSTOM_ENTRY(S, xr, "xrange", parse_range, format_range, "A,B", "x axis range, A < B"),
    DFQ_OPT_CUSTOM_ENTRY(S, yr, "yrange", parse_range, format_range, "A,B", "y axis range, A < B"),
};
static const dfq_opt columns_table[] = {
    DFQ_OPT_STRING_ENTRY(S, xcol, "x", "NAME",
                         "x column (default: curve, lines: the first column;\nscatter: z1)"),
    DFQ_OPT_STRING_ENTRY(S, ycol, "y", "NAME",
                         "y column (default: curve: the second column; lines:\n"
                         "NAME[,NAME...], all other columns; scatter: z2)"),
};
static const dfq_opt curve_table[] = {
    DFQ_OPT_CUSTOM_ENTRY(S, ref, "ref", parse_ref, format_ref, "V",
                         "dashed reference line at y = V, e.g. --ref -5.1 (the optimum)"),
    DFQ_OPT_STRING_ENTRY(S, ref_label, "ref-label", "TEXT", "its legend entry (default: 'optimum V')"),
};
static const dfq_opt lines_table[] = {
    DFQ_OPT_FLAG_ENTRY(S, markers, "markers", "a dot at every point"),
};
static const dfq_opt scatter_table[] = {
    DFQ_OPT_STRING_ENTRY(S, classcol, "class", "NAME",
                         "class column (default: class); classes < 0 are left out"),
    DFQ_OPT_CUSTOM_ENTRY(S, tiles, "tiles", parse_tiles, format_tiles, "CxR",
                         "classes are tiles class = row*C + col of a C x R tiling, row 0\n"
                         "at the bottom (6x6: the maze); 0: plain classes"),
};
static const dfq_opt heatmap_table[] = {
    DFQ_OPT_CUSTOM_ENTRY(S, extent, "extent", parse_extent, format_extent, "X0,X1,Y0,Y1",
                         "the data rectangle of the grid"),
    DFQ_OPT_FLAG_ENTRY(S, top_first, "top-first",
                       "the first line of the grid is the top row (default: the bottom)"),
    DFQ_OPT_CHOICE_ENTRY(S, cmap, "cmap", cmaps, "color|grey",
                         "colour map (grey: brightness = value, as the paper)"),
    DFQ_OPT_CUSTOM_ENTRY(S, vr, "vrange", parse_range, format_range, "A,B", "colour scale range, A < B"),
    DFQ_OPT_STRING_ENTRY(S, bar_label, "label", "TEXT", "colour bar label"),
};
static const dfq_opt images_table[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, image_width, "image-width", 1, 4096, "W",
                      "pixels per image row (required); the height is the line\nlength / W"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, cols, "cols", 1, 1000, "N", "images per row of the grid"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, scale, "scale", 1, 64, "K", "magnification"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, spacing, "spacing", 0, 100, "S", "pixels between images"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, max, "max", 1e-300, 1e300, "M",
                      "intensity of white (255 for 8-bit values)"),
};
#undef S

#define GROUP(TITLE, TABLE) {TITLE, TABLE, DFQ_OPT_COUNT(TABLE), NULL}
static const struct command {
    const char *name;
    int columns; /* takes --x and --y */
    dfq_opt_group group;
} commands[] = {
    {"curve", 1, GROUP("curve", curve_table)},       {"lines", 1, GROUP("lines", lines_table)},
    {"scatter", 1, GROUP("scatter", scatter_table)}, {"heatmap", 0, GROUP("heatmap", heatmap_table)},
    {"images", 0, GROUP("images", images_table)},
};
#undef GROUP
enum { COMMANDS = sizeof commands / sizeof commands[0] };

/* The option groups of a command (NULL: all of them, for the overview's --help) into g[];
 * returns their number. */
static size_t command_groups(const struct command *c, args *a, dfq_opt_group *g)
{
    size_t n = 0;
    g[n++] = (dfq_opt_group){"every command", common_table, DFQ_OPT_COUNT(common_table), a};
    if (!c || c->columns)
        g[n++] = (dfq_opt_group){"curve, lines, scatter", columns_table,
                                 DFQ_OPT_COUNT(columns_table), a};
    for (size_t k = 0; k < COMMANDS; k++)
        if (!c || c == &commands[k]) {
            g[n] = commands[k].group;
            g[n++].base = a;
        }
    return n;
}

static void parse_args(int argc, char **argv, args *a)
{
    memset(a, 0, sizeof *a);
    a->ref = NAN;
    a->tiles[0] = a->tiles[1] = 6;
    a->cols = 10;
    a->scale = 4;
    a->spacing = 2;
    a->max = 1.0;
    const struct command *c = NULL;
    int shift = argc >= 2 && argv[1][0] != '-'; /* argv[1] is the command */
    if (shift) {
        for (size_t k = 0; k < COMMANDS; k++)
            if (!strcmp(argv[1], commands[k].name))
                c = &commands[k];
        if (!c)
            usage_error("unknown command '%s'", argv[1]);
        a->command = c->name;
    }
    static dfq_opt_group groups[2 + COMMANDS];
    static char usage[64];
    snprintf(usage, sizeof usage, "%s [--out FILE.png] [options] INPUT...", c ? c->name : "COMMAND");
    a->opts = (dfq_opts){.program = "dfq-plot",
                         .usage = usage,
                         .about = c ? NULL : about_text,
                         .epilog = examples_text,
                         .groups = groups,
                         .ngroups = command_groups(c, a, groups),
                         .operands = 1};
    int first = 0;
    int rc = dfq_opts_parse(&a->opts, argc - shift, argv + shift, &first);
    if (rc)
        exit(dfq_opts_exit_status(rc));
    if (!c)
        usage_error("no command given");
    a->inputs = argv + shift + first;
    a->ninputs = (size_t)(argc - shift - first);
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
    size_t cap = 0, len = 0, lineno = 0, rows_cap = 0; /* rows_cap: rows of t->v */
    char **fields = NULL;
    size_t fcap = 0;
    int c;
    for (;;) {
        len = 0;
        while ((c = fgetc(f)) != EOF && c != '\n') {
            if (len + 2 > cap)
                grow((void **)&line, &cap, len + 2, 256, 1, path);
            line[len++] = (char)c;
        }
        if (c == EOF && ferror(f)) /* (a folder opens, its first read fails: EISDIR) */
            fail("cannot read %s: %s", path, strerror(errno));
        if (c == EOF && len == 0)
            break;
        lineno++;
        grow((void **)&line, &cap, len + 1, 256, 1, path);
        line[len] = '\0';
        char *s = trim(line);
        if (*s == '\0' || *s == '#')
            continue;
        size_t nf = 1;
        for (const char *p = s; *p; p++)
            nf += *p == ',';
        grow((void **)&fields, &fcap, nf, 16, sizeof *fields, path);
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
        grow((void **)&t->v, &rows_cap, t->nrows + 1, 64, t->ncols * sizeof *t->v, path);
        for (size_t k = 0; k < nf; k++)
            if (!cell_number(fields[k], &t->v[t->nrows * t->ncols + k]))
                fail("%s:%zu: not a number: '%s'", path, lineno, fields[k]);
        t->nrows++;
    }
    fclose(f);
    dfq_free(line);
    dfq_free(fields);
    if (t->nrows == 0)
        fail("%s has no data lines", path);
}

static void free_table(table *t)
{
    if (t->names)
        for (size_t k = 0; k < t->ncols; k++)
            free(t->names[k]);
    free(t->names);
    dfq_free(t->v);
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
    o->width = a->size[0];
    o->height = a->size[1];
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

/* A plot's result: a write that failed names the file and the reason, which the plot
 * functions leave in errno (dfq_png, dfq_plot's file writer). */
static void check(int rc, const args *a)
{
    if (rc == DFQ_ERR_IO)
        fail("cannot write %s: %s", a->out, strerror(errno));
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
            const dfq_grow_array series[] = {{(void **)&s, sizeof *s}, {(void **)&labels, sizeof *labels}};
            int rc = dfq_grow_arrays(series, 2, &scap, ns + 1, 8);
            if (rc < 0)
                fail("%s: %s", t[f].path, dfq_strerror(rc));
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
    dfq_free(s);
    dfq_free(labels);
    free(t);
}

static void cmd_scatter(const args *a)
{
    table t;
    read_table(a->inputs[0], &t);
    const char *xn = a->xcol ? a->xcol : "z1", *yn = a->ycol ? a->ycol : "z2";
    const char *cn = a->classcol ? a->classcol : "class";
    size_t xc = column(&t, xn, 0), yc = column(&t, yn, 0), cc = column(&t, cn, 0);
    int ncls = a->tiles[0] * a->tiles[1];
    int *cls = xmalloc(t.nrows * sizeof *cls);
    for (size_t i = 0; i < t.nrows; i++) {
        double c = t.v[i * t.ncols + cc];
        cls[i] = isfinite(c) && c >= 0.0 && c < 1e6 ? (int)lround(c) : -1;
        if (ncls > 0 && cls[i] >= ncls) {
            int bad = cls[i];
            free(cls);
            fail("%s: class %d on data line %zu is outside the %dx%d tiling", t.path, bad, i + 1,
                 a->tiles[0], a->tiles[1]);
        }
    }
    double *x = column_values(&t, xc), *y = column_values(&t, yc);
    dfq_plot_opts o;
    fill_opts(a, &o, t.names[xc], t.names[yc]);
    check(dfq_plot_scatter(a->out, x, y, cls, t.nrows, a->tiles[0], a->tiles[1], &o), a);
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
    check(dfq_plot_heatmap(a->out, v, t.nrows, t.ncols, a->extent[1] > a->extent[0] ? a->extent : NULL, a->cmap,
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
    dfq_opts_free(&a.opts);
    return 0;
}
