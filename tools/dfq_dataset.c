/* dfq_dataset.c: dfq-dataset, "perfect sampling" of the paper's section V-A: N noisy images
 * with the agent's position spread evenly over all free positions, written as an LCM log of
 * observation_t on DFQ_OBSERVATION (replayable with lcm-logplayer, readable with
 * dfq_obslog_read), optionally with PNGs of a few observations, noisy and noise-free.
 *
 * How positions are spread: a position is an agent pixel (px, py), py counted from the
 * bottom, whose centre lies in a free cell (not a wall, inside the world; the goal cell
 * included). At 30 x 30 and 5 px/m there are 900 - 125 = 775 of them (the paper's count).
 * They are numbered row by row from the bottom, left to right; image i (0-based) shows the
 * agent at position i mod P, at the pixel's centre ((px + 0.5) / ppm, (py + 0.5) / ppm).
 * So every block of P consecutive images holds each position once; the paper's 6200 = 8 x
 * 775 gives 4 of each position in images 0..3099 (training) and 4 in 3100..6199 (testing).
 *
 * Noise: the seed seeds a dfq_rng `base`; the noise is drawn from dfq_rng_split(&base, 2)
 * (as dfq-render does), one dfq_rng_normal per pixel, image after image.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_gl_render.h"
#include "dfq_obslog.h"
#include "dfq_options.h"
#include "dfq_png.h"
#include "dfq_rundir.h"
#include "dfq_world.h"

typedef struct dataset_options {
    const char *out, *png_dir;
    long count, width, height, ppm, png_count, png_scale;
    double sigma;
    uint64_t seed;
} dataset_options;

#define S dataset_options
static const dfq_opt dataset_table[] = {
    DFQ_OPT_STRING_ENTRY(S, out, "out", "FILE", "the LCM log to write (required; one that holds anything is refused)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, count, "count", 1, 100000000, "N",
                      "number of images (6200: 3100 training + 3100 testing)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, sigma, "noise", 0, 10, "SIGMA",
                      "sensor noise standard deviation"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_U64, S, seed, "seed", 0, 9007199254740992.0, "S", "noise seed"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, width, "width", 1, DFQ_GL_RENDER_MAX_SIDE, "W",
                      "image width in pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, height, "height", 1, DFQ_GL_RENDER_MAX_SIDE, "H",
                      "image height in pixels"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, ppm, "ppm", 1, 1000, "P", "pixels per metre"),
    DFQ_OPT_STRING_ENTRY(S, png_dir, "png-dir", "DIR",
                         "also write PNGs of a few observations, noisy and noise-free, into\n"
                         "this new folder (an existing one must be empty)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, png_count, "png-count", 1, 1000, "K",
                      "how many observations get PNGs (spread over the set)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, png_scale, "png-scale", 1, 64, "S",
                      "enlarge the PNGs S times, nearest neighbour"),
};
#undef S

/* Writes a width x height grey image enlarged `scale` times. */
static int write_png(const char *path, const uint8_t *px, int w, int h, int scale)
{
    uint8_t *big = malloc((size_t)w * scale * (size_t)h * scale);
    if (!big)
        return -1;
    for (int y = 0; y < h * scale; y++)
        for (int x = 0; x < w * scale; x++)
            big[(size_t)y * w * scale + x] = px[(size_t)(y / scale) * w + x / scale];
    int rc = dfq_png_write(path, big, w * scale, h * scale, 1);
    free(big);
    return rc;
}

/* The free agent positions (px, py) of a width x height image at ppm pixels per metre,
 * bottom row first, as pairs in a new array (free()); *npos gets their number. NULL: out of
 * memory. */
static int *free_positions(long width, long height, long ppm, size_t *npos)
{
    int *pos = malloc(sizeof(int) * 2 * (size_t)width * (size_t)height);
    *npos = 0;
    if (!pos)
        return NULL;
    for (int py = 0; py < height; py++)
        for (int px = 0; px < width; px++)
            if (dfq_world_cell_is_free(px / (int)ppm, py / (int)ppm)) {
                pos[2 * *npos] = px;
                pos[2 * *npos + 1] = py;
                (*npos)++;
            }
    return pos;
}

/* Renders o->count observations into the new log o->out (and PNGs into the new folder
 * o->png_dir): 0, or 1 or 2 with the reason on stderr. */
