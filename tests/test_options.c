/* test_options.c: the option tables of tools/common/dfq_options (every type, ranges, the
 * getopt_long forms, --help rendered with the structures' defaults, config files written and
 * read back, sections, errors, the options given, values found by name in any group), the
 * DFQ loop's tables (tools/common/dfq_loop_options) against the configuration set field by
 * field, and the autoencoder's (tools/common/dfq_autoencoder_options): the bound on the
 * steps, the variant, the check. */
#include "dfq_check.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_autoencoder_options.h"
#include "dfq_loop_options.h"
#include "dfq_options.h"

typedef struct sample {
    int flag, unflag, count, choice;
    long big;
    size_t cells;
    uint64_t seed;
    double rate;
    float step;
    const char *out;
    char name[8];
} sample;

static const dfq_opt_choice colours[] = {{"red", 3}, {"green", 7}, {NULL, 0}};

#define S sample
static const dfq_opt sample_options[] = {
    DFQ_OPT_FLAG_ENTRY(S, flag, "flag", "a flag"),
    DFQ_OPT_UNFLAG_ENTRY(S, unflag, "no-unflag", "clears unflag"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, S, count, "count", 1, 10, "N", "an int"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, big, "big", -5, 100000, "N", "a long"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_SIZE, S, cells, "cells", 0, 4096, "N", "a size"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_U64, S, seed, "seed", 0, 2147483647.0, "S", "a seed"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, rate, "rate", 0, 1, "R", "a double"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_FLOAT, S, step, "step", 0, 10, "D", "a float"),
    DFQ_OPT_STRING_ENTRY(S, out, "out", "DIR", "a string"),
    DFQ_OPT_TEXT_ENTRY(S, name, "name", "NAME", "a short text"),
    DFQ_OPT_CHOICE_ENTRY(S, choice, "colour", colours, "red|green", "a choice"),
};
#undef S

static sample defaults(void)
{
    return (sample){.unflag = 1, .count = 2, .big = 7, .cells = 20, .seed = 1, .rate = 0.25,
                    .step = 0.5f, .name = "abc", .choice = 3};
}

/* Parses a NULL-ended argument list into *s; returns dfq_opts_parse's result. */
static int parse_into(sample *s, int operands, int *first, const char *const *args)
{
    char *argv[32];
    int argc = 0;
    argv[argc++] = "prog";
    for (; *args; args++)
        argv[argc++] = (char *)*args;
    argv[argc] = NULL;
    dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), s};
    dfq_opts p = {.program = "prog", .groups = &g, .ngroups = 1, .operands = operands};
    int rc = dfq_opts_parse(&p, argc, argv, first);
    dfq_opts_free(&p);
    return rc;
}

#define PARSE(s, ...) parse_into(s, 0, NULL, (const char *const[]){__VA_ARGS__, NULL})

START_TEST(every_type)
{
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--flag", "--no-unflag", "--count", "10", "--big=-5", "--cells",
                           "4096", "--seed", "2147483647", "--rate", "1e-3", "--step=2.5",
                           "--out", "/tmp/x", "--name", "1234567", "--colour", "green"),
                     DFQ_OPTS_OK);
    ck_assert_int_eq(s.flag, 1);
    ck_assert_int_eq(s.unflag, 0);
    ck_assert_int_eq(s.count, 10);
    ck_assert_int_eq(s.big, -5);
    ck_assert_uint_eq(s.cells, 4096);
    ck_assert(s.seed == 2147483647u);
    ck_assert(s.rate == 1e-3);
    ck_assert(s.step == 2.5f);
    ck_assert_str_eq(s.out, "/tmp/x");
    ck_assert_str_eq(s.name, "1234567");
    ck_assert_int_eq(s.choice, 7);
}
END_TEST

