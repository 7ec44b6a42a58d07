/* dfq_trainer_run.c: a trainer's run folder and one update of the DFQ loop
 * (dfq_trainer_run.h). */
#include "dfq_trainer_run.h"

#include <errno.h>
#include <inttypes.h>
#include <string.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_crc32.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_fqi.h"
#include "dfq_model.h"
#include "dfq_proto.h"
#include "dfq_rundir.h"

/* Set by the progress callback when a stop request interrupted a training. */
static volatile int training_aborted;

int trainer_join(char *buf, size_t size, const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    if (a + 1 + b + 1 > size)
        return -1;
    memcpy(buf, dir, a);
    buf[a] = '/';
    memcpy(buf + a + 1, name, b + 1);
    return 0;
}

const char *trainer_io_reason(int rc)
{
    return rc == DFQ_ERR_IO && errno ? strerror(errno) : dfq_strerror(rc);
}

#define TRAINER_PROGRESS_INTERVAL 30.0 /* s between the progress lines of a long training */

int trainer_run_open(trainer_run *r, const char *program, const char *dir, int quiet, int fresh)
{
    memset(r, 0, sizeof *r);
    r->program = program;
    r->dir = dir;
    r->quiet = quiet;
    dfq_train_meter_init(&r->meter, TRAINER_PROGRESS_INTERVAL, 0);
    /* a trainer's folder is its own or a launcher's: one of dfq-experiment's is refused; a
     * fresh one (a replay's) holds no trainer's run either, which the replay would overwrite */
    static const char *const experiment_files[] = {"options.txt", NULL};
    static const char *const run_files[] = {"options.txt", "updates.csv", "trainer-config.txt",
                                            "transitions.lcmlog", "models", NULL};
    int rc = dfq_rundir_create(program, dir, fresh ? run_files : experiment_files);
    if (rc)
        return rc;
    if (trainer_join(r->dir_models, sizeof r->dir_models, dir, "models") ||
        trainer_join(r->path_log, sizeof r->path_log, dir, "transitions.lcmlog") ||
        trainer_join(r->path_updates, sizeof r->path_updates, dir, "updates.csv")) {
        fprintf(stderr, "%s: run folder path too long\n", program);
        return 2;
    }
    if (mkdir(r->dir_models, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, "%s: cannot create %s: %s\n", program, r->dir_models, strerror(errno));
        return 1;
    }
    return 0;
}

int trainer_run_open_updates(trainer_run *r, int truncate_it, int with_refit)
{
    struct stat st;
    int fresh = truncate_it || stat(r->path_updates, &st) != 0 || st.st_size == 0;
    r->refit_column = fresh && with_refit;
    r->finetune_column = 1;
    FILE *old = fresh ? NULL : fopen(r->path_updates, "r");
    char header[512];
    if (old && fgets(header, sizeof header, old)) { /* a resumed run keeps its header's columns */
        r->refit_column = strstr(header, ",refitted") != NULL;
        r->finetune_column = strstr(header, ",finetune_epochs") != NULL;
    }
    if (old)
        fclose(old);
    r->updates_csv = fopen(r->path_updates, truncate_it ? "w" : "a");
    if (!r->updates_csv)
        return DFQ_ERR_IO;
    if (fresh)
        fprintf(r->updates_csv, "update,seq,model_id,generation,trained,transferred,observations,transitions,"
                                "fqi_iterations,fqi_converged,reconstruction_error,seconds_train,seconds_encode,"
                                "seconds_fqi,seconds_total,model_size,model_crc,kept_previous,finetune_epochs%s\n",
                r->refit_column ? ",refitted" : "");
    fflush(r->updates_csv);
    return DFQ_OK;
}

void trainer_run_close(trainer_run *r)
{
    if (r->updates_csv)
        fclose(r->updates_csv);
    r->updates_csv = NULL;
}

/* ---- trainer-config.txt ------------------------------------------------------------- */

