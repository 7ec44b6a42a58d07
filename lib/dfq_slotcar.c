/* dfq_slotcar.c: the slot-car racer's track, dynamics, task, reference images and the
 * dynamic-programming reference policy (dfq_slotcar.h). */
#include "dfq_slotcar.h"

#include <math.h>
#include <pthread.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_world.h"

const double dfq_slotcar_throttle[DFQ_SLOTCAR_ACTIONS] = {-1.0, 0.25, 0.5, 1.0};

/* ---- the track ---------------------------------------------------------------------------- */

/* A straight (radius 0: from (x0, y0) along (dx, dy)) or a counter-clockwise quarter circle
 * (centre (x0, y0), radius, starting at angle a0). */
typedef struct segment {
    double start, length;
    double radius;
    double x0, y0, dx, dy, a0;
} segment;

enum { N_SEGMENTS = 8 };

#define PI 3.14159265358979323846
#define QUARTER (PI / 2)
#define TW DFQ_SLOTCAR_WIDTH
#define TH DFQ_SLOTCAR_HEIGHT
#define RT DFQ_SLOTCAR_TIGHT
#define RW DFQ_SLOTCAR_WIDE
/* The arc positions where the segments start. */
#define S1 (TW - RW - RT)
#define S2 (S1 + QUARTER * RT)
#define S3 (S2 + TH - 2 * RT)
#define S4 (S3 + QUARTER * RT)
#define S5 (S4 + TW - RT - RW)
#define S6 (S5 + QUARTER * RW)
#define S7 (S6 + TH - 2 * RW)
#define TRACK_LENGTH (S7 + QUARTER * RW)

static const segment seg[N_SEGMENTS] = {
    {0, S1, 0, RW, 0, 1, 0, 0},                     /* bottom straight, east */
    {S1, S2 - S1, RT, TW - RT, RT, 0, 0, -QUARTER}, /* bottom right, tight */
    {S2, S3 - S2, 0, TW, RT, 0, 1, 0},              /* right straight, north */
    {S3, S4 - S3, RT, TW - RT, TH - RT, 0, 0, 0},   /* top right, tight */
    {S4, S5 - S4, 0, TW - RT, TH, -1, 0, 0},        /* top straight, west */
    {S5, S6 - S5, RW, RW, TH - RW, 0, 0, QUARTER},  /* top left, wide */
    {S6, S7 - S6, 0, 0, TH - RW, 0, -1, 0},         /* left straight, south */
    {S7, TRACK_LENGTH - S7, RW, RW, RW, 0, 0, PI},  /* bottom left, wide */
};

double dfq_slotcar_length(void)
{
    return TRACK_LENGTH;
}

static double wrap(double s, double L)
{
    s = fmod(s, L);
    return s < 0 ? s + L : s;
}

static int segment_at(double s)
{
    int i = N_SEGMENTS - 1;
    while (i > 0 && s < seg[i].start)
        i--;
    return i;
}

double dfq_slotcar_radius_at(double s)
{
    return seg[segment_at(wrap(s, TRACK_LENGTH))].radius;
}

void dfq_slotcar_point(double s, double *x, double *y)
{
    s = wrap(s, TRACK_LENGTH);
    const segment *g = &seg[segment_at(s)];
    double u = s - g->start;
    if (g->radius == 0) {
        *x = g->x0 + u * g->dx;
        *y = g->y0 + u * g->dy;
    } else {
        double a = g->a0 + u / g->radius;
        *x = g->x0 + g->radius * cos(a);
        *y = g->y0 + g->radius * sin(a);
    }
}

/* The largest curvature (1 / radius) on the arc [s0, s0 + d] of the track, d >= 0. */
static double max_curvature(double s0, double d)
{
    const double L = TRACK_LENGTH;
    double k = 0;
    for (int lap = 0; lap <= 1; lap++)
        for (int i = 0; i < N_SEGMENTS; i++) {
            double a = seg[i].start + lap * L, b = a + seg[i].length;
            if (seg[i].radius > 0 && a <= s0 + d && b > s0)
                k = fmax(k, 1.0 / seg[i].radius);
        }
    return k;
}

