/* dfq_agent.h: the agent daemon's state, one sub-structure per concern, and the functions
 * its files share. dfq_agent.c: the daemon core (main, the schedule, the buses, status);
 * dfq_agent_options.c: the command line; dfq_agent_episodes.c: episodes in the world and
 * acting on observations (one image, or two frames); dfq_agent_eval.c: the evaluations; dfq_agent_transitions.c: the
 * transitions until the trainer acknowledges them, and the spool; dfq_agent_models.c: model
 * installation (fetched through dfq_transfer); dfq_agent_report.c: curve.csv and progress;
 * dfq_agent_task.c: the task each world announces (task_t), which the agent takes its
 * actions, evaluation starts and checks from. */
#ifndef DFQ_AGENT_H
#define DFQ_AGENT_H

#include <stdint.h>
#include <stdio.h>

#include <lcm/lcm.h>

#include "dfq_approx.h"
#include "dfq_daemon.h"
#include "dfq_eval.h"
#include "dfq_eventlog.h"
#include "dfq_loop.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_rng.h"
#include "dfq_transfer.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"

#define NAME "agent"
#define PROGRAM "dfq-agent"
#define LAT_BINS 2001 /* 0.1 ms each up to 200 ms, then one for everything longer */

enum { EVAL_WORLD = 0, EVAL_LOCAL = 1, EVAL_NONE = 2 };
enum { PHASE_IDLE, PHASE_STARTING, PHASE_ACTING, PHASE_WAIT_MODEL, PHASE_DONE };

typedef struct agent_options {
    const char *url, *eval_url, *trainer_url, *curve, *topology, *model, *spool, *world;
    long episodes, seed, threads, evaluations, eval_every;
    double epsilon, noise, step_timeout, status_interval, stop_at, linger, task_timeout;
    int centre_starts, sync, eval, quiet, resume;
    int check_only; /* --check-options: stop (exit 0) once --topology is checked too */
    int fleet; /* a robot of a fleet: fleet_transition_t as robot --world, robot_ack_t */
    dfq_loop_config loop; /* the DFQ loop's options the agent takes: --topology */
} agent_options;

typedef struct agent agent;

/* One LCM bus with a world (render or camera daemon) on it. */
typedef struct agent_world {
    agent *a;
    lcm_t *lcm;
    int64_t last_episode; /* episode of the last observation accepted from it */
    const char *name;
    /* the task its world announced (dfq_agent_task.c): the view of task_raw's bytes */
    int has_task;
    uint8_t *task_raw;
    dfq_proto_task task;
    int64_t task_changes; /* announcements of another task after the first, refused */
} agent_world;

/* What a model says about itself. */
typedef struct model_info {
    int64_t id, seq, observations;
    int generation, fqi_iterations;
} model_info;

/* The policy acted on, the one to install next, and the model being fetched. */
typedef struct agent_models {
    dfq_policy *policy, *pending;
    model_info cur, pend;
    dfq_transfer_rx rx;
    model_info fetch_info; /* what the trainer said of the model being fetched */
    int64_t installed, rejected;
} agent_models;

/* The trainer as last heard. */
typedef struct agent_trainer {
    int heard;
    int64_t heard_us, silent_logged_us;
    dfq_trainer_state_t ts;
} agent_trainer;

typedef struct unacked {
    int64_t seq; /* 0: not numbered yet (no trainer heard) */
    uint8_t *raw;
    size_t size;
} unacked;

/* Transitions until the trainer acknowledges them, and the spool (--spool). */
typedef struct agent_transitions {
    unacked *q;
    size_t qn, qcap, qhead;
    int64_t seq_base; /* seq of the first transition created (0: unknown yet) */
    int64_t created, acked, sent_upto, ack_progress_us, resends;
    /* the spool: what a previous run of the agent numbered, by seq; sent first */
    dfq_eventlog *spool;
    unacked *rec; /* [reccap], from dfq_grow */
    size_t nrec, reccap;
    int64_t recovered, spooled;
    int64_t spool_synced;   /* transitions up to this seq are durable in the spool: publishable */
    int64_t spool_since_us; /* when the oldest transition not yet synced was appended */
    int ack_heard;          /* an acknowledgement was heard: the numbering is known */
    /* a robot of a fleet: the last robot_ack_t's model and what it covers of this robot */
    int64_t fleet_model_id, fleet_covered;
    int states_since_robot_ack; /* trainer_state_t heard since the last robot_ack_t */
} agent_transitions;

/* The episode running in a world. */
typedef struct agent_episode {
    int phase;
    int eval;                  /* 1 while an evaluation episode runs */
    agent_world *w;            /* the world of the running episode */
    int64_t episode;           /* its number in that world (0 before its first observation) */
    int64_t start_after;       /* the world's last episode when the start was requested */
    int32_t step;              /* step of the observation awaited */
    int64_t sent_us;
    int retries, start_retries, action;
    int have_prev;
    /* velocity features: the code of this episode's last image under the current policy */
    float last_code[DFQ_APPROX_MAX_DIM / 2];
    int have_code;
    dfq_proto_obs prev;
    uint8_t *prev_pixels; /* [inputs]: the image of prev */
    uint8_t *pair;        /* [inputs]: two frames, the policy's input (previous, current) */
    int steps;                 /* steps so far */
    int64_t world_timeouts, abandoned;
    /* step latency: action sent -> its observation accepted, in 0.1 ms bins (the last: more) */
    int64_t lat_n, lat_sum_us, lat_max_us;
    int64_t lat_bins[LAT_BINS];
} agent_episode;

