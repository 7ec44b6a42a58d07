/* dfq_proto.h: the protocol's shared pieces: bounds-checked, allocation-free views of every
 * untrusted LCM message the daemons and tools read (observations, transitions, whole models,
 * model chunks, evaluations, actions, episode controls, drawn signals, trainer states, robot
 * acknowledgements, model requests, updates, status requests, statuses and task announcements), and the episode
 * boundaries that schedule the trainer's updates. The logs that store them are dfq_eventlog.h's.
 *
 * Why views: lcm-gen's decoders allocate whatever length a message claims and leak on
 * truncated input. A view walks the encoded bytes once, checks every length against the
 * bytes at hand and points into the buffer; nothing is allocated and nothing needs freeing.
 */
#ifndef DFQ_PROTO_H
#define DFQ_PROTO_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_task.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_task_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_update_t.h"

/* Byte offset of transition_t.seq (after the fingerprint and utime); patched in place by
 * the agent when it numbers a transition encoded before the trainer was heard. */
#define DFQ_PROTO_TRANSITION_SEQ_OFFSET 16

/* One observation_t inside a message. pixels points into the message bytes. */
typedef struct dfq_proto_obs {
    int64_t utime, episode;
    int32_t step;
    int8_t last_action;
    double reward;
    int terminal, timeout;
    int32_t width, height, num_pixels;
    const uint8_t *pixels;
    double noise_sigma;
    int32_t pixels_per_metre;
    int has_true_state;
    double true_x, true_y;
} dfq_proto_obs;

/* An observation_t from untrusted bytes (fingerprint included): 0 or DFQ_ERR_MALFORMED. */
int dfq_proto_parse_observation(const void *data, size_t size, dfq_proto_obs *o);

/* A transition: of a transition_t (robot NULL, robot_seq = seq), or of a robot of a fleet
 * (a fleet_transition_t: robot, its robot_seq, and seq the trainer's order, 0 on the bus).
 * seq_offset and robot_seq_offset: where the two numbers lie in the message's bytes (one
 * place for a transition_t), for the agent and the trainer to patch them in place. */
typedef struct dfq_proto_transition {
    int64_t utime, seq;
    dfq_proto_obs obs, next;
    int8_t action;
    double reward;
    int terminal, timeout;
    int32_t version;   /* fleet_transition_t's (0 for a transition_t) */
    const char *robot; /* NULL for a transition_t */
    int64_t robot_seq;
    size_t seq_offset, robot_seq_offset;
} dfq_proto_transition;

/* A transition_t or a fleet_transition_t from untrusted bytes (fingerprint included): 0, or
 * DFQ_ERR_MALFORMED if the fingerprint is another type's, a length is negative or beyond the
 * bytes, a string lacks its NUL, or bytes are left over. Checks the structure only;
 * dfq_proto_transition_check judges the values. */
int dfq_proto_parse_transition(const void *data, size_t size, dfq_proto_transition *t);
/* NULL if t is a usable transition of images of `pixels` pixels, else why not: seq < 1 (a
 * fleet's: robot_seq < 1, seq < 0, another version, a robot name that is not one), an image
 * of another size (or width x height != num_pixels), an action outside 0..15 (the protocol's
 * bound; the task's is dfq_proto_task_fits_transition's), a reward that is not finite, a
 * terminal successor that is also a timeout... */
const char *dfq_proto_transition_check(const dfq_proto_transition *t, size_t pixels);

/* A robot's identity on the bus (its world's, task_t.world): NULL if it is one (1 ..
 * DFQ_PROTO_ROBOT_NAME_MAX printable bytes without blanks), else why not. */
#define DFQ_PROTO_ROBOT_NAME_MAX 63
const char *dfq_proto_robot_name_check(const char *robot);
/* Byte offset of fleet_transition_t.robot_seq in a message from robot (its name's length
 * decides it), for the agent to number an encoded transition in place. */
size_t dfq_proto_fleet_robot_seq_offset(const char *robot);

