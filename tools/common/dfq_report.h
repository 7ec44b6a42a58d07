/* dfq_report.h: the pictures and tables of a DFQ run folder, shared by dfq-experiment and the
 * run reports of the daemons' runs (dfq-run-report, dfq-camera-report): the learning curve
 * from curve.csv (the paper's Fig. 11 for one run, its changes of feature space marked), the
 * feature space of an encoder with the observations of every free position marked by the 6 x 6
 * tiling of the maze (Figs. 5 and 12) and the state-value function over the feature space
 * (Fig. 12); for a task other than the maze the codes of the stored observations coloured by each true-state number and the state
 * value over the true state (dfq_report_task_pictures). curve.csv's header is
 * DFQ_RUNDIR_CURVE_HEADER (dfq_rundir.h). */
#ifndef DFQ_REPORT_H
#define DFQ_REPORT_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_approx.h"
#include "dfq_options.h"
#include "dfq_plot.h"
#include "dfq_policy.h"
#include "dfq_task.h"
#include "dfq_world.h"

/* The command line of a run report (PROGRAM --run DIR [options]): the options of `table`
 * (count entries) into the structure at base, where *run (its --run DIR) must be set. 0 to go
 * on, -1 after --help (exit 0), or 2 for a usage error (the message printed). The values a
 * --config file gave live in *p: after a 0, dfq_opts_free(p) after their last use (on any
 * other return *p is freed already). */
int dfq_report_parse(dfq_opts *p, const char *program, const char *about, const dfq_opt *table, size_t count,
                     void *base, const char *const *run, int argc, char **argv);

/* The evaluations of a curve.csv (dfq-experiment's or the agent's): episode (column 1) and
 * mean reward (column 2) of every row, into arrays [*n] the caller releases with dfq_free().
 * 0 (an empty curve: *n = 0), or a DFQ_ERR_* (nothing allocated). */
int dfq_report_read_curve(const char *path, double **episodes, double **rewards, size_t *n);

/* The start of a run report, before it writes anything: the evaluations of the curve.csv at
 * curve (dfq_report_read_curve; it must hold one at least), and DIR/learning_curve.png and
 * DIR/summary.txt checked writable (dfq_rundir_check_writable). 0, or 1 with "PROGRAM: PATH:
 * REASON" printed (nothing allocated). */
int dfq_report_begin(const char *program, const char *run, const char *curve, double **episodes,
                     double **rewards, size_t *n);

/* The kind of mark (dfq_plot.h) of a value of curve.csv's candidate column
 * (dfq_rundir_curve_candidate): 1 DFQ_PLOT_MARK_NEW, -1 DFQ_PLOT_MARK_DISCARDED, 2
 * DFQ_PLOT_MARK_KEPT, -2 DFQ_PLOT_MARK_REVERTED; -1 for 0 (no training) and any other value. */
int dfq_report_mark_kind(int candidate);

/* The changes of feature space of a run as marks at their episodes, for its learning curve:
 * from curve.csv's candidate column where it has one (dfq-experiment's), else from its
 * generation column (counting up: a new feature space; down: a trial reverted) and, with
 * updates_path (the trainer's updates.csv; NULL or a missing file: none), the candidates the
 * trainer discarded (kept_previous 1), each at the first evaluation of a model covering at
 * least its transitions. Rows that cannot be read are skipped. Into an array [*n] the caller
 * releases with dfq_free() (NULL when *n = 0); 0, or a DFQ_ERR_* (nothing allocated). */
int dfq_report_read_marks(const char *curve_path, const char *updates_path, dfq_plot_mark **marks,
                          size_t *n);

/* The learning curve of n evaluations of the task, as PNG and SVG, with nmarks changes of
 * feature space marked (marks may be NULL when nmarks is 0); the maze's with the line of its
 * optimum (-5.1). */
int dfq_report_learning_curve(const char *png_path, const dfq_task *task, const double *episodes,
                              const double *rewards, size_t n, const dfq_plot_mark *marks,
                              size_t nmarks, const char *title);

/* Encodes one observation through `sensor` (noise from seed) of every free agent pixel position
 * of the reference grid (775 centres of 0.2 m squares) and writes them with
 * dfq_report_scatter. The sensor's images must be the policy's inputs. */
int dfq_report_feature_space(const dfq_sensor *sensor, dfq_policy *policy, uint64_t seed, const char *title,
                             const char *csv_path, const char *png_path);

