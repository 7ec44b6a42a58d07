/* dfq_log.c: dfq-log, the offline tool of the trainer's run folders (no LCM):
 *   dfq-log check LOG [--compare LOG2]   what a trainer log (or an lcm-logger log of a run)
 *                                        holds (a fleet's: per robot); exit 0 only for a
 *                                        clean log
 *   dfq-log check-models DIR             every model file of DIR loads as its reader would
 *   dfq-log replay LOG --run DIR         re-trains from LOG as the trainer did, writing the
 *                                        models into DIR (the same updates: the same models)
 * It shares the trainer's code for reading a log by sequence number (dfq_trainer_scan) and for
 * an update and the files it writes (dfq_trainer_run). */
#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_autoencoder.h"
#include "dfq_autoencoder_options.h"
#include "dfq_cli.h"
#include "dfq_options.h"
#include "dfq_crc32.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_loop_options.h"
#include "dfq_model.h"
#include "dfq_policy.h"
#include "dfq_trainer_options.h"
#include "dfq_trainer_run.h"
#include "dfq_transfer.h"
#include "dfq_trainer_scan.h"

#define PROGRAM "dfq-log"

enum { REPLAY_AUTO = 0, REPLAY_LOGGED = 1, REPLAY_EPISODE = 2 };

typedef struct log_options {
    const char *command, *path; /* the sub-command and its LOG or DIR (operands) */
    const char *compare, *run;
    int updates; /* REPLAY_*: AUTO is logged if the log has update_t, else episode */
    int allow_gaps, quiet;
} log_options;

static const dfq_opt_choice replay_modes[] = {
    {"auto", REPLAY_AUTO}, {"logged", REPLAY_LOGGED}, {"episode", REPLAY_EPISODE}, {NULL, 0}};

#define O log_options
static const dfq_opt check_options[] = {
    DFQ_OPT_STRING_ENTRY(O, compare, "compare", "LOG2",
                         "also every transition of LOG2 (e.g. lcm-logger's log of\n"
                         "the bus, a robot's spool) must be in LOG, byte for byte"),
};
static const dfq_opt replay_options[] = {
    DFQ_OPT_STRING_ENTRY(O, run, "run", "DIR",
                         "run folder (created if needed; one that holds a run, the\n"
                         "trainer's or dfq-experiment's, is refused; required)"),
    DFQ_OPT_CHOICE_ENTRY(O, updates, "updates", replay_modes, "auto|logged|episode",
                         "the updates recorded in LOG (logged), one per completed\n"
                         "episode (episode), or logged if LOG has any (auto)"),
    DFQ_OPT_FLAG_ENTRY(O, allow_gaps, "allow-gaps", "replay the transitions present when some are missing"),
    DFQ_OPT_FLAG_ENTRY(O, quiet, "quiet", "no progress lines"),
};
#undef O

static const char about[] =
    "The trainer's logs and models, offline (no LCM).\n\n"
    "check LOG: prints what LOG holds: its damaged regions, transitions by sequence number\n"
    "  (count, range, duplicates, gaps, a CRC over 1..K), updates and the task with its success\n"
    "  rule; exits 0 only for a clean\n"
    "  log (no damage, transitions 1..K once each, K > 0), 1 otherwise.\n"
    "check-models DIR: loads every *.dfq of DIR as the agent and a restart would (file CRC,\n"
    "  sections, network; policies with their Q-function); exits 0 if all load, 1 otherwise;\n"
    "  lists left-over temporary files.\n"
    "replay LOG: re-trains from LOG (a trainer log or an lcm-logger log of a run) with the DFQ\n"
    "  loop options given, writing the models into DIR/models/ and DIR/updates.csv; the number\n"
    "  of actions is that of the task LOG records (task2_t or task_t; none: the maze's).\n"
    "  Exits 1 if LOG is not an LCM log, holds no transition or misses some, 2 if its task's\n"
    "  images do not fit --topology. With --frames 2 the autoencoder takes the pairs (previous,\n"
    "  current) of an episode's images, built from the stored transitions as the trainer does.\n"
    "--topology tells the image size (check: if given, else that of the task the log records,\n"
    "  else the maze's; half its inputs with --frames 2) and the autoencoders' topology\n"
    "  (check-models).";