/* The loop's configuration as trainer-config.txt holds it: key=value lines. */
static void format_config(const dfq_loop_config *c, const char *updates, char *buf, size_t size)
{
    snprintf(buf, size,
             "topology=%s\nfirst_training=%zu\ngrowth=%g\nwarm_start=%d\npretrain_epochs=%ld\n"
             "pretrain_epochs_local=%ld\ncandidates=%zu\nfinetune_epochs=%ld\n"
             "finetune_delta0=%g\nfinetune_delta_max=%g\nthreads=%d\napproximator=%d\nunhit=%d\n"
             "grid_cells=%zu\nirregular_centres=%zu\ngamma=%g\ntransfer=%d\nkeep_better=%d\n"
             "seed=%" PRIu64 "\nupdates=%s\n",
             c->topology, c->first_training, c->growth, c->warm_start, c->autoencoder.pretrain_epochs,
             c->autoencoder.pretrain_epochs_local, c->candidates, c->autoencoder.finetune_epochs,
             (double)c->autoencoder.finetune_rprop.delta0, (double)c->autoencoder.finetune_rprop.delta_max,
             c->autoencoder.threads, (int)c->approximator, (int)c->unhit, c->grid_cells, c->irregular_centres,
             c->fqi.gamma, c->transfer, c->keep_better, c->seed, updates);
    size_t n = strlen(buf);
    if (c->velocity && n < size) /* only when set: the files of runs without it stay as they were */
        n += (size_t)snprintf(buf + n, size - n, "velocity=1\n");
    if (c->frames != 1 && n < size) /* likewise */
        n += (size_t)snprintf(buf + n, size - n, "frames=%zu\n", c->frames);
    dfq_loop_config defaults;
    dfq_loop_config_default(&defaults);
    if (c->kernel_bandwidth != defaults.kernel_bandwidth && n < size) /* likewise */
        n += (size_t)snprintf(buf + n, size - n, "kernel_bandwidth=%.17g\n", c->kernel_bandwidth);
    if (c->refit_growth > 0 && n < size) /* likewise */
        n += (size_t)snprintf(buf + n, size - n, "refit_growth=%g\n", c->refit_growth);
    if (c->accept != DFQ_LOOP_ACCEPT_RECONSTRUCTION && n < size) /* likewise */
        n += (size_t)snprintf(buf + n, size - n, "accept=%d\nholdout=%g\n", (int)c->accept, c->holdout);
    if (c->accept == DFQ_LOOP_ACCEPT_TRIAL && n < size)
        n += (size_t)snprintf(buf + n, size - n, "trial_episodes=%zu\ntrial_margin=%g\n", c->trial_episodes,
                              c->trial_margin);
    const dfq_train_stop *fine = &c->autoencoder.finetune_stop, *pre = &c->autoencoder.pretrain_stop;
    if (fine->rel > 0 && n < size) /* likewise */
        n += (size_t)snprintf(buf + n, size - n,
                              "finetune_stop=%.17g\nfinetune_patience=%ld\nfinetune_min_epochs=%ld\n", fine->rel,
                              fine->patience, fine->min_epochs);
    if (pre->rel > 0 && n < size)
        snprintf(buf + n, size - n, "pretrain_stop=%.17g\npretrain_patience=%ld\n", pre->rel, pre->patience);
}

/* The value of the key (key_len characters) in the key=value lines of text, or NULL; *len gets
 * its length. */
static const char *config_value(const char *text, const char *key, size_t key_len, size_t *len)
{
    for (const char *q = text; *q;) {
        size_t n = strcspn(q, "\n");
        if (n > key_len && !strncmp(q, key, key_len) && q[key_len] == '=') {
            *len = n - key_len - 1;
            return q + key_len + 1;
        }
        q += n + (q[n] != 0);
    }
    return NULL;
}

/* Before a run folder is resumed: the options given must be those of its trainer-config.txt
 * (none there yet: a new run). 0, or prints every option that differs and returns 2 (a usage
 * error: the command does not fit the folder). */
