/* test_world.c: the grid world (lib/dfq_world.c) against docs/world.md and the independent
 * Python reference tests/reference/world_reference.py (its output world_reference.inc):
 * maze, dynamics at every wall and border, starts, BFS values, episodes (timeout vs
 * terminal), pixel-exact reference renders, sensor noise statistics, quantisation. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_error.h"
#include "dfq_world.h"

#include "reference/world_reference.inc"

/* docs/world.md's table, typed in from that page (row 5 first; -1 wall, 0 goal). */
static const int spec_table[6][6] = {
    {-1, 8, 7, 6, 5, 6}, /* row 5 */
    {8, 7, 6, 5, 4, 5},  /* row 4 */
    {7, 6, 5, 4, 3, 4},  /* row 3 */
    {8, 7, -1, 3, 2, 3}, /* row 2 */
    {-1, 8, -1, 2, 1, 2}, /* row 1 */
    {10, 9, -1, 1, 0, 1}, /* row 0 */
};

START_TEST(maze_cells_match_spec)
{
    int walls = 0, goals = 0, starts = 0;
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            int w = dfq_world_cell_is_wall(col, row), g = dfq_world_cell_is_goal(col, row);
            ck_assert_int_eq(w, spec_table[5 - row][col] == -1);
            ck_assert_int_eq(g, spec_table[5 - row][col] == 0);
            ck_assert_int_eq(dfq_world_cell_is_free(col, row), !w);
            walls += w;
            goals += g;
            starts += !w && !g;
        }
    ck_assert_int_eq(walls, 5);
    ck_assert_int_eq(goals, 1);
    ck_assert_int_eq(starts, DFQ_WORLD_EVAL_STARTS);
    /* outside the world: nothing */
    ck_assert(!dfq_world_cell_is_free(-1, 0) && !dfq_world_cell_is_free(6, 0));
    ck_assert(!dfq_world_cell_is_free(0, -1) && !dfq_world_cell_is_free(0, 6));
    ck_assert(!dfq_world_cell_is_wall(-1, 1) && !dfq_world_cell_is_goal(4, 6));
    int col, row;
    dfq_world_cell_of((dfq_state){4.999, 0.0}, &col, &row);
    ck_assert(col == 4 && row == 0);
    ck_assert(dfq_world_in_goal((dfq_state){4.0, 0.999}));
    ck_assert(!dfq_world_in_goal((dfq_state){5.0, 0.5}));
    ck_assert(!dfq_world_in_goal((dfq_state){4.5, 1.0}));
}
END_TEST

START_TEST(bfs_equals_spec_table)
{
    int sum = 0;
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            int got = dfq_world_optimal_steps(col, row);
            ck_assert_msg(got == spec_table[5 - row][col], "cell (%d,%d): got %d want %d", col, row,
                          got, spec_table[5 - row][col]);
            ck_assert_int_eq(got, ref_steps[row][col]);
            if (got > 0)
                sum += got;
        }
    ck_assert_int_eq(sum, 153);
    ck_assert_double_eq_tol(sum / 30.0, DFQ_WORLD_OPTIMAL_MEAN_STEPS, 1e-12);
    ck_assert_int_eq(dfq_world_optimal_steps(-1, 0), -1);
    ck_assert_int_eq(dfq_world_optimal_steps(0, 6), -1);
    ck_assert_int_eq(dfq_world_optimal_steps(3, 0), 1); /* the paper's -1 */
    ck_assert_int_eq(dfq_world_optimal_steps(1, 0), 9); /* the paper's -9 */
}
END_TEST

START_TEST(eval_starts_are_the_30_centres)
{
    dfq_state s[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(s);
    double sum = 0;
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++) {
        ck_assert_double_eq(s[k].x, ref_starts[k][0]);
        ck_assert_double_eq(s[k].y, ref_starts[k][1]);
        sum += dfq_world_optimal_steps((int)s[k].x, (int)s[k].y);
    }
    ck_assert_double_eq_tol(sum / DFQ_WORLD_EVAL_STARTS, 5.1, 1e-12);
}
END_TEST

/* Every cell, every action, several offsets inside the cell (corners included): the next
 * cell is the reference's, the offset inside the cell is kept exactly, reward and terminal
 * flag as docs/world.md (the goal absorbing with reward 0). */