/* Options given that the sub-command does not take, and what it needs. 0 or DFQ_OPTS_USAGE. */
static int check_usage(const dfq_opts *p, const log_options *o)
{
    const char *c = o->command;
    int replay = !strcmp(c, "replay"), check = !strcmp(c, "check");
    const char *why = !o->path                          ? "a LOG or DIR argument is required"
                      : !check && o->compare            ? "--compare is an option of check"
                      : replay && !o->run               ? "replay needs --run DIR"
                      : !replay && (o->run || dfq_opts_given(p, "updates") || o->allow_gaps)
                          ? "--run, --updates and --allow-gaps are options of replay"
                          : NULL;
    if (!why)
        return DFQ_OPTS_OK;
    fprintf(stderr, PROGRAM ": %s (try --help)\n", why);
    return DFQ_OPTS_USAGE;
}

/* The sub-command and its operand. DFQ_OPTS_OK or DFQ_OPTS_USAGE. */
static int take_operands(int argc, char **argv, int first, log_options *o)
{
    if (first < argc)
        o->command = argv[first];
    if (first + 1 < argc)
        o->path = argv[first + 1];
    if (!o->command ||
        (strcmp(o->command, "check") && strcmp(o->command, "check-models") && strcmp(o->command, "replay"))) {
        fprintf(stderr, PROGRAM ": %s%s: give check, check-models or replay (try --help)\n",
                o->command ? "unknown command " : "no command", o->command ? o->command : "");
        return DFQ_OPTS_USAGE;
    }
    if (first + 2 < argc) {
        fprintf(stderr, PROGRAM ": unexpected argument '%s' (try --help)\n", argv[first + 2]);
        return DFQ_OPTS_USAGE;
    }
    return DFQ_OPTS_OK;
}

/* The options into o and cfg (p keeps the values read from --config files): DFQ_OPTS_OK,
 * DFQ_OPTS_HELP (printed) or DFQ_OPTS_USAGE. */
static int parse(int argc, char **argv, dfq_opts *p, log_options *o, dfq_loop_config *cfg)
{
    *o = (log_options){.updates = REPLAY_AUTO};
    dfq_loop_config_default(cfg);
    dfq_opt_group groups[3 + DFQ_LOOP_OPTION_GROUPS] = {
        {"check", check_options, DFQ_OPT_COUNT(check_options), o},
        {"replay", replay_options, DFQ_OPT_COUNT(replay_options), o}};
    size_t ngroups = 2 + dfq_loop_options_groups(cfg, groups + 2);
    groups[ngroups++] = trainer_training_group(cfg);
    *p = (dfq_opts){.program = PROGRAM,
                    .usage = "check LOG [--compare LOG2] [--topology T]\n"
                             "       " PROGRAM " check-models DIR [--topology T]\n"
                             "       " PROGRAM " replay LOG --run DIR [--updates MODE] [--allow-gaps] [DFQ loop options]",
                    .about = about,
                    .groups = groups,
                    .ngroups = ngroups,
                    .operands = 1};
    int first = argc;
    int rc = dfq_opts_parse(p, argc, argv, &first);
    if (!rc)
        rc = take_operands(argc, argv, first, o);
    if (!rc)
        rc = check_usage(p, o);
    p->groups = NULL; /* the values read from --config files stay: o points into them */
    p->ngroups = 0;
    return rc;
}

/* ---- the task ------------------------------------------------------------------------- */

/* The maze's number of actions, which the logs before task_t were all made with. */
#define LEGACY_ACTIONS 4

/* What the log's scan s says of its task, into buf: "task 'NAME' of world 'W' (A actions,
 * W x H images), success: RULE (task2_t)" (task_t: an older world's, the maze's rule), or
 * that it records none (then the maze's, as every run before task_t). */
static const char *describe_task(const trainer_scan *s, char *buf, size_t n)
{
    dfq_proto_task v;
    char success[64];
    if (!trainer_scan_task(s, &v)) {
        snprintf(buf, n, "no task (a log from before the task announcement: the maze's %d actions)", LEGACY_ACTIONS);
        return buf;
    }
    dfq_proto_task_success_text(&v, success, sizeof success);
    snprintf(buf, n, "task '%s' of world '%s' (%d actions, %d x %d images), success: %s (%s)%s", v.name, v.world,
             v.num_actions, v.width, v.height, success, v.type_version == DFQ_TASK2_T_VERSION ? "task2_t" : "task_t",
             s->task_changes ? " and others after it" : "");
    return buf;
}

/* The loop's actions from the log's task (none: the maze's); 0, or 2 (printed) if its images
 * are not the size the topology takes. */
