/* test_dataset.c: dfq-dataset's perfect sampling (paper section V-A): the positions are the
 * 775 free agent pixels, spread evenly (image i at position i mod 775, which this test
 * enumerates on its own), noise-free images equal lib's reference render, noisy ones have
 * the stated noise, the seed reproduces the set, PNGs are written, bad arguments exit 2. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "dfq_obslog.h"
#include "dfq_world.h"

static char dir[64];

static void setup(void)
{
    snprintf(dir, sizeof dir, "/tmp/dfq_test_dataset_%ld", (long)getpid());
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p '%s'", dir, dir);
    ck_assert_int_eq(system(cmd), 0);
}

static void teardown(void)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
}

static int run(const char *args)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' %s 2>/dev/null", DFQ_DATASET_BIN, args);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The free agent pixels of the 30 x 30 image, enumerated independently: the 36 cells of
 * 5 x 5 pixels minus the 5 wall cells. Bottom pixel row first, left to right. */
static int free_positions(int pos[900][2])
{
    int n = 0;
    for (int py = 0; py < 30; py++)
        for (int px = 0; px < 30; px++) {
            int col = px / 5, row = py / 5;
            int wall = (col == 2 && row <= 2) || (col == 0 && (row == 1 || row == 5));
            if (!wall) {
                pos[n][0] = px;
                pos[n][1] = py;
                n++;
            }
        }
    return n;
}

START_TEST(noise_free_positions_spread_evenly)
{
    int pos[900][2];
    int npos = free_positions(pos);
    ck_assert_int_eq(npos, 775); /* the paper's 900 - 125 */
    char args[512], path[128];
    snprintf(path, sizeof path, "%s/clean.lcmlog", dir);
    snprintf(args, sizeof args, "--count 1550 --noise 0 --out '%s'", path);
    ck_assert_int_eq(run(args), 0);
    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), 0);
    ck_assert_uint_eq(log.count, 1550);
    ck_assert_uint_eq(log.malformed, 0);
    ck_assert_int_eq(log.width, 30);
    ck_assert_int_eq(log.height, 30);
    static int hits[30][30];
    memset(hits, 0, sizeof hits);
    float ref[900];
    uint8_t want[900];
    for (size_t i = 0; i < log.count; i++) {
        const int *p = pos[i % 775];
        double x = log.states[2 * i], y = log.states[2 * i + 1];
        ck_assert_double_eq(x, (p[0] + 0.5) / 5.0);
        ck_assert_double_eq(y, (p[1] + 0.5) / 5.0);
        hits[p[1]][p[0]]++;
        dfq_world_render((dfq_state){x, y}, 30, 30, 5, ref);
        dfq_world_quantize(ref, 900, want);
        ck_assert_msg(memcmp(log.pixels + i * 900, want, 900) == 0, "image %zu differs", i);
    }
    for (int k = 0; k < npos; k++)
        ck_assert_int_eq(hits[pos[k][1]][pos[k][0]], 2);
    dfq_obslog_free(&log);
}
END_TEST