int dfq_slotcar_step(double s, double v, int action, double n, double *next_s, double *next_v, double *reward)
{
    const double L = TRACK_LENGTH;
    double u = dfq_slotcar_throttle[action];
    double a = DFQ_SLOTCAR_MOTOR * u * (1.0 + DFQ_SLOTCAR_MOTOR_NOISE * n) - DFQ_SLOTCAR_DRAG * v;
    double v1 = fmax(0.0, v + a * DFQ_SLOTCAR_DT);
    double d = 0.5 * (v + v1) * DFQ_SLOTCAR_DT;
    s = wrap(s, L);
    double vmax = fmax(v, v1);
    int off = vmax * vmax * max_curvature(s, d) > DFQ_SLOTCAR_GRIP;
    *next_s = wrap(s + d, L);
    *next_v = v1;
    *reward = off ? DFQ_SLOTCAR_CRASH : d;
    return off;
}

/* ---- the task ----------------------------------------------------------------------------- */

static void car_set(dfq_task_state *st, double s, double v)
{
    memset(st, 0, sizeof *st);
    st->v[0] = s;
    st->v[1] = v;
}

static void car_random_start(const dfq_task *t, dfq_rng *rng, dfq_task_state *st)
{
    (void)t;
    double s = dfq_rng_uniform(rng) * dfq_slotcar_length();
    car_set(st, s, dfq_rng_uniform(rng));
}

static void car_eval_start(const dfq_task *t, int i, dfq_task_state *st)
{
    (void)t;
    car_set(st, i * dfq_slotcar_length() / DFQ_SLOTCAR_EVAL_STARTS, 0.5 * (i % 3));
}

static void car_step(const dfq_task *t, const dfq_task_state *st, int action, dfq_rng *rng, dfq_task_state *next,
                     double *reward, int *terminal)
{
    (void)t;
    double s, v;
    *terminal = dfq_slotcar_step(st->v[0], st->v[1], action, dfq_rng_normal(rng), &s, &v, reward);
    car_set(next, s, v);
}

static int car_success(const dfq_task *t, int terminal, int timeout)
{
    (void)t;
    return !terminal && timeout; /* it stayed on the track to the end */
}

/* A start asked for over the bus: on the track's arc [0, L) at a speed the car can have. */
static int car_start_allowed(const dfq_task *t, const dfq_task_state *st)
{
    (void)t;
    double s = st->v[0], v = st->v[1];
    return s >= 0 && s < dfq_slotcar_length() && v >= 0 && v <= DFQ_SLOTCAR_MAX_SPEED;
}

static const char *const car_actions[DFQ_SLOTCAR_ACTIONS] = {"brake", "slow", "half", "full"};
static const char *const car_states[2] = {"position", "speed"};

static const dfq_task slotcar = {
    .name = "slotcar",
    .state_dim = 2,
    .num_actions = DFQ_SLOTCAR_ACTIONS,
    .step_cap = DFQ_SLOTCAR_STEPS,
    .num_eval_starts = DFQ_SLOTCAR_EVAL_STARTS,
    .action_names = car_actions,
    .state_names = car_states,
    .random_start = car_random_start,
    .eval_start = car_eval_start,
    .step = car_step,
    .success = car_success,
    .optimal_return = NULL, /* known only as a mean over the motor noise: dfq_slotcar_rollouts */
    .start_allowed = car_start_allowed,
    .self = NULL,
};

const dfq_task *dfq_task_slotcar(void)
{
    return &slotcar;
}

/* ---- the images --------------------------------------------------------------------------- */

/* Distance from (x, y) to the track's centre line. */
static double centre_distance(double x, double y)
{
    double best = INFINITY;
    for (int i = 0; i < N_SEGMENTS; i++) {
        const segment *g = &seg[i];
        double d;
        if (g->radius == 0) {
            double u = fmin(fmax((x - g->x0) * g->dx + (y - g->y0) * g->dy, 0.0), g->length);
            d = hypot(x - (g->x0 + u * g->dx), y - (g->y0 + u * g->dy));
        } else {
            double a = atan2(y - g->y0, x - g->x0) - g->a0;
            a = wrap(a, 2 * PI);
            d = a <= QUARTER ? fabs(hypot(x - g->x0, y - g->y0) - g->radius) : INFINITY;
        }
        best = fmin(best, d);
    }
    return best;
}

