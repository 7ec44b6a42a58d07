/* dfq_replay.c: an earlier run's changes of feature space and autoencoders, the check of its
 * options against this run's, the replayed updates and the lines printed about them
 * (dfq_replay.h). */
#include "dfq_replay.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_rundir.h"

/* "PROGRAM: PATH:LINE: not a run's curve.csv: WHY" (line 0: none); 2. */
static int not_a_curve(const char *program, const char *path, size_t line, const char *why)
{
    if (line)
        fprintf(stderr, "%s: %s:%zu: not a run's curve.csv: %s\n", program, path, line, why);
    else
        fprintf(stderr, "%s: %s: not a run's curve.csv: %s\n", program, path, why);
    return 2;
}

/* The rows of the curve (dfq_rundir_read_changes, strict): each one's change from the
 * generation (and candidate) column; installs as DFQ_LOOP_CHANGE_FINAL for now. 0, 2 a
 * missing file or one that is not a run's curve (printed), 1 out of memory or a read error. */
static int read_changes(dfq_replay *rp, const char *program, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "%s: cannot read %s: %s\n", program, path, strerror(errno));
        return 2;
    }
    dfq_rundir_changes c;
    int rc = dfq_rundir_read_changes(f, DFQ_RUNDIR_STRICT, &c), err = errno;
    fclose(f);
    if (rc == DFQ_ERR_MALFORMED)
        return not_a_curve(program, path, c.bad_line, c.why);
    if (!rc && c.n && !(rp->steps = dfq_alloc(c.n * sizeof *rp->steps)))
        rc = DFQ_ERR_NOMEM;
    long before = 0;
    for (size_t k = 0; !rc && k < c.n; k++) {
        long g = c.rows[k].generation;
        dfq_loop_change change = g > before                 ? DFQ_LOOP_CHANGE_FINAL
                                 : g < before               ? DFQ_LOOP_CHANGE_REVERT
                                 : c.rows[k].candidate == 2 ? DFQ_LOOP_CHANGE_KEEP
                                                            : DFQ_LOOP_CHANGE_NONE;
        rp->steps[rp->n++] = (dfq_replay_step){change, (int)g, NULL, 0};
        before = g;
    }
    dfq_free(c.rows);
    if (rc)
        fprintf(stderr, "%s: cannot read %s: %s\n", program, path,
                rc == DFQ_ERR_IO ? strerror(err) : dfq_strerror(rc));
    return rc ? 1 : 0; /* out of memory or a read error: failures, not usage */
}

/* Installs whose next change ends a trial become DFQ_LOOP_CHANGE_TRIAL; each trial's end must
 * follow its start; reverted installs get their K. 0 or 2 (printed). */
static int mark_trials(dfq_replay *rp, const char *program, const char *path)
{
    size_t last = (size_t)-1; /* the last change so far */
    for (size_t k = 0; k < rp->n; k++) {
        dfq_replay_step *s = &rp->steps[k];
        if (s->change == DFQ_LOOP_CHANGE_NONE)
            continue;
        int ends = s->change == DFQ_LOOP_CHANGE_KEEP || s->change == DFQ_LOOP_CHANGE_REVERT;
        if (ends && (last == (size_t)-1 || rp->steps[last].change != DFQ_LOOP_CHANGE_FINAL))
            return not_a_curve(program, path, k + 2, "a trial ends that did not start");
        if (ends)
            rp->steps[last].change = DFQ_LOOP_CHANGE_TRIAL;
        if (s->change == DFQ_LOOP_CHANGE_REVERT) {
            int reverted = 1; /* the how-manieth reverted candidate of its generation */
            for (size_t j = 0; j < last; j++)
                reverted += rp->steps[j].reverted && rp->steps[j].generation == rp->steps[last].generation;
            rp->steps[last].reverted = reverted;
        }
        last = k;
    }
    return 0;
}

/* 1 if no install after step k is of step k's generation. */
static int last_of_generation(const dfq_replay *rp, size_t k)
{
    for (size_t j = k + 1; j < rp->n; j++)
        if ((rp->steps[j].change == DFQ_LOOP_CHANGE_FINAL || rp->steps[j].change == DFQ_LOOP_CHANGE_TRIAL) &&
            rp->steps[j].generation == rp->steps[k].generation)
            return 0;
    return 1;
}

