/* dfq_options.h: command-line options as data. Each configuration structure has one table of
 * options (name, type, field offset, range, help); a program lists the tables it takes, each
 * with the structure it fills, and dfq_opts_parse does the rest with getopt_long: --opt VALUE,
 * --opt=VALUE, unique prefixes, -h/--help (rendered from the tables, the defaults read from the
 * structures as the library's *_default() left them), "--" ending the options,
 * --config FILE, which reads "name = value" lines at that point of the command line (later
 * options override it), and --check-options, which parses everything as a run would and then
 * ends the program (the launchers ask every daemon so before they start anything). A value
 * that starts with "--" as the next argument is refused as missing. dfq_opts_write_config writes the values back in that format, so a run
 * folder's config file reproduces the run. Used by every daemon and tool. */
#ifndef DFQ_OPTIONS_H
#define DFQ_OPTIONS_H

#include <stddef.h>
#include <stdio.h>

typedef enum dfq_opt_type {
    DFQ_OPT_FLAG,   /* int field, set to 1; takes no value on the command line */
    DFQ_OPT_UNFLAG, /* int field, set to 0 (--no-transfer, --always-replace) */
    DFQ_OPT_INT,    /* int in [lo, hi] */
    DFQ_OPT_LONG,   /* long in [lo, hi] */
    DFQ_OPT_SIZE,   /* size_t in [lo, hi] */
    DFQ_OPT_U64,    /* uint64_t in [lo, hi] */
    DFQ_OPT_DOUBLE, /* finite double in [lo, hi] */
    DFQ_OPT_FLOAT,  /* finite float in [lo, hi] */
    DFQ_OPT_STRING, /* const char * (points into argv or into the parser's own copies) */
    DFQ_OPT_TEXT,   /* char[size], copied; too long a value is refused */
    DFQ_OPT_CHOICE, /* int field, one of choices[] by name */
    DFQ_OPT_CUSTOM  /* parse(text, field) and format(field, buf, size) of the caller's */
} dfq_opt_type;

typedef struct dfq_opt_choice {
    const char *name;
    int value;
} dfq_opt_choice;

typedef struct dfq_opt {
    const char *name;    /* long name without "--" */
    dfq_opt_type type;
    size_t offset;       /* of the field in its group's structure */
    size_t size;         /* DFQ_OPT_TEXT: capacity of the char array, its NUL included */
    double lo, hi;       /* numeric range (inclusive) */
    const dfq_opt_choice *choices; /* DFQ_OPT_CHOICE: ended by {NULL, 0} */
    int (*parse)(const char *text, void *field);         /* DFQ_OPT_CUSTOM: 0 or -1 */
    int (*format)(const void *field, char *buf, size_t size); /* DFQ_OPT_CUSTOM */
    const char *metavar; /* "N", "SIGMA"; NULL for flags */
    const char *help;    /* may hold '\n' for more lines */
} dfq_opt;

/* Table entries: S is the structure type, F its field (nested fields as a.b work). */
#define DFQ_OPT_FLAG_ENTRY(S, F, NAME, HELP) \
    {NAME, DFQ_OPT_FLAG, offsetof(S, F), 0, 0, 0, NULL, NULL, NULL, NULL, HELP}
#define DFQ_OPT_UNFLAG_ENTRY(S, F, NAME, HELP) \
    {NAME, DFQ_OPT_UNFLAG, offsetof(S, F), 0, 0, 0, NULL, NULL, NULL, NULL, HELP}
#define DFQ_OPT_NUM_ENTRY(TYPE, S, F, NAME, LO, HI, METAVAR, HELP) \
    {NAME, TYPE, offsetof(S, F), 0, LO, HI, NULL, NULL, NULL, METAVAR, HELP}
#define DFQ_OPT_STRING_ENTRY(S, F, NAME, METAVAR, HELP) \
    {NAME, DFQ_OPT_STRING, offsetof(S, F), 0, 0, 0, NULL, NULL, NULL, METAVAR, HELP}
#define DFQ_OPT_TEXT_ENTRY(S, F, NAME, METAVAR, HELP) \
    {NAME, DFQ_OPT_TEXT, offsetof(S, F), sizeof(((S *)0)->F), 0, 0, NULL, NULL, NULL, METAVAR, HELP}
#define DFQ_OPT_CHOICE_ENTRY(S, F, NAME, CHOICES, METAVAR, HELP) \
    {NAME, DFQ_OPT_CHOICE, offsetof(S, F), 0, 0, 0, CHOICES, NULL, NULL, METAVAR, HELP}