static int check_config(const trainer_run *r, const char *path, const char *now, int force)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char was[4096] = "", line[512];
    size_t used = 0;
    while (fgets(line, sizeof line, f) && used + strlen(line) < sizeof was)
        used += (size_t)snprintf(was + used, sizeof was - used, "%s", line);
    fclose(f);
    if (!strcmp(was, now) || force)
        return 0;
    fprintf(stderr, "%s: %s holds a run with other options (%s); they differ in:\n", r->program, r->dir, path);
    for (const char *p = now; *p;) {
        size_t len = strcspn(p, "\n"), key = strcspn(p, "="), old_len = 0;
        const char *old = config_value(was, p, key, &old_len), *value = p + key + 1;
        size_t value_len = len - key - 1;
        if (!old || old_len != value_len || strncmp(old, value, value_len))
            fprintf(stderr, "  %.*s: the run's %.*s, now %.*s\n", (int)key, p, old ? (int)old_len : 6,
                    old ? old : "(none)", (int)value_len, value);
        p += len + (p[len] != 0);
    }
    fprintf(stderr, "%s: start it with the run's options, or add --force-options\n", r->program);
    return 2;
}

int trainer_run_write_config(const trainer_run *r, const dfq_loop_config *c, const char *updates, int check,
                             int force)
{
    char path[4096], now[4096];
    if (trainer_join(path, sizeof path, r->dir, "trainer-config.txt")) {
        fprintf(stderr, "%s: run folder path too long\n", r->program);
        return 2;
    }
    format_config(c, updates, now, sizeof now);
    int rc = check ? check_config(r, path, now, force) : 0;
    if (rc)
        return rc;
    FILE *f = fopen(path, "w");
    if (!f || fputs(now, f) < 0 || fclose(f) != 0) {
        fprintf(stderr, "%s: cannot write %s: %s\n", r->program, path, strerror(errno));
        return 1;
    }
    return 0;
}

/* ---- one update ----------------------------------------------------------------------- */

static int progress(void *user, const dfq_train_progress *p)
{
    trainer_run *r = user;
    if (dfq_daemon_stop_requested()) {
        training_aborted = 1;
        return 1;
    }
    char line[256];
    if (dfq_train_meter_line(&r->meter, p, 0, line, sizeof line) && !r->quiet)
        printf("%s:     %s\n", r->program, line);
    if (!r->quiet && p->epoch == p->epochs)
        printf("%s:     %s done (stage %d/%d), error %.3f per image, %.1f s\n", r->program, p->stage_name, p->stage,
               p->stages, p->error, p->elapsed);
    fflush(stdout);
    return 0;
}

void trainer_watch_training(dfq_loop_config *c, trainer_run *r)
{
    c->autoencoder.progress = progress;
    c->autoencoder.user = r;
}

int trainer_add_transition(dfq_loop *loop, const uint8_t *raw, size_t size)
{
    dfq_proto_transition v;
    if (dfq_proto_parse_transition(raw, size, &v))
        return DFQ_ERR_MALFORMED;
    /* step 0: an episode's start, also after one the agent gave up without an end */
    unsigned flags = (v.terminal ? DFQ_FQI_TERMINAL : 0) | (v.timeout ? DFQ_FQI_TIMEOUT : 0) |
                     (v.obs.step == 0 ? DFQ_LOOP_EPISODE_START : 0);
    return dfq_loop_add_transition_images(loop, v.obs.pixels, v.action, v.reward, v.next.pixels, flags, NULL);
}

/* Writes a model file of an update: the autoencoder NET, or (NULL) the update's model; a
 * failure is described in u->why with the file and the system's reason (errno). */
static int write_model(trainer_update *u, const char *path, const dfq_net *net)
{
    errno = 0;
    int rc = net ? dfq_model_save_net(net, path) : dfq_model_write_file(path, u->model, u->model_size);
    if (rc)
        snprintf(u->why, sizeof u->why, "cannot write %s: %s", path, trainer_io_reason(rc));
    return rc;
}

