/* dfq_options.c: the option tables of dfq_options.h parsed with getopt_long, rendered as
 * --help, and read from and written to config files. Numbers go through dfq_cli's strict
 * parsers (the whole text, in range). */
#define _GNU_SOURCE
#include "dfq_options.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_cli.h"

#define HELP_COLUMN 26
#define CONFIG_LINE_MAX 4096
#define VALUE_MAX 1024

/* ---- the options of all groups, in order ---------------------------------------------- */

static size_t option_count(const dfq_opts *p)
{
    size_t n = 0;
    for (size_t g = 0; g < p->ngroups; g++)
        n += p->groups[g].count;
    return n;
}

/* The option with index `k` over all groups, and its group's structure. */
static const dfq_opt *option_at(const dfq_opts *p, size_t k, void **base)
{
    for (size_t g = 0; g < p->ngroups; g++) {
        if (k < p->groups[g].count) {
            if (base)
                *base = p->groups[g].base;
            return &p->groups[g].opts[k];
        }
        k -= p->groups[g].count;
    }
    return NULL;
}

static long option_index(const dfq_opts *p, const char *name)
{
    size_t n = option_count(p);
    for (size_t k = 0; k < n; k++)
        if (!strcmp(option_at(p, k, NULL)->name, name))
            return (long)k;
    return -1;
}

static int takes_value(const dfq_opt *o)
{
    return o->type != DFQ_OPT_FLAG && o->type != DFQ_OPT_UNFLAG;
}

/* ---- values --------------------------------------------------------------------------- */

static int parse_yes_no(const char *text, int *out)
{
    static const char *const yes[] = {"yes", "true", "1", "on"}, *const no[] = {"no", "false", "0", "off"};
    for (size_t i = 0; i < 4; i++) {
        if (!strcmp(text, yes[i]))
            return *out = 1, 0;
        if (!strcmp(text, no[i]))
            return *out = 0, 0;
    }
    return -1;
}

/* Stores `text` into the field of `o` at `base`: 0 or -1 (bad value). A flag's text is NULL
 * on the command line, yes/no in a config file. */
static int store_value(const dfq_opt *o, void *base, const char *text)
{
    void *field = (char *)base + o->offset;
    long l;
    double d;
    int yes = 1;
    switch (o->type) {
    case DFQ_OPT_FLAG:
    case DFQ_OPT_UNFLAG:
        if (text && parse_yes_no(text, &yes))
            return -1;
        *(int *)field = o->type == DFQ_OPT_FLAG ? yes : !yes;
        return 0;
    case DFQ_OPT_INT:
    case DFQ_OPT_LONG:
    case DFQ_OPT_SIZE:
    case DFQ_OPT_U64:
        if (dfq_cli_long(text, (long)o->lo, (long)o->hi, &l))
            return -1;
        if (o->type == DFQ_OPT_INT)
            *(int *)field = (int)l;
        else if (o->type == DFQ_OPT_LONG)
            *(long *)field = l;
        else if (o->type == DFQ_OPT_SIZE)
            *(size_t *)field = (size_t)l; /* lo >= 0 in the tables of size_t fields */
        else
            *(uint64_t *)field = (uint64_t)l;
        return 0;
    case DFQ_OPT_DOUBLE:
        return dfq_cli_double(text, o->lo, o->hi, (double *)field);
    case DFQ_OPT_FLOAT:
        if (dfq_cli_double(text, o->lo, o->hi, &d))
            return -1;
        *(float *)field = (float)d;
        return 0;
    case DFQ_OPT_STRING:
        *(const char **)field = text;
        return 0;
    case DFQ_OPT_TEXT:
        if (strlen(text) >= o->size)
            return -1;
        memcpy(field, text, strlen(text) + 1);
        return 0;
    case DFQ_OPT_CHOICE:
        for (const dfq_opt_choice *c = o->choices; c && c->name; c++)
            if (!strcmp(c->name, text))
                return *(int *)field = c->value, 0;
        return -1;
    case DFQ_OPT_CUSTOM:
        return o->parse(text, field);
    }
    return -1;
}