START_TEST(dynamics_every_wall_and_border)
{
    static const double offsets[] = {0.0, 0.5, 0.25, 0.999999, 1.0}; /* 1.0: just below */
    const size_t no = sizeof offsets / sizeof offsets[0];
    long checked = 0;
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            if (dfq_world_cell_is_wall(col, row))
                continue;
            for (size_t i = 0; i < no; i++)
                for (size_t j = 0; j < no; j++)
                    for (int a = 0; a < 4; a++) {
                        dfq_state s = {col + offsets[i], row + offsets[j]};
                        if (offsets[i] == 1.0) /* the largest double inside the cell */
                            s.x = nextafter(col + 1.0, 0.0);
                        if (offsets[j] == 1.0)
                            s.y = nextafter(row + 1.0, 0.0);
                        double reward = 99;
                        int terminal = 99;
                        dfq_state n = dfq_world_step(s, a, &reward, &terminal);
                        int nc = ref_next_cell[row][col][a][0], nr = ref_next_cell[row][col][a][1];
                        int gc, gr;
                        dfq_world_cell_of(n, &gc, &gr);
                        ck_assert_msg(gc == nc && gr == nr,
                                      "(%g,%g) action %d: cell (%d,%d) want (%d,%d)", s.x, s.y, a,
                                      gc, gr, nc, nr);
                        /* the offset is kept (to the last bit for short offsets) */
                        ck_assert_double_eq_tol(n.x - gc, s.x - col, 1e-14);
                        ck_assert_double_eq_tol(n.y - gr, s.y - row, 1e-14);
                        if (offsets[i] < 0.9 && offsets[j] < 0.9) { /* dyadic offsets: exact */
                            ck_assert_double_eq(n.x - gc, s.x - col);
                            ck_assert_double_eq(n.y - gr, s.y - row);
                        }
                        int in_goal = dfq_world_cell_is_goal(col, row);
                        ck_assert_double_eq(reward, in_goal ? 0.0 : -1.0);
                        ck_assert_int_eq(terminal, dfq_world_cell_is_goal(nc, nr));
                        checked++;
                    }
        }
    ck_assert_int_eq(checked, 31L * 25 * 4);
}
END_TEST

START_TEST(named_moves_and_invalid_actions)
{
    double r;
    int t;
    /* (3.5, 0.5) east enters the goal in one step with reward -1 */
    dfq_state n = dfq_world_step((dfq_state){3.5, 0.5}, DFQ_ACTION_EAST, &r, &t);
    ck_assert(n.x == 4.5 && n.y == 0.5 && r == -1.0 && t == 1);
    /* into the wall (2,0) from (1,0): stays */
    n = dfq_world_step((dfq_state){1.25, 0.75}, DFQ_ACTION_EAST, &r, &t);
    ck_assert(n.x == 1.25 && n.y == 0.75 && r == -1.0 && t == 0);
    /* west border from column 0, south border from row 0, north from row 5, east from col 5 */
    n = dfq_world_step((dfq_state){0.1, 0.2}, DFQ_ACTION_WEST, &r, &t);
    ck_assert(n.x == 0.1 && n.y == 0.2);
    n = dfq_world_step((dfq_state){0.1, 0.2}, DFQ_ACTION_SOUTH, &r, &t);
    ck_assert(n.x == 0.1 && n.y == 0.2);
    n = dfq_world_step((dfq_state){5.9, 5.9}, DFQ_ACTION_NORTH, &r, &t);
    ck_assert(n.x == 5.9 && n.y == 5.9);
    n = dfq_world_step((dfq_state){5.9, 5.9}, DFQ_ACTION_EAST, &r, &t);
    ck_assert(n.x == 5.9 && n.y == 5.9);
    n = dfq_world_step((dfq_state){5.9, 5.9}, DFQ_ACTION_WEST, &r, &t);
    ck_assert(n.x == 4.9 && n.y == 5.9);
    /* north moves y up, south down */
    n = dfq_world_step((dfq_state){3.5, 3.5}, DFQ_ACTION_NORTH, &r, &t);
    ck_assert(n.x == 3.5 && n.y == 4.5);
    n = dfq_world_step((dfq_state){3.5, 3.5}, DFQ_ACTION_SOUTH, &r, &t);
    ck_assert(n.x == 3.5 && n.y == 2.5);
    /* invalid actions */
    n = dfq_world_step((dfq_state){3.5, 3.5}, 4, &r, &t);
    ck_assert(n.x == 3.5 && n.y == 3.5 && r == 0.0 && t == 0);
    n = dfq_world_step((dfq_state){3.5, 3.5}, -1, &r, &t);
    ck_assert(n.x == 3.5 && n.y == 3.5 && r == 0.0 && t == 0);
}
END_TEST

