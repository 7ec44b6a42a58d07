/* test_frames.c: the loop's two-frame input (dfq_loop_config.frames = 2, lib/dfq_frames.h):
 * the codes the loop computes and the training set its autoencoder sees are exactly those of
 * the pairs (previous, current) built here independently from the episodes fed (an episode's
 * first image paired with itself); the observations are still stored once, single images;
 * an episode that starts on the image the last one ended on is paired with itself; sizes
 * that do not split into two frames, and frames other than 1 or 2, are refused. The
 * acting and evaluation side runs in the smoke test experiment_slotcar_frames. */
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_check.h"
#include "dfq_encoder.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_loop.h"
#include "dfq_rng.h"

#define PX 24 /* 6 x 4 images; the pair is one 6 x 8 image */
#define MAX_OBS 64

static void frames_config(dfq_loop_config *cfg)
{
    dfq_loop_config_default(cfg);
    strcpy(cfg->topology, "6x8,12,2");
    cfg->frames = 2;
    cfg->first_training = 10;
    cfg->autoencoder.pretrain_epochs = cfg->autoencoder.pretrain_epochs_local = 2;
    cfg->autoencoder.finetune_epochs = 3;
    cfg->autoencoder.threads = 1;
    cfg->seed = 5;
}

/* The episodes fed, as the test sees them: each observation's image and the pair expected. */
typedef struct record {
    uint8_t image[MAX_OBS][PX], pair[MAX_OBS][2 * PX];
    size_t n;
} record;

/* One episode of `steps` random images into loop and rec, starting at image `start` (NULL: a
 * random one), its first transition's flags first_flag, its last's last_flag (terminal, a
 * timeout, or 0: given up). */
static void feed_episode_from(dfq_loop *loop, dfq_rng *rng, const uint8_t *start, int steps, unsigned first_flag,
                              unsigned last_flag, record *rec)
{
    uint8_t img[PX], next[PX];
    for (size_t i = 0; i < PX; i++)
        img[i] = start ? start[i] : (uint8_t)dfq_rng_below(rng, 256);
    size_t first = rec->n;
    memcpy(rec->image[rec->n], img, PX);
    memcpy(rec->pair[rec->n], img, PX); /* the first image repeated */
    memcpy(rec->pair[rec->n] + PX, img, PX);
    rec->n++;
    for (int k = 0; k < steps; k++) {
        for (size_t i = 0; i < PX; i++)
            next[i] = (uint8_t)dfq_rng_below(rng, 256);
        unsigned flags = (k == steps - 1 ? last_flag : 0) | (k == 0 ? first_flag : 0);
        ck_assert_int_eq(dfq_loop_add_transition_images(loop, img, (int)(k % 4), -1.0, next, flags, NULL),
                         DFQ_OK);
        ck_assert_uint_lt(rec->n, MAX_OBS);
        memcpy(rec->image[rec->n], next, PX);
        memcpy(rec->pair[rec->n], img, PX);
        memcpy(rec->pair[rec->n] + PX, next, PX);
        rec->n++;
        memcpy(img, next, PX);
    }
    ck_assert_uint_eq(dfq_loop_observations(loop), rec->n);
    ck_assert(rec->n > first);
}

static void feed_episode(dfq_loop *loop, dfq_rng *rng, int steps, record *rec)
{
    feed_episode_from(loop, rng, NULL, steps, 0, DFQ_FQI_TERMINAL, rec);
}

static void as_floats(const uint8_t *bytes, size_t n, float *x)
{
    for (size_t i = 0; i < n; i++)
        x[i] = (float)bytes[i] * (1.0f / 255.0f);
}

/* The loop's codes are the current encoder's codes of the expected pairs, bit for bit; and
 * not those of the current image repeated, past an episode's start (the test can fail). */
static void check_codes(const dfq_loop *loop, const record *rec)
{
    size_t encoded = 0, d = dfq_net_outputs(dfq_loop_encoder(loop)), differ = 0;
    const float *codes = dfq_loop_codes(loop, &encoded);
    ck_assert_uint_eq(encoded, rec->n);
    dfq_encoder *enc = NULL;
    ck_assert_int_eq(dfq_encoder_create(&enc, dfq_loop_encoder(loop), 1), DFQ_OK);
    float x[2 * PX], z[8], z_same[8];
    uint8_t same[2 * PX];
    for (size_t k = 0; k < rec->n; k++) {
        ck_assert_mem_eq(dfq_loop_observation(loop, k), rec->image[k], PX); /* stored once, single */
        as_floats(rec->pair[k], 2 * PX, x);
        ck_assert_int_eq(dfq_encoder_encode(enc, x, z), DFQ_OK);
        ck_assert_msg(memcmp(z, codes + k * d, d * sizeof *z) == 0, "observation %zu: code differs", k);
        dfq_frames_stack(NULL, rec->image[k], PX, same);
        as_floats(same, 2 * PX, x);
        ck_assert_int_eq(dfq_encoder_encode(enc, x, z_same), DFQ_OK);
        differ += memcmp(z_same, z, d * sizeof *z) != 0;
    }
    ck_assert_uint_gt(differ, rec->n / 2);
    dfq_encoder_destroy(enc);
}

