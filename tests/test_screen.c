/* test_screen.c: the labyrinth server's picture (lib/dfq_screen.c) against the independent
 * Python reference tests/reference/camera_reference.py (its output camera_reference.inc):
 * default layouts, pixel-exact pictures of chosen states (the world partly off the picture,
 * the agent at borders, in the goal, over a wall), the agent's size counted by hand, bad
 * layouts refused. */
#include "dfq_check.h"
#include <math.h>
#include <string.h>

#include "dfq_error.h"
#include "dfq_screen.h"

#include "reference/camera_reference.inc"

START_TEST(default_layouts_match_the_reference)
{
    for (size_t k = 0; k < sizeof ref_layouts / sizeof ref_layouts[0]; k++) {
        dfq_screen_layout l;
        ck_assert_int_eq(dfq_screen_layout_default(&l, ref_layouts[k][0], ref_layouts[k][1]), DFQ_OK);
        ck_assert_int_eq(l.width, ref_layouts[k][0]);
        ck_assert_int_eq(l.height, ref_layouts[k][1]);
        ck_assert_int_eq(l.ppm, ref_layouts[k][2]);
        ck_assert_int_eq(l.left, ref_layouts[k][3]);
        ck_assert_int_eq(l.top, ref_layouts[k][4]);
        ck_assert_double_eq(l.agent_size, 0.6);
        ck_assert_int_eq(l.background, 32);
        ck_assert_int_eq(dfq_screen_layout_check(&l), DFQ_OK);
    }
    /* the camera experiment's screen, by hand: 0.9 * 240 = 216 = 6 * 36 */
    dfq_screen_layout l;
    ck_assert_int_eq(dfq_screen_layout_default(&l, 320, 240), DFQ_OK);
    ck_assert(l.ppm == 36 && l.left == 52 && l.top == 12);
    ck_assert_int_eq(dfq_screen_layout_default(&l, 5, 100), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_screen_layout_default(&l, 100, 4097), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_screen_layout_default(NULL, 100, 100), DFQ_ERR_INVALID);
}
END_TEST

START_TEST(pictures_match_the_reference)
{
    dfq_screen_layout l = {ref_screen_geometry[0], ref_screen_geometry[1], ref_screen_geometry[2],
                           ref_screen_geometry[3], ref_screen_geometry[4], ref_screen_agent,
                           (uint8_t)ref_screen_background};
    enum { N = sizeof ref_screens[0] };
    ck_assert_int_eq(l.width * l.height, N);
    static uint8_t got[N];
    for (size_t k = 0; k < sizeof ref_screen_states / sizeof ref_screen_states[0]; k++) {
        dfq_state s = {ref_screen_states[k][0], ref_screen_states[k][1]};
        memset(got, 7, sizeof got);
        ck_assert_int_eq(dfq_screen_render(&l, isnan(s.x) ? NULL : &s, got), DFQ_OK);
        for (int i = 0; i < N; i++)
            ck_assert_msg(got[i] == ref_screens[k][i], "state %zu pixel (%d, %d): got %d want %d", k, i % l.width,
                          i / l.width, got[i], ref_screens[k][i]);
    }
}
END_TEST

START_TEST(agent_size_counted_by_hand)
{
    /* 320 x 240 at 36 px/m: centres (k + 0.5) / 36 in [0.2, 0.8) are k = 7 .. 28, 22 per axis */
    dfq_screen_layout l;
    dfq_screen_layout_default(&l, 320, 240);
    static uint8_t px[320 * 240], none[320 * 240];
    ck_assert_int_eq(dfq_screen_render(&l, &(dfq_state){0.5, 0.5}, px), DFQ_OK);
    ck_assert_int_eq(dfq_screen_render(&l, NULL, none), DFQ_OK);
    int agent = 0, changed = 0;
    for (int i = 0; i < 320 * 240; i++) {
        agent += px[i] == 255;
        changed += px[i] != none[i];
    }
    ck_assert_int_eq(agent, 22 * 22);
    ck_assert_int_eq(changed, 22 * 22);
    /* its top-left pixel: column 52 + 7, row 12 + 216 - 1 - 28 */
    ck_assert_int_eq(px[(12 + 187) * 320 + 59], 255);
    ck_assert_int_eq(px[(12 + 186) * 320 + 59], 0);
    ck_assert_int_eq(px[(12 + 187) * 320 + 58], 0);
    /* far outside the world: no agent, no trouble */
    ck_assert_int_eq(dfq_screen_render(&l, &(dfq_state){1e300, -1e300}, px), DFQ_OK);
    ck_assert_mem_eq(px, none, sizeof px);
    ck_assert_int_eq(dfq_screen_render(&l, &(dfq_state){NAN, 1.0}, px), DFQ_OK);
    ck_assert_mem_eq(px, none, sizeof px);
    /* the picture's frame is the background, the world's corner cells floor and wall */
    ck_assert_int_eq(none[0], 32);
    ck_assert_int_eq(none[12 * 320 + 52], 128);       /* (0, 5) is a wall: top-left */
    ck_assert_int_eq(none[(12 + 215) * 320 + 52], 0); /* (0, 0): floor */
    ck_assert_int_eq(none[(12 + 215) * 320 + 52 + 4 * 36], 64); /* (4, 0): the goal */
}
END_TEST

START_TEST(bad_layouts_are_refused)
{
    dfq_screen_layout good;
    dfq_screen_layout_default(&good, 80, 60);
    uint8_t px[80 * 60];
    dfq_screen_layout l = good;
    l.ppm = 0;
    ck_assert_int_eq(dfq_screen_render(&l, NULL, px), DFQ_ERR_INVALID);
    l = good;
    l.agent_size = 0.0;
    ck_assert_int_eq(dfq_screen_layout_check(&l), DFQ_ERR_INVALID);
    l.agent_size = NAN;
    ck_assert_int_eq(dfq_screen_layout_check(&l), DFQ_ERR_INVALID);
    l = good;
    l.width = 0;
    ck_assert_int_eq(dfq_screen_layout_check(&l), DFQ_ERR_INVALID);
    l = good;
    l.left = -1000000;
    ck_assert_int_eq(dfq_screen_layout_check(&l), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_screen_layout_check(NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_screen_render(&good, NULL, NULL), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_screen_render(&good, NULL, px), DFQ_OK);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("screen");
    TCase *tc = tcase_create("screen");
    tcase_add_test(tc, default_layouts_match_the_reference);
    tcase_add_test(tc, pictures_match_the_reference);
    tcase_add_test(tc, agent_size_counted_by_hand);
    tcase_add_test(tc, bad_layouts_are_refused);
    suite_add_tcase(s, tc);
    return s;
}
