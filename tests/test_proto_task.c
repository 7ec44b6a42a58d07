/* test_proto_task.c: the task announcement (task2_t, and the task_t of older worlds and logs;
 * daemons/protocol/dfq_proto): the maze and the slot car described from lib's task tables,
 * encoded by lcm-gen and read back through the view field by field, their success rules
 * (the maze's terminal, the slot car's timeout) with them; a task_t read as the maze's rule
 * and as the same task as its task2_t; every truncation and a trailing byte refused; every
 * kind of impossible task (an unknown success rule among them) refused by
 * dfq_proto_task_check with a reason; a change of task seen (and the same task from another
 * world told apart from it); observations and transitions that do not fit the task
 * refused. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_error.h"
#include "dfq_proto.h"
#include "dfq_slotcar.h"
#include "dfq_task.h"

static dfq_proto_task_message message; /* large: 24 KiB of start states */
static uint8_t bytes[65536];

static size_t encode(const dfq_task2_t *t)
{
    int size = dfq_task2_t_encoded_size(t);
    ck_assert_int_gt(size, 0);
    ck_assert_int_le(size, (int)sizeof bytes);
    ck_assert_int_eq(dfq_task2_t_encode(bytes, 0, size, t), size);
    return (size_t)size;
}

/* The task_t an older world sends with the fields of t. */
static size_t encode_v1(const dfq_task2_t *t)
{
    dfq_task_t v1;
    dfq_proto_task_v1(t, &v1);
    int size = dfq_task_t_encoded_size(&v1);
    ck_assert_int_gt(size, 0);
    ck_assert_int_le(size, (int)sizeof bytes);
    ck_assert_int_eq(dfq_task_t_encode(bytes, 0, size, &v1), size);
    return (size_t)size;
}

START_TEST(maze_announced_and_read_back)
{
    const dfq_task *maze = dfq_task_maze();
    ck_assert_int_eq(dfq_proto_task_describe(&message, maze, 30, 30, "render"), DFQ_OK);
    size_t size = encode(&message.msg);
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size, &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert_str_eq(t.world, "render");
    ck_assert_str_eq(t.name, maze->name);
    ck_assert_int_eq(t.num_actions, 4);
    for (int i = 0; i < 4; i++)
        ck_assert_str_eq(t.action_names[i], maze->action_names[i]);
    ck_assert_int_eq(t.width, 30);
    ck_assert_int_eq(t.height, 30);
    ck_assert_int_eq(t.step_cap, 20);
    ck_assert_int_eq(t.eval_mode, DFQ_TASK_T_EVAL_AT_STATES);
    ck_assert_int_eq(t.num_eval_starts, 30);
    ck_assert_int_eq(t.num_optimal, 30);
    double optimal_sum = 0;
    for (int i = 0; i < 30; i++) {
        dfq_task_state s;
        maze->eval_start(maze, i, &s);
        ck_assert(dfq_proto_task_eval_x(&t, i) == s.v[0]);
        ck_assert(dfq_proto_task_eval_y(&t, i) == s.v[1]);
        ck_assert(dfq_proto_task_optimal(&t, i) == maze->optimal_return(maze, i));
        optimal_sum += dfq_proto_task_optimal(&t, i);
    }
    ck_assert(fabs(optimal_sum / 30 - (-5.1)) < 1e-9); /* the paper's optimum, -5.1 */
    ck_assert(dfq_proto_task_eval_x(&t, 30) == 0 && dfq_proto_task_optimal(&t, -1) == 0);
    ck_assert_int_eq(t.state_dim, 2);
    ck_assert_int_eq(t.type_version, 2);
    ck_assert_int_eq(t.success, DFQ_TASK2_T_SUCCESS_TERMINAL); /* maze_success: the goal */
    ck_assert(t.success_return == 0);
    ck_assert_int_eq(dfq_proto_task_success(&t, 1, 0, -3), 1);
    ck_assert_int_eq(dfq_proto_task_success(&t, 0, 1, -20), 0);
    ck_assert_int_eq(dfq_proto_task_same(&t, &t), 1);
    for (size_t n = 0; n < size; n++) /* every truncation */
        ck_assert_int_eq(dfq_proto_parse_task(bytes, n, &t), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size + 1, &t), DFQ_ERR_MALFORMED);
    bytes[0] ^= 1; /* another type's fingerprint */
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size, &t), DFQ_ERR_MALFORMED);
}
END_TEST