START_TEST(bad_values_refused)
{
    static const char *const bad[][2] = {
        {"--count", "0"},  {"--count", "11"},   {"--count", "3x"},   {"--big", "-6"},
        {"--cells", "-1"}, {"--rate", "nan"},   {"--rate", "1.5"},   {"--step", "inf"},
        {"--name", "12345678"}, {"--colour", "blue"}, {"--count", ""}, {"--seed", "2147483648"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        sample s = defaults();
        ck_assert_msg(PARSE(&s, bad[i][0], bad[i][1]) == DFQ_OPTS_USAGE, "%s %s", bad[i][0],
                      bad[i][1]);
    }
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--nope", "1"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--count"), DFQ_OPTS_USAGE);       /* value missing */
    ck_assert_int_eq(PARSE(&s, "--flag=yes"), DFQ_OPTS_USAGE);    /* flags take none */
    ck_assert_int_eq(PARSE(&s, "-x"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "stray"), DFQ_OPTS_USAGE);         /* no operands here */
    ck_assert_int_eq(dfq_opts_exit_status(DFQ_OPTS_USAGE), 2);
    ck_assert_int_eq(dfq_opts_exit_status(DFQ_OPTS_HELP), 0);
}
END_TEST

START_TEST(prefixes_operands_and_double_dash)
{
    sample s = defaults();
    int first = -1;
    ck_assert_int_eq(parse_into(&s, 1, &first,
                                (const char *const[]){"a", "--cou", "4", "b", "--", "--flag", NULL}),
                     DFQ_OPTS_OK);
    ck_assert_int_eq(s.count, 4);
    ck_assert_int_eq(s.flag, 0); /* after "--": an operand */
    ck_assert_int_eq(first, 4);  /* prog --cou 4 -- a b --flag, permuted */
}
END_TEST

/* The --help of p as a string into *buf (free it). */
static void help_of(const dfq_opts *p, char **buf)
{
    size_t len = 0;
    FILE *f = open_memstream(buf, &len);
    ck_assert_ptr_nonnull(f);
    dfq_opts_help(p, f);
    fclose(f);
}

static char *help_text(sample *s)
{
    dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), s};
    dfq_opts p = {.program = "prog", .usage = "--out DIR", .groups = &g, .ngroups = 1};
    char *buf = NULL;
    help_of(&p, &buf);
    return buf;
}

START_TEST(help_shows_the_structure_defaults)
{
    sample s = defaults();
    char *h = help_text(&s);
    ck_assert_ptr_nonnull(strstr(h, "usage: prog --out DIR\n"));
    ck_assert_ptr_nonnull(strstr(h, "  --count N               an int [2]\n"));
    ck_assert_ptr_nonnull(strstr(h, "--rate R                a double [0.25]"));
    ck_assert_ptr_nonnull(strstr(h, "--colour red|green      a choice [red]"));
    ck_assert_ptr_nonnull(strstr(h, "--flag                  a flag\n"));
    ck_assert_ptr_nonnull(strstr(h, "--config FILE"));
    free(h);
    s.count = 9; /* the defaults are whatever the structure holds */
    h = help_text(&s);
    ck_assert_ptr_nonnull(strstr(h, "an int [9]"));
    free(h);
    /* -h anywhere prints the help without changing anything */
    s = defaults();
    FILE *saved = stdout;
    stdout = fopen("/dev/null", "w");
    int rc = PARSE(&s, "--count", "5", "-h");
    fclose(stdout);
    stdout = saved;
    ck_assert_int_eq(rc, DFQ_OPTS_HELP);
}
END_TEST

static char *write_config(sample *s)
{
    dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), s};
    dfq_opts p = {.program = "prog", .groups = &g, .ngroups = 1};
    static char path[64];
    snprintf(path, sizeof path, "/tmp/test_options_%d.conf", (int)getpid());
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    ck_assert_int_eq(dfq_opts_write_config(&p, f), 0);
    fclose(f);
    return path;
}

