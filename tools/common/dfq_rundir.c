/* dfq_rundir.c: new run folders, output checks and curve.csv's columns of the tools
 * (dfq_rundir.h). */
#include "dfq_rundir.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_alloc.h"

static int is_listed(const char *name, const char *const *names)
{
    for (; *names; names++)
        if (!strcmp(name, *names))
            return 1;
    return 0;
}

/* The first entries of an existing folder (only those named in own, when not NULL),
 * comma-separated, into buf; how many there are, or -1 (errno set) if the folder cannot be
 * listed: a folder not seen into is not an empty one. */
#define WRITE_PROBE ".write-check-" /* the probe of dfq_rundir_create, then 6 random characters */

static int folder_entries(const char *dir, const char *const *own, char *buf, size_t size)
{
    DIR *d = opendir(dir);
    int n = 0;
    buf[0] = '\0';
    if (!d)
        return -1;
    struct dirent *e;
    for (errno = 0; (e = readdir(d)) != NULL; errno = 0) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..") || (own && !is_listed(e->d_name, own)) ||
            !strncmp(e->d_name, WRITE_PROBE, strlen(WRITE_PROBE))) /* a probe a kill left behind */
            continue;
        size_t used = strlen(buf);
        if (n < 3)
            snprintf(buf + used, size - used, "%s%s", n ? ", " : "", e->d_name);
        else if (n == 3)
            snprintf(buf + used, size - used, ", ...");
        n++;
    }
    int err = errno;
    closedir(d);
    errno = err;
    return err ? -1 : n;
}

int dfq_rundir_check_writable(const char *program, const char *path)
{
    struct stat st;
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: cannot write %s: %s\n", program, path, strerror(EISDIR));
        return 1;
    }
    char probe[4096];
    if (snprintf(probe, sizeof probe, "%s.tmp", path) >= (int)sizeof probe) {
        fprintf(stderr, "%s: cannot write %s: %s\n", program, path, strerror(ENAMETOOLONG));
        return 1;
    }
    int existed = access(probe, F_OK) == 0;
    int fd = open(probe, O_WRONLY | O_CREAT, 0644);
    if (fd < 0) {
        fprintf(stderr, "%s: cannot write %s: %s\n", program, path, strerror(errno));
        return 1;
    }
    close(fd);
    if (!existed)
        unlink(probe);
    return 0;
}

int dfq_rundir_create(const char *program, const char *dir, const char *const *own)
{
    if (mkdir(dir, 0755) != 0) {
        int err = errno;
        struct stat st;
        if (err == EEXIST && stat(dir, &st) != 0)
            err = errno; /* e.g. a dangling symbolic link */
        else if (err == EEXIST && !S_ISDIR(st.st_mode))
            err = ENOTDIR; /* a file of that name: "File exists" would not say why */
        if (err != EEXIST) {
            fprintf(stderr, "%s: cannot create %s: %s\n", program, dir, strerror(err));
            return 1;
        }
        char entries[512];
        int n = folder_entries(dir, own, entries, sizeof entries);
        if (n < 0) {
            fprintf(stderr, "%s: cannot list %s: %s\n", program, dir, strerror(errno));
            return 1;
        }
        if (n > 0) {
            fprintf(stderr, "%s: %s already holds a run (%s): choose another folder or remove it\n",
                    program, dir, entries);
            return 2;
        }
    }
    char probe[4096];
    if (snprintf(probe, sizeof probe, "%s/" WRITE_PROBE "XXXXXX", dir) >= (int)sizeof probe)
        return dfq_rundir_fail(program, "cannot create", dir, DFQ_ERR_INVALID);
    int fd = mkstemp(probe); /* a name of its own: a probe a kill left behind blocks nothing */
    if (fd < 0) {
        fprintf(stderr, "%s: cannot write in %s: %s\n", program, dir, strerror(errno));
        return 1;
    }
    close(fd);
    unlink(probe);
    return 0;
}

int dfq_rundir_refuse_existing(const char *program, const char *path, const char *hint)
{
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size == 0)
        return 0;
    fprintf(stderr, "%s: %s exists already (%lld bytes): %s\n", program, path, (long long)st.st_size, hint);
    return 2;
}

