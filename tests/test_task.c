/* test_task.c: the task interface (lib/dfq_task.h) against the world it wraps: the maze as a
 * task moves, rewards, ends and times out exactly as dfq_world does, its evaluation starts
 * and optimal returns are the world's, and the evaluation's score (lib/dfq_eval.h) is the
 * paper's, checked on hand-made episodes. */
#include "dfq_check.h"
#include <math.h>
#include <string.h>

#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_task.h"
#include "dfq_world.h"

START_TEST(maze_task_steps_as_the_world)
{
    const dfq_task *t = dfq_task_maze();
    ck_assert_str_eq(t->name, "maze");
    ck_assert_int_eq(t->num_actions, 4);
    ck_assert_int_eq(t->state_dim, 2);
    ck_assert_str_eq(t->action_names[DFQ_ACTION_EAST], "east");
    for (double x = 0.1; x < 6; x += 0.37)
        for (double y = 0.05; y < 6; y += 0.41)
            for (int a = 0; a < 4; a++) {
                dfq_task_state s = {{x, y}}, next;
                double r1, r2;
                int term1, term2;
                t->step(t, &s, a, NULL, &next, &r1, &term1);
                dfq_state w = dfq_world_step((dfq_state){x, y}, a, &r2, &term2);
                ck_assert_double_eq(next.v[0], w.x);
                ck_assert_double_eq(next.v[1], w.y);
                ck_assert_double_eq(r1, r2);
                ck_assert_int_eq(term1, term2);
            }
}
END_TEST