#define DFQ_OPT_CUSTOM_ENTRY(S, F, NAME, PARSE, FORMAT, METAVAR, HELP) \
    {NAME, DFQ_OPT_CUSTOM, offsetof(S, F), 0, 0, 0, NULL, PARSE, FORMAT, METAVAR, HELP}

/* One table and the structure it fills. */
typedef struct dfq_opt_group {
    const char *title; /* heading in --help (NULL: "Options"); a group with the previous
                          group's title goes on under its heading (one list over structures) */
    const dfq_opt *opts;
    size_t count;
    void *base;
} dfq_opt_group;

#define DFQ_OPT_COUNT(TABLE) (sizeof(TABLE) / sizeof((TABLE)[0]))

typedef struct dfq_opts {
    const char *program;  /* "dfq-experiment": messages, and the [PROGRAM] config section */
    const char *usage;    /* "--out DIR [options]" (after the program's name) */
    const char *about;    /* a paragraph under the usage line; may be NULL */
    const char *epilog;   /* text after the options; may be NULL */
    const dfq_opt_group *groups;
    size_t ngroups;
    int operands;         /* 1: arguments that are not options are allowed (dfq_opts_parse
                             returns where they start); 0: refused */
    int no_config;        /* 1: no built-in --config option */
    int *checks_after;    /* not NULL: the program checks more after parsing (a topology, an
                             option that needs another); --check-options then sets *checks_after
                             to 1 and parsing returns DFQ_OPTS_OK, and the program makes those
                             checks and exits 0 before doing anything else */
    /* filled by dfq_opts_parse, released by dfq_opts_free */
    unsigned char *set;   /* per option (groups in order): 1 if given on the command line or
                             in a config file */
    char **owned;         /* values read from config files ([owned_cap], from dfq_grow) */
    size_t nowned, owned_cap;
} dfq_opts;

enum { DFQ_OPTS_OK = 0, DFQ_OPTS_HELP = 1, DFQ_OPTS_USAGE = 2, DFQ_OPTS_FAILURE = 3 };

/* Parses argv into the groups' structures. DFQ_OPTS_OK: *first_operand (may be NULL when
 * operands are refused) is the index of the first operand (argc if none; getopt_long moves
 * operands behind the options). DFQ_OPTS_HELP: the help or the version was printed on stdout
 * (-h, --help, --version or an abbreviation, where an option stands: not as a value, not
 * after "--"), or --check-options found every option good (unless checks_after); exit 0
 * without doing anything.
 * DFQ_OPTS_USAGE: a message naming the option and value was printed on stderr (exit 2).
 * DFQ_OPTS_FAILURE: out of memory, or a config file that could not be opened or read to its
 * end (a message naming it and the reason; exit 1). Call dfq_opts_free afterwards in every
 * case. */
int dfq_opts_parse(dfq_opts *p, int argc, char **argv, int *first_operand);
void dfq_opts_free(dfq_opts *p);

/* The exit status for a dfq_opts_parse result other than DFQ_OPTS_OK: 0 for help, 1 for a
 * failure, 2 for a usage error. */
int dfq_opts_exit_status(int result);

/* 1 if the option NAME was given (command line or config file), 0 if not or unknown. */
int dfq_opts_given(const dfq_opts *p, const char *name);
/* The name of the first option given (in the groups' order) that is not named in `allowed`
 * (NULL-terminated), or NULL: a command that takes only some of the options. */
const char *dfq_opts_given_besides(const dfq_opts *p, const char *const *allowed);

/* The help text (as -h prints it) on f, with the structures' current values as defaults. */
void dfq_opts_help(const dfq_opts *p, FILE *f);

/* Reads a config file: "name = value" per line ("#" at the start or after a blank begins a
 * comment; flags take yes/no); lines under "[NAME]" only if NAME is p->program. 0, or
 * DFQ_OPTS_USAGE with a message naming the file, line and reason on stderr (DFQ_OPTS_FAILURE
 * if the file cannot be opened, reading failed midway or memory ran out). */
int dfq_opts_read_config(dfq_opts *p, const char *path);

/* Writes every option of the groups as "name = value" lines (a header comment first;
 * options with an unset string value are written as comments). 0, or -1 on a write error. */
int dfq_opts_write_config(const dfq_opts *p, FILE *f);

/* The value of option `o` in the structure at `base` as text (as --help and the config file
 * show it): 0, or -1 if it does not fit in `size`. */
int dfq_opts_format(const dfq_opt *o, const void *base, char *buf, size_t size);

/* The current value of option `name` of p's groups as text (dfq_opts_format) into buf: 0, or
 * -1 if none of the groups has it or the value does not fit in `size`. */
int dfq_opts_value(const dfq_opts *p, const char *name, char *buf, size_t size);

#endif
