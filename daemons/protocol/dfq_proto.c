/* dfq_proto.c: message views and episode boundaries (dfq_proto.h). The byte layouts are LCM's: big-endian integers and IEEE doubles, a nested
 * type without its own fingerprint, arrays after their length fields; test_proto checks every
 * view against lcm-gen's encoders. */
#include "dfq_proto.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

#include "dfq_error.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_task_t.h"
#include "lcmtypes/dfq_transition_t.h"

/* A read cursor over untrusted bytes: every read checks the bytes left and sets bad. */
typedef struct cursor {
    const uint8_t *p;
    size_t left;
    int bad;
} cursor;

static uint64_t rd_u(cursor *c, size_t n)
{
    if (c->bad || c->left < n) {
        c->bad = 1;
        return 0;
    }
    uint64_t v = 0;
    for (size_t i = 0; i < n; i++)
        v = (v << 8) | c->p[i];
    c->p += n;
    c->left -= n;
    return v;
}

static int64_t rd_i64(cursor *c) { return (int64_t)rd_u(c, 8); }
static int32_t rd_i32(cursor *c) { return (int32_t)(uint32_t)rd_u(c, 4); }
static int8_t rd_i8(cursor *c) { return (int8_t)(uint8_t)rd_u(c, 1); }
static int rd_bool(cursor *c) { return rd_u(c, 1) != 0; }

