/* make_seeds.c: dfq-fuzz-seeds, writes the seed corpus of every fuzz target into
 * DIR/<target>/seed-*: valid inputs made by the library's own writers (model files,
 * serialised Q-functions of the three kinds, policy models, observation logs and messages,
 * message sequences for the render and the camera daemons, every message type of the
 * protocol's views, a trainer log with a torn last event; and a well-formed task2_t of an
 * impossible task, an unknown success rule, for the refusal), so the fuzzers start from the
 * real formats.
 * The seed-* files of the committed corpus (fuzz/corpus) came from `dfq-fuzz-seeds
 * fuzz/corpus` (the same library version writes the same bytes); the crash-* and timeout-*
 * files are the inputs of the defects fuzzing or the probe (tests/dfq_probe.c) found, the
 * files named by their SHA-1 the inputs of the fuzzing runs that added coverage (libFuzzer
 * -merge=1).
 *
 * usage: dfq-fuzz-seeds DIR
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_alloc.h"
#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_obslog.h"
#include "dfq_options.h"
#include "dfq_proto.h"
#include "dfq_rng.h"
#include "dfq_slotcar.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

static const char *root;

static void die(const char *what, int rc)
{
    fprintf(stderr, "dfq-fuzz-seeds: %s: %s\n", what, rc ? dfq_strerror(rc) : strerror(errno));
    exit(1);
}

static void make_dir(const char *target)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", root, target);
    if (mkdir(root, 0755) != 0 && errno != EEXIST)
        die(root, 0);
    if (mkdir(path, 0755) != 0 && errno != EEXIST)
        die(path, 0);
}

static void write_seed(const char *target, const char *name, const void *data, size_t len)
{
    make_dir(target);
    char path[4096];
    snprintf(path, sizeof path, "%s/%s/seed-%s", root, target, name);
    FILE *f = fopen(path, "wb");
    if (!f || (len && fwrite(data, 1, len, f) != len) || fclose(f) != 0)
        die(path, 0);
}

/* The encoder of a small autoencoder, or a plain net, as the fuzz_model target expects. */
static dfq_net *small_encoder(const char *topology, uint64_t seed)
{
    dfq_net *ae = NULL, *enc = NULL;
    int rc = dfq_autoencoder_create(&ae, topology, seed);
    if (!rc)
        rc = dfq_autoencoder_encoder(&enc, ae);
    dfq_net_destroy(ae);
    if (rc)
        die(topology, rc);
    return enc;
}

/* A grid, an irregular grid and a kernel averager, bound to a few transitions and fitted. */
static dfq_approx *fitted(dfq_approx_kind kind, size_t dim)
{
    enum { N = 24 };
    float z[N * 4];
    uint8_t action[N];
    uint32_t group[N];
    double target[N];
    dfq_rng rng;
    dfq_rng_seed(&rng, 5 + (uint64_t)kind);
    for (size_t t = 0; t < N; t++) {
        for (size_t i = 0; i < dim; i++)
            z[t * dim + i] = dfq_rng_uniform_float(&rng, 0.0f, 1.0f);
        action[t] = (uint8_t)(t % 3); /* action 3 stays uninformed */
        target[t] = -(double)(t % 7);
    }
    dfq_approx *q = NULL;
    int rc;
    if (kind == DFQ_APPROX_GRID) {
        size_t cells[4] = {4, 3, 2, 2};
        float lo[4] = {0, 0, 0, 0}, hi[4] = {1, 1, 1, 1};
        rc = dfq_approx_create_grid(&q, dim, 4, cells, lo, hi);
    } else if (kind == DFQ_APPROX_IRREGULAR) {
        rc = dfq_approx_create_irregular(&q, dim, 4, 5, z);
    } else {
        rc = dfq_approx_create_kernel(&q, dim, 4, 0.2, DFQ_APPROX_DEFAULT_CUTOFF, 4);
    }
    if (!rc)
        rc = dfq_approx_bind(q, z, action, N, group);
    if (!rc)
        rc = dfq_approx_fit(q, group, target, N);
    if (rc)
        die("approximator", rc);
    return q;
}

