/* dfq_rundir.h: the run folders and output files of the tools. A new run gets a folder of its
 * own: one that already holds anything is refused before any long work starts, so two runs are
 * never mixed; files the tool writes at the end are checked writable at the start. Every
 * message names the path and the operating system's reason; a failure returns 1, the exit
 * status of a failure, a folder that holds a run 2, that of a usage error. */
#ifndef DFQ_RUNDIR_H
#define DFQ_RUNDIR_H

#include <stddef.h>
#include <stdio.h>

#include "dfq_eval.h"
#include "dfq_loop.h"

/* Creates the folder dir for a new run (an existing empty folder is used) and checks that a
 * file can be created in it. A folder that holds a run is refused: one that holds anything, or
 * when `own` (a NULL-terminated list of names) is given, one that holds any of those files
 * (a tool that writes into a folder of a script's). Prints one line on stderr and returns 2
 * (the command named the wrong folder: a usage error, as the launchers' rule) for "PROGRAM: DIR
 * already holds a run (ENTRY, ...): choose another folder or remove it", 1 for "PROGRAM:
 * cannot create DIR: REASON" (a file DIR: "Not a directory") and for "PROGRAM: cannot list
 * DIR: REASON" (an existing folder that cannot be read is not taken for an empty one). */
int dfq_rundir_create(const char *program, const char *dir, const char *const *own);

/* Checks before long work that the file path can be written at the end (by an atomic write
 * through "path.tmp"): not a folder, its folder exists and takes a new file. 0, or prints
 * "PROGRAM: cannot write PATH: REASON" and returns 1. Leaves nothing behind. */
int dfq_rundir_check_writable(const char *program, const char *path);

/* Before anything is written: an output file that exists and holds anything is refused, so
 * that nothing a user recorded is overwritten (an empty file, a missing one or a folder is
 * left to the writer, which names its reason). 0, or prints "PROGRAM: PATH exists already (N
 * bytes): HINT" (HINT e.g. "choose another --out or remove it") and returns 2: the command
 * named the wrong file, a usage error as for a folder that holds a run. Leaves the file as it
 * is. */
int dfq_rundir_refuse_existing(const char *program, const char *path, const char *hint);

/* Prints "PROGRAM: WHAT PATH: MESSAGE" for a failed lib/ call rc (dfq_strerror) and returns 1. */
int dfq_rundir_fail(const char *program, const char *what, const char *path, int rc);

/* The scores line of a run's summary.txt, without the newline: "episodes N, final evaluation
 * F, best B (first at episode E), first >= T at episode E2" ("first >= T never reached"), or
 * "episodes 0: no evaluation"; x holds the episodes of the n evaluation rewards y, N is the
 * last of them, followed by " (n evaluations)" where n is not N (--eval-every). A NaN
 * threshold (a task without one) leaves out the "first >=" part. */
void dfq_rundir_print_scores(FILE *f, const double *x, const double *y, size_t n, double threshold);

/* "at episode N" for an episode N >= 1, else "never reached" (no -1 in what people read), in
 * buf; returns buf. */
const char *dfq_rundir_first_text(long episode, char *buf, size_t size);

/* How a run ended, for the status line of its summary.txt. */
typedef enum dfq_run_end {
    DFQ_RUN_COMPLETE,    /* every episode asked for */
    DFQ_RUN_STOPPED,     /* --stop-at reached */
    DFQ_RUN_INTERRUPTED, /* Ctrl-C or SIGTERM */
    DFQ_RUN_FAILED,      /* an error ended it */
    DFQ_RUN_RUNNING      /* written at the start: a run killed before its end keeps this one */
} dfq_run_end;

/* "status: complete (N of N episodes)", "status: INTERRUPTED after episode N of M: the run is
 * incomplete" ... with `hint` (e.g. "; dfq-experiment --resume DIR continues it") after an
 * incomplete one, and a newline. */
void dfq_rundir_print_status(FILE *f, dfq_run_end end, size_t done, long wanted, const char *hint);

/* DIR/summary.txt with only the status line "INCOMPLETE (running, or killed)": what a run
 * killed before its end leaves. 0, or prints "PROGRAM: cannot write PATH: REASON" and 1. */
int dfq_rundir_mark_running(const char *program, const char *dir, long wanted);

/* A row of curve.csv without the seconds column: "episode,eval_reward,successes,optimal,
 * generation,observations,transitions,fqi_iterations" (the header is DFQ_RUNDIR_CURVE_HEADER). */
void dfq_rundir_curve_row(char *buf, size_t size, long episode, const dfq_eval_result *ev,
                          const dfq_loop_report *rep);
/* The columns of curve.csv up to its seconds: what every writer gives (the agent's too). */
#define DFQ_RUNDIR_CURVE_COLUMNS                                                                \
    "episode,eval_reward,successes,optimal,generation,observations,transitions,fqi_iterations," \
    "seconds"
#define DFQ_RUNDIR_CURVE_HEADER DFQ_RUNDIR_CURVE_COLUMNS "\n"
/* dfq-experiment's curve.csv marks the changes of feature space in a last column after the
 * seconds: "candidate", what happened to the autoencoder trained after the episode
 * (dfq_rundir_curve_candidate). Old tools read the columns before it unchanged. */