int dfq_rundir_fail(const char *program, const char *what, const char *path, int rc)
{
    fprintf(stderr, "%s: %s %s: %s\n", program, what, path, dfq_strerror(rc));
    return 1;
}

const char *dfq_rundir_first_text(long episode, char *buf, size_t size)
{
    if (episode >= 1)
        snprintf(buf, size, "at episode %ld", episode);
    else
        snprintf(buf, size, "never reached");
    return buf;
}

void dfq_rundir_print_scores(FILE *f, const double *x, const double *y, size_t n, double threshold)
{
    if (!n) {
        fprintf(f, "episodes 0: no evaluation");
        return;
    }
    size_t best = 0, reached = n;
    for (size_t k = 0; k < n; k++) {
        if (y[k] > y[best])
            best = k;
        if (reached == n && y[k] >= threshold)
            reached = k;
    }
    char first[64];
    fprintf(f, "episodes %.0f", x[n - 1]);
    if (x[n - 1] != (double)n) /* not one evaluation per episode (--eval-every, a resumed curve) */
        fprintf(f, " (%zu evaluations)", n);
    fprintf(f, ", final evaluation %.2f, best %.2f (first at episode %.0f)", y[n - 1], y[best], x[best]);
    if (!isnan(threshold))
        fprintf(f, ", first >= %g %s", threshold,
                dfq_rundir_first_text(reached < n ? (long)x[reached] : -1, first, sizeof first));
}

void dfq_rundir_print_status(FILE *f, dfq_run_end end, size_t done, long wanted, const char *hint)
{
    static const char *const what[] = {"complete", "stopped at --stop-at", "INTERRUPTED",
                                       "FAILED", "INCOMPLETE (running, or killed)"};
    fprintf(f, "status: %s after episode %zu of %ld", what[end], done, wanted);
    if (end >= DFQ_RUN_INTERRUPTED)
        fprintf(f, ": the run is incomplete%s", hint ? hint : "");
    fprintf(f, "\n");
}

int dfq_rundir_mark_running(const char *program, const char *dir, long wanted)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.txt", dir);
    FILE *f = fopen(path, "w");
    if (f)
        dfq_rundir_print_status(f, DFQ_RUN_RUNNING, 0, wanted, NULL);
    if (!f || fclose(f) != 0)
        return dfq_rundir_fail(program, "cannot write", path, dfq_error_from_errno(errno));
    return 0;
}

void dfq_rundir_curve_row(char *buf, size_t size, long episode, const dfq_eval_result *ev,
                          const dfq_loop_report *rep)
{
    snprintf(buf, size, "%ld,%.4f,%d,%d,%d,%zu,%zu,%zu", episode, ev->mean_reward, ev->successes,
             ev->optimal, rep->generation, rep->observations, rep->transitions, rep->fqi.iterations);
}

int dfq_rundir_int_column(const char *row, int col, long *v)
{
    const char *p = row;
    for (int k = 1; k < col && p; k++)
        if ((p = strchr(p, ',')))
            p++;
    if (!p)
        return -1;
    char *end;
    errno = 0;
    *v = strtol(p, &end, 10);
    return errno || end == p || (*end != ',' && *end != '\n' && *end) ? -1 : 0;
}

/* Why row r (after a row of generation `before`, the first: 0) cannot be a run's, by the strict
 * rules of dfq_rundir_read_changes; NULL if it can. */
static const char *strict_refusal(const dfq_rundir_changes *c, const dfq_rundir_change *r, long before)
{
    if (r->episode != (long)c->n + 1)
        return "the episodes do not count 1, 2, 3, ...";
    if ((r->generation != before && r->generation != before + 1 && r->generation != before - 1) ||
        r->generation < 0)
        return "the generation changes by more than one";
    if (c->marked && ((r->generation == before + 1) != (r->candidate == 1) ||
                      (r->generation == before - 1) != (r->candidate == -2) || r->candidate < -2 ||
                      r->candidate > 2))
        return "the candidate column does not match the generation's change";
    return NULL;
}