int dfq_opts_format(const dfq_opt *o, const void *base, char *buf, size_t size)
{
    const void *field = (const char *)base + o->offset;
    int n = -1;
    switch (o->type) {
    case DFQ_OPT_FLAG:
        n = snprintf(buf, size, "%s", *(const int *)field ? "yes" : "no");
        break;
    case DFQ_OPT_UNFLAG:
        n = snprintf(buf, size, "%s", *(const int *)field ? "no" : "yes");
        break;
    case DFQ_OPT_INT:
        n = snprintf(buf, size, "%d", *(const int *)field);
        break;
    case DFQ_OPT_LONG:
        n = snprintf(buf, size, "%ld", *(const long *)field);
        break;
    case DFQ_OPT_SIZE:
        n = snprintf(buf, size, "%zu", *(const size_t *)field);
        break;
    case DFQ_OPT_U64:
        n = snprintf(buf, size, "%" PRIu64, *(const uint64_t *)field);
        break;
    case DFQ_OPT_DOUBLE:
        n = snprintf(buf, size, "%.17g", *(const double *)field);
        break;
    case DFQ_OPT_FLOAT:
        n = snprintf(buf, size, "%.9g", (double)*(const float *)field);
        break;
    case DFQ_OPT_STRING:
        n = snprintf(buf, size, "%s", *(const char *const *)field ? *(const char *const *)field : "");
        break;
    case DFQ_OPT_TEXT:
        n = snprintf(buf, size, "%s", (const char *)field);
        break;
    case DFQ_OPT_CHOICE:
        for (const dfq_opt_choice *c = o->choices; c && c->name; c++)
            if (c->value == *(const int *)field)
                n = snprintf(buf, size, "%s", c->name);
        if (n < 0)
            n = snprintf(buf, size, "%d", *(const int *)field);
        break;
    case DFQ_OPT_CUSTOM:
        return o->format(field, buf, size);
    }
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

/* A short form of a double for --help ("0.001", not "0.0010000000000000000208"). */
static void format_for_help(const dfq_opt *o, const void *base, char *buf, size_t size)
{
    const void *field = (const char *)base + o->offset;
    int known = o->type != DFQ_OPT_CHOICE;
    for (const dfq_opt_choice *c = o->choices; !known && c && c->name; c++)
        known = c->value == *(const int *)field;
    if (!known) /* a choice that starts as none of its names: no default shown */
        snprintf(buf, size, "%s", "");
    else if (o->type == DFQ_OPT_DOUBLE)
        snprintf(buf, size, "%g", *(const double *)field);
    else if (o->type == DFQ_OPT_FLOAT)
        snprintf(buf, size, "%g", (double)*(const float *)field);
    else if (dfq_opts_format(o, base, buf, size))
        snprintf(buf, size, "...");
}

static int bad_value(const dfq_opts *p, const dfq_opt *o, const char *text)
{
    char name[256];
    snprintf(name, sizeof name, "--%s", o->name);
    return dfq_cli_bad(p->program, name, text ? text : "");
}

/* ---- config files ----------------------------------------------------------------------- */

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\n' || s[n - 1] == '\r'))
        s[--n] = 0;
    return s;
}

/* Ends the line at its comment: a '#' that starts it or follows a blank (a value such as
 * "run#3", which dfq_opts_write_config writes as it is, keeps its '#'). */
static void cut_comment(char *line)
{
    for (char *h = strchr(line, '#'); h; h = strchr(h + 1, '#'))
        if (h == line || h[-1] == ' ' || h[-1] == '\t') {
            *h = 0;
            return;
        }
}

static int config_error(const dfq_opts *p, const char *path, long line, const char *what)
{
    fprintf(stderr, "%s: %s:%ld: %s\n", p->program, path, line, what);
    return DFQ_OPTS_USAGE;
}