static int take_task(const char *path, const trainer_scan *s, dfq_loop_config *cfg, size_t pixels)
{
    dfq_proto_task v;
    char text[512];
    printf(PROGRAM ": %s holds %s\n", path, describe_task(s, text, sizeof text));
    if (!trainer_scan_task(s, &v)) {
        cfg->actions = LEGACY_ACTIONS;
        return 0;
    }
    if ((size_t)v.width * (size_t)v.height != pixels) {
        fprintf(stderr, PROGRAM ": %s: the task's %d x %d images do not fit --topology %.120s (%zu pixels)\n", path,
                v.width, v.height, cfg->topology, pixels);
        return 2;
    }
    cfg->actions = (size_t)v.num_actions;
    return 0;
}

/* ---- check ---------------------------------------------------------------------------- */

/* Prints what the log at path holds; 0 only for a clean log: intact events only (every one
 * of ours sealed), transitions 1..N without a gap or a duplicate, none unusable, and N > 0. */
static int check_one(const char *path, trainer_scan *s)
{
    dfq_eventlog_report r;
    if (trainer_scan_read(PROGRAM, path, s, &r))
        return 1;
    int64_t k = trainer_scan_contiguous(s), present = 0;
    uint32_t crc = 0;
    for (int64_t q = 0; q < s->max_seq; q++)
        if (s->by_seq[q].raw) {
            present++;
            if (q < k)
                crc = dfq_crc32(crc, s->by_seq[q].raw, s->by_seq[q].size);
        }
    char task[512];
    printf("%s: %" PRId64 " transitions, contiguous 1..%" PRId64 ", highest %" PRId64 ", %ld duplicates, %" PRId64
           " missing, %ld unusable, %zu updates (last covers 1..%" PRId64 "), %ld intact events (%ld sealed), "
           "%ld damaged regions (%ld bytes), %s, crc %08" PRIx32 "\n",
           path, present, k, s->max_seq, s->duplicates, s->max_seq - present, s->bad, s->updates.n,
           s->updates.n ? s->updates.v[s->updates.n - 1] : 0, r.events, r.sealed, r.damaged, r.damaged_bytes,
           describe_task(s, task, sizeof task), crc);
    dfq_eventlog_describe(stderr, PROGRAM, path, &r, NULL);
    int64_t robot_gaps = 0;
    for (size_t i = 0; i < s->robots.n; i++) { /* a fleet's: each robot's own numbers */
        const trainer_robot *b = &s->robots.v[i];
        printf("%s: robot %s: contiguous 1..%" PRId64 ", highest %" PRId64 "\n", path, b->name, b->contiguous, b->high);
        robot_gaps += b->high - b->contiguous;
    }
    const char *why = r.damaged                                 ? "damaged regions"
                      : r.sealed > 0 && r.sealed < r.events     ? "events without their seal (unverifiable)"
                      : present == 0 && s->robots.n == 0        ? "no transition"
                      : k < s->max_seq                          ? "transitions missing"
                      : robot_gaps                              ? "a robot's transitions missing"
                      : s->duplicates                           ? "duplicate transitions"
                      : s->bad                                  ? "unusable events"
                                                                : NULL;
    if (why)
        fprintf(stderr, PROGRAM ": %s is not a clean log: %s\n", path, why);
    return why ? 1 : 0;
}

/* Every transition of o must be in s, byte for byte; prints the verdict. 0 or 1. */
static int compare_logs(const char *path, const trainer_scan *s, const char *other, const trainer_scan *o)
{
    int64_t found = 0, absent = 0, differ = 0;
    for (int64_t q = 0; q < o->max_seq; q++) {
        const trainer_item *b = &o->by_seq[q];
        if (!b->raw)
            continue;
        const trainer_item *a = q < s->max_seq ? &s->by_seq[q] : NULL;
        if (!a || !a->raw)
            absent++;
        else if (a->size != b->size || memcmp(a->raw, b->raw, a->size) != 0)
            differ++;
        else
            found++;
    }
    printf("%s: %" PRId64 " transitions, all in %s byte for byte: %s (%" PRId64 " absent, %" PRId64 " differ)\n",
           other, found + absent + differ, path, absent + differ ? "no" : "yes", absent, differ);
    return absent + differ != 0;
}

/* Comparing a log of a fleet's transitions (a robot's spool, a bus log) with a trainer log:
 * each robot transition once (the first copy), looked up by robot and robot seq. */
typedef struct fleet_compare {
    const trainer_scan *s;
    size_t pixels;
    trainer_robots seen;
    int64_t found, absent, differ;
    int failed;
} fleet_compare;

