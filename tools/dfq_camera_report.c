/* dfq_camera_report.c: dfq-camera-report, the pictures and summary of a camera run through the
 * daemons (tools/dfq-camera-run): the learning curve from the agent's curve.csv, the final
 * feature space and value function from the trainer's last model on the camera images the
 * trainer stored (its transitions.lcmlog: real captures, with the true states the screen drew,
 * for colouring only), a few of those images, and summary.txt with the scores and the camera's
 * timing figures. The same files as dfq-experiment --sensor camera's run folder. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_model.h"
#include "dfq_options.h"
#include "dfq_plot.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_report.h"
#include "dfq_rundir.h"
#include "dfq_world.h"

#define PROGRAM "dfq-camera-report"

/* The command line. */
typedef struct options {
    const char *run, *model, *log, *curve;
    long max_images;
} options;

static const char about[] =
    "Pictures and summary of a camera run (tools/dfq-camera-run) in DIR.";

#define O options
static const dfq_opt option_table[] = {
    DFQ_OPT_STRING_ENTRY(O, run, "run", "DIR", "the run folder"),
    DFQ_OPT_STRING_ENTRY(O, model, "model", "FILE", "the model (default DIR/models/latest.dfq)"),
    DFQ_OPT_STRING_ENTRY(O, log, "log", "FILE", "the trainer's transition log (default DIR/transitions.lcmlog)"),
    DFQ_OPT_STRING_ENTRY(O, curve, "curve", "FILE", "the agent's learning curve (default DIR/curve.csv)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, O, max_images, "max-images", 10, 1000000, "N",
                      "stored images encoded for the feature space"),
};
#undef O

typedef struct images {
    size_t n, cap, pixels;
    int width, height;
    uint8_t *px;       /* [n][pixels] */
    dfq_state *states; /* [n]; NaN when not known */
} images;

static int add_image(images *im, const dfq_proto_obs *o)
{
    if (o->num_pixels <= 0 || (int64_t)o->width * o->height != o->num_pixels)
        return 0;
    if (!im->pixels) {
        im->pixels = (size_t)o->num_pixels;
        im->width = o->width;
        im->height = o->height;
    }
    if ((size_t)o->num_pixels != im->pixels)
        return 0;
    const dfq_grow_array arrays[] = {{(void **)&im->px, im->pixels},
                                     {(void **)&im->states, sizeof *im->states}};
    int rc = dfq_grow_arrays(arrays, 2, &im->cap, im->n + 1, 1024);
    if (rc)
        return rc;
    memcpy(im->px + im->n * im->pixels, o->pixels, im->pixels);
    im->states[im->n] = o->has_true_state ? (dfq_state){o->true_x, o->true_y} : (dfq_state){NAN, NAN};
    im->n++;
    return 0;
}

typedef struct log_reader {
    images *im;
    size_t *transitions;
} log_reader;

/* Scanner callback: every episode's first image and every successor image. */
static int on_event(void *user, const dfq_eventlog_event *ev)
{
    log_reader *r = user;
    dfq_proto_transition t;
    if (strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || dfq_proto_parse_transition(ev->data, ev->size, &t))
        return 0;
    (*r->transitions)++;
    int rc = t.obs.step == 0 ? add_image(r->im, &t.obs) : 0;
    return rc ? rc : add_image(r->im, &t.next);
}

/* Every episode's first image and every successor image of the transitions in the log (read
 * through the hardened scanner: damage is skipped and said). 0, or 1 with "PROGRAM: no images
 * from PATH: REASON" printed. */
static int read_log(const char *path, images *im, size_t *transitions)
{
    log_reader r = {im, transitions};
    dfq_eventlog_report rep;
    int rc = dfq_eventlog_scan(path, on_event, &r, &rep);
    int err = errno; /* the scanner's reason for DFQ_ERR_IO */
    if (!rc || rc == DFQ_ERR_NOT_A_LOG)
        dfq_eventlog_describe(stderr, PROGRAM, path, &rep, NULL);
    if (!rc && im->n)
        return 0;
    fprintf(stderr, PROGRAM ": no images from %s: %s\n", path,
            !rc ? "no transitions" : rc == DFQ_ERR_IO ? strerror(err) : dfq_strerror(rc));
    return 1;
}

/* The feature space and value function of the model on (an even subsample of) the stored
 * images, and eight of them (the paper's Fig. 13, left). */
static int write_pictures(const options *o, dfq_policy *policy, int gen, const images *im)
{
    char path[4096], csv[4096], title[160];
    size_t n = im->n < (size_t)o->max_images ? im->n : (size_t)o->max_images, d = dfq_policy_code_size(policy);
    float *codes = dfq_alloc(n * d * sizeof *codes);
    dfq_state *states = dfq_alloc(n * sizeof *states);
    int rc = (!codes || !states) ? DFQ_ERR_NOMEM : DFQ_OK;
    for (size_t k = 0; k < n && !rc; k++) {
        size_t i = k * im->n / n;
        states[k] = im->states[i];
        rc = dfq_policy_encode(policy, im->px + i * im->pixels, 1, codes + k * d);
    }
    snprintf(title, sizeof title, "feature space, generation %d (%zu camera images)", gen, n);
    if (!rc && !dfq_rundir_join(path, sizeof path, o->run, "feature_space.png") &&
        !dfq_rundir_join(csv, sizeof csv, o->run, "feature_space.csv"))
        rc = dfq_report_scatter(codes, d, states, n, title, csv, path);
    const dfq_approx *q = dfq_policy_qfunction(policy);
    if (!rc && q && d == 2) {
        float lo[2], hi[2];
        dfq_report_code_box(codes, n, lo, hi);
        snprintf(title, sizeof title, "state value, generation %d", gen);
        if (!dfq_rundir_join(path, sizeof path, o->run, "value_function.png") &&
            !dfq_rundir_join(csv, sizeof csv, o->run, "value_function.csv"))
            rc = dfq_report_value_function(q, lo, hi, 100, title, csv, path);
    }
    size_t m = im->n < 8 ? im->n : 8;
    float *f = dfq_alloc(m * im->pixels * sizeof *f);
    if (!rc && !f)
        rc = DFQ_ERR_NOMEM;
    for (size_t k = 0; k < m && !rc; k++)
        for (size_t i = 0; i < im->pixels; i++)
            f[k * im->pixels + i] = im->px[(k * im->n / m) * im->pixels + i] / 255.0f;
    if (!rc && !dfq_rundir_join(path, sizeof path, o->run, "observations.png"))
        rc = dfq_plot_image_grid(path, f, m, (size_t)im->height, (size_t)im->width, 4, 4, 4, 96);
    dfq_free(f);
    dfq_free(codes);
    dfq_free(states);
    return rc;
}

