/* dfq_world_server.c: the episode-start and action checks of dfq-render and dfq-screen
 * (dfq_world_server.h). */
#include "dfq_world_server.h"

#include <math.h>

#include "dfq_proto.h"

int dfq_world_server_control(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                             const char *channel, int64_t current, dfq_episode_control_t *m)
{
    if (!dfq_daemon_accept(c, daemon, rbuf, channel, DFQ_WORLD_SERVER_MAX_CONTROL_BYTES,
                           __dfq_episode_control_t_get_hash()))
        return 0;
    const char *why = NULL;
    if (dfq_proto_parse_control(rbuf->data, rbuf->data_size, m) != 0)
        why = "cannot decode";
    else if (m->mode != DFQ_EPISODE_CONTROL_T_START_RANDOM && m->mode != DFQ_EPISODE_CONTROL_T_START_AT)
        why = "unknown mode";
    else if (m->episode < 0)
        why = "negative episode number";
    else if (m->mode == DFQ_EPISODE_CONTROL_T_START_AT) {
        int col, row;
        dfq_world_cell_of((dfq_state){m->x, m->y}, &col, &row);
        if (!isfinite(m->x) || !isfinite(m->y) || !dfq_world_cell_is_free(col, row))
            why = "start state not in a free cell";
    }
    if (why) {
        dfq_daemon_drop_malformed(c, daemon, channel, why);
        return 0;
    }
    if (m->episode != 0 && m->episode <= current) {
        dfq_daemon_drop_out_of_sequence(c, daemon, channel, "episode number not above the current one");
        return 0;
    }
    return 1;
}

int dfq_world_server_action(dfq_daemon_counters *c, const char *daemon, const lcm_recv_buf_t *rbuf,
                            const char *channel, dfq_action_t *m)
{
    if (!dfq_daemon_accept(c, daemon, rbuf, channel, DFQ_WORLD_SERVER_MAX_ACTION_BYTES, __dfq_action_t_get_hash()))
        return 0;
    if (dfq_proto_parse_action(rbuf->data, rbuf->data_size, m) != 0) {
        dfq_daemon_drop_malformed(c, daemon, channel, "cannot decode");
        return 0;
    }
    if (m->action < 0 || m->action >= DFQ_WORLD_ACTIONS) {
        dfq_daemon_drop_malformed(c, daemon, channel, "action outside 0..3");
        return 0;
    }
    return 1;
}

int dfq_world_server_in_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                 const dfq_action_t *m, int running, int64_t episode, const dfq_world_episode *ep)
{
    const char *why = NULL;
    if (!running || m->episode != episode || m->step != ep->steps)
        why = "not the current episode and step";
    else if (ep->terminal || ep->timeout)
        why = "the episode has ended";
    if (why)
        dfq_daemon_drop_out_of_sequence(c, daemon, channel, why);
    return why == NULL;
}