START_TEST(optimal_policy_reaches_goal_in_table_steps)
{
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++) {
        dfq_world_episode ep;
        dfq_world_episode_begin(&ep, starts[k]);
        double ret = 0;
        while (!ep.terminal && !ep.timeout) {
            int col, row, best = -1, best_v = 1000;
            dfq_world_cell_of(ep.state, &col, &row);
            for (int a = 0; a < 4; a++) {
                double r;
                int t;
                dfq_state n = dfq_world_step(ep.state, a, &r, &t);
                int c2, r2;
                dfq_world_cell_of(n, &c2, &r2);
                int v = dfq_world_optimal_steps(c2, r2);
                if (v < best_v) {
                    best_v = v;
                    best = a;
                }
            }
            double r;
            ck_assert_int_eq(dfq_world_episode_step(&ep, best, &r), 0);
            ret += r;
        }
        ck_assert_int_eq(ep.terminal, 1);
        ck_assert_double_eq(ret, -(double)spec_table[5 - (int)starts[k].y][(int)starts[k].x]);
    }
}
END_TEST

START_TEST(episode_timeout_is_not_terminal)
{
    dfq_world_episode ep;
    double r;
    dfq_world_episode_begin(&ep, (dfq_state){0.5, 0.5});
    for (int k = 1; k <= DFQ_WORLD_MAX_STEPS; k++) {
        ck_assert_int_eq(ep.timeout, 0);
        ck_assert_int_eq(dfq_world_episode_step(&ep, DFQ_ACTION_WEST, &r), 0); /* into the border */
        ck_assert_double_eq(r, -1.0);
        ck_assert_int_eq(ep.steps, k);
        ck_assert_int_eq(ep.terminal, 0);
    }
    ck_assert_int_eq(ep.timeout, 1);
    ck_assert_int_eq(dfq_world_episode_step(&ep, DFQ_ACTION_EAST, &r), DFQ_ERR_STATE);
    ck_assert_int_eq(ep.steps, DFQ_WORLD_MAX_STEPS);

    /* reaching the goal on step 20 is terminal, not a timeout */
    dfq_world_episode_begin(&ep, (dfq_state){3.5, 0.5});
    ck_assert_int_eq(dfq_world_episode_step(&ep, 7, &r), DFQ_ERR_INVALID);
    ck_assert_int_eq(ep.steps, 0);
    for (int k = 1; k < DFQ_WORLD_MAX_STEPS; k++)
        ck_assert_int_eq(dfq_world_episode_step(&ep, DFQ_ACTION_SOUTH, &r), 0);
    ck_assert(!ep.terminal && !ep.timeout);
    ck_assert_int_eq(dfq_world_episode_step(&ep, DFQ_ACTION_EAST, &r), 0);
    ck_assert(ep.terminal && !ep.timeout && ep.steps == DFQ_WORLD_MAX_STEPS && r == -1.0);
    ck_assert_int_eq(dfq_world_episode_step(&ep, DFQ_ACTION_EAST, &r), DFQ_ERR_STATE);

    dfq_world_episode_begin(&ep, (dfq_state){4.2, 0.3});
    ck_assert_int_eq(ep.terminal, 1);
}
END_TEST

START_TEST(random_starts_uniform_over_free_cells)
{
    dfq_rng rng, again;
    dfq_rng_seed(&rng, 42);
    dfq_rng_seed(&again, 42);
    long counts[6][6] = {{0}};
    const int n = 300000;
    double sx = 0, sy = 0;
    for (int i = 0; i < n; i++) {
        dfq_state s = dfq_world_random_start(&rng);
        dfq_state t = dfq_world_random_start(&again);
        ck_assert(s.x == t.x && s.y == t.y);
        int col, row;
        dfq_world_cell_of(s, &col, &row);
        ck_assert(dfq_world_cell_is_free(col, row) && !dfq_world_cell_is_goal(col, row));
        counts[row][col]++;
        sx += s.x - col;
        sy += s.y - row;
    }
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++) {
            if (!dfq_world_cell_is_free(col, row) || dfq_world_cell_is_goal(col, row)) {
                ck_assert_int_eq(counts[row][col], 0);
                continue;
            }
            /* expected 10000, sd ~ 98 */
            ck_assert_msg(labs(counts[row][col] - 10000) < 500, "cell (%d,%d): %ld", col, row,
                          counts[row][col]);
        }
    ck_assert_double_eq_tol(sx / n, 0.5, 0.003); /* sd of the mean ~ 0.00053 */
    ck_assert_double_eq_tol(sy / n, 0.5, 0.003);
}
END_TEST