/* The autoencoder of every install. 0 or 2 (printed). */
static int load_models(dfq_replay *rp, const char *program, const char *dir, const dfq_net *like)
{
    char path[4096];
    struct stat st;
    for (size_t k = 0; k < rp->n; k++) {
        dfq_replay_step *s = &rp->steps[k];
        if (s->change != DFQ_LOOP_CHANGE_FINAL && s->change != DFQ_LOOP_CHANGE_TRIAL)
            continue;
        if (dfq_rundir_model_path(path, sizeof path, dir, "autoencoder", s->generation, s->reverted)) {
            fprintf(stderr, "%s: %s: the path is too long\n", program, dir);
            return 2;
        }
        if (s->reverted && stat(path, &st) != 0 && last_of_generation(rp, k)) /* a folder older than */
            dfq_rundir_model_path(path, sizeof path, dir, "autoencoder", s->generation, 0); /* those names */
        int rc = dfq_model_load_net(path, like, &s->ae);
        if (rc) {
            fprintf(stderr, "%s: cannot use %s, the autoencoder of generation %d installed after episode %zu: %s\n",
                    program, path, s->generation, k + 1,
                    rc == DFQ_ERR_TOPOLOGY ? "its topology is not this run's" : dfq_strerror(rc));
            return 2;
        }
    }
    return 0;
}

int dfq_replay_open(dfq_replay *rp, const char *program, const char *dir, const dfq_net *like)
{
    *rp = (dfq_replay){NULL, 0};
    char path[4096];
    int rc = snprintf(path, sizeof path, "%s/curve.csv", dir) >= (int)sizeof path ? 2 : 0;
    if (rc)
        fprintf(stderr, "%s: %s: the path is too long\n", program, dir);
    if (!rc)
        rc = read_changes(rp, program, path);
    if (!rc && rp->n == 0)
        rc = not_a_curve(program, path, 0, "it holds no episode");
    if (!rc)
        rc = mark_trials(rp, program, path);
    if (!rc)
        rc = load_models(rp, program, dir, like);
    if (rc)
        dfq_replay_free(rp);
    return rc;
}

dfq_replay_step dfq_replay_at(const dfq_replay *rp, long episode)
{
    if (episode >= 1 && (size_t)episode <= rp->n)
        return rp->steps[episode - 1];
    return (dfq_replay_step){DFQ_LOOP_CHANGE_NONE, rp->n ? rp->steps[rp->n - 1].generation : 0, NULL, 0};
}

void dfq_replay_free(dfq_replay *rp)
{
    for (size_t k = 0; rp->steps && k < rp->n; k++)
        dfq_net_destroy(rp->steps[k].ae);
    dfq_free(rp->steps);
    *rp = (dfq_replay){NULL, 0};
}

int dfq_replay_check_options(const char *program, const char *run, const char *path, int parsed,
                             const dfq_opts *mine, const dfq_opts *its, const char *const *same)
{
    if (parsed) {
        fprintf(stderr, "%s: --encoders-from %s: %s is not a run's options\n", program, run, path);
        return 2;
    }
    for (; *same; same++) {
        char this_run[1024], that_run[1024];
        if (dfq_opts_value(mine, *same, this_run, sizeof this_run) ||
            dfq_opts_value(its, *same, that_run, sizeof that_run) || strcmp(this_run, that_run)) {
            fprintf(stderr, "%s: --encoders-from %s: its %s (%s) is not this run's: the feature spaces of "
                            "another %s cannot be replayed\n", program, run, *same, path, *same);
            return 2;
        }
    }
    return 0;
}

int dfq_replay_update(const dfq_replay *rp, dfq_loop *loop, long episode, dfq_loop_report *rep)
{
    dfq_replay_step s = dfq_replay_at(rp, episode);
    return dfq_loop_update_given(loop, s.change, s.ae, rep);
}

void dfq_replay_print_step(FILE *f, const char *prefix, const dfq_replay *rp, long episode, int generation,
                           const char *run)
{
    static const char *const given[] = {
        [DFQ_LOOP_CHANGE_FINAL] = "new generation %d", [DFQ_LOOP_CHANGE_TRIAL] = "generation %d on trial",
        [DFQ_LOOP_CHANGE_KEEP] = "generation %d stays (its trial kept)",
        [DFQ_LOOP_CHANGE_REVERT] = "back to generation %d (the trial reverted)"};
    dfq_replay_step s = dfq_replay_at(rp, episode);
    if (s.change == DFQ_LOOP_CHANGE_NONE)
        return;
    fputs(prefix, f);
    fprintf(f, given[s.change], generation);
    fprintf(f, ", as after episode %ld of %s\n", episode, run);
}

void dfq_replay_print_banner(FILE *f, const dfq_replay *rp, const char *run)
{
    fprintf(f, "no autoencoder trained: the feature spaces of %s, changed after its %zu episodes' updates as "
               "there (its last generation %d)\n", run, rp->n, dfq_replay_at(rp, 0).generation);
}
