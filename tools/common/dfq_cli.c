/* dfq_cli.c: number parsing, the one-line usage error and --version of dfq_cli.h. */
#include "dfq_cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_version.h"

int dfq_cli_long(const char *text, long lo, long hi, long *out)
{
    if (!text || !*text)
        return -1;
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (errno || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int dfq_cli_double(const char *text, double lo, double hi, double *out)
{
    if (!text || !*text)
        return -1;
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (errno || *end || !isfinite(v) || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int dfq_cli_bad(const char *program, const char *option, const char *value)
{
    fprintf(stderr, "%s: bad value '%s' for %s (try --help)\n", program, value ? value : "", option);
    return 2;
}

void dfq_cli_print_version(const char *program)
{
    printf("%s %s\n", program, DFQ_VERSION);
}

void dfq_cli_version(int argc, char **argv, const char *program)
{
    if (argc >= 2 && !strcmp(argv[1], "--version")) {
        dfq_cli_print_version(program);
        exit(0);
    }
}

static volatile sig_atomic_t *interrupt_flag;

static void on_interrupt(int sig)
{
    (void)sig;
    if (interrupt_flag)
        *interrupt_flag = 1;
}

int dfq_cli_catch_interrupts(volatile sig_atomic_t *flag)
{
    interrupt_flag = flag;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    return sigaction(SIGINT, &sa, NULL) || sigaction(SIGTERM, &sa, NULL) ? -1 : 0;
}
