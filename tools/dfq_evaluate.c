/* dfq_evaluate.c: dfq-evaluate, the paper's section V with one command. Samples noisy images
 * of the grid world by perfect sampling, trains the lange2010 autoencoder (or loads one), and
 * evaluates its feature space by the paper's four criteria, one part per subsection: the
 * autoencoder (§V-A, V-B: dfq_evaluate_ae.c), task nets on fixed features and PCA (§V-C, V-D),
 * adapted encoders (§V-E, V-F) and Table I (dfq_evaluate_tasks.c), robustness and topology
 * (criteria b, d: dfq_evaluate_criteria.c). Each fills its results; the report writer
 * (dfq_evaluate_report.c, dfq_evaluate_figures.c) then writes the report folder: CSV data,
 * PNG pictures and, last, summary.md beside the paper's numbers. See docs/evaluate.md. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>

#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_model.h"
#include "dfq_rundir.h"

static double load_average(void)
{
    double l = NAN;
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf", &l) != 1)
            l = NAN;
        fclose(f);
    }
    return l;
}

static double cpu_seconds(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru))
        return NAN;
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

/* Fig. 6's three test images: agent in three different parts of the maze. */
static void choose_fig6_images(ev_run *run, const ev_dataset *test)
{
    const double want[3][2] = {{0.7, 5.3}, {3.5, 0.5}, {5.3, 3.7}};
    for (int k = 0; k < 3; k++) {
        double best = INFINITY;
        for (size_t i = 0; i < test->n; i++) {
            dfq_state s = ev_position_state(run, (size_t)test->pos[i]);
            double d = hypot(s.x - want[k][0], s.y - want[k][1]);
            if (d < best) {
                best = d;
                run->fig6_index[k] = i;
            }
        }
    }
}

/* The random streams of the seed, one per data set. */
typedef struct streams {
    dfq_rng train, test, robust, cloud, rows;
} streams;

/* Every subsection's computation, in the order of its random draws. */
static int compute(ev_run *run, ev_results *r)
{
    const ev_options *o = run->o;
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)o->seed);
    streams rs = {dfq_rng_split(&base, 10), dfq_rng_split(&base, 11), dfq_rng_split(&base, 12),
                  dfq_rng_split(&base, 13), dfq_rng_split(&base, 14)};
    if (ev_dataset_perfect(run, &r->train, (size_t)o->n_train, o->noise, &rs.train) ||
        ev_dataset_perfect(run, &r->test, (size_t)o->n_test, o->noise, &rs.test))
        return 1;
    choose_fig6_images(run, &r->test);
    ev_say(run, "data: %zu training and %zu test images (perfect sampling over %zu positions, "
           "noise %.3g)", r->train.n, r->test.n, run->P.n, o->noise);
    if (ev_ae_main(run, &r->train, &r->test, &r->ae))
        return 1;
    if (!o->model) {
        char path[4096];
        ev_path(run, "autoencoder.dfq", path, sizeof path);
        int rc = dfq_model_save_net(r->ae.ae.ae, path);
        if (rc)
            return ev_fail(rc, path);
    }
    const dfq_net *enc = r->ae.ae.encoder;
    if (ev_fixed_compute(run, &r->train, &r->test, &r->ae, &r->fixed) ||
        ev_adapted_compute(run, &r->train, &r->test, enc, &r->adapted) ||
        ev_criteria_compute(run, &r->train, &r->test, enc, &r->adapted, rs.train, &rs.robust,
                            &rs.cloud, &r->criteria) ||
        ev_table1_compute(run, &r->train, &r->test, &r->ae, &r->fixed, &r->adapted, &rs.rows,
                          &r->table1))
        return 1;
    return 0;
}

static void results_free(ev_results *r)
{
    ev_ae_section_free(&r->ae);
    ev_fixed_section_free(&r->fixed);
    ev_adapted_section_free(&r->adapted);
    ev_criteria_section_free(&r->criteria);
    ev_dataset_free(&r->train);
    ev_dataset_free(&r->test);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, EV_PROGRAM);
    static ev_options o;
    static dfq_opts parsed; /* holds the values of a --config file: freed after their last use */
    int rc = ev_options_parse(&o, &parsed, argc, argv);
    if (rc) {
        dfq_opts_free(&parsed);
        return rc < 0 ? 0 : rc;
    }
    static ev_run run;
    static ev_results r;
    if (ev_run_init(&run, &o)) {
        dfq_opts_free(&parsed);
        return 1;
    }
    r.load0 = load_average();
    dfq_cli_catch_interrupts(&run.interrupted);
    rc = ev_ae_open(&run, &r.ae); /* a bad --model or --topology makes no report folder */
    if (!rc)
        rc = dfq_rundir_create(EV_PROGRAM, o.out, NULL);
    if (!rc)
        rc = compute(&run, &r);
    if (!rc) {
        r.elapsed = dfq_train_clock() - run.t_start;
        r.cpu = cpu_seconds();
        r.load1 = load_average();
        rc = ev_report_write(&run, argc, argv, &r);
    }
    if (!rc) {
        char path[4096];
        printf("report written to %s (%.0f s)\n", ev_path(&run, "summary.md", path, sizeof path),
               r.elapsed);
    }
    results_free(&r);
    ev_run_free(&run);
    dfq_opts_free(&parsed);
    return rc;
}