static void to_chars(const float *p, size_t n, char *out)
{
    for (size_t i = 0; i < n; i++) {
        float v = p[i];
        out[i] = v == 0.0f ? '.' : v == 0.25f ? 'g' : v == 0.5f ? '#' : v == 1.0f ? 'A' : '?';
    }
    out[n] = 0;
}

START_TEST(renders_match_reference_pixel_exact)
{
    float img[900];
    char got[901];
    const size_t ns = sizeof ref_render_states / sizeof ref_render_states[0];
    for (size_t k = 0; k < ns; k++) {
        dfq_state s = {ref_render_states[k][0], ref_render_states[k][1]};
        ck_assert_int_eq(dfq_world_render(s, 30, 30, 5, img), 0);
        to_chars(img, 900, got);
        for (int i = 0; i < 900; i++)
            ck_assert_msg(got[i] == ref_renders[k][i], "state (%g,%g) pixel (row %d, col %d): %c want %c",
                          s.x, s.y, i / 30, i % 30, got[i], ref_renders[k][i]);
    }
    /* the reference intensities themselves */
    ck_assert_int_eq(dfq_world_render((dfq_state){0.5, 0.5}, 30, 30, 5, img), 0);
    ck_assert_float_eq(img[0], 0.5f);                 /* top-left: wall (0,5) */
    ck_assert_float_eq(img[29 * 30 + 22], 0.25f);     /* bottom row, x in [4.4,4.6): goal */
    ck_assert_float_eq(img[0 * 30 + 29], 0.0f);       /* top-right: floor */
    ck_assert_float_eq(img[27 * 30 + 2], 1.0f);       /* agent centre pixel (2, 2) from bottom */
    ck_assert_float_eq(img[27 * 30 + 4], 0.0f);
    /* a larger, non-square image */
    float *big = malloc(sizeof(float) * REF_BIG_W * REF_BIG_H);
    char *bigc = malloc(REF_BIG_W * REF_BIG_H + 1);
    ck_assert(big && bigc);
    ck_assert_int_eq(dfq_world_render((dfq_state){ref_big_state[0], ref_big_state[1]}, REF_BIG_W,
                                      REF_BIG_H, REF_BIG_PPM, big),
                     0);
    to_chars(big, REF_BIG_W * REF_BIG_H, bigc);
    ck_assert_str_eq(bigc, ref_big_render);
    free(big);
    free(bigc);
    /* bad arguments */
    ck_assert_int_eq(dfq_world_render((dfq_state){1, 1}, 0, 30, 5, img), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_world_render((dfq_state){1, 1}, 30, -1, 5, img), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_world_render((dfq_state){1, 1}, 30, 30, 0, img), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_world_render((dfq_state){1, 1}, 30, 30, 5, NULL), DFQ_ERR_INVALID);
    /* agent outside the image: the background only */
    ck_assert_int_eq(dfq_world_render((dfq_state){NAN, 1}, 30, 30, 5, img), 0);
    for (int i = 0; i < 900; i++)
        ck_assert(img[i] != 1.0f);
}
END_TEST

START_TEST(noise_free_centres_give_31_observations)
{
    static float imgs[36][900];
    int n = 0;
    for (int row = 0; row < 6; row++)
        for (int col = 0; col < 6; col++)
            if (dfq_world_cell_is_free(col, row))
                ck_assert_int_eq(dfq_world_render((dfq_state){col + 0.5, row + 0.5}, 30, 30, 5, imgs[n++]), 0);
    ck_assert_int_eq(n, 31);
    int distinct = 0;
    for (int i = 0; i < n; i++) {
        int dup = 0;
        for (int j = 0; j < i; j++)
            dup |= memcmp(imgs[i], imgs[j], sizeof imgs[i]) == 0;
        distinct += !dup;
    }
    ck_assert_int_eq(distinct, 31);
    /* and every step from a centre lands on a centre: no new observation appears */
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    for (int k = 0; k < DFQ_WORLD_EVAL_STARTS; k++)
        for (int a = 0; a < 4; a++) {
            double r;
            int t;
            dfq_state s = dfq_world_step(starts[k], a, &r, &t);
            ck_assert(s.x - floor(s.x) == 0.5 && s.y - floor(s.y) == 0.5);
        }
}
END_TEST

