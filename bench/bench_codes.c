/* bench_codes.c: dfq-bench-codes, how precisely an autoencoder's codes tell the slot car's
 * position and speed (issue 17): the measurement behind the velocity features. It trains an
 * autoencoder of a given topology on noisy images of the car at random positions (the
 * reference sensor's images), takes the mean code of noisy images every TABLE_STEP m around
 * the lap (a table) and, at test positions spread over the lap, reads codes back as the position of their
 * nearest table entry (a perfect decoder of the code, whatever shape its curve has):
 *  - the position of noisy images: RMS and median error, the share off by more than 0.5 m;
 *  - the speed in one step's two codes: for a car moving at v m/s, two noisy images 0.1 v m
 *    apart, the difference of their positions read back over 0.1 s; its mean, RMS error and
 *    median error at v = 0.5, 1, 2 and 3 m/s;
 *  - the correlation of |z - z_prev| (what an averager of the velocity features (z, z - z_prev)
 *    sees) with v, over speeds drawn uniformly from [0, 4] m/s.
 * A code whose position error is larger than a step's travel (0.05-0.4 m) carries no speed in
 * its change. The figures of the measurements are in docs/tasks.md.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_stats.h"
#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_autoencoder_options.h"
#include "dfq_cli.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_net.h"
#include "dfq_options.h"
#include "dfq_rng.h"
#include "dfq_slotcar.h"
#include "dfq_world.h"

#define PROGRAM "dfq-bench-codes"

enum { W = DFQ_SLOTCAR_IMAGE_WIDTH, H = DFQ_SLOTCAR_IMAGE_HEIGHT, PIXELS = W * H };
enum { NOISY_PER_POSITION = 8, NUM_SPEEDS = 4 };
static const double test_speeds[NUM_SPEEDS] = {0.5, 1.0, 2.0, 3.0};
#define STEP_SECONDS DFQ_SLOTCAR_DT /* the slot car's step */
#define TABLE_STEP 0.01  /* m between the mean codes a code is read back from */
#define TABLE_NOISY 16   /* noisy images a table entry averages */
#define MAX_CODE 16      /* code numbers at most */

typedef struct codes_options {
    const char *topology;
    long seed, train, test, threads;
    double noise;
    dfq_autoencoder_config ae; /* the training's schedule (its own option group) */
} codes_options;

#define O codes_options
static const dfq_opt codes_table[] = {
    DFQ_OPT_STRING_ENTRY(O, topology, "topology", "T", "the autoencoder: the syntax of dfq-train-ae, e.g.\n"
                         "'48x32,r9:16x11,64,2' (the slot car's)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, seed, "seed", 0, 0x7fffffffL, "S",
                      "the images, their noise and the autoencoder's weights"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, train, "train", 10, 1000000, "N", "training images"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, test, "test", 10, 100000, "N",
                      "test positions, evenly spread over the lap"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, noise, "noise", 0, 1, "SIGMA", "the images' noise"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, threads, "threads", 0, 1024, "N",
                      "training threads (0: one per processor)"),
};
#undef O

/* The reference sensor's image of the car at s (noise sigma from rng), as the DFQ loop gives
 * it to an encoder. */
static int car_image(double s, double sigma, dfq_rng *rng, float *img)
{
    uint8_t bytes[PIXELS];
    dfq_sensor sn = dfq_slotcar_sensor(sigma);
    dfq_task_state st = {{s, 0.0}};
    int rc = sn.observe(&sn, &st, rng, bytes);
    dfq_world_unquantize(bytes, PIXELS, img);
    return rc;
}

/* The code of one image, z[d]. */
static int encode(dfq_engine *engine, const dfq_net *encoder, const float *img, float *z)
{
    return dfq_engine_forward(engine, img, 1, encoder->n_layers, z);
}

/* The code z[d] of the sensor's image of the car at s (img: room for the image). */
static int encode_car(dfq_engine *engine, const dfq_net *encoder, double s, double sigma,
                      dfq_rng *rng, float *img, float *z)
{
    int rc = car_image(s, sigma, rng, img);
    return rc ? rc : encode(engine, encoder, img, z);
}