/* The files of an update: a new generation's autoencoder and first model, latest.dfq. */
static int write_models(const trainer_run *r, dfq_loop *loop, trainer_update *u)
{
    char path[4096], name[64];
    int rc = DFQ_OK;
    if (u->rep.trained && !u->rep.kept_previous) {
        snprintf(name, sizeof name, "autoencoder-gen%d.dfq", u->rep.generation);
        if (trainer_join(path, sizeof path, r->dir_models, name) == 0)
            rc = write_model(u, path, dfq_loop_autoencoder(loop));
        snprintf(name, sizeof name, "policy-gen%d.dfq", u->rep.generation);
        if (!rc && trainer_join(path, sizeof path, r->dir_models, name) == 0)
            rc = write_model(u, path, NULL);
    }
    if (!rc && trainer_join(path, sizeof path, r->dir_models, "latest.dfq") == 0)
        rc = write_model(u, path, NULL);
    return rc;
}

int trainer_run_update(const trainer_run *r, dfq_loop *loop, int64_t seq, trainer_update *u)
{
    memset(u, 0, sizeof *u);
    u->seq = seq;
    double t0 = dfq_train_clock();
    if (dfq_loop_training_due(loop) && !r->quiet) {
        printf("%s: training autoencoder generation %d on %zu observations\n", r->program,
               dfq_loop_generation(loop) + 1, dfq_loop_observations(loop));
        fflush(stdout);
    }
    int rc = dfq_loop_update(loop, &u->rep);
    if (!rc && training_aborted)
        rc = DFQ_ERR_STATE; /* stopped mid-training: nothing of it may be kept */
    if (!rc)
        rc = dfq_loop_model(loop, &u->model, &u->model_size);
    if (!rc)
        rc = write_models(r, loop, u);
    u->seconds_total = dfq_train_clock() - t0;
    u->rc = rc;
    if (rc) {
        dfq_free(u->model);
        u->model = NULL;
    }
    return rc;
}

void trainer_run_record(const trainer_run *r, int64_t update, int64_t model_id, const trainer_update *u,
                        uint32_t crc)
{
    const dfq_loop_report *p = &u->rep;
    int kept = p->trial == DFQ_LOOP_TRIAL_REVERTED ? 2 : p->kept_previous; /* 2: a trial reverted */
    if (r->updates_csv) {
        fprintf(r->updates_csv,
                "%" PRId64 ",%" PRId64 ",%" PRId64 ",%d,%d,%d,%zu,%zu,%zu,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%zu,%08" PRIx32
                ",%d",
                update, u->seq, model_id, p->generation, p->trained, p->transferred, p->observations, p->transitions,
                p->fqi.iterations, p->fqi_converged, p->trained ? p->autoencoder.final_error : 0.0, p->seconds_train,
                p->seconds_encode, p->seconds_fqi, u->seconds_total, u->model_size, crc, kept);
        if (r->finetune_column)
            fprintf(r->updates_csv, ",%ld", p->trained ? p->autoencoder.finetune_epochs_run : 0L);
        if (r->refit_column)
            fprintf(r->updates_csv, ",%d", p->refitted);
        fputc('\n', r->updates_csv);
        fflush(r->updates_csv);
    }
    if (r->quiet)
        return;
    if (p->kept_previous)
        printf("%s:     kept generation %d: the candidate's error %.3f is not below its %.3f\n", r->program,
               p->generation, p->autoencoder.final_error, p->previous_error);
    char prefix[64];
    snprintf(prefix, sizeof prefix, "%s:     ", r->program);
    dfq_rundir_print_trial(stdout, prefix, p);
    printf("%s: update %" PRId64 ": transitions 1..%" PRId64 ", gen %d, %zu obs, FQI %zu it%s, %.2f s -> model %" PRId64
           " (%zu bytes, crc %08" PRIx32 ")\n",
           r->program, update, u->seq, p->generation, p->observations, p->fqi.iterations,
           p->transferred ? " (transferred)" : "", u->seconds_total, model_id, u->model_size, crc);
    fflush(stdout);
}