static uint8_t *serialize(const dfq_approx *q, size_t *len)
{
    *len = dfq_approx_serialized_size(q);
    uint8_t *b = malloc(*len);
    int rc = b ? dfq_approx_serialize(q, b, *len, NULL) : DFQ_ERR_NOMEM;
    if (rc)
        die("serialize", rc);
    return b;
}

/* A model file with an encoder, optionally a Q-function and a META text. */
static void model_file(const char *target, const char *name, const dfq_net *enc,
                       const dfq_approx *q, const char *meta)
{
    dfq_model_section s[3];
    int n = 0;
    uint8_t *net_bytes = NULL, *q_bytes = NULL, *file = NULL;
    size_t net_len = 0, q_len = 0, file_len = 0;
    int rc = dfq_model_net_encode(enc, &net_bytes, &net_len);
    if (rc)
        die("net encode", rc);
    s[n++] = (dfq_model_section){DFQ_MODEL_NET, net_bytes, net_len};
    if (q) {
        q_bytes = serialize(q, &q_len);
        s[n++] = (dfq_model_section){DFQ_MODEL_QFUNCTION, q_bytes, q_len};
    }
    if (meta)
        s[n++] = (dfq_model_section){DFQ_MODEL_META, (const uint8_t *)meta, strlen(meta)};
    rc = dfq_model_pack(s, n, &file, &file_len);
    if (rc)
        die("pack", rc);
    write_seed(target, name, file, file_len);
    dfq_free(net_bytes);
    free(q_bytes);
    dfq_free(file);
}

static void model_seeds(void)
{
    dfq_net *enc = small_encoder("6x6,r3:4x4,2", 1); /* the fuzz_model target's `expect` */
    dfq_net *conv = small_encoder("6x6,c3:4x4,r3:3x3,2", 2);
    dfq_approx *grid = fitted(DFQ_APPROX_GRID, 2);
    model_file("model", "encoder", enc, NULL, NULL);
    model_file("model", "conv", conv, NULL, NULL);
    model_file("model", "full", enc, grid, "generation=3\nobservations=100\ntransitions=99\n");
    dfq_model_section none[1];
    uint8_t *file = NULL;
    size_t len = 0;
    int rc = dfq_model_pack(none, 0, &file, &len);
    if (rc)
        die("pack", rc);
    write_seed("model", "empty", file, len);
    dfq_free(file);

    dfq_approx *irr = fitted(DFQ_APPROX_IRREGULAR, 2);
    dfq_approx *ker = fitted(DFQ_APPROX_KERNEL, 2);
    model_file("policy", "random", enc, NULL, "generation=0\n");
    model_file("policy", "grid", enc, grid, "generation=1\nobservations=100\n");
    model_file("policy", "irregular", conv, irr, "generation=2\n");
    model_file("policy", "kernel", enc, ker, NULL);

    const dfq_approx *all[3] = {grid, irr, ker};
    const char *names[3] = {"grid", "irregular", "kernel"};
    for (int k = 0; k < 3; k++) {
        size_t n;
        uint8_t *b = serialize(all[k], &n);
        write_seed("approx", names[k], b, n);
        free(b);
    }
    dfq_approx *grid3 = fitted(DFQ_APPROX_GRID, 3);
    size_t n;
    uint8_t *b = serialize(grid3, &n);
    write_seed("approx", "grid3d", b, n);
    free(b);
    dfq_approx_destroy(grid3);
    dfq_approx_destroy(grid);
    dfq_approx_destroy(irr);
    dfq_approx_destroy(ker);
    dfq_net_destroy(enc);
    dfq_net_destroy(conv);
}