/* A robot_ack_t: the names checked as strings and pointing into the message, the counts left
 * in place (read them with the accessors). dfq_proto_robot_ack_check judges the values: the
 * version, names that are robots' and distinct, 0 <= model_seq <= stored_seq. */
typedef struct dfq_proto_robot_ack {
    int64_t utime;
    int32_t version;
    int64_t model_id;
    int32_t num_robots;
    const char *robots[64]; /* DFQ_ROBOT_ACK_T_MAX_ROBOTS */
    const uint8_t *stored_be, *model_seq_be; /* num_robots big-endian int64 each */
} dfq_proto_robot_ack;
int dfq_proto_parse_robot_ack(const void *data, size_t size, dfq_proto_robot_ack *a);
const char *dfq_proto_robot_ack_check(const dfq_proto_robot_ack *a);
/* The index of robot in the acknowledgement, or -1; its counts (0 outside). */
int32_t dfq_proto_robot_ack_find(const dfq_proto_robot_ack *a, const char *robot);
int64_t dfq_proto_robot_ack_stored(const dfq_proto_robot_ack *a, int32_t i);
int64_t dfq_proto_robot_ack_model_seq(const dfq_proto_robot_ack *a, int32_t i);

/* A whole model_t: data points into the message. */
typedef struct dfq_proto_model {
    int64_t utime, generation, num_observations;
    int32_t size;
    const uint8_t *data;
    int64_t checksum;
} dfq_proto_model;
int dfq_proto_parse_model(const void *data, size_t size, dfq_proto_model *m);

typedef struct dfq_proto_chunk {
    int64_t utime, model_id;
    int32_t model_size;
    int64_t model_checksum;
    int32_t offset, size;
    const uint8_t *data;
} dfq_proto_chunk;
/* Also checks 0 < size <= MAX_DATA, 0 < model_size <= MAX_MODEL and that the chunk lies
 * inside the model. */
int dfq_proto_parse_chunk(const void *data, size_t size, dfq_proto_chunk *c);

typedef struct dfq_proto_evaluation {
    int64_t utime, episode;
    double mean_reward;
    int32_t successes, optimal, num_starts;
    const uint8_t *steps_be; /* num_starts big-endian int32 (see dfq_proto_evaluation_steps) */
    int64_t model_id;
    int32_t generation;
    int64_t num_observations, num_transitions;
    int32_t fqi_iterations;
} dfq_proto_evaluation;
/* Accepts 0 <= num_starts <= 1024. */
int dfq_proto_parse_evaluation(const void *data, size_t size, dfq_proto_evaluation *e);
int32_t dfq_proto_evaluation_steps(const dfq_proto_evaluation *e, int32_t i);

/* Views of the small messages, into lcm-gen's own structs (they hold no arrays or strings, so
 * nothing points into the bytes): the fingerprint checked, every field read in bounds, no
 * byte left over. 0 or DFQ_ERR_MALFORMED; values are for the caller to judge. */
int dfq_proto_parse_action(const void *data, size_t size, dfq_action_t *m);
int dfq_proto_parse_control(const void *data, size_t size, dfq_episode_control_t *m);
int dfq_proto_parse_drawn(const void *data, size_t size, dfq_drawn_t *m);
int dfq_proto_parse_trainer_state(const void *data, size_t size, dfq_trainer_state_t *m);
int dfq_proto_parse_model_request(const void *data, size_t size, dfq_model_request_t *m);
int dfq_proto_parse_update(const void *data, size_t size, dfq_update_t *m);

/* A status_request_t: daemon points into the message, at a string whose length field
 * (1 .. the bytes left, its NUL included) and terminating NUL were checked. lcm-gen's
 * decoder trusts that length: a negative one made it memcpy (size_t)-16 bytes (a crash of
 * every daemon, docs/reliability.md), a large one allocates that much, and a string without
 * its NUL is read past its end by the first strcmp. */
typedef struct dfq_proto_status_request {
    int64_t utime;
    const char *daemon;
    int64_t request_id;
} dfq_proto_status_request;
int dfq_proto_parse_status_request(const void *data, size_t size, dfq_proto_status_request *r);

