/* dfq_trainer_scan.c: a trainer log read back by sequence number (dfq_trainer_scan.h). */
#include "dfq_trainer_scan.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_update_t.h"

/* Highest sequence number a log may hold (a bound on the index array). */
#define MAX_SEQ 100000000

int trainer_items_push(trainer_items *l, trainer_item it)
{
    if (l->n == l->cap && l->head > 0) { /* compact first */
        memmove(l->v, l->v + l->head, (l->n - l->head) * sizeof *l->v);
        l->n -= l->head;
        l->head = 0;
    }
    if (dfq_grow((void **)&l->v, &l->cap, l->n + 1, 1024, sizeof *l->v))
        return DFQ_ERR_NOMEM;
    l->v[l->n++] = it;
    return DFQ_OK;
}

void trainer_items_free(trainer_items *l)
{
    for (size_t i = l->head; i < l->n; i++)
        free(l->v[i].raw);
    dfq_free(l->v);
    memset(l, 0, sizeof *l);
}

int trainer_points_push(trainer_points *p, int64_t seq)
{
    if (p->n && p->v[p->n - 1] >= seq)
        return DFQ_OK; /* already a point */
    if (dfq_grow((void **)&p->v, &p->cap, p->n + 1, 256, sizeof *p->v))
        return DFQ_ERR_NOMEM;
    p->v[p->n++] = seq;
    return DFQ_OK;
}

void trainer_points_free(trainer_points *p)
{
    dfq_free(p->v);
    memset(p, 0, sizeof *p);
}

/* Grows the zero-filled array *v (from dfq_alloc) of *cap elements of elem bytes (dfq_grow,
 * doubling from 4096) to hold at least need; new elements are zero. 0 or DFQ_ERR_NOMEM (*v,
 * *cap unchanged). */
static int grow_zeroed(void **v, size_t *cap, size_t need, size_t elem)
{
    size_t old = *cap;
    if (dfq_grow(v, cap, need, 4096, elem))
        return DFQ_ERR_NOMEM;
    memset((uint8_t *)*v + old * elem, 0, (*cap - old) * elem);
    return DFQ_OK;
}

trainer_robot *trainer_robots_find(trainer_robots *rs, const char *name, int create)
{
    for (size_t i = 0; i < rs->n; i++)
        if (!strcmp(rs->v[i].name, name))
            return &rs->v[i];
    if (!create || rs->n >= DFQ_ROBOT_ACK_T_MAX_ROBOTS || dfq_proto_robot_name_check(name))
        return NULL;
    if (dfq_grow((void **)&rs->v, &rs->cap, rs->n + 1, 4, sizeof *rs->v))
        return NULL;
    trainer_robot *r = &rs->v[rs->n++];
    memset(r, 0, sizeof *r);
    snprintf(r->name, sizeof r->name, "%s", name);
    dfq_proto_bounds_init(&r->bounds);
    return r;
}

int trainer_robot_has(const trainer_robot *r, int64_t seq)
{
    return seq >= 1 && seq <= r->high && r->global[seq - 1] != 0;
}

int trainer_robot_put(trainer_robot *r, int64_t seq, int64_t global)
{
    if (seq < 1 || seq > MAX_SEQ)
        return DFQ_ERR_INVALID;
    void *g = r->global;
    if (grow_zeroed(&g, &r->cap, (size_t)seq, sizeof *r->global))
        return DFQ_ERR_NOMEM;
    r->global = g;
    r->global[seq - 1] = global;
    if (seq > r->high)
        r->high = seq;
    while (r->contiguous < r->high && r->global[r->contiguous])
        r->contiguous++;
    return DFQ_OK;
}

void trainer_robot_cover(trainer_robot *r, int64_t model_seq)
{
    while (r->covered < r->contiguous && r->global[r->covered] <= model_seq)
        r->covered++;
}

void trainer_robots_free(trainer_robots *rs)
{
    for (size_t i = 0; i < rs->n; i++)
        dfq_free(rs->v[i].global);
    dfq_free(rs->v);
    rs->v = NULL;
    rs->n = rs->cap = 0;
}

/* A robot's transition of the log: recorded at its robot's seq; 1, or 0 if the robot holds
 * that seq already (a duplicate) or cannot be added. */
static int scan_robot(trainer_scan *s, const dfq_proto_transition *v)
{
    trainer_robot *r = trainer_robots_find(&s->robots, v->robot, 1);
    if (!r || v->robot_seq > MAX_SEQ) {
        s->bad++;
        return 0;
    }
    if (trainer_robot_has(r, v->robot_seq)) {
        s->duplicates++;
        return 0;
    }
    return trainer_robot_put(r, v->robot_seq, v->seq) ? -1 : 1;
}