static dfq_observation_t observation(int i, int w, int h, uint8_t *px)
{
    for (int k = 0; k < w * h; k++)
        px[k] = (uint8_t)(i * 29 + k * 3);
    dfq_observation_t m;
    memset(&m, 0, sizeof m);
    m.utime = 1000 + i;
    m.episode = 1;
    m.step = i;
    m.last_action = (int8_t)(i ? i % 4 : -1);
    m.reward = i ? -1.0 : 0.0;
    m.terminal = i == 2;
    m.width = w;
    m.height = h;
    m.num_pixels = w * h;
    m.pixels = px;
    m.noise_sigma = 0.1;
    m.pixels_per_metre = 5;
    m.has_true_state = i != 1;
    m.true_x = 0.5 + i;
    m.true_y = 3.5;
    return m;
}

static void obslog_seeds(const char *dir)
{
    uint8_t px[36];
    /* one observation as a message */
    dfq_observation_t m = observation(0, 6, 6, px);
    int size = dfq_observation_t_encoded_size(&m);
    uint8_t *msg = malloc((size_t)size);
    if (!msg || dfq_observation_t_encode(msg, 0, size, &m) != size)
        die("observation encode", DFQ_ERR_MALFORMED);
    write_seed("obslog", "message", msg, (size_t)size);

    /* a log of three observations, one foreign event and one cut observation */
    char path[4096];
    make_dir("obslog");
    snprintf(path, sizeof path, "%s/obslog/seed-log", dir);
    dfq_obslog_writer *w = NULL;
    int rc = dfq_obslog_writer_open(path, &w);
    for (int i = 0; !rc && i < 3; i++) {
        m = observation(i, 6, 6, px);
        rc = dfq_obslog_writer_write(w, NULL, &m);
        if (!rc && i == 1)
            rc = dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_STATUS, 7, "status?", 7);
        if (!rc && i == 2)
            rc = dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_OBSERVATION, 8, msg, size - 5);
    }
    if (!rc)
        rc = dfq_obslog_writer_close(w);
    if (rc)
        die(path, rc);
    free(msg);
}

/* Appends one render-target record (selector, u16 length, bytes) to seq. */
static size_t record(uint8_t *seq, size_t at, int channel, const void *msg, int len)
{
    seq[at] = (uint8_t)channel;
    seq[at + 1] = (uint8_t)(len >> 8);
    seq[at + 2] = (uint8_t)len;
    memcpy(seq + at + 3, msg, (size_t)len);
    return at + 3 + (size_t)len;
}

static size_t control(uint8_t *seq, size_t at, int64_t episode, int mode, double x, double y)
{
    dfq_episode_control_t c;
    memset(&c, 0, sizeof c);
    c.utime = 1;
    c.episode = episode;
    c.mode = (int8_t)mode;
    c.x = x;
    c.y = y;
    uint8_t b[256];
    int n = dfq_episode_control_t_encode(b, 0, sizeof b, &c);
    return record(seq, at, 0, b, n);
}

static size_t action(uint8_t *seq, size_t at, int64_t episode, int step, int a)
{
    dfq_action_t m = {2, episode, step, (int8_t)a};
    uint8_t b[256];
    int n = dfq_action_t_encode(b, 0, sizeof b, &m);
    return record(seq, at, 1, b, n);
}

static size_t status_request(uint8_t *seq, size_t at, const char *daemon, int64_t id)
{
    dfq_status_request_t m = {3, (char *)daemon, id};
    uint8_t b[256];
    int n = dfq_status_request_t_encode(b, 0, sizeof b, &m);
    return record(seq, at, 2, b, n);
}