/* The expected code every TABLE_STEP m around the lap (the mean code of TABLE_NOISY noisy
 * images: noise clipped at black and white shifts the codes, so noise-free images would not
 * do): a code is read back as the position of its nearest entry (a perfect decoder of the
 * code, whatever its shape). */
typedef struct code_table {
    size_t n, d;
    float *z; /* [n][d] */
} code_table;

static int table_build(dfq_engine *engine, const dfq_net *encoder, size_t d, double sigma,
                       dfq_rng *rng, float *img, code_table *t)
{
    t->d = d;
    t->n = (size_t)ceil(dfq_slotcar_length() / TABLE_STEP);
    t->z = dfq_alloc(t->n * d * sizeof *t->z);
    if (!t->z)
        return DFQ_ERR_NOMEM;
    int images = sigma > 0 ? TABLE_NOISY : 1;
    for (size_t k = 0; k < t->n; k++) {
        float *zk = t->z + k * d, z[MAX_CODE];
        memset(zk, 0, d * sizeof *zk);
        for (int j = 0; j < images; j++) {
            int rc = encode_car(engine, encoder, (double)k * TABLE_STEP, sigma, rng, img, z);
            if (rc)
                return rc;
            for (size_t i = 0; i < d; i++)
                zk[i] += z[i] / (float)images;
        }
    }
    return DFQ_OK;
}

static double table_position(const code_table *t, const float *z)
{
    double best = INFINITY;
    size_t at = 0;
    for (size_t k = 0; k < t->n; k++) {
        double e = 0;
        for (size_t i = 0; i < t->d; i++) {
            double u = (double)z[i] - t->z[k * t->d + i];
            e += u * u;
        }
        if (e < best) {
            best = e;
            at = k;
        }
    }
    return (double)at * TABLE_STEP;
}

/* b - a along the lap, in (-L/2, L/2]. */
static double lap_difference(double a, double b)
{
    const double L = dfq_slotcar_length();
    double d = fmod(b - a, L);
    if (d > L / 2)
        d -= L;
    if (d <= -L / 2)
        d += L;
    return d;
}

typedef struct codes_stats {
    double err_sq, *err_abs, speed_sum[NUM_SPEEDS], speed_sq[NUM_SPEEDS];
    double *speed_abs[NUM_SPEEDS]; /* [test]: |speed read - speed| */
    long n, far;
} codes_stats;

/* At test position s: NOISY_PER_POSITION noisy codes read back, and a one-step pair of noisy
 * images at every test speed. */
static int measure_at(dfq_engine *engine, const dfq_net *encoder, const code_table *t, double s,
                      double sigma, dfq_rng *rng, codes_stats *st, float *img)
{
    float z1[MAX_CODE], z2[MAX_CODE];
    int rc;
    for (int k = 0; k < NOISY_PER_POSITION; k++) {
        if ((rc = encode_car(engine, encoder, s, sigma, rng, img, z1)))
            return rc;
        double e = fabs(lap_difference(s, table_position(t, z1)));
        st->err_sq += e * e;
        st->err_abs[st->n * NOISY_PER_POSITION + k] = e;
        st->far += e > 0.5;
    }
    for (int j = 0; j < NUM_SPEEDS; j++) {
        double step = test_speeds[j] * STEP_SECONDS;
        rc = encode_car(engine, encoder, s - step / 2, sigma, rng, img, z1);
        rc = rc ? rc : encode_car(engine, encoder, s + step / 2, sigma, rng, img, z2);
        if (rc)
            return rc;
        double v = lap_difference(table_position(t, z1), table_position(t, z2)) / STEP_SECONDS;
        st->speed_sum[j] += v;
        st->speed_sq[j] += (v - test_speeds[j]) * (v - test_speeds[j]);
        st->speed_abs[j][st->n] = fabs(v - test_speeds[j]);
    }
    st->n++;
    return DFQ_OK;
}

