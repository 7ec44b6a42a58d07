/* test_alloc_failures.c: every allocation of the library's main paths fails once, and each
 * time the path returns DFQ_ERR_NOMEM and leaves nothing allocated (dfq_alloc.h).
 *
 * A sweep runs an operation once without failures and counts its allocations N
 * (dfq_alloc_calls); then for n = 1 .. N it makes the n-th allocation from the start fail
 * (dfq_alloc_fail_after(n): it and every later one), runs the operation again and asserts
 * DFQ_ERR_NOMEM and that dfq_alloc_live() is back where it was; finally n = N + 1 must
 * succeed again. An operation creates, uses and destroys its objects, returning the first
 * error; after a failed create it asserts that *out is NULL. Each sweep prints its N, so
 * the log gives the number of allocation-failure cases covered (docs/reliability.md).
 *
 * Paths: creating and training an autoencoder (pre-training, fine-tuning, error; one and
 * two threads), model files (save and load, buffer and file, policies, Q-functions), FQI
 * (transition sets, the three approximators, k-means, create, iterate, transfer, solve,
 * value maps) and the DFQ loop (create, add transitions, updates with a first and a second
 * autoencoder, transfer, the model file, the agent's policy and, with the regular grid, the
 * greedy evaluation). Sizes are small, as each path runs once per allocation it makes.
 */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_eval.h"
#include "dfq_fqi.h"
#include "dfq_kmeans.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_policy.h"

typedef int (*op_fn)(void *ctx);

/* The sweep described above; returns N. */
static long sweep(const char *name, op_fn op, void *ctx)
{
    long live = dfq_alloc_live();
    long c0 = dfq_alloc_calls();
    int rc = op(ctx);
    long n_alloc = dfq_alloc_calls() - c0;
    ck_assert_msg(rc == DFQ_OK, "%s: the run without failures gave %s", name, dfq_error_name(rc));
    ck_assert_msg(dfq_alloc_live() == live, "%s: %ld blocks leaked without failures", name,
                  dfq_alloc_live() - live);
    ck_assert_msg(n_alloc > 0, "%s: no allocations to fail", name);
    for (long n = 1; n <= n_alloc; n++) {
        dfq_alloc_fail_after(n);
        rc = op(ctx);
        dfq_alloc_fail_after(0); /* before any assertion: a failed one ends the test */
        ck_assert_msg(rc == DFQ_ERR_NOMEM, "%s: allocation %ld of %ld failed, got %s", name, n,
                      n_alloc, dfq_error_name(rc));
        ck_assert_msg(dfq_alloc_live() == live, "%s: allocation %ld of %ld failed, %ld blocks leaked",
                      name, n, n_alloc, dfq_alloc_live() - live);
    }
    dfq_alloc_fail_after(n_alloc + 1);
    rc = op(ctx);
    dfq_alloc_fail_after(0);
    ck_assert_msg(rc == DFQ_OK, "%s: with allocation %ld failing (beyond the last) got %s", name,
                  n_alloc + 1, dfq_error_name(rc));
    ck_assert_int_eq(dfq_alloc_live(), live);
    printf("alloc-failures: %-34s %6ld allocations, each failed: NOMEM, no leak\n", name, n_alloc);
    fflush(stdout);
    return n_alloc;
}

#define TRY(call)                                                                            \
    do {                                                                                     \
        if ((rc = (call)) != DFQ_OK)                                                         \
            goto done;                                                                       \
    } while (0)

