/* dfq_trainer_task.c: the task the trainer learns (dfq_trainer.h). A new run takes it from
 * the first possible task2_t or task_t on DFQ_TASK (screened, decoded by the view
 * dfq_proto_parse_task, judged by dfq_proto_task_check): its images must be the size --topology takes, the DFQ loop
 * is made for its number of actions, and its bytes are logged durably (an event on DFQ_TASK in
 * transitions.lcmlog) before the first transition is stored. A restart and dfq-log replay read
 * it back from there; a log of transitions without one is a maze run from before task_t. A
 * resumed run stores nothing until the bus announces its task. A task it cannot learn (images
 * of another size, not the resumed run's) is refused and counted, since another world on the
 * bus may serve the right one (dfq-screen beside dfq-camera); only such tasks for
 * --task-timeout seconds stop the trainer with exit status 2. After the run's task, another
 * one is refused and counted. Every transition must fit the task
 * (dfq_proto_task_fits_transition). */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_trainer.h"

/* The maze's number of actions, which the logs before task_t were all made with. */
#define LEGACY_ACTIONS 4

static void refuse(trainer *t, const char *channel, const char *world, const char *why)
{
    char text[768];
    snprintf(text, sizeof text, "refused the task of world '%s': %s", world, why);
    dfq_daemon_drop_malformed(&t->bus.ctr, TRAINER_NAME, channel, text);
}

/* Stops the trainer with exit status `status` after "PROGRAM: why; stopping". */
static void stop(trainer *t, int status, const char *why)
{
    fprintf(stderr, "%s: %s; stopping\n", TRAINER_PROGRAM, why);
    t->task.exit_status = status;
    dfq_daemon_request_stop();
}

/* A task the run cannot learn, before it has one: refused and counted, as another world of
 * the bus may announce the right one; after --task-timeout seconds of only such tasks the
 * trainer stops with exit status 2. */
static void cannot_learn(trainer *t, const char *channel, const char *world, const char *why)
{
    int64_t now = dfq_daemon_monotonic_us();
    if (!t->task.refused_since_us)
        t->task.refused_since_us = now;
    if (now - t->task.refused_since_us < (int64_t)(t->o.task_timeout * 1e6)) {
        refuse(t, channel, world, why);
        return;
    }
    char text[768];
    snprintf(text, sizeof text, "%s (no other task for %.1f s)", why, t->o.task_timeout);
    stop(t, 2, text);
}

/* NULL if the trainer can learn task v with its options (its images are the size the
 * autoencoder's topology takes), else why not, into buf. */
static const char *fits_options(const trainer *t, const dfq_proto_task *v, char *buf, size_t n)
{
    size_t pixels = (size_t)v->width * (size_t)v->height;
    if (pixels == t->pixels)
        return NULL;
    snprintf(buf, n, "its %d x %d images have %zu pixels, but --topology %.120s takes %zu%s", v->width, v->height, pixels,
             t->cfg.topology, t->pixels, t->cfg.frames == 2 ? " a frame (--frames 2)" : "");
    return buf;
}

/* Keeps a copy of the task's bytes and its view. 0 or DFQ_ERR_NOMEM. */
static int keep(trainer *t, const uint8_t *data, size_t size)
{
    trainer_task *k = &t->task;
    free(k->raw);
    if (!(k->raw = malloc(size)))
        return DFQ_ERR_NOMEM;
    memcpy(k->raw, data, size);
    k->size = size;
    return dfq_proto_parse_task(k->raw, k->size, &k->view) ? DFQ_ERR_MALFORMED : DFQ_OK;
}

/* The loop made anew for the task's number of actions, if it has another (before anything
 * was added to it: the worker has no update point yet). */
static int make_loop(trainer *t, int actions)
{
    if (t->cfg.actions == (size_t)actions)
        return DFQ_OK;
    dfq_loop_config cfg = t->cfg;
    cfg.actions = (size_t)actions;
    dfq_loop *loop = NULL;
    int rc = dfq_loop_create(&loop, &cfg);
    if (rc)
        return rc;
    pthread_mutex_lock(&t->work.mu);
    dfq_loop_destroy(t->work.loop);
    t->work.loop = loop;
    t->cfg.actions = cfg.actions;
    pthread_mutex_unlock(&t->work.mu);
    return DFQ_OK;
}

/* "'NAME' of world 'W': N actions, W x H images, step cap C" into buf. */
static const char *describe(const dfq_proto_task *v, char *buf, size_t n)
{
    snprintf(buf, n, "'%s' of world '%s': %d actions, %d x %d images, step cap %d", v->name, v->world,
             v->num_actions, v->width, v->height, v->step_cap);
    return buf;
}