/* Keeps a copy of a config file's value for DFQ_OPT_STRING fields. */
static const char *own(dfq_opts *p, const char *text)
{
    if (dfq_grow((void **)&p->owned, &p->owned_cap, p->nowned + 1, 8, sizeof *p->owned))
        return NULL;
    char *copy = strdup(text);
    if (copy)
        p->owned[p->nowned++] = copy;
    return copy;
}

/* One "name = value" line of a config file, split (value NULL: no '='). */
static int config_line(dfq_opts *p, const char *path, long line, const char *name, const char *value)
{
    long k = option_index(p, name);
    if (k < 0) {
        char msg[320];
        snprintf(msg, sizeof msg, "unknown option '%s'", name);
        return config_error(p, path, line, msg);
    }
    void *base = NULL;
    const dfq_opt *o = option_at(p, (size_t)k, &base);
    if (!value && takes_value(o))
        return config_error(p, path, line, "expected 'name = value'");
    if (o->type == DFQ_OPT_STRING && !(value = own(p, value))) {
        config_error(p, path, line, "out of memory");
        return DFQ_OPTS_FAILURE;
    }
    if (store_value(o, base, value)) {
        char msg[1400];
        snprintf(msg, sizeof msg, "bad value '%s' for %s", value ? value : "", name);
        return config_error(p, path, line, msg);
    }
    p->set[k] = 1;
    return 0;
}

/* A quoted value at q (q[0] is '"'): unescaped in place (\" and \\), then only blanks or a
 * comment may follow. The value, or NULL if the quote is not closed or text follows it. */
static char *unquote(char *q)
{
    char *out = q, *in = q + 1;
    for (; *in && *in != '"'; in++) {
        if (*in == '\\' && (in[1] == '"' || in[1] == '\\'))
            in++;
        *out++ = *in;
    }
    if (*in != '"')
        return NULL;
    char *rest = trim(in + 1);
    if (*rest && *rest != '#')
        return NULL;
    *out = 0;
    return q;
}

/* Splits a config file's line at its '=' into *name and *value (NULL: no '='): a value in
 * double quotes is taken as written (dfq_opts_write_config quotes a value that a bare one
 * would lose: edge blanks, a comment sign after a blank, a leading quote), a bare value ends
 * at a comment and loses its edge blanks. 0, or -1 for a malformed quoted value. */
static int config_split(char *text, char **name, char **value)
{
    char *eq = strchr(text, '=');
    char *q = eq ? eq + 1 + strspn(eq + 1, " \t") : NULL;
    *value = NULL;
    if (q && *q == '"') {
        *eq = 0;
        *name = trim(text);
        *value = unquote(q);
        return *value ? 0 : -1;
    }
    cut_comment(text);
    if ((eq = strchr(text, '='))) {
        *eq = 0;
        *value = trim(eq + 1);
    }
    *name = trim(text);
    return 0;
}

int dfq_opts_read_config(dfq_opts *p, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) { /* a failure, not a usage error: the file named is missing or unreadable */
        fprintf(stderr, "%s: cannot read config file %s: %s\n", p->program, path, strerror(errno));
        return DFQ_OPTS_FAILURE;
    }
    char buf[CONFIG_LINE_MAX];
    long line = 0;
    int ours = 1, rc = 0;
    while (!rc && fgets(buf, sizeof buf, f)) {
        line++;
        if (!strchr(buf, '\n') && !feof(f)) {
            rc = config_error(p, path, line, "line too long");
            break;
        }
        char *text = trim(buf);
        if (text[0] == '#' || text[0] == '[')
            cut_comment(text);
        text = trim(text);
        size_t n = strlen(text);
        if (!n)
            continue;
        if (text[0] == '[') {
            if (text[n - 1] != ']')
                rc = config_error(p, path, line, "expected '[PROGRAM]'");
            text[n - 1] = 0;
            ours = !strcmp(trim(text + 1), p->program);
            continue;
        }
        char *name, *value;
        if (ours && config_split(text, &name, &value))
            rc = config_error(p, path, line, "a quoted value must end with '\"' and nothing after it");
        else if (ours)
            rc = config_line(p, path, line, name, value);
    }
    if (!rc && ferror(f)) {
        fprintf(stderr, "%s: cannot read config file %s: %s\n", p->program, path, strerror(errno));
        rc = DFQ_OPTS_FAILURE;
    }
    fclose(f);
    return rc;
}