/* One event of the other log: a robot's transition must be in the trainer's log with the
 * same bytes but for the trainer's seq, which it set (dfq_eventlog_fn). */
static int fleet_compare_event(void *user, const dfq_eventlog_event *ev)
{
    fleet_compare *c = user;
    dfq_proto_transition v;
    if (strcmp(ev->channel, DFQ_CHANNEL_FLEET_TRANSITION) || dfq_proto_parse_transition(ev->data, ev->size, &v) ||
        dfq_proto_transition_check(&v, c->pixels))
        return 0;
    trainer_robot *seen = trainer_robots_find(&c->seen, v.robot, 1);
    if (!seen || trainer_robot_has(seen, v.robot_seq))
        return 0; /* a re-send */
    if (trainer_robot_put(seen, v.robot_seq, 1)) {
        c->failed = 1;
        return DFQ_ERR_NOMEM;
    }
    trainer_robot *r = trainer_robots_find((trainer_robots *)&c->s->robots, v.robot, 0);
    int64_t at = r && trainer_robot_has(r, v.robot_seq) ? r->global[v.robot_seq - 1] : 0;
    const trainer_item *it = at >= 1 && (size_t)at <= c->s->cap ? &c->s->by_seq[at - 1] : NULL;
    size_t skip = v.seq_offset, n = ev->size;
    if (!it || !it->raw)
        c->absent++;
    else if (it->size != n || memcmp(it->raw, ev->data, skip) || memcmp(it->raw + skip + 8, ev->data + skip + 8, n - skip - 8))
        c->differ++;
    else
        c->found++;
    return 0;
}

/* Every robot transition of other in s (the trainer's seq aside); prints the verdict if other
 * holds any. 0 or 1. */
static int compare_fleet(const char *path, const trainer_scan *s, const char *other, size_t pixels)
{
    fleet_compare c = {s, pixels, {NULL, 0, 0}, 0, 0, 0, 0};
    int rc = dfq_eventlog_scan(other, fleet_compare_event, &c, NULL);
    int err = errno; /* the scanner's reason for DFQ_ERR_IO */
    size_t robots = c.seen.n;
    trainer_robots_free(&c.seen);
    if (rc || c.failed) {
        fprintf(stderr, PROGRAM ": cannot compare %s: %s\n", other,
                rc == DFQ_ERR_IO ? strerror(err) : dfq_strerror(rc ? rc : DFQ_ERR_NOMEM));
        return 1;
    }
    if (robots == 0)
        return 0;
    printf("%s: %" PRId64 " transitions of %zu robots, all in %s byte for byte (the trainer's seq aside): %s (%" PRId64
           " absent, %" PRId64 " differ)\n",
           other, c.found + c.absent + c.differ, robots, path, c.absent + c.differ ? "no" : "yes", c.absent, c.differ);
    return c.absent + c.differ != 0;
}

static int check_log(const char *path, const char *other, size_t pixels, int pixels_from_task)
{
    trainer_scan s, o;
    memset(&s, 0, sizeof s);
    memset(&o, 0, sizeof o);
    s.pixels = o.pixels = pixels;
    s.pixels_from_task = o.pixels_from_task = pixels_from_task;
    int bad = check_one(path, &s);
    if (other) { /* a bus log: re-sends and other traffic are normal (one message if unreadable) */
        if (trainer_scan_read(PROGRAM, other, &o, NULL))
            bad = 1;
        else
            bad |= compare_logs(path, &s, other, &o) |
                   compare_fleet(path, &s, other, s.pixels_from_task && s.task ? s.task_pixels : pixels);
    }
    trainer_scan_free(&s);
    trainer_scan_free(&o);
    return bad ? 1 : 0;
}

/* ---- check-models ----------------------------------------------------------------------- */

/* Loads one model file as its reader would: autoencoder-gen*.dfq as a network of the topology
 * of ae, every other file (policy-gen*.dfq, latest.dfq) as the agent's policy. */
static int load_model(const char *path, const char *name, const dfq_net *ae)
{
    int rc;
    if (!strncmp(name, "autoencoder-", 12)) {
        dfq_net *net = NULL;
        rc = dfq_model_load_net(path, ae, &net);
        dfq_net_destroy(net);
        return rc;
    }
    uint8_t *buf = NULL;
    size_t len = 0;
    dfq_policy *p = NULL;
    int gen = -1;
    rc = dfq_model_read_file(path, &buf, &len);
    if (!rc)
        rc = dfq_policy_from_model(&p, buf, len, 1, 1, &gen); /* the actions: its Q-function's */
    if (!rc && !dfq_policy_qfunction(p))
        rc = DFQ_ERR_MALFORMED; /* a trainer's model always has a Q-function */
    dfq_policy_destroy(p);
    dfq_free(buf);
    return rc;
}