/* A create call: on failure *out (ptr, set to a sentinel first) must be NULL again. */
static char sentinel;
#define CREATE(ptr, call)                                                                    \
    do {                                                                                     \
        (ptr) = (void *)&sentinel;                                                           \
        if ((rc = (call)) != DFQ_OK) {                                                       \
            ck_assert_msg((void *)(ptr) == NULL, "failed %s left its output set", #call);    \
            goto done;                                                                       \
        }                                                                                    \
    } while (0)

/* ---- autoencoders ---- */

#define AE_TOPOLOGY "6x6,r3:4x4,c3:3x3,5,2"
#define AE_IMAGES 12

typedef struct ae_ctx {
    float images[AE_IMAGES * 36];
    int threads;
} ae_ctx;

static int op_autoencoder(void *p)
{
    ae_ctx *c = p;
    dfq_net *ae = NULL, *enc = NULL;
    int rc;
    CREATE(ae, dfq_autoencoder_create(&ae, AE_TOPOLOGY, 3));
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = cfg.pretrain_epochs_local = 2;
    cfg.finetune_epochs = 2;
    cfg.pretrain_stop = cfg.finetune_stop = (dfq_train_stop){1e-3, 1, 0}; /* their windows too */
    cfg.threads = c->threads;
    dfq_autoencoder_report rep;
    double err = 0.0;
    TRY(dfq_autoencoder_train(ae, c->images, AE_IMAGES, &cfg, &rep));
    TRY(dfq_autoencoder_error(ae, c->images, NULL, AE_IMAGES, c->threads, &err));
    CREATE(enc, dfq_autoencoder_encoder(&enc, ae));
done:
    dfq_net_destroy(enc);
    dfq_net_destroy(ae);
    return rc;
}

/* Two candidates, one epoch each: a failure in the second training must free the first net. */
static int op_train_best(void *p)
{
    ae_ctx *c = p;
    dfq_net *best = NULL;
    int rc;
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = cfg.pretrain_epochs_local = 1;
    cfg.finetune_epochs = 1;
    cfg.threads = 1;
    CREATE(best, dfq_autoencoder_train_best(&best, AE_TOPOLOGY, 3, 2, c->images, AE_IMAGES, &cfg,
                                            NULL, NULL));
done:
    dfq_net_destroy(best);
    return rc;
}

static void fill_images(float *images, size_t n, size_t pixels, uint64_t seed)
{
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    for (size_t i = 0; i < n * pixels; i++)
        images[i] = (float)dfq_rng_uniform(&rng);
}

START_TEST(autoencoder_create_and_train)
{
    ae_ctx c;
    fill_images(c.images, AE_IMAGES, 36, 1);
    c.threads = 1;
    sweep("autoencoder create+train, 1 thread", op_autoencoder, &c);
    c.threads = 2;
    sweep("autoencoder create+train, 2 threads", op_autoencoder, &c);
    sweep("autoencoder, best of 2 candidates", op_train_best, &c);
}
END_TEST

/* ---- model files ---- */

typedef struct model_ctx {
    dfq_net *ae, *enc;
    uint8_t *net_file, *policy_file, *q_bytes;
    size_t net_len, policy_len, q_len;
    char path[64], out_path[64];
} model_ctx;

static int op_load_models(void *p)
{
    model_ctx *c = p;
    dfq_net *a = NULL, *b = NULL;
    dfq_policy *pol = NULL;
    dfq_approx *q = NULL;
    uint8_t *buf = NULL, *file = NULL;
    size_t len = 0, file_len = 0;
    int rc, generation = -1;
    CREATE(a, dfq_model_load_net_buffer(c->net_file, c->net_len, c->ae, &a));
    CREATE(b, dfq_model_load_net(c->path, c->ae, &b));
    ck_assert_int_eq(memcmp(a->params, b->params, a->n_params * sizeof *a->params), 0);
    CREATE(q, dfq_approx_deserialize(&q, c->q_bytes, c->q_len, NULL));
    CREATE(pol, dfq_policy_from_model(&pol, c->policy_file, c->policy_len, 4, 1, &generation));
    ck_assert_int_eq(generation, 4);
    CREATE(buf, dfq_model_save_net_buffer(b, &buf, &len));
    ck_assert_uint_eq(len, c->net_len);
    TRY(dfq_model_save_net(b, c->out_path));
    CREATE(file, dfq_model_read_file(c->out_path, &file, &file_len));
    ck_assert_uint_eq(file_len, c->net_len);
    ck_assert_int_eq(memcmp(file, c->net_file, file_len), 0);
done:
    dfq_free(buf);
    dfq_free(file);
    dfq_policy_destroy(pol);
    dfq_approx_destroy(q);
    dfq_net_destroy(b);
    dfq_net_destroy(a);
    return rc;
}

START_TEST(model_loading)
{
    model_ctx c;
    memset(&c, 0, sizeof c);
    snprintf(c.path, sizeof c.path, "/tmp/dfq_test_alloc_%ld.dfqm", (long)getpid());
    snprintf(c.out_path, sizeof c.out_path, "/tmp/dfq_test_alloc_%ld_out.dfqm", (long)getpid());
    ck_assert_int_eq(dfq_autoencoder_create(&c.ae, "30x30,r9:6x6,c3:4x4,2", 2), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_encoder(&c.enc, c.ae), DFQ_OK);
    ck_assert_int_eq(dfq_model_save_net_buffer(c.ae, &c.net_file, &c.net_len), DFQ_OK);
    ck_assert_int_eq(dfq_model_save_net(c.ae, c.path), DFQ_OK);
    /* a Q-function on the encoder's 2-D codes, and a policy model file holding both */
    size_t cells[2] = {5, 4};
    float lo[2] = {0, 0}, hi[2] = {1, 1}, z[16];
    uint8_t act[8];
    uint32_t group[8];
    double target[8];
    for (int t = 0; t < 8; t++) {
        z[2 * t] = 0.1f * (float)t;
        z[2 * t + 1] = 0.9f - 0.1f * (float)t;
        act[t] = (uint8_t)(t % 4);
        target[t] = -t;
    }
    dfq_approx *q = NULL;
    ck_assert_int_eq(dfq_approx_create_grid(&q, 2, 4, cells, lo, hi), DFQ_OK);
    ck_assert_int_eq(dfq_approx_bind(q, z, act, 8, group), DFQ_OK);
    ck_assert_int_eq(dfq_approx_fit(q, group, target, 8), DFQ_OK);
    c.q_len = dfq_approx_serialized_size(q);
    c.q_bytes = dfq_alloc(c.q_len);
    ck_assert_int_eq(dfq_approx_serialize(q, c.q_bytes, c.q_len, NULL), DFQ_OK);
    uint8_t *enc_bytes = NULL;
    size_t enc_len = 0;
    ck_assert_int_eq(dfq_model_net_encode(c.enc, &enc_bytes, &enc_len), DFQ_OK);
    const char meta[] = "generation=4\nobservations=8\n";
    dfq_model_section s[3] = {{DFQ_MODEL_NET, enc_bytes, enc_len},
                              {DFQ_MODEL_QFUNCTION, c.q_bytes, c.q_len},
                              {DFQ_MODEL_META, (const uint8_t *)meta, sizeof meta - 1}};
    ck_assert_int_eq(dfq_model_pack(s, 3, &c.policy_file, &c.policy_len), DFQ_OK);
    dfq_free(enc_bytes);
    dfq_approx_destroy(q);

    sweep("model files: load, save, policy", op_load_models, &c);

    unlink(c.path);
    unlink(c.out_path);
    dfq_free(c.net_file);
    dfq_free(c.policy_file);
    dfq_free(c.q_bytes);
    dfq_net_destroy(c.enc);
    dfq_net_destroy(c.ae);
}
END_TEST

/* ---- FQI ---- */

#define FQI_N 300

typedef struct fqi_ctx {
    float z[FQI_N * 2], zn[FQI_N * 2], z3[FQI_N * 3], zn3[FQI_N * 3];
    int action[FQI_N];
    double reward[FQI_N];
    unsigned flags[FQI_N];
} fqi_ctx;

static int make_set(const fqi_ctx *c, size_t dim, dfq_fqi_transitions **out)
{
    /* capacity 8: the set grows several times while it is filled */
    int rc;
    CREATE(*out, dfq_fqi_transitions_create(out, dim, 8));
    const float *z = dim == 2 ? c->z : c->z3, *zn = dim == 2 ? c->zn : c->zn3;
    for (size_t t = 0; t < FQI_N && !rc; t++)
        rc = dfq_fqi_transitions_add(*out, z + t * dim, c->action[t], c->reward[t], zn + t * dim,
                                     c->flags[t]);
done:
    return rc;
}

static int op_fqi(void *p)
{
    const fqi_ctx *c = p;
    dfq_fqi_transitions *set2 = NULL, *set3 = NULL;
    dfq_approx *grid = NULL, *irr = NULL, *ker = NULL, *copy = NULL;
    dfq_fqi *f_grid = NULL, *f_irr = NULL;
    float *centres = NULL;
    int rc;
    TRY(make_set(c, 2, &set2));
    TRY(make_set(c, 3, &set3));
    float lo[3], hi[3];
    TRY(dfq_fqi_transitions_bounds(set2, lo, hi));
    size_t cells[2] = {10, 10};
    CREATE(grid, dfq_approx_create_grid(&grid, 2, 4, cells, lo, hi));
    CREATE(f_grid, dfq_fqi_create(&f_grid, grid, set2));
    dfq_fqi_config cfg;
    dfq_fqi_config_default(&cfg);
    dfq_fqi_stats st;
    TRY(dfq_fqi_iterate(f_grid, &cfg, &st));
    /* a new 3-D feature space: k-means centres, transfer from the grid, iterate */
    dfq_kmeans_config km;
    dfq_kmeans_config_default(&km, 12);
    km.restarts = 2;
    km.iterations = 10;
    dfq_rng rng;
    dfq_rng_seed(&rng, 3);
    centres = dfq_alloc(12 * 3 * sizeof *centres);
    if (!centres) {
        rc = DFQ_ERR_NOMEM;
        goto done;
    }
    TRY(dfq_kmeans(c->z3, FQI_N, 3, &km, &rng, centres, NULL));
    CREATE(irr, dfq_approx_create_irregular(&irr, 3, 4, 12, centres));
    CREATE(f_irr, dfq_fqi_create(&f_irr, irr, set3));
    TRY(dfq_fqi_transfer(f_irr, grid, set2, cfg.gamma));
    TRY(dfq_fqi_iterate(f_irr, &cfg, &st));
    /* the kernel averager in one call, a clone and a value map */
    CREATE(ker, dfq_approx_create_kernel(&ker, 2, 4, 0.1, DFQ_APPROX_DEFAULT_CUTOFF, 8));
    TRY(dfq_fqi_solve(ker, set2, &cfg, &st));
    CREATE(copy, dfq_approx_clone(&copy, irr));
    size_t n[2] = {8, 8};
    double values[64];
    TRY(dfq_fqi_value_map(grid, lo, hi, n, values, NULL, NULL));
done:
    dfq_free(centres);
    dfq_fqi_destroy(f_grid);
    dfq_fqi_destroy(f_irr);
    dfq_approx_destroy(copy);
    dfq_approx_destroy(ker);
    dfq_approx_destroy(irr);
    dfq_approx_destroy(grid);
    dfq_fqi_transitions_destroy(set2);
    dfq_fqi_transitions_destroy(set3);
    return rc;
}

START_TEST(fqi_create_transfer_iterate)
{
    static fqi_ctx c;
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    for (int t = 0; t < FQI_N; t++) {
        for (int i = 0; i < 2; i++) {
            c.z[2 * t + i] = (float)dfq_rng_uniform(&rng);
            c.zn[2 * t + i] = (float)dfq_rng_uniform(&rng);
        }
        for (int i = 0; i < 3; i++) {
            c.z3[3 * t + i] = c.z[2 * t + i % 2] * (1.0f + (float)i);
            c.zn3[3 * t + i] = c.zn[2 * t + i % 2] * (1.0f + (float)i);
        }
        c.action[t] = (int)dfq_rng_below(&rng, 4);
        c.reward[t] = -1.0;
        c.flags[t] = t % 17 == 0 ? DFQ_FQI_TERMINAL : (t % 20 == 19 ? DFQ_FQI_TIMEOUT : 0);
    }
    sweep("FQI: sets, grid/k-means/kernel, transfer", op_fqi, &c);
}
END_TEST

/* ---- the DFQ loop ---- */

#define WALK 16

typedef struct loop_ctx {
    uint8_t images[WALK + 1][900];
    int action[WALK];
    double reward[WALK];
    unsigned flags[WALK];
    dfq_approx_kind kind;
} loop_ctx;

static int op_loop(void *p)
{
    const loop_ctx *c = p;
    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    strcpy(cfg.topology, "30x30,r9:6x6,2");
    cfg.first_training = 4; /* autoencoders at 4, 8 and 16 observations */
    cfg.autoencoder.pretrain_epochs = cfg.autoencoder.pretrain_epochs_local = 1;
    cfg.autoencoder.finetune_epochs = 1;
    cfg.autoencoder.threads = 1;
    cfg.approximator = c->kind;
    cfg.grid_cells = 6;
    cfg.irregular_centres = 4;
    cfg.seed = 5;
    dfq_loop *loop = NULL;
    dfq_policy *pol = NULL;
    uint8_t *model = NULL;
    size_t len = 0;
    int rc;
    CREATE(loop, dfq_loop_create(&loop, &cfg));
    int generations = 0, transferred = 0;
    for (int t = 0; t < WALK; t++) {
        TRY(dfq_loop_add_transition_images(loop, c->images[t], c->action[t], c->reward[t],
                                           c->images[t + 1], c->flags[t], NULL));
        if (t % 4 == 3) {
            dfq_loop_report r;
            TRY(dfq_loop_update(loop, &r));
            generations = r.generation;
            transferred += r.transferred;
        }
    }
    ck_assert_int_ge(generations, 2);
    ck_assert_int_ge(transferred, 1);
    CREATE(model, dfq_loop_model(loop, &model, &len));
    CREATE(pol, dfq_policy_from_model(&pol, model, len, 4, 1, NULL));
    if (c->kind == DFQ_APPROX_GRID) { /* the evaluation does not depend on the approximator */
        dfq_rng rng;
        dfq_rng_seed(&rng, 1);
        dfq_eval_result res;
        dfq_sensor sensor = dfq_task_maze_sensor(0.1);
        TRY(dfq_eval_run(dfq_task_maze(), &sensor, pol, &rng, &res));
    }
done:
    dfq_policy_destroy(pol);
    dfq_free(model);
    dfq_loop_destroy(loop);
    return rc;
}

START_TEST(dfq_loop_create_add_update)
{
    static loop_ctx c;
    dfq_rng rng;
    dfq_rng_seed(&rng, 21);
    dfq_state s = dfq_world_random_start(&rng);
    ck_assert_int_eq(dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, c.images[0]), DFQ_OK);
    for (int t = 0; t < WALK; t++) { /* a random walk; a goal restarts at a random state */
        int terminal = 0;
        c.action[t] = (int)dfq_rng_below(&rng, 4);
        dfq_state n = dfq_world_step(s, c.action[t], &c.reward[t], &terminal);
        c.flags[t] = terminal ? DFQ_FQI_TERMINAL : 0;
        s = terminal ? dfq_world_random_start(&rng) : n;
        ck_assert_int_eq(dfq_eval_observe(s, 30, 30, 5, 0.1, &rng, c.images[t + 1]), DFQ_OK);
    }
    c.kind = DFQ_APPROX_GRID;
    sweep("DFQ loop, regular grid", op_loop, &c);
    c.kind = DFQ_APPROX_IRREGULAR;
    sweep("DFQ loop, irregular grid", op_loop, &c);
    c.kind = DFQ_APPROX_KERNEL;
    sweep("DFQ loop, kernel averager", op_loop, &c);
}
END_TEST

/* An assertion inside an operation ends the test with failures still switched on. */
static void failures_off(void)
{
    dfq_alloc_fail_after(0);
}

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("alloc_failures");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 1200);
    tcase_add_checked_fixture(tc, failures_off, failures_off);
    tcase_add_test(tc, autoencoder_create_and_train);
    tcase_add_test(tc, model_loading);
    tcase_add_test(tc, fqi_create_transfer_iterate);
    tcase_add_test(tc, dfq_loop_create_add_update);
    suite_add_tcase(s, tc);
    return s;
}