static void render_seeds(void)
{
    uint8_t seq[8192];
    size_t at = control(seq, 0, 0, DFQ_EPISODE_CONTROL_T_START_RANDOM, 0, 0);
    for (int s = 0; s < 5; s++)
        at = action(seq, at, 1, s, s % 4);
    at = status_request(seq, at, "render", 17);
    write_seed("render", "random-episode", seq, at);

    at = control(seq, 0, 5, DFQ_EPISODE_CONTROL_T_START_AT, 3.5, 0.5); /* one step from the goal */
    at = action(seq, at, 5, 0, 2);                                     /* east: into the goal */
    at = action(seq, at, 5, 1, 2);                                     /* after the end */
    at = status_request(seq, at, "", 1);
    at = status_request(seq, at, "agent", 2);
    write_seed("render", "goal", seq, at);

    at = control(seq, 0, 0, DFQ_EPISODE_CONTROL_T_START_AT, 0.5, 0.5);
    for (int s = 0; s < 21; s++) /* north and south: runs into the 20-step timeout */
        at = action(seq, at, 1, s, s % 2);
    at = control(seq, at, 1, DFQ_EPISODE_CONTROL_T_START_RANDOM, 0, 0); /* stale number */
    at = control(seq, at, 0, DFQ_EPISODE_CONTROL_T_START_AT, 2.5, 1.5); /* a wall */
    write_seed("render", "timeout", seq, at);
}

/* fuzz_camera: a drawn signal, the agent's answer, the trainer's heartbeat, status requests. */
static void camera_seeds(void)
{
    uint8_t seq[4096], b[1024];
    dfq_drawn_t d = {1, 1, 3, 0, -1, 0.0, 0, 0, 320, 240, 40, 1, 1.5, 0.5};
    size_t at = record(seq, 0, 4, b, dfq_drawn_t_encode(b, 0, sizeof b, &d)); /* own fingerprint */
    d.frame = 2;
    d.step = 1;
    d.last_action = 2;
    d.reward = -1.0;
    at = record(seq, at, 4, b, dfq_drawn_t_encode(b, 0, sizeof b, &d)); /* supersedes the first */
    dfq_action_t a = {5, 3, 1, 0};
    at = record(seq, at, 5, b, dfq_action_t_encode(b, 0, sizeof b, &a));
    dfq_status_t st;
    memset(&st, 0, sizeof st);
    st.daemon = "trainer";
    st.detail = "stored 10, model 2 (gen 1) covers 9, training, 0 duplicates";
    at = record(seq, at, 6, b, dfq_status_t_encode(b, 0, sizeof b, &st));
    dfq_status_request_t r = {1, "camera", 8};
    at = record(seq, at, 7, b, dfq_status_request_t_encode(b, 0, sizeof b, &r));
    write_seed("camera", "signal-answer-status", seq, at);
    d.terminal = 1;
    d.timeout = 1; /* impossible */
    at = record(seq, 0, 4, b, dfq_drawn_t_encode(b, 0, sizeof b, &d));
    st.detail = "idle";
    at = record(seq, at, 6, b, dfq_status_t_encode(b, 0, sizeof b, &st));
    r.daemon = "";
    at = record(seq, at, 7 | 16, b, dfq_status_request_t_encode(b, 0, sizeof b, &r)); /* stream mode */
    write_seed("camera", "impossible-idle-every", seq, at);
}

