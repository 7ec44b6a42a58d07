/* dfq_trainer.c: dfq-trainer, the trainer daemon: steps C-E of DFQ (paper section III-C) over
 * LCM. It stores every transition_t durably before anything else (an LCM event log, appended,
 * flushed and fdatasync'ed before the transition is acknowledged in a trainer_state_t or used),
 * runs the library's DFQ loop (lib/dfq_loop: autoencoders at 100, 200, 400 ... observations,
 * encoding, FQI or Q transfer) in a worker thread while the LCM loop keeps receiving and
 * logging, writes every model atomically into the run folder and hands it out in chunks
 * (model_request_t -> model_chunk_t). After a crash or SIGKILL it resumes from its log and
 * its last autoencoder. Its logs and models are checked, and a run re-trained offline, by
 * dfq-log.
 *
 * Updates: one per completed episode in sequence order (--updates episode: a run is
 * reproducible from its transitions, whatever their timing), or one over everything that
 * arrived while the previous update ran (--updates latest: keeps up with an agent that does
 * not wait). Each update is recorded in the log as an update_t, so dfq-log replay re-runs the
 * very same updates.
 *
 * This file: options, start-up and shutdown; the parts are listed in dfq_trainer.h.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#include "dfq_autoencoder_options.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_loop_options.h"
#include "dfq_options.h"
#include "dfq_trainer.h"
#include "dfq_trainer_options.h"

static const dfq_opt_choice update_modes[] = {{"episode", UPDATES_EPISODE}, {"latest", UPDATES_LATEST}, {NULL, 0}};

#define O trainer_options
static const dfq_opt daemon_options[] = {
    DFQ_OPT_STRING_ENTRY(O, run, "run", "DIR",
                         "run folder (created if needed; one of dfq-experiment's is\n"
                         "refused; required)"),
    DFQ_OPT_STRING_ENTRY(O, url, "lcm-url", "URL", "LCM provider (default: $LCM_DEFAULT_URL or LCM's default)"),
    DFQ_OPT_CHOICE_ENTRY(O, updates, "updates", update_modes, "episode|latest",
                         "episode: one update per completed episode, in order\n"
                         "(reproducible); latest: one over all that arrived meanwhile"),
    DFQ_OPT_FLAG_ENTRY(O, whole_models, "whole-models",
                       "also publish every model whole as model_t on " DFQ_CHANNEL_MODEL "\n"
                       "(needs large UDP receive buffers; chunks always work)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, status_interval, "status-interval", 0.001, 3600, "S",
                      "seconds between status heartbeats"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, state_interval, "state-interval", 0.001, 3600, "S",
                      "seconds between trainer_state heartbeats"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, O, task_timeout, "task-timeout", 0.01, 3600, "S",
                      "stop (exit status 2) when for S seconds only tasks it cannot\n"
                      "learn were announced (another's images, not the run's)"),
    DFQ_OPT_FLAG_ENTRY(O, quiet, "quiet", "no progress lines"),
    DFQ_OPT_FLAG_ENTRY(O, force_options, "force-options",
                       "resume DIR with options other than its trainer-config.txt\n"
                       "(the file is then rewritten with the new ones)"),
};
#undef O

/* The options into t->o and t->cfg: DFQ_OPTS_OK, DFQ_OPTS_HELP (printed) or DFQ_OPTS_USAGE. */
static int parse(int argc, char **argv, trainer *t)
{
    t->o = (trainer_options){.status_interval = 1.0, .state_interval = 0.25, .task_timeout = 10.0};
    dfq_loop_config_default(&t->cfg);
    dfq_opt_group groups[2 + DFQ_LOOP_OPTION_GROUPS] = {
        {"Daemon", daemon_options, DFQ_OPT_COUNT(daemon_options), &t->o}};
    size_t ngroups = 1 + dfq_loop_options_groups(&t->cfg, groups + 1);
    groups[ngroups++] = trainer_training_group(&t->cfg);
    dfq_opts *p = &t->opts;
    *p = (dfq_opts){
        .program = TRAINER_PROGRAM,
        .usage = "--run DIR [options]",
        .about = "The DFQ trainer daemon (paper section III-C, steps C-E). Listens on " DFQ_CHANNEL_TASK
                 " (the world's task: its images\nmust be the size --topology takes, half of it with --frames 2, whose pairs of an\n"
                 "episode's consecutive images the agent acts on too; nothing is stored before it), "
                 DFQ_CHANNEL_TRANSITION ",\n" DFQ_CHANNEL_MODEL_REQUEST " and " DFQ_CHANNEL_STATUS_REQUEST
                 "; publishes " DFQ_CHANNEL_TRAINER_STATE " (acknowledgements),\n" DFQ_CHANNEL_MODEL_CHUNK ", " DFQ_CHANNEL_UPDATE " and " DFQ_CHANNEL_STATUS
                 ". Stores every transition in DIR/transitions.lcmlog\n"
                 "(flushed to disk before it is acknowledged), models in DIR/models/, updates in DIR/updates.csv.\n"
                 "Started again on the same DIR it resumes where it stopped, with the options of\n"
                 "DIR/trainer-config.txt: other options are refused (listed) unless --force-options;\n"
                 "only tasks on the bus other than the one its log records stop it (exit status 2).\n"
                 "dfq-log checks its log and models and re-trains a run offline.",
        .groups = groups,
        .ngroups = ngroups,
        .checks_after = &t->check_only,
    };
    int rc = dfq_opts_parse(p, argc, argv, NULL);
    p->groups = NULL; /* the values read from --config files stay: t->o points into them */
    p->ngroups = 0;
    if (!rc && !t->o.run && !t->check_only) { /* (--check-options: the launchers name no run yet) */
        fprintf(stderr, TRAINER_PROGRAM ": --run DIR is required (try --help)\n");
        rc = DFQ_OPTS_USAGE;
    }
    return rc;
}