/* The header line of a curve.csv: whether it names the candidate column into c->marked. 0
 * (lenient: also for an empty file), DFQ_ERR_MALFORMED (strict: none, or not a run's) or
 * DFQ_ERR_IO (either mode: a read error, errno set). */
static int read_curve_header(FILE *f, dfq_rundir_read_mode mode, dfq_rundir_changes *c)
{
    static const size_t columns = sizeof DFQ_RUNDIR_CURVE_COLUMNS - 1;
    char line[1024];
    int got = fgets(line, sizeof line, f) != NULL;
    if (!got && ferror(f))
        return DFQ_ERR_IO; /* errno says why */
    if (!got ||
        (mode == DFQ_RUNDIR_STRICT && strncmp(line, DFQ_RUNDIR_CURVE_COLUMNS, columns))) {
        if (mode == DFQ_RUNDIR_STRICT) {
            c->bad_line = 1;
            c->why = "its header is not " DFQ_RUNDIR_CURVE_COLUMNS "...";
            return DFQ_ERR_MALFORMED;
        }
        return 0;
    }
    if (mode == DFQ_RUNDIR_STRICT)
        c->marked = !strncmp(line + columns, DFQ_RUNDIR_CURVE_MARK_COLUMN, strlen(DFQ_RUNDIR_CURVE_MARK_COLUMN));
    else
        c->marked = strstr(line, DFQ_RUNDIR_CURVE_MARK_COLUMN) != NULL;
    c->refit = c->marked && strstr(line, DFQ_RUNDIR_CURVE_MARK_COLUMN DFQ_RUNDIR_CURVE_REFIT_COLUMN) != NULL;
    c->columns = 1;
    for (const char *p = line; (p = strchr(p, ',')) != NULL; p++)
        c->columns++;
    return 0;
}

/* 1 if the row `line` (its newline included) is `columns` numbers separated by commas. */
static int numbers_row(const char *line, size_t columns)
{
    const char *p = line;
    for (size_t k = 0; k < columns; k++) {
        char *end;
        strtod(p, &end);
        if (end == p || *end != (k + 1 < columns ? ',' : '\n'))
            return 0;
        p = end + 1;
    }
    return *p == '\0';
}

int dfq_rundir_read_changes(FILE *f, dfq_rundir_read_mode mode, dfq_rundir_changes *c)
{
    *c = (dfq_rundir_changes){0};
    int strict = mode == DFQ_RUNDIR_STRICT, rc = read_curve_header(f, mode, c);
    char line[1024];
    size_t cap = 0, lines = 1;
    long before = 0;
    c->whole = strict ? ftell(f) : 0;
    while (!rc && fgets(line, sizeof line, f)) {
        lines++;
        int ended = strchr(line, '\n') != NULL;
        if (strict && !ended && feof(f))
            break; /* the row a kill cut */
        dfq_rundir_change r = {0, 0, 0, 0};
        int missing = dfq_rundir_int_column(line, 1, &r.episode) || dfq_rundir_int_column(line, 5, &r.generation) ||
                      dfq_rundir_int_column(line, 7, &r.transitions) ||
                      (c->marked && dfq_rundir_int_column(line, 10, &r.candidate));
        if (missing && !strict)
            continue;
        c->why = missing                          ? "a row without its episode, generation, transitions or candidate"
                 : !strict                        ? NULL
                 : !ended                         ? "a row too long, or not text"
                 : !numbers_row(line, c->columns) ? "a row that is not a number for each column of the header"
                                                  : strict_refusal(c, &r, before);
        if (c->why) {
            c->bad_line = lines;
            rc = DFQ_ERR_MALFORMED;
        } else if (!(rc = dfq_grow((void **)&c->rows, &cap, c->n + 1, 256, sizeof *c->rows))) {
            c->rows[c->n++] = r;
            before = r.generation;
            c->whole = strict ? ftell(f) : 0;
        }
    }
    if (!rc && (ferror(f) || c->whole < 0))
        rc = DFQ_ERR_IO; /* errno says why */
    if (rc) {
        dfq_free(c->rows);
        c->rows = NULL;
        c->n = 0;
    }
    return rc;
}