/* Correlation of |z(s + v dt) - z(s)| (two noisy images) with v ~ U[0, 4] at random s. */
static int speed_correlation(dfq_engine *engine, const dfq_net *encoder, size_t d, double sigma,
                             long pairs, dfq_rng *rng, float *img, double *corr)
{
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (long k = 0; k < pairs; k++) {
        float z1[MAX_CODE], z2[MAX_CODE];
        double s = dfq_rng_uniform(rng) * dfq_slotcar_length();
        double v = DFQ_SLOTCAR_MAX_SPEED * dfq_rng_uniform(rng);
        int rc;
        rc = encode_car(engine, encoder, s, sigma, rng, img, z1);
        rc = rc ? rc : encode_car(engine, encoder, s + v * STEP_SECONDS, sigma, rng, img, z2);
        if (rc)
            return rc;
        double m = 0;
        for (size_t i = 0; i < d; i++)
            m += (double)(z2[i] - z1[i]) * (z2[i] - z1[i]);
        m = sqrt(m);
        sx += v;
        sy += m;
        sxx += v * v;
        syy += m * m;
        sxy += v * m;
    }
    double n = (double)pairs, cov = sxy / n - sx * sy / n / n;
    double vx = sxx / n - sx * sx / n / n, vy = syy / n - sy * sy / n / n;
    *corr = vx > 0 && vy > 0 ? cov / sqrt(vx * vy) : 0.0;
    return DFQ_OK;
}

static int train(const codes_options *o, dfq_net **ae, double *secs)
{
    size_t n = (size_t)o->train;
    float *images = dfq_alloc(n * PIXELS * sizeof *images);
    if (!images)
        return DFQ_ERR_NOMEM;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o->seed);
    int rc = DFQ_OK;
    for (size_t i = 0; rc == DFQ_OK && i < n; i++)
        rc = car_image(dfq_rng_uniform(&rng) * dfq_slotcar_length(), o->noise, &rng, images + i * PIXELS);
    dfq_autoencoder_config cfg = o->ae;
    cfg.threads = (int)o->threads;
    dfq_autoencoder_report rep;
    double t0 = bench_clock_s(CLOCK_MONOTONIC);
    if (rc == DFQ_OK)
        rc = dfq_autoencoder_train_best(ae, o->topology, (uint64_t)o->seed, 1, images, n, &cfg, &rep,
                                        NULL);
    *secs = bench_clock_s(CLOCK_MONOTONIC) - t0;
    if (rc == DFQ_OK)
        printf("trained on %zu images in %.1f s: reconstruction error %.2f per image\n", n, *secs,
               rep.final_error);
    dfq_free(images);
    return rc;
}