/* The loop (which validates the configuration and tells the image size), then the run folder
 * and trainer-config.txt. 0, or the exit status. */
static int prepare(trainer *t)
{
    /* the configuration checked before the run folder gets anything */
    int rc = dfq_autoencoder_topology_check(TRAINER_PROGRAM, t->cfg.topology, NULL);
    if (rc)
        return rc;
    trainer_watch_training(&t->cfg, &t->run);
    if ((rc = dfq_loop_create(&t->work.loop, &t->cfg))) {
        fprintf(stderr, TRAINER_PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID || rc == DFQ_ERR_MALFORMED ? 2 : 1;
    }
    if (t->check_only)
        return 0; /* --check-options: the configuration holds; nothing made */
    if ((rc = trainer_run_open(&t->run, TRAINER_PROGRAM, t->o.run, t->o.quiet, 0)))
        return rc;
    t->pixels = dfq_loop_pixels(t->work.loop); /* --frames 2: half the autoencoder's inputs */
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, TRAINER_PROGRAM ": cannot install signal handlers\n");
        return 1;
    }
    return trainer_run_write_config(&t->run, &t->cfg, t->o.updates == UPDATES_LATEST ? "latest" : "episode", 1,
                                    t->o.force_options);
}

/* The log read back, updates.csv, LCM and the worker. 0, or the exit status. */
static int start(trainer *t)
{
    pthread_mutex_init(&t->work.mu, NULL);
    pthread_cond_init(&t->work.cv, NULL);
    dfq_daemon_counters_init(&t->bus.ctr);
    t->t_start = dfq_train_clock();
    int rc = trainer_store_open(t);
    if (rc)
        return rc;
    if (trainer_run_open_updates(&t->run, 0, t->cfg.refit_growth > 0)) {
        fprintf(stderr, TRAINER_PROGRAM ": cannot write %s: %s\n", t->run.path_updates, strerror(errno));
        return 1;
    }
    t->bus.lcm = lcm_create(t->o.url);
    if (!t->bus.lcm) {
        fprintf(stderr, TRAINER_PROGRAM ": cannot create the LCM instance (check --lcm-url)\n");
        return 1;
    }
    rc = trainer_worker_start(t);
    if (rc) {
        fprintf(stderr, TRAINER_PROGRAM ": cannot start the worker: %s\n",
                rc == DFQ_ERR_IO ? "cannot create a pipe" : dfq_strerror(rc));
        return 1;
    }
    return 0;
}

static void print_summary(const trainer *t)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double user = (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6;
    double sys = (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
    fprintf(stderr,
            TRAINER_PROGRAM ": CPU time %.1f s (user %.1f s, system %.1f s), %.1f s since the start, peak memory %.0f MB\n",
            user + sys, user, sys, dfq_train_clock() - t->t_start, (double)ru.ru_maxrss / 1024.0);
    const dfq_daemon_counters *c = &t->bus.ctr;
    fprintf(stderr,
            TRAINER_PROGRAM ": stopping: %" PRId64 " transitions stored, %" PRId64 " updates; %" PRId64
                            " received, %" PRId64 " published, dropped %" PRId64 " malformed, %" PRId64
                            " oversized, %" PRId64 " out of sequence, %" PRId64 " unknown, %" PRId64 " duplicates\n",
            t->store.synced_seq, t->model.update_count, c->received, c->published, c->dropped_malformed,
            c->dropped_oversized, c->dropped_out_of_sequence, c->unknown, t->store.duplicates);
    fprintf(stderr,
            TRAINER_PROGRAM ": model chunks: %" PRId64 " sent, %" PRId64
                            " asked for again within %d ms of being sent (not sent again)\n",
            t->model.recent.sent, t->model.recent.skipped, DFQ_TRANSFER_RESEND_US / 1000);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, TRAINER_PROGRAM);
    static trainer t;
    int rc = parse(argc, argv, &t);
    if (rc)
        return dfq_opts_exit_status(rc);
    rc = prepare(&t);
    if (!rc && t.check_only) {
        dfq_loop_destroy(t.work.loop);
        dfq_opts_free(&t.opts);
        return 0;
    }
    if (!rc)
        rc = start(&t);
    if (rc) {
        dfq_loop_destroy(t.work.loop);
        trainer_task_free(&t);
        return rc;
    }
    fprintf(stderr,
            TRAINER_PROGRAM ": serving; %zu-pixel images, %s, run folder %s, %" PRId64 " transitions stored; task %s\n",
            t.pixels, t.cfg.topology, t.o.run, t.store.synced_seq,
            t.task.known ? t.task.view.name : "none yet (waiting for " DFQ_CHANNEL_TASK ")");
    rc = trainer_serve(&t);
    int crc = trainer_store_commit(&t);
    trainer_worker_join(&t);
    if (!rc)
        rc = crc;
    if (!rc)
        rc = trainer_serve_finish(&t);
    trainer_worker_free(&t);
    int lrc = trainer_store_close(&t);
    if (!rc)
        rc = lrc;
    print_summary(&t);
    lcm_destroy(t.bus.lcm);
    trainer_model_free(&t.model);
    dfq_loop_destroy(t.work.loop);
    trainer_run_close(&t.run);
    dfq_opts_free(&t.opts);
    int task_status = t.task.exit_status;
    trainer_task_free(&t);
    if (task_status)
        return task_status;
    if (rc && rc != DFQ_ERR_STATE) {
        fprintf(stderr, TRAINER_PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    return 0;
}