START_TEST(pairs_are_previous_and_current)
{
    dfq_loop_config cfg;
    frames_config(&cfg);
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    ck_assert_uint_eq(dfq_loop_pixels(loop), PX);
    ck_assert_uint_eq(dfq_loop_frames(loop), 2);
    static record rec;
    rec.n = 0;
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    feed_episode(loop, &rng, 4, &rec);
    feed_episode(loop, &rng, 3, &rec);
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK); /* the random encoder */
    ck_assert_int_eq(r.trained, 0);
    check_codes(loop, &rec);
    feed_episode(loop, &rng, 5, &rec); /* 15 observations: the first training */
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.trained, 1);
    check_codes(loop, &rec);
    /* the training set: at the next training (30 observations) the current net's error on it
     * (previous_error) is its error on the expected pairs */
    dfq_net *gen1 = NULL;
    const dfq_net *ae = dfq_loop_autoencoder(loop);
    ck_assert_int_eq(dfq_net_slice(&gen1, ae, 0, ae->n_layers), DFQ_OK);
    feed_episode(loop, &rng, 15, &rec); /* 31: past 2 x 15, the next training */
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.trained, 1);
    float *x = dfq_alloc(rec.n * 2 * PX * sizeof *x);
    ck_assert_ptr_nonnull(x);
    as_floats(&rec.pair[0][0], rec.n * 2 * PX, x);
    double want;
    ck_assert_int_eq(dfq_autoencoder_error(gen1, x, NULL, rec.n, 1, &want), DFQ_OK);
    ck_assert_msg(r.previous_error == want, "previous error %.17g, on the pairs %.17g", r.previous_error, want);
    dfq_free(x);
    dfq_net_destroy(gen1);
    check_codes(loop, &rec);
    dfq_loop_destroy(loop);
}
END_TEST

/* An episode that starts on the image the last one ended on (byte for byte: a noise-free
 * world back in the same state) is acted on as (s0, s0); the loop stores that start again,
 * so its code is the one of (s0, s0), not of (the last episode's previous image, s0); so
 * after an episode given up without an end when the start is marked (DFQ_LOOP_EPISODE_START,
 * as the trainer marks a step 0). With one frame the image is still stored once. */
START_TEST(a_start_on_the_last_image_is_paired_with_itself)
{
    dfq_loop_config cfg;
    frames_config(&cfg);
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    static record rec;
    rec.n = 0;
    dfq_rng rng;
    dfq_rng_seed(&rng, 4);
    feed_episode_from(loop, &rng, NULL, 4, 0, DFQ_FQI_TIMEOUT, &rec);
    feed_episode_from(loop, &rng, rec.image[rec.n - 1], 4, 0, DFQ_FQI_TERMINAL, &rec);
    feed_episode_from(loop, &rng, rec.image[rec.n - 1], 5, 0, DFQ_FQI_TIMEOUT, &rec); /* 15: trains */
    dfq_loop_report r;
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    ck_assert_int_eq(r.trained, 1);
    check_codes(loop, &rec);
    feed_episode_from(loop, &rng, NULL, 3, 0, 0, &rec); /* given up */
    feed_episode_from(loop, &rng, rec.image[rec.n - 1], 3, DFQ_LOOP_EPISODE_START, DFQ_FQI_TIMEOUT, &rec);
    ck_assert_int_eq(dfq_loop_update(loop, &r), DFQ_OK);
    check_codes(loop, &rec);
    dfq_loop_destroy(loop);
    /* one frame: the same images, the starts not stored again (and the results as before) */
    frames_config(&cfg);
    cfg.frames = 1;
    strcpy(cfg.topology, "6x4,12,2");
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_OK);
    ck_assert_uint_eq(rec.n, 24); /* the first three episodes: observations 0-4, 5-9, 10-15 */
    for (size_t k = 0; k + 1 < 16; k++) {
        if (k == 4 || k == 9)
            continue; /* k + 1: an episode's start */
        unsigned flags = k == 3 || k == 14 ? DFQ_FQI_TIMEOUT : k == 8 ? DFQ_FQI_TERMINAL : 0;
        ck_assert_int_eq(dfq_loop_add_transition_images(loop, rec.image[k], 0, -1.0, rec.image[k + 1], flags, NULL),
                         DFQ_OK);
    }
    ck_assert_uint_eq(dfq_loop_transitions(loop), 13);
    ck_assert_uint_eq(dfq_loop_observations(loop), 14);
    dfq_loop_destroy(loop);
}
END_TEST

START_TEST(sizes_must_split_into_two_frames)
{
    dfq_loop_config cfg;
    frames_config(&cfg);
    dfq_loop *loop = NULL;
    strcpy(cfg.topology, "5x5,12,2"); /* 25 inputs: no two equal frames */
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    frames_config(&cfg);
    cfg.frames = 3;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    cfg.frames = 0;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), DFQ_ERR_INVALID);
    ck_assert_ptr_null(loop);
    ck_assert_uint_eq(dfq_frames_per_input(48, 24), 2);
    ck_assert_uint_eq(dfq_frames_per_input(24, 24), 1);
    ck_assert_uint_eq(dfq_frames_per_input(25, 24), 0);
    ck_assert_uint_eq(dfq_frames_per_input(72, 24), 0);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("frames");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60); /* milliseconds of training: far below */
    tcase_add_test(tc, pairs_are_previous_and_current);
    tcase_add_test(tc, a_start_on_the_last_image_is_paired_with_itself);
    tcase_add_test(tc, sizes_must_split_into_two_frames);
    suite_add_tcase(s, tc);
    return s;
}