START_TEST(noise_statistics_and_order)
{
    /* 400 noisy renders of (0.5, 0.5): wall pixels (125 per image) have mean 0.5, sd 0.1
     * (clipping at 5 sd is negligible); floor pixels clip at 0: mean sigma/sqrt(2 pi) =
     * 0.039894, half exactly 0. Tolerances are about 5 standard errors. */
    const double sigma = 0.1;
    dfq_rng rng;
    dfq_rng_seed(&rng, 2010);
    float clean[900], img[900];
    ck_assert_int_eq(dfq_world_render((dfq_state){0.5, 0.5}, 30, 30, 5, clean), 0);
    double w1 = 0, w2 = 0, f1 = 0;
    long nw = 0, nf = 0, fzero = 0;
    for (int it = 0; it < 400; it++) {
        memcpy(img, clean, sizeof img);
        dfq_world_add_noise(img, 900, sigma, &rng);
        for (int i = 0; i < 900; i++) {
            ck_assert(img[i] >= 0.0f && img[i] <= 1.0f);
            if (clean[i] == 0.5f) {
                w1 += img[i];
                w2 += (img[i] - 0.5) * (img[i] - 0.5);
                nw++;
            } else if (clean[i] == 0.0f) {
                f1 += img[i];
                fzero += img[i] == 0.0f;
                nf++;
            }
        }
    }
    ck_assert_int_eq(nw, 400L * 125);
    ck_assert_double_eq_tol(w1 / nw, 0.5, 0.0025);              /* se 0.00045 */
    ck_assert_double_eq_tol(sqrt(w2 / nw), sigma, 0.0020);      /* se 0.00032 */
    ck_assert_double_eq_tol(f1 / nf, sigma * 0.3989422804014327 /* 1/sqrt(2 pi) */, 0.0015); /* se 0.00025 */
    ck_assert_double_eq_tol((double)fzero / nf, 0.5, 0.01);     /* se 0.0009 */

    /* pixel order: one dfq_rng_normal per pixel, index order */
    dfq_rng a, b;
    dfq_rng_seed(&a, 99);
    dfq_rng_seed(&b, 99);
    memcpy(img, clean, sizeof img);
    dfq_world_add_noise(img, 900, sigma, &a);
    for (int i = 0; i < 900; i++) {
        double v = clean[i] + sigma * dfq_rng_normal(&b);
        v = v < 0 ? 0 : v > 1 ? 1 : v;
        ck_assert_float_eq(img[i], (float)v);
    }
    ck_assert_uint_eq(dfq_rng_next(&a), dfq_rng_next(&b));

    /* sigma 0: no draws, pixels only clipped */
    dfq_rng c = a;
    float v[4] = {-0.5f, 0.25f, 1.5f, NAN};
    dfq_world_add_noise(v, 4, 0.0, &c);
    ck_assert(v[0] == 0.0f && v[1] == 0.25f && v[2] == 1.0f && v[3] == 0.0f);
    ck_assert_uint_eq(dfq_rng_next(&c), dfq_rng_next(&a));
}
END_TEST

START_TEST(quantisation)
{
    const float in[] = {0.0f, 0.25f, 0.5f, 1.0f, -0.1f, 1.5f, NAN, 0.001f, 0.003f, 0.75f};
    const uint8_t want[] = {0, 64, 128, 255, 0, 255, 0, 0, 1, 191};
    uint8_t out[sizeof want];
    dfq_world_quantize(in, sizeof want, out);
    for (size_t i = 0; i < sizeof want; i++)
        ck_assert_msg(out[i] == want[i], "%g -> %u want %u", (double)in[i], out[i], want[i]);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("world");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, maze_cells_match_spec);
    tcase_add_test(tc, bfs_equals_spec_table);
    tcase_add_test(tc, eval_starts_are_the_30_centres);
    tcase_add_test(tc, dynamics_every_wall_and_border);
    tcase_add_test(tc, named_moves_and_invalid_actions);
    tcase_add_test(tc, optimal_policy_reaches_goal_in_table_steps);
    tcase_add_test(tc, episode_timeout_is_not_terminal);
    tcase_add_test(tc, random_starts_uniform_over_free_cells);
    tcase_add_test(tc, renders_match_reference_pixel_exact);
    tcase_add_test(tc, noise_free_centres_give_31_observations);
    tcase_add_test(tc, noise_statistics_and_order);
    tcase_add_test(tc, quantisation);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