/* 1 if a bare value would not read back as written: edge blanks, empty, a leading quote or
 * comment sign, a comment sign after a blank. */
static int needs_quotes(const char *v)
{
    size_t n = strlen(v);
    if (n == 0)
        return 0; /* an empty value reads back empty */
    if (v[0] == ' ' || v[0] == '\t' || v[0] == '"' || v[0] == '#' || v[n - 1] == ' ' || v[n - 1] == '\t' ||
        v[n - 1] == '\r')
        return 1;
    for (const char *h = strchr(v, '#'); h; h = strchr(h + 1, '#'))
        if (h[-1] == ' ' || h[-1] == '\t')
            return 1;
    return 0;
}

static void write_quoted(FILE *f, const char *name, const char *v)
{
    fprintf(f, "%s = \"", name);
    for (; *v; v++) {
        if (*v == '"' || *v == '\\')
            fputc('\\', f);
        fputc(*v, f);
    }
    fputs("\"\n", f);
}

int dfq_opts_write_config(const dfq_opts *p, FILE *f)
{
    char value[VALUE_MAX];
    fprintf(f, "# %s options: read back with --config FILE\n", p->program);
    size_t n = option_count(p);
    for (size_t k = 0; k < n; k++) {
        void *base;
        const dfq_opt *o = option_at(p, k, &base);
        if (o->type == DFQ_OPT_STRING && !*(const char **)((char *)base + o->offset)) {
            fprintf(f, "# %s =\n", o->name);
            continue;
        }
        if (dfq_opts_format(o, base, value, sizeof value) || strchr(value, '\n'))
            return -1; /* (a line break cannot be written into a line) */
        if (needs_quotes(value))
            write_quoted(f, o->name, value);
        else
            fprintf(f, "%s = %s\n", o->name, value);
    }
    return ferror(f) ? -1 : 0;
}

/* ---- help --------------------------------------------------------------------------------- */

static void help_option(const dfq_opt *o, const void *base, FILE *f)
{
    char head[256], value[VALUE_MAX];
    int n = snprintf(head, sizeof head, "  --%s%s%s", o->name, o->metavar ? " " : "",
                     o->metavar ? o->metavar : "");
    fputs(head, f);
    int column = n;
    if (column >= HELP_COLUMN - 1) {
        fputc('\n', f);
        column = 0;
    }
    fprintf(f, "%*s", HELP_COLUMN - column, "");
    for (const char *h = o->help ? o->help : ""; *h; h++) {
        fputc(*h, f);
        if (*h == '\n')
            fprintf(f, "%*s", HELP_COLUMN, "");
    }
    if (takes_value(o)) {
        format_for_help(o, base, value, sizeof value);
        if (value[0])
            fprintf(f, " [%s]", value);
    }
    fputc('\n', f);
}

/* 1 if group b has a's title (both NULL, or the same text): b's options go on under a's heading. */
static int continues(const dfq_opt_group *a, const dfq_opt_group *b)
{
    return a->title == b->title || (a->title && b->title && !strcmp(a->title, b->title));
}

