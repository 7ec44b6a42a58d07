/* dfq_cli.h: strict parsing of command-line numbers for the tools and daemons, and the
 * --version every program answers. */
#ifndef DFQ_CLI_H
#define DFQ_CLI_H

#include <signal.h>

/* Whole string is a decimal integer in [lo, hi]: 0 and *out; else -1. */
int dfq_cli_long(const char *text, long lo, long hi, long *out);
/* Whole string is a finite number in [lo, hi]: 0 and *out; else -1. */
int dfq_cli_double(const char *text, double lo, double hi, double *out);
/* "NAME: bad VALUE for --OPTION (try --help)" on stderr; returns 2, the exit code for bad usage. */
int dfq_cli_bad(const char *program, const char *option, const char *value);

/* If the first argument is --version: prints "PROGRAM VERSION" (e.g. "dfq-trainer 0.2.0") on
 * stdout and exits with status 0. Every program calls it first thing in main(); a --version
 * later on the command line is dfq_opts_parse's, which knows the options that take a value
 * (`--title --version` is no request for the version) and stops at "--". */
void dfq_cli_version(int argc, char **argv, const char *program);
/* The line "PROGRAM VERSION" on stdout (what --version prints, wherever it is parsed). */
void dfq_cli_print_version(const char *program);

/* Makes SIGINT and SIGTERM set *flag to 1 instead of ending the process, so a long-running
 * tool can stop after its current step and still write its results. Returns 0 or -1. */
int dfq_cli_catch_interrupts(volatile sig_atomic_t *flag);

#endif
