/* fuzz_camera.c: libFuzzer target for the camera daemon's subscriptions, exactly as
 * dfq-camera runs them: this file compiles daemons/camera/dfq_camera.c itself (its main()
 * renamed) and calls its handlers of DFQ_DRAWN, DFQ_ACTION, DFQ_STATUS (the trainer's
 * heartbeat; lcm-gen's decoder of it was a crash of the daemon, docs/reliability.md) and
 * DFQ_STATUS_REQUEST (the world server's bus side, daemons/world/dfq_world_bus.h) with a real
 * camera struct (no source, no capture thread) and an
 * in-process LCM (memq://, nothing leaves the process).
 *
 * An input is a message sequence (fuzz_bus.h) on those four channels; bit 4 of a message's
 * selector puts the camera in stream mode for it (drawn signals are then checked but not
 * kept). The camera's state is reset at the start of every input.
 *
 * Checks after every message: received grew by exactly one; at most one of the malformed,
 * oversized and unknown counters grew, and out_of_sequence by at most one (a superseded
 * signal); a kept drawn signal has possible fields (episode, step >= 0, last action -1..3, a
 * finite reward, not both terminal and timeout); the trainer's state is -1, 0 or 1; a status
 * request published at most one status and only if nothing was dropped.
 */
#include "dfq_daemon.h"

int dfq_camera_daemon_main(int argc, char **argv);
#define main dfq_camera_daemon_main
#include "../daemons/camera/dfq_camera.c"
#undef main

#include "fuzz_bus.h"

static camera cam;

static void setup_once(void)
{
    static int ready;
    if (ready)
        return;
    memset(&cam, 0, sizeof cam);
    pthread_mutex_init(&cam.mu, NULL);
    cam.bus.name = NAME;
    cam.bus.program = PROGRAM;
    cam.bus.status = camera_status;
    cam.bus.status_user = &cam;
    cam.bus.lcm = lcm_create("memq://");
    if (!cam.bus.lcm)
        abort();
    ready = 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    setup_once();
    camera *c = &cam;
    dfq_daemon_counters_init(&c->bus.ctr);
    c->pending = 0;
    c->superseded = 0;
    c->trainer_busy = -1;
    c->have_last = 0;

    typedef void (*handler_fn)(const lcm_recv_buf_t *, const char *, void *);
    static const handler_fn handlers[4] = {on_drawn, on_action, on_status, dfq_world_bus_on_status_request};
    static const char *const channels[4] = {DFQ_CHANNEL_DRAWN, DFQ_CHANNEL_ACTION, DFQ_CHANNEL_STATUS,
                                            DFQ_CHANNEL_STATUS_REQUEST};
    const int64_t hashes[4] = {__dfq_drawn_t_get_hash(), __dfq_action_t_get_hash(), __dfq_status_t_get_hash(),
                               __dfq_status_request_t_get_hash()};
    size_t at = 0;
    fuzz_bus_msg m;
    while (fuzz_bus_next(data, size, &at, 4, hashes, c->bus.lcm, &m)) {
        int ch = m.channel;
        c->o.mode = m.sel & 16 ? MODE_STREAM : MODE_SCREEN;
        dfq_daemon_counters before = c->bus.ctr;
        handlers[ch](&m.rbuf, channels[ch], ch == 3 ? (void *)&c->bus : (void *)c);
        free(m.bytes);

        FUZZ_CHECK(c->bus.ctr.received == before.received + 1);
        int64_t dropped = c->bus.ctr.dropped_malformed - before.dropped_malformed + c->bus.ctr.dropped_oversized -
                          before.dropped_oversized + c->bus.ctr.unknown - before.unknown;
        FUZZ_CHECK(dropped == 0 || dropped == 1);
        FUZZ_CHECK(c->bus.ctr.dropped_out_of_sequence - before.dropped_out_of_sequence <= 1);
        if (ch == 3)
            FUZZ_CHECK(c->bus.ctr.published - before.published <= 1 - dropped);
        else
            FUZZ_CHECK(c->bus.ctr.published == before.published);
        if (c->pending) {
            const dfq_drawn_t *s = &c->sig;
            FUZZ_CHECK(s->episode >= 0 && s->step >= 0 && s->last_action >= -1 && s->last_action <= 3);
            FUZZ_CHECK(isfinite(s->reward) && !(s->terminal && s->timeout));
        }
        FUZZ_CHECK(c->trainer_busy >= -1 && c->trainer_busy <= 1);
        FUZZ_CHECK(!dfq_daemon_stop_requested());
    }
    lcm_handle_timeout(c->bus.lcm, 0); /* nothing is subscribed; keep the queue empty anyway */
    return 0;
}