void dfq_opts_help(const dfq_opts *p, FILE *f)
{
    fprintf(f, "usage: %s %s\n", p->program, p->usage ? p->usage : "[options]");
    if (p->about)
        fprintf(f, "%s\n", p->about);
    for (size_t g = 0; g < p->ngroups; g++) {
        const dfq_opt_group *grp = &p->groups[g];
        if (!g || !continues(&p->groups[g - 1], grp))
            fprintf(f, "\n%s%s", grp->title ? grp->title : "Options", " (defaults in brackets):\n");
        for (size_t i = 0; i < grp->count; i++)
            help_option(&grp->opts[i], grp->base, f);
    }
    fprintf(f, "\n");
    if (!p->no_config)
        fprintf(f, "  --config FILE%*sread options from FILE (name = value lines) at this point\n",
                HELP_COLUMN - 15, "");
    fprintf(f, "  --check-options%*sparse the options (and --config files) as a run would, then\n"
               "%*sexit: 0 if they hold, 2 with the message if not; nothing else is done\n",
            HELP_COLUMN - 17, "", HELP_COLUMN, "");
    fprintf(f, "  -h, --help%*sthis text\n  --version%*sthe program's version\n",
            HELP_COLUMN - 12, "", HELP_COLUMN - 11, "");
    if (p->epilog)
        fprintf(f, "\n%s\n", p->epilog);
}

/* ---- the command line --------------------------------------------------------------------- */

enum { ID_HELP = 'h', ID_CONFIG = 0x10000, ID_VERSION, ID_CHECK, ID_FIRST };

/* getopt_long's short options: with operands refused, the first one ends the options. */
static const char *short_options(const dfq_opts *p)
{
    return p->operands ? "h" : "+h";
}

static struct option *long_options(const dfq_opts *p, size_t n)
{
    struct option *lo = calloc(n + 5, sizeof *lo);
    if (!lo)
        return NULL;
    for (size_t k = 0; k < n; k++) {
        const dfq_opt *o = option_at(p, k, NULL);
        lo[k] = (struct option){o->name, takes_value(o) ? required_argument : no_argument, NULL,
                                ID_FIRST + (int)k};
    }
    lo[n] = (struct option){"help", no_argument, NULL, ID_HELP};
    lo[n + 1] = (struct option){"version", no_argument, NULL, ID_VERSION};
    lo[n + 2] = (struct option){"check-options", no_argument, NULL, ID_CHECK};
    if (!p->no_config)
        lo[n + 3] = (struct option){"config", required_argument, NULL, ID_CONFIG};
    return lo;
}

/* ID_HELP or ID_VERSION if the command line asks for it (or an abbreviation) where an option
 * stands, not as an option's value nor after "--"; else 0. A first getopt_long pass that
 * stores nothing, so that the help shows the defaults and a bad value does not hide it. */
static int asked_for_help(const dfq_opts *p, int argc, char **argv, const struct option *lo)
{
    int id, where;
    optind = 0; /* 0, not 1: glibc and musl then reset all their state (a second parse) */
    opterr = 0;
    while ((id = getopt_long(argc, argv, short_options(p), lo, &where)) != -1)
        if (id == ID_HELP || id == ID_VERSION)
            return id;
    return 0;
}

/* The option getopt_long just returned as `id`, if it took the next argument for its value
 * and that starts with "--": its value is missing and the next option was taken for it (a
 * value such as "-" or "-5" is taken, "--opt=--x" too, written so on purpose). Its name
 * without "--", or NULL. */
static const char *took_an_option(const dfq_opts *p, int id, char **argv)
{
    const dfq_opt *o = id >= ID_FIRST ? option_at(p, (size_t)(id - ID_FIRST), NULL) : NULL;
    const char *name = id == ID_CONFIG ? "config" : o && takes_value(o) ? o->name : NULL;
    return name && optarg == argv[optind - 1] && !strncmp(optarg, "--", 2) ? name : NULL;
}

/* getopt_long's '?': an unknown or ambiguous option, a missing value or a flag given one. */
static void report_bad_option(const dfq_opts *p, const char *arg)
{
    if (optopt > 0 && optopt < 256)
        fprintf(stderr, "%s: unknown option -%c (try --help)\n", p->program, optopt);
    else if (optopt >= ID_CONFIG && strchr(arg, '='))
        fprintf(stderr, "%s: %s takes no value (try --help)\n", p->program, arg);
    else if (optopt >= ID_CONFIG)
        fprintf(stderr, "%s: %s needs a value (try --help)\n", p->program, arg);
    else
        fprintf(stderr, "%s: unknown or ambiguous option %s (try --help)\n", p->program, arg);
}