START_TEST(slot_car_announced)
{
    const dfq_task *car = dfq_task_slotcar();
    ck_assert_int_eq(dfq_proto_task_describe(&message, car, DFQ_SLOTCAR_IMAGE_WIDTH,
                                             DFQ_SLOTCAR_IMAGE_HEIGHT, "track"), DFQ_OK);
    size_t size = encode(&message.msg);
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size, &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert_int_eq(t.num_actions, car->num_actions);
    ck_assert_int_eq(t.num_eval_starts, car->num_eval_starts);
    ck_assert_int_eq(t.num_optimal, car->optimal_return ? car->num_eval_starts : 0);
    ck_assert_int_eq(t.width, DFQ_SLOTCAR_IMAGE_WIDTH);
    ck_assert_int_eq(t.success, DFQ_TASK2_T_SUCCESS_TIMEOUT); /* car_success: stayed on the track */
    for (int terminal = 0; terminal < 2; terminal++)
        for (int timeout = 0; timeout < 2; timeout++)
            ck_assert_int_eq(dfq_proto_task_success(&t, terminal, timeout, -1),
                             car->success(car, terminal, timeout));
    char text[64];
    dfq_proto_task_success_text(&t, text, sizeof text);
    ck_assert_str_eq(text, "timeout");
}
END_TEST

/* An older world's task_t: read as the maze's rule, and as the same task as its task2_t. */
START_TEST(task_t_is_the_maze_rule)
{
    static uint8_t v2[65536];
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_slotcar(), DFQ_SLOTCAR_IMAGE_WIDTH,
                                             DFQ_SLOTCAR_IMAGE_HEIGHT, "track"), DFQ_OK);
    size_t n2 = encode(&message.msg);
    memcpy(v2, bytes, n2);
    size_t size = encode_v1(&message.msg);
    ck_assert_uint_eq(size + 9, n2); /* the rule (1 byte) and its threshold (8) */
    dfq_proto_task t, car;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size, &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert_int_eq(t.type_version, 1);
    ck_assert_int_eq(t.version, 1);
    ck_assert_str_eq(t.world, "track");
    ck_assert_int_eq(t.num_eval_starts, dfq_task_slotcar()->num_eval_starts);
    ck_assert_int_eq(t.success, DFQ_TASK2_T_SUCCESS_TERMINAL);
    ck_assert_int_eq(dfq_proto_task_success(&t, 1, 0, 0), 1);
    ck_assert_int_eq(dfq_proto_task_success(&t, 0, 1, 0), 0);
    ck_assert_int_eq(dfq_proto_task_hash(bytes, size), __dfq_task_t_get_hash());
    ck_assert_int_eq(dfq_proto_parse_task(v2, n2, &car), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_hash(v2, n2), __dfq_task2_t_get_hash());
    ck_assert_int_eq(dfq_proto_task_same(&t, &car), 0); /* the rules differ */
    ck_assert_int_eq(dfq_proto_task_same_task(&t, &car), 0);
    message.msg.success = DFQ_TASK2_T_SUCCESS_TERMINAL; /* the slot car with the maze's rule */
    n2 = (size_t)dfq_task2_t_encode(v2, 0, (int)sizeof v2, &message.msg);
    ck_assert_int_eq(dfq_proto_parse_task(v2, n2, &car), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&t, &car), 1);
    ck_assert_int_eq(dfq_proto_task_same_task(&car, &t), 1);
    size = encode_v1(&message.msg);
    for (size_t n = 0; n < size; n++) /* every truncation */
        ck_assert_int_eq(dfq_proto_parse_task(bytes, n, &t), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size + 1, &t), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size + 9, &t), DFQ_ERR_MALFORMED); /* v2's tail */
    ck_assert_int_eq(dfq_proto_task_hash(bytes, 7), __dfq_task2_t_get_hash()); /* no fingerprint: v2's */
    bytes[7] ^= 1;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, size, &t), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_task_hash(bytes, size), __dfq_task2_t_get_hash());
}
END_TEST