/* A status_t (its strings checked and pointing into the message, as above). */
typedef struct dfq_proto_status {
    int64_t utime;
    const char *daemon;
    int64_t request_id;
    int32_t pid;
    int64_t uptime_us, received, published;
    int64_t dropped_malformed, dropped_oversized, dropped_out_of_sequence, unknown;
    int64_t episode;
    int32_t step;
    const char *detail;
} dfq_proto_status;
int dfq_proto_parse_status(const void *data, size_t size, dfq_proto_status *s);

/* A task announcement: a task2_t (version 2, with the success rule) or an older world's or
 * log's task_t (version 1: the maze's rule, SUCCESS_TERMINAL), told apart by the fingerprint.
 * Strings checked and pointing into the message, the arrays left in place (read them with the
 * accessors below). Only the bytes are judged here (DFQ_ERR_MALFORMED); whether the task is
 * possible is dfq_proto_task_check's. */
#define DFQ_PROTO_TASK_MAX_ACTIONS 16
#define DFQ_PROTO_TASK_MAX_EVAL_STARTS 1024
#define DFQ_PROTO_TASK_MAX_STEP_CAP 1000000
/* The largest task announcement a daemon decodes: 16 names, 3 x 1024 doubles, a few strings. */
#define DFQ_PROTO_TASK_MAX_BYTES (64 * 1024)
typedef struct dfq_proto_task {
    int64_t utime;
    int32_t type_version; /* the VERSION of the type read: 1 task_t, 2 task2_t */
    int32_t version;      /* the sender's version field */
    const char *world, *name;
    int32_t num_actions;
    const char *action_names[DFQ_PROTO_TASK_MAX_ACTIONS];
    int32_t width, height, step_cap;
    int8_t eval_mode;
    int32_t num_eval_starts, num_listed;
    const uint8_t *eval_x_be, *eval_y_be; /* num_listed big-endian doubles each */
    int64_t eval_seed;
    int32_t num_optimal;
    const uint8_t *optimal_be; /* num_optimal big-endian doubles */
    int32_t state_dim;
    const char *state_names[2];
    int8_t success;        /* DFQ_TASK2_T_SUCCESS_*; task_t's: SUCCESS_TERMINAL */
    double success_return; /* SUCCESS_RETURN's threshold; task_t's: 0 */
    const uint8_t *common; /* the encoded fields from world through state_names, which both ... */
    size_t common_size;    /* ... types share, for dfq_proto_task_same */
} dfq_proto_task;
int dfq_proto_parse_task(const void *data, size_t size, dfq_proto_task *t);
/* The fingerprint a daemon screens a message on DFQ_TASK against (dfq_daemon_accept): the
 * message's own if it is task_t's or task2_t's, else task2_t's (so it is of an unknown type). */
int64_t dfq_proto_task_hash(const void *data, size_t size);
/* NULL if the task is one the agent and trainer can serve: its type's version, 1 .. 16
 * actions with non-empty distinct names, an image size an observation_t can carry, a step
 * cap in 1 .. 1e6, a known evaluation mode with 1 .. 1024 starts (listed, finite, for
 * EVAL_AT_STATES; none listed for EVAL_SEEDED), an evaluation seed to which a start's index
 * can be added, optimal returns for every start or none, all finite, at most two state
 * names, a known success rule (SUCCESS_RETURN: a finite threshold; the others: 0); else what
 * is wrong, for the log and the status detail. */
const char *dfq_proto_task_check(const dfq_proto_task *t);
/* Evaluation start i (0 <= i < num_listed) and the optimal return of start i (0 <= i <
 * num_optimal); 0 outside. */
double dfq_proto_task_eval_x(const dfq_proto_task *t, int32_t i);
double dfq_proto_task_eval_y(const dfq_proto_task *t, int32_t i);
double dfq_proto_task_optimal(const dfq_proto_task *t, int32_t i);
/* 1 if an evaluation episode of task t (checked) that ended so (terminal, timeout: the last
 * observation's flags; ret: the sum of its rewards) is a success by the task's rule. */