/* Loads every *.dfq of dir (load_model); files ending in .tmp are an interrupted atomic
 * write's, never renamed into place. */
static int check_models(const char *dir, const char *topology)
{
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, PROGRAM ": cannot open %s: %s\n", dir, strerror(errno));
        return 1;
    }
    dfq_net *ae = NULL;
    if (dfq_autoencoder_create(&ae, topology, 1)) {
        closedir(d);
        fprintf(stderr, PROGRAM ": bad --topology %s\n", topology);
        return 2;
    }
    long ok = 0, bad = 0, tmp = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        char path[4096];
        if (n > 4 && !strcmp(e->d_name + n - 4, ".tmp")) {
            tmp++;
            printf("%s/%s: temporary file of an interrupted write (not a model)\n", dir, e->d_name);
            continue;
        }
        if (n < 5 || strcmp(e->d_name + n - 4, ".dfq") || trainer_join(path, sizeof path, dir, e->d_name))
            continue;
        int rc = load_model(path, e->d_name, ae);
        if (rc) {
            bad++;
            printf("%s: does not load: %s\n", path, dfq_strerror(rc));
        } else {
            ok++;
        }
    }
    closedir(d);
    dfq_net_destroy(ae);
    printf("%s: %ld model files load, %ld do not, %ld temporary files\n", dir, ok, bad, tmp);
    return bad || ok == 0 ? 1 : 0;
}

/* ---- replay ------------------------------------------------------------------------------ */

/* The transitions to replay (v, n of them) and the update points: 0, or 1 (printed why). */
static int replay_plan(const log_options *o, const trainer_scan *s, trainer_item **v, size_t n,
                       trainer_points *points)
{
    int64_t k = trainer_scan_contiguous(s);
    printf(PROGRAM ": replay of %s: %zu transitions, 1..%" PRId64 " contiguous, highest %" PRId64
                   " (%ld duplicates, %ld unusable, %ld other events), %zu logged updates\n",
           o->path, n, k, s->max_seq, s->duplicates, s->bad, s->other, s->updates.n);
    const char *refuse = !v ? "out of memory" : n == 0 ? "it holds no transition" : NULL;
    if (!refuse && k < s->max_seq && !o->allow_gaps) {
        fprintf(stderr, PROGRAM ": %s misses %" PRId64 " of transitions 1..%" PRId64 " (the first: %" PRId64
                        "); --allow-gaps replays the %zu present\n",
                o->path, s->max_seq - (int64_t)n, s->max_seq, k + 1, n);
        refuse = "transitions are missing";
    }
    if (refuse) {
        fprintf(stderr, PROGRAM ": not replaying %s: %s\n", o->path, refuse);
        return 1;
    }
    int logged = o->updates == REPLAY_AUTO ? s->updates.n > 0 : o->updates == REPLAY_LOGGED;
    int rc = 0;
    if (logged) {
        for (size_t i = 0; i < s->updates.n && !rc; i++)
            if (s->updates.v[i] <= s->max_seq)
                rc = trainer_points_push(points, s->updates.v[i]);
    } else {
        dfq_proto_bounds b;
        dfq_proto_bounds_init(&b);
        trainer_robots robots = {NULL, 0, 0}; /* a fleet's episodes end per robot */
        rc = trainer_episode_ends(v, n, &b, &robots, points, NULL);
        trainer_robots_free(&robots);
    }
    if (rc) {
        fprintf(stderr, PROGRAM ": not replaying %s: %s\n", o->path, dfq_strerror(rc));
        return 1;
    }
    printf(PROGRAM ": %zu updates (%s)\n", points->n, logged ? "as logged" : "one per episode");
    return 0;
}

