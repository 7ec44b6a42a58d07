/* test_slotcar.c: the slot-car racer (lib/dfq_slotcar.h): the track's geometry against its
 * closed-form length and continuity, one step of the dynamics by hand, flying off in the
 * tight curves, the reference image, and the dynamic-programming reference against an
 * independent computation: an expectimax search over every action sequence of a short
 * horizon (with the same three-point noise rule, on exact states, no grid). */
#include "dfq_check.h"
#include <math.h>

#include "dfq_error.h"
#include "dfq_slotcar.h"

START_TEST(track_is_a_closed_rounded_rectangle)
{
    const double q = acos(-1.0) / 2;
    double expect = 2 * (4.0 - 1.0 - 0.4) + (2.4 - 2 * 0.4) + (2.4 - 2 * 1.0) + q * (2 * 0.4 + 2 * 1.0);
    double L = dfq_slotcar_length();
    ck_assert_double_eq_tol(L, expect, 1e-12);
    double x0, y0, x1, y1;
    dfq_slotcar_point(0, &x0, &y0);
    ck_assert_double_eq_tol(x0, 1.0, 1e-12);
    ck_assert_double_eq_tol(y0, 0.0, 1e-12);
    dfq_slotcar_point(L, &x1, &y1);
    ck_assert_double_eq_tol(x1, x0, 1e-12);
    /* continuous everywhere: 1 mm of arc never moves the point more than 1 mm */
    for (double s = 0; s < L; s += 0.001) {
        dfq_slotcar_point(s, &x0, &y0);
        dfq_slotcar_point(s + 0.001, &x1, &y1);
        ck_assert_msg(hypot(x1 - x0, y1 - y0) <= 0.001 + 1e-9, "jump at s = %f", s);
        ck_assert(x0 > -1e-9 && x0 < 4.0 + 1e-9 && y0 > -1e-9 && y0 < 2.4 + 1e-9);
    }
    /* the curves: tight after the bottom and right straights, wide after the top and left */
    ck_assert_double_eq(dfq_slotcar_radius_at(1.0), 0);
    ck_assert_double_eq(dfq_slotcar_radius_at(2.6 + 0.3), 0.4);
    ck_assert_double_eq(dfq_slotcar_radius_at(L - 0.5), 1.0);
    ck_assert_double_eq(dfq_slotcar_radius_at(-0.5), 1.0); /* taken modulo the length */
}
END_TEST

START_TEST(one_step_by_hand)
{
    double s, v, r;
    /* full throttle from rest on the bottom straight, no noise: a = 3, v = 0.3, s += 0.015 */
    ck_assert_int_eq(dfq_slotcar_step(0.5, 0.0, 3, 0.0, &s, &v, &r), 0);
    ck_assert_double_eq_tol(v, 0.3, 1e-12);
    ck_assert_double_eq_tol(s, 0.515, 1e-12);
    ck_assert_double_eq_tol(r, 0.015, 1e-12);
    /* half throttle at 1 m/s with noise +1 sigma: a = 1.5 * 1.1 - 0.8 = 0.85 */
    ck_assert_int_eq(dfq_slotcar_step(0.5, 1.0, 2, 1.0, &s, &v, &r), 0);
    ck_assert_double_eq_tol(v, 1.085, 1e-12);
    /* braking never goes backwards */
    ck_assert_int_eq(dfq_slotcar_step(0.5, 0.1, 0, 0.0, &s, &v, &r), 0);
    ck_assert_double_eq(v, 0.0);
    ck_assert_double_eq_tol(s, 0.505, 1e-12);
    /* wraps at the end of the lap */
    double L = dfq_slotcar_length();
    dfq_slotcar_step(L - 0.01, 1.0, 1, 0.0, &s, &v, &r);
    ck_assert(s >= 0 && s < 0.2);
}
END_TEST

