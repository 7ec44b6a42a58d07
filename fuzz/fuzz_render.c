/* fuzz_render.c: libFuzzer target for the world server's message handling
 * (daemons/world/dfq_world_server.h) with dfq-render's front end: the screening of raw
 * messages (daemons/common/dfq_daemon.h: size limit, type fingerprint), the decoding and
 * the validation of episode_control_t, action_t and status_request_t, exactly as dfq-render
 * runs them: this file compiles daemons/render/dfq_render.c itself (its main() renamed) and
 * calls the server's handlers with a real server, the render front end with a real OSMesa
 * renderer, and an in-process LCM (memq://, nothing leaves the process).
 *
 * An input is a sequence of messages, each: u8 selector, u16 big-endian length, that many
 * bytes. selector % 3 picks the channel (control, action, status request); bits 2-3 pick a
 * fingerprint to write over the first 8 bytes: 1 the channel's own type (so mutations reach
 * the fields), 2 another channel's type (a wrong-type message), 0 and 3 none. The server's
 * episode state is reset at the start of every input; its counters keep running.
 *
 * Checks after every message: received grew by exactly one; at most one drop counter grew;
 * a control or action message that no counter dropped published exactly one observation; a
 * running episode's state lies in a free cell of the world and has at most 20 steps.
 */
#include "dfq_daemon.h"

int dfq_render_daemon_main(int argc, char **argv);
#define main dfq_render_daemon_main
#include "../daemons/render/dfq_render.c"
#undef main

#include "fuzz_bus.h"

static render_front front_state;
static dfq_world_server server;

static void setup_once(void)
{
    static int ready;
    if (ready)
        return;
    render_front *f = &front_state;
    memset(f, 0, sizeof *f);
    f->ppm = DFQ_WORLD_PIXELS_PER_METRE;
    if (dfq_gl_render_create(DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_IMAGE_SIDE, f->ppm, &f->gl) != 0)
        abort();
    f->sensor = (dfq_sensor){DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_IMAGE_SIDE, gl_observe, f->gl, 0.1};
    f->bytes = malloc((size_t)DFQ_WORLD_IMAGE_SIDE * DFQ_WORLD_IMAGE_SIDE);
    const dfq_world_server_config cfg = {"render", "dfq-render", "memq://", dfq_task_maze(), 1, 1.0, NULL, 0, 0, 0.0, 1};
    const dfq_world_front front = {.present = present, .describe = describe, .self = f};
    if (!f->bytes || dfq_world_server_open(&server, &cfg, &front) != 0)
        abort();
    ready = 1;
}

static int64_t drops(const dfq_daemon_counters *c)
{
    return c->dropped_malformed + c->dropped_oversized + c->dropped_out_of_sequence + c->unknown;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    setup_once();
    dfq_world_server *d = &server;
    dfq_world_server_reset(d, 1, 1);

    typedef void (*handler_fn)(const lcm_recv_buf_t *, const char *, void *);
    static const handler_fn handlers[3] = {dfq_world_server_on_control, dfq_world_server_on_action,
                                           dfq_world_bus_on_status_request};
    static const char *const channels[3] = {DFQ_CHANNEL_EPISODE_CONTROL, DFQ_CHANNEL_ACTION,
                                            DFQ_CHANNEL_STATUS_REQUEST};
    const int64_t hashes[3] = {__dfq_episode_control_t_get_hash(), __dfq_action_t_get_hash(),
                               __dfq_status_request_t_get_hash()};
    size_t at = 0;
    fuzz_bus_msg m;
    while (fuzz_bus_next(data, size, &at, 3, hashes, d->bus.lcm, &m)) {
        int ch = m.channel;
        dfq_daemon_counters before = d->bus.ctr;
        handlers[ch](&m.rbuf, channels[ch], ch == 2 ? (void *)&d->bus : (void *)d);
        free(m.bytes);

        FUZZ_CHECK(d->bus.ctr.received == before.received + 1);
        int64_t dropped = drops(&d->bus.ctr) - drops(&before);
        FUZZ_CHECK(dropped == 0 || dropped == 1);
        if (ch != 2 && dropped == 0)
            FUZZ_CHECK(d->bus.ctr.published == before.published + 1);
        if (ch == 2)
            FUZZ_CHECK(d->bus.ctr.published - before.published <= 1 - dropped);
        FUZZ_CHECK(!dfq_daemon_stop_requested());
        if (d->running) {
            int col, row;
            dfq_world_cell_of((dfq_state){d->ep.state.v[0], d->ep.state.v[1]}, &col, &row);
            FUZZ_CHECK(dfq_world_cell_is_free(col, row));
            FUZZ_CHECK(d->ep.steps >= 0 && d->ep.steps <= DFQ_WORLD_MAX_STEPS);
        }
    }
    lcm_handle_timeout(d->bus.lcm, 0); /* keep the queue empty (nothing is published to it) */
    return 0;
}
