/* test_slotcar_codes.c: the slot car's reference images carry its position through the
 * autoencoder. An autoencoder of the slot-car topology, trained with the library's default
 * schedule on 2000 noisy images of the car at random positions, must give 2-D codes from
 * which the position of 1000 other images is read back by their nearest training codes
 * (5 neighbours, a circular mean on the lap) to within 0.3 m on average. With the earlier
 * 3 x 3 car on the grey band the same measurement gave 2.0-2.3 m (a random guess: 2.9 m):
 * the noise drowned the car (docs/tasks.md). Slow: about a minute at one thread. */
#include "dfq_check.h"
#include <math.h>
#include <stdlib.h>

#include "dfq_autoencoder.h"
#include "dfq_engine.h"
#include "dfq_net.h"
#include "dfq_rng.h"
#include "dfq_slotcar.h"
#include "dfq_world.h"

enum { W = DFQ_SLOTCAR_IMAGE_WIDTH, H = DFQ_SLOTCAR_IMAGE_HEIGHT, PIXELS = W * H };
enum { TRAIN = 2000, TEST = 1000, NEIGHBOURS = 5 };

/* images [count][PIXELS] in [0, 1] as the sensor quantises them, the car at pos [count] */
static void make_images(float *images, double *pos, size_t count, dfq_rng *rng)
{
    uint8_t bytes[PIXELS];
    for (size_t i = 0; i < count; i++) {
        float *img = images + i * PIXELS;
        pos[i] = dfq_rng_uniform(rng) * dfq_slotcar_length();
        dfq_slotcar_render(pos[i], img);
        dfq_world_add_noise(img, PIXELS, 0.1, rng);
        dfq_world_quantize(img, PIXELS, bytes);
        for (int k = 0; k < PIXELS; k++)
            img[k] = bytes[k] / 255.0f;
    }
}

/* The position of code z read from its NEIGHBOURS nearest training codes, circular on the lap. */
static double position_from_code(const float *z, const float *codes, const double *pos)
{
    double best[NEIGHBOURS];
    size_t at[NEIGHBOURS] = {0};
    for (int k = 0; k < NEIGHBOURS; k++)
        best[k] = INFINITY;
    for (size_t i = 0; i < TRAIN; i++) {
        double dx = z[0] - codes[2 * i], dy = z[1] - codes[2 * i + 1], d = dx * dx + dy * dy;
        int k = NEIGHBOURS - 1;
        if (d >= best[k])
            continue;
        for (; k > 0 && best[k - 1] > d; k--) {
            best[k] = best[k - 1];
            at[k] = at[k - 1];
        }
        best[k] = d;
        at[k] = i;
    }
    const double L = dfq_slotcar_length(), turn = 2 * acos(-1.0);
    double c = 0, s = 0;
    for (int k = 0; k < NEIGHBOURS; k++) {
        c += cos(turn * pos[at[k]] / L);
        s += sin(turn * pos[at[k]] / L);
    }
    double p = atan2(s, c) / turn * L;
    return p < 0 ? p + L : p;
}

START_TEST(codes_tell_the_position)
{
    float *images = malloc(sizeof(float) * PIXELS * (TRAIN + TEST));
    float *codes = malloc(sizeof(float) * 2 * (TRAIN + TEST));
    double *pos = malloc(sizeof(double) * (TRAIN + TEST));
    ck_assert(images && codes && pos);
    dfq_rng rng;
    dfq_rng_seed(&rng, 1);
    make_images(images, pos, TRAIN + TEST, &rng);

    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.threads = 1;
    dfq_net *ae = NULL, *encoder = NULL;
    ck_assert_int_eq(dfq_autoencoder_train_best(&ae, "48x32,r9:16x11,64,2", 1, 1, images, TRAIN, &cfg,
                                                NULL, NULL), 0);
    ck_assert_int_eq(dfq_autoencoder_encoder(&encoder, ae), 0);
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, encoder, 1, 0), 0);
    ck_assert_int_eq(dfq_engine_forward(engine, images, TRAIN + TEST, encoder->n_layers, codes), 0);

    const double L = dfq_slotcar_length();
    double sum = 0;
    int far = 0;
    for (size_t t = TRAIN; t < TRAIN + TEST; t++) {
        double err = fabs(position_from_code(codes + 2 * t, codes, pos) - pos[t]);
        err = fmin(err, L - err);
        sum += err;
        far += err > 0.5;
    }
    ck_assert_msg(sum / TEST < 0.3, "mean position error %.3f m", sum / TEST);
    ck_assert_msg(far < TEST / 10, "%d of %d positions off by more than 0.5 m", far, TEST);
    dfq_engine_destroy(engine);
    dfq_net_destroy(encoder);
    dfq_net_destroy(ae);
    free(images);
    free(codes);
    free(pos);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("slotcar_codes");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 900);
    tcase_add_test(tc, codes_tell_the_position);
    suite_add_tcase(s, tc);
    return s;
}
