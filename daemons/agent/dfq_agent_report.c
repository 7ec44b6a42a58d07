/* dfq_agent_report.c: what the agent writes for people: curve.csv (one line per evaluation;
 * --resume appends after the last episode it holds, without it an existing one is refused), the progress line of every episode and
 * the summary at the end (results, times, counters, step latency, CPU time). */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#include "dfq_agent.h"
#include "dfq_error.h"
#include "dfq_rundir.h"
#include "dfq_task.h"
#include "dfq_train.h"

/* --curve FILE before anything is opened: without --resume an existing curve that holds
 * anything is refused, so that a new run never overwrites one (--resume continues it). 0, or
 * 2 (the command named the wrong file: a usage error) with the reason printed. */
int agent_check_curve(const agent *a)
{
    if (!a->o.curve || a->o.resume)
        return 0;
    return dfq_rundir_refuse_existing(PROGRAM, a->o.curve, "--resume continues it, or choose another --curve");
}

/* --curve FILE: created, or with --resume opened for appending after its last episode (the
 * episode count goes on from there). 0, or 1 with the reason printed. */
int agent_open_curve(agent *a)
{
    if (!a->o.curve)
        return 0;
    if (a->o.resume) { /* go on after the last episode the curve holds */
        FILE *f = fopen(a->o.curve, "r");
        char line[512];
        long last = 0;
        while (f && fgets(line, sizeof line, f))
            if (line[0] >= '0' && line[0] <= '9')
                last = strtol(line, NULL, 10);
        if (f)
            fclose(f);
        a->train_done = last;
        a->pr.curve = fopen(a->o.curve, "a");
        if (a->pr.curve && ftell(a->pr.curve) == 0) {
            fputs(DFQ_RUNDIR_CURVE_HEADER, a->pr.curve);
            fflush(a->pr.curve);
        }
        if (!a->o.quiet)
            printf(PROGRAM ": resuming after episode %ld of %s\n", last, a->o.curve);
    } else {
        a->pr.curve = fopen(a->o.curve, "w");
        if (a->pr.curve) {
            fputs(DFQ_RUNDIR_CURVE_HEADER, a->pr.curve);
            fflush(a->pr.curve);
        }
    }
    if (!a->pr.curve) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", a->o.curve, strerror(errno));
        return 1;
    }
    return 0;
}

/* An evaluation's line of curve.csv and of the progress, and the best so far. */
void agent_report_evaluation(agent *a, const dfq_eval_result *score)
{
    agent_progress *p = &a->pr;
    const model_info *cur = &a->m.cur;
    double mean = score->mean_reward, now = dfq_train_clock();
    p->last_reward = mean;
    if (mean > p->best) {
        p->best = mean;
        p->first_at_best = a->train_done;
    }
    if (p->first_at_5_6 < 0 && mean >= -5.6)
        p->first_at_5_6 = a->train_done;
    if (p->curve) {
        errno = 0;
        fprintf(p->curve, "%ld,%.4f,%d,%d,%d,%" PRId64 ",%" PRId64 ",%d,%.3f\n", a->train_done, mean,
                score->successes, score->optimal, cur->generation, cur->observations, cur->seq, cur->fqi_iterations,
                now - p->t_start);
        if (fflush(p->curve) != 0 || ferror(p->curve))
            agent_write_failed(a, a->o.curve, DFQ_ERR_IO);
    }
    if (a->o.quiet)
        return;
    double elapsed = now - p->t_start;
    printf("episode %4ld: %2d steps | eval %6.2f (%2d/%d successes, %2d optimal) | model %" PRId64 " gen %d, %" PRId64
           " obs, FQI %d it | %.0f s",
           a->train_done, a->ep.steps, mean, score->successes, score->num_starts, score->optimal, cur->id, cur->generation,
           cur->observations, cur->fqi_iterations, elapsed);
    if (a->o.episodes > 0 && a->train_done > 0)
        printf(", eta %.0f s", elapsed / (double)a->train_done * (double)(a->o.episodes - a->train_done));
    printf("\n");
    fflush(stdout);
}

/* The progress line of a training episode without an evaluation (--eval none, or one that
 * --eval-every N skips). */
void agent_report_episode(agent *a, double now)
{
    if (a->o.quiet)
        return;
    printf("episode %4ld: %2d steps | model %" PRId64 " gen %d | %.0f s\n", a->train_done, a->ep.steps, a->m.cur.id,
           a->m.cur.generation, now - a->pr.t_start);
    fflush(stdout);
}

static double seconds(struct timeval t)
{
    return (double)t.tv_sec + (double)t.tv_usec * 1e-6;
}

/* The summary at the end; `left` transitions were not acknowledged. */
void agent_report_end(agent *a, int64_t left)
{
    const agent_progress *p = &a->pr;
    const agent_episode *e = &a->ep;
    double total = dfq_train_clock() - p->t_start;
    if (!a->o.quiet && a->ev.done) {
        char first[64];
        printf("episodes %ld, final evaluation %.2f, best %.2f (first at episode %ld)", a->train_done,
               p->last_reward, p->best, p->first_at_best);
        if (!a->train_w.has_task || !strcmp(a->train_w.task.name, dfq_task_maze()->name)) /* the maze's mark */
            printf(", first >= -5.6 %s", dfq_rundir_first_text(p->first_at_5_6, first, sizeof first));
        printf("\n");
        printf("time %.1f s: acting %.1f s, waiting for the trainer %.1f s, evaluation %.1f s\n", total, p->t_act,
               p->t_wait, p->t_eval);
    }
    fprintf(stderr,
            PROGRAM ": stopping: %ld episodes, %ld evaluations, %" PRId64 " transitions (%" PRId64
                    " acknowledged, %" PRId64 " not), %" PRId64 " models installed, %" PRId64 " rejected, %" PRId64
                    " world timeouts, %" PRId64 " episodes given up; %" PRId64 " received, %" PRId64
                    " published, dropped %" PRId64 " malformed, %" PRId64 " oversized, %" PRId64 " out of sequence, %" PRId64
                    " unknown\n",
            a->train_done, a->ev.done, a->tx.created, a->tx.acked, left, a->m.installed, a->m.rejected,
            e->world_timeouts, e->abandoned, a->ctr.received, a->ctr.published, a->ctr.dropped_malformed,
            a->ctr.dropped_oversized, a->ctr.dropped_out_of_sequence, a->ctr.unknown);
    fprintf(stderr,
            PROGRAM ": step latency (action to observation): %" PRId64 " steps, mean %.2f ms, median %.1f ms, "
                    "p99 %.1f ms, max %.1f ms\n",
            e->lat_n, e->lat_n ? (double)e->lat_sum_us / (double)e->lat_n / 1000.0 : 0.0,
            agent_latency_quantile(a, 0.5), agent_latency_quantile(a, 0.99), (double)e->lat_max_us / 1000.0);
}

/* The last line: CPU time and peak memory. */
void agent_report_cpu(const agent *a)
{
    double total = dfq_train_clock() - a->pr.t_start;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    fprintf(stderr, PROGRAM ": CPU time %.1f s (user %.1f s, system %.1f s), %.1f s since the start, peak memory %.0f MB\n",
            seconds(ru.ru_utime) + seconds(ru.ru_stime), seconds(ru.ru_utime), seconds(ru.ru_stime), total,
            (double)ru.ru_maxrss / 1024.0);
}
