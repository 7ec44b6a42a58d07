/* dfq_trainer.h: the trainer daemon's state and its parts, one file each:
 *   dfq_trainer.c         options, start-up and shutdown (main)
 *   dfq_trainer_bus.c     the LCM side: subscriptions and screening, acknowledgements
 *                         (trainer_state_t, and robot_ack_t for a fleet), status, the main loop
 *   dfq_trainer_store.c   durable storage: the transition log (daemons/protocol/dfq_eventlog),
 *                         group commit, the restart from the log
 *   dfq_trainer_worker.c  the training worker thread and its hand-over of updates
 *   dfq_trainer_models.c  the latest model: installed after an update, served in chunks
 *   dfq_trainer_task.c    the task learnt: from the run's log or the bus's task_t, recorded
 *                         in the log, the loop made for its actions; another task refused
 * and, shared with dfq-log, dfq_trainer_run (the run folder, one update) and dfq_trainer_scan
 * (a log by sequence number). */
#ifndef DFQ_TRAINER_H
#define DFQ_TRAINER_H

#include <pthread.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "dfq_daemon.h"
#include "dfq_eventlog.h"
#include "dfq_loop.h"
#include "dfq_options.h"
#include "dfq_proto.h"
#include "dfq_trainer_run.h"
#include "dfq_trainer_scan.h"
#include "dfq_transfer.h"

#define TRAINER_NAME "trainer"
#define TRAINER_PROGRAM "dfq-trainer"

enum { UPDATES_EPISODE = 0, UPDATES_LATEST = 1 };

/* The daemon's own options (those of the DFQ loop fill trainer.cfg). */
typedef struct trainer_options {
    const char *url, *run;
    int updates;
    double status_interval, state_interval;
    double task_timeout; /* seconds of only tasks it cannot learn before it stops (exit 2) */
    int whole_models, quiet;
    int force_options; /* resume a run folder although its trainer-config.txt differs */
} trainer_options;

/* The LCM side (LCM thread). */
typedef struct trainer_bus {
    lcm_t *lcm;
    dfq_daemon_counters ctr;
    int state_due; /* an acknowledgement is to be published */
    char detail[256];
} trainer_bus;

/* Durable storage (LCM thread). The log holds transitions 1..stored_seq except the missing
 * ones (quarantined by a recovery): a copy of one of those that arrives fills its gap. */
typedef struct trainer_store {
    dfq_eventlog *log;
    int64_t stored_seq, synced_seq; /* highest appended; highest on disk (acknowledged) */
    int64_t *missing;               /* seqs below stored_seq not in the log, ascending */
    size_t n_missing;
    trainer_items unsynced;         /* appended, not yet synced */
    trainer_points unsynced_points;
    dfq_proto_bounds bounds;        /* episode ends, over the transitions in seq order */
    int64_t duplicates, filled;
    /* gaps: transitions that arrived ahead of the next expected seq (one lost or late before
     * them), the last such, and the seq expected then */
    int64_t gaps, gap_seq, gap_expected;
    trainer_robots robots;          /* a fleet's robots (fleet_transition_t), per robot */
    int64_t robots_refused;         /* transitions of a robot beyond the table's room */
} trainer_store;

/* The worker thread and what it shares with the LCM thread (under mu). */
typedef struct trainer_work {
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    trainer_items queue;   /* synced, not yet in the loop */
    trainer_points points; /* update points not yet taken */
    int updates;           /* UPDATES_EPISODE or UPDATES_LATEST */
    int stop, busy, has_result;
    trainer_update res;
    int wake[2];           /* the worker writes a byte when a result is ready */
    dfq_loop *loop;        /* the worker's once it runs */
} trainer_work;

/* The latest model (LCM thread). */
typedef struct trainer_model {
    uint8_t *bytes;
    size_t size;
    uint32_t crc; /* the model file's own CRC */
    int64_t id, seq, update_count, observations;
    int generation, fqi_iterations;
    dfq_transfer_recent recent; /* the chunks sent lately: sent once for every robot asking */
} trainer_model;

/* The task the run learns (LCM thread; dfq_trainer_task.c). Nothing is stored before the
 * bus has announced it (confirmed); a resumed run knows it from its log first. */