/* One fuzz_proto seed: the selector byte, then the encoded message. */
#define PROTO_SEED(name, sel, type, msg)                                                     \
    do {                                                                                     \
        int n_ = dfq_##type##_encoded_size(msg);                                             \
        uint8_t *b_ = malloc((size_t)n_ + 1);                                                \
        if (!b_ || dfq_##type##_encode(b_ + 1, 0, n_, msg) != n_)                            \
            die(name, DFQ_ERR_MALFORMED);                                                    \
        b_[0] = (uint8_t)(sel);                                                              \
        write_seed("proto", name, b_, (size_t)n_ + 1);                                       \
        free(b_);                                                                            \
    } while (0)

static dfq_transition_t transition(int64_t seq, uint8_t *px, int step)
{
    dfq_transition_t t;
    memset(&t, 0, sizeof t);
    t.utime = 5;
    t.seq = seq;
    t.observation = observation(step, 2, 2, px);
    t.observation.terminal = 0;
    t.next_observation = observation(step + 1, 2, 2, px);
    t.next_observation.terminal = 0;
    t.action = 1;
    t.reward = -1.0;
    return t;
}

static void proto_seeds(void)
{
    uint8_t px[36], data[64];
    dfq_observation_t o = observation(1, 6, 6, px);
    PROTO_SEED("observation", 0, observation_t, &o);
    dfq_transition_t t = transition(3, px, 1);
    PROTO_SEED("transition", 1, transition_t, &t);
    dfq_fleet_transition_t ft = {6, DFQ_FLEET_TRANSITION_T_VERSION, "robot-2", 4, transition(0, px, 1)};
    PROTO_SEED("fleet-transition", 14, fleet_transition_t, &ft);
    char *robots[2] = {"robot-1", "robot-2"};
    int64_t stored[2] = {40, 3}, covered[2] = {20, 3};
    dfq_robot_ack_t ack = {7, DFQ_ROBOT_ACK_T_VERSION, 2, 2, robots, stored, covered};
    PROTO_SEED("robot-ack", 15, robot_ack_t, &ack);
    for (int i = 0; i < 64; i++)
        data[i] = (uint8_t)(i * 5);
    dfq_model_t m = {1, 2, 100, 64, data, 0x1234};
    PROTO_SEED("model", 2, model_t, &m);
    dfq_model_chunk_t c = {1, 3, 200, 0x1234, 64, 64, data};
    PROTO_SEED("chunk", 3, model_chunk_t, &c);
    int32_t steps[30];
    for (int i = 0; i < 30; i++)
        steps[i] = 1 + i % 10;
    dfq_evaluation_t e = {1, 40, -5.5, 30, 12, 30, steps, 3, 2, 400, 399, 120};
    PROTO_SEED("evaluation", 4, evaluation_t, &e);
    static dfq_proto_task_message task;
    if (dfq_proto_task_describe(&task, dfq_task_maze(), 30, 30, "render"))
        die("task", DFQ_ERR_INVALID);
    PROTO_SEED("task2", 32, task2_t, &task.msg);
    dfq_task_t task_v1; /* an older world's announcement */
    dfq_proto_task_v1(&task.msg, &task_v1);
    PROTO_SEED("task", 13, task_t, &task_v1);
    if (dfq_proto_task_describe(&task, dfq_task_slotcar(), DFQ_SLOTCAR_IMAGE_WIDTH, DFQ_SLOTCAR_IMAGE_HEIGHT,
                                "track"))
        die("task", DFQ_ERR_INVALID);
    PROTO_SEED("task2-timeout", 32, task2_t, &task.msg); /* the slot car's rule */
    task.msg.success = DFQ_TASK2_T_SUCCESS_RETURN;
    task.msg.success_return = -50;
    PROTO_SEED("task2-return", 32, task2_t, &task.msg);
    task.msg.success = DFQ_TASK2_T_SUCCESS_RETURN + 1; /* well-formed, but an impossible task */
    task.msg.success_return = 0;
    PROTO_SEED("task2-impossible", 32, task2_t, &task.msg);
    dfq_status_request_t r = {1, "trainer", 5};
    PROTO_SEED("status-request", 5, status_request_t, &r);
    dfq_trainer_state_t s;
    memset(&s, 0, sizeof s);
    s.stored_seq = 10;
    s.model_id = 2;
    s.model_size = 1000;
    PROTO_SEED("trainer-state", 6, trainer_state_t, &s);
    dfq_model_request_t q = {1, 2, 0, 32768};
    PROTO_SEED("model-request", 7, model_request_t, &q);
    dfq_update_t u;
    memset(&u, 0, sizeof u);
    u.update = 1;
    u.seq = 10;
    u.model_id = 1;
    u.generation = 1;
    u.trained = 1;
    PROTO_SEED("update", 8, update_t, &u);
    dfq_action_t ac = {1, 4, 2, 3};
    PROTO_SEED("action", 9, action_t, &ac);
    dfq_episode_control_t ec = {1, 5, DFQ_EPISODE_CONTROL_T_START_AT, 1.5, 0.5, 1, 77};
    PROTO_SEED("episode-control", 10, episode_control_t, &ec);
    dfq_drawn_t dr = {1, 6, 5, 2, 1, -1.0, 0, 0, 320, 240, 40, 1, 2.5, 0.5};
    PROTO_SEED("drawn", 11, drawn_t, &dr);
    dfq_status_t sm;
    memset(&sm, 0, sizeof sm);
    sm.daemon = "trainer";
    sm.detail = "stored 10, model 2 (gen 1) covers 9, training, 0 duplicates";
    sm.received = 10;
    PROTO_SEED("status", 12, status_t, &sm);

    /* a trainer log: transitions, an update, and a torn last event */
    char path[4096];
    make_dir("translog");
    snprintf(path, sizeof path, "%s/translog/seed-log", root);
    dfq_obslog_writer *w = NULL;
    int rc = dfq_obslog_writer_open(path, &w);
    uint8_t buf[512];
    for (int k = 1; !rc && k <= 3; k++) {
        t = transition(k, px, k);
        int n = dfq_transition_t_encode(buf, 0, sizeof buf, &t);
        rc = dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_TRANSITION, k, buf, n);
    }
    int n = dfq_update_t_encode(buf, 0, sizeof buf, &u);
    if (!rc)
        rc = dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_UPDATE, 9, buf, n);
    t = transition(4, px, 4);
    n = dfq_transition_t_encode(buf, 0, sizeof buf, &t);
    if (!rc)
        rc = dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_TRANSITION, 10, buf, n);
    if (!rc)
        rc = dfq_obslog_writer_close(w);
    if (rc)
        die(path, rc);
    struct stat st; /* the last event cut short: what a SIGKILL in the middle of a write leaves */
    if (stat(path, &st) != 0 || truncate(path, st.st_size - 10) != 0)
        die(path, 0);
}