enum { IMAGE_PIXELS = DFQ_SLOTCAR_IMAGE_WIDTH * DFQ_SLOTCAR_IMAGE_HEIGHT };
/* The track without the car, [H][W] row-major, top row first: 0.5 on the track, 0 beside it;
 * computed once (its distances to the centre line cost 8 segments per pixel, most of an
 * image's time), shared read-only by every thread after pthread_once. */
static float track_image[IMAGE_PIXELS];
static pthread_once_t track_once = PTHREAD_ONCE_INIT;

static void draw_track(void)
{
    enum { W = DFQ_SLOTCAR_IMAGE_WIDTH, H = DFQ_SLOTCAR_IMAGE_HEIGHT, M = DFQ_SLOTCAR_MARGIN };
    const double ppm = DFQ_SLOTCAR_PIXELS_PER_METRE;
    for (int row = 0; row < H; row++)
        for (int col = 0; col < W; col++) {
            double x = (col - M + 0.5) / ppm, y = (H - 1 - row - M + 0.5) / ppm;
            track_image[row * W + col] = centre_distance(x, y) <= DFQ_SLOTCAR_TRACK_HALF_WIDTH ? 0.5f : 0.0f;
        }
}

void dfq_slotcar_render(double s, float *pixels)
{
    enum { W = DFQ_SLOTCAR_IMAGE_WIDTH, H = DFQ_SLOTCAR_IMAGE_HEIGHT, M = DFQ_SLOTCAR_MARGIN };
    const double ppm = DFQ_SLOTCAR_PIXELS_PER_METRE;
    pthread_once(&track_once, draw_track);
    memcpy(pixels, track_image, sizeof track_image);
    double x, y;
    dfq_slotcar_point(s, &x, &y);
    int cx = (int)floor(ppm * x) + M, cy = (int)floor(ppm * y) + M; /* counted from the bottom */
    for (int dy = -DFQ_SLOTCAR_CAR_HALF; dy <= DFQ_SLOTCAR_CAR_HALF; dy++)
        for (int dx = -DFQ_SLOTCAR_CAR_HALF; dx <= DFQ_SLOTCAR_CAR_HALF; dx++) {
            int c = cx + dx, r = H - 1 - (cy + dy);
            if (c >= 0 && c < W && r >= 0 && r < H)
                pixels[r * W + c] = 1.0f;
        }
}

static int car_observe(const dfq_sensor *sn, const dfq_task_state *st, dfq_rng *rng, uint8_t *pixels)
{
    enum { N = IMAGE_PIXELS };
    float f[N];
    dfq_slotcar_render(st->v[0], f);
    if (sn->sigma > 0)
        dfq_world_add_noise(f, N, sn->sigma, rng);
    dfq_world_quantize(f, N, pixels);
    return DFQ_OK;
}

dfq_sensor dfq_slotcar_sensor(double sigma)
{
    return (dfq_sensor){DFQ_SLOTCAR_IMAGE_WIDTH, DFQ_SLOTCAR_IMAGE_HEIGHT, car_observe, NULL, sigma};
}

/* ---- dynamic programming ------------------------------------------------------------------- */

struct dfq_slotcar_dp {
    int n_s, n_v, steps;
    double L, ds, dv;
    double *value; /* [steps + 1][n_s][n_v]: the optimal return with k steps left */
};

/* Three-point Gauss-Hermite rule for E f(n), n ~ N(0, 1). */
static const double gh_node[3] = {-1.7320508075688772, 0.0, 1.7320508075688772};
static const double gh_weight[3] = {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0};