START_TEST(config_round_trip)
{
    sample a = defaults();
    ck_assert_int_eq(PARSE(&a, "--flag", "--no-unflag", "--count", "3", "--big", "-2", "--cells",
                           "17", "--seed", "99", "--rate", "0.1", "--step", "0.3", "--out",
                           "dir with spaces", "--name", "x#y", "--colour", "green"),
                     DFQ_OPTS_OK);
    char *path = write_config(&a);
    sample b = defaults();
    ck_assert_int_eq(PARSE(&b, "--config", path), DFQ_OPTS_OK);
    ck_assert(a.flag == b.flag && a.unflag == b.unflag && a.count == b.count && a.big == b.big);
    ck_assert(a.cells == b.cells && a.seed == b.seed && a.choice == b.choice);
    ck_assert(a.rate == b.rate && a.step == b.step); /* exact: %.17g and %.9g */
    ck_assert_str_eq(b.name, "x#y"); /* '#' starts a comment only after a blank */
    /* later options override the file */
    sample c = defaults();
    ck_assert_int_eq(PARSE(&c, "--config", path, "--count", "8"), DFQ_OPTS_OK);
    ck_assert_int_eq(c.count, 8);
    unlink(path);
}
END_TEST

static const char *config_with(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/test_options_%d.conf", (int)getpid());
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    return path;
}

/* Values a bare "name = value" line would lose (edge blanks, " #", a leading quote, quotes and
 * backslashes inside) are written quoted and read back as they were; a quoted value that is
 * not closed, or is followed by text, is refused. */
START_TEST(config_values_that_need_quotes)
{
    static const char *const values[] = {" lead", "trail ", "a #b", "#x", "\"q\"", "b\\s\"", "\t", "x#y"};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++) {
        sample a = defaults();
        a.out = values[i];
        char *path = write_config(&a);
        sample b = defaults();
        char *argv[] = {"prog", "--config", path, NULL};
        dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), &b};
        dfq_opts p = {.program = "prog", .groups = &g, .ngroups = 1};
        ck_assert_int_eq(dfq_opts_parse(&p, 3, argv, NULL), DFQ_OPTS_OK);
        ck_assert_str_eq(b.out, values[i]); /* (owned by p until dfq_opts_free) */
        dfq_opts_free(&p);
        unlink(path);
    }
    static const char *const bad[] = {"out = \"open\n", "out = \"a\" b\n"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        sample s = defaults();
        ck_assert_msg(PARSE(&s, "--config", config_with(bad[i])) == DFQ_OPTS_USAGE, "%s", bad[i]);
    }
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--config", config_with("name = \"a b\" # comment\n")), DFQ_OPTS_OK);
    ck_assert_str_eq(s.name, "a b");
    unlink(config_with(""));
}
END_TEST


START_TEST(config_sections_and_errors)
{
    sample s = defaults();
    const char *path = config_with("# comment\ncount = 4  # trailing\nrate = 0.5\t#tab\n[other]\nunknown = 1\n"
                                   "[prog]\nflag = yes\nno-unflag = no\n");
    ck_assert_int_eq(PARSE(&s, "--config", path), DFQ_OPTS_OK);
    ck_assert_int_eq(s.count, 4);
    ck_assert(s.rate == 0.5);
    ck_assert_int_eq(s.flag, 1);
    ck_assert_int_eq(s.unflag, 1);
    static const char *const bad[] = {"unknown = 1\n", "count = 99\n", "count\n", "[prog\n",
                                      "flag = maybe\n"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        s = defaults();
        ck_assert_msg(PARSE(&s, "--config", config_with(bad[i])) == DFQ_OPTS_USAGE, "%s", bad[i]);
    }
    unlink(path);
    /* a file that is missing, or a directory that opens but cannot be read: a failure
     * (exit 1), not a usage error */
    ck_assert_int_eq(PARSE(&s, "--config", "/nonexistent/dir/x.conf"), DFQ_OPTS_FAILURE);
    ck_assert_int_eq(PARSE(&s, "--config", "/"), DFQ_OPTS_FAILURE);
    ck_assert_int_eq(dfq_opts_exit_status(DFQ_OPTS_FAILURE), 1);
}
END_TEST

/* getopt_long takes "--he" for --help and "--vers" for --version: answered, not ignored
 * (a run started by "dfq-experiment --hel" would be --help's side effect). */