typedef struct trainer_task {
    uint8_t *raw;        /* the task_t's bytes, as logged */
    size_t size;
    dfq_proto_task view; /* of raw (known) */
    int known;           /* from the log or the bus */
    int legacy;          /* the log holds transitions but no task: a maze run from before task_t */
    int confirmed;       /* the bus announced it: transitions are stored */
    int exit_status;     /* 2: the bus's task is not the run's, or does not fit the options */
    int64_t changes;     /* announcements of another task after the first, refused */
    int64_t refused_since_us; /* the first refusal of a task before one was taken (0: none) */
} trainer_task;

typedef struct trainer {
    dfq_opts opts; /* the parser's state: holds the values read from --config files */
    int check_only; /* --check-options: stop (exit 0) once the configuration is checked */
    trainer_options o;
    dfq_loop_config cfg;
    size_t pixels;
    trainer_run run;
    trainer_bus bus;
    trainer_store store;
    trainer_work work;
    trainer_model model;
    trainer_task task;
    double t_start;
} trainer;

/* dfq_trainer_bus.c */
void trainer_publish_state(trainer *t);
int trainer_serve(trainer *t);
/* After trainer_worker_join: logs and announces an update the worker finished while the
 * daemon was stopping, so that every model file in the run folder is a logged update. */
int trainer_serve_finish(trainer *t);

/* dfq_trainer_store.c */
/* Opens (recovering) the run folder's log and reads it back: the task it records is taken
 * (trainer_task_from_log), the loop gets every complete episode, the newest autoencoder is
 * restored and one update over them is scheduled. Prints why not; 0, 1 or 2 (the log's task
 * does not fit the options). */
int trainer_store_open(trainer *t);
/* A screened transition v (bytes data, size) from the bus: appended if it is the next or
 * fills a gap, else counted as a duplicate or a gap. */
void trainer_store_transition(trainer *t, const dfq_proto_transition *v, const uint8_t *data, size_t size,
                              int64_t recv_utime);
/* A screened transition of a fleet's robot (v->robot set): appended at the trainer's next
 * seq if it is the robot's next or fills a gap of the robot's, else counted as the robot's
 * duplicate or gap. */
void trainer_store_fleet_transition(trainer *t, const dfq_proto_transition *v, const uint8_t *data, size_t size,
                                    int64_t recv_utime);
/* Makes the appended transitions durable, then hands them to the worker and acknowledges. */
int trainer_store_commit(trainer *t);
/* Logs update_t (encoded, size bytes) durably. */
int trainer_store_log_update(trainer *t, int64_t update, const uint8_t *buf, size_t size, int64_t utime);
int trainer_store_close(trainer *t);

/* dfq_trainer_task.c */
/* After the log's scan s, before it is read back: the task the log records (the loop made
 * anew for its number of actions) or, for a log of transitions without one, the maze's of
 * runs before task_t. 0, or the exit status (2: the task's images do not fit --topology). */
int trainer_task_from_log(trainer *t, const trainer_scan *s);
/* The handler of DFQ_TASK (user: the trainer): the first possible task it can learn is the
 * run's (logged durably before any transition is stored; a resumed run's must be its log's);
 * one it cannot learn is refused and counted (another world of the bus may serve the right
 * one), and if only such tasks come for --task-timeout seconds the trainer stops with exit
 * status 2; after the run's task, another one is refused and counted. */
void trainer_on_task(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
/* NULL if the screened transition v may be stored: the task is confirmed and v fits it;
 * else why not (*late 1: before the task, to be sent again). */
const char *trainer_task_admits(const trainer *t, const dfq_proto_transition *v, int *late);
/* The task for the status detail: "task NAME" or "waiting for the task". */
const char *trainer_task_label(const trainer *t);
void trainer_task_free(trainer *t);

/* dfq_trainer_worker.c */
int trainer_worker_start(trainer *t);
/* Stops the worker (a training in progress at its next epoch) and waits for it; a result it
 * finished stays to be taken (trainer_serve_finish). */
void trainer_worker_join(trainer *t);
void trainer_worker_free(trainer *t);
/* The worker's result if one is ready (1, *out gets it), else 0. */
int trainer_worker_take(trainer *t, trainer_update *out);
int trainer_worker_busy(trainer *t);

/* dfq_trainer_models.c */
/* Makes the update's model the latest (takes u->model). */
void trainer_model_install(trainer *t, trainer_update *u);
/* Publishes the latest model whole as model_t (--whole-models). */
void trainer_model_publish_whole(trainer *t);
/* The handler of DFQ_CHANNEL_MODEL_REQUEST: serves the latest model in chunks. */
void trainer_on_model_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void trainer_model_free(trainer_model *m);

#endif
