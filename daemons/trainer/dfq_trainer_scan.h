/* dfq_trainer_scan.h: a trainer log read back by sequence number, for the daemon's restart
 * and for dfq-log (check, replay): the transitions by seq (a duplicate counted, not kept),
 * the logged update_t records, the task (the first possible task_t), where the episodes end
 * (the update points), and the robots of a fleet (per robot: its own sequence numbers,
 * contiguity and episode boundaries).
 * Also the two growing lists the trainer hands between its threads (stored transitions and
 * update points). */
#ifndef DFQ_TRAINER_SCAN_H
#define DFQ_TRAINER_SCAN_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_eventlog.h"
#include "dfq_proto.h"

/* A stored transition: its encoded bytes (as logged). */
typedef struct trainer_item {
    int64_t seq;
    uint8_t *raw;
    size_t size;
} trainer_item;

/* Transitions in arrival order; items [head, n) are live (the list owns their bytes). */
typedef struct trainer_items {
    trainer_item *v;
    size_t n, cap, head;
} trainer_items;

int trainer_items_push(trainer_items *l, trainer_item it);
void trainer_items_free(trainer_items *l);

/* Update points (the seq an update covers up to), ascending. */
typedef struct trainer_points {
    int64_t *v;
    size_t n, cap;
} trainer_points;

/* Appends seq unless it is not above the last point (then it is one already). 0 or
 * DFQ_ERR_NOMEM. */
int trainer_points_push(trainer_points *p, int64_t seq);
void trainer_points_free(trainer_points *p);

/* The robots of a fleet as the trainer knows them (fleet_transition_t): for each, where its
 * transitions are in the trainer's order, how far they are stored without a gap, acknowledged
 * and covered by the latest model, and its episode boundaries (each robot's own). */
typedef struct trainer_robot {
    char name[DFQ_PROTO_ROBOT_NAME_MAX + 1];
    int64_t *global;    /* [r - 1]: the trainer's seq of the robot's transition r; 0: none;
                         * -1: one as a robot sent it (seq 0: a spool's, a bus log's) */
    size_t cap;
    int64_t high;       /* the robot's highest seq stored */
    int64_t contiguous; /* its 1 .. contiguous are stored */
    int64_t acked;      /* its 1 .. acked are stored and synced: acknowledged */
    int64_t covered;    /* the latest model covers its 1 .. covered */
    int64_t duplicates, gaps;
    dfq_proto_bounds bounds;
} trainer_robot;

typedef struct trainer_robots {
    trainer_robot *v; /* [cap], from dfq_grow */
    size_t n, cap;
} trainer_robots;

/* The robot called name; added (if create) when it is new. NULL if it is not there, when
 * out of memory, or when it would be robot number DFQ_ROBOT_ACK_T_MAX_ROBOTS + 1. */
trainer_robot *trainer_robots_find(trainer_robots *rs, const char *name, int create);
/* 1 if the robot's transition seq is stored. */
int trainer_robot_has(const trainer_robot *r, int64_t seq);
/* Records the robot's transition seq at the trainer's seq global. 0 or DFQ_ERR_NOMEM. */
int trainer_robot_put(trainer_robot *r, int64_t seq, int64_t global);
/* The latest model covers the trainer's transitions 1 .. model_seq: advances r->covered over
 * the robot's contiguous transitions up to there. */
void trainer_robot_cover(trainer_robot *r, int64_t model_seq);
void trainer_robots_free(trainer_robots *rs);

/* What a scan of a log collects. Set pixels (the image size a transition must have; with
 * pixels_from_task, the size of the task the log recorded before it, if any) and zero the rest
 * before the scan. */
typedef struct trainer_scan {
    size_t pixels;
    int pixels_from_task;
    trainer_item *by_seq;    /* index seq - 1; raw NULL: not in the log */
    size_t cap;
    int64_t max_seq;
    trainer_points updates;  /* the logged updates' seq, in log order */
    int64_t last_update, last_model_id;
    int32_t last_generation; /* the autoencoder generation the last logged update reports */
    long bad, duplicates, other;
    uint8_t *task;           /* the first possible task_t's bytes (NULL: none in the log) */
    size_t task_size, task_pixels;
    long task_changes;       /* task_t of another task after it (a bus log of several) */
    trainer_robots robots;   /* the fleet's robots whose transitions the log holds */
} trainer_scan;

/* The event callback (dfq_eventlog_fn; user: a trainer_scan). */
int trainer_scan_event(void *user, const dfq_eventlog_event *ev);
/* Scans the log at path into s; prints "PROGRAM: cannot read PATH: reason" if it cannot.
 * Returns 0 or the scanner's error. */
int trainer_scan_read(const char *program, const char *path, trainer_scan *s, dfq_eventlog_report *rep);
void trainer_scan_free(trainer_scan *s);
/* 1 and *view if the log recorded a task, else 0 (a log from before task_t: the maze's). */
int trainer_scan_task(const trainer_scan *s, dfq_proto_task *view);
/* K: transitions 1..K are present without a gap. */
int64_t trainer_scan_contiguous(const trainer_scan *s);
/* The transitions present, in sequence order (a gap is skipped): an array of pointers into
 * s->by_seq (free it, not the items). NULL only when out of memory; *n gets the count. */
trainer_item **trainer_scan_present(const trainer_scan *s, size_t *n);

/* Feeds the transitions v[0..n) (in sequence order) to b (a robot's to its own bounds in
 * robots, the robot added if new) and records where episodes end:
 * each end's seq is pushed onto points (if not NULL) and the last one goes to *last_end (if
 * not NULL; 0 if none). 0 or DFQ_ERR_NOMEM. */
int trainer_episode_ends(trainer_item *const *v, size_t n, dfq_proto_bounds *b, trainer_robots *robots,
                         trainer_points *points, int64_t *last_end);

#endif
