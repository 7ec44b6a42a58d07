/* dfq_slotcar.h: a slot-car racer, the first task whose velocity matters (after Kietzmann &
 * Riedmiller 2009 and Lange, Riedmiller & Voigtlaender 2012; the model is our own).
 *
 * The track, seen from above, is a rounded rectangle of DFQ_SLOTCAR_WIDTH x
 * DFQ_SLOTCAR_HEIGHT metres driven counter-clockwise: four straights and four quarter
 * circles, two tight ones (bottom right, top right: radius DFQ_SLOTCAR_TIGHT) and two wide
 * ones (top left, bottom left: DFQ_SLOTCAR_WIDE). Arc position 0 is the start of the bottom
 * straight. The state is (arc position s in [0, L), speed v >= 0).
 *
 * Every DFQ_SLOTCAR_DT seconds the driver picks one of four throttle levels: brake (-1),
 * slow (0.25: a top speed that no curve throws off), half (0.5) or full (1). The acceleration is
 *     a = DFQ_SLOTCAR_MOTOR * u * (1 + DFQ_SLOTCAR_MOTOR_NOISE * n) - DFQ_SLOTCAR_DRAG * v,
 * n ~ N(0, 1) drawn once per step (motor noise); the speed follows a over the step (never
 * below 0) and the position the mean speed. The car flies off the track when its lateral
 * acceleration v^2 / r exceeds DFQ_SLOTCAR_GRIP anywhere on the arc it covers in a step
 * (with the larger of its speeds at the step's ends): the reward is then
 * DFQ_SLOTCAR_CRASH and the episode ends (terminal). Otherwise the reward is the progress
 * along the track in metres. An episode has DFQ_SLOTCAR_STEPS steps.
 *
 * Training episodes start anywhere on the track at a speed uniform in [0, 1] m/s, so the
 * position alone does not tell the speed; the evaluation starts are DFQ_SLOTCAR_EVAL_STARTS
 * fixed positions spread over the track with speeds 0, 0.5 and 1 m/s in turn.
 *
 * The reference images: the track a grey band (0.5) DFQ_SLOTCAR_TRACK_HALF_WIDTH either side
 * of its centre line on a black floor, the car a square of 1.0, 2 * DFQ_SLOTCAR_CAR_HALF + 1
 * pixels wide, at its position,
 * DFQ_SLOTCAR_PIXELS_PER_METRE pixels per metre with a margin; the maze's noise model.
 *
 * The reference policy: dynamic programming on the true state (dfq_slotcar_dp): the optimal
 * finite-horizon policy of the evaluation's criterion (the undiscounted return of
 * DFQ_SLOTCAR_STEPS steps) on a grid over (s, v), with the motor noise integrated by a
 * three-point Gauss-Hermite rule and bilinear interpolation between grid points.
 */
#ifndef DFQ_SLOTCAR_H
#define DFQ_SLOTCAR_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_rng.h"
#include "dfq_task.h"

#define DFQ_SLOTCAR_WIDTH 4.0          /* m */
#define DFQ_SLOTCAR_HEIGHT 2.4         /* m */
#define DFQ_SLOTCAR_TIGHT 0.4          /* m: radius of the two tight curves */
#define DFQ_SLOTCAR_WIDE 1.0           /* m: radius of the two wide curves */
#define DFQ_SLOTCAR_DT 0.1             /* s per step */
#define DFQ_SLOTCAR_MOTOR 3.0          /* m/s^2 at full throttle */
#define DFQ_SLOTCAR_MOTOR_NOISE 0.1    /* relative standard deviation of the motor's push */
#define DFQ_SLOTCAR_DRAG 0.8           /* 1/s */
#define DFQ_SLOTCAR_GRIP 3.0           /* m/s^2 of lateral acceleration before flying off */
#define DFQ_SLOTCAR_CRASH (-5.0)       /* reward of flying off */
#define DFQ_SLOTCAR_STEPS 100          /* steps per episode */
#define DFQ_SLOTCAR_ACTIONS 4
#define DFQ_SLOTCAR_EVAL_STARTS 24
#define DFQ_SLOTCAR_MAX_SPEED 4.0      /* m/s: above the top speed (3.75), the DP grid's end */

#define DFQ_SLOTCAR_PIXELS_PER_METRE 10
#define DFQ_SLOTCAR_CAR_HALF 2         /* pixels either side of the car's centre pixel: 5 x 5 */
#define DFQ_SLOTCAR_MARGIN 4           /* pixels around the track's outline */
#define DFQ_SLOTCAR_IMAGE_WIDTH (40 + 2 * DFQ_SLOTCAR_MARGIN)
#define DFQ_SLOTCAR_IMAGE_HEIGHT (24 + 2 * DFQ_SLOTCAR_MARGIN)
#define DFQ_SLOTCAR_TRACK_HALF_WIDTH 0.15 /* m */

/* The throttle of each action: brake, slow, half, full. */
extern const double dfq_slotcar_throttle[DFQ_SLOTCAR_ACTIONS];

/* Length of the track's centre line (m). */
double dfq_slotcar_length(void);
/* The radius of the curve at arc position s (any real s, taken modulo the length); 0 on a
 * straight. */
double dfq_slotcar_radius_at(double s);
/* The point (x, y) (m, origin at the outline's bottom left corner) at arc position s. */
void dfq_slotcar_point(double s, double *x, double *y);

/* One step from (s, v) with throttle action a and motor noise n (a draw of N(0, 1)):
 * the next (s, v) (s in [0, L)), the reward, and 1 if the car flew off. */
int dfq_slotcar_step(double s, double v, int action, double n, double *next_s, double *next_v, double *reward);

/* The slot car as a task (dfq_task.h): state (s, v), actions brake, slow, half, full. */
const dfq_task *dfq_task_slotcar(void);

/* Noise-free image of the car at s: DFQ_SLOTCAR_IMAGE_WIDTH x _HEIGHT floats in [0, 1],
 * row 0 at the top. */
void dfq_slotcar_render(double s, float *pixels);
/* The reference sensor: dfq_slotcar_render, N(0, sigma^2) noise, 8-bit quantisation. */
dfq_sensor dfq_slotcar_sensor(double sigma);

/* The dynamic-programming reference. */
typedef struct dfq_slotcar_dp dfq_slotcar_dp;
/* Solves the finite-horizon problem of `steps` steps on a grid of n_s x n_v points
 * (s in [0, L), v in [0, DFQ_SLOTCAR_MAX_SPEED]). 0, DFQ_ERR_INVALID, DFQ_ERR_NOMEM. */
int dfq_slotcar_dp_create(dfq_slotcar_dp **out, int n_s, int n_v, int steps);
void dfq_slotcar_dp_destroy(dfq_slotcar_dp *dp);
/* The optimal expected return of the `steps_left` remaining steps from (s, v) (interpolated;
 * steps_left is clamped to 0 .. the horizon). */
double dfq_slotcar_dp_value(const dfq_slotcar_dp *dp, int steps_left, double s, double v);
/* The optimal action with steps_left steps to go from (s, v). */
int dfq_slotcar_dp_action(const dfq_slotcar_dp *dp, int steps_left, double s, double v);

/* A driver of the true state for rollouts: the DP policy, or a constant throttle. */
typedef int (*dfq_slotcar_driver)(void *user, int steps_left, double s, double v);
/* Mean return of `rollouts` episodes from every evaluation start with motor noise from rng
 * (each start rolled out `rollouts` times): the reference figures of the docs. */
double dfq_slotcar_rollouts(dfq_slotcar_driver driver, void *user, int rollouts, dfq_rng *rng);

#endif