/* The updates at points over the transitions v[0..n). 0 or an error (printed). */
static int replay_updates(trainer_run *run, const dfq_loop_config *cfg, trainer_item **v, size_t n,
                          const trainer_points *points)
{
    dfq_loop *loop = NULL;
    int rc = dfq_loop_create(&loop, cfg);
    size_t added = 0;
    double t0 = dfq_train_clock();
    trainer_update u;
    u.why[0] = 0;
    for (size_t i = 0; i < points->n && !rc && !dfq_daemon_stop_requested(); i++) {
        for (; added < n && v[added]->seq <= points->v[i] && !rc; added++)
            rc = trainer_add_transition(loop, v[added]->raw, v[added]->size);
        if (!rc)
            rc = trainer_run_update(run, loop, points->v[i], &u);
        if (!rc) {
            trainer_run_record(run, (int64_t)i + 1, (int64_t)i + 1, &u, dfq_transfer_file_crc(u.model, u.model_size));
            dfq_free(u.model);
        }
    }
    if (rc)
        fprintf(stderr, PROGRAM ": replay failed: %s\n", u.why[0] ? u.why : dfq_strerror(rc));
    else if (dfq_daemon_stop_requested())
        fprintf(stderr, PROGRAM ": replay interrupted\n");
    else
        printf(PROGRAM ": replay done in %.1f s: %zu updates, generation %d; models in %s\n", dfq_train_clock() - t0,
               points->n, loop ? dfq_loop_generation(loop) : 0, run->dir_models);
    dfq_loop_destroy(loop);
    return rc || dfq_daemon_stop_requested();
}

/* Re-trains from the log o->path into the run folder o->run: 0 on success, 1 if the log cannot
 * be read, holds no transition, or misses transitions (unless --allow-gaps: all found before
 * the run folder gets anything), or an update fails; 2 for a bad configuration. */
static int replay(const log_options *o, dfq_loop_config *cfg, size_t pixels)
{
    /* the log read and its plan made before the run folder gets anything */
    trainer_scan s;
    memset(&s, 0, sizeof s);
    s.pixels = pixels;
    dfq_eventlog_report r;
    trainer_points points = {0};
    size_t n = 0;
    trainer_item **v = NULL;
    int rc = trainer_scan_read(PROGRAM, o->path, &s, &r) ? 1 : 0;
    if (!rc) {
        dfq_eventlog_describe(stderr, PROGRAM, o->path, &r, NULL);
        rc = take_task(o->path, &s, cfg, pixels);
    }
    if (!rc) {
        v = trainer_scan_present(&s, &n);
        rc = replay_plan(o, &s, v, n, &points);
    }
    trainer_run run;
    int opened = 0;
    if (!rc && !(rc = trainer_run_open(&run, PROGRAM, o->run, o->quiet, 1))) {
        opened = 1;
        trainer_watch_training(cfg, &run);
        if (dfq_daemon_install_signals() != 0) {
            fprintf(stderr, PROGRAM ": cannot install signal handlers\n");
            rc = 1;
        }
    }
    if (!rc)
        rc = trainer_run_write_config(&run, cfg, "episode", 0, 0);
    if (!rc && trainer_run_open_updates(&run, 1, cfg->refit_growth > 0)) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", run.path_updates, strerror(errno));
        rc = 1;
    }
    if (!rc)
        rc = replay_updates(&run, cfg, v, n, &points) ? 1 : 0;
    trainer_points_free(&points);
    free(v);
    trainer_scan_free(&s);
    if (opened)
        trainer_run_close(&run);
    return rc;
}

/* The sub-command o->command: its exit status. topology_given: --topology was given (else
 * check takes a log's image size from the task it records). */
static int run_command(const log_options *o, dfq_loop_config *cfg, int topology_given)
{
    if (!strcmp(o->command, "check-models"))
        return check_models(o->path, cfg->topology);
    size_t inputs = 0; /* the topology tells the image size */
    int rc = dfq_autoencoder_topology_check(PROGRAM, cfg->topology, &inputs);
    if (rc)
        return rc;
    size_t pixels = inputs / cfg->frames; /* frames 2: a pair's half */
    if (dfq_frames_per_input(inputs, pixels) != cfg->frames) {
        fprintf(stderr, PROGRAM ": --topology %.120s takes %zu inputs: not two frames (--frames 2)\n", cfg->topology,
                inputs);
        return 2;
    }
    if (!strcmp(o->command, "check"))
        return check_log(o->path, o->compare, pixels, !topology_given);
    return replay(o, cfg, pixels);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, PROGRAM);
    dfq_opts p;
    log_options o;
    dfq_loop_config cfg;
    int rc = parse(argc, argv, &p, &o, &cfg);
    rc = rc ? dfq_opts_exit_status(rc) : run_command(&o, &cfg, dfq_opts_given(&p, "topology"));
    dfq_opts_free(&p);
    return rc;
}