/* Keeps a transition's bytes at its seq (the first copy; a later one is a duplicate). */
static int scan_transition(trainer_scan *s, const uint8_t *data, size_t size)
{
    dfq_proto_transition v;
    size_t pixels = s->pixels_from_task && s->task ? s->task_pixels : s->pixels;
    if (dfq_proto_parse_transition(data, size, &v) || dfq_proto_transition_check(&v, pixels) ||
        (v.seq < 1 && !v.robot) || v.seq > MAX_SEQ) {
        s->bad++;
        return 0;
    }
    if (v.seq == 0) { /* a robot's, as sent (its spool, a bus log): counted for the robot only */
        v.seq = -1;
        return scan_robot(s, &v) < 0 ? DFQ_ERR_NOMEM : 0;
    }
    if ((size_t)v.seq <= s->cap && s->by_seq[v.seq - 1].raw) {
        s->duplicates++;
        return 0;
    }
    if (v.robot) {
        int kept = scan_robot(s, &v);
        if (kept <= 0)
            return kept < 0 ? DFQ_ERR_NOMEM : 0;
    }
    void *p = s->by_seq;
    if (grow_zeroed(&p, &s->cap, (size_t)v.seq, sizeof *s->by_seq))
        return DFQ_ERR_NOMEM;
    s->by_seq = p;
    trainer_item *it = &s->by_seq[v.seq - 1];
    if (it->raw) {
        s->duplicates++;
        return 0;
    }
    if (!(it->raw = malloc(size)))
        return DFQ_ERR_NOMEM;
    memcpy(it->raw, data, size);
    it->size = size;
    it->seq = v.seq;
    if (v.seq > s->max_seq)
        s->max_seq = v.seq;
    return 0;
}

/* Keeps the first possible task_t's bytes; counts another task after it. */
static int scan_task(trainer_scan *s, const uint8_t *data, size_t size)
{
    dfq_proto_task v, first;
    if (dfq_proto_parse_task(data, size, &v) || dfq_proto_task_check(&v)) {
        s->bad++;
        return 0;
    }
    if (s->task) {
        if (trainer_scan_task(s, &first) && !dfq_proto_task_same_task(&first, &v))
            s->task_changes++;
        return 0;
    }
    if (!(s->task = malloc(size)))
        return DFQ_ERR_NOMEM;
    memcpy(s->task, data, size);
    s->task_size = size;
    s->task_pixels = (size_t)v.width * (size_t)v.height;
    return 0;
}

int trainer_scan_task(const trainer_scan *s, dfq_proto_task *view)
{
    return s->task && dfq_proto_parse_task(s->task, s->task_size, view) == 0;
}

int trainer_scan_event(void *user, const dfq_eventlog_event *ev)
{
    trainer_scan *s = user;
    if (!strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || !strcmp(ev->channel, DFQ_CHANNEL_FLEET_TRANSITION))
        return scan_transition(s, ev->data, ev->size); /* (the view tells the two types apart) */
    if (!strcmp(ev->channel, DFQ_CHANNEL_TASK))
        return scan_task(s, ev->data, ev->size);
    if (!strcmp(ev->channel, DFQ_CHANNEL_UPDATE)) {
        dfq_update_t u;
        if (dfq_proto_parse_update(ev->data, ev->size, &u) || u.seq < 0) {
            s->bad++;
            return 0;
        }
        if (u.update <= s->last_update)
            return 0; /* an update seen twice (bus logs) counts once */
        s->last_update = u.update;
        s->last_model_id = u.model_id > s->last_model_id ? u.model_id : s->last_model_id;
        s->last_generation = u.generation; /* the last one's: a trial may have reverted */
        return trainer_points_push(&s->updates, u.seq);
    }
    if (strcmp(ev->channel, DFQ_CHANNEL_LOG_SEAL) != 0)
        s->other++;
    return 0;
}

int trainer_scan_read(const char *program, const char *path, trainer_scan *s, dfq_eventlog_report *rep)
{
    int rc = dfq_eventlog_scan(path, trainer_scan_event, s, rep);
    if (rc == DFQ_ERR_IO)
        fprintf(stderr, "%s: cannot read %s: %s\n", program, path, strerror(errno));
    else if (rc)
        fprintf(stderr, "%s: cannot read %s: %s\n", program, path, dfq_strerror(rc));
    return rc;
}

void trainer_scan_free(trainer_scan *s)
{
    for (size_t i = 0; i < s->cap; i++)
        free(s->by_seq[i].raw);
    dfq_free(s->by_seq);
    trainer_points_free(&s->updates);
    free(s->task);
    s->task = NULL;
    trainer_robots_free(&s->robots);
    s->by_seq = NULL;
    s->cap = 0;
}

int64_t trainer_scan_contiguous(const trainer_scan *s)
{
    int64_t k = 0;
    while (k < s->max_seq && s->by_seq[k].raw)
        k++;
    return k;
}

trainer_item **trainer_scan_present(const trainer_scan *s, size_t *n)
{
    *n = 0;
    trainer_item **v = malloc(((size_t)s->max_seq + 1) * sizeof *v);
    if (!v)
        return NULL;
    for (int64_t q = 0; q < s->max_seq; q++)
        if (s->by_seq[q].raw)
            v[(*n)++] = &s->by_seq[q];
    return v;
}

int trainer_episode_ends(trainer_item *const *v, size_t n, dfq_proto_bounds *global, trainer_robots *robots,
                         trainer_points *points, int64_t *last_end)
{
    int rc = 0;
    if (last_end)
        *last_end = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        dfq_proto_transition tr;
        dfq_proto_parse_transition(v[i]->raw, v[i]->size, &tr);
        dfq_proto_bounds *b = global;
        if (tr.robot) {
            trainer_robot *r = trainer_robots_find(robots, tr.robot, 1);
            if (!r)
                return DFQ_ERR_NOMEM;
            b = &r->bounds;
        }
        int64_t previous = b->last_seq;
        int closes = 0;
        int ends = dfq_proto_bounds_feed(b, &tr, &closes);
        if (closes && last_end)
            *last_end = previous;
        if (closes && points)
            rc = trainer_points_push(points, previous);
        if (ends && last_end)
            *last_end = tr.seq;
        if (!rc && ends && points)
            rc = trainer_points_push(points, tr.seq);
    }
    return rc;
}
