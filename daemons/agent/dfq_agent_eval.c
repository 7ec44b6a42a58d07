/* dfq_agent_eval.c: the agent's evaluation after the training episodes (paper section VI; every
 * one, or every N-th and the last with --eval-every N):
 * the greedy policy from the evaluation world's task's starts (the maze's 30), either through
 * the world (one episode per start, scored by lib's dfq_eval_score with the task's optimal
 * returns, each episode's return the sum of the world's rewards, a success one that the
 * task's announced rule counts: dfq_proto_task_success) or in process (the maze only: lib's
 * dfq_eval_run with the reference renderer, as dfq-experiment does); no exploration,
 * nothing stored. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_task.h"
#include "dfq_train.h"
#include "lcmtypes/dfq_evaluation_t.h"

/* A scored evaluation (a->ev.score): published as evaluation_t, written to curve.csv and the
 * progress line; --stop-at ends the run once it is reached. */
static void record_evaluation(agent *a)
{
    const dfq_eval_result *score = &a->ev.score;
    a->ev.done++;
    int32_t st[DFQ_EVAL_MAX_STARTS];
    for (int i = 0; i < score->num_starts; i++)
        st[i] = score->steps[i];
    const model_info *cur = &a->m.cur;
    dfq_evaluation_t e = {dfq_daemon_utime_now(), a->train_done, score->mean_reward, score->successes,
                          score->optimal, score->num_starts, st, cur->id, cur->generation, cur->observations, cur->seq,
                          cur->fqi_iterations};
    if (dfq_evaluation_t_publish(a->trainer_w->lcm, DFQ_CHANNEL_EVALUATION, &e) == 0)
        a->ctr.published++;
    agent_report_evaluation(a, score);
    if (!isnan(a->o.stop_at) && score->mean_reward >= a->o.stop_at)
        a->ep.phase = PHASE_DONE;
}

/* The evaluation after an episode: through the world (episode by episode) or in process. */
void agent_begin_evaluation(agent *a)
{
    a->ev.due = 0;
    a->pr.t_phase = dfq_train_clock();
    agent_install_pending(a);
    if (a->o.eval == EVAL_LOCAL) {
        dfq_eval_result *r = &a->ev.score;
        if (strcmp(a->train_w.task.name, dfq_task_maze()->name) != 0) {
            fprintf(stderr, PROGRAM ": --eval local evaluates the maze in process, not the task '%s'; stopping\n",
                    a->train_w.task.name);
            a->task_failed = 1;
            dfq_daemon_request_stop();
            return;
        }
        dfq_sensor sensor = dfq_task_maze_sensor(a->o.noise);
        int rc = dfq_eval_run(dfq_task_maze(), &sensor, a->m.policy, &a->eval_rng, r);
        if (rc) {
            fprintf(stderr, PROGRAM ": evaluation failed: %s\n", dfq_strerror(rc));
            dfq_daemon_request_stop();
            return;
        }
        a->pr.t_eval += dfq_train_clock() - a->pr.t_phase;
        record_evaluation(a);
        if (a->ep.phase != PHASE_DONE)
            a->ep.phase = PHASE_IDLE;
        return;
    }
    a->ev.index = 0;
    agent_begin_episode(a, 1);
}

/* An evaluation episode through the world ended with observation o: the next start, or
 * after the last one the score. */
void agent_end_evaluation_episode(agent *a, const dfq_proto_obs *o)
{
    double now = dfq_train_clock();
    agent_evaluation *ev = &a->ev;
    ev->steps[ev->index] = o->step;
    ev->returns[ev->index] = ev->ret;
    ev->reached[ev->index] = dfq_proto_task_success(&a->eval_w->task, o->terminal, o->timeout, ev->ret);
    const dfq_task *scoring = agent_task_scoring(a, a->eval_w);
    if (++ev->index < scoring->num_eval_starts) {
        agent_begin_episode(a, 1);
        return;
    }
    a->pr.t_eval += now - a->pr.t_phase;
    a->ep.phase = PHASE_IDLE;
    dfq_eval_score(scoring, scoring->num_eval_starts, ev->steps, ev->reached, ev->returns, &ev->score);
    record_evaluation(a);
}