START_TEST(paper_set_noise_and_halves)
{
    int pos[900][2];
    free_positions(pos);
    char args[512], path[128], path2[128], path3[128], png[128];
    snprintf(path, sizeof path, "%s/noisy.lcmlog", dir);
    snprintf(png, sizeof png, "%s/png", dir);
    snprintf(args, sizeof args, "--count 6200 --noise 0.1 --seed 4 --out '%s' --png-dir '%s' --png-count 3",
             path, png);
    ck_assert_int_eq(run(args), 0);
    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), 0);
    ck_assert_uint_eq(log.count, 6200);
    /* training half 0..3099 and testing half 3100..6199: each position 4 times in each */
    static int train[30][30], test[30][30];
    memset(train, 0, sizeof train);
    memset(test, 0, sizeof test);
    double e1 = 0, e2 = 0;
    long nw = 0;
    float ref[900];
    for (size_t i = 0; i < log.count; i++) {
        int px = (int)floor(5 * log.states[2 * i]), py = (int)floor(5 * log.states[2 * i + 1]);
        ck_assert(px == pos[i % 775][0] && py == pos[i % 775][1]);
        (i < 3100 ? train : test)[py][px]++;
        dfq_world_render((dfq_state){log.states[2 * i], log.states[2 * i + 1]}, 30, 30, 5, ref);
        for (int k = 0; k < 900; k++)
            if (ref[k] == 0.5f) { /* wall pixels: unclipped noise (5 sigma away from 0 and 1) */
                double d = log.pixels[i * 900 + k] / 255.0 - 0.5;
                e1 += d;
                e2 += d * d;
                nw++;
            }
    }
    for (int k = 0; k < 775; k++) {
        ck_assert_int_eq(train[pos[k][1]][pos[k][0]], 4);
        ck_assert_int_eq(test[pos[k][1]][pos[k][0]], 4);
    }
    ck_assert_int_gt(nw, 6200L * 110); /* 125 wall pixels, fewer where the agent overlaps */
    /* mean 0 (se 0.00011), sd 0.1 (+ quantisation 1/(255 sqrt 12) in quadrature: 0.10006) */
    ck_assert_double_eq_tol(e1 / nw, 0.0, 0.001);
    ck_assert_double_eq_tol(sqrt(e2 / nw), 0.10006, 0.001);
    /* PNGs of 3 observations, noisy and noise-free */
    static const long idx[3] = {0, 258, 516}; /* k * 775 / 3 */
    for (int k = 0; k < 3; k++)
        for (int v = 0; v < 2; v++) {
            char f[256];
            snprintf(f, sizeof f, "%s/obs_%05ld_%s.png", png, idx[k], v ? "noisy" : "clean");
            FILE *fp = fopen(f, "rb");
            ck_assert_msg(fp != NULL, "missing %s", f);
            unsigned char sig[8];
            ck_assert_uint_eq(fread(sig, 1, 8, fp), 8);
            fclose(fp);
            ck_assert(sig[0] == 0x89 && sig[1] == 'P' && sig[2] == 'N' && sig[3] == 'G');
        }

    /* the same seed gives the same images, another seed others */
    snprintf(path2, sizeof path2, "%s/again.lcmlog", dir);
    snprintf(args, sizeof args, "--count 100 --noise 0.1 --seed 4 --out '%s'", path2);
    ck_assert_int_eq(run(args), 0);
    snprintf(path3, sizeof path3, "%s/other.lcmlog", dir);
    snprintf(args, sizeof args, "--count 100 --noise 0.1 --seed 5 --out '%s'", path3);
    ck_assert_int_eq(run(args), 0);
    dfq_obslog a, b;
    ck_assert_int_eq(dfq_obslog_read(path2, NULL, &a), 0);
    ck_assert_int_eq(dfq_obslog_read(path3, NULL, &b), 0);
    ck_assert_mem_eq(a.pixels, log.pixels, 100 * 900);
    ck_assert(memcmp(b.pixels, log.pixels, 100 * 900) != 0);
    dfq_obslog_free(&a);
    dfq_obslog_free(&b);
    dfq_obslog_free(&log);
}
END_TEST

START_TEST(bad_arguments_exit_2)
{
    static const char *bad[] = {"", "--count 0 --out x", "--count 10 --noise -1 --out x",
                                "--out", "--frob 1 --out x", "--seed abc --out x", "--ppm 0 --out x"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++)
        ck_assert_msg(run(bad[k]) == 2, "'%s' did not exit 2", bad[k]);
    ck_assert_int_eq(run("--help >/dev/null"), 0);
    ck_assert_int_eq(run("--count 5 --out /nonexistent/dir/x.lcmlog"), 1);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("dataset");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, noise_free_positions_spread_evenly);
    tcase_add_test(tc, paper_set_noise_and_halves);
    tcase_add_test(tc, bad_arguments_exit_2);
    tcase_set_timeout(tc, 120);
    suite_add_tcase(s, tc);
    return s;
}