/* The evaluations (paper section VI). */
typedef struct agent_evaluation {
    int index; /* start of the evaluation episode through the world */
    int steps[DFQ_EVAL_MAX_STARTS], reached[DFQ_EVAL_MAX_STARTS];
    double returns[DFQ_EVAL_MAX_STARTS]; /* the sums of the world's rewards */
    double ret;                          /* of the running evaluation episode */
    dfq_eval_result score; /* the last evaluation */
    long done;
    int due;
} agent_evaluation;

/* Results and times for curve.csv and the progress lines. */
typedef struct agent_progress {
    FILE *curve;
    double t_start, t_act, t_wait, t_eval, t_phase;
    double best, last_reward;
    long first_at_5_6, first_at_best;
} agent_progress;

struct agent {
    agent_options o;
    size_t inputs; /* the policy's: an image's pixels, or twice them (two frames, dfq_frames.h) */
    agent_world train_w, eval_w_own, *eval_w;
    agent_world trainer_w_own, *trainer_w; /* the trainer's bus (the training bus by default) */
    dfq_daemon_counters ctr;
    dfq_rng act_rng, eval_rng;
    agent_trainer tr;
    agent_models m;
    agent_transitions tx;
    agent_episode ep;
    agent_evaluation ev;
    agent_progress pr;
    long train_done;
    int64_t wait_seq;          /* sync: the model must cover this transition */
    int64_t wait_logged_us;
    int write_failed; /* the spool or the curve could not be written: exit status 1 */
    int task_failed;  /* no possible task, or one the policy cannot act in: exit status 1 */
    size_t num_actions;         /* the training world's task's (DFQ_WORLD_ACTIONS before) */
    int64_t task_wait_since_us; /* when the agent began to wait for the tasks */
    dfq_task scoring;           /* the evaluation world's task as dfq_eval_score needs it */
    char detail[256];
};

/* dfq_agent_options.c: 0, -1 after --help (exit 0), or 2 after a usage error (printed). */
int agent_parse(int argc, char **argv, agent_options *o);
void agent_options_free(void); /* at the end: --config values live in the parser */

/* dfq_agent.c */
void agent_write_failed(agent *a, const char *path, int rc);
int agent_random_policy(agent *a); /* pi_0 with a->num_actions actions; 0 or the exit status */

/* dfq_agent_models.c */
int agent_start_model(agent *a);
void agent_install_pending(agent *a);
void agent_fetch_pump(agent *a, int64_t now);
void agent_models_free(agent *a);
void agent_on_chunk(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void agent_on_model(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

/* dfq_agent_transitions.c */
int agent_open_spool(agent *a);
void agent_transitions_pump(agent *a, int64_t now);
void agent_spool_commit(agent *a, int64_t now, int force); /* force: a training episode ended */
int agent_make_transition(agent *a, const dfq_proto_obs *o);
size_t agent_unacknowledged(const agent *a); /* in the queue and the spool's leftovers */
void agent_transitions_free(agent *a);
void agent_on_trainer_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void agent_on_robot_ack(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
/* Sync mode: 1 if the installed or pending model covers the agent's transition seq. */
int agent_model_covers(const agent *a, int64_t seq);

/* dfq_agent_episodes.c */
/* The frames per policy input for images of num_pixels: 1, 2 (the policy takes the pairs
 * (previous, current) of an episode's images, --frames 2 of the trainer), or 0 (neither). */
size_t agent_frames(const agent *a, int64_t num_pixels);
void agent_begin_episode(agent *a, int eval);
void agent_world_timeout(agent *a);
void agent_on_observation(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
double agent_latency_quantile(const agent *a, double q);

/* dfq_agent_eval.c */
void agent_begin_evaluation(agent *a);
void agent_end_evaluation_episode(agent *a, const dfq_proto_obs *o);

/* dfq_agent_task.c */
void agent_on_task(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
/* 1 if world w's task is known; 0 if not yet (after --task-timeout: an error that stops) */
int agent_task_ready(agent *a, const agent_world *w, int64_t now);
/* 1 if observation o fits w's task; else counted and logged as malformed (out of sequence
 * before the task), 0 */
int agent_task_fits(agent *a, const agent_world *w, const char *channel, const dfq_proto_obs *o);
/* The start of evaluation episode i in w: START_AT a listed state or START_RANDOM reseeded */
void agent_task_start(const agent_world *w, int i, dfq_episode_control_t *c);
const dfq_task *agent_task_scoring(agent *a, const agent_world *w);
void agent_task_free(agent *a);

/* dfq_agent_report.c */
int agent_check_curve(const agent *a);
int agent_open_curve(agent *a);
void agent_report_evaluation(agent *a, const dfq_eval_result *score);
void agent_report_episode(agent *a, double now);
void agent_report_end(agent *a, int64_t left);
void agent_report_cpu(const agent *a);

#endif