START_TEST(flies_off_in_a_curve_too_fast_for_its_grip)
{
    double s, v, r;
    /* tight curve (r = 0.4, grip 3): 1.2 m/s needs 3.6 m/s^2 and flies off; 1.0 m/s (2.5) holds */
    ck_assert_int_eq(dfq_slotcar_step(2.9, 1.2, 0, 0.0, &s, &v, &r), 1);
    ck_assert_double_eq(r, -5.0);
    ck_assert_int_eq(dfq_slotcar_step(2.9, 1.0, 1, 0.0, &s, &v, &r), 0);
    ck_assert_double_eq_tol(r, 0.5 * (1.0 + v) * 0.1, 1e-12);
    /* the same 1.2 m/s is safe in a wide curve (1.44 < 3) and on a straight */
    ck_assert_int_eq(dfq_slotcar_step(dfq_slotcar_length() - 0.5, 1.2, 1, 0.0, &s, &v, &r), 0);
    ck_assert_int_eq(dfq_slotcar_step(0.5, 3.7, 3, 0.0, &s, &v, &r), 0);
    /* entering the tight curve from its straight at speed counts: the arc covered is checked */
    ck_assert_int_eq(dfq_slotcar_step(2.6 - 0.05, 1.5, 1, 0.0, &s, &v, &r), 1);
}
END_TEST

/* A start asked for over the bus: on the arc at a possible speed, else refused. */
START_TEST(start_allowed_on_the_track_only)
{
    const dfq_task *t = dfq_task_slotcar();
    ck_assert_ptr_nonnull(t->start_allowed);
    double L = dfq_slotcar_length();
    static const double ok[][2] = {{0, 0}, {1.5, 2.0}, {0, DFQ_SLOTCAR_MAX_SPEED}};
    static const double bad[][2] = {{-0.01, 1}, {0, -0.1}, {0, DFQ_SLOTCAR_MAX_SPEED + 0.01}, {1, NAN}, {NAN, 1}};
    dfq_task_state st = {{0}};
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++) {
        st.v[0] = ok[i][0];
        st.v[1] = ok[i][1];
        ck_assert_msg(t->start_allowed(t, &st), "(%g, %g) refused", ok[i][0], ok[i][1]);
    }
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        st.v[0] = bad[i][0];
        st.v[1] = bad[i][1];
        ck_assert_msg(!t->start_allowed(t, &st), "(%g, %g) allowed", bad[i][0], bad[i][1]);
    }
    st.v[0] = L; /* the arc is [0, L) */
    st.v[1] = 1;
    ck_assert(!t->start_allowed(t, &st));
}
END_TEST

START_TEST(image_shows_track_and_car)
{
    enum { W = DFQ_SLOTCAR_IMAGE_WIDTH, H = DFQ_SLOTCAR_IMAGE_HEIGHT };
    float a[W * H], b[W * H];
    dfq_slotcar_render(0.0, a);
    dfq_slotcar_render(5.0, b);
    int car_a = 0, track = 0, differ = 0;
    for (int i = 0; i < W * H; i++) {
        car_a += a[i] == 1.0f;
        track += a[i] == 0.5f;
        differ += a[i] != b[i];
        ck_assert(a[i] == 0.0f || a[i] == 0.5f || a[i] == 1.0f);
    }
    ck_assert_int_eq(car_a, 25); /* 5 x 5: none of it outside the image at s = 0 */
    /* the band is 0.3 m wide (3 to 4 pixel centres across) along 11.6 m (116 pixels) */
    ck_assert_int_ge(track, 3 * 100);
    ck_assert_int_le(track, 4 * 116);
    ck_assert_int_ge(differ, 10);
    /* the car at s = 0 is at (1, 0) m: pixel column 10 + margin, row from the bottom 0 + margin */
    ck_assert_float_eq(a[(H - 1 - DFQ_SLOTCAR_MARGIN) * W + 10 + DFQ_SLOTCAR_MARGIN], 1.0f);
    dfq_sensor sn = dfq_slotcar_sensor(0.0);
    uint8_t px[W * H];
    dfq_task_state st = {{0.0, 1.0}};
    ck_assert_int_eq(sn.observe(&sn, &st, NULL, px), 0);
    for (int i = 0; i < W * H; i++)
        ck_assert_uint_eq(px[i], (unsigned)floorf(255 * a[i] + 0.5f));
}
END_TEST