/* The return rule: a success is an episode whose return reaches the threshold. */
START_TEST(return_rule)
{
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_maze(), 30, 30, "gym"), DFQ_OK);
    message.msg.success = DFQ_TASK2_T_SUCCESS_RETURN;
    message.msg.success_return = -7.5;
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert_int_eq(dfq_proto_task_success(&t, 0, 1, -7.5), 1);
    ck_assert_int_eq(dfq_proto_task_success(&t, 1, 0, -7.6), 0);
    char text[64];
    dfq_proto_task_success_text(&t, text, sizeof text);
    ck_assert_str_eq(text, "return >= -7.5");
    message.msg.success = DFQ_TASK2_T_SUCCESS_NONE;
    message.msg.success_return = 0;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert_int_eq(dfq_proto_task_success(&t, 1, 0, 0) + dfq_proto_task_success(&t, 0, 1, 0), 0);
    t.success = 9; /* a view nobody checked */
    dfq_proto_task_success_text(&t, text, sizeof text);
    ck_assert_str_eq(text, "unknown (9)");
}
END_TEST

/* The maze's announcement with one field spoilt by `spoil`; the reason it is refused. */
static const char *refused(void (*spoil)(dfq_task2_t *))
{
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_maze(), 30, 30, "render"), DFQ_OK);
    spoil(&message.msg);
    size_t size = encode(&message.msg);
    static dfq_proto_task t;
    int rc = dfq_proto_parse_task(bytes, size, &t);
    if (rc)
        return "malformed";
    return dfq_proto_task_check(&t);
}

static char *many_names[17] = {"a", "b", "c", "d", "e", "f", "g", "h", "i",
                               "j", "k", "l", "m", "n", "o", "p", "q"};
static double many_starts[1025];

static void no_actions(dfq_task2_t *t) { t->num_actions = 0; }
static void seventeen_actions(dfq_task2_t *t) { t->num_actions = 17, t->action_names = many_names; }
static void same_names(dfq_task2_t *t) { t->action_names[1] = t->action_names[0]; }
static void empty_name(dfq_task2_t *t) { t->action_names[2] = ""; }
static void no_width(dfq_task2_t *t) { t->width = 0; }
static void too_wide(dfq_task2_t *t) { t->width = 4097; }
static void too_many_pixels(dfq_task2_t *t) { t->width = 4096, t->height = 2048; }
static void no_step_cap(dfq_task2_t *t) { t->step_cap = 0; }
static void unknown_mode(dfq_task2_t *t) { t->eval_mode = 7; }
static void no_starts(dfq_task2_t *t) { t->num_eval_starts = 0, t->num_listed = 0, t->num_optimal = 0; }
static void too_many_starts(dfq_task2_t *t)
{
    t->num_eval_starts = t->num_listed = 1025;
    t->eval_x = t->eval_y = many_starts;
    t->num_optimal = 0;
}
static void listed_but_seeded(dfq_task2_t *t) { t->eval_mode = DFQ_TASK_T_EVAL_SEEDED; }
static void fewer_listed(dfq_task2_t *t) { t->num_listed = 29; }
static void start_not_finite(dfq_task2_t *t) { t->eval_x[3] = NAN; }
static void some_optima(dfq_task2_t *t) { t->num_optimal = 12; }
static void optimum_not_finite(dfq_task2_t *t) { t->optimal_returns[0] = INFINITY; }
static void next_version(dfq_task2_t *t) { t->version = 3; }
static void first_version(dfq_task2_t *t) { t->version = 1; } /* task_t's, in a task2_t */
static void unknown_rule(dfq_task2_t *t) { t->success = 4; }
static void negative_rule(dfq_task2_t *t) { t->success = -1; }
static void return_not_finite(dfq_task2_t *t) { t->success = DFQ_TASK2_T_SUCCESS_RETURN, t->success_return = NAN; }
static void threshold_without_rule(dfq_task2_t *t) { t->success_return = -5; }
static void no_world(dfq_task2_t *t) { t->world = ""; }
static void three_state_names(dfq_task2_t *t) { t->state_dim = 3, t->state_names = many_names; }
static void seed_overflows(dfq_task2_t *t) { t->eval_seed = INT64_MAX - 3; }
static void negative_seed(dfq_task2_t *t) { t->eval_seed = -1; }