START_TEST(abbreviated_help_and_version_answered)
{
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--count", "4", "--hel"), DFQ_OPTS_HELP);
    ck_assert_int_eq(PARSE(&s, "--vers"), DFQ_OPTS_HELP);
}
END_TEST

/* An option whose value is missing does not take the next option for it ("--out --count"
 * made a file named "--count"); values that start with one '-' are values. */
START_TEST(missing_value_not_taken_from_the_next_option)
{
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--out", "--count", "3"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--name", "--flag"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--config", "--flag"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--out", "--"), DFQ_OPTS_USAGE);
    s = defaults();
    ck_assert_int_eq(PARSE(&s, "--out", "-", "--big", "-5", "--name", "-x"), DFQ_OPTS_OK);
    ck_assert_str_eq(s.out, "-");
    ck_assert_int_eq(s.big, -5);
    ck_assert_str_eq(s.name, "-x");
    ck_assert_int_eq(PARSE(&s, "--out=--odd"), DFQ_OPTS_OK); /* written so on purpose */
    ck_assert_str_eq(s.out, "--odd");
}
END_TEST

/* -h, --help and --version are answered where an option stands: not as an option's value,
 * not after "--" (they are operands there). */
START_TEST(help_and_version_only_where_an_option_stands)
{
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--out", "--help"), DFQ_OPTS_USAGE);   /* a missing value */
    ck_assert_int_eq(PARSE(&s, "--out", "--version"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--out", "-h"), DFQ_OPTS_OK);          /* a value */
    ck_assert_str_eq(s.out, "-h");
    int first = -1;
    ck_assert_int_eq(parse_into(&s, 1, &first, (const char *const[]){"a", "--", "--help", "--version", NULL}),
                     DFQ_OPTS_OK);
    ck_assert_int_eq(first, 2);
    ck_assert_int_eq(PARSE(&s, "--", "--version"), DFQ_OPTS_USAGE); /* an operand, refused here */
}
END_TEST

/* --check-options parses everything as a run would (values, ranges, config files) and then
 * tells the program to do nothing (DFQ_OPTS_HELP: exit 0); a bad value is still refused. */
START_TEST(check_options_parses_and_stops)
{
    sample s = defaults();
    ck_assert_int_eq(PARSE(&s, "--count", "5", "--check-options"), DFQ_OPTS_HELP);
    ck_assert_int_eq(s.count, 5);
    ck_assert_int_eq(PARSE(&s, "--check-options", "--count", "11"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--check-options", "--config", config_with("count = 0\n")), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--check-options", "--config", "/nonexistent/x.conf"), DFQ_OPTS_FAILURE);
    ck_assert_int_eq(PARSE(&s, "--check-options", "stray"), DFQ_OPTS_USAGE);
    ck_assert_int_eq(PARSE(&s, "--check-options", "--config", config_with("count = 7\n")), DFQ_OPTS_HELP);
    ck_assert_int_eq(s.count, 7);
    unlink(config_with(""));
    char *h = help_text(&s);
    ck_assert_ptr_nonnull(strstr(h, "  --check-options"));
    free(h);
}
END_TEST

/* With checks_after the program makes its own checks: --check-options sets the flag and the
 * parse is OK; without --check-options the flag stays 0; --help still wins. */
START_TEST(check_options_left_to_the_program)
{
    sample s = defaults();
    dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), &s};
    int checks = 0;
    dfq_opts p = {.program = "prog", .groups = &g, .ngroups = 1, .checks_after = &checks};
    char *argv[] = {"prog", "--count", "5", "--check-options", NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, 4, argv, NULL), DFQ_OPTS_OK);
    ck_assert_int_eq(checks, 1);
    ck_assert_int_eq(s.count, 5);
    dfq_opts_free(&p);
    checks = 0;
    char *plain[] = {"prog", "--count", "6", NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, 3, plain, NULL), DFQ_OPTS_OK);
    ck_assert_int_eq(checks, 0);
    dfq_opts_free(&p);
    char *bad[] = {"prog", "--check-options", "--count", "11", NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, 4, bad, NULL), DFQ_OPTS_USAGE);
    ck_assert_int_eq(checks, 0);
    dfq_opts_free(&p);
}
END_TEST