int dfq_opts_parse(dfq_opts *p, int argc, char **argv, int *first_operand)
{
    size_t n = option_count(p);
    p->set = calloc(n + 1, 1);
    struct option *lo = long_options(p, n);
    if (!p->set || !lo) {
        free(lo);
        fprintf(stderr, "%s: out of memory\n", p->program);
        return DFQ_OPTS_FAILURE;
    }
    int rc = DFQ_OPTS_OK, id, where, check_only = 0;
    const char *missing;
    int asked = asked_for_help(p, argc, argv, lo); /* before any value changes the defaults */
    if (asked == ID_HELP)
        dfq_opts_help(p, stdout);
    else if (asked == ID_VERSION)
        dfq_cli_print_version(p->program);
    if (asked) {
        free(lo);
        return DFQ_OPTS_HELP;
    }
    optind = 0;
    while (!rc && (id = getopt_long(argc, argv, short_options(p), lo, &where)) != -1) {
        if (id == '?' || id == ':') {
            report_bad_option(p, argv[optind - 1]);
            rc = DFQ_OPTS_USAGE;
        } else if ((missing = took_an_option(p, id, argv))) {
            fprintf(stderr, "%s: --%s needs a value (try --help)\n", p->program, missing);
            rc = DFQ_OPTS_USAGE;
        } else if (id == ID_CHECK) {
            check_only = 1;
        } else if (id == ID_CONFIG) {
            rc = dfq_opts_read_config(p, optarg);
        } else if (id >= ID_FIRST) {
            void *base;
            const dfq_opt *o = option_at(p, (size_t)(id - ID_FIRST), &base);
            if (store_value(o, base, takes_value(o) ? optarg : NULL))
                rc = bad_value(p, o, optarg);
            p->set[id - ID_FIRST] = 1;
        }
    }
    free(lo);
    if (!rc && optind < argc && !p->operands) {
        fprintf(stderr, "%s: unexpected argument '%s' (try --help)\n", p->program, argv[optind]);
        rc = DFQ_OPTS_USAGE;
    }
    if (!rc && check_only) { /* --check-options: the options hold; the program does nothing */
        if (p->checks_after)
            *p->checks_after = 1; /* after its own checks */
        else
            rc = DFQ_OPTS_HELP;
    }
    if (first_operand)
        *first_operand = optind;
    return rc;
}

void dfq_opts_free(dfq_opts *p)
{
    for (size_t i = 0; i < p->nowned; i++)
        free(p->owned[i]);
    dfq_free(p->owned);
    free(p->set);
    p->owned = NULL;
    p->set = NULL;
    p->nowned = p->owned_cap = 0;
}

int dfq_opts_exit_status(int result)
{
    return result == DFQ_OPTS_HELP ? 0 : result == DFQ_OPTS_FAILURE ? 1 : 2;
}

int dfq_opts_given(const dfq_opts *p, const char *name)
{
    long k = option_index(p, name);
    return k >= 0 && p->set && p->set[k];
}

const char *dfq_opts_given_besides(const dfq_opts *p, const char *const *allowed)
{
    size_t n = option_count(p);
    for (size_t k = 0; k < n; k++) {
        const char *name = option_at(p, k, NULL)->name;
        int ok = 0;
        for (const char *const *a = allowed; *a; a++)
            ok |= !strcmp(*a, name);
        if (!ok && p->set && p->set[k])
            return name;
    }
    return NULL;
}

int dfq_opts_value(const dfq_opts *p, const char *name, char *buf, size_t size)
{
    long k = option_index(p, name);
    void *base = NULL;
    const dfq_opt *o = k >= 0 ? option_at(p, (size_t)k, &base) : NULL;
    return o ? dfq_opts_format(o, base, buf, size) : -1;
}