START_TEST(impossible_tasks_refused)
{
    void (*spoils[])(dfq_task2_t *) = {
        no_actions, seventeen_actions, same_names, empty_name, no_width, too_wide,
        too_many_pixels, no_step_cap, unknown_mode, no_starts, too_many_starts,
        listed_but_seeded, fewer_listed, start_not_finite, some_optima, optimum_not_finite,
        next_version, no_world, three_state_names, seed_overflows, negative_seed, first_version,
        unknown_rule, negative_rule, return_not_finite, threshold_without_rule};
    for (size_t i = 0; i < sizeof spoils / sizeof spoils[0]; i++)
        ck_assert_msg(refused(spoils[i]) != NULL, "spoilt task %zu accepted", i);
    /* a seeded evaluation, nothing listed, is a possible task */
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_maze(), 30, 30, "gym"), DFQ_OK);
    message.msg.eval_mode = DFQ_TASK_T_EVAL_SEEDED;
    message.msg.num_listed = 0;
    message.msg.num_optimal = 0;
    message.msg.eval_seed = 12345;
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &t), DFQ_OK);
    ck_assert_ptr_null(dfq_proto_task_check(&t));
    ck_assert(t.eval_seed == 12345);
    /* a task_t of another version than 1 */
    message.msg.version = 2;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode_v1(&message.msg), &t), DFQ_OK);
    t.version = 2;
    ck_assert_ptr_nonnull(dfq_proto_task_check(&t));
}
END_TEST

START_TEST(a_change_of_task_is_seen)
{
    static uint8_t first[65536];
    dfq_proto_task a, b;
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_maze(), 30, 30, "render"), DFQ_OK);
    message.msg.utime = 1;
    size_t n = encode(&message.msg);
    memcpy(first, bytes, n);
    ck_assert_int_eq(dfq_proto_parse_task(first, n, &a), DFQ_OK);
    message.msg.utime = 2; /* a later heartbeat: the same task */
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&a, &b), 1);
    message.msg.step_cap = 21;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&a, &b), 0);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0);
    message.msg.step_cap = 20;
    message.msg.world = "render-2";
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&a, &b), 0);
    /* another world of the same task, even with a name of another length: the same task */
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 1);
    ck_assert_int_eq(dfq_proto_task_same_task(&b, &a), 1);
    message.msg.world = "r";
    message.msg.name = "mazf";
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0);
    message.msg.name = "maze";
    message.msg.action_names[3] = "up";
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0);
    message.msg.action_names[3] = (char *)dfq_task_maze()->action_names[3];
    message.msg.world = "render";
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&a, &b), 1);
    message.msg.success = DFQ_TASK2_T_SUCCESS_TIMEOUT; /* another rule: another task */
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same(&a, &b), 0);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0);
    message.msg.success = DFQ_TASK2_T_SUCCESS_RETURN;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0); /* and its threshold, 0 */
    message.msg.success_return = 1;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &b), DFQ_OK);
    ck_assert_int_eq(dfq_proto_task_same_task(&a, &b), 0);
}
END_TEST

START_TEST(transitions_must_fit_the_task)
{
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_slotcar(), DFQ_SLOTCAR_IMAGE_WIDTH,
                                             DFQ_SLOTCAR_IMAGE_HEIGHT, "render"), DFQ_OK);
    message.msg.num_actions = 3; /* a three-action task of 48 x 32 images */
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &t), DFQ_OK);
    const int px = DFQ_SLOTCAR_IMAGE_WIDTH * DFQ_SLOTCAR_IMAGE_HEIGHT;
    dfq_proto_transition v = {.seq = 1, .action = 2};
    v.obs = (dfq_proto_obs){.width = DFQ_SLOTCAR_IMAGE_WIDTH, .height = DFQ_SLOTCAR_IMAGE_HEIGHT, .num_pixels = px,
                            .last_action = -1, .step = 0};
    v.next = v.obs;
    v.next.last_action = 2, v.next.step = 1;
    ck_assert_ptr_null(dfq_proto_task_fits_transition(&t, &v));
    v.action = 3; /* within the protocol's 16, not the task's 3 */
    ck_assert_ptr_nonnull(dfq_proto_task_fits_transition(&t, &v));
    v.action = 2, v.next.width = 32, v.next.height = 48; /* the pixels, transposed */
    ck_assert_ptr_nonnull(dfq_proto_task_fits_transition(&t, &v));
    v.next.width = DFQ_SLOTCAR_IMAGE_WIDTH, v.next.height = DFQ_SLOTCAR_IMAGE_HEIGHT, v.obs.step = 101;
    ck_assert_ptr_nonnull(dfq_proto_task_fits_transition(&t, &v));
    v.obs.step = 0, v.next.last_action = 3;
    ck_assert_ptr_nonnull(dfq_proto_task_fits_transition(&t, &v));
}
END_TEST