#define DFQ_RUNDIR_CURVE_HEADER_MARKED DFQ_RUNDIR_CURVE_COLUMNS ",candidate\n"
#define DFQ_RUNDIR_CURVE_MARK_COLUMN ",candidate"
/* The candidate column of an episode: 0 no autoencoder was trained after it, 1 one was and
 * replaced the feature space (the generation column counts up), -1 one was and the
 * acceptance rule discarded it (the generation stays). --accept trial also: 1 the new one is
 * on trial, 2 its trial ended and it is final, -2 its trial ended in a revert (the generation
 * column counts back down). */
int dfq_rundir_curve_candidate(const dfq_loop_report *rep);
/* Column col (1-based) of a CSV row (of curve.csv, updates.csv) as an integer into *v: 0, or
 * -1 if it is none. */
int dfq_rundir_int_column(const char *row, int col, long *v);

/* The changes of feature space of a run as its curve.csv records them: the change columns of
 * every row (dfq_rundir_read_changes). */
typedef struct dfq_rundir_change {
    long episode;     /* column 1 */
    long generation;  /* column 5 */
    long transitions; /* column 7 */
    long candidate;   /* column 10, the candidate column; 0 in a curve without it */
} dfq_rundir_change;

typedef struct dfq_rundir_changes {
    dfq_rundir_change *rows; /* [n], released with dfq_free() (NULL when n = 0) */
    size_t n;
    int marked;      /* the header has the candidate column */
    int refit;       /* and the refit column right after it */
    size_t columns;  /* the columns the header names */
    long whole;      /* strict: the bytes of the header and the rows read (where a cut row starts) */
    size_t bad_line; /* DFQ_ERR_MALFORMED: the line refused (1: the header), */
    const char *why; /* and why ("the episodes do not count 1, 2, 3, ...") */
} dfq_rundir_changes;

/* How dfq_rundir_read_changes takes a curve.csv: leniently for pictures of any run (the
 * learning curve's marks), strictly for one whose rows are acted on again (dfq-experiment
 * --encoders-from, --resume). */
typedef enum dfq_rundir_read_mode { DFQ_RUNDIR_LENIENT, DFQ_RUNDIR_STRICT } dfq_rundir_read_mode;

/* Reads the change columns of curve.csv (of any writer: dfq-experiment's with the candidate
 * column, the agent's without) from f into *c. Lenient: the header is not checked, only
 * whether it names the candidate column; rows without an episode, generation, transitions
 * or (with that column) candidate are skipped (the header among them). Strict: the header
 * must start DFQ_RUNDIR_CURVE_COLUMNS, the candidate column right after it if any; only a
 * last row a kill cut (no newline) is left out (c->whole: where it starts); every other row,
 * anywhere, must be a number for each column of the header, the episodes count 1, 2, 3, ...,
 * the generation changes by at most one and never below 0, and the candidate column matches
 * the generation's change (1 up, -2 down, in -2 .. 2); the first row that does not (a damaged
 * file) stops the read with DFQ_ERR_MALFORMED, c->bad_line and c->why set. 0,
 * DFQ_ERR_MALFORMED, DFQ_ERR_NOMEM or DFQ_ERR_IO (a read error); nothing is held on failure. */
int dfq_rundir_read_changes(FILE *f, dfq_rundir_read_mode mode, dfq_rundir_changes *c);
/* With --refit-growth (dfq_loop_config.refit_growth > 0) a new run's curve.csv has one more
 * column after the candidate: "refit", 1 if the update after the episode refitted the
 * approximator's geometry within the generation (dfq_loop_report.refitted), else 0. Without
 * it the file is as before. */
#define DFQ_RUNDIR_CURVE_REFIT_COLUMN ",refit"

/* The line of an update that started or ended a trial of --accept trial (nothing for other
 * updates), after `prefix`: "generation G on trial ...", "generation G stays ..." or "back to
 * generation G ...", with the mean returns compared. */
void dfq_rundir_print_trial(FILE *f, const char *prefix, const dfq_loop_report *rep);

/* The path DIR/NAME of a file of a run folder into buf: 0, or -1 if it does not fit. */
int dfq_rundir_join(char *buf, size_t size, const char *dir, const char *name);

/* The path of a run folder's model file into buf: DIR/models/KIND-genG.dfq (KIND "autoencoder"
 * or "policy"), the generation G the run has (or last had); with reverted = K >= 1
 * DIR/models/KIND-genG-revertedK.dfq, the K-th candidate of generation G whose trial (--accept
 * trial) was reverted. 0, or -1 if the path does not fit. */
int dfq_rundir_model_path(char *buf, size_t size, const char *dir, const char *kind, int generation,
                          int reverted);

/* Writes DIR/models/autoencoder-genG.dfq and DIR/models/policy-genG.dfq (the loop's encoder and
 * Q-function) for the loop's new generation G. 0, or prints "PROGRAM: cannot write PATH:
 * REASON" and returns 1. */
int dfq_rundir_save_generation(const char *program, const char *dir, const dfq_loop *loop,
                               int generation);
/* After a trial's revert of generation G: renames DIR/models/autoencoder-genG.dfq and
 * policy-genG.dfq to the ...-genG-revertedK.dfq names, K the first free one, so that the
 * reverted candidate survives the next candidate of generation G (dfq-experiment
 * --encoders-from replays it). Called again for the same revert (its episode computed again
 * by --resume after a kill), it finishes the renames instead: no autoencoder-genG.dfq but a
 * ...-revertedK one, K the last, is that revert's. 0, or prints "PROGRAM: cannot rename PATH:
 * REASON" and 1. */
int dfq_rundir_keep_reverted(const char *program, const char *dir, int generation);

#endif