static int run(const codes_options *o)
{
    dfq_net *ae = NULL, *encoder = NULL;
    dfq_engine *engine = NULL;
    code_table table = {0};
    double secs, corr = 0;
    codes_stats st = {0};
    float *img = dfq_alloc(PIXELS * sizeof *img);
    st.err_abs = dfq_alloc((size_t)o->test * NOISY_PER_POSITION * sizeof *st.err_abs);
    int rc = img && st.err_abs ? DFQ_OK : DFQ_ERR_NOMEM;
    for (int j = 0; j < NUM_SPEEDS; j++)
        if (!(st.speed_abs[j] = dfq_alloc((size_t)o->test * sizeof *st.speed_abs[j])))
            rc = DFQ_ERR_NOMEM;
    rc = rc ? rc : train(o, &ae, &secs);
    rc = rc ? rc : dfq_autoencoder_encoder(&encoder, ae);
    rc = rc ? rc : dfq_engine_create(&engine, encoder, 1, 0);
    size_t d = encoder ? dfq_net_outputs(encoder) : 0;
    if (rc == DFQ_OK && d > MAX_CODE)
        rc = DFQ_ERR_SIZE;
    dfq_rng rng;
    dfq_rng_seed(&rng, (uint64_t)o->seed + 1000);
    rc = rc ? rc : table_build(engine, encoder, d, o->noise, &rng, img, &table);
    const double L = dfq_slotcar_length();
    for (long k = 0; rc == DFQ_OK && k < o->test; k++)
        rc = measure_at(engine, encoder, &table, L * ((double)k + 0.5) / (double)o->test, o->noise,
                        &rng, &st, img);
    if (rc == DFQ_OK)
        rc = speed_correlation(engine, encoder, d, o->noise, 4 * o->test, &rng, img, &corr);
    if (rc == DFQ_OK) {
        long m = st.n * NOISY_PER_POSITION;
        double rms = sqrt(st.err_sq / (double)m), median = summarize(st.err_abs, (size_t)m).med;
        double speed_median[NUM_SPEEDS];
        for (int j = 0; j < NUM_SPEEDS; j++)
            speed_median[j] = summarize(st.speed_abs[j], (size_t)st.n).med;
        printf("code: %zu numbers; read back by the nearest of %zu mean codes %g m apart\n", d,
               table.n, TABLE_STEP);
        printf("position: RMS error %.3f m, median %.3f m, %.1f %% off by more than 0.5 m\n", rms,
               median, 100.0 * (double)st.far / (double)m);
        for (int j = 0; j < NUM_SPEEDS; j++)
            printf("speed %.1f m/s read from one step's two codes: mean %.2f, RMS error %.2f m/s, "
                   "median %.2f m/s\n", test_speeds[j], st.speed_sum[j] / (double)st.n,
                   sqrt(st.speed_sq[j] / (double)st.n), speed_median[j]);
        printf("correlation of |z - z_prev| with the speed (v uniform on [0, %g] m/s): %.3f\n",
               DFQ_SLOTCAR_MAX_SPEED, corr);
        printf("summary: topology,seed,seconds,position_rms,position_median,speed1_rms,"
               "speed1_median,correlation\n");
        printf("summary %s,%ld,%.1f,%.4f,%.4f,%.3f,%.3f,%.3f\n", o->topology, o->seed, secs, rms,
               median, sqrt(st.speed_sq[1] / (double)st.n), speed_median[1], corr);
    }
    dfq_free(table.z);
    dfq_engine_destroy(engine);
    dfq_net_destroy(encoder);
    dfq_net_destroy(ae);
    dfq_free(st.err_abs);
    for (int j = 0; j < NUM_SPEEDS; j++)
        dfq_free(st.speed_abs[j]);
    dfq_free(img);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    codes_options o = {.topology = "48x32,r9:16x11,64,2", .seed = 1, .train = 2000, .test = 500,
                       .threads = 1, .noise = 0.1};
    dfq_autoencoder_config_default(&o.ae);
    int check_only = 0;
    dfq_opt_group groups[] = {{NULL, codes_table, DFQ_OPT_COUNT(codes_table), &o},
                              dfq_autoencoder_options_group("Training", &o.ae)};
    dfq_opts opts = {.program = PROGRAM,
                     .about = "How precisely an autoencoder's codes tell the slot car's position "
                              "and speed: the measurement behind the velocity features.",
                     .groups = groups, .ngroups = 2, .checks_after = &check_only};
    int prc = dfq_opts_parse(&opts, argc, argv, NULL);
    dfq_opts_free(&opts);
    if (prc)
        return dfq_opts_exit_status(prc);
    size_t inputs = 0;
    int bad = dfq_autoencoder_topology_check(PROGRAM, o.topology, &inputs);
    if (bad)
        return bad;
    if (inputs != PIXELS) {
        fprintf(stderr, "%s: --topology '%s' takes %zu inputs, the slot car's images %d x %d = %d "
                        "(try --help)\n", PROGRAM, o.topology, inputs, W, H, PIXELS);
        return 2;
    }
    if ((bad = dfq_autoencoder_options_check(PROGRAM, &o.ae)) || check_only)
        return bad;
    int rc = run(&o);
    if (rc < 0) {
        fprintf(stderr, "%s: %s\n", PROGRAM, dfq_strerror(rc));
        return 1;
    }
    return 0;
}