/* Feature-space picture from observations: codes [n][d] (d >= 2, the first two plotted) of
 * images whose true states are states [n]; CSV (x,y,z1,z2,cell) and a scatter plot coloured by
 * the 6 x 6 tiling (either path may be NULL). Points whose state is not finite are skipped. */
int dfq_report_scatter(const float *codes, size_t d, const dfq_state *states, size_t n, const char *title,
                       const char *csv_path, const char *png_path);

/* The exact bounding box lo[2], hi[2] of n 2-D codes [n][2] for a value-function picture (a
 * collapsed side has lo = hi; no codes: the point 0.5, 0.5). */
void dfq_report_code_box(const float *codes, size_t n, float *lo, float *hi);
/* Widens each side of the box lo[2]..hi[2] narrower than 1e-3 (or empty: lo > hi, then
 * around 0.5) to 1e-3 about its middle: the extent a value-function picture is drawn over. */
void dfq_report_box_widen(float *lo, float *hi);

/* The state value V(z) = max_a Q(z, a) over an n x n raster of the box lo..hi (2-D codes,
 * lo <= hi), cells no transition reached NaN and drawn black, as CSV (row 0 at the bottom)
 * and a grey heat map (brightness proportional to the value, as in the paper). The raster
 * samples the box itself, however narrow: a feature space collapsed to less than the
 * approximator's own cells (a grid's box is at least 1e-6 wide) keeps its values. Only the
 * picture's extent is widened (dfq_report_box_widen), so that it can be drawn. */
int dfq_report_value_function(const dfq_approx *q, const float *lo, const float *hi, size_t n,
                              const char *title, const char *csv_path, const char *png_path);

/* ---- a task other than the maze: its pictures over its true states ------------------------ */

/* The true states of a run's stored observations, in the order the DFQ loop stores them (the
 * trainer's log, or dfq-experiment's episodes through dfq_report_states_sensor): for each its
 * dim state numbers (NaN where the observation carried none) and its predecessor in its
 * episode (itself at an episode's start), from which its velocity features come. */
typedef struct dfq_report_states {
    int dim;                  /* 1 .. DFQ_TASK_MAX_STATE */
    const char *const *names; /* dim names (the task's state_names) */
    size_t n, cap;
    double *v;                /* [n][dim] */
    size_t *pred;             /* [n] */
    /* dfq_report_states_sensor: the sensor it observes through and the states of the images
     * of the current episode */
    const dfq_sensor *inner;
    double *seen;             /* [nseen][dim] */
    size_t nseen, seen_cap;
} dfq_report_states;

/* An empty record of states of dim numbers named names[dim] (the strings must outlive it). */
void dfq_report_states_init(dfq_report_states *s, int dim, const char *const *names);
void dfq_report_states_free(dfq_report_states *s);
/* Appends a stored observation: its state (dim numbers; NULL: unknown) and its predecessor
 * (its own index s->n at an episode's start). 0 or DFQ_ERR_NOMEM / DFQ_ERR_INVALID. */
int dfq_report_states_add(dfq_report_states *s, const double *state, size_t pred);
/* A sensor that observes through inner and remembers the state of every image it makes; after
 * each episode dfq_report_states_episode(s, the loop's observations) makes them the states
 * of the episode's stored observations (its first image is not stored again when it equals
 * the last stored one). s and inner must outlive the sensor. */
dfq_sensor dfq_report_states_sensor(dfq_report_states *s, const dfq_sensor *inner);
/* 0, DFQ_ERR_NOMEM, or DFQ_ERR_STATE when `stored` does not fit the episode's images. */
int dfq_report_states_episode(dfq_report_states *s, size_t stored);

/* The pictures of a task other than the maze, into directory dir, from the codes
 * [s->n][code_size] (code_size >= 2; the first two drawn) of the stored observations whose
 * states are s: for every state number NAME, feature_space_NAME.png/.svg/.csv (the codes
 * coloured by it; NAME with characters other than letters, digits, '-' and '_' as '_'), and
 * with a Q-function q (NULL: none) of the codes (dim code_size) or of velocity features (dim
 * 2 code_size: (z, z - z_pred)) and at least two state numbers, value_function.png/.svg/.csv:
 * V = max_a Q(features, a) at every stored observation (NaN where no action is informed) over
 * the first two state numbers. CSV rows are the observations in order. 0 or a DFQ_ERR_*. */
int dfq_report_task_pictures(const char *dir, const dfq_report_states *s, const float *codes, size_t code_size,
                             const dfq_approx *q, int generation);

#endif