int dfq_rundir_curve_candidate(const dfq_loop_report *rep)
{
    if (rep->trial == DFQ_LOOP_TRIAL_KEPT)
        return 2;
    if (rep->trial == DFQ_LOOP_TRIAL_REVERTED)
        return -2;
    return !rep->trained ? 0 : rep->kept_previous ? -1 : 1;
}

void dfq_rundir_print_trial(FILE *f, const char *prefix, const dfq_loop_report *rep)
{
    if (rep->trial == DFQ_LOOP_TRIAL_STARTED)
        fprintf(f, "%sgeneration %d on trial: the previous one's last %zu training episodes returned %.2f\n",
                prefix, rep->generation, rep->trial_n_before, rep->trial_before);
    else if (rep->trial != DFQ_LOOP_TRIAL_NONE)
        fprintf(f, "%s%s %d%s: the trial's %zu training episodes returned %.2f, the previous generation's "
                   "%zu before it %.2f\n",
                prefix, rep->trial == DFQ_LOOP_TRIAL_KEPT ? "generation" : "back to generation", rep->generation,
                rep->trial == DFQ_LOOP_TRIAL_KEPT ? " stays" : "", rep->trial_n_after, rep->trial_after,
                rep->trial_n_before, rep->trial_before);
}

int dfq_rundir_join(char *buf, size_t size, const char *dir, const char *name)
{
    int n = snprintf(buf, size, "%s/%s", dir, name);
    return n > 0 && (size_t)n < size ? 0 : -1;
}

int dfq_rundir_model_path(char *buf, size_t size, const char *dir, const char *kind, int generation,
                          int reverted)
{
    int n = reverted > 0 ? snprintf(buf, size, "%s/models/%s-gen%d-reverted%d.dfq", dir, kind, generation, reverted)
                         : snprintf(buf, size, "%s/models/%s-gen%d.dfq", dir, kind, generation);
    return n > 0 && (size_t)n < size ? 0 : -1;
}

int dfq_rundir_save_generation(const char *program, const char *dir, const dfq_loop *loop,
                               int generation)
{
    char path[4096];
    dfq_rundir_model_path(path, sizeof path, dir, "autoencoder", generation, 0);
    int rc = dfq_model_save_net(dfq_loop_autoencoder(loop), path);
    if (rc)
        return dfq_rundir_fail(program, "cannot write", path, rc);
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_rundir_model_path(path, sizeof path, dir, "policy", generation, 0);
    rc = dfq_loop_model(loop, &buf, &len);
    if (!rc)
        rc = dfq_model_write_file(path, buf, len);
    dfq_free(buf);
    return rc ? dfq_rundir_fail(program, "cannot write", path, rc) : 0;
}

int dfq_rundir_keep_reverted(const char *program, const char *dir, int generation)
{
    static const char *const kinds[] = {"autoencoder", "policy"};
    char from[4096], to[4096];
    struct stat st;
    int k = 1;
    while (!dfq_rundir_model_path(to, sizeof to, dir, kinds[0], generation, k) && stat(to, &st) == 0)
        k++;
    /* a kill after this revert's renames, before its curve.csv row: the episode computed again
     * (--resume) finds the candidate under the last K already, and finishes what is left */
    if (k > 1 && !dfq_rundir_model_path(from, sizeof from, dir, kinds[0], generation, 0) && stat(from, &st) != 0)
        k--;
    for (int i = 0; i < 2; i++) {
        if (dfq_rundir_model_path(from, sizeof from, dir, kinds[i], generation, 0) ||
            dfq_rundir_model_path(to, sizeof to, dir, kinds[i], generation, k))
            return dfq_rundir_fail(program, "cannot rename", from, DFQ_ERR_INVALID);
        if (rename(from, to) != 0 && !(errno == ENOENT && stat(to, &st) == 0))
            return dfq_rundir_fail(program, "cannot rename", from, dfq_error_from_errno(errno));
    }
    return 0;
}