START_TEST(given_options_are_known)
{
    sample s = defaults();
    dfq_opt_group g = {"Sample", sample_options, DFQ_OPT_COUNT(sample_options), &s};
    dfq_opts p = {.program = "prog", .groups = &g, .ngroups = 1};
    char *argv[] = {"prog", "--rate", "0.5", NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, 3, argv, NULL), DFQ_OPTS_OK);
    ck_assert_int_eq(dfq_opts_given(&p, "rate"), 1);
    ck_assert_int_eq(dfq_opts_given(&p, "count"), 0);
    ck_assert_int_eq(dfq_opts_given(&p, "nonexistent"), 0);
    const char *const rate_only[] = {"rate", NULL}, *const others[] = {"count", "seed", NULL};
    ck_assert_ptr_null(dfq_opts_given_besides(&p, rate_only));
    ck_assert_str_eq(dfq_opts_given_besides(&p, others), "rate");
    dfq_opts_free(&p);
}
END_TEST

START_TEST(values_are_found_by_name_in_any_group)
{
    sample a = defaults(), b = defaults();
    b.choice = 7;
    snprintf(b.name, sizeof b.name, "xyz");
    dfq_opt_group g[] = {{"A", sample_options, 4, &a}, {"B", sample_options + 4, DFQ_OPT_COUNT(sample_options) - 4, &b}};
    dfq_opts p = {.program = "prog", .groups = g, .ngroups = 2};
    char buf[16];
    ck_assert_int_eq(dfq_opts_value(&p, "big", buf, sizeof buf), 0); /* group A's */
    ck_assert_str_eq(buf, "7");
    ck_assert_int_eq(dfq_opts_value(&p, "colour", buf, sizeof buf), 0); /* group B's */
    ck_assert_str_eq(buf, "green");
    ck_assert_int_eq(dfq_opts_value(&p, "name", buf, sizeof buf), 0);
    ck_assert_str_eq(buf, "xyz");
    ck_assert_int_eq(dfq_opts_value(&p, "nonexistent", buf, sizeof buf), -1);
    ck_assert_int_eq(dfq_opts_value(&p, "name", buf, 3), -1); /* "xyz" does not fit */
}
END_TEST