double dfq_slotcar_dp_value(const dfq_slotcar_dp *dp, int k, double s, double v)
{
    k = k < 0 ? 0 : k > dp->steps ? dp->steps : k; /* beyond the horizon: its last layer */
    const double *V = dp->value + (size_t)k * dp->n_s * dp->n_v;
    double fs = wrap(s, dp->L) / dp->ds, fv = fmin(fmax(v, 0.0), DFQ_SLOTCAR_MAX_SPEED) / dp->dv;
    int i0 = (int)floor(fs), j0 = (int)floor(fv);
    double a = fs - i0, b = fv - j0;
    i0 %= dp->n_s;
    int i1 = (i0 + 1) % dp->n_s;
    if (j0 >= dp->n_v - 1) {
        j0 = dp->n_v - 2;
        b = 1.0;
    }
    const double *r0 = V + (size_t)i0 * dp->n_v, *r1 = V + (size_t)i1 * dp->n_v;
    return (1 - a) * ((1 - b) * r0[j0] + b * r0[j0 + 1]) + a * ((1 - b) * r1[j0] + b * r1[j0 + 1]);
}

/* The expected return of action `action` from (s, v) with k steps left (k >= 1). */
static double q_value(const dfq_slotcar_dp *dp, int k, double s, double v, int action)
{
    double q = 0;
    for (int g = 0; g < 3; g++) {
        double s1, v1, r;
        int off = dfq_slotcar_step(s, v, action, gh_node[g], &s1, &v1, &r);
        q += gh_weight[g] * (r + (off ? 0.0 : dfq_slotcar_dp_value(dp, k - 1, s1, v1)));
    }
    return q;
}

int dfq_slotcar_dp_action(const dfq_slotcar_dp *dp, int k, double s, double v)
{
    int best = 0;
    double best_q = -INFINITY;
    for (int a = 0; a < DFQ_SLOTCAR_ACTIONS; a++) {
        double q = q_value(dp, k < 1 ? 1 : k, s, v, a);
        if (q > best_q) {
            best_q = q;
            best = a;
        }
    }
    return best;
}

int dfq_slotcar_dp_create(dfq_slotcar_dp **out, int n_s, int n_v, int steps)
{
    *out = NULL;
    if (n_s < 4 || n_v < 2 || steps < 1 || (size_t)n_s > SIZE_MAX / (size_t)n_v ||
        (size_t)n_s * (size_t)n_v > SIZE_MAX / sizeof(double) / ((size_t)steps + 1))
        return DFQ_ERR_INVALID;
    dfq_slotcar_dp *dp = dfq_calloc(1, sizeof *dp);
    if (!dp)
        return DFQ_ERR_NOMEM;
    dp->n_s = n_s;
    dp->n_v = n_v;
    dp->steps = steps;
    dp->L = dfq_slotcar_length();
    dp->ds = dp->L / n_s;
    dp->dv = DFQ_SLOTCAR_MAX_SPEED / (n_v - 1);
    size_t layer = (size_t)n_s * n_v;
    dp->value = dfq_calloc((size_t)(steps + 1) * layer, sizeof *dp->value);
    if (!dp->value) {
        dfq_free(dp);
        return DFQ_ERR_NOMEM;
    }
    for (int k = 1; k <= steps; k++)
        for (int i = 0; i < n_s; i++)
            for (int j = 0; j < n_v; j++) {
                double s = i * dp->ds, v = j * dp->dv, best = -INFINITY;
                for (int a = 0; a < DFQ_SLOTCAR_ACTIONS; a++)
                    best = fmax(best, q_value(dp, k, s, v, a));
                dp->value[(size_t)k * layer + (size_t)i * n_v + j] = best;
            }
    *out = dp;
    return DFQ_OK;
}

void dfq_slotcar_dp_destroy(dfq_slotcar_dp *dp)
{
    if (!dp)
        return;
    dfq_free(dp->value);
    dfq_free(dp);
}

double dfq_slotcar_rollouts(dfq_slotcar_driver driver, void *user, int rollouts, dfq_rng *rng)
{
    double total = 0;
    int episodes = 0;
    for (int i = 0; i < DFQ_SLOTCAR_EVAL_STARTS; i++)
        for (int r = 0; r < rollouts; r++, episodes++) {
            dfq_task_state st;
            car_eval_start(&slotcar, i, &st);
            double s = st.v[0], v = st.v[1];
            for (int k = DFQ_SLOTCAR_STEPS; k >= 1; k--) {
                double reward;
                int off = dfq_slotcar_step(s, v, driver(user, k, s, v), dfq_rng_normal(rng), &s, &v, &reward);
                total += reward;
                if (off)
                    break;
            }
        }
    return episodes ? total / episodes : 0;
}