START_TEST(observations_must_fit_the_task)
{
    ck_assert_int_eq(dfq_proto_task_describe(&message, dfq_task_maze(), 30, 30, "render"), DFQ_OK);
    dfq_proto_task t;
    ck_assert_int_eq(dfq_proto_parse_task(bytes, encode(&message.msg), &t), DFQ_OK);
    dfq_proto_obs o = {.width = 30, .height = 30, .num_pixels = 900, .last_action = 3, .step = 20};
    ck_assert_ptr_null(dfq_proto_task_fits(&t, &o));
    o.num_pixels = 0; /* 30 x 30 in name only: a reader of width x height pixels overreads */
    ck_assert_ptr_nonnull(dfq_proto_task_fits(&t, &o));
    o.num_pixels = 899;
    ck_assert_ptr_nonnull(dfq_proto_task_fits(&t, &o));
    o.num_pixels = 900;
    o.last_action = -1, o.step = 0;
    ck_assert_ptr_null(dfq_proto_task_fits(&t, &o));
    o.width = 31;
    ck_assert_ptr_nonnull(dfq_proto_task_fits(&t, &o));
    o.width = 30, o.last_action = 4;
    ck_assert_ptr_nonnull(dfq_proto_task_fits(&t, &o));
    o.last_action = 0, o.step = 21;
    ck_assert_ptr_nonnull(dfq_proto_task_fits(&t, &o));
}
END_TEST

static int always_success(const dfq_task *t, int terminal, int timeout)
{
    (void)t, (void)terminal, (void)timeout;
    return 1;
}

static int never_success(const dfq_task *t, int terminal, int timeout)
{
    (void)t, (void)terminal, (void)timeout;
    return 0;
}

START_TEST(tasks_the_message_cannot_carry)
{
    dfq_task wide = *dfq_task_maze();
    wide.state_dim = 3;
    ck_assert_int_eq(dfq_proto_task_describe(&message, &wide, 30, 30, "w"), DFQ_ERR_INVALID);
    dfq_task many = *dfq_task_maze();
    many.num_eval_starts = 1025;
    ck_assert_int_eq(dfq_proto_task_describe(&message, &many, 30, 30, "w"), DFQ_ERR_INVALID);
    dfq_task always = *dfq_task_maze(); /* every episode a success: no rule of task2_t's */
    always.success = always_success;
    ck_assert_int_eq(dfq_proto_task_describe(&message, &always, 30, 30, "w"), DFQ_ERR_INVALID);
    dfq_task never = *dfq_task_maze();
    never.success = never_success;
    ck_assert_int_eq(dfq_proto_task_describe(&message, &never, 30, 30, "w"), DFQ_OK);
    ck_assert_int_eq(message.msg.success, DFQ_TASK2_T_SUCCESS_NONE);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("proto_task");
    TCase *tc = tcase_create("task");
    tcase_add_test(tc, maze_announced_and_read_back);
    tcase_add_test(tc, slot_car_announced);
    tcase_add_test(tc, task_t_is_the_maze_rule);
    tcase_add_test(tc, return_rule);
    tcase_add_test(tc, impossible_tasks_refused);
    tcase_add_test(tc, a_change_of_task_is_seen);
    tcase_add_test(tc, observations_must_fit_the_task);
    tcase_add_test(tc, transitions_must_fit_the_task);
    tcase_add_test(tc, tasks_the_message_cannot_carry);
    suite_add_tcase(s, tc);
    return s;
}