int trainer_task_from_log(trainer *t, const trainer_scan *s)
{
    dfq_proto_task v;
    char why[256], text[256];
    if (!trainer_scan_task(s, &v)) {
        if (s->max_seq > 0) {
            t->task.legacy = 1;
            fprintf(stderr, "%s: %s records no task (a run from before the task announcement): the maze's %d actions\n",
                    TRAINER_PROGRAM, t->run.path_log, LEGACY_ACTIONS);
        }
        return 0;
    }
    if (fits_options(t, &v, why, sizeof why)) {
        fprintf(stderr, "%s: %s holds a run of the task %s: %s\n", TRAINER_PROGRAM, t->run.path_log,
                describe(&v, text, sizeof text), why);
        return 2;
    }
    int rc = keep(t, s->task, s->task_size);
    if (!rc)
        rc = make_loop(t, v.num_actions);
    if (rc) {
        fprintf(stderr, "%s: cannot take the task of %s: %s\n", TRAINER_PROGRAM, t->run.path_log, dfq_strerror(rc));
        return 1;
    }
    t->task.known = 1;
    fprintf(stderr, "%s: the run's task (from %s): %s\n", TRAINER_PROGRAM, t->run.path_log,
            describe(&t->task.view, text, sizeof text));
    return 0;
}

/* Logs the task durably (before any transition of it is stored). */
static int record(trainer *t, int64_t utime)
{
    errno = 0;
    int rc = dfq_eventlog_append(t->store.log, DFQ_CHANNEL_TASK, utime, t->task.raw, t->task.size);
    if (!rc)
        rc = dfq_eventlog_sync(t->store.log);
    if (rc)
        fprintf(stderr, "%s: cannot record the task in %s: %s\n", TRAINER_PROGRAM, t->run.path_log,
                trainer_io_reason(rc));
    return rc;
}

/* The first possible task of a run with none in its log: checked against the options (and a
 * legacy log's maze), the loop made for it, logged. */
static void adopt(trainer *t, const lcm_recv_buf_t *rbuf, const char *channel, const dfq_proto_task *v)
{
    char why[256], text[768], desc[256];
    const char *no = fits_options(t, v, why, sizeof why);
    if (!no && t->task.legacy && (strcmp(v->name, "maze") || v->num_actions != LEGACY_ACTIONS))
        no = "the run's log is a maze run's (it records no task)";
    if (no) {
        snprintf(text, sizeof text, "cannot learn the task %s: %s", describe(v, desc, sizeof desc), no);
        cannot_learn(t, channel, v->world, text);
        return;
    }
    int rc = keep(t, rbuf->data, rbuf->data_size);
    if (!rc)
        rc = make_loop(t, t->task.view.num_actions);
    if (rc) {
        fprintf(stderr, "%s: cannot take the task: %s\n", TRAINER_PROGRAM, dfq_strerror(rc));
    }
    if (rc || record(t, rbuf->recv_utime)) {
        stop(t, 1, "the task could not be taken");
        return;
    }
    t->task.known = t->task.confirmed = 1;
    t->bus.state_due = 1;
    fprintf(stderr, "%s: learning the task %s (recorded in %s)\n", TRAINER_PROGRAM,
            describe(&t->task.view, desc, sizeof desc), t->run.path_log);
}

void trainer_on_task(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    trainer_task *k = &t->task;
    if (!dfq_daemon_accept(&t->bus.ctr, TRAINER_NAME, rbuf, channel, DFQ_PROTO_TASK_MAX_BYTES,
                           dfq_proto_task_hash(rbuf->data, rbuf->data_size)))
        return;
    dfq_proto_task v;
    if (dfq_proto_parse_task(rbuf->data, rbuf->data_size, &v) != 0) {
        dfq_daemon_drop_malformed(&t->bus.ctr, TRAINER_NAME, channel, "cannot decode");
        return;
    }
    const char *why = dfq_proto_task_check(&v);
    if (why) {
        refuse(t, channel, v.world, why);
        return;
    }
    if (k->exit_status)
        return; /* stopping already */
    if (k->confirmed) {
        if (!dfq_proto_task_same_task(&k->view, &v)) {
            k->changes++;
            refuse(t, channel, v.world, "another task than the run's (the first one holds)");
        }
        return;
    }
    if (!k->known) {
        adopt(t, rbuf, channel, &v);
        return;
    }
    char text[768], mine[256], theirs[256];
    if (!dfq_proto_task_same_task(&k->view, &v)) {
        snprintf(text, sizeof text, "%s holds a run of the task %s, but the bus has the task %s", t->o.run,
                 describe(&k->view, mine, sizeof mine), describe(&v, theirs, sizeof theirs));
        cannot_learn(t, channel, v.world, text);
        return;
    }
    k->confirmed = 1;
    t->bus.state_due = 1;
    fprintf(stderr, "%s: world '%s' serves the run's task '%s'\n", TRAINER_PROGRAM, v.world, v.name);
}

const char *trainer_task_admits(const trainer *t, const dfq_proto_transition *v, int *late)
{
    *late = !t->task.confirmed;
    if (*late)
        return "a transition before the task (it will be sent again)";
    return dfq_proto_task_fits_transition(&t->task.view, v);
}

const char *trainer_task_label(const trainer *t)
{
    return t->task.confirmed ? t->task.view.name : t->task.known ? "(the log's, not yet on the bus)" : "(waiting)";
}

void trainer_task_free(trainer *t)
{
    free(t->task.raw);
    memset(&t->task, 0, sizeof t->task);
}