static double rd_f64(cursor *c)
{
    uint64_t u = rd_u(c, 8);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* n bytes in place (n checked non-negative and within the buffer). */
static const uint8_t *rd_bytes(cursor *c, int64_t n)
{
    if (c->bad || n < 0 || (uint64_t)n > c->left) {
        c->bad = 1;
        return NULL;
    }
    const uint8_t *p = c->p;
    c->p += n;
    c->left -= (size_t)n;
    return p;
}

static int start(cursor *c, const void *data, size_t size, int64_t hash)
{
    c->p = data;
    c->left = data ? size : 0;
    c->bad = 0;
    return rd_u(c, 8) == (uint64_t)hash && !c->bad;
}

static int finish(const cursor *c)
{
    return !c->bad && c->left == 0 ? DFQ_OK : DFQ_ERR_MALFORMED;
}

static void rd_obs(cursor *c, dfq_proto_obs *o)
{
    o->utime = rd_i64(c);
    o->episode = rd_i64(c);
    o->step = rd_i32(c);
    o->last_action = rd_i8(c);
    o->reward = rd_f64(c);
    o->terminal = rd_bool(c);
    o->timeout = rd_bool(c);
    o->width = rd_i32(c);
    o->height = rd_i32(c);
    o->num_pixels = rd_i32(c);
    o->pixels = rd_bytes(c, o->num_pixels);
    o->noise_sigma = rd_f64(c);
    o->pixels_per_metre = rd_i32(c);
    o->has_true_state = rd_bool(c);
    o->true_x = rd_f64(c);
    o->true_y = rd_f64(c);
}

int dfq_proto_parse_observation(const void *data, size_t size, dfq_proto_obs *o)
{
    memset(o, 0, sizeof *o);
    cursor c;
    if (!start(&c, data, size, __dfq_observation_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    rd_obs(&c, o);
    return finish(&c);
}

/* The fields of a transition_t after its fingerprint (nested in fleet_transition_t too). */
static void rd_transition(cursor *c, dfq_proto_transition *t)
{
    t->utime = rd_i64(c);
    t->seq = rd_i64(c);
    rd_obs(c, &t->obs);
    t->action = rd_i8(c);
    t->reward = rd_f64(c);
    rd_obs(c, &t->next);
    t->terminal = rd_bool(c);
    t->timeout = rd_bool(c);
}

/* A string: int32 length (its NUL included, 1 .. the bytes left), the bytes, the NUL last. */
static const char *rd_string(cursor *c)
{
    int32_t len = rd_i32(c);
    const uint8_t *p = len >= 1 ? rd_bytes(c, len) : NULL;
    if (!p || p[len - 1] != 0) {
        c->bad = 1;
        return NULL;
    }
    return (const char *)p;
}

int dfq_proto_parse_transition(const void *data, size_t size, dfq_proto_transition *t)
{
    memset(t, 0, sizeof *t);
    cursor c;
    if (start(&c, data, size, __dfq_transition_t_get_hash())) {
        rd_transition(&c, t);
        t->robot_seq = t->seq;
        t->seq_offset = t->robot_seq_offset = DFQ_PROTO_TRANSITION_SEQ_OFFSET;
        return finish(&c);
    }
    if (!start(&c, data, size, __dfq_fleet_transition_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    (void)rd_i64(&c); /* the sender's time: the transition's own is kept */
    t->version = rd_i32(&c);
    t->robot = rd_string(&c);
    t->robot_seq_offset = size - c.left;
    t->robot_seq = rd_i64(&c);
    t->seq_offset = size - c.left + 8;
    rd_transition(&c, t);
    int rc = finish(&c);
    if (rc)
        memset(t, 0, sizeof *t);
    return rc;
}

size_t dfq_proto_fleet_robot_seq_offset(const char *robot)
{
    return 8 + 8 + 4 + 4 + strlen(robot) + 1; /* fingerprint, utime, version, the string */
}

const char *dfq_proto_robot_name_check(const char *robot)
{
    size_t n = robot ? strlen(robot) : 0;
    if (n < 1 || n > DFQ_PROTO_ROBOT_NAME_MAX)
        return "a robot's name must have 1 to 63 characters";
    for (size_t i = 0; i < n; i++)
        if (robot[i] <= ' ' || robot[i] > '~')
            return "a robot's name must be printable, without blanks";
    return NULL;
}

static const char *obs_check(const dfq_proto_obs *o, size_t pixels)
{
    if (o->num_pixels < 0 || (size_t)o->num_pixels != pixels)
        return "an image of the wrong size";
    if (o->width < 1 || o->height < 1 || (int64_t)o->width * o->height != o->num_pixels)
        return "width x height is not the pixel count";
    return NULL;
}

const char *dfq_proto_transition_check(const dfq_proto_transition *t, size_t pixels)
{
    const char *why;
    if (t->robot) {
        if (t->version != DFQ_FLEET_TRANSITION_T_VERSION)
            return "an unknown version of fleet_transition_t";
        if ((why = dfq_proto_robot_name_check(t->robot)))
            return why;
        if (t->robot_seq < 1)
            return "robot sequence number below 1";
        if (t->seq < 0)
            return "negative sequence number";
    } else if (t->seq < 1) {
        return "sequence number below 1";
    }
    if ((why = obs_check(&t->obs, pixels)) || (why = obs_check(&t->next, pixels)))
        return why;
    if (t->action < 0 || t->action >= DFQ_PROTO_TASK_MAX_ACTIONS)
        return "action outside 0..15"; /* the task's own number: dfq_proto_task_fits_transition */
    if (!isfinite(t->reward))
        return "reward not finite";
    if (t->obs.terminal || t->obs.timeout)
        return "the first observation already ended its episode";
    return NULL;
}

int dfq_proto_parse_model(const void *data, size_t size, dfq_proto_model *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_model_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->generation = rd_i64(&c);
    m->num_observations = rd_i64(&c);
    m->size = rd_i32(&c);
    if (m->size > DFQ_MODEL_T_MAX_SIZE)
        return DFQ_ERR_MALFORMED;
    m->data = rd_bytes(&c, m->size);
    m->checksum = rd_i64(&c);
    return finish(&c);
}

int dfq_proto_parse_chunk(const void *data, size_t size, dfq_proto_chunk *k)
{
    memset(k, 0, sizeof *k);
    cursor c;
    if (!start(&c, data, size, __dfq_model_chunk_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    k->utime = rd_i64(&c);
    k->model_id = rd_i64(&c);
    k->model_size = rd_i32(&c);
    k->model_checksum = rd_i64(&c);
    k->offset = rd_i32(&c);
    k->size = rd_i32(&c);
    if (k->size < 1 || k->size > DFQ_MODEL_CHUNK_T_MAX_DATA || k->model_size < 1 ||
        k->model_size > DFQ_MODEL_CHUNK_T_MAX_MODEL || k->offset < 0 ||
        (int64_t)k->offset + k->size > k->model_size || k->model_id < 1)
        return DFQ_ERR_MALFORMED;
    k->data = rd_bytes(&c, k->size);
    return finish(&c);
}

int dfq_proto_parse_evaluation(const void *data, size_t size, dfq_proto_evaluation *e)
{
    memset(e, 0, sizeof *e);
    cursor c;
    if (!start(&c, data, size, __dfq_evaluation_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    e->utime = rd_i64(&c);
    e->episode = rd_i64(&c);
    e->mean_reward = rd_f64(&c);
    e->successes = rd_i32(&c);
    e->optimal = rd_i32(&c);
    e->num_starts = rd_i32(&c);
    if (e->num_starts < 0 || e->num_starts > 1024)
        return DFQ_ERR_MALFORMED;
    e->steps_be = rd_bytes(&c, (int64_t)e->num_starts * 4);
    e->model_id = rd_i64(&c);
    e->generation = rd_i32(&c);
    e->num_observations = rd_i64(&c);
    e->num_transitions = rd_i64(&c);
    e->fqi_iterations = rd_i32(&c);
    return finish(&c);
}

int32_t dfq_proto_evaluation_steps(const dfq_proto_evaluation *e, int32_t i)
{
    if (i < 0 || i >= e->num_starts)
        return 0;
    cursor c = {e->steps_be + 4 * (size_t)i, 4, 0};
    return rd_i32(&c);
}

int dfq_proto_parse_action(const void *data, size_t size, dfq_action_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_action_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->episode = rd_i64(&c);
    m->step = rd_i32(&c);
    m->action = rd_i8(&c);
    return finish(&c);
}

int dfq_proto_parse_control(const void *data, size_t size, dfq_episode_control_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_episode_control_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->episode = rd_i64(&c);
    m->mode = rd_i8(&c);
    m->x = rd_f64(&c);
    m->y = rd_f64(&c);
    m->reseed = (int8_t)rd_bool(&c);
    m->seed = rd_i64(&c);
    return finish(&c);
}

int dfq_proto_parse_drawn(const void *data, size_t size, dfq_drawn_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_drawn_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->frame = rd_i64(&c);
    m->episode = rd_i64(&c);
    m->step = rd_i32(&c);
    m->last_action = rd_i8(&c);
    m->reward = rd_f64(&c);
    m->terminal = (int8_t)rd_bool(&c);
    m->timeout = (int8_t)rd_bool(&c);
    m->screen_width = rd_i32(&c);
    m->screen_height = rd_i32(&c);
    m->pixels_per_metre = rd_i32(&c);
    m->has_true_state = (int8_t)rd_bool(&c);
    m->true_x = rd_f64(&c);
    m->true_y = rd_f64(&c);
    return finish(&c);
}

int dfq_proto_parse_trainer_state(const void *data, size_t size, dfq_trainer_state_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_trainer_state_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->stored_seq = rd_i64(&c);
    m->model_id = rd_i64(&c);
    m->model_seq = rd_i64(&c);
    m->model_size = rd_i32(&c);
    m->model_checksum = rd_i64(&c);
    m->generation = rd_i32(&c);
    m->num_observations = rd_i64(&c);
    m->fqi_iterations = rd_i32(&c);
    m->training = (int8_t)rd_bool(&c);
    m->pending_seq = rd_i64(&c);
    return finish(&c);
}

int dfq_proto_parse_robot_ack(const void *data, size_t size, dfq_proto_robot_ack *a)
{
    memset(a, 0, sizeof *a);
    cursor c;
    if (!start(&c, data, size, __dfq_robot_ack_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    a->utime = rd_i64(&c);
    a->version = rd_i32(&c);
    a->model_id = rd_i64(&c);
    a->num_robots = rd_i32(&c);
    if (a->num_robots < 0 || a->num_robots > DFQ_ROBOT_ACK_T_MAX_ROBOTS) {
        memset(a, 0, sizeof *a);
        return DFQ_ERR_MALFORMED;
    }
    for (int32_t i = 0; i < a->num_robots; i++)
        a->robots[i] = rd_string(&c);
    a->stored_be = rd_bytes(&c, (int64_t)a->num_robots * 8);
    a->model_seq_be = rd_bytes(&c, (int64_t)a->num_robots * 8);
    int rc = finish(&c);
    if (rc)
        memset(a, 0, sizeof *a);
    return rc;
}

static int64_t be_i64(const uint8_t *p, int32_t i)
{
    cursor c = {p + 8 * (size_t)i, 8, 0};
    return rd_i64(&c);
}

int64_t dfq_proto_robot_ack_stored(const dfq_proto_robot_ack *a, int32_t i)
{
    return i >= 0 && i < a->num_robots ? be_i64(a->stored_be, i) : 0;
}

int64_t dfq_proto_robot_ack_model_seq(const dfq_proto_robot_ack *a, int32_t i)
{
    return i >= 0 && i < a->num_robots ? be_i64(a->model_seq_be, i) : 0;
}

const char *dfq_proto_robot_ack_check(const dfq_proto_robot_ack *a)
{
    if (a->version != DFQ_ROBOT_ACK_T_VERSION)
        return "an unknown version of robot_ack_t";
    if (a->model_id < 0)
        return "a negative model id";
    for (int32_t i = 0; i < a->num_robots; i++) {
        const char *why = dfq_proto_robot_name_check(a->robots[i]);
        if (why)
            return why;
        for (int32_t k = 0; k < i; k++)
            if (!strcmp(a->robots[k], a->robots[i]))
                return "a robot listed twice";
        int64_t stored = dfq_proto_robot_ack_stored(a, i), covered = dfq_proto_robot_ack_model_seq(a, i);
        if (stored < 0 || covered < 0 || covered > stored)
            return "a robot's counts are not 0 <= model_seq <= stored_seq";
    }
    return NULL;
}

int32_t dfq_proto_robot_ack_find(const dfq_proto_robot_ack *a, const char *robot)
{
    for (int32_t i = 0; i < a->num_robots; i++)
        if (!strcmp(a->robots[i], robot))
            return i;
    return -1;
}

int dfq_proto_parse_model_request(const void *data, size_t size, dfq_model_request_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_model_request_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->model_id = rd_i64(&c);
    m->offset = rd_i32(&c);
    m->length = rd_i32(&c);
    return finish(&c);
}

int dfq_proto_parse_update(const void *data, size_t size, dfq_update_t *m)
{
    memset(m, 0, sizeof *m);
    cursor c;
    if (!start(&c, data, size, __dfq_update_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    m->utime = rd_i64(&c);
    m->update = rd_i64(&c);
    m->seq = rd_i64(&c);
    m->model_id = rd_i64(&c);
    m->generation = rd_i32(&c);
    m->trained = (int8_t)rd_bool(&c);
    m->kept_previous = (int8_t)rd_bool(&c);
    m->transferred = (int8_t)rd_bool(&c);
    m->num_observations = rd_i64(&c);
    m->fqi_iterations = rd_i32(&c);
    m->seconds_train = rd_f64(&c);
    m->seconds_encode = rd_f64(&c);
    m->seconds_fqi = rd_f64(&c);
    m->seconds_total = rd_f64(&c);
    m->reconstruction_error = rd_f64(&c);
    return finish(&c);
}

int dfq_proto_parse_status_request(const void *data, size_t size, dfq_proto_status_request *r)
{
    memset(r, 0, sizeof *r);
    cursor c;
    if (!start(&c, data, size, __dfq_status_request_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    r->utime = rd_i64(&c);
    r->daemon = rd_string(&c);
    r->request_id = rd_i64(&c);
    int rc = finish(&c);
    if (rc)
        memset(r, 0, sizeof *r);
    return rc;
}

int dfq_proto_parse_status(const void *data, size_t size, dfq_proto_status *s)
{
    memset(s, 0, sizeof *s);
    cursor c;
    if (!start(&c, data, size, __dfq_status_t_get_hash()))
        return DFQ_ERR_MALFORMED;
    s->utime = rd_i64(&c);
    s->daemon = rd_string(&c);
    s->request_id = rd_i64(&c);
    s->pid = rd_i32(&c);
    s->uptime_us = rd_i64(&c);
    s->received = rd_i64(&c);
    s->published = rd_i64(&c);
    s->dropped_malformed = rd_i64(&c);
    s->dropped_oversized = rd_i64(&c);
    s->dropped_out_of_sequence = rd_i64(&c);
    s->unknown = rd_i64(&c);
    s->episode = rd_i64(&c);
    s->step = rd_i32(&c);
    s->detail = rd_string(&c);
    int rc = finish(&c);
    if (rc)
        memset(s, 0, sizeof *s);
    return rc;
}

/* ---- task announcements ---------------------------------------------------------------- */

/* Up to max strings of an array of n (n checked in 0 .. max first). */
static void rd_strings(cursor *c, int32_t n, int32_t max, const char **out)
{
    if (n < 0 || n > max) {
        c->bad = 1;
        return;
    }
    for (int32_t i = 0; i < n; i++)
        out[i] = rd_string(c);
}

/* n big-endian doubles in place (n checked in 0 .. max). */
static const uint8_t *rd_doubles(cursor *c, int32_t n, int32_t max)
{
    if (n < 0 || n > max) {
        c->bad = 1;
        return NULL;
    }
    return rd_bytes(c, (int64_t)n * 8);
}

int dfq_proto_parse_task(const void *data, size_t size, dfq_proto_task *t)
{
    memset(t, 0, sizeof *t);
    cursor c;
    if (start(&c, data, size, __dfq_task2_t_get_hash()))
        t->type_version = DFQ_TASK2_T_VERSION;
    else if (start(&c, data, size, __dfq_task_t_get_hash()))
        t->type_version = DFQ_TASK_T_VERSION;
    else
        return DFQ_ERR_MALFORMED;
    t->utime = rd_i64(&c);
    t->version = rd_i32(&c);
    t->common = c.p;
    t->world = rd_string(&c);
    t->name = rd_string(&c);
    t->num_actions = rd_i32(&c);
    rd_strings(&c, t->num_actions, DFQ_PROTO_TASK_MAX_ACTIONS, t->action_names);
    t->width = rd_i32(&c);
    t->height = rd_i32(&c);
    t->step_cap = rd_i32(&c);
    t->eval_mode = rd_i8(&c);
    t->num_eval_starts = rd_i32(&c);
    t->num_listed = rd_i32(&c);
    t->eval_x_be = rd_doubles(&c, t->num_listed, DFQ_PROTO_TASK_MAX_EVAL_STARTS);
    t->eval_y_be = rd_doubles(&c, t->num_listed, DFQ_PROTO_TASK_MAX_EVAL_STARTS);
    t->eval_seed = rd_i64(&c);
    t->num_optimal = rd_i32(&c);
    t->optimal_be = rd_doubles(&c, t->num_optimal, DFQ_PROTO_TASK_MAX_EVAL_STARTS);
    t->state_dim = rd_i32(&c);
    rd_strings(&c, t->state_dim, 2, t->state_names);
    t->common_size = c.bad ? 0 : (size_t)(c.p - t->common);
    t->success = DFQ_TASK2_T_SUCCESS_TERMINAL; /* task_t's rule: the maze's */
    if (t->type_version == DFQ_TASK2_T_VERSION) {
        t->success = rd_i8(&c);
        t->success_return = rd_f64(&c);
    }
    int rc = finish(&c);
    if (rc)
        memset(t, 0, sizeof *t);
    return rc;
}

int64_t dfq_proto_task_hash(const void *data, size_t size)
{
    cursor c;
    if (start(&c, data, size, __dfq_task_t_get_hash()))
        return __dfq_task_t_get_hash();
    return __dfq_task2_t_get_hash();
}

static double double_at(const uint8_t *be, int32_t n, int32_t i)
{
    if (!be || i < 0 || i >= n)
        return 0;
    cursor c = {be + 8 * (size_t)i, 8, 0};
    return rd_f64(&c);
}

double dfq_proto_task_eval_x(const dfq_proto_task *t, int32_t i)
{
    return double_at(t->eval_x_be, t->num_listed, i);
}

double dfq_proto_task_eval_y(const dfq_proto_task *t, int32_t i)
{
    return double_at(t->eval_y_be, t->num_listed, i);
}

double dfq_proto_task_optimal(const dfq_proto_task *t, int32_t i)
{
    return double_at(t->optimal_be, t->num_optimal, i);
}

static const char *check_names(const char *const *names, int32_t n)
{
    for (int32_t i = 0; i < n; i++) {
        if (!names[i][0])
            return "an empty name";
        for (int32_t j = 0; j < i; j++)
            if (!strcmp(names[i], names[j]))
                return "two actions of the same name";
    }
    return NULL;
}

static const char *check_eval_starts(const dfq_proto_task *t)
{
    if (t->eval_mode != DFQ_TASK_T_EVAL_AT_STATES && t->eval_mode != DFQ_TASK_T_EVAL_SEEDED)
        return "unknown evaluation mode";
    if (t->num_eval_starts < 1 || t->num_eval_starts > DFQ_PROTO_TASK_MAX_EVAL_STARTS)
        return "evaluation starts not in 1 .. 1024";
    if (t->num_listed != (t->eval_mode == DFQ_TASK_T_EVAL_AT_STATES ? t->num_eval_starts : 0))
        return "listed evaluation starts disagree with their count and mode";
    if (t->eval_seed < 0 || t->eval_seed > INT64_MAX - DFQ_PROTO_TASK_MAX_EVAL_STARTS)
        return "evaluation seed not in 0 .. 2^63 - 1025 (eval_seed + i must not overflow)";
    if (t->num_optimal != 0 && t->num_optimal != t->num_eval_starts)
        return "optimal returns for some evaluation starts only";
    for (int32_t i = 0; i < t->num_listed; i++)
        if (!isfinite(dfq_proto_task_eval_x(t, i)) || !isfinite(dfq_proto_task_eval_y(t, i)))
            return "an evaluation start that is not finite";
    for (int32_t i = 0; i < t->num_optimal; i++)
        if (!isfinite(dfq_proto_task_optimal(t, i)))
            return "an optimal return that is not finite";
    return NULL;
}

static const char *success_name(int rule);

static const char *check_success(const dfq_proto_task *t)
{
    if (!success_name(t->success))
        return "unknown success rule";
    if (t->success == DFQ_TASK2_T_SUCCESS_RETURN && !isfinite(t->success_return))
        return "a success return that is not finite";
    if (t->success != DFQ_TASK2_T_SUCCESS_RETURN && t->success_return != 0)
        return "a success return with a rule other than SUCCESS_RETURN";
    return NULL;
}

const char *dfq_proto_task_check(const dfq_proto_task *t)
{
    if (t->version != t->type_version)
        return "unknown version of the task announcement (task_t: 1, task2_t: 2)";
    if (!t->world || !t->world[0] || !t->name || !t->name[0])
        return "no world or task name";
    if (t->num_actions < 1 || t->num_actions > DFQ_PROTO_TASK_MAX_ACTIONS)
        return "number of actions not in 1 .. 16";
    const char *why = check_names(t->action_names, t->num_actions);
    if (why)
        return why;
    if (t->width < 1 || t->height < 1 || t->width > DFQ_OBSERVATION_T_MAX_SIDE ||
        t->height > DFQ_OBSERVATION_T_MAX_SIDE ||
        (int64_t)t->width * t->height > DFQ_OBSERVATION_T_MAX_PIXELS)
        return "an image size no observation can carry";
    if (t->step_cap < 1 || t->step_cap > DFQ_PROTO_TASK_MAX_STEP_CAP)
        return "step cap not in 1 .. 1000000";
    if (t->state_dim < 0 || t->state_dim > 2)
        return "more than two state names";
    why = check_eval_starts(t);
    return why ? why : check_success(t);
}

int dfq_proto_task_success(const dfq_proto_task *t, int terminal, int timeout, double ret)
{
    switch (t->success) {
    case DFQ_TASK2_T_SUCCESS_TERMINAL: return terminal != 0;
    case DFQ_TASK2_T_SUCCESS_TIMEOUT: return !terminal && timeout;
    case DFQ_TASK2_T_SUCCESS_RETURN: return ret >= t->success_return;
    default: return 0; /* SUCCESS_NONE (an unknown rule never passes dfq_proto_task_check) */
    }
}

/* The name of success rule `rule`; NULL if unknown. */
static const char *success_name(int rule)
{
    static const char *const names[] = {"terminal", "timeout", "none", "return"};
    return rule >= 0 && rule < (int)(sizeof names / sizeof names[0]) ? names[rule] : NULL;
}

void dfq_proto_task_success_text(const dfq_proto_task *t, char *text, size_t size)
{
    const char *name = success_name(t->success);
    if (!name)
        snprintf(text, size, "unknown (%d)", t->success);
    else if (t->success == DFQ_TASK2_T_SUCCESS_RETURN)
        snprintf(text, size, "%s >= %g", name, t->success_return);
    else
        snprintf(text, size, "%s", name);
}

/* The shared fields of a and b from byte `skip_a`, `skip_b` of each on, and their success rules. */
static int same_from(const dfq_proto_task *a, size_t skip_a, const dfq_proto_task *b, size_t skip_b)
{
    return a->common && b->common && skip_a <= a->common_size && skip_b <= b->common_size &&
           a->common_size - skip_a == b->common_size - skip_b &&
           !memcmp(a->common + skip_a, b->common + skip_b, a->common_size - skip_a) && a->success == b->success &&
           !memcmp(&a->success_return, &b->success_return, sizeof a->success_return);
}

int dfq_proto_task_same(const dfq_proto_task *a, const dfq_proto_task *b)
{
    return same_from(a, 0, b, 0);
}

int dfq_proto_task_same_task(const dfq_proto_task *a, const dfq_proto_task *b)
{
    /* after the world's string (a parsed view: it is there) */
    return a->common && b->common && same_from(a, 4 + strlen(a->world) + 1, b, 4 + strlen(b->world) + 1);
}

const char *dfq_proto_task_fits_transition(const dfq_proto_task *t, const dfq_proto_transition *v)
{
    const char *why = dfq_proto_task_fits(t, &v->obs);
    if (!why)
        why = dfq_proto_task_fits(t, &v->next);
    if (!why && v->action >= t->num_actions)
        why = "an action the task does not have";
    return why;
}

const char *dfq_proto_task_fits(const dfq_proto_task *t, const dfq_proto_obs *o)
{
    if (o->width != t->width || o->height != t->height)
        return "an image size other than the task's";
    const char *why = obs_check(o, (size_t)t->width * (size_t)t->height);
    if (why)
        return why;
    if (o->last_action < -1 || o->last_action >= t->num_actions)
        return "an action the task does not have";
    if (o->step < 0 || o->step > t->step_cap)
        return "a step beyond the task's cap";
    return NULL;
}

/* The success rule of lib task `task` (its success function asked about both ends of an
 * episode), or -1 if none of the announcement's. */
static int success_rule(const dfq_task *task)
{
    int at_terminal = task->success(task, 1, 0) != 0, at_timeout = task->success(task, 0, 1) != 0;
    if (at_terminal && at_timeout)
        return -1;
    return at_terminal ? DFQ_TASK2_T_SUCCESS_TERMINAL
                       : at_timeout ? DFQ_TASK2_T_SUCCESS_TIMEOUT : DFQ_TASK2_T_SUCCESS_NONE;
}

int dfq_proto_task_describe(dfq_proto_task_message *m, const dfq_task *task, int width, int height,
                            const char *world)
{
    memset(m, 0, sizeof *m);
    int rule = success_rule(task);
    if (task->state_dim > 2 || task->num_actions > DFQ_PROTO_TASK_MAX_ACTIONS ||
        task->num_eval_starts > DFQ_PROTO_TASK_MAX_EVAL_STARTS || rule < 0)
        return DFQ_ERR_INVALID;
    dfq_task2_t *t = &m->msg;
    t->version = DFQ_TASK2_T_VERSION;
    t->world = (char *)world; /* lcm-gen's types are not const; encoding only reads them */
    t->name = (char *)task->name;
    t->num_actions = task->num_actions;
    for (int i = 0; i < task->num_actions; i++)
        m->action_names[i] = (char *)task->action_names[i];
    t->action_names = m->action_names;
    t->width = width;
    t->height = height;
    t->step_cap = task->step_cap;
    t->eval_mode = DFQ_TASK_T_EVAL_AT_STATES;
    t->num_eval_starts = t->num_listed = task->num_eval_starts;
    for (int i = 0; i < task->num_eval_starts; i++) {
        dfq_task_state s = {{0}};
        task->eval_start(task, i, &s);
        m->eval_x[i] = s.v[0];
        m->eval_y[i] = task->state_dim > 1 ? s.v[1] : 0;
        if (task->optimal_return)
            m->optimal[i] = task->optimal_return(task, i);
    }
    t->eval_x = m->eval_x;
    t->eval_y = m->eval_y;
    t->num_optimal = task->optimal_return ? task->num_eval_starts : 0;
    t->optimal_returns = m->optimal;
    t->state_dim = task->state_dim;
    for (int i = 0; i < task->state_dim; i++)
        m->state_names[i] = (char *)task->state_names[i];
    t->state_names = m->state_names;
    t->success = (int8_t)rule;
    return DFQ_OK;
}

void dfq_proto_task_v1(const dfq_task2_t *m, dfq_task_t *v1)
{
    *v1 = (dfq_task_t){.utime = m->utime, .version = DFQ_TASK_T_VERSION, .world = m->world, .name = m->name,
                       .num_actions = m->num_actions, .action_names = m->action_names, .width = m->width,
                       .height = m->height, .step_cap = m->step_cap, .eval_mode = m->eval_mode,
                       .num_eval_starts = m->num_eval_starts, .num_listed = m->num_listed, .eval_x = m->eval_x,
                       .eval_y = m->eval_y, .eval_seed = m->eval_seed, .num_optimal = m->num_optimal,
                       .optimal_returns = m->optimal_returns, .state_dim = m->state_dim,
                       .state_names = m->state_names};
}

void dfq_proto_bounds_init(dfq_proto_bounds *b)
{
    memset(b, 0, sizeof *b);
    b->last_ended = 1;
}

int dfq_proto_bounds_feed(dfq_proto_bounds *b, const dfq_proto_transition *t, int *closes_previous)
{
    *closes_previous = b->last_seq > 0 && !b->last_ended && (t->obs.episode != b->last_episode || t->obs.step == 0);
    b->last_seq = t->seq;
    b->last_episode = t->next.episode;
    b->last_ended = t->terminal || t->timeout;
    return b->last_ended;
}