/* The loop table sets the same fields as the tools did by hand. */
START_TEST(loop_table_matches_manual_configuration)
{
    dfq_loop_config got, want;
    dfq_loop_config_default(&got);
    dfq_loop_config_default(&want);
    dfq_opt_group g[DFQ_LOOP_OPTION_GROUPS];
    dfq_opts p = {.program = "prog", .groups = g, .ngroups = dfq_loop_options_groups(&got, g)};
    char *argv[] = {"prog", "--topology", "small", "--first-training", "60", "--pretrain-epochs",
                    "4", "--pretrain-epochs-local", "-1", "--finetune-epochs", "8",
                    "--finetune-delta-max", "0.0001", "--candidates", "3", "--warm-start",
                    "--always-replace", "--accept", "residual", "--holdout", "0.3", "--approximator", "kernel", "--grid", "500", "--centres",
                    "77", "--bandwidth", "0.035", "--gamma", "0.9", "--unhit", "zero", "--no-transfer", "--velocity", "--trial-episodes",
                    "12", "--trial-margin", "-2.5", NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, (int)(sizeof argv / sizeof argv[0]) - 1, argv, NULL),
                     DFQ_OPTS_OK);
    dfq_opts_free(&p);
    snprintf(want.topology, sizeof want.topology, "small");
    want.first_training = 60;
    want.autoencoder.pretrain_epochs = 4;
    want.autoencoder.pretrain_epochs_local = -1;
    want.autoencoder.finetune_epochs = 8;
    dfq_rprop_config_bound(&want.autoencoder.finetune_rprop, 0.0001f);
    want.candidates = 3;
    want.warm_start = 1;
    want.keep_better = 0;
    want.approximator = DFQ_APPROX_KERNEL;
    want.grid_cells = 500;
    want.irregular_centres = 77;
    want.fqi.gamma = 0.9;
    want.unhit = DFQ_UNHIT_ZERO;
    want.transfer = 0;
    want.velocity = 1;
    ck_assert_str_eq(got.topology, want.topology);
    ck_assert(got.first_training == want.first_training && got.candidates == want.candidates);
    ck_assert(got.autoencoder.pretrain_epochs == 4 && got.autoencoder.pretrain_epochs_local == -1);
    ck_assert(got.autoencoder.finetune_epochs == 8);
    ck_assert(got.autoencoder.finetune_rprop.delta_max == want.autoencoder.finetune_rprop.delta_max);
    ck_assert(got.autoencoder.finetune_rprop.delta0 == want.autoencoder.finetune_rprop.delta0);
    ck_assert(got.warm_start == 1 && got.keep_better == 0 && got.transfer == 0 && got.velocity == 1);
    ck_assert(got.approximator == DFQ_APPROX_KERNEL && got.unhit == DFQ_UNHIT_ZERO);
    ck_assert(got.kernel_bandwidth == 0.035 && want.kernel_bandwidth == 0.02);
    ck_assert(got.accept == DFQ_LOOP_ACCEPT_RESIDUAL && got.holdout == 0.3);
    ck_assert(got.trial_episodes == 12 && got.trial_margin == -2.5 && want.trial_episodes == 20);
    char *trial[] = {"prog", "--accept", "trial", NULL};
    p = (dfq_opts){.program = "prog", .groups = g, .ngroups = dfq_loop_options_groups(&got, g)};
    ck_assert_int_eq(dfq_opts_parse(&p, 3, trial, NULL), DFQ_OPTS_OK);
    dfq_opts_free(&p);
    ck_assert(got.accept == DFQ_LOOP_ACCEPT_TRIAL);
    ck_assert(got.refit_growth == 0.0); /* off unless asked for */
    char *refit[] = {"prog", "--refit-growth", "1.25", NULL};
    p = (dfq_opts){.program = "prog", .groups = g, .ngroups = dfq_loop_options_groups(&got, g)};
    ck_assert_int_eq(dfq_opts_parse(&p, 3, refit, NULL), DFQ_OPTS_OK);
    dfq_opts_free(&p);
    ck_assert(got.refit_growth == 1.25);
    ck_assert(got.grid_cells == 500 && got.irregular_centres == 77 && got.fqi.gamma == 0.9);
    ck_assert(got.autoencoder.finetune_rprop.delta0 == 0.0001f); /* bounded by delta_max */
}
END_TEST

/* The loop's three groups are one list under one heading in --help, the autoencoder's
 * options among them with their defaults. */
START_TEST(loop_groups_share_one_heading)
{
    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    dfq_opt_group g[DFQ_LOOP_OPTION_GROUPS];
    dfq_opts p = {.program = "prog", .groups = g, .ngroups = dfq_loop_options_groups(&cfg, g)};
    char *buf = NULL;
    help_of(&p, &buf);
    static const char once[] = "\nDFQ loop (defaults in brackets):\n";
    const char *heading = strstr(buf, once);
    ck_assert_ptr_nonnull(heading);
    ck_assert_ptr_null(strstr(heading + strlen(once), "(defaults in brackets)"));
    ck_assert_ptr_null(strstr(buf, "\nOptions (defaults"));
    const char *first = strstr(buf, "--first-training N"), *pre = strstr(buf, "--pretrain-epochs N"),
               *bound = strstr(buf, "--finetune-delta-max D"), *cand = strstr(buf, "--candidates N");
    ck_assert(first && pre && bound && cand && first < pre && pre < bound && bound < cand);
    ck_assert_ptr_nonnull(strstr(bound, "[0.001]\n"));
    ck_assert_ptr_null(dfq_loop_option("finetune-delta-max")); /* the autoencoder's, not the loop's */
    ck_assert_ptr_nonnull(dfq_loop_option("topology"));
    free(buf);
}
END_TEST