/* Transfer scripts (fuzz_transfer.c): a whole fetch chunk by chunk, one served by the
 * serving end, a fetch with a wrong announced CRC (fetched twice, then given up), mutated
 * chunks. */
static void transfer_seeds(void)
{
    static const uint8_t whole[] = {3, 7, 0xd0, 0x07, 0, 3, 0, 0, 1, 0, 0, 1, 1, 0, 1, 2, 0};
    static const uint8_t served[] = {3, 9, 0xd0, 0x07, 0, 3, 0, 0, 3, 0, 32, 0, 3, 0, 1};
    static const uint8_t wrong_crc[] = {2, 5, 0x10, 0x00, 1, 2, 3, 4, 0, 3, 0, 0, 1, 0, 0,
                                        0, 3, 0, 20, 1, 0, 0, 0, 3, 0, 20};
    static const uint8_t mutated[] = {3, 1, 0xd0, 0x07, 0, 3, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0, 3, 1, 0, 4,
                                      1, 0, 5, 1, 0, 6, 1, 3, 0, 1, 0, 0, 1, 0, 0, 4, 0, 3, 0, 0, 5};
    write_seed("transfer", "whole", whole, sizeof whole);
    write_seed("transfer", "served", served, sizeof served);
    write_seed("transfer", "wrong-crc", wrong_crc, sizeof wrong_crc);
    write_seed("transfer", "mutated", mutated, sizeof mutated);
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-fuzz-seeds");
    dfq_opts p = {.program = "dfq-fuzz-seeds",
                  .usage = "DIR",
                  .about = "Writes the seed corpus of every fuzz target into DIR/<target>/seed-*.",
                  .operands = 1,
                  .no_config = 1};
    int first = argc, rc = dfq_opts_parse(&p, argc, argv, &first);
    dfq_opts_free(&p);
    if (rc)
        return dfq_opts_exit_status(rc);
    if (argc - first != 1) {
        fprintf(stderr, "dfq-fuzz-seeds: one folder DIR, not %d arguments (try --help)\n", argc - first);
        return 2;
    }
    root = argv[first];
    model_seeds();
    obslog_seeds(root);
    render_seeds();
    camera_seeds();
    proto_seeds();
    transfer_seeds();
    return 0;
}