static int make_dataset(const dataset_options *o)
{
    const char *out = o->out, *png_dir = o->png_dir;
    const long count = o->count, width = o->width, height = o->height, ppm = o->ppm;
    const long png_count = o->png_count, png_scale = o->png_scale;
    const double sigma = o->sigma;
    const uint64_t seed = o->seed;
    size_t npos = 0;
    int *pos = free_positions(width, height, ppm, &npos);
    if (!pos) {
        fprintf(stderr, "dfq-dataset: out of memory\n");
        return 1;
    }
    if (npos == 0) {
        fprintf(stderr, "dfq-dataset: no free agent position in a %ldx%ld image at %ld px/m\n", width,
                height, ppm);
        free(pos);
        return 2;
    }

    /* both outputs checked before either is made: an existing log is never overwritten,
     * --png-dir is a new (or empty) folder */
    int rc = dfq_rundir_refuse_existing("dfq-dataset", out, "choose another --out or remove it");
    if (!rc)
        rc = dfq_rundir_check_writable("dfq-dataset", out);
    if (!rc && png_dir)
        rc = dfq_rundir_create("dfq-dataset", png_dir, NULL);
    if (rc) {
        free(pos);
        return rc;
    }
    dfq_gl_render *gl = NULL;
    rc = dfq_gl_render_create((int)width, (int)height, (int)ppm, &gl);
    if (rc) {
        fprintf(stderr, "dfq-dataset: cannot create the renderer (%s): %s\n", dfq_gl_backend_chosen(),
                dfq_strerror(rc));
        free(pos);
        return 1;
    }
    dfq_obslog_writer *w = NULL;
    rc = dfq_obslog_writer_open(out, &w);
    if (rc) {
        fprintf(stderr, "dfq-dataset: cannot write %s: %s\n", out, dfq_strerror(rc));
        dfq_gl_render_destroy(gl);
        free(pos);
        return 1;
    }
    dfq_rng base, noise;
    dfq_rng_seed(&base, seed);
    noise = dfq_rng_split(&base, 2);
    size_t n = (size_t)width * (size_t)height;
    uint8_t *bytes = malloc(n), *clean = malloc(n);
    if (!bytes || !clean) {
        fprintf(stderr, "dfq-dataset: out of memory\n");
        rc = 1;
        goto done;
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    int64_t utime0 = (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
    /* PNGs of images i_k = k * min(count, P) / K, k = 0..K-1: within the first P images
     * image i shows position i, so the pictures spread over the maze (bottom to top). */
    long png_span = count < (long)npos ? count : (long)npos;
    long next_png = 0, png_done = 0;
    for (long i = 0; i < count && rc == 0; i++) {
        size_t p = (size_t)i % npos;
        dfq_state s = {(pos[2 * p] + 0.5) / (double)ppm, (pos[2 * p + 1] + 0.5) / (double)ppm};
        int e = dfq_gl_render_observe(gl, s, sigma, &noise, bytes);
        if (e) {
            fprintf(stderr, "dfq-dataset: rendering failed: %s\n", dfq_strerror(e));
            rc = 1;
            break;
        }
        dfq_observation_t m;
        memset(&m, 0, sizeof m);
        m.utime = utime0 + (int64_t)i * 1000; /* lcm-logplayer replays 1000 images/s */
        m.episode = i + 1;
        m.step = 0;
        m.last_action = -1;
        m.terminal = dfq_world_in_goal(s);
        m.width = (int32_t)width;
        m.height = (int32_t)height;
        m.num_pixels = (int32_t)n;
        m.pixels = bytes;
        m.noise_sigma = sigma;
        m.pixels_per_metre = (int32_t)ppm;
        m.has_true_state = 1;
        m.true_x = s.x;
        m.true_y = s.y;
        e = dfq_obslog_writer_write(w, NULL, &m);
        if (e) {
            fprintf(stderr, "dfq-dataset: writing %s failed: %s\n", out, dfq_strerror(e));
            rc = 1;
            break;
        }
        if (png_dir && png_done < png_count && i == next_png) {
            png_done++;
            next_png = png_done * png_span / png_count;
            if (next_png <= i) /* more PNGs asked for than images: one each */
                next_png = i + 1;
            char path[4096];
            dfq_gl_render_observe(gl, s, 0.0, NULL, clean);
            snprintf(path, sizeof path, "%s/obs_%05ld_noisy.png", png_dir, i);
            int pe = write_png(path, bytes, (int)width, (int)height, (int)png_scale);
            snprintf(path, sizeof path, "%s/obs_%05ld_clean.png", png_dir, i);
            pe |= write_png(path, clean, (int)width, (int)height, (int)png_scale);
            if (pe) {
                fprintf(stderr, "dfq-dataset: cannot write %s: %s\n", path, strerror(errno));
                rc = 1;
            }
        }
    }
done:
    int wrc = dfq_obslog_writer_close(w);
    if (wrc != 0 && rc == 0) {
        fprintf(stderr, "dfq-dataset: cannot write %s: %s\n", out, dfq_strerror(wrc));
        rc = 1;
    }
    if (rc == 0)
        fprintf(stderr,
                "dfq-dataset: wrote %ld observations (%zu free positions, %.2f images each) to %s\n",
                count, npos, (double)count / (double)npos, out);
    free(bytes);
    free(clean);
    free(pos);
    dfq_gl_render_destroy(gl);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-dataset");
    dataset_options o = {.count = 6200, .width = 30, .height = 30, .ppm = 5, .png_count = 6,
                         .png_scale = 8, .sigma = 0.1, .seed = 1};
    const dfq_opt_group groups[] = {{NULL, dataset_table, DFQ_OPT_COUNT(dataset_table), &o}};
    dfq_opts p = {.program = "dfq-dataset",
                  .usage = "--out FILE.lcmlog [options]",
                  .about = "Perfect sampling (paper section V-A): N noisy images, the agent's "
                           "position spread\nevenly over every free pixel position (775 at "
                           "30x30), as an LCM log of\nobservations on " DFQ_CHANNEL_OBSERVATION
                           ". Image i shows position i mod P.",
                  .groups = groups,
                  .ngroups = 1};
    int rc = dfq_opts_parse(&p, argc, argv, NULL);
    if (rc) {
        rc = dfq_opts_exit_status(rc);
    } else if (!o.out) {
        fprintf(stderr, "dfq-dataset: --out FILE is required (try --help)\n");
        rc = 2;
    } else {
        rc = make_dataset(&o);
    }
    dfq_opts_free(&p); /* after the last use of o: config-file values live in p */
    return rc;
}