START_TEST(maze_episodes_end_and_time_out)
{
    const dfq_task *t = dfq_task_maze();
    dfq_task_episode ep;
    dfq_task_state s;
    t->eval_start(t, 0, &s);
    dfq_task_episode_begin(&ep, &s);
    ck_assert_int_eq(dfq_task_episode_step(t, &ep, 4, NULL, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_task_episode_step(t, &ep, -1, NULL, NULL), DFQ_ERR_INVALID);
    for (int k = 0; k < 20; k++) /* into a wall or the border forever: a timeout, not terminal */
        ck_assert_int_eq(dfq_task_episode_step(t, &ep, DFQ_ACTION_SOUTH, NULL, NULL), 0);
    ck_assert(ep.timeout && !ep.terminal);
    ck_assert_double_eq(ep.ret, -20);
    ck_assert_int_eq(dfq_task_episode_step(t, &ep, DFQ_ACTION_SOUTH, NULL, NULL), DFQ_ERR_STATE);
    /* from (3.5, 0.5) one step east enters the goal (4, 0) */
    dfq_task_episode_begin(&ep, &(dfq_task_state){{3.5, 0.5}});
    double r = 0;
    ck_assert_int_eq(dfq_task_episode_step(t, &ep, DFQ_ACTION_EAST, NULL, &r), 0);
    ck_assert(ep.terminal && !ep.timeout);
    ck_assert_double_eq(r, -1);
    ck_assert(t->success(t, ep.terminal, ep.timeout));
}
END_TEST

START_TEST(maze_starts_and_optima_are_the_worlds)
{
    const dfq_task *t = dfq_task_maze();
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    ck_assert_int_eq(t->num_eval_starts, DFQ_WORLD_EVAL_STARTS);
    double sum = 0;
    for (int i = 0; i < t->num_eval_starts; i++) {
        dfq_task_state s;
        t->eval_start(t, i, &s);
        ck_assert_double_eq(s.v[0], starts[i].x);
        ck_assert_double_eq(s.v[1], starts[i].y);
        int col, row;
        dfq_world_cell_of(starts[i], &col, &row);
        ck_assert_double_eq(t->optimal_return(t, i), -dfq_world_optimal_steps(col, row));
        sum += t->optimal_return(t, i);
    }
    /* the paper's optimum: 5.1 steps on average */
    ck_assert_double_eq_tol(sum / t->num_eval_starts, -DFQ_WORLD_OPTIMAL_MEAN_STEPS, 1e-12);
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    for (int k = 0; k < 100; k++) {
        dfq_task_state s;
        t->random_start(t, &rng, &s);
        int col, row;
        dfq_world_cell_of((dfq_state){s.v[0], s.v[1]}, &col, &row);
        ck_assert(dfq_world_cell_is_free(col, row) && !dfq_world_cell_is_goal(col, row));
    }
}
END_TEST

/* A start asked for over the bus: the free cells only, finite numbers only. */
START_TEST(maze_start_allowed_is_a_free_cell)
{
    const dfq_task *t = dfq_task_maze();
    ck_assert_ptr_nonnull(t->start_allowed);
    int free_cells = 0;
    for (int col = 0; col < DFQ_WORLD_CELLS; col++)
        for (int row = 0; row < DFQ_WORLD_CELLS; row++) {
            dfq_task_state s = {{col + 0.5, row + 0.5}};
            ck_assert_int_eq(t->start_allowed(t, &s), dfq_world_cell_is_free(col, row));
            free_cells += t->start_allowed(t, &s);
        }
    /* the 30 evaluation starts and the goal, not the walls */
    ck_assert(free_cells > DFQ_WORLD_EVAL_STARTS && free_cells < DFQ_WORLD_CELLS * DFQ_WORLD_CELLS);
    dfq_task_state outside = {{-0.5, 0.5}}, nan = {{NAN, 0.5}}, inf = {{0.5, INFINITY}};
    ck_assert_int_eq(t->start_allowed(t, &outside), 0);
    ck_assert_int_eq(t->start_allowed(t, &nan), 0);
    ck_assert_int_eq(t->start_allowed(t, &inf), 0);
}
END_TEST

START_TEST(score_is_the_mean_return)
{
    const dfq_task *t = dfq_task_maze();
    /* start 0 is the centre of cell (0, 0); its optimum comes from the breadth-first search */
    int opt0 = (int)-t->optimal_return(t, 0);
    int steps[3] = {opt0, 20, opt0 + 2}, reached[3] = {1, 0, 1};
    dfq_eval_result r;
    dfq_eval_score(t, 3, steps, reached, NULL, &r);
    ck_assert_int_eq(r.num_starts, 3);
    ck_assert_double_eq_tol(r.mean_reward, -(opt0 + 20 + opt0 + 2) / 3.0, 1e-12);
    ck_assert_int_eq(r.successes, 2);
    ck_assert_int_eq(r.optimal, 1); /* start 0 at its optimum; start 2's optimum is its own */
    double returns[3] = {-1.5, -2.5, 0.5};
    dfq_eval_score(t, 3, steps, reached, returns, &r);
    ck_assert_double_eq_tol(r.mean_reward, -3.5 / 3.0, 1e-12);
}
END_TEST

START_TEST(maze_sensor_is_the_reference_image)
{
    dfq_sensor sn = dfq_task_maze_sensor(0.0);
    ck_assert_int_eq(sn.width, 30);
    ck_assert_int_eq(sn.height, 30);
    uint8_t a[900], b[900];
    dfq_task_state s = {{1.3, 4.7}};
    ck_assert_int_eq(sn.observe(&sn, &s, NULL, a), 0);
    ck_assert_int_eq(dfq_eval_observe((dfq_state){1.3, 4.7}, 30, 30, 5, 0.0, NULL, b), 0);
    ck_assert(!memcmp(a, b, sizeof a));
    /* with noise: the same draws as the world's own observation */
    sn = dfq_task_maze_sensor(0.1);
    dfq_rng r1, r2;
    dfq_rng_seed(&r1, 9);
    dfq_rng_seed(&r2, 9);
    ck_assert_int_eq(sn.observe(&sn, &s, &r1, a), 0);
    ck_assert_int_eq(dfq_eval_observe((dfq_state){1.3, 4.7}, 30, 30, 5, 0.1, &r2, b), 0);
    ck_assert(!memcmp(a, b, sizeof a));
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("task");
    TCase *tc = tcase_create("maze");
    tcase_add_test(tc, maze_task_steps_as_the_world);
    tcase_add_test(tc, maze_episodes_end_and_time_out);
    tcase_add_test(tc, maze_starts_and_optima_are_the_worlds);
    tcase_add_test(tc, maze_start_allowed_is_a_free_cell);
    tcase_add_test(tc, score_is_the_mean_return);
    tcase_add_test(tc, maze_sensor_is_the_reference_image);
    suite_add_tcase(s, tc);
    return s;
}