/* summary.txt (and stdout): the scores, the final model, the camera's timing figures. 0 or 1. */
static int write_summary(const char *run, const double *ex, const double *ey, size_t ne, int gen,
                         size_t transitions, size_t n_images)
{
    char path[4096];
    if (dfq_rundir_join(path, sizeof path, run, "summary.txt"))
        return 1;
    FILE *s = fopen(path, "w");
    if (!s)
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
    for (FILE *f = stdout; f; f = f == stdout ? s : NULL) {
        double tail = 0;
        size_t nt = ne < 50 ? ne : 50;
        for (size_t k = ne - nt; k < ne; k++)
            tail += ey[k] / (double)nt;
        dfq_rundir_print_scores(f, ex, ey, ne, -6.13);
        fprintf(f, ", mean of the last %zu evaluations %.2f\n", nt, nt ? tail : NAN);
        fprintf(f, "final model: generation %d; %zu transitions, %zu images stored\n", gen, transitions, n_images);
        char stats[4096], text[8192];
        FILE *c = dfq_rundir_join(stats, sizeof stats, run, "camera-stats.txt") ? NULL : fopen(stats, "r");
        if (c) {
            size_t k = fread(text, 1, sizeof text - 1, c);
            text[k] = 0;
            fclose(c);
            fprintf(f, "camera:\n%s", text);
        }
    }
    return s && fclose(s) == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    options o = {.max_images = 3000};
    dfq_opts parsed; /* holds the values of a --config file: freed after their last use */
    int rc = dfq_report_parse(&parsed, PROGRAM, about, option_table, DFQ_OPT_COUNT(option_table), &o, &o.run,
                              argc, argv);
    if (rc)
        return rc < 0 ? 0 : rc;
    char mpath[4096], lpath[4096], cpath[4096], path[4096];
    if (!o.model && dfq_rundir_join(mpath, sizeof mpath, o.run, "models/latest.dfq") == 0)
        o.model = mpath;
    if (!o.log && dfq_rundir_join(lpath, sizeof lpath, o.run, "transitions.lcmlog") == 0)
        o.log = lpath;
    if (!o.curve && dfq_rundir_join(cpath, sizeof cpath, o.run, "curve.csv") == 0)
        o.curve = cpath;
    /* every input read and the outputs checked before anything is written: without the
     * curve nothing is written; without the model or the log the learning curve and
     * summary.txt still are */
    double *ex = NULL, *ey = NULL;
    size_t ne = 0;
    int status = 0;
    if (dfq_report_begin(PROGRAM, o.run, o.curve, &ex, &ey, &ne)) {
        dfq_opts_free(&parsed);
        return 1;
    }
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_policy *policy = NULL;
    int gen = -1;
    rc = dfq_model_read_file(o.model, &buf, &len);
    if (!rc)
        rc = dfq_policy_from_model(&policy, buf, len, DFQ_WORLD_ACTIONS, 1, &gen);
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot load the model %s: %s\n", o.model, dfq_strerror(rc));
        status = 1;
    }
    images im = {0};
    size_t transitions = 0;
    status |= read_log(o.log, &im, &transitions);
    dfq_plot_mark *marks = NULL; /* the changes of feature space (none if they cannot be read) */
    size_t nmarks = 0;
    if (!dfq_rundir_join(path, sizeof path, o.run, "updates.csv"))
        dfq_report_read_marks(o.curve, path, &marks, &nmarks);
    if (!dfq_rundir_join(path, sizeof path, o.run, "learning_curve.png") &&
        (rc = dfq_report_learning_curve(path, dfq_task_maze(), ex, ey, ne, marks, nmarks,
                                        "DFQ on 80x60 camera images of the screen"))) {
        fprintf(stderr, PROGRAM ": %s: %s\n", path, dfq_strerror(rc));
        status = 1;
    }
    dfq_free(marks);
    if (policy && im.n && dfq_policy_inputs(policy) != im.pixels) {
        fprintf(stderr, PROGRAM ": the model takes %zu pixels, the log's images have %zu\n",
                dfq_policy_inputs(policy), im.pixels);
        status = 1;
    } else if (policy && im.n && (rc = write_pictures(&o, policy, gen, &im))) {
        fprintf(stderr, PROGRAM ": pictures: %s\n", dfq_strerror(rc));
        status = 1;
    }
    status |= write_summary(o.run, ex, ey, ne, gen, transitions, im.n);
    dfq_free(ex);
    dfq_free(ey);
    dfq_free(im.px);
    dfq_free(im.states);
    dfq_policy_destroy(policy);
    dfq_opts_free(&parsed);
    return status;
}