int dfq_proto_task_success(const dfq_proto_task *t, int terminal, int timeout, double ret);
/* Task t's success rule in words, for logs: "terminal", "timeout", "none", "return >= R", or
 * "unknown (N)"; at most size bytes with the NUL (64 hold every rule). */
void dfq_proto_task_success_text(const dfq_proto_task *t, char *text, size_t size);
/* 1 if a and b announce the same task from the same world (every field but utime and the
 * version: a task_t is the task2_t of the same fields with SUCCESS_TERMINAL). */
int dfq_proto_task_same(const dfq_proto_task *a, const dfq_proto_task *b);
/* 1 if a and b announce the same task, from whichever worlds (as dfq_proto_task_same, the world
 * aside): a trainer learns one task from every world that serves it. */
int dfq_proto_task_same_task(const dfq_proto_task *a, const dfq_proto_task *b);
/* NULL if observation o fits task t (its image size, with exactly width x height pixels; an
 * action below num_actions or -1; its step within the cap); else what does not. */
const char *dfq_proto_task_fits(const dfq_proto_task *t, const dfq_proto_obs *o);
/* NULL if transition v (checked by dfq_proto_transition_check) fits task t: both its
 * observations (dfq_proto_task_fits) and its action; else why not. */
const char *dfq_proto_task_fits_transition(const dfq_proto_task *t, const dfq_proto_transition *v);

/* The task2_t that announces lib task `task`, seen in images of width x height, served by
 * world `world`: its evaluation starts listed (EVAL_AT_STATES, the first two state numbers),
 * its optimal returns when the task knows them, its success rule read from task->success
 * (success(1, 0) alone: SUCCESS_TERMINAL; success(0, 1) alone: SUCCESS_TIMEOUT; neither:
 * SUCCESS_NONE). The arrays live in *m; m->msg is ready to publish while *m and the task
 * live. DFQ_ERR_INVALID for a task the message cannot carry (more than two state numbers,
 * more starts or actions than allowed, a success rule none of these). */
typedef struct dfq_proto_task_message {
    dfq_task2_t msg;
    char *action_names[DFQ_PROTO_TASK_MAX_ACTIONS];
    char *state_names[2];
    double eval_x[DFQ_PROTO_TASK_MAX_EVAL_STARTS], eval_y[DFQ_PROTO_TASK_MAX_EVAL_STARTS];
    double optimal[DFQ_PROTO_TASK_MAX_EVAL_STARTS];
} dfq_proto_task_message;
int dfq_proto_task_describe(dfq_proto_task_message *m, const dfq_task *task, int width, int height,
                            const char *world);
/* The task_t (version 1) of an older world with the fields of announcement m, its arrays
 * shared with m (the success rule left out: task_t's is the maze's): what tests and seed
 * corpora send as an old world's. */
void dfq_proto_task_v1(const dfq_task2_t *m, dfq_task_t *v1);

/* Episode boundaries, the trainer's update points: a transition ends an episode if its
 * successor is terminal or a timeout; a transition whose first observation belongs to
 * another episode than its predecessor's successor, or that starts at step 0, closes the
 * predecessor's episode too (an episode the agent abandoned when the world stopped
 * answering; step 0: also when a restarted world, a resumed run's, numbers its first
 * episode as the abandoned one was). Feed the transitions
 * in sequence order; the same sequence gives the same points, live or replayed. */
typedef struct dfq_proto_bounds {
    int64_t last_seq;      /* last transition fed (0: none) */
    int64_t last_episode;  /* its successor's episode */
    int last_ended;        /* it ended an episode */
} dfq_proto_bounds;
void dfq_proto_bounds_init(dfq_proto_bounds *b);
/* Feeds transition t. *closes_previous gets 1 if t shows that the previous transition
 * (last_seq before the call) ended an abandoned episode; returns 1 if t itself ends one. */
int dfq_proto_bounds_feed(dfq_proto_bounds *b, const dfq_proto_transition *t, int *closes_previous);

#endif