/* The autoencoder's options: --finetune-delta-max bounds the initial step given before it,
 * --rprop sets both phases, the stopping rules keep the default patience when only REL is
 * given, and an initial step above its bound is a usage error. */
START_TEST(autoencoder_options_bound_and_check)
{
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    dfq_opt_group g[2] = {dfq_autoencoder_options_group("Autoencoder", &cfg),
                          dfq_autoencoder_rprop_group("Autoencoder", &cfg)};
    dfq_opts p = {.program = "prog", .groups = g, .ngroups = 2};
    char *argv[] = {"prog", "--finetune-delta0", "0.01", "--finetune-delta-max", "0.002",
                    "--rprop", "rprop+", "--delta0", "0.5", "--pretrain-epochs-local", "7",
                    "--finetune-stop", "1e-3", "--finetune-patience", "20", "--pretrain-stop", "0.01",
                    NULL};
    ck_assert_int_eq(dfq_opts_parse(&p, (int)(sizeof argv / sizeof argv[0]) - 1, argv, NULL),
                     DFQ_OPTS_OK);
    dfq_opts_free(&p);
    ck_assert(cfg.finetune_rprop.delta_max == 0.002f && cfg.finetune_rprop.delta0 == 0.002f);
    ck_assert(cfg.rprop.variant == DFQ_RPROP_PLUS && cfg.finetune_rprop.variant == DFQ_RPROP_PLUS);
    ck_assert(cfg.rprop.delta0 == 0.5f && cfg.rprop.delta_max == 50.0f);
    ck_assert(cfg.pretrain_epochs_local == 7 && cfg.pretrain_epochs == 100);
    ck_assert(cfg.finetune_stop.rel == 1e-3 && cfg.finetune_stop.patience == 20 &&
              cfg.finetune_stop.min_epochs == 0);
    ck_assert(cfg.pretrain_stop.rel == 0.01 && cfg.pretrain_stop.patience == 10); /* default */
    FILE *saved = stderr;
    stderr = fopen("/dev/null", "w");
    ck_assert_int_eq(dfq_autoencoder_options_check("prog", &cfg), 0);
    cfg.finetune_rprop.delta0 = 0.003f; /* --finetune-delta0 after the bound */
    int fine = dfq_autoencoder_options_check("prog", &cfg);
    cfg.finetune_rprop.delta0 = 0.002f;
    cfg.rprop.delta0 = 60.0f;
    int pre = dfq_autoencoder_options_check("prog", &cfg);
    fclose(stderr);
    stderr = saved;
    ck_assert_int_eq(fine, 2);
    ck_assert_int_eq(pre, 2);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("options");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, every_type);
    tcase_add_test(tc, bad_values_refused);
    tcase_add_test(tc, prefixes_operands_and_double_dash);
    tcase_add_test(tc, help_shows_the_structure_defaults);
    tcase_add_test(tc, config_round_trip);
    tcase_add_test(tc, config_sections_and_errors);
    tcase_add_test(tc, config_values_that_need_quotes);
    tcase_add_test(tc, given_options_are_known);
    tcase_add_test(tc, values_are_found_by_name_in_any_group);
    tcase_add_test(tc, abbreviated_help_and_version_answered);
    tcase_add_test(tc, missing_value_not_taken_from_the_next_option);
    tcase_add_test(tc, help_and_version_only_where_an_option_stands);
    tcase_add_test(tc, check_options_parses_and_stops);
    tcase_add_test(tc, check_options_left_to_the_program);
    tcase_add_test(tc, loop_table_matches_manual_configuration);
    tcase_add_test(tc, loop_groups_share_one_heading);
    tcase_add_test(tc, autoencoder_options_bound_and_check);
    suite_add_tcase(s, tc);
    return s;
}