/* Expectimax over every action sequence of k steps, with the DP's noise rule. */
static double expectimax(double s, double v, int k)
{
    static const double node[3] = {-1.7320508075688772, 0.0, 1.7320508075688772};
    static const double weight[3] = {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0};
    if (k == 0)
        return 0;
    double best = -INFINITY;
    for (int a = 0; a < DFQ_SLOTCAR_ACTIONS; a++) {
        double q = 0;
        for (int g = 0; g < 3; g++) {
            double s1, v1, r;
            int off = dfq_slotcar_step(s, v, a, node[g], &s1, &v1, &r);
            q += weight[g] * (r + (off ? 0 : expectimax(s1, v1, k - 1)));
        }
        best = fmax(best, q);
    }
    return best;
}

START_TEST(dp_matches_expectimax_on_a_short_horizon)
{
    dfq_slotcar_dp *dp = NULL;
    ck_assert_int_eq(dfq_slotcar_dp_create(&dp, 0, 41, 3), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_slotcar_dp_create(&dp, 1160, 201, 3), 0);
    double worst = 0;
    for (double s = 0.3; s < dfq_slotcar_length(); s += 0.7)
        for (double v = 0.0; v <= 2.0; v += 0.4) {
            double exact = expectimax(s, v, 3), dpv = dfq_slotcar_dp_value(dp, 3, s, v);
            worst = fmax(worst, fabs(exact - dpv));
        }
    /* grid of 1 cm x 2 cm/s: the interpolation costs little; a crash branch near the grip
     * limit costs most (the step from 0.1 m of progress to -5) */
    ck_assert_msg(worst < 0.05, "largest difference to expectimax: %g", worst);
    dfq_slotcar_dp_destroy(dp);
}
END_TEST

static int dp_driver(void *user, int steps_left, double s, double v)
{
    return dfq_slotcar_dp_action(user, steps_left, s, v);
}

static int constant_driver(void *user, int steps_left, double s, double v)
{
    (void)steps_left, (void)s, (void)v;
    return *(const int *)user;
}

START_TEST(dp_policy_beats_every_constant_throttle)
{
    dfq_slotcar_dp *dp = NULL;
    ck_assert_int_eq(dfq_slotcar_dp_create(&dp, 232, 41, DFQ_SLOTCAR_STEPS), 0);
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    double best = dfq_slotcar_rollouts(dp_driver, dp, 10, &rng);
    double constant[DFQ_SLOTCAR_ACTIONS];
    for (int a = 0; a < DFQ_SLOTCAR_ACTIONS; a++) {
        dfq_rng_seed(&rng, 11);
        constant[a] = dfq_slotcar_rollouts(constant_driver, &a, 10, &rng);
        ck_assert_msg(best > constant[a] + 3, "DP %.2f, constant action %d %.2f", best, a, constant[a]);
    }
    /* the slow throttle never flies off and makes about 0.9 m/s; half and full fly off */
    ck_assert(constant[1] > 8 && constant[1] < 10);
    ck_assert(constant[2] < 0 && constant[3] < 0);
    /* the DP's expectation at the starts agrees with its rollouts */
    double v0 = 0;
    for (int i = 0; i < DFQ_SLOTCAR_EVAL_STARTS; i++) {
        dfq_task_state st;
        dfq_task_slotcar()->eval_start(dfq_task_slotcar(), i, &st);
        v0 += dfq_slotcar_dp_value(dp, DFQ_SLOTCAR_STEPS, st.v[0], st.v[1]) / DFQ_SLOTCAR_EVAL_STARTS;
    }
    ck_assert_msg(fabs(v0 - best) < 0.05 * best, "DP value %.3f, rollouts %.3f", v0, best);
    dfq_slotcar_dp_destroy(dp);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("slotcar");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, track_is_a_closed_rounded_rectangle);
    tcase_add_test(tc, one_step_by_hand);
    tcase_add_test(tc, flies_off_in_a_curve_too_fast_for_its_grip);
    tcase_add_test(tc, start_allowed_on_the_track_only);
    tcase_add_test(tc, image_shows_track_and_car);
    tcase_add_test(tc, dp_matches_expectimax_on_a_short_horizon);
    tcase_add_test(tc, dp_policy_beats_every_constant_throttle);
    suite_add_tcase(s, tc);
    return s;
}
